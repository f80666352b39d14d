//! The attributes of URDF's own elements, checked against one table: a malformed value or a
//! missing required attribute is an error naming the element, the attribute and the line; an
//! attribute URDF does not have is a warning (urdfdom ignores it), unless it is a near miss of
//! one that is missing (`efort` for `effort`), which is a typo that would lose a value.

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

/// Whether an attribute must be given.
#[derive(Clone, Copy, PartialEq)]
enum Need {
    /// URDF requires it, and nothing stands in for it.
    Required,
    /// URDF has a default.
    Optional,
    /// URDF (urdfdom) requires it, Drake and PyBullet read it as what the text says: it is read
    /// so, with a warning.
    Defaulted(&'static str),
}

/// An attribute's name, kind and need.
type AttrSpec = (&'static str, Attr, Need);

const N1: Attr = Attr::Numbers(1);
const JOINT_TYPES: &[&str] = &[
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];
const ZERO_INERTIA: Need = Need::Defaulted("0 kg*m^2, as Drake and PyBullet read it");

/// URDF's own elements and their attributes.
const URDF_ATTRS: &[(&str, &[AttrSpec])] = &[
    (
        "robot",
        &[
            ("name", Attr::Text, Need::Optional),
            ("version", Attr::Text, Need::Optional),
        ],
    ),
    ("link", &[("name", Attr::Text, Need::Required)]),
    (
        "joint",
        &[
            ("name", Attr::Text, Need::Required),
            ("type", Attr::Word(JOINT_TYPES), Need::Required),
        ],
    ),
    (
        "origin",
        &[
            ("xyz", Attr::Numbers(3), Need::Optional),
            ("rpy", Attr::Numbers(3), Need::Optional),
            ("quat_xyzw", Attr::Numbers(4), Need::Optional),
        ],
    ),
    ("parent", &[("link", Attr::Text, Need::Required)]),
    ("child", &[("link", Attr::Text, Need::Required)]),
    ("axis", &[("xyz", Attr::Numbers(3), Need::Optional)]),
    (
        "limit",
        &[
            ("lower", N1, Need::Optional),
            ("upper", N1, Need::Optional),
            (
                "effort",
                N1,
                Need::Defaulted("capped at 1e6 N, as for a joint without <limit>"),
            ),
            ("velocity", N1, Need::Defaulted("no velocity limit")),
            ("acceleration", N1, Need::Optional),
            ("deceleration", N1, Need::Optional),
            ("jerk", N1, Need::Optional),
        ],
    ),
    (
        "dynamics",
        &[
            ("damping", N1, Need::Optional),
            ("friction", N1, Need::Optional),
        ],
    ),
    ("mass", &[("value", N1, Need::Required)]),
    (
        "inertia",
        &[
            ("ixx", N1, ZERO_INERTIA),
            ("ixy", N1, ZERO_INERTIA),
            ("ixz", N1, ZERO_INERTIA),
            ("iyy", N1, ZERO_INERTIA),
            ("iyz", N1, ZERO_INERTIA),
            ("izz", N1, ZERO_INERTIA),
        ],
    ),
    ("inertial", &[]),
    ("visual", &[("name", Attr::Text, Need::Optional)]),
    ("collision", &[("name", Attr::Text, Need::Optional)]),
    ("geometry", &[]),
    ("box", &[("size", Attr::Numbers(3), Need::Required)]),
    (
        "cylinder",
        &[
            ("radius", N1, Need::Required),
            ("length", N1, Need::Required),
        ],
    ),
    (
        "capsule",
        &[
            ("radius", N1, Need::Required),
            ("length", N1, Need::Required),
        ],
    ),
    ("sphere", &[("radius", N1, Need::Required)]),
    (
        "mesh",
        &[
            ("filename", Attr::Text, Need::Required),
            ("scale", Attr::Numbers(3), Need::Optional),
        ],
    ),
    ("material", &[("name", Attr::Text, Need::Optional)]),
    ("color", &[("rgba", Attr::Numbers(4), Need::Required)]),
    ("texture", &[("filename", Attr::Text, Need::Required)]),
    (
        "calibration",
        &[
            ("rising", N1, Need::Optional),
            ("falling", N1, Need::Optional),
            ("reference_position", N1, Need::Optional),
        ],
    ),
    (
        "mimic",
        &[
            ("joint", Attr::Text, Need::Required),
            ("multiplier", N1, Need::Optional),
            ("offset", N1, Need::Optional),
        ],
    ),
    (
        "safety_controller",
        &[
            ("soft_lower_limit", N1, Need::Optional),
            ("soft_upper_limit", N1, Need::Optional),
            ("k_position", N1, Need::Optional),
            ("k_velocity", N1, Need::Optional),
        ],
    ),
    // PyBullet's <contact> inside <link>: what is read of it.
    ("contact", &[]),
    ("lateral_friction", &[("value", N1, Need::Required)]),
];

/// An attribute of one of URDF's own elements that is wrong: which attribute, and what is
/// wrong and what is allowed.
pub(super) struct BadAttribute {
    pub(super) attribute: String,
    pub(super) problem: String,
}

/// Checks the attributes of the URDF element `n` (not its children): the warnings it gives
/// (unknown attributes, defaulted ones), or the first error.
pub(super) fn check_attributes(n: roxmltree::Node) -> Result<Vec<String>, BadAttribute> {
    let tag = n.tag_name().name();
    let Some((_, attrs)) = URDF_ATTRS.iter().find(|(t, _)| *t == tag) else {
        return Ok(Vec::new());
    };
    let bad = |attribute: &str, problem: String| BadAttribute {
        attribute: attribute.to_owned(),
        problem,
    };
    let names: Vec<&str> = attrs.iter().map(|(k, _, _)| *k).collect();
    let allowed = if names.is_empty() {
        "none".to_owned()
    } else {
        names.join(", ")
    };
    let missing: Vec<(&str, Need)> = attrs
        .iter()
        .filter(|(k, _, _)| n.attribute(*k).is_none())
        .map(|(k, _, need)| (*k, *need))
        .collect();
    let mut notes = Vec::new();
    for a in n.attributes() {
        if let Some(ns) = a.namespace() {
            let prefix = n.lookup_prefix(ns).unwrap_or("?");
            notes.push(format!(
                "<{tag}> attribute `{prefix}:{}`: an extension attribute, ignored",
                a.name()
            ));
            continue;
        }
        if names.contains(&a.name()) {
            continue;
        }
        let near = missing
            .iter()
            .find(|(k, _)| strsim::levenshtein(a.name(), k) <= 2);
        match near {
            Some((k, need)) if *need != Need::Optional => {
                return Err(bad(
                    a.name(),
                    format!(
                        "not an attribute of <{tag}>, and `{k}` is missing: a typo of `{k}`? \
                         (allowed are {allowed})"
                    ),
                ));
            }
            Some((k, _)) => notes.push(format!(
                "<{tag}> attribute `{}`: not URDF's, ignored (did you mean `{k}`? allowed are \
                 {allowed})",
                a.name()
            )),
            None => notes.push(format!(
                "<{tag}> attribute `{}`: not URDF's, ignored (allowed are {allowed})",
                a.name()
            )),
        }
    }
    for &(name, kind, need) in *attrs {
        match (n.attribute(name), need) {
            (Some(v), _) => check_value(v, kind).map_err(|p| bad(name, p))?,
            (None, Need::Required) => return Err(bad(name, "missing (URDF requires it)".into())),
            (None, Need::Defaulted(what)) => notes.push(format!(
                "<{tag}> attribute `{name}` missing: read as {what}"
            )),
            (None, Need::Optional) => {}
        }
    }
    Ok(notes)
}

/// What is wrong with the value `v` of an attribute of kind `kind`, if anything.
fn check_value(v: &str, kind: Attr) -> Result<(), String> {
    let shown: String = v.chars().take(40).collect();
    match kind {
        Attr::Text => Ok(()),
        Attr::Word(words) if !words.contains(&v) => {
            Err(format!("\"{shown}\" is not one of {}", words.join(", ")))
        }
        Attr::Word(_) => Ok(()),
        Attr::Numbers(count) => {
            let parts: Vec<&str> = v.split_whitespace().collect();
            if let Some(b) = parts.iter().find(|p| p.parse::<f64>().is_err()) {
                let b: String = b.chars().take(40).collect();
                return Err(format!("\"{b}\" is not a number"));
            }
            if parts.len() != count {
                return Err(format!(
                    "\"{shown}\" has {} number(s); it needs {count}",
                    parts.len()
                ));
            }
            Ok(())
        }
    }
}
