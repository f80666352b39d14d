//! What a job leaves behind, each output behind the one [`Output`] trait: the summary JSON,
//! the CSV, the Rerun recording, the picture; with the outputs' error type ([`OutputError`])
//! and the atomic files they are written through.
//!
//! An output plans its target before any run ([`Output::plan`]), gives each run a row sink
//! that sees the rows while the run runs ([`Output::sink`]), gets the sink back with the run's
//! summary row when the run has ended ([`Output::collect`]), and writes what is left into its
//! target ([`Output::finish`]); the job commits every target only when every output has
//! finished ([`Output::into_target`], [`atomic::commit_all`]), so a job leaves all of its outputs
//! or none, a failing rename putting back the ones before it. A new output is
//! a file implementing the trait and a flag that asks for it (a field of the job's `Outputs`,
//! which lists it).
//!
//! ## Its wall
//!
//! Its manifest names the crates below it, the recorder (rerun) and the plotting crates,
//! nothing above it: the studies and the app layer are out of its reach, so code here that
//! reached up would not compile:
//!
//! ```compile_fail,E0433
//! let _ = ngpc_study::run::signal_name(2);
//! ```

pub mod arm;
pub mod atomic;
pub mod csv;
mod error;
pub mod plot;
pub mod recording;
pub mod style;
mod summary;

pub use error::OutputError;
pub use summary::{Status, Summary, SummaryJson};

use std::any::Any;
use std::path::Path;

use ngpc_scenario::Scenario;
use ngpc_sim::plant::PlantKind;
use ngpc_sim::signals::{RowSink, RunInfo};

/// Rows per batch the outputs receive from a run while it runs (the recording thread's batch).
pub const BATCH_ROWS: usize = 4096;

/// What an output needs to know of a run (finished or not).
#[derive(Clone, Debug, PartialEq)]
pub struct RunDesc {
    /// Its position in the job (its colour and lane in the recording).
    pub index: usize,
    /// The plant.
    pub plant: PlantKind,
    /// The controller's label.
    pub label: String,
    /// Which signals it has.
    pub info: RunInfo,
}

/// A run's row sink of one output: it goes with the run (to a worker thread) and comes back
/// to its output in [`Output::collect`].
pub trait RunSink: RowSink + Send {
    /// The sink as [`Any`], for its output to take back its own type.
    fn into_any(self: Box<Self>) -> Box<dyn Any>;
}

impl<T: RowSink + Send + 'static> RunSink for T {
    fn into_any(self: Box<Self>) -> Box<dyn Any> {
        self
    }
}

/// Takes back a sink an output gave out as its own type `T`.
pub fn sink_as<T: 'static>(sink: Option<Box<dyn RunSink>>) -> Option<T> {
    sink.and_then(|s| s.into_any().downcast::<T>().ok())
        .map(|b| *b)
}

/// One output of a job (see the module's documentation for its life).
pub trait Output {
    /// The file it writes, named as the user named it (`--csv`, `the recording`): checked
    /// distinct from every other output's and from the inputs before any target is planned.
    fn file(&self) -> Option<(&str, &Path)>;
    /// Plans its target before any run (a temporary file beside the file, opened); `runs`
    /// are every run the job will make, in order.
    fn plan(&mut self, sc: &Scenario, runs: &[RunDesc]) -> Result<(), OutputError>;
    /// The row sink of one run (`None`: this output does not need the rows).
    fn sink(&mut self, _run: &RunDesc) -> Result<Option<Box<dyn RunSink>>, OutputError> {
        Ok(None)
    }
    /// A run has ended, or was skipped (`row.status` says which): its summary row, and its
    /// sink back.
    fn collect(&mut self, run: &RunDesc, row: &Summary, sink: Option<Box<dyn RunSink>>);
    /// Writes what is left into the target; an error fails the job and nothing is committed.
    fn finish(&mut self) -> Result<(), OutputError>;
    /// Its target, to be renamed into place with every other output's, all or none
    /// ([`atomic::commit_all`], once every output of the job has finished; `None`: it wrote
    /// no file).
    fn into_target(self: Box<Self>) -> Option<atomic::Target>;
}
