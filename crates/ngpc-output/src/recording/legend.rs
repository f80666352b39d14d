//! Where a recording's plots put their legends and ranges: which signals each plot draws for
//! which run, and the extent of their data, gathered while the rows are logged.

use super::scene::Rows;
use crate::RunDesc;
use crate::style::DISTURBANCE_RANGE_FROM;
use ngpc_core::model::SliderOutput;
use ngpc_sim::naming::Naming;
use ngpc_sim::signals::Signal;

/// The three plots: their titles and signals (the output's plot shows the position, or the
/// velocity for a velocity-output model, with the reference; titled after the output, a
/// formula model's first state). Some signals are drawn for some runs only, so that a
/// comparison's legends stay small: see [`Drawn`].
pub(super) fn plots(naming: &Naming) -> [(String, &'static [Signal]); 3] {
    [
        (
            naming.output_plot_title(),
            match naming.output() {
                SliderOutput::Velocity => &[Signal::Velocity, Signal::Reference],
                SliderOutput::Position => &[Signal::Position, Signal::Reference],
            },
        ),
        (
            "disturbance: estimate and true lumped".to_owned(),
            &[
                Signal::DisturbanceEstimate,
                Signal::TrueLumpedDisturbance,
                Signal::LoadForce,
            ],
        ),
        (
            "control effort".to_owned(),
            &[Signal::UApplied, Signal::UCommanded],
        ),
    ]
}

/// Which runs a plot draws a signal for: the reference and the load once (every run of a
/// recording shares them), the commanded effort only for the runs whose limit cut it (elsewhere it is the applied
/// one), every other signal for every run that has it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Drawn {
    All,
    FirstRun,
    Saturated,
}

fn drawn(s: Signal) -> Drawn {
    match s {
        // The load profile is the scenario's: the same for every run.
        Signal::Reference | Signal::LoadForce => Drawn::FirstRun,
        Signal::UCommanded => Drawn::Saturated,
        _ => Drawn::All,
    }
}

/// Buckets of an [`Envelope`] at most (their width doubles when time outgrows them).
const ENVELOPE_BUCKETS: usize = 256;

/// The range of a plot's values in each bucket of time, every run together.
#[derive(Clone, Debug, Default)]
pub struct Envelope {
    width_s: f64,
    t_end: f64,
    /// (lowest, highest) per bucket; (∞, −∞) where it has no value.
    buckets: Vec<(f64, f64)>,
}

impl Envelope {
    fn add(&mut self, t: f64, v: f64, period_s: f64) {
        if !(t.is_finite() && v.is_finite() && t >= 0.0) {
            return;
        }
        if self.width_s <= 0.0 {
            self.width_s = (period_s * 8.0).max(1e-9);
        }
        let mut i = (t / self.width_s) as usize;
        while i >= ENVELOPE_BUCKETS {
            let merged = self
                .buckets
                .chunks(2)
                .map(|c| {
                    c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, b| {
                        (a.0.min(b.0), a.1.max(b.1))
                    })
                })
                .collect();
            self.buckets = merged;
            self.width_s *= 2.0;
            i = (t / self.width_s) as usize;
        }
        if self.buckets.len() <= i {
            self.buckets
                .resize(i + 1, (f64::INFINITY, f64::NEG_INFINITY));
        }
        let b = &mut self.buckets[i];
        *b = (b.0.min(v), b.1.max(v));
        self.t_end = self.t_end.max(t);
    }

    /// The lowest and highest value from time `from_s` on (`None`: no value).
    pub fn range_from(&self, from_s: f64) -> Option<(f64, f64)> {
        let (lo, hi) = self
            .buckets
            .iter()
            .enumerate()
            .filter(|(i, _)| (*i as f64 + 1.0) * self.width_s > from_s)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, (_, b)| {
                (a.0.min(b.0), a.1.max(b.1))
            });
        (lo <= hi).then_some((lo, hi))
    }

    /// The corner of the plot (time 0…end across, `y` up) whose quarter-box the data crosses
    /// least: where the legend hides the least. Ties go right-bottom, right-top, left-bottom,
    /// left-top.
    pub fn emptiest_corner(&self, y: (f64, f64)) -> Corner {
        let span = (y.1 - y.0).max(f64::MIN_POSITIVE);
        let corners = [
            Corner::RightBottom,
            Corner::RightTop,
            Corner::LeftBottom,
            Corner::LeftTop,
        ];
        let score = |c: Corner| {
            let (right, top) = match c {
                Corner::RightBottom => (true, false),
                Corner::RightTop => (true, true),
                Corner::LeftBottom => (false, false),
                Corner::LeftTop => (false, true),
            };
            let (t0, t1) = if right {
                (0.6 * self.t_end, self.t_end)
            } else {
                (0.0, 0.4 * self.t_end)
            };
            let (y0, y1) = if top {
                (y.1 - 0.45 * span, y.1)
            } else {
                (y.0, y.0 + 0.45 * span)
            };
            self.buckets
                .iter()
                .enumerate()
                .filter(|(i, b)| {
                    let (a, z) = (*i as f64 * self.width_s, (*i as f64 + 1.0) * self.width_s);
                    b.0 <= b.1 && z > t0 && a < t1 && b.1.min(y.1) >= y0 && b.0.max(y.0) <= y1
                })
                .count()
        };
        let mut best = corners[0];
        for c in corners {
            if score(c) < score(best) {
                best = c;
            }
        }
        best
    }
}

/// A plot's corner (where rerun puts its legend).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Corner {
    LeftTop,
    RightTop,
    LeftBottom,
    RightBottom,
}

/// Where each plot's data lies, gathered as the rows are logged: for the legends' corners and
/// the disturbance plot's range; and which runs' effort the limit cut.
#[derive(Clone, Debug, Default)]
pub struct Extents {
    /// One per plot of [`plots`], in order.
    pub plots: [Envelope; 3],
    /// The runs (by index) whose commanded effort differed from the applied one.
    pub saturated: std::collections::BTreeSet<usize>,
}

impl Extents {
    pub(super) fn add(&mut self, rows: &Rows<'_>, naming: &Naming) {
        let t = rows.col(Signal::Time);
        if rows
            .col(Signal::UCommanded)
            .iter()
            .zip(rows.col(Signal::UApplied))
            .any(|(c, a)| c != a)
        {
            self.saturated.insert(rows.index);
        }
        let saturated = self.saturated.contains(&rows.index);
        for (env, (_, signals)) in self.plots.iter_mut().zip(plots(naming)) {
            for s in signals {
                // The reference is the same for every run: each run's adds nothing new.
                if !s.present(&rows.info) || (drawn(*s) == Drawn::Saturated && !saturated) {
                    continue;
                }
                for (t, v) in t.iter().zip(rows.col(*s)) {
                    env.add(*t, *v, rows.period_s);
                }
            }
        }
    }

    /// Whether the plots draw `s` of `run`, `first` the recording's first run.
    pub(super) fn draws(&self, s: Signal, run: &RunDesc, first: &RunDesc) -> bool {
        match drawn(s) {
            Drawn::All => true,
            Drawn::FirstRun => run.index == first.index,
            Drawn::Saturated => self.saturated.contains(&run.index),
        }
    }

    /// The disturbance plot's range: its data from [`DISTURBANCE_RANGE_FROM`] of the run on,
    /// padded by 10 % (at least 1 mN).
    pub fn disturbance_range(&self) -> Option<(f64, f64)> {
        let env = &self.plots[1];
        let (lo, hi) = env.range_from(DISTURBANCE_RANGE_FROM * env.t_end)?;
        let pad = (0.1 * (hi - lo)).max(1e-3);
        Some((lo - pad, hi + pad))
    }

    /// Each plot's legend corner.
    pub fn legend_corners(&self) -> [Corner; 3] {
        let mut out = [Corner::RightBottom; 3];
        for (k, env) in self.plots.iter().enumerate() {
            let y = if k == 1 {
                self.disturbance_range()
            } else {
                env.range_from(0.0)
            };
            if let Some(y) = y {
                out[k] = env.emptiest_corner(y);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_envelope_keeps_the_extremes_in_few_buckets() {
        let mut e = Envelope::default();
        let n = 100_000;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..n {
            let t = k as f64 * 1e-3;
            let v = (3.0 * t).sin() * (-0.01 * t).exp();
            lo = lo.min(v);
            hi = hi.max(v);
            e.add(t, v, 1e-3);
        }
        assert!(e.buckets.len() <= ENVELOPE_BUCKETS, "{}", e.buckets.len());
        assert_eq!(e.range_from(0.0), Some((lo, hi)));
        // From half-way on: within the late data's bounds (bucket-aligned, so no tighter
        // than the data from one bucket earlier).
        let (a, b) = e.range_from(50.0).unwrap();
        assert!(a > lo && b < hi && b > 0.5, "{a} {b}");
    }

    #[test]
    fn the_legend_goes_where_the_data_is_not() {
        // A step response settles at the top: the bottom right is empty.
        let mut step = Envelope::default();
        // A decay from the top left to the bottom right: the top right is empty.
        let mut decay = Envelope::default();
        // A rise to the top right from the bottom left: the top left is empty.
        let mut ramp = Envelope::default();
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            step.add(t, 1.0 - (-5.0 * t).exp(), 1e-3);
            decay.add(t, (-0.5 * t).exp(), 1e-3);
            ramp.add(t, t * t, 1e-3);
        }
        assert_eq!(step.emptiest_corner((0.0, 1.0)), Corner::RightBottom);
        assert_eq!(decay.emptiest_corner((0.0, 1.0)), Corner::RightTop);
        assert_eq!(ramp.emptiest_corner((0.0, 100.0)), Corner::LeftTop);
    }
}
