//! The actuator between the controller's u and the force on the carriage.

/// `F = kt·u`, limited to `±effort_limit_n`: the one actuator of both plants and of the
/// continuous loop.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Actuator {
    /// Actuator constant kt in N per unit of u.
    pub kt_n_per_u: f64,
    /// Force limit in N (the URDF joint's `effort`; infinite for none).
    pub effort_limit_n: f64,
}

impl Actuator {
    /// `(force in N, applied u)` for a commanded `u`: the force is `kt·u` clamped to the limit,
    /// the applied u is the u that gives that force (u itself when the limit is not reached).
    #[inline]
    pub fn apply(&self, u: f64) -> (f64, f64) {
        let kt = self.kt_n_per_u;
        let lim = self.effort_limit_n;
        let f = (kt * u).clamp(-lim, lim);
        let applied = if f == kt * u { u } else { f / kt };
        (f, applied)
    }

    /// The force the actuator can give at velocity `v_m_s` under a velocity limit: none in the
    /// direction that would exceed it (as ros2_control's effort saturation does), `force_n`
    /// otherwise.
    #[inline]
    pub fn within_velocity_limit(&self, v_m_s: f64, force_n: f64, limit_m_s: f64) -> f64 {
        if v_m_s.abs() >= limit_m_s && force_n * v_m_s > 0.0 {
            0.0
        } else {
            force_n
        }
    }
}
