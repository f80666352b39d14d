//! Rerun recordings of runs: every signal a run has (the table in [`crate::sim::signals`]) as a
//! time series on the `sim_time` timeline, a 3D view of the rail, the carriage and the spring,
//! and a blueprint that opens on the 3D view beside linked plots. Samples are sent in columns,
//! never one `log` per sample: while the runs run, [`Streamer`] hands batches of rows to a
//! recorder thread, so recording never feeds back into the loop and costs it little more than
//! a copy of its rows.

use std::path::Path;
use std::sync::{Arc, Mutex};

use rerun::external::re_log_encoding::{CrateVersion, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::model::{SliderDynamics, SliderOutput};
use crate::plant::PlantKind;
use crate::run::RunResult;
use crate::scenario::Scenario;
use crate::sim::signals::{RunInfo, Shade, Signal, Trace};

/// The application id of every recording.
pub const APP_ID: &str = "ngpc_testbed";

/// The timeline all samples live on.
pub const TIMELINE: &str = "sim_time";

/// What the recording's layout needs to know of a run (finished or not).
#[derive(Clone, Debug, PartialEq)]
pub struct RunDesc {
    /// Its position in the recording (its colour and lane).
    pub index: usize,
    /// The plant.
    pub plant: PlantKind,
    /// The controller's label.
    pub label: String,
    /// Which signals it has.
    pub info: RunInfo,
}

impl RunDesc {
    /// Run `r`, number `index` in its recording.
    pub fn of(r: &RunResult, index: usize) -> Self {
        Self {
            index,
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
    let mut extents = Extents::default();
    for (i, run) in runs.iter().enumerate() {
        log_run(rec, sc, run, i, &mut extents)?;
    }
    let descs: Vec<RunDesc> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| RunDesc::of(r, i))
        .collect();
    send_blueprint(rec, &descs, &extents)?;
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
        sc.true_model.describe(),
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
    extents: &mut Extents,
) -> anyhow::Result<()> {
    let tr = &run.trace;
    let rows = Rows {
        label: &run.label,
        index,
        info: tr.info,
        period_s: tr.period_s,
        first_tick: 0,
        first: true,
        cols: cols_of(tr),
    };
    extents.add(&rows);
    log_rows(rec, sc, &rows)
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
        let v = rows.col(s);
        let keep = kept_samples(v);
        if keep.len() == v.len() {
            rec.send_columns(
                path.as_str(),
                [times()],
                rerun::Scalars::new(v.iter().copied()).columns_of_unit_batches()?,
            )?;
        } else {
            rec.send_columns(
                path.as_str(),
                [rerun::TimeColumn::new_duration_secs(
                    TIMELINE,
                    keep.iter().map(|k| t[*k]),
                )],
                rerun::Scalars::new(keep.iter().map(|k| v[*k])).columns_of_unit_batches()?,
            )?;
        }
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
    let has_spring = sc.true_model.slider().has_spring();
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
    let every = ((FRAME_PERIOD_S / rows.period_s).round() as usize).max(1);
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

/// The samples of a batch a recording keeps: every one but those inside a run of equal
/// values (bit for bit) — the first and the last of each run stay, and the batch's first and
/// last. Lossless for rerun: the latest-at value at every tick is the tick's own value, and the
/// line drawn between kept samples is the line through all of them.
fn kept_samples(v: &[f64]) -> Vec<usize> {
    let n = v.len();
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
    (0..n)
        .filter(|&k| k == 0 || k + 1 == n || !same(v[k], v[k - 1]) || !same(v[k], v[k + 1]))
        .collect()
}

/// Records runs while they run: batches of rows are handed to a recording thread, which
/// converts and sends them (and rerun's writer thread compresses them) while the loop goes
/// on, so on two cores the recording costs the loop little more than a copy of its rows.
pub struct Streamer {
    tx: Option<std::sync::mpsc::SyncSender<Batch>>,
    handle: Option<std::thread::JoinHandle<anyhow::Result<(Recording, Extents)>>>,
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

/// The 3D scene's frame period in simulated s (0.01: 100 frames per simulated second; the
/// series keep every tick). Measured: 50 frames instead saves < 1 % of the file and no time.
pub const FRAME_PERIOD_S: f64 = 0.01;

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
                let mut extents = Extents::default();
                for b in rx {
                    let rows = Rows {
                        label: &b.label,
                        index: b.index,
                        info: b.info,
                        period_s: b.period_s,
                        first_tick: b.first_tick,
                        first: b.first_tick == 0,
                        cols: b.cols.iter().map(Vec::as_slice).collect(),
                    };
                    extents.add(&rows);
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
        let (recording, extents) = self
            .handle
            .take()
            .expect("joined once")
            .join()
            .map_err(|_| anyhow::anyhow!("the recording thread panicked"))??;
        send_blueprint(&recording.rec, runs, &extents)?;
        recording.close()
    }
}

/// The [`crate::sim::signals::RowSink`] of one run, feeding a [`Streamer`].
pub struct StreamSink {
    tx: std::sync::mpsc::SyncSender<Batch>,
    label: String,
    index: usize,
    pool: ColumnPool,
}

impl crate::sim::signals::RowSink for StreamSink {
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

/// The three plots: their titles and signals (the output's plot shows the position, or the
/// velocity for a velocity-output model, with the reference). Some signals are drawn for
/// some runs only, so that a comparison's legends stay small: see [`Drawn`].
fn plots(output: SliderOutput) -> [(&'static str, &'static [Signal]); 3] {
    [
        match output {
            SliderOutput::Velocity => (
                "velocity and reference",
                &[Signal::Velocity, Signal::Reference],
            ),
            SliderOutput::Position => (
                "position and reference",
                &[Signal::Position, Signal::Reference],
            ),
        },
        (
            "disturbance: estimate and true lumped",
            &[
                Signal::DisturbanceEstimate,
                Signal::TrueLumpedDisturbance,
                Signal::LoadForce,
            ],
        ),
        ("control effort", &[Signal::UApplied, Signal::UCommanded]),
    ]
}

/// Which runs a plot draws a signal for: the reference and the load once (every run of a
/// recording shares them), the commanded effort only for the runs whose limit cut it (elsewhere it is the applied
/// one), every other signal for every run that has it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Drawn {
    All,
    FirstRun,
    Saturated,
}

fn drawn(s: Signal) -> Drawn {
    match s {
        // The load profile is the scenario's: the same for every run.
        Signal::Reference | Signal::LoadForce => Drawn::FirstRun,
        Signal::UCommanded => Drawn::Saturated,
        _ => Drawn::All,
    }
}

/// The disturbance plot's range is set by the data from this fraction of the run on: the
/// start-up transient of b̂ (many times the steady state) is left above or below it.
pub const DISTURBANCE_RANGE_FROM: f64 = 0.1;

/// Buckets of an [`Envelope`] at most (their width doubles when time outgrows them).
const ENVELOPE_BUCKETS: usize = 256;

/// The range of a plot's values in each bucket of time, every run together.
#[derive(Clone, Debug, Default)]
pub struct Envelope {
    width_s: f64,
    t_end: f64,
    /// (lowest, highest) per bucket; (∞, −∞) where it has no value.
    buckets: Vec<(f64, f64)>,
}

impl Envelope {
    fn add(&mut self, t: f64, v: f64, period_s: f64) {
        if !(t.is_finite() && v.is_finite() && t >= 0.0) {
            return;
        }
        if self.width_s <= 0.0 {
            self.width_s = (period_s * 8.0).max(1e-9);
        }
        let mut i = (t / self.width_s) as usize;
        while i >= ENVELOPE_BUCKETS {
            let merged = self
                .buckets
                .chunks(2)
                .map(|c| {
                    c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, b| {
                        (a.0.min(b.0), a.1.max(b.1))
                    })
                })
                .collect();
            self.buckets = merged;
            self.width_s *= 2.0;
            i = (t / self.width_s) as usize;
        }
        if self.buckets.len() <= i {
            self.buckets
                .resize(i + 1, (f64::INFINITY, f64::NEG_INFINITY));
        }
        let b = &mut self.buckets[i];
        *b = (b.0.min(v), b.1.max(v));
        self.t_end = self.t_end.max(t);
    }

    /// The lowest and highest value from time `from_s` on (`None`: no value).
    pub fn range_from(&self, from_s: f64) -> Option<(f64, f64)> {
        let (lo, hi) = self
            .buckets
            .iter()
            .enumerate()
            .filter(|(i, _)| (*i as f64 + 1.0) * self.width_s > from_s)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, (_, b)| {
                (a.0.min(b.0), a.1.max(b.1))
            });
        (lo <= hi).then_some((lo, hi))
    }

    /// The corner of the plot (time 0…end across, `y` up) whose quarter-box the data crosses
    /// least: where the legend hides the least. Ties go right-bottom, right-top, left-bottom,
    /// left-top.
    pub fn emptiest_corner(&self, y: (f64, f64)) -> Corner {
        let span = (y.1 - y.0).max(f64::MIN_POSITIVE);
        let corners = [
            Corner::RightBottom,
            Corner::RightTop,
            Corner::LeftBottom,
            Corner::LeftTop,
        ];
        let score = |c: Corner| {
            let (right, top) = match c {
                Corner::RightBottom => (true, false),
                Corner::RightTop => (true, true),
                Corner::LeftBottom => (false, false),
                Corner::LeftTop => (false, true),
            };
            let (t0, t1) = if right {
                (0.6 * self.t_end, self.t_end)
            } else {
                (0.0, 0.4 * self.t_end)
            };
            let (y0, y1) = if top {
                (y.1 - 0.45 * span, y.1)
            } else {
                (y.0, y.0 + 0.45 * span)
            };
            self.buckets
                .iter()
                .enumerate()
                .filter(|(i, b)| {
                    let (a, z) = (*i as f64 * self.width_s, (*i as f64 + 1.0) * self.width_s);
                    b.0 <= b.1 && z > t0 && a < t1 && b.1.min(y.1) >= y0 && b.0.max(y.0) <= y1
                })
                .count()
        };
        let mut best = corners[0];
        for c in corners {
            if score(c) < score(best) {
                best = c;
            }
        }
        best
    }
}

/// A plot's corner (where rerun puts its legend).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Corner {
    LeftTop,
    RightTop,
    LeftBottom,
    RightBottom,
}

/// Where each plot's data lies, gathered as the rows are logged: for the legends' corners and
/// the disturbance plot's range; and which runs' effort the limit cut.
#[derive(Clone, Debug, Default)]
pub struct Extents {
    /// One per plot of [`plots`], in order.
    pub plots: [Envelope; 3],
    /// The runs (by index) whose commanded effort differed from the applied one.
    pub saturated: std::collections::BTreeSet<usize>,
}

impl Extents {
    fn add(&mut self, rows: &Rows<'_>) {
        let t = rows.col(Signal::Time);
        if rows
            .col(Signal::UCommanded)
            .iter()
            .zip(rows.col(Signal::UApplied))
            .any(|(c, a)| c != a)
        {
            self.saturated.insert(rows.index);
        }
        let saturated = self.saturated.contains(&rows.index);
        for (env, (_, signals)) in self.plots.iter_mut().zip(plots(rows.info.output)) {
            for s in signals {
                // The reference is the same for every run: each run's adds nothing new.
                if !s.present(&rows.info) || (drawn(*s) == Drawn::Saturated && !saturated) {
                    continue;
                }
                for (t, v) in t.iter().zip(rows.col(*s)) {
                    env.add(*t, *v, rows.period_s);
                }
            }
        }
    }

    /// Whether the plots draw `s` of `run`, `first` the recording's first run.
    fn draws(&self, s: Signal, run: &RunDesc, first: &RunDesc) -> bool {
        match drawn(s) {
            Drawn::All => true,
            Drawn::FirstRun => run.index == first.index,
            Drawn::Saturated => self.saturated.contains(&run.index),
        }
    }

    /// The disturbance plot's range: its data from [`DISTURBANCE_RANGE_FROM`] of the run on,
    /// padded by 10 % (at least 1 mN).
    pub fn disturbance_range(&self) -> Option<(f64, f64)> {
        let env = &self.plots[1];
        let (lo, hi) = env.range_from(DISTURBANCE_RANGE_FROM * env.t_end)?;
        let pad = (0.1 * (hi - lo)).max(1e-3);
        Some((lo - pad, hi + pad))
    }

    /// Each plot's legend corner.
    pub fn legend_corners(&self) -> [Corner; 3] {
        let mut out = [Corner::RightBottom; 3];
        for (k, env) in self.plots.iter().enumerate() {
            let y = if k == 1 {
                self.disturbance_range()
            } else {
                env.range_from(0.0)
            };
            if let Some(y) = y {
                out[k] = env.emptiest_corner(y);
            }
        }
        out
    }
}

/// A blueprint id: a UUID's text and bytes, derived from the recording id and a counter, so
/// the same scenario's recording has the same layout ids.
fn blueprint_uuid(seed: &str, k: u64) -> (String, [u8; 16]) {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in seed.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
    }
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let (a, b) = (
        mix(h ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15)),
        mix(h.wrapping_add(k) ^ 0x5555),
    );
    let mut bytes = [0u8; 16];
    bytes[..8].copy_from_slice(&a.to_be_bytes());
    bytes[8..].copy_from_slice(&b.to_be_bytes());
    bytes[6] = (bytes[6] & 0x0f) | 0x40; // version 4
    bytes[8] = (bytes[8] & 0x3f) | 0x80; // RFC 4122 variant
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    let text = format!(
        "{}-{}-{}-{}-{}",
        &hex[..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..]
    );
    (text, bytes)
}

/// The layout, logged to a blueprint store of its own and sent through `rec`: the 3D view
/// beside three linked plots (the output with its reference; the disturbance estimate with
/// its truths; the control effort), each plot's legend in the corner its data crosses least,
/// the disturbance plot's range on its steady state. Written with the blueprint archetypes
/// (rerun 0.36's `TimeSeriesView` has no setter for a legend or an axis).
pub fn send_blueprint(
    rec: &RecordingStream,
    runs: &[RunDesc],
    extents: &Extents,
) -> anyhow::Result<()> {
    use rerun::blueprint::components::{
        AutoViews, ColumnShare, ContainerKind, Corner2D, IncludedContent, QueryExpression,
        RootContainer, ViewClass,
    };
    use rerun::external::re_sdk_types::blueprint::archetypes::{
        ContainerBlueprint, PanelBlueprint, PlotLegend, ScalarAxis, ViewBlueprint, ViewContents,
        ViewportBlueprint,
    };
    let seed = rec
        .store_info()
        .map(|i| i.store_id.recording_id().to_string())
        .unwrap_or_default();
    let (bp, storage) = RecordingStreamBuilder::new(APP_ID)
        .recording_id(format!("{seed}-blueprint"))
        .blueprint()
        .memory()?;
    bp.set_time_sequence("blueprint", 0);
    let mut next = 0u64;
    let mut id = || {
        next += 1;
        blueprint_uuid(&seed, next)
    };
    let view = |id: &(String, [u8; 16]),
                class: &str,
                name: &str,
                origin: &str,
                contents: Vec<String>|
     -> anyhow::Result<String> {
        let path = format!("view/{}", id.0);
        bp.log(
            format!("{path}/ViewContents"),
            &ViewContents::new(contents.into_iter().map(|q| QueryExpression(q.into()))),
        )?;
        bp.log(
            path.as_str(),
            &ViewBlueprint::new(ViewClass(class.into()))
                .with_display_name(name)
                .with_space_origin(origin),
        )?;
        Ok(path)
    };
    let output = runs
        .first()
        .map_or(SliderOutput::Position, |r| r.info.output);
    let corners = extents.legend_corners();
    let mut plot_paths = Vec::new();
    for (k, (title, signals)) in plots(output).into_iter().enumerate() {
        let contents: Vec<String> = runs
            .iter()
            .flat_map(|r| {
                signals
                    .iter()
                    .filter(move |s| s.present(&r.info) && extents.draws(**s, r, &runs[0]))
                    .filter_map(|s| entity_path(r, *s))
                    .map(|p| format!("+ /{p}"))
            })
            .collect();
        let path = view(&id(), "TimeSeries", title, "/", contents)?;
        let corner = match corners[k] {
            Corner::LeftTop => Corner2D::LeftTop,
            Corner::RightTop => Corner2D::RightTop,
            Corner::LeftBottom => Corner2D::LeftBottom,
            Corner::RightBottom => Corner2D::RightBottom,
        };
        bp.log(
            format!("{path}/PlotLegend"),
            &PlotLegend::new().with_corner(corner).with_visible(true),
        )?;
        if k == 1
            && let Some((lo, hi)) = extents.disturbance_range()
        {
            bp.log(
                format!("{path}/ScalarAxis"),
                &ScalarAxis::new().with_range(rerun::components::Range1D::new(lo, hi)),
            )?;
        }
        plot_paths.push(path);
    }
    let view3d = view(&id(), "3D", "slider", "/world", vec!["$origin/**".into()])?;
    let column = id();
    let column_path = format!("container/{}", column.0);
    bp.log(
        column_path.as_str(),
        &ContainerBlueprint::new(ContainerKind::Vertical).with_contents(
            plot_paths
                .iter()
                .map(|p| IncludedContent(p.as_str().into())),
        ),
    )?;
    let root = id();
    bp.log(
        format!("container/{}", root.0),
        &ContainerBlueprint::new(ContainerKind::Horizontal)
            .with_contents([
                IncludedContent(view3d.as_str().into()),
                IncludedContent(column_path.as_str().into()),
            ])
            .with_col_shares([ColumnShare(1.0.into()), ColumnShare(2.0.into())]),
    )?;
    bp.log(
        "viewport",
        &ViewportBlueprint::new()
            .with_root_container(RootContainer(
                rerun::external::re_sdk_types::datatypes::Uuid { bytes: root.1 },
            ))
            .with_auto_views(AutoViews(false.into())),
    )?;
    // The plots get the room: the selection panel and the time panel start collapsed (one
    // click opens them; the collapsed time panel keeps its play controls).
    for panel in ["selection_panel", "time_panel"] {
        bp.log(
            panel,
            &PanelBlueprint::new().with_state(rerun::blueprint::components::PanelState::Collapsed),
        )?;
    }
    bp.flush_blocking()?;
    let msgs = storage.take();
    let blueprint_id = msgs
        .first()
        .map(|m| m.store_id().clone())
        .ok_or_else(|| anyhow::anyhow!("the blueprint stream is empty"))?;
    rec.send_blueprint(
        msgs,
        rerun::external::re_log_types::BlueprintActivationCommand {
            blueprint_id,
            make_active: true,
            make_default: true,
        },
    );
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_envelope_keeps_the_extremes_in_few_buckets() {
        let mut e = Envelope::default();
        let n = 100_000;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..n {
            let t = k as f64 * 1e-3;
            let v = (3.0 * t).sin() * (-0.01 * t).exp();
            lo = lo.min(v);
            hi = hi.max(v);
            e.add(t, v, 1e-3);
        }
        assert!(e.buckets.len() <= ENVELOPE_BUCKETS, "{}", e.buckets.len());
        assert_eq!(e.range_from(0.0), Some((lo, hi)));
        // From half-way on: within the late data's bounds (bucket-aligned, so no tighter
        // than the data from one bucket earlier).
        let (a, b) = e.range_from(50.0).unwrap();
        assert!(a > lo && b < hi && b > 0.5, "{a} {b}");
    }

    #[test]
    fn the_legend_goes_where_the_data_is_not() {
        // A step response settles at the top: the bottom right is empty.
        let mut step = Envelope::default();
        // A decay from the top left to the bottom right: the top right is empty.
        let mut decay = Envelope::default();
        // A rise to the top right from the bottom left: the top left is empty.
        let mut ramp = Envelope::default();
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            step.add(t, 1.0 - (-5.0 * t).exp(), 1e-3);
            decay.add(t, (-0.5 * t).exp(), 1e-3);
            ramp.add(t, t * t, 1e-3);
        }
        assert_eq!(step.emptiest_corner((0.0, 1.0)), Corner::RightBottom);
        assert_eq!(decay.emptiest_corner((0.0, 1.0)), Corner::RightTop);
        assert_eq!(ramp.emptiest_corner((0.0, 100.0)), Corner::LeftTop);
    }

    #[test]
    fn blueprint_ids_are_uuids_derived_from_the_recording() {
        let (a, bytes) = blueprint_uuid("default-0123", 1);
        assert_eq!(a.len(), 36);
        assert_eq!(a.matches('-').count(), 4);
        assert_eq!(bytes[6] >> 4, 4, "version 4");
        assert_eq!(blueprint_uuid("default-0123", 1).0, a);
        assert_ne!(blueprint_uuid("default-0123", 2).0, a);
        assert_ne!(blueprint_uuid("other-0123", 1).0, a);
    }
}
