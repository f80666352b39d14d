//! The paper's controllers on a serial chain, MIMO: every joint is an output of relative
//! degree 2 and the decoupling matrix is M(q)⁻¹. On the model
//!
//!   M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + d
//!
//! ([`Chain`]: M by the composite-rigid-body algorithm, C q̇ + g by Newton–Euler), with
//! e = y_d − q and v = ÿ_d + K1 ė + K0 e (K0, K1 diagonal: the paper's k0, k1 per joint):
//!
//! - `ngpc`: τ = M(q) v + C q̇ + g − d̂ with d̂ = 0 — on the exact model each joint's error
//!   obeys ë + k1 ė + k0 e = 0, decoupled;
//! - `ngpc-observer`: d̂ from the manipulator disturbance observer of the paper's ref. [30]
//!   (Chen, Ballance, Gawthrop, O'Reilly 2000): ż = −L(q) z + L(q)(C q̇ + g − τ − p(q̇)),
//!   d̂ = z + p(q̇), L(q) = X⁻¹M(q)⁻¹, p(q̇) = X⁻¹q̇, which gives d̂̇ = L(q)(d − d̂);
//! - `ngpc-integral`: putting the law into the observer gives ż = −X⁻¹v, so
//!   d̂ = −X⁻¹(K0 ∫e + K1 e + ė) (with the start that makes d̂(0) = 0): the observer is integral
//!   action, exactly as the SISO observer is (eqs. 29–32);
//! - `pid-predictive`: the same law gathered as the matrix form of eq. (41),
//!   τ = Kp(q) e + Ki ∫e + Kd(q) ė + M(q) ÿ_d + C q̇ + g with Kp = M K0 + X⁻¹K1,
//!   Ki = X⁻¹K0, Kd = M K1 + X⁻¹;
//! - `pid`: a linear PID per joint (what a ros2_control joint controller does), its gains
//!   matched to the same poles at the start pose ([`pole_matched_pid`]).
//!
//! The derivations are in `docs/robots.md`; the tests below and the testbed's arm tests hold
//! them.

#![allow(clippy::needless_range_loop)] // joint-indexed code reads best with indices

mod bounds;
pub mod linalg;

pub use bounds::{ObserverBound, observer_bound, observer_bound_per_joint, pole_matched_pid};

use crate::reference::RefSample;
use crate::rigid::{Chain, MAX_DOF};
use linalg::{Mat, Vec8};

/// Which law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArmForm {
    /// NGPC with d̂ = 0.
    Ngpc,
    /// NGPC with ref. [30]'s disturbance observer.
    NgpcObserver,
    /// NGPC with the integral action the observer turns into.
    NgpcIntegral,
    /// The matrix PID predictive form (eq. 41).
    PidPredictive,
    /// A linear PID per joint.
    Pid,
}

impl ArmForm {
    /// Every form, in the order tables list them.
    pub const ALL: [ArmForm; 5] = [
        ArmForm::Ngpc,
        ArmForm::NgpcObserver,
        ArmForm::NgpcIntegral,
        ArmForm::PidPredictive,
        ArmForm::Pid,
    ];

    /// Its name in scenarios and tables.
    pub fn name(self) -> &'static str {
        match self {
            ArmForm::Ngpc => "ngpc",
            ArmForm::NgpcObserver => "ngpc-observer",
            ArmForm::NgpcIntegral => "ngpc-integral",
            ArmForm::PidPredictive => "pid-predictive",
            ArmForm::Pid => "pid",
        }
    }

    /// The form named `s`.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == s)
    }

    /// Whether it estimates the disturbance (d̂ is logged).
    pub fn has_estimate(self) -> bool {
        matches!(
            self,
            ArmForm::NgpcObserver | ArmForm::NgpcIntegral | ArmForm::PidPredictive
        )
    }

    /// Whether it has a state (observer z or ∫e).
    pub fn has_state(self) -> bool {
        self != ArmForm::Ngpc
    }
}

/// The gains of one PID joint controller: τ = kp·e + ki·∫e + kd·ė.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct JointPid {
    /// N·m/rad (N/m for a prismatic joint).
    pub kp: f64,
    /// N·m/(rad·s).
    pub ki: f64,
    /// N·m·s/rad.
    pub kd: f64,
}

/// What a law is designed with, per joint (the first `dof` entries).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmDesign {
    /// k0 per joint, 1/s² (the paper's eqs. 5–8 from its r and T).
    pub k0: Vec8,
    /// k1 per joint, 1/s.
    pub k1: Vec8,
    /// The observer's X, diagonal, per joint (s/kg·m² for a revolute joint's row): d̂
    /// converges as d̂̇ = X⁻¹M⁻¹(d − d̂). Read by the observer, integral and PID predictive
    /// forms.
    pub x: Vec8,
    /// The PID gains (read by [`ArmForm::Pid`] only).
    pub pid: [JointPid; MAX_DOF],
}

/// Why an arm controller was refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ArmError {
    /// A gain is not finite and > 0 (its name, its joint's index, its value).
    #[error("joint {joint}: {name} must be finite and > 0, not {value}")]
    Gain {
        /// The gain's name.
        name: &'static str,
        /// The joint's index.
        joint: usize,
        /// The value given.
        value: f64,
    },
    /// M(q) is not positive definite at a pose (the joint whose pivot failed).
    #[error("M(q) is not positive definite (its factorisation fails at joint {joint})")]
    Singular {
        /// The joint's index.
        joint: usize,
    },
}

/// A joint-space reference sample: y_d, ẏ_d, ÿ_d per joint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmRef {
    /// y_d (rad or m).
    pub q: Vec8,
    /// ẏ_d.
    pub qd: Vec8,
    /// ÿ_d.
    pub qdd: Vec8,
}

impl ArmRef {
    /// One joint's sample into entry `i`.
    pub fn set(&mut self, i: usize, s: &RefSample) {
        self.q[i] = s.d[0];
        self.qd[i] = s.d[1];
        self.qdd[i] = s.d[2];
    }
}

/// What the law hands out at an update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmOutput {
    /// The joint efforts τ (N·m or N).
    pub tau: Vec8,
    /// The disturbance estimate d̂ (NaN for the forms without one).
    pub d_hat: Vec8,
}

/// A joint-space controller on a nominal [`Chain`]; it holds its own state (the observer's z,
/// or ∫e per joint). An update allocates nothing.
#[derive(Clone, Debug)]
pub struct ArmController {
    chain: Chain,
    form: ArmForm,
    design: ArmDesign,
    z: Vec8,
    /// The sampled observer's last period, waiting for the measurement that ends it.
    pending: Option<Period>,
    /// M and C q̇ + g at the last [`ArmController::update`]'s state (the observer's next
    /// period starts there).
    cache: Option<(Mat, Vec8)>,
}

/// One control period of the sampled observer: the state and efforts at its start, its length.
#[derive(Clone, Copy, Debug)]
struct Period {
    qd: Vec8,
    tau: Vec8,
    h: f64,
    /// M and C q̇ + g at the period's start.
    m: Mat,
    bias: Vec8,
}

/// The model's quantities at one measured state.
struct AtState {
    m: Mat,
    bias: Vec8,
    e: Vec8,
    ed: Vec8,
}

impl ArmController {
    /// The `form` law on `chain` with `design`; every gain it reads must be finite and > 0.
    pub fn new(chain: Chain, form: ArmForm, design: ArmDesign) -> Result<Self, ArmError> {
        let n = chain.dof();
        for j in 0..n {
            let mut gains = [
                ("k0", design.k0[j]),
                ("k1", design.k1[j]),
                ("x", design.x[j]),
            ];
            if form == ArmForm::Pid {
                gains = [
                    ("kp", design.pid[j].kp),
                    ("ki", design.pid[j].ki),
                    ("kd", design.pid[j].kd),
                ];
            }
            for (name, value) in gains {
                let uses_x = form != ArmForm::Ngpc || name != "x";
                if uses_x && !(value.is_finite() && value > 0.0) {
                    return Err(ArmError::Gain {
                        name,
                        joint: j,
                        value,
                    });
                }
            }
        }
        Ok(Self {
            chain,
            form,
            design,
            z: [0.0; MAX_DOF],
            pending: None,
            cache: None,
        })
    }

    /// The form.
    pub fn form(&self) -> ArmForm {
        self.form
    }

    /// The nominal chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The design.
    pub fn design(&self) -> &ArmDesign {
        &self.design
    }

    /// Its state: z of the observer, ∫e of the integral, PID predictive and PID forms.
    pub fn state(&self) -> &Vec8 {
        &self.z
    }

    /// Sets its state (the continuous loop integrates it with the plant).
    pub fn set_state(&mut self, z: &Vec8) {
        self.z = *z;
    }

    fn at(&self, q: &[f64], qd: &[f64], r: &ArmRef, with_m: bool) -> AtState {
        let n = self.chain.dof();
        let mut e = [0.0; MAX_DOF];
        let mut ed = [0.0; MAX_DOF];
        for i in 0..n {
            e[i] = r.q[i] - q[i];
            ed[i] = r.qd[i] - qd[i];
        }
        let (m, bias) = if with_m {
            (self.chain.mass_matrix(q), self.chain.bias(q, qd))
        } else {
            ([[0.0; MAX_DOF]; MAX_DOF], [0.0; MAX_DOF])
        };
        AtState { m, bias, e, ed }
    }

    /// The start that makes d̂(0) = 0 (bumpless: the loop starts as plain NGPC would); the
    /// PID's integral starts at 0.
    pub fn start(&mut self, q: &[f64], qd: &[f64], r: &ArmRef) {
        self.pending = None;
        self.cache = None;
        let n = self.chain.dof();
        let s = self.at(q, qd, r, false);
        let d = &self.design;
        for i in 0..n {
            self.z[i] = match self.form {
                ArmForm::Ngpc | ArmForm::Pid => 0.0,
                // d̂ = z + X⁻¹q̇ = 0.
                ArmForm::NgpcObserver => -qd[i] / d.x[i],
                // d̂ = −X⁻¹(K0 ξ + K1 e + ė) = 0.
                ArmForm::NgpcIntegral | ArmForm::PidPredictive => {
                    -(d.k1[i] * s.e[i] + s.ed[i]) / d.k0[i]
                }
            };
        }
    }

    /// The law at the measured `q`, `qd` with the reference `r`, at the present state.
    pub fn law(&self, q: &[f64], qd: &[f64], r: &ArmRef) -> ArmOutput {
        let s = self.at(q, qd, r, self.form != ArmForm::Pid);
        self.law_at(&s, qd, r)
    }

    /// One tick of the sampled loop at the measured `q`, `qd`: the observer's last period
    /// closed by this measurement ([`ArmController::measure`]), then the law — M(q) and
    /// C q̇ + g computed once for both and kept for the next period.
    pub fn update(&mut self, q: &[f64], qd: &[f64], r: &ArmRef) -> Result<ArmOutput, ArmError> {
        self.measure(qd)?;
        let s = self.at(q, qd, r, self.form != ArmForm::Pid);
        let out = self.law_at(&s, qd, r);
        self.cache = Some((s.m, s.bias));
        Ok(out)
    }

    fn law_at(&self, s: &AtState, qd: &[f64], r: &ArmRef) -> ArmOutput {
        let n = self.chain.dof();
        let d = &self.design;
        let mut tau = [0.0; MAX_DOF];
        let mut d_hat = [f64::NAN; MAX_DOF];
        match self.form {
            ArmForm::Pid => {
                for i in 0..n {
                    let g = d.pid[i];
                    tau[i] = g.kp * s.e[i] + g.ki * self.z[i] + g.kd * s.ed[i];
                }
            }
            ArmForm::PidPredictive => {
                // Kp(q) e + Kd(q) ė + M ÿ_d = M (K0 e + K1 ė + ÿ_d); the X⁻¹ parts are diagonal.
                let mut w = [0.0; MAX_DOF];
                for i in 0..n {
                    w[i] = d.k0[i] * s.e[i] + d.k1[i] * s.ed[i] + r.qdd[i];
                }
                let mw = linalg::mul(&s.m, &w, n);
                for i in 0..n {
                    let xi = 1.0 / d.x[i];
                    let kp_x = xi * d.k1[i];
                    let ki = xi * d.k0[i];
                    tau[i] = mw[i] + kp_x * s.e[i] + ki * self.z[i] + xi * s.ed[i] + s.bias[i];
                    d_hat[i] = -xi * (d.k0[i] * self.z[i] + d.k1[i] * s.e[i] + s.ed[i]);
                }
            }
            _ => {
                let mut v = [0.0; MAX_DOF];
                for i in 0..n {
                    v[i] = r.qdd[i] + d.k1[i] * s.ed[i] + d.k0[i] * s.e[i];
                    d_hat[i] = match self.form {
                        ArmForm::Ngpc => f64::NAN,
                        ArmForm::NgpcObserver => self.z[i] + qd[i] / d.x[i],
                        _ => -(d.k0[i] * self.z[i] + d.k1[i] * s.e[i] + s.ed[i]) / d.x[i],
                    };
                }
                let mv = linalg::mul(&s.m, &v, n);
                for i in 0..n {
                    let dh = if d_hat[i].is_nan() { 0.0 } else { d_hat[i] };
                    tau[i] = mv[i] + s.bias[i] - dh;
                }
            }
        }
        ArmOutput { tau, d_hat }
    }

    /// dz/dt at the measured state with the applied efforts `tau` (the continuous loop).
    pub fn rate(&self, q: &[f64], qd: &[f64], r: &ArmRef, tau: &[f64]) -> Result<Vec8, ArmError> {
        let n = self.chain.dof();
        match self.form {
            ArmForm::Ngpc => Ok([0.0; MAX_DOF]),
            ArmForm::NgpcObserver => {
                // ż = X⁻¹M⁻¹(w − z), w = C q̇ + g − τ − X⁻¹q̇.
                let s = self.at(q, qd, r, true);
                let l = linalg::cholesky(&s.m, n).ok_or_else(|| singular(&s.m, n))?;
                let mut rhs = [0.0; MAX_DOF];
                for i in 0..n {
                    rhs[i] = s.bias[i] - tau[i] - qd[i] / self.design.x[i] - self.z[i];
                }
                let y = linalg::cholesky_solve(&l, &rhs, n);
                Ok(core::array::from_fn(|i| {
                    if i < n { y[i] / self.design.x[i] } else { 0.0 }
                }))
            }
            _ => {
                let s = self.at(q, qd, r, false);
                Ok(s.e)
            }
        }
    }

    /// Advances the state over one control period `h` with the applied efforts `tau` held
    /// (the sampled loop): the integral by Euler, as the SISO integral is. The observer's
    /// period is closed by the next [`ArmController::measure`], which sees how the velocity
    /// changed over it.
    pub fn advance(
        &mut self,
        q: &[f64],
        qd: &[f64],
        r: &ArmRef,
        tau: &[f64],
        h: f64,
    ) -> Result<(), ArmError> {
        let n = self.chain.dof();
        match self.form {
            ArmForm::Ngpc => {}
            ArmForm::NgpcObserver => {
                let take = |v: &[f64]| -> Vec8 {
                    core::array::from_fn(|i| if i < n { v[i] } else { 0.0 })
                };
                let (m, bias) = match self.cache.take() {
                    Some(c) => c,
                    None => (self.chain.mass_matrix(q), self.chain.bias(q, qd)),
                };
                self.pending = Some(Period {
                    qd: take(qd),
                    tau: take(tau),
                    h,
                    m,
                    bias,
                });
            }
            _ => {
                let s = self.at(q, qd, r, false);
                for i in 0..n {
                    self.z[i] += s.e[i] * h;
                }
            }
        }
        Ok(())
    }

    /// The sampled observer's update at a new measurement `qd` (a no-op for the other forms
    /// and before the first period). Over the period just ended, with q and τ held, the
    /// disturbance the velocity change shows is d_k = M(q_k)(q̇_{k+1} − q̇_k)/h + C q̇_k + g − τ_k;
    /// the estimate moves towards it as the observer's ODE d̂̇ = L(d − d̂), L = X⁻¹M⁻¹, moves it
    /// over h by backward Euler: d̂⁺ = d̂ + (I + hL)⁻¹hL (d_k − d̂), computed as
    /// h X⁻¹(M + hX⁻¹)⁻¹(d_k − d̂) with one Cholesky factorisation. The gain's eigenvalues
    /// hλ/(1 + hλ) lie between 0 and 1 in every direction (the exact 1 − e^{−hλ} to first
    /// order), so the update is stable for any period and any spread of M's eigenvalues
    /// (integrating [30]'s z with q̇ held is not: its error grows by h·L where h·L ≫ 1). As
    /// h → 0 it is the continuous observer; the state kept is [30]'s z = d̂ − X⁻¹q̇.
    pub fn measure(&mut self, qd: &[f64]) -> Result<(), ArmError> {
        let Some(p) = self.pending.take() else {
            return Ok(());
        };
        let n = self.chain.dof();
        let x = &self.design.x;
        let dv: Vec8 = core::array::from_fn(|i| if i < n { (qd[i] - p.qd[i]) / p.h } else { 0.0 });
        let mdv = linalg::mul(&p.m, &dv, n);
        let mut a = p.m;
        for i in 0..n {
            a[i][i] += p.h / x[i];
        }
        let l = linalg::cholesky(&a, n).ok_or_else(|| singular(&p.m, n))?;
        let mut d_hat = [0.0; MAX_DOF];
        let mut gap = [0.0; MAX_DOF];
        for i in 0..n {
            d_hat[i] = self.z[i] + p.qd[i] / x[i];
            gap[i] = mdv[i] + p.bias[i] - p.tau[i] - d_hat[i];
        }
        let u = linalg::cholesky_solve(&l, &gap, n);
        for i in 0..n {
            self.z[i] = d_hat[i] + p.h * u[i] / x[i] - qd[i] / x[i];
        }
        Ok(())
    }
}

/// The refusal for an M that does not factor: the first joint whose pivot fails.
fn singular(m: &Mat, n: usize) -> ArmError {
    let joint = (1..=n)
        .find(|&k| linalg::cholesky(m, k).is_none())
        .map_or(0, |k| k - 1);
    ArmError::Singular { joint }
}

#[cfg(test)]
mod tests;
