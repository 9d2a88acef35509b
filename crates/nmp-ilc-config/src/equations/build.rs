//! An [`EquationsSetup`] compiled: its plant and model checked where the run starts and the design
//! linearizes, the output poles, the square controller of a multi-input plant and the general experiment
//! built with the setup's other sections; the warnings about the equations.

use crate::error::{ConfigError, Result};
use nmp_ilc::{EquationsPlant, GeneralController, GeneralExperiment, linearize, relative_degree, relative_degrees};
use num_complex::Complex64;

use super::parse::EquationsSetup;

/// The model compiled (once; its keys named as the plant's where the model is the plant's equations) and
/// checked against the setup and the true `plant`: `(model, z_eq)`.
fn model_and_equilibrium(eq: &EquationsSetup, plant: &EquationsPlant) -> Result<(EquationsPlant, Vec<f64>)> {
    let m = eq.plant.inputs.len();
    if m > nmp_ilc::MAX_CHANNELS {
        let requirement =
            format!("{m} inputs: at most {} inputs (= tracked outputs) are supported", nmp_ilc::MAX_CHANNELS);
        return Err(ConfigError::invalid_entries("plant", "inputs", requirement));
    }
    let model_section = if eq.model_has_own_equations { "model" } else { "plant" };
    let model = EquationsPlant::new(&eq.model, model_section, false)?;
    let n = nmp_ilc::SmoothPlant::state_dim(&model);
    let equilibrium_state = eq.equilibrium_state.clone().unwrap_or_else(|| vec![0.0; n]);
    if equilibrium_state.len() != n {
        let requirement = format!("{} values for {n} states", equilibrium_state.len());
        return Err(ConfigError::invalid_entries("plant", "equilibrium_state", requirement));
    }
    if eq.initial_state.len() != n {
        let requirement =
            format!("{} values for {n} states ({})", eq.initial_state.len(), eq.plant.state_names().join(", "));
        return Err(ConfigError::invalid_entries("plant", "initial_state", requirement));
    }
    if let Some(bad) = eq.initial_state.iter().chain(&equilibrium_state).find(|v| !v.is_finite()) {
        let requirement = format!("{bad} is not finite");
        return Err(ConfigError::invalid_entries("plant", "initial_state or equilibrium_state", requirement));
    }
    let m = eq.model.inputs.len();
    if eq.equilibrium_input.len() != m {
        let requirement = format!("{} values for {m} inputs", eq.equilibrium_input.len());
        return Err(ConfigError::invalid_entries("plant", "equilibrium_input", requirement));
    }
    check_points(eq, plant, &model, &equilibrium_state)?;
    Ok((model, equilibrium_state))
}

/// The equations finite where the run starts and the design linearizes: the true plant's entries (with its
/// disturbance, at t = 0) and excursions at the initial state, the model's entries and their derivatives
/// and the excursions at the equilibrium. The keys are the plant's where the model is the plant's.
fn check_points(
    eq: &EquationsSetup,
    plant: &EquationsPlant,
    model: &EquationsPlant,
    equilibrium_state: &[f64],
) -> Result<()> {
    let (z0, u_eq) = (&eq.initial_state, &eq.equilibrium_input);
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
    let at_keys = |keys: String| move |source| ConfigError::AtKeys { keys, source: Box::new(source) };
    let lin = linearize(model, equilibrium_state, &eq.equilibrium_input)
        .map_err(at_keys("[plant] equations linearized at equilibrium_state, equilibrium_input".into()))?;
    let degrees = if eq.model.outputs.len() == 1 {
        vec![
            relative_degree(&lin.a, &lin.b, &lin.c_p)
                .map_err(at_keys(format!("[plant] output = {:?} (of the model)", eq.model.outputs[0])))?,
        ]
    } else {
        relative_degrees(&lin.a, &lin.b, &lin.c_p)
            .map_err(at_keys(format!("[plant] outputs = [{}] (of the model)", eq.model.outputs.join(", "))))?
    };
    Ok(degrees.iter().map(|&r| vec![Complex64::new(-c0, 0.0); r.saturating_sub(1)]).collect())
}

/// The square controller of a (multi-input) equations setup on its nominal model
/// ([`GeneralController::square`]): the equations, the equilibrium and the design checked.
pub fn square_controller(
    eq: &EquationsSetup,
    controller: &nmp_ilc::ControllerSpec,
) -> Result<GeneralController<EquationsPlant>> {
    let plant = true_plant(eq)?;
    let (model, equilibrium_state) = model_and_equilibrium(eq, &plant)?;
    let poles = output_pole_lists(eq, &model, &equilibrium_state, controller.c0)?;
    Ok(GeneralController::square(model, equilibrium_state, eq.equilibrium_input.clone(), &poles, controller.rho)?)
}

/// The plant and model compiled, and the general experiment built with the setup's shared settings (m
/// inputs and tracked outputs; one reference per output: `[reference]` with `[reference.outputs.NAME]`).
pub fn experiment(
    eq: &EquationsSetup,
    controller: &nmp_ilc::ControllerSpec,
    reference: &nmp_ilc::ReferenceSpec,
    simulation: &nmp_ilc::SimulationSpec,
) -> Result<GeneralExperiment<EquationsPlant, EquationsPlant>> {
    let plant = true_plant(eq)?;
    let (model, equilibrium_state) = model_and_equilibrium(eq, &plant)?;
    let output_poles = output_pole_lists(eq, &model, &equilibrium_state, controller.c0)?;
    let names = eq.model.resolved_output_names();
    let mut output_references = Vec::new();
    if !eq.reference_outputs.is_empty() {
        output_references = vec![nmp_ilc::OutputReference::default(); names.len()];
        for (name, overrides) in &eq.reference_outputs {
            let Some(i) = names.iter().position(|n| n == name) else {
                return Err(ConfigError::UnknownOutput {
                    table: format!("reference.outputs.{name}"),
                    name: name.clone(),
                    outputs: names.clone(),
                });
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
        rho: controller.rho,
        learning_gain: controller.learning_gain,
        wait_periods: controller.wait_periods,
        reference: *reference,
        reference_delay_s: eq.reference_delay_s,
        output_references,
        simulation: *simulation,
    })
}

/// The true plant of the setup, with its `[plant] coulomb_friction`.
///
/// # Errors
/// The equations' errors; `[plant] coulomb_friction` on a first-order plant or an unknown coordinate, or a
/// level that is not finite and > 0.
pub fn true_plant(eq: &EquationsSetup) -> Result<EquationsPlant> {
    let plant = EquationsPlant::new(&eq.plant, "plant", true)?;
    let Some((coordinate, level)) = &eq.coulomb_friction else { return Ok(plant) };
    plant.with_coulomb_friction(coordinate, *level, eq.friction_model).map_err(|source| ConfigError::InvalidWith {
        table: "plant",
        key: "coulomb_friction",
        value: format!("{{ coordinate = {coordinate:?}, level = {} }}", crate::messages::short(*level)),
        source: Box::new(source),
    })
}
