//! Exact derivatives of a [`SmoothPlant`]: its linearization at an equilibrium ([`linearize`]) and the
//! derivatives of its tracked outputs along the vector field ([`OutputDerivatives`]).

use crate::error::{DesignError, EquationsError, InputError};
use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::scalar::{Dual, JET_CAPACITY, Jet, Scalar};

use super::smooth_plant::{SmoothPlant, Workspace, valid_pairs};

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
