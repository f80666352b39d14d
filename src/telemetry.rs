//! Rerun recordings of runs: every signal a run has (the table in [`crate::signals`]) as a
//! time series on the `sim_time` timeline, a 3D view of the rail, the carriage and the spring,
//! and a blueprint that opens on the 3D view beside linked plots. Samples are sent in columns,
//! never one `log` per sample: while the runs run, [`Streamer`] hands batches of rows to a
//! recorder thread, so recording never feeds back into the loop and costs it little more than
//! a copy of its rows.

use std::path::Path;
use std::sync::{Arc, Mutex};

use rerun::blueprint::{
    Blueprint, BlueprintActivation, Horizontal, Spatial3DView, TimeSeriesView, Vertical,
};
use rerun::external::re_log_encoding::{CrateVersion, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::model::{SliderDynamics, SliderOutput};
use crate::plant::PlantKind;
use crate::runs::RunResult;
use crate::scenario::Scenario;
use crate::signals::{RunInfo, Shade, Signal, Trace};

/// The application id of every recording.
pub const APP_ID: &str = "ngpc_testbed";

/// The timeline all samples live on.
pub const TIMELINE: &str = "sim_time";

/// What the recording's layout needs to know of a run (finished or not).
#[derive(Clone, Debug, PartialEq)]
pub struct RunDesc {
    /// The plant.
    pub plant: PlantKind,
    /// The controller's label.
    pub label: String,
    /// Which signals it has.
    pub info: RunInfo,
}

impl From<&RunResult> for RunDesc {
    fn from(r: &RunResult) -> Self {
        Self {
            plant: r.plant,
            label: r.label.clone(),
            info: r.trace.info,
        }
    }
}

/// The entity path of a signal of a run (`None` for the time, which is the timeline).
pub fn entity_path(run: &RunDesc, s: Signal) -> Option<String> {
    s.entity()
        .map(|suf| format!("{}/{}/{}", run.plant.name(), run.label, suf))
}

/// A stable recording id: the scenario's name and an FNV-1a hash of its file and seed, so
/// reruns of one scenario are recognised as the same recording.
pub fn recording_id(sc: &Scenario) -> String {
    let mut bytes = sc.text_hash.to_le_bytes().to_vec();
    bytes.extend_from_slice(&sc.seed.to_le_bytes());
    format!("{}-{:016x}", sc.name, crate::scenario::fnv1a(&bytes))
}

/// Where a recording goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Sink {
    /// An `.rrd` file.
    File(std::path::PathBuf),
    /// A running viewer's gRPC endpoint (`None`: rerun's default URL).
    Connect(Option<String>),
    /// Kept in memory (tests).
    Memory,
}

/// An open recording: the stream, and what must be closed to complete it.
pub struct Recording {
    /// The stream to log to.
    pub rec: RecordingStream,
    /// The in-memory store ([`Sink::Memory`]).
    pub memory: Option<rerun::sink::MemorySinkStorage>,
    file: Option<Arc<RrdFile>>,
}

impl Recording {
    /// Flushes the stream and, for a file, writes its footer and syncs it: an error here (a
    /// full disk at the last write, say) names the file and the OS error, and the file is not
    /// complete.
    pub fn close(self) -> anyhow::Result<()> {
        let flushed = self.rec.flush_blocking();
        if let Some(f) = &self.file {
            f.finish()?;
        }
        flushed?;
        Ok(())
    }
}

/// Opens a recording stream for a scenario.
pub fn open(sc: &Scenario, sink: &Sink) -> anyhow::Result<Recording> {
    // Enabled whatever the RERUN environment variable says: a recording asked for is written.
    let b = RecordingStreamBuilder::new(APP_ID)
        .recording_id(recording_id(sc))
        .enabled(true);
    let (rec, memory, file) = match sink {
        Sink::File(p) => {
            // rerun's own file sink logs write errors and carries on; this one keeps the first
            // and reports it when the recording is closed.
            let file = RrdFile::create(p)?;
            let rec = b.buffered()?;
            rec.set_sink(Box::new(RrdSink(file.clone())));
            (rec, None, Some(file))
        }
        Sink::Connect(None) => (b.connect_grpc()?, None, None),
        Sink::Connect(Some(url)) => (b.connect_grpc_opts(url.clone())?, None, None),
        Sink::Memory => {
            let (rec, storage) = b.memory()?;
            (rec, Some(storage), None)
        }
    };
    rec.set_log_time_enabled(false);
    Ok(Recording { rec, memory, file })
}

/// An `.rrd` file being written: the encoder and the first error it met.
struct RrdFile {
    path: std::path::PathBuf,
    state: Mutex<RrdState>,
}

struct RrdState {
    encoder: Option<Encoder<std::io::BufWriter<std::fs::File>>>,
    error: Option<String>,
}

impl RrdFile {
    fn create(path: &Path) -> anyhow::Result<Arc<Self>> {
        let file = std::fs::File::create(path)
            .map_err(|e| anyhow::anyhow!("{}: cannot create the recording: {e}", path.display()))?;
        let encoder = Encoder::new_eager(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            std::io::BufWriter::with_capacity(1 << 20, file),
        )
        .map_err(|e| anyhow::anyhow!("{}: cannot write the recording: {e}", path.display()))?;
        Ok(Arc::new(Self {
            path: path.to_owned(),
            state: Mutex::new(RrdState {
                encoder: Some(encoder),
                error: None,
            }),
        }))
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, RrdState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Writes the footer, flushes and syncs; the first error of the whole recording, if any.
    fn finish(&self) -> anyhow::Result<()> {
        let mut st = self.lock();
        let fail =
            |e: String| anyhow::anyhow!("{}: cannot write the recording: {e}", self.path.display());
        if let Some(e) = st.error.take() {
            return Err(fail(e));
        }
        let Some(mut enc) = st.encoder.take() else {
            return Ok(());
        };
        enc.finish().map_err(|e| fail(e.to_string()))?;
        let buf = enc.into_inner().map_err(|e| fail(e.to_string()))?;
        let file = buf.into_inner().map_err(|e| fail(e.error().to_string()))?;
        match file.sync_all() {
            Ok(()) => Ok(()),
            // A device or a pipe has nothing to sync.
            Err(e) if matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOTSUP)) => {
                Ok(())
            }
            Err(e) => Err(fail(e.to_string())),
        }
    }
}

/// The rerun sink that feeds an [`RrdFile`].
struct RrdSink(Arc<RrdFile>);

impl LogSink for RrdSink {
    fn send(&self, msg: LogMsg) {
        let mut st = self.0.lock();
        if st.error.is_some() {
            return;
        }
        if let Some(enc) = st.encoder.as_mut()
            && let Err(e) = enc.append(&msg)
        {
            st.error = Some(e.to_string());
        }
    }

    fn flush_blocking(&self, _timeout: std::time::Duration) -> Result<(), SinkFlushError> {
        let mut st = self.0.lock();
        if st.error.is_none()
            && let Some(enc) = st.encoder.as_mut()
            && let Err(e) = enc.flush_blocking()
        {
            st.error = Some(e.to_string());
        }
        match &st.error {
            Some(e) => Err(SinkFlushError::failed(format!(
                "{}: cannot write the recording: {e}",
                self.0.path.display()
            ))),
            None => Ok(()),
        }
    }
}

/// Checks that an `.rrd` file is complete: every message decodes and the stream footer is at
/// its end (what `rerun rrd verify` needs). Returns the number of messages.
pub fn verify(path: &Path) -> anyhow::Result<usize> {
    use rerun::external::re_log_encoding::{Decodable, DecoderApp, StreamFooter};
    let bytes = std::fs::read(path)?;
    let n = StreamFooter::ENCODED_SIZE_BYTES;
    if bytes.len() < n {
        anyhow::bail!("{}: too short to be a recording", path.display());
    }
    StreamFooter::from_rrd_bytes(&bytes[bytes.len() - n..])
        .map_err(|e| anyhow::anyhow!("{}: no stream footer: {e}", path.display()))?;
    let mut count = 0;
    for msg in DecoderApp::decode_lazy(std::io::Cursor::new(&bytes)) {
        let _msg = msg.map_err(|e| anyhow::anyhow!("{}: message {count}: {e}", path.display()))?;
        count += 1;
    }
    Ok(count)
}

fn color(i: usize) -> rerun::Color {
    const PALETTE: [[u8; 3]; 8] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [23, 190, 207],
    ];
    let [r, g, b] = PALETTE[i % PALETTE.len()];
    rerun::Color::from_rgb(r, g, b)
}

/// The run's colour, shaded by the signal's role (its [`Shade`] in the table) so that a plot
/// of one run's signals stays readable: the reference grey, truths darker, commanded and
/// friction lighter.
fn shade(c: rerun::Color, s: Signal) -> rerun::Color {
    let [r, g, b, _] = c.to_array();
    let (target, f) = match s.def().shade {
        Shade::Grey => return rerun::Color::from_rgb(150, 150, 150),
        Shade::Dark => (0, 0.45),
        Shade::Light => (255, 0.45),
        Shade::Plain => return c,
    };
    let m = |ch: u8| (ch as f32 * (1.0 - f) + target as f32 * f).round() as u8;
    rerun::Color::from_rgb(m(r), m(g), m(b))
}

/// Logs the scenario's static scene and every run, then the blueprint, and waits until the
/// sink has it all.
pub fn record(rec: &RecordingStream, sc: &Scenario, runs: &[RunResult]) -> anyhow::Result<()> {
    record_without_flush(rec, sc, runs)?;
    rec.flush_blocking()?;
    Ok(())
}

#[doc(hidden)]
pub fn record_without_flush(
    rec: &RecordingStream,
    sc: &Scenario,
    runs: &[RunResult],
) -> anyhow::Result<()> {
    log_scene(rec, sc)?;
    for (i, run) in runs.iter().enumerate() {
        log_run(rec, sc, run, i)?;
    }
    let descs: Vec<RunDesc> = runs.iter().map(RunDesc::from).collect();
    blueprint(&descs).send(
        rec,
        BlueprintActivation {
            make_active: true,
            make_default: true,
        },
    )?;
    Ok(())
}

/// Shapes drawn as their bounding boxes, placed by their origins (rotations not drawn).
fn boxes(shapes: &[crate::plant::urdf::ShapeSpec]) -> rerun::Boxes3D {
    let f = |v: [f64; 3]| v.map(|x| x as f32);
    rerun::Boxes3D::from_centers_and_sizes(
        shapes.iter().map(|s| f(s.origin.xyz)),
        shapes.iter().map(|s| f(s.geometry.extent_m())),
    )
}

fn log_scene(rec: &RecordingStream, sc: &Scenario) -> anyhow::Result<()> {
    let s = &sc.slider;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    // Each collision of the base as its bounding box.
    if !s.base_shapes.is_empty() {
        rec.log_static(
            "world/rail",
            &boxes(&s.base_shapes)
                .with_colors([rerun::Color::from_rgb(120, 120, 120)])
                .with_fill_mode(rerun::FillMode::Solid)
                .with_labels([format!("rail ({})", s.base_link)]),
        )?;
    }
    let text = format!(
        "# {}\n\n{}\n\n- URDF: `{}` (joint `{}`)\n- plant: {}, Coulomb b0 = {} N\n- nominal model: {}\n- physics step {} s, control period {} s, duration {} s\n",
        sc.name,
        sc.description,
        s.source.display(),
        s.joint_name,
        sc.plant.describe(),
        sc.coulomb_n,
        sc.nominal.describe(),
        sc.step_s,
        sc.period_s(),
        sc.duration_s,
    );
    rec.log_static("scenario", &rerun::TextDocument::from_markdown(text))?;
    Ok(())
}

/// Rows of one run to log: columns for ticks `first_tick..first_tick + len`.
pub struct Rows<'a> {
    /// Controller label.
    pub label: &'a str,
    /// Position of the run in the recording (its colour and lane).
    pub index: usize,
    /// Which signals the run has.
    pub info: RunInfo,
    /// Control period in s.
    pub period_s: f64,
    /// Tick number of the first row.
    pub first_tick: usize,
    /// Whether these are the run's first rows (the series styles are logged with them).
    pub first: bool,
    /// The columns, in [`Signal::ALL`] order (empty for a signal the run does not have), all
    /// the signals it has of one length.
    pub cols: Vec<&'a [f64]>,
}

impl Rows<'_> {
    fn col(&self, s: Signal) -> &[f64] {
        self.cols[s as usize]
    }
}

fn cols_of(tr: &Trace) -> Vec<&[f64]> {
    Signal::ALL.iter().map(|s| tr.col(*s)).collect()
}

fn log_run(
    rec: &RecordingStream,
    sc: &Scenario,
    run: &RunResult,
    index: usize,
) -> anyhow::Result<()> {
    let tr = &run.trace;
    log_rows(
        rec,
        sc,
        &Rows {
            label: &run.label,
            index,
            info: tr.info,
            period_s: tr.period_s,
            first_tick: 0,
            first: true,
            cols: cols_of(tr),
        },
    )
}

/// Logs a batch of rows of one run: every series, and the 3D scene at ≤ 100 frames per
/// simulated second.
pub fn log_rows(rec: &RecordingStream, sc: &Scenario, rows: &Rows<'_>) -> anyhow::Result<()> {
    let t = rows.col(Signal::Time);
    if t.is_empty() {
        return Ok(());
    }
    let times = || rerun::TimeColumn::new_duration_secs(TIMELINE, t.iter().copied());
    let base = format!("{}/{}", rows.info.plant.name(), rows.label);
    let c = color(rows.index);
    for &s in Signal::ALL {
        if !s.present(&rows.info) {
            continue;
        }
        let Some(suffix) = s.entity() else {
            continue;
        };
        let path = format!("{base}/{suffix}");
        if rows.first {
            let name = format!("{base}: {} [{}]", s.name(), s.unit(rows.info.output));
            let style = rerun::SeriesLines::new()
                .with_names([name])
                .with_colors([shade(c, s)])
                .with_widths([1.5]);
            rec.log_static(path.as_str(), &style)?;
        }
        rec.send_columns(
            path.as_str(),
            [times()],
            rerun::Scalars::new(rows.col(s).iter().copied()).columns_of_unit_batches()?,
        )?;
    }

    // 3D: the carriage moving along the rail (each run on its own lateral lane so overlays do
    // not hide each other), and the spring from an anchor at the rail's end to the carriage.
    let spec = &sc.slider;
    let extent = spec.carriage_extent_m();
    let axis = spec.axis_in_base();
    let lane = rows.index as f64 * (extent[1].max(0.05) * 1.5);
    let lateral = [-axis[1], axis[0], 0.0];
    let origin = spec.joint_origin.xyz;
    let at = |x: f64| -> [f32; 3] {
        [0, 1, 2].map(|k| (origin[k] + axis[k] * x + lateral[k] * lane) as f32)
    };
    let carriage = format!("world/{base}/carriage");
    let spring = format!("world/{base}/spring");
    let has_spring = sc.plant.slider().has_spring();
    if rows.first {
        rec.log_static(
            carriage.as_str(),
            &boxes(&spec.carriage_shapes)
                .with_colors([c])
                .with_fill_mode(rerun::FillMode::Solid)
                .with_labels([base.clone()]),
        )?;
        if has_spring {
            rec.log_static(
                spring.as_str(),
                &rerun::LineStrips3D::update_fields()
                    .with_colors([c])
                    .with_radii([0.002]),
            )?;
        }
    }
    let every = ((0.01 / rows.period_s).round() as usize).max(1);
    let picked: Vec<usize> = (0..t.len())
        .filter(|k| (rows.first_tick + k).is_multiple_of(every))
        .collect();
    if picked.is_empty() {
        return Ok(());
    }
    let x = rows.col(Signal::Position);
    let times3d = || rerun::TimeColumn::new_duration_secs(TIMELINE, picked.iter().map(|k| t[*k]));
    let translations: Vec<[f32; 3]> = picked.iter().map(|k| at(x[*k])).collect();
    rec.send_columns(
        carriage.as_str(),
        [times3d()],
        rerun::Transform3D::update_fields()
            .with_many_translation(translations)
            .columns_of_unit_batches()?,
    )?;
    if !has_spring {
        return Ok(());
    }
    let anchor_x = spec.lower_m.max(-0.3);
    let half = extent[0] / 2.0;
    let strips: Vec<Vec<[f32; 3]>> = picked
        .iter()
        .map(|k| {
            let (a, b) = (anchor_x, x[*k] - half);
            let coils = 12;
            (0..=2 * coils)
                .map(|q| {
                    let f = q as f64 / (2 * coils) as f64;
                    let mut p = at(a + (b - a) * f);
                    if q != 0 && q != 2 * coils {
                        p[2] += if q % 2 == 0 { -0.01 } else { 0.01 };
                    }
                    p
                })
                .collect()
        })
        .collect();
    rec.send_columns(
        spring.as_str(),
        [times3d()],
        rerun::LineStrips3D::update_fields()
            .with_strips(strips)
            .columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// Records runs while they run: batches of rows are handed to a recording thread, which
/// converts and sends them (and rerun's writer thread compresses them) while the loop goes
/// on, so on two cores the recording costs the loop little more than a copy of its rows.
pub struct Streamer {
    tx: Option<std::sync::mpsc::SyncSender<Batch>>,
    handle: Option<std::thread::JoinHandle<anyhow::Result<Recording>>>,
    pool: ColumnPool,
}

/// Column buffers the recorder hands back once logged, so that the loop reuses them instead
/// of allocating (and faulting in) fresh ones for every batch.
type ColumnPool = Arc<Mutex<Vec<Vec<Vec<f64>>>>>;

/// An owned batch of rows for the recording thread.
struct Batch {
    label: String,
    index: usize,
    info: RunInfo,
    period_s: f64,
    first_tick: usize,
    cols: Vec<Vec<f64>>,
}

/// Rows per batch handed to the recording thread.
pub const BATCH_ROWS: usize = 4096;

impl Streamer {
    /// Opens the sink and logs the static scene.
    pub fn start(sc: &Scenario, sink: &Sink) -> anyhow::Result<Self> {
        let recording = open(sc, sink)?;
        log_scene(&recording.rec, sc)?;
        // A few batches in flight: enough to keep both threads busy, little memory.
        let (tx, rx) = std::sync::mpsc::sync_channel::<Batch>(4);
        let pool: ColumnPool = Arc::new(Mutex::new(Vec::new()));
        let back = pool.clone();
        let sc2 = sc.clone();
        let handle = std::thread::Builder::new()
            .name("ngpc-recorder".into())
            .spawn(move || {
                for b in rx {
                    log_rows(
                        &recording.rec,
                        &sc2,
                        &Rows {
                            label: &b.label,
                            index: b.index,
                            info: b.info,
                            period_s: b.period_s,
                            first_tick: b.first_tick,
                            first: b.first_tick == 0,
                            cols: b.cols.iter().map(Vec::as_slice).collect(),
                        },
                    )?;
                    let mut free = back.lock().unwrap_or_else(|p| p.into_inner());
                    if free.len() < 8 {
                        free.push(b.cols);
                    }
                }
                Ok(recording)
            })?;
        Ok(Self {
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

    /// Sends the blueprint for `runs`, waits for the recording thread and the sink. Drop every
    /// [`StreamSink`] first: the thread ends when the last one is gone.
    pub fn finish(mut self, runs: &[RunDesc]) -> anyhow::Result<()> {
        drop(self.tx.take());
        let recording = self
            .handle
            .take()
            .expect("joined once")
            .join()
            .map_err(|_| anyhow::anyhow!("the recording thread panicked"))??;
        blueprint(runs).send(
            &recording.rec,
            BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        )?;
        recording.close()
    }
}

/// The [`crate::signals::RowSink`] of one run, feeding a [`Streamer`].
pub struct StreamSink {
    tx: std::sync::mpsc::SyncSender<Batch>,
    label: String,
    index: usize,
    pool: ColumnPool,
}

impl crate::signals::RowSink for StreamSink {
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
        let _ = self.tx.send(Batch {
            label: self.label.clone(),
            index: self.index,
            info: trace.info,
            period_s: trace.period_s,
            first_tick: trace.first_tick() + range.start,
            cols,
        });
    }
}

/// The layout: the 3D view beside three linked plots (position with reference; disturbance
/// estimate with its truths; control effort).
pub fn blueprint(runs: &[RunDesc]) -> Blueprint {
    let paths = |sig: &[Signal]| -> Vec<String> {
        runs.iter()
            .flat_map(|r| {
                sig.iter()
                    .filter(|s| s.present(&r.info))
                    .filter_map(|s| entity_path(r, *s))
                    .map(|p| format!("+ /{p}"))
            })
            .collect()
    };
    let (title, output) = match runs.first().map(|r| r.info.output) {
        Some(SliderOutput::Velocity) => ("velocity and reference", Signal::Velocity),
        _ => ("position and reference", Signal::Position),
    };
    let position = TimeSeriesView::new(title).with_contents(paths(&[output, Signal::Reference]));
    let disturbance =
        TimeSeriesView::new("disturbance: estimate and truths").with_contents(paths(&[
            Signal::DisturbanceEstimate,
            Signal::TrueLumpedDisturbance,
            Signal::FrictionForce,
        ]));
    let control = TimeSeriesView::new("control effort")
        .with_contents(paths(&[Signal::UCommanded, Signal::UApplied]));
    let view3d = Spatial3DView::new("slider").with_origin("/world");
    Blueprint::new(Horizontal::new([
        view3d.into(),
        Vertical::new([position.into(), disturbance.into(), control.into()]).into(),
    ]))
    .with_auto_views(false)
}

/// Writes a recording of `runs` to `path` (creating its folder).
pub fn save(sc: &Scenario, runs: &[RunResult], path: &Path) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let recording = open(sc, &Sink::File(path.to_owned()))?;
    record_without_flush(&recording.rec, sc, runs)?;
    recording.close()
}
