//! Regression baselines for headless test suites: `ngpc check` runs scenarios and compares
//! every summary metric with a stored baseline (one JSON file per scenario, with an absolute
//! and a relative tolerance per metric written in the file); `--bless` writes or updates them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::plant::PlantKind;
use crate::run::{self, Failure, Job, Summary};
use crate::scenario::Scenario;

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

fn summaries(sc: &Scenario) -> Result<Vec<Summary>, Failure> {
    let job = Job {
        plants: vec![PlantKind::Engine, PlantKind::Model],
        outputs: run::Outputs {
            no_recording: true,
            ..Default::default()
        },
        ..Default::default()
    };
    Ok(run::execute(sc, &job)?.summaries)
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

/// Runs `scenario_path` and writes its baseline into `dir` (tolerances kept where the file
/// already had them).
pub fn bless(scenario_path: &Path, dir: &Path) -> Result<PathBuf, Failure> {
    let sc = Scenario::load(scenario_path).map_err(|e| Failure::BadInput(e.to_string()))?;
    let path = baseline_path(dir, &sc);
    // A baseline that is there but unreadable (a typo in a tolerance) is refused, not
    // overwritten with the defaults.
    let old = if path.exists() {
        Some(read(&path)?)
    } else {
        None
    };
    let mut tolerances: BTreeMap<String, Tolerance> = METRICS
        .iter()
        .map(|m| (m.to_string(), DEFAULT_TOLERANCE))
        .collect();
    if let Some(old) = &old {
        tolerances.extend(old.tolerances.clone());
    }
    let b = Baseline {
        scenario: sc.name.clone(),
        scenario_file: relative(dir, scenario_path),
        tolerances,
        runs: runs_of(&summaries(&sc)?),
    };
    std::fs::create_dir_all(dir).map_err(|e| Failure::Failed(format!("{}: {e}", dir.display())))?;
    let text = serde_json::to_string_pretty(&b).expect("serialises") + "\n";
    std::fs::write(&path, text)
        .map_err(|e| Failure::Failed(format!("{}: cannot write: {e}", path.display())))?;
    Ok(path)
}

/// The largest baseline file, in bytes (1 MiB): `--bless` writes about 1 kB per run, so 16
/// controllers on both plants take some 30 kB; it bounds what reading costs.
pub const MAX_BASELINE_BYTES: u64 = 1 << 20;

/// Reads a baseline file (within [`MAX_BASELINE_BYTES`], see [`crate::input`]); its tolerances
/// must name metrics the summary has, each with a finite `abs` and `rel` ≥ 0.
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

/// Runs the scenario a baseline names and lists what moved.
pub fn check(path: &Path) -> Result<Vec<Moved>, Failure> {
    let b = read(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let sc = Scenario::load(&dir.join(&b.scenario_file))
        .map_err(|e| Failure::BadInput(e.to_string()))?;
    let now = runs_of(&summaries(&sc)?);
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
    for new in &now {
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
    Ok(moved)
}
