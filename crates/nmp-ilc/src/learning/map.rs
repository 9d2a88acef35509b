//! [`HarmonicMap`]: the one per-harmonic m x m map of the linearized nominal loop, phi -> psi or v -> e_y.

use crate::error::{DesignError, InputError};
use std::sync::Arc;

use nalgebra::DMatrix;
use num_complex::Complex64;

use super::interface::LearningContext;
use crate::error::{Error, Result, positive};
use crate::linear::{LinearDesign, SampledMap};

/// Where a [`HarmonicMap`]'s values come from.
#[derive(Debug, Clone, PartialEq)]
enum Source {
    /// `D / (j w + rho)` (23).
    Continuous { decoupling: DMatrix<f64>, rho: f64 },
    /// `A(j w) D / (j w + rho)`, A the all-pass of the design's unstable zeros.
    AllPass(Arc<LinearDesign>),
    /// `G_h(e^{j w h}) = C_y (zI - Phi)^-1 Gamma` of the sampled loop.
    SampledOutput(Arc<SampledMap>),
    /// Values at harmonics `0 ..= values.len() - 1` of a period of `samples` samples.
    Tabulated { samples: usize, values: Arc<[DMatrix<Complex64>]> },
}

/// A per-harmonic m x m complex map of the linearized nominal loop, in either role the model-based laws
/// give it:
///
/// - phi -> psi, the learning map H the harmonic laws invert (`harmonic-inverse`, `harmonic-newton`):
///   (23) `H(j w) = D / (j w + rho)` (`D = [b0]` for m = 1; [`HarmonicMap::continuous`]) or the sampled
///   map of the linearized loop ([`HarmonicMap::tabulate`]);
/// - v -> e_y, the closed loop G of `norm-optimal`, `gradient`, `q-filtered`:
///   `G(j w) = A(j w) D / (j w + rho)`, A the all-pass of the design's unstable zeros
///   ([`HarmonicMap::continuous_all_pass`]), or the sampled `C_y (zI - Phi)^-1 Gamma`
///   ([`HarmonicMap::sampled_output`]).
///
/// It is evaluated at a frequency w \[rad/s\] ([`HarmonicMap::at`]) or at harmonic k of a period of N samples
/// of h seconds, `w_k = 2 pi k / (N h)` ([`HarmonicMap::at_harmonic`]; a table is known there only). m = 1 is a 1 x 1 map with scalar accessors ([`HarmonicMap::scalar_at`],
/// [`HarmonicMap::scalar_harmonics`]) for the single-channel laws. An input delay d \[s\] (a rig's delay of
/// `d / h` samples) is a factor of any map, `H(j w) e^{-j w d}` ([`HarmonicMap::delayed`]).
///
/// # Example
/// ```
/// use nmp_ilc::{HarmonicMap, LearningContext};
/// use num_complex::Complex64;
/// // (23) with b0 = 0.5, rho = 4 [1/s], at harmonic 1 of a period of 100 samples of 10 ms (w = 2 pi rad/s).
/// let context = LearningContext { step_s: 0.01, samples: 100, b0: 0.5, rho: 4.0, channels: 1 };
/// let map = HarmonicMap::of_loop(&context)?;
/// let h = map.scalar_at_harmonic(100, 0.01, 1)?;
/// let w = 2.0 * std::f64::consts::PI;
/// let want = Complex64::new(0.5, 0.0) / Complex64::new(4.0, w);
/// assert!((h - want).norm() < 1e-15);
/// // Two samples late: the factor e^{-j w 2 h}.
/// let late = map.delayed(0.02)?.scalar_at_harmonic(100, 0.01, 1)?;
/// assert!((late - want * Complex64::from_polar(1.0, -w * 0.02)).norm() < 1e-15);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicMap {
    source: Source,
    /// The input delay d \[s\] (0: none).
    delay_s: f64,
}

impl HarmonicMap {
    fn from_source(source: Source) -> Self {
        Self { source, delay_s: 0.0 }
    }

    /// (23) `H(j w) = D / (j w + rho)` (m x m, D the decoupling matrix, rho \[1/s\]): the continuous learning
    /// map phi -> psi (config `nominal_map = "continuous"` of the harmonic laws).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) if D is empty or not square; [`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) for a non-finite
    /// entry of D; [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`rho`) unless rho is finite and > 0.
    pub fn continuous(decoupling: DMatrix<f64>, rho: f64) -> Result<Self> {
        let m = decoupling.nrows();
        if m == 0 || decoupling.ncols() != m {
            return Err(Error::Input(InputError::DimensionMismatch {
                what: "the decoupling matrix D of the continuous map",
                rows: m,
                cols: decoupling.ncols(),
                expected_rows: m.max(1),
                expected_cols: m.max(1),
            }));
        }
        if let Some((i, &value)) = decoupling.iter().enumerate().find(|(_, d)| !d.is_finite()) {
            // Column-major: entry i is (i % m, i / m).
            return Err(Error::Input(InputError::NonFiniteEntry { what: "D", row: i % m, col: i / m, value }));
        }
        positive("rho", rho)?;
        Ok(Self::from_source(Source::Continuous { decoupling, rho }))
    }

    /// (23) `H(j w) = b0 / (j w + rho)` of the loop, with the context's b0 and rho \[1/s\]: the 1 x 1
    /// [`HarmonicMap::continuous`] with `D = [b0]` (the map of [`crate::HarmonicInverseLaw::new`]).
    ///
    /// # Errors
    /// As [`HarmonicMap::continuous`].
    pub fn of_loop(context: &LearningContext) -> Result<Self> {
        Self::continuous(DMatrix::from_element(1, 1, context.b0), context.rho)
    }

    /// `G(j w) = A(j w) D / (j w + rho)` (m x m), the continuous closed loop v -> e_y of `design` with the
    /// all-pass A of its unstable zeros, `A(s)^-1 = I + X (sI - Qu)^-1 P`
    /// ([`LinearDesign::inverse_all_pass_matrix`]; config `nominal_map = "continuous"` of the laws on e_y).
    pub fn continuous_all_pass(design: Arc<LinearDesign>) -> Self {
        Self::from_source(Source::AllPass(design))
    }

    /// `G_h(e^{j w h}) = C_y (zI - Phi)^-1 Gamma` (m x m), the sampled closed loop v -> e_y of the linearized
    /// nominal loop under the zero-order hold ([`SampledMap::plant_matrix_at`]; config
    /// `nominal_map = "sampled"` of the laws on e_y).
    pub fn sampled_output(map: Arc<SampledMap>) -> Self {
        Self::from_source(Source::SampledOutput(map))
    }

    /// The map tabulated at harmonics `0 ..= max_harmonic` of a period of `samples` samples from a function
    /// of the harmonic (e.g. `|k| sampled_map.at_harmonic_matrix(samples, k)`, the sampled phi -> psi map of
    /// a general plant's linearized nominal loop; config `nominal_map = "sampled"` of the harmonic laws).
    ///
    /// # Errors
    /// The function's errors; [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) if the matrices are not all m x m alike (m >= 1).
    pub fn tabulate(
        samples: usize,
        max_harmonic: usize,
        at: impl FnMut(usize) -> Result<DMatrix<Complex64>>,
    ) -> Result<Self> {
        Self::tabulated(samples, (0..=max_harmonic).map(at).collect::<Result<_>>()?)
    }

    /// The map given at harmonics `0 ..= values.len() - 1` of a period of `samples` samples.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) if `values` is empty or its matrices are not all m x m alike (m >= 1).
    pub fn tabulated(samples: usize, values: Vec<DMatrix<Complex64>>) -> Result<Self> {
        let Some(first) = values.first() else {
            return Err(Error::Input(InputError::DimensionMismatch {
                what: "tabulated nominal map (no harmonics)",
                rows: 0,
                cols: 0,
                expected_rows: 1,
                expected_cols: 1,
            }));
        };
        let m = first.nrows().max(1);
        if let Some(v) = values.iter().find(|v| v.nrows() != m || v.ncols() != m) {
            return Err(Error::Input(InputError::DimensionMismatch {
                what: "tabulated nominal map",
                rows: v.nrows(),
                cols: v.ncols(),
                expected_rows: m,
                expected_cols: m,
            }));
        }
        Ok(Self::from_source(Source::Tabulated { samples, values: values.into() }))
    }

    /// This map with the input `delay_s` \[s\] late: `H(j w) e^{-j w delay_s}` (a rig's delay of d samples
    /// is `delay_s = d h`; a delayed map delayed again adds the delays).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`delay_s`) unless it is finite and >= 0.
    pub fn delayed(mut self, delay_s: f64) -> Result<Self> {
        crate::error::non_negative("delay_s", delay_s)?;
        self.delay_s += delay_s;
        Ok(self)
    }

    /// The input delay d \[s\] (0: none).
    pub fn delay_s(&self) -> f64 {
        self.delay_s
    }

    /// m: the map is m x m.
    pub fn channels(&self) -> usize {
        match &self.source {
            Source::Continuous { decoupling, .. } => decoupling.nrows(),
            Source::AllPass(design) => design.outputs(),
            Source::SampledOutput(map) => map.outputs(),
            Source::Tabulated { values, .. } => values.first().map_or(0, |v| v.nrows()),
        }
    }

    /// The table `(samples per period N, values at harmonics 0 ..= len - 1)` of a tabulated map (without
    /// its delay factor); `None` for the other sources.
    pub fn table(&self) -> Option<(usize, &[DMatrix<Complex64>])> {
        match &self.source {
            Source::Tabulated { samples, values } => Some((*samples, values)),
            _ => None,
        }
    }

    /// The map (m x m) at the frequency `omega_rad_s` \[rad/s\].
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`omega_rad_s`) for a tabulated map (known at
    /// harmonics only: [`HarmonicMap::at_harmonic`]); [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) at a zero of the all-pass'
    /// inverse or a sampled pole on the unit circle.
    pub fn at(&self, omega_rad_s: f64) -> Result<DMatrix<Complex64>> {
        let h = match &self.source {
            Source::Continuous { decoupling, rho } => {
                let den = Complex64::new(*rho, omega_rad_s);
                decoupling.map(|d| Complex64::new(d, 0.0) / den)
            }
            Source::AllPass(design) if design.outputs() == 1 => {
                DMatrix::from_element(1, 1, all_pass(design, omega_rad_s)?)
            }
            Source::AllPass(design) => design
                .inverse_all_pass_matrix(Complex64::new(0.0, omega_rad_s))?
                .lu()
                .solve(&design.learning_map_matrix(omega_rad_s))
                .ok_or(Error::Design(DesignError::SingularMatrix { what: "A(j w)^-1" }))?,
            Source::SampledOutput(map) => {
                map.plant_matrix_at(Complex64::from_polar(1.0, omega_rad_s * map.step_s()))?
            }
            Source::Tabulated { .. } => return Err(harmonics_only(omega_rad_s)),
        };
        Ok(self.delay_matrix(h, omega_rad_s))
    }

    /// The 1 x 1 map's value at the frequency `omega_rad_s` \[rad/s\].
    ///
    /// # Errors
    /// As [`HarmonicMap::at`]; [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`nominal_map`) for m > 1.
    pub fn scalar_at(&self, omega_rad_s: f64) -> Result<Complex64> {
        self.check_scalar()?;
        let h = match &self.source {
            Source::Continuous { decoupling, rho } => {
                Complex64::new(decoupling[(0, 0)], 0.0) / Complex64::new(*rho, omega_rad_s)
            }
            Source::AllPass(design) => all_pass(design, omega_rad_s)?,
            Source::SampledOutput(map) => map.plant_at(Complex64::from_polar(1.0, omega_rad_s * map.step_s()))?,
            Source::Tabulated { .. } => return Err(harmonics_only(omega_rad_s)),
        };
        Ok(self.delay_scalar(h, omega_rad_s))
    }

    /// The map (m x m) at harmonic `harmonic` of a period of `samples` samples of `step_s` \[s\]:
    /// `w_k = 2 pi k / (N h)`.
    ///
    /// # Errors
    /// [`Error::InvalidHarmonic`](crate::InputError::InvalidHarmonic) for `samples < 2` or `harmonic > samples / 2`; [`Error::InvalidParameter`](crate::InputError::InvalidParameter)
    /// (`step_s`) unless it is finite and > 0;
    /// (`max_harmonic`) for a table of another N or not covering the harmonic; as [`HarmonicMap::at`].
    pub fn at_harmonic(&self, samples: usize, step_s: f64, harmonic: usize) -> Result<DMatrix<Complex64>> {
        let w = harmonic_omega(samples, step_s, harmonic)?;
        match &self.source {
            Source::Tabulated { samples: n, values } => {
                Ok(self.delay_matrix(table(*n, values, samples, harmonic)?.clone(), w))
            }
            _ => self.at(w),
        }
    }

    /// The 1 x 1 map's value at harmonic `harmonic` of a period of `samples` samples of `step_s` \[s\].
    ///
    /// # Errors
    /// As [`HarmonicMap::at_harmonic`]; [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`nominal_map`) for m > 1.
    pub fn scalar_at_harmonic(&self, samples: usize, step_s: f64, harmonic: usize) -> Result<Complex64> {
        self.check_scalar()?;
        let w = harmonic_omega(samples, step_s, harmonic)?;
        match &self.source {
            Source::Tabulated { samples: n, values } => {
                Ok(self.delay_scalar(table(*n, values, samples, harmonic)?[(0, 0)], w))
            }
            _ => self.scalar_at(w),
        }
    }

    /// The map (m x m) at harmonics `0 ..= max_harmonic` of a period of `samples` samples of `step_s` \[s\].
    ///
    /// # Errors
    /// As [`HarmonicMap::at_harmonic`].
    pub fn harmonics(&self, samples: usize, step_s: f64, max_harmonic: usize) -> Result<Vec<DMatrix<Complex64>>> {
        (0..=max_harmonic).map(|k| self.at_harmonic(samples, step_s, k)).collect()
    }

    /// The 1 x 1 map's values at harmonics `0 ..= max_harmonic` of a period of `samples` samples of `step_s`
    /// \[s\].
    ///
    /// # Errors
    /// As [`HarmonicMap::scalar_at_harmonic`].
    pub fn scalar_harmonics(&self, samples: usize, step_s: f64, max_harmonic: usize) -> Result<Vec<Complex64>> {
        (0..=max_harmonic).map(|k| self.scalar_at_harmonic(samples, step_s, k)).collect()
    }

    /// The first frequency \[Hz\] above 0 where `Re(G / G(0))` of the 1 x 1 map changes sign, scanned in steps
    /// of `1 / (64 T)` (`period_s` = T \[s\]) up to `max_hz` \[Hz\]; `None` if it keeps its sign.
    ///
    /// # Errors
    /// As [`HarmonicMap::scalar_at`].
    pub fn first_sign_change_hz(&self, period_s: f64, max_hz: f64) -> Result<Option<f64>> {
        let g0 = self.scalar_at(0.0)?;
        let df = 1.0 / (64.0 * period_s);
        let steps = (max_hz / df).floor() as usize;
        let mut previous = (0.0, 1.0);
        for i in 1..=steps {
            let f = i as f64 * df;
            let r = (self.scalar_at(2.0 * std::f64::consts::PI * f)? / g0).re;
            if r <= 0.0 {
                // Linear interpolation between the last positive sample and this one.
                let (f0, r0) = previous;
                return Ok(Some(f0 + (f - f0) * r0 / (r0 - r)));
            }
            previous = (f, r);
        }
        Ok(None)
    }

    fn check_scalar(&self) -> Result<()> {
        let m = self.channels();
        if m == 1 {
            Ok(())
        } else {
            Err(Error::Input(InputError::InvalidParameter {
                name: "nominal_map",
                value: m as f64,
                requirement: "is an m x m map with m != 1: evaluate it as a matrix (HarmonicMap::at_harmonic)",
            }))
        }
    }

    /// `h e^{-j w d}` (h itself without a delay).
    fn delay_scalar(&self, h: Complex64, omega_rad_s: f64) -> Complex64 {
        if self.delay_s == 0.0 { h } else { h * Complex64::from_polar(1.0, -omega_rad_s * self.delay_s) }
    }

    fn delay_matrix(&self, h: DMatrix<Complex64>, omega_rad_s: f64) -> DMatrix<Complex64> {
        if self.delay_s == 0.0 {
            h
        } else {
            let factor = Complex64::from_polar(1.0, -omega_rad_s * self.delay_s);
            h.map(|x| x * factor)
        }
    }
}

/// `G(j w) = (b0 / (j w + rho)) / A(j w)^-1` of a single-output design.
fn all_pass(design: &LinearDesign, omega_rad_s: f64) -> Result<Complex64> {
    let inverse = design.inverse_all_pass(Complex64::new(0.0, omega_rad_s))?;
    Ok(design.learning_map(omega_rad_s) / inverse)
}

fn harmonics_only(omega_rad_s: f64) -> Error {
    Error::Input(InputError::InvalidParameter {
        name: "omega_rad_s",
        value: omega_rad_s,
        requirement: "is not a harmonic: a tabulated or sampled learning map is known at the harmonics of its \
                      period only (HarmonicMap::at_harmonic)",
    })
}

/// `w_k = 2 pi k / (N h)` \[rad/s\], the arguments checked.
fn harmonic_omega(samples: usize, step_s: f64, harmonic: usize) -> Result<f64> {
    if samples < 2 || harmonic > samples / 2 {
        return Err(Error::Input(InputError::InvalidHarmonic { samples, harmonic }));
    }
    positive("step_s", step_s)?;
    let period = samples as f64 * step_s;
    Ok(2.0 * std::f64::consts::PI * harmonic as f64 / period)
}

fn table(
    table_samples: usize,
    values: &[DMatrix<Complex64>],
    samples: usize,
    harmonic: usize,
) -> Result<&DMatrix<Complex64>> {
    match values.get(harmonic) {
        Some(v) if table_samples == samples => Ok(v),
        _ => Err(Error::Input(InputError::InvalidParameter {
            name: "max_harmonic",
            value: harmonic as f64,
            requirement: "must be covered by the tabulated nominal map (same samples per period)",
        })),
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // the scalar formulas are meant bit for bit
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const N: usize = 64;
    const H: f64 = 0.01;

    fn omega(k: usize) -> f64 {
        2.0 * PI * k as f64 / (N as f64 * H)
    }

    #[test]
    fn the_one_channel_map_is_the_scalar_formula_23() {
        let (b0, rho) = (0.5, 4.0);
        let context = LearningContext { step_s: H, samples: N, b0, rho, channels: 1 };
        let map = HarmonicMap::of_loop(&context).unwrap();
        assert_eq!(map.channels(), 1);
        let matrices = map.harmonics(N, H, 10).unwrap();
        for (k, (h, m)) in map.scalar_harmonics(N, H, 10).unwrap().iter().zip(&matrices).enumerate() {
            let want = Complex64::new(b0, 0.0) / Complex64::new(rho, omega(k));
            assert_eq!(*h, want, "k = {k}");
            assert_eq!((m.nrows(), m.ncols(), m[(0, 0)]), (1, 1, want), "k = {k}");
            assert_eq!(map.scalar_at(omega(k)).unwrap(), want);
        }
    }

    #[test]
    fn the_square_continuous_map_is_d_over_jw_plus_rho() {
        let d = DMatrix::from_row_slice(2, 2, &[0.0, 0.1, 1.0, -0.3]);
        let rho = 10.0;
        let map = HarmonicMap::continuous(d.clone(), rho).unwrap();
        assert_eq!(map.channels(), 2);
        for k in [0usize, 1, 7, 31] {
            let got = map.at_harmonic(N, H, k).unwrap();
            let want = d.map(|x| Complex64::new(x, 0.0)) / Complex64::new(rho, omega(k));
            assert!((&got - &want).norm() <= 1e-15 * want.norm(), "k = {k}: {got} vs {want}");
        }
        // The scalar accessors refuse m = 2, by name.
        let e = map.scalar_at_harmonic(N, H, 1).unwrap_err();
        assert!(matches!(e, Error::Input(InputError::InvalidParameter { name: "nominal_map", value: 2.0, .. })), "{e}");
    }

    #[test]
    fn a_delay_factor_on_a_tabulated_map_is_the_delayed_evaluation() {
        let values: Vec<Complex64> = (0..=8).map(|k| Complex64::new(1.0 + k as f64, -0.5 * k as f64)).collect();
        let map = HarmonicMap::tabulate(N, 8, |k| Ok(DMatrix::from_element(1, 1, values[k]))).unwrap();
        let d = 3;
        let late = map.clone().delayed(d as f64 * H).unwrap();
        assert_eq!(late.delay_s(), 3.0 * H);
        for (k, &value) in values.iter().enumerate() {
            let want = value * crate::rig::delay_factor(omega(k), d, H);
            let got = late.scalar_at_harmonic(N, H, k).unwrap();
            assert!((got - want).norm() <= 1e-14 * want.norm(), "k = {k}: {got} vs {want}");
            assert!((late.at_harmonic(N, H, k).unwrap()[(0, 0)] - got).norm() == 0.0);
            assert_eq!(map.scalar_at_harmonic(N, H, k).unwrap(), value);
        }
        // Known at its harmonics only, of its own N.
        assert!(matches!(
            late.scalar_at(1.0),
            Err(Error::Input(InputError::InvalidParameter { name: "omega_rad_s", .. }))
        ));
        assert!(matches!(
            map.at_harmonic(2 * N, H, 1),
            Err(Error::Input(InputError::InvalidParameter { name: "max_harmonic", .. }))
        ));
        assert!(matches!(
            map.at_harmonic(N, H, 9),
            Err(Error::Input(InputError::InvalidParameter { name: "max_harmonic", .. }))
        ));
        assert!(matches!(
            map.at_harmonic(N, H, N),
            Err(Error::Input(InputError::InvalidHarmonic { samples: N, harmonic: N }))
        ));
        assert!(matches!(
            map.clone().delayed(-1.0),
            Err(Error::Input(InputError::InvalidParameter { name: "delay_s", .. }))
        ));
        assert!(matches!(
            map.delayed(f64::NAN),
            Err(Error::Input(InputError::InvalidParameter { name: "delay_s", .. }))
        ));
    }

    #[test]
    fn bad_sources_are_refused_with_their_numbers() {
        let e = HarmonicMap::continuous(DMatrix::zeros(2, 3), 1.0).unwrap_err();
        assert!(matches!(e, Error::Input(InputError::DimensionMismatch { rows: 2, cols: 3, .. })), "{e}");
        let e = HarmonicMap::continuous(DMatrix::from_row_slice(2, 2, &[1.0, 0.0, f64::NAN, 1.0]), 1.0).unwrap_err();
        assert!(matches!(e, Error::Input(InputError::NonFiniteEntry { row: 1, col: 0, .. })), "{e}");
        let e = HarmonicMap::continuous(DMatrix::from_element(1, 1, 1.0), 0.0).unwrap_err();
        assert!(matches!(e, Error::Input(InputError::InvalidParameter { name: "rho", value: 0.0, .. })), "{e}");
        assert!(matches!(
            HarmonicMap::tabulated(N, Vec::new()),
            Err(Error::Input(InputError::DimensionMismatch { .. }))
        ));
        let mixed = vec![DMatrix::zeros(2, 2), DMatrix::zeros(1, 1)];
        assert!(matches!(
            HarmonicMap::tabulated(N, mixed),
            Err(Error::Input(InputError::DimensionMismatch { rows: 1, .. }))
        ));
        let map = HarmonicMap::continuous(DMatrix::from_element(1, 1, 1.0), 1.0).unwrap();
        assert!(matches!(
            map.at_harmonic(N, 0.0, 1),
            Err(Error::Input(InputError::InvalidParameter { name: "step_s", .. }))
        ));
        assert!(matches!(map.at_harmonic(1, H, 0), Err(Error::Input(InputError::InvalidHarmonic { samples: 1, .. }))));
    }
}
