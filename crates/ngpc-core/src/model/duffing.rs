//! The controlled Duffing equation of the paper's example (eq. 42): `kind = "duffing"`.

use super::common_params::{DAMPING, F1, F3, KT, MASS};
use super::{
    Fields, ModelError, ModelFamily, ParamDef, SliderDynamics, SliderOutput, check_param,
    check_values,
};
use crate::ad::Scalar;

/// Parameters of the Duffing slider `m·ẍ + c·ẋ + f1·x + f3·x³ = kt·u + b` (eq. 42).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DuffingParams {
    /// Mass m in kg (> 0).
    pub mass_kg: f64,
    /// Viscous damping c in N·s/m (≥ 0).
    pub damping_ns_m: f64,
    /// Linear spring stiffness f1 in N/m (≥ 0).
    pub f1_n_m: f64,
    /// Cubic spring stiffness f3 in N/m³ (≥ 0).
    pub f3_n_m3: f64,
    /// Actuator constant kt in N per unit of u (the paper's "torque constant"; finite).
    pub kt_n_per_u: f64,
}

impl DuffingParams {
    /// The paper's example plant (section 7): m = 1 kg, c = 5 N·s/m, f1 = 100 N/m,
    /// f3 = 500 000 N/m³, kt = 1.
    pub const PAPER: DuffingParams = DuffingParams {
        mass_kg: 1.0,
        damping_ns_m: 5.0,
        f1_n_m: 100.0,
        f3_n_m3: 500_000.0,
        kt_n_per_u: 1.0,
    };

    /// The paper's modelling-error case: every plant parameter but kt scaled by +20 %
    /// (m = 1.2, c = 6, f1 = 120, f3 = 600 000).
    pub const PAPER_PLUS_20: DuffingParams = DuffingParams {
        mass_kg: 1.2,
        damping_ns_m: 6.0,
        f1_n_m: 120.0,
        f3_n_m3: 600_000.0,
        kt_n_per_u: 1.0,
    };

    /// Checks that every parameter is finite and physical.
    pub fn validate(&self) -> Result<(), ModelError> {
        check_param(
            "mass_kg",
            self.mass_kg,
            self.mass_kg > 0.0,
            "finite and > 0",
        )?;
        check_param(
            "damping_ns_m",
            self.damping_ns_m,
            self.damping_ns_m >= 0.0,
            "finite and >= 0",
        )?;
        check_param("f1_n_m", self.f1_n_m, self.f1_n_m >= 0.0, "finite and >= 0")?;
        check_param(
            "f3_n_m3",
            self.f3_n_m3,
            self.f3_n_m3 >= 0.0,
            "finite and >= 0",
        )?;
        check_param("kt_n_per_u", self.kt_n_per_u, true, "finite")?;
        Ok(())
    }

    /// The spring force `f1·x + f3·x³` in N at position `x_m`.
    #[inline]
    pub fn spring_force_n(&self, x_m: f64) -> f64 {
        x_m * (self.f1_n_m + self.f3_n_m3 * x_m * x_m)
    }

    /// Everything the model explains of `m·ẍ`: `-(c·ẋ + f1·x + f3·x³)` in N.
    #[inline]
    pub fn internal_force_n(&self, x_m: f64, v_m_s: f64) -> f64 {
        self.internal_force(x_m, v_m_s)
    }

    /// [`DuffingParams::internal_force_n`] in any scalar (the same operations in the same
    /// order, so the f64 values are bit for bit those of the f64 formulas).
    #[inline]
    pub fn internal_force<T: Scalar>(&self, x_m: T, v_m_s: T) -> T {
        -(v_m_s.mul_cst(self.damping_ns_m)
            + x_m * (x_m.mul_cst(self.f3_n_m3) * x_m).add_cst(self.f1_n_m))
    }

    /// The lumped disturbance b that makes eq. (42) hold for an observed motion:
    /// `b = m·a − kt·u + c·ẋ + f1·x + f3·x³`.
    #[inline]
    pub fn lumped_disturbance_n(&self, x_m: f64, v_m_s: f64, a_m_s2: f64, u: f64) -> f64 {
        self.mass_kg * a_m_s2 - self.kt_n_per_u * u - self.internal_force_n(x_m, v_m_s)
    }
}

impl Default for DuffingParams {
    fn default() -> Self {
        Self::PAPER
    }
}

/// The nominal Duffing slider as a control-affine model: state `x = [position, velocity]`,
/// output `y = position`, relative degree 2, `G1 = kt/m`, `G2 = 1/m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DuffingModel {
    params: DuffingParams,
}

impl DuffingModel {
    /// Builds the model from validated parameters.
    pub fn new(params: DuffingParams) -> Result<Self, ModelError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters this model was built with.
    pub fn params(&self) -> &DuffingParams {
        &self.params
    }
}

control_affine_by_ad!(DuffingModel, 2, 2);

impl Fields for DuffingModel {
    #[inline]
    fn dim(&self) -> usize {
        2
    }
    /// `f = (v, −(c·v + f1·x + f3·x³)/m)`.
    #[inline]
    fn f<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        let p = &self.params;
        let spring = x[0] * (x[0] * x[0]).mul_cst(p.f3_n_m3).add_cst(p.f1_n_m);
        out[0] = x[1];
        out[1] = -(x[1].mul_cst(p.damping_ns_m) + spring) / S::cst(p.mass_kg);
    }
    /// `g = (0, kt/m)`.
    #[inline]
    fn g<S: Scalar>(&self, _x: &[S], out: &mut [S]) {
        out[0] = S::cst(0.0);
        out[1] = S::cst(self.params.kt_n_per_u / self.params.mass_kg);
    }
    /// `p = (0, 1/m)`: b is a force on the carriage.
    #[inline]
    fn p<S: Scalar>(&self, _x: &[S], out: &mut [S]) {
        out[0] = S::cst(0.0);
        out[1] = S::cst(1.0 / self.params.mass_kg);
    }
    /// `y = x`.
    #[inline]
    fn h<S: Scalar>(&self, x: &[S]) -> S {
        x[0]
    }
}

impl SliderDynamics for DuffingModel {
    #[inline]
    fn mass_kg(&self) -> f64 {
        self.params.mass_kg
    }
    #[inline]
    fn kt_n_per_u(&self) -> f64 {
        self.params.kt_n_per_u
    }
    #[inline]
    fn output(&self) -> SliderOutput {
        SliderOutput::Position
    }
    #[inline]
    fn spring_force_n(&self, x_m: f64) -> f64 {
        self.params.spring_force_n(x_m)
    }
    #[inline]
    fn damping_force_n(&self, v_m_s: f64) -> f64 {
        self.params.damping_ns_m * v_m_s
    }
}

impl ModelFamily for DuffingModel {
    const KIND: &'static str = "duffing";
    const PARAMS: &'static [ParamDef] = &[MASS, DAMPING, F1, F3, KT];
    fn from_values(v: &[f64]) -> Result<Self, ModelError> {
        check_values(Self::PARAMS, v)?;
        DuffingModel::new(DuffingParams {
            mass_kg: v[0],
            damping_ns_m: v[1],
            f1_n_m: v[2],
            f3_n_m3: v[3],
            kt_n_per_u: v[4],
        })
    }
    fn write_values(&self, out: &mut [f64]) {
        let p = &self.params;
        let v = [p.mass_kg, p.damping_ns_m, p.f1_n_m, p.f3_n_m3, p.kt_n_per_u];
        out[..v.len()].copy_from_slice(&v);
    }
}
