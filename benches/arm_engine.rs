//! Criterion benchmark: one step of the seven-joint Panda-like arm on the rapier multibody
//! engine plant (friction, damping and limits on, gravity held by the commanded torque), with
//! the default and with one Gauss–Seidel pass over the joint constraints.
//!
//! Run: `cargo bench --bench arm_engine`.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use ngpc_testbed::plant::urdf::{ArmOptions, load_arm};
use ngpc_testbed::plant::{ArmEngine, ArmEngineConfig, ArmPlant};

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

criterion_group!(benches, arm_engine);
criterion_main!(benches);
