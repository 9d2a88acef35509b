//! # nmp-ilc
//!
//! Exact asymptotic output tracking of non-minimum-phase nonlinear systems by iterative learning control
//! with periodic stable inversion (N. G. Kim, 2022): the paper's inverted pendulum on a cart, and any square
//! plant (m inputs, m tracked outputs) given by its equations, on one path.
//!
//! The pieces, each in its module:
//! - [`system`]: the plant trait ([`SmoothPlant`]), any plant from its equations (a Rust trait or the text
//!   format of [`expr`]), exact linearization and Lie derivatives, the general controller, the closed loop
//!   and the experiment ([`GeneralExperiment`]): the one stack every run goes through;
//! - [`linear`]: the closed-form design for any controllable square linearization (normal form, decoupling
//!   matrix, feedback, vector stable inversion, sampled learning map);
//! - [`plant`]: the paper's true plant, eq. (2), with input disturbance and friction (Fig. 9), and exact
//!   Coulomb friction as a switched system;
//! - [`normal_form`], [`design`], [`inversion`], [`model_inverse`]: the paper's closed forms (output
//!   redefinition (4), transforms (5), linearization (7)-(8), K (15), inversion (21), the exact inverse (18)):
//!   the oracles the general path is tested against, and the cart-pole model's coordinates;
//! - [`reference`](mod@reference): periodic references with analytic derivatives;
//! - [`simulation`], [`sampled`]: the sampled loop's parts (one period, its record; the controller side and
//!   the plant side, as a rig sees them);
//! - [`learning`]: learning laws and Algorithm 1 as a state machine ([`LearningCore`]), driven by whole
//!   periods ([`LearningLoop`]) or one measurement at a time (the step API, [`LearningController`]);
//! - [`rig`]: what a real rig does to the signals (delay, quantization, noise, differenced rates, input limit);
//! - [`experiment`]: the paper's experiments as data ([`CartPoleExperiment::general`] puts them on the path);
//! - [`scalar`], [`expr`]: the scalar types (f64, Taylor jets, duals) and the expression compiler behind them.
//!
//! The numerics never touch files: observers receive the records.
//!
//! ## Quick start
//! ```
//! use nmp_ilc::*;
//! let sigma = CartPoleParameters::PAPER;
//! let plant = CartPole::new(sigma, InputDisturbance::NONE, Friction::NONE)?;
//! // The nominal cart-pole in the paper's coordinates: the general design gives K of (15).
//! let model = CartPoleModel::new(sigma, 10.0)?;
//! let mut experiment = GeneralExperiment::paper_with(plant, model, vec![0.13, -0.13, -0.1, 0.2]);
//! experiment.simulation.iterations = 5;
//! let report = experiment.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver)?;
//! assert!(!report.diverged());
//! assert!(report.iterations[4].error_rms < report.iterations[0].error_rms);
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

pub use design::StateFeedback;
pub use error::{DesignError, EquationsError, Error, InputError, LawError, PlantError, Result, RunError, short_number};
pub use experiment::{CartPoleExperiment, ControllerSpec, PlantSpec, ReferenceSpec, SimulationSpec};
pub use expr::{ExprError, Program};
pub use inversion::{PeriodicStableInversion, StableInversion};
pub use learning::{
    Converged, GradientLaw, GradientSettings, HarmonicInverseLaw, HarmonicInverseSettings, HarmonicMap,
    HarmonicNewtonLaw, HarmonicNewtonSettings, InitialFeedforward, IterationData, IterationMetrics, IterationRecord,
    KeyKind, KeyValue, LawDescription, LawKey, LawSpec, LearningContext, LearningController, LearningCore,
    LearningGain, LearningLaw, LearningLoop, LoopSettings, MAX_CHANNELS, ModelFreeLaw, ModelFreeSettings,
    ModelInverseLaw, NaiveLaw, NoLearning, NoObserver, NominalMapKind, NormOptimalLaw, NormOptimalSettings, Observer,
    PaperLaw, Probe, QFilteredLaw, QFilteredSettings, RunReport, SampledLearningMap, Stop, StopReason, UpdateMode,
    UpdateStep, WithInitialFeedforward, build_square_law,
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
pub use sampled::{Sample, SampledController, SampledPlant};
pub use scalar::{Dual, JET_CAPACITY, Jet, Scalar};
pub use simulation::{MAX_SUBSTEPS, PeriodRecord, RepetitiveProcess, SimulationSettings, rk4_step, samples_per_period};
pub use system::{
    CartPoleModel, EquationsForm, EquationsPlant, EquationsSpec, GeneralClosedLoop, GeneralController,
    GeneralExperiment, Linearization, OutputDerivatives, SmoothPlant, Workspace, linearize, linearize_at,
};

// The book's Rust examples (docs/book) are doctests of this crate: `cargo test --doc -p nmp-ilc` compiles and
// runs every ```rust block of these chapters and of the README.
/// The README's Rust example.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeExamples;
/// The book's chapter "The library".
#[cfg(doctest)]
#[doc = include_str!("../../../docs/book/src/library.md")]
pub struct BookLibraryChapter;
/// The book's chapter "The step API".
#[cfg(doctest)]
#[doc = include_str!("../../../docs/book/src/step-api.md")]
pub struct BookStepApiChapter;
