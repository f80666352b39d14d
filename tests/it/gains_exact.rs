//! The NGPC gains (eqs. 5–8, ERRATA E1/E2) against independent derivations: the paper's sanity
//! values, closed forms, the normal equations of the cost (55) solved exactly in a separate
//! formulation, and a numerical least-squares minimisation of (55).

#![allow(clippy::needless_range_loop)] // matrix code reads best with indices

use nalgebra::{DMatrix, DVector};
use ngpc_testbed::control::gains::{GainError, Gains, exact_gains, routh_hurwitz};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};

#[test]
fn rho1_r0_is_three_over_two_t() {
    for t in [1.0, 0.5, 2.0, 0.3, 7.25] {
        let g = Gains::new(1, 0, t).unwrap();
        assert_eq!(g.k, vec![3.0 / (2.0 * t)], "T = {t}");
    }
}

#[test]
fn paper_example_rho2_r3_t1_is_280_over_3_and_16() {
    // ERRATA E2: k0 = 93.333 (printed 99.333 and swapped with k1).
    let g = Gains::new(2, 3, 1.0).unwrap();
    assert_eq!(g.k, vec![280.0 / 3.0, 16.0]);
    assert!(g.hurwitz);
}

#[test]
fn gains_scale_as_t_to_the_minus_rho_minus_i() {
    for rho in 1..=6 {
        for r in [0, 2, 5] {
            let base = Gains::new(rho, r, 1.0).unwrap();
            for t in [0.25, 0.7, 3.0] {
                let g = Gains::new(rho, r, t).unwrap();
                for i in 0..rho {
                    let expect = base.k[i] * t.powi(-((rho - i) as i32));
                    let rel = (g.k[i] - expect).abs() / expect.abs();
                    assert!(
                        rel < 1e-14,
                        "rho {rho} r {r} T {t} i {i}: {} vs {expect}",
                        g.k[i]
                    );
                }
            }
        }
    }
}

/// r = 0 closed form: M1 = 1/(2ρ+1), so z_i = (2ρ+1)/(i+1+ρ) and k_i = z_i·ρ!/i!·T^{i-ρ}.
#[test]
fn control_order_zero_matches_closed_form_bit_for_bit() {
    for rho in 1..=8usize {
        for t in [1.0, 0.5, 2.0] {
            let g = Gains::new(rho, 0, t).unwrap();
            for i in 0..rho {
                let fact: i64 = ((i + 1)..=rho).map(|q| q as i64).product();
                let num = (2 * rho as i64 + 1) * fact;
                let den = (i + 1 + rho) as i64;
                // num and den are exact in f64; one division is correctly rounded, and the
                // scaling by a power of two is exact.
                let expect = (num as f64 / den as f64) * t.powi(i as i32 - rho as i32);
                assert_eq!(g.k[i], expect, "rho {rho} i {i} T {t}");
            }
        }
    }
}

fn q(n: i64, d: i64) -> BigRational {
    BigRational::new(BigInt::from(n), BigInt::from(d))
}

fn fact(n: usize) -> BigInt {
    (1..=n)
        .map(BigInt::from)
        .product::<BigInt>()
        .max(BigInt::from(1))
}

/// A second, independent exact derivation from the cost (55) for the integrator chain
/// `y^{[ρ]} = u` at T = 1: the prediction is `ŷ(τ) = Σ_j y_j τ^j/j! + Σ_k u_k τ^{ρ+k}/(ρ+k)!`,
/// and ∂J/∂u = 0 gives `G·u = −H·y` with
/// `G_kl = 1/((2ρ+k+l+1)(ρ+k)!(ρ+l)!)`, `H_kj = 1/((ρ+k+j+1)(ρ+k)! j!)`.
/// With `y = e_j`, the first element of u is `−k_j` (eq. 3 with G1 = 1, L_f^ρ h = 0).
fn gains_from_cost(rho: usize, r: usize) -> Vec<BigRational> {
    let n = r + 1;
    let mut g: Vec<Vec<BigRational>> = (0..n)
        .map(|k| {
            (0..n)
                .map(|l| {
                    BigRational::new(
                        BigInt::from(1),
                        BigInt::from((2 * rho + k + l + 1) as i64) * fact(rho + k) * fact(rho + l),
                    )
                })
                .collect()
        })
        .collect();
    let mut h: Vec<Vec<BigRational>> = (0..n)
        .map(|k| {
            (0..rho)
                .map(|j| {
                    -BigRational::new(
                        BigInt::from(1),
                        BigInt::from((rho + k + j + 1) as i64) * fact(rho + k) * fact(j),
                    )
                })
                .collect()
        })
        .collect();
    // Plain Gaussian elimination with back substitution (a different algorithm from the
    // library's Gauss–Jordan on M1).
    for c in 0..n {
        let p = (c..n).find(|&r| !g[r][c].is_zero()).unwrap();
        g.swap(c, p);
        h.swap(c, p);
        for r2 in (c + 1)..n {
            let f = &g[r2][c] / &g[c][c];
            for j in c..n {
                let t = &g[c][j] * &f;
                g[r2][j] -= t;
            }
            for j in 0..rho {
                let t = &h[c][j] * &f;
                h[r2][j] -= t;
            }
        }
    }
    let mut u = vec![vec![BigRational::zero(); rho]; n];
    for c in (0..n).rev() {
        for j in 0..rho {
            let mut acc = h[c][j].clone();
            for l in (c + 1)..n {
                acc -= &g[c][l] * &u[l][j];
            }
            u[c][j] = acc / &g[c][c];
        }
    }
    u[0].iter().map(|v| -v.clone()).collect()
}

#[test]
fn exact_gains_equal_the_cost_normal_equations_exactly_and_round_correctly() {
    for rho in 1..=8 {
        for r in 0..=8 {
            let lib = exact_gains(rho, r, 1.0).unwrap();
            let cost = gains_from_cost(rho, r);
            assert_eq!(lib, cost, "rho {rho} r {r}");
            let g = Gains::new(rho, r, 1.0).unwrap();
            for i in 0..rho {
                // num-rational's conversion rounds to nearest: the f64 gain is the correctly
                // rounded exact value (relative error ≤ 2^-53).
                let exact = cost[i].to_f64().unwrap();
                assert_eq!(g.k[i], exact, "rho {rho} r {r} i {i}");
                let back = BigRational::from_float(g.k[i]).unwrap();
                let rel = ((&back - &cost[i]) / &cost[i]).to_f64().unwrap().abs();
                assert!(rel <= 1.2e-16, "rho {rho} r {r} i {i}: rel {rel}");
            }
        }
    }
}

/// Numerical minimisation of (55): the prediction sampled on a Simpson grid over [0, T] and the
/// weighted least-squares problem solved by SVD in f64.
fn gains_by_least_squares(rho: usize, r: usize, t: f64) -> Vec<f64> {
    let m = 4001;
    let h = t / (m - 1) as f64;
    let factorial = |n: usize| (1..=n).map(|v| v as f64).product::<f64>();
    let mut a = DMatrix::<f64>::zeros(m, r + 1);
    let mut w = vec![0.0; m];
    for s in 0..m {
        let tau = s as f64 * h;
        let simpson = if s == 0 || s == m - 1 {
            1.0
        } else if s % 2 == 1 {
            4.0
        } else {
            2.0
        };
        w[s] = (simpson * h / 3.0).sqrt();
        for k in 0..=r {
            a[(s, k)] = w[s] * tau.powi((rho + k) as i32) / factorial(rho + k);
        }
    }
    let svd = a.clone().svd(true, true);
    (0..rho)
        .map(|j| {
            let b = DVector::from_iterator(
                m,
                (0..m).map(|s| -w[s] * (s as f64 * h).powi(j as i32) / factorial(j)),
            );
            let u = svd.solve(&b, 1e-300).unwrap();
            -u[0]
        })
        .collect()
}

#[test]
fn exact_gains_agree_with_numerical_minimisation_of_the_cost() {
    for rho in 1..=4 {
        for r in 0..=3 {
            for t in [1.0, 0.6] {
                let g = Gains::new(rho, r, t).unwrap();
                let ls = gains_by_least_squares(rho, r, t);
                for i in 0..rho {
                    let rel = (g.k[i] - ls[i]).abs() / g.k[i].abs();
                    assert!(
                        rel < 1e-6,
                        "rho {rho} r {r} T {t} i {i}: exact {} vs numerical {}",
                        g.k[i],
                        ls[i]
                    );
                }
            }
        }
    }
}

#[test]
fn rho_up_to_4_is_hurwitz_for_every_order_up_to_8_and_rho5_r0_is_not() {
    for rho in 1..=4 {
        for r in 0..=8 {
            let g = Gains::new(rho, r, 1.0).unwrap();
            assert!(g.hurwitz, "rho {rho} r {r}");
            assert!(
                g.poles.iter().all(|p| p[0] < 0.0),
                "rho {rho} r {r}: poles {:?}",
                g.poles
            );
            assert_eq!(g.poles.len(), rho);
        }
    }
    let g = Gains::new(5, 0, 1.0).unwrap();
    assert!(!g.hurwitz);
    assert!(g.poles.iter().any(|p| p[0] >= 0.0), "poles {:?}", g.poles);
    assert!(matches!(
        Gains::stable(5, 0, 1.0, false),
        Err(GainError::NotHurwitz { .. })
    ));
    assert!(Gains::stable(5, 0, 1.0, true).is_ok());
}

#[test]
fn routh_array_agrees_with_known_polynomials() {
    // s^2 + 3s + 2 = (s+1)(s+2): stable. s^3 + s^2 + s + 1 = (s+1)(s^2+1): marginal, not Hurwitz.
    assert!(routh_hurwitz(&[q(2, 1), q(3, 1)]));
    assert!(!routh_hurwitz(&[q(1, 1), q(1, 1), q(1, 1)]));
    // s^3 + 6s^2 + 11s + 6 = (s+1)(s+2)(s+3).
    assert!(routh_hurwitz(&[q(6, 1), q(11, 1), q(6, 1)]));
    // s^2 - s + 1: unstable.
    assert!(!routh_hurwitz(&[q(1, 1), q(-1, 1)]));
}

#[test]
fn poles_are_roots_of_the_error_polynomial() {
    let g = Gains::new(3, 2, 0.8).unwrap();
    for [re, im] in &g.poles {
        let s = nalgebra::Complex::new(*re, *im);
        let mut p = nalgebra::Complex::new(1.0, 0.0);
        for i in (0..3).rev() {
            p = p * s + g.k[i];
        }
        assert!(p.norm() < 1e-9 * g.k[0], "residual {p} at {s}");
    }
}

#[test]
fn invalid_gain_arguments_are_clear_errors() {
    let e = Gains::new(0, 3, 1.0).unwrap_err();
    assert!(e.to_string().contains("rho = 0"), "{e}");
    let e = Gains::new(9, 3, 1.0).unwrap_err();
    assert!(e.to_string().contains("allowed 1..=8"), "{e}");
    let e = Gains::new(2, 17, 1.0).unwrap_err();
    assert!(e.to_string().contains("control order r = 17"), "{e}");
    for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = Gains::new(2, 3, t).unwrap_err();
        assert!(matches!(e, GainError::Horizon { .. }), "{e}");
        assert!(e.to_string().contains("predictive time T"), "{e}");
    }
}
