//! The step API: [`LearningController`] drives the [`LearningCore`] sample by sample from measurements (a
//! rig's driver, a simulator, an external process), and the per-sample record it writes.

use super::{LearningCore, UpdateMode};
use crate::error::{Error, Result};
use crate::error::{InputError, PlantError};
use crate::inversion::StableInversion;
use crate::learning::executor::{LoopSettings, NoObserver, Observer, RunReport, StopReason};
use crate::learning::interface::{LearningContext, LearningLaw};
use crate::sampled::{SampledController, SampledPlant};
use crate::simulation::{PeriodRecord, write_sample};

/// The step API: the learning controller a caller feeds one measurement per control period, in its own loop
/// (a rig, a simulator). It owns the controller side ([`SampledController`]: the nominal design and the
/// reference) and a [`LearningCore`]; [`LearningController::step`] returns the input to hold until the next
/// sample and never allocates.
///
/// # Example
/// ```
/// use nmp_ilc::*;
/// let experiment = CartPoleExperiment::paper();
/// let mut controller = experiment.learning_controller(PaperLaw::new(-8.0)?)?;
/// let mut plant = experiment.simulated_plant()?; // or a rig
/// for sample in 0..2 * controller.samples_per_period() as u64 {
///     let u = controller.step(plant.measurement())?; // m inputs (one here)
///     plant.hold(sample, u)?;
/// }
/// assert_eq!(controller.iteration(), 0); // n_k = 2 wait periods before the first record
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
#[derive(Debug)]
pub struct LearningController<C, L, I> {
    controller: C,
    core: LearningCore<L, I>,
    sample: u64,
    phase: usize,
    state_dim: usize,
    /// What the controller side computed at the last successful step (its `control` is the last input).
    out: crate::sampled::Sample,
    /// What the controller side computes now, copied to `out` once checked (finite inputs).
    next: crate::sampled::Sample,
}

impl<C: SampledController, L: LearningLaw, I: StableInversion> LearningController<C, L, I> {
    /// The controller side `controller` with `law` on `inversion` (the nominal design's); `learning_map`
    /// is (b0, rho) of the nominal learning map (23). Synchronous updates; see
    /// [`LearningController::real_time`].
    ///
    /// # Errors
    /// As [`LearningCore::new`].
    pub fn new(controller: C, law: L, inversion: I, learning_map: (f64, f64), settings: LoopSettings) -> Result<Self> {
        let context = LearningContext {
            step_s: controller.step_s(),
            samples: controller.samples_per_period(),
            b0: learning_map.0,
            rho: learning_map.1,
            channels: controller.channels(),
        };
        let state_dim = controller.state_dim();
        let out = crate::sampled::Sample::new(context.channels);
        let next = out.clone();
        let core = LearningCore::new(law, inversion, context, settings, state_dim)?;
        Ok(Self { controller, core, sample: 0, phase: 0, state_dim, out, next })
    }

    /// The same controller with a DAC limit |u| <= `limit` (in the input's unit): the controller side
    /// wrapped in [`crate::rig::InputLimited`] (the applied input clamped, the demanded one recorded) and the
    /// anti-windup projection of v^{k+1} on ([`LearningCore::set_input_limit`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`input_limit`) unless the limit is positive and finite.
    pub fn with_input_limit(self, limit: f64) -> Result<LearningController<crate::rig::InputLimited<C>, L, I>> {
        let limits = vec![limit; self.core.context.channels];
        self.with_input_limits(&limits)
    }

    /// As [`LearningController::with_input_limit`] with one limit per input, |u_j| <= `limits[j]`.
    ///
    /// # Errors
    /// As [`LearningCore::set_input_limits`].
    pub fn with_input_limits(self, limits: &[f64]) -> Result<LearningController<crate::rig::InputLimited<C>, L, I>> {
        let Self { controller, mut core, sample, phase, state_dim, out, next } = self;
        core.set_input_limits(Some(limits))?;
        let controller = crate::rig::InputLimited::with_limits(controller, limits)?;
        Ok(LearningController { controller, core, sample, phase, state_dim, out, next })
    }

    /// Sets the anti-windup projection's input limit only ([`LearningCore::set_input_limit`]), for a
    /// controller side that already limits its input (e.g. a boxed [`crate::rig::InputLimited`]).
    ///
    /// # Errors
    /// As [`LearningCore::set_input_limit`].
    pub fn set_input_limit(&mut self, limit: Option<f64>) -> Result<()> {
        self.core.set_input_limit(limit)
    }

    /// One limit per input ([`LearningCore::set_input_limits`]).
    ///
    /// # Errors
    /// As [`LearningCore::set_input_limits`].
    pub fn set_input_limits(&mut self, limits: Option<&[f64]>) -> Result<()> {
        self.core.set_input_limits(limits)
    }

    /// Control period h \[s\].
    pub fn control_period_s(&self) -> f64 {
        self.core.context.step_s
    }

    /// Samples per period N.
    pub fn samples_per_period(&self) -> usize {
        self.core.context.samples
    }

    /// Size of the measurement.
    pub fn state_dim(&self) -> usize {
        self.state_dim
    }

    /// m: the inputs [`LearningController::step`] returns (1 for a single-input plant).
    pub fn channels(&self) -> usize {
        self.core.context.channels
    }

    /// Completed learning iterations.
    pub fn iteration(&self) -> usize {
        self.core.iterations_done()
    }

    /// Samples stepped so far.
    pub fn samples_done(&self) -> u64 {
        self.sample
    }

    /// The update mode.
    pub fn mode(&self) -> UpdateMode {
        self.core.mode
    }

    /// The controller side.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The learning core (report, stop reason, feedforward).
    pub fn core(&self) -> &LearningCore<L, I> {
        &self.core
    }

    /// Asks learning to stop at the next iteration boundary; the controller goes on applying v.
    pub fn request_stop(&mut self) {
        self.core.request_stop();
    }

    /// Whether learning goes on.
    pub fn is_learning(&self) -> bool {
        self.core.is_learning()
    }

    /// Why learning stopped, once it has.
    pub fn stop_reason(&self) -> Option<&StopReason> {
        self.core.stop_reason()
    }

    /// The inputs computed by the last successful step (m values; zero before the first).
    pub fn last_control(&self) -> &[f64] {
        &self.out.control
    }

    /// One control period: `measurement` is the state now; returns the inputs to hold until the next call
    /// (m values, one for a single-input plant).
    ///
    /// # Errors
    /// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) for a measurement of the wrong length (nothing changes); the controller
    /// side's errors (left the design region), which also stop learning; [`Error::NonFiniteInput`](crate::RunError::NonFiniteInput) when the
    /// computed input is not finite (a measurement too large for the controller): it is not returned, learning
    /// stops ([`StopReason::LeftDesignRegion`]) and [`LearningController::last_control`] keeps the last
    /// finite input.
    pub fn step(&mut self, measurement: &[f64]) -> Result<&[f64]> {
        self.step_observed(measurement, &mut NoObserver)
    }

    /// As [`LearningController::step`], with an observer of periods and iterations.
    ///
    /// # Errors
    /// As [`LearningController::step`].
    pub fn step_observed(&mut self, measurement: &[f64], observer: &mut dyn Observer) -> Result<&[f64]> {
        if measurement.len() != self.state_dim {
            return Err(Error::Input(InputError::LengthMismatch {
                what: "measurement",
                expected: self.state_dim,
                got: measurement.len(),
            }));
        }
        self.core.poll(observer);
        let i = self.phase;
        let m = self.core.context.channels;
        let learning = self.core.is_learning();
        let v = &self.core.period_feedforward()[i * m..(i + 1) * m];
        let t_s = self.sample as f64 * self.core.context.step_s;
        let evaluated = self.controller.evaluate(self.sample, measurement, v, &mut self.next);
        // A non-finite input (a measurement too large for u = K z + v) is never handed out: it stops learning
        // as a departure from the design region, and `out` keeps the last finite input.
        match evaluated.and_then(|()| crate::sampled::check_inputs(t_s, measurement, &self.next)) {
            Ok(()) => copy_sample(&mut self.out, &self.next),
            Err(error) => {
                if learning {
                    self.core.record.truncate(i);
                    self.core.process_failed(error.clone(), observer);
                }
                return Err(error);
            }
        };
        if learning {
            let step_s = self.core.context.step_s;
            let (feedforward, record) = self.core.period_buffers();
            if i == 0 {
                record.step_s = step_s;
                record.start_time_s = self.sample as f64 * record.step_s;
            }
            write_sample(record, i, &self.out, &feedforward[i * m..(i + 1) * m], measurement);
        }
        self.sample += 1;
        self.phase += 1;
        if self.phase == self.core.context.samples {
            self.phase = 0;
            if learning {
                self.core.end_of_period(observer);
            }
        }
        Ok(&self.out.control)
    }

    /// The plant side failed before the next measurement (e.g. an external plant): stops learning with
    /// [`StopReason::PlantFailed`] or [`StopReason::LeftDesignRegion`].
    pub fn plant_failed(&mut self, error: Error, observer: &mut dyn Observer) {
        if self.core.is_learning() {
            let i = self.phase;
            self.core.record.truncate(i);
            self.core.process_failed(error, observer);
        }
    }

    /// Ends learning, joins a worker, and returns the report.
    pub fn finish(&mut self, observer: &mut dyn Observer) -> RunReport {
        self.core.finish(observer)
    }

    /// Drives this controller against `plant` (a simulation, a rig driver, an external process) until
    /// learning stops: measurement, step, hold, sample after sample; returns the report.
    pub fn run_against<S: SampledPlant + ?Sized>(&mut self, plant: &mut S, observer: &mut dyn Observer) -> RunReport {
        while self.core.is_learning() {
            match self.step_observed(plant.measurement(), observer) {
                Ok(_) => {}
                Err(error) => {
                    // Left the design region (learning has stopped), or a plant of the wrong size.
                    let error = match error {
                        Error::Input(InputError::LengthMismatch { expected, got, .. }) => {
                            Error::Plant(PlantError::PlantFailed {
                                sample: self.sample,
                                message: format!(
                                    "the plant's measurement has {got} values, the model's state {expected}"
                                ),
                            })
                        }
                        other => other,
                    };
                    self.plant_failed(error, observer);
                    break;
                }
            };
            if let Err(error) = plant.hold(self.sample - 1, &self.out.control) {
                self.plant_failed(error, observer);
            }
        }
        self.finish(observer)
    }
}

impl<C: SampledController, L: LearningLaw + Send + 'static, I: StableInversion + Send + 'static>
    LearningController<C, L, I>
{
    /// The same controller with the update on a worker thread (real-time mode): every step is bounded.
    ///
    /// # Errors
    /// As [`LearningCore::into_real_time`] (n_k = 0 is refused).
    pub fn real_time(self) -> Result<Self> {
        let Self { controller, core, sample, phase, state_dim, out, next } = self;
        Ok(Self { controller, core: core.into_real_time()?, sample, phase, state_dim, out, next })
    }
}

/// The anti-windup projection of [`LearningCore::set_input_limit`]: `next(t)` onto
/// `[-L - u_fb(t), L - u_fb(t)]`, `u_fb = demanded - feedforward` of `record` (samples it did not record,
/// after a period that stopped early, are left alone).
pub(crate) fn project_feasible(next: &mut [f64], record: &PeriodRecord, limits: &[f64]) {
    let m = limits.len().max(1);
    for (idx, ((v, &d), &f)) in next.iter_mut().zip(&record.demanded).zip(&record.feedforward).enumerate() {
        let limit = limits[idx % m];
        let feedback = d - f;
        let (low, high) = (-limit - feedback, limit - feedback);
        if low <= high && v.is_finite() {
            *v = v.clamp(low, high);
        }
    }
}

/// Copies `from` into `to` without allocating (same channels).
fn copy_sample(to: &mut crate::sampled::Sample, from: &crate::sampled::Sample) {
    if to.channels() != from.channels() {
        to.resize(from.channels());
    }
    to.control.copy_from_slice(&from.control);
    to.demanded.copy_from_slice(&from.demanded);
    to.output_error.copy_from_slice(&from.output_error);
    to.tracking_error.copy_from_slice(&from.tracking_error);
    to.excursion = from.excursion;
}
