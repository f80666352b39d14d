//! The slider's construction in a rapier world: the world's parameters, the rail with its end
//! stops, the carriage and its joint, and the settle before t = 0.
//!
//! The world's contents are inserted in one fixed order (rail body, rail colliders, end stops,
//! carriage body, carriage colliders, joint): the handles, hence the solver's order, depend on
//! it, and a slider's motion is compared bit for bit with itself alone and in a batch.

use rapier3d_f64::glamx::{DMat3, DQuat};
use rapier3d_f64::prelude::*;

use super::config::{Construction, EngineConfig, GRAVITY_M_S2};
use super::contact::{check_rest, contact_forces};
use super::slider::Slider;
use crate::plant::actuator::Actuator;
use crate::plant::interface::Truth;
use crate::plant::urdf::{Geometry, PoseSpec, ShapeSpec, SliderSpec, Support};
use ngpc_core::model::ControlAffineModel;

/// The joint-friction motor's gain (force-based: N per m/s of slide velocity, bounded by the
/// friction level). High enough that a push below the level holds the carriage still.
pub const JOINT_FRICTION_GAIN: f64 = 1e6;

/// How long the carriage settles on the rail before t = 0, in s.
pub const SETTLE_S: f64 = 0.2;

/// Half the thickness of an end stop along the axis, m.
const END_STOP_HALF_M: f64 = 0.05;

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

/// A rapier world with the integration parameters of `cfg` (shared by every slider in it).
pub(super) fn world_for(cfg: &EngineConfig) -> PhysicsWorld {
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
pub(super) fn settle(world: &mut PhysicsWorld, sliders: &[Slider]) {
    let step_s = sliders.first().map_or(1e-3, |s| s.cfg.step_s);
    let n = (SETTLE_S / step_s).ceil() as usize;
    for _ in 0..n {
        world.step();
    }
}

/// Where the slide is: the joint's frame and the frame of its axes.
struct SlideFrame {
    /// The joint origin (the slider link's frame at joint position 0) in the rail's frame.
    joint: Pose,
    /// The URDF axis in the joint frame.
    axis_j: Vector,
    /// From the joint frame to the slide's axes: x along the URDF axis, z up (made orthogonal
    /// to the axis), y the lateral axis.
    axes: DQuat,
    /// The slide axis in the world.
    axis_w: Vector,
}

impl SlideFrame {
    fn of(spec: &SliderSpec) -> Self {
        let joint = pose_of(&spec.joint_origin);
        let axis_j = to_vec(spec.axis);
        let up_j = joint.rotation.inverse() * Vector::Z;
        let up_j = up_j - axis_j * up_j.dot(axis_j);
        // A vertical axis has no "up" across it: any perpendicular will do.
        let up_j = if up_j.length() > 1e-9 {
            up_j.normalize()
        } else {
            axis_j.any_orthonormal_vector()
        };
        let lateral_j = up_j.cross(axis_j);
        let axes = DQuat::from_mat3(&DMat3::from_cols(axis_j, lateral_j, up_j)).normalize();
        Self {
            axis_w: joint.rotation * axis_j,
            joint,
            axis_j,
            axes,
        }
    }
}

/// A collision shape as a rapier collider with friction `mu`, the rail's `Max` combine rule
/// and no restitution.
fn shape_collider(shape: &ShapeSpec, mu: f64) -> ColliderBuilder {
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
}

/// The end stops of the body-locked construction: a frictionless wall across the axis at each
/// limit, placed so that the carriage's faces along the axis touch it there.
fn add_end_stops(
    world: &mut PhysicsWorld,
    rail: RigidBodyHandle,
    spec: &SliderSpec,
    f: &SlideFrame,
) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for sh in &spec.carriage_shapes {
        let c = to_vec(sh.origin.xyz).dot(f.axis_j);
        let e = sh.geometry.extent_m();
        let half =
            0.5 * (f.axis_j.x.abs() * e[0] + f.axis_j.y.abs() * e[1] + f.axis_j.z.abs() * e[2]);
        lo = lo.min(c - half);
        hi = hi.max(c + half);
    }
    let rot = f.joint.rotation * f.axes;
    for at in [
        spec.lower_m + lo - END_STOP_HALF_M,
        spec.upper_m + hi + END_STOP_HALF_M,
    ] {
        let wall = ColliderBuilder::cuboid(END_STOP_HALF_M, 0.5, 0.5)
            .position(Pose::from_parts(f.joint.translation + f.axis_w * at, rot))
            .friction(0.0)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .restitution(0.0);
        world.insert_collider(wall, Some(rail));
    }
}

/// The carriage as a dynamic body of `mass_kg` (the URDF's inertia scaled alike) at the joint
/// origin plus the initial position along the axis, shifted by `offset`.
fn carriage_body(
    cfg: &EngineConfig,
    mass_kg: f64,
    f: &SlideFrame,
    offset: Vector,
    body_locked: bool,
) -> RigidBodyBuilder {
    let spec = &cfg.spec;
    let inertia_scale = mass_kg / spec.mass_kg;
    let i = spec.inertia.map(|v| v * inertia_scale);
    let inertia = DMat3::from_cols(
        Vector::new(i[0], i[1], i[2]),
        Vector::new(i[1], i[3], i[4]),
        Vector::new(i[2], i[4], i[5]),
    );
    let start = offset + f.joint.translation + f.axis_w * cfg.initial_position_m;
    let body = RigidBodyBuilder::dynamic()
        .pose(Pose::from_parts(start, f.joint.rotation))
        .linvel(f.axis_w * cfg.initial_velocity_m_s)
        .additional_mass_properties(MassProperties::with_inertia_matrix(
            to_vec(spec.com_m),
            mass_kg,
            inertia,
        ))
        .can_sleep(false);
    if body_locked {
        // Only the rotations: with the lateral translation locked on the body, rapier's
        // two-direction friction solve loses its diagonal and friction is exactly 0.
        body.locked_axes(LockedAxes::ROTATION_LOCKED)
            .gyroscopic_forces_enabled(false)
            .ccd_enabled(false)
    } else {
        body
    }
}

/// The joint of the joint-locked construction and of a slider its joint carries: it locks the
/// lateral axis and every rotation, and where the joint carries the weight the up axis too;
/// the slide keeps the URDF limits and, on a joint-carried slider with friction, a friction
/// motor.
fn slide_joint(cfg: &EngineConfig, f: &SlideFrame, contact: bool) -> GenericJointBuilder {
    let locked = if contact {
        JointAxesMask::LIN_Y | JointAxesMask::ANG_AXES
    } else {
        JointAxesMask::LIN_Y | JointAxesMask::LIN_Z | JointAxesMask::ANG_AXES
    };
    let mut joint = GenericJointBuilder::new(locked)
        .local_frame1(Pose::from_parts(
            f.joint.translation,
            f.joint.rotation * f.axes,
        ))
        .local_frame2(Pose::from_parts(Vector::ZERO, f.axes))
        .contacts_enabled(true);
    if cfg.spec.has_limit {
        joint = joint.limits(JointAxis::LinX, [cfg.spec.lower_m, cfg.spec.upper_m]);
    }
    if !contact && cfg.coulomb_n > 0.0 {
        // Coulomb friction of the joint: a motor that drives the slide's velocity to 0
        // with at most the friction level.
        joint = joint
            .motor_model(JointAxis::LinX, MotorModel::ForceBased)
            .motor_velocity(JointAxis::LinX, 0.0, JOINT_FRICTION_GAIN)
            .motor_max_force(JointAxis::LinX, cfg.coulomb_n);
    }
    joint
}

impl Slider {
    /// Adds the slider of `cfg` to `world`, shifted by `offset` (see
    /// [`EnginePlant::try_new`](super::EnginePlant::try_new)).
    pub(super) fn build(
        world: &mut PhysicsWorld,
        cfg: EngineConfig,
        offset: Vector,
    ) -> Result<Self, String> {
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
            effort_limit_n: spec.effort_limit_n,
        };
        let contact = spec.support == Support::Contact;
        let body_locked = cfg.construction == Construction::BodyLocked && contact;
        // The carriage's mass is the true model's.
        let mass_kg = model.mass_kg();
        let mu = if contact && cfg.coulomb_n > 0.0 {
            cfg.coulomb_n / (mass_kg * GRAVITY_M_S2)
        } else {
            0.0
        };
        let frame = SlideFrame::of(spec);

        let rail = world.insert_body(RigidBodyBuilder::fixed().translation(offset));
        let mut rail_colliders = Vec::new();
        if contact {
            for shape in &spec.base_shapes {
                rail_colliders.push(world.insert_collider(shape_collider(shape, mu), Some(rail)));
            }
        }
        if body_locked && spec.has_limit {
            add_end_stops(world, rail, spec, &frame);
        }
        let slider = world.insert_body(carriage_body(&cfg, mass_kg, &frame, offset, body_locked));
        let mut slider_colliders = Vec::new();
        if contact {
            for shape in &spec.carriage_shapes {
                // Min against the rail's Max gives the rail's μ; against an end stop's 0 (also
                // Min), a frictionless stop.
                let collider = shape_collider(shape, mu)
                    .density(0.0)
                    .friction_combine_rule(CoefficientCombineRule::Min);
                slider_colliders.push(world.insert_collider(collider, Some(slider)));
            }
            check_rest(world, &rail_colliders, &slider_colliders, spec)?;
        }
        if !body_locked {
            world.insert_impulse_joint(rail, slider, slide_joint(&cfg, &frame, contact).build());
        }

        Ok(Self {
            nominal: cfg.nominal.slider(),
            n: model.state_dim(),
            model,
            actuator,
            actuator_state: cfg.initial_actuator_state,
            slider,
            rail_colliders,
            slider_colliders,
            rail_span: None,
            rest_across: None,
            origin: offset + frame.joint.translation,
            axis: frame.axis_w,
            up: Vector::Z,
            u: 0.0,
            command_n: 0.0,
            steps: 0,
            truth: Truth::default(),
            pending: None,
            max_mismatch_m: 0.0,
            inconsistent: None,
            too_stiff: None,
            cfg,
        })
    }

    /// After the settle: the carriage back at its initial position and velocity, the rail's
    /// span, and the check that the contact carries the weight.
    pub(super) fn after_settle(&mut self, world: &mut PhysicsWorld) -> Result<(), String> {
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
            let (_, normal) = contact_forces(world, &self.contacts());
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
}
