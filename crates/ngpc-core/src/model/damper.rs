//! A carriage with linear and cubic drag and no spring, whose *velocity* is the output:
//! `kind = "damper"`, relative degree 1, for the PI predictive controller (eq. 40).
//!
//! ```text
//! ẋ = v
//! m·v̇ = kt·u − c·v − c3·v³ + b
//! y = v
//! ```
//!
//! The position is carried in the state (it does not enter the dynamics or the output) so that
//! the plants can hold the joint limits and draw the carriage.

use super::common_params::{DAMPING, KT, MASS};
use super::{
    Fields, ModelError, ModelFamily, ParamDef, SliderDynamics, SliderOutput, check_values,
    non_negative,
};
use crate::ad::Scalar;

const DAMPING3: ParamDef = ParamDef {
    key: "damping3_ns3_m3",
    what: "cubic drag",
    check: non_negative,
    allowed: "finite and >= 0 N*s^3/m^3",
    scales: true,
};

/// The velocity loop of a carriage with drag: state `(x, v)`, output `v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicDamper {
    /// Mass in kg (> 0).
    pub mass_kg: f64,
    /// Linear drag c in N·s/m (≥ 0).
    pub damping_ns_m: f64,
    /// Cubic drag c3 in N·s³/m³ (≥ 0).
    pub damping3_ns3_m3: f64,
    /// Actuator constant in N per unit of u.
    pub kt_n_per_u: f64,
}

impl CubicDamper {
    /// The drag `c·v + c3·v³` in N at velocity `v` in m/s.
    #[inline]
    fn drag(&self, v: f64) -> f64 {
        self.damping_ns_m * v + self.damping3_ns3_m3 * v * v * v
    }
}

control_affine_by_ad!(CubicDamper, 2, 1);

impl Fields for CubicDamper {
    #[inline]
    fn dim(&self) -> usize {
        2
    }
    /// `f = (v, −(c·v + c3·v³)/m)`.
    #[inline]
    fn f<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        let drag = x[1]
            * (x[1] * x[1])
                .mul_cst(self.damping3_ns3_m3)
                .add_cst(self.damping_ns_m);
        out[0] = x[1];
        out[1] = -drag / S::cst(self.mass_kg);
    }
    /// `g = (0, kt/m)`.
    #[inline]
    fn g<S: Scalar>(&self, _x: &[S], out: &mut [S]) {
        out[0] = S::cst(0.0);
        out[1] = S::cst(self.kt_n_per_u / self.mass_kg);
    }
    /// `p = (0, 1/m)`.
    #[inline]
    fn p<S: Scalar>(&self, _x: &[S], out: &mut [S]) {
        out[0] = S::cst(0.0);
        out[1] = S::cst(1.0 / self.mass_kg);
    }
    /// `y = v`.
    #[inline]
    fn h<S: Scalar>(&self, x: &[S]) -> S {
        x[1]
    }
}

impl SliderDynamics for CubicDamper {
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
        SliderOutput::Velocity
    }
    #[inline]
    fn spring_force_n(&self, _x_m: f64) -> f64 {
        0.0
    }
    #[inline]
    fn has_spring(&self) -> bool {
        false
    }
    #[inline]
    fn damping_force_n(&self, v_m_s: f64) -> f64 {
        self.drag(v_m_s)
    }
}

impl ModelFamily for CubicDamper {
    const KIND: &'static str = "damper";
    const PARAMS: &'static [ParamDef] = &[MASS, DAMPING, DAMPING3, KT];
    fn from_values(v: &[f64]) -> Result<Self, ModelError> {
        check_values(Self::PARAMS, v)?;
        Ok(CubicDamper {
            mass_kg: v[0],
            damping_ns_m: v[1],
            damping3_ns3_m3: v[2],
            kt_n_per_u: v[3],
        })
    }
    fn write_values(&self, out: &mut [f64]) {
        let v = [
            self.mass_kg,
            self.damping_ns_m,
            self.damping3_ns3_m3,
            self.kt_n_per_u,
        ];
        out[..v.len()].copy_from_slice(&v);
    }
}
