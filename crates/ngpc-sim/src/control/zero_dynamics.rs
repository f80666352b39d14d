//! The zero dynamics of a model at an operating point (assumption A1): the internal motion left
//! when the output is held at its value, linearised. A model of relative degree ρ < n has
//! n − ρ internal states that no controller of the paper's family sees; they must be stable
//! for the loop to be (the law inverts the input–output map, so an unstable zero becomes an
//! unstable closed-loop pole).
//!
//! With the model linearised at the operating point, `ẋ = A·x + B·u`, `y = C·x`, and
//! `C·A^i·B = 0` for `i < ρ − 1`, the input that holds `y ≡ 0` is
//! `u = −(C·A^{ρ−1}·B)^{-1}·C·A^ρ·x`. The states with `C·A^i·x = 0` for every `i < ρ` (the
//! null space `N` of `[C; C·A; …; C·A^{ρ−1}]`) are invariant under the closed matrix
//! `Ā = A − B·(C·A^{ρ−1}·B)^{-1}·C·A^ρ`, and the zeros of the linearisation are the eigenvalues
//! of `Ā` restricted there: `Nᵀ·Ā·N` for an orthonormal `N`.

use nalgebra::DMatrix;
use ngpc_core::ad::{Dual, dual};
use ngpc_core::model::SliderDynamics;

use super::equilibrium::{EquilibriumError, OperatingPoint, linearise, operating_point};
use crate::input::Num;

/// What the zeros say of the internal dynamics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Every zero in the open left half-plane: the internal states settle.
    Stable,
    /// A zero on the imaginary axis (at 0: an internal state that integrates, as a damper's
    /// position under a velocity output): bounded or drifting, never settling by itself.
    Marginal,
    /// A zero in the right half-plane: the internal states grow while the output tracks.
    Unstable,
}

/// The zeros of the model linearised at an operating point.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Zeros {
    /// The zeros `(re, im)`, rad/s, n − ρ of them.
    pub zeros: Vec<(f64, f64)>,
    /// The verdict.
    pub verdict: Verdict,
}

/// The zeros of `model` (relative degree `rho`) at the operating point `op`.
pub fn zeros(
    model: &dyn SliderDynamics,
    rho: usize,
    op: &OperatingPoint,
) -> Result<Zeros, EquilibriumError> {
    let (a, b) = linearise(model, op)?;
    let n = a.nrows();
    // C = ∂h/∂x at the operating point, one forward-mode pass per column.
    let mut c = DMatrix::zeros(1, n);
    for col in 0..n {
        let x: Vec<Dual> = (0..n)
            .map(|i| dual(op.state[i], if i == col { 1.0 } else { 0.0 }))
            .collect();
        let q = model
            .tangent_quantities(&x)
            .ok_or(EquilibriumError::NotDifferentiable)?;
        c[(0, col)] = q.lie[0].c[1];
    }
    Ok(zeros_of(&a, &b, &c, rho))
}

/// The zeros of `(A, B, C)` of relative degree `rho` (see the module's documentation).
pub fn zeros_of(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, rho: usize) -> Zeros {
    let n = a.nrows();
    if rho >= n {
        return Zeros {
            zeros: Vec::new(),
            verdict: Verdict::Stable,
        };
    }
    // O = [C; C·A; …; C·A^{ρ−1}] and C·A^ρ.
    let mut o = DMatrix::zeros(rho, n);
    let mut row = c.clone();
    for i in 0..rho {
        o.set_row(i, &row.row(0));
        row = &row * a;
    }
    let cab = (o.row(rho - 1) * b)[(0, 0)];
    let a_bar = a - b * &row / cab;
    // An orthonormal basis of O's null space: the eigenvectors of Oᵀ·O with eigenvalue ≈ 0
    // (the n − ρ smallest; O has rank ρ where C·A^{ρ−1}·B ≠ 0).
    let eig = (o.transpose() * &o).symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let basis = DMatrix::from_fn(n, n - rho, |r, k| eig.eigenvectors[(r, order[k])]);
    let m = basis.transpose() * a_bar * &basis;
    let zeros: Vec<(f64, f64)> = m
        .complex_eigenvalues()
        .iter()
        .map(|z| (z.re, z.im))
        .collect();
    // On the imaginary axis within rounding of the matrix's size.
    let tol = 1e-9 * (1.0 + a.norm());
    let verdict = if zeros.iter().any(|z| z.0 > tol) {
        Verdict::Unstable
    } else if zeros.iter().any(|z| z.0 >= -tol) {
        Verdict::Marginal
    } else {
        Verdict::Stable
    };
    Zeros { zeros, verdict }
}

/// What a model's zero dynamics mean for a scenario: the zeros (if found), what to warn of, and
/// the reason to refuse a controller that inverts the model (unstable zeros).
#[derive(Clone, Debug, Default)]
pub struct ZeroCheck {
    /// The zeros, where the operating point and the linearisation were found.
    pub zeros: Option<Zeros>,
    /// A warning (marginal or unstable zeros, or zeros that could not be found).
    pub warning: Option<String>,
    /// Why NGPC and its forms cannot run it (unstable zeros).
    pub refusal: Option<String>,
}

/// The zero dynamics of `model` at its equilibrium with the output at `output` (searched from
/// `guess`), told with the states' `names`; `None` when n = ρ (no internal states).
pub fn check_zeros(
    model: &dyn SliderDynamics,
    guess: &[f64],
    output: f64,
    names: &[String],
) -> Option<ZeroCheck> {
    let (n, rho) = (model.state_dim(), model.relative_degree());
    if n <= rho {
        return None;
    }
    let internal = n - rho;
    let found =
        operating_point(model, output, guess).and_then(|op| Ok((zeros(model, rho, &op)?, op)));
    let (z, op) = match found {
        Ok(z) => z,
        Err(e) => {
            return Some(ZeroCheck {
                warning: Some(format!(
                    "n − ρ = {internal} internal state(s): their dynamics (the zero dynamics, \
                     assumption A1) must be stable for the loop to be, and could not be checked \
                     here: {e}"
                )),
                ..ZeroCheck::default()
            });
        }
    };
    let list = z
        .zeros
        .iter()
        .map(|(re, im)| match *im {
            0.0 => Num(*re).to_string(),
            im => format!(
                "{} {} {}j",
                Num(*re),
                if im < 0.0 { "−" } else { "+" },
                Num(im.abs())
            ),
        })
        .collect::<Vec<_>>()
        .join(", ");
    let at = crate::input::named_state(names, &op.state);
    let what = format!(
        "n − ρ = {internal} internal state(s); the zero dynamics (assumption A1) linearised at \
         the operating point ({at}, u = {}) have the zero(s) {list} rad/s",
        Num(op.u)
    );
    let (warning, refusal) = match z.verdict {
        Verdict::Stable => (None, None),
        Verdict::Marginal => (
            Some(format!(
                "{what}: marginal (on the imaginary axis; at 0, an internal state that \
                 integrates), so it drifts or holds but does not settle by itself"
            )),
            None,
        ),
        Verdict::Unstable => {
            let why = format!(
                "{what}: unstable (the model is not minimum phase), so the internal states grow \
                 while the output tracks"
            );
            (
                Some(format!(
                    "{why}; the linear pid does not invert the model, but check its closed loop \
                     (`ngpc analyze`)"
                )),
                Some(format!(
                    "{why}; NGPC and its observer, integral, PI and PID forms invert the \
                     input–output map and need stable zero dynamics (assumption A1): choose an \
                     output whose zero dynamics are stable, or use `pid`, which does not invert \
                     the model"
                )),
            )
        }
    };
    Some(ZeroCheck {
        zeros: Some(z),
        warning,
        refusal,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A transfer function's zeros are known: (s + 3)/(s³ + 2s² + 5s + 1) in controllable
    /// canonical form has relative degree 2 and its one zero at −3; (s − 2)/… at +2; s/… at 0.
    #[test]
    fn the_zeros_of_a_canonical_form_are_its_numerators_roots() {
        let a = DMatrix::from_row_slice(3, 3, &[0., 1., 0., 0., 0., 1., -1., -5., -2.]);
        let b = DMatrix::from_row_slice(3, 1, &[0., 0., 1.]);
        for (b0, zero, verdict) in [
            (3.0, -3.0, Verdict::Stable),
            (-2.0, 2.0, Verdict::Unstable),
            (0.0, 0.0, Verdict::Marginal),
        ] {
            let c = DMatrix::from_row_slice(1, 3, &[b0, 1., 0.]);
            let z = zeros_of(&a, &b, &c, 2);
            assert_eq!(z.zeros.len(), 1);
            assert!((z.zeros[0].0 - zero).abs() < 1e-12, "{:?}", z.zeros);
            assert_eq!(z.zeros[0].1, 0.0);
            assert_eq!(z.verdict, verdict);
        }
    }

    /// A pair of complex zeros: numerator s² + 2s + 10 (roots −1 ± 3j) over a quartic.
    #[test]
    fn complex_zeros_come_as_a_pair() {
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., -2., -3., -4., -5.,
            ],
        );
        let b = DMatrix::from_row_slice(4, 1, &[0., 0., 0., 1.]);
        let c = DMatrix::from_row_slice(1, 4, &[10., 2., 1., 0.]);
        let z = zeros_of(&a, &b, &c, 2);
        let mut im: Vec<f64> = z.zeros.iter().map(|z| z.1).collect();
        im.sort_by(f64::total_cmp);
        assert!(z.zeros.iter().all(|z| (z.0 + 1.0).abs() < 1e-10), "{:?}", z);
        assert!((im[0] + 3.0).abs() < 1e-10 && (im[1] - 3.0).abs() < 1e-10);
        assert_eq!(z.verdict, Verdict::Stable);
    }
}
