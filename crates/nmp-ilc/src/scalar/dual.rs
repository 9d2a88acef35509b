//! [`Dual`]: a value and one directional derivative (forward mode of first order), the cheap special case of
//! a first-order [`super::Jet`] for the per-sample derivatives of the loop (the rate `p' = Dh(z) z'` of a
//! tracked output).

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use super::number::{Scalar, sign_f64};

/// `value + derivative eps` with `eps^2 = 0`: `f(Dual(a, da)) = Dual(f(a), f'(a) da)`.
///
/// The value follows `f64`'s semantics exactly (it is the `f64` operation); the derivative is the one a
/// first-order [`super::Jet`] carries (the same conventions at kinks: `abs` and `min`/`max` pick a branch by the
/// value, `sign` is a constant, `powf` of a non-positive base has a NaN derivative).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual {
    /// The value.
    pub value: f64,
    /// The derivative along the chosen direction.
    pub derivative: f64,
}

impl Dual {
    /// `value + derivative eps`.
    pub const fn new(value: f64, derivative: f64) -> Dual {
        Dual { value, derivative }
    }

    fn chain(value: f64, slope: f64, d: f64) -> Dual {
        // A constant (d = 0) stays a constant even where the slope is infinite or NaN (as a jet of order 0).
        Dual { value, derivative: if d == 0.0 { 0.0 } else { slope * d } }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.value + o.value, self.derivative + o.derivative)
    }
}

impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.value - o.value, self.derivative - o.derivative)
    }
}

impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.value * o.value, self.derivative * o.value + self.value * o.derivative)
    }
}

impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        let w = self.value / o.value;
        Dual::new(w, (self.derivative - w * o.derivative) / o.value)
    }
}

impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual::new(-self.value, -self.derivative)
    }
}

macro_rules! assign {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for Dual {
            fn $method(&mut self, o: Dual) {
                *self = *self $op o;
            }
        }
    };
}
assign!(AddAssign, add_assign, +);
assign!(SubAssign, sub_assign, -);
assign!(MulAssign, mul_assign, *);
assign!(DivAssign, div_assign, /);

impl Scalar for Dual {
    fn constant(c: f64) -> Self {
        Dual::new(c, 0.0)
    }
    fn value(&self) -> f64 {
        self.value
    }
    fn sin(self) -> Self {
        let (s, c) = self.value.sin_cos();
        Dual::chain(s, c, self.derivative)
    }
    fn cos(self) -> Self {
        let (s, c) = self.value.sin_cos();
        Dual::chain(c, -s, self.derivative)
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.value.sin_cos();
        (Dual::chain(s, c, self.derivative), Dual::chain(c, -s, self.derivative))
    }
    fn tan(self) -> Self {
        let t = self.value.tan();
        Dual::chain(t, 1.0 + t * t, self.derivative)
    }
    fn asin(self) -> Self {
        let a = self.value;
        Dual::chain(a.asin(), 1.0 / (1.0 - a * a).sqrt(), self.derivative)
    }
    fn acos(self) -> Self {
        let a = self.value;
        Dual::chain(a.acos(), -1.0 / (1.0 - a * a).sqrt(), self.derivative)
    }
    fn atan(self) -> Self {
        let a = self.value;
        Dual::chain(a.atan(), 1.0 / (1.0 + a * a), self.derivative)
    }
    fn sinh(self) -> Self {
        Dual::chain(self.value.sinh(), self.value.cosh(), self.derivative)
    }
    fn cosh(self) -> Self {
        Dual::chain(self.value.cosh(), self.value.sinh(), self.derivative)
    }
    fn tanh(self) -> Self {
        let t = self.value.tanh();
        Dual::chain(t, 1.0 - t * t, self.derivative)
    }
    fn exp(self) -> Self {
        let e = self.value.exp();
        Dual::chain(e, e, self.derivative)
    }
    fn ln(self) -> Self {
        Dual::chain(self.value.ln(), 1.0 / self.value, self.derivative)
    }
    fn log10(self) -> Self {
        Dual::chain(self.value.log10(), 1.0 / (self.value * std::f64::consts::LN_10), self.derivative)
    }
    fn sqrt(self) -> Self {
        let s = self.value.sqrt();
        Dual::chain(s, 0.5 / s, self.derivative)
    }
    fn abs(self) -> Self {
        let d = if self.value < 0.0 { -self.derivative } else { self.derivative };
        Dual::new(self.value.abs(), d)
    }
    fn sign(self) -> Self {
        Dual::constant(sign_f64(self.value))
    }
    fn powi(self, n: i32) -> Self {
        let slope = if n == 0 { 0.0 } else { f64::from(n) * self.value.powi(n - 1) };
        Dual::chain(self.value.powi(n), slope, self.derivative)
    }
    fn powf(self, e: Self) -> Self {
        let value = self.value.powf(e.value);
        if self.derivative == 0.0 && e.derivative == 0.0 {
            return Dual::constant(value);
        }
        if self.value > 0.0 {
            // d(a^e) = a^e (e' ln a + e a'/a)
            let d = value * (e.derivative * self.value.ln() + e.value * self.derivative / self.value);
            Dual::new(value, d)
        } else {
            Dual::new(value, f64::NAN)
        }
    }
    fn atan2(self, x: Self) -> Self {
        let (y, xv) = (self.value, x.value);
        let d = if self.derivative == 0.0 && x.derivative == 0.0 {
            0.0
        } else {
            (xv * self.derivative - y * x.derivative) / (xv * xv + y * y)
        };
        Dual::new(y.atan2(xv), d)
    }
    fn min(self, o: Self) -> Self {
        if o.value < self.value || self.value.is_nan() { o } else { self }
    }
    fn max(self, o: Self) -> Self {
        if o.value > self.value || self.value.is_nan() { o } else { self }
    }
}
