//! Algorithm 1 as a state machine fed one period (or one sample) at a time.
//!
//! [`LearningCore`] is the one implementation of the iterations: the feedforward of the period to come,
//! the wait periods n_k, the record of the last period, the inversion (21) and the law's update at the period
//! boundary, probes, metrics and stop reasons. [`crate::LearningLoop::run`] drives it with whole simulated
//! periods; [`LearningController`] drives it sample by sample from measurements (a rig, a simulator).
//!
//! The update is synchronous by default: computed in the step that closes the recorded period, so the next
//! period already applies v^{k+1}. In real-time mode it runs on a worker thread while the plant goes on: v is
//! double-buffered, v^{k+1} is swapped in at the first period boundary after it arrives, and every period that
//! ran with the old v counts as one of the n_k wait periods of the next iteration (so n_k >= 1 is required).

use crate::error::{InputError, RunError};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};
use std::thread::JoinHandle;

use super::executor::{
    Converged, IterationMetrics, IterationRecord, LoopSettings, MAX_CHANNELS, Observer, RunReport, Stop, StopReason,
};
use super::interface::{IterationData, LearningContext, LearningLaw, UpdateStep};
use crate::error::{Error, Result};
use crate::inversion::StableInversion;
use crate::simulation::PeriodRecord;

/// The report's rows are reserved for at most this many iterations (about 90 MB), so that `step` does not
/// allocate within them; a longer run grows its report (amortized) past it.
pub const MAX_RESERVED_ITERATIONS: usize = 1 << 20;

/// When the update of v runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UpdateMode {
    /// In the step (or period) that closes the recorded period: v^{k+1} applies from the next period.
    #[default]
    Synchronous,
    /// On a worker thread, every step bounded; needs n_k >= 1. v^{k+1} applies from the period after the
    /// one in which it arrived; that period counts as one of the n_k wait periods, so v^{k+1} runs n_k - 1 whole
    /// periods before its record, whatever the worker's delay.
    RealTime,
}

/// Which part of an update a job asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    /// The inversion (21) of the recorded e_y.
    Invert,
    /// The law's first stage.
    Begin,
    /// The law's next stage after a probe.
    Continue,
}

/// The buffers of one update, moved to the worker and back (no allocation per update).
#[derive(Debug)]
struct UpdateBuffers {
    /// The recorded period of the iteration being updated.
    record: PeriodRecord,
    /// The inversion's periodic solution.
    eta: Vec<f64>,
    /// psi^k.
    psi: Vec<f64>,
    /// v^{k+1} being computed.
    next: Vec<f64>,
    /// A probe's feedforward.
    probe_feedforward: Vec<f64>,
    /// e_y of a probe's last period.
    probe_error: Vec<f64>,
    /// The iteration k being updated.
    iteration: usize,
}

impl UpdateBuffers {
    fn new(samples: usize, state_dim: usize, channels: usize, components: usize) -> Self {
        let signal = samples * channels;
        Self {
            record: PeriodRecord::with_channels(samples, state_dim, channels),
            eta: vec![0.0; samples * components],
            psi: vec![0.0; signal],
            next: vec![0.0; signal],
            probe_feedforward: vec![0.0; signal],
            probe_error: vec![0.0; signal],
            iteration: 0,
        }
    }
}

/// Runs one stage of an update (on the caller's thread or the worker).
fn run_stage<L: LearningLaw, I: StableInversion>(
    law: &mut L,
    inversion: &mut I,
    context: &LearningContext,
    stage: Stage,
    b: &mut UpdateBuffers,
) -> Result<UpdateStep> {
    let UpdateBuffers { record, eta, psi, next, probe_feedforward, probe_error, iteration } = b;
    if stage == Stage::Invert {
        inversion.invert(&record.output_error, context.step_s, eta, psi)?;
        return Ok(UpdateStep::Done);
    }
    let data = IterationData {
        iteration: *iteration,
        output_error: &record.output_error,
        psi,
        feedforward: &record.feedforward,
        control: &record.control,
    };
    if stage == Stage::Begin {
        next.copy_from_slice(&record.feedforward);
        law.begin_update(context, &data, next, probe_feedforward)
    } else {
        law.continue_update(context, &data, probe_error, next, probe_feedforward)
    }
}

type Job = (Stage, UpdateBuffers);
type Reply = (Stage, Result<UpdateStep>, UpdateBuffers);

/// Where the law and the inversion live.
enum Engine<L, I> {
    Inline {
        law: L,
        inversion: I,
    },
    Worker {
        jobs: Option<SyncSender<Job>>,
        replies: Receiver<Reply>,
        handle: Option<JoinHandle<(L, I)>>,
    },
    /// Between a joined worker and nothing (after [`LearningCore::finish`] failed to get the law back).
    Gone,
}

impl<L, I> std::fmt::Debug for Engine<L, I> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Inline { .. } => "Inline",
            Self::Worker { .. } => "Worker",
            Self::Gone => "Gone",
        })
    }
}

/// What the core does in the period now running.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Activity {
    /// Applying v; `recording` if this period is the recorded one of the iteration.
    Running { recording: bool },
    /// Applying a probe feedforward; `remaining` periods including this one.
    Probing { remaining: usize },
    /// Learning has stopped; v is applied without recording.
    Stopped,
}

/// Where the update of v stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Update {
    /// None in progress.
    Idle,
    /// A stage is with the worker.
    InFlight,
    /// A probe was asked for; it starts at the next boundary.
    ProbeAsked,
    /// v^{k+1} is ready; it is swapped in at the next boundary.
    Ready,
}

/// Algorithm 1 as a state machine over periods (see the module docs).
#[derive(Debug)]
pub struct LearningCore<L, I> {
    engine: Engine<L, I>,
    context: LearningContext,
    settings: LoopSettings,
    mode: UpdateMode,
    /// The feedforward applied, v^k.
    feedforward: Vec<f64>,
    /// The period being recorded now.
    record: PeriodRecord,
    /// The update's buffers while they are here (None while with the worker).
    buffers: Option<UpdateBuffers>,
    activity: Activity,
    update: Update,
    /// The iteration whose periods run now (the next one recorded).
    iteration: usize,
    /// Wait periods completed in this iteration.
    waits: usize,
    best: Option<(usize, f64)>,
    periods: usize,
    report: RunReport,
    reason: Option<StopReason>,
    stop_requested: bool,
    /// The input limits \[input units\] of the anti-windup projection, one per input (None: no limit).
    input_limit: Option<Vec<f64>>,
}

impl<L: LearningLaw, I: StableInversion> LearningCore<L, I> {
    /// A core with the update on the caller's thread; v^0 from the law.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) for a bad divergence factor or tolerance; a law that cannot start stops
    /// the core at once ([`StopReason::LawFailed`]) instead.
    pub fn new(
        law: L,
        inversion: I,
        context: LearningContext,
        settings: LoopSettings,
        state_dim: usize,
    ) -> Result<Self> {
        settings.validate()?;
        let m = context.channels;
        if !(1..=MAX_CHANNELS).contains(&m) {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "channels",
                value: m as f64,
                requirement: "must be 1 ..= 8 (inputs = tracked outputs of a square plant)",
            }));
        }
        let n = context.samples;
        let components = inversion.components();
        let mut core = Self {
            engine: Engine::Inline { law, inversion },
            context,
            settings,
            mode: UpdateMode::Synchronous,
            feedforward: vec![0.0; n * m],
            record: PeriodRecord::with_channels(n, state_dim, m),
            buffers: Some(UpdateBuffers::new(n, state_dim, m, components)),
            activity: Activity::Running { recording: settings.wait_periods == 0 },
            update: Update::Idle,
            iteration: 0,
            waits: 0,
            best: None,
            periods: 0,
            report: RunReport {
                iterations: Vec::with_capacity(settings.iterations.min(MAX_RESERVED_ITERATIONS)),
                stop: None,
                converged: None,
                final_feedforward: Vec::with_capacity(n * m),
                periods: Vec::with_capacity(settings.iterations.min(MAX_RESERVED_ITERATIONS)),
                reason: None,
            },
            reason: None,
            stop_requested: false,
            input_limit: None,
        };
        let Engine::Inline { law, .. } = &mut core.engine else { unreachable!("built inline") };
        if let Err(error) = law.initialize(&core.context, &mut core.feedforward) {
            core.stop(StopReason::LawFailed(Stop { iteration: 0, error }));
        } else if settings.iterations == 0 {
            core.stop(StopReason::IterationBudget { iterations: 0 });
        }
        Ok(core)
    }

    /// The learning context (h, N, b0, rho).
    pub fn context(&self) -> &LearningContext {
        &self.context
    }

    /// The feedforward of the period now running (v^k, or a probe's).
    pub fn period_feedforward(&self) -> &[f64] {
        match (self.activity, &self.buffers) {
            (Activity::Probing { .. }, Some(b)) => &b.probe_feedforward,
            _ => &self.feedforward,
        }
    }

    /// The feedforward of the period now running and the record to fill.
    pub fn period_buffers(&mut self) -> (&[f64], &mut PeriodRecord) {
        match (self.activity, &self.buffers) {
            (Activity::Probing { .. }, Some(b)) => (&b.probe_feedforward, &mut self.record),
            _ => (&self.feedforward, &mut self.record),
        }
    }

    /// v^k, the feedforward learned so far.
    pub fn feedforward(&self) -> &[f64] {
        &self.feedforward
    }

    /// Whether learning goes on.
    pub fn is_learning(&self) -> bool {
        self.activity != Activity::Stopped
    }

    /// Whether the period now running is recorded (the last of an iteration).
    pub fn is_recording(&self) -> bool {
        self.activity == (Activity::Running { recording: true })
    }

    /// Completed learning iterations.
    pub fn iterations_done(&self) -> usize {
        self.report.iterations.len()
    }

    /// Why learning stopped, once it has.
    pub fn stop_reason(&self) -> Option<&StopReason> {
        self.reason.as_ref()
    }

    /// The report so far.
    pub fn report(&self) -> &RunReport {
        &self.report
    }

    /// Asks learning to stop at the next iteration boundary (v is kept).
    pub fn request_stop(&mut self) {
        self.stop_requested = true;
    }

    /// Sets the input limit L \[input unit\] of the anti-windup projection (None: none). At the swap of
    /// v^{k+1}, with the feedback part of the recorded period `u_fb(t) = u_dem(t) - v^k(t)` (the demanded
    /// input less its feedforward), each sample is projected onto the feasible band
    /// `v^{k+1}(t) <- clamp(v^{k+1}(t), -L - u_fb(t), L - u_fb(t))`, so that the demanded input
    /// `u_fb + v^{k+1}` stays within +-L where the feedback repeats: the learning cannot wind up against
    /// the limit.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`input_limit`) unless the limit is positive and finite.
    pub fn set_input_limit(&mut self, limit: Option<f64>) -> Result<()> {
        let limits = limit.map(|l| vec![l; self.context.channels]);
        self.set_input_limits(limits.as_deref())
    }

    /// As [`LearningCore::set_input_limit`] with one limit per input (m values).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`input_limit`) unless every limit is positive and finite;
    /// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) unless there are m of them.
    pub fn set_input_limits(&mut self, limits: Option<&[f64]>) -> Result<()> {
        if let Some(ls) = limits {
            if ls.len() != self.context.channels {
                return Err(Error::Input(InputError::LengthMismatch {
                    what: "input_limit",
                    expected: self.context.channels,
                    got: ls.len(),
                }));
            }
            for &l in ls {
                crate::error::positive("input_limit", l)?;
            }
        }
        self.input_limit = limits.map(<[f64]>::to_vec);
        Ok(())
    }

    /// The input limits of the anti-windup projection, one per input.
    pub fn input_limit(&self) -> Option<&[f64]> {
        self.input_limit.as_deref()
    }

    /// The law, while it is on this thread (None while a real-time worker holds it).
    pub fn law(&self) -> Option<&L> {
        match &self.engine {
            Engine::Inline { law, .. } => Some(law),
            _ => None,
        }
    }

    /// The period now running stopped early with `error` from the plant or the measurement; the record
    /// holds the samples up to it.
    pub fn process_failed(&mut self, error: Error, observer: &mut dyn Observer) {
        if !self.is_learning() {
            return;
        }
        let iteration = match (self.activity, &self.buffers) {
            (Activity::Probing { .. }, Some(b)) => b.iteration,
            _ => self.iteration,
        };
        if matches!(self.activity, Activity::Running { .. }) && !self.record.is_empty() {
            observer.observe_period(self.iteration, self.waits, &self.record);
        }
        self.stop(StopReason::of_process_error(iteration, error));
        observer.observe_final(&self.report);
    }

    /// The period now running is complete (the record holds all its samples): Algorithm 1 at the boundary.
    pub fn end_of_period(&mut self, observer: &mut dyn Observer) {
        self.poll(observer);
        self.periods += 1;
        match self.activity {
            Activity::Stopped => return,
            Activity::Probing { remaining } => {
                if remaining > 1 {
                    self.activity = Activity::Probing { remaining: remaining - 1 };
                    return;
                }
                // The probe's last period: hand its e_y to the law.
                if let Some(b) = self.buffers.as_mut() {
                    b.probe_error.copy_from_slice(&self.record.output_error);
                }
                self.activity = Activity::Running { recording: false };
                self.waits = 0;
                self.submit(Stage::Continue, observer);
            }
            Activity::Running { recording } => {
                observer.observe_period(self.iteration, self.waits, &self.record);
                if recording {
                    // Keep the recorded period for the update; record the next into the spare buffer.
                    if let Some(b) = self.buffers.as_mut() {
                        std::mem::swap(&mut b.record, &mut self.record);
                        b.iteration = self.iteration;
                    }
                    self.iteration += 1;
                    self.waits = 0;
                    self.submit(Stage::Invert, observer);
                } else {
                    self.waits += 1;
                }
            }
        }
        if !self.is_learning() {
            return;
        }
        // At the boundary: start an asked-for probe, or swap in a ready v^{k+1}.
        match self.update {
            Update::ProbeAsked => {
                self.activity = Activity::Probing { remaining: self.settings.wait_periods + 1 };
                self.update = Update::InFlight;
                return;
            }
            Update::Ready => {
                if let Some(b) = self.buffers.as_mut() {
                    if let Some(limits) = &self.input_limit {
                        project_feasible(&mut b.next, &b.record, limits);
                    }
                    std::mem::swap(&mut self.feedforward, &mut b.next);
                }
                // Only the period in which a real-time update arrived counts as a wait: the earlier late periods
                // ran v^k, so v^{k+1} still runs n_k - 1 whole periods before its record, however late it came.
                self.waits = self.waits.min(1);
                self.update = Update::Idle;
                let done = self.report.iterations.len();
                if done >= self.settings.iterations {
                    self.stop(StopReason::IterationBudget { iterations: done });
                    observer.observe_final(&self.report);
                    return;
                }
            }
            Update::Idle | Update::InFlight => {}
        }
        let recording = self.update == Update::Idle && self.waits >= self.settings.wait_periods;
        self.activity = Activity::Running { recording };
    }

    /// Receives the worker's replies (real-time mode; nothing to do otherwise). Never blocks.
    pub fn poll(&mut self, observer: &mut dyn Observer) {
        loop {
            let reply = match &self.engine {
                Engine::Worker { replies, .. } if self.update == Update::InFlight => match replies.try_recv() {
                    Ok(r) => r,
                    Err(TryRecvError::Empty) => return,
                    Err(TryRecvError::Disconnected) => {
                        self.update = Update::Idle;
                        let error = Error::Input(InputError::InvalidParameter {
                            name: "update worker",
                            value: f64::NAN,
                            requirement: "stopped unexpectedly (its thread panicked)",
                        });
                        self.stop(StopReason::LawFailed(Stop { iteration: self.iteration, error }));
                        observer.observe_final(&self.report);
                        return;
                    }
                },
                _ => return,
            };
            let (stage, result, buffers) = reply;
            self.buffers = Some(buffers);
            self.update = Update::Idle;
            self.on_reply(stage, result, observer);
        }
    }

    /// Hands a stage to the engine: inline, it runs now (and the next stages with it); with a worker, it is
    /// sent and the reply comes through [`LearningCore::poll`].
    fn submit(&mut self, stage: Stage, observer: &mut dyn Observer) {
        let Some(mut buffers) = self.buffers.take() else { return };
        match &mut self.engine {
            Engine::Inline { law, inversion } => {
                let result = run_stage(law, inversion, &self.context, stage, &mut buffers);
                self.buffers = Some(buffers);
                self.on_reply(stage, result, observer);
            }
            Engine::Worker { jobs: Some(jobs), .. } => {
                // The channel holds one job and the worker takes one at a time: this never blocks long.
                if jobs.send((stage, buffers)).is_ok() {
                    self.update = Update::InFlight;
                } else {
                    let error = Error::Input(InputError::InvalidParameter {
                        name: "update worker",
                        value: f64::NAN,
                        requirement: "stopped unexpectedly (its thread panicked)",
                    });
                    self.stop(StopReason::LawFailed(Stop { iteration: self.iteration, error }));
                    observer.observe_final(&self.report);
                }
            }
            Engine::Worker { jobs: None, .. } | Engine::Gone => {}
        }
    }

    fn on_reply(&mut self, stage: Stage, result: Result<UpdateStep>, observer: &mut dyn Observer) {
        if !self.is_learning() {
            return;
        }
        let Some(b) = self.buffers.as_ref() else { return };
        let k = b.iteration;
        let step = match result {
            Ok(step) => step,
            Err(error) => {
                self.stop(StopReason::LawFailed(Stop { iteration: k, error }));
                observer.observe_final(&self.report);
                return;
            }
        };
        match stage {
            Stage::Invert => {
                let metrics = IterationMetrics::from_record(k, &b.record, &b.psi);
                observer.observe_iteration(&IterationRecord {
                    metrics,
                    period: &b.record,
                    eta: &b.eta,
                    eta_components: b.eta.len() / self.context.samples.max(1),
                    psi: &b.psi,
                });
                self.report.iterations.push(metrics);
                // The periods up to the end of this iteration's recorded period (late periods since excluded).
                let since = self.periods_since_record();
                self.report.periods.push(self.periods - since);
                if let Some(reason) = self.check_iteration(&metrics, observer) {
                    self.stop(reason);
                    observer.observe_final(&self.report);
                    return;
                }
                self.submit(Stage::Begin, observer);
            }
            Stage::Begin | Stage::Continue => match step {
                UpdateStep::Probe => self.update = Update::ProbeAsked,
                UpdateStep::Done => self.update = Update::Ready,
            },
        }
    }

    /// Periods completed since the last recorded period ended (late periods of a real-time update).
    fn periods_since_record(&self) -> usize {
        match self.activity {
            Activity::Running { .. } => self.waits,
            _ => 0,
        }
    }

    /// Divergence, convergence and stop requests after iteration `metrics.iteration`.
    fn check_iteration(&mut self, metrics: &IterationMetrics, observer: &mut dyn Observer) -> Option<StopReason> {
        let k = metrics.iteration;
        // Non-finite errors cannot be compared (nor become the best): the run diverged.
        let measured = [
            ("error_rms", metrics.error_rms),
            ("redefined_error_rms", metrics.redefined_error_rms),
            ("psi_rms", metrics.psi_rms),
            ("feedforward_rms", metrics.feedforward_rms),
        ];
        if let Some(&(metric, value)) = measured.iter().find(|(_, value)| !value.is_finite()) {
            let error = Error::Run(RunError::NonFiniteMetric { iteration: k, metric, value });
            return Some(StopReason::Diverged(Stop { iteration: k, error }));
        }
        if let (Some(factor), Some((best_iteration, best_m))) = (self.settings.divergence_factor, self.best)
            && metrics.error_rms > factor * best_m
        {
            let error = Error::Run(RunError::ErrorGrowth {
                iteration: k,
                error_m: metrics.error_rms,
                best_m,
                best_iteration,
                factor,
            });
            return Some(StopReason::Diverged(Stop { iteration: k, error }));
        }
        if self.best.is_none_or(|(_, b)| metrics.error_rms < b) {
            self.best = Some((k, metrics.error_rms));
        }
        if let Some(tolerance_m) = self.settings.stop_below_m
            && metrics.error_rms < tolerance_m
        {
            return Some(StopReason::Converged(Converged { iteration: k, error_rms: metrics.error_rms, tolerance_m }));
        }
        if self.stop_requested || observer.should_stop() {
            return Some(StopReason::Requested { iterations: k + 1 });
        }
        None
    }

    fn stop(&mut self, reason: StopReason) {
        match &reason {
            StopReason::Converged(c) => self.report.converged = Some(*c),
            other => {
                if let Some(stop) = other.error() {
                    self.report.stop = Some(stop.clone());
                }
            }
        }
        self.report.final_feedforward.clear();
        self.report.final_feedforward.extend_from_slice(&self.feedforward);
        self.report.reason = Some(reason.clone());
        self.reason = Some(reason);
        self.activity = Activity::Stopped;
    }

    /// Ends learning (if it has not stopped), joins a real-time worker, and returns the report. A core that
    /// is still learning stops with [`StopReason::Requested`].
    pub fn finish(&mut self, observer: &mut dyn Observer) -> RunReport {
        if self.is_learning() {
            let iterations = self.report.iterations.len();
            self.stop(StopReason::Requested { iterations });
            observer.observe_final(&self.report);
        }
        self.join();
        self.report.clone()
    }

    /// Takes the law and inversion back from a real-time worker.
    fn join(&mut self) {
        if let Engine::Worker { jobs, handle, .. } = &mut self.engine {
            jobs.take(); // closes the channel: the worker returns
            let joined = handle.take().and_then(|h| h.join().ok());
            self.engine = match joined {
                Some((law, inversion)) => Engine::Inline { law, inversion },
                None => Engine::Gone,
            };
        }
    }
}

impl<L: LearningLaw + Send + 'static, I: StableInversion + Send + 'static> LearningCore<L, I> {
    /// Moves the update to a worker thread (real-time mode).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`wait_periods`) if n_k = 0: the period in which the update arrives
    /// late must count as a wait period.
    pub fn into_real_time(mut self) -> Result<Self> {
        if self.settings.wait_periods == 0 {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "wait_periods",
                value: 0.0,
                requirement: "must be at least 1 in real-time mode (the period in which the update arrives late \
                              counts as a wait period)",
            }));
        }
        let Engine::Inline { law, inversion } = std::mem::replace(&mut self.engine, Engine::Gone) else {
            return Ok(self);
        };
        let (job_tx, job_rx) = sync_channel::<Job>(1);
        let (reply_tx, reply_rx) = sync_channel::<Reply>(1);
        let context = self.context;
        let handle = std::thread::Builder::new()
            .name("nmp-ilc-update".into())
            .spawn(move || {
                let (mut law, mut inversion) = (law, inversion);
                while let Ok((stage, mut buffers)) = job_rx.recv() {
                    let result = run_stage(&mut law, &mut inversion, &context, stage, &mut buffers);
                    if reply_tx.send((stage, result, buffers)).is_err() {
                        break;
                    }
                }
                (law, inversion)
            })
            .map_err(|e| {
                Error::Input(InputError::InvalidParameter {
                    name: "update worker",
                    value: f64::NAN,
                    requirement: if e.kind() == std::io::ErrorKind::OutOfMemory {
                        "could not be started (out of memory)"
                    } else {
                        "could not be started (no thread)"
                    },
                })
            })?;
        self.engine = Engine::Worker { jobs: Some(job_tx), replies: reply_rx, handle: Some(handle) };
        self.mode = UpdateMode::RealTime;
        Ok(self)
    }
}

impl<L, I> Drop for LearningCore<L, I> {
    fn drop(&mut self) {
        if let Engine::Worker { jobs, handle, .. } = &mut self.engine {
            jobs.take();
            if let Some(h) = handle.take() {
                let _ = h.join();
            }
        }
    }
}

mod step;

pub use step::LearningController;
pub(crate) use step::project_feasible;
