//! The resolved setup: the shared settings (controller, reference, simulation), one plant configuration
//! ([`PlantSetup`]: the cart-pole or equations), the learning law and its start, built once from a config; its
//! law, its plant's names and sizes, its uncertain parameters. Running it is `config::running`'s (over the rig's).

use std::collections::BTreeMap;

use crate::error::{ConfigError, Result};
use nmp_ilc::{
    CartPoleExperiment, CartPoleParameters, ControllerSpec, InitialFeedforward, KeyValue, LawSpec, PlantSpec,
    ReferenceSpec, SimulationSpec,
};

use crate::messages::name_error;

/// The law-specific keys given in `[controller]` (a missing key takes the law's default).
pub type LawKeys = BTreeMap<&'static str, KeyValue>;

/// `[robustness]` as resolved.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RobustnessKeys {
    pub parameters: Option<Vec<String>>,
    pub spread: Option<f64>,
}

/// The plant of a setup and its nominal model: the one value that says which kind of plant it is.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantSetup {
    /// The cart-pole of eq. (2): the true plant (parameters, initial state, disturbance, friction) and the
    /// nominal parameters sigma_hat the controller is designed on.
    CartPole {
        /// The true plant.
        plant: PlantSpec,
        /// The nominal parameters.
        model: CartPoleParameters,
    },
    /// A plant and its model from their equations (`[plant] model = "equations"`; boxed: it is large).
    Equations(Box<crate::equations::EquationsSetup>),
}

/// A resolved setup: the shared settings, the plant configuration, the learning law and its start.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// The plant and its nominal model.
    pub plant: PlantSetup,
    /// The controller's design settings (`c0` is the cart-pole's, and an equations plant's without
    /// `output_poles`).
    pub controller: ControllerSpec,
    /// The reference.
    pub reference: ReferenceSpec,
    /// The simulation and run-length settings.
    pub simulation: SimulationSpec,
    pub robustness: RobustnessKeys,
    pub law: &'static str,
    pub keys: LawKeys,
    pub initial: InitialFeedforward,
    /// Some when the true plant is an external process (`[plant] model = "external"`, `run --plant-command`):
    /// the rest of the setup is then the nominal model, the controller, the reference and the settings.
    pub external: Option<crate::external::ExternalSpec>,
    /// `[rig]`: what a real rig does to the signals (default: the ideal plant).
    pub rig: nmp_ilc::rig::RigEffects,
    /// The files the config refers to, as they were read (absolute paths, SHA-256), in key order.
    pub files: Vec<crate::files::InputFile>,
    /// Whether the paper and naive laws' gain is the default `learning_rate = -rho` of a config that brought
    /// its own plant and gave no gain (stated in the run's header).
    pub gain_from_rho: bool,
}

/// A learning controller built at run time (any plant, any law): the step API behind `run --plant-command`
/// and the Python bindings.
pub type DynController = nmp_ilc::LearningController<
    Box<dyn nmp_ilc::SampledController + Send>,
    Box<dyn nmp_ilc::LearningLaw + Send>,
    Box<dyn nmp_ilc::StableInversion + Send>,
>;

impl Setup {
    /// The paper's law (24) on the cart-pole `experiment`, from v = 0.
    /// The run stops, diverged, at [`super::DEFAULT_GROWTH_FACTOR`] unless `experiment` sets another factor.
    pub fn paper_law(experiment: CartPoleExperiment) -> Self {
        let CartPoleExperiment { plant, model, controller, reference, mut simulation } = experiment;
        simulation.divergence_factor = simulation.divergence_factor.or(Some(super::DEFAULT_GROWTH_FACTOR));
        Self {
            plant: PlantSetup::CartPole { plant, model },
            controller,
            reference,
            simulation,
            robustness: RobustnessKeys::default(),
            law: "paper",
            keys: LawKeys::default(),
            initial: InitialFeedforward::Zero,
            external: None,
            rig: nmp_ilc::rig::RigEffects::default(),
            files: Vec::new(),
            gain_from_rho: false,
        }
    }

    /// The file that `key` (`[controller] initial_feedforward`) names, if the config gives one.
    pub fn file(&self, key: &str) -> Option<&crate::files::InputFile> {
        self.files.iter().find(|f| f.key == key)
    }

    /// Where the feedforward starts, for the printed header: `from the model inverse`, `from the feedforward
    /// in FILE`, or None for v^0 = 0.
    pub fn start_description(&self) -> Option<String> {
        match &self.initial {
            InitialFeedforward::Zero => None,
            InitialFeedforward::ModelInverse => Some("from the model inverse".into()),
            InitialFeedforward::Samples(_) => Some(match self.file(super::INITIAL_FEEDFORWARD_KEY) {
                Some(file) => format!("from the feedforward in {}", file.path.display()),
                None => "from a given feedforward".into(),
            }),
        }
    }

    /// The equations of an equations setup.
    pub fn equations(&self) -> Option<&crate::equations::EquationsSetup> {
        match &self.plant {
            PlantSetup::Equations(eq) => Some(eq),
            PlantSetup::CartPole { .. } => None,
        }
    }

    /// The complete cart-pole experiment of a cart-pole setup (its plant and model with the shared settings).
    pub fn cart_pole(&self) -> Option<CartPoleExperiment> {
        match &self.plant {
            PlantSetup::CartPole { plant, model } => Some(self.cart_pole_with(*plant, *model)),
            PlantSetup::Equations(_) => None,
        }
    }

    /// The cart-pole experiment of `plant` and `model` with this setup's shared settings.
    pub fn cart_pole_with(&self, plant: PlantSpec, model: CartPoleParameters) -> CartPoleExperiment {
        CartPoleExperiment {
            plant,
            model,
            controller: self.controller,
            reference: self.reference,
            simulation: self.simulation,
        }
    }

    /// The configured law.
    pub fn spec(&self) -> Result<LawSpec> {
        self.spec_of(self.law)
    }

    /// The law `name` with the keys of this setup that it takes (defaults for the others). `gamma` means a
    /// different thing in each law, so it applies to the configured law only; the other keys mean the same
    /// in every law that takes them and apply to all of them (e.g. `max_harmonic` in `compare`).
    pub fn spec_of(&self, name: &str) -> Result<LawSpec> {
        let Some(default) = LawSpec::from_name(name) else {
            return Err(ConfigError::UnknownLaw {
                name: name.to_string(),
                choices: LawSpec::ALL_NAMES.iter().map(|n| n.to_string()).collect(),
            });
        };
        // The default highest harmonic is 200, or the highest below Nyquist for coarse steps.
        let nyquist_cap = nmp_ilc::samples_per_period(self.reference.period_s, self.simulation.step_s)
            .ok()
            .filter(|&n| n >= 4)
            .map(|n| n / 2 - 1);
        let value = |key: &'static str| -> Option<KeyValue> {
            match key {
                // learning_rate, where given, replaces learning_gain.
                "learning_gain" if self.keys.contains_key("learning_rate") => None,
                "learning_gain" => Some(KeyValue::Real(self.controller.learning_gain)),
                "gamma" if name != self.law => None,
                "max_harmonic" if !self.keys.contains_key(key) => {
                    let d = default.max_harmonic()?;
                    Some(KeyValue::Count(nyquist_cap.map_or(d, |cap| d.min(cap))))
                }
                _ => self.keys.get(key).copied(),
            }
        };
        LawSpec::from_keys(name, &value).map_err(|e| name_error("controller", e))
    }

    /// The names of the measured state, in order (`x_c x_c_dot theta theta_dot` for the cart-pole).
    pub fn state_names(&self) -> Vec<String> {
        match &self.plant {
            PlantSetup::CartPole { model, .. } => nmp_ilc::SmoothPlant::state_names(model),
            PlantSetup::Equations(eq) => eq.model.state_names(),
        }
    }

    /// m: the plant's inputs (= tracked outputs); 1 for the cart-pole and single-input equations.
    pub fn channels(&self) -> usize {
        match &self.plant {
            PlantSetup::CartPole { .. } => 1,
            PlantSetup::Equations(eq) => eq.plant.inputs.len().max(1),
        }
    }

    /// The tracked output's unit (`m` for the cart-pole; empty when the plant gives none).
    pub fn output_unit(&self) -> String {
        self.units().0
    }

    /// The units of the tracked output and of the input, and what the excursion measures, for the printed
    /// lines (`m`, `N`, `theta` for the cart-pole; no excursion for a plant whose equations define none).
    /// From the plant's labels ([`crate::report::plant_labels`], the one place that knows each kind's).
    pub fn units(&self) -> (String, String, Option<String>) {
        let labels = crate::report::plant_labels(self);
        (labels.output_unit, labels.input_unit, (!labels.excursion.is_empty()).then_some(labels.excursion))
    }
}
