//! One run of a setup, as `nmp-ilc run` and Python's `run()` both do it: the histories every figure and CSV
//! is drawn from, the learning run on the simulated (or external) true plant, and the summary. Writing the
//! files and figures is the front end's part.

use std::time::Instant;

use nmp_ilc::{Observer, RunReport, StopReason};

use crate::config::Setup;
use crate::failure::Failure;
use crate::history::RunHistory;
use crate::plants::Experiment;
use crate::report::{Summary, Units, design_summary, plant_labels, reference_series};

/// What one run produced.
#[derive(Debug)]
pub struct RunOutput {
    /// Per-iteration metrics and how learning stopped.
    pub report: RunReport,
    /// The time histories (reference, every recorded period, the whole run) for the CSVs and figures.
    pub history: RunHistory,
    /// summary.json.
    pub summary: Summary,
    /// Seconds of simulation and learning (for an external plant: its round trips and the controller).
    pub compute_s: f64,
    /// The external plant's part, when the true plant is an external process.
    pub external: Option<ExternalPlantRun>,
}

/// What an external plant did during a run.
#[derive(Debug)]
pub struct ExternalPlantRun {
    /// Measurements it answered after the first.
    pub samples: u64,
    /// What went wrong when it was closed after the run (an exit status, lines it should not have sent).
    pub end: Option<String>,
    /// The capability words of a protocol-2 plant's `hello 2` answer.
    pub capabilities: Vec<String>,
}

impl RunOutput {
    /// How the run ended, as the front ends report it: None for the iteration budget or convergence; a plant
    /// failure (exit 4) or a stop (diverged, left the design region, law failure: exit 3) otherwise. The
    /// results up to the stop are in `self`.
    pub fn failure(&self) -> Option<Failure> {
        let report = &self.report;
        match (&report.reason, &report.stop, self.external.as_ref().and_then(|x| x.end.as_ref())) {
            (Some(StopReason::PlantFailed(stop)), _, _) => {
                Some(Failure::PlantFailed(format!("iteration {}: {}", stop.iteration, stop.error)))
            }
            (_, Some(stop), _) => Some(Failure::Diverged(format!("iteration {}: {}", stop.iteration, stop.error))),
            (_, None, Some(e)) => Some(Failure::PlantFailed(format!("after the run (results written): {e}"))),
            (_, None, None) => None,
        }
    }
}

/// A run ready to start: the setup checked and its histories laid out (the reference sampled), so that
/// everything that can be refused is refused before a front end announces the run or creates its folder.
#[derive(Debug)]
pub struct PreparedRun<'a> {
    setup: &'a Setup,
    name: String,
    history: RunHistory,
    /// The setup's experiment, built once for the reference and the run.
    experiment: Experiment,
}

/// Prepares a run of `setup` named `name` (the preset or the config file's stem, for summary.json).
///
/// Errors: [`Failure::BadInput`] for a reference or design that cannot be built.
pub fn prepare<'a>(setup: &'a Setup, name: &str) -> Result<PreparedRun<'a>, Failure> {
    let r = &setup.reference;
    let reference = nmp_ilc::PeriodicReference::new(r.shape, r.period_s, r.peak_to_peak_m, r.transition_s)
        .map_err(|e| Failure::BadInput(e.into()))?;
    let step_s = setup.simulation.step_s;
    let n = nmp_ilc::samples_per_period(reference.period_s(), step_s).map_err(|e| Failure::BadInput(e.into()))?;
    let experiment = setup.one_experiment()?;
    let series = reference_series(&experiment, n)?;
    let mut history = RunHistory::new(series, plant_labels(setup));
    history.reserve(setup.simulation.iterations, setup.controller.wait_periods + 1, n);
    Ok(PreparedRun { setup, name: name.to_string(), history, experiment })
}

/// [`prepare`] then [`PreparedRun::run`].
pub fn run(setup: &Setup, name: &str, observer: &mut dyn Observer) -> Result<RunOutput, Failure> {
    prepare(setup, name)?.run(observer)
}

impl PreparedRun<'_> {
    /// Runs the setup's law on its true plant (simulated, or the external process of `setup.external`),
    /// recording the histories and passing every iteration to `observer` too (a progress line, a callback).
    ///
    /// Errors: [`Failure::BadInput`] for a law or controller that cannot be built, [`Failure::PlantFailed`] for
    /// an external plant that cannot be started (nothing was run). A run that stops early is not an error: see
    /// [`RunOutput::failure`].
    pub fn run(self, observer: &mut dyn Observer) -> Result<RunOutput, Failure> {
        let PreparedRun { setup, name, mut history, experiment } = self;
        let start = Instant::now();
        let mut observers = (&mut history, observer);
        let (report, external) = match &setup.external {
            None => (setup.run_on(experiment, &mut observers)?, None),
            Some(spec) => {
                let mut controller = setup.learning_controller_on(experiment)?;
                // Not started: a plant failure (exit 4), "... (nothing was run; no results written)".
                let mut plant = spec.open(setup.simulation.step_s, &setup.state_names())?;
                let report = controller.run_against(&mut plant, &mut observers);
                let samples = plant.measurements_read().saturating_sub(1);
                let capabilities = plant.capabilities().to_vec();
                let end = if matches!(report.reason, Some(StopReason::PlantFailed(_))) {
                    drop(plant); // killed and reaped
                    None
                } else {
                    plant.finish(samples).err().map(|e| e.to_string())
                };
                (report, Some(ExternalPlantRun { samples, end, capabilities }))
            }
        };
        let compute_s = start.elapsed().as_secs_f64();
        let iterations = setup.simulation.iterations;
        let summary =
            Summary::new(&name, setup.law, iterations, &report, compute_s, Units::of(setup), design_summary(setup)?);
        Ok(RunOutput { report, history, summary, compute_s, external })
    }
}
