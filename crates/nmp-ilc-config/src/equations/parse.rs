//! [`EquationsSetup`], a plant and its nominal model in the equations format, and its parsing from the
//! `[plant]` and `[model]` sections ([`apply`]: whole equations, or a partial override of a base's) and from
//! `[controller] output_poles` ([`parse_output_pole_lists`]).

use std::collections::BTreeMap;

use crate::error::{ConfigError, Result};
use nmp_ilc::{EquationsForm, EquationsSpec, FrictionModel};
use num_complex::Complex64;

use crate::config::schema::{ModelSection, NumberOrList, PlantSection};
use crate::messages::short;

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
    /// `[plant] coulomb_friction`: the coordinate and the level of exact Coulomb friction (true plant only).
    pub coulomb_friction: Option<(String, f64)>,
    /// `[plant] friction_model`: how that friction is integrated (the switched system by default).
    pub friction_model: FrictionModel,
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
            ("coulomb_friction", self.coulomb_friction.is_some()),
        ];
        given.into_iter().filter(|g| g.1).map(|g| g.0).collect()
    }
}

fn form_of(
    section: &'static str,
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
        return Err(ConfigError::MixedForms { table: section, first: a, second: b });
    }
    if second.iter().any(|&g| g) {
        let names = ["coordinates", "velocities", "mass_matrix", "forces"];
        if let Some(i) = second.iter().position(|&g| !g) {
            return Err(ConfigError::MissingKey {
                table: section,
                key: names[i].into(),
                detail: format!(" (the mass-matrix form needs {})", names.join(", ")),
            });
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
            return Err(ConfigError::MissingKey {
                table: section,
                key: ["states", "derivatives"][i].into(),
                detail: " (the first-order form needs states and derivatives)".into(),
            });
        }
        return Ok(Some(EquationsForm::FirstOrder {
            states: states.clone().unwrap_or_default(),
            derivatives: derivatives.clone().unwrap_or_default(),
        }));
    }
    Ok(None)
}

/// `output` (one) or `outputs` (several) of `[section]`, not both.
fn outputs_of(
    section: &'static str,
    output: &Option<String>,
    outputs: &Option<Vec<String>>,
) -> Result<Option<Vec<String>>> {
    match (output, outputs) {
        (Some(_), Some(_)) => Err(ConfigError::BothGiven {
            table: section,
            first: "output",
            second: "outputs",
            hint: " (output for one tracked output, outputs for several)",
        }),
        (Some(o), None) => Ok(Some(vec![o.clone()])),
        (None, Some(o)) => Ok(Some(o.clone())),
        (None, None) => Ok(None),
    }
}

/// A library error about a parameter of `[table]` (`[plant] <the library's message>`).
fn parameter_in(table: &'static str, error: nmp_ilc::Error) -> ConfigError {
    ConfigError::ParameterIn { table, error: Box::new(error) }
}

fn parameters_of(map: &Option<BTreeMap<String, f64>>) -> Vec<(String, f64)> {
    map.as_ref().map(|m| m.iter().map(|(k, v)| (k.clone(), *v)).collect()).unwrap_or_default()
}

/// Applies a `[plant]` and `[model]` of the equations format over `base` (None: the file must give whole
/// equations).
pub fn apply(plant: &PlantSection, model: &ModelSection, base: Option<&EquationsSetup>) -> Result<EquationsSetup> {
    if let Some(key) = plant.cart_pole_keys_given().first() {
        return Err(ConfigError::KeyOfOtherKind {
            table: "plant",
            keys: vec![key.to_string()],
            kind: "the cart-pole model",
            note: "; an equations plant (model = \"equations\") takes its parameters in [plant] parameters".into(),
        });
    }
    if let Some(key) = model.cart_pole_keys_given().first() {
        return Err(ConfigError::KeyOfOtherKind {
            table: "model",
            keys: vec![key.to_string()],
            kind: "the cart-pole model",
            note: "; an equations model takes [model] parameters".into(),
        });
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
            let outputs =
                outputs_of("plant", &plant.output, &plant.outputs)?.ok_or_else(|| ConfigError::MissingKey {
                    table: "plant",
                    key: "output".into(),
                    detail: format!(" (the tracked output; outputs = [..] for several){whole}"),
                })?;
            let initial_state = plant.initial_state.clone().ok_or_else(|| ConfigError::MissingKey {
                table: "plant",
                key: "initial_state".into(),
                detail: whole.into(),
            })?;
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
                coulomb_friction: None,
                friction_model: FrictionModel::Switched,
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
                            let requirement = format!("{name:?} is an input of the plant, not a parameter");
                            return Err(ConfigError::invalid_entries("plant", "parameters", requirement));
                        }
                        s.plant.parameters.push((name.clone(), *value));
                        if !s.model_has_own_equations {
                            s.model.parameters.push((name.clone(), *value));
                        }
                        continue;
                    }
                    s.plant = s.plant.with_parameter(name, *value).map_err(|error| parameter_in("plant", error))?;
                    if !s.model_has_own_equations && s.model.parameter(name).is_some() {
                        s.model = s.model.with_parameter(name, *value).map_err(|error| parameter_in("model", error))?;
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
        (None, None) => {
            return Err(ConfigError::MissingKeys {
                model: "equations",
                needs: "the equations: coordinates, velocities, mass_matrix, forces (or states, derivatives), output, \
                        initial_state",
            });
        }
    };
    if let Some(c) = &plant.coulomb_friction {
        setup.coulomb_friction = Some((c.coordinate.clone(), c.level));
    }
    if let Some(name) = &plant.friction_model {
        setup.friction_model = FrictionModel::from_name(name).ok_or_else(|| {
            ConfigError::unknown_name("plant", "friction_model", name, &["switched", "sampled"], false)
        })?;
    }
    if let Some(z) = &plant.equilibrium_state {
        setup.equilibrium_state = Some(z.clone());
    }
    let m = setup.plant.inputs.len();
    let input_list = setup.plant.inputs.join(", ");
    match &plant.equilibrium_input {
        Some(NumberOrList::One(u)) if m == 1 => setup.equilibrium_input = vec![*u],
        Some(NumberOrList::One(u)) => {
            let requirement = format!("the plant has {m} inputs ({input_list}): give a list of {m} values");
            return Err(ConfigError::invalid("plant", "equilibrium_input", short(*u), requirement));
        }
        Some(NumberOrList::Many(u)) if u.len() == m => setup.equilibrium_input = u.clone(),
        Some(NumberOrList::Many(u)) => {
            let requirement = format!("{} values for {m} inputs ({input_list})", u.len());
            return Err(ConfigError::invalid_entries("plant", "equilibrium_input", requirement));
        }
        None if setup.equilibrium_input.len() != m => setup.equilibrium_input = vec![0.0; m],
        None => {}
    }
    if let Some(bad) = setup.equilibrium_input.iter().find(|u| !u.is_finite()) {
        return Err(ConfigError::invalid("plant", "equilibrium_input", bad, "must be finite"));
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
            (Some(_), Some(_)) => {
                return Err(ConfigError::BothGiven { table: "plant", first: one, second: list, hint: "" });
            }
            (Some(_), None) if count != 1 => {
                let entry = one.strip_suffix("_unit").unwrap_or(one);
                return Err(ConfigError::ForOne { table: "plant", key: one, entry, count, list });
            }
            (Some(u), None) => {
                *unit = u.clone();
                units.clear();
            }
            (None, Some(list_values)) if list_values.len() != count => {
                let requirement = format!("{} units for {count} entries", list_values.len());
                return Err(ConfigError::invalid_entries("plant", list, requirement));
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
            return Err(ConfigError::invalid(
                "model",
                "inputs",
                format!("[{}]", setup.model.inputs.join(", ")),
                format!("the model's inputs must be the plant's ([{input_list}])"),
            ));
        }
    } else if model.output.is_some() || model.outputs.is_some() || model.inputs.is_some() {
        return Err(ConfigError::ModelKeysWithoutEquations);
    }
    if setup.plant.outputs.len() != m {
        let requirement = format!(
            "{} tracked outputs for {m} inputs ({input_list}): give as many inputs as outputs",
            setup.plant.outputs.len()
        );
        return Err(ConfigError::invalid_entries("plant", "outputs", requirement));
    }
    if let Some(p) = &model.parameters {
        for (name, value) in p {
            if setup.model_has_own_equations && setup.model.parameter(name).is_none() {
                if setup.model.inputs.contains(name) {
                    let requirement = format!("{name:?} is an input of the model, not a parameter");
                    return Err(ConfigError::invalid_entries("model", "parameters", requirement));
                }
                setup.model.parameters.push((name.clone(), *value));
            } else {
                setup.model = setup.model.with_parameter(name, *value).map_err(|error| parameter_in("model", error))?;
            }
        }
    }
    for (section, spec) in [("plant", &setup.plant), ("model", &setup.model)] {
        if let Some((name, value)) = spec.parameters.iter().find(|(_, v)| !(v.is_finite() && v.abs() <= MAX_PARAMETER))
        {
            let requirement = "must be finite with |.| <= 1e12";
            return Err(ConfigError::invalid(section, format!("parameters.{name}"), short(*value), requirement));
        }
    }
    for (key, values) in
        [("initial_state", Some(&setup.initial_state)), ("equilibrium_state", setup.equilibrium_state.as_ref())]
    {
        if let Some(bad) = values.into_iter().flatten().find(|v| !(v.is_finite() && v.abs() <= 1e6)) {
            let requirement = format!("{} must be finite with |.| <= 1e6", short(*bad));
            return Err(ConfigError::invalid_entries("plant", key, requirement));
        }
    }
    if let Some(bad) = setup.equilibrium_input.iter().find(|u| !(u.is_finite() && u.abs() <= 1e6)) {
        let requirement = "must be finite with |.| <= 1e6";
        return Err(ConfigError::invalid("plant", "equilibrium_input", short(*bad), requirement));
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
                return Err(ConfigError::invalid_entries(
                    "controller",
                    format!("output_poles.{unknown}"),
                    format!("no tracked output {unknown:?} (the outputs: {})", names.join(", ")),
                ));
            }
            names
                .iter()
                .map(|name| match table.get(name) {
                    Some(toml::Value::Array(list)) => parse_poles(&format!("output_poles.{name}"), list),
                    Some(other) => Err(ConfigError::invalid_entries(
                        "controller",
                        format!("output_poles.{name}"),
                        format!("a {} where a list of poles belongs", other.type_str()),
                    )),
                    None => Err(ConfigError::MissingKey {
                        table: "controller",
                        key: format!("output_poles.{name}"),
                        detail: format!(": the table needs a list for every output ({})", names.join(", ")),
                    }),
                })
                .collect()
        }
        other if names.len() == 1 => {
            let requirement = format!("a {} where a list of poles belongs", other.type_str());
            Err(ConfigError::invalid_entries("controller", "output_poles", requirement))
        }
        other => Err(ConfigError::invalid_entries(
            "controller",
            "output_poles",
            format!(
                "a {} where a table of pole lists by output name belongs ({} outputs: e.g. output_poles = {{ {} }})",
                other.type_str(),
                names.len(),
                names.iter().map(|n| format!("{n} = [-2.0]")).collect::<Vec<_>>().join(", ")
            ),
        )),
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
                _ => Err(ConfigError::invalid_entries(
                    "controller",
                    format!("{key}[{i}]"),
                    "a pair [re, im] must hold two numbers",
                )),
            },
            other => number(other).map(|re| Complex64::new(re, 0.0)).ok_or_else(|| {
                ConfigError::invalid_entries(
                    "controller",
                    format!("{key}[{i}]"),
                    format!("a {} where a number or a pair [re, im] belongs", other.type_str()),
                )
            }),
        })
        .collect::<Result<_>>()?;
    let (lo, hi) = nmp_ilc::design::RATE_RANGE;
    if let Some((i, p)) = poles.iter().enumerate().find(|(_, p)| !(p.re < 0.0 && (lo..=hi).contains(&p.norm()))) {
        return Err(ConfigError::invalid(
            "controller",
            format!("{key}[{i}]"),
            format!("{} + {}i", short(p.re), short(p.im)),
            "must have Re < 0 and a magnitude in [1e-6, 1e6] 1/s",
        ));
    }
    Ok(poles)
}
