//! The state feedback (15) and its closed loop (16b): the eigenvalues {-rho, -q1, -q1, -c0}, and the
//! linearized learning map (22)-(23) built from the matrices, which is b0 / (s + rho) only with p1_bar in
//! the inversion (ERRATA (21)).

use std::f64::consts::PI;

use approx::assert_relative_eq;
use nalgebra::{Matrix4, SMatrix, SVector};
use nmp_ilc::{CartPoleNormalForm, CartPoleParameters, NormalForm, StateFeedback};
use num_complex::Complex64;
use proptest::prelude::*;

/// Coefficients [c0, c1, c2, c3] of det(sI - M) = s^4 + c3 s^3 + c2 s^2 + c1 s + c0 (Faddeev-LeVerrier).
fn char_poly(m: &Matrix4<f64>) -> [f64; 4] {
    let mut c = [0.0; 5];
    c[4] = 1.0;
    let mut mk = Matrix4::<f64>::zeros();
    for k in 1..=4 {
        mk = m * mk + Matrix4::identity() * c[5 - k];
        c[4 - k] = -(m * mk).trace() / k as f64;
    }
    [c[0], c[1], c[2], c[3]]
}

/// Coefficients of the monic polynomial with the given roots (all real).
fn poly_from_roots(roots: [f64; 4]) -> [f64; 4] {
    let mut c = vec![1.0];
    for r in roots {
        // multiply by (s - r)
        let mut next = vec![0.0; c.len() + 1];
        for (i, &ci) in c.iter().enumerate() {
            next[i + 1] += ci;
            next[i] -= r * ci;
        }
        c = next;
    }
    [c[0], c[1], c[2], c[3]]
}

/// Random design: parameters, c0 (|c0 - q1| >= 0.2) and rho.
fn design() -> impl Strategy<Value = (CartPoleNormalForm, f64)> {
    (0.3f64..5.0, 0.01f64..1.0, 1.0f64..20.0, 0.1f64..2.0, 0.5f64..30.0, 0.5f64..40.0)
        .prop_filter("c0 too close to q1", |&(_, _, g, l, c0, _)| (c0 - (g / l).sqrt()).abs() >= 0.2)
        .prop_map(|(m_c, m_p, g, l, c0, rho)| {
            let p =
                CartPoleParameters { cart_mass_kg: m_c, pendulum_mass_kg: m_p, gravity_m_s2: g, pendulum_length_m: l };
            (CartPoleNormalForm::new(p, c0).expect("valid model"), rho)
        })
}

/// Checks det(sI - A_c) = (s + rho)(s + q1)^2(s + c0) coefficient by coefficient, and the eigenvalues.
fn check_closed_loop(nf: &CartPoleNormalForm, rho: f64) -> Result<(), TestCaseError> {
    let q1 = nf.parameters().q1();
    let c0 = nf.c0();
    let fb = StateFeedback::new(&nf.linearization(), rho).expect("valid design");
    let ac = fb.closed_loop();
    let got = char_poly(ac);
    let want = poly_from_roots([-rho, -q1, -q1, -c0]);
    // All roots negative: every coefficient is a sum of positive terms, so a relative tolerance is natural.
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        prop_assert!((g - w).abs() <= 1e-9 * w.abs(), "coefficient s^{i}: {g:e} vs {w:e}\nA_c = {ac}");
    }
    // Eigenvalues: repeated (-q1 twice, and possibly rho near q1 or c0) are sensitive to rounding, of order
    // sqrt(eps ||A_c||) or cbrt(eps ||A_c||): compare with a tolerance of 1e-4 times the spectral scale.
    let scale = rho.max(q1).max(c0);
    // `linear::eigenvalues`, not nalgebra's `complex_eigenvalues`: that gives NaN imaginary parts for a 2 x 2
    // Schur block of the double -q1 whose discriminant comes out at +rounding level.
    let eig = nmp_ilc::linear::eigenvalues("A_c", &nalgebra::DMatrix::from_column_slice(4, 4, ac.as_slice()))
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let mut re: Vec<f64> = eig.iter().map(|l| l.re).collect();
    re.sort_by(f64::total_cmp);
    let mut expected = [-rho, -q1, -q1, -c0];
    expected.sort_by(f64::total_cmp);
    for (g, w) in re.iter().zip(expected) {
        prop_assert!((g - w).abs() <= 1e-4 * scale, "eigenvalues {eig:?} vs {expected:?}");
    }
    for l in eig.iter() {
        prop_assert!(l.im.abs() <= 1e-4 * scale, "eigenvalues {eig:?}");
    }
    Ok(())
}

/// The 5-state system (22) of the linearized learning map: states [e (4), e_eta1+], input phi, output psi:
/// F = [[A_c, 0], [p e_y, q1]], G = [b0, 0, 0, 0, 0], C = [1, 0, 0, 0, -s1_bar], with `p` the coupling of
/// the inversion's e_y into e_eta1+ (p1_bar by ERRATA).
fn learning_system(fb: &StateFeedback<4>, p: f64) -> (SMatrix<f64, 5, 5>, SVector<f64, 5>, SVector<f64, 5>) {
    let mut f = SMatrix::<f64, 5, 5>::zeros();
    f.fixed_view_mut::<4, 4>(0, 0).copy_from(fb.closed_loop());
    f[(4, 0)] = p;
    f[(4, 4)] = fb.q1();
    let mut g = SVector::<f64, 5>::zeros();
    g[0] = fb.b0();
    let mut c = SVector::<f64, 5>::zeros();
    c[0] = 1.0;
    c[4] = -fb.s1_bar();
    (f, g, c)
}

/// C (j w I - F)^{-1} G by a complex LU solve (the periodic steady state exists although F has the
/// eigenvalue +q1: j w is not an eigenvalue).
fn frequency_response((f, g, c): &(SMatrix<f64, 5, 5>, SVector<f64, 5>, SVector<f64, 5>), omega: f64) -> Complex64 {
    let m = SMatrix::<Complex64, 5, 5>::from_fn(|i, j| {
        let d = if i == j { Complex64::new(0.0, omega) } else { Complex64::new(0.0, 0.0) };
        d - Complex64::new(f[(i, j)], 0.0)
    });
    let rhs = g.map(|v| Complex64::new(v, 0.0));
    let x = m.lu().solve(&rhs).expect("j w is not an eigenvalue of F");
    c.map(|v| Complex64::new(v, 0.0)).dot(&x)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn closed_loop_has_eigenvalues_rho_q1_q1_c0((nf, rho) in design()) {
        check_closed_loop(&nf, rho)?;
    }

    /// (23) from the matrices of (22) for random designs: psi / phi = b0 / (j w + rho).
    #[test]
    fn learning_map_is_b0_over_s_plus_rho_for_random_designs((nf, rho) in design(), k in 1usize..20) {
        let fb = StateFeedback::new(&nf.linearization(), rho).unwrap();
        let sys = learning_system(&fb, fb.p1_bar());
        let w = 2.0 * PI * k as f64 / 2.0;
        let h = frequency_response(&sys, w);
        let want = Complex64::new(fb.b0(), 0.0) / Complex64::new(rho, w);
        prop_assert!((h - want).norm() <= 1e-9 * want.norm(), "k = {k}: {h} vs {want}");
    }
}

/// The design's own scalars satisfy (15) as corrected in ERRATA.
#[test]
fn design_scalars_follow_15() {
    let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
    let lin = nf.linearization();
    for rho in [2.0, 10.0, 25.0] {
        let fb = StateFeedback::new(&lin, rho).unwrap();
        let (q1, p1, c0) = (lin.q1(), lin.p1(), nf.c0());
        let q_rho = rho + q1;
        assert_relative_eq!(fb.s1_bar(), -2.0 * q1 * q_rho / p1, max_relative = 1e-12);
        assert_relative_eq!(fb.s1_bar(), 4.0 * (c0 + q1) * (q1 + rho) / q1, max_relative = 1e-12);
        assert_relative_eq!(fb.p1_bar(), p1 / q_rho, max_relative = 1e-12);
        assert_relative_eq!(fb.s1_bar() * fb.p1_bar(), -2.0 * q1, max_relative = 1e-12);
        // A_c = A + B(0) K (16b): only the first row changes; it becomes [a0_bar, s1_bar, 0, 0].
        let mut expected = lin.a;
        for j in 0..4 {
            expected[(0, j)] += lin.b0 * fb.gain()[j];
        }
        assert_relative_eq!(*fb.closed_loop(), expected, epsilon = 1e-12 * lin.a.norm());
        let row0 = fb.closed_loop().row(0);
        assert_relative_eq!(row0[0], -(2.0 * q1 + rho), max_relative = 1e-12);
        assert_relative_eq!(row0[1], fb.s1_bar(), max_relative = 1e-12);
        assert!(row0[2].abs() < 1e-12 * lin.a.norm() && row0[3].abs() < 1e-12 * lin.a.norm(), "{row0}");
        assert_eq!(fb.closed_loop().fixed_view::<3, 4>(1, 0), lin.a.fixed_view::<3, 4>(1, 0));
    }
}

/// The design that CI's random search found (nalgebra's `complex_eigenvalues` gave -3.73 + NaN i for the
/// double -q1): `linear::eigenvalues` returns the real pair.
#[test]
fn the_double_pole_minus_q1_is_a_real_pair() {
    let parameters = CartPoleParameters {
        cart_mass_kg: 0.3,
        pendulum_mass_kg: 0.01,
        gravity_m_s2: 16.497284193424527,
        pendulum_length_m: 1.185312941349091,
    };
    let nf = CartPoleNormalForm::new(parameters, 7.947018849921558).unwrap();
    check_closed_loop(&nf, 19.20907681783808).unwrap();
}

/// The paper's design: c0 = rho = 10 gives (17), {-10, -10, -q1, -q1}.
#[test]
fn paper_design_has_the_eigenvalues_of_17() {
    let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
    check_closed_loop(&nf, 10.0).unwrap();
    let fb = StateFeedback::new(&nf.linearization(), 10.0).unwrap();
    let mut re: Vec<f64> = fb.closed_loop().complex_eigenvalues().iter().map(|l| l.re).collect();
    re.sort_by(f64::total_cmp);
    let q1 = CartPoleParameters::PAPER.q1();
    assert_relative_eq!(q1, 5.279140, max_relative = 1e-6);
    for (g, w) in re.iter().zip([-10.0, -10.0, -q1, -q1]) {
        assert_relative_eq!(*g, w, epsilon = 1e-5, max_relative = 1e-5);
    }
}

/// The paper's design: the learning map at the harmonics of T = 2 s, k = 1..20, is b0 / (j w + rho) with
/// p1_bar, and is not (by more than 10 % at every harmonic) with p1 in its place.
#[test]
fn paper_learning_map_needs_p1_bar() {
    let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
    let fb = StateFeedback::new(&nf.linearization(), 10.0).unwrap();
    let right = learning_system(&fb, fb.p1_bar());
    let wrong = learning_system(&fb, nf.linearization().p1());
    let mut min_wrong = f64::INFINITY;
    for k in 1..=20 {
        let w = 2.0 * PI * k as f64 / 2.0;
        let want = Complex64::new(fb.b0(), 0.0) / Complex64::new(fb.rho(), w);
        let h = frequency_response(&right, w);
        assert!((h - want).norm() <= 1e-9 * want.norm(), "k = {k}: {h} vs {want}");
        assert_relative_eq!(fb.learning_map(w).re, want.re, max_relative = 1e-12);
        assert_relative_eq!(fb.learning_map(w).im, want.im, max_relative = 1e-12);
        let bad = frequency_response(&wrong, w);
        min_wrong = min_wrong.min((bad - want).norm() / want.norm());
    }
    println!("with p1 instead of p1_bar: min_k |H - b0/(jw+rho)| / |b0/(jw+rho)| = {min_wrong:.3}");
    assert!(min_wrong > 0.1, "p1 gives a learning map within {min_wrong} of b0/(s+rho)");
}
