//! The cart-pole in normal form: wTz (5a), xTw (5b, corrected; see ERRATA), xTz (5c), and (8e)-(8l).

use crate::error::DesignError;
use nalgebra::{Matrix4, SVector, Vector4};

use super::model::{NormalForm, NormalFormLinearization};
use crate::error::{Error, Result};
use crate::linear::RATE_RANGE;
use crate::plant::CartPoleParameters;

/// The blocks of A (8a) for the cart-pole, in closed form (corrected (8h)-(8k)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleBlocks {
    /// a0 = c0 (8e).
    pub a0: f64,
    /// s1 = -(m_p/m_c) q1 (8h, corrected).
    pub s1: f64,
    /// S2 = [(m_p/m_c) q1, c0 (1 + m_p/m_c) - c0^3 l / g] (8i, corrected).
    pub s2: [f64; 2],
    /// p1 = -q1^2 / (2 (c0 + q1)) (8j, corrected).
    pub p1: f64,
    /// q1 = sqrt(g/l) (8f).
    pub q1: f64,
    /// P2 = [-g / (2 l (c0 - q1)), g c0 / (l c0^2 - g)] (8k, corrected).
    pub p2: [f64; 2],
    /// Q2 = diag(-q1, -c0) (8g).
    pub q2: [f64; 2],
    /// b0 = b(0) = 1/m_c.
    pub b0: f64,
}

/// The cart-pole model in normal form for parameters sigma and output constant c0 (4).
///
/// # Example
/// ```
/// use nmp_ilc::{CartPoleNormalForm, CartPoleParameters, NormalForm};
/// use nalgebra::Vector4;
/// let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0)?;
/// let z = Vector4::new(0.13, -0.13, -0.1, 0.2);
/// let back = nf.from_normal(&nf.to_normal(&z));
/// assert!((back - z).norm() < 1e-12);
/// assert!((nf.output(&z) - (10.0 * 0.13 - 0.13)).abs() < 1e-12);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleNormalForm {
    parameters: CartPoleParameters,
    c0: f64,
    x_t_w: Matrix4<f64>,
    w_t_x: Matrix4<f64>,
}

impl CartPoleNormalForm {
    /// The normal form for parameters `parameters` and output constant `c0` [1/s].
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) for a parameter outside [`CartPoleParameters::RANGE`] or c0 outside
    /// [`RATE_RANGE`]; [`Error::SingularTransform`](crate::DesignError::SingularTransform) when
    /// `l c0^2 = g` (c0 = q1), where xTw (5b) is singular.
    pub fn new(parameters: CartPoleParameters, c0: f64) -> Result<Self> {
        let p = parameters.validate()?;
        crate::error::in_range("c0", c0, RATE_RANGE.0, RATE_RANGE.1, "must be in [1e-6, 1e6] 1/s")?;
        let (g, l) = (p.gravity_m_s2, p.pendulum_length_m);
        let gap = l * c0 * c0 - g;
        if gap.abs() <= 1e-9 * g {
            return Err(Error::Design(DesignError::SingularTransform { c0, q1: p.q1(), gap }));
        }
        let x_t_w = x_t_w(&p, c0);
        let w_t_x = x_t_w.try_inverse().ok_or(Error::Design(DesignError::SingularTransform { c0, q1: p.q1(), gap }))?;
        Ok(Self { parameters: p, c0, x_t_w, w_t_x })
    }

    /// The parameters sigma this model is built on.
    pub fn parameters(&self) -> &CartPoleParameters {
        &self.parameters
    }

    /// The output constant c0 [1/s] of (4).
    pub fn c0(&self) -> f64 {
        self.c0
    }

    /// The matrix xTw (5b).
    pub fn x_t_w(&self) -> &Matrix4<f64> {
        &self.x_t_w
    }

    /// w = wTz(z) (5a): `[c0 x_c + x_c', x_c, theta, x_c' cos(theta) + l theta']`.
    #[inline]
    pub fn w_from_z(&self, z: &Vector4<f64>) -> Vector4<f64> {
        let l = self.parameters.pendulum_length_m;
        Vector4::new(self.c0 * z[0] + z[1], z[0], z[2], z[1] * z[2].cos() + l * z[3])
    }

    /// z = wTz^{-1}(w): `x_c = w2`, `x_c' = w1 - c0 w2`, `theta = w3`, `theta' = (w4 - x_c' cos w3) / l`.
    #[inline]
    pub fn z_from_w(&self, w: &Vector4<f64>) -> Vector4<f64> {
        let l = self.parameters.pendulum_length_m;
        let x_dot = w[0] - self.c0 * w[1];
        Vector4::new(w[1], x_dot, w[2], (w[3] - x_dot * w[2].cos()) / l)
    }

    /// The Jacobian D(wTz)(z), analytic.
    pub fn w_jacobian(&self, z: &Vector4<f64>) -> Matrix4<f64> {
        let l = self.parameters.pendulum_length_m;
        let (s, c) = z[2].sin_cos();
        Matrix4::new(
            self.c0,
            1.0,
            0.0,
            0.0, //
            1.0,
            0.0,
            0.0,
            0.0, //
            0.0,
            0.0,
            1.0,
            0.0, //
            0.0,
            c,
            -z[1] * s,
            l,
        )
    }

    /// The Jacobian D(xTz)(z) = xTw D(wTz)(z), analytic.
    pub fn jacobian(&self, z: &Vector4<f64>) -> Matrix4<f64> {
        self.x_t_w * self.w_jacobian(z)
    }

    /// The input gain of the output equation, b(x) = 1 / M(z) = 1 / (m_c + m_p sin^2 theta) (6b).
    pub fn input_gain(&self, z: &Vector4<f64>) -> f64 {
        let s = z[2].sin();
        1.0 / (self.parameters.cart_mass_kg + self.parameters.pendulum_mass_kg * s * s)
    }

    /// The blocks of A (8e)-(8l), in closed form.
    pub fn blocks(&self) -> CartPoleBlocks {
        let p = &self.parameters;
        let (g, l, c0) = (p.gravity_m_s2, p.pendulum_length_m, self.c0);
        let q1 = p.q1();
        let mu = p.pendulum_mass_kg / p.cart_mass_kg;
        CartPoleBlocks {
            a0: c0,
            s1: -mu * q1,
            s2: [mu * q1, c0 * (1.0 + mu) - c0.powi(3) * l / g],
            p1: -q1 * q1 / (2.0 * (c0 + q1)),
            q1,
            p2: [-g / (2.0 * l * (c0 - q1)), g * c0 / (l * c0 * c0 - g)],
            q2: [-q1, -c0],
            b0: 1.0 / p.cart_mass_kg,
        }
    }
}

/// xTw (5b), corrected: rows 2-4 are left eigenvectors (eigenvalues +q1, -q1, -c0) of the linearized zero
/// dynamics in (w2, w3, w4). Row 2's first entry `c0 (sqrt(g l) c0 - g) / (2 (l c0^2 - g))` is written in
/// its equivalent form `c0 q1 / (2 (c0 + q1))`, which has no removable singularity at c0 = q1.
fn x_t_w(p: &CartPoleParameters, c0: f64) -> Matrix4<f64> {
    let (g, l) = (p.gravity_m_s2, p.pendulum_length_m);
    let q1 = p.q1();
    let sgl = (g * l).sqrt();
    let den = l * c0 * c0 - g;
    Matrix4::new(
        1.0,
        0.0,
        0.0,
        0.0, //
        0.0,
        c0 * q1 / (2.0 * (c0 + q1)),
        sgl / 2.0,
        0.5, //
        0.0,
        -c0 * (sgl * c0 + g) / (2.0 * den),
        -sgl / 2.0,
        0.5, //
        0.0,
        g * c0 / den,
        0.0,
        0.0,
    )
}

impl NormalForm<4> for CartPoleNormalForm {
    #[inline]
    fn to_normal(&self, z: &SVector<f64, 4>) -> SVector<f64, 4> {
        self.x_t_w * self.w_from_z(z)
    }

    fn from_normal(&self, x: &SVector<f64, 4>) -> SVector<f64, 4> {
        self.z_from_w(&(self.w_t_x * x))
    }

    #[inline]
    fn output(&self, z: &SVector<f64, 4>) -> f64 {
        self.c0 * z[0] + z[1]
    }

    fn desired_output(&self, position: f64, velocity: f64) -> f64 {
        self.c0 * position + velocity
    }

    fn desired_output_rate(&self, velocity: f64, acceleration: f64) -> f64 {
        self.c0 * velocity + acceleration
    }

    fn vector_field(&self, x: &SVector<f64, 4>, u: f64) -> SVector<f64, 4> {
        let z = self.from_normal(x);
        self.jacobian(&z) * self.parameters.vector_field(&z, u)
    }

    fn linearization(&self) -> NormalFormLinearization<4> {
        let b = self.blocks();
        let a = Matrix4::new(
            b.a0, b.s1, b.s2[0], b.s2[1], //
            b.p1, b.q1, 0.0, 0.0, //
            b.p2[0], 0.0, b.q2[0], 0.0, //
            b.p2[1], 0.0, 0.0, b.q2[1],
        );
        NormalFormLinearization { a, b0: b.b0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn paper() -> CartPoleNormalForm {
        CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap()
    }

    #[test]
    fn linearization_matches_the_errata_numbers() {
        let a = paper().linearization().a;
        let expected = Matrix4::new(
            10.0, -0.195382, 0.195382, -25.511652, //
            -0.912005, 5.279140, 0.0, 0.0, //
            -2.951720, 0.0, -5.279140, 0.0, //
            3.863726, 0.0, 0.0, -10.0,
        );
        assert_relative_eq!(a, expected, epsilon = 5e-6);
    }

    #[test]
    fn singular_transform_is_rejected() {
        let p = CartPoleParameters::PAPER;
        let e = CartPoleNormalForm::new(p, p.q1()).unwrap_err();
        assert!(matches!(e, Error::Design(DesignError::SingularTransform { .. })), "{e}");
        assert!(CartPoleNormalForm::new(p, 0.0).is_err());
        assert!(CartPoleNormalForm::new(p, -1.0).is_err());
    }

    #[test]
    fn output_is_the_first_normal_coordinate() {
        let nf = paper();
        let z = Vector4::new(0.2, -0.3, 0.4, 1.1);
        assert_relative_eq!(nf.to_normal(&z)[0], nf.output(&z), epsilon = 1e-14);
    }
}
