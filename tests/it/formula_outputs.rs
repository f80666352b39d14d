//! What the outputs of a run call a formula model's signals: its state names and `[model]
//! units` in the CSV's headings, the recording's entities, series names and plot titles, the
//! picture's axes and the summary; no signal it does not have (a second state of a one-state
//! model, a carriage's forces without `slider`); the families' names and units as they were.
//! Also where a formula scenario's errors are told, and what `ngpc bench` measures on one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ngpc_testbed::output::recording::Sink;
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{self, Job, Outputs};
use ngpc_testbed::scenario::Scenario;

use crate::common::{ngpc_in, root, scenario_copy, scenario_path};
use crate::recording::{blueprint_of, components_of, decode, strings};

/// Every output of one job of `sc` on the model plant for `duration_s`, in a folder of its own.
struct Written {
    _dir: tempfile::TempDir,
    csv: PathBuf,
    rrd: PathBuf,
    svg: PathBuf,
    summary: serde_json::Value,
}

fn write_all(sc: &Scenario, duration_s: f64) -> Written {
    let dir = tempfile::tempdir().unwrap();
    let p = |f: &str| dir.path().join(f);
    let job = Job {
        plants: vec![PlantKind::Model],
        duration_s: Some(duration_s),
        outputs: Outputs {
            recording: Some(Sink::File(p("r.rrd"))),
            csv: Some(p("r.csv")),
            plot: Some(p("r.svg")),
            summary: Some(p("r.json")),
            ..Default::default()
        },
        ..Default::default()
    };
    let done = run::execute(sc, &job).unwrap();
    assert!(done.failures.is_empty(), "{:?}", done.failures);
    let summary = serde_json::from_str(&std::fs::read_to_string(p("r.json")).unwrap()).unwrap();
    Written {
        csv: p("r.csv"),
        rrd: p("r.rrd"),
        svg: p("r.svg"),
        summary,
        _dir: dir,
    }
}

fn shipped(name: &str) -> Scenario {
    Scenario::load(&scenario_path(name)).unwrap()
}

/// A run CSV: its headings (as written) and its columns by name (every run's rows in order).
struct Csv {
    headings: Vec<String>,
    cols: BTreeMap<String, Vec<f64>>,
}

fn read_csv(path: &Path) -> Csv {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let headings: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for l in lines {
        for (h, cell) in headings.iter().zip(l.split(',')).skip(2) {
            let name = h.split('[').next().unwrap().to_owned();
            cols.entry(name)
                .or_default()
                .push(cell.parse().unwrap_or(f64::NAN));
        }
    }
    Csv { headings, cols }
}

impl Csv {
    fn col(&self, name: &str) -> &[f64] {
        self.cols
            .get(name)
            .unwrap_or_else(|| panic!("no column {name}: {:?}", self.headings))
    }
    fn has(&self, heading: &str) -> bool {
        self.headings.iter().any(|h| h == heading)
    }
    fn has_name(&self, name: &str) -> bool {
        self.cols.contains_key(name)
    }
}

/// The series name each recorded entity was styled with.
fn series_names(rrd: &Path) -> BTreeMap<String, Vec<String>> {
    components_of(rrd, rerun::StoreKind::Recording, |c| c.is_static())
        .into_iter()
        .map(|(entity, comps)| {
            let names = comps
                .iter()
                .filter(|(c, _)| c == "SeriesLines:names")
                .flat_map(|(_, v)| strings(v))
                .collect();
            (entity, names)
        })
        .collect()
}

/// Every string the blueprint holds (view names, classes, queries).
fn blueprint_strings(rrd: &Path) -> Vec<String> {
    blueprint_of(rrd)
        .values()
        .flatten()
        .flat_map(|(_, v)| strings(v))
        .collect()
}

#[test]
fn a_one_state_formula_model_s_outputs_carry_its_state_s_name_and_unit_and_no_velocity() {
    // The tank: states = ["h"], units = { h = "m" }; u and p = g give no units of their own,
    // so u is `u` and d, entering along g, is in u's.
    let sc = shipped("tank-level");
    let w = write_all(&sc, 0.3);
    let csv = read_csv(&w.csv);
    for heading in [
        "time[s]",
        "h[m]",
        "measured_h[m]",
        "reference[m]",
        "error[m]",
        "u_applied[u]",
        "gain_p[u/m]",
        "gain_i[u/(m*s)]",
        "gain_d[u/(m/s)]",
        "disturbance_estimate[u]",
        "true_lumped_disturbance[u]",
    ] {
        assert!(csv.has(heading), "no `{heading}` in {:?}", csv.headings);
    }
    // No second state to show, no carriage whose forces to show: absent, not zero.
    for name in [
        "position",
        "velocity",
        "measured_position",
        "measured_velocity",
        "actuator_force",
        "contact_friction",
        "normal_force",
    ] {
        assert!(!csv.has_name(name), "`{name}` in {:?}", csv.headings);
    }
    // The h column is the output: reference − error.
    let (h, r, e) = (csv.col("h"), csv.col("reference"), csv.col("error"));
    assert_eq!(h.len(), 2 * 300);
    for k in 0..h.len() {
        assert!((h[k] - (r[k] - e[k])).abs() <= 1e-12, "tick {k}");
    }
    // The recording: the state under its name, its series named with its unit, no
    // carriage, the output's plot titled after it.
    let (rows, _) = decode(&w.rrd);
    let names = series_names(&w.rrd);
    for ctrl in ["pi-predictive", "ngpc"] {
        let base = format!("/model/{ctrl}");
        for entity in ["h", "measured/h", "reference", "control/applied"] {
            assert!(
                rows.contains_key(&format!("{base}/{entity}")),
                "{base}/{entity}"
            );
        }
        for absent in [
            "position",
            "velocity",
            "measured/velocity",
            "actuator_force",
        ] {
            assert!(!rows.contains_key(&format!("{base}/{absent}")), "{absent}");
        }
        assert_eq!(
            names[&format!("{base}/h")],
            [format!("model/{ctrl}: h [m]")]
        );
        assert_eq!(
            names[&format!("{base}/control/applied")],
            [format!("model/{ctrl}: u_applied [u]")]
        );
    }
    assert!(
        !rows.keys().any(|e| e.starts_with("/world")),
        "a tank is not a carriage on a rail: {:?}",
        rows.keys().collect::<Vec<_>>()
    );
    let bp = blueprint_strings(&w.rrd);
    assert!(bp.iter().any(|s| s == "h and reference"), "{bp:?}");
    assert!(
        !bp.iter()
            .any(|s| s == "position and reference" || s == "3D")
    );
    // The picture's axes and the summary.
    let svg = std::fs::read_to_string(&w.svg).unwrap();
    for label in [
        "output h and reference y_d",
        "\nh [m]\n",
        "\nb [u]\n",
        // u has no unit of its own: the axis says so rather than `u [u]`.
        "\nu (actuator command, no unit)\n",
    ] {
        assert!(svg.contains(label), "no {label:?} in the picture");
    }
    for row in w.summary.as_array().unwrap() {
        assert_eq!(
            (
                &row["output"],
                &row["output_unit"],
                &row["input_unit"],
                &row["disturbance_unit"]
            ),
            (&"h".into(), &"m".into(), &"u".into(), &"u".into())
        );
    }
}

#[test]
fn a_two_state_formula_model_s_outputs_carry_its_names_and_the_units_of_u_and_d() {
    // The maglev: states z, v in m and m/s; u = i² in A², d a force in N (units.u, units.d).
    let sc = shipped("maglev");
    let w = write_all(&sc, 0.8);
    let csv = read_csv(&w.csv);
    for heading in [
        "z[m]",
        "v[m/s]",
        "measured_z[m]",
        "measured_v[m/s]",
        "reference[m]",
        "u_commanded[A^2]",
        "u_applied[A^2]",
        "term_p[A^2]",
        "gain_p[A^2/m]",
        "gain_i[A^2/(m*s)]",
        "gain_d[A^2/(m/s)]",
        "prediction_n[A^2]",
        "disturbance_estimate[N]",
        "true_lumped_disturbance[N]",
    ] {
        assert!(csv.has(heading), "no `{heading}` in {:?}", csv.headings);
    }
    assert!(!csv.has_name("position") && !csv.has_name("velocity"));
    // The second state's column is the first's rate: z(t) − z(0) is the integral of v (the
    // trapezoid rule over the 1 ms ticks; the step at 0.5 s starts the motion).
    let (z, v) = (csv.col("z"), csv.col("v"));
    let h = sc.period_s();
    let z_max = z.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    assert!(z_max > 1e-3, "the ball moves: {z_max}");
    let (mut integral, mut worst) = (0.0, 0.0_f64);
    for k in 1..z.len() {
        integral += 0.5 * h * (v[k - 1] + v[k]);
        worst = worst.max((z[k] - z[0] - integral).abs());
    }
    // The trapezoid's error is h²/8 of the jump in acceleration at the step (67 m/s² for the
    // 3.7 A² of the first tick: 8e-6 m); within 1 % of the motion, where another column would
    // be off by all of it.
    assert!(worst <= 1e-2 * z_max, "v is not ż: {worst:e} of {z_max:e}");
    eprintln!("maglev: z − ∫v within {worst:e} m of a {z_max:e} m motion");
    let names = series_names(&w.rrd);
    let base = "/model/ngpc-integral";
    assert_eq!(names[&format!("{base}/z")], ["model/ngpc-integral: z [m]"]);
    assert_eq!(
        names[&format!("{base}/v")],
        ["model/ngpc-integral: v [m/s]"]
    );
    assert_eq!(
        names[&format!("{base}/measured/v")],
        ["model/ngpc-integral: measured_v [m/s]"]
    );
    assert_eq!(
        names[&format!("{base}/disturbance/estimate")],
        ["model/ngpc-integral: disturbance_estimate [N]"]
    );
    let svg = std::fs::read_to_string(&w.svg).unwrap();
    for label in [
        "output z and reference y_d",
        "\nz [m]\n",
        "\nb [N]\n",
        "\nu [A^2]\n",
    ] {
        assert!(svg.contains(label), "no {label:?} in the picture");
    }
    let row = &w.summary[0];
    assert_eq!(
        (&row["output"], &row["input_unit"], &row["disturbance_unit"]),
        (&"z".into(), &"A^2".into(), &"N".into())
    );
    // `ngpc plot` names the axes from the CSV alone.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.svg");
    let (code, _, err) = ngpc_in(
        dir.path(),
        &["plot", w.csv.to_str().unwrap(), "-o", out.to_str().unwrap()],
    );
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(&out).unwrap();
    for label in [
        "output z and reference y_d",
        "\nz [m]\n",
        "\nb [N]\n",
        "\nu [A^2]\n",
    ] {
        assert!(svg.contains(label), "no {label:?} in `ngpc plot`'s picture");
    }
}

#[test]
fn a_formula_model_s_further_states_are_logged_under_their_names() {
    // decoupling.toml: x, v, w with τ·ẇ = −w + d and d the load, 0.5 N from t = 2 s; w is
    // driven by d alone, so w(t) = 0.5·(1 − exp(−(t − 2)/τ)) exactly (the load held over each
    // step, RK4 of a linear ODE).
    let sc = shipped("decoupling");
    let w = write_all(&sc, 2.5);
    let csv = read_csv(&w.csv);
    for heading in [
        "x[m]",
        "v[m/s]",
        "w[N]",
        "load[N]",
        "true_lumped_disturbance[N]",
    ] {
        assert!(csv.has(heading), "no `{heading}` in {:?}", csv.headings);
    }
    let tau = 0.05;
    let worst = csv
        .col("time")
        .iter()
        .zip(csv.col("w"))
        .map(|(t, w)| {
            let exact = if *t < 2.0 {
                0.0
            } else {
                0.5 * (1.0 - (-(t - 2.0) / tau).exp())
            };
            (w - exact).abs()
        })
        .fold(0.0, f64::max);
    assert!(worst <= 1e-8, "w off its analytic response by {worst:e} N");
    eprintln!("decoupling: the w column within {worst:e} N of 0.5·(1 − exp(−(t − 2)/τ))");
    let (rows, _) = decode(&w.rrd);
    assert!(rows.contains_key("/model/ngpc/w"), "{:?}", rows.keys());
}

/// The run CSV's headings of shipped scenario `name` on the model plant.
fn family_headings(name: &str) -> Vec<String> {
    read_csv(&write_all(&shipped(name), 0.01).csv).headings
}

#[test]
fn the_families_keep_their_names_and_units() {
    // docs/outputs.md's signal table for a position output (the default scenario: pid-predictive,
    // with its estimate) and a velocity output (the damper: ngpc and pi-predictive), word for
    // word.
    let position = [
        "plant",
        "controller",
        "time[s]",
        "position[m]",
        "velocity[m/s]",
        "reference[m]",
        "error[m]",
        "u_commanded[u]",
        "u_applied[u]",
        "term_p[u]",
        "term_i[u]",
        "term_d[u]",
        "term_ff[u]",
        "term_n[u]",
        "gain_p[u/m]",
        "gain_i[u/(m*s)]",
        "gain_d[u/(m/s)]",
        "prediction_n[u]",
        "disturbance_estimate[N]",
        "actuator_force[N]",
        "contact_friction[N]",
        "true_lumped_disturbance[N]",
        "controller_state[state]",
        "measured_position[m]",
        "measured_velocity[m/s]",
        "scenario",
    ];
    assert_eq!(family_headings("default"), position);
    let velocity: Vec<String> = position
        .iter()
        .map(|h| match *h {
            "reference[m]" => "reference[m/s]",
            "error[m]" => "error[m/s]",
            "gain_p[u/m]" => "gain_p[u/(m/s)]",
            "gain_i[u/(m*s)]" => "gain_i[u/m]",
            "gain_d[u/(m/s)]" => "gain_d[u/(m/s^2)]",
            h => h,
        })
        .map(String::from)
        .collect();
    assert_eq!(family_headings("damper"), velocity);
    let row = &write_all(&shipped("damper"), 0.01).summary[0];
    assert_eq!(
        (
            &row["output"],
            &row["output_unit"],
            &row["input_unit"],
            &row["disturbance_unit"]
        ),
        (&"velocity".into(), &"m/s".into(), &"u".into(), &"N".into())
    );
}

/// The message of a scenario that must be refused.
fn refused(dir: &Path, name: &str, edits: &[(&str, &str)]) -> String {
    let path = scenario_copy(dir, name, edits);
    Scenario::load(Path::new(&path))
        .map(|_| ())
        .expect_err("refused")
        .to_string()
}

#[test]
fn a_state_named_like_a_signal_or_a_bad_unit_is_refused_at_its_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A state that would be the CSV's `error` column (and the recording's `error` entity).
    let e = refused(
        d,
        "tank-level",
        &[
            ("states = [\"h\"]", "states = [\"error\"]"),
            (
                "f = [\"-a*sqrt(2*g0*h)/A\"]",
                "f = [\"-a*sqrt(2*g0*error)/A\"]",
            ),
            ("h = \"h\"", "h = \"error\""),
            ("units = { h = \"m\" }", "units = { error = \"m\" }"),
        ],
    );
    assert!(
        e.contains(":8:") && e.contains("model.states[0]") && e.contains("column `error`"),
        "{e}"
    );
    // One named like the parent of entities (`control/applied`, …).
    let e = refused(
        d,
        "maglev",
        &[
            ("states = [\"z\", \"v\"]", "states = [\"z\", \"control\"]"),
            ("f = [\"v\", \"g0\"]", "f = [\"control\", \"g0\"]"),
            ("units = { z = \"m\", v = \"m/s\",", "units = { z = \"m\","),
        ],
    );
    assert!(
        e.contains("model.states[1]") && e.contains("entity `control/"),
        "{e}"
    );
    // A unit that would break the CSV's `name[unit]`, an empty one, a key of no state.
    for (units, key, what) in [
        (
            "units = { h = \"m]\" }",
            "model.units.h",
            "without `[`, `]`",
        ),
        (
            "units = { h = \"\" }",
            "model.units.h",
            "1 to 32 characters",
        ),
        ("units = { q = \"m\" }", "model.units.q", "h, u, d"),
    ] {
        let e = refused(d, "tank-level", &[("units = { h = \"m\" }", units)]);
        assert!(
            e.contains(":14:") && e.contains(key) && e.contains(what),
            "{e}"
        );
    }
    // `u` and `d` are the input's and the disturbance's, unless a state has that name.
    let path = scenario_copy(
        d,
        "tank-level",
        &[(
            "units = { h = \"m\" }",
            "units = { h = \"m\", u = \"m^3/s\", d = \"m^3/s\" }",
        )],
    );
    let sc = Scenario::load(Path::new(&path)).unwrap();
    use ngpc_testbed::sim::signals::Signal;
    assert_eq!(sc.naming.heading(Signal::UApplied), "u_applied[m^3/s]");
    assert_eq!(sc.naming.heading(Signal::GainP), "gain_p[(m^3/s)/m]");
    assert_eq!(
        sc.naming.heading(Signal::DisturbanceEstimate),
        "disturbance_estimate[m^3/s]"
    );
}

#[test]
fn an_order_the_relative_degree_cannot_take_is_told_at_the_order_s_line() {
    // Eight integrators (ρ = 8): r = 0 gives a non-Hurwitz error polynomial. The error is the
    // order's, at its line (12), not the kind's (11).
    let text = |order: &str| {
        format!(
            "[model]\nkind = \"formula\"\n\
             states = [\"x1\", \"x2\", \"x3\", \"x4\", \"x5\", \"x6\", \"x7\", \"x8\"]\n\
             f = [\"x2\", \"x3\", \"x4\", \"x5\", \"x6\", \"x7\", \"x8\", \"0\"]\n\
             g = [\"0\", \"0\", \"0\", \"0\", \"0\", \"0\", \"0\", \"1\"]\nh = \"x1\"\n\n\
             [plant]\n\n[[controller]]\nkind = \"ngpc\"\n{order}horizon_s = 1.0\n\n\
             [reference]\nkind = \"step\"\namplitude_m = 0.01\n\n\
             [timing]\nstep_s = 0.001\ncontrol_period_s = 0.001\nduration_s = 1.0\n"
        )
    };
    let e = Scenario::parse(&text("order = 0\n"), Path::new("rho8.toml"))
        .expect_err("refused")
        .to_string();
    assert!(
        e.starts_with("rho8.toml:12: `controller[0].order` = 0:") && e.contains("not Hurwitz"),
        "{e}"
    );
    // The order 3 of the default is fine for ρ = 8; a horizon out of numerics is the horizon's.
    let sc = Scenario::parse(&text(""), Path::new("rho8.toml")).unwrap();
    assert_eq!(sc.controllers[0].order, 3);
    let e = Scenario::parse(
        &text("order = 3\n").replace("horizon_s = 1.0", "horizon_s = 1e-200"),
        Path::new("rho8.toml"),
    )
    .expect_err("refused")
    .to_string();
    assert!(
        e.starts_with("rho8.toml:13: `controller[0].horizon_s`"),
        "{e}"
    );
}

#[test]
fn bench_on_a_formula_scenario_measures_what_it_can_run_and_says_which() {
    // A short run (the least steps, one repetition): what is measured, not how fast.
    let dir = tempfile::tempdir().unwrap();
    let scenario = root().join("models/scenarios/tank-level.toml");
    let (code, out, err) = ngpc_in(
        dir.path(),
        &[
            "bench",
            "--scenario",
            scenario.to_str().unwrap(),
            "--steps",
            "1000",
            "--repeat",
            "1",
            "--json",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let r: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(r["controller"], "pi-predictive");
    assert_eq!(r["controller_kind"], "pi-predictive");
    assert_eq!(r["plants"], serde_json::json!(["model"]));
    // No engine for a formula model without `slider`: not measured, null.
    assert!(r["engine_steps_per_s"].is_null() && r["parallel_speedup"].is_null());
    assert!(r["model_steps_per_s"].as_f64().unwrap() > 0.0);
    let keys =
        |v: &serde_json::Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
    assert_eq!(
        keys(&r["controller_ns_per_update"]),
        ["ngpc", "ngpc-integral", "ngpc-observer", "pi-predictive"]
    );
    assert_eq!(keys(&r["controllers_refused"]), ["pid", "pid-predictive"]);
    assert!(
        r["controllers_refused"]["pid-predictive"]
            .as_str()
            .unwrap()
            .contains("needs a model of relative degree 2"),
        "{}",
        r["controllers_refused"]
    );
}
