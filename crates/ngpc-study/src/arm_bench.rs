//! `ngpc bench --scenario` on an arm scenario: the closed loop of its first controller on the
//! engine (recording off and on) and on the model plant, in physics steps per second, and one
//! update of each of its controllers in ns. Medians of the repetitions; measurements of this
//! machine, never assertions. (`cargo bench --bench arm_engine` measures the same pieces with
//! criterion, and the engine step alone.)

use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::Instant;

use crate::arm::{ArmJobRequest, ArmOutputs, execute};
use crate::bench::{BenchError, BenchOptions, stopped, temp_dir};
use crate::run::Interrupt;
use ngpc_core::arm::{ArmController, ArmRef};
use ngpc_core::rigid::MAX_DOF;
use ngpc_scenario::arm::ArmScenario;
use ngpc_sim::plant::PlantKind;

/// What [`measure`] measured, medians over the repetitions.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ArmReport {
    /// The scenario's name.
    pub scenario: String,
    /// Its controlled joints.
    pub joints: usize,
    /// The label of its first controller, the one the closed loops run.
    pub controller: String,
    /// That controller's law.
    pub controller_kind: String,
    /// Physics steps per repetition, on each plant.
    pub steps: u64,
    /// Repetitions.
    pub repeat: u32,
    /// Engine closed loop, no output.
    pub engine_steps_per_s: f64,
    /// The same with the recording streamed to a file (its bodies' poses included), as `ngpc
    /// run` writes it.
    pub engine_recorded_steps_per_s: f64,
    /// The recording's cost in wall time, %.
    pub recording_overhead_pct: f64,
    /// Model plant closed loop (the scenario's loop: sampled or continuous); `None` where the
    /// model plant refuses the arm (a damping its RK4 cannot integrate at the step).
    pub model_steps_per_s: Option<f64>,
    /// Why the model plant was not measured.
    pub model_refused: Option<String>,
    /// ns per update (the observer's measurement, the law, the state's advance) of each
    /// controller, by label, at states around the start pose.
    pub controller_ns_per_update: BTreeMap<String, f64>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Steps per second of the first controller's closed loop on `plant` over `steps` steps.
fn loop_rate(
    sc: &ArmScenario,
    plant: PlantKind,
    steps: u64,
    outputs: &ArmOutputs,
    interrupt: &Interrupt,
) -> Result<f64, BenchError> {
    let only = [sc.controllers[0].label.clone()];
    let t = Instant::now();
    let done = execute(
        sc,
        &ArmJobRequest {
            plants: &[plant],
            only: &only,
            duration_s: Some(steps as f64 * sc.step_s),
            stop: Some(interrupt.token()),
            outputs,
            keep_traces: false,
        },
    )
    .map_err(|e| BenchError::Failed(anyhow::anyhow!("{e}")))?;
    let wall = t.elapsed().as_secs_f64();
    stopped(interrupt)?;
    if let Some(f) = done.failures.first() {
        return Err(BenchError::Failed(anyhow::anyhow!("{f}")));
    }
    Ok(steps as f64 / wall)
}

/// ns per update of controller `index`, cycling through states around the start pose.
fn update_ns(sc: &ArmScenario, index: usize, updates: usize) -> Result<f64, BenchError> {
    let c = &sc.controllers[index];
    let fail =
        |e: ngpc_core::arm::ArmError| BenchError::Failed(anyhow::anyhow!("{}: {e}", c.label));
    let mut ctrl = ArmController::new(sc.nominal, c.form, c.design).map_err(fail)?;
    let n = sc.spec.dof();
    let states: Vec<([f64; MAX_DOF], [f64; MAX_DOF])> = (0..16)
        .map(|k| {
            let s = (k as f64 * 0.7).sin();
            let q = core::array::from_fn(|i| sc.start[i] + if i < n { 0.02 * s } else { 0.0 });
            let qd = core::array::from_fn(|i| if i < n { 0.1 * s * (i + 1) as f64 } else { 0.0 });
            (q, qd)
        })
        .collect();
    let r = ArmRef {
        q: sc.start,
        ..Default::default()
    };
    let h = sc.step_s * sc.period_steps as f64;
    ctrl.start(&states[0].0[..n], &states[0].1[..n], &r);
    let t = Instant::now();
    for k in 0..updates {
        let (q, qd) = &states[k % states.len()];
        let out = ctrl
            .update(black_box(&q[..n]), black_box(&qd[..n]), &r)
            .map_err(fail)?;
        ctrl.advance(&q[..n], &qd[..n], &r, &out.tau[..n], h)
            .map_err(fail)?;
        black_box(out.tau);
    }
    Ok(t.elapsed().as_secs_f64() * 1e9 / updates as f64)
}

/// Measures the arm scenario `sc`: its first controller's closed loop on both plants (the
/// engine with and without its recording), every controller's update time. A signal caught by
/// `interrupt` stops the run at hand at its next tick and the measurement with it.
pub fn measure(
    sc: &ArmScenario,
    o: BenchOptions,
    interrupt: &Interrupt,
) -> Result<ArmReport, BenchError> {
    let dir = temp_dir()?;
    let recorded = ArmOutputs {
        recording: Some(dir.path().join("bench.rrd")),
        ..Default::default()
    };
    let (mut engine, mut with_rec, mut model) = (Vec::new(), Vec::new(), Vec::new());
    let mut model_refused = None;
    for _ in 0..o.repeat {
        let none = ArmOutputs::default();
        engine.push(loop_rate(sc, PlantKind::Engine, o.steps, &none, interrupt)?);
        with_rec.push(loop_rate(
            sc,
            PlantKind::Engine,
            o.steps,
            &recorded,
            interrupt,
        )?);
        if model_refused.is_none() {
            match loop_rate(sc, PlantKind::Model, o.steps, &none, interrupt) {
                Ok(r) => model.push(r),
                Err(BenchError::Failed(e)) => model_refused = Some(e.to_string()),
                Err(e) => return Err(e),
            }
        }
    }
    dir.close()?;
    let mut ns = BTreeMap::new();
    let updates = (o.steps as usize).max(1000);
    for (i, c) in sc.controllers.iter().enumerate() {
        let mut reps = Vec::new();
        for _ in 0..o.repeat {
            reps.push(update_ns(sc, i, updates)?);
            stopped(interrupt)?;
        }
        ns.insert(c.label.clone(), median(reps));
    }
    let (single, rec) = (median(engine), median(with_rec));
    Ok(ArmReport {
        scenario: sc.name.clone(),
        joints: sc.spec.dof(),
        controller: sc.controllers[0].label.clone(),
        controller_kind: sc.controllers[0].form.name().to_owned(),
        steps: o.steps,
        repeat: o.repeat,
        engine_steps_per_s: single,
        engine_recorded_steps_per_s: rec,
        recording_overhead_pct: (single / rec - 1.0) * 100.0,
        model_steps_per_s: (!model.is_empty() && model_refused.is_none()).then(|| median(model)),
        model_refused,
        controller_ns_per_update: ns,
    })
}
