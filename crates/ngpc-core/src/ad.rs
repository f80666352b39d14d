//! Forward-mode automatic differentiation for the paper's design Step 1: a model writes its
//! drift f, input field g, disturbance field p and output h once, generic over a [`Scalar`],
//! and its Lie derivatives `L_f^i h`, the gains `G1 = L_g L_f^{ρ−1} h`, `G2 = L_p L_f^{ρ−1} h`
//! and the observer's gradient `∂(L_f^{ρ−1} h)/∂x` come from [`derivatives`].
//!
//! How: `L_f^i h(x) = dⁱ/dtⁱ h(x(t))` at `t = 0` along `ẋ = f(x)`, `x(0) = x`. The flow's Taylor
//! coefficients are found one order at a time (Taylor-mode AD: [`Jet`], truncated power series
//! in t), each coefficient a [`Grad`] (a value and its gradient in x), so one pass gives every
//! `L_f^i h` for `i < ρ` with its gradient; then `L_f^ρ h = ∇(L_f^{ρ−1} h)·f`, `G1 = ∇(…)·g`,
//! `G2 = ∇(…)·p`. [`Fields::relative_degree_at`] finds ρ as the first i with
//! `L_g L_f^{i−1} h ≠ 0` from one such pass.
//!
//! These types are the crate's own, fixed-size and allocation-free, because the controllers
//! that call them run in `no_std` (the well-kept AD crates need std and an allocator); the
//! testbed checks them against `num-dual`, an independent implementation.

use core::ops::{Add, Div, Mul, Neg, Sub};

use crate::math;
use crate::model::{MAX_RELATIVE_DEGREE, MAX_STATE};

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

/// A value and its gradient with respect to N variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grad<const N: usize> {
    /// The value.
    pub v: f64,
    /// `∂/∂x_i`.
    pub d: [f64; N],
}

impl<const N: usize> Grad<N> {
    /// Variable `i` at the value `v` (its gradient the i-th unit vector).
    #[inline]
    pub fn var(v: f64, i: usize) -> Self {
        let mut d = [0.0; N];
        d[i] = 1.0;
        Self { v, d }
    }

    /// `φ(v)` with `φ'(v) = slope`, by the chain rule.
    #[inline]
    fn chain(self, value: f64, slope: f64) -> Self {
        let mut d = self.d;
        for x in &mut d {
            *x *= slope;
        }
        Self { v: value, d }
    }
}

impl<const N: usize> Add for Grad<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self.v += o.v;
        for (a, b) in self.d.iter_mut().zip(o.d) {
            *a += b;
        }
        self
    }
}

impl<const N: usize> Sub for Grad<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self.v -= o.v;
        for (a, b) in self.d.iter_mut().zip(o.d) {
            *a -= b;
        }
        self
    }
}

impl<const N: usize> Mul for Grad<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut d = [0.0; N];
        for (i, x) in d.iter_mut().enumerate() {
            *x = self.d[i] * o.v + self.v * o.d[i];
        }
        Self { v: self.v * o.v, d }
    }
}

impl<const N: usize> Div for Grad<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        let mut d = [0.0; N];
        for (i, x) in d.iter_mut().enumerate() {
            *x = (self.d[i] - q * o.d[i]) / o.v;
        }
        Self { v: q, d }
    }
}

impl<const N: usize> Neg for Grad<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.chain(-self.v, -1.0)
    }
}

impl<const N: usize> Scalar for Grad<N> {
    #[inline]
    fn cst(x: f64) -> Self {
        Self { v: x, d: [0.0; N] }
    }
    #[inline]
    fn value(self) -> f64 {
        self.v
    }
    #[inline]
    fn sqrt(self) -> Self {
        let r = math::sqrt(self.v);
        self.chain(r, 0.5 / r)
    }
    #[inline]
    fn exp(self) -> Self {
        let e = math::exp(self.v);
        self.chain(e, e)
    }
    #[inline]
    fn exp_m1(self) -> Self {
        self.chain(math::exp_m1(self.v), math::exp(self.v))
    }
    #[inline]
    fn ln(self) -> Self {
        self.chain(math::ln(self.v), 1.0 / self.v)
    }
    #[inline]
    fn sin(self) -> Self {
        self.chain(math::sin(self.v), math::cos(self.v))
    }
    #[inline]
    fn cos(self) -> Self {
        self.chain(math::cos(self.v), -math::sin(self.v))
    }
    #[inline]
    fn tan(self) -> Self {
        let t = math::tan(self.v);
        self.chain(t, 1.0 + t * t)
    }
    #[inline]
    fn tanh(self) -> Self {
        let t = math::tanh(self.v);
        self.chain(t, 1.0 - t * t)
    }
    #[inline]
    fn atan(self) -> Self {
        self.chain(math::atan(self.v), 1.0 / (1.0 + self.v * self.v))
    }
    #[inline]
    fn add_cst(mut self, c: f64) -> Self {
        self.v += c;
        self
    }
    #[inline]
    fn mul_cst(self, c: f64) -> Self {
        self.chain(self.v * c, c)
    }
    #[inline]
    fn powi(self, n: i32) -> Self {
        match n {
            0 => Self::cst(1.0),
            1 => self,
            _ => self.chain(math::powi(self.v, n), n as f64 * math::powi(self.v, n - 1)),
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

/// Everything the controllers need of a model at one state, from one AD pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derivatives {
    /// `L_f^i h(x)` for `i = 0..=ρ`.
    pub lie: [f64; MAX_RELATIVE_DEGREE + 1],
    /// `G1 = L_g L_f^{ρ−1} h(x)`.
    pub g1: f64,
    /// `G2 = L_p L_f^{ρ−1} h(x)`.
    pub g2: f64,
    /// `∂(L_f^{ρ−1} h)/∂x` in `[..n]`: with it the observer's `l(x)·f = p0·L_f^ρ h`,
    /// `l(x)·g = p0·G1`, `l(x)·p = p0·G2` are the three numbers above.
    pub grad: [f64; MAX_STATE],
}

/// The flow's Taylor coefficients to order K − 1 with gradients, and h along it: the jet of
/// `y(t) = h(x(t))` along `ẋ = f(x)` from `x`, and f(x) with its Jacobian.
#[inline]
fn output_jet<M: Fields + ?Sized, const N: usize, const K: usize>(
    m: &M,
    x: &[f64],
) -> (Jet<Grad<N>, K>, [Grad<N>; N]) {
    let mut xs = [Jet::<Grad<N>, K>::cst(0.0); N];
    for (i, xi) in xs.iter_mut().enumerate() {
        xi.c[0] = Grad::var(x[i], i);
    }
    let mut f0 = [Grad::<N>::cst(0.0); N];
    m.f(&xs.map(|j| j.c[0])[..], &mut f0[..]);
    let mut fx = [Jet::<Grad<N>, K>::cst(0.0); N];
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

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p * q).sum()
}

/// Every derivative a controller needs at `x`, for a model of N states and relative degree
/// `K = ρ`, from one Taylor-mode pass.
#[inline]
pub fn derivatives<M: Fields + ?Sized, const N: usize, const K: usize>(
    m: &M,
    x: &[f64],
) -> Derivatives {
    let (y, f0) = output_jet::<M, N, K>(m, x);
    let mut out = Derivatives {
        lie: [0.0; MAX_RELATIVE_DEGREE + 1],
        g1: 0.0,
        g2: 0.0,
        grad: [0.0; MAX_STATE],
    };
    for i in 0..K {
        out.lie[i] = y.c[i].v * factorial(i);
    }
    let scale = factorial(K - 1);
    let (mut f, mut g, mut p) = ([0.0; N], [0.0; N], [0.0; N]);
    for (i, fi) in f0.iter().enumerate() {
        out.grad[i] = y.c[K - 1].d[i] * scale;
        f[i] = fi.v;
    }
    m.g(&x[..N], &mut g);
    m.p(&x[..N], &mut p);
    out.lie[K] = dot(&out.grad[..N], &f);
    out.g1 = dot(&out.grad[..N], &g);
    out.g2 = dot(&out.grad[..N], &p);
    out
}

/// `L_v L_f^{i} h(x)` for `i = 0..MAX_RELATIVE_DEGREE` along the field `v` (g or p, as
/// `field` writes it): row i of what decides a relative degree.
pub fn field_gains<M: Fields + ?Sized, const N: usize>(
    m: &M,
    x: &[f64],
    field: impl Fn(&M, &[f64], &mut [f64]),
) -> [f64; MAX_RELATIVE_DEGREE] {
    let (y, _) = output_jet::<M, N, MAX_RELATIVE_DEGREE>(m, x);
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
        let (y, _) = output_jet::<Toy, 2, 3>(&Toy, &[a, b]);
        assert!((y.c[2].v * 2.0 - lf2).abs() < 1e-14);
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
