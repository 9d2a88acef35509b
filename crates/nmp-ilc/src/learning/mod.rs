//! Learning laws and the learning loop (Algorithm 1).
//!
//! The loop is the executor: it owns the iterations, runs the [`RepetitiveProcess`](crate::RepetitiveProcess), computes the stable
//! inversion psi (21) of each recorded period, hands every record to an [`Observer`] (progress, CSV,
//! plots: the numerics never write files) and asks the [`LearningLaw`] for the next feedforward.
//!
//! Square plants (m inputs, m tracked outputs, [`LearningContext::channels`]): the signals hold m values
//! per sample, sample-major, and the nominal learning map is `H(s) = (sI + rho)^-1 D` (m x m, D the
//! decoupling matrix; [`HarmonicMap`], the one map type of every model-based law, m = 1 included). `paper` and `naive` (`G = kappa D^-1` per sample, [`PaperLaw::square`]),
//! `harmonic-inverse` and `harmonic-newton` (m x m per harmonic) handle any m; the other laws refuse
//! m > 1 at `initialize` ([`crate::Error::SingleChannelLaw`](crate::LawError::SingleChannelLaw)). [`build_square_law`] builds a law for m, D.

mod basic;
mod controller;
mod executor;
mod harmonic;
mod interface;
mod laws;
mod learning_loop;
mod map;
mod sampled_map;
pub(crate) mod spec;
mod standard;

pub use basic::{ModelInverseLaw, NaiveLaw, NoLearning, WithInitialFeedforward};
pub use controller::{LearningController, LearningCore, UpdateMode};
pub use executor::{
    Converged, IterationMetrics, IterationRecord, LoopSettings, MAX_CHANNELS, NoObserver, Observer, RunReport, Stop,
    StopReason,
};
pub use harmonic::{HarmonicInverseLaw, HarmonicInverseSettings, HarmonicNewtonLaw, HarmonicNewtonSettings};
pub use interface::{IterationData, LearningContext, LearningLaw, Probe, UpdateStep};
pub use laws::PaperLaw;
pub use learning_loop::LearningLoop;
pub use map::HarmonicMap;
pub use sampled_map::SampledLearningMap;
pub(crate) use spec::given_samples;
pub use spec::{
    InitialFeedforward, KeyKind, KeyValue, LawDescription, LawKey, LawSpec, LearningGain, NominalMapKind,
    build_square_law,
};
pub use standard::{
    GradientLaw, GradientSettings, ModelFreeLaw, ModelFreeSettings, NormOptimalLaw, NormOptimalSettings, QFilteredLaw,
    QFilteredSettings,
};
