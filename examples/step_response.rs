//! A 10 mm step on the engine plant with the nonlinear PID predictive controller, checked
//! against what the paper's analysis predicts: with contact friction the integral action
//! removes the offset, and the disturbance estimate converges to the true lumped disturbance.
//!
//! Run: `cargo run --release --example step_response`

use std::path::Path;

use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::sim::signals::Signal;

fn main() -> anyhow::Result<()> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/scenarios/default.toml");
    let sc = Scenario::load(&path)?;
    let spec = &sc.controllers[0];
    let run = run(&sc, PlantKind::Engine, spec, RunOptions::new(sc.duration_s))?;
    let m = run.trace.recompute_metrics(&sc.reference);
    println!(
        "{} on the engine: final x = {:.6e} m, steady-state |e| = {:.3e} m, overshoot {:.2} %, settling {:?} s",
        spec.label,
        m.final_output,
        m.steady_state_error,
        m.overshoot_pct.unwrap_or(0.0),
        m.settling_time_s
    );

    // Without integral action, friction would hold the carriage up to b0/(m·k0) = 2.1 mm short.
    let ngpc_band = sc.coulomb_n / (sc.nominal.get("mass_kg").unwrap() * 280.0 / 3.0);
    anyhow::ensure!(
        m.steady_state_error < 0.05 * ngpc_band,
        "offset {} not removed",
        m.steady_state_error
    );
    anyhow::ensure!(m.settling_time_s.is_some(), "did not settle");

    // The estimate tracks the disturbance the engine really produced (friction + model error).
    let est = run.trace.col(Signal::DisturbanceEstimate);
    let truth = run.trace.col(Signal::TrueLumpedDisturbance);
    let n = est.len();
    let tail = n - n / 10;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (e, t) = (mean(&est[tail..]), mean(&truth[tail..]));
    println!("last second: mean estimate {e:.4} N, mean true lumped disturbance {t:.4} N");
    anyhow::ensure!((e - t).abs() < 0.02, "estimate {e} vs truth {t}");
    println!("ok");
    Ok(())
}
