//! # ngpc-testbed
//!
//! A testbed for the nonlinear PID predictive controller family of Chen, Ballance and Gawthrop
//! (*Nonlinear PID Predictive Controller*): nonlinear generalised predictive control (NGPC), a
//! nonlinear disturbance observer that turns into integral action, and the nonlinear PI/PID
//! predictive controllers, driving sliders of several model families.
//!
//! The loop:
//!
//! ```text
//!  plant description + scenario ─▶ plant ─▶ measurement ─▶ controller ─▶ u ─▶ actuator ─▶ plant
//!                                    │    (state in the   (nominal model     (effort clamp)
//!                                    │    model's layout)  only)
//!                                    └─▶ truths (friction, normal force, lumped b) ─▶ recordings
//! ```
//!
//! The layers, each a folder, dependencies pointing down only (a test checks there is no import
//! cycle):
//!
//! | layer | what it is |
//! |---|---|
//! | [`model`], [`reference`] | the `no_std` core crate's ([`ngpc_core`]): the control-affine abstraction, the model families (Duffing slider, lagged Duffing slider, damper), their registry; references with analytic derivatives |
//! | [`control`] | the core crate's laws behind [`control::Controller`], with the exact gain design and the scenario's per-kind [`control::ControllerSpec`] |
//! | [`plant`] | the [`plant::Plant`] trait, the actuator, load profiles, the RK4 model plant, the rapier engine plant and URDF loading |
//! | [`sim`] | the fixed-step loop (sampled or continuous), the sensor, the one table of logged signals and the trace, metrics accumulated online |
//! | [`input`] | every input file read within its limit (UTF-8, a BOM skipped), and numbers echoed back in messages |
//! | [`scenario`] | scenario files → a validated [`scenario::Scenario`] |
//! | [`output`] | what a run leaves behind: CSV, summary, Rerun recording, pictures |
//! | [`run`] | a run per (plant, controller), and the job of `run` and `compare` |
//! | [`study`] | sweeps, regression baselines, tuning tables |
//!
//! ```
//! use ngpc_testbed::control::{Controller, DisturbanceMode, Gains, Ngpc};
//! use ngpc_testbed::model::{DuffingModel, DuffingParams};
//! use ngpc_testbed::plant::{ModelPlant, ModelPlantConfig};
//! use ngpc_testbed::reference::Reference;
//! use ngpc_testbed::sim::{LoopOptions, run_loop};
//!
//! // The paper's example: rho = 2, r = 3, T = 1 s gives k0 = 280/3, k1 = 16 (ERRATA E1, E2).
//! let gains = Gains::new(2, 3, 1.0)?;
//! assert_eq!(gains.k, vec![280.0 / 3.0, 16.0]);
//!
//! let model = DuffingModel::new(DuffingParams::PAPER)?;
//! let ngpc = Ngpc::new(model, gains, DisturbanceMode::Known { b_n: 0.0 })?;
//! let mut plant = ModelPlant::new(ModelPlantConfig::new(DuffingParams::PAPER, 1e-3));
//! let trace = run_loop(&mut plant, Box::new(ngpc), &Reference::step(0.01), LoopOptions::new(1, 3.0))?;
//! assert!((trace.final_output - 0.01).abs() < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod control;
pub mod input;
pub use ngpc_core::model;
pub mod numbers;
pub mod output;
pub mod plant;
pub use ngpc_core::reference;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod study;
