//! What a URDF slider is read into: the validated slider, its shapes, poses and support.

use std::path::PathBuf;

/// A pose in a parent frame: translation in m and roll-pitch-yaw in rad (URDF convention:
/// the rotation is `Rz(yaw)·Ry(pitch)·Rx(roll)`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PoseSpec {
    /// Translation in m.
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw in rad.
    pub rpy: [f64; 3],
}

impl PoseSpec {
    /// The rotation matrix (row-major) of `rpy`.
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        let [r, p, y] = self.rpy;
        let (sr, cr) = r.sin_cos();
        let (sp, cp) = p.sin_cos();
        let (sy, cy) = y.sin_cos();
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    }

    /// Applies the rotation to a vector.
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let m = self.rotation();
        [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
    }
}

/// A collision primitive.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Geometry {
    /// Edge lengths in m.
    Box([f64; 3]),
    /// Radius and length in m, the axis along the shape's z (URDF's convention).
    Cylinder {
        /// Radius in m.
        radius_m: f64,
        /// Length in m.
        length_m: f64,
    },
    /// Radius in m.
    Sphere(f64),
}

impl Geometry {
    /// The edge lengths of the axis-aligned box around the shape (in its own frame).
    pub fn extent_m(&self) -> [f64; 3] {
        match *self {
            Geometry::Box(s) => s,
            Geometry::Cylinder { radius_m, length_m } => [2.0 * radius_m, 2.0 * radius_m, length_m],
            Geometry::Sphere(r) => [2.0 * r; 3],
        }
    }
}

/// A collision element of the carriage or the base, in the carriage's or the base's frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ShapeSpec {
    /// The link it belongs to.
    pub link: String,
    /// The primitive.
    pub geometry: Geometry,
    /// Its pose in the carriage frame (carriage shapes) or the base frame (base shapes).
    pub origin: PoseSpec,
}

/// What carries the carriage's weight.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Support {
    /// It rests on the rail: the contact carries the weight and gives the friction.
    Contact,
    /// The joint carries it (a vertical or inclined axis, a finger, a stage without a rail
    /// collision): gravity along the axis acts on it, friction is the joint's.
    Joint,
}

/// The testbed quantities that URDF has no element for.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SliderExtension {
    /// Linear spring f1 in N/m.
    pub f1_n_m: Option<f64>,
    /// Cubic spring f3 in N/m³.
    pub f3_n_m3: Option<f64>,
    /// Coulomb friction level in N.
    pub coulomb_n: Option<f64>,
    /// Actuator constant in N per unit of u.
    pub kt_n_per_u: Option<f64>,
}

/// A validated prismatic slider on a fixed base.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SliderSpec {
    /// The file it came from (for messages).
    pub source: PathBuf,
    /// `<robot name>`.
    pub robot_name: String,
    /// The prismatic joint's name.
    pub joint_name: String,
    /// The base (parent) link of the slide joint; with every link fixed to it (a `world` link,
    /// fixed chains up to the root) it is the base, whose collisions are the rail.
    pub base_link: String,
    /// The base's links.
    pub base_links: Vec<String>,
    /// The base's collision shapes, in the base frame (the root link's).
    pub base_shapes: Vec<ShapeSpec>,
    /// The slider (child) link.
    pub slider_link: String,
    /// The carriage's links: the slider link and every link fixed (or locked) to it, lumped.
    pub carriage_links: Vec<String>,
    /// The carriage's collision shapes, in the slider link's frame.
    pub carriage_shapes: Vec<ShapeSpec>,
    /// Carriage mass in kg (every lumped link, and the effective mass of the links that
    /// mimic the slide).
    pub mass_kg: f64,
    /// The links whose joint mimics the slide, lumped into the carriage as k²·m.
    pub mimic_links: Vec<String>,
    /// Their effective mass Σ k²·m in kg (part of `mass_kg`).
    pub mimic_mass_kg: f64,
    /// PyBullet's `<contact><lateral_friction>`: the contact's friction coefficient μ, and
    /// where it came from (none where the joint carries the carriage).
    pub lateral_friction: Option<(f64, String)>,
    /// Carriage centre of mass in the slider link's frame, m.
    pub com_m: [f64; 3],
    /// Carriage inertia about its centre of mass, `[ixx, ixy, ixz, iyy, iyz, izz]` in kg·m², in
    /// the slider link's axes.
    pub inertia: [f64; 6],
    /// The joint origin: the slider link's frame in the base frame at joint position 0.
    pub joint_origin: PoseSpec,
    /// What carries the weight.
    pub support: Support,
    /// Coulomb friction of `<dynamics friction>` in N, if given.
    pub joint_friction_n: Option<f64>,
    /// Whether the travel is limited: a `<limit>` with a range (without one, or with Bullet's
    /// free range `lower > upper`, the travel is unlimited).
    pub has_limit: bool,
    /// What was skipped or assumed, one line each (`file:line: element …`).
    pub warnings: Vec<String>,
    /// The slide axis, unit length, in the joint frame.
    pub axis: [f64; 3],
    /// Lower joint limit in m (−∞ without a `<limit>`).
    pub lower_m: f64,
    /// Upper joint limit in m (+∞ without a `<limit>`).
    pub upper_m: f64,
    /// Actuator force limit in N (`<limit effort>`; [`MAX_EFFORT_N`](super::MAX_EFFORT_N)
    /// without a `<limit>`).
    pub effort_limit_n: f64,
    /// Velocity limit in m/s (`<limit velocity>`; ∞ for none): the actuator cannot push
    /// further in the direction that exceeds it.
    pub velocity_limit_m_s: f64,
    /// Viscous damping c of `<dynamics damping>` in N·s/m.
    pub damping_ns_m: f64,
    /// The `<ngpc_testbed>` extension values.
    pub extension: SliderExtension,
}

impl SliderSpec {
    /// The slide axis in the base (world) frame.
    pub fn axis_in_base(&self) -> [f64; 3] {
        self.joint_origin.rotate(self.axis)
    }

    /// Gravity's component along the slide axis, in m/s² (0 for a horizontal axis).
    pub fn gravity_along_axis_m_s2(&self, g: f64) -> f64 {
        -g * self.axis_in_base()[2]
    }

    /// The edge lengths of the box around the carriage's shapes (for drawing), in m.
    pub fn carriage_extent_m(&self) -> [f64; 3] {
        self.carriage_shapes
            .iter()
            .map(|s| s.geometry.extent_m())
            .fold([0.0f64; 3], |a, e| [0, 1, 2].map(|k| a[k].max(e[k])))
    }
}
