//! # ngpc-testbed
//!
//! A testbed for the nonlinear PID predictive controller family of Chen, Ballance and Gawthrop
//! (*Nonlinear PID Predictive Controller*): nonlinear generalised predictive control (NGPC), a
//! nonlinear disturbance observer that turns into integral action, and the nonlinear PI/PID
//! predictive controllers, driving a Duffing slider.
//!
//! The loop:
//!
//! ```text
//!  plant description + scenario ─▶ plant ─▶ measurement ─▶ controller ─▶ u ─▶ actuator ─▶ plant
//!                                    │       (x, ẋ)        (nominal model     (effort clamp)
//!                                    │                      only)
//!                                    └─▶ truths (friction, normal force, lumped b) ─▶ recordings
//! ```
//!
//! - [`model`]: the control-affine abstraction and the nominal Duffing model (eq. 42).
//! - [`control`]: exact gains and the controllers, behind [`control::Controller`].
//! - [`plant`]: the [`plant::Plant`] trait and the RK4 model plant.
//! - [`sim`]: the fixed-step loop, sampled or continuous; [`metrics`]: what a run scored.
//!
//! ```
//! use ngpc_testbed::control::{Controller, DisturbanceMode, Gains, Ngpc};
//! use ngpc_testbed::model::{DuffingModel, DuffingParams};
//! use ngpc_testbed::plant::{ModelPlant, ModelPlantConfig};
//! use ngpc_testbed::reference::Reference;
//! use ngpc_testbed::sim::{run_sampled, LoopConfig, LoopMode};
//!
//! // The paper's example: rho = 2, r = 3, T = 1 s gives k0 = 280/3, k1 = 16 (ERRATA E1, E2).
//! let gains = Gains::new(2, 3, 1.0)?;
//! assert_eq!(gains.k, vec![280.0 / 3.0, 16.0]);
//!
//! let model = DuffingModel::new(DuffingParams::PAPER)?;
//! let ngpc = Ngpc::new(model, gains, DisturbanceMode::Known { b_n: 0.0 })?;
//! let mut plant = ModelPlant::new(ModelPlantConfig::new(DuffingParams::PAPER, 1e-3));
//! let cfg = LoopConfig { period_steps: 1, duration_s: 3.0, mode: LoopMode::Sampled, keep_trace: true };
//! let trace = run_sampled(&mut plant, Box::new(ngpc), &Reference::step(0.01), &cfg)?;
//! assert!((trace.final_measurement.position_m - 0.01).abs() < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod control;
pub mod metrics;
pub mod model;
pub mod plant;
pub mod reference;
pub mod runs;
pub mod scenario;
pub mod sim;
pub mod telemetry;
