//! Studies that run many loops: sweeps (grids, Monte Carlo, shards and their merge),
//! regression baselines (`ngpc check`) and the design look-up tables (`ngpc tune`).

pub mod check;
pub mod sweep;
pub mod tune;
