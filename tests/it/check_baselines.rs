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

/// The `.json` and `.partial` files in `dir`.
fn written(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json") || n.ends_with(".partial"))
        .collect();
    v.sort();
    v
}

#[test]
fn bless_refuses_a_shared_baseline_or_one_on_an_input_and_writes_all_or_none() {
    use crate::common::{scenario_copy, short_scenario};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (a, b, bl) = (d.join("a"), d.join("b"), d.join("bl"));
    for f in [&a, &b, &bl] {
        std::fs::create_dir(f).unwrap();
    }
    let sa = short_scenario(&a, "default", 0.05);
    let sb = scenario_copy(&b, "default", &[("duration_s = 10.0", "duration_s = 0.06")]);
    let damper = short_scenario(&a, "damper", 0.05);
    let bl_s = bl.to_str().unwrap();
    let bless = |scenarios: &[&str]| {
        let mut args = vec!["check"];
        args.extend_from_slice(scenarios);
        args.extend(["--baseline", bl_s, "--bless"]);
        ngpc(&args)
    };
    // 1: two scenarios named `default` would share bl/default.json.
    let (code, _, err) = bless(&[&sa, &sb]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&sa) && err.contains(&sb) && err.contains("bl/default.json"),
        "{err}"
    );
    // 2: the same scenario twice.
    let (code, _, err) = bless(&[&sa, &damper, &sa]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("named twice"), "{err}");
    // 3: a baseline onto its own scenario (a TOML named default.json in the baseline folder).
    let on_itself = bl.join("default.json");
    std::fs::copy(&sa, &on_itself).unwrap();
    let (code, _, err) = bless(&[on_itself.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("must not overwrite an input"), "{err}");
    assert_eq!(
        std::fs::read(&on_itself).unwrap(),
        std::fs::read(&sa).unwrap()
    );
    std::fs::remove_file(&on_itself).unwrap();
    // 4: a baseline onto the URDF the scenario reads (bl/slider.json, scenario `slider`).
    std::fs::copy(root().join("models/slider.urdf"), bl.join("slider.json")).unwrap();
    let text = std::fs::read_to_string(&sa).unwrap();
    let urdf_line = text.lines().find(|l| l.starts_with("urdf = ")).unwrap();
    let slider = a.join("slider.toml");
    let text = text
        .replace(urdf_line, "urdf = \"../bl/slider.json\"")
        .replace("name = \"default\"", "name = \"slider\"");
    std::fs::write(&slider, text).unwrap();
    let (code, _, err) = bless(&[slider.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a URDF"), "{err}");
    std::fs::remove_file(bl.join("slider.json")).unwrap();
    // 5–7: the second baseline a folder, unreadable, or its scenario broken: refused before
    // any run, and the first not written either.
    let broken = a.join("broken.toml");
    std::fs::write(&broken, "[plant\n").unwrap();
    for (second, setup, needle) in [
        (&damper, "folder", "is a folder"),
        (&damper, "bad-tolerance", "tolerances.iae.rel"),
        (&broken.to_str().unwrap().to_owned(), "", "broken.toml"),
    ] {
        let target = bl.join("damper.json");
        match setup {
            "folder" => std::fs::create_dir(&target).unwrap(),
            "bad-tolerance" => {
                let mut v = read_json_file(&root().join("models/baselines/damper.json"));
                v["tolerances"]["iae"]["rel"] = (-1.0).into();
                std::fs::write(&target, v.to_string()).unwrap();
            }
            _ => {}
        }
        let before = written(&bl);
        let (code, out, err) = bless(&[&sa, second]);
        assert_eq!(code, 2, "{setup}: {out}{err}");
        assert!(err.contains(needle), "{setup}: {err}");
        assert_eq!(written(&bl), before, "{setup}: nothing written");
        let _ = std::fs::remove_dir(&target);
        let _ = std::fs::remove_file(&target);
    }
    // The control: both blessed, both there, nothing partial left.
    let (code, out, err) = bless(&[&sa, &damper]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.matches("blessed").count(), 2, "{out}");
    assert_eq!(written(&bl), ["damper.json", "default.json"]);
}

fn read_json_file(p: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn check_refuses_a_baseline_blessed_from_another_file_and_reads_a_bom_but_not_a_huge_one() {
    use crate::common::scenario_copy;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 1: another `default` scenario checked against the shipped default's baseline.
    let other = scenario_copy(d, "default", &[("duration_s = 10.0", "duration_s = 0.06")]);
    let (code, _, err) = ngpc(&[
        "check",
        "models/scenarios/default.toml",
        &other,
        "--baseline",
        "models/baselines",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&other) && err.contains("blessed from"),
        "{err}"
    );
    // 2: a byte-order mark, as a scenario may have one.
    let bl = d.join("bl");
    std::fs::create_dir(&bl).unwrap();
    edited_baseline(&bl, |_| {});
    let p = bl.join("default.json");
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, format!("\u{feff}{text}")).unwrap();
    let (code, out, err) = ngpc(&["check", "--baseline", bl.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.starts_with("ok "), "{out}");
    // 3: more than 1 MiB (whitespace the JSON would allow) is refused, not read whole.
    let mut big = text.clone();
    big.push_str(&" ".repeat(1 << 20));
    std::fs::write(&p, big).unwrap();
    let (code, _, err) = ngpc(&["check", "--baseline", bl.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("at most"), "{err}");
}

/// Spawns `ngpc ARGS` in the crate's folder; its stdout lines gathered as they come.
fn spawn_watched(
    args: &[&str],
) -> (
    std::process::Child,
    std::sync::Arc<std::sync::Mutex<Vec<String>>>,
) {
    use std::io::BufRead as _;
    let mut child = crate::common::ngpc_cmd(&root())
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let lines = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let (out, sink) = (child.stdout.take().unwrap(), lines.clone());
    std::thread::spawn(move || {
        for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
            sink.lock().unwrap().push(l);
        }
    });
    (child, lines)
}

#[test]
fn a_signal_stops_check_and_bless_saying_what_they_kept() {
    use crate::common::{partial_files, short_scenario, signal, stderr_of, wait_until};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let long = short_scenario(d, "damper", 600.0);
    // Check: the shipped default's baseline (checked in a second), then one of 600 s.
    let bl = d.join("bl");
    std::fs::create_dir(&bl).unwrap();
    edited_baseline(&bl, |_| {});
    std::fs::rename(bl.join("default.json"), bl.join("a.json")).unwrap();
    edited_baseline(&bl, |b| b["scenario_file"] = long.clone().into());
    std::fs::rename(bl.join("default.json"), bl.join("b.json")).unwrap();
    let (mut child, lines) = spawn_watched(&["check", "--baseline", bl.to_str().unwrap()]);
    wait_until(&mut child, "the first baseline's line", || {
        !lines.lock().unwrap().is_empty()
    });
    signal(&child, libc::SIGTERM);
    let status = child.wait().unwrap();
    let err = stderr_of(&mut child);
    assert_eq!(status.code(), Some(143), "{err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(
        err.contains("interrupted by SIGTERM: 1 of 2 baselines checked"),
        "{err}"
    );
    assert!(lines.lock().unwrap()[0].starts_with("ok "), "{lines:?}");
    // Bless: a short scenario and the long one; an old baseline of the long one stays as it was.
    let short = short_scenario(d, "default", 0.05);
    let out = d.join("out");
    std::fs::create_dir(&out).unwrap();
    let kept = out.join("damper.json");
    std::fs::copy(root().join("models/baselines/damper.json"), &kept).unwrap();
    let before = std::fs::read(&kept).unwrap();
    let (mut child, _) = spawn_watched(&[
        "check",
        &short,
        &long,
        "--baseline",
        out.to_str().unwrap(),
        "--bless",
    ]);
    wait_until(&mut child, "the baselines planned", || {
        !partial_files(&out).is_empty()
    });
    signal(&child, libc::SIGINT);
    let status = child.wait().unwrap();
    let err = stderr_of(&mut child);
    assert_eq!(status.code(), Some(130), "{err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(
        err.contains("interrupted by SIGINT") && err.contains("of 2 scenarios run, none blessed"),
        "{err}"
    );
    assert_eq!(
        written(&out),
        ["damper.json"],
        "nothing new, nothing partial"
    );
    assert_eq!(
        std::fs::read(&kept).unwrap(),
        before,
        "the old baseline as it was"
    );
}

#[test]
fn a_baseline_blessed_into_a_new_folder_survives_a_move_and_tells_a_changed_scenario() {
    use crate::common::ngpc_in;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The scenario and its URDF in a folder of their own, as a project would keep them.
    let proj = d.join("proj");
    std::fs::create_dir_all(proj.join("scenarios")).unwrap();
    std::fs::copy(root().join("models/slider.urdf"), proj.join("slider.urdf")).unwrap();
    let text = std::fs::read_to_string(root().join("models/scenarios/default.toml"))
        .unwrap()
        .replace("duration_s = 10.0", "duration_s = 0.5");
    std::fs::write(proj.join("scenarios/default.toml"), &text).unwrap();
    // Blessed (with an override) into a folder that does not exist yet, two levels deep.
    let (code, out, err) = ngpc_in(
        &proj,
        &[
            "check",
            "scenarios/default.toml",
            "--baseline",
            "ci/baselines",
            "--bless",
            "--set",
            "plant.coulomb_n=0.3",
        ],
    );
    assert_eq!(code, 0, "{out}{err}");
    let b = read_json_file(&proj.join("ci/baselines/default.json"));
    assert_eq!(b["scenario_file"], "../../scenarios/default.toml", "{b}");
    assert_eq!(b["set"], serde_json::json!(["plant.coulomb_n=0.3"]));
    assert_eq!(b["scenario_hash"].as_str().map(str::len), Some(16), "{b}");
    // The whole project moved elsewhere: the check runs (with the override) and holds.
    let moved = d.join("elsewhere/checkout");
    std::fs::create_dir_all(moved.parent().unwrap()).unwrap();
    std::fs::rename(&proj, &moved).unwrap();
    let bl = moved.join("ci/baselines");
    let (code, out, err) = ngpc(&["check", "--baseline", bl.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.starts_with("ok ") && !out.contains("changed"), "{out}");
    assert!(err.is_empty(), "{err}");
    // A comment added is no change of the scenario.
    std::fs::write(
        moved.join("scenarios/default.toml"),
        format!("# my copy\n{text}\n# the end\n"),
    )
    .unwrap();
    let (code, out, err) = ngpc(&["check", "--baseline", bl.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(!out.contains("changed") && err.is_empty(), "{out}{err}");
    // The scenario edited: the check still compares, says why the numbers moved, and lists the
    // largest moves first with old, new, change and bound, one screen at most.
    std::fs::write(
        moved.join("scenarios/default.toml"),
        text.replace("duration_s = 0.5", "duration_s = 0.6"),
    )
    .unwrap();
    let (code, out, err) = ngpc(&["check", "--baseline", bl.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        out.lines()
            .next()
            .unwrap()
            .contains("the scenario changed since it was blessed"),
        "{out}"
    );
    assert!(
        err.contains("the scenario changed since it was blessed"),
        "{err}"
    );
    let table: Vec<&str> = out
        .lines()
        .skip_while(|l| !l.starts_with("scenario "))
        .collect();
    assert!(
        table[0].contains("change") && table[0].contains("bound"),
        "{out}"
    );
    assert!(table.len() <= 22, "at most a screen: {out}");
    // Worst first: each row's |now − baseline| / bound is no larger than the row before's
    // (a row without a numeric bound, a metric that appeared or vanished, counts as infinite).
    // (baseline and now are shown to the digits that tell them apart, too few to recompute the
    // move from; the JSON's values are checked against the bound in the unit tests.)
    let excess = |l: &str| {
        let w: Vec<&str> = l.split_whitespace().collect();
        w[8].parse::<f64>().unwrap_or(f64::INFINITY)
    };
    assert!(table[1].starts_with("(rel change:"), "{out}");
    let rows: Vec<f64> = table[2..]
        .iter()
        .filter(|l| !l.starts_with('…'))
        .map(|l| excess(l))
        .collect();
    assert!(rows.len() >= 2, "{out}");
    assert!(
        rows.windows(2).all(|w| w[0] >= w[1] * 0.9),
        "not largest first ({rows:?}): {out}"
    );
    // The scenario gone: the error names the baseline and its scenario_file.
    std::fs::remove_file(moved.join("scenarios/default.toml")).unwrap();
    let (code, _, err) = ngpc(&["check", "--baseline", bl.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("ci/baselines/default.json")
            && err.contains("scenario_file = \"../../scenarios/default.toml\"")
            && err.contains("--bless"),
        "{err}"
    );
}

#[test]
fn a_missing_baseline_suggests_bless() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let (code, _, err) = ngpc(&["check", "models/scenarios/default.toml", "--baseline", d]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("no baseline for scenario `default`")
            && err.contains(&format!(
                "ngpc check models/scenarios/default.toml --baseline {d} --bless"
            )),
        "{err}"
    );
    let (code, _, err) = ngpc(&["check", "--baseline", d]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("no baselines") && err.contains("--bless"),
        "{err}"
    );
}

/// Copies the files of `from` whose names end in one of `exts` into `to`, folders and all.
fn copy_tree(from: &std::path::Path, to: &std::path::Path, exts: &[&str]) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_tree(&p, &dest, exts);
        } else if exts.iter().any(|x| p.extension().is_some_and(|e| e == *x)) {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

#[test]
fn the_shipped_baselines_copied_to_another_place_still_hold() {
    // Another checkout: models/ (scenarios, URDFs, baselines) copied into a temporary folder,
    // checked from a third folder; nothing refers back to this repository.
    let dir = tempfile::tempdir().unwrap();
    let models = dir.path().join("checkout/models");
    copy_tree(&root().join("models"), &models, &["json", "toml", "urdf"]);
    let cwd = tempfile::tempdir().unwrap();
    let bl = models.join("baselines");
    for name in ["default", "coulomb-friction"] {
        let b = read_json_file(&bl.join(format!("{name}.json")));
        let file = b["scenario_file"].as_str().unwrap();
        assert_eq!(
            file,
            format!("../scenarios/{name}.toml"),
            "not relative: {b}"
        );
        assert!(b["scenario_hash"].is_string(), "no hash: {b}");
        let sc = models.join(format!("scenarios/{name}.toml"));
        let (code, out, err) = ngpc_in(
            cwd.path(),
            &[
                "check",
                sc.to_str().unwrap(),
                "--baseline",
                bl.to_str().unwrap(),
            ],
        );
        assert_eq!(code, 0, "{name}: {out}{err}");
        assert!(out.starts_with("ok ") && !out.contains("changed"), "{out}");
        assert!(err.is_empty(), "{name}: {err}");
    }
    // The original is gone from the copy's point of view: a baseline pointing into the
    // repository would have been found; this one names its own folder's scenario.
    std::fs::remove_file(models.join("scenarios/default.toml")).unwrap();
    let (code, _, err) = ngpc_in(cwd.path(), &["check", "--baseline", bl.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("default.json") && err.contains("--bless"),
        "{err}"
    );
}
