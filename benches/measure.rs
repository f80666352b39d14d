//! Criterion benchmark of `ngpc analyze`'s stepped-sine measurement: 30 frequencies (1 to
//! 300 rad/s, log-spaced) × 3 amplitudes (0.3, 1, 3) on each plant, the default scenario's
//! pid-predictive at rest at its 10 mm reference (the runtime the measurement was built to).
//!
//! Run: `cargo bench --bench measure` (release profile, the same build as the tests). Each
//! sample is the whole measurement, seconds of wall time: ten samples per plant.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::study::analyze::measure::{self, MeasureOptions, OperatingPoint, Point};

/// The default scenario's reference, m.
const X0: f64 = 0.01;

fn points() -> Vec<Point> {
    let mut pts = Vec::new();
    for a in [0.3, 1.0, 3.0] {
        for i in 0..30 {
            let omega = 10f64.powf(i as f64 / 29.0 * 300f64.log10());
            pts.push(Point {
                omega_rad_s: omega,
                amplitude: a,
            });
        }
    }
    pts
}

fn measurement(c: &mut Criterion) {
    let sc = Scenario::builtin_default().unwrap();
    let spec = sc.controllers[0].clone();
    let op = OperatingPoint {
        state: vec![X0, 0.0],
        u: 1.5,
        output: X0,
    };
    let pts = points();
    let mut g = c.benchmark_group("measure_30_frequencies_by_3_amplitudes");
    g.sample_size(10).measurement_time(Duration::from_secs(30));
    for plant in [PlantKind::Model, PlantKind::Engine] {
        g.bench_function(plant.name(), |b| {
            b.iter(|| {
                let m = measure::measure(&sc, &spec, plant, &op, &pts, &MeasureOptions::default())
                    .unwrap();
                black_box(m.len())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, measurement);
criterion_main!(benches);
