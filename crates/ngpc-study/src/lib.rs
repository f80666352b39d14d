//! Studies that run many loops: sweeps (grids, Monte Carlo, shards and their merge),
//! regression baselines (`ngpc check`), the design look-up tables (`ngpc tune`), the
//! benchmarks (`ngpc bench`) and the loop's frequency response (`analyze`).

pub mod analyze;
pub mod bench;
pub mod check;
mod error;
pub mod model;
pub mod run;
pub mod sweep;
pub mod tune;

pub use error::StudyError;
