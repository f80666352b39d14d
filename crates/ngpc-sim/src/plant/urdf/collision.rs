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

/// A collision left out of the contact: a mesh (the testbed loads no mesh file) or a capsule.
struct Skipped {
    /// The link it belongs to.
    link: String,
    /// Whether that link is a contact surface (the slide's parent or child).
    surface: bool,
    /// The line of its `<collision>`.
    line: u32,
    /// Why it cannot be a contact surface (for the refusal where it would be one).
    refusal: String,
    /// What it is, for the warning.
    what: String,
}

/// The base's and the carriage's shapes, and the support: the `asked` one, or the contact for a
/// horizontal axis (`axis_base`, the slide axis in the base frame) with primitive rail and
/// carriage collisions, the joint otherwise. A contact needs both and a horizontal axis.
///
/// Only the contact surfaces must be primitives: the collisions of the slide's parent link
/// (the rail) and child link (the carriage) where the contact carries the weight. A mesh (or
/// capsule) anywhere else — a gripper carried by the slide, an arm's links under the base —
/// is warned and left out of the contact; the link's mass and inertia are kept.
#[allow(clippy::too_many_arguments)]
pub(super) fn contact(
    tree: &LinkTree<'_>,
    base: &[Placed],
    carriage: &[Placed],
    j: &urdf_rs::Joint,
    axis_base: [f64; 3],
    asked: Option<Support>,
    warnings: &mut Vec<String>,
    cx: &Context<'_>,
) -> Result<Contact, UrdfError> {
    let mut skipped = Vec::new();
    let mut shapes = |links: &[Placed], surface: &str| -> Result<Vec<ShapeSpec>, UrdfError> {
        let mut out = Vec::new();
        for (name, frame) in links {
            let link = tree.link(name);
            out.extend(shapes_of(link, *frame, name == surface, &mut skipped, cx)?);
        }
        Ok(out)
    };
    let base_shapes = shapes(base, &j.parent.link)?;
    let carriage_shapes = shapes(carriage, &j.child.link)?;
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
    let refuse_at = |line: u32, element: String, problem: String| match asked {
        Some(_) => UrdfError::Asked {
            key: "support",
            file: cx.file.to_owned(),
            line,
            element,
            problem,
        },
        None => cx.invalid_at(line, element, problem),
    };
    if support == Support::Contact {
        if let Some(k) = skipped.iter().find(|k| k.surface) {
            return Err(refuse_at(
                k.line,
                format!("<link name=\"{}\">/<collision>", k.link),
                k.refusal.clone(),
            ));
        }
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
    for k in skipped {
        let role = if k.surface {
            "the joint carries the weight, so it is no contact surface"
        } else {
            "a link the slide carries or its base, not a contact surface"
        };
        warnings.push(format!(
            "{}:{}: <link name=\"{}\">/<collision>: {} left out of the contact ({role}); the \
             link's mass and inertia are kept",
            cx.file.display(),
            k.line,
            k.link,
            k.what
        ));
    }
    Ok(Contact {
        base_shapes,
        carriage_shapes,
        support,
    })
}

/// A link's collision elements as primitives placed in the frame `frame` is the link's pose in;
/// a mesh or a capsule is put in `skipped` (`surface`: the link is a contact surface) instead.
fn shapes_of(
    link: &urdf_rs::Link,
    frame: Option<Frame>,
    surface: bool,
    skipped: &mut Vec<Skipped>,
    cx: &Context<'_>,
) -> Result<Vec<ShapeSpec>, UrdfError> {
    let el = format!("<link name=\"{}\">/<collision>", link.name);
    let positive = |v: &[f64]| v.iter().all(|x| x.is_finite() && *x > 0.0);
    let mut out = Vec::new();
    for (i, c) in link.collision.iter().enumerate() {
        let line = cx.collision_line(&link.name, i);
        let invalid = |problem: String| cx.invalid_at(line, el.clone(), problem);
        let mut skip = |refusal: String, what: String| {
            skipped.push(Skipped {
                link: link.name.clone(),
                surface,
                line,
                refusal,
                what,
            })
        };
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
                skip(
                    format!(
                        "a <mesh filename=\"{filename}\"> cannot be a contact surface here: give \
                         the link a <box>, <cylinder> or <sphere> collision that bounds it (or set \
                         [plant] support = \"joint\" if the joint carries the weight)"
                    ),
                    format!(
                        "a <mesh filename=\"{filename}\"> (the testbed loads no mesh file{})",
                        if filename.starts_with("package://") {
                            ", and resolves no package:// path"
                        } else {
                            ""
                        }
                    ),
                );
                continue;
            }
            urdf_rs::Geometry::Capsule { .. } => {
                skip(
                    "<capsule> is not supported: use a <cylinder> or <sphere>".into(),
                    "a <capsule> (not supported as a contact shape)".into(),
                );
                continue;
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
