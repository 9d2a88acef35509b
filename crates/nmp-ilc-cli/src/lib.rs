//! The `nmp-ilc` tool's layer over the library: the config format, presets, the subcommands, the output
//! folder (CSV, JSON, figures). Shared by the `nmp-ilc` binary and the Python bindings (`crates/nmp-ilc-py`);
//! the documented, stable API is the `nmp_ilc` library.
#![forbid(unsafe_code)]
#![allow(missing_docs)]

pub mod analyze;
pub mod campaigns;
pub mod commands;
pub mod compare;
pub mod config;
pub mod equations;
pub mod external;
#[cfg(test)]
mod fuzz;
pub mod output;
pub mod rig;

/// How a command failed.
#[derive(Debug)]
pub enum Failure {
    /// Bad config, arguments or files: exit 2.
    BadInput(anyhow::Error),
    /// The run diverged or left the design region: exit 3 (results written).
    Diverged(String),
    /// An external plant failed (a bad line, end of file, it exited, no answer in time): exit 4 (results
    /// up to that point are written).
    PlantFailed(String),
    /// Interrupted by Ctrl-C; what was finished is written: exit 130.
    Interrupted,
    /// Anything else (e.g. an output file could not be written): exit 1.
    Other(anyhow::Error),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}
