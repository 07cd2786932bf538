//! Errors a simulation run can end with.

use std::path::PathBuf;

/// Why a run stopped early or could not start.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The state became non-physical (NaN, a particle far outside the domain, a density out of
    /// bounds, a time step above the stability bound).
    #[error("diverged at step {step} (t = {time:.6} s), particle id {particle}: {reason}")]
    Diverged {
        step: u64,
        time: f64,
        /// The particle's id ([`ParticleId`](crate::components::ParticleId)).
        particle: u64,
        reason: String,
    },
    /// A plugin or system added to a scene that lacks what it needs (another plugin, a
    /// resource, an order): see [`crate::requirements`].
    #[error("{who} needs {needs}")]
    Requirement { who: String, needs: String },
    /// A setting that cannot work, named by its field.
    #[error("invalid setting `{field}`: {message}")]
    Config { field: String, message: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("MCAP log {path}: {message}")]
    Log { path: PathBuf, message: String },
}

impl SimError {
    pub fn config(field: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::Config {
            field: field.into(),
            message: message.into(),
        }
    }
}

pub type SimResult<T> = Result<T, SimError>;
