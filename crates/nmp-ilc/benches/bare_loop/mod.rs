//! The bare loop of the speed baselines (`benches/baseline.rs`, `examples/paths.rs`): RK4 of eq. (2) under a
//! fixed linear feedback, 180 000 steps at 1 ms, no records, no learning (the frozen copy's eq. (2) and RK4).

use crate::frozen_paper::{Parameters, STEP_S, State, dot4, rk4_step, vector_field};

/// The paper design's gain on the state, K^T D(xTz)(0): u = k . z stabilises the upright cart-pole (the
/// closed-loop eigenvalues of the linearisation are -rho, -q1, -q1, -c0).
pub const BARE_GAIN: State = [137.8, 79.76547375818006, 226.97500951354908, 42.89992373855677];

/// The bare loop's 180 000 steps, as 30 blocks of 6000 (the paper's 30 iterations of 3 periods): each block
/// starts from z0, since a state left to decay for 180 s under a stabilising feedback reaches subnormal
/// numbers (the slowest pole is -q1 = -5.28 1/s) and would time the floating-point unit's slow path.
pub const BARE_BLOCKS: usize = 30;
/// Steps per block of the bare loop.
pub const BARE_BLOCK_STEPS: usize = 6000;

/// RK4 of eq. (2) at h = 1 ms with u = k . z held over each step; returns the sum of the blocks' final
/// cart positions (so that nothing is optimised away).
pub fn bare_loop(p: &Parameters, k: &State, z0: &State) -> f64 {
    let mut total = 0.0;
    for _ in 0..BARE_BLOCKS {
        let mut z = *z0;
        for _ in 0..BARE_BLOCK_STEPS {
            let u = dot4(k, &z);
            z = rk4_step(|z| vector_field(p, z, u), &z, STEP_S);
        }
        total += z[0];
    }
    total
}
