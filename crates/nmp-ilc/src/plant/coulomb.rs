//! Exact Coulomb friction on one coordinate, integrated as the switched system it is.
//!
//! A coordinate q with velocity v = q' under the friction `F_fr = F_c sgn(v) + b v` is in one of two
//! modes:
//! - **sliding** with sign s = sgn(v) = ±1: the friction is the smooth force `F_c s + b v`, and the vector
//!   field of the mode is smooth, so RK4 integrates it to full order;
//! - **stuck** (v = 0, v' = 0): the friction is whatever force `R(t, z)` keeps the coordinate at rest (the
//!   holding force, from the constrained dynamics), as long as `|R| <= F_c`; the rest of the plant moves
//!   under the constraint.
//!
//! Within each integration step [`switched_coulomb_step`] locates the switching instants and restarts from
//! them:
//! - sliding -> v reaches 0: the sign change of `s v` over the RK4 step is bracketed and its instant found
//!   by an Illinois (regula falsi) search on the step length, each trial one RK4 step of the mode from the
//!   start of the step; at the crossing v is set to 0 exactly and the mode decided from R: stuck if
//!   `|R| <= F_c`, else sliding with sign `sgn(R)` (a reversal);
//! - stuck -> `|R|` exceeds `F_c (1 + eta)` (breakaway: the input is held over the step but d(t) and the
//!   rest of the state vary): located the same way, then sliding with sign `sgn(R)`.
//!
//! `eta` = [`BREAKAWAY_MARGIN`] is a tiny hysteresis: a holding force that grazes the Coulomb level does
//! not switch the mode back and forth. At most [`MAX_EVENTS_PER_STEP`] switches are handled in one step;
//! after that the rest of the step is integrated in the current mode (a bound, never reached in the
//! experiments here). Two sign changes within one step (v through 0 and back) are not seen: the step must
//! resolve the motion, as it must anyway.
//!
//! The plant supplies the two mode vector fields and the holding force through [`CoulombContact`]; the
//! event logic is independent of the plant and of its state dimension (slices, buffers kept in
//! [`CoulombState`]: no allocation per step). The cart-pole implements it for its cart; the simulated true
//! plant of the general path calls it through its event hook, [`crate::SmoothPlant::switched_step`].

/// Relative hysteresis of the breakaway test: a stuck coordinate slips when `|R| > F_c (1 + eta)`.
pub const BREAKAWAY_MARGIN: f64 = 1e-6;

/// Most mode switches handled within one integration step.
pub const MAX_EVENTS_PER_STEP: usize = 16;

/// Most trial steps of the search for one switching instant.
const MAX_LOCATE_ITERATIONS: usize = 100;

/// The discrete state of a Coulomb contact, carried from one integration step to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CoulombMode {
    /// Not decided yet (the start of a run): the next step decides from the state.
    #[default]
    Undecided,
    /// At rest, held by static friction (v = 0).
    Stuck,
    /// Sliding with v > 0 (kinetic friction `+F_c`).
    SlidingPositive,
    /// Sliding with v < 0 (kinetic friction `-F_c`).
    SlidingNegative,
}

impl CoulombMode {
    /// The mode for a given initial state: sliding with the sign of v, or, at v = 0, stuck when
    /// `|R| <= F_c` and sliding with the sign of R otherwise.
    pub fn from_state(velocity: f64, holding_force_n: f64, coulomb_n: f64) -> Self {
        if velocity > 0.0 {
            Self::SlidingPositive
        } else if velocity < 0.0 {
            Self::SlidingNegative
        } else {
            Self::from_rest(holding_force_n, coulomb_n)
        }
    }

    /// The mode at rest: stuck when `|R| <= F_c`, else sliding in the direction of R.
    fn from_rest(holding_force_n: f64, coulomb_n: f64) -> Self {
        if holding_force_n.abs() <= coulomb_n {
            Self::Stuck
        } else if holding_force_n > 0.0 {
            Self::SlidingPositive
        } else {
            Self::SlidingNegative
        }
    }

    /// The friction sign of a sliding mode (+1 or -1); 0 when stuck or undecided.
    pub fn sign(self) -> f64 {
        match self {
            Self::SlidingPositive => 1.0,
            Self::SlidingNegative => -1.0,
            Self::Stuck | Self::Undecided => 0.0,
        }
    }
}

/// A plant with exact Coulomb friction `F_c sgn(v)` on one velocity coordinate, written as a switched
/// system for [`switched_coulomb_step`]: any state dimension (the cart-pole's cart, a named coordinate of a
/// mass-matrix plant `M(q) q'' = F`).
pub trait CoulombContact {
    /// Index in z of the velocity v on which the Coulomb term acts.
    fn velocity_index(&self) -> usize;

    /// The Coulomb level `F_c` (> 0) in the coordinate's force unit (\[N\] for the cart).
    fn coulomb_level_n(&self) -> f64;

    /// The vector field while sliding, with the Coulomb force fixed at `F_c sign` (`sign = ±1`), smooth in z
    /// (it is used on both sides of v = 0 while a crossing is located), into `dz`.
    fn sliding_derivative(&self, t_s: f64, z: &[f64], u: &[f64], sign: f64, dz: &mut [f64]);

    /// The vector field while stuck: v' = 0 and the rest of the plant under the constraint v = 0, into `dz`.
    fn stuck_derivative(&self, t_s: f64, z: &[f64], u: &[f64], dz: &mut [f64]);

    /// The friction force R that keeps the coordinate at rest at `(t, z)` (z with v = 0): stuck while
    /// `|R| <= F_c`.
    fn holding_force_n(&self, t_s: f64, z: &[f64], u: &[f64]) -> f64;
}

/// The state of a Coulomb contact carried from one integration step to the next: its discrete mode and the
/// buffers of [`switched_coulomb_step`] (sized on the first step, then reused: no allocation per step).
#[derive(Debug, Clone, Default)]
pub struct CoulombState {
    /// The contact's mode ([`CoulombMode::Undecided`] before the first step).
    pub mode: CoulombMode,
    scratch: CoulombScratch,
}

#[derive(Debug, Clone, Default)]
struct CoulombScratch {
    stages: [Vec<f64>; 4],
    trial: Vec<f64>,
    end: Vec<f64>,
    at: Vec<f64>,
    best: Vec<f64>,
}

impl CoulombScratch {
    fn size(&mut self, n: usize) {
        for v in self.stages.iter_mut().chain([&mut self.trial, &mut self.end, &mut self.at, &mut self.best]) {
            v.resize(n, 0.0);
        }
    }
}

/// One RK4 step of the current mode from `(t, z)` over `tau` into `out`, in the arithmetic of
/// [`crate::simulation::rk4_step`] (`z + k (h/2)`, `z + (k1 + (k2 + k3) 2 + k4) (h/6)`).
#[allow(clippy::too_many_arguments)]
fn flow<P: CoulombContact + ?Sized>(
    plant: &P,
    mode: CoulombMode,
    t: f64,
    z: &[f64],
    u: &[f64],
    tau: f64,
    stages: &mut [Vec<f64>; 4],
    trial: &mut [f64],
    out: &mut [f64],
) {
    let f = |t: f64, z: &[f64], dz: &mut [f64]| match mode {
        CoulombMode::Stuck => plant.stuck_derivative(t, z, u, dz),
        m => plant.sliding_derivative(t, z, u, m.sign(), dz),
    };
    let h = tau;
    let [k1, k2, k3, k4] = stages;
    f(t, z, k1);
    for ((y, &zi), &k) in trial.iter_mut().zip(z).zip(k1.iter()) {
        *y = zi + k * (0.5 * h);
    }
    f(t + 0.5 * h, trial, k2);
    for ((y, &zi), &k) in trial.iter_mut().zip(z).zip(k2.iter()) {
        *y = zi + k * (0.5 * h);
    }
    f(t + 0.5 * h, trial, k3);
    for ((y, &zi), &k) in trial.iter_mut().zip(z).zip(k3.iter()) {
        *y = zi + k * h;
    }
    f(t + h, trial, k4);
    for (i, y) in out.iter_mut().enumerate() {
        *y = z[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (h / 6.0);
    }
}

/// One integration step of `step_s` from `(t_s, z)` of a plant with exact Coulomb friction, the input `u`
/// held, locating and restarting from every stick/slip switch within the step (see the module docs).
/// `z` is replaced by the state at the end of the step; `contact.mode` is the contact's mode at the start and
/// is updated to the mode at the end. Returns the mode switches located within the step (at most
/// [`MAX_EVENTS_PER_STEP`]).
pub fn switched_coulomb_step<P: CoulombContact + ?Sized>(
    plant: &P,
    t_s: f64,
    z: &mut [f64],
    u: &[f64],
    step_s: f64,
    contact: &mut CoulombState,
) -> usize {
    let CoulombState { mode, scratch } = contact;
    let vi = plant.velocity_index();
    let f_c = plant.coulomb_level_n();
    let breakaway = f_c * (1.0 + BREAKAWAY_MARGIN);
    scratch.size(z.len());
    let CoulombScratch { stages, trial, end, at, best } = scratch;
    // A mode that does not fit the state (first step, or a state set from outside) is decided afresh.
    let consistent = match *mode {
        CoulombMode::Undecided => false,
        CoulombMode::Stuck => z[vi] == 0.0,
        m => m.sign() * z[vi] >= 0.0,
    };
    if !consistent {
        *mode = CoulombMode::from_state(z[vi], plant.holding_force_n(t_s, z, u), f_c);
        if *mode == CoulombMode::Stuck {
            z[vi] = 0.0;
        }
    }
    // The event function of the mode: >= 0 while the mode holds, < 0 once it has switched.
    let guard = |mode: CoulombMode, t: f64, z: &[f64]| match mode {
        CoulombMode::Stuck => breakaway - plant.holding_force_n(t, z, u).abs(),
        m => m.sign() * z[vi],
    };
    let mut t = t_s;
    let mut remaining = step_s;
    let mut events = 0;
    loop {
        let m = *mode;
        flow(plant, m, t, z, u, remaining, stages, trial, end);
        let g_end = guard(m, t + remaining, end);
        if events >= MAX_EVENTS_PER_STEP || g_end >= 0.0 || g_end.is_nan() {
            z.copy_from_slice(end);
            return events;
        }
        let g_start = guard(m, t, z).max(0.0);
        // The first instant in (0, remaining] where the guard turns negative (`locate`); the state there
        // into `best`.
        best.copy_from_slice(end);
        let tau = {
            let mut trial_at = |tau: f64, out: &mut [f64]| -> f64 {
                flow(plant, m, t, z, u, tau, stages, trial, out);
                guard(m, t + tau, out)
            };
            locate(&mut trial_at, remaining, g_start, g_end, at, best)
        };
        events += 1;
        z.copy_from_slice(best);
        t += tau;
        remaining -= tau;
        // The switch: at rest (v = 0 exactly), the new mode from the holding force. After a breakaway
        // |R| > F_c (1 + eta) there, so the cart slides in the direction of R; after a stop it sticks or
        // reverses.
        z[vi] = 0.0;
        *mode = CoulombMode::from_rest(plant.holding_force_n(t, z, u), f_c);
        if remaining <= 0.0 {
            return events;
        }
    }
}

/// The first instant in (0, `length`] where the guard g turns negative, given `g(0) = g_lo >= 0` and
/// `g(length) = g_hi < 0` (the state there already in `best`): Illinois regula falsi on the bracket, with a
/// bisection whenever the secant point falls outside it, until the bracket is below `1e-12 length` or
/// [`MAX_LOCATE_ITERATIONS`] trials. Returns the switched end of the final bracket (g < 0 there, or g = 0
/// exactly), its state in `best` (`at` is the trials' buffer).
fn locate(
    g: &mut impl FnMut(f64, &mut [f64]) -> f64,
    length: f64,
    g_lo: f64,
    g_hi: f64,
    at: &mut [f64],
    best: &mut [f64],
) -> f64 {
    let (mut lo, mut hi) = (0.0, length);
    let (mut g_lo, mut g_hi) = (g_lo, g_hi);
    let mut side = 0i8;
    let tol = 1e-12 * length;
    for _ in 0..MAX_LOCATE_ITERATIONS {
        if hi - lo <= tol {
            break;
        }
        let mut c = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
        if !(c > lo && c < hi) {
            c = 0.5 * (lo + hi);
        }
        let gc = g(c, at);
        if gc == 0.0 {
            best.copy_from_slice(at);
            return c;
        }
        if gc < 0.0 {
            (hi, g_hi) = (c, gc);
            best.copy_from_slice(at);
            if side == -1 {
                g_lo *= 0.5;
            }
            side = -1;
        } else {
            (lo, g_lo) = (c, gc);
            if side == 1 {
                g_hi *= 0.5;
            }
            side = 1;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A block of mass 1 on a table, z = [x, v], pushed by `a sin(t)` with Coulomb level 0.5 and no viscous
    /// term: stuck while |a sin t| <= 0.5, the breakaway at sin t = 0.5 / a.
    struct Block {
        a: f64,
    }

    impl CoulombContact for Block {
        fn velocity_index(&self) -> usize {
            1
        }
        fn coulomb_level_n(&self) -> f64 {
            0.5
        }
        fn sliding_derivative(&self, t: f64, z: &[f64], _: &[f64], s: f64, dz: &mut [f64]) {
            dz.copy_from_slice(&[z[1], self.a * t.sin() - 0.5 * s]);
        }
        fn stuck_derivative(&self, _: f64, _: &[f64], _: &[f64], dz: &mut [f64]) {
            dz.fill(0.0);
        }
        fn holding_force_n(&self, t: f64, _: &[f64], _: &[f64]) -> f64 {
            self.a * t.sin()
        }
    }

    #[test]
    fn breakaway_and_stop_are_located_within_the_step() {
        use std::f64::consts::PI;
        let a = 0.7;
        let block = Block { a };
        let mut contact = CoulombState::default();
        let h = 0.01;
        let mut z = [0.0; 2];
        let mut switches = Vec::new();
        for i in 0..380 {
            let t = i as f64 * h;
            let before = contact.mode;
            let events = switched_coulomb_step(&block, t, &mut z, &[0.0], h, &mut contact);
            if before != contact.mode {
                switches.push((t, contact.mode, events));
            }
        }
        let mode = contact.mode;
        // Stuck from t = 0 until a sin t = 0.5 (t_b = 0.796), then sliding forward with v' = a sin t - 0.5:
        // v(t) = a (cos t_b - cos t) - (t - t_b) / 2, which is 0 again at t1 ~ 3.17 where |a sin t1| < 0.5,
        // so it sticks there and stays until a sin t = -0.5 (t = pi + t_b = 3.94).
        let t_b = (0.5 / a).asin();
        assert_eq!(switches.len(), 3, "{switches:?}");
        assert_eq!((switches[0].1, switches[0].2), (CoulombMode::Stuck, 0));
        let (t_break, m, n) = switches[1];
        assert_eq!((m, n), (CoulombMode::SlidingPositive, 1));
        assert!(t_break < t_b && t_b < t_break + h);
        let v = |t: f64| a * (t_b.cos() - t.cos()) - 0.5 * (t - t_b);
        let (mut lo, mut hi) = (2.0, 3.5);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if v(mid) > 0.0 { lo = mid } else { hi = mid }
        }
        let (t_stop, m, n) = switches[2];
        assert_eq!((m, n), (CoulombMode::Stuck, 1));
        assert!(t_stop < lo && lo < t_stop + h, "stop at {lo}, switch {:?}", switches[2]);
        assert!(lo < PI + t_b && (a * lo.sin()).abs() < 0.5);
        // Held where it stopped: x(t1) in closed form, v exactly 0. Located switches keep RK4's order:
        // the error is that of the smooth pieces (~h^4), not O(h) of a switch smeared over a step.
        let x_stop = a * t_b.cos() * (lo - t_b) - a * (lo.sin() - t_b.sin()) - 0.25 * (lo - t_b).powi(2);
        assert_eq!(mode, CoulombMode::Stuck);
        assert_eq!(z[1].to_bits(), 0, "v exactly 0");
        assert!((z[0] - x_stop).abs() < 1e-9, "x = {}, closed form {x_stop}", z[0]);
    }

    #[test]
    fn the_mode_at_rest_follows_the_holding_force() {
        assert_eq!(CoulombMode::from_state(0.0, 0.4, 0.5), CoulombMode::Stuck);
        assert_eq!(CoulombMode::from_state(0.0, -0.6, 0.5), CoulombMode::SlidingNegative);
        assert_eq!(CoulombMode::from_state(0.0, 0.6, 0.5), CoulombMode::SlidingPositive);
        assert_eq!(CoulombMode::from_state(-1e-9, 0.0, 0.5), CoulombMode::SlidingNegative);
        assert_eq!(CoulombMode::Stuck.sign().to_bits(), 0);
    }
}
