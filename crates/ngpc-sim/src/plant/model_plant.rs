//! The model plant: a model family's true dynamics ([`SliderDynamics`], with the plant's own
//! parameters) integrated by RK4 at a fixed step, with gravity along the axis, an optional load
//! profile and ideal Coulomb friction with stiction.
//!
//! # The stick/slip rule
//!
//! Friction is `−b0·sign(ẋ)` while sliding. When the velocity crosses zero inside a step, the
//! crossing time is located (bisection on the RK4 solution) and the slider stops there. At
//! rest, the net force `F = F_act + load − spring(x) − damping(0)` is compared with `b0`: if
//! `|F| ≤ b0` the slider sticks (friction `−F`, velocity exactly 0) for the rest of the step
//! while the actuator's and the controller's states go on, otherwise it breaks away in the
//! direction of `F` with friction `−b0·sign(F)`. Break-away is decided at the start of each
//! step and after each stop.

use super::actuator::Actuator;
use super::interface::{ContinuousPlant, Drive, Plant, PlantKind, StateVector, Truth};
use super::load::LoadProfile;
use super::rk4;
use super::stiff_guard::StiffGuard;
use ngpc_core::model::{
    ControlAffineModel, DuffingModel, DuffingParams, MAX_STATE, ModelSpec, SliderDynamics,
};

/// Configuration of a [`ModelPlant`] of model family `M`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelPlantConfig<M> {
    /// The plant's true model.
    pub model: M,
    /// The nominal model against which the true lumped disturbance is reported.
    pub nominal: ModelSpec,
    /// Integration step in s.
    pub step_s: f64,
    /// Gravity's force on the carriage along the axis, in N (non-zero on an inclined or vertical
    /// axis), constant beside the load profile `load`.
    pub gravity_n: f64,
    /// An external load profile over time, sampled at each step's start and held over it.
    pub load: LoadProfile,
    /// Coulomb friction level b0 in N (0 for none).
    pub coulomb_n: f64,
    /// Actuator force limit in N (infinite for none).
    pub effort_limit_n: f64,
    /// Initial state in the model's layout (zeros beyond what is given).
    pub initial_state: [f64; MAX_STATE],
    /// The joint limits `[lower, upper]` in m (a hard, inelastic stop, as the engine's joint).
    pub limits_m: [f64; 2],
    /// The velocity limit in m/s: no actuator force in the direction that exceeds it (decided
    /// at each step's start; infinite for none).
    pub velocity_limit_m_s: f64,
    /// The run-time stiff-step guard: the first step that ends beyond its travel is a fault
    /// (none by default; a scenario's plant has one, `Scenario::stiff_guard`).
    pub stiff_guard: Option<StiffGuard>,
}

impl ModelPlantConfig<DuffingModel> {
    /// A Duffing plant with the given true parameters, no load, no friction, unlimited effort,
    /// starting at rest at 0, with the paper's nominal model for reporting.
    pub fn new(params: DuffingParams, step_s: f64) -> Self {
        Self::for_model(
            DuffingModel::new(params).expect("valid Duffing parameters"),
            step_s,
        )
    }
}

impl<M: SliderDynamics> ModelPlantConfig<M> {
    /// A plant of `model`, no load, no friction, unlimited effort, at rest at 0, reported
    /// against the paper's nominal model (set `nominal` for another).
    pub fn for_model(model: M, step_s: f64) -> Self {
        Self {
            model,
            nominal: ModelSpec::default(),
            step_s,
            gravity_n: 0.0,
            load: Default::default(),
            coulomb_n: 0.0,
            effort_limit_n: f64::INFINITY,
            initial_state: [0.0; MAX_STATE],
            limits_m: [f64::NEG_INFINITY, f64::INFINITY],
            velocity_limit_m_s: f64::INFINITY,
            stiff_guard: None,
        }
    }
}

/// Integrator state: the model's state `x[0..n]`, then the controller's state ξ at `x[n]`.
type Aug = [f64; MAX_STATE + 1];

/// A constant held command (the sampled loop).
struct Held {
    command_n: f64,
    u: f64,
}

impl Drive for Held {
    #[inline]
    fn eval(&mut self, _t: f64, _x: &[f64], _xi: f64) -> (f64, f64, f64) {
        (self.command_n, self.u, 0.0)
    }
    #[inline]
    fn moves_state(&self) -> bool {
        false
    }
}

/// A model family's plant integrated by RK4.
pub struct ModelPlant<M> {
    cfg: ModelPlantConfig<M>,
    nominal: Box<dyn SliderDynamics>,
    actuator: Actuator,
    n: usize,
    s: Aug,
    t: f64,
    steps: u64,
    u: f64,
    command_n: f64,
    /// The last step's start state, actuator command and applied u.
    last: (Aug, f64, f64),
    /// The load profile's force over the current step, N.
    profile_n: f64,
    /// The first step that ended where the spring is too stiff for the step, as a fault.
    too_stiff: Option<String>,
}

impl<M: SliderDynamics> ModelPlant<M> {
    /// Builds the plant (the configuration is validated by the caller, e.g. the scenario).
    pub fn new(cfg: ModelPlantConfig<M>) -> Self {
        let n = cfg.model.state_dim();
        assert_eq!(
            cfg.nominal.slider().state_dim(),
            n,
            "the nominal model ({}) must have the plant model's state layout",
            cfg.nominal.kind()
        );
        let mut s = [0.0; MAX_STATE + 1];
        s[..n].copy_from_slice(&cfg.initial_state[..n]);
        let actuator = Actuator {
            kt_n_per_u: cfg.model.kt_n_per_u(),
            effort_limit_n: cfg.effort_limit_n,
        };
        Self {
            nominal: cfg.nominal.slider(),
            actuator,
            n,
            s,
            t: 0.0,
            steps: 0,
            u: 0.0,
            command_n: 0.0,
            last: (s, 0.0, 0.0),
            profile_n: cfg.load.at(0.0),
            too_stiff: None,
            cfg,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ModelPlantConfig<M> {
        &self.cfg
    }

    /// Net force on the carriage except friction.
    #[inline]
    fn applied_force(&self, s: &[f64], command_n: f64) -> f64 {
        let m = &self.cfg.model;
        m.actuator_force_n(s, command_n)
            + self.cfg.gravity_n
            + self.profile_n
            + m.internal_force_n(s)
    }

    /// Derivative of the integrator state with a fixed friction force.
    #[inline]
    fn deriv<D: Drive + ?Sized>(&self, drive: &mut D, t: f64, s: &Aug, friction: f64) -> Aug {
        let n = self.n;
        let (f, _, dxi) = drive.eval(t, &s[..n], s[n]);
        let mut d = [0.0; MAX_STATE + 1];
        d[0] = s[1];
        d[1] = (self.applied_force(&s[..n], f) + friction) / self.cfg.model.mass_kg();
        if n > 2 {
            self.cfg.model.actuator_rates(&s[..n], f, &mut d[2..n]);
        }
        d[n] = dxi;
        d
    }

    /// One RK4 step of the model's state and ξ with a fixed friction force.
    #[inline]
    fn rk4<D: Drive + ?Sized>(&self, drive: &mut D, t: f64, s: &Aug, h: f64, friction: f64) -> Aug {
        rk4::step(s, 0..self.n + 1, t, h, |tt, st| {
            self.deriv(drive, tt, st, friction)
        })
    }

    /// While stuck: position and velocity frozen, the actuator's states (and ξ, if it moves)
    /// by RK4.
    fn rk4_stuck<D: Drive + ?Sized>(&self, drive: &mut D, t: f64, s: &Aug, h: f64) -> Aug {
        let n = self.n;
        let moves = drive.moves_state();
        if n <= 2 && !moves {
            return *s;
        }
        rk4::step(s, 2..n + 1, t, h, |tt, st| {
            let (f, _, dxi) = drive.eval(tt, &st[..n], st[n]);
            let mut k = [0.0; MAX_STATE + 1];
            if n > 2 {
                self.cfg.model.actuator_rates(&st[..n], f, &mut k[2..n]);
            }
            k[n] = if moves { dxi } else { 0.0 };
            k
        })
    }

    /// Advances one step of length `step_s` under `drive`, applying the stick/slip rule.
    #[inline]
    fn advance<D: Drive + ?Sized>(&mut self, drive: &mut D) {
        let h = self.cfg.step_s;
        let b0 = self.cfg.coulomb_n;
        let n = self.n;
        let start = self.s;
        if !self.cfg.load.is_empty() {
            self.profile_n = self.cfg.load.at(self.t);
        }
        // The truths of this step are derived from its start on demand (`Plant::truth`).
        let (f0, u0, _) = drive.eval(self.t, &start[..n], start[n]);
        self.last = (start, f0, u0);

        let mut t = self.t;
        let mut s = start;
        let mut remaining = h;
        if b0 <= 0.0 {
            s = self.rk4(drive, t, &s, remaining, 0.0);
        } else {
            // At most four stick/slip events per step (a stop, a break-away, …); a fifth in one
            // step is not resolved and the rest of that step is dropped. Sticking is decided at
            // the step's start: with a lag or the continuous loop the force changes within the
            // step, so a break-away may come up to one step late.
            for _ in 0..4 {
                if remaining <= 0.0 {
                    break;
                }
                let dir = if s[1] != 0.0 {
                    s[1].signum()
                } else {
                    let (f, _, _) = drive.eval(t, &s[..n], s[n]);
                    let net = self.applied_force(&s[..n], f);
                    if net.abs() <= b0 {
                        s = self.rk4_stuck(drive, t, &s, remaining);
                        s[1] = 0.0;
                        break;
                    }
                    net.signum()
                };
                let friction = -b0 * dir;
                let end = self.rk4(drive, t, &s, remaining, friction);
                if end[1] * dir > 0.0 {
                    s = end;
                    break;
                }
                // The velocity reached zero inside the step: locate the stop by bisection.
                let (mut lo, mut hi) = (0.0, remaining);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if self.rk4(drive, t, &s, mid, friction)[1] * dir > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let mut stop = self.rk4(drive, t, &s, hi, friction);
                stop[1] = 0.0;
                s = stop;
                t += hi;
                remaining -= hi;
            }
        }
        // The joint limits: an inelastic stop.
        let [lo, hi] = self.cfg.limits_m;
        if s[0] > hi {
            s[0] = hi;
            s[1] = s[1].min(0.0);
        } else if s[0] < lo {
            s[0] = lo;
            s[1] = s[1].max(0.0);
        }
        if self.too_stiff.is_none()
            && let Some(g) = &self.cfg.stiff_guard
        {
            self.too_stiff = g.check(s[0]);
        }
        self.s = s;
        self.steps += 1;
        self.t = self.steps as f64 * h;
    }

    /// Friction at the start of a step, and whether the carriage is stuck there.
    fn friction_at(&self, start: &Aug, command_n: f64) -> (f64, bool) {
        let b0 = self.cfg.coulomb_n;
        if b0 <= 0.0 {
            (0.0, false)
        } else if start[1] != 0.0 {
            (-b0 * start[1].signum(), false)
        } else {
            let f = self.applied_force(&start[..self.n], command_n);
            if f.abs() <= b0 {
                (-f, true)
            } else {
                (-b0 * f.signum(), false)
            }
        }
    }
}

impl<M: SliderDynamics> Plant for ModelPlant<M> {
    fn has_load(&self) -> bool {
        !self.cfg.load.is_empty()
    }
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
    fn measure(&self) -> StateVector {
        StateVector::new(&self.s[..self.n])
    }
    #[inline]
    fn command(&mut self, u: f64) -> f64 {
        let (f, applied) = self.actuator.apply(u);
        self.command_n = f;
        self.u = applied;
        applied
    }
    #[inline]
    fn step(&mut self) {
        let mut held = Held {
            command_n: self.actuator.within_velocity_limit(
                self.s[1],
                self.command_n,
                self.cfg.velocity_limit_m_s,
            ),
            u: self.u,
        };
        self.advance(&mut held);
    }
    fn output(&self) -> ngpc_core::model::SliderOutput {
        self.cfg.model.output()
    }
    fn force_state(&self) -> Option<usize> {
        self.cfg.model.force_state()
    }
    /// The truths at the start of the last step (the model plant knows its exact derivatives).
    fn truth(&self) -> Truth {
        let (start, f0, u0) = self.last;
        let n = self.n;
        let (friction, stuck) = self.friction_at(&start, f0);
        let model = &self.cfg.model;
        let mut held = Held {
            command_n: f0,
            u: u0,
        };
        let d = self.deriv(&mut held, self.t, &start, friction);
        // y^(ρ) of the true motion: ∇(L_f^{ρ-1} h)·ẋ along the true dynamics (the external
        // forces are constant while sliding); zero while stuck, when every derivative of the
        // carriage's motion is.
        let y_rho = if stuck {
            0.0
        } else {
            let mut grad = [0.0; MAX_STATE];
            model.observer_gradient(&start[..n], &mut grad[..n]);
            grad[..n].iter().zip(&d[..n]).map(|(g, v)| g * v).sum()
        };
        Truth {
            actuator_force_n: model.actuator_force_n(&start[..n], f0),
            friction_force_n: friction,
            normal_force_n: f64::NAN,
            load_force_n: self.profile_n,
            lumped_disturbance_n: self.nominal.lumped_disturbance(&start[..n], y_rho, u0),
        }
    }
    fn fault(&self) -> Option<String> {
        self.too_stiff.clone()
    }
    fn continuous(&mut self) -> Option<&mut dyn ContinuousPlant> {
        Some(self)
    }
}

impl<M: SliderDynamics> ContinuousPlant for ModelPlant<M> {
    fn actuator(&self) -> Actuator {
        self.actuator
    }
    fn velocity_limit_m_s(&self) -> f64 {
        self.cfg.velocity_limit_m_s
    }
    fn controller_state(&self) -> f64 {
        self.s[self.n]
    }
    fn set_controller_state(&mut self, xi: f64) {
        self.s[self.n] = xi;
    }
    fn step_driven(&mut self, drive: &mut dyn Drive) {
        self.advance(drive);
    }
}
