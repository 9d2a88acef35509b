//! The config file's tables as written: every key optional, unknown keys rejected (serde), the whole file
//! parsed with errors that name the key ([`ConfigFile::parse`]), and which keys a table gives. Their resolution
//! over a base setup is `ConfigFile::apply` (in `config::resolve`).

use std::collections::BTreeMap;

use crate::error::{ConfigError, Result};
use nmp_ilc::{LawSpec, ReferenceShape};
use serde::Deserialize;

use crate::messages::short;

/// A number, or a list of numbers (e.g. `equilibrium_input = 0.0` or `[1.0, 0.0]`); another type is an error
/// that says what is expected (`a number, or a list of numbers, one per input`).
#[derive(Debug, Clone, PartialEq)]
pub enum NumberOrList {
    /// One value.
    One(f64),
    /// One value per entry.
    Many(Vec<f64>),
}

/// What a [`NumberOrList`] holds, for its errors.
const NUMBER_OR_LIST: &str = "a number, or a list of numbers, one per input";

impl<'de> Deserialize<'de> for NumberOrList {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = NumberOrList;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(NUMBER_OR_LIST)
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Self::Value, E> {
                Ok(NumberOrList::One(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Self::Value, E> {
                Ok(NumberOrList::One(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Self::Value, E> {
                Ok(NumberOrList::One(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut values = Vec::new();
                while let Some(ListNumber(v)) = seq.next_element()? {
                    values.push(v);
                }
                Ok(NumberOrList::Many(values))
            }
        }
        /// An entry of the list, whose error says what the list holds.
        struct ListNumber(f64);
        impl<'de> Deserialize<'de> for ListNumber {
            fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                deserializer.deserialize_any(Entry)
            }
        }
        struct Entry;
        impl serde::de::Visitor<'_> for Entry {
            type Value = ListNumber;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "{NUMBER_OR_LIST} (a number in the list)")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Self::Value, E> {
                Ok(ListNumber(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Self::Value, E> {
                Ok(ListNumber(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Self::Value, E> {
                Ok(ListNumber(v as f64))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// `[plant]`: the true plant.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    pub cart_mass_kg: Option<f64>,
    pub pendulum_mass_kg: Option<f64>,
    pub gravity_m_s2: Option<f64>,
    pub pendulum_length_m: Option<f64>,
    pub initial_state: Option<Vec<f64>>,
    pub disturbance_amplitude_n: Option<f64>,
    pub disturbance_frequency_hz: Option<f64>,
    pub coulomb_friction_n: Option<f64>,
    pub viscous_friction_n_s_per_m: Option<f64>,
    pub coulomb_smoothing_m_s: Option<f64>,
    /// `"cart-pole"` (eq. (2), the keys above) or `"equations"` (the keys below).
    pub model: Option<String>,
    pub coordinates: Option<Vec<String>>,
    pub velocities: Option<Vec<String>>,
    pub states: Option<Vec<String>>,
    pub derivatives: Option<Vec<String>>,
    pub parameters: Option<BTreeMap<String, f64>>,
    pub mass_matrix: Option<Vec<Vec<String>>>,
    pub forces: Option<Vec<String>>,
    pub disturbance: Option<Vec<String>>,
    pub output: Option<String>,
    /// Several tracked outputs (instead of `output`), as many as `inputs`.
    pub outputs: Option<Vec<String>>,
    /// Names of the tracked outputs (default: the expression where it is a plain name, else y1, y2, ..).
    pub output_names: Option<Vec<String>>,
    /// The input names (default `["u"]`).
    pub inputs: Option<Vec<String>>,
    pub output_unit: Option<String>,
    pub input_unit: Option<String>,
    /// Per output / per input units (instead of `output_unit` / `input_unit`).
    pub output_units: Option<Vec<String>>,
    pub input_units: Option<Vec<String>>,
    pub excursion: Option<Vec<String>>,
    pub equilibrium_state: Option<Vec<f64>>,
    /// A number (one input) or a list of one value per input.
    pub equilibrium_input: Option<NumberOrList>,
    pub friction_model: Option<String>,
    /// An equations plant (mass-matrix form): exact Coulomb friction `level sgn(q')` on one coordinate.
    pub coulomb_friction: Option<CoulombFrictionSection>,
    /// model = "external": the program and its arguments (the external-plant protocol over stdin/stdout).
    pub command: Option<Vec<String>>,
    /// model = "external": `HOST:PORT` of a plant listening on TCP (instead of `command`).
    pub connect: Option<String>,
    /// model = "external": seconds to wait for each answer (default 10).
    pub timeout_s: Option<f64>,
    /// model = "external": the protocol of `hello`, 1 (default) or 2 (the plant answers with its
    /// capabilities).
    pub protocol: Option<i64>,
}

/// `[plant] coulomb_friction = { coordinate = "x", level = 0.5 }`: Coulomb friction on a coordinate of an
/// equations plant in the mass-matrix form (`level` in the coordinate's force unit).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoulombFrictionSection {
    /// The coordinate's name.
    pub coordinate: String,
    /// `F_c` (> 0).
    pub level: f64,
}

impl PlantSection {
    /// The keys of `model = "external"` given in this section.
    pub(super) fn external_keys_given(&self) -> Vec<&'static str> {
        [
            ("command", self.command.is_some()),
            ("connect", self.connect.is_some()),
            ("timeout_s", self.timeout_s.is_some()),
            ("protocol", self.protocol.is_some()),
        ]
        .into_iter()
        .filter(|g| g.1)
        .map(|g| g.0)
        .collect()
    }
}

/// `[model]`: nominal parameters of the controller; a missing key takes the plant's value.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSection {
    pub cart_mass_kg: Option<f64>,
    pub pendulum_mass_kg: Option<f64>,
    pub gravity_m_s2: Option<f64>,
    pub pendulum_length_m: Option<f64>,
    pub parameters: Option<BTreeMap<String, f64>>,
    pub coordinates: Option<Vec<String>>,
    pub velocities: Option<Vec<String>>,
    pub states: Option<Vec<String>>,
    pub derivatives: Option<Vec<String>>,
    pub mass_matrix: Option<Vec<Vec<String>>>,
    pub forces: Option<Vec<String>>,
    pub output: Option<String>,
    pub outputs: Option<Vec<String>>,
    pub inputs: Option<Vec<String>>,
}

impl ModelSection {
    /// The cart-pole keys given.
    pub fn cart_pole_keys_given(&self) -> Vec<&'static str> {
        [
            ("cart_mass_kg", self.cart_mass_kg.is_some()),
            ("pendulum_mass_kg", self.pendulum_mass_kg.is_some()),
            ("gravity_m_s2", self.gravity_m_s2.is_some()),
            ("pendulum_length_m", self.pendulum_length_m.is_some()),
        ]
        .into_iter()
        .filter(|g| g.1)
        .map(|g| g.0)
        .collect()
    }

    /// The equations keys given, in the table's order.
    pub(super) fn equations_keys_given(&self) -> Vec<&'static str> {
        [
            ("parameters", self.parameters.is_some()),
            ("coordinates", self.coordinates.is_some()),
            ("velocities", self.velocities.is_some()),
            ("states", self.states.is_some()),
            ("derivatives", self.derivatives.is_some()),
            ("mass_matrix", self.mass_matrix.is_some()),
            ("forces", self.forces.is_some()),
            ("output", self.output.is_some()),
            ("outputs", self.outputs.is_some()),
            ("inputs", self.inputs.is_some()),
        ]
        .into_iter()
        .filter(|g| g.1)
        .map(|g| g.0)
        .collect()
    }
}

/// A choice by name, or a file: `"model-inverse"` or `{ file = "v.csv" }` (e.g. `initial_feedforward`); another
/// type, or a table with another key, is an error that says what is expected.
#[derive(Debug, Clone, PartialEq)]
pub enum NameOrFile {
    /// A name.
    Name(String),
    /// A file's path as written (relative paths are the config file's folder's).
    File(String),
}

/// What a [`NameOrFile`] holds, for its errors.
const NAME_OR_FILE: &str = "a name, or a table { file = \"path\" }";

impl<'de> Deserialize<'de> for NameOrFile {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = NameOrFile;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(NAME_OR_FILE)
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Self::Value, E> {
                Ok(NameOrFile::Name(v.to_string()))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut file = None;
                while let Some(key) = map.next_key::<String>()? {
                    if key != "file" {
                        return Err(serde::de::Error::unknown_field(&key, &["file"]));
                    }
                    if file.is_some() {
                        return Err(serde::de::Error::duplicate_field("file"));
                    }
                    file = Some(map.next_value::<String>()?);
                }
                file.map(NameOrFile::File).ok_or_else(|| serde::de::Error::missing_field("file"))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// `[controller]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    pub c0: Option<f64>,
    pub rho: Option<f64>,
    pub learning_gain: Option<f64>,
    /// kappa [1/s] of the paper/naive laws, `v <- v + kappa D^-1 psi` (any number of inputs).
    pub learning_rate: Option<f64>,
    pub wait_periods: Option<i64>,
    pub law: Option<String>,
    /// `"zero"`, `"model-inverse"` or `{ file = "v.csv" }` (one period of v, [`crate::feedforward`]).
    pub initial_feedforward: Option<NameOrFile>,
    pub gamma: Option<f64>,
    pub max_harmonic: Option<i64>,
    pub regularization: Option<f64>,
    pub forgetting: Option<f64>,
    pub max_step_ratio: Option<f64>,
    pub backtracking: Option<f64>,
    pub nominal_map: Option<String>,
    pub weight: Option<f64>,
    pub order: Option<i64>,
    pub cutoff_hz: Option<f64>,
    pub perturbation_scale: Option<f64>,
    /// The r - 1 roots of y's polynomial: numbers or [re, im] pairs (instead of c0); for several outputs a
    /// table of such lists by output name.
    pub output_poles: Option<toml::Value>,
}

/// `[reference]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSection {
    pub shape: Option<String>,
    pub period_s: Option<f64>,
    /// The peak-to-peak amplitude, in the tracked output's unit.
    pub peak_to_peak: Option<f64>,
    /// Alias of `peak_to_peak` (its name before issue 17).
    pub peak_to_peak_m: Option<f64>,
    pub transition_s: Option<f64>,
    /// Every output's reference is r(t - delay_s) \[s\] (default 0).
    pub delay_s: Option<f64>,
    /// `[reference.outputs.NAME]`: one tracked output's overrides (square plants).
    pub outputs: Option<std::collections::BTreeMap<String, OutputReferenceSection>>,
}

/// `[reference.outputs.NAME]`: shape, peak_to_peak, transition_s, delay_s for one output (the period is common).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputReferenceSection {
    pub shape: Option<String>,
    pub peak_to_peak: Option<f64>,
    /// Alias of `peak_to_peak` (as in `[reference]`).
    pub peak_to_peak_m: Option<f64>,
    pub transition_s: Option<f64>,
    pub delay_s: Option<f64>,
    /// Refused with a message: the period is common to all outputs.
    pub period_s: Option<f64>,
}

impl OutputReferenceSection {
    /// The overrides, checked (the ranges are checked again when the references are built).
    pub fn parse(&self, name: &str) -> Result<nmp_ilc::OutputReference> {
        let table = format!("reference.outputs.{name}");
        if let Some(t) = self.period_s {
            return Err(ConfigError::Refused {
                table,
                key: "period_s".into(),
                value: short(t),
                note: String::new(),
                reason: "is not allowed: one period T ([reference] period_s) for all outputs".into(),
            });
        }
        if self.peak_to_peak.is_some() && self.peak_to_peak_m.is_some() {
            return Err(ConfigError::ConflictingKeys {
                table,
                first: "peak_to_peak",
                second: "peak_to_peak_m",
                alias: true,
                hint: "",
            });
        }
        let shape = match &self.shape {
            None => None,
            Some(s) => Some(ReferenceShape::from_name(s).ok_or_else(|| unknown_shape(&table, s))?),
        };
        let peak_to_peak = self.peak_to_peak.or(self.peak_to_peak_m);
        if let Some(a) = peak_to_peak
            && !(a.is_finite() && a.abs() <= 1e6)
        {
            return Err(ConfigError::invalid(table, "peak_to_peak", short(a), "must be finite, |.| <= 1e6"));
        }
        if let Some(t) = self.transition_s
            && !(t.is_finite() && t > 0.0)
        {
            return Err(ConfigError::invalid(table, "transition_s", short(t), "must be finite and > 0"));
        }
        if let Some(d) = self.delay_s
            && !(d.is_finite() && d.abs() <= 1e6)
        {
            return Err(ConfigError::invalid(table, "delay_s", short(d), "must be finite, |.| <= 1e6 s"));
        }
        Ok(nmp_ilc::OutputReference { shape, peak_to_peak, transition_s: self.transition_s, delay_s: self.delay_s })
    }
}

/// `[simulation]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    pub step_s: Option<f64>,
    pub substeps: Option<i64>,
    pub iterations: Option<i64>,
    /// The limit on the plant's excursion (the design region).
    pub max_excursion: Option<f64>,
    /// Alias of `max_excursion` (its name before issue 17).
    pub max_angle_rad: Option<f64>,
    /// Stop a case, converged, once ||x_e||_T falls below this \[output unit\].
    pub stop_below_m: Option<f64>,
    /// Stop, diverged, once ||x_e||_T exceeds this factor times its best iteration's.
    pub growth_factor: Option<f64>,
}

/// `[robustness]`: the uncertain parameters of `robustness` and `compare --corners`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustnessSection {
    /// Names of the true plant's parameters varied at the corners (cart-pole: m_c, m_p, l).
    pub parameters: Option<Vec<String>>,
    /// Relative spread of the corners, in (0, 1).
    pub spread: Option<f64>,
}

/// `[rig]`: every key optional, all off by default (applied over the rig's effects by `RigSection::apply`,
/// in [`crate::rig`]).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigSection {
    /// Seed of the noise generator.
    pub seed: Option<i64>,
    /// The input reaches the plant this many control periods late.
    pub delay_samples: Option<i64>,
    /// Quantization step per state (0: exact).
    pub quantization: Option<Vec<f64>>,
    /// Noise standard deviation per state.
    pub noise_std: Option<Vec<f64>>,
    /// `"measured"` | `"difference"`.
    pub velocity_estimate: Option<String>,
    /// Cut-off of the low-pass on differenced rates \[Hz\] (0: none).
    pub velocity_filter_hz: Option<f64>,
    /// |u| limit, in the input's unit (0: none); a list: one per input.
    pub input_limit: Option<toml::Value>,
}

/// A whole config file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    #[serde(default)]
    pub plant: PlantSection,
    #[serde(default)]
    pub model: ModelSection,
    #[serde(default)]
    pub controller: ControllerSection,
    #[serde(default)]
    pub reference: ReferenceSection,
    #[serde(default)]
    pub simulation: SimulationSection,
    #[serde(default)]
    pub robustness: RobustnessSection,
    #[serde(default)]
    pub rig: RigSection,
    /// The folder that relative file paths in this config are relative to: the config file's (None: the
    /// working folder, for a config given as text).
    #[serde(skip)]
    pub folder: Option<std::path::PathBuf>,
}

impl ConfigFile {
    /// This config with relative file paths taken from `folder` (the config file's).
    pub fn in_folder(mut self, folder: Option<&std::path::Path>) -> Self {
        self.folder = folder.map(std::path::Path::to_path_buf);
        self
    }

    /// Parses TOML text; `origin` names the file in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| {
            let message = shorten_numbers(&e.to_string());
            let key = e.span().and_then(|span| key_at(text, span.start));
            ConfigError::Parse { origin: origin.to_string(), key, message: message.trim_end().to_string() }
        })
    }
}

impl ControllerSection {
    /// The law-specific keys of [`LawSpec::DESCRIPTIONS`] and whether the file gives them (`learning_gain`
    /// is a key of every setup).
    pub(super) fn law_keys_given(&self) -> Vec<(&'static str, bool)> {
        LawSpec::all_keys()
            .into_iter()
            .filter(|k| k.name != "learning_gain")
            .map(|k| (k.name, self.law_key(k.name).is_some()))
            .collect()
    }

    /// The value of the law key `name` as the file gives it. The only per-key list here is this mirror of
    /// the serde fields (serde needs them); kinds, ranges, defaults and docs come from the descriptions, and a
    /// unit test checks every described key has its field.
    pub(super) fn law_key(&self, name: &str) -> Option<Given<'_>> {
        let real = |x: Option<f64>| x.map(Given::Real);
        match name {
            "gamma" => real(self.gamma),
            "regularization" => real(self.regularization),
            "forgetting" => real(self.forgetting),
            "max_step_ratio" => real(self.max_step_ratio),
            "backtracking" => real(self.backtracking),
            "weight" => real(self.weight),
            "cutoff_hz" => real(self.cutoff_hz),
            "perturbation_scale" => real(self.perturbation_scale),
            "learning_rate" => real(self.learning_rate),
            "max_harmonic" => self.max_harmonic.map(Given::Count),
            "order" => self.order.map(Given::Count),
            "nominal_map" => self.nominal_map.as_deref().map(Given::Text),
            _ => None,
        }
    }
}

/// A law key's value as the file gives it.
#[derive(Debug, Clone, Copy)]
pub(super) enum Given<'a> {
    Real(f64),
    Count(i64),
    Text(&'a str),
}

/// Every reference shape's config name, quoted, joined by `sep` (from [`ReferenceShape::ALL`]).
pub fn shape_names(sep: &str) -> String {
    ReferenceShape::ALL.iter().map(|s| format!("{:?}", s.name())).collect::<Vec<_>>().join(sep)
}

/// `invalid [table] shape = "name": must be one of` the shapes.
pub(crate) fn unknown_shape(table: &str, name: &str) -> ConfigError {
    let names: Vec<&str> = ReferenceShape::ALL.iter().map(|s| s.name()).collect();
    ConfigError::unknown_name(table, "shape", name, &names, true)
}

pub(super) fn set<T: Copy>(target: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *target = v;
    }
}

pub(super) fn count(section: &str, key: &str, value: i64, min: i64) -> Result<usize> {
    if value < min || value > 1_000_000 {
        return Err(ConfigError::invalid(section, key, value, format!("must be an integer in {min} ..= 1000000")));
    }
    Ok(value as usize)
}

/// `message` with every number longer than 24 characters (the parser prints floats in full) in short form.
fn shorten_numbers(message: &str) -> String {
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
fn key_at(text: &str, offset: usize) -> Option<String> {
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
