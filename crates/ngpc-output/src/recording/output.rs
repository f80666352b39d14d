//! The recording as a job's output (`--save FILE.rrd`, `--connect`, or the default
//! `recordings/<scenario>.rrd`): streamed while the runs run, its layout sent when they end.

use std::path::Path;

use super::file::{Connection, Sink};
use super::stream::Streamer;
use crate::atomic::Target;
use crate::{Output, OutputError, RunDesc, RunSink, Status, Summary};
use ngpc_scenario::Scenario;

/// Where a job puts the viewer that answered `--connect`, for its recording to stream to.
pub type ViewerSlot = std::sync::Arc<std::sync::Mutex<Option<Connection>>>;

/// A job's recording: to a file (written under a temporary name, renamed when the job
/// commits) or to a viewer.
pub struct RecordingOutput {
    sink: Sink,
    /// How the user named the file (`--save`, or `the recording` for the default).
    what: &'static str,
    target: Option<Target>,
    scenario: Option<Scenario>,
    /// The viewer that answered, for `--connect`: put in the slot by the job once it has
    /// waited for it ([`super::connect`]), taken when the recorder starts.
    viewer: ViewerSlot,
    streamer: Option<Streamer>,
    /// The runs that ran (or began), in order: the blueprint's.
    ran: Vec<RunDesc>,
}

impl RecordingOutput {
    /// The recording to `sink`, its file named `what` in errors.
    pub fn new(sink: Sink, what: &'static str) -> Self {
        Self {
            sink,
            what,
            target: None,
            scenario: None,
            viewer: ViewerSlot::default(),
            streamer: None,
            ran: Vec::new(),
        }
    }

    /// Streams to the viewer the job puts in `slot` before the first run.
    pub fn with_viewer(mut self, slot: ViewerSlot) -> Self {
        self.viewer = slot;
        self
    }

    /// The recorder, started with the first run (so that nothing is sent to a viewer before
    /// every output is planned).
    fn streamer(&mut self) -> Result<&Streamer, OutputError> {
        if self.streamer.is_none() {
            let sink = match (&self.sink, &self.target) {
                (Sink::File(_), Some(t)) => Sink::File(t.write_path().to_owned()),
                (other, _) => other.clone(),
            };
            let sc = self.scenario.as_ref().expect("planned");
            let viewer = self.viewer.lock().unwrap_or_else(|p| p.into_inner()).take();
            let s = Streamer::start_with(sc, &sink, viewer)
                .map_err(|e| OutputError::Write(format!("{e:#}")))?;
            self.streamer = Some(s);
        }
        Ok(self.streamer.as_ref().expect("just started"))
    }
}

impl Output for RecordingOutput {
    fn file(&self) -> Option<(&str, &Path)> {
        match &self.sink {
            Sink::File(p) => Some((self.what, p)),
            Sink::Connect(_) => None,
        }
    }

    fn plan(&mut self, sc: &Scenario, _: &[RunDesc]) -> Result<(), OutputError> {
        if let Sink::File(p) = &self.sink {
            self.target = Some(Target::plan(p)?);
        }
        self.scenario = Some(sc.clone());
        Ok(())
    }

    fn sink(&mut self, run: &RunDesc) -> Result<Option<Box<dyn RunSink>>, OutputError> {
        let s = self.streamer()?.run_sink(&run.label, run.index);
        Ok(Some(Box::new(s)))
    }

    fn collect(&mut self, run: &RunDesc, row: &Summary, _sink: Option<Box<dyn RunSink>>) {
        // The sink is dropped here: the recorder ends when the last one is gone.
        if row.status != Status::Skipped {
            self.ran.push(run.clone());
        }
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        self.streamer()?;
        let streamer = self.streamer.take().expect("started");
        streamer
            .finish(&self.ran)
            .map_err(|e| OutputError::Write(format!("{e:#}")))
    }

    fn into_target(self: Box<Self>) -> Option<Target> {
        self.target
    }
}
