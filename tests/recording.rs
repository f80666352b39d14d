//! A recording decoded with the rerun crate's own decoder: every documented entity path is
//! there with one sample per control tick on the `sim_time` timeline, and no wall clock.

use std::collections::BTreeMap;
use std::path::Path;

use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::runs::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::telemetry;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

/// The README's entity table, per run: `/<plant>/<controller>/<suffix>`.
const PER_RUN: &[&str] = &[
    "position",
    "velocity",
    "reference",
    "error",
    "control/commanded",
    "control/applied",
    "control/p",
    "control/i",
    "control/d",
    "control/n",
    "control/ff",
    "coefficients/P",
    "coefficients/I",
    "coefficients/D",
    "coefficients/N",
    "actuator_force",
    "disturbance/true_lumped",
    "disturbance/contact_friction",
    "controller_state",
    "measured/position",
    "measured/velocity",
];

fn decode(path: &Path) -> (BTreeMap<String, usize>, Vec<String>) {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut rows: BTreeMap<String, usize> = BTreeMap::new();
    let mut timelines = Vec::new();
    for msg in DecoderApp::decode_lazy(file) {
        let msg = msg.unwrap();
        let LogMsg::ArrowMsg(store, arrow) = &msg else {
            continue;
        };
        if store.kind() != rerun::StoreKind::Recording {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(arrow).unwrap();
        if chunk.is_static() {
            continue;
        }
        for t in chunk.timelines().keys() {
            let name = t.to_string();
            if !timelines.contains(&name) {
                timelines.push(name);
            }
        }
        *rows.entry(chunk.entity_path().to_string()).or_default() += chunk.num_rows();
    }
    (rows, timelines)
}

#[test]
fn every_documented_entity_path_has_one_sample_per_control_tick() {
    let sc = Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("models/scenarios/coulomb-friction.toml"),
    )
    .unwrap();
    let duration = 0.25;
    let mut runs = Vec::new();
    for plant in [PlantKind::Engine, PlantKind::Model] {
        for c in &sc.controllers {
            runs.push(run(&sc, plant, c, RunOptions::new(duration)).unwrap());
        }
    }
    let ticks = 250;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.rrd");
    telemetry::save(&sc, &runs, &path).unwrap();
    let (rows, timelines) = decode(&path);
    assert_eq!(
        timelines,
        vec!["sim_time".to_string()],
        "only the simulation timeline, no wall clock"
    );
    for plant in ["engine", "model"] {
        for ctrl in ["ngpc", "pid-predictive"] {
            let mut expected: Vec<String> = PER_RUN
                .iter()
                .map(|s| format!("/{plant}/{ctrl}/{s}"))
                .collect();
            if ctrl == "pid-predictive" {
                expected.push(format!("/{plant}/{ctrl}/disturbance/estimate"));
            }
            if plant == "engine" {
                expected.push(format!("/{plant}/{ctrl}/contact/normal_force"));
            }
            for e in &expected {
                assert_eq!(rows.get(e), Some(&ticks), "{e}: {:?}", rows.get(e));
            }
            // ngpc has no estimate, the model plant no contact normal: not logged as zeros.
            if ctrl == "ngpc" {
                assert!(!rows.contains_key(&format!("/{plant}/{ctrl}/disturbance/estimate")));
            }
            if plant == "model" {
                assert!(!rows.contains_key(&format!("/{plant}/{ctrl}/contact/normal_force")));
            }
            // The 3D scene: the carriage and the spring, at 100 frames per simulated second.
            assert_eq!(
                rows.get(&format!("/world/{plant}/{ctrl}/carriage")),
                Some(&25)
            );
            assert_eq!(
                rows.get(&format!("/world/{plant}/{ctrl}/spring")),
                Some(&25)
            );
        }
    }
}

#[test]
fn the_recording_id_is_derived_from_the_scenario() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/scenarios/model-error.toml");
    let a = Scenario::load(&p).unwrap();
    let b = Scenario::load(&p).unwrap();
    assert_eq!(telemetry::recording_id(&a), telemetry::recording_id(&b));
    assert!(telemetry::recording_id(&a).starts_with("model-error-"));
    let mut c = Scenario::load(&p).unwrap();
    c.seed += 1;
    assert_ne!(telemetry::recording_id(&a), telemetry::recording_id(&c));
}

#[test]
fn each_model_family_records_the_signals_it_has_and_no_others() {
    let dir = tempfile::tempdir().unwrap();
    let ticks = 200;
    for (file, lag, spring) in [
        ("duffing-lag", true, true),
        ("damper", false, false),
        ("default", false, true),
    ] {
        let sc = Scenario::load(
            &Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("models/scenarios")
                .join(format!("{file}.toml")),
        )
        .unwrap();
        let mut runs = Vec::new();
        for plant in [PlantKind::Engine, PlantKind::Model] {
            for c in &sc.controllers {
                runs.push(run(&sc, plant, c, RunOptions::new(0.2)).unwrap());
            }
        }
        let path = dir.path().join(format!("{file}.rrd"));
        telemetry::save(&sc, &runs, &path).unwrap();
        let (rows, _) = decode(&path);
        for r in &runs {
            let base = format!("/{}/{}", r.plant.name(), r.label);
            for suffix in ["actuator/lag_force", "measured/lag_force"] {
                let got = rows.get(&format!("{base}/{suffix}"));
                if lag {
                    assert_eq!(got, Some(&ticks), "{file} {base}/{suffix}");
                } else {
                    assert_eq!(got, None, "{file}: {base}/{suffix} is absent, not zero");
                }
            }
            assert_eq!(rows.get(&format!("{base}/reference")), Some(&ticks));
            let spring_rows = rows.get(&format!("/world{base}/spring"));
            assert_eq!(
                spring_rows.is_some(),
                spring,
                "{file}: spring drawn only with one"
            );
        }
    }
}
