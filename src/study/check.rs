//! Regression baselines for headless test suites: `ngpc check` runs scenarios and compares
//! every summary metric with a stored baseline (one JSON file per scenario, with an absolute
//! and a relative tolerance per metric written in the file); `--bless` writes or updates them.
//!
//! Both plan before they run, as `ngpc run` does: every baseline is read and every scenario
//! loaded first ([`plan_check`]), and `--bless` refuses two scenarios that would share one
//! baseline or a baseline on an input, then plans every baseline's file
//! ([`crate::output::atomic::Target`]) and renames them into place only when every scenario
//! has run ([`bless_all`]: all the baselines or none). A signal stops the run at hand at its
//! next tick and the rest are not run; what was checked is kept, nothing is blessed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::output::atomic::{Target, check_distinct};
use crate::plant::PlantKind;
use crate::run::{self, Failure, Interrupt, Job, Summary};
use crate::scenario::Scenario;

/// The largest baseline file read, in bytes (1 MiB, as a scenario; one of the shipped ones
/// is 8 KiB).
pub const MAX_BASELINE_BYTES: u64 = 1 << 20;

/// The summary fields a baseline holds (the summary's metrics, [`Summary::METRICS`]).
pub const METRICS: &[&str] = Summary::METRICS;

/// How far a metric may move: `|now − baseline| ≤ abs + rel·|baseline|`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// Absolute, in the metric's unit.
    pub abs: f64,
    /// Relative to the baseline value.
    pub rel: f64,
}

/// The tolerance `--bless` writes for every metric: results are deterministic on one machine
/// (bit for bit), so this only absorbs another CPU's or compiler's rounding.
pub const DEFAULT_TOLERANCE: Tolerance = Tolerance {
    abs: 1e-12,
    rel: 1e-6,
};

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
    /// How much it may move.
    pub allowed: String,
}

/// How a scenario's runs went: every run's metrics, or a signal that stopped them.
enum Ran {
    Done(Vec<BaselineRun>),
    Interrupted(i32),
}

fn summaries(sc: &Scenario, interrupt: Option<&Interrupt>) -> Result<Ran, Failure> {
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

fn relative(from: &Path, to: &Path) -> String {
    let (a, b) = (
        std::fs::canonicalize(from).unwrap_or_else(|_| from.to_owned()),
        std::fs::canonicalize(to).unwrap_or_else(|_| to.to_owned()),
    );
    let (ac, bc): (Vec<_>, Vec<_>) = (a.components().collect(), b.components().collect());
    let common = ac.iter().zip(&bc).take_while(|(x, y)| x == y).count();
    let mut p = PathBuf::new();
    for _ in common..ac.len() {
        p.push("..");
    }
    for c in &bc[common..] {
        p.push(c);
    }
    p.display().to_string()
}

/// The baseline file of `sc` in `dir`.
pub fn baseline_path(dir: &Path, sc: &Scenario) -> PathBuf {
    dir.join(format!("{}.json", run::file_name_for(&sc.name)))
}

fn bad(e: impl std::fmt::Display) -> Failure {
    Failure::BadInput(e.to_string())
}

/// The scenarios named, loaded, each file once (one named twice is refused).
fn load_scenarios(paths: &[PathBuf]) -> Result<Vec<Scenario>, Failure> {
    let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
    let mut out = Vec::new();
    for p in paths {
        let sc = Scenario::load(p).map_err(bad)?;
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
    scenario: Scenario,
}

/// The baselines to check: those of the scenarios named (each must be the scenario its
/// baseline was blessed from, else the check would run another one), or every `*.json` in
/// `dir`, sorted; each read and its scenario loaded before anything runs.
pub fn plan_check(scenarios: &[PathBuf], dir: &Path) -> Result<Vec<Planned>, Failure> {
    let files: Vec<(PathBuf, Option<&Path>)> = if scenarios.is_empty() {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| bad(format!("{}: {e}", dir.display())))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        v.sort();
        v.into_iter().map(|p| (p, None)).collect()
    } else {
        let loaded = load_scenarios(scenarios)?;
        loaded
            .iter()
            .zip(scenarios)
            .map(|(sc, p)| (baseline_path(dir, sc), Some(p.as_path())))
            .collect()
    };
    if files.is_empty() {
        return Err(bad(format!("{}: no baselines", dir.display())));
    }
    files
        .into_iter()
        .map(|(path, named)| {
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
            let scenario = Scenario::load(&blessed_from).map_err(bad)?;
            Ok(Planned {
                path,
                baseline,
                scenario,
            })
        })
        .collect()
}

/// What [`check_all`] did.
pub struct Checked {
    /// Each baseline checked, in order, with what moved.
    pub results: Vec<(PathBuf, Vec<Moved>)>,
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
    each: &mut dyn FnMut(&Path, &[Moved]),
) -> Result<Checked, Failure> {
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
        match summaries(&p.scenario, interrupt)? {
            Ran::Interrupted(sig) => {
                done.interrupted = Some(sig);
                break;
            }
            Ran::Done(now) => {
                let moved = compare(&p.baseline, &now);
                each(&p.path, &moved);
                done.results.push((p.path.clone(), moved));
            }
        }
    }
    Ok(done)
}

/// Runs the scenario a baseline names and lists what moved.
pub fn check(path: &Path) -> Result<Vec<Moved>, Failure> {
    let b = read(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let sc = Scenario::load(&dir.join(&b.scenario_file)).map_err(bad)?;
    match summaries(&sc, None)? {
        Ran::Done(now) => Ok(compare(&b, &now)),
        Ran::Interrupted(sig) => Err(Failure::Failed(format!(
            "interrupted by {}",
            run::signal_name(sig)
        ))),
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
    scenario: Scenario,
    scenario_file: String,
    tolerances: BTreeMap<String, Tolerance>,
}

/// Checks and plans every baseline `--bless` writes, before anything runs: no two scenarios
/// on one baseline, no baseline on a scenario or a URDF, no unreadable baseline overwritten
/// (a typo in a tolerance is refused, not replaced with the defaults), each file planned
/// beside its target.
fn plan_bless(paths: &[PathBuf], dir: &Path) -> Result<Vec<ToBless>, Failure> {
    if paths.is_empty() {
        return Err(bad("--bless needs the scenario files to bless"));
    }
    let scenarios = load_scenarios(paths)?;
    let targets: Vec<PathBuf> = scenarios.iter().map(|sc| baseline_path(dir, sc)).collect();
    for (i, t) in targets.iter().enumerate() {
        if let Some(j) = targets[..i].iter().position(|u| u == t) {
            return Err(bad(format!(
                "{} and {} are both scenario `{}`: one baseline {} cannot hold both; give one \
                 another `name`, or bless them into separate folders",
                paths[j].display(),
                paths[i].display(),
                scenarios[i].name,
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
        inputs.push(("a URDF", &sc.slider.source));
    }
    check_distinct(&outputs, &inputs)?;
    let mut out = Vec::new();
    for ((sc, p), path) in scenarios.into_iter().zip(paths).zip(targets) {
        let mut tolerances: BTreeMap<String, Tolerance> = METRICS
            .iter()
            .map(|m| (m.to_string(), DEFAULT_TOLERANCE))
            .collect();
        // A folder there is refused by the plan, before it is read as a baseline.
        let target = Target::plan(&path)?;
        if path.exists() {
            tolerances.extend(read(&path)?.tolerances);
        }
        out.push(ToBless {
            target,
            scenario_file: relative(dir, p),
            scenario: sc,
            tolerances,
        });
    }
    Ok(out)
}

/// Runs every scenario and writes their baselines into `dir` (tolerances kept where a file
/// already had them): all of them, renamed into place once every scenario has run, or none
/// (bad input before any run; a signal caught by `interrupt` leaves every baseline as it was).
pub fn bless_all(
    paths: &[PathBuf],
    dir: &Path,
    interrupt: Option<&Interrupt>,
) -> Result<Blessed, Failure> {
    let plan = plan_bless(paths, dir)?;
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
            scenario: b.scenario.name.clone(),
            scenario_file: b.scenario_file.clone(),
            tolerances: b.tolerances.clone(),
            runs,
        };
        texts.push(serde_json::to_string_pretty(&baseline).expect("serialises") + "\n");
    }
    for (b, text) in plan.iter().zip(&texts) {
        b.target.write_all(text.as_bytes())?;
    }
    let paths: Vec<PathBuf> = plan.iter().map(|b| b.target.path().to_owned()).collect();
    crate::output::atomic::commit_all(plan.into_iter().map(|b| b.target))?;
    done.written.extend(paths);
    Ok(done)
}

/// Runs `scenario_path` and writes its baseline into `dir` ([`bless_all`] of one).
pub fn bless(scenario_path: &Path, dir: &Path) -> Result<PathBuf, Failure> {
    let done = bless_all(&[scenario_path.to_owned()], dir, None)?;
    Ok(done
        .written
        .into_iter()
        .next()
        .expect("one scenario, no interrupt"))
}

/// Reads a baseline file (within [`MAX_BASELINE_BYTES`], UTF-8, a byte-order mark skipped as
/// in a scenario: see [`crate::input`]); its tolerances must name metrics the summary has,
/// each with a finite `abs` and `rel` ≥ 0.
pub fn read(path: &Path) -> Result<Baseline, Failure> {
    let text = crate::input::read_text(path, "baseline", MAX_BASELINE_BYTES)
        .map_err(|e| Failure::BadInput(e.to_string()))?;
    let b: Baseline = serde_json::from_str(&text)
        .map_err(|e| Failure::BadInput(format!("{}: not a baseline: {e}", path.display())))?;
    for (key, t) in &b.tolerances {
        if !METRICS.contains(&key.as_str()) {
            return Err(Failure::BadInput(format!(
                "{}: tolerances.{key}: not a metric of the summary; allowed: {}",
                path.display(),
                METRICS.join(", ")
            )));
        }
        for (field, v) in [("abs", t.abs), ("rel", t.rel)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Failure::BadInput(format!(
                    "{}: tolerances.{key}.{field} = {}: must be finite and >= 0",
                    path.display(),
                    crate::input::Num(v)
                )));
            }
        }
    }
    Ok(b)
}

/// What moved between a baseline and the runs of its scenario now.
fn compare(b: &Baseline, now: &[BaselineRun]) -> Vec<Moved> {
    let mut moved = Vec::new();
    let show = |v: Option<f64>| v.map_or("null".to_owned(), |x| format!("{x:e}"));
    let mv = |r: &BaselineRun, metric: &str, base: String, now: String, allowed: String| Moved {
        scenario: b.scenario.clone(),
        plant: r.plant.to_string(),
        controller: r.controller.clone(),
        metric: metric.to_owned(),
        baseline: base,
        now,
        allowed,
    };
    for old in &b.runs {
        let Some(new) = now
            .iter()
            .find(|n| n.plant == old.plant && n.controller == old.controller)
        else {
            moved.push(mv(
                old,
                "run",
                "present".into(),
                "absent".into(),
                "-".into(),
            ));
            continue;
        };
        if new.status != old.status {
            moved.push(mv(
                old,
                "status",
                old.status.clone(),
                new.status.clone(),
                "equal".into(),
            ));
        }
        // Both ways: a metric the baseline lacks, or one the run does not produce, is a move.
        for m in new.metrics.keys().filter(|m| !old.metrics.contains_key(*m)) {
            let cur = new.metrics.get(m).copied().flatten();
            moved.push(mv(old, m, "absent".into(), show(cur), "-".into()));
        }
        for (m, base) in &old.metrics {
            if !new.metrics.contains_key(m) {
                moved.push(mv(old, m, show(*base), "absent".into(), "-".into()));
                continue;
            }
            let tol = b.tolerances.get(m).copied().unwrap_or(DEFAULT_TOLERANCE);
            let cur = new.metrics.get(m).copied().flatten();
            let ok = match (base, cur) {
                (None, None) => true,
                (Some(x), Some(y)) => (y - x).abs() <= tol.abs + tol.rel * x.abs(),
                _ => false,
            };
            if !ok {
                moved.push(mv(
                    old,
                    m,
                    show(*base),
                    show(cur),
                    format!("{:e} + {:e}·|baseline|", tol.abs, tol.rel),
                ));
            }
        }
    }
    for new in now {
        if !b
            .runs
            .iter()
            .any(|o| o.plant == new.plant && o.controller == new.controller)
        {
            moved.push(mv(
                new,
                "run",
                "absent".into(),
                "present".into(),
                "-".into(),
            ));
        }
    }
    moved
}
