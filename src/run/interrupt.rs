//! SIGINT and SIGTERM, caught: the runs stop at their next tick and the job finishes its outputs.

use std::sync::Arc;
use std::sync::atomic::AtomicUsize;

/// SIGINT and SIGTERM, caught: the loop stops at its next tick and the job finishes its
/// outputs. A second SIGINT while the first is being handled exits at once (status 130).
#[derive(Clone, Debug)]
pub struct Interrupt(Arc<AtomicUsize>);

impl Interrupt {
    /// Installs the handlers (once per process).
    pub fn install() -> std::io::Result<Self> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let which = Arc::new(AtomicUsize::new(0));
        let armed = Arc::new(std::sync::atomic::AtomicBool::new(false));
        for sig in [SIGINT, SIGTERM] {
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, armed.clone())?;
            signal_hook::flag::register(sig, armed.clone())?;
            signal_hook::flag::register_usize(sig, which.clone(), sig as usize)?;
        }
        Ok(Self(which))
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

/// The signal's name.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}
