//! [`Failure`]: how a command failed, the one vocabulary and exit-code map of every front end (re-exported
//! at the crate's root).

use crate::error::{ConfigError, ExternalPlantError};

/// How a command failed: the same vocabulary and exit codes for every front end.
#[derive(Debug)]
pub enum Failure {
    /// Bad config, arguments or files: exit 2.
    BadInput(anyhow::Error),
    /// The run diverged or left the design region: exit 3 (results written).
    Diverged(String),
    /// An external plant failed (a bad line, end of file, it exited, no answer in time): exit 4 (results
    /// up to that point are written).
    PlantFailed(String),
    /// Interrupted by a signal; what was finished is written: exit 130.
    Interrupted,
    /// Anything else (e.g. an output file could not be written): exit 1.
    Other(anyhow::Error),
}

impl Failure {
    /// The process exit code of this failure (0 is success, not a failure).
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Other(_) => 1,
            Failure::BadInput(_) => 2,
            Failure::Diverged(_) => 3,
            Failure::PlantFailed(_) => 4,
            Failure::Interrupted => 130,
        }
    }
}

/// A configuration error is bad input (exit 2); an external plant's error goes by [`ExternalPlantError`]'s
/// map.
impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        match e {
            ConfigError::External(e) => e.into(),
            other => Failure::BadInput(other.into()),
        }
    }
}

/// An external plant's spec refused is bad input (exit 2); a plant that could not be started is a plant
/// failure (exit 4: nothing was run).
impl From<ExternalPlantError> for Failure {
    fn from(e: ExternalPlantError) -> Self {
        match e {
            ExternalPlantError::NotStarted(_) => {
                Failure::PlantFailed(format!("{e} (nothing was run; no results written)"))
            }
            spec => Failure::BadInput(spec.into()),
        }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::BadInput(e) | Failure::Other(e) => write!(f, "{e:#}"),
            Failure::Diverged(m) | Failure::PlantFailed(m) => f.write_str(m),
            Failure::Interrupted => f.write_str("interrupted"),
        }
    }
}
