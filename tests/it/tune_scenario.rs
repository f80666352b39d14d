//! `ngpc tune --scenario`: the table's promise against the scenario's own runs. On the exact
//! nominal plant from a bumpless start the runs keep the promise; friction, the printed start
//! and the effort limit break it, and the tool says which, with the numbers computed here
//! independently (the friction band b0/(m·k0), the spring's holding force f1·r + f3·r³).

use std::path::Path;

use ngpc_testbed::control::Gains;
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::study::tune::scenario::{Report, Request, Spec, scenario_table};

use crate::common::{ngpc_in, root, scenario_copy, scenario_text};

/// `scenario_text(name, edits)` read as a scenario (its URDF path absolute).
fn scenario(name: &str, edits: &[(&str, &str)]) -> Scenario {
    let text = scenario_text(name, edits);
    Scenario::parse(&text, &root().join(format!("models/scenarios/{name}.toml"))).unwrap()
}

fn table(sc: &Scenario, plants: &[PlantKind], spec: Option<Spec>) -> Report {
    scenario_table(&Request {
        scenario: sc,
        plants: plants.to_vec(),
        spec,
        max_order: 8,
        threads: 1,
    })
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The default scenario's pid-predictive, bumpless, on its friction-free model plant at a 0.1 ms
/// step and period: the runs keep the table's promise (overshoot to 0.02 points, settling to
/// 0.5 % plus 2 periods). At the shipped 1 ms the sampling alone moves the overshoot by 0.08
/// points (1.04 % against 0.97 %), so the comparison is made where the sampled loop has
/// converged to the continuous one.
#[test]
fn on_the_exact_nominal_plant_from_a_bumpless_start_the_runs_keep_the_promise() {
    let sc = scenario(
        "default",
        &[
            ("p0 = 20.0", "p0 = 20.0\nstart = \"bumpless\""),
            ("coulomb_n = 0.2", "coulomb_n = 0.0"),
            ("step_s = 0.001", "step_s = 0.0001"),
            ("control_period_s = 0.001", "control_period_s = 0.0001"),
            ("duration_s = 10.0", "duration_s = 2.0"),
        ],
    );
    let r = table(&sc, &[PlantKind::Model], None);
    assert_eq!(r.rho, 2);
    let row = &r.rows[0];
    let m = &row.runs[0];
    let settle = m.settling_s.expect("it settles");
    assert!(
        (settle - row.nominal_settling_s).abs() <= 0.005 * row.nominal_settling_s + 2e-4,
        "measured {settle} s, promised {} s",
        row.nominal_settling_s
    );
    let os = m.overshoot_pct.unwrap();
    assert!(
        (os - row.nominal_overshoot_pct).abs() < 0.02,
        "measured {os} %, promised {} %",
        row.nominal_overshoot_pct
    );
    assert!(row.notes.is_empty(), "{:?}", row.notes);
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

/// Figure 5's friction: plain ngpc's band b0/(m·k0) (computed here from the exact k0) is wider
/// than the 10 mm step at every T the 1 s spec offers for r = 2, 3, and the engine run indeed
/// never leaves the start; pid-predictive's printed start is named, and with a bumpless start
/// the 10 % margin makes every offered (r ≥ 2, T) meet the spec on both plants.
#[test]
fn friction_and_the_printed_start_are_named_and_the_margin_makes_the_spec_hold() {
    let spec = Spec {
        settling_s: 1.0,
        overshoot_max_pct: Some(5.0),
        margin_pct: 10.0,
    };
    let sc = scenario("coulomb-friction", &[]);
    let plants = [PlantKind::Engine, PlantKind::Model];
    let r = table(&sc, &plants, Some(spec));
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("pid-predictive starts as printed")),
        "{:?}",
        r.warnings
    );
    for row in r.rows.iter().filter(|r| r.kind == "ngpc") {
        // The design settling time is the spec less the margin: T·settling/T = 0.9 s.
        assert!((row.nominal_settling_s - 0.9).abs() < 1e-9, "{row:?}");
        let k0 = Gains::new(2, row.order, row.horizon_s).unwrap().k[0];
        let band = 0.2 / (1.0 * k0);
        let note = row.notes.first().map(String::as_str).unwrap_or("");
        if band >= 0.01 {
            assert!(
                note.contains("never breaks away"),
                "r = {}: {note}",
                row.order
            );
            let shown = ngpc_testbed::input::Sig::new(band).to_string();
            assert!(note.contains(&shown), "{note} vs {band}");
            let engine = &row.runs[0];
            assert_eq!(engine.settling_s, None);
            assert_eq!(row.meets, Some(false));
        } else {
            assert!(
                note.contains("2 % of the step"),
                "r = {}: {note}",
                row.order
            );
        }
    }
    // Bumpless, pid-predictive meets the spec itself wherever r >= 2 (the table's order first).
    let sc = scenario(
        "coulomb-friction",
        &[("p0 = 20.0", "p0 = 20.0\nstart = \"bumpless\"")],
    );
    let r = table(&sc, &plants, Some(spec));
    for row in r.rows.iter().filter(|r| r.kind == "pid-predictive") {
        for m in &row.runs {
            let s = m.settling_s.expect("settles");
            assert!(s > 0.9, "the runs settle later than the nominal 0.9 s: {s}");
        }
        if row.order >= 2 {
            assert_eq!(row.meets, Some(true), "{row:?}");
        }
    }
    let rec = r
        .recommended
        .iter()
        .find(|c| c.controller == "pid-predictive")
        .unwrap();
    assert_eq!(rec.order, Some(2), "{rec:?}");
    // T rounded down to 4 significant digits: 1.5200135… s → 1.52 s.
    assert_eq!(rec.horizon_s, Some(1.52));
    let ngpc = r
        .recommended
        .iter()
        .find(|c| c.controller == "ngpc")
        .unwrap();
    assert_eq!(ngpc.order, None, "plain ngpc never meets it under friction");
}

/// An effort limit below the spring's holding force f1·r + f3·r³ (here 100·0.01 + 5e5·1e-6 =
/// 1.5 N) is named with that force; `run` warns on stderr of a run saturated for most of its
/// time, and of no other.
#[test]
fn a_holding_force_beyond_the_limit_and_a_mostly_saturated_run_are_warned() {
    let dir = tempfile::tempdir().unwrap();
    let low = scenario_copy(
        dir.path(),
        "default",
        &[("coulomb_n = 0.2", "coulomb_n = 0.2\neffort_limit_n = 1.2")],
    );
    let (code, _, err) = ngpc_in(dir.path(), &["tune", "--scenario", &low]);
    assert_eq!(code, 0, "{err}");
    let hold = 100.0 * 0.01 + 5e5 * 0.01f64.powi(3);
    let said: f64 = err
        .split("holds the setpoint (")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!((said - hold).abs() < 1e-9, "{said} N vs {hold} N");
    assert!(err.contains("effort limit (1.2 N)"), "{err}");
    let (code, _, err) = ngpc_in(
        dir.path(),
        &["run", &low, "--plant", "model", "--duration", "2"],
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("pid-predictive on model: the effort limit cut u for"),
        "{err}"
    );
    let fine = scenario_copy(dir.path(), "coulomb-friction", &[]);
    let (code, _, err) = ngpc_in(
        dir.path(),
        &["run", &fine, "--plant", "model", "--duration", "2"],
    );
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("effort limit cut"), "{err}");
}

/// What `tune --scenario` cannot answer is refused with exit 2 and what is allowed.
#[test]
fn tune_scenario_refuses_what_it_cannot_answer() {
    let dir = tempfile::tempdir().unwrap();
    let d: &Path = dir.path();
    let damper = root().join("models/scenarios/damper.toml");
    let damper = damper.to_str().unwrap();
    let tank = root().join("models/scenarios/tank-level.toml");
    let tank = tank.to_str().unwrap();
    let default = root().join("models/scenarios/default.toml");
    let default = default.to_str().unwrap();
    for (args, wanted) in [
        (
            vec!["tune", "--scenario", damper],
            "[reference] kind must be \"step\"",
        ),
        (
            vec!["tune", "--scenario", tank, "--plant", "engine"],
            "--plant engine",
        ),
        (
            vec![
                "tune",
                "--scenario",
                default,
                "--settling-s",
                "1",
                "--margin",
                "100",
            ],
            ">= 0 and < 100",
        ),
        (vec!["tune", "--scenario", default, "--rho", "2"], "--rho"),
        (vec!["tune", "--margin", "5"], "--scenario"),
    ] {
        let (code, out, err) = ngpc_in(d, &args);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
        assert!(err.contains(wanted), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// `tune --scenario --set` answers for the overridden scenario: the same report, byte for byte,
/// as for an edited copy (here pid-predictive's bumpless start, which moves the recommendation).
#[test]
fn tune_set_equals_an_edited_copy() {
    let dir = tempfile::tempdir().unwrap();
    let copy = scenario_copy(
        dir.path(),
        "coulomb-friction",
        &[("p0 = 20.0", "p0 = 20.0\nstart = \"bumpless\"")],
    );
    let shipped = root().join("models/scenarios/coulomb-friction.toml");
    let spec = ["--settling-s", "1", "--overshoot-max", "5", "--json"];
    let mut by_set = vec![
        "tune",
        "--scenario",
        shipped.to_str().unwrap(),
        "--set",
        "controller[pid-predictive].start=bumpless",
    ];
    by_set.extend(spec);
    let mut by_copy = vec!["tune", "--scenario", copy.as_str()];
    by_copy.extend(spec);
    let (code, a, err) = ngpc_in(dir.path(), &by_set);
    assert_eq!(code, 0, "{err}");
    let (code, b, err) = ngpc_in(dir.path(), &by_copy);
    assert_eq!(code, 0, "{err}");
    assert_eq!(a, b);
    assert!(a.contains("\"horizon_s\": 1.52"), "{a}");
    let (code, _, err) = ngpc_in(dir.path(), &["tune", "--set", "plant.coulomb_n=0.1"]);
    assert_eq!(code, 2);
    assert!(err.contains("--scenario"), "{err}");
}

/// With a spec the table reads best first: each controller's rows together, in the scenario's
/// order, those that meet the spec before those that do not, and the recommendation the first
/// row that meets it (Figure 5's friction: ngpc meets none, pid-predictive some).
#[test]
fn with_a_spec_the_rows_that_meet_it_come_first_per_controller() {
    let spec = Spec {
        settling_s: 1.0,
        overshoot_max_pct: Some(30.0),
        margin_pct: 10.0,
    };
    let sc = scenario("coulomb-friction", &[]);
    let r = table(&sc, &[PlantKind::Engine], Some(spec));
    let labels: Vec<&str> = sc.controllers.iter().map(|c| c.label.as_str()).collect();
    let mut seen: Vec<&str> = Vec::new();
    for row in &r.rows {
        if seen.last() != Some(&row.controller.as_str()) {
            assert!(
                !seen.contains(&row.controller.as_str()),
                "{} split",
                row.controller
            );
            seen.push(&row.controller);
        }
    }
    assert_eq!(seen, labels);
    let mut met_some = false;
    for c in &labels {
        let meets: Vec<bool> = r
            .rows
            .iter()
            .filter(|row| row.controller == *c)
            .map(|row| row.meets == Some(true))
            .collect();
        assert!(meets.windows(2).all(|w| w[0] || !w[1]), "{c}: {meets:?}");
        let rec = r.recommended.iter().find(|x| x.controller == *c).unwrap();
        let first = r
            .rows
            .iter()
            .find(|row| row.controller == *c && row.meets == Some(true));
        assert_eq!(rec.order, first.map(|row| row.order), "{c}");
        met_some |= first.is_some();
    }
    assert!(met_some, "{:?}", r.rows);
}

/// The printed start (eq. 33) is warned of only where it shows: a step at the run's first tick.
/// With the step at 0.5 s the estimate has settled at rest before it, and the bumpless start it
/// would suggest changes nothing (the rows are the same numbers either way).
#[test]
fn the_printed_start_is_warned_of_only_for_a_step_at_the_start() {
    let spec = Spec {
        settling_s: 1.0,
        overshoot_max_pct: None,
        margin_pct: 10.0,
    };
    let at_start = table(
        &scenario("coulomb-friction", &[]),
        &[PlantKind::Model],
        Some(spec),
    );
    assert!(
        at_start
            .warnings
            .iter()
            .any(|w| w.contains("starts as printed"))
    );
    let edits = [("[reference]\n", "[reference]\ntime_s = 0.5\n")];
    let later = |start: &str| {
        let mut e = edits.to_vec();
        let line = format!("kind = \"pid-predictive\"\nstart = \"{start}\"\n");
        e.push(("kind = \"pid-predictive\"\n", &line));
        table(
            &scenario("coulomb-friction", &e),
            &[PlantKind::Model],
            Some(spec),
        )
    };
    // (the owned line lives through the call)
    let paper = later("paper");
    assert!(
        !paper
            .warnings
            .iter()
            .any(|w| w.contains("starts as printed")),
        "{:?}",
        paper.warnings
    );
    let bumpless = later("bumpless");
    let os = |r: &Report| -> Vec<Option<f64>> {
        r.rows
            .iter()
            .filter(|x| x.kind == "pid-predictive")
            .map(|x| x.runs[0].overshoot_pct)
            .collect()
    };
    let (a, b) = (os(&paper), os(&bumpless));
    for (x, y) in a.iter().zip(&b) {
        match (x, y) {
            (Some(x), Some(y)) => assert!((x - y).abs() < 0.05, "{a:?} vs {b:?}"),
            (x, y) => assert_eq!(x, y),
        }
    }
}
