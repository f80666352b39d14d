//! `ngpc bench`'s measurements, in process: closed-loop steps per second on the engine and the
//! model plant, with the recording off and on, the engine batch, the parallel speedup, each
//! controller's update time (on the model family and on the same model written as formulas).
//! Medians of several repetitions; the numbers are measurements of this machine, never
//! assertions. (The peak memory of a long `ngpc run`, `ngpc bench --rss`, is measured on the
//! `ngpc` binary as a child process: the app layer's, `ngpc_app::bench`.)

use std::hint::black_box;
use std::path::Path;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;

use crate::run::{Interrupt, RunOptions, on_pool, run, signal_name};
use ngpc_core::formula::FormulaModel;
use ngpc_core::model::MAX_STATE;
use ngpc_output::recording;
use ngpc_scenario::{Scenario, read_formula};
use ngpc_sim::control::{
    ControlInput, Controller, ControllerKind, ControllerSpec, RefSample, Running, build_controller,
};
use ngpc_sim::plant::PlantKind;

/// What to measure: closed-loop steps per repetition (engine; the model plant runs 20 times
/// as many) and repetitions (the median is reported).
#[derive(Clone, Copy, Debug)]
pub struct BenchOptions {
    /// Physics steps per repetition on the engine.
    pub steps: u64,
    /// Repetitions.
    pub repeat: u32,
}

/// Sliders in the batch benchmark.
pub const BATCH: usize = 64;

/// The controller kinds measured on the formula model: those a model of relative degree 2
/// that is not the Duffing family takes (the pole-matched pid needs the family's parameters;
/// pi-predictive needs relative degree 1).
pub const FORMULA_KINDS: [ControllerKind; 4] = [
    ControllerKind::Ngpc,
    ControllerKind::NgpcObserver,
    ControllerKind::NgpcIntegral,
    ControllerKind::PidPredictive,
];

/// The measurements of [`measure`], medians over the repetitions. The engine's are `None`
/// (JSON `null`) for a scenario that does not run on the engine (a formula model without
/// `slider`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    /// The scenario's name.
    pub scenario: String,
    /// The label of its first controller, the one the closed loops run.
    pub controller: String,
    /// That controller's kind.
    pub controller_kind: String,
    /// The plants the closed loops ran on (the scenario's: a formula model without `slider`
    /// runs on the model plant only).
    pub plants: Vec<PlantKind>,
    /// Engine steps per repetition.
    pub steps: u64,
    /// Repetitions.
    pub repeat: u32,
    /// Engine closed loop, recording off.
    pub engine_steps_per_s: Option<f64>,
    /// The same with the joint-locked construction.
    pub engine_joint_locked_steps_per_s: Option<f64>,
    /// Their ratio.
    pub engine_speedup_over_joint_locked: Option<f64>,
    /// 8 independent runs on 2 threads over 1.
    pub parallel_speedup: Option<f64>,
    /// Sliders in the batch.
    pub engine_batch_sliders: usize,
    /// Slider-steps per second of the batch.
    pub engine_batch_slider_steps_per_s: Option<f64>,
    /// The batch over one slider alone.
    pub engine_batch_over_single: Option<f64>,
    /// Engine closed loop, recording on (streamed to a file, as `ngpc run` does).
    pub engine_recorded_steps_per_s: Option<f64>,
    /// The recording's cost in wall time, in %.
    pub recording_overhead_pct: Option<f64>,
    /// Model plant closed loop.
    pub model_steps_per_s: f64,
    /// ns per `update` + `commit` of each controller kind the scenario's nominal model takes,
    /// tuned as the scenario's controller of that kind where it has one (else the defaults of
    /// a scenario file), at states around the scenario's start ([`bench_states`]).
    pub controller_ns_per_update: std::collections::BTreeMap<String, f64>,
    /// The kinds the nominal model does not take, each with the law's reason (not measured).
    pub controllers_refused: std::collections::BTreeMap<String, String>,
    /// ns per `update` + `commit` of each kind of [`FORMULA_KINDS`] on the nominal model of
    /// `models/scenarios/formula-duffing.toml` (every derivative by AD, sized at run time), at the same
    /// states as the Duffing family's `controller_ns_per_update`.
    pub formula_controller_ns_per_update: std::collections::BTreeMap<String, f64>,
}

/// Why a measurement has no report.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A signal stopped it: the runs stopped at their next tick, a child was killed and
    /// reaped, and the temporary folder removed.
    #[error("interrupted by {}", signal_name(*.0))]
    Interrupted(i32),
    /// A run or a child failed, or a file could not be written.
    #[error(transparent)]
    Failed(#[from] anyhow::Error),
}

impl From<std::io::Error> for BenchError {
    fn from(e: std::io::Error) -> Self {
        BenchError::Failed(e.into())
    }
}

/// The signal `interrupt` caught, as the error that ends a measurement.
pub fn stopped(interrupt: &Interrupt) -> Result<(), BenchError> {
    match interrupt.caught() {
        Some(sig) => Err(BenchError::Interrupted(sig)),
        None => Ok(()),
    }
}

/// The engine's measurements, medians: closed loop, joint-locked, 1 and 2 threads, the
/// batch, recorded.
#[derive(Default)]
struct EngineRates {
    single: Vec<f64>,
    joint_locked: Vec<f64>,
    threads_1: Vec<f64>,
    threads_2: Vec<f64>,
    batch: Vec<f64>,
    recorded: Vec<f64>,
}

/// Measures the scenario's first controller in closed loop on the plants the scenario runs
/// on, and every controller kind its nominal model takes for the update time. A signal
/// caught by `interrupt` stops the run at hand at its next tick and the measurement with it.
pub fn measure(
    sc: &Scenario,
    o: BenchOptions,
    interrupt: &Interrupt,
) -> Result<Report, BenchError> {
    let spec = sc.controllers[0].clone();
    let plants = sc.plants();
    let on_engine = plants.contains(&PlantKind::Engine);
    let dir = temp_dir()?;
    let rrd = dir.path().join("bench.rrd");
    let stop = Some(interrupt.token());
    let mut old_sc = sc.clone();
    old_sc.construction = ngpc_sim::plant::Construction::JointLocked;
    let (mut e, mut model) = (EngineRates::default(), Vec::new());
    // Each measurement, then whether a signal cut it short.
    let take = |v: &mut Vec<f64>, rate: anyhow::Result<f64>| {
        v.push(rate?);
        stopped(interrupt)
    };
    for _ in 0..o.repeat {
        if on_engine {
            let en = PlantKind::Engine;
            take(&mut e.single, loop_rate(sc, en, &spec, o.steps, None, stop))?;
            take(
                &mut e.joint_locked,
                loop_rate(&old_sc, en, &spec, o.steps, None, stop),
            )?;
            take(&mut e.threads_1, parallel_rate(sc, &spec, o.steps, 1, stop))?;
            take(&mut e.batch, batch_rate(sc, &spec, o.steps, BATCH, stop))?;
            take(&mut e.threads_2, parallel_rate(sc, &spec, o.steps, 2, stop))?;
            let r = loop_rate(sc, en, &spec, o.steps, Some(&rrd), stop);
            take(&mut e.recorded, r)?;
        }
        let m = loop_rate(sc, PlantKind::Model, &spec, o.steps * 20, None, stop);
        take(&mut model, m)?;
    }
    dir.close()?;
    let updates = (o.steps * 20) as usize;
    let (ns, refused) = controller_times(sc, o.repeat, updates, interrupt)?;
    let formula = formula_nominal()?;
    let mut formula_ns = std::collections::BTreeMap::new();
    for kind in FORMULA_KINDS {
        let mut reps = Vec::new();
        for _ in 0..o.repeat {
            let ctrl = formula_controller(kind, &formula);
            take(
                &mut reps,
                ctrl.map(|c| controller_ns(c, &family_states(2), updates)),
            )?;
        }
        formula_ns.insert(kind.name().to_owned(), median(reps));
    }
    let med = |v: Vec<f64>| on_engine.then(|| median(v));
    let (single, recorded) = (med(e.single), med(e.recorded));
    let ratio = |a: Option<f64>, b: Option<f64>| Some(a? / b?);
    let batch = med(e.batch);
    Ok(Report {
        scenario: sc.name.clone(),
        controller: spec.label.clone(),
        controller_kind: spec.kind().name().to_owned(),
        plants,
        steps: o.steps,
        repeat: o.repeat,
        engine_steps_per_s: single,
        engine_speedup_over_joint_locked: ratio(single, med(e.joint_locked.clone())),
        engine_joint_locked_steps_per_s: med(e.joint_locked),
        parallel_speedup: ratio(med(e.threads_2), med(e.threads_1)),
        engine_batch_sliders: BATCH,
        engine_batch_slider_steps_per_s: batch,
        engine_batch_over_single: ratio(batch, single),
        engine_recorded_steps_per_s: recorded,
        recording_overhead_pct: ratio(single, recorded).map(|r| (r - 1.0) * 100.0),
        model_steps_per_s: median(model),
        controller_ns_per_update: ns,
        controllers_refused: refused,
        formula_controller_ns_per_update: formula_ns,
    })
}

/// The update-time measurements, keyed by kind.
type ByKind<T> = std::collections::BTreeMap<String, T>;

/// The controller kinds the scenario's nominal model takes and those it does not (each with
/// the law's reason): each kind tuned as the scenario's controller of that kind where it has
/// one, else with the defaults of a scenario file. `Ok` holds the specs to measure.
pub fn controller_kinds(sc: &Scenario) -> (Vec<ControllerSpec>, ByKind<String>) {
    let mut take = Vec::new();
    let mut refused = ByKind::new();
    for kind in ControllerKind::ALL {
        let spec = sc
            .controllers
            .iter()
            .find(|c| c.kind() == kind)
            .cloned()
            .unwrap_or_else(|| ControllerSpec::with_defaults(kind));
        match build_controller(&spec, &sc.nominal) {
            Ok(_) => take.push(spec),
            Err(e) => {
                refused.insert(kind.name().to_owned(), e.to_string());
            }
        }
    }
    (take, refused)
}

/// ns per update + commit of every kind of [`controller_kinds`], `updates` a repetition, at
/// [`bench_states`] of the scenario; and the kinds refused.
fn controller_times(
    sc: &Scenario,
    repeat: u32,
    updates: usize,
    interrupt: &Interrupt,
) -> Result<(ByKind<f64>, ByKind<String>), BenchError> {
    let (specs, refused) = controller_kinds(sc);
    let states = bench_states(sc);
    let mut ns = ByKind::new();
    for spec in specs {
        let mut reps = Vec::new();
        for _ in 0..repeat {
            let ctrl = build_controller(&spec, &sc.nominal).map_err(anyhow::Error::from)?;
            reps.push(controller_ns(ctrl, &states, updates));
            stopped(interrupt)?;
        }
        ns.insert(spec.kind().name().to_owned(), median(reps));
    }
    Ok((ns, refused))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs the closed loop for `steps` physics steps and returns steps per second.
fn loop_rate(
    sc: &Scenario,
    plant: PlantKind,
    spec: &ControllerSpec,
    steps: u64,
    record: Option<&Path>,
    stop: Stop<'_>,
) -> anyhow::Result<f64> {
    let duration = steps as f64 * sc.step_s;
    let t = Instant::now();
    let steps = match record {
        None => {
            run(sc, plant, spec, metrics_only(duration, stop))?
                .trace
                .steps
        }
        Some(p) => {
            // Exactly what `ngpc run` does: every stream, streamed to a file while it runs.
            let streamer = recording::Streamer::start(sc, &recording::Sink::File(p.to_owned()))?;
            let mut rows = streamer.run_sink(&spec.label, 0);
            let opts = RunOptions {
                sink: Some(&mut rows),
                stop,
                ..RunOptions::new(duration)
            };
            let r = run(sc, plant, spec, opts)?;
            drop(rows); // the recording thread ends when every sink is gone
            streamer.finish(&[r.desc(0)])?;
            r.trace.steps
        }
    };
    Ok(steps as f64 / t.elapsed().as_secs_f64())
}

/// The stop token the runs read (a signal number when set; `None`: never stopped).
type Stop<'a> = Option<&'a AtomicUsize>;

/// A run of `duration_s` that keeps only its metrics and stops at `stop`.
fn metrics_only(duration_s: f64, stop: Stop<'_>) -> RunOptions<'_> {
    RunOptions {
        keep_trace: false,
        stop,
        ..RunOptions::new(duration_s)
    }
}

/// Slider-steps per second of `n` copies of the run as one engine batch.
fn batch_rate(
    sc: &Scenario,
    spec: &ControllerSpec,
    steps: u64,
    n: usize,
    stop: Stop<'_>,
) -> anyhow::Result<f64> {
    let duration = steps as f64 * sc.step_s;
    let items = (0..n)
        .map(|_| (sc, spec, metrics_only(duration, stop)))
        .collect();
    let t = Instant::now();
    let results = crate::run::run_engine_batch(items)?;
    steps_per_s(results, t)
}

/// Engine steps per second of 8 independent runs on `threads` threads.
fn parallel_rate(
    sc: &Scenario,
    spec: &ControllerSpec,
    steps: u64,
    threads: usize,
    stop: Stop<'_>,
) -> anyhow::Result<f64> {
    use rayon::prelude::*;
    let duration = steps as f64 * sc.step_s;
    let t = Instant::now();
    // `run::run_many` as it runs them, each run with the stop token.
    let results = on_pool(threads, || {
        (0..8)
            .into_par_iter()
            .map(|_| run(sc, PlantKind::Engine, spec, metrics_only(duration, stop)))
            .collect()
    });
    steps_per_s(results, t)
}

/// Physics steps per second of `results`, all of them timed from `since`; the first failed run
/// fails the measurement.
fn steps_per_s(
    results: Vec<Result<crate::run::RunResult, ngpc_sim::RunError>>,
    since: Instant,
) -> anyhow::Result<f64> {
    let elapsed = since.elapsed().as_secs_f64();
    let mut total = 0u64;
    for r in results {
        total += r?.trace.steps;
    }
    Ok(total as f64 / elapsed)
}

/// The scenario whose nominal model [`Report::formula_controller_ns_per_update`] measures: the
/// Duffing slider written as formulas, built in so that `ngpc bench` runs from any folder.
const FORMULA_SCENARIO: &str = include_str!("../../../models/scenarios/formula-duffing.toml");

/// The nominal model of `models/scenarios/formula-duffing.toml`, its relative degree found.
fn formula_nominal() -> anyhow::Result<FormulaModel> {
    let file = Path::new("models/scenarios/formula-duffing.toml");
    Ok(read_formula(FORMULA_SCENARIO, file)?.nominal)
}

/// A controller of `kind` with the defaults of a scenario file, for a formula model: built as
/// a scenario's is ([`build_controller`]).
fn formula_controller(
    kind: ControllerKind,
    model: &FormulaModel,
) -> anyhow::Result<Box<dyn Controller>> {
    let nominal = ngpc_core::model::ModelSpec::Formula(std::sync::Arc::new(model.clone()));
    Ok(build_controller(
        &ControllerSpec::with_defaults(kind),
        &nominal,
    )?)
}

/// The states an update-time measurement cycles through: [`STATES`] of `dim` values each,
/// one after the other.
struct States {
    dim: usize,
    values: Vec<f64>,
}

/// States per update-time measurement.
const STATES: usize = 1024;

impl States {
    /// State number `k` (modulo [`STATES`]).
    #[inline]
    fn get(&self, k: usize) -> &[f64] {
        let i = (k % STATES) * self.dim;
        &self.values[i..i + self.dim]
    }
}

/// The states every family's update-time measurement cycles through: position within ±10 mm,
/// velocity within ±0.1 m/s (the range of the default step), a further state (a lag force)
/// within ±1 N; `n` states each.
fn family_states(n: usize) -> States {
    let spread = [0.01, 0.1, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
    around(&[0.0; MAX_STATE][..n], &spread[..n])
}

/// The states a measurement on scenario `sc` cycles through: a family's [`family_states`]; a
/// formula model's around its initial state, each state within ±10 % of its value there
/// (±0.001 where it is 0: the spread the relative degree is checked over).
fn bench_states(sc: &Scenario) -> States {
    let n = sc.nominal.slider().state_dim();
    if sc.formula_initial.is_empty() {
        return family_states(n);
    }
    let x0 = &sc.initial_state()[..n];
    let spread: Vec<f64> = x0
        .iter()
        .map(|x| if *x == 0.0 { 0.001 } else { 0.1 * x.abs() })
        .collect();
    around(x0, &spread)
}

/// [`STATES`] states `x0 + spread·wave`, each state's wave of its own frequency.
fn around(x0: &[f64], spread: &[f64]) -> States {
    let mut values = Vec::with_capacity(STATES * x0.len());
    for i in 0..STATES {
        let i = i as f64;
        for (j, (a, d)) in x0.iter().zip(spread).enumerate() {
            let wave = match j {
                0 => (i * 0.37).sin(),
                1 => (i * 0.11).cos(),
                _ => (i * 0.23 * j as f64).sin(),
            };
            values.push(a + d * wave);
        }
    }
    States {
        dim: x0.len(),
        values,
    }
}

/// Nanoseconds per `update` + `commit` of `ctrl`, over `n` updates cycling through `states`.
fn controller_ns(ctrl: Box<dyn Controller>, states: &States, n: usize) -> f64 {
    let mut c = Running::new(ctrl);
    let reference = RefSample::constant(0.01);
    let t = Instant::now();
    let mut acc = 0.0;
    for k in 0..n {
        let input = ControlInput {
            time_s: k as f64 * 1e-3,
            period_s: 1e-3,
            state: states.get(k),
            reference: &reference,
        };
        let out = c.update(black_box(&input));
        c.commit(&input, out.u);
        acc += out.u;
    }
    black_box(acc);
    t.elapsed().as_secs_f64() * 1e9 / n as f64
}

/// A temporary folder `ngpc-bench-*` in the system's temporary folder (`TMPDIR`), removed
/// when it drops (an error or a signal included).
pub fn temp_dir() -> std::io::Result<tempfile::TempDir> {
    tempfile::Builder::new().prefix("ngpc-bench-").tempdir()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the formula measurement times is the law the family measurement times, on an equal
    /// model: at every bench state each kind gives the u of the same kind built for the Duffing
    /// family (`[model]` of the default scenario, the paper's values), its derivatives
    /// hand-written there and taken by AD from the formulas here.
    #[test]
    fn the_formula_controllers_give_the_family_controllers_u() {
        let sc = Scenario::builtin_default().unwrap();
        let formula = formula_nominal().unwrap();
        assert_eq!(
            ngpc_core::model::ControlAffineModel::relative_degree(&formula),
            2
        );
        let reference = RefSample::constant(0.01);
        for kind in FORMULA_KINDS {
            let spec = ControllerSpec::with_defaults(kind);
            let mut family = Running::new(build_controller(&spec, &sc.nominal).unwrap());
            let mut by_formula = Running::new(formula_controller(kind, &formula).unwrap());
            let states = family_states(2);
            for k in 0..STATES {
                let state = states.get(k);
                let input = ControlInput {
                    time_s: k as f64 * 1e-3,
                    period_s: 1e-3,
                    state,
                    reference: &reference,
                };
                let (a, b) = (family.update(&input).u, by_formula.update(&input).u);
                assert!(
                    (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                    "{}: u {a} (family) against {b} (formula) at {state:?}",
                    kind.name()
                );
                family.commit(&input, a);
                by_formula.commit(&input, a);
            }
        }
    }
}
