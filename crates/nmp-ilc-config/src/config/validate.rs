//! One validation of a resolved setup (every command and front end), the command-line values applied before
//! it ([`Overrides`], `--stop-below`), and the warnings.

use crate::error::{ConfigError, Result};
use nmp_ilc::{DesignError, InputError};
use nmp_ilc::{KeyValue, ReferenceShape};

use super::setup::{PlantSetup, Setup};
use crate::messages::{approx, name_error, short};

/// Most bytes of history a run may keep (the whole-run record and the traces of every iteration).
pub const MAX_HISTORY_BYTES: f64 = 4.0 * (1u64 << 30) as f64;

/// The bytes of time histories a run keeps for its CSVs and figures, in memory and as CSV text: per sample of
/// every period the whole-run record (t, x_e, e_y), per sample of each recorded period about 11 signals, 8
/// bytes each, times 3.5 for the CSV text and the figures' copies. The one formula of the guard
/// ([`MAX_HISTORY_BYTES`]) that every front end applies at validation.
pub fn history_bytes(iterations: usize, wait_periods: usize, samples_per_period: f64) -> f64 {
    let (k, n_k) = (iterations as f64, wait_periods as f64);
    k * samples_per_period * (3.0 * (n_k + 1.0) + 11.0) * 8.0 * 3.5
}

/// Command-line values that replace the config's, applied before validation; messages about them name the
/// flag rather than the key.
#[derive(Debug, Clone, Copy, Default)]
pub struct Overrides {
    /// `--iterations`, over `[simulation] iterations`.
    pub iterations: Option<usize>,
    /// `--growth-factor`, over `[simulation] growth_factor`.
    pub growth_factor: Option<f64>,
}

impl Overrides {
    /// Checks the flags' own ranges and sets them on `setup`.
    pub fn apply(&self, setup: &mut Setup) -> Result<()> {
        if let Some(n) = self.iterations {
            if !(1..=1_000_000).contains(&n) {
                return Err(ConfigError::InvalidOption {
                    option: "--iterations",
                    value: n.to_string(),
                    requirement: "must be in 1 ..= 1000000",
                });
            }
            setup.simulation.iterations = n;
        }
        if let Some(g) = self.growth_factor {
            super::check_growth_factor(g).map_err(|requirement| ConfigError::InvalidOption {
                option: "--growth-factor",
                value: short(g),
                requirement,
            })?;
            setup.simulation.divergence_factor = Some(g);
        }
        Ok(())
    }

    /// How messages name the iteration count of `setup`: `--iterations N` or `[simulation] iterations = N`.
    pub fn iterations_label(&self, setup: &Setup) -> String {
        let n = setup.simulation.iterations;
        if self.iterations.is_some() { format!("--iterations {n}") } else { format!("[simulation] iterations = {n}") }
    }
}

/// The checks shared by every plant: the reference against the step, the run's size. Each message names the
/// keys involved, with their values as written.
fn validate_common(setup: &Setup, overrides: &Overrides) -> Result<()> {
    let (r, sim) = (&setup.reference, &setup.simulation);
    let (t, h) = (r.period_s, sim.step_s);
    if !(t.is_finite() && t > 0.0 && t <= 1e6) {
        return Err(ConfigError::invalid("reference", "period_s", short(t), "must be in (0, 1e6] s"));
    }
    if !(h.is_finite() && h > 0.0) {
        return Err(ConfigError::invalid("simulation", "step_s", short(h), "must be finite and > 0"));
    }
    let ratio = t / h;
    let max = nmp_ilc::simulation::MAX_SAMPLES_PER_PERIOD;
    if !(2.0..=max as f64).contains(&ratio.round()) {
        return Err(ConfigError::StepsPerPeriod { period_s: t, step_s: h, steps: ratio, max });
    }
    if (ratio - ratio.round()).abs() > 1e-9 * ratio {
        return Err(ConfigError::PeriodNotWhole { period_s: t, step_s: h, steps: ratio });
    }
    let a = r.peak_to_peak_m;
    if !(a.is_finite() && a.abs() <= 1e6) {
        return Err(ConfigError::invalid("reference", "peak_to_peak", short(a), "must be finite, |.| <= 1e6"));
    }
    if r.shape != nmp_ilc::ReferenceShape::Sine {
        check_transition("reference", "", r.transition_s, t, h)?;
    }
    if let Some(t) = sim.stop_below_m
        && !(t.is_finite() && t > 0.0)
    {
        return Err(ConfigError::invalid("simulation", "stop_below_m", short(t), "must be finite and > 0"));
    }
    let m = sim.max_angle_rad;
    if !(m.is_finite() && m > 0.0) {
        return Err(ConfigError::invalid("simulation", "max_excursion", short(m), "must be finite and > 0"));
    }
    let n = ratio.round();
    let bytes = history_bytes(sim.iterations, setup.controller.wait_periods, n);
    if bytes > MAX_HISTORY_BYTES {
        return Err(ConfigError::HistoryTooLarge {
            wait_periods: setup.controller.wait_periods,
            iterations: overrides.iterations_label(setup),
            steps: n,
            gib: approx(bytes / (1u64 << 30) as f64),
            max_gib: MAX_HISTORY_BYTES / (1u64 << 30) as f64,
        });
    }
    Ok(())
}

/// Checks a transition time `tau` (`transition_s` of the table `table`, then `context` after its value)
/// against the period `t` and the step `h`: finite and > 0, at most half the period, at least one step.
fn check_transition(table: &str, context: &str, tau: f64, t: f64, h: f64) -> Result<()> {
    let refused = |reason: String| ConfigError::Refused {
        table: table.to_string(),
        key: "transition_s".into(),
        value: short(tau),
        note: context.to_string(),
        reason,
    };
    if !(tau.is_finite() && tau > 0.0) {
        return Err(ConfigError::invalid(
            table,
            "transition_s",
            format!("{}{context}", short(tau)),
            "must be finite and > 0",
        ));
    }
    if tau > 0.5 * t {
        return Err(refused(format!("must be at most half of [reference] period_s = {}", short(t))));
    }
    if tau < h {
        return Err(refused(format!(
            "is shorter than one step, [simulation] step_s = {}: the reference cannot be sampled",
            short(h)
        )));
    }
    Ok(())
}

/// The transitions of an equations plant's per-output references (`[reference.outputs.NAME]`) that the
/// common checks have not seen, each as `(table, context, value)`: the output's own `transition_s`, or the
/// common `[reference] transition_s` where the output's shape has a transition and the common one (a sine)
/// has none.
fn output_transitions(setup: &Setup) -> Vec<(String, String, f64)> {
    let Some(eq) = setup.equations() else { return Vec::new() };
    let r = &setup.reference;
    eq.reference_outputs
        .iter()
        .filter_map(|(name, o)| {
            let shape = o.shape.unwrap_or(r.shape);
            if shape == ReferenceShape::Sine {
                return None;
            }
            match o.transition_s {
                Some(tau) => Some((format!("reference.outputs.{name}"), String::new(), tau)),
                None if r.shape == ReferenceShape::Sine => Some((
                    "reference".to_string(),
                    format!(" (the transition of [reference.outputs.{name}] shape = {:?})", shape.name()),
                    r.transition_s,
                )),
                None => None,
            }
        })
        .collect()
}

/// `[robustness]`: the spread in (0, 1) and each parameter a parameter of the true plant, named once. An
/// empty list (the nominal case alone) and any number of names are left to the campaigns (a sweep's
/// `--vary` replaces the list).
fn validate_robustness(setup: &Setup) -> Result<()> {
    if let Some(spread) = setup.robustness.spread {
        nmp_ilc::campaign::check_spread(spread).map_err(|e| name_error("robustness", e))?;
    }
    let Some(names) = &setup.robustness.parameters else { return Ok(()) };
    let list = names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ");
    let known = setup.plant.named_parameters();
    for (i, name) in names.iter().enumerate() {
        if !known.iter().any(|p| &p.name == name) {
            let known = known.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ");
            return Err(ConfigError::invalid(
                "robustness",
                "parameters",
                format!("[{list}]"),
                format!(
                    "{name:?} is not a parameter of the true plant ({})",
                    if known.is_empty() { "it has none" } else { &known }
                ),
            ));
        }
        if names[..i].contains(name) {
            return Err(ConfigError::invalid(
                "robustness",
                "parameters",
                format!("[{list}]"),
                format!("{name:?} is named twice"),
            ));
        }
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
    let (t, h) = (setup.reference.period_s, setup.simulation.step_s);
    for (table, context, tau) in output_transitions(setup) {
        check_transition(&table, &context, tau, t, h)?;
    }
    crate::rig::validate(setup)?;
    match &setup.plant {
        PlantSetup::CartPole { plant, model } => validate_cart_pole(setup, &setup.cart_pole_with(*plant, *model))?,
        PlantSetup::Equations(eq) => validate_equations(setup, eq)?,
    }
    validate_robustness(setup)
}

/// Checks a cart-pole setup `e`: the plant and model, the design and the sampled loop, the reference, the
/// start, the simulation and the law.
fn validate_cart_pole(setup: &Setup, e: &nmp_ilc::CartPoleExperiment) -> Result<()> {
    let name_in = name_error;
    e.plant.parameters.validate().map_err(|x| name_in("plant", x))?;
    if let Some(bad) = e.plant.initial_state.iter().find(|v| !v.is_finite()) {
        return Err(ConfigError::invalid_entries("plant", "initial_state", format!("{bad} is not finite")));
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
            return Err(ConfigError::invalid("plant", key, short(value), "must be in [0, 1e6]"));
        }
    }
    if let Some(bad) = e.plant.initial_state.iter().find(|v| v.abs() > 1e6) {
        let requirement = format!("{} is outside [-1e6, 1e6]", short(*bad));
        return Err(ConfigError::invalid_entries("plant", "initial_state", requirement));
    }
    e.true_plant().map_err(|x| name_in("plant", x))?;
    e.model.validate().map_err(|x| name_in("model", x))?;
    e.nominal_model().map_err(|x| match x {
        nmp_ilc::Error::Design(DesignError::SingularTransform { c0, q1, .. }) => ConfigError::Refused {
            table: "controller".into(),
            key: "c0".into(),
            value: short(c0),
            note: String::new(),
            reason: format!(
                "is (numerically) equal to q1 = sqrt(g/l) = {} of the model ([model] gravity_m_s2 = {}, \
                 pendulum_length_m = {}): the transform xTw (5b) is singular; choose c0 away from q1",
                short(q1),
                short(e.model.gravity_m_s2),
                short(e.model.pendulum_length_m)
            ),
        },
        other => name_in("controller", other),
    })?;
    let design = e.design().map_err(|x| name_in("controller", x))?;
    if let Some(bad) = design.gain().iter().find(|k| !k.is_finite()) {
        return Err(ConfigError::NonFiniteGain { gain: *bad });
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
        return Err(ConfigError::SampledLoopUnstable {
            c0: e.controller.c0,
            rho: e.controller.rho,
            step_s: e.simulation.step_s,
            spectral_radius: map.spectral_radius(),
        });
    }
    // learning_gain is checked by the laws that take it (paper, naive), through `setup.spec()` below.
    e.reference().map_err(|x| name_in("reference", x))?;
    // The start inside the design region before the loop is built (which refuses it by its time, t = 0).
    let t0 = e.plant.initial_state[2].abs();
    if t0 > e.simulation.max_angle_rad {
        let requirement = format!(
            "|theta0| = {} rad is beyond [simulation] max_excursion = {}",
            short(t0),
            short(e.simulation.max_angle_rad)
        );
        return Err(ConfigError::invalid_entries("plant", "initial_state", requirement));
    }
    e.simulation().map_err(|x| name_in("simulation", x))?;
    e.validate().map_err(|x| name_in("simulation", x))?;
    let spec = setup.spec()?;
    e.build_law(&spec, setup.initial.clone()).map_err(|x| name_in("controller", x))?;
    check_gain(&spec, design.b0(), design.rho())
}

/// Checks an equations setup: the plant and model compile, the design exists and the sampled loop is
/// stable, the reference, simulation and law are valid.
fn validate_equations(setup: &Setup, eq: &crate::equations::EquationsSetup) -> Result<()> {
    let (lo, hi) = nmp_ilc::design::RATE_RANGE;
    let c0_used = eq.output_poles.is_none();
    for (key, value, used) in [("c0", setup.controller.c0, c0_used), ("rho", setup.controller.rho, true)] {
        if used && !(value.is_finite() && (lo..=hi).contains(&value)) {
            return Err(ConfigError::invalid("controller", key, short(value), "must be in [1e-6, 1e6] 1/s"));
        }
    }
    let r = &setup.reference;
    nmp_ilc::PeriodicReference::new(r.shape, r.period_s, r.peak_to_peak_m, r.transition_s)
        .map_err(|x| name_error("reference", x))?;
    nmp_ilc::samples_per_period(setup.reference.period_s, setup.simulation.step_s)
        .map_err(|x| name_error("simulation", x))?;
    if eq.plant.inputs.len() > 1 {
        // A multi-input plant: the equations, the equilibrium and the square design (the learning core runs
        // one channel; running such a plant needs the multi-channel core).
        crate::equations::square_controller(eq, &setup.controller)
            .map_err(|x| ConfigError::SquareDesign { outputs: eq.model.outputs.clone(), source: Box::new(x) })?;
        // k_l is a single-input gain: refuse it here (before anything runs) rather than when the law is built.
        let spec = setup.spec()?;
        if let Some((_, Some(KeyValue::Real(k)))) = spec.key_values().into_iter().find(|(n, _)| *n == "learning_gain") {
            let requirement = format!(
                "it is for single-input plants; this plant has {} inputs ({}): give [controller] learning_rate \
                 (kappa [1/s]) instead",
                eq.plant.inputs.len(),
                eq.plant.inputs.join(", ")
            );
            return Err(ConfigError::invalid("controller", "learning_gain", short(k), requirement));
        }
        return Ok(());
    }
    let general = setup.one_experiment()?;
    general.validate().map_err(|x| match x {
        nmp_ilc::Error::Input(InputError::InvalidParameter { .. }) => name_error("controller", x),
        nmp_ilc::Error::Design(DesignError::SampledLoopUnstable { .. }) => ConfigError::AtKeys {
            keys: format!(
                "[simulation] step_s = {} with [controller] rho = {} and the output poles",
                short(setup.simulation.step_s),
                short(setup.controller.rho)
            ),
            source: Box::new(x),
        },
        other => ConfigError::AtKeys {
            keys: format!(
                "[plant] equations, output = {:?}, equilibrium_state and [controller] c0/output_poles, rho",
                eq.model.outputs.join(", ")
            ),
            source: Box::new(other),
        },
    })?;
    let spec = setup.spec()?;
    general.build_law(&spec, setup.initial.clone()).map_err(|x| name_error("controller", x))?;
    let design = general.controller().map_err(|x| name_error("controller", x))?.design().clone();
    check_gain(&spec, design.b0(), design.rho())
}

/// The gain of the paper and naive laws against the contraction of the nominal loop, for the law `name` of
/// `setup` (for `compare`, which runs laws besides the configured one).
///
/// # Errors
/// [`ConfigError::Refused`] naming `learning_gain` or `learning_rate` (a gain of the sign that makes DC grow, or
/// more than 10 x beyond the contraction bound); the errors of building the design.
pub fn check_gain_of(setup: &Setup, name: &str) -> Result<()> {
    let spec = setup.spec_of(name)?;
    if !matches!(spec, nmp_ilc::LawSpec::Paper { .. } | nmp_ilc::LawSpec::Naive { .. }) {
        return Ok(());
    }
    let general = setup.one_experiment()?;
    let controller = general.controller().map_err(|x| name_error("controller", x))?;
    check_gain(&spec, controller.design().b0(), controller.design().rho())
}

/// How far past the contraction bound a gain is refused (inside it, it is warned).
const REFUSED_BEYOND_BOUND: f64 = 10.0;

/// The paper and naive laws' update v <- v + k_l psi on the nominal learning map psi = b0 / (s + rho) e_y
/// scales every harmonic of the error by 1 + k_l b0 / (j w + rho), of modulus < 1 at every w exactly when
/// kappa = k_l b0 lies in (-2 rho, 0) (with `learning_rate`, kappa is given and k_l = kappa / b0; for m > 1
/// G = kappa D^-1 makes every channel's map the same). A gain of the wrong sign makes DC grow: refused. A
/// gain of the right sign beyond the bound is warned ([`warnings`]) and refused beyond 10 times it.
///
/// # Errors
/// [`ConfigError::Refused`] naming `learning_gain` or `learning_rate`, the value, the sign or bound it needs.
fn check_gain(spec: &nmp_ilc::LawSpec, b0: f64, rho: f64) -> Result<()> {
    let gain = match spec {
        nmp_ilc::LawSpec::Paper { gain } | nmp_ilc::LawSpec::Naive { gain } => *gain,
        _ => return Ok(()),
    };
    let (key, value, kappa, interval) = match gain {
        nmp_ilc::LearningGain::Gain(k_l) => {
            let bound = -2.0 * rho / b0;
            let (lo, hi) = if bound < 0.0 { (bound, 0.0) } else { (0.0, bound) };
            (
                "learning_gain",
                k_l,
                k_l * b0,
                format!("({}, {}) = -2 rho / b0 .. 0 (b0 = {})", approx(lo), approx(hi), approx(b0)),
            )
        }
        nmp_ilc::LearningGain::Rate(kappa) => {
            ("learning_rate", kappa, kappa, format!("({}, 0) = (-2 rho, 0)", approx(-2.0 * rho)))
        }
    };
    let refuse = |reason: String| ConfigError::Refused {
        table: "controller".into(),
        key: key.into(),
        value: short(value),
        note: String::new(),
        reason,
    };
    if kappa > 0.0 {
        let needs = if key == "learning_gain" {
            format!("the sign opposite to b0 = {} ({})", approx(b0), if b0 > 0.0 { "negative" } else { "positive" })
        } else {
            "a negative kappa".to_string()
        };
        return Err(refuse(format!(
            "makes the error's DC component grow on the nominal model (|1 + kappa / rho| > 1 with kappa = {}): \
             it needs {needs}, within {interval}",
            approx(kappa)
        )));
    }
    if kappa < -2.0 * rho * REFUSED_BEYOND_BOUND {
        return Err(refuse(format!(
            "is more than {REFUSED_BEYOND_BOUND} x beyond the interval {interval} where the law contracts every \
             harmonic of the nominal model: the first update would multiply the error by up to {}",
            approx((1.0 + kappa / rho).abs())
        )));
    }
    Ok(())
}

/// Sets the tolerance of `--stop-below` (over `[simulation] stop_below_m`).
pub fn set_stop_below(setup: &mut Setup, tolerance: Option<f64>) -> Result<()> {
    if let Some(t) = tolerance {
        if !(t.is_finite() && t > 0.0) {
            return Err(ConfigError::InvalidOption {
                option: "--stop-below",
                value: short(t),
                requirement: "must be finite and > 0",
            });
        }
        setup.simulation.stop_below_m = Some(t);
    }
    Ok(())
}

/// Values that are valid but unlikely to do what the user wants, as warning lines.
pub fn warnings(setup: &Setup) -> Vec<String> {
    let e = match &setup.plant {
        PlantSetup::CartPole { plant, model } => setup.cart_pole_with(*plant, *model),
        PlantSetup::Equations(eq) => return equations_warnings(setup, eq),
    };
    let mut w = Vec::new();
    if let Ok(d) = e.design() {
        let bound = -2.0 * d.rho() / d.b0();
        let k_l = setup.controller.learning_gain;
        if matches!(setup.law, "paper") && !(bound < k_l && k_l < 0.0) {
            w.push(format!(
                "[controller] learning_gain = {} is outside ({}, 0), where (24) contracts every harmonic of the \
                 nominal model: expect divergence",
                short(k_l),
                approx(bound)
            ));
        }
        let slowest = d.q1().min(d.rho()).min(setup.controller.c0);
        let wait_s = setup.controller.wait_periods as f64 * setup.reference.period_s;
        if wait_s < 5.0 / slowest {
            w.push(format!(
                "[controller] wait_periods x period_s = {} s is shorter than 5 time constants of the slowest \
                 closed-loop mode ({} s): the recorded period may not be the steady state",
                short(wait_s),
                approx(5.0 / slowest)
            ));
        }
    }
    let (a, f, t) = (e.plant.disturbance_amplitude_n, e.plant.disturbance_frequency_hz, setup.reference.period_s);
    if a > 0.0 && ((f * t) - (f * t).round()).abs() > 1e-9 * (f * t).max(1.0) {
        w.push(format!(
            "[plant] disturbance_frequency_hz = {}: f T = {} is not a whole number, so d(t) is not T-periodic and \
             learning cannot cancel it exactly",
            short(f),
            short(f * t)
        ));
    }
    w.extend(transition_warnings(setup));
    w
}

/// A transition of fewer than 10 steps (the common one and every output's), as warning lines.
fn transition_warnings(setup: &Setup) -> Vec<String> {
    let (r, h) = (&setup.reference, setup.simulation.step_s);
    let common = (r.shape != ReferenceShape::Sine).then(|| ("reference".to_string(), String::new(), r.transition_s));
    common
        .into_iter()
        .chain(output_transitions(setup))
        .filter(|(_, _, tau)| *tau < 10.0 * h)
        .map(|(table, context, tau)| {
            format!(
                "[{table}] transition_s = {} s{context} spans fewer than 10 steps of {} s: the reference is barely resolved",
                short(tau),
                short(h)
            )
        })
        .collect()
}

/// The warnings of an equations setup.
fn equations_warnings(setup: &Setup, eq: &crate::equations::EquationsSetup) -> Vec<String> {
    let mut w = Vec::new();
    w.extend(crate::equations::warnings(eq));
    w.extend(transition_warnings(setup));
    if let Ok(g) = setup.one_experiment()
        && let Ok(c) = g.controller()
    {
        let d = c.design();
        let bound = -2.0 * d.rho() / d.b0();
        let (lo, hi) = if bound < 0.0 { (bound, 0.0) } else { (0.0, bound) };
        let k_l = setup.controller.learning_gain;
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
        let wait_s = setup.controller.wait_periods as f64 * setup.reference.period_s;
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
    w
}
