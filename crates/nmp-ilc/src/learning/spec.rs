//! The learning laws as plain data (what a config names), validated when a law is built from them.

use super::standard::check_order;
use super::{GradientLaw, GradientSettings, ModelFreeLaw, ModelFreeSettings, NominalPlantMap, NormOptimalLaw};
use super::{HarmonicInverseLaw, HarmonicNewtonLaw, LearningLaw, ModelInverseLaw, NoLearning, NominalMap};
use super::{HarmonicInverseSettings, HarmonicNewtonSettings, NaiveLaw, PaperLaw, WithInitialFeedforward};
use super::{NormOptimalSettings, QFilteredLaw, QFilteredSettings};
use crate::error::{Error, Result, positive};
use nalgebra::DMatrix;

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
/// | `naive` | `learning_gain` (-8) or `learning_rate` (kappa, 1/s) |
/// | `paper` | `learning_gain` (-8) or `learning_rate` (kappa, 1/s) |
/// | `model-inverse` | |
/// | `harmonic-inverse` | `gamma` (1), `max_harmonic` (200), `nominal_map` ("continuous") |
/// | `harmonic-newton` | `gamma` (1), `max_harmonic` (200), `regularization` (1e-3), `forgetting` (0.2), `max_step_ratio` (3), `backtracking` (0.5), `nominal_map` ("continuous") |
/// | `norm-optimal` | `weight` (1e-3), `max_harmonic` (200), `nominal_map` ("continuous") |
/// | `gradient` | `gamma` (1 / max \|G\|^2), `max_harmonic` (200), `nominal_map` ("continuous") |
/// | `q-filtered` | `gamma` (1 / G(0)), `order` (4), `cutoff_hz` (sign change of Re(G / G(0))), `nominal_map` ("continuous") |
/// | `model-free` | `gamma` (measured line search), `perturbation_scale` (0.1) |
///
/// `gamma` means a different thing in each law: a step in (0, 1] on a map's inverse (`harmonic-*`), a
/// gradient step in (unit of v / unit of e_y)^2 (`gradient`, `model-free`), a P-type gain in unit of v /
/// unit of e_y (`q-filtered`). The one description per law with the keys' units, defaults, ranges and
/// docs is [`LawSpec::DESCRIPTIONS`]; the config parsing, validation and the commented TOML come from it.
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
/// use nmp_ilc::LearningGain;
/// assert!(LawSpec::Paper { gain: LearningGain::Gain(0.0) }.validate().unwrap_err().to_string().contains("learning_gain"));
/// assert!(LawSpec::Paper { gain: LearningGain::Rate(f64::NAN) }.validate().unwrap_err().to_string().contains("learning_rate"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum LawSpec {
    /// `none`: [`crate::NoLearning`].
    None,
    /// `naive`: [`crate::NaiveLaw`], `v += k_l e_y` (or `v += kappa D^-1 e_y`).
    Naive {
        /// `learning_gain` (k_l) or `learning_rate` (kappa [1/s]).
        gain: LearningGain,
    },
    /// `paper`: [`crate::PaperLaw`], (24) `v += k_l psi` (or `v += kappa D^-1 psi` for any m).
    Paper {
        /// `learning_gain` (k_l, < 0 to converge) or `learning_rate` (kappa [1/s], in (-2 rho, 0) to converge).
        gain: LearningGain,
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
    /// `norm-optimal`: [`crate::NormOptimalLaw`] (L1).
    NormOptimal {
        /// `weight`, `max_harmonic`.
        settings: NormOptimalSettings,
        /// `nominal_map`: which G.
        nominal_map: NominalMapKind,
    },
    /// `gradient`: [`crate::GradientLaw`] (L2).
    Gradient {
        /// `gamma`, `max_harmonic`.
        settings: GradientSettings,
        /// `nominal_map`: which G.
        nominal_map: NominalMapKind,
    },
    /// `q-filtered`: [`crate::QFilteredLaw`] (L3).
    QFiltered {
        /// `gamma`, `order`, `cutoff_hz`.
        settings: QFilteredSettings,
        /// `nominal_map`: the G the defaults come from.
        nominal_map: NominalMapKind,
    },
    /// `model-free`: [`crate::ModelFreeLaw`] (L4).
    ModelFree {
        /// `gamma`, `perturbation_scale`.
        settings: ModelFreeSettings,
    },
}

/// The gain of the `paper` and `naive` laws, as given in a config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearningGain {
    /// `learning_gain`: k_l (unit of v / unit of psi), single-input plants only.
    Gain(f64),
    /// `learning_rate`: kappa \[1/s\], the law `G = kappa D^-1` for any m (m = 1: `k_l = kappa / b0`).
    Rate(f64),
}

impl LearningGain {
    /// The paper's k_l = -8.
    pub const DEFAULT: Self = Self::Gain(PaperLaw::DEFAULT_GAIN);

    /// k_l for a single-input plant with decoupling gain `b0` (`Rate(kappa)`: `kappa / b0`).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`learning_rate`) for a non-finite or zero kappa, or a k_l that is not
    /// finite and non-zero (b0 zero or not finite).
    pub fn single_input(&self, b0: f64) -> Result<f64> {
        match *self {
            Self::Gain(k) => Ok(k),
            Self::Rate(kappa) => {
                let kappa = super::laws::checked_rate(kappa)?;
                let k = kappa / b0;
                if k.is_finite() && k != 0.0 {
                    Ok(k)
                } else {
                    Err(Error::InvalidParameter {
                        name: "learning_rate",
                        value: kappa,
                        requirement: "gives no finite, non-zero k_l = kappa / b0 for this plant",
                    })
                }
            }
        }
    }

    /// Checks the value (finite, non-zero), naming its key.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`learning_gain` or `learning_rate`).
    pub fn validate(&self) -> Result<()> {
        match *self {
            Self::Gain(k) => super::laws::checked_gain(k, "must be non-zero (negative to converge)").map(|_| ()),
            Self::Rate(kappa) => super::laws::checked_rate(kappa).map(|_| ()),
        }
    }
}

/// What a law key's value is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyKind {
    /// A real number.
    Real,
    /// A whole number >= 1.
    Count,
    /// One of the names.
    Choice(&'static [&'static str]),
}

/// A law key's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KeyValue {
    /// For [`KeyKind::Real`].
    Real(f64),
    /// For [`KeyKind::Count`].
    Count(usize),
    /// For [`KeyKind::Choice`].
    Choice(&'static str),
}

/// One config key of a law: the description the config parsing, validation and the commented TOML use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawKey {
    /// The config key (`gamma`).
    pub name: &'static str,
    /// What its value is.
    pub kind: KeyKind,
    /// Its unit (`""` for a pure number).
    pub unit: &'static str,
    /// Its default, as text (a number or how it is computed).
    pub default: &'static str,
    /// The accepted range, as text (checked by [`LawSpec::validate`] and when the law is built).
    pub range: &'static str,
    /// What it does, for this law.
    pub doc: &'static str,
}

/// One law: its config name, update, convergence condition and keys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawDescription {
    /// The config name.
    pub name: &'static str,
    /// The update, with its equation number.
    pub update: &'static str,
    /// When it converges (linear theory).
    pub convergence: &'static str,
    /// Its keys (besides `law` and `initial_feedforward`).
    pub keys: &'static [LawKey],
}

const NOMINAL_MAP_NAMES: &[&str] = &["continuous", "sampled"];

const fn key(
    name: &'static str,
    kind: KeyKind,
    unit: &'static str,
    default: &'static str,
    range: &'static str,
    doc: &'static str,
) -> LawKey {
    LawKey { name, kind, unit, default, range, doc }
}

const MAX_HARMONIC: LawKey = key(
    "max_harmonic",
    KeyKind::Count,
    "",
    "200 (or N/2 - 1 if lower)",
    ">= 1, < N/2",
    "highest harmonic of T learned (a Q-filter: the harmonics above keep their error)",
);
const NOMINAL_MAP_H: LawKey = key(
    "nominal_map",
    KeyKind::Choice(NOMINAL_MAP_NAMES),
    "",
    "\"continuous\"",
    "\"continuous\" | \"sampled\"",
    "the nominal v -> psi map: \"continuous\" b0/(s + rho) (23) or \"sampled\" (exact for the zero-order hold)",
);
const NOMINAL_MAP_G: LawKey = key(
    "nominal_map",
    KeyKind::Choice(NOMINAL_MAP_NAMES),
    "",
    "\"continuous\"",
    "\"continuous\" | \"sampled\"",
    "the nominal v -> e_y map G: \"continuous\" b0/(s + rho) A(s) or \"sampled\" C_y (zI - Phi)^-1 Gamma",
);
const LEARNING_GAIN: LawKey = key(
    "learning_gain",
    KeyKind::Real,
    "unit of v / unit of psi",
    "-8",
    "finite, non-zero",
    "k_l (single-input plants; give learning_gain or learning_rate, not both)",
);
const LEARNING_RATE: LawKey = key(
    "learning_rate",
    KeyKind::Real,
    "1/s",
    "unset (learning_gain is used)",
    "finite, in (-2 rho, 0) to converge",
    "kappa: the gain kappa D^-1 (any m; m = 1: k_l = kappa / b0)",
);
const HARMONIC_GAMMA: LawKey =
    key("gamma", KeyKind::Real, "", "1", "(0, 1]", "step on the map's inverse; 1: a full (dead-beat) step");

impl LawSpec {
    /// One description per law, in the order of the comparison: the config names, updates, convergence
    /// conditions and keys with units, defaults and ranges.
    pub const DESCRIPTIONS: [LawDescription; 10] = [
        LawDescription {
            name: "none",
            update: "v = 0 (state feedback alone)",
            convergence: "nothing is learned",
            keys: &[],
        },
        LawDescription {
            name: "naive",
            update: "v += k_l e_y (classical ILC, no inversion)",
            convergence: "|1 + k_l G(jw)| < 1 at every harmonic; fails on an NMP plant whatever k_l",
            keys: &[LEARNING_GAIN, LEARNING_RATE],
        },
        LawDescription {
            name: "paper",
            update: "v += k_l psi (24)",
            convergence: "|1 + kappa/(jw + rho)| < 1 (23), kappa = k_l b0: -2 rho < kappa < 0; the rate tends to 1 as w grows",
            keys: &[LEARNING_GAIN, LEARNING_RATE],
        },
        LawDescription {
            name: "model-inverse",
            update: "v = v_d of the nominal model (18), no learning",
            convergence: "exact only on the nominal plant",
            keys: &[],
        },
        LawDescription {
            name: "harmonic-inverse",
            update: "V_m -= gamma Psi_m / H(jw_m), m <= max_harmonic",
            convergence: "|1 - gamma H_true/H| < 1 per harmonic; dead-beat on the nominal loop",
            keys: &[HARMONIC_GAMMA, MAX_HARMONIC, NOMINAL_MAP_H],
        },
        LawDescription {
            name: "harmonic-newton",
            update: "V_m -= gamma Psi_m / H_hat_m, H_hat estimated from the iterations",
            convergence: "|1 - gamma H_true/H_hat| < 1 per harmonic: the estimate's error",
            keys: &[
                HARMONIC_GAMMA,
                MAX_HARMONIC,
                key(
                    "regularization",
                    KeyKind::Real,
                    "",
                    "1e-3",
                    "finite, > 0",
                    "ridge weight toward the nominal map, relative to the excitation",
                ),
                key("forgetting", KeyKind::Real, "", "0.2", "(0, 1]", "weight of older iterations in the estimate"),
                key(
                    "max_step_ratio",
                    KeyKind::Real,
                    "",
                    "3",
                    "finite, >= 1",
                    "no harmonic steps more than this times its nominal step",
                ),
                key("backtracking", KeyKind::Real, "", "0.5", "(0, 1]", "step shrink factor after a rejected step"),
                NOMINAL_MAP_H,
            ],
        },
        LawDescription {
            name: "norm-optimal",
            update: "V_m -= conj(G_m) E_m / (|G_m|^2 + w) (L1), m <= max_harmonic",
            convergence: "per harmonic by w/(|G|^2 + w) on the nominal plant; |1 - r |G|^2/(|G|^2 + w)| < 1, r = G_true/G",
            keys: &[
                key(
                    "weight",
                    KeyKind::Real,
                    "",
                    "1e-3",
                    "finite, > 0",
                    "w of ||E||^2 + w ||dV||^2, relative to max |G|^2",
                ),
                MAX_HARMONIC,
                NOMINAL_MAP_G,
            ],
        },
        LawDescription {
            name: "gradient",
            update: "V_m -= gamma conj(G_m) E_m (L2), m <= max_harmonic",
            convergence: "per harmonic by |1 - gamma |G|^2|: contracts for 0 < gamma < 2/max |G|^2",
            keys: &[
                key(
                    "gamma",
                    KeyKind::Real,
                    "(unit of v / unit of e_y)^2",
                    "1 / max |G|^2",
                    "finite, > 0 (contracts below 2 / max |G|^2)",
                    "steepest-descent step on ||E||^2",
                ),
                MAX_HARMONIC,
                NOMINAL_MAP_G,
            ],
        },
        LawDescription {
            name: "q-filtered",
            update: "V_m = Q_m (V_m - gamma E_m) (L3), Q = |Butterworth(order, cutoff_hz)|^2",
            convergence: "per harmonic by |Q (1 - gamma G)| < 1; leaves a floor where Q < 1",
            keys: &[
                key(
                    "gamma",
                    KeyKind::Real,
                    "unit of v / unit of e_y",
                    "1 / G(0)",
                    "finite, non-zero",
                    "P-type gain on e_y",
                ),
                key(
                    "order",
                    KeyKind::Count,
                    "",
                    "4",
                    "1 ..= 16",
                    "order of the Butterworth low-pass Q is the square of",
                ),
                key(
                    "cutoff_hz",
                    KeyKind::Real,
                    "Hz",
                    "first sign change of Re(G / G(0))",
                    "finite, > 0",
                    "cutoff of the Butterworth low-pass",
                ),
                NOMINAL_MAP_G,
            ],
        },
        LawDescription {
            name: "model-free",
            update: "v -= gamma R (e(v + alpha R e) - e) / alpha (L4): G^T e measured by an adjoint probe",
            convergence: "per harmonic by |1 - gamma |G_true|^2|, no model; 2 (n_k + 1) periods per iteration",
            keys: &[
                key(
                    "gamma",
                    KeyKind::Real,
                    "(unit of v / unit of e_y)^2",
                    "measured line search after iteration 0",
                    "finite, > 0",
                    "gradient step on the measured G^T e",
                ),
                key(
                    "perturbation_scale",
                    KeyKind::Real,
                    "",
                    "0.1",
                    "finite, > 0",
                    "the probe's RMS relative to the largest RMS of v, u and e_y",
                ),
            ],
        },
    ];
}

impl Default for LawSpec {
    /// `paper` with k_l = -8.
    fn default() -> Self {
        Self::Paper { gain: LearningGain::DEFAULT }
    }
}

impl LawSpec {
    /// The config names of all laws, in the order of the comparison (from [`LawSpec::DESCRIPTIONS`]).
    pub const ALL_NAMES: [&'static str; 10] = {
        let mut names = [""; 10];
        let mut i = 0;
        while i < names.len() {
            names[i] = Self::DESCRIPTIONS[i].name;
            i += 1;
        }
        names
    };

    /// The description of the law named `name`.
    pub fn describe(name: &str) -> Option<&'static LawDescription> {
        Self::DESCRIPTIONS.iter().find(|d| d.name == name)
    }

    /// This law's description.
    pub fn description(&self) -> &'static LawDescription {
        // Every variant's name is in DESCRIPTIONS (a unit test checks it); `none` is the fallback.
        Self::describe(self.name()).unwrap_or(&Self::DESCRIPTIONS[0])
    }

    /// The law's config name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Naive { .. } => "naive",
            Self::Paper { .. } => "paper",
            Self::ModelInverse => "model-inverse",
            Self::HarmonicInverse { .. } => "harmonic-inverse",
            Self::HarmonicNewton { .. } => "harmonic-newton",
            Self::NormOptimal { .. } => "norm-optimal",
            Self::Gradient { .. } => "gradient",
            Self::QFiltered { .. } => "q-filtered",
            Self::ModelFree { .. } => "model-free",
        }
    }

    /// The law of that config name with its default parameters.
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "none" => Self::None,
            "naive" => Self::Naive { gain: LearningGain::Gain(NaiveLaw::DEFAULT_GAIN) },
            "paper" => Self::Paper { gain: LearningGain::Gain(PaperLaw::DEFAULT_GAIN) },
            "model-inverse" => Self::ModelInverse,
            "harmonic-inverse" => Self::HarmonicInverse {
                settings: HarmonicInverseSettings::default(),
                nominal_map: NominalMapKind::default(),
            },
            "harmonic-newton" => Self::HarmonicNewton {
                settings: HarmonicNewtonSettings::default(),
                nominal_map: NominalMapKind::default(),
            },
            "norm-optimal" => {
                Self::NormOptimal { settings: NormOptimalSettings::default(), nominal_map: NominalMapKind::default() }
            }
            "gradient" => Self::Gradient {
                settings: GradientSettings { gamma: None, max_harmonic: NormOptimalSettings::default().max_harmonic },
                nominal_map: NominalMapKind::default(),
            },
            "q-filtered" => {
                Self::QFiltered { settings: QFilteredSettings::default(), nominal_map: NominalMapKind::default() }
            }
            "model-free" => Self::ModelFree { settings: ModelFreeSettings::default() },
            _ => return None,
        })
    }

    /// The law `name` with the keys `value(key)` gives, defaults for the others (`learning_gain` too:
    /// callers that keep k_l elsewhere pass it in).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming a key whose value has the wrong kind or is out of range, or
    /// `law` for an unknown name.
    pub fn from_keys(name: &str, value: &dyn Fn(&'static str) -> Option<KeyValue>) -> Result<Self> {
        let unknown = Error::InvalidParameter { name: "law", value: f64::NAN, requirement: "unknown law name" };
        let mut spec = Self::from_name(name).ok_or(unknown)?;
        let real = |k: &'static str, d: f64| -> Result<f64> {
            match value(k) {
                None => Ok(d),
                Some(KeyValue::Real(x)) => Ok(x),
                Some(KeyValue::Count(n)) => Ok(n as f64),
                Some(KeyValue::Choice(_)) => Err(wrong_kind(k)),
            }
        };
        let real_opt = |k: &'static str, d: Option<f64>| -> Result<Option<f64>> {
            match value(k) {
                None => Ok(d),
                Some(_) => real(k, 0.0).map(Some),
            }
        };
        let count = |k: &'static str, d: usize| -> Result<usize> {
            match value(k) {
                None => Ok(d),
                Some(KeyValue::Count(n)) => Ok(n),
                Some(_) => Err(wrong_kind(k)),
            }
        };
        let map = |d: NominalMapKind| -> Result<NominalMapKind> {
            match value("nominal_map") {
                None => Ok(d),
                Some(KeyValue::Choice(c)) => NominalMapKind::from_name(c).ok_or(wrong_kind("nominal_map")),
                Some(_) => Err(wrong_kind("nominal_map")),
            }
        };
        match &mut spec {
            Self::None | Self::ModelInverse => {}
            Self::Naive { gain } | Self::Paper { gain } => {
                let default = match *gain {
                    LearningGain::Gain(k) => k,
                    LearningGain::Rate(_) => PaperLaw::DEFAULT_GAIN,
                };
                *gain = match (value("learning_gain"), value("learning_rate")) {
                    (Some(_), Some(_)) => {
                        return Err(Error::InvalidParameter {
                            name: "learning_rate",
                            value: real("learning_rate", f64::NAN)?,
                            requirement: "give learning_gain or learning_rate, not both",
                        });
                    }
                    (_, Some(_)) => LearningGain::Rate(real("learning_rate", f64::NAN)?),
                    _ => LearningGain::Gain(real("learning_gain", default)?),
                };
            }
            Self::HarmonicInverse { settings, nominal_map } => {
                settings.gamma = real("gamma", settings.gamma)?;
                settings.max_harmonic = count("max_harmonic", settings.max_harmonic)?;
                *nominal_map = map(*nominal_map)?;
            }
            Self::HarmonicNewton { settings, nominal_map } => {
                settings.gamma = real("gamma", settings.gamma)?;
                settings.max_harmonic = count("max_harmonic", settings.max_harmonic)?;
                settings.regularization = real("regularization", settings.regularization)?;
                settings.forgetting = real("forgetting", settings.forgetting)?;
                settings.max_step_ratio = real("max_step_ratio", settings.max_step_ratio)?;
                settings.backtracking = real("backtracking", settings.backtracking)?;
                *nominal_map = map(*nominal_map)?;
            }
            Self::NormOptimal { settings, nominal_map } => {
                settings.weight = real("weight", settings.weight)?;
                settings.max_harmonic = count("max_harmonic", settings.max_harmonic)?;
                *nominal_map = map(*nominal_map)?;
            }
            Self::Gradient { settings, nominal_map } => {
                settings.gamma = real_opt("gamma", settings.gamma)?;
                settings.max_harmonic = count("max_harmonic", settings.max_harmonic)?;
                *nominal_map = map(*nominal_map)?;
            }
            Self::QFiltered { settings, nominal_map } => {
                settings.gamma = real_opt("gamma", settings.gamma)?;
                settings.order = count("order", settings.order)?;
                settings.cutoff_hz = real_opt("cutoff_hz", settings.cutoff_hz)?;
                *nominal_map = map(*nominal_map)?;
            }
            Self::ModelFree { settings } => {
                settings.gamma = real_opt("gamma", settings.gamma)?;
                settings.perturbation_scale = real("perturbation_scale", settings.perturbation_scale)?;
            }
        }
        spec.validate()?;
        Ok(spec)
    }

    /// The value of each of this law's keys, in the order of its description; `None` for a default that is
    /// computed when the law is built (e.g. `gradient`'s `gamma`).
    pub fn key_values(&self) -> Vec<(&'static str, Option<KeyValue>)> {
        let r = |x: f64| Some(KeyValue::Real(x));
        let ro = |x: Option<f64>| x.map(KeyValue::Real);
        let c = |n: usize| Some(KeyValue::Count(n));
        let m = |k: NominalMapKind| Some(KeyValue::Choice(k.name()));
        match *self {
            Self::None | Self::ModelInverse => vec![],
            Self::Naive { gain } | Self::Paper { gain } => match gain {
                LearningGain::Gain(k) => vec![("learning_gain", r(k)), ("learning_rate", None)],
                LearningGain::Rate(kappa) => vec![("learning_gain", None), ("learning_rate", r(kappa))],
            },
            Self::HarmonicInverse { settings: s, nominal_map } => {
                vec![("gamma", r(s.gamma)), ("max_harmonic", c(s.max_harmonic)), ("nominal_map", m(nominal_map))]
            }
            Self::HarmonicNewton { settings: s, nominal_map } => vec![
                ("gamma", r(s.gamma)),
                ("max_harmonic", c(s.max_harmonic)),
                ("regularization", r(s.regularization)),
                ("forgetting", r(s.forgetting)),
                ("max_step_ratio", r(s.max_step_ratio)),
                ("backtracking", r(s.backtracking)),
                ("nominal_map", m(nominal_map)),
            ],
            Self::NormOptimal { settings: s, nominal_map } => {
                vec![("weight", r(s.weight)), ("max_harmonic", c(s.max_harmonic)), ("nominal_map", m(nominal_map))]
            }
            Self::Gradient { settings: s, nominal_map } => {
                vec![("gamma", ro(s.gamma)), ("max_harmonic", c(s.max_harmonic)), ("nominal_map", m(nominal_map))]
            }
            Self::QFiltered { settings: s, nominal_map } => vec![
                ("gamma", ro(s.gamma)),
                ("order", c(s.order)),
                ("cutoff_hz", ro(s.cutoff_hz)),
                ("nominal_map", m(nominal_map)),
            ],
            Self::ModelFree { settings: s } => {
                vec![("gamma", ro(s.gamma)), ("perturbation_scale", r(s.perturbation_scale))]
            }
        }
    }

    /// `max_harmonic` of a law that takes it.
    pub fn max_harmonic(&self) -> Option<usize> {
        match self {
            Self::HarmonicInverse { settings, .. } => Some(settings.max_harmonic),
            Self::HarmonicNewton { settings, .. } => Some(settings.max_harmonic),
            Self::NormOptimal { settings, .. } => Some(settings.max_harmonic),
            Self::Gradient { settings, .. } => Some(settings.max_harmonic),
            _ => None,
        }
    }

    /// The config keys this law takes (besides `law` and `initial_feedforward`).
    pub fn keys(&self) -> &'static [&'static str] {
        Self::keys_of(self.name()).unwrap_or(&[])
    }

    /// The config keys of the law named `name`, `None` for an unknown law (from [`LawSpec::DESCRIPTIONS`]).
    pub fn keys_of(name: &str) -> Option<&'static [&'static str]> {
        const fn names<const K: usize>(d: &LawDescription) -> [&'static str; K] {
            let mut out = [""; K];
            let mut i = 0;
            while i < K {
                out[i] = d.keys[i].name;
                i += 1;
            }
            out
        }
        const KEYS: [&[&str]; 10] = [
            &names::<0>(&LawSpec::DESCRIPTIONS[0]),
            &names::<2>(&LawSpec::DESCRIPTIONS[1]),
            &names::<2>(&LawSpec::DESCRIPTIONS[2]),
            &names::<0>(&LawSpec::DESCRIPTIONS[3]),
            &names::<3>(&LawSpec::DESCRIPTIONS[4]),
            &names::<7>(&LawSpec::DESCRIPTIONS[5]),
            &names::<3>(&LawSpec::DESCRIPTIONS[6]),
            &names::<3>(&LawSpec::DESCRIPTIONS[7]),
            &names::<4>(&LawSpec::DESCRIPTIONS[8]),
            &names::<2>(&LawSpec::DESCRIPTIONS[9]),
        ];
        Self::DESCRIPTIONS.iter().position(|d| d.name == name).map(|i| KEYS[i])
    }

    /// Every key any law takes, each once, in the order of first appearance.
    pub fn all_keys() -> Vec<&'static LawKey> {
        let mut out: Vec<&'static LawKey> = Vec::new();
        for d in &Self::DESCRIPTIONS {
            for k in d.keys {
                if !out.iter().any(|o| o.name == k.name) {
                    out.push(k);
                }
            }
        }
        out
    }

    /// Checks the parameters (what can be checked without the loop: `max_harmonic` below N/2 is checked
    /// when the law is initialized).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] naming the config key of the first bad parameter.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Self::None | Self::ModelInverse => Ok(()),
            Self::Naive { gain } | Self::Paper { gain } => gain.validate(),
            Self::HarmonicInverse { settings, .. } => HarmonicInverseLaw::new(settings).map(|_| ()),
            Self::HarmonicNewton { settings, .. } => HarmonicNewtonLaw::new(settings).map(|_| ()),
            Self::NormOptimal { settings, .. } => {
                positive("weight", settings.weight)?;
                at_least_one(settings.max_harmonic)
            }
            Self::Gradient { settings, .. } => {
                if let Some(g) = settings.gamma {
                    positive("gamma", g)?;
                }
                at_least_one(settings.max_harmonic)
            }
            Self::QFiltered { settings, .. } => {
                if let Some(g) = settings.gamma
                    && !(g.is_finite() && g != 0.0)
                {
                    return Err(Error::InvalidParameter {
                        name: "gamma",
                        value: g,
                        requirement: "must be finite and non-zero",
                    });
                }
                check_order(settings.order)?;
                if let Some(f) = settings.cutoff_hz {
                    positive("cutoff_hz", f)?;
                }
                Ok(())
            }
            Self::ModelFree { settings } => ModelFreeLaw::new(settings).map(|_| ()),
        }
    }
}

fn wrong_kind(key: &'static str) -> Error {
    Error::InvalidParameter { name: key, value: f64::NAN, requirement: "has the wrong kind of value for this key" }
}

fn at_least_one(max_harmonic: usize) -> Result<()> {
    if max_harmonic >= 1 {
        Ok(())
    } else {
        Err(Error::InvalidParameter { name: "max_harmonic", value: 0.0, requirement: "must be at least 1" })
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
    /// The nominal closed loop v -> e_y (no inversion) of a kind.
    pub nominal_plant: &'a dyn Fn(NominalMapKind) -> Result<NominalPlantMap>,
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
        return Err(Error::InvalidParameter {
            name: "max_harmonic",
            value: k as f64,
            requirement: "must be below N/2, the Nyquist harmonic of the samples per period T/h",
        });
    }
    let period = inputs.samples as f64 * inputs.step_s;
    let needs_inverse = matches!(spec, LawSpec::ModelInverse) || initial == InitialFeedforward::ModelInverse;
    let inverse = if needs_inverse { Some((inputs.model_inverse)()?) } else { None };
    let law: Box<dyn LearningLaw + Send> = match *spec {
        LawSpec::None => Box::new(NoLearning),
        LawSpec::Naive { gain } => Box::new(NaiveLaw::new(gain.single_input((inputs.b0)()?)?)?),
        LawSpec::Paper { gain } => Box::new(PaperLaw::new(gain.single_input((inputs.b0)()?)?)?),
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
        LawSpec::NormOptimal { settings, nominal_map } => {
            let g = (inputs.nominal_plant)(nominal_map)?.harmonics(period, settings.max_harmonic)?;
            Box::new(NormOptimalLaw::new(settings, g)?)
        }
        LawSpec::Gradient { settings, nominal_map } => {
            let g = (inputs.nominal_plant)(nominal_map)?.harmonics(period, settings.max_harmonic)?;
            Box::new(GradientLaw::new(settings, g)?)
        }
        LawSpec::QFiltered { settings, nominal_map } => {
            let (gamma, cutoff_hz) = q_filter_defaults(&settings, nominal_map, inputs, period)?;
            Box::new(QFilteredLaw::new(gamma, settings.order, cutoff_hz)?)
        }
        LawSpec::ModelFree { settings } => Box::new(ModelFreeLaw::new(settings)?),
    };
    Ok(match inverse {
        Some(v0) => Box::new(WithInitialFeedforward::new(law, v0)?),
        None => law,
    })
}

/// Builds the law `spec` for a square plant with m = `decoupling.nrows()` inputs and tracked outputs, whose
/// nominal learning map is `H(s) = (sI + rho)^-1 D` (m x m, D the decoupling matrix, rho [1/s]):
///
/// - `none`; `paper` and `naive` with `learning_rate` kappa: `G = kappa D^-1` ([`PaperLaw::square`]); with
///   `learning_gain` k_l only for m = 1 (`G = k_l`);
/// - `harmonic-inverse`, `harmonic-newton` on `nominal_map = "continuous"`
///   ([`NominalMap::ContinuousSquare`] from D and rho) or `"sampled"`: `sampled` must then be the m x m
///   table ([`NominalMap::TabulatedSquare`], e.g. [`NominalMap::tabulate_square`] of
///   [`crate::linear::SampledMap::at_harmonic_matrix`]) covering `max_harmonic`.
///
/// `initial` is v^0 (N m values, sample-major), `None` for v^0 = 0. `model-inverse` needs the model's v_d
/// ([`ModelInverseLaw::new`]); the other laws need single-input maps: for m > 1 they are refused, for m = 1
/// they are built by the experiments.
///
/// # Errors
/// As [`LawSpec::validate`]; [`Error::SingleChannelLaw`] for another law and m > 1; [`Error::InvalidParameter`]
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
    sampled: Option<NominalMap>,
) -> Result<Box<dyn LearningLaw + Send>> {
    spec.validate()?;
    positive("rho", rho)?;
    super::laws::decoupling_inverse(decoupling)?;
    let m = decoupling.nrows();
    let gain_law = |gain: LearningGain| -> Result<super::laws::GainMatrix> {
        match gain {
            LearningGain::Rate(kappa) => super::laws::GainMatrix::square(kappa, decoupling),
            LearningGain::Gain(k) if m == 1 => Ok(super::laws::GainMatrix::scalar(k)),
            LearningGain::Gain(k) => Err(Error::InvalidParameter {
                name: "learning_gain",
                value: k,
                requirement: "is for single-input plants: give learning_rate (kappa [1/s]) for m > 1",
            }),
        }
    };
    let map = |kind: NominalMapKind| -> Result<NominalMap> {
        match kind {
            NominalMapKind::Continuous => Ok(NominalMap::ContinuousSquare { decoupling: decoupling.clone(), rho }),
            NominalMapKind::Sampled => match &sampled {
                Some(map) if map.channels() == m => Ok(map.clone()),
                _ => Err(Error::InvalidParameter {
                    name: "nominal_map",
                    value: m as f64,
                    requirement: "\"sampled\" needs the table of the m x m sampled map (NominalMap::TabulatedSquare)",
                }),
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
            return Err(Error::InvalidParameter {
                name: "law",
                value: f64::NAN,
                requirement: "\"model-inverse\" applies the nominal model's v_d, not a map of D: build it with \
                              ModelInverseLaw::new (GeneralExperiment::build_law does)",
            });
        }
        _ if m > 1 => return Err(Error::SingleChannelLaw { law: spec.name(), channels: m }),
        _ => {
            return Err(Error::InvalidParameter {
                name: "law",
                value: f64::NAN,
                requirement: "is built from its single-input maps by the experiment (build_law), not from D",
            });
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
    let g0 = map.at(0.0)?;
    let gamma = match settings.gamma {
        Some(g) => g,
        None => {
            let g = 1.0 / g0.re;
            if !(g.is_finite() && g != 0.0) {
                return Err(Error::DegenerateNominalMap {
                    law: "q-filtered",
                    key: "gamma",
                    frequency_hz: 0.0,
                    value: g0.norm(),
                });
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_descriptions_are_the_one_list_of_laws_and_keys() {
        assert_eq!(LawSpec::ALL_NAMES.len(), LawSpec::DESCRIPTIONS.len());
        for d in &LawSpec::DESCRIPTIONS {
            let spec = LawSpec::from_name(d.name).expect("every described law has a spec");
            assert_eq!(spec.name(), d.name);
            assert_eq!(spec.description(), d);
            let names: Vec<&str> = d.keys.iter().map(|k| k.name).collect();
            assert_eq!(LawSpec::keys_of(d.name).unwrap(), names.as_slice(), "{}", d.name);
            let values: Vec<&str> = spec.key_values().iter().map(|(k, _)| *k).collect();
            assert_eq!(values, names, "{}", d.name);
            assert!(spec.validate().is_ok(), "{}: defaults valid", d.name);
            // Defaults round-trip through from_keys.
            let given = spec.key_values();
            let back = LawSpec::from_keys(d.name, &|k| given.iter().find(|(n, _)| *n == k).and_then(|(_, v)| *v));
            assert_eq!(back.unwrap(), spec, "{}", d.name);
        }
        assert!(LawSpec::from_keys("fastest", &|_| None).is_err());
        let e = LawSpec::from_keys("norm-optimal", &|k| (k == "weight").then_some(KeyValue::Choice("x"))).unwrap_err();
        assert!(e.to_string().contains("weight"), "{e}");
        let keys: Vec<&str> = LawSpec::all_keys().iter().map(|k| k.name).collect();
        for k in ["gamma", "weight", "order", "cutoff_hz", "perturbation_scale", "nominal_map", "learning_gain"] {
            assert!(keys.contains(&k), "{k}");
        }
    }
}
