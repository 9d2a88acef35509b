//! The two sides of a sampled loop, as a rig sees them.
//!
//! - [`SampledController`]: the controller side, evaluated on one measurement per control period: the
//!   feedback `u = K z + v` of the nominal design, the redefined-output error e_y (4) against the reference,
//!   the tracking error and the design-region check. It knows nothing of the true plant.
//! - [`SampledPlant`]: the plant side: a measurement now, and the input held for one control period
//!   (zero-order hold). A simulation ([`crate::system::SimulatedSmoothPlant`]), a rig
//!   behind a driver, or an external process.
//!
//! The learning controller ([`crate::LearningController`]) owns a controller side and is fed
//! measurements; [`crate::LearningLoop::run`] drives it against a plant side.

use crate::error::RunError;
use crate::error::{Error, Result};

/// What the controller side computed at one sample: m values per channel (m = 1 for a single-input plant),
/// channel j of a square plant being input j and tracked output j.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sample {
    /// The inputs u to hold until the next sample (in the inputs' units; \[N\] for the cart-pole): the
    /// demanded inputs, limited to the input limit if there is one ([`crate::rig::InputLimited`]).
    pub control: Vec<f64>,
    /// The demanded inputs before any input limit (equal to `control` without a limit).
    pub demanded: Vec<f64>,
    /// e_y = y - y_d, the redefined-output errors (4).
    pub output_error: Vec<f64>,
    /// x_e = p - p_d, the tracking errors of the physical outputs (\[m\] for the cart-pole).
    pub tracking_error: Vec<f64>,
    /// The monitored excursion (theta \[rad\] for the cart-pole).
    pub excursion: f64,
}

impl Sample {
    /// A sample of `channels` channels, all zero.
    pub fn new(channels: usize) -> Self {
        Self {
            control: vec![0.0; channels],
            demanded: vec![0.0; channels],
            output_error: vec![0.0; channels],
            tracking_error: vec![0.0; channels],
            excursion: 0.0,
        }
    }

    /// The number of channels m.
    pub fn channels(&self) -> usize {
        self.control.len()
    }

    /// Sizes the sample for `channels` channels (allocates only when it grows).
    #[inline]
    pub fn resize(&mut self, channels: usize) {
        let sized = |v: &Vec<f64>| v.len() == channels;
        if sized(&self.control) && sized(&self.demanded) && sized(&self.output_error) && sized(&self.tracking_error) {
            return;
        }
        self.resize_all(channels);
    }

    #[cold]
    fn resize_all(&mut self, channels: usize) {
        for v in [&mut self.control, &mut self.demanded, &mut self.output_error, &mut self.tracking_error] {
            v.resize(channels, 0.0);
        }
    }
}

/// The controller side of a sampled loop: the nominal design and the reference, evaluated on the measured
/// state once per control period.
pub trait SampledController {
    /// Samples per period N = T / h.
    fn samples_per_period(&self) -> usize;
    /// Control (sample) period h \[s\].
    fn step_s(&self) -> f64;
    /// Size of the measured state.
    fn state_dim(&self) -> usize;
    /// m: the inputs (= tracked outputs); 1 (the default) for a single-input plant.
    fn channels(&self) -> usize {
        1
    }
    /// The sample `sample` (counted from t = 0; its phase in the period is `sample % N`) of the measured
    /// state `z` with the feedforward `v` (m values), written into `out` (sized for m channels).
    ///
    /// # Errors
    /// [`Error::LeftDesignRegion`](crate::RunError::LeftDesignRegion) or [`Error::NonFiniteState`](crate::RunError::NonFiniteState) when the measurement is outside the design
    /// region; the model's errors (a singular mass matrix, the input gain of y lost).
    fn evaluate(&mut self, sample: u64, z: &[f64], v: &[f64], out: &mut Sample) -> Result<()>;
    /// The design-region check alone (what [`SampledController::evaluate`] checks first); a period-level
    /// driver calls it on the state that ends a period.
    ///
    /// # Errors
    /// As [`SampledController::evaluate`].
    fn check(&mut self, _sample: u64, _z: &[f64]) -> Result<()> {
        Ok(())
    }
    /// Whether [`SampledController::evaluate`] itself refuses a sample whose control or demanded input is
    /// not finite ([`Error::NonFiniteInput`](crate::RunError::NonFiniteInput)); a period-level driver then
    /// does not check it again. `false` (the default): the driver checks.
    fn checks_inputs(&self) -> bool {
        false
    }
}

/// The plant side of a sampled loop: one measurement per control period, the input held in between.
pub trait SampledPlant {
    /// Size of the measured state.
    fn state_dim(&self) -> usize;
    /// The measurement at the current sample.
    fn measurement(&self) -> &[f64];
    /// Holds the inputs `u` (m values) for one control period from sample `sample` (t = sample h);
    /// afterwards [`SampledPlant::measurement`] is the next sample's.
    ///
    /// # Errors
    /// The plant's errors (a singular mass matrix, a non-finite state, an external plant that failed).
    fn hold(&mut self, sample: u64, u: &[f64]) -> Result<()>;
}

/// A controller behind a pointer (`&mut C`, `Box<C>`) is the controller.
macro_rules! pointer_controller {
    ($($pointer:ty),*) => {$(
        impl<C: SampledController + ?Sized> SampledController for $pointer {
            fn samples_per_period(&self) -> usize {
                (**self).samples_per_period()
            }
            fn step_s(&self) -> f64 {
                (**self).step_s()
            }
            fn state_dim(&self) -> usize {
                (**self).state_dim()
            }
            fn channels(&self) -> usize {
                (**self).channels()
            }
            fn evaluate(&mut self, sample: u64, z: &[f64], v: &[f64], out: &mut Sample) -> Result<()> {
                (**self).evaluate(sample, z, v, out)
            }
            fn check(&mut self, sample: u64, z: &[f64]) -> Result<()> {
                (**self).check(sample, z)
            }
            fn checks_inputs(&self) -> bool {
                (**self).checks_inputs()
            }
        }
    )*};
}

pointer_controller!(&mut C, Box<C>);

impl<P: SampledPlant + ?Sized> SampledPlant for &mut P {
    fn state_dim(&self) -> usize {
        (**self).state_dim()
    }
    fn measurement(&self) -> &[f64] {
        (**self).measurement()
    }
    fn hold(&mut self, sample: u64, u: &[f64]) -> Result<()> {
        (**self).hold(sample, u)
    }
}

impl<P: SampledPlant + ?Sized> SampledPlant for Box<P> {
    fn state_dim(&self) -> usize {
        (**self).state_dim()
    }
    fn measurement(&self) -> &[f64] {
        (**self).measurement()
    }
    fn hold(&mut self, sample: u64, u: &[f64]) -> Result<()> {
        (**self).hold(sample, u)
    }
}

/// Checks a measurement: finite, and the excursion within its limit.
#[inline]
pub(crate) fn check_region(t_s: f64, z: &[f64], excursion: f64, limit: f64, quantity: &str) -> Result<()> {
    // Every `0 v` is +-0 for a finite v and NaN otherwise (0 inf, 0 NaN): their sum is 0 exactly when every
    // value is finite, one test without a branch per value. A NaN excursion (the expression not defined
    // there) leaves the region too.
    let finite = z.iter().fold(0.0, |sum, &v| sum + 0.0 * v) == 0.0;
    if finite && !excursion.is_nan() && excursion.abs() <= limit {
        return Ok(());
    }
    Err(region_error(t_s, z, excursion, limit, quantity))
}

/// The error of [`check_region`] (out of line: the check itself is on every sample's path).
#[cold]
#[inline(never)]
fn region_error(t_s: f64, z: &[f64], excursion: f64, limit: f64, quantity: &str) -> Error {
    if !z.iter().all(|v| v.is_finite()) {
        return Error::Run(RunError::NonFiniteState { t_s });
    }
    Error::Run(RunError::LeftDesignRegion { t_s, quantity: quantity.to_string(), value: excursion.abs(), limit })
}

/// Checks the inputs computed from the measurement `z` are finite (a huge but finite measurement can overflow
/// u = K z + v): the demanded inputs and the applied ones.
///
/// # Errors
/// [`Error::NonFiniteInput`](crate::RunError::NonFiniteInput) naming the first non-finite input and the largest entry of `z`.
#[inline]
pub(crate) fn check_inputs(t_s: f64, z: &[f64], out: &Sample) -> Result<()> {
    if let ([u], [d]) = (&out.control[..], &out.demanded[..]) {
        // One channel: the same test, without the loop.
        return if u.is_finite() && d.is_finite() { Ok(()) } else { Err(input_error(t_s, z, out)) };
    }
    if out.control.iter().zip(&out.demanded).all(|(u, d)| u.is_finite() && d.is_finite()) {
        return Ok(());
    }
    Err(input_error(t_s, z, out))
}

/// The error of [`check_inputs`] (out of line), for a sample with a non-finite input.
#[cold]
#[inline(never)]
fn input_error(t_s: f64, z: &[f64], out: &Sample) -> Error {
    let input = out.control.iter().zip(&out.demanded).position(|(u, d)| !(u.is_finite() && d.is_finite()));
    let input = input.unwrap_or(0);
    let value = if out.demanded[input].is_finite() { out.control[input] } else { out.demanded[input] };
    let (state, state_value) = z.iter().enumerate().fold((0, 0.0_f64), |(i, a), (j, &x)| {
        if x.abs() > a.abs() || (x.is_nan() && !a.is_nan()) { (j, x) } else { (i, a) }
    });
    Error::Run(RunError::NonFiniteInput { t_s, input, value, state, state_value })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_excursion_leaves_the_design_region() {
        let err = check_region(0.25, &[0.0; 4], f64::NAN, 0.3, "sqrt(theta)").unwrap_err();
        assert!(matches!(err, Error::Run(RunError::LeftDesignRegion { .. })), "{err}");
        let text = err.to_string();
        assert!(text.contains("t = 0.250 s") && text.contains("sqrt(theta) is not finite"), "{text}");
        assert!(check_region(0.25, &[0.0; 4], f64::INFINITY, 0.3, "x").is_err());
        assert!(check_region(0.25, &[0.0; 4], 0.3, 0.3, "x").is_ok());
    }
}
