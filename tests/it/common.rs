//! Helpers shared by the integration tests: the closed loops and their analytic references,
//! the `ngpc` binary, copies of the shipped scenarios, JSON outputs, and bounded waits on a
//! child process for the files it writes.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use ngpc_testbed::control::{
    Controller, DisturbanceMode, DuffingPidPredictive, Gains, LinearPid, Ngpc, PidGains, Start,
};
use ngpc_testbed::model::{DuffingModel, DuffingParams};
use ngpc_testbed::plant::{ModelPlant, ModelPlantConfig, Plant};
use ngpc_testbed::reference::Reference;
use ngpc_testbed::sim::signals::{Signal, Trace};
use ngpc_testbed::sim::{LoopMode, LoopOptions, run_loop};

pub const P0: f64 = 20.0;

/// The step the closed loops follow, in m.
pub const STEP_M: f64 = 0.01;

pub fn gains() -> Gains {
    Gains::new(2, 3, 1.0).unwrap()
}

pub fn nominal() -> DuffingModel {
    DuffingModel::new(DuffingParams::PAPER).unwrap()
}

pub fn ngpc() -> Box<dyn Controller> {
    Box::new(Ngpc::new(nominal(), gains(), DisturbanceMode::Known { b_n: 0.0 }).unwrap())
}

pub fn observer(start: Start) -> Box<dyn Controller> {
    Box::new(
        Ngpc::new(
            nominal(),
            gains(),
            DisturbanceMode::Observer { p0: P0, start },
        )
        .unwrap(),
    )
}

pub fn integral(start: Start) -> Box<dyn Controller> {
    Box::new(
        Ngpc::new(
            nominal(),
            gains(),
            DisturbanceMode::Integral { p0: P0, start },
        )
        .unwrap(),
    )
}

pub fn pid_predictive(start: Start) -> Box<dyn Controller> {
    Box::new(DuffingPidPredictive::new(&nominal(), gains(), P0, start).unwrap())
}

pub fn pid() -> Box<dyn Controller> {
    Box::new(
        LinearPid::new(PidGains::pole_matched(&DuffingParams::PAPER, gains(), P0).unwrap())
            .unwrap(),
    )
}

/// The paper's slider without spring and damping: a free mass, for the laws of friction and
/// end stops.
pub fn free_params() -> DuffingParams {
    DuffingParams {
        damping_ns_m: 0.0,
        f1_n_m: 0.0,
        f3_n_m3: 0.0,
        ..DuffingParams::PAPER
    }
}

pub fn model_plant(params: DuffingParams, step_s: f64) -> ModelPlant<DuffingModel> {
    ModelPlant::new(ModelPlantConfig::new(params, step_s))
}

/// The closed loop's response to a step of [`STEP_M`].
pub fn step_response<P: Plant>(plant: &mut P, c: Box<dyn Controller>, opts: LoopOptions) -> Trace {
    run_loop(plant, c, &Reference::step(STEP_M), opts).unwrap()
}

pub fn sampled<P: Plant>(
    plant: &mut P,
    c: Box<dyn Controller>,
    period_steps: u32,
    duration_s: f64,
) -> Trace {
    step_response(plant, c, LoopOptions::new(period_steps, duration_s))
}

pub fn continuous<P: Plant>(
    plant: &mut P,
    c: Box<dyn Controller>,
    period_steps: u32,
    duration_s: f64,
) -> Trace {
    let opts = LoopOptions::new(period_steps, duration_s).mode(LoopMode::Continuous);
    step_response(plant, c, opts)
}

/// The closed-form solution of `e'' + k1 e' + k0 e = 0`, `e(0) = e0`, `e'(0) = 0`
/// (underdamped for the paper's gains).
pub fn analytic_error(k0: f64, k1: f64, e0: f64, t: f64) -> f64 {
    let sigma = k1 / 2.0;
    let w = (k0 - sigma * sigma).sqrt();
    e0 * (-sigma * t).exp() * ((w * t).cos() + sigma / w * (w * t).sin())
}

/// The largest |x(t) − x_analytic(t)| of a step response of [`STEP_M`] against the error
/// dynamics `e'' + k1 e' + k0 e = 0` of the paper's gains (eq. 59).
pub fn analytic_deviation(tr: &Trace) -> f64 {
    let k = gains().k;
    tr.col(Signal::Time)
        .iter()
        .zip(tr.col(Signal::Position))
        .map(|(t, x)| (x - (STEP_M - analytic_error(k[0], k[1], STEP_M, *t))).abs())
        .fold(0.0, f64::max)
}

/// The steady position of plain NGPC on a plant `true_p` when the controller knows `nom`:
/// the static balance `m_n·k0·(r − x) + f1_n·x + f3_n·x³ = f1·x + f3·x³`, solved by bisection.
pub fn ngpc_static_position(nom: &DuffingParams, true_p: &DuffingParams, k0: f64, r: f64) -> f64 {
    let f = |x: f64| {
        nom.mass_kg * k0 * (r - x) + nom.spring_force_n(x)
            - true_p.spring_force_n(x) * nom.kt_n_per_u / true_p.kt_n_per_u
    };
    bisect(f, 0.0, r)
}

/// Where plain NGPC designed for the paper's plant settles on the +20 % plant after a step of
/// [`STEP_M`] (Figure 6's offset, from the static balance).
pub fn plus20_ngpc_static_position() -> f64 {
    ngpc_static_position(
        &DuffingParams::PAPER,
        &DuffingParams::PAPER_PLUS_20,
        gains().k[0],
        STEP_M,
    )
}

/// The root of `f` in `[lo, hi]`, where `f(lo) > 0 > f(hi)`, by bisection.
pub fn bisect(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let (mut lo, mut hi) = (lo, hi);
    assert!(f(lo) > 0.0 && f(hi) < 0.0, "no sign change in [{lo}, {hi}]");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// The largest |a − b| over two equally long columns.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(
        a.len(),
        b.len(),
        "columns of different runs differ in length"
    );
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// Every signal of two traces, bit for bit, and the traces equally long.
pub fn assert_bit_identical(a: &Trace, b: &Trace, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: the traces differ in length");
    assert_eq!(a.steps, b.steps, "{what}: the physics steps differ");
    for &s in Signal::ALL {
        let (x, y) = (a.col(s), b.col(s));
        assert_eq!(x.len(), y.len(), "{what}: {s:?} differs in length");
        assert!(
            x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()),
            "{what}: {s:?} differs"
        );
    }
}

/// The crate's folder (where `models/` and `examples/` are).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `ngpc` binary, to run in `dir`.
pub fn ngpc_cmd(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ngpc"));
    c.current_dir(dir);
    c
}

/// Runs the `ngpc` binary in `dir`: (exit code, stdout, stderr).
pub fn ngpc_in(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = ngpc_cmd(dir).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs the `ngpc` binary in `dir`, which must succeed; its stdout.
pub fn ngpc_ok(dir: &Path, args: &[&str]) -> String {
    let (code, out, err) = ngpc_in(dir, args);
    assert_eq!(code, 0, "{args:?}: {err}");
    out
}

/// A finished child's output, which must be a success (else its stderr is the message).
pub fn assert_success(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The path of shipped scenario `name` (`models/scenarios/<name>.toml`).
pub fn scenario_path(name: &str) -> PathBuf {
    root().join("models/scenarios").join(format!("{name}.toml"))
}

/// The path of shipped scenario `name` (`models/scenarios/<name>.toml`), as text.
pub fn scenario_file(name: &str) -> String {
    scenario_path(name).display().to_string()
}

/// The text of shipped scenario `name`, its URDF path made absolute (so that a copy runs
/// from any folder), with each `(from, to)` applied once (every `from` must be there).
pub fn scenario_text(name: &str, edits: &[(&str, &str)]) -> String {
    let models = root()
        .join("models")
        .display()
        .to_string()
        .replace('\\', "/");
    let mut text = std::fs::read_to_string(scenario_path(name))
        .unwrap()
        .replace("urdf = \"../", &format!("urdf = \"{models}/"));
    for (from, to) in edits {
        assert!(text.contains(from), "{name}.toml has no `{from}`");
        text = text.replacen(from, to, 1);
    }
    text
}

/// Writes [`scenario_text`] to `dir/<name>.toml` (the file name the shipped scenario has, so
/// the copy's outputs are named alike); its path.
pub fn scenario_copy(dir: &Path, name: &str, edits: &[(&str, &str)]) -> String {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, scenario_text(name, edits)).unwrap();
    path.display().to_string()
}

/// A copy of shipped scenario `name` in `dir` that runs `duration_s` of simulated time: for
/// tests of what a study does with its runs, not of where a run goes.
pub fn short_scenario(dir: &Path, name: &str, duration_s: f64) -> String {
    let text = std::fs::read_to_string(scenario_path(name)).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("duration_s = "))
        .unwrap_or_else(|| panic!("{name}.toml has no duration_s"));
    scenario_copy(
        dir,
        name,
        &[(line, &format!("duration_s = {duration_s:?}"))],
    )
}

/// A JSON output of the binary.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// Summary rows without their wall time (the one field that differs between equal runs).
pub fn without_wall_time(mut rows: serde_json::Value) -> serde_json::Value {
    for r in rows.as_array_mut().unwrap() {
        r.as_object_mut().unwrap().remove("wall_time_s");
    }
    rows
}

/// Every file below `dir` (none if it does not exist; files that vanish while it looks, as a
/// running child's temporary files do, are passed over).
pub fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// The temporary (`.partial`) files below `dir`: an output not finished or not cleaned up.
pub fn partial_files(dir: &Path) -> Vec<PathBuf> {
    walk(dir)
        .into_iter()
        .filter(|p| p.to_string_lossy().ends_with(".partial"))
        .collect()
}

/// How long a test waits for a child to show it has got somewhere before it fails.
pub const READY_TIMEOUT: Duration = Duration::from_secs(120);

/// Waits until `ready()` holds, polling; fails the test, naming `what` and the child's
/// stderr, if the child exits first or [`READY_TIMEOUT`] passes.
pub fn wait_until(child: &mut Child, what: &str, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    loop {
        if ready() {
            return;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!(
                "the child exited ({status}) before {what}: {}",
                stderr_of(child)
            );
        }
        if start.elapsed() > READY_TIMEOUT {
            let _ = child.kill();
            panic!("no {what} after {READY_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Whether some file below `dir` whose name starts with `prefix` has grown past `bytes`.
pub fn grown(dir: &Path, prefix: &str, bytes: u64) -> bool {
    walk(dir).iter().any(|p| {
        p.file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with(prefix))
            && std::fs::metadata(p).is_ok_and(|m| m.len() > bytes)
    })
}

/// Sends `sig` to a child we spawned.
pub fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on a child we spawned and have not waited for.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
}

/// What a child (spawned with a piped stderr) wrote to stderr.
pub fn stderr_of(child: &mut Child) -> String {
    let mut err = String::new();
    if let Some(mut s) = child.stderr.take() {
        std::io::Read::read_to_string(&mut s, &mut err).unwrap();
    }
    err
}

/// A scenario whose joint-locked engine carriage flies through its joint limits within a step:
/// a cubic spring of 1e9 N/m^3 released at 0.3 m (stiffness 3·f3·x² = 2.7e8 N/m) and a 10 ms
/// step, far outside the engine's stability region (`check_step = false`: the step check
/// would refuse it). The model plant holds its end stop and runs to the end. Written to
/// `dir/diverge.toml`, `duration_s` long.
pub fn diverging_scenario(dir: &Path, duration_s: f64) -> PathBuf {
    let urdf = root().join("models/slider.urdf");
    let text = format!(
        "[plant]\nurdf = \"{}\"\nconstruction = \"joint-locked\"\ninitial_position_m = 0.3\nf3_n_m3 = 1e9\ncoulomb_n = 0.0\n\n[model]\nmass_kg = 1.0\ndamping_ns_m = 5.0\nf1_n_m = 100.0\nf3_n_m3 = 0.0\nkt_n_per_u = 1.0\n\n[[controller]]\nkind = \"ngpc\"\n\n[reference]\nkind = \"step\"\namplitude_m = 0.01\n\n[timing]\nstep_s = 0.01\ncontrol_period_s = 0.01\nduration_s = {duration_s:?}\ncheck_step = false\n",
        urdf.display().to_string().replace('\\', "/")
    );
    let path = dir.join("diverge.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Pushes the engine's carriage with `force_n` for `steps` ms; its acceleration over the
/// last half and the contact normal force and friction at the end.
pub fn push(sc: &ngpc_testbed::scenario::Scenario, force_n: f64, steps: usize) -> (f64, f64, f64) {
    use ngpc_testbed::plant::Plant;
    let mut p = sc.try_engine_plant().unwrap();
    p.command(force_n);
    let mut v_mid = 0.0;
    for k in 0..steps {
        p.step();
        if k == steps / 2 {
            v_mid = p.measure().velocity_m_s();
        }
    }
    let a = (p.measure().velocity_m_s() - v_mid) / ((steps - steps / 2 - 1) as f64 * 1e-3);
    let t = p.truth();
    (a, t.normal_force_n, t.friction_force_n)
}

/// The paper's Duffing slider as `kind = "duffing"` (nominal = true plant, 0.2 N of contact
/// friction), one controller of `kind` with the paper's design, a 10 mm step for 5 s, the model
/// plant's loop `model_loop`: written to `dir/fam.toml` and loaded. The family side of the
/// tests that hold a formula model against it.
pub fn duffing_family(
    dir: &Path,
    kind: &str,
    model_loop: &str,
) -> ngpc_testbed::scenario::Scenario {
    let text = format!(
        "name = \"f\"\n[plant]\nurdf = \"{}\"\ncoulomb_n = 0.2\n[model]\nmass_kg = 1.0\ndamping_ns_m = 5.0\nf1_n_m = 100.0\nf3_n_m3 = 500000.0\nkt_n_per_u = 1.0\n[[controller]]\nkind = \"{kind}\"\norder = 3\nhorizon_s = 1.0\np0 = 20.0\n[reference]\nkind = \"step\"\ninitial_m = 0.0\namplitude_m = 0.01\ntime_s = 0.0\n[timing]\nstep_s = 0.001\ncontrol_period_s = 0.001\nduration_s = 5.0\nmodel_loop = \"{model_loop}\"\n",
        root().join("models/slider.urdf").display(),
    );
    let path = dir.join("fam.toml");
    std::fs::write(&path, text).unwrap();
    ngpc_testbed::scenario::Scenario::load(&path).unwrap()
}

/// `ngpc run SCENARIO --no-save --summary dir/summary.json` with `args` after the scenario:
/// the exit code, stdout, stderr and the summary's rows (`null` where none was written).
pub fn run_summary(
    dir: &Path,
    scenario: &str,
    args: &[&str],
) -> (i32, String, String, serde_json::Value) {
    let summary = dir.join("summary.json");
    let _ = std::fs::remove_file(&summary);
    let mut all = vec!["run", scenario, "--no-save", "--summary"];
    all.push(summary.to_str().unwrap());
    all.extend_from_slice(args);
    let (code, out, err) = ngpc_in(dir, &all);
    let rows = if summary.exists() {
        read_json(&summary)
    } else {
        serde_json::Value::Null
    };
    (code, out, err, rows)
}
