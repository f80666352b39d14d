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
//! grid step); a test checks it against an RK4 integration. [`scenario`] holds the tables'
//! promise against a scenario's own plants (`ngpc tune --scenario`).

use nalgebra::DMatrix;

pub mod arm;
pub mod scenario;

use ngpc_sim::control::{GainError, Gains};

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
    /// The gains `k_0 … k_{ρ-1}` at its T, as [`Gains::new`] (and `ngpc gains`) computes
    /// them: exact, rounded once (scaling the table's T = 1 gains by `T^-(ρ-i)` in `f64` would
    /// flush a tiny one to 0). A T the gains refuse, which [`choose`] never offers, falls back
    /// to that scaling.
    pub fn gains_at_horizon(&self) -> Vec<f64> {
        let rho = self.shape.rho;
        match Gains::new(rho, self.shape.order, self.horizon_s) {
            Ok(g) => g.k,
            Err(_) => self
                .shape
                .k
                .iter()
                .enumerate()
                .map(|(i, k)| k * self.horizon_s.powi(-((rho - i) as i32)))
                .collect(),
        }
    }
}

/// Why [`choose`] found no answer it can stand by.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TuneError {
    /// ρ or r out of range.
    #[error(transparent)]
    Gains(#[from] GainError),
    /// The settling time asks for a predictive time T whose gains [`Gains::new`] refuses (the
    /// check `ngpc gains --horizon T` makes): they do not fit an `f64`.
    #[error(
        "the 2 % settling time {} s gives T = {} s for rho = {rho}, \
         r = {order}, whose gains do not fit an f64 (`ngpc gains` refuses that T); for \
         rho = {rho}, r = {order} the settling time must be within {} and {} s",
        ngpc_sim::input::Num(*settling_s),
        ngpc_sim::input::Sig::new(*horizon_s),
        ngpc_sim::input::Sig::new(settling_range_s.0),
        ngpc_sim::input::Sig::new(settling_range_s.1)
    )]
    Horizon {
        /// Relative degree.
        rho: usize,
        /// Control order.
        order: usize,
        /// The settling time asked for, in s.
        settling_s: f64,
        /// The predictive time it gives, in s.
        horizon_s: f64,
        /// Why the gains at that T are refused.
        reason: GainError,
        /// The settling times, in s, whose T the gains of this (ρ, r) accept (0.1 % inside).
        settling_range_s: (f64, f64),
    },
}

/// The (r, T) meeting `overshoot ≤ overshoot_max_pct` and `settling ≤ settling_s`: for each r
/// whose overshoot meets the bound, the largest T that meets the settling time; best first =
/// the smallest stiffness gain `k_0` at that T (the least control effort and noise gain for
/// the same settling), then the smaller overshoot. Every T offered is one whose gains
/// [`Gains::new`] accepts (as `ngpc gains` would); a settling time that gives another is
/// [`TuneError::Horizon`], with the settling times that would do.
pub fn choose(
    rho: usize,
    max_order: usize,
    overshoot_max_pct: f64,
    settling_s: f64,
) -> Result<Vec<Choice>, TuneError> {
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
    for c in &out {
        if let Err(reason) = Gains::new(rho, c.shape.order, c.horizon_s) {
            let (lo, hi) = accepted_horizons_s(rho, c.shape.order);
            let per_t = c.shape.settling_per_t;
            return Err(TuneError::Horizon {
                rho,
                order: c.shape.order,
                settling_s,
                horizon_s: c.horizon_s,
                reason,
                settling_range_s: (per_t * lo * 1.001, (per_t * hi * 0.999).min(f64::MAX)),
            });
        }
    }
    let k0 = |c: &Choice| c.shape.k[0] * c.horizon_s.powi(-(rho as i32));
    out.sort_by(|a, b| {
        k0(a)
            .total_cmp(&k0(b))
            .then(a.shape.overshoot_pct.total_cmp(&b.shape.overshoot_pct))
    });
    Ok(out)
}

/// The smallest and the largest predictive time T, in s, whose gains [`Gains::new`] accepts
/// for (ρ, r), found by bisection on log T (to 1e-4 of a decade) between T = 1 s, which it
/// accepts (the tables are computed there), and the ends of the positive `f64`s (subnormal
/// ones included).
pub fn accepted_horizons_s(rho: usize, order: usize) -> (f64, f64) {
    let ok = |log_t: f64| Gains::new(rho, order, 10f64.powf(log_t)).is_ok();
    // From the accepted log T = 0 towards `far`: the last accepted point.
    let edge = |far: f64| {
        let (mut good, mut bad) = (0.0, far);
        if ok(bad) {
            return bad;
        }
        while (bad - good).abs() > 1e-4 {
            let mid = 0.5 * (good + bad);
            if ok(mid) { good = mid } else { bad = mid }
        }
        good
    };
    (
        10f64.powf(edge(f64::from_bits(1).log10())),
        10f64.powf(edge(f64::MAX.log10())),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_horizons_the_gains_accept_are_one_interval_with_the_ends_found() {
        for (rho, order) in [(1, 0), (2, 0), (2, 8), (4, 3), (8, 16)] {
            let (lo, hi) = accepted_horizons_s(rho, order);
            let ok = |t: f64| Gains::new(rho, order, t).is_ok();
            assert!(ok(lo) && ok(hi), "rho {rho} r {order}: [{lo:e}, {hi:e}]");
            assert!(
                !ok(lo / 1.01) && !ok(hi * 1.01),
                "rho {rho} r {order}: [{lo:e}, {hi:e}]"
            );
            // Every T between, on a grid of 1/50 of the span in log T, is accepted too.
            let (a, b) = (lo.log10(), hi.log10());
            for i in 0..=50 {
                let t = 10f64.powf(a + (b - a) * i as f64 / 50.0).clamp(lo, hi);
                assert!(ok(t), "rho {rho} r {order}: T = {t:e} refused inside");
            }
        }
    }
}
