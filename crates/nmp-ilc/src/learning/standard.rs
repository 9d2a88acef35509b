//! The field's standard ILC laws beside the paper's: `norm-optimal` (L1), `gradient` (L2), `q-filtered` (L3)
//! and `model-free` (L4) (numbered here; the paper's equations are (1)-(24)).
//!
//! All four act on the output error e_y (not on psi) of the closed loop v -> e_y, periodic over T, per
//! harmonic `w_m = 2 pi m / T` (signals as in [`crate::HarmonicInverseLaw`]: `X_m = DFT(x)_m / N`). The
//! nominal G is that loop's map, the all-pass factor of the NMP zeros included: `G(s) = b0 / (s + rho) A(s)`
//! with `A = 1 / (1 + X (sI - Qu)^-1 P)` ([`crate::HarmonicMap::continuous_all_pass`]), or its sampled
//! counterpart `C_y (zI - Phi)^-1 Gamma` ([`crate::HarmonicMap::sampled_output`]). Since `|A| = 1`,
//! `conj(G) E = conj(b0 / (j w + rho)) conj(A) E` and `conj(A) E` is the stable inversion's psi: `norm-optimal`
//! and `gradient` use the inversion implicitly (a damped harmonic inverse and a low-passed paper law); only
//! `q-filtered` and `model-free` are free of it.

use crate::error::{InputError, LawError};
use num_complex::Complex64;

use super::harmonic::Spectrum;
use super::interface::{IterationData, LearningContext, LearningLaw, UpdateStep, check_len};
use crate::error::{Error, Result, positive};

/// Parameters of [`NormOptimalLaw`] (config keys `weight`, `max_harmonic`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormOptimalSettings {
    /// `weight`: w of (L1) relative to `max_m |G_m|^2`, finite and > 0 (default 1e-3).
    pub weight: f64,
    /// `max_harmonic`: highest harmonic learned, >= 1 and below N/2 (default 200).
    pub max_harmonic: usize,
}

impl Default for NormOptimalSettings {
    fn default() -> Self {
        Self { weight: 1e-3, max_harmonic: 200 }
    }
}

/// Parameters of [`GradientLaw`] (config keys `gamma`, `max_harmonic`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GradientSettings {
    /// `gamma`: the step of (L2) \[(unit of v / unit of e_y)^2\], finite and > 0; `None` (default):
    /// `1 / max_m |G_m|^2`. It contracts every harmonic for `0 < gamma < 2 / max |G|^2`.
    pub gamma: Option<f64>,
    /// `max_harmonic`: highest harmonic learned, >= 1 and below N/2 (default 200).
    pub max_harmonic: usize,
}

/// Parameters of [`QFilteredLaw`] (config keys `gamma`, `order`, `cutoff_hz`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QFilteredSettings {
    /// `gamma`: the P-type gain of (L3) \[unit of v / unit of e_y\], finite and non-zero; `None` (default):
    /// `1 / G(0)` (sign `(-1)^(real unstable zeros)` times that of b0 / rho).
    pub gamma: Option<f64>,
    /// `order`: order n of the Butterworth low-pass whose squared magnitude is Q, 1 ..= 16 (default 4).
    pub order: usize,
    /// `cutoff_hz`: its cutoff \[Hz\], finite and > 0; `None` (default): the first frequency where
    /// `Re(G / G(0))` changes sign (the end of the band where the P-type step can contract).
    pub cutoff_hz: Option<f64>,
}

impl Default for QFilteredSettings {
    fn default() -> Self {
        Self { gamma: None, order: 4, cutoff_hz: None }
    }
}

/// Parameters of [`ModelFreeLaw`] (config keys `gamma`, `perturbation_scale`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelFreeSettings {
    /// `gamma`: the step of (L4) \[(unit of v / unit of e_y)^2\], finite and > 0; `None` (default): from a
    /// measured line search after iteration 0 (one more probe), never from the model.
    pub gamma: Option<f64>,
    /// `perturbation_scale`: the probe's RMS relative to the largest RMS of v, of the input u and of e_y (read
    /// in units of v), finite and > 0 (default 0.1).
    pub perturbation_scale: f64,
}

impl Default for ModelFreeSettings {
    fn default() -> Self {
        Self { gamma: None, perturbation_scale: 0.1 }
    }
}

/// The band 0 ..= K of a law on a tabulated G: the FFT and the buffers, set up for the loop's N.
#[derive(Debug, Clone)]
struct PlantBand {
    spectrum: Spectrum,
    error: Vec<Complex64>,
    step: Vec<Complex64>,
}

impl PlantBand {
    fn new(samples: usize, bins: usize) -> Result<Self> {
        if bins == 0 || 2 * (bins - 1) >= samples {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "max_harmonic",
                value: bins.saturating_sub(1) as f64,
                requirement: "must be at least 1 and below N/2, the Nyquist harmonic of the loop's samples per period",
            }));
        }
        Ok(Self {
            spectrum: Spectrum::new(samples),
            error: vec![Complex64::default(); bins],
            step: vec![Complex64::default(); bins],
        })
    }

    /// A band law's start: single-channel, the band set up for the loop's N, v^0 = 0.
    fn initialize(
        law: &'static str,
        band: &mut Option<Self>,
        bins: usize,
        context: &LearningContext,
        feedforward: &mut [f64],
    ) -> Result<()> {
        super::basic::single_channel(law, context)?;
        *band = Some(Self::new(context.samples, bins)?);
        feedforward.fill(0.0);
        Ok(())
    }

    /// A band law's update `V_m <- V_m + step(m, E_m)` at harmonics `0 ..= bins - 1` of e_y (the band rebuilt
    /// if the loop's N changed).
    fn update(
        band: &mut Option<Self>,
        bins: usize,
        context: &LearningContext,
        data: &IterationData<'_>,
        feedforward: &mut [f64],
        step: impl Fn(usize, Complex64) -> Complex64,
    ) -> Result<()> {
        check_data(context, data, feedforward)?;
        let b = match band.take() {
            Some(b) if b.spectrum.samples == context.samples => b,
            _ => Self::new(context.samples, bins)?,
        };
        let b = band.insert(b);
        b.spectrum.analyze(data.output_error, &mut b.error);
        for (m, (s, e)) in b.step.iter_mut().zip(&b.error).enumerate() {
            *s = step(m, *e);
        }
        b.spectrum.add_synthesis(&b.step, feedforward);
        Ok(())
    }
}

fn checked_table(plant: &[Complex64]) -> Result<f64> {
    if plant.len() < 2 {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "max_harmonic",
            value: plant.len().saturating_sub(1) as f64,
            requirement: "must be at least 1",
        }));
    }
    let max = plant.iter().map(|g| g.norm_sqr()).fold(0.0, f64::max);
    if let Some(bad) = plant.iter().find(|g| !g.is_finite()) {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "nominal_map",
            value: bad.re,
            requirement: "must be finite",
        }));
    }
    if max <= 0.0 {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "nominal_map",
            value: 0.0,
            requirement: "must not be zero",
        }));
    }
    Ok(max)
}

fn check_data(context: &LearningContext, data: &IterationData<'_>, feedforward: &[f64]) -> Result<()> {
    check_len("feedforward", context.samples, feedforward.len())?;
    check_len("output_error", context.samples, data.output_error.len())?;
    check_len("applied feedforward", context.samples, data.feedforward.len())
}

/// `norm-optimal`: each iteration minimises `||E_{k+1}||^2 + w ||V_{k+1} - V_k||^2` on the nominal G,
///
/// (L1) `V^{k+1}_m = V^k_m - conj(G_m) E^k_m / (|G_m|^2 + w)`, `m = 0 ..= max_harmonic`,
///
/// with `w = weight * max_m |G_m|^2` (other harmonics unchanged).
///
/// Convergence: on the linear plant `E^{k+1}_m = (1 - G_true,m conj(G_m) / (|G_m|^2 + w)) E^k_m`, which is
/// `w / (|G_m|^2 + w)` on the nominal plant: every harmonic contracts, fastest where |G| is large. Under
/// model error it contracts while `|1 - r_m |G_m|^2 / (|G_m|^2 + w)| < 1`, `r_m = G_true,m / G_m` (a rotation
/// below 90 degrees survives for w large enough; w -> 0 is `harmonic-inverse` on e_y).
///
/// Config: `law = "norm-optimal"`, keys `weight` (1e-3), `max_harmonic` (200), `nominal_map`.
#[derive(Debug, Clone)]
pub struct NormOptimalLaw {
    settings: NormOptimalSettings,
    plant: Vec<Complex64>,
    gain: Vec<Complex64>,
    band: Option<PlantBand>,
}

impl NormOptimalLaw {
    /// The law on `plant`, G at harmonics `0 ..= settings.max_harmonic` of the loop's period.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`weight`, `max_harmonic`, `nominal_map`).
    pub fn new(settings: NormOptimalSettings, plant: Vec<Complex64>) -> Result<Self> {
        positive("weight", settings.weight)?;
        check_len("nominal map (max_harmonic + 1 harmonics)", settings.max_harmonic.saturating_add(1), plant.len())?;
        let max = checked_table(&plant)?;
        let w = settings.weight * max;
        let gain = plant.iter().map(|g| g.conj() / (g.norm_sqr() + w)).collect();
        Ok(Self { settings, plant, gain, band: None })
    }

    /// The parameters.
    pub fn settings(&self) -> &NormOptimalSettings {
        &self.settings
    }

    /// The per-harmonic contraction on the nominal plant, `w / (|G_m|^2 + w)`.
    pub fn nominal_contraction(&self) -> Vec<f64> {
        let max = self.plant.iter().map(|g| g.norm_sqr()).fold(0.0, f64::max);
        let w = self.settings.weight * max;
        self.plant.iter().map(|g| w / (g.norm_sqr() + w)).collect()
    }
}

impl LearningLaw for NormOptimalLaw {
    fn name(&self) -> &'static str {
        "norm-optimal"
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        PlantBand::initialize(self.name(), &mut self.band, self.plant.len(), context, feedforward)
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        let gain = &self.gain;
        PlantBand::update(&mut self.band, self.plant.len(), context, data, feedforward, |m, e| -gain[m] * e)
    }
}

/// `gradient`: steepest descent of `||E||^2` on the nominal G,
///
/// (L2) `V^{k+1}_m = V^k_m - gamma conj(G_m) E^k_m`, `m = 0 ..= max_harmonic`.
///
/// Convergence: on the nominal plant harmonic m contracts by `|1 - gamma |G_m|^2|`, so every harmonic
/// contracts for `0 < gamma < 2 / max |G|^2`; the default `1 / max |G|^2` is dead-beat where |G| is
/// largest and slow where |G| is small (for b0 / (s + rho), at high frequency), and near the far end of the
/// range the large-|G| harmonics oscillate with a rate near 1. Under model error it contracts while
/// `|1 - gamma G_true,m conj(G_m)| < 1`.
///
/// Config: `law = "gradient"`, keys `gamma` (default 1 / max |G|^2), `max_harmonic` (200), `nominal_map`.
#[derive(Debug, Clone)]
pub struct GradientLaw {
    settings: GradientSettings,
    gamma: f64,
    plant: Vec<Complex64>,
    band: Option<PlantBand>,
}

impl GradientLaw {
    /// The law on `plant`, G at harmonics `0 ..= settings.max_harmonic` of the loop's period.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`gamma`, `max_harmonic`, `nominal_map`).
    pub fn new(settings: GradientSettings, plant: Vec<Complex64>) -> Result<Self> {
        if let Some(g) = settings.gamma {
            positive("gamma", g)?;
        }
        check_len("nominal map (max_harmonic + 1 harmonics)", settings.max_harmonic.saturating_add(1), plant.len())?;
        let max = checked_table(&plant)?;
        let gamma = settings.gamma.unwrap_or(1.0 / max);
        Ok(Self { settings, gamma, plant, band: None })
    }

    /// The step in use (the default resolved).
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The parameters as given.
    pub fn settings(&self) -> &GradientSettings {
        &self.settings
    }

    /// The per-harmonic contraction on the nominal plant, `|1 - gamma |G_m|^2|`.
    pub fn nominal_contraction(&self) -> Vec<f64> {
        self.plant.iter().map(|g| (1.0 - self.gamma * g.norm_sqr()).abs()).collect()
    }
}

impl LearningLaw for GradientLaw {
    fn name(&self) -> &'static str {
        "gradient"
    }

    fn resolved_keys(&self) -> Vec<(&'static str, f64)> {
        vec![("gamma", self.gamma)]
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        PlantBand::initialize(self.name(), &mut self.band, self.plant.len(), context, feedforward)
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        let (gamma, plant) = (self.gamma, &self.plant);
        PlantBand::update(&mut self.band, plant.len(), context, data, feedforward, |m, e| -gamma * plant[m].conj() * e)
    }
}

/// `q-filtered`: the classical P-type law through a zero-phase low-pass,
///
/// (L3) `V^{k+1}_m = Q_m (V^k_m - gamma E^k_m)` at every harmonic `0 ..= N/2`,
/// `Q_m = 1 / (1 + (f_m / f_c)^(2 n))`,
///
/// the squared magnitude of a Butterworth filter of order n and cutoff f_c (a forward-backward filter,
/// exact on periodic signals: no end effects). It uses no inversion and no model beyond the defaults.
///
/// Convergence: on the linear plant the mismatch contracts per harmonic by `|Q_m (1 - gamma G_m)|`; with
/// `gamma = 1 / G(0)` the step contracts where `Re(G_m / G(0)) > gamma G(0) |G_m / G(0)|^2 / 2`, which ends
/// near the first sign change of `Re(G / G(0))` (an NMP zero turns the phase), so Q must cut there. The
/// price is a floor: the converged `V = Q (V - gamma E)` keeps `E_m = (1 - Q_m) / (Q_m gamma) V_m`-sized
/// errors at the harmonics Q attenuates (on the paper preset only DC and harmonic 1 are learnable).
///
/// Config: `law = "q-filtered"`, keys `gamma` (default 1 / G(0)), `order` (4), `cutoff_hz` (default the sign
/// change of `Re(G / G(0))`), `nominal_map` (for the defaults).
#[derive(Debug, Clone)]
pub struct QFilteredLaw {
    gamma: f64,
    order: usize,
    cutoff_hz: f64,
    spectrum: Option<(Spectrum, Vec<Complex64>, Vec<Complex64>)>,
}

impl QFilteredLaw {
    /// Highest `order` accepted.
    pub const MAX_ORDER: usize = 16;

    /// The law with the P-type gain `gamma`, filter order `order` and cutoff `cutoff_hz` \[Hz\] (defaults
    /// resolved by the caller, e.g. [`crate::LawSpec`]'s build from the nominal map).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`gamma`, `order`, `cutoff_hz`).
    pub fn new(gamma: f64, order: usize, cutoff_hz: f64) -> Result<Self> {
        if !(gamma.is_finite() && gamma != 0.0) {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "gamma",
                value: gamma,
                requirement: "must be finite and non-zero",
            }));
        }
        check_order(order)?;
        positive("cutoff_hz", cutoff_hz)?;
        Ok(Self { gamma, order, cutoff_hz, spectrum: None })
    }

    /// gamma.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The cutoff \[Hz\].
    pub fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    /// The order.
    pub fn order(&self) -> usize {
        self.order
    }

    /// `Q` at the frequency `f_hz` \[Hz\].
    pub fn q(&self, f_hz: f64) -> f64 {
        1.0 / (1.0 + (f_hz.abs() / self.cutoff_hz).powi(2 * self.order as i32))
    }
}

pub(super) fn check_order(order: usize) -> Result<usize> {
    if (1..=QFilteredLaw::MAX_ORDER).contains(&order) {
        Ok(order)
    } else {
        Err(Error::Input(InputError::InvalidParameter {
            name: "order",
            value: order as f64,
            requirement: "must be in 1 ..= 16",
        }))
    }
}

impl LearningLaw for QFilteredLaw {
    fn name(&self) -> &'static str {
        "q-filtered"
    }

    fn resolved_keys(&self) -> Vec<(&'static str, f64)> {
        vec![("gamma", self.gamma), ("cutoff_hz", self.cutoff_hz)]
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        super::basic::single_channel(self.name(), context)?;
        feedforward.fill(0.0);
        Ok(())
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        check_data(context, data, feedforward)?;
        let n = context.samples;
        let bins = n / 2 + 1;
        let (spectrum, v, e) = match self.spectrum.take() {
            Some(s) if s.0.samples == n => s,
            _ => (Spectrum::new(n), vec![Complex64::default(); bins], vec![Complex64::default(); bins]),
        };
        let (spectrum, v, e) = self.spectrum.insert((spectrum, v, e));
        spectrum.analyze(data.feedforward, v);
        spectrum.analyze(data.output_error, e);
        let period = context.period_s();
        for (m, (vm, em)) in v.iter_mut().zip(e.iter()).enumerate() {
            let q = 1.0 / (1.0 + (m as f64 / period / self.cutoff_hz).powi(2 * self.order as i32));
            *vm = q * (*vm - self.gamma * em);
        }
        feedforward.fill(0.0);
        spectrum.add_synthesis(v, feedforward);
        Ok(())
    }
}

/// `model-free`: gradient descent without a model, the gradient measured by the adjoint experiment.
///
/// After iteration k (v^k applied, e^k recorded in steady state) the law probes: it applies
/// `v^k + alpha R e^k` for n_k + 1 periods (R: time reversal over the period, `(R x)_i = x_{(N - i) mod N}`)
/// and records the last, e^p. On a linear periodic loop `R (e^p - e^k) / alpha = R G R e^k = G^T e^k`, the
/// gradient of `||e||^2 / 2`, exactly and in steady state (one period from v^k's steady state would be a
/// transient, 45 % off on the paper loop, and stall the law). Then
///
/// (L4) `v^{k+1} = v^k - gamma R (e^p - e^k) / alpha`,
///
/// per harmonic `V_m <- V_m - gamma conj(G_true,m) E_m`: the gradient law (L2) on the TRUE map. alpha is
/// set so the probe's RMS is `perturbation_scale` times the largest of the RMS of v, of the input u and of
/// e_y (read in units of v: the floor that gives the probe from v = 0 a scale, where u may vanish too).
/// An iteration costs 2 (n_k + 1) periods. Default gamma: a measured line search after iteration 0, one more
/// probe `v^0 + beta g` (g the measured gradient) gives `G g`, and `gamma = <e, G g> / ||G g||^2` minimises
/// `||e - gamma G g||` on the true plant; it is then kept.
///
/// Safeguard: when `||e_y||_T` grows from one iteration to the next, gamma is halved (a fixed step too long
/// for some harmonic of the true map, e.g. a resonance the line search did not weigh; no extra probe).
///
/// Convergence: per harmonic `|1 - gamma |G_true,m|^2| < 1`, i.e. `0 < gamma < 2 / max |G_true|^2`, whatever
/// the model error; slow where |G_true| is small (high harmonics for b0 / (s + rho)). Needs a repeatable
/// plant whose steady state depends smoothly on v (no stick-slip), and a probe small enough to stay linear.
///
/// Config: `law = "model-free"`, keys `gamma` (default: measured line search), `perturbation_scale` (0.1).
#[derive(Debug, Clone)]
pub struct ModelFreeLaw {
    settings: ModelFreeSettings,
    gamma: Option<f64>,
    probes: usize,
    previous_error_rms: f64,
    pending: ModelFreeStage,
}

/// Where a staged update of [`ModelFreeLaw`] stands.
#[derive(Debug, Clone, Default)]
enum ModelFreeStage {
    /// No update in progress.
    #[default]
    Idle,
    /// The adjoint probe `v + alpha R e` is out.
    Adjoint { alpha: f64, target: f64 },
    /// The line-search probe `v + beta g` is out.
    LineSearch { gradient: Vec<f64>, beta: f64 },
}

impl ModelFreeLaw {
    /// The law.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`gamma`, `perturbation_scale`).
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::{ModelFreeLaw, ModelFreeSettings};
    /// let law = ModelFreeLaw::new(ModelFreeSettings::default())?;
    /// assert_eq!(law.gamma(), None); // measured after iteration 0
    /// let bad = ModelFreeSettings { perturbation_scale: 0.0, ..ModelFreeSettings::default() };
    /// assert!(ModelFreeLaw::new(bad).unwrap_err().to_string().contains("perturbation_scale"));
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn new(settings: ModelFreeSettings) -> Result<Self> {
        if let Some(g) = settings.gamma {
            positive("gamma", g)?;
        }
        positive("perturbation_scale", settings.perturbation_scale)?;
        Ok(Self {
            settings,
            gamma: settings.gamma,
            probes: 0,
            previous_error_rms: f64::INFINITY,
            pending: ModelFreeStage::Idle,
        })
    }

    /// The step in use: the configured one, or the measured one once iteration 0 has been probed.
    pub fn gamma(&self) -> Option<f64> {
        self.gamma
    }

    /// Probe experiments run so far (each of n_k + 1 periods).
    pub fn probes(&self) -> usize {
        self.probes
    }

    /// Writes the probe `v + scale direction` and counts it.
    fn probe(&mut self, v: &[f64], direction: &[f64], scale: f64, probe_feedforward: &mut [f64]) -> Result<UpdateStep> {
        check_len("probe feedforward", v.len(), probe_feedforward.len())?;
        for ((p, a), d) in probe_feedforward.iter_mut().zip(v).zip(direction) {
            *p = a + scale * d;
        }
        self.probes += 1;
        Ok(UpdateStep::Probe)
    }
}

fn flip(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n).map(|i| x[(n - i) % n]).collect()
}

fn rms(x: &[f64]) -> f64 {
    super::executor::rms(x)
}

impl LearningLaw for ModelFreeLaw {
    fn name(&self) -> &'static str {
        "model-free"
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        super::basic::single_channel(self.name(), context)?;
        self.gamma = self.settings.gamma;
        self.probes = 0;
        self.previous_error_rms = f64::INFINITY;
        self.pending = ModelFreeStage::Idle;
        feedforward.fill(0.0);
        Ok(())
    }

    fn update(
        &mut self,
        _context: &LearningContext,
        _data: &IterationData<'_>,
        _feedforward: &mut [f64],
    ) -> Result<()> {
        Err(Error::Law(LawError::ProbeRequired { law: "model-free" }))
    }

    fn begin_update(
        &mut self,
        context: &LearningContext,
        data: &IterationData<'_>,
        feedforward: &mut [f64],
        probe_feedforward: &mut [f64],
    ) -> Result<UpdateStep> {
        check_data(context, data, feedforward)?;
        self.pending = ModelFreeStage::Idle;
        let e = data.output_error;
        let v = data.feedforward;
        let e_rms = rms(e);
        if e_rms == 0.0 {
            feedforward.copy_from_slice(v);
            return Ok(UpdateStep::Done);
        }
        let v_rms = rms(v);
        let u_rms = rms(data.control);
        // The probe's RMS: relative to the largest of v's, u's and e_y's (one unit of v per unit of e_y), so a
        // probe from v = 0, where u may be zero too, still stands above the integration's rounding.
        let reference = v_rms.max(u_rms).max(e_rms);
        if !reference.is_finite() {
            return Err(degenerate(data.iteration, format!("the probe's reference scale is {reference}")));
        }
        let target = self.settings.perturbation_scale * reference;
        // The adjoint experiment: G^T e = R (e(v + alpha R e) - e) / alpha.
        let alpha = target / e_rms;
        self.pending = ModelFreeStage::Adjoint { alpha, target };
        self.probe(v, &flip(e), alpha, probe_feedforward)
    }

    fn continue_update(
        &mut self,
        _context: &LearningContext,
        data: &IterationData<'_>,
        probe_error: &[f64],
        feedforward: &mut [f64],
        probe_feedforward: &mut [f64],
    ) -> Result<UpdateStep> {
        let e = data.output_error;
        let v = data.feedforward;
        check_len("probe output_error", e.len(), probe_error.len())?;
        match std::mem::take(&mut self.pending) {
            ModelFreeStage::Idle => Err(Error::Law(LawError::ProbeRequired { law: "model-free" })),
            ModelFreeStage::Adjoint { alpha, target } => {
                let diff: Vec<f64> = probe_error.iter().zip(e).map(|(p, q)| (p - q) / alpha).collect();
                let gradient = flip(&diff);
                // Safeguard: a fixed step that makes ||e_y|| grow is too long for some harmonic of the true map
                // (|1 - gamma |G_true|^2| > 1, e.g. a resonance the line search did not weigh): halve it.
                let e_rms = rms(e);
                if e_rms > self.previous_error_rms
                    && let Some(g) = self.gamma.as_mut()
                {
                    *g *= 0.5;
                }
                self.previous_error_rms = e_rms;
                match self.gamma {
                    Some(gamma) => {
                        step_along(feedforward, v, &gradient, gamma);
                        Ok(UpdateStep::Done)
                    }
                    None => {
                        // Line search on the true plant: G g from one more probe, gamma = <e, G g> / ||G g||^2.
                        let g_rms = rms(&gradient);
                        if !(g_rms.is_finite() && g_rms > 0.0) {
                            return Err(degenerate(data.iteration, format!("the measured gradient has RMS {g_rms}")));
                        }
                        let beta = target / g_rms;
                        let step = self.probe(v, &gradient, beta, probe_feedforward)?;
                        self.pending = ModelFreeStage::LineSearch { gradient, beta };
                        Ok(step)
                    }
                }
            }
            ModelFreeStage::LineSearch { gradient, beta } => {
                let gg: Vec<f64> = probe_error.iter().zip(e).map(|(p, q)| (p - q) / beta).collect();
                let num: f64 = e.iter().zip(&gg).map(|(a, b)| a * b).sum();
                let den: f64 = gg.iter().map(|b| b * b).sum();
                let g = num / den;
                if !(g.is_finite() && g > 0.0) {
                    return Err(degenerate(data.iteration, format!("the line search gave gamma = {g}")));
                }
                self.gamma = Some(g);
                step_along(feedforward, v, &gradient, g);
                Ok(UpdateStep::Done)
            }
        }
    }
}

fn degenerate(iteration: usize, reason: String) -> Error {
    Error::Law(LawError::DegenerateProbe { law: "model-free", iteration, reason })
}

/// `out = v - gamma g`.
fn step_along(out: &mut [f64], v: &[f64], gradient: &[f64], gamma: f64) {
    for ((o, a), g) in out.iter_mut().zip(v).zip(gradient) {
        *o = a - gamma * g;
    }
}
