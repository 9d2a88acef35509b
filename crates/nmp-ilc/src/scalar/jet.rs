//! [`Jet`]: a truncated Taylor series with the recurrences of every operation.
//!
//! The recurrences index coefficient arrays with the convolution index; they read clearer that way.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use super::number::{Scalar, sign_f64};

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

    fn sin_cos(self) -> (Self, Self) {
        Jet::sin_cos(self)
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
