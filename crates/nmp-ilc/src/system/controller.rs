//! The general design applied to a nonlinear square plant (m inputs, m tracked outputs; m = 1 the
//! single-input case): `u = u_eq + K (z - z_eq) + v` with K (m x n) of [`LinearDesign`] on the nominal
//! model's linearization, and the redefined outputs `y_i(z) = sum_k a_ik p_i^(k)(z)` from the exact Lie
//! derivatives of the nominal model.

use crate::error::{DesignError, InputError, RunError};
use nalgebra::DMatrix;
use num_complex::Complex64;

use super::linearization::{Linearization, OutputDerivatives, linearize};
use super::smooth_plant::{SmoothPlant, Workspace};
use crate::error::{Error, Result};
use crate::linear::{DesignSpec, LinearDesign, SquareDesignSpec};
use crate::scalar::{Dual, Jet};

/// The controller side of a general plant: the nominal model, its equilibrium, its linearization and
/// design, and what the loop evaluates at every sample (the control and the redefined outputs).
///
/// Units: z, u, p in the model's own units; `v` and `u` in input units; `y_i` in units of `p_i / s^(r_i-1)`
/// (the output polynomial is monic in the highest derivative).
#[derive(Debug, Clone)]
pub struct GeneralController<M> {
    model: M,
    equilibrium_state: Vec<f64>,
    equilibrium_input: Vec<f64>,
    equilibrium_output: Vec<f64>,
    linearization: Linearization,
    design: LinearDesign,
    /// K row-major (m x n).
    gain: Vec<f64>,
    relative_degrees: Vec<usize>,
    /// Per output `[a_i0, .., a_i(r_i-2), 1]`.
    coefficients: Vec<Vec<f64>>,
    derivatives: OutputDerivatives,
    decoupling: Vec<f64>,
    /// Whether the feedback is linear in the model's feedback coordinates phi(z) (else in z - z_eq).
    feedback_coordinates: bool,
    /// phi(z) of the current sample.
    phi: Vec<f64>,
    /// The highest output derivative the redefined outputs need, `max r_i - 1`.
    order: usize,
    /// Whether the model's rate pairs give the outputs' rates (`order == 1` then needs no evaluation of f).
    rate_pairs: bool,
    /// The state as duals along its rates, for `order == 1`.
    dual: Vec<Dual>,
    /// Per output `[-a_i0 p_i(z_eq), a_i0, a_i1]` when every output has relative degree 2 and the model has
    /// rate pairs (the outputs from one dual evaluation, [`first_order_outputs_fixed`]); empty otherwise.
    first_order: Vec<[f64; 3]>,
    dual_workspace: Workspace<Dual>,
}

impl<M: SmoothPlant> GeneralController<M> {
    /// The single-input controller: linearizes `model` at `(equilibrium_state, equilibrium_input)` and
    /// designs K for the redefined output with roots `output_poles` (r - 1 of them; empty: r - 1 roots at
    /// `-c0` must be given by the caller) and the learning-map pole `rho` [1/s] ([`LinearDesign::new`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`equilibrium_input`) if not finite; [`Error::NotAnEquilibrium`](crate::DesignError::NotAnEquilibrium); the
    /// design's errors ([`LinearDesign::new`]); the model's errors.
    pub fn new(
        model: M,
        equilibrium_state: Vec<f64>,
        equilibrium_input: f64,
        output_poles: &[Complex64],
        rho: f64,
    ) -> Result<Self> {
        crate::error::finite("equilibrium_input", equilibrium_input)?;
        let linearization = linearize(&model, &equilibrium_state, &[equilibrium_input])?;
        let spec = DesignSpec { output_poles: output_poles.to_vec(), rho };
        let design = LinearDesign::new(&linearization.a, &linearization.b, &linearization.c_p, &spec)?;
        Self::with_design(model, equilibrium_state, vec![equilibrium_input], linearization, design)
    }

    /// The square controller (m inputs, m tracked outputs): linearizes `model` at
    /// `(equilibrium_state, equilibrium_input)` (m values) and designs K (m x n) with, per tracked output i,
    /// the `r_i - 1` roots `output_poles[i]` of its output polynomial and the learning-map pole `rho` [1/s]
    /// ([`LinearDesign::square`]). For m = 1 the design equals [`GeneralController::new`]'s.
    ///
    /// # Errors
    /// [`Error::TooManyInputs`](crate::DesignError::TooManyInputs) for more than [`crate::MAX_CHANNELS`] inputs; [`Error::InvalidParameter`](crate::InputError::InvalidParameter)
    /// (`equilibrium_input`) for a non-finite value; [`Error::NotAnEquilibrium`](crate::DesignError::NotAnEquilibrium);
    /// [`Error::InvalidEquations`](crate::EquationsError::InvalidEquations) for an input of the wrong length; the design's errors
    /// ([`Error::NonSquarePlant`](crate::DesignError::NonSquarePlant), [`Error::SingularDecoupling`](crate::DesignError::SingularDecoupling), ...); the model's errors.
    pub fn square(
        model: M,
        equilibrium_state: Vec<f64>,
        equilibrium_input: Vec<f64>,
        output_poles: &[Vec<Complex64>],
        rho: f64,
    ) -> Result<Self> {
        let m = model.input_dim().max(equilibrium_input.len());
        if m > crate::learning::MAX_CHANNELS {
            return Err(Error::Design(DesignError::TooManyInputs { inputs: m, max: crate::learning::MAX_CHANNELS }));
        }
        for &u in &equilibrium_input {
            crate::error::finite("equilibrium_input", u)?;
        }
        let linearization = linearize(&model, &equilibrium_state, &equilibrium_input)?;
        let spec = SquareDesignSpec { output_poles: output_poles.to_vec(), rho };
        let design = LinearDesign::square(&linearization.a, &linearization.b, &linearization.c_p, &spec)?;
        Self::with_design(model, equilibrium_state, equilibrium_input, linearization, design)
    }

    fn with_design(
        model: M,
        equilibrium_state: Vec<f64>,
        equilibrium_input: Vec<f64>,
        linearization: Linearization,
        design: LinearDesign,
    ) -> Result<Self> {
        let feedback_coordinates = model.has_feedback_coordinates();
        // K_phi = K_z Dphi(z_eq)^-1: the same linearization at z_eq in the plant's feedback coordinates.
        let k = if feedback_coordinates {
            design.gains() * feedback_coordinates_inverse_jacobian(&model, &equilibrium_state)?
        } else {
            design.gains().clone()
        };
        let k = &k;
        let gain: Vec<f64> = (0..k.nrows()).flat_map(|i| (0..k.ncols()).map(move |j| k[(i, j)])).collect();
        let coefficients: Vec<Vec<f64>> = design
            .output_coefficient_lists()
            .iter()
            .map(|a| {
                let mut a = a.clone();
                a.push(1.0);
                a
            })
            .collect();
        let relative_degrees = design.relative_degrees().to_vec();
        let mut ws = Workspace::<f64>::default();
        let equilibrium_output: Vec<f64> =
            (0..model.output_dim()).map(|o| model.tracked_output(o, &equilibrium_state, &mut ws)).collect();
        let m = equilibrium_input.len();
        let n = equilibrium_state.len();
        let order = relative_degrees.iter().copied().max().unwrap_or(1).saturating_sub(1);
        let rate_pairs = super::smooth_plant::valid_pairs(model.rate_pairs(), n);
        let first_order = if order == 1 && rate_pairs && coefficients.iter().all(|a| a.len() == 2) {
            coefficients.iter().zip(&equilibrium_output).map(|(a, &p)| [-a[0] * p, a[0], a[1]]).collect()
        } else {
            Vec::new()
        };
        let mut controller = Self {
            model,
            equilibrium_state,
            equilibrium_input,
            equilibrium_output,
            linearization,
            design,
            gain,
            relative_degrees,
            coefficients,
            derivatives: OutputDerivatives::default(),
            decoupling: vec![0.0; m * m],
            feedback_coordinates,
            phi: vec![0.0; n],
            order,
            rate_pairs,
            dual: Vec::new(),
            first_order,
            dual_workspace: Workspace::default(),
        };
        // Grow every buffer of the per-sample evaluations once (the loop's step then never allocates). Best
        // effort: what these evaluations would refuse (a relative degree above 7 for the check, a model not
        // defined at u_eq +- the check's step) is refused by the loop, where it matters, not by the design.
        let (z_eq, u_eq) = (controller.equilibrium_state.clone(), controller.equilibrium_input.clone());
        let mut y = vec![0.0; controller.outputs()];
        let _ = controller.outputs_at(&z_eq, &mut y.clone(), Some(&mut y));
        let _ = controller.decoupling_at(&z_eq, &u_eq);
        Ok(controller)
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

    /// m, the number of inputs (equal to the number of tracked outputs).
    pub fn inputs(&self) -> usize {
        self.equilibrium_input.len()
    }

    /// m, the number of tracked (and redefined) outputs.
    pub fn outputs(&self) -> usize {
        self.coefficients.len()
    }

    /// z_eq.
    pub fn equilibrium_state(&self) -> &[f64] {
        &self.equilibrium_state
    }

    /// u_eq (m values, input units).
    pub fn equilibrium_input(&self) -> &[f64] {
        &self.equilibrium_input
    }

    /// `p_i(z_eq)` per tracked output: the references are about these.
    pub fn equilibrium_outputs(&self) -> &[f64] {
        &self.equilibrium_output
    }

    /// The relative degrees `r_i`, one per tracked output.
    pub fn relative_degrees(&self) -> &[usize] {
        &self.relative_degrees
    }

    /// `[a_i0, .., a_i(r_i-2), 1]` of output i: `y_i = sum_k a_ik p_i^(k)`.
    pub fn output_coefficients(&self, output: usize) -> &[f64] {
        &self.coefficients[output]
    }

    /// The feedback gain as [`GeneralController::control`] applies it, row-major m x n: K_z on z - z_eq, or
    /// K_phi = K_z Dphi(z_eq)^-1 on the model's feedback coordinates phi(z). K_z itself is
    /// [`GeneralController::gains`].
    pub fn gain(&self) -> &[f64] {
        &self.gain
    }

    /// K_z as a matrix (m x n), on z - z_eq: the design's gain.
    pub fn gains(&self) -> &DMatrix<f64> {
        self.design.gains()
    }

    /// `u = u_eq + K (z - z_eq) + v` into `u` (m values; `v` m values), or `u = u_eq + K_phi phi(z) + v` when
    /// the model has feedback coordinates ([`SmoothPlant::feedback_coordinates`]).
    #[inline(always)]
    pub fn control(&mut self, z: &[f64], v: &[f64], u: &mut [f64]) {
        macro_rules! fixed {
            ($($n:literal)*) => {
                match (z.len(), self.equilibrium_state.len()) {
                    $(($n, $n) => {
                        if let (Ok(z), Ok(z_eq)) = (<&[f64; $n]>::try_from(z), <&[f64; $n]>::try_from(&self.equilibrium_state[..])) {
                            return control_fixed::<M, $n>(&self.model, &self.gain, z, z_eq, &self.equilibrium_input, self.feedback_coordinates, v, u);
                        }
                    })*
                    _ => {}
                }
            };
        }
        fixed!(1 2 3 4 5 6 7 8);
        self.control_slices(z, v, u);
    }

    /// [`GeneralController::control`] on slices (any number of states; the same arithmetic as
    /// [`control_fixed`]).
    fn control_slices(&mut self, z: &[f64], v: &[f64], u: &mut [f64]) {
        let n = self.equilibrium_state.len();
        if self.feedback_coordinates {
            self.model.feedback_coordinates(z, &self.equilibrium_state, &mut self.phi);
            for (i, ((ui, vi), ue)) in u.iter_mut().zip(v).zip(&self.equilibrium_input).enumerate() {
                let mut acc = ue + vi;
                for (k, p) in self.gain[i * n..(i + 1) * n].iter().zip(&self.phi) {
                    acc += k * p;
                }
                *ui = acc;
            }
            return;
        }
        for (i, ((ui, vi), ue)) in u.iter_mut().zip(v).zip(&self.equilibrium_input).enumerate() {
            let mut acc = ue + vi;
            for ((k, zi), ze) in self.gain[i * n..(i + 1) * n].iter().zip(z).zip(&self.equilibrium_state) {
                acc += k * (zi - ze);
            }
            *ui = acc;
        }
    }

    /// The redefined outputs `y_i(z) = sum_(k < r_i) a_ik p_i^(k)(z)` into `y` (m values) with the exact Lie
    /// derivatives of the nominal model and `p_i^(0) = p_i(z) - p_i(z_eq)`.
    ///
    /// # Errors
    /// The model's errors (a singular mass matrix).
    pub fn redefined_outputs(&mut self, z: &[f64], y: &mut [f64]) -> Result<()> {
        self.outputs_at(z, y, None)
    }

    /// [`GeneralController::redefined_outputs`] into `y`, and the tracked outputs `p_i(z)` into `tracked` when
    /// given (m values each). With the model's rate pairs and relative degrees up to 2 (mechanical plants),
    /// `p_i` and `p_i'` come from one [`Dual`] evaluation of each output (no jets, no evaluation of f): the
    /// same numbers as [`OutputDerivatives::at`].
    ///
    /// # Errors
    /// The model's errors (a singular mass matrix).
    #[inline(always)]
    pub fn outputs_at(&mut self, z: &[f64], y: &mut [f64], tracked: Option<&mut [f64]>) -> Result<()> {
        if !self.first_order.is_empty() {
            macro_rules! fixed {
                ($($n:literal)*) => {
                    match z.len() {
                        $($n => if let Ok(z) = <&[f64; $n]>::try_from(z) {
                            first_order_outputs_fixed::<M, $n>(&self.model, &self.first_order, &mut self.dual_workspace, z, y, tracked);
                            return Ok(());
                        },)*
                        _ => {}
                    }
                };
            }
            fixed!(1 2 3 4 5 6 7 8);
        }
        self.outputs_slices(z, y, tracked)
    }

    /// [`GeneralController::outputs_at`] on slices (any number of states; for `order == 1` with rate pairs
    /// the same arithmetic as [`first_order_outputs_fixed`]).
    fn outputs_slices(&mut self, z: &[f64], y: &mut [f64], mut tracked: Option<&mut [f64]>) -> Result<()> {
        let order = self.order;
        // Every output of relative degree 2 (a relative degree 1 beside them would have no a_i1).
        if order == 1 && self.rate_pairs && self.coefficients.iter().all(|a| a.len() == 2) {
            // On the stack for up to 8 states.
            let mut stack = [Dual::new(0.0, 0.0); 8];
            let dual = if z.len() <= stack.len() {
                &mut stack[..z.len()]
            } else {
                self.dual.resize(z.len(), Dual::new(0.0, 0.0));
                &mut self.dual[..]
            };
            for (d, &v) in dual.iter_mut().zip(z) {
                *d = Dual::new(v, 0.0);
            }
            for &(q, v) in self.model.rate_pairs() {
                dual[q].derivative = z[v];
            }
            for (i, (yi, a)) in y.iter_mut().zip(&self.coefficients).enumerate() {
                let p = self.model.tracked_output(i, dual, &mut self.dual_workspace);
                *yi = -a[0] * self.equilibrium_output[i] + a[0] * p.value + a[1] * p.derivative;
                if let Some(t) = tracked.as_deref_mut() {
                    t[i] = p.value;
                }
            }
            return Ok(());
        }
        let d = self.derivatives.at(&self.model, 0.0, z, &self.equilibrium_input, order)?;
        for (i, (yi, a)) in y.iter_mut().zip(&self.coefficients).enumerate() {
            let mut acc = -a[0] * self.equilibrium_output[i];
            for (a, p) in a.iter().zip(&d[i * (order + 1)..]) {
                acc += a * p;
            }
            *yi = acc;
            if let Some(t) = tracked.as_deref_mut() {
                t[i] = d[i * (order + 1)];
            }
        }
        Ok(())
    }

    /// The decoupling (input gain) matrix of y at `(z, u)`, `D(z)_ij = L_(g_j) L_f^(r_i-1) h_i` of the
    /// nominal model, row-major m x m (the design's `D = C_y B` at the equilibrium; b0 for m = 1).
    ///
    /// # Errors
    /// The model's errors.
    pub fn decoupling_at(&mut self, z: &[f64], u: &[f64]) -> Result<&[f64]> {
        let mut d = std::mem::take(&mut self.decoupling);
        let result = self.derivatives.decoupling(&self.model, 0.0, z, u, &self.relative_degrees, &mut d);
        self.decoupling = d;
        result.map(|()| self.decoupling.as_slice())
    }

    /// The desired redefined output of output i, `y_d,i = sum_k a_ik p_d,i^(k)`, from
    /// `[p_d,i, p_d,i', .., p_d,i^(r_i-1)]` (about the equilibrium output).
    pub fn desired_output(&self, output: usize, reference_derivatives: &[f64]) -> f64 {
        self.coefficients[output].iter().zip(reference_derivatives).map(|(a, p)| a * p).sum()
    }

    /// Checks the nominal decoupling matrix at z keeps its design: for m = 1 the input gain has the sign of
    /// b0 and at least `1e-6 |b0|`; for m > 1 `det D(z)` has the sign of the design's `det D` and at least
    /// `1e-6 |det D|`.
    ///
    /// # Errors
    /// [`Error::RelativeDegreeLost`](crate::RunError::RelativeDegreeLost) (m = 1), [`Error::DecouplingLost`](crate::RunError::DecouplingLost) (m > 1); the model's errors.
    pub fn check_decoupling(&mut self, t_s: f64, z: &[f64], u: &[f64]) -> Result<()> {
        let m = self.inputs();
        if m == 1 {
            let b0 = self.design.b0();
            let gain = self.decoupling_at(z, u)?[0];
            if gain * b0.signum() <= 1e-6 * b0.abs() || gain.is_nan() {
                return Err(Error::Run(RunError::RelativeDegreeLost { t_s, gain, nominal: b0 }));
            }
            return Ok(());
        }
        let nominal = self.design.decoupling().determinant();
        let d = self.decoupling_at(z, u)?;
        let determinant = DMatrix::from_row_slice(m, m, d).determinant();
        if determinant * nominal.signum() <= 1e-6 * nominal.abs() || determinant.is_nan() {
            return Err(Error::Run(RunError::DecouplingLost { t_s, determinant, nominal }));
        }
        Ok(())
    }
}

/// [`GeneralController::control`] for `N` states on arrays (the loops unrolled, no bounds checks): per input i,
/// `u_i = (u_eq,i + v_i) + sum_j K_ij c_j` accumulated in j order, `c = phi(z)` or `z - z_eq`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn control_fixed<M: SmoothPlant, const N: usize>(
    model: &M,
    gain: &[f64],
    z: &[f64; N],
    z_eq: &[f64; N],
    equilibrium_input: &[f64],
    feedback_coordinates: bool,
    v: &[f64],
    u: &mut [f64],
) {
    let mut c = [0.0; N];
    if feedback_coordinates {
        model.feedback_coordinates(z, z_eq, &mut c);
    } else {
        for ((c, zi), ze) in c.iter_mut().zip(z).zip(z_eq) {
            *c = zi - ze;
        }
    }
    if let ([ui], [vi], [ue], Some(row)) = (&mut *u, v, equilibrium_input, gain.first_chunk::<N>()) {
        // One input: the same sum, without the loop over the rows.
        let mut acc = ue + vi;
        for (k, p) in row.iter().zip(&c) {
            acc += k * p;
        }
        *ui = acc;
        return;
    }
    for ((ui, vi), (ue, row)) in u.iter_mut().zip(v).zip(equilibrium_input.iter().zip(gain.chunks_exact(N))) {
        let mut acc = ue + vi;
        for (k, p) in row.iter().zip(&c) {
            acc += k * p;
        }
        *ui = acc;
    }
}

/// [`GeneralController::outputs_at`] for `N` states when every output has relative degree 2 and the model has
/// rate pairs: `y_i = -a_i0 p_i(z_eq) + a_i0 p_i + a_i1 p_i'` from one [`Dual`] evaluation of each output along
/// the rates (`first_order[i] = [-a_i0 p_i(z_eq), a_i0, a_i1]`).
#[inline(always)]
fn first_order_outputs_fixed<M: SmoothPlant, const N: usize>(
    model: &M,
    first_order: &[[f64; 3]],
    workspace: &mut Workspace<Dual>,
    z: &[f64; N],
    y: &mut [f64],
    mut tracked: Option<&mut [f64]>,
) {
    let mut dual = z.map(|v| Dual::new(v, 0.0));
    for &(q, v) in model.rate_pairs() {
        dual[q].derivative = z[v];
    }
    if let ([yi], [[c, a0, a1]]) = (&mut *y, first_order) {
        // One output: the same arithmetic, without the loop.
        let p = model.tracked_output(0, &dual, workspace);
        *yi = c + a0 * p.value + a1 * p.derivative;
        if let Some(t) = tracked {
            t[0] = p.value;
        }
        return;
    }
    for (i, (yi, &[c, a0, a1])) in y.iter_mut().zip(first_order).enumerate() {
        let p = model.tracked_output(i, &dual, workspace);
        *yi = c + a0 * p.value + a1 * p.derivative;
        if let Some(t) = tracked.as_deref_mut() {
            t[i] = p.value;
        }
    }
}

/// `Dphi(z_eq)^-1` of the model's feedback coordinates, exactly (one jet per state); refuses a phi that does
/// not vanish at z_eq or whose Jacobian there is singular.
fn feedback_coordinates_inverse_jacobian<M: SmoothPlant>(model: &M, z_eq: &[f64]) -> Result<DMatrix<f64>> {
    let n = z_eq.len();
    let mut z: Vec<Jet> = z_eq.iter().map(|&v| Jet::constant(v)).collect();
    let mut phi = vec![Jet::constant(0.0); n];
    let mut jacobian = DMatrix::zeros(n, n);
    for j in 0..n {
        z[j] = Jet::variable(z_eq[j], 1);
        model.feedback_coordinates(&z, z_eq, &mut phi);
        for i in 0..n {
            jacobian[(i, j)] = phi[i].coefficient(1);
        }
        z[j] = Jet::constant(z_eq[j]);
    }
    model.feedback_coordinates(&z, z_eq, &mut phi);
    let scale = jacobian.norm().max(1.0) * z_eq.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
    let off = |x: f64| x.is_nan() || x.abs() > 1e-12 * scale;
    if let Some(i) = (0..n).find(|&i| off(phi[i].coefficient(0))) {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "feedback_coordinates",
            value: phi[i].coefficient(0),
            requirement: "phi(z_eq) must be 0: the feedback coordinates vanish at the equilibrium",
        }));
    }
    let singular = jacobian.clone().singular_values();
    let rcond = singular.min() / singular.max();
    jacobian.try_inverse().filter(|inv| inv.iter().all(|x| x.is_finite()) && rcond > 1e-12).ok_or(Error::Input(
        InputError::InvalidParameter {
            name: "feedback_coordinates",
            value: rcond,
            requirement: "Dphi(z_eq) must be regular (reciprocal condition number above 1e-12)",
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::{EquationsForm, EquationsPlant, EquationsSpec};

    /// `x_i' = -x_i + u_i`, i = 1 ..= m, each output x_i.
    fn diagonal(m: usize) -> EquationsPlant {
        let states: Vec<String> = (1..=m).map(|i| format!("x{i}")).collect();
        let spec = EquationsSpec {
            form: EquationsForm::FirstOrder {
                states: states.clone(),
                derivatives: (1..=m).map(|i| format!("-x{i} + u{i}")).collect(),
            },
            parameters: Vec::new(),
            disturbance: None,
            inputs: (1..=m).map(|i| format!("u{i}")).collect(),
            outputs: states,
            output_names: Vec::new(),
            excursion: Vec::new(),
        };
        EquationsPlant::new(&spec, "model", false).unwrap()
    }

    #[test]
    fn more_inputs_than_channels_are_refused_at_the_design() {
        let m = crate::MAX_CHANNELS;
        assert!(GeneralController::square(diagonal(m), vec![0.0; m], vec![0.0; m], &vec![vec![]; m], 2.0).is_ok());
        let m = m + 1;
        let err =
            GeneralController::square(diagonal(m), vec![0.0; m], vec![0.0; m], &vec![vec![]; m], 2.0).unwrap_err();
        assert!(matches!(err, Error::Design(DesignError::TooManyInputs { inputs: 9, max: 8 })), "{err}");
        assert!(err.to_string().contains("9 inputs") && err.to_string().contains("at most 8"), "{err}");
    }

    /// The fixed-size kernels [`GeneralController::control`] and [`GeneralController::outputs_at`] dispatch
    /// to give the same bits as the slice versions they replace for up to 8 states: the cart-pole in its
    /// feedback coordinates and in `z - z_eq` (about a non-zero equilibrium input).
    #[test]
    fn the_fixed_size_kernels_equal_the_slice_versions() {
        let sigma = crate::plant::CartPoleParameters::PAPER;
        let model = crate::system::CartPoleModel::new(sigma, 10.0).unwrap();
        let poles = [num_complex::Complex64::new(-10.0, 0.0)];
        let mut phi = GeneralController::new(model, vec![0.0; 4], 0.0, &poles, 10.0).unwrap();
        let mut plain = GeneralController::new(sigma, vec![0.0; 4], 0.0, &poles, 10.0).unwrap();
        assert!(!phi.first_order.is_empty() && !plain.first_order.is_empty());
        for z in [[0.1, -0.2, 0.3, 0.4], [-0.5, 1.0, -0.2, 2.0], [1e-3, 7.0, -0.9, -3.5]] {
            for c in [&mut phi as &mut dyn Kernels, &mut plain] {
                let (fast, slow) = c.both(&z, &[0.37]);
                assert_eq!(fast.map(f64::to_bits), slow.map(f64::to_bits), "{z:?}");
            }
        }
    }

    /// Both evaluations of a controller: `[u, y, p]` by the dispatching methods and by the slice versions.
    trait Kernels {
        fn both(&mut self, z: &[f64], v: &[f64]) -> ([f64; 3], [f64; 3]);
    }

    impl<M: SmoothPlant> Kernels for GeneralController<M> {
        fn both(&mut self, z: &[f64], v: &[f64]) -> ([f64; 3], [f64; 3]) {
            let (mut u, mut y, mut p) = ([0.0], [0.0], [0.0]);
            self.control(z, v, &mut u);
            self.outputs_at(z, &mut y, Some(&mut p)).unwrap();
            let fast = [u[0], y[0], p[0]];
            self.control_slices(z, v, &mut u);
            self.outputs_slices(z, &mut y, Some(&mut p)).unwrap();
            (fast, [u[0], y[0], p[0]])
        }
    }

    /// `x' = -x + u`, output x, with feedback coordinates `phi(x) = a (x - x_eq) + b (x - x_eq)^2 + c`.
    #[derive(Debug, Clone)]
    struct Curved {
        a: f64,
        b: f64,
        c: f64,
    }

    impl SmoothPlant for Curved {
        fn state_dim(&self) -> usize {
            1
        }
        fn state_names(&self) -> Vec<String> {
            vec!["x".into()]
        }
        fn vector_field<S: Scalar>(
            &self,
            _t: f64,
            z: &[S],
            u: &[S],
            dz: &mut [S],
            _w: &mut Workspace<S>,
        ) -> Result<()> {
            dz[0] = -z[0] + u[0];
            Ok(())
        }
        fn tracked_output<S: Scalar>(&self, _i: usize, z: &[S], _w: &mut Workspace<S>) -> S {
            z[0]
        }
        fn has_feedback_coordinates(&self) -> bool {
            true
        }
        fn feedback_coordinates<S: Scalar>(&self, z: &[S], z_eq: &[f64], out: &mut [S]) {
            let d = z[0] - S::constant(z_eq[0]);
            out[0] = S::constant(self.a) * d + S::constant(self.b) * d * d + S::constant(self.c);
        }
    }

    use crate::scalar::Scalar;

    /// K_phi = K_z / phi'(x_eq), so that the feedback's linearization is the design's; the control is linear
    /// in phi; a phi that does not vanish at the equilibrium or whose Jacobian is singular is refused.
    #[test]
    fn feedback_coordinates_keep_the_designs_linearization_and_bad_ones_are_refused() {
        let poles: [num_complex::Complex64; 0] = [];
        let model = Curved { a: 2.0, b: 0.5, c: 0.0 };
        let mut c = GeneralController::new(model, vec![0.3], 0.3, &poles, 4.0).unwrap();
        let k_z = c.gains()[(0, 0)];
        assert!((c.gain()[0] - k_z / 2.0).abs() <= 1e-15 * k_z.abs(), "{} vs {k_z}", c.gain()[0]);
        let mut u = [0.0];
        c.control(&[0.3 + 0.1], &[0.25], &mut u);
        let phi = 2.0 * 0.1 + 0.5 * 0.1 * 0.1;
        assert!((u[0] - (0.3 + 0.25 + k_z / 2.0 * phi)).abs() <= 1e-14, "{}", u[0]);
        let offset = GeneralController::new(Curved { a: 2.0, b: 0.5, c: 1e-3 }, vec![0.3], 0.3, &poles, 4.0);
        let err = offset.unwrap_err().to_string();
        assert!(err.contains("feedback_coordinates") && err.contains("phi(z_eq) must be 0"), "{err}");
        let flat = GeneralController::new(Curved { a: 0.0, b: 0.5, c: 0.0 }, vec![0.3], 0.3, &poles, 4.0);
        let err = flat.unwrap_err().to_string();
        assert!(err.contains("Dphi(z_eq) must be regular"), "{err}");
    }
}
