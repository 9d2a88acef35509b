//! The paper's experiments as data: a complete, plain description of one cart-pole learning run
//! (true plant, nominal model, controller, reference, simulation), and its construction.

use crate::design::StateFeedback;
use crate::error::Result;
use crate::learning::{
    HarmonicMap, InitialFeedforward, LawSpec, LearningController, LearningLaw, LearningLoop, LoopSettings,
    NominalMapKind, Observer, PaperLaw, RunReport,
};
use crate::linear::VectorStableInversion;
use crate::model_inverse::ModelInverse;
use crate::normal_form::{CartPoleNormalForm, NormalForm};
use crate::plant::{CartPole, CartPoleParameters, Friction, FrictionModel, InputDisturbance};
use crate::reference::{PeriodicReference, ReferenceShape};
use crate::system::{
    CartPoleModel, GeneralClosedLoop, GeneralExperiment, SampledGeneralFeedback, SimulatedSmoothPlant, SmoothPlant,
};
use num_complex::Complex64;

// The reference and the simulation of an experiment, defined with what they describe (documented here too).
#[doc(inline)]
pub use crate::reference::ReferenceSpec;
#[doc(inline)]
pub use crate::simulation::SimulationSpec;

/// The true plant of an experiment: parameters, initial state, disturbance and friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantSpec {
    /// True sigma.
    pub parameters: CartPoleParameters,
    /// z0 = [x_c \[m\], x_c' [m/s], theta \[rad\], theta' [rad/s]].
    pub initial_state: [f64; 4],
    /// d(t) amplitude \[N\].
    pub disturbance_amplitude_n: f64,
    /// d(t) frequency \[Hz\].
    pub disturbance_frequency_hz: f64,
    /// Coulomb friction level \[N\].
    pub coulomb_friction_n: f64,
    /// Viscous friction [N s/m].
    pub viscous_friction_n_s_per_m: f64,
    /// tanh smoothing of sgn [m/s]; 0: exact sgn.
    pub coulomb_smoothing_m_s: f64,
    /// How the exact sgn is integrated (switched system or sampled sign); no effect when smoothed.
    pub friction_model: FrictionModel,
}

/// Controller design parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerSpec {
    /// c0 [1/s] of the output redefinition (4).
    pub c0: f64,
    /// rho [1/s] of the design (15).
    pub rho: f64,
    /// k_l of (24).
    pub learning_gain: f64,
    /// n_k of Algorithm 1.
    pub wait_periods: usize,
}

/// A complete cart-pole experiment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleExperiment {
    /// The true plant.
    pub plant: PlantSpec,
    /// Nominal parameters sigma_hat used by the controller.
    pub model: CartPoleParameters,
    /// The controller.
    pub controller: ControllerSpec,
    /// The reference.
    pub reference: ReferenceSpec,
    /// The simulation.
    pub simulation: SimulationSpec,
}

/// The closed-loop simulation type of a cart-pole experiment.
pub type CartPoleSimulation = GeneralClosedLoop<CartPole, CartPoleModel>;

impl CartPoleExperiment {
    /// The paper's nominal experiment (Sections 2-4): sigma = sigma_hat = [1.378, 0.051, 9.81, 0.352],
    /// c0 = rho = 10, k_l = -8, n_k = 2, z0 = [0.13, -0.13, -0.1, 0.2], a 0.1 m peak-to-peak S-curve
    /// rectangular wave of period 2 s with 0.5 s transitions, h = 1 ms, 30 iterations.
    pub fn paper() -> Self {
        Self {
            plant: PlantSpec {
                parameters: CartPoleParameters::PAPER,
                initial_state: [0.13, -0.13, -0.1, 0.2],
                disturbance_amplitude_n: 0.0,
                disturbance_frequency_hz: 1.0,
                coulomb_friction_n: 0.0,
                viscous_friction_n_s_per_m: 0.0,
                coulomb_smoothing_m_s: 0.0,
                friction_model: FrictionModel::Switched,
            },
            model: CartPoleParameters::PAPER,
            controller: ControllerSpec { c0: 10.0, rho: 10.0, learning_gain: -8.0, wait_periods: 2 },
            reference: ReferenceSpec {
                shape: ReferenceShape::SCurve,
                period_s: 2.0,
                peak_to_peak_m: 0.1,
                transition_s: 0.5,
            },
            simulation: SimulationSpec {
                step_s: 1e-3,
                substeps: 1,
                iterations: 30,
                max_angle_rad: 1.0,
                divergence_factor: None,
                stop_below_m: None,
            },
        }
    }

    /// The true plant.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`](crate::InputError::InvalidParameter) for a bad parameter.
    pub fn true_plant(&self) -> Result<CartPole> {
        let p = &self.plant;
        CartPole::new(
            p.parameters,
            InputDisturbance::sine(p.disturbance_amplitude_n, p.disturbance_frequency_hz)?,
            Friction::new(p.coulomb_friction_n, p.viscous_friction_n_s_per_m, p.coulomb_smoothing_m_s)?
                .with_model(p.friction_model),
        )
    }

    /// The nominal normal form (controller side).
    ///
    /// # Errors
    /// As [`CartPoleNormalForm::new`].
    pub fn nominal_model(&self) -> Result<CartPoleNormalForm> {
        CartPoleNormalForm::new(self.model, self.controller.c0)
    }

    /// The state-feedback design on the nominal model.
    ///
    /// # Errors
    /// As [`StateFeedback::new`].
    pub fn design(&self) -> Result<StateFeedback<4>> {
        StateFeedback::new(&self.nominal_model()?.linearization(), self.controller.rho)
    }

    /// The reference.
    ///
    /// # Errors
    /// As [`PeriodicReference::new`].
    pub fn reference(&self) -> Result<PeriodicReference> {
        let r = &self.reference;
        PeriodicReference::new(r.shape, r.period_s, r.peak_to_peak_m, r.transition_s)
    }

    /// The closed-loop simulation, at t = 0 with the plant at z0 (the general path's, [`Self::general`]).
    ///
    /// # Errors
    /// Any invalid parameter of the plant, the model, the design, the reference or the simulation.
    pub fn simulation(&self) -> Result<CartPoleSimulation> {
        self.general()?.simulation()
    }

    /// The controller side alone (the nominal design and the reference), for a caller's own loop.
    ///
    /// # Errors
    /// Any invalid parameter of the model, the design, the reference or the sampling.
    pub fn sampled_controller(&self) -> Result<SampledGeneralFeedback<CartPoleModel>> {
        self.general()?.sampled_controller()
    }

    /// The true plant alone, simulated, at z0 (t = 0).
    ///
    /// # Errors
    /// Any invalid parameter of the true plant or the integration.
    pub fn simulated_plant(&self) -> Result<SimulatedSmoothPlant<CartPole>> {
        self.general()?.simulated_plant()
    }

    /// The step API: the learning controller with `law`, fed one measurement per control period
    /// ([`LearningController::step`]); synchronous updates.
    ///
    /// # Errors
    /// Any invalid parameter.
    pub fn learning_controller<L: LearningLaw>(
        &self,
        law: L,
    ) -> Result<LearningController<SampledGeneralFeedback<CartPoleModel>, L, VectorStableInversion>> {
        self.general()?.learning_controller(law)
    }

    /// Loop settings.
    pub fn loop_settings(&self) -> LoopSettings {
        LoopSettings {
            iterations: self.simulation.iterations,
            wait_periods: self.controller.wait_periods,
            divergence_factor: self.simulation.divergence_factor,
            stop_below_m: self.simulation.stop_below_m,
        }
    }

    /// Checks every part can be built, without running.
    ///
    /// # Errors
    /// The first invalid parameter.
    pub fn validate(&self) -> Result<()> {
        self.general()?.validate()
    }

    /// The learning loop with the given law.
    ///
    /// # Errors
    /// Any invalid parameter.
    pub fn learning_loop<L: LearningLaw>(
        &self,
        law: L,
    ) -> Result<LearningLoop<CartPoleSimulation, L, VectorStableInversion>> {
        self.general()?.learning_loop(law)
    }

    /// Runs the experiment with the paper's law (24).
    ///
    /// # Errors
    /// Invalid parameters only; a run that diverges returns `Ok` with [`RunReport::stop`] set.
    pub fn run(&self, observer: &mut dyn Observer) -> Result<RunReport> {
        self.validate()?;
        Ok(self.learning_loop(PaperLaw::new(self.controller.learning_gain)?)?.run(observer))
    }

    /// The exact periodic inverse (18) of the nominal model under the nominal design, sampled at h.
    ///
    /// # Errors
    /// As [`ModelInverse::new`], and any invalid parameter of the model, design or reference.
    pub fn model_inverse(&self) -> Result<ModelInverse<4>> {
        ModelInverse::new(&self.nominal_model()?, &self.design()?, &self.reference()?, self.simulation.step_s)
    }

    /// The nominal learning map phi -> psi of the given kind for this experiment's design and step: (23)
    /// `b0 / (j w + rho)`, or the sampled map tabulated up to harmonic `max_harmonic`.
    ///
    /// # Errors
    /// Any invalid parameter of the model or the design.
    pub fn nominal_map(&self, kind: NominalMapKind, max_harmonic: usize) -> Result<HarmonicMap> {
        self.general()?.nominal_map(kind, max_harmonic)
    }

    /// The nominal closed loop v -> e_y (no inversion) of the given kind, for the laws that act on e_y
    /// (`norm-optimal`, `gradient`, `q-filtered`).
    ///
    /// # Errors
    /// Any invalid parameter of the model or the design.
    pub fn nominal_plant(&self, kind: NominalMapKind) -> Result<HarmonicMap> {
        self.general()?.nominal_plant(kind)
    }

    /// Builds the law `spec` for this experiment, starting from `initial` (the model inverse is computed
    /// from the nominal model, never from the true plant).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`](crate::InputError::InvalidParameter) naming the config key of a bad law parameter; the errors of
    /// [`CartPoleExperiment::model_inverse`] when it is needed.
    pub fn build_law(&self, spec: &LawSpec, initial: InitialFeedforward) -> Result<Box<dyn LearningLaw + Send>> {
        self.general()?.build_law(spec, initial)
    }

    /// As [`CartPoleExperiment::build_law`], with the nominal maps of the laws delayed by `delay_samples`
    /// control periods (a rig's input delay: the factor `e^{-j w d h}`, [`HarmonicMap::delayed`]).
    ///
    /// # Errors
    /// As [`CartPoleExperiment::build_law`].
    pub fn build_law_delayed(
        &self,
        spec: &LawSpec,
        initial: InitialFeedforward,
        delay_samples: usize,
    ) -> Result<Box<dyn LearningLaw + Send>> {
        self.general()?.build_law_delayed(spec, initial, delay_samples)
    }

    /// Checks that the sampled nominal loop stays stable with the input `delay_samples` late
    /// ([`crate::rig::check_delayed_loop`]); returns its spectral radius.
    ///
    /// # Errors
    /// [`crate::Error::DelayedLoopUnstable`](crate::DesignError::DelayedLoopUnstable); any invalid parameter of the model or design.
    pub fn check_delay(&self, delay_samples: usize) -> Result<f64> {
        self.general()?.check_delay(delay_samples)
    }

    /// Runs the experiment with the law `spec` started from `initial`.
    ///
    /// # Errors
    /// Invalid parameters only; a run that diverges returns `Ok` with [`RunReport::stop`] set.
    pub fn run_with_law(
        &self,
        spec: &LawSpec,
        initial: InitialFeedforward,
        observer: &mut dyn Observer,
    ) -> Result<RunReport> {
        self.general()?.run_with_law(spec, initial, observer)
    }

    /// This experiment on the general path (the one stack): the true cart-pole under the general controller
    /// designed on the nominal cart-pole in the paper's coordinates ([`crate::CartPoleModel`]: the feedback is
    /// (15), the inversion (21), the model inverse (18)), about the origin with the one output pole `-c0`.
    ///
    /// # Errors
    /// As [`CartPoleExperiment::true_plant`] and [`crate::CartPoleModel::new`].
    pub fn general(&self) -> Result<GeneralExperiment<CartPole, CartPoleModel>> {
        Ok(GeneralExperiment {
            plant: self.true_plant()?,
            model: CartPoleModel::new(self.model, self.controller.c0)?,
            initial_state: self.plant.initial_state.to_vec(),
            equilibrium_state: vec![0.0; 4],
            equilibrium_input: vec![0.0],
            output_poles: vec![vec![Complex64::new(-self.controller.c0, 0.0)]],
            rho: self.controller.rho,
            learning_gain: self.controller.learning_gain,
            wait_periods: self.controller.wait_periods,
            reference: self.reference,
            reference_delay_s: 0.0,
            output_references: Vec::new(),
            simulation: self.simulation,
        })
    }
}

/// The paper's experiment on any plant.
impl<P: SmoothPlant, M: SmoothPlant> GeneralExperiment<P, M> {
    /// The paper's controller, reference and simulation (Section 4: one output pole at -10, rho = 10,
    /// k_l = -8, n_k = 2, the S-curve reference, h = 1 ms, 30 iterations) on `plant` and `model`, from
    /// `initial_state`, about the equilibrium z = 0, u = 0.
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::*;
    /// let sigma = CartPoleParameters::PAPER;
    /// let mut e = GeneralExperiment::paper_with(sigma, sigma, vec![0.13, -0.13, -0.1, 0.2]);
    /// e.simulation.iterations = 3;
    /// let r = e.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver)?;
    /// assert!(r.iterations[2].error_rms < r.iterations[0].error_rms);
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn paper_with(plant: P, model: M, initial_state: Vec<f64>) -> Self {
        let paper = CartPoleExperiment::paper();
        let n = model.state_dim();
        Self {
            plant,
            model,
            initial_state,
            equilibrium_state: vec![0.0; n],
            equilibrium_input: vec![0.0],
            output_poles: vec![vec![Complex64::new(-paper.controller.c0, 0.0)]],
            rho: paper.controller.rho,
            learning_gain: paper.controller.learning_gain,
            wait_periods: paper.controller.wait_periods,
            reference: paper.reference,
            reference_delay_s: 0.0,
            output_references: Vec::new(),
            simulation: paper.simulation,
        }
    }
}
