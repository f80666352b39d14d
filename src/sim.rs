//! The fixed-step closed loop: measure → controller update → actuator → physics steps, with the
//! control period an integer multiple of the physics step (zero-order hold), and the
//! continuous loop of the paper's simulations (the law evaluated inside the integrator).

use crate::control::{ControlInput, ControlOutput, Controller, Running};
use crate::metrics::MetricsAccumulator;
use crate::plant::model_plant::{Aug, Drive};
use crate::plant::{Measurement, ModelPlant, Plant, PlantKind, Truth};
use crate::reference::Reference;

/// How the controller is connected to the plant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoopMode {
    /// The controller runs at its control period; u is held between ticks (zero-order hold).
    #[default]
    Sampled,
    /// The law is evaluated inside the integrator at every stage (model plant only).
    Continuous,
}

/// Timing of a closed-loop run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopConfig {
    /// Control period as a number of physics steps (≥ 1).
    pub period_steps: u32,
    /// Length of the run in s.
    pub duration_s: f64,
    /// Sampled or continuous.
    pub mode: LoopMode,
    /// Keep every signal of every tick in the trace (for recordings and CSV). Without it the
    /// trace holds only the metrics, accumulated online.
    pub keep_trace: bool,
}

/// One logged signal of a run: a column of the trace, a column of the CSV, a Rerun series.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Signal {
    Time,
    Position,
    Velocity,
    Reference,
    Error,
    UCommanded,
    UApplied,
    TermP,
    TermI,
    TermD,
    TermFf,
    TermN,
    GainP,
    GainI,
    GainD,
    PredictionN,
    DisturbanceEstimate,
    ActuatorForce,
    FrictionForce,
    NormalForce,
    TrueLumpedDisturbance,
    ControllerState,
    MeasuredPosition,
    MeasuredVelocity,
}

impl Signal {
    /// Every signal, in column order.
    pub const ALL: [Signal; 24] = [
        Signal::Time,
        Signal::Position,
        Signal::Velocity,
        Signal::Reference,
        Signal::Error,
        Signal::UCommanded,
        Signal::UApplied,
        Signal::TermP,
        Signal::TermI,
        Signal::TermD,
        Signal::TermFf,
        Signal::TermN,
        Signal::GainP,
        Signal::GainI,
        Signal::GainD,
        Signal::PredictionN,
        Signal::DisturbanceEstimate,
        Signal::ActuatorForce,
        Signal::FrictionForce,
        Signal::NormalForce,
        Signal::TrueLumpedDisturbance,
        Signal::ControllerState,
        Signal::MeasuredPosition,
        Signal::MeasuredVelocity,
    ];

    /// Column name (CSV header, without the unit).
    pub fn name(self) -> &'static str {
        match self {
            Signal::Time => "time",
            Signal::Position => "position",
            Signal::Velocity => "velocity",
            Signal::Reference => "reference",
            Signal::Error => "error",
            Signal::UCommanded => "u_commanded",
            Signal::UApplied => "u_applied",
            Signal::TermP => "term_p",
            Signal::TermI => "term_i",
            Signal::TermD => "term_d",
            Signal::TermFf => "term_ff",
            Signal::TermN => "term_n",
            Signal::GainP => "gain_p",
            Signal::GainI => "gain_i",
            Signal::GainD => "gain_d",
            Signal::PredictionN => "prediction_n",
            Signal::DisturbanceEstimate => "disturbance_estimate",
            Signal::ActuatorForce => "actuator_force",
            Signal::FrictionForce => "contact_friction",
            Signal::NormalForce => "normal_force",
            Signal::TrueLumpedDisturbance => "true_lumped_disturbance",
            Signal::ControllerState => "controller_state",
            Signal::MeasuredPosition => "measured_position",
            Signal::MeasuredVelocity => "measured_velocity",
        }
    }

    /// Unit (u is the control signal; kt converts it to N).
    pub fn unit(self) -> &'static str {
        match self {
            Signal::Time => "s",
            Signal::Position | Signal::Reference | Signal::Error | Signal::MeasuredPosition => "m",
            Signal::Velocity | Signal::MeasuredVelocity => "m/s",
            Signal::UCommanded
            | Signal::UApplied
            | Signal::TermP
            | Signal::TermI
            | Signal::TermD
            | Signal::TermFf
            | Signal::TermN
            | Signal::PredictionN => "u",
            Signal::GainP => "u/m",
            Signal::GainI => "u/(m*s)",
            Signal::GainD => "u/(m/s)",
            Signal::DisturbanceEstimate
            | Signal::ActuatorForce
            | Signal::FrictionForce
            | Signal::NormalForce
            | Signal::TrueLumpedDisturbance => "N",
            Signal::ControllerState => "state",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// The record of one run: one row per control tick (time `k·period`, the measurement at the
/// tick, the u computed from it, and the truths of the last physics step of that period).
#[derive(Clone, Debug)]
pub struct Trace {
    /// Plant it ran on.
    pub plant: PlantKind,
    /// Controller name.
    pub controller: String,
    /// Physics steps taken.
    pub steps: u64,
    /// Control period in s.
    pub period_s: f64,
    /// Whether the controller has a disturbance estimate.
    pub has_estimate: bool,
    /// The measurement at the end of the run.
    pub final_measurement: Measurement,
    /// Simulated time at the end, in s.
    pub end_time_s: f64,
    /// The run's metrics, accumulated tick by tick.
    pub metrics: Option<crate::metrics::Metrics>,
    /// The truths of the last physics step of the run.
    pub final_truth: Truth,
    cols: Vec<Vec<f64>>,
}

impl Trace {
    fn with_capacity(
        plant: PlantKind,
        controller: &str,
        period_s: f64,
        n: usize,
        keep: bool,
    ) -> Self {
        let n = if keep { n } else { 0 };
        Self {
            plant,
            controller: controller.to_owned(),
            steps: 0,
            period_s,
            has_estimate: false,
            final_measurement: Measurement::default(),
            end_time_s: 0.0,
            metrics: None,
            final_truth: Truth::default(),
            cols: if keep {
                (0..Signal::ALL.len())
                    .map(|_| Vec::with_capacity(n))
                    .collect()
            } else {
                Vec::new()
            },
        }
    }

    /// A column (empty when the run kept no trace).
    pub fn col(&self, s: Signal) -> &[f64] {
        self.cols.get(s.index()).map(Vec::as_slice).unwrap_or(&[])
    }

    /// Number of rows kept (control ticks; 0 when the run kept no trace).
    pub fn len(&self) -> usize {
        self.cols.first().map(Vec::len).unwrap_or(0)
    }

    /// The metrics of the run.
    pub fn metrics(&self) -> &crate::metrics::Metrics {
        self.metrics.as_ref().expect("a finished run has metrics")
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    #[inline]
    fn keeps(&self) -> bool {
        !self.cols.is_empty()
    }

    #[inline]
    fn push(&mut self, row: &Row) {
        let vals = [
            row.t,
            row.m.position_m,
            row.m.velocity_m_s,
            row.r,
            row.r - row.m.position_m,
            row.out.u,
            row.u_applied,
            row.out.p,
            row.out.i,
            row.out.d,
            row.out.ff,
            row.out.n,
            row.out.gain_p,
            row.out.gain_i,
            row.out.gain_d,
            row.out.pred_n,
            row.out.disturbance_estimate.unwrap_or(f64::NAN),
            row.truth.actuator_force_n,
            row.truth.friction_force_n,
            row.truth.normal_force_n,
            row.truth.lumped_disturbance_n,
            row.xi,
            row.seen.position_m,
            row.seen.velocity_m_s,
        ];
        for (c, v) in self.cols.iter_mut().zip(vals) {
            c.push(v);
        }
    }
}

struct Row {
    t: f64,
    m: Measurement,
    seen: Measurement,
    r: f64,
    out: ControlOutput,
    u_applied: f64,
    truth: Truth,
    xi: f64,
}

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// A state or control became non-finite (the loop diverged).
    #[error("the {plant}/{controller} run diverged at t = {time_s} s: {what} is not finite")]
    Diverged {
        /// Plant.
        plant: PlantKind,
        /// Controller.
        controller: String,
        /// When.
        time_s: f64,
        /// Which quantity.
        what: &'static str,
    },
    /// The timing is impossible.
    #[error("invalid loop timing: {0}")]
    Timing(String),
}

fn ticks(step_s: f64, cfg: &LoopConfig) -> Result<(f64, usize), RunError> {
    if cfg.period_steps == 0 {
        return Err(RunError::Timing(
            "the control period must be at least one physics step".into(),
        ));
    }
    if !(step_s.is_finite() && step_s > 0.0) {
        return Err(RunError::Timing(format!(
            "physics step {step_s} s must be finite and > 0"
        )));
    }
    if !(cfg.duration_s.is_finite() && cfg.duration_s > 0.0) {
        return Err(RunError::Timing(format!(
            "duration {} s must be finite and > 0",
            cfg.duration_s
        )));
    }
    let period = step_s * cfg.period_steps as f64;
    let n = (cfg.duration_s / period).round();
    if !(1.0..=1e9).contains(&n) {
        return Err(RunError::Timing(format!(
            "duration {} s at a control period of {period} s gives {n} ticks (allowed 1..=1e9)",
            cfg.duration_s
        )));
    }
    Ok((period, n as usize))
}

fn check(plant: PlantKind, ctrl: &str, t: f64, m: &Measurement, u: f64) -> Result<(), RunError> {
    let what = if !m.position_m.is_finite() {
        "the position"
    } else if !m.velocity_m_s.is_finite() {
        "the velocity"
    } else if !u.is_finite() {
        "the control signal"
    } else {
        return Ok(());
    };
    Err(RunError::Diverged {
        plant,
        controller: ctrl.to_owned(),
        time_s: t,
        what,
    })
}

/// Receives a run's rows while it runs (a recorder): every `batch_rows()` ticks and at the
/// end, with the range of new rows of the trace. It only reads; nothing flows back.
pub trait RowSink {
    /// How many rows to gather before a call.
    fn batch_rows(&self) -> usize;
    /// New rows `range` of `trace`.
    fn rows(&mut self, trace: &Trace, range: std::ops::Range<usize>);
}

/// Gaussian measurement noise from a seeded ChaCha generator: the same seed gives the same
/// noise, bit for bit.
pub struct MeasurementNoise {
    rng: rand_chacha::ChaCha8Rng,
    position: rand_distr::Normal<f64>,
    velocity: rand_distr::Normal<f64>,
}

impl MeasurementNoise {
    /// Noise with the given standard deviations (≥ 0, finite).
    pub fn new(seed: u64, position_std_m: f64, velocity_std_m_s: f64) -> Option<Self> {
        use rand::SeedableRng;
        Some(Self {
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
            position: rand_distr::Normal::new(0.0, position_std_m).ok()?,
            velocity: rand_distr::Normal::new(0.0, velocity_std_m_s).ok()?,
        })
    }

    fn apply(&mut self, m: &Measurement) -> Measurement {
        use rand::Rng;
        Measurement {
            position_m: m.position_m + self.rng.sample(self.position),
            velocity_m_s: m.velocity_m_s + self.rng.sample(self.velocity),
        }
    }
}

/// Runs a sampled closed loop on any plant.
pub fn run_sampled<P: Plant + ?Sized>(
    plant: &mut P,
    controller: Box<dyn Controller>,
    reference: &Reference,
    cfg: &LoopConfig,
) -> Result<Trace, RunError> {
    run_sampled_noisy(plant, controller, reference, cfg, None)
}

/// Runs a sampled closed loop; the controller sees the measurement plus `noise` (if any),
/// the trace keeps both the plant's truth and what the controller saw.
///
/// Generic over the plant so that a concrete plant's step is inlined into the loop; a
/// `&mut dyn Plant` works as well.
pub fn run_sampled_noisy<P: Plant + ?Sized>(
    plant: &mut P,
    controller: Box<dyn Controller>,
    reference: &Reference,
    cfg: &LoopConfig,
    noise: Option<&mut MeasurementNoise>,
) -> Result<Trace, RunError> {
    run_sampled_streamed(plant, controller, reference, cfg, noise, None)
}

/// As [`run_sampled_noisy`], handing the rows to `sink` while the loop runs (the trace must
/// be kept: `cfg.keep_trace`).
pub fn run_sampled_streamed<P: Plant + ?Sized>(
    plant: &mut P,
    controller: Box<dyn Controller>,
    reference: &Reference,
    cfg: &LoopConfig,
    mut noise: Option<&mut MeasurementNoise>,
    mut sink: Option<&mut dyn RowSink>,
) -> Result<Trace, RunError> {
    let (period, n) = ticks(plant.step_s(), cfg)?;
    let batch = sink
        .as_ref()
        .map(|s| s.batch_rows().max(1))
        .unwrap_or(usize::MAX);
    let mut sent = 0;
    let name = controller.kind().name();
    let mut ctrl = Running::new(controller);
    let mut trace = Trace::with_capacity(plant.kind(), name, period, n, cfg.keep_trace);
    let t0 = plant.time_s();
    let mut acc = MetricsAccumulator::new(reference, t0, t0 + n as f64 * period, period);
    for k in 0..n {
        let t = t0 + k as f64 * period;
        let m = plant.measure();
        let seen = match noise.as_deref_mut() {
            Some(n) => n.apply(&m),
            None => m,
        };
        let r = reference.sample(t);
        let state = seen.state();
        let input = ControlInput {
            time_s: t,
            period_s: period,
            state: &state,
            reference: &r,
        };
        let out = ctrl.update(&input);
        check(plant.kind(), name, t, &m, out.u)?;
        let xi = ctrl.state();
        let u_applied = plant.command(out.u);
        ctrl.commit(&input, u_applied);
        for _ in 0..cfg.period_steps {
            plant.step();
        }
        trace.has_estimate |= out.disturbance_estimate.is_some();
        acc.push(
            t,
            m.position_m,
            r.d[0] - m.position_m,
            out.u,
            out.disturbance_estimate,
        );
        if trace.keeps() {
            trace.push(&Row {
                t,
                m,
                seen,
                r: r.d[0],
                out,
                u_applied,
                truth: plant.truth(),
                xi,
            });
            if let Some(s) = sink.as_deref_mut()
                && trace.len() - sent >= batch
            {
                s.rows(&trace, sent..trace.len());
                sent = trace.len();
            }
        }
    }
    if let Some(s) = sink
        && trace.len() > sent
    {
        s.rows(&trace, sent..trace.len());
    }
    finish(
        &mut trace,
        &acc,
        reference,
        plant.measure(),
        plant.truth(),
        plant.time_s(),
        n as u64 * cfg.period_steps as u64,
    )?;
    Ok(trace)
}

/// The law evaluated at every integrator stage.
struct Continuous<'a> {
    ctrl: &'a dyn Controller,
    reference: &'a Reference,
    period_s: f64,
    kt: f64,
    limit: f64,
}

impl Continuous<'_> {
    fn at(&self, t: f64, s: &Aug) -> (ControlOutput, f64, f64, f64) {
        let r = self.reference.sample(t);
        let state = [s.x, s.v];
        let input = ControlInput {
            time_s: t,
            period_s: self.period_s,
            state: &state,
            reference: &r,
        };
        let out = self.ctrl.law(&input, s.xi);
        let f = (self.kt * out.u).clamp(-self.limit, self.limit);
        let applied = if f == self.kt * out.u {
            out.u
        } else {
            f / self.kt
        };
        let rate = self.ctrl.state_rate(&input, s.xi, applied);
        (out, f, applied, rate)
    }
}

impl Drive for Continuous<'_> {
    fn eval(&mut self, t: f64, s: &Aug) -> (f64, f64, f64) {
        let (_, f, applied, rate) = self.at(t, s);
        (f, applied, rate)
    }
}

/// Runs the continuous loop on the model plant: the controller's state ξ is integrated by RK4
/// together with the plant; rows are logged every `period_steps` steps.
pub fn run_continuous(
    plant: &mut ModelPlant,
    controller: &dyn Controller,
    reference: &Reference,
    cfg: &LoopConfig,
) -> Result<Trace, RunError> {
    let (period, n) = ticks(plant.step_s(), cfg)?;
    let name = controller.kind().name();
    let mut trace = Trace::with_capacity(PlantKind::Model, name, period, n, cfg.keep_trace);
    let (kt, limit) = (
        plant.config().params.kt_n_per_u,
        plant.config().effort_limit_n,
    );
    let mut drive = Continuous {
        ctrl: controller,
        reference,
        period_s: period,
        kt,
        limit,
    };
    let t0 = plant.time_s();
    {
        let m = plant.measure();
        let r = reference.sample(t0);
        let state = m.state();
        let input = ControlInput {
            time_s: t0,
            period_s: period,
            state: &state,
            reference: &r,
        };
        plant.set_xi(controller.initial_state(&input));
    }
    let mut acc = MetricsAccumulator::new(reference, t0, t0 + n as f64 * period, period);
    for k in 0..n {
        let t = t0 + k as f64 * period;
        let s = plant.aug();
        let m = plant.measure();
        let (out, _, u_applied, _) = drive.at(t, &s);
        check(PlantKind::Model, name, t, &m, out.u)?;
        for _ in 0..cfg.period_steps {
            plant.advance(&mut drive);
        }
        trace.has_estimate |= out.disturbance_estimate.is_some();
        let r = reference.sample(t).d[0];
        acc.push(
            t,
            m.position_m,
            r - m.position_m,
            out.u,
            out.disturbance_estimate,
        );
        if trace.keeps() {
            trace.push(&Row {
                t,
                m,
                seen: m,
                r,
                out,
                u_applied,
                truth: plant.truth(),
                xi: s.xi,
            });
        }
    }
    let (m, truth, end) = (plant.measure(), plant.truth(), plant.time_s());
    finish(
        &mut trace,
        &acc,
        reference,
        m,
        truth,
        end,
        n as u64 * cfg.period_steps as u64,
    )?;
    Ok(trace)
}

fn finish(
    trace: &mut Trace,
    acc: &MetricsAccumulator,
    reference: &Reference,
    m: Measurement,
    truth: Truth,
    end: f64,
    steps: u64,
) -> Result<(), RunError> {
    trace.steps = steps;
    trace.final_measurement = m;
    trace.final_truth = truth;
    trace.end_time_s = end;
    check(trace.plant, &trace.controller, end, &m, 0.0)?;
    trace.metrics = Some(acc.finish(m.position_m, reference.sample(end).d[0], end));
    Ok(())
}
