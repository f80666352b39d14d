//! Exact linearisation: the model's quantities and the control laws along one direction, by
//! forward-mode automatic differentiation (never finite differences).
//!
//! A control law reads a model only through [`Quantities`] — `L_f^i h(x)` for `i ≤ ρ`, `G1(x)`
//! and `G2(x)` — and each controller writes its law once, generic over a [`Scalar`]. Run on
//! `f64` it is the control update; run on a [`Dual`] (a value and one directional derivative)
//! with the state, ξ and the applied u seeded along a direction it gives that column of the
//! law's Jacobian, exactly. [`quantities`] makes the model's side for any scalar: the Lie
//! derivatives as Taylor coefficients of `h(x(t))` along `ẋ = f(x)` (a [`Jet`] in t), and
//! `G1 = d/dε L_f^{ρ−1} h(x + ε·g(x))` at ε = 0 (a second, inner jet in ε), likewise `G2` along
//! p, so nothing needs a gradient and every level nests.

use crate::ad::{Derivatives, Fields, Jet, Scalar};
use crate::control::{ControlOutput, RefSample};
use crate::model::{MAX_RELATIVE_DEGREE, MAX_STATE};

/// A dual number `v + d·ε` (ε² = 0): a value and one directional derivative.
pub type Dual = Jet<f64, 2>;

/// The dual number `v + d·ε`.
#[inline]
pub fn dual(v: f64, d: f64) -> Dual {
    Jet { c: [v, d] }
}

/// What a control law reads of its model at one state, in any scalar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantities<T> {
    /// `L_f^i h(x)` for `i = 0..=ρ` (zero above).
    pub lie: [T; MAX_RELATIVE_DEGREE + 1],
    /// `G1 = L_g L_f^{ρ−1} h(x)`.
    pub g1: T,
    /// `G2 = L_p L_f^{ρ−1} h(x)`.
    pub g2: T,
}

impl From<&Derivatives> for Quantities<f64> {
    #[inline]
    fn from(d: &Derivatives) -> Self {
        Self {
            lie: d.lie,
            g1: d.g1,
            g2: d.g2,
        }
    }
}

/// Length of the series in t: orders 0 to [`MAX_RELATIVE_DEGREE`].
const LEN: usize = MAX_RELATIVE_DEGREE + 1;

#[inline]
fn factorial(n: usize) -> f64 {
    (1..=n).map(|k| k as f64).product()
}

/// The Taylor series in t of `h(x(t))` along `ẋ = f(x)` from `x`, exact to `order`:
/// coefficient i is `L_f^i h(x)/i!`.
fn output_series<M: Fields + ?Sized, S: Scalar>(m: &M, x: &[S], order: usize) -> Jet<S, LEN> {
    let n = m.dim();
    let mut xs = [Jet::<S, LEN>::cst(0.0); MAX_STATE];
    for (xi, v) in xs.iter_mut().zip(&x[..n]) {
        xi.c[0] = *v;
    }
    let mut fx = [Jet::<S, LEN>::cst(0.0); MAX_STATE];
    // Coefficient k of f(x(t)) needs those of x(t) up to k only, so each pass adds one order.
    for k in 0..order.min(LEN - 1) {
        m.f(&xs[..n], &mut fx[..n]);
        for (xi, fi) in xs.iter_mut().zip(&fx[..n]) {
            xi.c[k + 1] = fi.c[k].mul_cst(1.0 / (k + 1) as f64);
        }
    }
    m.h(&xs[..n])
}

/// `L_v L_f^{ρ−1} h(x)` for the field v that `field` writes: `d/dε L_f^{ρ−1} h(x + ε·v(x))`.
fn field_gain<M: Fields + ?Sized, T: Scalar>(
    m: &M,
    x: &[T],
    rho: usize,
    field: impl Fn(&M, &[T], &mut [T]),
) -> T {
    let n = m.dim();
    let mut v = [T::cst(0.0); MAX_STATE];
    field(m, &x[..n], &mut v[..n]);
    let mut xe = [Jet::<T, 2>::cst(0.0); MAX_STATE];
    for i in 0..n {
        xe[i] = Jet { c: [x[i], v[i]] };
    }
    let y = output_series(m, &xe[..n], rho - 1);
    y.c[rho - 1].c[1].mul_cst(factorial(rho - 1))
}

/// The [`Quantities`] of a model of relative degree `rho` at a state given in any scalar.
pub fn quantities<M: Fields + ?Sized, T: Scalar>(m: &M, x: &[T], rho: usize) -> Quantities<T> {
    let rho = rho.clamp(1, MAX_RELATIVE_DEGREE);
    let y = output_series(m, x, rho);
    let mut lie = [T::cst(0.0); MAX_RELATIVE_DEGREE + 1];
    for (i, l) in lie.iter_mut().enumerate().take(rho + 1) {
        *l = y.c[i].mul_cst(factorial(i));
    }
    Quantities {
        lie,
        g1: field_gain(m, x, rho, |m, x, o| m.g(x, o)),
        g2: field_gain(m, x, rho, |m, x, o| m.p(x, o)),
    }
}

/// Where [`fields`] writes f, g and p (each `[..n]`).
pub type FieldsOut<'a> = (&'a mut [Dual], &'a mut [Dual], &'a mut [Dual]);

/// f, g and p of a model at a dual state, into `out.0`, `out.1`, `out.2` (`[..n]`).
pub fn fields<M: Fields + ?Sized>(m: &M, x: &[Dual], out: FieldsOut<'_>) {
    let n = m.dim();
    m.f(&x[..n], &mut out.0[..n]);
    m.g(&x[..n], &mut out.1[..n]);
    m.p(&x[..n], &mut out.2[..n]);
}

/// What a controller's law and state are differentiated at: the measured state, ξ and the
/// applied u as dual numbers (their derivative parts the direction), the reference constant.
#[derive(Clone, Copy, Debug)]
pub struct TangentInput<'a> {
    /// Time in s.
    pub time_s: f64,
    /// The control period in s.
    pub period_s: f64,
    /// The measured state.
    pub state: &'a [Dual],
    /// The reference with its derivatives.
    pub reference: &'a RefSample,
    /// The controller's state ξ.
    pub xi: Dual,
    /// The u the actuator applied (what the state's update reads).
    pub u_applied: Dual,
}

/// A controller's law and state update along the direction of a [`TangentInput`]: each
/// value's derivative part is that directional derivative.
#[derive(Clone, Copy, Debug)]
pub struct Tangent {
    /// The law's output (u and its terms).
    pub out: ControlOutput<Dual>,
    /// `dξ/dt` (the continuous loop's).
    pub rate: Dual,
    /// ξ one control period later (the sampled loop's update).
    pub next: Dual,
}

impl Tangent {
    /// The tangent of a form whose state is an integral advanced by explicit Euler (the
    /// trait's default `advance`): `ξ⁺ = ξ + T·ξ̇`.
    #[inline]
    pub fn euler(out: ControlOutput<Dual>, rate: Dual, input: &TangentInput<'_>) -> Self {
        Self {
            out,
            rate,
            next: input.xi + rate.mul_cst(input.period_s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ad::derivatives;

    /// A 3-state model with every kind of term: `ẋ0 = x1`, `ẋ1 = x2 − sin x0·x1`,
    /// `ẋ2 = −x2 + x0²`, `g = (0, 0, 1 + x0²)`, `p = (0, 1, 0)`, `y = x0 + 0.1·x0³`.
    struct Chain;
    impl Fields for Chain {
        fn dim(&self) -> usize {
            3
        }
        fn f<S: Scalar>(&self, x: &[S], out: &mut [S]) {
            out[0] = x[1];
            out[1] = x[2] - x[0].sin() * x[1];
            out[2] = -x[2] + x[0] * x[0];
        }
        fn g<S: Scalar>(&self, x: &[S], out: &mut [S]) {
            out[0] = S::cst(0.0);
            out[1] = S::cst(0.0);
            out[2] = (x[0] * x[0]).add_cst(1.0);
        }
        fn p<S: Scalar>(&self, _x: &[S], out: &mut [S]) {
            out[0] = S::cst(0.0);
            out[1] = S::cst(1.0);
            out[2] = S::cst(0.0);
        }
        fn h<S: Scalar>(&self, x: &[S]) -> S {
            x[0] + x[0].powi(3).mul_cst(0.1)
        }
    }

    #[test]
    fn the_nested_jets_give_what_the_gradient_pass_gives() {
        for x in [[0.3, -0.2, 0.5], [-1.1, 0.7, 0.0], [0.0, 0.0, 0.0]] {
            let d = derivatives::<Chain, 3, 3>(&Chain, &x);
            let q = quantities(&Chain, &x, 3);
            for i in 0..=3 {
                assert!((q.lie[i] - d.lie[i]).abs() <= 1e-12 * (1.0 + d.lie[i].abs()));
            }
            assert!((q.g1 - d.g1).abs() <= 1e-12 * (1.0 + d.g1.abs()));
            assert!((q.g2 - d.g2).abs() <= 1e-12 * (1.0 + d.g2.abs()));
        }
    }

    #[test]
    fn a_dual_state_differentiates_every_quantity() {
        // d/dx0 of L_f^3 h, G1 against a second-order-accurate central difference of the
        // gradient pass (the independent formulation; its own error is ~1e-9 here).
        let x = [0.3, -0.2, 0.5];
        let xd = [dual(x[0], 1.0), dual(x[1], 0.0), dual(x[2], 0.0)];
        let q = quantities(&Chain, &xd, 3);
        let h = 1e-5;
        let at = |dx: f64| derivatives::<Chain, 3, 3>(&Chain, &[x[0] + dx, x[1], x[2]]);
        let (a, b) = (at(h), at(-h));
        let fd = |p: f64, m: f64| (p - m) / (2.0 * h);
        assert!((q.lie[3].c[1] - fd(a.lie[3], b.lie[3])).abs() < 1e-6);
        assert!((q.g1.c[1] - fd(a.g1, b.g1)).abs() < 1e-6);
        assert!((q.lie[3].c[0] - derivatives::<Chain, 3, 3>(&Chain, &x).lie[3]).abs() < 1e-12);
    }
}
