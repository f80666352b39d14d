//! The carriage's mass, centre of mass and inertia: every lumped link's `<inertial>`, checked,
//! about the common centre of mass.

use super::context::Context;
use super::error::UrdfError;
use super::frame::{Frame, finite_pose, pose};
use super::spec::PoseSpec;
use super::tree::{LinkTree, Placed};
use crate::input::Num;

/// The lumped carriage, in the slider link's frame.
pub(super) struct Lumped {
    /// Mass in kg.
    pub(super) mass_kg: f64,
    /// Centre of mass in m.
    pub(super) com_m: [f64; 3],
    /// Inertia about the centre of mass, `[ixx, ixy, ixz, iyy, iyz, izz]` in kg·m².
    pub(super) inertia: [f64; 6],
}

/// One link's inertial.
struct Part {
    mass_kg: f64,
    /// The inertial frame in the slider link's frame (`None`: the slider link's own).
    frame: Option<Frame>,
    /// The raw `<inertial>/<origin>`.
    origin: PoseSpec,
    inertia: [f64; 6],
    /// Whether it is the slider link's.
    is_slider_link: bool,
}

/// The carriage's links lumped (`slider_link` names the first, for the message on a massless
/// carriage).
pub(super) fn lumped(
    tree: &LinkTree<'_>,
    carriage: &[Placed],
    slider_link: &str,
    cx: &Context<'_>,
) -> Result<Lumped, UrdfError> {
    let mut parts = Vec::new();
    for (name, frame) in carriage {
        parts.push(part(tree.link(name), *frame, cx)?);
    }
    let mass: f64 = parts.iter().map(|p| p.mass_kg).sum();
    if !(mass.is_finite() && mass > 0.0) {
        return Err(cx.invalid(
            format!("<link name=\"{slider_link}\">/<inertial>/<mass>"),
            format!(
                "value = {} kg must be finite and > 0 (a link without <inertial> has mass 0)",
                Num(mass)
            ),
        ));
    }
    let (com_m, inertia) = lump(&parts, mass);
    Ok(Lumped {
        mass_kg: mass,
        com_m,
        inertia,
    })
}

/// A link's `<inertial>`, checked, placed by `frame`.
fn part(l: &urdf_rs::Link, frame: Option<Frame>, cx: &Context<'_>) -> Result<Part, UrdfError> {
    let lel = format!("<link name=\"{}\">", l.name);
    let m = l.inertial.mass.value;
    if !(m.is_finite() && m >= 0.0) {
        return Err(cx.invalid(
            format!("{lel}/<inertial>/<mass>"),
            format!("value = {} kg must be finite and >= 0", Num(m)),
        ));
    }
    let i = &l.inertial.inertia;
    let inertia = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
    if inertia.iter().any(|v| !v.is_finite()) || i.ixx < 0.0 || i.iyy < 0.0 || i.izz < 0.0 {
        return Err(cx.invalid(
            format!("{lel}/<inertial>/<inertia>"),
            format!("{inertia:?} must be finite with ixx, iyy, izz >= 0"),
        ));
    }
    let origin = pose(&l.inertial.origin);
    finite_pose(&origin).map_err(|p| cx.invalid(format!("{lel}/<inertial>/<origin>"), p))?;
    Ok(Part {
        mass_kg: m,
        frame: Frame::compose(frame, &origin),
        origin,
        inertia,
        is_slider_link: frame.is_none(),
    })
}

/// The lumped centre of mass and inertia about it, in the slider link's frame (parallel axes).
fn lump(parts: &[Part], mass: f64) -> ([f64; 3], [f64; 6]) {
    // One link with an unrotated inertial: its own values, bit for bit.
    if let [p] = parts
        && p.is_slider_link
        && p.origin.rpy == [0.0; 3]
    {
        return (p.origin.xyz, p.inertia);
    }
    let frames: Vec<Frame> = parts
        .iter()
        .map(|p| p.frame.unwrap_or(Frame::of(&PoseSpec::default())))
        .collect();
    let mut com = nalgebra::Vector3::zeros();
    for (p, f) in parts.iter().zip(&frames) {
        com += f.t * p.mass_kg;
    }
    com /= mass;
    let mut total = nalgebra::Matrix3::zeros();
    for (p, f) in parts.iter().zip(&frames) {
        let [xx, xy, xz, yy, yz, zz] = p.inertia;
        let i = nalgebra::Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        let d = f.t - com;
        total += f.r * i * f.r.transpose()
            + (nalgebra::Matrix3::identity() * d.dot(&d) - d * d.transpose()) * p.mass_kg;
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
