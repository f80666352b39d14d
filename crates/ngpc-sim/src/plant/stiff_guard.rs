//! The physics step against a spring's stiffness, as both plants' integrators see it: the
//! stability region of each integrator (the engine's symplectic Euler with n solver
//! iterations, the model plant's RK4) for `m·ẍ + c·ẋ + k·x = 0`, and the run-time side of the
//! stiff-step guard. The scenario refuses a step too coarse for the stiffest slope the run can
//! reach before anything runs (`Scenario::check_step`); a run that reaches a stiffer state
//! anyway — a Duffing spring's slope `f1 + 3·f3·x²` grows with the travel — is ended by its
//! plant's fault (the loop's `diverged`) at the first step whose local slope puts ω·h past the
//! bound, naming the step to use.

use crate::input::{Num, floor_sig};

/// The engine's stable bound on ω·h for an undamped spring with one solver iteration (the
/// default): its step is symplectic Euler (the testbed's spring, damping and actuator forces
/// computed from the step's start, the velocity updated, then the position from the new
/// velocity), stable for ω·h < 2. Measured with rapier, not assumed
/// (`tests/it/stiff_and_outputs.rs`: a free 1 kg carriage on the body-locked slide, no
/// friction, 1 ms step, bisected to 1e-4): bounded to ω·h = 1.9999, growing beyond. With n > 1
/// solver iterations the undamped spring grows at every step (see [`Integrator::stable`]).
pub const ENGINE_OMEGA_H: f64 = 2.0;

/// The model plant's bound on ω·h, RK4's stability bound on the real axis (|R(−2.7853)| = 1,
/// a heavily damped mode; on the imaginary axis, an undamped spring, it is 2√2 ≈ 2.83): the
/// smaller of the two, so an undamped spring keeps a margin (near 2.83 RK4 is stable but damps
/// the oscillation by tens of percent a period). The check also evaluates RK4's amplification
/// at the model's eigenvalues, so a damper alone is held to c·h/m ≤ 2.785 as well.
pub const RK4_OMEGA_H: f64 = 2.7853;

/// The mechanics a step must resolve: mass, spring slope and damping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mechanics {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Spring slope (stiffness), N/m.
    pub k_n_m: f64,
    /// Viscous damping, N·s/m.
    pub c_ns_m: f64,
}

impl Mechanics {
    /// ω = √(k/m), rad/s.
    pub fn omega(&self) -> f64 {
        (self.k_n_m / self.mass_kg).sqrt()
    }
}

/// The integrator a plant's step is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// The engine's step with `iterations` solver iterations (1: symplectic Euler).
    Engine {
        /// Solver iterations (substeps), at least 1.
        iterations: usize,
    },
    /// The model plant's classical RK4.
    Rk4,
}

impl Integrator {
    /// Whether a step `h` of this integrator is stable for `s`.
    ///
    /// The engine: each iteration (substep) holds the step's forces, so the position advances
    /// by `h·v0 + β·h²·a` with `β = (n+1)/(2n)` (β = 1: symplectic Euler). In (x, h·v) the
    /// step's matrix has trace `2 − β·w² − γ` and determinant `1 − γ + (1−β)·w²` (w = ω·h,
    /// γ = c·h/m); its roots stay in the unit circle while `w² < n·(4 − 2γ)` (no root through
    /// −1) and the determinant is at most 1: with n > 1 only damping `γ >= (1−β)·w²` keeps the
    /// iterations from adding energy. Measured with rapier at n = 2 (undamped, from 0.1 mm to
    /// 10 mm): 3706 steps at ω·h = 0.1, 157 at 0.5, 44 at 1, where a growth of √det a step
    /// predicts 3689, 152 and 41; at n = 4, 2481 at 0.1 (2461 predicted).
    ///
    /// RK4: ω·h ≤ [`RK4_OMEGA_H`] and |R(λh)| ≤ 1 at both eigenvalues λ.
    pub fn stable(&self, s: &Mechanics, h: f64) -> bool {
        match *self {
            Integrator::Engine { iterations } => {
                let n = iterations.max(1) as f64;
                let w2 = s.k_n_m / s.mass_kg * h * h;
                let gamma = s.c_ns_m / s.mass_kg * h;
                let beta = (n + 1.0) / (2.0 * n);
                let det = 1.0 - gamma + (1.0 - beta) * w2;
                w2 < n * (4.0 - 2.0 * gamma) && (-1.0..=1.0).contains(&det)
            }
            Integrator::Rk4 => s.omega() * h <= RK4_OMEGA_H && rk4_stable(s, h),
        }
    }

    /// One line on the integrator's bound, for messages.
    pub fn scheme(&self) -> String {
        match *self {
            Integrator::Engine { iterations } if iterations > 1 => format!(
                "with {iterations} solver iterations the engine's step adds energy to a spring \
                 unless the damping outweighs it, c·h/m >= (n−1)/(2n)·(ω·h)²; with 1 iteration, \
                 symplectic Euler, it is stable to ω·h = {ENGINE_OMEGA_H} undamped"
            ),
            Integrator::Engine { .. } => format!(
                "the engine's step, symplectic Euler with the spring and damping as forces, is \
                 stable to ω·h = {ENGINE_OMEGA_H} undamped (measured)"
            ),
            Integrator::Rk4 => format!(
                "the model plant's RK4 is held to ω·h <= {RK4_OMEGA_H}, its stability bound on \
                 the real axis (2.83 on the imaginary one)"
            ),
        }
    }
}

/// |R(z)| of classical RK4, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24, at z = (re, im).
fn rk4_gain(re: f64, im: f64) -> f64 {
    // Horner in complex arithmetic: ((((z/24 + 1/6)z + 1/2)z + 1)z + 1).
    let mul = |(a, b): (f64, f64), (c, d): (f64, f64)| (a * c - b * d, a * d + b * c);
    let mut p = (1.0 / 24.0, 0.0);
    for coef in [1.0 / 6.0, 0.5, 1.0, 1.0] {
        let q = mul(p, (re, im));
        p = (q.0 + coef, q.1);
    }
    (p.0 * p.0 + p.1 * p.1).sqrt()
}

/// Whether RK4 at step `h` is stable for `s`: |R(λh)| ≤ 1 at both eigenvalues λ of
/// m·ẍ + c·ẋ + k·x = 0.
pub fn rk4_stable(s: &Mechanics, h: f64) -> bool {
    let (a, b) = (s.c_ns_m / s.mass_kg, s.k_n_m / s.mass_kg);
    let disc = a * a / 4.0 - b;
    let roots = if disc >= 0.0 {
        [(-a / 2.0 + disc.sqrt(), 0.0), (-a / 2.0 - disc.sqrt(), 0.0)]
    } else {
        [(-a / 2.0, (-disc).sqrt()), (-a / 2.0, -(-disc).sqrt())]
    };
    roots
        .iter()
        .all(|(re, im)| rk4_gain(re * h, im * h) <= 1.0 + 1e-12)
}

/// The largest stable step below `h` (bisection; `stable` holds for small steps).
pub fn largest_stable(h: f64, stable: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (0.0, h);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The step to suggest for `s` on `integrator`, below `h`: the largest stable step rounded
/// down to two significant digits (0 where none is).
pub fn step_to_use(integrator: Integrator, s: &Mechanics, h: f64) -> f64 {
    let limit = largest_stable(h, |h| integrator.stable(s, h));
    if limit > 0.0 {
        floor_sig(limit, 2)
    } else {
        0.0
    }
}

/// The run-time side of the stiff-step guard: the travel `|x| <= x_limit_m` over which the
/// spring's local slope `f1 + 3·f3·x²` keeps the plant's step stable, and the fault a state
/// beyond it is. Only a hardening spring (f3 > 0) has one; a linear or softening spring is
/// stiffest at x = 0, which the scenario's check covers whole.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StiffGuard {
    /// The plant's integrator.
    pub integrator: Integrator,
    /// The carriage's mass, kg.
    pub mass_kg: f64,
    /// The damping the step sees, N·s/m.
    pub c_ns_m: f64,
    /// The spring's linear coefficient, N/m.
    pub f1_n_m: f64,
    /// The spring's cubic coefficient, N/m³ (> 0).
    pub f3_n_m3: f64,
    /// The physics step, s.
    pub step_s: f64,
    /// The largest slope the step holds, N/m.
    pub k_max_n_m: f64,
    /// The travel over which the slope stays below `k_max_n_m`, m.
    pub x_limit_m: f64,
    /// The farthest |x| the carriage can be thrown to from its start (the step suggested holds
    /// the spring out to there, or to the state reached if that is further), m.
    pub x_reach_m: f64,
}

impl StiffGuard {
    /// The guard for a spring `f1·x + f3·x³` with damping `c` on a carriage of `mass_kg` at
    /// step `step_s`, the carriage reaching at most `x_reach_m` (for the step it suggests);
    /// `None` where f3 <= 0 (nothing grows with the travel) or the step holds no slope at all
    /// (the scenario's check refuses that before a run).
    pub fn new(
        integrator: Integrator,
        mass_kg: f64,
        c_ns_m: f64,
        [f1_n_m, f3_n_m3]: [f64; 2],
        step_s: f64,
        x_reach_m: f64,
    ) -> Option<Self> {
        if !(f3_n_m3 > 0.0 && mass_kg > 0.0 && step_s > 0.0) {
            return None;
        }
        let mech = |k: f64| Mechanics {
            mass_kg,
            k_n_m: k,
            c_ns_m,
        };
        let stable = |k: f64| integrator.stable(&mech(k), step_s);
        let floor = f1_n_m.max(0.0);
        if !stable(floor) {
            return None;
        }
        // The stable slopes form an interval from `floor` up: bracket its end, then bisect.
        let mut hi = (floor.max(1.0)) * 2.0;
        while stable(hi) && hi < 1e300 {
            hi *= 2.0;
        }
        let mut lo = floor;
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if stable(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-12 * hi {
                break;
            }
        }
        let x_limit_m = ((lo - f1_n_m) / (3.0 * f3_n_m3)).max(0.0).sqrt();
        Some(Self {
            integrator,
            mass_kg,
            c_ns_m,
            f1_n_m,
            f3_n_m3,
            step_s,
            k_max_n_m: lo,
            x_limit_m,
            x_reach_m,
        })
    }

    /// The fault of a carriage at `x_m`, if the spring's slope there is beyond what the step
    /// holds: the state, the slope, ω·h against its bound, and the step to use.
    #[inline]
    pub fn check(&self, x_m: f64) -> Option<String> {
        // NaN compares false: a non-finite state is the loop's own fault.
        if x_m.abs() > self.x_limit_m {
            Some(self.fault(x_m))
        } else {
            None
        }
    }

    fn fault(&self, x_m: f64) -> String {
        let h = self.step_s;
        let slope = |x: f64| self.f1_n_m + 3.0 * self.f3_n_m3 * x * x;
        let k = slope(x_m);
        let local = Mechanics {
            mass_kg: self.mass_kg,
            k_n_m: k,
            c_ns_m: self.c_ns_m,
        };
        // The step for the farthest the carriage goes (this state, or where it can be thrown),
        // halved: at the bound itself the integrator's own overshoot (symplectic Euler's orbit
        // is stretched by 1/√(1 − (ω·h/2)²)) carries the carriage further still. The same
        // spring with 4·k and 2·c is the same system at half the step.
        let out_to = x_m.abs().max(self.x_reach_m);
        let far = Mechanics {
            k_n_m: 4.0 * slope(out_to),
            c_ns_m: 2.0 * self.c_ns_m,
            ..local
        };
        let use_h = step_to_use(self.integrator, &far, h);
        let step = if use_h > 0.0 {
            format!(
                "use timing.step_s <= {} s (half the step that holds the spring's slope out to \
                 |x| = {out_to:.4} m, as far as the carriage can be thrown from its start at \
                 full force, so that the integrator's own overshoot stays within the bound)",
                Num(use_h)
            )
        } else {
            "no step holds it: a softer spring or a heavier carriage".into()
        };
        format!(
            "the carriage reached x = {x_m:.4} m, where the spring's slope f1 + 3·f3·x² = {} + \
             3·{}·x² = {k:.4e} N/m makes ω·h = {:.3} at the step h = {} s, past the bound {:.3} \
             the step holds with this mass and damping ({}); the step is stable only while \
             |x| <= {:.4} m, and the integrator's solution is no longer the plant's; {step}",
            Num(self.f1_n_m),
            Num(self.f3_n_m3),
            local.omega() * h,
            Num(h),
            (self.k_max_n_m / self.mass_kg).sqrt() * h,
            self.integrator.scheme(),
            self.x_limit_m,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spring(k: f64, c: f64) -> Mechanics {
        Mechanics {
            mass_kg: 1.0,
            k_n_m: k,
            c_ns_m: c,
        }
    }

    const EULER: Integrator = Integrator::Engine { iterations: 1 };

    #[test]
    fn symplectic_euler_is_stable_to_omega_h_2() {
        let s = spring(1e6, 0.0);
        let h = largest_stable(0.1, |h| EULER.stable(&s, h));
        assert!((s.omega() * h - 2.0).abs() < 1e-9, "{}", s.omega() * h);
    }

    #[test]
    fn rk4_is_stable_to_2_sqrt_2_undamped_and_2_785_overdamped() {
        let s = spring(1e6, 0.0);
        let h = largest_stable(0.1, |h| rk4_stable(&s, h));
        assert!(
            (s.omega() * h - 2.0 * 2f64.sqrt()).abs() < 1e-6,
            "{}",
            s.omega() * h
        );
        // A pure damper: λ = −c/m on the real axis, where the bound is RK4_OMEGA_H.
        let d = spring(0.0, 1000.0);
        let h = largest_stable(0.1, |h| rk4_stable(&d, h));
        assert!((1000.0 * h - RK4_OMEGA_H).abs() < 1e-4, "{}", 1000.0 * h);
    }

    #[test]
    fn several_solver_iterations_hold_a_spring_only_with_enough_damping() {
        // β = 3/4 at n = 2: stable while c·h/m >= (ω·h)²/4 (and no flip).
        let two = Integrator::Engine { iterations: 2 };
        let s = spring(1e4, 0.0);
        assert!(
            !two.stable(&s, 1e-6),
            "undamped: energy added at every step"
        );
        let d = spring(1e4, 5.0);
        let h = largest_stable(0.1, |h| two.stable(&d, h));
        assert!((h - 5.0 / (0.25 * 1e4)).abs() < 1e-9, "{h}");
    }

    #[test]
    fn the_guard_s_travel_is_where_the_local_slope_reaches_the_bound() {
        // Undamped, 1 kg, 10 ms, symplectic Euler: k_max = (2/h)² = 4e4 N/m, so with the
        // paper's spring |x| <= √((4e4 − 100)/(3·5e5)) = 0.16310 m.
        let g = StiffGuard::new(EULER, 1.0, 0.0, [100.0, 5e5], 0.01, 0.0).unwrap();
        assert!((g.k_max_n_m - 4e4).abs() < 1e-6, "{}", g.k_max_n_m);
        let x = ((4e4 - 100.0) / 1.5e6_f64).sqrt();
        assert!((g.x_limit_m - x).abs() < 1e-9, "{}", g.x_limit_m);
        assert!(g.check(x * 0.999).is_none() && g.check(-x * 0.999).is_none());
        let f = g.check(-x * 1.01).expect("past the bound");
        // The step named holds the slope there with a factor 2: ω·h < 1 with
        // ω = √(100 + 1.5e6·x²).
        let h: f64 = f
            .split("use timing.step_s <= ")
            .nth(1)
            .and_then(|t| t.split(' ').next())
            .and_then(|t| t.parse().ok())
            .expect(&f);
        let k = 100.0 + 1.5e6 * (x * 1.01).powi(2);
        assert!(k.sqrt() * h < 1.0 && k.sqrt() * h > 0.95, "{h}: {f}");
        assert!(f.contains("x = -0.1647 m"), "{f}");
        // A linear spring's slope does not grow: no guard.
        assert!(StiffGuard::new(EULER, 1.0, 0.0, [100.0, 0.0], 0.01, 0.0).is_none());
        // The step named holds the farthest reach given, where that is beyond the state.
        let g = StiffGuard::new(EULER, 1.0, 0.0, [100.0, 5e5], 0.01, 0.25).unwrap();
        let f = g.check(0.17).unwrap();
        assert!(f.contains("out to |x| = 0.2500 m"), "{f}");
    }
}
