//! Plants: the true dynamics that the simulation integrates.
//!
//! A plant is anything with `z' = f(t, z, u)` for a scalar input force `u`; it also names its tracked
//! (physical) output and the quantity whose size bounds the region where the design holds.

mod cart_pole;
mod coulomb;
mod disturbance;
mod dynamics;

pub(crate) use cart_pole::Eq2Terms;
pub use cart_pole::{CartPole, CartPoleParameters};
pub use coulomb::{
    BREAKAWAY_MARGIN, CoulombContact, CoulombMode, CoulombState, MAX_EVENTS_PER_STEP, switched_coulomb_step,
};
pub use disturbance::{Friction, FrictionModel, InputDisturbance};
pub use dynamics::Plant;
