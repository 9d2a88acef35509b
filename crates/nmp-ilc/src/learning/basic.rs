//! The reference laws: no learning, the classical ILC without inversion, the exact-model feedforward, and
//! an adapter that starts any law from a given feedforward.

use super::interface::{IterationData, LearningContext, LearningLaw, check_len};
use crate::error::{Error, Result};
use crate::error::{InputError, LawError};

/// `none`: no learning, `v^{k+1} = v^k` (with v^0 = 0: the state feedback (15) alone).
///
/// Convergence: nothing is learned; the loop settles to the steady-state oscillation (Theorem 1) of the
/// closed loop (16) under the fixed feedforward, whose tracking error is that of the feedback alone.
///
/// Config: `law = "none"`, no keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NoLearning;

impl LearningLaw for NoLearning {
    fn name(&self) -> &'static str {
        "none"
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        check_len("feedforward", context.samples.saturating_mul(context.channels), feedforward.len())?;
        feedforward.fill(0.0);
        Ok(())
    }

    fn update(&mut self, context: &LearningContext, _data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        check_len("feedforward", context.samples.saturating_mul(context.channels), feedforward.len())
    }
}

/// `naive`: the classical ILC without inversion, `v^{k+1}_i = v^k_i + G e_y^k_i` per sample, `G = k_l`
/// (single input) or `G = kappa D^-1` (m x m, kappa [1/s], D the decoupling matrix, [`NaiveLaw::square`]).
///
/// Convergence: per harmonic w_k of T the linearized mismatch phi = v - v_d (19b) contracts by
/// `|1 + k_l G(j w_k)|`, with `G(s) = b0 (s - q1) / ((s + rho)(s + q1))` the closed-loop map v -> e_y of
/// (16) (the non-minimum-phase zero q1 stays in it: no stable inversion). `G(0) = -b0 / rho < 0` while
/// `G(j w) ~ b0 / (j w)` at high frequency: the real part of G changes sign along the harmonics, so no
/// real `k_l` makes every harmonic contract. It diverges for every gain; this law is here to show that.
///
/// For m > 1 the same holds per harmonic for the eigenvalues of `I + kappa D^-1 G(j w)` (m x m).
///
/// Config: `law = "naive"`, key `learning_gain` (k_l, default -8, finite and non-zero) or `learning_rate`
/// (kappa [1/s], any m).
#[derive(Debug, Clone, PartialEq)]
pub struct NaiveLaw {
    gain: super::laws::GainMatrix,
}

impl NaiveLaw {
    /// The default gain, the paper's k_l = -8.
    pub const DEFAULT_GAIN: f64 = -8.0;

    /// The law with gain `k_l`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`learning_gain`) if the gain is not finite or is zero.
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::{NaiveLaw, LearningLaw, LearningContext, IterationData};
    /// let mut law = NaiveLaw::new(2.0)?;
    /// let ctx = LearningContext { step_s: 0.5, samples: 2, b0: 1.0, rho: 10.0, channels: 1 };
    /// let mut v = vec![1.0, 2.0];
    /// let data = IterationData { iteration: 0, output_error: &[0.5, -1.0], psi: &[9.0, 9.0], feedforward: &[1.0, 2.0], control: &[0.0, 0.0] };
    /// law.update(&ctx, &data, &mut v)?;
    /// assert_eq!(v, vec![2.0, 0.0]);
    /// assert!(NaiveLaw::new(0.0).unwrap_err().to_string().contains("learning_gain"));
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn new(learning_gain: f64) -> Result<Self> {
        Ok(Self {
            gain: super::laws::GainMatrix::scalar(super::laws::checked_gain(learning_gain, "must be non-zero")?),
        })
    }

    /// The law for a square plant, `G = kappa D^-1` (kappa the learning rate [1/s], D m x m).
    ///
    /// # Errors
    /// As [`crate::PaperLaw::square`].
    pub fn square(learning_rate: f64, decoupling: &nalgebra::DMatrix<f64>) -> Result<Self> {
        Ok(Self { gain: super::laws::GainMatrix::square(learning_rate, decoupling)? })
    }

    pub(super) fn from_gain(gain: super::laws::GainMatrix) -> Self {
        Self { gain }
    }

    /// k_l for m = 1; for m > 1 the (0, 0) entry of G.
    pub fn gain(&self) -> f64 {
        self.gain.values[0]
    }

    /// G (m x m).
    pub fn gain_matrix(&self) -> nalgebra::DMatrix<f64> {
        self.gain.matrix()
    }
}

impl LearningLaw for NaiveLaw {
    fn name(&self) -> &'static str {
        "naive"
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        self.gain.check(self.name(), context, "feedforward", feedforward.len())?;
        feedforward.fill(0.0);
        Ok(())
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        self.gain.check(self.name(), context, "feedforward", feedforward.len())?;
        self.gain.apply(feedforward, "output_error", data.output_error)
    }
}

/// `model-inverse`: no learning, `v^k = v_d` for every k, with v_d the exact periodic inverse (18) of the
/// nominal model ([`crate::ModelInverse`]), sampled for the zero-order hold.
///
/// Convergence: none is needed on the nominal plant, where it tracks from the first iteration (to the
/// O(h^2) of the held input); under model error, disturbance or friction it leaves the residual
/// `e_y = H_true[v_d,nominal - v_d,true]` that only learning removes (Devasia-Chen-Paden stable inversion).
///
/// Config: `law = "model-inverse"`, no keys.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelInverseLaw {
    feedforward: Vec<f64>,
}

impl ModelInverseLaw {
    /// The law applying `feedforward` (one period of samples) at every iteration.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`feedforward`) if it is empty or not finite.
    pub fn new(feedforward: Vec<f64>) -> Result<Self> {
        check_feedforward(&feedforward)?;
        Ok(Self { feedforward })
    }

    /// The feedforward it applies.
    pub fn feedforward(&self) -> &[f64] {
        &self.feedforward
    }
}

impl LearningLaw for ModelInverseLaw {
    fn name(&self) -> &'static str {
        "model-inverse"
    }

    fn initialize(&mut self, _context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        // Any number of channels: v_d holds the m inputs of every sample.
        check_len("model-inverse feedforward", feedforward.len(), self.feedforward.len())?;
        feedforward.copy_from_slice(&self.feedforward);
        Ok(())
    }

    fn update(&mut self, _context: &LearningContext, _data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        check_len("model-inverse feedforward", feedforward.len(), self.feedforward.len())?;
        feedforward.copy_from_slice(&self.feedforward);
        Ok(())
    }
}

/// Starts a law from a given v^0 instead of 0 (`initial_feedforward = "model-inverse"`: v^0 = v_d of the
/// nominal model); the updates are the wrapped law's.
///
/// The wrapped law is initialized first (so it can set up its state) and v^0 is then overwritten. Laws
/// that learn from differences between iterations (`harmonic-newton`) read the applied v^k from
/// [`IterationData::feedforward`], so they are unaffected by where v^0 came from.
#[derive(Debug, Clone, PartialEq)]
pub struct WithInitialFeedforward<L> {
    law: L,
    initial: Vec<f64>,
}

impl<L: LearningLaw> WithInitialFeedforward<L> {
    /// `law` started from `initial` (one period of samples).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`feedforward`) if `initial` is empty or not finite.
    pub fn new(law: L, initial: Vec<f64>) -> Result<Self> {
        check_feedforward(&initial)?;
        Ok(Self { law, initial })
    }

    /// The wrapped law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// v^0.
    pub fn initial(&self) -> &[f64] {
        &self.initial
    }
}

impl<L: LearningLaw> LearningLaw for WithInitialFeedforward<L> {
    fn name(&self) -> &'static str {
        self.law.name()
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        self.law.initialize(context, feedforward)?;
        check_len("initial feedforward", feedforward.len(), self.initial.len())?;
        feedforward.copy_from_slice(&self.initial);
        Ok(())
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        self.law.update(context, data, feedforward)
    }

    fn begin_update(
        &mut self,
        context: &LearningContext,
        data: &IterationData<'_>,
        feedforward: &mut [f64],
        probe_feedforward: &mut [f64],
    ) -> Result<super::interface::UpdateStep> {
        self.law.begin_update(context, data, feedforward, probe_feedforward)
    }

    fn continue_update(
        &mut self,
        context: &LearningContext,
        data: &IterationData<'_>,
        probe_error: &[f64],
        feedforward: &mut [f64],
        probe_feedforward: &mut [f64],
    ) -> Result<super::interface::UpdateStep> {
        self.law.continue_update(context, data, probe_error, feedforward, probe_feedforward)
    }

    fn resolved_keys(&self) -> Vec<(&'static str, f64)> {
        self.law.resolved_keys()
    }
}

fn check_feedforward(v: &[f64]) -> Result<()> {
    if v.is_empty() {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "feedforward",
            value: 0.0,
            requirement: "must not be empty",
        }));
    }
    if let Some(&bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "feedforward",
            value: bad,
            requirement: "must be finite",
        }));
    }
    Ok(())
}

/// Refuses a loop with m > 1 channels ([`Error::SingleChannelLaw`](crate::LawError::SingleChannelLaw)).
pub(super) fn single_channel(law: &'static str, context: &LearningContext) -> Result<()> {
    if context.channels == 1 {
        Ok(())
    } else {
        Err(Error::Law(LawError::SingleChannelLaw { law, channels: context.channels }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CTX: LearningContext = LearningContext { step_s: 0.5, samples: 3, b0: 1.0, rho: 10.0, channels: 1 };

    fn data<'a>(e: &'a [f64], v: &'a [f64]) -> IterationData<'a> {
        IterationData { iteration: 0, output_error: e, psi: e, feedforward: v, control: v }
    }

    #[test]
    fn no_learning_keeps_v() {
        let mut v = vec![7.0; 3];
        let mut law = NoLearning;
        law.initialize(&CTX, &mut v).unwrap();
        assert_eq!(v, vec![0.0; 3]);
        law.update(&CTX, &data(&[1.0, 2.0, 3.0], &[0.0; 3]), &mut v).unwrap();
        assert_eq!(v, vec![0.0; 3]);
    }

    #[test]
    fn model_inverse_law_applies_its_feedforward_always() {
        let mut law = ModelInverseLaw::new(vec![1.0, 2.0, 3.0]).unwrap();
        let mut v = vec![0.0; 3];
        law.initialize(&CTX, &mut v).unwrap();
        assert_eq!(v, vec![1.0, 2.0, 3.0]);
        v[0] = 9.0;
        law.update(&CTX, &data(&[1.0; 3], &[1.0; 3]), &mut v).unwrap();
        assert_eq!(v, vec![1.0, 2.0, 3.0]);
        let mut short = vec![0.0; 2];
        assert!(matches!(law.initialize(&CTX, &mut short), Err(Error::Input(InputError::LengthMismatch { .. }))));
        assert!(matches!(
            ModelInverseLaw::new(vec![f64::NAN]),
            Err(Error::Input(InputError::InvalidParameter { name: "feedforward", .. }))
        ));
        assert!(ModelInverseLaw::new(Vec::new()).is_err());
    }

    #[test]
    fn initial_feedforward_wraps_any_law() {
        let mut law = WithInitialFeedforward::new(NaiveLaw::new(1.0).unwrap(), vec![1.0, 1.0, 1.0]).unwrap();
        assert_eq!(law.name(), "naive");
        let mut v = vec![0.0; 3];
        law.initialize(&CTX, &mut v).unwrap();
        assert_eq!(v, vec![1.0; 3]);
        law.update(&CTX, &data(&[1.0, 0.0, -1.0], &[1.0; 3]), &mut v).unwrap();
        assert_eq!(v, vec![2.0, 1.0, 0.0]);
    }

    #[test]
    fn naive_gain_is_validated() {
        for bad in [0.0, f64::NAN, f64::INFINITY] {
            let e = NaiveLaw::new(bad).unwrap_err();
            assert!(matches!(e, Error::Input(InputError::InvalidParameter { name: "learning_gain", .. })), "{e}");
        }
    }
}
