//! Running a scenario: one closed-loop run per (plant, controller) pair, with its metrics and
//! the summary row other tools read, and the whole job of `ngpc run` / `ngpc compare` — the
//! recording streamed while the runs run, every output written under a temporary name and
//! renamed only when complete.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::control::{ControllerKind, ControllerSpec, build_controller};
use crate::metrics::Metrics;
use crate::model::{ModelFamily, ModelVisitor, SliderDynamics};
use crate::plant::{EngineConfig, EnginePlant, ModelPlant, ModelPlantConfig, PlantKind};
use crate::scenario::Scenario;
use crate::signals::{RowSink, Signal, Trace};
use crate::sim::{LoopMode, LoopOptions, MeasurementNoise, RunError, run_loop};
use crate::telemetry::{self, Sink};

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
    /// Physics steps taken.
    pub steps: u64,
    /// Simulated time in s.
    pub sim_time_s: f64,
    /// The metrics (`final_output`, `steady_state_error`, …; flattened into the object).
    #[serde(flatten)]
    pub metrics: Metrics,
    /// The true lumped disturbance at the end against the nominal model, in N.
    pub final_true_disturbance_n: Option<f64>,
    /// Wall-clock time of the run in s.
    pub wall_time_s: f64,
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
            steps: self.trace.steps,
            sim_time_s: self.trace.end_time_s,
            metrics: self.metrics.clone(),
            final_true_disturbance_n: Some(self.trace.final_truth.lumped_disturbance_n),
            wall_time_s: self.wall_time_s,
        }
    }
}

/// How one run of a scenario goes.
pub struct RunOptions<'a> {
    /// Simulated time in s.
    pub duration_s: f64,
    /// Keep every row (for CSV and recordings); without it only the metrics.
    pub keep_trace: bool,
    /// Receives the rows while the run runs (a recorder).
    pub sink: Option<&'a mut dyn RowSink>,
}

impl RunOptions<'_> {
    /// A run of `duration_s` that keeps its trace, without a sink.
    pub fn new(duration_s: f64) -> Self {
        Self {
            duration_s,
            keep_trace: true,
            sink: None,
        }
    }
}

impl Scenario {
    /// The engine plant of this scenario (its true model; the URDF's mass, damping and limits).
    pub fn engine_plant(&self) -> EnginePlant {
        let mut cfg = EngineConfig::from_spec(self.slider.clone(), self.step_s);
        cfg.model = self.plant.clone();
        cfg.coulomb_n = self.coulomb_n;
        cfg.nominal = self.nominal.clone();
        cfg.solver_iterations = self.solver_iterations;
        cfg.solver = self.solver;
        cfg.initial_position_m = self.initial_position_m;
        EnginePlant::new(cfg)
    }

    /// The model plant's configuration for `model` (the scenario's true model, statically
    /// typed; same friction, effort limit and start as the engine).
    pub fn model_plant_config<M: SliderDynamics>(&self, model: M) -> ModelPlantConfig<M> {
        let mut cfg = ModelPlantConfig::for_model(model, self.step_s);
        cfg.nominal = self.nominal.clone();
        cfg.coulomb_n = self.coulomb_n;
        cfg.effort_limit_n = self.slider.effort_n;
        cfg.initial_state = self.initial_state();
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
    let ctrl = build_controller(spec, &sc.nominal).map_err(|e| RunError::Setup(e.to_string()))?;
    let mut noise =
        MeasurementNoise::new(sc.seed, sc.noise.position_std_m, sc.noise.velocity_std_m_s);
    let with_noise = sc.noise != Default::default();
    let mode = match plant {
        PlantKind::Engine => LoopMode::Sampled,
        PlantKind::Model => sc.model_loop,
    };
    let lo = LoopOptions {
        period_steps: sc.period_steps,
        duration_s: opts.duration_s,
        mode,
        keep_trace: opts.keep_trace,
        noise: if with_noise { noise.as_mut() } else { None },
        sink: match opts.sink {
            Some(s) => Some(s as &mut dyn RowSink),
            None => None,
        },
    };
    let start = Instant::now();
    let mut trace = match plant {
        PlantKind::Engine => run_loop(&mut sc.engine_plant(), ctrl, &sc.reference, lo)?,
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
            sc.plant.visit(OnModel { sc, ctrl, lo })?
        }
    };
    let wall_time_s = start.elapsed().as_secs_f64();
    trace.controller = spec.label.clone();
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

/// The signals any of `runs` has, in column order.
fn columns(runs: &[RunResult]) -> Vec<Signal> {
    Signal::ALL
        .iter()
        .copied()
        .filter(|s| runs.iter().any(|r| r.trace.has(*s)))
        .collect()
}

/// Writes the runs as CSV: one row per control tick, `plant,controller` then every signal any
/// run has (an empty cell where a run does not have it); the header names the units.
pub fn write_csv(runs: &[RunResult], out: &mut dyn std::io::Write) -> std::io::Result<()> {
    let cols = columns(runs);
    let output = runs
        .first()
        .map(|r| r.trace.info.output)
        .unwrap_or(crate::model::SliderOutput::Position);
    let mut header = String::from("plant,controller");
    for s in &cols {
        header.push_str(&format!(",{}[{}]", s.name(), s.unit(output)));
    }
    writeln!(out, "{header}")?;
    let mut line = String::new();
    for r in runs {
        let data: Vec<Option<&[f64]>> = cols
            .iter()
            .map(|s| r.trace.has(*s).then(|| r.trace.col(*s)))
            .collect();
        for k in 0..r.trace.len() {
            line.clear();
            line.push_str(r.plant.name());
            line.push(',');
            line.push_str(&r.label);
            for c in &data {
                line.push(',');
                match c {
                    Some(c) if c[k].is_finite() => line.push_str(&c[k].to_string()),
                    Some(_) => line.push_str("nan"),
                    None => {}
                }
            }
            writeln!(out, "{line}")?;
        }
    }
    Ok(())
}

/// Why a job failed, with the exit code it means.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Failure {
    /// Bad input: usage, scenario, URDF (exit 2).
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
    /// The summary as a JSON array.
    pub summary: Option<PathBuf>,
    /// Every signal, one row per control tick.
    pub csv: Option<PathBuf>,
}

/// What `ngpc run` and `ngpc compare` ask for.
#[derive(Clone, Debug)]
pub struct Job {
    /// The plants, in order.
    pub plants: Vec<PlantKind>,
    /// The controllers by label (empty: all of the scenario's).
    pub only: Vec<String>,
    /// Overrides the scenario's duration, in s.
    pub duration_s: Option<f64>,
    /// Its outputs.
    pub outputs: Outputs,
}

/// A job done: its runs and their summaries, and where the recording went.
pub struct Done {
    /// Every run, plant by plant, controller by controller.
    pub runs: Vec<RunResult>,
    /// Their summary rows.
    pub summaries: Vec<Summary>,
    /// The recording's file, if it went to one.
    pub recording: Option<PathBuf>,
}

/// Runs a job: every (plant, controller) run, the recording streamed while they run, then the
/// summary and CSV. Every file is written under a temporary name beside its target and renamed
/// when complete, so a failure never leaves a half-written output.
pub fn execute(sc: &Scenario, job: &Job) -> Result<Done, Failure> {
    if let Some(d) = job.duration_s
        && !(d.is_finite() && d > 0.0 && d >= sc.period_s())
    {
        return Err(Failure::BadInput(format!(
            "--duration {d}: must be finite and at least one control period ({} s)",
            sc.period_s()
        )));
    }
    let duration = job.duration_s.unwrap_or(sc.duration_s);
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
    let sink = job.outputs.recording.clone().unwrap_or_else(|| {
        Sink::File(PathBuf::from("recordings").join(format!("{}.rrd", sc.name)))
    });
    let (stream_to, file) = match &sink {
        Sink::File(p) => {
            create_parent(p)?;
            let tmp = partial(p);
            (Sink::File(tmp.clone()), Some((tmp, p.clone())))
        }
        other => (other.clone(), None),
    };
    let recorded = (|| -> Result<Vec<RunResult>, Failure> {
        let streamer = telemetry::Streamer::start(sc, &stream_to)
            .map_err(|e| Failure::Failed(format!("cannot start the recording: {e:#}")))?;
        let mut runs: Vec<RunResult> = Vec::new();
        for &plant in &job.plants {
            for spec in &specs {
                let mut rows = streamer.run_sink(&spec.label, runs.len());
                let opts = RunOptions {
                    duration_s: duration,
                    keep_trace: true,
                    sink: Some(&mut rows),
                };
                let r = run(sc, plant, spec, opts).map_err(|e| Failure::Failed(e.to_string()))?;
                runs.push(r);
            }
        }
        streamer
            .finish(&runs)
            .map_err(|e| Failure::Failed(format!("cannot write the recording: {e:#}")))?;
        Ok(runs)
    })();
    let runs = match (recorded, &file) {
        (Ok(runs), Some((tmp, path))) => {
            std::fs::rename(tmp, path)
                .map_err(|e| Failure::Failed(format!("{}: cannot write: {e}", path.display())))?;
            runs
        }
        (Ok(runs), None) => runs,
        (Err(e), file) => {
            if let Some((tmp, _)) = file {
                let _ = std::fs::remove_file(tmp);
            }
            return Err(e);
        }
    };
    let summaries: Vec<Summary> = runs.iter().map(|r| r.summary(sc)).collect();
    if let Some(p) = &job.outputs.summary {
        write_atomically(p, |tmp| {
            let json = serde_json::to_string_pretty(&summaries)?;
            std::fs::write(tmp, json + "\n")?;
            Ok(())
        })?;
    }
    if let Some(p) = &job.outputs.csv {
        write_atomically(p, |tmp| {
            let mut f = std::io::BufWriter::new(std::fs::File::create(tmp)?);
            write_csv(&runs, &mut f)?;
            std::io::Write::flush(&mut f)?;
            Ok(())
        })?;
    }
    Ok(Done {
        runs,
        summaries,
        recording: match sink {
            Sink::File(p) => Some(p),
            _ => None,
        },
    })
}

fn create_parent(path: &Path) -> Result<(), Failure> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| {
            Failure::Failed(format!("{}: cannot create the folder: {e}", dir.display()))
        })?;
    }
    Ok(())
}

fn partial(path: &Path) -> PathBuf {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    PathBuf::from(tmp)
}

fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> anyhow::Result<()>,
) -> Result<(), Failure> {
    create_parent(path)?;
    let tmp = partial(path);
    match write(&tmp).and_then(|()| std::fs::rename(&tmp, path).map_err(Into::into)) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(Failure::Failed(format!(
                "{}: cannot write: {e:#}",
                path.display()
            )))
        }
    }
}
