//! The base's and the carriage's collision shapes, and what carries the carriage's weight.

use super::context::Context;
use super::error::UrdfError;
use super::frame::{Frame, finite_pose, pose};
use super::spec::{Geometry, ShapeSpec, Support};
use super::tree::{LinkTree, Placed};

/// The shapes of the rail and the carriage, and the support they allow.
pub(super) struct Contact {
    pub(super) base_shapes: Vec<ShapeSpec>,
    pub(super) carriage_shapes: Vec<ShapeSpec>,
    pub(super) support: Support,
}

/// The base's and the carriage's shapes, and the support: the `asked` one, or the contact for a
/// horizontal axis (`axis_base`, the slide axis in the base frame) with rail and carriage
/// collisions, the joint otherwise. A contact needs both and a horizontal axis.
pub(super) fn contact(
    tree: &LinkTree<'_>,
    base: &[Placed],
    carriage: &[Placed],
    j: &urdf_rs::Joint,
    axis_base: [f64; 3],
    asked: Option<Support>,
    cx: &Context<'_>,
) -> Result<Contact, UrdfError> {
    let shapes = |links: &[Placed]| -> Result<Vec<ShapeSpec>, UrdfError> {
        let per_link = links
            .iter()
            .map(|(name, frame)| shapes_of(tree.link(name), *frame, cx))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(per_link.concat())
    };
    let base_shapes = shapes(base)?;
    let carriage_shapes = shapes(carriage)?;
    let horizontal = axis_base[2].abs() <= 1e-9;
    let support = match asked {
        Some(s) => s,
        None if horizontal && !base_shapes.is_empty() && !carriage_shapes.is_empty() => {
            Support::Contact
        }
        None => Support::Joint,
    };
    // Where the scenario asked for the contact, the refusal names its `support` key too.
    let refuse = |element: String, problem: String| match asked {
        Some(_) => cx.asked("support", element, problem),
        None => cx.invalid(element, problem),
    };
    if support == Support::Contact {
        if !horizontal {
            return Err(refuse(
                format!("<joint name=\"{}\">/<axis>", j.name),
                format!(
                    "the slide axis in the base frame is {axis_base:?}: a carriage resting on a \
                     rail needs a horizontal axis (z = 0); set [plant] support = \"joint\" for a \
                     joint that carries the weight"
                ),
            ));
        }
        for (what, shapes, link) in [
            ("the carriage", &carriage_shapes, &j.child.link),
            ("the rail", &base_shapes, &j.parent.link),
        ] {
            if shapes.is_empty() {
                return Err(refuse(
                    format!("<link name=\"{link}\">/<collision>"),
                    format!(
                        "missing: {what} needs a <collision> (box, cylinder or sphere) for the \
                         contact; set [plant] support = \"joint\" if the joint carries the weight"
                    ),
                ));
            }
        }
    }
    Ok(Contact {
        base_shapes,
        carriage_shapes,
        support,
    })
}

/// A link's collision elements as primitives placed in the frame `frame` is the link's pose in.
fn shapes_of(
    link: &urdf_rs::Link,
    frame: Option<Frame>,
    cx: &Context<'_>,
) -> Result<Vec<ShapeSpec>, UrdfError> {
    let el = format!("<link name=\"{}\">/<collision>", link.name);
    let positive = |v: &[f64]| v.iter().all(|x| x.is_finite() && *x > 0.0);
    let mut out = Vec::new();
    for (i, c) in link.collision.iter().enumerate() {
        let invalid =
            |problem: String| cx.invalid_at(cx.collision_line(&link.name, i), el.clone(), problem);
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
            origin: Frame::place(frame, &origin),
        });
    }
    Ok(out)
}
