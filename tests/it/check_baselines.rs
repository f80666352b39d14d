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
    let v = b["runs"][0]["metrics"]["final_output"].as_f64().unwrap();
    b["runs"][0]["metrics"]["final_output"] = (v + 1e-3).into();
    std::fs::write(dir.path().join("default.json"), b.to_string()).unwrap();
    let (code, out, err) = ngpc(&["check", "--baseline", dir.path().to_str().unwrap()]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        out.contains("MOVED") && out.contains("final_output"),
        "{out}"
    );
    assert!(err.contains("1 metric(s) moved"), "{err}");
    // A wider tolerance in the file lets it hold.
    b["tolerances"]["final_output"]["abs"] = 2e-3.into();
    std::fs::write(dir.path().join("default.json"), b.to_string()).unwrap();
    let (code, out, err) = ngpc(&["check", "--baseline", dir.path().to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
}
