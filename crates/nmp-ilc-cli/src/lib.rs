//! The `nmp-ilc` tool's layer over the configuration crate: the subcommands and the output folder (CSV,
//! JSON, figures). The documented, stable API is the `nmp_ilc` library; the config format, presets, runs and
//! report types are `nmp_ilc_config`'s, shared with the Python bindings.
#![forbid(unsafe_code)]
#![allow(missing_docs)]

pub mod analyze;
pub mod campaigns;
pub mod commands;
pub mod compare;
pub mod output;

pub use nmp_ilc_config::Failure;
