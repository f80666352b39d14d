//! Running a scenario: one closed-loop run per (plant, controller) pair, with its metrics and
//! the summary row other tools read, and the whole job of `ngpc run` / `ngpc compare` — the
//! recording streamed while the runs run, every output written under a temporary name and
//! renamed only when complete.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;

use crate::control::{ControllerKind, ControllerSpec, build_controller};
use crate::model::{ModelFamily, ModelVisitor, SliderDynamics};
use crate::output::recording::{self, RunDesc, Sink};
use crate::plant::{EngineConfig, EnginePlant, ModelPlant, ModelPlantConfig, PlantKind};
use crate::scenario::Scenario;
use crate::sim::metrics::Metrics;
use crate::sim::sensor::Sensor;
use crate::sim::signals::{RowSink, RunInfo, Signal, Trace};
use crate::sim::{LoopMode, LoopOptions, RunError, run_loop};

/// One finished run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The plant.
    pub plant: PlantKind,
    /// The controller's label.
    pub label: String,
    /// The controller's kind.
    pub kind: ControllerKind,
    /// The trace.
    pub trace: Trace,
    /// Its metrics.
    pub metrics: Metrics,
    /// Wall-clock time the run took, in s (not part of any comparison).
    pub wall_time_s: f64,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// It ran its whole duration.
    Ok,
    /// A signal stopped it; its metrics are of the time reached.
    Interrupted,
    /// Its state, control or a metric stopped being finite, or the engine left its limits.
    Diverged,
    /// It could not be set up.
    Failed,
    /// A signal came before it started: it did not run (no metrics, `sim_time_s` 0).
    Skipped,
}

impl Status {
    /// Its name in the summary (`ok`, `interrupted`, `diverged`, `failed`, `skipped`).
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Interrupted => "interrupted",
            Status::Diverged => "diverged",
            Status::Failed => "failed",
            Status::Skipped => "skipped",
        }
    }
}

/// The summary row of a run (`--summary FILE.json` writes an array of these).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// `engine` or `model`.
    pub plant: PlantKind,
    /// Controller label.
    pub controller: String,
    /// Controller kind.
    pub kind: String,
    /// The model family (`duffing`, `duffing-lag`, `damper`).
    pub model: String,
    /// The output the metrics are of (`position` or `velocity`).
    pub output: String,
    /// Its unit (`m` or `m/s`).
    pub output_unit: String,
    /// How it ended.
    pub status: Status,
    /// Why it did not end `ok`.
    pub reason: Option<String>,
    /// Physics steps taken.
    pub steps: u64,
    /// Simulated time reached, in s.
    pub sim_time_s: f64,
    /// The metrics (`final_output`, `steady_state_error`, …; flattened into the object; absent
    /// for a run that failed).
    #[serde(flatten)]
    pub metrics: Option<Metrics>,
    /// The true lumped disturbance at the end against the nominal model, in N.
    pub final_true_disturbance_n: Option<f64>,
    /// Wall-clock time of the run in s.
    pub wall_time_s: f64,
    /// The scenario's warnings (skipped URDF elements, assumptions, plant/model mismatches).
    pub warnings: Vec<String>,
}

impl RunResult {
    /// The summary row.
    pub fn summary(&self, sc: &Scenario) -> Summary {
        let out = self.trace.info.output;
        Summary {
            scenario: sc.name.clone(),
            plant: self.plant,
            controller: self.label.clone(),
            kind: self.kind.name().to_owned(),
            model: sc.nominal.kind().to_owned(),
            output: out.name().to_owned(),
            output_unit: out.unit().to_owned(),
            status: match self.trace.interrupted {
                None => Status::Ok,
                Some(_) => Status::Interrupted,
            },
            reason: self
                .trace
                .interrupted
                .map(|sig| format!("interrupted by {}", signal_name(sig))),
            steps: self.trace.steps,
            sim_time_s: self.trace.end_time_s,
            metrics: Some(self.metrics.clone()),
            final_true_disturbance_n: Some(self.trace.final_truth.lumped_disturbance_n),
            wall_time_s: self.wall_time_s,
            warnings: sc.warnings.clone(),
        }
    }
}

/// How one run of a scenario goes.
pub struct RunOptions<'a> {
    /// Simulated time in s.
    pub duration_s: f64,
    /// Keep every row in the result's trace; without it the trace keeps only the metrics (a
    /// sink still sees every row).
    pub keep_trace: bool,
    /// Receives the rows while the run runs (a recorder, a CSV).
    pub sink: Option<&'a mut dyn RowSink>,
    /// Stops the run at its next tick when set non-zero (a signal number).
    pub stop: Option<&'a AtomicUsize>,
}

impl<'a> RunOptions<'a> {
    /// The loop's options for a run of `sc` in `mode`, the controller seeing through `sensor`.
    fn loop_options<'b>(
        self,
        sc: &Scenario,
        mode: LoopMode,
        sensor: Option<&'b mut Sensor>,
    ) -> LoopOptions<'b>
    where
        'a: 'b,
    {
        LoopOptions {
            period_steps: sc.period_steps,
            duration_s: self.duration_s,
            mode,
            keep_trace: self.keep_trace,
            sensor,
            sink: match self.sink {
                Some(s) => Some(s as &mut dyn RowSink),
                None => None,
            },
            stop: self.stop,
            label: None,
        }
    }

    /// A run of `duration_s` that keeps its trace, without a sink.
    pub fn new(duration_s: f64) -> Self {
        Self {
            duration_s,
            keep_trace: true,
            sink: None,
            stop: None,
        }
    }
}

impl Scenario {
    /// The sensor of this scenario (`None` for an ideal one: the controller sees the truth).
    pub fn sensor(&self) -> Option<Sensor> {
        if self.sensor_spec.is_ideal() {
            None
        } else {
            Sensor::new(self.sensor_spec, self.period_s(), self.seed)
        }
    }

    /// The engine plant of this scenario (its true model; the URDF's geometry and limits).
    ///
    /// # Panics
    /// Where the carriage does not rest on the rail ([`Scenario::try_engine_plant`] says why).
    pub fn engine_plant(&self) -> EnginePlant {
        self.try_engine_plant().unwrap_or_else(|e| panic!("{e}"))
    }

    /// The engine plant, or why it cannot be built (the carriage does not rest on the rail).
    pub fn try_engine_plant(&self) -> Result<EnginePlant, String> {
        EnginePlant::try_new(self.engine_config())
    }

    /// The engine plant's configuration of this scenario.
    pub fn engine_config(&self) -> EngineConfig {
        let mut cfg = EngineConfig::from_spec(self.slider.clone(), self.step_s);
        cfg.model = self.true_model.clone();
        cfg.coulomb_n = self.coulomb_n;
        cfg.nominal = self.nominal.clone();
        cfg.solver_iterations = self.solver_iterations;
        cfg.solver = self.solver;
        cfg.initial_position_m = self.initial_position_m;
        cfg.construction = self.construction;
        cfg.load = self.load.clone();
        cfg
    }

    /// The model plant's configuration for `model` (the scenario's true model, statically
    /// typed; same friction, effort limit and start as the engine).
    pub fn model_plant_config<M: SliderDynamics>(&self, model: M) -> ModelPlantConfig<M> {
        let mut cfg = ModelPlantConfig::for_model(model, self.step_s);
        cfg.nominal = self.nominal.clone();
        cfg.coulomb_n = self.coulomb_n;
        cfg.effort_limit_n = self.slider.effort_limit_n;
        cfg.initial_state = self.initial_state();
        cfg.limits_m = [self.slider.lower_m, self.slider.upper_m];
        cfg.velocity_limit_m_s = self.slider.velocity_limit_m_s;
        cfg.load = self.load.clone();
        // Gravity along the axis (a vertical or inclined slide) is a constant load.
        cfg.gravity_n = cfg.model.mass_kg()
            * self
                .slider
                .gravity_along_axis_m_s2(crate::plant::engine::GRAVITY_M_S2);
        cfg
    }
}

/// Runs one controller of the scenario on one plant.
pub fn run(
    sc: &Scenario,
    plant: PlantKind,
    spec: &ControllerSpec,
    opts: RunOptions<'_>,
) -> Result<RunResult, RunError> {
    if sc.true_model.kind() != sc.nominal.kind() {
        return Err(RunError::Setup(format!(
            "the plant is a \"{}\" and the nominal model a \"{}\": they must be one family",
            sc.true_model.kind(),
            sc.nominal.kind()
        )));
    }
    let ctrl = build_controller(spec, &sc.nominal).map_err(|e| RunError::Setup(e.to_string()))?;
    let mut sensor = sc.sensor();
    let mode = match plant {
        PlantKind::Engine => LoopMode::Sampled,
        PlantKind::Model => sc.model_loop,
    };
    let lo = opts
        .loop_options(sc, mode, sensor.as_mut())
        .label(&spec.label);
    let start = Instant::now();
    let trace = match plant {
        PlantKind::Engine => run_loop(
            &mut sc.try_engine_plant().map_err(RunError::Setup)?,
            ctrl,
            &sc.reference,
            lo,
        )?,
        PlantKind::Model => {
            struct OnModel<'s, 'a> {
                sc: &'s Scenario,
                ctrl: Box<dyn crate::control::Controller>,
                lo: LoopOptions<'a>,
            }
            impl ModelVisitor for OnModel<'_, '_> {
                type Output = Result<Trace, RunError>;
                fn visit<M: ModelFamily>(self, model: M) -> Self::Output {
                    let mut p = ModelPlant::new(self.sc.model_plant_config(model));
                    run_loop(&mut p, self.ctrl, &self.sc.reference, self.lo)
                }
            }
            sc.true_model.visit(OnModel { sc, ctrl, lo })?
        }
    };
    let wall_time_s = start.elapsed().as_secs_f64();
    let metrics = trace.metrics().clone();
    Ok(RunResult {
        plant,
        label: spec.label.clone(),
        kind: spec.kind(),
        trace,
        metrics,
        wall_time_s,
    })
}

/// Runs one controller each of several scenario variants on the engine, as sliders of one
/// batch world ([`crate::plant::EngineBatch`]): each result is bit for bit the result of the
/// same run alone. The variants must share the physics step, the solver, the control period
/// and the duration.
pub fn run_engine_batch(
    items: Vec<(&Scenario, &ControllerSpec, RunOptions<'_>)>,
) -> Result<Vec<Result<RunResult, RunError>>, RunError> {
    let mut batch = crate::plant::EngineBatch::try_new(
        items.iter().map(|(sc, _, _)| sc.engine_config()).collect(),
    )
    .map_err(RunError::Setup)?;
    let mut sensors: Vec<Option<Sensor>> = items.iter().map(|(sc, _, _)| sc.sensor()).collect();
    let mut runs = Vec::with_capacity(items.len());
    let mut meta = Vec::with_capacity(items.len());
    for ((sc, spec, opts), sensor) in items.into_iter().zip(sensors.iter_mut()) {
        let ctrl =
            build_controller(spec, &sc.nominal).map_err(|e| RunError::Setup(e.to_string()))?;
        meta.push((spec.label.clone(), spec.kind()));
        runs.push(crate::sim::BatchRun {
            controller: ctrl,
            reference: &sc.reference,
            opts: opts
                .loop_options(sc, LoopMode::Sampled, sensor.as_mut())
                .label(&spec.label),
        });
    }
    let start = Instant::now();
    let traces = crate::sim::run_batch(&mut batch, runs);
    let wall = start.elapsed().as_secs_f64();
    Ok(traces
        .into_iter()
        .zip(meta)
        .map(|(t, (label, kind))| {
            t.map(|trace| {
                let metrics = trace.metrics().clone();
                RunResult {
                    plant: PlantKind::Engine,
                    label,
                    kind,
                    trace,
                    metrics,
                    wall_time_s: wall,
                }
            })
        })
        .collect())
}

/// Runs independent (plant, controller) pairs of `sc` on a pool of `threads` threads (0: one
/// per core), metrics only; the results come back in the order asked, and are the same
/// whatever the thread count (each run is deterministic and shares nothing).
pub fn run_many(
    sc: &Scenario,
    jobs: &[(PlantKind, &ControllerSpec)],
    duration_s: f64,
    threads: usize,
) -> Vec<Result<RunResult, RunError>> {
    use rayon::prelude::*;
    let go = || {
        jobs.par_iter()
            .map(|(plant, spec)| {
                let opts = RunOptions {
                    keep_trace: false,
                    ..RunOptions::new(duration_s)
                };
                run(sc, *plant, spec, opts)
            })
            .collect()
    };
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(go),
        Err(_) => go(),
    }
}

/// The signals any of `infos` has, in column order.
fn columns(infos: &[RunInfo]) -> Vec<Signal> {
    Signal::ALL
        .iter()
        .copied()
        .filter(|s| infos.iter().any(|i| s.present(i)))
        .collect()
}

fn csv_header(cols: &[Signal], output: crate::model::SliderOutput) -> String {
    let mut header = String::from("plant,controller");
    for s in cols {
        header.push_str(&format!(",{}[{}]", s.name(), s.unit(output)));
    }
    header
}

/// Row `k` of `trace` as a CSV line (an empty cell for a signal the run does not have).
fn csv_line(
    line: &mut String,
    plant: PlantKind,
    label: &str,
    trace: &Trace,
    cols: &[Signal],
    k: usize,
) {
    use std::fmt::Write as _;
    line.clear();
    line.push_str(plant.name());
    line.push(',');
    line.push_str(label);
    for s in cols {
        line.push(',');
        if trace.has(*s) {
            let v = trace.col(*s)[k];
            if v.is_finite() {
                let _ = write!(line, "{v}");
            } else {
                line.push_str("nan");
            }
        }
    }
    line.push('\n');
}

/// Writes the runs as CSV: one row per control tick, `plant,controller` then every signal any
/// run has (an empty cell where a run does not have it); the header names the units. The runs
/// must have kept their traces.
pub fn write_csv(runs: &[RunResult], out: &mut dyn std::io::Write) -> std::io::Result<()> {
    let infos: Vec<RunInfo> = runs.iter().map(|r| r.trace.info).collect();
    let cols = columns(&infos);
    let output = infos
        .first()
        .map(|i| i.output)
        .unwrap_or(crate::model::SliderOutput::Position);
    writeln!(out, "{}", csv_header(&cols, output))?;
    let mut line = String::new();
    for r in runs {
        for k in 0..r.trace.len() {
            csv_line(&mut line, r.plant, &r.label, &r.trace, &cols, k);
            out.write_all(line.as_bytes())?;
        }
    }
    Ok(())
}

/// Why a job failed, with the exit code it means.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Failure {
    /// Bad input: usage, scenario, URDF, outputs that collide (exit 2).
    #[error("{0}")]
    BadInput(String),
    /// A run that failed, or an output that could not be written (exit 1).
    #[error("{0}")]
    Failed(String),
}

impl Failure {
    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Failed(_) => 1,
        }
    }
}

/// What a job writes.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    /// Where the recording goes (`None`: `recordings/<scenario>.rrd`).
    pub recording: Option<Sink>,
    /// No recording at all.
    pub no_recording: bool,
    /// The summary as a JSON array.
    pub summary: Option<PathBuf>,
    /// Every signal, one row per control tick.
    pub csv: Option<PathBuf>,
    /// A picture of the runs (PNG or SVG by the extension): [`crate::output::plot`].
    pub plot: Option<PathBuf>,
}

/// SIGINT and SIGTERM, caught: the loop stops at its next tick and the job finishes its
/// outputs. A second SIGINT while the first is being handled exits at once (status 130).
#[derive(Clone, Debug)]
pub struct Interrupt(Arc<AtomicUsize>);

impl Interrupt {
    /// Installs the handlers (once per process).
    pub fn install() -> std::io::Result<Self> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let which = Arc::new(AtomicUsize::new(0));
        let armed = Arc::new(std::sync::atomic::AtomicBool::new(false));
        for sig in [SIGINT, SIGTERM] {
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, armed.clone())?;
            signal_hook::flag::register(sig, armed.clone())?;
            signal_hook::flag::register_usize(sig, which.clone(), sig as usize)?;
        }
        Ok(Self(which))
    }

    /// A token no signal sets (tests set it by hand).
    pub fn manual() -> Self {
        Self(Arc::new(AtomicUsize::new(0)))
    }

    /// The token the loop reads.
    pub fn token(&self) -> &AtomicUsize {
        &self.0
    }

    /// The signal caught, if one was.
    pub fn caught(&self) -> Option<i32> {
        match self.0.load(std::sync::atomic::Ordering::Relaxed) {
            0 => None,
            s => Some(s as i32),
        }
    }
}

/// The signal's name.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// What `ngpc run` and `ngpc compare` ask for.
#[derive(Clone, Debug, Default)]
pub struct Job {
    /// The plants, in order.
    pub plants: Vec<PlantKind>,
    /// The controllers by label (empty: all of the scenario's).
    pub only: Vec<String>,
    /// Overrides the scenario's duration, in s.
    pub duration_s: Option<f64>,
    /// Its outputs.
    pub outputs: Outputs,
    /// Stops the runs when a signal comes.
    pub interrupt: Option<Interrupt>,
    /// Threads for the runs (0: one per core); the results are the same whatever it is.
    pub threads: usize,
}

/// A job done: its runs and their summaries, and where the recording went.
pub struct Done {
    /// Every run that finished (or was interrupted), plant by plant, controller by controller.
    pub runs: Vec<RunResult>,
    /// One row per run asked for, failed ones included, in order.
    pub summaries: Vec<Summary>,
    /// The recording's file, if it went to one.
    pub recording: Option<PathBuf>,
    /// The runs that failed, with why.
    pub failures: Vec<RunError>,
    /// The signal that stopped the job, if one did.
    pub interrupted: Option<i32>,
}

/// The longest file name derived from a scenario's name (without the extension).
pub const MAX_DERIVED_NAME: usize = 100;

/// A scenario name made safe as a file name: ASCII letters, digits, `-`, `_` and `.`, no
/// leading dot, at most [`MAX_DERIVED_NAME`] characters (`scenario` if nothing is left).
pub fn file_name_for(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    while s.contains("..") {
        s = s.replace("..", "_");
    }
    let s = s.trim_start_matches('.');
    let s: String = s.chars().take(MAX_DERIVED_NAME).collect();
    if s.is_empty() { "scenario".into() } else { s }
}

/// Where one output goes: a temporary file beside its target, renamed over it when every
/// output is complete, or — for a target that exists and is not a regular file (a device, a
/// pipe) — the target itself.
enum Target {
    Temp {
        tmp: tempfile::NamedTempFile,
        path: PathBuf,
    },
    Direct {
        path: PathBuf,
    },
}

impl Target {
    fn plan(path: &Path) -> Result<Self, Failure> {
        match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => Err(Failure::BadInput(format!(
                "{}: is a folder; give a file name",
                path.display()
            ))),
            Ok(m) if !m.is_file() => Ok(Target::Direct {
                path: path.to_owned(),
            }),
            _ => {
                create_parent(path)?;
                let dir = match path.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
                    _ => PathBuf::from("."),
                };
                let name = path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let tmp = tempfile::Builder::new()
                    .prefix(&format!(".{name}."))
                    .suffix(".partial")
                    .permissions(std::os::unix::fs::PermissionsExt::from_mode(
                        0o666 & !umask(),
                    ))
                    .tempfile_in(&dir)
                    .map_err(|e| {
                        Failure::Failed(format!(
                            "{}: cannot create a file in {}: {e}",
                            path.display(),
                            dir.display()
                        ))
                    })?;
                Ok(Target::Temp {
                    tmp,
                    path: path.to_owned(),
                })
            }
        }
    }

    /// Where to write.
    fn write_path(&self) -> &Path {
        match self {
            Target::Temp { tmp, .. } => tmp.path(),
            Target::Direct { path } => path,
        }
    }

    fn path(&self) -> &Path {
        match self {
            Target::Temp { path, .. } | Target::Direct { path } => path,
        }
    }

    fn is_temp(&self) -> bool {
        matches!(self, Target::Temp { .. })
    }

    fn open(&self) -> Result<std::fs::File, Failure> {
        std::fs::OpenOptions::new()
            .write(true)
            .truncate(matches!(self, Target::Temp { .. }))
            .open(self.write_path())
            .map_err(|e| Failure::Failed(format!("{}: cannot write: {e}", self.path().display())))
    }

    /// Renames the temporary file over the target.
    fn commit(self) -> Result<(), Failure> {
        match self {
            Target::Temp { tmp, path } => tmp.persist(&path).map(|_| ()).map_err(|e| {
                Failure::Failed(format!("{}: cannot write: {}", path.display(), e.error))
            }),
            Target::Direct { .. } => Ok(()),
        }
    }
}

/// Writes `bytes` to `path` as a whole or not at all: under a temporary name beside it (with
/// the permissions a plain create would give), synced, then renamed over it; a device such as
/// `/dev/null` is written directly.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    let t = Target::plan(path)?;
    let mut f = t.open()?;
    f.write_all(bytes)
        .and_then(|()| {
            f.sync_all().or_else(|e| match e.raw_os_error() {
                Some(libc::EINVAL) | Some(libc::ENOTSUP) => Ok(()),
                _ => Err(e),
            })
        })
        .map_err(|e| Failure::Failed(format!("{}: cannot write: {e}", path.display())))?;
    t.commit()
}

/// The process's umask (what a plain `File::create` would apply), read without changing it.
fn umask() -> u32 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Umask:"))
                .and_then(|v| u32::from_str_radix(v.trim(), 8).ok())
        })
        .unwrap_or(0o022)
}

/// `p` made absolute with its folder's links resolved, for comparing paths that may not exist.
fn canonical(p: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let parent = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let base = std::fs::canonicalize(parent).unwrap_or_else(|_| parent.to_owned());
    match p.file_name() {
        Some(n) => base.join(n),
        None => base,
    }
}

/// Refuses two outputs on one path, or an output on an input.
fn check_distinct(outputs: &[(&str, &Path)], inputs: &[(&str, &Path)]) -> Result<(), Failure> {
    for (i, (what, p)) in outputs.iter().enumerate() {
        let c = canonical(p);
        for (other, q) in &outputs[..i] {
            if canonical(q) == c {
                return Err(Failure::BadInput(format!(
                    "{other} {} and {what} {} are the same file: give each output its own path",
                    q.display(),
                    p.display()
                )));
            }
        }
        for (input, q) in inputs {
            if canonical(q) == c {
                return Err(Failure::BadInput(format!(
                    "{what} {} is {input} ({}): an output must not overwrite an input",
                    p.display(),
                    q.display()
                )));
            }
        }
    }
    Ok(())
}

/// A CSV written while the runs run.
struct CsvWriter {
    out: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
    cols: Vec<Signal>,
    line: String,
    error: Option<std::io::Error>,
}

impl CsvWriter {
    fn write(&mut self, bytes: &[u8]) {
        if self.error.is_none()
            && let Err(e) = self.out.write_all(bytes)
        {
            self.error = Some(e);
        }
    }

    fn finish(mut self) -> Result<(), Failure> {
        let fail = |e: std::io::Error, p: &Path| {
            Failure::Failed(format!("{}: cannot write: {e}", p.display()))
        };
        if let Some(e) = self.error.take() {
            return Err(fail(e, &self.path));
        }
        let file = self
            .out
            .into_inner()
            .map_err(|e| fail(e.into_error(), &self.path))?;
        match file.sync_all() {
            Err(e) if !matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOTSUP)) => {
                Err(fail(e, &self.path))
            }
            _ => Ok(()),
        }
    }
}

/// What became of a run of a job: its index, and (unless an interrupt came first) its result
/// and its CSV rows.
type Outcome = (
    usize,
    Option<(
        Result<RunResult, RunError>,
        Option<CsvSegment>,
        Option<crate::output::plot::Curves>,
    )>,
);

/// One run's CSV rows, in a temporary file of their own until they are joined.
struct CsvSegment {
    file: tempfile::NamedTempFile,
    writer: CsvWriter,
}

impl CsvSegment {
    fn create(dir: &Path, cols: &[Signal]) -> std::io::Result<Self> {
        let file = tempfile::Builder::new()
            .prefix(".ngpc-csv-run.")
            .suffix(".partial")
            .tempfile_in(dir)?;
        let writer = CsvWriter {
            out: std::io::BufWriter::with_capacity(1 << 20, file.reopen()?),
            path: file.path().to_owned(),
            cols: cols.to_vec(),
            line: String::new(),
            error: None,
        };
        Ok(Self { file, writer })
    }
}

impl CsvWriter {
    /// Appends a run's segment (and removes it).
    fn append(&mut self, seg: CsvSegment) {
        if self.error.is_some() {
            return;
        }
        let CsvSegment { file, writer } = seg;
        let copied = match writer.out.into_inner() {
            Ok(_) => writer
                .error
                .map_or(Ok(()), Err)
                .and_then(|()| std::fs::File::open(file.path()))
                .and_then(|mut f| std::io::copy(&mut f, &mut self.out).map(|_| ())),
            Err(e) => Err(e.into_error()),
        };
        if let Err(e) = copied {
            self.error = Some(e);
        }
    }
}

/// The CSV's sink for one run.
struct CsvRun<'a> {
    csv: &'a mut CsvWriter,
    plant: PlantKind,
    label: String,
}

impl RowSink for CsvRun<'_> {
    fn batch_rows(&self) -> usize {
        recording::BATCH_ROWS
    }
    fn rows(&mut self, trace: &Trace, range: std::ops::Range<usize>) {
        for k in range {
            let mut line = std::mem::take(&mut self.csv.line);
            csv_line(&mut line, self.plant, &self.label, trace, &self.csv.cols, k);
            self.csv.write(line.as_bytes());
            self.csv.line = line;
        }
    }
}

/// Several sinks as one: the recorder, the CSV, the plot's curves.
struct Tee<'a> {
    sinks: [Option<&'a mut dyn RowSink>; 3],
    /// The smallest batch of the sinks (asked at every tick: computed once).
    batch: usize,
}

impl<'a> Tee<'a> {
    fn new(sinks: [Option<&'a mut dyn RowSink>; 3]) -> Self {
        let batch = sinks
            .iter()
            .flatten()
            .map(|s| s.batch_rows())
            .min()
            .unwrap_or(usize::MAX);
        Self { sinks, batch }
    }
}

impl RowSink for Tee<'_> {
    fn batch_rows(&self) -> usize {
        self.batch
    }
    fn rows(&mut self, trace: &Trace, range: std::ops::Range<usize>) {
        for s in self.sinks.iter_mut().flatten() {
            s.rows(trace, range.clone());
        }
    }
}

/// The row of a run that failed.
fn failed_row(sc: &Scenario, plant: PlantKind, spec: &ControllerSpec, e: &RunError) -> Summary {
    let (status, time) = match e {
        RunError::Diverged { time_s, .. } => (Status::Diverged, *time_s),
        _ => (Status::Failed, 0.0),
    };
    row_without_metrics(sc, plant, spec, status, e.to_string(), time)
}

/// The row of a run that a signal kept from starting.
fn skipped_row(sc: &Scenario, plant: PlantKind, spec: &ControllerSpec, sig: i32) -> Summary {
    let reason = format!(
        "not run: interrupted by {} before it started",
        signal_name(sig)
    );
    row_without_metrics(sc, plant, spec, Status::Skipped, reason, 0.0)
}

/// A summary row with a status and a reason but no metrics, at simulated time `time` (s).
fn row_without_metrics(
    sc: &Scenario,
    plant: PlantKind,
    spec: &ControllerSpec,
    status: Status,
    reason: String,
    time: f64,
) -> Summary {
    let out = sc.nominal.slider().output();
    Summary {
        scenario: sc.name.clone(),
        plant,
        controller: spec.label.clone(),
        kind: spec.kind().name().to_owned(),
        model: sc.nominal.kind().to_owned(),
        output: out.name().to_owned(),
        output_unit: out.unit().to_owned(),
        status,
        reason: Some(reason),
        steps: (time / sc.step_s).round() as u64,
        sim_time_s: time,
        metrics: None,
        final_true_disturbance_n: None,
        wall_time_s: 0.0,
        warnings: sc.warnings.clone(),
    }
}

/// Runs a job: every (plant, controller) run, the recording and the CSV streamed while they
/// run (memory does not grow with the duration), then the summary. Every output is written to
/// a temporary file beside its target and renamed over it only when every output is complete
/// and flushed; a write error (a full disk at the last flush included) fails the job and
/// leaves no partial file. A run that diverges keeps its rows up to the failure and the other
/// runs go on; an interrupt stops the current run at its next tick and finishes the outputs.
pub fn execute(sc: &Scenario, job: &Job) -> Result<Done, Failure> {
    let duration = match job.duration_s {
        Some(d) => {
            crate::scenario::check_duration(d, sc.step_s, sc.period_s())
                .map_err(|e| Failure::BadInput(format!("--duration {d}: {e}")))?;
            d
        }
        None => sc.duration_s,
    };
    for name in &job.only {
        if !sc.controllers.iter().any(|c| &c.label == name) {
            return Err(Failure::BadInput(format!(
                "--controller {name}: {} has no such controller (it has: {})",
                sc.source.display(),
                sc.controllers
                    .iter()
                    .map(|c| c.label.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    let specs: Vec<&ControllerSpec> = sc
        .controllers
        .iter()
        .filter(|c| job.only.is_empty() || job.only.contains(&c.label))
        .collect();
    let sink = if job.outputs.no_recording {
        None
    } else {
        Some(job.outputs.recording.clone().unwrap_or_else(|| {
            Sink::File(PathBuf::from("recordings").join(format!("{}.rrd", file_name_for(&sc.name))))
        }))
    };
    if let Some(Sink::Connect(Some(url))) = &sink {
        url.parse::<rerun::external::re_uri::ProxyUri>().map_err(|e| {
            Failure::BadInput(format!(
                "--connect {url}: not a viewer address ({e}); e.g. rerun+http://127.0.0.1:9876/proxy"
            ))
        })?;
    }

    // A carriage that does not rest on its rail is bad input, found before anything runs.
    if job.plants.contains(&PlantKind::Engine) {
        sc.try_engine_plant()
            .map_err(|e| Failure::BadInput(format!("{}: plant.urdf: {e}", sc.source.display())))?;
    }

    // Plan the outputs: distinct from each other and from the inputs, each beside its target.
    let rec_path = match &sink {
        Some(Sink::File(p)) => Some(p.clone()),
        _ => None,
    };
    let mut named: Vec<(&str, &Path)> = Vec::new();
    if let Some(p) = &rec_path {
        let what = if job.outputs.recording.is_some() {
            "--save"
        } else {
            "the recording"
        };
        named.push((what, p));
    }
    if let Some(p) = &job.outputs.summary {
        named.push(("--summary", p));
    }
    if let Some(p) = &job.outputs.csv {
        named.push(("--csv", p));
    }
    let plot_format = job
        .outputs
        .plot
        .as_deref()
        .map(crate::output::plot::Format::of)
        .transpose()?;
    if let Some(p) = &job.outputs.plot {
        named.push(("--plot", p));
    }
    let mut inputs: Vec<(&str, &Path)> = vec![("the URDF", &sc.slider.source)];
    if sc.source.exists() {
        inputs.push(("the scenario", &sc.source));
    }
    check_distinct(&named, &inputs)?;
    let rec_target = rec_path.as_deref().map(Target::plan).transpose()?;
    let summary_target = job
        .outputs
        .summary
        .as_deref()
        .map(Target::plan)
        .transpose()?;
    let csv_target = job.outputs.csv.as_deref().map(Target::plan).transpose()?;
    let plot_target = job.outputs.plot.as_deref().map(Target::plan).transpose()?;

    // The runs, with what each will log, known before they run.
    let plan: Vec<(PlantKind, &ControllerSpec, RunInfo)> = job
        .plants
        .iter()
        .flat_map(|&plant| {
            specs.iter().map(move |spec| {
                let info = RunInfo {
                    plant,
                    output: sc.nominal.slider().output(),
                    has_estimate: spec.kind().has_estimate(),
                    force_state: sc.true_model.slider().force_state(),
                    has_load: !sc.load.is_empty(),
                };
                (plant, *spec, info)
            })
        })
        .collect();
    let mut csv = match &csv_target {
        Some(t) => {
            let infos: Vec<RunInfo> = plan.iter().map(|p| p.2).collect();
            let cols = columns(&infos);
            let mut w = CsvWriter {
                out: std::io::BufWriter::with_capacity(1 << 20, t.open()?),
                path: t.path().to_owned(),
                cols,
                line: String::new(),
                error: None,
            };
            let header = csv_header(&w.cols, sc.nominal.slider().output()) + "\n";
            w.write(header.as_bytes());
            Some(w)
        }
        None => None,
    };
    let streamer = match (&sink, &rec_target) {
        (Some(Sink::File(_)), Some(t)) => Some(Sink::File(t.write_path().to_owned())),
        (Some(other), _) => Some(other.clone()),
        (None, _) => None,
    }
    .map(|s| recording::Streamer::start(sc, &s).map_err(|e| Failure::Failed(format!("{e:#}"))))
    .transpose()?;

    // Each run on the pool, its CSV rows to a segment of its own (joined in order after);
    // its recording rows to the recorder, tagged with its index.
    let csv_dir = csv_target.as_ref().map(|t| match t.path().parent() {
        _ if !t.is_temp() => std::env::temp_dir(),
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    });
    let cols = csv.as_ref().map(|w| w.cols.clone()).unwrap_or_default();
    let rec_sinks: Vec<Option<recording::StreamSink>> = plan
        .iter()
        .enumerate()
        .map(|(i, (_, spec, _))| streamer.as_ref().map(|s| s.run_sink(&spec.label, i)))
        .collect();
    let segment_error: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);
    // The engine runs share one world (a batch, each bit for bit as alone) where there are
    // several; every model run is a work item of its own.
    type Item<'s> = (
        usize,
        PlantKind,
        &'s ControllerSpec,
        Option<recording::StreamSink>,
    );
    let mut engine_group: Vec<Item<'_>> = Vec::new();
    let mut groups: Vec<Vec<Item<'_>>> = Vec::new();
    for (i, ((plant, spec, _), rec)) in plan.iter().zip(rec_sinks).enumerate() {
        if *plant == PlantKind::Engine {
            engine_group.push((i, *plant, *spec, rec));
        } else {
            groups.push(vec![(i, *plant, *spec, rec)]);
        }
    }
    if engine_group.len() > 1 {
        groups.insert(0, engine_group);
    } else {
        groups.splice(0..0, engine_group.into_iter().map(|it| vec![it]));
    }
    let batch = |items: Vec<Item<'_>>| -> Vec<Outcome> {
        if job.interrupt.as_ref().and_then(Interrupt::caught).is_some() {
            return items.into_iter().map(|it| (it.0, None)).collect();
        }
        let mut segments: Vec<Option<CsvSegment>> = Vec::with_capacity(items.len());
        for _ in &items {
            match csv_dir
                .as_ref()
                .map(|dir| CsvSegment::create(dir, &cols))
                .transpose()
            {
                Ok(seg) => segments.push(seg),
                Err(e) => {
                    *segment_error.lock().unwrap_or_else(|p| p.into_inner()) =
                        Some(format!("cannot write a CSV segment: {e}"));
                    return items.into_iter().map(|it| (it.0, None)).collect();
                }
            }
        }
        let index: Vec<usize> = items.iter().map(|it| it.0).collect();
        let specs: Vec<(PlantKind, &ControllerSpec)> =
            items.iter().map(|it| (it.1, it.2)).collect();
        let mut recs: Vec<Option<recording::StreamSink>> =
            items.into_iter().map(|it| it.3).collect();
        let mut curves: Vec<Option<crate::output::plot::CurveSink>> = specs
            .iter()
            .map(|(plant, spec)| {
                plot_target
                    .as_ref()
                    .map(|_| crate::output::plot::CurveSink::new(plant.name(), &spec.label))
            })
            .collect();
        let results = {
            let mut csv_runs: Vec<Option<CsvRun<'_>>> = segments
                .iter_mut()
                .zip(&specs)
                .map(|(seg, (plant, spec))| {
                    seg.as_mut().map(|w| CsvRun {
                        csv: &mut w.writer,
                        plant: *plant,
                        label: spec.label.clone(),
                    })
                })
                .collect();
            let mut tees: Vec<Tee<'_>> = recs
                .iter_mut()
                .zip(csv_runs.iter_mut())
                .zip(curves.iter_mut())
                .map(|((r, c), p)| {
                    Tee::new([
                        r.as_mut().map(|s| s as &mut dyn RowSink),
                        c.as_mut().map(|s| s as &mut dyn RowSink),
                        p.as_mut().map(|s| s as &mut dyn RowSink),
                    ])
                })
                .collect();
            let stop = job.interrupt.as_ref().map(Interrupt::token);
            let opts = |tee| opts_for(tee, duration, stop);
            if specs.len() > 1 {
                let items: Vec<(&Scenario, &ControllerSpec, RunOptions<'_>)> = tees
                    .iter_mut()
                    .zip(&specs)
                    .map(|(t, (_, spec))| (sc, *spec, opts(t)))
                    .collect();
                match run_engine_batch(items) {
                    Ok(r) => r,
                    Err(e) => specs.iter().map(|_| Err(e.clone())).collect(),
                }
            } else {
                let (plant, spec) = specs[0];
                vec![run(sc, plant, spec, opts(&mut tees[0]))]
            }
        };
        index
            .into_iter()
            .zip(results.into_iter().zip(segments).zip(curves))
            .map(|(i, ((r, seg), c))| (i, Some((r, seg, c.map(|c| c.curves)))))
            .collect()
    };
    let mut outcomes: Vec<Outcome> = if job.threads == 1 || groups.len() == 1 {
        // On the calling thread: a sweep runs its variants' jobs from its own pool, and a
        // pool built here would let the waiting worker start other variants meanwhile.
        groups.into_iter().flat_map(batch).collect()
    } else {
        use rayon::prelude::*;
        let go = || {
            groups
                .into_par_iter()
                .flat_map_iter(batch)
                .collect::<Vec<_>>()
        };
        match rayon::ThreadPoolBuilder::new()
            .num_threads(job.threads)
            .build()
        {
            Ok(pool) => pool.install(go),
            Err(_) => go(),
        }
    };
    outcomes.sort_by_key(|o| o.0);
    let outcomes: Vec<_> = outcomes.into_iter().map(|o| o.1).collect();
    let mut runs: Vec<RunResult> = Vec::new();
    let mut summaries: Vec<Summary> = Vec::new();
    let mut failures: Vec<RunError> = Vec::new();
    let mut interrupted = job.interrupt.as_ref().and_then(Interrupt::caught);
    let mut ran = Vec::new();
    let mut figure = crate::output::plot::RunFigure {
        title: sc.name.clone(),
        y_unit: Signal::Reference
            .unit(sc.nominal.slider().output())
            .to_owned(),
        u_unit: Signal::UApplied
            .unit(sc.nominal.slider().output())
            .to_owned(),
        runs: Vec::new(),
    };
    for (k, outcome) in outcomes.into_iter().enumerate() {
        let (plant, spec, _) = plan[k];
        let Some((result, segment, run_curves)) = outcome else {
            // Not started: an interrupt came first (or a CSV segment failed, which fails the job).
            if let Some(sig) = job.interrupt.as_ref().and_then(Interrupt::caught) {
                summaries.push(skipped_row(sc, plant, spec, sig));
            }
            continue;
        };
        match result {
            Ok(r) => {
                summaries.push(r.summary(sc));
                figure.runs.extend(run_curves);
                if let Some(sig) = r.trace.interrupted {
                    interrupted = Some(sig);
                }
                runs.push(r);
            }
            Err(e) => {
                summaries.push(failed_row(sc, plant, spec, &e));
                failures.push(e);
            }
        }
        ran.push(k);
        if let (Some(w), Some(seg)) = (csv.as_mut(), segment) {
            w.append(seg);
        }
    }

    // Finish every output, then commit them all, or none.
    let descs: Vec<RunDesc> = ran
        .iter()
        .map(|k| (*k, &plan[*k]))
        .map(|(index, (plant, spec, info))| RunDesc {
            index,
            plant: *plant,
            label: spec.label.clone(),
            info: *info,
        })
        .collect();
    let mut errors: Vec<Failure> = Vec::new();
    if let Some(e) = segment_error
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
    {
        errors.push(Failure::Failed(e));
    }
    if let Some(s) = streamer
        && let Err(e) = s.finish(&descs)
    {
        errors.push(Failure::Failed(format!("{e:#}")));
    }
    if let Some(w) = csv.take()
        && let Err(e) = w.finish()
    {
        errors.push(e);
    }
    if let Some(t) = &summary_target {
        let json = serde_json::to_string_pretty(&summaries).expect("summaries serialise") + "\n";
        let written = t.open().and_then(|mut f| {
            f.write_all(json.as_bytes())
                .and_then(|()| {
                    f.sync_all().or_else(|e| match e.raw_os_error() {
                        Some(libc::EINVAL) | Some(libc::ENOTSUP) => Ok(()),
                        _ => Err(e),
                    })
                })
                .map_err(|e| Failure::Failed(format!("{}: cannot write: {e}", t.path().display())))
        });
        if let Err(e) = written {
            errors.push(e);
        }
    }
    if let (Some(t), Some(format)) = (&plot_target, plot_format) {
        let written = if figure.runs.is_empty() {
            Err(Failure::Failed(format!(
                "{}: no run finished; nothing to plot",
                t.path().display()
            )))
        } else {
            crate::output::plot::run_picture(&figure, format).and_then(|bytes| {
                t.open().and_then(|mut f| {
                    f.write_all(&bytes).map_err(|e| {
                        Failure::Failed(format!("{}: cannot write: {e}", t.path().display()))
                    })
                })
            })
        };
        if let Err(e) = written {
            errors.push(e);
        }
    }
    if let Some(e) = errors.into_iter().next() {
        return Err(e); // the temporary files are removed as they drop
    }
    for t in [rec_target, summary_target, csv_target, plot_target]
        .into_iter()
        .flatten()
    {
        t.commit()?;
    }
    Ok(Done {
        runs,
        summaries,
        recording: rec_path,
        failures,
        interrupted,
    })
}

/// A job's run options with `tee` as the sink (none when it feeds nothing).
fn opts_for<'t, 'a: 't>(
    tee: &'t mut Tee<'a>,
    duration_s: f64,
    stop: Option<&'t AtomicUsize>,
) -> RunOptions<'t> {
    let any = tee.sinks.iter().any(Option::is_some);
    RunOptions {
        duration_s,
        keep_trace: false,
        sink: if any {
            Some(tee as &mut dyn RowSink)
        } else {
            None
        },
        stop,
    }
}

fn create_parent(path: &Path) -> Result<(), Failure> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| {
            Failure::Failed(format!("{}: cannot create the folder: {e}", dir.display()))
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::Status;

    #[test]
    fn status_names_are_the_names_the_summary_writes() {
        for s in [
            Status::Ok,
            Status::Interrupted,
            Status::Diverged,
            Status::Failed,
            Status::Skipped,
        ] {
            assert_eq!(serde_json::to_value(s).unwrap(), s.name());
        }
    }
}
