//! The nonlinear PI and PID predictive controllers (section 6): NGPC with integral action for
//! relative degree 1 (eq. 40) and 2 (eq. 41), written in their PI/PID form.
//!
//! Convention (ERRATA E4): `p0` is the paper's observer constant of eq. (25); the observer's
//! convergence rate is `p0·G2` (`p0/m` for the slider). Eq. (43) prints the same law with its
//! `p0` standing for `p0·G2`.

use super::ngpc::{check_input_gain, check_p0, nominal_state};
use super::{
    ControlError, ControlInput, ControlOutput, Controller, ControllerKind, LawGains, RefSample,
    Start, StateProbe, Tangent, TangentInput,
};
use crate::ad::{Dual, Quantities, Scalar};
use crate::model::{ControlAffineModel, DuffingModel, DuffingParams};

/// The nonlinear PID predictive controller written for the Duffing slider (eq. 41 with ERRATA
/// E3, E4):
///
/// ```text
/// u = P·e + I·∫e + D·ė − N(x) + m·ÿ_d/kt
/// P = (m·k0 + k1·p0)/kt,  I = k0·p0/kt,  D = (m·k1 + p0)/kt,
/// N(x) = −(c·ẋ + f1·x + f3·x³)/kt
/// ```
///
/// written with the closed forms of the slider's nominal parameters (not through the generic
/// model), so it is a second formulation of [`PidPredictive`] and `ngpc-integral` on this plant.
/// The last term is the reference feed-forward the paper drops by considering regulation (zero
/// for a step).
#[derive(Clone, Debug)]
pub struct DuffingPidPredictive {
    params: DuffingParams,
    k0: f64,
    k1: f64,
    p0: f64,
    start: Start,
    gain_p: f64,
    gain_i: f64,
    gain_d: f64,
    inv_kt: f64,
}

impl DuffingPidPredictive {
    /// Builds the controller from the nominal slider model, gains with ρ = 2, and p0 > 0.
    pub fn new(
        model: &DuffingModel,
        gains: impl Into<LawGains>,
        p0: f64,
        start: Start,
    ) -> Result<Self, ControlError> {
        let gains = gains.into();
        let params = *model.params();
        if gains.rho != 2 {
            return Err(ControlError::RelativeDegree {
                kind: ControllerKind::PidPredictive,
                needed: 2,
                got: gains.rho,
            });
        }
        if !gains.is_well_formed() {
            return Err(ControlError::GainSet { gains });
        }
        if !gains.hurwitz {
            return Err(ControlError::NotHurwitz { gains });
        }
        let kt = params.kt_n_per_u;
        if !(kt.is_finite() && kt != 0.0) {
            return Err(ControlError::InputGain {
                g1: kt / params.mass_kg,
                x: StateProbe::new(&[0.0, 0.0]),
            });
        }
        check_p0(p0, 1.0 / params.mass_kg)?;
        let (k0, k1, m) = (gains.k[0], gains.k[1], params.mass_kg);
        Ok(Self {
            params,
            k0,
            k1,
            p0,
            start,
            gain_p: (m * k0 + k1 * p0) / kt,
            gain_i: k0 * p0 / kt,
            gain_d: (m * k1 + p0) / kt,
            inv_kt: 1.0 / kt,
        })
    }

    /// The coefficients `(P, I, D)`; constant for the slider.
    pub fn pid(&self) -> (f64, f64, f64) {
        (self.gain_p, self.gain_i, self.gain_d)
    }
}

impl Controller for DuffingPidPredictive {
    fn kind(&self) -> ControllerKind {
        ControllerKind::PidPredictive
    }
    fn has_state(&self) -> bool {
        true
    }
    fn initial_state(&self, input: &ControlInput<'_>) -> f64 {
        match self.start {
            Start::Paper => 0.0,
            Start::Bumpless => {
                let e = input.reference.d[0] - input.state[0];
                let de = input.reference.d[1] - input.state[1];
                -(self.k1 * e + de) / self.k0
            }
        }
    }
    #[inline]
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        self.law_in(input.state[0], input.state[1], input.reference, xi)
    }
    #[inline]
    fn state_rate(&self, input: &ControlInput<'_>, _xi: f64, _u: f64) -> f64 {
        input.reference.d[0] - input.state[0]
    }
    fn tangent(&self, t: &TangentInput<'_>) -> Option<Tangent> {
        let rate = Dual::cst(t.reference.d[0]) - t.state[0];
        let out = self.law_in(t.state[0], t.state[1], t.reference, t.xi);
        Some(Tangent::euler(out, rate, t))
    }
}

impl DuffingPidPredictive {
    /// The law in any scalar at position `x` and velocity `v`.
    #[inline]
    fn law_in<S: Scalar>(&self, x: S, v: S, r: &RefSample, xi: S) -> ControlOutput<S> {
        let r = &r.d;
        let e = S::cst(r[0]) - x;
        let de = S::cst(r[1]) - v;
        // N(x) = −(c·ẋ + f1·x + f3·x³)/kt (ERRATA E3: c times the velocity).
        let pred_n = self.params.internal_force(x, v).mul_cst(self.inv_kt);
        let p = e.mul_cst(self.gain_p);
        let i = xi.mul_cst(self.gain_i);
        let d = de.mul_cst(self.gain_d);
        let ff = S::cst(self.params.mass_kg * r[2] * self.inv_kt);
        let n = -pred_n;
        ControlOutput {
            u: p + i + d + ff + n,
            p,
            i,
            d,
            ff,
            n,
            gain_p: S::cst(self.gain_p),
            gain_i: S::cst(self.gain_i),
            gain_d: S::cst(self.gain_d),
            pred_n,
            // The estimate implied by (29): b̂ = −p0·(k0·∫e + k1·e + ė).
            disturbance_estimate: Some(
                (xi.mul_cst(self.k0) + e.mul_cst(self.k1) + de).mul_cst(-self.p0),
            ),
            input_gain: Some(S::cst(self.params.kt_n_per_u / self.params.mass_kg)),
        }
    }
}

/// The nonlinear PI predictive controller (eq. 40) for any model of relative degree 1:
///
/// ```text
/// u = P(x)·e + I(x)·∫e − N(x) + ẏ_d/G1
/// P = (k0 + p0·G2)/G1,  I = G2·k0·p0/G1,  N = L_f h/G1
/// ```
#[derive(Clone, Debug)]
pub struct PiPredictive<M> {
    model: M,
    k0: f64,
    p0: f64,
    start: Start,
}

impl<M: ControlAffineModel> PiPredictive<M> {
    /// Builds the controller; the model must have relative degree 1.
    pub fn new(
        model: M,
        gains: impl Into<LawGains>,
        p0: f64,
        start: Start,
    ) -> Result<Self, ControlError> {
        let gains = gains.into();
        let rho = model.relative_degree();
        if rho != 1 || gains.rho != 1 {
            return Err(ControlError::RelativeDegree {
                kind: ControllerKind::PiPredictive,
                needed: 1,
                got: rho,
            });
        }
        if !gains.is_well_formed() {
            return Err(ControlError::GainSet { gains });
        }
        let x0 = nominal_state(&model);
        let x0 = &x0[..model.state_dim()];
        check_input_gain(&model, x0)?;
        check_p0(p0, model.disturbance_gain(x0))?;
        Ok(Self {
            model,
            k0: gains.k[0],
            p0,
            start,
        })
    }
}

impl<M: ControlAffineModel> Controller for PiPredictive<M> {
    fn kind(&self) -> ControllerKind {
        ControllerKind::PiPredictive
    }
    fn has_state(&self) -> bool {
        true
    }
    fn initial_state(&self, input: &ControlInput<'_>) -> f64 {
        match self.start {
            Start::Paper => 0.0,
            Start::Bumpless => -(input.reference.d[0] - self.output(input.state)) / self.k0,
        }
    }
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        let q = Quantities::from(&self.model.derivatives(input.state));
        self.law_in(&q, input.reference, xi)
    }
    fn state_rate(&self, input: &ControlInput<'_>, _xi: f64, _u: f64) -> f64 {
        input.reference.d[0] - self.output(input.state)
    }
    fn tangent(&self, t: &TangentInput<'_>) -> Option<Tangent> {
        let q = self.model.tangent_quantities(t.state)?;
        let rate = Dual::cst(t.reference.d[0]) - q.lie[0];
        Some(Tangent::euler(self.law_in(&q, t.reference, t.xi), rate, t))
    }
}

impl<M: ControlAffineModel> PiPredictive<M> {
    /// The law in any scalar, from the model's quantities at the measured state.
    #[inline]
    fn law_in<S: Scalar>(&self, q: &Quantities<S>, r: &RefSample, xi: S) -> ControlOutput<S> {
        let (lie, g1, g2) = (q.lie, q.g1, q.g2);
        let e = S::cst(r.d[0]) - lie[0];
        let gain_p = g2.mul_cst(self.p0).add_cst(self.k0) / g1;
        let gain_i = g2.mul_cst(self.k0).mul_cst(self.p0) / g1;
        let pred_n = lie[1] / g1;
        let p = gain_p * e;
        let i = gain_i * xi;
        let ff = S::cst(r.d[1]) / g1;
        let n = -pred_n;
        let zero = S::cst(0.0);
        ControlOutput {
            u: p + i + ff + n,
            p,
            i,
            d: zero,
            ff,
            n,
            gain_p,
            gain_i,
            gain_d: zero,
            pred_n,
            disturbance_estimate: Some((xi.mul_cst(self.k0) + e).mul_cst(-self.p0)),
            input_gain: Some(g1),
        }
    }
}

impl<M: ControlAffineModel> PiPredictive<M> {
    /// `y = h(x) = L_f^0 h(x)`.
    #[inline]
    fn output(&self, x: &[f64]) -> f64 {
        self.model.output_of(x)
    }
}

/// The nonlinear PID predictive controller (eq. 41 with ERRATA E3, E4) for any model of
/// relative degree 2:
///
/// ```text
/// u = P(x)·e + I(x)·∫e + D(x)·ė − N(x) + ÿ_d/G1
/// P = (k0 + p0·k1·G2)/G1,  I = p0·k0·G2/G1,  D = (k1 + p0·G2)/G1,  N = L_f²h/G1
/// ```
///
/// with G1 = L_g L_f h, G2 = L_p L_f h and L_f²h of the model at the measured state (by automatic
/// differentiation for the families and formula models). This is (31)–(32) for ρ = 2 term by
/// term: the printed (32) already multiplies ∫e by G2(x)·p0·k0/G1(x), so (41) and (32) are one
/// law whether G2/G1 is constant or not, and with the paper's start both equal the observer form
/// (20)–(23) in continuous time (the observer's b̂ obeys (27), `d b̂/dt = −p0·Σ k_i e^[i]`, for any
/// G2(x)). What differs when G2/G1 depends on the state is a *scheduled* integral, ∫ I(x)·e dτ,
/// which is not the paper's law (the project's documentation, `docs/controllers.md`, derives
/// it and gives the measured difference on the levitation).
#[derive(Clone, Debug)]
pub struct PidPredictive<M> {
    model: M,
    k0: f64,
    k1: f64,
    p0: f64,
    start: Start,
}

impl<M: ControlAffineModel> PidPredictive<M> {
    /// Builds the controller; the model must have relative degree 2, G1 finite and non-zero
    /// and p0 the sign of G2 at the model's nominal state.
    pub fn new(
        model: M,
        gains: impl Into<LawGains>,
        p0: f64,
        start: Start,
    ) -> Result<Self, ControlError> {
        let gains = gains.into();
        let rho = model.relative_degree();
        if rho != 2 || gains.rho != 2 {
            return Err(ControlError::RelativeDegree {
                kind: ControllerKind::PidPredictive,
                needed: 2,
                got: if rho != 2 { rho } else { gains.rho },
            });
        }
        if !gains.is_well_formed() {
            return Err(ControlError::GainSet { gains });
        }
        if !gains.hurwitz {
            return Err(ControlError::NotHurwitz { gains });
        }
        let x0 = nominal_state(&model);
        let x0 = &x0[..model.state_dim()];
        check_input_gain(&model, x0)?;
        check_p0(p0, model.disturbance_gain(x0))?;
        Ok(Self {
            model,
            k0: gains.k[0],
            k1: gains.k[1],
            p0,
            start,
        })
    }

    /// The coefficients `(P(x), I(x), D(x))` at the state `x`.
    pub fn pid_at(&self, x: &[f64]) -> (f64, f64, f64) {
        let q = Quantities::from(&self.model.derivatives(x));
        let out = self.law_in(&q, &RefSample::default(), 0.0);
        (out.gain_p, out.gain_i, out.gain_d)
    }

    /// The law in any scalar, from the model's quantities at the measured state.
    #[inline]
    fn law_in<S: Scalar>(&self, q: &Quantities<S>, r: &RefSample, xi: S) -> ControlOutput<S> {
        let (lie, g1, g2) = (q.lie, q.g1, q.g2);
        let e = S::cst(r.d[0]) - lie[0];
        let de = S::cst(r.d[1]) - lie[1];
        let inv_g1 = S::cst(1.0) / g1;
        let gain_p = g2.mul_cst(self.p0 * self.k1).add_cst(self.k0) * inv_g1;
        let gain_i = g2.mul_cst(self.p0 * self.k0) * inv_g1;
        let gain_d = g2.mul_cst(self.p0).add_cst(self.k1) * inv_g1;
        let pred_n = lie[2] * inv_g1;
        let p = gain_p * e;
        let i = gain_i * xi;
        let d = gain_d * de;
        let ff = inv_g1.mul_cst(r.d[2]);
        let n = -pred_n;
        ControlOutput {
            u: p + i + d + ff + n,
            p,
            i,
            d,
            ff,
            n,
            gain_p,
            gain_i,
            gain_d,
            pred_n,
            // The estimate implied by (29): b̂ = −p0·(k0·∫e + k1·e + ė).
            disturbance_estimate: Some(
                (xi.mul_cst(self.k0) + e.mul_cst(self.k1) + de).mul_cst(-self.p0),
            ),
            input_gain: Some(g1),
        }
    }
}

impl<M: ControlAffineModel> Controller for PidPredictive<M> {
    fn kind(&self) -> ControllerKind {
        ControllerKind::PidPredictive
    }
    fn has_state(&self) -> bool {
        true
    }
    fn initial_state(&self, input: &ControlInput<'_>) -> f64 {
        match self.start {
            Start::Paper => 0.0,
            Start::Bumpless => {
                // ∫e preloaded so that the b̂ implied by (29) is zero at start.
                let d = self.model.derivatives(input.state);
                let e = input.reference.d[0] - d.lie[0];
                let de = input.reference.d[1] - d.lie[1];
                -(self.k1 * e + de) / self.k0
            }
        }
    }
    #[inline]
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        let q = Quantities::from(&self.model.derivatives(input.state));
        self.law_in(&q, input.reference, xi)
    }
    #[inline]
    fn state_rate(&self, input: &ControlInput<'_>, _xi: f64, _u: f64) -> f64 {
        input.reference.d[0] - self.model.output_of(input.state)
    }
    fn tangent(&self, t: &TangentInput<'_>) -> Option<Tangent> {
        let q = self.model.tangent_quantities(t.state)?;
        let rate = Dual::cst(t.reference.d[0]) - q.lie[0];
        Some(Tangent::euler(self.law_in(&q, t.reference, t.xi), rate, t))
    }
}
