//! The arm engine plant: an [`ArmSpec`]'s serial chain on rapier's reduced-coordinate multibody
//! (`MultibodyJointSet`, `rapier3d-f64` without `block-solver`), driven by held joint efforts.
//!
//! # How it is built
//!
//! - The base is a fixed body at the origin (the URDF root's frame; gravity `[0, 0, −9.81]`).
//!   Each controlled joint is one multibody link: a dynamic body in the URDF child link's frame
//!   carrying exactly the [`ArmSpec`]'s lumped mass, centre of mass and inertia (set as the
//!   body's mass properties; it has no collider, so nothing adds mass and no contacts arise).
//! - The joint is a generic multibody joint with one free axis: rapier's x of the joint frame,
//!   turned onto the URDF axis. Its frame in the parent body is the chain joint's origin
//!   (`origin_xyz`, `origin_rot`) times that turn; in the child it is the turn alone, so the
//!   child's frame is the URDF link frame moved by q about (or along) the axis.
//! - **Efforts** (rapier exposes no generalised force on a multibody joint): a revolute joint's
//!   τ is a pure torque `τ a` on the child and `−τ a` on the parent (`a` the axis in the world);
//!   torques are free vectors, so the pair's generalised force is τ on this joint and exactly 0
//!   on every joint above. A prismatic joint's f is a force `f a` on the child at its centre of
//!   mass and `−f a` on the parent at the same point (the force plus the moment of carrying it
//!   to the parent's centre of mass), so again no moment leaks to the joints above. Efforts are
//!   clamped to ±effort; the base takes no force (it is fixed).
//! - **Viscous damping** `b` is the multibody's per-DoF damping (`Multibody::damping_mut`):
//!   rapier treats it implicitly, adding `h·b` to the mass matrix's diagonal (a backward-Euler
//!   step of the damping term), so it is stable for any b and the terminal velocity under τ is
//!   exactly τ/b. Rapier's default damping (0.1 on angular DoFs) is replaced by the URDF's, or 0
//!   with damping off.
//! - **Coulomb friction** `F` is rapier 0.36's per-DoF dry joint friction on multibody joints
//!   (`Multibody::frictions_mut`, MuJoCo's `frictionloss`): a velocity constraint whose impulse
//!   is bounded by `F·h`. The joints' constraint softness is made stiff (see
//!   [`JOINT_SOFTNESS_HZ`]) so a stuck joint does not creep.
//! - **Limits** are rapier's joint limits on the free axis (URDF `<limit lower upper>`; none for
//!   a continuous joint), when on.
//! - One solver iteration (the step is symplectic Euler, as for the slider), no sleeping.
//!
//! What the friction and damping exerted ([`ArmPlant::joint_friction`]) is read back from the
//! step: rapier keeps the free accelerations `a` it integrated and the mass matrix
//! `M + h·diag(b)` it solved the constraints with, so the constraints' generalised impulse is
//! `P = (M + h·diag(b)) (q̇₁ − q̇₀ − h a)`; friction is `P/h` (clamped to ±F: at a limit the
//! limit's reaction is in P too) and damping `−b q̇₁`.

use ngpc_core::rigid::{Chain, Joint, JointKind, MAX_DOF};
use rapier3d_f64::glamx::{DMat3, DQuat};
use rapier3d_f64::prelude::*;

use super::arm::{ArmPlant, ArmSpec, ArmState};
use super::engine::GRAVITY_M_S2;

/// The natural frequency of the joints' constraint softness (Hz): rapier's default (1 MHz)
/// leaves a constraint-force mixing that lets a joint held by friction creep at about
/// h·a·1e-7; this makes it negligible (< 1e-15 of the free velocity change).
pub const JOINT_SOFTNESS_HZ: f64 = 1e12;

/// The default Gauss–Seidel passes over the joint constraints ([`ArmEngineConfig::pgs_iterations`]).
pub const DEFAULT_PGS_ITERATIONS: usize = 10;

/// How the arm engine is set up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmEngineConfig {
    /// The fixed physics step in s (default 1 ms).
    pub step_s: f64,
    /// The URDF's `<dynamics friction>` as Coulomb joint friction.
    pub friction: bool,
    /// The URDF's `<dynamics damping>` as viscous joint damping.
    pub damping: bool,
    /// The URDF's position limits as joint limits.
    pub limits: bool,
    /// The start pose (rad or m, the first `dof` entries).
    pub q0: [f64; MAX_DOF],
    /// The start velocities.
    pub qd0: [f64; MAX_DOF],
    /// Gauss–Seidel passes over the joint constraints (friction, limits) within the one solver
    /// iteration: the joints' constraints are coupled through M(q), so one pass leaves joints
    /// that friction should hold creeping (default [`DEFAULT_PGS_ITERATIONS`]).
    pub pgs_iterations: usize,
}

impl Default for ArmEngineConfig {
    fn default() -> Self {
        Self {
            step_s: 1e-3,
            friction: true,
            damping: true,
            limits: true,
            q0: [0.0; MAX_DOF],
            qd0: [0.0; MAX_DOF],
            pgs_iterations: DEFAULT_PGS_ITERATIONS,
        }
    }
}

/// The serial chain in a rapier world.
pub struct ArmEngine {
    world: PhysicsWorld,
    spec: ArmSpec,
    cfg: ArmEngineConfig,
    /// The base's body, then each joint's child body.
    bodies: Vec<RigidBodyHandle>,
    multibody: MultibodyIndex,
    /// Each joint's link in the multibody.
    links: [usize; MAX_DOF],
    /// Each joint's index in the multibody's generalised vectors.
    dofs: [usize; MAX_DOF],
    /// The efforts held (clamped).
    tau: [f64; MAX_DOF],
    /// The velocities before the last step.
    qd_before: [f64; MAX_DOF],
    steps: u64,
    /// The external joint loads held (not clamped).
    load: [f64; MAX_DOF],
    /// A payload to pick up: when (s), which body (joint index), its lumped mass properties.
    pickup: Option<(f64, usize, f64, [f64; 3])>,
}

impl std::fmt::Debug for ArmEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmEngine")
            .field("robot", &self.spec.name)
            .field("dof", &self.spec.dof())
            .field("steps", &self.steps)
            .finish_non_exhaustive()
    }
}

fn vec3(v: [f64; 3]) -> Vector {
    Vector::new(v[0], v[1], v[2])
}

/// The rotation whose matrix is `m` (row-major).
fn quat_of(m: &[[f64; 3]; 3]) -> DQuat {
    let col = |c: usize| vec3([m[0][c], m[1][c], m[2][c]]);
    DQuat::from_mat3(&DMat3::from_cols(col(0), col(1), col(2))).normalize()
}

/// The step is finite and > 0, the start pose and velocity finite, and the start positions
/// inside the limits when they are on.
fn check_start(spec: &ArmSpec, cfg: &ArmEngineConfig) -> Result<(), String> {
    if !(cfg.step_s.is_finite() && cfg.step_s > 0.0) {
        return Err(format!("step {} s must be finite and > 0", cfg.step_s));
    }
    for (i, j) in spec.joints.iter().enumerate() {
        let (q, qd) = (cfg.q0[i], cfg.qd0[i]);
        if !(q.is_finite() && qd.is_finite()) {
            return Err(format!(
                "joint `{}`: start position {q} and velocity {qd} must be finite",
                j.name
            ));
        }
        if cfg.limits
            && let Some([lo, hi]) = j.limits
            && !(lo <= q && q <= hi)
        {
            return Err(format!(
                "joint `{}`: start position {q} is outside its limits [{lo}, {hi}]",
                j.name
            ));
        }
    }
    Ok(())
}

impl ArmEngine {
    /// Builds the chain of `spec` with `cfg` at its start pose. Refused: a step that is not
    /// finite and > 0, a start pose or velocity that is not finite, a start position outside a
    /// joint's limits when they are on.
    pub fn new(spec: &ArmSpec, cfg: ArmEngineConfig) -> Result<Self, String> {
        let n = spec.dof();
        check_start(spec, &cfg)?;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -GRAVITY_M_S2);
        let ip = &mut world.integration_parameters;
        ip.dt = cfg.step_s;
        ip.num_solver_iterations = 1;
        ip.num_internal_pgs_iterations = cfg.pgs_iterations.max(1);

        let base = world.insert_body(RigidBodyBuilder::fixed());
        let mut bodies = vec![base];
        let mut parent_pose = Pose::IDENTITY;
        for (i, j) in spec.chain_joints.iter().enumerate() {
            let turn = DQuat::from_rotation_arc(Vector::X, vec3(j.axis)).normalize();
            let origin = Pose::from_parts(vec3(j.origin_xyz), quat_of(&j.origin_rot));
            let pose = parent_pose * origin;
            let inertia =
                DMat3::from_cols(vec3(j.inertia[0]), vec3(j.inertia[1]), vec3(j.inertia[2]));
            let body = world.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(pose)
                    .additional_mass_properties(MassProperties::with_inertia_matrix(
                        vec3(j.com),
                        j.mass,
                        inertia,
                    ))
                    .can_sleep(false),
            );
            let (mask, axis) = match j.kind {
                JointKind::Revolute => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
            };
            let mut joint = GenericJointBuilder::new(mask)
                .local_frame1(Pose::from_parts(origin.translation, origin.rotation * turn))
                .local_frame2(Pose::from_parts(Vector::ZERO, turn))
                .softness(SpringCoefficients::new(JOINT_SOFTNESS_HZ, 1.0));
            if cfg.limits
                && let Some(l) = spec.joints[i].limits
            {
                joint = joint.limits(axis, l);
            }
            world
                .multibody_joints
                .insert(bodies[i], body, joint.build(), true)
                .ok_or_else(|| format!("joint `{}`: rapier refused it", spec.joints[i].name))?;
            bodies.push(body);
            parent_pose = pose;
        }
        let link_of = |b: RigidBodyHandle, world: &PhysicsWorld| {
            *world
                .multibody_joints
                .rigid_body_link(b)
                .expect("every body is in the multibody")
        };
        let multibody = link_of(bodies[1], &world).multibody;
        let mut links = [0; MAX_DOF];
        let mut dofs = [0; MAX_DOF];
        {
            let PhysicsWorld {
                bodies: rbs,
                multibody_joints,
                ..
            } = &mut world;
            for i in 0..n {
                links[i] = multibody_joints
                    .rigid_body_link(bodies[i + 1])
                    .expect("in the multibody")
                    .id;
            }
            let mb = multibody_joints
                .get_multibody_mut(multibody)
                .expect("the chain's multibody");
            // Rapier takes a new multibody's root for a free body until forward kinematics
            // sees it is fixed (dropping its six DoFs): only then are the indices final.
            mb.forward_kinematics(rbs, false);
            for (d, l) in dofs.iter_mut().zip(&links).take(n) {
                *d = mb.link(*l).expect("a link").assembly_id();
            }
            let ndofs = mb.ndofs();
            let mut disp = vec![0.0; ndofs];
            for (i, j) in spec.joints.iter().enumerate() {
                disp[dofs[i]] = cfg.q0[i];
                mb.damping_mut()[dofs[i]] = if cfg.damping { j.damping } else { 0.0 };
                mb.frictions_mut()[dofs[i]] = if cfg.friction { j.friction } else { 0.0 };
                mb.armature_mut()[dofs[i]] = 0.0;
            }
            mb.apply_displacements(&disp);
            for (d, qd) in dofs.iter().zip(&cfg.qd0).take(n) {
                mb.generalized_velocity_mut()[*d] = *qd;
            }
            mb.forward_kinematics(rbs, false);
            mb.update_rigid_bodies(rbs, false);
        }
        Ok(Self {
            world,
            spec: spec.clone(),
            cfg,
            bodies,
            multibody,
            links,
            dofs,
            tau: [0.0; MAX_DOF],
            qd_before: cfg.qd0,
            steps: 0,
            load: [0.0; MAX_DOF],
            pickup: None,
        })
    }

    /// Picks up a point mass `mass_kg` at `com_m` (in the frame of the link joint `body`
    /// moves) at `at_s`: from the first step at or after it, that body's mass properties are
    /// its own and the point's lumped (Steiner), as [`ngpc_core::rigid::Chain::with_point_mass`]
    /// lumps them for the model plant.
    pub fn pick_up(&mut self, at_s: f64, body: usize, mass_kg: f64, com_m: [f64; 3]) {
        self.pickup = Some((at_s, body, mass_kg, com_m));
    }

    /// The configuration.
    pub fn config(&self) -> &ArmEngineConfig {
        &self.cfg
    }

    /// The arm: its `chain_joints` (and `chain`) carry any payload added since.
    pub fn spec(&self) -> &ArmSpec {
        &self.spec
    }

    /// Fixes a point mass of `mass_kg` at `at` (m, in the frame of moving body `body`, 1..=dof)
    /// onto that body from the next step on: the body's mass, centre of mass and inertia become
    /// the lumped ones (parallel axes), in the engine and in [`ArmEngine::spec`]. Refused: a
    /// body out of range, a mass that is not finite and > 0, a point that is not finite.
    pub fn add_payload(&mut self, body: usize, mass_kg: f64, at: [f64; 3]) -> Result<(), String> {
        let n = self.spec.dof();
        if !(1..=n).contains(&body) {
            return Err(format!("body {body}: the arm's moving bodies are 1 to {n}"));
        }
        if !(mass_kg.is_finite() && mass_kg > 0.0 && at.iter().all(|v| v.is_finite())) {
            return Err(format!(
                "payload {mass_kg} kg at {at:?} m: the mass must be finite and > 0, the point finite"
            ));
        }
        // Lumped as the model plant's payload is (Steiner, `Chain::with_point_mass`).
        let lumped = self
            .spec
            .chain
            .with_point_mass(body - 1, mass_kg, at)
            .joints()[body - 1];
        self.spec.chain_joints[body - 1] = lumped;
        let props = MassProperties::with_inertia_matrix(
            vec3(lumped.com),
            lumped.mass,
            DMat3::from_cols(
                vec3(lumped.inertia[0]),
                vec3(lumped.inertia[1]),
                vec3(lumped.inertia[2]),
            ),
        );
        self.world.bodies[self.bodies[body]].set_additional_mass_properties(props, false);
        self.spec.chain = Chain::new(&self.spec.chain_joints, [0.0, 0.0, -GRAVITY_M_S2])
            .map_err(|e| e.to_string())?;
        Ok(())
    }

    fn mb(&self) -> &Multibody {
        self.world
            .multibody_joints
            .get_multibody(self.multibody)
            .expect("the chain's multibody")
    }

    /// The world centre of mass of body `b` (1..=dof).
    fn world_com(&self, b: usize) -> Vector {
        let p = self.world.bodies[self.bodies[b]].position();
        p.rotation * vec3(self.spec.chain_joints[b - 1].com) + p.translation
    }

    /// Sets each body's force and torque from the held efforts.
    fn apply_efforts(&mut self) {
        let n = self.spec.dof();
        let mut force = [Vector::ZERO; MAX_DOF + 1];
        let mut torque = [Vector::ZERO; MAX_DOF + 1];
        for i in 0..n {
            let j: &Joint = &self.spec.chain_joints[i];
            let child = &self.world.bodies[self.bodies[i + 1]];
            let a = *child.rotation() * vec3(j.axis);
            match j.kind {
                JointKind::Revolute => {
                    let t = self.tau[i] + self.load[i];
                    torque[i + 1] += a * t;
                    torque[i] -= a * t;
                }
                JointKind::Prismatic => {
                    let f = a * (self.tau[i] + self.load[i]);
                    force[i + 1] += f;
                    force[i] -= f;
                    if i > 0 {
                        // −f at the child's centre of mass, carried to the parent's.
                        let arm = self.world_com(i + 1) - self.world_com(i);
                        torque[i] += arm.cross(-f);
                    }
                }
            }
        }
        for b in 1..=n {
            let rb = &mut self.world.bodies[self.bodies[b]];
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_force(force[b], false);
            rb.add_torque(torque[b], false);
        }
    }
}

impl ArmPlant for ArmEngine {
    fn step_s(&self) -> f64 {
        self.cfg.step_s
    }

    fn time_s(&self) -> f64 {
        self.steps as f64 * self.cfg.step_s
    }

    fn measure(&self) -> ArmState {
        let mb = self.mb();
        let mut s = ArmState {
            dof: self.spec.dof(),
            ..Default::default()
        };
        let v = mb.generalized_velocity();
        for i in 0..s.dof {
            let c = mb.link(self.links[i]).expect("a link").joint().coords();
            s.q[i] = match self.spec.chain_joints[i].kind {
                JointKind::Revolute => c[3],
                JointKind::Prismatic => c[0],
            };
            s.qd[i] = v[self.dofs[i]];
        }
        s
    }

    fn command(&mut self, tau: &[f64]) -> [f64; MAX_DOF] {
        for (i, j) in self.spec.joints.iter().enumerate() {
            let t = tau.get(i).copied().unwrap_or(0.0);
            self.tau[i] = if t.is_nan() {
                0.0
            } else {
                t.clamp(-j.effort, j.effort)
            };
        }
        self.tau
    }

    fn set_load(&mut self, load: &[f64]) {
        for (i, l) in self.load.iter_mut().enumerate().take(self.spec.dof()) {
            *l = load
                .get(i)
                .copied()
                .filter(|x| x.is_finite())
                .unwrap_or(0.0);
        }
    }

    fn step(&mut self) {
        if let Some((at, body, mass_kg, com_m)) = self.pickup
            && self.time_s() >= at
        {
            self.pickup = None;
            // Checked by the scenario's reader (a moving link, a finite mass ≥ 0).
            let _ = self.add_payload(body + 1, mass_kg, com_m);
        }
        self.qd_before = self.measure().qd;
        self.apply_efforts();
        self.world.step();
        self.steps += 1;
    }

    fn joint_friction(&self) -> [f64; MAX_DOF] {
        let mut out = [0.0; MAX_DOF];
        if self.steps == 0 {
            return out;
        }
        let n = self.spec.dof();
        let mb = self.mb();
        let h = self.cfg.step_s;
        let v1 = mb.generalized_velocity();
        let a = mb.generalized_acceleration();
        let mut dv = vec![0.0; mb.ndofs()];
        for i in 0..n {
            dv[self.dofs[i]] = v1[self.dofs[i]] - self.qd_before[i] - h * a[self.dofs[i]];
        }
        let impulse = if self.cfg.friction || self.cfg.limits {
            let (p, l, u) = mb.inv_augmented_mass().clone().unpack();
            let mut m = l * u;
            p.inv_permute_rows(&mut m);
            let k = dv.len();
            (0..k)
                .map(|r| (0..k).map(|c| m[(r, c)] * dv[c]).sum::<f64>())
                .collect()
        } else {
            vec![0.0; dv.len()]
        };
        for (i, j) in self.spec.joints.iter().enumerate() {
            let d = self.dofs[i];
            let friction = if self.cfg.friction {
                (impulse[d] / h).clamp(-j.friction, j.friction)
            } else {
                0.0
            };
            let damping = if self.cfg.damping {
                -j.damping * v1[d]
            } else {
                0.0
            };
            out[i] = friction + damping;
        }
        out
    }

    fn body_poses(&self) -> [([f64; 3], [[f64; 3]; 3]); MAX_DOF] {
        let mut out = [([0.0; 3], [[0.0; 3]; 3]); MAX_DOF];
        for (i, o) in out.iter_mut().enumerate().take(self.spec.dof()) {
            let p = self.world.bodies[self.bodies[i + 1]].position();
            let m = DMat3::from_quat(p.rotation);
            let t = p.translation;
            *o = (
                [t.x, t.y, t.z],
                [0, 1, 2].map(|r| [m.x_axis[r], m.y_axis[r], m.z_axis[r]]),
            );
        }
        out
    }
}

#[cfg(test)]
mod tests;
