//! # nmp-ilc
//!
//! Exact asymptotic output tracking of non-minimum-phase nonlinear systems by iterative learning control
//! with periodic stable inversion (N. G. Kim, 2022), for the inverted pendulum on a cart and any plant that
//! fits the same normal form.
//!
//! The pieces, each in its module:
//! - [`plant`]: the true plant, eq. (2), with input disturbance and friction (Fig. 9);
//! - [`normal_form`]: output redefinition (4), transforms (5), linearization (7)-(8);
//! - [`design`]: state feedback K (15), closed loop A_c (16b);
//! - [`inversion`]: periodic stable inversion (21)/(30);
//! - [`model_inverse`]: exact periodic inversion (18) of the nominal model;
//! - [`reference`](mod@reference): periodic references with analytic derivatives;
//! - [`simulation`]: the sampled closed loop, RK4 with the input held between samples;
//! - [`sampled`]: the two sides of a sampled loop (controller side, plant side), as a rig sees them;
//! - [`learning`]: learning laws and Algorithm 1 as a state machine ([`LearningCore`]), driven by whole
//!   periods ([`LearningLoop`]) or one measurement at a time (the step API, [`LearningController`]);
//! - [`rig`]: what a real rig does to the signals (delay, quantization, noise, differenced rates, input limit);
//! - [`experiment`]: the paper's experiments as data;
//! - [`linear`]: the closed-form design for any controllable square linearization, m inputs and m outputs
//!   (normal form, decoupling matrix, feedback, vector stable inversion, sampled learning map);
//! - [`system`]: any plant from its equations, single-input or square (m inputs, m tracked outputs; a Rust
//!   trait or the text format of [`expr`]),
//!   exact linearization and Lie derivatives, the general controller, closed loop and experiment;
//! - [`scalar`], [`expr`]: the scalar types (f64, Taylor jets) and the expression compiler behind them.
//!
//! The numerics never touch files: observers receive the records.
//!
//! ## Quick start
//! ```
//! use nmp_ilc::*;
//! use nalgebra::Vector4;
//! let sigma = CartPoleParameters::PAPER;
//! let plant = CartPole::new(sigma, InputDisturbance::NONE, Friction::NONE)?;
//! let controller = StateFeedbackController::new(CartPoleNormalForm::new(sigma, 10.0)?, 10.0)?;
//! let design = *controller.feedback();
//! let reference = PeriodicReference::new(ReferenceShape::SCurve, 2.0, 0.1, 0.5)?;
//! let z0 = Vector4::new(0.13, -0.13, -0.1, 0.2);
//! let sim = ClosedLoopSimulation::new(plant, controller, &reference, z0, SimulationSettings::default())?;
//! let settings = LoopSettings { iterations: 5, ..LoopSettings::default() };
//! let mut ilc = LearningLoop::new(sim, design.inversion(), PaperLaw::new(-8.0)?, (design.b0(), design.rho()), settings)?;
//! let report = ilc.run(&mut NoObserver);
//! assert!(!report.diverged());
//! assert!(report.iterations[4].xe_rms_m < report.iterations[0].xe_rms_m);
//! # Ok::<(), nmp_ilc::Error>(())
//! ```
#![forbid(unsafe_code)]
// `missing_docs` and `clippy::float_cmp` are denied for both crates in the workspace `Cargo.toml`.

pub mod campaign;
pub mod design;
mod error;
pub mod experiment;
pub mod expr;
pub mod inversion;
pub mod learning;
pub mod linear;
pub mod model_inverse;
pub mod normal_form;
pub mod plant;
pub mod reference;
pub mod rig;
pub mod sampled;
pub mod scalar;
pub mod simulation;
pub mod system;

pub use design::{StateFeedback, StateFeedbackController};
pub use error::{Error, Result, short_number};
pub use experiment::{CartPoleExperiment, ControllerSpec, PlantSpec, ReferenceSpec, SimulationSpec};
pub use expr::{ExprError, Program};
pub use inversion::{PeriodicStableInversion, StableInversion};
pub use learning::{
    Converged, GradientLaw, GradientSettings, HarmonicInverseLaw, HarmonicInverseSettings, HarmonicNewtonLaw,
    HarmonicNewtonSettings, InitialFeedforward, IterationData, IterationMetrics, IterationRecord, KeyKind, KeyValue,
    LawDescription, LawKey, LawSpec, LearningContext, LearningController, LearningCore, LearningGain, LearningLaw,
    LearningLoop, LoopSettings, MAX_CHANNELS, ModelFreeLaw, ModelFreeSettings, ModelInverseLaw, NaiveLaw, NoLearning,
    NoObserver, NominalMap, NominalMapKind, NominalPlantMap, NormOptimalLaw, NormOptimalSettings, Observer, PaperLaw,
    Probe, QFilteredLaw, QFilteredSettings, RunReport, SampledLearningMap, Stop, StopReason, UpdateMode, UpdateStep,
    WithInitialFeedforward, build_square_law,
};
pub use linear::{
    Contraction, DesignSpec, LinearDesign, LinearNormalForm, SampledMap, SquareDesignSpec, VectorStableInversion,
    ZeroDynamicsSplit, relative_degree, relative_degrees,
};
pub use model_inverse::{HoldRule, ModelInverse, ModelInverseSettings};
/// The matrix type of the square designs (decoupling matrix, gains), re-exported from nalgebra.
pub use nalgebra::DMatrix;
pub use normal_form::{CartPoleBlocks, CartPoleNormalForm, NormalForm, NormalFormLinearization};
pub use plant::{
    CartPole, CartPoleParameters, CoulombContact, CoulombMode, CoulombState, Friction, FrictionModel, InputDisturbance,
    Plant, switched_coulomb_step,
};
pub use reference::{OutputReference, PeriodicReference, ReferenceSample, ReferenceShape};
pub use sampled::{Sample, SampledController, SampledPlant, SimulatedPlant};
pub use scalar::{Dual, JET_CAPACITY, Jet, Scalar};
pub use simulation::{
    ClosedLoopSimulation, MAX_SUBSTEPS, PeriodRecord, RepetitiveProcess, SampledStateFeedback, SimulationSettings,
    rk4_step, samples_per_period,
};
pub use system::{
    CartPoleModel, EquationsForm, EquationsPlant, EquationsSpec, GeneralClosedLoop, GeneralController,
    GeneralExperiment, Linearization, OutputDerivatives, SmoothPlant, Workspace, linearize, linearize_at,
};
