//! The controller family: the laws live in the `no_std` core crate ([`ngpc_core::control`],
//! re-exported here); this module adds the exact gain design ([`Gains`], big rationals) and
//! the scenario's per-kind [`ControllerSpec`] with [`build_controller`].
//!
//! Nothing here knows a physics engine: a controller sees the plant only through the measured
//! state it is handed, and knows only the nominal model it was built with.

pub mod equilibrium;
pub mod gains;
mod spec;
pub mod zero_dynamics;

pub use gains::{GainError, Gains};
pub use ngpc_core::control::{
    AntiWindup, ControlError, ControlInput, ControlOutput, Controller, ControllerKind,
    DisturbanceMode, DuffingPidPredictive, LawGains, LinearPid, Ngpc, PiPredictive, PidGains,
    PidPredictive, Poles, RefSample, Start, StateProbe, WithAntiWindup,
};
pub use spec::{
    BuildError, ControllerSpec, Estimate, KindKeys, Law, Tuning, build_controller, build_for,
};

/// A controller picked at run time, with its state, run sampled (see
/// [`ngpc_core::control::Running`]).
pub type Running = ngpc_core::control::Running<Box<dyn Controller>>;
