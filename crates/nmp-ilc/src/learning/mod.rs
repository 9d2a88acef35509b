//! Learning laws and the learning loop (Algorithm 1).
//!
//! The loop is the executor: it owns the iterations, runs the [`RepetitiveProcess`](crate::RepetitiveProcess), computes the stable
//! inversion psi (21) of each recorded period, hands every record to an [`Observer`] (progress, CSV,
//! plots: the numerics never write files) and asks the [`LearningLaw`] for the next feedforward.

mod basic;
mod executor;
mod harmonic;
mod laws;
pub(crate) mod spec;

pub use basic::{ModelInverseLaw, NaiveLaw, NoLearning, WithInitialFeedforward};
pub use executor::{
    Converged, IterationMetrics, IterationRecord, LearningLoop, LoopSettings, NoObserver, Observer, RunReport, Stop,
};
pub use harmonic::{
    HarmonicInverseLaw, HarmonicInverseSettings, HarmonicNewtonLaw, HarmonicNewtonSettings, NominalMap,
    SampledLearningMap,
};
pub use laws::PaperLaw;
pub use spec::{InitialFeedforward, LawSpec, NominalMapKind};

use crate::error::Result;

/// What a learning law may know about the loop it runs in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearningContext {
    /// Sample period h \[s\].
    pub step_s: f64,
    /// Samples per period N.
    pub samples: usize,
    /// b0 of the nominal learning map H(s) = b0 / (s + rho) (23).
    pub b0: f64,
    /// rho [1/s] of the nominal learning map (23).
    pub rho: f64,
}

impl LearningContext {
    /// Period T = N h \[s\].
    pub fn period_s(&self) -> f64 {
        self.samples as f64 * self.step_s
    }
}

/// What one iteration recorded, as a learning law sees it.
#[derive(Debug, Clone, Copy)]
pub struct IterationData<'a> {
    /// Iteration k.
    pub iteration: usize,
    /// The steady-state output error e_y over the recorded period.
    pub output_error: &'a [f64],
    /// psi^k = H_+(e_y) (21).
    pub psi: &'a [f64],
    /// The feedforward v^k that was applied.
    pub feedforward: &'a [f64],
}

/// A learning law: maps what one iteration recorded to the next feedforward, `v^k -> v^{k+1}`.
pub trait LearningLaw {
    /// A short name (`"paper"`).
    fn name(&self) -> &'static str;

    /// Sets v^0; the default is v^0 = 0 (Algorithm 1, S1).
    ///
    /// # Errors
    /// A law that cannot start returns the reason.
    fn initialize(&mut self, _context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        feedforward.fill(0.0);
        Ok(())
    }

    /// Updates `feedforward` in place from v^k to v^{k+1} (Algorithm 1, S5).
    ///
    /// # Errors
    /// A law that cannot update (e.g. a singular estimate) returns the reason; the loop stops.
    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()>;
}

/// A boxed law is a law, so `LearningLoop<_, Box<dyn LearningLaw + Send>>` runs a law chosen at run time.
impl<L: LearningLaw + ?Sized> LearningLaw for Box<L> {
    fn name(&self) -> &'static str {
        (**self).name()
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        (**self).initialize(context, feedforward)
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        (**self).update(context, data, feedforward)
    }
}
