//! The error of a command (a run, a report, a study), with the exit code it should give.

/// Why a command failed, and its exit code: 2 bad input (a scene, an option, a log of another
/// format), 3 the run diverged, 130 interrupted, 1 anything else.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Failure {
    pub code: u8,
    pub message: String,
}

impl Failure {
    /// Bad input: exit code 2.
    pub fn input(m: impl std::fmt::Display) -> Self {
        Failure {
            code: 2,
            message: m.to_string(),
        }
    }

    /// Anything else: exit code 1.
    pub fn other(m: impl std::fmt::Display) -> Self {
        Failure {
            code: 1,
            message: m.to_string(),
        }
    }

    /// The run was interrupted (Ctrl-C, SIGTERM): exit code 130.
    pub fn interrupted() -> Self {
        Failure {
            code: 130,
            message: "interrupted".into(),
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Failure {}

impl From<sph_engine::error::SimError> for Failure {
    fn from(e: sph_engine::error::SimError) -> Self {
        use sph_engine::error::SimError;
        let code = match e {
            SimError::Diverged { .. } => 3,
            SimError::Config { .. } | SimError::Requirement { .. } => 2,
            _ => 1,
        };
        Failure {
            code,
            message: e.to_string(),
        }
    }
}

impl From<sph_engine::scene::SceneError> for Failure {
    fn from(e: sph_engine::scene::SceneError) -> Self {
        Failure::input(e)
    }
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::other(format!("{e:#}"))
    }
}
