//! The periodic stable inversion (21)/(30): the bounded T-periodic solution of the unstable ODE
//! `e' = q1 e + p1_bar e_y` and the learning signal `psi = e_y - s1_bar e`.
//!
//! The printed (21a), `e(0) = (1 - e^{q1 T})^{-1} ∫ e^{q1 (T - t)} p1_bar e_y dt` followed by forward
//! integration, multiplies every rounding error by `e^{q1 T}` (1e17 at q1 T = 40). The equivalent stable
//! form integrates backwards in time, the direction in which the mode decays:
//! `e(0) = -(1 - e^{-q1 T})^{-1} ∫_0^T e^{-q1 t} p1_bar e_y(t) dt` (periodic initial condition, eq. (21a)),
//! then `e(t_i) = e^{-q1 h} e(t_{i+1}) - p1_bar ∫_0^h e^{-q1 s} e_y(t_i + s) ds` from `t = T` down to 0.
//!
//! Sampled signals are taken as piecewise linear between samples (periodically closed), and each step's
//! integral is evaluated in closed form, so the result is exact for that interpolant up to rounding.

use crate::error::InputError;
use crate::error::{Error, Result, positive};

/// A periodic stable inversion as the learning loop uses it: from one recorded period of e_y, the bounded
/// T-periodic solution of the unstable internal dynamics it drives and the learning signal psi.
pub trait StableInversion {
    /// Values of the periodic solution per sample (the number of unstable zeros).
    fn components(&self) -> usize;

    /// Writes the periodic solution (`components()` values per sample, sample after sample) into
    /// `solution_out` and psi into `psi_out`, for `e_y` sampled with step `step_s` over one period.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) for buffers of the wrong size, [`Error::InvalidParameter`](crate::InputError::InvalidParameter) for a bad step.
    fn invert(&mut self, e_y: &[f64], step_s: f64, solution_out: &mut [f64], psi_out: &mut [f64]) -> Result<()>;
}

/// A borrowed inversion is an inversion (the loop lends its own to the learning core for a run).
impl<I: StableInversion + ?Sized> StableInversion for &mut I {
    fn components(&self) -> usize {
        (**self).components()
    }

    fn invert(&mut self, e_y: &[f64], step_s: f64, solution_out: &mut [f64], psi_out: &mut [f64]) -> Result<()> {
        (**self).invert(e_y, step_s, solution_out, psi_out)
    }
}

/// A boxed inversion is an inversion (a learning controller built at run time).
impl<I: StableInversion + ?Sized> StableInversion for Box<I> {
    fn components(&self) -> usize {
        (**self).components()
    }

    fn invert(&mut self, e_y: &[f64], step_s: f64, solution_out: &mut [f64], psi_out: &mut [f64]) -> Result<()> {
        (**self).invert(e_y, step_s, solution_out, psi_out)
    }
}

impl StableInversion for PeriodicStableInversion {
    fn components(&self) -> usize {
        1
    }

    fn invert(&mut self, e_y: &[f64], step_s: f64, solution_out: &mut [f64], psi_out: &mut [f64]) -> Result<()> {
        PeriodicStableInversion::invert(self, e_y, step_s, solution_out, psi_out)
    }
}

/// The periodic stable inversion H_+ of (21b): `e' = q e + p e_y`, `psi = e_y - s e`, with `q > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicStableInversion {
    q1: f64,
    p1_bar: f64,
    s1_bar: f64,
}

impl PeriodicStableInversion {
    /// The inversion for an unstable mode `q1` [1/s] > 0, output coupling `p1_bar` and output weight
    /// `s1_bar` (see [`crate::StateFeedback::inversion`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) if `q1` is not > 0 or a coefficient is not finite.
    pub fn new(q1: f64, p1_bar: f64, s1_bar: f64) -> Result<Self> {
        positive("q1", q1)?;
        crate::error::finite("p1_bar", p1_bar)?;
        crate::error::finite("s1_bar", s1_bar)?;
        Ok(Self { q1, p1_bar, s1_bar })
    }

    pub(crate) fn from_design(q1: f64, p1_bar: f64, s1_bar: f64) -> Self {
        Self { q1, p1_bar, s1_bar }
    }

    /// q1 [1/s].
    pub fn q1(&self) -> f64 {
        self.q1
    }

    /// p1_bar.
    pub fn p1_bar(&self) -> f64 {
        self.p1_bar
    }

    /// s1_bar.
    pub fn s1_bar(&self) -> f64 {
        self.s1_bar
    }

    /// The periodic solution `e_eta1+` at the samples of one period `e_y[i] = e_y(i h)`, i = 0..N-1.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) if `step_s` is not > 0; [`Error::LengthMismatch`](crate::InputError::LengthMismatch) if the buffers differ.
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::PeriodicStableInversion;
    /// let inv = PeriodicStableInversion::new(2.0, 1.0, 0.0)?;
    /// // A constant e_y = 1 has the periodic (constant) solution e = -p e_y / q = -0.5.
    /// let mut e = vec![0.0; 100];
    /// inv.periodic_solution(&vec![1.0; 100], 0.01, &mut e)?;
    /// assert!(e.iter().all(|v| (v + 0.5).abs() < 1e-13));
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn periodic_solution(&self, e_y: &[f64], step_s: f64, eta_out: &mut [f64]) -> Result<()> {
        positive("step_s", step_s)?;
        let n = e_y.len();
        if eta_out.len() != n {
            return Err(Error::Input(InputError::LengthMismatch {
                what: "e_eta1 buffer",
                expected: n,
                got: eta_out.len(),
            }));
        }
        if n == 0 {
            return Ok(());
        }
        let x = self.q1 * step_s;
        let alpha = (-x).exp();
        // ∫_0^h e^{-q s} ds = h φ0(x), ∫_0^h s e^{-q s} ds = h^2 φ1(x).
        let i0 = step_s * phi0(x);
        let i1 = step_s * phi1(x);
        let (b0, b1) = (i0 - i1, i1); // weights of y_i and y_{i+1}
        let p = self.p1_bar;
        let forcing = |i: usize| -> f64 {
            let next = if i + 1 == n { e_y[0] } else { e_y[i + 1] };
            -p * (b0 * e_y[i] + b1 * next)
        };
        // e_0 = α^N e_N + Σ α^i c_i with e_N = e_0 (periodicity): e_0 = Σ α^i c_i / (1 - α^N).
        let mut sum = 0.0;
        let mut weight = 1.0;
        for i in 0..n {
            sum += weight * forcing(i);
            weight *= alpha;
        }
        // 1 - α^N = -expm1(-q T), accurate also for small q T.
        let e_periodic = sum / -(-x * n as f64).exp_m1();
        // Backward sweep from e_N = e_0.
        let mut e = e_periodic;
        for i in (0..n).rev() {
            e = alpha * e + forcing(i);
            eta_out[i] = e;
        }
        Ok(())
    }

    /// `psi = e_y - s1_bar e_eta1+` (21b), writing the periodic solution into `eta_out` and psi into `psi_out`.
    ///
    /// # Errors
    /// As [`PeriodicStableInversion::periodic_solution`].
    pub fn invert(&self, e_y: &[f64], step_s: f64, eta_out: &mut [f64], psi_out: &mut [f64]) -> Result<()> {
        if psi_out.len() != e_y.len() {
            return Err(Error::Input(InputError::LengthMismatch {
                what: "psi buffer",
                expected: e_y.len(),
                got: psi_out.len(),
            }));
        }
        self.periodic_solution(e_y, step_s, eta_out)?;
        for ((psi, &y), &e) in psi_out.iter_mut().zip(e_y).zip(eta_out.iter()) {
            *psi = y - self.s1_bar * e;
        }
        Ok(())
    }
}

/// φ0(x) = (1 - e^{-x}) / x.
fn phi0(x: f64) -> f64 {
    if x.abs() < 1e-8 { 1.0 - 0.5 * x } else { -(-x).exp_m1() / x }
}

/// φ1(x) = (1 - e^{-x} (1 + x)) / x^2 = Σ_{n>=2} (-1)^n (n-1) x^{n-2} / n!, by its series for small x
/// (where the closed form cancels) and in closed form otherwise.
fn phi1(x: f64) -> f64 {
    if x.abs() < 0.5 {
        let mut term = 0.5; // n = 2: (n-1)/n! = 1/2
        let mut sum = 0.0;
        let mut factorial_ratio = 1.0 / 2.0; // 1/n!
        for n in 2..30 {
            let nf = n as f64;
            if n > 2 {
                factorial_ratio /= nf;
                term = (nf - 1.0) * factorial_ratio * (-x).powi(n - 2);
            }
            sum += term;
            if term.abs() < 1e-18 * sum.abs() {
                break;
            }
        }
        sum
    } else {
        (-(-x).exp_m1() - x * (-x).exp()) / (x * x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn phi1_series_matches_closed_form() {
        for x in [0.49f64, 0.3, 0.1, 0.0053] {
            let closed = (1.0 - (-x).exp() * (1.0 + x)) / (x * x);
            assert_relative_eq!(phi1(x), closed, max_relative = 1e-9);
        }
        assert_relative_eq!(phi1(0.5), phi1(0.4999999), max_relative = 1e-6);
        assert_relative_eq!(phi1(1e-12), 0.5, max_relative = 1e-11);
    }

    #[test]
    fn linear_signal_is_inverted_exactly() {
        // For e_y piecewise linear the sampled solution satisfies e' = q e + p y at the samples exactly:
        // check the forward one-step relation with the closed-form integral.
        let inv = PeriodicStableInversion::new(3.0, -0.7, 2.0).unwrap();
        let n = 50;
        let h = 0.02;
        let y: Vec<f64> = (0..n).map(|i| ((i * 7) % 11) as f64 - 5.0).collect();
        let mut e = vec![0.0; n];
        inv.periodic_solution(&y, h, &mut e).unwrap();
        let x = 3.0 * h;
        for i in 0..n {
            let j = (i + 1) % n;
            // Forward: e_{i+1} = e^{qh} e_i + p ∫_0^h e^{q (h - s)} y ds = e^{qh} (e_i + p ∫ e^{-qs} y ds).
            let int = h * (phi0(x) - phi1(x)) * y[i] + h * phi1(x) * y[j];
            let forward = x.exp() * (e[i] + (-0.7) * int);
            assert_relative_eq!(forward, e[j], epsilon = 1e-11, max_relative = 1e-11);
        }
    }
}
