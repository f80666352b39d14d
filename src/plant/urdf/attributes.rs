//! The attributes of URDF's own elements: urdf-rs names neither the element, the attribute nor
//! the line when one is wrong, so they are checked here first, against one table.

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

/// An attribute's name, kind and whether URDF requires it.
type AttrSpec = (&'static str, Attr, bool);

/// URDF's own elements and their attributes.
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

/// An attribute of one of URDF's own elements that is wrong: on which element, which
/// attribute, and what is wrong and what is allowed.
pub(super) struct BadAttribute<'a, 'input> {
    pub(super) element: roxmltree::Node<'a, 'input>,
    pub(super) attribute: String,
    pub(super) problem: String,
}

/// Checks the attributes of URDF's own elements in and under `top` (a `<link>` or `<joint>`).
pub(super) fn check_attributes<'a, 'input>(
    top: roxmltree::Node<'a, 'input>,
) -> Result<(), BadAttribute<'a, 'input>> {
    for n in top.descendants().filter(|n| n.is_element()) {
        let tag = n.tag_name().name();
        let Some((_, attrs)) = URDF_ATTRS.iter().find(|(t, _)| *t == tag) else {
            continue;
        };
        let bad = |attribute: &str, problem: String| BadAttribute {
            element: n,
            attribute: attribute.to_owned(),
            problem,
        };
        // An attribute URDF does not have on this element is a typo (`uppr`, `rpyy`).
        if let Some(a) = n
            .attributes()
            .find(|a| a.namespace().is_none() && !attrs.iter().any(|(k, _, _)| *k == a.name()))
        {
            let names: Vec<&str> = attrs.iter().map(|(k, _, _)| *k).collect();
            return Err(bad(
                a.name(),
                format!(
                    "not an attribute of <{tag}>: allowed are {}",
                    names.join(", ")
                ),
            ));
        }
        for &(name, kind, required) in *attrs {
            match n.attribute(name) {
                Some(v) => check_value(v, kind).map_err(|p| bad(name, p))?,
                None if required => return Err(bad(name, "missing (URDF requires it)".into())),
                None => {}
            }
        }
    }
    Ok(())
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
