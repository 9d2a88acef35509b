//! The running methods of [`Setup`]: the configured law run on the setup's plant (through the rig when it has
//! effects), the law built alone, the step API ([`Setup::learning_controller`]) and the simulated true plant,
//! all on the one experiment type of the general path ([`crate::plants::Experiment`]).

use anyhow::Result;
use nmp_ilc::{CartPoleExperiment, InitialFeedforward, LawSpec, Observer, RunReport};

use super::setup::{DynController, Setup};
use crate::plants::{Experiment, NominalModel, TruePlant, wrap};

impl Setup {
    /// The experiment of this setup's plant and model with `shared`'s controller, reference and simulation
    /// settings (for the cart-pole, `shared`'s plant and model too): the one place that looks at the plant's
    /// kind.
    ///
    /// # Errors
    /// The plant's or model's errors (equations that do not compile, a bad parameter).
    pub fn experiment_on(&self, shared: &CartPoleExperiment) -> Result<Experiment> {
        Ok(match &self.equations {
            None => wrap(shared.general()?, TruePlant::CartPole, |m| NominalModel::CartPole(Box::new(m))),
            Some(eq) => wrap(
                crate::equations::experiment(eq, shared)?,
                |p| TruePlant::Equations(Box::new(p)),
                |m| NominalModel::Equations(Box::new(m)),
            ),
        })
    }

    /// [`Setup::experiment_on`] this setup's own settings.
    ///
    /// # Errors
    /// As [`Setup::experiment_on`].
    pub fn one_experiment(&self) -> Result<Experiment> {
        self.experiment_on(&self.experiment)
    }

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
        Ok(self.experiment_on(experiment)?.run_with_law(spec, self.initial, observer)?)
    }

    /// Builds `spec` from v^0 = 0 on this setup's plant with `experiment`'s settings (to read the defaults
    /// it resolves from the nominal map).
    pub fn build_law_on(
        &self,
        spec: &LawSpec,
        experiment: &CartPoleExperiment,
    ) -> Result<Box<dyn nmp_ilc::LearningLaw + Send>> {
        Ok(self.experiment_on(experiment)?.build_law(spec, InitialFeedforward::Zero)?)
    }

    /// The step API of this setup: the controller side of the nominal model's design and the reference,
    /// with the configured law (from the configured v^0), synchronous updates.
    pub fn learning_controller(&self) -> Result<DynController> {
        crate::rig::controller_on(self, &self.spec()?, &self.experiment)
    }

    /// The simulated true plant of this setup at its initial state (t = 0).
    pub fn simulated_plant(&self) -> Result<Box<dyn nmp_ilc::SampledPlant + Send>> {
        Ok(Box::new(self.one_experiment()?.simulated_plant()?))
    }

    /// Runs the configured law.
    pub fn run(&self, observer: &mut dyn Observer) -> Result<RunReport> {
        self.run_on(&self.experiment, observer)
    }
}
