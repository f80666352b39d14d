//! The summary of a job: one row per run asked for (how it ended, its metrics), and the
//! output that writes the rows as a JSON array (`--summary FILE.json`).

use std::path::{Path, PathBuf};

use super::atomic::Target;
use super::{Output, OutputError, RunDesc, RunSink};
use ngpc_scenario::Scenario;
use ngpc_sim::metrics::Metrics;
use ngpc_sim::plant::PlantKind;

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
    /// The model family (`duffing`, `duffing-lag`, `damper`, `formula`).
    pub model: String,
    /// The output the metrics are of (`position` or `velocity`; a formula model's first
    /// state's name).
    pub output: String,
    /// Its unit (`m` or `m/s`; a formula model's `units` for it, empty without one).
    pub output_unit: String,
    /// The unit of u, `max_abs_u` and the terms (`u`; a formula model's `units.u`).
    pub input_unit: String,
    /// The unit of the disturbance estimate and the true lumped disturbance (`N`; a formula
    /// model's d, empty where it is not known).
    pub disturbance_unit: String,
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
    /// The true lumped disturbance at the end against the nominal model, in N (a formula
    /// model's: in `disturbance_unit`).
    pub final_true_disturbance_n: Option<f64>,
    /// Wall-clock time of the run in s.
    pub wall_time_s: f64,
    /// The scenario's warnings (skipped URDF elements, assumptions, plant/model mismatches).
    pub warnings: Vec<String>,
}

impl Summary {
    /// The summary's numeric fields a baseline holds and a sweep's CSV has as its metric
    /// columns, in column order (named as in the JSON object).
    pub const METRICS: &'static [&'static str] = &[
        "steps",
        "sim_time_s",
        "final_output",
        "final_error",
        "steady_state_error",
        "peak_output",
        "overshoot_pct",
        "settling_time_s",
        "iae",
        "ise",
        "max_abs_u",
        "final_disturbance_estimate_n",
        "final_true_disturbance_n",
        "saturated_fraction",
        "saturated_time_s",
    ];

    /// A run whose effort was cut by the actuator's limit for more than this fraction of its
    /// control ticks (0.5: most of its duration) gets [`Summary::saturation_warning`]: its
    /// metrics describe the actuator's limit more than the controller's design.
    pub const MOSTLY_SATURATED: f64 = 0.5;

    /// The warning for a run saturated for most of its duration, if this one was.
    pub fn saturation_warning(&self) -> Option<String> {
        let m = self.metrics.as_ref()?;
        (m.saturated_fraction > Self::MOSTLY_SATURATED).then(|| {
            format!(
                "{} on {}: the effort limit cut u for {:.0} % of the run ({} s of {} s): its \
                 metrics describe the actuator's limit more than the controller; raise \
                 [plant] effort_limit_n or slow the design (a longer horizon_s)",
                self.controller,
                self.plant.name(),
                100.0 * m.saturated_fraction,
                ngpc_sim::input::Num((m.saturated_time_s * 1e3).round() / 1e3),
                ngpc_sim::input::Num(self.sim_time_s)
            )
        })
    }
}

/// The summary as a JSON array, one object per run asked for (failed and skipped ones
/// included), written when the job finishes.
pub struct SummaryJson {
    path: PathBuf,
    target: Option<Target>,
    rows: Vec<Summary>,
}

impl SummaryJson {
    /// The summary to `path` (`--summary`).
    pub fn new(path: &Path) -> Self {
        Self {
            path: path.to_owned(),
            target: None,
            rows: Vec::new(),
        }
    }
}

impl Output for SummaryJson {
    fn file(&self) -> Option<(&str, &Path)> {
        Some(("--summary", &self.path))
    }
    fn plan(&mut self, _: &Scenario, _: &[RunDesc]) -> Result<(), OutputError> {
        self.target = Some(Target::plan(&self.path)?);
        Ok(())
    }
    fn collect(&mut self, _: &RunDesc, row: &Summary, _: Option<Box<dyn RunSink>>) {
        self.rows.push(row.clone());
    }
    fn finish(&mut self) -> Result<(), OutputError> {
        let json = serde_json::to_string_pretty(&self.rows).expect("summaries serialise") + "\n";
        self.target
            .as_ref()
            .expect("planned")
            .write_all(json.as_bytes())
    }
    fn into_target(self: Box<Self>) -> Option<Target> {
        self.target
    }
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
