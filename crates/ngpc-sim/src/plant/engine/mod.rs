//! The engine plant: the URDF slider in rapier (`rapier3d-f64`, without `block-solver`), with
//! the true model's spring and damping and the actuator added as forces each step, and real
//! contact friction from the carriage resting on the rail.
//!
//! # How the slide is built
//!
//! The stock prismatic joint locks the axis normal to the contact, so the joint carries the
//! weight and the contact's normal force, hence its friction, is zero (docs/engine-notes.md). The slide
//! is built so that the contact normal stays free: gravity presses the carriage on the rail,
//! the contact carries `m·g`, and Coulomb friction is `μ·m·g` with `μ = b0/(m·g)` on both the
//! rail and the carriage; the rail's `Max` combine rule makes the effective coefficient exactly
//! `μ` whatever the rail's own material would say. Two constructions, chosen with
//! `[plant] construction` ([`Construction`]):
//!
//! - **body-locked** (the default): no joint. The carriage's rotations are locked on the body
//!   (gyroscopic forces and CCD off) and there are no stabilisation passes; the travel limits
//!   are end stops, frictionless walls across the axis that the carriage's faces touch at
//!   `lower` and `upper`; the lateral axis is free — nothing pushes across it, and a carriage
//!   more than 1 mm off its axis is a fault. The lateral translation is never locked on the
//!   body (rapier's two-direction friction solve would lose its diagonal and give exactly 0
//!   friction).
//! - **joint-locked** (the first construction, kept for comparison): a generic joint locks the
//!   lateral axis and every rotation, leaving the slide (with the URDF limits) and the contact
//!   normal free; three stabilisation passes hold a stuck carriage.
//!
//! A slider whose joint carries the weight (no rail contact, `[plant] support = "joint"`) has
//! a joint in either construction, locking everything but the slide; its Coulomb friction is a
//! velocity motor with target 0 whose force is bounded by the friction level.
//!
//! Files: `config` (what a slider is built from), `build` (the world and the slider's
//! construction), `contact` (rest check, contact forces), `slider` (one slider's step),
//! `batch` (many sliders in one world).

mod batch;
mod build;
mod config;
mod contact;
mod slider;

pub use batch::{BATCH_LANE_M, BatchSlider, EngineBatch};
pub use build::{JOINT_FRICTION_GAIN, SETTLE_S};
pub use config::{
    Construction, DEFAULT_SOLVER_ITERATIONS, EngineConfig, GRAVITY_M_S2, SolverSettings,
};
pub use contact::REST_TOLERANCE_M;
pub use slider::{CONSISTENCY_TOLERANCE_M, LIMIT_TOLERANCE_M};

use rapier3d_f64::prelude::*;

use crate::plant::interface::{Plant, PlantKind, StateVector, Truth};
use build::{settle, world_for};
use ngpc_core::model::SliderOutput;
use slider::Slider;

/// The rapier slider: a world with one slider in it.
pub struct EnginePlant {
    world: PhysicsWorld,
    s: Slider,
}

impl std::fmt::Debug for EnginePlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnginePlant")
            .field("joint", &self.s.cfg.spec.joint_name)
            .field("steps", &self.s.steps)
            .finish_non_exhaustive()
    }
}

impl EnginePlant {
    /// Builds the scene (see [`EnginePlant::try_new`]).
    ///
    /// # Panics
    /// When the carriage does not rest on the rail; a scenario checks that first.
    pub fn new(cfg: EngineConfig) -> Self {
        Self::try_new(cfg).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Builds the scene: the rail (every collision of the base) as a fixed body, the carriage
    /// (every collision of its links) as a dynamic body at the joint origin plus the initial
    /// position along the axis, and the end stops or the joint of its [`Construction`];
    /// settles the carriage for [`SETTLE_S`] and checks that it rests on the rail: the initial
    /// gap or penetration within [`REST_TOLERANCE_M`] and, after the settle, the contact
    /// carrying the weight within 1 %. A slider whose joint carries the weight has no contact;
    /// its joint friction is a velocity motor with target 0 whose force is bounded by the
    /// friction level.
    pub fn try_new(cfg: EngineConfig) -> Result<Self, String> {
        let mut world = world_for(&cfg);
        let mut s = Slider::build(&mut world, cfg, Vector::ZERO)?;
        settle(&mut world, std::slice::from_ref(&s));
        s.after_settle(&mut world)?;
        Ok(Self { world, s })
    }

    /// The configuration.
    pub fn config(&self) -> &EngineConfig {
        &self.s.cfg
    }

    /// The largest disagreement so far, over the steps taken, between the position's change
    /// over a step and what the velocity the engine reported after it explains,
    /// `|x1 − x0 − h·v1|`, in m (beyond [`CONSISTENCY_TOLERANCE_M`] the run is `diverged`).
    pub fn max_velocity_mismatch_m(&self) -> f64 {
        self.s.max_mismatch_m()
    }
}

impl Plant for EnginePlant {
    fn has_load(&self) -> bool {
        self.s.has_load()
    }
    fn kind(&self) -> PlantKind {
        PlantKind::Engine
    }
    fn step_s(&self) -> f64 {
        self.s.cfg.step_s
    }
    fn time_s(&self) -> f64 {
        self.s.time_s()
    }
    fn measure(&self) -> StateVector {
        self.s.measure(&self.world)
    }
    fn command(&mut self, u: f64) -> f64 {
        self.s.command(u)
    }
    fn step(&mut self) {
        self.s.pre_step(&mut self.world);
        self.world.step();
        self.s.post_step(&self.world);
    }
    fn fault(&self) -> Option<String> {
        self.s.fault(&self.world)
    }
    fn output(&self) -> SliderOutput {
        self.s.output()
    }
    fn force_state(&self) -> Option<usize> {
        self.s.force_state()
    }
    fn truth(&self) -> Truth {
        self.s.truth()
    }
}
