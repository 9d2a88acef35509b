//! What a run of Algorithm 1 is set with and reports: the loop settings, the per-iteration metrics and
//! records, the observers, the run report and why the run stopped.

use crate::error::{Error, PlantError};
use crate::simulation::PeriodRecord;

/// Most channels (inputs = tracked outputs) of a square plant the learning core takes.
pub const MAX_CHANNELS: usize = 8;

/// Why learning stopped: not an error (a converged run, a spent budget), or the error that ended it.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// ||x_e||_T fell below [`LoopSettings::stop_below_m`].
    Converged(Converged),
    /// Every iteration of the budget ran; v^K is the final feedforward.
    IterationBudget {
        /// The iterations run.
        iterations: usize,
    },
    /// The measured state left the design region (or became non-finite), or the model failed on it.
    LeftDesignRegion(Stop),
    /// The plant side failed (an external plant that sent a bad line, exited or did not answer).
    PlantFailed(Stop),
    /// ||x_e||_T grew above the divergence factor times the best so far, or a metric of the iteration is not
    /// finite ([`Error::NonFiniteMetric`](crate::RunError::NonFiniteMetric)).
    Diverged(Stop),
    /// The inversion or the learning law failed.
    LawFailed(Stop),
    /// An observer (or the caller, [`LearningController::request_stop`](crate::learning::LearningController::request_stop)) asked to stop.
    Requested {
        /// The iterations completed.
        iterations: usize,
    },
}

impl StopReason {
    /// The error that ended the run, if it was one.
    pub fn error(&self) -> Option<&Stop> {
        match self {
            Self::LeftDesignRegion(s) | Self::PlantFailed(s) | Self::Diverged(s) | Self::LawFailed(s) => Some(s),
            _ => None,
        }
    }

    /// A short name: `converged`, `budget`, `left-design-region`, `plant-failed`, `diverged`, `law-failed`,
    /// `requested`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Converged(_) => "converged",
            Self::IterationBudget { .. } => "budget",
            Self::LeftDesignRegion(_) => "left-design-region",
            Self::PlantFailed(_) => "plant-failed",
            Self::Diverged(_) => "diverged",
            Self::LawFailed(_) => "law-failed",
            Self::Requested { .. } => "requested",
        }
    }

    pub(super) fn of_process_error(iteration: usize, error: Error) -> Self {
        let stop = Stop { iteration, error };
        match stop.error {
            Error::Plant(PlantError::PlantFailed { .. }) => Self::PlantFailed(stop),
            _ => Self::LeftDesignRegion(stop),
        }
    }
}

/// Settings of the learning loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSettings {
    /// Iterations k = 0 .. iterations-1.
    pub iterations: usize,
    /// n_k: periods waited before the recorded one (Algorithm 1, S2); each iteration runs n_k + 1 periods.
    pub wait_periods: usize,
    /// Stop when ||x_e||_T exceeds this factor times the best so far (None: never).
    pub divergence_factor: Option<f64>,
    /// Stop, converged, once ||x_e||_T falls below this tolerance \[m\] (None: run every iteration).
    pub stop_below_m: Option<f64>,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self { iterations: 30, wait_periods: 2, divergence_factor: None, stop_below_m: None }
    }
}

impl LoopSettings {
    /// Checks the stops: a tolerance finite and > 0, a divergence factor finite and > 1.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) naming `stop_below_m` or
    /// `divergence_factor`.
    pub fn validate(&self) -> crate::error::Result<()> {
        if let Some(t) = self.stop_below_m
            && !(t.is_finite() && t > 0.0)
        {
            return Err(Error::Input(crate::error::InputError::InvalidParameter {
                name: "stop_below_m",
                value: t,
                requirement: "must be finite and > 0",
            }));
        }
        if let Some(f) = self.divergence_factor
            && !(f.is_finite() && f > 1.0)
        {
            return Err(Error::Input(crate::error::InputError::InvalidParameter {
                name: "divergence_factor",
                value: f,
                requirement: "must be finite and > 1",
            }));
        }
        Ok(())
    }
}

/// The per-iteration figures of merit, over the recorded period of iteration k (v^k applied). With m > 1
/// channels a norm is over the vector, `||x||_T = sqrt(mean over the period of sum_j x_j^2)` (with mixed
/// units only a summary; [`IterationMetrics::error_rms_output`] gives each output's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationMetrics {
    /// k.
    pub iteration: usize,
    /// ||x_e||_T: RMS of the tracking error p - p_d of the tracked outputs, in the output's unit (the
    /// cart-pole's x_c - x_cd \[m\]).
    pub error_rms: f64,
    /// ||e_y||_T: RMS of the redefined output's error y - y_d (the cart-pole's \[m/s\]).
    pub redefined_error_rms: f64,
    /// max |x_e| over the outputs, in the output's unit.
    pub error_max: f64,
    /// The largest |excursion| of the plant (the cart-pole's |theta| \[rad\]; 0 for a plant that defines none).
    pub excursion_max: f64,
    /// max |u|, the largest |u_j|, in the input's unit (the cart-pole's \[N\]).
    pub input_max: f64,
    /// ||v^k||_T, the feedforward, in the input's unit.
    pub feedforward_rms: f64,
    /// ||psi^k||_T.
    pub psi_rms: f64,
    /// Fraction of the recorded period's samples (of every input) where the demanded |u| exceeded the input
    /// limit (0 without a limit).
    pub saturated_fraction: f64,
    /// m: the channels (tracked outputs).
    pub channels: usize,
    /// ||x_e,j||_T of each tracked output j < m (the rest 0).
    pub error_rms_outputs: [f64; MAX_CHANNELS],
}

impl IterationMetrics {
    pub(crate) fn from_record(iteration: usize, record: &PeriodRecord, psi: &[f64]) -> Self {
        if let Some(metrics) = Self::one_channel(iteration, record, psi) {
            return metrics;
        }
        let m = record.channels.max(1);
        let error_rms = vector_rms(&record.tracking_error, m);
        let mut error_rms_outputs = [0.0; MAX_CHANNELS];
        if m > 1 {
            for (j, o) in error_rms_outputs.iter_mut().enumerate().take(m) {
                *o = channel_rms(&record.tracking_error, m, j);
            }
        } else {
            error_rms_outputs[0] = error_rms;
        }
        Self {
            iteration,
            error_rms,
            redefined_error_rms: vector_rms(&record.output_error, m),
            error_max: max_abs(&record.tracking_error),
            excursion_max: max_abs(&record.excursion),
            input_max: max_abs(&record.control),
            feedforward_rms: vector_rms(&record.feedforward, m),
            psi_rms: vector_rms(psi, m),
            saturated_fraction: saturated_fraction(&record.control, &record.demanded),
            channels: m,
            error_rms_outputs,
        }
    }

    /// [`IterationMetrics::from_record`] of a single-channel record whose signals all have the same length, in
    /// one pass: every sum and maximum accumulated in the order of the separate passes ([`rms`], [`max_abs`],
    /// [`saturated_fraction`]), so the same bits. None for any other record.
    fn one_channel(iteration: usize, record: &PeriodRecord, psi: &[f64]) -> Option<Self> {
        let n = record.tracking_error.len();
        let p = record;
        let signals = [&p.output_error, &p.excursion, &p.control, &p.feedforward, &p.demanded];
        if p.channels > 1 || n == 0 || psi.len() != n || signals.iter().any(|s| s.len() != n) {
            return None;
        }
        let larger = |m: f64, v: f64| if m.is_nan() || v.is_nan() { f64::NAN } else { m.max(v.abs()) };
        let (mut x_e, mut e_y, mut v, mut psi_sum) = (-0.0, -0.0, -0.0, -0.0);
        let (mut error_max, mut excursion_max, mut input_max, mut cut) = (0.0, 0.0, 0.0, 0usize);
        let (tracking, output, feedforward) = (&p.tracking_error[..n], &p.output_error[..n], &p.feedforward[..n]);
        let (excursion, control, demanded) = (&p.excursion[..n], &p.control[..n], &p.demanded[..n]);
        for (i, &q) in psi.iter().enumerate() {
            let (x, y, f, u) = (tracking[i], output[i], feedforward[i], control[i]);
            x_e += x * x;
            e_y += y * y;
            v += f * f;
            psi_sum += q * q;
            error_max = larger(error_max, x);
            excursion_max = larger(excursion_max, excursion[i]);
            input_max = larger(input_max, u);
            cut += usize::from(demanded[i].abs() > u.abs());
        }
        let rms_of = |sum: f64| (sum / n as f64).sqrt();
        let error_rms = rms_of(x_e);
        let mut error_rms_outputs = [0.0; MAX_CHANNELS];
        error_rms_outputs[0] = error_rms;
        Some(Self {
            iteration,
            error_rms,
            redefined_error_rms: rms_of(e_y),
            error_max,
            excursion_max,
            input_max,
            feedforward_rms: rms_of(v),
            psi_rms: rms_of(psi_sum),
            saturated_fraction: cut as f64 / n as f64,
            channels: 1,
            error_rms_outputs,
        })
    }

    /// ||x_e,j||_T of tracked output j (j < m).
    pub fn error_rms_output(&self, j: usize) -> f64 {
        self.error_rms_outputs.get(j).copied().unwrap_or(0.0)
    }
}

/// RMS over one period, the T-norm of Appendix A for samples.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// The T-norm of a sample-major signal of m channels: `sqrt(mean over samples of sum_j x_j^2)` (m = 1:
/// [`rms`]).
pub fn vector_rms(x: &[f64], channels: usize) -> f64 {
    if channels <= 1 {
        return rms(x);
    }
    let samples = x.len() / channels;
    if samples == 0 {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / samples as f64).sqrt()
}

/// The T-norm of channel j of a sample-major signal of m channels.
pub fn channel_rms(x: &[f64], channels: usize, j: usize) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for v in x.iter().skip(j).step_by(channels.max(1)) {
        sum += v * v;
        count += 1;
    }
    if count == 0 { 0.0 } else { (sum / count as f64).sqrt() }
}

/// The fraction of samples where the demanded input exceeds the applied one in size (the limit cut it).
fn saturated_fraction(control: &[f64], demanded: &[f64]) -> f64 {
    if control.is_empty() || demanded.len() != control.len() {
        return 0.0;
    }
    let cut = control.iter().zip(demanded).filter(|(u, d)| d.abs() > u.abs()).count();
    cut as f64 / control.len() as f64
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m: f64, v| if m.is_nan() || v.is_nan() { f64::NAN } else { m.max(v.abs()) })
}

/// Everything an observer gets at the end of an iteration.
#[derive(Debug, Clone, Copy)]
pub struct IterationRecord<'a> {
    /// The figures of merit.
    pub metrics: IterationMetrics,
    /// The recorded (last) period of the iteration.
    pub period: &'a PeriodRecord,
    /// The periodic solution of the inversion over the recorded period, `eta_components` values per sample,
    /// sample after sample: e_eta1+ (21) for one unstable zero, eps (the vector inversion) for several.
    pub eta: &'a [f64],
    /// Values of [`IterationRecord::eta`] per sample (the number of unstable zeros).
    pub eta_components: usize,
    /// psi^k (21b).
    pub psi: &'a [f64],
}

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// The iteration during which it stopped.
    pub iteration: usize,
    /// What happened, with the numbers.
    pub error: Error,
}

/// A run that stopped early because it reached its tolerance ([`LoopSettings::stop_below_m`]): not an error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Converged {
    /// The iteration whose ||x_e||_T fell below the tolerance (its v^k is the final feedforward).
    pub iteration: usize,
    /// Its ||x_e||_T (the output's unit).
    pub error_rms: f64,
    /// The tolerance (the output's unit).
    pub tolerance_m: f64,
}

/// The result of a run: what was computed, and why it stopped early if it did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The metrics of every completed iteration.
    pub iterations: Vec<IterationMetrics>,
    /// Some if the run stopped before all iterations (diverged or left the design region).
    pub stop: Option<Stop>,
    /// Some if the run stopped early because ||x_e||_T fell below [`LoopSettings::stop_below_m`].
    pub converged: Option<Converged>,
    /// The feedforward after the last update, v^{K} \[N\].
    pub final_feedforward: Vec<f64>,
    /// Plant periods of operation up to the end of each completed iteration's recorded period, one entry per
    /// [`RunReport::iterations`]: the n_k + 1 periods of every iteration so far plus the probe periods of
    /// the updates before it (what a rig pays).
    pub periods: Vec<usize>,
    /// Why learning stopped (None only for a report taken while it still runs).
    pub reason: Option<StopReason>,
}

impl RunReport {
    /// Whether the run stopped early.
    pub fn diverged(&self) -> bool {
        self.stop.is_some()
    }

    /// ||x_e||_T of the last completed iteration.
    pub fn final_error_rms(&self) -> Option<f64> {
        self.iterations.last().map(|m| m.error_rms)
    }

    /// The first iteration with ||x_e||_T below `threshold_m`.
    pub fn first_iteration_below(&self, threshold_m: f64) -> Option<usize> {
        self.iterations.iter().find(|m| m.error_rms < threshold_m).map(|m| m.iteration)
    }

    /// Plant periods of operation until ||x_e||_T first went below `threshold_m` (waiting and probe periods
    /// included, up to the end of that iteration's recorded period).
    pub fn periods_to(&self, threshold_m: f64) -> Option<usize> {
        self.iterations.iter().zip(&self.periods).find(|(m, _)| m.error_rms < threshold_m).map(|(_, &p)| p)
    }

    /// The iteration with the smallest ||x_e||_T.
    pub fn best(&self) -> Option<IterationMetrics> {
        self.iterations.iter().copied().min_by(|a, b| a.error_rms.total_cmp(&b.error_rms))
    }
}

/// Receives the loop's records; every method defaults to doing nothing.
pub trait Observer {
    /// After every period (waiting or recorded) of iteration `iteration`, `period` in 0..=n_k; a period that
    /// stopped the run early comes with the samples it recorded up to the stop.
    fn observe_period(&mut self, _iteration: usize, _period: usize, _record: &PeriodRecord) {}
    /// After every iteration, with its recorded period and inversion.
    fn observe_iteration(&mut self, _record: &IterationRecord<'_>) {}
    /// At the end.
    fn observe_final(&mut self, _report: &RunReport) {}
    /// Asked after every iteration: `true` stops learning there ([`StopReason::Requested`]).
    fn should_stop(&mut self) -> bool {
        false
    }
}

/// An observer that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {}

impl<A: Observer, B: Observer> Observer for (A, B) {
    fn observe_period(&mut self, iteration: usize, period: usize, record: &PeriodRecord) {
        self.0.observe_period(iteration, period, record);
        self.1.observe_period(iteration, period, record);
    }
    fn observe_iteration(&mut self, record: &IterationRecord<'_>) {
        self.0.observe_iteration(record);
        self.1.observe_iteration(record);
    }
    fn observe_final(&mut self, report: &RunReport) {
        self.0.observe_final(report);
        self.1.observe_final(report);
    }
    fn should_stop(&mut self) -> bool {
        let a = self.0.should_stop();
        self.1.should_stop() || a
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn observe_period(&mut self, iteration: usize, period: usize, record: &PeriodRecord) {
        (**self).observe_period(iteration, period, record);
    }
    fn observe_iteration(&mut self, record: &IterationRecord<'_>) {
        (**self).observe_iteration(record);
    }
    fn observe_final(&mut self, report: &RunReport) {
        (**self).observe_final(report);
    }
    fn should_stop(&mut self) -> bool {
        (**self).should_stop()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_largest_magnitude_keeps_a_nan() {
        assert!((super::max_abs(&[0.1, -0.3, 0.2]) - 0.3).abs() < 1e-15);
        assert!(super::max_abs(&[0.1, f64::NAN, 0.2]).is_nan());
        assert!(super::max_abs(&[f64::NAN, 0.2]).is_nan());
    }
}
