//! The nonlinear PID predictive controller (eq. 41) on every model of relative degree 2:
//! against the integral form (32) and the observer form (20)–(23), which it equals for any
//! G2(x)/G1(x) (docs/controllers.md derives it); against a *scheduled* integral ∫I(x)·e, which
//! it equals only where I(x) is constant; the Duffing slider written as formulas against
//! `kind = "duffing"` on both plants; and driven as a user drives it, through `ngpc run`,
//! `analyze`, `tune --scenario` and `bench --scenario`.

use std::path::Path;

use ngpc_core::model::ControlAffineModel;
use ngpc_testbed::control::{
    ControlInput, ControlOutput, Controller, ControllerKind, Gains, build_controller,
};
use ngpc_testbed::model::ModelSpec;
use ngpc_testbed::plant::{FormulaPlant, FormulaPlantConfig, PlantKind};
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::sim::signals::{Signal, Trace};
use ngpc_testbed::sim::{LoopMode, LoopOptions, run_loop};

use crate::common::{ngpc_in, scenario_copy};

fn load(dir: &Path, name: &str, edits: &[(&str, &str)]) -> Scenario {
    Scenario::load(Path::new(&scenario_copy(dir, name, edits))).unwrap()
}

/// The shipped maglev (its gain G1 = −k/(m·(x0 + z)²) depends on the gap, G2 = 1/m does not)
/// with one controller of `kind` started as printed, on a plant 10 % heavier than the model.
///
/// The step is at the start: (29) integrates (27) only where the reference is differentiable,
/// so a step inside the run moves the integral form's implied b̂ by −p0·k1·Δe at once and the
/// observer's not at all (the start rule (33) sets that jump at t = 0).
fn maglev(dir: &Path, kind: &str, model_loop: &str) -> Scenario {
    load(
        dir,
        "maglev",
        &[
            (
                "kind = \"ngpc-integral\"",
                &format!("kind = \"{kind}\"\nstart = \"paper\""),
            ),
            ("time_s = 0.5", "time_s = 0.0"),
            (
                "model_loop = \"continuous\"",
                &format!("model_loop = \"{model_loop}\""),
            ),
        ],
    )
}

fn trace(sc: &Scenario, plant: PlantKind) -> Trace {
    run(
        sc,
        plant,
        &sc.controllers[0],
        RunOptions::new(sc.duration_s),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", sc.name))
    .trace
}

/// The largest |a − b| of the output, over `scale`.
fn gap(a: &Trace, b: &Trace, scale: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    a.col(Signal::Position)
        .iter()
        .zip(b.col(Signal::Position))
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max)
}

#[test]
fn on_the_maglev_eq_41_is_the_integral_form_32_and_the_observer_form_whatever_g2_over_g1() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let step = 0.002;
    let mut cases = 0;
    for model_loop in ["continuous", "sampled"] {
        let pid = trace(&maglev(d, "pid-predictive", model_loop), PlantKind::Model);
        let integral = trace(&maglev(d, "ngpc-integral", model_loop), PlantKind::Model);
        // (41) and (32) are one expression: equal to rounding, sampled or continuous.
        let g = gap(&pid, &integral, step);
        assert!(
            g <= 1e-12,
            "{model_loop}: (41) against (32): {g:e} of the step"
        );
        eprintln!("maglev {model_loop}: pid-predictive against ngpc-integral {g:e} of the step");
        cases += 1;
        if model_loop == "continuous" {
            // The observer's b̂ obeys (27) for any G2(x): the same closed loop in continuous
            // time (its state integrated by RK4 beside the plant: equal to the integrator's
            // error, far below the effect of the disturbance itself).
            let observer = trace(&maglev(d, "ngpc-observer", model_loop), PlantKind::Model);
            let g = gap(&pid, &observer, step);
            assert!(
                g <= 1e-12,
                "(41) against the observer form: {g:e} of the step"
            );
            eprintln!("maglev continuous: pid-predictive against ngpc-observer {g:e} of the step");
            cases += 1;
        }
    }
    assert_eq!(cases, 3);
}

/// A PID predictive law whose integral is scheduled, `ζ = ∫ I(x(τ))·e(τ) dτ`, instead of the
/// paper's `I(x)·∫e`: what a gain-scheduled PID does, and what (41) is not. Written here from
/// the model's Lie derivatives, independently of the library's laws.
struct Scheduled {
    model: ngpc_core::formula::FormulaModel,
    k0: f64,
    k1: f64,
    p0: f64,
}

impl Controller for Scheduled {
    fn kind(&self) -> ControllerKind {
        ControllerKind::PidPredictive
    }
    fn has_state(&self) -> bool {
        true
    }
    fn law(&self, input: &ControlInput<'_>, zeta: f64) -> ControlOutput {
        let d = self.model.derivatives(input.state);
        let r = &input.reference.d;
        let (e, de) = (r[0] - d.lie[0], r[1] - d.lie[1]);
        let (k0, k1, p0) = (self.k0, self.k1, self.p0);
        let u = ((k0 + p0 * k1 * d.g2) * e + (k1 + p0 * d.g2) * de + r[2] - d.lie[2]) / d.g1 + zeta;
        ControlOutput {
            u,
            ..Default::default()
        }
    }
    fn state_rate(&self, input: &ControlInput<'_>, _zeta: f64, _u: f64) -> f64 {
        let d = self.model.derivatives(input.state);
        self.p0 * self.k0 * d.g2 / d.g1 * (input.reference.d[0] - d.lie[0])
    }
}

/// `Scheduled` (`true`) or the scenario's own first controller (`false`) for scenario `sc` (a
/// formula model of ρ = 2 with one estimate controller), run in the continuous loop on the
/// scenario's formulas (its true plant, no friction).
fn on_formulas(sc: &Scenario, scheduled: bool) -> Trace {
    let (ModelSpec::Formula(nominal), ModelSpec::Formula(truth)) = (&sc.nominal, &sc.true_model)
    else {
        panic!("a formula model");
    };
    let spec = &sc.controllers[0];
    let g = Gains::new(2, spec.order, spec.horizon_s).unwrap();
    let ctrl: Box<dyn Controller> = if scheduled {
        Box::new(Scheduled {
            model: (**nominal).clone(),
            k0: g.k[0],
            k1: g.k[1],
            p0: spec.law.p0().unwrap(),
        })
    } else {
        build_controller(spec, &sc.nominal).unwrap()
    };
    let mut plant = FormulaPlant::new(FormulaPlantConfig {
        model: truth.clone(),
        nominal: sc.nominal.clone(),
        step_s: sc.step_s,
        load: sc.load.clone(),
        effort_limit: sc.slider.effort_limit_n,
        initial_state: sc.initial_state().to_vec(),
    });
    let opts = LoopOptions::new(sc.period_steps, sc.duration_s).mode(LoopMode::Continuous);
    run_loop(&mut plant, ctrl, &sc.reference, opts).unwrap()
}

#[test]
fn a_scheduled_integral_differs_from_eq_41_only_where_g2_over_g1_moves() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The maglev: G2/G1 = −(x0 + z)²/k moves by 36 % over the 2 mm step.
    let sc = maglev(d, "pid-predictive", "continuous");
    let (paper, sched) = (on_formulas(&sc, false), on_formulas(&sc, true));
    let g = gap(&paper, &sched, 0.002);
    // Both stable: each ends at the reference (the 10 % heavier ball is a constant
    // disturbance both integrals remove) …
    for (what, tr) in [("(41)", &paper), ("scheduled", &sched)] {
        let z = *tr.col(Signal::Position).last().unwrap();
        assert!(
            (z + 0.002).abs() < 1e-6,
            "{what}: ends at z = {z:e} m, not the reference −0.002 m"
        );
    }
    // … by different ways: not the same closed loop.
    assert!(
        g > 1e-3,
        "the scheduled integral should differ on the maglev: {g:e}"
    );
    eprintln!("maglev: a scheduled ∫I(x)e against (41)'s I(x)∫e: {g:e} of the step at most");

    // A formula Duffing slider (G2/G1 = 1/kt, constant): the two are one law.
    let duffing = load(
        d,
        "formula-duffing",
        &[(
            "kind = \"ngpc-observer\"",
            "kind = \"pid-predictive\"\nstart = \"paper\"",
        )],
    );
    let (paper, sched) = (on_formulas(&duffing, false), on_formulas(&duffing, true));
    let g = gap(&paper, &sched, 0.01);
    assert!(g <= 1e-12, "constant G2/G1: scheduled against (41) {g:e}");
    eprintln!("formula Duffing (G2/G1 constant): scheduled against (41) {g:e} of the step");
}

#[test]
fn the_duffing_slider_written_as_formulas_runs_pid_predictive_as_kind_duffing_on_both_plants() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let formula = load(
        d,
        "formula-duffing",
        &[
            (
                "params = { m = 1.2, c = 6.0, k1 = 120.0, k3 = 600000.0 }",
                "",
            ),
            ("kind = \"ngpc-observer\"", "kind = \"pid-predictive\""),
        ],
    );
    let mut cases = 0;
    for (plant, loop_mode) in [
        (PlantKind::Model, "continuous"),
        (PlantKind::Model, "sampled"),
        (PlantKind::Engine, "sampled"),
    ] {
        let family = crate::common::duffing_family(d, "pid-predictive", loop_mode);
        let mut formula = formula.clone();
        formula.model_loop = family.model_loop;
        let (a, b) = (trace(&formula, plant), trace(&family, plant));
        assert_eq!(a.len(), b.len());
        let mut worst: f64 = 0.0;
        for s in [Signal::Position, Signal::Velocity, Signal::UApplied] {
            for (x, y) in a.col(s).iter().zip(b.col(s)) {
                worst = worst.max((x - y).abs() / y.abs().max(1e-3));
            }
        }
        assert!(
            worst <= 1e-9,
            "{plant} {loop_mode}: formula pid-predictive against duffing's {worst:e} relative"
        );
        eprintln!(
            "pid-predictive, formula against kind = duffing ({plant}, {loop_mode}): {worst:e}"
        );
        cases += 1;
    }
    assert_eq!(cases, 3);
}

#[test]
fn pid_predictive_runs_on_formula_models_through_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scenario_copy(
        d,
        "maglev",
        &[("kind = \"ngpc-integral\"", "kind = \"pid-predictive\"")],
    );
    let mut cases = 0;
    for args in [
        vec!["run", sc.as_str(), "--no-save"],
        vec!["analyze", sc.as_str(), "--linear-only"],
        vec!["tune", "--scenario", sc.as_str()],
        vec![
            "bench",
            "--scenario",
            sc.as_str(),
            "--steps",
            "1000",
            "--repeat",
            "1",
        ],
    ] {
        let (code, out, err) = ngpc_in(d, &args);
        assert_eq!(code, 0, "{args:?}: exit {code}\n{out}\n{err}");
        assert!(
            out.contains("pid-predictive") || err.contains("pid-predictive"),
            "{args:?} does not name the controller:\n{out}\n{err}"
        );
        assert!(
            !err.contains("written for the model kind"),
            "{args:?} refused it:\n{err}"
        );
        cases += 1;
    }
    assert_eq!(cases, 4);
}
