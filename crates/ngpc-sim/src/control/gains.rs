//! Exact NGPC gains (eqs. 5–8 with ERRATA E1), the error polynomial's poles and its stability.
//!
//! `M1` and `M2` are Hilbert-like, so an ordinary `f64` solve loses digits quickly as the
//! control order grows. Their entries are rational: the gains are computed exactly with
//! big rationals, scaled by the (exactly represented) predictive time, and rounded once.

use nalgebra::DMatrix;
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

use ngpc_core::model::MAX_RELATIVE_DEGREE;

/// Largest control order r the gain computation accepts.
pub const MAX_CONTROL_ORDER: usize = 16;

/// Why a gain set could not be computed or used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GainError {
    /// ρ outside `1..=MAX_RELATIVE_DEGREE`.
    #[error("relative degree rho = {got} is not supported: allowed 1..={max}")]
    RelativeDegree {
        /// The value given.
        got: usize,
        /// The largest allowed.
        max: usize,
    },
    /// r outside `0..=MAX_CONTROL_ORDER`.
    #[error("control order r = {got} is not supported: allowed 0..={max}")]
    ControlOrder {
        /// The value given.
        got: usize,
        /// The largest allowed.
        max: usize,
    },
    /// T not finite or not positive.
    #[error(
        "predictive time T = {} s is invalid: it must be finite and > 0",
        crate::input::Num(*.got)
    )]
    Horizon {
        /// The value given.
        got: f64,
    },
    /// T is so small or large that a gain or a pole does not fit an `f64`, or the poles
    /// computed in `f64` are not roots of the polynomial any more.
    #[error(
        "predictive time T = {horizon_s:e} s gives {what} for rho = {rho}: choose T within a \
         few decades of 1 s (the gains scale as T^-(rho-i))"
    )]
    Numerics {
        /// Relative degree.
        rho: usize,
        /// The T given.
        horizon_s: f64,
        /// What went wrong.
        what: String,
    },
    /// A controller was asked to use a non-Hurwitz error polynomial.
    #[error(
        "rho = {rho}, r = {order} gives an error polynomial that is not Hurwitz (poles {poles}); \
         choose another control order, or allow unstable gains explicitly"
    )]
    NotHurwitz {
        /// Relative degree.
        rho: usize,
        /// Control order.
        order: usize,
        /// The poles, formatted.
        poles: String,
    },
}

/// The NGPC gains for one (ρ, r, T), with the error polynomial
/// `s^ρ + k_{ρ-1} s^{ρ-1} + … + k_0` (eq. 59) and its poles.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Gains {
    /// Relative degree ρ.
    pub rho: usize,
    /// Control order r.
    pub order: usize,
    /// Predictive time T in s.
    pub horizon_s: f64,
    /// `k_0 … k_{ρ-1}` (eq. 5), each the correctly rounded exact value; `k_ρ = 1`.
    pub k: Vec<f64>,
    /// Whether every root of the error polynomial has a negative real part (decided exactly,
    /// by the Routh array over the rationals).
    pub hurwitz: bool,
    /// Roots of the error polynomial as `[re, im]`, sorted by real then imaginary part
    /// (`f64` eigenvalues of the companion matrix).
    pub poles: Vec<[f64; 2]>,
}

impl From<&Gains> for ngpc_core::control::LawGains {
    /// The design as the laws run it (its order and poles kept for messages).
    fn from(g: &Gains) -> Self {
        let mut law = ngpc_core::control::LawGains::new(g.rho, &g.k);
        law.order = Some(g.order);
        law.hurwitz = g.hurwitz;
        law.poles = ngpc_core::control::Poles::new(&g.poles);
        law
    }
}

impl From<Gains> for ngpc_core::control::LawGains {
    fn from(g: Gains) -> Self {
        (&g).into()
    }
}

/// Refuses gains that are not normal `f64`s (zero, not finite, or subnormal: too few digits
/// left to check the poles with, which made the T accepted not one interval), poles that are
/// not finite, and poles whose backward error is not small:
/// `|p(λ)| ≤ 1e-6·Σ|k_i||λ|^i` for each pole λ of `p(s) = s^ρ + k_{ρ-1}s^{ρ-1} + … + k_0`.
fn check_numerics(
    rho: usize,
    horizon_s: f64,
    k: &[f64],
    poles: &[[f64; 2]],
) -> Result<(), GainError> {
    let fail = |what: String| GainError::Numerics {
        rho,
        horizon_s,
        what,
    };
    if let Some((i, v)) = k.iter().enumerate().find(|(_, v)| !v.is_normal()) {
        return Err(fail(format!("k_{i} = {}", crate::input::Num(*v))));
    }
    for &[re, im] in poles {
        if !(re.is_finite() && im.is_finite()) {
            return Err(fail(format!("a pole {re:e}{im:+e}i")));
        }
        // p(λ) by Horner in complex arithmetic, and the scale Σ|k_i||λ|^i.
        let (mut pr, mut pi) = (1.0f64, 0.0f64);
        let mut scale = 1.0f64;
        // |·| by hypot: squaring first overflows for |λ| > 1e154, which refused some T and
        // accepted smaller ones (the accepted T were not one interval).
        let r = re.hypot(im);
        for i in (0..rho).rev() {
            let (nr, ni) = (pr * re - pi * im + k[i], pr * im + pi * re);
            pr = nr;
            pi = ni;
            scale = scale * r + k[i].abs();
        }
        let resid = pr.hypot(pi);
        if !(resid.is_finite() && scale.is_finite()) || resid > 1e-6 * scale {
            return Err(fail(format!(
                "poles the f64 eigen-solver cannot resolve (|p(λ)| = {resid:e} at λ = {re:e}{im:+e}i)"
            )));
        }
    }
    Ok(())
}

impl Gains {
    /// Computes the gains for relative degree `rho`, control order `order` and predictive time
    /// `horizon_s`.
    pub fn new(rho: usize, order: usize, horizon_s: f64) -> Result<Self, GainError> {
        let exact = exact_gains(rho, order, horizon_s)?;
        let k: Vec<f64> = exact.iter().map(rational_to_f64).collect();
        let hurwitz = routh_hurwitz(&exact);
        // k_i(T) = k_i(1)·T^-(ρ-i), so the poles are those at T = 1 divided by T: computed
        // there, where the companion matrix is well scaled whatever T is.
        let poles = if horizon_s == 1.0 {
            error_poles(&k)
        } else {
            let unit: Vec<f64> = exact_gains(rho, order, 1.0)?
                .iter()
                .map(rational_to_f64)
                .collect();
            error_poles(&unit)
                .into_iter()
                .map(|[re, im]| [re / horizon_s, im / horizon_s])
                .collect()
        };
        check_numerics(rho, horizon_s, &k, &poles)?;
        Ok(Self {
            rho,
            order,
            horizon_s,
            k,
            hurwitz,
            poles,
        })
    }

    /// The same as [`Gains::new`], but refuses a non-Hurwitz choice unless `allow_unstable`.
    pub fn stable(
        rho: usize,
        order: usize,
        horizon_s: f64,
        allow_unstable: bool,
    ) -> Result<Self, GainError> {
        let g = Self::new(rho, order, horizon_s)?;
        if !g.hurwitz && !allow_unstable {
            return Err(GainError::NotHurwitz {
                rho,
                order,
                poles: g.poles_string(),
            });
        }
        Ok(g)
    }

    /// The poles as `a±bi` text (the laws' [`ngpc_core::control::Poles`] format them).
    pub fn poles_string(&self) -> String {
        ngpc_core::control::Poles::new(&self.poles).to_string()
    }
}

fn check_args(rho: usize, order: usize, horizon_s: f64) -> Result<(), GainError> {
    if rho == 0 || rho > MAX_RELATIVE_DEGREE {
        return Err(GainError::RelativeDegree {
            got: rho,
            max: MAX_RELATIVE_DEGREE,
        });
    }
    if order > MAX_CONTROL_ORDER {
        return Err(GainError::ControlOrder {
            got: order,
            max: MAX_CONTROL_ORDER,
        });
    }
    if !(horizon_s.is_finite() && horizon_s > 0.0) {
        return Err(GainError::Horizon { got: horizon_s });
    }
    Ok(())
}

fn ratio(n: i64, d: i64) -> BigRational {
    BigRational::new(BigInt::from(n), BigInt::from(d))
}

/// `[z_0 … z_{ρ-1}]`: the first **row** of `M1^{-1} M2` (eq. 6 with ERRATA E1), exactly.
/// Computed once per `(ρ, r)` in a process (the elimination in big rationals costs 0.7 M
/// instructions, most of a scenario's validation; a sweep validates a scenario per variant).
pub fn exact_z(rho: usize, order: usize) -> Result<Vec<BigRational>, GainError> {
    check_args(rho, order, 1.0)?;
    type Known = std::collections::BTreeMap<(usize, usize), Vec<BigRational>>;
    static KNOWN: std::sync::Mutex<Known> = std::sync::Mutex::new(Known::new());
    let known = || KNOWN.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(z) = known().get(&(rho, order)) {
        return Ok(z.clone());
    }
    let z = eliminate_z(rho, order)?;
    known().insert((rho, order), z.clone());
    Ok(z)
}

/// [`exact_z`] by exact Gaussian elimination.
fn eliminate_z(rho: usize, order: usize) -> Result<Vec<BigRational>, GainError> {
    let n = order + 1;
    // M1 = {1/(i+j+2ρ-1)} (r+1)x(r+1), M2 = {1/(i+j+ρ-1)} (r+1)xρ, with 1-based i, j (eqs. 7, 8).
    let mut a: Vec<Vec<BigRational>> = (1..=n)
        .map(|i| {
            (1..=n)
                .map(|j| ratio(1, (i + j + 2 * rho - 1) as i64))
                .collect()
        })
        .collect();
    let mut b: Vec<Vec<BigRational>> = (1..=n)
        .map(|i| {
            (1..=rho)
                .map(|j| ratio(1, (i + j + rho - 1) as i64))
                .collect()
        })
        .collect();
    // Gauss–Jordan elimination; M1 is symmetric positive definite, so every pivot is non-zero.
    for col in 0..n {
        let piv = (col..n)
            .find(|&r| !a[r][col].is_zero())
            .expect("M1 is non-singular");
        a.swap(col, piv);
        b.swap(col, piv);
        let inv = a[col][col].recip();
        for v in a[col].iter_mut() {
            *v = &*v * &inv;
        }
        for v in b[col].iter_mut() {
            *v = &*v * &inv;
        }
        for row in 0..n {
            if row == col || a[row][col].is_zero() {
                continue;
            }
            let f = a[row][col].clone();
            let (pivot_a, pivot_b) = (a[col].clone(), b[col].clone());
            for (v, p) in a[row].iter_mut().zip(&pivot_a) {
                *v -= p * &f;
            }
            for (v, p) in b[row].iter_mut().zip(&pivot_b) {
                *v -= p * &f;
            }
        }
    }
    Ok(b.swap_remove(0))
}

/// The exact gains `k_i = z_i·T^{i-ρ}·ρ!/i!` (eq. 5) for `i = 0..ρ-1`.
pub fn exact_gains(
    rho: usize,
    order: usize,
    horizon_s: f64,
) -> Result<Vec<BigRational>, GainError> {
    check_args(rho, order, horizon_s)?;
    let z = exact_z(rho, order)?;
    // Every f64 is a dyadic rational, so T enters exactly.
    let t = BigRational::from_float(horizon_s).expect("finite horizon");
    let t_inv = t.recip();
    let mut out = Vec::with_capacity(rho);
    for (i, zi) in z.iter().enumerate() {
        // ρ!/i! = (i+1)(i+2)…ρ
        let fact: BigInt = ((i + 1)..=rho).map(BigInt::from).product();
        let mut k = zi * BigRational::from_integer(fact);
        for _ in i..rho {
            k *= &t_inv;
        }
        out.push(k);
    }
    Ok(out)
}

/// Correctly rounded conversion (num-rational rounds to nearest, ties to even).
fn rational_to_f64(q: &BigRational) -> f64 {
    q.to_f64().unwrap_or(f64::NAN)
}

/// Whether `s^ρ + k_{ρ-1}s^{ρ-1} + … + k_0` is Hurwitz, decided exactly by the Routh array.
pub fn routh_hurwitz(k: &[BigRational]) -> bool {
    let n = k.len();
    // Coefficients from the highest power down: a_0 = 1, a_j = k_{n-j}.
    let coeffs: Vec<BigRational> = std::iter::once(BigRational::one())
        .chain(k.iter().rev().cloned())
        .collect();
    let mut prev: Vec<BigRational> = coeffs.iter().step_by(2).cloned().collect();
    let mut cur: Vec<BigRational> = coeffs.iter().skip(1).step_by(2).cloned().collect();
    for _ in 0..n {
        let Some(c0) = cur.first().cloned() else {
            return false;
        };
        if !c0.is_positive() {
            return false;
        }
        let p0 = prev[0].clone();
        let next: Vec<BigRational> = (0..prev.len().saturating_sub(1))
            .map(|j| {
                let pj = &prev[j + 1];
                let cj = cur.get(j + 1).cloned().unwrap_or_else(BigRational::zero);
                (&c0 * pj - &p0 * cj) / &c0
            })
            .collect();
        prev = cur;
        cur = next;
    }
    true
}

/// Roots of `s^ρ + k_{ρ-1}s^{ρ-1} + … + k_0` as `[re, im]`, sorted.
pub fn error_poles(k: &[f64]) -> Vec<[f64; 2]> {
    let n = k.len();
    let mut c = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        c[(i, i - 1)] = 1.0;
    }
    for (i, ki) in k.iter().enumerate() {
        c[(i, n - 1)] = -ki;
    }
    let mut poles: Vec<[f64; 2]> = c
        .complex_eigenvalues()
        .iter()
        .map(|z| [z.re, z.im])
        .collect();
    poles.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    poles
}
