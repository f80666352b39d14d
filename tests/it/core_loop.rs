//! A control loop written against `ngpc-core` alone (the `bare_loop` example's loop, fixed-size
//! arrays, gains given as numbers) commands the same u as the testbed's closed loop, bit for bit,
//! on both plants: what the testbed shows is what the deployed controller does.

use crate::common::*;

use std::path::Path;

use ngpc_core::control::{DisturbanceMode, DuffingPidPredictive, LawGains, Ngpc, Start};
use ngpc_core::model::{DuffingModel, DuffingParams};
use ngpc_testbed::control::Controller;
use ngpc_testbed::plant::urdf::load_slider;
use ngpc_testbed::plant::{EngineConfig, EnginePlant, Plant};
use ngpc_testbed::reference::Reference;
use ngpc_testbed::sim::signals::Signal;
use ngpc_testbed::sim::{LoopOptions, run_loop};

#[path = "../../crates/ngpc-core/examples/bare_loop/control_loop.rs"]
mod bare_loop;

/// A testbed plant as the bare loop's hardware: u held over `steps` physics steps.
struct OnPlant<'a, P: Plant> {
    plant: &'a mut P,
    steps: u32,
}

impl<P: Plant> bare_loop::Hardware<2> for OnPlant<'_, P> {
    fn measure(&mut self) -> [f64; 2] {
        let m = self.plant.measure();
        [m.state()[0], m.state()[1]]
    }
    fn apply_and_hold(&mut self, u: f64) -> f64 {
        let applied = self.plant.command(u);
        for _ in 0..self.steps {
            self.plant.step();
        }
        applied
    }
}

fn engine() -> EnginePlant {
    let s = load_slider(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("models/slider.urdf"),
        None,
    )
    .unwrap();
    let mut cfg = EngineConfig::from_spec(s, 1e-3);
    cfg.coulomb_n = 0.2;
    EnginePlant::new(cfg)
}

/// The paper's gains as a deployed controller is handed them.
fn paper_gains() -> LawGains {
    LawGains::new(2, &[280.0 / 3.0, 16.0])
}

fn nominal_core() -> DuffingModel {
    DuffingModel::new(DuffingParams::PAPER).unwrap()
}

/// u of every tick from the bare loop and from the testbed's loop, on fresh plants.
fn both_loops<P: Plant, C: ngpc_core::control::Controller>(
    mut fresh: impl FnMut() -> P,
    bare: C,
    testbed: Box<dyn Controller>,
    steps: u32,
) -> (Vec<f64>, Vec<f64>) {
    let reference = Reference::step(0.01);
    let duration_s = 3.0;
    let mut plant = fresh();
    let period_s = plant.step_s() * steps as f64;
    let ticks = (duration_s / period_s).round() as usize;
    let mut hw = OnPlant {
        plant: &mut plant,
        steps,
    };
    let mut bare_u = Vec::with_capacity(ticks);
    bare_loop::run(
        bare,
        &mut hw,
        &reference,
        (0.0, period_s, ticks),
        |_, _, out, _| bare_u.push(out.u),
    );
    let mut plant = fresh();
    let trace = run_loop(
        &mut plant,
        testbed,
        &reference,
        LoopOptions::new(steps, duration_s),
    )
    .unwrap();
    (bare_u, trace.col(Signal::UCommanded).to_vec())
}

fn assert_bitwise(bare: &[f64], testbed: &[f64]) {
    assert_eq!(bare.len(), testbed.len(), "tick counts");
    assert!(bare.len() > 100);
    for (k, (a, b)) in bare.iter().zip(testbed).enumerate() {
        assert_eq!(
            a.to_bits(),
            b.to_bits(),
            "tick {k}: bare {a} vs testbed {b}"
        );
    }
    // The loop did something: the effort moved.
    assert!(bare.iter().any(|u| *u != bare[0]));
}

#[test]
fn the_bare_observer_loop_commands_the_testbeds_u_on_the_engine() {
    let observer = DisturbanceMode::Observer {
        p0: P0,
        start: Start::Bumpless,
    };
    let bare = Ngpc::new(nominal_core(), paper_gains(), observer).unwrap();
    let (a, b) = both_loops(engine, bare, observer_ctrl(), 1);
    assert_bitwise(&a, &b);
}

#[test]
fn the_bare_pid_predictive_loop_commands_the_testbeds_u_on_the_model_plant() {
    let bare =
        DuffingPidPredictive::new(&nominal_core(), paper_gains(), P0, Start::Bumpless).unwrap();
    let fresh = || model_plant(DuffingParams::PAPER_PLUS_20, 1e-4);
    let (a, b) = both_loops(fresh, bare, pid_predictive(Start::Bumpless), 10);
    assert_bitwise(&a, &b);
}

fn observer_ctrl() -> Box<dyn Controller> {
    observer(Start::Bumpless)
}
