//! The physics step against the plant's stiffness: a spring too stiff for the step makes both
//! plants' integrators unstable, and the engine then ends "ok" with nonsense (a carriage pinned
//! at an end stop while its velocity reads −400 m/s). Checked per plant before anything runs,
//! and per step as the run goes ([`StiffGuard`], built here, checked by the plants).
//!
//! The stiffness is the spring's slope at its steepest over the travel the run can reach: the
//! Duffing force `f1·x + f3·x³` has slope `k_eff = f1 + 3·f3·x_max²`. `x_max` is the smallest
//! real bound on |x|: where the spring alone outweighs every force that can push the carriage
//! (`|f1·x + f3·x³|` above the effort limit plus the loads and gravity along the axis), or the
//! joint limits, whichever is nearer, and never less than the start; with neither (no effort
//! limit, no joint limits) the reference's span and the start. The first is a static bound: a
//! carriage thrown at full effort overshoots it, and a run that reaches a stiffer state than
//! the check assumed is ended `diverged` by the plant at that step, with the step to use.
//! Damping `c` (and a damper's cubic `c3` at the velocity limit, `c + 3·c3·v_max²`) enters the
//! same stability conditions. A model written as formulas is not checked: its force law is any
//! expression, and a bound over its Jacobian needs the states' ranges, which it does not
//! declare.

use ngpc_core::model::ModelSpec;
use ngpc_sim::input::Num;
use ngpc_sim::plant::PlantKind;
use ngpc_sim::plant::load::Load;
use ngpc_sim::plant::stiff_guard::{Integrator, Mechanics, StiffGuard, step_to_use};

pub use ngpc_sim::plant::stiff_guard::{ENGINE_OMEGA_H, RK4_OMEGA_H};

use super::{MIN_STEP_S, Scenario, ScenarioError};

/// The mechanics the step must resolve: mass, stiffest spring slope and damping, and where the
/// travel bound came from.
#[derive(Clone, Debug)]
struct Stiffness {
    mech: Mechanics,
    f1: f64,
    f3: f64,
    x_max_m: f64,
    x_from: String,
}

/// The largest |force| a load can reach, N (each part's peak; their sum bounds the profile).
fn load_peak_n(l: &Load) -> f64 {
    match l {
        Load::Step { force_n, .. } | Load::Ramp { force_n, .. } => force_n.abs(),
        Load::Sine { amplitude_n, .. } => amplitude_n.abs(),
        Load::Table { forces_n, .. } => forces_n.iter().fold(0.0, |a, f| a.max(f.abs())),
    }
}

/// The |x| beyond which the spring's force `f1·x + f3·x³` outweighs `force_n` for good (the
/// largest root; ∞ where the spring never does: no cubic and no positive linear term).
pub(super) fn spring_reach_m(f1: f64, f3: f64, force_n: f64) -> f64 {
    if !force_n.is_finite() {
        return f64::INFINITY;
    }
    if f3 <= 0.0 {
        return if f3 == 0.0 && f1 > 0.0 {
            force_n / f1
        } else {
            f64::INFINITY
        };
    }
    // Increasing beyond x_c = √(−f1/(3·f3)) (0 for f1 >= 0), where it is below 0 <= F.
    let spring = |x: f64| f1 * x + f3 * x * x * x;
    let mut lo = (-f1 / (3.0 * f3)).max(0.0).sqrt();
    let mut hi = lo.max(1e-9);
    while spring(hi) < force_n && hi < 1e300 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if spring(mid) < force_n {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    hi
}

/// The farthest |x| a carriage at rest at `x0` can be thrown to by a force of at most
/// `force_n` against the spring `f1·x + f3·x³` on its first excursion: the largest root of
/// `V(X) − V(x0) = F·(X + |x0|)`, `V = f1·x²/2 + f3·x⁴/4` the spring's energy (the work of F
/// over a path of at most X + |x0| pays for it). ∞ without a cubic term.
pub(super) fn throw_reach_m(f1: f64, f3: f64, force_n: f64, x0: f64) -> f64 {
    if !(f3 > 0.0 && force_n.is_finite()) {
        return f64::INFINITY;
    }
    let v = |x: f64| 0.5 * f1 * x * x + 0.25 * f3 * x.powi(4);
    let a = x0.abs();
    let phi = |x: f64| v(x) - v(a) - force_n * (x + a);
    // Convex beyond x_c = √(−f1/(3·f3)): from there on one root at most.
    let mut lo = a.max((-f1 / (3.0 * f3)).max(0.0).sqrt());
    if phi(lo) > 0.0 {
        return lo;
    }
    let mut hi = lo.max(1e-9);
    while phi(hi) <= 0.0 && hi < 1e300 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if phi(mid) <= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    hi
}

/// What to do instead: the step to use, or — where no step the file may have (at least
/// [`MIN_STEP_S`]) holds the spring — one solver iteration on the engine, or a softer plant.
fn suggestion(h_max: f64, plant: PlantKind, n: usize) -> String {
    if h_max >= MIN_STEP_S {
        format!("use timing.step_s <= {} s", Num(h_max))
    } else if plant == PlantKind::Engine && n > 1 {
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
    /// The largest force that can push the carriage along its axis, N: the effort limit, the
    /// loads' peaks and gravity along the axis; and the joint limits' larger |x| (∞ for none).
    fn push_and_limits(&self, mass_kg: f64) -> (f64, f64, f64, f64) {
        let s = &self.slider;
        let loads: f64 = self.load.parts.iter().map(load_peak_n).sum();
        let gravity =
            (mass_kg * s.gravity_along_axis_m_s2(ngpc_sim::plant::engine::GRAVITY_M_S2)).abs();
        let limits = if s.lower_m.is_finite() && s.upper_m.is_finite() {
            s.lower_m.abs().max(s.upper_m.abs())
        } else {
            f64::INFINITY
        };
        (s.effort_limit_n + loads + gravity, loads, gravity, limits)
    }

    /// The travel the run can reach for a spring `f1·x + f3·x³` on a carriage of `mass_kg`:
    /// `(x_max, what bounded it)` (see the module's documentation).
    fn travel(&self, f1: f64, f3: f64, mass_kg: f64) -> (f64, String) {
        let s = &self.slider;
        let start = self.initial_position_m.abs();
        let (push, loads, gravity, limits) = self.push_and_limits(mass_kg);
        let reach = spring_reach_m(f1, f3, push);
        let forces = {
            let mut f = format!("the effort limit {} N", Num(s.effort_limit_n));
            if loads > 0.0 {
                f += &format!(" + the loads' peak {} N", Num(loads));
            }
            if gravity > 0.0 {
                f += &format!(" + gravity along the axis {} N", Num(gravity));
            }
            f
        };
        let (x, from) = if reach <= limits && reach.is_finite() {
            let beyond = if limits.is_finite() {
                format!("; the joint limits, {} m, are further", Num(limits))
            } else {
                String::new()
            };
            (
                reach,
                format!(
                    "bounded by the forces: beyond it |f1·x + f3·x³| exceeds {forces}, and the \
                     spring alone stops the carriage{beyond}"
                ),
            )
        } else if limits.is_finite() {
            let nearer = if reach.is_finite() {
                format!(
                    "; the spring outweighs {forces} only at {} m",
                    Num(ngpc_sim::input::floor_sig(reach, 3))
                )
            } else {
                String::new()
            };
            (limits, format!("bounded by the joint limits{nearer}"))
        } else {
            let n = 1000;
            let span = (0..=n)
                .map(|i| {
                    self.reference
                        .sample(self.duration_s * i as f64 / n as f64)
                        .d[0]
                        .abs()
                })
                .fold(start, f64::max);
            (
                span,
                "the reference's span and the start (no joint limits, no effort limit)".into(),
            )
        };
        if start > x {
            return (start, format!("the start, beyond the travel {from}"));
        }
        (x, from)
    }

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
        let (x_max_m, x_from) = self.travel(f1, f3, mass_kg);
        // A softening spring (f3 < 0) is steepest at x = 0.
        let k_n_m = f1 + 3.0 * f3.max(0.0) * x_max_m * x_max_m;
        let v = self.slider.velocity_limit_m_s;
        let c3 = m.get("damping3_ns3_m3").unwrap_or(0.0);
        let c_ns_m = m.get("damping_ns_m").unwrap_or(0.0)
            + if v.is_finite() { 3.0 * c3 * v * v } else { 0.0 };
        (mass_kg > 0.0 && (k_n_m > 0.0 || c_ns_m > 0.0)).then(|| Stiffness {
            mech: Mechanics {
                mass_kg,
                k_n_m: k_n_m.max(0.0),
                c_ns_m: c_ns_m.max(0.0),
            },
            f1,
            f3,
            x_max_m,
            x_from,
        })
    }

    /// The integrator of `plant` in this scenario.
    fn integrator(&self, plant: PlantKind) -> Integrator {
        match plant {
            PlantKind::Engine => Integrator::Engine {
                iterations: self.solver_iterations.max(1),
            },
            PlantKind::Model => Integrator::Rk4,
        }
    }

    /// The run-time stiff-step guard of `plant` ([`StiffGuard`]): `None` with
    /// `[timing] check_step = false`, for a model written as formulas, and for a spring whose
    /// slope does not grow with the travel (f3 <= 0).
    pub fn stiff_guard(&self, plant: PlantKind) -> Option<StiffGuard> {
        let s = self.stiffness().filter(|_| self.step_check)?;
        let (push, _, _, limits) = self.push_and_limits(s.mech.mass_kg);
        let thrown = throw_reach_m(s.f1, s.f3, push, self.initial_position_m).min(limits);
        StiffGuard::new(
            self.integrator(plant),
            s.mech.mass_kg,
            s.mech.c_ns_m,
            [s.f1, s.f3],
            self.step_s,
            if thrown.is_finite() { thrown } else { 0.0 }.max(s.x_max_m),
        )
    }

    /// The physics step against the plant's stiffness on `plant`: refused (naming
    /// `timing.step_s` at its line, ω·h against the bound, the travel and what bounded it, and
    /// the step to use) where the step's integrator is unstable for the spring at its stiffest
    /// over the travel the run can reach and the damping — the engine's symplectic Euler
    /// ([`ENGINE_OMEGA_H`]), the model plant's RK4 ([`RK4_OMEGA_H`]). Not checked with
    /// `[timing] check_step = false`.
    pub fn check_step(&self, plant: PlantKind) -> Result<(), ScenarioError> {
        let Some(s) = self.stiffness().filter(|_| self.step_check) else {
            return Ok(());
        };
        let h = self.step_s;
        let integrator = self.integrator(plant);
        let stable = |h: f64| integrator.stable(&s.mech, h);
        if stable(h) {
            return Ok(());
        }
        let limit = ngpc_sim::plant::stiff_guard::largest_stable(h, stable);
        let h_max = step_to_use(integrator, &s.mech, h);
        // The measure of the step that crosses the bound: ω·h for a spring, c·h/m for a
        // damper alone.
        let m = &s.mech;
        let (what, rate) = if m.k_n_m > 0.0 {
            ("ω·h", m.omega())
        } else {
            ("c·h/m", m.c_ns_m / m.mass_kg)
        };
        let damping = if m.c_ns_m > 0.0 {
            format!(" for this spring with damping c = {} N*s/m", Num(m.c_ns_m))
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
                 ({}); ω = √(k_eff/m) = {:.4e} rad/s, k_eff = f1 + 3·f3·x_max² = {} + 3·{}·{}² \
                 = {:.4e} N/m over the travel |x| <= {} m ({}), m = {} kg; {}",
                Num(h),
                rate * h,
                rate * limit,
                integrator.scheme(),
                m.omega(),
                Num(s.f1),
                Num(s.f3),
                Num(ngpc_sim::input::floor_sig(s.x_max_m, 4)),
                m.k_n_m,
                Num(ngpc_sim::input::floor_sig(s.x_max_m, 4)),
                s.x_from,
                Num(m.mass_kg),
                suggestion(h_max, plant, self.solver_iterations.max(1)),
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spring_s_reach_is_where_it_outweighs_the_force() {
        // The paper's spring against 1000 N: 100·x + 5e5·x³ = 1000 at x = 0.12549 m.
        let x = spring_reach_m(100.0, 5e5, 1000.0);
        assert!((100.0 * x + 5e5 * x * x * x - 1000.0).abs() < 1e-9, "{x}");
        assert!((x - 0.1255).abs() < 1e-3, "{x}");
        // Linear: F/k; no spring, or a softening one: no bound.
        assert_eq!(spring_reach_m(100.0, 0.0, 50.0), 0.5);
        assert_eq!(spring_reach_m(0.0, 0.0, 50.0), f64::INFINITY);
        assert_eq!(spring_reach_m(100.0, -1.0, 50.0), f64::INFINITY);
        // A negative linear term (a double well): the outer root.
        let x = spring_reach_m(-100.0, 1e4, 10.0);
        assert!(
            (-100.0 * x + 1e4 * x * x * x - 10.0).abs() < 1e-9 && x > 0.1,
            "{x}"
        );
    }

    #[test]
    fn a_carriage_thrown_from_rest_overshoots_the_static_reach() {
        // Linear: a step force F on a spring k from rest reaches 2F/k, twice the static F/k.
        let x = throw_reach_m(100.0, 1e-30, 50.0, 0.0);
        assert!((x - 1.0).abs() < 1e-6, "{x}");
        // Cubic: f3·X⁴/4 = F·X, X = (4F/f3)^(1/3), 4^(1/3) times the static (F/f3)^(1/3).
        let x = throw_reach_m(0.0, 5e5, 1000.0, 0.0);
        assert!((x - (4.0 * 1000.0 / 5e5_f64).cbrt()).abs() < 1e-12, "{x}");
        // From a start at x0 the path back through 0 counts.
        let x = throw_reach_m(100.0, 1e-30, 50.0, 0.2);
        assert!(
            (50.0 * (x * x - 0.04) - 50.0 * (x + 0.2)).abs() < 1e-6,
            "{x}"
        );
    }

    #[test]
    fn suggestions_name_one_iteration_where_no_step_holds_several() {
        assert!(suggestion(0.0, PlantKind::Engine, 2).contains("solver_iterations = 1"));
        assert!(suggestion(1e-3, PlantKind::Engine, 1).contains("use timing.step_s <= 0.001 s"));
    }
}
