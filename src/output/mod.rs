//! What a run leaves behind: the Rerun recording and blueprint, and pictures without a viewer.

pub mod plot;
pub mod recording;
