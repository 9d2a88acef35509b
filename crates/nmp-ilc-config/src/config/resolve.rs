//! The resolution of a config file over a base setup ([`ConfigFile::apply`]): a partial equations form keeps
//! the base's other keys, a complete one replaces the plant, `[model]` takes missing keys from `[plant]`,
//! parameters merge by name; `model = "external"` keeps the base's nominal model.

use crate::error::{ConfigError, Result};
use nmp_ilc::{
    CartPoleExperiment, CartPoleParameters, FrictionModel, InitialFeedforward, KeyKind, KeyValue, LawSpec, PlantSpec,
    ReferenceShape,
};

use super::schema::{ConfigFile, Given, NameOrFile, PlantSection, count, set, unknown_shape};
use super::setup::{PlantSetup, Setup};
use crate::messages::short;

/// How [`Setup::files`] names the file of `[controller] initial_feedforward = { file = .. }`.
pub const INITIAL_FEEDFORWARD_KEY: &str = "[controller] initial_feedforward";

impl ConfigFile {
    /// Applies the file over `base`; a missing `[model]` key takes the (resolved) plant's value.
    pub fn apply(&self, base: &Setup) -> Result<Setup> {
        if self.plant.model.as_deref() == Some("external") {
            // The nominal model is [model] over the base's model (its kind, cart-pole or equations, too).
            let spec = self.plant.external()?;
            let file = Self { plant: PlantSection::default(), ..self.clone() };
            let mut setup = file.apply(base)?;
            if let (PlantSetup::CartPole { model, .. }, PlantSetup::CartPole { model: b, .. }) =
                (&mut setup.plant, &base.plant)
            {
                let m = &self.model;
                *model = CartPoleParameters {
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
            return Err(ConfigError::KeyOfOtherKind {
                table: "plant",
                keys: vec![key.to_string()],
                kind: "model = \"external\"",
                note: " (this config's plant is simulated)".into(),
            });
        }
        let mut setup = base.clone();
        if self.plant.model.is_some() {
            setup.external = None;
        }
        let c = &self.controller;
        if let Some(name) = &c.law {
            setup.law = LawSpec::ALL_NAMES
                .into_iter()
                .find(|n| n == name)
                .ok_or_else(|| ConfigError::unknown_name("controller", "law", name, &LawSpec::ALL_NAMES, true))?;
        }
        // A feedforward file is read here and turned into samples once the step and the inputs are resolved.
        let mut feedforward_file = None;
        match &c.initial_feedforward {
            Some(NameOrFile::Name(name)) => {
                setup.initial = InitialFeedforward::from_name(name).ok_or_else(|| {
                    let mut choices = InitialFeedforward::ALL_NAMES.to_vec();
                    choices.push("{ file = \"v.csv\" }");
                    ConfigError::unknown_name("controller", "initial_feedforward", name, &choices, true)
                })?;
                setup.files.retain(|f| f.key != INITIAL_FEEDFORWARD_KEY);
            }
            Some(NameOrFile::File(written)) => {
                let (table, key, kind) = ("controller", "initial_feedforward", crate::files::InputKind::Data);
                feedforward_file =
                    Some(crate::files::read_referenced(self.folder.as_deref(), table, key, written, kind)?);
            }
            None => {}
        }
        // The law keys, parsed by their descriptions (LawSpec::DESCRIPTIONS: kind, range).
        // learning_gain (k_l) and learning_rate (kappa): a file gives either, and it replaces the preset's other.
        if c.learning_gain.is_some() && c.learning_rate.is_some() {
            return Err(ConfigError::ConflictingKeys {
                table: "controller".into(),
                first: "learning_gain",
                second: "learning_rate",
                alias: false,
                hint: "",
            });
        }
        if c.learning_gain.is_some() {
            setup.keys.remove("learning_rate");
        }
        for key in LawSpec::all_keys().into_iter().filter(|k| k.name != "learning_gain") {
            let Some(given) = c.law_key(key.name) else { continue };
            let value = match (key.kind, given) {
                (KeyKind::Real, Given::Real(x)) => KeyValue::Real(x),
                (KeyKind::Count, Given::Count(n)) => KeyValue::Count(count("controller", key.name, n, 1)?),
                (KeyKind::Choice(names), Given::Text(t)) => KeyValue::Choice(
                    names
                        .iter()
                        .copied()
                        .find(|n| *n == t)
                        .ok_or_else(|| ConfigError::unknown_name("controller", key.name, t, names, true))?,
                ),
                _ => {
                    return Err(ConfigError::Message(format!(
                        "[controller] {}: the config field has another kind than its description",
                        key.name
                    )));
                }
            };
            setup.keys.insert(key.name, value);
        }
        // A law key the chosen law does not take is misplaced: say so rather than ignore it.
        let accepted = LawSpec::keys_of(setup.law).unwrap_or(&[]);
        for (key, given) in self.controller.law_keys_given() {
            if given && !accepted.contains(&key) {
                return Err(ConfigError::NotAKeyOf {
                    table: "controller",
                    key: key.to_string(),
                    owner: format!("law {:?}", setup.law),
                    note: format!(
                        " (its keys: {})",
                        if accepted.is_empty() { "none".into() } else { accepted.join(", ") }
                    ),
                });
            }
        }
        let equations_plant = match self.plant.model.as_deref() {
            None => setup.equations().is_some(),
            Some("equations") => true,
            Some("cart-pole") => false,
            Some(other) => {
                return Err(ConfigError::unknown_name(
                    "plant",
                    "model",
                    other,
                    &["cart-pole", "equations", "external"],
                    false,
                ));
            }
        };
        if equations_plant {
            let base = if self.plant.model.is_some() { None } else { setup.equations() };
            let mut eq = crate::equations::apply(&self.plant, &self.model, base)?;
            if let Some(poles) = &c.output_poles {
                if c.c0.is_some() {
                    return Err(ConfigError::ConflictingKeys {
                        table: "controller".into(),
                        first: "c0",
                        second: "output_poles",
                        alias: false,
                        hint: " (c0 puts r - 1 poles at -c0)",
                    });
                }
                eq.output_poles = Some(crate::equations::parse_output_pole_lists(poles, &eq.plant)?);
            } else if c.c0.is_some() {
                eq.output_poles = None;
            }
            setup.plant = PlantSetup::Equations(Box::new(eq));
        } else {
            if let Some(key) = self.plant.equations_keys_given().first() {
                return Err(ConfigError::KeyOfOtherKind {
                    table: "plant",
                    keys: vec![key.to_string()],
                    kind: "model = \"equations\"",
                    note: " (this config's plant is the cart-pole)".into(),
                });
            }
            let model_keys = self.model.equations_keys_given();
            if !model_keys.is_empty() {
                let own = crate::keys::keys_of("model")
                    .filter(|k| k.applies_to.contains(&crate::keys::PlantKind::CartPole))
                    .map(|k| k.name)
                    .collect::<Vec<_>>();
                return Err(ConfigError::KeyOfOtherKind {
                    table: "model",
                    keys: model_keys.iter().map(|k| k.to_string()).collect(),
                    kind: "model = \"equations\"",
                    note: format!(" (this plant is the cart-pole; its [model] keys are {})", own.join(", ")),
                });
            }
            if c.output_poles.is_some() {
                return Err(ConfigError::ForEquationsPlants {
                    keys: vec!["[controller] output_poles"],
                    note: "; the cart-pole takes c0",
                });
            }
            if setup.equations().is_some() {
                // From an equations base: the paper's cart-pole, under this file's keys.
                let paper = CartPoleExperiment::paper();
                setup.plant = PlantSetup::CartPole { plant: paper.plant, model: paper.model };
            }
        }
        if let Some(names) = &self.robustness.parameters {
            setup.robustness.parameters = Some(names.clone());
        } else if let Some(names) = &setup.robustness.parameters {
            // The base's names, where this file replaced the plant (`[plant] model`) with one that lacks some
            // of them, were never the file's: the new plant's defaults (they are checked at validation).
            let known = setup.plant.named_parameters();
            if !names.iter().all(|n| known.iter().any(|p| &p.name == n)) {
                setup.robustness.parameters = None;
            }
        }
        if let Some(spread) = self.robustness.spread {
            setup.robustness.spread = Some(spread);
        }
        if let PlantSetup::CartPole { plant, model } = &mut setup.plant {
            self.apply_cart_pole(plant, model)?;
        }
        self.apply_shared(&mut setup)?;
        self.rig.apply(&mut setup.rig)?;
        if !equations_plant && (self.reference.delay_s.is_some() || self.reference.outputs.is_some()) {
            return Err(ConfigError::ForEquationsPlants {
                keys: vec!["[reference] delay_s", "[reference.outputs.NAME]"],
                note: " (the cart-pole's reference starts at t = 0)",
            });
        }
        if let PlantSetup::Equations(eq) = &mut setup.plant {
            self.apply_output_references(eq)?;
        }
        // A config that brings its own plant (a complete equations form, or the cart-pole over an equations
        // base) inherits no gain: the paper and naive laws then take learning_rate kappa = -rho (dead-beat at
        // DC, the middle of the contraction interval (-2 rho, 0); the sign through D^-1).
        let replaces_plant = match self.plant.model.as_deref() {
            Some("equations") => true,
            Some("cart-pole") => base.equations().is_some(),
            _ => false,
        };
        if c.learning_gain.is_some() || c.learning_rate.is_some() {
            setup.gain_from_rho = false;
        } else if replaces_plant {
            setup.keys.insert("learning_rate", KeyValue::Real(-setup.controller.rho));
            setup.gain_from_rho = true;
        }
        if let Some((record, bytes)) = feedforward_file {
            let step_s = setup.simulation.step_s;
            let samples = nmp_ilc::samples_per_period(setup.reference.period_s, step_s)?;
            let inputs = crate::report::plant_labels(&setup).input_names;
            let named = ("controller", "initial_feedforward", record.path.as_path());
            let v = crate::feedforward::read_feedforward(&bytes, named, &inputs, samples, step_s)?;
            setup.initial = InitialFeedforward::Samples(v.into());
            setup.files.retain(|f| f.key != record.key);
            setup.files.push(record);
        }
        Ok(setup)
    }

    /// `[reference] delay_s` and `[reference.outputs.NAME]` over an equations setup's.
    fn apply_output_references(&self, eq: &mut crate::equations::EquationsSetup) -> Result<()> {
        if let Some(d) = self.reference.delay_s {
            if !(d.is_finite() && d.abs() <= 1e6) {
                return Err(ConfigError::invalid("reference", "delay_s", short(d), "must be finite, |.| <= 1e6 s"));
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

    /// `[plant]` and `[model]` over the cart-pole's `plant` (the model: `[model]` over the resolved plant's values).
    fn apply_cart_pole(&self, plant: &mut PlantSpec, model: &mut CartPoleParameters) -> Result<()> {
        let p = &self.plant;
        if let Some(z) = &p.initial_state {
            let z: [f64; 4] = z.as_slice().try_into().map_err(|_| {
                ConfigError::invalid_entries(
                    "plant",
                    "initial_state",
                    format!("{} values, the cart-pole has 4 (x_c, x_c', theta, theta')", z.len()),
                )
            })?;
            plant.initial_state = z;
        }
        let pp = &mut plant.parameters;
        set(&mut pp.cart_mass_kg, p.cart_mass_kg);
        set(&mut pp.pendulum_mass_kg, p.pendulum_mass_kg);
        set(&mut pp.gravity_m_s2, p.gravity_m_s2);
        set(&mut pp.pendulum_length_m, p.pendulum_length_m);
        set(&mut plant.disturbance_amplitude_n, p.disturbance_amplitude_n);
        set(&mut plant.disturbance_frequency_hz, p.disturbance_frequency_hz);
        set(&mut plant.coulomb_friction_n, p.coulomb_friction_n);
        set(&mut plant.viscous_friction_n_s_per_m, p.viscous_friction_n_s_per_m);
        set(&mut plant.coulomb_smoothing_m_s, p.coulomb_smoothing_m_s);
        if let Some(name) = &p.friction_model {
            plant.friction_model = FrictionModel::from_name(name).ok_or_else(|| {
                ConfigError::unknown_name("plant", "friction_model", name, &FrictionModel::ALL_NAMES, true)
            })?;
        }
        let m = &self.model;
        let plant = plant.parameters;
        *model = CartPoleParameters {
            cart_mass_kg: m.cart_mass_kg.unwrap_or(plant.cart_mass_kg),
            pendulum_mass_kg: m.pendulum_mass_kg.unwrap_or(plant.pendulum_mass_kg),
            gravity_m_s2: m.gravity_m_s2.unwrap_or(plant.gravity_m_s2),
            pendulum_length_m: m.pendulum_length_m.unwrap_or(plant.pendulum_length_m),
        };
        Ok(())
    }

    /// `[controller]`'s design keys, `[reference]` and `[simulation]` over the setup's shared settings.
    fn apply_shared(&self, e: &mut Setup) -> Result<()> {
        let c = &self.controller;
        set(&mut e.controller.c0, c.c0);
        set(&mut e.controller.rho, c.rho);
        set(&mut e.controller.learning_gain, c.learning_gain);
        if let Some(n) = c.wait_periods {
            e.controller.wait_periods = count("controller", "wait_periods", n, 0)?;
        }
        let r = &self.reference;
        if let Some(name) = &r.shape {
            e.reference.shape = ReferenceShape::from_name(name).ok_or_else(|| unknown_shape("reference", name))?;
        }
        set(&mut e.reference.period_s, r.period_s);
        if r.peak_to_peak.is_some() && r.peak_to_peak_m.is_some() {
            return Err(ConfigError::ConflictingKeys {
                table: "reference".into(),
                first: "peak_to_peak",
                second: "peak_to_peak_m",
                alias: true,
                hint: "",
            });
        }
        set(&mut e.reference.peak_to_peak_m, r.peak_to_peak_m.or(r.peak_to_peak));
        set(&mut e.reference.transition_s, r.transition_s);
        let s = &self.simulation;
        set(&mut e.simulation.step_s, s.step_s);
        if s.max_excursion.is_some() && s.max_angle_rad.is_some() {
            return Err(ConfigError::ConflictingKeys {
                table: "simulation".into(),
                first: "max_excursion",
                second: "max_angle_rad",
                alias: true,
                hint: "",
            });
        }
        set(&mut e.simulation.max_angle_rad, s.max_angle_rad.or(s.max_excursion));
        if let Some(n) = s.substeps {
            if !(1..=nmp_ilc::MAX_SUBSTEPS as i64).contains(&n) {
                let requirement = format!("must be an integer in 1 ..= {}", nmp_ilc::MAX_SUBSTEPS);
                return Err(ConfigError::invalid("simulation", "substeps", n, requirement));
            }
            e.simulation.substeps = n as usize;
        }
        if let Some(n) = s.iterations {
            e.simulation.iterations = count("simulation", "iterations", n, 1)?;
        }
        if let Some(t) = s.stop_below_m {
            e.simulation.stop_below_m = Some(t);
        }
        if let Some(g) = s.growth_factor {
            check_growth_factor(g).map_err(|r| ConfigError::invalid("simulation", "growth_factor", short(g), r))?;
            e.simulation.divergence_factor = Some(g);
        }
        Ok(())
    }
}

/// The default of `[simulation] growth_factor` (and `--growth-factor`): a run stops, diverged, once its
/// ||x_e||_T exceeds 100 times its best iteration's.
pub const DEFAULT_GROWTH_FACTOR: f64 = 100.0;

/// Checks a growth factor: finite and > 1 (the requirement as text when it is not).
pub fn check_growth_factor(factor: f64) -> std::result::Result<(), &'static str> {
    if factor.is_finite() && factor > 1.0 { Ok(()) } else { Err("must be finite and > 1") }
}

impl PlantSection {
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
            return Err(ConfigError::NotAKeyOf {
                table: "plant",
                key: key.to_string(),
                owner: "model = \"external\"".into(),
                note: " (the external plant is its own; its keys are command, connect, timeout_s; the nominal model \
                       is [model], over the preset's)"
                    .into(),
            });
        }
        let source = match (&self.command, &self.connect) {
            (Some(argv), None) => crate::external::PlantSource::Command(argv.clone()),
            (None, Some(addr)) => crate::external::PlantSource::Connect(addr.clone()),
            (Some(_), Some(_)) => {
                return Err(ConfigError::BothGiven { table: "plant", first: "command", second: "connect", hint: "" });
            }
            (None, None) => {
                return Err(ConfigError::MissingKeys {
                    model: "external",
                    needs: "command = [\"PROGRAM\", \"ARGS\"...] or connect = \"HOST:PORT\"",
                });
            }
        };
        let protocol = match self.protocol {
            None => crate::external::DEFAULT_PROTOCOL,
            Some(p) => u32::try_from(p).unwrap_or(0),
        };
        let spec = crate::external::ExternalSpec {
            source,
            timeout_s: self.timeout_s.unwrap_or(crate::external::DEFAULT_TIMEOUT_S),
            protocol,
        };
        if let Some(p) = self.protocol.filter(|_| !crate::external::PROTOCOL_VERSIONS.contains(&protocol)) {
            return Err(ConfigError::invalid(
                "plant",
                "protocol",
                p,
                "must be 1 (hello 1) or 2 (hello 2, the plant answers with its capabilities)",
            ));
        }
        spec.validate(["[plant] command", "[plant] connect =", "[plant] timeout_s =", "[plant] protocol ="])?;
        Ok(spec)
    }
}
