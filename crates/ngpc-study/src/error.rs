//! Why a run, a job or a study did not do what was asked, in the studies' own terms; what it
//! means for a process (its exit code, a Python exception) is the app layer's to say.

use ngpc_output::OutputError;
use ngpc_scenario::ScenarioError;

/// Why a run, a job or a study did not do what was asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    /// Refused before any work: a request that cannot be done as asked (flags that do not go
    /// together, a baseline or sweep file that is not what it must be, a model the study
    /// cannot treat), with what is allowed.
    #[error("{0}")]
    Refused(String),
    /// Work that was started and failed: a run that diverged or could not be built, a
    /// measurement that could not be taken, a file that could not be written.
    #[error("{0}")]
    Failed(String),
    /// A signal (its number) stopped the work before it was done; what it wrote is said by the
    /// work that stopped.
    #[error("interrupted by {}", crate::signal::signal_name(*.0))]
    Interrupted(i32),
    /// The scenario (or a `--set` on it) was refused.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// An output was refused or could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl StudyError {
    /// "`path`: cannot write: `e`".
    pub fn cannot_write(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        OutputError::cannot_write(path, e).into()
    }

    /// The same error, its message after `prefix` (which file or flag it concerns); a
    /// scenario's refusal stays a refusal.
    pub fn prefixed(self, prefix: &str) -> Self {
        match self {
            StudyError::Refused(m) => StudyError::Refused(format!("{prefix}{m}")),
            StudyError::Failed(m) => StudyError::Failed(format!("{prefix}{m}")),
            StudyError::Interrupted(sig) => StudyError::Interrupted(sig),
            StudyError::Scenario(e) => StudyError::Refused(format!("{prefix}{e}")),
            StudyError::Output(e) => StudyError::Output(e.prefixed(prefix)),
        }
    }
}
