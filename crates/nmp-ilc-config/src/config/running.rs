//! The running methods of [`Setup`]: the configured law run on the setup's plant (through the rig when it has
//! effects), the law built alone, the step API ([`Setup::learning_controller`]) and the simulated true plant.
//! Each builds the experiment of the general path once, through [`Setup::with_experiment`], with the plant and
//! model of their own types.

use crate::error::Result;
use nmp_ilc::{GeneralExperiment, InitialFeedforward, LawSpec, Observer, RunReport, SmoothPlant};

use super::setup::{DynController, PlantSetup, Setup};
use crate::plants::{AsOneType, Experiment, ExperimentTask, NominalModel, TruePlant, on_own_types};

impl Setup {
    /// Does `task` on the experiment of this setup: its plant and model with its controller, reference and
    /// simulation settings, built once; the one place that looks at the plant's kind.
    ///
    /// # Errors
    /// The plant's or model's errors (equations that do not compile, a bad parameter), then the task's.
    pub fn with_experiment<T: ExperimentTask>(&self, task: T) -> Result<T::Output> {
        match &self.plant {
            PlantSetup::CartPole { plant, model } => task.run(self.cart_pole_with(*plant, *model).general()?),
            PlantSetup::Equations(eq) => {
                task.run(crate::equations::experiment(eq, &self.controller, &self.reference, &self.simulation)?)
            }
        }
    }

    /// The experiment of this setup as the one type [`Experiment`] (for what keeps it).
    ///
    /// # Errors
    /// As [`Setup::with_experiment`].
    pub fn one_experiment(&self) -> Result<Experiment> {
        self.with_experiment(AsOneType)
    }

    /// Runs `spec` on this setup (through the rig when it has effects).
    ///
    /// # Errors
    /// A part that cannot be built; a run that stops early is `Ok` with its stop reason.
    pub fn run_law(&self, spec: &LawSpec, observer: &mut dyn Observer) -> Result<RunReport> {
        if !self.rig.is_ideal() {
            return crate::rig::run(self, spec, observer);
        }
        self.with_experiment(RunLaw { spec, initial: self.initial.clone(), observer })
    }

    /// Builds `spec` from v^0 = 0 on this setup (to read the defaults it resolves from the nominal map).
    ///
    /// # Errors
    /// A part that cannot be built, a law that refuses the nominal map.
    pub fn build_law(&self, spec: &LawSpec) -> Result<Box<dyn nmp_ilc::LearningLaw + Send>> {
        self.with_experiment(BuildLaw(spec))
    }

    /// The step API of this setup: the controller side of the nominal model's design and the reference,
    /// with the configured law (from the configured v^0), synchronous updates.
    ///
    /// # Errors
    /// A part that cannot be built.
    pub fn learning_controller(&self) -> Result<DynController> {
        let spec = self.spec()?;
        self.with_experiment(crate::rig::ControllerTask { setup: self, spec: &spec })
    }

    /// The simulated true plant of this setup at its initial state (t = 0).
    ///
    /// # Errors
    /// A part that cannot be built.
    pub fn simulated_plant(&self) -> Result<Box<dyn nmp_ilc::SampledPlant + Send>> {
        self.with_experiment(SimulatedPlant)
    }

    /// Runs the configured law.
    ///
    /// # Errors
    /// As [`Setup::run_law`].
    pub fn run(&self, observer: &mut dyn Observer) -> Result<RunReport> {
        self.run_law(&self.spec()?, observer)
    }

    /// Runs the configured law on `experiment`, this setup's experiment built already (through the rig, which
    /// builds its own, when it has effects).
    ///
    /// # Errors
    /// As [`Setup::run_law`].
    pub fn run_on(&self, experiment: Experiment, observer: &mut dyn Observer) -> Result<RunReport> {
        let spec = self.spec()?;
        if !self.rig.is_ideal() {
            return crate::rig::run(self, &spec, observer);
        }
        on_own_types(experiment, RunLaw { spec: &spec, initial: self.initial.clone(), observer })
    }

    /// The step API of this setup ([`Setup::learning_controller`]) on `experiment`, built already.
    ///
    /// # Errors
    /// A part that cannot be built.
    pub fn learning_controller_on(&self, experiment: Experiment) -> Result<DynController> {
        let spec = self.spec()?;
        on_own_types(experiment, crate::rig::ControllerTask { setup: self, spec: &spec })
    }
}

/// Runs a law on the ideal simulated plant (no rig effects).
struct RunLaw<'a> {
    spec: &'a LawSpec,
    initial: InitialFeedforward,
    observer: &'a mut dyn Observer,
}

impl ExperimentTask for RunLaw<'_> {
    type Output = RunReport;

    fn run<P, M>(self, experiment: GeneralExperiment<P, M>) -> Result<RunReport>
    where
        P: SmoothPlant + Into<TruePlant> + 'static,
        M: SmoothPlant + Into<NominalModel> + 'static,
    {
        Ok(experiment.run_with_law(self.spec, self.initial, self.observer)?)
    }
}

/// Builds a law from v^0 = 0.
struct BuildLaw<'a>(&'a LawSpec);

impl ExperimentTask for BuildLaw<'_> {
    type Output = Box<dyn nmp_ilc::LearningLaw + Send>;

    fn run<P, M>(self, experiment: GeneralExperiment<P, M>) -> Result<Self::Output>
    where
        P: SmoothPlant + Into<TruePlant> + 'static,
        M: SmoothPlant + Into<NominalModel> + 'static,
    {
        Ok(experiment.build_law(self.0, InitialFeedforward::Zero)?)
    }
}

/// The simulated true plant, boxed (its integrator compiled for the plant's own type).
struct SimulatedPlant;

impl ExperimentTask for SimulatedPlant {
    type Output = Box<dyn nmp_ilc::SampledPlant + Send>;

    fn run<P, M>(self, experiment: GeneralExperiment<P, M>) -> Result<Self::Output>
    where
        P: SmoothPlant + Into<TruePlant> + 'static,
        M: SmoothPlant + Into<NominalModel> + 'static,
    {
        Ok(Box::new(experiment.simulated_plant()?))
    }
}

#[cfg(test)]
mod tests {
    use crate::config::preset;

    /// The run on the plant's own types (`with_experiment`) is the run on the one type (`one_experiment`, the
    /// enum of the kinds) and on the one type taken back (`run_on`) to the bit, for the cart-pole, an
    /// equations plant and a square plant.
    #[test]
    fn a_run_on_the_kinds_own_types_is_the_run_on_the_one_type() {
        for name in ["paper-fig9", "furuta", "quadruple-tank"] {
            let mut setup = preset(name).unwrap();
            setup.simulation.iterations = 3;
            let spec = setup.spec().unwrap();
            let own = setup.run_law(&spec, &mut nmp_ilc::NoObserver).unwrap();
            let one =
                setup.one_experiment().unwrap().run_with_law(&spec, setup.initial.clone(), &mut nmp_ilc::NoObserver);
            // The one type taken back to the kind's own types.
            let back = setup.run_on(setup.one_experiment().unwrap(), &mut nmp_ilc::NoObserver).unwrap();
            let (own, one, back) = (own.iterations, one.unwrap().iterations, back.iterations);
            assert_eq!((own.len(), back.len()), (3, 3), "{name}");
            for ((a, b), c) in own.iter().zip(&one).zip(&back) {
                let bits = |m: &nmp_ilc::IterationMetrics| {
                    [m.error_rms, m.redefined_error_rms, m.input_max, m.feedforward_rms].map(f64::to_bits)
                };
                assert_eq!(bits(a), bits(b), "{name}: iteration {}", a.iteration);
                assert_eq!(bits(a), bits(c), "{name}: iteration {}", a.iteration);
            }
        }
    }
}
