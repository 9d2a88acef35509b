//! What a real rig does to the signals between the plant and the controller.
//!
//! - [`RigPlant`] wraps any plant side ([`SampledPlant`]): the input reaches the plant `d` control periods
//!   late (a delay line initialised at the equilibrium input), and the measurement is the true state plus
//!   white Gaussian noise (one standard deviation per state), quantized to one step per state
//!   (`q round(z / q)`, encoder counts), with the rates optionally replaced by a backward difference of the
//!   measured coordinates through a first-order low-pass:
//!   `r_k = (p_k - p_{k-1}) / h`, `w_k = w_{k-1} + a (r_k - w_{k-1})`, `a = 1 - exp(-2 pi f_c h)`.
//! - [`InputLimited`] wraps any controller side ([`SampledController`]): a DAC limit, `u = clamp(u_dem, -L, L)`,
//!   the demanded input kept in [`crate::Sample::demanded`]. The learning core projects v^{k+1} so that the
//!   demanded input stays feasible ([`crate::LearningCore::set_input_limit`]).
//! - [`delayed_loop_spectral_radius`]: the sampled nominal loop with the delay (the state augmented with the
//!   `d` inputs in the delay line), whose stability [`crate::GeneralExperiment::validate`] and the CLI check.
//!
//! A delay of `d` samples multiplies the nominal learning map at harmonic k by `z^-d = e^{-j w_k d h}`
//! ([`delay_factor`]), a factor of either nominal map ([`crate::HarmonicMap::delayed`]); the experiments'
//! `build_law_delayed` give the laws these maps.
//!
//! Everything is seeded: one generator (ChaCha8) per run, seeded from [`RigEffects::seed`], so the figures
//! do not depend on the thread count. Per sample nothing allocates.

use crate::error::{DesignError, InputError};
use nalgebra::DMatrix;
use num_complex::Complex64;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{Error, Result};
use crate::sampled::{Sample, SampledController, SampledPlant};

/// The longest input delay accepted \[samples\] (the stability check's eigenvalues grow with it; 100 ms at
/// 1 kHz).
pub const MAX_DELAY_SAMPLES: usize = 100;

/// Where the controller's rates come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VelocityEstimate {
    /// The rates are measured like every other state (quantized and noisy if so configured).
    #[default]
    Measured,
    /// The rates are a backward difference of the measured coordinates, through the low-pass
    /// [`RigEffects::velocity_filter_hz`] if there is one.
    Difference,
}

impl VelocityEstimate {
    /// The config names, in order.
    pub const ALL_NAMES: [&'static str; 2] = ["measured", "difference"];

    /// The config name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Measured => "measured",
            Self::Difference => "difference",
        }
    }

    /// From a config name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "measured" => Some(Self::Measured),
            "difference" => Some(Self::Difference),
            _ => None,
        }
    }
}

/// The rig effects of a run (config `[rig]`); the default is the ideal plant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RigEffects {
    /// Seed of the noise generator.
    pub seed: u64,
    /// d: the input reaches the plant this many control periods late.
    pub delay_samples: usize,
    /// Quantization step per state, in the state's unit (0: exact); empty: none.
    pub quantization: Vec<f64>,
    /// Standard deviation of the white Gaussian measurement noise per state, in the state's unit; empty: none.
    pub noise_std: Vec<f64>,
    /// Measured or differenced rates.
    pub velocity_estimate: VelocityEstimate,
    /// Cut-off f_c \[Hz\] of the first-order low-pass on the differenced rates (None: no filter).
    pub velocity_filter_hz: Option<f64>,
    /// |u_j| <= input_limit for every input, in the inputs' unit (None: no limit, unless `input_limits`).
    pub input_limit: Option<f64>,
    /// One limit per input, |u_j| <= input_limits\[j\] (a plant with several inputs); empty: `input_limit`.
    pub input_limits: Vec<f64>,
}

impl RigEffects {
    /// Whether nothing is changed (the ideal plant).
    pub fn is_ideal(&self) -> bool {
        !self.affects_plant() && self.input_limit.is_none() && self.input_limits.is_empty()
    }

    /// The limit of each of `inputs` inputs (None: no limit).
    ///
    /// # Errors
    /// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) (`input_limit`) for a list of limits of another length.
    pub fn limits_for(&self, inputs: usize) -> Result<Option<Vec<f64>>> {
        if !self.input_limits.is_empty() {
            if self.input_limits.len() != inputs {
                return Err(Error::Input(InputError::LengthMismatch {
                    what: "input_limit",
                    expected: inputs,
                    got: self.input_limits.len(),
                }));
            }
            return Ok(Some(self.input_limits.clone()));
        }
        Ok(self.input_limit.map(|l| vec![l; inputs]))
    }

    /// Whether the plant side changes (delay, quantization, noise, velocity estimate).
    pub fn affects_plant(&self) -> bool {
        self.delay_samples > 0
            || self.quantization.iter().any(|&q| q != 0.0)
            || self.noise_std.iter().any(|&s| s != 0.0)
            || self.velocity_estimate == VelocityEstimate::Difference
    }

    /// Checks the effects for a plant of `state_dim` states sampled at `step_s` \[s\].
    ///
    /// # Errors
    /// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) for a quantization or noise list of another length than the state;
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) naming the key for a negative or non-finite value, a delay above
    /// [`MAX_DELAY_SAMPLES`], a filter cut-off not in (0, 1 / (2 h)), a limit not positive.
    pub fn validate(&self, state_dim: usize, step_s: f64) -> Result<()> {
        if self.delay_samples > MAX_DELAY_SAMPLES {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "delay_samples",
                value: self.delay_samples as f64,
                requirement: "must be at most 100",
            }));
        }
        for (name, list) in [("quantization", &self.quantization), ("noise_std", &self.noise_std)] {
            if !list.is_empty() && list.len() != state_dim {
                return Err(Error::Input(InputError::LengthMismatch {
                    what: name,
                    expected: state_dim,
                    got: list.len(),
                }));
            }
            if let Some(&bad) = list.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return Err(Error::Input(InputError::InvalidParameter {
                    name,
                    value: bad,
                    requirement: "must be finite and >= 0 (one value per state)",
                }));
            }
        }
        if let Some(f) = self.velocity_filter_hz
            && !(f.is_finite() && f > 0.0 && f < 0.5 / step_s)
        {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "velocity_filter_hz",
                value: f,
                requirement: "must be positive and below the Nyquist frequency 1 / (2 step_s)",
            }));
        }
        for &l in self.input_limit.iter().chain(&self.input_limits) {
            crate::error::positive("input_limit", l)?;
        }
        Ok(())
    }
}

/// A controller side with a DAC limit per input: `control_j = clamp(u_dem,j, -L_j, L_j)`, `demanded = u_dem`.
#[derive(Debug, Clone)]
pub struct InputLimited<C> {
    inner: C,
    limits: Vec<f64>,
}

impl<C: SampledController> InputLimited<C> {
    /// `inner` limited to |u_j| <= `limit` for every input (in the inputs' units).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`input_limit`) unless the limit is positive and finite.
    pub fn new(inner: C, limit: f64) -> Result<Self> {
        let limits = vec![limit; inner.channels()];
        Self::with_limits(inner, &limits)
    }

    /// `inner` limited to |u_j| <= `limits[j]`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`input_limit`) unless every limit is positive and finite;
    /// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) unless there is one per input.
    pub fn with_limits(inner: C, limits: &[f64]) -> Result<Self> {
        if limits.len() != inner.channels() {
            return Err(Error::Input(InputError::LengthMismatch {
                what: "input_limit",
                expected: inner.channels(),
                got: limits.len(),
            }));
        }
        for &l in limits {
            crate::error::positive("input_limit", l)?;
        }
        Ok(Self { inner, limits: limits.to_vec() })
    }
}

impl<C> InputLimited<C> {
    /// The limit L of the first input.
    pub fn limit(&self) -> f64 {
        self.limits.first().copied().unwrap_or(f64::INFINITY)
    }

    /// The limits L_j, one per input.
    pub fn limits(&self) -> &[f64] {
        &self.limits
    }

    /// The unlimited controller side.
    pub fn inner(&self) -> &C {
        &self.inner
    }
}

impl<C: SampledController> SampledController for InputLimited<C> {
    fn samples_per_period(&self) -> usize {
        self.inner.samples_per_period()
    }
    fn step_s(&self) -> f64 {
        self.inner.step_s()
    }
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn channels(&self) -> usize {
        self.inner.channels()
    }
    /// Clamping keeps a finite input finite: the inner controller's check holds for the limited input.
    fn checks_inputs(&self) -> bool {
        self.inner.checks_inputs()
    }
    fn evaluate(&mut self, sample: u64, z: &[f64], v: &[f64], out: &mut Sample) -> Result<()> {
        self.inner.evaluate(sample, z, v, out)?;
        for ((u, &d), &l) in out.control.iter_mut().zip(&out.demanded).zip(&self.limits) {
            *u = d.clamp(-l, l);
        }
        Ok(())
    }
    fn check(&mut self, sample: u64, z: &[f64]) -> Result<()> {
        self.inner.check(sample, z)
    }
}

/// A plant side as a rig sees it: input delay, measurement noise and quantization, differenced rates.
#[derive(Debug, Clone)]
pub struct RigPlant<P> {
    plant: P,
    effects: RigEffects,
    /// (coordinate, its rate) pairs whose rate is estimated.
    rate_pairs: Vec<(usize, usize)>,
    step_s: f64,
    /// Low-pass coefficient a of the rate filter (1: none).
    filter: f64,
    rng: ChaCha8Rng,
    /// The delay line (ring buffer of d input vectors of m values), its oldest entry at `head`.
    delay_line: Vec<f64>,
    head: usize,
    /// m: the inputs.
    inputs: usize,
    /// The input applied now (m values).
    applied: Vec<f64>,
    /// The measurement handed to the controller.
    measured: Vec<f64>,
    /// The previous measured coordinate and the filtered rate, per rate pair.
    previous: Vec<f64>,
    rates: Vec<f64>,
}

impl<P: SampledPlant> RigPlant<P> {
    /// `plant` (at its initial state) seen through `effects`, sampled at `step_s` \[s\]; `rate_pairs`
    /// ((i, j): z_j = z_i', e.g. `[(0, 1), (2, 3)]` for the cart-pole) say which rates a difference
    /// estimate replaces; the delay line starts full of `equilibrium_input`. The differenced rates start
    /// at 0 (a rig starts at rest).
    ///
    /// # Errors
    /// As [`RigEffects::validate`]; [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`velocity_estimate`) for a difference
    /// estimate on a plant without rate pairs, or a pair outside the state.
    pub fn new(
        plant: P,
        effects: RigEffects,
        rate_pairs: &[(usize, usize)],
        step_s: f64,
        equilibrium_input: &[f64],
    ) -> Result<Self> {
        crate::error::positive("step_s", step_s)?;
        let dim = plant.state_dim();
        effects.validate(dim, step_s)?;
        let rate_pairs = match effects.velocity_estimate {
            VelocityEstimate::Measured => Vec::new(),
            VelocityEstimate::Difference => rate_pairs.to_vec(),
        };
        if effects.velocity_estimate == VelocityEstimate::Difference
            && (rate_pairs.is_empty() || rate_pairs.iter().any(|&(i, j)| i >= dim || j >= dim))
        {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "velocity_estimate",
                value: rate_pairs.len() as f64,
                requirement: "\"difference\" needs the plant's rate pairs (coordinate, rate) inside its state",
            }));
        }
        let filter = effects.velocity_filter_hz.map_or(1.0, |f| 1.0 - (-2.0 * std::f64::consts::PI * f * step_s).exp());
        let rng = ChaCha8Rng::seed_from_u64(effects.seed);
        let inputs = equilibrium_input.len().max(1);
        let delay_line = equilibrium_input.repeat(effects.delay_samples);
        let pairs = rate_pairs.len();
        let mut rig = Self {
            plant,
            effects,
            rate_pairs,
            step_s,
            filter,
            rng,
            delay_line,
            head: 0,
            inputs,
            applied: vec![0.0; inputs],
            measured: vec![0.0; dim],
            previous: vec![0.0; pairs],
            rates: vec![0.0; pairs],
        };
        rig.measure(true);
        Ok(rig)
    }

    /// The wrapped plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The effects.
    pub fn effects(&self) -> &RigEffects {
        &self.effects
    }

    /// The inputs in the delay line, oldest first (the next one the plant gets first), m values each.
    pub fn pending_inputs(&self) -> impl Iterator<Item = f64> + '_ {
        let (late, early) = self.delay_line.split_at(self.head * self.inputs);
        early.iter().chain(late).copied()
    }

    /// Forms the measurement from the plant's true state (noise, quantization, rate estimates).
    fn measure(&mut self, first: bool) {
        let truth = self.plant.measurement();
        for (i, (m, &z)) in self.measured.iter_mut().zip(truth).enumerate() {
            let mut x = z;
            if let Some(&s) = self.effects.noise_std.get(i)
                && s > 0.0
            {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                x += s * n;
            }
            if let Some(&q) = self.effects.quantization.get(i)
                && q > 0.0
            {
                x = q * (x / q).round();
            }
            *m = x;
        }
        for (k, &(i, j)) in self.rate_pairs.iter().enumerate() {
            let p = self.measured[i];
            if !first {
                let raw = (p - self.previous[k]) / self.step_s;
                self.rates[k] += self.filter * (raw - self.rates[k]);
            }
            self.previous[k] = p;
            self.measured[j] = self.rates[k];
        }
    }
}

impl<P: SampledPlant> SampledPlant for RigPlant<P> {
    fn state_dim(&self) -> usize {
        self.measured.len()
    }

    fn measurement(&self) -> &[f64] {
        &self.measured
    }

    fn hold(&mut self, sample: u64, u: &[f64]) -> Result<()> {
        let m = self.inputs;
        if u.len() != m {
            return Err(Error::Input(InputError::LengthMismatch { what: "input", expected: m, got: u.len() }));
        }
        if self.delay_line.is_empty() {
            self.applied.copy_from_slice(u);
        } else {
            let slot = &mut self.delay_line[self.head * m..(self.head + 1) * m];
            self.applied.copy_from_slice(slot);
            slot.copy_from_slice(u);
            self.head = (self.head + 1) % (self.delay_line.len() / m);
        }
        self.plant.hold(sample, &self.applied)?;
        self.measure(false);
        Ok(())
    }
}

/// `z^-d` at the frequency `omega_rad_s` for a step `step_s`: `e^{-j omega d h}`, the factor a delay of
/// `d` samples puts on a sampled map.
pub fn delay_factor(omega_rad_s: f64, delay_samples: usize, step_s: f64) -> Complex64 {
    Complex64::from_polar(1.0, -omega_rad_s * delay_samples as f64 * step_s)
}

/// The spectral radius of the sampled loop `x+ = Phi x + Gamma u_{k-d}`, `u_k = K x_k` (the feedback of
/// the discretised open-loop plant), with the input `d` samples late: the state augmented with the delay
/// line `[x; w_1; ..; w_d]`, `w_1 = u_{k-d}` (applied now), .., `w_d = u_{k-1}`:
/// ```text
/// [x  ]+   [Phi  Gamma 0 .. 0] [x  ]
/// [w_1]  = [0    0     1 .. 0] [w_1]
/// [ ..]    [ ..              ] [ ..]
/// [w_d]    [K    0     0 .. 0] [w_d]
/// ```
/// (d = 0: `Phi + Gamma K`). Below 1: stable. `gamma` is n x m, `gain` m x n (each w_i holds the m inputs).
///
/// # Errors
/// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) if the sizes disagree.
pub fn delayed_loop_spectral_radius(
    phi: &DMatrix<f64>,
    gamma: &DMatrix<f64>,
    gain: &DMatrix<f64>,
    delay_samples: usize,
) -> Result<f64> {
    let n = phi.nrows();
    let k = gamma.ncols();
    if phi.ncols() != n || gamma.nrows() != n || gain.shape() != (k, n) {
        return Err(Error::Input(InputError::LengthMismatch {
            what: "sampled loop",
            expected: n,
            got: gamma.nrows().min(gain.ncols()),
        }));
    }
    let d = delay_samples;
    let m = if d == 0 {
        phi + gamma * gain
    } else {
        // [x; w_1; ..; w_d], each w_i the k inputs.
        let size = n + d * k;
        let mut m = DMatrix::<f64>::zeros(size, size);
        m.view_mut((0, 0), (n, n)).copy_from(phi);
        m.view_mut((0, n), (n, k)).copy_from(gamma);
        for i in 0..d - 1 {
            for j in 0..k {
                m[(n + i * k + j, n + (i + 1) * k + j)] = 1.0;
            }
        }
        m.view_mut((n + (d - 1) * k, 0), (k, n)).copy_from(gain);
        m
    };
    Ok(crate::linear::eigenvalues("delayed sampled loop", &m)?.iter().fold(0.0, |r: f64, e| r.max(e.norm())))
}

/// The zero-order-hold discretisation of `x' = A x + B u` over `step_s`: `Phi = e^{A h}`,
/// `Gamma = int_0^h e^{A s} ds B`, from the exponential of `[[A, B], [0, 0]] h`.
pub fn zero_order_hold(a: &DMatrix<f64>, b: &DMatrix<f64>, step_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, k) = (a.nrows(), b.ncols());
    let mut m = DMatrix::<f64>::zeros(n + k, n + k);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * step_s));
    m.view_mut((0, n), (n, k)).copy_from(&(b * step_s));
    let e = m.exp();
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, k)).into_owned())
}

/// Checks that the sampled nominal loop (linearisation `a`, `b`, feedback `gain` 1 x n, step `step_s`
/// \[s\]) stays stable with the input `delay_samples` late; returns its spectral radius.
///
/// # Errors
/// [`Error::DelayedLoopUnstable`](crate::DesignError::DelayedLoopUnstable) if it is not (radius >= 1).
pub fn check_delayed_loop(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    gain: &DMatrix<f64>,
    step_s: f64,
    delay_samples: usize,
) -> Result<f64> {
    let finite = |m: &DMatrix<f64>| m.iter().all(|x| x.is_finite());
    if !(finite(a) && finite(b) && finite(gain) && step_s.is_finite()) {
        return Err(Error::Design(DesignError::DelayedLoopUnstable {
            spectral_radius: f64::NAN,
            step_s,
            delay_samples,
        }));
    }
    let (phi, gamma) = zero_order_hold(a, b, step_s);
    if !(finite(&phi) && finite(&gamma)) {
        return Err(Error::Design(DesignError::DelayedLoopUnstable {
            spectral_radius: f64::INFINITY,
            step_s,
            delay_samples,
        }));
    }
    let radius = delayed_loop_spectral_radius(&phi, &gamma, gain, delay_samples)?;
    if radius.is_nan() || radius >= 1.0 {
        return Err(Error::Design(DesignError::DelayedLoopUnstable { spectral_radius: radius, step_s, delay_samples }));
    }
    Ok(radius)
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact equalities are meant: untouched values pass through unchanged
mod tests {
    use super::*;

    /// A plant whose true state is a known signal: z = [p(t), p'(t), 0.3 t], p = sin(2 pi t) (+ u stored).
    struct Signal {
        t: f64,
        h: f64,
        z: [f64; 3],
        inputs: Vec<f64>,
    }

    impl Signal {
        fn new(h: f64) -> Self {
            Self { t: 0.0, h, z: [0.0, 2.0 * std::f64::consts::PI, 0.0], inputs: Vec::new() }
        }
    }

    impl SampledPlant for Signal {
        fn state_dim(&self) -> usize {
            3
        }
        fn measurement(&self) -> &[f64] {
            &self.z
        }
        fn hold(&mut self, _sample: u64, u: &[f64]) -> Result<()> {
            self.inputs.push(u[0]);
            self.t += self.h;
            let w = 2.0 * std::f64::consts::PI;
            self.z = [(w * self.t).sin(), w * (w * self.t).cos(), 0.3 * self.t];
            Ok(())
        }
    }

    fn effects() -> RigEffects {
        RigEffects { seed: 7, ..RigEffects::default() }
    }

    #[test]
    fn the_delay_line_hands_the_inputs_on_d_samples_late_starting_at_the_equilibrium() {
        let e = RigEffects { delay_samples: 3, ..effects() };
        let mut rig = RigPlant::new(Signal::new(0.01), e, &[], 0.01, &[-0.5]).unwrap();
        for k in 0..8 {
            rig.hold(k, &[k as f64]).unwrap();
        }
        assert_eq!(rig.plant().inputs, vec![-0.5, -0.5, -0.5, 0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(rig.pending_inputs().collect::<Vec<_>>(), vec![5.0, 6.0, 7.0]);
        let ideal = RigPlant::new(Signal::new(0.01), effects(), &[], 0.01, &[0.0]);
        let mut ideal = ideal.unwrap();
        ideal.hold(0, &[2.5]).unwrap();
        assert_eq!(ideal.plant().inputs, vec![2.5]);
    }

    #[test]
    fn quantization_rounds_to_the_step_and_noise_has_its_statistics_and_seed() {
        let q = RigEffects { quantization: vec![0.25, 0.0, 0.1], ..effects() };
        let mut rig = RigPlant::new(Signal::new(0.013), q, &[], 0.013, &[0.0]).unwrap();
        for k in 0..50 {
            let (m, z) = (rig.measurement().to_vec(), rig.plant().measurement().to_vec());
            assert!((m[0] / 0.25 - (m[0] / 0.25).round()).abs() < 1e-12 && (m[0] - z[0]).abs() <= 0.125 + 1e-12);
            assert_eq!(m[1], z[1]);
            assert!((m[2] - z[2]).abs() <= 0.05 + 1e-12);
            rig.hold(k, &[0.0]).unwrap();
        }
        // Noise: mean 0, standard deviation as set, reproducible by seed, different for another seed.
        let run = |seed: u64| {
            let e = RigEffects { seed, noise_std: vec![0.0, 0.0, 0.02], ..RigEffects::default() };
            let mut rig = RigPlant::new(Signal::new(0.001), e, &[], 0.001, &[0.0]).unwrap();
            let mut errors = Vec::new();
            for k in 0..20_000 {
                errors.push(rig.measurement()[2] - rig.plant().measurement()[2]);
                assert_eq!(rig.measurement()[0], rig.plant().measurement()[0]);
                rig.hold(k, &[0.0]).unwrap();
            }
            errors
        };
        let a = run(1);
        let n = a.len() as f64;
        let mean = a.iter().sum::<f64>() / n;
        let std = (a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(mean.abs() < 4.0 * 0.02 / n.sqrt(), "mean {mean}");
        assert!((std / 0.02 - 1.0).abs() < 0.03, "std {std}");
        assert_eq!(a, run(1));
        assert_ne!(a, run(2));
    }

    #[test]
    fn the_difference_estimate_follows_a_known_rate_with_the_filter_lag() {
        let h = 0.001;
        let e = RigEffects { velocity_estimate: VelocityEstimate::Difference, ..effects() };
        let mut rig = RigPlant::new(Signal::new(h), e, &[(0, 1)], h, &[0.0]).unwrap();
        assert_eq!(rig.measurement()[1], 0.0); // at rest until the first difference
        let w = 2.0 * std::f64::consts::PI;
        for k in 0..1000 {
            rig.hold(k, &[0.0]).unwrap();
            let t = (k + 1) as f64 * h;
            // The backward difference is the rate at t - h/2 to O(h^2).
            let expected = w * (w * (t - 0.5 * h)).cos();
            assert!((rig.measurement()[1] - expected).abs() < 1e-4, "at {t}");
        }
        // Through a 20 Hz first-order low-pass: a 1 Hz sine loses |1/(1 + j f/f_c)| and lags atan(f/f_c).
        let fc = 20.0;
        let e =
            RigEffects { velocity_estimate: VelocityEstimate::Difference, velocity_filter_hz: Some(fc), ..effects() };
        let mut rig = RigPlant::new(Signal::new(h), e, &[(0, 1)], h, &[0.0]).unwrap();
        let (gain, lag) = (1.0 / (1.0 + (1.0 / fc).powi(2)).sqrt(), (1.0 / fc).atan());
        for k in 0..3000 {
            rig.hold(k, &[0.0]).unwrap();
            let t = (k + 1) as f64 * h;
            if t > 1.0 {
                // Steady state; the discrete filter adds about half a sample more lag.
                let expected = gain * w * (w * (t - h) - lag).cos();
                assert!((rig.measurement()[1] - expected).abs() < 0.02 * w, "at {t}");
            }
        }
        let bad = RigEffects { velocity_filter_hz: Some(600.0), ..e_difference() };
        assert!(matches!(
            RigPlant::new(Signal::new(h), bad, &[(0, 1)], h, &[0.0]),
            Err(Error::Input(InputError::InvalidParameter { name: "velocity_filter_hz", .. }))
        ));
        assert!(matches!(
            RigPlant::new(Signal::new(h), e_difference(), &[], h, &[0.0]),
            Err(Error::Input(InputError::InvalidParameter { name: "velocity_estimate", .. }))
        ));
    }

    fn e_difference() -> RigEffects {
        RigEffects { velocity_estimate: VelocityEstimate::Difference, ..effects() }
    }

    #[test]
    fn bad_effects_name_their_key() {
        let check = |e: RigEffects| e.validate(3, 0.001).unwrap_err();
        assert!(matches!(
            check(RigEffects { quantization: vec![0.1], ..effects() }),
            Error::Input(InputError::LengthMismatch { what: "quantization", .. })
        ));
        assert!(matches!(
            check(RigEffects { noise_std: vec![0.0, -1.0, 0.0], ..effects() }),
            Error::Input(InputError::InvalidParameter { name: "noise_std", .. })
        ));
        assert!(matches!(
            check(RigEffects { delay_samples: 101, ..effects() }),
            Error::Input(InputError::InvalidParameter { name: "delay_samples", .. })
        ));
        assert!(matches!(
            check(RigEffects { input_limit: Some(0.0), ..effects() }),
            Error::Input(InputError::InvalidParameter { name: "input_limit", .. })
        ));
        assert!(effects().is_ideal());
        assert!(!RigEffects { input_limit: Some(1.0), ..effects() }.is_ideal());
    }

    #[test]
    fn a_delay_destabilises_a_fast_sampled_loop() {
        // x+ = x + h u, u = -k x: stable without delay for k h < 2; with one sample late for k h < 1.
        let (phi, gamma) = (DMatrix::from_element(1, 1, 1.0), DMatrix::from_element(1, 1, 0.01));
        let gain = DMatrix::from_element(1, 1, -150.0);
        assert!(delayed_loop_spectral_radius(&phi, &gamma, &gain, 0).unwrap() < 1.0);
        assert!(delayed_loop_spectral_radius(&phi, &gamma, &gain, 1).unwrap() > 1.0);
        // 1.5 - 0.5 ... : the characteristic polynomial z^2 - z + k h has roots of modulus sqrt(k h).
        let gain = DMatrix::from_element(1, 1, -50.0);
        let r = delayed_loop_spectral_radius(&phi, &gamma, &gain, 1).unwrap();
        assert!((r - 0.5f64.sqrt()).abs() < 1e-12);
        let f = delay_factor(2.0, 3, 0.1);
        assert!((f - Complex64::from_polar(1.0, -0.6)).norm() < 1e-15);
    }

    #[test]
    fn the_limit_cuts_the_input_and_keeps_the_demand() {
        struct Gain;
        impl SampledController for Gain {
            fn samples_per_period(&self) -> usize {
                4
            }
            fn step_s(&self) -> f64 {
                0.1
            }
            fn state_dim(&self) -> usize {
                1
            }
            fn evaluate(&mut self, _sample: u64, z: &[f64], v: &[f64], out: &mut Sample) -> Result<()> {
                let u = -2.0 * z[0] + v[0];
                *out = Sample {
                    control: vec![u],
                    demanded: vec![u],
                    output_error: vec![z[0]],
                    tracking_error: vec![z[0]],
                    excursion: 0.0,
                };
                Ok(())
            }
        }
        let mut c = InputLimited::new(Gain, 1.5).unwrap();
        let mut s = Sample::new(1);
        c.evaluate(0, &[-1.0], &[0.5], &mut s).unwrap();
        assert_eq!((s.control[0], s.demanded[0]), (1.5, 2.5));
        c.evaluate(0, &[0.1], &[0.5], &mut s).unwrap();
        assert_eq!(s.control, s.demanded);
        assert!(InputLimited::with_limits(Gain, &[1.0, 2.0]).is_err());
        assert!(InputLimited::new(Gain, -1.0).is_err());
    }
}
