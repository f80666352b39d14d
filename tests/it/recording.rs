//! A recording decoded with the rerun crate's own decoder: every documented entity path is
//! there with one sample per control tick on the `sim_time` timeline, and no wall clock.

use std::collections::BTreeMap;
use std::path::Path;

use ngpc_testbed::output::recording;
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;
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

/// The chunks of a recording's store of `kind`, decoded with the rerun crate's own decoder.
fn chunks(path: &Path, kind: rerun::StoreKind) -> Vec<Chunk> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    DecoderApp::decode_lazy(file)
        .filter_map(|msg| match msg.unwrap() {
            LogMsg::ArrowMsg(store, arrow) if store.kind() == kind => {
                Some(Chunk::from_arrow_msg(&arrow).unwrap())
            }
            _ => None,
        })
        .collect()
}

/// Rows per entity path of the time series (static chunks left out), and the timelines.
fn decode(path: &Path) -> (BTreeMap<String, usize>, Vec<String>) {
    let mut rows: BTreeMap<String, usize> = BTreeMap::new();
    let mut timelines = Vec::new();
    for chunk in chunks(path, rerun::StoreKind::Recording) {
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
fn every_documented_entity_path_has_at_most_one_sample_per_control_tick() {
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
    recording::save(&sc, &runs, &path).unwrap();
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
                let n = rows.get(e).copied().unwrap_or(0);
                // At most one sample per tick: a run of equal values keeps its ends only.
                assert!((2..=ticks).contains(&n), "{e}: {n} samples");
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
    assert_eq!(recording::recording_id(&a), recording::recording_id(&b));
    assert!(recording::recording_id(&a).starts_with("model-error-"));
    let mut c = Scenario::load(&p).unwrap();
    c.seed += 1;
    assert_ne!(recording::recording_id(&a), recording::recording_id(&c));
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
        recording::save(&sc, &runs, &path).unwrap();
        let (rows, _) = decode(&path);
        for r in &runs {
            let base = format!("/{}/{}", r.plant.name(), r.label);
            for suffix in ["actuator/lag_force", "measured/lag_force"] {
                let got = rows.get(&format!("{base}/{suffix}"));
                if lag {
                    // The lag's force changes at every tick.
                    assert_eq!(got, Some(&ticks), "{file} {base}/{suffix}");
                } else {
                    assert_eq!(got, None, "{file}: {base}/{suffix} is absent, not zero");
                }
            }
            // A step reference is constant after t = 0: its two ends are kept; the damper's
            // sine changes at every tick.
            let want = if file == "damper" { ticks } else { 2 };
            assert_eq!(
                rows.get(&format!("{base}/reference")),
                Some(&want),
                "{file}"
            );
            let spring_rows = rows.get(&format!("/world{base}/spring"));
            assert_eq!(
                spring_rows.is_some(),
                spring,
                "{file}: spring drawn only with one"
            );
        }
    }
}

/// The blueprint store's entities, each with its components' names and values as text.
fn blueprint_of(path: &Path) -> BTreeMap<String, Vec<(String, String)>> {
    let mut out: BTreeMap<String, Vec<(String, String)>> = BTreeMap::new();
    for chunk in chunks(path, rerun::StoreKind::Blueprint) {
        let entry = out.entry(chunk.entity_path().to_string()).or_default();
        for (component, list) in chunk.components().iter() {
            entry.push((component.to_string(), format!("{:?}", list.list_array)));
        }
    }
    out
}

/// The numbers of a one-row component's Debug text (the innermost list's values).
fn values(debug: &str) -> Vec<f64> {
    debug[debug.rfind('[').unwrap() + 1..]
        .split([',', ']', ' ', '\n'])
        .filter_map(|x| x.parse().ok())
        .collect()
}

fn strings(debug: &str) -> Vec<String> {
    debug
        .split('"')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .collect()
}

#[test]
fn the_blueprint_puts_each_legend_off_its_data_and_the_disturbance_on_its_steady_state() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("fig5.rrd");
    let csv = dir.path().join("fig5.csv");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ngpc"))
        .args([
            "compare",
            "models/scenarios/coulomb-friction.toml",
            "--save",
        ])
        .arg(&rrd)
        .arg("--csv")
        .arg(&csv)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bp = blueprint_of(&rrd);
    let component = |path: &str, name: &str| -> Option<String> {
        bp.get(path)?
            .iter()
            .find(|(c, _)| c == name)
            .map(|(_, v)| v.clone())
    };
    let mut views = BTreeMap::new();
    for path in bp
        .keys()
        .filter(|p| p.starts_with("/view/") && p.matches('/').count() == 2)
    {
        let name = strings(&component(path, "ViewBlueprint:display_name").unwrap())[0].clone();
        views.insert(name, path.clone());
    }
    assert_eq!(
        views.keys().cloned().collect::<Vec<_>>(),
        [
            "control effort",
            "disturbance: estimate and true lumped",
            "position and reference",
            "slider"
        ]
    );
    // Every plot has a legend; the position plot's, for a step response that settles at the
    // top of the plot, in the right-bottom corner (Corner2D 4).
    for (name, path) in &views {
        if name == "slider" {
            continue;
        }
        let legend = component(&format!("{path}/PlotLegend"), "PlotLegend:corner")
            .unwrap_or_else(|| panic!("{name}: no legend"));
        assert!(legend.contains("UInt8"), "{legend}");
    }
    let corner = component(
        &format!("{}/PlotLegend", views["position and reference"]),
        "PlotLegend:corner",
    )
    .unwrap();
    assert_eq!(values(&corner), [4.0], "{corner}");
    // The reference is drawn once; no run here saturates, so no commanded effort is drawn.
    let contents = |v: &str| {
        strings(&component(&format!("{}/ViewContents", views[v]), "ViewContents:query").unwrap())
    };
    let pos = contents("position and reference");
    assert_eq!(
        pos.iter().filter(|q| q.ends_with("/reference")).count(),
        1,
        "{pos:?}"
    );
    assert_eq!(
        pos.iter().filter(|q| q.ends_with("/position")).count(),
        4,
        "{pos:?}"
    );
    let u = contents("control effort");
    assert!(u.iter().all(|q| q.ends_with("/control/applied")), "{u:?}");
    // The disturbance range holds every b and b_est from 10 % of the run on, and not the
    // start-up transient of b_est (read from the CSV, an independent path).
    let range = component(
        &format!(
            "{}/ScalarAxis",
            views["disturbance: estimate and true lumped"]
        ),
        "ScalarAxis:range",
    )
    .unwrap();
    let [lo, hi] = values(&range)[..] else {
        panic!("{range}")
    };
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| h.starts_with(n)).unwrap();
    let (t, est, truth) = (
        col("time["),
        col("disturbance_estimate["),
        col("true_lumped_disturbance["),
    );
    let mut early_min = f64::INFINITY;
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        let tv: f64 = c[t].parse().unwrap();
        for i in [est, truth] {
            let Ok(v) = c[i].parse::<f64>() else { continue };
            if tv >= 1.0 {
                assert!(v >= lo && v <= hi, "{v} at t = {tv} outside [{lo}, {hi}]");
            } else if i == est {
                early_min = early_min.min(v);
            }
        }
    }
    assert!(
        early_min < lo,
        "the transient ({early_min}) is clipped below {lo}"
    );
}

/// Every scalar series of the recording: entity path → (time in ns, value), in time order.
fn series(path: &Path) -> BTreeMap<String, Vec<(i64, f64)>> {
    let scalars: rerun::ComponentIdentifier = "Scalars:scalars".into();
    let timeline = rerun::TimelineName::from("sim_time");
    let mut out: BTreeMap<String, Vec<(i64, f64)>> = BTreeMap::new();
    for chunk in chunks(path, rerun::StoreKind::Recording) {
        let Some(times) = chunk.timelines().get(&timeline) else {
            continue;
        };
        let values: Vec<f64> = chunk.iter_slices::<f64>(scalars).map(|s| s[0]).collect();
        if values.is_empty() {
            continue;
        }
        let entry = out.entry(chunk.entity_path().to_string()).or_default();
        entry.extend(times.times_raw().iter().copied().zip(values));
    }
    for v in out.values_mut() {
        v.sort_by_key(|p| p.0);
    }
    out
}

#[test]
fn the_recording_holds_every_tick_s_value_as_its_latest_at() {
    // A run that sticks (long runs of equal values) and one that moves: the recording keeps
    // the ends of each run of equal values, and the latest sample at or before every tick's
    // time is that tick's value, bit for bit.
    let sc = Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("models/scenarios/coulomb-friction.toml"),
    )
    .unwrap();
    let runs: Vec<_> = sc
        .controllers
        .iter()
        .map(|c| run(&sc, PlantKind::Engine, c, RunOptions::new(3.0)).unwrap())
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.rrd");
    recording::save(&sc, &runs, &path).unwrap();
    let rec = series(&path);
    let (mut kept, mut ticks) = (0usize, 0usize);
    for r in &runs {
        let t = r.trace.col(ngpc_testbed::sim::signals::Signal::Time);
        for s in ngpc_testbed::sim::signals::Signal::ALL {
            let Some(suffix) = s.entity() else { continue };
            if !r.trace.has(*s) {
                continue;
            }
            let entity = format!("/engine/{}/{suffix}", r.label);
            let samples = &rec[&entity];
            let v = r.trace.col(*s);
            let mut j = 0;
            for k in 0..t.len() {
                let ns = (t[k] * 1e9).round() as i64;
                while j + 1 < samples.len() && samples[j + 1].0 <= ns {
                    j += 1;
                }
                assert!(
                    samples[j].0 <= ns,
                    "{entity}: nothing at or before tick {k}"
                );
                assert_eq!(samples[j].1.to_bits(), v[k].to_bits(), "{entity} tick {k}");
            }
            kept += samples.len();
            ticks += t.len();
        }
    }
    assert!(kept < ticks, "{kept} samples for {ticks} tick values");
}
