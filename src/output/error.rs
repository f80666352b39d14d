//! Why a job failed, with the exit code it means.

/// Why a job (or an output) failed, with the exit code it means.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Failure {
    /// Bad input: usage, scenario, URDF, outputs that collide (exit 2).
    #[error("{0}")]
    BadInput(String),
    /// A run that failed, or an output that could not be written (exit 1).
    #[error("{0}")]
    Failed(String),
}

impl Failure {
    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Failed(_) => 1,
        }
    }

    /// "`path`: cannot write: `e`" (exit 1).
    pub fn cannot_write(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        Failure::Failed(format!("{}: cannot write: {e}", path.display()))
    }
}
