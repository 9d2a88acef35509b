//! The sampled (zero-order-hold) learning map of a linear closed loop followed by the sampled inversion.

use nalgebra::DMatrix;
use num_complex::Complex64;

use super::inversion::VectorStableInversion;
use super::{check_matrix, eigenvalues, expm};
use crate::error::{Error, Result, positive};

/// The sampled learning map `H_h(z) = D(z) C_y (zI - Phi)^-1 Gamma` from the held `v_i` to the sampled
/// `psi_i`, at `z = e^(j 2 pi harmonic / samples)`, with `D(z)` the exact response of the sampled inversion
/// ([`VectorStableInversion::discrete_response`]) and `(Phi, Gamma)` the zero-order-hold discretisation.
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
    /// [`Error::DimensionMismatch`]/[`Error::NonFiniteEntry`] for bad matrices (A_cl n x n, B n x 1,
    /// C_y 1 x n, one output of the inversion), [`Error::InvalidParameter`] for `step_s`,
    /// [`Error::NotConverged`] if the eigenvalues of Phi do not converge.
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
    /// As [`SampledMap::new`]; K must be 1 x n.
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

    /// Whether the sampled closed loop is asymptotically stable (spectral radius < 1).
    pub fn is_stable(&self) -> bool {
        self.spectral_radius < 1.0
    }

    /// `H_h` at harmonic `harmonic` of a period of `samples` samples.
    ///
    /// # Errors
    /// [`Error::InvalidHarmonic`] for `samples < 2` or `harmonic > samples / 2`; [`Error::SingularMatrix`]
    /// if `zI - Phi` is singular (a sampled pole on the unit circle at that harmonic).
    pub fn at_harmonic(&self, samples: usize, harmonic: usize) -> Result<Complex64> {
        if samples < 2 || harmonic > samples / 2 {
            return Err(Error::InvalidHarmonic { samples, harmonic });
        }
        let theta = 2.0 * std::f64::consts::PI * harmonic as f64 / samples as f64;
        let z = Complex64::from_polar(1.0, theta);
        let plant = self.plant_at(z)?;
        let d = self.inversion.discrete_response(z, self.step_s)?;
        Ok(d[(0, 0)] * plant)
    }

    /// The sampled plant part `G_h(z) = C_y (zI - Phi)^-1 Gamma` alone, from the held `v_i` to the sampled
    /// `e_y,i`, without the inversion's `D(z)`, at harmonic `harmonic` of a period of `samples` samples.
    ///
    /// # Errors
    /// As [`SampledMap::at_harmonic`].
    pub fn plant_at_harmonic(&self, samples: usize, harmonic: usize) -> Result<Complex64> {
        if samples < 2 || harmonic > samples / 2 {
            return Err(Error::InvalidHarmonic { samples, harmonic });
        }
        let theta = 2.0 * std::f64::consts::PI * harmonic as f64 / samples as f64;
        self.plant_at(Complex64::from_polar(1.0, theta))
    }

    /// `G_h(z) = C_y (zI - Phi)^-1 Gamma` at any z (`z = e^(j w h)` for the frequency w).
    ///
    /// # Errors
    /// [`Error::SingularMatrix`] if `zI - Phi` is singular.
    pub fn plant_at(&self, z: Complex64) -> Result<Complex64> {
        let n = self.phi.nrows();
        let mut lhs = self.phi.map(|v| Complex64::new(-v, 0.0));
        for i in 0..n {
            lhs[(i, i)] += z;
        }
        let gamma = self.gamma.map(|v| Complex64::new(v, 0.0));
        let sol = lhs.lu().solve(&gamma).ok_or(Error::SingularMatrix { what: "zI - Phi" })?;
        Ok((self.c_y.map(|v| Complex64::new(v, 0.0)) * sol)[(0, 0)])
    }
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
    if b.ncols() != 1 && b.nrows() == n {
        return Err(Error::UnsupportedInputCount { inputs: b.ncols() });
    }
    check_matrix("B", b, n, 1)?;
    check_matrix("C_y", c_y, 1, n)?;
    if inversion.outputs() != 1 {
        return Err(Error::DimensionMismatch {
            what: "X of the inversion",
            rows: inversion.outputs(),
            cols: inversion.components(),
            expected_rows: 1,
            expected_cols: inversion.components(),
        });
    }
    let mut aug = DMatrix::zeros(n + 1, n + 1);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * step_s));
    aug.view_mut((0, n), (n, 1)).copy_from(&(b * step_s));
    let e = expm(&aug)?;
    Ok((e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, 1)).into_owned()))
}
