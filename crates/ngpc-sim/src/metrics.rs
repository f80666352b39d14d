//! Metrics of a run: final and steady-state error, peak, overshoot, 2 % settling time, IAE,
//! ISE, max |u| and the final disturbance estimate. They are accumulated online, one control
//! tick at a time, so a run needs no stored trace to be scored.

use ngpc_core::reference::Reference;

/// Step-response and effort metrics of one run, on the model's output y (the position in m,
/// or the velocity in m/s for a velocity-output model such as `damper`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// The output at the end of the run, in its unit.
    pub final_output: f64,
    /// Reference minus output at the end.
    pub final_error: f64,
    /// Mean |e| over the control ticks in the last 10 % of the run.
    pub steady_state_error: f64,
    /// The output furthest in the direction of the step.
    pub peak_output: f64,
    /// Overshoot beyond the final reference as a percentage of the step (0 if none; `None` for
    /// a reference that does not settle, or a zero step).
    pub overshoot_pct: Option<f64>,
    /// The first tick after which the output stays within 2 % of the step of its final
    /// value (`None` if it is outside at the end, or the reference does not settle).
    pub settling_time_s: Option<f64>,
    /// ∫|e| dt in (unit of y)·s (rectangle rule over the ticks).
    pub iae: f64,
    /// ∫e² dt in (unit of y)²·s.
    pub ise: f64,
    /// max |u| over the run (commanded), in units of u (kt converts it to N).
    pub max_abs_u: f64,
    /// The controller's disturbance estimate at the last tick, in N (a formula model's: in
    /// d's unit).
    pub final_disturbance_estimate_n: Option<f64>,
    /// The fraction of control ticks at which the actuator's limit cut u (applied ≠ commanded).
    pub saturated_fraction: f64,
    /// The time in saturation: those ticks times the control period, in s.
    pub saturated_time_s: f64,
}

/// Accumulates [`Metrics`] tick by tick.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    t0: f64,
    period_s: f64,
    tail_from_s: f64,
    r_final: f64,
    step_like: bool,
    y0: Option<f64>,
    /// Direction of the step and the 2 % band, fixed by the first output.
    dir: f64,
    band: f64,
    n: usize,
    sum_abs_e: f64,
    sum_sq_e: f64,
    max_u: f64,
    peak: f64,
    tail_sum: f64,
    tail_n: usize,
    last_outside: Option<usize>,
    last_estimate: Option<f64>,
    saturated: usize,
}

impl MetricsAccumulator {
    /// For a run of `reference` from `t0` to `t_end` with ticks every `period_s`.
    pub fn new(reference: &Reference, t0: f64, t_end: f64, period_s: f64) -> Self {
        Self {
            t0,
            period_s,
            tail_from_s: t0 + 0.9 * (t_end - t0),
            r_final: reference.final_value(),
            step_like: reference.is_step_like(),
            y0: None,
            dir: 1.0,
            band: 0.0,
            n: 0,
            sum_abs_e: 0.0,
            sum_sq_e: 0.0,
            max_u: 0.0,
            peak: f64::NAN,
            tail_sum: 0.0,
            tail_n: 0,
            last_outside: None,
            last_estimate: None,
            saturated: 0,
        }
    }

    #[inline]
    fn dir(&self) -> f64 {
        if self.r_final - self.y0.unwrap_or(0.0) < 0.0 {
            -1.0
        } else {
            1.0
        }
    }

    /// One tick: time, output, error, commanded u, applied u, disturbance estimate.
    #[inline]
    pub fn push(
        &mut self,
        t: f64,
        y: f64,
        e: f64,
        (u, u_applied): (f64, f64),
        estimate: Option<f64>,
    ) {
        if u != u_applied {
            self.saturated += 1;
        }
        if self.y0.is_none() {
            self.y0 = Some(y);
            self.dir = self.dir();
            self.band = 0.02 * (self.r_final - y).abs();
            self.peak = y;
        }
        self.sum_abs_e += e.abs();
        self.sum_sq_e += e * e;
        self.max_u = self.max_u.max(u.abs());
        if (y - self.peak) * self.dir > 0.0 {
            self.peak = y;
        }
        if t >= self.tail_from_s {
            self.tail_sum += e.abs();
            self.tail_n += 1;
        }
        if (y - self.r_final).abs() > self.band {
            self.last_outside = Some(self.n);
        }
        if estimate.is_some() {
            self.last_estimate = estimate;
        }
        self.n += 1;
    }

    /// The metrics, given the output and reference at the end of the run.
    pub fn finish(&self, final_output: f64, final_reference: f64, end_time_s: f64) -> Metrics {
        let final_error = final_reference - final_output;
        let steady_state_error = if self.tail_n == 0 {
            final_error.abs()
        } else {
            self.tail_sum / self.tail_n as f64
        };
        let y0 = self.y0.unwrap_or(final_output);
        let step = self.r_final - y0;
        let dir = self.dir();
        let peak_output = if self.peak.is_nan() || (final_output - self.peak) * dir > 0.0 {
            final_output
        } else {
            self.peak
        };
        let step_like = self.step_like && step != 0.0;
        let overshoot_pct =
            step_like.then(|| (((peak_output - self.r_final) * dir).max(0.0) / step.abs()) * 100.0);
        let settling_time_s =
            if !step_like || (final_output - self.r_final).abs() > 0.02 * step.abs() {
                None
            } else {
                Some(match self.last_outside {
                    None => self.t0,
                    Some(k) if k + 1 < self.n => self.t0 + (k + 1) as f64 * self.period_s,
                    Some(_) => end_time_s,
                })
            };
        Metrics {
            final_output,
            final_error,
            steady_state_error,
            peak_output,
            overshoot_pct,
            settling_time_s,
            iae: self.sum_abs_e * self.period_s,
            ise: self.sum_sq_e * self.period_s,
            max_abs_u: self.max_u,
            final_disturbance_estimate_n: self.last_estimate,
            saturated_fraction: if self.n == 0 {
                0.0
            } else {
                self.saturated as f64 / self.n as f64
            },
            saturated_time_s: self.saturated as f64 * self.period_s,
        }
    }
}
