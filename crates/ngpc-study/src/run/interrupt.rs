//! SIGINT and SIGTERM, caught: the runs stop at their next tick and the job finishes its outputs.

use std::sync::Arc;
use std::sync::atomic::AtomicUsize;

pub use crate::signal::signal_name;

/// What stops the runs: a signal's number once one is caught (the loop stops at its next tick
/// and the job finishes its outputs), 0 until then.
#[derive(Clone, Debug)]
pub struct Interrupt(Arc<AtomicUsize>);

impl Interrupt {
    /// The token `which`, shared with whatever sets it: a signal handler (the app layer's
    /// `ngpc_app::signals::catch`), or Python's Ctrl-C watch.
    pub fn shared(which: Arc<AtomicUsize>) -> Self {
        Self(which)
    }

    /// A token no signal sets (tests set it by hand).
    pub fn manual() -> Self {
        Self(Arc::new(AtomicUsize::new(0)))
    }

    /// The token the loop reads.
    pub fn token(&self) -> &AtomicUsize {
        &self.0
    }

    /// The signal caught, if one was.
    pub fn caught(&self) -> Option<i32> {
        match self.0.load(std::sync::atomic::Ordering::Relaxed) {
            0 => None,
            s => Some(s as i32),
        }
    }
}
