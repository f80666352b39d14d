//! The paper's controller family behind one trait: NGPC (eqs. 3/9), NGPC with the nonlinear
//! disturbance observer (eqs. 20, 21, 23), NGPC with integral action (eq. 32), the nonlinear
//! PI/PID predictive controllers (eqs. 40, 41) and a baseline linear PID.
//!
//! Nothing here knows a physics engine: a controller sees the plant only through the measured
//! state it is handed, and knows only the nominal model it was built with.

mod law_gains;
mod ngpc;
mod pid;
mod predictive_pid;
mod tangent;
mod windup;

pub use law_gains::{LawGains, Poles};
pub use ngpc::{DisturbanceMode, Ngpc, Start};
pub use pid::{LinearPid, PidGains};
pub use predictive_pid::{DuffingPidPredictive, PiPredictive, PidPredictive};
pub use tangent::{Tangent, TangentInput};
pub use windup::{AntiWindup, WithAntiWindup};

pub use crate::reference::RefSample;

use crate::dims::{MAX_RELATIVE_DEGREE, MAX_STATE};
use crate::model::ModelError;

/// What a controller receives at an update.
#[derive(Clone, Copy, Debug)]
pub struct ControlInput<'a> {
    /// Time in s.
    pub time_s: f64,
    /// The control period in s: how long the returned u will be held.
    pub period_s: f64,
    /// The measured state, in the layout of the controller's model.
    pub state: &'a [f64],
    /// The reference with its derivatives.
    pub reference: &'a RefSample,
}

/// The control signal with each term that makes it, for logging.
///
/// For every controller `u = p + i + d + ff + n`:
/// - `p`: the proportional term (`k_0·e/G1`, or `P(x)·e`);
/// - `i`: the integral / disturbance-compensation term (`I(x)·∫e`, or `−G2·b̂/G1`);
/// - `d`: the derivative terms (`k_1·ė/G1 + …`, or `D(x)·ė`);
/// - `ff`: the reference feed-forward `y_d^{[ρ]}/G1` (zero for a step);
/// - `n`: the prediction term `−N(x) = −L_f^ρ h/G1` (zero for the linear PID).
///
/// Every law is written once, generic over the scalar `T`: `f64` in a control update, a
/// [`Dual`](crate::ad::Dual) in its exact linearisation ([`Controller::tangent`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ControlOutput<T = f64> {
    /// The commanded control signal.
    pub u: T,
    /// Proportional contribution to u.
    pub p: T,
    /// Integral or disturbance-compensation contribution to u.
    pub i: T,
    /// Derivative contribution(s) to u.
    pub d: T,
    /// Reference feed-forward contribution to u.
    pub ff: T,
    /// Prediction contribution to u (`−N(x)`).
    pub n: T,
    /// The coefficient `P(x)` (or its analogue `k_0/G1`).
    pub gain_p: T,
    /// The coefficient `I(x)` (zero where there is no integral).
    pub gain_i: T,
    /// The coefficient `D(x)` (or `k_1/G1`).
    pub gain_d: T,
    /// `N(x)` itself (the prediction; `n = −N`).
    pub pred_n: T,
    /// The disturbance estimate b̂ in N (the observer's, or the one implied by eq. 29), if the
    /// controller has one.
    pub disturbance_estimate: Option<T>,
    /// The input gain `G1(x) = L_g L_f^{ρ-1} h(x)` the law divided by at the measured state
    /// (`None` for a law that does not use it, the linear PID). The loop ends a run whose G1
    /// changes sign or vanishes (assumption A2 fails on the way).
    #[serde(skip)]
    pub input_gain: Option<T>,
}

/// Names of the controllers, as used in scenario files and on the command line.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// NGPC (eqs. 3/9) with the disturbance taken as zero or as given.
    Ngpc,
    /// NGPC with the nonlinear disturbance observer (eqs. 20, 21, 23).
    NgpcObserver,
    /// NGPC with integral action (eq. 32).
    NgpcIntegral,
    /// Nonlinear PI predictive controller (eq. 40), relative degree 1.
    PiPredictive,
    /// Nonlinear PID predictive controller (eq. 41 with ERRATA E3, E4), relative degree 2.
    PidPredictive,
    /// Baseline linear PID.
    Pid,
}

impl ControllerKind {
    /// Every kind, in a stable order.
    pub const ALL: [ControllerKind; 6] = [
        ControllerKind::Ngpc,
        ControllerKind::NgpcObserver,
        ControllerKind::NgpcIntegral,
        ControllerKind::PiPredictive,
        ControllerKind::PidPredictive,
        ControllerKind::Pid,
    ];

    /// The kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Ngpc => "ngpc",
            ControllerKind::NgpcObserver => "ngpc-observer",
            ControllerKind::NgpcIntegral => "ngpc-integral",
            ControllerKind::PiPredictive => "pi-predictive",
            ControllerKind::PidPredictive => "pid-predictive",
            ControllerKind::Pid => "pid",
        }
    }

    /// Whether the kind has a disturbance estimate b̂ (an observer or integral action).
    pub fn has_estimate(self) -> bool {
        !matches!(self, ControllerKind::Ngpc | ControllerKind::Pid)
    }

    /// Parses a kebab-case name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }
}

impl core::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a controller could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// The gains are not Hurwitz (and unstable gains were not allowed).
    #[error(
        "rho = {}, {} gives an error polynomial that is not Hurwitz (poles {}); choose another \
         control order, or allow unstable gains explicitly",
        .gains.rho, .gains.design(), .gains.poles
    )]
    NotHurwitz {
        /// The gains.
        gains: LawGains,
    },
    /// The gains are not ρ finite numbers.
    #[error(
        "gains {} for rho = {}: there must be rho finite gains k_0 … k_(rho-1), rho in 1..={}",
        .gains.design(), .gains.rho, MAX_RELATIVE_DEGREE
    )]
    GainSet {
        /// The gains.
        gains: LawGains,
    },
    /// The nominal model is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// `p0` is zero, not finite, or of the wrong sign.
    #[error(
        "observer gain p0 = {} is invalid: it must be finite, non-zero and have the sign of \
         G2(x) = {} (Lemma 1: the estimate converges at the rate p0·G2 > 0)",
        crate::echo::Num(*.p0), crate::echo::Num(*.g2)
    )]
    ObserverGain {
        /// The given p0.
        p0: f64,
        /// G2 at the probe state.
        g2: f64,
    },
    /// The disturbance does not reach `y^(ρ)`: `G2(x) = 0`, so there is nothing for an observer
    /// or an integral to estimate whatever `p0` is.
    #[error(
        "G2(x) = L_p L_f^(rho-1) h(x) = 0: the disturbance does not reach y^(rho) (its relative \
         degree is not the input's), so an observer or integral has nothing to estimate whatever \
         p0 is; use ngpc (for rho_d > rho NGPC rejects the disturbance completely, Theorem 1)"
    )]
    NoDisturbanceGain,
    /// The input does not reach the output: `G1(x) = 0` (or not finite).
    #[error(
        "G1(x) = L_g1 L_f^(rho-1) h(x) = {} at x = {x:?}: the input must reach the output at \
         the relative degree (assumption A2): the model's input field g must move the states \
         its output's rho-th derivative depends on, with a finite non-zero gain where it runs",
        crate::echo::Num(*.g1)
    )]
    InputGain {
        /// G1 at the probe state.
        g1: f64,
        /// The probe state.
        x: StateProbe,
    },
    /// The controller needs a model of another relative degree.
    #[error(
        "{kind} needs a model of relative degree {needed}; this model has relative degree {got} \
         (ngpc, ngpc-observer and ngpc-integral work for every relative degree)"
    )]
    RelativeDegree {
        /// The controller.
        kind: ControllerKind,
        /// The degree it needs.
        needed: usize,
        /// The model's degree.
        got: usize,
    },
    /// The controller is written for another model family.
    #[error(
        "{kind} is written for the model kind \"{needs}\"; this nominal model is \"{got}\" \
         (ngpc, ngpc-observer and ngpc-integral work for every model, pi-predictive for every \
         model of relative degree 1, pid-predictive for every model of relative degree 2)"
    )]
    ModelKind {
        /// The controller.
        kind: ControllerKind,
        /// The family it needs.
        needs: &'static str,
        /// The family it was given.
        got: &'static str,
    },
    /// A tuning value is invalid.
    #[error("{name} = {} is invalid: {allowed}", crate::echo::Num(*.value))]
    Tuning {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

/// A short list of numbers carried by an error (a probe state, gains), printed as a list.
#[derive(Clone, Copy, PartialEq)]
pub struct StateProbe {
    len: usize,
    values: [f64; MAX_STATE],
}

impl StateProbe {
    /// The first `MAX_STATE` values of `values`.
    pub fn new(values: &[f64]) -> Self {
        let len = values.len().min(MAX_STATE);
        let mut v = [0.0; MAX_STATE];
        v[..len].copy_from_slice(&values[..len]);
        Self { len, values: v }
    }

    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }
}

impl core::fmt::Debug for StateProbe {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

/// A feedback controller with at most one internal continuous state ξ (an observer's `z`, or
/// an integral of the error).
///
/// The law is a pure function of the input and ξ; the state's motion is given as a rate, so
/// the same controller runs *sampled* (ξ advanced once per control period with the applied u,
/// see [`Running`]) or *continuous* (ξ integrated together with the plant, as in the paper's
/// simulations).
pub trait Controller: Send {
    /// Which controller this is.
    fn kind(&self) -> ControllerKind;
    /// Whether the controller has an internal state ξ.
    fn has_state(&self) -> bool {
        false
    }
    /// ξ at start-up, from the first input (the start rule).
    fn initial_state(&self, _input: &ControlInput<'_>) -> f64 {
        0.0
    }
    /// The control law.
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput;
    /// `dξ/dt` given the *applied* control (after any saturation).
    fn state_rate(&self, _input: &ControlInput<'_>, _xi: f64, _u_applied: f64) -> f64 {
        0.0
    }
    /// ξ after one control period of length `input.period_s` with `u_applied` held.
    /// The default is a forward-Euler step of [`Controller::state_rate`].
    fn advance(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        xi + input.period_s * self.state_rate(input, xi, u_applied)
    }
    /// The law, the rate and the update of ξ along one direction of (state, ξ, applied u), by
    /// forward-mode AD of the same code: the exact linearisation's columns. `None` where the
    /// controller or its model cannot be differentiated (a model written by hand without
    /// [`Fields`](crate::ad::Fields)).
    fn tangent(&self, _input: &TangentInput<'_>) -> Option<Tangent> {
        None
    }
}

/// A controller together with its state, run sampled: [`Running::update`] each control tick,
/// then [`Running::commit`] with the u the actuator really applied.
pub struct Running<C> {
    ctrl: C,
    xi: f64,
    started: bool,
}

impl<C: Controller> Running<C> {
    /// Wraps a controller; its state is set from the first input.
    pub fn new(ctrl: C) -> Self {
        Self {
            ctrl,
            xi: 0.0,
            started: false,
        }
    }

    /// The wrapped controller.
    pub fn controller(&self) -> &C {
        &self.ctrl
    }

    /// The internal state ξ.
    pub fn state(&self) -> f64 {
        self.xi
    }

    /// Computes u for this tick (initialising the state at the first tick).
    #[inline]
    pub fn update(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        if !self.started {
            self.xi = self.ctrl.initial_state(input);
            self.started = true;
        }
        self.ctrl.law(input, self.xi)
    }

    /// Advances the state over the period with the control really applied.
    #[inline]
    pub fn commit(&mut self, input: &ControlInput<'_>, u_applied: f64) {
        if self.ctrl.has_state() {
            self.xi = self.ctrl.advance(input, self.xi, u_applied);
        }
    }
}

#[cfg(feature = "alloc")]
impl<C: Controller + ?Sized> Controller for alloc::boxed::Box<C> {
    fn kind(&self) -> ControllerKind {
        (**self).kind()
    }
    fn has_state(&self) -> bool {
        (**self).has_state()
    }
    fn initial_state(&self, input: &ControlInput<'_>) -> f64 {
        (**self).initial_state(input)
    }
    #[inline]
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        (**self).law(input, xi)
    }
    fn state_rate(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        (**self).state_rate(input, xi, u_applied)
    }
    fn advance(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        (**self).advance(input, xi, u_applied)
    }
    fn tangent(&self, input: &TangentInput<'_>) -> Option<Tangent> {
        (**self).tangent(input)
    }
}
