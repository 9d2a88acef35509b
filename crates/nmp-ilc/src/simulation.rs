//! What the sampled loop is made of: one period of the controller side on the plant side's measurements,
//! the input held between samples (zero-order hold), as on a real rig ([`crate::GeneralClosedLoop`] is the
//! simulated loop); the period's record; the integration settings and the RK4 step.

use crate::error::InputError;
use nalgebra::SVector;

use crate::error::{Error, Result, positive};
use crate::sampled::{Sample, SampledController, SampledPlant};

/// One classical Runge-Kutta (RK4) step of `z' = f(t, z)` from `(t_s, z)` over `step_s`.
///
/// Written by hand rather than taken from an ODE crate: the control is held constant over each step
/// (zero-order hold), so a fixed step equal to the sample period is exactly what is needed, and four
/// stack-allocated evaluations per step keep the hot loop free of allocation.
///
/// # Example
/// ```
/// use nalgebra::Vector1;
/// // z' = -z: one step of 0.1 from 1 gives e^{-0.1} to fifth order.
/// let z = nmp_ilc::rk4_step(|_, z: &Vector1<f64>| -z, 0.0, &Vector1::new(1.0), 0.1);
/// assert!((z[0] - (-0.1f64).exp()).abs() < 1e-7);
/// ```
#[inline]
pub fn rk4_step<const N: usize, F>(f: F, t_s: f64, z: &SVector<f64, N>, step_s: f64) -> SVector<f64, N>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let h = step_s;
    let k1 = f(t_s, z);
    let k2 = f(t_s + 0.5 * h, &(z + k1 * (0.5 * h)));
    let k3 = f(t_s + 0.5 * h, &(z + k2 * (0.5 * h)));
    let k4 = f(t_s + h, &(z + k3 * h));
    z + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
}

/// Most integration steps in one period: the buffers of one period stay below about a gigabyte.
pub const MAX_SAMPLES_PER_PERIOD: usize = 10_000_000;

/// The number of steps in one period, checking that T is a whole multiple of h.
///
/// # Errors
/// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) if h or T is not > 0, [`Error::StepsPerPeriodOutOfRange`](crate::InputError::StepsPerPeriodOutOfRange) for fewer than 2 or more
/// than [`MAX_SAMPLES_PER_PERIOD`] steps, [`Error::PeriodNotMultipleOfStep`](crate::InputError::PeriodNotMultipleOfStep) if T / h is not a whole number.
pub fn samples_per_period(period_s: f64, step_s: f64) -> Result<usize> {
    positive("step_s", step_s)?;
    positive("period_s", period_s)?;
    let ratio = period_s / step_s;
    let n = ratio.round();
    if !(2.0..=MAX_SAMPLES_PER_PERIOD as f64).contains(&n) {
        return Err(Error::Input(InputError::StepsPerPeriodOutOfRange {
            period_s,
            step_s,
            steps: ratio,
            min: 2,
            max: MAX_SAMPLES_PER_PERIOD,
        }));
    }
    if (ratio - n).abs() > 1e-9 * ratio {
        return Err(Error::Input(InputError::PeriodNotMultipleOfStep { period_s, step_s, ratio }));
    }
    Ok(n as usize)
}

/// What one period of operation recorded, sample `i` at `t = start_time_s + i step_s` (before the step
/// over which `feedforward[i]` and `control[i]` are held).
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodRecord {
    /// Time of the first sample \[s\].
    pub start_time_s: f64,
    /// Sample period h \[s\].
    pub step_s: f64,
    /// e_y = y - y_d, the redefined-output error (4); m values per sample, sample-major (`[i * m + j]`).
    pub output_error: Vec<f64>,
    /// x_e = p - p_d, the tracking error of the physical output (\[m\] for the cart-pole); m per sample.
    pub tracking_error: Vec<f64>,
    /// The plant's monitored excursion (theta \[rad\] for the cart-pole); one per sample.
    pub excursion: Vec<f64>,
    /// The control u (\[N\] for the cart-pole); m per sample.
    pub control: Vec<f64>,
    /// The feedforward v applied; m per sample.
    pub feedforward: Vec<f64>,
    /// The demanded input before the input limit (equal to `control` without a limit); m per sample.
    pub demanded: Vec<f64>,
    /// The plant state, `state_dim` values per sample, row after row.
    pub states: Vec<f64>,
    /// Size of one state vector.
    pub state_dim: usize,
    /// m: the channels (inputs = tracked outputs) per sample; 1 for a single-input plant.
    pub channels: usize,
}

impl Default for PeriodRecord {
    fn default() -> Self {
        Self {
            start_time_s: 0.0,
            step_s: 0.0,
            output_error: Vec::new(),
            tracking_error: Vec::new(),
            excursion: Vec::new(),
            control: Vec::new(),
            feedforward: Vec::new(),
            demanded: Vec::new(),
            states: Vec::new(),
            state_dim: 0,
            channels: 1,
        }
    }
}

impl PeriodRecord {
    /// A record with room for `samples` samples of a `state_dim`-state single-input plant.
    pub fn with_capacity(samples: usize, state_dim: usize) -> Self {
        Self::with_channels(samples, state_dim, 1)
    }

    /// A record with room for `samples` samples of a `state_dim`-state plant with `channels` inputs and
    /// tracked outputs.
    pub fn with_channels(samples: usize, state_dim: usize, channels: usize) -> Self {
        let m = channels.max(1);
        Self {
            output_error: vec![0.0; samples * m],
            tracking_error: vec![0.0; samples * m],
            excursion: vec![0.0; samples],
            control: vec![0.0; samples * m],
            feedforward: vec![0.0; samples * m],
            demanded: vec![0.0; samples * m],
            states: vec![0.0; samples * state_dim],
            state_dim,
            channels: m,
            ..Self::default()
        }
    }

    /// Keeps the first `samples` samples (what a period that stopped early recorded).
    pub fn truncate(&mut self, samples: usize) {
        let m = self.channels;
        self.output_error.truncate(samples * m);
        self.tracking_error.truncate(samples * m);
        self.excursion.truncate(samples);
        self.control.truncate(samples * m);
        self.feedforward.truncate(samples * m);
        self.demanded.truncate(samples * m);
        self.states.truncate(samples * self.state_dim);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.excursion.len()
    }

    /// Whether the record is empty.
    pub fn is_empty(&self) -> bool {
        self.excursion.is_empty()
    }

    /// Channel `j` of a sample-major signal of this record (e.g. `record.channel(&record.tracking_error, 1)`).
    pub fn channel<'a>(&self, signal: &'a [f64], j: usize) -> impl Iterator<Item = f64> + 'a {
        let m = self.channels.max(1);
        signal.iter().skip(j).step_by(m).copied()
    }

    /// The state at sample `i`.
    pub fn state(&self, i: usize) -> &[f64] {
        &self.states[i * self.state_dim..(i + 1) * self.state_dim]
    }

    /// Time of sample `i` \[s\].
    pub fn time_s(&self, i: usize) -> f64 {
        self.start_time_s + i as f64 * self.step_s
    }
}

/// A process that repeats with period T and accepts one period of feedforward samples: the simulated
/// closed loop here, or a real rig behind the same trait (the learning loop only sees this).
pub trait RepetitiveProcess {
    /// Samples per period N = T / h.
    fn samples_per_period(&self) -> usize;
    /// Sample period h \[s\].
    fn step_s(&self) -> f64;
    /// Size of the recorded state.
    fn state_dim(&self) -> usize;
    /// m: the inputs (= tracked outputs) per sample; 1 (the default) for a single-input plant.
    fn channels(&self) -> usize {
        1
    }
    /// Applies `feedforward` (N samples) for one period, continuing from where the previous period ended,
    /// and fills `record`; when it stops early, `record` holds the samples up to the stop.
    ///
    /// # Errors
    /// [`Error::LeftDesignRegion`](crate::RunError::LeftDesignRegion) or [`Error::NonFiniteState`](crate::RunError::NonFiniteState) when the state leaves the design region;
    /// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) if a buffer has the wrong size.
    fn run_period(&mut self, feedforward: &[f64], record: &mut PeriodRecord) -> Result<()>;
}

/// Most integration steps per control period.
pub const MAX_SUBSTEPS: usize = 1000;

/// Integration settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationSettings {
    /// Control (sample) period h \[s\]: the controller samples the state and updates u every h.
    pub step_s: f64,
    /// Integration steps per control period (>= 1): the plant is integrated at `h / substeps` with u held
    /// over the whole period (zero-order hold). 1: one RK4 step per sample.
    pub substeps: usize,
    /// The run stops when |excursion| exceeds this (|theta| \[rad\] for the cart-pole).
    pub max_excursion: f64,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        Self { step_s: 1e-3, substeps: 1, max_excursion: 1.0 }
    }
}

/// Integration and run-length settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationSpec {
    /// Control (sample) period h \[s\].
    pub step_s: f64,
    /// Integration steps per control period (>= 1), u held over the period.
    pub substeps: usize,
    /// Iterations.
    pub iterations: usize,
    /// |theta| limit \[rad\] of the design region.
    pub max_angle_rad: f64,
    /// Stop when ||x_e||_T grows above this factor times the best so far (None: never).
    pub divergence_factor: Option<f64>,
    /// Stop, converged, once ||x_e||_T falls below this tolerance \[m\] (None: run every iteration).
    pub stop_below_m: Option<f64>,
}

/// One period of a sampled loop: the controller side on the plant side's measurements, the input held.
///
/// # Errors
/// The first error of either side; `record` then holds the samples before it.
#[inline]
pub(crate) fn run_sampled_period<C: SampledController, S: SampledPlant>(
    controller: &mut C,
    plant: &mut S,
    first_sample: u64,
    feedforward: &[f64],
    record: &mut PeriodRecord,
) -> Result<()> {
    let n = controller.samples_per_period();
    let dim = controller.state_dim();
    let m = controller.channels();
    if feedforward.len() != n * m {
        record.truncate(0);
        return Err(Error::Input(InputError::LengthMismatch {
            what: "feedforward",
            expected: n * m,
            got: feedforward.len(),
        }));
    }
    if record.len() != n || record.state_dim != dim || record.channels != m || record.states.len() != n * dim {
        *record = PeriodRecord::with_channels(n, dim, m);
    }
    let h = controller.step_s();
    record.start_time_s = first_sample as f64 * h;
    record.step_s = h;
    let mut out = Sample::new(m);
    let checked = controller.checks_inputs();
    for (i, v) in feedforward.chunks_exact(m).enumerate() {
        let sample = first_sample + i as u64;
        let result = controller.evaluate(sample, plant.measurement(), v, &mut out).and_then(|()| {
            if !checked {
                crate::sampled::check_inputs(sample as f64 * h, plant.measurement(), &out)?;
            }
            write_sample(record, i, &out, v, plant.measurement());
            plant.hold(sample, &out.control)
        });
        if let Err(e) = result {
            record.truncate(i);
            return Err(e);
        }
    }
    controller.check(first_sample + n as u64, plant.measurement())
}

/// Writes sample `i` of a period record (m channels: `v` and the sample's vectors have m values).
#[inline(always)]
pub(crate) fn write_sample(record: &mut PeriodRecord, i: usize, sample: &crate::sampled::Sample, v: &[f64], z: &[f64]) {
    let m = record.channels;
    if let (1, [e], [x], [u], [f], [d]) =
        (m, &sample.output_error[..], &sample.tracking_error[..], &sample.control[..], v, &sample.demanded[..])
    {
        // One channel: the same stores, without the slicing.
        record.output_error[i] = *e;
        record.tracking_error[i] = *x;
        record.excursion[i] = sample.excursion;
        record.control[i] = *u;
        record.feedforward[i] = *f;
        record.demanded[i] = *d;
        let n = record.state_dim;
        put(&mut record.states[i * n..(i + 1) * n], z);
        return;
    }
    let at = i * m..(i + 1) * m;
    put(&mut record.output_error[at.clone()], &sample.output_error);
    put(&mut record.tracking_error[at.clone()], &sample.tracking_error);
    record.excursion[i] = sample.excursion;
    put(&mut record.control[at.clone()], &sample.control);
    put(&mut record.feedforward[at.clone()], v);
    put(&mut record.demanded[at], &sample.demanded);
    let n = record.state_dim;
    put(&mut record.states[i * n..(i + 1) * n], z);
}

/// `to.copy_from_slice(from)` (equal lengths) as moves of a fixed-size array for up to 8 values: the slices
/// of one sample hold a few values, for which a `memcpy` call costs more than the copy.
#[inline]
fn put(to: &mut [f64], from: &[f64]) {
    fn fixed<const N: usize>(to: &mut [f64], from: &[f64]) -> bool {
        match (<&mut [f64; N]>::try_from(to), <&[f64; N]>::try_from(from)) {
            (Ok(to), Ok(from)) => {
                *to = *from;
                true
            }
            _ => false,
        }
    }
    let done = match to.len() {
        1 => fixed::<1>(to, from),
        2 => fixed::<2>(to, from),
        3 => fixed::<3>(to, from),
        4 => fixed::<4>(to, from),
        5 => fixed::<5>(to, from),
        6 => fixed::<6>(to, from),
        7 => fixed::<7>(to, from),
        8 => fixed::<8>(to, from),
        _ => false,
    };
    if !done {
        to.copy_from_slice(from);
    }
}

/// Checks a number of integration steps per control period.
pub(crate) fn check_substeps(substeps: usize) -> Result<()> {
    if !(1..=MAX_SUBSTEPS).contains(&substeps) {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "substeps",
            value: substeps as f64,
            requirement: "must be an integer in 1 ..= 1000",
        }));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::RunError;
    use crate::sampled::SampledPlant;

    /// A plant side that reports a cart position of 1e308 and records what it is held at.
    struct Huge {
        z: [f64; 4],
        held: Vec<f64>,
    }

    impl SampledPlant for Huge {
        fn state_dim(&self) -> usize {
            4
        }
        fn measurement(&self) -> &[f64] {
            &self.z
        }
        fn hold(&mut self, _sample: u64, u: &[f64]) -> Result<()> {
            self.held.extend_from_slice(u);
            Ok(())
        }
    }

    #[test]
    fn a_period_never_holds_a_non_finite_input() -> Result<()> {
        let e = crate::CartPoleExperiment::paper();
        let mut controller = e.sampled_controller()?;
        let n = controller.samples_per_period();
        let mut plant = Huge { z: [1e308, 0.0, 0.0, 0.0], held: Vec::new() };
        let mut record = PeriodRecord::with_channels(n, 4, 1);
        let err = run_sampled_period(&mut controller, &mut plant, 0, &vec![0.0; n], &mut record).unwrap_err();
        assert!(matches!(err, Error::Run(RunError::NonFiniteInput { input: 0, state: 0, .. })), "{err}");
        assert!(plant.held.is_empty() && record.is_empty(), "{:?}", plant.held);
        Ok(())
    }

    /// A controller side that does not check its inputs (the default of `checks_inputs`): u = NaN from
    /// sample 3 on.
    struct Careless;

    impl crate::sampled::SampledController for Careless {
        fn samples_per_period(&self) -> usize {
            10
        }
        fn step_s(&self) -> f64 {
            0.01
        }
        fn state_dim(&self) -> usize {
            4
        }
        fn evaluate(&mut self, sample: u64, _z: &[f64], v: &[f64], out: &mut crate::sampled::Sample) -> Result<()> {
            let u = if sample >= 3 { f64::NAN } else { v[0] };
            out.control[0] = u;
            out.demanded[0] = u;
            Ok(())
        }
    }

    #[test]
    fn the_period_driver_checks_the_inputs_of_a_controller_that_does_not() {
        use crate::sampled::SampledController;
        assert!(!Careless.checks_inputs());
        let mut plant = Huge { z: [0.0; 4], held: Vec::new() };
        let mut record = PeriodRecord::with_channels(10, 4, 1);
        let err = run_sampled_period(&mut Careless, &mut plant, 0, &[0.5; 10], &mut record).unwrap_err();
        assert!(matches!(err, Error::Run(RunError::NonFiniteInput { input: 0, .. })), "{err}");
        // Samples 0, 1, 2 were held and recorded, the NaN never.
        assert_eq!(plant.held, [0.5; 3]);
        assert_eq!(record.len(), 3);
    }
}
