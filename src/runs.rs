//! Running a scenario: one closed-loop run per (plant, controller) pair, with its metrics and
//! the summary row other tools read.

use std::time::Instant;

use crate::metrics::Metrics;
use crate::plant::PlantKind;
use crate::scenario::{ControllerSpec, Scenario, build_controller};
use crate::sim::{
    LoopConfig, LoopMode, MeasurementNoise, RowSink, RunError, Signal, Trace, run_continuous,
    run_sampled_streamed,
};

/// One finished run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The plant.
    pub plant: PlantKind,
    /// The controller's label.
    pub label: String,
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
    /// Physics steps taken.
    pub steps: u64,
    /// Simulated time in s.
    pub sim_time_s: f64,
    /// The metrics (`final_position_m`, `steady_state_error_m`, …; flattened into the object).
    #[serde(flatten)]
    pub metrics: Metrics,
    /// The engine's true lumped disturbance at the end, in N (null on the model plant).
    pub final_true_disturbance_n: Option<f64>,
    /// Wall-clock time of the run in s.
    pub wall_time_s: f64,
}

impl RunResult {
    /// The summary row.
    pub fn summary(&self, scenario: &str, kind: &str) -> Summary {
        Summary {
            scenario: scenario.to_owned(),
            plant: self.plant,
            controller: self.label.clone(),
            kind: kind.to_owned(),
            steps: self.trace.steps,
            sim_time_s: self.trace.end_time_s,
            metrics: self.metrics.clone(),
            final_true_disturbance_n: match self.plant {
                PlantKind::Engine => Some(self.trace.final_truth.lumped_disturbance_n),
                PlantKind::Model => None,
            },
            wall_time_s: self.wall_time_s,
        }
    }
}

/// Runs one controller of the scenario on one plant.
pub fn run_one(
    sc: &Scenario,
    plant: PlantKind,
    spec: &ControllerSpec,
    duration_s: f64,
) -> Result<RunResult, RunError> {
    run_one_with(sc, plant, spec, duration_s, true)
}

/// Runs one controller on one plant; `keep_trace = false` keeps only the metrics (no per-tick
/// storage: what a sweep or a benchmark wants).
pub fn run_one_with(
    sc: &Scenario,
    plant: PlantKind,
    spec: &ControllerSpec,
    duration_s: f64,
    keep_trace: bool,
) -> Result<RunResult, RunError> {
    run_one_streamed(sc, plant, spec, duration_s, keep_trace, None)
}

/// Runs one controller on one plant, handing the rows to `sink` (a recorder) while it runs.
pub fn run_one_streamed(
    sc: &Scenario,
    plant: PlantKind,
    spec: &ControllerSpec,
    duration_s: f64,
    keep_trace: bool,
    mut sink: Option<&mut dyn RowSink>,
) -> Result<RunResult, RunError> {
    let keep_trace = keep_trace || sink.is_some();
    let ctrl = build_controller(spec, &sc.nominal).map_err(|e| RunError::Timing(e.to_string()))?;
    let cfg = LoopConfig {
        period_steps: sc.period_steps,
        duration_s,
        mode: sc.model_loop,
        keep_trace,
    };
    let start = Instant::now();
    let mut trace = match (plant, sc.model_loop) {
        (PlantKind::Model, LoopMode::Continuous) => {
            let mut p = sc.model_plant();
            let tr = run_continuous(&mut p, ctrl.as_ref(), &sc.reference, &cfg)?;
            if let Some(s) = sink.as_deref_mut() {
                s.rows(&tr, 0..tr.len());
            }
            tr
        }
        _ => {
            let mut noise =
                MeasurementNoise::new(sc.seed, sc.noise.position_std_m, sc.noise.velocity_std_m_s);
            let noise = if sc.noise != Default::default() {
                noise.as_mut()
            } else {
                None
            };
            match plant {
                PlantKind::Engine => run_sampled_streamed(
                    &mut sc.engine_plant(),
                    ctrl,
                    &sc.reference,
                    &cfg,
                    noise,
                    sink,
                )?,
                PlantKind::Model => run_sampled_streamed(
                    &mut sc.model_plant(),
                    ctrl,
                    &sc.reference,
                    &cfg,
                    noise,
                    sink,
                )?,
            }
        }
    };
    let wall_time_s = start.elapsed().as_secs_f64();
    trace.controller = spec.label.clone();
    let metrics = trace.metrics().clone();
    Ok(RunResult {
        plant,
        label: spec.label.clone(),
        trace,
        metrics,
        wall_time_s,
    })
}

/// Writes the runs as CSV: one row per control tick, `plant,controller` then every signal;
/// the header names the units.
pub fn write_csv(runs: &[RunResult], out: &mut dyn std::io::Write) -> std::io::Result<()> {
    let mut header = String::from("plant,controller");
    for s in Signal::ALL {
        header.push_str(&format!(",{}[{}]", s.name(), s.unit()));
    }
    writeln!(out, "{header}")?;
    let mut line = String::new();
    for r in runs {
        let cols: Vec<&[f64]> = Signal::ALL.iter().map(|s| r.trace.col(*s)).collect();
        for k in 0..r.trace.len() {
            line.clear();
            line.push_str(r.plant.name());
            line.push(',');
            line.push_str(&r.label);
            for c in &cols {
                line.push(',');
                let v = c[k];
                if v.is_finite() {
                    line.push_str(&v.to_string());
                } else {
                    line.push_str("nan");
                }
            }
            writeln!(out, "{line}")?;
        }
    }
    Ok(())
}
