//! The job of `ngpc run` on an arm scenario: each controller on each plant asked for (the
//! rapier multibody chain, the RK4 model plant), their traces, and the outputs written all or
//! none.

use std::path::PathBuf;
use std::sync::atomic::AtomicUsize;

use ngpc_core::arm::ArmController;
use ngpc_output::arm::{self as out, ArmRun};
use ngpc_scenario::arm::ArmScenario;
use ngpc_sim::LoopMode;
use ngpc_sim::arm::{ArmJob, ArmModelConfig, ArmModelPlant, ArmTrace, run_arm, run_arm_continuous};
use ngpc_sim::plant::PlantKind;
use ngpc_sim::plant::arm_engine::{ArmEngine, ArmEngineConfig};

use crate::StudyError;

/// The 3D scene's frame period in simulated s, as the slider's.
pub const FRAME_PERIOD_S: f64 = 0.01;

/// What an arm job writes.
#[derive(Clone, Debug, Default)]
pub struct ArmOutputs {
    /// The recording (`None`: none).
    pub recording: Option<PathBuf>,
    /// The CSV.
    pub csv: Option<PathBuf>,
    /// The summary JSON.
    pub summary: Option<PathBuf>,
}

/// One finished run.
pub struct ArmResult {
    /// The controller's label.
    pub label: String,
    /// The plant.
    pub plant: PlantKind,
    /// What it left.
    pub trace: ArmTrace,
}

/// What an arm job did.
pub struct ArmDone {
    /// The runs that ran, in order (plant, then controller).
    pub runs: Vec<ArmResult>,
    /// The runs that failed, told.
    pub failures: Vec<String>,
    /// The signal that stopped the job, if one did.
    pub interrupted: Option<usize>,
}

/// The engine plant of the scenario.
pub fn engine_plant(sc: &ArmScenario) -> Result<ArmEngine, StudyError> {
    let cfg = ArmEngineConfig {
        step_s: sc.step_s,
        friction: sc.friction,
        damping: sc.damping,
        limits: sc.limits,
        q0: sc.start,
        ..ArmEngineConfig::default()
    };
    let mut e = ArmEngine::new(&sc.spec, cfg).map_err(|m| {
        StudyError::Failed(format!("{}: the engine plant: {m}", sc.source.display()))
    })?;
    if let (Some((at, _)), Some(p)) = (sc.picked_up, &sc.payload) {
        let body = sc
            .spec
            .joints
            .iter()
            .position(|j| j.link == p.link)
            .unwrap_or(0);
        e.pick_up(at, body, p.mass_kg, p.com_m);
    }
    Ok(e)
}

/// The model plant of the scenario: its true chain, the URDF's damping when on.
pub fn model_plant(sc: &ArmScenario) -> ArmModelPlant {
    let mut cfg = ArmModelConfig::at_rest(sc.start);
    cfg.step_s = sc.step_s;
    for (i, j) in sc.spec.joints.iter().enumerate() {
        cfg.effort[i] = j.effort;
        if sc.damping {
            cfg.damping[i] = j.damping;
        }
    }
    cfg.payload = sc.picked_up;
    ArmModelPlant::new(sc.plant_chain, cfg)
}

/// Runs every controller (or those labelled in `only`) on each of `plants` for `duration_s`
/// (the scenario's when `None`), keeping what `keep` says.
pub fn run_all(
    sc: &ArmScenario,
    plants: &[PlantKind],
    only: &[String],
    duration_s: Option<f64>,
    stop: Option<&AtomicUsize>,
) -> Result<ArmDone, StudyError> {
    if let Some(l) = only
        .iter()
        .find(|l| !sc.controllers.iter().any(|c| &c.label == *l))
    {
        let labels: Vec<&str> = sc.controllers.iter().map(|c| c.label.as_str()).collect();
        return Err(StudyError::Refused(format!(
            "--controller {l}: the scenario has no controller labelled so; it has {}",
            labels.join(", ")
        )));
    }
    let mut done = ArmDone {
        runs: Vec::new(),
        failures: Vec::new(),
        interrupted: None,
    };
    let duration = duration_s.unwrap_or(sc.duration_s);
    for &plant in plants {
        for c in sc
            .controllers
            .iter()
            .filter(|c| only.is_empty() || only.contains(&c.label))
        {
            let mut ctrl = ArmController::new(sc.nominal, c.form, c.design)
                .map_err(|e| StudyError::Failed(format!("{}: {e}", c.label)))?;
            let period = sc.step_s * sc.period_steps as f64;
            let job = ArmJob {
                references: &sc.references,
                loads: &sc.loads,
                nominal: &sc.nominal,
                period_steps: sc.period_steps,
                duration_s: duration,
                mode: if plant == PlantKind::Model {
                    sc.model_loop
                } else {
                    LoopMode::Sampled
                },
                keep_trace: true,
                poses_every: ((FRAME_PERIOD_S / period).round() as usize).max(1),
                stop,
            };
            let result = match (plant, job.mode) {
                (PlantKind::Engine, _) => {
                    let mut p = engine_plant(sc)?;
                    run_arm(&mut p, &mut ctrl, &job)
                }
                (PlantKind::Model, LoopMode::Continuous) => {
                    run_arm_continuous(&mut model_plant(sc), &mut ctrl, &job)
                }
                (PlantKind::Model, LoopMode::Sampled) => {
                    run_arm(&mut model_plant(sc), &mut ctrl, &job)
                }
            };
            match result {
                Ok(trace) => {
                    let stopped = trace.interrupted;
                    done.runs.push(ArmResult {
                        label: c.label.clone(),
                        plant,
                        trace,
                    });
                    if stopped.is_some() {
                        done.interrupted = stopped;
                        return Ok(done);
                    }
                }
                Err(e) => done
                    .failures
                    .push(format!("{} on the {plant} plant: {e}", c.label)),
            }
        }
    }
    Ok(done)
}

/// Writes the outputs of `done`, every one or none.
pub fn write_outputs(
    sc: &ArmScenario,
    done: &ArmDone,
    outputs: &ArmOutputs,
) -> Result<(), StudyError> {
    let runs: Vec<ArmRun<'_>> = done
        .runs
        .iter()
        .map(|r| ArmRun {
            label: &r.label,
            plant: r.plant,
            trace: &r.trace,
        })
        .collect();
    let mut targets = Vec::new();
    if let Some(p) = &outputs.csv {
        targets.push(out::write_csv(p, sc, &runs)?);
    }
    if let Some(p) = &outputs.summary {
        targets.push(out::write_summary(p, sc, &runs)?);
    }
    if let Some(p) = &outputs.recording {
        targets.push(out::write_recording(p, sc, &runs)?);
    }
    ngpc_output::atomic::commit_all(targets)?;
    Ok(())
}
