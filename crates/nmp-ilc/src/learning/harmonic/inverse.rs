//! `harmonic-inverse`: v^(k+1) = v^k + gamma H^-1 Psi per harmonic, H the nominal learning map.

use super::{Band, check_band, gamma_checked, mat_vec, max_harmonic_checked};
use crate::error::Result;
use crate::learning::interface::{IterationData, LearningContext, LearningLaw};
use crate::learning::map::HarmonicMap;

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
/// loop `r_m = 1` and gamma = 1 is dead-beat (one iteration) with the sampled map
/// ([`HarmonicMap::tabulate`] of the linearized loop's sampled map); with the
/// continuous (23) the hold's half-sample delay leaves `|1 - r_m| ~ w_m h / 2` (0.16 at m = 100, T = 2 s,
/// h = 1 ms). Unlike (24), the rate does not degrade with frequency, but it has no margin against a model
/// error that rotates the true map by more than 60 degrees or doubles it (gamma = 1): then the nominal
/// inverse diverges at those harmonics. The harmonics above `max_harmonic` keep the error they have.
///
/// Square plants (m inputs = m tracked outputs, [`LearningContext::channels`]): the signals are
/// de-interleaved per channel and transformed, `Psi_m`, `V_m` are m-vectors and `H(j w_m)` is m x m
/// ([`HarmonicMap::continuous`] `D / (j w + rho)`, or [`HarmonicMap::tabulate`]):
/// `V^{k+1}_m = V^k_m - gamma H_m^-1 Psi^k_m`, `Phi^{k+1}_m = (I - gamma H_m^-1 H_true,m) Phi^k_m`, which
/// contracts iff every eigenvalue lambda of `H_m^-1 H_true,m` has `|1 - gamma lambda| < 1`. A singular
/// `H_m` is refused at `initialize`.
///
/// Config: `law = "harmonic-inverse"`, keys `gamma` (default 1), `max_harmonic` (default 200),
/// `nominal_map` (`"continuous"`, default, or `"sampled"`).
#[derive(Debug, Clone)]
pub struct HarmonicInverseLaw {
    settings: HarmonicInverseSettings,
    map: Option<HarmonicMap>,
    band: Option<Band>,
}

impl HarmonicInverseLaw {
    /// The law on the continuous nominal map (23) `b0 / (j w + rho)` of the loop it runs in
    /// ([`LearningContext`]'s b0, rho).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`gamma`, `max_harmonic`) for a bad parameter.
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
        Self::checked(settings, None)
    }

    /// The law on a given nominal map.
    ///
    /// # Errors
    /// As [`HarmonicInverseLaw::new`].
    pub fn with_map(settings: HarmonicInverseSettings, map: HarmonicMap) -> Result<Self> {
        Self::checked(settings, Some(map))
    }

    fn checked(settings: HarmonicInverseSettings, map: Option<HarmonicMap>) -> Result<Self> {
        gamma_checked(settings.gamma)?;
        max_harmonic_checked(settings.max_harmonic)?;
        Ok(Self { settings, map, band: None })
    }

    /// The parameters.
    pub fn settings(&self) -> &HarmonicInverseSettings {
        &self.settings
    }

    /// The nominal map given to [`HarmonicInverseLaw::with_map`]; `None` for [`HarmonicInverseLaw::new`]'s
    /// (23) `b0 / (j w + rho)` of the loop it runs in.
    pub fn map(&self) -> Option<&HarmonicMap> {
        self.map.as_ref()
    }

    fn band(&mut self, context: &LearningContext) -> Result<&mut Band> {
        let band = match self.band.take() {
            Some(b) if b.fits(context) => b,
            _ => Band::new(context, self.settings.max_harmonic, self.map.as_ref())?,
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
