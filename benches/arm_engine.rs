//! Criterion benchmarks of the seven-joint Panda-like arm: one step of the rapier multibody
//! engine plant (friction, damping and limits on, gravity held by the commanded torque), with
//! the default and with one Gauss–Seidel pass over the joint constraints; one controller
//! update of each joint-space law (`arm_update`); and the closed loop, engine step plus
//! controller tick at 1 ms (`arm_closed_loop`), which `benches/mujoco_step.py` puts beside
//! MuJoCo's bare `mj_step` on the same URDF.
//!
//! Run: `cargo bench --bench arm_engine`.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use ngpc_core::arm::{ArmController, ArmForm, ArmRef};
use ngpc_testbed::plant::urdf::{ArmOptions, load_arm};
use ngpc_testbed::plant::{ArmEngine, ArmEngineConfig, ArmPlant};
use ngpc_testbed::scenario::arm::ArmScenario;

fn arm_engine(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/panda-like.urdf");
    let opts = ArmOptions {
        locked: vec![
            ("panda_finger_joint1".into(), 0.02),
            ("panda_finger_joint2".into(), 0.02),
        ],
        ..Default::default()
    };
    let (spec, _) = load_arm(&path, &opts).unwrap();
    let q0 = [0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.4, 0.0];
    let g = spec.chain.bias(&q0, &[0.0; 8]);
    let mut group = c.benchmark_group("arm_engine_step");
    for (name, pgs) in [("panda_default", None), ("panda_one_pass", Some(1))] {
        let mut cfg = ArmEngineConfig {
            q0,
            ..Default::default()
        };
        if let Some(p) = pgs {
            cfg.pgs_iterations = p;
        }
        let mut e = ArmEngine::new(&spec, cfg).unwrap();
        group.bench_function(name, |b| {
            b.iter(|| {
                e.command(black_box(&g[..7]));
                e.step();
                black_box(e.measure())
            })
        });
    }
    group.finish();
}

/// One update of each law on the seven-joint arm: the observer's measurement, the law and
/// the state's advance, as the sampled loop calls them at a tick.
fn arm_update(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sc = ArmScenario::load(&root.join("models/arms/panda-friction.toml")).unwrap();
    let mut group = c.benchmark_group("arm_update");
    let q: [f64; 8] = core::array::from_fn(|i| sc.start[i] + 0.01 * i as f64);
    let qd: [f64; 8] = core::array::from_fn(|i| 0.05 * i as f64);
    let r = ArmRef {
        q: sc.start,
        ..Default::default()
    };
    for form in ArmForm::ALL {
        let spec = sc
            .controllers
            .iter()
            .find(|c| c.form == form)
            .unwrap_or(&sc.controllers[0]);
        let mut design = spec.design;
        if form == ArmForm::Pid {
            design = sc
                .controllers
                .iter()
                .find(|c| c.form == ArmForm::Pid)
                .unwrap()
                .design;
        }
        let mut ctrl = ArmController::new(sc.nominal, form, design).unwrap();
        ctrl.start(&q, &qd, &r);
        group.bench_function(form.name(), |b| {
            b.iter(|| {
                let out = ctrl.update(black_box(&q), black_box(&qd), &r).unwrap();
                ctrl.advance(&q, &qd, &r, &out.tau, 1e-3).unwrap();
                black_box(out.tau)
            })
        });
    }
    group.finish();
}

/// The closed loop at 1 ms: the engine's step and a controller tick (ngpc-observer), the
/// seven-joint arm with friction, damping and limits on.
fn arm_closed_loop(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sc = ArmScenario::load(&root.join("models/arms/panda-friction.toml")).unwrap();
    let spec = sc
        .controllers
        .iter()
        .find(|c| c.form == ArmForm::NgpcObserver)
        .unwrap();
    let mut ctrl = ArmController::new(sc.nominal, spec.form, spec.design).unwrap();
    let cfg = ArmEngineConfig {
        q0: sc.start,
        ..Default::default()
    };
    let mut e = ArmEngine::new(&sc.spec, cfg).unwrap();
    let r = ArmRef {
        q: sc.start,
        ..Default::default()
    };
    let s0 = e.measure();
    ctrl.start(&s0.q, &s0.qd, &r);
    c.bench_function("arm_closed_loop/panda_ngpc_observer_engine", |b| {
        b.iter(|| {
            let s = e.measure();
            let out = ctrl.update(&s.q, &s.qd, &r).unwrap();
            let tau = e.command(&out.tau[..7]);
            ctrl.advance(&s.q, &s.qd, &r, &tau, 1e-3).unwrap();
            e.step();
        })
    });
}

criterion_group!(benches, arm_engine, arm_update, arm_closed_loop);
criterion_main!(benches);
