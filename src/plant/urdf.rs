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
    /// Carriage mass in kg (every lumped link).
    pub mass_kg: f64,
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
    /// Whether the joint has a `<limit>` (without one the travel is unlimited).
    pub has_limit: bool,
    /// What was skipped or assumed, one line each (element and line).
    pub warnings: Vec<String>,
    /// The slide axis, unit length, in the joint frame.
    pub axis: [f64; 3],
    /// Lower joint limit in m (−∞ without a `<limit>`).
    pub lower_m: f64,
    /// Upper joint limit in m (+∞ without a `<limit>`).
    pub upper_m: f64,
    /// Actuator force limit in N.
    pub effort_n: f64,
    /// Velocity limit in m/s (∞ for none): the actuator cannot push further in the direction
    /// that exceeds it.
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
    #[error("{file}{}: {element}: {problem}", at_line(.line))]
    Invalid {
        /// File.
        file: PathBuf,
        /// Line of the element (0 where the element string says it).
        line: u32,
        /// The element, e.g. `<joint name="slide">/<limit>`.
        element: String,
        /// What is wrong and what is allowed.
        problem: String,
    },
}

/// The elements `<robot>` may hold that are read: URDF's own and the testbed's extension.
/// Anything else (`<gazebo>`, `<transmission>`, `<ros2_control>`, xacro leftovers, toolbox
/// extensions) is skipped with a warning, unless it is a near miss of one of these.
const ROBOT_CHILDREN: &[&str] = &["link", "joint", "material", "ngpc_testbed"];
/// Elements of the ecosystem whose names are close to URDF's own.
const ECOSYSTEM: &[&str] = &["contact", "plugin", "sensor", "limits"];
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

fn at_line(line: &u32) -> String {
    if *line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

/// How to read the slide out of a URDF.
#[derive(Clone, Copy, Debug, Default)]
pub struct SliderOptions<'a> {
    /// The slide joint, where the file has several prismatic joints.
    pub joint: Option<&'a str>,
    /// Moving joints under the carriage to weld at their zero position (lumped).
    pub lock: &'a [String],
    /// What carries the weight (default: the contact for a horizontal axis with rail and
    /// carriage collisions, the joint otherwise).
    pub support: Option<Support>,
}

/// Reads and validates `path`, taking the only prismatic joint, or the one named `joint`.
pub fn load_slider(path: &Path, joint: Option<&str>) -> Result<SliderSpec, UrdfError> {
    load_slider_with(
        path,
        &SliderOptions {
            joint,
            ..Default::default()
        },
    )
}

/// Reads and validates `path` with `opts`.
pub fn load_slider_with(path: &Path, opts: &SliderOptions<'_>) -> Result<SliderSpec, UrdfError> {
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
    parse_slider_with(&text, path, opts)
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
    parse_slider_with(
        text,
        file,
        &SliderOptions {
            joint,
            ..Default::default()
        },
    )
}

/// Validates URDF text with `opts`; `file` is used in messages.
pub fn parse_slider_with(
    text: &str,
    file: &Path,
    opts: &SliderOptions<'_>,
) -> Result<SliderSpec, UrdfError> {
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
    // urdf-rs reads the text without what was skipped.
    let mut cleaned = String::with_capacity(text.len());
    let mut at = 0;
    let mut ranges = extension.skipped.clone();
    ranges.sort_by_key(|r| r.start);
    for r in ranges {
        if r.start >= at {
            cleaned.push_str(&text[at..r.start]);
            at = r.end;
        }
    }
    cleaned.push_str(&text[at..]);
    let robot = urdf_rs::read_from_string(&cleaned).map_err(|e| UrdfError::Parse {
        file: file_buf.clone(),
        reason: e.to_string(),
    })?;
    // The line of the `<joint name=…>` or `<link name=…>` an element string starts with.
    let invalid = |element: String, problem: String| UrdfError::Invalid {
        file: file_buf.clone(),
        line: extension
            .lines
            .iter()
            .filter(|(k, _)| element.starts_with(k.as_str()))
            .map(|(_, l)| *l)
            .next()
            .unwrap_or(0),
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
    let names_of = |v: &[&urdf_rs::Joint]| {
        v.iter()
            .map(|j| j.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let j =
        match opts.joint {
            Some(name) => {
                let j = robot.joints.iter().find(|j| j.name == name).ok_or_else(|| {
                invalid(
                    format!("<joint name=\"{name}\">"),
                    format!(
                        "no such joint (joints: {}; set [plant] joint to one of the prismatic \
                         ones: {})",
                        robot.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", "),
                        names_of(&prismatic)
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
                [] => {
                    return Err(invalid(
                        "<robot>".into(),
                        "no prismatic joint: the slider needs a <joint type=\"prismatic\">".into(),
                    ));
                }
                many => {
                    return Err(invalid(
                        "<robot>".into(),
                        format!(
                            "{} prismatic joints ({}): name the slide with [plant] joint = \"{}\" \
                         in the scenario",
                            many.len(),
                            names_of(many),
                            many[0].name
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
    for l in opts.lock {
        if !robot.joints.iter().any(|o| o.name == *l) {
            return Err(invalid(
                format!("[plant] lock = \"{l}\""),
                format!(
                    "no such joint (joints: {})",
                    robot
                        .joints
                        .iter()
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
    }
    let mut warnings = extension.warnings.clone();

    // The base: the root and every link fixed to it. The slide's parent must be one of them.
    let parent_of: std::collections::HashMap<&str, &urdf_rs::Joint> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j))
        .collect();
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !parent_of.contains_key(n))
        .collect();
    // Each link has at most one parent, and every link hangs from the root: a tree (no cycle).
    let mut parents: std::collections::HashMap<&str, &str> = std::collections::HashMap::new();
    for jt in &robot.joints {
        if let Some(first) = parents.insert(jt.child.link.as_str(), jt.name.as_str()) {
            return Err(invalid(
                format!("<joint name=\"{}\">", jt.name),
                format!(
                    "link `{}` is already the child of joint `{first}`: the links must form a tree",
                    jt.child.link
                ),
            ));
        }
    }
    let root = match roots.as_slice() {
        [r] => *r,
        _ => {
            return Err(invalid(
                "<robot>".into(),
                format!(
                    "the links must form one tree; its roots are {}",
                    roots.join(", ")
                ),
            ));
        }
    };
    let children_of = |link: &str| -> Vec<&urdf_rs::Joint> {
        robot
            .joints
            .iter()
            .filter(|j| j.parent.link == link)
            .collect()
    };
    {
        let mut reached: HashSet<&str> = HashSet::from([root]);
        let mut todo = vec![root];
        while let Some(l) = todo.pop() {
            for c in children_of(l) {
                if reached.insert(c.child.link.as_str()) {
                    todo.push(c.child.link.as_str());
                }
            }
        }
        let lost: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|n| !reached.contains(n))
            .collect();
        if !lost.is_empty() {
            return Err(invalid(
                "<robot>".into(),
                format!(
                    "links {} do not hang from the root `{root}` (a cycle of joints): the links \
                     must form a tree",
                    lost.join(", ")
                ),
            ));
        }
    }
    let mut base: Vec<(String, Option<Frame>)> = vec![(root.to_owned(), None)];
    let mut k = 0;
    while k < base.len() {
        let (link, frame) = base[k].clone();
        for c in children_of(&link) {
            if c.joint_type == urdf_rs::JointType::Fixed && c.name != j.name {
                base.push((
                    c.child.link.clone(),
                    Frame::compose(frame, &pose(&c.origin)),
                ));
            }
        }
        k += 1;
    }
    let Some(parent_frame) = base.iter().find(|(l, _)| *l == j.parent.link).map(|b| b.1) else {
        let mut moving = Vec::new();
        let mut at = j.parent.link.as_str();
        while let Some(pj) = parent_of.get(at) {
            if pj.joint_type != urdf_rs::JointType::Fixed {
                moving.push(format!("`{}` ({:?})", pj.name, pj.joint_type));
            }
            at = pj.parent.link.as_str();
        }
        return Err(invalid(
            jel,
            format!(
                "parent link `{}` moves (joint {} above it): the slide needs a fixed base, \
                 joined to the root `{root}` by fixed joints only",
                j.parent.link,
                moving.join(", ")
            ),
        ));
    };
    let base_names: Vec<String> = base.iter().map(|b| b.0.clone()).collect();

    // The carriage: the slide's child and every link fixed or locked to it, lumped.
    let mut carriage: Vec<(String, Option<Frame>)> = vec![(j.child.link.clone(), None)];
    let mut moving: Vec<String> = Vec::new();
    let mut k = 0;
    while k < carriage.len() {
        let (link, frame) = carriage[k].clone();
        for c in children_of(&link) {
            let locked = opts.lock.contains(&c.name);
            if c.joint_type == urdf_rs::JointType::Fixed || locked {
                if locked {
                    warnings.push(format!(
                        "joint `{}` ({:?}) is locked at 0 by [plant] lock: its links are lumped into the carriage",
                        c.name, c.joint_type
                    ));
                }
                carriage.push((
                    c.child.link.clone(),
                    Frame::compose(frame, &pose(&c.origin)),
                ));
            } else {
                moving.push(format!(
                    "`{}` ({:?}, child `{}`)",
                    c.name, c.joint_type, c.child.link
                ));
            }
        }
        k += 1;
    }
    if !moving.is_empty() {
        return Err(invalid(
            jel.clone(),
            format!(
                "the carriage carries moving joints {}: the testbed simulates one slide; weld \
                 them at their zero position with [plant] lock = [{}]",
                moving.join(", "),
                moving
                    .iter()
                    .map(|m| format!("\"{}\"", m.split('`').nth(1).unwrap_or("")))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    let carriage_names: Vec<String> = carriage.iter().map(|c| c.0.clone()).collect();
    // Everything else is a branch the slide does not carry.
    for o in &robot.joints {
        let known = base_names.contains(&o.child.link) || carriage_names.contains(&o.child.link);
        if !known {
            warnings.push(format!(
                "joint `{}` ({:?}, child `{}`) is not part of the slide or its base: ignored",
                o.name, o.joint_type, o.child.link
            ));
        }
    }
    let link_of = |name: &str| {
        robot
            .links
            .iter()
            .find(|l| l.name == name)
            .expect("checked above")
    };
    let slider = link_of(&j.child.link);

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
    finite_pose(&pose(&j.origin)).map_err(|p| invalid(format!("{jel}/<origin>"), p))?;
    let joint_origin =
        Frame::compose(parent_frame, &pose(&j.origin)).pose_or(&pose(&j.origin), parent_frame);
    let axis_base = joint_origin.rotate(axis);

    // Limits.
    let lim = &j.limit;
    let has_limit = extension.joints_with_limit.contains(&j.name);
    let (lower, upper, effort, velocity) = if !has_limit {
        warnings.push(format!(
            "{jel} has no <limit>: unlimited travel, effort capped at {MAX_EFFORT_N:e} N, no \
             velocity limit"
        ));
        (
            f64::NEG_INFINITY,
            f64::INFINITY,
            MAX_EFFORT_N,
            f64::INFINITY,
        )
    } else {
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
                format!(
                    "lower = {} m is above upper = {} m: that is Bullet's \"no limit\" \
                     convention, not URDF's; leave <limit> out (or give a wide range) for \
                     unlimited travel",
                    lim.lower, lim.upper
                ),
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
        if lim.effort == 0.0 {
            return Err(invalid(
                format!("{jel}/<limit>"),
                "effort = 0 N: some toolchains read 0 as \"unlimited\", URDF as an actuator \
                 that cannot push; give the actuator's force limit in N (> 0)"
                    .into(),
            ));
        }
        if !(lim.effort.is_finite() && lim.effort > 0.0 && lim.effort <= MAX_EFFORT_N) {
            return Err(invalid(
                format!("{jel}/<limit>"),
                format!(
                    "effort = {} N must be finite, > 0 and <= {MAX_EFFORT_N:e} N (beyond that \
                     the engine cannot integrate the force)",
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
        let v = if lim.velocity == 0.0 {
            warnings.push(format!(
                "{jel}/<limit> velocity = 0: read as no velocity limit"
            ));
            f64::INFINITY
        } else {
            lim.velocity
        };
        (lim.lower, lim.upper, lim.effort, v)
    };
    let dynamics = j.dynamics.as_ref();
    let damping = dynamics.map(|d| d.damping).unwrap_or(0.0);
    if !(damping.is_finite() && damping >= 0.0) {
        return Err(invalid(
            format!("{jel}/<dynamics>"),
            format!("damping = {damping} N*s/m must be finite and >= 0"),
        ));
    }
    let friction = dynamics.map(|d| d.friction).filter(|f| *f != 0.0);
    if let Some(f) = friction
        && !(f.is_finite() && f > 0.0)
    {
        return Err(invalid(
            format!("{jel}/<dynamics>"),
            format!("friction = {f} N must be finite and >= 0"),
        ));
    }

    // The carriage's inertia, every lumped link about the common centre of mass.
    let mut parts = Vec::new();
    for (name, frame) in &carriage {
        let l = link_of(name);
        let lel = format!("<link name=\"{}\">", l.name);
        let m = l.inertial.mass.value;
        if !(m.is_finite() && m >= 0.0) {
            return Err(invalid(
                format!("{lel}/<inertial>/<mass>"),
                format!("value = {m} kg must be finite and >= 0"),
            ));
        }
        let i = &l.inertial.inertia;
        let inertia = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
        if inertia.iter().any(|v| !v.is_finite()) || i.ixx < 0.0 || i.iyy < 0.0 || i.izz < 0.0 {
            return Err(invalid(
                format!("{lel}/<inertial>/<inertia>"),
                format!("{inertia:?} must be finite with ixx, iyy, izz >= 0"),
            ));
        }
        let origin = pose(&l.inertial.origin);
        finite_pose(&origin).map_err(|p| invalid(format!("{lel}/<inertial>/<origin>"), p))?;
        parts.push((
            m,
            Frame::compose(*frame, &origin),
            origin,
            inertia,
            frame.is_none(),
        ));
    }
    let mass: f64 = parts.iter().map(|p| p.0).sum();
    let slel = format!("<link name=\"{}\">", slider.name);
    if !(mass.is_finite() && mass > 0.0) {
        return Err(invalid(
            format!("{slel}/<inertial>/<mass>"),
            format!(
                "value = {mass} kg must be finite and > 0 (a link without <inertial> has mass 0)"
            ),
        ));
    }
    let (com, inertia) = lump(&parts, mass);

    let base_shapes = base
        .iter()
        .map(|(name, frame)| shapes_of(link_of(name), *frame, &file_buf))
        .collect::<Result<Vec<_>, _>>()?
        .concat();
    let carriage_shapes = carriage
        .iter()
        .map(|(name, frame)| shapes_of(link_of(name), *frame, &file_buf))
        .collect::<Result<Vec<_>, _>>()?
        .concat();
    let horizontal = axis_base[2].abs() <= 1e-9;
    let support = match opts.support {
        Some(s) => s,
        None if horizontal && !base_shapes.is_empty() && !carriage_shapes.is_empty() => {
            Support::Contact
        }
        None => Support::Joint,
    };
    if support == Support::Contact {
        if !horizontal {
            return Err(invalid(
                format!("{jel}/<axis>"),
                format!(
                    "the slide axis in the base frame is {axis_base:?}: a carriage resting on a \
                     rail needs a horizontal axis (z = 0); set [plant] support = \"joint\" for a \
                     joint that carries the weight"
                ),
            ));
        }
        for (what, shapes, link) in [
            ("the carriage", &carriage_shapes, &slider.name),
            ("the rail", &base_shapes, &j.parent.link),
        ] {
            if shapes.is_empty() {
                return Err(invalid(
                    format!("<link name=\"{link}\">/<collision>"),
                    format!(
                        "missing: {what} needs a <collision> (box, cylinder or sphere) for the \
                         contact; set [plant] support = \"joint\" if the joint carries the weight"
                    ),
                ));
            }
        }
    }

    Ok(SliderSpec {
        source: file_buf,
        robot_name: robot.name.clone(),
        joint_name: j.name.clone(),
        base_link: j.parent.link.clone(),
        base_links: base_names,
        base_shapes,
        slider_link: slider.name.clone(),
        carriage_links: carriage_names,
        carriage_shapes,
        mass_kg: mass,
        com_m: com,
        inertia,
        joint_origin,
        support,
        joint_friction_n: friction,
        has_limit,
        warnings,
        axis,
        lower_m: lower,
        upper_m: upper,
        effort_n: effort,
        velocity_m_s: velocity,
        damping_ns_m: damping,
        extension: extension.values,
    })
}

/// A rigid transform: rotation and translation.
#[derive(Clone, Copy, Debug)]
struct Frame {
    r: nalgebra::Matrix3<f64>,
    t: nalgebra::Vector3<f64>,
}

impl Frame {
    fn of(p: &PoseSpec) -> Self {
        let m = p.rotation();
        Self {
            r: nalgebra::Matrix3::new(
                m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
            ),
            t: nalgebra::Vector3::from(p.xyz),
        }
    }

    /// `parent ∘ p` (`None` is the identity, kept exact).
    fn compose(parent: Option<Frame>, p: &PoseSpec) -> Option<Frame> {
        let child = Frame::of(p);
        Some(match parent {
            None => child,
            Some(f) => Frame {
                r: f.r * child.r,
                t: f.r * child.t + f.t,
            },
        })
    }

    /// As a pose (rpy by the URDF convention).
    fn pose(&self) -> PoseSpec {
        let r = &self.r;
        let pitch = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
        let (roll, yaw) = if r[(2, 0)].abs() < 1.0 - 1e-12 {
            (r[(2, 1)].atan2(r[(2, 2)]), r[(1, 0)].atan2(r[(0, 0)]))
        } else {
            (0.0, (-r[(0, 1)]).atan2(r[(1, 1)]))
        };
        PoseSpec {
            xyz: [self.t[0], self.t[1], self.t[2]],
            rpy: [roll, pitch, yaw],
        }
    }
}

trait PoseOr {
    fn pose_or(self, raw: &PoseSpec, parent: Option<Frame>) -> PoseSpec;
}

impl PoseOr for Option<Frame> {
    /// The composed pose, or the raw one where nothing was composed (kept bit for bit).
    fn pose_or(self, raw: &PoseSpec, parent: Option<Frame>) -> PoseSpec {
        match (parent, self) {
            (None, _) | (_, None) => *raw,
            (Some(_), Some(f)) => f.pose(),
        }
    }
}

/// One link's inertial: `(mass, inertial frame in the slider frame, raw inertial origin,
/// inertia, is the slider link)`.
type InertialPart = (f64, Option<Frame>, PoseSpec, [f64; 6], bool);

/// The lumped centre of mass and inertia about it, in the slider link's frame.
fn lump(parts: &[InertialPart], mass: f64) -> ([f64; 3], [f64; 6]) {
    // One link with an unrotated inertial: its own values, bit for bit.
    if let [(_, _, origin, inertia, true)] = parts
        && origin.rpy == [0.0; 3]
    {
        return (origin.xyz, *inertia);
    }
    let frames: Vec<Frame> = parts
        .iter()
        .map(|p| p.1.unwrap_or(Frame::of(&PoseSpec::default())))
        .collect();
    let mut com = nalgebra::Vector3::zeros();
    for (p, f) in parts.iter().zip(&frames) {
        com += f.t * p.0;
    }
    com /= mass;
    let mut total = nalgebra::Matrix3::zeros();
    for (p, f) in parts.iter().zip(&frames) {
        let [xx, xy, xz, yy, yz, zz] = p.3;
        let i = nalgebra::Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        let d = f.t - com;
        total += f.r * i * f.r.transpose()
            + (nalgebra::Matrix3::identity() * d.dot(&d) - d * d.transpose()) * p.0;
    }
    (
        [com[0], com[1], com[2]],
        [
            total[(0, 0)],
            total[(0, 1)],
            total[(0, 2)],
            total[(1, 1)],
            total[(1, 2)],
            total[(2, 2)],
        ],
    )
}

/// A link's collision elements as primitives placed in the frame `frame` is the link's pose in.
fn shapes_of(
    link: &urdf_rs::Link,
    frame: Option<Frame>,
    file: &Path,
) -> Result<Vec<ShapeSpec>, UrdfError> {
    let el = format!("<link name=\"{}\">/<collision>", link.name);
    let invalid = |problem: String| UrdfError::Invalid {
        file: file.to_owned(),
        line: 0,
        element: el.clone(),
        problem,
    };
    let positive = |v: &[f64]| v.iter().all(|x| x.is_finite() && *x > 0.0);
    let mut out = Vec::new();
    for c in &link.collision {
        let geometry = match &c.geometry {
            urdf_rs::Geometry::Box { size } if positive(&size.0) => Geometry::Box(size.0),
            urdf_rs::Geometry::Cylinder { radius, length } if positive(&[*radius, *length]) => {
                Geometry::Cylinder {
                    radius_m: *radius,
                    length_m: *length,
                }
            }
            urdf_rs::Geometry::Sphere { radius } if positive(&[*radius]) => {
                Geometry::Sphere(*radius)
            }
            urdf_rs::Geometry::Mesh { filename, .. } => {
                return Err(invalid(format!(
                    "a <mesh filename=\"{filename}\"> cannot be a contact surface here: give the \
                     link a <box>, <cylinder> or <sphere> collision that bounds it"
                )));
            }
            urdf_rs::Geometry::Capsule { .. } => {
                return Err(invalid(
                    "<capsule> is not supported: use a <cylinder> or <sphere>".into(),
                ));
            }
            other => {
                return Err(invalid(format!(
                    "{other:?}: every size must be finite and > 0 m"
                )));
            }
        };
        let origin = pose(&c.origin);
        finite_pose(&origin).map_err(invalid)?;
        out.push(ShapeSpec {
            link: link.name.clone(),
            geometry,
            origin: Frame::compose(frame, &origin).pose_or(&origin, frame),
        });
    }
    Ok(out)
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

struct XmlFacts {
    values: SliderExtension,
    joints_with_limit: HashSet<String>,
    /// `(joint named by an extension element, element, line)`.
    ext_joints: Vec<(String, String, u32)>,
    /// One line per element skipped (not URDF's, not ours).
    warnings: Vec<String>,
    /// The byte ranges of the skipped elements (cut out before urdf-rs reads the text).
    skipped: Vec<std::ops::Range<usize>>,
    /// The line of each `<link name="…">` and `<joint name="…">`, by that text.
    lines: Vec<(String, u32)>,
}

/// Levenshtein distance, for telling a misspelt URDF element from an extension.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            cur.push(
                (prev[j] + usize::from(ca != *cb))
                    .min(prev[j + 1] + 1)
                    .min(cur[j] + 1),
            );
        }
        prev = cur;
    }
    prev[b.len()]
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
        // An attribute URDF does not have on this element is a typo (`uppr`, `rpyy`).
        if let Some(a) = n
            .attributes()
            .find(|a| a.namespace().is_none() && !attrs.iter().any(|(k, _, _)| *k == a.name()))
        {
            return Err(UrdfError::Attribute {
                file: file.to_owned(),
                line: line(n),
                element: tag.to_owned(),
                attribute: a.name().to_owned(),
                problem: format!(
                    "not an attribute of <{tag}>: allowed are {}",
                    attrs
                        .iter()
                        .map(|(k, _, _)| *k)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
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
            line: 0,
            element: format!("<{}>", root.tag_name().name()),
            problem: "the root element must be <robot>".into(),
        });
    }
    let mut facts = XmlFacts {
        values: SliderExtension::default(),
        joints_with_limit: HashSet::new(),
        ext_joints: Vec::new(),
        warnings: Vec::new(),
        skipped: Vec::new(),
        lines: Vec::new(),
    };
    let skip = |n: roxmltree::Node, facts: &mut XmlFacts| {
        let tag = match n.tag_name().namespace().and_then(|ns| n.lookup_prefix(ns)) {
            Some(prefix) => format!("{prefix}:{}", n.tag_name().name()),
            None => n.tag_name().name().to_owned(),
        };
        facts.warnings.push(format!(
            "skipped <{tag}> at line {}: not part of URDF (simulator, control or xacro markup)",
            line(n)
        ));
        facts.skipped.push(n.range());
    };
    let mut seen_ext = false;
    for n in root.children().filter(|n| n.is_element()) {
        let name = n.tag_name().name();
        if n.tag_name().namespace().is_some() {
            skip(n, &mut facts);
            continue;
        }
        if matches!(name, "link" | "joint")
            && let Some(id) = n.attribute("name")
        {
            facts
                .lines
                .push((format!("<{name} name=\"{id}\">"), line(n)));
        }
        match name {
            "link" => {
                for c in n.children().filter(|c| c.is_element()) {
                    if c.tag_name().namespace().is_some() {
                        skip(c, &mut facts);
                    } else if !LINK_CHILDREN.contains(&c.tag_name().name()) {
                        return Err(unknown(c, "link", LINK_CHILDREN));
                    }
                }
                // One level further: <inertial>, <visual>, <collision>, <geometry>.
                for d in n.descendants().filter(|d| d.is_element() && *d != n) {
                    let Some(parent) = d.parent_element() else {
                        continue;
                    };
                    let allowed: &[&str] = match parent.tag_name().name() {
                        "inertial" => &["origin", "mass", "inertia"],
                        "visual" => &["origin", "geometry", "material"],
                        "collision" => &["origin", "geometry"],
                        "geometry" => &["box", "cylinder", "sphere", "mesh", "capsule"],
                        _ => continue,
                    };
                    if parent.tag_name().namespace().is_none()
                        && d.tag_name().namespace().is_none()
                        && !allowed.contains(&d.tag_name().name())
                    {
                        return Err(unknown(d, parent.tag_name().name(), allowed));
                    }
                }
                check_attributes(n, file, &line)?;
            }
            "joint" => {
                for c in n.children().filter(|c| c.is_element()) {
                    if c.tag_name().namespace().is_some() {
                        skip(c, &mut facts);
                    } else if !JOINT_CHILDREN.contains(&c.tag_name().name()) {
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
                        line: 0,
                        element: format!("<ngpc_testbed> (line {})", line(n)),
                        problem: "given twice; merge them into one".into(),
                    });
                }
                seen_ext = true;
                read_extension(n, file, &line, &unknown, &mut facts)?;
            }
            "material" => {}
            // A near miss of one of URDF's elements (or ours) is a typo, not an extension.
            _ if ROBOT_CHILDREN.iter().any(|k| edit_distance(name, k) <= 2)
                && !ECOSYSTEM.contains(&name) =>
            {
                return Err(unknown(n, "robot", ROBOT_CHILDREN));
            }
            _ => skip(n, &mut facts),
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
                    line: 0,
                    element: format!("<ngpc_testbed>/<{tag}> (line {})", line(c)),
                    problem: format!("{attr} = \"{s}\" is not a number"),
                })?;
                if !(v.is_finite() && check(v)) {
                    return Err(UrdfError::Invalid {
                        file: file.to_owned(),
                        line: 0,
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
