//! `ngpc run` on an arm scenario: the plants chosen, every run, the outputs written all or
//! none, and how its failures and interrupts are told.

use std::path::{Path, PathBuf};

use ngpc_scenario::arm::{ArmScenario, is_arm};
use ngpc_sim::plant::PlantKind;
use ngpc_study::arm::{self, ArmDone, ArmOutputs};
use ngpc_study::run::{Interrupt, file_name_for};

use crate::Failure;

/// Whether the file at `path` is an arm scenario (`[model] kind = "rigid-chain"`). Only a
/// regular file is looked into: a FIFO or a device can be read once, and its one reading is
/// the scenario reader's (which then says what it is); a file that cannot be read is not an
/// arm scenario either (its reader says why).
pub fn is_arm_file(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| m.is_file())
        && ngpc_scenario::read_file(path).is_ok_and(|t| is_arm(&t))
}

/// What a front end asks of an arm job.
pub struct ArmRequest {
    /// The plants (default: the engine).
    pub plants: Vec<PlantKind>,
    /// Only these controller labels (empty: all).
    pub only: Vec<String>,
    /// Instead of the scenario's duration, s.
    pub duration_s: Option<f64>,
    /// The recording's path (`None`: `recordings/<scenario>.rrd`), unless `no_recording`.
    pub recording: Option<PathBuf>,
    /// Write no recording.
    pub no_recording: bool,
    /// The CSV.
    pub csv: Option<PathBuf>,
    /// The summary JSON.
    pub summary: Option<PathBuf>,
    /// The picture.
    pub plot: Option<PathBuf>,
    /// What stops it.
    pub interrupt: Interrupt,
    /// Keep every run's rows (Python hands them back; the CLI does not).
    pub keep_traces: bool,
}

/// What the job did and where its recording went.
pub struct ArmFinished {
    /// The runs.
    pub done: ArmDone,
    /// The recording written, if one was.
    pub recording: Option<PathBuf>,
}

/// Runs the job and writes its outputs.
pub fn execute(sc: &ArmScenario, req: ArmRequest) -> Result<ArmFinished, Failure> {
    let plants = if req.plants.is_empty() {
        vec![PlantKind::Engine]
    } else {
        crate::plants::once(req.plants.iter().copied())
    };
    let recording = (!req.no_recording).then(|| {
        req.recording.clone().unwrap_or_else(|| {
            PathBuf::from("recordings").join(format!("{}.rrd", file_name_for(&sc.name)))
        })
    });
    let outputs = ArmOutputs {
        recording: recording.clone(),
        csv: req.csv,
        summary: req.summary,
        plot: req.plot,
    };
    let done = arm::execute(
        sc,
        &arm::ArmJobRequest {
            plants: &plants,
            only: &req.only,
            duration_s: req.duration_s,
            stop: Some(req.interrupt.token()),
            outputs: &outputs,
            keep_traces: req.keep_traces,
        },
    )?;
    Ok(ArmFinished { done, recording })
}
