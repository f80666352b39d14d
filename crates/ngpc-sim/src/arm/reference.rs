//! A joint's reference: the slider's kinds (step, smooth step, sine), a quintic from the start
//! pose to a target, or a table.

use ngpc_core::reference::{RefSample, Reference};

/// One joint's reference, in rad (or m for a prismatic joint), with its derivatives.
#[derive(Clone, Debug, PartialEq)]
pub enum JointReference {
    /// A step, smooth step or sine as the slider's reference.
    Path(Reference),
    /// `from + (to − from)·(10τ³ − 15τ⁴ + 6τ⁵)`, τ = (t − start)/duration: zero velocity and
    /// acceleration at both ends.
    Quintic {
        /// Start value (the start pose's joint position).
        from: f64,
        /// Target.
        to: f64,
        /// When the motion starts, s.
        start_s: f64,
        /// How long it takes, s (> 0).
        duration_s: f64,
    },
    /// Points `(t, y)` joined by straight lines (ẏ_d the slope, ÿ_d 0), held before the first
    /// and after the last; times strictly increasing.
    Table {
        /// Times, s.
        t: Vec<f64>,
        /// Values.
        y: Vec<f64>,
    },
}

impl JointReference {
    /// y_d and its derivatives at `t`.
    pub fn sample(&self, t: f64) -> RefSample {
        match self {
            JointReference::Path(r) => r.sample(t),
            &JointReference::Quintic {
                from,
                to,
                start_s,
                duration_s,
            } => {
                let mut out = RefSample::default();
                let s = ((t - start_s) / duration_s).clamp(0.0, 1.0);
                let a = to - from;
                let (s2, s3) = (s * s, s * s * s);
                out.d[0] = from + a * s3 * (10.0 - 15.0 * s + 6.0 * s2);
                if s > 0.0 && s < 1.0 {
                    out.d[1] = a * 30.0 * s2 * (1.0 - s) * (1.0 - s) / duration_s;
                    out.d[2] =
                        a * 60.0 * s * (1.0 - 3.0 * s + 2.0 * s2) / (duration_s * duration_s);
                }
                out
            }
            JointReference::Table { t: ts, y } => {
                let mut out = RefSample::default();
                let k = ts.partition_point(|&x| x <= t);
                if k == 0 {
                    out.d[0] = y[0];
                } else if k == ts.len() {
                    out.d[0] = y[ts.len() - 1];
                } else {
                    let slope = (y[k] - y[k - 1]) / (ts[k] - ts[k - 1]);
                    out.d[0] = y[k - 1] + slope * (t - ts[k - 1]);
                    out.d[1] = slope;
                }
                out
            }
        }
    }

    /// The reference a step-response metric sees: its final value and whether it settles.
    pub fn for_metrics(&self) -> Reference {
        match self {
            JointReference::Path(r) => r.clone(),
            &JointReference::Quintic {
                from, to, start_s, ..
            } => Reference::Step {
                amplitude: to - from,
                time_s: start_s,
                initial: from,
            },
            JointReference::Table { y, .. } => Reference::Step {
                amplitude: y[y.len() - 1] - y[0],
                time_s: 0.0,
                initial: y[0],
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quintic's derivatives are those of its value (central differences), and it starts
    /// and ends at rest.
    #[test]
    fn the_quintic_is_smooth_and_its_derivatives_are_its_own() {
        let r = JointReference::Quintic {
            from: 0.2,
            to: -0.7,
            start_s: 0.5,
            duration_s: 1.5,
        };
        let h = 1e-5;
        for t in [0.6, 0.9, 1.25, 1.7, 1.99] {
            let (a, b, c) = (r.sample(t - h), r.sample(t), r.sample(t + h));
            assert!(
                ((c.d[0] - a.d[0]) / (2.0 * h) - b.d[1]).abs() < 1e-8,
                "ẏ at {t}"
            );
            assert!(
                ((c.d[1] - a.d[1]) / (2.0 * h) - b.d[2]).abs() < 1e-6,
                "ÿ at {t}"
            );
        }
        assert_eq!(r.sample(0.0).d[0], 0.2);
        assert!((r.sample(2.0).d[0] + 0.7).abs() < 1e-15);
        assert_eq!((r.sample(2.5).d[1], r.sample(2.5).d[2]), (0.0, 0.0));
    }

    #[test]
    fn a_table_is_joined_by_straight_lines_and_held_at_its_ends() {
        let r = JointReference::Table {
            t: vec![1.0, 2.0, 4.0],
            y: vec![0.0, 1.0, 0.0],
        };
        assert_eq!(r.sample(0.5).d[0], 0.0);
        assert_eq!(r.sample(1.5).d[0], 0.5);
        assert_eq!(r.sample(1.5).d[1], 1.0);
        assert_eq!(r.sample(3.0).d[0], 0.5);
        assert_eq!(r.sample(3.0).d[1], -0.5);
        assert_eq!(r.sample(9.0).d[0], 0.0);
    }
}
