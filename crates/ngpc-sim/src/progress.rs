//! How far this process's simulations are, for a progress bar: the simulated time the work in
//! hand plans ([`plan`]) and the simulated time the loops have done ([`snapshot`]), summed over
//! every run on every thread.
//!
//! It is one meter for the process, not a value of any run: a command resets it ([`reset`]),
//! plans what it is about to run (`ngpc run`: each run's duration; `ngpc analyze`: each
//! measured run's), and shows the fraction while its runs go on. Nothing a run computes reads
//! it, so results do not depend on it. The loops add their time every [`REPORT_EVERY_TICKS`]
//! control ticks, a relaxed atomic add (about 1/256 of an add per tick).

use std::sync::atomic::{AtomicU64, Ordering};

/// The loops add their simulated time to the meter every this many control ticks.
pub const REPORT_EVERY_TICKS: u32 = 256;

/// Simulated time planned and done, in ns.
static PLANNED_NS: AtomicU64 = AtomicU64::new(0);
static DONE_NS: AtomicU64 = AtomicU64::new(0);

fn ns(seconds: f64) -> u64 {
    if seconds.is_finite() && seconds > 0.0 {
        (seconds * 1e9).round() as u64
    } else {
        0
    }
}

/// Sets the meter to nothing planned and nothing done.
pub fn reset() {
    PLANNED_NS.store(0, Ordering::Relaxed);
    DONE_NS.store(0, Ordering::Relaxed);
}

/// Adds `seconds` of simulated time to the work planned.
pub fn plan(seconds: f64) {
    PLANNED_NS.fetch_add(ns(seconds), Ordering::Relaxed);
}

/// (done, planned) simulated time in s.
pub fn snapshot() -> (f64, f64) {
    let s = |a: &AtomicU64| a.load(Ordering::Relaxed) as f64 * 1e-9;
    (s(&DONE_NS), s(&PLANNED_NS))
}

/// A loop's share of the meter: counts its ticks and adds their time every
/// [`REPORT_EVERY_TICKS`], the rest when it is dropped.
#[derive(Debug)]
pub(crate) struct Ticker {
    period_ns: u64,
    pending: u32,
}

impl Ticker {
    /// For a loop whose control ticks are `period_s` apart.
    pub(crate) fn new(period_s: f64) -> Self {
        Self {
            period_ns: ns(period_s),
            pending: 0,
        }
    }

    /// One control tick done.
    #[inline]
    pub(crate) fn tick(&mut self) {
        self.pending += 1;
        if self.pending >= REPORT_EVERY_TICKS {
            self.flush();
        }
    }

    fn flush(&mut self) {
        DONE_NS.fetch_add(self.period_ns * u64::from(self.pending), Ordering::Relaxed);
        self.pending = 0;
    }
}

impl Drop for Ticker {
    fn drop(&mut self) {
        self.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ticker_adds_every_tick_by_the_time_it_is_dropped() {
        // The meter is the process's: other tests' runs add to it meanwhile, so only what this
        // ticker adds is checked, as a lower bound.
        let (before, _) = snapshot();
        {
            let mut t = Ticker::new(1e-3);
            for _ in 0..1000 {
                t.tick();
            }
        }
        let (after, _) = snapshot();
        assert!(after - before >= 1.0 - 1e-9, "{before} -> {after}");
    }
}
