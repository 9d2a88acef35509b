//! The [`Plant`] trait: the true dynamics of a single-input plant, as the simulation integrates them.

use nalgebra::SVector;

use super::coulomb::CoulombState;

/// A single-input plant with `N` states, integrated by [`crate::simulation`].
pub trait Plant<const N: usize> {
    /// The vector field `z' = f(t, z, u)` of the true plant, including any disturbance and friction.
    fn derivative(&self, t_s: f64, z: &SVector<f64, N>, u: f64) -> SVector<f64, N>;

    /// One integration step of `step_s` from `(t_s, z)` with the input `u` held. `contact` is the state
    /// of a Coulomb contact (its mode and buffers), carried from step to step by the simulation (plants without one ignore
    /// it). The default is one RK4 step of [`Plant::derivative`]; a plant with exact Coulomb friction
    /// integrates the switched system instead ([`switched_coulomb_step`](super::switched_coulomb_step)).
    #[inline]
    fn advance(
        &self,
        t_s: f64,
        z: &SVector<f64, N>,
        u: f64,
        step_s: f64,
        contact: &mut CoulombState,
    ) -> SVector<f64, N> {
        let _ = contact;
        crate::simulation::rk4_step(|t, z| self.derivative(t, z, u), t_s, z, step_s)
    }

    /// The physical output to track (cart position `x_c` \[m\] for the cart-pole).
    fn tracked_output(&self, z: &SVector<f64, N>) -> f64;

    /// Name and unit of [`Plant::excursion`], for messages (e.g. `theta [rad]`).
    fn excursion_name(&self) -> &'static str;

    /// The quantity whose magnitude must stay below the design-region limit (`theta` \[rad\] for the
    /// cart-pole: the linearization (7) and the transform (5) hold near upright).
    fn excursion(&self, z: &SVector<f64, N>) -> f64;
}
