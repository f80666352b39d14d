//! Anti-windup for the integral forms (`ngpc-integral`, `pi-predictive`, `pid-predictive`,
//! `pid`): their state ξ = ∫e enters u through `I·ξ` (the law's `gain_i`), and while the
//! actuator's limit cuts u the integral keeps growing ("winds up") and overshoots once the
//! limit lets go. The observer form needs none: it is driven by the applied u.
//!
//! [`WithAntiWindup`] wraps such a controller and changes only the rate of ξ, from the law's
//! commanded u (recomputed from the same input and ξ, so it is the u that was commanded) and
//! the applied u:
//!
//! - **conditional integration** (clamping): ξ is held while the limit cuts u and integrating
//!   would push u further past it (`gain_i·ξ̇·(u − u_applied) > 0`);
//! - **back-calculation**: `ξ̇ = e + (u_applied − u)/(gain_i·T_t)`, which drives the integral
//!   term back towards what the actuator gives with time constant `T_t`.

use super::{ControlInput, ControlOutput, Controller, ControllerKind, Tangent, TangentInput};
use crate::ad::Scalar;

/// The anti-windup of an integral form (`anti_windup` in a scenario).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
#[serde(tag = "anti_windup", rename_all = "kebab-case")]
pub enum AntiWindup {
    /// None: the integral as the paper prints it.
    #[default]
    None,
    /// Conditional integration.
    Conditional,
    /// Back-calculation with tracking time constant `tracking_time_s` (> 0 s; at least the
    /// control period for the sampled loop to be stable).
    BackCalculation {
        /// T_t in s.
        tracking_time_s: f64,
    },
}

impl AntiWindup {
    /// The names a scenario uses.
    pub const NAMES: [&'static str; 3] = ["none", "conditional", "back-calculation"];

    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            AntiWindup::None => "none",
            AntiWindup::Conditional => "conditional",
            AntiWindup::BackCalculation { .. } => "back-calculation",
        }
    }

    /// The rate of ξ with anti-windup, from its rate `rate` without, the law's output `out`
    /// (its u and gain_i) and the applied u.
    #[inline]
    pub fn rate(&self, rate: f64, out: &ControlOutput, u_applied: f64) -> f64 {
        let excess = out.u - u_applied;
        if excess == 0.0 {
            return rate;
        }
        match *self {
            AntiWindup::None => rate,
            AntiWindup::Conditional => {
                if out.gain_i * rate * excess > 0.0 {
                    0.0
                } else {
                    rate
                }
            }
            AntiWindup::BackCalculation { tracking_time_s } => {
                if out.gain_i == 0.0 || !out.gain_i.is_finite() {
                    rate
                } else {
                    rate - excess / (out.gain_i * tracking_time_s)
                }
            }
        }
    }
}

impl ControllerKind {
    /// Whether the kind's state is an integral of the error (so anti-windup applies).
    pub fn is_integral_form(self) -> bool {
        matches!(
            self,
            ControllerKind::NgpcIntegral
                | ControllerKind::PiPredictive
                | ControllerKind::PidPredictive
                | ControllerKind::Pid
        )
    }
}

/// An integral form with anti-windup.
#[derive(Clone, Debug)]
pub struct WithAntiWindup<C> {
    inner: C,
    mode: AntiWindup,
}

impl<C: Controller> WithAntiWindup<C> {
    /// `inner` (an integral form) with `mode`.
    pub fn new(inner: C, mode: AntiWindup) -> Self {
        Self { inner, mode }
    }
}

impl<C: Controller> Controller for WithAntiWindup<C> {
    fn kind(&self) -> ControllerKind {
        self.inner.kind()
    }
    fn has_state(&self) -> bool {
        self.inner.has_state()
    }
    fn initial_state(&self, input: &ControlInput<'_>) -> f64 {
        self.inner.initial_state(input)
    }
    #[inline]
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        self.inner.law(input, xi)
    }
    fn state_rate(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        let rate = self.inner.state_rate(input, xi, u_applied);
        let out = self.inner.law(input, xi);
        self.mode.rate(rate, &out, u_applied)
    }
    // `advance` is the trait's explicit Euler step of `state_rate`, as the integral forms'.

    /// The inner form's tangent with the anti-windup's change of the rate. Back-calculation
    /// is smooth and differentiated as it is; conditional integration switches on the sign of
    /// `e·(u − u_applied)`, a product of two small quantities at an operating point (where
    /// the rate e is zero), so its first-order change is none: the inner form's.
    fn tangent(&self, t: &TangentInput<'_>) -> Option<Tangent> {
        let mut tan = self.inner.tangent(t)?;
        if let AntiWindup::BackCalculation { tracking_time_s } = self.mode {
            let gain_i = tan.out.gain_i;
            if gain_i.value() != 0.0 && gain_i.value().is_finite() {
                tan.rate = tan.rate - (tan.out.u - t.u_applied) / gain_i.mul_cst(tracking_time_s);
            }
            tan = Tangent::euler(tan.out, tan.rate, t);
        }
        Some(tan)
    }
}
