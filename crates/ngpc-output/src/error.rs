//! Why an output could not be planned, written or read back.

/// Why an output failed, in the outputs' own terms; what it means for a process (its exit code)
/// is the app layer's to say (`ngpc_app::exit_code`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OutputError {
    /// Refused before anything is written: outputs that collide or whose place cannot hold
    /// them (a folder where a file goes), an extension not known, nothing to draw, or a file to
    /// read back (a CSV to plot, a sweep's rows) that is not what it must be.
    #[error("{0}")]
    Refused(String),
    /// A file, folder or stream that could not be written or committed, or a recording the
    /// recorder could not make.
    #[error("{0}")]
    Write(String),
}

impl OutputError {
    /// The same error, its message after `prefix` (which output or file it concerns).
    pub fn prefixed(self, prefix: &str) -> Self {
        match self {
            OutputError::Refused(m) => OutputError::Refused(format!("{prefix}{m}")),
            OutputError::Write(m) => OutputError::Write(format!("{prefix}{m}")),
        }
    }

    /// "`path`: cannot write: `e`".
    pub fn cannot_write(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        OutputError::Write(format!("{}: cannot write: {e}", path.display()))
    }
}
