//! The carriage's contact with the rail: the rest check before the settle, and the friction
//! and normal forces read from the solver's impulses.

use rapier3d_f64::prelude::*;

use crate::plant::urdf::SliderSpec;

/// How far the carriage may start above the rail, or inside it, in m.
pub const REST_TOLERANCE_M: f64 = 1e-3;

/// Checks the signed gap between the carriage and the rail at the start (negative:
/// penetration): within [`REST_TOLERANCE_M`] either way.
pub(super) fn check_rest(
    world: &PhysicsWorld,
    rail: &[ColliderHandle],
    carriage: &[ColliderHandle],
    spec: &SliderSpec,
) -> Result<(), String> {
    use rapier3d_f64::parry::query;
    let mut gap = f64::INFINITY;
    let mut pair = (String::new(), String::new());
    for (ri, r) in rail.iter().enumerate() {
        for (ci, c) in carriage.iter().enumerate() {
            let (cr, cc) = (&world.colliders[*r], &world.colliders[*c]);
            let d = match query::contact(cr.position(), cr.shape(), cc.position(), cc.shape(), 0.0)
            {
                Ok(Some(k)) if k.dist < 0.0 => k.dist,
                _ => query::distance(cr.position(), cr.shape(), cc.position(), cc.shape())
                    .map(|d| d.distance)
                    .unwrap_or(f64::INFINITY),
            };
            if d < gap {
                gap = d;
                pair = (
                    spec.base_shapes[ri].link.clone(),
                    spec.carriage_shapes[ci].link.clone(),
                );
            }
        }
    }
    if gap > REST_TOLERANCE_M {
        return Err(format!(
            "the carriage `{}` is {gap:.4} m above the rail `{}`: it would fall (it must rest \
             on the rail within {REST_TOLERANCE_M} m; set [plant] support = \"joint\" if the \
             joint carries it)",
            pair.1, pair.0
        ));
    }
    if gap < -REST_TOLERANCE_M {
        return Err(format!(
            "the carriage collision `{}` starts {:.1} mm inside the rail `{}` (it must rest on \
             it within {} mm)",
            pair.1,
            -gap * 1e3,
            pair.0,
            REST_TOLERANCE_M * 1e3
        ));
    }
    Ok(())
}

/// A carriage's contact pairs with its rail, and the directions its forces are read in.
pub(super) struct Contacts<'a> {
    /// The rail's colliders.
    pub(super) rail: &'a [ColliderHandle],
    /// The carriage's colliders.
    pub(super) carriage: &'a [ColliderHandle],
    /// The physics step, s.
    pub(super) step_s: f64,
    /// The slide axis in the world.
    pub(super) axis: Vector,
    /// Up in the world.
    pub(super) up: Vector,
}

/// Contact forces on the carriage from the rail over the last step: `(friction along the
/// axis, normal along up)` in N. The normal impulses are accumulated over the solver's
/// substeps; the friction impulse of the last substep is divided by the substep length.
pub(super) fn contact_forces(world: &PhysicsWorld, c: &Contacts<'_>) -> (f64, f64) {
    let h = c.step_s;
    let substeps = world.integration_parameters.num_solver_iterations.max(1) as f64;
    let (mut normal, mut friction) = (Vector::ZERO, Vector::ZERO);
    for r in c.rail {
        for k in c.carriage {
            let Some(pair) = world.narrow_phase.contact_pair(*r, *k) else {
                continue;
            };
            // The normal impulse pushes collider2 along the manifold normal (from 1 to 2);
            // the friction impulse (one per manifold, world-space, last substep) is the
            // one applied to collider1.
            let sign = if pair.collider2 == *k { 1.0 } else { -1.0 };
            for m in pair.solver_manifolds() {
                let mut n = 0.0;
                for p in &m.points {
                    n += p.data.impulse;
                }
                normal += m.data.normal * (n * sign);
                if let Some(p) = m.points.first() {
                    friction -= p.data.warmstart_tangent_world * sign;
                }
            }
        }
    }
    let normal = normal * (1.0 / h);
    let friction = friction * (substeps / h);
    (friction.dot(c.axis), normal.dot(c.up))
}
