//! The Duffing slider driven through a first-order actuator lag: `kind = "duffing-lag"`,
//! relative degree 3.
//!
//! ```text
//! ẋ = v
//! m·v̇ = F − c·v − f1·x − f3·x³
//! τ·Ḟ = kt·u − F + b
//! y = x
//! ```
//!
//! The modelled disturbance b enters with the input (an actuator-level offset, ρ_b = ρ = 3):
//! the paper treats only that case (section 2: "the case where the disturbance relative degree
//! is less than the input relative degree is not considered"). Friction, loads and model error
//! act at the force level and are unmatched: the observer form leaves an offset for them, the
//! integral form removes their constant part (its state integrates `y_d − y` itself).

use super::common_params::{DAMPING, F1, F3, KT, MASS};
use super::{
    Fields, ModelError, ModelFamily, ParamDef, SliderDynamics, SliderOutput, check_values, positive,
};
use crate::ad::Scalar;

/// The lag's time constant τ.
const TAU: ParamDef = ParamDef {
    key: "tau_s",
    what: "actuator lag time constant",
    check: positive,
    allowed: "finite and > 0 s",
    scales: false,
};

/// The lagged Duffing slider: state `(x, v, F)`, output `x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DuffingLagModel {
    /// Mass m in kg (> 0).
    pub mass_kg: f64,
    /// Viscous damping c in N·s/m (≥ 0).
    pub damping_ns_m: f64,
    /// Linear spring f1 in N/m (≥ 0).
    pub f1_n_m: f64,
    /// Cubic spring f3 in N/m³ (≥ 0).
    pub f3_n_m3: f64,
    /// Actuator constant kt in N per unit of u (≠ 0).
    pub kt_n_per_u: f64,
    /// Lag time constant τ in s (> 0).
    pub tau_s: f64,
}

impl DuffingLagModel {
    /// The paper's slider (section 7) behind a 20 ms lag.
    pub const PAPER_20MS: DuffingLagModel = DuffingLagModel {
        mass_kg: 1.0,
        damping_ns_m: 5.0,
        f1_n_m: 100.0,
        f3_n_m3: 500_000.0,
        kt_n_per_u: 1.0,
        tau_s: 0.02,
    };

    #[inline]
    fn spring(&self, x: f64) -> f64 {
        x * (self.f1_n_m + self.f3_n_m3 * x * x)
    }
}

control_affine_by_ad!(DuffingLagModel, 3, 3);

impl Fields for DuffingLagModel {
    #[inline]
    fn dim(&self) -> usize {
        3
    }
    /// `f = (v, (F − c·v − f1·x − f3·x³)/m, −F/τ)`.
    #[inline]
    fn f<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        let spring = x[0] * (x[0] * x[0]).mul_cst(self.f3_n_m3).add_cst(self.f1_n_m);
        out[0] = x[1];
        out[1] = (x[2] - x[1].mul_cst(self.damping_ns_m) - spring) / S::cst(self.mass_kg);
        out[2] = -x[2] / S::cst(self.tau_s);
    }
    /// `g = (0, 0, kt/τ)`.
    #[inline]
    fn g<S: Scalar>(&self, _x: &[S], out: &mut [S]) {
        out[0] = S::cst(0.0);
        out[1] = S::cst(0.0);
        out[2] = S::cst(self.kt_n_per_u / self.tau_s);
    }
    /// `p = (0, 0, 1/τ)`: b enters with the input, at the actuator.
    #[inline]
    fn p<S: Scalar>(&self, _x: &[S], out: &mut [S]) {
        out[0] = S::cst(0.0);
        out[1] = S::cst(0.0);
        out[2] = S::cst(1.0 / self.tau_s);
    }
    /// `y = x`.
    #[inline]
    fn h<S: Scalar>(&self, x: &[S]) -> S {
        x[0]
    }
}

impl SliderDynamics for DuffingLagModel {
    #[inline]
    fn mass_kg(&self) -> f64 {
        self.mass_kg
    }
    #[inline]
    fn kt_n_per_u(&self) -> f64 {
        self.kt_n_per_u
    }
    #[inline]
    fn output(&self) -> SliderOutput {
        SliderOutput::Position
    }
    #[inline]
    fn spring_force_n(&self, x_m: f64) -> f64 {
        self.spring(x_m)
    }
    #[inline]
    fn damping_force_n(&self, v_m_s: f64) -> f64 {
        self.damping_ns_m * v_m_s
    }
    #[inline]
    fn force_state(&self) -> Option<usize> {
        Some(2)
    }
    /// `Ḟ = (F_cmd − F)/τ` with `F_cmd = kt·u` after the effort limit.
    #[inline]
    fn actuator_rates(&self, x: &[f64], command_n: f64, out: &mut [f64]) {
        out[0] = (command_n - x[2]) / self.tau_s;
    }
}

impl ModelFamily for DuffingLagModel {
    const KIND: &'static str = "duffing-lag";
    const PARAMS: &'static [ParamDef] = &[MASS, DAMPING, F1, F3, KT, TAU];
    fn from_values(v: &[f64]) -> Result<Self, ModelError> {
        check_values(Self::PARAMS, v)?;
        Ok(DuffingLagModel {
            mass_kg: v[0],
            damping_ns_m: v[1],
            f1_n_m: v[2],
            f3_n_m3: v[3],
            kt_n_per_u: v[4],
            tau_s: v[5],
        })
    }
    fn write_values(&self, out: &mut [f64]) {
        let v = [
            self.mass_kg,
            self.damping_ns_m,
            self.f1_n_m,
            self.f3_n_m3,
            self.kt_n_per_u,
            self.tau_s,
        ];
        out[..v.len()].copy_from_slice(&v);
    }
}
