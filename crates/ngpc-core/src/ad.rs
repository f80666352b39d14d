//! Forward-mode automatic differentiation for the paper's design Step 1: a model writes its
//! drift f, input field g, disturbance field p and output h once, generic over a [`Scalar`],
//! and its Lie derivatives `L_f^i h`, the gains `G1 = L_g L_f^{ρ−1} h`, `G2 = L_p L_f^{ρ−1} h`
//! and the observer's gradient `∂(L_f^{ρ−1} h)/∂x` come from [`derivatives`].
//!
//! How: `L_f^i h(x) = dⁱ/dtⁱ h(x(t))` at `t = 0` along `ẋ = f(x)`, `x(0) = x`. The flow's Taylor
//! coefficients are found one order at a time (Taylor-mode AD: [`Jet`], truncated power series
//! in t), each coefficient a [`Grad`] (a value and its gradient in x), so one pass gives every
//! `L_f^i h` for `i < ρ` with its gradient; then `L_f^ρ h = ∇(L_f^{ρ−1} h)·f`, `G1 = ∇(…)·g`,
//! `G2 = ∇(…)·p`. [`relative_degree`] finds ρ as the first i with `L_g L_f^{i−1} h ≠ 0` at
//! each of a set of states, from one such pass per state.
//!
//! This is the crate's one differentiation engine. A control update runs it on `f64`
//! ([`derivatives`]); the exact linearisation runs the same pass on a [`Dual`] state
//! ([`derivatives_of`]), so each quantity comes with its derivative along the state's
//! direction, and a control law, written once over a [`Scalar`], reads [`Quantities`] of either.
//!
//! These types are the crate's own, fixed-size and allocation-free, because the controllers
//! that call them run in `no_std` (the well-kept AD crates need std and an allocator). The
//! tests below check them against derivatives worked by hand and against finite differences.

use core::ops::{Add, Div, Mul, Neg, Sub};

use crate::dims::{MAX_RELATIVE_DEGREE, MAX_STATE};
use crate::math;

/// A number a model's formulas can be evaluated on: `f64`, a [`Grad`], a [`Jet`] of them.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A constant.
    fn cst(x: f64) -> Self;
    /// The value (the derivatives dropped).
    fn value(self) -> f64;
    /// √x.
    fn sqrt(self) -> Self;
    /// eˣ.
    fn exp(self) -> Self;
    /// ln x.
    fn ln(self) -> Self;
    /// sin x.
    fn sin(self) -> Self;
    /// cos x.
    fn cos(self) -> Self;
    /// tanh x.
    fn tanh(self) -> Self;
    /// atan x.
    fn atan(self) -> Self;
    /// `x + c`.
    fn add_cst(self, c: f64) -> Self {
        self + Self::cst(c)
    }
    /// `c·x`.
    fn mul_cst(self, c: f64) -> Self {
        self * Self::cst(c)
    }
    /// tan x.
    fn tan(self) -> Self {
        self.sin() / self.cos()
    }
    /// `eˣ − 1`, accurate for small x.
    fn exp_m1(self) -> Self {
        self.exp().add_cst(-1.0)
    }
    /// `xⁿ` by repeated products (any sign of x; n < 0 divides).
    fn powi(self, n: i32) -> Self {
        let mut base = self;
        let mut k = n.unsigned_abs();
        let mut acc = Self::cst(1.0);
        while k > 0 {
            if k & 1 == 1 {
                acc = acc * base;
            }
            k >>= 1;
            if k > 0 {
                base = base * base;
            }
        }
        if n < 0 { Self::cst(1.0) / acc } else { acc }
    }
    /// `xʸ = e^{y·ln x}` (x > 0).
    fn powf(self, y: Self) -> Self {
        (y * self.ln()).exp()
    }
    /// |x| (its derivative the sign of x; 0 at 0).
    fn abs(self) -> Self {
        if self.value() < 0.0 { -self } else { self }
    }
    /// The sign of x: −1, 0 or 1, a constant.
    fn sign(self) -> Self {
        let v = self.value();
        Self::cst(if v > 0.0 {
            1.0
        } else if v < 0.0 {
            -1.0
        } else {
            0.0
        })
    }
    /// The smaller by value.
    fn min(self, o: Self) -> Self {
        if o.value() < self.value() { o } else { self }
    }
    /// The larger by value.
    fn max(self, o: Self) -> Self {
        if o.value() > self.value() { o } else { self }
    }
}

impl Scalar for f64 {
    #[inline]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline]
    fn value(self) -> f64 {
        self
    }
    #[inline]
    fn sqrt(self) -> Self {
        math::sqrt(self)
    }
    #[inline]
    fn exp(self) -> Self {
        math::exp(self)
    }
    #[inline]
    fn exp_m1(self) -> Self {
        math::exp_m1(self)
    }
    #[inline]
    fn ln(self) -> Self {
        math::ln(self)
    }
    #[inline]
    fn sin(self) -> Self {
        math::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        math::cos(self)
    }
    #[inline]
    fn tan(self) -> Self {
        math::tan(self)
    }
    #[inline]
    fn tanh(self) -> Self {
        math::tanh(self)
    }
    #[inline]
    fn atan(self) -> Self {
        math::atan(self)
    }
    #[inline]
    fn add_cst(self, c: f64) -> Self {
        self + c
    }
    #[inline]
    fn mul_cst(self, c: f64) -> Self {
        self * c
    }
    #[inline]
    fn powi(self, n: i32) -> Self {
        math::powi(self, n)
    }
    #[inline]
    fn powf(self, y: Self) -> Self {
        math::powf(self, y)
    }
}

/// A value and its gradient with respect to N variables, in any [`Scalar`] (`f64` in a
/// control update, a [`Dual`] in the exact linearisation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grad<const N: usize, T = f64> {
    /// The value.
    pub v: T,
    /// `∂/∂x_i`.
    pub d: [T; N],
}

impl<const N: usize, T: Scalar> Grad<N, T> {
    /// Variable `i` at the value `v` (its gradient the i-th unit vector).
    #[inline]
    pub fn var(v: T, i: usize) -> Self {
        let mut d = [T::cst(0.0); N];
        d[i] = T::cst(1.0);
        Self { v, d }
    }

    /// `φ(v)` with `φ'(v) = slope`, by the chain rule.
    #[inline]
    fn chain(self, value: T, slope: T) -> Self {
        let mut d = self.d;
        for x in &mut d {
            *x = *x * slope;
        }
        Self { v: value, d }
    }
}

impl<const N: usize, T: Scalar> Add for Grad<N, T> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self.v = self.v + o.v;
        for (a, b) in self.d.iter_mut().zip(o.d) {
            *a = *a + b;
        }
        self
    }
}

impl<const N: usize, T: Scalar> Sub for Grad<N, T> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self.v = self.v - o.v;
        for (a, b) in self.d.iter_mut().zip(o.d) {
            *a = *a - b;
        }
        self
    }
}

impl<const N: usize, T: Scalar> Mul for Grad<N, T> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut d = [T::cst(0.0); N];
        for (i, x) in d.iter_mut().enumerate() {
            *x = self.d[i] * o.v + self.v * o.d[i];
        }
        Self { v: self.v * o.v, d }
    }
}

impl<const N: usize, T: Scalar> Div for Grad<N, T> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        let mut d = [T::cst(0.0); N];
        for (i, x) in d.iter_mut().enumerate() {
            *x = (self.d[i] - q * o.d[i]) / o.v;
        }
        Self { v: q, d }
    }
}

impl<const N: usize, T: Scalar> Neg for Grad<N, T> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.chain(-self.v, T::cst(-1.0))
    }
}

impl<const N: usize, T: Scalar> Scalar for Grad<N, T> {
    #[inline]
    fn cst(x: f64) -> Self {
        Self {
            v: T::cst(x),
            d: [T::cst(0.0); N],
        }
    }
    #[inline]
    fn value(self) -> f64 {
        self.v.value()
    }
    #[inline]
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        self.chain(r, T::cst(0.5) / r)
    }
    #[inline]
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e)
    }
    #[inline]
    fn exp_m1(self) -> Self {
        self.chain(self.v.exp_m1(), self.v.exp())
    }
    #[inline]
    fn ln(self) -> Self {
        self.chain(self.v.ln(), T::cst(1.0) / self.v)
    }
    #[inline]
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    #[inline]
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    #[inline]
    fn tan(self) -> Self {
        let t = self.v.tan();
        self.chain(t, T::cst(1.0) + t * t)
    }
    #[inline]
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        self.chain(t, T::cst(1.0) - t * t)
    }
    #[inline]
    fn atan(self) -> Self {
        self.chain(self.v.atan(), T::cst(1.0) / (T::cst(1.0) + self.v * self.v))
    }
    #[inline]
    fn add_cst(mut self, c: f64) -> Self {
        self.v = self.v.add_cst(c);
        self
    }
    #[inline]
    fn mul_cst(self, c: f64) -> Self {
        self.chain(self.v.mul_cst(c), T::cst(c))
    }
    #[inline]
    fn powi(self, n: i32) -> Self {
        match n {
            0 => Self::cst(1.0),
            1 => self,
            _ => self.chain(self.v.powi(n), T::cst(n as f64) * self.v.powi(n - 1)),
        }
    }
}

/// A truncated power series `Σ_{k<K} c_k tᵏ` with coefficients of any [`Scalar`]: what a
/// function of `x(t)` is along a flow, to order K − 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet<S, const K: usize> {
    /// The coefficients (`c[0]` the value at t = 0).
    pub c: [S; K],
}

impl<S: Scalar, const K: usize> Jet<S, K> {
    /// The constant series `v`.
    #[inline]
    pub fn of(v: S) -> Self {
        let mut c = [S::cst(0.0); K];
        c[0] = v;
        Self { c }
    }

    /// `g = φ(self)` where `g' = self' · d` (t-derivatives), `d` known up to order k − 1 when
    /// `g_k` is made: `g_k = (1/k)·Σ_{j=1..k} j·a_j·d_{k−j}`. `d` is built alongside by `next`.
    #[inline]
    fn integrate(self, g0: S, mut d_of: impl FnMut(&[S; K], usize) -> S) -> Self {
        let mut g = [S::cst(0.0); K];
        g[0] = g0;
        let mut d = [S::cst(0.0); K];
        d[0] = d_of(&g, 0);
        for k in 1..K {
            let mut s = S::cst(0.0);
            for j in 1..=k {
                s = s + self.c[j].mul_cst(j as f64) * d[k - j];
            }
            g[k] = s.mul_cst(1.0 / k as f64);
            d[k] = d_of(&g, k);
        }
        Self { c: g }
    }
}

impl<S: Scalar, const K: usize> Add for Jet<S, K> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        for (a, b) in self.c.iter_mut().zip(o.c) {
            *a = *a + b;
        }
        self
    }
}

impl<S: Scalar, const K: usize> Sub for Jet<S, K> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        for (a, b) in self.c.iter_mut().zip(o.c) {
            *a = *a - b;
        }
        self
    }
}

impl<S: Scalar, const K: usize> Mul for Jet<S, K> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut c = [S::cst(0.0); K];
        for (k, ck) in c.iter_mut().enumerate() {
            let mut s = self.c[0] * o.c[k];
            for i in 1..=k {
                s = s + self.c[i] * o.c[k - i];
            }
            *ck = s;
        }
        Self { c }
    }
}

impl<S: Scalar, const K: usize> Div for Jet<S, K> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let mut q = [S::cst(0.0); K];
        for k in 0..K {
            let mut s = self.c[k];
            for i in 1..=k {
                s = s - o.c[i] * q[k - i];
            }
            q[k] = s / o.c[0];
        }
        Self { c: q }
    }
}

impl<S: Scalar, const K: usize> Neg for Jet<S, K> {
    type Output = Self;
    #[inline]
    fn neg(mut self) -> Self {
        for a in &mut self.c {
            *a = -*a;
        }
        self
    }
}

impl<S: Scalar, const K: usize> Scalar for Jet<S, K> {
    #[inline]
    fn cst(x: f64) -> Self {
        Self::of(S::cst(x))
    }
    #[inline]
    fn value(self) -> f64 {
        self.c[0].value()
    }
    fn sqrt(self) -> Self {
        // r² = a: r_k = (a_k − Σ_{j=1..k−1} r_j r_{k−j}) / (2 r_0).
        let mut r = [S::cst(0.0); K];
        r[0] = self.c[0].sqrt();
        for k in 1..K {
            let mut s = self.c[k];
            for j in 1..k {
                s = s - r[j] * r[k - j];
            }
            r[k] = s / r[0].mul_cst(2.0);
        }
        Self { c: r }
    }
    fn exp(self) -> Self {
        self.integrate(self.c[0].exp(), |g, k| g[k])
    }
    fn exp_m1(self) -> Self {
        // The series of eˣ; only its constant term differs.
        let mut e = self.exp();
        e.c[0] = self.c[0].exp_m1();
        e
    }
    fn ln(self) -> Self {
        // l' = a'/a.
        let inv = Self::cst(1.0) / self;
        self.integrate(self.c[0].ln(), |_, k| inv.c[k])
    }
    fn sin(self) -> Self {
        self.sin_cos().0
    }
    fn cos(self) -> Self {
        self.sin_cos().1
    }
    fn tanh(self) -> Self {
        // t' = a'·(1 − t²).
        self.integrate(self.c[0].tanh(), |g, k| {
            let mut s = S::cst(if k == 0 { 1.0 } else { 0.0 });
            for i in 0..=k {
                s = s - g[i] * g[k - i];
            }
            s
        })
    }
    fn atan(self) -> Self {
        // u' = a'/(1 + a²).
        let d = Self::cst(1.0) / (self * self).add_cst(1.0);
        self.integrate(self.c[0].atan(), |_, k| d.c[k])
    }
    #[inline]
    fn add_cst(mut self, c: f64) -> Self {
        self.c[0] = self.c[0].add_cst(c);
        self
    }
    #[inline]
    fn mul_cst(mut self, c: f64) -> Self {
        for a in &mut self.c {
            *a = a.mul_cst(c);
        }
        self
    }
}

impl<S: Scalar, const K: usize> Jet<S, K> {
    /// (sin, cos) together: `s' = a'·c`, `c' = −a'·s`.
    fn sin_cos(self) -> (Self, Self) {
        let mut s = [S::cst(0.0); K];
        let mut c = [S::cst(0.0); K];
        s[0] = self.c[0].sin();
        c[0] = self.c[0].cos();
        for k in 1..K {
            let (mut ss, mut cs) = (S::cst(0.0), S::cst(0.0));
            for j in 1..=k {
                let ja = self.c[j].mul_cst(j as f64);
                ss = ss + ja * c[k - j];
                cs = cs - ja * s[k - j];
            }
            s[k] = ss.mul_cst(1.0 / k as f64);
            c[k] = cs.mul_cst(1.0 / k as f64);
        }
        (Self { c: s }, Self { c })
    }
}

/// What a model writes once, generic over the scalar: `ẋ = f(x) + g(x)·u + p(x)·b`, `y = h(x)`.
pub trait Fields {
    /// n, the state's dimension (at most [`MAX_STATE`]).
    fn dim(&self) -> usize;
    /// The drift f(x) into `out[..n]`.
    fn f<S: Scalar>(&self, x: &[S], out: &mut [S]);
    /// The input field g(x) into `out[..n]`.
    fn g<S: Scalar>(&self, x: &[S], out: &mut [S]);
    /// The disturbance field p(x) into `out[..n]` (g unless the model says otherwise).
    fn p<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        self.g(x, out)
    }
    /// The output h(x).
    fn h<S: Scalar>(&self, x: &[S]) -> S;
}

/// Everything the controllers need of a model at one state, from one AD pass, in the scalar
/// the state was given in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derivatives<T = f64> {
    /// `L_f^i h(x)` for `i = 0..=ρ`.
    pub lie: [T; MAX_RELATIVE_DEGREE + 1],
    /// `G1 = L_g L_f^{ρ−1} h(x)`.
    pub g1: T,
    /// `G2 = L_p L_f^{ρ−1} h(x)`.
    pub g2: T,
    /// `∂(L_f^{ρ−1} h)/∂x` in `[..n]`: with it the observer's `l(x)·f = p0·L_f^ρ h`,
    /// `l(x)·g = p0·G1`, `l(x)·p = p0·G2` are the three numbers above.
    pub grad: [T; MAX_STATE],
}

/// A dual number `v + d·ε` (ε² = 0): a value and one directional derivative.
pub type Dual = Jet<f64, 2>;

/// The dual number `v + d·ε`.
#[inline]
pub fn dual(v: f64, d: f64) -> Dual {
    Jet { c: [v, d] }
}

/// What a control law reads of its model at one state, in any scalar: the part of
/// [`Derivatives`] the laws use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantities<T> {
    /// `L_f^i h(x)` for `i = 0..=ρ` (zero above).
    pub lie: [T; MAX_RELATIVE_DEGREE + 1],
    /// `G1 = L_g L_f^{ρ−1} h(x)`.
    pub g1: T,
    /// `G2 = L_p L_f^{ρ−1} h(x)`.
    pub g2: T,
}

impl<T: Copy> From<&Derivatives<T>> for Quantities<T> {
    #[inline]
    fn from(d: &Derivatives<T>) -> Self {
        Self {
            lie: d.lie,
            g1: d.g1,
            g2: d.g2,
        }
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

/// The flow's Taylor coefficients to order K − 1 with gradients, and h along it: the jet of
/// `y(t) = h(x(t))` along `ẋ = f(x)` from `x`, and f(x) with its Jacobian.
#[inline]
fn output_jet<M: Fields + ?Sized, T: Scalar, const N: usize, const K: usize>(
    m: &M,
    x: &[T],
) -> (Jet<Grad<N, T>, K>, [Grad<N, T>; N]) {
    let mut xs = [Jet::<Grad<N, T>, K>::cst(0.0); N];
    for (i, xi) in xs.iter_mut().enumerate() {
        xi.c[0] = Grad::var(x[i], i);
    }
    let mut f0 = [Grad::<N, T>::cst(0.0); N];
    m.f(&xs.map(|j| j.c[0])[..], &mut f0[..]);
    let mut fx = [Jet::<Grad<N, T>, K>::cst(0.0); N];
    for k in 0..K.saturating_sub(1) {
        if k == 0 {
            for i in 0..N {
                xs[i].c[1] = f0[i];
            }
            continue;
        }
        m.f(&xs[..], &mut fx[..]);
        for i in 0..N {
            xs[i].c[k + 1] = fx[i].c[k].mul_cst(1.0 / (k + 1) as f64);
        }
    }
    (m.h(&xs[..]), f0)
}

/// `n!` for the small n of a relative degree.
#[inline]
fn factorial(n: usize) -> f64 {
    (1..=n).map(|k| k as f64).product()
}

/// `a·b`, summed from −0 as `f64`'s `Sum` does.
#[inline]
fn dot<T: Scalar>(a: &[T], b: &[T]) -> T {
    a.iter().zip(b).fold(T::cst(-0.0), |s, (p, q)| s + *p * *q)
}

/// Every derivative a controller needs at `x`, for a model of N states and relative degree
/// `K = ρ`, from one Taylor-mode pass: [`derivatives_of`] on `f64`.
#[inline]
pub fn derivatives<M: Fields + ?Sized, const N: usize, const K: usize>(
    m: &M,
    x: &[f64],
) -> Derivatives {
    derivatives_of::<M, f64, N, K>(m, x)
}

/// [`derivatives`] at a state given in any scalar: on a [`Dual`] state (a point and a
/// direction) each quantity's derivative part is its directional derivative there.
#[inline]
pub fn derivatives_of<M: Fields + ?Sized, T: Scalar, const N: usize, const K: usize>(
    m: &M,
    x: &[T],
) -> Derivatives<T> {
    let (y, f0) = output_jet::<M, T, N, K>(m, x);
    assemble::<M, T, N, K>(m, &x[..N], &y, &f0, N)
}

/// [`derivatives_of`] for a model whose `n ≤ N` states are known only at run time, by one pass
/// sized for N: the state padded with zeros from n on. Each lane of a [`Grad`] is computed
/// from its own lane and the values alone, so the padding changes none of the numbers of the
/// first n (the result is [`derivatives_of`]'s for N = n, bit for bit); the model must read and
/// write only `[..n]`.
pub fn derivatives_padded<M: Fields + ?Sized, T: Scalar, const N: usize, const K: usize>(
    m: &M,
    x: &[T],
    n: usize,
) -> Derivatives<T> {
    let mut xp = [T::cst(0.0); N];
    xp[..n].copy_from_slice(&x[..n]);
    let (y, f0) = output_jet::<M, T, N, K>(m, &xp);
    assemble::<M, T, N, K>(m, &xp, &y, &f0, n)
}

/// The [`Derivatives`] from the pass's jet `y` and `f0 = f(x)` for a state in `x[..n]`.
#[inline]
fn assemble<M: Fields + ?Sized, T: Scalar, const N: usize, const K: usize>(
    m: &M,
    x: &[T],
    y: &Jet<Grad<N, T>, K>,
    f0: &[Grad<N, T>; N],
    n: usize,
) -> Derivatives<T> {
    let zero = T::cst(0.0);
    let mut out = Derivatives {
        lie: [zero; MAX_RELATIVE_DEGREE + 1],
        g1: zero,
        g2: zero,
        grad: [zero; MAX_STATE],
    };
    for i in 0..K {
        out.lie[i] = y.c[i].v.mul_cst(factorial(i));
    }
    let scale = factorial(K - 1);
    let (mut f, mut g, mut p) = ([zero; N], [zero; N], [zero; N]);
    for (i, fi) in f0.iter().enumerate().take(n) {
        out.grad[i] = y.c[K - 1].d[i].mul_cst(scale);
        f[i] = fi.v;
    }
    m.g(&x[..N], &mut g);
    m.p(&x[..N], &mut p);
    out.lie[K] = dot(&out.grad[..n], &f[..n]);
    out.g1 = dot(&out.grad[..n], &g[..n]);
    out.g2 = dot(&out.grad[..n], &p[..n]);
    out
}

/// `L_v L_f^{i} h(x)` for `i = 0..MAX_RELATIVE_DEGREE` along the field `v` (g or p, as
/// `field` writes it): row i of what decides a relative degree.
pub fn field_gains<M: Fields + ?Sized, const N: usize>(
    m: &M,
    x: &[f64],
    field: impl Fn(&M, &[f64], &mut [f64]),
) -> [f64; MAX_RELATIVE_DEGREE] {
    let (y, _) = output_jet::<M, f64, N, MAX_RELATIVE_DEGREE>(m, x);
    let mut v = [0.0; N];
    field(m, &x[..N], &mut v);
    let mut out = [0.0; MAX_RELATIVE_DEGREE];
    for (i, o) in out.iter_mut().enumerate() {
        *o = dot(&y.c[i].d, &v) * factorial(i);
    }
    out
}

/// [`field_gains`] for a model whose state dimension is known only at run time.
fn field_gains_sized<M: Fields + ?Sized>(
    m: &M,
    x: &[f64],
    disturbance: bool,
) -> [f64; MAX_RELATIVE_DEGREE] {
    macro_rules! sized {
        ($($n:literal),*) => {
            match m.dim() {
                $($n => if disturbance {
                    field_gains::<M, $n>(m, x, |m, x, o| m.p(x, o))
                } else {
                    field_gains::<M, $n>(m, x, |m, x, o| m.g(x, o))
                },)*
                _ => [0.0; MAX_RELATIVE_DEGREE],
            }
        };
    }
    sized!(1, 2, 3, 4, 5, 6, 7, 8)
}

/// A field's relative degree found at a set of states: the first `i` with
/// `L_v L_f^{i−1} h ≠ 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Degree {
    /// ρ, the same at every state sampled.
    Is(usize),
    /// The field does not reach the output within [`MAX_RELATIVE_DEGREE`] derivatives at any
    /// state sampled.
    Never,
    /// It differs between the states sampled (or is not finite at one).
    Differs {
        /// The first state where it is not that of the first state.
        state: [f64; MAX_STATE],
        /// ρ at the first state sampled (`None`: never).
        first: Option<usize>,
        /// ρ at `state` (`None`: never there).
        here: Option<usize>,
        /// `L_v L_f^{i} h` at `state` for the lower of the two orders `i + 1` (the one that is
        /// zero at one state and not at the other; not finite where a derivative is not).
        value: f64,
        /// That order minus one: the `i` of `value`.
        order: usize,
    },
}

/// The relative degree of the input field (`disturbance` false) or of the disturbance field at
/// every state of `samples`: the same first `i` with `L_v L_f^{i−1} h ≠ 0` everywhere, or
/// where it is not.
pub fn relative_degree<M: Fields + ?Sized>(m: &M, samples: &[&[f64]], disturbance: bool) -> Degree {
    let first_nonzero = |x: &[f64]| {
        let gains = field_gains_sized(m, x, disturbance);
        (gains.iter().position(|v| *v != 0.0).map(|i| i + 1), gains)
    };
    let Some(x0) = samples.first() else {
        return Degree::Never;
    };
    let (first, _) = first_nonzero(x0);
    let mut all = samples.iter().map(|x| (*x, first_nonzero(x)));
    let bad = all.find(|(_, (here, gains))| *here != first || gains.iter().any(|v| !v.is_finite()));
    match (bad, first) {
        (Some((x, (here, gains))), _) => {
            let mut state = [0.0; MAX_STATE];
            state[..x.len().min(MAX_STATE)].copy_from_slice(&x[..x.len().min(MAX_STATE)]);
            // Where the orders agree, the first gain that is not finite; else the lower of
            // the two orders, where one state has a zero and the other not.
            let at = match (first, here) {
                _ if first == here => gains.iter().position(|v| !v.is_finite()).unwrap_or(0),
                (Some(a), Some(b)) => a.min(b) - 1,
                (Some(a), None) | (None, Some(a)) => a - 1,
                (None, None) => 0,
            };
            Degree::Differs {
                state,
                first,
                here,
                value: gains[at],
                order: at,
            }
        }
        (None, Some(r)) => Degree::Is(r),
        (None, None) => Degree::Never,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `y = sin(x0)·x1`, `ẋ0 = x1`, `ẋ1 = −x0³`: L_f h and L_f² h by hand.
    struct Toy;
    impl Fields for Toy {
        fn dim(&self) -> usize {
            2
        }
        fn f<S: Scalar>(&self, x: &[S], out: &mut [S]) {
            out[0] = x[1];
            out[1] = -x[0].powi(3);
        }
        fn g<S: Scalar>(&self, _x: &[S], out: &mut [S]) {
            out[0] = S::cst(0.0);
            out[1] = S::cst(1.0);
        }
        fn h<S: Scalar>(&self, x: &[S]) -> S {
            x[0].sin() * x[1]
        }
    }

    #[test]
    fn taylor_mode_gives_the_lie_derivatives_worked_by_hand() {
        let (a, b) = (0.3_f64, -0.7_f64);
        let d = derivatives::<Toy, 2, 2>(&Toy, &[a, b]);
        // h = sin a·b; L_f h = cos a·b·b + sin a·(−a³); ∇(L_f h)·f etc.
        let lf = a.cos() * b * b - a.sin() * a.powi(3);
        let dlf_da = -a.sin() * b * b - a.cos() * a.powi(3) - 3.0 * a.sin() * a * a;
        let dlf_db = 2.0 * a.cos() * b;
        assert!((d.lie[0] - a.sin() * b).abs() < 1e-15);
        assert!((d.lie[1] - lf).abs() < 1e-15);
        assert!((d.grad[0] - dlf_da).abs() < 1e-14 && (d.grad[1] - dlf_db).abs() < 1e-14);
        let lf2 = dlf_da * b + dlf_db * (-a.powi(3));
        assert!((d.lie[2] - lf2).abs() < 1e-14);
        assert!((d.g1 - dlf_db).abs() < 1e-14);
        // The same L_f² h from the third-order pass's coefficient.
        let (y, _) = output_jet::<Toy, f64, 2, 3>(&Toy, &[a, b]);
        assert!((y.c[2].v * 2.0 - lf2).abs() < 1e-14);
    }

    #[test]
    fn a_dual_state_gives_the_derivatives_worked_by_hand() {
        // Toy at (a, b) moved along (da, db): L_f h's derivative is its gradient worked by hand
        // (exact), G1 = 2·cos a·b's is (−2·sin a·b, 2·cos a) (exact); L_f² h's is a central
        // difference of its formula worked by hand (h = 1e-5: truncation ~1e-10, rounding
        // ~1e-11, so 1e-8).
        let (a, b) = (0.3_f64, -0.7_f64);
        let lf2 = |a: f64, b: f64| {
            let dlf_da = -a.sin() * b * b - a.cos() * a.powi(3) - 3.0 * a.sin() * a * a;
            let dlf_db = 2.0 * a.cos() * b;
            dlf_da * b + dlf_db * (-a.powi(3))
        };
        let dlf_da = -a.sin() * b * b - a.cos() * a.powi(3) - 3.0 * a.sin() * a * a;
        let dlf_db = 2.0 * a.cos() * b;
        let step = 1e-5;
        for (da, db) in [(1.0, 0.0), (0.0, 1.0), (0.6, -0.8)] {
            let d = derivatives_of::<Toy, Dual, 2, 2>(&Toy, &[dual(a, da), dual(b, db)]);
            let along = |v: f64, w: f64| v * da + w * db;
            assert!((d.lie[1].c[1] - along(dlf_da, dlf_db)).abs() < 1e-14);
            assert!((d.g1.c[1] - along(-2.0 * a.sin() * b, 2.0 * a.cos())).abs() < 1e-14);
            let fd = (lf2(a + step * da, b + step * db) - lf2(a - step * da, b - step * db))
                / (2.0 * step);
            assert!(
                (d.lie[2].c[1] - fd).abs() < 1e-8,
                "{} vs {fd}",
                d.lie[2].c[1]
            );
            // The value parts are the f64 pass's numbers.
            let f = derivatives::<Toy, 2, 2>(&Toy, &[a, b]);
            assert!((d.lie[2].c[0] - f.lie[2]).abs() < 1e-15);
            assert!((d.g1.c[0] - f.g1).abs() < 1e-15);
        }
    }

    /// Every number of a [`Derivatives`] as bits (value and derivative part).
    fn bits<T: Copy>(d: &Derivatives<T>, b: fn(T) -> [u64; 2]) -> [[u64; 2]; 19] {
        let mut out = [[0; 2]; 19];
        let all = d.lie.iter().chain([&d.g1, &d.g2]).chain(&d.grad);
        for (o, v) in out.iter_mut().zip(all) {
            *o = b(*v);
        }
        out
    }

    #[test]
    fn a_padded_pass_gives_the_sized_pass_s_numbers_bit_for_bit() {
        // Chain (3 states) in a pass sized for 8, on f64 and on duals.
        let of_f64 = |v: f64| [v.to_bits(), 0];
        let of_dual = |v: Dual| [v.c[0].to_bits(), v.c[1].to_bits()];
        for x in [[0.3, -0.2, 0.5], [-1.1, 0.7, 0.0], [0.0, 0.0, 0.0]] {
            let a = derivatives_of::<Chain, f64, 3, 3>(&Chain, &x);
            let b = derivatives_padded::<Chain, f64, 8, 3>(&Chain, &x, 3);
            assert_eq!(bits(&a, of_f64), bits(&b, of_f64));
            let xd = [0, 1, 2].map(|i| dual(x[i], [0.5, -0.3, 0.8][i]));
            let a = derivatives_of::<Chain, Dual, 3, 3>(&Chain, &xd);
            let b = derivatives_padded::<Chain, Dual, 8, 3>(&Chain, &xd, 3);
            assert_eq!(bits(&a, of_dual), bits(&b, of_dual));
        }
    }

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
    fn a_dual_state_differentiates_every_quantity_as_a_finite_difference_does() {
        // Each quantity's derivative along a direction against a central difference of the f64
        // values (h = 1e-5: its error here is ~1e-9, so 1e-6).
        let x = [0.3, -0.2, 0.5];
        let h = 1e-5;
        for dir in [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.5, -0.3, 0.8],
        ] {
            let xd = [0, 1, 2].map(|i| dual(x[i], dir[i]));
            let q = derivatives_of::<Chain, Dual, 3, 3>(&Chain, &xd);
            let at = |s: f64| {
                let y = [0, 1, 2].map(|i| x[i] + s * dir[i]);
                derivatives::<Chain, 3, 3>(&Chain, &y)
            };
            let (a, b) = (at(h), at(-h));
            let fd = |p: f64, m: f64| (p - m) / (2.0 * h);
            for i in 0..=3 {
                assert!(
                    (q.lie[i].c[1] - fd(a.lie[i], b.lie[i])).abs() < 1e-6,
                    "lie {i}"
                );
            }
            assert!((q.g1.c[1] - fd(a.g1, b.g1)).abs() < 1e-6);
            assert!((q.g2.c[1] - fd(a.g2, b.g2)).abs() < 1e-6);
            for i in 0..3 {
                assert!(
                    (q.grad[i].c[1] - fd(a.grad[i], b.grad[i])).abs() < 1e-6,
                    "grad {i}"
                );
            }
        }
    }

    #[test]
    fn jet_functions_match_their_series() {
        // x(t) = 0.4 + t: each function's Taylor coefficients against its known derivatives.
        let x = Jet::<f64, 4> {
            c: [0.4, 1.0, 0.0, 0.0],
        };
        let close = |j: Jet<f64, 4>, d: [f64; 4]| {
            for (k, dk) in d.iter().enumerate() {
                let want = dk / factorial(k);
                assert!((j.c[k] - want).abs() < 1e-14, "{k}: {} vs {want}", j.c[k]);
            }
        };
        let v = 0.4_f64;
        close(x.exp(), [v.exp(); 4]);
        close(x.sin(), [v.sin(), v.cos(), -v.sin(), -v.cos()]);
        close(x.cos(), [v.cos(), -v.sin(), -v.cos(), v.sin()]);
        close(x.ln(), [v.ln(), 1.0 / v, -1.0 / (v * v), 2.0 / (v * v * v)]);
        close(
            x.sqrt(),
            [
                v.sqrt(),
                0.5 / v.sqrt(),
                -0.25 / v.powf(1.5),
                0.375 / v.powf(2.5),
            ],
        );
        let t = v.tanh();
        let s = 1.0 - t * t;
        close(x.tanh(), [t, s, -2.0 * t * s, s * (6.0 * t * t - 2.0)]);
        let q = 1.0 / (1.0 + v * v);
        close(
            x.atan(),
            [
                v.atan(),
                q,
                -2.0 * v * q * q,
                (6.0 * v * v - 2.0) * q * q * q,
            ],
        );
        close(x.powi(3), [v.powi(3), 3.0 * v * v, 6.0 * v, 6.0]);
        close(
            x.powi(-1),
            [1.0 / v, -1.0 / (v * v), 2.0 / v.powi(3), -6.0 / v.powi(4)],
        );
    }
}
