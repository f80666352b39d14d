//! Where a recording goes: an `.rrd` file (whose write errors are kept and reported when it is
//! closed) or a running viewer (waited for, within a timeout, before anything runs); and the
//! check that a file is complete.

use std::io::Write as _;
use std::path::Path;
use std::sync::atomic::AtomicUsize;
use std::sync::{Arc, Mutex};

use rerun::external::re_log_encoding::{CrateVersion, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::OutputError;
use ngpc_scenario::Scenario;
use ngpc_sim::input::Num;

/// The application id of every recording.
pub const APP_ID: &str = "ngpc_testbed";

/// A stable recording id: the scenario's name and an FNV-1a hash of its file and seed, so
/// reruns of one scenario are recognised as the same recording.
pub fn recording_id(sc: &Scenario) -> String {
    let mut bytes = sc.text_hash.to_le_bytes().to_vec();
    bytes.extend_from_slice(&sc.seed.to_le_bytes());
    format!("{}-{:016x}", sc.name, ngpc_scenario::fnv1a(&bytes))
}

/// Where a recording goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Sink {
    /// An `.rrd` file.
    File(std::path::PathBuf),
    /// A running viewer.
    Connect(Viewer),
}

/// How long `--connect` waits for a viewer by default, in s.
pub const DEFAULT_CONNECT_TIMEOUT_S: f64 = 30.0;

/// After this long without a viewer, `--connect` says what it waits for, in s.
const TELL_AFTER_S: f64 = 0.5;

/// A running viewer to stream to: its gRPC address and how long to wait for it to answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Viewer {
    /// Its address (`None`: rerun's default, `rerun+http://127.0.0.1:9876/proxy`).
    pub url: Option<String>,
    /// How long to wait for it to answer before the job fails, in s (finite, > 0).
    pub timeout_s: f64,
}

impl Viewer {
    /// The viewer at `url` (`None`: rerun's default), waited for
    /// [`DEFAULT_CONNECT_TIMEOUT_S`].
    pub fn new(url: Option<String>) -> Self {
        Self {
            url,
            timeout_s: DEFAULT_CONNECT_TIMEOUT_S,
        }
    }

    /// The address, rerun's default filled in.
    pub fn url(&self) -> String {
        self.url
            .clone()
            .unwrap_or_else(|| rerun::DEFAULT_CONNECT_URL.to_owned())
    }

    /// The address parsed (a bad one is refused).
    pub fn uri(&self) -> Result<rerun::external::re_uri::ProxyUri, OutputError> {
        let url = self.url();
        url.parse::<rerun::external::re_uri::ProxyUri>()
            .map_err(|e| {
                OutputError::Refused(format!(
                    "--connect {}: not a viewer address ({e}); e.g. {}",
                    ngpc_sim::input::window(&url, None),
                    rerun::DEFAULT_CONNECT_URL
                ))
            })
    }

    /// What to start for a viewer to listen at `uri`.
    fn what_to_start(uri: &rerun::external::re_uri::ProxyUri) -> String {
        let viewer = "the Rerun viewer 0.36.3: `pip install rerun-sdk==0.36.3` or `cargo install \
                      rerun-cli --version 0.36.3 --locked`";
        if !uri.origin.is_localhost() {
            return format!("a Rerun viewer listening there ({viewer})");
        }
        match uri.origin.port {
            rerun::DEFAULT_SERVER_PORT => format!("`rerun` in another terminal ({viewer})"),
            p => format!("`rerun --port {p}` in another terminal ({viewer})"),
        }
    }
}

/// A viewer that answered: the sink to hand to the recording.
pub struct Connection(rerun::sink::GrpcSink);

/// How the wait for a viewer ended without a failure.
pub enum Waited {
    /// It answered.
    Connected(Connection),
    /// A signal came first (its number).
    Interrupted(i32),
}

/// Waits for the viewer to answer: after [`TELL_AFTER_S`] says on stderr which address it waits
/// at and what to start; a signal on `stop` ends the wait ([`Waited::Interrupted`]); no answer
/// within the viewer's timeout, or a refusal, fails. Nothing is sent before the viewer
/// answers, so a job that fails here has run nothing and written nothing.
pub fn connect(viewer: &Viewer, stop: Option<&AtomicUsize>) -> Result<Waited, OutputError> {
    use rerun::sink::GrpcSinkConnectionState as State;
    let uri = viewer.uri()?;
    let url = uri.to_string();
    let sink = rerun::sink::GrpcSink::new(uri.clone());
    let start = std::time::Instant::now();
    let mut told = false;
    loop {
        let failed = match sink.status() {
            State::Connected => return Ok(Waited::Connected(Connection(sink))),
            State::Disconnected(Ok(())) => Some("the connection was closed".to_owned()),
            State::Disconnected(Err(e)) => Some(e.to_string()),
            State::Connecting { .. } => None,
        };
        if let Some(why) = failed {
            drop_aside(sink);
            return Err(OutputError::Write(format!(
                "--connect {url}: cannot stream to the viewer ({why}); nothing ran and nothing \
                 was written"
            )));
        }
        if let Some(sig) = stop
            .map(|s| s.load(std::sync::atomic::Ordering::Relaxed) as i32)
            .filter(|s| *s != 0)
        {
            drop_aside(sink);
            return Ok(Waited::Interrupted(sig));
        }
        let waited = start.elapsed().as_secs_f64();
        if waited >= viewer.timeout_s {
            drop_aside(sink);
            return Err(OutputError::Write(format!(
                "--connect {url}: no Rerun viewer answered within {} s (--connect-timeout); \
                 nothing ran and nothing was written. Start {} first, or write the recording \
                 to a file (--save FILE.rrd) and open it with `rerun FILE.rrd`",
                Num(viewer.timeout_s),
                Viewer::what_to_start(&uri)
            )));
        }
        if !told && waited >= TELL_AFTER_S {
            told = true;
            // Not `eprintln!`: a closed stderr must not stop the job.
            let _ = writeln!(
                std::io::stderr(),
                "waiting for a Rerun viewer at {url}: start {} (waiting up to {} s, \
                 --connect-timeout SECONDS; Ctrl-C stops)",
                Viewer::what_to_start(&uri),
                Num(viewer.timeout_s)
            );
        }
        let left = (viewer.timeout_s - waited).max(0.0);
        std::thread::sleep(std::time::Duration::from_secs_f64(left.min(0.02)));
    }
}

/// Drops a sink that never connected on a thread of its own: rerun's client waits on drop for
/// a flush that cannot happen (seconds, until its own connect timeout passes), and the job has
/// nothing more to wait for.
fn drop_aside(sink: rerun::sink::GrpcSink) {
    // Where no thread can be made, the sink is dropped here, which only costs the wait.
    let _ = std::thread::Builder::new()
        .name("ngpc-viewer-drop".into())
        .spawn(move || drop(sink));
}

/// An open recording: the stream, and what must be closed to complete it.
pub struct Recording {
    /// The stream to log to.
    pub rec: RecordingStream,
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

/// Opens a recording stream for a scenario: to a file, or to a viewer that answered
/// (`viewer`, from [`connect`]; a [`Sink::Connect`] without one connects without waiting).
pub fn open(sc: &Scenario, sink: &Sink, viewer: Option<Connection>) -> anyhow::Result<Recording> {
    open_id(recording_id(sc), sink, viewer)
}

/// [`open`] with the recording id given (an arm scenario's).
pub fn open_id(id: String, sink: &Sink, viewer: Option<Connection>) -> anyhow::Result<Recording> {
    // Enabled whatever the RERUN environment variable says: a recording asked for is written.
    let b = RecordingStreamBuilder::new(APP_ID)
        .recording_id(id)
        .enabled(true);
    let (rec, file) = match (sink, viewer) {
        (Sink::File(p), _) => {
            // rerun's own file sink logs write errors and carries on; this one keeps the first
            // and reports it when the recording is closed.
            let file = RrdFile::create(p)?;
            let rec = b.buffered()?;
            rec.set_sink(Box::new(RrdSink(file.clone())));
            (rec, Some(file))
        }
        (Sink::Connect(_), Some(Connection(grpc))) => {
            // The batching rerun gives its own gRPC sink: a live stream's.
            let rec = b
                .batcher_config(rerun::log::ChunkBatcherConfig::LOW_LATENCY)
                .buffered()?;
            rec.set_sink(Box::new(grpc));
            (rec, None)
        }
        (Sink::Connect(v), None) => (b.connect_grpc_opts(v.url())?, None),
    };
    rec.set_log_time_enabled(false);
    Ok(Recording { rec, file })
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
        crate::atomic::sync(&file).map_err(|e| fail(e.to_string()))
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
