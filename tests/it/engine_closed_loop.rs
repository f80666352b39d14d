//! Closed loops on the engine plant: the same controllers and loop as on the model plant, with
//! one line changed.

use crate::common::*;

use ngpc_testbed::control::{Controller, Start};
use ngpc_testbed::plant::urdf::load_slider;
use ngpc_testbed::plant::{EngineConfig, EnginePlant};
use ngpc_testbed::reference::Reference;
use ngpc_testbed::sim::LoopOptions;
use ngpc_testbed::sim::signals::Trace;

fn engine(file: &str, coulomb_n: f64, step_s: f64) -> EnginePlant {
    let s = load_slider(&root().join("models").join(file), None).unwrap();
    let mut cfg = EngineConfig::from_spec(s, step_s);
    cfg.coulomb_n = coulomb_n;
    EnginePlant::new(cfg)
}

fn run(plant: &mut EnginePlant, c: Box<dyn Controller>, duration_s: f64) -> Trace {
    step_response(plant, c, LoopOptions::new(1, duration_s))
}

fn analytic_deviation_at(step_s: f64) -> f64 {
    analytic_deviation(&run(&mut engine("slider.urdf", 0.0, step_s), ngpc(), 3.0))
}

#[test]
fn nominal_engine_follows_the_analytic_error_dynamics_and_converges_with_the_step() {
    let d1 = analytic_deviation_at(1e-3);
    let d2 = analytic_deviation_at(5e-4);
    eprintln!("ngpc on the engine vs e'' + k1 e' + k0 e = 0: 1 ms {d1:e} m, 0.5 ms {d2:e} m");
    assert!(d1 < 0.005 * 0.01, "1 ms: {d1:e}");
    assert!(d2 < 0.7 * d1, "0.5 ms {d2:e} vs 1 ms {d1:e}");
}

#[test]
fn model_error_on_the_engine_ngpc_settles_at_the_static_balance_integral_forms_at_the_setpoint() {
    let xs = plus20_ngpc_static_position();
    let tr = run(&mut engine("slider-plus20.urdf", 0.0, 1e-3), ngpc(), 10.0);
    let x = tr.final_output;
    assert!(
        ((x - xs) / xs).abs() < 1e-3,
        "ngpc {x} vs static balance {xs}"
    );
    for c in [
        integral(Start::Paper),
        observer(Start::Bumpless),
        pid_predictive(Start::Paper),
    ] {
        let name = c.kind();
        let tr = run(&mut engine("slider-plus20.urdf", 0.0, 1e-3), c, 10.0);
        let e = 0.01 - tr.final_output;
        assert!(e.abs() < 1e-6, "{name}: offset {e:e}");
    }
}

#[test]
fn with_contact_friction_the_integral_forms_remove_the_offset_ngpc_leaves() {
    let tr = run(&mut engine("slider.urdf", 0.2, 1e-3), ngpc(), 10.0);
    let ngpc_offset = 0.01 - tr.final_output;
    // Stuck inside the friction band: |k0·m·e| ≤ b0 (plus what the spring model leaves).
    assert!(ngpc_offset.abs() > 1e-4, "ngpc offset {ngpc_offset:e}");
    assert!(
        ngpc_offset.abs() <= 0.2 / (gains().k[0] * 1.0) * 1.01,
        "ngpc offset {ngpc_offset:e}"
    );
    for c in [
        pid_predictive(Start::Paper),
        integral(Start::Paper),
        observer(Start::Bumpless),
    ] {
        let name = c.kind();
        let tr = run(&mut engine("slider.urdf", 0.2, 1e-3), c, 10.0);
        let sse = tr
            .recompute_metrics(&Reference::step(0.01))
            .steady_state_error;
        eprintln!(
            "{name}: steady-state |e| {sse:e} m (ngpc {:e} m)",
            ngpc_offset.abs()
        );
        assert!(
            sse < 0.05 * ngpc_offset.abs(),
            "{name}: {sse:e} vs ngpc {ngpc_offset:e}"
        );
    }
}

#[test]
fn two_engine_runs_are_bit_identical() {
    let go = || {
        run(
            &mut engine("slider.urdf", 0.2, 1e-3),
            pid_predictive(Start::Paper),
            2.0,
        )
    };
    let (a, b) = (go(), go());
    // Two seconds at 1 ms: a row per control tick, a physics step each.
    assert_eq!((a.len(), a.steps), (2000, 2000));
    assert_bit_identical(&a, &b, "two engine runs");
}
