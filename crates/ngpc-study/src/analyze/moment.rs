//! `ngpc analyze --at t=S`: the loop frozen at a moment of its run. S names the control tick
//! in force at S (`k = ⌊S/T⌋`, the u computed there is held until `(k + 1)·T`), and the loop
//! is frozen at that tick, whose time `k·T` the report gives. Each controller runs the
//! scenario on the model plant up to it (sampled, the sensor ideal); its state there, the
//! controller's ξ after its last update and the u its law gives at S make the point, with the
//! reference's value and derivatives at S. The point is not an equilibrium: the linearisation
//! is the frozen-time one, which says how the loop responds to small perturbations near that
//! moment while the reference and the state move slowly against the loop's own dynamics.

use std::sync::atomic::AtomicUsize;
use std::sync::{Arc, Mutex};

use ngpc_core::control::{ControlInput, ControlOutput, Controller, ControllerKind};
use ngpc_core::control::{Tangent, TangentInput};

use super::linear::OperatingPoint;
use crate::run::StudyError;
use ngpc_scenario::Scenario;
use ngpc_sim::control::{ControllerSpec, RefSample, build_controller};
use ngpc_sim::input::Num;
use ngpc_sim::{LoopMode, LoopOptions};

/// A controller that remembers the state its last update left (the run's ξ at its end).
struct Spy {
    inner: Box<dyn Controller>,
    last: Arc<Mutex<Option<f64>>>,
}

impl Controller for Spy {
    fn kind(&self) -> ControllerKind {
        self.inner.kind()
    }
    fn has_state(&self) -> bool {
        self.inner.has_state()
    }
    fn initial_state(&self, input: &ControlInput<'_>) -> f64 {
        let xi = self.inner.initial_state(input);
        *self.last.lock().expect("one thread") = Some(xi);
        xi
    }
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        self.inner.law(input, xi)
    }
    fn state_rate(&self, input: &ControlInput<'_>, xi: f64, u: f64) -> f64 {
        self.inner.state_rate(input, xi, u)
    }
    fn advance(&self, input: &ControlInput<'_>, xi: f64, u: f64) -> f64 {
        let next = self.inner.advance(input, xi, u);
        *self.last.lock().expect("one thread") = Some(next);
        next
    }
    fn tangent(&self, input: &TangentInput<'_>) -> Option<Tangent> {
        self.inner.tangent(input)
    }
}

/// The point of `spec`'s loop at a tick of its run: the operating point (the state, the u the
/// law gives there, the output), ξ, the reference sample, and the tick.
pub type Moment = (OperatingPoint, f64, RefSample, u64);

/// The control tick in force at `t_s` with the period `period_s`: `⌊S/T⌋`, a time within
/// 1e-9 of a period below a tick counted as that tick (S = 0.3 at T = 0.1 is tick 3, though
/// 0.3/0.1 = 2.9999999999999996).
pub fn tick_of(t_s: f64, period_s: f64) -> u64 {
    (t_s / period_s + 1e-9).floor().max(0.0) as u64
}

fn build(sc: &Scenario, spec: &ControllerSpec) -> Result<Box<dyn Controller>, StudyError> {
    build_controller(spec, &sc.nominal)
        .map_err(|e| StudyError::Refused(format!("{}: {e}", spec.label)))
}

/// The moment `t_s` of `spec`'s run on the model plant (the tick in force then,
/// [`tick_of`]); the run to it stops at its next tick once `stop` is set (a signal number),
/// with [`StudyError::Failed`] "interrupted".
pub fn moment(
    sc: &Scenario,
    spec: &ControllerSpec,
    t_s: f64,
    stop: Option<&AtomicUsize>,
) -> Result<Moment, StudyError> {
    let period = sc.period_s();
    if sc.model_loop == LoopMode::Continuous {
        return Err(StudyError::Refused(format!(
            "--at t={}: {} runs the continuous loop, whose controller state is integrated inside \
             the RK4 stages; --at t=S freezes the sampled loop (model_loop = \"sampled\"), or \
             use --at-rest",
            Num(t_s),
            sc.source.display()
        )));
    }
    if !(t_s.is_finite() && t_s >= 0.0 && t_s <= sc.duration_s) {
        return Err(StudyError::Refused(format!(
            "--at t={}: S must be a time of the run, 0 to the duration {} s",
            Num(t_s),
            Num(sc.duration_s)
        )));
    }
    let tick = tick_of(t_s, period);
    let t = tick as f64 * period;
    let last = Arc::new(Mutex::new(None));
    let n = sc.nominal.slider().state_dim();
    let x0 = sc.initial_state();
    let (state, xi) = if tick == 0 {
        (x0[..n].to_vec(), None)
    } else {
        let spy = Spy {
            inner: build(sc, spec)?,
            last: last.clone(),
        };
        let mut lo = LoopOptions::new(sc.period_steps, t);
        lo.keep_trace = false;
        lo.stop = stop;
        let trace =
            crate::run::run_model_loop(sc, x0, Box::new(spy), &sc.reference, lo).map_err(|e| {
                StudyError::Failed(format!("--at t={}: the run to S failed: {e}", Num(t_s)))
            })?;
        if let Some(sig) = trace.interrupted {
            return Err(StudyError::Failed(format!(
                "--at t={}: interrupted by {} in the run to S",
                Num(t_s),
                crate::run::signal_name(sig)
            )));
        }
        let xi = *last.lock().expect("the run has ended");
        (trace.final_state.state()[..n].to_vec(), xi)
    };
    let ctrl = build(sc, spec)?;
    let reference = sc.reference.sample(t);
    let input = ControlInput {
        time_s: t,
        period_s: period,
        state: &state,
        reference: &reference,
    };
    let xi = if ctrl.has_state() {
        xi.unwrap_or_else(|| ctrl.initial_state(&input))
    } else {
        0.0
    };
    let u = ctrl.law(&input, xi).u;
    let output = sc.nominal.slider().output_of(&state);
    Ok((OperatingPoint { state, u, output }, xi, reference, tick))
}
