//! The TOML configuration: every key optional (the preset's value when missing), unknown keys rejected,
//! values checked with errors that name the key and the value.

mod messages;
mod presets;
mod schema;
mod setup;
mod to_toml;
mod validate;

#[cfg(test)]
mod tests;

use anyhow::{Context, Result, bail};

pub(crate) use messages::name_error;
pub use messages::{after_number, approx, bracketed, short};
pub use presets::{PRESETS, preset};
pub use schema::{
    ConfigFile, ControllerSection, ModelSection, NumberOrList, OutputReferenceSection, PlantSection, ReferenceSection,
    RobustnessSection, SimulationSection, shape_names,
};
pub use setup::{DynController, LawKeys, RobustnessKeys, Setup};
pub use to_toml::to_toml;
pub use validate::{MAX_HISTORY_BYTES, history_bytes, set_stop_below, validate, validate_with, warnings};

/// The largest config file read \[bytes\].
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Reads a config file: only a regular file (a FIFO or a device would block or never end), at most
/// [`MAX_CONFIG_BYTES`], UTF-8 text.
pub fn read_config_file(path: &std::path::Path) -> Result<String> {
    use std::io::Read;
    let shown = path.display();
    let meta = std::fs::metadata(path).with_context(|| format!("cannot read config file {shown}"))?;
    if !meta.is_file() {
        bail!("config file {shown} is not a regular file (a directory, FIFO or device cannot be a config)");
    }
    if meta.len() > MAX_CONFIG_BYTES {
        bail!("config file {shown} has {} bytes: at most {MAX_CONFIG_BYTES} are read", meta.len());
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_CONFIG_BYTES + 1).read_to_end(&mut bytes))
        .with_context(|| format!("cannot read config file {shown}"))?;
    if bytes.len() as u64 > MAX_CONFIG_BYTES {
        bail!("config file {shown} has more than {MAX_CONFIG_BYTES} bytes");
    }
    utf8(bytes, &shown.to_string())
}

fn utf8(bytes: Vec<u8>, origin: &str) -> Result<String> {
    String::from_utf8(bytes).map_err(|e| {
        anyhow::anyhow!(
            "config file {origin} is not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        )
    })
}

/// Parses `text` (named `origin` in errors), applies it over `base` and validates the result: what `--config`
/// does after reading the file.
pub fn load(text: &str, origin: &str, base: &Setup) -> Result<Setup> {
    let setup = load_unchecked(text, origin, base)?;
    validate(&setup)?;
    Ok(setup)
}

/// [`load`] without the validation: for the commands, whose command-line overrides (e.g. `--iterations`) apply
/// before the whole setup is checked ([`validate_with`]).
pub fn load_unchecked(text: &str, origin: &str, base: &Setup) -> Result<Setup> {
    ConfigFile::parse(text, origin)?.apply(base).with_context(|| format!("in config file {origin}"))
}

/// Command-line values that replace the config's, applied before validation; messages about them name the
/// flag rather than the key.
#[derive(Debug, Clone, Copy, Default)]
pub struct Overrides {
    /// `--iterations`, over `[simulation] iterations`.
    pub iterations: Option<usize>,
}

impl Overrides {
    /// Checks the flags' own ranges and sets them on `setup`.
    pub fn apply(&self, setup: &mut Setup) -> Result<()> {
        if let Some(n) = self.iterations {
            if !(1..=1_000_000).contains(&n) {
                bail!("invalid --iterations {n}: must be in 1 ..= 1000000");
            }
            setup.experiment.simulation.iterations = n;
        }
        Ok(())
    }

    /// How messages name the iteration count of `setup`: `--iterations N` or `[simulation] iterations = N`.
    pub fn iterations_label(&self, setup: &Setup) -> String {
        let n = setup.experiment.simulation.iterations;
        if self.iterations.is_some() { format!("--iterations {n}") } else { format!("[simulation] iterations = {n}") }
    }
}

/// [`load`] on the bytes of a file (checked for UTF-8 first), in process: what the fuzz tests call.
#[cfg(test)]
pub fn load_bytes(bytes: &[u8], origin: &str, base: &Setup) -> Result<Setup> {
    load(&utf8(bytes.to_vec(), origin)?, origin, base)
}

/// `message` with every number longer than 24 characters (the parser prints floats in full) in short form.
pub(super) fn shorten_numbers(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        let len = rest[start..].find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(rest.len() - start);
        let token = &rest[start..start + len];
        out.push_str(&rest[..start]);
        match token.parse::<f64>() {
            Ok(v) if len > 24 => out.push_str(&short(v)),
            _ => out.push_str(token),
        }
        rest = &rest[start + len..];
    }
    out.push_str(rest);
    out
}

/// `[section] key` of the assignment that holds byte `offset` of `text` (the last `key =` line at or before
/// it, in the last table header before that), for TOML errors that point into a value.
pub(super) fn key_at(text: &str, offset: usize) -> Option<String> {
    let mut section = String::new();
    let mut key = None;
    let mut at = 0;
    for line in text.split_inclusive('\n') {
        if at > offset {
            break;
        }
        at += line.len();
        let t = line.trim();
        if t.starts_with('[') {
            section = t.trim_start_matches('[').split(']').next().unwrap_or("").trim().to_string();
            key = None;
        } else if let Some((k, _)) = t.split_once('=')
            && !k.trim().is_empty()
            && !k.contains('"')
            && !t.starts_with('#')
        {
            key = Some(k.trim().to_string());
        }
    }
    key.map(|k| if section.is_empty() { k } else { format!("[{section}] {k}") })
}
