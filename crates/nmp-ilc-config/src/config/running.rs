//! The running methods of [`Setup`]: the configured law run on the setup's plant (through the rig when it has
//! effects), the law built alone, the step API ([`Setup::learning_controller`]) and the simulated true plant,
//! all on the one experiment type of the general path ([`crate::plants::Experiment`]).

use anyhow::Result;
use nmp_ilc::{InitialFeedforward, LawSpec, Observer, RunReport};

use super::setup::{DynController, PlantSetup, Setup};
use crate::plants::{Experiment, NominalModel, TruePlant, wrap};

impl Setup {
    /// The experiment of this setup: its plant and model with its controller, reference and simulation
    /// settings; the one place that looks at the plant's kind to build it.
    ///
    /// # Errors
    /// The plant's or model's errors (equations that do not compile, a bad parameter).
    pub fn one_experiment(&self) -> Result<Experiment> {
        Ok(match &self.plant {
            PlantSetup::CartPole { plant, model } => {
                wrap(self.cart_pole_with(*plant, *model).general()?, TruePlant::CartPole, |m| {
                    NominalModel::CartPole(Box::new(m))
                })
            }
            PlantSetup::Equations(eq) => wrap(
                crate::equations::experiment(eq, &self.controller, &self.reference, &self.simulation)?,
                |p| TruePlant::Equations(Box::new(p)),
                |m| NominalModel::Equations(Box::new(m)),
            ),
        })
    }

    /// Runs `spec` on this setup (through the rig when it has effects).
    pub fn run_law(&self, spec: &LawSpec, observer: &mut dyn Observer) -> Result<RunReport> {
        if !self.rig.is_ideal() {
            return crate::rig::run(self, spec, observer);
        }
        Ok(self.one_experiment()?.run_with_law(spec, self.initial, observer)?)
    }

    /// Builds `spec` from v^0 = 0 on this setup (to read the defaults it resolves from the nominal map).
    pub fn build_law(&self, spec: &LawSpec) -> Result<Box<dyn nmp_ilc::LearningLaw + Send>> {
        Ok(self.one_experiment()?.build_law(spec, InitialFeedforward::Zero)?)
    }

    /// The step API of this setup: the controller side of the nominal model's design and the reference,
    /// with the configured law (from the configured v^0), synchronous updates.
    pub fn learning_controller(&self) -> Result<DynController> {
        crate::rig::controller(self, &self.spec()?)
    }

    /// The simulated true plant of this setup at its initial state (t = 0).
    pub fn simulated_plant(&self) -> Result<Box<dyn nmp_ilc::SampledPlant + Send>> {
        Ok(Box::new(self.one_experiment()?.simulated_plant()?))
    }

    /// Runs the configured law.
    pub fn run(&self, observer: &mut dyn Observer) -> Result<RunReport> {
        self.run_law(&self.spec()?, observer)
    }
}
