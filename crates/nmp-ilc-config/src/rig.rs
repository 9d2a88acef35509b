//! `[rig]`: what a real rig does to the signals (delay, quantization, noise, differenced rates, input
//! limit), applied in simulation between the plant and the controller ([`nmp_ilc::rig`]): the section applied
//! over the effects ([`RigSection::apply`]; the section's type is the schema's), checked against a setup's
//! plant ([`validate`]), the step API and the plant through the rig ([`Setup::learning_controller`], [`run`]), and
//! the section as TOML ([`to_toml`]).

use crate::error::{ConfigError, Result};
use nmp_ilc::InputError;
use nmp_ilc::rig::{RigEffects, RigPlant, VelocityEstimate};
use nmp_ilc::{GeneralExperiment, LawSpec, Observer, RunReport, SmoothPlant};

pub use crate::config::schema::RigSection;
use crate::config::setup::{DynController, Setup};
use crate::messages::short;
use crate::plants::{ExperimentTask, NominalModel, TruePlant};

impl RigSection {
    /// Applies the given keys over `rig`.
    ///
    /// # Errors
    /// A negative seed or delay, an unknown velocity estimate (naming key and value).
    pub fn apply(&self, rig: &mut RigEffects) -> Result<()> {
        if let Some(s) = self.seed {
            if s < 0 {
                return Err(ConfigError::invalid("rig", "seed", s, "must be an integer >= 0"));
            }
            rig.seed = s as u64;
        }
        if let Some(d) = self.delay_samples {
            if !(0..=nmp_ilc::rig::MAX_DELAY_SAMPLES as i64).contains(&d) {
                let requirement = format!("must be an integer in 0 ..= {}", nmp_ilc::rig::MAX_DELAY_SAMPLES);
                return Err(ConfigError::invalid("rig", "delay_samples", d, requirement));
            }
            rig.delay_samples = d as usize;
        }
        if let Some(q) = &self.quantization {
            rig.quantization = q.clone();
        }
        if let Some(n) = &self.noise_std {
            rig.noise_std = n.clone();
        }
        if let Some(v) = &self.velocity_estimate {
            rig.velocity_estimate = VelocityEstimate::from_name(v).ok_or_else(|| {
                ConfigError::unknown_name("rig", "velocity_estimate", v, &["measured", "difference"], false)
            })?;
        }
        // 0 turns the filter or the limit off (so that a file can switch off a preset's).
        if let Some(f) = self.velocity_filter_hz {
            rig.velocity_filter_hz = (f != 0.0).then_some(f);
        }
        match &self.input_limit {
            None => {}
            Some(toml::Value::Float(l)) => {
                rig.input_limit = (*l != 0.0).then_some(*l);
                rig.input_limits.clear();
            }
            Some(toml::Value::Integer(l)) => {
                rig.input_limit = (*l != 0).then_some(*l as f64);
                rig.input_limits.clear();
            }
            Some(toml::Value::Array(list)) => {
                let values: Option<Vec<f64>> =
                    list.iter().map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64))).collect();
                let values = values.ok_or_else(|| {
                    ConfigError::invalid_entries("rig", "input_limit", "a list must hold numbers, one limit per input")
                })?;
                if let Some(bad) = values.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
                    let requirement = "each limit must be finite and > 0";
                    return Err(ConfigError::invalid("rig", "input_limit", short(*bad), requirement));
                }
                rig.input_limit = None;
                rig.input_limits = values;
            }
            Some(other) => {
                let requirement = "a number, or a list of one number per input";
                return Err(ConfigError::invalid("rig", "input_limit", other, requirement));
            }
        }
        Ok(())
    }
}

/// Checks the rig of `setup` against its plant (state size, step) and the delayed sampled loop.
///
/// # Errors
/// The offending key and value.
pub fn validate(setup: &Setup) -> Result<()> {
    let rig = &setup.rig;
    let dim = setup.state_names().len();
    let h = setup.simulation.step_s;
    rig.validate(dim, h).map_err(|e| match e {
        nmp_ilc::Error::Input(InputError::InvalidParameter { name, value, requirement }) => {
            ConfigError::invalid("rig", name, short(value), requirement)
        }
        nmp_ilc::Error::Input(InputError::LengthMismatch { what, got, .. }) => ConfigError::invalid_entries(
            "rig",
            what,
            format!(
                "has {got} values; the plant has {dim} states ({}): give one per state",
                setup.state_names().join(", ")
            ),
        ),
        other => ConfigError::in_table("rig", other),
    })?;
    let inputs = setup.channels();
    if !rig.input_limits.is_empty() && rig.input_limits.len() != inputs {
        let got = rig.input_limits.len();
        return Err(ConfigError::WrongCount { table: "rig", key: "input_limit", got, expected: inputs, per: "input" });
    }
    if rig.velocity_estimate == VelocityEstimate::Difference || rig.delay_samples > 0 {
        setup.with_experiment(CheckAgainstPlant(rig))?;
    }
    Ok(())
}

/// The checks of the rig that need the experiment: a difference estimate needs rates; a delay keeps the
/// sampled loop stable.
struct CheckAgainstPlant<'a>(&'a RigEffects);

impl ExperimentTask for CheckAgainstPlant<'_> {
    type Output = ();

    fn run<P, M>(self, g: GeneralExperiment<P, M>) -> Result<()>
    where
        P: SmoothPlant + Into<TruePlant> + 'static,
        M: SmoothPlant + Into<NominalModel> + 'static,
    {
        if self.0.velocity_estimate == VelocityEstimate::Difference && g.plant.rate_pairs().is_empty() {
            return Err(ConfigError::invalid(
                "rig",
                "velocity_estimate",
                "\"difference\"",
                "the plant declares no rates (its equations give no coordinate whose derivative is a state)",
            ));
        }
        check_delay(&g, self.0.delay_samples)
    }
}

/// A delay of `d` samples keeps the delayed sampled loop stable (nothing to check for 0).
fn check_delay<P: SmoothPlant, M: SmoothPlant>(g: &GeneralExperiment<P, M>, d: usize) -> Result<()> {
    if d == 0 {
        return Ok(());
    }
    g.check_delay(d).map(|_| ()).map_err(|source| ConfigError::InvalidWith {
        table: "rig",
        key: "delay_samples",
        value: d.to_string(),
        source: Box::new(source),
    })
}

/// The step API of a setup with a law: the nominal maps delayed by the rig's delay (none without a rig), the
/// input limit on the controller side (with the anti-windup projection); see [`Setup::learning_controller`].
pub(crate) struct ControllerTask<'a> {
    /// The setup (its rig, step and initial feedforward).
    pub setup: &'a Setup,
    /// The law.
    pub spec: &'a LawSpec,
}

impl ExperimentTask for ControllerTask<'_> {
    type Output = DynController;

    fn run<P, M>(self, g: GeneralExperiment<P, M>) -> Result<DynController>
    where
        P: SmoothPlant + Into<TruePlant> + 'static,
        M: SmoothPlant + Into<NominalModel> + 'static,
    {
        controller(self.setup, &g, self.spec)
    }
}

/// The step API of `setup` on its experiment `g` with `spec` (see [`ControllerTask`]).
fn controller<P: SmoothPlant + 'static, M: SmoothPlant + 'static>(
    setup: &Setup,
    g: &GeneralExperiment<P, M>,
    spec: &LawSpec,
) -> Result<DynController> {
    let d = setup.rig.delay_samples;
    let limits = setup.rig.limits_for(setup.channels())?;
    g.validate()?;
    let law = g.build_law_delayed(spec, setup.initial.clone(), d)?;
    let feedback = g.sampled_controller()?;
    let design = feedback.controller().design();
    let mut inversion = design.inversion();
    inversion.prepare(setup.simulation.step_s)?;
    let map = (design.b0(), design.rho());
    let feedback: Box<dyn nmp_ilc::SampledController + Send> = match &limits {
        Some(l) => Box::new(nmp_ilc::rig::InputLimited::with_limits(Box::new(feedback), l)?),
        None => Box::new(feedback),
    };
    let mut controller = nmp_ilc::LearningController::new(
        feedback,
        law,
        Box::new(inversion) as Box<dyn nmp_ilc::StableInversion + Send>,
        map,
        g.loop_settings(),
    )?;
    controller.set_input_limits(limits.as_deref())?;
    Ok(controller)
}

/// Runs `spec` on `setup`'s simulated true plant seen through the rig's plant-side effects, sample by sample,
/// with the step API of `controller` (one experiment for both sides).
///
/// # Errors
/// Any invalid part; a run that diverges returns `Ok` with its stop reason.
pub fn run(setup: &Setup, spec: &LawSpec, observer: &mut dyn Observer) -> Result<RunReport> {
    setup.with_experiment(RigRun { setup, spec, observer })
}

/// [`run`] on the experiment.
struct RigRun<'a> {
    setup: &'a Setup,
    spec: &'a LawSpec,
    observer: &'a mut dyn Observer,
}

impl ExperimentTask for RigRun<'_> {
    type Output = RunReport;

    fn run<P, M>(self, g: GeneralExperiment<P, M>) -> Result<RunReport>
    where
        P: SmoothPlant + Into<TruePlant> + 'static,
        M: SmoothPlant + Into<NominalModel> + 'static,
    {
        let setup = self.setup;
        check_delay(&g, setup.rig.delay_samples)?;
        let mut controller = controller(setup, &g, self.spec)?;
        let u_eq = g.controller()?.equilibrium_input().to_vec();
        let rates = g.plant.rate_pairs().to_vec();
        let mut plant = RigPlant::new(g.simulated_plant()?, setup.rig.clone(), &rates, setup.simulation.step_s, &u_eq)?;
        Ok(controller.run_against(&mut plant, self.observer))
    }
}

/// `[rig]` as commented TOML (commented out when every effect is off).
pub fn to_toml(rig: &RigEffects, state_names: &[String]) -> String {
    let list = |v: &[f64]| format!("[{}]", v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "));
    let names = state_names.join(", ");
    let opt = |v: Option<f64>| v.map_or_else(|| "# ".to_string(), |_| String::new());
    let line = |key: &str, value: String| crate::keys::commented_line("rig", key, &value);
    let limit = if rig.input_limits.is_empty() {
        format!("{}{}", opt(rig.input_limit), line("input_limit", format!("{:?}", rig.input_limit.unwrap_or(10.0))))
    } else {
        line("input_limit", list(&rig.input_limits))
    };
    let body = [
        line("seed", rig.seed.to_string()),
        line("delay_samples", rig.delay_samples.to_string()),
        format!("{}; the states: {names}", line("quantization", list(&rig.quantization))),
        format!("{}; the states: {names}", line("noise_std", list(&rig.noise_std))),
        line("velocity_estimate", format!("{:?}", rig.velocity_estimate.name())),
        format!(
            "{}{}",
            opt(rig.velocity_filter_hz),
            line("velocity_filter_hz", format!("{:?}", rig.velocity_filter_hz.unwrap_or(50.0)))
        ),
        limit,
    ]
    .map(|l| format!("{l}\n"))
    .concat();
    if rig.is_ideal() && rig.velocity_filter_hz.is_none() && rig.seed == 0 {
        let commented: String = body.lines().map(|l| format!("# {}\n", l.trim_start_matches("# "))).collect();
        format!(
            "\n# [rig]                          # what a real rig does to the signals; all off (the ideal plant)\n{commented}"
        )
    } else {
        format!("\n[rig]                            # what a real rig does to the signals\n{body}")
    }
}
