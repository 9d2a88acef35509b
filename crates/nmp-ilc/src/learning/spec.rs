//! The learning laws as plain data (what a config names), validated when a law is built from them.

use super::{HarmonicInverseLaw, HarmonicNewtonLaw, LearningLaw, ModelInverseLaw, NoLearning, NominalMap};
use super::{HarmonicInverseSettings, HarmonicNewtonSettings, NaiveLaw, PaperLaw, WithInitialFeedforward};
use crate::error::{Error, Result};

/// Which nominal learning map a harmonic law inverts (config key `nominal_map`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum NominalMapKind {
    /// `"continuous"` (default): `H(j w) = b0 / (j w + rho)` (23).
    #[default]
    Continuous,
    /// `"sampled"`: the exact map of the linearized nominal loop under the zero-order hold and the loop's
    /// inversion ([`crate::SampledLearningMap`]).
    Sampled,
}

impl NominalMapKind {
    /// All kinds.
    pub const ALL: [Self; 2] = [Self::Continuous, Self::Sampled];
    /// All config names.
    pub const ALL_NAMES: [&'static str; 2] = ["continuous", "sampled"];

    /// The config name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Continuous => "continuous",
            Self::Sampled => "sampled",
        }
    }

    /// Parses a config name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Where the feedforward starts (config key `initial_feedforward`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum InitialFeedforward {
    /// `"zero"` (default): v^0 = 0, Algorithm 1 (S1).
    #[default]
    Zero,
    /// `"model-inverse"`: v^0 = v_d of the nominal model's exact periodic inverse (18).
    ModelInverse,
}

impl InitialFeedforward {
    /// All choices.
    pub const ALL: [Self; 2] = [Self::Zero, Self::ModelInverse];
    /// All config names.
    pub const ALL_NAMES: [&'static str; 2] = ["zero", "model-inverse"];

    /// The config name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Zero => "zero",
            Self::ModelInverse => "model-inverse",
        }
    }

    /// Parses a config name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// A learning law and its parameters, unchecked (config: `[controller] law = "<name>"` plus the law's keys,
/// see [`LawSpec::keys`]); the law is validated when built
/// ([`crate::CartPoleExperiment::build_law`], [`LawSpec::validate`]).
///
/// | `law` | keys (default) |
/// |---|---|
/// | `none` | |
/// | `naive` | `learning_gain` (-8) |
/// | `paper` | `learning_gain` (-8) |
/// | `model-inverse` | |
/// | `harmonic-inverse` | `gamma` (1), `max_harmonic` (200), `nominal_map` ("continuous") |
/// | `harmonic-newton` | `gamma` (1), `max_harmonic` (200), `regularization` (1e-3), `forgetting` (0.2), `max_step_ratio` (3), `backtracking` (0.5), `nominal_map` ("continuous") |
///
/// Any law also takes `initial_feedforward` (`"zero"` or `"model-inverse"`), passed separately as
/// [`InitialFeedforward`].
///
/// # Example
/// ```
/// use nmp_ilc::LawSpec;
/// let spec = LawSpec::from_name("harmonic-newton").unwrap();
/// assert_eq!(spec.name(), "harmonic-newton");
/// assert!(spec.keys().contains(&"forgetting"));
/// assert!(LawSpec::ALL_NAMES.iter().all(|n| LawSpec::from_name(n).is_some_and(|s| s.validate().is_ok())));
/// assert!(LawSpec::Paper { learning_gain: 0.0 }.validate().unwrap_err().to_string().contains("learning_gain"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum LawSpec {
    /// `none`: [`crate::NoLearning`].
    None,
    /// `naive`: [`crate::NaiveLaw`], `v += k_l e_y`.
    Naive {
        /// `learning_gain`: k_l.
        learning_gain: f64,
    },
    /// `paper`: [`crate::PaperLaw`], (24) `v += k_l psi`.
    Paper {
        /// `learning_gain`: k_l (< 0 to converge).
        learning_gain: f64,
    },
    /// `model-inverse`: [`crate::ModelInverseLaw`], v = v_d of the nominal model (18).
    ModelInverse,
    /// `harmonic-inverse`: [`crate::HarmonicInverseLaw`].
    HarmonicInverse {
        /// `gamma`, `max_harmonic`.
        settings: HarmonicInverseSettings,
        /// `nominal_map`.
        nominal_map: NominalMapKind,
    },
    /// `harmonic-newton`: [`crate::HarmonicNewtonLaw`].
    HarmonicNewton {
        /// `gamma`, `max_harmonic`, `regularization`, `forgetting`, `max_step_ratio`, `backtracking`.
        settings: HarmonicNewtonSettings,
        /// `nominal_map`.
        nominal_map: NominalMapKind,
    },
}

impl Default for LawSpec {
    /// `paper` with k_l = -8.
    fn default() -> Self {
        Self::Paper { learning_gain: PaperLaw::DEFAULT_GAIN }
    }
}

impl LawSpec {
    /// The config names of all laws, in the order of the comparison.
    pub const ALL_NAMES: [&'static str; 6] =
        ["none", "naive", "paper", "model-inverse", "harmonic-inverse", "harmonic-newton"];

    /// The law's config name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Naive { .. } => "naive",
            Self::Paper { .. } => "paper",
            Self::ModelInverse => "model-inverse",
            Self::HarmonicInverse { .. } => "harmonic-inverse",
            Self::HarmonicNewton { .. } => "harmonic-newton",
        }
    }

    /// The law of that config name with its default parameters.
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "none" => Self::None,
            "naive" => Self::Naive { learning_gain: NaiveLaw::DEFAULT_GAIN },
            "paper" => Self::Paper { learning_gain: PaperLaw::DEFAULT_GAIN },
            "model-inverse" => Self::ModelInverse,
            "harmonic-inverse" => Self::HarmonicInverse {
                settings: HarmonicInverseSettings::default(),
                nominal_map: NominalMapKind::default(),
            },
            "harmonic-newton" => Self::HarmonicNewton {
                settings: HarmonicNewtonSettings::default(),
                nominal_map: NominalMapKind::default(),
            },
            _ => return None,
        })
    }

    /// The config keys this law takes (besides `law` and `initial_feedforward`).
    pub fn keys(&self) -> &'static [&'static str] {
        Self::keys_of(self.name()).unwrap_or(&[])
    }

    /// The config keys of the law named `name`, `None` for an unknown law.
    pub fn keys_of(name: &str) -> Option<&'static [&'static str]> {
        Some(match name {
            "none" | "model-inverse" => &[],
            "naive" | "paper" => &["learning_gain"],
            "harmonic-inverse" => &["gamma", "max_harmonic", "nominal_map"],
            "harmonic-newton" => &[
                "gamma",
                "max_harmonic",
                "regularization",
                "forgetting",
                "max_step_ratio",
                "backtracking",
                "nominal_map",
            ],
            _ => return None,
        })
    }

    /// Checks the parameters (what can be checked without the loop: `max_harmonic` below N/2 is checked
    /// when the law is initialized).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] naming the config key of the first bad parameter.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Self::None | Self::ModelInverse => Ok(()),
            Self::Naive { learning_gain } => NaiveLaw::new(learning_gain).map(|_| ()),
            Self::Paper { learning_gain } => PaperLaw::new(learning_gain).map(|_| ()),
            Self::HarmonicInverse { settings, .. } => HarmonicInverseLaw::new(settings).map(|_| ()),
            Self::HarmonicNewton { settings, .. } => HarmonicNewtonLaw::new(settings).map(|_| ()),
        }
    }
}

/// What building a law needs from an experiment, whatever the plant.
pub(crate) struct LawInputs<'a> {
    /// Samples per period N.
    pub samples: usize,
    /// v_d of the nominal model (computed only when the law or the start needs it).
    pub model_inverse: &'a dyn Fn() -> Result<Vec<f64>>,
    /// The nominal map of a kind, covering harmonics `0 ..= max_harmonic`.
    pub nominal_map: &'a dyn Fn(NominalMapKind, usize) -> Result<NominalMap>,
}

/// Builds the law `spec` started from `initial` (shared by every experiment type).
pub(crate) fn build_law(
    spec: &LawSpec,
    initial: InitialFeedforward,
    inputs: &LawInputs<'_>,
) -> Result<Box<dyn LearningLaw + Send>> {
    spec.validate()?;
    let max_harmonic = match spec {
        LawSpec::HarmonicInverse { settings, .. } => Some(settings.max_harmonic),
        LawSpec::HarmonicNewton { settings, .. } => Some(settings.max_harmonic),
        _ => None,
    };
    if let Some(k) = max_harmonic
        && 2 * k >= inputs.samples
    {
        return Err(Error::InvalidParameter {
            name: "max_harmonic",
            value: k as f64,
            requirement: "must be below N/2, the Nyquist harmonic of the samples per period T/h",
        });
    }
    let needs_inverse = matches!(spec, LawSpec::ModelInverse) || initial == InitialFeedforward::ModelInverse;
    let inverse = if needs_inverse { Some((inputs.model_inverse)()?) } else { None };
    let law: Box<dyn LearningLaw + Send> = match *spec {
        LawSpec::None => Box::new(NoLearning),
        LawSpec::Naive { learning_gain } => Box::new(NaiveLaw::new(learning_gain)?),
        LawSpec::Paper { learning_gain } => Box::new(PaperLaw::new(learning_gain)?),
        LawSpec::ModelInverse => {
            let v_d = match inverse {
                Some(v) => v,
                None => (inputs.model_inverse)()?,
            };
            return Ok(Box::new(ModelInverseLaw::new(v_d)?));
        }
        LawSpec::HarmonicInverse { settings, nominal_map } => {
            Box::new(HarmonicInverseLaw::with_map(settings, (inputs.nominal_map)(nominal_map, settings.max_harmonic)?)?)
        }
        LawSpec::HarmonicNewton { settings, nominal_map } => {
            Box::new(HarmonicNewtonLaw::with_map(settings, (inputs.nominal_map)(nominal_map, settings.max_harmonic)?)?)
        }
    };
    Ok(match inverse {
        Some(v0) => Box::new(WithInitialFeedforward::new(law, v0)?),
        None => law,
    })
}
