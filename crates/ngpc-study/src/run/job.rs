//! The job of `ngpc run` and `ngpc compare`: plan (check the request, plan every output's
//! target, list the runs) → dispatch (the runs on the pool, their rows streamed to the outputs)
//! → collect (the runs' results and rows in order) → finish (every output complete, then all
//! of them committed, or none).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;

use super::{
    Interrupt, RunOptions, RunResult, Status, Summary, on_pool, run, run_engine_batch, signal_name,
};
use crate::error::StudyError;
use ngpc_output::atomic::check_distinct;
use ngpc_output::csv::RunCsv;
use ngpc_output::plot::RunPlot;
use ngpc_output::recording::{RecordingOutput, Sink, ViewerSlot, Waited, connect};
use ngpc_output::{Output, OutputError, RunDesc, RunSink, SummaryJson};
use ngpc_scenario::Scenario;
use ngpc_sim::RunError;
use ngpc_sim::control::ControllerSpec;
use ngpc_sim::plant::PlantKind;
use ngpc_sim::signals::{RowSink, Trace};

/// What a job writes: each output asked for becomes an [`Output`] ([`Outputs::list`]).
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
    /// A picture of the runs (PNG or SVG by the extension): [`ngpc_output::plot`].
    pub plot: Option<PathBuf>,
}

impl Outputs {
    /// The outputs asked for, in the order they are checked, planned and finished (the
    /// recording goes to `recording`, checked by [`recording_sink`]).
    fn list(
        &self,
        recording: Option<Sink>,
        viewer: &ViewerSlot,
    ) -> Result<Vec<Box<dyn Output>>, StudyError> {
        let mut list: Vec<Box<dyn Output>> = Vec::new();
        if let Some(sink) = recording {
            let what = if self.recording.is_some() {
                "--save"
            } else {
                "the recording"
            };
            list.push(Box::new(
                RecordingOutput::new(sink, what).with_viewer(viewer.clone()),
            ));
        }
        if let Some(p) = &self.summary {
            list.push(Box::new(SummaryJson::new(p)));
        }
        if let Some(p) = &self.csv {
            list.push(Box::new(RunCsv::new(p)));
        }
        if let Some(p) = &self.plot {
            list.push(Box::new(RunPlot::new(p)?));
        }
        Ok(list)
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
    /// A physics step too coarse for the plant's stiffness ([`Scenario::check_step`]) fails
    /// that plant's runs (their rows `failed`, with the refusal as the reason) instead of
    /// refusing the job: a sweep's variant. Off by default.
    pub coarse_step_fails_runs: bool,
    /// Keep every run's rows in [`Done::runs`] (memory grows with the duration; the Python
    /// bindings hand them over as arrays). Default: only the metrics.
    pub keep_traces: bool,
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
    /// Whether the outputs were written: `false` only when a signal came while the job waited
    /// for a viewer (`--connect`), before anything ran.
    pub written: bool,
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

/// The row of a run that failed.
fn failed_row(sc: &Scenario, plant: PlantKind, spec: &ControllerSpec, e: &RunError) -> Summary {
    let (status, time) = match e {
        RunError::Diverged { time_s, .. } => (Status::Diverged, *time_s),
        _ => (Status::Failed, 0.0),
    };
    row_without_metrics(sc, plant, spec, status, e.to_string(), time)
}

/// A job a signal stopped before any run started and any output was made: every row skipped.
fn not_run(sc: &Scenario, plan: &[Planned<'_>], sig: i32) -> Done {
    Done {
        runs: Vec::new(),
        summaries: plan
            .iter()
            .map(|p| skipped_row(sc, p.desc.plant, p.spec, sig))
            .collect(),
        recording: None,
        failures: Vec::new(),
        interrupted: Some(sig),
        written: false,
    }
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
    let n = &sc.naming;
    Summary {
        scenario: sc.name.clone(),
        plant,
        controller: spec.label.clone(),
        kind: spec.kind().name().to_owned(),
        model: sc.nominal.kind().to_owned(),
        output: n.output_name().to_owned(),
        output_unit: n.output_unit().to_owned(),
        input_unit: n.input_unit().to_owned(),
        disturbance_unit: n.disturbance_unit().to_owned(),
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

/// The job's request checked: the duration and the controllers to run.
fn check_request<'s>(
    sc: &'s Scenario,
    job: &Job,
) -> Result<(f64, Vec<&'s ControllerSpec>), StudyError> {
    let duration = match job.duration_s {
        Some(d) => {
            ngpc_scenario::check_duration(d, sc.step_s, sc.period_s()).map_err(|e| {
                StudyError::Refused(format!("--duration {}: {e}", ngpc_sim::input::Num(d)))
            })?;
            d
        }
        None => sc.duration_s,
    };
    for name in &job.only {
        if !sc.controllers.iter().any(|c| &c.label == name) {
            return Err(StudyError::Refused(format!(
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
    let specs = sc
        .controllers
        .iter()
        .filter(|c| job.only.is_empty() || job.only.contains(&c.label))
        .collect();
    Ok((duration, specs))
}

/// Where the recording goes (`None`: nowhere), its address checked.
fn recording_sink(sc: &Scenario, job: &Job) -> Result<Option<Sink>, StudyError> {
    let sink = if job.outputs.no_recording {
        None
    } else {
        Some(job.outputs.recording.clone().unwrap_or_else(|| {
            Sink::File(PathBuf::from("recordings").join(format!("{}.rrd", file_name_for(&sc.name))))
        }))
    };
    if let Some(Sink::Connect(v)) = &sink {
        v.uri()?;
        if !(v.timeout_s.is_finite() && v.timeout_s > 0.0) {
            return Err(StudyError::Refused(format!(
                "--connect-timeout {}: the wait for a viewer is a finite number of seconds > 0",
                ngpc_sim::input::Num(v.timeout_s)
            )));
        }
    }
    Ok(sink)
}

/// One run of the job's plan: its controller and what the outputs need to know of it.
struct Planned<'s> {
    spec: &'s ControllerSpec,
    desc: RunDesc,
}

/// The runs, with what each will log, known before they run.
fn plan_runs<'s>(sc: &Scenario, job: &Job, specs: &[&'s ControllerSpec]) -> Vec<Planned<'s>> {
    job.plants
        .iter()
        .flat_map(|&plant| specs.iter().map(move |spec| (plant, *spec)))
        .enumerate()
        .map(|(index, (plant, spec))| Planned {
            spec,
            desc: RunDesc {
                index,
                plant,
                label: spec.label.clone(),
                info: sc.run_info(plant, spec),
            },
        })
        .collect()
}

/// Checks the outputs: distinct from each other and from the inputs.
fn check_outputs(sc: &Scenario, outputs: &[Box<dyn Output>]) -> Result<(), StudyError> {
    let named: Vec<(&str, &Path)> = outputs.iter().filter_map(|o| o.file()).collect();
    let mut inputs: Vec<(&str, &Path)> = vec![("the URDF", &sc.slider.source)];
    if sc.source.exists() {
        inputs.push(("the scenario", &sc.source));
    }
    Ok(check_distinct(&named, &inputs)?)
}

/// Plans the outputs, each beside its target (checked first: [`check_outputs`]).
fn plan_outputs(
    sc: &Scenario,
    outputs: &mut [Box<dyn Output>],
    plan: &[Planned<'_>],
) -> Result<(), StudyError> {
    let descs: Vec<RunDesc> = plan.iter().map(|p| p.desc.clone()).collect();
    for o in outputs.iter_mut() {
        o.plan(sc, &descs)?;
    }
    Ok(())
}

/// A run's sinks, one slot per output (empty where an output does not watch rows), as one.
struct Tee {
    sinks: Vec<Option<Box<dyn RunSink>>>,
    /// The smallest batch of the sinks (asked at every tick: computed once).
    batch: usize,
}

impl Tee {
    fn new(sinks: Vec<Option<Box<dyn RunSink>>>) -> Self {
        let batch = sinks
            .iter()
            .flatten()
            .map(|s| s.batch_rows())
            .min()
            .unwrap_or(usize::MAX);
        Self { sinks, batch }
    }

    fn is_empty(&self) -> bool {
        self.sinks.iter().all(Option::is_none)
    }
}

impl RowSink for Tee {
    fn batch_rows(&self) -> usize {
        self.batch
    }
    fn rows(&mut self, trace: &Trace, range: std::ops::Range<usize>) {
        for s in self.sinks.iter_mut().flatten() {
            s.rows(trace, range.clone());
        }
    }
}

/// How a run of the job went: skipped (a signal came before it started), or its result.
enum Ran {
    Skipped(i32),
    Done(Box<Result<RunResult, RunError>>),
}

/// A run handed to the pool: its index in the plan, its plant and controller, its sinks.
struct Item<'s> {
    index: usize,
    plant: PlantKind,
    spec: &'s ControllerSpec,
    tee: Tee,
}

/// A run back from the pool.
struct Ended {
    index: usize,
    ran: Ran,
    tee: Tee,
}

/// Every run's sinks, made before any run (an output that cannot take a run fails the job
/// before anything runs).
fn items<'s>(
    outputs: &mut [Box<dyn Output>],
    plan: &[Planned<'s>],
) -> Result<Vec<Item<'s>>, StudyError> {
    plan.iter()
        .map(|p| {
            let sinks = outputs
                .iter_mut()
                .map(|o| o.sink(&p.desc))
                .collect::<Result<Vec<_>, OutputError>>()?;
            Ok(Item {
                index: p.desc.index,
                plant: p.desc.plant,
                spec: p.spec,
                tee: Tee::new(sinks),
            })
        })
        .collect()
}

/// The work items: the engine runs share one world (a batch, each bit for bit as alone) where
/// there are several; every model run is a work item of its own.
fn groups(items: Vec<Item<'_>>) -> Vec<Vec<Item<'_>>> {
    let (engine, model): (Vec<Item<'_>>, Vec<Item<'_>>) = items
        .into_iter()
        .partition(|it| it.plant == PlantKind::Engine);
    let mut groups: Vec<Vec<Item<'_>>> = Vec::new();
    if engine.len() > 1 {
        groups.push(engine);
    } else {
        groups.extend(engine.into_iter().map(|it| vec![it]));
    }
    groups.extend(model.into_iter().map(|it| vec![it]));
    groups
}

/// What every work item shares.
struct Dispatch<'a> {
    sc: &'a Scenario,
    job: &'a Job,
    duration_s: f64,
}

impl Dispatch<'_> {
    fn caught(&self) -> Option<i32> {
        self.job.interrupt.as_ref().and_then(Interrupt::caught)
    }

    /// A run's options with `tee` as its sink (none when it feeds nothing).
    fn opts<'t>(&self, tee: &'t mut Tee, stop: Option<&'t AtomicUsize>) -> RunOptions<'t> {
        RunOptions {
            duration_s: self.duration_s,
            keep_trace: self.job.keep_traces,
            sink: if tee.is_empty() {
                None
            } else {
                Some(tee as &mut dyn RowSink)
            },
            stop,
        }
    }

    /// Runs one work item: a batch of engine runs, or one run, each feeding its tee.
    fn run_group(&self, mut items: Vec<Item<'_>>) -> Vec<Ended> {
        let results: Vec<Ran> = if let Some(sig) = self.caught() {
            items.iter().map(|_| Ran::Skipped(sig)).collect()
        } else {
            let stop = self.job.interrupt.as_ref().map(Interrupt::token);
            if items.len() > 1 {
                let specs: Vec<&ControllerSpec> = items.iter().map(|it| it.spec).collect();
                let batch: Vec<(&Scenario, &ControllerSpec, RunOptions<'_>)> = items
                    .iter_mut()
                    .map(|it| (self.sc, it.spec, self.opts(&mut it.tee, stop)))
                    .collect();
                match run_engine_batch(batch) {
                    Ok(r) => r.into_iter().map(|r| Ran::Done(Box::new(r))).collect(),
                    Err(e) => specs
                        .iter()
                        .map(|_| Ran::Done(Box::new(Err(e.clone()))))
                        .collect(),
                }
            } else {
                let it = &mut items[0];
                let opts = self.opts(&mut it.tee, stop);
                vec![Ran::Done(Box::new(run(self.sc, it.plant, it.spec, opts)))]
            }
        };
        items
            .into_iter()
            .zip(results)
            .map(|(it, ran)| Ended {
                index: it.index,
                ran,
                tee: it.tee,
            })
            .collect()
    }
}

/// Runs every work item, on the pool unless the job runs on one thread; the runs back in order.
fn dispatch(d: &Dispatch<'_>, groups: Vec<Vec<Item<'_>>>) -> Vec<Ended> {
    let mut ended: Vec<Ended> = if d.job.threads == 1 || groups.len() == 1 {
        // On the calling thread: a sweep runs its variants' jobs from its own pool, and a
        // pool built here would let the waiting worker start other variants meanwhile.
        groups.into_iter().flat_map(|g| d.run_group(g)).collect()
    } else {
        use rayon::prelude::*;
        on_pool(d.job.threads, || {
            groups
                .into_par_iter()
                .flat_map_iter(|g| d.run_group(g))
                .collect::<Vec<_>>()
        })
    };
    ended.sort_by_key(|e| e.index);
    ended
}

/// Hands each run's summary row and sinks to the outputs, in order, and gathers the job's
/// results.
fn collect(
    sc: &Scenario,
    plan: &[Planned<'_>],
    outputs: &mut [Box<dyn Output>],
    ended: Vec<Ended>,
    interrupted: Option<i32>,
) -> Done {
    let mut done = Done {
        runs: Vec::new(),
        summaries: Vec::new(),
        recording: None,
        failures: Vec::new(),
        interrupted,
        written: true,
    };
    for e in ended {
        let p = &plan[e.index];
        let ran = match e.ran {
            Ran::Skipped(sig) => Err(sig),
            Ran::Done(result) => Ok(*result),
        };
        let row = match ran {
            Err(sig) => skipped_row(sc, p.desc.plant, p.spec, sig),
            Ok(Ok(r)) => {
                if let Some(sig) = r.trace.interrupted {
                    done.interrupted = Some(sig);
                }
                let row = r.summary(sc);
                done.runs.push(r);
                row
            }
            Ok(Err(err)) => {
                let row = failed_row(sc, p.desc.plant, p.spec, &err);
                done.failures.push(err);
                row
            }
        };
        for (o, sink) in outputs.iter_mut().zip(e.tee.sinks) {
            o.collect(&p.desc, &row, sink);
        }
        done.summaries.push(row);
    }
    done
}

/// Finishes every output, then commits them all, or none: a rename that fails puts back the
/// targets renamed before it (the temporary files of an output not committed are removed as it
/// drops).
fn finish(outputs: Vec<Box<dyn Output>>) -> Result<(), StudyError> {
    let mut outputs = outputs;
    let mut first_error = None;
    for o in outputs.iter_mut() {
        if let Err(e) = o.finish()
            && first_error.is_none()
        {
            first_error = Some(e);
        }
    }
    if let Some(e) = first_error {
        return Err(e.into());
    }
    Ok(ngpc_output::atomic::commit_all(
        outputs.into_iter().filter_map(|o| o.into_target()),
    )?)
}

/// Runs a job: every (plant, controller) run, the recording and the CSV streamed while they
/// run (memory does not grow with the duration), then the summary. Every output is written to
/// a temporary file beside its target and renamed over it only when every output is complete
/// and flushed; a write error (a full disk at the last flush included) fails the job and
/// leaves no partial file. A run that diverges keeps its rows up to the failure and the other
/// runs go on; an interrupt stops the current run at its next tick and finishes the outputs.
pub fn execute(sc: &Scenario, job: &Job) -> Result<Done, StudyError> {
    // Plan: the request, the outputs, the runs.
    let (duration_s, specs) = check_request(sc, job)?;
    let sink = recording_sink(sc, job)?;
    // The engine simulates a slider; a formula model runs on the model plant.
    if job.plants.contains(&PlantKind::Engine)
        && let ngpc_core::model::ModelSpec::Formula(m) = &sc.nominal
        && !m.has_slider()
    {
        return Err(StudyError::Refused(format!(
            "--plant engine: {} has a formula model without `slider`, which runs on the model \
             plant (--plant model): the engine simulates a slider, and `[model] slider = \
             {{ position, velocity, mass, force }}` says which states are the carriage's",
            sc.source.display()
        )));
    }
    // A step too coarse for the plant's spring is bad input, found before anything runs.
    if !job.coarse_step_fails_runs {
        for &plant in &job.plants {
            sc.check_step(plant)
                .map_err(|e| StudyError::Refused(e.to_string()))?;
        }
    }
    // A carriage that does not rest on its rail is bad input, found before anything runs.
    if job.plants.contains(&PlantKind::Engine) {
        sc.try_engine_plant().map_err(|e| {
            StudyError::Refused(format!("{}: plant.urdf: {e}", sc.source.display()))
        })?;
    }
    let recording = match &sink {
        Some(Sink::File(p)) => Some(p.clone()),
        _ => None,
    };
    let viewer = match &sink {
        Some(Sink::Connect(v)) => Some(v.clone()),
        _ => None,
    };
    let slot = ViewerSlot::default();
    let mut outputs = job.outputs.list(sink, &slot)?;
    let plan = plan_runs(sc, job, &specs);
    check_outputs(sc, &outputs)?;
    // A viewer is waited for before any output's file is made: a job that times out or is
    // stopped meanwhile leaves nothing behind.
    if let Some(v) = viewer {
        match connect(&v, job.interrupt.as_ref().map(Interrupt::token))? {
            Waited::Connected(c) => {
                *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(c);
            }
            Waited::Interrupted(sig) => return Ok(not_run(sc, &plan, sig)),
        }
    }
    plan_outputs(sc, &mut outputs, &plan)?;
    ngpc_sim::progress::plan(duration_s * plan.len() as f64);

    // Dispatch, collect in order, finish.
    let d = Dispatch {
        sc,
        job,
        duration_s,
    };
    let ended = dispatch(&d, groups(items(&mut outputs, &plan)?));
    let mut done = collect(sc, &plan, &mut outputs, ended, d.caught());
    finish(outputs)?;
    done.recording = recording;
    Ok(done)
}
