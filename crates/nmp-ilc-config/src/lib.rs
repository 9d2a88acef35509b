//! # nmp-ilc-config
//!
//! The configuration layer of nmp-ilc, shared by the `nmp-ilc` command-line tool and the Python bindings:
//! the config schema and presets ([`config`], [`equations`], [`rig`], [`external`]), resolution and one
//! validation, the [`Setup`] built once, one run of it ([`run()`]) with its histories ([`history`]) and report
//! types ([`report`]; [`names`] maps the results' names before issue 17 to today's), the errors by layer ([`ConfigError`], [`ExternalPlantError`]) and the failure
//! vocabulary with its exit codes ([`Failure`]).
//!
//! The numerics live in the `nmp_ilc` library; this crate reads configs (and the files they name, with one
//! table of size caps: [`files`]), never writes output files, and has no terminal or plotting dependencies.
//!
//! The modules are layered without import cycles (`scripts/module-graph crates/nmp-ilc-config/src` checks):
//! `error`, [`keys`], [`names`] <- `messages` <- `config::schema` <- [`equations`], [`external`] <- `config::setup` <- [`rig`] and
//! the rest of [`config`] <- [`report`] <- `run`.
#![forbid(unsafe_code)]
#![allow(missing_docs)]

pub mod config;
pub mod equations;
mod error;
pub mod external;
mod failure;
pub mod feedforward;
pub mod files;
pub mod history;
pub mod keys;
mod messages;
pub mod names;
pub mod plants;
pub mod report;
pub mod rig;
mod run;

#[cfg(test)]
mod fuzz;

pub use config::Setup;
pub use error::{ConfigError, ExternalPlantError};
pub use failure::Failure;
pub use run::{ExternalPlantRun, PreparedRun, RunOutput, prepare, run};
