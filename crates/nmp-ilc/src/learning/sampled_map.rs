//! [`SampledLearningMap`]: the paper's learning map as the sampled loop sees it, for the cart-pole design.

use crate::error::InputError;

use nalgebra::{Matrix3, Vector2};
use num_complex::Complex64;

use crate::design::StateFeedback;
use crate::error::{Error, Result, positive};
use crate::inversion::PeriodicStableInversion;

/// The exact learning map v -> psi of the linearized nominal closed loop as the loop samples it: v held
/// over each sample period (zero-order hold), e_y sampled, psi by the loop's periodic stable inversion (21).
///
/// (23) `H(s) = b0 / (s + rho)` is its continuous-time limit; the sampled map differs from it by the
/// half-sample delay of the hold, `e^{-j w h / 2}`, and by O((w h)^2). Per harmonic,
/// `H_h(k) = D(z) C (z I - Phi)^{-1} Gamma`, `z = e^{j w_k h}`, with `(Phi, Gamma)` the zero-order-hold
/// discretization of the (y, eta_1) block of A_c (16b) (eta_2 does not feed back into y), and `D(z)` the
/// response of the loop's inversion to a sampled harmonic, computed by running it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledLearningMap {
    phi: nalgebra::Matrix2<f64>,
    gamma: Vector2<f64>,
    inversion: PeriodicStableInversion,
    step_s: f64,
}

impl SampledLearningMap {
    /// The sampled map of `design` at sample period `step_s`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`step_s`) if the step is not > 0.
    pub fn new<const N: usize>(design: &StateFeedback<N>, step_s: f64) -> Result<Self> {
        positive("step_s", step_s)?;
        let a = design.closed_loop();
        let mut aug = Matrix3::zeros();
        aug[(0, 0)] = a[(0, 0)];
        aug[(0, 1)] = a[(0, 1)];
        aug[(1, 0)] = a[(1, 0)];
        aug[(1, 1)] = a[(1, 1)];
        aug[(0, 2)] = design.b0();
        let e = (aug * step_s).exp();
        let phi = nalgebra::Matrix2::new(e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]);
        let gamma = Vector2::new(e[(0, 2)], e[(1, 2)]);
        Ok(Self { phi, gamma, inversion: design.inversion(), step_s })
    }

    /// The sample period h it was built for \[s\].
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// `H_h` at harmonic `harmonic` of a period of `samples` samples.
    ///
    /// # Errors
    /// [`Error::InvalidHarmonic`](crate::InputError::InvalidHarmonic) for `samples < 2` or `harmonic > samples / 2`; [`Error::InvalidParameter`](crate::InputError::InvalidParameter)
    /// (`samples`) above [`crate::simulation::MAX_SAMPLES_PER_PERIOD`]; as [`PeriodicStableInversion::invert`].
    pub fn at_harmonic(&self, samples: usize, harmonic: usize) -> Result<Complex64> {
        if samples < 2 || harmonic > samples / 2 {
            return Err(Error::Input(InputError::InvalidHarmonic { samples, harmonic }));
        }
        if samples > crate::simulation::MAX_SAMPLES_PER_PERIOD {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "samples",
                value: samples as f64,
                requirement: "must be at most MAX_SAMPLES_PER_PERIOD (1e7)",
            }));
        }
        let theta = 2.0 * std::f64::consts::PI * harmonic as f64 / samples as f64;
        let z = Complex64::from_polar(1.0, theta);
        let (p, g) = (&self.phi, &self.gamma);
        let det = (z - p[(0, 0)]) * (z - p[(1, 1)]) - p[(0, 1)] * p[(1, 0)];
        let plant = ((z - p[(1, 1)]) * g[0] + p[(0, 1)] * g[1]) / det;
        // The inversion is linear and periodic: psi = Re(D z^i) for e_y = Re(z^i), so D = psi_cos[0] + j psi_sin[0].
        let cos: Vec<f64> = (0..samples).map(|i| (theta * i as f64).cos()).collect();
        let sin: Vec<f64> = (0..samples).map(|i| (theta * i as f64).sin()).collect();
        let (mut eta, mut psi_c, mut psi_s) = (vec![0.0; samples], vec![0.0; samples], vec![0.0; samples]);
        self.inversion.invert(&cos, self.step_s, &mut eta, &mut psi_c)?;
        self.inversion.invert(&sin, self.step_s, &mut eta, &mut psi_s)?;
        Ok(Complex64::new(psi_c[0], psi_s[0]) * plant)
    }
}
