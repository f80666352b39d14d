//! The engine plant: the URDF slider in rapier (`rapier3d-f64`, without `block-solver`), with
//! the cubic spring, the joint's viscous damping and the actuator added as forces each step,
//! and real contact friction from the slider resting on the rail.
//!
//! # How the prismatic joint is realised
//!
//! The stock prismatic joint locks the axis normal to the contact, so the joint carries the
//! weight and the contact's normal force, hence its friction, is zero (ENGINE-NOTES). Here a
//! generic joint locks only the lateral axis and all rotations, leaving both the slide axis
//! (with the URDF limits) and the contact normal free: gravity presses the carriage on the
//! rail, the contact carries `m·g`, and Coulomb friction is `μ·m·g` with `μ = b0/(m·g)`.
//! Both colliders get that `μ` with the `Max` combine rule, so the effective coefficient is
//! exactly `μ` whatever the rail's own material would say.

use rapier3d_f64::glamx::{DMat3, DQuat};
use rapier3d_f64::prelude::*;

use super::urdf::{Geometry, PoseSpec, ShapeSpec, SliderSpec, Support};
use super::{Actuator, Measurement, Plant, PlantKind, Truth};
use crate::model::{
    ControlAffineModel, DuffingModel, DuffingParams, MAX_STATE, ModelSpec, SliderDynamics,
};

/// Standard gravity in m/s².
pub const GRAVITY_M_S2: f64 = 9.81;

/// How far the engine may let the carriage past a joint limit before the run fails, in m
/// (a held limit overshoots by the step's motion; far beyond it the solution has exploded).
pub const LIMIT_TOLERANCE_M: f64 = 0.01;

/// Half the thickness of an end stop along the axis, m.
const END_STOP_HALF_M: f64 = 0.05;

/// How far the body-locked carriage may leave its axis (laterally or vertically off its rest)
/// before it is a fault, m.
const OFF_AXIS_TOLERANCE_M: f64 = 1e-3;

/// How far the carriage may start above the rail, or inside it, in m.
pub const REST_TOLERANCE_M: f64 = 1e-3;

/// The joint-friction motor's gain (force-based: N per m/s of slide velocity, bounded by the
/// friction level). High enough that a push below the level holds the carriage still.
pub const JOINT_FRICTION_GAIN: f64 = 1e6;

/// The signed gap between the carriage and the rail at the start (negative: penetration).
fn check_rest(
    world: &PhysicsWorld,
    rail: &[ColliderHandle],
    carriage: &[ColliderHandle],
    spec: &SliderSpec,
) -> Result<(), String> {
    use rapier3d_f64::parry::query;
    let mut gap = f64::INFINITY;
    let mut pair = (String::new(), String::new());
    for (ri, r) in rail.iter().enumerate() {
        for (ci, c) in carriage.iter().enumerate() {
            let (cr, cc) = (&world.colliders[*r], &world.colliders[*c]);
            let d = match query::contact(cr.position(), cr.shape(), cc.position(), cc.shape(), 0.0)
            {
                Ok(Some(k)) if k.dist < 0.0 => k.dist,
                _ => query::distance(cr.position(), cr.shape(), cc.position(), cc.shape())
                    .map(|d| d.distance)
                    .unwrap_or(f64::INFINITY),
            };
            if d < gap {
                gap = d;
                pair = (
                    spec.base_shapes[ri].link.clone(),
                    spec.carriage_shapes[ci].link.clone(),
                );
            }
        }
    }
    if gap > REST_TOLERANCE_M {
        return Err(format!(
            "the carriage `{}` is {gap:.4} m above the rail `{}`: it would fall (it must rest \
             on the rail within {REST_TOLERANCE_M} m; set [plant] support = \"joint\" if the \
             joint carries it)",
            pair.1, pair.0
        ));
    }
    if gap < -REST_TOLERANCE_M {
        return Err(format!(
            "the carriage collision `{}` starts {:.1} mm inside the rail `{}` (it must rest on \
             it within {} mm)",
            pair.1,
            -gap * 1e3,
            pair.0,
            REST_TOLERANCE_M * 1e3
        ));
    }
    Ok(())
}

/// How long the carriage settles on the rail before t = 0, in s.
pub const SETTLE_S: f64 = 0.2;

/// Default number of solver iterations (rapier's substeps). One: the spring, damping and
/// actuator forces are computed once per step from the measured state and held over the
/// substeps, and holding them over several substeps pumps energy into the oscillation (the
/// README's table); with one the step is symplectic Euler.
pub const DEFAULT_SOLVER_ITERATIONS: usize = 1;

/// Configuration of an [`EnginePlant`].
#[derive(Clone, Debug, PartialEq)]
pub struct EngineConfig {
    /// The validated URDF slider (its mass is the carriage's; keep it equal to the model's).
    pub spec: SliderSpec,
    /// The plant's true model: the engine integrates its mechanics (inertia, contact, limits);
    /// the testbed adds its spring, damping and actuator (with the actuator's own states, e.g. a
    /// lag) as forces each step.
    pub model: ModelSpec,
    /// Coulomb friction level b0 in N (sets μ = b0/(m·g)); 0 for a frictionless contact.
    pub coulomb_n: f64,
    /// The nominal model against which the true lumped disturbance is reported.
    pub nominal: ModelSpec,
    /// Physics step in s.
    pub step_s: f64,
    /// Solver iterations per step (rapier's substeps).
    pub solver_iterations: usize,
    /// Further solver settings.
    pub solver: SolverSettings,
    /// Initial joint position in m.
    pub initial_position_m: f64,
    /// Initial joint velocity in m/s.
    pub initial_velocity_m_s: f64,
    /// How the slide is built in rapier.
    pub construction: Construction,
    /// An external load profile along the axis, sampled at each step's start (none by default).
    pub load: crate::plant::LoadProfile,
}

/// How the slider is built in rapier (both give the same contact physics within the accuracy
/// bars of `tests/engine_open_loop.rs`; the README's engine table compares them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Construction {
    /// The carriage's rotations locked on the body, gyroscopic forces and CCD off, no
    /// stabilisation passes, and no joint: the travel limits are end stops (frictionless walls
    /// across the axis at the rail's ends), the lateral axis is free (nothing pushes across it;
    /// a carriage more than 1 mm off its axis is a fault).
    #[default]
    BodyLocked,
    /// The first construction: a generic joint locks the lateral axis and every rotation, three
    /// stabilisation passes hold a stuck carriage. Kept for one release for comparison.
    JointLocked,
}

impl EngineConfig {
    /// A Duffing slider from a slider description: mass and damping from the URDF, the
    /// spring, friction and kt from its `<ngpc_testbed>` element (f1 = f3 = b0 = 0 and kt = 1
    /// where it is silent), reported against the paper's nominal model.
    pub fn from_spec(spec: SliderSpec, step_s: f64) -> Self {
        let ext = spec.extension;
        let params = DuffingParams {
            mass_kg: spec.mass_kg,
            damping_ns_m: spec.damping_ns_m,
            f1_n_m: ext.f1_n_m.unwrap_or(0.0),
            f3_n_m3: ext.f3_n_m3.unwrap_or(0.0),
            kt_n_per_u: ext.kt_n_per_u.unwrap_or(1.0),
        };
        Self {
            model: ModelSpec::Duffing(DuffingModel::new(params).expect("a validated URDF")),
            coulomb_n: ext.coulomb_n.unwrap_or(0.0),
            nominal: ModelSpec::default(),
            step_s,
            solver_iterations: DEFAULT_SOLVER_ITERATIONS,
            solver: SolverSettings::default(),
            initial_position_m: 0.0,
            initial_velocity_m_s: 0.0,
            construction: Construction::default(),
            load: Default::default(),
            spec,
        }
    }

    /// The same plant with its Duffing parameters changed by `change` (a Duffing slider only).
    pub fn with_duffing(mut self, change: impl FnOnce(&mut DuffingParams)) -> Self {
        let mut p = self
            .duffing_params()
            .expect("with_duffing needs a Duffing slider");
        change(&mut p);
        self.model = ModelSpec::Duffing(DuffingModel::new(p).expect("valid Duffing parameters"));
        self
    }

    /// The Duffing parameters this plant realises, if its model is a Duffing slider.
    pub fn duffing_params(&self) -> Option<DuffingParams> {
        match &self.model {
            ModelSpec::Duffing(m) => Some(*m.params()),
            _ => None,
        }
    }
}

/// Solver settings beyond the iteration count (rapier's defaults unless changed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    /// PGS iterations inside each solver iteration.
    pub pgs_iterations: usize,
    /// Stabilisation iterations inside each solver iteration.
    pub stabilization_iterations: usize,
    /// Natural frequency of contacts with the fixed rail, Hz.
    pub static_contact_hz: f64,
    /// Damping ratio of contacts with the fixed rail.
    pub static_contact_damping: f64,
    /// Warm-start the joint constraints.
    pub warmstart_joints: bool,
    /// Let rapier reuse a contact pair's points while the pair has moved little.
    pub contact_recycling: bool,
    /// How little: the relative drift below which a pair is reused, in m.
    pub contact_recycle_distance_m: f64,
    /// Let rapier merge manifolds of one normal into clusters.
    pub contact_clustering: bool,
    /// Use rapier's per-point Coulomb friction model instead of the simplified one.
    pub coulomb_friction_model: bool,
    /// Solve friction in the biased (position-correcting) pass too, not only in the relax pass.
    pub friction_in_bias_pass: bool,
}

impl Default for SolverSettings {
    /// The testbed's defaults, chosen by measurement (README, "Engine solver settings"); they
    /// depart from rapier's in these:
    /// - contact recycling off: a recycled sliding contact keeps its stale friction after the
    ///   carriage stops (in a coast-down it went on pushing at −b0 and drove the carriage
    ///   backwards, or let it drift with no friction at all);
    /// - 3 stabilisation iterations (rapier: 1) and 1 PGS iteration: a push below the
    ///   Coulomb level then holds the carriage to |v| ≤ 1e-8 m/s after a 10 ms onset
    ///   (0.4 µm of pre-sliding slip), where rapier's 1 gives 6e-5 m/s of steady creep;
    /// - a contact damping ratio of 1 (rapier: 10), which keeps the normal force at m·g
    ///   instead of ringing by ~10 %.
    fn default() -> Self {
        Self {
            pgs_iterations: 1,
            stabilization_iterations: 3,
            static_contact_hz: 60.0,
            static_contact_damping: 1.0,
            warmstart_joints: false,
            contact_recycling: false,
            contact_recycle_distance_m: 0.05,
            contact_clustering: true,
            coulomb_friction_model: false,
            friction_in_bias_pass: false,
        }
    }
}

/// The rapier slider: a world with one slider in it.
pub struct EnginePlant {
    world: PhysicsWorld,
    s: Slider,
}

/// One slider in a rapier world (its rail, carriage and joint), with the testbed's state of it.
struct Slider {
    cfg: EngineConfig,
    model: Box<dyn SliderDynamics>,
    nominal: Box<dyn SliderDynamics>,
    actuator: Actuator,
    /// State dimension of the model, and its actuator states `x[2..n]` (integrated by the
    /// testbed, not the engine).
    n: usize,
    actuator_state: [f64; MAX_STATE],
    slider: RigidBodyHandle,
    rail_colliders: Vec<ColliderHandle>,
    slider_colliders: Vec<ColliderHandle>,
    /// The rail's extent along the axis where the travel is unlimited (in joint coordinates).
    rail_span: Option<(f64, f64)>,
    /// The body-locked carriage's offset across its axis at rest (after the settle).
    rest_across: Option<Vector>,
    /// The joint origin in the world, and the slide axis and up direction in the world.
    origin: Vector,
    axis: Vector,
    up: Vector,
    u: f64,
    command_n: f64,
    steps: u64,
    truth: Truth,
    /// What the step in progress started from: the state, the force added, the actuator's.
    pending: Option<(Measurement, f64, f64, f64, f64)>,
}

fn to_vec(v: [f64; 3]) -> Vector {
    Vector::new(v[0], v[1], v[2])
}

fn rotation_of(p: &PoseSpec) -> Rotation {
    let m = p.rotation();
    let cols = DMat3::from_cols(
        to_vec([m[0][0], m[1][0], m[2][0]]),
        to_vec([m[0][1], m[1][1], m[2][1]]),
        to_vec([m[0][2], m[1][2], m[2][2]]),
    );
    DQuat::from_mat3(&cols).normalize()
}

fn pose_of(p: &PoseSpec) -> Pose {
    Pose::from_parts(to_vec(p.xyz), rotation_of(p))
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
    /// position along the axis, and the joint; settles the carriage for [`SETTLE_S`] and checks
    /// that it rests on the rail: the initial gap or penetration within [`REST_TOLERANCE_M`]
    /// and, after the settle, the contact carrying the weight within 1 %. A slider whose joint
    /// carries the weight has no contact; its joint friction is a velocity motor with target 0
    /// whose force is bounded by the friction level.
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

    /// The true model this plant realises.
    pub fn model(&self) -> &ModelSpec {
        &self.s.cfg.model
    }

    /// The carriage's world position (its link frame origin), for drawing.
    pub fn slider_translation(&self) -> [f64; 3] {
        self.s.slider_translation(&self.world)
    }
}

/// Lateral spacing of the sliders of a batch along the world's y axis, in m: a power of two, so
/// that a slider's coordinates relative to its own rail stay what they are at the origin, and
/// wide enough that no carriage meets another slider's rail.
pub const BATCH_LANE_M: f64 = 16.0;

/// Many independent sliders — each its own configuration: plant, friction, start — in one
/// rapier world, stepped once for all. Each slider's motion is bit for bit the motion of the
/// same slider alone (`tests/engine_batch.rs`), and one world step costs much less than one
/// per slider (the solver's fixed per-step cost is shared and its four-wide lanes fill).
pub struct EngineBatch {
    world: PhysicsWorld,
    sliders: Vec<Slider>,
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
        Ok(Self { world, sliders })
    }

    /// How many sliders.
    pub fn len(&self) -> usize {
        self.sliders.len()
    }

    /// Whether it has none.
    pub fn is_empty(&self) -> bool {
        self.sliders.is_empty()
    }

    /// One physics step of every slider.
    pub fn step(&mut self) {
        for s in &mut self.sliders {
            s.pre_step(&mut self.world);
        }
        self.world.step();
        for s in &mut self.sliders {
            s.post_step(&self.world);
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
    fn measure(&self) -> Measurement {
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
    fn output(&self) -> crate::model::SliderOutput {
        self.s.output()
    }
    fn force_state(&self) -> Option<usize> {
        self.s.force_state()
    }
    fn truth(&self) -> Truth {
        self.s.truth()
    }
}

/// A rapier world with the integration parameters of `cfg` (shared by every slider in it).
fn world_for(cfg: &EngineConfig) -> PhysicsWorld {
    let contact = cfg.spec.support == Support::Contact;
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -GRAVITY_M_S2);
    world.integration_parameters.dt = cfg.step_s;
    let ip = &mut world.integration_parameters;
    ip.num_solver_iterations = cfg.solver_iterations.max(1);
    ip.num_internal_pgs_iterations = cfg.solver.pgs_iterations.max(1);
    let body_locked = cfg.construction == Construction::BodyLocked && contact;
    ip.num_internal_stabilization_iterations = if body_locked {
        0
    } else {
        cfg.solver.stabilization_iterations
    };
    ip.static_contact_softness = SpringCoefficients::new(
        cfg.solver.static_contact_hz,
        cfg.solver.static_contact_damping,
    );
    ip.warmstart_joints = cfg.solver.warmstart_joints;
    ip.contact_recycling = cfg.solver.contact_recycling;
    ip.normalized_contact_recycle_distance = cfg.solver.contact_recycle_distance_m / ip.length_unit;
    ip.contact_clustering = cfg.solver.contact_clustering;
    ip.friction_in_bias_pass = cfg.solver.friction_in_bias_pass;
    if cfg.solver.coulomb_friction_model {
        ip.friction_model = FrictionModel::Coulomb;
    }

    world
}

/// Lets every contact take its carriage's weight before t = 0 (as a rig is set down before a
/// test): a carriage starts exactly on the rail's face, and the first steps of a fresh contact
/// would otherwise carry less than m·g, hence less friction, and let a push below the Coulomb
/// level creep. Each carriage is then put back at its initial position and velocity along its
/// axis ([`Slider::after_settle`]), keeping the settled height and the warm-started impulses.
fn settle(world: &mut PhysicsWorld, sliders: &[Slider]) {
    let step_s = sliders.first().map_or(1e-3, |s| s.cfg.step_s);
    let n = (SETTLE_S / step_s).ceil() as usize;
    for _ in 0..n {
        world.step();
    }
}

impl Slider {
    /// Adds the slider of `cfg` to `world`, shifted by `offset` (see [`EnginePlant::try_new`]).
    fn build(world: &mut PhysicsWorld, cfg: EngineConfig, offset: Vector) -> Result<Self, String> {
        let spec = &cfg.spec;
        let model = cfg.model.slider();
        assert_eq!(
            cfg.nominal.slider().state_dim(),
            model.state_dim(),
            "the nominal model ({}) must have the plant model's state layout",
            cfg.nominal.kind()
        );
        let actuator = Actuator {
            kt_n_per_u: model.kt_n_per_u(),
            effort_limit_n: spec.effort_n,
        };
        let n = model.state_dim();
        let contact = spec.support == Support::Contact;
        let body_locked = cfg.construction == Construction::BodyLocked && contact;
        // The carriage's mass is the true model's (the URDF's inertia scaled alike).
        let mass_kg = model.mass_kg();
        let inertia_scale = mass_kg / spec.mass_kg;
        let mu = if contact && cfg.coulomb_n > 0.0 {
            cfg.coulomb_n / (mass_kg * GRAVITY_M_S2)
        } else {
            0.0
        };
        let joint_pose = pose_of(&spec.joint_origin);
        // Joint frame rotation: local x = the URDF axis, local z = up (made orthogonal).
        let axis_j = to_vec(spec.axis);
        let up_j = joint_pose.rotation.inverse() * Vector::Z;
        let up_j = up_j - axis_j * up_j.dot(axis_j);
        // A vertical axis has no "up" across it: any perpendicular will do.
        let up_j = if up_j.length() > 1e-9 {
            up_j.normalize()
        } else {
            axis_j.any_orthonormal_vector()
        };
        let lateral_j = up_j.cross(axis_j);
        let frame_rot = DQuat::from_mat3(&DMat3::from_cols(axis_j, lateral_j, up_j)).normalize();

        let rail = world.insert_body(RigidBodyBuilder::fixed().translation(offset));
        let collider = |shape: &ShapeSpec| {
            let (builder, fix) = match shape.geometry {
                Geometry::Box(s) => (
                    ColliderBuilder::cuboid(s[0] / 2.0, s[1] / 2.0, s[2] / 2.0),
                    None,
                ),
                // rapier's cylinder stands on its y axis, URDF's on z.
                Geometry::Cylinder { radius_m, length_m } => (
                    ColliderBuilder::cylinder(length_m / 2.0, radius_m),
                    Some(DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)),
                ),
                Geometry::Sphere(r) => (ColliderBuilder::ball(r), None),
            };
            let mut pose = pose_of(&shape.origin);
            if let Some(q) = fix {
                pose = Pose::from_parts(pose.translation, pose.rotation * q);
            }
            builder
                .position(pose)
                .friction(mu)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .restitution(0.0)
        };
        let mut rail_colliders = Vec::new();
        if contact {
            for shape in &spec.base_shapes {
                rail_colliders.push(world.insert_collider(collider(shape), Some(rail)));
            }
        }

        let axis_w = joint_pose.rotation * axis_j;
        let up_w = Vector::Z;
        if body_locked && spec.has_limit {
            // End stops: the carriage's faces along the axis touch a wall at each limit.
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for sh in &spec.carriage_shapes {
                let c = to_vec(sh.origin.xyz).dot(axis_j);
                let e = sh.geometry.extent_m();
                let half =
                    0.5 * (axis_j.x.abs() * e[0] + axis_j.y.abs() * e[1] + axis_j.z.abs() * e[2]);
                lo = lo.min(c - half);
                hi = hi.max(c + half);
            }
            let rot = joint_pose.rotation * frame_rot;
            for at in [
                spec.lower_m + lo - END_STOP_HALF_M,
                spec.upper_m + hi + END_STOP_HALF_M,
            ] {
                let wall = ColliderBuilder::cuboid(END_STOP_HALF_M, 0.5, 0.5)
                    .position(Pose::from_parts(joint_pose.translation + axis_w * at, rot))
                    .friction(0.0)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .restitution(0.0);
                world.insert_collider(wall, Some(rail));
            }
        }
        let i = spec.inertia.map(|v| v * inertia_scale);
        let inertia = DMat3::from_cols(
            Vector::new(i[0], i[1], i[2]),
            Vector::new(i[1], i[3], i[4]),
            Vector::new(i[2], i[4], i[5]),
        );
        let start = offset + joint_pose.translation + axis_w * cfg.initial_position_m;
        let mut body = RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(start, joint_pose.rotation))
            .linvel(axis_w * cfg.initial_velocity_m_s)
            .additional_mass_properties(MassProperties::with_inertia_matrix(
                to_vec(spec.com_m),
                mass_kg,
                inertia,
            ))
            .can_sleep(false);
        if body_locked {
            // Only the rotations: with the lateral translation locked on the body, rapier's
            // two-direction friction solve loses its diagonal and friction is exactly 0.
            body = body
                .locked_axes(LockedAxes::ROTATION_LOCKED)
                .gyroscopic_forces_enabled(false)
                .ccd_enabled(false);
        }
        let slider = world.insert_body(body);
        let mut slider_colliders = Vec::new();
        if contact {
            for shape in &spec.carriage_shapes {
                slider_colliders.push(
                    world.insert_collider(
                        // Min against the rail's Max gives the rail's μ; against an end stop's 0
                        // (also Min), a frictionless stop.
                        collider(shape)
                            .density(0.0)
                            .friction_combine_rule(CoefficientCombineRule::Min),
                        Some(slider),
                    ),
                );
            }
            check_rest(world, &rail_colliders, &slider_colliders, spec)?;
        }
        let free = if body_locked {
            JointAxesMask::LIN_Y
        } else if contact {
            JointAxesMask::LIN_Y | JointAxesMask::ANG_AXES
        } else {
            JointAxesMask::LIN_Y | JointAxesMask::LIN_Z | JointAxesMask::ANG_AXES
        };
        let mut joint = GenericJointBuilder::new(free)
            .local_frame1(Pose::from_parts(
                joint_pose.translation,
                joint_pose.rotation * frame_rot,
            ))
            .local_frame2(Pose::from_parts(Vector::ZERO, frame_rot))
            .contacts_enabled(true);
        if spec.has_limit {
            joint = joint.limits(JointAxis::LinX, [spec.lower_m, spec.upper_m]);
        }
        if !contact && cfg.coulomb_n > 0.0 {
            // Coulomb friction of the joint: a motor that drives the slide's velocity to 0
            // with at most the friction level.
            joint = joint
                .motor_model(JointAxis::LinX, MotorModel::ForceBased)
                .motor_velocity(JointAxis::LinX, 0.0, JOINT_FRICTION_GAIN)
                .motor_max_force(JointAxis::LinX, cfg.coulomb_n);
        }
        if !body_locked {
            world.insert_impulse_joint(rail, slider, joint.build());
        }

        let origin = offset + joint_pose.translation;
        Ok(Self {
            nominal: cfg.nominal.slider(),
            model,
            actuator,
            n,
            actuator_state: [0.0; MAX_STATE],
            slider,
            rail_colliders,
            slider_colliders,
            rail_span: None,
            rest_across: None,
            origin,
            axis: axis_w,
            up: up_w,
            u: 0.0,
            command_n: 0.0,
            steps: 0,
            truth: Truth::default(),
            pending: None,
            cfg,
        })
    }

    /// After the settle: the carriage back at its initial position and velocity, the rail's
    /// span, and the check that the contact carries the weight.
    fn after_settle(&mut self, world: &mut PhysicsWorld) -> Result<(), String> {
        let (origin, axis_w) = (self.origin, self.axis);
        {
            let body = &mut world.bodies[self.slider];
            let t = body.translation();
            let along = (t - origin).dot(axis_w);
            body.set_translation(t + axis_w * (self.cfg.initial_position_m - along), true);
            body.set_linvel(axis_w * self.cfg.initial_velocity_m_s, true);
            body.set_angvel(Vector::ZERO, true);
        }
        let contact = self.cfg.spec.support == Support::Contact;
        if contact && self.cfg.construction == Construction::BodyLocked {
            let d = world.bodies[self.slider].translation() - origin;
            self.rest_across = Some(d - axis_w * d.dot(axis_w));
        }
        // The rail's extent along the axis, for "the carriage left the rail".
        self.rail_span = (contact && !self.cfg.spec.has_limit).then(|| {
            let mut span = (f64::INFINITY, f64::NEG_INFINITY);
            for h in &self.rail_colliders {
                let aabb = world.colliders[*h].compute_aabb();
                for c in [aabb.mins, aabb.maxs] {
                    let x = (c - origin).dot(axis_w);
                    span = (span.0.min(x), span.1.max(x));
                }
            }
            span
        });
        if contact {
            let (_, normal) = self.contact_forces(world);
            let weight = self.model.mass_kg() * GRAVITY_M_S2;
            if (normal - weight).abs() > 0.01 * weight {
                return Err(format!(
                    "after settling for {SETTLE_S} s the contact carries {normal:.3} N, not the \
                     carriage's weight m·g = {weight:.3} N (±1 %): it does not rest on the rail \
                     `{}`",
                    self.cfg.spec.base_link
                ));
            }
        } else {
            self.truth.normal_force_n = f64::NAN;
        }
        Ok(())
    }

    /// Advances the actuator's own states `x[2..n]` over one step by RK4, with the carriage's
    /// position and velocity held at the step's start (the lag does not depend on them).
    fn advance_actuator(&mut self, x: &[f64], command_n: f64) {
        let n = self.n;
        if n <= 2 {
            return;
        }
        let h = self.cfg.step_s;
        let mut s = [0.0; MAX_STATE];
        s[..n].copy_from_slice(x);
        let rate = |st: &[f64; MAX_STATE]| {
            let mut k = [0.0; MAX_STATE];
            self.model.actuator_rates(&st[..n], command_n, &mut k[2..n]);
            k
        };
        let add = |a: &[f64; MAX_STATE], k: &[f64; MAX_STATE], c: f64| {
            let mut o = *a;
            for i in 2..n {
                o[i] = a[i] + c * k[i];
            }
            o
        };
        let k1 = rate(&s);
        let k2 = rate(&add(&s, &k1, 0.5 * h));
        let k3 = rate(&add(&s, &k2, 0.5 * h));
        let k4 = rate(&add(&s, &k3, h));
        for i in 2..n {
            self.actuator_state[i] = s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    /// The carriage's world position (its link frame origin), for drawing.
    fn slider_translation(&self, world: &PhysicsWorld) -> [f64; 3] {
        let t = world.bodies[self.slider].translation();
        [t.x, t.y, t.z]
    }

    /// Contact forces on the carriage from the rail over the last step: `(friction along the
    /// axis, normal along up)` in N. The normal impulses are accumulated over the solver's
    /// substeps; the friction impulse of the last substep is divided by the substep length.
    fn contact_forces(&self, world: &PhysicsWorld) -> (f64, f64) {
        let h = self.cfg.step_s;
        let substeps = world.integration_parameters.num_solver_iterations.max(1) as f64;
        let (mut normal, mut friction) = (Vector::ZERO, Vector::ZERO);
        for r in &self.rail_colliders {
            for c in &self.slider_colliders {
                let Some(pair) = world.narrow_phase.contact_pair(*r, *c) else {
                    continue;
                };
                // The normal impulse pushes collider2 along the manifold normal (from 1 to 2);
                // the friction impulse (one per manifold, world-space, last substep) is the
                // one applied to collider1.
                let sign = if pair.collider2 == *c { 1.0 } else { -1.0 };
                for m in pair.solver_manifolds() {
                    let mut n = 0.0;
                    for p in &m.points {
                        n += p.data.impulse;
                    }
                    normal += m.data.normal * (n * sign);
                    if let Some(p) = m.points.first() {
                        friction -= p.data.warmstart_tangent_world * sign;
                    }
                }
            }
        }
        let normal = normal * (1.0 / h);
        let friction = friction * (substeps / h);
        (friction.dot(self.axis), normal.dot(self.up))
    }
}

impl Slider {
    fn has_load(&self) -> bool {
        !self.cfg.load.is_empty()
    }
    fn time_s(&self) -> f64 {
        self.steps as f64 * self.cfg.step_s
    }
    fn measure(&self, world: &PhysicsWorld) -> Measurement {
        let b = &world.bodies[self.slider];
        let mut x = self.actuator_state;
        x[0] = (b.translation() - self.origin).dot(self.axis);
        x[1] = b.linvel().dot(self.axis);
        Measurement::new(&x[..self.n])
    }
    fn command(&mut self, u: f64) -> f64 {
        let (f, applied) = self.actuator.apply(u);
        self.command_n = f;
        self.u = applied;
        applied
    }
    /// Before the world steps: the forces of this step, from the state at its start.
    fn pre_step(&mut self, world: &mut PhysicsWorld) {
        let m = self.measure(world);
        let x = m.state();
        let command_n = self.actuator.within_velocity_limit(
            m.velocity_m_s(),
            self.command_n,
            self.cfg.spec.velocity_m_s,
        );
        let act = self.model.actuator_force_n(x, command_n);
        let load = if self.cfg.load.is_empty() {
            0.0
        } else {
            self.cfg.load.at(self.time_s())
        };
        let force = act
            - self.model.spring_force_n(m.position_m())
            - self.model.damping_force_n(m.velocity_m_s())
            + load;
        let body = &mut world.bodies[self.slider];
        body.reset_forces(false);
        body.add_force(self.axis * force, false);
        self.pending = Some((m, force, act, command_n, load));
    }

    /// After the world stepped: the actuator's own states, and the truths of the step.
    fn post_step(&mut self, world: &PhysicsWorld) {
        let (m, force, act, command_n, load) =
            self.pending.take().expect("pre_step before post_step");
        let x = m.state();
        self.steps += 1;
        self.advance_actuator(x, command_n);
        let after = self.measure(world);
        let h = self.cfg.step_s;
        let a = (after.velocity_m_s() - m.velocity_m_s()) / h;
        // The output's ρ-th derivative: ∇(L_f^{ρ-1} h)·ẋ of the true model along the engine's
        // motion over the step (its measured acceleration, the actuator's own rates).
        let n = self.n;
        let mut xdot = [0.0; MAX_STATE];
        xdot[0] = m.velocity_m_s();
        xdot[1] = a;
        if n > 2 {
            self.model.actuator_rates(x, command_n, &mut xdot[2..n]);
        }
        let mut grad = [0.0; MAX_STATE];
        self.model.observer_gradient(x, &mut grad[..n]);
        let y_rho: f64 = grad[..n].iter().zip(&xdot[..n]).map(|(g, v)| g * v).sum();
        let (friction, normal) = if self.cfg.spec.support == Support::Contact {
            self.contact_forces(world)
        } else {
            // The joint's friction: what the motion shows beyond the applied and gravity forces.
            let m_kg = self.model.mass_kg();
            let g = m_kg * self.cfg.spec.gravity_along_axis_m_s2(GRAVITY_M_S2);
            (m_kg * a - force - g, f64::NAN)
        };
        self.truth = Truth {
            actuator_force_n: act,
            friction_force_n: friction,
            normal_force_n: normal,
            load_force_n: load,
            lumped_disturbance_n: self.nominal.lumped_disturbance(x, y_rho, self.u),
        };
    }
    fn fault(&self, world: &PhysicsWorld) -> Option<String> {
        let d = world.bodies[self.slider].translation() - self.origin;
        let x = d.dot(self.axis);
        if let Some(rest) = self.rest_across {
            let off = (d - self.axis * x - rest).length();
            if off > OFF_AXIS_TOLERANCE_M {
                return Some(format!(
                    "the carriage is {off:.4} m off its axis (more than {OFF_AXIS_TOLERANCE_M} m \
                     across it from where it rested; the engine's solution exploded)"
                ));
            }
        }
        if let Some((lo, hi)) = self.rail_span {
            let half = self.cfg.spec.carriage_extent_m()[0] / 2.0;
            if x + half < lo || x - half > hi {
                return Some(format!(
                    "the carriage is at x = {x:.4} m, off the rail (it spans [{lo:.3}, {hi:.3}] m \
                     along the axis; the joint has no <limit>)"
                ));
            }
        }
        let (lo, hi) = (self.cfg.spec.lower_m, self.cfg.spec.upper_m);
        let tol = LIMIT_TOLERANCE_M;
        (x < lo - tol || x > hi + tol).then(|| {
            format!(
                "the carriage is at x = {x:.4} m, outside its joint limits [{lo}, {hi}] m by \
                 more than {tol} m (the engine's solution exploded)"
            )
        })
    }
    fn output(&self) -> crate::model::SliderOutput {
        self.model.output()
    }
    fn force_state(&self) -> Option<usize> {
        self.model.force_state()
    }
    fn truth(&self) -> Truth {
        self.truth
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
    fn measure(&self) -> Measurement {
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
    fn output(&self) -> crate::model::SliderOutput {
        self.s.output()
    }
    fn force_state(&self) -> Option<usize> {
        self.s.force_state()
    }
    fn truth(&self) -> Truth {
        self.s.truth()
    }
}
