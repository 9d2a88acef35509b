//! The design of Kim (2022) in closed form for a square linearization (m inputs, m tracked outputs; m = 1
//! the single-input case): `Qu Y + Y Qu^T = P P^T`, `X = P^T Y^-1`, `M = -rho I - X P`,
//! `N = -X (rho I + Qu)`, and the state feedback K on the plant state.

use crate::error::{DesignError, InputError};
use nalgebra::{DMatrix, SymmetricEigen};
use num_complex::Complex64;

use super::inversion::VectorStableInversion;
use super::matrix::sort_complex;
use super::normal_form::{LinearNormalForm, check_plant, check_square_plant};
use super::sampled::SampledMap;
use crate::error::{Error, Result};

/// The admissible range of the design rates c0 and rho and of the output poles' magnitudes, `[1e-6, 1e6]` 1/s:
/// time constants from a microsecond to eleven days.
pub const RATE_RANGE: (f64, f64) = (1e-6, 1e6);

/// What the designer chooses for a single-input plant: the output poles and the learning-map pole rho
/// (the m = 1 case of [`SquareDesignSpec`]).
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

/// What the designer chooses for a square plant with m outputs: per output i its `r_i - 1` output poles, and
/// the learning-map pole rho (one for all channels).
#[derive(Debug, Clone, PartialEq)]
pub struct SquareDesignSpec {
    /// Per tracked output i, the `r_i - 1` roots of its output polynomial (conjugate-closed, Re < 0).
    pub output_poles: Vec<Vec<Complex64>>,
    /// rho [1/s] > 0: the learning map is `D / (s + rho)` (every channel the same lag).
    pub rho: f64,
}

impl SquareDesignSpec {
    /// `r_i - 1` output poles at `-rate` for each output (the default choice), for the relative degrees
    /// `relative_degrees` (see [`crate::relative_degrees`]).
    pub fn repeated_output_pole(relative_degrees: &[usize], rate: f64, rho: f64) -> Self {
        Self {
            output_poles: relative_degrees
                .iter()
                .map(|&r| vec![Complex64::new(-rate, 0.0); r.saturating_sub(1)])
                .collect(),
            rho,
        }
    }
}

impl From<&DesignSpec> for SquareDesignSpec {
    /// The single-output spec as the m = 1 case.
    fn from(spec: &DesignSpec) -> Self {
        Self { output_poles: vec![spec.output_poles.clone()], rho: spec.rho }
    }
}

/// The linear design for a square plant `z' = A z + B u` (B n x m), tracked outputs `p = C_p z` (m of them);
/// m = 1 is the single-input design ([`LinearDesign::new`]), computed by the same code.
///
/// With the normal form ([`LinearNormalForm`]: `xi = C_y z`, `xi' = A11 xi + A12 eta + D u`) and its split
/// (`eta_u = U z`, `U = W_u L`, `eta_u' = P xi + Qu eta_u`, P k x m): Y (k x k) solves
/// `Qu Y + Y Qu^T = P P^T` (unique as Qu is anti-stable; Y > 0 iff (Qu, P) is controllable),
/// `X = P^T Y^-1` (m x k), `M = -rho I - X P` (m x m), `N = -X (rho I + Qu)` (m x k), and
/// `K = D^-1 (M C_y + N U - C_y A)` (m x n), so that `u = K z + v` gives `xi' = M xi + N eta_u + D v`. In the
/// normal-form coordinates this is `u = D^-1 [ (M - A11) xi + (N - A12_u) eta_u - A12_s eta_s ] + v` with
/// `A12 eta = A12_u eta_u + A12_s eta_s`.
///
/// Derivation. With `zeta = xi + X eta_u`: `zeta' = -rho xi - X P xi - X (rho I + Qu) eta_u + D v + X P xi
/// + X Qu eta_u = -rho zeta + D v`, and `eta_u' = (Qu - P X) eta_u + P zeta` with
/// `Qu - P X = Qu - (Qu Y + Y Qu^T) Y^-1 = -Y Qu^T Y^-1` (eigenvalues `-conj(q_i)`). Hence the closed loop
/// `A_cl = A + B K` has the poles `{-rho (m times)} ∪ {-conj(q_i)} ∪ {stable zeros of (A, B, C_y)}` (the
/// latter: the stable zeros of (A, B, C_p) and every output's output poles, eig(Qs)), and
/// `C_y (sI - A_cl)^-1 B = A(s) D / (s + rho)` with `A(s) = I - X (sI + Y Qu^T Y^-1)^-1 P`, whose inverse is
/// `A(s)^-1 = I + X (sI - Qu)^-1 P`. A(s) is inner: for its realisation (F, P, -X, I),
/// `F = -Y Qu^T Y^-1`, the observability Gramian is `Y^-1` (`F^T Y^-1 + Y^-1 F = -Y^-1 P P^T Y^-1 = -X^T X`)
/// and `-X + P^T Y^-1 = 0`, so `A(jw)^H A(jw) = I`.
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
    /// Designs K and the inversion for a single-input plant `A` (n x n), `B` (n x 1), `C_p` (1 x n):
    /// [`LinearDesign::square`] with m = 1.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`rho`); the errors of [`LinearNormalForm::new`]
    /// ([`Error::UnsupportedInputCount`](crate::DesignError::UnsupportedInputCount) for more than one column of B: use [`LinearDesign::square`]);
    /// [`Error::UnreachableUnstableZeros`](crate::DesignError::UnreachableUnstableZeros) if Y is (numerically) singular.
    pub fn new(a: &DMatrix<f64>, b: &DMatrix<f64>, c_p: &DMatrix<f64>, spec: &DesignSpec) -> Result<Self> {
        check_rho(spec.rho)?;
        check_plant(a, b, c_p)?;
        Self::square(a, b, c_p, &SquareDesignSpec::from(spec))
    }

    /// Designs K (m x n) and the inversion for a square plant `A` (n x n), `B` (n x m), `C_p` (m x n).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`rho`); the errors of [`LinearNormalForm::square`] (among them
    /// [`Error::NonSquarePlant`](crate::DesignError::NonSquarePlant) and [`Error::SingularDecoupling`](crate::DesignError::SingularDecoupling)); [`Error::UnreachableUnstableZeros`](crate::DesignError::UnreachableUnstableZeros) if Y
    /// is (numerically) singular.
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use nmp_ilc::{LinearDesign, SquareDesignSpec};
    /// // The planar VTOL about hover (epsilon = 0.1): z = [x, x', y, y', theta, theta'], u = [thrust, moment].
    /// let eps = 0.1;
    /// let mut a = DMatrix::zeros(6, 6);
    /// a[(0, 1)] = 1.0;
    /// a[(1, 4)] = -1.0;
    /// a[(2, 3)] = 1.0;
    /// a[(4, 5)] = 1.0;
    /// let mut b = DMatrix::zeros(6, 2);
    /// b[(1, 1)] = eps;
    /// b[(3, 0)] = 1.0;
    /// b[(5, 1)] = 1.0;
    /// let mut c = DMatrix::zeros(2, 6);
    /// c[(0, 0)] = 1.0;
    /// c[(1, 2)] = 1.0;
    /// let spec = SquareDesignSpec::repeated_output_pole(&[2, 2], 2.0, 5.0);
    /// let design = LinearDesign::square(&a, &b, &c, &spec)?;
    /// assert_eq!(design.relative_degrees(), &[2, 2]);
    /// assert!((design.unstable_zeros()[0].re - 1.0 / eps.sqrt()).abs() < 1e-9);
    /// assert_eq!(design.gains().shape(), (2, 6));
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn square(a: &DMatrix<f64>, b: &DMatrix<f64>, c_p: &DMatrix<f64>, spec: &SquareDesignSpec) -> Result<Self> {
        check_rho(spec.rho)?;
        let (_, outputs) = check_square_plant(a, b, c_p)?;
        let normal_form = LinearNormalForm::square(a, b, c_p, &spec.output_poles)?;
        let split = normal_form.split();
        let (qu, p) = (split.qu(), split.p());
        let k = qu.nrows();
        let y = solve_lyapunov(qu, &(p * p.transpose()))?;
        let (x, m_gain, n_gain) = if k == 0 {
            (DMatrix::zeros(outputs, 0), DMatrix::identity(outputs, outputs) * -spec.rho, DMatrix::zeros(outputs, 0))
        } else {
            let eig = SymmetricEigen::try_new(y.clone(), f64::EPSILON, 200 * k).ok_or(Error::Design(
                DesignError::NotConverged {
                    what: "eigenvalues of Y",
                    iterations: 200 * k,
                    residual: f64::NAN,
                    tolerance: f64::EPSILON,
                },
            ))?;
            let (lo, hi) = (eig.eigenvalues.min(), eig.eigenvalues.max());
            let ratio = lo / hi;
            if ratio.is_nan() || ratio <= 1e-12 {
                return Err(Error::Design(DesignError::UnreachableUnstableZeros { ratio }));
            }
            let chol = y.clone().cholesky().ok_or(Error::Design(DesignError::UnreachableUnstableZeros { ratio }))?;
            let x = chol.solve(p).transpose(); // X = P^T Y^-1 (Y symmetric)
            let m_gain = DMatrix::identity(outputs, outputs) * -spec.rho - &x * p;
            let n_gain = -(&x * (qu + DMatrix::identity(k, k) * spec.rho));
            (x, m_gain, n_gain)
        };
        let unstable_coordinates = split.w_u() * normal_form.l();
        let c_y = normal_form.c_y();
        // K = D^-1 (M C_y + N U - C_y A).
        let gain = normal_form.decoupling_inverse() * (&m_gain * c_y + &n_gain * &unstable_coordinates - c_y * a);
        let closed_loop = a + b * &gain;
        super::matrix::check_finite("A + B K", &closed_loop)?;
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

    /// m, the number of inputs and of tracked outputs.
    pub fn outputs(&self) -> usize {
        self.normal_form.outputs()
    }

    /// The relative degree r of p (for m > 1: of the first output, see [`LinearDesign::relative_degrees`]).
    pub fn relative_degree(&self) -> usize {
        self.normal_form.relative_degree()
    }

    /// The relative degrees `r_i`, one per tracked output.
    pub fn relative_degrees(&self) -> &[usize] {
        self.normal_form.relative_degrees()
    }

    /// `a_0 .. a_(r-2)` of the output polynomial (for m > 1: of the first output).
    pub fn output_coefficients(&self) -> &[f64] {
        self.normal_form.output_coefficients()
    }

    /// Per output i, `a_i,0 .. a_i,(r_i-2)` of its output polynomial.
    pub fn output_coefficient_lists(&self) -> &[Vec<f64>] {
        self.normal_form.output_coefficient_lists()
    }

    /// `C_y` (m x n), `y = C_y z`.
    pub fn c_y(&self) -> &DMatrix<f64> {
        self.normal_form.c_y()
    }

    /// `b0 = C_y B` (for m > 1: the entry (0, 0) of [`LinearDesign::decoupling`]).
    pub fn b0(&self) -> f64 {
        self.normal_form.b0()
    }

    /// The decoupling matrix `D = C_y B` (m x m, invertible); `D = [b0]` for m = 1.
    pub fn decoupling(&self) -> &DMatrix<f64> {
        self.normal_form.decoupling()
    }

    /// `D^-1` (m x m).
    pub fn decoupling_inverse(&self) -> &DMatrix<f64> {
        self.normal_form.decoupling_inverse()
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

    /// P (k x m).
    pub fn p(&self) -> &DMatrix<f64> {
        self.normal_form.split().p()
    }

    /// Y (k x k), `Qu Y + Y Qu^T = P P^T`.
    pub fn y(&self) -> &DMatrix<f64> {
        &self.y
    }

    /// `X = P^T Y^-1` (m x k).
    pub fn x(&self) -> &DMatrix<f64> {
        &self.x
    }

    /// `M = -rho I - X P` (m x m).
    pub fn m(&self) -> &DMatrix<f64> {
        &self.m
    }

    /// `N = -X (rho I + Qu)` (m x k).
    pub fn n(&self) -> &DMatrix<f64> {
        &self.n
    }

    /// The gain K (m x n; 1 x n for one input) on the plant state: `u = K z + v`.
    pub fn gain(&self) -> &DMatrix<f64> {
        &self.gain
    }

    /// The gains K (m x n), row j the feedback of input j: the same matrix as [`LinearDesign::gain`].
    pub fn gains(&self) -> &DMatrix<f64> {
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

    /// The predicted closed-loop poles `{-rho (m times)} ∪ {-conj(q_i)} ∪ {stable zeros}`, sorted.
    pub fn closed_loop_poles(&self) -> Vec<Complex64> {
        let mut poles = vec![Complex64::new(-self.rho, 0.0); self.outputs()];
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

    /// The nominal learning map `b0 / (j omega + rho)` (for m > 1: the entry (0, 0) of
    /// [`LinearDesign::learning_map_matrix`]).
    pub fn learning_map(&self, omega_rad_s: f64) -> Complex64 {
        Complex64::new(self.b0(), 0.0) / Complex64::new(self.rho, omega_rad_s)
    }

    /// The nominal learning map `D / (j omega + rho)` (m x m) from v to psi.
    pub fn learning_map_matrix(&self, omega_rad_s: f64) -> DMatrix<Complex64> {
        let lag = Complex64::new(1.0, 0.0) / Complex64::new(self.rho, omega_rad_s);
        self.decoupling().map(|v| lag * v)
    }

    /// The inversion's transfer function `A(s)^-1 = 1 + X (sI - Qu)^-1 P` (m = 1).
    ///
    /// # Errors
    /// [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) at an unstable zero `s = q_i`; [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) for m > 1 (use
    /// [`LinearDesign::inverse_all_pass_matrix`]).
    pub fn inverse_all_pass(&self, s: Complex64) -> Result<Complex64> {
        let m = self.outputs();
        if m != 1 {
            return Err(Error::Input(InputError::DimensionMismatch {
                what: "the scalar inverse all-pass (use inverse_all_pass_matrix)",
                rows: m,
                cols: m,
                expected_rows: 1,
                expected_cols: 1,
            }));
        }
        Ok(self.inverse_all_pass_matrix(s)?[(0, 0)])
    }

    /// The inversion's transfer matrix `A(s)^-1 = I + X (sI - Qu)^-1 P` (m x m).
    ///
    /// # Errors
    /// [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) at an unstable zero `s = q_i`.
    pub fn inverse_all_pass_matrix(&self, s: Complex64) -> Result<DMatrix<Complex64>> {
        let (k, m) = (self.qu().nrows(), self.outputs());
        let mut result = DMatrix::<Complex64>::identity(m, m);
        if k == 0 {
            return Ok(result);
        }
        let mut lhs = self.qu().map(|v| Complex64::new(-v, 0.0));
        for i in 0..k {
            lhs[(i, i)] += s;
        }
        let p = self.p().map(|v| Complex64::new(v, 0.0));
        let sol = lhs.lu().solve(&p).ok_or(Error::Design(DesignError::SingularMatrix { what: "sI - Qu" }))?;
        result += self.x.map(|v| Complex64::new(v, 0.0)) * sol;
        Ok(result)
    }

    /// The inner factor `A(s) = (I + X (sI - Qu)^-1 P)^-1 = I - X (sI + Y Qu^T Y^-1)^-1 P` (m x m) of the
    /// closed loop `C_y (sI - A_cl)^-1 B = A(s) D / (s + rho)`.
    ///
    /// # Errors
    /// [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) at an unstable zero or a mirrored zero `s = -conj(q_i)`.
    pub fn all_pass_matrix(&self, s: Complex64) -> Result<DMatrix<Complex64>> {
        self.inverse_all_pass_matrix(s)?
            .try_inverse()
            .ok_or(Error::Design(DesignError::SingularMatrix { what: "A(s)^-1" }))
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

fn check_rho(rho: f64) -> Result<f64> {
    crate::error::in_range("rho", rho, RATE_RANGE.0, RATE_RANGE.1, "must be in [1e-6, 1e6] 1/s")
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
    let sol = big
        .lu()
        .solve(&vec_r)
        .ok_or(Error::Design(DesignError::SingularMatrix { what: "the Lyapunov operator of Qu" }))?;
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
