//! Recording while the runs run: batches of rows go to a recorder thread, which converts and
//! sends them while the loop goes on.

use std::sync::{Arc, Mutex};

use super::blueprint::send_blueprint;
use super::file::{Connection, Recording, Sink, open};
use super::legend::Extents;
use super::scene::{Rows, log_rows, log_scene};
use crate::{BATCH_ROWS, RunDesc};
use ngpc_scenario::Scenario;
use ngpc_sim::signals::{RowSink, RunInfo, Signal, Trace};

/// Records runs while they run: batches of rows are handed to a recording thread, which
/// converts and sends them (and rerun's writer thread compresses them) while the loop goes
/// on, so on two cores the recording costs the loop little more than a copy of its rows.
pub struct Streamer {
    /// What the runs' signals are called (the blueprint's plots name them).
    naming: ngpc_sim::naming::Naming,
    /// Whether the scenario has a 3D scene (a carriage on a rail).
    scene: bool,
    tx: Option<std::sync::mpsc::SyncSender<Msg>>,
    handle: Option<std::thread::JoinHandle<anyhow::Result<(Recording, Extents)>>>,
    pool: ColumnPool,
}

/// Column buffers the recorder hands back once logged, so that the loop reuses them instead
/// of allocating (and faulting in) fresh ones for every batch.
type ColumnPool = Arc<Mutex<Vec<Vec<Vec<f64>>>>>;

/// What the recording thread is handed: rows of a run, or something else to log in order
/// with them.
enum Msg {
    Rows(Batch),
    Other(LogFn),
}

/// Something to log on the recording thread, given the recording's stream.
pub type LogFn = Box<dyn FnOnce(&rerun::RecordingStream) -> anyhow::Result<()> + Send>;

/// What logs a markdown document at `path`, once (static), for a recording's side panels.
pub fn markdown(path: String, text: String) -> LogFn {
    Box::new(move |rec| {
        rec.log_static(path.as_str(), &rerun::TextDocument::from_markdown(text))?;
        Ok(())
    })
}

/// What logs one series at `path` beside a run's signals: its name, colour and a 1 px line
/// (static), then `values` at `times_s` on the recording's timeline, as one column.
pub fn series(
    path: String,
    name: String,
    rgb: [u8; 3],
    times_s: Vec<f64>,
    values: Vec<f64>,
) -> LogFn {
    Box::new(move |rec| {
        let [r, g, b] = rgb;
        rec.log_static(
            path.as_str(),
            &super::series_style()
                .with_names([name])
                .with_colors([rerun::Color::from_rgb(r, g, b)])
                .with_widths([1.0]),
        )?;
        let times = rerun::TimeColumn::new_duration_secs(super::TIMELINE, times_s);
        let values = rerun::Scalars::new(values);
        rec.send_columns(path.as_str(), [times], values.columns_of_unit_batches()?)?;
        Ok(())
    })
}

/// An owned batch of rows for the recording thread.
struct Batch {
    label: String,
    index: usize,
    info: RunInfo,
    period_s: f64,
    first_tick: usize,
    cols: Vec<Vec<f64>>,
}

impl Streamer {
    /// Opens the sink and logs the static scene.
    pub fn start(sc: &Scenario, sink: &Sink) -> anyhow::Result<Self> {
        Self::start_with(sc, sink, None)
    }

    /// [`Streamer::start`] on a viewer that has answered ([`super::connect`]).
    pub fn start_with(
        sc: &Scenario,
        sink: &Sink,
        viewer: Option<Connection>,
    ) -> anyhow::Result<Self> {
        let recording = open(sc, sink, viewer)?;
        log_scene(&recording.rec, sc)?;
        // A few batches in flight: enough to keep both threads busy, little memory.
        let (tx, rx) = std::sync::mpsc::sync_channel::<Msg>(4);
        let pool: ColumnPool = Arc::new(Mutex::new(Vec::new()));
        let back = pool.clone();
        let sc2 = sc.clone();
        let handle = std::thread::Builder::new()
            .name("ngpc-recorder".into())
            .spawn(move || {
                let mut extents = Extents::default();
                for m in rx {
                    let b = match m {
                        Msg::Rows(b) => b,
                        Msg::Other(f) => {
                            f(&recording.rec)?;
                            continue;
                        }
                    };
                    let rows = Rows {
                        label: &b.label,
                        index: b.index,
                        info: b.info,
                        period_s: b.period_s,
                        first_tick: b.first_tick,
                        first: b.first_tick == 0,
                        cols: b.cols.iter().map(Vec::as_slice).collect(),
                    };
                    extents.add(&rows, &sc2.naming);
                    log_rows(&recording.rec, &sc2, &rows)?;
                    drop(rows);
                    let mut free = back.lock().unwrap_or_else(|p| p.into_inner());
                    if free.len() < 8 {
                        free.push(b.cols);
                    }
                }
                Ok((recording, extents))
            })?;
        Ok(Self {
            naming: sc.naming.clone(),
            scene: sc.has_carriage(),
            tx: Some(tx),
            handle: Some(handle),
            pool,
        })
    }

    /// A row sink for run number `index`.
    pub fn run_sink(&self, label: &str, index: usize) -> StreamSink {
        StreamSink {
            tx: self.tx.clone().expect("streamer is open"),
            label: label.to_owned(),
            index,
            pool: self.pool.clone(),
        }
    }

    /// Logs what `f` logs on the recording thread, after every row sent before it (series
    /// that are not signals of a run: a measurement's injection, its results).
    pub fn log_with(&self, f: LogFn) {
        // A closed channel means the recorder failed; `finish` reports why.
        let _ = self
            .tx
            .as_ref()
            .expect("streamer is open")
            .send(Msg::Other(f));
    }

    /// Sends the blueprint for `runs`, waits for the recording thread and the sink. Drop every
    /// [`StreamSink`] first: the thread ends when the last one is gone.
    pub fn finish(mut self, runs: &[RunDesc]) -> anyhow::Result<()> {
        drop(self.tx.take());
        let (recording, extents) = self
            .handle
            .take()
            .expect("joined once")
            .join()
            .map_err(|_| anyhow::anyhow!("the recording thread panicked"))??;
        send_blueprint(&recording.rec, runs, &extents, &self.naming, self.scene)?;
        recording.close()
    }
}

/// The [`RowSink`] of one run, feeding a [`Streamer`].
pub struct StreamSink {
    tx: std::sync::mpsc::SyncSender<Msg>,
    label: String,
    index: usize,
    pool: ColumnPool,
}

impl RowSink for StreamSink {
    fn batch_rows(&self) -> usize {
        BATCH_ROWS
    }
    fn rows(&mut self, trace: &Trace, range: std::ops::Range<usize>) {
        let reused = self.pool.lock().unwrap_or_else(|p| p.into_inner()).pop();
        let mut cols = reused.unwrap_or_else(|| vec![Vec::new(); Signal::ALL.len()]);
        for (c, s) in cols.iter_mut().zip(Signal::ALL) {
            c.clear();
            if trace.has(*s) {
                c.extend_from_slice(&trace.col(*s)[range.clone()]);
            }
        }
        // A closed channel means the recorder failed; `finish` reports why.
        let _ = self.tx.send(Msg::Rows(Batch {
            label: self.label.clone(),
            index: self.index,
            info: trace.info,
            period_s: trace.period_s,
            first_tick: trace.first_tick() + range.start,
            cols,
        }));
    }
}
