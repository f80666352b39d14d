//! The fixed-step closed loop: measure → controller update → actuator → physics steps, with the
//! control period an integer multiple of the physics step (zero-order hold), or the continuous
//! loop of the paper's simulations (the law evaluated inside the integrator's stages). One call,
//! [`run_loop`], for both, on any [`Plant`].
//!
//! ## Its wall
//!
//! Its manifest names the core crate and the engine's, URDF's and linear algebra's crates,
//! nothing above it: the scenario reader, the outputs, the studies and the app layer are out of
//! its reach, so code here that reached up would not compile:
//!
//! ```compile_fail,E0433
//! let _ = ngpc_scenario::Scenario::builtin_default();
//! ```

pub mod arm;
pub mod control;
pub mod input;
pub mod metrics;
pub mod naming;
pub mod numbers;
pub mod plant;
pub mod progress;
pub mod sensor;
pub mod signals;

pub use ngpc_core::{model, reference};

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::control::{ControlInput, ControlOutput, Controller, Running};
use crate::input::Num;
use crate::metrics::MetricsAccumulator;
use crate::plant::{
    Actuator, ContinuousPlant, Drive, EngineBatch, Plant, PlantKind, StateVector, Truth,
};
use crate::signals::{RowSink, RunInfo, Tick, Trace};
use ngpc_core::model::MAX_STATE;
use ngpc_core::reference::Reference;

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

/// How a closed-loop run goes: its timing, its mode, what it keeps and who sees its rows.
pub struct LoopOptions<'a> {
    /// Control period as a number of physics steps (≥ 1).
    pub period_steps: u32,
    /// Length of the run in s.
    pub duration_s: f64,
    /// Sampled or continuous.
    pub mode: LoopMode,
    /// Keep every signal of every tick in the trace (for recordings and CSV). Without it the
    /// trace holds only the metrics, accumulated online.
    pub keep_trace: bool,
    /// The sensor between the plant's truth and the controller (sampled loop only; `None`:
    /// the controller sees the truth).
    pub sensor: Option<&'a mut crate::sensor::Sensor>,
    /// Receives the rows while the loop runs. With a sink the trace gathers rows for it; without
    /// `keep_trace` it drops each batch once the sink has it, so memory does not grow with the
    /// run.
    pub sink: Option<&'a mut dyn RowSink>,
    /// Set to a signal number (non-zero) to stop the loop at its next tick; the trace then
    /// ends there with `interrupted` set.
    pub stop: Option<&'a AtomicUsize>,
    /// The controller's label in the trace and in errors (`None`: its kind's name). A scenario
    /// with several controllers of one kind tells them apart by it.
    pub label: Option<&'a str>,
    /// A sine added to the controller's u at the plant input (sampled loop only; `None`: the
    /// plant gets the controller's u). With it the trace's `u_commanded` is the controller's
    /// u and `u_applied` the plant's: the injection added, then the effort limit.
    pub injection: Option<Injection>,
}

/// A sine injected at the plant input, for measuring the loop's frequency response: at tick
/// k the plant is commanded `u_controller + amplitude·sin(ω·k·period)` (the sine sampled at
/// the tick's time since the run's start and held over the period, a zero-order hold). The
/// loop is broken at the plant input: the controller's state (an observer reading u)
/// advances with its own command as the actuator applied it, the injection taken out, so the
/// measured loop is the one `ngpc analyze` linearises.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Injection {
    /// Amplitude, in u's unit.
    pub amplitude: f64,
    /// Angular frequency in rad/s.
    pub omega_rad_s: f64,
}

impl Injection {
    /// The injection `since_start_s` after the run's start.
    #[inline]
    pub fn at(&self, since_start_s: f64) -> f64 {
        self.amplitude * (self.omega_rad_s * since_start_s).sin()
    }
}

impl<'a> LoopOptions<'a> {
    /// A sampled run that keeps its trace, without noise or sink.
    pub fn new(period_steps: u32, duration_s: f64) -> Self {
        Self {
            period_steps,
            duration_s,
            mode: LoopMode::Sampled,
            keep_trace: true,
            sensor: None,
            sink: None,
            stop: None,
            label: None,
            injection: None,
        }
    }

    /// The same in `mode`.
    pub fn mode(self, mode: LoopMode) -> Self {
        Self { mode, ..self }
    }

    /// The same with the controller labelled `label`.
    pub fn label(self, label: &'a str) -> Self {
        Self {
            label: Some(label),
            ..self
        }
    }
}

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// A state or control became non-finite (the loop diverged).
    #[error(
        "the {plant}/{controller} run diverged at t = {} s: {what}",
        Num(crate::numbers::round_sig(*time_s, 12))
    )]
    Diverged {
        /// Plant.
        plant: PlantKind,
        /// Controller.
        controller: String,
        /// When.
        time_s: f64,
        /// What went wrong.
        what: String,
    },
    /// The timing is impossible.
    #[error("invalid loop timing: {0}")]
    Timing(String),
    /// The run cannot be set up (a controller that does not fit the model, a mode the plant
    /// does not support).
    #[error("{0}")]
    Setup(String),
}

fn ticks(step_s: f64, o: &LoopOptions<'_>) -> Result<(f64, usize), RunError> {
    if o.period_steps == 0 {
        return Err(RunError::Timing(
            "the control period must be at least one physics step".into(),
        ));
    }
    if !(step_s.is_finite() && step_s > 0.0) {
        return Err(RunError::Timing(format!(
            "physics step {step_s} s must be finite and > 0"
        )));
    }
    if !(o.duration_s.is_finite() && o.duration_s > 0.0) {
        return Err(RunError::Timing(format!(
            "duration {} s must be finite and > 0",
            o.duration_s
        )));
    }
    let period = step_s * o.period_steps as f64;
    let n = (o.duration_s / period).round();
    if !(1.0..=1e9).contains(&n) {
        return Err(RunError::Timing(format!(
            "duration {} s at a control period of {period} s gives {n} ticks (allowed 1..=1e9)",
            o.duration_s
        )));
    }
    Ok((period, n as usize))
}

const STATE_NAMES: [&str; 3] = ["the position", "the velocity", "the actuator force"];

fn diverged(plant: PlantKind, ctrl: &str, t: f64, what: String) -> RunError {
    RunError::Diverged {
        plant,
        controller: ctrl.to_owned(),
        time_s: t,
        what,
    }
}

fn check(plant: PlantKind, ctrl: &str, t: f64, m: &StateVector, u: f64) -> Result<(), RunError> {
    let what = match m.first_non_finite() {
        Some(i) => STATE_NAMES.get(i).copied().unwrap_or("an actuator state"),
        None if !u.is_finite() => "the control signal",
        None => return Ok(()),
    };
    Err(diverged(plant, ctrl, t, format!("{what} is not finite")))
}

/// How far a state may grow, as a multiple of its scale (the larger of 1, its initial size and
/// the reference's size), before the run ends `diverged`: an internal state that runs away
/// (unstable zero dynamics) stays finite for a long time while the output tracks.
pub const STATE_BOUND_FACTOR: f64 = 1e6;

/// What ends a run whose numbers are all finite but whose law no longer holds: the input gain
/// G1 changing sign or vanishing on the way (assumption A2 fails between two states the run
/// met: the law divides by G1), or a state past [`STATE_BOUND_FACTOR`] times its scale.
struct Guard {
    /// The sign of G1 at the first tick (0 before it, or for a law without G1).
    g1_first: f64,
    /// Each state's bound.
    bound: [f64; MAX_STATE],
}

impl Guard {
    fn new(x0: &StateVector, reference: &Reference, t0: f64) -> Self {
        let r = reference.sample(t0).d[0].abs();
        let mut bound = [f64::INFINITY; MAX_STATE];
        for (b, x) in bound.iter_mut().zip(x0.state()) {
            *b = STATE_BOUND_FACTOR * 1f64.max(x.abs()).max(r);
        }
        Self {
            g1_first: 0.0,
            bound,
        }
    }

    /// Why the run must end at this tick, if it must (`name`: a state's name in messages).
    fn check(
        &mut self,
        out: &ControlOutput,
        m: &StateVector,
        name: impl Fn(usize) -> String,
    ) -> Option<String> {
        if let Some(g1) = out.input_gain {
            if self.g1_first == 0.0 && g1.is_finite() && g1 != 0.0 {
                self.g1_first = g1.signum();
            } else if !(g1.is_finite() && g1.signum() == self.g1_first) {
                return Some(format!(
                    "the input gain G1 = L_g L_f^(rho-1) h is {} at the state {:?}, {} at the \
                     start: it changed sign or vanished on the way (assumption A2 fails there), \
                     and the law divides by it",
                    Num(g1),
                    m.state(),
                    if self.g1_first > 0.0 { "> 0" } else { "< 0" },
                ));
            }
        }
        let i = m
            .state()
            .iter()
            .zip(&self.bound)
            .position(|(x, b)| x.abs() > *b)?;
        Some(format!(
            "{} reached {}, more than {STATE_BOUND_FACTOR:e} times its scale (the larger of 1, \
             its initial size and the reference's): it grows without bound (the closed loop is \
             unstable, `ngpc analyze` gives its poles and margins; or, with more states than the \
             relative degree, the zero dynamics are)",
            name(i),
            ngpc_core::echo::Sig::new(m.state()[i]),
        ))
    }
}

/// The signal that asked the loop to stop, if one did.
#[inline]
fn stopped(stop: Option<&AtomicUsize>) -> Option<i32> {
    match stop.map(|s| s.load(Ordering::Relaxed)) {
        Some(0) | None => None,
        Some(sig) => Some(sig as i32),
    }
}

/// Runs a closed loop on any plant: sampled (the controller at its period, u held) or, where
/// the plant supports it, continuous. The controller sees what the sensor makes of the
/// measurement (if there is one); the trace keeps both the plant's truth and what it saw.
///
/// Generic over the plant so that a concrete plant's step is inlined into the loop; a
/// `&mut dyn Plant` works as well.
pub fn run_loop<P: Plant + ?Sized>(
    plant: &mut P,
    controller: Box<dyn Controller>,
    reference: &Reference,
    opts: LoopOptions<'_>,
) -> Result<Trace, RunError> {
    match opts.mode {
        LoopMode::Sampled => run_sampled(plant, controller, reference, opts),
        LoopMode::Continuous => {
            if opts.sensor.is_some() {
                return Err(RunError::Setup(
                    "a sensor model (noise, encoder, estimated velocity, delay) needs the sampled loop".into(),
                ));
            }
            if opts.injection.is_some() {
                return Err(RunError::Setup(
                    "an injection at the plant input needs the sampled loop".into(),
                ));
            }
            let kind = plant.kind();
            match plant.continuous() {
                Some(p) => run_continuous(p, controller.as_ref(), reference, opts),
                None => Err(RunError::Setup(format!(
                    "the continuous loop needs the model plant; the {kind} plant runs sampled"
                ))),
            }
        }
    }
}

fn info_of<P: Plant + ?Sized>(plant: &P) -> RunInfo {
    RunInfo {
        plant: plant.kind(),
        output: plant.output(),
        has_estimate: false,
        force_state: plant.force_state(),
        has_load: plant.has_load(),
        states: RunInfo::logged_states(plant.measure().state().len(), plant.force_state()),
        carriage: plant.carriage(),
    }
}

fn run_sampled<P: Plant + ?Sized>(
    plant: &mut P,
    controller: Box<dyn Controller>,
    reference: &Reference,
    opts: LoopOptions<'_>,
) -> Result<Trace, RunError> {
    let mut run = Sampled::new(&*plant, controller, reference, opts)?;
    for k in 0..run.n {
        if !run.before(k, plant)? {
            break;
        }
        for _ in 0..run.opts.period_steps {
            plant.step();
        }
        run.after(plant)?;
    }
    run.finish(plant)
}

/// One run of a batch: its controller, reference and options (noise, sink, stop).
pub struct BatchRun<'a> {
    /// The controller.
    pub controller: Box<dyn Controller>,
    /// The reference.
    pub reference: &'a Reference,
    /// Timing, noise, sink and stop (every run of a batch shares the control period; the
    /// durations may differ).
    pub opts: LoopOptions<'a>,
}

/// Runs one sampled loop per slider of `batch`, all stepped together: each slider's trace is
/// the trace of the same run alone, bit for bit. A run ends after its own ticks (the runs may
/// differ in duration, not in control period), or when it fails; its slider is then retired
/// ([`EngineBatch::retire`]) while the others go on.
pub fn run_batch(batch: &mut EngineBatch, runs: Vec<BatchRun<'_>>) -> Vec<Result<Trace, RunError>> {
    assert_eq!(batch.len(), runs.len(), "one run per slider");
    let mut results: Vec<Option<Result<Trace, RunError>>> = Vec::with_capacity(runs.len());
    let mut states: Vec<Option<Sampled<'_, '_>>> = Vec::with_capacity(runs.len());
    for (i, r) in runs.into_iter().enumerate() {
        match Sampled::new(&batch.slider(i), r.controller, r.reference, r.opts) {
            Ok(st) => {
                states.push(Some(st));
                results.push(None);
            }
            Err(e) => {
                states.push(None);
                results.push(Some(Err(e)));
            }
        }
    }
    let period_steps = states.iter().flatten().map(Sampled::period_steps).next();
    let Some(period_steps) = period_steps else {
        return results.into_iter().flatten().collect();
    };
    for (st, res) in states.iter_mut().zip(results.iter_mut()) {
        if st
            .as_ref()
            .is_some_and(|s| s.period_steps() != period_steps)
        {
            *st = None;
            *res = Some(Err(RunError::Setup(
                "the runs of a batch must share the control period".into(),
            )));
        }
    }
    let n = states
        .iter()
        .flatten()
        .map(Sampled::ticks)
        .max()
        .unwrap_or(0);
    // Ends run `i` now (its slider's state and time are the run's own end), with `err` if it
    // failed, and retires its slider.
    let end = |batch: &mut EngineBatch, i: usize, st: Sampled<'_, '_>, err: Option<RunError>| {
        let r = match err {
            Some(e) => Err(e),
            None => st.finish(&batch.slider(i)),
        };
        batch.retire(i);
        r
    };
    for k in 0..n {
        for i in 0..states.len() {
            let Some(st) = states[i].as_mut() else {
                continue;
            };
            match st.before(k, &mut batch.slider(i)) {
                Ok(true) => {}
                Ok(false) => {
                    let st = states[i].take().expect("running");
                    results[i] = Some(end(batch, i, st, None));
                }
                Err(e) => {
                    let st = states[i].take().expect("running");
                    results[i] = Some(end(batch, i, st, Some(e)));
                }
            }
        }
        if states.iter().all(Option::is_none) {
            break;
        }
        for _ in 0..period_steps {
            batch.step();
        }
        for i in 0..states.len() {
            let Some(st) = states[i].as_mut() else {
                continue;
            };
            let after = st.after(&batch.slider(i));
            if after.is_err() || k + 1 == st.ticks() {
                let st = states[i].take().expect("running");
                results[i] = Some(end(batch, i, st, after.err()));
            }
        }
    }
    results
        .into_iter()
        .map(|r| r.expect("every run ends within the longest run's ticks"))
        .collect()
}

/// What every loop does with its ticks: score each one, keep its row, hand rows to the sink,
/// and finish the trace with the metrics. The sampled and the continuous loop differ only in
/// how a tick's control is computed.
struct TickLog<'o> {
    trace: Trace,
    acc: MetricsAccumulator,
    sink: Option<&'o mut dyn RowSink>,
    keep_trace: bool,
    /// Rows of the trace already handed to the sink.
    sent: usize,
    /// Ticks completed.
    done: usize,
    /// The output's index in the state.
    yi: usize,
}

/// One finished control tick, as the log takes it.
struct TickRow {
    k: usize,
    t: f64,
    state: StateVector,
    seen: StateVector,
    r: f64,
    out: ControlOutput,
    xi: f64,
    u_applied: f64,
}

impl<'o> TickLog<'o> {
    /// For a run of `n` ticks of `period` from the plant's present time.
    fn new<P: Plant + ?Sized>(
        plant: &P,
        label: &str,
        reference: &Reference,
        (period, n): (f64, usize),
        opts: &mut LoopOptions<'o>,
    ) -> Self {
        let keep = opts.keep_trace || opts.sink.is_some();
        let cap = if opts.keep_trace { n } else { 0 };
        let t0 = plant.time_s();
        Self {
            trace: Trace::new(info_of(plant), label, period, cap, keep),
            acc: MetricsAccumulator::new(reference, t0, t0 + n as f64 * period, period),
            sink: opts.sink.take(),
            keep_trace: opts.keep_trace,
            sent: 0,
            done: 0,
            yi: plant.output().index(),
        }
    }

    fn label(&self) -> &str {
        &self.trace.label
    }

    /// Hands the rows gathered since the last call to the sink when a batch is full (or
    /// `flush`); drops them afterwards unless the trace keeps its rows.
    fn feed(&mut self, flush: bool) {
        if let Some(s) = self.sink.as_deref_mut() {
            let batch = s.batch_rows().max(1);
            let len = self.trace.len();
            if len > self.sent && (flush || len - self.sent >= batch) {
                s.rows(&self.trace, self.sent..len);
                self.sent = len;
                if !self.keep_trace {
                    self.trace.drop_rows();
                    self.sent = 0;
                }
            }
        }
    }

    /// A tick whose plant steps are done, with the truths after them (asked for only when the
    /// row is kept: they cost a contact query on the engine).
    #[inline]
    fn tick(&mut self, row: &TickRow, truth: impl FnOnce() -> Truth) {
        self.done = row.k + 1;
        if row.k == 0 {
            self.trace
                .set_has_estimate(row.out.disturbance_estimate.is_some());
        }
        let y = row.state.state()[self.yi];
        let out = row.out;
        self.acc.push(
            row.t,
            y,
            row.r - y,
            (out.u, row.u_applied),
            out.disturbance_estimate,
        );
        if self.trace.keeps() {
            self.trace.push(&Tick {
                t: row.t,
                state: row.state,
                seen: row.seen,
                y,
                r: row.r,
                out,
                u_applied: row.u_applied,
                truth: truth(),
                xi: row.xi,
                force_state: self.trace.info.force_state,
            });
            self.feed(false);
        }
    }

    /// Ends the run early with `e`, handing the sink what there is.
    fn fail(&mut self, e: RunError) -> RunError {
        self.feed(true);
        e
    }

    /// The trace with its metrics, after `period_steps` physics steps per completed tick.
    fn finish<P: Plant + ?Sized>(
        mut self,
        plant: &P,
        reference: &Reference,
        period_steps: u32,
    ) -> Result<Trace, RunError> {
        self.feed(true);
        let steps = self.done as u64 * period_steps as u64;
        finish(plant, &mut self.trace, &self.acc, reference, steps)?;
        Ok(self.trace)
    }
}

/// One sampled run in progress: what a control tick does before the plant's steps
/// ([`Sampled::before`]: measure, control, command) and after them ([`Sampled::after`]: check,
/// score, log), so that one plant or a batch of sliders stepped together drive it alike.
pub(crate) struct Sampled<'r, 'o> {
    opts: LoopOptions<'o>,
    reference: &'r Reference,
    ctrl: Running,
    log: TickLog<'o>,
    period: f64,
    n: usize,
    t0: f64,
    /// The tick in progress.
    tick: Option<TickRow>,
    /// Set at the first tick.
    guard: Option<Guard>,
    /// The process's progress meter's share of this run.
    meter: progress::Ticker,
}

impl<'r, 'o> Sampled<'r, 'o> {
    pub(crate) fn new<P: Plant + ?Sized>(
        plant: &P,
        controller: Box<dyn Controller>,
        reference: &'r Reference,
        mut opts: LoopOptions<'o>,
    ) -> Result<Self, RunError> {
        let (period, n) = ticks(plant.step_s(), &opts)?;
        let label = opts.label.unwrap_or(controller.kind().name());
        let log = TickLog::new(plant, label, reference, (period, n), &mut opts);
        Ok(Self {
            ctrl: Running::new(controller),
            t0: plant.time_s(),
            reference,
            log,
            period,
            n,
            tick: None,
            guard: None,
            meter: progress::Ticker::new(period),
            opts,
        })
    }

    /// The number of control ticks.
    pub(crate) fn ticks(&self) -> usize {
        self.n
    }

    /// Physics steps per control tick.
    pub(crate) fn period_steps(&self) -> u32 {
        self.opts.period_steps
    }

    /// Tick `k` up to the plant's steps; `false` when a signal stopped the run.
    pub(crate) fn before<P: Plant + ?Sized>(
        &mut self,
        k: usize,
        plant: &mut P,
    ) -> Result<bool, RunError> {
        if let Some(sig) = stopped(self.opts.stop) {
            self.log.trace.interrupted = Some(sig);
            return Ok(false);
        }
        self.meter.tick();
        let t = self.t0 + k as f64 * self.period;
        let m = plant.measure();
        let seen = match self.opts.sensor.as_deref_mut() {
            Some(s) => s.read(&m),
            None => m,
        };
        let r = self.reference.sample(t);
        let input = ControlInput {
            time_s: t,
            period_s: self.period,
            state: seen.state(),
            reference: &r,
        };
        let out = self.ctrl.update(&input);
        if let Err(e) = check(plant.kind(), self.log.label(), t, &m, out.u) {
            return Err(self.log.fail(e));
        }
        let guard = self
            .guard
            .get_or_insert_with(|| Guard::new(&m, self.reference, t));
        if let Some(what) = guard.check(&out, &m, |i| plant.state_name(i)) {
            let e = diverged(plant.kind(), self.log.label(), t, what);
            return Err(self.log.fail(e));
        }
        let xi = self.ctrl.state();
        let w = self
            .opts
            .injection
            .map_or(0.0, |inj| inj.at(k as f64 * self.period));
        let u_applied = plant.command(out.u + w);
        // The loop is broken at the plant input: the controller's state reads the u it
        // commanded, as the actuator applied it (w = 0 without an injection: u_applied itself).
        self.ctrl.commit(&input, u_applied - w);
        self.tick = Some(TickRow {
            k,
            t,
            state: m,
            seen,
            r: r.d[0],
            out,
            xi,
            u_applied,
        });
        Ok(true)
    }

    /// Tick in progress, after the plant's steps.
    pub(crate) fn after<P: Plant + ?Sized>(&mut self, plant: &P) -> Result<(), RunError> {
        // Read in place: the row is a few hundred bytes, moving it out costs a memcpy a tick.
        let row = self.tick.as_ref().expect("before, then after");
        if let Some(what) = plant.fault() {
            let e = diverged(plant.kind(), self.log.label(), row.t + self.period, what);
            return Err(self.log.fail(e));
        }
        self.log.tick(row, || plant.truth());
        self.tick = None;
        Ok(())
    }

    /// The run's trace, with its metrics.
    pub(crate) fn finish<P: Plant + ?Sized>(self, plant: &P) -> Result<Trace, RunError> {
        self.log
            .finish(plant, self.reference, self.opts.period_steps)
    }
}

/// The law evaluated at every integrator stage.
struct Continuous<'a> {
    ctrl: &'a dyn Controller,
    reference: &'a Reference,
    period_s: f64,
    actuator: Actuator,
    velocity_limit_m_s: f64,
}

impl Continuous<'_> {
    fn at(&self, t: f64, x: &[f64], xi: f64) -> (ControlOutput, f64, f64, f64) {
        let r = self.reference.sample(t);
        let input = ControlInput {
            time_s: t,
            period_s: self.period_s,
            state: x,
            reference: &r,
        };
        let out = self.ctrl.law(&input, xi);
        let (f, applied) = self.actuator.apply(out.u);
        let f = self.actuator.within_velocity_limit(
            x.get(1).copied().unwrap_or(0.0),
            f,
            self.velocity_limit_m_s,
        );
        let rate = self.ctrl.state_rate(&input, xi, applied);
        (out, f, applied, rate)
    }
}

impl Drive for Continuous<'_> {
    fn eval(&mut self, t: f64, x: &[f64], xi: f64) -> (f64, f64, f64) {
        let (_, f, applied, rate) = self.at(t, x, xi);
        (f, applied, rate)
    }
}

/// The continuous loop: the controller's state ξ is integrated by RK4 together with the
/// plant; rows are logged every `period_steps` steps.
fn run_continuous(
    plant: &mut dyn ContinuousPlant,
    controller: &dyn Controller,
    reference: &Reference,
    mut opts: LoopOptions<'_>,
) -> Result<Trace, RunError> {
    let (period, n) = ticks(plant.step_s(), &opts)?;
    let label = opts.label.unwrap_or(controller.kind().name());
    let mut log = TickLog::new(&*plant, label, reference, (period, n), &mut opts);
    let mut drive = Continuous {
        ctrl: controller,
        reference,
        period_s: period,
        actuator: plant.actuator(),
        velocity_limit_m_s: plant.velocity_limit_m_s(),
    };
    let t0 = plant.time_s();
    {
        let m = plant.measure();
        let r = reference.sample(t0);
        let input = ControlInput {
            time_s: t0,
            period_s: period,
            state: m.state(),
            reference: &r,
        };
        plant.set_controller_state(controller.initial_state(&input));
    }
    let mut guard = Guard::new(&plant.measure(), reference, t0);
    let mut meter = progress::Ticker::new(period);
    for k in 0..n {
        if let Some(sig) = stopped(opts.stop) {
            log.trace.interrupted = Some(sig);
            break;
        }
        meter.tick();
        let t = t0 + k as f64 * period;
        let m = plant.measure();
        let xi = plant.controller_state();
        let (out, _, u_applied, _) = drive.at(t, m.state(), xi);
        if let Err(e) = check(PlantKind::Model, log.label(), t, &m, out.u) {
            return Err(log.fail(e));
        }
        if let Some(what) = guard.check(&out, &m, |i| plant.state_name(i)) {
            return Err(log.fail(diverged(PlantKind::Model, log.label(), t, what)));
        }
        for _ in 0..opts.period_steps {
            plant.step_driven(&mut drive);
        }
        let row = TickRow {
            k,
            t,
            state: m,
            seen: m,
            r: reference.sample(t).d[0],
            out,
            xi,
            u_applied,
        };
        log.tick(&row, || plant.truth());
    }
    log.finish(&*plant, reference, opts.period_steps)
}

fn finish<P: Plant + ?Sized>(
    plant: &P,
    trace: &mut Trace,
    acc: &MetricsAccumulator,
    reference: &Reference,
    steps: u64,
) -> Result<(), RunError> {
    let (m, end) = (plant.measure(), plant.time_s());
    trace.steps = steps;
    trace.final_state = m;
    trace.final_truth = plant.truth();
    trace.end_time_s = end;
    check(trace.plant(), &trace.label, end, &m, 0.0)?;
    let y = m.state()[plant.output().index()];
    trace.final_output = y;
    let metrics = acc.finish(y, reference.sample(end).d[0], end);
    // A state that stays finite can still drive a metric past f64's range.
    for (name, v) in [
        ("the IAE (∫|e| dt)", metrics.iae),
        ("the ISE (∫e² dt)", metrics.ise),
        ("max |u|", metrics.max_abs_u),
    ] {
        if !v.is_finite() {
            return Err(diverged(
                trace.plant(),
                &trace.label,
                end,
                format!("{name} overflowed"),
            ));
        }
    }
    trace.metrics = Some(metrics);
    Ok(())
}
