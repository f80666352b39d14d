//! A user's model checked where it lives, driven through the binary as a user drives it: the
//! input gain at the model's own states (a levitation in absolute gap coordinates, singular at
//! the zero state), G1 changing sign along the reference's range (refused, with the state where
//! it vanishes) or during the run (ended `diverged`), `ngpc model --at` where G1 = 0, the zero
//! dynamics at the operating point against their analytic zeros (refused when unstable, a
//! runaway internal state ended `diverged`), the estimate's frame when ρ_d < ρ, and messages made
//! from the user's model (p0's example from G2, the reference's keys in the output's unit,
//! tune's real reason).

use std::path::Path;

use crate::common::ngpc_in;

/// A formula scenario: the `[model]` body, one controller table body, the reference body and
/// the timing, written to `dir/<name>.toml`; its path.
fn write(dir: &Path, name: &str, model: &str, controller: &str, reference: &str) -> String {
    let text = format!(
        "name = \"{name}\"\n[model]\nkind = \"formula\"\n{model}\n[[controller]]\n{controller}\n\
         [reference]\n{reference}\n[timing]\nstep_s = 0.001\ncontrol_period_s = 0.001\n\
         duration_s = 3.0\nmodel_loop = \"continuous\"\n"
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// Runs `file` with a summary; (exit code, stdout and stderr, the first run's summary object).
fn run_summary(dir: &Path, file: &str) -> (i32, String, serde_json::Value) {
    let (code, out, err, rows) = crate::common::run_summary(dir, file, &[]);
    (code, format!("{out}\n{err}"), rows[0].clone())
}

const MAGLEV_GAP: &str = "states = [\"x\", \"v\"]\nparams = { m = 0.05, g0 = 9.81, k = 1e-4 }\n\
    f = [\"v\", \"g0\"]\ng = [\"0\", \"-k/(m*x^2)\"]\nh = \"x\"\ndisturbance = [\"0\", \"1/m\"]\n\
    initial = [0.012, 0.0]\nunits = { x = \"m\", v = \"m/s\", u = \"A^2\", d = \"N\" }";

#[test]
fn a_levitation_in_absolute_gap_coordinates_runs_every_controller_of_its_degree() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut cases = 0;
    for kind in ["ngpc", "ngpc-observer", "ngpc-integral", "pid-predictive"] {
        let p0 = if kind == "ngpc" { "" } else { "p0 = 20.0\n" };
        let file = write(
            d,
            "maglev-gap",
            MAGLEV_GAP,
            &format!("kind = \"{kind}\"\norder = 3\nhorizon_s = 0.2\n{p0}"),
            "kind = \"step\"\ninitial_m = 0.012\namplitude_m = -0.002\ntime_s = 0.5",
        );
        let (code, text, row) = run_summary(d, &file);
        assert_eq!(code, 0, "{kind}: {text}");
        assert!(!text.contains("kt and the mass"), "{kind}: {text}");
        // The nominal plant: every law follows its error dynamics to the 10 mm gap.
        let x = row["final_output"].as_f64().unwrap();
        assert!((x - 0.010).abs() < 1e-6, "{kind}: ends at x = {x}");
        cases += 1;
    }
    assert_eq!(cases, 4);
}

#[test]
fn g1_changing_sign_is_refused_along_the_range_and_ends_a_run_that_meets_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let model = "states = [\"x\", \"v\"]\nparams = { m = 1.0 }\nf = [\"v\", \"0\"]\n\
        g = [\"0\", \"(x - 0.003)/m\"]\nh = \"x\"";
    let ctrl = "kind = \"ngpc\"\norder = 3\nhorizon_s = 1.0";
    // 1. The step 0 → 10 mm passes x = 3 mm, where G1 = (x − 0.003)/m vanishes.
    let file = write(
        d,
        "sign",
        model,
        ctrl,
        "kind = \"step\"\ninitial_m = 0.0\namplitude_m = 0.01\ntime_s = 0.0",
    );
    let mut cases = 0;
    for cmd in ["run", "model"] {
        let args: Vec<&str> = if cmd == "run" {
            vec!["run", &file, "--no-save"]
        } else {
            vec!["model", &file]
        };
        let (code, _, err) = ngpc_in(d, &args);
        assert_eq!(code, 2, "{cmd}: {err}");
        assert!(
            err.contains("model.g") && err.contains("changes sign"),
            "{cmd}: {err}"
        );
        // The state where it vanishes, found by bisection: x = 0.003.
        let at = err.split("changes sign near (x = ").nth(1).unwrap();
        let x: f64 = at.split(',').next().unwrap().parse().unwrap();
        assert!(
            (x - 0.003).abs() < 1e-9,
            "{cmd}: G1 = 0 reported at x = {x}: {err}"
        );
        cases += 1;
    }
    // 2. A range that stays above it runs; `ngpc model --at` the crossing says G1 = 0 there.
    let file = write(
        d,
        "above",
        &format!("{model}\ninitial = [0.005, 0.0]"),
        ctrl,
        "kind = \"step\"\ninitial_m = 0.005\namplitude_m = 0.005\ntime_s = 0.0",
    );
    let (code, out, err) = ngpc_in(d, &["model", &file, "--at", "x=0.003,v=0"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("G1 = L_g L_f^1 h = 0") && out.contains("does not hold at this state"),
        "{out}"
    );
    cases += 1;
    // 3. G1 depends on the velocity: zero at v = −0.02 m/s, a state the range check does not
    //    move (the others held at x0), reached as the carriage moves 50 mm back.
    let file = write(
        d,
        "velocity",
        "states = [\"x\", \"v\"]\nparams = { m = 1.0 }\nf = [\"v\", \"0\"]\n\
         g = [\"0\", \"(v + 0.02)/m\"]\nh = \"x\"",
        ctrl,
        "kind = \"step\"\ninitial_m = 0.0\namplitude_m = -0.05\ntime_s = 0.0",
    );
    let (code, text, row) = run_summary(d, &file);
    assert_ne!(code, 0, "{text}");
    assert_eq!(row["status"], "diverged", "{text}");
    let reason = row["reason"].as_str().unwrap();
    assert!(reason.contains("changed sign or vanished"), "{reason}");
    // Where it ended, the velocity is past (or at) −0.02 m/s.
    let v: f64 = reason
        .split("at the state [")
        .nth(1)
        .and_then(|s| s.split(']').next())
        .and_then(|s| s.split(", ").nth(1))
        .unwrap()
        .parse()
        .unwrap();
    assert!(v <= -0.02 + 1e-3, "ended at v = {v}: {reason}");
    cases += 1;
    assert_eq!(cases, 4);
}

/// The zero reported in a message (`… have the zero(s) Z rad/s`).
fn zero_in(text: &str) -> f64 {
    let s = text
        .split("have the zero(s) ")
        .nth(1)
        .unwrap_or_else(|| panic!("no zeros in {text}"));
    s.split(" rad/s").next().unwrap().parse().unwrap()
}

#[test]
fn the_zero_dynamics_are_checked_at_the_operating_point() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let reference = "kind = \"step\"\ninitial_m = 0.0\namplitude_m = 0.01\ntime_s = 0.0";
    // ẋ = v, v̇ = u, ż = a·z + x, y = x: ρ = 2, the internal state z moves as ż = a·z when the
    // output is held, so the one zero is at s = a (analytic).
    let model = |a: &str| {
        let z = match a {
            "v" => "v".to_owned(),
            a => format!("{a}*z + x"),
        };
        format!(
            "states = [\"x\", \"v\", \"z\"]\nf = [\"v\", \"0\", \"{z}\"]\n\
             g = [\"0\", \"1\", \"0\"]\nh = \"x\""
        )
    };
    let ngpc = "kind = \"ngpc\"\norder = 3\nhorizon_s = 1.0";
    let pid = "kind = \"pid\"\nkp = 100.0\nki = 10.0\nkd = 20.0";
    let mut cases = 0;
    // Unstable (a = 2): refused for NGPC, named at [model] h, with the zero.
    let file = write(d, "nmp", &model("2"), ngpc, reference);
    let (code, _, err) = ngpc_in(d, &["run", &file, "--no-save"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("model.h") && err.contains("unstable"), "{err}");
    assert!((zero_in(&err) - 2.0).abs() < 1e-9, "{err}");
    cases += 1;
    // The linear pid does not invert the model: a warning, then the runaway internal state
    // ends the run `diverged` (z grows as e^(2t): past 1e6 of its scale within 7 s).
    let file = write(d, "nmp-pid", &model("2"), pid, reference);
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("duration_s = 3.0", "duration_s = 10.0");
    std::fs::write(&file, text).unwrap();
    let (code, text, row) = run_summary(d, &file);
    assert!(
        text.contains("unstable (the model is not minimum phase)"),
        "{text}"
    );
    assert_ne!(code, 0, "{text}");
    assert_eq!(row["status"], "diverged", "{text}");
    assert!(
        row["reason"]
            .as_str()
            .unwrap()
            .contains("grows without bound"),
        "{row}"
    );
    cases += 1;
    // Stable (a = −2): runs, no warning of the zero dynamics.
    let file = write(d, "mp", &model("-2"), ngpc, reference);
    let (code, text, row) = run_summary(d, &file);
    assert_eq!(code, 0, "{text}");
    assert_eq!(row["status"], "ok");
    assert!(!text.contains("zero dynamics"), "{text}");
    let (_, out, _) = ngpc_in(d, &["model", &file]);
    assert!(out.contains("zero(s) -2 rad/s (stable)"), "{out}");
    cases += 1;
    // Marginal (ż = v: z follows x, and holds whatever value it has when y is held): a
    // warning that says so, with the zero at 0 (the equilibria are a line, not a point).
    let file = write(d, "marginal", &model("v"), ngpc, reference);
    let (code, text, _) = run_summary(d, &file);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("marginal"), "{text}");
    assert!(zero_in(&text).abs() < 1e-9, "{text}");
    cases += 1;
    assert_eq!(cases, 4);
}

#[test]
fn with_rho_d_below_rho_the_integral_forms_estimate_has_its_own_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The shipped actuator-lag slider: ρ = 3, its carriage force ρ_d = 2.
    let file = crate::common::scenario_copy(d, "duffing-lag", &[]);
    let (code, out, err) = ngpc_in(d, &["run", &file, "--no-save", "--plant", "model"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("b_eq") && out.contains("rho_d = 2 < rho = 3"),
        "{out}"
    );
    assert!(
        err.contains("ngpc-integral") && err.contains("remove it"),
        "{err}"
    );
    // Each integral form's row has "-" under b_hat and its number under b_eq; an observer's
    // the reverse.
    let mut seen = 0;
    for line in out.lines().filter(|l| l.starts_with("model ")) {
        let cols: Vec<&str> = line.split_whitespace().collect();
        let (b_hat, b_eq) = (cols[cols.len() - 3], cols[cols.len() - 1]);
        let integral = ["ngpc-integral", "pi-predictive", "pid-predictive"]
            .iter()
            .any(|k| cols[1].starts_with(k));
        let observer = cols[1].starts_with("ngpc-observer");
        if integral {
            assert!(b_hat == "-" && b_eq.parse::<f64>().is_ok(), "{line}");
            seen += 1;
        } else if observer {
            assert!(b_eq == "-" && b_hat.parse::<f64>().is_ok(), "{line}");
            seen += 1;
        }
    }
    assert!(seen >= 1, "{out}");
}

#[test]
fn messages_come_from_the_users_model() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut cases = 0;
    // 1. G2 = −1000 (the disturbance enters against a 1 g mass): p0 = 20 is refused, and the
    //    p0 it suggests has G2's sign, and runs.
    let model = "states = [\"x\", \"v\"]\nparams = { m = 0.001 }\nf = [\"v\", \"-x/m\"]\n\
        g = [\"0\", \"1/m\"]\nh = \"x\"\ndisturbance = [\"0\", \"-1/m\"]";
    let reference = "kind = \"step\"\ninitial_m = 0.0\namplitude_m = 0.01\ntime_s = 0.0";
    let ctrl =
        |p0: &str| format!("kind = \"ngpc-observer\"\norder = 3\nhorizon_s = 1.0\np0 = {p0}");
    let file = write(d, "g2", model, &ctrl("20.0"), reference);
    let (code, _, err) = ngpc_in(d, &["run", &file, "--no-save"]);
    assert_eq!(code, 2, "{err}");
    let example: f64 = err
        .split("e.g. p0 = ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .unwrap_or_else(|| panic!("no example in {err}"))
        .parse()
        .unwrap();
    assert!(
        example < 0.0,
        "the example {example} has not G2's sign: {err}"
    );
    let file = write(d, "g2", model, &ctrl(&example.to_string()), reference);
    let (code, _, err) = ngpc_in(d, &["run", &file, "--no-save"]);
    assert_eq!(code, 0, "the suggested p0 = {example} is refused: {err}");
    cases += 1;
    // 2. An output in rad takes its reference in rad; a key in another unit is named, with
    //    the keys allowed.
    let model = "states = [\"q\", \"w\"]\nf = [\"w\", \"-q\"]\ng = [\"0\", \"1\"]\nh = \"q\"\n\
        units = { q = \"rad\", w = \"rad/s\" }";
    let ngpc = "kind = \"ngpc\"\norder = 3\nhorizon_s = 1.0";
    let file = write(
        d,
        "rad",
        model,
        ngpc,
        "kind = \"step\"\namplitude_rad = 0.5",
    );
    let (code, text, row) = run_summary(d, &file);
    assert_eq!(code, 0, "{text}");
    let q = row["final_output"].as_f64().unwrap();
    assert!((q - 0.5).abs() < 1e-6, "ends at {q} rad");
    let file = write(
        d,
        "deg",
        model,
        ngpc,
        "kind = \"step\"\namplitude_deg = 30.0",
    );
    let (code, _, err) = ngpc_in(d, &["run", &file, "--no-save"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("reference.amplitude_deg") && err.contains("`amplitude_m` or `amplitude_rad`"),
        "{err}"
    );
    cases += 1;
    // 3. tune: no control order meets a 0.001 % overshoot bound: said so, with the least.
    let file = crate::common::scenario_copy(d, "default", &[]);
    let (code, _, err) = ngpc_in(
        d,
        &[
            "tune",
            "--scenario",
            &file,
            "--settling-s",
            "1",
            "--overshoot-max",
            "0.001",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("no control order") && err.contains("least overshoot"),
        "{err}"
    );
    assert!(!err.contains("is tuned by (r, T)"), "{err}");
    cases += 1;
    assert_eq!(cases, 3);
}

/// A formula model whose output is not its first state is refused for a run at the line of its
/// `h`, read from the key's own place in the file (here two lines lower than in the shipped
/// file, after a comment about `h`).
#[test]
fn an_output_that_is_not_the_first_state_is_refused_at_the_line_of_h() {
    let dir = tempfile::tempdir().unwrap();
    let text = crate::common::scenario_text(
        "formula-duffing",
        &[
            ("h = \"x\"", "h = \"v\""),
            (
                "[model]",
                "[model]\n# h is the output below\n# h = \"x\" would run",
            ),
        ],
    );
    let line = 1 + text
        .lines()
        .position(|l| l.starts_with("h = \"v\""))
        .unwrap();
    std::fs::write(dir.path().join("h.toml"), &text).unwrap();
    let (code, _, err) = ngpc_in(dir.path(), &["run", "h.toml", "--no-save"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!("h.toml:{line}: `model.h`")),
        "line {line}: {err}"
    );
    assert!(err.contains("the output is the first state"), "{err}");
}
