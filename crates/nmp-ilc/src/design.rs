//! State feedback K (15) and the closed-loop matrix A_c (16b), for any normal form with the block structure
//! (8a): one unstable internal mode eta_1 coupled only to the output.

use crate::error::{DesignError, InputError};
use nalgebra::{SMatrix, SVector};
use num_complex::Complex64;

use crate::error::{Error, Result, in_range, positive};
use crate::inversion::PeriodicStableInversion;
use crate::normal_form::NormalFormLinearization;

// The admissible range of the design rates, defined with the general design (documented here too).
#[doc(inline)]
pub use crate::linear::RATE_RANGE;

/// The state-feedback design of (15) and its closed loop (16b).
///
/// With `q_rho = rho + q1`, `s1_bar = -2 q1 q_rho / p1`, `p1_bar = p1 / q_rho`, `a0_bar = s1_bar p1_bar - rho`:
/// `k = (a0_bar - a0)/b0`, `k1 = (s1_bar - s1)/b0`, `K2 = -S2/b0`. The closed loop
/// `A_c = A + B(0) K = [[a0_bar, s1_bar, 0], [p1, q1, 0], [P2, 0, Q2]]` has eigenvalues
/// `{-rho, -q1} ∪ eig(Q2)`; for the cart-pole `{-rho, -q1, -q1, -c0}` (17 is the case rho = c0).
///
/// # Example
/// ```
/// use nmp_ilc::{CartPoleNormalForm, CartPoleParameters, NormalForm, StateFeedback};
/// let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0)?;
/// let design = StateFeedback::new(&nf.linearization(), 10.0)?;
/// let mut eig: Vec<f64> = design.closed_loop().complex_eigenvalues().iter().map(|l| l.re).collect();
/// eig.sort_by(f64::total_cmp);
/// let q1 = CartPoleParameters::PAPER.q1();
/// for (got, want) in eig.iter().zip([-10.0, -10.0, -q1, -q1]) {
///     assert!((got - want).abs() < 1e-5);
/// }
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateFeedback<const N: usize> {
    gain: SVector<f64, N>,
    closed_loop: SMatrix<f64, N, N>,
    rho: f64,
    b0: f64,
    q1: f64,
    s1_bar: f64,
    p1_bar: f64,
    a0_bar: f64,
}

impl<const N: usize> StateFeedback<N> {
    /// Designs K (15) for the linearization `lin` and the closed-loop pole `rho` [1/s] of the learning map.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) if rho is outside [`RATE_RANGE`]; [`Error::NotNonMinimumPhase`](crate::DesignError::NotNonMinimumPhase) if q1 <= 0;
    /// [`Error::UnobservableUnstableMode`](crate::DesignError::UnobservableUnstableMode) if p1 = 0; [`Error::NotNormalForm`](crate::DesignError::NotNormalForm) if eta_1 couples to eta_2;
    /// [`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) if a gain is not finite.
    pub fn new(lin: &NormalFormLinearization<N>, rho: f64) -> Result<Self> {
        in_range("rho", rho, RATE_RANGE.0, RATE_RANGE.1, "must be in [1e-6, 1e6] 1/s")?;
        positive("b0", lin.b0)?;
        let a = &lin.a;
        let scale = a.abs().max().max(1.0);
        for j in 2..N {
            for (row, col) in [(1, j), (j, 1)] {
                if a[(row, col)].abs() > 1e-12 * scale {
                    return Err(Error::Design(DesignError::NotNormalForm { row, col, value: a[(row, col)] }));
                }
            }
        }
        let (a0, s1, p1, q1, b0) = (lin.a0(), lin.s1(), lin.p1(), lin.q1(), lin.b0);
        if q1.is_nan() || q1 <= 0.0 {
            return Err(Error::Design(DesignError::NotNonMinimumPhase { q1 }));
        }
        if p1 == 0.0 || !p1.is_finite() {
            return Err(Error::Design(DesignError::UnobservableUnstableMode { p1 }));
        }
        let q_rho = rho + q1;
        let s1_bar = -2.0 * q1 * q_rho / p1;
        let p1_bar = p1 / q_rho;
        let a0_bar = s1_bar * p1_bar - rho;
        let mut gain = SVector::<f64, N>::zeros();
        gain[0] = (a0_bar - a0) / b0;
        gain[1] = (s1_bar - s1) / b0;
        for j in 2..N {
            gain[j] = -a[(0, j)] / b0;
        }
        if let Some(col) = (0..N).find(|&j| !gain[j].is_finite()) {
            return Err(Error::Input(InputError::NonFiniteEntry {
                what: "feedback gain K",
                row: 0,
                col,
                value: gain[col],
            }));
        }
        let mut closed_loop = *a;
        for j in 0..N {
            closed_loop[(0, j)] += b0 * gain[j];
        }
        Ok(Self { gain, closed_loop, rho, b0, q1, s1_bar, p1_bar, a0_bar })
    }

    /// The gain K = [k, k1, K2] (15), as a column vector: `u_sf = K^T x`.
    pub fn gain(&self) -> &SVector<f64, N> {
        &self.gain
    }

    /// A_c = A + B(0) K (16b).
    pub fn closed_loop(&self) -> &SMatrix<f64, N, N> {
        &self.closed_loop
    }

    /// The eigenvalues of A_c, sorted by real part (a QR iteration with a bounded number of sweeps).
    ///
    /// # Errors
    /// [`Error::NotConverged`](crate::DesignError::NotConverged) if the iteration does not converge (not for a design that [`StateFeedback::new`]
    /// accepted in practice).
    pub fn closed_loop_eigenvalues(&self) -> Result<Vec<Complex64>> {
        let m = nalgebra::DMatrix::from_fn(N, N, |i, j| self.closed_loop[(i, j)]);
        crate::linear::eigenvalues("closed loop A_c", &m)
    }

    /// rho [1/s].
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// b0 = b(0).
    pub fn b0(&self) -> f64 {
        self.b0
    }

    /// q1 [1/s].
    pub fn q1(&self) -> f64 {
        self.q1
    }

    /// s1_bar = -2 q1 q_rho / p1.
    pub fn s1_bar(&self) -> f64 {
        self.s1_bar
    }

    /// p1_bar = p1 / q_rho.
    pub fn p1_bar(&self) -> f64 {
        self.p1_bar
    }

    /// a0_bar = s1_bar p1_bar - rho = -(2 q1 + rho).
    pub fn a0_bar(&self) -> f64 {
        self.a0_bar
    }

    /// The periodic stable inversion (21) of this design: `e' = q1 e + p1_bar e_y`, `psi = e_y - s1_bar e`.
    pub fn inversion(&self) -> PeriodicStableInversion {
        PeriodicStableInversion::from_design(self.q1, self.p1_bar, self.s1_bar)
    }

    /// The nominal learning map (23) `H(s) = b0 / (s + rho)` at `s = j omega`.
    pub fn learning_map(&self, omega_rad_s: f64) -> Complex64 {
        Complex64::new(self.b0, 0.0) / Complex64::new(self.rho, omega_rad_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::normal_form::NormalForm;
    use crate::{CartPoleNormalForm, CartPoleParameters};
    use approx::assert_relative_eq;

    #[test]
    fn a0_bar_is_minus_two_q1_minus_rho() {
        let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
        let d = StateFeedback::new(&nf.linearization(), 7.0).unwrap();
        assert_relative_eq!(d.a0_bar(), -(2.0 * d.q1() + 7.0), epsilon = 1e-12);
        assert_relative_eq!(d.closed_loop()[(0, 2)], 0.0, epsilon = 1e-12);
        assert_relative_eq!(d.closed_loop()[(0, 3)], 0.0, epsilon = 1e-12);
    }

    #[test]
    fn rejects_bad_designs() {
        let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
        assert!(matches!(
            StateFeedback::new(&nf.linearization(), 0.0),
            Err(Error::Input(InputError::InvalidParameter { name: "rho", .. }))
        ));
        let mut lin = nf.linearization();
        lin.a[(1, 2)] = 0.5;
        assert!(matches!(
            StateFeedback::new(&lin, 10.0),
            Err(Error::Design(DesignError::NotNormalForm { row: 1, col: 2, .. }))
        ));
        let mut lin = nf.linearization();
        lin.a[(1, 1)] = -1.0;
        assert!(matches!(StateFeedback::new(&lin, 10.0), Err(Error::Design(DesignError::NotNonMinimumPhase { .. }))));
    }
}
