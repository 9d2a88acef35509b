//! The design of Kim (2022) in closed form for a linearization: `Qu Y + Y Qu^T = P P^T`, `X = P^T Y^-1`,
//! `M = -rho - X P`, `N = -X (rho I + Qu)`, and the state feedback K on the plant state.

use nalgebra::{DMatrix, SymmetricEigen};
use num_complex::Complex64;

use super::inversion::VectorStableInversion;
use super::normal_form::{LinearNormalForm, check_plant};
use super::sampled::SampledMap;
use super::sort_complex;
use crate::error::{Error, Result};

/// What the designer chooses: the output poles and the learning-map pole rho.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpec {
    /// The r - 1 roots of the output polynomial `y = p^(r-1) + .. + a_0 p` (conjugate-closed, Re < 0).
    pub output_poles: Vec<Complex64>,
    /// rho [1/s] > 0: the learning map is `b0 / (s + rho)`.
    pub rho: f64,
}

impl DesignSpec {
    /// r - 1 output poles at `-rate` (the default choice), for relative degree `relative_degree`
    /// (see [`crate::relative_degree`]).
    pub fn repeated_output_pole(relative_degree: usize, rate: f64, rho: f64) -> Self {
        Self { output_poles: vec![Complex64::new(-rate, 0.0); relative_degree.saturating_sub(1)], rho }
    }
}

/// The linear design for a single-input plant `z' = A z + B u`, tracked output `p = C_p z`.
///
/// With the normal form ([`LinearNormalForm`]) and its split (`eta_u = U z`, `U = W_u L`,
/// `eta_u' = P xi + Qu eta_u`): Y solves `Qu Y + Y Qu^T = P P^T` (unique as Qu is anti-stable; Y > 0 iff
/// (Qu, P) is controllable), `X = P^T Y^-1`, `M = -rho - X P`, `N = -X (rho I + Qu)`, and
/// `K = (M C_y + N U - C_y A) / b0`, so that `u = K z + v` gives `xi' = M xi + N eta_u + b0 v`.
///
/// The closed loop `A_cl = A + B K` has the poles `{-rho} ∪ {-conj(q_i)} ∪ {stable zeros of (A, B, C_y)}`,
/// and `C_y (sI - A_cl)^-1 B = b0 / (s + rho) A(s)` with the all-pass `A(s)^-1 = 1 + X (sI - Qu)^-1 P`
/// (zeros `q_i`, poles `-conj(q_i)`, as `Qu - P X = -Y Qu^T Y^-1`).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearDesign {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    normal_form: LinearNormalForm,
    rho: f64,
    y: DMatrix<f64>,
    x: DMatrix<f64>,
    m: DMatrix<f64>,
    n: DMatrix<f64>,
    unstable_coordinates: DMatrix<f64>,
    gain: DMatrix<f64>,
    closed_loop: DMatrix<f64>,
}

impl LinearDesign {
    /// Designs K and the inversion for `A` (n x n), `B` (n x 1), `C_p` (1 x n).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`rho`); the errors of [`LinearNormalForm::new`];
    /// [`Error::UnreachableUnstableZeros`] if Y is (numerically) singular.
    pub fn new(a: &DMatrix<f64>, b: &DMatrix<f64>, c_p: &DMatrix<f64>, spec: &DesignSpec) -> Result<Self> {
        crate::error::in_range(
            "rho",
            spec.rho,
            crate::design::RATE_RANGE.0,
            crate::design::RATE_RANGE.1,
            "must be in [1e-6, 1e6] 1/s",
        )?;
        check_plant(a, b, c_p)?;
        let normal_form = LinearNormalForm::new(a, b, c_p, &spec.output_poles)?;
        let split = normal_form.split();
        let (qu, p) = (split.qu(), split.p());
        let k = qu.nrows();
        let y = solve_lyapunov(qu, &(p * p.transpose()))?;
        let (x, m_gain, n_gain) = if k == 0 {
            (DMatrix::zeros(1, 0), DMatrix::from_element(1, 1, -spec.rho), DMatrix::zeros(1, 0))
        } else {
            let eig = SymmetricEigen::try_new(y.clone(), f64::EPSILON, 200 * k).ok_or(Error::NotConverged {
                what: "eigenvalues of Y",
                iterations: 200 * k,
                residual: f64::NAN,
                tolerance: f64::EPSILON,
            })?;
            let (lo, hi) = (eig.eigenvalues.min(), eig.eigenvalues.max());
            let ratio = lo / hi;
            if ratio.is_nan() || ratio <= 1e-12 {
                return Err(Error::UnreachableUnstableZeros { ratio });
            }
            let chol = y.clone().cholesky().ok_or(Error::UnreachableUnstableZeros { ratio })?;
            let x = chol.solve(p).transpose(); // X = P^T Y^-1 (Y symmetric)
            let m_gain = DMatrix::from_element(1, 1, -spec.rho) - &x * p;
            let n_gain = -(&x * (qu + DMatrix::identity(k, k) * spec.rho));
            (x, m_gain, n_gain)
        };
        let unstable_coordinates = split.w_u() * normal_form.l();
        let c_y = normal_form.c_y();
        let b0 = normal_form.b0();
        let gain = (&m_gain * c_y + &n_gain * &unstable_coordinates - c_y * a) / b0;
        let closed_loop = a + b * &gain;
        super::check_finite("A + B K", &closed_loop)?;
        Ok(Self {
            a: a.clone(),
            b: b.clone(),
            normal_form,
            rho: spec.rho,
            y,
            x,
            m: m_gain,
            n: n_gain,
            unstable_coordinates,
            gain,
            closed_loop,
        })
    }

    /// The normal form and its split.
    pub fn normal_form(&self) -> &LinearNormalForm {
        &self.normal_form
    }

    /// The relative degree r of p.
    pub fn relative_degree(&self) -> usize {
        self.normal_form.relative_degree()
    }

    /// `a_0 .. a_(r-2)` of the output polynomial.
    pub fn output_coefficients(&self) -> &[f64] {
        self.normal_form.output_coefficients()
    }

    /// `C_y` (1 x n), `y = C_y z`.
    pub fn c_y(&self) -> &DMatrix<f64> {
        self.normal_form.c_y()
    }

    /// `b0 = C_y B`.
    pub fn b0(&self) -> f64 {
        self.normal_form.b0()
    }

    /// rho [1/s].
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// All transmission zeros of (A, B, C_y), sorted by real then imaginary part.
    pub fn zeros(&self) -> &[Complex64] {
        self.normal_form.zeros()
    }

    /// The zeros with Re > 0, sorted.
    pub fn unstable_zeros(&self) -> Vec<Complex64> {
        self.zeros().iter().copied().filter(|z| z.re > 0.0).collect()
    }

    /// The zeros with Re < 0, sorted.
    pub fn stable_zeros(&self) -> Vec<Complex64> {
        self.zeros().iter().copied().filter(|z| z.re < 0.0).collect()
    }

    /// Qu (k x k).
    pub fn qu(&self) -> &DMatrix<f64> {
        self.normal_form.split().qu()
    }

    /// P (k x 1).
    pub fn p(&self) -> &DMatrix<f64> {
        self.normal_form.split().p()
    }

    /// Y (k x k), `Qu Y + Y Qu^T = P P^T`.
    pub fn y(&self) -> &DMatrix<f64> {
        &self.y
    }

    /// `X = P^T Y^-1` (1 x k).
    pub fn x(&self) -> &DMatrix<f64> {
        &self.x
    }

    /// `M = -rho - X P` (1 x 1).
    pub fn m(&self) -> &DMatrix<f64> {
        &self.m
    }

    /// `N = -X (rho I + Qu)` (1 x k).
    pub fn n(&self) -> &DMatrix<f64> {
        &self.n
    }

    /// The gain K (1 x n) on the plant state: `u = K z + v`.
    pub fn gain(&self) -> &DMatrix<f64> {
        &self.gain
    }

    /// `A_cl = A + B K`.
    pub fn closed_loop(&self) -> &DMatrix<f64> {
        &self.closed_loop
    }

    /// `U = W_u L` (k x n), `eta_u = U z` (orthonormal rows, `U B = 0`, `U A = P C_y + Qu U`).
    pub fn unstable_coordinates(&self) -> &DMatrix<f64> {
        &self.unstable_coordinates
    }

    /// The predicted closed-loop poles `{-rho} ∪ {-conj(q_i)} ∪ {stable zeros}`, sorted.
    pub fn closed_loop_poles(&self) -> Vec<Complex64> {
        let mut poles = vec![Complex64::new(-self.rho, 0.0)];
        poles.extend(self.unstable_zeros().iter().map(|q| -q.conj()));
        poles.extend(self.stable_zeros());
        sort_complex(&mut poles);
        poles
    }

    /// The periodic stable inversion `psi = e_y + X eps`, `eps' = Qu eps + P e_y`.
    pub fn inversion(&self) -> VectorStableInversion {
        VectorStableInversion::from_parts(self.qu().clone(), self.p().clone(), self.x.clone())
    }

    /// min |Re| over the closed-loop poles: the slowest decay rate [1/s] (settling takes a few `1 / rate`).
    pub fn slowest_pole_rate(&self) -> f64 {
        self.closed_loop_poles().iter().map(|p| p.re.abs()).fold(f64::INFINITY, f64::min)
    }

    /// The nominal learning map `b0 / (j omega + rho)`.
    pub fn learning_map(&self, omega_rad_s: f64) -> Complex64 {
        Complex64::new(self.b0(), 0.0) / Complex64::new(self.rho, omega_rad_s)
    }

    /// The inversion's transfer function `A(s)^-1 = 1 + X (sI - Qu)^-1 P`.
    ///
    /// # Errors
    /// [`Error::SingularMatrix`] at an unstable zero `s = q_i`.
    pub fn inverse_all_pass(&self, s: Complex64) -> Result<Complex64> {
        let k = self.qu().nrows();
        if k == 0 {
            return Ok(Complex64::new(1.0, 0.0));
        }
        let mut m = self.qu().map(|v| Complex64::new(-v, 0.0));
        for i in 0..k {
            m[(i, i)] += s;
        }
        let p = self.p().map(|v| Complex64::new(v, 0.0));
        let sol = m.lu().solve(&p).ok_or(Error::SingularMatrix { what: "sI - Qu" })?;
        let x = self.x.map(|v| Complex64::new(v, 0.0));
        Ok(Complex64::new(1.0, 0.0) + (x * sol)[(0, 0)])
    }

    /// The sampled learning map of this loop as it runs: u = K z_i + v_i held over each step h
    /// ([`SampledMap::with_sampled_feedback`]).
    ///
    /// # Errors
    /// As [`SampledMap::with_sampled_feedback`].
    pub fn sampled_map(&self, step_s: f64) -> Result<SampledMap> {
        SampledMap::with_sampled_feedback(&self.a, &self.b, &self.gain, self.c_y(), &self.inversion(), step_s)
    }
}

/// Solves `Qu Y + Y Qu^T = R` by the vectorised (Kronecker) system `(I ⊗ Qu + Qu ⊗ I) vec Y = vec R`,
/// symmetrised.
fn solve_lyapunov(qu: &DMatrix<f64>, rhs: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let k = qu.nrows();
    if k == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let mut big = DMatrix::zeros(k * k, k * k);
    // vec is column-major: index (i, j) -> i + j k.
    for j in 0..k {
        for i in 0..k {
            let row = i + j * k;
            for l in 0..k {
                big[(row, l + j * k)] += qu[(i, l)]; // (Qu Y)_(i,j) = Σ_l Qu_(i,l) Y_(l,j)
                big[(row, i + l * k)] += qu[(j, l)]; // (Y Qu^T)_(i,j) = Σ_l Y_(i,l) Qu_(j,l)
            }
        }
    }
    let vec_r = DMatrix::from_column_slice(k * k, 1, rhs.as_slice());
    let sol = big.lu().solve(&vec_r).ok_or(Error::SingularMatrix { what: "the Lyapunov operator of Qu" })?;
    let y = DMatrix::from_column_slice(k, k, sol.as_slice());
    Ok((&y + y.transpose()) * 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_first_order_plant_has_no_zero_dynamics() {
        let a = DMatrix::from_element(1, 1, 3.0);
        let b = DMatrix::from_element(1, 1, 2.0);
        let c = DMatrix::from_element(1, 1, -1.5);
        let d = LinearDesign::new(&a, &b, &c, &DesignSpec { output_poles: vec![], rho: 4.0 }).unwrap();
        assert!(d.zeros().is_empty());
        assert!((d.closed_loop()[(0, 0)] + 4.0).abs() < 1e-14);
        assert!((d.inverse_all_pass(Complex64::new(0.0, 1.0)).unwrap() - 1.0).norm() < 1e-15);
        let map = d.sampled_map(0.01).unwrap();
        assert!(map.is_stable());
        assert!(map.at_harmonic(4, 2).is_ok());
        let mut inv = d.inversion();
        let mut psi = [0.0; 3];
        inv.invert(&[1.0, 2.0, 3.0], 0.1, &mut [], &mut psi).unwrap();
        assert!(psi.iter().zip([1.0, 2.0, 3.0]).all(|(a, b)| (a - b).abs() < 1e-15));
    }
}
