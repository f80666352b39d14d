//! Many sliders in one rapier world: each of 16 different variants (plant parameters, friction,
//! controller, reference, noise seed, start) gives, bit for bit, the signals of the same run
//! alone.

use std::path::Path;

use ngpc_testbed::control::{ControllerKind, ControllerSpec};
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{RunOptions, run, run_engine_batch};
use ngpc_testbed::scenario::Scenario;

use crate::common::{assert_bit_identical, root, scenario_text};

fn variant(i: usize) -> (Scenario, ControllerSpec) {
    let urdf = root().join("models/slider.urdf");
    let kinds = [
        ControllerKind::Ngpc,
        ControllerKind::NgpcObserver,
        ControllerKind::NgpcIntegral,
        ControllerKind::PidPredictive,
        ControllerKind::Pid,
    ];
    let kind = kinds[i % kinds.len()];
    let noise = if i.is_multiple_of(3) {
        "\n[noise]\nposition_std_m = 1e-6\nvelocity_std_m_s = 1e-5\n"
    } else {
        ""
    };
    let text = format!(
        "seed = {i}\n[plant]\nurdf = \"{}\"\ncoulomb_n = {}\nscale = {}\ninitial_position_m = {}\n\n[[controller]]\nkind = \"{kind}\"\norder = {}\n\n[reference]\nkind = \"step\"\namplitude_m = {}\n\n[timing]\nstep_s = 0.001\ncontrol_period_s = 0.002\nduration_s = 1.0\n{noise}",
        urdf.display().to_string().replace('\\', "/"),
        0.05 * (i % 5) as f64,
        0.9 + 0.02 * i as f64,
        0.001 * (i % 4) as f64,
        1 + i % 4,
        0.005 + 0.001 * i as f64,
    );
    let sc = Scenario::parse(&text, Path::new(&format!("variant-{i}.toml"))).unwrap();
    let spec = sc.controllers[0].clone();
    (sc, spec)
}

#[test]
fn sixteen_variants_in_one_world_are_each_bit_identical_to_the_run_alone() {
    let variants: Vec<(Scenario, ControllerSpec)> = (0..16).map(variant).collect();
    let batch = run_engine_batch(
        variants
            .iter()
            .map(|(sc, spec)| (sc, spec, RunOptions::new(sc.duration_s)))
            .collect(),
    )
    .unwrap();
    assert_eq!(batch.len(), 16);
    for (i, ((sc, spec), b)) in variants.iter().zip(batch).enumerate() {
        let b = b.unwrap();
        let alone = run(sc, PlantKind::Engine, spec, RunOptions::new(sc.duration_s)).unwrap();
        // One second at a 2 ms control period.
        assert_eq!(alone.trace.len(), 500, "variant {i}");
        let what = format!("variant {i} ({})", spec.kind());
        assert_bit_identical(&b.trace, &alone.trace, &what);
        assert_eq!(b.metrics, alone.metrics, "variant {i}");
    }
}

#[test]
fn a_batch_refuses_variants_with_another_physics_step() {
    let (a, sa) = variant(0);
    let text = scenario_text(
        "default",
        &[(
            "step_s = 0.001\ncontrol_period_s = 0.001",
            "step_s = 0.0005\ncontrol_period_s = 0.001",
        )],
    );
    let b = Scenario::parse(&text, Path::new("b.toml")).unwrap();
    let sb = b.controllers[0].clone();
    let e = run_engine_batch(vec![
        (&a, &sa, RunOptions::new(1.0)),
        (&b, &sb, RunOptions::new(1.0)),
    ])
    .err()
    .unwrap();
    assert!(e.to_string().contains("another physics step"), "{e}");
}
