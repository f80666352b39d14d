//! URDF text → a [`SliderSpec`]: small conversions over one link tree, in the order their
//! checks run (the first problem found is the one reported).

use std::collections::HashSet;
use std::path::Path;

use super::context::Context;
use super::error::UrdfError;
use super::frame::Frame;
use super::spec::{SliderSpec, Support};
use super::tree::{LinkTree, Placed};
use super::xml::{XmlFacts, check_xml, xml_depth};
use super::{collision, inertia, joint, mimic};

/// The largest URDF file, in bytes (8 MiB): exported robot descriptions with every link's
/// inertia and collision run to a few hundred kB; it bounds what reading costs.
pub const MAX_URDF_BYTES: u64 = 8 << 20;
/// The deepest element nesting a URDF may have (real files nest a handful deep).
pub const MAX_XML_DEPTH: usize = 64;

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

/// Validates URDF text with `opts`; `file` is used in messages.
pub fn parse_slider_with(
    text: &str,
    file: &Path,
    opts: &SliderOptions<'_>,
) -> Result<SliderSpec, UrdfError> {
    check_size(text, file)?;
    // As a file is read (`crate::input`): a leading byte-order mark is not part of the text.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut facts = check_xml(text, file)?;
    let robot = facts.robot.take().unwrap_or_else(|| urdf_rs::Robot {
        name: String::new(),
        version: None,
        links: Vec::new(),
        joints: Vec::new(),
        materials: Vec::new(),
    });
    let cx = Context {
        file,
        lines: &facts.lines,
        collision_lines: &facts.collision_lines,
    };
    check_names(&robot, &cx)?;
    let j = choose_joint(&robot, opts.joint, &cx)?;
    check_references(&robot, j, &facts, opts.lock, &cx)?;
    let mut warnings = facts.warnings.clone();

    let tree = LinkTree::new(&robot, &cx)?;
    let (base, parent_frame) = base_of(&tree, j, opts.lock, &mut warnings, &cx)?;
    let carriage = carriage_of(&tree, j, opts.lock, &mut warnings, &cx)?;
    let mimic = mimic::mimics(&robot, &tree, j, &base, &mut warnings, &cx)?;
    warn_unused_branches(&robot, &base, &carriage, &mimic.links, &mut warnings, &cx);
    let has_limit = facts.joints_with_limit.contains(&j.name);
    let slide = joint::slide(j, parent_frame, has_limit, &mut warnings, &cx)?;
    let lumped = inertia::lumped(&tree, &carriage, &j.child.link, &cx)?;
    let contact = collision::contact(
        &tree,
        &base,
        &carriage,
        j,
        slide.axis_base,
        opts.support,
        &mut warnings,
        &cx,
    )?;
    let lateral_friction = mimic::lateral_friction(
        &facts,
        &base,
        &carriage,
        contact.support,
        &mut warnings,
        &cx,
    );

    Ok(SliderSpec {
        source: file.to_owned(),
        robot_name: robot.name.clone(),
        joint_name: j.name.clone(),
        base_link: j.parent.link.clone(),
        base_links: base.into_iter().map(|b| b.0).collect(),
        base_shapes: contact.base_shapes,
        slider_link: j.child.link.clone(),
        carriage_links: carriage.into_iter().map(|c| c.0).collect(),
        carriage_shapes: contact.carriage_shapes,
        mass_kg: lumped.mass_kg + mimic.mass_kg,
        mimic_links: mimic.links,
        mimic_mass_kg: mimic.mass_kg,
        lateral_friction,
        com_m: lumped.com_m,
        inertia: lumped.inertia,
        joint_origin: slide.joint_origin,
        support: contact.support,
        joint_friction_n: slide.friction_n,
        has_limit: slide.has_limit,
        warnings,
        axis: slide.axis,
        lower_m: slide.lower_m,
        upper_m: slide.upper_m,
        effort_limit_n: slide.effort_limit_n,
        velocity_limit_m_s: slide.velocity_limit_m_s,
        damping_ns_m: slide.damping_ns_m,
        extension: facts.values,
    })
}

/// The guards before any parsing: the text's size and its nesting depth.
pub(super) fn check_size(text: &str, file: &Path) -> Result<(), UrdfError> {
    if text.len() as u64 > MAX_URDF_BYTES {
        let e = crate::input::InputError::TooLarge {
            file: file.to_owned(),
            what: "URDF",
            size: Some(text.len() as u64),
            max_bytes: MAX_URDF_BYTES,
        };
        return Err(UrdfError::Io {
            file: file.to_owned(),
            reason: e.reason(),
        });
    }
    let (depth, at) = xml_depth(text);
    if depth > MAX_XML_DEPTH {
        return Err(UrdfError::Xml {
            file: file.to_owned(),
            line: text[..at].matches('\n').count() as u32 + 1,
            reason: format!(
                "elements nested {depth} deep; a URDF may nest at most {MAX_XML_DEPTH} deep"
            ),
        });
    }
    Ok(())
}

/// `a, b, c` of the links' names.
fn link_names(robot: &urdf_rs::Robot) -> String {
    let names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    names.join(", ")
}

/// `a, b, c` of the joints' names.
pub(super) fn joint_names<'j>(joints: impl IntoIterator<Item = &'j urdf_rs::Joint>) -> String {
    let names: Vec<&str> = joints.into_iter().map(|j| j.name.as_str()).collect();
    names.join(", ")
}

/// Unique link and joint names, and every joint's parent and child an existing link (what
/// urdf-rs does not check), joint by joint in file order.
pub(super) fn check_names(robot: &urdf_rs::Robot, cx: &Context<'_>) -> Result<(), UrdfError> {
    // A second element of a name: the error is at its line, naming the first's.
    let again = |el: String, what: &str| {
        let mut at = cx.lines.iter().filter(|(k, _)| *k == el).map(|l| l.1);
        let (first, second) = (at.next().unwrap_or(0), at.next().unwrap_or(0));
        cx.invalid_at(
            second,
            el,
            format!("{what} names must be unique (the first is at line {first})"),
        )
    };
    let mut names = HashSet::new();
    for l in &robot.links {
        if !names.insert(l.name.as_str()) {
            return Err(again(format!("<link name=\"{}\">", l.name), "link"));
        }
    }
    let mut jnames = HashSet::new();
    for j in &robot.joints {
        if !jnames.insert(j.name.as_str()) {
            return Err(again(format!("<joint name=\"{}\">", j.name), "joint"));
        }
        for (role, link) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !names.contains(link.as_str()) {
                return Err(cx.invalid(
                    format!("<joint name=\"{}\">/<{role}>", j.name),
                    format!(
                        "link `{link}` does not exist (links: {})",
                        link_names(robot)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The slide: the joint named `name`, which must be prismatic, or else the only prismatic
/// joint.
fn choose_joint<'r>(
    robot: &'r urdf_rs::Robot,
    name: Option<&str>,
    cx: &Context<'_>,
) -> Result<&'r urdf_rs::Joint, UrdfError> {
    let prismatic: Vec<&urdf_rs::Joint> = robot
        .joints
        .iter()
        .filter(|j| j.joint_type == urdf_rs::JointType::Prismatic)
        .collect();
    let Some(name) = name else {
        return match prismatic.as_slice() {
            [j] => Ok(*j),
            [] => Err(cx.invalid(
                "<robot>".into(),
                "no prismatic joint: the slider needs a <joint type=\"prismatic\">".into(),
            )),
            many => Err(cx.invalid(
                "<robot>".into(),
                format!(
                    "{} prismatic joints ({}): name the slide with [plant] joint = \"{}\" in the \
                     scenario",
                    many.len(),
                    joint_names(many.iter().copied()),
                    many[0].name
                ),
            )),
        };
    };
    let j = robot
        .joints
        .iter()
        .find(|j| j.name == name)
        .ok_or_else(|| {
            cx.asked(
                "joint",
            format!("<joint name=\"{name}\">"),
            format!(
                "no such joint (joints: {}; set [plant] joint to one of the prismatic ones: {})",
                joint_names(&robot.joints),
                joint_names(prismatic.iter().copied())
            ),
        )
        })?;
    if j.joint_type != urdf_rs::JointType::Prismatic {
        return Err(cx.asked(
            "joint",
            format!("<joint name=\"{name}\">"),
            format!(
                "type is {:?}; the slider needs type=\"prismatic\"",
                j.joint_type
            ),
        ));
    }
    Ok(j)
}

/// The joints the extension element and `[plant] lock` name: the slide, and existing joints.
fn check_references(
    robot: &urdf_rs::Robot,
    j: &urdf_rs::Joint,
    facts: &XmlFacts,
    lock: &[String],
    cx: &Context<'_>,
) -> Result<(), UrdfError> {
    if let Some((name, tag, line)) = facts.ext_joints.iter().find(|(n, _, _)| *n != j.name) {
        return Err(cx.invalid_at(
            *line,
            format!("<ngpc_testbed>/<{tag}>"),
            format!("joint = \"{name}\" but the slider joint is `{}`", j.name),
        ));
    }
    for l in lock {
        if !robot.joints.iter().any(|o| o.name == *l) {
            return Err(cx.asked(
                "lock",
                format!("[plant] lock = \"{l}\""),
                format!("no such joint (joints: {})", joint_names(&robot.joints)),
            ));
        }
    }
    Ok(())
}

/// The base: the root and every link fixed or locked (`lock`) to it, with the slide's parent
/// among them (its frame in the root's is returned beside). A locked joint is welded at its
/// zero position, so an arm whose joints are all locked is a fixed base for the slide at its
/// end (a Panda's finger with the seven arm joints in `lock`).
fn base_of(
    tree: &LinkTree<'_>,
    j: &urdf_rs::Joint,
    lock: &[String],
    warnings: &mut Vec<String>,
    cx: &Context<'_>,
) -> Result<(Vec<Placed>, Option<Frame>), UrdfError> {
    let mut welded = Vec::new();
    let base = tree.closure(tree.root(), |c| {
        if c.name == j.name {
            return false;
        }
        let locked = c.joint_type != urdf_rs::JointType::Fixed && lock.contains(&c.name);
        if locked {
            welded.push(format!(
                "{}: joint `{}` ({:?}) is locked at 0 by [plant] lock: welded into the slide's \
                 fixed base",
                cx.at(&format!("<joint name=\"{}\">", c.name)),
                c.name,
                c.joint_type
            ));
        }
        c.joint_type == urdf_rs::JointType::Fixed || locked
    });
    let Some(parent_frame) = base.iter().find(|(l, _)| *l == j.parent.link).map(|b| b.1) else {
        let moving = tree.moving_above(&j.parent.link, lock);
        let locks: Vec<String> = moving
            .iter()
            .map(|m| format!("\"{}\"", m.split('`').nth(1).unwrap_or("")))
            .collect();
        return Err(cx.invalid(
            format!("<joint name=\"{}\">", j.name),
            format!(
                "parent link `{}` moves (joint {} above it): the slide needs a fixed base, \
                 joined to the root `{}` by fixed or locked joints only; weld them at their zero \
                 position with [plant] lock = [{}]",
                j.parent.link,
                moving.join(", "),
                tree.root(),
                locks.join(", ")
            ),
        ));
    };
    warnings.extend(welded);
    Ok((base, parent_frame))
}

/// The carriage: the slide's child and every link fixed or locked (`lock`) to it, lumped; a
/// moving joint under it is refused with the lock that would weld it.
fn carriage_of(
    tree: &LinkTree<'_>,
    j: &urdf_rs::Joint,
    lock: &[String],
    warnings: &mut Vec<String>,
    cx: &Context<'_>,
) -> Result<Vec<Placed>, UrdfError> {
    let mut moving: Vec<String> = Vec::new();
    let carriage = tree.closure(&j.child.link, |c| {
        let locked = lock.contains(&c.name);
        if locked {
            warnings.push(format!(
                "{}: joint `{}` ({:?}) is locked at 0 by [plant] lock: its links are lumped into \
                 the carriage",
                cx.at(&format!("<joint name=\"{}\">", c.name)),
                c.name,
                c.joint_type
            ));
        }
        let follow = c.joint_type == urdf_rs::JointType::Fixed || locked;
        if !follow {
            moving.push(format!(
                "`{}` ({:?}, child `{}`)",
                c.name, c.joint_type, c.child.link
            ));
        }
        follow
    });
    if moving.is_empty() {
        return Ok(carriage);
    }
    let locks: Vec<String> = moving
        .iter()
        .map(|m| format!("\"{}\"", m.split('`').nth(1).unwrap_or("")))
        .collect();
    Err(cx.invalid(
        format!("<joint name=\"{}\">", j.name),
        format!(
            "the carriage carries moving joints {}: the testbed simulates one slide; weld them at \
             their zero position with [plant] lock = [{}]",
            moving.join(", "),
            locks.join(", ")
        ),
    ))
}

/// A warning for each joint whose child is in neither the base, the carriage nor a link that
/// mimics it (`mimic`): a branch the slide does not carry.
fn warn_unused_branches(
    robot: &urdf_rs::Robot,
    base: &[Placed],
    carriage: &[Placed],
    mimic: &[String],
    warnings: &mut Vec<String>,
    cx: &Context<'_>,
) {
    let has = |links: &[Placed], name: &str| links.iter().any(|(l, _)| l == name);
    for o in &robot.joints {
        let carried = has(base, &o.child.link)
            || has(carriage, &o.child.link)
            || mimic.contains(&o.child.link);
        if !carried {
            warnings.push(format!(
                "{}: joint `{}` ({:?}, child `{}`) is not part of the slide or its base: ignored",
                cx.at(&format!("<joint name=\"{}\">", o.name)),
                o.name,
                o.joint_type,
                o.child.link
            ));
        }
    }
}
