//! The inverted pendulum on a cart, eq. (2).

use nalgebra::SVector;

use super::coulomb::{CoulombContact, CoulombState, switched_coulomb_step};
use super::disturbance::{Friction, InputDisturbance};
use super::dynamics::Plant;
use crate::error::{Result, in_range};

/// Physical parameters sigma = [m_c, m_p, g, l] (1b), unchecked; [`CartPoleParameters::validate`] checks them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleParameters {
    /// Cart mass m_c \[kg\].
    pub cart_mass_kg: f64,
    /// Pendulum (point) mass m_p \[kg\].
    pub pendulum_mass_kg: f64,
    /// Gravity g [m/s^2].
    pub gravity_m_s2: f64,
    /// Pendulum length l \[m\] (pivot to mass).
    pub pendulum_length_m: f64,
}

impl CartPoleParameters {
    /// The paper's values (Section 4): m_c 1.378 kg, m_p 0.051 kg, g 9.81 m/s^2, l 0.352 m.
    pub const PAPER: Self =
        Self { cart_mass_kg: 1.378, pendulum_mass_kg: 0.051, gravity_m_s2: 9.81, pendulum_length_m: 0.352 };

    /// The admissible range of every parameter, `[1e-6, 1e6]` in its unit (kg, m/s^2, m): far beyond any
    /// physical cart-pole, narrow enough that the design and the simulation stay in floating-point range.
    pub const RANGE: (f64, f64) = (1e-6, 1e6);

    /// Checks every parameter is finite and within [`CartPoleParameters::RANGE`].
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`](crate::InputError::InvalidParameter) naming the first bad parameter.
    pub fn validate(&self) -> Result<Self> {
        let (lo, hi) = Self::RANGE;
        in_range("cart_mass_kg", self.cart_mass_kg, lo, hi, "must be in [1e-6, 1e6] kg")?;
        in_range("pendulum_mass_kg", self.pendulum_mass_kg, lo, hi, "must be in [1e-6, 1e6] kg")?;
        in_range("gravity_m_s2", self.gravity_m_s2, lo, hi, "must be in [1e-6, 1e6] m/s^2")?;
        in_range("pendulum_length_m", self.pendulum_length_m, lo, hi, "must be in [1e-6, 1e6] m")?;
        Ok(*self)
    }

    /// q1 = sqrt(g/l) [1/s], the unstable eigenvalue of the zero dynamics (8f).
    pub fn q1(&self) -> f64 {
        (self.gravity_m_s2 / self.pendulum_length_m).sqrt()
    }

    /// These parameters with m_c, m_p, l scaled by the given ratios (g unchanged).
    pub fn scaled(&self, cart_mass_ratio: f64, pendulum_mass_ratio: f64, pendulum_length_ratio: f64) -> Self {
        Self {
            cart_mass_kg: self.cart_mass_kg * cart_mass_ratio,
            pendulum_mass_kg: self.pendulum_mass_kg * pendulum_mass_ratio,
            gravity_m_s2: self.gravity_m_s2,
            pendulum_length_m: self.pendulum_length_m * pendulum_length_ratio,
        }
    }

    /// The frictionless, undisturbed vector field of eq. (2), z = [x_c, x_c', theta, theta'], with
    /// `force_n` the total horizontal force on the cart.
    ///
    /// `M(z) = m_c + m_p sin^2 theta`,
    /// `x_c'' = (-m_p g sin(theta) cos(theta) + m_p l theta'^2 sin(theta) + F) / M`,
    /// `theta'' = ((m_c + m_p) g/l sin(theta) - m_p theta'^2 sin(theta) cos(theta) - F cos(theta)/l) / M`.
    #[inline]
    pub fn vector_field(&self, z: &SVector<f64, 4>, force_n: f64) -> SVector<f64, 4> {
        let (m_c, m_p, g, l) = (self.cart_mass_kg, self.pendulum_mass_kg, self.gravity_m_s2, self.pendulum_length_m);
        let (s, c) = z[2].sin_cos();
        let w2 = z[3] * z[3];
        let inv_m = 1.0 / (m_c + m_p * s * s);
        let x_acc = (-m_p * g * s * c + m_p * l * w2 * s + force_n) * inv_m;
        let th_acc = ((m_c + m_p) * g / l * s - m_p * w2 * s * c - force_n * c / l) * inv_m;
        SVector::<f64, 4>::new(z[1], x_acc, z[3], th_acc)
    }

    /// The dynamics with the cart held at rest (x_c' = 0, x_c'' = 0): the pendulum on a fixed pivot, and
    /// the horizontal force on the cart that holds it there.
    ///
    /// From the Lagrangian `L = (m_c + m_p) x'^2 / 2 + m_p l x' theta' cos(theta) + m_p l^2 theta'^2 / 2
    /// - m_p g l cos(theta)`, the Euler-Lagrange equations are
    /// `(m_c + m_p) x'' + m_p l (theta'' cos(theta) - theta'^2 sin(theta)) = F` and
    /// `x'' cos(theta) + l theta'' = g sin(theta)`. With `x'' = 0` the second gives
    /// `theta'' = (g / l) sin(theta)` and the first the force that keeps the cart at rest,
    /// `F_hold = m_p l (theta'' cos(theta) - theta'^2 sin(theta)) = m_p g sin(theta) cos(theta) - m_p l theta'^2 sin(theta)`.
    /// Returns `(theta'', F_hold)`; with the total force `F = F_hold`, [`CartPoleParameters::vector_field`]
    /// gives `x'' = 0` and the same theta''.
    #[inline]
    pub fn held_cart(&self, z: &SVector<f64, 4>) -> (f64, f64) {
        let (m_p, g, l) = (self.pendulum_mass_kg, self.gravity_m_s2, self.pendulum_length_m);
        let (s, c) = z[2].sin_cos();
        (g / l * s, m_p * g * s * c - m_p * l * z[3] * z[3] * s)
    }

    /// Total mechanical energy \[J\] of the frictionless plant (kinetic + potential, zero at theta = pi/2):
    /// `T = (m_c + m_p) x'^2 / 2 + m_p l x' theta' cos(theta) + m_p l^2 theta'^2 / 2`, `V = m_p g l cos(theta)`.
    /// Conserved by eq. (2) when the force is zero: an independent check of (2).
    pub fn energy_j(&self, z: &SVector<f64, 4>) -> f64 {
        let (m_c, m_p, g, l) = (self.cart_mass_kg, self.pendulum_mass_kg, self.gravity_m_s2, self.pendulum_length_m);
        let (x_dot, th, th_dot) = (z[1], z[2], z[3]);
        0.5 * (m_c + m_p) * x_dot * x_dot
            + m_p * l * x_dot * th_dot * th.cos()
            + 0.5 * m_p * l * l * th_dot * th_dot
            + m_p * g * l * th.cos()
    }
}

/// The parameter combinations of eq. (2), each computed once as the vector field would compute it (the same
/// bits): `M(z) = m_c + m_p sin^2 theta`, `x_c'' = (-m_p g sin cos + m_p l theta'^2 sin + F) / M`,
/// `theta'' = ((m_c + m_p) g / l sin - m_p theta'^2 sin cos - F cos / l) / M`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Eq2Terms {
    /// m_c.
    pub cart_mass: f64,
    /// m_p.
    pub pendulum_mass: f64,
    /// -m_p g.
    pub minus_pendulum_weight: f64,
    /// m_p l.
    pub pendulum_moment: f64,
    /// (m_c + m_p) g / l.
    pub gravity_term: f64,
    /// l.
    pub length: f64,
}

impl Eq2Terms {
    /// The terms of `sigma`.
    #[inline(always)]
    pub(crate) fn new(sigma: &CartPoleParameters) -> Self {
        let (m_c, m_p, g, l) =
            (sigma.cart_mass_kg, sigma.pendulum_mass_kg, sigma.gravity_m_s2, sigma.pendulum_length_m);
        Self {
            cart_mass: m_c,
            pendulum_mass: m_p,
            minus_pendulum_weight: -m_p * g,
            pendulum_moment: m_p * l,
            gravity_term: (m_c + m_p) * g / l,
            length: l,
        }
    }
}

/// The true cart-pole plant: parameters, input disturbance and friction (Fig. 9).
/// The force on the cart is `u + d(t) - F_fr(x_c')`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPole {
    parameters: CartPoleParameters,
    disturbance: InputDisturbance,
    friction: Friction,
    /// Whether d(t) or F_fr act at all (false: the force on the cart is u, checked once, not at every stage).
    forced: bool,
    /// Whether the exact Coulomb friction makes it a switched system ([`Friction::is_switched`], checked once).
    switched: bool,
    /// Eq. (2)'s parameter combinations, computed once.
    terms: Eq2Terms,
}

impl CartPole {
    /// A cart-pole with the given (checked) parameters, disturbance and friction.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`](crate::InputError::InvalidParameter) if a parameter is not finite and > 0.
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::{CartPole, CartPoleParameters, Friction, InputDisturbance, Plant};
    /// use nalgebra::Vector4;
    /// let plant = CartPole::new(CartPoleParameters::PAPER, InputDisturbance::NONE, Friction::NONE)?;
    /// // Upright at rest is an equilibrium.
    /// assert_eq!(plant.derivative(0.0, &Vector4::zeros(), 0.0), Vector4::zeros());
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn new(parameters: CartPoleParameters, disturbance: InputDisturbance, friction: Friction) -> Result<Self> {
        let forced =
            disturbance.amplitude_n() != 0.0 || friction.coulomb_n() != 0.0 || friction.viscous_n_s_per_m() != 0.0;
        let switched = friction.is_switched();
        let parameters = parameters.validate()?;
        Ok(Self { parameters, disturbance, friction, forced, switched, terms: Eq2Terms::new(&parameters) })
    }

    /// Eq. (2)'s parameter combinations.
    #[inline]
    pub(crate) fn terms(&self) -> &Eq2Terms {
        &self.terms
    }

    /// The physical parameters.
    pub fn parameters(&self) -> &CartPoleParameters {
        &self.parameters
    }

    /// The input disturbance.
    pub fn disturbance(&self) -> &InputDisturbance {
        &self.disturbance
    }

    /// The friction model.
    pub fn friction(&self) -> &Friction {
        &self.friction
    }

    /// Whether a disturbance or a friction acts (the force on the cart is more than u).
    #[inline]
    pub fn is_forced(&self) -> bool {
        self.forced
    }

    /// Whether it is integrated as a switched system (exact Coulomb friction, [`Friction::is_switched`]).
    #[inline]
    pub fn is_switched(&self) -> bool {
        self.switched
    }
}

impl Plant<4> for CartPole {
    #[inline]
    fn derivative(&self, t_s: f64, z: &SVector<f64, 4>, u: f64) -> SVector<f64, 4> {
        let force = u + self.disturbance.force_n(t_s) - self.friction.force_n(z[1]);
        self.parameters.vector_field(z, force)
    }

    /// With exact Coulomb friction under [`crate::FrictionModel::Switched`], the switched system
    /// ([`switched_coulomb_step`] through [`CoulombContact`]); otherwise one RK4 step of the vector field.
    #[inline]
    fn advance(
        &self,
        t_s: f64,
        z: &SVector<f64, 4>,
        u: f64,
        step_s: f64,
        contact: &mut CoulombState,
    ) -> SVector<f64, 4> {
        if self.friction.is_switched() {
            let mut next = *z;
            switched_coulomb_step(self, t_s, next.as_mut_slice(), &[u], step_s, contact);
            next
        } else {
            crate::simulation::rk4_step(|t, z| self.derivative(t, z, u), t_s, z, step_s)
        }
    }

    fn tracked_output(&self, z: &SVector<f64, 4>) -> f64 {
        z[0]
    }

    fn excursion_name(&self) -> &'static str {
        "theta [rad]"
    }

    fn excursion(&self, z: &SVector<f64, 4>) -> f64 {
        z[2]
    }
}

/// The cart's Coulomb contact: v = x_c', kinetic friction `F_c s + b v` while sliding, the pendulum on a
/// held cart while stuck ([`CartPoleParameters::held_cart`]).
impl CoulombContact for CartPole {
    fn velocity_index(&self) -> usize {
        1
    }

    fn coulomb_level_n(&self) -> f64 {
        self.friction.coulomb_n()
    }

    #[inline]
    fn sliding_derivative(&self, t_s: f64, z: &[f64], u: &[f64], sign: f64, dz: &mut [f64]) {
        let z = SVector::<f64, 4>::from_column_slice(z);
        let friction = self.friction.coulomb_n() * sign + self.friction.viscous_n_s_per_m() * z[1];
        dz.copy_from_slice(
            self.parameters.vector_field(&z, u[0] + self.disturbance.force_n(t_s) - friction).as_slice(),
        );
    }

    #[inline]
    fn stuck_derivative(&self, _t_s: f64, z: &[f64], _u: &[f64], dz: &mut [f64]) {
        let z = SVector::<f64, 4>::from_column_slice(z);
        dz.copy_from_slice(&[0.0, 0.0, z[3], self.parameters.held_cart(&z).0]);
    }

    /// `R = u + d(t) - F_hold(theta, theta')`: the friction force that makes the total force on the cart
    /// `u + d - R` equal to the holding force (the viscous term is 0 at rest).
    #[inline]
    fn holding_force_n(&self, t_s: f64, z: &[f64], u: &[f64]) -> f64 {
        u[0] + self.disturbance.force_n(t_s) - self.parameters.held_cart(&SVector::<f64, 4>::from_column_slice(z)).1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Vector4;

    /// Eq. (2) against the Lagrangian by hand: (m_c + m_p) x'' + m_p l (theta'' cos - theta'^2 sin) = F and
    /// x'' cos(theta) + l theta'' = g sin(theta).
    #[test]
    fn eq2_satisfies_the_euler_lagrange_equations() {
        let p = CartPoleParameters::PAPER;
        for &(th, thd, f) in &[(0.3, -1.2, 2.0), (-1.0, 0.5, -3.0), (2.5, 4.0, 0.7)] {
            let z = Vector4::new(0.1, 0.4, th, thd);
            let dz = p.vector_field(&z, f);
            let (xa, ta) = (dz[1], dz[3]);
            let (m_c, m_p, g, l) = (p.cart_mass_kg, p.pendulum_mass_kg, p.gravity_m_s2, p.pendulum_length_m);
            let r1 = (m_c + m_p) * xa + m_p * l * (ta * th.cos() - thd * thd * th.sin()) - f;
            let r2 = xa * th.cos() + l * ta - g * th.sin();
            assert!(r1.abs() < 1e-12 && r2.abs() < 1e-12, "residuals {r1} {r2}");
        }
    }

    #[test]
    fn rejects_a_negative_mass() {
        let p = CartPoleParameters { cart_mass_kg: -1.0, ..CartPoleParameters::PAPER };
        let e = CartPole::new(p, InputDisturbance::NONE, Friction::NONE).unwrap_err();
        assert!(e.to_string().contains("cart_mass_kg = -1"), "{e}");
    }

    #[test]
    fn friction_and_disturbance_enter_as_force_on_the_cart() {
        let p = CartPoleParameters::PAPER;
        let plant = CartPole::new(p, InputDisturbance::sine(0.5, 1.0).unwrap(), Friction::new(0.5, 0.05, 0.0).unwrap())
            .unwrap();
        let z = Vector4::new(0.0, 1.0, 0.2, 0.0);
        let t = 0.25; // d = 0.5
        let expected = p.vector_field(&z, 1.0 + 0.5 - (0.5 + 0.05));
        assert_relative_eq!(plant.derivative(t, &z, 1.0), expected, epsilon = 1e-12);
    }
}
