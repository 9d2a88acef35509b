//! The TOML configuration: every key optional (the preset's value when missing), unknown keys rejected,
//! values checked with errors that name the key and the value.

use std::collections::BTreeMap;

use anyhow::{Context, Result, bail};
use nmp_ilc::{
    CartPoleExperiment, CartPoleParameters, FrictionModel, InitialFeedforward, KeyKind, KeyValue, LawSpec, Observer,
    ReferenceShape, RunReport,
};
use serde::Deserialize;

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

/// A number, or a list of numbers (e.g. `equilibrium_input = 0.0` or `[1.0, 0.0]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum NumberOrList {
    /// One value.
    One(f64),
    /// One value per entry.
    Many(Vec<f64>),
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
    /// model = "external": the program and its arguments (the external-plant protocol over stdin/stdout).
    pub command: Option<Vec<String>>,
    /// model = "external": `HOST:PORT` of a plant listening on TCP (instead of `command`).
    pub connect: Option<String>,
    /// model = "external": seconds to wait for each answer (default 10).
    pub timeout_s: Option<f64>,
}

impl PlantSection {
    /// The keys of `model = "external"` given in this section.
    fn external_keys_given(&self) -> Vec<&'static str> {
        [
            ("command", self.command.is_some()),
            ("connect", self.connect.is_some()),
            ("timeout_s", self.timeout_s.is_some()),
        ]
        .into_iter()
        .filter(|g| g.1)
        .map(|g| g.0)
        .collect()
    }

    /// The external plant of `model = "external"`: every other `[plant]` key is refused (the plant's
    /// physics, initial state, disturbance and friction are its own); the nominal model is `[model]`.
    fn external(&self) -> Result<crate::external::ExternalSpec> {
        let mut others = self.cart_pole_keys_given();
        others.extend(self.equations_keys_given());
        if self.initial_state.is_some() {
            others.push("initial_state");
        }
        if self.friction_model.is_some() {
            others.push("friction_model");
        }
        if let Some(key) = others.first() {
            bail!(
                "[plant] {key} is not a key of model = \"external\" (the external plant is its own; its keys are \
                 command, connect, timeout_s; the nominal model is [model], over the preset's)"
            );
        }
        let source = match (&self.command, &self.connect) {
            (Some(argv), None) => crate::external::PlantSource::Command(argv.clone()),
            (None, Some(addr)) => crate::external::PlantSource::Connect(addr.clone()),
            (Some(_), Some(_)) => bail!("[plant] command and [plant] connect are both given: give one"),
            (None, None) => bail!(
                "[plant] model = \"external\" needs command = [\"PROGRAM\", \"ARGS\"...] or connect = \"HOST:PORT\""
            ),
        };
        let spec = crate::external::ExternalSpec {
            source,
            timeout_s: self.timeout_s.unwrap_or(crate::external::DEFAULT_TIMEOUT_S),
        };
        spec.validate("[plant] command", "[plant] connect =", "[plant] timeout_s =")?;
        Ok(spec)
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

    /// Whether any equations key is given.
    fn equations_given(&self) -> bool {
        self.parameters.is_some()
            || self.coordinates.is_some()
            || self.velocities.is_some()
            || self.states.is_some()
            || self.derivatives.is_some()
            || self.mass_matrix.is_some()
            || self.forces.is_some()
            || self.output.is_some()
            || self.outputs.is_some()
            || self.inputs.is_some()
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
    pub initial_feedforward: Option<String>,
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
    pub peak_to_peak_m: Option<f64>,
    /// Alias of `peak_to_peak_m`, in the tracked output's unit.
    pub peak_to_peak: Option<f64>,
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
    /// Alias of `peak_to_peak`.
    pub peak_to_peak_m: Option<f64>,
    pub transition_s: Option<f64>,
    pub delay_s: Option<f64>,
    /// Refused with a message: the period is common to all outputs.
    pub period_s: Option<f64>,
}

impl OutputReferenceSection {
    /// The overrides, checked (the ranges are checked again when the references are built).
    pub fn parse(&self, name: &str) -> Result<nmp_ilc::OutputReference> {
        let key = |k: &str| format!("[reference.outputs.{name}] {k}");
        if let Some(t) = self.period_s {
            bail!(
                "{} = {} is not allowed: one period T ([reference] period_s) for all outputs",
                key("period_s"),
                short(t)
            );
        }
        if self.peak_to_peak.is_some() && self.peak_to_peak_m.is_some() {
            bail!("{} gives both peak_to_peak and its alias peak_to_peak_m: give one", key(""));
        }
        let shape =
            match &self.shape {
                None => None,
                Some(s) => Some(ReferenceShape::from_name(s).with_context(|| {
                    format!("invalid {} = {s:?}: must be one of {}", key("shape"), shape_names(", "))
                })?),
            };
        let peak_to_peak = self.peak_to_peak.or(self.peak_to_peak_m);
        if let Some(a) = peak_to_peak
            && !(a.is_finite() && a.abs() <= 1e6)
        {
            bail!("invalid {} = {}: must be finite, |.| <= 1e6", key("peak_to_peak"), short(a));
        }
        if let Some(t) = self.transition_s
            && !(t.is_finite() && t > 0.0)
        {
            bail!("invalid {} = {}: must be finite and > 0", key("transition_s"), short(t));
        }
        if let Some(d) = self.delay_s
            && !(d.is_finite() && d.abs() <= 1e6)
        {
            bail!("invalid {} = {}: must be finite, |.| <= 1e6 s", key("delay_s"), short(d));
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
    pub max_angle_rad: Option<f64>,
    /// Alias of `max_angle_rad`: the limit on the plant's excursion.
    pub max_excursion: Option<f64>,
    /// Stop a case, converged, once ||x_e||_T falls below this \[output unit\].
    pub stop_below_m: Option<f64>,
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
    pub rig: crate::rig::RigSection,
}

impl ConfigFile {
    /// Parses TOML text; `origin` names the file in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| {
            let message = shorten_numbers(&e.to_string());
            match e.span().and_then(|span| key_at(text, span.start)) {
                Some(key) => anyhow::anyhow!("{origin}: {key}: {}", message.trim_end()),
                None => anyhow::anyhow!("{origin}: {}", message.trim_end()),
            }
        })
    }

    /// Applies the file over `base`; a missing `[model]` key takes the (resolved) plant's value.
    pub fn apply(&self, base: &Setup) -> Result<Setup> {
        if self.plant.model.as_deref() == Some("external") {
            // The nominal model is [model] over the base's model (its kind, cart-pole or equations, too).
            let spec = self.plant.external()?;
            let file = Self { plant: PlantSection::default(), ..self.clone() };
            let mut setup = file.apply(base)?;
            if setup.equations.is_none() {
                let (m, b) = (&self.model, &base.experiment.model);
                setup.experiment.model = CartPoleParameters {
                    cart_mass_kg: m.cart_mass_kg.unwrap_or(b.cart_mass_kg),
                    pendulum_mass_kg: m.pendulum_mass_kg.unwrap_or(b.pendulum_mass_kg),
                    gravity_m_s2: m.gravity_m_s2.unwrap_or(b.gravity_m_s2),
                    pendulum_length_m: m.pendulum_length_m.unwrap_or(b.pendulum_length_m),
                };
            }
            setup.external = Some(spec);
            return Ok(setup);
        }
        if let Some(key) = self.plant.external_keys_given().first() {
            bail!("[plant] {key} is a key of model = \"external\" (this config's plant is simulated)");
        }
        let mut setup = base.clone();
        if self.plant.model.is_some() {
            setup.external = None;
        }
        let c = &self.controller;
        if let Some(name) = &c.law {
            setup.law = LawSpec::ALL_NAMES.into_iter().find(|n| n == name).with_context(|| {
                format!("invalid [controller] law = {name:?}: must be one of {}", quoted(&LawSpec::ALL_NAMES))
            })?;
        }
        if let Some(name) = &c.initial_feedforward {
            setup.initial = InitialFeedforward::from_name(name).with_context(|| {
                format!(
                    "invalid [controller] initial_feedforward = {name:?}: must be one of {}",
                    quoted(&InitialFeedforward::ALL_NAMES)
                )
            })?;
        }
        // The law keys, parsed by their descriptions (LawSpec::DESCRIPTIONS: kind, range).
        // learning_gain (k_l) and learning_rate (kappa): a file gives either, and it replaces the preset's other.
        if c.learning_gain.is_some() && c.learning_rate.is_some() {
            bail!(
                "[controller] gives both learning_gain (k_l, single input) and learning_rate (kappa = k_l b0 [1/s]): \
                 give one"
            );
        }
        if c.learning_gain.is_some() {
            setup.keys.remove("learning_rate");
        }
        for key in LawSpec::all_keys().into_iter().filter(|k| k.name != "learning_gain") {
            let Some(given) = c.law_key(key.name) else { continue };
            let value = match (key.kind, given) {
                (KeyKind::Real, Given::Real(x)) => KeyValue::Real(x),
                (KeyKind::Count, Given::Count(n)) => KeyValue::Count(count("controller", key.name, n, 1)?),
                (KeyKind::Choice(names), Given::Text(t)) => {
                    KeyValue::Choice(names.iter().copied().find(|n| *n == t).with_context(|| {
                        format!("invalid [controller] {} = {t:?}: must be one of {}", key.name, quoted(names))
                    })?)
                }
                _ => bail!("[controller] {}: the config field has another kind than its description", key.name),
            };
            setup.keys.insert(key.name, value);
        }
        // A law key the chosen law does not take is misplaced: say so rather than ignore it.
        let accepted = LawSpec::keys_of(setup.law).unwrap_or(&[]);
        for (key, given) in self.controller.law_keys_given() {
            if given && !accepted.contains(&key) {
                bail!(
                    "[controller] {key} is not a key of law {:?} (its keys: {})",
                    setup.law,
                    if accepted.is_empty() { "none".to_string() } else { accepted.join(", ") }
                );
            }
        }
        let equations_plant = match self.plant.model.as_deref() {
            None => setup.equations.is_some(),
            Some("equations") => true,
            Some("cart-pole") => false,
            Some(other) => {
                bail!("invalid [plant] model = {other:?}: must be \"cart-pole\", \"equations\" or \"external\"")
            }
        };
        if equations_plant {
            let base = if self.plant.model.is_some() { None } else { setup.equations.as_deref() };
            let mut eq = crate::equations::apply(&self.plant, &self.model, base)?;
            if let Some(poles) = &c.output_poles {
                if c.c0.is_some() {
                    bail!("[controller] gives both c0 and output_poles: give one (c0 puts r - 1 poles at -c0)");
                }
                eq.output_poles = Some(crate::equations::parse_output_pole_lists(poles, &eq.plant)?);
            } else if c.c0.is_some() {
                eq.output_poles = None;
            }
            setup.equations = Some(Box::new(eq));
        } else {
            if let Some(key) = self.plant.equations_keys_given().first() {
                bail!("[plant] {key} is a key of model = \"equations\" (this config's plant is the cart-pole)");
            }
            if self.model.equations_given() {
                bail!("[model] parameters/equations are keys of model = \"equations\" (this plant is the cart-pole)");
            }
            if c.output_poles.is_some() {
                bail!("[controller] output_poles is for equations plants; the cart-pole takes c0");
            }
            setup.equations = None;
        }
        if let Some(names) = &self.robustness.parameters {
            setup.robustness.parameters = Some(names.clone());
        }
        if let Some(spread) = self.robustness.spread {
            setup.robustness.spread = Some(spread);
        }
        setup.experiment = self.apply_experiment(&setup.experiment, equations_plant)?;
        self.rig.apply(&mut setup.rig)?;
        if !equations_plant && (self.reference.delay_s.is_some() || self.reference.outputs.is_some()) {
            bail!(
                "[reference] delay_s and [reference.outputs.NAME] are for equations plants (the cart-pole's reference starts at t = 0)"
            );
        }
        if let Some(eq) = setup.equations.as_deref_mut() {
            self.apply_output_references(eq)?;
        }
        Ok(setup)
    }

    /// `[reference] delay_s` and `[reference.outputs.NAME]` over an equations setup's.
    fn apply_output_references(&self, eq: &mut crate::equations::EquationsSetup) -> Result<()> {
        if let Some(d) = self.reference.delay_s {
            if !(d.is_finite() && d.abs() <= 1e6) {
                bail!("invalid [reference] delay_s = {}: must be finite, |.| <= 1e6 s", short(d));
            }
            eq.reference_delay_s = d;
        }
        if let Some(outputs) = &self.reference.outputs {
            for (name, section) in outputs {
                let parsed = section.parse(name)?;
                match eq.reference_outputs.iter_mut().find(|(n, _)| n == name) {
                    Some((_, old)) => {
                        // A file's keys replace the preset's, one by one.
                        old.shape = parsed.shape.or(old.shape);
                        old.peak_to_peak = parsed.peak_to_peak.or(old.peak_to_peak);
                        old.transition_s = parsed.transition_s.or(old.transition_s);
                        old.delay_s = parsed.delay_s.or(old.delay_s);
                    }
                    None => eq.reference_outputs.push((name.clone(), parsed)),
                }
            }
        }
        Ok(())
    }

    fn apply_experiment(&self, base: &CartPoleExperiment, equations_plant: bool) -> Result<CartPoleExperiment> {
        let mut e = *base;
        let p = &self.plant;
        if !equations_plant && let Some(z) = &p.initial_state {
            let z: [f64; 4] = z.as_slice().try_into().map_err(|_| {
                anyhow::anyhow!(
                    "invalid [plant] initial_state: {} values, the cart-pole has 4 (x_c, x_c', theta, theta')",
                    z.len()
                )
            })?;
            e.plant.initial_state = z;
        }
        let pp = &mut e.plant.parameters;
        set(&mut pp.cart_mass_kg, p.cart_mass_kg);
        set(&mut pp.pendulum_mass_kg, p.pendulum_mass_kg);
        set(&mut pp.gravity_m_s2, p.gravity_m_s2);
        set(&mut pp.pendulum_length_m, p.pendulum_length_m);
        set(&mut e.plant.disturbance_amplitude_n, p.disturbance_amplitude_n);
        set(&mut e.plant.disturbance_frequency_hz, p.disturbance_frequency_hz);
        set(&mut e.plant.coulomb_friction_n, p.coulomb_friction_n);
        set(&mut e.plant.viscous_friction_n_s_per_m, p.viscous_friction_n_s_per_m);
        set(&mut e.plant.coulomb_smoothing_m_s, p.coulomb_smoothing_m_s);
        if let Some(name) = &p.friction_model {
            e.plant.friction_model = FrictionModel::from_name(name).with_context(|| {
                format!(
                    "invalid [plant] friction_model = {name:?}: must be one of {}",
                    quoted(&FrictionModel::ALL_NAMES)
                )
            })?;
        }
        let m = &self.model;
        let plant = e.plant.parameters;
        e.model = CartPoleParameters {
            cart_mass_kg: m.cart_mass_kg.unwrap_or(plant.cart_mass_kg),
            pendulum_mass_kg: m.pendulum_mass_kg.unwrap_or(plant.pendulum_mass_kg),
            gravity_m_s2: m.gravity_m_s2.unwrap_or(plant.gravity_m_s2),
            pendulum_length_m: m.pendulum_length_m.unwrap_or(plant.pendulum_length_m),
        };
        let c = &self.controller;
        set(&mut e.controller.c0, c.c0);
        set(&mut e.controller.rho, c.rho);
        set(&mut e.controller.learning_gain, c.learning_gain);
        if let Some(n) = c.wait_periods {
            e.controller.wait_periods = count("controller", "wait_periods", n, 0)?;
        }
        let r = &self.reference;
        if let Some(name) = &r.shape {
            e.reference.shape = ReferenceShape::from_name(name).with_context(|| {
                format!("invalid [reference] shape = {name:?}: must be one of {}", shape_names(", "))
            })?;
        }
        set(&mut e.reference.period_s, r.period_s);
        if r.peak_to_peak.is_some() && r.peak_to_peak_m.is_some() {
            bail!("[reference] gives both peak_to_peak and its alias peak_to_peak_m: give one");
        }
        set(&mut e.reference.peak_to_peak_m, r.peak_to_peak_m.or(r.peak_to_peak));
        set(&mut e.reference.transition_s, r.transition_s);
        let s = &self.simulation;
        set(&mut e.simulation.step_s, s.step_s);
        if s.max_excursion.is_some() && s.max_angle_rad.is_some() {
            bail!("[simulation] gives both max_excursion and its alias max_angle_rad: give one");
        }
        set(&mut e.simulation.max_angle_rad, s.max_angle_rad.or(s.max_excursion));
        if let Some(n) = s.substeps {
            if !(1..=nmp_ilc::MAX_SUBSTEPS as i64).contains(&n) {
                bail!("invalid [simulation] substeps = {n}: must be an integer in 1 ..= {}", nmp_ilc::MAX_SUBSTEPS);
            }
            e.simulation.substeps = n as usize;
        }
        if let Some(n) = s.iterations {
            e.simulation.iterations = count("simulation", "iterations", n, 1)?;
        }
        if let Some(t) = s.stop_below_m {
            e.simulation.stop_below_m = Some(t);
        }
        Ok(e)
    }
}

impl ControllerSection {
    /// The law-specific keys of [`LawSpec::DESCRIPTIONS`] and whether the file gives them (`learning_gain`
    /// is a key of every setup).
    fn law_keys_given(&self) -> Vec<(&'static str, bool)> {
        LawSpec::all_keys()
            .into_iter()
            .filter(|k| k.name != "learning_gain")
            .map(|k| (k.name, self.law_key(k.name).is_some()))
            .collect()
    }

    /// The value of the law key `name` as the file gives it. The only per-key list here is this mirror of
    /// the serde fields (serde needs them); kinds, ranges, defaults and docs come from the descriptions, and a
    /// unit test checks every described key has its field.
    fn law_key(&self, name: &str) -> Option<Given<'_>> {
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
enum Given<'a> {
    Real(f64),
    Count(i64),
    Text(&'a str),
}

/// Every reference shape's config name, quoted, joined by `sep` (from [`ReferenceShape::ALL`]).
pub fn shape_names(sep: &str) -> String {
    ReferenceShape::ALL.iter().map(|s| format!("{:?}", s.name())).collect::<Vec<_>>().join(sep)
}

fn quoted(names: &[&str]) -> String {
    names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")
}

/// The law-specific keys given in `[controller]` (a missing key takes the law's default).
pub type LawKeys = BTreeMap<&'static str, KeyValue>;

/// `[robustness]` as resolved.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RobustnessKeys {
    pub parameters: Option<Vec<String>>,
    pub spread: Option<f64>,
}

/// A resolved setup: the experiment, the learning law and its start.
///
/// For an equations plant, `equations` holds the plant and model; `experiment` then carries only the
/// controller, reference and simulation settings (its cart-pole plant and model are unused).
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    pub experiment: CartPoleExperiment,
    pub equations: Option<Box<crate::equations::EquationsSetup>>,
    pub robustness: RobustnessKeys,
    pub law: &'static str,
    pub keys: LawKeys,
    pub initial: InitialFeedforward,
    /// Some when the true plant is an external process (`[plant] model = "external"`, `run --plant-command`):
    /// the rest of the setup is then the nominal model, the controller, the reference and the settings.
    pub external: Option<crate::external::ExternalSpec>,
    /// `[rig]`: what a real rig does to the signals (default: the ideal plant).
    pub rig: nmp_ilc::rig::RigEffects,
}

/// A learning controller built at run time (any plant, any law): the step API behind `run --plant-command`
/// and the Python bindings.
pub type DynController = nmp_ilc::LearningController<
    Box<dyn nmp_ilc::SampledController + Send>,
    Box<dyn nmp_ilc::LearningLaw + Send>,
    Box<dyn nmp_ilc::StableInversion + Send>,
>;

impl Setup {
    /// The paper's law (24) on `experiment`, from v = 0.
    pub fn paper_law(experiment: CartPoleExperiment) -> Self {
        Self {
            experiment,
            equations: None,
            robustness: RobustnessKeys::default(),
            law: "paper",
            keys: LawKeys::default(),
            initial: InitialFeedforward::Zero,
            external: None,
            rig: nmp_ilc::rig::RigEffects::default(),
        }
    }

    /// The configured law.
    pub fn spec(&self) -> Result<LawSpec> {
        self.spec_of(self.law)
    }

    /// The law `name` with the keys of this setup that it takes (defaults for the others). `gamma` means a
    /// different thing in each law, so it applies to the configured law only; the other keys mean the same
    /// in every law that takes them and apply to all of them (e.g. `max_harmonic` in `compare`).
    pub fn spec_of(&self, name: &str) -> Result<LawSpec> {
        let Some(default) = LawSpec::from_name(name) else {
            bail!("unknown law {name:?}: must be one of {}", quoted(&LawSpec::ALL_NAMES))
        };
        // The default highest harmonic is 200, or the highest below Nyquist for coarse steps.
        let nyquist_cap =
            nmp_ilc::samples_per_period(self.experiment.reference.period_s, self.experiment.simulation.step_s)
                .ok()
                .filter(|&n| n >= 4)
                .map(|n| n / 2 - 1);
        let value = |key: &'static str| -> Option<KeyValue> {
            match key {
                // learning_rate, where given, replaces learning_gain.
                "learning_gain" if self.keys.contains_key("learning_rate") => None,
                "learning_gain" => Some(KeyValue::Real(self.experiment.controller.learning_gain)),
                "gamma" if name != self.law => None,
                "max_harmonic" if !self.keys.contains_key(key) => {
                    let d = default.max_harmonic()?;
                    Some(KeyValue::Count(nyquist_cap.map_or(d, |cap| d.min(cap))))
                }
                _ => self.keys.get(key).copied(),
            }
        };
        LawSpec::from_keys(name, &value).map_err(|e| name_error("controller", e))
    }

    /// Runs the configured law on the experiment (or on `experiment` in its place, for the cart-pole).
    pub fn run_on(&self, experiment: &CartPoleExperiment, observer: &mut dyn Observer) -> Result<RunReport> {
        self.run_law_on(&self.spec()?, experiment, observer)
    }

    /// Runs `spec` on this setup's plant with `experiment`'s controller, reference and simulation settings.
    pub fn run_law_on(
        &self,
        spec: &LawSpec,
        experiment: &CartPoleExperiment,
        observer: &mut dyn Observer,
    ) -> Result<RunReport> {
        if !self.rig.is_ideal() {
            return crate::rig::run_on(self, spec, experiment, observer);
        }
        match &self.equations {
            None => Ok(experiment.run_with_law(spec, self.initial, observer)?),
            Some(eq) => Ok(crate::equations::experiment(eq, experiment)?.run_with_law(spec, self.initial, observer)?),
        }
    }

    /// Builds `spec` from v^0 = 0 on this setup's plant with `experiment`'s settings (to read the defaults
    /// it resolves from the nominal map).
    pub fn build_law_on(
        &self,
        spec: &LawSpec,
        experiment: &CartPoleExperiment,
    ) -> Result<Box<dyn nmp_ilc::LearningLaw + Send>> {
        let zero = InitialFeedforward::Zero;
        match &self.equations {
            None => Ok(experiment.build_law(spec, zero)?),
            Some(eq) => Ok(crate::equations::experiment(eq, experiment)?.build_law(spec, zero)?),
        }
    }

    /// The step API of this setup: the controller side of the nominal model's design and the reference,
    /// with the configured law (from the configured v^0), synchronous updates.
    pub fn learning_controller(&self) -> Result<DynController> {
        if !self.rig.is_ideal() {
            return crate::rig::controller_on(self, &self.spec()?, &self.experiment);
        }
        let spec = self.spec()?;
        let e = &self.experiment;
        Ok(match self.general()? {
            None => {
                let law = e.build_law(&spec, self.initial)?;
                let design = e.design()?;
                nmp_ilc::LearningController::new(
                    Box::new(e.sampled_controller()?) as Box<dyn nmp_ilc::SampledController + Send>,
                    law,
                    Box::new(design.inversion()) as Box<dyn nmp_ilc::StableInversion + Send>,
                    (design.b0(), design.rho()),
                    e.loop_settings(),
                )?
            }
            Some(g) => {
                g.validate()?;
                let law = g.build_law(&spec, self.initial)?;
                let feedback = g.sampled_controller()?;
                let design = feedback.controller().design();
                let mut inversion = design.inversion();
                inversion.prepare(e.simulation.step_s)?;
                let map = (design.b0(), design.rho());
                nmp_ilc::LearningController::new(
                    Box::new(feedback) as Box<dyn nmp_ilc::SampledController + Send>,
                    law,
                    Box::new(inversion) as Box<dyn nmp_ilc::StableInversion + Send>,
                    map,
                    g.loop_settings(),
                )?
            }
        })
    }

    /// The simulated true plant of this setup at its initial state (t = 0).
    pub fn simulated_plant(&self) -> Result<Box<dyn nmp_ilc::SampledPlant + Send>> {
        Ok(match self.general()? {
            None => Box::new(self.experiment.simulated_plant()?),
            Some(g) => Box::new(g.simulated_plant()?),
        })
    }

    /// The names of the measured state, in order (`x_c x_c_dot theta theta_dot` for the cart-pole).
    pub fn state_names(&self) -> Vec<String> {
        match &self.equations {
            None => nmp_ilc::SmoothPlant::state_names(&self.experiment.model),
            Some(eq) => eq.model.state_names(),
        }
    }

    /// Runs the configured law.
    pub fn run(&self, observer: &mut dyn Observer) -> Result<RunReport> {
        self.run_on(&self.experiment, observer)
    }

    /// The general experiment of an equations setup.
    pub fn general(
        &self,
    ) -> Result<Option<nmp_ilc::GeneralExperiment<nmp_ilc::EquationsPlant, nmp_ilc::EquationsPlant>>> {
        self.equations.as_ref().map(|eq| crate::equations::experiment(eq, &self.experiment)).transpose()
    }

    /// m: the plant's inputs (= tracked outputs); 1 for the cart-pole and single-input equations.
    pub fn channels(&self) -> usize {
        self.equations.as_deref().map_or(1, |eq| eq.plant.inputs.len().max(1))
    }

    /// The tracked output's unit (`m` for the cart-pole; empty when the plant gives none).
    pub fn output_unit(&self) -> String {
        match &self.equations {
            None => "m".to_string(),
            Some(eq) => eq.output_unit.clone(),
        }
    }

    /// Names of the uncertain parameters of robustness and compare --corners.
    pub fn robust_parameters(&self) -> Vec<String> {
        match (&self.robustness.parameters, &self.equations) {
            (Some(p), _) => p.clone(),
            (None, None) => ["m_c", "m_p", "l"].iter().map(|s| s.to_string()).collect(),
            (None, Some(eq)) => eq.plant.parameters.iter().map(|p| p.0.clone()).filter(|n| n != "g").take(3).collect(),
        }
    }

    /// This setup with the TRUE plant's named parameters scaled by the ratios (the model is left nominal).
    pub fn with_true_ratios(&self, ratios: &[(String, f64)]) -> Result<Self> {
        let mut s = self.clone();
        match &mut s.equations {
            None => {
                let mut r = nmp_ilc::campaign::ParameterRatios::NOMINAL;
                for (name, ratio) in ratios {
                    match name.as_str() {
                        "m_c" => r.cart_mass = *ratio,
                        "m_p" => r.pendulum_mass = *ratio,
                        "l" => r.pendulum_length = *ratio,
                        other => bail!(
                            "invalid [robustness] parameters: {other:?} is not a cart-pole parameter (m_c, m_p, l)"
                        ),
                    }
                }
                s.experiment = s.experiment.with_true_ratios(r);
            }
            Some(eq) => {
                for (name, ratio) in ratios {
                    let base = eq.plant.parameter(name).with_context(|| {
                        format!(
                            "invalid [robustness] parameters: {name:?} is not a parameter of the plant ({})",
                            eq.plant.parameters.iter().map(|p| p.0.as_str()).collect::<Vec<_>>().join(", ")
                        )
                    })?;
                    eq.plant = eq.plant.with_parameter(name, base * ratio)?;
                }
            }
        }
        Ok(s)
    }
}

fn name_error(section: &str, err: nmp_ilc::Error) -> anyhow::Error {
    match err {
        nmp_ilc::Error::InvalidParameter { name, value, requirement } => {
            anyhow::anyhow!("invalid [{section}] {name} = {}: {requirement}", short(value))
        }
        other => anyhow::anyhow!("[{section}]: {other}"),
    }
}

fn set<T: Copy>(target: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *target = v;
    }
}

fn count(section: &str, key: &str, value: i64, min: i64) -> Result<usize> {
    if value < min || value > 1_000_000 {
        bail!("invalid [{section}] {key} = {value}: must be an integer in {min} ..= 1000000");
    }
    Ok(value as usize)
}

/// A number in short form for messages (`1e308`, not 309 digits).
pub fn short(v: f64) -> String {
    nmp_ilc::short_number(v)
}

/// A measured (not written) number in short form for messages: 3 significant digits at any magnitude
/// (`4.12`, `1.04e3`... `1.23e-7`), never 300 digits nor `0.0000` for a tiny value.
pub fn approx(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else if (1e-3..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        let text = format!("{v:.decimals$}");
        if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.').to_string() } else { text }
    } else {
        let text = format!("{v:.2e}");
        match text.split_once('e') {
            Some((m, e)) if m.contains('.') => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
            _ => text,
        }
    }
}

/// ` unit` after a number in messages, or nothing for no unit (never a placeholder).
pub fn after_number(unit: &str) -> String {
    if unit.is_empty() { String::new() } else { format!(" {unit}") }
}

/// ` [unit]` after a label (an axis, a column), or nothing for no unit.
pub fn bracketed(unit: &str) -> String {
    if unit.is_empty() { String::new() } else { format!(" [{unit}]") }
}

/// Most bytes of history a run may keep (the whole-run record and the traces of every iteration).
pub const MAX_HISTORY_BYTES: f64 = 4.0 * (1u64 << 30) as f64;

/// The checks shared by every plant: the reference against the step, the run's size. Each message names the
/// keys involved, with their values as written.
fn validate_common(setup: &Setup, overrides: &Overrides) -> Result<()> {
    let e = &setup.experiment;
    let (r, sim) = (&e.reference, &e.simulation);
    let (t, h) = (r.period_s, sim.step_s);
    if !(t.is_finite() && t > 0.0 && t <= 1e6) {
        bail!("invalid [reference] period_s = {}: must be in (0, 1e6] s", short(t));
    }
    if !(h.is_finite() && h > 0.0) {
        bail!("invalid [simulation] step_s = {}: must be finite and > 0", short(h));
    }
    let ratio = t / h;
    let max = nmp_ilc::simulation::MAX_SAMPLES_PER_PERIOD;
    if !(2.0..=max as f64).contains(&ratio.round()) {
        bail!(
            "[reference] period_s = {} and [simulation] step_s = {} give {} steps per period: must be 2 ..= {max}",
            short(t),
            short(h),
            short(ratio)
        );
    }
    if (ratio - ratio.round()).abs() > 1e-9 * ratio {
        bail!(
            "[reference] period_s = {} is not a whole number of [simulation] step_s = {} ({} steps)",
            short(t),
            short(h),
            short(ratio)
        );
    }
    let a = r.peak_to_peak_m;
    if !(a.is_finite() && a.abs() <= 1e6) {
        bail!("invalid [reference] peak_to_peak_m = {}: must be finite, |.| <= 1e6", short(a));
    }
    if r.shape != nmp_ilc::ReferenceShape::Sine {
        let tau = r.transition_s;
        if !(tau.is_finite() && tau > 0.0) {
            bail!("invalid [reference] transition_s = {}: must be finite and > 0", short(tau));
        }
        if tau > 0.5 * t {
            bail!(
                "[reference] transition_s = {} must be at most half of [reference] period_s = {}",
                short(tau),
                short(t)
            );
        }
        if tau < h {
            bail!(
                "[reference] transition_s = {} is shorter than one step, [simulation] step_s = {}: the reference \
                 cannot be sampled",
                short(tau),
                short(h)
            );
        }
    }
    if let Some(t) = sim.stop_below_m
        && !(t.is_finite() && t > 0.0)
    {
        bail!("invalid [simulation] stop_below_m = {}: must be finite and > 0", short(t));
    }
    let m = sim.max_angle_rad;
    if !(m.is_finite() && m > 0.0) {
        bail!("invalid [simulation] max_angle_rad = {}: must be finite and > 0", short(m));
    }
    let n = ratio.round();
    let periods = sim.iterations as f64 * (e.controller.wait_periods as f64 + 1.0);
    // The whole-run record keeps t, x_e, e_y per sample (24 bytes); the traces keep ~16 signals per sample of
    // each recorded period.
    let bytes = periods * n * 24.0 + sim.iterations as f64 * n * 16.0 * 8.0;
    if bytes > MAX_HISTORY_BYTES {
        bail!(
            "[controller] wait_periods = {} with {} and {} steps per period ([reference] period_s / [simulation] \
             step_s) makes the run keep {} GiB of history: at most {} GiB",
            e.controller.wait_periods,
            overrides.iterations_label(setup),
            n,
            approx(bytes / (1u64 << 30) as f64),
            MAX_HISTORY_BYTES / (1u64 << 30) as f64
        );
    }
    Ok(())
}

/// Checks every value of a resolved setup, naming the section and key of the first bad one.
pub fn validate(setup: &Setup) -> Result<()> {
    validate_with(setup, &Overrides::default())
}

/// [`validate`] of a setup with command-line `overrides` applied: their messages name the flags.
pub fn validate_with(setup: &Setup, overrides: &Overrides) -> Result<()> {
    validate_common(setup, overrides)?;
    crate::rig::validate(setup)?;
    if setup.equations.is_some() {
        return validate_equations(setup);
    }
    let e = &setup.experiment;
    let name_in = name_error;
    e.plant.parameters.validate().map_err(|x| name_in("plant", x))?;
    if let Some(bad) = e.plant.initial_state.iter().find(|v| !v.is_finite()) {
        bail!("invalid [plant] initial_state: {bad} is not finite");
    }
    let pl = &e.plant;
    for (key, value) in [
        ("disturbance_amplitude_n", pl.disturbance_amplitude_n),
        ("disturbance_frequency_hz", pl.disturbance_frequency_hz),
        ("coulomb_friction_n", pl.coulomb_friction_n),
        ("viscous_friction_n_s_per_m", pl.viscous_friction_n_s_per_m),
        ("coulomb_smoothing_m_s", pl.coulomb_smoothing_m_s),
    ] {
        if !(value.is_finite() && (0.0..=1e6).contains(&value)) {
            bail!("invalid [plant] {key} = {}: must be in [0, 1e6]", short(value));
        }
    }
    if let Some(bad) = e.plant.initial_state.iter().find(|v| v.abs() > 1e6) {
        bail!("invalid [plant] initial_state: {} is outside [-1e6, 1e6]", short(*bad));
    }
    e.true_plant().map_err(|x| name_in("plant", x))?;
    e.model.validate().map_err(|x| name_in("model", x))?;
    e.nominal_model().map_err(|x| match x {
        nmp_ilc::Error::SingularTransform { c0, q1, .. } => anyhow::anyhow!(
            "[controller] c0 = {} is (numerically) equal to q1 = sqrt(g/l) = {} of the model ([model] \
             gravity_m_s2 = {}, pendulum_length_m = {}): the transform xTw (5b) is singular; choose c0 away from q1",
            short(c0),
            short(q1),
            short(e.model.gravity_m_s2),
            short(e.model.pendulum_length_m)
        ),
        other => name_in("controller", other),
    })?;
    let design = e.design().map_err(|x| name_in("controller", x))?;
    if let Some(bad) = design.gain().iter().find(|k| !k.is_finite()) {
        bail!("[model] and [controller] c0, rho give a feedback gain {} that is not finite", short(*bad));
    }
    // The sampled (zero-order hold) nominal loop must be stable at this step, as for an equations plant.
    let poles = [num_complex::Complex64::new(-e.controller.c0, 0.0)];
    let general = nmp_ilc::GeneralController::new(e.model, vec![0.0; 4], 0.0, &poles, e.controller.rho)
        .map_err(|x| name_in("controller", x))?;
    let (lin, d) = (general.linearization(), general.design());
    let map = nmp_ilc::linear::SampledMap::with_sampled_feedback(
        &lin.a,
        &lin.b,
        d.gain(),
        d.c_y(),
        &d.inversion(),
        e.simulation.step_s,
    )
    .map_err(|x| name_in("controller", x))?;
    if !map.is_stable() {
        bail!(
            "[controller] c0 = {}, rho = {} with [simulation] step_s = {}: the sampled closed loop (input held over \
             each step) has spectral radius {} >= 1; choose slower poles or a shorter step",
            short(e.controller.c0),
            short(e.controller.rho),
            short(e.simulation.step_s),
            short(map.spectral_radius())
        );
    }
    // learning_gain is checked by the laws that take it (paper, naive), through `setup.spec()` below.
    e.reference().map_err(|x| name_in("reference", x))?;
    e.simulation().map_err(|x| name_in("simulation", x))?;
    e.validate().map_err(|x| name_in("simulation", x))?;
    let t0 = e.plant.initial_state[2].abs();
    if t0 > e.simulation.max_angle_rad {
        bail!(
            "invalid [plant] initial_state: |theta0| = {} rad is beyond [simulation] max_angle_rad = {}",
            short(t0),
            short(e.simulation.max_angle_rad)
        );
    }
    let spec = setup.spec()?;
    e.build_law(&spec, setup.initial).map_err(|x| name_in("controller", x))?;
    Ok(())
}

/// Checks an equations setup: the plant and model compile, the design exists and the sampled loop is
/// stable, the reference, simulation and law are valid.
fn validate_equations(setup: &Setup) -> Result<()> {
    let e = &setup.experiment;
    let (lo, hi) = nmp_ilc::design::RATE_RANGE;
    let c0_used = setup.equations.as_ref().is_some_and(|eq| eq.output_poles.is_none());
    for (key, value, used) in [("c0", e.controller.c0, c0_used), ("rho", e.controller.rho, true)] {
        if used && !(value.is_finite() && (lo..=hi).contains(&value)) {
            bail!("invalid [controller] {key} = {}: must be in [1e-6, 1e6] 1/s", short(value));
        }
    }
    e.reference().map_err(|x| name_error("reference", x))?;
    nmp_ilc::samples_per_period(e.reference.period_s, e.simulation.step_s).map_err(|x| name_error("simulation", x))?;
    if let Some(eq) = setup.equations.as_deref().filter(|eq| eq.plant.inputs.len() > 1) {
        // A multi-input plant: the equations, the equilibrium and the square design (the learning core runs
        // one channel; running such a plant needs the multi-channel core).
        crate::equations::square_controller(eq, e).map_err(|x| {
            anyhow::anyhow!(
                "[plant] equations, outputs = [{}], equilibrium_state, equilibrium_input and [controller] \
                 c0/output_poles, rho: {x:#}",
                eq.model.outputs.join(", ")
            )
        })?;
        // k_l is a single-input gain: refuse it here (before anything runs) rather than when the law is built.
        let spec = setup.spec()?;
        if let Some((_, Some(KeyValue::Real(k)))) = spec.key_values().into_iter().find(|(n, _)| *n == "learning_gain") {
            bail!(
                "invalid [controller] learning_gain = {}: it is for single-input plants; this plant has {} inputs \
                 ({}): give [controller] learning_rate (kappa [1/s]) instead",
                short(k),
                eq.plant.inputs.len(),
                eq.plant.inputs.join(", ")
            );
        }
        return Ok(());
    }
    let general = setup.general()?.context("not an equations setup")?;
    general.validate().map_err(|x| match x {
        nmp_ilc::Error::InvalidParameter { .. } => name_error("controller", x),
        nmp_ilc::Error::SampledLoopUnstable { .. } => anyhow::anyhow!(
            "[simulation] step_s = {} with [controller] rho = {} and the output poles: {x}",
            short(e.simulation.step_s),
            short(e.controller.rho)
        ),
        other => anyhow::anyhow!(
            "[plant] equations, output = {:?}, equilibrium_state and [controller] c0/output_poles, rho: {other}",
            setup.equations.as_ref().map_or(String::new(), |eq| eq.model.outputs.join(", "))
        ),
    })?;
    let spec = setup.spec()?;
    general.build_law(&spec, setup.initial).map_err(|x| name_error("controller", x))?;
    Ok(())
}

/// The experiment as a complete, commented TOML file (`nmp-ilc config`, and `config.toml` of a run).
pub fn to_toml(setup: &Setup, title: &str) -> String {
    let e = &setup.experiment;
    let (plant_model, c0_line) = match &setup.equations {
        None => (
            cart_pole_toml(e),
            format!(
                "c0 = {:?}                        # output redefinition y = c0 x_c + x_c' (4) [1/s]; must differ from sqrt(g/l)",
                e.controller.c0
            ),
        ),
        Some(eq) => (
            crate::equations::to_toml(eq),
            match &eq.output_poles {
                Some(p) if p.len() == 1 => format!(
                    "output_poles = {}   # roots of y's polynomial (r - 1 of them)",
                    crate::equations::poles_toml(&p[0])
                ),
                Some(p) => format!(
                    "output_poles = {}   # per output, the roots of y_i's polynomial (r_i - 1 of them)",
                    crate::equations::pole_lists_toml(p, &eq.plant.resolved_output_names())
                ),
                None => format!("c0 = {:?}                        # r - 1 output poles at -c0 [1/s]", e.controller.c0),
            },
        ),
    };
    let plant_model = match &setup.external {
        None => plant_model,
        Some(spec) => external_toml(spec, setup.equations.is_some(), &plant_model),
    };
    let robustness = match (&setup.robustness.parameters, setup.robustness.spread) {
        (None, None) => String::new(),
        (params, spread) => {
            let mut t =
                "\n[robustness]                     # uncertain parameters of robustness and compare --corners\n"
                    .to_string();
            if let Some(p) = params {
                t.push_str(&format!(
                    "parameters = [{}]\n",
                    p.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")
                ));
            }
            if let Some(s) = spread {
                t.push_str(&format!("spread = {s:?}\n"));
            }
            t
        }
    };
    format!(
        r#"# nmp-ilc configuration: {title}
# Every key is optional (the preset's value when missing); unknown keys are an error.
# Run it with: nmp-ilc run --config FILE.toml

{plant_model}
[controller]
{c0_line}
rho = {rho:?}                       # closed-loop pole of the learning map {learning_map} (15), (23) [1/s]
{kl_line}
wait_periods = {nk}                 # n_k: periods waited before the recorded one (Algorithm 1)
law = "{law}"                  # {law_names}
initial_feedforward = "{init}"       # v^0: "zero" | "model-inverse" (v_d of the nominal model, eq. (18))
{law_keys}
[reference]
shape = "{shape}"                # {shape_names}
period_s = {t:?}                  # T [s]
peak_to_peak_m = {a:?}
transition_s = {tau:?}              # rise/fall time [s], at most T/2; not used by "sine"
{reference_outputs}
[simulation]
step_s = {h:?}                  # control (sample) period [s]; T must be a whole number of periods
substeps = {ss}                    # RK4 steps per control period (u held over the period): integration step step_s / substeps
iterations = {it}
max_angle_rad = {ma:?}              # the run stops when |excursion| (|theta| for the cart-pole) exceeds this
{stop}{robustness}{rig}"#,
        rig = crate::rig::to_toml(&setup.rig, &setup.state_names()),
        stop = match e.simulation.stop_below_m {
            Some(t) =>
                format!("stop_below_m = {t:?}               # stop a case, converged, once ||x_e||_T is below this\n"),
            None => "# stop_below_m = 1e-4             # stop a case, converged, once ||x_e||_T is below this\n".into(),
        },
        rho = e.controller.rho,
        learning_map = if setup.channels() > 1 { "(sI + rho)^-1 D" } else { "b0/(s + rho)" },
        kl_line = if setup.keys.contains_key("learning_rate") {
            format!(
                "# learning_gain = {:?}          # (learning_rate below is given instead)",
                e.controller.learning_gain
            )
        } else {
            format!(
                "learning_gain = {:?}             # k_l of v <- v + k_l psi (24); negative",
                e.controller.learning_gain
            )
        },
        reference_outputs = reference_outputs_toml(setup),
        nk = e.controller.wait_periods,
        law = setup.law,
        law_names = LawSpec::ALL_NAMES.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(" | "),
        shape_names = shape_names(" | "),
        init = setup.initial.name(),
        law_keys = law_keys_toml(setup),
        shape = e.reference.shape.name(),
        t = e.reference.period_s,
        a = e.reference.peak_to_peak_m,
        tau = e.reference.transition_s,
        h = e.simulation.step_s,
        ss = e.simulation.substeps,
        it = e.simulation.iterations,
        ma = e.simulation.max_angle_rad,
    )
}

/// `[plant]` of an external plant and the nominal model, as TOML: `[plant] model = "external"` and the
/// cart-pole's `[model]`; an equations model cannot be written in `[model]` alone, so its sections are kept
/// (they simulate the nominal model) and the external plant is a comment.
fn external_toml(spec: &crate::external::ExternalSpec, equations: bool, plant_model: &str) -> String {
    let (key, value) = match &spec.source {
        crate::external::PlantSource::Command(argv) => {
            ("command", format!("[{}]", argv.iter().map(|a| toml_string(a)).collect::<Vec<_>>().join(", ")))
        }
        crate::external::PlantSource::Connect(addr) => ("connect", toml_string(addr)),
    };
    if equations {
        return format!(
            "# The true plant was external: [plant] model = \"external\", {key} = {value}, timeout_s = {:?}.\n\
             # The sections below are its nominal model (as a simulated plant); run them with --plant-command or\n\
             # --plant-connect to use an external plant again.\n{plant_model}",
            spec.timeout_s
        );
    }
    let model = plant_model.find("[model]").map_or("", |i| &plant_model[i..]);
    format!(
        "[plant]                          # an external process (the external-plant protocol)\n\
         model = \"external\"\n{key} = {value}\ntimeout_s = {:?}                  # seconds to wait for each answer\n\n{model}",
        spec.timeout_s
    )
}

/// `text` as a TOML string (quoted and escaped).
fn toml_string(text: &str) -> String {
    toml::Value::String(text.to_string()).to_string()
}

/// `[plant]` and `[model]` of the cart-pole, as TOML.
fn cart_pole_toml(e: &CartPoleExperiment) -> String {
    let p = &e.plant;
    let z = p.initial_state;
    format!(
        r#"[plant]                          # the true plant, eq. (2)
cart_mass_kg = {mc:?}
pendulum_mass_kg = {mp:?}
gravity_m_s2 = {g:?}
pendulum_length_m = {l:?}
initial_state = [{z0:?}, {z1:?}, {z2:?}, {z3:?}]   # x_c [m], x_c' [m/s], theta [rad], theta' [rad/s]
disturbance_amplitude_n = {da:?}              # d(t) = A sin(2 pi f t), added to the force on the cart
disturbance_frequency_hz = {df:?}
coulomb_friction_n = {fc:?}                   # F_fr(v) = F_c sgn(v) + b v, opposing the motion
viscous_friction_n_s_per_m = {fv:?}
coulomb_smoothing_m_s = {fs:?}                # 0: exact sgn; > 0: tanh(v / eps), smooth, integrated as it is
friction_model = "{fm}"          # exact sgn as: "switched" (stick/slip, switches located) | "sampled" (sgn at the RK4 stages)

[model]                          # nominal parameters used by the controller; a missing key takes the plant's value
cart_mass_kg = {nmc:?}
pendulum_mass_kg = {nmp:?}
gravity_m_s2 = {ng:?}
pendulum_length_m = {nl:?}

"#,
        mc = p.parameters.cart_mass_kg,
        mp = p.parameters.pendulum_mass_kg,
        g = p.parameters.gravity_m_s2,
        l = p.parameters.pendulum_length_m,
        z0 = z[0],
        z1 = z[1],
        z2 = z[2],
        z3 = z[3],
        da = p.disturbance_amplitude_n,
        df = p.disturbance_frequency_hz,
        fc = p.coulomb_friction_n,
        fv = p.viscous_friction_n_s_per_m,
        fs = p.coulomb_smoothing_m_s,
        fm = p.friction_model.name(),
        nmc = e.model.cart_mass_kg,
        nmp = e.model.pendulum_mass_kg,
        ng = e.model.gravity_m_s2,
        nl = e.model.pendulum_length_m,
    )
}

/// Sets the tolerance of `--stop-below` (over `[simulation] stop_below_m`).
pub fn set_stop_below(setup: &mut Setup, tolerance: Option<f64>) -> Result<()> {
    if let Some(t) = tolerance {
        if !(t.is_finite() && t > 0.0) {
            bail!("invalid --stop-below {}: must be finite and > 0", short(t));
        }
        setup.experiment.simulation.stop_below_m = Some(t);
    }
    Ok(())
}

/// Values that are valid but unlikely to do what the user wants, as warning lines.
pub fn warnings(setup: &Setup) -> Vec<String> {
    let e = &setup.experiment;
    let mut w = Vec::new();
    if let Some(eq) = setup.equations.as_deref() {
        w.extend(crate::equations::warnings(eq));
        if let Ok(Some(g)) = setup.general()
            && let Ok(c) = g.controller()
        {
            let d = c.design();
            let bound = -2.0 * d.rho() / d.b0();
            let (lo, hi) = if bound < 0.0 { (bound, 0.0) } else { (0.0, bound) };
            let k_l = e.controller.learning_gain;
            let kappa = match setup.keys.get("learning_rate") {
                Some(KeyValue::Real(k)) => Some(*k),
                _ => None,
            };
            if let Some(kappa) = kappa {
                if matches!(setup.law, "paper") && !(-2.0 * d.rho() < kappa && kappa < 0.0) {
                    w.push(format!(
                        "[controller] learning_rate = {} is outside (-2 rho, 0) = ({}, 0), where the paper law \
                         contracts every harmonic of every output of the nominal model: expect divergence",
                        short(kappa),
                        approx(-2.0 * d.rho())
                    ));
                }
            } else if matches!(setup.law, "paper") && !(lo < k_l && k_l < hi) {
                w.push(format!(
                    "[controller] learning_gain = {} is outside ({}, {}) = -2 rho / b0 .. 0 (b0 = {}), where (24) \
                     contracts every harmonic of the nominal model: expect divergence",
                    short(k_l),
                    approx(lo),
                    approx(hi),
                    approx(d.b0())
                ));
            }
            let slowest = d.slowest_pole_rate();
            let wait_s = e.controller.wait_periods as f64 * e.reference.period_s;
            if wait_s < 5.0 / slowest {
                w.push(format!(
                    "[controller] wait_periods x period_s = {} s is shorter than 5 time constants of the slowest \
                     closed-loop pole ({} 1/s: {} s): the recorded period may not be the steady state",
                    short(wait_s),
                    approx(slowest),
                    approx(5.0 / slowest)
                ));
            }
        }
        return w;
    }
    if let Ok(d) = e.design() {
        let bound = -2.0 * d.rho() / d.b0();
        let k_l = e.controller.learning_gain;
        if matches!(setup.law, "paper") && !(bound < k_l && k_l < 0.0) {
            w.push(format!(
                "[controller] learning_gain = {} is outside ({}, 0), where (24) contracts every harmonic of the \
                 nominal model: expect divergence",
                short(k_l),
                approx(bound)
            ));
        }
        let slowest = d.q1().min(d.rho()).min(e.controller.c0);
        let wait_s = e.controller.wait_periods as f64 * e.reference.period_s;
        if wait_s < 5.0 / slowest {
            w.push(format!(
                "[controller] wait_periods x period_s = {} s is shorter than 5 time constants of the slowest \
                 closed-loop mode ({} s): the recorded period may not be the steady state",
                short(wait_s),
                approx(5.0 / slowest)
            ));
        }
    }
    let (a, f, t) = (e.plant.disturbance_amplitude_n, e.plant.disturbance_frequency_hz, e.reference.period_s);
    if a > 0.0 && ((f * t) - (f * t).round()).abs() > 1e-9 * (f * t).max(1.0) {
        w.push(format!(
            "[plant] disturbance_frequency_hz = {}: f T = {} is not a whole number, so d(t) is not T-periodic and \
             learning cannot cancel it exactly",
            short(f),
            short(f * t)
        ));
    }
    if e.reference.shape != ReferenceShape::Sine && e.reference.transition_s < 10.0 * e.simulation.step_s {
        w.push(format!(
            "[reference] transition_s = {} s spans fewer than 10 steps of {} s: the reference is barely resolved",
            short(e.reference.transition_s),
            short(e.simulation.step_s)
        ));
    }
    w
}

/// The keys of the configured law with their values, as TOML lines commented from the law's description
/// (a default computed when the law is built is written as a comment).
/// `[reference] delay_s` and the `[reference.outputs.NAME]` tables of an equations setup (empty if none).
fn reference_outputs_toml(setup: &Setup) -> String {
    let Some(eq) = setup.equations.as_deref() else { return String::new() };
    let mut out = String::new();
    if eq.reference_delay_s.abs() > 0.0 {
        out.push_str(&format!(
            "delay_s = {:?}                   # every output's reference is r(t - delay_s) [s]\n",
            eq.reference_delay_s
        ));
    }
    for (name, o) in &eq.reference_outputs {
        out.push_str(&format!("\n[reference.outputs.{name}]          # what differs for output {name}\n"));
        if let Some(shape) = o.shape {
            out.push_str(&format!("shape = {:?}\n", shape.name()));
        }
        if let Some(a) = o.peak_to_peak {
            out.push_str(&format!("peak_to_peak = {a:?}\n"));
        }
        if let Some(t) = o.transition_s {
            out.push_str(&format!("transition_s = {t:?}\n"));
        }
        if let Some(d) = o.delay_s {
            out.push_str(&format!(
                "delay_s = {d:?}                   # this output's reference is r(t - delay_s) [s]\n"
            ));
        }
    }
    out
}

fn law_keys_toml(setup: &Setup) -> String {
    let mut out = String::new();
    let Ok(spec) = setup.spec() else { return out };
    let description = spec.description();
    for (name, value) in spec.key_values() {
        let Some(key) = description.keys.iter().find(|k| k.name == name) else { continue };
        if name == "learning_gain" {
            continue; // written with the controller's keys
        }
        let unit = if key.unit.is_empty() { String::new() } else { format!(" [{}]", key.unit) };
        let comment = format!("{}{unit}; {}; default {}", key.doc, key.range, key.default);
        let (prefix, text) = match value {
            Some(KeyValue::Real(x)) => ("", format!("{x:?}")),
            Some(KeyValue::Count(n)) => ("", n.to_string()),
            Some(KeyValue::Choice(c)) => ("", format!("{c:?}")),
            None => ("# ", "...".to_string()),
        };
        let line = format!("{prefix}{name} = {text}");
        out.push_str(&format!("{line}{}# {comment}\n", " ".repeat(32usize.saturating_sub(line.len()).max(1))));
    }
    out
}

/// The named presets.
pub fn preset(name: &str) -> Result<Setup> {
    if let Some(text) = crate::equations::preset_text(name) {
        let base = Setup::paper_law(CartPoleExperiment::paper());
        return ConfigFile::parse(text, name)?.apply(&base).with_context(|| format!("preset {name}"));
    }
    preset_experiment(name).map(Setup::paper_law)
}

fn preset_experiment(name: &str) -> Result<CartPoleExperiment> {
    match name {
        "paper" => Ok(CartPoleExperiment::paper()),
        "paper-fig9" => {
            // Fig. 9: the paper preset under d(t) = 0.5 sin(2 pi t) and F_fr = 0.5 sgn(x_c') + 0.05 x_c'
            // (exact sgn); `nmp-ilc robustness` puts the true plant at the corners, the model stays nominal.
            let mut e = CartPoleExperiment::paper();
            e.plant.disturbance_amplitude_n = 0.5;
            e.plant.disturbance_frequency_hz = 1.0;
            e.plant.coulomb_friction_n = 0.5;
            e.plant.viscous_friction_n_s_per_m = 0.05;
            Ok(e)
        }
        "paper-fig9-viscous" => {
            // Fig. 9 without the Coulomb term: d(t) = 0.5 sin(2 pi t), F_fr = 0.05 x_c'.
            let mut e = preset_experiment("paper-fig9")?;
            e.plant.coulomb_friction_n = 0.0;
            Ok(e)
        }
        other => bail!("unknown preset {other:?}; available: {}", PRESETS.join(", ")),
    }
}

/// Names of the presets.
pub const PRESETS: &[&str] = &[
    "paper",
    "paper-fig9",
    "paper-fig9-viscous",
    "cart-pole-equations",
    "furuta",
    "double-cart-pole",
    "ip02",
    "furuta-rig",
    "pvtol",
    "quadruple-tank",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_round_trips_through_toml() {
        let e = preset("paper").unwrap();
        let text = to_toml(&e, "paper");
        let back = ConfigFile::parse(&text, "x").unwrap().apply(&e).unwrap();
        assert_eq!(back, e);
        for law in LawSpec::ALL_NAMES {
            let mut other = e.clone();
            other.law = law;
            let text = to_toml(&other, law);
            let back = ConfigFile::parse(&text, "x").unwrap().apply(&e).unwrap();
            assert_eq!(back.spec().unwrap(), other.spec().unwrap(), "{text}");
        }
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let err = ConfigFile::parse("[plant]\nno_such_key = 1\n", "f.toml").unwrap_err().to_string();
        assert!(err.contains("no_such_key"), "{err}");
        let err = ConfigFile::parse("[plant]\ncart_mass_kg = \"heavy\"\n", "f.toml").unwrap_err().to_string();
        assert!(err.contains("cart_mass_kg"), "{err}");
        let cfg = ConfigFile::parse("[plant]\ncart_mass_kg = -1.0\n", "f.toml").unwrap();
        let err = validate(&cfg.apply(&preset("paper").unwrap()).unwrap()).unwrap_err().to_string();
        assert!(err.contains("[plant] cart_mass_kg = -1"), "{err}");
        let cfg = ConfigFile::parse("[reference]\nperiod_s = 0.0\n", "f.toml").unwrap();
        let err = validate(&cfg.apply(&preset("paper").unwrap()).unwrap()).unwrap_err().to_string();
        assert!(err.contains("period_s = 0"), "{err}");
    }

    #[test]
    fn numbers_in_messages_are_short_at_any_magnitude() {
        for (v, text) in [(4.123456, "4.12"), (1043.4, "1043"), (-27.5634, "-27.6"), (2.76e-11, "2.76e-11")] {
            assert_eq!(approx(v), text);
        }
        assert_eq!(approx(7.256894e11), "7.26e11");
        assert_eq!(approx(0.5), "0.5");
        assert_eq!(approx(-1e300), "-1e300");
        let warnings_of = |name: &str, body: &str| {
            let s = ConfigFile::parse(body, "f.toml").unwrap().apply(&preset(name).unwrap()).unwrap();
            warnings(&s).join("\n")
        };
        let w = warnings_of("paper", "[controller]\nlearning_gain = -1e300\n");
        assert!(w.contains("learning_gain = -1e300 is outside (-27.6, 0)"), "{w}");
        let w = warnings_of("cart-pole-equations", "[plant]\noutput = \"1e12*x\"\n");
        assert!(w.contains("(-2.76e-11, 0)") && w.contains("b0 = 7.26e11"), "{w}");
        assert!(!w.contains("0.0000"), "{w}");
    }

    #[test]
    fn every_reference_shape_is_listed_in_errors_and_the_printed_config() {
        let err = ConfigFile::parse("[reference]\nshape = \"square\"\n", "f.toml")
            .and_then(|c| c.apply(&preset("paper").unwrap()))
            .unwrap_err();
        let err = format!("{err:#}");
        let toml = to_toml(&preset("paper").unwrap(), "paper");
        for shape in ReferenceShape::ALL {
            assert!(err.contains(&format!("\"{}\"", shape.name())), "{err}");
            assert!(
                toml.contains(&format!("| \"{}\"", shape.name())) || toml.contains(&format!("# \"{}\"", shape.name()))
            );
        }
        assert!(err.contains("\"smooth\""), "{err}");
    }

    #[test]
    fn law_keys_are_checked_and_misplaced_ones_rejected() {
        let base = preset("paper").unwrap();
        let parse = |t: &str| ConfigFile::parse(t, "f").unwrap().apply(&base);
        let err = parse("[controller]\ngamma = 0.5\n").unwrap_err().to_string();
        assert!(err.contains("gamma") && err.contains("paper"), "{err}");
        let err = parse("[controller]\nlaw = \"fastest\"\n").unwrap_err().to_string();
        assert!(err.contains("fastest"), "{err}");
        let s = parse("[controller]\nlaw = \"harmonic-inverse\"\ngamma = 1.5\n").unwrap();
        let err = validate(&s).unwrap_err().to_string();
        assert!(err.contains("gamma = 1.5"), "{err}");
        let err = parse("[controller]\nlaw = \"harmonic-newton\"\nmax_harmonic = -3\n").unwrap_err().to_string();
        assert!(err.contains("max_harmonic = -3"), "{err}");
        let s = parse("[controller]\nlaw = \"harmonic-newton\"\nforgetting = 0.5\n").unwrap();
        assert!(validate(&s).is_ok());
    }

    #[test]
    #[allow(clippy::float_cmp)] // exact values, parsed from the text
    fn friction_model_and_substeps_are_parsed_validated_and_round_trip() {
        let base = preset("paper-fig9").unwrap();
        assert_eq!(base.experiment.plant.friction_model, FrictionModel::Switched);
        assert_eq!(base.experiment.simulation.substeps, 1);
        let parse = |t: &str| ConfigFile::parse(t, "f").unwrap().apply(&base);
        let s = parse("[plant]\nfriction_model = \"sampled\"\n[simulation]\nsubsteps = 8\n").unwrap();
        assert_eq!(s.experiment.plant.friction_model, FrictionModel::Sampled);
        assert_eq!(s.experiment.simulation.substeps, 8);
        assert!(validate(&s).is_ok());
        let text = to_toml(&s, "x");
        assert!(text.contains("friction_model = \"sampled\"") && text.contains("substeps = 8"), "{text}");
        assert_eq!(ConfigFile::parse(&text, "x").unwrap().apply(&preset("paper").unwrap()).unwrap(), s);
        let err = parse("[plant]\nfriction_model = \"exact\"\n").unwrap_err().to_string();
        assert!(err.contains("[plant] friction_model = \"exact\"") && err.contains("\"switched\""), "{err}");
        for bad in ["0", "-2", "1001"] {
            let err = parse(&format!("[simulation]\nsubsteps = {bad}\n")).unwrap_err().to_string();
            assert!(err.contains(&format!("[simulation] substeps = {bad}")), "{err}");
        }
        let err = ConfigFile::parse("[simulation]\nsubsteps = 1.5\n", "f").unwrap_err().to_string();
        assert!(err.contains("substeps"), "{err}");
    }

    #[test]
    fn every_described_law_key_has_its_config_field_of_its_kind() {
        // A file giving every key: each must be found by law_key, with the kind its description says.
        let text = "[controller]\ngamma = 0.5\nmax_harmonic = 7\nregularization = 0.1\nforgetting = 0.5\n\
                    max_step_ratio = 2.0\nbacktracking = 0.5\nnominal_map = \"sampled\"\nweight = 0.01\n\
                    order = 2\ncutoff_hz = 1.5\nperturbation_scale = 0.2\nlearning_rate = -5.0\n";
        let file = ConfigFile::parse(text, "f").unwrap();
        for key in LawSpec::all_keys().into_iter().filter(|k| k.name != "learning_gain") {
            let given = file.controller.law_key(key.name).unwrap_or_else(|| panic!("{} has no field", key.name));
            let ok = matches!(
                (key.kind, given),
                (KeyKind::Real, Given::Real(_))
                    | (KeyKind::Count, Given::Count(_))
                    | (KeyKind::Choice(_), Given::Text(_))
            );
            assert!(ok, "{}: {given:?}", key.name);
        }
    }

    #[test]
    #[allow(clippy::float_cmp)] // exact values, parsed from the text
    fn standard_law_keys_are_parsed_validated_and_round_trip() {
        let base = preset("paper").unwrap();
        let parse = |t: &str| ConfigFile::parse(t, "f").unwrap().apply(&base);
        let s = parse("[controller]\nlaw = \"q-filtered\"\norder = 2\ncutoff_hz = 1.5\n").unwrap();
        let spec = s.spec().unwrap();
        assert!(
            matches!(spec, LawSpec::QFiltered { settings, .. } if settings.order == 2 && settings.cutoff_hz == Some(1.5) && settings.gamma.is_none()),
            "{spec:?}"
        );
        assert!(validate(&s).is_ok());
        let text = to_toml(&s, "x");
        assert!(
            text.contains("order = 2") && text.contains("cutoff_hz = 1.5") && text.contains("# gamma = ..."),
            "{text}"
        );
        assert_eq!(ConfigFile::parse(&text, "x").unwrap().apply(&base).unwrap().spec().unwrap(), spec);
        // Ranges from the library, named.
        for (t, key) in [
            ("law = \"norm-optimal\"\nweight = -1.0", "weight = -1"),
            ("law = \"q-filtered\"\norder = 40", "order = 40"),
            ("law = \"model-free\"\nperturbation_scale = 0.0", "perturbation_scale = 0"),
            ("law = \"gradient\"\ngamma = -2.0", "gamma = -2"),
        ] {
            let err = parse(&format!("[controller]\n{t}\n")).and_then(|s| validate(&s)).unwrap_err().to_string();
            assert!(err.contains(key), "{t}: {err}");
        }
        // A key of another law is misplaced; gamma belongs to the configured law only.
        let err = parse("[controller]\nlaw = \"gradient\"\nweight = 0.1\n").unwrap_err().to_string();
        assert!(err.contains("weight") && err.contains("gradient"), "{err}");
        let s = parse("[controller]\nlaw = \"gradient\"\ngamma = 50.0\n").unwrap();
        assert!(
            matches!(s.spec_of("gradient").unwrap(), LawSpec::Gradient { settings, .. } if settings.gamma == Some(50.0))
        );
        assert!(
            matches!(s.spec_of("model-free").unwrap(), LawSpec::ModelFree { settings } if settings.gamma.is_none())
        );
        assert!(
            matches!(s.spec_of("harmonic-inverse").unwrap(), LawSpec::HarmonicInverse { settings, .. } if settings.gamma == 1.0)
        );
    }

    #[test]
    #[allow(clippy::float_cmp)] // exact values, parsed from the text
    fn missing_model_keys_take_the_plant_value() {
        let cfg = ConfigFile::parse("[plant]\npendulum_length_m = 0.5\n[model]\ncart_mass_kg = 2.0\n", "f").unwrap();
        let e = cfg.apply(&preset("paper").unwrap()).unwrap().experiment;
        assert_eq!(e.model.pendulum_length_m, 0.5);
        assert_eq!(e.model.cart_mass_kg, 2.0);
    }
}
