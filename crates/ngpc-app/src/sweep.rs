//! The request of `ngpc sweep` and Python's `sweep`: the settings parsed, the plants chosen
//! (`crate::plants::for_sweep`), the sweep built; each front end runs it and shows its rows.

use std::path::Path;

use ngpc_sim::plant::PlantKind;
use ngpc_study::run::Interrupt;
use ngpc_study::sweep::{self, Sweep, SweepOutputs};

use crate::Failure;

/// What a front end asks of a sweep.
pub struct Request<'a> {
    /// The scenario file.
    pub scenario: &'a Path,
    /// The `KEY=SPEC` / `KEY~dist(…)` arguments, as `--set` takes them.
    pub settings: &'a [String],
    /// Monte Carlo runs per grid point (0: none).
    pub monte_carlo: usize,
    /// The plants asked for (none: the command's default).
    pub plants: &'a [PlantKind],
    /// This slice `(K, N)` only.
    pub shard: Option<(usize, usize)>,
    /// Threads (0: one per core); the rows do not depend on it.
    pub threads: usize,
    /// What stops it.
    pub interrupt: Interrupt,
    /// What it writes.
    pub outputs: SweepOutputs,
    /// Rows kept in memory (the outputs get every row).
    pub keep_rows: usize,
}

/// The sweep `req` asks for: its settings parsed (the first bad one refused, naming it) and its
/// plants chosen.
pub fn sweep_of(req: Request<'_>) -> Result<Sweep, Failure> {
    let settings = req
        .settings
        .iter()
        .map(|a| sweep::parse_setting(a))
        .collect::<Result<_, _>>()?;
    Ok(Sweep {
        scenario: req.scenario.to_owned(),
        settings,
        monte_carlo: req.monte_carlo,
        plants: crate::plants::for_sweep(req.scenario, req.plants),
        shard: req.shard,
        threads: req.threads,
        interrupt: Some(req.interrupt),
        outputs: req.outputs,
        keep_rows: req.keep_rows,
    })
}
