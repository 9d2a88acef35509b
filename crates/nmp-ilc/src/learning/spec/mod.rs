//! The learning laws as plain data (what a config names), validated when a law is built from them.

use super::harmonic::{HarmonicInverseSettings, HarmonicNewtonSettings};
use super::laws::PaperLaw;
use super::standard::{GradientSettings, ModelFreeSettings, NormOptimalSettings, QFilteredSettings};
use crate::error::InputError;
use crate::error::{Error, Result};

/// Which nominal learning map a harmonic law inverts (config key `nominal_map`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum NominalMapKind {
    /// `"continuous"` (default): `H(j w) = b0 / (j w + rho)` (23).
    #[default]
    Continuous,
    /// `"sampled"`: the exact map of the linearized nominal loop under the zero-order hold and the loop's
    /// inversion, tabulated at the harmonics ([`crate::SampledMap`]; [`crate::SampledLearningMap`] is its closed
    /// form for the paper's cart-pole design).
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
#[derive(Debug, Clone, PartialEq, Default)]
pub enum InitialFeedforward {
    /// `"zero"` (default): v^0 = 0, Algorithm 1 (S1).
    #[default]
    Zero,
    /// `"model-inverse"`: v^0 = v_d of the nominal model's exact periodic inverse (18).
    ModelInverse,
    /// v^0 given: one period of samples at the control step, `m` values per sample (input-major within a
    /// sample: `v[k m + j]` is input j at t = k h), e.g. a feedforward learned before (config:
    /// `initial_feedforward = { file = "v.csv" }`). Its length must be the experiment's samples per period
    /// times m (checked when the law is built).
    Samples(std::sync::Arc<[f64]>),
}

impl InitialFeedforward {
    /// The choices that have a config name.
    pub const ALL: [Self; 2] = [Self::Zero, Self::ModelInverse];
    /// All config names.
    pub const ALL_NAMES: [&'static str; 2] = ["zero", "model-inverse"];

    /// The config name (`"file"` for given samples, whose key is a table `{ file = .. }`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Zero => "zero",
            Self::ModelInverse => "model-inverse",
            Self::Samples(_) => "file",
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
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`learning_rate`) for a non-finite or zero kappa, or a k_l that is not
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
                    Err(Error::Input(InputError::InvalidParameter {
                        name: "learning_rate",
                        value: kappa,
                        requirement: "gives no finite, non-zero k_l = kappa / b0 for this plant",
                    }))
                }
            }
        }
    }

    /// Checks the value (finite, non-zero), naming its key.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`learning_gain` or `learning_rate`).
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

mod build;
mod keys;
#[cfg(test)]
mod tests;

pub use build::build_square_law;
pub(crate) use build::given_samples;
pub(crate) use build::{LawInputs, build_law};
