//! A harsher world: a load that changes mid-run, an actuator that saturates (and the integral
//! forms' anti-windup), a sensor that quantises, estimates and delays, and a control period
//! longer than the physics step. Checked against the analytic offset of NGPC under a load, the
//! ordering anti-windup must give, and the sensor's definition applied to the plant's truth.

use ngpc_testbed::control::{ControllerSpec, Gains};
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{RunOptions, RunResult, run};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::sim::signals::Signal;

use crate::common::{scenario_path, scenario_text};

fn scenario(name: &str) -> Scenario {
    Scenario::load(&scenario_path(name)).unwrap()
}

/// Shipped scenario `name` with `from` replaced by `to` once.
fn edited(name: &str, from: &str, to: &str) -> Scenario {
    Scenario::parse(&scenario_text(name, &[(from, to)]), &scenario_path(name)).unwrap()
}

fn spec<'a>(sc: &'a Scenario, label: &str) -> &'a ControllerSpec {
    sc.controllers.iter().find(|c| c.label == label).unwrap()
}

fn go(sc: &Scenario, plant: PlantKind, label: &str) -> RunResult {
    run(sc, plant, spec(sc, label), RunOptions::new(sc.duration_s)).unwrap()
}

#[test]
fn a_load_step_leaves_ngpc_its_analytic_offset_and_the_integral_forms_reject_it() {
    let sc = scenario("load-step");
    let (b, t_step) = (0.5, 5.0);
    // NGPC's error dynamics under an unmodelled force b: ë + k1·ė + k0·e = −G2·b with
    // G2 = 1/m, so the offset settles at e = −b/(m·k0) (the nominal plant, no friction).
    let k0 = Gains::new(2, 3, 1.0).unwrap().k[0];
    let m = 1.0;
    let r = go(&sc, PlantKind::Model, "ngpc");
    let e_end = r.metrics.final_error;
    let want = -b / (m * k0);
    assert!(
        (e_end - want).abs() < 1e-6 * want.abs(),
        "ngpc offset {e_end}, analytic {want}"
    );
    // Before the load it had none.
    let t = r.trace.col(Signal::Time);
    let err = r.trace.col(Signal::Error);
    let before = t.iter().position(|x| *x >= t_step - 0.01).unwrap();
    assert!(err[before].abs() < 1e-9, "{}", err[before]);

    for label in ["ngpc-observer", "ngpc-integral", "pid-predictive"] {
        for plant in [PlantKind::Model, PlantKind::Engine] {
            let r = go(&sc, plant, label);
            let t = r.trace.col(Signal::Time);
            let e = r.trace.col(Signal::Error);
            let peak = t
                .iter()
                .zip(e)
                .filter(|(t, _)| **t >= t_step)
                .map(|(_, e)| e.abs())
                .fold(0.0, f64::max);
            assert!(peak > 1e-4, "{plant}/{label}: the load moved it ({peak})");
            // Rejected to ≤ 1e-6 m within the settling time of the error dynamics (2.5 s
            // allows the 2 % settling of the design and the observer's decay at p0·G2 = 20/s).
            let settle = t.iter().position(|x| *x >= t_step + 2.5).unwrap();
            let worst = e[settle..].iter().map(|e| e.abs()).fold(0.0, f64::max);
            assert!(
                worst <= 1e-6,
                "{plant}/{label}: {worst} m after the settling time"
            );
            // b̂ tracks the true lumped disturbance, which the load is part of.
            let est = r.metrics.final_disturbance_estimate_n.unwrap();
            let truth = r.trace.final_truth.lumped_disturbance_n;
            let tol = if plant == PlantKind::Model {
                1e-6
            } else {
                2e-3
            };
            assert!(
                (est - truth).abs() < tol,
                "{plant}/{label}: b̂ {est}, b {truth}"
            );
            assert!((truth - b).abs() < tol, "{plant}/{label}: b {truth}");
        }
    }
}

#[test]
fn the_load_is_logged_and_part_of_the_true_lumped_disturbance() {
    let sc = scenario("load-step");
    for plant in [PlantKind::Model, PlantKind::Engine] {
        let r = go(&sc, plant, "ngpc-observer");
        assert!(r.trace.has(Signal::LoadForce));
        let t = r.trace.col(Signal::Time);
        let load = r.trace.col(Signal::LoadForce);
        for (t, f) in t.iter().zip(load) {
            // The truths of a tick are those of its period's last physics step (here the one
            // step of the period, which starts at the tick).
            let want = if *t >= 5.0 { 0.5 } else { 0.0 };
            assert_eq!(*f, want, "{plant} at {t}");
        }
    }
    // A scenario without loads has no load column.
    let r = go(&scenario("coulomb-friction"), PlantKind::Model, "ngpc");
    assert!(!r.trace.has(Signal::LoadForce));
}

#[test]
fn ramp_sine_and_table_loads_reach_both_plants_alike() {
    let sc = edited(
        "load-step",
        "[[load]]\nkind = \"step\"\ntime_s = 5.0\nforce_n = 0.5\n",
        "[[load]]\nkind = \"ramp\"\nstart_s = 1.0\nend_s = 3.0\nforce_n = 0.4\n\
         [[load]]\nkind = \"sine\"\namplitude_n = 0.1\nfrequency_hz = 2.0\nstart_s = 4.0\n\
         [[load]]\nkind = \"table\"\ntime_s = [6.0, 7.0]\nforce_n = [-0.3, 0.0]\n",
    );
    let a = go(&sc, PlantKind::Model, "ngpc-observer");
    let b = go(&sc, PlantKind::Engine, "ngpc-observer");
    // The same profile on both plants, bit for bit.
    assert_eq!(
        a.trace.col(Signal::LoadForce),
        b.trace.col(Signal::LoadForce)
    );
    let at = |t0: f64| {
        let t = a.trace.col(Signal::Time);
        a.trace.col(Signal::LoadForce)[t.iter().position(|t| *t >= t0).unwrap()]
    };
    // The profile at the tick (its one physics step starts there): the ramp 0.4·(t − 1)/2
    // between 1 and 3 s; at 6.5 s the ramp's 0.4, the sine 0.1·sin(2π·2·2.5) = 0 and the
    // table's −0.3.
    assert!((at(2.0) - 0.2).abs() < 1e-12, "{}", at(2.0));
    assert!((at(3.5) - 0.4).abs() < 1e-12);
    assert!((at(4.125) - (0.4 + 0.1)).abs() < 1e-9, "{}", at(4.125));
    assert!((at(6.5) - (0.4 - 0.3)).abs() < 1e-9, "{}", at(6.5));
    // The observer keeps the error under the 2 Hz, 0.1 N sine below NGPC's static offset for
    // the same force, 0.1/(m·k0).
    let k0 = Gains::new(2, 3, 1.0).unwrap().k[0];
    assert!(
        a.metrics.final_error.abs() < 0.1 / k0,
        "{}",
        a.metrics.final_error
    );
}

#[test]
fn anti_windup_cuts_the_overshoot_after_saturation() {
    let sc = scenario("saturation-windup");
    for plant in [PlantKind::Model, PlantKind::Engine] {
        let ov = |label: &str| {
            let r = go(&sc, plant, label);
            // The limit is the scenario's, lower than the URDF's: |u applied| ≤ 1.7 N / kt.
            let applied = r.trace.col(Signal::UApplied);
            assert!(
                applied.iter().all(|u| u.abs() <= 1.7 + 1e-12),
                "{plant}/{label}"
            );
            (
                r.metrics.overshoot_pct.unwrap(),
                r.metrics.saturated_time_s,
                r.metrics.settling_time_s.unwrap(),
            )
        };
        let (none, sat_none, settle_none) = ov("integral-none");
        let (cond, _, settle_cond) = ov("integral-conditional");
        let (back, _, settle_back) = ov("integral-back-calc");
        let (obs, sat_obs, _) = ov("ngpc-observer");
        assert!(sat_none > 0.1, "{plant}: the limit was hit ({sat_none} s)");
        assert_eq!(
            sat_obs, 0.0,
            "{plant}: the observer form stays inside the limit"
        );
        // Each anti-windup takes at least 5 points off the overshoot and settles sooner.
        assert!(
            cond < none - 5.0,
            "{plant}: conditional {cond} % vs none {none} %"
        );
        assert!(
            back < none - 5.0,
            "{plant}: back-calculation {back} % vs none {none} %"
        );
        assert!(
            settle_cond < settle_none && settle_back < settle_none,
            "{plant}"
        );
        assert!(obs < cond.min(back), "{plant}: observer {obs} %");
    }
}

#[test]
fn the_saturation_metrics_count_the_ticks_the_limit_cut() {
    let sc = scenario("saturation-windup");
    let r = go(&sc, PlantKind::Model, "integral-none");
    let c = r.trace.col(Signal::UCommanded);
    let a = r.trace.col(Signal::UApplied);
    let cut = c.iter().zip(a).filter(|(c, a)| c != a).count();
    assert!(cut > 0);
    assert_eq!(r.metrics.saturated_fraction, cut as f64 / c.len() as f64);
    assert!((r.metrics.saturated_time_s - cut as f64 * sc.period_s()).abs() < 1e-12);
}

#[test]
fn the_controller_sees_the_quantised_delayed_position_exactly() {
    let sc = scenario("encoder-quantisation");
    let (c, d) = (1e5, 1usize);
    for plant in [PlantKind::Model, PlantKind::Engine] {
        let r = go(&sc, plant, "ngpc-observer");
        let x = r.trace.col(Signal::Position);
        let seen = r.trace.col(Signal::MeasuredPosition);
        let v_seen = r.trace.col(Signal::MeasuredVelocity);
        for (k, s) in seen.iter().enumerate() {
            let from = k.saturating_sub(d);
            assert_eq!(*s, (x[from] * c).round() / c, "{plant} tick {k}");
        }
        // The velocity: the 50 Hz filtered difference of the quantised positions, delayed.
        let h = sc.period_s();
        let alpha = (-2.0 * std::f64::consts::PI * 50.0 * h).exp();
        let q: Vec<f64> = x.iter().map(|x| (x * c).round() / c).collect();
        let mut v = vec![0.0; q.len()];
        for k in 1..q.len() {
            v[k] = alpha * v[k - 1] + (1.0 - alpha) * ((q[k] - q[k - 1]) / h);
        }
        for (k, s) in v_seen.iter().enumerate() {
            assert_eq!(*s, v[k.saturating_sub(d)], "{plant} tick {k}");
        }
        // The truth itself is not quantised.
        assert!(x.iter().any(|x| (x * c).round() / c != *x));
        // It still reaches the reference within a count or two.
        assert!(
            r.metrics.steady_state_error < 3.0 / c,
            "{}",
            r.metrics.steady_state_error
        );
    }
}

#[test]
fn noise_and_quantisation_are_the_same_from_the_same_seed() {
    let with = |seed: &str| {
        edited(
            "encoder-quantisation",
            "seed = 7",
            &format!("seed = {seed}\n[noise]\nposition_std_m = 2e-5"),
        )
    };
    let (a, b, c) = (with("3"), with("3"), with("4"));
    for plant in [PlantKind::Model, PlantKind::Engine] {
        let ra = go(&a, plant, "pid-predictive");
        let rb = go(&b, plant, "pid-predictive");
        let rc = go(&c, plant, "pid-predictive");
        for s in [
            Signal::MeasuredPosition,
            Signal::MeasuredVelocity,
            Signal::Position,
        ] {
            assert_eq!(ra.trace.col(s), rb.trace.col(s), "{plant} {s:?}");
        }
        assert_ne!(
            ra.trace.col(Signal::MeasuredPosition),
            rc.trace.col(Signal::MeasuredPosition)
        );
    }
}

#[test]
fn a_control_period_of_ten_physics_steps_holds_u_between_ticks() {
    let sc = scenario("control-period");
    assert_eq!(sc.period_steps, 10);
    for plant in [PlantKind::Model, PlantKind::Engine] {
        let r = go(&sc, plant, "ngpc-observer");
        // One row per control tick, 10 ms apart, 10 physics steps each.
        assert_eq!(r.trace.len(), 500);
        assert_eq!(r.trace.steps, 5000);
        let t = r.trace.col(Signal::Time);
        assert!((t[1] - t[0] - 0.01).abs() < 1e-12);
        assert!(r.metrics.steady_state_error < 1e-9, "{plant}");
    }
    // Against the continuous design (the law in the integrator's stages), the sampled
    // controller overshoots more as the period grows.
    let overshoot = |period: &str, mode: &str| {
        let sc = edited(
            "control-period",
            "control_period_s = 0.01",
            &format!("control_period_s = {period}\nmodel_loop = \"{mode}\""),
        );
        go(&sc, PlantKind::Model, "pid-predictive")
            .metrics
            .overshoot_pct
            .unwrap()
    };
    let continuous = overshoot("0.001", "continuous");
    let (p1, p10, p40) = (
        overshoot("0.001", "sampled"),
        overshoot("0.01", "sampled"),
        overshoot("0.04", "sampled"),
    );
    assert!(
        (p1 - continuous).abs() < 0.5,
        "1 ms {p1} vs continuous {continuous}"
    );
    assert!(p10 > p1 && p40 > p10, "{p1} {p10} {p40}");
}
