//! The engine plant in open loop against physics laws: Coulomb friction with stiction, the
//! contact carrying the weight, coast-down, joint limits, and the spring against the model
//! plant.

use ngpc_testbed::plant::engine::GRAVITY_M_S2;
use ngpc_testbed::plant::urdf::load_slider;
use ngpc_testbed::plant::{EngineConfig, EnginePlant, ModelPlant, ModelPlantConfig, Plant};

fn spec(file: &str) -> ngpc_testbed::plant::urdf::SliderSpec {
    load_slider(&crate::common::root().join("models").join(file), None).unwrap()
}

/// A free carriage: no spring, no damping, contact friction b0.
fn free(b0: f64, v0: f64) -> EnginePlant {
    let mut s = spec("slider.urdf");
    s.damping_ns_m = 0.0;
    let mut cfg = EngineConfig::from_spec(s, 1e-3).with_duffing(|p| {
        p.f1_n_m = 0.0;
        p.f3_n_m3 = 0.0;
    });
    cfg.coulomb_n = b0;
    cfg.initial_velocity_m_s = v0;
    EnginePlant::new(cfg)
}

#[test]
fn pushes_below_the_coulomb_level_leave_the_carriage_stuck() {
    for f in [0.05, 0.1, 0.19] {
        let mut p = free(0.2, 0.0);
        p.command(f);
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            p.step();
            if k > 10 {
                worst = worst.max(p.measure().velocity_m_s().abs());
            }
        }
        assert!(worst <= 1e-6, "push {f} N: |v| up to {worst:e} m/s");
        let fr = p.truth().friction_force_n;
        assert!((fr + f).abs() <= 0.01 * f, "push {f} N: friction {fr} N");
        assert!(
            p.measure().position_m().abs() < 1e-5,
            "{}",
            p.measure().position_m()
        );
    }
}

#[test]
fn pushes_above_it_accelerate_at_f_minus_b0_over_m_with_friction_b0_and_normal_mg() {
    let m = 1.0;
    for f in [0.21, 0.3, 0.5, 1.0] {
        let mut p = free(0.2, 0.0);
        p.command(f);
        for _ in 0..100 {
            p.step();
        }
        let v0 = p.measure().velocity_m_s();
        let (mut fr, mut nf) = (Vec::new(), Vec::new());
        for _ in 0..1000 {
            p.step();
            fr.push(p.truth().friction_force_n);
            nf.push(p.truth().normal_force_n);
        }
        let a = (p.measure().velocity_m_s() - v0) / 1.0;
        let expect = (f - 0.2) / m;
        assert!(
            ((a - expect) / expect).abs() < 0.01,
            "push {f}: a = {a} vs {expect}"
        );
        for (x, y) in fr.iter().zip(&nf) {
            assert!((x + 0.2).abs() < 0.002, "push {f}: friction {x}");
            assert!(
                (y - m * GRAVITY_M_S2).abs() < 0.005 * m * GRAVITY_M_S2,
                "push {f}: normal {y}"
            );
        }
    }
}

#[test]
fn coast_down_decelerates_at_b0_over_m_and_stops_at_v0_m_over_b0() {
    let mut p = free(0.2, 0.3);
    p.command(0.0);
    let mut stop = None;
    let mut v_at_half = 0.0;
    for k in 1..=2500 {
        p.step();
        if k == 500 {
            v_at_half = p.measure().velocity_m_s();
        }
        if stop.is_none() && p.measure().velocity_m_s().abs() < 1e-6 {
            stop = Some(k as f64 * 1e-3);
        }
    }
    let decel = (0.3 - v_at_half) / 0.5;
    assert!(((decel - 0.2) / 0.2).abs() < 0.01, "deceleration {decel}");
    let t = stop.expect("stops");
    assert!(((t - 1.5) / 1.5).abs() < 0.01, "stopped at {t} s");
    assert!(p.measure().velocity_m_s().abs() < 1e-6);
}

#[test]
fn joint_limits_hold() {
    let mut p = free(0.0, 0.0);
    p.command(50.0);
    for _ in 0..3000 {
        p.step();
    }
    let x = p.measure().position_m();
    assert!(x <= 0.5 + 1e-3 && x > 0.49, "{x}");
}

#[test]
fn effort_limit_clamps_the_actuator() {
    let mut p = free(0.0, 0.0);
    assert_eq!(p.command(80.0), 50.0);
    assert_eq!(p.command(-1e9), -50.0);
    assert_eq!(p.command(3.0), 3.0);
}

/// Free oscillation from 10 mm, spring only: the engine against the RK4 model plant.
fn spring_deviation(step_s: f64) -> f64 {
    let mut s = spec("slider.urdf");
    s.damping_ns_m = 0.0;
    let mut cfg = EngineConfig::from_spec(s, step_s);
    cfg.coulomb_n = 0.0;
    cfg.initial_position_m = 0.01;
    let params = cfg.duffing_params().unwrap();
    let mut e = EnginePlant::new(cfg);
    let mut mc = ModelPlantConfig::new(params, step_s / 100.0);
    mc.initial_state[0] = 0.01;
    let mut m = ModelPlant::new(mc);
    e.command(0.0);
    m.command(0.0);
    let ratio = 100;
    let n = (2.0 / step_s).round() as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..n {
        e.step();
        for _ in 0..ratio {
            m.step();
        }
        worst = worst.max((e.measure().position_m() - m.measure().position_m()).abs());
    }
    worst
}

#[test]
fn spring_only_the_engine_follows_the_model_plant_first_order_in_the_step() {
    let steps = [1e-3, 5e-4, 2.5e-4, 1.25e-4];
    let devs: Vec<f64> = steps.iter().map(|h| spring_deviation(*h)).collect();
    for (h, d) in steps.iter().zip(&devs) {
        eprintln!(
            "step {h:e} s: max |x_engine - x_model| over 2 s = {d:.3e} m ({:.3} % of 10 mm)",
            d / 0.01 * 100.0
        );
    }
    // First order: each halving of the step halves the deviation.
    for w in devs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.8..2.2).contains(&ratio), "ratio {ratio}: {devs:?}");
    }
    // The deviation is the symplectic-Euler start: the first step kicks the velocity by h·a0
    // where the exact solution has h·a0/2 by mid-step, an error δv = h·a0/2 in the initial
    // velocity, i.e. a position error of about δv/ω. a0 = (f1·x0 + f3·x0³)/m, ω from the
    // Duffing equivalent stiffness f1 + 3/4·f3·A².
    let (x0, m, f1, f3): (f64, f64, f64, f64) = (0.01, 1.0, 100.0, 500_000.0);
    let a0 = (f1 * x0 + f3 * x0 * x0 * x0) / m;
    let w = ((f1 + 0.75 * f3 * x0 * x0) / m).sqrt();
    let predicted = 1e-3 * a0 / 2.0 / w;
    assert!(
        (devs[0] / predicted - 1.0).abs() < 0.2,
        "1 ms: {:e} vs predicted {predicted:e}",
        devs[0]
    );
    // Within 0.5 % of the amplitude from 0.5 ms on.
    assert!(devs[1] < 0.005 * 0.01, "0.5 ms: {:e}", devs[1]);
}
