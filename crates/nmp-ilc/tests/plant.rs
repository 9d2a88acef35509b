//! Invariants of the unforced, frictionless cart-pole (2): mechanical energy and horizontal momentum.
//!
//! Both are independent of how (2) was derived, so they check the vector field itself, and the RK4 step
//! that integrates it.

use approx::assert_relative_eq;
use nalgebra::Vector4;
use nmp_ilc::{CartPole, CartPoleParameters, Friction, InputDisturbance, Plant, rk4_step};

/// Horizontal momentum `(m_c + m_p) x' + m_p l theta' cos(theta)`, conserved when no horizontal force acts.
fn momentum(p: &CartPoleParameters, z: &Vector4<f64>) -> f64 {
    (p.cart_mass_kg + p.pendulum_mass_kg) * z[1] + p.pendulum_mass_kg * p.pendulum_length_m * z[3] * z[2].cos()
}

/// The energy from the Cartesian velocities of the cart and of the bob at (x_c + l sin theta, l cos theta),
/// written independently of [`CartPoleParameters::energy_j`].
fn energy_cartesian(p: &CartPoleParameters, z: &Vector4<f64>) -> f64 {
    let (m_c, m_p, g, l) = (p.cart_mass_kg, p.pendulum_mass_kg, p.gravity_m_s2, p.pendulum_length_m);
    let (s, c) = z[2].sin_cos();
    let (bob_vx, bob_vy) = (z[1] + l * z[3] * c, -l * z[3] * s);
    0.5 * m_c * z[1] * z[1] + 0.5 * m_p * (bob_vx * bob_vx + bob_vy * bob_vy) + m_p * g * l * c
}

/// Integrates `vector_field(z, force)` with RK4 at `h` for `steps` steps, calling `visit` after each step.
fn integrate(
    p: &CartPoleParameters,
    z0: Vector4<f64>,
    force: f64,
    h: f64,
    steps: usize,
    mut visit: impl FnMut(f64, &Vector4<f64>),
) -> Vector4<f64> {
    let mut z = z0;
    for i in 0..steps {
        z = rk4_step(|_, z| p.vector_field(z, force), i as f64 * h, &z, h);
        visit((i + 1) as f64 * h, &z);
    }
    z
}

/// A large swing: theta0 = 1 rad from rest with the cart moving, 20 s at h = 1 ms. The pendulum falls
/// through the bottom and swings (or rotates) with angular rates near 10 rad/s, far outside any linear
/// regime, so a wrong coefficient in (2) shows up as an energy drift of order one.
#[test]
fn energy_is_conserved_on_a_large_unforced_swing() {
    for p in [CartPoleParameters::PAPER, CartPoleParameters::PAPER.scaled(0.5, 10.0, 2.0)] {
        let z0 = Vector4::new(0.0, 0.3, 1.0, 0.0);
        let e0 = p.energy_j(&z0);
        // Scale of the energy: m_p g l (E can pass through zero, it is zero at theta = pi/2).
        let scale = p.pendulum_mass_kg * p.gravity_m_s2 * p.pendulum_length_m;
        let mut worst: f64 = 0.0;
        let mut max_rate: f64 = 0.0;
        integrate(&p, z0, 0.0, 1e-3, 20_000, |_, z| {
            assert_relative_eq!(p.energy_j(z), energy_cartesian(&p, z), epsilon = 1e-12 * scale);
            worst = worst.max((p.energy_j(z) - e0).abs());
            max_rate = max_rate.max(z[3].abs());
        });
        let drift = worst / scale.max(e0.abs());
        println!(
            "energy: E0 = {e0:.6} J, max |E - E0| / max(m_p g l, |E0|) = {drift:.3e}, max |theta'| = {max_rate:.2}"
        );
        // The swing really is large (else the test would say little).
        assert!(max_rate > 5.0, "max |theta'| = {max_rate}");
        // Measured ~2e-11 (paper) and ~1e-10 (scaled); bound 1e-8. A wrong RK4 stage (k4 from k2) gives 4e-7.
        assert!(drift < 1e-8, "relative energy drift {drift:e}");
    }
}

/// The energy is not trivially constant: a constant push does work F * (x(t) - x(0)) on the cart.
#[test]
fn a_constant_force_does_work_on_the_cart() {
    let p = CartPoleParameters::PAPER;
    let force = 0.7;
    let z0 = Vector4::new(0.1, -0.2, 0.4, 0.5);
    let z = integrate(&p, z0, force, 1e-3, 3_000, |_, _| {});
    let work = force * (z[0] - z0[0]);
    assert!(work.abs() > 1e-2, "work {work}");
    assert_relative_eq!(p.energy_j(&z) - p.energy_j(&z0), work, epsilon = 1e-9, max_relative = 1e-7);
}

/// With zero force the horizontal momentum is conserved; with a constant force F it grows as F t.
#[test]
fn horizontal_momentum_is_conserved_without_force_and_grows_as_f_t_with_it() {
    let p = CartPoleParameters::PAPER;
    let z0 = Vector4::new(0.0, 0.3, 1.0, -0.5);
    let m0 = momentum(&p, &z0);
    let scale = (p.cart_mass_kg + p.pendulum_mass_kg) * 0.3;
    let mut worst: f64 = 0.0;
    integrate(&p, z0, 0.0, 1e-3, 20_000, |_, z| worst = worst.max((momentum(&p, z) - m0).abs()));
    println!("momentum: p0 = {m0:.6}, max |p - p0| = {worst:.3e}");
    assert!(worst < 1e-9 * scale.max(m0.abs()), "momentum drift {worst:e}");

    let force = -1.3;
    let mut worst: f64 = 0.0;
    integrate(&p, z0, force, 1e-3, 3_000, |t, z| worst = worst.max((momentum(&p, z) - m0 - force * t).abs()));
    assert!(worst < 1e-9, "momentum with force: max |p - p0 - F t| = {worst:e}");
}

/// The plant adds the input disturbance and subtracts friction as forces on the cart: the momentum balance
/// dp/dt = u + d(t) - F_fr(x') holds along a forced, disturbed, frictional trajectory.
#[test]
fn momentum_balance_with_disturbance_and_friction() {
    let p = CartPoleParameters::PAPER;
    let plant =
        CartPole::new(p, InputDisturbance::sine(0.5, 1.0).unwrap(), Friction::new(0.0, 0.3, 0.0).unwrap()).unwrap();
    let u = 0.4;
    let h = 1e-3;
    let mut z = Vector4::new(0.0, 0.2, 0.3, 0.0);
    // p(t) - p(0) = ∫ (u + d(t) - b x'(t)) dt; integrate the right side alongside with the trapezoid rule on
    // a fine grid (RK4 with 10 substeps per sample), compare to 1e-6.
    let m0 = momentum(&p, &z);
    let mut impulse = 0.0;
    let sub = 10;
    let hs = h / sub as f64;
    for i in 0..(2000 * sub) {
        let t = i as f64 * hs;
        let f0 = u + plant.disturbance().force_n(t) - plant.friction().force_n(z[1]);
        z = rk4_step(|t, z| plant.derivative(t, z, u), t, &z, hs);
        let f1 = u + plant.disturbance().force_n(t + hs) - plant.friction().force_n(z[1]);
        impulse += 0.5 * hs * (f0 + f1);
    }
    assert!(impulse.abs() > 0.1, "impulse {impulse}");
    assert_relative_eq!(momentum(&p, &z) - m0, impulse, epsilon = 1e-6, max_relative = 1e-6);
}
