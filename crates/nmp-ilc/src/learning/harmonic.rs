//! Learning laws that work per harmonic of the period T: `harmonic-inverse` (invert the nominal learning map
//! per harmonic) and `harmonic-newton` (invert a per-harmonic estimate of the true map, learned from the
//! iterations themselves).
//!
//! Signals of one period of N samples are written `x_i = sum_k X_k e^{j w_k t_i}`, `w_k = 2 pi k / T`
//! (`X_k = DFT(x)_k / N`, `X_{-k} = conj(X_k)` for a real x). Both laws change only the harmonics
//! `k = 0 ..= max_harmonic` of v (a Q-filter: higher harmonics, where the nominal map is least accurate
//! and the zero-order hold delays the input by up to half a sample, are left as they are). `k = 0` (the
//! mean of v) is included: a constant input offset, e.g. from friction or a biased model, is learned like
//! any other harmonic, and `H(0) = b0 / rho` is well defined.

use std::fmt;
use std::sync::Arc;

use nalgebra::{Matrix3, Vector2};
use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use super::{IterationData, LearningContext, LearningLaw, basic::check_len};
use crate::design::StateFeedback;
use crate::error::{Error, Result, positive};
use crate::inversion::PeriodicStableInversion;

/// The exact learning map v -> psi of the linearized nominal closed loop as the loop samples it: v held
/// over each sample period (zero-order hold), e_y sampled, psi by the loop's periodic stable inversion (21).
///
/// (23) `H(s) = b0 / (s + rho)` is its continuous-time limit; the sampled map differs from it by the
/// half-sample delay of the hold, `e^{-j w h / 2}`, and by O((w h)^2). Per harmonic,
/// `H_h(k) = D(z) C (z I - Phi)^{-1} Gamma`, `z = e^{j w_k h}`, with `(Phi, Gamma)` the zero-order-hold
/// discretization of the (y, eta_1) block of A_c (16b) (eta_2 does not feed back into y), and `D(z)` the
/// response of the loop's inversion to a sampled harmonic, computed by running it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledLearningMap {
    phi: nalgebra::Matrix2<f64>,
    gamma: Vector2<f64>,
    inversion: PeriodicStableInversion,
    step_s: f64,
}

impl SampledLearningMap {
    /// The sampled map of `design` at sample period `step_s`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`step_s`) if the step is not > 0.
    pub fn new<const N: usize>(design: &StateFeedback<N>, step_s: f64) -> Result<Self> {
        positive("step_s", step_s)?;
        let a = design.closed_loop();
        let mut aug = Matrix3::zeros();
        aug[(0, 0)] = a[(0, 0)];
        aug[(0, 1)] = a[(0, 1)];
        aug[(1, 0)] = a[(1, 0)];
        aug[(1, 1)] = a[(1, 1)];
        aug[(0, 2)] = design.b0();
        let e = (aug * step_s).exp();
        let phi = nalgebra::Matrix2::new(e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]);
        let gamma = Vector2::new(e[(0, 2)], e[(1, 2)]);
        Ok(Self { phi, gamma, inversion: design.inversion(), step_s })
    }

    /// The sample period h it was built for \[s\].
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// `H_h` at harmonic `harmonic` of a period of `samples` samples.
    ///
    /// # Errors
    /// [`Error::InvalidHarmonic`] for `samples < 2` or `harmonic > samples / 2`; [`Error::InvalidParameter`]
    /// (`samples`) above [`crate::simulation::MAX_SAMPLES_PER_PERIOD`]; as [`PeriodicStableInversion::invert`].
    pub fn at_harmonic(&self, samples: usize, harmonic: usize) -> Result<Complex64> {
        if samples < 2 || harmonic > samples / 2 {
            return Err(Error::InvalidHarmonic { samples, harmonic });
        }
        if samples > crate::simulation::MAX_SAMPLES_PER_PERIOD {
            return Err(Error::InvalidParameter {
                name: "samples",
                value: samples as f64,
                requirement: "must be at most MAX_SAMPLES_PER_PERIOD (1e7)",
            });
        }
        let theta = 2.0 * std::f64::consts::PI * harmonic as f64 / samples as f64;
        let z = Complex64::from_polar(1.0, theta);
        let (p, g) = (&self.phi, &self.gamma);
        let det = (z - p[(0, 0)]) * (z - p[(1, 1)]) - p[(0, 1)] * p[(1, 0)];
        let plant = ((z - p[(1, 1)]) * g[0] + p[(0, 1)] * g[1]) / det;
        // The inversion is linear and periodic: psi = Re(D z^i) for e_y = Re(z^i), so D = psi_cos[0] + j psi_sin[0].
        let cos: Vec<f64> = (0..samples).map(|i| (theta * i as f64).cos()).collect();
        let sin: Vec<f64> = (0..samples).map(|i| (theta * i as f64).sin()).collect();
        let (mut eta, mut psi_c, mut psi_s) = (vec![0.0; samples], vec![0.0; samples], vec![0.0; samples]);
        self.inversion.invert(&cos, self.step_s, &mut eta, &mut psi_c)?;
        self.inversion.invert(&sin, self.step_s, &mut eta, &mut psi_s)?;
        Ok(Complex64::new(psi_c[0], psi_s[0]) * plant)
    }
}

/// The nominal learning map a harmonic law inverts.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum NominalMap {
    /// `H(j w_k) = b0 / (j w_k + rho)` (23), from the loop's [`LearningContext`] (config
    /// `nominal_map = "continuous"`).
    #[default]
    Continuous,
    /// The exact sampled map of the linearized nominal loop ([`SampledLearningMap`]; config
    /// `nominal_map = "sampled"`): dead-beat on the linearized sampled loop.
    Sampled(SampledLearningMap),
    /// The map tabulated at harmonics `0, 1, ..` of a period of `samples` samples (e.g. the sampled map of a
    /// general plant's linearized nominal loop, [`crate::linear::SampledMap`]); it must cover the law's
    /// `max_harmonic`.
    Tabulated {
        /// Samples per period N the table was computed for.
        samples: usize,
        /// `H` at harmonics `0 ..= values.len() - 1`.
        values: std::sync::Arc<[Complex64]>,
    },
}

impl NominalMap {
    /// `H` at harmonics `0 ..= max_harmonic` of the loop's period.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`step_s`) if a sampled map was built for another step.
    pub fn harmonics(&self, context: &LearningContext, max_harmonic: usize) -> Result<Vec<Complex64>> {
        let period = context.period_s();
        match self {
            Self::Continuous => Ok((0..=max_harmonic)
                .map(|k| {
                    let w = 2.0 * std::f64::consts::PI * k as f64 / period;
                    Complex64::new(context.b0, 0.0) / Complex64::new(context.rho, w)
                })
                .collect()),
            Self::Sampled(map) => {
                if (map.step_s - context.step_s).abs() > 1e-12 * context.step_s {
                    return Err(Error::InvalidParameter {
                        name: "step_s",
                        value: context.step_s,
                        requirement: "must equal the step the sampled learning map was built for",
                    });
                }
                (0..=max_harmonic).map(|k| map.at_harmonic(context.samples, k)).collect()
            }
            Self::Tabulated { samples, values } => {
                if *samples != context.samples || values.len() <= max_harmonic {
                    return Err(Error::InvalidParameter {
                        name: "max_harmonic",
                        value: max_harmonic as f64,
                        requirement: "must be covered by the tabulated nominal map (same samples per period)",
                    });
                }
                Ok(values[..=max_harmonic].to_vec())
            }
        }
    }
}

/// FFT of one period, planned once for N samples, with its buffers.
#[derive(Clone)]
pub(super) struct Spectrum {
    pub(super) samples: usize,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    buffer: Vec<Complex64>,
    scratch: Vec<Complex64>,
}

impl fmt::Debug for Spectrum {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Spectrum").field("samples", &self.samples).finish_non_exhaustive()
    }
}

impl Spectrum {
    pub(super) fn new(samples: usize) -> Self {
        let mut planner = FftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(samples);
        let inverse = planner.plan_fft_inverse(samples);
        let scratch_len = forward.get_inplace_scratch_len().max(inverse.get_inplace_scratch_len());
        Self {
            samples,
            forward,
            inverse,
            buffer: vec![Complex64::default(); samples],
            scratch: vec![Complex64::default(); scratch_len],
        }
    }

    /// `out[k] = X_k = DFT(x)_k / N` for `k = 0 .. out.len()`.
    pub(super) fn analyze(&mut self, x: &[f64], out: &mut [Complex64]) {
        for (b, &v) in self.buffer.iter_mut().zip(x) {
            *b = Complex64::new(v, 0.0);
        }
        self.forward.process_with_scratch(&mut self.buffer, &mut self.scratch);
        let scale = 1.0 / self.samples as f64;
        for (o, b) in out.iter_mut().zip(&self.buffer) {
            *o = b * scale;
        }
    }

    /// `v_i += sum_{|k| <= K} B_k e^{j w_k t_i}` for the real signal with `B_k = bins[k]`, `k = 0 ..= K`.
    pub(super) fn add_synthesis(&mut self, bins: &[Complex64], v: &mut [f64]) {
        let n = self.samples;
        self.buffer.fill(Complex64::default());
        self.buffer[0] = Complex64::new(bins[0].re, 0.0);
        for (k, &b) in bins.iter().enumerate().skip(1) {
            self.buffer[k] = b;
            self.buffer[n - k] = b.conj();
        }
        self.inverse.process_with_scratch(&mut self.buffer, &mut self.scratch);
        for (x, b) in v.iter_mut().zip(&self.buffer) {
            *x += b.re;
        }
    }
}

/// The per-harmonic machinery both laws share, set up at `initialize` for the loop's N.
#[derive(Debug, Clone)]
struct Band {
    spectrum: Spectrum,
    nominal: Vec<Complex64>,
    psi: Vec<Complex64>,
    step: Vec<Complex64>,
}

impl Band {
    fn new(context: &LearningContext, max_harmonic: usize, map: &NominalMap) -> Result<Self> {
        let n = context.samples;
        if 2 * max_harmonic >= n {
            return Err(Error::InvalidParameter {
                name: "max_harmonic",
                value: max_harmonic as f64,
                requirement: "must be below N/2, the Nyquist harmonic of the loop's samples per period",
            });
        }
        let nominal = map.harmonics(context, max_harmonic)?;
        Ok(Self {
            spectrum: Spectrum::new(n),
            nominal,
            psi: vec![Complex64::default(); max_harmonic + 1],
            step: vec![Complex64::default(); max_harmonic + 1],
        })
    }
}

fn gamma_checked(gamma: f64) -> Result<f64> {
    if gamma.is_finite() && gamma > 0.0 && gamma <= 1.0 {
        Ok(gamma)
    } else {
        Err(Error::InvalidParameter { name: "gamma", value: gamma, requirement: "must be in (0, 1]" })
    }
}

fn max_harmonic_checked(max_harmonic: usize) -> Result<usize> {
    if max_harmonic >= 1 {
        Ok(max_harmonic)
    } else {
        Err(Error::InvalidParameter { name: "max_harmonic", value: 0.0, requirement: "must be at least 1" })
    }
}

fn check_band(context: &LearningContext, data: &IterationData<'_>, feedforward: &[f64]) -> Result<()> {
    check_len("feedforward", context.samples, feedforward.len())?;
    check_len("psi", context.samples, data.psi.len())?;
    check_len("applied feedforward", context.samples, data.feedforward.len())
}

/// Parameters of [`HarmonicInverseLaw`] (config keys `gamma`, `max_harmonic`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicInverseSettings {
    /// `gamma`: step in (0, 1] (default 1: dead-beat on the nominal map).
    pub gamma: f64,
    /// `max_harmonic`: highest harmonic learned, >= 1 and below N/2 (default 200: 100 Hz for T = 2 s).
    pub max_harmonic: usize,
}

impl Default for HarmonicInverseSettings {
    fn default() -> Self {
        Self { gamma: 1.0, max_harmonic: 200 }
    }
}

/// `harmonic-inverse`: invert the nominal learning map per harmonic,
/// `V^{k+1}_m = V^k_m - gamma Psi^k_m / H(j w_m)` for `m = 0 ..= max_harmonic`, other harmonics unchanged.
///
/// Convergence: the linearized mismatch Phi_m = V_m - V_{d,m} (19b) obeys
/// `Phi^{k+1}_m = (1 - gamma H_true(j w_m) / H(j w_m)) Phi^k_m`, so harmonic m contracts iff
/// `|1 - gamma r_m| < 1`, `r_m = H_true / H`, i.e. `Re(r_m) > gamma |r_m|^2 / 2`. On the linearized nominal
/// loop `r_m = 1` and gamma = 1 is dead-beat (one iteration) with [`NominalMap::Sampled`]; with the
/// continuous (23) the hold's half-sample delay leaves `|1 - r_m| ~ w_m h / 2` (0.16 at m = 100, T = 2 s,
/// h = 1 ms). Unlike (24), the rate does not degrade with frequency, but it has no margin against a model
/// error that rotates the true map by more than 60 degrees or doubles it (gamma = 1): then the nominal
/// inverse diverges at those harmonics. The harmonics above `max_harmonic` keep the error they have.
///
/// Config: `law = "harmonic-inverse"`, keys `gamma` (default 1), `max_harmonic` (default 200),
/// `nominal_map` (`"continuous"`, default, or `"sampled"`).
#[derive(Debug, Clone)]
pub struct HarmonicInverseLaw {
    settings: HarmonicInverseSettings,
    map: NominalMap,
    band: Option<Band>,
}

impl HarmonicInverseLaw {
    /// The law on the continuous nominal map (23).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`gamma`, `max_harmonic`) for a bad parameter.
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::{HarmonicInverseLaw, HarmonicInverseSettings};
    /// let law = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 0.5, max_harmonic: 50 })?;
    /// assert_eq!(law.settings().max_harmonic, 50);
    /// let e = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 1.5, max_harmonic: 50 }).unwrap_err();
    /// assert!(e.to_string().contains("gamma"));
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn new(settings: HarmonicInverseSettings) -> Result<Self> {
        Self::with_map(settings, NominalMap::Continuous)
    }

    /// The law on a given nominal map.
    ///
    /// # Errors
    /// As [`HarmonicInverseLaw::new`].
    pub fn with_map(settings: HarmonicInverseSettings, map: NominalMap) -> Result<Self> {
        gamma_checked(settings.gamma)?;
        max_harmonic_checked(settings.max_harmonic)?;
        Ok(Self { settings, map, band: None })
    }

    /// The parameters.
    pub fn settings(&self) -> &HarmonicInverseSettings {
        &self.settings
    }

    /// The nominal map.
    pub fn map(&self) -> &NominalMap {
        &self.map
    }

    fn band(&mut self, context: &LearningContext) -> Result<&mut Band> {
        let band = match self.band.take() {
            Some(b) if b.spectrum.samples == context.samples => b,
            _ => Band::new(context, self.settings.max_harmonic, &self.map)?,
        };
        Ok(self.band.insert(band))
    }
}

impl LearningLaw for HarmonicInverseLaw {
    fn name(&self) -> &'static str {
        "harmonic-inverse"
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        self.band = None;
        self.band(context)?;
        feedforward.fill(0.0);
        Ok(())
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        check_band(context, data, feedforward)?;
        let gamma = self.settings.gamma;
        let band = self.band(context)?;
        band.spectrum.analyze(data.psi, &mut band.psi);
        for ((s, p), h) in band.step.iter_mut().zip(&band.psi).zip(&band.nominal) {
            *s = -gamma * p / h;
        }
        band.spectrum.add_synthesis(&band.step, feedforward);
        Ok(())
    }
}

/// Parameters of [`HarmonicNewtonLaw`] (config keys `gamma`, `max_harmonic`, `regularization`,
/// `forgetting`, `max_step_ratio`, `backtracking`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicNewtonSettings {
    /// `gamma`: step in (0, 1] on the estimated map (default 1: a full Newton step).
    pub gamma: f64,
    /// `max_harmonic`: highest harmonic learned, >= 1 and below N/2 (default 200).
    pub max_harmonic: usize,
    /// `regularization`: ridge weight toward the nominal map, relative to the mean excitation per harmonic
    /// (finite, > 0; default 1e-3). Larger keeps the estimate nearer nominal.
    pub regularization: f64,
    /// `forgetting`: weight lambda of the previous data per iteration, in (0, 1] (default 0.2: the newest pair dominates,
    /// as in a secant method, because the first, largest steps are also the most nonlinear; 1: no forgetting).
    pub forgetting: f64,
    /// `max_step_ratio`: largest per-harmonic step relative to the nominal step, finite and >= 1 (default 3:
    /// enough for true maps down to a third of nominal, |H_true / H| >= 0.4 at the +-30 % corners); bounds
    /// `|H_hat|` from below by `|H| / max_step_ratio`.
    pub max_step_ratio: f64,
    /// `backtracking`: when an iteration ends with a larger in-band `||psi||_T` than the best so far, the
    /// next step starts again from the best iterate and every later step is shortened by this factor, in
    /// (0, 1] (default 0.5; 1 disables the safeguard: every step starts from the last iterate).
    pub backtracking: f64,
}

impl Default for HarmonicNewtonSettings {
    fn default() -> Self {
        Self {
            gamma: 1.0,
            max_harmonic: 200,
            regularization: 1e-3,
            forgetting: 0.2,
            max_step_ratio: 3.0,
            backtracking: 0.5,
        }
    }
}

/// The estimator, the last spectra and the best iterate of [`HarmonicNewtonLaw`].
#[derive(Debug, Clone)]
struct Estimator {
    band: Band,
    feedforward: Vec<Complex64>,
    previous_feedforward: Vec<Complex64>,
    previous_psi: Vec<Complex64>,
    has_previous: bool,
    energy: Vec<f64>,
    cross: Vec<Complex64>,
    estimate: Vec<Complex64>,
    data_points: usize,
    best_norm: f64,
    best_feedforward: Vec<f64>,
    best_psi: Vec<Complex64>,
    rejections: usize,
    trust: f64,
}

impl Estimator {
    fn new(band: Band, samples: usize) -> Self {
        let n = band.nominal.len();
        let zero = vec![Complex64::default(); n];
        Self {
            estimate: band.nominal.clone(),
            band,
            feedforward: zero.clone(),
            previous_feedforward: zero.clone(),
            previous_psi: zero.clone(),
            has_previous: false,
            energy: vec![0.0; n],
            cross: zero.clone(),
            data_points: 0,
            best_norm: f64::INFINITY,
            best_feedforward: vec![0.0; samples],
            best_psi: zero,
            rejections: 0,
            trust: 1.0,
        }
    }

    /// Adds the pair (dV, dPsi) between the previous and this iteration and re-estimates `H_hat`.
    fn learn(&mut self, s: &HarmonicNewtonSettings) {
        for m in 0..self.energy.len() {
            let dv = self.feedforward[m] - self.previous_feedforward[m];
            let dpsi = self.band.psi[m] - self.previous_psi[m];
            self.energy[m] = s.forgetting * self.energy[m] + dv.norm_sqr();
            self.cross[m] = s.forgetting * self.cross[m] + dv.conj() * dpsi;
        }
        self.data_points += 1;
        let mean = self.energy.iter().sum::<f64>() / self.energy.len() as f64;
        let mu = s.regularization * mean;
        for m in 0..self.energy.len() {
            let nominal = self.band.nominal[m];
            let den = self.energy[m] + mu;
            let mut h = if den > 0.0 { (self.cross[m] + nominal * mu) / den } else { nominal };
            if !h.is_finite() {
                h = nominal;
            }
            let floor = nominal.norm() / s.max_step_ratio;
            let size = h.norm();
            if size < floor {
                h = if size > 0.0 { h * (floor / size) } else { nominal };
            }
            self.estimate[m] = h;
        }
    }
}

/// After this many consecutive rejected steps the current iterate is accepted as the new base: the plant
/// did not come back to its best result (it is not repeatable, e.g. stick-slip), so that result is stale.
const REBASE_AFTER_REJECTIONS: usize = 3;

/// `||Psi||_T` over the harmonics `0 ..= K` (Parseval: `|Psi_0|^2 + 2 sum_{m>=1} |Psi_m|^2`).
fn band_norm(bins: &[Complex64]) -> f64 {
    bins.iter().enumerate().map(|(m, b)| if m == 0 { b.norm_sqr() } else { 2.0 * b.norm_sqr() }).sum::<f64>().sqrt()
}

/// `harmonic-newton`: a data-driven Newton (secant) step per harmonic on an estimate of the TRUE learning
/// map, `V^{k+1}_m = V^k_m - gamma Psi^k_m / H_hat^k_m`, `m = 0 ..= max_harmonic`.
///
/// Estimate: between iterations k-1 and k the law sees `dV_m = V^k_m - V^{k-1}_m` (the change of the
/// applied feedforward) and `dPsi_m = Psi^k_m - Psi^{k-1}_m`; linearized, `dPsi_m = H_true,m dV_m`. Per
/// harmonic, `H_hat_m` minimizes the ridge-regularized, exponentially forgotten least squares
///
/// `sum_j lambda^{k-j} |dPsi_m^j - H dV_m^j|^2 + mu |H - H_m|^2`, i.e.
/// `H_hat_m = (S_m + mu H_m) / (E_m + mu)`, `E_m = sum lambda^{k-j} |dV_m^j|^2`,
/// `S_m = sum lambda^{k-j} conj(dV_m^j) dPsi_m^j` (updated recursively),
///
/// with `H_m` the nominal map and `mu = regularization * mean_m E_m`: where a harmonic carried little of the
/// excitation the estimate stays near nominal, where it carried much it follows the data.
///
/// Safeguards:
/// - iteration 0 has no data and steps on the nominal map (as `harmonic-inverse`);
/// - `|H_hat_m| >= |H_m| / max_step_ratio`: no harmonic steps more than `max_step_ratio` nominal steps, and
///   an estimate near zero or non-finite cannot blow the step up (a non-finite one falls back to nominal);
/// - backtracking on the in-band `||psi||_T`: an iteration that ends worse than the best so far is
///   rejected, the next step starts again from the best iterate (on the estimate updated with the
///   rejected step's data) and the step factor `gamma * backtracking^r` shrinks for good (`r` rejections
///   in all, not counting a failed first step, which was a probe on the nominal map); after 3 rejections
///   in a row the current iterate becomes the new base, because the plant
///   evidently does not return to its best result (not repeatable, e.g. stick-slip).
///
/// Convergence: per harmonic `Phi^{k+1}_m = (1 - gamma H_true,m / H_hat_m) Phi^k_m`. A secant estimate
/// from one pair is exact for a linear map, so after the first (nominal) step the factor is
/// `1 - gamma` up to the cross-coupling of harmonics by the nonlinearity and the estimation error,
/// whatever the model error: it survives the errors that break (24) and `harmonic-inverse` (a rotation of
/// the true map beyond 60 degrees). A harmonic that does not contract gets a larger step, hence more
/// excitation, hence a better estimate. It needs what every law here needs, and more strictly: a unique
/// steady state for each v (Theorem 1) that depends smoothly on v. Exact Coulomb friction breaks both
/// (stick-slip: the same v settles to different periodic responses depending on the history), and then
/// no law converges; the safeguards keep the iterates bounded.
///
/// Config: `law = "harmonic-newton"`, keys `gamma` (default 1), `max_harmonic` (default 200),
/// `regularization` (default 1e-3), `forgetting` (default 0.2), `max_step_ratio` (default 3),
/// `backtracking` (default 0.5), `nominal_map` (`"continuous"`, default, or `"sampled"`).
#[derive(Debug, Clone)]
pub struct HarmonicNewtonLaw {
    settings: HarmonicNewtonSettings,
    map: NominalMap,
    estimator: Option<Estimator>,
}

impl HarmonicNewtonLaw {
    /// The law with the continuous nominal map (23) as prior.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the key (`gamma`, `max_harmonic`, `regularization`, `forgetting`,
    /// `max_step_ratio`, `backtracking`) of a bad parameter.
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::{HarmonicNewtonLaw, HarmonicNewtonSettings};
    /// let law = HarmonicNewtonLaw::new(HarmonicNewtonSettings::default())?;
    /// assert_eq!(law.settings().max_step_ratio, 3.0);
    /// let bad = HarmonicNewtonSettings { regularization: f64::NAN, ..HarmonicNewtonSettings::default() };
    /// assert!(HarmonicNewtonLaw::new(bad).unwrap_err().to_string().contains("regularization"));
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn new(settings: HarmonicNewtonSettings) -> Result<Self> {
        Self::with_map(settings, NominalMap::Continuous)
    }

    /// The law with a given nominal map as prior.
    ///
    /// # Errors
    /// As [`HarmonicNewtonLaw::new`].
    pub fn with_map(settings: HarmonicNewtonSettings, map: NominalMap) -> Result<Self> {
        gamma_checked(settings.gamma)?;
        max_harmonic_checked(settings.max_harmonic)?;
        positive("regularization", settings.regularization)?;
        let f = settings.forgetting;
        if !(f.is_finite() && f > 0.0 && f <= 1.0) {
            return Err(Error::InvalidParameter { name: "forgetting", value: f, requirement: "must be in (0, 1]" });
        }
        let r = settings.max_step_ratio;
        if !(r.is_finite() && r >= 1.0) {
            return Err(Error::InvalidParameter {
                name: "max_step_ratio",
                value: r,
                requirement: "must be finite and >= 1",
            });
        }
        let b = settings.backtracking;
        if !(b.is_finite() && b > 0.0 && b <= 1.0) {
            return Err(Error::InvalidParameter { name: "backtracking", value: b, requirement: "must be in (0, 1]" });
        }
        Ok(Self { settings, map, estimator: None })
    }

    /// The parameters.
    pub fn settings(&self) -> &HarmonicNewtonSettings {
        &self.settings
    }

    /// The current estimate `H_hat_m`, `m = 0 ..= max_harmonic` (empty before `initialize`).
    pub fn estimate(&self) -> &[Complex64] {
        self.estimator.as_ref().map_or(&[], |e| &e.estimate)
    }

    /// The nominal map `H_m` the estimate is regularized toward (empty before `initialize`).
    pub fn nominal(&self) -> &[Complex64] {
        self.estimator.as_ref().map_or(&[], |e| &e.band.nominal)
    }

    /// How many (dV, dPsi) pairs the estimate has seen.
    pub fn data_points(&self) -> usize {
        self.estimator.as_ref().map_or(0, |e| e.data_points)
    }

    fn estimator(&mut self, context: &LearningContext) -> Result<&mut Estimator> {
        let estimator = match self.estimator.take() {
            Some(e) if e.band.spectrum.samples == context.samples => e,
            _ => Estimator::new(Band::new(context, self.settings.max_harmonic, &self.map)?, context.samples),
        };
        Ok(self.estimator.insert(estimator))
    }
}

impl LearningLaw for HarmonicNewtonLaw {
    fn name(&self) -> &'static str {
        "harmonic-newton"
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        self.estimator = None;
        self.estimator(context)?;
        feedforward.fill(0.0);
        Ok(())
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        check_band(context, data, feedforward)?;
        let s = self.settings;
        let est = self.estimator(context)?;
        est.band.spectrum.analyze(data.psi, &mut est.band.psi);
        est.band.spectrum.analyze(data.feedforward, &mut est.feedforward);
        if est.has_previous {
            est.learn(&s);
        }
        let norm = band_norm(&est.band.psi);
        let accept = s.backtracking >= 1.0 || norm <= est.best_norm || est.rejections >= REBASE_AFTER_REJECTIONS;
        if accept {
            // Step from here (the first iteration, an improvement, or a plant that did not return to its best).
            est.best_norm = norm;
            est.best_feedforward.copy_from_slice(data.feedforward);
            est.best_psi.copy_from_slice(&est.band.psi);
            est.rejections = 0;
        } else {
            // The last step made psi grow: step again from the best iterate, shorter from now on, on the
            // updated estimate.
            est.rejections += 1;
            if est.data_points > 1 {
                // Not after the first step: that one was a probe on the nominal map, not on the estimate.
                est.trust *= s.backtracking;
            }
        }
        let scale = s.gamma * est.trust;
        feedforward.copy_from_slice(&est.best_feedforward);
        for m in 0..est.band.step.len() {
            est.band.step[m] = -scale * est.best_psi[m] / est.estimate[m];
        }
        est.band.spectrum.add_synthesis(&est.band.step, feedforward);
        std::mem::swap(&mut est.previous_feedforward, &mut est.feedforward);
        est.previous_psi.copy_from_slice(&est.band.psi);
        est.has_previous = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CartPoleNormalForm, CartPoleParameters, NormalForm};
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    const N: usize = 64;
    const CTX: LearningContext = LearningContext { step_s: 0.01, samples: N, b0: 0.5, rho: 4.0, channels: 1 };

    fn harmonic(k: usize, phase: f64) -> Vec<f64> {
        (0..N).map(|i| (2.0 * PI * (k * i) as f64 / N as f64 + phase).cos()).collect()
    }

    fn step(law: &mut impl LearningLaw, psi: &[f64]) -> Vec<f64> {
        let mut v = vec![0.0; N];
        law.initialize(&CTX, &mut v).unwrap();
        let applied = v.clone();
        let data = IterationData { iteration: 0, output_error: psi, psi, feedforward: &applied, control: &applied };
        law.update(&CTX, &data, &mut v).unwrap();
        v
    }

    #[test]
    fn harmonic_inverse_divides_each_harmonic_by_the_nominal_map() {
        let mut law = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 0.5, max_harmonic: 5 }).unwrap();
        // DC: dv = -gamma psi rho / b0.
        let dv = step(&mut law, &[1.0; N]);
        for x in &dv {
            assert_relative_eq!(*x, -0.5 * 4.0 / 0.5, epsilon = 1e-12);
        }
        // Harmonic 3: dv = -gamma Re(e^{j(w t + phase)} (j w + rho) / b0).
        let phase = 0.3;
        let dv = step(&mut law, &harmonic(3, phase));
        let w = 2.0 * PI * 3.0 / CTX.period_s();
        let gain = Complex64::new(CTX.rho, w) / CTX.b0;
        for (i, x) in dv.iter().enumerate() {
            let t = i as f64 * CTX.step_s;
            let expected = -0.5 * (gain * Complex64::from_polar(1.0, w * t + phase)).re;
            assert_relative_eq!(*x, expected, epsilon = 1e-11);
        }
        // Above max_harmonic: no step (the Q-filter).
        let dv = step(&mut law, &harmonic(6, 0.1));
        assert!(dv.iter().all(|x| x.abs() < 1e-12), "{dv:?}");
    }

    #[test]
    fn max_harmonic_must_be_below_nyquist() {
        let mut law = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 1.0, max_harmonic: N / 2 }).unwrap();
        let e = law.initialize(&CTX, &mut [0.0; N]).unwrap_err();
        assert!(matches!(e, Error::InvalidParameter { name: "max_harmonic", .. }), "{e}");
        let mut law = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 1.0, max_harmonic: N / 2 - 1 }).unwrap();
        assert!(law.initialize(&CTX, &mut [0.0; N]).is_ok());
    }

    #[test]
    fn parameters_are_validated_with_their_keys() {
        let hi = |gamma, max_harmonic| HarmonicInverseLaw::new(HarmonicInverseSettings { gamma, max_harmonic });
        for (bad, key) in
            [(hi(0.0, 5), "gamma"), (hi(1.01, 5), "gamma"), (hi(f64::NAN, 5), "gamma"), (hi(1.0, 0), "max_harmonic")]
        {
            let e = bad.unwrap_err();
            assert!(matches!(e, Error::InvalidParameter { name, .. } if name == key), "{e}");
        }
        assert!(hi(1.0, 1).is_ok());
        let d = HarmonicNewtonSettings::default();
        let cases = [
            (HarmonicNewtonSettings { gamma: -0.5, ..d }, "gamma"),
            (HarmonicNewtonSettings { max_harmonic: 0, ..d }, "max_harmonic"),
            (HarmonicNewtonSettings { regularization: 0.0, ..d }, "regularization"),
            (HarmonicNewtonSettings { regularization: f64::INFINITY, ..d }, "regularization"),
            (HarmonicNewtonSettings { forgetting: 0.0, ..d }, "forgetting"),
            (HarmonicNewtonSettings { forgetting: 1.5, ..d }, "forgetting"),
            (HarmonicNewtonSettings { max_step_ratio: 0.5, ..d }, "max_step_ratio"),
            (HarmonicNewtonSettings { max_step_ratio: f64::NAN, ..d }, "max_step_ratio"),
            (HarmonicNewtonSettings { backtracking: 0.0, ..d }, "backtracking"),
            (HarmonicNewtonSettings { backtracking: 2.0, ..d }, "backtracking"),
        ];
        for (settings, key) in cases {
            let e = HarmonicNewtonLaw::new(settings).unwrap_err();
            assert!(matches!(e, Error::InvalidParameter { name, .. } if name == key), "{key}: {e}");
            assert!(e.to_string().contains(key), "{e}");
        }
        assert!(HarmonicNewtonLaw::new(d).is_ok());
    }

    /// A linear "plant" whose map is exactly `ratio * H(j w)` at every harmonic: the data-driven estimate
    /// must find the ratio from one pair of iterations and then step on it.
    #[test]
    fn newton_estimates_a_scaled_map_from_one_pair() {
        let ratio = Complex64::from_polar(2.5, 1.2); // harmonic-inverse would diverge: |1 - ratio| > 1
        let settings =
            HarmonicNewtonSettings { max_harmonic: 8, regularization: 1e-9, ..HarmonicNewtonSettings::default() };
        let mut law = HarmonicNewtonLaw::new(settings).unwrap();
        let mut spectrum = Spectrum::new(N);
        let target: Vec<f64> = (0..N).map(|i| harmonic(1, 0.2)[i] + 0.5 * harmonic(3, 1.0)[i] - 0.3).collect();
        let mut target_bins = vec![Complex64::default(); 9];
        spectrum.analyze(&target, &mut target_bins);
        let nominal = NominalMap::Continuous.harmonics(&CTX, 8).unwrap();
        // psi = ratio H (v - v_target), per harmonic.
        let psi_of = |v: &[f64], spectrum: &mut Spectrum| {
            let mut bins = vec![Complex64::default(); 9];
            spectrum.analyze(v, &mut bins);
            let out: Vec<Complex64> =
                bins.iter().zip(&target_bins).zip(&nominal).map(|((b, t), h)| ratio * h * (b - t)).collect();
            let mut psi = vec![0.0; N];
            spectrum.add_synthesis(&out, &mut psi);
            psi
        };
        let mut v = vec![0.0; N];
        law.initialize(&CTX, &mut v).unwrap();
        let mut norms = Vec::new();
        for k in 0..5 {
            let psi = psi_of(&v, &mut spectrum);
            norms.push(crate::learning::executor::rms(&psi));
            let applied = v.clone();
            let data =
                IterationData { iteration: k, output_error: &psi, psi: &psi, feedforward: &applied, control: &applied };
            law.update(&CTX, &data, &mut v).unwrap();
        }
        assert_eq!(law.data_points(), 4);
        for (m, h) in [1usize, 3].iter().map(|&m| (m, law.estimate()[m])) {
            assert_relative_eq!((h / law.nominal()[m]).re, ratio.re, epsilon = 1e-6);
            assert_relative_eq!((h / law.nominal()[m]).im, ratio.im, epsilon = 1e-6);
        }
        // Iteration 1 overshoots (nominal step, |1 - ratio| = 2.3); from then on the error collapses.
        assert!(norms[1] > norms[0], "{norms:?}");
        assert!(norms[3] < 1e-6 * norms[0], "{norms:?}");
    }

    #[test]
    fn sampled_map_tends_to_the_continuous_one_with_the_hold_delay() {
        let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
        let design = StateFeedback::new(&nf.linearization(), 10.0).unwrap();
        let h = 1e-3;
        let map = SampledLearningMap::new(&design, h).unwrap();
        let samples = 2000;
        for k in [0usize, 1, 5, 20] {
            let w = 2.0 * PI * k as f64 / (samples as f64 * h);
            let sampled = map.at_harmonic(samples, k).unwrap();
            let delayed = design.learning_map(w) * Complex64::from_polar(1.0, -w * h / 2.0);
            // O((w h)^2) apart, plus the O(h) of the inversion's piecewise-linear quadrature at DC.
            assert!((sampled / delayed - 1.0).norm() < 1e-3 + (w * h).powi(2), "k = {k}: {sampled} vs {delayed}");
        }
    }
}
