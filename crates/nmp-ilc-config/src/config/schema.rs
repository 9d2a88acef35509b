//! The config file's tables as written (every key optional, unknown keys rejected) and their resolution over a
//! base setup (`ConfigFile::apply`): a partial equations form keeps the base's other keys, a complete one
//! replaces the plant, `[model]` takes missing keys from `[plant]`, parameters merge by name.

use std::collections::BTreeMap;

use anyhow::{Context, Result, bail};
use nmp_ilc::{
    CartPoleExperiment, CartPoleParameters, FrictionModel, InitialFeedforward, KeyKind, KeyValue, LawSpec,
    ReferenceShape,
};
use serde::Deserialize;

use super::{Setup, key_at, short, shorten_numbers};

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

pub(super) fn quoted(names: &[&str]) -> String {
    names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")
}

pub(super) fn set<T: Copy>(target: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *target = v;
    }
}

pub(super) fn count(section: &str, key: &str, value: i64, min: i64) -> Result<usize> {
    if value < min || value > 1_000_000 {
        bail!("invalid [{section}] {key} = {value}: must be an integer in {min} ..= 1000000");
    }
    Ok(value as usize)
}
