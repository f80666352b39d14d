//! The physics step against the plant's stiffness: a spring too stiff for the step makes both
//! plants' integrators unstable, and the engine then ends "ok" with nonsense (a carriage pinned
//! at an end stop while its velocity reads −400 m/s). Checked per plant before anything runs.
//!
//! The stiffness is the spring's slope at its steepest over the travel: the Duffing force
//! `f1·x + f3·x³` has slope `k_eff = f1 + 3·f3·x_max²`, with `x_max` the largest |x| the carriage
//! can reach (its joint limits; without them the reference's span and the start). Damping
//! `c` (and a damper's cubic `c3` at the velocity limit, `c + 3·c3·v_max²`) enters the same
//! stability conditions. A model written as formulas is not checked: its force law is any
//! expression, and a bound over its Jacobian needs the states' ranges, which it does not declare.

use crate::input::Num;
use crate::model::ModelSpec;
use crate::plant::PlantKind;

use super::{MIN_STEP_S, Scenario, ScenarioError};

/// The engine's stable bound on ω·h for an undamped spring with one solver iteration (the
/// default): its step is symplectic Euler (the testbed's spring, damping and actuator forces
/// computed from the step's start, the velocity updated, then the position from the new
/// velocity), stable for ω·h < 2. Measured with rapier, not assumed
/// (`tests/it/stiff_and_outputs.rs`: a free 1 kg carriage on the body-locked slide, no
/// friction, 1 ms step, bisected to 1e-4): bounded to ω·h = 1.9999, growing beyond. With n > 1
/// solver iterations the undamped spring grows at every step (see [`engine_stable`]).
pub const ENGINE_OMEGA_H: f64 = 2.0;

/// The model plant's bound on ω·h, RK4's stability bound on the real axis (|R(−2.7853)| = 1,
/// a heavily damped mode; on the imaginary axis, an undamped spring, it is 2√2 ≈ 2.83): the
/// smaller of the two, so an undamped spring keeps a margin (near 2.83 RK4 is stable but damps
/// the oscillation by tens of percent a period). The check also evaluates RK4's amplification
/// at the model's eigenvalues, so a damper alone is held to c·h/m ≤ 2.785 as well.
pub const RK4_OMEGA_H: f64 = 2.7853;

/// The mechanics the step must resolve: mass, stiffest spring slope and damping.
#[derive(Clone, Copy, Debug)]
struct Stiffness {
    mass_kg: f64,
    k_n_m: f64,
    c_ns_m: f64,
    f1: f64,
    f3: f64,
    x_max_m: f64,
    x_from: &'static str,
}

impl Stiffness {
    /// ω = √(k_eff/m), rad/s.
    fn omega(&self) -> f64 {
        (self.k_n_m / self.mass_kg).sqrt()
    }
}

/// Whether the engine's step `h` is stable for `s` with `n` solver iterations. Each iteration
/// (substep) holds the step's forces, so the position advances by `h·v0 + β·h²·a` with
/// `β = (n+1)/(2n)` (β = 1: symplectic Euler). In (x, h·v) the step's matrix has trace
/// `2 − β·w² − γ` and determinant `1 − γ + (1−β)·w²` (w = ω·h, γ = c·h/m); its roots stay in the
/// unit circle while `w² < n·(4 − 2γ)` (no root through −1) and the determinant is at most 1:
/// with n > 1 only damping `γ >= (1−β)·w²` keeps the iterations from adding energy. Measured
/// with rapier at n = 2 (undamped, from 0.1 mm to 10 mm): 3706 steps at ω·h = 0.1, 157 at 0.5,
/// 44 at 1, where a growth of √det a step predicts 3689, 152 and 41; at n = 4, 2481 at 0.1
/// (2461 predicted).
fn engine_stable(s: &Stiffness, h: f64, n: f64) -> bool {
    let w2 = s.k_n_m / s.mass_kg * h * h;
    let gamma = s.c_ns_m / s.mass_kg * h;
    let beta = (n + 1.0) / (2.0 * n);
    let det = 1.0 - gamma + (1.0 - beta) * w2;
    w2 < n * (4.0 - 2.0 * gamma) && (-1.0..=1.0).contains(&det)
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
fn rk4_stable(s: &Stiffness, h: f64) -> bool {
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
fn largest_stable(h: f64, stable: impl Fn(f64) -> bool) -> f64 {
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

/// `h` rounded down to two significant digits (a step to suggest).
fn round_down(h: f64) -> f64 {
    crate::input::floor_sig(h, 2)
}

/// What to do instead: the step to use, or — where no step the file may have (at least
/// [`MIN_STEP_S`]) holds the spring — one solver iteration on the engine, or a softer plant.
fn suggestion(h_max: f64, plant: PlantKind, n: f64) -> String {
    if h_max >= MIN_STEP_S {
        format!("use timing.step_s <= {} s", Num(h_max))
    } else if plant == PlantKind::Engine && n > 1.0 {
        format!(
            "no step of at least {} s holds it with {n} solver iterations: use [plant] \
             solver_iterations = 1 (symplectic Euler, stable to ω·h = {ENGINE_OMEGA_H})",
            Num(MIN_STEP_S)
        )
    } else {
        format!(
            "no step of at least {} s holds it: a softer spring or a heavier carriage",
            Num(MIN_STEP_S)
        )
    }
}

impl Scenario {
    /// The plant's mechanics for the check, `None` for a model written as formulas (see the
    /// module's documentation) or one with neither spring nor damping.
    fn stiffness(&self) -> Option<Stiffness> {
        if matches!(self.true_model, ModelSpec::Formula(_)) {
            return None;
        }
        let m = &self.true_model;
        let mass_kg = m.slider().mass_kg();
        let (f1, f3) = (
            m.get("f1_n_m").unwrap_or(0.0),
            m.get("f3_n_m3").unwrap_or(0.0),
        );
        let s = &self.slider;
        let (x_max_m, x_from) = if s.lower_m.is_finite() && s.upper_m.is_finite() {
            (s.lower_m.abs().max(s.upper_m.abs()), "the joint limits")
        } else {
            let n = 1000;
            let span = (0..=n)
                .map(|i| {
                    self.reference
                        .sample(self.duration_s * i as f64 / n as f64)
                        .d[0]
                        .abs()
                })
                .fold(self.initial_position_m.abs(), f64::max);
            (span, "the reference's span and the start (no joint limits)")
        };
        let k_n_m = f1 + 3.0 * f3 * x_max_m * x_max_m;
        let v = s.velocity_limit_m_s;
        let c3 = m.get("damping3_ns3_m3").unwrap_or(0.0);
        let c_ns_m = m.get("damping_ns_m").unwrap_or(0.0)
            + if v.is_finite() { 3.0 * c3 * v * v } else { 0.0 };
        (mass_kg > 0.0 && (k_n_m > 0.0 || c_ns_m > 0.0)).then_some(Stiffness {
            mass_kg,
            k_n_m: k_n_m.max(0.0),
            c_ns_m: c_ns_m.max(0.0),
            f1,
            f3,
            x_max_m,
            x_from,
        })
    }

    /// The physics step against the plant's stiffness on `plant`: refused (naming
    /// `timing.step_s` at its line, ω·h against the bound, and the step to use) where the
    /// step's integrator is unstable for the spring at its stiffest over the travel and the
    /// damping — the engine's symplectic Euler ([`ENGINE_OMEGA_H`]), the model plant's RK4
    /// ([`RK4_OMEGA_H`]). Not checked with `[timing] check_step = false`.
    pub fn check_step(&self, plant: PlantKind) -> Result<(), ScenarioError> {
        let Some(s) = self.stiffness().filter(|_| self.step_check) else {
            return Ok(());
        };
        let h = self.step_s;
        let n = self.solver_iterations.max(1) as f64;
        let (stable, scheme): (Box<dyn Fn(f64) -> bool>, String) = match plant {
            PlantKind::Engine if n > 1.0 => (
                Box::new(move |h| engine_stable(&s, h, n)),
                format!(
                    "with {n} solver iterations the engine's step adds energy to a spring unless \
                     the damping outweighs it, c·h/m >= (n−1)/(2n)·(ω·h)²; with 1 iteration, \
                     symplectic Euler, it is stable to ω·h = {ENGINE_OMEGA_H} undamped"
                ),
            ),
            PlantKind::Engine => (
                Box::new(move |h| engine_stable(&s, h, n)),
                format!(
                    "the engine's step, symplectic Euler with the spring and damping as forces, \
                     is stable to ω·h = {ENGINE_OMEGA_H} undamped (measured)"
                ),
            ),
            PlantKind::Model => (
                Box::new(move |h| s.omega() * h <= RK4_OMEGA_H && rk4_stable(&s, h)),
                format!(
                    "the model plant's RK4 is held to ω·h <= {RK4_OMEGA_H}, its stability \
                     bound on the real axis (2.83 on the imaginary one)"
                ),
            ),
        };
        if stable(h) {
            return Ok(());
        }
        let limit = largest_stable(h, &stable);
        let h_max = if limit > 0.0 { round_down(limit) } else { 0.0 };
        // The measure of the step that crosses the bound: ω·h for a spring, c·h/m for a
        // damper alone.
        let (what, rate) = if s.k_n_m > 0.0 {
            ("ω·h", s.omega())
        } else {
            ("c·h/m", s.c_ns_m / s.mass_kg)
        };
        let damping = if s.c_ns_m > 0.0 {
            format!(" for this spring with damping c = {} N*s/m", Num(s.c_ns_m))
        } else {
            String::new()
        };
        Err(ScenarioError::Value {
            file: self.source.clone(),
            line: self.step_line,
            key: "timing.step_s".into(),
            value: Num(h).to_string(),
            allowed: format!(
                "{} s is too coarse for this plant on the {plant}: {what} = {:.3} > {:.3}{damping} \
                 ({scheme}); ω = √(k_eff/m) = {:.4e} rad/s, k_eff = f1 + 3·f3·x_max² = {} + 3·{}·{}² \
                 = {:.4e} N/m over the travel |x| <= {} m ({}), m = {} kg; {}",
                Num(h),
                rate * h,
                rate * limit,
                s.omega(),
                Num(s.f1),
                Num(s.f3),
                Num(s.x_max_m),
                s.k_n_m,
                Num(s.x_max_m),
                s.x_from,
                Num(s.mass_kg),
                suggestion(h_max, plant, n),
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spring(k: f64, c: f64) -> Stiffness {
        Stiffness {
            mass_kg: 1.0,
            k_n_m: k,
            c_ns_m: c,
            f1: k,
            f3: 0.0,
            x_max_m: 0.5,
            x_from: "",
        }
    }

    #[test]
    fn symplectic_euler_is_stable_to_omega_h_2() {
        let s = spring(1e6, 0.0);
        let h = largest_stable(0.1, |h| engine_stable(&s, h, 1.0));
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
        let s = spring(1e4, 0.0);
        assert!(
            !engine_stable(&s, 1e-6, 2.0),
            "undamped: energy added at every step"
        );
        let d = spring(1e4, 5.0);
        let h = largest_stable(0.1, |h| engine_stable(&d, h, 2.0));
        assert!((h - 5.0 / (0.25 * 1e4)).abs() < 1e-9, "{h}");
        assert!(suggestion(0.0, PlantKind::Engine, 2.0).contains("solver_iterations = 1"));
    }

    #[test]
    fn suggested_steps_round_down() {
        assert_eq!(round_down(0.011_37), 0.011);
        assert!(round_down(0.099_9) <= 0.099_9);
    }
}
