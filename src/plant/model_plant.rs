//! The model plant: the Duffing equation with its own (true) parameters, integrated by RK4 at a
//! fixed step, with an optional constant unknown force and ideal Coulomb friction with stiction.
//!
//! # The stick/slip rule
//!
//! Friction is `−b0·sign(ẋ)` while sliding. When the velocity crosses zero inside a step, the
//! crossing time is located (bisection on the RK4 solution) and the slider stops there. At
//! rest, the net applied force `F = kt·u + b_const − f1·x − f3·x³` is compared with `b0`: if
//! `|F| ≤ b0` the slider sticks (friction `−F`, velocity exactly 0) for the rest of the step,
//! otherwise it breaks away in the direction of `F` with friction `−b0·sign(F)`. Break-away is
//! decided at the start of each step and after each stop.

use super::{Measurement, Plant, PlantKind, Truth};
use crate::model::DuffingParams;

/// Configuration of a [`ModelPlant`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelPlantConfig {
    /// The plant's true parameters.
    pub params: DuffingParams,
    /// The nominal parameters against which the true lumped disturbance is reported.
    pub nominal: DuffingParams,
    /// Integration step in s.
    pub step_s: f64,
    /// A constant unknown force in N.
    pub constant_force_n: f64,
    /// Coulomb friction level b0 in N (0 for none).
    pub coulomb_n: f64,
    /// Actuator force limit in N (infinite for none).
    pub effort_limit_n: f64,
    /// Initial position in m.
    pub initial_position_m: f64,
    /// Initial velocity in m/s.
    pub initial_velocity_m_s: f64,
}

impl ModelPlantConfig {
    /// A plant with the given true parameters, no disturbance, no friction, unlimited effort,
    /// starting at rest at 0, with the paper's nominal model for reporting.
    pub fn new(params: DuffingParams, step_s: f64) -> Self {
        Self {
            params,
            nominal: DuffingParams::PAPER,
            step_s,
            constant_force_n: 0.0,
            coulomb_n: 0.0,
            effort_limit_n: f64::INFINITY,
            initial_position_m: 0.0,
            initial_velocity_m_s: 0.0,
        }
    }
}

/// A state of the integrator: position, velocity and the controller's state ξ.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Aug {
    pub x: f64,
    pub v: f64,
    pub xi: f64,
}

/// What drives the plant during a step: the actuator force and ξ̇ at a state.
pub(crate) trait Drive {
    /// `(actuator force in N, applied u, dξ/dt)` at time `t` and state `s`.
    fn eval(&mut self, t: f64, s: &Aug) -> (f64, f64, f64);
    /// Whether ξ moves at all (a held force has no ξ to integrate).
    fn moves_state(&self) -> bool {
        true
    }
}

/// A constant held force (the sampled loop).
struct Held {
    force_n: f64,
    u: f64,
}

impl Drive for Held {
    #[inline]
    fn eval(&mut self, _t: f64, _s: &Aug) -> (f64, f64, f64) {
        (self.force_n, self.u, 0.0)
    }
    #[inline]
    fn moves_state(&self) -> bool {
        false
    }
}

/// The Duffing plant integrated by RK4.
#[derive(Clone, Debug)]
pub struct ModelPlant {
    cfg: ModelPlantConfig,
    s: Aug,
    t: f64,
    steps: u64,
    u: f64,
    force_n: f64,
    /// The last step's start state, actuator force and applied u.
    last: (Aug, f64, f64),
}

impl ModelPlant {
    /// Builds the plant (the configuration is validated by the caller, e.g. the scenario).
    pub fn new(cfg: ModelPlantConfig) -> Self {
        let s = Aug {
            x: cfg.initial_position_m,
            v: cfg.initial_velocity_m_s,
            xi: 0.0,
        };
        Self {
            cfg,
            s,
            t: 0.0,
            steps: 0,
            u: 0.0,
            force_n: 0.0,
            last: (s, 0.0, 0.0),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ModelPlantConfig {
        &self.cfg
    }

    /// Clamps `kt·u` to the effort limit: `(force, applied u)`.
    #[inline]
    pub fn actuate(&self, u: f64) -> (f64, f64) {
        let kt = self.cfg.params.kt_n_per_u;
        let lim = self.cfg.effort_limit_n;
        let f = (kt * u).clamp(-lim, lim);
        let applied = if f == kt * u { u } else { f / kt };
        (f, applied)
    }

    pub(crate) fn aug(&self) -> Aug {
        self.s
    }

    pub(crate) fn set_xi(&mut self, xi: f64) {
        self.s.xi = xi;
    }

    /// Net force on the slider except friction.
    #[inline]
    fn applied_force(&self, s: &Aug, force_n: f64) -> f64 {
        force_n + self.cfg.constant_force_n + self.cfg.params.internal_force_n(s.x, s.v)
    }

    /// Derivative of the augmented state with a fixed friction force.
    #[inline]
    fn deriv<D: Drive>(&self, drive: &mut D, t: f64, s: &Aug, friction: f64) -> Aug {
        let (f, _, dxi) = drive.eval(t, s);
        Aug {
            x: s.v,
            v: (self.applied_force(s, f) + friction) / self.cfg.params.mass_kg,
            xi: dxi,
        }
    }

    #[inline]
    fn rk4<D: Drive>(&self, drive: &mut D, t: f64, s: &Aug, h: f64, friction: f64) -> Aug {
        let add = |a: &Aug, k: &Aug, c: f64| Aug {
            x: a.x + c * k.x,
            v: a.v + c * k.v,
            xi: a.xi + c * k.xi,
        };
        let k1 = self.deriv(drive, t, s, friction);
        let k2 = self.deriv(drive, t + 0.5 * h, &add(s, &k1, 0.5 * h), friction);
        let k3 = self.deriv(drive, t + 0.5 * h, &add(s, &k2, 0.5 * h), friction);
        let k4 = self.deriv(drive, t + h, &add(s, &k3, h), friction);
        Aug {
            x: s.x + h / 6.0 * (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x),
            v: s.v + h / 6.0 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v),
            xi: s.xi + h / 6.0 * (k1.xi + 2.0 * k2.xi + 2.0 * k3.xi + k4.xi),
        }
    }

    /// Integrates the rigid motion with ξ while stuck: x and v frozen, ξ by RK4.
    fn rk4_stuck<D: Drive>(&self, drive: &mut D, t: f64, s: &Aug, h: f64) -> Aug {
        let rate = |d: &mut D, tt: f64, xi: f64| d.eval(tt, &Aug { xi, ..*s }).2;
        let k1 = rate(drive, t, s.xi);
        let k2 = rate(drive, t + 0.5 * h, s.xi + 0.5 * h * k1);
        let k3 = rate(drive, t + 0.5 * h, s.xi + 0.5 * h * k2);
        let k4 = rate(drive, t + h, s.xi + h * k3);
        Aug {
            xi: s.xi + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4),
            ..*s
        }
    }

    /// Advances one step of length `step_s` under `drive`, applying the stick/slip rule.
    #[inline]
    pub(crate) fn advance<D: Drive>(&mut self, drive: &mut D) {
        let h = self.cfg.step_s;
        let b0 = self.cfg.coulomb_n;
        let start = self.s;
        // The truths of this step are derived from its start on demand (`Plant::truth`).
        let (f0, u0, _) = drive.eval(self.t, &start);
        self.last = (start, f0, u0);

        let mut t = self.t;
        let mut s = start;
        let mut remaining = h;
        if b0 <= 0.0 {
            s = self.rk4(drive, t, &s, remaining, 0.0);
        } else {
            // At most a few stick/slip events per step; the last one takes the rest of it.
            for _ in 0..4 {
                if remaining <= 0.0 {
                    break;
                }
                let dir = if s.v != 0.0 {
                    s.v.signum()
                } else {
                    let (f, _, _) = drive.eval(t, &s);
                    let net = self.applied_force(&s, f);
                    if net.abs() <= b0 {
                        if drive.moves_state() {
                            s = self.rk4_stuck(drive, t, &s, remaining);
                        }
                        s.v = 0.0;
                        break;
                    }
                    net.signum()
                };
                let friction = -b0 * dir;
                let end = self.rk4(drive, t, &s, remaining, friction);
                if end.v * dir > 0.0 {
                    s = end;
                    break;
                }
                // The velocity reached zero inside the step: locate the stop by bisection.
                let (mut lo, mut hi) = (0.0, remaining);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if self.rk4(drive, t, &s, mid, friction).v * dir > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let mut stop = self.rk4(drive, t, &s, hi, friction);
                stop.v = 0.0;
                s = stop;
                t += hi;
                remaining -= hi;
            }
        }
        self.s = s;
        self.steps += 1;
        self.t = self.steps as f64 * h;
    }
}

impl Plant for ModelPlant {
    fn kind(&self) -> PlantKind {
        PlantKind::Model
    }
    fn step_s(&self) -> f64 {
        self.cfg.step_s
    }
    fn time_s(&self) -> f64 {
        self.t
    }
    #[inline]
    fn measure(&self) -> Measurement {
        Measurement {
            position_m: self.s.x,
            velocity_m_s: self.s.v,
        }
    }
    #[inline]
    fn command(&mut self, u: f64) -> f64 {
        let (f, applied) = self.actuate(u);
        self.force_n = f;
        self.u = applied;
        applied
    }
    #[inline]
    fn step(&mut self) {
        let mut held = Held {
            force_n: self.force_n,
            u: self.u,
        };
        self.advance(&mut held);
    }
    /// The truths at the start of the last step (the model plant knows its exact acceleration).
    fn truth(&self) -> Truth {
        let (start, f0, u0) = self.last;
        let b0 = self.cfg.coulomb_n;
        let friction = if b0 <= 0.0 {
            0.0
        } else if start.v != 0.0 {
            -b0 * start.v.signum()
        } else {
            let f = self.applied_force(&start, f0);
            if f.abs() <= b0 { -f } else { -b0 * f.signum() }
        };
        let a0 = (self.applied_force(&start, f0) + friction) / self.cfg.params.mass_kg;
        Truth {
            actuator_force_n: f0,
            friction_force_n: friction,
            normal_force_n: f64::NAN,
            lumped_disturbance_n: self
                .cfg
                .nominal
                .lumped_disturbance_n(start.x, start.v, a0, u0),
        }
    }
}
