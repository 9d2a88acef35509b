//! The normal form (5)-(8) of the cart-pole against its definitions: round trips of the transforms, the
//! closed-form linearization (8e)-(8l, corrected) against finite differences of the full nonlinear vector
//! field, the analytic Jacobian of xTz, and the structure of (6b) (u enters only the output equation).

use approx::assert_relative_eq;
use nalgebra::{Matrix4, Vector4};
use nmp_ilc::{CartPoleNormalForm, CartPoleParameters, NormalForm};
use proptest::prelude::*;

/// Random parameters sigma and c0 away from the singular c0 = q1 (|c0 - q1| >= 0.2).
fn model() -> impl Strategy<Value = CartPoleNormalForm> {
    (0.3f64..5.0, 0.01f64..1.0, 1.0f64..20.0, 0.1f64..2.0, 0.5f64..30.0)
        .prop_filter("c0 too close to q1", |&(_, _, g, l, c0)| (c0 - (g / l).sqrt()).abs() >= 0.2)
        .prop_map(|(m_c, m_p, g, l, c0)| {
            let p =
                CartPoleParameters { cart_mass_kg: m_c, pendulum_mass_kg: m_p, gravity_m_s2: g, pendulum_length_m: l };
            CartPoleNormalForm::new(p, c0).expect("valid design")
        })
}

/// Random physical states |x_c| < 1, |x_c'| < 2, |theta| < 1.2, |theta'| < 3.
fn state() -> impl Strategy<Value = Vector4<f64>> {
    (-1.0f64..1.0, -2.0f64..2.0, -1.2f64..1.2, -3.0f64..3.0).prop_map(|(a, b, c, d)| Vector4::new(a, b, c, d))
}

/// Central finite-difference Jacobian of `f` at `x` with steps `h_j`.
fn fd_jacobian(f: impl Fn(&Vector4<f64>) -> Vector4<f64>, x: &Vector4<f64>, h: f64) -> Matrix4<f64> {
    let mut j = Matrix4::zeros();
    for c in 0..4 {
        let mut dx = Vector4::zeros();
        dx[c] = h;
        j.set_column(c, &((f(&(x + dx)) - f(&(x - dx))) / (2.0 * h)));
    }
    j
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn from_normal_inverts_to_normal(nf in model(), z in state()) {
        let back = nf.from_normal(&nf.to_normal(&z));
        assert_relative_eq!(back, z, epsilon = 1e-9, max_relative = 1e-9);
    }

    #[test]
    fn to_normal_inverts_from_normal(nf in model(), z in state()) {
        // Normal coordinates of the size the states above map to: x = xTz(z) rescaled componentwise by a
        // random factor so that x is not itself an image computed by to_normal.
        let x = nf.to_normal(&z).component_mul(&Vector4::new(0.9, -1.1, 0.7, 1.3));
        let back = nf.to_normal(&nf.from_normal(&x));
        let scale = x.amax().max(1.0);
        assert_relative_eq!(back, x, epsilon = 1e-9 * scale, max_relative = 1e-9);
    }

    /// A = Df_x(0) and b0 = d f_0 / du (8a)-(8l) against central differences of the nonlinear field (6).
    #[test]
    fn linearization_matches_finite_differences(nf in model()) {
        let lin = nf.linearization();
        // The field is evaluated through from_normal, whose size is set by xTw^{-1}: step relative to it.
        let h = 1e-6 / nf.x_t_w().try_inverse().unwrap().abs().max().max(1.0);
        let fd = fd_jacobian(|x| nf.vector_field(x, 0.0), &Vector4::zeros(), h);
        let norm = lin.a.norm();
        let err = (fd - lin.a).norm();
        prop_assert!(err <= 1e-6 * norm, "||A_fd - A|| = {err:e}, ||A|| = {norm:e}\nfd = {fd}\nA = {}", lin.a);
        // The field vanishes at the origin (f_x(0) = 0).
        prop_assert!(nf.vector_field(&Vector4::zeros(), 0.0).amax() <= 1e-12 * norm);
        // B(0) = [b0, 0, 0, 0]: f is affine in u, so a unit difference quotient is exact up to rounding.
        let du = 1.0;
        let b = (nf.vector_field(&Vector4::zeros(), du) - nf.vector_field(&Vector4::zeros(), -du)) / (2.0 * du);
        assert_relative_eq!(b[0], lin.b0, epsilon = 1e-12, max_relative = 1e-12);
        assert_relative_eq!(b[0], 1.0 / nf.parameters().cart_mass_kg, max_relative = 1e-12);
        prop_assert!(b.fixed_rows::<3>(1).amax() <= 1e-12 * lin.b0.max(1.0) * nf.x_t_w().amax());
    }

    /// D(xTz)(z) against central differences of to_normal.
    #[test]
    fn jacobian_matches_finite_differences(nf in model(), z in state()) {
        let fd = fd_jacobian(|z| nf.to_normal(z), &z, 1e-6);
        let jac = nf.jacobian(&z);
        let norm = jac.norm();
        let err = (fd - jac).norm();
        prop_assert!(err <= 1e-7 * norm, "||J_fd - J|| = {err:e}, ||J|| = {norm:e}");
    }

    /// (6b): u enters only the xi equation, with gain b(x) = 1 / M(z).
    #[test]
    fn input_enters_only_the_output_equation(nf in model(), z in state(), u in -50.0f64..50.0) {
        let x = nf.to_normal(&z);
        let forced = nf.vector_field(&x, u);
        let free = nf.vector_field(&x, 0.0);
        // Rounding scale: the field is J(z) (f(z) + g(z) u); bound the size of the u-part through J.
        let scale = nf.jacobian(&z).amax() * (free.amax() + u.abs() / nf.parameters().pendulum_length_m + 1.0);
        for i in 1..4 {
            prop_assert!((forced[i] - free[i]).abs() <= 1e-12 * scale, "eta row {i}: {} vs {}", forced[i], free[i]);
        }
        let b = nf.input_gain(&nf.from_normal(&x));
        let expected = 1.0 / (nf.parameters().cart_mass_kg + nf.parameters().pendulum_mass_kg * z[2].sin().powi(2));
        assert_relative_eq!(b, expected, max_relative = 1e-9);
        assert_relative_eq!(forced[0] - free[0], u * b, epsilon = 1e-12 * scale, max_relative = 1e-9);
    }
}

/// The paper's parameters: the finite-difference A is the ERRATA matrix, and the printed (8h)-(8j) are not.
#[test]
fn paper_linearization_is_the_errata_matrix_not_the_printed_one() {
    let p = CartPoleParameters::PAPER;
    let nf = CartPoleNormalForm::new(p, 10.0).unwrap();
    let fd = fd_jacobian(|x| nf.vector_field(x, 0.0), &Vector4::zeros(), 1e-7);
    let errata = Matrix4::new(
        10.0, -0.195382, 0.195382, -25.511652, //
        -0.912005, 5.279140, 0.0, 0.0, //
        -2.951720, 0.0, -5.279140, 0.0, //
        3.863726, 0.0, 0.0, -10.0,
    );
    assert_relative_eq!(fd, errata, epsilon = 2e-6 * errata.norm());
    // The printed s1 = -m_p q1 and p1 = (sqrt(l) g c0 - g) c0 / (2 (l c0^2 - g)) - q1/2 are far off.
    let (g, l, c0, q1) = (p.gravity_m_s2, p.pendulum_length_m, 10.0, p.q1());
    let printed_s1 = -p.pendulum_mass_kg * q1;
    let printed_p1 = (l.sqrt() * g * c0 - g) * c0 / (l * c0 * c0 - g) / 2.0 - q1 / 2.0;
    assert!((fd[(0, 1)] - printed_s1).abs() > 0.05, "s1 fd {} printed {printed_s1}", fd[(0, 1)]);
    assert!((fd[(1, 0)] - printed_p1).abs() > 1.0, "p1 fd {} printed {printed_p1}", fd[(1, 0)]);
}
