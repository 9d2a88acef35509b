//! Scalars for generic evaluation: plain `f64` and truncated Taylor series ([`Jet`]).
//!
//! [`Scalar`] is what the expression tape ([`crate::expr::Program`]) is evaluated over. A [`Jet`] carries the
//! Taylor coefficients `c_0 .. c_order` of a function of one parameter `tau` at `tau = 0`; evaluating a program
//! on jets propagates these coefficients through every operation (automatic differentiation in Taylor mode, see
//! Griewank & Walther, *Evaluating Derivatives*, 2nd ed., ch. 13). Everything is `Copy` and allocation free.
//!
//! The recurrences below index coefficient arrays with the convolution index; they read clearer that way.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A number type that expressions can be evaluated over: `f64` or [`Jet`].
///
/// All functions follow `f64`'s semantics for the value (order-0 part); domain errors give NaN, never a panic.
pub trait Scalar:
    Copy
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// The exact constant `c` (for a jet: all higher coefficients zero).
    fn constant(c: f64) -> Self;
    /// The order-0 part (for `f64`: the number itself).
    fn value(&self) -> f64;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Tangent.
    fn tan(self) -> Self;
    /// Arcsine (NaN outside [-1, 1]).
    fn asin(self) -> Self;
    /// Arccosine (NaN outside [-1, 1]).
    fn acos(self) -> Self;
    /// Arctangent.
    fn atan(self) -> Self;
    /// Hyperbolic sine.
    fn sinh(self) -> Self;
    /// Hyperbolic cosine.
    fn cosh(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Exponential.
    fn exp(self) -> Self;
    /// Natural logarithm (NaN for negative values, -inf at 0).
    fn ln(self) -> Self;
    /// Base-10 logarithm.
    fn log10(self) -> Self;
    /// Square root (NaN for negative values).
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Sign: 1 for positive, -1 for negative, 0 for zero (NaN stays NaN); a constant.
    fn sign(self) -> Self;
    /// Integer power (any base, any sign of `n`).
    fn powi(self, n: i32) -> Self;
    /// Real power `self^e`.
    fn powf(self, e: Self) -> Self;
    /// Four-quadrant arctangent of `self / x` (`self` is y), as `f64::atan2`.
    fn atan2(self, x: Self) -> Self;
    /// The operand with the smaller value.
    fn min(self, o: Self) -> Self;
    /// The operand with the larger value.
    fn max(self, o: Self) -> Self;
}

/// `f64`'s sign with sign(0) = 0 and NaN propagated.
fn sign_f64(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else if x.is_nan() {
        f64::NAN
    } else {
        0.0
    }
}

impl Scalar for f64 {
    fn constant(c: f64) -> Self {
        c
    }
    fn value(&self) -> f64 {
        *self
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn tan(self) -> Self {
        f64::tan(self)
    }
    fn asin(self) -> Self {
        f64::asin(self)
    }
    fn acos(self) -> Self {
        f64::acos(self)
    }
    fn atan(self) -> Self {
        f64::atan(self)
    }
    fn sinh(self) -> Self {
        f64::sinh(self)
    }
    fn cosh(self) -> Self {
        f64::cosh(self)
    }
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
    fn log10(self) -> Self {
        f64::log10(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn abs(self) -> Self {
        f64::abs(self)
    }
    fn sign(self) -> Self {
        sign_f64(self)
    }
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    fn powf(self, e: Self) -> Self {
        f64::powf(self, e)
    }
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
}

/// How many Taylor coefficients a [`Jet`] holds: orders 0 to `JET_CAPACITY - 1` = 7.
pub const JET_CAPACITY: usize = 8;

/// The highest order a jet can have.
const MAX_ORDER: usize = JET_CAPACITY - 1;

/// A truncated Taylor series `sum_{k <= order} c_k tau^k`, `order <= 7`, stored inline (no allocation).
///
/// Coefficient `c_k` is `f^(k)(0) / k!` of the function of `tau` the jet stands for. Binary operations between
/// jets of different order work at the larger order (the missing coefficients of the shorter one are exact
/// zeros). Coefficients above `order` are always stored as zeros, so the derived `PartialEq` compares the series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet {
    coefficients: [f64; JET_CAPACITY],
    order: usize,
}

impl Default for Jet {
    fn default() -> Self {
        Jet::constant(0.0)
    }
}

impl Jet {
    /// The constant `c`: order 0.
    pub const fn constant(c: f64) -> Jet {
        let mut coefficients = [0.0; JET_CAPACITY];
        coefficients[0] = c;
        Jet { coefficients, order: 0 }
    }

    /// The independent variable at `value`: `value + tau`, truncated at `order` (clamped to 7).
    /// At order 0 this is just the constant `value`.
    pub fn variable(value: f64, order: usize) -> Jet {
        let order = order.min(MAX_ORDER);
        let mut jet = Jet::zero(order);
        jet.coefficients[0] = value;
        if order >= 1 {
            jet.coefficients[1] = 1.0;
        }
        jet
    }

    /// The series with the given coefficients `c_0, c_1, ...`: order `len - 1`. An empty slice gives the
    /// constant 0; coefficients past [`JET_CAPACITY`] are dropped (the series is truncated at order 7).
    pub fn from_coefficients(coefficients: &[f64]) -> Jet {
        let n = coefficients.len().clamp(1, JET_CAPACITY);
        let mut jet = Jet::zero(n - 1);
        for (slot, &c) in jet.coefficients.iter_mut().zip(coefficients) {
            *slot = c;
        }
        jet
    }

    /// The zero series of the given order (clamped to 7).
    pub fn zero(order: usize) -> Jet {
        Jet { coefficients: [0.0; JET_CAPACITY], order: order.min(MAX_ORDER) }
    }

    /// Coefficient `c_k`; 0 for `k > order`.
    pub fn coefficient(&self, k: usize) -> f64 {
        if k <= self.order { self.coefficients[k] } else { 0.0 }
    }

    /// The `k`-th derivative with respect to `tau` at 0: `k! c_k`.
    pub fn derivative(&self, k: usize) -> f64 {
        let mut factorial = 1.0;
        for i in 2..=k {
            factorial *= i as f64;
        }
        self.coefficient(k) * factorial
    }

    /// The truncation order.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The coefficients `c_0 ..= c_order` (length `order + 1`).
    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients[..=self.order]
    }

    /// Sets `c_k = v`, raising the order to `k` if it was lower. Returns `false` (and changes nothing) if
    /// `k >= JET_CAPACITY`.
    pub fn set_coefficient(&mut self, k: usize, v: f64) -> bool {
        if k > MAX_ORDER {
            return false;
        }
        self.coefficients[k] = v;
        self.order = self.order.max(k);
        true
    }

    /// The same series at another order: truncated, or extended with zeros (clamped to 7).
    pub fn with_order(self, order: usize) -> Jet {
        let order = order.min(MAX_ORDER);
        let mut jet = Jet::zero(order);
        for k in 0..=order.min(self.order) {
            jet.coefficients[k] = self.coefficients[k];
        }
        jet
    }

    /// The series of `d/dtau` at one order less (requires `order >= 1`; at order 0 gives the zero constant).
    fn d_dtau(self) -> Jet {
        let n = self.order.saturating_sub(1);
        let mut jet = Jet::zero(n);
        if self.order >= 1 {
            for k in 0..=n {
                jet.coefficients[k] = (k + 1) as f64 * self.coefficients[k + 1];
            }
        }
        jet
    }

    /// The series of order `order` with value `c0` whose derivative is `d` (order `order - 1`).
    fn integrate(d: Jet, c0: f64, order: usize) -> Jet {
        let mut jet = Jet::zero(order);
        jet.coefficients[0] = c0;
        for k in 1..=jet.order {
            jet.coefficients[k] = d.coefficient(k - 1) / k as f64;
        }
        jet
    }

    /// `(sin, cos)` of the series, by the coupled recurrence.
    fn sin_cos(self) -> (Jet, Jet) {
        let n = self.order;
        let u = &self.coefficients;
        let mut s = Jet::zero(n);
        let mut c = Jet::zero(n);
        let (s0, c0) = u[0].sin_cos();
        s.coefficients[0] = s0;
        c.coefficients[0] = c0;
        for k in 1..=n {
            let (mut ss, mut cc) = (0.0, 0.0);
            for j in 1..=k {
                let ju = j as f64 * u[j];
                ss += ju * c.coefficients[k - j];
                cc += ju * s.coefficients[k - j];
            }
            s.coefficients[k] = ss / k as f64;
            c.coefficients[k] = -cc / k as f64;
        }
        (s, c)
    }

    /// `(sinh, cosh)` of the series, by the coupled recurrence.
    fn sinh_cosh(self) -> (Jet, Jet) {
        let n = self.order;
        let u = &self.coefficients;
        let mut s = Jet::zero(n);
        let mut c = Jet::zero(n);
        s.coefficients[0] = u[0].sinh();
        c.coefficients[0] = u[0].cosh();
        for k in 1..=n {
            let (mut ss, mut cc) = (0.0, 0.0);
            for j in 1..=k {
                let ju = j as f64 * u[j];
                ss += ju * c.coefficients[k - j];
                cc += ju * s.coefficients[k - j];
            }
            s.coefficients[k] = ss / k as f64;
            c.coefficients[k] = cc / k as f64;
        }
        (s, c)
    }

    /// `w` with `w' = u' (1 + sigma w^2)` and `w_0 = w0`: tan for `sigma = 1`, tanh for `sigma = -1`.
    fn tan_like(self, w0: f64, sigma: f64) -> Jet {
        let n = self.order;
        let u = &self.coefficients;
        let mut w = Jet::zero(n);
        // v = 1 + sigma w^2
        let mut v = [0.0; JET_CAPACITY];
        w.coefficients[0] = w0;
        v[0] = 1.0 + sigma * w0 * w0;
        for k in 1..=n {
            let mut acc = 0.0;
            for j in 1..=k {
                acc += j as f64 * u[j] * v[k - j];
            }
            w.coefficients[k] = acc / k as f64;
            let mut sq = 0.0;
            for i in 0..=k {
                sq += w.coefficients[i] * w.coefficients[k - i];
            }
            v[k] = sigma * sq;
        }
        w
    }

    /// Value `w0` and derivative series `d(self)` integrated: for functions whose derivative is algebraic.
    fn via_derivative(self, w0: f64, derivative: impl FnOnce(Jet, Jet) -> Jet) -> Jet {
        if self.order == 0 {
            return Jet::constant(w0);
        }
        let ut = self.with_order(self.order - 1);
        let d = derivative(ut, self.d_dtau());
        Jet::integrate(d, w0, self.order)
    }
}

impl From<f64> for Jet {
    fn from(c: f64) -> Self {
        Jet::constant(c)
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        let mut w = Jet::zero(self.order.max(o.order));
        for k in 0..=w.order {
            w.coefficients[k] = self.coefficients[k] + o.coefficients[k];
        }
        w
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        let mut w = Jet::zero(self.order.max(o.order));
        for k in 0..=w.order {
            w.coefficients[k] = self.coefficients[k] - o.coefficients[k];
        }
        w
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        // Terms j and k - j are added in pairs, so that a * b and b * a are bit-for-bit equal.
        let (a, b) = (&self.coefficients, &o.coefficients);
        let mut w = Jet::zero(self.order.max(o.order));
        for k in 0..=w.order {
            let mut acc = 0.0;
            for j in 0..=k / 2 {
                let i = k - j;
                acc += if j < i { a[j] * b[i] + a[i] * b[j] } else { a[j] * b[j] };
            }
            w.coefficients[k] = acc;
        }
        w
    }
}

impl Div for Jet {
    type Output = Jet;
    fn div(self, o: Jet) -> Jet {
        let mut w = Jet::zero(self.order.max(o.order));
        let b0 = o.coefficients[0];
        for k in 0..=w.order {
            let mut acc = self.coefficients[k];
            for j in 0..k {
                acc -= w.coefficients[j] * o.coefficients[k - j];
            }
            w.coefficients[k] = acc / b0;
        }
        w
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        let mut w = self;
        for c in &mut w.coefficients[..=self.order] {
            *c = -*c;
        }
        w
    }
}

impl Add<f64> for Jet {
    type Output = Jet;
    fn add(self, c: f64) -> Jet {
        let mut w = self;
        w.coefficients[0] += c;
        w
    }
}

impl Sub<f64> for Jet {
    type Output = Jet;
    fn sub(self, c: f64) -> Jet {
        let mut w = self;
        w.coefficients[0] -= c;
        w
    }
}

impl Mul<f64> for Jet {
    type Output = Jet;
    fn mul(self, c: f64) -> Jet {
        let mut w = self;
        for x in &mut w.coefficients[..=self.order] {
            *x *= c;
        }
        w
    }
}

impl Div<f64> for Jet {
    type Output = Jet;
    fn div(self, c: f64) -> Jet {
        let mut w = self;
        for x in &mut w.coefficients[..=self.order] {
            *x /= c;
        }
        w
    }
}

impl Mul<Jet> for f64 {
    type Output = Jet;
    fn mul(self, j: Jet) -> Jet {
        j * self
    }
}

impl Add<Jet> for f64 {
    type Output = Jet;
    fn add(self, j: Jet) -> Jet {
        j + self
    }
}

impl Sub<Jet> for f64 {
    type Output = Jet;
    fn sub(self, j: Jet) -> Jet {
        -j + self
    }
}

impl Div<Jet> for f64 {
    type Output = Jet;
    fn div(self, j: Jet) -> Jet {
        Jet::constant(self) / j
    }
}

macro_rules! assign_ops {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl $trait for Jet {
            fn $method(&mut self, o: Jet) {
                *self = *self $op o;
            }
        }
        impl $trait<f64> for Jet {
            fn $method(&mut self, o: f64) {
                *self = *self $op o;
            }
        }
    )*};
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl Scalar for Jet {
    fn constant(c: f64) -> Self {
        Jet::constant(c)
    }

    fn value(&self) -> f64 {
        self.coefficients[0]
    }

    fn sin(self) -> Self {
        self.sin_cos().0
    }

    fn cos(self) -> Self {
        self.sin_cos().1
    }

    fn tan(self) -> Self {
        self.tan_like(self.coefficients[0].tan(), 1.0)
    }

    fn asin(self) -> Self {
        self.via_derivative(self.coefficients[0].asin(), |u, du| du / (Jet::constant(1.0) - u * u).sqrt())
    }

    fn acos(self) -> Self {
        self.via_derivative(self.coefficients[0].acos(), |u, du| -du / (Jet::constant(1.0) - u * u).sqrt())
    }

    fn atan(self) -> Self {
        self.via_derivative(self.coefficients[0].atan(), |u, du| du / (u * u + 1.0))
    }

    fn sinh(self) -> Self {
        self.sinh_cosh().0
    }

    fn cosh(self) -> Self {
        self.sinh_cosh().1
    }

    fn tanh(self) -> Self {
        self.tan_like(self.coefficients[0].tanh(), -1.0)
    }

    fn exp(self) -> Self {
        let n = self.order;
        let u = &self.coefficients;
        let mut w = Jet::zero(n);
        w.coefficients[0] = u[0].exp();
        for k in 1..=n {
            let mut acc = 0.0;
            for j in 1..=k {
                acc += j as f64 * u[j] * w.coefficients[k - j];
            }
            w.coefficients[k] = acc / k as f64;
        }
        w
    }

    fn ln(self) -> Self {
        let n = self.order;
        let u = &self.coefficients;
        let mut w = Jet::zero(n);
        w.coefficients[0] = u[0].ln();
        for k in 1..=n {
            let mut acc = 0.0;
            for j in 1..k {
                acc += j as f64 * w.coefficients[j] * u[k - j];
            }
            w.coefficients[k] = (u[k] - acc / k as f64) / u[0];
        }
        w
    }

    fn log10(self) -> Self {
        let mut w = self.ln() * std::f64::consts::LOG10_E;
        // The value exactly as f64::log10 computes it.
        w.coefficients[0] = self.coefficients[0].log10();
        w
    }

    fn sqrt(self) -> Self {
        let n = self.order;
        let u = &self.coefficients;
        let mut w = Jet::zero(n);
        let w0 = u[0].sqrt();
        w.coefficients[0] = w0;
        for k in 1..=n {
            let mut acc = 0.0;
            for j in 1..k {
                acc += w.coefficients[j] * w.coefficients[k - j];
            }
            w.coefficients[k] = (u[k] - acc) / (2.0 * w0);
        }
        w
    }

    /// `sign(c_0) * self`, with `sign(0)` taken as +1 (the value is `|c_0|`).
    fn abs(self) -> Self {
        let mut w = if self.coefficients[0] < 0.0 { -self } else { self };
        w.coefficients[0] = self.coefficients[0].abs();
        w
    }

    /// The constant `sign(c_0)` at the jet's order.
    fn sign(self) -> Self {
        let mut w = Jet::zero(self.order);
        w.coefficients[0] = sign_f64(self.coefficients[0]);
        w
    }

    /// Repeated squaring; negative `n` gives `1 / self^|n|`.
    fn powi(self, n: i32) -> Self {
        let mut result = Jet::zero(self.order);
        result.coefficients[0] = 1.0;
        let mut base = self;
        let mut m = n.unsigned_abs();
        while m > 0 {
            if m & 1 == 1 {
                result *= base;
            }
            m >>= 1;
            if m > 0 {
                base = base * base;
            }
        }
        if n < 0 { Jet::constant(1.0) / result } else { result }
    }

    /// `exp(e ln self)`. The value is `f64::powf(c_0, e_0)`; the higher coefficients need `c_0 > 0` and are
    /// NaN otherwise.
    fn powf(self, e: Self) -> Self {
        let n = self.order.max(e.order);
        let value = self.coefficients[0].powf(e.coefficients[0]);
        let mut w = if self.coefficients[0] > 0.0 {
            (e * self.ln()).exp()
        } else {
            let mut nan = Jet::zero(n);
            for c in &mut nan.coefficients[1..=n] {
                *c = f64::NAN;
            }
            nan
        };
        w.coefficients[0] = value;
        w
    }

    /// Value `f64::atan2(y_0, x_0)`; higher coefficients integrate `(x y' - y x') / (x^2 + y^2)`, which also
    /// holds at `x_0 = 0`.
    fn atan2(self, x: Self) -> Self {
        let n = self.order.max(x.order);
        let y = self.with_order(n);
        let x = x.with_order(n);
        let w0 = y.coefficients[0].atan2(x.coefficients[0]);
        if n == 0 {
            return Jet::constant(w0);
        }
        let (yt, xt) = (y.with_order(n - 1), x.with_order(n - 1));
        let d = (xt * y.d_dtau() - yt * x.d_dtau()) / (xt * xt + yt * yt);
        Jet::integrate(d, w0, n)
    }

    /// The operand with the smaller value (ties and a NaN `o` keep `self`; a NaN `self` gives `o`), at the
    /// larger order.
    fn min(self, o: Self) -> Self {
        let n = self.order.max(o.order);
        let pick_o = o.coefficients[0] < self.coefficients[0] || self.coefficients[0].is_nan();
        if pick_o { o.with_order(n) } else { self.with_order(n) }
    }

    /// The operand with the larger value (ties and a NaN `o` keep `self`; a NaN `self` gives `o`), at the
    /// larger order.
    fn max(self, o: Self) -> Self {
        let n = self.order.max(o.order);
        let pick_o = o.coefficients[0] > self.coefficients[0] || self.coefficients[0].is_nan();
        if pick_o { o.with_order(n) } else { self.with_order(n) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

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
            check_derivatives(
                "ln",
                |j| j.ln(),
                x,
                &[x.ln(), 1.0 / x, -1.0 / (x * x), 2.0 / x.powi(3), -6.0 / x.powi(4)],
            );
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
            check_derivatives(
                "atan2 y",
                |j| j.atan2(Jet::constant(x)),
                y,
                &[y.atan2(x), x / r2, -2.0 * x * y / (r2 * r2)],
            );
            // d/dx atan2(y, x) = -y / r2, d2/dx2 = 2 x y / r2^2
            check_derivatives(
                "atan2 x",
                |j| Jet::constant(y).atan2(j),
                x,
                &[y.atan2(x), -y / r2, 2.0 * x * y / (r2 * r2)],
            );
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
}
