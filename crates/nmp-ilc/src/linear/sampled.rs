//! The sampled (zero-order-hold) learning map of a linear closed loop followed by the sampled inversion.

use crate::error::{DesignError, InputError};
use nalgebra::{DMatrix, SVD, Schur};
use num_complex::Complex64;

use super::inversion::VectorStableInversion;
use super::matrix::{check_matrix, eigenvalues, expm};
use crate::error::{Error, Result, positive};

/// The sampled learning map `H_h(z) = D(z) C_y (zI - Phi)^-1 Gamma` from the held `v_i` (m inputs) to the
/// sampled `psi_i` (m outputs), at `z = e^(j 2 pi harmonic / samples)`, with `D(z)` the exact response of the
/// sampled inversion ([`VectorStableInversion::discrete_response`]) and `(Phi, Gamma)` the zero-order-hold
/// discretisation. Per harmonic it is an m x m complex matrix ([`SampledMap::at_harmonic_matrix`],
/// [`SampledMap::plant_matrix_at`]); the scalar accessors ([`SampledMap::at_harmonic`],
/// [`SampledMap::plant_at`]) are the m = 1 case.
///
/// Two loops: [`SampledMap::new`] discretises a continuous closed loop `z' = A_cl z + B v` (feedback acting
/// continuously, only v held); [`SampledMap::with_sampled_feedback`] is the loop as simulated and run on a
/// rig, `u = K z_i + v_i` held over each step: `Phi = e^(A h) + Gamma K`. Only the latter sees that a fast
/// stable zero cancelled by K (e.g. -2000 1/s at h = 1 ms) makes the sampled loop unstable; it also takes
/// the true plant's (A, B) under a nominal K and inversion for a model-mismatch analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledMap {
    phi: DMatrix<f64>,
    gamma: DMatrix<f64>,
    c_y: DMatrix<f64>,
    inversion: VectorStableInversion,
    step_s: f64,
    spectral_radius: f64,
}

impl SampledMap {
    /// The map of the continuous closed loop `z' = A_cl z + B v`, `e_y = C_y z`, v held over each step:
    /// `exp([[A_cl, B], [0, 0]] h) = [[Phi, Gamma], [0, I]]`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch)/[`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) for bad matrices (A_cl n x n, B n x m,
    /// C_y m x n, m outputs of the inversion), [`Error::InvalidParameter`](crate::InputError::InvalidParameter) for `step_s`,
    /// [`Error::NotConverged`](crate::DesignError::NotConverged) if the eigenvalues of Phi do not converge.
    pub fn new(
        a_cl: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c_y: &DMatrix<f64>,
        inversion: &VectorStableInversion,
        step_s: f64,
    ) -> Result<Self> {
        let (phi, gamma) = zoh(a_cl, b, c_y, inversion, step_s)?;
        Self::finish(phi, gamma, c_y, inversion, step_s)
    }

    /// The map of the sampled-data loop `u_i = K z_i + v_i` held over `[i h, (i+1) h)` on `z' = A z + B u`:
    /// `Phi = e^(A h) + Gamma K`, `Gamma = ∫_0^h e^(A s) ds B`.
    ///
    /// # Errors
    /// As [`SampledMap::new`]; K must be m x n.
    pub fn with_sampled_feedback(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        gain: &DMatrix<f64>,
        c_y: &DMatrix<f64>,
        inversion: &VectorStableInversion,
        step_s: f64,
    ) -> Result<Self> {
        let (phi_open, gamma) = zoh(a, b, c_y, inversion, step_s)?;
        check_matrix("K", gain, b.ncols(), a.nrows())?;
        let phi = phi_open + &gamma * gain;
        Self::finish(phi, gamma, c_y, inversion, step_s)
    }

    fn finish(
        phi: DMatrix<f64>,
        gamma: DMatrix<f64>,
        c_y: &DMatrix<f64>,
        inversion: &VectorStableInversion,
        step_s: f64,
    ) -> Result<Self> {
        let spectral_radius = eigenvalues("eigenvalues of Phi", &phi)?.iter().map(|l| l.norm()).fold(0.0, f64::max);
        let mut inversion = inversion.clone();
        inversion.prepare(step_s)?;
        Ok(Self { phi, gamma, c_y: c_y.clone(), inversion, step_s, spectral_radius })
    }

    /// The sample period h \[s\].
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Phi.
    pub fn phi(&self) -> &DMatrix<f64> {
        &self.phi
    }

    /// Gamma.
    pub fn gamma(&self) -> &DMatrix<f64> {
        &self.gamma
    }

    /// The spectral radius of Phi (eigenvalues from a real Schur form, bounded QR iteration).
    pub fn spectral_radius(&self) -> f64 {
        self.spectral_radius
    }

    /// m, the number of inputs v and outputs psi.
    pub fn outputs(&self) -> usize {
        self.c_y.nrows()
    }

    /// Whether the sampled closed loop is asymptotically stable (spectral radius < 1).
    pub fn is_stable(&self) -> bool {
        self.spectral_radius < 1.0
    }

    /// `H_h` at harmonic `harmonic` of a period of `samples` samples (m = 1).
    ///
    /// # Errors
    /// [`Error::InvalidHarmonic`](crate::InputError::InvalidHarmonic) for `samples < 2` or `harmonic > samples / 2`; [`Error::SingularMatrix`](crate::DesignError::SingularMatrix)
    /// if `zI - Phi` is singular (a sampled pole on the unit circle at that harmonic);
    /// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) for m > 1 (use [`SampledMap::at_harmonic_matrix`]).
    pub fn at_harmonic(&self, samples: usize, harmonic: usize) -> Result<Complex64> {
        self.check_scalar("the scalar sampled map (use at_harmonic_matrix)")?;
        Ok(self.at_harmonic_matrix(samples, harmonic)?[(0, 0)])
    }

    /// `H_h` (m x m) at harmonic `harmonic` of a period of `samples` samples: the sampled psi responds to
    /// `v_i = V z^i` with `psi_i = H_h(z) V z^i`.
    ///
    /// # Errors
    /// [`Error::InvalidHarmonic`](crate::InputError::InvalidHarmonic) for `samples < 2` or `harmonic > samples / 2`; [`Error::SingularMatrix`](crate::DesignError::SingularMatrix)
    /// if `zI - Phi` is singular (a sampled pole on the unit circle at that harmonic).
    pub fn at_harmonic_matrix(&self, samples: usize, harmonic: usize) -> Result<DMatrix<Complex64>> {
        let z = harmonic_point(samples, harmonic)?;
        let plant = self.plant_matrix_at(z)?;
        let d = self.inversion.discrete_response(z, self.step_s)?;
        Ok(d * plant)
    }

    /// The sampled plant part `G_h(z) = C_y (zI - Phi)^-1 Gamma` alone, from the held `v_i` to the sampled
    /// `e_y,i`, without the inversion's `D(z)`, at harmonic `harmonic` of a period of `samples` samples (m = 1).
    ///
    /// # Errors
    /// As [`SampledMap::at_harmonic`].
    pub fn plant_at_harmonic(&self, samples: usize, harmonic: usize) -> Result<Complex64> {
        self.check_scalar("the scalar sampled plant (use plant_matrix_at_harmonic)")?;
        Ok(self.plant_matrix_at(harmonic_point(samples, harmonic)?)?[(0, 0)])
    }

    /// `G_h(z)` (m x m) at harmonic `harmonic` of a period of `samples` samples.
    ///
    /// # Errors
    /// As [`SampledMap::at_harmonic_matrix`].
    pub fn plant_matrix_at_harmonic(&self, samples: usize, harmonic: usize) -> Result<DMatrix<Complex64>> {
        self.plant_matrix_at(harmonic_point(samples, harmonic)?)
    }

    /// `G_h(z) = C_y (zI - Phi)^-1 Gamma` at any z (`z = e^(j w h)` for the frequency w), m = 1.
    ///
    /// # Errors
    /// [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) if `zI - Phi` is singular; [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) for m > 1 (use
    /// [`SampledMap::plant_matrix_at`]).
    pub fn plant_at(&self, z: Complex64) -> Result<Complex64> {
        self.check_scalar("the scalar sampled plant (use plant_matrix_at)")?;
        Ok(self.plant_matrix_at(z)?[(0, 0)])
    }

    /// `G_h(z) = C_y (zI - Phi)^-1 Gamma` (m x m) at any z.
    ///
    /// # Errors
    /// [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) if `zI - Phi` is singular.
    pub fn plant_matrix_at(&self, z: Complex64) -> Result<DMatrix<Complex64>> {
        let n = self.phi.nrows();
        let mut lhs = self.phi.map(|v| Complex64::new(-v, 0.0));
        for i in 0..n {
            lhs[(i, i)] += z;
        }
        let gamma = self.gamma.map(|v| Complex64::new(v, 0.0));
        let sol = lhs.lu().solve(&gamma).ok_or(Error::Design(DesignError::SingularMatrix { what: "zI - Phi" }))?;
        Ok(self.c_y.map(|v| Complex64::new(v, 0.0)) * sol)
    }

    /// The per-harmonic update of psi (the tracking error after the inversion) under the law
    /// `v <- v + kappa D^-1 psi`: `psi_(j+1) = E psi_j` with `E = I + kappa H_h(z) D^-1` (m x m), at harmonic
    /// `harmonic` of a period of `samples` samples; `decoupling_inverse` is the nominal `D^-1` the law uses
    /// (with this map's own D and a small step, `E ≈ (1 + kappa / (j w + rho)) I`). The feedforward error
    /// maps by `I + kappa D^-1 H_h`, which has the same eigenvalues. See [`Contraction::of`] for its spectral
    /// radius (convergence) and largest singular value (the bound on the error's change per iteration).
    ///
    /// # Errors
    /// As [`SampledMap::at_harmonic_matrix`]; [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) if `decoupling_inverse` is not
    /// m x m; [`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) for a non-finite entry or kappa.
    pub fn error_update_at_harmonic(
        &self,
        samples: usize,
        harmonic: usize,
        kappa: f64,
        decoupling_inverse: &DMatrix<f64>,
    ) -> Result<DMatrix<Complex64>> {
        let m = self.outputs();
        check_matrix("D^-1", decoupling_inverse, m, m)?;
        if !kappa.is_finite() {
            return Err(Error::Input(InputError::NonFiniteEntry { what: "kappa", row: 0, col: 0, value: kappa }));
        }
        let h = self.at_harmonic_matrix(samples, harmonic)?;
        let d_inv = decoupling_inverse.map(|v| Complex64::new(v, 0.0));
        Ok(DMatrix::<Complex64>::identity(m, m) + h * d_inv * Complex64::new(kappa, 0.0))
    }

    fn check_scalar(&self, what: &'static str) -> Result<()> {
        let m = self.outputs();
        if m == 1 {
            Ok(())
        } else {
            Err(Error::Input(InputError::DimensionMismatch {
                what,
                rows: m,
                cols: m,
                expected_rows: 1,
                expected_cols: 1,
            }))
        }
    }
}

/// `z = e^(j 2 pi harmonic / samples)` after checking `samples >= 2` and `harmonic <= samples / 2`.
fn harmonic_point(samples: usize, harmonic: usize) -> Result<Complex64> {
    if samples < 2 || harmonic > samples / 2 {
        return Err(Error::Input(InputError::InvalidHarmonic { samples, harmonic }));
    }
    let theta = 2.0 * std::f64::consts::PI * harmonic as f64 / samples as f64;
    Ok(Complex64::from_polar(1.0, theta))
}

/// Checks the shapes and returns the ZOH pair of (A, B): `exp([[A, B], [0, 0]] h)`.
fn zoh(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c_y: &DMatrix<f64>,
    inversion: &VectorStableInversion,
    step_s: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    positive("step_s", step_s)?;
    let n = a.nrows();
    check_matrix("A", a, n, n)?;
    let m = b.ncols().max(1);
    check_matrix("B", b, n, m)?;
    check_matrix("C_y", c_y, m, n)?;
    if inversion.outputs() != m {
        return Err(Error::Input(InputError::DimensionMismatch {
            what: "X of the inversion",
            rows: inversion.outputs(),
            cols: inversion.components(),
            expected_rows: m,
            expected_cols: inversion.components(),
        }));
    }
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * step_s));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * step_s));
    let e = expm(&aug)?;
    Ok((e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, m)).into_owned()))
}

/// The size of a per-harmonic m x m update `E` (e.g. [`SampledMap::error_update_at_harmonic`]): its spectral
/// radius (the iteration converges at that harmonic iff it is < 1) and its largest singular value (the most
/// the error's norm can grow in one iteration; equal to the spectral radius for m = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contraction {
    /// max |eigenvalue of E|.
    pub spectral_radius: f64,
    /// The 2-norm of E, its largest singular value.
    pub largest_singular_value: f64,
}

impl Contraction {
    /// Measures `e` (square, complex; eigenvalues from a complex Schur form, singular values from an SVD).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) for a non-square `e`; [`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) for a non-finite entry;
    /// [`Error::NotConverged`](crate::DesignError::NotConverged) if the Schur form or the SVD does not converge.
    pub fn of(e: &DMatrix<Complex64>) -> Result<Self> {
        let m = e.nrows();
        if e.ncols() != m {
            return Err(Error::Input(InputError::DimensionMismatch {
                what: "per-harmonic update",
                rows: m,
                cols: e.ncols(),
                expected_rows: m,
                expected_cols: m,
            }));
        }
        for (index, v) in e.iter().enumerate() {
            if !(v.re.is_finite() && v.im.is_finite()) {
                let value = if v.re.is_finite() { v.im } else { v.re };
                return Err(Error::Input(InputError::NonFiniteEntry {
                    what: "per-harmonic update",
                    row: index % m.max(1),
                    col: index / m.max(1),
                    value,
                }));
            }
        }
        if m == 0 {
            return Ok(Self { spectral_radius: 0.0, largest_singular_value: 0.0 });
        }
        let iterations = 200 * m;
        let not_converged = |what| {
            Error::Design(DesignError::NotConverged { what, iterations, residual: f64::NAN, tolerance: f64::EPSILON })
        };
        let schur = Schur::try_new(e.clone(), f64::EPSILON, iterations)
            .or_else(|| Schur::try_new(e.clone(), 1e-13, 2 * iterations))
            .ok_or(not_converged("Schur form of a per-harmonic update"))?;
        let eigenvalues = schur.eigenvalues().ok_or(not_converged("eigenvalues of a per-harmonic update"))?;
        let spectral_radius = eigenvalues.iter().map(|l| l.norm()).fold(0.0, f64::max);
        let svd = SVD::try_new(e.clone(), false, false, f64::EPSILON, iterations)
            .ok_or(not_converged("SVD of a per-harmonic update"))?;
        let largest_singular_value = svd.singular_values.max();
        Ok(Self { spectral_radius, largest_singular_value })
    }
}
