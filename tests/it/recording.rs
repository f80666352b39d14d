//! Recordings written the way `ngpc run` writes them (the job streams each run's rows to the
//! recorder in batches of `BATCH_ROWS` ticks while it runs), decoded with the rerun crate's own
//! decoder and checked against the job's CSV: every documented entity path is there, every
//! tick's value is the recording's latest-at value at that tick, and no wall clock.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ngpc_testbed::output::BATCH_ROWS;
use ngpc_testbed::output::recording::{self, Sink};
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{self, Done, Job, Outputs};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::sim::signals::Signal;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

/// docs/outputs.md's entity table, per run: `/<plant>/<controller>/<suffix>`.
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

fn scenario(name: &str) -> Scenario {
    Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models/scenarios")
            .join(format!("{name}.toml")),
    )
    .unwrap()
}

/// A recording and a CSV of `sc` on `plants`, written by the job `ngpc run` runs.
struct Recorded {
    _dir: tempfile::TempDir,
    rrd: PathBuf,
    csv: PathBuf,
    done: Done,
}

fn record(sc: &Scenario, plants: &[PlantKind], duration_s: f64) -> Recorded {
    let dir = tempfile::tempdir().unwrap();
    let (rrd, csv) = (dir.path().join("r.rrd"), dir.path().join("r.csv"));
    let job = Job {
        plants: plants.to_vec(),
        duration_s: Some(duration_s),
        outputs: Outputs {
            recording: Some(Sink::File(rrd.clone())),
            csv: Some(csv.clone()),
            ..Default::default()
        },
        ..Default::default()
    };
    let done = run::execute(sc, &job).unwrap();
    assert!(done.failures.is_empty(), "{:?}", done.failures);
    Recorded {
        _dir: dir,
        rrd,
        csv,
        done,
    }
}

/// The chunks of a recording's store of `kind`, decoded with the rerun crate's own decoder.
pub(crate) fn chunks(path: &Path, kind: rerun::StoreKind) -> Vec<Chunk> {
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
pub(crate) fn decode(path: &Path) -> (BTreeMap<String, usize>, Vec<String>) {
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

/// The control ticks of a run of `duration_s` at 1 ms, and the batches the job sends them in.
fn ticks_and_batches(duration_s: f64) -> (usize, usize) {
    let ticks = (duration_s * 1e3).round() as usize;
    (ticks, ticks.div_ceil(BATCH_ROWS))
}

#[test]
fn every_documented_entity_path_has_at_most_one_sample_per_control_tick() {
    let sc = scenario("coulomb-friction");
    let duration = 4.5;
    let (ticks, batches) = ticks_and_batches(duration);
    assert!(batches > 1, "longer than one batch");
    let r = record(&sc, &[PlantKind::Engine, PlantKind::Model], duration);
    let (rows, timelines) = decode(&r.rrd);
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
                // At most one sample per tick: a run of equal values keeps its ends only (in
                // each batch).
                assert!((2 * batches..=ticks).contains(&n), "{e}: {n} samples");
            }
            // ngpc has no estimate, the model plant no contact normal: not logged as zeros.
            if ctrl == "ngpc" {
                assert!(!rows.contains_key(&format!("/{plant}/{ctrl}/disturbance/estimate")));
            }
            if plant == "model" {
                assert!(!rows.contains_key(&format!("/{plant}/{ctrl}/contact/normal_force")));
            }
            // The 3D scene: the carriage and the spring, at 100 frames per simulated second
            // (ticks 0, 10, 20, … across the batches' seams).
            for part in ["carriage", "spring"] {
                assert_eq!(
                    rows.get(&format!("/world/{plant}/{ctrl}/{part}")),
                    Some(&ticks.div_ceil(10)),
                    "{plant}/{ctrl} {part}"
                );
            }
        }
    }
}

/// The recording id of every store in a recording file.
fn store_ids(path: &Path) -> Vec<String> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut ids: Vec<String> = DecoderApp::decode_lazy(file)
        .filter_map(|msg| match msg.unwrap() {
            LogMsg::ArrowMsg(store, _) if store.kind() == rerun::StoreKind::Recording => {
                Some(store.recording_id().to_string())
            }
            _ => None,
        })
        .collect();
    ids.dedup();
    ids
}

#[test]
fn a_scenario_s_recordings_share_its_recording_id_and_another_seed_changes_it() {
    let a = scenario("model-error");
    let mut b = scenario("model-error");
    b.seed += 1;
    let (first, again, other) = (
        record(&a, &[PlantKind::Model], 0.05),
        record(&a, &[PlantKind::Model], 0.05),
        record(&b, &[PlantKind::Model], 0.05),
    );
    let id = store_ids(&first.rrd);
    assert_eq!(id.len(), 1, "one recording store: {id:?}");
    assert!(id[0].starts_with("model-error-"), "{id:?}");
    assert_eq!(
        store_ids(&again.rrd),
        id,
        "a rerun is the same recording in the viewer"
    );
    assert_ne!(
        store_ids(&other.rrd),
        id,
        "another seed is another recording"
    );
    assert_eq!(recording::recording_id(&a), id[0]);
}

#[test]
fn each_model_family_records_the_signals_it_has_and_no_others() {
    let duration = 4.2;
    let (ticks, batches) = ticks_and_batches(duration);
    for (file, lag, spring) in [
        ("duffing-lag", true, true),
        ("damper", false, false),
        ("default", false, true),
    ] {
        let sc = scenario(file);
        let r = record(&sc, &[PlantKind::Engine, PlantKind::Model], duration);
        let (rows, _) = decode(&r.rrd);
        for s in &r.done.summaries {
            let base = format!("/{}/{}", s.plant.name(), s.controller);
            for suffix in ["actuator/lag_force", "measured/lag_force"] {
                let got = rows.get(&format!("{base}/{suffix}"));
                if lag {
                    // Recorded (a run of equal values keeps its ends, in each batch).
                    let n = got.copied().unwrap_or(0);
                    assert!(
                        (2 * batches..=ticks).contains(&n),
                        "{file} {base}/{suffix}: {n} samples"
                    );
                } else {
                    assert_eq!(got, None, "{file}: {base}/{suffix} is absent, not zero");
                }
            }
            // A step reference is constant after t = 0: each batch keeps its two ends; the
            // damper's sine changes at every tick.
            let want = if file == "damper" { ticks } else { 2 * batches };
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
pub(crate) fn blueprint_of(path: &Path) -> BTreeMap<String, Vec<(String, String)>> {
    components_of(path, rerun::StoreKind::Blueprint, |_| true)
}

/// Every entity of a store's chunks that `keep` keeps, with its components' names and values
/// as text.
pub(crate) fn components_of(
    path: &Path,
    kind: rerun::StoreKind,
    keep: impl Fn(&Chunk) -> bool,
) -> BTreeMap<String, Vec<(String, String)>> {
    let mut out: BTreeMap<String, Vec<(String, String)>> = BTreeMap::new();
    for chunk in chunks(path, kind).iter().filter(|c| keep(c)) {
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

pub(crate) fn strings(debug: &str) -> Vec<String> {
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
    let mut hidden = BTreeMap::new();
    for path in bp
        .keys()
        .filter(|p| p.starts_with("/view/") && p.matches('/').count() == 2)
    {
        let name = strings(&component(path, "ViewBlueprint:display_name").unwrap())[0].clone();
        // A plot whose legend is hidden says in its title how its shades read.
        let (plot, shades) = match name.split_once(": a run's") {
            Some((plot, _)) => (plot.to_owned(), true),
            None => (name.clone(), false),
        };
        hidden.insert(plot.clone(), shades);
        views.insert(plot, path.clone());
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
    legends_follow_their_entries(&views, &hidden, &component);
    // The position plot's legend, for a step response that settles at the top of the plot, in
    // the right-bottom corner (Corner2D 4).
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
    let table = read_csv(&csv);
    let mut early_min = f64::INFINITY;
    for row in &table.rows {
        let tv: f64 = row.cells[table.col("time")].parse().unwrap();
        for name in ["disturbance_estimate", "true_lumped_disturbance"] {
            let Ok(v) = row.cells[table.col(name)].parse::<f64>() else {
                continue;
            };
            if tv >= 1.0 {
                assert!(v >= lo && v <= hi, "{v} at t = {tv} outside [{lo}, {hi}]");
            } else if name == "disturbance_estimate" {
                early_min = early_min.min(v);
            }
        }
    }
    assert!(
        early_min < lo,
        "the transient ({early_min}) is clipped below {lo}"
    );
}

/// Every plot has a legend in a corner, shown where it has at most four entries (always on the
/// position plot, which names the runs) and hidden where its title says how the shades read.
fn legends_follow_their_entries(
    views: &BTreeMap<String, String>,
    hidden: &BTreeMap<String, bool>,
    component: &dyn Fn(&str, &str) -> Option<String>,
) {
    for (name, path) in views {
        if name == "slider" {
            continue;
        }
        let legend = component(&format!("{path}/PlotLegend"), "PlotLegend:corner")
            .unwrap_or_else(|| panic!("{name}: no legend"));
        assert!(legend.contains("UInt8"), "{legend}");
        let visible = component(&format!("{path}/PlotLegend"), "PlotLegend:visible")
            .unwrap_or_else(|| panic!("{name}: no legend visibility"));
        let entries =
            strings(&component(&format!("{path}/ViewContents"), "ViewContents:query").unwrap())
                .len();
        let shown = name == "position and reference" || entries <= 4;
        assert_eq!(hidden[name], !shown, "{name}: {entries} entries");
        assert!(
            visible.contains(if shown { "true" } else { "false" }),
            "{name}: {visible}"
        );
    }
}

/// A run CSV read with a plain split (no cell of these scenarios needs quoting).
struct CsvTable {
    /// The header's cells: (name, unit).
    header: Vec<(String, String)>,
    rows: Vec<CsvRow>,
}

struct CsvRow {
    cells: Vec<String>,
}

impl CsvTable {
    fn col(&self, name: &str) -> usize {
        self.find(name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }

    /// The column of `name`, if any run has it.
    fn find(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|(n, _)| n == name)
    }
}

fn read_csv(path: &Path) -> CsvTable {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(|h| match h.split_once('[') {
            Some((n, u)) => (n.to_owned(), u.trim_end_matches(']').to_owned()),
            None => (h.to_owned(), String::new()),
        })
        .collect();
    let rows = lines
        .map(|l| CsvRow {
            cells: l.split(',').map(str::to_owned).collect(),
        })
        .collect();
    CsvTable { header, rows }
}

/// Every scalar series of the recording: entity path → (time in ns, value), in time order.
pub(crate) fn series(path: &Path) -> BTreeMap<String, Vec<(i64, f64)>> {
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

/// The CSV's time column in ns, as rerun stores a `sim_time` of that many seconds.
fn ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

/// Checks one signal's series against its CSV column, tick by tick: the latest sample at or
/// before each tick's time is that tick's value, bit for bit. Returns the samples kept.
fn check_latest_at(entity: &str, samples: &[(i64, f64)], ticks: &[(i64, &str)]) -> usize {
    let mut j = 0;
    for (k, (t, cell)) in ticks.iter().enumerate() {
        while j + 1 < samples.len() && samples[j + 1].0 <= *t {
            j += 1;
        }
        assert!(
            samples[j].0 <= *t,
            "{entity}: nothing at or before tick {k}"
        );
        let got = samples[j].1;
        if *cell == "nan" {
            assert!(
                !got.is_finite(),
                "{entity} tick {k}: {got}, the CSV has nan"
            );
        } else {
            let want: f64 = cell.parse().unwrap();
            // Bit for bit, but the CSV writes a −0.0 as 0 (no negative zero in a file).
            assert_eq!((got + 0.0).to_bits(), want.to_bits(), "{entity} tick {k}");
        }
    }
    samples.len()
}

#[test]
fn the_recording_holds_every_tick_s_csv_value_as_its_latest_at() {
    // Runs that stick (long runs of equal values) and runs that move, longer than a batch: the
    // recording keeps the ends of each run of equal values, and the latest sample at or before
    // every tick's time is that tick's value in the CSV, bit for bit, across the batches' seams.
    let sc = scenario("coulomb-friction");
    let duration = 4.5;
    let (ticks, batches) = ticks_and_batches(duration);
    assert!(batches > 1);
    let r = record(&sc, &[PlantKind::Engine, PlantKind::Model], duration);
    let rec = series(&r.rrd);
    let table = read_csv(&r.csv);
    let (plant_col, ctrl_col, time_col) = (
        table.col("plant"),
        table.col("controller"),
        table.col("time"),
    );
    let (mut kept, mut values, mut checked) = (0usize, 0usize, 0usize);
    for s in &r.done.summaries {
        let rows: Vec<&CsvRow> = table
            .rows
            .iter()
            .filter(|row| {
                row.cells[plant_col] == s.plant.name() && row.cells[ctrl_col] == s.controller
            })
            .collect();
        assert_eq!(rows.len(), ticks, "{} / {}", s.plant.name(), s.controller);
        let base = format!("/{}/{}", s.plant.name(), s.controller);
        for sig in Signal::ALL {
            let Some(suffix) = sig.entity() else { continue };
            let entity = format!("{base}/{suffix}");
            let col = table.find(sig.name());
            let Some(col) = col.filter(|c| !rows[0].cells[*c].is_empty()) else {
                // The run does not have it: no column or an empty cell, and no series.
                assert!(
                    !rec.contains_key(&entity),
                    "{entity} recorded without a value"
                );
                continue;
            };
            let column: Vec<(i64, &str)> = rows
                .iter()
                .map(|row| {
                    (
                        ns(row.cells[time_col].parse().unwrap()),
                        row.cells[col].as_str(),
                    )
                })
                .collect();
            kept += check_latest_at(&entity, &rec[&entity], &column);
            values += ticks;
            checked += 1;
        }
    }
    assert!(checked >= 4 * 20, "{checked} series checked");
    assert!(kept < values, "{kept} samples for {values} tick values");
}

#[test]
fn each_series_is_styled_once_with_its_csv_name_and_unit_and_the_carriage_starts_at_tick_0() {
    let sc = scenario("damper");
    let r = record(&sc, &[PlantKind::Engine], 4.2);
    let table = read_csv(&r.csv);
    let styles = components_of(&r.rrd, rerun::StoreKind::Recording, Chunk::is_static);
    let rec = series(&r.rrd);
    for s in &r.done.summaries {
        let base = format!("{}/{}", s.plant.name(), s.controller);
        for sig in Signal::ALL {
            let Some(suffix) = sig.entity() else { continue };
            let entity = format!("/{base}/{suffix}");
            if !rec.contains_key(&entity) {
                continue;
            }
            let (_, unit) = &table.header[table.col(sig.name())];
            let names: Vec<String> = styles[&entity]
                .iter()
                .filter(|(c, _)| c == "SeriesLines:names")
                .flat_map(|(_, v)| strings(v))
                .collect();
            assert_eq!(
                names,
                [format!("{base}: {} [{unit}]", sig.name())],
                "{entity}: one style, logged with the first batch"
            );
        }
        // The first frame of the 3D scene is the first tick's.
        let timeline = rerun::TimelineName::from("sim_time");
        let first = chunks(&r.rrd, rerun::StoreKind::Recording)
            .iter()
            .filter(|c| c.entity_path().to_string() == format!("/world/{base}/carriage"))
            .filter_map(|c| c.timelines().get(&timeline).map(|t| t.times_raw()[0]))
            .min();
        assert_eq!(first, Some(0), "{base}: the carriage is drawn from t = 0");
    }
}
