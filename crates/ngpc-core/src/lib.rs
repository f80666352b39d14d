//! # ngpc-core
//!
//! The controller side of the ngpc-testbed, as a `no_std` crate: the model families the
//! controllers know (control-affine models with their Lie derivatives and their slider
//! reading), the control laws of Chen, Ballance and Gawthrop's *Nonlinear PID Predictive
//! Controller* — NGPC (eqs. 3/9), NGPC with the nonlinear disturbance observer (eqs. 20, 21,
//! 23), NGPC with integral action (eq. 32), the nonlinear PI/PID predictive controllers (eqs.
//! 40, 41) and a baseline linear PID — anti-windup, and references with analytic derivatives.
//!
//! A control update allocates nothing: states are fixed-size arrays (at most
//! [`model::MAX_STATE`] entries), the gains a fixed-size [`control::LawGains`]. Without the
//! default `std` feature the crate needs neither std nor an allocator (floats through `libm`);
//! `alloc` adds `Box<dyn Controller>` and boxed models. The exact gain design (big rationals)
//! lives in the testbed (`ngpc-sim`'s `control::gains`); a deployed controller is given its
//! gains as numbers.
//!
//! Where the code departs from the paper's print it cites the item of the project's errata,
//! `docs/errata.md` in the repository (`ERRATA E1` … `E9`: what the print says, what is right,
//! the test that holds it).
//!
//! ```
//! use ngpc_core::control::{Controller, ControlInput, DisturbanceMode, LawGains, Ngpc, RefSample};
//! use ngpc_core::model::{DuffingModel, DuffingParams};
//!
//! // The paper's example: rho = 2, r = 3, T = 1 s gives k0 = 280/3, k1 = 16 (ERRATA E1, E2).
//! let gains = LawGains::new(2, &[280.0 / 3.0, 16.0]);
//! let model = DuffingModel::new(DuffingParams::PAPER)?;
//! let ngpc = Ngpc::new(model, gains, DisturbanceMode::Known { b_n: 0.0 })?;
//! let reference = RefSample::constant(0.01);
//! let input = ControlInput { time_s: 0.0, period_s: 1e-3, state: &[0.0, 0.0], reference: &reference };
//! // At rest, 10 mm short of the reference: u = k0·e/G1 = 280/3 · 0.01.
//! assert!((ngpc.law(&input, 0.0).u - 280.0 / 3.0 * 0.01).abs() < 1e-12);
//! # Ok::<(), ngpc_core::control::ControlError>(())
//! ```
//!
//! ## Layers
//!
//! The top-level modules, lowest first; a module uses only modules of lower layers (through
//! `crate::` paths), never one beside or above it. The testbed's `tests/it/layout.rs` reads
//! the graph from the source and holds this table to it, both ways.
//!
//! | layer | module | uses |
//! |---|---|---|
//! | 0 | `math` | — |
//! | 0 | `dims` | — |
//! | 1 | `echo` | `math` |
//! | 1 | `ad` | `dims`, `math` |
//! | 1 | `reference` | `dims`, `math` |
//! | 2 | `model` | `ad`, `dims`, `echo` |
//! | 2 | `rigid` | `ad`, `math` |
//! | 3 | `arm` | `ad`, `math`, `reference`, `rigid` |
//! | 3 | `control` | `ad`, `dims`, `echo`, `model`, `reference` |
//!
//! - `math` (private): the float functions, std's or `libm`'s; [`dims`]: the two size
//!   limits every buffer is sized by.
//! - [`echo`]: numbers echoed back in messages and tables; [`ad`]: the one automatic
//!   differentiation (Taylor mode with gradients, on `f64` or dual numbers);
//!   [`reference`](mod@reference): references with analytic derivatives and their samples.
//! - [`model`]: the control-affine abstraction, the families, the formula models
//!   (`model::formula`, with `alloc`) and the registry.
//! - [`rigid`]: a serial chain's rigid-body dynamics (M by the composite-rigid-body
//!   algorithm, C q̇ + g by Newton–Euler).
//! - [`arm`]: the paper's controllers on a serial chain, MIMO (NGPC, ref. [30]'s observer,
//!   integral action, the matrix PID predictive form, a PID per joint).
//! - [`control`]: the laws, their gains, anti-windup and their exact linearisation's types.
//!
//! ## Its wall
//!
//! Its manifest names no engine, recorder, URDF, CLI or plotting crate, and none of the
//! testbed's crates: a controller that reached for the plant would not compile:
//!
//! ```compile_fail,E0433
//! let _ = ngpc_sim::plant::PlantKind::Engine;
//! ```

#![no_std]
#![warn(missing_docs)]
// A refusal carries the offending gains and poles by value: without an allocator they cannot
// be boxed, and errors are returned only when a controller is built, never in an update.
#![allow(clippy::result_large_err)]

#[cfg(feature = "alloc")]
extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub mod ad;
pub mod arm;
pub mod control;
pub mod dims;
pub mod echo;
mod math;
pub mod model;
pub mod reference;
pub mod rigid;

/// Models written as formulas, under the path they had before they moved into [`model`].
#[cfg(feature = "alloc")]
pub use model::formula;
