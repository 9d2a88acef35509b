//! A complete learning run on any single-input plant, as data: the true plant, the nominal model, the
//! equilibrium, the design choices, the reference and the simulation.

use crate::error::{DesignError, InputError, LawError};
use std::sync::Arc;

use num_complex::Complex64;

use super::closed_loop::{GeneralClosedLoop, SampledGeneralFeedback, SimulatedSmoothPlant};
use super::controller::GeneralController;
use super::smooth_plant::SmoothPlant;
use crate::error::{Error, Result};
use crate::inversion::StableInversion;
use crate::learning::spec::{LawInputs, build_law};
use crate::learning::{
    HarmonicInverseLaw, HarmonicInverseSettings, HarmonicMap, InitialFeedforward, LawSpec, LearningController,
    LearningLaw, LearningLoop, LoopSettings, NoObserver, NominalMapKind, Observer, RunReport,
};
use crate::linear::VectorStableInversion;
use crate::reference::{PeriodicReference, ReferenceSpec};
use crate::simulation::{SimulationSettings, SimulationSpec, samples_per_period};

impl StableInversion for VectorStableInversion {
    fn components(&self) -> usize {
        VectorStableInversion::components(self)
    }

    fn invert(&mut self, e_y: &[f64], step_s: f64, solution_out: &mut [f64], psi_out: &mut [f64]) -> Result<()> {
        VectorStableInversion::invert(self, e_y, step_s, solution_out, psi_out)
    }
}

/// Iterations of the harmonic-inverse law on the simulated nominal model that give the general plants'
/// model-inverse feedforward v_d.
pub const MODEL_INVERSE_ITERATIONS: usize = 8;

/// A learning experiment on the true plant `P` with the controller designed on the nominal model `M`.
#[derive(Debug, Clone)]
pub struct GeneralExperiment<P, M> {
    /// The true plant (may carry a disturbance).
    pub plant: P,
    /// The nominal model (the controller's side).
    pub model: M,
    /// z(0) of the true plant.
    pub initial_state: Vec<f64>,
    /// z_eq of the nominal model (the linearization point; the reference is about its output).
    pub equilibrium_state: Vec<f64>,
    /// u_eq, one value per input.
    pub equilibrium_input: Vec<f64>,
    /// Per tracked output i, the r_i - 1 roots of the output polynomial of y_i (Re < 0, conjugate-closed).
    pub output_poles: Vec<Vec<Complex64>>,
    /// rho [1/s] of the learning map b0 / (s + rho).
    pub rho: f64,
    /// k_l of the paper's law (24) and of the naive law.
    pub learning_gain: f64,
    /// n_k of Algorithm 1.
    pub wait_periods: usize,
    /// The reference (of every tracked output, about its equilibrium value).
    pub reference: ReferenceSpec,
    /// Every output's reference is r(t - delay_s) \[s\] (default 0).
    pub reference_delay_s: f64,
    /// Per tracked output, what differs from `reference` (empty: nothing; else one per output).
    pub output_references: Vec<crate::reference::OutputReference>,
    /// Step, iterations, excursion limit, divergence factor.
    pub simulation: SimulationSpec,
}

impl<P, M> GeneralExperiment<P, M> {
    /// The same settings with `plant` and `model` in place of this experiment's, which come back beside it
    /// (to take an experiment to other plant and model types and back).
    ///
    /// ```
    /// use nmp_ilc::*;
    /// let sigma = CartPoleParameters::PAPER;
    /// let e = GeneralExperiment::paper_with(sigma, sigma, vec![0.1, 0.0, 0.0, 0.0]);
    /// let (settings, plant, model) = e.clone().replace_parts((), ());
    /// let back = settings.replace_parts(plant, model).0;
    /// assert_eq!(back.initial_state, e.initial_state);
    /// ```
    pub fn replace_parts<P2, M2>(self, plant: P2, model: M2) -> (GeneralExperiment<P2, M2>, P, M) {
        let GeneralExperiment {
            plant: old_plant,
            model: old_model,
            initial_state,
            equilibrium_state,
            equilibrium_input,
            output_poles,
            rho,
            learning_gain,
            wait_periods,
            reference,
            reference_delay_s,
            output_references,
            simulation,
        } = self;
        let experiment = GeneralExperiment {
            plant,
            model,
            initial_state,
            equilibrium_state,
            equilibrium_input,
            output_poles,
            rho,
            learning_gain,
            wait_periods,
            reference,
            reference_delay_s,
            output_references,
            simulation,
        };
        (experiment, old_plant, old_model)
    }
}

impl<P: SmoothPlant, M: SmoothPlant> GeneralExperiment<P, M> {
    /// The controller on the nominal model.
    ///
    /// # Errors
    /// As [`GeneralController::new`].
    pub fn controller(&self) -> Result<GeneralController<M>> {
        GeneralController::square(
            self.model.clone(),
            self.equilibrium_state.clone(),
            self.equilibrium_input.clone(),
            &self.output_poles,
            self.rho,
        )
    }

    /// m: the inputs (= tracked outputs) of the model.
    pub fn channels(&self) -> usize {
        self.model.input_dim()
    }

    /// The common reference (`reference`, delayed by `reference_delay_s`).
    ///
    /// # Errors
    /// As [`PeriodicReference::new`].
    pub fn reference(&self) -> Result<PeriodicReference> {
        let r = &self.reference;
        PeriodicReference::new(r.shape, r.period_s, r.peak_to_peak_m, r.transition_s)?.delayed(self.reference_delay_s)
    }

    /// The reference of every tracked output: the common one with each output's overrides.
    ///
    /// # Errors
    /// As [`PeriodicReference::new`]; [`Error::LengthMismatch`](crate::InputError::LengthMismatch) (`output_references`) unless there are none
    /// or one per output.
    pub fn references(&self) -> Result<Vec<PeriodicReference>> {
        let common = self.reference()?;
        let m = self.model.output_dim();
        match self.output_references.len() {
            0 => Ok(vec![common; m]),
            k if k == m => self.output_references.iter().map(|o| o.apply(&common)).collect(),
            k => Err(Error::Input(InputError::LengthMismatch { what: "output_references", expected: m, got: k })),
        }
    }

    fn settings(&self) -> SimulationSettings {
        SimulationSettings {
            step_s: self.simulation.step_s,
            substeps: self.simulation.substeps,
            max_excursion: self.simulation.max_angle_rad,
        }
    }

    /// The closed loop, at t = 0 with the true plant at z(0).
    ///
    /// # Errors
    /// Any invalid part (design, reference, step, initial state).
    pub fn simulation(&self) -> Result<GeneralClosedLoop<P, M>> {
        GeneralClosedLoop::new(
            self.plant.clone(),
            self.controller()?,
            &self.references()?,
            self.initial_state.clone(),
            self.settings(),
        )
    }

    /// The controller side alone (the nominal design and the reference), for a caller's own loop.
    ///
    /// # Errors
    /// Any invalid part (design, reference, step).
    pub fn sampled_controller(&self) -> Result<SampledGeneralFeedback<M>> {
        SampledGeneralFeedback::new(self.controller()?, &self.references()?, &self.settings())
    }

    /// The true plant alone, simulated, at z(0) (t = 0).
    ///
    /// # Errors
    /// A bad initial state, step or number of substeps.
    pub fn simulated_plant(&self) -> Result<SimulatedSmoothPlant<P>> {
        SimulatedSmoothPlant::new(
            self.plant.clone(),
            self.initial_state.clone(),
            self.simulation.step_s,
            self.simulation.substeps,
        )
    }

    /// The step API: the learning controller with `law`, fed one measurement per control period
    /// ([`LearningController::step`]); synchronous updates.
    ///
    /// # Errors
    /// Any invalid part.
    pub fn learning_controller<L: LearningLaw>(
        &self,
        law: L,
    ) -> Result<LearningController<SampledGeneralFeedback<M>, L, VectorStableInversion>> {
        let feedback = self.sampled_controller()?;
        let design = feedback.controller().design();
        let mut inversion = design.inversion();
        inversion.prepare(self.simulation.step_s)?;
        let map = (design.b0(), design.rho());
        LearningController::new(feedback, law, inversion, map, self.loop_settings())
    }

    /// Loop settings.
    pub fn loop_settings(&self) -> LoopSettings {
        LoopSettings {
            iterations: self.simulation.iterations,
            wait_periods: self.wait_periods,
            divergence_factor: self.simulation.divergence_factor,
            stop_below_m: self.simulation.stop_below_m,
        }
    }

    /// Checks the design can work at this step: the sampled (zero-order hold) nominal closed loop must be
    /// stable (a fast stable zero can become an unstable sampled pole), and at least one iteration.
    ///
    /// # Errors
    /// [`Error::SampledLoopUnstable`](crate::DesignError::SampledLoopUnstable); any invalid part.
    pub fn validate(&self) -> Result<()> {
        self.validate_design()?;
        self.simulation()?;
        Ok(())
    }

    /// [`GeneralExperiment::validate`] before the simulation is built: the iterations and the sampled loop's
    /// stability.
    fn validate_design(&self) -> Result<()> {
        if self.simulation.iterations == 0 {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "iterations",
                value: 0.0,
                requirement: "must be at least 1",
            }));
        }
        let map = self.sampled_map()?;
        if !map.is_stable() {
            return Err(Error::Design(DesignError::SampledLoopUnstable {
                spectral_radius: map.spectral_radius(),
                step_s: self.simulation.step_s,
            }));
        }
        Ok(())
    }

    /// The learning loop with `law`, on the nominal design's vector inversion.
    ///
    /// # Errors
    /// Any invalid part.
    pub fn learning_loop<L: LearningLaw>(
        &self,
        law: L,
    ) -> Result<LearningLoop<GeneralClosedLoop<P, M>, L, VectorStableInversion>> {
        self.learning_loop_on(self.simulation()?, law)
    }

    /// [`GeneralExperiment::learning_loop`] on `sim`, this experiment's simulation built already.
    fn learning_loop_on<L: LearningLaw>(
        &self,
        sim: GeneralClosedLoop<P, M>,
        law: L,
    ) -> Result<LearningLoop<GeneralClosedLoop<P, M>, L, VectorStableInversion>> {
        let design = sim.controller().design();
        let mut inversion = design.inversion();
        inversion.prepare(self.simulation.step_s)?;
        let map = (design.b0(), design.rho());
        LearningLoop::new(sim, inversion, law, map, self.loop_settings())
    }

    /// The nominal learning map phi -> psi of `kind` (m x m, m = 1 included): (23) the continuous
    /// `D / (s + rho)` (`D = [b0]` for m = 1) or the sampled map of the linearized nominal loop under the
    /// zero-order hold, tabulated at harmonics `0 ..= max_harmonic` of the reference's period.
    ///
    /// # Errors
    /// Any invalid part.
    pub fn nominal_map(&self, kind: NominalMapKind, max_harmonic: usize) -> Result<HarmonicMap> {
        match kind {
            NominalMapKind::Continuous => {
                let controller = self.controller()?;
                let d = controller.design();
                HarmonicMap::continuous(d.decoupling().clone(), d.rho())
            }
            NominalMapKind::Sampled => {
                let h = self.simulation.step_s;
                let map = self.sampled_map()?;
                let samples = samples_per_period(self.reference.period_s, h)?;
                HarmonicMap::tabulate(samples, max_harmonic, |k| map.at_harmonic_matrix(samples, k))
            }
        }
    }

    /// The sampled (zero-order hold) learning map of the linearized nominal loop under the nominal design and
    /// inversion ([`crate::linear::SampledMap::with_sampled_feedback`]).
    ///
    /// # Errors
    /// Any invalid part.
    pub fn sampled_map(&self) -> Result<crate::linear::SampledMap> {
        let controller = self.controller()?;
        let (lin, d) = (controller.linearization(), controller.design());
        crate::linear::SampledMap::with_sampled_feedback(
            &lin.a,
            &lin.b,
            d.gain(),
            d.c_y(),
            &d.inversion(),
            self.simulation.step_s,
        )
    }

    /// The nominal closed loop v -> e_y (no inversion) of the given kind, for the laws that act on e_y
    /// (`norm-optimal`, `gradient`, `q-filtered`): `b0 / (s + rho) A(s)` or the sampled
    /// `C_y (zI - Phi)^-1 Gamma` of the nominal linearization under the nominal K.
    ///
    /// # Errors
    /// Any invalid part.
    pub fn nominal_plant(&self, kind: NominalMapKind) -> Result<HarmonicMap> {
        let controller = self.controller()?;
        let design = controller.design();
        Ok(match kind {
            NominalMapKind::Continuous => HarmonicMap::continuous_all_pass(Arc::new(design.clone())),
            NominalMapKind::Sampled => {
                HarmonicMap::sampled_output(Arc::new(design.sampled_map(self.simulation.step_s)?))
            }
        })
    }

    /// v_d of the nominal model: the model's closed form where it has one
    /// ([`SmoothPlant::periodic_model_inverse`]: the cart-pole's exact periodic inversion (18), for the
    /// reference the loop tracks); otherwise learned on the simulated NOMINAL model (true plant = model,
    /// started at the equilibrium) by \[`MODEL_INVERSE_ITERATIONS`\] iterations of the harmonic-inverse law on
    /// the sampled nominal map, before the true plant is touched (the periodic boundary-value problem solved
    /// by learning).
    ///
    /// # Errors
    /// [`Error::ModelInverseFailed`](crate::LawError::ModelInverseFailed) if the nominal run stops.
    pub fn model_inverse_feedforward(&self) -> Result<Vec<f64>> {
        if self.channels() == 1 {
            // The reference the loop tracks (the common one with the output's overrides).
            let Some(reference) = self.references()?.into_iter().next() else {
                return Err(Error::Input(InputError::LengthMismatch { what: "references", expected: 1, got: 0 }));
            };
            let (z_eq, poles, h) = (&self.equilibrium_state, &self.output_poles, self.simulation.step_s);
            if let Some(exact) = self.model.periodic_model_inverse(z_eq, poles, self.rho, &reference, h) {
                return exact;
            }
        }
        let samples = samples_per_period(self.reference.period_s, self.simulation.step_s)?;
        let max_harmonic = (samples / 2).saturating_sub(1).min(HarmonicInverseSettings::default().max_harmonic);
        let settings = HarmonicInverseSettings { gamma: 1.0, max_harmonic };
        let law = HarmonicInverseLaw::with_map(settings, self.nominal_map(NominalMapKind::Sampled, max_harmonic)?)?;
        let nominal = GeneralExperiment {
            plant: self.model.clone(),
            model: self.model.clone(),
            initial_state: self.equilibrium_state.clone(),
            equilibrium_state: self.equilibrium_state.clone(),
            equilibrium_input: self.equilibrium_input.clone(),
            output_poles: self.output_poles.clone(),
            rho: self.rho,
            learning_gain: self.learning_gain,
            wait_periods: self.wait_periods,
            reference: self.reference,
            reference_delay_s: self.reference_delay_s,
            output_references: self.output_references.clone(),
            simulation: SimulationSpec {
                iterations: MODEL_INVERSE_ITERATIONS,
                divergence_factor: None,
                stop_below_m: None,
                ..self.simulation
            },
        };
        let report = nominal.learning_loop(law)?.run(&mut NoObserver);
        match report.stop {
            Some(stop) => Err(Error::Law(LawError::ModelInverseFailed { reason: stop.error.to_string() })),
            None => Ok(report.final_feedforward),
        }
    }

    /// Builds the law `spec` started from `initial`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) naming a bad law parameter; [`Error::ModelInverseFailed`](crate::LawError::ModelInverseFailed).
    pub fn build_law(&self, spec: &LawSpec, initial: InitialFeedforward) -> Result<Box<dyn LearningLaw + Send>> {
        self.build_law_delayed(spec, initial, 0)
    }

    /// As [`GeneralExperiment::build_law`], with the nominal maps of the laws delayed by `delay_samples`
    /// control periods (a rig's input delay: the factor `e^{-j w d h}`, [`HarmonicMap::delayed`]).
    ///
    /// # Errors
    /// As [`GeneralExperiment::build_law`].
    pub fn build_law_delayed(
        &self,
        spec: &LawSpec,
        initial: InitialFeedforward,
        delay_samples: usize,
    ) -> Result<Box<dyn LearningLaw + Send>> {
        let h = self.simulation.step_s;
        let samples = samples_per_period(self.reference.period_s, h)?;
        if self.channels() > 1 {
            return self.build_square_law(spec, initial, delay_samples);
        }
        let inputs = LawInputs {
            samples,
            model_inverse: &|| self.model_inverse_feedforward(),
            nominal_map: &|kind, k| self.nominal_map(kind, k)?.delayed(delay_samples as f64 * h),
            nominal_plant: &|kind| self.nominal_plant(kind)?.delayed(delay_samples as f64 * h),
            step_s: h,
            b0: &|| Ok(self.controller()?.design().b0()),
        };
        build_law(spec, initial, &inputs)
    }

    /// [`GeneralExperiment::build_law_delayed`] for a square plant with m > 1 inputs
    /// ([`crate::build_square_law`] on D, rho and, for `nominal_map = "sampled"`, the m x m sampled map).
    fn build_square_law(
        &self,
        spec: &LawSpec,
        initial: InitialFeedforward,
        delay_samples: usize,
    ) -> Result<Box<dyn LearningLaw + Send>> {
        if delay_samples > 0 {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "delay_samples",
                value: delay_samples as f64,
                requirement: "must be 0 for a plant with several inputs (its laws are built without a delay)",
            }));
        }
        let samples = crate::samples_per_period(self.reference.period_s, self.simulation.step_s)?;
        let given = crate::learning::given_samples(&initial, samples, self.channels())?;
        if matches!(spec, LawSpec::ModelInverse) {
            // No learning: v = v_d learned on the simulated nominal model, m inputs per sample.
            let law = Box::new(crate::learning::ModelInverseLaw::new(self.model_inverse_feedforward()?)?);
            return Ok(match given {
                Some(v0) => Box::new(crate::WithInitialFeedforward::new(law, v0)?),
                None => law,
            });
        }
        let controller = self.controller()?;
        let design = controller.design();
        let (max_harmonic, kind) = match spec {
            LawSpec::HarmonicInverse { settings, nominal_map } => (settings.max_harmonic, *nominal_map),
            LawSpec::HarmonicNewton { settings, nominal_map } => (settings.max_harmonic, *nominal_map),
            _ => (0, NominalMapKind::Continuous),
        };
        let sampled = if kind == NominalMapKind::Sampled {
            Some(self.nominal_map(NominalMapKind::Sampled, max_harmonic)?)
        } else {
            None
        };
        let v0 = match initial {
            InitialFeedforward::Zero => None,
            InitialFeedforward::ModelInverse => Some(self.model_inverse_feedforward()?),
            InitialFeedforward::Samples(_) => given,
        };
        crate::learning::build_square_law(spec, v0, design.decoupling(), design.rho(), sampled)
    }

    /// Checks that the sampled nominal loop stays stable with the input `delay_samples` late
    /// ([`crate::rig::check_delayed_loop`]); returns its spectral radius.
    ///
    /// # Errors
    /// [`Error::DelayedLoopUnstable`](crate::DesignError::DelayedLoopUnstable); any invalid part.
    pub fn check_delay(&self, delay_samples: usize) -> Result<f64> {
        let controller = self.controller()?;
        let lin = controller.linearization();
        let gain = controller.design().gain();
        crate::rig::check_delayed_loop(&lin.a, &lin.b, gain, self.simulation.step_s, delay_samples)
    }

    /// Runs the law `spec` from `initial`.
    ///
    /// # Errors
    /// Invalid parameters only; a run that diverges returns `Ok` with [`RunReport::stop`] set.
    pub fn run_with_law(
        &self,
        spec: &LawSpec,
        initial: InitialFeedforward,
        observer: &mut dyn Observer,
    ) -> Result<RunReport> {
        // What `validate` checks, the simulation it builds kept for the run.
        self.validate_design()?;
        let sim = self.simulation()?;
        let law = self.build_law(spec, initial)?;
        Ok(self.learning_loop_on(sim, law)?.run(observer))
    }
}
