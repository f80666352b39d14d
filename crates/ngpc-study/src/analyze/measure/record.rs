//! A measurement's runs recorded for the Rerun viewer: each run recorded as `ngpc run` records
//! one (every signal it has, the 3D scene, the blueprint's plots) under
//! `/<plant>/<controller>/point-<k>/` — the point's index in the list measured — beside it the
//! injection (`/<plant>/<controller>/point-<k>/injection`, u), and the results of every point
//! as a text document (`/<plant>/<controller>/measured`). u_controller is the run's
//! `control/commanded`, u_plant its `control/applied`. The file is written under a temporary
//! name beside its target and renamed into place when complete (`crates/ngpc-output/src/atomic.rs`).

use std::path::Path;

use super::{MeasureError, MeasureOptions, Measured, OperatingPoint, Planned, Point};
use ngpc_output::OutputError;
use ngpc_output::atomic::Target;
use ngpc_output::recording::{self, RunDesc, Sink, StreamSink, Streamer};
use ngpc_scenario::Scenario;
use ngpc_sim::control::ControllerSpec;
use ngpc_sim::input::Sig;
use ngpc_sim::plant::PlantKind;

/// Which points' runs a recording gets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Record {
    /// Every point's (about 0.2 MB per simulated second of each run).
    #[default]
    All,
    /// The point at this index of the list measured.
    Point(usize),
}

/// A recording of measurements: [`Recorder::create`], one [`Recorder::measure`] per
/// (controller, plant), then [`Recorder::finish`]. Dropped unfinished, it leaves no file.
pub struct Recorder {
    target: Target,
    streamer: Option<Streamer>,
    which: Record,
    runs: Vec<RunDesc>,
}

fn from_failure(f: OutputError) -> MeasureError {
    match f {
        OutputError::Refused(s) => MeasureError::BadInput(s),
        OutputError::Write(s) => MeasureError::Output(s),
    }
}

impl Recorder {
    /// A recording of measurements of `sc` to `path` (named `--save` in errors), of the runs
    /// `which` picks: refused on the scenario or its URDF, or on a folder.
    pub fn create(sc: &Scenario, path: &Path, which: Record) -> Result<Self, MeasureError> {
        let mut inputs: Vec<(&str, &Path)> = vec![("the URDF", &sc.slider.source)];
        if sc.source.exists() {
            inputs.push(("the scenario", &sc.source));
        }
        ngpc_output::atomic::check_distinct(&[("--save", path)], &inputs).map_err(from_failure)?;
        let target = Target::plan(path).map_err(from_failure)?;
        let streamer = Streamer::start(sc, &Sink::File(target.write_path().to_owned()))
            .map_err(|e| MeasureError::Output(format!("{e:#}")))?;
        Ok(Self {
            target,
            streamer: Some(streamer),
            which,
            runs: Vec::new(),
        })
    }

    /// [`super::measure`], its runs recorded (those [`Record`] picks). `sc` is the scenario the
    /// recorder was created for.
    pub fn measure(
        &mut self,
        sc: &Scenario,
        controller: &ControllerSpec,
        plant: PlantKind,
        op: &OperatingPoint,
        points: &[Point],
        opts: &MeasureOptions<'_>,
    ) -> Result<Vec<Measured>, MeasureError> {
        let m = super::measure_with(sc, controller, plant, op, points, opts, Some(self))?;
        let table = results_table(&m);
        let path = format!("{}/{}/measured", plant.name(), controller.label);
        self.streamer().log_with(recording::markdown(path, table));
        Ok(m)
    }

    fn streamer(&self) -> &Streamer {
        self.streamer.as_ref().expect("open until finished")
    }

    /// The row sinks of a measurement's runs, one slot per point (empty for a point not
    /// recorded); each recorded point's injection is logged with it.
    pub(super) fn sinks(
        &mut self,
        sc: &Scenario,
        spec: &ControllerSpec,
        plant: PlantKind,
        plans: &[Planned],
    ) -> Result<Vec<Option<StreamSink>>, MeasureError> {
        let which = self.which;
        if let Record::Point(k) = which
            && k >= plans.len()
        {
            return Err(MeasureError::BadInput(format!(
                "--save: point {k} to record, of {} points (0..{})",
                plans.len(),
                plans.len()
            )));
        }
        let period_s = sc.period_s();
        let mut out = Vec::with_capacity(plans.len());
        for (k, p) in plans.iter().enumerate() {
            if which != Record::All && which != Record::Point(k) {
                out.push(None);
                continue;
            }
            let label = format!("{}/point-{k}", spec.label);
            let index = self.runs.len();
            self.runs.push(RunDesc {
                index,
                plant,
                label: label.clone(),
                info: sc.run_info(plant, spec),
            });
            let streamer = self.streamer();
            streamer.log_with(injection_series(plant, &label, index, p, period_s));
            out.push(Some(streamer.run_sink(&label, index)));
        }
        Ok(out)
    }

    /// Sends the layout, completes the file and renames it into place.
    pub fn finish(self) -> Result<(), MeasureError> {
        self.finish_uncommitted()?.commit().map_err(from_failure)
    }

    /// Sends the layout and completes the file under its temporary name: the target, for the
    /// caller to commit with its other outputs, all or none
    /// ([`ngpc_output::atomic::commit_all`]).
    pub fn finish_uncommitted(mut self) -> Result<Target, MeasureError> {
        let streamer = self.streamer.take().expect("finished once");
        streamer
            .finish(&self.runs)
            .map_err(|e| MeasureError::Output(format!("{e:#}")))?;
        Ok(self.target)
    }
}

/// The injection of a point's run at each of its ticks, as a series beside the run's signals.
fn injection_series(
    plant: PlantKind,
    label: &str,
    index: usize,
    p: &Planned,
    period_s: f64,
) -> ngpc_output::recording::LogFn {
    let path = format!("{}/{label}/injection", plant.name());
    let name = format!("{}/{label}: injection [u]", plant.name());
    let inj = p.injection();
    let times_s: Vec<f64> = (0..p.ticks()).map(|k| k as f64 * period_s).collect();
    let values = times_s.iter().map(|&t| inj.at(t)).collect();
    let colour = ngpc_output::style::run_colour(index);
    recording::series(path, name, colour, times_s, values)
}

/// The results as a markdown table.
fn results_table(m: &[Measured]) -> String {
    let mut s = String::from(
        "| point | ω [rad/s] | A [u] | gain [dB] | phase [°] | distortion | settle [s] | window |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for (k, r) in m.iter().enumerate() {
        s.push_str(&format!(
            "| {k} | {} | {} | {} | {} | {} | {} | {} periods, {} ticks |\n",
            Sig::new(r.omega_rad_s),
            Sig::new(r.amplitude),
            Sig::new(r.gain_db),
            Sig::new(r.phase_deg),
            Sig::new(r.distortion),
            Sig::new(r.settle_s),
            r.window_periods,
            r.window_ticks
        ));
    }
    s
}
