//! Regression baselines for headless test suites: `ngpc check` runs scenarios and compares
//! every summary metric with a stored baseline (one JSON file per scenario, with an absolute
//! and a relative tolerance per metric written in the file); `--bless` writes or updates them.
//!
//! A baseline names its scenario by a path relative to the baseline's own folder (so a folder
//! of baselines and scenarios moved together still checks), the `--set` overrides it was
//! blessed with, and a hash of what makes the runs (the scenario's keys and values with the
//! overrides and its URDF's text: [`Overridden::content_hash`], no absolute path in it). When
//! the hash differs the check still compares, and says the scenario changed since it was
//! blessed, so that a move is read as the scenario's and not the code's; the verdict is the
//! comparison's alone.
//!
//! Both plan before they run, as `ngpc run` does: every baseline is read and every scenario
//! loaded first ([`plan_check`]), and `--bless` refuses two scenarios that would share one
//! baseline or a baseline on an input, then plans every baseline's file
//! ([`ngpc_output::atomic::Target`]) and renames them into place only when every scenario
//! has run ([`bless_all`]: all the baselines or none). A signal stops the run at hand at its
//! next tick and the rest are not run; what was checked is kept, nothing is blessed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::sweep::{Overridden, Setting, parse_fixed, relative_path};
use crate::Subject;
use crate::run::{self, Interrupt, Job, StudyError, Summary};
use ngpc_output::atomic::{Target, check_distinct};
use ngpc_scenario::arm::ArmScenario;
use ngpc_sim::input::Sig;
use ngpc_sim::plant::PlantKind;

/// The largest baseline file read, in bytes (1 MiB, as a scenario; one of the shipped ones
/// is 8 KiB).
pub const MAX_BASELINE_BYTES: u64 = 1 << 20;

/// The summary fields a baseline holds (the summary's metrics, [`Summary::METRICS`]).
pub const METRICS: &[&str] = Summary::METRICS;

/// The metrics an arm's baseline holds for each joint, as `JOINT.METRIC` (the summary JSON's
/// per-joint metrics); its tolerances name the metric and hold for every joint.
pub const ARM_METRICS: &[&str] = ngpc_output::arm::JOINT_METRICS;

/// How far a metric may move: `|now − baseline| ≤ abs + rel·max(|baseline|, |now|)` (near zero
/// the relative part vanishes and the absolute tolerance alone decides).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// Absolute, in the metric's unit.
    pub abs: f64,
    /// Relative to the baseline value.
    pub rel: f64,
}

/// The tolerance `--bless` writes for a metric (but [`default_tolerance`]'s exceptions):
/// results are deterministic on one machine (bit for bit), so this only absorbs another CPU's
/// or compiler's rounding: 1e-12 in the metric's unit, and 1e-6 of its value.
pub const DEFAULT_TOLERANCE: Tolerance = Tolerance {
    abs: 1e-12,
    rel: 1e-6,
};

/// The tolerance `--bless` writes for `metric`: [`DEFAULT_TOLERANCE`], but for
/// `overshoot_pct` an absolute 1e-6 (%, i.e. 1e-8 of the step): a run that does not overshoot
/// has an overshoot of rounding (7e-13 % on one machine, 2e-12 % on another), which is not a
/// move.
pub fn default_tolerance(metric: &str) -> Tolerance {
    match metric {
        "overshoot_pct" => Tolerance {
            abs: 1e-6,
            rel: DEFAULT_TOLERANCE.rel,
        },
        _ => DEFAULT_TOLERANCE,
    }
}

/// The bound `now` must stay within of `base`: `abs + rel·max(|base|, |now|)`.
pub fn bound(t: Tolerance, base: f64, now: f64) -> f64 {
    t.abs + t.rel * base.abs().max(now.abs())
}

/// One run of a baseline.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineRun {
    /// The plant.
    pub plant: PlantKind,
    /// The controller's label.
    pub controller: String,
    /// How it ended (`ok`, …).
    pub status: String,
    /// The metrics (null where the run has none, e.g. no overshoot for a sine).
    pub metrics: BTreeMap<String, Option<f64>>,
}

/// A scenario's baseline file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Baseline {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file, relative to the baseline's folder.
    pub scenario_file: String,
    /// The `--set KEY=VALUE` overrides it was blessed with (none: the file as written).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<String>,
    /// What makes the runs, hashed ([`Overridden::content_hash`], 16 hex digits); absent in a
    /// baseline blessed before it was stored (then no change is reported).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario_hash: Option<String>,
    /// The tolerance of each metric.
    pub tolerances: BTreeMap<String, Tolerance>,
    /// Every controller on both plants.
    pub runs: Vec<BaselineRun>,
}

/// A metric that moved beyond its tolerance (or a run that appeared, vanished or changed
/// status).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Moved {
    /// Scenario.
    pub scenario: String,
    /// Plant.
    pub plant: String,
    /// Controller.
    pub controller: String,
    /// Metric (or `status`, `run`).
    pub metric: String,
    /// The baseline's value.
    pub baseline: String,
    /// Now.
    pub now: String,
    /// `(now − baseline)/|baseline|`, e.g. `+3.10e-4` (`±inf` from 0, `-` where either is not a
    /// number).
    pub change: String,
    /// The bound it broke, in the metric's unit (`-` for a run or a status).
    pub bound: String,
    /// How many bounds it moved (infinite for a run, a status or a metric that appeared or
    /// vanished): [`worst_first`] orders by it.
    pub excess: f64,
}

/// The moves, the largest (in bounds) first; equal ones in the order found.
pub fn worst_first(moved: &mut [Moved]) {
    moved.sort_by(|a, b| b.excess.total_cmp(&a.excess));
}

/// How a scenario's runs went: every run's metrics, or a signal that stopped them.
enum Ran {
    Done(Vec<BaselineRun>),
    Interrupted(i32),
}

fn summaries(sc: &Subject, interrupt: Option<&Interrupt>) -> Result<Ran, StudyError> {
    let sc = match sc {
        Subject::Slider(sc) => sc,
        Subject::Arm(sc) => return arm_summaries(sc, interrupt),
    };
    let job = Job {
        plants: sc.plants(),
        outputs: run::Outputs {
            no_recording: true,
            ..Default::default()
        },
        interrupt: interrupt.cloned(),
        ..Default::default()
    };
    let done = run::execute(sc, &job)?;
    Ok(match done.interrupted {
        Some(sig) => Ran::Interrupted(sig),
        None => Ran::Done(runs_of(&done.summaries)),
    })
}

/// An arm scenario's runs as a baseline holds them: each controller on the engine plant (as
/// `ngpc run` runs it), its metrics per joint as `JOINT.METRIC` ([`ARM_METRICS`]), a run that
/// did not finish with its status and no metrics.
fn arm_summaries(sc: &ArmScenario, interrupt: Option<&Interrupt>) -> Result<Ran, StudyError> {
    let plants = [PlantKind::Engine];
    let done = crate::arm::execute(
        sc,
        &crate::arm::ArmJobRequest {
            plants: &plants,
            only: &[],
            duration_s: None,
            stop: interrupt.map(Interrupt::token),
            outputs: &crate::arm::ArmOutputs::default(),
            keep_traces: false,
        },
    )?;
    if let Some(sig) = done.interrupted {
        return Ok(Ran::Interrupted(sig as i32));
    }
    let mut runs: Vec<BaselineRun> = done
        .runs
        .iter()
        .map(|r| BaselineRun {
            plant: r.plant,
            controller: r.label.clone(),
            status: "ok".to_owned(),
            metrics: ngpc_output::arm::joint_metrics(sc, &r.trace.metrics)
                .into_iter()
                .collect(),
        })
        .collect();
    runs.extend(done.failures.iter().map(|f| BaselineRun {
        plant: f.plant,
        controller: f.label.clone(),
        status: f.status().to_owned(),
        metrics: BTreeMap::new(),
    }));
    Ok(Ran::Done(runs))
}

fn runs_of(rows: &[Summary]) -> Vec<BaselineRun> {
    rows.iter()
        .map(|r| {
            let v = serde_json::to_value(r).expect("summaries serialise");
            BaselineRun {
                plant: r.plant,
                controller: r.controller.clone(),
                status: v["status"].as_str().unwrap_or_default().to_owned(),
                metrics: METRICS
                    .iter()
                    .map(|m| (m.to_string(), v.get(*m).and_then(|x| x.as_f64())))
                    .collect(),
            }
        })
        .collect()
}

/// The baseline file of a scenario named `name` in `dir`.
pub fn baseline_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{}.json", run::file_name_for(name)))
}

fn bad(e: impl std::fmt::Display) -> StudyError {
    StudyError::Refused(e.to_string())
}

/// `e` told as baseline `path`'s (refused or failed as it was).
fn of_baseline(path: &Path, e: StudyError) -> StudyError {
    e.prefixed(&format!("baseline {}: ", path.display()))
}

/// The metrics a baseline of `sc` holds (its tolerances name them).
fn metrics_of(sc: &Subject) -> &'static [&'static str] {
    match sc {
        Subject::Slider(_) => METRICS,
        Subject::Arm(_) => ARM_METRICS,
    }
}

/// A scenario loaded with its overrides, and the hash of what makes its runs.
struct Loaded {
    scenario: Subject,
    hash: String,
}

fn load(path: &Path, settings: &[Setting]) -> Result<Loaded, StudyError> {
    let o = Overridden::read(Some(path), settings)?;
    let (scenario, hash) = Subject::overridden(&o)?;
    Ok(Loaded {
        scenario,
        hash: format!("{hash:016x}"),
    })
}

/// The scenarios named, loaded with `settings`, each file once (one named twice is refused).
fn load_scenarios(paths: &[PathBuf], settings: &[Setting]) -> Result<Vec<Loaded>, StudyError> {
    let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
    let mut out = Vec::new();
    for p in paths {
        let sc = load(p, settings)?;
        let c = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
        if let Some((_, first)) = seen.iter().find(|(q, _)| *q == c) {
            return Err(bad(format!(
                "{}: the scenario {} is named twice; name each scenario once",
                p.display(),
                first.display()
            )));
        }
        seen.push((c, p));
        out.push(sc);
    }
    Ok(out)
}

/// One baseline to check: its file, what it holds, and the scenario it was blessed from.
pub struct Planned {
    /// The baseline file.
    pub path: PathBuf,
    baseline: Baseline,
    scenario: Subject,
    /// Whether the scenario changed since it was blessed (its hash differs).
    pub changed: bool,
}

/// How to write the baselines of `scenarios` into `dir`, for a message.
fn bless_hint(scenarios: &str, dir: &Path) -> String {
    format!(
        "write it with: ngpc check {scenarios} --baseline {} --bless",
        dir.display()
    )
}

/// Baseline `path` planned: read, its overrides parsed, its scenario (relative to the
/// baseline's folder) loaded and hashed; `named`, the scenario the user named for it, must be
/// that file. Every error names the baseline.
fn plan_one(path: PathBuf, named: Option<&Path>) -> Result<Planned, StudyError> {
    let baseline = read(&path)?;
    let folder = path.parent().unwrap_or(Path::new("."));
    let blessed_from = folder.join(&baseline.scenario_file);
    if let Some(named) = named {
        let same = |p: &Path| std::fs::canonicalize(p).ok();
        if same(named) != same(&blessed_from) {
            return Err(bad(format!(
                "{}: its baseline {} was blessed from {}, another file; name that \
                 scenario, or bless this one into another folder",
                named.display(),
                path.display(),
                blessed_from.display()
            )));
        }
    }
    let settings: Vec<Setting> = baseline
        .set
        .iter()
        .map(|a| parse_fixed(a))
        .collect::<Result<_, _>>()
        .map_err(|e| bad(format!("baseline {}: set: {e}", path.display())))?;
    let hint = if blessed_from.exists() {
        String::new()
    } else {
        format!(
            " (scenario_file is relative to the baseline's folder: move the scenario with its \
             baseline, or bless it again: {})",
            bless_hint("SCENARIO", folder)
        )
    };
    let loaded = load(&blessed_from, &settings).map_err(|e| {
        bad(format!(
            "baseline {}: scenario_file = \"{}\": {e}{hint}",
            path.display(),
            baseline.scenario_file
        ))
    })?;
    let changed = baseline
        .scenario_hash
        .as_ref()
        .is_some_and(|h| *h != loaded.hash);
    Ok(Planned {
        path,
        baseline,
        scenario: loaded.scenario,
        changed,
    })
}

/// The baselines to check: those of the scenarios named (each must be the scenario its
/// baseline was blessed from, else the check would run another one), or every `*.json` in
/// `dir`, sorted; each read and its scenario loaded before anything runs. A missing baseline
/// says how to bless it.
pub fn plan_check(scenarios: &[PathBuf], dir: &Path) -> Result<Vec<Planned>, StudyError> {
    let files: Vec<(PathBuf, Option<&Path>)> = if scenarios.is_empty() {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| {
                bad(format!(
                    "--baseline {}: {e}; {}",
                    dir.display(),
                    bless_hint("SCENARIO...", dir).replace("write it", "write baselines")
                ))
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        v.sort();
        v.into_iter().map(|p| (p, None)).collect()
    } else {
        let loaded = load_scenarios(scenarios, &[])?;
        let mut v = Vec::new();
        for (sc, p) in loaded.iter().zip(scenarios) {
            let b = baseline_path(dir, sc.scenario.name());
            if !b.exists() {
                return Err(bad(format!(
                    "{}: no baseline for scenario `{}` ({}); {}",
                    b.display(),
                    sc.scenario.name(),
                    p.display(),
                    bless_hint(&p.display().to_string(), dir)
                )));
            }
            v.push((b, Some(p.as_path())));
        }
        v
    };
    if files.is_empty() {
        return Err(bad(format!(
            "{}: no baselines (*.json); {}",
            dir.display(),
            bless_hint("SCENARIO...", dir).replace("write it", "write them")
        )));
    }
    files
        .into_iter()
        .map(|(path, named)| plan_one(path, named))
        .collect()
}

/// One baseline checked.
pub struct CheckResult {
    /// The baseline file.
    pub path: PathBuf,
    /// What moved, in the order found ([`worst_first`] orders them).
    pub moved: Vec<Moved>,
    /// Whether its scenario changed since it was blessed.
    pub changed: bool,
}

/// What [`check_all`] did.
pub struct Checked {
    /// Each baseline checked, in order, with what moved.
    pub results: Vec<CheckResult>,
    /// The baselines planned.
    pub planned: usize,
    /// The signal that stopped it, if one did (the baseline at hand is not in `results`).
    pub interrupted: Option<i32>,
}

/// Runs each planned baseline's scenario and lists what moved, calling `each` as each is
/// done; a signal caught by `interrupt` stops the run at hand and the rest.
pub fn check_all(
    plan: &[Planned],
    interrupt: Option<&Interrupt>,
    each: &mut dyn FnMut(&CheckResult),
) -> Result<Checked, StudyError> {
    let mut done = Checked {
        results: Vec::new(),
        planned: plan.len(),
        interrupted: None,
    };
    for p in plan {
        if let Some(sig) = interrupt.and_then(Interrupt::caught) {
            done.interrupted = Some(sig);
            break;
        }
        match summaries(&p.scenario, interrupt).map_err(|e| of_baseline(&p.path, e))? {
            Ran::Interrupted(sig) => {
                done.interrupted = Some(sig);
                break;
            }
            Ran::Done(now) => {
                let r = CheckResult {
                    path: p.path.clone(),
                    moved: compare(&p.baseline, &now),
                    changed: p.changed,
                };
                each(&r);
                done.results.push(r);
            }
        }
    }
    Ok(done)
}

/// Runs the scenario a baseline names and lists what moved.
pub fn check(path: &Path) -> Result<Vec<Moved>, StudyError> {
    let p = plan_one(path.to_owned(), None)?;
    match summaries(&p.scenario, None).map_err(|e| of_baseline(path, e))? {
        Ran::Done(now) => Ok(compare(&p.baseline, &now)),
        Ran::Interrupted(sig) => Err(StudyError::Interrupted(sig)),
    }
}

/// What [`bless_all`] did.
pub struct Blessed {
    /// The baselines written, in the scenarios' order (none when interrupted).
    pub written: Vec<PathBuf>,
    /// The scenarios whose runs finished.
    pub run: usize,
    /// The scenarios named.
    pub planned: usize,
    /// The signal that stopped it, if one did.
    pub interrupted: Option<i32>,
}

/// A baseline `--bless` will write: its file planned, its scenario and its tolerances.
struct ToBless {
    target: Target,
    scenario: Subject,
    scenario_file: String,
    hash: String,
    tolerances: BTreeMap<String, Tolerance>,
}

/// Checks and plans every baseline `--bless` writes, before anything runs: no two scenarios
/// on one baseline, no baseline on a scenario or a URDF, no unreadable baseline overwritten
/// (a typo in a tolerance is refused, not replaced with the defaults), each file planned
/// beside its target.
fn plan_bless(
    paths: &[PathBuf],
    dir: &Path,
    settings: &[Setting],
) -> Result<Vec<ToBless>, StudyError> {
    if paths.is_empty() {
        return Err(bad("--bless needs the scenario files to bless"));
    }
    let scenarios = load_scenarios(paths, settings)?;
    let targets: Vec<PathBuf> = scenarios
        .iter()
        .map(|sc| baseline_path(dir, sc.scenario.name()))
        .collect();
    for (i, t) in targets.iter().enumerate() {
        if let Some(j) = targets[..i].iter().position(|u| u == t) {
            return Err(bad(format!(
                "{} and {} are both scenario `{}`: one baseline {} cannot hold both; give one \
                 another `name`, or bless them into separate folders",
                paths[j].display(),
                paths[i].display(),
                scenarios[i].scenario.name(),
                t.display()
            )));
        }
    }
    let outputs: Vec<(&str, &Path)> = targets
        .iter()
        .map(|t| ("the baseline", t.as_path()))
        .collect();
    let mut inputs: Vec<(&str, &Path)> = Vec::new();
    for (sc, p) in scenarios.iter().zip(paths) {
        inputs.push(("a scenario", p));
        inputs.extend(sc.scenario.urdfs().into_iter().map(|u| ("a URDF", u)));
    }
    check_distinct(&outputs, &inputs)?;
    let mut out = Vec::new();
    for ((sc, p), path) in scenarios.into_iter().zip(paths).zip(targets) {
        let mut tolerances: BTreeMap<String, Tolerance> = metrics_of(&sc.scenario)
            .iter()
            .map(|m| (m.to_string(), default_tolerance(m)))
            .collect();
        // A folder there is refused by the plan, before it is read as a baseline.
        let target = Target::plan(&path)?;
        if path.exists() {
            tolerances.extend(read(&path)?.tolerances);
        }
        out.push(ToBless {
            target,
            // Relative to the baseline's folder, whether or not it exists yet.
            scenario_file: relative_path(dir, p)
                .display()
                .to_string()
                .replace('\\', "/"),
            scenario: sc.scenario,
            hash: sc.hash,
            tolerances,
        });
    }
    Ok(out)
}

/// Runs every scenario (with the `--set` overrides `settings`, stored in each baseline) and
/// writes their baselines into `dir` (tolerances kept where a file already had them): all of
/// them, renamed into place once every scenario has run, or none (bad input before any run; a
/// signal caught by `interrupt` leaves every baseline as it was).
pub fn bless_all(
    paths: &[PathBuf],
    dir: &Path,
    settings: &[Setting],
    interrupt: Option<&Interrupt>,
) -> Result<Blessed, StudyError> {
    let plan = plan_bless(paths, dir, settings)?;
    let mut done = Blessed {
        written: Vec::new(),
        run: 0,
        planned: plan.len(),
        interrupted: None,
    };
    let mut texts = Vec::new();
    for b in &plan {
        let caught = interrupt.and_then(Interrupt::caught);
        let ran = match caught {
            Some(sig) => Ran::Interrupted(sig),
            None => summaries(&b.scenario, interrupt)?,
        };
        let runs = match ran {
            Ran::Interrupted(sig) => {
                done.interrupted = Some(sig);
                // The planned files are removed as they drop.
                return Ok(done);
            }
            Ran::Done(runs) => runs,
        };
        done.run += 1;
        let baseline = Baseline {
            scenario: b.scenario.name().to_owned(),
            scenario_file: b.scenario_file.clone(),
            set: settings.iter().map(|s| s.arg.clone()).collect(),
            scenario_hash: Some(b.hash.clone()),
            tolerances: b.tolerances.clone(),
            runs,
        };
        texts.push(serde_json::to_string_pretty(&baseline).expect("serialises") + "\n");
    }
    for (b, text) in plan.iter().zip(&texts) {
        b.target.write_all(text.as_bytes())?;
    }
    let paths: Vec<PathBuf> = plan.iter().map(|b| b.target.path().to_owned()).collect();
    ngpc_output::atomic::commit_all(plan.into_iter().map(|b| b.target))?;
    done.written.extend(paths);
    Ok(done)
}

/// Runs `scenario_path` and writes its baseline into `dir` ([`bless_all`] of one).
pub fn bless(scenario_path: &Path, dir: &Path) -> Result<PathBuf, StudyError> {
    let done = bless_all(&[scenario_path.to_owned()], dir, &[], None)?;
    Ok(done
        .written
        .into_iter()
        .next()
        .expect("one scenario, no interrupt"))
}

/// Reads a baseline file (within [`MAX_BASELINE_BYTES`], UTF-8, a byte-order mark skipped as
/// in a scenario: see [`ngpc_sim::input`]); its tolerances must name metrics the summary has,
/// each with a finite `abs` and `rel` ≥ 0.
pub fn read(path: &Path) -> Result<Baseline, StudyError> {
    let text = ngpc_sim::input::read_text(path, "baseline", MAX_BASELINE_BYTES)
        .map_err(|e| StudyError::Refused(e.to_string()))?;
    let b: Baseline = serde_json::from_str(&text)
        .map_err(|e| StudyError::Refused(format!("{}: not a baseline: {e}", path.display())))?;
    for (key, t) in &b.tolerances {
        if !METRICS.contains(&key.as_str()) && !ARM_METRICS.contains(&key.as_str()) {
            return Err(StudyError::Refused(format!(
                "{}: tolerances.{key}: not a metric of the summary; allowed: {} (an arm's, for \
                 every joint: {})",
                path.display(),
                METRICS.join(", "),
                ARM_METRICS.join(", ")
            )));
        }
        for (field, v) in [("abs", t.abs), ("rel", t.rel)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(StudyError::Refused(format!(
                    "{}: tolerances.{key}.{field} = {}: must be finite and >= 0",
                    path.display(),
                    ngpc_sim::input::Num(v)
                )));
            }
        }
    }
    Ok(b)
}

/// A metric's baseline and current values compared: `None` when within its tolerance, else
/// (change, bound, excess) as [`Moved`] shows them.
fn judge(t: Tolerance, base: Option<f64>, now: Option<f64>) -> Option<(String, String, f64)> {
    match (base, now) {
        (None, None) => None,
        (Some(x), Some(y)) => {
            let b = bound(t, x, y);
            let d = (y - x).abs();
            if d <= b {
                return None;
            }
            // From 0 the relative change is infinite, signed.
            let change = if x != 0.0 {
                let c = (y - x) / x.abs();
                format!("{}{}", if c > 0.0 { "+" } else { "" }, Sig::digits(c, 3))
            } else if y > 0.0 {
                "+inf".into()
            } else {
                "-inf".into()
            };
            let excess = if b > 0.0 { d / b } else { f64::INFINITY };
            Some((change, Sig::digits(b, 2).to_string(), excess))
        }
        _ => Some(("-".into(), "-".into(), f64::INFINITY)),
    }
}

/// What moved between a baseline and the runs of its scenario now.
fn compare(b: &Baseline, now: &[BaselineRun]) -> Vec<Moved> {
    let mut moved = Vec::new();
    let show = |v: Option<f64>| v.map_or("null".to_owned(), |x| format!("{x:e}"));
    let mv = |r: &BaselineRun, metric: &str, base: String, now: String| Moved {
        scenario: b.scenario.clone(),
        plant: r.plant.to_string(),
        controller: r.controller.clone(),
        metric: metric.to_owned(),
        baseline: base,
        now,
        change: "-".into(),
        bound: "-".into(),
        excess: f64::INFINITY,
    };
    for old in &b.runs {
        let Some(new) = now
            .iter()
            .find(|n| n.plant == old.plant && n.controller == old.controller)
        else {
            moved.push(mv(old, "run", "present".into(), "absent".into()));
            continue;
        };
        if new.status != old.status {
            moved.push(mv(old, "status", old.status.clone(), new.status.clone()));
        }
        // Both ways: a metric the baseline lacks, or one the run does not produce, is a move.
        for m in new.metrics.keys().filter(|m| !old.metrics.contains_key(*m)) {
            let cur = new.metrics.get(m).copied().flatten();
            moved.push(mv(old, m, "absent".into(), show(cur)));
        }
        for (m, base) in &old.metrics {
            if !new.metrics.contains_key(m) {
                moved.push(mv(old, m, show(*base), "absent".into()));
                continue;
            }
            // An arm's `JOINT.METRIC` takes the tolerance of its METRIC.
            let kind = m.rsplit_once('.').map_or(m.as_str(), |(_, k)| k);
            let tol = b
                .tolerances
                .get(m)
                .or_else(|| b.tolerances.get(kind))
                .copied()
                .unwrap_or_else(|| default_tolerance(kind));
            let cur = new.metrics.get(m).copied().flatten();
            if let Some((change, bound, excess)) = judge(tol, *base, cur) {
                moved.push(Moved {
                    change,
                    bound,
                    excess,
                    ..mv(old, m, show(*base), show(cur))
                });
            }
        }
    }
    for new in now {
        if !b
            .runs
            .iter()
            .any(|o| o.plant == new.plant && o.controller == new.controller)
        {
            moved.push(mv(new, "run", "absent".into(), "present".into()));
        }
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_zero_values_meet_the_absolute_tolerance_and_others_the_relative() {
        let o = default_tolerance("overshoot_pct");
        // Rounding around 0 % overshoot is not a move.
        assert!(judge(o, Some(7e-13), Some(2e-12)).is_none());
        // A real overshoot moving by 1e-5 of itself is.
        let (change, bound, excess) = judge(o, Some(24.3), Some(24.3 * (1.0 + 1e-5))).unwrap();
        assert_eq!(change, "+1.00e-5");
        assert_eq!(bound, "2.5e-5");
        assert!(excess > 9.0 && excess < 10.0, "{excess}");
        // 1e-6 of a value is within, 1e-12 absolute near zero is within, 2e-12 is not.
        let d = DEFAULT_TOLERANCE;
        assert!(judge(d, Some(0.01), Some(0.01 * (1.0 + 0.9e-6))).is_none());
        assert!(judge(d, Some(0.0), Some(0.9e-12)).is_none());
        let (change, _, _) = judge(d, Some(0.0), Some(2e-12)).unwrap();
        assert_eq!(change, "+inf");
        // A metric that appears or vanishes is always a move, and the worst.
        assert_eq!(judge(d, Some(1.0), None).unwrap().2, f64::INFINITY);
    }
}
