//! One slider in a rapier world and its step: the testbed's forces before the world steps, the
//! actuator's states and the truths after it, and the faults a finite state does not show.

use rapier3d_f64::prelude::*;

use super::config::{EngineConfig, GRAVITY_M_S2};
use super::contact::{Contacts, contact_forces};
use crate::plant::actuator::Actuator;
use crate::plant::interface::{StateVector, Truth};
use crate::plant::rk4;
use crate::plant::urdf::Support;
use ngpc_core::model::{ControlAffineModel, MAX_STATE, SliderDynamics, SliderOutput};

/// How far the engine may let the carriage past a joint limit before the run fails, in m
/// (a held limit overshoots by the step's motion; far beyond it the solution has exploded).
pub const LIMIT_TOLERANCE_M: f64 = 0.01;

/// How far the position's change over a step may differ from what the velocity the engine
/// reports after it explains, `|x1 − x0 − h·v1|`, before the run is `diverged`, in m (default
/// 0.01 m, the end stops' own tolerance [`LIMIT_TOLERANCE_M`]). Free, the step is symplectic
/// Euler (`x1 = x0 + h·v1` to rounding: at most 2.8e-17 m over every shipped scenario,
/// `tests/it/stiff_and_outputs.rs`); a contact moves the position without the velocity by its
/// penetration correction, and a carriage pushed against an end stop reports the step's push
/// `h·F/m` as velocity while it stands. Measured (1 kg, pushed into the upper stop): joint-locked
/// at 1 ms, 1.2 mm with 50 N and 2.2 mm hitting it at 3 m/s; body-locked with 50 N at 10 ms,
/// 5.5 mm.
/// The stiff plant (f1 = 1e6 N/m, f3 = 1e9 N/m³ at 50 ms) pinned at its end stop
/// reports −400 m/s: 19.5 m.
pub const CONSISTENCY_TOLERANCE_M: f64 = 0.01;

/// How far the body-locked carriage may leave its axis (laterally or vertically off its rest)
/// before it is a fault, m.
const OFF_AXIS_TOLERANCE_M: f64 = 1e-3;

/// What a step in progress started from (set before the world steps, read after it).
#[derive(Clone, Copy)]
pub(super) struct Pending {
    /// The state at the step's start.
    start: StateVector,
    /// The net force the testbed added along the axis, N.
    force_n: f64,
    /// The actuator's force on the carriage, N.
    actuator_n: f64,
    /// The actuator command after the velocity limit, N.
    command_n: f64,
    /// The load profile's force, N.
    load_n: f64,
}

/// One slider in a rapier world (its rail, carriage and joint), with the testbed's state of it.
pub(super) struct Slider {
    pub(super) cfg: EngineConfig,
    pub(super) model: Box<dyn SliderDynamics>,
    pub(super) nominal: Box<dyn SliderDynamics>,
    pub(super) actuator: Actuator,
    /// State dimension of the model, and its actuator states `x[2..n]` (integrated by the
    /// testbed, not the engine).
    pub(super) n: usize,
    pub(super) actuator_state: [f64; MAX_STATE],
    pub(super) slider: RigidBodyHandle,
    pub(super) rail_colliders: Vec<ColliderHandle>,
    pub(super) slider_colliders: Vec<ColliderHandle>,
    /// The rail's extent along the axis where the travel is unlimited (in joint coordinates).
    pub(super) rail_span: Option<(f64, f64)>,
    /// The body-locked carriage's offset across its axis at rest (after the settle).
    pub(super) rest_across: Option<Vector>,
    /// The joint origin in the world, and the slide axis and up direction in the world.
    pub(super) origin: Vector,
    pub(super) axis: Vector,
    pub(super) up: Vector,
    pub(super) u: f64,
    pub(super) command_n: f64,
    pub(super) steps: u64,
    pub(super) truth: Truth,
    pub(super) pending: Option<Pending>,
    /// The largest `|x1 − x0 − h·v1|` of the steps so far, m.
    pub(super) max_mismatch_m: f64,
    /// The first step whose velocity disagreed with its motion beyond
    /// [`CONSISTENCY_TOLERANCE_M`], as a fault.
    pub(super) inconsistent: Option<String>,
    /// The first step that ended where the spring is too stiff for the step (the
    /// configuration's stiff-step guard), as a fault.
    pub(super) too_stiff: Option<String>,
}

impl Slider {
    /// The carriage's contact pairs with the rail, and the directions the forces are read in.
    pub(super) fn contacts(&self) -> Contacts<'_> {
        Contacts {
            rail: &self.rail_colliders,
            carriage: &self.slider_colliders,
            step_s: self.cfg.step_s,
            axis: self.axis,
            up: self.up,
        }
    }

    pub(super) fn has_load(&self) -> bool {
        !self.cfg.load.is_empty()
    }

    pub(super) fn time_s(&self) -> f64 {
        self.steps as f64 * self.cfg.step_s
    }

    pub(super) fn measure(&self, world: &PhysicsWorld) -> StateVector {
        let b = &world.bodies[self.slider];
        let mut x = self.actuator_state;
        x[0] = (b.translation() - self.origin).dot(self.axis);
        x[1] = b.linvel().dot(self.axis);
        StateVector::new(&x[..self.n])
    }

    pub(super) fn command(&mut self, u: f64) -> f64 {
        let (f, applied) = self.actuator.apply(u);
        self.command_n = f;
        self.u = applied;
        applied
    }

    /// Before the world steps: the forces of this step, from the state at its start.
    pub(super) fn pre_step(&mut self, world: &mut PhysicsWorld) {
        let m = self.measure(world);
        let x = m.state();
        let command_n = self.actuator.within_velocity_limit(
            m.velocity_m_s(),
            self.command_n,
            self.cfg.spec.velocity_limit_m_s,
        );
        let act = self.model.actuator_force_n(x, command_n);
        let load = if self.cfg.load.is_empty() {
            0.0
        } else {
            self.cfg.load.at(self.time_s())
        };
        let force = self.model.carriage_force_n(x, act) + load;
        let body = &mut world.bodies[self.slider];
        body.reset_forces(false);
        body.add_force(self.axis * force, false);
        self.pending = Some(Pending {
            start: m,
            force_n: force,
            actuator_n: act,
            command_n,
            load_n: load,
        });
    }

    /// After the world stepped: the actuator's own states, and the truths of the step.
    pub(super) fn post_step(&mut self, world: &PhysicsWorld) {
        let p = self.pending.take().expect("pre_step before post_step");
        let m = p.start;
        let x = m.state();
        self.steps += 1;
        self.advance_actuator(x, p.command_n);
        let after = self.measure(world);
        let h = self.cfg.step_s;
        self.check_consistency(&m, &after);
        if self.too_stiff.is_none()
            && let Some(g) = &self.cfg.stiff_guard
        {
            self.too_stiff = g.check(after.position_m());
        }
        let a = (after.velocity_m_s() - m.velocity_m_s()) / h;
        // The output's ρ-th derivative: ∇(L_f^{ρ-1} h)·ẋ of the true model along the engine's
        // motion over the step (its measured acceleration, the actuator's own rates).
        let n = self.n;
        let mut xdot = [0.0; MAX_STATE];
        xdot[0] = m.velocity_m_s();
        xdot[1] = a;
        if n > 2 {
            self.model.actuator_rates(x, p.command_n, &mut xdot[2..n]);
        }
        let mut grad = [0.0; MAX_STATE];
        self.model.observer_gradient(x, &mut grad[..n]);
        let y_rho: f64 = grad[..n].iter().zip(&xdot[..n]).map(|(g, v)| g * v).sum();
        let (friction, normal) = if self.cfg.spec.support == Support::Contact {
            contact_forces(world, &self.contacts())
        } else {
            // The joint's friction: what the motion shows beyond the applied and gravity forces.
            let m_kg = self.model.mass_kg();
            let g = m_kg * self.cfg.spec.gravity_along_axis_m_s2(GRAVITY_M_S2);
            (m_kg * a - p.force_n - g, f64::NAN)
        };
        self.truth = Truth {
            actuator_force_n: p.actuator_n,
            friction_force_n: friction,
            normal_force_n: normal,
            load_force_n: p.load_n,
            lumped_disturbance_n: self.nominal.lumped_disturbance(x, y_rho, self.u),
        };
    }

    /// The velocity after the step against the position's change over it (the first
    /// disagreement beyond [`CONSISTENCY_TOLERANCE_M`] is kept as a fault).
    fn check_consistency(&mut self, before: &StateVector, after: &StateVector) {
        let h = self.cfg.step_s;
        let (x0, x1, v1) = (
            before.position_m(),
            after.position_m(),
            after.velocity_m_s(),
        );
        let mismatch = (x1 - x0 - h * v1).abs();
        // NaN compares false: a non-finite state is the loop's own fault.
        if mismatch > self.max_mismatch_m {
            self.max_mismatch_m = mismatch;
        }
        if mismatch > CONSISTENCY_TOLERANCE_M && self.inconsistent.is_none() {
            self.inconsistent = Some(format!(
                "the engine reports v = {v1:.4e} m/s at x = {x1:.4} m, but the carriage moved at \
                 {:.4e} m/s over the step (from x = {x0:.4} m in {h} s): {mismatch:.3e} m of \
                 motion the velocity does not explain, more than {CONSISTENCY_TOLERANCE_M} m; \
                 the engine's solution is not consistent (a spring too stiff or a push too \
                 strong for the step?)",
                (x1 - x0) / h
            ));
        }
    }

    /// The largest `|x1 − x0 − h·v1|` so far, m.
    pub(super) fn max_mismatch_m(&self) -> f64 {
        self.max_mismatch_m
    }

    /// Advances the actuator's own states `x[2..n]` over one step by RK4, with the carriage's
    /// position and velocity held at the step's start (the lag does not depend on them).
    fn advance_actuator(&mut self, x: &[f64], command_n: f64) {
        let n = self.n;
        if n <= 2 {
            return;
        }
        let mut s = [0.0; MAX_STATE];
        s[..n].copy_from_slice(x);
        let next = rk4::step(&s, 2..n, 0.0, self.cfg.step_s, |_, st| {
            let mut k = [0.0; MAX_STATE];
            self.model.actuator_rates(&st[..n], command_n, &mut k[2..n]);
            k
        });
        self.actuator_state[2..n].copy_from_slice(&next[2..n]);
    }

    pub(super) fn fault(&self, world: &PhysicsWorld) -> Option<String> {
        if let Some(f) = self.too_stiff.as_ref().or(self.inconsistent.as_ref()) {
            return Some(f.clone());
        }
        let d = world.bodies[self.slider].translation() - self.origin;
        let x = d.dot(self.axis);
        if let Some(rest) = self.rest_across {
            let off = (d - self.axis * x - rest).length();
            if off > OFF_AXIS_TOLERANCE_M {
                return Some(format!(
                    "the carriage is {off:.4} m off its axis (more than {OFF_AXIS_TOLERANCE_M} m \
                     across it from where it rested; the engine's solution exploded)"
                ));
            }
        }
        if let Some((lo, hi)) = self.rail_span {
            let half = self.cfg.spec.carriage_extent_m()[0] / 2.0;
            if x + half < lo || x - half > hi {
                return Some(format!(
                    "the carriage is at x = {x:.4} m, off the rail (it spans [{lo:.3}, {hi:.3}] m \
                     along the axis; the joint has no <limit>)"
                ));
            }
        }
        let (lo, hi) = (self.cfg.spec.lower_m, self.cfg.spec.upper_m);
        let tol = LIMIT_TOLERANCE_M;
        (x < lo - tol || x > hi + tol).then(|| {
            format!(
                "the carriage is at x = {x:.4} m, outside its joint limits [{lo}, {hi}] m by \
                 more than {tol} m (the engine's solution exploded)"
            )
        })
    }

    pub(super) fn output(&self) -> SliderOutput {
        self.model.output()
    }

    pub(super) fn force_state(&self) -> Option<usize> {
        self.model.force_state()
    }

    pub(super) fn truth(&self) -> Truth {
        self.truth
    }
}
