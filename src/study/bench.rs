//! `ngpc bench`'s measurements: closed-loop steps per second on the engine and the model
//! plant, with the recording off and on, the engine batch, the parallel speedup, each
//! controller's update time (on the model family and on the same model written as formulas),
//! and the peak memory of a long `ngpc run`. Medians of several
//! repetitions; the numbers are measurements of this machine, never assertions.

use std::hint::black_box;
use std::path::Path;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;

use crate::control::{
    ControlInput, Controller, ControllerKind, ControllerSpec, RefSample, Running, build_controller,
};
use crate::output::recording;
use crate::plant::PlantKind;
use crate::run::{Interrupt, RunOptions, on_pool, run, signal_name};
use crate::scenario::{Scenario, read_formula};
use ngpc_core::formula::FormulaModel;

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
/// that is not the Duffing family takes (pid-predictive and the pole-matched pid need the
/// family's parameters; pi-predictive needs relative degree 1).
pub const FORMULA_KINDS: [ControllerKind; 3] = [
    ControllerKind::Ngpc,
    ControllerKind::NgpcObserver,
    ControllerKind::NgpcIntegral,
];

/// The measurements of [`measure`], medians over the repetitions.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    /// The scenario's name.
    pub scenario: String,
    /// The label of its first controller, the one measured.
    pub controller: String,
    /// Engine steps per repetition.
    pub steps: u64,
    /// Repetitions.
    pub repeat: u32,
    /// Engine closed loop, recording off.
    pub engine_steps_per_s: f64,
    /// The same with the joint-locked construction.
    pub engine_joint_locked_steps_per_s: f64,
    /// Their ratio.
    pub engine_speedup_over_joint_locked: f64,
    /// 8 independent runs on 2 threads over 1.
    pub parallel_speedup: f64,
    /// Sliders in the batch.
    pub engine_batch_sliders: usize,
    /// Slider-steps per second of the batch.
    pub engine_batch_slider_steps_per_s: f64,
    /// The batch over one slider alone.
    pub engine_batch_over_single: f64,
    /// Engine closed loop, recording on (streamed to a file, as `ngpc run` does).
    pub engine_recorded_steps_per_s: f64,
    /// The recording's cost in wall time, in %.
    pub recording_overhead_pct: f64,
    /// Model plant closed loop.
    pub model_steps_per_s: f64,
    /// ns per `update` + `commit` of each controller kind.
    pub controller_ns_per_update: std::collections::BTreeMap<String, f64>,
    /// ns per `update` + `commit` of each kind of [`FORMULA_KINDS`] on the nominal model of
    /// `models/scenarios/formula-duffing.toml` (every derivative by AD, sized at run time), at the same
    /// states as `controller_ns_per_update`.
    pub formula_controller_ns_per_update: std::collections::BTreeMap<String, f64>,
}

/// The peak memory of a long `ngpc run` on the engine, with and without outputs.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RssReport {
    /// Simulated seconds.
    pub simulated_s: f64,
    /// Peak resident set of `--no-save`, in MiB.
    pub peak_rss_mib_no_outputs: f64,
    /// Peak resident set with the recording and the CSV, in MiB.
    pub peak_rss_mib_recording_and_csv: f64,
    /// Wall time of `--no-save`, in s.
    pub wall_s_no_outputs: f64,
    /// Wall time with the recording and the CSV, in s.
    pub wall_s_recording_and_csv: f64,
    /// The recording's size in MiB.
    pub recording_mib: f64,
    /// The CSV's size in MiB.
    pub csv_mib: f64,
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
fn stopped(interrupt: &Interrupt) -> Result<(), BenchError> {
    match interrupt.caught() {
        Some(sig) => Err(BenchError::Interrupted(sig)),
        None => Ok(()),
    }
}

/// Measures the scenario's first controller (every kind for the update time). A signal
/// caught by `interrupt` stops the run at hand at its next tick and the measurement with it.
pub fn measure(
    sc: &Scenario,
    o: BenchOptions,
    interrupt: &Interrupt,
) -> Result<Report, BenchError> {
    let spec = sc.controllers[0].clone();
    let dir = temp_dir()?;
    let rrd = dir.path().join("bench.rrd");
    let stop = Some(interrupt.token());
    let mut old_sc = sc.clone();
    old_sc.construction = crate::plant::Construction::JointLocked;
    let (mut engine, mut recorded, mut model) = (Vec::new(), Vec::new(), Vec::new());
    let (mut old, mut par1, mut par2) = (Vec::new(), Vec::new(), Vec::new());
    let mut batch = Vec::new();
    // Each measurement, then whether a signal cut it short.
    let take = |v: &mut Vec<f64>, rate: anyhow::Result<f64>| {
        v.push(rate?);
        stopped(interrupt)
    };
    for _ in 0..o.repeat {
        let e = PlantKind::Engine;
        take(&mut engine, loop_rate(sc, e, &spec, o.steps, None, stop))?;
        take(&mut old, loop_rate(&old_sc, e, &spec, o.steps, None, stop))?;
        take(&mut par1, parallel_rate(sc, &spec, o.steps, 1, stop))?;
        take(&mut batch, batch_rate(sc, &spec, o.steps, BATCH, stop))?;
        take(&mut par2, parallel_rate(sc, &spec, o.steps, 2, stop))?;
        let r = loop_rate(sc, e, &spec, o.steps, Some(&rrd), stop);
        take(&mut recorded, r)?;
        let m = loop_rate(sc, PlantKind::Model, &spec, o.steps * 20, None, stop);
        take(&mut model, m)?;
    }
    dir.close()?;
    let mut ns = std::collections::BTreeMap::new();
    for kind in ControllerKind::ALL {
        if kind == ControllerKind::PiPredictive {
            continue; // needs a relative-degree-1 model; the slider has 2
        }
        let spec = ControllerSpec::with_defaults(kind);
        let mut reps = Vec::new();
        for _ in 0..o.repeat {
            let ctrl = build_controller(&spec, &sc.nominal).map_err(anyhow::Error::from);
            take(&mut reps, ctrl.map(|c| controller_ns(c, UPDATES)))?;
        }
        ns.insert(kind.name().to_owned(), median(reps));
    }
    let formula = formula_nominal()?;
    let mut formula_ns = std::collections::BTreeMap::new();
    for kind in FORMULA_KINDS {
        let mut reps = Vec::new();
        for _ in 0..o.repeat {
            let ctrl = formula_controller(kind, &formula);
            take(&mut reps, ctrl.map(|c| controller_ns(c, UPDATES)))?;
        }
        formula_ns.insert(kind.name().to_owned(), median(reps));
    }
    let (e, r) = (median(engine), median(recorded));
    Ok(Report {
        scenario: sc.name.clone(),
        controller: spec.label.clone(),
        steps: o.steps,
        repeat: o.repeat,
        engine_steps_per_s: e,
        engine_joint_locked_steps_per_s: median(old.clone()),
        engine_speedup_over_joint_locked: e / median(old),
        parallel_speedup: median(par2) / median(par1),
        engine_batch_sliders: BATCH,
        engine_batch_slider_steps_per_s: median(batch.clone()),
        engine_batch_over_single: median(batch) / e,
        engine_recorded_steps_per_s: r,
        recording_overhead_pct: (e / r - 1.0) * 100.0,
        model_steps_per_s: median(model),
        controller_ns_per_update: ns,
        formula_controller_ns_per_update: formula_ns,
    })
}

/// The peak memory and wall time of `ngpc run [SCENARIO] --plant engine --duration SECONDS`,
/// run as a child of `exe` (the `ngpc` binary), with `--no-save` and with a recording and CSV
/// into a temporary folder. A signal caught by `interrupt` kills the child, waits for it and
/// removes the folder before it returns [`BenchError::Interrupted`]; the child dies with this
/// process too, however that ends (`PR_SET_PDEATHSIG`).
pub fn rss(
    exe: &Path,
    scenario: Option<&Path>,
    seconds: f64,
    interrupt: &Interrupt,
) -> Result<RssReport, BenchError> {
    let dir = temp_dir()?;
    let d = seconds.to_string();
    let rrd = dir.path().join("rss.rrd");
    let csv = dir.path().join("rss.csv");
    let scenario: Vec<String> = scenario.iter().map(|p| p.display().to_string()).collect();
    let mut base: Vec<&str> = vec!["run"];
    base.extend(scenario.iter().map(String::as_str));
    base.extend(["--plant", "engine", "--duration", &d]);
    let mut plain = base.clone();
    plain.push("--no-save");
    let (bare, t_bare) = child_peak_rss(exe, &plain, interrupt)?;
    let mut full = base.clone();
    full.extend([
        "--save",
        rrd.to_str().unwrap_or_default(),
        "--csv",
        csv.to_str().unwrap_or_default(),
    ]);
    let (with, t_with) = child_peak_rss(exe, &full, interrupt)?;
    let size = |p: &Path| {
        std::fs::metadata(p)
            .map(|m| m.len() as f64 / (1 << 20) as f64)
            .unwrap_or(0.0)
    };
    let report = RssReport {
        simulated_s: seconds,
        peak_rss_mib_no_outputs: bare,
        peak_rss_mib_recording_and_csv: with,
        wall_s_no_outputs: t_bare,
        wall_s_recording_and_csv: t_with,
        recording_mib: size(&rrd),
        csv_mib: size(&csv),
    };
    dir.close()?;
    Ok(report)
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
    results: Vec<Result<crate::run::RunResult, crate::sim::RunError>>,
    since: Instant,
) -> anyhow::Result<f64> {
    let elapsed = since.elapsed().as_secs_f64();
    let mut total = 0u64;
    for r in results {
        total += r?.trace.steps;
    }
    Ok(total as f64 / elapsed)
}

/// Updates per repetition of an update-time measurement (default 2 000 000: about 0.1 s for
/// the slowest kind, long enough that the clock's resolution does not matter).
const UPDATES: usize = 2_000_000;

/// The scenario whose nominal model [`Report::formula_controller_ns_per_update`] measures: the
/// Duffing slider written as formulas, built in so that `ngpc bench` runs from any folder.
const FORMULA_SCENARIO: &str = include_str!("../../models/scenarios/formula-duffing.toml");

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
    let nominal = crate::model::ModelSpec::Formula(std::sync::Arc::new(model.clone()));
    Ok(build_controller(
        &ControllerSpec::with_defaults(kind),
        &nominal,
    )?)
}

/// The states every update-time measurement cycles through: position within ±10 mm and
/// velocity within ±0.1 m/s, the range of the default step.
fn bench_states() -> Vec<[f64; 2]> {
    (0..1024)
        .map(|i| {
            [
                0.01 * ((i as f64) * 0.37).sin(),
                0.1 * ((i as f64) * 0.11).cos(),
            ]
        })
        .collect()
}

/// Nanoseconds per `update` + `commit` of `ctrl`, over `n` updates at [`bench_states`].
fn controller_ns(ctrl: Box<dyn Controller>, n: usize) -> f64 {
    let mut c = Running::new(ctrl);
    let reference = RefSample::constant(0.01);
    let states = bench_states();
    let t = Instant::now();
    let mut acc = 0.0;
    for k in 0..n {
        let state = &states[k & 1023];
        let input = ControlInput {
            time_s: k as f64 * 1e-3,
            period_s: 1e-3,
            state,
            reference: &reference,
        };
        let out = c.update(black_box(&input));
        c.commit(&input, out.u);
        acc += out.u;
    }
    black_box(acc);
    t.elapsed().as_secs_f64() * 1e9 / n as f64
}

/// How often the wait for a child looks for a signal, in ms (default 20: a signal is acted on
/// within that).
const CHILD_POLL_MS: u64 = 20;

/// Runs `exe ARGS` as a child and returns its peak resident set in MiB and its wall time; a
/// signal caught by `interrupt` meanwhile kills the child and waits for it.
fn child_peak_rss(
    exe: &Path,
    args: &[&str],
    interrupt: &Interrupt,
) -> Result<(f64, f64), BenchError> {
    use std::os::unix::process::CommandExt as _;
    stopped(interrupt)?;
    let t = Instant::now();
    // SAFETY: getpid is async-signal-safe.
    let parent = unsafe { libc::getpid() };
    let mut cmd = std::process::Command::new(exe);
    cmd.args(args).stdout(std::process::Stdio::null());
    // SAFETY: between fork and exec the child calls only prctl, getppid and raise, which are
    // async-signal-safe. It dies with its parent, also when the parent is killed outright or
    // exits at a second signal; a parent gone before the prctl is seen by getppid.
    unsafe {
        cmd.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            if libc::getppid() != parent {
                libc::raise(libc::SIGKILL);
            }
            Ok(())
        });
    }
    let child = cmd.spawn().map_err(anyhow::Error::from)?;
    let pid = child.id() as i32;
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value; wait4 fills it for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: wait4 on our own child, with valid out-pointers.
        let got = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if got < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return Err(anyhow::anyhow!("wait4: {e}").into());
        }
        if let Some(sig) = interrupt.caught() {
            if got == 0 {
                // SAFETY: kill and a blocking wait4 on our own child, not yet reaped.
                unsafe {
                    libc::kill(pid, libc::SIGKILL);
                    while libc::wait4(pid, &mut status, 0, &mut usage) < 0
                        && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted
                    {
                    }
                }
            }
            return Err(BenchError::Interrupted(sig));
        }
        if got == pid {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(CHILD_POLL_MS));
    }
    if !(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0) {
        return Err(anyhow::anyhow!("ngpc {} failed (status {status})", args.join(" ")).into());
    }
    // ru_maxrss is in KiB on Linux.
    Ok((usage.ru_maxrss as f64 / 1024.0, t.elapsed().as_secs_f64()))
}

/// A temporary folder `ngpc-bench-*` in the system's temporary folder (`TMPDIR`), removed
/// when it drops (an error or a signal included).
fn temp_dir() -> std::io::Result<tempfile::TempDir> {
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
            crate::model::ControlAffineModel::relative_degree(&formula),
            2
        );
        let reference = RefSample::constant(0.01);
        for kind in FORMULA_KINDS {
            let spec = ControllerSpec::with_defaults(kind);
            let mut family = Running::new(build_controller(&spec, &sc.nominal).unwrap());
            let mut by_formula = Running::new(formula_controller(kind, &formula).unwrap());
            for (k, state) in bench_states().iter().enumerate() {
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
