//! SIGINT and SIGTERM, caught: the runs stop at their next tick and the job finishes its outputs.

use std::io::Write as _;
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;

/// SIGINT and SIGTERM, caught: the loop stops at its next tick and the job finishes its
/// outputs. A second one while the first is being handled stops the process at once: every
/// temporary file is removed first (and a commit in progress put back,
/// [`ngpc_output::atomic::undo_all_and_hold`]), then it exits with 128 + the second
/// signal's number (130 for SIGINT, 143 for SIGTERM).
#[derive(Clone, Debug)]
pub struct Interrupt(Arc<AtomicUsize>);

impl Interrupt {
    /// Installs the handlers (once per process): the handler itself only sets the token; a
    /// thread of its own counts the signals and does the second one's clean-up (removing
    /// files is not for a signal handler).
    pub fn install() -> std::io::Result<Self> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let which = Arc::new(AtomicUsize::new(0));
        for sig in [SIGINT, SIGTERM] {
            signal_hook::flag::register_usize(sig, which.clone(), sig as usize)?;
        }
        let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
        std::thread::Builder::new()
            .name("ngpc-signals".into())
            .spawn(move || {
                let mut seen = 0;
                for sig in signals.forever() {
                    seen += 1;
                    if seen >= 2 {
                        ngpc_output::atomic::undo_all_and_hold();
                        // Not `eprintln!`: a panic on a closed stderr would skip the exit.
                        let _ = writeln!(
                            std::io::stderr(),
                            "ngpc: a second {}: stopped at once, its temporary files removed",
                            signal_name(sig)
                        );
                        // SAFETY: `_exit` ends the process without running anything more; the
                        // other threads' files were removed above and none can make another.
                        unsafe { libc::_exit(128 + sig) };
                    }
                }
            })?;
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
