//! Formula models in closed loop on the model plant: Theorem 1 (a disturbance of higher
//! relative degree than the input leaves the output untouched), the Duffing slider written as
//! formulas against `kind = "duffing"`, and each shipped formula model following the nominal
//! error dynamics `e^(ρ) + k_{ρ−1} e^(ρ−1) + … + k_0 e = 0` in the continuous loop.

use std::path::Path;

use ngpc_testbed::control::Gains;
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::sim::signals::{Signal, Trace};

use crate::common::{analytic_error, scenario_copy};

fn load(dir: &Path, name: &str, edits: &[(&str, &str)]) -> Scenario {
    Scenario::load(Path::new(&scenario_copy(dir, name, edits))).unwrap()
}

fn trace(sc: &Scenario, controller: usize) -> Trace {
    let spec = &sc.controllers[controller];
    run(sc, PlantKind::Model, spec, RunOptions::new(sc.duration_s))
        .unwrap_or_else(|e| panic!("{}: {e}", sc.name))
        .trace
}

#[test]
fn theorem_1_a_disturbance_of_higher_relative_degree_leaves_the_output_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let with = load(dir.path(), "decoupling", &[]);
    assert!(!with.load.is_empty());
    let mut without = with.clone();
    without.load = Default::default();
    let (a, b) = (trace(&with, 0), trace(&without, 0));
    // The load moves the internal state w …
    let w_gap = a
        .col(Signal::Position)
        .iter()
        .zip(b.col(Signal::Position))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let u_gap = a
        .col(Signal::UApplied)
        .iter()
        .zip(b.col(Signal::UApplied))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    // … so the control differs (it cancels w), but the output does not, to 1e-9 of the step.
    assert!(
        u_gap > 0.1,
        "the load must reach the plant: u moved by {u_gap:e}"
    );
    assert!(
        w_gap <= 1e-9 * 0.01,
        "the output moved by {w_gap:e} m under the load"
    );
    eprintln!(
        "Theorem 1: output with and without the load differ by at most {w_gap:e} m (u by {u_gap:.3})"
    );
}

#[test]
fn the_duffing_slider_written_as_formulas_runs_as_kind_duffing_on_both_plants() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The same nominal and true plant (the paper's, with 0.2 N of contact friction),
    // controller, reference and timing; the formula model read as a slider for the engine.
    let formula = load(
        d,
        "formula-duffing",
        &[(
            "params = { m = 1.2, c = 6.0, k1 = 120.0, k3 = 600000.0 }",
            "",
        )],
    );
    for (plant, loop_mode) in [
        (PlantKind::Model, "continuous"),
        (PlantKind::Model, "sampled"),
        (PlantKind::Engine, "sampled"),
    ] {
        let family = crate::common::duffing_family(d, "ngpc-observer", loop_mode);
        let mut formula = formula.clone();
        formula.model_loop = family.model_loop;
        let run_on = |sc: &Scenario| {
            run(
                sc,
                plant,
                &sc.controllers[0],
                RunOptions::new(sc.duration_s),
            )
            .unwrap()
            .trace
        };
        let (a, b) = (run_on(&formula), run_on(&family));
        assert_eq!(a.len(), b.len());
        let mut worst: f64 = 0.0;
        for s in [Signal::Position, Signal::Velocity, Signal::UApplied] {
            for (x, y) in a.col(s).iter().zip(b.col(s)) {
                worst = worst.max((x - y).abs() / y.abs().max(1e-3));
            }
        }
        assert!(
            worst <= 1e-12,
            "{plant} {loop_mode}: formula against duffing {worst:e} relative"
        );
        eprintln!(
            "formula-duffing against kind = duffing ({plant}, {loop_mode}): {worst:e} relative"
        );
    }
}

/// The largest |e(t) − e_analytic(t)| after the step at `t0` of `amplitude`, for gains `k`.
fn deviation(tr: &Trace, k: &[f64], t0: f64, from: f64, amplitude: f64) -> f64 {
    tr.col(Signal::Time)
        .iter()
        .zip(tr.col(Signal::Position))
        .filter(|(t, _)| **t >= t0)
        .map(|(t, y)| {
            let tau = t - t0;
            let e = match k.len() {
                1 => amplitude * (-k[0] * tau).exp(),
                _ => analytic_error(k[0], k[1], amplitude, tau),
            };
            ((from + amplitude - y) - e).abs()
        })
        .fold(0.0, f64::max)
}

/// A formula scenario made nominal, and its step.
struct Case {
    name: &'static str,
    edits: Vec<(&'static str, &'static str)>,
    rho: usize,
    order: usize,
    horizon_s: f64,
    t0: f64,
    from: f64,
    amplitude: f64,
}

#[test]
fn each_formula_model_follows_the_nominal_error_dynamics_in_the_continuous_loop() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Each scenario with edits making the plant the nominal model and plain ngpc the
    // controller, its ρ, r and T, and its step's time, start and size.
    let cases = [
        Case {
            name: "formula-duffing",
            edits: vec![
                (
                    "params = { m = 1.2, c = 6.0, k1 = 120.0, k3 = 600000.0 }",
                    "",
                ),
                ("kind = \"ngpc-observer\"", "kind = \"ngpc\""),
                ("p0 = 20.0", ""),
                ("coulomb_n = 0.2", "coulomb_n = 0.0"),
            ],
            rho: 2,
            order: 3,
            horizon_s: 1.0,
            t0: 0.0,
            from: 0.0,
            amplitude: 0.01,
        },
        Case {
            name: "maglev",
            edits: vec![
                ("params = { m = 0.055 }", ""),
                ("kind = \"ngpc-integral\"", "kind = \"ngpc\""),
                ("p0 = 20.0", ""),
                // The step at the start: a step inside the run falls between an RK4 step's
                // stages, which the error dynamics do not describe.
                ("time_s = 0.5", "time_s = 0.0"),
                // T = 0.2 s puts the poles at −40 ± 27i /s: RK4 at 0.1 ms resolves them to
                // the tolerance (at 1 ms it is 7e-11 m off).
                ("step_s = 0.001", "step_s = 0.0001"),
                ("control_period_s = 0.001", "control_period_s = 0.0001"),
            ],
            rho: 2,
            order: 3,
            horizon_s: 0.2,
            t0: 0.0,
            from: 0.0,
            amplitude: -0.002,
        },
        Case {
            name: "tank-level",
            edits: vec![("time_s = 1.0", "time_s = 0.0")],
            rho: 1,
            order: 2,
            horizon_s: 2.0,
            t0: 0.0,
            from: 0.5,
            amplitude: 0.2,
        },
    ];
    for Case {
        name,
        edits,
        rho,
        order,
        horizon_s,
        t0,
        from,
        amplitude,
    } in cases
    {
        let sc = load(d, name, &edits);
        let c = sc
            .controllers
            .iter()
            .position(|c| c.kind().name() == "ngpc")
            .unwrap();
        let k = Gains::new(rho, order, horizon_s).unwrap().k;
        let tr = trace(&sc, c);
        let dev = deviation(&tr, &k, t0, from, amplitude);
        assert!(
            dev <= 1e-9 * amplitude.abs(),
            "{name}: {dev:e} from the error dynamics"
        );
        eprintln!(
            "{name}: the continuous loop is within {dev:e} of the nominal error dynamics (step {amplitude})"
        );
    }
}
