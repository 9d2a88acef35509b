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

use nalgebra::{DMatrix, Matrix3, Vector2};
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
    /// The continuous map of a square plant with m inputs, `H(j w_k) = D / (j w_k + rho)` (m x m), D the
    /// decoupling matrix (config `nominal_map = "continuous"` for m >= 1; m = 1 with `D = [b0]` and the
    /// loop's rho is [`NominalMap::Continuous`]).
    ContinuousSquare {
        /// D (m x m).
        decoupling: DMatrix<f64>,
        /// rho \[1/s\].
        rho: f64,
    },
    /// An m x m map tabulated at harmonics `0, 1, ..` of a period of `samples` samples (e.g.
    /// [`crate::linear::SampledMap::at_harmonic_matrix`]; config `nominal_map = "sampled"` for m >= 1).
    TabulatedSquare {
        /// Samples per period N the table was computed for.
        samples: usize,
        /// `H` (m x m) at harmonics `0 ..= values.len() - 1`.
        values: std::sync::Arc<[DMatrix<Complex64>]>,
    },
}

impl NominalMap {
    /// The tabulated m x m map of a square plant from a function of the harmonic (e.g.
    /// `|k| sampled_map.at_harmonic_matrix(samples, k)`), at harmonics `0 ..= max_harmonic`.
    ///
    /// # Errors
    /// The function's errors; [`Error::DimensionMismatch`] if the matrices are not all m x m alike.
    pub fn tabulate_square(
        samples: usize,
        max_harmonic: usize,
        mut at: impl FnMut(usize) -> Result<DMatrix<Complex64>>,
    ) -> Result<Self> {
        let values: Vec<DMatrix<Complex64>> = (0..=max_harmonic).map(&mut at).collect::<Result<_>>()?;
        let m = values[0].nrows();
        for v in &values {
            if v.nrows() != m || v.ncols() != m {
                return Err(Error::DimensionMismatch {
                    what: "tabulated nominal map",
                    rows: v.nrows(),
                    cols: v.ncols(),
                    expected_rows: m,
                    expected_cols: m,
                });
            }
        }
        Ok(Self::TabulatedSquare { samples, values: values.into() })
    }

    /// m of a square map (`Some(1)` for the single-input variants).
    pub fn channels(&self) -> usize {
        match self {
            Self::Continuous | Self::Sampled(_) | Self::Tabulated { .. } => 1,
            Self::ContinuousSquare { decoupling, .. } => decoupling.nrows(),
            Self::TabulatedSquare { values, .. } => values.first().map_or(0, |v| v.nrows()),
        }
    }

    /// `H` (m x m, m = [`LearningContext::channels`]) at harmonics `0 ..= max_harmonic` of the loop's period;
    /// the single-input variants give 1 x 1 matrices (the numbers of [`NominalMap::harmonics`]).
    ///
    /// # Errors
    /// As [`NominalMap::harmonics`]; [`Error::InvalidParameter`] (`nominal_map`) if the map's m is not the
    /// loop's (in particular [`NominalMap::Continuous`] for m > 1: give D, [`NominalMap::ContinuousSquare`]).
    pub fn harmonic_matrices(&self, context: &LearningContext, max_harmonic: usize) -> Result<Vec<DMatrix<Complex64>>> {
        let m = self.channels();
        if m != context.channels {
            return Err(Error::InvalidParameter {
                name: "nominal_map",
                value: context.channels as f64,
                requirement: "must have the loop's channels m (for m > 1 a square map: NominalMap::ContinuousSquare \
                              from D, or NominalMap::TabulatedSquare)",
            });
        }
        match self {
            Self::Continuous | Self::Sampled(_) | Self::Tabulated { .. } => {
                Ok(self.harmonics(context, max_harmonic)?.into_iter().map(|h| DMatrix::from_element(1, 1, h)).collect())
            }
            Self::ContinuousSquare { decoupling, rho } => {
                let period = context.period_s();
                Ok((0..=max_harmonic)
                    .map(|k| {
                        let w = 2.0 * std::f64::consts::PI * k as f64 / period;
                        let den = Complex64::new(*rho, w);
                        decoupling.map(|d| Complex64::new(d, 0.0) / den)
                    })
                    .collect())
            }
            Self::TabulatedSquare { samples, values } => {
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

    /// `H` at harmonics `0 ..= max_harmonic` of the loop's period (single-input maps; a square map with
    /// m = 1 gives its one entry).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`step_s`) if a sampled map was built for another step;
    /// [`Error::InvalidParameter`] (`nominal_map`) for a square map with m > 1 (use
    /// [`NominalMap::harmonic_matrices`]).
    pub fn harmonics(&self, context: &LearningContext, max_harmonic: usize) -> Result<Vec<Complex64>> {
        let period = context.period_s();
        match self {
            Self::ContinuousSquare { .. } | Self::TabulatedSquare { .. } => {
                if self.channels() != 1 {
                    return Err(Error::InvalidParameter {
                        name: "nominal_map",
                        value: self.channels() as f64,
                        requirement: "is a square map with m > 1: use harmonic_matrices",
                    });
                }
                Ok(self
                    .harmonic_matrices(&LearningContext { channels: 1, ..*context }, max_harmonic)?
                    .into_iter()
                    .map(|h| h[(0, 0)])
                    .collect())
            }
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

impl Spectrum {
    /// `out[k m + j] = X_{j,k}`, the harmonics `k = 0 .. out.len() / m` of channel j of the sample-major `x`
    /// (`x[i m + j]`, m channels); m = 1 is [`Spectrum::analyze`].
    pub(super) fn analyze_channels(&mut self, x: &[f64], m: usize, out: &mut [Complex64]) {
        let scale = 1.0 / self.samples as f64;
        for j in 0..m {
            for (i, b) in self.buffer.iter_mut().enumerate() {
                *b = Complex64::new(x.get(i * m + j).copied().unwrap_or(0.0), 0.0);
            }
            self.forward.process_with_scratch(&mut self.buffer, &mut self.scratch);
            for (k, o) in out.iter_mut().skip(j).step_by(m).enumerate() {
                *o = self.buffer[k] * scale;
            }
        }
    }

    /// `v[i m + j] += sum_{|k| <= K} B_{j,k} e^{j w_k t_i}`, `B_{j,k} = bins[k m + j]`; m = 1 is
    /// [`Spectrum::add_synthesis`].
    pub(super) fn add_synthesis_channels(&mut self, bins: &[Complex64], m: usize, v: &mut [f64]) {
        let n = self.samples;
        for j in 0..m {
            self.buffer.fill(Complex64::default());
            for (k, &b) in bins.iter().skip(j).step_by(m).enumerate() {
                if k == 0 {
                    self.buffer[0] = Complex64::new(b.re, 0.0);
                } else {
                    self.buffer[k] = b;
                    self.buffer[n - k] = b.conj();
                }
            }
            self.inverse.process_with_scratch(&mut self.buffer, &mut self.scratch);
            for (x, b) in v.iter_mut().skip(j).step_by(m).zip(&self.buffer) {
                *x += b.re;
            }
        }
    }
}

/// The per-harmonic machinery both laws share, set up at `initialize` for the loop's N and m.
///
/// Layout: per harmonic k an m-vector (`psi[k m + j]`) or an m x m matrix, row-major
/// (`nominal[k m^2 + r m + c]`).
#[derive(Debug, Clone)]
struct Band {
    spectrum: Spectrum,
    channels: usize,
    nominal: Vec<Complex64>,
    /// `H_k^-1` per harmonic (used for m > 1; m = 1 divides by `H_k`).
    nominal_inverse: Vec<Complex64>,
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
        let m = context.channels;
        let matrices = map.harmonic_matrices(context, max_harmonic)?;
        let mut nominal = Vec::with_capacity(matrices.len() * m * m);
        let mut nominal_inverse = Vec::with_capacity(matrices.len() * m * m);
        for h in &matrices {
            nominal.extend((0..m * m).map(|x| h[(x / m, x % m)]));
            if m == 1 {
                nominal_inverse.push(Complex64::new(1.0, 0.0) / h[(0, 0)]);
            } else {
                let inverse = h
                    .clone()
                    .try_inverse()
                    .filter(|i| i.iter().all(|x| x.is_finite()))
                    .ok_or(Error::SingularMatrix { what: "the nominal learning map at a harmonic" })?;
                nominal_inverse.extend((0..m * m).map(|x| inverse[(x / m, x % m)]));
            }
        }
        Ok(Self {
            spectrum: Spectrum::new(n),
            channels: m,
            nominal,
            nominal_inverse,
            psi: vec![Complex64::default(); (max_harmonic + 1) * m],
            step: vec![Complex64::default(); (max_harmonic + 1) * m],
        })
    }

    fn fits(&self, context: &LearningContext) -> bool {
        self.spectrum.samples == context.samples && self.channels == context.channels
    }
}

/// `y = scale A x` for the m x m row-major `a` and the m-vectors `x`, `y`.
fn mat_vec(a: &[Complex64], x: &[Complex64], scale: f64, y: &mut [Complex64]) {
    let m = x.len();
    for (r, yr) in y.iter_mut().enumerate() {
        let mut acc = Complex64::default();
        for c in 0..m {
            acc += a[r * m + c] * x[c];
        }
        *yr = acc * scale;
    }
}

/// Solves `A y = scale x` (m x m row-major `a`) by Gaussian elimination with partial pivoting in `lu`
/// (m^2 scratch) without allocating; m = 1 is `y = scale x / a`. `false` if A is (numerically) singular
/// or the solution is not finite.
fn solve(a: &[Complex64], x: &[Complex64], scale: f64, lu: &mut [Complex64], y: &mut [Complex64]) -> bool {
    let m = x.len();
    if m == 1 {
        y[0] = scale * x[0] / a[0];
        return y[0].is_finite();
    }
    lu[..m * m].copy_from_slice(&a[..m * m]);
    for (yr, xr) in y.iter_mut().zip(x) {
        *yr = scale * xr;
    }
    let size = a[..m * m].iter().map(|v| v.norm()).fold(0.0, f64::max);
    for col in 0..m {
        let Some(pivot) = (col..m).max_by(|&p, &q| lu[p * m + col].norm().total_cmp(&lu[q * m + col].norm())) else {
            return false;
        };
        let pivot_size = lu[pivot * m + col].norm();
        if pivot_size.is_nan() || pivot_size <= 1e-14 * size {
            return false;
        }
        if pivot != col {
            for c in 0..m {
                lu.swap(pivot * m + c, col * m + c);
            }
            y.swap(pivot, col);
        }
        let diag = lu[col * m + col];
        for r in col + 1..m {
            let f = lu[r * m + col] / diag;
            if f == Complex64::default() {
                continue;
            }
            for c in col..m {
                let v = lu[col * m + c];
                lu[r * m + c] -= f * v;
            }
            let yc = y[col];
            y[r] -= f * yc;
        }
    }
    for r in (0..m).rev() {
        let mut acc = y[r];
        for c in r + 1..m {
            acc -= lu[r * m + c] * y[c];
        }
        y[r] = acc / lu[r * m + r];
    }
    y.iter().all(|v| v.is_finite())
}

/// The Euclidean norm of an m-vector.
fn vec_norm(x: &[Complex64]) -> f64 {
    x.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt()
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
    let len = context.samples.saturating_mul(context.channels);
    check_len("feedforward", len, feedforward.len())?;
    check_len("psi", len, data.psi.len())?;
    check_len("applied feedforward", len, data.feedforward.len())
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
/// Square plants (m inputs = m tracked outputs, [`LearningContext::channels`]): the signals are
/// de-interleaved per channel and transformed, `Psi_m`, `V_m` are m-vectors and `H(j w_m)` is m x m
/// ([`NominalMap::ContinuousSquare`] `D / (j w + rho)`, or [`NominalMap::TabulatedSquare`]):
/// `V^{k+1}_m = V^k_m - gamma H_m^-1 Psi^k_m`, `Phi^{k+1}_m = (I - gamma H_m^-1 H_true,m) Phi^k_m`, which
/// contracts iff every eigenvalue lambda of `H_m^-1 H_true,m` has `|1 - gamma lambda| < 1`. A singular
/// `H_m` is refused at `initialize`.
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
            Some(b) if b.fits(context) => b,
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
        let m = band.channels;
        band.spectrum.analyze_channels(data.psi, m, &mut band.psi);
        if m == 1 {
            for ((s, p), h) in band.step.iter_mut().zip(&band.psi).zip(&band.nominal) {
                *s = -gamma * p / h;
            }
        } else {
            for ((s, p), inv) in band
                .step
                .chunks_exact_mut(m)
                .zip(band.psi.chunks_exact(m))
                .zip(band.nominal_inverse.chunks_exact(m * m))
            {
                mat_vec(inv, p, -gamma, s);
            }
        }
        band.spectrum.add_synthesis_channels(&band.step, m, feedforward);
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
///
/// Per harmonic k: `energy` holds R_k (m x m; m = 1: E_k in its real part), `cross` S_k (m x m),
/// `estimate` H_hat_k (m x m), row-major; the spectra hold m values per harmonic.
#[derive(Debug, Clone)]
struct Estimator {
    band: Band,
    feedforward: Vec<Complex64>,
    previous_feedforward: Vec<Complex64>,
    previous_psi: Vec<Complex64>,
    has_previous: bool,
    energy: Vec<Complex64>,
    cross: Vec<Complex64>,
    estimate: Vec<Complex64>,
    data_points: usize,
    best_norm: f64,
    best_feedforward: Vec<f64>,
    best_psi: Vec<Complex64>,
    rejections: usize,
    trust: f64,
    /// Scratch: dV, dPsi (m each), a nominal step (m), two m x m matrices.
    dv: Vec<Complex64>,
    dpsi: Vec<Complex64>,
    nominal_step: Vec<Complex64>,
    work: Vec<Complex64>,
    work2: Vec<Complex64>,
}

impl Estimator {
    fn new(band: Band, samples: usize) -> Self {
        let m = band.channels;
        let vectors = band.psi.len();
        let matrices = band.nominal.len();
        let zero = vec![Complex64::default(); vectors];
        Self {
            estimate: band.nominal.clone(),
            band,
            feedforward: zero.clone(),
            previous_feedforward: zero.clone(),
            previous_psi: zero.clone(),
            has_previous: false,
            energy: vec![Complex64::default(); matrices],
            cross: vec![Complex64::default(); matrices],
            data_points: 0,
            best_norm: f64::INFINITY,
            best_feedforward: vec![0.0; samples * m],
            best_psi: zero,
            rejections: 0,
            trust: 1.0,
            dv: vec![Complex64::default(); m],
            dpsi: vec![Complex64::default(); m],
            nominal_step: vec![Complex64::default(); m],
            work: vec![Complex64::default(); m * m],
            work2: vec![Complex64::default(); m * m],
        }
    }

    /// Adds the pair (dV, dPsi) between the previous and this iteration and re-estimates `H_hat`.
    fn learn(&mut self, s: &HarmonicNewtonSettings) {
        let m = self.band.channels;
        let mm = m * m;
        let harmonics = self.energy.len() / mm;
        for k in 0..harmonics {
            for j in 0..m {
                self.dv[j] = self.feedforward[k * m + j] - self.previous_feedforward[k * m + j];
                self.dpsi[j] = self.band.psi[k * m + j] - self.previous_psi[k * m + j];
            }
            for r in 0..m {
                for c in 0..m {
                    let i = k * mm + r * m + c;
                    let outer = if r == c {
                        Complex64::new(self.dv[r].norm_sqr(), 0.0)
                    } else {
                        self.dv[r] * self.dv[c].conj()
                    };
                    self.energy[i] = s.forgetting * self.energy[i] + outer;
                    self.cross[i] = s.forgetting * self.cross[i] + self.dv[c].conj() * self.dpsi[r];
                }
            }
        }
        self.data_points += 1;
        // mu = regularization * mean_k trace(R_k) / m (m = 1: the mean energy).
        let mean = (0..harmonics)
            .map(|k| (0..m).map(|j| self.energy[k * mm + j * m + j].re).sum::<f64>() / m as f64)
            .sum::<f64>()
            / harmonics as f64;
        let mu = s.regularization * mean;
        for k in 0..harmonics {
            let block = k * mm..(k + 1) * mm;
            if m == 1 {
                let nominal = self.band.nominal[k];
                let den = self.energy[k].re + mu;
                let mut h = if den > 0.0 { (self.cross[k] + nominal * mu) / den } else { nominal };
                if !h.is_finite() {
                    h = nominal;
                }
                // The step bound ||H_hat^-1 Psi|| <= max_step_ratio ||H^-1 Psi|| is, for m = 1, this floor.
                let floor = nominal.norm() / s.max_step_ratio;
                let size = h.norm();
                if size < floor {
                    h = if size > 0.0 { h * (floor / size) } else { nominal };
                }
                self.estimate[k] = h;
                continue;
            }
            // H_hat = (S + mu H)(R + mu I)^-1: solve (R + mu I)^T X^T = (S + mu H)^T row by row.
            let (a, rhs) = (&mut self.work, &mut self.work2);
            for r in 0..m {
                for c in 0..m {
                    let mut v = self.energy[k * mm + c * m + r];
                    if r == c {
                        v += mu;
                    }
                    a[r * m + c] = v;
                }
            }
            let mut ok = true;
            for r in 0..m {
                // Row r of H_hat: x^T (R + mu I) = n^T, i.e. (R + mu I)^T x = n.
                for c in 0..m {
                    self.dv[c] = self.cross[k * mm + r * m + c] + self.band.nominal[k * mm + r * m + c] * mu;
                }
                if !solve(a, &self.dv, 1.0, rhs, &mut self.dpsi) {
                    ok = false;
                    break;
                }
                self.estimate[k * mm + r * m..k * mm + (r + 1) * m].copy_from_slice(&self.dpsi);
            }
            // A non-finite or singular estimate falls back to nominal.
            let estimate = &self.estimate[block.clone()];
            if ok && estimate.iter().all(|x| x.is_finite()) {
                a.copy_from_slice(estimate);
                ok = estimate_invertible(a, &mut self.work2, &mut self.dv, &mut self.dpsi);
            }
            if !ok {
                self.estimate[block.clone()].copy_from_slice(&self.band.nominal[block]);
            }
        }
    }

    /// `step_k = -scale H_hat_k^-1 Psi_k`, bounded by `max_step_ratio ||H_k^-1 Psi_k||` (m > 1; m = 1 divides
    /// by the floored estimate).
    fn step(&mut self, scale: f64, max_step_ratio: f64) {
        let m = self.band.channels;
        if m == 1 {
            for k in 0..self.band.step.len() {
                self.band.step[k] = -scale * self.best_psi[k] / self.estimate[k];
            }
            return;
        }
        let mm = m * m;
        for k in 0..self.band.step.len() / m {
            let psi = &self.best_psi[k * m..(k + 1) * m];
            mat_vec(&self.band.nominal_inverse[k * mm..(k + 1) * mm], psi, -scale, &mut self.nominal_step);
            let step = &mut self.band.step[k * m..(k + 1) * m];
            if solve(&self.estimate[k * mm..(k + 1) * mm], psi, -scale, &mut self.work, step) {
                let (size, bound) = (vec_norm(step), max_step_ratio * vec_norm(&self.nominal_step));
                if size > bound {
                    let f = bound / size;
                    step.iter_mut().for_each(|x| *x *= f);
                }
            } else {
                step.copy_from_slice(&self.nominal_step);
            }
        }
    }
}

/// Whether the m x m `a` is invertible (a solve of `a y = e_1 + .. + e_m` succeeds); `lu`, `x`, `y` scratch.
fn estimate_invertible(a: &[Complex64], lu: &mut [Complex64], x: &mut [Complex64], y: &mut [Complex64]) -> bool {
    x.fill(Complex64::new(1.0, 0.0));
    solve(a, x, 1.0, lu, y)
}

/// After this many consecutive rejected steps the current iterate is accepted as the new base: the plant
/// did not come back to its best result (it is not repeatable, e.g. stick-slip), so that result is stale.
const REBASE_AFTER_REJECTIONS: usize = 3;

/// `||Psi||_T` over the harmonics `0 ..= K` and the m channels (`bins[k m + j]`; Parseval:
/// `sum_j |Psi_{j,0}|^2 + 2 sum_{k>=1} |Psi_{j,k}|^2`).
fn band_norm(bins: &[Complex64], m: usize) -> f64 {
    bins.chunks_exact(m)
        .enumerate()
        .map(|(k, b)| {
            let e = b.iter().map(|x| x.norm_sqr()).sum::<f64>();
            if k == 0 { e } else { 2.0 * e }
        })
        .sum::<f64>()
        .sqrt()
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
/// Square plants (m channels): per harmonic dV, dPsi are m-vectors and the estimate is m x m, from the
/// forgotten sums `S_m = lambda S_m + dPsi_m dV_m^H`, `R_m = lambda R_m + dV_m dV_m^H` (m x m, in unit of
/// psi x unit of v and (unit of v)^2):
///
/// `H_hat_m = (S_m + mu H_m)(R_m + mu I)^-1`, `mu = regularization * mean_m trace(R_m) / m`
///
/// (m = 1: the formula above). One pair determines H_hat only along dV; the ridge keeps the nominal map in
/// the other directions until the iterations have excited them. The step bound is
/// `||H_hat_m^-1 Psi_m|| <= max_step_ratio ||H_m^-1 Psi_m||` (Euclidean, the step scaled down otherwise;
/// for m = 1 it is the floor on `|H_hat_m|`); a non-finite or singular estimate falls back to nominal;
/// the backtracking norm is `||psi||_T` over all channels, `sqrt(sum_j ||psi_j||_T^2)`. Convergence per
/// harmonic: the eigenvalues of `I - gamma H_hat_m^-1 H_true,m` inside the unit circle.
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

    /// The current estimate `H_hat_m`, `m = 0 ..= max_harmonic` (empty before `initialize`): one value per
    /// harmonic for m = 1, m x m row-major per harmonic for m channels (`[k m^2 + r m + c]`).
    pub fn estimate(&self) -> &[Complex64] {
        self.estimator.as_ref().map_or(&[], |e| &e.estimate)
    }

    /// The nominal map `H_m` the estimate is regularized toward (empty before `initialize`; layout as
    /// [`HarmonicNewtonLaw::estimate`]).
    pub fn nominal(&self) -> &[Complex64] {
        self.estimator.as_ref().map_or(&[], |e| &e.band.nominal)
    }

    /// How many (dV, dPsi) pairs the estimate has seen.
    pub fn data_points(&self) -> usize {
        self.estimator.as_ref().map_or(0, |e| e.data_points)
    }

    fn estimator(&mut self, context: &LearningContext) -> Result<&mut Estimator> {
        let estimator = match self.estimator.take() {
            Some(e) if e.band.fits(context) => e,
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
        let m = est.band.channels;
        est.band.spectrum.analyze_channels(data.psi, m, &mut est.band.psi);
        est.band.spectrum.analyze_channels(data.feedforward, m, &mut est.feedforward);
        if est.has_previous {
            est.learn(&s);
        }
        let norm = band_norm(&est.band.psi, m);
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
        est.step(scale, s.max_step_ratio);
        est.band.spectrum.add_synthesis_channels(&est.band.step, m, feedforward);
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
