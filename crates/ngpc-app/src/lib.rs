//! The app layer: what both front ends, the `ngpc` binary and the Python bindings, call to do a
//! command, so that neither repeats a rule.
//!
//! - [`Failure`]: what a library error means to a process: its exit code (2: bad input;
//!   1: a run or an output that failed; 128 + n: stopped by signal n), decided here and nowhere
//!   else. The library crates say what went wrong in their own terms
//!   ([`ngpc_study::StudyError`], [`ngpc_scenario::ScenarioError`],
//!   [`ngpc_output::OutputError`]) and know no exit code.
//! - [`plants`]: which plants each command runs on when none is asked for, and a plant's name.
//! - [`run`]: the job of `run` and `compare`, and how its runs' failures are told.
//! - [`analyze`]: `ngpc analyze` with its JSON, picture and recording, all written or none.
//! - [`sweep`]: the request of a sweep (its settings, its plants), for both front ends.
//! - [`signals`]: SIGINT and SIGTERM caught for a job; a second one stops the process (128 + n).
//! - [`bench`]: `ngpc bench --rss`, the peak memory of the binary run as a child.
//!
//! The binary parses arguments and prints; the Python module converts values; both call this.
//!
//! ## Its wall
//!
//! Its manifest names the library crates below it, nothing above it: the front ends (the
//! `ngpc` binary's package, the Python module) are out of its reach, so code here that reached
//! up would not compile:
//!
//! ```compile_fail,E0433
//! let _ = ngpc_testbed::app::exit_code;
//! ```

pub mod analyze;
pub mod arm;
pub mod bench;
mod failure;
pub mod plants;
pub mod run;
pub mod signals;
pub mod sweep;

pub use failure::{Failure, exit_code};
