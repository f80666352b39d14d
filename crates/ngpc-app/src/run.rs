//! The job of `run` and `compare`: the scenario's runs on the plants chosen, with its outputs,
//! and how its failures are told.

use ngpc_scenario::Scenario;
use ngpc_sim::plant::PlantKind;
use ngpc_study::run::{self, Done, Interrupt, Job, Outputs, Status};

use crate::Failure;

/// What a front end asks of a job of runs.
pub struct Request {
    /// The plants ([`crate::plants`] has each command's default).
    pub plants: Vec<PlantKind>,
    /// Only the controllers with these labels (empty: all).
    pub only: Vec<String>,
    /// The duration instead of the scenario's, in s.
    pub duration_s: Option<f64>,
    /// What it writes.
    pub outputs: Outputs,
    /// What stops it (a signal handler, or Ctrl-C seen by Python).
    pub interrupt: Interrupt,
    /// Threads (0: one per core); the results do not depend on it.
    pub threads: usize,
    /// Keep every run's trace in [`Done::runs`] (Python hands them back; the CLI does not).
    pub keep_traces: bool,
}

/// Runs the job: the outputs planned before any work, every run, the outputs committed.
pub fn execute(sc: &Scenario, req: Request) -> Result<Done, Failure> {
    let job = Job {
        plants: req.plants,
        only: req.only,
        duration_s: req.duration_s,
        outputs: req.outputs,
        interrupt: Some(req.interrupt),
        threads: req.threads,
        coarse_step_fails_runs: false,
        keep_traces: req.keep_traces,
    };
    Ok(run::execute(sc, &job)?)
}

/// The runs that failed, told in one line (`None`: none did).
pub fn failures(done: &Done) -> Option<String> {
    let all: Vec<String> = done.failures.iter().map(|e| e.to_string()).collect();
    (!all.is_empty()).then(|| all.join("; "))
}

/// The simulated time the interrupted runs reached, in s (the runs not started count 0).
pub fn interrupted_at_s(done: &Done) -> f64 {
    done.summaries
        .iter()
        .filter(|s| s.status == Status::Interrupted)
        .map(|s| s.sim_time_s)
        .fold(0.0, f64::max)
}
