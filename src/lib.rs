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
//! The layers are crates (ARCHITECTURE.md has the table): each depends only on those below
//! it, so an arrow pointing up does not compile. This crate re-exports them under one name:
//!
//! | module | crate | what it is |
//! |---|---|---|
//! | [`model`], [`reference`] | `ngpc-core` (`no_std`) | the control-affine abstraction, the model families and their registry, formula models; references with analytic derivatives; the laws |
//! | [`control`], [`plant`], [`input`], [`sim`] | `ngpc-sim` | the exact gain design and the per-kind [`control::ControllerSpec`]; the [`plant::Plant`] trait, the RK4 model plant, the rapier engine plant and URDF import; every input file read within its limit; the fixed-step loop, the sensor, the one table of logged signals |
//! | [`scenario`] | `ngpc-scenario` | scenario files → a validated [`scenario::Scenario`], `--set` and its splice into the user's text |
//! | [`output`] | `ngpc-output` | what a run leaves behind: CSV, summary, Rerun recording, pictures, committed atomically |
//! | [`run`], [`study`] | `ngpc-study` | a run per (plant, controller) and a job of runs; sweeps, regression baselines, tuning, analysis, benchmarks |
//! | [`app`] | `ngpc-app` | what the CLI and the Python bindings both call: each command's rules and the exit codes |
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

pub use ngpc_app as app;
pub use ngpc_core::{model, reference};
pub use ngpc_output as output;
pub use ngpc_scenario as scenario;
pub use ngpc_sim as sim;
pub use ngpc_sim::{control, input, numbers, plant, progress};
pub use ngpc_study as study;
pub use ngpc_study::run;
