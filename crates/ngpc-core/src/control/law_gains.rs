//! The gains a law runs with: `k_0 … k_{ρ-1}` of the error polynomial
//! `s^ρ + k_{ρ-1}s^{ρ-1} + … + k_0` (eq. 59), as fixed-size numbers.

use crate::model::MAX_RELATIVE_DEGREE;

/// The roots of the error polynomial as `[re, im]` (as many as ρ), when they were computed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Poles {
    len: usize,
    roots: [[f64; 2]; MAX_RELATIVE_DEGREE],
}

impl Poles {
    /// The first [`MAX_RELATIVE_DEGREE`] of `roots`.
    pub fn new(roots: &[[f64; 2]]) -> Self {
        let len = roots.len().min(MAX_RELATIVE_DEGREE);
        let mut r = [[0.0; 2]; MAX_RELATIVE_DEGREE];
        r[..len].copy_from_slice(&roots[..len]);
        Self { len, roots: r }
    }

    /// The roots.
    pub fn as_slice(&self) -> &[[f64; 2]] {
        &self.roots[..self.len]
    }
}

impl core::fmt::Display for Poles {
    /// `a±bi` to the tables' significant digits ([`crate::echo::Sig`]), comma-separated; "not
    /// computed" when there are none.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.len == 0 {
            return f.write_str("not computed");
        }
        for (i, &[re, im]) in self.as_slice().iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            let (re, abs_im) = (crate::echo::Sig::new(re), crate::echo::Sig::new(im.abs()));
            if im == 0.0 {
                write!(f, "{re}")?;
            } else if im > 0.0 {
                write!(f, "{re}+{abs_im}i")?;
            } else {
                write!(f, "{re}-{abs_im}i")?;
            }
        }
        Ok(())
    }
}

/// The gains of one NGPC design, as the laws use them.
///
/// The testbed designs them exactly (`ngpc_testbed::control::Gains`, big rationals) and hands
/// them over with `From`; a deployed controller can be given them as numbers with
/// [`LawGains::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawGains {
    /// Relative degree ρ.
    pub rho: usize,
    /// The control order r of the design, if they come from one.
    pub order: Option<usize>,
    /// `k_0 … k_{ρ-1}` in `k[..ρ]` (`k_ρ = 1` is implied).
    pub k: [f64; MAX_RELATIVE_DEGREE],
    /// Whether every root of the error polynomial has a negative real part.
    pub hurwitz: bool,
    /// The roots of the error polynomial, if computed.
    pub poles: Poles,
}

impl LawGains {
    /// Gains given as numbers: `k = [k_0, …, k_{ρ-1}]`, with stability decided by the Routh
    /// array in `f64`. `rho` must be `1..=MAX_RELATIVE_DEGREE` and `k` have `rho` entries (the
    /// laws refuse other sets when they are built).
    pub fn new(rho: usize, k: &[f64]) -> Self {
        let mut g = [f64::NAN; MAX_RELATIVE_DEGREE];
        let n = k.len().min(MAX_RELATIVE_DEGREE);
        g[..n].copy_from_slice(&k[..n]);
        let valid = (1..=MAX_RELATIVE_DEGREE).contains(&rho) && k.len() == rho;
        Self {
            rho,
            order: None,
            k: g,
            hurwitz: valid && routh_hurwitz(&g[..rho]),
            poles: Poles::default(),
        }
    }

    /// `k_0 … k_{ρ-1}`.
    pub fn k(&self) -> &[f64] {
        &self.k[..self.rho.min(MAX_RELATIVE_DEGREE)]
    }

    /// Whether the set is usable: ρ in range and every gain finite.
    pub fn is_well_formed(&self) -> bool {
        (1..=MAX_RELATIVE_DEGREE).contains(&self.rho) && self.k().iter().all(|v| v.is_finite())
    }

    /// "r = 3" for a design, "k = [...]" for gains given as numbers (for messages).
    pub fn design(&self) -> Design<'_> {
        Design(self)
    }
}

/// How a gain set came about, for messages: see [`LawGains::design`].
pub struct Design<'a>(&'a LawGains);

impl core::fmt::Display for Design<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.0.order {
            Some(r) => write!(f, "r = {r}"),
            None => write!(f, "k = {:?}", self.0.k()),
        }
    }
}

/// Whether `s^ρ + k_{ρ-1}s^{ρ-1} + … + k_0` is Hurwitz, by the Routh array in `f64` (every
/// entry of its first column > 0).
fn routh_hurwitz(k: &[f64]) -> bool {
    let rho = k.len();
    // Coefficients from the highest power down: a[0] = 1, a[i] = k[ρ-i].
    let mut a = [0.0; MAX_RELATIVE_DEGREE + 1];
    a[0] = 1.0;
    for i in 1..=rho {
        a[i] = k[rho - i];
    }
    let w = rho / 2 + 1;
    let mut prev = [0.0; MAX_RELATIVE_DEGREE / 2 + 2];
    let mut cur = [0.0; MAX_RELATIVE_DEGREE / 2 + 2];
    for j in 0..w {
        prev[j] = a.get(2 * j).copied().unwrap_or(0.0);
        cur[j] = a.get(2 * j + 1).copied().unwrap_or(0.0);
    }
    if prev[0] <= 0.0 {
        return false;
    }
    for _ in 0..rho {
        // NaN is not > 0: a NaN entry is not Hurwitz either.
        if cur[0].is_nan() || cur[0] <= 0.0 {
            return false;
        }
        let mut next = [0.0; MAX_RELATIVE_DEGREE / 2 + 2];
        for j in 0..w {
            next[j] = (cur[0] * prev[j + 1] - prev[0] * cur[j + 1]) / cur[0];
        }
        prev = cur;
        cur = next;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn routh_agrees_with_known_polynomials() {
        // s + 2; s^2 + 3s + 2 = (s+1)(s+2); the paper's s^2 + 16s + 280/3.
        assert!(routh_hurwitz(&[2.0]));
        assert!(routh_hurwitz(&[2.0, 3.0]));
        assert!(routh_hurwitz(&[280.0 / 3.0, 16.0]));
        // s^3 + s^2 + s + 1 = (s+1)(s^2+1): marginal, not Hurwitz; s^2 - s + 1: unstable.
        assert!(!routh_hurwitz(&[1.0, 1.0, 1.0]));
        assert!(!routh_hurwitz(&[1.0, -1.0]));
        // (s+1)^3 = s^3 + 3s^2 + 3s + 1; (s+1)(s+2)(s+3)(s+4) = s^4 + 10s^3 + 35s^2 + 50s + 24.
        assert!(routh_hurwitz(&[1.0, 3.0, 3.0]));
        assert!(routh_hurwitz(&[24.0, 50.0, 35.0, 10.0]));
        // s^4 + s^3 + s^2 + s + 1 has roots on the right half plane.
        assert!(!routh_hurwitz(&[1.0, 1.0, 1.0, 1.0]));
    }
}
