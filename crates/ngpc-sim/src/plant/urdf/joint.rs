//! The slide joint's own values: its axis and origin, its `<limit>` and its `<dynamics>`.

use super::context::Context;
use super::error::UrdfError;
use super::frame::{Frame, finite_pose, pose};
use super::spec::PoseSpec;
use crate::input::Num;

/// The largest actuator force a URDF `<limit effort>` may give, in N.
pub const MAX_EFFORT_N: f64 = 1e6;

/// The slide joint, checked.
pub(super) struct Slide {
    /// The slide axis, unit length, in the joint frame.
    pub(super) axis: [f64; 3],
    /// The slide axis in the base frame.
    pub(super) axis_base: [f64; 3],
    /// The joint origin in the base frame.
    pub(super) joint_origin: PoseSpec,
    /// Whether the joint has a `<limit>`.
    pub(super) has_limit: bool,
    /// Travel limits in m (±∞ without a `<limit>`).
    pub(super) lower_m: f64,
    pub(super) upper_m: f64,
    /// Actuator force limit in N.
    pub(super) effort_limit_n: f64,
    /// Velocity limit in m/s (∞ for none).
    pub(super) velocity_limit_m_s: f64,
    /// Viscous damping in N·s/m.
    pub(super) damping_ns_m: f64,
    /// Coulomb friction in N, if given and non-zero.
    pub(super) friction_n: Option<f64>,
}

/// The travel and actuator limits: `(lower_m, upper_m, effort_limit_n, velocity_limit_m_s)`.
type Limits = (f64, f64, f64, f64);

/// Checks the slide joint `j`, whose parent link sits at `parent_frame` in the base frame
/// (`has_limit`: whether it has a `<limit>`, which urdf-rs does not tell).
pub(super) fn slide(
    j: &urdf_rs::Joint,
    parent_frame: Option<Frame>,
    has_limit: bool,
    warnings: &mut Vec<String>,
    cx: &Context<'_>,
) -> Result<Slide, UrdfError> {
    let jel = format!("<joint name=\"{}\">", j.name);
    // Axis: non-zero and finite, normalised.
    let a = j.axis.xyz.0;
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if !(norm.is_finite() && norm > 1e-9) {
        return Err(cx.invalid(
            format!("{jel}/<axis>"),
            format!("xyz = {a:?} must be a finite non-zero vector"),
        ));
    }
    let axis = a.map(|v| v / norm);
    let origin = pose(&j.origin);
    finite_pose(&origin).map_err(|p| cx.invalid(format!("{jel}/<origin>"), p))?;
    let joint_origin = Frame::place(parent_frame, &origin);
    let (lower_m, upper_m, effort_limit_n, velocity_limit_m_s) = if has_limit {
        limits(&j.limit, &jel, warnings, cx)?
    } else {
        warnings.push(format!(
            "{}: {jel} has no <limit>: unlimited travel, effort capped at {MAX_EFFORT_N:e} N, \
             no velocity limit",
            cx.at(&jel)
        ));
        (
            f64::NEG_INFINITY,
            f64::INFINITY,
            MAX_EFFORT_N,
            f64::INFINITY,
        )
    };
    let (damping_ns_m, friction_n) = dynamics(j.dynamics.as_ref(), &jel, cx)?;
    // A travel limit only where the range is one (not Bullet's free joint).
    let has_limit = has_limit && lower_m.is_finite();
    Ok(Slide {
        axis,
        axis_base: joint_origin.rotate(axis),
        joint_origin,
        has_limit,
        lower_m,
        upper_m,
        effort_limit_n,
        velocity_limit_m_s,
        damping_ns_m,
        friction_n,
    })
}

/// A `<limit>` as URDF means it: finite travel around 0, an effort in (0, [`MAX_EFFORT_N`]],
/// a velocity ≥ 0 (0: none).
fn limits(
    lim: &urdf_rs::JointLimit,
    jel: &str,
    warnings: &mut Vec<String>,
    cx: &Context<'_>,
) -> Result<Limits, UrdfError> {
    let err = |problem: String| cx.invalid(format!("{jel}/<limit>"), problem);
    if !(lim.lower.is_finite() && lim.upper.is_finite()) {
        return Err(err(format!(
            "lower = {} and upper = {} must be finite (m)",
            Num(lim.lower),
            Num(lim.upper)
        )));
    }
    // Bullet's parser defaults a <limit> to lower 0, upper −1 and reads a lower above the
    // upper as no limit (bullet3 pull request #802); PyBullet's files write `lower="1"
    // upper="-1"` (or leave the range out) for a free joint. Read as Bullet does, and say so.
    let free = lim.lower > lim.upper;
    if free {
        warnings.push(format!(
            "{}: {jel}/<limit> lower = {} m is above upper = {} m: read as no travel limit, \
             Bullet's convention (its parser defaults lower 0, upper -1, and a lower above the \
             upper means a free joint; URDF gives it no meaning); the effort and velocity \
             limits are kept",
            cx.at(jel),
            Num(lim.lower),
            Num(lim.upper)
        ));
    } else if !(lim.lower <= 0.0 && 0.0 <= lim.upper) {
        return Err(err(format!(
            "the range [{}, {}] m must contain the joint origin 0",
            Num(lim.lower),
            Num(lim.upper)
        )));
    }
    if lim.effort == 0.0 {
        return Err(err(
            "effort = 0 N: some toolchains read 0 as \"unlimited\", URDF as an actuator that \
             cannot push; give the actuator's force limit in N (> 0)"
                .into(),
        ));
    }
    if !(lim.effort.is_finite() && lim.effort > 0.0 && lim.effort <= MAX_EFFORT_N) {
        return Err(err(format!(
            "effort = {} N must be finite, > 0 and <= {MAX_EFFORT_N:e} N (beyond that the engine \
             cannot integrate the force)",
            Num(lim.effort)
        )));
    }
    // A missing velocity is read as +∞ (the XML pass warned): no limit.
    if lim.velocity.is_nan() || lim.velocity < 0.0 {
        return Err(err(format!(
            "velocity = {} m/s must be >= 0",
            Num(lim.velocity)
        )));
    }
    let velocity_limit_m_s = if lim.velocity == 0.0 {
        warnings.push(format!(
            "{}: {jel}/<limit> velocity = 0: read as no velocity limit",
            cx.at(jel)
        ));
        f64::INFINITY
    } else {
        lim.velocity
    };
    let (lower, upper) = if free {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (lim.lower, lim.upper)
    };
    Ok((lower, upper, lim.effort, velocity_limit_m_s))
}

/// `<dynamics>`: `(damping in N·s/m, Coulomb friction in N if non-zero)`, both finite and ≥ 0.
fn dynamics(
    dynamics: Option<&urdf_rs::Dynamics>,
    jel: &str,
    cx: &Context<'_>,
) -> Result<(f64, Option<f64>), UrdfError> {
    let damping = dynamics.map(|d| d.damping).unwrap_or(0.0);
    if !(damping.is_finite() && damping >= 0.0) {
        return Err(cx.invalid(
            format!("{jel}/<dynamics>"),
            format!("damping = {} N*s/m must be finite and >= 0", Num(damping)),
        ));
    }
    let friction = dynamics.map(|d| d.friction).filter(|f| *f != 0.0);
    if let Some(f) = friction
        && !(f.is_finite() && f > 0.0)
    {
        return Err(cx.invalid(
            format!("{jel}/<dynamics>"),
            format!("friction = {} N must be finite and >= 0", Num(f)),
        ));
    }
    Ok((damping, friction))
}
