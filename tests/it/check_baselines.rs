//! `ngpc check`: the shipped baselines hold, and a perturbed one fails with exit 1 naming the
//! metric that moved.

use crate::common::{ngpc_in, root};

fn ngpc(args: &[&str]) -> (i32, String, String) {
    ngpc_in(&root(), args)
}

#[test]
fn the_shipped_baselines_hold_and_a_perturbed_one_fails_naming_the_metric() {
    let (code, out, err) = ngpc(&[
        "check",
        "models/scenarios/default.toml",
        "models/scenarios/damper.toml",
        "--baseline",
        "models/baselines",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert_eq!(out.matches("ok ").count(), 2, "{out}");
    // Perturb one metric of a copy of a baseline by 1e-3 (far beyond 1e-12 + 1e-6·|x|).
    let dir = tempfile::tempdir().unwrap();
    let bump = |b: &mut serde_json::Value| {
        let v = b["runs"][0]["metrics"]["final_output"].as_f64().unwrap();
        b["runs"][0]["metrics"]["final_output"] = (v + 1e-3).into();
    };
    edited_baseline(dir.path(), bump);
    let (code, out, err) = ngpc(&["check", "--baseline", dir.path().to_str().unwrap()]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        out.contains("MOVED") && out.contains("final_output"),
        "{out}"
    );
    assert!(err.contains("1 metric(s) moved"), "{err}");
    // A wider tolerance in the file lets it hold.
    edited_baseline(dir.path(), |b| {
        bump(b);
        b["tolerances"]["final_output"]["abs"] = 2e-3.into();
    });
    let (code, out, err) = ngpc(&["check", "--baseline", dir.path().to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
}

/// A copy of the default scenario's baseline, its scenario file absolute, edited by `edit`,
/// written to `dir`.
fn edited_baseline(dir: &std::path::Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let root = root();
    let mut b: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("models/baselines/default.json")).unwrap(),
    )
    .unwrap();
    b["scenario_file"] = root
        .join("models/scenarios/default.toml")
        .display()
        .to_string()
        .into();
    edit(&mut b);
    std::fs::write(dir.join("default.json"), b.to_string()).unwrap();
}

#[test]
fn a_metric_missing_from_the_baseline_or_unknown_to_the_run_is_a_move() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    // The run produces `iae`; the baseline no longer has it.
    edited_baseline(dir.path(), |b| {
        b["runs"][0]["metrics"]
            .as_object_mut()
            .unwrap()
            .remove("iae");
    });
    let (code, out, err) = ngpc(&["check", "--baseline", d]);
    assert_eq!(code, 1, "{out}{err}");
    let line = out
        .lines()
        .find(|l| l.contains(" iae "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains("absent"), "{line}");
    // The baseline has a metric no run produces.
    edited_baseline(dir.path(), |b| {
        b["runs"][0]["metrics"]["made_up_metric"] = 1.0.into();
    });
    let (code, out, err) = ngpc(&["check", "--baseline", d]);
    assert_eq!(code, 1, "{out}{err}");
    let line = out
        .lines()
        .find(|l| l.contains("made_up_metric"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains("absent"), "{line}");
}

#[test]
fn unknown_or_negative_tolerances_are_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    edited_baseline(dir.path(), |b| {
        b["tolerances"]["final_outptu"] = serde_json::json!({"abs": 1e-12, "rel": 1e-6});
    });
    let (code, _, err) = ngpc(&["check", "--baseline", d]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("tolerances.final_outptu: not a metric") && err.contains("final_output"),
        "{err}"
    );
    edited_baseline(dir.path(), |b| {
        b["tolerances"]["iae"]["rel"] = (-1.0).into();
    });
    let (code, _, err) = ngpc(&["check", "--baseline", d]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("tolerances.iae.rel = -1: must be finite and >= 0"),
        "{err}"
    );
    // --bless refuses to overwrite such a baseline with the defaults.
    let scenario = root().join("models/scenarios/default.toml");
    let (code, _, err) = ngpc(&[
        "check",
        scenario.to_str().unwrap(),
        "--baseline",
        d,
        "--bless",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("tolerances.iae.rel"), "{err}");
}
