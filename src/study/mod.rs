//! Studies that run many loops: sweeps (grids, Monte Carlo, shards and their merge),
//! regression baselines (`ngpc check`), the design look-up tables (`ngpc tune`) and the
//! benchmarks (`ngpc bench`).

pub mod analyze;
pub mod bench;
pub mod check;
pub mod model;
pub mod sweep;
pub mod tune;
