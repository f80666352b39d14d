//! The arm's model plant: M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + load − b q̇ of a true [`Chain`]
//! (the nominal or a perturbed one) integrated by the same classical RK4 as the slider's model
//! plant, with the efforts held over the step.
//!
//! What it models: the chain's rigid-body dynamics, viscous joint damping, the effort limits,
//! external joint loads and a payload picked up at a time (the true chain changes). What it
//! does not: Coulomb joint friction and joint limits — those are the engine plant's (a scenario
//! that asks for them on this plant is refused by its reader).

use ngpc_core::arm::linalg::{self, Vec8};
use ngpc_core::arm::{ArmController, ArmOutput, ArmRef};
use ngpc_core::rigid::{Chain, MAX_DOF};

use crate::plant::arm::{ArmPlant, ArmState};
use crate::plant::rk4;

/// How the model plant is set up.
#[derive(Clone, Debug)]
pub struct ArmModelConfig {
    /// The fixed step, s (default 1e-3).
    pub step_s: f64,
    /// The start pose (rad or m per joint).
    pub q0: Vec8,
    /// The start velocities.
    pub qd0: Vec8,
    /// Effort limits, ±effort per joint (`f64::INFINITY`: none).
    pub effort: Vec8,
    /// Viscous joint damping per joint (N·m·s/rad or N·s/m; 0: none).
    pub damping: Vec8,
    /// From this time (s) on the true chain is the second one (a payload picked up).
    pub payload: Option<(f64, Chain)>,
}

impl ArmModelConfig {
    /// At rest at `q0`, 1 ms steps, no limits, no damping, no payload.
    pub fn at_rest(q0: Vec8) -> Self {
        Self {
            step_s: 1e-3,
            q0,
            qd0: [0.0; MAX_DOF],
            effort: [f64::INFINITY; MAX_DOF],
            damping: [0.0; MAX_DOF],
            payload: None,
        }
    }
}

/// The RK4 model plant of a chain.
#[derive(Clone, Debug)]
pub struct ArmModelPlant {
    chain: Chain,
    cfg: ArmModelConfig,
    q: Vec8,
    qd: Vec8,
    tau: Vec8,
    load: Vec8,
    steps: u64,
}

/// Why the model plant cannot go on.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("the true M(q) is not positive definite at t = {time_s} s")]
pub struct ArmModelError {
    /// When.
    pub time_s: f64,
}

/// q̈ = M⁻¹(τ + load − b q̇ − C q̇ − g); NaN when M does not factor (the loop stops on it).
fn acceleration(chain: &Chain, q: &[f64], qd: &[f64], push: &Vec8, damping: &Vec8) -> Vec8 {
    let n = chain.dof();
    let m = chain.mass_matrix(q);
    let b = chain.bias(q, qd);
    let rhs: Vec8 = core::array::from_fn(|i| {
        if i < n {
            push[i] - damping[i] * qd[i] - b[i]
        } else {
            0.0
        }
    });
    match linalg::cholesky(&m, n) {
        Some(l) => linalg::cholesky_solve(&l, &rhs, n),
        None => [f64::NAN; MAX_DOF],
    }
}

impl ArmModelPlant {
    /// The plant of the true `chain`.
    pub fn new(chain: Chain, cfg: ArmModelConfig) -> Self {
        Self {
            chain,
            q: cfg.q0,
            qd: cfg.qd0,
            cfg,
            tau: [0.0; MAX_DOF],
            load: [0.0; MAX_DOF],
            steps: 0,
        }
    }

    /// The true chain at time `t`.
    fn chain_at(&self, t: f64) -> &Chain {
        match &self.cfg.payload {
            Some((at, after)) if t >= *at => after,
            _ => &self.chain,
        }
    }

    fn clamp(&self, tau: &[f64]) -> Vec8 {
        let n = self.chain.dof();
        core::array::from_fn(|i| {
            if i < n {
                tau[i].clamp(-self.cfg.effort[i], self.cfg.effort[i])
            } else {
                0.0
            }
        })
    }

    /// One step of the continuous loop: the law of `ctrl` evaluated in every RK4 stage (its
    /// efforts clamped there), the controller's state integrated with the plant's, `reference`
    /// and `load` sampled at each stage's time. Returns the law's output at the step's start.
    pub fn step_closed(
        &mut self,
        ctrl: &mut ArmController,
        reference: &dyn Fn(f64) -> ArmRef,
        load: &dyn Fn(f64) -> Vec8,
    ) -> ArmOutput {
        let n = self.chain.dof();
        let t = self.time_s();
        let h = self.cfg.step_s;
        let mut y = [0.0; 3 * MAX_DOF];
        y[..n].copy_from_slice(&self.q[..n]);
        y[MAX_DOF..MAX_DOF + n].copy_from_slice(&self.qd[..n]);
        y[2 * MAX_DOF..2 * MAX_DOF + n].copy_from_slice(&ctrl.state()[..n]);
        let first = ctrl.law(&self.q, &self.qd, &reference(t));
        let next = rk4::step(&y, 0..3 * MAX_DOF, t, h, |ts, s| {
            let q: Vec8 = core::array::from_fn(|i| s[i]);
            let qd: Vec8 = core::array::from_fn(|i| s[MAX_DOF + i]);
            let z: Vec8 = core::array::from_fn(|i| s[2 * MAX_DOF + i]);
            ctrl.set_state(&z);
            let r = reference(ts);
            let tau = self.clamp(&ctrl.law(&q, &qd, &r).tau);
            let l = load(ts);
            let push: Vec8 = core::array::from_fn(|i| tau[i] + l[i]);
            let qdd = acceleration(self.chain_at(ts), &q, &qd, &push, &self.cfg.damping);
            let zd = ctrl.rate(&q, &qd, &r, &tau).unwrap_or([f64::NAN; MAX_DOF]);
            let mut d = [0.0; 3 * MAX_DOF];
            d[..n].copy_from_slice(&qd[..n]);
            d[MAX_DOF..MAX_DOF + n].copy_from_slice(&qdd[..n]);
            d[2 * MAX_DOF..2 * MAX_DOF + n].copy_from_slice(&zd[..n]);
            d
        });
        self.q[..n].copy_from_slice(&next[..n]);
        self.qd[..n].copy_from_slice(&next[MAX_DOF..MAX_DOF + n]);
        ctrl.set_state(&core::array::from_fn(|i| next[2 * MAX_DOF + i]));
        self.tau = self.clamp(&first.tau);
        self.load = load(t);
        self.steps += 1;
        first
    }
}

impl ArmPlant for ArmModelPlant {
    fn step_s(&self) -> f64 {
        self.cfg.step_s
    }

    fn time_s(&self) -> f64 {
        self.steps as f64 * self.cfg.step_s
    }

    fn measure(&self) -> ArmState {
        ArmState {
            q: self.q,
            qd: self.qd,
            dof: self.chain.dof(),
        }
    }

    fn command(&mut self, tau: &[f64]) -> [f64; MAX_DOF] {
        self.tau = self.clamp(tau);
        self.tau
    }

    fn set_load(&mut self, load: &[f64]) {
        let n = self.chain.dof();
        self.load = core::array::from_fn(|i| if i < n { load[i] } else { 0.0 });
    }

    fn step(&mut self) {
        let n = self.chain.dof();
        let t = self.time_s();
        let h = self.cfg.step_s;
        let mut y = [0.0; 2 * MAX_DOF];
        y[..n].copy_from_slice(&self.q[..n]);
        y[MAX_DOF..MAX_DOF + n].copy_from_slice(&self.qd[..n]);
        let push: Vec8 = core::array::from_fn(|i| self.tau[i] + self.load[i]);
        let chain = *self.chain_at(t);
        let next = rk4::step(&y, 0..2 * MAX_DOF, t, h, |_, s| {
            let q: Vec8 = core::array::from_fn(|i| s[i]);
            let qd: Vec8 = core::array::from_fn(|i| s[MAX_DOF + i]);
            let qdd = acceleration(&chain, &q, &qd, &push, &self.cfg.damping);
            let mut d = [0.0; 2 * MAX_DOF];
            d[..n].copy_from_slice(&qd[..n]);
            d[MAX_DOF..MAX_DOF + n].copy_from_slice(&qdd[..n]);
            d
        });
        self.q[..n].copy_from_slice(&next[..n]);
        self.qd[..n].copy_from_slice(&next[MAX_DOF..MAX_DOF + n]);
        self.steps += 1;
    }

    fn joint_friction(&self) -> [f64; MAX_DOF] {
        core::array::from_fn(|i| -self.cfg.damping[i] * self.qd[i])
    }

    fn body_poses(&self) -> [([f64; 3], [[f64; 3]; 3]); MAX_DOF] {
        // Chain::link_poses gives the rotation with the link's axes as columns: row-major as
        // the trait asks, it is the same matrix.
        self.chain.link_poses(&self.q)
    }
}
