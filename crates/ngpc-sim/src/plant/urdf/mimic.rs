//! What moves with the carriage besides its own links: links whose joint mimics the slide,
//! and PyBullet's contact friction coefficient on the carriage or the rail.

use super::context::Context;
use super::error::UrdfError;
use super::spec::Support;
use super::tree::{LinkTree, Placed};
use super::xml::XmlFacts;
use crate::input::Num;

/// The links that mimic the slide, lumped.
pub(super) struct Mimics {
    /// Their names (each mimic joint's child and the links fixed to it).
    pub(super) links: Vec<String>,
    /// Their effective mass, Σ k²·m, in kg.
    pub(super) mass_kg: f64,
}

/// The prismatic joints on the base whose `<mimic joint>` is the slide `j`: each moves its
/// child (and every link fixed to it) k times as far as the carriage, so its kinetic energy is
/// ½·m·(k·v)² and the carriage carries it as an effective mass k²·m (a point mass at the
/// carriage's centre of mass: the slider's rotations are locked). A mimic joint elsewhere is a
/// branch the slide does not carry (warned by the caller).
pub(super) fn mimics(
    robot: &urdf_rs::Robot,
    tree: &LinkTree<'_>,
    j: &urdf_rs::Joint,
    base: &[Placed],
    warnings: &mut Vec<String>,
    cx: &Context<'_>,
) -> Result<Mimics, UrdfError> {
    let mut out = Mimics {
        links: Vec::new(),
        mass_kg: 0.0,
    };
    for o in &robot.joints {
        let Some(m) = o
            .mimic
            .as_ref()
            .filter(|m| m.joint == j.name && o.name != j.name)
        else {
            continue;
        };
        let on_base = base.iter().any(|(l, _)| *l == o.parent.link);
        // A mimic joint in `[plant] lock` is welded into the base (its child is there): it does
        // not move with the slide.
        let welded = base.iter().any(|(l, _)| *l == o.child.link);
        if o.joint_type != urdf_rs::JointType::Prismatic || !on_base || welded {
            continue;
        }
        let el = format!("<joint name=\"{}\">", o.name);
        let k = m.multiplier.unwrap_or(1.0);
        if !k.is_finite() {
            return Err(cx.invalid(
                format!("{el}/<mimic>"),
                format!("multiplier = {} must be finite", Num(k)),
            ));
        }
        let links = tree.closure(&o.child.link, |c| c.joint_type == urdf_rs::JointType::Fixed);
        let mut mass = 0.0;
        for (name, _) in &links {
            let v = tree.link(name).inertial.mass.value;
            if !(v.is_finite() && v >= 0.0) {
                return Err(cx.invalid(
                    format!("<link name=\"{name}\">/<inertial>/<mass>"),
                    format!("value = {} kg must be finite and >= 0", Num(v)),
                ));
            }
            mass += v;
        }
        let names: Vec<String> = links.into_iter().map(|l| l.0).collect();
        warnings.push(format!(
            "{}: joint `{}` mimics the slide `{}` with multiplier {}: its links {} ({} kg) move \
             with the carriage, lumped as k^2*m = {} kg of effective mass",
            cx.at(&el),
            o.name,
            j.name,
            Num(k),
            names.join(", "),
            Num(mass),
            Num(k * k * mass)
        ));
        out.mass_kg += k * k * mass;
        out.links.extend(names);
    }
    Ok(out)
}

/// The contact's friction coefficient from PyBullet's `<contact><lateral_friction>`: the
/// carriage's, else the rail's; where both give one, their product, as Bullet combines them.
/// Returned with where it came from; ignored (warned) where the joint carries the carriage.
pub(super) fn lateral_friction(
    facts: &XmlFacts,
    base: &[Placed],
    carriage: &[Placed],
    support: Support,
    warnings: &mut Vec<String>,
    cx: &Context<'_>,
) -> Option<(f64, String)> {
    let on = |links: &[Placed]| {
        facts
            .lateral_friction
            .iter()
            .find(|(l, _, _)| links.iter().any(|(c, _)| c == l))
            .cloned()
    };
    let (c, b) = (on(carriage), on(base));
    let at = |(l, _, line): &(String, f64, u32)| format!("`{l}` (line {line})");
    if support == Support::Joint {
        for given in c.iter().chain(&b) {
            warnings.push(format!(
                "{}:{}: <link name=\"{}\">/<contact>/<lateral_friction> ignored: the joint \
                 carries the carriage, there is no contact",
                cx.file.display(),
                given.2,
                given.0
            ));
        }
        return None;
    }
    match (c, b) {
        (Some(c), Some(b)) => Some((
            c.1 * b.1,
            format!(
                "the product of the carriage's {} and the rail's {}, as Bullet combines them",
                at(&c),
                at(&b)
            ),
        )),
        (Some(one), None) | (None, Some(one)) => Some((one.1, format!("link {}", at(&one)))),
        (None, None) => None,
    }
}
