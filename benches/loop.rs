//! Criterion benchmarks: each controller's update, one engine and one model-plant closed-loop
//! step, and a 10 s scenario end to end with and without recording.
//!
//! Run: `cargo bench` (release profile, the same build as the tests).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use ngpc_testbed::control::{
    ControlInput, ControllerKind, ControllerSpec, RefSample, build_controller,
};
use ngpc_testbed::model::ModelSpec;
use ngpc_testbed::output::recording;
use ngpc_testbed::plant::ModelPlant;
use ngpc_testbed::plant::{Plant, PlantKind};
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;

fn scenario() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("models/scenarios/default.toml"))
        .unwrap()
}

fn controllers(c: &mut Criterion) {
    let sc = scenario();
    let reference = RefSample::constant(0.01);
    let mut g = c.benchmark_group("controller_update");
    for kind in ControllerKind::ALL {
        if kind == ControllerKind::PiPredictive {
            continue;
        }
        let spec = ControllerSpec::with_defaults(kind);
        let ctrl = build_controller(&spec, &sc.nominal).unwrap();
        let mut xi = 0.0;
        let mut k = 0u32;
        g.bench_function(kind.name(), |b| {
            b.iter(|| {
                k = k.wrapping_add(1);
                let state = [0.01 * ((k % 97) as f64 / 97.0), 0.05];
                let input = ControlInput {
                    time_s: 0.0,
                    period_s: 1e-3,
                    state: &state,
                    reference: &reference,
                };
                let out = ctrl.law(black_box(&input), xi);
                xi = ctrl.advance(&input, xi, out.u);
                black_box(out.u)
            })
        });
    }
    g.finish();
}

fn plant_steps(c: &mut Criterion) {
    let sc = scenario();
    let mut g = c.benchmark_group("plant_step");
    let mut e = sc.engine_plant();
    e.command(0.1);
    g.bench_function("engine", |b| b.iter(|| e.step()));
    let ModelSpec::Duffing(model) = sc.true_model.clone() else {
        panic!("the default scenario is a Duffing slider")
    };
    let mut m = ModelPlant::new(sc.model_plant_config(model));
    m.command(0.1);
    g.bench_function("model", |b| b.iter(|| m.step()));
    g.finish();
}

fn metrics_only(duration_s: f64) -> RunOptions<'static> {
    RunOptions {
        keep_trace: false,
        ..RunOptions::new(duration_s)
    }
}

fn scenario_end_to_end(c: &mut Criterion) {
    let sc = scenario();
    let spec = sc.controllers[0].clone();
    let mut g = c.benchmark_group("default_scenario_10s");
    g.sample_size(10);
    g.bench_function("engine_no_recording", |b| {
        b.iter(|| run(&sc, PlantKind::Engine, &spec, metrics_only(10.0)).unwrap())
    });
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.rrd");
    g.bench_function("engine_recorded", |b| {
        b.iter(|| {
            let streamer =
                recording::Streamer::start(&sc, &recording::Sink::File(path.clone())).unwrap();
            let mut rows = streamer.run_sink(&spec.label, 0);
            let opts = RunOptions {
                sink: Some(&mut rows),
                ..RunOptions::new(10.0)
            };
            let r = run(&sc, PlantKind::Engine, &spec, opts).unwrap();
            drop(rows);
            streamer.finish(&[r.desc(0)]).unwrap();
        })
    });
    g.bench_function("model_no_recording", |b| {
        b.iter(|| run(&sc, PlantKind::Model, &spec, metrics_only(10.0)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, controllers, plant_steps, scenario_end_to_end);
criterion_main!(benches);
