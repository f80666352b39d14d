//! The loop's frequency response measured by stepped-sine injection at the plant input, on
//! either plant (Simulink Control Design's `frestimate` with a sine stream, here on a physics
//! engine too): for each point (ω, A) one closed-loop run in which the plant receives
//! `u_plant = u_controller + A·sin(ω·t_k)`, held over each control period (ZOH), while the
//! controller's state advances with its own command (the loop broken at the plant input, as
//! [`super::linear`] linearises it).
//!
//! Each run starts **at** the operating point: the plant's state set to it, the reference held
//! at its output, the controller started bumpless there ([`started_at`]: its first u is the
//! operating point's). The first [`MeasureOptions::settle_s`] s, and at least
//! [`MeasureOptions::settle_periods`] periods, are discarded: the injection's own start-up
//! transient decays with the closed loop's poles, and the steady response is periodic only
//! after it. Then the fundamental of u_controller and of u_plant is taken over a window of
//! whole periods (see [`Measured::window_mismatch`]), and the measured loop transfer is
//!
//! ```text
//! L(jω) = −U_controller(ω) / U_plant(ω)
//! ```
//!
//! the loop broken at the plant input with negative feedback, so that the sensitivity is
//! `1/(1 + L)` (python-control's `margin(L)` applies). The loop measured is the **sampled**
//! loop at the scenario's control period whatever `[timing] model_loop` says: the controller
//! sees the plant at the ticks and holds u, so L is the discrete loop `L(e^{jωT})` of the
//! zero-order hold (at ω well below π/T it tends to the continuous L(jω) with a lag of about
//! ωT/2 more phase). What the scenario's plant has — friction, the effort limit, its sensor
//! (noise, encoder, delay), its loads — is in the loop measured: noise adds to
//! [`Measured::distortion`], a load that changes during the run disturbs it.
//!
//! The points run in parallel: on the model plant one run per point on the pool
//! ([`crate::run::on_pool`]); on the engine as sliders of [`ngpc_sim::plant::EngineBatch`]es
//! stepped together, one batch per thread. Every run is the same as alone, bit for bit, so
//! the results do not depend on the thread count or on which other points are measured.
//! [`Recorder`] records the runs, their injection and the results for the Rerun
//! viewer.

mod fit;
mod record;

pub use record::{Record, Recorder};

use std::sync::atomic::AtomicUsize;

use crate::error::StudyError;
use fit::Accumulator;
use ngpc_core::model::{MAX_STATE, ModelSpec};
use ngpc_core::reference::Reference;
use ngpc_output::recording::StreamSink;
use ngpc_scenario::{MAX_DURATION_S, MAX_STEPS, Scenario};
use ngpc_sim::control::{ControlInput, ControlOutput, Controller, ControllerKind, ControllerSpec};
use ngpc_sim::input::Num;
use ngpc_sim::plant::{EngineBatch, PlantKind};
use ngpc_sim::signals::{RowSink, Signal, Trace};
use ngpc_sim::{BatchRun, Injection, LoopMode, LoopOptions, RunError};

/// One point of a measurement: the injection's frequency and amplitude.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Point {
    /// Angular frequency in rad/s (finite, > 0 and below the control rate's Nyquist
    /// frequency π/T).
    pub omega_rad_s: f64,
    /// Amplitude of the injected sine, in u's unit (finite, > 0).
    pub amplitude: f64,
}

/// Where the loop is measured (given by the caller, e.g. [`super::rest_point`]): the plant's
/// state, the u that holds it there (the run starts with it, [`started_at`]) and the output
/// the reference is held at.
pub use super::linear::OperatingPoint;

/// How a measurement goes.
#[derive(Clone, Copy, Debug)]
pub struct MeasureOptions<'a> {
    /// Time discarded before the window, in s (default 1 s: the default scenario's slowest
    /// designed pole, −8 s⁻¹ of NGPC's r = 3, T = 1 s error polynomial, leaves e⁻⁸ ≈ 3e-4 of
    /// the start-up transient). Give the loop's settling time where it is known.
    pub settle_s: f64,
    /// At least this many periods of the injection are discarded too (default 3).
    pub settle_periods: u32,
    /// The window holds at least this many periods (default 4), and at most twice as many
    /// where more come nearer to a whole number of ticks ([`Measured::window_mismatch`]).
    pub window_periods: u32,
    /// Threads (0: one per core); the results do not depend on it.
    pub threads: usize,
    /// Stops every run at its next tick when set non-zero (a signal number): the measurement
    /// then ends with [`MeasureError::Interrupted`].
    pub stop: Option<&'a AtomicUsize>,
}

impl Default for MeasureOptions<'_> {
    fn default() -> Self {
        Self {
            settle_s: 1.0,
            settle_periods: 3,
            window_periods: 4,
            threads: 0,
            stop: None,
        }
    }
}

/// A window is accepted once the periods it holds and its ticks differ by at most this share
/// of its length (1e-4); otherwise the nearest of the period counts tried is taken.
pub const WINDOW_MISMATCH_TARGET: f64 = 1e-4;

/// The measured loop transfer at one point.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Measured {
    /// The plant it was measured on.
    pub plant: PlantKind,
    /// The injection's amplitude, in u's unit.
    pub amplitude: f64,
    /// The injection's angular frequency, in rad/s.
    pub omega_rad_s: f64,
    /// `20·log10|L|` in dB (−∞ where u_controller has no fundamental: a carriage that never
    /// broke away).
    pub gain_db: f64,
    /// `arg L` in degrees, in (−360, 0] (not unwrapped across points: a caller that draws a
    /// Bode phase unwraps it along its frequencies); NaN where the gain is −∞.
    pub phase_deg: f64,
    /// The share of u_controller's AC energy over the window (its mean removed) outside the
    /// fundamental, in [0, 1]: 0 for a linear loop without noise.
    pub distortion: f64,
    /// L's real part.
    pub loop_re: f64,
    /// L's imaginary part.
    pub loop_im: f64,
    /// What was discarded before the window, in s.
    pub settle_s: f64,
    /// Whole periods in the window.
    pub window_periods: u32,
    /// Control ticks in the window.
    pub window_ticks: usize,
    /// How far the window's ticks are from its whole periods, as a share of its length
    /// (≤ half a tick). The fit removes the leakage of a tone and a constant exactly whatever
    /// it is; harmonics, noise and what is left of the transient leak into the fundamental by
    /// about this share of their amplitude.
    pub window_mismatch: f64,
    /// The share of the window's ticks at which the effort limit cut u_plant (the injection
    /// then is not all the plant got).
    pub saturated_fraction: f64,
    /// How far the loop transfer fitted over the window's first half is from the one over its
    /// second half, as a share of |L|: ~0 for a steady response; a start-up transient (or
    /// noise) that the window has not outlasted makes the halves part.
    pub halves_mismatch: f64,
    /// Why the point is not a measurement of the loop (`null`: it is): what the fit leaves of
    /// u_controller has an RMS above the injection's amplitude (a transient or noise swamps
    /// the response), or the halves part by more than [`UNSTEADY_ABOVE`]. (`halves_mismatch` is NaN, JSON `null`, where a half
    /// is too short to fit.)
    pub unreliable: Option<String>,
}

/// A point whose halves part by more than this share of |L| (5 %) is marked unreliable: the
/// window is not a steady response to the injection.
pub const UNSTEADY_ABOVE: f64 = 0.05;

/// Why a measurement could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MeasureError {
    /// A frequency at or above the control rate's Nyquist frequency.
    #[error(
        "point {index}: ω = {} rad/s is not below the control rate's Nyquist frequency π/T = {} \
         rad/s (control period T = {} s): the controller samples the loop at T, so a higher \
         frequency is seen as a lower one",
        Num(*.omega_rad_s), Num(*.nyquist_rad_s), Num(*.period_s)
    )]
    AboveNyquist {
        /// The point's position in the list.
        index: usize,
        /// Its frequency, rad/s.
        omega_rad_s: f64,
        /// π/T, rad/s.
        nyquist_rad_s: f64,
        /// The control period T, s.
        period_s: f64,
    },
    /// A point's value out of range.
    #[error("point {index}: {field} = {} is invalid: {allowed}", Num(*.value))]
    Point {
        /// The point's position in the list.
        index: usize,
        /// Which value.
        field: &'static str,
        /// The value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A frequency below π/T that the window's ticks still alias onto π/T.
    #[error(
        "point {index}: ω = {} rad/s is too close to the control rate's Nyquist frequency π/T = {} \
         rad/s (T = {} s): on the {ticks} ticks of its window the sine and the cosine at ω are \
         one column, so its phase cannot be told; measure at most {} rad/s",
        Num(*.omega_rad_s), Num(*.nyquist_rad_s), Num(*.period_s), Num(*.highest_rad_s)
    )]
    NearNyquist {
        /// The point's position in the list.
        index: usize,
        /// Its frequency, rad/s.
        omega_rad_s: f64,
        /// π/T, rad/s.
        nyquist_rad_s: f64,
        /// The control period T, s.
        period_s: f64,
        /// The window's ticks.
        ticks: usize,
        /// A frequency below it that its window does separate, rad/s.
        highest_rad_s: f64,
    },
    /// A frequency so low that its run would exceed the simulation's bounds.
    #[error(
        "point {index}: ω = {} rad/s needs {} s of simulated time ({} s settling, then {periods} \
         periods), more than the {} s and {} physics steps a run may take; measure above {} rad/s",
        Num(*.omega_rad_s), Num(*.duration_s), Num(*.settle_s), Num(MAX_DURATION_S),
        Num(MAX_STEPS), Num(*.lowest_rad_s)
    )]
    TooLong {
        /// The point's position in the list.
        index: usize,
        /// Its frequency, rad/s.
        omega_rad_s: f64,
        /// What it would take, s.
        duration_s: f64,
        /// Of which settling, s.
        settle_s: f64,
        /// Whole periods of the window.
        periods: u32,
        /// The lowest frequency that fits, rad/s.
        lowest_rad_s: f64,
    },
    /// The operating point, the options, the plant or the controller do not fit the scenario.
    #[error("{0}")]
    BadInput(String),
    /// A run failed (diverged, left its joint limits).
    #[error("the measurement at ω = {} rad/s, A = {}: {error}", Num(*.omega_rad_s), Num(*.amplitude))]
    Run {
        /// The point's frequency, rad/s.
        omega_rad_s: f64,
        /// Its amplitude.
        amplitude: f64,
        /// Why.
        error: RunError,
    },
    /// A run whose window cannot give a loop transfer (u_plant without a fundamental).
    #[error("{0}")]
    Unmeasurable(String),
    /// A signal stopped the runs.
    #[error("interrupted by {}", crate::run::signal_name(*.0))]
    Interrupted(i32),
    /// The recording could not be written.
    #[error("{0}")]
    Output(String),
}

impl From<MeasureError> for StudyError {
    /// Bad input (a point, the operating point, the options) is refused; a run that failed or
    /// a recording that could not be written failed; a signal interrupted it.
    fn from(e: MeasureError) -> Self {
        match e {
            MeasureError::AboveNyquist { .. }
            | MeasureError::NearNyquist { .. }
            | MeasureError::Point { .. }
            | MeasureError::TooLong { .. }
            | MeasureError::BadInput(_) => StudyError::Refused(e.to_string()),
            MeasureError::Interrupted(sig) => StudyError::Interrupted(sig),
            MeasureError::Run { .. } | MeasureError::Unmeasurable(_) | MeasureError::Output(_) => {
                StudyError::Failed(e.to_string())
            }
        }
    }
}

/// `inner`, started bumpless at `u0`: its state ξ at the first tick is the one at which its
/// law gives `u0` there (the law is affine in ξ for every controller of the family — an
/// observer's z, an integral ∫e — so one secant step finds it, to rounding). A controller
/// without a state is unchanged. Every other call goes to `inner`.
pub fn started_at(inner: Box<dyn Controller>, u0: f64) -> Box<dyn Controller> {
    if inner.has_state() {
        Box::new(StartedAt { inner, u0 })
    } else {
        inner
    }
}

struct StartedAt {
    inner: Box<dyn Controller>,
    u0: f64,
}

impl Controller for StartedAt {
    fn kind(&self) -> ControllerKind {
        self.inner.kind()
    }
    fn has_state(&self) -> bool {
        true
    }
    fn initial_state(&self, input: &ControlInput<'_>) -> f64 {
        let xi = self.inner.initial_state(input);
        let ua = self.inner.law(input, xi).u;
        let h = xi.abs().max(1.0);
        let slope = (self.inner.law(input, xi + h).u - ua) / h;
        let at = xi + (self.u0 - ua) / slope;
        if slope != 0.0 && at.is_finite() {
            at
        } else {
            xi
        }
    }
    #[inline]
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        self.inner.law(input, xi)
    }
    fn state_rate(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        self.inner.state_rate(input, xi, u_applied)
    }
    fn advance(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        self.inner.advance(input, xi, u_applied)
    }
}

/// One point's run, planned: its injection, how long it settles and where its window is.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Planned {
    point: Point,
    /// Ticks discarded.
    settle_ticks: usize,
    /// Whole periods and ticks of the window, which follows the settling.
    periods: u32,
    window_ticks: usize,
    mismatch: f64,
}

impl Planned {
    fn ticks(&self) -> usize {
        self.settle_ticks + self.window_ticks
    }
    fn injection(&self) -> Injection {
        Injection {
            amplitude: self.point.amplitude,
            omega_rad_s: self.point.omega_rad_s,
        }
    }
}

/// The window of at least `m0` whole periods of `ticks_per_period` ticks that comes nearest
/// to a whole number of ticks: the first count in `m0..=2·m0` within
/// [`WINDOW_MISMATCH_TARGET`], else the nearest. `(periods, ticks, mismatch)`.
fn window(ticks_per_period: f64, m0: u32) -> (u32, usize, f64) {
    let mut best = (m0, 0usize, f64::INFINITY);
    for m in m0..=2 * m0 {
        let exact = m as f64 * ticks_per_period;
        let n = exact.round().max(1.0);
        let mismatch = (n - exact).abs() / exact;
        if mismatch < best.2 {
            best = (m, n as usize, mismatch);
        }
        if mismatch <= WINDOW_MISMATCH_TARGET {
            break;
        }
    }
    best
}

fn plan(
    index: usize,
    p: Point,
    sc: &Scenario,
    o: &MeasureOptions<'_>,
) -> Result<Planned, MeasureError> {
    let period_s = sc.period_s();
    let bad = |field, value, allowed| MeasureError::Point {
        index,
        field,
        value,
        allowed,
    };
    if !(p.amplitude.is_finite() && p.amplitude > 0.0) {
        return Err(bad("amplitude", p.amplitude, "finite and > 0, in u's unit"));
    }
    if !(p.omega_rad_s.is_finite() && p.omega_rad_s > 0.0) {
        return Err(bad("omega_rad_s", p.omega_rad_s, "finite and > 0 rad/s"));
    }
    let nyquist_rad_s = std::f64::consts::PI / period_s;
    if p.omega_rad_s >= nyquist_rad_s {
        return Err(MeasureError::AboveNyquist {
            index,
            omega_rad_s: p.omega_rad_s,
            nyquist_rad_s,
            period_s,
        });
    }
    let period_of_sine = std::f64::consts::TAU / p.omega_rad_s;
    let settle_s = o.settle_s.max(o.settle_periods as f64 * period_of_sine);
    // The longest a run may be, in s: the duration and physics-step bounds of a scenario.
    let limit_s = MAX_DURATION_S.min(MAX_STEPS * sc.step_s);
    let needed_s = settle_s + 2.0 * o.window_periods as f64 * period_of_sine;
    if needed_s > limit_s {
        let per_rad =
            (o.settle_periods as f64 + 2.0 * o.window_periods as f64) * std::f64::consts::TAU;
        return Err(MeasureError::TooLong {
            index,
            omega_rad_s: p.omega_rad_s,
            duration_s: needed_s,
            settle_s,
            periods: o.window_periods,
            lowest_rad_s: per_rad / (limit_s - o.settle_s).max(f64::MIN_POSITIVE),
        });
    }
    let planned = |omega: f64| {
        let period_of_sine = std::f64::consts::TAU / omega;
        let settle_s = o.settle_s.max(o.settle_periods as f64 * period_of_sine);
        let (periods, window_ticks, mismatch) = window(period_of_sine / period_s, o.window_periods);
        Planned {
            point: Point {
                omega_rad_s: omega,
                amplitude: p.amplitude,
            },
            settle_ticks: (settle_s / period_s).ceil() as usize,
            periods,
            window_ticks,
            mismatch,
        }
    };
    let separates = |q: &Planned| {
        fit::separable(
            q.settle_ticks,
            q.window_ticks,
            q.point.omega_rad_s,
            period_s,
        )
    };
    let planned_here = planned(p.omega_rad_s);
    if !separates(&planned_here) {
        // Step down from π/T by doubling gaps to a frequency whose own window separates.
        let mut gap = nyquist_rad_s - p.omega_rad_s;
        let mut highest = f64::NAN;
        for _ in 0..80 {
            gap *= 2.0;
            let w = nyquist_rad_s - gap;
            if w <= 0.0 {
                break;
            }
            if separates(&planned(w)) {
                highest = w;
                break;
            }
        }
        return Err(MeasureError::NearNyquist {
            index,
            omega_rad_s: p.omega_rad_s,
            nyquist_rad_s,
            period_s,
            ticks: planned_here.window_ticks,
            highest_rad_s: highest,
        });
    }
    Ok(planned_here)
}

/// The options checked.
fn check_options(o: &MeasureOptions<'_>) -> Result<(), MeasureError> {
    if !(o.settle_s.is_finite() && o.settle_s >= 0.0) {
        return Err(MeasureError::BadInput(format!(
            "settle_s = {}: the settling time must be finite and ≥ 0 s",
            Num(o.settle_s)
        )));
    }
    if o.window_periods == 0 {
        return Err(MeasureError::BadInput(
            "window_periods = 0: the window must hold at least one period".into(),
        ));
    }
    Ok(())
}

/// The operating point checked against the scenario's model and plant.
fn check_operating_point(
    sc: &Scenario,
    plant: PlantKind,
    op: &OperatingPoint,
) -> Result<(), MeasureError> {
    let n = sc.nominal.slider().state_dim();
    if op.state.len() != n {
        return Err(MeasureError::BadInput(format!(
            "the operating point has {} state entries; the {} model of {} has {n}",
            op.state.len(),
            sc.nominal.kind(),
            sc.source.display()
        )));
    }
    if let Some(i) = op.state.iter().position(|v| !v.is_finite()) {
        return Err(MeasureError::BadInput(format!(
            "the operating point's state entry {i} is {}: it must be finite",
            Num(op.state[i])
        )));
    }
    for (what, v) in [("u", op.u), ("output", op.output)] {
        if !v.is_finite() {
            return Err(MeasureError::BadInput(format!(
                "the operating point's {what} is {}: it must be finite",
                Num(v)
            )));
        }
    }
    if sc.true_model.kind() != sc.nominal.kind() {
        return Err(MeasureError::BadInput(format!(
            "the plant is a \"{}\" and the nominal model a \"{}\": they must be one family",
            sc.true_model.kind(),
            sc.nominal.kind()
        )));
    }
    if plant == PlantKind::Engine
        && let ModelSpec::Formula(m) = &sc.nominal
        && !m.has_slider()
    {
        return Err(MeasureError::BadInput(format!(
            "--plant engine: {} has a formula model without `slider`, which runs on the model \
             plant only",
            sc.source.display()
        )));
    }
    Ok(())
}

/// Measures the loop of `controller` on `plant` at `op`, one run per point, the points in
/// parallel (see the module's documentation); the results in the order of `points`.
pub fn measure(
    sc: &Scenario,
    controller: &ControllerSpec,
    plant: PlantKind,
    op: &OperatingPoint,
    points: &[Point],
    opts: &MeasureOptions<'_>,
) -> Result<Vec<Measured>, MeasureError> {
    measure_with(sc, controller, plant, op, points, opts, None)
}

/// The simulated time a measurement of `points` runs (each point's settling and window), s, for
/// a progress meter planned before the measurements start; a point the measurement would refuse
/// counts 0 (the measurement says why).
pub fn planned_time_s(sc: &Scenario, points: &[Point], opts: &MeasureOptions<'_>) -> f64 {
    points
        .iter()
        .enumerate()
        .filter_map(|(i, p)| plan(i, *p, sc, opts).ok())
        .map(|p| p.ticks() as f64 * sc.period_s())
        .sum()
}

/// [`measure`], the runs of the points it picks recorded by `rec` when given.
fn measure_with(
    sc: &Scenario,
    controller: &ControllerSpec,
    plant: PlantKind,
    op: &OperatingPoint,
    points: &[Point],
    opts: &MeasureOptions<'_>,
    rec: Option<&mut Recorder>,
) -> Result<Vec<Measured>, MeasureError> {
    check_options(opts)?;
    check_operating_point(sc, plant, op)?;
    let plans = points
        .iter()
        .enumerate()
        .map(|(i, p)| plan(i, *p, sc, opts))
        .collect::<Result<Vec<_>, _>>()?;
    // Built once here, so that a controller that does not fit is refused before any run.
    ngpc_sim::control::build_controller(controller, &sc.nominal)
        .map_err(|e| MeasureError::BadInput(format!("{}: {e}", controller.label)))?;
    if plant == PlantKind::Engine {
        sc.try_engine_plant().map_err(|e| {
            MeasureError::BadInput(format!("{}: plant.urdf: {e}", sc.source.display()))
        })?;
    }
    let job = Job {
        sc,
        spec: controller,
        op,
        reference: Reference::Step {
            amplitude: 0.0,
            time_s: 0.0,
            initial: op.output,
        },
        opts,
    };
    let mut sinks: Vec<Option<StreamSink>> = match rec {
        Some(r) => r.sinks(sc, controller, plant, &plans)?,
        None => plans.iter().map(|_| None).collect(),
    };
    let windows = match plant {
        PlantKind::Model => job.on_model(&plans, &mut sinks),
        PlantKind::Engine => job.on_engine(&plans, &mut sinks),
    }?;
    drop(sinks);
    plans
        .iter()
        .zip(windows)
        .map(|(p, w)| w.measured(plant, p, sc.period_s()))
        .collect()
}

/// What every run of one measurement shares.
struct Job<'a> {
    sc: &'a Scenario,
    spec: &'a ControllerSpec,
    op: &'a OperatingPoint,
    reference: Reference,
    opts: &'a MeasureOptions<'a>,
}

/// One run's window, its sums accumulated from its rows while it runs (no tick kept); its
/// rows handed on to a recording.
struct Collect {
    plan: Planned,
    period_s: f64,
    sums: Accumulator,
    saturated: usize,
    forward: Option<StreamSink>,
}

impl RowSink for Collect {
    fn batch_rows(&self) -> usize {
        self.forward
            .as_ref()
            .map_or(ngpc_output::BATCH_ROWS, RowSink::batch_rows)
    }
    fn rows(&mut self, trace: &Trace, range: std::ops::Range<usize>) {
        let (from, to) = (self.plan.settle_ticks, self.plan.ticks());
        let (uc, up) = (trace.col(Signal::UCommanded), trace.col(Signal::UApplied));
        let inj = self.plan.injection();
        for r in range.clone() {
            let k = trace.first_tick() + r;
            if (from..to).contains(&k) {
                self.sums.push(k, [uc[r], up[r]]);
                let asked = uc[r] + inj.at(k as f64 * self.period_s);
                if asked.to_bits() != up[r].to_bits() {
                    self.saturated += 1;
                }
            }
        }
        if let Some(f) = self.forward.as_mut() {
            f.rows(trace, range);
        }
    }
}

impl Collect {
    fn new(plan: Planned, period_s: f64, forward: Option<StreamSink>) -> Self {
        Self {
            plan,
            period_s,
            sums: Accumulator::new(
                plan.settle_ticks,
                plan.window_ticks,
                plan.point.omega_rad_s,
                period_s,
            ),
            saturated: 0,
            forward,
        }
    }

    /// The window's sums, once its run has ended.
    fn window(self) -> Window {
        Window {
            sums: self.sums,
            saturated: self.saturated,
        }
    }
}

/// One run's window: the sums of u_controller and u_plant over its ticks.
struct Window {
    sums: Accumulator,
    saturated: usize,
}

/// `L = −C/P` from the phasors of u_controller and u_plant (`None`: P is 0).
fn loop_of(c: (f64, f64), q: (f64, f64)) -> Option<(f64, f64)> {
    let (pr, pi) = q;
    let den = pr * pr + pi * pi;
    if den == 0.0 {
        return None;
    }
    let (cr, ci) = c;
    Some((-(cr * pr + ci * pi) / den, -(ci * pr - cr * pi) / den))
}

impl Window {
    /// The measured loop transfer of a run planned as `p`.
    fn measured(
        self,
        plant: PlantKind,
        p: &Planned,
        period_s: f64,
    ) -> Result<Measured, MeasureError> {
        let (omega, amplitude) = (p.point.omega_rad_s, p.point.amplitude);
        let fail = |why: String| {
            MeasureError::Unmeasurable(format!(
                "ω = {} rad/s, A = {}: {why}",
                Num(omega),
                Num(amplitude)
            ))
        };
        if self.sums.seen() != p.window_ticks {
            return Err(fail(format!(
                "the run gave {} of its window's {} ticks",
                self.sums.seen(),
                p.window_ticks
            )));
        }
        let [c, q] = self.sums.fit().ok_or_else(|| {
            fail(
                "the window's ticks cannot tell its sine from its cosine (too close to 0 or π/T)"
                    .into(),
            )
        })?;
        // L = −C/P.
        let (re, im) = loop_of(c.phasor, q.phasor)
            .ok_or_else(|| fail("u_plant has no fundamental (the effort limit holds it)".into()))?;
        let halves_mismatch = self
            .sums
            .fit_halves()
            .and_then(|[a, b]| {
                let (ar, ai) = loop_of(a[0].phasor, a[1].phasor)?;
                let (br, bi) = loop_of(b[0].phasor, b[1].phasor)?;
                Some((ar - br).hypot(ai - bi) / re.hypot(im))
            })
            // Halves that cannot be fitted are not compared (NaN: not checked).
            .unwrap_or(f64::NAN);
        let unreliable = if c.residual_rms > amplitude {
            Some(format!(
                "swamped: the part of u_controller not at ω (RMS {}) is larger than the injection ({}): a start-up transient or noise, not the loop's response (a larger amplitude or a longer settling helps)",
                ngpc_sim::input::Sig::new(c.residual_rms),
                ngpc_sim::input::Sig::new(amplitude)
            ))
        } else if halves_mismatch > UNSTEADY_ABOVE {
            Some(format!(
                "not a steady response: the loop fitted over the window's two halves differs by {} % of |L| (a start-up transient, or noise, larger than the injection's response; a larger amplitude or a longer settling helps)",
                ngpc_sim::input::Sig::new(100.0 * halves_mismatch)
            ))
        } else {
            None
        };
        let mut phase_deg = im.atan2(re).to_degrees();
        if phase_deg > 0.0 {
            phase_deg -= 360.0;
        }
        if re == 0.0 && im == 0.0 {
            phase_deg = f64::NAN;
        }
        Ok(Measured {
            plant,
            amplitude,
            omega_rad_s: omega,
            gain_db: 20.0 * re.hypot(im).log10(),
            phase_deg,
            distortion: c.distortion,
            loop_re: re,
            loop_im: im,
            settle_s: p.settle_ticks as f64 * period_s,
            window_periods: p.periods,
            window_ticks: p.window_ticks,
            window_mismatch: p.mismatch,
            saturated_fraction: self.saturated as f64 / p.window_ticks as f64,
            halves_mismatch,
            unreliable,
        })
    }
}

impl<'a> Job<'a> {
    /// The controller of a run: built for the nominal model, started bumpless at the
    /// operating point's u.
    fn controller(&self) -> Result<Box<dyn Controller>, MeasureError> {
        let c = ngpc_sim::control::build_controller(self.spec, &self.sc.nominal)
            .map_err(|e| MeasureError::BadInput(format!("{}: {e}", self.spec.label)))?;
        Ok(started_at(c, self.op.u))
    }

    /// A run's loop options: the scenario's period, the point's duration and injection.
    fn loop_options<'o>(
        &self,
        p: &Planned,
        sensor: Option<&'o mut ngpc_sim::sensor::Sensor>,
        sink: &'o mut Collect,
    ) -> LoopOptions<'o>
    where
        'a: 'o,
    {
        let spec: &'a ControllerSpec = self.spec;
        LoopOptions {
            period_steps: self.sc.period_steps,
            duration_s: p.ticks() as f64 * self.sc.period_s(),
            mode: LoopMode::Sampled,
            keep_trace: false,
            sensor,
            sink: Some(sink as &mut dyn RowSink),
            stop: self.opts.stop,
            label: Some(&spec.label),
            injection: Some(p.injection()),
        }
    }

    /// What a run's result means for the measurement.
    fn ended(&self, p: &Planned, r: Result<Trace, RunError>) -> Result<(), MeasureError> {
        let trace = r.map_err(|error| MeasureError::Run {
            omega_rad_s: p.point.omega_rad_s,
            amplitude: p.point.amplitude,
            error,
        })?;
        match trace.interrupted {
            Some(sig) => Err(MeasureError::Interrupted(sig)),
            None => Ok(()),
        }
    }

    /// Every point on the model plant: one run each, on the pool.
    fn on_model(
        &self,
        plans: &[Planned],
        sinks: &mut [Option<StreamSink>],
    ) -> Result<Vec<Window>, MeasureError> {
        use rayon::prelude::*;
        let mut initial = [0.0; MAX_STATE];
        initial[..self.op.state.len()].copy_from_slice(&self.op.state);
        let one = |(p, fwd): (&Planned, Option<StreamSink>)| -> Result<Window, MeasureError> {
            let mut sensor = self.sc.sensor();
            let mut collect = Collect::new(*p, self.sc.period_s(), fwd);
            let lo = self.loop_options(p, sensor.as_mut(), &mut collect);
            let r = crate::run::run_model_loop(
                self.sc,
                initial,
                self.controller()?,
                &self.reference,
                lo,
            );
            self.ended(p, r)?;
            Ok(collect.window())
        };
        let items: Vec<(&Planned, Option<StreamSink>)> = plans
            .iter()
            .zip(sinks.iter_mut().map(Option::take))
            .collect();
        crate::run::on_pool(self.opts.threads, || {
            items.into_par_iter().map(one).collect::<Vec<_>>()
        })
        .into_iter()
        .collect()
    }

    /// Every point on the engine: the points split into one batch per thread (the longest
    /// runs first, each to the batch with the least work), each batch's sliders stepped
    /// together.
    fn on_engine(
        &self,
        plans: &[Planned],
        sinks: &mut [Option<StreamSink>],
    ) -> Result<Vec<Window>, MeasureError> {
        use rayon::prelude::*;
        let threads = match self.opts.threads {
            0 => std::thread::available_parallelism().map_or(1, usize::from),
            t => t,
        };
        let groups = balanced_groups(plans, threads);
        let mut items: Vec<Vec<(usize, Option<StreamSink>)>> = groups
            .iter()
            .map(|g| g.iter().map(|&i| (i, sinks[i].take())).collect())
            .collect();
        let done: Vec<Result<Vec<(usize, Window)>, MeasureError>> =
            crate::run::on_pool(self.opts.threads, || {
                items
                    .par_iter_mut()
                    .map(|g| self.engine_batch(plans, std::mem::take(g)))
                    .collect()
            });
        let mut windows: Vec<Option<Window>> = plans.iter().map(|_| None).collect();
        for g in done {
            for (i, w) in g? {
                windows[i] = Some(w);
            }
        }
        Ok(windows
            .into_iter()
            .map(|w| w.expect("every point in one batch"))
            .collect())
    }

    /// The points `group` (indices into `plans`) as sliders of one batch.
    fn engine_batch(
        &self,
        plans: &[Planned],
        group: Vec<(usize, Option<StreamSink>)>,
    ) -> Result<Vec<(usize, Window)>, MeasureError> {
        let mut cfg = self.sc.engine_config();
        cfg.initial_position_m = self.op.state[0];
        cfg.initial_velocity_m_s = self.op.state.get(1).copied().unwrap_or(0.0);
        cfg.initial_actuator_state[..self.op.state.len()].copy_from_slice(&self.op.state);
        let mut batch = EngineBatch::try_new(vec![cfg; group.len()]).map_err(|e| {
            MeasureError::BadInput(format!("{}: plant.urdf: {e}", self.sc.source.display()))
        })?;
        let mut sensors: Vec<Option<ngpc_sim::sensor::Sensor>> =
            group.iter().map(|_| self.sc.sensor()).collect();
        let indices: Vec<usize> = group.iter().map(|(i, _)| *i).collect();
        let mut collects: Vec<Collect> = group
            .into_iter()
            .map(|(i, fwd)| Collect::new(plans[i], self.sc.period_s(), fwd))
            .collect();
        let mut runs = Vec::with_capacity(collects.len());
        for (c, s) in collects.iter_mut().zip(sensors.iter_mut()) {
            let plan = c.plan;
            runs.push(BatchRun {
                controller: self.controller()?,
                reference: &self.reference,
                opts: self.loop_options(&plan, s.as_mut(), c),
            });
        }
        let results = ngpc_sim::run_batch(&mut batch, runs);
        for (r, c) in results.into_iter().zip(&collects) {
            self.ended(&c.plan, r)?;
        }
        Ok(indices
            .into_iter()
            .zip(collects.into_iter().map(Collect::window))
            .collect())
    }
}

/// `plans`' indices in at most `groups` groups of about equal work (ticks): the longest
/// first, each to the group with the least so far (ties: the first). Deterministic.
fn balanced_groups(plans: &[Planned], groups: usize) -> Vec<Vec<usize>> {
    let g = groups.clamp(1, plans.len().max(1));
    let mut order: Vec<usize> = (0..plans.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(plans[i].ticks()));
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); g];
    let mut load = vec![0usize; g];
    for i in order {
        let (j, _) = load
            .iter()
            .enumerate()
            .min_by_key(|(_, l)| **l)
            .expect("at least one group");
        out[j].push(i);
        load[j] += plans[i].ticks();
    }
    out.retain(|g| !g.is_empty());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_is_the_fewest_periods_within_the_target_else_the_nearest() {
        // 10 rad/s at 1 ms: 628.3185 ticks a period; 4 and 5 periods miss by 1.1e-4 and
        // 1.3e-4 of their length, 6 by 2.4e-5 (3769.91 periods' worth in 3770 ticks).
        let (m, n, e) = window(std::f64::consts::TAU / 10.0 / 1e-3, 4);
        assert_eq!((m, n), (6, 3770));
        assert!(e < 1e-4);
        // 6.2832 ticks a period: no count in 4..=8 is within 1e-4; 7 comes nearest.
        let (m, n, e) = window(std::f64::consts::TAU, 4);
        assert_eq!((m, n), (7, 44));
        assert!(
            (e - (44.0 - 7.0 * std::f64::consts::TAU).abs() / (7.0 * std::f64::consts::TAU)).abs()
                < 1e-15
        );
    }

    #[test]
    fn groups_share_the_work() {
        let p = |ticks: usize| Planned {
            point: Point {
                omega_rad_s: 1.0,
                amplitude: 1.0,
            },
            settle_ticks: ticks,
            periods: 1,
            window_ticks: 0,
            mismatch: 0.0,
        };
        let plans = [p(10), p(1), p(9), p(2)];
        assert_eq!(balanced_groups(&plans, 2), vec![vec![0, 1], vec![2, 3]]);
        assert_eq!(balanced_groups(&plans, 8).len(), 4);
        assert_eq!(balanced_groups(&plans, 1), vec![vec![0, 2, 3, 1]]);
    }
}
