//! Output redefinition (4), coordinate transforms (5) to the normal form (6), and its linearization (7)-(8).
//!
//! The controller side works only through the [`NormalForm`] trait, so a second plant plugs in by
//! implementing it; the design, the inversion and the learning loop do not change.

mod cart_pole;
mod model;

pub use cart_pole::{CartPoleBlocks, CartPoleNormalForm};
pub use model::{NormalForm, NormalFormLinearization};
