//! URDF text → an [`ArmSpec`]: a fixed-base serial chain of controlled joints, with every link
//! that is welded (fixed joints) or held (locked joints) folded into the moving body it rides on.
//!
//! # What is read
//!
//! - **The base** is the root link (world-fixed), with every link fixed or locked to it; gravity
//!   is `[0, 0, −9.81]` m/s² in its frame (URDF's z up).
//! - **The controlled joints** ([`ArmOptions::joints`], base to tip) are revolute, continuous or
//!   prismatic joints on one path from the root. Without a list: every revolute, continuous or
//!   prismatic joint that is not locked on the path from the root to [`ArmOptions::tip`], or
//!   without a tip to the child of the deepest such joint (the one with the most of them above
//!   it, the first in file order on a tie). A controlled joint off that path is a branch and is
//!   refused by name.
//! - **Every other joint** is fixed (welded), locked ([`ArmOptions::locked`]: welded at its
//!   locked position; a joint that `<mimic>`s a locked joint is held where the mimic puts it),
//!   or refused by name: a joint that would move must be controlled or locked.
//!   Side branches (the fingers of a hand) are folded into the body they hang from when their
//!   joints are fixed or locked. The tip only chooses the path: what hangs below it is folded or
//!   refused like any other link.
//! - **A moving body** is the child link of a controlled joint with everything folded into it:
//!   its mass, centre of mass and inertia are the links' `<inertial>`s lumped about their common
//!   centre of mass (parallel axes, each inertia turned into the body's frame). A body of mass 0
//!   (a massless link between two joints) is allowed; a joint that carries no mass at all (no
//!   inertia about its axis) is refused, as the mass matrix would be singular.
//! - **The chain**: for each controlled joint, its origin in the previous moving body's frame
//!   (the base for the first), the welded transforms between composed; its unit axis; the
//!   lumped body it moves ([`Chain`]'s conventions).
//! - **Limits**: `<limit lower upper effort velocity>` (a `continuous` joint has no position
//!   limits); a controlled joint without `<limit>`, without `effort` or with `effort = 0` is
//!   refused (the input is clamped to ±effort); a velocity of 0 or none is no limit.
//!   `<dynamics damping friction>` give the viscous and Coulomb joint friction.
//! - **Visuals**: each link's `<visual>` elements, or its `<collision>` elements where it has no
//!   visual, as boxes, cylinders and spheres posed in the moving body's frame (a capsule is
//!   drawn as the cylinder around it). A `<mesh filename>` is resolved: `package://pkg/rest` as
//!   ROS tools do, against the URDF's folder and each folder above it (`<dir>/rest` where the
//!   folder is named `pkg`, else `<dir>/pkg/rest`), `file://` as a path, a relative name against
//!   the URDF's folder. It is drawn as a bounding primitive: the link's first primitive
//!   collision where it has one, else a box of the mesh's `scale` where it is stated, else a box
//!   with the link's mass and inertia, each side within [2 cm, 25 cm] (a 5 cm cube for a
//!   massless link). A mesh found keeps its
//!   path in [`ArmVisual::mesh`] (no warning unless it falls back to the inertia box); one not
//!   found is warned, naming the file, and keeps its name as written.

use std::collections::HashSet;
use std::path::Path;

use ngpc_core::rigid::{Chain, Joint, JointKind, MAX_DOF};
use urdf_rs::JointType;

use super::context::Context;
use super::error::UrdfError;
use super::frame::{Frame, finite_pose, pose};
use super::inertia;
use super::joint::MAX_EFFORT_N;
use super::slider::{MAX_URDF_BYTES, check_names, check_size, joint_names};
use super::tree::{LinkTree, Placed};
use super::xml::{XmlFacts, check_xml};
use crate::input::Num;
use crate::plant::arm::{ArmJoint, ArmSpec};
use crate::plant::engine::GRAVITY_M_S2;

/// How to read a serial chain out of a URDF.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ArmOptions {
    /// The controlled joints, base to tip; `None`: every revolute, continuous or prismatic
    /// joint not locked on the path from the root to the tip (or the deepest such joint).
    pub joints: Option<Vec<String>>,
    /// Joints held at a position (rad or m): welded there.
    pub locked: Vec<(String, f64)>,
    /// The link that ends the chain (chooses the path where `joints` is `None`).
    pub tip: Option<String>,
}

/// Reads and validates `path` into a chain with `opts`; returns it and the warnings (one line
/// each, `file:line: …`).
pub fn load_arm(path: &Path, opts: &ArmOptions) -> Result<(ArmSpec, Vec<String>), UrdfError> {
    let text =
        crate::input::read_text(path, "URDF", MAX_URDF_BYTES).map_err(|e| UrdfError::Io {
            file: path.to_owned(),
            reason: e.reason(),
        })?;
    parse_arm(&text, path, opts)
}

/// Validates URDF text into a chain with `opts`; `file` is used in messages and to resolve
/// mesh files.
pub fn parse_arm(
    text: &str,
    file: &Path,
    opts: &ArmOptions,
) -> Result<(ArmSpec, Vec<String>), UrdfError> {
    check_size(text, file)?;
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
    check_asked(&robot, opts, &cx)?;
    let mut warnings = facts.warnings.clone();
    let tree = LinkTree::new(&robot, &cx)?;
    let controlled = controlled_joints(&robot, &tree, opts, &cx)?;
    let walk = walk(&tree, &controlled, opts, &cx)?;

    let mut joints = Vec::new();
    let mut chain_joints = Vec::new();
    for (i, j) in controlled.iter().enumerate() {
        let aj = arm_joint(j, &facts, &cx)?;
        let axis = unit_axis(j, &cx)?;
        let body = lumped(&tree, &walk.bodies[i + 1], &j.child.link, &cx)?;
        let [xx, xy, xz, yy, yz, zz] = body.inertia;
        let o = &walk.origins[i];
        chain_joints.push(Joint {
            kind: aj.kind,
            origin_xyz: [o.t[0], o.t[1], o.t[2]],
            origin_rot: [0, 1, 2].map(|r| [0, 1, 2].map(|c| o.r[(r, c)])),
            axis,
            mass: body.mass_kg,
            com: body.com_m,
            inertia: [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]],
        });
        joints.push(aj);
    }
    let chain = Chain::new(&chain_joints, [0.0, 0.0, -GRAVITY_M_S2])
        .map_err(|e| cx.invalid("<robot>".into(), e.to_string()))?;
    check_moves_something(&chain, &controlled, &joints, &cx)?;
    let visuals = visuals(&tree, &walk.bodies, &cx, &mut warnings)?;
    warnings.extend(unphysical_inertias(&tree, &walk.bodies, &cx));
    let mut locked = opts.locked.clone();
    locked.sort_by_key(|(n, _)| robot.joints.iter().position(|j| j.name == *n));
    Ok((
        ArmSpec {
            name: robot.name.clone(),
            chain,
            chain_joints,
            joints,
            locked,
            visuals,
        },
        warnings,
    ))
}

/// Relative slack of the physical checks of an inertia (rounding in a file's printed digits).
const INERTIA_SLACK: f64 = 1e-6;

/// A warning for each moving link whose `<inertia>` no rigid body has: a principal moment < 0
/// (not positive semi-definite), or one larger than the sum of the other two (the triangle
/// inequality every mass distribution keeps, since I₁ + I₂ − I₃ = 2∫x₃² dm ≥ 0). The
/// dynamics use the values as written (the chain's M(q) may still be positive definite); a
/// singular M(q) is refused where it is found.
fn unphysical_inertias(
    tree: &LinkTree<'_>,
    bodies: &[Vec<Placed>],
    cx: &Context<'_>,
) -> Vec<String> {
    let mut out = Vec::new();
    // The base (bodies[0]) does not move.
    for (name, _) in bodies.iter().skip(1).flatten() {
        let i = &tree.link(name).inertial.inertia;
        let m = nalgebra::Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        if !m.iter().all(|v| v.is_finite()) || m.iter().all(|v| *v == 0.0) {
            continue;
        }
        let mut p: Vec<f64> = m.symmetric_eigenvalues().iter().copied().collect();
        p.sort_by(f64::total_cmp);
        let slack = INERTIA_SLACK * p[2].abs();
        let why = if p[0] < -slack {
            Some("a principal moment is negative (the tensor is not positive semi-definite)")
        } else if p[2] > p[0] + p[1] + slack {
            Some(
                "the largest principal moment exceeds the sum of the other two (the triangle inequality I1 + I2 >= I3 every mass distribution keeps)",
            )
        } else {
            None
        };
        if let Some(why) = why {
            out.push(format!(
                "{}:{}: <link name=\"{name}\">/<inertial>/<inertia>: principal moments {}, {}, {} \
                 kg·m²: {why}; no rigid body has this inertia, and the dynamics use it as written",
                cx.file.display(),
                cx.line_of(&format!("<link name=\"{name}\">")),
                Num(p[0]),
                Num(p[1]),
                Num(p[2])
            ));
        }
    }
    out
}

/// A body's links lumped (see `inertia::lumped`); a body whose links all have mass 0 (a
/// massless link between two joints, as some files model a two-axis wrist) is a body of mass 0
/// and inertia 0 rather than an error: [`check_moves_something`] refuses a joint that carries
/// nothing.
fn lumped(
    tree: &LinkTree<'_>,
    links: &[Placed],
    first: &str,
    cx: &Context<'_>,
) -> Result<inertia::Lumped, UrdfError> {
    match inertia::lumped(tree, links, first, cx) {
        Err(_)
            if links
                .iter()
                .all(|(l, _)| tree.link(l).inertial.mass.value == 0.0) =>
        {
            Ok(inertia::Lumped {
                mass_kg: 0.0,
                com_m: [0.0; 3],
                inertia: [0.0; 6],
            })
        }
        other => other,
    }
}

/// Every controlled joint moves some mass: M(q)'s diagonal is > 0 at the middle of the joints'
/// ranges (0 for a continuous joint), else the joint carries no mass (no inertia about its
/// axis) and M(q) is singular; refused naming the joint.
fn check_moves_something(
    chain: &Chain,
    controlled: &[&urdf_rs::Joint],
    joints: &[ArmJoint],
    cx: &Context<'_>,
) -> Result<(), UrdfError> {
    let q: Vec<f64> = joints
        .iter()
        .map(|j| j.limits.map_or(0.0, |[lo, hi]| 0.5 * (lo + hi)))
        .collect();
    let m = chain.mass_matrix(&q);
    for (i, j) in controlled.iter().enumerate() {
        if m[i][i].is_nan() || m[i][i] <= 1e-12 {
            return Err(cx.invalid(
                format!("<joint name=\"{}\">", j.name),
                format!(
                    "moves nothing: the links it carries (from `{}` on) have no mass{}, so the \
                     arm's mass matrix is singular; give them their <inertial>",
                    j.child.link,
                    if joints[i].kind == JointKind::Revolute {
                        " or inertia about its axis"
                    } else {
                        ""
                    }
                ),
            ));
        }
    }
    Ok(())
}

/// Whether a joint type moves with one coordinate (what can be controlled or locked).
fn one_dof(t: &JointType) -> bool {
    matches!(
        t,
        JointType::Revolute | JointType::Continuous | JointType::Prismatic
    )
}

/// ` (did you mean `x`?)` for the name in `names` nearest to `name`, if one is close.
fn did_you_mean<'a>(name: &str, names: impl IntoIterator<Item = &'a str>) -> String {
    names
        .into_iter()
        .map(|n| (strsim::levenshtein(name, n), n))
        .filter(|(d, n)| *d <= 2.max(n.len() / 4))
        .min_by_key(|(d, _)| *d)
        .map_or(String::new(), |(_, n)| format!(" (did you mean `{n}`?)"))
}

/// The joints and the link the options name exist and fit what they are asked for.
fn check_asked(
    robot: &urdf_rs::Robot,
    opts: &ArmOptions,
    cx: &Context<'_>,
) -> Result<(), UrdfError> {
    let find = |key: &'static str, name: &str| {
        robot.joints.iter().find(|j| j.name == name).ok_or_else(|| {
            cx.asked(
                key,
                format!("<joint name=\"{name}\">"),
                format!(
                    "no such joint{} (joints: {})",
                    did_you_mean(name, robot.joints.iter().map(|j| j.name.as_str())),
                    joint_names(&robot.joints)
                ),
            )
        })
    };
    let mut seen = HashSet::new();
    for name in opts.joints.iter().flatten() {
        let j = find("joints", name)?;
        if !seen.insert(name.as_str()) {
            return Err(cx.asked(
                "joints",
                format!("<joint name=\"{name}\">"),
                "named twice among the controlled joints".into(),
            ));
        }
        if !one_dof(&j.joint_type) {
            return Err(cx.asked(
                "joints",
                format!("<joint name=\"{name}\">"),
                format!(
                    "type is {}: a controlled joint is revolute, continuous or prismatic",
                    urdf_type(&j.joint_type)
                ),
            ));
        }
        if opts.locked.iter().any(|(l, _)| l == name) {
            return Err(cx.asked(
                "joints",
                format!("<joint name=\"{name}\">"),
                "is both controlled and locked: give it one role".into(),
            ));
        }
    }
    let mut seen = HashSet::new();
    for (name, value) in &opts.locked {
        let j = find("lock", name)?;
        let el = format!("<joint name=\"{name}\">");
        if !seen.insert(name.as_str()) {
            return Err(cx.asked("lock", el, "locked twice".into()));
        }
        if !one_dof(&j.joint_type) {
            return Err(cx.asked(
                "lock",
                el,
                format!(
                    "type is {}: only a revolute, continuous or prismatic joint can be locked \
                     at a position",
                    urdf_type(&j.joint_type)
                ),
            ));
        }
        if !value.is_finite() {
            return Err(cx.asked(
                "lock",
                el,
                format!("position {} must be finite", Num(*value)),
            ));
        }
        let lim = &j.limit;
        if j.joint_type != JointType::Continuous
            && lim.lower <= lim.upper
            && (lim.lower != 0.0 || lim.upper != 0.0)
            && !(lim.lower <= *value && *value <= lim.upper)
        {
            return Err(cx.asked(
                "lock",
                el,
                format!(
                    "position {} is outside its <limit> [{}, {}]",
                    Num(*value),
                    Num(lim.lower),
                    Num(lim.upper)
                ),
            ));
        }
    }
    if let Some(tip) = &opts.tip
        && !robot.links.iter().any(|l| l.name == *tip)
    {
        return Err(cx.asked(
            "tip",
            format!("<link name=\"{tip}\">"),
            format!(
                "no such link{}",
                did_you_mean(tip, robot.links.iter().map(|l| l.name.as_str()))
            ),
        ));
    }
    Ok(())
}

/// The joints from the root down to `link`, root first.
fn path_to<'r>(tree: &LinkTree<'r>, link: &str) -> Vec<&'r urdf_rs::Joint> {
    let mut out = Vec::new();
    let mut at = link.to_owned();
    while let Some(j) = tree.parent_joint(&at) {
        out.push(j);
        at = j.parent.link.clone();
    }
    out.reverse();
    out
}

/// Every revolute, continuous or prismatic joint not held (locked, or mimicking a locked
/// joint) on the path from the root to the tip, or without a tip to the child of the deepest such joint (the first in file order of
/// those with the most such joints above them).
fn default_joints<'r>(
    robot: &'r urdf_rs::Robot,
    tree: &LinkTree<'r>,
    opts: &ArmOptions,
) -> Vec<&'r urdf_rs::Joint> {
    let controllable = |j: &urdf_rs::Joint| one_dof(&j.joint_type) && held_at(j, opts).is_none();
    let end = match &opts.tip {
        Some(t) => Some(t.clone()),
        None => robot
            .joints
            .iter()
            .filter(|j| controllable(j))
            .map(|j| {
                let n = path_to(tree, &j.child.link)
                    .iter()
                    .filter(|p| controllable(p))
                    .count();
                (n, j)
            })
            .fold(
                None,
                |best: Option<(usize, &urdf_rs::Joint)>, (n, j)| match best {
                    Some((b, _)) if b >= n => best,
                    _ => Some((n, j)),
                },
            )
            .map(|(_, j)| j.child.link.clone()),
    };
    end.map(|e| {
        path_to(tree, &e)
            .into_iter()
            .filter(|j| controllable(j))
            .collect()
    })
    .unwrap_or_default()
}

/// The controlled joints, base to tip (see the module's documentation).
fn controlled_joints<'r>(
    robot: &'r urdf_rs::Robot,
    tree: &LinkTree<'r>,
    opts: &ArmOptions,
    cx: &Context<'_>,
) -> Result<Vec<&'r urdf_rs::Joint>, UrdfError> {
    let chosen: Vec<&urdf_rs::Joint> = match &opts.joints {
        Some(names) => names
            .iter()
            .map(|n| robot.joints.iter().find(|j| j.name == *n).expect("checked"))
            .collect(),
        None => default_joints(robot, tree, opts),
    };
    if chosen.is_empty() {
        return Err(cx.invalid(
            "<robot>".into(),
            match &opts.tip {
                Some(t) => format!(
                    "no revolute, continuous or prismatic joint that is not locked between the \
                     root `{}` and the tip `{t}`: an arm needs at least one controlled joint",
                    tree.root()
                ),
                None => "no revolute, continuous or prismatic joint that is not locked: an arm \
                         needs at least one controlled joint"
                    .into(),
            },
        ));
    }
    // A controlled joint that mimics another controlled one would be coupled to it; the laws
    // control every joint on its own, so the coupling is refused rather than dropped.
    if let Some((j, m)) = chosen.iter().find_map(|j| {
        let m = j.mimic.as_ref()?;
        chosen.iter().any(|c| c.name == m.joint).then_some((j, m))
    }) {
        return Err(cx.invalid(
            format!("<joint name=\"{}\">/<mimic>", j.name),
            format!(
                "joint `{}` mimics `{}`, which is controlled too: the testbed controls every \
                 joint on its own and does not couple two of them; lock `{}` (it then follows \
                 `{}` only if that one is locked too), or drop its <mimic>",
                j.name, m.joint, j.name, m.joint
            ),
        ));
    }
    if chosen.len() > MAX_DOF {
        let names: Vec<&str> = chosen.iter().map(|j| j.name.as_str()).collect();
        return Err(cx.invalid(
            "<robot>".into(),
            format!(
                "{} controlled joints ({}): a chain has at most {MAX_DOF}; lock the others",
                chosen.len(),
                names.join(", ")
            ),
        ));
    }
    // One path from the root: each joint lies above the next.
    for w in chosen.windows(2) {
        let (a, b) = (w[0], w[1]);
        let above_b = path_to(tree, &b.child.link);
        if above_b.iter().any(|j| j.name == a.name) {
            continue;
        }
        let (which, problem) = if path_to(tree, &a.child.link)
            .iter()
            .any(|j| j.name == b.name)
        {
            (
                a,
                format!(
                    "comes before `{}` among the controlled joints but lies below it: name them \
                     base to tip",
                    b.name
                ),
            )
        } else {
            (
                b,
                format!(
                    "is not on the path from the root `{}` through `{}` (a branch): the \
                     controlled joints must lie on one path (a serial chain)",
                    tree.root(),
                    a.name
                ),
            )
        };
        return Err(cx.asked(
            "joints",
            format!("<joint name=\"{}\">", which.name),
            problem,
        ));
    }
    if let Some(tip) = &opts.tip {
        let last = chosen.last().expect("non-empty");
        if !path_to(tree, tip).iter().any(|j| j.name == last.name) {
            return Err(cx.asked(
                "tip",
                format!("<link name=\"{tip}\">"),
                format!(
                    "does not hang below the last controlled joint `{}`: the tip ends the chain",
                    last.name
                ),
            ));
        }
    }
    Ok(chosen)
}

/// The links of each body (0: the base, `i + 1`: controlled joint `i`'s child) with their
/// frames in the body's, and each controlled joint's origin in its parent body's frame.
struct Walk {
    bodies: Vec<Vec<Placed>>,
    origins: Vec<Frame>,
}

/// `a ∘ b` (`None`: the identity).
fn then(a: Option<Frame>, b: Frame) -> Frame {
    match a {
        None => b,
        Some(a) => Frame {
            r: a.r * b.r,
            t: a.r * b.t + a.t,
        },
    }
}

/// The joint's motion at `q` along or about its unit `axis`.
fn motion(kind: &JointType, axis: [f64; 3], q: f64) -> Frame {
    let a = nalgebra::Vector3::from(axis);
    match kind {
        JointType::Prismatic => Frame {
            r: nalgebra::Matrix3::identity(),
            t: a * q,
        },
        _ => Frame {
            r: *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(a), q).matrix(),
            t: nalgebra::Vector3::zeros(),
        },
    }
}

/// Walks the tree from the root, putting each link in the body it rides on.
fn walk(
    tree: &LinkTree<'_>,
    controlled: &[&urdf_rs::Joint],
    opts: &ArmOptions,
    cx: &Context<'_>,
) -> Result<Walk, UrdfError> {
    let mut bodies: Vec<Vec<Placed>> = vec![Vec::new(); controlled.len() + 1];
    let mut origins: Vec<Option<Frame>> = vec![None; controlled.len()];
    // (link, body, frame in the body's).
    let mut todo: Vec<(String, usize, Option<Frame>)> = vec![(tree.root().to_owned(), 0, None)];
    let mut k = 0;
    while k < todo.len() {
        let (link, body, frame) = todo[k].clone();
        k += 1;
        bodies[body].push((link.clone(), frame));
        for c in tree.children(&link) {
            let jel = format!("<joint name=\"{}\">", c.name);
            let origin = pose(&c.origin);
            finite_pose(&origin).map_err(|p| cx.invalid(format!("{jel}/<origin>"), p))?;
            let at = Frame::compose(frame, &origin).expect("compose gives a frame");
            if let Some(i) = controlled.iter().position(|j| j.name == c.name) {
                if body != i {
                    // Another moving joint stands between: refused where it is met.
                    return Err(cx.invalid(
                        jel,
                        format!(
                            "its parent link `{link}` rides on {}: the controlled joints must \
                             follow each other down one path",
                            if body == 0 {
                                "the base".to_owned()
                            } else {
                                format!("joint `{}`", controlled[body - 1].name)
                            }
                        ),
                    ));
                }
                origins[i] = Some(at);
                todo.push((c.child.link.clone(), i + 1, None));
            } else if c.joint_type == JointType::Fixed {
                todo.push((c.child.link.clone(), body, Some(at)));
            } else if let Some(q) = held_at(c, opts) {
                let axis = unit_axis(c, cx)?;
                let q = &q;
                let moved = then(Some(at), motion(&c.joint_type, axis, *q));
                todo.push((c.child.link.clone(), body, Some(moved)));
            } else if !one_dof(&c.joint_type) {
                return Err(cx.invalid(
                    jel,
                    format!(
                        "joint `{}` is {}: an arm is a fixed-base serial chain of revolute, \
                         continuous, prismatic and fixed joints (a {} joint can be neither \
                         controlled nor locked here; make it fixed, or take it out)",
                        c.name,
                        urdf_type(&c.joint_type),
                        urdf_type(&c.joint_type)
                    ),
                ));
            } else {
                return Err(cx.invalid(
                    jel,
                    format!(
                        "joint `{}` ({}, child `{}`) would move: control it (name it among the \
                         controlled joints) or lock it at a position",
                        c.name,
                        urdf_type(&c.joint_type),
                        c.child.link
                    ),
                ));
            }
        }
    }
    Ok(Walk {
        bodies,
        origins: origins
            .into_iter()
            .map(|o| o.expect("every controlled joint is on the path"))
            .collect(),
    })
}

/// A joint type as URDF spells it.
fn urdf_type(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

/// Where a joint is held: its locked position, or for a one-coordinate joint that mimics a
/// locked joint (`<mimic joint multiplier offset>`, a second finger) the leader's position
/// times the multiplier (default 1) plus the offset (default 0).
fn held_at(j: &urdf_rs::Joint, opts: &ArmOptions) -> Option<f64> {
    let locked = |name: &str| opts.locked.iter().find(|(l, _)| l == name).map(|l| l.1);
    locked(&j.name).or_else(|| {
        let m = j.mimic.as_ref().filter(|_| one_dof(&j.joint_type))?;
        Some(locked(&m.joint)? * m.multiplier.unwrap_or(1.0) + m.offset.unwrap_or(0.0))
    })
}

/// The joint's axis, checked finite and non-zero, normalised.
fn unit_axis(j: &urdf_rs::Joint, cx: &Context<'_>) -> Result<[f64; 3], UrdfError> {
    let a = j.axis.xyz.0;
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if !(norm.is_finite() && norm > 1e-9) {
        return Err(cx.invalid(
            format!("<joint name=\"{}\">/<axis>", j.name),
            format!("xyz = {a:?} must be a finite non-zero vector"),
        ));
    }
    Ok(if norm == 1.0 { a } else { a.map(|v| v / norm) })
}

/// A controlled joint's limits and dynamics, checked.
fn arm_joint(
    j: &urdf_rs::Joint,
    facts: &XmlFacts,
    cx: &Context<'_>,
) -> Result<ArmJoint, UrdfError> {
    let jel = format!("<joint name=\"{}\">", j.name);
    let (kind, unit, effort_unit) = match j.joint_type {
        JointType::Prismatic => (JointKind::Prismatic, "m", "N"),
        _ => (JointKind::Revolute, "rad", "N*m"),
    };
    let lel = format!("{jel}/<limit>");
    if !facts.joints_with_limit.contains(&j.name) {
        return Err(cx.invalid(
            lel,
            format!(
                "missing: a controlled joint needs <limit effort=\"…\" velocity=\"…\"> (and lower, \
                 upper unless it is continuous); the input is clamped to ±effort ({effort_unit})"
            ),
        ));
    }
    let lim = &j.limit;
    if facts.joints_without_effort.contains(&j.name) {
        return Err(cx.invalid(
            lel,
            format!(
                "effort missing: the input is clamped to ±effort; give the actuator's limit in \
                 {effort_unit} (> 0)"
            ),
        ));
    }
    if lim.effort == 0.0 {
        return Err(cx.invalid(
            lel,
            format!(
                "effort = 0: the input is clamped to ±effort, so 0 would leave the joint \
                 uncontrollable; give the actuator's limit in {effort_unit} (> 0)"
            ),
        ));
    }
    if !(lim.effort.is_finite() && lim.effort > 0.0 && lim.effort <= MAX_EFFORT_N) {
        return Err(cx.invalid(
            lel,
            format!(
                "effort = {} {effort_unit} must be finite, > 0 and <= {MAX_EFFORT_N:e}",
                Num(lim.effort)
            ),
        ));
    }
    let limits = if j.joint_type == JointType::Continuous {
        None
    } else {
        if !(lim.lower.is_finite() && lim.upper.is_finite() && lim.lower < lim.upper) {
            return Err(cx.invalid(
                lel,
                format!(
                    "lower = {} and upper = {} {unit} must be finite with lower < upper (a joint \
                     without travel is a fixed joint; a joint without limits is continuous)",
                    Num(lim.lower),
                    Num(lim.upper)
                ),
            ));
        }
        Some([lim.lower, lim.upper])
    };
    if lim.velocity.is_nan() || lim.velocity < 0.0 {
        return Err(cx.invalid(
            lel,
            format!("velocity = {} {unit}/s must be >= 0", Num(lim.velocity)),
        ));
    }
    let velocity = if lim.velocity == 0.0 {
        f64::INFINITY
    } else {
        lim.velocity
    };
    let d = j.dynamics.as_ref();
    let (damping, friction) = (d.map_or(0.0, |d| d.damping), d.map_or(0.0, |d| d.friction));
    for (what, v) in [("damping", damping), ("friction", friction)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(cx.invalid(
                format!("{jel}/<dynamics>"),
                format!("{what} = {} must be finite and >= 0", Num(v)),
            ));
        }
    }
    Ok(ArmJoint {
        name: j.name.clone(),
        link: j.child.link.clone(),
        kind,
        limits,
        effort: lim.effort,
        velocity,
        damping,
        friction,
    })
}

mod visual;

use visual::visuals;
pub use visual::{MAX_BOX_M, MIN_BOX_M};

#[cfg(test)]
mod tests;
