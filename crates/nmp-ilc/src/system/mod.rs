//! General square plants (m inputs, m tracked outputs; m = 1 the paper's case) given by their equations of
//! motion (the paper's method generalised).
//!
//! A plant is its vector field `z' = f(t, z, u)` and its tracked output `p = h(z)`, written once, generic
//! over the [`Scalar`] so that every derivative the design needs is exact (Taylor-mode automatic
//! differentiation with [`Jet`]): the linearization `A = df/dz`, `B = df/du`, `C_p = dh/dz` at the
//! equilibrium, and the Lie derivatives `p^(k) = L_f^k h`, `k < r`, of the redefined output
//! `y = p^(r-1) + a_(r-2) p^(r-2) + ... + a_0 p`.
//!
//! The pieces:
//! - [`SmoothPlant`]: the trait a plant implements (dynamics only); [`EquationsPlant`] builds one from text
//!   (`M(q) q'' = F(q, q', u)` or `z' = f(z, u)`), and the cart-pole of eq. (2) implements it in Rust;
//! - [`linearize`]: `(A, B, C_p)` at an equilibrium, exactly;
//! - [`OutputDerivatives`]: `p_o, p_o', .., p_o^(K)` of every output at a state, exactly, and the decoupling
//!   matrix `D(z)_ij = L_(g_j) L_f^(r_i-1) h_i` (the input gain `L_g L_f^(r-1) h` for one input);
//! - [`GeneralController`]: the general design of [`crate::linear`] applied to the nonlinear plant:
//!   `u = u_eq + K (z - z_eq) + v` (or `u = u_eq + K_phi phi(z) + v` in the plant's feedback coordinates,
//!   [`SmoothPlant::feedback_coordinates`]), `e_y = y(z) - y_d`;
//! - [`GeneralClosedLoop`]: the true plant under that controller, RK4 with the input held between samples;
//! - [`GeneralExperiment`]: a whole learning run on any plant, as data.

use crate::error::{DesignError, EquationsError, InputError};
mod cart_pole;
mod closed_loop;
mod controller;
mod equations;
mod equations_coulomb;
mod experiment;

pub use cart_pole::CartPoleModel;
pub use closed_loop::{GeneralClosedLoop, SampledGeneralFeedback, SimulatedSmoothPlant};
pub use controller::GeneralController;
pub use equations::{EquationsForm, EquationsPlant, EquationsSpec};
pub use experiment::GeneralExperiment;

use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::scalar::{Dual, JET_CAPACITY, Jet, Scalar};

/// Scratch buffers a plant may use while it evaluates its vector field (reused: no allocation per step
/// once they have grown to size).
#[derive(Debug, Clone, Default)]
pub struct Workspace<S> {
    /// Free for the plant's use (e.g. the bound variables of an expression program).
    pub variables: Vec<S>,
    /// Free for the plant's use (e.g. an expression program's tape).
    pub tape: Vec<S>,
    /// Free for the plant's use (e.g. mass matrix and forces).
    pub values: Vec<S>,
}

/// A square plant (m inputs, m tracked outputs; m = 1 the single-input case) given by its dynamics, generic
/// over the scalar so that its derivatives are exact.
///
/// Implement [`SmoothPlant::vector_field`] and [`SmoothPlant::tracked_output`] once with `S: Scalar`
/// arithmetic (`S::constant`, `+ - * /`, `sin`, ...): the crate evaluates them on `f64` to simulate and on
/// [`Jet`]s to differentiate.
pub trait SmoothPlant: Clone + Send + Sync {
    /// Number of states n.
    fn state_dim(&self) -> usize;

    /// Names of the states, in order (for messages, CSV headers and the external-plant protocol).
    fn state_names(&self) -> Vec<String>;

    /// Number of inputs m (1 by default); `u` of [`SmoothPlant::vector_field`] has this many values.
    fn input_dim(&self) -> usize {
        1
    }

    /// Number of tracked outputs (1 by default); a design needs as many as inputs.
    fn output_dim(&self) -> usize {
        1
    }

    /// Names of the inputs, in order: `["u"]` for one, `u1, u2, ..` for more (by default).
    fn input_names(&self) -> Vec<String> {
        default_names("u", self.input_dim())
    }

    /// Names of the tracked outputs, in order: `["p"]` for one, `y1, y2, ..` for more (by default).
    fn output_names(&self) -> Vec<String> {
        match self.output_dim() {
            1 => vec!["p".to_string()],
            m => default_names("y", m),
        }
    }

    /// `dz = f(t, z, u)`, `u` the [`SmoothPlant::input_dim`] inputs.
    ///
    /// # Errors
    /// [`Error::SingularMassMatrix`](crate::EquationsError::SingularMassMatrix) (with `t_s`) where the plant's mass matrix is singular.
    fn vector_field<S: Scalar>(
        &self,
        t_s: f64,
        z: &[S],
        u: &[S],
        dz: &mut [S],
        workspace: &mut Workspace<S>,
    ) -> Result<()>;

    /// The tracked (physical) output `p_index = h_index(z)`, `index < output_dim()`.
    fn tracked_output<S: Scalar>(&self, index: usize, z: &[S], workspace: &mut Workspace<S>) -> S;

    /// The magnitude that bounds the design region (largest |excursion| of the plant's listed quantities);
    /// 0 if none.
    fn excursion(&self, _z: &[f64], _workspace: &mut Workspace<f64>) -> f64 {
        0.0
    }

    /// What [`SmoothPlant::excursion`] measures, for messages (e.g. `theta [rad]`).
    fn excursion_name(&self) -> String {
        "excursion".to_string()
    }

    /// Which part of the equations is not finite at `(t_s, z, u)` (value or first derivative), if the plant
    /// can say (None: it cannot, or all are).
    fn non_finite_entry(&self, _t_s: f64, _z: &[f64], _u: &[f64]) -> Option<Error> {
        None
    }

    /// Pairs `(i, j)` of states with `z_i' = z_j` exactly (a coordinate and its rate), for a plant whose
    /// [`SmoothPlant::tracked_output`]s depend on such coordinates `z_i` only (mechanical plants): the exact
    /// Lie derivatives then need one evaluation of `f` fewer (none for relative degree 2). Empty (the
    /// default): no such structure is assumed.
    fn rate_pairs(&self) -> &[(usize, usize)] {
        &[]
    }

    /// The event hook of the simulated true plant: one integration step of `step_s` from `(t_s, z)` with the
    /// input `u` held, for a plant that is not one smooth vector field over the step (exact Coulomb friction
    /// integrated as the switched system, [`crate::plant::switched_coulomb_step`]: every stick/slip switch
    /// located within the step); `contact` carries the contact's mode (and buffers) from one step to the next.
    /// Returns false for a smooth plant (the default), which the simulation integrates by RK4 of
    /// [`SmoothPlant::vector_field`]; only the true plant's simulation calls it (the design and the laws use
    /// the vector field). `workspace` is the simulation's, free for the plant's use.
    fn switched_step(
        &self,
        _t_s: f64,
        _z: &mut [f64],
        _u: &[f64],
        _step_s: f64,
        _contact: &mut crate::plant::CoulombState,
        _workspace: &mut Workspace<f64>,
    ) -> bool {
        false
    }

    /// The exact periodic inverse `v_d` of this model (one period of samples at `step_s`, each held over its
    /// step) under the general design with the output poles `output_poles` and the learning-map pole `rho`
    /// [1/s] about the equilibrium `equilibrium_state`, for `reference`, when the model has it in closed form:
    /// the cart-pole's normal form gives (18) ([`crate::ModelInverse`]). None (the default, and for a design
    /// the closed form does not cover): the general path learns `v_d` on the simulated nominal model.
    fn periodic_model_inverse(
        &self,
        _equilibrium_state: &[f64],
        _output_poles: &[Vec<num_complex::Complex64>],
        _rho: f64,
        _reference: &crate::reference::PeriodicReference,
        _step_s: f64,
    ) -> Option<Result<Vec<f64>>> {
        None
    }

    /// Whether the plant supplies its own feedback coordinates ([`SmoothPlant::feedback_coordinates`]); when
    /// false (the default) the state feedback is linear in `z - z_eq`.
    fn has_feedback_coordinates(&self) -> bool {
        false
    }

    /// The coordinates `phi(z)` the state feedback is linear in: `u = u_eq + K_phi phi(z) + v` with
    /// `K_phi = K_z Dphi(z_eq)^-1`, so that the feedback's linearization at the equilibrium is the design's
    /// `K_z (z - z_eq)` whatever phi is. `phi(z_eq) = 0` and `Dphi(z_eq)` regular are required (checked when
    /// the controller is built). Default: `z - z_eq`. The cart-pole model supplies `xTz` of (5), which makes
    /// the feedback the paper's (15) exactly.
    fn feedback_coordinates<S: Scalar>(&self, z: &[S], z_eq: &[f64], out: &mut [S]) {
        for ((o, &zi), &ze) in out.iter_mut().zip(z).zip(z_eq) {
            *o = zi - S::constant(ze);
        }
    }
}

/// Whether `pairs` are rate pairs a plant of `n` states can have (some, in range, distinct states).
pub(crate) fn valid_pairs(pairs: &[(usize, usize)], n: usize) -> bool {
    !pairs.is_empty() && pairs.iter().all(|&(q, v)| q < n && v < n && q != v)
}

/// `["u"]` for one, else `u1, u2, ..` (with `stem` for `u`).
fn default_names(stem: &str, count: usize) -> Vec<String> {
    match count {
        1 => vec![stem.to_string()],
        m => (1..=m).map(|i| format!("{stem}{i}")).collect(),
    }
}

/// The linearization of a plant at an equilibrium: `z' = A z + B u`, `p = C_p z` (deviations).
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// A = df/dz (n x n).
    pub a: DMatrix<f64>,
    /// B = df/du (n x m).
    pub b: DMatrix<f64>,
    /// C_p = dh/dz (one row per tracked output, n columns).
    pub c_p: DMatrix<f64>,
}

/// Exact linearization of `plant` at `(z_eq, u_eq)` (first-order jets), after checking it is an
/// equilibrium: `|f_i(z_eq, u_eq)| <= 1e-8 (1 + sum_j |A_ij z_eq_j| + sum_j |B_ij u_eq_j|)`.
///
/// # Errors
/// [`Error::NotAnEquilibrium`](crate::DesignError::NotAnEquilibrium) naming the state whose rate is not zero; [`Error::InvalidEquations`](crate::EquationsError::InvalidEquations) for a
/// state or input of the wrong length (`equilibrium_state`, `equilibrium_input`) or non-finite derivatives;
/// the plant's own errors.
pub fn linearize<P: SmoothPlant>(plant: &P, z_eq: &[f64], u_eq: &[f64]) -> Result<Linearization> {
    linearize_at(plant, z_eq, u_eq, 0.0, true)
}

/// The Jacobians of `plant` at `(z, u, t_s)`, with or without the equilibrium check (without it, e.g. for a
/// true plant whose time-varying disturbance makes the point no equilibrium: the Jacobians are still those of
/// its state and input dependence).
///
/// # Errors
/// As [`linearize`].
pub fn linearize_at<P: SmoothPlant>(
    plant: &P,
    z_eq: &[f64],
    u_eq: &[f64],
    t_s: f64,
    check_equilibrium: bool,
) -> Result<Linearization> {
    let n = plant.state_dim();
    let (m, outputs) = (plant.input_dim(), plant.output_dim());
    if z_eq.len() != n {
        return Err(Error::Equations(EquationsError::InvalidEquations {
            key: "equilibrium_state".into(),
            message: format!("has {} values, the plant has {n} states", z_eq.len()),
        }));
    }
    if u_eq.len() != m {
        return Err(Error::Equations(EquationsError::InvalidEquations {
            key: "equilibrium_input".into(),
            message: format!("has {} values, the plant has {m} inputs", u_eq.len()),
        }));
    }
    let mut ws = Workspace::<Jet>::default();
    let mut z: Vec<Jet> = z_eq.iter().map(|&v| Jet::constant(v)).collect();
    let mut u: Vec<Jet> = u_eq.iter().map(|&v| Jet::constant(v)).collect();
    let mut dz = vec![Jet::constant(0.0); n];
    let mut a = DMatrix::zeros(n, n);
    let mut c_p = DMatrix::zeros(outputs, n);
    for j in 0..n {
        z[j] = Jet::variable(z_eq[j], 1);
        plant.vector_field(t_s, &z, &u, &mut dz, &mut ws)?;
        for i in 0..n {
            a[(i, j)] = dz[i].coefficient(1);
        }
        for o in 0..outputs {
            c_p[(o, j)] = plant.tracked_output(o, &z, &mut ws).coefficient(1);
        }
        z[j] = Jet::constant(z_eq[j]);
    }
    let mut b = DMatrix::zeros(n, m);
    for j in 0..m {
        u[j] = Jet::variable(u_eq[j], 1);
        plant.vector_field(t_s, &z, &u, &mut dz, &mut ws)?;
        for i in 0..n {
            b[(i, j)] = dz[i].coefficient(1);
        }
        u[j] = Jet::constant(u_eq[j]);
    }
    if !(a.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite()) && c_p.iter().all(|v| v.is_finite())) {
        if let Some(e) = plant.non_finite_entry(t_s, z_eq, u_eq) {
            return Err(e);
        }
        return Err(Error::Equations(EquationsError::InvalidEquations {
            key: "equilibrium_state".into(),
            message: "the plant's derivatives are not finite there".into(),
        }));
    }
    let names = plant.state_names();
    for i in (0..n).filter(|_| check_equilibrium) {
        // The rate at the equilibrium (the last evaluation had only an input perturbed: value unchanged).
        let residual = dz[i].value();
        let scale = 1.0
            + (0..n).map(|j| (a[(i, j)] * z_eq[j]).abs()).sum::<f64>()
            + (0..m).map(|j| (b[(i, j)] * u_eq[j]).abs()).sum::<f64>();
        if residual.abs() > 1e-8 * scale || residual.is_nan() {
            return Err(Error::Design(DesignError::NotAnEquilibrium {
                state: names.get(i).cloned().unwrap_or_else(|| format!("z{}", i + 1)),
                rate: residual,
            }));
        }
    }
    Ok(Linearization { a, b, c_p })
}

/// Exact time derivatives `p_o, p_o', .., p_o^(K)` of every tracked output along the plant's flow with the
/// input held, by Taylor-mode differentiation of the flow (one flow for all outputs): with
/// `z(tau) = sum_k z_k tau^k`, `z_(k+1) = f_k / (k + 1)` where `f_k` is the k-th Taylor coefficient of
/// `f(z(tau), u)`, and `p_o^(k) = k! h_o,k`. For `k < r_o` (the relative degree of output o) they do not
/// depend on the input: `p_o^(k) = L_f^k h_o`.
#[derive(Debug, Clone, Default)]
pub struct OutputDerivatives {
    z: Vec<Jet>,
    dz: Vec<Jet>,
    u: Vec<Jet>,
    perturbed: Vec<f64>,
    workspace: Workspace<Jet>,
    out: Vec<f64>,
    /// The first-order case (`order <= 1`, the loop's every sample): the state as duals along its rate.
    dual: Vec<Dual>,
    dual_workspace: Workspace<Dual>,
    rates: Vec<f64>,
    float_workspace: Workspace<f64>,
    dual_input: Vec<Dual>,
    dual_rates: Vec<Dual>,
}

/// Highest output derivative [`OutputDerivatives`] computes (the jets' capacity).
pub const MAX_OUTPUT_DERIVATIVE: usize = JET_CAPACITY - 1;

impl OutputDerivatives {
    /// The derivatives of all tracked outputs at state `z` with the inputs `u` held (`order <= 7`), laid out
    /// output by output: `out[o * (order + 1) + k] = p_o^(k)` (units of p_o per s^k). For one output,
    /// `[p, p', .., p^(order)]`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`relative_degree`) above [`MAX_OUTPUT_DERIVATIVE`]; the plant's errors.
    pub fn at<P: SmoothPlant>(&mut self, plant: &P, t_s: f64, z: &[f64], u: &[f64], order: usize) -> Result<&[f64]> {
        if order > MAX_OUTPUT_DERIVATIVE {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "relative_degree",
                value: order as f64,
                requirement: "output derivatives are computed up to order 7 (relative degree up to 7)",
            }));
        }
        if order <= 1 {
            return self.first_order(plant, t_s, z, u, order);
        }
        let n = z.len();
        self.z.clear();
        self.z.extend(z.iter().map(|&v| Jet::constant(v)));
        self.dz.resize(n, Jet::constant(0.0));
        self.u.clear();
        self.u.extend(u.iter().map(|&v| Jet::constant(v)));
        let u = &self.u;
        let pairs = plant.rate_pairs();
        if valid_pairs(pairs, n) {
            // q_(k+1) = v_k / (k + 1) for the pairs; the other states from f: order - 1 evaluations of f.
            for k in 0..order {
                for &(q, v) in pairs {
                    let value = self.z[v].coefficient(k) / (k + 1) as f64;
                    self.z[q].set_coefficient(k + 1, value);
                }
                if k + 1 < order {
                    plant.vector_field(t_s, &self.z, u, &mut self.dz, &mut self.workspace)?;
                    for i in (0..n).filter(|i| !pairs.iter().any(|p| p.0 == *i)) {
                        let value = self.dz[i].coefficient(k) / (k + 1) as f64;
                        self.z[i].set_coefficient(k + 1, value);
                    }
                }
            }
        } else {
            for k in 0..order {
                plant.vector_field(t_s, &self.z, u, &mut self.dz, &mut self.workspace)?;
                for i in 0..n {
                    let value = self.dz[i].coefficient(k) / (k + 1) as f64;
                    self.z[i].set_coefficient(k + 1, value);
                }
            }
        }
        self.out.clear();
        for o in 0..plant.output_dim() {
            let p = plant.tracked_output(o, &self.z, &mut self.workspace);
            let mut factorial = 1.0;
            for k in 0..=order {
                if k > 0 {
                    factorial *= k as f64;
                }
                self.out.push(factorial * p.coefficient(k));
            }
        }
        Ok(&self.out)
    }

    /// [`OutputDerivatives::at`] for `order <= 1` without jets: `p_o(z)` in f64 and `p_o' = Dh_o(z) z'` by one
    /// [`Dual`] evaluation along `z' = f(z, u)` (read from the rate pairs where the plant has them: no
    /// evaluation of f). The same numbers as the jets' (a first-order jet's operations are a dual's), except
    /// where a rate is 0 at a point where the output's slope is not finite (`sqrt(x)` at x = 0 at rest): the
    /// jet's derivative is 0/0 there, the dual's 0 (a constant direction stays constant).
    fn first_order<P: SmoothPlant>(
        &mut self,
        plant: &P,
        t_s: f64,
        z: &[f64],
        u: &[f64],
        order: usize,
    ) -> Result<&[f64]> {
        self.out.clear();
        let outputs = plant.output_dim();
        if order == 0 {
            for o in 0..outputs {
                self.out.push(plant.tracked_output(o, z, &mut self.float_workspace));
            }
            return Ok(&self.out);
        }
        let n = z.len();
        let pairs = plant.rate_pairs();
        self.dual.clear();
        if valid_pairs(pairs, n) {
            // The outputs depend on the paired coordinates only, whose rates are states.
            self.dual.extend(z.iter().map(|&v| Dual::constant(v)));
            for &(q, v) in pairs {
                self.dual[q].derivative = z[v];
            }
        } else {
            self.rates.resize(n, 0.0);
            plant.vector_field(t_s, z, u, &mut self.rates, &mut self.float_workspace)?;
            self.dual.extend(z.iter().zip(&self.rates).map(|(&v, &r)| Dual::new(v, r)));
        }
        for o in 0..outputs {
            let p = plant.tracked_output(o, &self.dual, &mut self.dual_workspace);
            self.out.push(p.value);
            self.out.push(p.derivative);
        }
        Ok(&self.out)
    }

    /// The decoupling (input gain) matrix of the redefined outputs at z,
    /// `D(z)_ij = d y_i' / d u_j = d p_i^(r_i) / d u_j = L_(g_j) L_f^(r_i - 1) h_i`, row-major into `d`
    /// (m x m, `relative_degrees` one per output): for relative degree 2 and outputs of rate-paired
    /// coordinates (mechanical plants) exactly, by duals (the tangent in u); otherwise central differences in
    /// u_j over `±1e-3 (1 + |u_j|)` (exact up to rounding for a plant affine in u). For one input, `d[0]` is
    /// `L_g L_f^(r-1) h`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`relative_degrees`) for a count other than the plant's outputs or `d`
    /// of the wrong size; as [`OutputDerivatives::at`].
    pub fn decoupling<P: SmoothPlant>(
        &mut self,
        plant: &P,
        t_s: f64,
        z: &[f64],
        u: &[f64],
        relative_degrees: &[usize],
        d: &mut [f64],
    ) -> Result<()> {
        let (m, outputs) = (u.len(), relative_degrees.len());
        if outputs != plant.output_dim() || d.len() != outputs * m {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "relative_degrees",
                value: outputs as f64,
                requirement: "one relative degree per tracked output, and an m x m decoupling matrix",
            }));
        }
        let n = z.len();
        let pairs = plant.rate_pairs();
        if relative_degrees.iter().all(|&r| r == 2) && valid_pairs(pairs, n) {
            return self.second_order_decoupling(plant, t_s, z, u, d);
        }
        let order = relative_degrees.iter().copied().max().unwrap_or(0);
        let mut perturbed = std::mem::take(&mut self.perturbed);
        perturbed.clear();
        perturbed.extend_from_slice(u);
        let mut result = Ok(());
        for j in 0..m {
            let delta = 1e-3 * (1.0 + u[j].abs());
            perturbed[j] = u[j] + delta;
            if let Err(e) = self.at(plant, t_s, z, &perturbed, order) {
                result = Err(e);
                break;
            }
            for (i, &r) in relative_degrees.iter().enumerate() {
                d[i * m + j] = self.out[i * (order + 1) + r];
            }
            perturbed[j] = u[j] - delta;
            if let Err(e) = self.at(plant, t_s, z, &perturbed, order) {
                result = Err(e);
                break;
            }
            for (i, &r) in relative_degrees.iter().enumerate() {
                d[i * m + j] = (d[i * m + j] - self.out[i * (order + 1) + r]) / (2.0 * delta);
            }
            perturbed[j] = u[j];
        }
        self.perturbed = perturbed;
        result
    }

    /// [`OutputDerivatives::decoupling`] for relative degree 2 and outputs of the rate-paired coordinates q
    /// only (mechanical plants), exactly: `p_i'' = D^2 h_i[q', q'] + Dh_i(q) q''` with `q'' = f_v(z, u)`, so
    /// `D_ij = Dh_i(q) df_v/du_j`: per input one dual evaluation of f along `u_j`, then one of each output
    /// along `df_v/du_j` (no jets, no differences).
    fn second_order_decoupling<P: SmoothPlant>(
        &mut self,
        plant: &P,
        t_s: f64,
        z: &[f64],
        u: &[f64],
        d: &mut [f64],
    ) -> Result<()> {
        let (n, m) = (z.len(), u.len());
        let pairs = plant.rate_pairs();
        let mut state = std::mem::take(&mut self.dual);
        let (mut input, mut rates) = (std::mem::take(&mut self.dual_input), std::mem::take(&mut self.dual_rates));
        input.clear();
        input.extend(u.iter().map(|&v| Dual::constant(v)));
        rates.resize(n, Dual::constant(0.0));
        let mut result = Ok(());
        for j in 0..m {
            state.clear();
            state.extend(z.iter().map(|&v| Dual::constant(v)));
            input[j].derivative = 1.0;
            if let Err(e) = plant.vector_field(t_s, &state, &input, &mut rates, &mut self.dual_workspace) {
                result = Err(e);
                break;
            }
            input[j].derivative = 0.0;
            for &(q, v) in pairs {
                state[q].derivative = rates[v].derivative;
            }
            for (i, row) in d.chunks_exact_mut(m).enumerate() {
                row[j] = plant.tracked_output(i, &state, &mut self.dual_workspace).derivative;
            }
        }
        (self.dual, self.dual_input, self.dual_rates) = (state, input, rates);
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::CartPoleParameters;
    use approx::assert_relative_eq;

    #[test]
    fn cart_pole_linearization_matches_the_closed_form() {
        let sigma = CartPoleParameters::PAPER;
        let lin = linearize(&sigma, &[0.0; 4], &[0.0]).unwrap();
        let (mc, mp, g, l) = (1.378, 0.051, 9.81, 0.352);
        assert_relative_eq!(lin.a[(1, 2)], -mp * g / mc, max_relative = 1e-14);
        assert_relative_eq!(lin.a[(3, 2)], (mc + mp) * g / (l * mc), max_relative = 1e-14);
        assert_relative_eq!(lin.b[(1, 0)], 1.0 / mc, max_relative = 1e-14);
        assert_relative_eq!(lin.b[(3, 0)], -1.0 / (l * mc), max_relative = 1e-14);
        assert_relative_eq!(lin.c_p[(0, 0)], 1.0);
        assert!(matches!(
            linearize(&sigma, &[0.0, 0.0, 0.3, 0.0], &[0.0]),
            Err(Error::Design(DesignError::NotAnEquilibrium { .. }))
        ));
    }

    /// The cart-pole without its rate pairs: the generic Taylor path.
    #[derive(Clone)]
    struct NoPairs(CartPoleParameters);

    impl SmoothPlant for NoPairs {
        fn state_dim(&self) -> usize {
            4
        }
        fn state_names(&self) -> Vec<String> {
            SmoothPlant::state_names(&self.0)
        }
        fn vector_field<S: Scalar>(&self, t: f64, z: &[S], u: &[S], dz: &mut [S], ws: &mut Workspace<S>) -> Result<()> {
            SmoothPlant::vector_field(&self.0, t, z, u, dz, ws)
        }
        fn tracked_output<S: Scalar>(&self, index: usize, z: &[S], ws: &mut Workspace<S>) -> S {
            SmoothPlant::tracked_output(&self.0, index, z, ws)
        }
    }

    #[test]
    fn the_rate_pair_shortcut_equals_the_generic_taylor_path() {
        let sigma = CartPoleParameters::PAPER;
        let (mut a, mut b) = (OutputDerivatives::default(), OutputDerivatives::default());
        for z in [[0.1, -0.2, 0.3, 0.4], [-0.5, 1.0, -0.2, 2.0]] {
            let fast = a.at(&sigma, 0.0, &z, &[0.3], 5).unwrap().to_vec();
            let slow = b.at(&NoPairs(sigma), 0.0, &z, &[0.3], 5).unwrap().to_vec();
            for (x, y) in fast.iter().zip(&slow) {
                assert_relative_eq!(x, y, max_relative = 1e-12, epsilon = 1e-12);
            }
        }
    }

    /// Orders 0 and 1 (duals, with and without rate pairs) are the first coefficients of the jets' order 2.
    #[test]
    fn the_first_order_path_equals_the_jets() {
        let sigma = CartPoleParameters::PAPER;
        let mut d = OutputDerivatives::default();
        for z in [[0.1, -0.2, 0.3, 0.4], [-0.5, 1.0, -0.2, 2.0]] {
            let jets = d.at(&sigma, 0.0, &z, &[0.3], 2).unwrap().to_vec();
            assert_eq!(d.at(&sigma, 0.0, &z, &[0.3], 0).unwrap(), &jets[..1]);
            assert_eq!(d.at(&sigma, 0.0, &z, &[0.3], 1).unwrap(), &jets[..2]);
            let jets = d.at(&NoPairs(sigma), 0.0, &z, &[0.3], 2).unwrap().to_vec();
            assert_eq!(d.at(&NoPairs(sigma), 0.0, &z, &[0.3], 1).unwrap(), &jets[..2]);
        }
        // A nonlinear output without rate pairs: p = sin(theta) x_c, p' along f.
        let spec =
            crate::system::EquationsSpec { outputs: vec!["sin(theta) * x".into()], ..EquationsSpec::cart_pole(&sigma) };
        let plant = EquationsPlant::new(&spec, "plant", false).unwrap();
        let z = [0.1, -0.2, 0.3, 0.4];
        let jets = d.at(&plant, 0.0, &z, &[0.3], 2).unwrap().to_vec();
        let duals = d.at(&plant, 0.0, &z, &[0.3], 1).unwrap().to_vec();
        assert_eq!(duals[0].to_bits(), jets[0].to_bits());
        assert_relative_eq!(duals[1], jets[1], max_relative = 1e-15);
        // z = [x, theta, x', theta'] in the equations' order.
        assert_relative_eq!(duals[1], (-0.2f64).cos() * 0.4 * 0.1 + (-0.2f64).sin() * 0.3, max_relative = 1e-14);
    }

    /// The exact decoupling of relative degree 2 (duals) against the central differences of the jets' path,
    /// for the cart-pole and a plant whose output is nonlinear in its coordinates.
    #[test]
    fn the_second_order_decoupling_equals_the_differences() {
        let sigma = CartPoleParameters::PAPER;
        let spec = crate::system::EquationsSpec {
            outputs: vec!["x + 0.2 * sin(theta)".into()],
            ..EquationsSpec::cart_pole(&sigma)
        };
        let plant = EquationsPlant::new(&spec, "plant", false).unwrap();
        assert!(!plant.rate_pairs().is_empty());
        let mut d = OutputDerivatives::default();
        for z in [[0.1, -0.2, 0.3, 0.4], [-0.5, 1.0, -0.2, 2.0]] {
            let (mut exact, mut differences) = ([0.0], [0.0]);
            d.decoupling(&sigma, 0.0, &z, &[0.3], &[2], &mut exact).unwrap();
            d.decoupling(&NoPairs(sigma), 0.0, &z, &[0.3], &[2], &mut differences).unwrap();
            assert_relative_eq!(exact[0], differences[0], max_relative = 1e-9);
            d.decoupling(&plant, 0.0, &z, &[0.3], &[2], &mut exact).unwrap();
            // p = x + 0.2 sin(theta) (z = [x, theta, x', theta'] in the equations' order):
            // D = (1 - 0.2 cos(theta) cos(theta) / l) / (m_c + m_p sin^2 theta).
            let (s, c) = z[1].sin_cos();
            let want = (1.0 - 0.2 * c * c / 0.352) / (1.378 + 0.051 * s * s);
            assert_relative_eq!(exact[0], want, max_relative = 1e-12);
        }
    }

    #[test]
    fn output_derivatives_are_exact_along_the_flow() {
        // p = x_c: p' = x_c', p'' = x_c'' of eq. (2), p''' by a finite difference of p'' along the flow.
        let sigma = CartPoleParameters::PAPER;
        let z = [0.1, -0.2, 0.3, 0.4];
        let u = 0.7;
        let mut d = OutputDerivatives::default();
        let got = d.at(&sigma, 0.0, &z, &[u], 3).unwrap().to_vec();
        let zv = nalgebra::Vector4::from(z);
        let f = sigma.vector_field(&zv, u);
        assert_relative_eq!(got[0], 0.1);
        assert_relative_eq!(got[1], -0.2);
        assert_relative_eq!(got[2], f[1], max_relative = 1e-13);
        let h = 1e-6;
        let fp = sigma.vector_field(&(zv + f * h), u);
        let fm = sigma.vector_field(&(zv - f * h), u);
        assert_relative_eq!(got[3], (fp[1] - fm[1]) / (2.0 * h), max_relative = 1e-7);
        // The input gain of p'' is 1 / (m_c + m_p sin^2 theta).
        let mut g = [0.0];
        d.decoupling(&sigma, 0.0, &z, &[u], &[2], &mut g).unwrap();
        assert_relative_eq!(g[0], 1.0 / (1.378 + 0.051 * 0.3f64.sin().powi(2)), max_relative = 1e-9);
    }
}
