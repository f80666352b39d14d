//! Rigid-body dynamics of a fixed-base serial chain: the inverse dynamics
//! τ = M(q) q̈ + C(q, q̇) q̇ + g(q) by the recursive Newton–Euler algorithm, and from it the
//! mass matrix M(q) and the bias C(q, q̇) q̇ + g(q) — what a manipulator controller of the
//! paper's family needs of its nominal model (the first piece of the robot work: no controller
//! uses it yet).
//!
//! Generic over the scalar ([`Scalar`]), so the automatic differentiation the formula models use
//! gives its derivatives; no allocation, at most [`MAX_DOF`] joints.
//!
//! Conventions (those of a URDF joint): joint `i` sits in the frame of link `i − 1` (the base
//! for the first) at `origin_xyz`, its frame turned from the parent's by `origin_rot` (the
//! joint frame's axes in the parent's coordinates, column by column); it turns about (revolute)
//! or slides along (prismatic) its unit `axis`, given in its own frame, and link `i`'s frame is
//! the joint frame so moved. Each link's centre of mass `com` and its inertia about the centre of
//! mass `inertia` are in the link's frame.

use crate::ad::Scalar;

/// The most joints a chain may have.
pub const MAX_DOF: usize = 8;

/// How a joint moves its child link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Turns about its axis by q (rad).
    Revolute,
    /// Slides along its axis by q (m).
    Prismatic,
}

/// One joint and the link it carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint {
    /// How it moves.
    pub kind: JointKind,
    /// Its origin in the parent link's frame, m.
    pub origin_xyz: [f64; 3],
    /// Its frame's axes in the parent's coordinates (columns), at q = 0.
    pub origin_rot: [[f64; 3]; 3],
    /// The unit axis in its own frame.
    pub axis: [f64; 3],
    /// The child link's mass, kg.
    pub mass: f64,
    /// The child link's centre of mass in its frame, m.
    pub com: [f64; 3],
    /// The child link's inertia about its centre of mass, in its frame, kg·m².
    pub inertia: [[f64; 3]; 3],
}

/// A fixed-base serial chain of at most [`MAX_DOF`] joints, under gravity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chain {
    joints: [Joint; MAX_DOF],
    n: usize,
    /// Gravity in the base frame, m/s².
    gravity: [f64; 3],
}

/// Why a chain was refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ChainError {
    /// More joints than [`MAX_DOF`], or none.
    #[error("a chain has 1 to {MAX_DOF} joints, not {0}")]
    Joints(usize),
    /// A joint's axis is not a unit vector (its index, its length).
    #[error("joint {0}: its axis must be a unit vector (its length is {1})")]
    Axis(usize, f64),
    /// A link's mass is not finite and ≥ 0 (its index).
    #[error("joint {0}: the link's mass must be finite and >= 0 kg")]
    Mass(usize),
}

type V<S> = [S; 3];
type M3<S> = [[S; 3]; 3];

fn v<S: Scalar>(a: [f64; 3]) -> V<S> {
    [S::cst(a[0]), S::cst(a[1]), S::cst(a[2])]
}

fn add<S: Scalar>(a: V<S>, b: V<S>) -> V<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale<S: Scalar>(a: V<S>, k: S) -> V<S> {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn cross<S: Scalar>(a: V<S>, b: V<S>) -> V<S> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot<S: Scalar>(a: V<S>, b: V<S>) -> S {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `m · a`.
fn mul<S: Scalar>(m: &M3<S>, a: V<S>) -> V<S> {
    [dot(m[0], a), dot(m[1], a), dot(m[2], a)]
}

/// `mᵀ · a`.
fn mul_t<S: Scalar>(m: &M3<S>, a: V<S>) -> V<S> {
    let col = |j: usize| [m[0][j], m[1][j], m[2][j]];
    [dot(col(0), a), dot(col(1), a), dot(col(2), a)]
}

fn matmul<S: Scalar>(a: &M3<S>, b: &M3<S>) -> M3<S> {
    let mut out = [[S::cst(0.0); 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

fn mat<S: Scalar>(m: [[f64; 3]; 3]) -> M3<S> {
    [v(m[0]), v(m[1]), v(m[2])]
}

/// The rotation by `q` about the unit `k` (Rodrigues: I + sin q K + (1 − cos q) K²).
fn rotation<S: Scalar>(k: [f64; 3], q: S) -> M3<S> {
    let (s, c1) = (q.sin(), S::cst(1.0) - q.cos());
    let kk = |i: usize, j: usize| S::cst(k[i] * k[j]);
    let one = |i: usize, j: usize| S::cst(if i == j { 1.0 } else { 0.0 });
    // K = [k]×, K² = k kᵀ − I.
    let kx = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
    let mut r = [[S::cst(0.0); 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = one(i, j) + s * S::cst(kx[i][j]) + c1 * (kk(i, j) - one(i, j));
        }
    }
    r
}

/// What the forward pass leaves for the backward one, per link (in the link's frame).
#[derive(Clone, Copy)]
struct Link<S> {
    /// The link's frame's axes in its parent's coordinates.
    rot: M3<S>,
    /// Its origin in the parent's frame.
    pos: V<S>,
    /// Force and moment (about the centre of mass) its motion needs.
    force: V<S>,
    moment: V<S>,
}

impl Chain {
    /// A chain of `joints` (1 to [`MAX_DOF`]) under `gravity` (base frame, m/s²).
    pub fn new(joints: &[Joint], gravity: [f64; 3]) -> Result<Self, ChainError> {
        if joints.is_empty() || joints.len() > MAX_DOF {
            return Err(ChainError::Joints(joints.len()));
        }
        let mut all = [joints[0]; MAX_DOF];
        for (i, j) in joints.iter().enumerate() {
            let len = crate::math::sqrt(j.axis.iter().map(|a| a * a).sum());
            if (len - 1.0).abs() > 1e-9 {
                return Err(ChainError::Axis(i, len));
            }
            if !(j.mass.is_finite() && j.mass >= 0.0) {
                return Err(ChainError::Mass(i));
            }
            all[i] = *j;
        }
        Ok(Self {
            joints: all,
            n: joints.len(),
            gravity,
        })
    }

    /// Its number of joints.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// The joint torques (N·m) and forces (N) that give the accelerations `qdd` at `q`, `qd`
    /// (the first [`Chain::dof`] entries of each are read): M(q) q̈ + C(q, q̇) q̇ + g(q), by
    /// the recursive Newton–Euler algorithm. `with_gravity` false leaves g(q) out.
    pub fn inverse_dynamics<S: Scalar>(
        &self,
        q: &[S],
        qd: &[S],
        qdd: &[S],
        with_gravity: bool,
    ) -> [S; MAX_DOF] {
        let zero = S::cst(0.0);
        let mut links = [Link {
            rot: [[zero; 3]; 3],
            pos: [zero; 3],
            force: [zero; 3],
            moment: [zero; 3],
        }; MAX_DOF];
        // The base: at rest, accelerating against gravity (so every link feels its weight).
        let (mut w, mut dw) = ([zero; 3], [zero; 3]);
        let mut a = if with_gravity {
            scale(v::<S>(self.gravity), S::cst(-1.0))
        } else {
            [zero; 3]
        };
        for i in 0..self.n {
            let j = &self.joints[i];
            let z = v::<S>(j.axis);
            let r0 = mat::<S>(j.origin_rot);
            let (rot, pos) = match j.kind {
                JointKind::Revolute => (matmul(&r0, &rotation(j.axis, q[i])), v(j.origin_xyz)),
                JointKind::Prismatic => (r0, add(v(j.origin_xyz), mul(&r0, scale(z, q[i])))),
            };
            // The parent's origin acceleration carried to this link's origin, in this frame.
            let carried = add(add(a, cross(dw, pos)), cross(w, cross(w, pos)));
            let (w_in, dw_in) = (mul_t(&rot, w), mul_t(&rot, dw));
            match j.kind {
                JointKind::Revolute => {
                    w = add(w_in, scale(z, qd[i]));
                    dw = add(add(dw_in, scale(z, qdd[i])), cross(w, scale(z, qd[i])));
                    a = mul_t(&rot, carried);
                }
                JointKind::Prismatic => {
                    w = w_in;
                    dw = dw_in;
                    let slide = add(
                        scale(cross(w, scale(z, qd[i])), S::cst(2.0)),
                        scale(z, qdd[i]),
                    );
                    a = add(mul_t(&rot, carried), slide);
                }
            }
            let c = v::<S>(j.com);
            let inertia = mat::<S>(j.inertia);
            let ac = add(add(a, cross(dw, c)), cross(w, cross(w, c)));
            links[i] = Link {
                rot,
                pos,
                force: scale(ac, S::cst(j.mass)),
                moment: add(mul(&inertia, dw), cross(w, mul(&inertia, w))),
            };
        }
        // Backward: what each joint carries, from the tip to the base.
        let mut tau = [zero; MAX_DOF];
        let (mut f, mut n) = ([zero; 3], [zero; 3]);
        for i in (0..self.n).rev() {
            let l = &links[i];
            // The child's force and moment, turned into this link's frame.
            let (f_child, n_child, p_child) = if i + 1 < self.n {
                let c = &links[i + 1];
                (mul(&c.rot, f), mul(&c.rot, n), c.pos)
            } else {
                ([zero; 3], [zero; 3], [zero; 3])
            };
            let com = v::<S>(self.joints[i].com);
            f = add(f_child, l.force);
            n = add(
                add(add(l.moment, n_child), cross(com, l.force)),
                cross(p_child, f_child),
            );
            let z = v::<S>(self.joints[i].axis);
            tau[i] = match self.joints[i].kind {
                JointKind::Revolute => dot(n, z),
                JointKind::Prismatic => dot(f, z),
            };
        }
        tau
    }

    /// M(q): column j is the inverse dynamics of q̈ = e_j, at rest, without gravity.
    pub fn mass_matrix<S: Scalar>(&self, q: &[S]) -> [[S; MAX_DOF]; MAX_DOF] {
        let zero = [S::cst(0.0); MAX_DOF];
        let mut m = [zero; MAX_DOF];
        for j in 0..self.n {
            let mut e = zero;
            e[j] = S::cst(1.0);
            let col = self.inverse_dynamics(q, &zero, &e, false);
            for (i, row) in m.iter_mut().enumerate().take(self.n) {
                row[j] = col[i];
            }
        }
        m
    }

    /// C(q, q̇) q̇ + g(q): the inverse dynamics of q̈ = 0.
    pub fn bias<S: Scalar>(&self, q: &[S], qd: &[S]) -> [S; MAX_DOF] {
        self.inverse_dynamics(q, qd, &[S::cst(0.0); MAX_DOF], true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    /// The textbook planar arm: two revolute joints about z, links of length l1 and l2 along
    /// their x axes, centres of mass at lc1, lc2, inertias I1, I2 about z, gravity along −y.
    struct Arm {
        m: [f64; 2],
        l1: f64,
        lc: [f64; 2],
        i: [f64; 2],
        g: f64,
    }

    const ARM: Arm = Arm {
        m: [1.3, 0.7],
        l1: 0.45,
        lc: [0.2, 0.17],
        i: [0.031, 0.012],
        g: 9.81,
    };

    fn chain(a: &Arm) -> Chain {
        let link = |k: usize, x: f64| Joint {
            kind: JointKind::Revolute,
            origin_xyz: [x, 0.0, 0.0],
            origin_rot: I3,
            axis: [0.0, 0.0, 1.0],
            mass: a.m[k],
            com: [a.lc[k], 0.0, 0.0],
            // Only the z inertia acts in the plane; the others are there to be ignored.
            inertia: [[0.5, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 0.0, a.i[k]]],
        };
        Chain::new(&[link(0, 0.0), link(1, a.l1)], [0.0, -a.g, 0.0]).unwrap()
    }

    /// M, C q̇ and g of the arm in closed form (e.g. Spong, Hutchinson and Vidyasagar, §7.3).
    fn closed_form(a: &Arm, q: [f64; 2], qd: [f64; 2]) -> ([[f64; 2]; 2], [f64; 2], [f64; 2]) {
        let ([m1, m2], [lc1, lc2], [i1, i2], l1) = (a.m, a.lc, a.i, a.l1);
        let c2 = q[1].cos();
        let m11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
        let m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let m22 = m2 * lc2 * lc2 + i2;
        let h = -m2 * l1 * lc2 * q[1].sin();
        let cqd = [
            h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
            -h * qd[0] * qd[0],
        ];
        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        let g = [
            (m1 * lc1 + m2 * l1) * a.g * c1 + m2 * lc2 * a.g * c12,
            m2 * lc2 * a.g * c12,
        ];
        ([[m11, m12], [m12, m22]], cqd, g)
    }

    #[test]
    fn the_two_link_arm_is_its_textbook_closed_form_to_1e_12() {
        let ch = chain(&ARM);
        let poses = [
            ([0.0, 0.0], [0.0, 0.0]),
            ([0.3, -1.1], [0.7, -2.0]),
            ([-2.4, 2.9], [-1.5, 0.4]),
            ([1.57, 0.01], [3.0, 3.0]),
        ];
        for (q, qd) in poses {
            let (m, cqd, g) = closed_form(&ARM, q, qd);
            let mm = ch.mass_matrix(&q);
            let bias = ch.bias(&q, &qd);
            let gravity = ch.bias(&q, &[0.0, 0.0]);
            for i in 0..2 {
                for j in 0..2 {
                    assert!((mm[i][j] - m[i][j]).abs() < 1e-12, "M[{i}][{j}] at {q:?}");
                }
                assert!((gravity[i] - g[i]).abs() < 1e-12, "g[{i}] at {q:?}");
                let c = bias[i] - gravity[i];
                assert!((c - cqd[i]).abs() < 1e-12, "(C q̇)[{i}] at {q:?}, {qd:?}");
            }
        }
    }

    /// On dual numbers the same pass gives the derivative: ∂g/∂q1 of the closed form,
    /// −(m1 lc1 + m2 l1) g sin q1 − m2 lc2 g sin(q1 + q2), to 1e-12.
    #[test]
    fn on_dual_numbers_it_differentiates_gravity_exactly() {
        use crate::ad::{Scalar as _, dual};
        let ch = chain(&ARM);
        let q = [dual(0.3, 1.0), dual(-1.1, 0.0)];
        let z = [dual(0.0, 0.0); 2];
        let g = ch.bias(&q, &z);
        let a = &ARM;
        let s1 = 0.3f64.sin();
        let s12 = (0.3f64 - 1.1).sin();
        let want = -(a.m[0] * a.lc[0] + a.m[1] * a.l1) * a.g * s1 - a.m[1] * a.lc[1] * a.g * s12;
        assert!(
            (g[0].c[1] - want).abs() < 1e-12,
            "{} against {want}",
            g[0].c[1]
        );
        assert!((g[0].value() - closed_form(a, [0.3, -1.1], [0.0; 2]).2[0]).abs() < 1e-12);
    }

    #[test]
    fn inverse_dynamics_is_m_qdd_plus_the_bias() {
        let ch = chain(&ARM);
        let (q, qd, qdd) = ([0.4, -0.9], [1.2, -0.3], [-2.0, 5.0]);
        let tau = ch.inverse_dynamics(&q, &qd, &qdd, true);
        let (m, b) = (ch.mass_matrix(&q), ch.bias(&q, &qd));
        for i in 0..2 {
            let want = m[i][0] * qdd[0] + m[i][1] * qdd[1] + b[i];
            assert!((tau[i] - want).abs() < 1e-12, "τ[{i}]");
        }
    }

    /// A vertical prismatic joint carrying a mass: τ = m (q̈ + g), whatever q and q̇.
    #[test]
    fn a_vertical_slide_carries_its_weight() {
        let j = Joint {
            kind: JointKind::Prismatic,
            origin_xyz: [0.1, 0.0, 0.3],
            origin_rot: I3,
            axis: [0.0, 0.0, 1.0],
            mass: 2.5,
            com: [0.05, 0.0, 0.0],
            inertia: [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]],
        };
        let ch = Chain::new(&[j], [0.0, 0.0, -9.81]).unwrap();
        let tau = ch.inverse_dynamics(&[0.7], &[-0.4], &[1.5], true);
        assert!((tau[0] - 2.5 * (1.5 + 9.81)).abs() < 1e-12, "{}", tau[0]);
    }

    #[test]
    fn a_chain_is_refused_without_joints_or_with_a_bent_axis() {
        assert_eq!(Chain::new(&[], [0.0; 3]), Err(ChainError::Joints(0)));
        let mut j = chain(&ARM).joints[0];
        j.axis = [0.0, 0.0, 2.0];
        assert_eq!(Chain::new(&[j], [0.0; 3]), Err(ChainError::Axis(0, 2.0)));
    }
}
