//! The little dense linear algebra a joint-space law needs, on fixed `MAX_DOF` arrays: the
//! Cholesky solve of a symmetric positive-definite system and the symmetric eigenproblem
//! (cyclic Jacobi). No allocation; `n` ≤ `MAX_DOF` rows are read.

#![allow(clippy::needless_range_loop)] // matrix code reads best with indices

use crate::math;
use crate::rigid::MAX_DOF;

/// A square matrix of at most `MAX_DOF` rows (row-major).
pub type Mat = [[f64; MAX_DOF]; MAX_DOF];
/// A vector of at most `MAX_DOF` entries.
pub type Vec8 = [f64; MAX_DOF];

/// `a · x` over the first `n` rows and columns.
pub fn mul(a: &Mat, x: &Vec8, n: usize) -> Vec8 {
    let mut y = [0.0; MAX_DOF];
    for (yi, row) in y.iter_mut().zip(a).take(n) {
        *yi = row[..n].iter().zip(&x[..n]).map(|(a, b)| a * b).sum();
    }
    y
}

/// The lower Cholesky factor of the symmetric `a` (first `n` rows), or `None` when `a` is not
/// positive definite (a pivot ≤ 0 or not finite).
pub fn cholesky(a: &Mat, n: usize) -> Option<Mat> {
    let mut l = [[0.0; MAX_DOF]; MAX_DOF];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = a[i][i] - s;
                if !(d > 0.0 && d.is_finite()) {
                    return None;
                }
                l[i][i] = math::sqrt(d);
            } else {
                l[i][j] = (a[i][j] - s) / l[j][j];
            }
        }
    }
    Some(l)
}

/// Solves `L Lᵀ x = b` with the factor of [`cholesky`].
pub fn cholesky_solve(l: &Mat, b: &Vec8, n: usize) -> Vec8 {
    let mut y = [0.0; MAX_DOF];
    for i in 0..n {
        let s: f64 = (0..i).map(|k| l[i][k] * y[k]).sum();
        y[i] = (b[i] - s) / l[i][i];
    }
    let mut x = [0.0; MAX_DOF];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| l[k][i] * x[k]).sum();
        x[i] = (y[i] - s) / l[i][i];
    }
    x
}

/// The eigenvalues and eigenvectors (columns of the second) of the symmetric `a`, by cyclic
/// Jacobi rotations until the off-diagonal part is below 1e-15 of the matrix's size (at most
/// 50 sweeps; a 7×7 mass matrix takes 5–6). `a = V diag(λ) Vᵀ`.
pub fn sym_eigen(a: &Mat, n: usize) -> (Vec8, Mat) {
    let mut a = *a;
    let mut v = [[0.0; MAX_DOF]; MAX_DOF];
    for (i, row) in v.iter_mut().enumerate().take(n) {
        row[i] = 1.0;
    }
    let size: f64 = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| a[i][j] * a[i][j])
        .sum();
    let tol = 1e-30 * size;
    for _ in 0..50 {
        let off: f64 = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off <= tol {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q] == 0.0 {
                    continue;
                }
                // The rotation that zeroes a[p][q] (Golub & Van Loan, alg. 8.4.1).
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + math::sqrt(theta * theta + 1.0));
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / math::sqrt(t * t + 1.0);
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut().take(n) {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let mut lambda = [0.0; MAX_DOF];
    for (i, l) in lambda.iter_mut().enumerate().take(n) {
        *l = a[i][i];
    }
    (lambda, v)
}

/// The largest and the smallest eigenvalue of the symmetric `a`.
pub fn extreme_eigenvalues(a: &Mat, n: usize) -> (f64, f64) {
    let (l, _) = sym_eigen(a, n);
    l[..n]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize) -> Mat {
        // B Bᵀ + n·1 for a fixed B.
        let mut a = [[0.0; MAX_DOF]; MAX_DOF];
        let b = |i: usize, j: usize| ((i * 7 + j * 3) % 5) as f64 - 1.7 + 0.1 * (i as f64);
        for i in 0..n {
            for j in 0..n {
                a[i][j] = (0..n).map(|k| b(i, k) * b(j, k)).sum::<f64>();
            }
            a[i][i] += n as f64;
        }
        a
    }

    #[test]
    fn cholesky_solves_and_eigen_reassembles_an_spd_matrix() {
        for n in 1..=MAX_DOF {
            let a = spd(n);
            let x: Vec8 = core::array::from_fn(|i| 0.3 * i as f64 - 1.0);
            let b = mul(&a, &x, n);
            let l = cholesky(&a, n).unwrap();
            let got = cholesky_solve(&l, &b, n);
            for i in 0..n {
                assert!((got[i] - x[i]).abs() < 1e-12, "n {n} x[{i}]");
            }
            let (lam, v) = sym_eigen(&a, n);
            for i in 0..n {
                for j in 0..n {
                    let back: f64 = (0..n).map(|k| v[i][k] * lam[k] * v[j][k]).sum();
                    assert!(
                        (back - a[i][j]).abs() < 1e-11 * (1.0 + a[i][j].abs()),
                        "n {n}"
                    );
                    let orth: f64 = (0..n).map(|k| v[k][i] * v[k][j]).sum();
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((orth - want).abs() < 1e-12, "n {n}: VᵀV");
                }
            }
        }
    }

    #[test]
    fn cholesky_refuses_an_indefinite_matrix() {
        let mut a = [[0.0; MAX_DOF]; MAX_DOF];
        a[0][0] = 1.0;
        a[0][1] = 2.0;
        a[1][0] = 2.0;
        a[1][1] = 1.0;
        assert!(cholesky(&a, 2).is_none());
        let (lo, hi) = extreme_eigenvalues(&a, 2);
        assert!(
            (lo + 1.0).abs() < 1e-14 && (hi - 3.0).abs() < 1e-14,
            "{lo} {hi}"
        );
    }
}
