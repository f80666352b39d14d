//! Rerun recordings of runs: every signal a run has (the table in [`ngpc_sim::signals`]) as a
//! time series on the `sim_time` timeline, a 3D view of the rail, the carriage and the spring,
//! and a blueprint that opens on the 3D view beside linked plots. Samples are sent in columns,
//! never one `log` per sample: while the runs run, [`Streamer`] hands batches of rows to a
//! recorder thread, so recording never feeds back into the loop and costs it little more than
//! a copy of its rows.

mod blueprint;
mod file;
mod legend;
mod output;
mod scene;
mod stream;

pub use crate::style::DISTURBANCE_RANGE_FROM;
pub use crate::{BATCH_ROWS, RunDesc};
pub use blueprint::send_arm_blueprint;
pub use file::{
    APP_ID, Connection, DEFAULT_CONNECT_TIMEOUT_S, Recording, Sink, Viewer, Waited, connect, open,
    open_id, recording_id, verify,
};
pub use output::{RecordingOutput, ViewerSlot};
pub use scene::{FRAME_PERIOD_S, TIMELINE, entity_path};
pub use stream::{LogFn, StreamSink, Streamer, markdown, series};

/// The style every time series starts from: min–max aggregation where a pixel holds several
/// samples, so that a step (a load switched on, a reference stepped) reads as a vertical edge at
/// every zoom. Rerun's default averages a pixel's samples, and with the recording's repeated
/// values dropped (lossless, see `scene::kept_samples`) it drew a step at 2.5 s as a ramp from
/// about 2.1 s.
pub fn series_style() -> rerun::SeriesLines {
    rerun::SeriesLines::new().with_aggregation_policy(rerun::components::AggregationPolicy::MinMax)
}
