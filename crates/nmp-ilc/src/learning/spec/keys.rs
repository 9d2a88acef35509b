//! A law from the keys a config gives (kinds, ranges and defaults from the descriptions) and its checks.

use crate::error::InputError;
use crate::error::{Error, Result, positive};
use crate::learning::basic::NaiveLaw;
use crate::learning::harmonic::{HarmonicInverseLaw, HarmonicNewtonLaw};
use crate::learning::harmonic::{HarmonicInverseSettings, HarmonicNewtonSettings};
use crate::learning::laws::PaperLaw;
use crate::learning::standard::check_order;
use crate::learning::standard::{GradientSettings, ModelFreeLaw, ModelFreeSettings};
use crate::learning::standard::{NormOptimalSettings, QFilteredSettings};

use super::{KeyValue, LawDescription, LawKey, LawSpec, LearningGain, NominalMapKind};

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
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) naming a key whose value has the wrong kind or is out of range, or
    /// `law` for an unknown name.
    pub fn from_keys(name: &str, value: &dyn Fn(&'static str) -> Option<KeyValue>) -> Result<Self> {
        let unknown = Error::Input(InputError::InvalidParameter {
            name: "law",
            value: f64::NAN,
            requirement: "unknown law name",
        });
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
                        return Err(Error::Input(InputError::InvalidParameter {
                            name: "learning_rate",
                            value: real("learning_rate", f64::NAN)?,
                            requirement: "give learning_gain or learning_rate, not both",
                        }));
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
    /// [`crate::Error::InvalidParameter`](crate::InputError::InvalidParameter) naming the config key of the first bad parameter.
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
                    return Err(Error::Input(InputError::InvalidParameter {
                        name: "gamma",
                        value: g,
                        requirement: "must be finite and non-zero",
                    }));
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
    Error::Input(InputError::InvalidParameter {
        name: key,
        value: f64::NAN,
        requirement: "has the wrong kind of value for this key",
    })
}

fn at_least_one(max_harmonic: usize) -> Result<()> {
    if max_harmonic >= 1 {
        Ok(())
    } else {
        Err(Error::Input(InputError::InvalidParameter {
            name: "max_harmonic",
            value: 0.0,
            requirement: "must be at least 1",
        }))
    }
}
