//! A baseline linear PID, for comparison with the model-based controllers.

use super::{
    ControlError, ControlInput, ControlOutput, Controller, ControllerKind, LawGains, RefSample,
    Tangent, TangentInput,
};
use crate::ad::{Dual, Scalar};
use crate::model::DuffingParams;

/// Gains of the linear PID `u = Kp·e + Ki·∫e + Kd·ė`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    /// Proportional gain, u per m.
    pub kp: f64,
    /// Integral gain, u per m·s.
    pub ki: f64,
    /// Derivative gain, u per m/s.
    pub kd: f64,
}

impl PidGains {
    /// The default tuning: pole placement on the nominal slider linearised at x = 0
    /// (`m·ẍ + c·ẋ + f1·x = kt·u`), placing the closed-loop poles where the PID predictive
    /// controller puts them on the nominal plant: the NGPC error poles `s² + k1·s + k0` and the
    /// observer pole `−p0/m`. Matching `m·s³ + (c + kt·Kd)·s² + (f1 + kt·Kp)·s + kt·Ki` with
    /// `m·(s² + k1·s + k0)(s + p0/m)` gives
    /// `Kp = (m·k0 + k1·p0 − f1)/kt`, `Ki = k0·p0/kt`, `Kd = (m·k1 + p0 − c)/kt`.
    /// The two controllers then differ only in what the PID does not model: the cubic spring
    /// and the spring's steady load (which its integral has to build up).
    pub fn pole_matched(
        nominal: &DuffingParams,
        gains: impl Into<LawGains>,
        p0: f64,
    ) -> Result<Self, ControlError> {
        let gains = gains.into();
        if gains.rho != 2 {
            return Err(ControlError::RelativeDegree {
                kind: ControllerKind::Pid,
                needed: 2,
                got: gains.rho,
            });
        }
        let (m, c, f1, kt) = (
            nominal.mass_kg,
            nominal.damping_ns_m,
            nominal.f1_n_m,
            nominal.kt_n_per_u,
        );
        let (k0, k1) = (gains.k[0], gains.k[1]);
        let g = PidGains {
            kp: (m * k0 + k1 * p0 - f1) / kt,
            ki: k0 * p0 / kt,
            kd: (m * k1 + p0 - c) / kt,
        };
        g.validate()?;
        Ok(g)
    }

    /// Every gain must be finite.
    pub fn validate(&self) -> Result<(), ControlError> {
        for (name, value) in [("kp", self.kp), ("ki", self.ki), ("kd", self.kd)] {
            if !value.is_finite() {
                return Err(ControlError::Tuning {
                    name,
                    value,
                    allowed: "finite",
                });
            }
        }
        Ok(())
    }
}

/// Linear PID on the position error, with the derivative taken from the measured velocity
/// (`ė = ẏ_d − ẋ`, so no derivative kick and no filter are needed) and no anti-windup.
#[derive(Clone, Debug)]
pub struct LinearPid {
    gains: PidGains,
}

impl LinearPid {
    /// Builds the PID.
    pub fn new(gains: PidGains) -> Result<Self, ControlError> {
        gains.validate()?;
        Ok(Self { gains })
    }

    /// Its gains.
    pub fn gains(&self) -> PidGains {
        self.gains
    }
}

impl Controller for LinearPid {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Pid
    }
    fn has_state(&self) -> bool {
        true
    }
    #[inline]
    fn law(&self, input: &ControlInput<'_>, xi: f64) -> ControlOutput {
        self.law_in(input.state[0], input.state[1], input.reference, xi)
    }
    #[inline]
    fn state_rate(&self, input: &ControlInput<'_>, _xi: f64, _u: f64) -> f64 {
        input.reference.d[0] - input.state[0]
    }
    fn tangent(&self, t: &TangentInput<'_>) -> Option<Tangent> {
        let rate = Dual::cst(t.reference.d[0]) - t.state[0];
        let out = self.law_in(t.state[0], t.state[1], t.reference, t.xi);
        Some(Tangent::euler(out, rate, t))
    }
}

impl LinearPid {
    /// The law in any scalar at position `x` and velocity `v`.
    #[inline]
    fn law_in<S: Scalar>(&self, x: S, v: S, r: &RefSample, xi: S) -> ControlOutput<S> {
        let e = S::cst(r.d[0]) - x;
        let de = S::cst(r.d[1]) - v;
        let p = e.mul_cst(self.gains.kp);
        let i = xi.mul_cst(self.gains.ki);
        let d = de.mul_cst(self.gains.kd);
        let zero = S::cst(0.0);
        ControlOutput {
            u: p + i + d,
            p,
            i,
            d,
            ff: zero,
            n: zero,
            gain_p: S::cst(self.gains.kp),
            gain_i: S::cst(self.gains.ki),
            gain_d: S::cst(self.gains.kd),
            pred_n: zero,
            disturbance_estimate: None,
            input_gain: None,
        }
    }
}
