//! What the arm loop sees of a serial-chain plant: the [`ArmPlant`] trait, the arm's state and
//! what a URDF arm is read into ([`ArmSpec`]). Two plants implement it: the rapier multibody
//! chain (`arm_engine`) and the RK4 model plant over a [`Chain`] (`arm_model`).

use ngpc_core::rigid::{Chain, Joint, JointKind, MAX_DOF};

use super::urdf::{Geometry, PoseSpec};

/// The joint state of an arm: positions (rad or m) and velocities (rad/s or m/s), the first
/// `dof` entries in use.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmState {
    /// Joint positions.
    pub q: [f64; MAX_DOF],
    /// Joint velocities.
    pub qd: [f64; MAX_DOF],
    /// How many joints.
    pub dof: usize,
}

impl ArmState {
    /// The positions in use.
    pub fn q(&self) -> &[f64] {
        &self.q[..self.dof]
    }

    /// The velocities in use.
    pub fn qd(&self) -> &[f64] {
        &self.qd[..self.dof]
    }
}

/// One controlled joint of an arm, as the URDF gives it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ArmJoint {
    /// The joint's name in the URDF.
    pub name: String,
    /// The child link's name.
    pub link: String,
    /// Revolute (also `continuous`) or prismatic.
    #[serde(skip)]
    pub kind: JointKind,
    /// Position limits (rad or m); `None` for a continuous joint.
    pub limits: Option<[f64; 2]>,
    /// The effort limit (N·m or N): the input is clamped to ±effort.
    pub effort: f64,
    /// The velocity limit (rad/s or m/s) the URDF states (not enforced by the plants).
    pub velocity: f64,
    /// Viscous joint damping (N·m·s/rad or N·s/m), `<dynamics damping>`.
    pub damping: f64,
    /// Coulomb joint friction (N·m or N), `<dynamics friction>`.
    pub friction: f64,
}

/// A visual or collision primitive of an arm's link, for the 3D scene.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ArmVisual {
    /// The moving link it rides on: 0 is the fixed base, `i + 1` the child of controlled
    /// joint `i` (welded and locked links are folded into the link they ride on).
    pub body: usize,
    /// The primitive (a mesh is given by its bounding primitive, see `mesh`).
    pub geometry: Geometry,
    /// Its pose in that body's frame.
    pub origin: PoseSpec,
    /// The mesh file the URDF names, resolved to a path where it could be, else as written.
    pub mesh: Option<String>,
}

/// A fixed-base serial chain read from a URDF: the chain of its controlled joints, with the
/// links welded or locked onto them folded in.
#[derive(Clone, Debug)]
pub struct ArmSpec {
    /// The robot's name.
    pub name: String,
    /// The nominal rigid-body chain (its joint `i` is `joints[i]`).
    pub chain: Chain,
    /// What `chain` was built from (its origins, axes and lumped bodies; [`Chain`] does not
    /// give them back): the engine builds its bodies from these.
    pub chain_joints: Vec<Joint>,
    /// The controlled joints, base to tip.
    pub joints: Vec<ArmJoint>,
    /// The joints held at a position (name, position), in file order.
    pub locked: Vec<(String, f64)>,
    /// The shapes to draw.
    pub visuals: Vec<ArmVisual>,
}

impl ArmSpec {
    /// How many controlled joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }
}

/// A fixed-step serial-chain plant driven by held joint efforts.
pub trait ArmPlant {
    /// The fixed physics step in s.
    fn step_s(&self) -> f64;
    /// Simulated time in s.
    fn time_s(&self) -> f64;
    /// The true joint state.
    fn measure(&self) -> ArmState;
    /// Holds the joint efforts `tau` (N·m or N, one per joint) from now on; returns what is
    /// applied (clamped at the effort limits).
    fn command(&mut self, tau: &[f64]) -> [f64; MAX_DOF];
    /// Holds the external joint loads `load` (N·m or N, one per joint; not clamped, not part
    /// of τ) from now on: the loads a scenario puts on the joints.
    fn set_load(&mut self, load: &[f64]);
    /// Advances one physics step.
    fn step(&mut self);
    /// The joint friction (viscous and Coulomb) each joint felt over the last step, N·m or N,
    /// in the sense of τ (what opposes motion has the sign against q̇).
    fn joint_friction(&self) -> [f64; MAX_DOF];
    /// The pose of each moving body (1..=dof) in the base frame: translation (m) and
    /// rotation (row-major), for the 3D scene.
    fn body_poses(&self) -> [([f64; 3], [[f64; 3]; 3]); MAX_DOF];
}
