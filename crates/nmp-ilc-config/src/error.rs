//! The crate's errors, by layer: [`ConfigError`] (the configuration: a value, key or file refused, a library
//! error met while resolving or validating, with the key it concerns) and [`ExternalPlantError`] (an external
//! plant's spec refused, or the plant not started). `?` joins them (`#[from]`, as the library's
//! [`nmp_ilc::Error`] joins its layers); [`crate::Failure`] maps them to the exit codes.
//!
//! A variant that wraps another error (`#[source]`) displays only its own part: the whole message is the
//! source chain joined by `": "`, as `{:#}` of an `anyhow::Error` prints it (what the front ends show).
//! The module depends on the library only (it is the bottom of the crate, with `crate::keys`).

use std::path::PathBuf;

use thiserror::Error;

/// `Result` with the crate's [`ConfigError`].
pub type Result<T, E = ConfigError> = std::result::Result<T, E>;

/// Everything a config, a preset or a file can be refused for, and the library errors met while resolving
/// and validating one (with the key they concern). Match a variant (`ConfigError::InvalidValue { .. }`);
/// the messages are the variants' own, those with a source completed by its chain.
#[non_exhaustive]
#[derive(Debug, Error)]
pub enum ConfigError {
    /// A value refused by its requirement: `invalid [table] key = value: requirement` (without ` = value`
    /// when the message names the offending entries itself, e.g. a list of the wrong length).
    #[error("invalid [{table}] {key}{}: {requirement}", equals(.value))]
    InvalidValue {
        /// The table (`rig`, `reference.outputs.NAME`).
        table: String,
        /// The key (`seed`, `parameters.k`, `output_poles[0]`).
        key: String,
        /// The value as shown in the message (strings quoted, numbers short), if the message shows it.
        value: Option<String>,
        /// What the value must satisfy (with the numbers it is measured against).
        requirement: String,
    },
    /// A value refused by what it implies with the other keys: `[table] key = value note reason`.
    #[error("[{table}] {key} = {value}{note} {reason}")]
    Refused {
        /// The table.
        table: String,
        /// The key.
        key: String,
        /// The value as shown.
        value: String,
        /// What the value stands for, in parentheses after it (or nothing).
        note: String,
        /// Why it cannot be (naming the other keys and their values).
        reason: String,
    },
    /// A command-line option refused: `invalid --option value: requirement`.
    #[error("invalid {option} {value}: {requirement}")]
    InvalidOption {
        /// The flag (`--iterations`).
        option: &'static str,
        /// Its value as shown.
        value: String,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// Two keys of a table that exclude each other (a key and its alias) are both given.
    #[error(
        "[{table}] gives both {first}{} and {}{second}{}: give one{hint}",
        gloss(.first),
        if *.alias { "its alias " } else { "" },
        gloss(.second)
    )]
    ConflictingKeys {
        /// The table.
        table: String,
        /// The first key.
        first: &'static str,
        /// The other key.
        second: &'static str,
        /// `second` is an alias of `first`.
        alias: bool,
        /// How to choose (`" (c0 puts r - 1 poles at -c0)"`), or nothing.
        hint: &'static str,
    },
    /// Two keys of a table that exclude each other are both given: `[table] a and [table] b are both given`.
    #[error("[{table}] {first} and [{table}] {second} are both given: give one{hint}")]
    BothGiven {
        /// The table.
        table: &'static str,
        /// The first key.
        first: &'static str,
        /// The other key.
        second: &'static str,
        /// What each is for, or nothing.
        hint: &'static str,
    },
    /// A key for one entry given where the plant has several: `[table] key is for one entry; this plant has
    /// N: give list = [..]`.
    #[error("[{table}] {key} is for one {entry}; this plant has {count}: give {list} = [..]")]
    ForOne {
        /// The table.
        table: &'static str,
        /// The key for one entry (`output_unit`).
        key: &'static str,
        /// What an entry is (`output`).
        entry: &'static str,
        /// The plant's entries.
        count: usize,
        /// The key of the list (`output_units`).
        list: &'static str,
    },
    /// `[model] output`, `outputs` or `inputs` without whole model equations.
    #[error(
        "[model] output, outputs and inputs are only taken with whole model equations (coordinates, ... or \
         states, ...)"
    )]
    ModelKeysWithoutEquations,
    /// Keys of the two equations forms (mass-matrix and first-order) are mixed in one table.
    #[error(
        "[{table}] {first} and [{table}] {second} are keys of two forms, the mass-matrix form (coordinates, \
         velocities, mass_matrix, forces) and the first-order form (states, derivatives): use one"
    )]
    MixedForms {
        /// The table (`plant`, `model`).
        table: &'static str,
        /// A key of one form.
        first: &'static str,
        /// A key of the other.
        second: &'static str,
    },
    /// A key the config needs is missing: `[table] key is missing detail`.
    #[error("[{table}] {key} is missing{detail}")]
    MissingKey {
        /// The table.
        table: &'static str,
        /// The missing key.
        key: String,
        /// What needs it (after the key: ` (the first-order form needs ...)`).
        detail: String,
    },
    /// A plant kind given without the keys it needs: `[plant] model = "kind" needs keys`.
    #[error("[plant] model = {model:?} needs {needs}")]
    MissingKeys {
        /// The plant kind (`external`, `equations`).
        model: &'static str,
        /// The keys it needs, as the message lists them.
        needs: &'static str,
    },
    /// Keys of another plant kind: `[table] key is a key of kind note` (several: `are keys`).
    #[error(
        "[{table}] {} {} of {kind}{note}",
        .keys.join(", "),
        if .keys.len() == 1 { "is a key" } else { "are keys" }
    )]
    KeyOfOtherKind {
        /// The table.
        table: &'static str,
        /// The keys given.
        keys: Vec<String>,
        /// The plant kind they belong to (`model = "external"`, `the cart-pole model`).
        kind: &'static str,
        /// Where this config's plant stands (`" (this config's plant is simulated)"`).
        note: String,
    },
    /// A key the chosen law or plant does not take: `[table] key is not a key of owner note`.
    #[error("[{table}] {key} is not a key of {owner}{note}")]
    NotAKeyOf {
        /// The table.
        table: &'static str,
        /// The key given.
        key: String,
        /// What does not take it (`law "paper"`, `model = "external"`).
        owner: String,
        /// The keys it takes.
        note: String,
    },
    /// Keys that only an equations plant takes, given for the cart-pole.
    #[error("{} {} for equations plants{note}", .keys.join(" and "), if .keys.len() == 1 { "is" } else { "are" })]
    ForEquationsPlants {
        /// The keys (with their tables: `[controller] output_poles`).
        keys: Vec<&'static str>,
        /// What the cart-pole takes instead.
        note: &'static str,
    },
    /// An unknown name where a key takes one of a list: `invalid [table] key = "name": must be ...`.
    #[error("invalid [{table}] {key} = {name:?}: must be {}", name_list(.choices, *.one_of))]
    UnknownName {
        /// The table.
        table: String,
        /// The key (`law`, `shape`, `friction_model`).
        key: String,
        /// The name given.
        name: String,
        /// The names it takes.
        choices: Vec<String>,
        /// The message says `one of "a", "b"` (else `"a" or "b"`).
        one_of: bool,
    },
    /// An unknown preset.
    #[error("unknown preset {name:?}; available: {}", .available.join(", "))]
    UnknownPreset {
        /// The name given.
        name: String,
        /// The presets.
        available: Vec<&'static str>,
    },
    /// An unknown law name (outside a config: a command's list of laws).
    #[error("unknown law {name:?}: must be {}", name_list(.choices, true))]
    UnknownLaw {
        /// The name given.
        name: String,
        /// The laws.
        choices: Vec<String>,
    },
    /// A per-output table names no tracked output: `[reference.outputs.NAME]: no tracked output "NAME"`.
    #[error("[{table}]: no tracked output {name:?} (the outputs: {})", .outputs.join(", "))]
    UnknownOutput {
        /// The table (`reference.outputs.NAME`).
        table: String,
        /// The name.
        name: String,
        /// The plant's tracked outputs.
        outputs: Vec<String>,
    },
    /// A name that is not one of the plant's parameters (`[robustness] parameters`, a sweep's `--vary`).
    #[error("{}{name:?} is not a parameter of the plant ({})", key_prefix(*.key), .known.join(", "))]
    NotAParameter {
        /// The key that names it (`[robustness] parameters`), if one does.
        key: Option<&'static str>,
        /// The name.
        name: String,
        /// The plant's parameters.
        known: Vec<String>,
    },
    /// A ratio of a parameter (true = config value x ratio) that is not finite and > 0.
    #[error("invalid ratio {ratio} of parameter {name:?}: must be finite and > 0")]
    InvalidRatio {
        /// The parameter.
        name: String,
        /// The ratio.
        ratio: f64,
    },
    /// A list with the wrong number of values: `[table] key has N values, expected M (one per what)`.
    #[error("[{table}] {key} has {got} value{}, expected {expected} (one per {per})", if *.got == 1 { "" } else { "s" })]
    WrongCount {
        /// The table.
        table: &'static str,
        /// The key.
        key: &'static str,
        /// Values given.
        got: usize,
        /// Values expected.
        expected: usize,
        /// What each value is for (`input`).
        per: &'static str,
    },
    /// The period and the step give too few or too many steps per period.
    #[error(
        "[reference] period_s = {} and [simulation] step_s = {} give {} steps per period: must be 2 ..= {max}",
        short(*.period_s),
        short(*.step_s),
        short(*.steps)
    )]
    StepsPerPeriod {
        /// `[reference] period_s` \[s\].
        period_s: f64,
        /// `[simulation] step_s` \[s\].
        step_s: f64,
        /// Their ratio.
        steps: f64,
        /// The most steps per period.
        max: usize,
    },
    /// The period is not a whole number of steps.
    #[error(
        "[reference] period_s = {} is not a whole number of [simulation] step_s = {} ({} steps)",
        short(*.period_s),
        short(*.step_s),
        short(*.steps)
    )]
    PeriodNotWhole {
        /// `[reference] period_s` \[s\].
        period_s: f64,
        /// `[simulation] step_s` \[s\].
        step_s: f64,
        /// Their ratio.
        steps: f64,
    },
    /// The run would keep more time histories than [`crate::config::MAX_HISTORY_BYTES`].
    #[error(
        "[controller] wait_periods = {wait_periods} with {iterations} and {steps} steps per period ([reference] \
         period_s / [simulation] step_s) makes the run keep {gib} GiB of time histories (in memory and in its CSV \
         files): at most {max_gib} GiB; use fewer iterations, fewer waiting periods or a coarser step"
    )]
    HistoryTooLarge {
        /// `[controller] wait_periods`.
        wait_periods: usize,
        /// The iteration count as named (`--iterations 5`, `[simulation] iterations = 5`).
        iterations: String,
        /// Steps per period.
        steps: f64,
        /// The histories' size, as shown (3 digits) \[GiB\].
        gib: String,
        /// The most allowed \[GiB\].
        max_gib: f64,
    },
    /// The cart-pole's design gives a feedback gain that is not finite.
    #[error("[model] and [controller] c0, rho give a feedback gain {} that is not finite", short(*.gain))]
    NonFiniteGain {
        /// The gain entry.
        gain: f64,
    },
    /// The cart-pole's sampled closed loop is unstable at the step.
    #[error(
        "[controller] c0 = {}, rho = {} with [simulation] step_s = {}: the sampled closed loop (input held over \
         each step) has spectral radius {} >= 1; choose slower poles or a shorter step",
        short(*.c0),
        short(*.rho),
        short(*.step_s),
        short(*.spectral_radius)
    )]
    SampledLoopUnstable {
        /// `[controller] c0` \[1/s\].
        c0: f64,
        /// `[controller] rho` \[1/s\].
        rho: f64,
        /// `[simulation] step_s` \[s\].
        step_s: f64,
        /// The sampled loop's spectral radius.
        spectral_radius: f64,
    },
    /// TOML that does not parse or does not fit the schema (an unknown key, a value of the wrong type):
    /// `origin: key: message`.
    #[error("{origin}: {}{message}", .key.as_ref().map(|k| format!("{k}: ")).unwrap_or_default())]
    Parse {
        /// The file (or `<toml>`, a preset's name).
        origin: String,
        /// The key path where the parser stopped (`plant.cart_mass_kg`), if known.
        key: Option<String>,
        /// The parser's message (numbers in short form).
        message: String,
    },
    /// An input file that cannot be read (missing, no permission).
    #[error("cannot read {noun} {}", .path.display())]
    Unreadable {
        /// What the file is (`config file`).
        noun: &'static str,
        /// The path.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// An input path that is not a regular file (a directory, FIFO or device).
    #[error("{noun} {} is not a regular file (a directory, FIFO or device cannot be a {noun})", .path.display())]
    NotARegularFile {
        /// What the file is.
        noun: &'static str,
        /// The path.
        path: PathBuf,
    },
    /// An input file over its kind's size cap.
    #[error("{noun} {} has {bytes} bytes: at most {cap} ({cap_words}) are read", .path.display())]
    TooLarge {
        /// What the file is.
        noun: &'static str,
        /// The path.
        path: PathBuf,
        /// Its size.
        bytes: u64,
        /// The cap \[bytes\].
        cap: u64,
        /// The cap in words (`1 MiB`).
        cap_words: String,
    },
    /// An input file that grew over its cap while it was read.
    #[error("{noun} {} has more than {cap} bytes ({cap_words})", .path.display())]
    GrewTooLarge {
        /// What the file is.
        noun: &'static str,
        /// The path.
        path: PathBuf,
        /// The cap \[bytes\].
        cap: u64,
        /// The cap in words.
        cap_words: String,
    },
    /// A data file a config refers to whose content is wrong: the file, and the row (1-based, the header is
    /// row 1) and column where it is known.
    #[error("[{table}] {key}: data file {}{}: {problem}", .path.display(), at_row_column(*.row, .column.as_deref()))]
    BadDataFile {
        /// The table of the key that names the file.
        table: &'static str,
        /// The key (`initial_feedforward`).
        key: &'static str,
        /// The file as read (absolute).
        path: PathBuf,
        /// The row (1-based; the header is row 1; a data file of at most 64 MiB has fewer than 2^32 rows).
        row: Option<u32>,
        /// The column by name.
        column: Option<String>,
        /// What is wrong.
        problem: String,
    },
    /// A file that a key names and that cannot be read: `[table] key: ` and why (the source: missing, not a
    /// regular file, over the cap).
    #[error("[{table}] {key}")]
    ReferencedFile {
        /// The table of the key.
        table: &'static str,
        /// The key.
        key: &'static str,
        /// Why the file cannot be read.
        #[source]
        source: Box<ConfigError>,
    },
    /// A file a campaign was started with that has changed since (its SHA-256 differs): resuming or merging
    /// would mix results of two inputs.
    #[error(
        "{key}: file {} has changed since the campaign started (SHA-256 {now}, was {then}): restore it or start a new campaign",
        .path.display()
    )]
    ChangedFile {
        /// The key that names it (`[controller] initial_feedforward`).
        key: String,
        /// The file.
        path: PathBuf,
        /// Its SHA-256 when the campaign started.
        then: String,
        /// Its SHA-256 now (or `unreadable`).
        now: String,
    },
    /// A config file that is not UTF-8 text.
    #[error("config file {origin} is not UTF-8 text (invalid byte at offset {offset})")]
    NotUtf8 {
        /// The file.
        origin: String,
        /// The offset of the first invalid byte.
        offset: usize,
    },
    /// A library error that passes through unchanged (its message is the library's).
    #[error(transparent)]
    Library(#[from] nmp_ilc::Error),
    /// A library error met in a table: `[table]: message`.
    #[error("[{table}]")]
    InTable {
        /// The table whose values the library refused.
        table: String,
        /// The library's error.
        #[source]
        source: Box<nmp_ilc::Error>,
    },
    /// A library error about a value: `invalid [table] key = value: message`.
    #[error("invalid [{table}] {key} = {value}")]
    InvalidWith {
        /// The table.
        table: &'static str,
        /// The key.
        key: &'static str,
        /// The value as shown.
        value: String,
        /// The library's error.
        #[source]
        source: Box<nmp_ilc::Error>,
    },
    /// A library error about several keys together: `keys: message` (`[plant] equations linearized at
    /// equilibrium_state, equilibrium_input: ...`).
    #[error("{keys}")]
    AtKeys {
        /// The keys concerned, with their values where the message shows them.
        keys: String,
        /// The library's error.
        #[source]
        source: Box<nmp_ilc::Error>,
    },
    /// A library error naming a parameter of an equations table: `[table] message` (the library's message
    /// starts with the parameter; no `:` between).
    #[error("[{table}] {error}")]
    ParameterIn {
        /// The table (`plant`, `model`).
        table: &'static str,
        /// The library's error (its text is part of this message, hence not a `#[source]`).
        error: Box<nmp_ilc::Error>,
    },
    /// The square design of a multi-input equations plant failed: `[plant] equations, outputs = [..], ...:
    /// message`.
    #[error(
        "[plant] equations, outputs = [{}], equilibrium_state, equilibrium_input and [controller] \
         c0/output_poles, rho",
        .outputs.join(", ")
    )]
    SquareDesign {
        /// The model's tracked outputs.
        outputs: Vec<String>,
        /// Why.
        #[source]
        source: Box<ConfigError>,
    },
    /// An error in a config file: `in config file origin: ...`.
    #[error("in config file {origin}")]
    InConfigFile {
        /// The file (or `<toml>`).
        origin: String,
        /// The error.
        #[source]
        source: Box<ConfigError>,
    },
    /// An error in a preset's own config: `preset name: ...`.
    #[error("preset {name}")]
    InPreset {
        /// The preset.
        name: String,
        /// The error.
        #[source]
        source: Box<ConfigError>,
    },
    /// An external plant's spec refused, or the plant not started.
    #[error(transparent)]
    External(#[from] ExternalPlantError),
    /// An internal inconsistency of the crate's own tables (a config field of another kind than its
    /// description, a parameter row without its field, a setup of another plant kind than asked): not
    /// reachable from input.
    #[error("{0}")]
    Message(String),
}

/// The external-plant layer: its spec refused (`[plant]` or the `--plant-*` flags), or the plant not started
/// (what [`crate::external::ExternalSpec::open`] returns). What the plant reports during a run is the
/// library's [`nmp_ilc::PlantError`].
#[non_exhaustive]
#[derive(Debug, Error)]
pub enum ExternalPlantError {
    /// A protocol other than 1 and 2.
    #[error("invalid {key} {protocol}: must be 1 (hello 1) or 2 (hello 2, the plant answers with its capabilities)")]
    InvalidProtocol {
        /// The key or flag (`[plant] protocol =`, `--plant-protocol`).
        key: String,
        /// The protocol given.
        protocol: u32,
    },
    /// An empty command (no program).
    #[error("invalid {key}: the command is empty (give the program and its arguments)")]
    EmptyCommand {
        /// The key or flag (`[plant] command`, `--plant-command`).
        key: String,
    },
    /// An address that is not `HOST:PORT`.
    #[error("invalid {key} {address:?}: must be HOST:PORT with a port in 0 ..= 65535 (e.g. 127.0.0.1:5000)")]
    InvalidAddress {
        /// The key or flag.
        key: String,
        /// The address given.
        address: String,
    },
    /// A timeout outside \[1e-6, 1e6\] s.
    #[error("invalid {key} {}: must be in [1e-6, 1e6] s", short(*.timeout_s))]
    InvalidTimeout {
        /// The key or flag.
        key: String,
        /// The timeout given \[s\].
        timeout_s: f64,
    },
    /// The plant could not be started or connected to, or its `hello` was not answered (the library's
    /// plant failure at sample 0, its message unchanged).
    #[error(transparent)]
    NotStarted(nmp_ilc::Error),
}

/// ` = value`, or nothing.
fn equals(value: &Option<String>) -> String {
    value.as_ref().map(|v| format!(" = {v}")).unwrap_or_default()
}

/// What a key of a conflict stands for, after its name (the learning gain and rate), or nothing.
fn gloss(key: &str) -> &'static str {
    match key {
        "learning_gain" => " (k_l, single input)",
        "learning_rate" => " (kappa = k_l b0 [1/s])",
        _ => "",
    }
}

/// `one of "a", "b", "c"`, or `"a", "b" or "c"`.
fn name_list(names: &[String], one_of: bool) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
    match (one_of, quoted.split_last()) {
        (true, _) | (false, None) => format!("one of {}", quoted.join(", ")),
        (false, Some((last, []))) => last.clone(),
        (false, Some((last, rest))) => format!("{} or {last}", rest.join(", ")),
    }
}

/// `invalid key: ` before a message, or nothing.
/// ` (row 3, column v)`, ` (row 3)`, ` (column v)` or nothing.
fn at_row_column(row: Option<u32>, column: Option<&str>) -> String {
    match (row, column) {
        (Some(r), Some(c)) => format!(" (row {r}, column {c})"),
        (Some(r), None) => format!(" (row {r})"),
        (None, Some(c)) => format!(" (column {c})"),
        (None, None) => String::new(),
    }
}

fn key_prefix(key: Option<&str>) -> String {
    key.map(|k| format!("invalid {k}: ")).unwrap_or_default()
}

fn short(v: f64) -> String {
    nmp_ilc::short_number(v)
}

impl ConfigError {
    /// `invalid [table] key = value: requirement`.
    pub fn invalid(
        table: impl Into<String>,
        key: impl Into<String>,
        value: impl std::fmt::Display,
        requirement: impl Into<String>,
    ) -> Self {
        Self::InvalidValue {
            table: table.into(),
            key: key.into(),
            value: Some(value.to_string()),
            requirement: requirement.into(),
        }
    }

    /// `invalid [table] key: requirement` (the requirement names the offending entries).
    pub fn invalid_entries(table: impl Into<String>, key: impl Into<String>, requirement: impl Into<String>) -> Self {
        Self::InvalidValue { table: table.into(), key: key.into(), value: None, requirement: requirement.into() }
    }

    /// An unknown `name` of `[table] key`, which takes one of `names`.
    pub fn unknown_name(table: &str, key: &str, name: &str, names: &[&str], one_of: bool) -> Self {
        Self::UnknownName {
            table: table.into(),
            key: key.into(),
            name: name.into(),
            choices: names.iter().map(|n| n.to_string()).collect(),
            one_of,
        }
    }

    /// The library error `source` met in `[table]`.
    pub fn in_table(table: impl Into<String>, source: nmp_ilc::Error) -> Self {
        Self::InTable { table: table.into(), source: Box::new(source) }
    }

    /// This error in the config file `origin`.
    pub fn in_config_file(self, origin: &str) -> Self {
        Self::InConfigFile { origin: origin.into(), source: Box::new(self) }
    }

    /// The whole message: this error's and its sources', joined by `": "` (as `{:#}` of an `anyhow::Error`).
    pub fn message(&self) -> String {
        let mut text = self.to_string();
        let mut source = std::error::Error::source(self);
        while let Some(s) = source {
            text.push_str(": ");
            text.push_str(&s.to_string());
            source = s.source();
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Failure;
    use crate::config::{ConfigFile, Setup, preset};

    fn apply(text: &str) -> Result<Setup> {
        ConfigFile::parse(text, "f.toml")?.apply(&preset("paper")?)
    }

    /// Each layer's errors come out as that variant with its fields, and their exit codes through `Failure`.
    #[test]
    fn errors_come_out_by_layer_with_their_fields_and_exit_codes() {
        // A value refused: the table, key and value.
        let e = apply("[rig]\nseed = -1\n").unwrap_err();
        assert!(
            matches!(&e, ConfigError::InvalidValue { table, key, value: Some(v), .. }
                if table == "rig" && key == "seed" && v == "-1"),
            "{e:?}"
        );
        assert_eq!(e.to_string(), "invalid [rig] seed = -1: must be an integer >= 0");
        assert_eq!(Failure::from(e).exit_code(), 2);
        // Conflicting keys, a missing key, an unknown name with its choices.
        let e = apply("[reference]\npeak_to_peak = 1.0\npeak_to_peak_m = 1.0\n").unwrap_err();
        assert!(matches!(&e, ConfigError::ConflictingKeys { first: "peak_to_peak", alias: true, .. }), "{e:?}");
        let e = apply("[controller]\nlaw = \"fastest\"\n").unwrap_err();
        assert!(
            matches!(&e, ConfigError::UnknownName { key, name, choices, .. }
                if key == "law" && name == "fastest" && choices.iter().any(|c| c == "paper")),
            "{e:?}"
        );
        let e = preset("no-such-preset").unwrap_err();
        assert!(matches!(&e, ConfigError::UnknownPreset { name, .. } if name == "no-such-preset"), "{e:?}");
        // A TOML error, with its origin and key path; in a config file, the context layer with its source.
        let e = ConfigFile::parse("[plant]\nno_such_key = 1\n", "f.toml").unwrap_err();
        assert!(matches!(&e, ConfigError::Parse { origin, .. } if origin == "f.toml"), "{e:?}");
        let e = crate::config::load("[rig]\nseed = -1\n", "f.toml", &preset("paper").unwrap()).unwrap_err();
        match &e {
            ConfigError::InConfigFile { origin, source } => {
                assert_eq!(origin, "f.toml");
                assert!(matches!(**source, ConfigError::InvalidValue { .. }), "{source:?}");
            }
            other => panic!("expected the config-file layer, got {other:?}"),
        }
        assert_eq!(e.to_string(), "in config file f.toml");
        assert_eq!(e.message(), "in config file f.toml: invalid [rig] seed = -1: must be an integer >= 0");
        assert_eq!(
            format!("{:#}", anyhow::Error::from(e)),
            "in config file f.toml: invalid [rig] seed = -1: must be an integer >= 0"
        );
        // A file refused keeps its io::Error as the source.
        let e = crate::files::read_input(std::path::Path::new("/no/such/file.toml"), crate::files::InputKind::Config)
            .unwrap_err();
        assert!(matches!(&e, ConfigError::Unreadable { noun: "config file", .. }), "{e:?}");
        assert!(std::error::Error::source(&e).is_some_and(|s| s.is::<std::io::Error>()), "{e:?}");
        assert_eq!(Failure::from(e).exit_code(), 2);
        // An external plant spec with an empty command: the external-plant layer, exit 2; a plant that cannot
        // be started: exit 4 (nothing was run).
        let spec = crate::external::ExternalSpec {
            source: crate::external::PlantSource::Command(Vec::new()),
            timeout_s: 1.0,
            protocol: 1,
        };
        let e =
            spec.validate(["--plant-command", "--plant-connect", "--plant-timeout-s", "--plant-protocol"]).unwrap_err();
        assert!(matches!(&e, ExternalPlantError::EmptyCommand { key } if key == "--plant-command"), "{e:?}");
        assert_eq!(Failure::from(ConfigError::from(e)).exit_code(), 2);
        let e = apply("[plant]\nmodel = \"external\"\ncommand = []\n").unwrap_err();
        assert!(matches!(&e, ConfigError::External(ExternalPlantError::EmptyCommand { .. })), "{e:?}");
        let spec = crate::external::ExternalSpec {
            source: crate::external::PlantSource::Command(vec!["/no/such/plant-program".into()]),
            timeout_s: 1.0,
            protocol: 1,
        };
        let e = spec.open(0.01, &["x".into()]).unwrap_err();
        assert!(matches!(&e, ExternalPlantError::NotStarted(nmp_ilc::Error::Plant(_))), "{e:?}");
        assert_eq!(Failure::from(e).exit_code(), 4);
        // A library design error keeps its nmp_ilc::Error::Design source: c0 = q1 of the model.
        let q1 = nmp_ilc::CartPoleParameters::PAPER.q1();
        let e = crate::config::load(&format!("[controller]\nc0 = {q1}\n"), "f.toml", &preset("paper").unwrap())
            .unwrap_err();
        assert!(matches!(&e, ConfigError::Refused { table, key, .. } if table == "controller" && key == "c0"), "{e:?}");
        let mut s = preset("paper").unwrap();
        s.simulation.step_s = 0.0;
        let e = crate::config::validate(&s).unwrap_err();
        assert!(matches!(&e, ConfigError::InvalidValue { table, key, .. } if table == "simulation" && key == "step_s"));
        let e: ConfigError =
            nmp_ilc::CartPoleNormalForm::new(nmp_ilc::CartPoleParameters::PAPER, q1).unwrap_err().into();
        assert!(matches!(&e, ConfigError::Library(nmp_ilc::Error::Design(_))), "{e:?}");
        let e = ConfigError::in_table(
            "controller",
            nmp_ilc::CartPoleNormalForm::new(nmp_ilc::CartPoleParameters::PAPER, q1).unwrap_err(),
        );
        assert!(
            std::error::Error::source(&e)
                .and_then(|s| s.downcast_ref::<Box<nmp_ilc::Error>>())
                .is_some_and(|s| matches!(**s, nmp_ilc::Error::Design(nmp_ilc::DesignError::SingularTransform { .. }))),
            "{e:?}"
        );
        assert!(e.message().starts_with("[controller]: c0 = "), "{}", e.message());
        assert_eq!(Failure::from(e).exit_code(), 2);
    }
}
