//! The design procedure's look-up tables (section 5, Step 2, after the paper's reference [13]):
//! for a relative degree ρ and a control order r, the step response of the nominal error
//! dynamics `e^(ρ) + k_{ρ-1}·e^(ρ-1) + … + k_0·e = 0` in units of the predictive time T —
//! overshoot, 2 % settling time and 10–90 % rise time — and the inverse: the (r, T) that meet a
//! specification.
//!
//! The gains scale as `k_i(T) = k_i(1)·T^-(ρ-i)`, so the response at T is the response at
//! T = 1 with time stretched by T: the tables are computed once, at T = 1, from the exact gains.
//! The response is the matrix exponential of the companion matrix applied to
//! `(e, ė, …) = (1, 0, …)` (exact to rounding; propagated on a grid by the exponential of one
//! grid step); a test checks it against an RK4 integration.

use nalgebra::DMatrix;

use crate::control::{GainError, Gains};

/// Grid step of the response, in units of T.
const GRID: f64 = 1e-4;

/// The step response of one (ρ, r), in units of T.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StepShape {
    /// Relative degree ρ.
    pub rho: usize,
    /// Control order r.
    pub order: usize,
    /// The gains at T = 1 s.
    pub k: Vec<f64>,
    /// Overshoot beyond the setpoint, % of the step.
    pub overshoot_pct: f64,
    /// The time after which the output stays within 2 % of the step, / T.
    pub settling_per_t: f64,
    /// From 10 % to 90 % of the step, / T.
    pub rise_per_t: f64,
}

/// The step response `y(t) = 1 − e(t)` of the error dynamics with gains `k` (T = 1), on a grid
/// of `GRID` up to `t_end`.
pub fn step_response(k: &[f64], t_end: f64) -> Vec<f64> {
    let rho = k.len();
    let mut a = DMatrix::<f64>::zeros(rho, rho);
    for i in 0..rho - 1 {
        a[(i, i + 1)] = 1.0;
    }
    for (i, ki) in k.iter().enumerate() {
        a[(rho - 1, i)] = -ki;
    }
    let step = (a * GRID).exp();
    let mut z = nalgebra::DVector::<f64>::zeros(rho);
    z[0] = 1.0;
    let n = (t_end / GRID).ceil() as usize;
    let mut y = Vec::with_capacity(n + 1);
    for _ in 0..=n {
        y.push(1.0 - z[0]);
        z = &step * z;
    }
    y
}

/// The shape of the step response of `y` (on the `GRID`).
pub fn shape_of(y: &[f64]) -> (f64, f64, f64) {
    let overshoot = (y.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v)) - 1.0).max(0.0) * 100.0;
    let settling = y
        .iter()
        .rposition(|v| (v - 1.0).abs() > 0.02)
        .map_or(0.0, |k| (k + 1) as f64 * GRID);
    let cross = |level: f64| {
        y.windows(2)
            .position(|w| w[0] < level && w[1] >= level)
            .map(|k| (k as f64 + (level - y[k]) / (y[k + 1] - y[k])) * GRID)
            .unwrap_or(f64::NAN)
    };
    (overshoot, settling, cross(0.9) - cross(0.1))
}

impl StepShape {
    /// The step response shape of (ρ, r) at T = 1; `None` where the error polynomial is not
    /// Hurwitz.
    pub fn of(rho: usize, order: usize) -> Result<Option<StepShape>, GainError> {
        let g = Gains::new(rho, order, 1.0)?;
        if !g.hurwitz {
            return Ok(None);
        }
        // Long enough for the slowest pole to decay well inside 2 %.
        let slowest = g.poles.iter().map(|p| -p[0]).fold(f64::INFINITY, f64::min);
        let t_end = (12.0 / slowest).max(1.0);
        let y = step_response(&g.k, t_end);
        let (overshoot_pct, settling_per_t, rise_per_t) = shape_of(&y);
        Ok(Some(StepShape {
            rho,
            order,
            k: g.k,
            overshoot_pct,
            settling_per_t,
            rise_per_t,
        }))
    }
}

/// The table for one ρ: every r from 0 to `max_order` whose error polynomial is Hurwitz.
pub fn table(rho: usize, max_order: usize) -> Result<Vec<StepShape>, GainError> {
    let mut out = Vec::new();
    for r in 0..=max_order {
        if let Some(s) = StepShape::of(rho, r)? {
            out.push(s);
        }
    }
    Ok(out)
}

/// A choice of (r, T) that meets a specification.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Choice {
    /// The shape of its response (in units of T).
    pub shape: StepShape,
    /// The largest predictive time that meets the settling time, in s.
    pub horizon_s: f64,
    /// Its settling time in s (= the spec) and rise time in s.
    pub settling_s: f64,
    /// Its 10–90 % rise time in s.
    pub rise_s: f64,
}

impl Choice {
    /// The gains `k_0 … k_{ρ-1}` at its T: the table's are for T = 1, and `k_i` scales as
    /// `T^-(ρ-i)`.
    pub fn gains_at_horizon(&self) -> Vec<f64> {
        let rho = self.shape.rho;
        self.shape
            .k
            .iter()
            .enumerate()
            .map(|(i, k)| k * self.horizon_s.powi(-((rho - i) as i32)))
            .collect()
    }
}

/// The (r, T) meeting `overshoot ≤ overshoot_max_pct` and `settling ≤ settling_s`: for each r
/// whose overshoot meets the bound, the largest T that meets the settling time; best first =
/// the smallest stiffness gain `k_0` at that T (the least control effort and noise gain for
/// the same settling), then the smaller overshoot.
pub fn choose(
    rho: usize,
    max_order: usize,
    overshoot_max_pct: f64,
    settling_s: f64,
) -> Result<Vec<Choice>, GainError> {
    let mut out: Vec<Choice> = table(rho, max_order)?
        .into_iter()
        .filter(|s| s.overshoot_pct <= overshoot_max_pct && s.settling_per_t > 0.0)
        .map(|s| {
            let t = settling_s / s.settling_per_t;
            Choice {
                horizon_s: t,
                settling_s,
                rise_s: s.rise_per_t * t,
                shape: s,
            }
        })
        .collect();
    let k0 = |c: &Choice| c.shape.k[0] * c.horizon_s.powi(-(rho as i32));
    out.sort_by(|a, b| {
        k0(a)
            .total_cmp(&k0(b))
            .then(a.shape.overshoot_pct.total_cmp(&b.shape.overshoot_pct))
    });
    Ok(out)
}
