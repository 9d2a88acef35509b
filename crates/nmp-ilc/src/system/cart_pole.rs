//! The cart-pole of eq. (2) as a [`SmoothPlant`], written in Rust: the general path's oracle and the
//! "plant written in Rust" of the benchmarks. z = [x_c, x_c', theta, theta'].

use super::smooth_plant::{SmoothPlant, Workspace};
use crate::design::StateFeedback;
use crate::error::Result;
use crate::model_inverse::ModelInverse;
use crate::normal_form::{CartPoleNormalForm, NormalForm};
use crate::plant::{CartPole, CartPoleParameters, CoulombState, Eq2Terms, switched_coulomb_step};
use crate::reference::PeriodicReference;
use crate::scalar::Scalar;
use num_complex::Complex64;

/// Eq. (2) with the total horizontal force `force` on the cart, generic over the scalar, from the parameter
/// combinations `k` (inlined into the RK4 stages: one length check up front, no bounds checks after it).
#[inline(always)]
fn eq2<S: Scalar>(k: &Eq2Terms, z: &[S], force: S, dz: &mut [S]) {
    let (Some(&[_, z1, z2, z3]), Some([d0, d1, d2, d3])) = (z.first_chunk::<4>(), dz.first_chunk_mut::<4>()) else {
        panic!("the cart-pole has 4 states: z has {}, dz {}", z.len(), dz.len());
    };
    let c = |v: f64| S::constant(v);
    let (s, co) = z2.sin_cos();
    let w2 = z3 * z3;
    let inv_m = S::constant(1.0) / (c(k.cart_mass) + c(k.pendulum_mass) * s * s);
    *d0 = z1;
    *d1 = (c(k.minus_pendulum_weight) * s * co + c(k.pendulum_moment) * w2 * s + force) * inv_m;
    *d2 = z3;
    *d3 = (c(k.gravity_term) * s - c(k.pendulum_mass) * w2 * s * co - force * co / c(k.length)) * inv_m;
}

const NAMES: [&str; 4] = ["x_c", "x_c_dot", "theta", "theta_dot"];

/// x_c' and theta' are the rates of x_c and theta.
const RATE_PAIRS: [(usize, usize); 2] = [(0, 1), (2, 3)];

/// The state, names, tracked output (x_c), excursion (|theta|) and rate pairs that every cart-pole of eq. (2)
/// shares (`SmoothPlant` items; the impls differ in their forces and feedback coordinates).
macro_rules! cart_pole_state {
    () => {
        fn state_dim(&self) -> usize {
            4
        }

        fn state_names(&self) -> Vec<String> {
            NAMES.iter().map(|s| s.to_string()).collect()
        }
    };
}

/// As `cart_pole_state`: the output side.
macro_rules! cart_pole_output {
    () => {
        fn tracked_output<S: Scalar>(&self, _index: usize, z: &[S], _ws: &mut Workspace<S>) -> S {
            z[0]
        }

        fn excursion(&self, z: &[f64], _ws: &mut Workspace<f64>) -> f64 {
            z[2].abs()
        }

        fn excursion_name(&self) -> String {
            "theta [rad]".to_string()
        }

        fn rate_pairs(&self) -> &[(usize, usize)] {
            &RATE_PAIRS
        }
    };
}

/// The frictionless, undisturbed eq. (2): the nominal model.
impl SmoothPlant for CartPoleParameters {
    cart_pole_state!();

    #[inline(always)]
    fn vector_field<S: Scalar>(&self, _t_s: f64, z: &[S], u: &[S], dz: &mut [S], _ws: &mut Workspace<S>) -> Result<()> {
        eq2(&Eq2Terms::new(self), z, u[0], dz);
        Ok(())
    }

    cart_pole_output!();
}

/// Eq. (2) with the input disturbance d(t) and the friction of Fig. 9: `F = u + d(t) - F_fr(x_c')`.
impl SmoothPlant for CartPole {
    cart_pole_state!();

    #[inline(always)]
    fn vector_field<S: Scalar>(&self, t_s: f64, z: &[S], u: &[S], dz: &mut [S], _ws: &mut Workspace<S>) -> Result<()> {
        if !self.is_forced() {
            // F = u: d(t) = 0 and no friction (the same arithmetic as below but the additions of zeros).
            eq2(self.terms(), z, u[0], dz);
            return Ok(());
        }
        let fr = self.friction();
        let mut force = u[0] + S::constant(self.disturbance().force_n(t_s));
        if fr.coulomb_n() != 0.0 || fr.viscous_n_s_per_m() != 0.0 {
            let v = z[1];
            let coulomb =
                if fr.smoothing_m_s() > 0.0 { (v / S::constant(fr.smoothing_m_s())).tanh() } else { v.sign() };
            force -= S::constant(fr.coulomb_n()) * coulomb + S::constant(fr.viscous_n_s_per_m()) * v;
        }
        eq2(self.terms(), z, force, dz);
        Ok(())
    }

    cart_pole_output!();

    /// Exact Coulomb friction (`FrictionModel::Switched`): the switched system of [`switched_coulomb_step`],
    /// as the paper's own simulation integrates it; the vector field (sgn at the RK4 stages) otherwise.
    #[inline]
    fn switched_step(
        &self,
        t_s: f64,
        z: &mut [f64],
        u: &[f64],
        step_s: f64,
        contact: &mut CoulombState,
        _workspace: &mut Workspace<f64>,
    ) -> bool {
        if !self.is_switched() || z.len() != 4 || u.len() != 1 {
            return false;
        }
        switched_coulomb_step(self, t_s, z, u, step_s, contact);
        true
    }
}

/// The cart-pole of eq. (2) as the controller's nominal model in the paper's coordinates: the state feedback
/// is linear in `x = xTz(z) = xTw wTz(z)` of (5) for the output pole `-c0`
/// ([`SmoothPlant::feedback_coordinates`]), which makes the general controller's feedback the paper's (15):
/// `u = K_phi xTz(z) + v` with `K_phi = K_z DxTz(0)^-1 = K` of (15) to rounding.
///
/// ```
/// use nmp_ilc::{CartPoleModel, CartPoleParameters, GeneralController};
/// use num_complex::Complex64;
/// let model = CartPoleModel::new(CartPoleParameters::PAPER, 10.0)?;
/// let c = GeneralController::new(model, vec![0.0; 4], 0.0, &[Complex64::new(-10.0, 0.0)], 10.0)?;
/// // K on x of (15), as printed in the README: [-42.11, 244.02, -0.269, 35.16].
/// assert!((c.gain()[0] + 42.109).abs() < 1e-3 && (c.gain()[3] - 35.155).abs() < 1e-3);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleModel {
    normal_form: CartPoleNormalForm,
}

impl CartPoleModel {
    /// The nominal cart-pole with the feedback coordinates of the output pole `-c0` [1/s].
    ///
    /// # Errors
    /// As [`CartPoleNormalForm::new`] (c0 = q1 makes xTw singular).
    pub fn new(parameters: CartPoleParameters, c0: f64) -> Result<Self> {
        Ok(Self { normal_form: CartPoleNormalForm::new(parameters, c0)? })
    }

    /// The nominal parameters.
    pub fn parameters(&self) -> &CartPoleParameters {
        self.normal_form.parameters()
    }

    /// The closed-form normal form (5)-(8) of these coordinates.
    pub fn normal_form(&self) -> &CartPoleNormalForm {
        &self.normal_form
    }
}

impl SmoothPlant for CartPoleModel {
    cart_pole_state!();

    #[inline(always)]
    fn vector_field<S: Scalar>(&self, _t_s: f64, z: &[S], u: &[S], dz: &mut [S], _ws: &mut Workspace<S>) -> Result<()> {
        eq2(&Eq2Terms::new(self.parameters()), z, u[0], dz);
        Ok(())
    }

    cart_pole_output!();

    fn has_feedback_coordinates(&self) -> bool {
        true
    }

    /// (18) by [`ModelInverse`] on the closed-form normal form under the paper's design (15), for the design
    /// these coordinates are made for: the origin and the one output pole `-c0`.
    fn periodic_model_inverse(
        &self,
        equilibrium_state: &[f64],
        output_poles: &[Vec<Complex64>],
        rho: f64,
        reference: &PeriodicReference,
        step_s: f64,
    ) -> Option<Result<Vec<f64>>> {
        let own = [vec![Complex64::new(-self.normal_form.c0(), 0.0)]];
        if equilibrium_state.iter().any(|&v| v != 0.0) || output_poles != own {
            return None;
        }
        let inverse = || -> Result<Vec<f64>> {
            let design = StateFeedback::new(&self.normal_form.linearization(), rho)?;
            Ok(ModelInverse::new(&self.normal_form, &design, reference, step_s)?.feedforward())
        };
        Some(inverse())
    }

    /// `x = xTw wTz(z)` of (5) with `wTz(z) = [c0 x_c + x_c', x_c, theta, x_c' cos(theta) + l theta']`, in the
    /// order of operations of [`CartPoleNormalForm::to_normal`](crate::NormalForm::to_normal) (the matrix
    /// product column by column). The equilibrium is the origin (z_eq is not used).
    #[inline(always)]
    fn feedback_coordinates<S: Scalar>(&self, z: &[S], _z_eq: &[f64], out: &mut [S]) {
        let (Some(&[z0, z1, z2, z3]), Some(out)) = (z.first_chunk::<4>(), out.first_chunk_mut::<4>()) else {
            panic!("the cart-pole has 4 states: z has {}, phi {}", z.len(), out.len());
        };
        let nf = &self.normal_form;
        let (c0, l) = (S::constant(nf.c0()), S::constant(self.parameters().pendulum_length_m));
        let w = [c0 * z0 + z1, z0, z2, z1 * z2.cos() + l * z3];
        let m = nf.x_t_w();
        for (i, o) in out.iter_mut().enumerate() {
            let mut acc = S::constant(m[(i, 0)]) * w[0];
            for (j, &wj) in w.iter().enumerate().skip(1) {
                acc += S::constant(m[(i, j)]) * wj;
            }
            *o = acc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Friction, InputDisturbance, Plant};
    use approx::assert_relative_eq;
    use nalgebra::Vector4;

    #[test]
    fn generic_eq2_equals_the_hand_written_one() {
        let plant = CartPole::new(
            CartPoleParameters::PAPER,
            InputDisturbance::sine(0.5, 1.0).unwrap(),
            Friction::new(0.5, 0.05, 0.0).unwrap(),
        )
        .unwrap();
        let mut ws = Workspace::default();
        for (i, z) in [[0.1, -0.2, 0.3, 0.4], [0.0, 0.3, -0.5, 1.0], [1.0, -0.01, 0.05, -2.0]].iter().enumerate() {
            let t = 0.37 * i as f64;
            let mut dz = [0.0; 4];
            plant.vector_field(t, z, &[1.3], &mut dz, &mut ws).unwrap();
            let want = Plant::derivative(&plant, t, &Vector4::from(*z), 1.3);
            for k in 0..4 {
                assert_relative_eq!(dz[k], want[k], max_relative = 1e-14, epsilon = 1e-15);
            }
        }
    }
}
