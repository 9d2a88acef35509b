//! General square plants (m inputs, m tracked outputs; m = 1 the paper's case) given by their equations of
//! motion (the paper's method generalised).
//!
//! A plant is its vector field `z' = f(t, z, u)` and its tracked output `p = h(z)`, written once, generic
//! over the [`Scalar`](crate::scalar::Scalar) so that every derivative the design needs is exact (Taylor-mode automatic
//! differentiation with [`Jet`](crate::scalar::Jet)): the linearization `A = df/dz`, `B = df/du`, `C_p = dh/dz` at the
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

mod cart_pole;
mod closed_loop;
mod controller;
mod equations;
mod equations_coulomb;
mod experiment;
mod linearization;
mod smooth_plant;

pub use cart_pole::CartPoleModel;
pub use closed_loop::{GeneralClosedLoop, SampledGeneralFeedback, SimulatedSmoothPlant};
pub use controller::GeneralController;
pub use equations::{EquationsForm, EquationsPlant, EquationsSpec};
pub use experiment::GeneralExperiment;
pub use linearization::{Linearization, MAX_OUTPUT_DERIVATIVE, OutputDerivatives, linearize, linearize_at};
pub use smooth_plant::{SmoothPlant, Workspace};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::{DesignError, Error, Result};
    use crate::plant::CartPoleParameters;
    use crate::scalar::Scalar;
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
