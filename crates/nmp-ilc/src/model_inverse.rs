//! Exact periodic inversion of the nominal model (18): the desired state x_d and feedforward v_d that make
//! the nominal closed loop (16) track y_d exactly, computed from the model instead of learned.
//!
//! With `x_d = [y_d, eta_d]` (18a), `eta_d` is the bounded T-periodic solution of the internal (zero)
//! dynamics `eta' = q(y_d, eta)` (18c)-(18d) driven by the desired output (4b), and
//! `v_d = (y_d' - a(x_d)) / b(x_d) - K x_d` (18b), with `a(x) = f_x(x)[0]`, `b(x) = g_x(x)[0]` (6b).
//! `eta` has an unstable direction (eta_1, rate q1 > 0), so it cannot be integrated forward; the periodic
//! solution is found per harmonic, as for (21) (ERRATA: `E_k = p1_bar Y_k / (j w_k - q1)`), for the whole
//! linear part `A_eta = Dq/deta(0)`, and the nonlinear remainder `r = q - A_eta eta` by a fixed-point
//! iteration on the periodic solution:
//!
//! `eta^{m+1} = (d/dt - A_eta)^{-1}_T [q(y_d, eta^m) - A_eta eta^m]`,
//!
//! where `(d/dt - A_eta)^{-1}_T` maps a T-periodic forcing to the unique T-periodic solution
//! (`(j w_k I - A_eta)^{-1}` per harmonic; unique because A_eta has no eigenvalue on the imaginary axis).
//! The map is a contraction when the nonlinear terms are small along the trajectory (small angles); it
//! stops at a relative change below the tolerance and fails with [`Error::NotConverged`](crate::DesignError::NotConverged) after the cap.
//!
//! The signals live on a grid `oversampling` times finer than the loop's sample period h, so the desired
//! input between samples is available. The loop holds u over `[t_i, t_i + h]` with the feedback sampled at
//! `t_i` (zero-order hold), so the feedforward sample that reproduces `u_d` best is
//! `v_i = u_d(t_i + h/2) - K x_d(t_i)` ([`HoldRule::Midpoint`]): the held input then matches the integral of
//! `u_d` over the step to O(h^3), and the sampled loop tracks to O(h^2) instead of O(h)
//! ([`HoldRule::Sample`], `v_i = v_d(t_i)`).

use crate::error::{DesignError, InputError, RunError};
use std::f64::consts::PI;

use nalgebra::{SMatrix, SVector};
use num_complex::Complex64;
use rustfft::FftPlanner;

use crate::design::StateFeedback;
use crate::error::{Error, Result, positive};
use crate::normal_form::NormalForm;
use crate::reference::PeriodicReference;
use crate::simulation::samples_per_period;

/// How the feedforward sample `v_i`, held over `[t_i, t_i + h]`, is taken from the continuous `u_d`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HoldRule {
    /// `v_i = u_d(t_i) - K x_d(t_i) = v_d(t_i)`: O(h) tracking error under the zero-order hold.
    Sample,
    /// `v_i = u_d(t_i + h/2) - K x_d(t_i)` (default): O(h^2).
    #[default]
    Midpoint,
    /// `v_i = (u_d(t_i) + 4 u_d(t_i + h/2) + u_d(t_i + h)) / 6 - K x_d(t_i)` (Simpson mean of u_d over the
    /// step): O(h^2) as well, with a different constant.
    Average,
}

/// Numerical settings of [`ModelInverse`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInverseSettings {
    /// Grid points per sample period h (even, >= 2; default 2: the grid holds the midpoints).
    pub oversampling: usize,
    /// Stop when `max |eta^{m+1} - eta^m| <= tolerance * max |eta^{m+1}|` (default 1e-12).
    pub tolerance: f64,
    /// Fixed-point iteration cap (default 100).
    pub max_iterations: usize,
}

impl Default for ModelInverseSettings {
    fn default() -> Self {
        Self { oversampling: 2, tolerance: 1e-12, max_iterations: 100 }
    }
}

/// The exact periodic inverse (18) of a nominal normal-form model under its state feedback, on a grid of
/// `oversampling` points per sample period.
///
/// # Example
/// ```
/// use nmp_ilc::{CartPoleExperiment, ModelInverse};
/// let e = CartPoleExperiment::paper();
/// let inverse = ModelInverse::new(&e.nominal_model()?, &e.design()?, &e.reference()?, e.simulation.step_s)?;
/// let v = inverse.feedforward(); // one period of v_i, ready for the loop
/// assert_eq!(v.len(), 2000);
/// // eta_1 (the unstable mode) stays bounded: the periodic solution, not the runaway one.
/// let eta1_max = inverse.desired_states().iter().fold(0.0f64, |m, x| m.max(x[1].abs()));
/// assert!(eta1_max < 0.5);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ModelInverse<const N: usize> {
    samples: usize,
    step_s: f64,
    oversampling: usize,
    states: Vec<SVector<f64, N>>,
    input: Vec<f64>,
    feedback_term: Vec<f64>,
    iterations: usize,
    residual: f64,
}

impl<const N: usize> ModelInverse<N> {
    /// The inverse of `model` under `feedback` for `reference`, sampled at `step_s`, default settings.
    ///
    /// # Errors
    /// As [`ModelInverse::with_settings`].
    pub fn new<M: NormalForm<N>>(
        model: &M,
        feedback: &StateFeedback<N>,
        reference: &PeriodicReference,
        step_s: f64,
    ) -> Result<Self> {
        Self::with_settings(model, feedback, reference, step_s, ModelInverseSettings::default())
    }

    /// The inverse with explicit numerical settings.
    ///
    /// # Errors
    /// [`Error::PeriodNotMultipleOfStep`](crate::InputError::PeriodNotMultipleOfStep) if T is not a whole number of steps; [`Error::InvalidParameter`](crate::InputError::InvalidParameter)
    /// for bad settings; [`Error::SingularZeroDynamics`](crate::DesignError::SingularZeroDynamics) if the linearized internal dynamics have a mode at
    /// a harmonic of T; [`Error::NotConverged`](crate::DesignError::NotConverged) if the fixed-point iteration does not converge (the
    /// reference is too large for the nonlinear terms); [`Error::NonFiniteState`](crate::RunError::NonFiniteState) if the desired input is
    /// not finite.
    pub fn with_settings<M: NormalForm<N>>(
        model: &M,
        feedback: &StateFeedback<N>,
        reference: &PeriodicReference,
        step_s: f64,
        settings: ModelInverseSettings,
    ) -> Result<Self> {
        let samples = samples_per_period(reference.period_s(), step_s)?;
        let os = settings.oversampling;
        if os < 2 || !os.is_multiple_of(2) {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "oversampling",
                value: os as f64,
                requirement: "must be even and >= 2",
            }));
        }
        positive("tolerance", settings.tolerance)?;
        if settings.max_iterations == 0 {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "max_iterations",
                value: 0.0,
                requirement: "must be at least 1",
            }));
        }
        if N < 2 {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "state_dim",
                value: N as f64,
                requirement: "the normal form needs an output and at least one internal state",
            }));
        }
        let m = samples * os;
        let period = reference.period_s();
        let dt = step_s / os as f64;
        let (mut y, mut y_rate) = (Vec::with_capacity(m), Vec::with_capacity(m));
        for j in 0..m {
            let r = reference.sample(j as f64 * dt);
            y.push(model.desired_output(r.position, r.velocity));
            y_rate.push(model.desired_output_rate(r.velocity, r.acceleration));
        }

        // (j w_k I - A_eta)^{-1} per harmonic, embedded in N x N with the output row/column left out.
        let a = model.linearization().a;
        let mut solvers = Vec::with_capacity(m / 2 + 1);
        for k in 0..=m / 2 {
            let omega = 2.0 * PI * k as f64 / period;
            let mut mat = SMatrix::<Complex64, N, N>::zeros();
            mat[(0, 0)] = Complex64::new(1.0, 0.0);
            for r in 1..N {
                for c in 1..N {
                    mat[(r, c)] = Complex64::new(-a[(r, c)], 0.0);
                }
                mat[(r, r)] += Complex64::new(0.0, omega);
            }
            let inv = mat
                .try_inverse()
                .ok_or(Error::Design(DesignError::SingularZeroDynamics { harmonic: k, omega_rad_s: omega }))?;
            if inv.iter().any(|z| !z.is_finite()) {
                return Err(Error::Design(DesignError::SingularZeroDynamics { harmonic: k, omega_rad_s: omega }));
            }
            solvers.push(inv);
        }

        let mut planner = FftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(m);
        let inverse = planner.plan_fft_inverse(m);
        let mut scratch =
            vec![Complex64::default(); forward.get_inplace_scratch_len().max(inverse.get_inplace_scratch_len())];
        // spectra[i - 1][j]: component i of the forcing, then of the solution.
        let mut spectra = vec![vec![Complex64::default(); m]; N - 1];
        let mut states: Vec<SVector<f64, N>> = y
            .iter()
            .map(|&yj| {
                let mut x = SVector::<f64, N>::zeros();
                x[0] = yj;
                x
            })
            .collect();
        let mut iterations = 0;
        let mut residual = f64::INFINITY;
        while iterations < settings.max_iterations {
            iterations += 1;
            for (j, x) in states.iter().enumerate() {
                let q = model.vector_field(x, 0.0);
                for i in 1..N {
                    let mut f = q[i];
                    for l in 1..N {
                        f -= a[(i, l)] * x[l];
                    }
                    spectra[i - 1][j] = Complex64::new(f, 0.0);
                }
            }
            for s in spectra.iter_mut() {
                forward.process_with_scratch(s, &mut scratch);
            }
            let mut f = SVector::<Complex64, N>::zeros();
            for k in 0..m {
                let (solver, conjugate) = if k <= m / 2 { (&solvers[k], false) } else { (&solvers[m - k], true) };
                for i in 1..N {
                    f[i] = spectra[i - 1][k];
                }
                let e = if conjugate { solver.map(|z| z.conj()) * f } else { solver * f };
                for i in 1..N {
                    spectra[i - 1][k] = e[i];
                }
            }
            let mut change = 0.0f64;
            let mut size = 0.0f64;
            for (i, s) in spectra.iter_mut().enumerate() {
                inverse.process_with_scratch(s, &mut scratch);
                for (x, z) in states.iter_mut().zip(s.iter()) {
                    let new = z.re / m as f64;
                    change = change.max((new - x[i + 1]).abs());
                    size = size.max(new.abs());
                    x[i + 1] = new;
                }
            }
            if !(change.is_finite() && size.is_finite()) {
                return Err(Error::Design(DesignError::NotConverged {
                    what: "model inverse (periodic zero dynamics)",
                    iterations,
                    residual: f64::INFINITY,
                    tolerance: settings.tolerance,
                }));
            }
            residual = if size > 0.0 { change / size } else { 0.0 };
            if residual <= settings.tolerance {
                break;
            }
        }
        if residual > settings.tolerance {
            return Err(Error::Design(DesignError::NotConverged {
                what: "model inverse (periodic zero dynamics)",
                iterations,
                residual,
                tolerance: settings.tolerance,
            }));
        }

        let gain = feedback.gain();
        let mut input = Vec::with_capacity(m);
        let mut feedback_term = Vec::with_capacity(m);
        for (j, x) in states.iter().enumerate() {
            let drift = model.vector_field(x, 0.0)[0];
            let b = model.vector_field(x, 1.0)[0] - drift;
            let u = (y_rate[j] - drift) / b;
            if !u.is_finite() {
                return Err(Error::Run(RunError::NonFiniteState { t_s: j as f64 * dt }));
            }
            input.push(u);
            feedback_term.push(gain.dot(x));
        }
        Ok(Self { samples, step_s, oversampling: os, states, input, feedback_term, iterations, residual })
    }

    /// Samples per period N of the loop.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Sample period h of the loop \[s\].
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Grid points per sample period.
    pub fn oversampling(&self) -> usize {
        self.oversampling
    }

    /// Grid step h / oversampling \[s\]; grid point j is at `t = j * grid_step_s()`.
    pub fn grid_step_s(&self) -> f64 {
        self.step_s / self.oversampling as f64
    }

    /// x_d = [y_d, eta_d] (18a) on the grid, one period.
    pub fn desired_states(&self) -> &[SVector<f64, N>] {
        &self.states
    }

    /// The desired total input u_d = (y_d' - a(x_d)) / b(x_d) on the grid \[N\].
    pub fn desired_input(&self) -> &[f64] {
        &self.input
    }

    /// v_d = u_d - K x_d (18b) on the grid \[N\].
    pub fn desired_feedforward(&self) -> Vec<f64> {
        self.input.iter().zip(&self.feedback_term).map(|(u, k)| u - k).collect()
    }

    /// Fixed-point iterations used.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// The last relative change of the fixed-point iteration.
    pub fn residual(&self) -> f64 {
        self.residual
    }

    /// One period of loop samples `v_i` by the [`HoldRule::Midpoint`] rule.
    pub fn feedforward(&self) -> Vec<f64> {
        self.feedforward_with(HoldRule::Midpoint)
    }

    /// One period of loop samples `v_i`, held over `[t_i, t_i + h]`, by `rule`.
    pub fn feedforward_with(&self, rule: HoldRule) -> Vec<f64> {
        let os = self.oversampling;
        let m = self.input.len();
        (0..self.samples)
            .map(|i| {
                let j = i * os;
                let u = match rule {
                    HoldRule::Sample => self.input[j],
                    HoldRule::Midpoint => self.input[j + os / 2],
                    HoldRule::Average => {
                        (self.input[j] + 4.0 * self.input[j + os / 2] + self.input[(j + os) % m]) / 6.0
                    }
                };
                u - self.feedback_term[j]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::normal_form::NormalFormLinearization;
    use crate::reference::ReferenceShape;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix2, Vector2};
    use num_complex::Complex64;

    /// A linear normal form with one unstable internal state: `y' = a0 y + s eta + b u`,
    /// `eta' = p y + q eta` (q > 0), y = the physical output itself.
    struct Linear {
        a: Matrix2<f64>,
        b: f64,
    }

    impl NormalForm<2> for Linear {
        fn to_normal(&self, z: &Vector2<f64>) -> Vector2<f64> {
            *z
        }
        fn from_normal(&self, x: &Vector2<f64>) -> Vector2<f64> {
            *x
        }
        fn desired_output(&self, position: f64, _velocity: f64) -> f64 {
            position
        }
        fn desired_output_rate(&self, velocity: f64, _acceleration: f64) -> f64 {
            velocity
        }
        fn vector_field(&self, x: &Vector2<f64>, u: f64) -> Vector2<f64> {
            self.a * x + Vector2::new(self.b * u, 0.0)
        }
        fn linearization(&self) -> NormalFormLinearization<2> {
            NormalFormLinearization { a: self.a, b0: self.b }
        }
    }

    #[test]
    fn linear_internal_dynamics_have_the_closed_form_periodic_solution() {
        let (a0, s, p, q, b) = (1.0, 0.5, -2.0, 3.0, 0.8);
        let model = Linear { a: Matrix2::new(a0, s, p, q), b };
        let feedback = StateFeedback::new(&model.linearization(), 4.0).unwrap();
        // y_d = A/2 (1 - cos w t), T = 2 s.
        let (amplitude, period) = (0.4, 2.0);
        let reference = PeriodicReference::new(ReferenceShape::Sine, period, amplitude, 0.5).unwrap();
        let inverse = ModelInverse::new(&model, &feedback, &reference, 0.01).unwrap();
        assert_eq!(inverse.iterations(), 2, "linear: exact after one pass, confirmed by the second");
        let w = 2.0 * std::f64::consts::PI / period;
        // eta_d = p (A/2) [1/(-q) - Re(e^{jwt} / (jw - q))].
        let dc = p * amplitude / 2.0 / -q;
        let ac = Complex64::new(p * amplitude / 2.0, 0.0) / Complex64::new(-q, w);
        let dt = inverse.grid_step_s();
        let k = feedback.gain();
        for (j, x) in inverse.desired_states().iter().enumerate() {
            let t = j as f64 * dt;
            let eta = dc - (ac * Complex64::from_polar(1.0, w * t)).re;
            assert_relative_eq!(x[1], eta, epsilon = 1e-13);
            let r = reference.sample(t);
            let u = (r.velocity - a0 * r.position - s * eta) / b;
            assert_relative_eq!(inverse.desired_input()[j], u, epsilon = 1e-12);
            assert_relative_eq!(inverse.desired_feedforward()[j], u - k.dot(x), epsilon = 1e-12);
        }
        // The loop samples: v_i = u_d(t_i + h/2) - K x_d(t_i).
        let v = inverse.feedforward();
        assert_eq!(v.len(), 200);
        let (x5, u5) = (inverse.desired_states()[10], inverse.desired_input()[11]);
        assert_relative_eq!(v[5], u5 - k.dot(&x5), epsilon = 1e-14);
    }

    #[test]
    fn settings_are_validated() {
        let model = Linear { a: Matrix2::new(1.0, 0.5, -2.0, 3.0), b: 0.8 };
        let feedback = StateFeedback::new(&model.linearization(), 4.0).unwrap();
        let reference = PeriodicReference::new(ReferenceShape::Sine, 2.0, 0.4, 0.5).unwrap();
        let with = |settings| ModelInverse::with_settings(&model, &feedback, &reference, 0.01, settings);
        let d = ModelInverseSettings::default();
        for (settings, key) in [
            (ModelInverseSettings { oversampling: 3, ..d }, "oversampling"),
            (ModelInverseSettings { oversampling: 0, ..d }, "oversampling"),
            (ModelInverseSettings { tolerance: 0.0, ..d }, "tolerance"),
            (ModelInverseSettings { max_iterations: 0, ..d }, "max_iterations"),
        ] {
            assert!(
                matches!(with(settings), Err(Error::Input(InputError::InvalidParameter { name, .. })) if name == key),
                "{key}"
            );
        }
        assert!(matches!(
            ModelInverse::new(&model, &feedback, &reference, 0.003),
            Err(Error::Input(InputError::PeriodNotMultipleOfStep { .. }))
        ));
        // A mode on the imaginary axis (eta' = p y) has no unique periodic inverse: DC is singular.
        let marginal = Linear { a: Matrix2::new(1.0, 0.5, -2.0, 0.0), b: 0.8 };
        let e = ModelInverse::new(&marginal, &feedback, &reference, 0.01).unwrap_err();
        assert!(matches!(e, Error::Design(DesignError::SingularZeroDynamics { harmonic: 0, .. })), "{e}");
    }

    #[test]
    fn a_nonlinearity_too_strong_for_the_fixed_point_is_reported() {
        let e = crate::CartPoleExperiment::paper();
        let (model, feedback) = (e.nominal_model().unwrap(), e.design().unwrap());
        // A 3 m rectangular wave in 0.2 s transitions: far outside small angles.
        let reference = PeriodicReference::new(ReferenceShape::SCurve, 2.0, 3.0, 0.2).unwrap();
        let settings = ModelInverseSettings { max_iterations: 30, ..ModelInverseSettings::default() };
        let err = ModelInverse::with_settings(&model, &feedback, &reference, 1e-3, settings).unwrap_err();
        assert!(
            matches!(
                err,
                Error::Design(DesignError::NotConverged { .. }) | Error::Run(RunError::NonFiniteState { .. })
            ),
            "{err}"
        );
    }
}
