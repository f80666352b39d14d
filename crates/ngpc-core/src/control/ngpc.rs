//! NGPC (eqs. 3/9), NGPC with the nonlinear disturbance observer (eqs. 20, 21, 23) and NGPC
//! with integral action (eq. 32), for any control-affine model of relative degree ρ.

use super::{
    ControlError, ControlInput, ControlOutput, Controller, ControllerKind, LawGains, RefSample,
    StateProbe, Tangent, TangentInput,
};
use crate::ad::{Quantities, Scalar};
#[cfg(doc)]
use crate::model::ObserverTerms;
use crate::model::{ControlAffineModel, MAX_RELATIVE_DEGREE, MAX_STATE};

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

/// The model's Lie derivatives at one state.
struct Eval {
    lie: [f64; MAX_RELATIVE_DEGREE + 1],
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
        let x0 = nominal_state(&model);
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
        Eval {
            lie: self.model.derivatives(x).lie,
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

/// Where a controller checks its model at build: the model's [nominal
/// state](ControlAffineModel::nominal_state).
pub(super) fn nominal_state<M: ControlAffineModel>(model: &M) -> [f64; MAX_STATE] {
    let mut x = [0.0; MAX_STATE];
    let n = model.state_dim().min(MAX_STATE);
    model.nominal_state(&mut x[..n]);
    x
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

    #[inline]
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        let q = Quantities::from(&self.model.derivatives(input.state));
        self.law_in(&q, input.reference, xi)
    }

    fn state_rate(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        if let DisturbanceMode::Known { .. } = self.mode {
            return 0.0;
        }
        let q = Quantities::from(&self.model.derivatives(input.state));
        self.rate_in(&q, input.reference, xi, u_applied)
    }

    fn advance(&self, input: &ControlInput<'_>, xi: f64, u_applied: f64) -> f64 {
        if let DisturbanceMode::Known { .. } = self.mode {
            return xi;
        }
        let q = Quantities::from(&self.model.derivatives(input.state));
        self.next_in(&q, input.reference, input.period_s, xi, u_applied)
    }

    fn tangent(&self, t: &TangentInput<'_>) -> Option<Tangent> {
        let q = self.model.tangent_quantities(t.state)?;
        Some(Tangent {
            out: self.law_in(&q, t.reference, t.xi),
            rate: self.rate_in(&q, t.reference, t.xi, t.u_applied),
            next: self.next_in(&q, t.reference, t.period_s, t.xi, t.u_applied),
        })
    }
}

impl<M: ControlAffineModel> Ngpc<M> {
    /// The law in any scalar, from the model's quantities at the measured state.
    #[inline]
    fn law_in<T: Scalar>(&self, q: &Quantities<T>, r: &RefSample, xi: T) -> ControlOutput<T> {
        let rho = self.rho;
        let zero = T::cst(0.0);
        let mut e = [zero; MAX_RELATIVE_DEGREE];
        for (i, ei) in e.iter_mut().enumerate().take(rho) {
            *ei = T::cst(r.d[i]) - q.lie[i];
        }
        let inv_g1 = T::cst(1.0) / q.g1;
        let ff = inv_g1.mul_cst(r.d[rho]);
        let n = -q.lie[rho] * inv_g1;
        match self.mode {
            DisturbanceMode::Known { .. } | DisturbanceMode::Observer { .. } => {
                // u = −G1⁻¹(Σ_{i=0..ρ} k_i(L_f^i h − y_d^{[i]}) + G2·b) (eq. 9 / 23, ERRATA E8:
                // G2·b̂ once, outside the sum).
                let b = match self.mode {
                    DisturbanceMode::Known { b_n } => T::cst(b_n),
                    DisturbanceMode::Observer { p0, .. } => xi + q.lie[rho - 1].mul_cst(p0),
                    DisturbanceMode::Integral { .. } => unreachable!(),
                };
                let p = e[0].mul_cst(self.k[0]) * inv_g1;
                let d = (1..rho).fold(zero, |s, i| s + e[i].mul_cst(self.k[i])) * inv_g1;
                let i = -q.g2 * b * inv_g1;
                ControlOutput {
                    u: p + i + d + ff + n,
                    p,
                    i,
                    d,
                    ff,
                    n,
                    gain_p: inv_g1.mul_cst(self.k[0]),
                    gain_i: zero,
                    gain_d: if rho >= 2 {
                        inv_g1.mul_cst(self.k[1])
                    } else {
                        zero
                    },
                    pred_n: -n,
                    disturbance_estimate: match self.mode {
                        DisturbanceMode::Observer { .. } => Some(b),
                        _ => None,
                    },
                    input_gain: Some(q.g1),
                }
            }
            DisturbanceMode::Integral { p0, .. } => {
                // u = G1⁻¹(Σ_{i=1..ρ}(k_{i-1} + p0·k_i·G2)·e^{[i-1]} − L_f^ρ h + y_d^{[ρ]}
                //          + G2·p0·k0·∫e)
                // This is (31) with b̄(0) = 0; the printed (32) flips the signs of the
                // y_d^{[ρ]} and L_f^ρ h terms, which (31), (41) and the substitution of (29)
                // into (23) do not.
                let coef = |i: usize| q.g2.mul_cst(p0 * self.k[i]).add_cst(self.k[i - 1]) * inv_g1;
                let gain_p = coef(1);
                let gain_i = q.g2.mul_cst(p0).mul_cst(self.k[0]) * inv_g1;
                let p = gain_p * e[0];
                let d = (2..=rho).fold(zero, |s, i| s + coef(i) * e[i - 1]);
                let i = gain_i * xi;
                let weighted = (1..=rho).fold(zero, |s, i| s + e[i - 1].mul_cst(self.k[i]));
                ControlOutput {
                    u: p + i + d + ff + n,
                    p,
                    i,
                    d,
                    ff,
                    n,
                    gain_p,
                    gain_i,
                    gain_d: if rho >= 2 { coef(2) } else { zero },
                    pred_n: -n,
                    disturbance_estimate: Some((xi.mul_cst(self.k[0]) + weighted).mul_cst(-p0)),
                    input_gain: Some(q.g1),
                }
            }
        }
    }

    /// `dξ/dt` in any scalar: the error for the integral, eq. (20) for the observer.
    #[inline]
    fn rate_in<T: Scalar>(&self, q: &Quantities<T>, r: &RefSample, xi: T, u: T) -> T {
        match self.mode {
            DisturbanceMode::Known { .. } => T::cst(0.0),
            DisturbanceMode::Integral { .. } => T::cst(r.d[0]) - q.lie[0],
            DisturbanceMode::Observer { p0, .. } => {
                let (a, c) = self.observer_coeffs(q, p0, u);
                -a * xi - c
            }
        }
    }

    /// ξ one period `h` later in any scalar.
    #[inline]
    fn next_in<T: Scalar>(&self, q: &Quantities<T>, r: &RefSample, h: f64, xi: T, u: T) -> T {
        match self.mode {
            DisturbanceMode::Known { .. } => xi,
            DisturbanceMode::Integral { .. } => xi + self.rate_in(q, r, xi, u).mul_cst(h),
            DisturbanceMode::Observer { p0, .. } => {
                // ż = −a·z − c with x and u held over the period: solved exactly, so the
                // discrete observer is stable for any p0·G2·period.
                let (a, c) = self.observer_coeffs(q, p0, u);
                let phi = if (a.value() * h).abs() < 1e-12 {
                    T::cst(h)
                } else {
                    -(-a).mul_cst(h).exp_m1() / a
                };
                xi + (-a * xi - c) * phi
            }
        }
    }

    /// `ż = −a·z − c` with `a = l·g2`, `c = l·g2·p(x) + l·f + l·g1·u` (eq. 20, ERRATA E5), where
    /// `l·f = p0·L_f^ρ h`, `l·g1 = p0·G1`, `l·g2 = p0·G2` ([`ObserverTerms::of`]).
    #[inline]
    fn observer_coeffs<T: Scalar>(&self, q: &Quantities<T>, p0: f64, u: T) -> (T, T) {
        let (lf, lg1, lg2) = (
            q.lie[self.rho].mul_cst(p0),
            q.g1.mul_cst(p0),
            q.g2.mul_cst(p0),
        );
        let p = q.lie[self.rho - 1].mul_cst(p0);
        (lg2, lg2 * p + lf + lg1 * u)
    }
}
