//! Where a recording goes: an `.rrd` file (whose write errors are kept and reported when it is
//! closed) or a running viewer; and the check that a file is complete.

use std::path::Path;
use std::sync::{Arc, Mutex};

use rerun::external::re_log_encoding::{CrateVersion, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::scenario::Scenario;

/// The application id of every recording.
pub const APP_ID: &str = "ngpc_testbed";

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

/// Opens a recording stream for a scenario.
pub fn open(sc: &Scenario, sink: &Sink) -> anyhow::Result<Recording> {
    // Enabled whatever the RERUN environment variable says: a recording asked for is written.
    let b = RecordingStreamBuilder::new(APP_ID)
        .recording_id(recording_id(sc))
        .enabled(true);
    let (rec, file) = match sink {
        Sink::File(p) => {
            // rerun's own file sink logs write errors and carries on; this one keeps the first
            // and reports it when the recording is closed.
            let file = RrdFile::create(p)?;
            let rec = b.buffered()?;
            rec.set_sink(Box::new(RrdSink(file.clone())));
            (rec, Some(file))
        }
        Sink::Connect(None) => (b.connect_grpc()?, None),
        Sink::Connect(Some(url)) => (b.connect_grpc_opts(url.clone())?, None),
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
        crate::output::atomic::sync(&file).map_err(|e| fail(e.to_string()))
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
