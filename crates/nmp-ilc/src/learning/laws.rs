//! The learning laws.

use crate::error::{DesignError, InputError, LawError};
use nalgebra::DMatrix;

use super::interface::{IterationData, LearningContext, LearningLaw};
use crate::error::{Error, Result, finite};

/// The paper's update (24), per sample: `v^{k+1}_i = v^k_i + G psi^k_i`, with `G = k_l` for a single-input
/// plant and `G = kappa D^-1` (m x m) for a square plant with m inputs, D the decoupling matrix.
///
/// Convergence: the nominal learning map phi -> psi is `H(s) = (sI + rho)^-1 D` (m = 1: `b0 / (s + rho)`,
/// (23)), so with `G = kappa D^-1` every harmonic w_k of T of every channel of the linearized mismatch
/// phi = v - v_d contracts by `|1 + kappa / (j w_k + rho)| = sqrt((w^2 + (rho + kappa)^2) / (w^2 + rho^2))`,
/// `< 1` for `-2 rho < kappa < 0` (kappa, the learning rate, in 1/s), tending to 1 as w grows. For m = 1,
/// `k_l = kappa / b0`: `-2 rho / b0 < k_l < 0`.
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
/// // Two channels, D = [[0, 0.1], [1, 0]], kappa = -5 1/s: G = kappa D^-1 = [[0, -5], [-50, 0]].
/// let d = nalgebra::DMatrix::from_row_slice(2, 2, &[0.0, 0.1, 1.0, 0.0]);
/// let mut law = PaperLaw::square(-5.0, &d)?;
/// let ctx = LearningContext { channels: 2, samples: 1, ..ctx };
/// let mut v = vec![0.0, 0.0];
/// let data = IterationData { iteration: 0, output_error: &[0.0; 2], psi: &[1.0, 0.1], feedforward: &[0.0; 2], control: &[0.0; 2] };
/// law.update(&ctx, &data, &mut v)?;
/// assert!((v[0] + 0.5).abs() < 1e-12 && (v[1] + 50.0).abs() < 1e-12);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PaperLaw {
    gain: GainMatrix,
}

impl PaperLaw {
    /// The paper's gain, k_l = -8 (Section 4).
    pub const DEFAULT_GAIN: f64 = -8.0;

    /// The single-input law with learning gain `k_l` (unit of v / unit of psi). The paper uses -8; a positive
    /// gain diverges (the run reports it).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`learning_gain`) if the gain is not finite or is zero.
    pub fn new(learning_gain: f64) -> Result<Self> {
        Ok(Self { gain: GainMatrix::scalar(checked_gain(learning_gain, "must be non-zero (negative to converge)")?) })
    }

    /// The law for a square plant with m = `decoupling.nrows()` inputs: `G = kappa D^-1`, kappa the learning
    /// rate \[1/s\] (in `(-2 rho, 0)` to converge), D the m x m decoupling matrix. m = 1 with `D = [b0]` is
    /// [`PaperLaw::new`] with `k_l = kappa / b0`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`learning_rate`) if kappa is not finite or is zero;
    /// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) if D is not square or empty, [`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) for a non-finite
    /// entry, [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) if D is singular.
    pub fn square(learning_rate: f64, decoupling: &DMatrix<f64>) -> Result<Self> {
        Ok(Self { gain: GainMatrix::square(learning_rate, decoupling)? })
    }

    pub(super) fn from_gain(gain: GainMatrix) -> Self {
        Self { gain }
    }

    /// k_l for m = 1; for m > 1 the (0, 0) entry of G (see [`PaperLaw::gain_matrix`]).
    pub fn gain(&self) -> f64 {
        self.gain.values[0]
    }

    /// G (m x m): `[k_l]`, or `kappa D^-1`.
    pub fn gain_matrix(&self) -> DMatrix<f64> {
        self.gain.matrix()
    }

    /// m, the channels it was built for.
    pub fn channels(&self) -> usize {
        self.gain.channels
    }
}

impl LearningLaw for PaperLaw {
    fn name(&self) -> &'static str {
        "paper"
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        self.gain.check(self.name(), context, "feedforward", feedforward.len())?;
        feedforward.fill(0.0);
        Ok(())
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        self.gain.check(self.name(), context, "feedforward", feedforward.len())?;
        self.gain.apply(feedforward, "psi", data.psi)
    }
}

/// A per-sample gain `G` (m x m, row-major) of the gain laws (`paper`, `naive`).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct GainMatrix {
    pub(super) channels: usize,
    pub(super) values: Vec<f64>,
}

impl GainMatrix {
    pub(super) fn scalar(gain: f64) -> Self {
        Self { channels: 1, values: vec![gain] }
    }

    /// `kappa D^-1`.
    pub(super) fn square(learning_rate: f64, decoupling: &DMatrix<f64>) -> Result<Self> {
        let kappa = checked_rate(learning_rate)?;
        let inverse = decoupling_inverse(decoupling)?;
        let m = inverse.nrows();
        let values = (0..m * m).map(|x| kappa * inverse[(x / m, x % m)]).collect();
        Ok(Self { channels: m, values })
    }

    pub(super) fn matrix(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.channels, self.channels, &self.values)
    }

    /// The loop has this gain's m, and `len` is N m.
    pub(super) fn check(
        &self,
        law: &'static str,
        context: &LearningContext,
        what: &'static str,
        len: usize,
    ) -> Result<()> {
        if context.channels != self.channels {
            return Err(Error::Law(LawError::ChannelMismatch {
                law,
                law_channels: self.channels,
                channels: context.channels,
            }));
        }
        super::interface::check_len(what, context.samples.saturating_mul(self.channels), len)
    }

    /// `v_i += G s_i` per sample (m = 1: `v += g s`), after checking the lengths agree.
    pub(super) fn apply(&self, feedforward: &mut [f64], what: &'static str, signal: &[f64]) -> Result<()> {
        super::interface::check_len(what, feedforward.len(), signal.len())?;
        let m = self.channels;
        if m == 1 {
            let gain = self.values[0];
            for (v, &s) in feedforward.iter_mut().zip(signal) {
                *v += gain * s;
            }
            return Ok(());
        }
        for (v, s) in feedforward.chunks_exact_mut(m).zip(signal.chunks_exact(m)) {
            for (r, vr) in v.iter_mut().enumerate() {
                let row = &self.values[r * m..(r + 1) * m];
                *vr += row.iter().zip(s).map(|(g, x)| g * x).sum::<f64>();
            }
        }
        Ok(())
    }
}

/// `D^-1` of a square, finite, non-singular D.
pub(crate) fn decoupling_inverse(decoupling: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let (rows, cols) = decoupling.shape();
    if rows != cols || rows == 0 {
        let m = rows.max(1);
        return Err(Error::Input(InputError::DimensionMismatch {
            what: "D",
            rows,
            cols,
            expected_rows: m,
            expected_cols: m,
        }));
    }
    for r in 0..rows {
        for c in 0..cols {
            let value = decoupling[(r, c)];
            if !value.is_finite() {
                return Err(Error::Input(InputError::NonFiniteEntry { what: "D", row: r, col: c, value }));
            }
        }
    }
    let singular = Error::Design(DesignError::SingularMatrix { what: "the decoupling matrix D" });
    let scale = decoupling.amax();
    if scale == 0.0 {
        return Err(singular);
    }
    let inverse = decoupling.clone().try_inverse().ok_or(singular.clone())?;
    // A numerically singular D: an inverse that does not reproduce I.
    let residual = (&inverse * decoupling - DMatrix::identity(rows, rows)).amax();
    if !inverse.iter().all(|x| x.is_finite()) || residual > 1e-8 {
        return Err(singular);
    }
    Ok(inverse)
}

/// A finite, non-zero learning gain (`learning_gain`), shared by the gain laws.
pub(super) fn checked_gain(learning_gain: f64, requirement: &'static str) -> Result<f64> {
    finite("learning_gain", learning_gain)?;
    if learning_gain == 0.0 {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "learning_gain",
            value: learning_gain,
            requirement,
        }));
    }
    Ok(learning_gain)
}

/// A finite, non-zero learning rate kappa \[1/s\] (`learning_rate`).
pub(super) fn checked_rate(learning_rate: f64) -> Result<f64> {
    if learning_rate.is_finite() && learning_rate != 0.0 {
        Ok(learning_rate)
    } else {
        Err(Error::Input(InputError::InvalidParameter {
            name: "learning_rate",
            value: learning_rate,
            requirement: "must be finite and non-zero (in (-2 rho, 0) to converge)",
        }))
    }
}
