//! Choosing the observer's X from bounds of M over the joint ranges, the rate that X
//! guarantees, ref. [30]'s condition at the velocity limits, and the per-joint PID matched to
//! the same poles.
//!
//! With d constant and ε = d − d̂, the observer gives ε̇ = −X⁻¹M(q)⁻¹ε. For a diagonal X > 0
//! take u = X^{1/2}ε and V = |u|² = εᵀXε: V̇ = −2uᵀ(S M S)⁻¹u with S = X^{1/2}, so
//! |u(t)| ≤ e^{−γt}|u(0)| with γ = 1 / max_q λ_max(S M(q) S), whatever q̇ does. Ref. [30]
//! states its condition with V = εᵀXᵀM X ε instead: V̇ = −εᵀ(X + Xᵀ − XᵀṀX)ε, so it asks
//! X + Xᵀ − XᵀṀX ≥ Γ > 0, which needs a bound on Ṁ; [`ObserverBound::gamma_30`] reports
//! its smallest Γ at the URDF's velocity limits.

#![allow(clippy::needless_range_loop)] // matrix code reads best with indices

use super::linalg::{self, Mat, Vec8};
use super::{ArmDesign, ArmError, JointPid};
use crate::ad::dual;
use crate::rigid::{Chain, MAX_DOF};

/// What [`observer_bound`] found over the joint ranges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverBound {
    /// The smallest eigenvalue of M over the samples (kg·m² or kg).
    pub m_min: f64,
    /// The largest eigenvalue of M over the samples.
    pub m_max: f64,
    /// Each joint's largest M_ii over the samples.
    pub m_diag_max: Vec8,
    /// The X chosen: x_i = 1/(rate·M_ii(q0)), the rate asked for on each joint's own inertia
    /// at the start pose.
    pub x: Vec8,
    /// The rate (1/s) X guarantees: γ = 1/max λ_max(X^{1/2} M X^{1/2}), in the norm |X^{1/2}ε|.
    pub rate: f64,
    /// The bound of ‖Ṁ‖₂ at the velocity limits, Σ_k |q̇_k|max ‖∂M/∂q_k‖₂, maximised over the
    /// samples.
    pub mdot_max: f64,
    /// Ref. [30]'s condition at the velocity limits: the smallest Γ = 2 x_min − x_max²·‖Ṁ‖
    /// (> 0: the condition holds).
    pub gamma_30: f64,
    /// How many poses were sampled.
    pub samples: usize,
}

/// The first primes, one Halton base per joint.
const PRIMES: [u32; MAX_DOF] = [2, 3, 5, 7, 11, 13, 17, 19];

fn halton(mut i: u32, base: u32) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= base as f64;
        r += f * (i % base) as f64;
        i /= base;
    }
    r
}

/// Samples M over the box `ranges` (one `[lo, hi]` per joint; a continuous joint's is
/// `[−π, π]`) at `samples` Halton points and the box's centre, picks X for the observer rate
/// `rate` (1/s) on each joint's inertia at the start pose `q0` and reports what it guarantees
/// over the whole box; `qd_max` (per joint) bounds Ṁ for ref. [30]'s
/// condition. Refused when M is not positive definite at a sampled pose.
pub fn observer_bound(
    chain: &Chain,
    q0: &[f64],
    ranges: &[[f64; 2]],
    qd_max: &[f64],
    rate: f64,
    samples: usize,
) -> Result<ObserverBound, ArmError> {
    observer_bound_per_joint(chain, q0, ranges, qd_max, &[rate; MAX_DOF], samples)
}

/// [`observer_bound`] with a rate of its own for each joint (`rates[i]`, 1/s): x_i =
/// 1/(rates[i]·M_ii(q0)).
pub fn observer_bound_per_joint(
    chain: &Chain,
    q0: &[f64],
    ranges: &[[f64; 2]],
    qd_max: &[f64],
    rates: &[f64],
    samples: usize,
) -> Result<ObserverBound, ArmError> {
    let n = chain.dof();
    if let Some((joint, &value)) = rates
        .iter()
        .take(n)
        .enumerate()
        .find(|(_, r)| !(r.is_finite() && **r > 0.0))
    {
        return Err(ArmError::Gain {
            name: "observer rate",
            joint,
            value,
        });
    }
    let pose = |k: usize| -> Vec8 {
        core::array::from_fn(|i| {
            if i >= n {
                return 0.0;
            }
            let [lo, hi] = ranges[i];
            let t = if k == 0 {
                0.5
            } else {
                halton(k as u32, PRIMES[i])
            };
            lo + t * (hi - lo)
        })
    };
    let mut out = ObserverBound {
        m_min: f64::INFINITY,
        m_max: 0.0,
        m_diag_max: [0.0; MAX_DOF],
        x: [0.0; MAX_DOF],
        rate: 0.0,
        mdot_max: 0.0,
        gamma_30: 0.0,
        samples: samples + 1,
    };
    // First pass: the eigenvalue bounds and the diagonal maxima, which choose X.
    for k in 0..=samples {
        let q = pose(k);
        let m = chain.mass_matrix(&q);
        if let Some(l) = (1..=n).find(|&l| linalg::cholesky(&m, l).is_none()) {
            return Err(ArmError::Singular { joint: l - 1 });
        }
        let (lo, hi) = linalg::extreme_eigenvalues(&m, n);
        out.m_min = out.m_min.min(lo);
        out.m_max = out.m_max.max(hi);
        for i in 0..n {
            out.m_diag_max[i] = out.m_diag_max[i].max(m[i][i]);
        }
    }
    let m0 = chain.mass_matrix(q0);
    for i in 0..n {
        out.x[i] = 1.0 / (rates[i] * m0[i][i]);
    }
    let (x_min, x_max) = out.x[..n]
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    // Second pass: λ_max(S M S) and the bound of Ṁ.
    let mut worst = 0.0f64;
    for k in 0..=samples {
        let q = pose(k);
        let m = chain.mass_matrix(&q);
        let mut sms: Mat = [[0.0; MAX_DOF]; MAX_DOF];
        for i in 0..n {
            for j in 0..n {
                sms[i][j] = crate::math::sqrt(out.x[i] * out.x[j]) * m[i][j];
            }
        }
        worst = worst.max(linalg::extreme_eigenvalues(&sms, n).1);
        let mut mdot = 0.0;
        for (kk, &vmax) in qd_max.iter().enumerate().take(n) {
            let qd: [_; MAX_DOF] =
                core::array::from_fn(|i| dual(q[i], if i == kk { 1.0 } else { 0.0 }));
            let dm = chain.mass_matrix(&qd);
            let d: Mat = core::array::from_fn(|i| core::array::from_fn(|j| dm[i][j].c[1]));
            let (lo, hi) = linalg::extreme_eigenvalues(&d, n);
            mdot += vmax.abs() * lo.abs().max(hi.abs());
        }
        out.mdot_max = out.mdot_max.max(mdot);
    }
    out.rate = 1.0 / worst;
    out.gamma_30 = 2.0 * x_min - x_max * x_max * out.mdot_max;
    Ok(out)
}

/// The PID per joint matched to the design's poles at the start pose `q0`: joint i seen as
/// `M_ii(q0) q̈_i + G_ii q_i = τ_i` (G = ∂g/∂q at q0, gravity's stiffness) closed by
/// `kp e + ki ∫e + kd ė` has the characteristic polynomial
/// `M_ii s³ + kd s² + (kp + G_ii) s + ki`; matching `M_ii (s² + k1 s + k0)(s + 1/(x_i M_ii))`
/// — the NGPC error poles and the observer's pole, where the PID predictive form puts them —
/// gives `kp = M_ii k0 + k1/x_i − G_ii`, `ki = k0/x_i`, `kd = M_ii k1 + 1/x_i` (the SISO
/// `PidGains::pole_matched` per joint). Refused when a gain comes out ≤ 0.
pub fn pole_matched_pid(
    chain: &Chain,
    q0: &[f64],
    design: &ArmDesign,
) -> Result<[JointPid; MAX_DOF], ArmError> {
    let n = chain.dof();
    let m = chain.mass_matrix(q0);
    let mut out = [JointPid::default(); MAX_DOF];
    for i in 0..n {
        let q: [_; MAX_DOF] = core::array::from_fn(|k| {
            dual(
                if k < n { q0[k] } else { 0.0 },
                if k == i { 1.0 } else { 0.0 },
            )
        });
        let g = chain.bias(&q, &[dual(0.0, 0.0); MAX_DOF]);
        let stiffness = g[i].c[1];
        let (k0, k1, x) = (design.k0[i], design.k1[i], design.x[i]);
        let g = JointPid {
            kp: m[i][i] * k0 + k1 / x - stiffness,
            ki: k0 / x,
            kd: m[i][i] * k1 + 1.0 / x,
        };
        for (name, value) in [("kp", g.kp), ("ki", g.ki), ("kd", g.kd)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ArmError::Gain {
                    name,
                    joint: i,
                    value,
                });
            }
        }
        out[i] = g;
    }
    Ok(out)
}
