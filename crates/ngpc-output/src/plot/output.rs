//! The run picture as a job's output (`--plot FILE.png|svg`): each run's curves gathered
//! while it runs, drawn when the job finishes.

use std::path::{Path, PathBuf};

use super::{CurveSink, Format, RunFigure, run_picture};
use crate::atomic::Target;
use crate::{Output, OutputError, RunDesc, RunSink, Status, Summary, sink_as};
use ngpc_scenario::Scenario;
use ngpc_sim::signals::Signal;

/// The runs drawn as the paper's Figures 5/6, every run that finished (or was interrupted).
pub struct RunPlot {
    path: PathBuf,
    format: Format,
    target: Option<Target>,
    figure: RunFigure,
}

impl RunPlot {
    /// The picture to `path`, its format from the extension (refused before anything runs).
    pub fn new(path: &Path) -> Result<Self, OutputError> {
        Ok(Self {
            path: path.to_owned(),
            format: Format::of(path)?,
            target: None,
            figure: RunFigure::default(),
        })
    }
}

impl Output for RunPlot {
    fn file(&self) -> Option<(&str, &Path)> {
        Some(("--plot", &self.path))
    }

    fn plan(&mut self, sc: &Scenario, _: &[RunDesc]) -> Result<(), OutputError> {
        self.target = Some(Target::plan(&self.path)?);
        let n = &sc.naming;
        self.figure = RunFigure {
            title: sc.name.clone(),
            // A family's output is `position` or `velocity`, a formula model's its state's name.
            y_name: n.output_name().to_owned(),
            y_unit: n.unit(Signal::Reference).into_owned(),
            b_unit: n.unit(Signal::TrueLumpedDisturbance).into_owned(),
            u_unit: n.unit(Signal::UApplied).into_owned(),
            runs: Vec::new(),
        };
        Ok(())
    }

    fn sink(&mut self, run: &RunDesc) -> Result<Option<Box<dyn RunSink>>, OutputError> {
        Ok(Some(Box::new(CurveSink::new(run.plant.name(), &run.label))))
    }

    fn collect(&mut self, _: &RunDesc, row: &Summary, sink: Option<Box<dyn RunSink>>) {
        if matches!(row.status, Status::Ok | Status::Interrupted)
            && let Some(c) = sink_as::<CurveSink>(sink)
        {
            self.figure.runs.push(c.curves);
        }
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        if self.figure.runs.is_empty() {
            return Err(OutputError::Write(format!(
                "{}: no run finished; nothing to plot",
                self.path.display()
            )));
        }
        let bytes = run_picture(&self.figure, self.format)?;
        self.target.as_ref().expect("planned").write_all(&bytes)
    }

    fn into_target(self: Box<Self>) -> Option<Target> {
        self.target
    }
}
