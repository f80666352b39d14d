//! The exact linearisation of a control law: what a law and its state update are differentiated
//! at ([`TangentInput`], a dual state, ξ and u) and what they give ([`Tangent`]). The model's
//! side of it, [`Quantities`](crate::ad::Quantities) in [`Dual`] numbers, comes from the one
//! differentiation pass ([`crate::ad::derivatives_of`]).

use super::ControlOutput;
use crate::ad::{Dual, Scalar};
use crate::reference::RefSample;

/// What a controller's law and state are differentiated at: the measured state, ξ and the
/// applied u as dual numbers (their derivative parts the direction), the reference constant.
#[derive(Clone, Copy, Debug)]
pub struct TangentInput<'a> {
    /// Time in s.
    pub time_s: f64,
    /// The control period in s.
    pub period_s: f64,
    /// The measured state.
    pub state: &'a [Dual],
    /// The reference with its derivatives.
    pub reference: &'a RefSample,
    /// The controller's state ξ.
    pub xi: Dual,
    /// The u the actuator applied (what the state's update reads).
    pub u_applied: Dual,
}

/// A controller's law and state update along the direction of a [`TangentInput`]: each
/// value's derivative part is that directional derivative.
#[derive(Clone, Copy, Debug)]
pub struct Tangent {
    /// The law's output (u and its terms).
    pub out: ControlOutput<Dual>,
    /// `dξ/dt` (the continuous loop's).
    pub rate: Dual,
    /// ξ one control period later (the sampled loop's update).
    pub next: Dual,
}

impl Tangent {
    /// The tangent of a form whose state is an integral advanced by explicit Euler (the
    /// trait's default `advance`): `ξ⁺ = ξ + T·ξ̇`.
    #[inline]
    pub fn euler(out: ControlOutput<Dual>, rate: Dual, input: &TangentInput<'_>) -> Self {
        Self {
            out,
            rate,
            next: input.xi + rate.mul_cst(input.period_s),
        }
    }
}
