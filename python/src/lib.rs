//! `ngpc_testbed._native`: the testbed's library for Python (pyo3). The Python package
//! `ngpc_testbed` wraps these calls in typed functions and classes; each call here is the
//! library's own workflow (the one the `ngpc` command line runs), so the numbers are the
//! command line's. Bad input raises `ScenarioError` (a `ValueError`) with the command line's
//! message, a failed run `RunError`; the long calls run without the GIL and stop at Ctrl-C.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use numpy::PyArray1;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use ngpc_testbed::app::{self, Failure};
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{self, Interrupt, Outputs};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::scenario::arm::ArmScenario;
use ngpc_testbed::scenario::{self as sc_crate, Overridden};

pyo3::create_exception!(
    ngpc_testbed,
    ScenarioError,
    PyValueError,
    "A scenario, an argument or a setting that is not allowed: the command line's located \
     message (file, line, key, what is allowed)."
);
pyo3::create_exception!(
    ngpc_testbed,
    RunError,
    PyRuntimeError,
    "A run that failed (diverged, non-finite, left its joint limits) or an output that could \
     not be written."
);
pyo3::create_exception!(
    ngpc_testbed,
    NativeInterrupt,
    PyException,
    "Ctrl-C stopped the call: args = (message, what finished)."
);

/// SIGINT's number, as the runs' interrupt token records it.
const SIGINT: usize = 2;

/// How often the thread holding the call looks for Ctrl-C while the work runs, in ms.
const SIGNAL_POLL_MS: u64 = 20;

/// A library error as Python raises it: bad input (the app layer's exit 2) as `ScenarioError`,
/// anything else as `RunError`.
fn py_err(f: impl Into<Failure>) -> PyErr {
    let f = f.into();
    if f.is_bad_input() {
        ScenarioError::new_err(f.message)
    } else {
        RunError::new_err(f.message)
    }
}

fn bad(m: impl Into<String>) -> PyErr {
    ScenarioError::new_err(m.into())
}

/// A scenario as Python holds it: its text and where it is read from (its file, or a name in
/// the folder a relative URDF path is resolved against), checked when it was made.
#[pyclass(name = "Scenario", module = "ngpc_testbed._native", frozen)]
struct PyScenario {
    text: String,
    path: PathBuf,
    /// The text is the file's at `path` (not a string or a dict).
    file: bool,
    #[pyo3(get)]
    name: String,
    #[pyo3(get)]
    plants: Vec<String>,
    #[pyo3(get)]
    controllers: Vec<String>,
}

impl PyScenario {
    fn checked(text: String, path: PathBuf, file: bool) -> PyResult<Self> {
        if sc_crate::arm::is_arm(&text) {
            let arm = ArmScenario::parse(&text, &path).map_err(py_err)?;
            return Ok(Self {
                name: arm.name.clone(),
                plants: vec!["engine".into(), "model".into()],
                controllers: arm.controllers.iter().map(|c| c.label.clone()).collect(),
                text,
                path,
                file,
            });
        }
        let sc = Overridden::new(text.clone(), Some(&path), &[])
            .and_then(|o| o.scenario())
            .map_err(py_err)?;
        Ok(Self {
            name: sc.name.clone(),
            plants: sc.plants().iter().map(|p| p.name().to_owned()).collect(),
            controllers: sc.controllers.iter().map(|c| c.label.clone()).collect(),
            text,
            path,
            file,
        })
    }

    /// The scenario with `set`'s `KEY=VALUE` overrides spliced in, as `--set` does (its
    /// messages name the `--set` argument and the user's line).
    fn overridden(&self, set: &[(String, String)]) -> Result<Overridden, Failure> {
        let settings = set
            .iter()
            .map(|(k, v)| sc_crate::parse_fixed(&format!("{k}={v}")))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Overridden::new(
            self.text.clone(),
            Some(&self.path),
            &settings,
        )?)
    }

    fn load(&self, set: &[(String, String)]) -> Result<Scenario, Failure> {
        Ok(self.overridden(set)?.scenario()?)
    }

    /// A file holding the scenario, for the calls that read one: its own, or a temporary copy
    /// (kept alive by the returned folder) whose URDF path still reaches the URDF.
    fn materialise(&self) -> PyResult<(Option<tempfile::TempDir>, PathBuf)> {
        if self.file {
            return Ok((None, self.path.clone()));
        }
        let o = self.overridden(&[]).map_err(py_err)?;
        let sc = o.scenario().map_err(py_err)?;
        let dir = tempfile::tempdir().map_err(|e| RunError::new_err(e.to_string()))?;
        let text = o
            .resolved_toml(&sc, dir.path(), "a temporary copy's folder")
            .map_err(py_err)?;
        let path = dir
            .path()
            .join(format!("{}.toml", run::file_name_for(&self.name)));
        std::fs::write(&path, text).map_err(|e| RunError::new_err(e.to_string()))?;
        Ok((Some(dir), path))
    }
}

#[pymethods]
impl PyScenario {
    /// What a pickle keeps: the text, its path and whether the text is that file's (so that
    /// a scenario travels to another process as it is, read from the same files there).
    fn parts(&self) -> (String, PathBuf, bool) {
        (self.text.clone(), self.path.clone(), self.file)
    }

    /// The scenario of [`PyScenario::parts`], checked again.
    #[staticmethod]
    fn from_parts(text: String, path: PathBuf, file: bool) -> PyResult<Self> {
        Self::checked(text, path, file)
    }

    /// The scenario in the TOML file `path`.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        let text = ngpc_testbed::scenario::read_file(&path).map_err(|e| bad(e.to_string()))?;
        Self::checked(text, path, true)
    }

    /// The scenario written in `text`; a relative URDF path is read from `base_dir` (`""`:
    /// the current folder).
    #[staticmethod]
    fn from_toml(text: String, base_dir: PathBuf) -> PyResult<Self> {
        Self::checked(text, base_dir.join("<toml>"), false)
    }

    /// The scenario whose tables are the JSON object `text` (a dict, as Python's `json`
    /// writes it).
    #[staticmethod]
    fn from_json(text: &str, base_dir: PathBuf) -> PyResult<Self> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("the scenario dict: {e}")))?;
        let table = toml::Value::try_from(value)
            .map_err(|e| bad(format!("the scenario dict is not a TOML table: {e}")))?;
        let text = toml::to_string(&table)
            .map_err(|e| bad(format!("the scenario dict is not a TOML table: {e}")))?;
        Self::checked(text, base_dir.join("<dict>"), false)
    }
}

fn plants(names: &[String], what: &str) -> PyResult<Vec<PlantKind>> {
    let named = names.iter().map(|n| app::plants::named(n, what));
    Ok(app::plants::once(
        named.collect::<Result<Vec<_>, _>>().map_err(py_err)?,
    ))
}

/// Runs `work` on a thread of its own while this one waits without the GIL, looking for Ctrl-C
/// every [`SIGNAL_POLL_MS`]: on one, `interrupt` is set (the work stops at its next tick and
/// returns what finished) and the Python error is handed back beside the result.
fn without_gil<T: Send>(
    py: Python<'_>,
    interrupt: &Interrupt,
    work: impl FnOnce() -> T + Send,
) -> PyResult<(T, Option<PyErr>)> {
    let finished = AtomicBool::new(false);
    std::thread::scope(|s| {
        let handle = s.spawn(|| {
            let out = work();
            finished.store(true, Ordering::Release);
            out
        });
        let mut caught = None;
        while !finished.load(Ordering::Acquire) {
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(SIGNAL_POLL_MS)));
            if caught.is_none()
                && let Err(e) = py.check_signals()
            {
                interrupt.token().store(SIGINT, Ordering::Relaxed);
                caught = Some(e);
            }
        }
        match handle.join() {
            Ok(out) => Ok((out, caught)),
            Err(_) => Err(RunError::new_err(
                "the run panicked (a bug: please report it)",
            )),
        }
    })
}

type RawRun<'py> = (
    String,
    String,
    String,
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
);

fn raw_runs<'py>(py: Python<'py>, sc: &Scenario, done: &run::Done) -> PyResult<Vec<RawRun<'py>>> {
    let mut out = Vec::new();
    for r in &done.runs {
        let Some(summary) = done
            .summaries
            .iter()
            .find(|s| s.plant == r.plant && s.controller == r.label)
        else {
            continue;
        };
        let signals = PyDict::new(py);
        let units = PyDict::new(py);
        for s in ngpc_testbed::output::csv::columns(&[r.trace.info]) {
            let name = sc.naming.name(s);
            // As the CSV writes them: no negative zero (+ 0.0 changes nothing else).
            let v: Vec<f64> = r.trace.col(s).iter().map(|x| x + 0.0).collect();
            signals.set_item(&*name, PyArray1::from_vec(py, v))?;
            units.set_item(&*name, &*sc.naming.unit(s))?;
        }
        out.push((
            r.plant.name().to_owned(),
            r.label.clone(),
            json(summary)?,
            signals,
            units,
        ));
    }
    Ok(out)
}

/// `ngpc run`: every (plant, controller) run of the scenario, each with its summary (the CLI
/// JSON's object) and its signals.
#[pyfunction(name = "run")]
#[pyo3(signature = (scenario, plants, controllers, duration, set, save, threads))]
#[allow(clippy::too_many_arguments)]
fn run_job<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    plants: Vec<String>,
    controllers: Vec<String>,
    duration: Option<f64>,
    set: Vec<(String, String)>,
    save: Option<PathBuf>,
    threads: usize,
) -> PyResult<Vec<RawRun<'py>>> {
    if sc_crate::arm::is_arm(&scenario.text) {
        let arm = scenario
            .overridden(&set)
            .and_then(|o| Ok(o.arm_scenario()?))
            .map_err(py_err)?;
        return run_arm(
            py,
            &arm,
            self::plants(&plants, "plant")?,
            controllers,
            duration,
            save,
        );
    }
    let sc = scenario.load(&set).map_err(py_err)?;
    let asked = self::plants(&plants, "plant")?;
    let interrupt = Interrupt::manual();
    let req = app::run::Request {
        plants: app::plants::for_run(&sc, &asked),
        only: controllers,
        duration_s: duration,
        outputs: Outputs {
            no_recording: save.is_none(),
            recording: save.map(ngpc_testbed::output::recording::Sink::File),
            ..Outputs::default()
        },
        interrupt: interrupt.clone(),
        threads,
        keep_traces: true,
    };
    let (done, caught) = without_gil(py, &interrupt, || app::run::execute(&sc, req))?;
    let done = done.map_err(py_err)?;
    let runs = raw_runs(py, &sc, &done)?;
    if caught.is_some() {
        let runs = runs.into_pyobject(py)?.unbind();
        return Err(NativeInterrupt::new_err((
            "interrupted by Ctrl-C: the runs hold what they reached".to_owned(),
            runs,
        )));
    }
    if let Some(all) = app::run::failures(&done) {
        return Err(RunError::new_err(all));
    }
    Ok(runs)
}

/// `ngpc run` on an arm scenario: per run its summary (the CLI JSON's object) and its signals,
/// named as the CLI CSV's columns without their unit (`time`, `q_shoulder`, …).
fn run_arm<'py>(
    py: Python<'py>,
    sc: &ArmScenario,
    plants: Vec<PlantKind>,
    only: Vec<String>,
    duration_s: Option<f64>,
    save: Option<PathBuf>,
) -> PyResult<Vec<RawRun<'py>>> {
    let interrupt = Interrupt::manual();
    let req = app::arm::ArmRequest {
        plants,
        only,
        duration_s,
        no_recording: save.is_none(),
        recording: save,
        csv: None,
        summary: None,
        plot: None,
        interrupt: interrupt.clone(),
        keep_traces: true,
    };
    let (fin, caught) = without_gil(py, &interrupt, || app::arm::execute(sc, req))?;
    let fin = fin.map_err(py_err)?;
    let mut out = Vec::new();
    use ngpc_testbed::output::arm::{arm_signals, summary_runs};
    let views: Vec<ngpc_testbed::output::arm::ArmRun<'_>> = fin
        .done
        .runs
        .iter()
        .map(|r| ngpc_testbed::output::arm::ArmRun {
            label: &r.label,
            plant: r.plant,
            trace: &r.trace,
        })
        .collect();
    let summaries = summary_runs(sc, &views);
    for (r, summary) in fin.done.runs.iter().zip(summaries) {
        let signals = PyDict::new(py);
        let units = PyDict::new(py);
        let rows = &r.trace.rows;
        signals.set_item(
            "time",
            PyArray1::from_vec(py, rows.iter().map(|x| x.t).collect()),
        )?;
        units.set_item("time", "s")?;
        for (i, j) in sc.spec.joints.iter().enumerate() {
            for s in arm_signals(sc) {
                let name = format!("{}_{}", s.name, j.name);
                let v: Vec<f64> = rows.iter().map(|x| s.of(x, i) + 0.0).collect();
                signals.set_item(&name, PyArray1::from_vec(py, v))?;
                units.set_item(&name, ngpc_testbed::output::arm::unit_of(sc, i, s))?;
            }
        }
        out.push((
            r.plant.name().to_owned(),
            r.label.clone(),
            summary,
            signals,
            units,
        ));
    }
    if caught.is_some() {
        let runs = out.into_pyobject(py)?.unbind();
        return Err(NativeInterrupt::new_err((
            "interrupted by Ctrl-C: the runs hold what they reached".to_owned(),
            runs,
        )));
    }
    if !fin.done.failures.is_empty() {
        let told: Vec<String> = fin.done.failures.iter().map(ToString::to_string).collect();
        return Err(RunError::new_err(told.join("; ")));
    }
    Ok(out)
}

/// The sweep CSV's columns: `variant` as integers, the metrics and numeric swept values as
/// float64 (NaN for an empty cell), the run's names and units and text values as str.
fn columns<'py>(
    py: Python<'py>,
    header: &[String],
    rows: &[Vec<String>],
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    use ngpc_testbed::output::csv::{SWEEP_RUN, SWEEP_TAIL};
    let text = |name: &str| SWEEP_RUN.contains(&name) || SWEEP_TAIL.contains(&name);
    for (j, name) in header.iter().enumerate() {
        let cells: Vec<&str> = rows.iter().map(|r| r[j].as_str()).collect();
        let numbers: Option<Vec<f64>> = cells
            .iter()
            .map(|c| {
                if c.is_empty() {
                    Some(f64::NAN)
                } else {
                    c.parse().ok()
                }
            })
            .collect();
        if j == 0 {
            let ints: Vec<i64> = cells.iter().map(|c| c.parse().unwrap_or(-1)).collect();
            out.set_item(name, PyArray1::from_vec(py, ints))?;
        } else if let (Some(v), false) = (numbers, text(name)) {
            out.set_item(name, PyArray1::from_vec(py, v))?;
        } else {
            out.set_item(name, cells)?;
        }
    }
    Ok(out)
}

/// `ngpc sweep`: the rows as the sweep CSV's columns; with `shard = (K, N)` that slice only,
/// and beside its columns the CSV text `ngpc sweep --shard K/N --csv` writes (its shard line
/// first), for `merge`.
#[pyfunction(name = "sweep")]
#[pyo3(signature = (scenario, set, monte_carlo, plants, threads, shard=None))]
fn sweep_study<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    set: Vec<(String, String)>,
    monte_carlo: usize,
    plants: Vec<String>,
    threads: usize,
    shard: Option<(usize, usize)>,
) -> PyResult<(Bound<'py, PyDict>, Option<String>)> {
    use ngpc_testbed::study::sweep as sw;
    let (_keep, path) = scenario.materialise()?;
    let settings: Vec<String> = set.iter().map(|(k, v)| format!("{k}={v}")).collect();
    let asked = self::plants(&plants, "plant")?;
    let interrupt = Interrupt::manual();
    if let Some((k, n)) = shard
        && !(n >= 1 && (1..=n).contains(&k))
    {
        return Err(bad(format!(
            "shard ({k}, {n}): (K, N) with 1 <= K <= N, as --shard K/N"
        )));
    }
    // A shard's table is also its CSV, as the command line writes it.
    let csv_dir = tempfile::tempdir().map_err(|e| RunError::new_err(e.to_string()))?;
    let csv = shard.map(|(k, n)| csv_dir.path().join(format!("shard-{k}-of-{n}.csv")));
    let sweep = app::sweep::sweep_of(app::sweep::Request {
        scenario: &path,
        settings: &settings,
        monte_carlo,
        plants: &asked,
        shard,
        threads,
        interrupt: interrupt.clone(),
        outputs: sw::SweepOutputs {
            csv: csv.clone(),
            ..Default::default()
        },
        keep_rows: usize::MAX,
    })
    .map_err(py_err)?;
    let keys = sw::Plan::new(&sweep).map_err(py_err)?.value_keys();
    let header = ngpc_testbed::output::csv::sweep_header(&keys);
    let (done, caught) = without_gil(py, &interrupt, || sw::run(&sweep, &|_| {}))?;
    let done = done.map_err(py_err)?;
    let rows: Vec<Vec<String>> = done.rows.iter().map(sw::Row::cells).collect();
    let table = columns(py, &header, &rows)?;
    if caught.is_some() {
        let msg = format!(
            "interrupted by Ctrl-C: {} of {} variants started; the table holds the {} rows that \
             finished or stopped",
            done.started, done.variants, done.row_count
        );
        return Err(NativeInterrupt::new_err((msg, table.unbind())));
    }
    if let Some(f) = done.failures() {
        return Err(RunError::new_err(f));
    }
    let text = csv
        .map(|p| std::fs::read_to_string(&p).map_err(|e| RunError::new_err(e.to_string())))
        .transpose()?;
    Ok((table, text))
}

/// `ngpc sweep merge`: the shards' CSV texts (each a `sweep(shard=…)` table's) joined into the
/// whole sweep's columns, with the command line's proofs and messages; a shard is named
/// `shards[i]` by its place in the list.
#[pyfunction]
fn merge<'py>(py: Python<'py>, texts: Vec<String>) -> PyResult<Bound<'py, PyDict>> {
    if texts.is_empty() {
        return Err(bad("merge: no shard tables given".to_owned()));
    }
    let dir = tempfile::tempdir().map_err(|e| RunError::new_err(e.to_string()))?;
    let mut files = Vec::new();
    for (i, t) in texts.iter().enumerate() {
        let p = dir.path().join(format!("shards[{i}]"));
        std::fs::write(&p, t).map_err(|e| RunError::new_err(e.to_string()))?;
        files.push(p);
    }
    let out = dir.path().join("merged.csv");
    // The messages name the shards as the caller knows them, not the temporary files.
    let prefix = format!("{}{}", dir.path().display(), std::path::MAIN_SEPARATOR);
    ngpc_testbed::study::sweep::merge(&files, &out)
        .map_err(|e| bad(e.to_string().replace(&prefix, "")))?;
    let mut reader = csv::Reader::from_path(&out).map_err(|e| RunError::new_err(e.to_string()))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| RunError::new_err(e.to_string()))?
        .iter()
        .map(str::to_owned)
        .collect();
    let rows = reader
        .records()
        .map(|r| r.map(|r| r.iter().map(str::to_owned).collect::<Vec<String>>()))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| RunError::new_err(e.to_string()))?;
    columns(py, &header, &rows)
}

/// `ngpc gains --json`.
#[pyfunction]
fn gains(rho: usize, order: usize, horizon: f64) -> PyResult<String> {
    let g =
        ngpc_testbed::control::Gains::new(rho, order, horizon).map_err(|e| bad(e.to_string()))?;
    json(&g)
}

/// `ngpc model --json`.
#[pyfunction]
fn model(scenario: &PyScenario, at: Vec<(String, f64)>) -> PyResult<String> {
    let o = scenario.overridden(&[]).map_err(py_err)?;
    let at: Vec<String> = at.iter().map(|(k, v)| format!("{k}={v:?}")).collect();
    let at = (!at.is_empty()).then(|| at.join(","));
    let r = ngpc_testbed::study::model::report(&o, at.as_deref()).map_err(py_err)?;
    json(&r)
}

fn json<T: serde::Serialize>(value: &T) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| RunError::new_err(e.to_string()))
}

/// `ngpc analyze --json`: linearised at rest, and measured on `plants` unless `linear_only`.
#[pyfunction]
#[pyo3(signature = (scenario, controllers, plants, linear_only, frequencies, threads))]
fn analyze(
    py: Python<'_>,
    scenario: &PyScenario,
    controllers: Vec<String>,
    plants: Vec<String>,
    linear_only: bool,
    frequencies: Option<String>,
    threads: usize,
) -> PyResult<String> {
    use ngpc_testbed::study::analyze as an;
    let sc = scenario.load(&[]).map_err(py_err)?;
    let asked = self::plants(&plants, "plant")?;
    let plants = app::plants::for_analyze(&sc, &asked, !linear_only);
    let frequencies = frequencies
        .as_deref()
        .map(an::parse_frequencies)
        .transpose()
        .map_err(py_err)?;
    let interrupt = Interrupt::manual();
    let opts = an::Options {
        controllers,
        frequencies,
        plants,
        amplitudes: Vec::new(),
        threads,
        stop: Some(interrupt.token()),
        at: an::At::Rest,
    };
    let (report, caught) = without_gil(py, &interrupt, || {
        app::analyze::run(&sc, &opts, &app::analyze::Outputs::default())
    })?;
    if let Some(e) = caught {
        return Err(e);
    }
    json(&report.map_err(py_err)?)
}

/// `ngpc check` (or `--bless`): each baseline with what moved, worst first.
#[pyfunction]
fn check(
    py: Python<'_>,
    scenarios: Vec<PathBuf>,
    baseline: PathBuf,
    bless: bool,
) -> PyResult<String> {
    use ngpc_testbed::study::check as ck;
    let interrupt = Interrupt::manual();
    if bless {
        let (done, caught) = without_gil(py, &interrupt, || {
            ck::bless_all(&scenarios, &baseline, &[], Some(&interrupt))
        })?;
        if let Some(e) = caught {
            return Err(e);
        }
        let done = done.map_err(py_err)?;
        return json(&serde_json::json!({
            "ok": true,
            "blessed": done.written,
            "planned": done.planned,
        }));
    }
    let plan = ck::plan_check(&scenarios, &baseline).map_err(py_err)?;
    let (done, caught) = without_gil(py, &interrupt, || {
        ck::check_all(&plan, Some(&interrupt), &mut |_| {})
    })?;
    if let Some(e) = caught {
        return Err(e);
    }
    let done = done.map_err(py_err)?;
    let mut ok = true;
    let mut baselines = Vec::new();
    for mut r in done.results {
        ck::worst_first(&mut r.moved);
        ok &= r.moved.is_empty();
        baselines.push(serde_json::json!({
            "baseline": r.path,
            "ok": r.moved.is_empty(),
            "changed_since_blessed": r.changed,
            "moved": r.moved,
        }));
    }
    json(&serde_json::json!({ "ok": ok, "planned": done.planned, "baselines": baselines }))
}

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("NativeInterrupt", py.get_type::<NativeInterrupt>())?;
    m.add_class::<PyScenario>()?;
    m.add_function(wrap_pyfunction!(run_job, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_study, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_function(wrap_pyfunction!(gains, m)?)?;
    m.add_function(wrap_pyfunction!(model, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    Ok(())
}
