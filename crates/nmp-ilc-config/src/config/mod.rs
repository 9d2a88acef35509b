//! The TOML configuration: every key optional (the preset's value when missing), unknown keys rejected,
//! values checked with errors that name the key and the value.
//!
//! This module is the facade (the paths the CLI and the Python bindings use) and reads config files; its
//! submodules are layered, each importing only from the ones before it (no import cycle: `scripts/module-graph`):
//! `schema` (the tables as written) <- `setup` (the resolved [`Setup`]) <- `parameters` (the true plant's named
//! parameters), `resolve` ([`ConfigFile::apply`]), `running` (running a setup) <- `validate`, `to_toml`,
//! `presets`. Below `schema` is `crate::messages`;
//! `crate::equations` and `crate::external` sit between `schema` and `setup`, `crate::rig` on `setup`.

mod parameters;
mod presets;
mod resolve;
mod running;
pub(crate) mod schema;
pub(crate) mod setup;
mod to_toml;
mod validate;

#[cfg(test)]
mod tests;

pub use crate::error::{ConfigError, Result};

pub use crate::messages::{after_number, approx, bracketed, short};
pub use parameters::{CART_POLE_PARAMETERS, CartPoleParameter, NamedParameter, SweepDraw};
pub use presets::{PRESETS, preset};
pub use resolve::{DEFAULT_GROWTH_FACTOR, INITIAL_FEEDFORWARD_KEY, check_growth_factor};
pub use schema::{
    ConfigFile, ControllerSection, ModelSection, NameOrFile, NumberOrList, OutputReferenceSection, PlantSection,
    ReferenceSection, RobustnessSection, SimulationSection, shape_names,
};
pub use setup::{DynController, LawKeys, PlantSetup, RobustnessKeys, Setup};
pub use to_toml::to_toml;
pub use validate::{
    MAX_HISTORY_BYTES, Overrides, check_gain_of, history_bytes, set_stop_below, validate, validate_with, warnings,
};

/// The largest config file read \[bytes\] (the table: [`crate::files::InputKind::max_bytes`]).
pub const MAX_CONFIG_BYTES: u64 = crate::files::InputKind::Config.max_bytes();

/// Reads a config file: only a regular file (a FIFO or a device would block or never end), at most
/// [`MAX_CONFIG_BYTES`], UTF-8 text ([`crate::files::read_input`]).
pub fn read_config_file(path: &std::path::Path) -> Result<String> {
    let bytes = crate::files::read_input(path, crate::files::InputKind::Config)?;
    utf8(bytes, &path.display().to_string())
}

fn utf8(bytes: Vec<u8>, origin: &str) -> Result<String> {
    String::from_utf8(bytes)
        .map_err(|e| ConfigError::NotUtf8 { origin: origin.to_string(), offset: e.utf8_error().valid_up_to() })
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
    ConfigFile::parse(text, origin)?.apply(base).map_err(|e| e.in_config_file(origin))
}

/// Reads the config file `path` ([`read_config_file`]) and applies it over `base`, its relative file paths
/// taken from its folder, without the validation (as [`load_unchecked`]).
pub fn load_file_unchecked(path: &std::path::Path, base: &Setup) -> Result<Setup> {
    let text = read_config_file(path)?;
    let origin = path.display().to_string();
    let folder = path.parent().map(|p| if p.as_os_str().is_empty() { std::path::Path::new(".") } else { p });
    ConfigFile::parse(&text, &origin)?.in_folder(folder).apply(base).map_err(|e| e.in_config_file(&origin))
}

/// [`load`] on the bytes of a file (checked for UTF-8 first), in process: what the fuzz tests call.
#[cfg(test)]
pub fn load_bytes(bytes: &[u8], origin: &str, base: &Setup) -> Result<Setup> {
    load(&utf8(bytes.to_vec(), origin)?, origin, base)
}
