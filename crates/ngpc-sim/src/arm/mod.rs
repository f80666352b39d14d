//! The arm's closed loop: a serial chain ([`ArmPlant`]: the rapier multibody or the RK4 model
//! plant) under a joint-space controller ([`ArmController`], `ngpc_core::arm`), one reference
//! and one load per joint, each joint's signals kept and its metrics accumulated.
//!
//! As the slider's loop does, it runs sampled (the controller at its period, the efforts held
//! between ticks, a zero-order hold) or continuous (the law in every RK4 stage of the model
//! plant, the paper's simulations).

mod model_plant;
mod reference;

pub use model_plant::{ArmModelConfig, ArmModelError, ArmModelPlant};
pub use reference::JointReference;

use std::sync::atomic::{AtomicUsize, Ordering};

use ngpc_core::arm::linalg::Vec8;
use ngpc_core::arm::{ArmController, ArmError, ArmRef};
use ngpc_core::rigid::{Chain, MAX_DOF};

use crate::LoopMode;
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::plant::LoadProfile;
use crate::plant::StateVector;
use crate::plant::arm::{ArmPlant, ArmState};
use crate::sensor::{Sensor, SensorSpec};

/// Rows per batch an [`ArmSink`] receives while the run runs.
pub const ARM_BATCH_ROWS: usize = 4096;

/// Receives an arm run's rows (and its kept poses) in batches while it runs, so that outputs
/// stream and memory does not grow with the run.
pub trait ArmSink {
    /// One batch; an error stops the run.
    fn rows(&mut self, rows: &[ArmRow], poses: &[Poses]) -> Result<(), String>;
}

/// What one arm run needs besides its plant and controller.
pub struct ArmJob<'a> {
    /// One reference per joint.
    pub references: &'a [JointReference],
    /// One load profile per joint (N·m or N; empty: none).
    pub loads: &'a [LoadProfile],
    /// The nominal chain, for the true disturbance d = M(q)q̈ + C q̇ + g − τ against it.
    pub nominal: &'a Chain,
    /// Control period as a number of physics steps (≥ 1).
    pub period_steps: u32,
    /// Length of the run in s.
    pub duration_s: f64,
    /// Sampled or continuous (model plant only).
    pub mode: LoopMode,
    /// Keep each tick's signals (for CSV, recordings and pictures); metrics are kept anyway.
    pub keep_trace: bool,
    /// Keep the body poses every this many ticks (0: never), for the 3D scene.
    pub poses_every: usize,
    /// Set to a signal number to stop at the next tick.
    pub stop: Option<&'a AtomicUsize>,
    /// Receives the rows while the run runs (`keep_trace` false then drops each batch once
    /// the sink has it).
    pub sink: Option<&'a mut dyn ArmSink>,
    /// What the controller sees of each joint (empty: the truth), the sampled loop only.
    pub sensors: &'a [SensorSpec],
    /// The seed of the sensors' noise (joint i's generator is seeded by `seed` and i).
    pub seed: u64,
}

/// The sensors of `specs` at control period `period_s`: one per joint, joint i's noise seeded
/// from `seed` and i (so that joints' noises are independent and a seed gives the same noise
/// bit for bit); `None` for the truth itself (no spec, or every one ideal).
fn joint_sensors(specs: &[SensorSpec], period_s: f64, seed: u64) -> Option<Vec<Sensor>> {
    if specs.iter().all(SensorSpec::is_ideal) {
        return None;
    }
    specs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let joint_seed = seed ^ (i as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
            Sensor::new(*s, period_s, joint_seed)
        })
        .collect()
}

/// What the controller sees of state `s` through `sensors` (the truth without them).
fn seen(sensors: Option<&mut Vec<Sensor>>, s: &ArmState, n: usize) -> ArmState {
    let mut out = *s;
    if let Some(sensors) = sensors {
        for (i, sensor) in sensors.iter_mut().enumerate().take(n) {
            let m = sensor.read(&StateVector::new(&[s.q[i], s.qd[i]]));
            out.q[i] = m.state()[0];
            out.qd[i] = m.state()[1];
        }
    }
    out
}

/// One tick's signals, per joint (the first `dof` entries).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmRow {
    /// Time, s.
    pub t: f64,
    /// Joint positions.
    pub q: Vec8,
    /// Joint velocities.
    pub qd: Vec8,
    /// The references y_d.
    pub q_ref: Vec8,
    /// The efforts applied (after the effort limits).
    pub tau: Vec8,
    /// The efforts the law asked for.
    pub tau_commanded: Vec8,
    /// The disturbance estimate (NaN without one).
    pub d_hat: Vec8,
    /// The true lumped disturbance against the nominal model, with q̈ the mean acceleration
    /// over the physics step after the tick (NaN on the run's last tick, which has no step
    /// after it).
    pub d_true: Vec8,
    /// The load on each joint.
    pub load: Vec8,
    /// The joint friction and damping the plant exerted over that step (NaN on the last tick).
    pub friction: Vec8,
    /// The positions the controller saw (through the joint's sensor; the truth without one).
    pub q_meas: Vec8,
    /// The velocities the controller saw.
    pub qd_meas: Vec8,
}

/// The body poses at one time, for the 3D scene: origin and rotation per moving body.
pub type Poses = (f64, [([f64; 3], [[f64; 3]; 3]); MAX_DOF]);

/// What a run leaves.
#[derive(Clone, Debug)]
pub struct ArmTrace {
    /// How many joints.
    pub dof: usize,
    /// Control period, s.
    pub period_s: f64,
    /// Each tick's signals (when kept).
    pub rows: Vec<ArmRow>,
    /// The body poses (when kept).
    pub poses: Vec<Poses>,
    /// Each joint's metrics.
    pub metrics: Vec<Metrics>,
    /// The signal that stopped the run, if one did.
    pub interrupted: Option<usize>,
    /// The last row, kept or not.
    pub last: Option<ArmRow>,
}

/// Why an arm run stopped short.
#[derive(Debug, thiserror::Error)]
pub enum ArmRunError {
    /// The controller failed (a nominal M that does not factor).
    #[error("at t = {time_s} s: {source}")]
    Control {
        /// When.
        time_s: f64,
        /// Why.
        source: ArmError,
    },
    /// The state left the finite numbers.
    #[error("at t = {time_s} s joint {joint}'s state is not finite: the loop diverged")]
    Diverged {
        /// When.
        time_s: f64,
        /// Which joint (its index).
        joint: usize,
    },
    /// An output that receives the rows failed.
    #[error("{0}")]
    Output(String),
}

fn sample(refs: &[JointReference], n: usize, t: f64) -> ArmRef {
    let mut r = ArmRef::default();
    for (i, joint) in refs.iter().enumerate().take(n) {
        r.set(i, &joint.sample(t));
    }
    r
}

fn load_at(loads: &[LoadProfile], n: usize, t: f64) -> Vec8 {
    core::array::from_fn(|i| {
        if i < n {
            loads.get(i).map_or(0.0, |l| l.at(t))
        } else {
            0.0
        }
    })
}

/// d = M(q)q̈ + C q̇ + g − τ on the nominal chain.
fn true_disturbance(nominal: &Chain, q: &Vec8, qd: &Vec8, qdd: &Vec8, tau: &Vec8) -> Vec8 {
    let id = nominal.inverse_dynamics(q, qd, qdd, true);
    core::array::from_fn(|i| {
        if i < nominal.dof() {
            id[i] - tau[i]
        } else {
            0.0
        }
    })
}

struct Recorder {
    acc: Vec<MetricsAccumulator>,
    trace: ArmTrace,
    keep: bool,
    poses_every: usize,
    /// Rows and poses not yet given to the sink.
    sent_rows: usize,
    sent_poses: usize,
    /// The process's progress meter's share of this run.
    meter: crate::progress::Ticker,
}

impl Recorder {
    fn new(job: &ArmJob<'_>, n: usize, t0: f64, period_s: f64) -> Self {
        let acc = (0..n)
            .map(|i| {
                MetricsAccumulator::new(
                    &job.references[i].for_metrics(),
                    t0,
                    t0 + job.duration_s,
                    period_s,
                )
            })
            .collect();
        Self {
            acc,
            trace: ArmTrace {
                dof: n,
                period_s,
                rows: Vec::new(),
                poses: Vec::new(),
                metrics: Vec::new(),
                interrupted: None,
                last: None,
            },
            keep: job.keep_trace || job.sink.is_some(),
            poses_every: job.poses_every,
            sent_rows: 0,
            sent_poses: 0,
            meter: crate::progress::Ticker::new(period_s),
        }
    }

    /// Gives the rows and poses not yet sent to the sink (when there are `at_least`); drops
    /// them where the trace is not kept.
    fn flush(&mut self, job: &mut ArmJob<'_>, at_least: usize) -> Result<(), ArmRunError> {
        let Some(sink) = job.sink.as_deref_mut() else {
            return Ok(());
        };
        let t = &mut self.trace;
        if at_least > 0 && t.rows.len() - self.sent_rows < at_least {
            return Ok(());
        }
        sink.rows(&t.rows[self.sent_rows..], &t.poses[self.sent_poses..])
            .map_err(ArmRunError::Output)?;
        if job.keep_trace {
            self.sent_rows = t.rows.len();
            self.sent_poses = t.poses.len();
        } else {
            t.rows.clear();
            t.poses.clear();
        }
        Ok(())
    }

    fn push(&mut self, k: usize, row: ArmRow, plant: &dyn ArmPlant) {
        self.meter.tick();
        for (i, a) in self.acc.iter_mut().enumerate() {
            let est = (!row.d_hat[i].is_nan()).then_some(row.d_hat[i]);
            a.push(
                row.t,
                row.q[i],
                row.q_ref[i] - row.q[i],
                (row.tau_commanded[i], row.tau[i]),
                est,
            );
        }
        if self.keep {
            self.trace.rows.push(row);
        }
        if self.poses_every > 0 && k.is_multiple_of(self.poses_every) {
            self.trace.poses.push((row.t, plant.body_poses()));
        }
        self.trace.last = Some(row);
    }

    fn finish(
        mut self,
        job: &mut ArmJob<'_>,
        end_s: f64,
        state: (&Vec8, usize),
    ) -> Result<ArmTrace, ArmRunError> {
        self.flush(job, 0)?;
        let (q, n) = state;
        self.trace.metrics = (0..n)
            .map(|i| {
                let r = job.references[i].sample(end_s).d[0];
                self.acc[i].finish(q[i], r, end_s)
            })
            .collect();
        Ok(self.trace)
    }
}

/// Runs the sampled loop: at each tick the plant is measured, the law evaluated at the tick's
/// reference, its efforts held for `period_steps` physics steps, the controller's state
/// advanced over the period with the efforts the plant applied.
pub fn run_arm(
    plant: &mut dyn ArmPlant,
    ctrl: &mut ArmController,
    job: &mut ArmJob<'_>,
) -> Result<ArmTrace, ArmRunError> {
    let n = ctrl.chain().dof();
    let h = plant.step_s();
    let period = h * job.period_steps as f64;
    let t0 = plant.time_s();
    let ticks = (job.duration_s / period).round() as usize;
    let mut rec = Recorder::new(job, n, t0, period);
    let mut sensors = joint_sensors(job.sensors, period, job.seed);
    for k in 0..=ticks {
        let t = t0 + k as f64 * period;
        if let Some(sig) = stop_signal(job) {
            rec.trace.interrupted = Some(sig);
            break;
        }
        let truth = plant.measure();
        check_finite(&truth, n, t)?;
        let s = seen(sensors.as_mut(), &truth, n);
        let r = sample(job.references, n, t);
        if k == 0 {
            // Bumpless from what the controller sees first.
            ctrl.start(&s.q, &s.qd, &r);
        }
        let out = ctrl
            .update(&s.q, &s.qd, &r)
            .map_err(|source| ArmRunError::Control { time_s: t, source })?;
        let tau = plant.command(&out.tau);
        let load = load_at(job.loads, n, t);
        plant.set_load(&load);
        let mut row = row_of(t, (&truth, &s), &r, &out, tau, load);
        if k == ticks {
            rec.push(k, row, plant);
            break;
        }
        ctrl.advance(&s.q, &s.qd, &r, &tau, period)
            .map_err(|source| ArmRunError::Control { time_s: t, source })?;
        for step in 0..job.period_steps {
            if step > 0 {
                plant.set_load(&load_at(job.loads, n, plant.time_s()));
            }
            plant.step();
            if step == 0 {
                after_step(&mut row, job.nominal, plant, &truth, h);
            }
        }
        rec.push(k, row, plant);
        rec.flush(job, ARM_BATCH_ROWS)?;
    }
    let end = plant.measure();
    let end_s = rec.trace.last.map_or(t0, |r| r.t);
    rec.finish(job, end_s, (&end.q, n))
}

/// Runs the continuous loop on the model plant: the law in every RK4 stage, the controller's
/// state integrated with the plant's; a tick every physics step.
pub fn run_arm_continuous(
    plant: &mut ArmModelPlant,
    ctrl: &mut ArmController,
    job: &mut ArmJob<'_>,
) -> Result<ArmTrace, ArmRunError> {
    let n = ctrl.chain().dof();
    let h = plant.step_s();
    let t0 = plant.time_s();
    let ticks = (job.duration_s / h).round() as usize;
    let mut rec = Recorder::new(job, n, t0, h);
    let s0 = plant.measure();
    ctrl.start(&s0.q, &s0.qd, &sample(job.references, n, t0));
    let (refs, loads) = (job.references, job.loads);
    let reference = |t: f64| sample(refs, n, t);
    let load = |t: f64| load_at(loads, n, t);
    for k in 0..=ticks {
        let t = t0 + k as f64 * h;
        if let Some(sig) = stop_signal(job) {
            rec.trace.interrupted = Some(sig);
            break;
        }
        let s = plant.measure();
        check_finite(&s, n, t)?;
        let r = sample(job.references, n, t);
        if k == ticks {
            let out = ctrl.law(&s.q, &s.qd, &r);
            let tau = plant.command(&out.tau);
            let row = row_of(t, (&s, &s), &r, &out, tau, load(t));
            rec.push(k, row, plant);
            break;
        }
        let out = plant.step_closed(ctrl, &reference, &load);
        let tau = plant.command(&out.tau);
        let mut row = row_of(t, (&s, &s), &r, &out, tau, load(t));
        after_step(&mut row, job.nominal, plant, &s, h);
        rec.push(k, row, plant);
        rec.flush(job, ARM_BATCH_ROWS)?;
    }
    let end = plant.measure();
    let end_s = rec.trace.last.map_or(t0, |r| r.t);
    rec.finish(job, end_s, (&end.q, n))
}

/// The signal set in the job's stop token, if one is.
fn stop_signal(job: &ArmJob<'_>) -> Option<usize> {
    job.stop
        .map(|s| s.load(Ordering::Relaxed))
        .filter(|&s| s != 0)
}

/// The run's divergence at time `t`: the first joint whose state is not finite.
fn check_finite(s: &ArmState, n: usize, t: f64) -> Result<(), ArmRunError> {
    match (0..n).find(|&i| !(s.q[i].is_finite() && s.qd[i].is_finite())) {
        Some(joint) => Err(ArmRunError::Diverged { time_s: t, joint }),
        None => Ok(()),
    }
}

/// A tick's row: the `truth` and what the controller saw (`seen`), the reference, the law's
/// output, the efforts applied and the loads; the truths of the step after it are
/// [`after_step`]'s.
fn row_of(
    t: f64,
    (truth, seen): (&ArmState, &ArmState),
    r: &ArmRef,
    out: &ngpc_core::arm::ArmOutput,
    tau: Vec8,
    load: Vec8,
) -> ArmRow {
    ArmRow {
        t,
        q: truth.q,
        qd: truth.qd,
        q_ref: r.q,
        tau,
        tau_commanded: out.tau,
        d_hat: out.d_hat,
        d_true: [f64::NAN; MAX_DOF],
        load,
        friction: [f64::NAN; MAX_DOF],
        q_meas: seen.q,
        qd_meas: seen.qd,
    }
}

/// After the first physics step of a tick from `before`: the true lumped disturbance with
/// q̈ that step's mean acceleration, and the joint friction the plant exerted.
fn after_step(row: &mut ArmRow, nominal: &Chain, plant: &dyn ArmPlant, before: &ArmState, h: f64) {
    let after = plant.measure();
    let qdd: Vec8 = core::array::from_fn(|i| (after.qd[i] - before.qd[i]) / h);
    row.d_true = true_disturbance(nominal, &before.q, &before.qd, &qdd, &row.tau);
    row.friction = plant.joint_friction();
}

#[cfg(test)]
mod tests;
