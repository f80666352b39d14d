//! The same controllers on the engine plant and on the model plant (RK4 over the nominal-form
//! Duffing equation with ideal Coulomb friction), side by side: how far the engine's contact
//! friction and integration take the loop from the model-based prediction.
//!
//! Run: `cargo run --release --example engine_vs_model [SCENARIO]`

use std::path::PathBuf;

use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::sim::signals::Signal;

fn main() -> anyhow::Result<()> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/scenarios/coulomb-friction.toml")
        });
    let sc = Scenario::load(&path)?;
    println!("{}: engine against model, {} s", sc.name, sc.duration_s);
    println!(
        "{:<16} {:>14} {:>14} {:>18} {:>14}",
        "controller", "engine x [m]", "model x [m]", "max |dx| [m]", "at t [s]"
    );
    for spec in &sc.controllers {
        let e = run(&sc, PlantKind::Engine, spec, RunOptions::new(sc.duration_s))?;
        let m = run(&sc, PlantKind::Model, spec, RunOptions::new(sc.duration_s))?;
        let (mut worst, mut at) = (0.0f64, 0.0);
        for ((a, b), t) in e
            .trace
            .col(Signal::Position)
            .iter()
            .zip(m.trace.col(Signal::Position))
            .zip(m.trace.col(Signal::Time))
        {
            if (a - b).abs() > worst {
                worst = (a - b).abs();
                at = *t;
            }
        }
        println!(
            "{:<16} {:>14.6e} {:>14.6e} {:>18.3e} {:>14.3}",
            spec.label, e.metrics.final_output, m.metrics.final_output, worst, at
        );
        // The two plants realise one set of equations: they must agree to a fraction of the step.
        anyhow::ensure!(
            worst < 0.1 * sc.reference.final_value().abs(),
            "{}: engine and model differ by {worst} m",
            spec.label
        );
    }
    Ok(())
}
