//! Integration of the true plant under the sampled controller u = K x_hat + v (14), the input held
//! between samples (zero-order hold), as on a real rig. The plant may be integrated in several steps per
//! sample ([`SimulationSettings::substeps`]); exact Coulomb friction is integrated as a switched system by
//! the plant ([`Plant::advance`]).

use nalgebra::SVector;

use crate::design::StateFeedbackController;
use crate::error::{Error, Result, positive};
use crate::normal_form::NormalForm;
use crate::plant::{CoulombMode, Plant};
use crate::reference::PeriodicReference;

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
/// [`Error::InvalidParameter`] if h or T is not > 0, [`Error::StepsPerPeriodOutOfRange`] for fewer than 2 or more
/// than [`MAX_SAMPLES_PER_PERIOD`] steps, [`Error::PeriodNotMultipleOfStep`] if T / h is not a whole number.
pub fn samples_per_period(period_s: f64, step_s: f64) -> Result<usize> {
    positive("step_s", step_s)?;
    positive("period_s", period_s)?;
    let ratio = period_s / step_s;
    let n = ratio.round();
    if !(2.0..=MAX_SAMPLES_PER_PERIOD as f64).contains(&n) {
        return Err(Error::StepsPerPeriodOutOfRange {
            period_s,
            step_s,
            steps: ratio,
            min: 2,
            max: MAX_SAMPLES_PER_PERIOD,
        });
    }
    if (ratio - n).abs() > 1e-9 * ratio {
        return Err(Error::PeriodNotMultipleOfStep { period_s, step_s, ratio });
    }
    Ok(n as usize)
}

/// What one period of operation recorded, sample `i` at `t = start_time_s + i step_s` (before the step
/// over which `feedforward[i]` and `control[i]` are held).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PeriodRecord {
    /// Time of the first sample \[s\].
    pub start_time_s: f64,
    /// Sample period h \[s\].
    pub step_s: f64,
    /// e_y = y - y_d, the redefined-output error (4).
    pub output_error: Vec<f64>,
    /// x_e = x_c - x_cd, the tracking error of the physical output \[m\].
    pub tracking_error: Vec<f64>,
    /// The plant's monitored excursion (theta \[rad\] for the cart-pole).
    pub excursion: Vec<f64>,
    /// The control u \[N\].
    pub control: Vec<f64>,
    /// The feedforward v \[N\] applied.
    pub feedforward: Vec<f64>,
    /// The plant state, `state_dim` values per sample, row after row.
    pub states: Vec<f64>,
    /// Size of one state vector.
    pub state_dim: usize,
}

impl PeriodRecord {
    /// A record with room for `samples` samples of a `state_dim`-state plant.
    pub fn with_capacity(samples: usize, state_dim: usize) -> Self {
        Self {
            output_error: vec![0.0; samples],
            tracking_error: vec![0.0; samples],
            excursion: vec![0.0; samples],
            control: vec![0.0; samples],
            feedforward: vec![0.0; samples],
            states: vec![0.0; samples * state_dim],
            state_dim,
            ..Self::default()
        }
    }

    /// Keeps the first `samples` samples (what a period that stopped early recorded).
    pub fn truncate(&mut self, samples: usize) {
        self.output_error.truncate(samples);
        self.tracking_error.truncate(samples);
        self.excursion.truncate(samples);
        self.control.truncate(samples);
        self.feedforward.truncate(samples);
        self.states.truncate(samples * self.state_dim);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.output_error.len()
    }

    /// Whether the record is empty.
    pub fn is_empty(&self) -> bool {
        self.output_error.is_empty()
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
    /// Applies `feedforward` (N samples) for one period, continuing from where the previous period ended,
    /// and fills `record`; when it stops early, `record` holds the samples up to the stop.
    ///
    /// # Errors
    /// [`Error::LeftDesignRegion`] or [`Error::NonFiniteState`] when the state leaves the design region;
    /// [`Error::LengthMismatch`] if a buffer has the wrong size.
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

/// The true plant `P` under the controller designed on the nominal model `M`, tracking a periodic
/// reference; the plant runs without reset, its state carried from one period into the next.
#[derive(Debug, Clone)]
pub struct ClosedLoopSimulation<P, M, const N: usize> {
    plant: P,
    controller: StateFeedbackController<M, N>,
    step_s: f64,
    substeps: usize,
    max_excursion: f64,
    reference_position: Vec<f64>,
    reference_output: Vec<f64>,
    state: SVector<f64, N>,
    contact: CoulombMode,
    periods_done: u64,
}

impl<P: Plant<N>, M: NormalForm<N>, const N: usize> ClosedLoopSimulation<P, M, N> {
    /// Starts the plant at `initial_state` at t = 0 (reference phase 0).
    ///
    /// # Errors
    /// [`Error::PeriodNotMultipleOfStep`] if T is not a whole number of steps; [`Error::InvalidParameter`]
    /// for a bad step, number of substeps (1 ..= [`MAX_SUBSTEPS`]), limit or initial state.
    pub fn new(
        plant: P,
        controller: StateFeedbackController<M, N>,
        reference: &PeriodicReference,
        initial_state: SVector<f64, N>,
        settings: SimulationSettings,
    ) -> Result<Self> {
        let n = samples_per_period(reference.period_s(), settings.step_s)?;
        if !(1..=MAX_SUBSTEPS).contains(&settings.substeps) {
            return Err(Error::InvalidParameter {
                name: "substeps",
                value: settings.substeps as f64,
                requirement: "must be an integer in 1 ..= 1000",
            });
        }
        positive("max_angle_rad", settings.max_excursion)?;
        if let Some(&bad) = initial_state.iter().find(|v| !v.is_finite()) {
            return Err(Error::InvalidParameter { name: "initial_state", value: bad, requirement: "must be finite" });
        }
        let h = settings.step_s;
        let model = controller.model();
        let (mut reference_position, mut reference_output) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for i in 0..n {
            let r = reference.sample(i as f64 * h);
            reference_position.push(r.position);
            reference_output.push(model.desired_output(r.position, r.velocity));
        }
        Ok(Self {
            plant,
            controller,
            step_s: h,
            substeps: settings.substeps,
            max_excursion: settings.max_excursion,
            reference_position,
            reference_output,
            state: initial_state,
            contact: CoulombMode::Undecided,
            periods_done: 0,
        })
    }

    /// The current plant state.
    pub fn state(&self) -> &SVector<f64, N> {
        &self.state
    }

    /// Integration steps per control period.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// The mode of the plant's Coulomb contact at the current state ([`CoulombMode::Undecided`] before the
    /// first step, and for plants without one).
    pub fn contact_mode(&self) -> CoulombMode {
        self.contact
    }

    /// The controller.
    pub fn controller(&self) -> &StateFeedbackController<M, N> {
        &self.controller
    }

    /// The true plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The desired physical output x_cd at the samples of one period \[m\].
    pub fn reference_position(&self) -> &[f64] {
        &self.reference_position
    }

    /// The desired redefined output y_d (4b) at the samples of one period.
    pub fn reference_output(&self) -> &[f64] {
        &self.reference_output
    }

    fn check(&self, t_s: f64, z: &SVector<f64, N>) -> Result<()> {
        if !z.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFiniteState { t_s });
        }
        let ex = self.plant.excursion(z).abs();
        if ex > self.max_excursion {
            return Err(Error::LeftDesignRegion {
                t_s,
                quantity: self.plant.excursion_name().to_string(),
                value: ex,
                limit: self.max_excursion,
            });
        }
        Ok(())
    }
}

impl<P: Plant<N>, M: NormalForm<N>, const N: usize> RepetitiveProcess for ClosedLoopSimulation<P, M, N> {
    fn samples_per_period(&self) -> usize {
        self.reference_output.len()
    }

    fn step_s(&self) -> f64 {
        self.step_s
    }

    fn state_dim(&self) -> usize {
        N
    }

    fn run_period(&mut self, feedforward: &[f64], record: &mut PeriodRecord) -> Result<()> {
        let n = self.reference_output.len();
        if feedforward.len() != n {
            record.truncate(0);
            return Err(Error::LengthMismatch { what: "feedforward", expected: n, got: feedforward.len() });
        }
        if record.len() != n || record.state_dim != N || record.states.len() != n * N {
            *record = PeriodRecord::with_capacity(n, N);
        }
        let h = self.step_s;
        let first = self.periods_done * n as u64;
        record.start_time_s = first as f64 * h;
        record.step_s = h;
        let model = self.controller.model();
        let mut z = self.state;
        for (i, &v) in feedforward.iter().enumerate() {
            let t = (first + i as u64) as f64 * h;
            if let Err(e) = self.check(t, &z) {
                record.truncate(i);
                return Err(e);
            }
            let u = self.controller.control(&z, v);
            record.output_error[i] = model.output(&z) - self.reference_output[i];
            record.tracking_error[i] = self.plant.tracked_output(&z) - self.reference_position[i];
            record.excursion[i] = self.plant.excursion(&z);
            record.control[i] = u;
            record.feedforward[i] = v;
            record.states[i * N..(i + 1) * N].copy_from_slice(z.as_slice());
            // u is held over the whole control period; the plant is integrated in `substeps` steps.
            if self.substeps == 1 {
                z = self.plant.advance(t, &z, u, h, &mut self.contact);
            } else {
                let hs = h / self.substeps as f64;
                for s in 0..self.substeps {
                    z = self.plant.advance(t + s as f64 * hs, &z, u, hs, &mut self.contact);
                }
            }
            self.state = z;
        }
        self.periods_done += 1;
        self.check(self.periods_done as f64 * n as f64 * h, &z)
    }
}
