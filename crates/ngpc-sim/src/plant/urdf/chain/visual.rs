//! The arm's visuals: each link's `<visual>` (else `<collision>`) primitives in its moving
//! body's frame, and how a mesh is found and drawn (see the parent module's documentation).

use std::path::{Path, PathBuf};

use super::super::context::Context;
use super::super::error::UrdfError;
use super::super::frame::{Frame, finite_pose, pose};
use super::super::spec::{Geometry, PoseSpec};
use super::super::tree::{LinkTree, Placed};
use crate::plant::arm::ArmVisual;

/// The smallest and largest side of the box a mesh is drawn as from its link's inertia, m.
pub const MIN_BOX_M: f64 = 0.02;
/// See [`MIN_BOX_M`].
pub const MAX_BOX_M: f64 = 0.25;

/// Every link's visuals (else collisions) as primitives in its body's frame.
pub(super) fn visuals(
    tree: &LinkTree<'_>,
    bodies: &[Vec<Placed>],
    cx: &Context<'_>,
    warnings: &mut Vec<String>,
) -> Result<Vec<ArmVisual>, UrdfError> {
    let mut out = Vec::new();
    for (b, links) in bodies.iter().enumerate() {
        for (name, frame) in links {
            let link = tree.link(name);
            let lel = format!("<link name=\"{name}\">");
            let shapes: Vec<(&str, u32, &urdf_rs::Pose, &urdf_rs::Geometry)> =
                if link.visual.is_empty() {
                    link.collision
                        .iter()
                        .enumerate()
                        .map(|(i, c)| {
                            (
                                "collision",
                                cx.collision_line(name, i),
                                &c.origin,
                                &c.geometry,
                            )
                        })
                        .collect()
                } else {
                    let line = cx.line_of(&lel);
                    link.visual
                        .iter()
                        .map(|v| ("visual", line, &v.origin, &v.geometry))
                        .collect()
                };
            for (tag, line, origin, geometry) in shapes {
                let el = format!("{lel}/<{tag}>");
                let origin = pose(origin);
                finite_pose(&origin).map_err(|p| cx.invalid_at(line, el.clone(), p))?;
                let (geometry, at, mesh) = match primitive(geometry) {
                    Some(Ok(g)) => (g, origin, None),
                    Some(Err(p)) => return Err(cx.invalid_at(line, el, p)),
                    None => {
                        let urdf_rs::Geometry::Mesh { filename, scale } = geometry else {
                            unreachable!("primitive() takes every other shape")
                        };
                        let found = resolve_mesh(filename, cx.file);
                        let (g, at, how) = mesh_bound(link, origin, scale.as_ref().map(|s| s.0));
                        match &found {
                            None => warnings.push(format!(
                                "{}:{line}: {el}: mesh `{filename}` not found (looked beside the \
                                 URDF{}): drawn as {how}",
                                cx.file.display(),
                                if filename.starts_with("package://") {
                                    " and in the folders above it"
                                } else {
                                    ""
                                }
                            )),
                            Some(_) if how.starts_with("a box with the link's") => {
                                warnings.push(format!(
                                    "{}:{line}: {el}: mesh `{filename}` has no scale and the \
                                     link no primitive collision: drawn as {how}",
                                    cx.file.display()
                                ))
                            }
                            Some(_) => {}
                        }
                        let shown = found.map_or(filename.clone(), |p| p.display().to_string());
                        (g, at, Some(shown))
                    }
                };
                out.push(ArmVisual {
                    body: b,
                    geometry,
                    origin: Frame::place(*frame, &at),
                    mesh,
                });
            }
        }
    }
    Ok(out)
}

/// A primitive shape (a capsule as the cylinder around it), or what is wrong with its sizes;
/// `None` for a mesh.
fn primitive(g: &urdf_rs::Geometry) -> Option<Result<Geometry, String>> {
    let positive = |v: &[f64]| v.iter().all(|x| x.is_finite() && *x > 0.0);
    let shape = match g {
        urdf_rs::Geometry::Box { size } if positive(&size.0) => Geometry::Box(size.0),
        urdf_rs::Geometry::Cylinder { radius, length } if positive(&[*radius, *length]) => {
            Geometry::Cylinder {
                radius_m: *radius,
                length_m: *length,
            }
        }
        urdf_rs::Geometry::Capsule { radius, length } if positive(&[*radius, *length]) => {
            Geometry::Cylinder {
                radius_m: *radius,
                length_m: *length + 2.0 * radius,
            }
        }
        urdf_rs::Geometry::Sphere { radius } if positive(&[*radius]) => Geometry::Sphere(*radius),
        urdf_rs::Geometry::Mesh { .. } => return None,
        other => {
            return Some(Err(format!(
                "{other:?}: every size must be finite and > 0 m"
            )));
        }
    };
    Some(Ok(shape))
}

/// The primitive a mesh of `link` is drawn as, its pose in the link's frame and how it was
/// chosen (see the module's documentation).
fn mesh_bound(
    link: &urdf_rs::Link,
    origin: PoseSpec,
    scale: Option<[f64; 3]>,
) -> (Geometry, PoseSpec, String) {
    for c in &link.collision {
        if let Some(Ok(g)) = primitive(&c.geometry) {
            let p = pose(&c.origin);
            if finite_pose(&p).is_ok() {
                return (g, p, "the link's collision primitive".into());
            }
        }
    }
    if let Some(s) = scale
        && s.iter().all(|v| v.is_finite() && *v > 0.0)
    {
        return (
            Geometry::Box(s),
            origin,
            format!("a box of the mesh's scale {s:?} m"),
        );
    }
    let m = link.inertial.mass.value;
    let i = &link.inertial.inertia;
    // A solid box of mass m: ixx = m (b² + c²) / 12, so a² = 6 (iyy + izz − ixx) / m.
    // Placeholder inertias (0.3 kg·m² on a 10 g finger) would give metres: each side is kept
    // within [MIN_BOX_M, MAX_BOX_M].
    let side = |a: f64, b: f64, c: f64| {
        (6.0 * (b + c - a) / m)
            .max(0.0)
            .sqrt()
            .clamp(MIN_BOX_M, MAX_BOX_M)
    };
    let size = if m.is_finite() && m > 0.0 {
        [
            side(i.ixx, i.iyy, i.izz),
            side(i.iyy, i.izz, i.ixx),
            side(i.izz, i.ixx, i.iyy),
        ]
    } else {
        [0.05; 3]
    };
    let at = pose(&link.inertial.origin);
    (
        Geometry::Box(size),
        if finite_pose(&at).is_ok() { at } else { origin },
        format!("a box with the link's mass and inertia, {size:.3?} m"),
    )
}

/// Where the mesh `filename` of the URDF `file` is, if it exists (see the module's
/// documentation).
fn resolve_mesh(filename: &str, file: &Path) -> Option<PathBuf> {
    let dir = match file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    };
    let candidates: Vec<PathBuf> = if let Some(rest) = filename.strip_prefix("package://") {
        let (pkg, sub) = rest.split_once('/').unwrap_or((rest, ""));
        let mut c = Vec::new();
        for a in dir.ancestors() {
            if a.file_name().is_some_and(|n| n == pkg) {
                c.push(a.join(sub));
            }
            c.push(a.join(pkg).join(sub));
        }
        c
    } else if let Some(p) = filename.strip_prefix("file://") {
        vec![PathBuf::from(p)]
    } else {
        vec![dir.join(filename)]
    };
    candidates.into_iter().find(|p| p.is_file())
}
