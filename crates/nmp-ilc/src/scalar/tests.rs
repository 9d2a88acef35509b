//! Jets against closed-form derivatives, the f64 semantics of every function.
#![allow(clippy::needless_range_loop)]
use super::*;
use approx::assert_relative_eq;
use proptest::prelude::*;
use std::ops::Neg;

const FACT: [f64; 8] = [1.0, 1.0, 2.0, 6.0, 24.0, 120.0, 720.0, 5040.0];

/// Checks the jet of f(x0 + tau) against closed-form derivatives f, f', f'', ...
fn check_derivatives(name: &str, f: impl Fn(Jet) -> Jet, x0: f64, derivatives: &[f64]) {
    let jet = f(Jet::variable(x0, derivatives.len() - 1));
    assert_eq!(jet.order(), derivatives.len() - 1, "{name}");
    for (k, d) in derivatives.iter().enumerate() {
        let expected = d / FACT[k];
        let got = jet.coefficient(k);
        assert!(
            (got - expected).abs() <= 1e-12 * (1.0 + expected.abs()),
            "{name} at {x0}: c_{k} = {got}, expected {expected}"
        );
    }
}

/// Bit-for-bit equality of two floats (the values in these tests are exactly representable).
fn assert_exact(a: f64, b: f64) {
    assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b}");
}

fn assert_jet_eq(a: Jet, b: Jet, tol: f64) {
    let n = a.order().max(b.order());
    for k in 0..=n {
        let (x, y) = (a.coefficient(k), b.coefficient(k));
        assert!((x - y).abs() <= tol * (1.0 + x.abs().max(y.abs())), "c_{k}: {x} vs {y}\n{a:?}\n{b:?}");
    }
}

#[test]
fn constructors_and_accessors() {
    let c = Jet::constant(2.5);
    assert_eq!(c.order(), 0);
    assert_eq!(c.coefficients(), &[2.5]);
    let v = Jet::variable(1.5, 3);
    assert_eq!(v.coefficients(), &[1.5, 1.0, 0.0, 0.0]);
    assert_eq!(Jet::variable(1.0, 100).order(), 7);
    let f = Jet::from_coefficients(&[1.0, 2.0, 3.0]);
    assert_eq!(f.order(), 2);
    assert_exact(f.coefficient(2), 3.0);
    assert_exact(f.coefficient(5), 0.0);
    assert_eq!(Jet::from_coefficients(&[]), Jet::constant(0.0));
    assert_eq!(Jet::from_coefficients(&[1.0; 12]).order(), 7);
    let mut g = Jet::constant(1.0);
    assert!(g.set_coefficient(4, 2.0));
    assert_eq!(g.order(), 4);
    assert_eq!(g.coefficients(), &[1.0, 0.0, 0.0, 0.0, 2.0]);
    assert!(!g.set_coefficient(8, 1.0));
    assert_exact(g.derivative(4), 48.0);
    assert_eq!(g.with_order(2).coefficients(), &[1.0, 0.0, 0.0]);
    assert_eq!(Jet::default(), Jet::constant(0.0));
}

#[test]
fn f64_scalar_semantics() {
    assert_exact(Scalar::sign(0.0), 0.0);
    assert_exact(Scalar::sign(-0.0), 0.0);
    assert_exact(Scalar::sign(3.0), 1.0);
    assert_exact(Scalar::sign(-3.0), -1.0);
    assert!(Scalar::sign(f64::NAN).is_nan());
    assert_exact(Scalar::min(1.0, 2.0), 1.0);
    assert_exact(Scalar::max(1.0, 2.0), 2.0);
    assert_exact(Scalar::abs(-2.0), 2.0);
    assert_exact(<f64 as Scalar>::constant(3.0).value(), 3.0);
    assert_exact(Scalar::powi(-2.0, 3), -8.0);
    assert_exact(Scalar::atan2(1.0, 0.0), std::f64::consts::FRAC_PI_2);
}

#[test]
fn arithmetic_mixed_orders() {
    let a = Jet::from_coefficients(&[1.0, 2.0, 3.0]);
    let b = Jet::from_coefficients(&[2.0, -1.0]);
    assert_eq!((a + b).coefficients(), &[3.0, 1.0, 3.0]);
    assert_eq!((a - b).coefficients(), &[-1.0, 3.0, 3.0]);
    assert_eq!((b - a).coefficients(), &[1.0, -3.0, -3.0]);
    // (1 + 2t + 3t^2)(2 - t) = 2 + 3t + 4t^2 - 3t^3 -> truncated at 2
    assert_eq!((a * b).coefficients(), &[2.0, 3.0, 4.0]);
    assert_jet_eq((a * b) / b, a, 1e-15);
    assert_eq!((-a).coefficients(), &[-1.0, -2.0, -3.0]);
    assert_eq!((a * 2.0).coefficients(), &[2.0, 4.0, 6.0]);
    assert_eq!((2.0 * a).coefficients(), &[2.0, 4.0, 6.0]);
    assert_eq!((a + 1.0).coefficients(), &[2.0, 2.0, 3.0]);
    assert_eq!((1.0 - a).coefficients(), &[0.0, -2.0, -3.0]);
    assert_eq!((a / 2.0).coefficients(), &[0.5, 1.0, 1.5]);
    assert_jet_eq(1.0 / (1.0 / a), a, 1e-15);
    let mut c = a;
    c += b;
    c -= b;
    c *= b;
    c /= b;
    c *= 3.0;
    c /= 3.0;
    c += 1.0;
    c -= 1.0;
    assert_jet_eq(c, a, 1e-15);
    // Constants combine at order 0.
    assert_eq!((Jet::constant(2.0) * Jet::constant(3.0)).order(), 0);
}

#[test]
fn multiplication_commutes_exactly() {
    let a = Jet::from_coefficients(&[0.1, 0.7, -1.3, 2.9, 0.31, -0.77, 1.0 / 3.0, 0.2]);
    let b = Jet::from_coefficients(&[1.0 / 7.0, -0.3, 0.11, 5.0, -2.5]);
    assert_eq!(a * b, b * a);
    assert_eq!((a * b).order(), 7);
}

#[test]
fn known_series_at_order_seven() {
    let t = Jet::variable(0.0, 7);
    let exp = t.exp();
    let sin = t.sin();
    let cos = t.cos();
    let ln1p = (t + 1.0).ln();
    let geo = 1.0 / (1.0 - t);
    let atan = t.atan();
    let sqrt = (t + 1.0).sqrt();
    let mut binom = 1.0;
    for k in 0..8 {
        assert_relative_eq!(exp.coefficient(k), 1.0 / FACT[k], epsilon = 1e-16);
        let s = if k % 2 == 1 { (-1f64).powi((k as i32 - 1) / 2) / FACT[k] } else { 0.0 };
        assert_relative_eq!(sin.coefficient(k), s, epsilon = 1e-16);
        let c = if k % 2 == 0 { (-1f64).powi(k as i32 / 2) / FACT[k] } else { 0.0 };
        assert_relative_eq!(cos.coefficient(k), c, epsilon = 1e-16);
        let l = if k == 0 { 0.0 } else { (-1f64).powi(k as i32 + 1) / k as f64 };
        assert_relative_eq!(ln1p.coefficient(k), l, epsilon = 1e-15);
        assert_relative_eq!(geo.coefficient(k), 1.0, epsilon = 1e-15);
        let a = if k % 2 == 1 { (-1f64).powi((k as i32 - 1) / 2) / k as f64 } else { 0.0 };
        assert_relative_eq!(atan.coefficient(k), a, epsilon = 1e-15);
        // binomial(1/2, k)
        assert_relative_eq!(sqrt.coefficient(k), binom, epsilon = 1e-15);
        binom *= (0.5 - k as f64) / (k as f64 + 1.0);
    }
}

#[test]
fn every_function_matches_closed_form_derivatives() {
    for &x in &[0.3f64, -0.7, 1.2] {
        let (s, c) = x.sin_cos();
        check_derivatives("sin", |j| j.sin(), x, &[s, c, -s, -c, s]);
        check_derivatives("cos", |j| j.cos(), x, &[c, -s, -c, s, c]);
        let t = x.tan();
        let q = 1.0 + t * t;
        check_derivatives("tan", |j| j.tan(), x, &[t, q, 2.0 * t * q, 2.0 * q * q + 4.0 * t * t * q]);
        let e = x.exp();
        check_derivatives("exp", |j| j.exp(), x, &[e, e, e, e, e]);
        let (sh, ch) = (x.sinh(), x.cosh());
        check_derivatives("sinh", |j| j.sinh(), x, &[sh, ch, sh, ch]);
        check_derivatives("cosh", |j| j.cosh(), x, &[ch, sh, ch, sh]);
        let th = x.tanh();
        let r = 1.0 - th * th;
        check_derivatives("tanh", |j| j.tanh(), x, &[th, r, -2.0 * th * r, -2.0 * r * r + 4.0 * th * th * r]);
        let p = 1.0 + x * x;
        check_derivatives(
            "atan",
            |j| j.atan(),
            x,
            &[x.atan(), 1.0 / p, -2.0 * x / (p * p), (6.0 * x * x - 2.0) / (p * p * p)],
        );
        for n in [-3, -1, 0, 1, 2, 5] {
            let nf = n as f64;
            check_derivatives(
                "powi",
                |j| j.powi(n),
                x,
                &[
                    x.powi(n),
                    nf * x.powi(n - 1),
                    nf * (nf - 1.0) * x.powi(n - 2),
                    nf * (nf - 1.0) * (nf - 2.0) * x.powi(n - 3),
                ],
            );
        }
        let sg = x.signum();
        check_derivatives("abs", |j| j.abs(), x, &[x.abs(), sg, 0.0, 0.0]);
        check_derivatives("sign", |j| j.sign(), x, &[sg, 0.0, 0.0]);
        // a^x with a constant base
        let a: f64 = 2.5;
        let la = a.ln();
        let ax = a.powf(x);
        check_derivatives("powf base", |j| Jet::constant(a).powf(j), x, &[ax, la * ax, la * la * ax]);
    }
    for &x in &[0.3f64, 1.7, 4.0] {
        let l10 = std::f64::consts::LN_10;
        check_derivatives("ln", |j| j.ln(), x, &[x.ln(), 1.0 / x, -1.0 / (x * x), 2.0 / x.powi(3), -6.0 / x.powi(4)]);
        check_derivatives("log10", |j| j.log10(), x, &[x.log10(), 1.0 / (x * l10), -1.0 / (x * x * l10)]);
        check_derivatives(
            "sqrt",
            |j| j.sqrt(),
            x,
            &[x.sqrt(), 0.5 / x.sqrt(), -0.25 * x.powf(-1.5), 0.375 * x.powf(-2.5)],
        );
        let e = 1.3;
        check_derivatives(
            "powf",
            |j| j.powf(Jet::constant(e)),
            x,
            &[x.powf(e), e * x.powf(e - 1.0), e * (e - 1.0) * x.powf(e - 2.0)],
        );
    }
    for &x in &[0.3f64, -0.6, 0.0] {
        let r = 1.0 - x * x;
        let d = [x.asin(), r.powf(-0.5), x * r.powf(-1.5), r.powf(-1.5) + 3.0 * x * x * r.powf(-2.5)];
        check_derivatives("asin", |j| j.asin(), x, &d);
        let d = [x.acos(), -d[1], -d[2], -d[3]];
        check_derivatives("acos", |j| j.acos(), x, &d);
    }
}

#[test]
fn atan2_values_and_derivatives() {
    for &(y, x) in &[(0.5f64, 1.0f64), (0.5, -1.0), (-0.5, -1.0), (-0.5, 1.0), (1.0, 0.0), (-2.0, 0.0)] {
        let r2 = x * x + y * y;
        // d/dy atan2(y, x) = x / r2, d2/dy2 = -2 x y / r2^2
        check_derivatives("atan2 y", |j| j.atan2(Jet::constant(x)), y, &[y.atan2(x), x / r2, -2.0 * x * y / (r2 * r2)]);
        // d/dx atan2(y, x) = -y / r2, d2/dx2 = 2 x y / r2^2
        check_derivatives("atan2 x", |j| Jet::constant(y).atan2(j), x, &[y.atan2(x), -y / r2, 2.0 * x * y / (r2 * r2)]);
    }
    // atan2(sin t, cos t) = t in every quadrant (away from the branch cut at pi).
    for &t0 in &[0.2, 1.0, std::f64::consts::FRAC_PI_2, 2.5, -2.5, -1.0] {
        let t = Jet::variable(t0, 7);
        let (s, c) = (t.sin(), t.cos());
        assert_jet_eq(s.atan2(c), t, 1e-13);
        // and with a scaled radius
        assert_jet_eq((s * 3.0).atan2(c * 3.0), t, 1e-13);
    }
    assert_eq!(Jet::constant(1.0).atan2(Jet::constant(-1.0)).order(), 0);
}

#[test]
fn composition_identities_at_order_seven() {
    for &x0 in &[0.3, 0.8, -0.4] {
        let x = Jet::from_coefficients(&[x0, 1.0, -0.3, 0.2, 0.1, -0.05, 0.02, 0.01]);
        let one = Jet::constant(1.0);
        let (s, c) = (x.sin(), x.cos());
        assert_jet_eq(s * s + c * c, one, 1e-14);
        assert_jet_eq(x.tan(), s / c, 1e-13);
        assert_jet_eq(x.tan().atan(), x, 1e-13);
        assert_jet_eq(x.sin().asin(), x, 1e-13);
        // acos near cos(x0) ~ 1 loses digits to 1 - u^2 (conditioning, not the recurrence).
        assert_jet_eq(x.cos().acos().abs(), x.abs(), 1e-9);
        let (sh, ch) = (x.sinh(), x.cosh());
        assert_jet_eq(ch * ch - sh * sh, one, 1e-13);
        assert_jet_eq(x.tanh(), sh / ch, 1e-13);
        assert_jet_eq(x.exp().ln(), x, 1e-13);
        assert_jet_eq(x.powi(5), x * x * x * x * x, 1e-13);
        assert_jet_eq(x.powi(-3), one / (x * x * x), 1e-13);
        assert_jet_eq(x.powi(2).sqrt(), x.abs(), 1e-13);
        let xp = x * x + 0.5;
        assert_jet_eq(xp.ln().exp(), xp, 1e-13);
        assert_jet_eq(xp.sqrt() * xp.sqrt(), xp, 1e-13);
        assert_jet_eq(xp.log10() * std::f64::consts::LN_10, xp.ln(), 1e-13);
        let e = Jet::from_coefficients(&[1.7, 0.3, 0.1]);
        assert_jet_eq(xp.powf(e), (e * xp.ln()).exp(), 1e-13);
        assert_jet_eq(xp.powf(Jet::constant(3.0)), xp.powi(3), 1e-13);
    }
}

#[test]
fn special_cases() {
    // powf with a non-positive base: value as f64, NaN derivatives.
    let w = Jet::variable(-2.0, 3).powf(Jet::constant(2.0));
    assert_exact(w.value(), 4.0);
    assert!(w.coefficients()[1..].iter().all(|c| c.is_nan()));
    let w = Jet::variable(0.0, 2).powf(Jet::constant(2.5));
    assert_exact(w.value(), 0.0);
    assert!(w.coefficient(1).is_nan());
    // powf of order-0 jets is just f64's.
    assert_eq!(Jet::constant(-2.0).powf(Jet::constant(2.0)), Jet::constant(4.0));
    // powi with negative bases and exponents
    check_derivatives("powi neg", |j| j.powi(-2), -1.5, &[(-1.5f64).powi(-2), 2.0 / 1.5f64.powi(3)]);
    let w = Jet::variable(3.0, 7).powi(i32::MIN);
    assert_exact(w.value(), 0.0);
    // abs at zero follows +1
    assert_eq!(Jet::variable(0.0, 2).abs().coefficients(), &[0.0, 1.0, 0.0]);
    assert_eq!(Jet::variable(-0.0, 1).abs().value().to_bits(), 0.0f64.to_bits());
    // sign is a constant at the jet's order
    assert_eq!(Jet::variable(-3.0, 2).sign().coefficients(), &[-1.0, 0.0, 0.0]);
    assert_eq!(Jet::variable(0.0, 1).sign().coefficients(), &[0.0, 0.0]);
    // min / max pick an operand, at the larger order
    let a = Jet::variable(1.0, 2);
    let b = Jet::constant(2.0);
    assert_eq!(a.min(b), a);
    assert_eq!(a.max(b), b.with_order(2));
    assert_eq!(b.min(a), a);
    assert_eq!(b.max(a), b.with_order(2));
    assert_eq!(Jet::constant(f64::NAN).min(b), b);
    assert_eq!(b.max(Jet::constant(f64::NAN)), b);
    // domain errors give NaN, never panic
    assert!(Jet::variable(-1.0, 3).ln().value().is_nan());
    assert!(Jet::variable(-1.0, 3).sqrt().value().is_nan());
    assert!(Jet::variable(2.0, 3).asin().value().is_nan());
    assert!(Jet::variable(0.0, 3).sqrt().coefficient(1).is_infinite());
}

fn jet_strategy() -> impl Strategy<Value = Jet> {
    (-2.0f64..2.0, prop::collection::vec(-1.0f64..1.0, 0..7)).prop_map(|(c0, rest)| {
        let mut all = vec![c0];
        all.extend(rest);
        Jet::from_coefficients(&all)
    })
}

proptest! {
    #[test]
    fn identities_hold_for_random_jets(x in jet_strategy(), y in jet_strategy()) {
        let one = Jet::constant(1.0);
        let (s, c) = (x.sin(), x.cos());
        assert_jet_eq(s * s + c * c, one, 1e-12);
        let p = x * x + 0.5;
        assert_jet_eq(p.ln().exp(), p, 1e-10);
        assert_jet_eq(p.sqrt() * p.sqrt(), p, 1e-10);
        assert_jet_eq(x.exp() * (-x).exp(), one, 1e-10);
        assert_jet_eq((x * p) / p, x, 1e-10);
        assert_jet_eq(x.atan().tan(), x, 1e-9);
        let n = x.order().max(y.order());
        assert_eq!((x * y).order(), n);
        // first-order part of atan2 vs the chain rule of f64
        let r = y.value() * y.value() + p.value() * p.value();
        let w = y.atan2(p);
        prop_assert!((w.value() - y.value().atan2(p.value())).abs() < 1e-15);
        if n >= 1 {
            let d = (p.value() * y.coefficient(1) - y.value() * p.coefficient(1)) / r;
            prop_assert!((w.coefficient(1) - d).abs() <= 1e-12 * (1.0 + d.abs()));
        }
        assert_jet_eq(x.powi(3), x * x * x, 1e-12);
    }
}

/// Every function of a [`Dual`] against the first-order jet: the same value bit for bit (both are the f64
/// operation) and the same derivative to rounding, at random points and directions.
fn dual_matches_first_order_jet(name: &str, f: impl Fn(Dual) -> Dual, g: impl Fn(Jet) -> Jet, x: f64, dx: f64) {
    let d = f(Dual::new(x, dx));
    let j = g(Jet::from_coefficients(&[x, dx]));
    let (dv, jv) = (d.value, j.coefficient(0));
    assert!(dv.to_bits() == jv.to_bits() || (dv.is_nan() && jv.is_nan()), "{name}({x}): value {dv} vs {jv}");
    let (dd, jd) = (d.derivative, j.coefficient(1));
    if jd.is_nan() {
        assert!(dd.is_nan() || !jd.is_finite(), "{name}({x}; {dx}): derivative {dd} vs {jd}");
    } else {
        assert!((dd - jd).abs() <= 1e-12 * (1.0 + jd.abs()), "{name}({x}; {dx}): derivative {dd} vs {jd}");
    }
}

proptest! {
    #[test]
    fn duals_are_first_order_jets(x in -3.0f64..3.0, y in 0.05f64..3.0, dx in -2.0f64..2.0, dy in -2.0f64..2.0, n in -4i32..5) {
        macro_rules! unary {
            ($($f:ident),*) => { $( dual_matches_first_order_jet(stringify!($f), |a| a.$f(), |a| a.$f(), x, dx); )* };
        }
        unary!(sin, cos, tan, atan, sinh, cosh, tanh, exp, abs, sign, neg);
        let u = x / 3.5;
        dual_matches_first_order_jet("asin", |a| a.asin(), |a| a.asin(), u, dx);
        dual_matches_first_order_jet("acos", |a| a.acos(), |a| a.acos(), u, dx);
        dual_matches_first_order_jet("ln", |a| a.ln(), |a| a.ln(), y, dx);
        dual_matches_first_order_jet("log10", |a| a.log10(), |a| a.log10(), y, dx);
        dual_matches_first_order_jet("sqrt", |a| a.sqrt(), |a| a.sqrt(), y, dx);
        dual_matches_first_order_jet("powi", |a| a.powi(n), |a| a.powi(n), y, dx);
        let (p, q) = (Dual::new(y, dy), Jet::from_coefficients(&[y, dy]));
        dual_matches_first_order_jet("powf", |a| a.powf(p), |a| a.powf(q), y, dx);
        let (p, q) = (Dual::new(x, dy), Jet::from_coefficients(&[x, dy]));
        dual_matches_first_order_jet("atan2", |a| a.atan2(p), |a| a.atan2(q), y, dx);
        dual_matches_first_order_jet("min", |a| a.min(p), |a| a.min(q), y, dx);
        dual_matches_first_order_jet("max", |a| a.max(p), |a| a.max(q), y, dx);
        dual_matches_first_order_jet("mul", |a| a * p, |a| a * q, y, dx);
        dual_matches_first_order_jet("div", |a| a / p, |a| a / q, y, dx);
        dual_matches_first_order_jet("add", |a| a + p, |a| a + q, y, dx);
        dual_matches_first_order_jet("sub", |a| a - p, |a| a - q, y, dx);
    }
}

/// A constant stays a constant where the slope is not finite (sqrt at 0, ln at 0), as a jet of order 0.
#[test]
fn dual_constants_have_no_derivative_even_at_singular_points() {
    assert_exact(Dual::constant(0.0).sqrt().derivative, 0.0);
    assert_exact(Dual::constant(0.0).ln().derivative, 0.0);
    assert!(Dual::new(0.0, 1.0).sqrt().derivative.is_infinite());
    assert!(Dual::new(-1.0, 1.0).powf(Dual::constant(0.5)).derivative.is_nan());
}

/// The memo behind `Scalar::sin` and `Scalar::cos` for f64: hit or miss, the values are `f64::sin` and
/// `f64::cos` bit for bit (computed here one by one, out of the compiler's sight), for any angle, repeated
/// or not, and for the special values.
fn assert_memo_bits(x: f64) {
    if x.is_nan() {
        let (s, c) = super::number::sin_cos(x);
        assert!(s.is_nan() && c.is_nan(), "{x}");
        return;
    }
    let (s, c) = (std::hint::black_box(x).sin(), std::hint::black_box(x).cos());
    for _ in 0..2 {
        // The first round may miss, the second hits on x.
        let (ms, mc) = (Scalar::sin(x), Scalar::cos(x));
        assert_eq!((ms.to_bits(), mc.to_bits()), (s.to_bits(), c.to_bits()), "x = {x:e}");
        let (ms, mc) = super::number::sin_cos(x);
        assert_eq!((ms.to_bits(), mc.to_bits()), (s.to_bits(), c.to_bits()), "x = {x:e}");
    }
}

#[test]
fn the_sine_and_cosine_memo_gives_the_functions_bits_at_special_values() {
    let nan_payload = f64::from_bits(f64::NAN.to_bits() ^ 1);
    for x in [0.0, -0.0, 1e-300, -1e-300, 1.0, -1.0, 1e22, f64::MAX, f64::INFINITY, f64::NEG_INFINITY] {
        assert_memo_bits(x);
    }
    // NaN in, NaN out, whatever the payload (the memo starts on the default NaN).
    for x in [f64::NAN, nan_payload] {
        let (s, c) = super::number::sin_cos(x);
        assert!(s.is_nan() && c.is_nan(), "{x}");
    }
    // Alternating angles: every call a miss.
    for k in 0..100 {
        assert_memo_bits(if k % 2 == 0 { 0.3 } else { -0.3 } * k as f64);
    }
}

proptest! {
    #[test]
    fn the_sine_and_cosine_memo_gives_the_functions_bits(x in proptest::num::f64::ANY, y in -10.0f64..10.0) {
        assert_memo_bits(x);
        assert_memo_bits(y);
        assert_memo_bits(x);
    }
}
