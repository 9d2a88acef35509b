//! The equations format of `[plant] model = "equations"`: parsing the plant and model sections into
//! [`EquationsSetup`], printing them back as TOML, and the presets written in it.

use std::collections::BTreeMap;

use anyhow::{Context, Result, bail};
use nmp_ilc::{
    EquationsForm, EquationsPlant, EquationsSpec, GeneralController, GeneralExperiment, linearize, relative_degree,
    relative_degrees,
};
use num_complex::Complex64;

use crate::config::{ModelSection, NumberOrList, PlantSection};

/// The largest magnitude of an equations parameter.
pub const MAX_PARAMETER: f64 = 1e12;

/// A plant and its nominal model in the equations format, with what the config adds around them.
#[derive(Debug, Clone, PartialEq)]
pub struct EquationsSetup {
    /// The true plant (with its disturbance, if any).
    pub plant: EquationsSpec,
    /// The nominal model (no disturbance, no `t`).
    pub model: EquationsSpec,
    /// Whether `[model]` repeats whole equations (else it is the plant's with its parameter overrides).
    pub model_has_own_equations: bool,
    /// z(0), in the order of the states (coordinates, then velocities).
    pub initial_state: Vec<f64>,
    /// z_eq (default zeros).
    pub equilibrium_state: Option<Vec<f64>>,
    /// u_eq, one value per input (default zeros).
    pub equilibrium_input: Vec<f64>,
    /// Unit of the (first) tracked output, for labels.
    pub output_unit: String,
    /// Unit of the (first) input, for labels.
    pub input_unit: String,
    /// Per output units (`output_units`; empty: `output_unit` for a single output).
    pub output_units: Vec<String>,
    /// Per input units (`input_units`; empty: `input_unit` for a single input).
    pub input_units: Vec<String>,
    /// `[controller] output_poles`, one list per tracked output; None: r_i - 1 roots at -c0.
    pub output_poles: Option<Vec<Vec<Complex64>>>,
    /// `[reference] delay_s`: every output's reference is r(t - delay_s) \[s\].
    pub reference_delay_s: f64,
    /// `[reference.outputs.NAME]`: per-output overrides, by output name (checked against the outputs when
    /// the experiment is built).
    pub reference_outputs: Vec<(String, nmp_ilc::OutputReference)>,
}

impl PlantSection {
    /// The cart-pole keys given in this section.
    pub fn cart_pole_keys_given(&self) -> Vec<&'static str> {
        let given = [
            ("cart_mass_kg", self.cart_mass_kg.is_some()),
            ("pendulum_mass_kg", self.pendulum_mass_kg.is_some()),
            ("gravity_m_s2", self.gravity_m_s2.is_some()),
            ("pendulum_length_m", self.pendulum_length_m.is_some()),
            ("disturbance_amplitude_n", self.disturbance_amplitude_n.is_some()),
            ("disturbance_frequency_hz", self.disturbance_frequency_hz.is_some()),
            ("coulomb_friction_n", self.coulomb_friction_n.is_some()),
            ("viscous_friction_n_s_per_m", self.viscous_friction_n_s_per_m.is_some()),
            ("coulomb_smoothing_m_s", self.coulomb_smoothing_m_s.is_some()),
        ];
        given.into_iter().filter(|g| g.1).map(|g| g.0).collect()
    }

    /// The equations-only keys given in this section.
    pub fn equations_keys_given(&self) -> Vec<&'static str> {
        let given = [
            ("coordinates", self.coordinates.is_some()),
            ("velocities", self.velocities.is_some()),
            ("states", self.states.is_some()),
            ("derivatives", self.derivatives.is_some()),
            ("parameters", self.parameters.is_some()),
            ("mass_matrix", self.mass_matrix.is_some()),
            ("forces", self.forces.is_some()),
            ("disturbance", self.disturbance.is_some()),
            ("output", self.output.is_some()),
            ("outputs", self.outputs.is_some()),
            ("output_names", self.output_names.is_some()),
            ("inputs", self.inputs.is_some()),
            ("output_unit", self.output_unit.is_some()),
            ("input_unit", self.input_unit.is_some()),
            ("output_units", self.output_units.is_some()),
            ("input_units", self.input_units.is_some()),
            ("excursion", self.excursion.is_some()),
            ("equilibrium_state", self.equilibrium_state.is_some()),
            ("equilibrium_input", self.equilibrium_input.is_some()),
        ];
        given.into_iter().filter(|g| g.1).map(|g| g.0).collect()
    }
}

fn form_of(
    section: &str,
    coordinates: &Option<Vec<String>>,
    velocities: &Option<Vec<String>>,
    mass_matrix: &Option<Vec<Vec<String>>>,
    forces: &Option<Vec<String>>,
    states: &Option<Vec<String>>,
    derivatives: &Option<Vec<String>>,
) -> Result<Option<EquationsForm>> {
    let second = [coordinates.is_some(), velocities.is_some(), mass_matrix.is_some(), forces.is_some()];
    let first = [states.is_some(), derivatives.is_some()];
    if second.iter().any(|&g| g) && first.iter().any(|&g| g) {
        let a = ["coordinates", "velocities", "mass_matrix", "forces"][second.iter().position(|&g| g).unwrap_or(0)];
        let b = ["states", "derivatives"][first.iter().position(|&g| g).unwrap_or(0)];
        bail!(
            "[{section}] {a} and [{section}] {b} are keys of two forms, the mass-matrix form (coordinates, \
             velocities, mass_matrix, forces) and the first-order form (states, derivatives): use one"
        );
    }
    if second.iter().any(|&g| g) {
        let names = ["coordinates", "velocities", "mass_matrix", "forces"];
        if let Some(i) = second.iter().position(|&g| !g) {
            bail!("[{section}] {} is missing (the mass-matrix form needs {})", names[i], names.join(", "));
        }
        return Ok(Some(EquationsForm::MassMatrix {
            coordinates: coordinates.clone().unwrap_or_default(),
            velocities: velocities.clone().unwrap_or_default(),
            mass_matrix: mass_matrix.clone().unwrap_or_default(),
            forces: forces.clone().unwrap_or_default(),
        }));
    }
    if first.iter().any(|&g| g) {
        if let Some(i) = first.iter().position(|&g| !g) {
            bail!(
                "[{section}] {} is missing (the first-order form needs states and derivatives)",
                ["states", "derivatives"][i]
            );
        }
        return Ok(Some(EquationsForm::FirstOrder {
            states: states.clone().unwrap_or_default(),
            derivatives: derivatives.clone().unwrap_or_default(),
        }));
    }
    Ok(None)
}

/// `output` (one) or `outputs` (several) of `[section]`, not both.
fn outputs_of(section: &str, output: &Option<String>, outputs: &Option<Vec<String>>) -> Result<Option<Vec<String>>> {
    match (output, outputs) {
        (Some(_), Some(_)) => bail!(
            "[{section}] output and [{section}] outputs are both given: give one (output for one tracked output, \
             outputs for several)"
        ),
        (Some(o), None) => Ok(Some(vec![o.clone()])),
        (None, Some(o)) => Ok(Some(o.clone())),
        (None, None) => Ok(None),
    }
}

fn parameters_of(map: &Option<BTreeMap<String, f64>>) -> Vec<(String, f64)> {
    map.as_ref().map(|m| m.iter().map(|(k, v)| (k.clone(), *v)).collect()).unwrap_or_default()
}

/// Applies a `[plant]` and `[model]` of the equations format over `base` (None: the file must give whole
/// equations).
pub fn apply(plant: &PlantSection, model: &ModelSection, base: Option<&EquationsSetup>) -> Result<EquationsSetup> {
    if let Some(key) = plant.cart_pole_keys_given().first() {
        bail!(
            "[plant] {key} is a key of the cart-pole model; an equations plant (model = \"equations\") takes its \
             parameters in [plant] parameters"
        );
    }
    if let Some(key) = model.cart_pole_keys_given().first() {
        bail!("[model] {key} is a key of the cart-pole model; an equations model takes [model] parameters");
    }
    // Some (not all) form keys of the base's form: a partial override of the base's equations, whose other form
    // keys and other plant keys stay. All the keys of a form (or the other form) start a new plant.
    let mass_keys =
        [plant.coordinates.is_some(), plant.velocities.is_some(), plant.mass_matrix.is_some(), plant.forces.is_some()];
    let first_keys = [plant.states.is_some(), plant.derivatives.is_some()];
    let some_of = |keys: &[bool]| (1..keys.len()).contains(&keys.iter().filter(|&&g| g).count());
    let partial = match base.map(|b| &b.plant.form) {
        Some(EquationsForm::MassMatrix { coordinates, velocities, mass_matrix, forces })
            if some_of(&mass_keys) && !first_keys.contains(&true) =>
        {
            Some(EquationsForm::MassMatrix {
                coordinates: plant.coordinates.clone().unwrap_or_else(|| coordinates.clone()),
                velocities: plant.velocities.clone().unwrap_or_else(|| velocities.clone()),
                mass_matrix: plant.mass_matrix.clone().unwrap_or_else(|| mass_matrix.clone()),
                forces: plant.forces.clone().unwrap_or_else(|| forces.clone()),
            })
        }
        Some(EquationsForm::FirstOrder { states, derivatives })
            if some_of(&first_keys) && !mass_keys.contains(&true) =>
        {
            Some(EquationsForm::FirstOrder {
                states: plant.states.clone().unwrap_or_else(|| states.clone()),
                derivatives: plant.derivatives.clone().unwrap_or_else(|| derivatives.clone()),
            })
        }
        _ => None,
    };
    let form = match partial {
        Some(_) => None,
        None => form_of(
            "plant",
            &plant.coordinates,
            &plant.velocities,
            &plant.mass_matrix,
            &plant.forces,
            &plant.states,
            &plant.derivatives,
        )?,
    };
    let whole = if base.is_some() {
        " (the file gives a whole plant, every key of its form, which replaces the base's: give only the keys to \
         change to keep the others)"
    } else {
        ""
    };
    let mut setup = match (form, base) {
        (Some(form), _) => {
            let outputs = outputs_of("plant", &plant.output, &plant.outputs)?.with_context(|| {
                format!("[plant] output is missing (the tracked output; outputs = [..] for several){whole}")
            })?;
            let initial_state =
                plant.initial_state.clone().with_context(|| format!("[plant] initial_state is missing{whole}"))?;
            let spec = EquationsSpec {
                form,
                parameters: parameters_of(&plant.parameters),
                disturbance: plant.disturbance.clone(),
                inputs: plant.inputs.clone().unwrap_or_else(|| vec!["u".to_string()]),
                outputs,
                output_names: plant.output_names.clone().unwrap_or_default(),
                excursion: plant.excursion.clone().unwrap_or_default(),
            };
            EquationsSetup {
                model: EquationsSpec { disturbance: None, ..spec.clone() },
                plant: spec,
                model_has_own_equations: false,
                initial_state,
                equilibrium_state: None,
                equilibrium_input: Vec::new(),
                output_unit: String::new(),
                input_unit: String::new(),
                output_units: Vec::new(),
                input_units: Vec::new(),
                output_poles: None,
                reference_delay_s: 0.0,
                reference_outputs: Vec::new(),
            }
        }
        (None, Some(base)) => {
            let mut s = base.clone();
            if let Some(form) = &partial {
                s.plant.form = form.clone();
                if !s.model_has_own_equations {
                    s.model.form = form.clone();
                }
            }
            if let Some(p) = &plant.parameters {
                for (name, value) in p {
                    // New equations may take new parameters: merged by name, the file's winning.
                    if partial.is_some() && s.plant.parameter(name).is_none() {
                        if s.plant.inputs.contains(name) {
                            bail!("invalid [plant] parameters: {name:?} is an input of the plant, not a parameter");
                        }
                        s.plant.parameters.push((name.clone(), *value));
                        if !s.model_has_own_equations {
                            s.model.parameters.push((name.clone(), *value));
                        }
                        continue;
                    }
                    s.plant = s.plant.with_parameter(name, *value).map_err(|e| anyhow::anyhow!("[plant] {e}"))?;
                    if !s.model_has_own_equations && s.model.parameter(name).is_some() {
                        s.model = s.model.with_parameter(name, *value).map_err(|e| anyhow::anyhow!("[model] {e}"))?;
                    }
                }
            }
            if let Some(d) = &plant.disturbance {
                s.plant.disturbance = Some(d.clone());
            }
            if let Some(o) = outputs_of("plant", &plant.output, &plant.outputs)? {
                s.plant.outputs = o.clone();
                s.model.outputs = o;
            }
            if let Some(names) = &plant.output_names {
                s.plant.output_names = names.clone();
                s.model.output_names = names.clone();
            }
            if let Some(inputs) = &plant.inputs {
                s.plant.inputs = inputs.clone();
                s.model.inputs = inputs.clone();
            }
            if let Some(x) = &plant.excursion {
                s.plant.excursion = x.clone();
                s.model.excursion = x.clone();
            }
            if let Some(z) = &plant.initial_state {
                s.initial_state = z.clone();
            }
            s
        }
        (None, None) => bail!(
            "[plant] model = \"equations\" needs the equations: coordinates, velocities, mass_matrix, forces (or \
             states, derivatives), output, initial_state"
        ),
    };
    if let Some(z) = &plant.equilibrium_state {
        setup.equilibrium_state = Some(z.clone());
    }
    let m = setup.plant.inputs.len();
    let input_list = setup.plant.inputs.join(", ");
    match &plant.equilibrium_input {
        Some(NumberOrList::One(u)) if m == 1 => setup.equilibrium_input = vec![*u],
        Some(NumberOrList::One(u)) => bail!(
            "invalid [plant] equilibrium_input = {}: the plant has {m} inputs ({input_list}): give a list of {m} values",
            crate::config::short(*u)
        ),
        Some(NumberOrList::Many(u)) if u.len() == m => setup.equilibrium_input = u.clone(),
        Some(NumberOrList::Many(u)) => {
            bail!("invalid [plant] equilibrium_input: {} values for {m} inputs ({input_list})", u.len())
        }
        None if setup.equilibrium_input.len() != m => setup.equilibrium_input = vec![0.0; m],
        None => {}
    }
    if let Some(bad) = setup.equilibrium_input.iter().find(|u| !u.is_finite()) {
        bail!("invalid [plant] equilibrium_input = {bad}: must be finite");
    }
    let outputs = setup.plant.outputs.len();
    for (one, list, value, values, count) in [
        ("output_unit", "output_units", &plant.output_unit, &plant.output_units, outputs),
        ("input_unit", "input_units", &plant.input_unit, &plant.input_units, m),
    ] {
        let (unit, units) = if one == "output_unit" {
            (&mut setup.output_unit, &mut setup.output_units)
        } else {
            (&mut setup.input_unit, &mut setup.input_units)
        };
        match (value, values) {
            (Some(_), Some(_)) => bail!("[plant] {one} and [plant] {list} are both given: give one"),
            (Some(_), None) if count != 1 => {
                bail!("[plant] {one} is for one {}; this plant has {count}: give {list} = [..]", &one[..one.len() - 5])
            }
            (Some(u), None) => {
                *unit = u.clone();
                units.clear();
            }
            (None, Some(list_values)) if list_values.len() != count => {
                bail!("invalid [plant] {list}: {} units for {count} entries", list_values.len())
            }
            (None, Some(list_values)) => {
                *unit = list_values.first().cloned().unwrap_or_default();
                *units = if count == 1 { Vec::new() } else { list_values.clone() };
            }
            (None, None) => {}
        }
    }
    // [model]: whole equations, some of the model's (the others kept), or the plant's with parameter overrides.
    let mass_keys =
        [model.coordinates.is_some(), model.velocities.is_some(), model.mass_matrix.is_some(), model.forces.is_some()];
    let first_keys = [model.states.is_some(), model.derivatives.is_some()];
    let model_partial = match &setup.model.form {
        EquationsForm::MassMatrix { coordinates, velocities, mass_matrix, forces }
            if some_of(&mass_keys) && !first_keys.contains(&true) =>
        {
            Some(EquationsForm::MassMatrix {
                coordinates: model.coordinates.clone().unwrap_or_else(|| coordinates.clone()),
                velocities: model.velocities.clone().unwrap_or_else(|| velocities.clone()),
                mass_matrix: model.mass_matrix.clone().unwrap_or_else(|| mass_matrix.clone()),
                forces: model.forces.clone().unwrap_or_else(|| forces.clone()),
            })
        }
        EquationsForm::FirstOrder { states, derivatives } if some_of(&first_keys) && !mass_keys.contains(&true) => {
            Some(EquationsForm::FirstOrder {
                states: model.states.clone().unwrap_or_else(|| states.clone()),
                derivatives: model.derivatives.clone().unwrap_or_else(|| derivatives.clone()),
            })
        }
        _ => None,
    };
    let model_form = match model_partial {
        Some(form) => Some(form),
        None => form_of(
            "model",
            &model.coordinates,
            &model.velocities,
            &model.mass_matrix,
            &model.forces,
            &model.states,
            &model.derivatives,
        )?,
    };
    if let Some(form) = model_form {
        setup.model = EquationsSpec {
            form,
            // Some of the model's equations: its parameters stay (else the plant's, as for a whole model).
            parameters: if some_of(&mass_keys) || some_of(&first_keys) {
                setup.model.parameters.clone()
            } else {
                setup.plant.parameters.clone()
            },
            disturbance: None,
            inputs: model.inputs.clone().unwrap_or_else(|| setup.plant.inputs.clone()),
            outputs: outputs_of("model", &model.output, &model.outputs)?.unwrap_or_else(|| setup.plant.outputs.clone()),
            output_names: setup.plant.output_names.clone(),
            excursion: setup.plant.excursion.clone(),
        };
        setup.model_has_own_equations = true;
        if setup.model.inputs != setup.plant.inputs {
            bail!(
                "invalid [model] inputs = [{}]: the model's inputs must be the plant's ([{}])",
                setup.model.inputs.join(", "),
                input_list
            );
        }
    } else if model.output.is_some() || model.outputs.is_some() || model.inputs.is_some() {
        bail!(
            "[model] output, outputs and inputs are only taken with whole model equations (coordinates, ... or \
             states, ...)"
        );
    }
    if setup.plant.outputs.len() != m {
        bail!(
            "invalid [plant] outputs: {} tracked outputs for {m} inputs ({input_list}): give as many inputs as \
             outputs",
            setup.plant.outputs.len()
        );
    }
    if let Some(p) = &model.parameters {
        for (name, value) in p {
            if setup.model_has_own_equations && setup.model.parameter(name).is_none() {
                if setup.model.inputs.contains(name) {
                    bail!("invalid [model] parameters: {name:?} is an input of the model, not a parameter");
                }
                setup.model.parameters.push((name.clone(), *value));
            } else {
                setup.model = setup.model.with_parameter(name, *value).map_err(|e| anyhow::anyhow!("[model] {e}"))?;
            }
        }
    }
    for (section, spec) in [("plant", &setup.plant), ("model", &setup.model)] {
        if let Some((name, value)) = spec.parameters.iter().find(|(_, v)| !(v.is_finite() && v.abs() <= MAX_PARAMETER))
        {
            bail!(
                "invalid [{section}] parameters.{name} = {}: must be finite with |.| <= 1e12",
                crate::config::short(*value)
            );
        }
    }
    for (key, values) in
        [("initial_state", Some(&setup.initial_state)), ("equilibrium_state", setup.equilibrium_state.as_ref())]
    {
        if let Some(bad) = values.into_iter().flatten().find(|v| !(v.is_finite() && v.abs() <= 1e6)) {
            bail!("invalid [plant] {key}: {} must be finite with |.| <= 1e6", crate::config::short(*bad));
        }
    }
    if let Some(bad) = setup.equilibrium_input.iter().find(|u| !(u.is_finite() && u.abs() <= 1e6)) {
        bail!("invalid [plant] equilibrium_input = {}: must be finite with |.| <= 1e6", crate::config::short(*bad));
    }
    Ok(setup)
}

/// Parses `[controller] output_poles` for the tracked outputs of `spec`: for one output a list
/// ([`parse_output_poles`]); for several a table by output name, each value such a list (every output
/// listed, no other name).
pub fn parse_output_pole_lists(value: &toml::Value, spec: &EquationsSpec) -> Result<Vec<Vec<Complex64>>> {
    let names = spec.resolved_output_names();
    match value {
        toml::Value::Array(list) if names.len() == 1 => Ok(vec![parse_poles("output_poles", list)?]),
        toml::Value::Table(table) if names.len() > 1 => {
            if let Some(unknown) = table.keys().find(|k| !names.contains(k)) {
                bail!(
                    "invalid [controller] output_poles.{unknown}: no tracked output {unknown:?} (the outputs: {})",
                    names.join(", ")
                );
            }
            names
                .iter()
                .map(|name| match table.get(name) {
                    Some(toml::Value::Array(list)) => parse_poles(&format!("output_poles.{name}"), list),
                    Some(other) => bail!(
                        "invalid [controller] output_poles.{name}: a {} where a list of poles belongs",
                        other.type_str()
                    ),
                    None => bail!(
                        "[controller] output_poles.{name} is missing: the table needs a list for every output ({})",
                        names.join(", ")
                    ),
                })
                .collect()
        }
        other if names.len() == 1 => {
            bail!("invalid [controller] output_poles: a {} where a list of poles belongs", other.type_str())
        }
        other => bail!(
            "invalid [controller] output_poles: a {} where a table of pole lists by output name belongs ({} \
             outputs: e.g. output_poles = {{ {} }})",
            other.type_str(),
            names.len(),
            names.iter().map(|n| format!("{n} = [-2.0]")).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// Parses `[controller] output_poles`: real numbers, or `[re, im]` pairs (a complex pole and its conjugate
/// must both be listed).
pub fn parse_output_poles(values: &[toml::Value]) -> Result<Vec<Complex64>> {
    parse_poles("output_poles", values)
}

/// [`parse_output_poles`] with `key` in the messages.
fn parse_poles(key: &str, values: &[toml::Value]) -> Result<Vec<Complex64>> {
    let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    let poles: Vec<Complex64> = values
        .iter()
        .enumerate()
        .map(|(i, v)| match v {
            toml::Value::Array(pair) if pair.len() == 2 => match (number(&pair[0]), number(&pair[1])) {
                (Some(re), Some(im)) => Ok(Complex64::new(re, im)),
                _ => bail!("invalid [controller] {key}[{i}]: a pair [re, im] must hold two numbers"),
            },
            other => number(other).map(|re| Complex64::new(re, 0.0)).with_context(|| {
                format!(
                    "invalid [controller] {key}[{i}]: a {} where a number or a pair [re, im] belongs",
                    other.type_str()
                )
            }),
        })
        .collect::<Result<_>>()?;
    let (lo, hi) = nmp_ilc::design::RATE_RANGE;
    if let Some((i, p)) = poles.iter().enumerate().find(|(_, p)| !(p.re < 0.0 && (lo..=hi).contains(&p.norm()))) {
        bail!(
            "invalid [controller] {key}[{i}] = {} + {}i: must have Re < 0 and a magnitude in [1e-6, 1e6] 1/s",
            crate::config::short(p.re),
            crate::config::short(p.im)
        );
    }
    Ok(poles)
}

/// The model compiled and checked against the setup: `(model, z_eq)`.
fn model_and_equilibrium(eq: &EquationsSetup) -> Result<(EquationsPlant, Vec<f64>)> {
    let m = eq.plant.inputs.len();
    if m > nmp_ilc::MAX_CHANNELS {
        bail!(
            "invalid [plant] inputs: {m} inputs: at most {} inputs (= tracked outputs) are supported",
            nmp_ilc::MAX_CHANNELS
        );
    }
    let model = EquationsPlant::new(&eq.model, "model", false)?;
    let n = nmp_ilc::SmoothPlant::state_dim(&model);
    let equilibrium_state = eq.equilibrium_state.clone().unwrap_or_else(|| vec![0.0; n]);
    if equilibrium_state.len() != n {
        bail!("invalid [plant] equilibrium_state: {} values for {n} states", equilibrium_state.len());
    }
    if eq.initial_state.len() != n {
        bail!(
            "invalid [plant] initial_state: {} values for {n} states ({})",
            eq.initial_state.len(),
            eq.plant.state_names().join(", ")
        );
    }
    if let Some(bad) = eq.initial_state.iter().chain(&equilibrium_state).find(|v| !v.is_finite()) {
        bail!("invalid [plant] initial_state or equilibrium_state: {bad} is not finite");
    }
    let m = eq.model.inputs.len();
    if eq.equilibrium_input.len() != m {
        bail!("invalid [plant] equilibrium_input: {} values for {m} inputs", eq.equilibrium_input.len());
    }
    check_points(eq, &equilibrium_state)?;
    Ok((model, equilibrium_state))
}

/// The equations finite where the run starts and the design linearizes: the true plant's entries (with its
/// disturbance, at t = 0) and excursions at the initial state, the model's entries and their derivatives
/// and the excursions at the equilibrium. The keys are the plant's where the model is the plant's.
fn check_points(eq: &EquationsSetup, equilibrium_state: &[f64]) -> Result<()> {
    let (z0, u_eq) = (&eq.initial_state, &eq.equilibrium_input);
    let plant = EquationsPlant::new(&eq.plant, "plant", true)?;
    let model_section = if eq.model_has_own_equations { "model" } else { "plant" };
    let model = EquationsPlant::new(&eq.model, model_section, false)?;
    let initial = "the initial state (initial_state, equilibrium_input, t = 0)";
    let equilibrium = "the equilibrium (equilibrium_state, equilibrium_input)";
    model.check_finite(0.0, equilibrium_state, u_eq, true, equilibrium)?;
    plant.check_excursion(equilibrium_state, equilibrium)?;
    plant.check_finite(0.0, z0, u_eq, false, initial)?;
    plant.check_excursion(z0, initial)?;
    Ok(())
}

/// Warnings about the equations: the nominal model not affine in the inputs at the equilibrium (the design
/// uses its linearization in u).
pub fn warnings(eq: &EquationsSetup) -> Vec<String> {
    let section = if eq.model_has_own_equations { "model" } else { "plant" };
    let Ok(model) = EquationsPlant::new(&eq.model, section, false) else { return Vec::new() };
    let n = nmp_ilc::SmoothPlant::state_dim(&model);
    let z_eq = eq.equilibrium_state.clone().unwrap_or_else(|| vec![0.0; n]);
    match model.non_affine_entry(&z_eq, &eq.equilibrium_input) {
        Some((key, text)) => vec![format!(
            "{key} = {text:?} is not affine in the input{} at the equilibrium: the design uses its \
             linearization in u there",
            if eq.model.inputs.len() > 1 { "s" } else { "" }
        )],
        None => Vec::new(),
    }
}

/// The output poles: `[controller] output_poles`, or per output r_i - 1 roots at -c0 (r_i of the model's
/// linearization).
fn output_pole_lists(
    eq: &EquationsSetup,
    model: &EquationsPlant,
    equilibrium_state: &[f64],
    c0: f64,
) -> Result<Vec<Vec<Complex64>>> {
    if let Some(p) = &eq.output_poles {
        return Ok(p.clone());
    }
    let lin = linearize(model, equilibrium_state, &eq.equilibrium_input)
        .with_context(|| "[plant] equations linearized at equilibrium_state, equilibrium_input")?;
    let degrees = if eq.model.outputs.len() == 1 {
        vec![
            relative_degree(&lin.a, &lin.b, &lin.c_p)
                .with_context(|| format!("[plant] output = {:?} (of the model)", eq.model.outputs[0]))?,
        ]
    } else {
        relative_degrees(&lin.a, &lin.b, &lin.c_p)
            .with_context(|| format!("[plant] outputs = [{}] (of the model)", eq.model.outputs.join(", ")))?
    };
    Ok(degrees.iter().map(|&r| vec![Complex64::new(-c0, 0.0); r.saturating_sub(1)]).collect())
}

/// The square controller of a (multi-input) equations setup on its nominal model
/// ([`GeneralController::square`]): the equations, the equilibrium and the design checked.
pub fn square_controller(
    eq: &EquationsSetup,
    shared: &nmp_ilc::CartPoleExperiment,
) -> Result<GeneralController<EquationsPlant>> {
    EquationsPlant::new(&eq.plant, "plant", true)?;
    let (model, equilibrium_state) = model_and_equilibrium(eq)?;
    let poles = output_pole_lists(eq, &model, &equilibrium_state, shared.controller.c0)?;
    Ok(GeneralController::square(
        model,
        equilibrium_state,
        eq.equilibrium_input.clone(),
        &poles,
        shared.controller.rho,
    )?)
}

/// The plant and model compiled, and the general experiment built from the setup's other sections (m
/// inputs and tracked outputs; one reference per output: `[reference]` with `[reference.outputs.NAME]`).
pub fn experiment(
    eq: &EquationsSetup,
    shared: &nmp_ilc::CartPoleExperiment,
) -> Result<GeneralExperiment<EquationsPlant, EquationsPlant>> {
    let plant = EquationsPlant::new(&eq.plant, "plant", true)?;
    let (model, equilibrium_state) = model_and_equilibrium(eq)?;
    let output_poles = output_pole_lists(eq, &model, &equilibrium_state, shared.controller.c0)?;
    let names = eq.model.resolved_output_names();
    let mut output_references = Vec::new();
    if !eq.reference_outputs.is_empty() {
        output_references = vec![nmp_ilc::OutputReference::default(); names.len()];
        for (name, overrides) in &eq.reference_outputs {
            let Some(i) = names.iter().position(|n| n == name) else {
                bail!("[reference.outputs.{name}]: no tracked output {name:?} (the outputs: {})", names.join(", "));
            };
            output_references[i] = *overrides;
        }
    }
    Ok(GeneralExperiment {
        plant,
        model,
        initial_state: eq.initial_state.clone(),
        equilibrium_state,
        equilibrium_input: eq.equilibrium_input.clone(),
        output_poles,
        rho: shared.controller.rho,
        learning_gain: shared.controller.learning_gain,
        wait_periods: shared.controller.wait_periods,
        reference: shared.reference,
        reference_delay_s: eq.reference_delay_s,
        output_references,
        simulation: shared.simulation,
    })
}

fn toml_strings(v: &[String]) -> String {
    format!("[{}]", v.iter().map(|s| format!("{s:?}")).collect::<Vec<_>>().join(", "))
}

fn toml_numbers(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "))
}

fn toml_parameters(p: &[(String, f64)]) -> String {
    format!("{{ {} }}", p.iter().map(|(k, v)| format!("{k} = {v:?}")).collect::<Vec<_>>().join(", "))
}

fn toml_form(form: &EquationsForm) -> String {
    match form {
        EquationsForm::MassMatrix { coordinates, velocities, mass_matrix, forces } => format!(
            "coordinates = {}        # generalized coordinates q\nvelocities = {}        # their rates q'; the state is [q, q']\nmass_matrix = [{}]   # M(q) q'' = F\nforces = {}\n",
            toml_strings(coordinates),
            toml_strings(velocities),
            mass_matrix.iter().map(|r| toml_strings(r)).collect::<Vec<_>>().join(", "),
            toml_strings(forces)
        ),
        EquationsForm::FirstOrder { states, derivatives } => {
            format!("states = {}\nderivatives = {}\n", toml_strings(states), toml_strings(derivatives))
        }
    }
}

/// `[plant]` and `[model]` of an equations setup, as TOML.
pub fn to_toml(eq: &EquationsSetup) -> String {
    let p = &eq.plant;
    let mut out = String::from(
        "[plant]                          # the true plant, in the equations format\nmodel = \"equations\"\n",
    );
    out.push_str(&toml_form(&p.form));
    out.push_str(&format!("parameters = {}\n", toml_parameters(&p.parameters)));
    if let Some(d) = &p.disturbance {
        out.push_str(&format!(
            "disturbance = {}   # added to the forces of the TRUE plant only; may use t\n",
            toml_strings(d)
        ));
    }
    let multi = p.inputs.len() > 1 || p.outputs.len() > 1;
    if multi || p.inputs != ["u"] {
        out.push_str(&format!("inputs = {}\n", toml_strings(&p.inputs)));
    }
    if let [one] = p.outputs.as_slice()
        && !multi
    {
        out.push_str(&format!("output = {one:?}                     # the tracked output\n"));
    } else {
        out.push_str(&format!("outputs = {}   # the tracked outputs, one per input\n", toml_strings(&p.outputs)));
    }
    if !p.output_names.is_empty() {
        out.push_str(&format!("output_names = {}\n", toml_strings(&p.output_names)));
    }
    if !eq.output_units.is_empty() {
        out.push_str(&format!("output_units = {}\n", toml_strings(&eq.output_units)));
    } else if !eq.output_unit.is_empty() {
        out.push_str(&format!("output_unit = {:?}\n", eq.output_unit));
    }
    if !eq.input_units.is_empty() {
        out.push_str(&format!("input_units = {}\n", toml_strings(&eq.input_units)));
    } else if !eq.input_unit.is_empty() {
        out.push_str(&format!("input_unit = {:?}\n", eq.input_unit));
    }
    out.push_str(&format!(
        "excursion = {}                 # the run stops when any |.| exceeds [simulation] max_excursion\n",
        toml_strings(&p.excursion)
    ));
    out.push_str(&format!("initial_state = {}   # {}\n", toml_numbers(&eq.initial_state), p.state_names().join(", ")));
    if let Some(z) = &eq.equilibrium_state {
        out.push_str(&format!("equilibrium_state = {}\n", toml_numbers(z)));
    }
    match eq.equilibrium_input.as_slice() {
        [one] if !multi => out.push_str(&format!("equilibrium_input = {one:?}\n")),
        many => out.push_str(&format!("equilibrium_input = {}\n", toml_numbers(many))),
    }
    out.push_str("\n[model]                          # the controller's nominal model (no disturbance, no t)\n");
    if eq.model_has_own_equations {
        out.push_str(&toml_form(&eq.model.form));
        match eq.model.outputs.as_slice() {
            [one] if !multi => out.push_str(&format!("output = {one:?}\n")),
            many => out.push_str(&format!("outputs = {}\n", toml_strings(many))),
        }
    }
    let overrides: Vec<(String, f64)> = eq
        .model
        .parameters
        .iter()
        .filter(|(k, v)| eq.model_has_own_equations || p.parameter(k).is_none_or(|pv| pv.to_bits() != v.to_bits()))
        .cloned()
        .collect();
    out.push_str(&format!(
        "parameters = {}   # a missing parameter takes the plant's value\n",
        toml_parameters(&overrides)
    ));
    out
}

/// The output poles as TOML (`[controller] output_poles`).
pub fn poles_toml(poles: &[Complex64]) -> String {
    let items: Vec<String> = poles
        .iter()
        .map(|p| if p.im == 0.0 { format!("{:?}", p.re) } else { format!("[{:?}, {:?}]", p.re, p.im) })
        .collect();
    format!("[{}]", items.join(", "))
}

/// Per-output pole lists as a TOML table by output name (`[controller] output_poles` for several outputs).
pub fn pole_lists_toml(lists: &[Vec<Complex64>], names: &[String]) -> String {
    let items: Vec<String> = names.iter().zip(lists).map(|(n, p)| format!("{n} = {}", poles_toml(p))).collect();
    format!("{{ {} }}", items.join(", "))
}

/// The equations presets as TOML over the paper preset's controller, reference and simulation.
pub fn preset_text(name: &str) -> Option<&'static str> {
    Some(match name {
        "cart-pole-equations" => CART_POLE,
        "furuta" => FURUTA,
        "furuta-rig" => FURUTA_RIG,
        "ip02" => IP02,
        "double-cart-pole" => DOUBLE_CART_POLE,
        "pvtol" => PVTOL,
        "quadruple-tank" => QUADRUPLE_TANK,
        _ => return None,
    })
}

/// Eq. (2) in the equations format: the same plant as the `paper` preset, states [x, theta, x', theta'].
const CART_POLE: &str = r#"
[plant]
model = "equations"
coordinates = ["x", "theta"]
velocities = ["x_dot", "theta_dot"]
parameters = { m_c = 1.378, m_p = 0.051, l = 0.352, g = 9.81 }
mass_matrix = [["m_c + m_p", "m_p*l*cos(theta)"], ["m_p*l*cos(theta)", "m_p*l^2"]]
forces = ["u + m_p*l*theta_dot^2*sin(theta)", "m_p*g*l*sin(theta)"]
output = "x"
output_unit = "m"
input_unit = "N"
excursion = ["theta"]
initial_state = [0.13, -0.1, -0.13, 0.2]
"#;

/// The QUBE-Servo 2 text (shared by `furuta` and `furuta-rig`).
macro_rules! furuta_text {
    () => {
        r#"
[plant]
model = "equations"
coordinates = ["theta", "alpha"]
velocities = ["theta_dot", "alpha_dot"]
parameters = { m_r = 0.095, L_r = 0.085, m_p = 0.024, L_p = 0.129, g = 9.81, R_m = 8.4, k_t = 0.042, k_m = 0.042 }
mass_matrix = [["m_r*L_r^2/3 + m_p*L_r^2 + m_p*L_p^2/3*sin(alpha)^2", "m_p*L_p/2*L_r*cos(alpha)"], ["m_p*L_p/2*L_r*cos(alpha)", "m_p*L_p^2/3"]]
forces = ["k_t*(u - k_m*theta_dot)/R_m - 2*m_p*L_p^2/3*sin(alpha)*cos(alpha)*alpha_dot*theta_dot + m_p*L_p/2*L_r*sin(alpha)*alpha_dot^2", "m_p*L_p^2/3*sin(alpha)*cos(alpha)*theta_dot^2 + m_p*g*L_p/2*sin(alpha)"]
output = "theta"
output_unit = "rad"
input_unit = "V"
excursion = ["alpha"]
initial_state = [0.0, 0.05, 0.0, 0.0]
[robustness]
parameters = ["m_p", "L_p", "L_r"]
[controller]
c0 = 10.0
rho = 10.0
learning_gain = -0.4355
[reference]
peak_to_peak = 0.5
[simulation]
max_excursion = 0.3
"#
    };
}

/// Quanser QUBE-Servo 2 rotary (Furuta) pendulum: arm angle theta (output), pendulum angle alpha from
/// upright, motor voltage u. Both links uniform rods pivoted at an end: J_r = m_r L_r^2 / 3,
/// J_p = m_p L_p^2 / 3, pendulum centre of mass at L_p / 2; motor torque k_t (u - k_m theta') / R_m.
const FURUTA: &str = furuta_text!();

/// The QUBE-Servo 2 as the rig sees it: 2048-count encoders on both angles (2 pi / 2048 rad), the
/// voltage limited to +-10 V, 500 Hz control (integrated in 4 substeps), rates by a filtered difference.
const FURUTA_RIG: &str = concat!(
    furuta_text!(),
    r#"step_s = 0.002
substeps = 4
[rig]
quantization = [0.0030679615757712823, 0.0030679615757712823, 0.0, 0.0]
velocity_estimate = "difference"
velocity_filter_hz = 50.0
input_limit = 10.0
"#
);

/// Quanser IP02 cart with the long (24 inch) pendulum, motor voltage input V, theta from upright.
///
/// Lagrangian of the cart (mass M) and the pendulum (mass m_p, pivot to centre of mass l_p, inertia J_p
/// about the centre of mass, its centre of mass at (x + l_p sin theta, l_p cos theta)):
/// ```text
/// [M + m_p            m_p l_p cos theta ] [x''    ]   [F + m_p l_p sin theta theta'^2]
/// [m_p l_p cos theta  J_p + m_p l_p^2   ] [theta''] = [m_p g l_p sin theta - B_p theta']
/// F = K_g k_t / (R_m r_mp) V - (K_g^2 k_t k_m / (R_m r_mp^2) + B_eq) x'
/// ```
/// (1.72 N/V; the back-EMF adds 7.72 N s/m to B_eq = 4.3 N s/m). Encoders 2.275e-5 m and 2 pi / 4096 rad,
/// |V| <= 10 V, 1 kHz, rates by a difference through a 50 Hz low-pass, the input one sample late (the
/// DAQ's computation).
const IP02: &str = r#"
[plant]
model = "equations"
coordinates = ["x", "theta"]
velocities = ["x_dot", "theta_dot"]
parameters = { M = 0.57, m_p = 0.230, l_p = 0.3302, J_p = 7.88e-3, B_p = 0.0024, K_g = 3.71, r_mp = 6.35e-3, R_m = 2.6, k_t = 7.67e-3, k_m = 7.67e-3, B_eq = 4.3, g = 9.81 }
mass_matrix = [["M + m_p", "m_p*l_p*cos(theta)"], ["m_p*l_p*cos(theta)", "J_p + m_p*l_p^2"]]
forces = ["K_g*k_t/(R_m*r_mp)*u - (K_g^2*k_t*k_m/(R_m*r_mp^2) + B_eq)*x_dot + m_p*l_p*sin(theta)*theta_dot^2", "m_p*g*l_p*sin(theta) - B_p*theta_dot"]
output = "x"
output_unit = "m"
input_unit = "V"
excursion = ["theta"]
initial_state = [0.0, 0.0, 0.0, 0.0]
[robustness]
parameters = ["M", "m_p", "l_p"]
[controller]
c0 = 10.0
rho = 10.0
learning_gain = -2.0
[reference]
peak_to_peak = 0.2
period_s = 4.0
transition_s = 1.0
[simulation]
step_s = 0.001
max_excursion = 0.3
[rig]
delay_samples = 1
quantization = [2.275e-5, 0.0015339807878856412, 0.0, 0.0]
velocity_estimate = "difference"
velocity_filter_hz = 50.0
input_limit = 10.0
"#;

/// Double inverted pendulum on a cart, absolute angles from upright, point masses: two unstable zeros.
const DOUBLE_CART_POLE: &str = r#"
[plant]
model = "equations"
coordinates = ["x", "theta_1", "theta_2"]
velocities = ["x_dot", "theta_1_dot", "theta_2_dot"]
parameters = { m_c = 1.0, m_1 = 0.1, m_2 = 0.1, l_1 = 0.5, l_2 = 0.5, g = 9.81 }
mass_matrix = [["m_c + m_1 + m_2", "(m_1 + m_2)*l_1*cos(theta_1)", "m_2*l_2*cos(theta_2)"], ["(m_1 + m_2)*l_1*cos(theta_1)", "(m_1 + m_2)*l_1^2", "m_2*l_1*l_2*cos(theta_1 - theta_2)"], ["m_2*l_2*cos(theta_2)", "m_2*l_1*l_2*cos(theta_1 - theta_2)", "m_2*l_2^2"]]
forces = ["u + (m_1 + m_2)*l_1*sin(theta_1)*theta_1_dot^2 + m_2*l_2*sin(theta_2)*theta_2_dot^2", "-m_2*l_1*l_2*sin(theta_1 - theta_2)*theta_2_dot^2 + (m_1 + m_2)*g*l_1*sin(theta_1)", "m_2*l_1*l_2*sin(theta_1 - theta_2)*theta_1_dot^2 + m_2*g*l_2*sin(theta_2)"]
output = "x"
output_unit = "m"
input_unit = "N"
excursion = ["theta_1", "theta_2"]
initial_state = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[robustness]
parameters = ["m_c", "l_1", "l_2"]
spread = 0.15
[controller]
c0 = 10.0
rho = 10.0
learning_gain = -8.0
"#;

/// The planar VTOL of Hauser, Sastry and Meyer (1992), normalised (g = 1), epsilon = 0.1: thrust u1 along
/// the body axis, moment u2 (with the coupling epsilon u2 into the translation); outputs x and y (relative
/// degree 2 each, D = [[0, epsilon], [1, 0]] at hover), one unstable zero at +1/sqrt(epsilon) = 3.162.
/// Hover: equilibrium_input = [1, 0]. The path: a unit rectangle in (x, y) with S-curve sides, y a quarter
/// period behind x (|theta| stays below 0.24 rad).
const PVTOL: &str = r#"
[plant]
model = "equations"
coordinates = ["x", "y", "theta"]
velocities = ["x_dot", "y_dot", "theta_dot"]
inputs = ["thrust", "moment"]
parameters = { epsilon = 0.1 }
mass_matrix = [["1", "0", "0"], ["0", "1", "0"], ["0", "0", "1"]]
forces = ["-thrust*sin(theta) + epsilon*moment*cos(theta)", "thrust*cos(theta) + epsilon*moment*sin(theta) - 1", "moment"]
outputs = ["x", "y"]
excursion = ["theta"]
initial_state = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
equilibrium_input = [1.0, 0.0]
[controller]
output_poles = { x = [-2.0], y = [-2.0] }
rho = 2.0
learning_rate = -2.0
[reference]
shape = "s-curve"
period_s = 20.0
peak_to_peak = 1.0
transition_s = 5.0
[reference.outputs.y]
delay_s = 5.0
[simulation]
step_s = 0.01
max_excursion = 0.3
[robustness]
parameters = ["epsilon"]
spread = 0.2
"#;

/// The quadruple tank of Johansson (2000), operating point P+ (non-minimum phase): levels h1..h4 [cm],
/// pump voltages v1, v2 [V] (both 3.15 V at the operating point); outputs the lower levels h1, h2 (relative
/// degree 1, D = diag(gamma1 k1 / A1, gamma2 k2 / A2)), zeros +0.012759 and -0.056247 1/s. The excursion is
/// the levels' deviation from 10 cm, so max_excursion = 10 keeps them in 0 .. 20 cm.
const QUADRUPLE_TANK: &str = r#"
[plant]
model = "equations"
states = ["h1", "h2", "h3", "h4"]
inputs = ["v1", "v2"]
parameters = { A1 = 28.0, A2 = 32.0, A3 = 28.0, A4 = 32.0, a1 = 0.071, a2 = 0.057, a3 = 0.071, a4 = 0.057, k1 = 3.14, k2 = 3.29, gamma1 = 0.43, gamma2 = 0.34, g = 981.0 }
derivatives = ["-a1/A1*sqrt(2*g*h1) + a3/A1*sqrt(2*g*h3) + gamma1*k1/A1*v1", "-a2/A2*sqrt(2*g*h2) + a4/A2*sqrt(2*g*h4) + gamma2*k2/A2*v2", "-a3/A3*sqrt(2*g*h3) + (1 - gamma2)*k2/A3*v2", "-a4/A4*sqrt(2*g*h4) + (1 - gamma1)*k1/A4*v1"]
outputs = ["h1", "h2"]
output_units = ["cm", "cm"]
input_units = ["V", "V"]
excursion = ["h1 - 10", "h2 - 10", "h3 - 10", "h4 - 10"]
initial_state = [12.441864220183483, 13.166812925360238, 4.730260670665678, 4.986334403669725]
equilibrium_state = [12.441864220183483, 13.166812925360238, 4.730260670665678, 4.986334403669725]
equilibrium_input = [3.15, 3.15]
[controller]
rho = 0.1
learning_rate = -0.1
[reference]
shape = "s-curve"
period_s = 400.0
peak_to_peak = 1.0
transition_s = 100.0
[reference.outputs.h2]
delay_s = 100.0
[simulation]
step_s = 0.1
max_excursion = 10.0
[robustness]
parameters = ["gamma1", "gamma2"]
spread = 0.2
"#;

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;
    use num_complex::Complex64;

    fn apply(text: &str) -> anyhow::Result<crate::config::Setup> {
        let base = crate::config::Setup::paper_law(nmp_ilc::CartPoleExperiment::paper());
        crate::config::ConfigFile::parse(text, "test")?.apply(&base)
    }

    /// The multi-input presets parse, design, and their TOML parses back to the same setup (no run).
    #[test]
    fn the_multi_input_presets_round_trip_and_design() {
        for (name, m) in [("pvtol", 2), ("quadruple-tank", 2)] {
            let setup = crate::config::preset(name).unwrap();
            let eq = setup.equations.as_deref().unwrap();
            assert_eq!((eq.plant.inputs.len(), eq.equilibrium_input.len()), (m, m), "{name}");
            let c = super::square_controller(eq, &setup.experiment).unwrap();
            assert_eq!(c.outputs(), m);
            let text = crate::config::to_toml(&setup, name);
            let again = apply(&text).unwrap_or_else(|e| panic!("{name}: {e:#}\n{text}"));
            assert_eq!(again.equations, setup.equations, "{name}");
            let g = super::experiment(eq, &setup.experiment).unwrap();
            assert_eq!((g.channels(), g.references().unwrap().len()), (m, m), "{name}");
        }
        let pvtol = crate::config::preset("pvtol").unwrap();
        let eq = pvtol.equations.as_deref().unwrap();
        assert_eq!(eq.output_poles, Some(vec![vec![Complex64::new(-2.0, 0.0)]; 2]));
    }

    #[test]
    fn multi_input_keys_are_checked_by_name() {
        let base = crate::equations::preset_text("pvtol").unwrap();
        let with = |from: &str, to: &str| {
            assert!(base.contains(from), "{from}");
            apply(&base.replace(from, to)).map(|_| ()).unwrap_err().to_string()
        };
        let poles = "output_poles = { x = [-2.0], y = [-2.0] }";
        let e = with(poles, "output_poles = { x = [-2.0], z = [-2.0] }");
        assert!(e.contains("output_poles.z"), "{e}");
        let e = with(poles, "output_poles = { x = [-2.0] }");
        assert!(e.contains("output_poles.y") && e.contains("missing"), "{e}");
        let e = with(poles, "output_poles = [-2.0]");
        assert!(e.contains("table"), "{e}");
        let e = with("equilibrium_input = [1.0, 0.0]", "equilibrium_input = 1.0");
        assert!(e.contains("equilibrium_input") && e.contains("2 values"), "{e}");
        let e = with("equilibrium_input = [1.0, 0.0]", "equilibrium_input = [1.0]");
        assert!(e.contains("equilibrium_input"), "{e}");
        let e = with("outputs = [\"x\", \"y\"]", "outputs = [\"x\"]");
        assert!(e.contains("outputs") && e.contains("as many"), "{e}");
        let e = with("outputs = [\"x\", \"y\"]", "outputs = [\"x\", \"y\"]\noutput = \"x\"");
        assert!(e.contains("output and [plant] outputs"), "{e}");
        let e = with("excursion = [\"theta\"]", "excursion = [\"theta\"]\ninput_unit = \"N\"");
        assert!(e.contains("input_units"), "{e}");
        let e = with("excursion = [\"theta\"]", "excursion = [\"theta\"]\ninput_units = [\"N\"]");
        assert!(e.contains("input_units"), "{e}");
        let e = with("excursion = [\"theta\"]", "excursion = [\"theta\"]\noutput_count = 2");
        assert!(e.contains("output_count"), "{e}");
        // One input: a bare number and the single-input keys as today.
        let one = crate::equations::preset_text("cart-pole-equations").unwrap();
        let s = apply(&format!("{one}equilibrium_input = 0.0\n")).unwrap();
        assert_eq!(s.equations.unwrap().equilibrium_input, vec![0.0]);
    }

    /// On the linearized loop of every preset, v -> psi is b0 / (s + rho): the plant's closed loop
    /// C_y (sI - A_cl)^-1 B times the inversion's 1 + X (sI - Qu)^-1 P, and the factor A(s) is all-pass.
    #[test]
    fn every_preset_has_the_learning_map_b0_over_s_plus_rho() {
        for name in ["cart-pole-equations", "furuta", "double-cart-pole"] {
            let setup = crate::config::preset(name).unwrap();
            let g = setup.general().unwrap().unwrap();
            let c = g.controller().unwrap();
            let d = c.design();
            let (a, b) = (d.closed_loop(), &c.linearization().b);
            let n = a.nrows();
            for w in [0.0, 0.3, 1.0, 3.0, 10.0, 42.0, 300.0] {
                let s = Complex64::new(0.0, w);
                let lhs = DMatrix::<Complex64>::identity(n, n) * s - a.map(|v| Complex64::new(v, 0.0));
                let x = lhs.lu().solve(&b.map(|v| Complex64::new(v, 0.0))).unwrap();
                let plant = (d.c_y().map(|v| Complex64::new(v, 0.0)) * x)[(0, 0)];
                let inverse = d.inverse_all_pass(s).unwrap();
                let want = Complex64::new(d.b0(), 0.0) / (s + d.rho());
                let got = plant * inverse;
                assert!((got - want).norm() <= 1e-9 * want.norm(), "{name} at w = {w}: {got} vs {want}");
                assert!((inverse.norm() - 1.0).abs() < 1e-9, "{name}: |A(jw)| = {} at {w}", 1.0 / inverse.norm());
            }
        }
    }
}
