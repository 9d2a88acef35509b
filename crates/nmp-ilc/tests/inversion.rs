//! The periodic stable inversion (21)/(30, corrected): the T-periodic solution of the unstable
//! `e' = q e + p e_y` and `psi = e_y - s1_bar e`, against closed forms, and against the literal printed
//! (21a) with forward integration, which loses everything when q T is large.

use std::f64::consts::PI;

use approx::assert_relative_eq;
use nmp_ilc::{CartPoleExperiment, PeriodicStableInversion, StateFeedback};
use num_complex::Complex64;

/// A signal sum_k Re(Y_k e^{j k w t}) as (harmonic k, Y_k) pairs.
type Harmonics = [(f64, Complex64)];

/// e_y(t) = sin(w t) + 0.3 cos(3 w t) = Re(-j e^{j w t}) + Re(0.3 e^{j 3 w t}).
const SIGNAL: [(f64, Complex64); 2] = [(1.0, Complex64::new(0.0, -1.0)), (3.0, Complex64::new(0.3, 0.0))];

fn eval(h: &Harmonics, omega: f64, t: f64) -> f64 {
    h.iter().map(|&(k, y)| (y * Complex64::new(0.0, k * omega * t).exp()).re).sum()
}

/// The periodic solution of e' = q e + p y, in closed form: E_k = p Y_k / (j k w - q).
fn periodic_closed_form(h: &Harmonics, q: f64, p: f64, omega: f64) -> Vec<(f64, Complex64)> {
    h.iter().map(|&(k, y)| (k, y * p / Complex64::new(-q, k * omega))).collect()
}

fn sample(h: &Harmonics, omega: f64, n: usize, step: f64) -> Vec<f64> {
    (0..n).map(|i| eval(h, omega, i as f64 * step)).collect()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m: f64, (x, y)| m.max((x - y).abs()))
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

fn paper_design() -> StateFeedback<4> {
    CartPoleExperiment::paper().design().unwrap()
}

/// The literal printed method: (21a) `e(0) = (1 - e^{q T})^{-1} ∫_0^T e^{q (T - t)} p e_y dt`, then FORWARD
/// integration of `e' = q e + p e_y`. Both use the same interpolant as the library (e_y linear between
/// samples, periodically closed) and integrate it exactly, so the only difference is the direction.
fn naive_forward(q: f64, p: f64, e_y: &[f64], h: f64) -> Vec<f64> {
    let n = e_y.len();
    let x = q * h;
    // ∫_0^h e^{-q s} (y_i (1 - s/h) + y_{i+1} s/h) ds = h (phi0 - phi1) y_i + h phi1 y_{i+1}.
    let phi0 = (1.0 - (-x).exp()) / x;
    let phi1 = (1.0 - (-x).exp() * (1.0 + x)) / (x * x);
    let local = |i: usize| h * (phi0 - phi1) * e_y[i] + h * phi1 * e_y[(i + 1) % n];
    // ∫_0^T e^{q (T - t)} p y dt = Σ_i e^{q (T - t_i)} p local(i).
    let t_total = n as f64 * h;
    let integral: f64 = (0..n).map(|i| (q * (t_total - i as f64 * h)).exp() * p * local(i)).sum();
    let mut e = vec![0.0; n];
    e[0] = integral / (1.0 - (q * t_total).exp());
    for i in 0..n - 1 {
        // e_{i+1} = e^{q h} (e_i + p ∫_0^h e^{-q s} y(t_i + s) ds).
        e[i + 1] = x.exp() * (e[i] + p * local(i));
    }
    e
}

/// The periodic solution matches the closed form with an O(h^2) error (the interpolation of e_y), and
/// psi = e_y - s1_bar e.
#[test]
fn periodic_solution_matches_the_closed_form_to_second_order() {
    let d = paper_design();
    let inv = d.inversion();
    let (q, p, s) = (inv.q1(), inv.p1_bar(), inv.s1_bar());
    let period = 2.0;
    let omega = 2.0 * PI / period;
    let e_exact = periodic_closed_form(&SIGNAL, q, p, omega);
    let mut errors = Vec::new();
    for n in [100usize, 200, 400, 800] {
        let h = period / n as f64;
        let y = sample(&SIGNAL, omega, n, h);
        let (mut e, mut psi) = (vec![0.0; n], vec![0.0; n]);
        inv.invert(&y, h, &mut e, &mut psi).unwrap();
        let exact = sample(&e_exact, omega, n, h);
        let err = max_abs_diff(&e, &exact);
        errors.push(err);
        // psi = e_y - s1_bar e, sample by sample.
        for i in 0..n {
            assert_relative_eq!(psi[i], y[i] - s * e[i], epsilon = 1e-14, max_relative = 1e-14);
        }
        // And psi against its closed form, to the same order: error s1_bar * err.
        let psi_exact: Vec<f64> = (0..n).map(|i| y[i] - s * exact[i]).collect();
        assert!(max_abs_diff(&psi, &psi_exact) <= 1.0001 * s.abs() * err + 1e-14);
        // Relative to the size of e: small already at N = 100.
        assert!(err < 1e-2 * max_abs(&exact), "N = {n}: error {err:e}, max |e| = {:e}", max_abs(&exact));
    }
    let ratios: Vec<f64> = errors.windows(2).map(|w| w[0] / w[1]).collect();
    let shown: Vec<String> = errors.iter().map(|e| format!("{e:.3e}")).collect();
    println!("O(h^2): max errors for N = 100, 200, 400, 800: {shown:?}, ratios {ratios:.3?}");
    for r in ratios {
        assert!((3.6..4.4).contains(&r), "error ratio when N doubles: {r}");
    }
}

/// Consistency with the ODE at every sample, including across the wrap from t = T - h to t = T = 0 (the
/// solution is periodic): the trapezoidal residual of e' = q e + p e_y is O(h^2) everywhere.
#[test]
fn periodic_solution_satisfies_the_ode_across_the_period_boundary() {
    let inv = PeriodicStableInversion::new(4.0, -0.6, 1.0).unwrap();
    let (q, p) = (inv.q1(), inv.p1_bar());
    let (n, period) = (1000usize, 2.0);
    let h = period / n as f64;
    let omega = 2.0 * PI / period;
    let y = sample(&SIGNAL, omega, n, h);
    let mut e = vec![0.0; n];
    inv.periodic_solution(&y, h, &mut e).unwrap();
    let residual = |i: usize| {
        let j = (i + 1) % n;
        (e[j] - e[i]) / h - (q * (e[i] + e[j]) + p * (y[i] + y[j])) / 2.0
    };
    let worst = (0..n).map(|i| residual(i).abs()).fold(0.0, f64::max);
    let wrap = residual(n - 1).abs();
    println!("ODE residual: worst {worst:.3e}, at the wrap {wrap:.3e}");
    assert!(worst < 1e-4, "residual {worst:e}");
    // A non-periodic solution (e(T) != e(0)) would give a residual of order |e(T) - e(0)| / h at the wrap.
    assert!(wrap < 1e-4, "residual at the wrap {wrap:e}");
    // Time-invariance: a cyclic shift of e_y shifts e.
    let shift = 137;
    let y_shifted: Vec<f64> = (0..n).map(|i| y[(i + shift) % n]).collect();
    let mut e_shifted = vec![0.0; n];
    inv.periodic_solution(&y_shifted, h, &mut e_shifted).unwrap();
    for i in 0..n {
        assert_relative_eq!(e_shifted[i], e[(i + shift) % n], epsilon = 1e-13, max_relative = 1e-11);
    }
}

/// q1 T = 40 (q1 = 20, T = 2, N = 2000): the backward (stable) sweep still matches the closed form, the
/// literal forward method loses everything. At q1 T = 4 both agree, which validates the naive code.
#[test]
fn large_q_t_needs_the_stable_direction() {
    let (period, n) = (2.0, 2000usize);
    let h = period / n as f64;
    let omega = 2.0 * PI / period;
    let y = sample(&SIGNAL, omega, n, h);
    let p = -0.7;

    // q T = 4: the naive forward method is fine and agrees with the library to rounding.
    let inv = PeriodicStableInversion::new(2.0, p, 1.0).unwrap();
    let mut e = vec![0.0; n];
    inv.periodic_solution(&y, h, &mut e).unwrap();
    let naive = naive_forward(2.0, p, &y, h);
    let agree = max_abs_diff(&naive, &e) / max_abs(&e);
    assert!(agree < 1e-10, "naive vs library at q T = 4: {agree:e}");

    // q T = 40.
    let q = 20.0;
    let inv = PeriodicStableInversion::new(q, p, 1.0).unwrap();
    inv.periodic_solution(&y, h, &mut e).unwrap();
    let exact = sample(&periodic_closed_form(&SIGNAL, q, p, omega), omega, n, h);
    let scale = max_abs(&exact);
    let ours = max_abs_diff(&e, &exact) / scale;
    // That error is the O(h^2) interpolation of e_y (about (3 w h)^2 / 12 * 0.3 ~ 2e-6 for the third
    // harmonic), not amplified rounding: it falls 4x when N doubles.
    let (n2, h2) = (2 * n, h / 2.0);
    let mut e2 = vec![0.0; n2];
    inv.periodic_solution(&sample(&SIGNAL, omega, n2, h2), h2, &mut e2).unwrap();
    let ours2 = max_abs_diff(&e2, &sample(&periodic_closed_form(&SIGNAL, q, p, omega), omega, n2, h2)) / scale;
    assert!((3.6..4.4).contains(&(ours / ours2)), "q T = 40, N = 2000 vs 4000: {ours:e} vs {ours2:e}");
    let naive = naive_forward(q, p, &y, h);
    let theirs = naive.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    println!("q1 T = 40: stable inversion relative error {ours:.3e}, printed (21a) + forward {theirs:.3e}");
    assert!(ours < 5e-6, "stable inversion at q T = 40: relative error {ours:e}");
    assert!(theirs > 1.0 || !theirs.is_finite(), "the naive method should fail at q T = 40: {theirs:e}");
}

/// The inversion's frequency response: for e_y = cos(w t) the periodic psi is Re(G e^{j w t}) with
/// G = 1 - s1_bar p1_bar / (j w - q1) = (j w + q1) / (j w - q1) (all-pass), since s1_bar p1_bar = -2 q1.
#[test]
fn inversion_frequency_response_is_the_all_pass() {
    let d = paper_design();
    let inv = d.inversion();
    let q1 = d.q1();
    assert_relative_eq!(inv.s1_bar() * inv.p1_bar(), -2.0 * q1, max_relative = 1e-12);
    let (period, n) = (2.0, 4000usize);
    let h = period / n as f64;
    for k in 1..=3 {
        let omega = 2.0 * PI * k as f64 / period;
        let y: Vec<f64> = (0..n).map(|i| (omega * i as f64 * h).cos()).collect();
        let (mut e, mut psi) = (vec![0.0; n], vec![0.0; n]);
        inv.invert(&y, h, &mut e, &mut psi).unwrap();
        let g = Complex64::new(q1, omega) / Complex64::new(-q1, omega);
        let expected: Vec<f64> = (0..n).map(|i| (g * Complex64::new(0.0, omega * i as f64 * h).exp()).re).collect();
        let err = max_abs_diff(&psi, &expected);
        // The measured response: the DFT coefficient of psi at harmonic k.
        let measured: Complex64 = psi
            .iter()
            .enumerate()
            .map(|(i, &v)| Complex64::new(0.0, -omega * i as f64 * h).exp() * v)
            .sum::<Complex64>()
            * (2.0 / n as f64);
        println!("k = {k}: G = {g:.6}, measured {measured:.6}, max |psi - Re(G e^jwt)| = {err:.3e}");
        assert!(err < 1e-5, "k = {k}: {err:e}");
        assert!((measured - g).norm() < 1e-5, "k = {k}: measured {measured} vs {g}");
        assert_relative_eq!(measured.norm(), 1.0, epsilon = 1e-5);
    }
}
