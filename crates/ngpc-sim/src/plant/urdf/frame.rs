//! Rigid transforms for lumping fixed chains of links into one frame.

use super::spec::PoseSpec;

/// A rigid transform: rotation and translation.
#[derive(Clone, Copy, Debug)]
pub(super) struct Frame {
    pub(super) r: nalgebra::Matrix3<f64>,
    pub(super) t: nalgebra::Vector3<f64>,
}

impl Frame {
    pub(super) fn of(p: &PoseSpec) -> Self {
        let m = p.rotation();
        Self {
            r: nalgebra::Matrix3::new(
                m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
            ),
            t: nalgebra::Vector3::from(p.xyz),
        }
    }

    /// `parent ∘ p` (`None` is the identity, kept exact).
    pub(super) fn compose(parent: Option<Frame>, p: &PoseSpec) -> Option<Frame> {
        let child = Frame::of(p);
        Some(match parent {
            None => child,
            Some(f) => Frame {
                r: f.r * child.r,
                t: f.r * child.t + f.t,
            },
        })
    }

    /// `p` placed in the frame `parent` (`None`: the identity): where nothing is composed the
    /// pose stays the raw one, bit for bit.
    pub(super) fn place(parent: Option<Frame>, p: &PoseSpec) -> PoseSpec {
        match (parent, Frame::compose(parent, p)) {
            (None, _) | (_, None) => *p,
            (Some(_), Some(f)) => f.pose(),
        }
    }

    /// As a pose (rpy by the URDF convention).
    fn pose(&self) -> PoseSpec {
        let r = &self.r;
        let pitch = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
        let (roll, yaw) = if r[(2, 0)].abs() < 1.0 - 1e-12 {
            (r[(2, 1)].atan2(r[(2, 2)]), r[(1, 0)].atan2(r[(0, 0)]))
        } else {
            (0.0, (-r[(0, 1)]).atan2(r[(1, 1)]))
        };
        PoseSpec {
            xyz: [self.t[0], self.t[1], self.t[2]],
            rpy: [roll, pitch, yaw],
        }
    }
}

/// A urdf-rs pose as ours.
pub(super) fn pose(p: &urdf_rs::Pose) -> PoseSpec {
    PoseSpec {
        xyz: p.xyz.0,
        rpy: p.rpy.0,
    }
}

/// A pose whose every number is finite, or what is not.
pub(super) fn finite_pose(p: &PoseSpec) -> Result<(), String> {
    if p.xyz.iter().chain(&p.rpy).all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(format!(
            "xyz = {:?}, rpy = {:?} must be finite",
            p.xyz, p.rpy
        ))
    }
}
