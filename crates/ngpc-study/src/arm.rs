//! The job of `ngpc run` on an arm scenario: each controller on each plant asked for (the
//! rapier multibody chain, the RK4 model plant), their traces, and the outputs written all or
//! none.

use std::path::PathBuf;
use std::sync::atomic::AtomicUsize;

use ngpc_core::arm::ArmController;
use ngpc_output::arm::{ArmRun, ArmWriter, RunTag};
use ngpc_scenario::arm::ArmScenario;
use ngpc_sim::LoopMode;
use ngpc_sim::arm::{
    ArmJob, ArmModelConfig, ArmModelPlant, ArmRow, ArmRunError, ArmSink, ArmTrace, Poses, run_arm,
    run_arm_continuous,
};
use ngpc_sim::plant::PlantKind;
use ngpc_sim::plant::arm_engine::{ArmEngine, ArmEngineConfig};

use crate::StudyError;
use ngpc_output::{Status, Summary};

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
    /// The picture (PNG or SVG): one row per joint.
    pub plot: Option<PathBuf>,
}

/// One finished run.
pub struct ArmResult {
    /// The controller's label.
    pub label: String,
    /// The plant.
    pub plant: PlantKind,
    /// What it left.
    pub trace: ArmTrace,
    /// Its wall-clock time, s.
    pub wall_s: f64,
}

/// A run that did not finish.
#[derive(Clone, Debug)]
pub struct ArmFailure {
    /// The controller's label.
    pub label: String,
    /// The plant.
    pub plant: PlantKind,
    /// Whether its state left the finite numbers (else it failed otherwise: a nominal M that
    /// did not factor).
    pub diverged: bool,
    /// What happened, told.
    pub message: String,
}

impl ArmFailure {
    /// `diverged` or `failed`, as a slider run's status says it.
    pub fn status(&self) -> &'static str {
        if self.diverged { "diverged" } else { "failed" }
    }
}

impl std::fmt::Display for ArmFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// What an arm job did.
pub struct ArmDone {
    /// What the job warns of (a plant that leaves out what the scenario asks).
    pub warnings: Vec<String>,
    /// The runs that ran, in order (plant, then controller).
    pub runs: Vec<ArmResult>,
    /// The runs that failed.
    pub failures: Vec<ArmFailure>,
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
        pgs_iterations: sc.solver_passes,
        ..ArmEngineConfig::default()
    };
    let mut e = ArmEngine::new(&sc.spec, cfg).map_err(|m| {
        StudyError::Failed(format!("{}: the engine plant: {m}", sc.source.display()))
    })?;
    // A payload from the start is picked up before the first step.
    if let Some(p) = &sc.payload {
        let body = sc
            .spec
            .joints
            .iter()
            .position(|j| j.link == p.link)
            .unwrap_or(0);
        e.pick_up(p.at_s, body, p.mass_kg, p.com_m);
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

/// The largest h·λ of a decay ẋ = −λx that classical RK4 integrates stably (its stability
/// region meets the negative real axis at −2.785).
pub const RK4_DECAY_LIMIT: f64 = 2.785;

/// The model plant integrates joint damping explicitly: joint i's decay rate b_i/M_ii(q0) times
/// the step must stay inside RK4's stability limit, else the plant (not the controller)
/// diverges. Refused before any run, naming the joint and the step that fits (the engine plant
/// treats damping implicitly and needs none).
fn model_step_fits(sc: &ArmScenario) -> Result<(), StudyError> {
    if !sc.damping {
        return Ok(());
    }
    let m = sc.plant_chain.mass_matrix(&sc.start);
    for (i, j) in sc.spec.joints.iter().enumerate() {
        let rate = j.damping / m[i][i];
        if sc.step_s * rate > RK4_DECAY_LIMIT {
            return Err(StudyError::Refused(format!(
                "{}: the model plant cannot run this arm at timing.step_s = {} s: joint `{}`'s \
                 damping {} against its inertia M = {} at the start pose decays at {} /s, \
                 and RK4 is stable only up to h·rate = {RK4_DECAY_LIMIT}: use timing.step_s <= \
                 {} s, `[plant] damping = false`, or the engine plant alone (it treats \
                 damping implicitly)",
                sc.source.display(),
                ngpc_sim::input::Num(sc.step_s),
                j.name,
                ngpc_sim::input::Num(j.damping),
                ngpc_sim::input::Sig::new(m[i][i]),
                ngpc_sim::input::Sig::new(rate),
                // Rounded down: a step it suggests keeps the bound.
                ngpc_sim::input::Num(ngpc_sim::numbers::floor_sig(RK4_DECAY_LIMIT / rate, 3))
            )));
        }
    }
    Ok(())
}

/// What an arm job is asked to do.
pub struct ArmJobRequest<'a> {
    /// The plants, in order.
    pub plants: &'a [PlantKind],
    /// Only these controller labels (empty: all).
    pub only: &'a [String],
    /// Instead of the scenario's duration, s.
    pub duration_s: Option<f64>,
    /// What stops it.
    pub stop: Option<&'a AtomicUsize>,
    /// What it writes.
    pub outputs: &'a ArmOutputs,
    /// Keep every run's rows in [`ArmDone::runs`] (else only their metrics and last row).
    pub keep_traces: bool,
}

/// The row sink of one run: its batches to the open outputs.
struct ToWriter<'a> {
    writer: &'a mut ArmWriter,
    sc: &'a ArmScenario,
    index: usize,
    label: &'a str,
    plant: PlantKind,
    first: bool,
}

impl ArmSink for ToWriter<'_> {
    fn rows(&mut self, rows: &[ArmRow], poses: &[Poses]) -> Result<(), String> {
        let tag = RunTag {
            index: self.index,
            label: self.label,
            plant: self.plant,
        };
        let first = std::mem::take(&mut self.first);
        self.writer
            .rows(self.sc, tag, first, rows, poses)
            .map_err(|e| e.to_string())
    }
}

/// One run of the job: the controller built, the plant built, the loop run with its rows to
/// the open outputs.
fn run_one(
    sc: &ArmScenario,
    req: &ArmJobRequest<'_>,
    writer: &mut ArmWriter,
    index: usize,
    (plant, c): (PlantKind, &ngpc_scenario::arm::ArmControllerSpec),
    duration: f64,
) -> Result<Result<ArmTrace, ArmRunError>, StudyError> {
    let mut ctrl = ArmController::new(sc.nominal, c.form, c.design)
        .map_err(|e| StudyError::Failed(format!("{}: {e}", c.label)))?;
    let period = sc.step_s * sc.period_steps as f64;
    let mut sink = ToWriter {
        writer,
        sc,
        index,
        label: &c.label,
        plant,
        first: true,
    };
    let mut job = ArmJob {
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
        keep_trace: req.keep_traces,
        poses_every: ((FRAME_PERIOD_S / period).round() as usize).max(1),
        stop: req.stop,
        sink: Some(&mut sink),
        sensors: &sc.sensors,
        seed: sc.seed,
    };
    let result = match (plant, job.mode) {
        (PlantKind::Engine, _) => {
            let mut p = engine_plant(sc)?;
            run_arm(&mut p, &mut ctrl, &mut job)
        }
        (PlantKind::Model, LoopMode::Continuous) => {
            run_arm_continuous(&mut model_plant(sc), &mut ctrl, &mut job)
        }
        (PlantKind::Model, LoopMode::Sampled) => run_arm(&mut model_plant(sc), &mut ctrl, &mut job),
    };
    Ok(result)
}

/// Every label in `only` (`--controller`) is one of the scenario's controllers, else the
/// refusal lists them.
pub(crate) fn check_labels(sc: &ArmScenario, only: &[String]) -> Result<(), StudyError> {
    match only
        .iter()
        .find(|l| !sc.controllers.iter().any(|c| &c.label == *l))
    {
        Some(l) => {
            let labels: Vec<&str> = sc.controllers.iter().map(|c| c.label.as_str()).collect();
            Err(StudyError::Refused(format!(
                "--controller {l}: the scenario has no controller labelled so; it has {}",
                labels.join(", ")
            )))
        }
        None => Ok(()),
    }
}

/// Runs every controller (or those labelled in `only`) on each plant, the outputs planned
/// before any run and fed while the runs run, then committed all or none.
pub fn execute(sc: &ArmScenario, req: &ArmJobRequest<'_>) -> Result<ArmDone, StudyError> {
    check_labels(sc, req.only)?;
    if let Some(d) = req.duration_s {
        let period = sc.step_s * sc.period_steps as f64;
        ngpc_scenario::check_duration(d, sc.step_s, period).map_err(|e| {
            StudyError::Refused(format!("--duration {}: {e}", ngpc_sim::input::Num(d)))
        })?;
    }
    if req.plants.contains(&PlantKind::Model) {
        model_step_fits(sc)?;
    }
    let o = req.outputs;
    let mut writer = ArmWriter::open(
        sc,
        o.csv.as_deref(),
        o.summary.as_deref(),
        o.recording.as_deref(),
        o.plot.as_deref(),
    )?;
    let mut done = ArmDone {
        warnings: Vec::new(),
        runs: Vec::new(),
        failures: Vec::new(),
        interrupted: None,
    };
    if req.plants.contains(&PlantKind::Model)
        && sc.friction
        && sc.spec.joints.iter().any(|j| j.friction > 0.0)
    {
        done.warnings.push(format!(
            "{}: the model plant has no Coulomb joint friction (the URDF's <dynamics friction> acts \
             on the engine plant only); its runs go without it",
            sc.source.display()
        ));
    }
    let duration = req.duration_s.unwrap_or(sc.duration_s);
    let chosen = sc
        .controllers
        .iter()
        .filter(|c| req.only.is_empty() || req.only.contains(&c.label));
    let runs: Vec<_> = req
        .plants
        .iter()
        .flat_map(|&p| chosen.clone().map(move |c| (p, c)))
        .collect();
    ngpc_sim::progress::plan(duration * runs.len() as f64);
    for (index, (plant, c)) in runs.into_iter().enumerate() {
        let started = std::time::Instant::now();
        let result = run_one(sc, req, &mut writer, index, (plant, c), duration)?;
        match result {
            Ok(trace) => {
                let stopped = trace.interrupted;
                done.runs.push(ArmResult {
                    label: c.label.clone(),
                    plant,
                    trace,
                    wall_s: started.elapsed().as_secs_f64(),
                });
                if stopped.is_some() {
                    done.interrupted = stopped;
                    break;
                }
            }
            Err(ArmRunError::Output(e)) => return Err(StudyError::Failed(e)),
            Err(e) => {
                let (diverged, message) = match e {
                    ArmRunError::Diverged { time_s, joint } => (
                        true,
                        format!(
                            "{} on the {plant} plant: at t = {time_s} s joint `{}`'s state is not \
                             finite: the run diverged",
                            c.label,
                            sc.spec.joints.get(joint).map_or("?", |j| j.name.as_str())
                        ),
                    ),
                    e => (false, format!("{} on the {plant} plant: {e}", c.label)),
                };
                done.failures.push(ArmFailure {
                    label: c.label.clone(),
                    plant,
                    diverged,
                    message,
                });
            }
        }
    }
    let runs: Vec<ArmRun<'_>> = done
        .runs
        .iter()
        .map(|r| ArmRun {
            label: &r.label,
            plant: r.plant,
            trace: &r.trace,
        })
        .collect();
    let targets = writer.finish(sc, &runs)?;
    ngpc_output::atomic::commit_all(targets)?;
    Ok(done)
}

/// The summary rows of a job of every controller on each of `plants`, as a sweep writes them:
/// one per (plant, controller, joint) in that order, each joint's metrics as a slider run's
/// (`output` the joint, its units; `max_abs_u` the joint's largest commanded effort), a run
/// that failed or diverged with its reason and no metrics, one a signal kept from starting
/// `skipped`.
pub fn summaries(sc: &ArmScenario, plants: &[PlantKind], done: &ArmDone) -> Vec<Summary> {
    let mut out = Vec::new();
    for &plant in plants {
        for c in &sc.controllers {
            let ran = done
                .runs
                .iter()
                .find(|r| r.plant == plant && r.label == c.label);
            let failed = done
                .failures
                .iter()
                .find(|f| f.plant == plant && f.label == c.label);
            for (i, j) in sc.spec.joints.iter().enumerate() {
                let (unit, effort_unit) = ngpc_scenario::arm::joint_unit(j.kind);
                let mut s = Summary {
                    scenario: sc.name.clone(),
                    plant,
                    controller: c.label.clone(),
                    kind: c.form.name().to_owned(),
                    model: ngpc_scenario::arm::ARM_MODEL_KIND.to_owned(),
                    output: j.name.clone(),
                    output_unit: unit.to_owned(),
                    input_unit: effort_unit.to_owned(),
                    disturbance_unit: effort_unit.to_owned(),
                    status: Status::Skipped,
                    reason: None,
                    steps: 0,
                    sim_time_s: 0.0,
                    metrics: None,
                    final_true_disturbance_n: None,
                    wall_time_s: 0.0,
                    warnings: sc.warnings.iter().chain(&done.warnings).cloned().collect(),
                };
                if let Some(r) = ran {
                    let t = r.trace.last.as_ref().map_or(0.0, |l| l.t);
                    s.status = if r.trace.interrupted.is_some() {
                        Status::Interrupted
                    } else {
                        Status::Ok
                    };
                    s.sim_time_s = t;
                    s.steps = (t / sc.step_s).round() as u64;
                    s.metrics = r.trace.metrics.get(i).cloned();
                    s.wall_time_s = r.wall_s;
                } else if let Some(f) = failed {
                    s.status = if f.diverged {
                        Status::Diverged
                    } else {
                        Status::Failed
                    };
                    s.reason = Some(f.message.clone());
                }
                out.push(s);
            }
        }
    }
    out
}
