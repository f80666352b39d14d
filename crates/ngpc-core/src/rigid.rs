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

fn transpose<S: Scalar>(m: &M3<S>) -> M3<S> {
    [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ]
}

fn add_m3<S: Scalar>(a: M3<S>, b: M3<S>) -> M3<S> {
    [add(a[0], b[0]), add(a[1], b[1]), add(a[2], b[2])]
}

/// `S(x) = |x|²·1 − x xᵀ`, scaled by `k`.
fn parallel<S: Scalar>(x: V<S>, k: S) -> M3<S> {
    let xx = dot(x, x);
    let mut out = [[S::cst(0.0); 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, o) in row.iter_mut().enumerate() {
            let d = if i == j { xx } else { S::cst(0.0) };
            *o = (d - x[i] * x[j]) * k;
        }
    }
    out
}

/// Steiner: the inertia about the frame's origin of a body of mass `m` whose inertia about its
/// centre of mass `c` is `ic`, `I_o = I_c + m·S(c)`.
fn steiner<S: Scalar>(ic: M3<S>, m: S, c: V<S>) -> M3<S> {
    add_m3(ic, parallel(c, m))
}

/// A body's inertia `io` about its frame's origin (mass `m`, first moment `h`, all in the
/// parent's coordinates), moved to the parent's origin, the body's origin at `p`:
/// `I_O' = I_O + m·(S(c + p) − S(c))`, which in m and h = m·c is
/// `2(h·p)·1 − (h pᵀ + p hᵀ) + m·S(p)`, linear in (m, h) and safe at m = 0.
fn add_moved<S: Scalar>(io: M3<S>, m: S, h: V<S>, p: V<S>) -> M3<S> {
    let hp = dot(h, p);
    let mut out = parallel(p, m);
    for (i, row) in out.iter_mut().enumerate() {
        for (j, o) in row.iter_mut().enumerate() {
            let d = if i == j { hp + hp } else { S::cst(0.0) };
            *o = *o + io[i][j] + d - h[i] * p[j] - p[i] * h[j];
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
            let (rot, pos) = self.joint_transform(i, q[i]);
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

    /// M(q) by the composite-rigid-body algorithm: each link's composite inertia (itself and
    /// every link it carries, about its own origin, in its own frame), then column j is the
    /// force a unit acceleration of joint j asks of composite j, carried down to each joint
    /// below it. O(n²), against the n inverse-dynamics passes of
    /// [`Chain::mass_matrix_by_columns`], which the tests hold it to.
    pub fn mass_matrix<S: Scalar>(&self, q: &[S]) -> [[S; MAX_DOF]; MAX_DOF] {
        let zero = S::cst(0.0);
        let n = self.n;
        // Each link's frame in its parent's: rotation (columns = its axes) and origin.
        let mut rot = [[[zero; 3]; 3]; MAX_DOF];
        let mut pos = [[zero; 3]; MAX_DOF];
        for i in 0..n {
            (rot[i], pos[i]) = self.joint_transform(i, q[i]);
        }
        // Composite inertias about each link's origin, as (mass, first moment m·c, I_o): the
        // form in which two bodies' inertias add.
        let mut comp = [(zero, [zero; 3], [[zero; 3]; 3]); MAX_DOF];
        for i in (0..n).rev() {
            let j = &self.joints[i];
            let m = S::cst(j.mass);
            let h = scale(v::<S>(j.com), m);
            let io = steiner(mat::<S>(j.inertia), m, v::<S>(j.com));
            let mut c = (m, h, io);
            if i + 1 < n {
                let (mc, hc, ic) = comp[i + 1];
                let (r, p) = (&rot[i + 1], pos[i + 1]);
                // The child's composite in this frame: turned, then moved by p.
                let hr = mul(r, hc);
                let ir = matmul(&matmul(r, &ic), &transpose(r));
                let moved = add_moved(ir, mc, hr, p);
                c.0 = c.0 + mc;
                c.1 = add(c.1, add(hr, scale(p, mc)));
                c.2 = add_m3(c.2, moved);
            }
            comp[i] = c;
        }
        let mut mm = [[zero; MAX_DOF]; MAX_DOF];
        for j in 0..n {
            let (m, h, io) = comp[j];
            let z = v::<S>(self.joints[j].axis);
            // The spatial force (moment about the origin, force) of a unit motion along s_j.
            let (mut nn, mut f) = match self.joints[j].kind {
                JointKind::Revolute => (mul(&io, z), cross(z, h)),
                JointKind::Prismatic => (cross(h, z), scale(z, m)),
            };
            for i in (0..=j).rev() {
                let zi = v::<S>(self.joints[i].axis);
                let x = match self.joints[i].kind {
                    JointKind::Revolute => dot(nn, zi),
                    JointKind::Prismatic => dot(f, zi),
                };
                mm[i][j] = x;
                mm[j][i] = x;
                if i > 0 {
                    // Into the parent's frame.
                    let fr = mul(&rot[i], f);
                    nn = add(mul(&rot[i], nn), cross(pos[i], fr));
                    f = fr;
                }
            }
        }
        mm
    }

    /// Link i's frame in its parent's at `qi`: the rotation (columns = its axes) and origin.
    fn joint_transform<S: Scalar>(&self, i: usize, qi: S) -> (M3<S>, V<S>) {
        let j = &self.joints[i];
        let r0 = mat::<S>(j.origin_rot);
        match j.kind {
            JointKind::Revolute => (matmul(&r0, &rotation(j.axis, qi)), v(j.origin_xyz)),
            JointKind::Prismatic => (r0, add(v(j.origin_xyz), mul(&r0, scale(v(j.axis), qi)))),
        }
    }

    /// The same chain with every link's mass and inertia scaled by `k` (a stated model error).
    pub fn scaled(&self, k: f64) -> Self {
        let mut out = *self;
        for j in out.joints.iter_mut().take(self.n) {
            j.mass *= k;
            j.inertia = j.inertia.map(|row| row.map(|x| x * k));
        }
        out
    }

    /// The same chain with a point mass `mass` (kg) fixed at `at` (m) in the frame of the link
    /// joint `i` moves (a payload): that link's mass, centre of mass and inertia about it
    /// combined with the point's by Steiner's theorem.
    pub fn with_point_mass(&self, i: usize, mass: f64, at: [f64; 3]) -> Self {
        let mut out = *self;
        if i >= self.n || mass == 0.0 {
            return out;
        }
        let j = &mut out.joints[i];
        let total = j.mass + mass;
        let com: [f64; 3] = core::array::from_fn(|k| (j.mass * j.com[k] + mass * at[k]) / total);
        let d_link: [f64; 3] = core::array::from_fn(|k| j.com[k] - com[k]);
        let d_point: [f64; 3] = core::array::from_fn(|k| at[k] - com[k]);
        let a = parallel::<f64>(d_link, j.mass);
        let b = parallel::<f64>(d_point, mass);
        j.inertia =
            core::array::from_fn(|r| core::array::from_fn(|c| j.inertia[r][c] + a[r][c] + b[r][c]));
        j.mass = total;
        j.com = com;
        out
    }

    /// The joints, base to tip.
    pub fn joints(&self) -> &[Joint] {
        &self.joints[..self.n]
    }

    /// Gravity in the base frame, m/s².
    pub fn gravity(&self) -> [f64; 3] {
        self.gravity
    }

    /// The pose of each link's frame in the base frame at `q`: origin and rotation (columns =
    /// the link's axes in base coordinates).
    pub fn link_poses(&self, q: &[f64]) -> [([f64; 3], [[f64; 3]; 3]); MAX_DOF] {
        let mut out = [([0.0; 3], [[0.0; 3]; 3]); MAX_DOF];
        let mut r: M3<f64> = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut p = [0.0; 3];
        for (i, slot) in out.iter_mut().enumerate().take(self.n) {
            let (ri, pi) = self.joint_transform(i, q[i]);
            p = add(p, mul(&r, pi));
            r = matmul(&r, &ri);
            *slot = (p, r);
        }
        out
    }

    /// M(q) column by column: column j is the inverse dynamics of q̈ = e_j, at rest, without
    /// gravity (n passes; the second formulation [`Chain::mass_matrix`] is held to).
    pub fn mass_matrix_by_columns<S: Scalar>(&self, q: &[S]) -> [[S; MAX_DOF]; MAX_DOF] {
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
pub(crate) mod tests {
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

    /// CRBA against the n inverse-dynamics passes, on spatial chains of 1 to 8 joints with
    /// turned origins, tilted axes, both kinds and full inertia tensors: to 1e-12, symmetric.
    #[test]
    fn the_composite_rigid_body_mass_matrix_is_the_column_by_column_one() {
        for n in 1..=MAX_DOF {
            let ch = spatial_chain(n, 17 + n as u64);
            let q: [f64; MAX_DOF] = core::array::from_fn(|i| 0.37 * i as f64 - 1.1);
            let (a, b) = (ch.mass_matrix(&q), ch.mass_matrix_by_columns(&q));
            for i in 0..n {
                for j in 0..n {
                    let scale = 1.0 + b[i][j].abs();
                    assert!(
                        (a[i][j] - b[i][j]).abs() < 1e-12 * scale,
                        "n {n}: M[{i}][{j}]"
                    );
                    assert!((a[i][j] - a[j][i]).abs() < 1e-12 * scale, "n {n}: symmetry");
                }
            }
        }
    }

    /// The kinetic energy ½ q̇ᵀ M q̇ equals Σ ½ (m |v_c|² + ωᵀ I ω) over the links, with the
    /// link velocities from the poses by finite differences (a third reading of M).
    #[test]
    fn half_qd_m_qd_is_the_links_kinetic_energy() {
        let ch = spatial_chain(6, 5);
        let q: [f64; MAX_DOF] = core::array::from_fn(|i| 0.21 * i as f64 - 0.4);
        let qd: [f64; MAX_DOF] = core::array::from_fn(|i| 0.5 - 0.13 * i as f64);
        let m = ch.mass_matrix(&q);
        let want: f64 = (0..6)
            .map(|i| (0..6).map(|j| 0.5 * qd[i] * m[i][j] * qd[j]).sum::<f64>())
            .sum();
        let h = 1e-6;
        let at = |s: f64| {
            ch.link_poses(&core::array::from_fn::<f64, MAX_DOF, _>(|i| {
                q[i] + s * qd[i]
            }))
        };
        let (p1, p0) = (at(h), at(-h));
        let mut got = 0.0;
        for (i, j) in ch.joints().iter().enumerate() {
            let (o1, r1) = p1[i];
            let (o0, r0) = p0[i];
            let c1 = add(o1, mul(&r1, j.com));
            let c0 = add(o0, mul(&r0, j.com));
            let vc = [0, 1, 2].map(|k| (c1[k] - c0[k]) / (2.0 * h));
            // ω× = Ṙ Rᵀ (base coordinates), then into the link's frame.
            let (_, r) = ch.link_poses(&q)[i];
            let rd: [[f64; 3]; 3] = core::array::from_fn(|a| {
                core::array::from_fn(|b| (r1[a][b] - r0[a][b]) / (2.0 * h))
            });
            let w = matmul(&rd, &transpose(&r));
            let w_link = mul_t(&r, [w[2][1], w[0][2], w[1][0]]);
            got += 0.5 * j.mass * dot(vc, vc) + 0.5 * dot(w_link, mul(&j.inertia, w_link));
        }
        assert!((got - want).abs() < 1e-7 * want, "{got} against {want}");
    }

    /// A deterministic spatial chain of `n` joints (a small LCG picks the numbers).
    pub(crate) fn spatial_chain(n: usize, seed: u64) -> Chain {
        let mut x = seed;
        let mut r = move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let joints: [Joint; MAX_DOF] = core::array::from_fn(|_| {
            let axis = {
                let a = [r(), r(), 1.0 + r().abs()];
                let l = crate::math::sqrt(dot(a, a));
                a.map(|c| c / l)
            };
            let turn = rotation([0.0, 0.0, 1.0], r() * 3.0);
            let tilt = rotation([1.0, 0.0, 0.0], r() * 1.5);
            let (a, b, c) = (0.02 + 0.02 * r().abs(), 0.03 + 0.02 * r().abs(), 0.01 * r());
            Joint {
                kind: if r() > 0.3 {
                    JointKind::Prismatic
                } else {
                    JointKind::Revolute
                },
                origin_xyz: [0.3 * r(), 0.2 * r(), 0.1 + 0.3 * r().abs()],
                origin_rot: matmul(&turn, &tilt),
                axis,
                mass: 0.5 + 2.0 * r().abs(),
                com: [0.1 * r(), 0.1 * r(), 0.15 * r()],
                inertia: [[a, c, 0.0], [c, b, 0.0], [0.0, 0.0, a + 0.01]],
            }
        });
        Chain::new(&joints[..n], [0.0, 0.0, -9.81]).unwrap()
    }

    /// A point mass adds mass·Jᵀ J to M (J its point's Jacobian, by finite differences of the
    /// link poses), and a scaled chain's M and bias scale with it.
    #[test]
    fn a_payload_adds_its_jacobian_inertia_and_a_scale_scales() {
        let ch = spatial_chain(4, 9);
        let (mp, at) = (0.7, [0.1, -0.05, 0.2]);
        let with = ch.with_point_mass(2, mp, at);
        let q = [0.3, -0.2, 0.5, 1.1, 0.0, 0.0, 0.0, 0.0];
        let point = |q: &[f64; MAX_DOF]| {
            let (o, r) = ch.link_poses(q)[2];
            add(o, mul(&r, at))
        };
        let h = 1e-6;
        let jac: [[f64; 3]; 4] = core::array::from_fn(|k| {
            let (mut a, mut b) = (q, q);
            a[k] += h;
            b[k] -= h;
            let (pa, pb) = (point(&a), point(&b));
            [0, 1, 2].map(|c| (pa[c] - pb[c]) / (2.0 * h))
        });
        let (m0, m1) = (ch.mass_matrix(&q), with.mass_matrix(&q));
        for i in 0..4 {
            for j in 0..4 {
                let want = m0[i][j] + mp * dot(jac[i], jac[j]);
                assert!(
                    (m1[i][j] - want).abs() < 1e-8,
                    "M[{i}][{j}]: {} against {want}",
                    m1[i][j]
                );
            }
        }
        let s = ch.scaled(1.2);
        let (ms, bs, b0) = (s.mass_matrix(&q), s.bias(&q, &q), ch.bias(&q, &q));
        for i in 0..4 {
            assert!((bs[i] - 1.2 * b0[i]).abs() < 1e-12 * (1.0 + b0[i].abs()));
            for j in 0..4 {
                assert!((ms[i][j] - 1.2 * m0[i][j]).abs() < 1e-12 * (1.0 + m0[i][j].abs()));
            }
        }
    }

    #[test]
    fn a_chain_is_refused_without_joints_or_with_a_bent_axis() {
        assert_eq!(Chain::new(&[], [0.0; 3]), Err(ChainError::Joints(0)));
        let mut j = chain(&ARM).joints[0];
        j.axis = [0.0, 0.0, 2.0];
        assert_eq!(Chain::new(&[j], [0.0; 3]), Err(ChainError::Axis(0, 2.0)));
    }
}
