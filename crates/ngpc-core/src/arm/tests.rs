//! The joint-space laws held to the closed-loop dynamics they promise, on the exact model.

#![allow(clippy::needless_range_loop)] // matrix code reads best with indices

use super::*;
use crate::rigid::tests::spatial_chain;

/// The paper's ρ = 2, r = 3 design at T = 1 s: k0 = 280/3, k1 = 16 (ERRATA E1, E2), scaled
/// per joint by a T of its own (T_i = 1/(1 + i/8)): k0 ∝ 1/T², k1 ∝ 1/T.
fn design(n: usize, rate: f64, chain: &Chain) -> ArmDesign {
    let k0 = core::array::from_fn(|i| 280.0 / 3.0 * (1.0 + i as f64 / 8.0).powi(2));
    let k1 = core::array::from_fn(|i| 16.0 * (1.0 + i as f64 / 8.0));
    let ranges = [[-1.5, 1.5]; MAX_DOF];
    let q0 = [0.1; MAX_DOF];
    let b = observer_bound(
        chain,
        &q0[..n],
        &ranges[..n],
        &[1.0; MAX_DOF][..n],
        rate,
        64,
    )
    .unwrap();
    ArmDesign {
        k0,
        k1,
        x: b.x,
        pid: [JointPid::default(); MAX_DOF],
    }
}

/// The exact plant, the law inside every RK4 stage (the continuous loop), a constant
/// disturbance `d`, the reference `r`: returns the error of every joint at each 1 ms.
fn simulate(
    ctrl: &mut ArmController,
    q0: &Vec8,
    r: &ArmRef,
    d: &Vec8,
    seconds: f64,
    mut each: impl FnMut(f64, &Vec8, &Vec8, &ArmOutput),
) {
    let ch = *ctrl.chain();
    let n = ch.dof();
    let h = 1e-3;
    // y = [q, q̇, z].
    let f = |c: &mut ArmController, y: &[Vec8; 3]| -> [Vec8; 3] {
        c.set_state(&y[2]);
        let out = c.law(&y[0], &y[1], r);
        let m = ch.mass_matrix(&y[0]);
        let b = ch.bias(&y[0], &y[1]);
        let rhs: Vec8 = core::array::from_fn(|i| out.tau[i] + d[i] - b[i]);
        let l = linalg::cholesky(&m, n).unwrap();
        let qdd = linalg::cholesky_solve(&l, &rhs, n);
        let zd = c.rate(&y[0], &y[1], r, &out.tau).unwrap();
        [y[1], qdd, zd]
    };
    ctrl.start(q0, &[0.0; MAX_DOF], r);
    let mut y = [*q0, [0.0; MAX_DOF], *ctrl.state()];
    let steps = (seconds / h).round() as usize;
    let axpy = |y: &[Vec8; 3], k: &[Vec8; 3], s: f64| -> [Vec8; 3] {
        core::array::from_fn(|a| core::array::from_fn(|i| y[a][i] + s * k[a][i]))
    };
    for step in 0..=steps {
        ctrl.set_state(&y[2]);
        let out = ctrl.law(&y[0], &y[1], r);
        each(step as f64 * h, &y[0], &y[1], &out);
        let k1 = f(ctrl, &y);
        let k2 = f(ctrl, &axpy(&y, &k1, h / 2.0));
        let k3 = f(ctrl, &axpy(&y, &k2, h / 2.0));
        let k4 = f(ctrl, &axpy(&y, &k3, h));
        y = core::array::from_fn(|a| {
            core::array::from_fn(|i| {
                y[a][i] + h / 6.0 * (k1[a][i] + 2.0 * k2[a][i] + 2.0 * k3[a][i] + k4[a][i])
            })
        });
    }
    ctrl.set_state(&y[2]);
}

/// e(t) of ë + k1 ė + k0 e = 0 from e(0) = e0, ė(0) = 0 (both underdamped here).
fn error_solution(k0: f64, k1: f64, e0: f64, t: f64) -> f64 {
    let a = -k1 / 2.0;
    let w = (k0 - k1 * k1 / 4.0).sqrt();
    e0 * (a * t).exp() * ((w * t).cos() - a / w * (w * t).sin())
}

#[test]
fn ngpc_on_the_exact_model_decouples_every_joint_into_its_error_polynomial() {
    for n in [2, 3, 7] {
        let ch = spatial_chain(n, 40 + n as u64);
        let d = design(n, 20.0, &ch);
        for j in 0..n {
            let mut c = ArmController::new(ch, ArmForm::Ngpc, d).unwrap();
            let q0: Vec8 = core::array::from_fn(|i| 0.1 * i as f64);
            let mut r = ArmRef {
                q: q0,
                ..Default::default()
            };
            let step = 0.2;
            r.q[j] += step;
            let mut worst = [0.0f64; 2];
            simulate(&mut c, &q0, &r, &[0.0; MAX_DOF], 1.0, |t, q, _, _| {
                for i in 0..n {
                    let e = r.q[i] - q[i];
                    if i == j {
                        let want = error_solution(d.k0[j], d.k1[j], step, t);
                        worst[0] = worst[0].max((e - want).abs());
                    } else {
                        worst[1] = worst[1].max(e.abs());
                    }
                }
            });
            assert!(
                worst[0] < 1e-9 * step,
                "n {n} joint {j}: its error is off by {}",
                worst[0]
            );
            assert!(
                worst[1] < 1e-9 * step,
                "n {n} joint {j}: others moved by {}",
                worst[1]
            );
        }
    }
}

#[test]
fn the_integral_form_and_the_matrix_pid_predictive_form_are_one_law() {
    let ch = spatial_chain(7, 3);
    let d = design(7, 15.0, &ch);
    let mut a = ArmController::new(ch, ArmForm::NgpcIntegral, d).unwrap();
    let mut b = ArmController::new(ch, ArmForm::PidPredictive, d).unwrap();
    for k in 0..20 {
        let f = |i: usize, s: f64| ((k * 7 + i * 3) as f64 * s).sin();
        let q: Vec8 = core::array::from_fn(|i| f(i, 0.7));
        let qd: Vec8 = core::array::from_fn(|i| f(i, 1.3));
        let r = ArmRef {
            q: core::array::from_fn(|i| f(i, 0.4)),
            qd: core::array::from_fn(|i| f(i, 2.1)),
            qdd: core::array::from_fn(|i| f(i, 0.9)),
        };
        let z: Vec8 = core::array::from_fn(|i| f(i, 1.7) * 0.1);
        a.set_state(&z);
        b.set_state(&z);
        let (oa, ob) = (a.law(&q, &qd, &r), b.law(&q, &qd, &r));
        for i in 0..7 {
            assert!(
                (oa.tau[i] - ob.tau[i]).abs() < 1e-12 * (1.0 + oa.tau[i].abs()),
                "τ[{i}]"
            );
            assert!((oa.d_hat[i] - ob.d_hat[i]).abs() < 1e-12 * (1.0 + oa.d_hat[i].abs()));
        }
    }
}

/// With the law in the loop the observer is integral action (ż = −X⁻¹v): from the same
/// bumpless start the observer and integral forms run the same trajectory.
#[test]
fn the_observer_in_the_loop_is_the_integral_form() {
    let ch = spatial_chain(3, 8);
    let d = design(3, 10.0, &ch);
    let q0 = [0.2; MAX_DOF];
    let r = ArmRef {
        q: [0.5; MAX_DOF],
        ..Default::default()
    };
    let dist: Vec8 = core::array::from_fn(|i| 0.3 - 0.2 * i as f64);
    let run = |form| {
        let mut c = ArmController::new(ch, form, d).unwrap();
        let mut qs = std::vec::Vec::new();
        simulate(&mut c, &q0, &r, &dist, 6.0, |_, q, _, o| {
            qs.push((*q, o.d_hat))
        });
        qs
    };
    let (a, b) = (run(ArmForm::NgpcObserver), run(ArmForm::NgpcIntegral));
    for (k, ((qa, da), (qb, db))) in a.iter().zip(&b).enumerate() {
        for i in 0..3 {
            assert!((qa[i] - qb[i]).abs() < 1e-9, "q[{i}] at step {k}");
            assert!(
                (da[i] - db[i]).abs() < 1e-7,
                "d̂[{i}] at step {k}: {} {}",
                da[i],
                db[i]
            );
        }
    }
    // And both reach the disturbance.
    let (_, dl) = a.last().unwrap();
    for i in 0..3 {
        assert!(
            (dl[i] - dist[i]).abs() < 1e-6,
            "d̂[{i}] = {} against {}",
            dl[i],
            dist[i]
        );
    }
}

/// For a constant disturbance the estimate converges at least at the rate X guarantees.
#[test]
fn the_observer_converges_at_least_at_the_guaranteed_rate() {
    for n in [2, 7] {
        let ch = spatial_chain(n, 11);
        let ranges = [[-1.5, 1.5]; MAX_DOF];
        let b = observer_bound(
            &ch,
            &[0.1; MAX_DOF][..n],
            &ranges[..n],
            &[1.0; MAX_DOF][..n],
            8.0,
            256,
        )
        .unwrap();
        assert!(b.rate > 0.0 && b.rate <= 8.0 + 1e-9, "γ = {}", b.rate);
        let d = design(n, 8.0, &ch);
        let mut c = ArmController::new(ch, ArmForm::NgpcObserver, d).unwrap();
        let q0 = [0.1; MAX_DOF];
        let r = ArmRef {
            q: q0,
            ..Default::default()
        };
        let dist: Vec8 = core::array::from_fn(|i| 1.0 + 0.5 * i as f64);
        let mut norms = std::vec::Vec::new();
        simulate(&mut c, &q0, &r, &dist, 1.5, |t, _, _, o| {
            let u: f64 = (0..n)
                .map(|i| d.x[i] * (dist[i] - o.d_hat[i]).powi(2))
                .sum();
            norms.push((t, u.sqrt()));
        });
        let u0 = norms[0].1;
        for &(t, u) in &norms {
            assert!(
                u <= u0 * (-b.rate * t).exp() * (1.0 + 1e-9) + 1e-12,
                "n {n}: at {t} s"
            );
        }
    }
}

/// The sampled observer on a velocity that changes by exactly h·M⁻¹(τ + d − C q̇ − g) over
/// each period (d constant): its error ε = d̂ − d contracts as backward Euler of
/// ε̇ = −X⁻¹M⁻¹ε says, (I + hX⁻¹M⁻¹) ε⁺ = ε, and in the norm |X^{1/2}ε| it shrinks however far
/// h·λ_max(X⁻¹M⁻¹) is beyond 1 (where integrating [30]'s z with q̇ held grows).
#[test]
fn the_sampled_observer_contracts_as_backward_euler_at_any_period() {
    let ch = spatial_chain(4, 21);
    let n = 4;
    let q: Vec8 = core::array::from_fn(|i| 0.3 * i as f64);
    let qd: Vec8 = core::array::from_fn(|i| if i < n { 0.2 - 0.1 * i as f64 } else { 0.0 });
    let tau: Vec8 = core::array::from_fn(|i| if i < n { 1.0 + i as f64 } else { 0.0 });
    let dist: Vec8 = core::array::from_fn(|i| if i < n { 0.5 - 0.2 * i as f64 } else { 0.0 });
    let m = ch.mass_matrix(&q);
    let b = ch.bias(&q, &qd);
    let l = linalg::cholesky(&m, n).unwrap();
    let acc = linalg::cholesky_solve(&l, &core::array::from_fn(|i| tau[i] + dist[i] - b[i]), n);
    for (rate, h) in [(30.0, 1e-3), (30.0, 0.2), (3000.0, 0.05)] {
        let d = design(n, rate, &ch);
        let mut c = ArmController::new(ch, ArmForm::NgpcObserver, d).unwrap();
        let z0: Vec8 = core::array::from_fn(|i| -0.5 + 0.4 * i as f64);
        c.set_state(&z0);
        c.advance(&q, &qd, &ArmRef::default(), &tau, h).unwrap();
        let qd1: Vec8 = core::array::from_fn(|i| qd[i] + h * acc[i]);
        c.measure(&qd1).unwrap();
        let before: Vec8 = core::array::from_fn(|i| {
            if i < n {
                z0[i] + qd[i] / d.x[i] - dist[i]
            } else {
                0.0
            }
        });
        let after: Vec8 = core::array::from_fn(|i| {
            if i < n {
                c.state()[i] + qd1[i] / d.x[i] - dist[i]
            } else {
                0.0
            }
        });
        let m_inv_after = linalg::cholesky_solve(&l, &after, n);
        for i in 0..n {
            let back = after[i] + h * m_inv_after[i] / d.x[i];
            assert!(
                (back - before[i]).abs() < 1e-10 * (1.0 + before[i].abs()),
                "h {h}: ε[{i}]"
            );
        }
        let norm = |e: &Vec8| (0..n).map(|i| d.x[i] * e[i] * e[i]).sum::<f64>().sqrt();
        assert!(norm(&after) < norm(&before), "h {h}: it must contract");
    }
}

#[test]
fn a_gain_that_is_not_positive_is_refused_with_its_joint() {
    let ch = spatial_chain(3, 2);
    let mut d = design(3, 10.0, &ch);
    d.k1[2] = 0.0;
    let err = ArmController::new(ch, ArmForm::Ngpc, d).unwrap_err();
    assert_eq!(
        err,
        ArmError::Gain {
            name: "k1",
            joint: 2,
            value: 0.0
        }
    );
    // Plain NGPC reads no X; the observer does.
    let mut d = design(3, 10.0, &ch);
    d.x[1] = f64::NAN;
    assert!(ArmController::new(ch, ArmForm::Ngpc, d).is_ok());
    assert!(matches!(
        ArmController::new(ch, ArmForm::NgpcObserver, d),
        Err(ArmError::Gain {
            name: "x",
            joint: 1,
            ..
        })
    ));
}
