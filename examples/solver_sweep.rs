//! The engine's solver settings against the accuracy bars: closed-loop steps per second (the
//! default scenario, pid-predictive, contact friction on), stuck creep, friction and normal
//! force accuracy, and the spring-only deviation from the model plant, for 1, 2, 4 and 8
//! solver iterations and a few stabilisation counts.
//!
//! Run: `cargo run --release --example solver_sweep`

use std::path::Path;
use std::time::Instant;

use ngpc_testbed::plant::engine::{GRAVITY_M_S2, SolverSettings};
use ngpc_testbed::plant::urdf::load_slider;
use ngpc_testbed::plant::{EngineConfig, EnginePlant, ModelPlant, ModelPlantConfig, Plant};
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A free carriage on the shipped slider; `Err` where the settings do not let it rest on the
/// rail (the plant refuses to start: its contact does not carry the weight after settling).
fn free(b0: f64, iters: usize, s: SolverSettings) -> Result<EnginePlant, String> {
    let mut spec = load_slider(&root().join("models/slider.urdf"), None).unwrap();
    spec.damping_ns_m = 0.0;
    let mut cfg = EngineConfig::from_spec(spec, 1e-3).with_duffing(|p| {
        p.f1_n_m = 0.0;
        p.f3_n_m3 = 0.0;
    });
    cfg.coulomb_n = b0;
    cfg.solver_iterations = iters;
    cfg.solver = s;
    // The table is of the joint-locked construction, whose stabilisation passes it sweeps.
    cfg.construction = ngpc_testbed::plant::Construction::JointLocked;
    EnginePlant::try_new(cfg)
}

fn row(iters: usize, s: SolverSettings) -> anyhow::Result<()> {
    let settings = format!(
        "| {iters} | {} | {} | {} |",
        s.pgs_iterations,
        s.stabilization_iterations,
        if s.contact_recycling { "on" } else { "off" }
    );
    if let Err(why) = free(0.2, iters, s) {
        println!("{settings} refused: {why} |");
        return Ok(());
    }
    // Stuck: the largest |v| after the 10 ms onset, and the friction's error against the push.
    let (mut creep, mut stuck_err) = (0.0f64, 0.0f64);
    for f in [0.05, 0.1, 0.19] {
        let mut p = free(0.2, iters, s).map_err(anyhow::Error::msg)?;
        p.command(f);
        for k in 0..2000 {
            p.step();
            if k >= 10 {
                creep = creep.max(p.measure().velocity_m_s().abs());
                stuck_err = stuck_err.max((p.truth().friction_force_n + f).abs() / f);
            }
        }
    }
    // Sliding: friction against b0, normal force against m·g.
    let (mut slide_err, mut normal_err) = (0.0f64, 0.0f64);
    for f in [0.3, 1.0] {
        let mut p = free(0.2, iters, s).map_err(anyhow::Error::msg)?;
        p.command(f);
        for k in 0..1000 {
            p.step();
            if k >= 100 {
                slide_err = slide_err.max((p.truth().friction_force_n + 0.2).abs() / 0.2);
                normal_err =
                    normal_err.max((p.truth().normal_force_n - GRAVITY_M_S2).abs() / GRAVITY_M_S2);
            }
        }
    }
    // Spring only: engine against the RK4 model plant over 2 s from 10 mm.
    let mut spec = load_slider(&root().join("models/slider.urdf"), None)?;
    spec.damping_ns_m = 0.0;
    let mut cfg = EngineConfig::from_spec(spec, 1e-3);
    cfg.coulomb_n = 0.0;
    cfg.initial_position_m = 0.01;
    cfg.solver_iterations = iters;
    cfg.solver = s;
    // The table is of the joint-locked construction, whose stabilisation passes it sweeps.
    cfg.construction = ngpc_testbed::plant::Construction::JointLocked;
    let mut mc = ModelPlantConfig::new(cfg.duffing_params().unwrap(), 1e-5);
    mc.initial_state[0] = 0.01;
    let (mut e, mut m) = (EnginePlant::new(cfg), ModelPlant::new(mc));
    e.command(0.0);
    m.command(0.0);
    let mut spring = 0.0f64;
    for _ in 0..2000 {
        e.step();
        for _ in 0..100 {
            m.step();
        }
        spring = spring.max((e.measure().position_m() - m.measure().position_m()).abs());
    }
    // Closed-loop speed on the default scenario (median of 3 runs of 20 s, no trace kept).
    let mut sc = Scenario::load(&root().join("models/scenarios/default.toml"))?;
    sc.solver_iterations = iters;
    // Several iterations add energy to the spring (the step check refuses them): measured here.
    sc.step_check = false;
    let mut rates = Vec::new();
    for _ in 0..3 {
        let mut sc2 = sc.clone();
        sc2.duration_s = 20.0;
        let t = Instant::now();
        let r = run_one_with_settings(&sc2, s)?;
        rates.push(r as f64 / t.elapsed().as_secs_f64());
    }
    rates.sort_by(f64::total_cmp);
    println!(
        "{settings} {:>9.0} | {creep:.1e} | {:.2} | {:.3} | {:.3} | {:.3} |",
        rates[1],
        stuck_err * 100.0,
        slide_err * 100.0,
        normal_err * 100.0,
        spring / 0.01 * 100.0
    );
    Ok(())
}

/// The default scenario's closed loop with these solver settings; returns the steps taken.
fn run_one_with_settings(sc: &Scenario, s: SolverSettings) -> anyhow::Result<u64> {
    let mut sc = sc.clone();
    sc.solver = s;
    sc.construction = ngpc_testbed::plant::Construction::JointLocked;
    let opts = RunOptions {
        keep_trace: false,
        ..RunOptions::new(sc.duration_s)
    };
    let r = run(
        &sc,
        ngpc_testbed::plant::PlantKind::Engine,
        &sc.controllers[0],
        opts,
    )?;
    Ok(r.trace.steps)
}

fn main() -> anyhow::Result<()> {
    println!(
        "| solver iterations | PGS | stabilisation | recycling | closed-loop steps/s | stuck max abs(v) [m/s] | stuck friction err % | sliding friction err % | normal err % | spring dev % of 10 mm |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let d = SolverSettings::default();
    for iters in [1, 2, 4, 8] {
        row(iters, d)?;
    }
    for stab in [0, 1, 2] {
        row(
            1,
            SolverSettings {
                stabilization_iterations: stab,
                ..d
            },
        )?;
    }
    row(
        1,
        SolverSettings {
            contact_recycling: true,
            ..d
        },
    )?;
    Ok(())
}
