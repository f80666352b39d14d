//! `--set KEY=VALUE` on the commands that read a scenario, and `ngpc scenario`: an override is
//! the same as editing a copy of the file (bit for bit), the URDF still resolves from the
//! original file's folder, bad keys and values are refused naming the `--set` argument, and the
//! printed scenario runs to the same bytes as the one it was printed from.

use std::path::{Path, PathBuf};

use crate::common::{ngpc_in, ngpc_ok, root};

/// `dir/scenarios/coulomb-friction.toml` (a 2 s copy of the shipped one, its URDF
/// `../slider.urdf` beside `scenarios/`, as in the repository): its path.
fn layout(dir: &Path) -> PathBuf {
    let scenarios = dir.join("scenarios");
    std::fs::create_dir_all(&scenarios).unwrap();
    std::fs::copy(root().join("models/slider.urdf"), dir.join("slider.urdf")).unwrap();
    let text = std::fs::read_to_string(root().join("models/scenarios/coulomb-friction.toml"))
        .unwrap()
        .replace("duration_s = 10.0", "duration_s = 2.0");
    let p = scenarios.join("coulomb-friction.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The CSV bytes of `ngpc run SCENARIO ARGS --plant engine --plant model`, run in `cwd`.
fn csv_of(cwd: &Path, scenario: &str, args: &[&str], out: &Path) -> Vec<u8> {
    let o = out.display().to_string();
    let mut a = vec![
        "run",
        scenario,
        "--plant",
        "engine",
        "--plant",
        "model",
        "--no-save",
        "--csv",
        &o,
    ];
    a.extend_from_slice(args);
    ngpc_ok(cwd, &a);
    std::fs::read(out).unwrap()
}

#[test]
fn a_set_equals_an_edited_copy_bit_for_bit_and_its_urdf_resolves_from_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let original = layout(d);
    // The edited copy beside the original (so its `../slider.urdf` resolves alike).
    let text = std::fs::read_to_string(&original).unwrap();
    let edited = original.with_file_name("edited.toml");
    std::fs::write(
        &edited,
        text.replace("coulomb_n = 0.2", "coulomb_n = 0.3")
            .replace("horizon_s = 1.0", "horizon_s = 0.8"),
    )
    .unwrap();
    // Run from another folder: the URDF is found from the scenario's, not the current one.
    let elsewhere = tempfile::tempdir().unwrap();
    let cwd = elsewhere.path();
    let sets = [
        "--set",
        "plant.coulomb_n=0.3",
        "--set",
        "controller.horizon_s=0.8",
    ];
    let a = csv_of(cwd, original.to_str().unwrap(), &sets, &d.join("a.csv"));
    let b = csv_of(cwd, edited.to_str().unwrap(), &[], &d.join("b.csv"));
    assert!(a == b, "--set and the edited copy differ");
    let plain = csv_of(cwd, original.to_str().unwrap(), &[], &d.join("c.csv"));
    assert!(a != plain, "the override changed nothing");
    // The header lists the overrides.
    let (code, out, err) = ngpc_in(
        cwd,
        &[
            "run",
            original.to_str().unwrap(),
            "--no-save",
            "--duration",
            "0.01",
            "--set",
            "plant.coulomb_n=0.3",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("set:     plant.coulomb_n = 0.3"), "{out}");
    assert!(out.contains("friction 0.3 N"), "{out}");
}

#[test]
fn a_bad_set_is_one_error_naming_it_and_what_is_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let s = layout(dir.path());
    let s = s.to_str().unwrap();
    for (cmd, set, needles) in [
        (
            "run",
            "plant.coulumb_n=0.3",
            &[
                "--set plant.coulumb_n=0.3",
                "unknown field `coulumb_n`",
                "`coulomb_n`",
            ][..],
        ),
        (
            "compare",
            "plant.coulomb_n=-1",
            &[
                "--set plant.coulomb_n=-1",
                "coulomb-friction.toml",
                "must be >= 0",
            ][..],
        ),
        (
            "run",
            "plant.coulomb_n=0:1:3",
            &["--set plant.coulomb_n=0:1:3", "one value", "ngpc sweep"][..],
        ),
        (
            "model",
            "controller[nope].p0=3",
            &[
                "--set controller[nope].p0=3",
                "no controller labelled `nope`",
            ][..],
        ),
        (
            "analyze",
            "coulomb_n=1",
            &["--set coulomb_n=1", "dotted"][..],
        ),
        (
            "scenario",
            "timing.duration_s=\"long\"",
            &[
                "--set timing.duration_s=\"long\"",
                "line 36",
                "expected f64",
            ][..],
        ),
    ] {
        let (code, out, err) = ngpc_in(dir.path(), &[cmd, s, "--set", set, "--no-save"]);
        // `--no-save` is `run`'s and `compare`'s only: the others are asked without it.
        let (code, out, err) = if code == 2 && err.contains("unexpected argument '--no-save'") {
            ngpc_in(dir.path(), &[cmd, s, "--set", set])
        } else {
            (code, out, err)
        };
        assert_eq!(code, 2, "{cmd} --set {set}: {out}{err}");
        // One error (toml's type errors quote the line under it, as for a file as written).
        assert_eq!(
            err.lines().filter(|l| l.starts_with("error")).count(),
            1,
            "{cmd} --set {set}: one error: {err}"
        );
        for n in needles {
            assert!(err.contains(n), "{cmd} --set {set}: `{n}` missing: {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
    }
    // `check --set` goes with --bless only.
    let (code, _, err) = ngpc_in(
        dir.path(),
        &["check", "--baseline", "bl", "--set", "plant.coulomb_n=1"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--bless"), "{err}");
}

#[test]
fn the_printed_scenario_runs_to_the_same_bytes_from_stdout_or_out() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    layout(d);
    let sets = ["--set", "plant.coulomb_n=0.3"];
    // Printed to stdout in `d`: the URDF relative to `d`; saved there, it runs.
    let mut args = vec!["scenario", "scenarios/coulomb-friction.toml"];
    args.extend_from_slice(&sets);
    let printed = ngpc_ok(d, &args);
    let abs = d.canonicalize().unwrap().display().to_string();
    assert!(
        !printed.contains(&abs) && !printed.contains(&d.display().to_string()),
        "an absolute path: {printed}"
    );
    assert!(printed.contains("urdf = \"slider.urdf\""), "{printed}");
    for filled in [
        "solver_iterations = 1",
        "model_loop = \"sampled\"",
        "seed = 0",
    ] {
        assert!(
            printed.contains(filled),
            "`{filled}` not filled in: {printed}"
        );
    }
    std::fs::write(d.join("printed.toml"), &printed).unwrap();
    let want = csv_of(
        d,
        "scenarios/coulomb-friction.toml",
        &sets,
        &d.join("a.csv"),
    );
    let got = csv_of(d, "printed.toml", &[], &d.join("b.csv"));
    assert!(want == got, "the printed scenario runs otherwise");
    // With --out FILE: the URDF relative to FILE's folder, run from yet another folder.
    std::fs::create_dir(d.join("deep")).unwrap();
    let mut args = vec![
        "scenario",
        "scenarios/coulomb-friction.toml",
        "--out",
        "deep/mine.toml",
    ];
    args.extend_from_slice(&sets);
    let said = ngpc_ok(d, &args);
    assert_eq!(said, "scenario: deep/mine.toml\n");
    let written = std::fs::read_to_string(d.join("deep/mine.toml")).unwrap();
    assert!(written.contains("urdf = \"../slider.urdf\""), "{written}");
    let elsewhere = tempfile::tempdir().unwrap();
    let mine = d.join("deep/mine.toml");
    let got = csv_of(
        elsewhere.path(),
        mine.to_str().unwrap(),
        &[],
        &d.join("c.csv"),
    );
    assert!(want == got, "the written scenario runs otherwise");
    // It refuses to write over the scenario it reads.
    let (code, _, err) = ngpc_in(
        d,
        &[
            "scenario",
            "scenarios/coulomb-friction.toml",
            "--out",
            "scenarios/coulomb-friction.toml",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("must not overwrite an input"), "{err}");
}
