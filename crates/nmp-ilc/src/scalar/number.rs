//! The [`Scalar`] trait: what a number type gives the expression tape, and its `f64` implementation (the
//! sign of `f64` with sign(0) = 0 that the jets and duals share).

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A number type that expressions can be evaluated over: `f64`, [`Jet`](super::Jet) or [`Dual`](super::Dual).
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
    /// Sine and cosine of one angle, `(self.sin(), self.cos())` (evaluated once where the type can share it).
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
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
pub(super) fn sign_f64(x: f64) -> f64 {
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

thread_local! {
    /// The last angle whose sine and cosine were evaluated through [`Scalar`] on this thread (its bits) and
    /// the two values; NaN at first (sin and cos of NaN are NaN).
    static LAST_SIN_COS: std::cell::Cell<(u64, f64, f64)> =
        const { std::cell::Cell::new((f64::NAN.to_bits(), f64::NAN, f64::NAN)) };
}

/// `(x.sin(), x.cos())`, taken from the last evaluation on this thread when `x` is the same angle (bit for
/// bit), computed together otherwise. The simulation meets the same angle twice in a row: the controller's
/// feedback coordinates and the first RK4 stage of the hold both evaluate at the measured state, and an
/// equations tape evaluates `sin(theta)` and `cos(theta)` one after the other. The values are those of
/// `f64::sin` and `f64::cos`, so nothing depends on whether the memo hits (test
/// `the_sine_and_cosine_memo_gives_the_functions_bits`).
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    LAST_SIN_COS.with(|last| {
        let (bits, s, c) = last.get();
        if bits == x.to_bits() {
            return (s, c);
        }
        let (s, c) = (f64::sin(x), f64::cos(x));
        last.set((x.to_bits(), s, c));
        (s, c)
    })
}

impl Scalar for f64 {
    fn constant(c: f64) -> Self {
        c
    }
    fn value(&self) -> f64 {
        *self
    }
    #[inline]
    fn sin(self) -> Self {
        sin_cos(self).0
    }
    #[inline]
    fn cos(self) -> Self {
        sin_cos(self).1
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        sin_cos(self)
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
