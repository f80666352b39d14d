//! Models written as formulas (`[model] kind = "formula"`) through `ngpc model`: the relative
//! degrees found by automatic differentiation and the Lie derivatives and gains, each against
//! the model's derivatives worked by hand; and every bad definition refused with its file,
//! line, formula and column.

use std::path::Path;

use crate::common::{ngpc_in, ngpc_ok, root};

fn report(dir: &Path, file: &str, at: Option<&str>) -> serde_json::Value {
    let mut args = vec!["model", file, "--json"];
    if let Some(a) = at {
        args.extend(["--at", a]);
    }
    serde_json::from_str(&ngpc_ok(dir, &args)).unwrap()
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn close(what: &str, got: f64, want: f64) {
    assert!(
        (got - want).abs() <= 1e-12 * want.abs().max(1e-300),
        "{what}: {got:e} against {want:e} by hand"
    );
}

#[test]
fn the_shipped_formula_models_have_the_derivatives_worked_by_hand() {
    let d = root();
    // Duffing: y = x, ρ = 2, L_f² h = −(c·v + k1·x + k3·x³)/m, G1 = kt/m, G2 = 1/m.
    let r = report(
        &d,
        "models/scenarios/formula-duffing.toml",
        Some("x=0.01,v=0.2"),
    );
    assert_eq!(
        (r["rho"].as_u64(), r["disturbance_rho"].as_u64()),
        (Some(2), Some(2))
    );
    let lie = numbers(&r["lie_derivatives"]);
    close(
        "duffing L_f^2 h",
        lie[2],
        -(5.0 * 0.2 + 100.0 * 0.01 + 5e5 * 1e-6),
    );
    assert_eq!((lie[0], lie[1]), (0.01, 0.2));
    close("duffing G1", r["input_gain"].as_f64().unwrap(), 1.0);
    // The same numbers as the registered family's (the default scenario's nominal model).
    let fam = report(
        &d,
        "models/scenarios/default.toml",
        Some("position=0.01,velocity=0.2"),
    );
    assert_eq!(numbers(&fam["lie_derivatives"]), lie);
    assert_eq!(fam["input_gain"], r["input_gain"]);
    // Tank: A·ḣ = q·u − a·√(2·g0·h), ρ = 1, L_f h = −a·√(2·g0·h)/A, G1 = q/A.
    let r = report(&d, "models/scenarios/tank-level.toml", Some("h=0.3"));
    assert_eq!(r["rho"].as_u64(), Some(1));
    let lie = numbers(&r["lie_derivatives"]);
    close(
        "tank L_f h",
        lie[1],
        -0.002 * (2.0_f64 * 9.81 * 0.3).sqrt() / 0.5,
    );
    close("tank G1", r["input_gain"].as_f64().unwrap(), 0.01 / 0.5);
    // Maglev: ẍ = g0 − k·u/(m·x²), ρ = 2, G1 = −k/(m·x²) depends on the gap x = x0 + z.
    for x in [0.008, 0.01, 0.012] {
        let z = x - 0.01;
        let r = report(&d, "models/scenarios/maglev.toml", Some(&format!("z={z}")));
        assert_eq!(r["rho"].as_u64(), Some(2));
        close(
            "maglev G1",
            r["input_gain"].as_f64().unwrap(),
            -1e-4 / (0.05 * x * x),
        );
        close("maglev L_f^2 h", numbers(&r["lie_derivatives"])[2], 9.81);
    }
    // Decoupling: the disturbance enters two integrators behind, ρ_d = 3 > ρ = 2 (Theorem 1),
    // so G2 = 0; one internal state.
    let r = report(
        &d,
        "models/scenarios/decoupling.toml",
        Some("x=0.01,v=0.1,w=0.5"),
    );
    assert_eq!(
        (r["rho"].as_u64(), r["disturbance_rho"].as_u64()),
        (Some(2), Some(3))
    );
    assert_eq!(
        (
            r["internal_states"].as_u64(),
            r["disturbance_gain"].as_f64()
        ),
        (Some(1), Some(0.0))
    );
    close(
        "decoupling L_f^2 h",
        numbers(&r["lie_derivatives"])[2],
        -5.0 * 0.1 - 100.0 * 0.01 + 0.5,
    );
    assert!(r["warnings"].to_string().contains("Theorem 1"), "{r}");
    let (z, tau) = (&r["zero_dynamics"], 0.05); // τ·ẇ = −w whatever y does: a zero at −1/τ
    assert_eq!(z["verdict"], "stable", "{z}");
    let z0 = z["zeros"][0][0].as_f64().unwrap();
    close("decoupling zero", z0, -1.0 / tau);
    // A disturbance entering the position (ρ_d = 1 < ρ = 2): the run warns, naming both.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(d.join("models/scenarios/formula-duffing.toml")).unwrap();
    let lower = dir.path().join("lower.toml");
    std::fs::write(
        &lower,
        text.replace(
            "disturbance = [\"0\", \"1/m\"]",
            "disturbance = [\"1\", \"0\"]",
        )
        .replace(
            "urdf = \"../slider.urdf\"",
            &format!("urdf = \"{}\"", d.join("models/slider.urdf").display()),
        )
        .replace("kind = \"ngpc-observer\"", "kind = \"ngpc\"")
        .replace("p0 = 20.0", ""),
    )
    .unwrap();
    let r = report(&d, lower.to_str().unwrap(), None);
    assert_eq!(r["disturbance_rho"].as_u64(), Some(1));
    let (code, _, err) = ngpc_in(
        &d,
        &[
            "run",
            lower.to_str().unwrap(),
            "--no-save",
            "--plant",
            "model",
            "--duration",
            "0.01",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("warning: the disturbance's relative degree ρ_d = 1 is below ρ = 2"),
        "{err}"
    );
    // A family: duffing-lag's declared ρ = 3 is what AD finds.
    let r = report(&d, "models/scenarios/duffing-lag.toml", None);
    assert_eq!(r["rho"].as_u64(), Some(3));
    close("lag G1", r["input_gain"].as_f64().unwrap(), 1.0 / 0.02);
}

/// Edits of formula-duffing.toml that must be refused: (from, to, what the message says).
fn bad_definitions(line_of: &dyn Fn(&str) -> usize) -> Vec<(&'static str, &'static str, String)> {
    vec![
        (
            "(-c*v - k1*x - k3*x^3)/m",
            "(-c*v - k1*x - k9*x^3)/m",
            format!(
                ":{}: `model.f[1]` = \"(-c*v - k1*x - k9*x^3)/m\": column 16: unknown name `k9`",
                line_of("f = ")
            ),
        ),
        (
            "g = [\"0\", \"kt/m\"]",
            "g = [\"kt/m\"]",
            format!(":{}: `model.g`", line_of("g = ")),
        ),
        (
            "states = [\"x\", \"v\"]",
            "states = [\"x\", \"sin\"]",
            "`model.states[1]`".into(),
        ),
        (
            "kt = 1.0 }",
            "kt = 1.0, x = 2.0 }",
            "`model.params.x`".into(),
        ),
        (
            "h = \"x\"",
            "h = \"x +\"",
            "column 4: the formula ends".into(),
        ),
        ("h = \"x\"", "h = \"v*(x\"", "column 5: expected `)`".into()),
        ("h = \"x\"", "h = \"sqrt x\"", "is a function".into()),
        (
            "initial = [0.0, 0.0]",
            "initial = [0.0]",
            "`model.initial`".into(),
        ),
        (
            "units = { x = \"m\", v = \"m/s\", d = \"N\" }",
            "units = { q = \"m\" }",
            "`model.units.q`".into(),
        ),
        ("m = 1.2,", "mass = 1.2,", "`plant.params.mass`".into()),
        // The input gain kt/m·x vanishes at x = 0, a state sampled.
        (
            "g = [\"0\", \"kt/m\"]",
            "g = [\"0\", \"x*kt/m\"]",
            "not the same at every state sampled".into(),
        ),
        // h does not see the input at all.
        (
            "h = \"x\"",
            "h = \"1\"",
            "the input does not reach the output".into(),
        ),
        (
            "kind = \"formula\"",
            "kind = \"formula\"\nnope = 1",
            "unknown field `nope`".into(),
        ),
        // The engine's reading: position and velocity first, a constant mass, the model's own
        // force on the carriage.
        (
            "position = \"x\", velocity = \"v\"",
            "position = \"v\", velocity = \"x\"",
            "`model.slider.position`".into(),
        ),
        (
            "mass = \"m\"",
            "mass = \"m*x\"",
            "the mass is a constant".into(),
        ),
        (
            "force = \"-c*v - k1*x - k3*x^3\"",
            "force = \"-c*v - k1*x\"",
            "it must be the model's own force on the carriage".into(),
        ),
        (
            "mass = \"m\"",
            "mass = \"-m\"",
            "a carriage's mass is finite and > 0".into(),
        ),
    ]
}

#[test]
fn a_bad_formula_model_is_refused_with_its_file_line_formula_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text =
        std::fs::read_to_string(root().join("models/scenarios/formula-duffing.toml")).unwrap();
    let line_of = |needle: &str| text.lines().position(|l| l.starts_with(needle)).unwrap() + 1;
    let cases = bad_definitions(&line_of);
    let n = cases.len();
    for (from, to, says) in cases {
        assert!(text.contains(from), "{from}");
        let path = d.join("bad.toml");
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        let (code, _, err) = ngpc_in(d, &["model", path.to_str().unwrap()]);
        assert_eq!(code, 2, "{to}: {err}");
        // One line, but toml's own messages, which quote the line with a marker under it.
        let one_line = err.lines().count() == 1 || err.contains("TOML parse error at line");
        assert!(err.contains(&says) && one_line, "{to}: {err}\nwant: {says}");
        assert!(err.contains("bad.toml"), "{err}");
    }
    assert_eq!(n, 17);
    let (code, _, err) = ngpc_in(
        &root(),
        &[
            "model",
            "models/scenarios/formula-duffing.toml",
            "--at",
            "q=1",
        ],
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("`q` is not a state; the states: x, v"),
        "{err}"
    );
    // The engine simulates a slider, which formulas do not declare.
    let (code, _, err) = ngpc_in(
        &root(),
        &[
            "run",
            "models/scenarios/tank-level.toml",
            "--no-save",
            "--plant",
            "engine",
        ],
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("--plant engine") && err.contains("--plant model"),
        "{err}"
    );
}

/// A copy of shipped scenario `name` in `dir` (its URDF path absolute) with `edits`; its path.
fn edited(dir: &Path, name: &str, edits: &[(&str, &str)]) -> String {
    crate::common::scenario_copy(dir, name, edits)
}

/// A case of the review: (scenario, edits, command after the file, exit code, what stderr says).
type Case = (
    &'static str,
    Vec<(&'static str, &'static str)>,
    Vec<&'static str>,
    i32,
    &'static str,
);

// A plain table of the cases a hostile review found, one per defect.
fn review_cases() -> Vec<Case> {
    // (scenario, edits, command after the file, exit code, what stderr says)
    let noisy = "time_s = 1.0\n\n[noise]\nposition_std_m = 0.001\n";
    let sampled = ("model_loop = \"continuous\"", "model_loop = \"sampled\"");
    vec![
        // Sensor noise on a one-state model ran into a velocity it does not have.
        (
            "tank-level",
            vec![sampled, ("time_s = 1.0", noisy)],
            vec!["run", "--no-save", "--duration", "0.2"],
            0,
            "",
        ),
        // A true carriage of negative mass panicked the engine and ran "ok" on the model plant.
        (
            "formula-duffing",
            vec![("m = 1.2,", "m = -1.2,")],
            vec!["run", "--no-save"],
            2,
            "a carriage's mass is finite and > 0",
        ),
        // A slider force that is not mass·f[1] for the true plant's parameters.
        (
            "formula-duffing",
            vec![("mass = \"m\"", "mass = \"1\"")],
            vec!["run", "--no-save"],
            2,
            "plant.params",
        ),
        // A formula not finite where the model starts names itself, not the relative degree.
        (
            "formula-duffing",
            vec![("k3*x^3)/m\"]", "k3*x^3)/m + sqrt(x - 1)\"]")],
            vec!["model"],
            2,
            "`model.f[1]` = …: NaN at the state (x = 0, v = 0)",
        ),
        (
            "tank-level",
            vec![("amplitude_m = 0.2", "amplitude_m = -0.5")],
            vec!["model"],
            2,
            "L_g L_f^1 h is not finite at (h = 0)",
        ),
        // One start for both plants: the engine's carriage starts at rest.
        (
            "formula-duffing",
            vec![("initial = [0.0, 0.0]", "initial = [0.0, 0.3]")],
            vec!["run", "--no-save"],
            2,
            "starts at rest",
        ),
        (
            "formula-duffing",
            vec![
                ("initial = [0.0, 0.0]", "initial = [0.005, 0.0]"),
                (
                    "coulomb_n = 0.2",
                    "coulomb_n = 0.2\ninitial_position_m = 0.003",
                ),
            ],
            vec!["run", "--no-save"],
            2,
            "given twice",
        ),
        // A non-slider formula model is checked (and blessed) on the model plant it runs on.
        (
            "tank-level",
            vec![],
            vec!["check", "--baseline", "b", "--bless"],
            0,
            "",
        ),
        // The sweep of one defaults to the model plant too.
        (
            "tank-level",
            vec![("duration_s = 20.0", "duration_s = 2.0")],
            vec!["sweep", "--set", "model.params.q=0.01,0.02"],
            0,
            "",
        ),
        (
            "tank-level",
            vec![],
            vec!["model", "--at", "h=1,h=2"],
            2,
            "`h` is given twice",
        ),
        (
            "tank-level",
            vec![("kind = \"formula\"", "kind = \"Formula\"")],
            vec!["run"],
            2,
            "`formula`",
        ),
        (
            "formula-duffing",
            vec![("position = \"x\"", "position = \"q\"")],
            vec!["model"],
            2,
            "`q` is not a state",
        ),
        // An observer where the disturbance cannot reach y^(ρ) blamed p0.
        (
            "decoupling",
            vec![("kind = \"ngpc\"", "kind = \"ngpc-observer\"\np0 = 20.0")],
            vec!["run", "--no-save"],
            2,
            "the disturbance does not reach y^(rho)",
        ),
        // A value of the wrong type: toml's message on one line, with its line and column.
        (
            "tank-level",
            vec![("q = 0.01 }", "q = \"x\" }")],
            vec!["model"],
            2,
            "line 9, column 47: invalid type: string \"x\", expected f64",
        ),
        (
            "tank-level",
            vec![("q = 0.01 }", "q = 0.01, unused = 3.0 }")],
            vec!["model"],
            0,
            "",
        ),
    ]
}

#[test]
fn what_a_review_found_is_refused_or_runs_as_it_should() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases = review_cases();
    let n = cases.len();
    for (name, edits, cmd, code, says) in cases {
        let path = edited(d, name, &edits);
        let mut args = vec![cmd[0], path.as_str()];
        args.extend(&cmd[1..]);
        let (got, out, err) = ngpc_in(d, &args);
        assert_eq!(got, code, "{name} {edits:?} {cmd:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains(says), "{name} {edits:?}: {err}\nwant: {says}");
        if code == 2 {
            assert_eq!(err.lines().count(), 1, "{err}");
        }
        if edits.iter().any(|e| e.1.contains("unused")) {
            assert!(
                out.contains("warning: [model] params unused are used by no formula"),
                "{out}"
            );
        }
    }
    assert_eq!(n, 15);
}
