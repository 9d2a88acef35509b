//! The cart-pole's linearization at the upright equilibrium, written out from eq. (2) (z = [x_c, x_c', theta,
//! theta'], output x_c): the oracle the linear-design tests share.

use nalgebra::DMatrix;
use nmp_ilc::CartPoleParameters;

/// (A, B, C_p) of eq. (2) at z = 0 with the paper's parameters.
pub fn cart_pole_linearization() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    cart_pole_linearization_of(&CartPoleParameters::PAPER)
}

/// (A, B, C_p) of eq. (2) at z = 0 with the parameters `p`.
pub fn cart_pole_linearization_of(p: &CartPoleParameters) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let (m_c, m_p, g, l) = (p.cart_mass_kg, p.pendulum_mass_kg, p.gravity_m_s2, p.pendulum_length_m);
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            0.0,
            1.0,
            0.0,
            0.0,
            0.0,
            0.0,
            -m_p * g / m_c,
            0.0,
            0.0,
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            (m_c + m_p) * g / (l * m_c),
            0.0,
        ],
    );
    let b = DMatrix::from_row_slice(4, 1, &[0.0, 1.0 / m_c, 0.0, -1.0 / (l * m_c)]);
    let c = DMatrix::from_row_slice(1, 4, &[1.0, 0.0, 0.0, 0.0]);
    (a, b, c)
}
