//! The models: a SISO control-affine abstraction (what the controllers know), its mechanical
//! reading as a slider (what the plants simulate), the model families and (with `alloc`) their
//! registry, which scenarios name with `[model] kind = "..."`.
//!
//! One model file describes one family for both sides: its [`ControlAffineModel`] vector fields
//! and Lie derivatives for the controllers, its [`SliderDynamics`] for the plants, and its
//! parameter table ([`ModelFamily::PARAMS`]) for scenario files. Adding a model is that file,
//! its `mod`/`pub use` here, and one line in the registry below.

/// Implements [`ControlAffineModel`] for a family from its [`Fields`] (f, g, p, h written once,
/// generic over the scalar): every derivative by automatic differentiation, for `$n` states and
/// relative degree `$rho`.
macro_rules! control_affine_by_ad {
    ($t:ty, $n:literal, $rho:literal) => {
        impl $crate::model::ControlAffineModel for $t {
            #[inline]
            fn state_dim(&self) -> usize {
                $n
            }
            #[inline]
            fn relative_degree(&self) -> usize {
                $rho
            }
            #[inline]
            fn derivatives(&self, x: &[f64]) -> $crate::ad::Derivatives {
                $crate::ad::derivatives::<Self, $n, $rho>(self, x)
            }
            #[inline]
            fn lie_derivatives(&self, x: &[f64], out: &mut [f64]) {
                out[..=$rho].copy_from_slice(&self.derivatives(x).lie[..=$rho]);
            }
            #[inline]
            fn output_of(&self, x: &[f64]) -> f64 {
                $crate::ad::Fields::h::<f64>(self, &x[..$n])
            }
            #[inline]
            fn input_gain(&self, x: &[f64]) -> f64 {
                self.derivatives(x).g1
            }
            #[inline]
            fn disturbance_gain(&self, x: &[f64]) -> f64 {
                self.derivatives(x).g2
            }
            #[inline]
            fn drift(&self, x: &[f64], out: &mut [f64]) {
                $crate::ad::Fields::f::<f64>(self, &x[..$n], &mut out[..$n]);
            }
            #[inline]
            fn input_field(&self, x: &[f64], out: &mut [f64]) {
                $crate::ad::Fields::g::<f64>(self, &x[..$n], &mut out[..$n]);
            }
            #[inline]
            fn disturbance_field(&self, x: &[f64], out: &mut [f64]) {
                $crate::ad::Fields::p::<f64>(self, &x[..$n], &mut out[..$n]);
            }
            #[inline]
            fn observer_gradient(&self, x: &[f64], out: &mut [f64]) {
                out[..$n].copy_from_slice(&self.derivatives(x).grad[..$n]);
            }
            fn tangent_quantities(
                &self,
                x: &[$crate::ad::Dual],
            ) -> Option<$crate::ad::Quantities<$crate::ad::Dual>> {
                let d = $crate::ad::derivatives_of::<Self, $crate::ad::Dual, $n, $rho>(self, x);
                Some($crate::ad::Quantities::from(&d))
            }
            fn tangent_fields(
                &self,
                x: &[$crate::ad::Dual],
                out: $crate::ad::FieldsOut<'_>,
            ) -> bool {
                $crate::ad::fields(self, x, out);
                true
            }
        }
    };
}

mod damper;
mod duffing;
mod duffing_lag;
#[cfg(feature = "alloc")]
pub mod formula;
#[cfg(feature = "alloc")]
#[macro_use]
mod registry;

pub use crate::ad::{Derivatives, Fields};
use crate::ad::{Dual, FieldsOut, Quantities};
pub use crate::dims::{MAX_RELATIVE_DEGREE, MAX_STATE};
pub use damper::CubicDamper;
pub use duffing::{DuffingModel, DuffingParams};
pub use duffing_lag::DuffingLagModel;
#[cfg(feature = "alloc")]
pub use formula::FormulaModel;
#[cfg(feature = "alloc")]
pub use registry::ModelVisitor;

// The registry: one line per model family (`[model] kind = "..."`).
#[cfg(feature = "alloc")]
model_registry! {
    Duffing => DuffingModel,
    DuffingLag => DuffingLagModel,
    Damper => CubicDamper,
}

/// A single-input single-output control-affine model (eq. 1):
///
/// ```text
/// ẋ = f(x) + g1(x)·u + g2(x)·b,    y = h(x)
/// ```
///
/// with a well-defined relative degree ρ for both the input and the disturbance (assumption A2
/// and section 2.2). Everything the NGPC family needs is read through this trait, so a
/// controller knows a plant only through the model it was given.
pub trait ControlAffineModel: Send + Sync {
    /// Dimension n of the state x (at most [`MAX_STATE`]).
    fn state_dim(&self) -> usize;
    /// Relative degree ρ of u → y and of b → y (at most [`MAX_RELATIVE_DEGREE`]).
    fn relative_degree(&self) -> usize;
    /// `L_f^i h(x)` for `i = 0..=ρ`, written to `out[0..=ρ]`.
    fn lie_derivatives(&self, x: &[f64], out: &mut [f64]);
    /// `G1(x) = L_{g1} L_f^{ρ-1} h(x)` (eq. 4).
    fn input_gain(&self, x: &[f64]) -> f64;
    /// `G2(x) = L_{g2} L_f^{ρ-1} h(x)` (eq. 10).
    fn disturbance_gain(&self, x: &[f64]) -> f64;
    /// The drift vector field f(x), written to `out[0..n]`.
    fn drift(&self, x: &[f64], out: &mut [f64]);
    /// The input vector field g1(x).
    fn input_field(&self, x: &[f64], out: &mut [f64]);
    /// The disturbance vector field g2(x).
    fn disturbance_field(&self, x: &[f64], out: &mut [f64]);
    /// The gradient `∂(L_f^{ρ-1} h)/∂x`, so that the observer gain is
    /// `l(x) = p0·∂(L_f^{ρ-1} h)/∂x` (eq. 26, ERRATA E6).
    fn observer_gradient(&self, x: &[f64], out: &mut [f64]);

    /// A state where the model is meant to run — its initial state, zeros unless the model says
    /// otherwise — written into `out[..n]`. A controller checks at build that G1 and G2 can be
    /// used there (a model singular at the zero state, such as a levitation written in absolute
    /// gap coordinates, names a state away from the singularity).
    fn nominal_state(&self, out: &mut [f64]) {
        out.fill(0.0);
    }

    /// The output `y = h(x)`.
    fn output_of(&self, x: &[f64]) -> f64 {
        let mut lie = [0.0; MAX_RELATIVE_DEGREE + 1];
        self.lie_derivatives(x, &mut lie[..=self.relative_degree()]);
        lie[0]
    }

    /// Everything a control update needs at `x` at once: the Lie derivatives, G1, G2, the
    /// observer's gradient and the three fields. The families compute it in one automatic
    /// differentiation pass ([`crate::ad::derivatives`]); this default assembles it from the methods
    /// above, for a model written by hand.
    fn derivatives(&self, x: &[f64]) -> Derivatives {
        let n = self.state_dim();
        let rho = self.relative_degree();
        let mut d = Derivatives {
            lie: [0.0; MAX_RELATIVE_DEGREE + 1],
            g1: self.input_gain(x),
            g2: self.disturbance_gain(x),
            grad: [0.0; MAX_STATE],
        };
        self.lie_derivatives(x, &mut d.lie[..=rho]);
        self.observer_gradient(x, &mut d.grad[..n]);
        d
    }

    /// The lumped disturbance b that makes this model explain an observed motion: the b of
    /// `y^{(ρ)} = L_f^ρ h(x) + G1(x)·u + G2(x)·b`, given the true `y^{(ρ)}` at the state `x`
    /// under the applied `u`. This is what a disturbance observer estimates; plants report it
    /// against the nominal model as the *true lumped disturbance*.
    fn lumped_disturbance(&self, x: &[f64], y_rho: f64, u: f64) -> f64 {
        let d = self.derivatives(x);
        (y_rho - d.lie[self.relative_degree()] - d.g1 * u) / d.g2
    }

    /// The law's quantities at a dual state (their derivative parts along its direction), for
    /// the exact linearisation; `None` for a model without [`Fields`].
    fn tangent_quantities(&self, _x: &[Dual]) -> Option<Quantities<Dual>> {
        None
    }

    /// f, g and p at a dual state into `out`; `false` for a model without [`Fields`].
    fn tangent_fields(&self, _x: &[Dual], _out: FieldsOut<'_>) -> bool {
        false
    }
}

#[cfg(feature = "alloc")]
impl<M: ControlAffineModel + ?Sized> ControlAffineModel for alloc::boxed::Box<M> {
    fn state_dim(&self) -> usize {
        (**self).state_dim()
    }
    fn relative_degree(&self) -> usize {
        (**self).relative_degree()
    }
    fn lie_derivatives(&self, x: &[f64], out: &mut [f64]) {
        (**self).lie_derivatives(x, out)
    }
    fn input_gain(&self, x: &[f64]) -> f64 {
        (**self).input_gain(x)
    }
    fn disturbance_gain(&self, x: &[f64]) -> f64 {
        (**self).disturbance_gain(x)
    }
    fn drift(&self, x: &[f64], out: &mut [f64]) {
        (**self).drift(x, out)
    }
    fn input_field(&self, x: &[f64], out: &mut [f64]) {
        (**self).input_field(x, out)
    }
    fn disturbance_field(&self, x: &[f64], out: &mut [f64]) {
        (**self).disturbance_field(x, out)
    }
    fn observer_gradient(&self, x: &[f64], out: &mut [f64]) {
        (**self).observer_gradient(x, out)
    }
    fn derivatives(&self, x: &[f64]) -> Derivatives {
        (**self).derivatives(x)
    }
    fn output_of(&self, x: &[f64]) -> f64 {
        (**self).output_of(x)
    }
    fn nominal_state(&self, out: &mut [f64]) {
        (**self).nominal_state(out)
    }
    fn lumped_disturbance(&self, x: &[f64], y_rho: f64, u: f64) -> f64 {
        (**self).lumped_disturbance(x, y_rho, u)
    }
    fn tangent_quantities(&self, x: &[Dual]) -> Option<Quantities<Dual>> {
        (**self).tangent_quantities(x)
    }
    fn tangent_fields(&self, x: &[Dual], out: FieldsOut<'_>) -> bool {
        (**self).tangent_fields(x, out)
    }
}

/// Which state a slider model's output is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SliderOutput {
    /// `y = x[0]`, the carriage position in m.
    Position,
    /// `y = x[1]`, the carriage velocity in m/s.
    Velocity,
}

impl SliderOutput {
    /// The state index of the output.
    pub fn index(self) -> usize {
        match self {
            SliderOutput::Position => 0,
            SliderOutput::Velocity => 1,
        }
    }
    /// The output's name.
    pub fn name(self) -> &'static str {
        match self {
            SliderOutput::Position => "position",
            SliderOutput::Velocity => "velocity",
        }
    }
    /// The output's unit.
    pub fn unit(self) -> &'static str {
        match self {
            SliderOutput::Position => "m",
            SliderOutput::Velocity => "m/s",
        }
    }
}

/// The mechanical reading of a model as a carriage on a rail — what the plants simulate.
///
/// The state layout is fixed: `x[0]` the position along the axis in m, `x[1]` the velocity in
/// m/s, `x[2..]` the actuator's own states (e.g. a lagged force). The motion is
///
/// ```text
/// m·v̇ = F_act(x, F_cmd) − spring(x0) − damping(x1) + F_ext,    ẋ[2..] = actuator_rates(x, F_cmd)
/// ```
///
/// where `F_cmd = kt·u` after the effort limit and `F_ext` is what the world adds (friction,
/// loads). A test checks, for every registered family, that this equals the control-affine
/// `f(x) + g1(x)·u + g2(x)·b` of the same model.
pub trait SliderDynamics: ControlAffineModel {
    /// Mass in kg.
    fn mass_kg(&self) -> f64;
    /// Actuator constant kt in N per unit of u.
    fn kt_n_per_u(&self) -> f64;
    /// Which state is the output.
    fn output(&self) -> SliderOutput;
    /// The spring's restoring force at position `x_m`, in N (acts as `−spring`).
    fn spring_force_n(&self, x_m: f64) -> f64;
    /// Whether the model has a spring at all (the 3D view draws one).
    fn has_spring(&self) -> bool {
        true
    }
    /// The damper's force at velocity `v_m_s`, in N (acts as `−damping`).
    fn damping_force_n(&self, v_m_s: f64) -> f64;
    /// Index of a state that is the actuator's force on the carriage, if it has one (a lag).
    fn force_state(&self) -> Option<usize> {
        None
    }
    /// The force the actuator exerts on the carriage, in N: the held command for a direct
    /// actuator, the lag's force state for a lagged one.
    #[inline]
    fn actuator_force_n(&self, x: &[f64], command_n: f64) -> f64 {
        match self.force_state() {
            Some(i) => x[i],
            None => command_n,
        }
    }
    /// The rates of the actuator states `x[2..]` under the command, written to `out` (one per
    /// actuator state; nothing for a direct actuator).
    fn actuator_rates(&self, _x: &[f64], _command_n: f64, _out: &mut [f64]) {}
    /// The model's own forces on the carriage, `−(damping(v) + spring(x))`, in N.
    #[inline]
    fn internal_force_n(&self, x: &[f64]) -> f64 {
        -(self.damping_force_n(x[1]) + self.spring_force_n(x[0]))
    }
    /// The force the engine applies to the carriage beside what the world adds: the
    /// actuator's `actuator_n`, less the spring and the damper, in N.
    #[inline]
    fn carriage_force_n(&self, x: &[f64], actuator_n: f64) -> f64 {
        actuator_n - self.spring_force_n(x[0]) - self.damping_force_n(x[1])
    }
}

#[cfg(feature = "alloc")]
impl<M: SliderDynamics + ?Sized> SliderDynamics for alloc::boxed::Box<M> {
    fn mass_kg(&self) -> f64 {
        (**self).mass_kg()
    }
    fn kt_n_per_u(&self) -> f64 {
        (**self).kt_n_per_u()
    }
    fn output(&self) -> SliderOutput {
        (**self).output()
    }
    fn spring_force_n(&self, x_m: f64) -> f64 {
        (**self).spring_force_n(x_m)
    }
    fn has_spring(&self) -> bool {
        (**self).has_spring()
    }
    fn damping_force_n(&self, v_m_s: f64) -> f64 {
        (**self).damping_force_n(v_m_s)
    }
    fn force_state(&self) -> Option<usize> {
        (**self).force_state()
    }
    fn actuator_force_n(&self, x: &[f64], command_n: f64) -> f64 {
        (**self).actuator_force_n(x, command_n)
    }
    fn actuator_rates(&self, x: &[f64], command_n: f64, out: &mut [f64]) {
        (**self).actuator_rates(x, command_n, out)
    }
    fn internal_force_n(&self, x: &[f64]) -> f64 {
        (**self).internal_force_n(x)
    }
    fn carriage_force_n(&self, x: &[f64], actuator_n: f64) -> f64 {
        (**self).carriage_force_n(x, actuator_n)
    }
}

/// One parameter of a model family, as scenario files write it.
#[derive(Clone, Copy, Debug)]
pub struct ParamDef {
    /// The key, with its unit (`mass_kg`).
    pub key: &'static str,
    /// What it is, for messages and docs.
    pub what: &'static str,
    /// Whether a value is allowed (the value is known to be finite).
    pub check: fn(f64) -> bool,
    /// What is allowed, in words.
    pub allowed: &'static str,
    /// Whether `[plant] scale` multiplies it (the paper's +20 % plant scales the mechanics).
    pub scales: bool,
}

/// A model family: a model type with its parameter table, buildable from scenario values.
pub trait ModelFamily:
    SliderDynamics + Fields + Clone + core::fmt::Debug + PartialEq + 'static
{
    /// The `kind` a scenario names it by.
    const KIND: &'static str;
    /// Its parameters, in the order [`ModelFamily::from_values`] reads and
    /// [`ModelFamily::write_values`] writes them.
    const PARAMS: &'static [ParamDef];
    /// Builds the model from values in [`ModelFamily::PARAMS`] order (validated).
    fn from_values(values: &[f64]) -> Result<Self, ModelError>;
    /// Writes its parameter values in [`ModelFamily::PARAMS`] order to `out[..PARAMS.len()]`.
    fn write_values(&self, out: &mut [f64]);
}

/// The observer's terms `l(x)f(x)`, `l(x)g1(x)` and `l(x)g2(x)` with
/// `l(x) = p0·∂(L_f^{ρ-1} h)/∂x` (eqs. 20 and 26; ERRATA E5: the `h(x)` printed in (19)–(20) is
/// this gain `l(x)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverTerms {
    /// `l(x)·f(x)`; equals `p0·L_f^ρ h(x)`.
    pub lf: f64,
    /// `l(x)·g1(x)`; equals `p0·G1(x)`.
    pub lg1: f64,
    /// `l(x)·g2(x)`; equals `p0·G2(x)`, the estimate's convergence rate (Lemma 1).
    pub lg2: f64,
}

/// Computes [`ObserverTerms`] by the dot products of the paper's observer:
/// `l(x) = p0·∂(L_f^{ρ-1} h)/∂x` against f, g1 and g2 (eqs. 20, 26).
pub fn observer_terms<M: ControlAffineModel + ?Sized>(
    model: &M,
    p0: f64,
    x: &[f64],
) -> ObserverTerms {
    let n = model.state_dim();
    let d = model.derivatives(x);
    let (mut f, mut g, mut p) = ([0.0; MAX_STATE], [0.0; MAX_STATE], [0.0; MAX_STATE]);
    model.drift(x, &mut f[..n]);
    model.input_field(x, &mut g[..n]);
    model.disturbance_field(x, &mut p[..n]);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    ObserverTerms {
        lf: p0 * dot(&d.grad[..n], &f[..n]),
        lg1: p0 * dot(&d.grad[..n], &g[..n]),
        lg2: p0 * dot(&d.grad[..n], &p[..n]),
    }
}

impl ObserverTerms {
    /// The terms from derivatives already at hand, for relative degree `rho`: the same dot
    /// products, which the AD pass has already made (`L_f^ρ h`, G1 and G2 are them).
    #[inline]
    pub fn of(d: &Derivatives, rho: usize, p0: f64) -> Self {
        Self {
            lf: p0 * d.lie[rho],
            lg1: p0 * d.g1,
            lg2: p0 * d.g2,
        }
    }
}

/// Why a model's parameters were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter is not finite or outside its physical range.
    #[error("model parameter `{name}` = {} is invalid: {allowed}", crate::echo::Num(*.value))]
    Parameter {
        /// The parameter's name, with its unit.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

/// Checks `values` against a family's table.
pub fn check_values(params: &[ParamDef], values: &[f64]) -> Result<(), ModelError> {
    assert_eq!(params.len(), values.len(), "one value per parameter");
    for (p, &v) in params.iter().zip(values) {
        if !(v.is_finite() && (p.check)(v)) {
            return Err(ModelError::Parameter {
                name: p.key,
                value: v,
                allowed: p.allowed,
            });
        }
    }
    Ok(())
}

/// Checks one parameter: `value` finite and `ok`, else an error naming it and what is allowed.
pub fn check_param(
    name: &'static str,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), ModelError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ModelError::Parameter {
            name,
            value,
            allowed,
        })
    }
}

/// `x > 0` (a [`ParamDef::check`]).
pub fn positive(x: f64) -> bool {
    x > 0.0
}
/// `x >= 0` (a [`ParamDef::check`]).
pub fn non_negative(x: f64) -> bool {
    x >= 0.0
}
/// `x != 0` (a [`ParamDef::check`]).
pub fn non_zero(x: f64) -> bool {
    x != 0.0
}

pub mod common_params {
    //! Parameter definitions shared by the slider families.
    use super::{ParamDef, non_negative, non_zero, positive};
    /// The mass `mass_kg`.
    pub const MASS: ParamDef = ParamDef {
        key: "mass_kg",
        what: "mass",
        check: positive,
        allowed: "finite and > 0 kg",
        scales: true,
    };
    /// The viscous damping `damping_ns_m`.
    pub const DAMPING: ParamDef = ParamDef {
        key: "damping_ns_m",
        what: "viscous damping",
        check: non_negative,
        allowed: "finite and >= 0 N*s/m",
        scales: true,
    };
    /// The linear spring `f1_n_m`.
    pub const F1: ParamDef = ParamDef {
        key: "f1_n_m",
        what: "linear spring stiffness",
        check: non_negative,
        allowed: "finite and >= 0 N/m",
        scales: true,
    };
    /// The cubic spring `f3_n_m3`.
    pub const F3: ParamDef = ParamDef {
        key: "f3_n_m3",
        what: "cubic spring stiffness",
        check: non_negative,
        allowed: "finite and >= 0 N/m^3",
        scales: true,
    };
    /// The actuator constant `kt_n_per_u`.
    pub const KT: ParamDef = ParamDef {
        key: "kt_n_per_u",
        what: "actuator constant",
        check: non_zero,
        allowed: "finite and non-zero (G1 must not vanish)",
        scales: false,
    };
}
