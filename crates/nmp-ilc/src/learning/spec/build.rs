//! Building a law from its spec for an experiment's plant (one builder for every experiment type).

use crate::error::{Error, Result, positive};
use crate::error::{InputError, LawError};
use crate::learning::basic::{ModelInverseLaw, NoLearning};
use crate::learning::basic::{NaiveLaw, WithInitialFeedforward};
use crate::learning::harmonic::{HarmonicInverseLaw, HarmonicNewtonLaw};
use crate::learning::interface::LearningLaw;
use crate::learning::laws::PaperLaw;
use crate::learning::map::HarmonicMap;
use crate::learning::standard::{GradientLaw, ModelFreeLaw, NormOptimalLaw};
use crate::learning::standard::{QFilteredLaw, QFilteredSettings};
use nalgebra::DMatrix;

use super::{InitialFeedforward, LawSpec, LearningGain, NominalMapKind};

/// What building a law needs from an experiment, whatever the plant.
pub(crate) struct LawInputs<'a> {
    /// Samples per period N.
    pub samples: usize,
    /// v_d of the nominal model (computed only when the law or the start needs it).
    pub model_inverse: &'a dyn Fn() -> Result<Vec<f64>>,
    /// The nominal learning map phi -> psi of a kind, covering harmonics `0 ..= max_harmonic`.
    pub nominal_map: &'a dyn Fn(NominalMapKind, usize) -> Result<HarmonicMap>,
    /// The nominal closed loop v -> e_y (no inversion) of a kind.
    pub nominal_plant: &'a dyn Fn(NominalMapKind) -> Result<HarmonicMap>,
    /// Sample period h \[s\].
    pub step_s: f64,
    /// b0 of the nominal map b0 / (s + rho) (for `learning_rate`: k_l = kappa / b0).
    pub b0: &'a dyn Fn() -> Result<f64>,
}

/// Builds the law `spec` started from `initial` (shared by every experiment type).
pub(crate) fn build_law(
    spec: &LawSpec,
    initial: InitialFeedforward,
    inputs: &LawInputs<'_>,
) -> Result<Box<dyn LearningLaw + Send>> {
    spec.validate()?;
    if let Some(k) = spec.max_harmonic()
        && k.saturating_mul(2) >= inputs.samples
    {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "max_harmonic",
            value: k as f64,
            requirement: "must be below N/2, the Nyquist harmonic of the samples per period T/h",
        }));
    }
    let (n, h) = (inputs.samples, inputs.step_s);
    let needs_inverse = matches!(spec, LawSpec::ModelInverse) || initial == InitialFeedforward::ModelInverse;
    let inverse = if needs_inverse { Some((inputs.model_inverse)()?) } else { None };
    let given = given_samples(&initial, n, 1)?;
    let law: Box<dyn LearningLaw + Send> = match *spec {
        LawSpec::None => Box::new(NoLearning),
        LawSpec::Naive { gain } => Box::new(NaiveLaw::new(gain.single_input((inputs.b0)()?)?)?),
        LawSpec::Paper { gain } => Box::new(PaperLaw::new(gain.single_input((inputs.b0)()?)?)?),
        LawSpec::ModelInverse => {
            let v_d = match inverse {
                Some(v) => v,
                None => (inputs.model_inverse)()?,
            };
            let law = Box::new(ModelInverseLaw::new(v_d)?);
            return Ok(match given {
                Some(v0) => Box::new(WithInitialFeedforward::new(law, v0)?),
                None => law,
            });
        }
        LawSpec::HarmonicInverse { settings, nominal_map } => {
            Box::new(HarmonicInverseLaw::with_map(settings, (inputs.nominal_map)(nominal_map, settings.max_harmonic)?)?)
        }
        LawSpec::HarmonicNewton { settings, nominal_map } => {
            Box::new(HarmonicNewtonLaw::with_map(settings, (inputs.nominal_map)(nominal_map, settings.max_harmonic)?)?)
        }
        LawSpec::NormOptimal { settings, nominal_map } => {
            let g = (inputs.nominal_plant)(nominal_map)?.scalar_harmonics(n, h, settings.max_harmonic)?;
            Box::new(NormOptimalLaw::new(settings, g)?)
        }
        LawSpec::Gradient { settings, nominal_map } => {
            let g = (inputs.nominal_plant)(nominal_map)?.scalar_harmonics(n, h, settings.max_harmonic)?;
            Box::new(GradientLaw::new(settings, g)?)
        }
        LawSpec::QFiltered { settings, nominal_map } => {
            let (gamma, cutoff_hz) = q_filter_defaults(&settings, nominal_map, inputs, n as f64 * h)?;
            Box::new(QFilteredLaw::new(gamma, settings.order, cutoff_hz)?)
        }
        LawSpec::ModelFree { settings } => Box::new(ModelFreeLaw::new(settings)?),
    };
    Ok(match given.or(inverse) {
        Some(v0) => Box::new(WithInitialFeedforward::new(law, v0)?),
        None => law,
    })
}

/// The samples of an [`InitialFeedforward::Samples`] start, checked to be one period of `samples` samples of
/// `inputs` values each; None for the other starts.
///
/// # Errors
/// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) (`initial feedforward`) for another length.
pub(crate) fn given_samples(initial: &InitialFeedforward, samples: usize, inputs: usize) -> Result<Option<Vec<f64>>> {
    let InitialFeedforward::Samples(v) = initial else { return Ok(None) };
    let expected = samples.saturating_mul(inputs);
    if v.len() != expected {
        return Err(Error::Input(InputError::LengthMismatch { what: "initial feedforward", expected, got: v.len() }));
    }
    Ok(Some(v.to_vec()))
}

/// Builds the law `spec` for a square plant with m = `decoupling.nrows()` inputs and tracked outputs, whose
/// nominal learning map is `H(s) = (sI + rho)^-1 D` (m x m, D the decoupling matrix, rho [1/s]):
///
/// - `none`; `paper` and `naive` with `learning_rate` kappa: `G = kappa D^-1` ([`PaperLaw::square`]); with
///   `learning_gain` k_l only for m = 1 (`G = k_l`);
/// - `harmonic-inverse`, `harmonic-newton` on `nominal_map = "continuous"`
///   ([`HarmonicMap::continuous`] from D and rho) or `"sampled"`: `sampled` must then be the m x m map
///   (e.g. [`HarmonicMap::tabulate`] of [`crate::linear::SampledMap::at_harmonic_matrix`]) covering
///   `max_harmonic`.
///
/// `initial` is v^0 (N m values, sample-major), `None` for v^0 = 0. `model-inverse` needs the model's v_d
/// ([`ModelInverseLaw::new`]); the other laws need single-input maps: for m > 1 they are refused, for m = 1
/// they are built by the experiments.
///
/// # Errors
/// As [`LawSpec::validate`]; [`Error::SingleChannelLaw`](crate::LawError::SingleChannelLaw) for another law and m > 1; [`Error::InvalidParameter`](crate::InputError::InvalidParameter)
/// (`learning_gain`) for k_l with m > 1, (`nominal_map`) for `"sampled"` without a table of m x m maps,
/// (`rho`) for rho not finite and > 0, (`law`) for `model-inverse` or another law with m = 1; as [`PaperLaw::square`] for D.
///
/// # Example
/// ```
/// use nmp_ilc::{LawSpec, LearningGain, build_square_law};
/// let d = nalgebra::DMatrix::from_row_slice(2, 2, &[0.0, 0.1, 1.0, 0.0]);
/// let law = build_square_law(&LawSpec::Paper { gain: LearningGain::Rate(-5.0) }, None, &d, 10.0, None)?;
/// assert_eq!(law.name(), "paper");
/// let refused = build_square_law(&LawSpec::from_name("gradient").unwrap(), None, &d, 10.0, None);
/// assert!(refused.err().unwrap().to_string().contains("single-input"));
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
pub fn build_square_law(
    spec: &LawSpec,
    initial: Option<Vec<f64>>,
    decoupling: &DMatrix<f64>,
    rho: f64,
    sampled: Option<HarmonicMap>,
) -> Result<Box<dyn LearningLaw + Send>> {
    spec.validate()?;
    positive("rho", rho)?;
    crate::learning::laws::decoupling_inverse(decoupling)?;
    let m = decoupling.nrows();
    let gain_law = |gain: LearningGain| -> Result<crate::learning::laws::GainMatrix> {
        match gain {
            LearningGain::Rate(kappa) => crate::learning::laws::GainMatrix::square(kappa, decoupling),
            LearningGain::Gain(k) if m == 1 => Ok(crate::learning::laws::GainMatrix::scalar(k)),
            LearningGain::Gain(k) => Err(Error::Input(InputError::InvalidParameter {
                name: "learning_gain",
                value: k,
                requirement: "is for single-input plants: give learning_rate (kappa [1/s]) for m > 1",
            })),
        }
    };
    let map = |kind: NominalMapKind| -> Result<HarmonicMap> {
        match kind {
            NominalMapKind::Continuous => HarmonicMap::continuous(decoupling.clone(), rho),
            NominalMapKind::Sampled => match &sampled {
                Some(map) if map.channels() == m => Ok(map.clone()),
                _ => Err(Error::Input(InputError::InvalidParameter {
                    name: "nominal_map",
                    value: m as f64,
                    requirement: "\"sampled\" needs the m x m sampled map (HarmonicMap::tabulate)",
                })),
            },
        }
    };
    let law: Box<dyn LearningLaw + Send> = match *spec {
        LawSpec::None => Box::new(NoLearning),
        LawSpec::Paper { gain } => Box::new(PaperLaw::from_gain(gain_law(gain)?)),
        LawSpec::Naive { gain } => Box::new(NaiveLaw::from_gain(gain_law(gain)?)),
        LawSpec::HarmonicInverse { settings, nominal_map } => {
            Box::new(HarmonicInverseLaw::with_map(settings, map(nominal_map)?)?)
        }
        LawSpec::HarmonicNewton { settings, nominal_map } => {
            Box::new(HarmonicNewtonLaw::with_map(settings, map(nominal_map)?)?)
        }
        LawSpec::ModelInverse => {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "law",
                value: f64::NAN,
                requirement: "\"model-inverse\" applies the nominal model's v_d, not a map of D: build it with \
                              ModelInverseLaw::new (GeneralExperiment::build_law does)",
            }));
        }
        _ if m > 1 => return Err(Error::Law(LawError::SingleChannelLaw { law: spec.name(), channels: m })),
        _ => {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "law",
                value: f64::NAN,
                requirement: "is built from its single-input maps by the experiment (build_law), not from D",
            }));
        }
    };
    Ok(match initial {
        Some(v0) => Box::new(WithInitialFeedforward::new(law, v0)?),
        None => law,
    })
}

/// `q-filtered`'s gamma and cutoff, the defaults from the nominal G: `gamma = 1 / G(0)`, the cutoff at the
/// first sign change of `Re(G / G(0))` (the Nyquist frequency if there is none).
pub(crate) fn q_filter_defaults(
    settings: &QFilteredSettings,
    kind: NominalMapKind,
    inputs: &LawInputs<'_>,
    period_s: f64,
) -> Result<(f64, f64)> {
    if let (Some(g), Some(f)) = (settings.gamma, settings.cutoff_hz) {
        return Ok((g, f));
    }
    let map = (inputs.nominal_plant)(kind)?;
    let g0 = map.scalar_at(0.0)?;
    let gamma = match settings.gamma {
        Some(g) => g,
        None => {
            let g = 1.0 / g0.re;
            if !(g.is_finite() && g != 0.0) {
                return Err(Error::Law(LawError::DegenerateNominalMap {
                    law: "q-filtered",
                    key: "gamma",
                    frequency_hz: 0.0,
                    value: g0.norm(),
                }));
            }
            g
        }
    };
    let nyquist = 0.5 / inputs.step_s;
    let cutoff = match settings.cutoff_hz {
        Some(f) => f,
        None => map.first_sign_change_hz(period_s, nyquist)?.unwrap_or(nyquist),
    };
    Ok((gamma, cutoff))
}
