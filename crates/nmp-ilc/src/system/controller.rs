//! The general design applied to a nonlinear plant: `u = u_eq + K (z - z_eq) + v` with K of
//! [`LinearDesign`] on the nominal model's linearization, and the redefined output
//! `y(z) = sum_k a_k p^(k)(z)` from the exact Lie derivatives of the nominal model.

use num_complex::Complex64;

use super::{Linearization, OutputDerivatives, SmoothPlant, linearize};
use crate::error::{Error, Result};
use crate::linear::{DesignSpec, LinearDesign};

/// The controller side of a general plant: the nominal model, its equilibrium, its linearization and
/// design, and what the loop evaluates at every sample (the control and the redefined output).
#[derive(Debug, Clone)]
pub struct GeneralController<M> {
    model: M,
    equilibrium_state: Vec<f64>,
    equilibrium_input: f64,
    equilibrium_output: f64,
    linearization: Linearization,
    design: LinearDesign,
    gain: Vec<f64>,
    coefficients: Vec<f64>,
    derivatives: OutputDerivatives,
}

impl<M: SmoothPlant> GeneralController<M> {
    /// Linearizes `model` at `(equilibrium_state, equilibrium_input)` and designs K for the redefined output
    /// with roots `output_poles` (r - 1 of them; empty: r - 1 roots at `-c0` must be given by the caller)
    /// and the learning-map pole `rho` [1/s].
    ///
    /// # Errors
    /// [`Error::NotAnEquilibrium`]; the design's errors ([`LinearDesign::new`]); the model's errors.
    pub fn new(
        model: M,
        equilibrium_state: Vec<f64>,
        equilibrium_input: f64,
        output_poles: &[Complex64],
        rho: f64,
    ) -> Result<Self> {
        crate::error::finite("equilibrium_input", equilibrium_input)?;
        let linearization = linearize(&model, &equilibrium_state, equilibrium_input)?;
        let spec = DesignSpec { output_poles: output_poles.to_vec(), rho };
        let design = LinearDesign::new(&linearization.a, &linearization.b, &linearization.c_p, &spec)?;
        let gain: Vec<f64> = design.gain().iter().copied().collect();
        let mut coefficients: Vec<f64> = design.output_coefficients().to_vec();
        coefficients.push(1.0);
        let mut ws = super::Workspace::<f64>::default();
        let equilibrium_output = model.tracked_output(&equilibrium_state, &mut ws);
        Ok(Self {
            model,
            equilibrium_state,
            equilibrium_input,
            equilibrium_output,
            linearization,
            design,
            gain,
            coefficients,
            derivatives: OutputDerivatives::default(),
        })
    }

    /// The nominal model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The linear design (K, zeros, inversion, ...).
    pub fn design(&self) -> &LinearDesign {
        &self.design
    }

    /// The nominal linearization at the equilibrium.
    pub fn linearization(&self) -> &Linearization {
        &self.linearization
    }

    /// z_eq.
    pub fn equilibrium_state(&self) -> &[f64] {
        &self.equilibrium_state
    }

    /// u_eq.
    pub fn equilibrium_input(&self) -> f64 {
        self.equilibrium_input
    }

    /// p(z_eq): the reference is about this output.
    pub fn equilibrium_output(&self) -> f64 {
        self.equilibrium_output
    }

    /// The relative degree r of the tracked output.
    pub fn relative_degree(&self) -> usize {
        self.coefficients.len()
    }

    /// `[a_0, .., a_(r-2), 1]`: `y = sum_k a_k p^(k)`.
    pub fn output_coefficients(&self) -> &[f64] {
        &self.coefficients
    }

    /// K on z (deviations from z_eq).
    pub fn gain(&self) -> &[f64] {
        &self.gain
    }

    /// `u = u_eq + K (z - z_eq) + v`.
    #[inline]
    pub fn control(&self, z: &[f64], v: f64) -> f64 {
        let mut u = self.equilibrium_input + v;
        for ((k, zi), ze) in self.gain.iter().zip(z).zip(&self.equilibrium_state) {
            u += k * (zi - ze);
        }
        u
    }

    /// The redefined output `y(z) = sum_(k < r) a_k p^(k)(z)` with the exact Lie derivatives of the nominal
    /// model and `p^(0) = p(z) - p(z_eq)`.
    ///
    /// # Errors
    /// The model's errors (a singular mass matrix).
    pub fn redefined_output(&mut self, z: &[f64]) -> Result<f64> {
        let r = self.coefficients.len();
        let d = self.derivatives.at(&self.model, 0.0, z, self.equilibrium_input, r - 1)?;
        let mut y = -self.coefficients[0] * self.equilibrium_output;
        for (a, p) in self.coefficients.iter().zip(d) {
            y += a * p;
        }
        Ok(y)
    }

    /// The input gain of y at z, `L_g L_f^(r-1) h` of the nominal model (b0 at the equilibrium).
    ///
    /// # Errors
    /// The model's errors.
    pub fn input_gain(&mut self, z: &[f64], u: f64) -> Result<f64> {
        let r = self.coefficients.len();
        self.derivatives.input_gain(&self.model, 0.0, z, u, r)
    }

    /// The desired redefined output `y_d = sum_k a_k p_d^(k)` from `[p_d, p_d', .., p_d^(r-1)]` (about the
    /// equilibrium output).
    pub fn desired_output(&self, reference_derivatives: &[f64]) -> f64 {
        self.coefficients.iter().zip(reference_derivatives).map(|(a, p)| a * p).sum()
    }

    /// Checks the nominal input gain at z has the sign of b0 and at least `1e-6 |b0|`.
    pub(crate) fn check_input_gain(&mut self, t_s: f64, z: &[f64], u: f64) -> Result<()> {
        let b0 = self.design.b0();
        let gain = self.input_gain(z, u)?;
        if gain * b0.signum() <= 1e-6 * b0.abs() || gain.is_nan() {
            return Err(Error::RelativeDegreeLost { t_s, gain, nominal: b0 });
        }
        Ok(())
    }
}
