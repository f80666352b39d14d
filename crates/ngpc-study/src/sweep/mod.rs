//! Studies: a grid over any scenario key by its dotted TOML path, Monte Carlo over
//! distributions, one row per (variant, plant, controller); deterministic slices (`--shard K/N`)
//! that merge back into exactly what the whole sweep writes, or are refused.
//!
//! Keys: `plant.coulomb_n`, `timing.control_period_s`, `model.mass_kg`, … ; `controller.KEY` sets
//! KEY on every controller, `controller[LABEL].KEY` on the one with that label (its `label`, or
//! its kind where it has none). Specs: `start:stop:count` (evenly spaced, both ends included),
//! `a,b,c` (a list), a single value; `~normal(mean,std)` and `~uniform(low,high)` draw one value per
//! Monte Carlo run from a ChaCha8 generator seeded by the scenario's seed and the run's index.
//!
//! A sweep keeps `ngpc run`'s promise: its outputs planned before any work ([`outputs`]), every
//! variant made from the user's own text (`ngpc_scenario::splice`: errors quote the user's lines) and checked
//! before any runs, the rows streamed to the outputs in order while the variants run on a
//! bounded queue (memory does not grow with the sweep), all outputs or none, a signal heard
//! within a tick.

mod merge;
mod outputs;
mod plan;
mod rows;

pub use merge::{Merged, merge};
pub use ngpc_scenario::{Overridden, absolute, load_with, parse_fixed, relative_path};
pub use ngpc_scenario::{Setting, Spec, parse_setting};
pub use outputs::{RECORD_MARKER, SweepOutputs};
pub use plan::{MAX_VARIANTS, Plan, Variant};
pub use rows::{Row, ShardHeader, write_csv};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};

use crate::Subject;
use crate::run::{self, Job, Status, StudyError};
use ngpc_output::recording::Sink;
use ngpc_scenario::arm::ArmScenario;
use ngpc_sim::plant::PlantKind;

/// A sweep: the scenario, its settings, how many Monte Carlo runs, the plants, its outputs.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The settings.
    pub settings: Vec<Setting>,
    /// Monte Carlo runs per grid point (0: none).
    pub monte_carlo: usize,
    /// The plants.
    pub plants: Vec<PlantKind>,
    /// This slice `(K, N)`: the variants whose index is K−1 modulo N.
    pub shard: Option<(usize, usize)>,
    /// Threads (0: one per core); the rows do not depend on it.
    pub threads: usize,
    /// Stops the sweep when a signal comes: the variants running finish their rows as
    /// `interrupted`; those not started are not run and not in the outputs.
    pub interrupt: Option<run::Interrupt>,
    /// What it writes.
    pub outputs: SweepOutputs,
    /// Rows kept in [`SweepDone::rows`] (the first ones; the outputs get every row).
    pub keep_rows: usize,
}

/// What a sweep tells its progress bar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Checking this many variants begins.
    Checking(usize),
    /// One more variant checked.
    Checked,
    /// Running this many variants begins.
    Running(usize),
    /// One more variant ran (its rows are in the outputs).
    Ran,
}

/// A sweep done: the rows kept, the counts, and the signal that stopped it if one did.
#[derive(Debug, Default)]
pub struct SweepDone {
    /// The first [`Sweep::keep_rows`] rows, in (variant, plant, controller) order.
    pub rows: Vec<Row>,
    /// Rows written to the outputs.
    pub row_count: usize,
    /// Rows by status: ok, interrupted, diverged, failed, skipped.
    pub by_status: [usize; 5],
    /// The first row that diverged or failed.
    pub first_failure: Option<Row>,
    /// Variants planned (the shard's).
    pub variants: usize,
    /// Variants that started (all of them unless a signal came).
    pub started: usize,
    /// The signal caught, if the sweep was interrupted.
    pub interrupted: Option<i32>,
}

fn status_slot(s: Status) -> usize {
    match s {
        Status::Ok => 0,
        Status::Interrupted => 1,
        Status::Diverged => 2,
        Status::Failed => 3,
        Status::Skipped => 4,
    }
}

impl SweepDone {
    /// Rows of this status.
    pub fn count(&self, s: Status) -> usize {
        self.by_status[status_slot(s)]
    }

    fn add(&mut self, r: Row, keep: usize) {
        self.by_status[status_slot(r.summary.status)] += 1;
        self.row_count += 1;
        if matches!(r.summary.status, Status::Diverged | Status::Failed)
            && self.first_failure.is_none()
        {
            self.first_failure = Some(r.clone());
        }
        if self.rows.len() < keep {
            self.rows.push(r);
        }
    }

    /// What went wrong in the rows that ran, as one line, if any did not run to the end:
    /// diverged or failed (a sweep exits 1 then, as `ngpc run` does for a failed run, with every
    /// row in its outputs). `None` when every row that ran is `ok` (interrupted rows are the
    /// interrupt's, reported by it).
    pub fn failures(&self) -> Option<String> {
        let first = self.first_failure.as_ref()?;
        let (d, f) = (self.count(Status::Diverged), self.count(Status::Failed));
        Some(format!(
            "{} of {} rows did not run to the end ({d} diverged, {f} failed); the first: variant {} \
             {}/{}: {}; every row is in the outputs with its status",
            d + f,
            self.row_count,
            first.variant,
            first.summary.plant,
            first.summary.controller,
            first.summary.reason.as_deref().unwrap_or("no reason given"),
        ))
    }
}

/// The plant a sweep of `scenario` runs on when none is asked for: the engine, but the model
/// plant for a formula model without a `slider` reading (the engine refuses it).
pub fn default_plants(scenario: &Path) -> Vec<PlantKind> {
    let model_only = ngpc_scenario::read_file(scenario)
        .ok()
        .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
        .and_then(|t| t.get("model").and_then(|m| m.as_table()).cloned())
        .is_some_and(|m| {
            m.get("kind").and_then(|k| k.as_str()) == Some("formula") && !m.contains_key("slider")
        });
    vec![if model_only {
        PlantKind::Model
    } else {
        PlantKind::Engine
    }]
}

/// The threads a sweep of `n` variants runs on.
fn thread_count(asked: usize, n: usize) -> usize {
    let t = if asked == 0 {
        std::thread::available_parallelism().map_or(1, usize::from)
    } else {
        asked
    };
    t.min(n).max(1)
}

/// Runs a sweep: plans it and its outputs, checks every variant, runs them (each variant's
/// runs as in `ngpc run`, its recording in the folder if asked), streams the rows in
/// (variant, plant, controller) order whatever the threads, then commits every output, or none
/// on an error. A signal while checking stops it with nothing written (`StudyError` is not used
/// for that: `interrupted` is set and no row is written).
pub fn run(sw: &Sweep, progress: &(dyn Fn(Progress) + Sync)) -> Result<SweepDone, StudyError> {
    let plan = Plan::new(sw)?;
    let indices: Vec<usize> = plan.indices().collect();
    let first = plan.variant(indices.first().copied().unwrap_or(0), &sw.scenario)?;
    let urdf = first.scenario.urdfs()[0].to_owned();
    let inputs: Vec<(&str, &Path)> = vec![("the scenario", &sw.scenario), ("the URDF", &urdf)];
    let shard = sw.shard.map(|shard| ShardHeader {
        shard,
        sweep: plan.hash,
        variants: plan.total,
        rows_per_variant: plan.rows_per_variant,
    });
    let mut outputs = outputs::Planned::new(&sw.outputs, &inputs, shard, &plan.value_keys())?;
    let mut done = SweepDone {
        variants: indices.len(),
        ..Default::default()
    };
    let caught = || sw.interrupt.as_ref().and_then(run::Interrupt::caught);
    progress(Progress::Checking(indices.len()));
    let engine = sw.plants.contains(&PlantKind::Engine);
    let each = |v: &Variant| -> Result<(), StudyError> {
        let u = v.scenario.urdfs();
        if u[0] != urdf {
            let u = [("the URDF", u[0])];
            let named: Vec<(&str, &Path)> =
                [("--csv", &sw.outputs.csv), ("--json", &sw.outputs.json)]
                    .into_iter()
                    .filter_map(|(w, p)| Some((w, p.as_deref()?)))
                    .collect();
            ngpc_output::atomic::check_distinct(&named, &u)?;
        }
        match &v.scenario {
            Subject::Slider(sc) if engine => {
                sc.try_engine_plant().map_err(|e| {
                    StudyError::Refused(format!("variant {}: plant.urdf: {e}", v.index))
                })?;
            }
            Subject::Slider(_) => {}
            Subject::Arm(a) => check_arm_variant(&plan, v.index, a, engine)?,
        }
        Ok(())
    };
    let checked = plan.check_all(
        &sw.scenario,
        sw.threads,
        sw.interrupt.as_ref(),
        &each,
        &|| progress(Progress::Checked),
    );
    match checked {
        Ok(()) => {}
        Err(Ok(sig)) => {
            done.interrupted = Some(sig);
            return Ok(done);
        }
        Err(Err(e)) => return Err(e),
    }
    progress(Progress::Running(indices.len()));
    let queue = Queue::new(thread_count(sw.threads, indices.len()));
    queue.run(&plan, sw, &indices, &mut outputs, &mut done, progress)?;
    done.interrupted = caught();
    outputs.finish(&marker(sw, &plan, &done))?;
    Ok(done)
}

/// An arm's variant checked before any runs: as many joints as the first (its rows are per
/// joint), its engine plant built when the sweep runs one.
fn check_arm_variant(
    plan: &Plan,
    index: usize,
    a: &ArmScenario,
    engine: bool,
) -> Result<(), StudyError> {
    if plan.arm_joints != Some(a.spec.dof()) {
        return Err(StudyError::Refused(format!(
            "variant {index}: {} joints ({}) where the sweep's first variant has {}: a sweep's \
             variants of an arm keep its joints (its rows are per joint)",
            a.spec.dof(),
            a.joint_names().join(", "),
            plan.arm_joints.unwrap_or(0)
        )));
    }
    if engine {
        crate::arm::engine_plant(a).map_err(|e| e.prefixed(&format!("variant {index}: ")))?;
    }
    Ok(())
}

/// The recordings' folder's marker: which sweep wrote it.
fn marker(sw: &Sweep, plan: &Plan, done: &SweepDone) -> String {
    let mut m = format!(
        "ngpc sweep {:016x}\nscenario {}\n",
        plan.hash,
        sw.scenario.display()
    );
    for s in &sw.settings {
        m.push_str(&format!("--set {}\n", s.arg));
    }
    m.push_str(&format!(
        "variants {} of {}, {} started\n",
        done.variants, plan.total, done.started
    ));
    m
}

/// One variant run: its rows (`None`: not started, a signal came first).
type Ran = Option<Result<Vec<Row>, StudyError>>;

/// The variants handed out in order to a fixed set of threads, at most `window` ahead of the
/// last one written, so that the rows waiting to be written in order stay few.
struct Queue {
    threads: usize,
    window: usize,
    next: AtomicUsize,
    written: Mutex<usize>,
    moved: Condvar,
    stop: AtomicBool,
}

impl Queue {
    fn new(threads: usize) -> Self {
        Self {
            threads,
            window: 4 * threads,
            next: AtomicUsize::new(0),
            written: Mutex::new(0),
            moved: Condvar::new(),
            stop: AtomicBool::new(false),
        }
    }

    /// Waits until position `pos` is within the window; `false` if the sweep stops meanwhile.
    fn wait_for_room(&self, pos: usize, caught: &dyn Fn() -> bool) -> bool {
        let mut w = self.written.lock().unwrap_or_else(|e| e.into_inner());
        while pos >= *w + self.window {
            if self.stop.load(Ordering::Relaxed) || caught() {
                return false;
            }
            w = self
                .moved
                .wait_timeout(w, std::time::Duration::from_millis(20))
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        !self.stop.load(Ordering::Relaxed) && !caught()
    }

    /// Runs the variants at `indices` and writes their rows in order.
    fn run(
        &self,
        plan: &Plan,
        sw: &Sweep,
        indices: &[usize],
        outputs: &mut outputs::Planned,
        done: &mut SweepDone,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<(), StudyError> {
        let caught = || {
            sw.interrupt
                .as_ref()
                .and_then(run::Interrupt::caught)
                .is_some()
        };
        let record = outputs.record_dir().map(Path::to_owned);
        let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Ran)>(self.window);
        std::thread::scope(|s| {
            for _ in 0..self.threads {
                let tx = tx.clone();
                let record = record.as_deref();
                s.spawn(move || {
                    loop {
                        let pos = self.next.fetch_add(1, Ordering::Relaxed);
                        if pos >= indices.len() {
                            break;
                        }
                        let ran = self
                            .wait_for_room(pos, &caught)
                            .then(|| run_variant(plan, sw, indices[pos], record));
                        // A position taken is always sent back (the rows stay in order); once
                        // the sweep stops, no more are taken.
                        let stopped = ran.is_none();
                        if tx.send((pos, ran)).is_err() || stopped {
                            break;
                        }
                    }
                });
            }
            drop(tx);
            let result = self.collect(rx, outputs, done, sw.keep_rows, progress);
            if result.is_err() {
                self.stop.store(true, Ordering::Relaxed);
            }
            result
        })
    }

    /// Writes the rows as they come back, in order.
    fn collect(
        &self,
        rx: std::sync::mpsc::Receiver<(usize, Ran)>,
        outputs: &mut outputs::Planned,
        done: &mut SweepDone,
        keep: usize,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<(), StudyError> {
        let mut pending: BTreeMap<usize, Ran> = BTreeMap::new();
        let mut next = 0;
        for (pos, ran) in rx {
            pending.insert(pos, ran);
            while let Some(ran) = pending.remove(&next) {
                next += 1;
                if let Some(rows) = ran {
                    done.started += 1;
                    for r in rows? {
                        outputs.row(&r)?;
                        done.add(r, keep);
                    }
                    progress(Progress::Ran);
                }
                *self.written.lock().unwrap_or_else(|e| e.into_inner()) = next;
                self.moved.notify_all();
            }
        }
        Ok(())
    }
}

/// The file of variant `index` of a sweep of `scenario` in a `--record` folder, by `ext`
/// (`rrd`, `csv`).
pub fn variant_file(dir: &Path, scenario: &str, index: usize, ext: &str) -> PathBuf {
    dir.join(format!("{}-v{index}.{ext}", run::file_name_for(scenario)))
}

/// Runs one variant as `ngpc run` would (on this thread), its recording and its run CSV in
/// `record` if given (`<scenario>-v<index>.rrd` and `.csv`: `ngpc plot SWEEP.csv --variant K
/// --record DIR` draws the CSVs' time responses).
fn run_variant(
    plan: &Plan,
    sw: &Sweep,
    index: usize,
    record: Option<&Path>,
) -> Result<Vec<Row>, StudyError> {
    let v = plan.variant(index, &sw.scenario)?;
    let recording = record.map(|dir| variant_file(dir, v.scenario.name(), v.index, "rrd"));
    let csv = record.map(|dir| variant_file(dir, v.scenario.name(), v.index, "csv"));
    let summaries = match &v.scenario {
        Subject::Slider(sc) => {
            let job = Job {
                plants: sw.plants.clone(),
                outputs: run::Outputs {
                    no_recording: recording.is_none(),
                    recording: recording.map(Sink::File),
                    csv,
                    ..Default::default()
                },
                threads: 1,
                interrupt: sw.interrupt.clone(),
                // A variant too stiff for its step is that variant's failure, not the sweep's.
                coarse_step_fails_runs: true,
                ..Default::default()
            };
            run::execute(sc, &job)?.summaries
        }
        Subject::Arm(a) => {
            let outputs = crate::arm::ArmOutputs {
                recording,
                csv,
                ..Default::default()
            };
            let done = crate::arm::execute(
                a,
                &crate::arm::ArmJobRequest {
                    plants: &sw.plants,
                    only: &[],
                    duration_s: None,
                    stop: sw.interrupt.as_ref().map(run::Interrupt::token),
                    outputs: &outputs,
                    keep_traces: false,
                },
            )?;
            crate::arm::summaries(a, &sw.plants, &done)
        }
    };
    Ok(summaries
        .into_iter()
        .map(|summary| Row {
            variant: v.index,
            values: v.values.clone(),
            summary,
        })
        .collect())
}
