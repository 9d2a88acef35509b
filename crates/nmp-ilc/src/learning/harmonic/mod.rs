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

use crate::error::{DesignError, InputError};
use std::fmt;
use std::sync::Arc;

use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use super::interface::{IterationData, LearningContext, check_len};
use super::map::HarmonicMap;
use crate::error::{Error, Result};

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
pub(super) struct Band {
    spectrum: Spectrum,
    channels: usize,
    nominal: Vec<Complex64>,
    /// `H_k^-1` per harmonic (used for m > 1; m = 1 divides by `H_k`).
    nominal_inverse: Vec<Complex64>,
    psi: Vec<Complex64>,
    step: Vec<Complex64>,
}

impl Band {
    /// The band for `map`, or for (23) `b0 / (j w + rho)` of the loop's context without one.
    fn new(context: &LearningContext, max_harmonic: usize, map: Option<&HarmonicMap>) -> Result<Self> {
        let n = context.samples;
        if 2 * max_harmonic >= n {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "max_harmonic",
                value: max_harmonic as f64,
                requirement: "must be below N/2, the Nyquist harmonic of the loop's samples per period",
            }));
        }
        let m = context.channels;
        let of_loop;
        let map = match map {
            Some(map) => map,
            None => {
                of_loop = HarmonicMap::of_loop(context)?;
                &of_loop
            }
        };
        if map.channels() != m {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "nominal_map",
                value: m as f64,
                requirement: "must have the loop's channels m (for m > 1 an m x m map: HarmonicMap::continuous \
                              from D, or HarmonicMap::tabulate)",
            }));
        }
        let matrices = map.harmonics(n, context.step_s, max_harmonic)?;
        let mut nominal = Vec::with_capacity(matrices.len() * m * m);
        let mut nominal_inverse = Vec::with_capacity(matrices.len() * m * m);
        for h in &matrices {
            nominal.extend((0..m * m).map(|x| h[(x / m, x % m)]));
            if m == 1 {
                nominal_inverse.push(Complex64::new(1.0, 0.0) / h[(0, 0)]);
            } else {
                let inverse = h.clone().try_inverse().filter(|i| i.iter().all(|x| x.is_finite())).ok_or(
                    Error::Design(DesignError::SingularMatrix { what: "the nominal learning map at a harmonic" }),
                )?;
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
pub(super) fn mat_vec(a: &[Complex64], x: &[Complex64], scale: f64, y: &mut [Complex64]) {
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
pub(super) fn solve(a: &[Complex64], x: &[Complex64], scale: f64, lu: &mut [Complex64], y: &mut [Complex64]) -> bool {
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
pub(super) fn vec_norm(x: &[Complex64]) -> f64 {
    x.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt()
}

pub(super) fn gamma_checked(gamma: f64) -> Result<f64> {
    if gamma.is_finite() && gamma > 0.0 && gamma <= 1.0 {
        Ok(gamma)
    } else {
        Err(Error::Input(InputError::InvalidParameter {
            name: "gamma",
            value: gamma,
            requirement: "must be in (0, 1]",
        }))
    }
}

pub(super) fn max_harmonic_checked(max_harmonic: usize) -> Result<usize> {
    if max_harmonic >= 1 {
        Ok(max_harmonic)
    } else {
        Err(Error::Input(InputError::InvalidParameter {
            name: "max_harmonic",
            value: 0.0,
            requirement: "must be at least 1",
        }))
    }
}

pub(super) fn check_band(context: &LearningContext, data: &IterationData<'_>, feedforward: &[f64]) -> Result<()> {
    let len = context.samples.saturating_mul(context.channels);
    check_len("feedforward", len, feedforward.len())?;
    check_len("psi", len, data.psi.len())?;
    check_len("applied feedforward", len, data.feedforward.len())
}

mod inverse;
mod newton;
#[cfg(test)]
mod tests;

pub use inverse::{HarmonicInverseLaw, HarmonicInverseSettings};
pub use newton::{HarmonicNewtonLaw, HarmonicNewtonSettings};
