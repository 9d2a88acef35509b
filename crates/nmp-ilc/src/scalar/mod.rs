//! Scalars for generic evaluation: plain `f64`, truncated Taylor series ([`Jet`]) and their first-order case
//! ([`Dual`]: a value and one derivative).
//!
//! [`Scalar`] is what the expression tape ([`crate::expr::Program`]) is evaluated over. A [`Jet`] carries the
//! Taylor coefficients `c_0 .. c_order` of a function of one parameter `tau` at `tau = 0`; evaluating a program
//! on jets propagates these coefficients through every operation (automatic differentiation in Taylor mode, see
//! Griewank & Walther, *Evaluating Derivatives*, 2nd ed., ch. 13). Everything is `Copy` and allocation free.

mod dual;
mod jet;
mod number;
#[cfg(test)]
mod tests;

pub use dual::Dual;
pub use jet::{JET_CAPACITY, Jet};
pub use number::Scalar;
