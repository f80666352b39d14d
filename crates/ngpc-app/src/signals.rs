//! SIGINT and SIGTERM for a process that runs jobs: the first stops the runs at their next tick
//! (the job finishes its outputs); a second stops the process at once.

use std::io::Write as _;
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;

use ngpc_study::run::{Interrupt, signal_name};

/// Installs the handlers (once per process) and returns the token they set. The handler itself
/// only sets the token; a thread of its own counts the signals. A second one while the first
/// is being handled stops the process at once: every temporary file is removed first (and a
/// commit in progress put back, [`ngpc_output::atomic::undo_all_and_hold`]), then it exits with
/// 128 + the second signal's number (130 for SIGINT, 143 for SIGTERM).
pub fn catch() -> std::io::Result<Interrupt> {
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
    Ok(Interrupt::shared(which))
}
