//! What a run reports, for every front end: summary.json's types ([`Summary`], [`DesignSummary`]), the
//! columns of iterations.csv ([`ITERATION_COLUMNS`], [`iteration_row`]), and the setup's names, units and
//! reference series for the histories and figures.

use crate::error::Result;
use nmp_ilc::{IterationMetrics, RunReport};
use serde::Serialize;

use crate::config::Setup;
use crate::history::{FigureLabels, PlantLabels, ReferenceSeries};
use crate::plants::{ExperimentTask, NominalModel, TruePlant};

/// A float in CSV: shortest round-trip representation.
pub fn num(x: f64) -> String {
    format!("{x:e}")
}

/// The columns of `iterations.csv`, shared with the robustness and compare tables.
pub const ITERATION_COLUMNS: [&str; 9] = [
    "iteration",
    "error_rms",
    "redefined_error_rms",
    "error_max",
    "excursion_max",
    "input_max",
    "feedforward_rms",
    "psi_rms",
    "saturated_fraction",
];

/// The values of one row of [`ITERATION_COLUMNS`].
pub fn iteration_row(m: &IterationMetrics) -> Vec<String> {
    vec![
        m.iteration.to_string(),
        num(m.error_rms),
        num(m.redefined_error_rms),
        num(m.error_max),
        num(m.excursion_max),
        num(m.input_max),
        num(m.feedforward_rms),
        num(m.psi_rms),
        num(m.saturated_fraction),
    ]
}

/// `summary.json` of a run.
#[derive(Debug, Serialize)]
pub struct Summary {
    pub preset: String,
    pub law: String,
    pub iterations: usize,
    pub iterations_requested: usize,
    pub final_error_rms: Option<f64>,
    pub final_redefined_error_rms: Option<f64>,
    /// The last iteration's fraction of samples whose demanded |u| exceeded `[rig] input_limit` (0 without).
    pub final_saturated_fraction: Option<f64>,
    pub min_error_rms: Option<f64>,
    pub min_iteration: Option<usize>,
    pub diverged: bool,
    pub reason: Option<String>,
    /// Why learning stopped: `budget`, `converged`, `left-design-region`, `plant-failed`, `diverged`,
    /// `law-failed`, `requested`.
    pub stop_reason: Option<&'static str>,
    pub stopped_iteration: Option<usize>,
    /// Whether the run stopped early because ||x_e||_T fell below `stop_below_m` (not an error).
    pub converged: bool,
    pub converged_iteration: Option<usize>,
    #[serde(rename = "first_iteration_below_1e-3")]
    pub first_below_1e3: Option<usize>,
    #[serde(rename = "first_iteration_below_1e-4")]
    pub first_below_1e4: Option<usize>,
    #[serde(rename = "first_iteration_below_1e-5")]
    pub first_below_1e5: Option<usize>,
    pub compute_s: f64,
    /// The units of the results, where the plant declares them ([`Units`]).
    pub units: Units,
    pub design: DesignSummary,
}

/// The units of the results in summary.json (`units`) and iterations.csv: `error` of `error_rms`,
/// `error_max` and the summary's `final_error_rms`, `min_error_rms`; `redefined_error` of
/// `redefined_error_rms`; `excursion` of `excursion_max`; `input` of `input_max` and `feedforward_rms`. A unit
/// the plant does not declare is left out (the cart-pole's: m, m/s, rad, N; an equations plant's
/// `output_unit` and `input_unit`, one for all its outputs or inputs; none for its excursion).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Units {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub redefined_error: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub excursion: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input: Option<String>,
}

impl Units {
    /// The units of `setup`'s results (from its [`plant_labels`]).
    pub fn of(setup: &Setup) -> Self {
        Self::from_labels(&plant_labels(setup))
    }

    /// The units of the results of a plant named by `labels`: one unit for a vector norm, the common unit of
    /// every output (input), if any.
    pub fn from_labels(labels: &PlantLabels) -> Self {
        let common = |each: &[String]| match each.split_first() {
            Some((first, rest)) if !first.is_empty() && rest.iter().all(|u| u == first) => Some(first.clone()),
            _ => None,
        };
        let known = |u: &str| (!u.is_empty()).then(|| u.to_string());
        Self {
            error: common(&labels.output_units),
            redefined_error: known(&labels.redefined_error_unit),
            excursion: known(&labels.excursion_unit),
            input: common(&labels.input_units),
        }
    }
}

/// The design's numbers, for the record. The cart-pole keeps its fields (q1, K on the normal-form state x,
/// s1_bar, p1_bar); every plant gets the general ones (zeros, K on the plant state z, b0, rho).
#[derive(Debug, Serialize, Default)]
pub struct DesignSummary {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q1_rad_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub b0_per_kg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedback_gain_k: Option<Vec<f64>>,
    pub closed_loop_eigenvalues_re: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub s1_bar: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p1_bar: Option<f64>,
    /// b0 = C_y B, the input gain of y [output unit / (s^(r) input unit)].
    pub b0: f64,
    /// rho [1/s].
    pub rho: f64,
    /// Relative degree r of the tracked output.
    pub relative_degree: usize,
    /// K on the plant state z (u = u_eq + K (z - z_eq) + v).
    pub feedback_gain_on_state: Vec<f64>,
    /// The state names, in the order of K.
    pub state_names: Vec<String>,
    /// All zeros of (A, B, C_y) as [re, im].
    pub zeros: Vec<[f64; 2]>,
    /// The unstable ones.
    pub unstable_zeros: Vec<[f64; 2]>,
    /// The tracked output and units.
    pub output: String,
    pub output_unit: String,
    pub input_unit: String,
    /// A square plant with m > 1 inputs: the decoupling matrix D = C_y B (rows: outputs), the relative
    /// degree of each output, K (m x n, row j the feedback of input j), and the names.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decoupling_matrix: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relative_degrees: Option<Vec<usize>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedback_gain_matrix: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub output_names: Option<Vec<String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_names: Option<Vec<String>>,
}

impl Summary {
    /// From a run's report.
    pub fn new(
        preset: &str,
        law: &str,
        requested: usize,
        report: &RunReport,
        compute_s: f64,
        units: Units,
        design: DesignSummary,
    ) -> Self {
        let best = report.best();
        Self {
            preset: preset.to_string(),
            law: law.to_string(),
            iterations: report.iterations.len(),
            iterations_requested: requested,
            final_error_rms: report.final_error_rms(),
            final_redefined_error_rms: report.iterations.last().map(|m| m.redefined_error_rms),
            final_saturated_fraction: report.iterations.last().map(|m| m.saturated_fraction),
            min_error_rms: best.map(|m| m.error_rms),
            min_iteration: best.map(|m| m.iteration),
            diverged: report.diverged(),
            reason: report.stop.as_ref().map(|s| s.error.to_string()),
            stop_reason: report.reason.as_ref().map(|r| r.name()),
            stopped_iteration: report.stop.as_ref().map(|s| s.iteration),
            converged: report.converged.is_some(),
            converged_iteration: report.converged.map(|c| c.iteration),
            first_below_1e3: report.first_iteration_below(1e-3),
            first_below_1e4: report.first_iteration_below(1e-4),
            first_below_1e5: report.first_iteration_below(1e-5),
            compute_s,
            units,
            design,
        }
    }
}

pub fn design_summary(setup: &Setup) -> Result<DesignSummary> {
    let (output_unit, input_unit, _) = setup.units();
    let output = plant_labels(setup).output;
    let general = DesignSummary { output, output_unit, input_unit, ..setup.with_experiment(ModelDesign)? };
    let Some(e) = setup.cart_pole() else {
        return Ok(general);
    };
    // The paper's closed forms of the same design (Section 3): q1, b0 [1/kg], K of (15) on x, the
    // eigenvalues of A - B K, s1_bar and p1_bar of (21).
    let d = e.design()?;
    Ok(DesignSummary {
        q1_rad_s: Some(d.q1()),
        b0_per_kg: Some(d.b0()),
        feedback_gain_k: Some(d.gain().iter().copied().collect()),
        closed_loop_eigenvalues_re: d.closed_loop_eigenvalues()?.iter().map(|l| l.re).collect(),
        s1_bar: Some(d.s1_bar()),
        p1_bar: Some(d.p1_bar()),
        ..general
    })
}

/// The design of an experiment's nominal model on the one stack, for any plant: the closed-loop poles
/// (sorted), b0, rho, the relative degree, K on z - z_eq, the zeros, and for a square plant (m > 1) the
/// decoupling matrix, the relative degrees, K as a matrix and the names. The labels are the caller's.
struct ModelDesign;

impl ExperimentTask for ModelDesign {
    type Output = DesignSummary;

    fn run<P, M>(self, experiment: nmp_ilc::GeneralExperiment<P, M>) -> Result<DesignSummary>
    where
        P: nmp_ilc::SmoothPlant + Into<TruePlant> + 'static,
        M: nmp_ilc::SmoothPlant + Into<NominalModel> + 'static,
    {
        let pair = |z: &num_complex::Complex64| [z.re, z.im];
        let rows = |m: &nmp_ilc::DMatrix<f64>| -> Vec<Vec<f64>> {
            m.row_iter().map(|r| r.iter().copied().collect()).collect()
        };
        let controller = experiment.controller()?;
        let d = controller.design();
        let mut poles: Vec<f64> = d.closed_loop_poles().iter().map(|p| p.re).collect();
        poles.sort_by(f64::total_cmp);
        let square = controller.inputs() > 1;
        Ok(DesignSummary {
            closed_loop_eigenvalues_re: poles,
            b0: d.b0(),
            rho: d.rho(),
            relative_degree: d.relative_degree(),
            feedback_gain_on_state: d.gain().iter().copied().collect(),
            state_names: experiment.model.state_names(),
            zeros: d.zeros().iter().map(pair).collect(),
            unstable_zeros: d.unstable_zeros().iter().map(pair).collect(),
            decoupling_matrix: square.then(|| rows(d.decoupling())),
            relative_degrees: square.then(|| d.relative_degrees().to_vec()),
            feedback_gain_matrix: square.then(|| rows(d.gains())),
            output_names: square.then(|| experiment.model.output_names()),
            input_names: square.then(|| experiment.model.input_names()),
            ..DesignSummary::default()
        })
    }
}

/// One period of the reference of every tracked output, sampled at the setup's step: m values per sample for
/// a plant with m tracked outputs.
pub fn reference_series(experiment: &crate::plants::Experiment, samples: usize) -> Result<ReferenceSeries> {
    let h = experiment.simulation.step_s;
    Ok(ReferenceSeries::sample_many(&experiment.references()?, h, samples))
}

/// The plant's names and units for the CSV headers and figures, for every setup: the one place that tells the
/// cart-pole of eq. (2) (its states x_c, x_c_dot, theta, theta_dot in m, m/s, rad, rad/s; output x_c \[m\], its
/// rate the state x_c_dot; input u \[N\]; excursion theta \[rad\]; the paper's figure names) from a plant in
/// the equations format. The equations format declares no state units: a state that is a tracked output has
/// the output's unit, and in the mass-matrix form its velocity that unit per second; the others are unknown.
pub fn plant_labels(setup: &Setup) -> PlantLabels {
    let Some(eq) = setup.equations() else {
        let s = |v: &str| v.to_string();
        return PlantLabels {
            state_names: setup.state_names(),
            state_units: ["m", "m/s", "rad", "rad/s"].map(s).to_vec(),
            output: s("x_c"),
            output_unit: s("m"),
            input_unit: s("N"),
            excursion: s("theta"),
            excursion_unit: s("rad"),
            redefined_error_unit: s("m/s"),
            output_names: vec![s("x_c")],
            output_expressions: vec![s("x_c")],
            input_names: vec![s("u")],
            output_units: vec![s("m")],
            input_units: vec![s("N")],
            output_states: vec![Some(0)],
            rate_states: vec![Some(1)],
            figures: FigureLabels {
                outputs: s("cart"),
                states: s("pendulum"),
                outputs_title: s("Cart position (top) and velocity (bottom) per iteration"),
                states_title: s("Pendulum angle (top) and angular velocity (bottom) per iteration"),
                state_captions: ["Cart position", "Cart velocity", "Pendulum angle", "Pendulum angular velocity"]
                    .map(s)
                    .to_vec(),
                numbered: true,
                about_equilibrium: false,
            },
        };
    };
    let state_names = eq.plant.state_names();
    let output_units = if eq.output_units.is_empty() { vec![eq.output_unit.clone()] } else { eq.output_units.clone() };
    let coordinates = match &eq.plant.form {
        nmp_ilc::EquationsForm::MassMatrix { coordinates, .. } => coordinates.len(),
        nmp_ilc::EquationsForm::FirstOrder { .. } => 0,
    };
    let output_states: Vec<Option<usize>> =
        eq.plant.outputs.iter().map(|o| state_names.iter().position(|n| n == o.trim())).collect();
    let rate_states: Vec<Option<usize>> =
        output_states.iter().map(|s| s.filter(|&i| i < coordinates).map(|i| i + coordinates)).collect();
    let mut state_units = vec![String::new(); state_names.len()];
    for (j, unit) in output_units.iter().enumerate().filter(|(_, u)| !u.is_empty()) {
        if let Some(i) = output_states.get(j).copied().flatten() {
            state_units[i] = unit.clone();
        }
        if let Some(i) = rate_states.get(j).copied().flatten() {
            state_units[i] = format!("{unit}/s");
        }
    }
    PlantLabels {
        state_names,
        state_units,
        output: eq.plant.outputs.join(", "),
        output_unit: eq.output_unit.clone(),
        input_unit: eq.input_unit.clone(),
        excursion: eq.plant.excursion.join(", "),
        excursion_unit: String::new(),
        redefined_error_unit: String::new(),
        output_names: if eq.plant.outputs.len() > 1 {
            eq.plant.resolved_output_names()
        } else {
            eq.plant.outputs.clone()
        },
        output_expressions: eq.plant.outputs.iter().map(|o| o.trim().to_string()).collect(),
        input_names: eq.plant.inputs.clone(),
        output_units,
        input_units: if eq.input_units.is_empty() { vec![eq.input_unit.clone()] } else { eq.input_units.clone() },
        output_states,
        rate_states,
        figures: FigureLabels::default(),
    }
}
