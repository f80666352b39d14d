//! Running a scenario: one closed-loop run per (plant, controller) pair with its metrics and
//! summary row ([`run`], [`run_engine_batch`], [`run_many`]), the whole job of `ngpc run` /
//! `ngpc compare` ([`execute`]: plan → dispatch → collect → finish), interrupts ([`Interrupt`]).

mod interrupt;
mod job;

pub use crate::error::StudyError;
pub use interrupt::{Interrupt, signal_name};
pub use job::{Done, Job, MAX_DERIVED_NAME, Outputs, execute, file_name_for};
pub use ngpc_output::atomic::write_file;
pub use ngpc_output::{Status, Summary};

use std::sync::atomic::AtomicUsize;
use std::time::Instant;

use ngpc_core::model::{MAX_STATE, ModelFamily, ModelVisitor, SliderDynamics};
use ngpc_scenario::Scenario;
use ngpc_sim::control::{ControllerKind, ControllerSpec, build_controller};
use ngpc_sim::metrics::Metrics;
use ngpc_sim::plant::{ModelPlant, PlantKind};
use ngpc_sim::sensor::Sensor;
use ngpc_sim::signals::{RowSink, Trace};
use ngpc_sim::{LoopMode, LoopOptions, RunError, run_loop};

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

impl RunResult {
    /// What the outputs need to know of this run, number `index` of its job.
    pub fn desc(&self, index: usize) -> ngpc_output::RunDesc {
        ngpc_output::RunDesc {
            index,
            plant: self.plant,
            label: self.label.clone(),
            info: self.trace.info,
        }
    }

    /// The summary row.
    pub fn summary(&self, sc: &Scenario) -> Summary {
        let n = &sc.naming;
        Summary {
            scenario: sc.name.clone(),
            plant: self.plant,
            controller: self.label.clone(),
            kind: self.kind.name().to_owned(),
            model: sc.nominal.kind().to_owned(),
            output: n.output_name().to_owned(),
            output_unit: n.output_unit().to_owned(),
            input_unit: n.input_unit().to_owned(),
            disturbance_unit: n.disturbance_unit().to_owned(),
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
            injection: None,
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
    // A step too coarse for the plant's stiffness (`ngpc run` refuses it before anything
    // runs; a sweep's variant fails its rows with it).
    sc.check_step(plant)
        .map_err(|e| RunError::Setup(e.to_string()))?;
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
        PlantKind::Model => run_model_loop(sc, sc.initial_state(), ctrl, &sc.reference, lo)?,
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

/// Runs `ctrl` on the model plant of `sc` — the family's, a formula model's slider plant or,
/// for formulas alone, the formula plant — from the state `initial` (in the model's layout),
/// following `reference`.
pub(crate) fn run_model_loop(
    sc: &Scenario,
    initial: [f64; MAX_STATE],
    ctrl: Box<dyn ngpc_sim::control::Controller>,
    reference: &ngpc_core::reference::Reference,
    lo: LoopOptions<'_>,
) -> Result<Trace, RunError> {
    struct OnModel<'s, 'a> {
        sc: &'s Scenario,
        initial: [f64; MAX_STATE],
        ctrl: Box<dyn ngpc_sim::control::Controller>,
        reference: &'s ngpc_core::reference::Reference,
        lo: LoopOptions<'a>,
    }
    impl OnModel<'_, '_> {
        fn slider_plant<M: SliderDynamics>(&self, model: M) -> ModelPlant<M> {
            let mut cfg = self.sc.model_plant_config(model);
            cfg.initial_state = self.initial;
            ModelPlant::new(cfg)
        }
    }
    impl ModelVisitor for OnModel<'_, '_> {
        type Output = Result<Trace, RunError>;
        fn visit<M: ModelFamily>(self, model: M) -> Self::Output {
            let mut p = self.slider_plant(model);
            run_loop(&mut p, self.ctrl, self.reference, self.lo)
        }
        fn visit_formula(
            self,
            model: std::sync::Arc<ngpc_core::formula::FormulaModel>,
        ) -> Self::Output {
            let sc = self.sc;
            // A slider reading runs on the slider's model plant (its friction, joint and
            // gravity as the families'); formulas alone on the formula plant.
            if model.has_slider() {
                let mut p = self.slider_plant((*model).clone());
                return run_loop(&mut p, self.ctrl, self.reference, self.lo);
            }
            let mut p = ngpc_sim::plant::FormulaPlant::new(ngpc_sim::plant::FormulaPlantConfig {
                model,
                nominal: sc.nominal.clone(),
                step_s: sc.step_s,
                load: sc.load.clone(),
                effort_limit: sc.slider.effort_limit_n,
                initial_state: self.initial.to_vec(),
            });
            run_loop(&mut p, self.ctrl, self.reference, self.lo)
        }
    }
    sc.true_model.visit(OnModel {
        sc,
        initial,
        ctrl,
        reference,
        lo,
    })
}

/// Runs one controller each of several scenario variants on the engine, as sliders of one
/// batch world ([`ngpc_sim::plant::EngineBatch`]): each result is bit for bit the result of the
/// same run alone. The variants must share the physics step, the solver and the control
/// period (their durations may differ).
pub fn run_engine_batch(
    items: Vec<(&Scenario, &ControllerSpec, RunOptions<'_>)>,
) -> Result<Vec<Result<RunResult, RunError>>, RunError> {
    for (sc, _, _) in &items {
        sc.check_step(PlantKind::Engine)
            .map_err(|e| RunError::Setup(e.to_string()))?;
    }
    let mut batch = ngpc_sim::plant::EngineBatch::try_new(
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
        runs.push(ngpc_sim::BatchRun {
            controller: ctrl,
            reference: &sc.reference,
            opts: opts
                .loop_options(sc, LoopMode::Sampled, sensor.as_mut())
                .label(&spec.label),
        });
    }
    let start = Instant::now();
    let traces = ngpc_sim::run_batch(&mut batch, runs);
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
    ngpc_sim::progress::plan(duration_s * jobs.len() as f64);
    on_pool(threads, || {
        jobs.par_iter()
            .map(|(plant, spec)| {
                let opts = RunOptions {
                    keep_trace: false,
                    ..RunOptions::new(duration_s)
                };
                run(sc, *plant, spec, opts)
            })
            .collect()
    })
}

/// Runs `f` on a pool of `threads` threads (0: one per core), or on the calling thread where
/// no pool can be built (the results do not depend on where it runs).
pub fn on_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(f),
        Err(_) => f(),
    }
}
