//! Many independent sliders in one rapier world, stepped once for all.

use rapier3d_f64::prelude::*;

use super::build::{settle, world_for};
use super::config::EngineConfig;
use super::slider::Slider;
use crate::plant::interface::{Plant, PlantKind, StateVector, Truth};
use ngpc_core::model::SliderOutput;

/// Lateral spacing of the sliders of a batch along the world's y axis, in m: a power of two, so
/// that a slider's coordinates relative to its own rail stay what they are at the origin, and
/// wide enough that no carriage meets another slider's rail.
pub const BATCH_LANE_M: f64 = 16.0;

/// Many independent sliders — each its own configuration: plant, friction, start — in one
/// rapier world, stepped once for all. Each slider's motion is bit for bit the motion of the
/// same slider alone (`tests/it/engine_batch.rs`), and one world step costs much less than one
/// per slider (the solver's fixed per-step cost is shared and its four-wide lanes fill).
pub struct EngineBatch {
    world: PhysicsWorld,
    sliders: Vec<Slider>,
    /// The sliders taken out of the simulation ([`EngineBatch::retire`]).
    retired: Vec<bool>,
}

impl EngineBatch {
    /// Builds the batch; every configuration must share the physics step and the solver
    /// settings (they are the world's).
    pub fn try_new(cfgs: Vec<EngineConfig>) -> Result<Self, String> {
        let Some(first) = cfgs.first() else {
            return Err("a batch needs at least one slider".into());
        };
        let key = |c: &EngineConfig| {
            (
                c.step_s,
                c.solver_iterations,
                c.solver,
                c.construction,
                c.spec.support,
            )
        };
        if let Some((i, _)) = cfgs.iter().enumerate().find(|(_, c)| key(c) != key(first)) {
            return Err(format!(
                "slider {i} of the batch has another physics step or solver setting than slider 0; \
                 a batch shares one world"
            ));
        }
        let mut world = world_for(first);
        let mut sliders = Vec::with_capacity(cfgs.len());
        for (i, c) in cfgs.into_iter().enumerate() {
            let offset = Vector::new(0.0, BATCH_LANE_M * i as f64, 0.0);
            sliders.push(Slider::build(&mut world, c, offset)?);
        }
        settle(&mut world, &sliders);
        for s in &mut sliders {
            s.after_settle(&mut world)?;
        }
        let retired = vec![false; sliders.len()];
        Ok(Self {
            world,
            sliders,
            retired,
        })
    }

    /// How many sliders.
    pub fn len(&self) -> usize {
        self.sliders.len()
    }

    /// Whether it has none.
    pub fn is_empty(&self) -> bool {
        self.sliders.is_empty()
    }

    /// One physics step of every slider not retired.
    pub fn step(&mut self) {
        for (s, _) in self
            .sliders
            .iter_mut()
            .zip(&self.retired)
            .filter(|(_, r)| !**r)
        {
            s.pre_step(&mut self.world);
        }
        self.world.step();
        for (s, _) in self
            .sliders
            .iter_mut()
            .zip(&self.retired)
            .filter(|(_, r)| !**r)
        {
            s.post_step(&self.world);
        }
    }

    /// Takes slider `i` out of the simulation for good: its carriage becomes a fixed body
    /// where it is (the solver no longer works on it; the others' motion is unchanged, bit for
    /// bit), and it is no longer stepped. A batch of runs of different durations retires each
    /// slider at its run's end, so the short runs cost nothing while the long ones go on.
    pub fn retire(&mut self, i: usize) {
        if !self.retired[i] {
            self.retired[i] = true;
            self.world.bodies[self.sliders[i].slider].set_body_type(RigidBodyType::Fixed, false);
        }
    }

    /// Slider `i` as a plant (measure, command, truths; it steps with the batch).
    pub fn slider(&mut self, i: usize) -> BatchSlider<'_> {
        BatchSlider {
            world: &self.world,
            s: &mut self.sliders[i],
        }
    }
}

/// One slider of an [`EngineBatch`], seen as a plant. It steps only with the batch
/// ([`EngineBatch::step`]): its own [`Plant::step`] panics.
pub struct BatchSlider<'a> {
    world: &'a PhysicsWorld,
    s: &'a mut Slider,
}

impl Plant for BatchSlider<'_> {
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
        self.s.measure(self.world)
    }
    fn command(&mut self, u: f64) -> f64 {
        self.s.command(u)
    }
    fn step(&mut self) {
        panic!("the sliders of a batch step together: EngineBatch::step")
    }
    fn fault(&self) -> Option<String> {
        self.s.fault(self.world)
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
