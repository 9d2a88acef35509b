#![allow(unsafe_code)] // the counting allocator of `invert_does_not_allocate_once_prepared`; the crates themselves forbid unsafe code
//! The closed-form linear design (`nmp_ilc::linear`) against oracles: the cart-pole of the paper, a double
//! inverted pendulum, random plants of known zeros, and the rejections.

use nmp_ilc::{DesignError, InputError};
use std::f64::consts::PI;

use approx::assert_relative_eq;
use nalgebra::{DMatrix, Vector4};
use nmp_ilc::{
    CartPoleNormalForm, CartPoleParameters, DesignSpec, Error, LinearDesign, NormalForm, PeriodicStableInversion,
    SampledLearningMap, SampledMap, StateFeedback, VectorStableInversion,
};
use num_complex::Complex64;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::FftPlanner;

#[path = "common/cart_pole_linear.rs"]
mod cart_pole_linear;
#[path = "common/allocations.rs"]
mod counting;
use cart_pole_linear::{cart_pole_linearization, cart_pole_linearization_of};
use counting::allocations;

fn cx(re: f64, im: f64) -> Complex64 {
    Complex64::new(re, im)
}

fn to_c(m: &DMatrix<f64>) -> DMatrix<Complex64> {
    m.map(|v| cx(v, 0.0))
}

/// `C (sI - A)^-1 B` for single-input single-output matrices.
fn transfer(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, s: Complex64) -> Complex64 {
    let n = a.nrows();
    let m = DMatrix::<Complex64>::identity(n, n) * s - to_c(a);
    let sol = m.lu().solve(&to_c(b)).expect("sI - A singular");
    (to_c(c) * sol)[(0, 0)]
}

/// Coefficients (ascending) of a polynomial of degree `deg` known only by evaluation, interpolated on a circle
/// of radius `radius` (inverse DFT, exact for degree < points).
fn coefficients_by_evaluation(deg: usize, radius: f64, eval: impl Fn(Complex64) -> Complex64) -> Vec<Complex64> {
    let points = deg + 1;
    let values: Vec<Complex64> =
        (0..points).map(|j| eval(Complex64::from_polar(radius, 2.0 * PI * j as f64 / points as f64))).collect();
    (0..points)
        .map(|k| {
            let sum: Complex64 = values
                .iter()
                .enumerate()
                .map(|(j, v)| v * Complex64::from_polar(1.0, -2.0 * PI * (j * k) as f64 / points as f64))
                .sum();
            sum / (points as f64 * radius.powi(k as i32))
        })
        .collect()
}

/// Ascending coefficients of `lead * prod (s - r_i)`.
fn poly_from_roots(roots: &[Complex64], lead: f64) -> Vec<Complex64> {
    let mut c = vec![cx(lead, 0.0)];
    for &r in roots {
        let mut next = vec![cx(0.0, 0.0); c.len() + 1];
        for (i, &ci) in c.iter().enumerate() {
            next[i + 1] += ci;
            next[i] -= r * ci;
        }
        c = next;
    }
    c
}

/// max_k |c_k - want_k| / scale_k with scale the coefficients of `|lead| prod (s + |r_i|)`: the natural size of
/// each coefficient.
fn coefficient_error(got: &[Complex64], roots: &[Complex64], lead: f64) -> f64 {
    let want = poly_from_roots(roots, lead);
    let abs_roots: Vec<Complex64> = roots.iter().map(|r| cx(-r.norm(), 0.0)).collect();
    let scale = poly_from_roots(&abs_roots, lead.abs());
    assert_eq!(got.len(), want.len());
    got.iter().zip(&want).zip(&scale).map(|((g, w), s)| (g - w).norm() / s.norm()).fold(0.0, f64::max)
}

/// Greedy match of two multisets of complex numbers; the largest distance relative to 1 + |w|.
fn set_distance(got: &[Complex64], want: &[Complex64]) -> f64 {
    assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
    let mut used = vec![false; got.len()];
    let mut worst = 0.0f64;
    for w in want {
        let (i, d) = got
            .iter()
            .enumerate()
            .filter(|(i, _)| !used[*i])
            .map(|(i, g)| (i, (g - w).norm() / (1.0 + w.norm())))
            .fold((usize::MAX, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b });
        used[i] = true;
        worst = worst.max(d);
    }
    worst
}

/// Measured errors of one design against its invariants.
#[derive(Debug, Default, Clone, Copy)]
struct Errors {
    zeros_set: f64,
    zeros_numerator: f64,
    /// Relative coefficient error of det(sI - A_cl). 1e-14 for the cart-pole and the double pendulum; up to
    /// ~2e-7 for random plants whose closed loop is strongly non-normal (||A_cl|| up to 3e5 with poles below
    /// 20, so evaluating det(sI - A_cl) and the conditioning of the computed zeros both lose digits), while the
    /// structural identities of K hold to 1e-12 there.
    char_poly: f64,
    all_pass: f64,
    loop_factor: f64,
    phi_to_psi: f64,
    feedback: f64,
    split: f64,
}

impl Errors {
    fn max(self, o: Self) -> Self {
        Self {
            zeros_set: self.zeros_set.max(o.zeros_set),
            zeros_numerator: self.zeros_numerator.max(o.zeros_numerator),
            char_poly: self.char_poly.max(o.char_poly),
            all_pass: self.all_pass.max(o.all_pass),
            loop_factor: self.loop_factor.max(o.loop_factor),
            phi_to_psi: self.phi_to_psi.max(o.phi_to_psi),
            feedback: self.feedback.max(o.feedback),
            split: self.split.max(o.split),
        }
    }

    /// Every error below 1e-12 (well-conditioned physical plants).
    fn assert_tight(&self, what: &str) {
        let all = [
            self.zeros_set,
            self.zeros_numerator,
            self.char_poly,
            self.all_pass,
            self.loop_factor,
            self.phi_to_psi,
            self.feedback,
            self.split,
        ];
        assert!(all.iter().all(|e| *e < 1e-12), "{what}: {self:?}");
    }

    fn assert_within(&self, repeated: bool, what: &str) {
        // Computed eigenvalues of a cluster of m (nearly) repeated roots move by ~eps^(1/m) (random output
        // poles and zeros may cluster); the polynomial coefficients, compared below at 1e-8, do not.
        let set_tol = if repeated { 1e-4 } else { 1e-8 };
        assert!(self.zeros_set < set_tol, "{what}: zeros {self:?}");
        assert!(self.zeros_numerator < 1e-8, "{what}: numerator {self:?}");
        assert!(self.char_poly < 1e-6, "{what}: characteristic polynomial {self:?}");
        assert!(self.all_pass < 1e-9, "{what}: all-pass {self:?}");
        assert!(self.loop_factor < 1e-7, "{what}: loop {self:?}");
        assert!(self.phi_to_psi < 1e-7, "{what}: phi -> psi {self:?}");
        assert!(self.feedback < 1e-9, "{what}: feedback structure {self:?}");
        assert!(self.split < 1e-9, "{what}: split {self:?}");
    }
}

/// Runs every invariant of the design on (A, B, C_p); `expected_zeros` are the zeros of p (by construction).
fn check_design(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c_p: &DMatrix<f64>,
    spec: &DesignSpec,
    zeros_of_p: &[Complex64],
) -> (LinearDesign, Errors) {
    let d = LinearDesign::new(a, b, c_p, spec).unwrap_or_else(|e| panic!("design failed: {e}"));
    let n = a.nrows();
    let mut e = Errors::default();
    // 1. The zeros of (A, B, C_y) are the zeros of p and the output poles.
    let mut expected: Vec<Complex64> = zeros_of_p.to_vec();
    expected.extend(&spec.output_poles);
    e.zeros_set = set_distance(d.zeros(), &expected);
    // 2. Second method: the Rosenbrock determinant det[[sI - A, -B], [C_y, 0]] = C_y adj(sI - A) B is
    //    b0 prod (s - z_i), compared coefficient by coefficient.
    let radius = 1.0 + expected.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let rosenbrock = |s: Complex64| {
        let mut m = DMatrix::<Complex64>::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(DMatrix::identity(n, n) * s - to_c(a)));
        m.view_mut((0, n), (n, 1)).copy_from(&(-to_c(b)));
        m.view_mut((n, 0), (1, n)).copy_from(&to_c(d.c_y()));
        m.determinant()
    };
    let numerator = coefficients_by_evaluation(n - 1, radius, rosenbrock);
    e.zeros_numerator =
        coefficient_error(&numerator, d.zeros(), d.b0()).max(coefficient_error(&numerator, &expected, d.b0()));
    // 3. det(sI - A_cl) has the roots {-rho} ∪ {-conj q_i} ∪ {stable zeros}, coefficient by coefficient.
    let mut predicted = vec![cx(-spec.rho, 0.0)];
    predicted.extend(expected.iter().filter(|z| z.re > 0.0).map(|q| -q.conj()));
    predicted.extend(expected.iter().filter(|z| z.re < 0.0));
    let radius = 1.0 + predicted.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let a_cl = d.closed_loop();
    let char_poly = coefficients_by_evaluation(n, radius, |s| {
        (DMatrix::<Complex64>::identity(n, n) * s - to_c(a_cl)).determinant()
    });
    e.char_poly = coefficient_error(&char_poly, &predicted, 1.0);
    let cl = d.closed_loop_poles();
    assert!(set_distance(&cl, &predicted) < 1e-4, "{cl:?} vs {predicted:?}, zeros {:?}", d.zeros());
    // 4.-6. All-pass, the loop factorisation and phi -> psi on the (n + k)-state loop.
    let k = d.qu().nrows();
    let mut aug_a = DMatrix::zeros(n + k, n + k);
    aug_a.view_mut((0, 0), (n, n)).copy_from(a_cl);
    aug_a.view_mut((n, 0), (k, n)).copy_from(&(d.p() * d.c_y()));
    aug_a.view_mut((n, n), (k, k)).copy_from(d.qu());
    let mut aug_b = DMatrix::zeros(n + k, 1);
    aug_b.view_mut((0, 0), (n, 1)).copy_from(b);
    let mut aug_c = DMatrix::zeros(1, n + k);
    aug_c.view_mut((0, 0), (1, n)).copy_from(d.c_y());
    aug_c.view_mut((0, n), (1, k)).copy_from(d.x());
    for i in 0..60 {
        let w = 1e-3 * 1.3f64.powi(i);
        let s = cx(0.0, w);
        let inv_all_pass = d.inverse_all_pass(s).unwrap();
        e.all_pass = e.all_pass.max((inv_all_pass.norm() - 1.0).abs());
        let learning = d.learning_map(w);
        let loop_tf = transfer(a_cl, b, d.c_y(), s);
        e.loop_factor = e.loop_factor.max((loop_tf * inv_all_pass - learning).norm() / learning.norm());
        let psi_tf = transfer(&aug_a, &aug_b, &aug_c, s);
        e.phi_to_psi = e.phi_to_psi.max((psi_tf - learning).norm() / learning.norm());
    }
    // 7. K makes xi' = M xi + N eta_u + b0 v: C_y A_cl = M C_y + N U, C_y B = b0; U B = 0, U A_cl = P C_y + Qu U.
    let u = d.unstable_coordinates();
    let scale = a.norm() * d.c_y().norm() + d.gain().norm() * b.norm() * d.c_y().norm();
    let lhs = d.c_y() * a_cl;
    let rhs = d.m() * d.c_y() + d.n() * u;
    e.feedback = (lhs - rhs).norm() / scale;
    e.feedback = e.feedback.max(((d.c_y() * b)[(0, 0)] - d.b0()).abs() / d.b0().abs());
    if k > 0 {
        e.feedback = e.feedback.max((u * b).norm() / b.norm());
        let res = u * a_cl - d.p() * d.c_y() - d.qu() * u;
        e.feedback = e.feedback.max(res.norm() / (a.norm() + d.p().norm() * d.c_y().norm()));
    }
    // The split: W_u Q = Qu W_u, W_s Q = Qs W_s, the eigenvalues of Qu are the unstable zeros.
    let nf = d.normal_form();
    let split = nf.split();
    let qn = nf.q().norm().max(1.0);
    e.split = ((split.w_u() * nf.q() - split.qu() * split.w_u()).norm() / qn)
        .max((split.w_s() * nf.q() - split.qs() * split.w_s()).norm() / qn)
        .max((nf.l() * b).norm() / b.norm());
    (d, e)
}

// ---------------------------------------------------------------------------------------------------------
// The cart-pole of the paper.

#[test]
fn cart_pole_linearization_matches_finite_differences_of_eq2() {
    let (a, b, _) = cart_pole_linearization();
    let p = CartPoleParameters::PAPER;
    let h = 1e-6;
    for j in 0..4 {
        let mut dz = Vector4::zeros();
        dz[j] = h;
        let col = (p.vector_field(&dz, 0.0) - p.vector_field(&(-dz), 0.0)) / (2.0 * h);
        for i in 0..4 {
            assert_relative_eq!(a[(i, j)], col[i], epsilon = 1e-7);
        }
    }
    let col = (p.vector_field(&Vector4::zeros(), h) - p.vector_field(&Vector4::zeros(), -h)) / (2.0 * h);
    for i in 0..4 {
        assert_relative_eq!(b[(i, 0)], col[i], epsilon = 1e-7);
    }
}

fn cart_pole_design() -> (LinearDesign, Errors) {
    let (a, b, c) = cart_pole_linearization();
    let q1 = CartPoleParameters::PAPER.q1();
    let spec = DesignSpec { output_poles: vec![cx(-10.0, 0.0)], rho: 10.0 };
    check_design(&a, &b, &c, &spec, &[cx(-q1, 0.0), cx(q1, 0.0)])
}

#[test]
fn cart_pole_design_matches_the_paper() {
    let (d, e) = cart_pole_design();
    println!("cart-pole errors: {e:?}");
    e.assert_tight("cart-pole");
    let p = CartPoleParameters::PAPER;
    let q1 = p.q1();
    assert_eq!(d.relative_degree(), 2);
    assert_relative_eq!(d.output_coefficients()[0], 10.0, epsilon = 1e-14);
    assert_relative_eq!(d.b0(), 1.0 / p.cart_mass_kg, max_relative = 1e-14);
    let zeros = d.zeros();
    for (z, want) in zeros.iter().zip([-10.0, -q1, q1]) {
        assert!((z - cx(want, 0.0)).norm() < 1e-12, "{zeros:?}");
    }
    assert_eq!(d.unstable_zeros().len(), 1);
    assert_relative_eq!(d.slowest_pole_rate(), q1, max_relative = 1e-12);
    // Closed-loop poles {-10, -q1, -q1, -10} (rho, the mirrored zero, the stable zeros).
    let poles = d.closed_loop_poles();
    for (got, want) in poles.iter().zip([-10.0, -10.0, -q1, -q1]) {
        assert!((got - cx(want, 0.0)).norm() < 1e-12, "{poles:?}");
    }
    // K on z, rounded.
    let k = d.gain();
    println!("K on z = {k}");
    for (got, want) in k.iter().zip([137.8, 79.765, 226.975, 42.900]) {
        assert!((got - want).abs() < 5e-4 * want.abs().max(1.0), "K = {k}");
    }
    // Exactly the paper's K (15) composed with the linear part of xTz (its Jacobian at 0).
    let nf = CartPoleNormalForm::new(p, 10.0).unwrap();
    let paper = StateFeedback::new(&nf.linearization(), 10.0).unwrap();
    let jac = nf.jacobian(&Vector4::zeros());
    // The Jacobian against finite differences of to_normal.
    let h = 1e-6;
    for j in 0..4 {
        let mut dz = Vector4::zeros();
        dz[j] = h;
        let col = (nf.to_normal(&dz) - nf.to_normal(&(-dz))) / (2.0 * h);
        for i in 0..4 {
            assert_relative_eq!(jac[(i, j)], col[i], epsilon = 1e-6);
        }
    }
    let k_paper = paper.gain().transpose() * jac;
    for j in 0..4 {
        assert_relative_eq!(k[(0, j)], k_paper[j], max_relative = 1e-9);
    }
    // The scalar design's quantities: X P = 2 q1, M = a0_bar.
    assert_relative_eq!(d.m()[(0, 0)], paper.a0_bar(), max_relative = 1e-12);
}

/// A smooth periodic test signal with a few harmonics (and a DC part).
fn test_signal(samples: usize) -> Vec<f64> {
    (0..samples)
        .map(|i| {
            let t = 2.0 * PI * i as f64 / samples as f64;
            0.3 + (t).sin() - 0.4 * (3.0 * t + 0.5).cos() + 0.2 * (7.0 * t).sin()
        })
        .collect()
}

#[test]
fn cart_pole_inversion_equals_the_scalar_inversion() {
    let (d, _) = cart_pole_design();
    let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
    let scalar: PeriodicStableInversion = StateFeedback::new(&nf.linearization(), 10.0).unwrap().inversion();
    let mut vector = d.inversion();
    assert_eq!(vector.components(), 1);
    let mut worst = 0.0f64;
    for (samples, h) in [(2000usize, 1e-3), (400, 5e-3), (7577, 1e-3)] {
        let y = test_signal(samples);
        let (mut e1, mut psi1) = (vec![0.0; samples], vec![0.0; samples]);
        scalar.invert(&y, h, &mut e1, &mut psi1).unwrap();
        let (mut eps, mut psi) = (vec![0.0; samples], vec![0.0; samples]);
        vector.invert(&y, h, &mut eps, &mut psi).unwrap();
        let max = psi1.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = psi.iter().zip(&psi1).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / max;
        worst = worst.max(err);
        // eps is e_eta1+ scaled: eps = X^-1 (-s1_bar) e.
        let scale = -scalar.s1_bar() / d.x()[(0, 0)];
        let emax = e1.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in eps.iter().zip(&e1) {
            assert!((a - scale * b).abs() < 1e-10 * scale.abs() * emax);
        }
    }
    println!("cart-pole psi, vector vs scalar inversion: max relative error {worst:e}");
    assert!(worst < 1e-10, "{worst:e}");
}

// ---------------------------------------------------------------------------------------------------------
// A double inverted pendulum on a cart (absolute angles, point masses), p = cart position.

fn double_pendulum() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, Vec<Complex64>) {
    let (m0, m1, m2, l1, l2, g): (f64, f64, f64, f64, f64, f64) = (1.0, 0.1, 0.1, 0.5, 0.5, 9.81);
    // M q'' = G q + e1 u for q = [x, theta1, theta2] linearised at upright.
    let mass = DMatrix::from_row_slice(
        3,
        3,
        &[
            m0 + m1 + m2,
            (m1 + m2) * l1,
            m2 * l2,
            (m1 + m2) * l1,
            (m1 + m2) * l1 * l1,
            m2 * l1 * l2,
            m2 * l2,
            m2 * l1 * l2,
            m2 * l2 * l2,
        ],
    );
    let stiffness: DMatrix<f64> =
        DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, (m1 + m2) * g * l1, m2 * g * l2]));
    let inv = mass.clone().try_inverse().unwrap();
    let mut a = DMatrix::zeros(6, 6);
    a.view_mut((0, 3), (3, 3)).fill_with_identity();
    a.view_mut((3, 0), (3, 3)).copy_from(&(&inv * &stiffness));
    let mut b = DMatrix::zeros(6, 1);
    b.view_mut((3, 0), (3, 1)).copy_from(&inv.column(0));
    let mut c = DMatrix::zeros(1, 6);
    c[(0, 0)] = 1.0;
    // Zeros of x/u: cart held, det(s^2 M_pp - G_pp) = 0, s^2 = eig(M_pp^-1 G_pp) > 0.
    let mpp = mass.view((1, 1), (2, 2)).into_owned();
    let gpp = stiffness.view((1, 1), (2, 2)).into_owned();
    let lam = (mpp.try_inverse().unwrap() * gpp).complex_eigenvalues();
    let mut zeros = Vec::new();
    for l in lam.iter() {
        let r = l.re.sqrt();
        zeros.push(cx(r, 0.0));
        zeros.push(cx(-r, 0.0));
    }
    (a, b, c, zeros)
}

#[test]
fn double_inverted_pendulum_has_two_unstable_zeros() {
    let (a, b, c, zeros) = double_pendulum();
    let spec = DesignSpec { output_poles: vec![cx(-6.0, 0.0)], rho: 8.0 };
    let (d, e) = check_design(&a, &b, &c, &spec, &zeros);
    println!("double pendulum: zeros {:?}, errors {e:?}", d.zeros());
    e.assert_tight("double pendulum");
    assert_eq!(d.relative_degree(), 2);
    assert_eq!(d.unstable_zeros().len(), 2);
    assert_eq!(d.inversion().components(), 2);
    check_inversion_exact(&d, 4000, 40.0);
}

// ---------------------------------------------------------------------------------------------------------
// Random plants with chosen zeros, in transfer-function (controllable canonical) form under a random
// well-conditioned similarity.

/// The zero pattern of p: unstable part and stable part.
#[derive(Debug, Clone, Copy)]
enum Unstable {
    None,
    OneReal,
    TwoReal,
    Repeated,
    ComplexPair,
}

fn pick_zeros(rng: &mut ChaCha8Rng, pattern: Unstable, count: usize, repeat_stable: bool) -> Vec<Complex64> {
    let mut z = match pattern {
        Unstable::None => vec![],
        Unstable::OneReal => vec![cx(rng.random_range(0.3..4.0), 0.0)],
        Unstable::TwoReal => vec![cx(rng.random_range(0.3..2.0), 0.0), cx(rng.random_range(2.5..5.0), 0.0)],
        Unstable::Repeated => {
            let q = rng.random_range(0.5..3.0);
            vec![cx(q, 0.0), cx(q, 0.0)]
        }
        Unstable::ComplexPair => {
            let (re, im) = (rng.random_range(0.3..3.0), rng.random_range(0.5..4.0));
            vec![cx(re, im), cx(re, -im)]
        }
    };
    if z.len() > count {
        // Too few zeros for a pair: keep one real unstable zero (never half of a complex pair).
        z = vec![cx(z[0].re, 0.0)];
        z.truncate(count);
    }
    while z.len() < count {
        let left = count - z.len();
        if left >= 2 && rng.random_bool(0.4) {
            let (re, im) = (rng.random_range(-4.0..-0.3), rng.random_range(0.5..4.0));
            z.push(cx(re, im));
            z.push(cx(re, -im));
        } else if left >= 2 && repeat_stable {
            let q = rng.random_range(-4.0..-0.3);
            z.push(cx(q, 0.0));
            z.push(cx(q, 0.0));
        } else {
            z.push(cx(rng.random_range(-6.0..-0.3), 0.0));
        }
    }
    z
}

struct RandomPlant {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    zeros: Vec<Complex64>,
    spec: DesignSpec,
}

fn random_plant(n: usize, zero_count: usize, pattern: Unstable, seed: u64) -> RandomPlant {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let zeros = pick_zeros(&mut rng, pattern, zero_count, seed.is_multiple_of(3));
    let poles: Vec<Complex64> = (0..n).map(|_| cx(rng.random_range(-3.0..3.0), 0.0)).collect();
    let den = poly_from_roots(&poles, 1.0); // ascending, monic
    let gain = if rng.random_bool(0.5) { 1.0 } else { -1.0 } * rng.random_range(0.5..3.0);
    let num = poly_from_roots(&zeros, gain);
    // Controllable canonical form: x' = A x + e_n u, y = Σ num_k x_(k+1).
    let mut a = DMatrix::zeros(n, n);
    for i in 0..n - 1 {
        a[(i, i + 1)] = 1.0;
    }
    for j in 0..n {
        a[(n - 1, j)] = -den[j].re;
    }
    let mut b = DMatrix::zeros(n, 1);
    b[(n - 1, 0)] = 1.0;
    let mut c = DMatrix::zeros(1, n);
    for (j, v) in num.iter().enumerate() {
        c[(0, j)] = v.re;
    }
    // z = T x with T = Q diag(e^u), u in [-1, 1].
    let g = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
    let q = g.qr().q();
    let t = q * DMatrix::from_diagonal(&nalgebra::DVector::from_fn(n, |_, _| rng.random_range(-1.0f64..1.0).exp()));
    let t_inv = t.clone().try_inverse().unwrap();
    let r = n - zero_count;
    let mut output_poles = Vec::new();
    while output_poles.len() < r - 1 {
        if r - 1 - output_poles.len() >= 2 && rng.random_bool(0.5) {
            let (re, im) = (rng.random_range(-8.0..-1.0), rng.random_range(0.5..5.0));
            output_poles.push(cx(re, im));
            output_poles.push(cx(re, -im));
        } else {
            output_poles.push(cx(rng.random_range(-8.0..-1.0), 0.0));
        }
    }
    let spec = DesignSpec { output_poles, rho: rng.random_range(1.0..20.0) };
    RandomPlant { a: &t * a * &t_inv, b: &t * b, c: c * t_inv, zeros, spec }
}

fn unstable_pattern() -> impl Strategy<Value = Unstable> {
    prop_oneof![
        Just(Unstable::None),
        Just(Unstable::OneReal),
        Just(Unstable::TwoReal),
        Just(Unstable::Repeated),
        Just(Unstable::ComplexPair),
    ]
}

proptest! {
    // A fixed seed: some random non-normal loops sit at the char-poly tolerance (1e-6); the same 96 plants each run.
    #![proptest_config(ProptestConfig {
        cases: 96,
        rng_seed: proptest::test_runner::RngSeed::Fixed(7),
        ..ProptestConfig::default()
    })]
    #[test]
    fn random_plants_satisfy_every_invariant(
        n in 3usize..=6,
        zero_fraction in 0.0f64..1.0,
        pattern in unstable_pattern(),
        seed in any::<u64>(),
    ) {
        let zero_count = ((n as f64) * zero_fraction).floor().min((n - 1) as f64) as usize;
        let plant = random_plant(n, zero_count, pattern, seed);
        let (d, e) = check_design(&plant.a, &plant.b, &plant.c, &plant.spec, &plant.zeros);
        e.assert_within(true, &format!("n {n}, zeros {:?}", plant.zeros));
        prop_assert_eq!(d.relative_degree(), n - zero_count);
        prop_assert_eq!(d.unstable_zeros().len(), plant.zeros.iter().filter(|z| z.re > 0.0).count());
    }
}

#[test]
fn accuracy_over_many_random_plants() {
    let mut worst = Errors::default();
    let patterns = [Unstable::None, Unstable::OneReal, Unstable::TwoReal, Unstable::Repeated, Unstable::ComplexPair];
    let mut count = 0;
    for seed in 0..300u64 {
        let n = 3 + (seed % 4) as usize;
        let pattern = patterns[(seed / 4 % 5) as usize];
        let zero_count = ((seed / 20) as usize % n).max(2).min(n - 1);
        let plant = random_plant(n, zero_count, pattern, seed);
        let (_, e) = check_design(&plant.a, &plant.b, &plant.c, &plant.spec, &plant.zeros);
        e.assert_within(true, &format!("seed {seed}"));
        worst = worst.max(e);
        count += 1;
    }
    println!("worst over {count} random plants: {worst:?}");
}

// ---------------------------------------------------------------------------------------------------------
// The stable inversion against per-harmonic evaluations.

/// Checks the inversion of `d` against (a) the exact discrete per-bin response D(z_k) on the FFT of the signal,
/// and (b) the exact continuous periodic solution driven by the piecewise-linear interpolant (all aliases
/// k + mN, |m| <= 2000, weighted by sinc^2), with `q_min T = qt`.
fn check_inversion_exact(d: &LinearDesign, samples: usize, qt: f64) {
    let mut inv = d.inversion();
    let k = inv.components();
    let q_min = d.unstable_zeros().iter().map(|q| q.re).fold(f64::INFINITY, f64::min);
    let period = qt / q_min;
    let h = period / samples as f64;
    let y = test_signal(samples);
    let (mut eps, mut psi) = (vec![0.0; samples * k], vec![0.0; samples]);
    inv.invert(&y, h, &mut eps, &mut psi).unwrap();
    // (a) FFT, D(z_k) per bin, inverse FFT.
    let mut planner = FftPlanner::<f64>::new();
    let mut spectrum: Vec<Complex64> = y.iter().map(|&v| cx(v, 0.0)).collect();
    planner.plan_fft_forward(samples).process(&mut spectrum);
    for (bin, value) in spectrum.iter_mut().enumerate() {
        let z = Complex64::from_polar(1.0, 2.0 * PI * bin as f64 / samples as f64);
        *value *= inv.discrete_response(z, h).unwrap()[(0, 0)];
    }
    planner.plan_fft_inverse(samples).process(&mut spectrum);
    let max = psi.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let err_a = psi.iter().zip(&spectrum).fold(0.0f64, |m, (p, s)| m.max((p - s.re / samples as f64).abs())) / max;
    // (b) Continuous: eps(t_i) = Re Σ_harmonics Σ_m sinc^2((j + mN)/N) (i w_(j+mN) - Qu)^-1 P Y_j e^(i w_j t_i).
    let qu = to_c(d.qu());
    let p = to_c(d.p());
    let x = to_c(d.x());
    let harmonics: [(usize, Complex64); 4] =
        [(0, cx(0.3, 0.0)), (1, cx(0.0, -1.0)), (3, Complex64::from_polar(-0.4, 0.5)), (7, cx(0.0, -0.2))];
    let mut err_b = 0.0f64;
    let mut response = Vec::new();
    for &(j, amplitude) in &harmonics {
        let mut total = DMatrix::<Complex64>::zeros(k, 1);
        let ms: Vec<i64> = if j == 0 { vec![0] } else { (-2000..=2000).collect() };
        for m in ms {
            let idx = j as f64 + m as f64 * samples as f64;
            let x_arg = PI * idx / samples as f64;
            let sinc2 = if idx == 0.0 { 1.0 } else { (x_arg.sin() / x_arg).powi(2) };
            let w = 2.0 * PI * idx / period;
            let mut mat = -qu.clone();
            for r in 0..k {
                mat[(r, r)] += cx(0.0, w);
            }
            total += mat.lu().solve(&p).unwrap() * cx(sinc2, 0.0);
        }
        response.push((j, amplitude, total));
    }
    // For j = 0 the interpolant's DC (aliases at m != 0 have sinc^2 = 0) is exact as is.
    for i in (0..samples).step_by(samples / 50) {
        let mut psi_c = y[i];
        for (j, amplitude, total) in &response {
            let phase = Complex64::from_polar(1.0, 2.0 * PI * (*j as f64) * i as f64 / samples as f64);
            // cos with complex amplitude: Re(amplitude e^{i w t}) for j > 0, amplitude.re for j = 0.
            let contribution = (&x * total)[(0, 0)] * amplitude * phase;
            psi_c += contribution.re;
        }
        err_b = err_b.max((psi_c - psi[i]).abs() / max);
    }
    println!("inversion k = {k}, q T = {qt}: discrete per-bin {err_a:e}, continuous (interpolant) {err_b:e}");
    assert!(err_a < 1e-11, "discrete per-bin {err_a:e}");
    assert!(err_b < 1e-9, "continuous {err_b:e}");
}

fn design_with_zeros(unstable: &[Complex64], seed: u64) -> LinearDesign {
    let mut zeros = unstable.to_vec();
    zeros.push(cx(-2.0, 0.0));
    let n = zeros.len() + 2;
    let plant = random_plant(n, zeros.len(), Unstable::None, seed);
    // Rebuild with the chosen zeros (random_plant's zeros are all stable here; replace the numerator).
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let poles: Vec<Complex64> = (0..n).map(|_| cx(rng.random_range(-3.0..3.0), 0.0)).collect();
    let den = poly_from_roots(&poles, 1.0);
    let num = poly_from_roots(&zeros, 1.5);
    let mut a = DMatrix::zeros(n, n);
    for i in 0..n - 1 {
        a[(i, i + 1)] = 1.0;
    }
    for j in 0..n {
        a[(n - 1, j)] = -den[j].re;
    }
    let mut b = DMatrix::zeros(n, 1);
    b[(n - 1, 0)] = 1.0;
    let mut c = DMatrix::zeros(1, n);
    for (j, v) in num.iter().enumerate() {
        c[(0, j)] = v.re;
    }
    let spec = DesignSpec { output_poles: vec![cx(-5.0, 0.0)], rho: 10.0 };
    let _ = plant;
    let (d, e) = check_design(&a, &b, &c, &spec, &zeros);
    e.assert_within(true, &format!("zeros {zeros:?}"));
    d
}

#[test]
fn inversion_is_exact_for_repeated_and_complex_unstable_zeros_at_qt_40() {
    let repeated = design_with_zeros(&[cx(2.0, 0.0), cx(2.0, 0.0)], 1);
    check_inversion_exact(&repeated, 4000, 40.0);
    let complex = design_with_zeros(&[cx(1.0, 3.0), cx(1.0, -3.0)], 2);
    check_inversion_exact(&complex, 4000, 40.0);
    let close = design_with_zeros(&[cx(1.0, 0.0), cx(1.0 + 1e-7, 0.0), cx(4.0, 0.0)], 3);
    check_inversion_exact(&close, 4000, 40.0);
    let (cart, _) = cart_pole_design();
    check_inversion_exact(&cart, 4000, 40.0);
    // Far beyond what forward integration survives: e^(-q T) underflows, nothing grows.
    check_inversion_exact(&repeated, 4000, 400.0);
    check_inversion_exact(&complex, 4000, 700.0);
}

#[test]
fn sampled_map_takes_the_true_plant_under_the_nominal_design() {
    // The cart-pole with m_c, m_p, l at +30 % under the nominal K and inversion (model mismatch).
    let (d, _) = cart_pole_design();
    let (a, b, _) = cart_pole_linearization_of(&CartPoleParameters::PAPER.scaled(1.3, 1.3, 1.3));
    let map = SampledMap::with_sampled_feedback(&a, &b, d.gain(), d.c_y(), &d.inversion(), 1e-3).unwrap();
    let nominal = d.sampled_map(1e-3).unwrap();
    let (h_true, h_nominal) = (map.at_harmonic(2000, 1).unwrap(), nominal.at_harmonic(2000, 1).unwrap());
    println!(
        "mismatch: spectral radius {}, H_true / H_nominal at k = 1: {}",
        map.spectral_radius(),
        h_true / h_nominal
    );
    assert!(h_true.is_finite() && (h_true / h_nominal - 1.0).norm() > 1e-3);
}

#[test]
fn invert_does_not_allocate_once_prepared() {
    let (a, b, c, _) = double_pendulum();
    let d = LinearDesign::new(&a, &b, &c, &DesignSpec { output_poles: vec![cx(-6.0, 0.0)], rho: 8.0 }).unwrap();
    let mut inv = d.inversion();
    let samples = 1000;
    let y = test_signal(samples);
    let (mut eps, mut psi) = (vec![0.0; samples * 2], vec![0.0; samples]);
    inv.prepare(1e-3).unwrap();
    let before = allocations();
    inv.invert(&y, 1e-3, &mut eps, &mut psi).unwrap();
    inv.invert(&y[..samples / 2], 1e-3, &mut eps[..samples], &mut psi[..samples / 2]).unwrap(); // another N
    assert_eq!(allocations() - before, 0);
    // A new step allocates once (the step matrices), then no more.
    inv.invert(&y, 2e-3, &mut eps, &mut psi).unwrap();
    let before = allocations();
    inv.invert(&y, 2e-3, &mut eps, &mut psi).unwrap();
    assert_eq!(allocations() - before, 0);
}

#[test]
fn minimum_phase_plant_has_psi_equal_to_e_y() {
    let d = design_with_zeros(&[], 5);
    assert!(d.unstable_zeros().is_empty());
    assert_relative_eq!(d.m()[(0, 0)], -10.0, epsilon = 1e-15);
    let mut inv = d.inversion();
    assert_eq!(inv.components(), 0);
    let y = test_signal(100);
    let mut psi = vec![0.0; 100];
    inv.invert(&y, 0.01, &mut [], &mut psi).unwrap();
    assert_eq!(psi, y);
}

#[test]
fn inversion_checks_its_arguments() {
    let one = DMatrix::from_element(1, 1, 1.0);
    let e = VectorStableInversion::new(DMatrix::from_element(1, 1, -1.0), one.clone(), one.clone()).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::NotAntiStable { .. })), "{e}");
    let e =
        VectorStableInversion::new(DMatrix::from_element(1, 1, 1.0), DMatrix::zeros(2, 1), one.clone()).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::DimensionMismatch { what: "P", .. })), "{e}");
    let mut inv = VectorStableInversion::new(one.clone(), one.clone(), one).unwrap();
    let (mut eps, mut psi) = (vec![0.0; 10], vec![0.0; 10]);
    assert!(matches!(
        inv.invert(&[0.0; 10], 0.0, &mut eps, &mut psi),
        Err(Error::Input(InputError::InvalidParameter { .. }))
    ));
    assert!(matches!(
        inv.invert(&[0.0; 10], 0.1, &mut eps[..9], &mut psi),
        Err(Error::Input(InputError::LengthMismatch { .. }))
    ));
    assert!(matches!(
        inv.invert(&[0.0; 10], 0.1, &mut eps, &mut psi[..3]),
        Err(Error::Input(InputError::LengthMismatch { .. }))
    ));
}

// ---------------------------------------------------------------------------------------------------------
// The sampled learning map.

#[test]
fn sampled_map_matches_the_existing_cart_pole_map_and_a_time_domain_run() {
    let (d, _) = cart_pole_design();
    let (a, b, _) = cart_pole_linearization();
    let h = 1e-3;
    let continuous = SampledMap::new(d.closed_loop(), &b, d.c_y(), &d.inversion(), h).unwrap();
    let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
    let old = SampledLearningMap::new(&StateFeedback::new(&nf.linearization(), 10.0).unwrap(), h).unwrap();
    let samples = 2000;
    for k in [0usize, 1, 5, 20, 1000] {
        let (new, old) = (continuous.at_harmonic(samples, k).unwrap(), old.at_harmonic(samples, k).unwrap());
        assert!((new - old).norm() < 1e-10 * old.norm(), "k = {k}: {new} vs {old}");
    }
    // The sampled-feedback loop at small w h: b0/(jw + rho) delayed by h/2, to O((w h)^2) and O(h).
    let sampled = d.sampled_map(h).unwrap();
    assert!(sampled.is_stable() && continuous.is_stable());
    for k in [1usize, 5, 20] {
        let w = 2.0 * PI * k as f64 / (samples as f64 * h);
        let got = sampled.at_harmonic(samples, k).unwrap();
        let want = d.learning_map(w) * Complex64::from_polar(1.0, -w * h / 2.0);
        assert!((got / want - 1.0).norm() < 2e-2, "k = {k}: {got} vs {want}");
    }
    // Exact: run the sampled loop z_(i+1) = Phi z_i + Gamma v_i on v = cos(theta i) to periodic steady state,
    // invert e_y, compare psi with Re(H e^(j theta i)).
    let double = double_pendulum();
    let dp =
        LinearDesign::new(&double.0, &double.1, &double.2, &DesignSpec { output_poles: vec![cx(-6.0, 0.0)], rho: 8.0 })
            .unwrap();
    let map = dp.sampled_map(h).unwrap();
    assert!(map.is_stable(), "spectral radius {}", map.spectral_radius());
    let samples = 500;
    let harmonic = 3;
    let theta = 2.0 * PI * harmonic as f64 / samples as f64;
    // Periodic steady state in closed form: z_0 = (I - Phi^N)^-1 Σ Phi^(N-1-i) Gamma v_i.
    let n = 6;
    let (phi, gamma) = (map.phi().clone(), map.gamma().clone());
    let mut acc = DMatrix::zeros(n, 1);
    for i in 0..samples {
        acc = &phi * acc + &gamma * (theta * i as f64).cos();
    }
    let mut phin = DMatrix::identity(n, n);
    for _ in 0..samples {
        phin = &phi * phin;
    }
    let mut z = (DMatrix::identity(n, n) - phin).lu().solve(&acc).unwrap();
    let mut e_y = vec![0.0; samples];
    for (i, e) in e_y.iter_mut().enumerate() {
        *e = (dp.c_y() * &z)[(0, 0)];
        z = &phi * z + &gamma * (theta * i as f64).cos();
    }
    let mut inv = dp.inversion();
    let (mut eps, mut psi) = (vec![0.0; samples * 2], vec![0.0; samples]);
    inv.invert(&e_y, h, &mut eps, &mut psi).unwrap();
    let hz = map.at_harmonic(samples, harmonic).unwrap();
    let max = psi.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (i, p) in psi.iter().enumerate() {
        let want = (hz * Complex64::from_polar(1.0, theta * i as f64)).re;
        assert!((p - want).abs() < 1e-9 * max, "i = {i}: {p} vs {want}");
    }
    let _ = a;
}

#[test]
fn a_fast_cancelled_stable_zero_makes_the_sampled_loop_unstable() {
    // p/u = (s + 2000) / ((s - 1)(s + 1)): r = 1, a stable zero at -2000 1/s that K cancels.
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let c = DMatrix::from_row_slice(1, 2, &[2000.0, 1.0]);
    let d = LinearDesign::new(&a, &b, &c, &DesignSpec { output_poles: vec![], rho: 10.0 }).unwrap();
    assert_relative_eq!(d.slowest_pole_rate(), 10.0, max_relative = 1e-12);
    let at_1ms = d.sampled_map(1e-3).unwrap();
    println!("spectral radius at h = 1 ms: {}", at_1ms.spectral_radius());
    assert!(!at_1ms.is_stable());
    assert!(d.sampled_map(1e-4).unwrap().is_stable());
    // With the feedback acting continuously (only v held) the loop is stable: the hold on K is the cause.
    assert!(SampledMap::new(d.closed_loop(), &b, d.c_y(), &d.inversion(), 1e-3).unwrap().is_stable());
}

#[test]
fn sampled_map_rejects_bad_harmonics() {
    let (d, _) = cart_pole_design();
    let map = d.sampled_map(1e-3).unwrap();
    assert!(matches!(
        map.at_harmonic(1, 0),
        Err(Error::Input(InputError::InvalidHarmonic { samples: 1, harmonic: 0 }))
    ));
    assert!(matches!(map.at_harmonic(10, 6), Err(Error::Input(InputError::InvalidHarmonic { .. }))));
    assert!(map.at_harmonic(10, 5).is_ok());
    let (_, b, _) = cart_pole_linearization();
    assert!(matches!(
        SampledMap::new(d.closed_loop(), &b, d.c_y(), &d.inversion(), -1.0),
        Err(Error::Input(InputError::InvalidParameter { name: "step_s", .. }))
    ));
    assert!(matches!(
        SampledMap::new(d.closed_loop(), &DMatrix::zeros(3, 1), d.c_y(), &d.inversion(), 1e-3),
        Err(Error::Input(InputError::DimensionMismatch { what: "B", .. }))
    ));
}
