//! [`SmoothPlant`]: the trait a general plant implements (its dynamics, generic over the [`Scalar`]), and
//! the scratch buffers ([`Workspace`]) it evaluates them in.

use crate::error::{Error, Result};
use crate::scalar::Scalar;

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
/// [`Jet`](crate::scalar::Jet)s to differentiate.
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
