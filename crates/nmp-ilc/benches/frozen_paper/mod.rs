//! A frozen, self-contained copy of the paper path as the library computed it when this copy was taken
//! (`CartPoleExperiment::paper().run(&mut NoObserver)`, the tree of commit 8b3f8cd), with no library type.
//!
//! The same formulas in the same order as the library: eq. (2) (`CartPoleParameters::vector_field`), RK4
//! with the input held over each 1 ms step (`simulation::rk4_step`, one substep), the S-curve rectangular
//! wave (`reference.rs`), the normal form xTz (`normal_form/cart_pole.rs`, corrected (5b)), the feedback K
//! of (15) (`design.rs`), the sampled loop u = K xTz(z) + v (then `SampledStateFeedback::evaluate`, since replaced by the general path; the reference
//! enters only through e_y and v, not the feedback), Algorithm 1 (n_k = 2 waiting periods, the third
//! recorded, `learning/`), the periodic stable inversion (21) (`inversion.rs`) and the paper law (24)
//! `v <- v + k_l psi`, k_l = -8. nalgebra's 4-vector products are written out in nalgebra's order
//! (`Matrix4 * Vector4` column by column, the 4-dot as `(a0 b0 + a2 b2) + (a1 b1 + a3 b3)`), so the result
//! is the library's to the last bit. The tables (reference, K, xTw) are built once per run, as the library
//! builds them; the per-sample loop does not allocate.

/// A 4-state vector z = [x_c, x_c', theta, theta'] (or a normal-form x).
pub type State = [f64; 4];

/// Physical parameters sigma = [m_c, m_p, g, l] (1b).
#[derive(Debug, Clone, Copy)]
pub struct Parameters {
    /// m_c \[kg\].
    pub cart_mass_kg: f64,
    /// m_p \[kg\].
    pub pendulum_mass_kg: f64,
    /// g \[m/s^2\].
    pub gravity_m_s2: f64,
    /// l \[m\].
    pub pendulum_length_m: f64,
}

/// The paper's values (Section 4): m_c 1.378 kg, m_p 0.051 kg, g 9.81 m/s^2, l 0.352 m.
pub const PAPER: Parameters =
    Parameters { cart_mass_kg: 1.378, pendulum_mass_kg: 0.051, gravity_m_s2: 9.81, pendulum_length_m: 0.352 };

/// Control (sample) period h \[s\].
pub const STEP_S: f64 = 1e-3;
/// Reference period T \[s\].
pub const PERIOD_S: f64 = 2.0;
/// Samples per period N = T / h.
pub const SAMPLES: usize = 2000;
/// Iterations of Algorithm 1.
pub const ITERATIONS: usize = 30;
/// n_k: waiting periods before the recorded one.
pub const WAIT_PERIODS: usize = 2;
/// z0.
pub const INITIAL_STATE: State = [0.13, -0.13, -0.1, 0.2];
/// c0 [1/s] of the output redefinition (4).
pub const C0: f64 = 10.0;
/// rho [1/s] of the design (15).
pub const RHO: f64 = 10.0;
/// k_l of (24).
pub const LEARNING_GAIN: f64 = -8.0;
/// |theta| limit \[rad\] of the design region.
pub const MAX_ANGLE_RAD: f64 = 1.0;
/// Peak-to-peak amplitude of the reference \[m\].
pub const PEAK_TO_PEAK_M: f64 = 0.1;
/// Transition time of the reference \[s\].
pub const TRANSITION_S: f64 = 0.5;

/// Eq. (2), frictionless and undisturbed, with the total force `force_n` on the cart (the library's
/// `CartPoleParameters::vector_field`, operation for operation).
#[inline]
pub fn vector_field(p: &Parameters, z: &State, force_n: f64) -> State {
    let (m_c, m_p, g, l) = (p.cart_mass_kg, p.pendulum_mass_kg, p.gravity_m_s2, p.pendulum_length_m);
    let (s, c) = z[2].sin_cos();
    let w2 = z[3] * z[3];
    let inv_m = 1.0 / (m_c + m_p * s * s);
    let x_acc = (-m_p * g * s * c + m_p * l * w2 * s + force_n) * inv_m;
    let th_acc = ((m_c + m_p) * g / l * s - m_p * w2 * s * c - force_n * c / l) * inv_m;
    [z[1], x_acc, z[3], th_acc]
}

/// `z + k a`, per component.
#[inline]
fn offset(z: &State, k: &State, a: f64) -> State {
    [z[0] + k[0] * a, z[1] + k[1] * a, z[2] + k[2] * a, z[3] + k[3] * a]
}

/// One classical RK4 step of `z' = f(z)` over `h` (the library's `rk4_step`, the field autonomous here).
#[inline]
pub fn rk4_step<F: Fn(&State) -> State>(f: F, z: &State, h: f64) -> State {
    let k1 = f(z);
    let k2 = f(&offset(z, &k1, 0.5 * h));
    let k3 = f(&offset(z, &k2, 0.5 * h));
    let k4 = f(&offset(z, &k3, h));
    let w = h / 6.0;
    let mut out = [0.0; 4];
    for (j, o) in out.iter_mut().enumerate() {
        *o = z[j] + (k1[j] + (k2[j] + k3[j]) * 2.0 + k4[j]) * w;
    }
    out
}

/// nalgebra's dot product of two 4-vectors: `(a0 b0 + a2 b2) + (a1 b1 + a3 b3)`.
#[inline]
pub fn dot4(a: &State, b: &State) -> f64 {
    (a[0] * b[0] + a[2] * b[2]) + (a[1] * b[1] + a[3] * b[3])
}

/// nalgebra's `Matrix4 * Vector4`: column by column, `y = m_0 x_0`, then `y += m_j x_j`.
#[inline]
fn mat_vec(m: &[State; 4], x: &State) -> State {
    let mut y = [m[0][0] * x[0], m[1][0] * x[0], m[2][0] * x[0], m[3][0] * x[0]];
    for j in 1..4 {
        for (yi, row) in y.iter_mut().zip(m) {
            *yi += row[j] * x[j];
        }
    }
    y
}

/// The nominal design: xTw (5b, corrected), K (15), and the inversion coefficients of (21).
#[derive(Debug, Clone, Copy)]
pub struct Design {
    /// xTw, row by row.
    pub x_t_w: [State; 4],
    /// K = [k, k1, K2].
    pub gain: State,
    /// c0 [1/s].
    pub c0: f64,
    /// l \[m\] of the nominal model (in wTz).
    pub length_m: f64,
    /// q1 = sqrt(g/l) [1/s].
    pub q1: f64,
    /// p1_bar = p1 / (rho + q1).
    pub p1_bar: f64,
    /// s1_bar = -2 q1 (rho + q1) / p1.
    pub s1_bar: f64,
}

impl Design {
    /// The design of (15) on the normal form of `p` with output constant `c0` and pole `rho`
    /// (`CartPoleNormalForm::{x_t_w, blocks, linearization}`, `StateFeedback::new`).
    pub fn new(p: &Parameters, c0: f64, rho: f64) -> Self {
        let (g, l) = (p.gravity_m_s2, p.pendulum_length_m);
        let q1 = (g / l).sqrt();
        let sgl = (g * l).sqrt();
        let den = l * c0 * c0 - g;
        let x_t_w = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, c0 * q1 / (2.0 * (c0 + q1)), sgl / 2.0, 0.5],
            [0.0, -c0 * (sgl * c0 + g) / (2.0 * den), -sgl / 2.0, 0.5],
            [0.0, g * c0 / den, 0.0, 0.0],
        ];
        // The blocks (8e)-(8l), corrected.
        let mu = p.pendulum_mass_kg / p.cart_mass_kg;
        let (a0, s1) = (c0, -mu * q1);
        let s2 = [mu * q1, c0 * (1.0 + mu) - c0.powi(3) * l / g];
        let p1 = -q1 * q1 / (2.0 * (c0 + q1));
        let b0 = 1.0 / p.cart_mass_kg;
        // (15).
        let q_rho = rho + q1;
        let s1_bar = -2.0 * q1 * q_rho / p1;
        let p1_bar = p1 / q_rho;
        let a0_bar = s1_bar * p1_bar - rho;
        let gain = [(a0_bar - a0) / b0, (s1_bar - s1) / b0, -s2[0] / b0, -s2[1] / b0];
        Self { x_t_w, gain, c0, length_m: l, q1, p1_bar, s1_bar }
    }

    /// x = xTz(z) = xTw wTz(z) (5c), wTz(z) = [c0 x_c + x_c', x_c, theta, x_c' cos(theta) + l theta'] (5a).
    #[inline]
    pub fn normal_coordinates(&self, z: &State) -> State {
        let w = [self.c0 * z[0] + z[1], z[0], z[2], z[1] * z[2].cos() + self.length_m * z[3]];
        mat_vec(&self.x_t_w, &w)
    }

    /// u = K xTz(z) + v (14).
    #[inline]
    pub fn control(&self, z: &State, v: f64) -> f64 {
        dot4(&self.gain, &self.normal_coordinates(z)) + v
    }

    /// The linearised gain on the state, K^T D(xTz)(0) (u = k . z to first order); D(wTz)(0) is
    /// `[[c0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 1, 0, l]]`.
    pub fn gain_on_state(&self) -> State {
        let (c0, l) = (self.c0, self.length_m);
        let d_w = [[c0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, l]];
        let mut k = [0.0; 4];
        for (col, kc) in k.iter_mut().enumerate() {
            let mut jacobian_col = [0.0; 4];
            for (r, jr) in jacobian_col.iter_mut().enumerate() {
                *jr = (0..4).map(|m| self.x_t_w[r][m] * d_w[m][col]).sum();
            }
            *kc = dot4(&self.gain, &jacobian_col);
        }
        k
    }
}

/// The S-curve transition p(s), p'(s), p''(s) on s in [0, 1] (triangular acceleration, `reference.rs`).
fn s_curve(s: f64) -> (f64, f64, f64) {
    if s > 0.5 {
        let (p, dp, ddp) = s_curve(1.0 - s);
        return (1.0 - p, dp, -ddp);
    }
    if s <= 0.25 {
        (16.0 / 3.0 * s * s * s, 16.0 * s * s, 32.0 * s)
    } else {
        let r = 0.5 - s;
        (0.5 - (2.0 * r - 16.0 / 3.0 * r * r * r), 2.0 - 16.0 * r * r, 32.0 * r)
    }
}

/// x_cd and x_cd' of the S-curve rectangular wave at `t_s` (`PeriodicReference::sample`, no delay).
pub fn reference(t_s: f64) -> (f64, f64) {
    let t = t_s.rem_euclid(PERIOD_S);
    let (a, tau, half) = (PEAK_TO_PEAK_M, TRANSITION_S, 0.5 * PERIOD_S);
    let (sign, level, local) = if t < tau {
        (1.0, 0.0, Some(t / tau))
    } else if t < half {
        (1.0, a, None)
    } else if t < half + tau {
        (-1.0, a, Some((t - half) / tau))
    } else {
        (1.0, 0.0, None)
    };
    match local {
        None => (level, 0.0),
        Some(s) => {
            let (p, dp, _) = s_curve(s);
            (level + sign * a * p, sign * a * dp / tau)
        }
    }
}

/// φ0(x) = (1 - e^{-x}) / x.
fn phi0(x: f64) -> f64 {
    if x.abs() < 1e-8 { 1.0 - 0.5 * x } else { -(-x).exp_m1() / x }
}

/// φ1(x) = (1 - e^{-x} (1 + x)) / x^2, by its series for small x.
fn phi1(x: f64) -> f64 {
    if x.abs() < 0.5 {
        let mut term = 0.5;
        let mut sum = 0.0;
        let mut factorial_ratio = 1.0 / 2.0;
        for n in 2..30 {
            let nf = n as f64;
            if n > 2 {
                factorial_ratio /= nf;
                term = (nf - 1.0) * factorial_ratio * (-x).powi(n - 2);
            }
            sum += term;
            if term.abs() < 1e-18 * sum.abs() {
                break;
            }
        }
        sum
    } else {
        (-(-x).exp_m1() - x * (-x).exp()) / (x * x)
    }
}

/// The periodic stable inversion (21) of one period of e_y: the bounded periodic solution of
/// `e' = q1 e + p1_bar e_y` into `eta`, `psi = e_y - s1_bar e` into `psi` (`PeriodicStableInversion::invert`).
pub fn invert(d: &Design, e_y: &[f64], step_s: f64, eta: &mut [f64], psi: &mut [f64]) {
    let n = e_y.len();
    let x = d.q1 * step_s;
    let alpha = (-x).exp();
    let i0 = step_s * phi0(x);
    let i1 = step_s * phi1(x);
    let (b0, b1) = (i0 - i1, i1);
    let p = d.p1_bar;
    let forcing = |i: usize| -> f64 {
        let next = if i + 1 == n { e_y[0] } else { e_y[i + 1] };
        -p * (b0 * e_y[i] + b1 * next)
    };
    let mut sum = 0.0;
    let mut weight = 1.0;
    for i in 0..n {
        sum += weight * forcing(i);
        weight *= alpha;
    }
    let e_periodic = sum / -(-x * n as f64).exp_m1();
    let mut e = e_periodic;
    for i in (0..n).rev() {
        e = alpha * e + forcing(i);
        eta[i] = e;
    }
    for ((out, &y), &e) in psi.iter_mut().zip(e_y).zip(eta.iter()) {
        *out = y - d.s1_bar * e;
    }
}

/// One period's record (the library's `PeriodRecord` of a single-input, 4-state plant).
#[derive(Debug, Clone)]
pub struct Record {
    /// e_y = y - y_d.
    pub output_error: Vec<f64>,
    /// x_e = x_c - x_cd \[m\].
    pub tracking_error: Vec<f64>,
    /// theta \[rad\].
    pub excursion: Vec<f64>,
    /// u \[N\].
    pub control: Vec<f64>,
    /// v applied \[N\].
    pub feedforward: Vec<f64>,
    /// Demanded u (no input limit: equal to `control`).
    pub demanded: Vec<f64>,
    /// z, 4 per sample.
    #[allow(dead_code)] // recorded as the library records it; no metric reads it
    pub states: Vec<f64>,
}

impl Record {
    fn new(n: usize) -> Self {
        let v = vec![0.0; n];
        Self {
            output_error: v.clone(),
            tracking_error: v.clone(),
            excursion: v.clone(),
            control: v.clone(),
            feedforward: v.clone(),
            demanded: v,
            states: vec![0.0; 4 * n],
        }
    }
}

/// The per-iteration figures of merit (the library's `IterationMetrics`, m = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// ||x_e||_T \[m\].
    pub xe_rms_m: f64,
    /// ||e_y||_T.
    pub ye_rms: f64,
    /// max |x_e| \[m\].
    pub xe_max_m: f64,
    /// max |theta| \[rad\].
    pub theta_max_rad: f64,
    /// max |u| \[N\].
    pub u_max_n: f64,
    /// ||v^k||_T \[N\].
    pub v_rms_n: f64,
    /// ||psi^k||_T.
    pub psi_rms: f64,
    /// Fraction of samples where the demanded |u| exceeded the applied one.
    pub saturated_fraction: f64,
}

/// RMS over one period.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m: f64, v| if m.is_nan() || v.is_nan() { f64::NAN } else { m.max(v.abs()) })
}

fn saturated_fraction(control: &[f64], demanded: &[f64]) -> f64 {
    if control.is_empty() || demanded.len() != control.len() {
        return 0.0;
    }
    let cut = control.iter().zip(demanded).filter(|(u, d)| d.abs() > u.abs()).count();
    cut as f64 / control.len() as f64
}

impl Metrics {
    /// The names of the metrics, as the CLI's iterations.csv calls them.
    pub const NAMES: [&'static str; 8] =
        ["xe_rms_m", "ye_rms", "xe_max_m", "theta_max_rad", "u_max_n", "v_rms_n", "psi_rms", "saturated_fraction"];

    /// The metrics in the order of [`Metrics::NAMES`].
    pub fn values(&self) -> [f64; 8] {
        [
            self.xe_rms_m,
            self.ye_rms,
            self.xe_max_m,
            self.theta_max_rad,
            self.u_max_n,
            self.v_rms_n,
            self.psi_rms,
            self.saturated_fraction,
        ]
    }

    fn from_record(r: &Record, psi: &[f64]) -> Self {
        Self {
            xe_rms_m: rms(&r.tracking_error),
            ye_rms: rms(&r.output_error),
            xe_max_m: max_abs(&r.tracking_error),
            theta_max_rad: max_abs(&r.excursion),
            u_max_n: max_abs(&r.control),
            v_rms_n: rms(&r.feedforward),
            psi_rms: rms(psi),
            saturated_fraction: saturated_fraction(&r.control, &r.demanded),
        }
    }
}

/// Why the frozen run stopped early (the library's design-region and divergence stops).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// The state left the design region (non-finite, or |theta| above the limit) at sample `sample`.
    LeftDesignRegion {
        /// The sample (counted from t = 0).
        sample: u64,
    },
    /// u became non-finite at sample `sample`.
    NonFiniteInput {
        /// The sample (counted from t = 0).
        sample: u64,
    },
    /// A metric of iteration `iteration` is not finite.
    NonFiniteMetric {
        /// The iteration.
        iteration: usize,
    },
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::LeftDesignRegion { sample } => write!(f, "left the design region at sample {sample}"),
            Self::NonFiniteInput { sample } => write!(f, "non-finite input at sample {sample}"),
            Self::NonFiniteMetric { iteration } => write!(f, "non-finite metric in iteration {iteration}"),
        }
    }
}

/// The result of a frozen run.
#[derive(Debug, Clone)]
pub struct Report {
    /// The metrics of every completed iteration.
    pub iterations: Vec<Metrics>,
    /// Why it stopped early, if it did.
    pub stop: Option<Stop>,
    /// The plant state at the end.
    pub final_state: State,
}

impl Report {
    /// ||x_e||_T of the last completed iteration.
    pub fn final_xe_rms_m(&self) -> Option<f64> {
        self.iterations.last().map(|m| m.xe_rms_m)
    }
}

/// The design-region check (`sampled::check_region`).
#[inline]
fn in_region(z: &State) -> bool {
    z.iter().all(|v| v.is_finite()) && z[2].abs() <= MAX_ANGLE_RAD
}

/// The sampled closed loop: the true plant's state and the controller side's tables.
struct Loop {
    plant: Parameters,
    design: Design,
    state: State,
    sample: u64,
    reference_position: Vec<f64>,
    reference_output: Vec<f64>,
}

impl Loop {
    /// One period with the feedforward `v` (N samples), continuing from the current state
    /// (`run_sampled_period`: evaluate, check, record, hold u over one RK4 step).
    fn run_period(&mut self, v: &[f64], record: &mut Record) -> Result<(), Stop> {
        let (h, c0) = (STEP_S, self.design.c0);
        let n = self.reference_output.len();
        for (i, &vi) in v.iter().enumerate() {
            let z = self.state;
            let sample = self.sample;
            if !in_region(&z) {
                return Err(Stop::LeftDesignRegion { sample });
            }
            let phase = (sample % n as u64) as usize;
            let u = self.design.control(&z, vi);
            if !u.is_finite() {
                return Err(Stop::NonFiniteInput { sample });
            }
            record.output_error[i] = c0 * z[0] + z[1] - self.reference_output[phase];
            record.tracking_error[i] = z[0] - self.reference_position[phase];
            record.excursion[i] = z[2];
            record.control[i] = u;
            record.feedforward[i] = vi;
            record.demanded[i] = u;
            record.states[4 * i..4 * i + 4].copy_from_slice(&z);
            let plant = &self.plant;
            self.state = rk4_step(|z| vector_field(plant, z, u), &z, h);
            self.sample += 1;
        }
        if in_region(&self.state) { Ok(()) } else { Err(Stop::LeftDesignRegion { sample: self.sample }) }
    }
}

/// Runs the paper experiment: sigma = sigma_hat = [`PAPER`], z0 = [`INITIAL_STATE`], 30 iterations of
/// Algorithm 1 with the paper law; the tables (reference samples, K, xTw) built first, as the library does.
pub fn run() -> Report {
    let design = Design::new(&PAPER, C0, RHO);
    let (mut reference_position, mut reference_output) = (Vec::with_capacity(SAMPLES), Vec::with_capacity(SAMPLES));
    for i in 0..SAMPLES {
        let (position, velocity) = reference(i as f64 * STEP_S);
        reference_position.push(position);
        reference_output.push(design.c0 * position + velocity);
    }
    let mut process =
        Loop { plant: PAPER, design, state: INITIAL_STATE, sample: 0, reference_position, reference_output };
    let mut record = Record::new(SAMPLES);
    let (mut eta, mut psi) = (vec![0.0; SAMPLES], vec![0.0; SAMPLES]);
    let mut v = vec![0.0; SAMPLES];
    let mut iterations = Vec::with_capacity(ITERATIONS);
    let mut stop = None;
    'learning: for k in 0..ITERATIONS {
        for _ in 0..=WAIT_PERIODS {
            if let Err(s) = process.run_period(&v, &mut record) {
                stop = Some(s);
                break 'learning;
            }
        }
        invert(&design, &record.output_error, STEP_S, &mut eta, &mut psi);
        let metrics = Metrics::from_record(&record, &psi);
        iterations.push(metrics);
        let measured = [metrics.xe_rms_m, metrics.ye_rms, metrics.psi_rms, metrics.v_rms_n];
        if measured.iter().any(|m| !m.is_finite()) {
            stop = Some(Stop::NonFiniteMetric { iteration: k });
            break;
        }
        // (24): v^{k+1} = v^k + k_l psi^k (the library updates a copy of the recorded v^k, then swaps).
        for (vi, &p) in v.iter_mut().zip(&psi) {
            *vi += LEARNING_GAIN * p;
        }
    }
    Report { iterations, stop, final_state: process.state }
}
