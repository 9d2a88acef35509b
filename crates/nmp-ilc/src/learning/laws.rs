//! The learning laws.

use super::{IterationData, LearningContext, LearningLaw};
use crate::error::{Error, Result, finite};

/// The paper's update (24): `v^{k+1} = v^k + k_l psi^k`.
///
/// Convergence: per harmonic w_k of T the linearized mismatch phi = v - v_d contracts by
/// `|1 + k_l H(j w_k)|`, `H(s) = b0 / (s + rho)` (23); with `k_l < 0` this is
/// `sqrt((w^2 + (rho + k_l b0)^2) / (w^2 + rho^2)) < 1` for `-2 rho / b0 < k_l < 0`, tending to 1 as w grows.
///
/// # Example
/// ```
/// use nmp_ilc::{PaperLaw, LearningLaw, LearningContext, IterationData};
/// let mut law = PaperLaw::new(-8.0)?;
/// let ctx = LearningContext { step_s: 0.5, samples: 2, b0: 1.0, rho: 10.0, channels: 1 };
/// let mut v = vec![1.0, 2.0];
/// let data = IterationData { iteration: 0, output_error: &[0.0, 0.0], psi: &[0.5, -0.25], feedforward: &[1.0, 2.0], control: &[0.0, 0.0] };
/// law.update(&ctx, &data, &mut v)?;
/// assert_eq!(v, vec![-3.0, 4.0]);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperLaw {
    gain: f64,
}

impl PaperLaw {
    /// The paper's gain, k_l = -8 (Section 4).
    pub const DEFAULT_GAIN: f64 = -8.0;

    /// The law with learning gain `k_l`. The paper uses -8; a positive gain diverges (the run reports it).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`learning_gain`) if the gain is not finite or is zero.
    pub fn new(learning_gain: f64) -> Result<Self> {
        Ok(Self { gain: checked_gain(learning_gain, "must be non-zero (negative to converge)")? })
    }

    /// k_l.
    pub fn gain(&self) -> f64 {
        self.gain
    }
}

impl LearningLaw for PaperLaw {
    fn name(&self) -> &'static str {
        "paper"
    }

    fn update(&mut self, _context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        add_scaled(feedforward, self.gain, "psi", data.psi)
    }
}

/// A finite, non-zero learning gain (`learning_gain`), shared by the gain laws.
pub(super) fn checked_gain(learning_gain: f64, requirement: &'static str) -> Result<f64> {
    finite("learning_gain", learning_gain)?;
    if learning_gain == 0.0 {
        return Err(Error::InvalidParameter { name: "learning_gain", value: learning_gain, requirement });
    }
    Ok(learning_gain)
}

/// `v += gain * signal`, sample by sample, after checking the lengths agree.
pub(super) fn add_scaled(feedforward: &mut [f64], gain: f64, what: &'static str, signal: &[f64]) -> Result<()> {
    super::basic::check_len(what, feedforward.len(), signal.len())?;
    for (v, &s) in feedforward.iter_mut().zip(signal) {
        *v += gain * s;
    }
    Ok(())
}
