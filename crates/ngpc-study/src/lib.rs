//! Runs and the studies that run many loops: a run per (plant, controller) and the job of
//! `ngpc run` / `compare` ([`run`]), sweeps (grids, Monte Carlo, shards and their merge),
//! regression baselines (`ngpc check`), the design look-up tables (`ngpc tune`), the in-process
//! benchmarks (`ngpc bench`), `ngpc model` and the loop's frequency response (`analyze`).
//!
//! ## Its wall
//!
//! Its manifest names the crates below it, nothing above it: the app layer (which alone
//! knows exit codes) is out of its reach, so code here that reached up would not compile:
//!
//! ```compile_fail,E0433
//! let _ = ngpc_app::exit_code;
//! ```

pub mod analyze;
pub mod arm;
pub mod arm_analyze;
pub mod arm_bench;
pub mod bench;
pub mod check;
mod error;
pub mod model;
pub mod run;
mod signal;
pub mod subject;
pub mod sweep;
pub mod tune;

pub use error::StudyError;
pub use subject::Subject;
