//! How far long work is: a bar on stderr, only on a terminal (indicatif draws nothing into a
//! pipe or a file), its rates in the house's significant digits.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use ngpc_testbed::input::Sig;

/// A bar's style: `template` in indicatif's syntax, with `{rate}`, the items a second to three
/// significant digits (`344/s`, not `344.214/s`).
pub fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = write!(w, "{}/s", Sig::digits(s.per_sec(), 3).trim());
        })
}

/// A bar is drawn once the work has gone on this long (s): shorter work shows none.
pub const SHOW_AFTER_S: f64 = 1.0;

/// How often the bar reads the process's simulation meter (s).
const POLL_S: f64 = 0.1;

/// The simulated time done of that planned (`ngpc_testbed::progress`), shown while the work
/// runs: nothing for the first [`SHOW_AFTER_S`], nothing off a terminal, cleared at the end.
pub struct Simulated {
    /// Dropped to stop the watcher: it wakes at once, not at its next poll.
    stop: Option<mpsc::Sender<()>>,
    worker: Option<std::thread::JoinHandle<()>>,
}

/// `work` run with its simulated time shown ([`Simulated`]; `what` names it: `runs`,
/// `measured`), the bar cleared before its result is returned.
pub fn during<T>(what: &'static str, work: impl FnOnce() -> T) -> T {
    let bar = Simulated::start(what);
    let out = work();
    drop(bar);
    out
}

impl Simulated {
    /// Resets the meter and starts watching it; `what` names the work (`runs`, `measured`).
    fn start(what: &'static str) -> Self {
        ngpc_testbed::progress::reset();
        let (stop, stopped) = mpsc::channel();
        let worker = std::thread::Builder::new()
            .name("progress".into())
            .spawn(move || watch(what, &stopped))
            .ok();
        Self {
            stop: Some(stop),
            worker,
        }
    }
}

impl Drop for Simulated {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

fn watch(what: &str, stopped: &mpsc::Receiver<()>) {
    let started = Instant::now();
    let bar = ProgressBar::hidden();
    let mut shown = false;
    // Until the sender is dropped (the work is done), every POLL_S.
    while let Err(mpsc::RecvTimeoutError::Timeout) =
        stopped.recv_timeout(Duration::from_secs_f64(POLL_S))
    {
        let (done, planned) = ngpc_testbed::progress::snapshot();
        if !shown && started.elapsed().as_secs_f64() >= SHOW_AFTER_S && planned > 0.0 {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            bar.set_style(style(&format!(
                "{{bar:40}} {{msg}} simulated ({what}), ETA {{eta}}"
            )));
            shown = true;
        }
        // In ms of simulated time, so that ETA and the fraction are indicatif's own.
        bar.set_length((planned * 1e3) as u64);
        bar.set_position((done.min(planned) * 1e3) as u64);
        bar.set_message(format!(
            "{} of {} s",
            Sig::digits(done.min(planned), 3).trim(),
            Sig::digits(planned, 3).trim()
        ));
    }
    bar.finish_and_clear();
}
