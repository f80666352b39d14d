//! Metrics of a run: final and steady-state error, peak, overshoot, 2 % settling time, IAE,
//! ISE, max |u| and the final disturbance estimate.

use crate::reference::Reference;
use crate::sim::{Signal, Trace};

/// Step-response and effort metrics of one run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// Position at the end of the run, in m.
    pub final_position_m: f64,
    /// Reference minus position at the end, in m.
    pub final_error_m: f64,
    /// Mean |e| over the last 10 % of the run, in m.
    pub steady_state_error_m: f64,
    /// The position furthest in the direction of the step, in m.
    pub peak_position_m: f64,
    /// Overshoot beyond the final reference as a percentage of the step (0 if none; `None` for
    /// a reference that does not settle, or a zero step).
    pub overshoot_pct: Option<f64>,
    /// First time after which the position stays within 2 % of the step of its final value
    /// (`None` if it never settles, or the reference does not settle).
    pub settling_time_s: Option<f64>,
    /// ∫|e| dt in m·s.
    pub iae: f64,
    /// ∫e² dt in m²·s.
    pub ise: f64,
    /// max |u| over the run (commanded), in units of u (N for kt = 1).
    pub max_abs_u_n: f64,
    /// The controller's disturbance estimate at the end, in N.
    pub final_disturbance_estimate_n: Option<f64>,
}

/// Computes the metrics of `trace` for `reference`.
pub fn compute(trace: &Trace, reference: &Reference) -> Metrics {
    let t = trace.col(Signal::Time);
    let x = trace.col(Signal::Position);
    let e = trace.col(Signal::Error);
    let u = trace.col(Signal::UCommanded);
    let dt = trace.period_s;
    let n = trace.len();
    let final_position_m = trace.final_measurement.position_m;
    let r_end = reference.sample(trace.end_time_s).d[0];
    let final_error_m = r_end - final_position_m;

    let t_end = trace.end_time_s;
    let t0 = t.first().copied().unwrap_or(0.0);
    let tail_from = t0 + 0.9 * (t_end - t0);
    let tail: Vec<f64> = t.iter().zip(e).filter(|(ti, _)| **ti >= tail_from).map(|(_, ei)| ei.abs()).collect();
    let steady_state_error_m = if tail.is_empty() { final_error_m.abs() } else { tail.iter().sum::<f64>() / tail.len() as f64 };

    let y0 = x.first().copied().unwrap_or(final_position_m);
    let r_final = reference.final_value();
    let step = r_final - y0;
    let dir = if step < 0.0 { -1.0 } else { 1.0 };
    let peak_position_m = x
        .iter()
        .copied()
        .chain(std::iter::once(final_position_m))
        .fold(f64::NAN, |best, xi| if best.is_nan() || (xi - best) * dir > 0.0 { xi } else { best });

    let step_like = reference.is_step_like() && step != 0.0;
    let overshoot_pct = step_like.then(|| (((peak_position_m - r_final) * dir).max(0.0) / step.abs()) * 100.0);
    let settling_time_s = if step_like {
        let band = 0.02 * step.abs();
        if (final_position_m - r_final).abs() > band {
            None
        } else {
            // The sample after the last one outside the band.
            match (0..n).rev().find(|&k| (x[k] - r_final).abs() > band) {
                None => Some(t0),
                Some(k) if k + 1 < n => Some(t[k + 1]),
                Some(_) => Some(t_end),
            }
        }
    } else {
        None
    };

    let iae = e.iter().map(|v| v.abs()).sum::<f64>() * dt;
    let ise = e.iter().map(|v| v * v).sum::<f64>() * dt;
    let max_abs_u_n = u.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let final_disturbance_estimate_n =
        if trace.has_estimate { trace.col(Signal::DisturbanceEstimate).last().copied() } else { None };
    Metrics {
        final_position_m,
        final_error_m,
        steady_state_error_m,
        peak_position_m,
        overshoot_pct,
        settling_time_s,
        iae,
        ise,
        max_abs_u_n,
        final_disturbance_estimate_n,
    }
}
