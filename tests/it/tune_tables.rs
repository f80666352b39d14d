//! `ngpc tune`'s look-up tables against independent computations: the closed forms of ρ = 1 and
//! of the underdamped ρ = 2 response, and an RK4 integration of the error dynamics for ρ ≤ 4.

use ngpc_testbed::control::Gains;
use ngpc_testbed::study::tune::{StepShape, choose, shape_of, table};

/// RK4 of the error dynamics with gains `k` from e = 1, on a grid of 1e-4 (T = 1). The state
/// lives in a fixed array (ρ ≤ 4): the same arithmetic as on vectors, without an allocation
/// per stage.
fn rk4_response(k: &[f64], t_end: f64) -> Vec<f64> {
    let rho = k.len();
    assert!(rho <= 4);
    let h = 1e-4;
    let f = |z: &[f64; 4]| -> [f64; 4] {
        let mut d = [0.0; 4];
        d[..rho - 1].copy_from_slice(&z[1..rho]);
        d[rho - 1] = -(0..rho).map(|i| k[i] * z[i]).sum::<f64>();
        d
    };
    let add = |a: &[f64; 4], b: &[f64; 4], c: f64| {
        let mut out = [0.0; 4];
        for i in 0..rho {
            out[i] = a[i] + c * b[i];
        }
        out
    };
    let mut z = [0.0; 4];
    z[0] = 1.0;
    let n = (t_end / h).ceil() as usize;
    let mut y = Vec::with_capacity(n + 1);
    // 10 RK4 substeps per grid step.
    for _ in 0..=n {
        y.push(1.0 - z[0]);
        for _ in 0..10 {
            let s = h / 10.0;
            let k1 = f(&z);
            let k2 = f(&add(&z, &k1, s / 2.0));
            let k3 = f(&add(&z, &k2, s / 2.0));
            let k4 = f(&add(&z, &k3, s));
            for i in 0..rho {
                z[i] += s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    }
    y
}

#[test]
fn rho_1_is_a_first_order_lag() {
    // k0 = 3/(2T) for r = 0: y = 1 − exp(−k0 t), settling ln(50)/k0, rise ln(9)/k0.
    let s = StepShape::of(1, 0).unwrap().unwrap();
    let k0 = 1.5;
    assert_eq!(s.overshoot_pct, 0.0);
    assert!(
        (s.settling_per_t - 50f64.ln() / k0).abs() < 2e-4,
        "{}",
        s.settling_per_t
    );
    assert!(
        (s.rise_per_t - 9f64.ln() / k0).abs() < 1e-6,
        "{}",
        s.rise_per_t
    );
}

#[test]
fn rho_2_r_3_has_the_underdamped_closed_form_overshoot() {
    // e'' + 16 e' + 280/3 e = 0: overshoot exp(−ζπ/√(1−ζ²)) with ζ = k1/(2√k0).
    let s = StepShape::of(2, 3).unwrap().unwrap();
    let (k0, k1) = (280.0f64 / 3.0, 16.0f64);
    let zeta = k1 / (2.0 * k0.sqrt());
    let expect = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp() * 100.0;
    assert!(
        (s.overshoot_pct - expect).abs() < 1e-6,
        "{} vs {expect}",
        s.overshoot_pct
    );
    assert!((s.overshoot_pct - 0.965).abs() < 0.001);
}

#[test]
fn the_matrix_exponential_agrees_with_an_rk4_integration_for_rho_up_to_4() {
    for rho in 1..=4 {
        for s in table(rho, 8).unwrap() {
            let g = Gains::new(rho, s.order, 1.0).unwrap();
            let y = rk4_response(&g.k, (s.settling_per_t * 3.0).max(1.0));
            let (o, st, r) = shape_of(&y);
            assert!(
                (o - s.overshoot_pct).abs() < 1e-6,
                "rho {rho} r {}: {o} vs {}",
                s.order,
                s.overshoot_pct
            );
            assert!(
                (st - s.settling_per_t).abs() <= 1.01e-4,
                "rho {rho} r {}: {st} vs {}",
                s.order,
                s.settling_per_t
            );
            assert!(
                (r - s.rise_per_t).abs() < 1e-6,
                "rho {rho} r {}: {r} vs {}",
                s.order,
                s.rise_per_t
            );
        }
    }
}

#[test]
fn the_inverse_meets_the_spec_best_first() {
    let c = choose(2, 8, 1.0, 0.8).unwrap();
    assert!(!c.is_empty());
    for ch in &c {
        assert!(ch.shape.overshoot_pct <= 1.0);
        // The response at the chosen T settles at the spec: 0.8 s.
        assert!((ch.shape.settling_per_t * ch.horizon_s - 0.8).abs() < 1e-12);
    }
    let k0 = |i: usize| c[i].shape.k[0] * c[i].horizon_s.powi(-2);
    for i in 1..c.len() {
        assert!(k0(i - 1) <= k0(i), "sorted by k0");
    }
    // r = 0, 1, 2 overshoot more than 1 %: not offered.
    assert!(c.iter().all(|ch| ch.shape.order >= 3));
}

/// `ngpc tune ARGS` from the crate's folder: (exit code, stdout, stderr).
fn tune(args: &[&str]) -> (i32, String, String) {
    let mut all = vec!["tune"];
    all.extend_from_slice(args);
    crate::common::ngpc_in(&crate::common::root(), &all)
}

#[test]
fn each_tune_flag_out_of_its_range_is_exit_2_naming_that_flag() {
    // 14 cases: each flag's own message, never another flag's.
    for (args, flag, other) in [
        (
            &["--overshoot-max", "NaN", "--settling-s", "1"][..],
            "--overshoot-max",
            "--settling-s",
        ),
        (
            &["--overshoot-max", "-1", "--settling-s", "1"],
            "--overshoot-max",
            "--settling-s",
        ),
        (
            &["--overshoot-max", "inf", "--settling-s", "1"],
            "--overshoot-max",
            "--settling-s",
        ),
        (
            &["--overshoot-max", "5%", "--settling-s", "1"],
            "--overshoot-max",
            "--settling-s",
        ),
        (&["--overshoot-max", "5"], "--settling-s", "--rho"),
        (&["--settling-s", "NaN"], "--settling-s", "--overshoot-max"),
        (&["--settling-s", "0"], "--settling-s", "--overshoot-max"),
        (&["--settling-s", "-1"], "--settling-s", "--overshoot-max"),
        (&["--settling-s=-1e-3"], "--settling-s", "--overshoot-max"),
        (&["--settling-s", "inf"], "--settling-s", "--overshoot-max"),
        (
            &["--overshoot-max", "5", "--settling-s", "1e-400"],
            "--settling-s",
            "--overshoot-max",
        ),
        (&["--rho", "9"], "--rho", "--max-order"),
        (&["--rho", "0"], "--rho", "--max-order"),
        (&["--max-order", "17"], "--max-order", "--rho"),
    ] {
        let (code, out, err) = tune(args);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
        assert!(err.contains(flag), "{args:?}: {err}");
        assert!(!err.contains(other), "{args:?} blames {other}: {err}");
        assert!(out.is_empty(), "{args:?}: nothing printed: {out}");
    }
}

/// The (rho, r, T) rows of `ngpc tune ARGS --json`.
fn choices(args: &[&str]) -> Vec<(u64, u64, f64)> {
    let mut all = args.to_vec();
    all.push("--json");
    let (code, out, err) = tune(&all);
    assert_eq!(code, 0, "{args:?}: {err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    v.as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let s = &c["shape"];
            let t = c["horizon_s"].as_f64().unwrap();
            (s["rho"].as_u64().unwrap(), s["order"].as_u64().unwrap(), t)
        })
        .collect()
}

/// Whether `ngpc gains` accepts (rho, r, T), with every gain finite.
fn gains_accept(rho: u64, order: u64, t: f64) -> bool {
    let (rho, order, t) = (rho.to_string(), order.to_string(), format!("{t:e}"));
    let (code, out, _) = crate::common::ngpc_in(
        &crate::common::root(),
        &[
            "gains",
            "--rho",
            &rho,
            "--order",
            &order,
            "--horizon",
            &t,
            "--json",
        ],
    );
    code == 0 && {
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["k"]
            .as_array()
            .unwrap()
            .iter()
            .all(|k| k.as_f64().is_some_and(f64::is_finite))
    }
}

#[test]
fn a_settling_time_whose_t_gains_refuses_is_exit_2_and_the_range_it_names_holds() {
    // 1e308 s and 1e-300 s used to print infinite and zero gains with exit 0.
    for (rho, s) in [
        ("2", "1e308"),
        ("2", "1e-300"),
        ("1", "1e308"),
        ("4", "1e-300"),
    ] {
        let (code, out, err) = tune(&["--rho", rho, "--settling-s", s]);
        assert_eq!(code, 2, "--rho {rho} --settling-s {s}: {out}{err}");
        assert!(
            err.contains("--settling-s") && err.contains("refuses that T"),
            "{err}"
        );
        assert!(
            err.len() < 400,
            "one short message, no 300-digit numbers: {err}"
        );
        // The T it names is one `ngpc gains` refuses: the bound is gains' own.
        let t: f64 = err
            .split("gives T = ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .unwrap()
            .parse()
            .unwrap();
        let order: u64 = err
            .split(", r = ")
            .nth(1)
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(!gains_accept(rho.parse().unwrap(), order, t), "{err}");
        // The range it names: at both ends every T offered is one `ngpc gains` accepts.
        let range = err.rsplit("must be within ").next().unwrap();
        let (lo, hi) = range
            .trim()
            .trim_end_matches(" s")
            .split_once(" and ")
            .unwrap();
        for end in [lo, hi.trim()] {
            let c = choices(&[
                "--rho",
                rho,
                "--max-order",
                &order.to_string(),
                "--settling-s",
                end,
            ]);
            let row = c
                .iter()
                .find(|c| c.1 == order)
                .unwrap_or_else(|| panic!("{c:?}"));
            assert!(
                gains_accept(row.0, row.1, row.2),
                "--settling-s {end}: {row:?}"
            );
        }
    }
}
