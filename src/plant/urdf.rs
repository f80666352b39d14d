//! URDF → a validated slider description. Every conversion from urdf-rs types lives here.
//!
//! urdf-rs does not check that joint parents exist, that link names are unique or that
//! `lower <= upper`, gives a link without `<inertial>` mass 0 and a joint without `<limit>`
//! zero limits, and drops unknown elements silently. A second pass over the XML (roxmltree)
//! therefore checks the element names and reads the testbed's extension element, so a typo
//! is an error that names the file, the element and its line.
//!
//! # The extension element
//!
//! Quantities URDF has no element for are given in one `<ngpc_testbed>` element under
//! `<robot>` (all optional; the caller's configuration may override them):
//!
//! ```xml
//! <ngpc_testbed>
//!   <cubic_spring joint="slide" f1="100" f3="500000"/>   <!-- N/m, N/m^3 -->
//!   <coulomb_friction level="0.2"/>                      <!-- N, sets mu = level/(m g) -->
//!   <actuator joint="slide" kt="1"/>                     <!-- N per unit of u -->
//! </ngpc_testbed>
//! ```

use std::collections::HashSet;
use std::path::{Path, PathBuf};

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

/// A box collision: full edge lengths in m, placed at `origin` in its link's frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BoxSpec {
    /// Edge lengths in m (all > 0).
    pub size_m: [f64; 3],
    /// Pose in the link frame.
    pub origin: PoseSpec,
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
    /// The base (parent) link: fixed, its box is the rail/ground surface.
    pub base_link: String,
    /// The base's collision box.
    pub base_box: BoxSpec,
    /// The slider (child) link.
    pub slider_link: String,
    /// The slider's collision box.
    pub slider_box: BoxSpec,
    /// Slider mass in kg.
    pub mass_kg: f64,
    /// Slider centre of mass in its link frame, m.
    pub com_m: [f64; 3],
    /// Slider inertia `[ixx, ixy, ixz, iyy, iyz, izz]` in kg·m².
    pub inertia: [f64; 6],
    /// The joint origin: the child frame in the parent frame at joint position 0.
    pub joint_origin: PoseSpec,
    /// The slide axis, unit length, in the joint frame.
    pub axis: [f64; 3],
    /// Lower joint limit in m.
    pub lower_m: f64,
    /// Upper joint limit in m.
    pub upper_m: f64,
    /// Actuator force limit in N.
    pub effort_n: f64,
    /// Velocity limit in m/s (recorded, not enforced by the engine).
    pub velocity_m_s: f64,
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
}

/// Why a URDF was refused. Every variant names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum UrdfError {
    /// The file could not be read.
    #[error("{file}: cannot read the URDF: {reason}")]
    Io {
        /// File.
        file: PathBuf,
        /// The OS error.
        reason: String,
    },
    /// Not well-formed XML.
    #[error("{file}: not well-formed XML: {reason}")]
    Xml {
        /// File.
        file: PathBuf,
        /// The parser's message (with line and column).
        reason: String,
    },
    /// An element where it does not belong, or misspelt.
    #[error("{file}:{line}: unknown element <{element}> inside <{parent}>: allowed are {allowed}")]
    UnknownElement {
        /// File.
        file: PathBuf,
        /// Line.
        line: u32,
        /// The element.
        element: String,
        /// Its parent.
        parent: String,
        /// What may stand there.
        allowed: String,
    },
    /// An unknown attribute on an extension element.
    #[error("{file}:{line}: unknown attribute `{attribute}` on <{element}>: allowed are {allowed}")]
    UnknownAttribute {
        /// File.
        file: PathBuf,
        /// Line.
        line: u32,
        /// The element.
        element: String,
        /// The attribute.
        attribute: String,
        /// What is allowed.
        allowed: String,
    },
    /// An attribute of a URDF element is missing or not what URDF allows.
    #[error("{file}:{line}: <{element}> attribute `{attribute}`: {problem}")]
    Attribute {
        /// File.
        file: PathBuf,
        /// Line.
        line: u32,
        /// The element.
        element: String,
        /// The attribute.
        attribute: String,
        /// What is wrong and what is allowed.
        problem: String,
    },
    /// urdf-rs refused the document.
    #[error("{file}: invalid URDF: {reason}")]
    Parse {
        /// File.
        file: PathBuf,
        /// urdf-rs's message.
        reason: String,
    },
    /// A structural or value check failed.
    #[error("{file}: {element}: {problem}")]
    Invalid {
        /// File.
        file: PathBuf,
        /// The element, e.g. `<joint name="slide">/<limit>`.
        element: String,
        /// What is wrong and what is allowed.
        problem: String,
    },
}

const ROBOT_CHILDREN: &[&str] = &[
    "link",
    "joint",
    "material",
    "transmission",
    "gazebo",
    "ngpc_testbed",
];
const LINK_CHILDREN: &[&str] = &["inertial", "visual", "collision"];
const JOINT_CHILDREN: &[&str] = &[
    "origin",
    "parent",
    "child",
    "axis",
    "limit",
    "dynamics",
    "calibration",
    "mimic",
    "safety_controller",
];
const EXT_CHILDREN: &[&str] = &["cubic_spring", "coulomb_friction", "actuator"];

/// A number as a person writes it: `50`, `0.2`, `1e300`.
fn short_num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && (v.abs() >= 1e6 || v.abs() < 1e-4) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The largest actuator force a URDF `<limit effort>` may give, in N.
pub const MAX_EFFORT_N: f64 = 1e6;

/// The largest URDF file, in bytes.
pub const MAX_URDF_BYTES: u64 = 8 << 20;
/// The deepest element nesting a URDF may have (real files nest a handful deep).
pub const MAX_XML_DEPTH: usize = 64;

/// Reads and validates `path`, taking the only prismatic joint, or the one named `joint`.
pub fn load_slider(path: &Path, joint: Option<&str>) -> Result<SliderSpec, UrdfError> {
    let io = |reason: String| UrdfError::Io {
        file: path.to_owned(),
        reason,
    };
    let len = std::fs::metadata(path)
        .map_err(|e| io(e.to_string()))?
        .len();
    if len > MAX_URDF_BYTES {
        return Err(io(format!(
            "{len} bytes; a URDF may have at most {MAX_URDF_BYTES}"
        )));
    }
    let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
    parse_slider(&text, path, joint)
}

/// The deepest element nesting of XML text, by a lexical scan that needs no stack (comments,
/// CDATA, declarations and quoted attribute values are skipped).
fn xml_depth(text: &str) -> usize {
    let b = text.as_bytes();
    let find = |from: usize, pat: &[u8]| -> usize {
        b[from..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map_or(b.len(), |p| from + p + pat.len())
    };
    let (mut i, mut depth, mut max) = (0usize, 0usize, 0usize);
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i + 1..];
        if rest.starts_with(b"!--") {
            i = find(i, b"-->");
        } else if rest.starts_with(b"![CDATA[") {
            i = find(i, b"]]>");
        } else if rest.first().is_some_and(|c| *c == b'?' || *c == b'!') {
            i = find(i, b">");
        } else if rest.first() == Some(&b'/') {
            depth = depth.saturating_sub(1);
            i = find(i, b">");
        } else {
            let mut j = i + 1;
            let mut quote = None;
            while j < b.len() {
                match (quote, b[j]) {
                    (None, q @ (b'"' | b'\'')) => quote = Some(q),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            if !(j > 0 && j < b.len() && b[j - 1] == b'/') {
                depth += 1;
                max = max.max(depth);
            }
            i = j + 1;
        }
    }
    max
}

/// Validates URDF text; `file` is used in messages.
pub fn parse_slider(text: &str, file: &Path, joint: Option<&str>) -> Result<SliderSpec, UrdfError> {
    let file_buf = file.to_owned();
    if text.len() as u64 > MAX_URDF_BYTES {
        return Err(UrdfError::Io {
            file: file_buf,
            reason: format!(
                "{} bytes; a URDF may have at most {MAX_URDF_BYTES}",
                text.len()
            ),
        });
    }
    let depth = xml_depth(text);
    if depth > MAX_XML_DEPTH {
        return Err(UrdfError::Xml {
            file: file_buf,
            reason: format!(
                "elements nested {depth} deep; a URDF may nest at most {MAX_XML_DEPTH} deep"
            ),
        });
    }
    let extension = check_xml(text, file)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Parse {
        file: file_buf.clone(),
        reason: e.to_string(),
    })?;
    let invalid = |element: String, problem: String| UrdfError::Invalid {
        file: file_buf.clone(),
        element,
        problem,
    };

    let mut names = HashSet::new();
    for l in &robot.links {
        if !names.insert(l.name.as_str()) {
            return Err(invalid(
                format!("<link name=\"{}\">", l.name),
                "link names must be unique".into(),
            ));
        }
    }
    let mut jnames = HashSet::new();
    for j in &robot.joints {
        if !jnames.insert(j.name.as_str()) {
            return Err(invalid(
                format!("<joint name=\"{}\">", j.name),
                "joint names must be unique".into(),
            ));
        }
        for (role, link) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !names.contains(link.as_str()) {
                return Err(invalid(
                    format!("<joint name=\"{}\">/<{role}>", j.name),
                    format!(
                        "link `{link}` does not exist (links: {})",
                        robot
                            .links
                            .iter()
                            .map(|l| l.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
    }
    let prismatic: Vec<&urdf_rs::Joint> = robot
        .joints
        .iter()
        .filter(|j| j.joint_type == urdf_rs::JointType::Prismatic)
        .collect();
    let j =
        match joint {
            Some(name) => {
                let j = robot
                    .joints
                    .iter()
                    .find(|j| j.name == name)
                    .ok_or_else(|| {
                        invalid(
                            format!("<joint name=\"{name}\">"),
                            format!(
                                "no such joint (joints: {})",
                                robot
                                    .joints
                                    .iter()
                                    .map(|j| j.name.as_str())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                    })?;
                if j.joint_type != urdf_rs::JointType::Prismatic {
                    return Err(invalid(
                        format!("<joint name=\"{name}\">"),
                        format!(
                            "type is {:?}; the slider needs type=\"prismatic\"",
                            j.joint_type
                        ),
                    ));
                }
                j
            }
            None => match prismatic.as_slice() {
                [j] => *j,
                [] => return Err(invalid(
                    "<robot>".into(),
                    "no prismatic joint: the slider needs exactly one <joint type=\"prismatic\">"
                        .into(),
                )),
                many => {
                    return Err(invalid(
                        "<robot>".into(),
                        format!(
                            "{} prismatic joints ({}): name the one to use",
                            many.len(),
                            many.iter()
                                .map(|j| j.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ));
                }
            },
        };
    let jel = format!("<joint name=\"{}\">", j.name);
    if let Some((name, tag, line)) = extension.ext_joints.iter().find(|(n, _, _)| *n != j.name) {
        return Err(invalid(
            format!("<ngpc_testbed>/<{tag}> (line {line})"),
            format!("joint = \"{name}\" but the slider joint is `{}`", j.name),
        ));
    }
    if robot.joints.iter().any(|o| o.child.link == j.parent.link) {
        return Err(invalid(
            jel,
            format!(
                "parent link `{}` must be the fixed base (the child of no joint)",
                j.parent.link
            ),
        ));
    }
    let base = robot
        .links
        .iter()
        .find(|l| l.name == j.parent.link)
        .expect("checked above");
    let slider = robot
        .links
        .iter()
        .find(|l| l.name == j.child.link)
        .expect("checked above");

    // Axis: non-zero and finite, normalised.
    let a = j.axis.xyz.0;
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if !(norm.is_finite() && norm > 1e-9) {
        return Err(invalid(
            format!("{jel}/<axis>"),
            format!("xyz = {a:?} must be a finite non-zero vector"),
        ));
    }
    let axis = a.map(|v| v / norm);
    let joint_origin = pose(&j.origin);
    finite_pose(&joint_origin).map_err(|p| invalid(format!("{jel}/<origin>"), p))?;
    // The contact must carry the weight: the slide axis must be horizontal (base z is up).
    let axis_base = joint_origin.rotate(axis);
    if axis_base[2].abs() > 1e-9 {
        return Err(invalid(
            format!("{jel}/<axis>"),
            format!(
                "the slide axis in the base frame is {axis_base:?}; it must be horizontal (z = 0) so the contact carries the weight"
            ),
        ));
    }

    // Limits: <limit> must be present (urdf-rs would give zeros), lower <= upper, effort > 0.
    let lim = &j.limit;
    let has_limit = extension.joints_with_limit.contains(&j.name);
    if !has_limit {
        return Err(invalid(
            jel,
            "has no <limit lower upper effort velocity>: a prismatic slider needs one".into(),
        ));
    }
    if !(lim.lower.is_finite() && lim.upper.is_finite()) {
        return Err(invalid(
            format!("{jel}/<limit>"),
            format!(
                "lower = {} and upper = {} must be finite (m)",
                lim.lower, lim.upper
            ),
        ));
    }
    if lim.lower > lim.upper {
        return Err(invalid(
            format!("{jel}/<limit>"),
            format!("lower = {} m is above upper = {} m", lim.lower, lim.upper),
        ));
    }
    if !(lim.lower <= 0.0 && 0.0 <= lim.upper) {
        return Err(invalid(
            format!("{jel}/<limit>"),
            format!(
                "the range [{}, {}] m must contain the joint origin 0",
                lim.lower, lim.upper
            ),
        ));
    }
    if !(lim.effort.is_finite() && lim.effort > 0.0 && lim.effort <= MAX_EFFORT_N) {
        return Err(invalid(
            format!("{jel}/<limit>"),
            format!(
                "effort = {} N must be finite, > 0 and <= {MAX_EFFORT_N:e} N (beyond that the \
                 engine cannot integrate the force)",
                short_num(lim.effort)
            ),
        ));
    }
    if !(lim.velocity.is_finite() && lim.velocity >= 0.0) {
        return Err(invalid(
            format!("{jel}/<limit>"),
            format!("velocity = {} m/s must be finite and >= 0", lim.velocity),
        ));
    }
    let damping = j.dynamics.as_ref().map(|d| d.damping).unwrap_or(0.0);
    if !(damping.is_finite() && damping >= 0.0) {
        return Err(invalid(
            format!("{jel}/<dynamics>"),
            format!("damping = {damping} N*s/m must be finite and >= 0"),
        ));
    }

    // The slider's inertia.
    let lel = format!("<link name=\"{}\">", slider.name);
    let mass = slider.inertial.mass.value;
    if !(mass.is_finite() && mass > 0.0) {
        return Err(invalid(
            format!("{lel}/<inertial>/<mass>"),
            format!(
                "value = {mass} kg must be finite and > 0 (a link without <inertial> has mass 0)"
            ),
        ));
    }
    let i = &slider.inertial.inertia;
    let inertia = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
    if inertia.iter().any(|v| !v.is_finite()) || i.ixx < 0.0 || i.iyy < 0.0 || i.izz < 0.0 {
        return Err(invalid(
            format!("{lel}/<inertial>/<inertia>"),
            format!("{inertia:?} must be finite with ixx, iyy, izz >= 0"),
        ));
    }
    let com = pose(&slider.inertial.origin);
    finite_pose(&com).map_err(|p| invalid(format!("{lel}/<inertial>/<origin>"), p))?;

    let slider_box = one_box(slider, &file_buf)?;
    let base_box = one_box(base, &file_buf)?;

    Ok(SliderSpec {
        source: file_buf,
        robot_name: robot.name.clone(),
        joint_name: j.name.clone(),
        base_link: base.name.clone(),
        base_box,
        slider_link: slider.name.clone(),
        slider_box,
        mass_kg: mass,
        com_m: com.xyz,
        inertia,
        joint_origin,
        axis,
        lower_m: lim.lower,
        upper_m: lim.upper,
        effort_n: lim.effort,
        velocity_m_s: lim.velocity,
        damping_ns_m: damping,
        extension: extension.values,
    })
}

fn pose(p: &urdf_rs::Pose) -> PoseSpec {
    PoseSpec {
        xyz: p.xyz.0,
        rpy: p.rpy.0,
    }
}

fn finite_pose(p: &PoseSpec) -> Result<(), String> {
    if p.xyz.iter().chain(&p.rpy).all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(format!(
            "xyz = {:?}, rpy = {:?} must be finite",
            p.xyz, p.rpy
        ))
    }
}

fn one_box(link: &urdf_rs::Link, file: &Path) -> Result<BoxSpec, UrdfError> {
    let el = format!("<link name=\"{}\">/<collision>", link.name);
    let invalid = |problem: String| UrdfError::Invalid {
        file: file.to_owned(),
        element: el.clone(),
        problem,
    };
    match link.collision.as_slice() {
        [] => Err(invalid(
            "missing: the slider and its base each need one <collision> with a <box>".into(),
        )),
        [c] => match &c.geometry {
            urdf_rs::Geometry::Box { size } => {
                let size = size.0;
                if size.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(invalid(format!(
                        "<box size> = {size:?}: every edge must be finite and > 0 m"
                    )));
                }
                let origin = pose(&c.origin);
                finite_pose(&origin).map_err(invalid)?;
                Ok(BoxSpec {
                    size_m: size,
                    origin,
                })
            }
            other => Err(invalid(format!(
                "geometry {} is not supported: the contact model needs a <box>",
                match other {
                    urdf_rs::Geometry::Cylinder { .. } => "<cylinder>",
                    urdf_rs::Geometry::Capsule { .. } => "<capsule>",
                    urdf_rs::Geometry::Sphere { .. } => "<sphere>",
                    urdf_rs::Geometry::Mesh { .. } => "<mesh>",
                    urdf_rs::Geometry::Box { .. } => "<box>",
                }
            ))),
        },
        many => Err(invalid(format!(
            "{} collisions; exactly one <box> is supported",
            many.len()
        ))),
    }
}

struct XmlFacts {
    values: SliderExtension,
    joints_with_limit: HashSet<String>,
    /// `(joint named by an extension element, element, line)`.
    ext_joints: Vec<(String, String, u32)>,
}

/// The second pass: element names, `<limit>` presence, and the extension element.
/// What an attribute of a URDF element must be.
#[derive(Clone, Copy)]
enum Attr {
    /// Any text.
    Text,
    /// One of these words.
    Word(&'static [&'static str]),
    /// This many numbers, separated by spaces.
    Numbers(usize),
}

/// URDF's own elements and their attributes (name, kind, required): urdf-rs names neither the
/// element, the attribute nor the line when one is wrong, so they are checked here first.
/// An attribute's name, kind and whether URDF requires it.
type AttrSpec = (&'static str, Attr, bool);

const URDF_ATTRS: &[(&str, &[AttrSpec])] = &[
    ("link", &[("name", Attr::Text, true)]),
    (
        "joint",
        &[
            ("name", Attr::Text, true),
            (
                "type",
                Attr::Word(&[
                    "revolute",
                    "continuous",
                    "prismatic",
                    "fixed",
                    "floating",
                    "planar",
                    "spherical",
                ]),
                true,
            ),
        ],
    ),
    (
        "origin",
        &[
            ("xyz", Attr::Numbers(3), false),
            ("rpy", Attr::Numbers(3), false),
        ],
    ),
    ("parent", &[("link", Attr::Text, true)]),
    ("child", &[("link", Attr::Text, true)]),
    ("axis", &[("xyz", Attr::Numbers(3), false)]),
    (
        "limit",
        &[
            ("lower", Attr::Numbers(1), false),
            ("upper", Attr::Numbers(1), false),
            ("effort", Attr::Numbers(1), true),
            ("velocity", Attr::Numbers(1), true),
        ],
    ),
    (
        "dynamics",
        &[
            ("damping", Attr::Numbers(1), false),
            ("friction", Attr::Numbers(1), false),
        ],
    ),
    ("mass", &[("value", Attr::Numbers(1), true)]),
    (
        "inertia",
        &[
            ("ixx", Attr::Numbers(1), true),
            ("ixy", Attr::Numbers(1), true),
            ("ixz", Attr::Numbers(1), true),
            ("iyy", Attr::Numbers(1), true),
            ("iyz", Attr::Numbers(1), true),
            ("izz", Attr::Numbers(1), true),
        ],
    ),
    ("box", &[("size", Attr::Numbers(3), true)]),
    (
        "cylinder",
        &[
            ("radius", Attr::Numbers(1), true),
            ("length", Attr::Numbers(1), true),
        ],
    ),
    ("sphere", &[("radius", Attr::Numbers(1), true)]),
    (
        "mesh",
        &[
            ("filename", Attr::Text, true),
            ("scale", Attr::Numbers(3), false),
        ],
    ),
    ("color", &[("rgba", Attr::Numbers(4), true)]),
];

/// Checks the attributes of URDF's own elements under a `<link>` or `<joint>`.
fn check_attributes(
    top: roxmltree::Node,
    file: &Path,
    line: &dyn Fn(roxmltree::Node) -> u32,
) -> Result<(), UrdfError> {
    for n in top.descendants().filter(|n| n.is_element()) {
        let tag = n.tag_name().name();
        let Some((_, attrs)) = URDF_ATTRS.iter().find(|(t, _)| *t == tag) else {
            continue;
        };
        // <origin>, <axis> and friends inside <mimic>/<safety_controller> are not URDF's.
        for &(name, kind, required) in *attrs {
            let err = |problem: String| UrdfError::Attribute {
                file: file.to_owned(),
                line: line(n),
                element: tag.to_owned(),
                attribute: name.to_owned(),
                problem,
            };
            let Some(v) = n.attribute(name) else {
                if required {
                    return Err(err("missing (URDF requires it)".into()));
                }
                continue;
            };
            let shown: String = v.chars().take(40).collect();
            match kind {
                Attr::Text => {}
                Attr::Word(words) => {
                    if !words.contains(&v) {
                        return Err(err(format!(
                            "\"{shown}\" is not one of {}",
                            words.join(", ")
                        )));
                    }
                }
                Attr::Numbers(count) => {
                    let parts: Vec<&str> = v.split_whitespace().collect();
                    let bad = parts.iter().find(|p| p.parse::<f64>().is_err());
                    if let Some(b) = bad {
                        let b: String = b.chars().take(40).collect();
                        return Err(err(format!("\"{b}\" is not a number")));
                    }
                    if parts.len() != count {
                        return Err(err(format!(
                            "\"{shown}\" has {} number(s); it needs {count}",
                            parts.len()
                        )));
                    }
                }
            }
        }
    }
    Ok(())
}

fn check_xml(text: &str, file: &Path) -> Result<XmlFacts, UrdfError> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: 1 << 20,
    };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| UrdfError::Xml {
        file: file.to_owned(),
        reason: e.to_string(),
    })?;
    let root = doc.root_element();
    let line = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row;
    let unknown = |n: roxmltree::Node, parent: &str, allowed: &[&str]| UrdfError::UnknownElement {
        file: file.to_owned(),
        line: line(n),
        element: n.tag_name().name().to_owned(),
        parent: parent.to_owned(),
        allowed: allowed
            .iter()
            .map(|a| format!("<{a}>"))
            .collect::<Vec<_>>()
            .join(", "),
    };
    if root.tag_name().name() != "robot" {
        return Err(UrdfError::Invalid {
            file: file.to_owned(),
            element: format!("<{}>", root.tag_name().name()),
            problem: "the root element must be <robot>".into(),
        });
    }
    let mut facts = XmlFacts {
        values: SliderExtension::default(),
        joints_with_limit: HashSet::new(),
        ext_joints: Vec::new(),
    };
    let mut seen_ext = false;
    for n in root.children().filter(|n| n.is_element()) {
        let name = n.tag_name().name();
        match name {
            "link" => {
                for c in n.children().filter(|c| c.is_element()) {
                    if !LINK_CHILDREN.contains(&c.tag_name().name()) {
                        return Err(unknown(c, "link", LINK_CHILDREN));
                    }
                }
                check_attributes(n, file, &line)?;
            }
            "joint" => {
                for c in n.children().filter(|c| c.is_element()) {
                    if !JOINT_CHILDREN.contains(&c.tag_name().name()) {
                        return Err(unknown(c, "joint", JOINT_CHILDREN));
                    }
                }
                check_attributes(n, file, &line)?;
                if n.children().any(|c| c.has_tag_name("limit")) {
                    facts
                        .joints_with_limit
                        .insert(n.attribute("name").unwrap_or_default().to_owned());
                }
            }
            "ngpc_testbed" => {
                if seen_ext {
                    return Err(UrdfError::Invalid {
                        file: file.to_owned(),
                        element: format!("<ngpc_testbed> (line {})", line(n)),
                        problem: "given twice; merge them into one".into(),
                    });
                }
                seen_ext = true;
                read_extension(n, file, &line, &unknown, &mut facts)?;
            }
            _ if ROBOT_CHILDREN.contains(&name) => {}
            _ => return Err(unknown(n, "robot", ROBOT_CHILDREN)),
        }
    }
    Ok(facts)
}

fn read_extension<'a>(
    ext: roxmltree::Node<'a, 'a>,
    file: &Path,
    line: &dyn Fn(roxmltree::Node) -> u32,
    unknown: &dyn Fn(roxmltree::Node, &str, &[&str]) -> UrdfError,
    facts: &mut XmlFacts,
) -> Result<(), UrdfError> {
    let out = &mut facts.values;
    for c in ext.children().filter(|c| c.is_element()) {
        let tag = c.tag_name().name();
        let allowed: &[&str] = match tag {
            "cubic_spring" => &["joint", "f1", "f3"],
            "coulomb_friction" => &["level"],
            "actuator" => &["joint", "kt"],
            _ => return Err(unknown(c, "ngpc_testbed", EXT_CHILDREN)),
        };
        for a in c.attributes() {
            if !allowed.contains(&a.name()) {
                return Err(UrdfError::UnknownAttribute {
                    file: file.to_owned(),
                    line: line(c),
                    element: tag.to_owned(),
                    attribute: a.name().to_owned(),
                    allowed: allowed.join(", "),
                });
            }
        }
        if let Some(jn) = c.attribute("joint") {
            facts
                .ext_joints
                .push((jn.to_owned(), tag.to_owned(), line(c)));
        }
        let num =
            |attr: &str, check: fn(f64) -> bool, what: &str| -> Result<Option<f64>, UrdfError> {
                let Some(s) = c.attribute(attr) else {
                    return Ok(None);
                };
                let v: f64 = s.trim().parse().map_err(|_| UrdfError::Invalid {
                    file: file.to_owned(),
                    element: format!("<ngpc_testbed>/<{tag}> (line {})", line(c)),
                    problem: format!("{attr} = \"{s}\" is not a number"),
                })?;
                if !(v.is_finite() && check(v)) {
                    return Err(UrdfError::Invalid {
                        file: file.to_owned(),
                        element: format!("<ngpc_testbed>/<{tag}> (line {})", line(c)),
                        problem: format!("{attr} = {v} must be {what}"),
                    });
                }
                Ok(Some(v))
            };
        match tag {
            "cubic_spring" => {
                out.f1_n_m = num("f1", |v| v >= 0.0, "finite and >= 0 (N/m)")?;
                out.f3_n_m3 = num("f3", |v| v >= 0.0, "finite and >= 0 (N/m^3)")?;
            }
            "coulomb_friction" => {
                out.coulomb_n = num("level", |v| v >= 0.0, "finite and >= 0 (N)")?
            }
            "actuator" => {
                out.kt_n_per_u = num("kt", |v| v != 0.0, "finite and non-zero (N per unit of u)")?
            }
            _ => unreachable!(),
        }
    }
    Ok(())
}
