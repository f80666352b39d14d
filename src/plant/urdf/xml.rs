//! The pass over the XML itself (roxmltree), before urdf-rs reads the text: element names and
//! their lines, `<limit>` presence, what to skip, and the testbed's extension element.

use std::collections::HashSet;
use std::path::Path;

use super::attributes::{BadAttribute, check_attributes};
use super::error::UrdfError;
use super::spec::SliderExtension;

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

/// What the XML pass found.
#[derive(Default)]
pub(super) struct XmlFacts {
    /// The `<ngpc_testbed>` values.
    pub(super) values: SliderExtension,
    /// The joints that have a `<limit>` (urdf-rs gives a joint without one zero limits).
    pub(super) joints_with_limit: HashSet<String>,
    /// `(joint named by an extension element, element, line)`.
    pub(super) ext_joints: Vec<(String, String, u32)>,
    /// One line per element skipped (not URDF's, not ours).
    pub(super) warnings: Vec<String>,
    /// The byte ranges of the skipped elements (cut out before urdf-rs reads the text).
    pub(super) skipped: Vec<std::ops::Range<usize>>,
    /// The line of each `<link name="…">` and `<joint name="…">`, by that text.
    pub(super) lines: Vec<(String, u32)>,
}

/// The parsed document and its file, for messages that name an element's line.
struct Doc<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    file: &'a Path,
}

impl Doc<'_, '_> {
    /// The line `n` starts on.
    fn line(&self, n: roxmltree::Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }

    /// `n` does not belong inside `<parent>`, where `allowed` may stand.
    fn unknown(&self, n: roxmltree::Node, parent: &str, allowed: &[&str]) -> UrdfError {
        UrdfError::UnknownElement {
            file: self.file.to_owned(),
            line: self.line(n),
            element: n.tag_name().name().to_owned(),
            parent: parent.to_owned(),
            allowed: allowed
                .iter()
                .map(|a| format!("<{a}>"))
                .collect::<Vec<_>>()
                .join(", "),
        }
    }

    /// A wrong attribute of one of URDF's own elements, with its line.
    fn bad_attribute(&self, b: BadAttribute) -> UrdfError {
        UrdfError::Attribute {
            file: self.file.to_owned(),
            line: self.line(b.element),
            element: b.element.tag_name().name().to_owned(),
            attribute: b.attribute,
            problem: b.problem,
        }
    }

    /// Skips `n` (not URDF's, not ours) with a warning.
    fn skip(&self, n: roxmltree::Node, facts: &mut XmlFacts) {
        let tag = match n.tag_name().namespace().and_then(|ns| n.lookup_prefix(ns)) {
            Some(prefix) => format!("{prefix}:{}", n.tag_name().name()),
            None => n.tag_name().name().to_owned(),
        };
        facts.warnings.push(format!(
            "skipped <{tag}> at line {}: not part of URDF (simulator, control or xacro markup)",
            self.line(n)
        ));
        facts.skipped.push(n.range());
    }

    /// The direct children of `n` may be `allowed` (namespaced ones are skipped).
    fn check_children(
        &self,
        n: roxmltree::Node,
        parent: &str,
        allowed: &[&str],
        facts: &mut XmlFacts,
    ) -> Result<(), UrdfError> {
        for c in n.children().filter(|c| c.is_element()) {
            if c.tag_name().namespace().is_some() {
                self.skip(c, facts);
            } else if !allowed.contains(&c.tag_name().name()) {
                return Err(self.unknown(c, parent, allowed));
            }
        }
        Ok(())
    }

    /// A `<link>`: its children, one level further (`<inertial>`, `<visual>`, `<collision>`,
    /// `<geometry>`), and its attributes.
    fn check_link(&self, n: roxmltree::Node, facts: &mut XmlFacts) -> Result<(), UrdfError> {
        self.check_children(n, "link", LINK_CHILDREN, facts)?;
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
                return Err(self.unknown(d, parent.tag_name().name(), allowed));
            }
        }
        check_attributes(n).map_err(|b| self.bad_attribute(b))
    }

    /// A `<joint>`: its children and attributes, and whether it has a `<limit>`.
    fn check_joint(&self, n: roxmltree::Node, facts: &mut XmlFacts) -> Result<(), UrdfError> {
        self.check_children(n, "joint", JOINT_CHILDREN, facts)?;
        check_attributes(n).map_err(|b| self.bad_attribute(b))?;
        if n.children().any(|c| c.has_tag_name("limit")) {
            facts
                .joints_with_limit
                .insert(n.attribute("name").unwrap_or_default().to_owned());
        }
        Ok(())
    }

    /// One child `n` of `<robot>`; `seen_ext` is whether an `<ngpc_testbed>` came before.
    fn check_robot_child(
        &self,
        n: roxmltree::Node,
        facts: &mut XmlFacts,
        seen_ext: &mut bool,
    ) -> Result<(), UrdfError> {
        let name = n.tag_name().name();
        if n.tag_name().namespace().is_some() {
            self.skip(n, facts);
            return Ok(());
        }
        if matches!(name, "link" | "joint")
            && let Some(id) = n.attribute("name")
        {
            facts
                .lines
                .push((format!("<{name} name=\"{id}\">"), self.line(n)));
        }
        match name {
            "link" => self.check_link(n, facts),
            "joint" => self.check_joint(n, facts),
            "ngpc_testbed" => {
                if *seen_ext {
                    return Err(UrdfError::Invalid {
                        file: self.file.to_owned(),
                        line: 0,
                        element: format!("<ngpc_testbed> (line {})", self.line(n)),
                        problem: "given twice; merge them into one".into(),
                    });
                }
                *seen_ext = true;
                self.read_extension(n, facts)
            }
            "material" => Ok(()),
            // A near miss of one of URDF's elements (or ours) is a typo, not an extension.
            _ if ROBOT_CHILDREN.iter().any(|k| edit_distance(name, k) <= 2)
                && !ECOSYSTEM.contains(&name) =>
            {
                Err(self.unknown(n, "robot", ROBOT_CHILDREN))
            }
            _ => {
                self.skip(n, facts);
                Ok(())
            }
        }
    }

    /// The `<ngpc_testbed>` element: its children, their attributes and values.
    fn read_extension(&self, ext: roxmltree::Node, facts: &mut XmlFacts) -> Result<(), UrdfError> {
        for c in ext.children().filter(|c| c.is_element()) {
            let tag = c.tag_name().name();
            let allowed: &[&str] = match tag {
                "cubic_spring" => &["joint", "f1", "f3"],
                "coulomb_friction" => &["level"],
                "actuator" => &["joint", "kt"],
                _ => return Err(self.unknown(c, "ngpc_testbed", EXT_CHILDREN)),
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
        let invalid = |problem: String| UrdfError::Invalid {
            file: self.file.to_owned(),
            line: 0,
            element: format!(
                "<ngpc_testbed>/<{}> (line {})",
                c.tag_name().name(),
                self.line(c)
            ),
            problem,
        };
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| invalid(format!("{attr} = \"{s}\" is not a number")))?;
        if !(v.is_finite() && check(v)) {
            return Err(invalid(format!(
                "{attr} = {} must be {what}",
                crate::input::Num(v)
            )));
        }
        Ok(Some(v))
    }
}

/// The second pass: element names, `<limit>` presence, and the extension element.
pub(super) fn check_xml(text: &str, file: &Path) -> Result<XmlFacts, UrdfError> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: 1 << 20,
    };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| UrdfError::Xml {
        file: file.to_owned(),
        reason: e.to_string(),
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(UrdfError::Invalid {
            file: file.to_owned(),
            line: 0,
            element: format!("<{}>", root.tag_name().name()),
            problem: "the root element must be <robot>".into(),
        });
    }
    let d = Doc { doc: &doc, file };
    let mut facts = XmlFacts::default();
    let mut seen_ext = false;
    for n in root.children().filter(|n| n.is_element()) {
        d.check_robot_child(n, &mut facts, &mut seen_ext)?;
    }
    Ok(facts)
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

/// The deepest element nesting of XML text, by a lexical scan that needs no stack (comments,
/// CDATA, declarations and quoted attribute values are skipped).
pub(super) fn xml_depth(text: &str) -> usize {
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
