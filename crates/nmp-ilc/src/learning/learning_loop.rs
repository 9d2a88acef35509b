//! The executor of Algorithm 1 over whole periods: [`LearningLoop`] runs a [`RepetitiveProcess`] period by
//! period through the [`LearningCore`].

use super::controller::LearningCore;
use super::executor::{LoopSettings, Observer, RunReport, Stop, StopReason};
use super::interface::{LearningContext, LearningLaw};
use crate::error::Result;
use crate::inversion::{PeriodicStableInversion, StableInversion};
use crate::simulation::RepetitiveProcess;

/// Algorithm 1: the plant starts where the process is, v^0 from the law (0 by default); iteration k applies
/// v^k for n_k + 1 periods, records the last, computes psi^k by (21) and v^{k+1} by the law.
#[derive(Debug, Clone)]
pub struct LearningLoop<P, L, I = PeriodicStableInversion> {
    process: P,
    inversion: I,
    law: L,
    context: LearningContext,
    settings: LoopSettings,
}

impl<P: RepetitiveProcess, L: LearningLaw, I: StableInversion> LearningLoop<P, L, I> {
    /// A loop over `process` with the stable inversion `inversion` (of the nominal design) and `law`;
    /// `b0`, `rho` describe the nominal learning map (23) for laws that use it.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) if the divergence factor is not > 1 or the tolerance not > 0.
    pub fn new(process: P, inversion: I, law: L, learning_map: (f64, f64), settings: LoopSettings) -> Result<Self> {
        settings.validate()?;
        let context = LearningContext {
            step_s: process.step_s(),
            samples: process.samples_per_period(),
            b0: learning_map.0,
            rho: learning_map.1,
            channels: process.channels(),
        };
        Ok(Self { process, inversion, law, context, settings })
    }

    /// The process (e.g. to read the final plant state).
    pub fn process(&self) -> &P {
        &self.process
    }

    /// The learning law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// What the law sees of the loop.
    pub fn context(&self) -> &LearningContext {
        &self.context
    }

    /// Runs all iterations, or until the process leaves the design region or the error diverges; what was
    /// computed so far is kept in the report. A thin driver: whole periods of the process fed to the same
    /// [`LearningCore`] that [`crate::LearningController`] feeds sample by sample.
    pub fn run(&mut self, observer: &mut dyn Observer) -> RunReport {
        let dim = self.process.state_dim();
        let mut core = match LearningCore::new(&mut self.law, &mut self.inversion, self.context, self.settings, dim) {
            Ok(core) => core,
            Err(error) => {
                // The settings were checked in `new`; kept for a loop whose fields were changed since.
                let stop = Stop { iteration: 0, error };
                let report = RunReport {
                    iterations: Vec::new(),
                    stop: Some(stop.clone()),
                    converged: None,
                    final_feedforward: Vec::new(),
                    periods: Vec::new(),
                    reason: Some(StopReason::LawFailed(stop)),
                };
                observer.observe_final(&report);
                return report;
            }
        };
        if !core.is_learning() {
            observer.observe_final(core.report());
        }
        while core.is_learning() {
            let (feedforward, record) = core.period_buffers();
            match self.process.run_period(feedforward, record) {
                Ok(()) => core.end_of_period(observer),
                Err(error) => core.process_failed(error, observer),
            }
        }
        core.finish(observer)
    }
}
