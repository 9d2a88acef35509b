//! The running methods of [`Setup`]: the configured law run on the setup's plant (through the rig when it has
//! effects), the law built alone, the step API ([`Setup::learning_controller`]) and the simulated true plant.

use anyhow::Result;
use nmp_ilc::{CartPoleExperiment, InitialFeedforward, LawSpec, Observer, RunReport};

use super::setup::{DynController, Setup};

impl Setup {
    /// Runs the configured law on the experiment (or on `experiment` in its place, for the cart-pole).
    pub fn run_on(&self, experiment: &CartPoleExperiment, observer: &mut dyn Observer) -> Result<RunReport> {
        self.run_law_on(&self.spec()?, experiment, observer)
    }

    /// Runs `spec` on this setup's plant with `experiment`'s controller, reference and simulation settings.
    pub fn run_law_on(
        &self,
        spec: &LawSpec,
        experiment: &CartPoleExperiment,
        observer: &mut dyn Observer,
    ) -> Result<RunReport> {
        if !self.rig.is_ideal() {
            return crate::rig::run_on(self, spec, experiment, observer);
        }
        match &self.equations {
            None => Ok(experiment.run_with_law(spec, self.initial, observer)?),
            Some(eq) => Ok(crate::equations::experiment(eq, experiment)?.run_with_law(spec, self.initial, observer)?),
        }
    }

    /// Builds `spec` from v^0 = 0 on this setup's plant with `experiment`'s settings (to read the defaults
    /// it resolves from the nominal map).
    pub fn build_law_on(
        &self,
        spec: &LawSpec,
        experiment: &CartPoleExperiment,
    ) -> Result<Box<dyn nmp_ilc::LearningLaw + Send>> {
        let zero = InitialFeedforward::Zero;
        match &self.equations {
            None => Ok(experiment.build_law(spec, zero)?),
            Some(eq) => Ok(crate::equations::experiment(eq, experiment)?.build_law(spec, zero)?),
        }
    }

    /// The step API of this setup: the controller side of the nominal model's design and the reference,
    /// with the configured law (from the configured v^0), synchronous updates.
    pub fn learning_controller(&self) -> Result<DynController> {
        if !self.rig.is_ideal() {
            return crate::rig::controller_on(self, &self.spec()?, &self.experiment);
        }
        let spec = self.spec()?;
        let e = &self.experiment;
        Ok(match self.general()? {
            None => {
                let law = e.build_law(&spec, self.initial)?;
                let design = e.design()?;
                nmp_ilc::LearningController::new(
                    Box::new(e.sampled_controller()?) as Box<dyn nmp_ilc::SampledController + Send>,
                    law,
                    Box::new(design.inversion()) as Box<dyn nmp_ilc::StableInversion + Send>,
                    (design.b0(), design.rho()),
                    e.loop_settings(),
                )?
            }
            Some(g) => {
                g.validate()?;
                let law = g.build_law(&spec, self.initial)?;
                let feedback = g.sampled_controller()?;
                let design = feedback.controller().design();
                let mut inversion = design.inversion();
                inversion.prepare(e.simulation.step_s)?;
                let map = (design.b0(), design.rho());
                nmp_ilc::LearningController::new(
                    Box::new(feedback) as Box<dyn nmp_ilc::SampledController + Send>,
                    law,
                    Box::new(inversion) as Box<dyn nmp_ilc::StableInversion + Send>,
                    map,
                    g.loop_settings(),
                )?
            }
        })
    }

    /// The simulated true plant of this setup at its initial state (t = 0).
    pub fn simulated_plant(&self) -> Result<Box<dyn nmp_ilc::SampledPlant + Send>> {
        Ok(match self.general()? {
            None => Box::new(self.experiment.simulated_plant()?),
            Some(g) => Box::new(g.simulated_plant()?),
        })
    }

    /// Runs the configured law.
    pub fn run(&self, observer: &mut dyn Observer) -> Result<RunReport> {
        self.run_on(&self.experiment, observer)
    }
}
