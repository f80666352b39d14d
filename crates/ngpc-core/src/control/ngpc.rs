//! NGPC (eqs. 3/9), NGPC with the nonlinear disturbance observer (eqs. 20, 21, 23) and NGPC
//! with integral action (eq. 32), for any control-affine model of relative degree ρ.

use super::{
    ControlError, ControlInput, ControlOutput, Controller, ControllerKind, LawGains, StateProbe,
};
use crate::model::{ControlAffineModel, MAX_RELATIVE_DEGREE, MAX_STATE, ObserverTerms};

/// How the start-up value of the disturbance estimate is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Start {
    /// `b̂(0) = 0`: the loop starts exactly as plain NGPC would (bumpless).
    #[default]
    Bumpless,
    /// The paper's start (eq. 33), `b̂(0) = −p0·Σ_{i=1..ρ} k_i e^{[i-1]}(0)`, which makes the
    /// observer and the integral forms coincide. On a step it is a large implicit initial
    /// estimate, so the response overshoots even on the exact nominal plant.
    Paper,
}

/// Where the disturbance in the NGPC law (9) comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DisturbanceMode {
    /// Plain NGPC: `b` is known (zero unless given).
    Known {
        /// The disturbance in N.
        b_n: f64,
    },
    /// The nonlinear disturbance observer (20)–(21) with `p(x) = p0·L_f^{ρ-1}h(x)` (25).
    Observer {
        /// Observer constant p0 of eq. (25); must have the sign of G2.
        p0: f64,
        /// Start rule.
        start: Start,
    },
    /// The integral form (32), with the b̂ implied by (29) exposed.
    Integral {
        /// Observer constant p0 of eq. (25); must have the sign of G2.
        p0: f64,
        /// Start rule: [`Start::Paper`] is the paper's (32) with an integrator starting at 0;
        /// [`Start::Bumpless`] preloads the integrator so that the implied b̂(0) is 0.
        start: Start,
    },
}

/// The NGPC family for a model `M`.
#[derive(Clone, Debug)]
pub struct Ngpc<M> {
    model: M,
    gains: LawGains,
    /// `k_0 … k_ρ` with `k_ρ = 1`.
    k: [f64; MAX_RELATIVE_DEGREE + 1],
    rho: usize,
    mode: DisturbanceMode,
}

/// The model's quantities at one state.
struct Eval {
    lie: [f64; MAX_RELATIVE_DEGREE + 1],
    g1: f64,
    g2: f64,
}

impl<M: ControlAffineModel> Ngpc<M> {
    /// Builds the controller; refuses non-Hurwitz gains.
    pub fn new(
        model: M,
        gains: impl Into<LawGains>,
        mode: DisturbanceMode,
    ) -> Result<Self, ControlError> {
        Self::build(model, gains.into(), mode, false)
    }

    /// Builds the controller, accepting non-Hurwitz gains (for studies of instability).
    pub fn new_allow_unstable(
        model: M,
        gains: impl Into<LawGains>,
        mode: DisturbanceMode,
    ) -> Result<Self, ControlError> {
        Self::build(model, gains.into(), mode, true)
    }

    fn build(
        model: M,
        gains: LawGains,
        mode: DisturbanceMode,
        allow_unstable: bool,
    ) -> Result<Self, ControlError> {
        let rho = model.relative_degree();
        let kind = kind_of(&mode);
        if gains.rho != rho {
            return Err(ControlError::RelativeDegree {
                kind,
                needed: gains.rho,
                got: rho,
            });
        }
        if !gains.is_well_formed() {
            return Err(ControlError::GainSet { gains });
        }
        if !gains.hurwitz && !allow_unstable {
            return Err(ControlError::NotHurwitz { gains });
        }
        let x0 = [0.0; MAX_STATE];
        let x0 = &x0[..model.state_dim()];
        check_input_gain(&model, x0)?;
        match mode {
            DisturbanceMode::Known { b_n } if !b_n.is_finite() => {
                return Err(ControlError::Tuning {
                    name: "b_n",
                    value: b_n,
                    allowed: "finite",
                });
            }
            DisturbanceMode::Observer { p0, .. } | DisturbanceMode::Integral { p0, .. } => {
                check_p0(p0, model.disturbance_gain(x0))?;
            }
            DisturbanceMode::Known { .. } => {}
        }
        let mut k = [0.0; MAX_RELATIVE_DEGREE + 1];
        k[..rho].copy_from_slice(gains.k());
        k[rho] = 1.0;
        Ok(Self {
            model,
            gains,
            k,
            rho,
            mode,
        })
    }

    /// The gains in use.
    pub fn gains(&self) -> &LawGains {
        &self.gains
    }

    /// The nominal model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The disturbance mode.
    pub fn mode(&self) -> DisturbanceMode {
        self.mode
    }

    #[inline]
    fn eval(&self, x: &[f64]) -> Eval {
        let d = self.model.derivatives(x);
        Eval {
            lie: d.lie,
            g1: d.g1,
            g2: d.g2,
        }
    }

    /// `e^{[i]} = y_d^{[i]} − L_f^i h(x)` for `i < ρ`.
    #[inline]
    fn errors(&self, ev: &Eval, input: &ControlInput<'_>) -> [f64; MAX_RELATIVE_DEGREE] {
        let mut e = [0.0; MAX_RELATIVE_DEGREE];
        for (i, ei) in e.iter_mut().enumerate().take(self.rho) {
            *ei = input.reference.d[i] - ev.lie[i];
        }
        e
    }

    /// `Σ_{i=1..ρ} k_i e^{[i-1]}`, the part of (29)/(33) that is not the integral.
    #[inline]
    fn weighted_error_sum(&self, e: &[f64]) -> f64 {
        (1..=self.rho).map(|i| self.k[i] * e[i - 1]).sum()
    }

    /// The disturbance estimate b̂ for the state ξ, if the mode has one (eq. 21 or 29).
    pub fn disturbance_estimate(&self, input: &ControlInput<'_>, xi: f64) -> Option<f64> {
        let ev = self.eval(input.state);
        let e = self.errors(&ev, input);
        match self.mode {
            DisturbanceMode::Known { .. } => None,
            DisturbanceMode::Observer { p0, .. } => Some(xi + p0 * ev.lie[self.rho - 1]),
            DisturbanceMode::Integral { p0, .. } => {
                Some(-p0 * (self.k[0] * xi + self.weighted_error_sum(&e)))
            }
        }
    }
}

fn kind_of(mode: &DisturbanceMode) -> ControllerKind {
    match mode {
        DisturbanceMode::Known { .. } => ControllerKind::Ngpc,
        DisturbanceMode::Observer { .. } => ControllerKind::NgpcObserver,
        DisturbanceMode::Integral { .. } => ControllerKind::NgpcIntegral,
    }
}

/// Refuses a model whose input does not reach the output at the probe state `x0`:
/// `G1(x0) = 0` or not finite (assumption A2).
pub(super) fn check_input_gain<M: ControlAffineModel>(
    model: &M,
    x0: &[f64],
) -> Result<(), ControlError> {
    let g1 = model.input_gain(x0);
    if g1.is_finite() && g1 != 0.0 {
        Ok(())
    } else {
        Err(ControlError::InputGain {
            g1,
            x: StateProbe::new(x0),
        })
    }
}

pub(super) fn check_p0(p0: f64, g2: f64) -> Result<(), ControlError> {
    if g2 == 0.0 {
        return Err(ControlError::NoDisturbanceGain);
    }
    if p0.is_finite() && p0 != 0.0 && g2.is_finite() && g2 != 0.0 && p0.signum() == g2.signum() {
        Ok(())
    } else {
        Err(ControlError::ObserverGain { p0, g2 })
    }
}

impl<M: ControlAffineModel> Controller for Ngpc<M> {
    fn kind(&self) -> ControllerKind {
        kind_of(&self.mode)
    }

    fn has_state(&self) -> bool {
        !matches!(self.mode, DisturbanceMode::Known { .. })
    }

    fn initial_state(&self, input: &ControlInput<'_>) -> f64 {
        let ev = self.eval(input.state);
        let e = self.errors(&ev, input);
        match self.mode {
            DisturbanceMode::Known { .. } => 0.0,
            DisturbanceMode::Observer { p0, start } => {
                // b̂ = z + p(x) (21), p = p0·L_f^{ρ-1}h (25, ERRATA E6).
                let b0 = match start {
                    Start::Bumpless => 0.0,
                    Start::Paper => -p0 * self.weighted_error_sum(&e), // eq. (33)
                };
                b0 - p0 * ev.lie[self.rho - 1]
            }
            DisturbanceMode::Integral { start, .. } => match start {
                Start::Paper => 0.0,
                // Preload ∫e so that the b̂ implied by (29) is zero at start.
                Start::Bumpless => -self.weighted_error_sum(&e) / self.k[0],
            },
        }
    }

    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        let rho = self.rho;
        let ev = self.eval(input.state);
        let e = self.errors(&ev, input);
        let inv_g1 = 1.0 / ev.g1;
        let ff = input.reference.d[rho] * inv_g1;
        let n = -ev.lie[rho] * inv_g1;
        match self.mode {
            DisturbanceMode::Known { .. } | DisturbanceMode::Observer { .. } => {
                // u = −G1⁻¹(Σ_{i=0..ρ} k_i(L_f^i h − y_d^{[i]}) + G2·b) (eq. 9 / 23, ERRATA E8:
                // G2·b̂ once, outside the sum).
                let b = match self.mode {
                    DisturbanceMode::Known { b_n } => b_n,
                    DisturbanceMode::Observer { p0, .. } => xi + p0 * ev.lie[rho - 1],
                    DisturbanceMode::Integral { .. } => unreachable!(),
                };
                let p = self.k[0] * e[0] * inv_g1;
                let d: f64 = (1..rho).map(|i| self.k[i] * e[i]).sum::<f64>() * inv_g1;
                let i = -ev.g2 * b * inv_g1;
                ControlOutput {
                    u: p + i + d + ff + n,
                    p,
                    i,
                    d,
                    ff,
                    n,
                    gain_p: self.k[0] * inv_g1,
                    gain_i: 0.0,
                    gain_d: if rho >= 2 { self.k[1] * inv_g1 } else { 0.0 },
                    pred_n: -n,
                    disturbance_estimate: match self.mode {
                        DisturbanceMode::Observer { .. } => Some(b),
                        _ => None,
                    },
                }
            }
            DisturbanceMode::Integral { p0, .. } => {
                // u = G1⁻¹(Σ_{i=1..ρ}(k_{i-1} + p0·k_i·G2)·e^{[i-1]} − L_f^ρ h + y_d^{[ρ]}
                //          + G2·p0·k0·∫e)
                // This is (31) with b̄(0) = 0; the printed (32) flips the signs of the
                // y_d^{[ρ]} and L_f^ρ h terms, which (31), (41) and the substitution of (29)
                // into (23) do not.
                let coef = |i: usize| (self.k[i - 1] + p0 * self.k[i] * ev.g2) * inv_g1;
                let gain_p = coef(1);
                let gain_i = ev.g2 * p0 * self.k[0] * inv_g1;
                let p = gain_p * e[0];
                let d: f64 = (2..=rho).map(|i| coef(i) * e[i - 1]).sum();
                let i = gain_i * xi;
                ControlOutput {
                    u: p + i + d + ff + n,
                    p,
                    i,
                    d,
                    ff,
                    n,
                    gain_p,
                    gain_i,
                    gain_d: if rho >= 2 { coef(2) } else { 0.0 },
                    pred_n: -n,
                    disturbance_estimate: Some(
                        -p0 * (self.k[0] * xi + self.weighted_error_sum(&e)),
                    ),
                }
            }
        }
    }

    fn state_rate(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        match self.mode {
            DisturbanceMode::Known { .. } => 0.0,
            DisturbanceMode::Integral { .. } => {
                input.reference.d[0] - self.eval(input.state).lie[0]
            }
            DisturbanceMode::Observer { p0, .. } => {
                let (a, c) = self.observer_coeffs(input, p0, u_applied);
                -a * xi - c
            }
        }
    }

    fn advance(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        match self.mode {
            DisturbanceMode::Known { .. } => xi,
            DisturbanceMode::Integral { .. } => {
                xi + input.period_s * self.state_rate(input, xi, u_applied)
            }
            DisturbanceMode::Observer { p0, .. } => {
                // ż = −a·z − c with x and u held over the period: solved exactly, so the
                // discrete observer is stable for any p0·G2·period.
                let (a, c) = self.observer_coeffs(input, p0, u_applied);
                let h = input.period_s;
                let phi = if (a * h).abs() < 1e-12 {
                    h
                } else {
                    -crate::math::exp_m1(-a * h) / a
                };
                xi + (-a * xi - c) * phi
            }
        }
    }
}

impl<M: ControlAffineModel> Ngpc<M> {
    /// `ż = −a·z − c` with `a = l·g2`, `c = l·g2·p(x) + l·f + l·g1·u` (eq. 20, ERRATA E5).
    #[inline]
    fn observer_coeffs(&self, input: &ControlInput<'_>, p0: f64, u: f64) -> (f64, f64) {
        let x = input.state;
        let d = self.model.derivatives(x);
        let t = ObserverTerms::of(&d, self.rho, p0);
        let p = p0 * d.lie[self.rho - 1];
        (t.lg2, t.lg2 * p + t.lf + t.lg1 * u)
    }
}
