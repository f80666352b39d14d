//! The pass over the XML itself (roxmltree): every element and attribute is checked with its
//! line, the robot is read into urdf-rs's types here (`build`), so no message of urdf-rs's or
//! serde's can reach the user, and what is skipped is warned with file and line.
//!
//! Namespaces: an unprefixed element is URDF's whatever the default namespace (Drake's
//! `<robot xmlns="http://drake.mit.edu">`); a prefixed one (`<drake:joint_damping>`,
//! `<xacro:property>`) is an extension element, skipped with a warning wherever it stands.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use super::attributes::check_attributes;
use super::error::UrdfError;
use super::spec::SliderExtension;

/// Where each of URDF's elements may stand: a parent and the children it may have. PyBullet's
/// `<contact>` inside `<link>` is read too.
const PLACES: &[(&str, &[&str])] = &[
    ("robot", &["link", "joint", "material", "ngpc_testbed"]),
    ("link", &["inertial", "visual", "collision", "contact"]),
    ("inertial", &["origin", "mass", "inertia"]),
    ("visual", &["origin", "geometry", "material"]),
    ("collision", &["origin", "geometry"]),
    (
        "geometry",
        &["box", "cylinder", "sphere", "mesh", "capsule"],
    ),
    ("material", &["color", "texture"]),
    (
        "joint",
        &[
            "origin",
            "parent",
            "child",
            "axis",
            "limit",
            "dynamics",
            "calibration",
            "mimic",
            "safety_controller",
        ],
    ),
    (
        "contact",
        &[
            "lateral_friction",
            "rolling_friction",
            "spinning_friction",
            "stiffness",
            "damping",
            "restitution",
            "contact_cfm",
            "contact_erp",
            "friction_anchor",
            "inertia_scaling",
        ],
    ),
];
/// Children that may stand several times in their parent (everything may under `<robot>`).
const REPEATED: &[&str] = &["visual", "collision", "contact"];
/// Elements of the ecosystem under `<robot>` whose names are close to URDF's own.
const ECOSYSTEM: &[&str] = &["contact", "plugin", "sensor", "limits"];
const EXT_CHILDREN: &[&str] = &["cubic_spring", "coulomb_friction", "actuator"];

/// What the XML pass found.
#[derive(Default)]
pub(super) struct XmlFacts {
    /// The robot, read.
    pub(super) robot: Option<urdf_rs::Robot>,
    /// The `<ngpc_testbed>` values.
    pub(super) values: SliderExtension,
    /// The joints that have a `<limit>` (a joint without one has zero limits in the robot).
    pub(super) joints_with_limit: HashSet<String>,
    /// The joints whose `<limit>` has no `effort` (read as [`MAX_EFFORT_N`](super::MAX_EFFORT_N)).
    pub(super) joints_without_effort: HashSet<String>,
    /// `(joint named by an extension element, element, line)`.
    pub(super) ext_joints: Vec<(String, String, u32)>,
    /// One line per element or attribute skipped or assumed, each `file:line: …`.
    pub(super) warnings: Vec<String>,
    /// The line of `<robot>` (key `<robot>`) and of each `<link name="…">` and
    /// `<joint name="…">`, by that text.
    pub(super) lines: Vec<(String, u32)>,
    /// The line of each `<collision>`, by link, in order.
    pub(super) collision_lines: HashMap<String, Vec<u32>>,
    /// PyBullet's `<contact><lateral_friction value>`: `(link, μ, line)`.
    pub(super) lateral_friction: Vec<(String, f64, u32)>,
}

/// The parsed document and its file, for messages that name an element's line.
pub(super) struct Doc<'a, 'input> {
    pub(super) doc: &'a roxmltree::Document<'input>,
    pub(super) file: &'a Path,
    /// `<robot version>`, `(major, minor)` (1.0 where absent or malformed, as urdfdom).
    pub(super) version: (u32, u32),
}

impl<'a, 'input> Doc<'a, 'input> {
    /// The line `n` starts on.
    pub(super) fn line(&self, n: roxmltree::Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }

    /// `file:line` of `n`.
    pub(super) fn at(&self, n: roxmltree::Node) -> String {
        format!("{}:{}", self.file.display(), self.line(n))
    }

    /// The element's name as written, with its prefix (`xacro:property`).
    fn qname(&self, n: roxmltree::Node<'a, 'input>) -> &'a str {
        let text = &self.doc.input_text()[n.range()];
        text.get(1..)
            .unwrap_or("")
            .split(|c: char| c.is_whitespace() || c == '>' || c == '/')
            .next()
            .unwrap_or("")
    }

    /// A warning at `n`'s line.
    pub(super) fn warn(
        &self,
        n: roxmltree::Node,
        facts: &mut XmlFacts,
        msg: impl std::fmt::Display,
    ) {
        facts.warnings.push(format!("{}: {msg}", self.at(n)));
    }

    /// A structural or value error at `n`'s line.
    pub(super) fn invalid(
        &self,
        n: roxmltree::Node,
        element: String,
        problem: String,
    ) -> UrdfError {
        UrdfError::Invalid {
            file: self.file.to_owned(),
            line: self.line(n),
            element,
            problem,
        }
    }

    /// Checks `n`'s attributes; unknown or defaulted ones are warned.
    pub(super) fn attrs(&self, n: roxmltree::Node, facts: &mut XmlFacts) -> Result<(), UrdfError> {
        let notes = check_attributes(n).map_err(|b| UrdfError::Attribute {
            file: self.file.to_owned(),
            line: self.line(n),
            element: n.tag_name().name().to_owned(),
            attribute: b.attribute,
            problem: b.problem,
        })?;
        for note in notes {
            self.warn(n, facts, note);
        }
        Ok(())
    }

    /// The children of the URDF element `n` that URDF reads there; the rest is skipped with a
    /// warning — an extension element, one of URDF's in the wrong place, anything unknown —
    /// except a near miss of a name allowed there, which is a typo (an error), and a second
    /// one of a child URDF reads once.
    pub(super) fn children(
        &self,
        n: roxmltree::Node<'a, 'input>,
        facts: &mut XmlFacts,
    ) -> Result<Vec<roxmltree::Node<'a, 'input>>, UrdfError> {
        let tag = n.tag_name().name();
        let allowed = PLACES
            .iter()
            .find(|(p, _)| *p == tag)
            .map_or(&[][..], |p| p.1);
        let mut out: Vec<roxmltree::Node> = Vec::new();
        for c in n.children().filter(|c| c.is_element()) {
            let name = c.tag_name().name();
            if self.qname(c).contains(':') {
                let q = self.qname(c);
                self.warn(
                    c,
                    facts,
                    format!("<{q}> skipped: an extension element (namespace prefix), not URDF's"),
                );
                continue;
            }
            if allowed.contains(&name) {
                let once = tag != "robot" && !REPEATED.contains(&name);
                if let Some(first) = out.iter().find(|o| once && o.tag_name().name() == name) {
                    return Err(self.invalid(
                        c,
                        format!("<{tag}>/<{name}>"),
                        format!(
                            "given twice (first at line {}); URDF reads one",
                            self.line(*first)
                        ),
                    ));
                }
                out.push(c);
                continue;
            }
            self.not_read_here(c, tag, allowed, facts)?;
        }
        Ok(out)
    }

    /// The element `c` stands inside `<tag>`, which does not read it: a typo of an `allowed`
    /// name is an error, anything else a warning.
    fn not_read_here(
        &self,
        c: roxmltree::Node,
        tag: &str,
        allowed: &[&str],
        facts: &mut XmlFacts,
    ) -> Result<(), UrdfError> {
        let name = c.tag_name().name();
        let homes: Vec<String> = PLACES
            .iter()
            .filter(|(_, kids)| kids.contains(&name))
            .map(|(p, _)| format!("<{p}>"))
            .collect();
        let ecosystem = tag == "robot" && ECOSYSTEM.contains(&name);
        if homes.is_empty()
            && !ecosystem
            && allowed.iter().any(|k| strsim::levenshtein(name, k) <= 2)
        {
            return Err(UrdfError::UnknownElement {
                file: self.file.to_owned(),
                line: self.line(c),
                element: name.to_owned(),
                parent: tag.to_owned(),
                allowed: allowed
                    .iter()
                    .map(|a| format!("<{a}>"))
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let why = if !homes.is_empty() {
            format!(
                "URDF reads it inside {}, not inside <{tag}>",
                homes.join(" or ")
            )
        } else if tag == "robot" {
            match name {
                "gazebo" => "Gazebo's simulator markup, not URDF's".to_owned(),
                "transmission" | "ros2_control" => {
                    "control markup (ROS); the testbed's actuator is the joint's force".to_owned()
                }
                _ => "not part of URDF (simulator, control or toolbox markup)".to_owned(),
            }
        } else {
            format!("not an element of URDF's <{tag}>")
        };
        self.warn(c, facts, format!("<{name}> inside <{tag}> skipped: {why}"));
        Ok(())
    }

    /// A URDF element without children of its own: its attributes, and warnings for whatever
    /// stands inside it.
    pub(super) fn leaf(
        &self,
        n: roxmltree::Node<'a, 'input>,
        facts: &mut XmlFacts,
    ) -> Result<(), UrdfError> {
        self.attrs(n, facts)?;
        self.children(n, facts).map(|_| ())
    }

    /// The `<ngpc_testbed>` element: its children, their attributes and values.
    fn read_extension(&self, ext: roxmltree::Node, facts: &mut XmlFacts) -> Result<(), UrdfError> {
        for c in ext.children().filter(|c| c.is_element()) {
            let tag = c.tag_name().name();
            let allowed: &[&str] = match tag {
                "cubic_spring" => &["joint", "f1", "f3"],
                "coulomb_friction" => &["level"],
                "actuator" => &["joint", "kt"],
                _ => {
                    return Err(UrdfError::UnknownElement {
                        file: self.file.to_owned(),
                        line: self.line(c),
                        element: self.qname(c).to_owned(),
                        parent: "ngpc_testbed".into(),
                        allowed: EXT_CHILDREN
                            .iter()
                            .map(|a| format!("<{a}>"))
                            .collect::<Vec<_>>()
                            .join(", "),
                    });
                }
            };
            if let Some(a) = c.attributes().find(|a| !allowed.contains(&a.name())) {
                return Err(UrdfError::UnknownAttribute {
                    file: self.file.to_owned(),
                    line: self.line(c),
                    element: tag.to_owned(),
                    attribute: a.name().to_owned(),
                    allowed: allowed.join(", "),
                });
            }
            if let Some(jn) = c.attribute("joint") {
                facts
                    .ext_joints
                    .push((jn.to_owned(), tag.to_owned(), self.line(c)));
            }
            let num = |attr, check, what| self.ext_number(c, attr, check, what);
            let out = &mut facts.values;
            match tag {
                "cubic_spring" => {
                    out.f1_n_m = num("f1", |v| v >= 0.0, "finite and >= 0 (N/m)")?;
                    out.f3_n_m3 = num("f3", |v| v >= 0.0, "finite and >= 0 (N/m^3)")?;
                }
                "coulomb_friction" => {
                    out.coulomb_n = num("level", |v| v >= 0.0, "finite and >= 0 (N)")?
                }
                "actuator" => {
                    out.kt_n_per_u =
                        num("kt", |v| v != 0.0, "finite and non-zero (N per unit of u)")?
                }
                _ => unreachable!(),
            }
        }
        Ok(())
    }

    /// The number `attr` of the extension element `c`, if given: finite and `check`ed (`what`
    /// says what it must be).
    fn ext_number(
        &self,
        c: roxmltree::Node,
        attr: &str,
        check: fn(f64) -> bool,
        what: &str,
    ) -> Result<Option<f64>, UrdfError> {
        let Some(s) = c.attribute(attr) else {
            return Ok(None);
        };
        let element = format!("<ngpc_testbed>/<{}>", c.tag_name().name());
        let v: f64 = s.trim().parse().map_err(|_| {
            self.invalid(
                c,
                element.clone(),
                format!("{attr} = \"{s}\" is not a number"),
            )
        })?;
        if !(v.is_finite() && check(v)) {
            return Err(self.invalid(
                c,
                element,
                format!("{attr} = {} must be {what}", crate::input::Num(v)),
            ));
        }
        Ok(Some(v))
    }

    /// One child `n` of `<robot>` that URDF (or the testbed) reads; `seen_ext` is whether an
    /// `<ngpc_testbed>` came before.
    fn robot_child(
        &self,
        n: roxmltree::Node<'a, 'input>,
        robot: &mut urdf_rs::Robot,
        facts: &mut XmlFacts,
        seen_ext: &mut bool,
    ) -> Result<(), UrdfError> {
        let name = n.tag_name().name();
        if matches!(name, "link" | "joint")
            && let Some(id) = n.attribute("name")
        {
            facts
                .lines
                .push((format!("<{name} name=\"{id}\">"), self.line(n)));
        }
        match name {
            "link" => robot.links.push(self.link(n, facts)?),
            "joint" => robot.joints.push(self.joint(n, facts)?),
            "material" => robot.materials.push(self.material(n, facts)?),
            _ => {
                if *seen_ext {
                    return Err(self.invalid(
                        n,
                        "<ngpc_testbed>".into(),
                        "given twice; merge them into one".into(),
                    ));
                }
                *seen_ext = true;
                self.read_extension(n, facts)?;
            }
        }
        Ok(())
    }
}

/// The XML pass: the robot, read and checked, and what else the file says.
pub(super) fn check_xml(text: &str, file: &Path) -> Result<XmlFacts, UrdfError> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: 1 << 20,
    };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| UrdfError::Xml {
        file: file.to_owned(),
        line: e.pos().row,
        reason: e.to_string(),
    })?;
    let root = doc.root_element();
    let mut d = Doc {
        doc: &doc,
        file,
        version: (1, 0),
    };
    if root.tag_name().name() != "robot" {
        return Err(d.invalid(
            root,
            format!("<{}>", d.qname(root)),
            "the root element must be <robot>".into(),
        ));
    }
    let mut facts = XmlFacts::default();
    d.attrs(root, &mut facts)?;
    d.version = root
        .attribute("version")
        .and_then(|v| {
            let (major, minor) = v.trim().split_once('.')?;
            Some((major.parse().ok()?, minor.parse().ok()?))
        })
        .unwrap_or((1, 0));
    facts.lines.push(("<robot>".into(), d.line(root)));
    let mut robot = urdf_rs::Robot {
        name: root.attribute("name").unwrap_or_default().to_owned(),
        version: root.attribute("version").map(str::to_owned),
        links: Vec::new(),
        joints: Vec::new(),
        materials: Vec::new(),
    };
    let mut seen_ext = false;
    for n in d.children(root, &mut facts)? {
        d.robot_child(n, &mut robot, &mut facts, &mut seen_ext)?;
    }
    facts.robot = Some(robot);
    // In the file's order (the robot's own children are checked before the links are read).
    let prefix = file.display().to_string().len() + 1;
    facts.warnings.sort_by_key(|w| {
        w.get(prefix..)
            .and_then(|r| r.split(':').next())
            .and_then(|n| n.parse::<u32>().ok())
            .unwrap_or(0)
    });
    Ok(facts)
}

/// The deepest element nesting of XML text and the byte offset of the first element that
/// reaches it, by a lexical scan that needs no stack (comments, CDATA, declarations and quoted
/// attribute values are skipped).
pub(super) fn xml_depth(text: &str) -> (usize, usize) {
    let b = text.as_bytes();
    let find = |from: usize, pat: &[u8]| -> usize {
        b[from..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map_or(b.len(), |p| from + p + pat.len())
    };
    let (mut i, mut depth, mut max, mut at) = (0usize, 0usize, 0usize, 0usize);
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
                if depth > max {
                    max = depth;
                    at = i;
                }
            }
            i = j + 1;
        }
    }
    (max, at)
}
