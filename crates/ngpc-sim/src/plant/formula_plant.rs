//! The plant of a model written as formulas: `ẋ = f(x) + g(x)·u + p(x)·d(t)` integrated by the
//! same RK4 as the model plant, u the held control (after the effort limit, in the units of u),
//! d the load profile's value over the step (in the units of the disturbance, along p). No
//! friction, joint or gravity: those are a slider's, and a formula model says its own physics.

use std::sync::Arc;

use super::actuator::Actuator;
use super::interface::{ContinuousPlant, Drive, Plant, PlantKind, StateVector, Truth};
use super::load::LoadProfile;
use super::rk4;
use ngpc_core::formula::FormulaModel;
use ngpc_core::model::{ControlAffineModel, MAX_STATE, ModelSpec, SliderDynamics, SliderOutput};

/// Configuration of a [`FormulaPlant`].
#[derive(Clone, Debug, PartialEq)]
pub struct FormulaPlantConfig {
    /// The plant's true model.
    pub model: Arc<FormulaModel>,
    /// The nominal model against which the true lumped disturbance is reported.
    pub nominal: ModelSpec,
    /// Integration step in s.
    pub step_s: f64,
    /// The disturbance d(t) along p, sampled at each step's start and held over it.
    pub load: LoadProfile,
    /// The limit on |u| (infinite for none).
    pub effort_limit: f64,
    /// Initial state.
    pub initial_state: Vec<f64>,
}

/// Integrator state: the model's state `x[0..n]`, then the controller's state ξ at `x[n]`.
type Aug = [f64; MAX_STATE + 1];

/// A held u (the sampled loop).
struct Held(f64);

impl Drive for Held {
    fn eval(&mut self, _t: f64, _x: &[f64], _xi: f64) -> (f64, f64, f64) {
        (self.0, self.0, 0.0)
    }
    fn moves_state(&self) -> bool {
        false
    }
}

/// A formula model's plant integrated by RK4.
pub struct FormulaPlant {
    cfg: FormulaPlantConfig,
    /// The nominal model, boxed once (the truths are read every logged tick).
    nominal: Box<dyn SliderDynamics>,
    actuator: Actuator,
    n: usize,
    s: Aug,
    t: f64,
    steps: u64,
    u: f64,
    /// The last step's start state and the u applied over it.
    last: (Aug, f64),
    /// d over the current step.
    d: f64,
}

impl FormulaPlant {
    /// Builds the plant.
    pub fn new(cfg: FormulaPlantConfig) -> Self {
        let n = cfg.model.state_dim();
        let mut s = [0.0; MAX_STATE + 1];
        s[..n].copy_from_slice(&cfg.initial_state[..n]);
        Self {
            actuator: Actuator {
                kt_n_per_u: 1.0,
                effort_limit_n: cfg.effort_limit,
            },
            n,
            s,
            t: 0.0,
            steps: 0,
            u: 0.0,
            last: (s, 0.0),
            d: cfg.load.at(0.0),
            nominal: cfg.nominal.slider(),
            cfg,
        }
    }

    /// `ẋ` (and ξ̇) at `s` under `drive`.
    fn deriv(&self, drive: &mut dyn Drive, t: f64, s: &Aug) -> Aug {
        let n = self.n;
        let (u, _, dxi) = drive.eval(t, &s[..n], s[n]);
        let m = &*self.cfg.model;
        let (mut f, mut g, mut p) = ([0.0; MAX_STATE], [0.0; MAX_STATE], [0.0; MAX_STATE]);
        m.drift(&s[..n], &mut f[..n]);
        m.input_field(&s[..n], &mut g[..n]);
        m.disturbance_field(&s[..n], &mut p[..n]);
        let mut k = [0.0; MAX_STATE + 1];
        for i in 0..n {
            k[i] = f[i] + g[i] * u + p[i] * self.d;
        }
        k[n] = dxi;
        k
    }

    fn advance(&mut self, drive: &mut dyn Drive) {
        let h = self.cfg.step_s;
        self.d = self.cfg.load.at(self.t);
        self.last = (self.s, self.u);
        let (s, t) = (self.s, self.t);
        self.s = rk4::step(&s, 0..self.n + 1, t, h, |tt, st| self.deriv(drive, tt, st));
        self.steps += 1;
        self.t = self.steps as f64 * h;
    }
}

impl Plant for FormulaPlant {
    fn kind(&self) -> PlantKind {
        PlantKind::Model
    }
    fn state_name(&self, i: usize) -> String {
        match self.cfg.model.states().get(i) {
            Some(name) => format!("the state `{name}`"),
            None => format!("state {}", i + 1),
        }
    }
    fn step_s(&self) -> f64 {
        self.cfg.step_s
    }
    fn time_s(&self) -> f64 {
        self.t
    }
    fn measure(&self) -> StateVector {
        StateVector::new(&self.s[..self.n])
    }
    fn command(&mut self, u: f64) -> f64 {
        let (_, applied) = self.actuator.apply(u);
        self.u = applied;
        applied
    }
    fn step(&mut self) {
        let mut held = Held(self.u);
        self.advance(&mut held);
    }
    fn truth(&self) -> Truth {
        let (start, u) = self.last;
        let x = &start[..self.n];
        // y^(ρ) of the true model over the last step, told against the nominal model.
        let t = self.cfg.model.derivatives(x);
        let y_rho = t.lie[self.cfg.model.relative_degree()] + t.g1 * u + t.g2 * self.d;
        let nominal = &self.nominal;
        let g2 = nominal.derivatives(x).g2;
        Truth {
            actuator_force_n: u,
            friction_force_n: 0.0,
            normal_force_n: f64::NAN,
            load_force_n: self.d,
            lumped_disturbance_n: if g2 == 0.0 {
                // ρ_d > ρ: no b moves y^(ρ); there is nothing to estimate.
                0.0
            } else {
                nominal.lumped_disturbance(x, y_rho, u)
            },
        }
    }
    fn output(&self) -> SliderOutput {
        SliderOutput::Position
    }
    fn force_state(&self) -> Option<usize> {
        None
    }
    fn has_load(&self) -> bool {
        !self.cfg.load.is_empty()
    }
    fn carriage(&self) -> bool {
        false
    }
    fn continuous(&mut self) -> Option<&mut dyn ContinuousPlant> {
        Some(self)
    }
}

impl ContinuousPlant for FormulaPlant {
    fn actuator(&self) -> Actuator {
        self.actuator
    }
    fn velocity_limit_m_s(&self) -> f64 {
        f64::INFINITY
    }
    fn controller_state(&self) -> f64 {
        self.s[self.n]
    }
    fn set_controller_state(&mut self, xi: f64) {
        self.s[self.n] = xi;
    }
    fn step_driven(&mut self, drive: &mut dyn Drive) {
        self.advance(drive);
        let (_, u, _) = drive.eval(self.t, &self.s[..self.n], self.s[self.n]);
        self.u = u;
    }
}
