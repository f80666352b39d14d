//! `ngpc sweep` and `ngpc sweep merge` keep `ngpc run`'s promise under hostile use, each class
//! driven through the binary: outputs planned before any work (never over an input, all or
//! none, one sweep per recordings folder), a merge that proves it rebuilt the whole sweep or
//! refuses, messages that quote the user's own lines, and interrupts heard at once.

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::common::{
    ngpc_cmd, ngpc_in as ngpc, partial_files, scenario_copy, short_scenario, signal, stderr_of,
    walk,
};

/// A short default scenario in `dir` and the sweep arguments of a 4-variant model-plant sweep.
fn small_sweep(dir: &Path) -> Vec<String> {
    let sc = short_scenario(dir, "default", 0.5);
    [
        "sweep",
        &sc,
        "--set",
        "plant.coulomb_n=0,0.1,0.2,0.3",
        "--plant",
        "model",
    ]
    .map(String::from)
    .to_vec()
}

fn run(dir: &Path, base: &[String], extra: &[&str]) -> (i32, String) {
    let mut args: Vec<&str> = base.iter().map(String::as_str).collect();
    args.extend(extra);
    let (code, _, err) = ngpc(dir, &args);
    (code, err)
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = walk(dir)
        .iter()
        .map(|p| p.strip_prefix(dir).unwrap().display().to_string())
        .collect();
    v.sort();
    v
}

#[test]
fn sweep_outputs_are_planned_before_any_work_and_never_overwrite_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = small_sweep(d);
    let scenario = base[1].clone();
    let urdf = d.join("slider.urdf");
    std::fs::copy(crate::common::root().join("models/slider.urdf"), &urdf).unwrap();
    let local = scenario_copy(d, "model-error", &[]);
    let text = std::fs::read_to_string(&local).unwrap();
    let local_urdf = text.replace(
        &text[text.find("urdf = ").unwrap()..]
            .lines()
            .next()
            .unwrap()
            .to_owned(),
        "urdf = \"slider.urdf\"",
    );
    std::fs::write(&local, local_urdf).unwrap();
    std::fs::create_dir(d.join("folder")).unwrap();
    std::fs::create_dir(d.join("mine")).unwrap();
    std::fs::write(d.join("mine/notes.txt"), "keep me").unwrap();
    let before = |p: &str| std::fs::read(d.join(p)).unwrap();
    let (sc0, urdf0, notes0) = (
        std::fs::read(&scenario).unwrap(),
        before("slider.urdf"),
        before("mine/notes.txt"),
    );
    let local_args: Vec<String> = [
        "sweep",
        &local,
        "--set",
        "plant.scale=0.9,1",
        "--plant",
        "model",
    ]
    .map(String::from)
    .to_vec();
    // (arguments, what the one message must say); each is exit 2 with nothing written.
    let cases: Vec<(&Vec<String>, Vec<&str>, &str)> = vec![
        (&base, vec!["--csv", &scenario], "is the scenario"),
        (&local_args, vec!["--json", "slider.urdf"], "is the URDF"),
        (
            &base,
            vec!["--csv", "x.csv", "--json", "x.csv"],
            "are the same file",
        ),
        (
            &base,
            vec!["--record", "rd", "--csv", "rd/default-v0.rrd"],
            "is inside it",
        ),
        (
            &base,
            vec!["--csv", "folder/"],
            "--csv folder/: is a folder",
        ),
        (
            &base,
            vec!["--csv", "ok.csv", "--json", "folder"],
            "--json folder: is a folder",
        ),
        (
            &base,
            vec!["--csv", "folder", "--record", "recs"],
            "--csv folder: is a folder",
        ),
        (
            &base,
            vec!["--record", "mine"],
            "holds `notes.txt`, which no sweep wrote",
        ),
        (&base, vec!["--record", "default.toml"], "not a folder"),
        (
            &base,
            vec!["--set", "plant.coulomb_n=0.5"],
            "both set one key",
        ),
    ];
    let n = cases.len();
    for (args, extra, says) in cases {
        let t = Instant::now();
        let (code, err) = run(d, args, &extra);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(
            err.contains(says) && err.lines().count() == 1,
            "{extra:?}: {err}"
        );
        assert!(t.elapsed() < Duration::from_secs(60), "{extra:?}");
        for out in ["x.csv", "ok.csv", "rd", "recs"] {
            assert!(!d.join(out).exists(), "{extra:?} left {out}");
        }
        assert!(partial_files(d).is_empty(), "{extra:?}: {:?}", files(d));
    }
    assert_eq!(std::fs::read(&scenario).unwrap(), sc0);
    assert_eq!(before("slider.urdf"), urdf0);
    assert_eq!(before("mine/notes.txt"), notes0);
    assert!(n >= 10);
}

#[test]
fn a_sweep_that_cannot_write_one_output_leaves_none() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = small_sweep(d);
    let (code, err) = run(
        d,
        &base,
        &["--csv", "/dev/full", "--json", "s.json", "--record", "recs"],
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("/dev/full: cannot write"), "{err}");
    assert!(
        !d.join("s.json").exists() && !d.join("recs").exists(),
        "{:?}",
        files(d)
    );
    assert!(partial_files(d).is_empty(), "{:?}", files(d));
}

#[test]
fn a_recordings_folder_holds_one_sweep_whole_even_when_two_write_it_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = short_scenario(d, "default", 0.5);
    let sweep = |values: &str| {
        ngpc_cmd(d)
            .args([
                "sweep", &sc, "--set", values, "--plant", "model", "--record", "recs",
            ])
            .args(["--threads", "1"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    for round in 0..3 {
        let mut a = sweep("plant.coulomb_n=0,0.1,0.2");
        let mut b = sweep("plant.coulomb_n=0.05,0.15,0.25,0.35,0.45");
        for c in [&mut a, &mut b] {
            let s = c.wait().unwrap();
            assert!(s.success(), "round {round}: {}", stderr_of(c));
        }
        let mut names = files(&d.join("recs"));
        // Each variant's recording has its run CSV beside it.
        let csvs = names.iter().filter(|n| n.ends_with(".csv")).count();
        names.retain(|n| !n.ends_with(".csv"));
        assert_eq!(csvs + 1, names.len(), "round {round}: {names:?}");
        let marker = std::fs::read_to_string(d.join("recs/.ngpc-sweep")).unwrap();
        let want = if marker.contains("0,0.1,0.2\n") { 3 } else { 5 };
        assert_eq!(names.len(), want + 1, "round {round}: {names:?}\n{marker}");
        assert!(partial_files(d).is_empty(), "{:?}", files(d));
    }
    // A later sweep replaces the folder whole: no recording of the five-variant sweep is left.
    let (code, err) = run(
        d,
        &[
            "sweep".into(),
            sc.clone(),
            "--set".into(),
            "plant.coulomb_n=0".into(),
        ],
        &["--plant", "model", "--record", "recs"],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        files(&d.join("recs")),
        [".ngpc-sweep", "default-v0.csv", "default-v0.rrd"]
    );
}

/// Shards 1/2 and 2/2 of the small sweep, and the whole sweep's CSV, in `d`.
fn shards(d: &Path) -> (Vec<String>, String) {
    let base = small_sweep(d);
    for k in 1..=2 {
        let (code, err) = run(
            d,
            &base,
            &["--shard", &format!("{k}/2"), "--csv", &format!("p{k}.csv")],
        );
        assert_eq!(code, 0, "{err}");
    }
    let (code, err) = run(d, &base, &["--csv", "whole.csv"]);
    assert_eq!(code, 0, "{err}");
    let whole = std::fs::read_to_string(d.join("whole.csv")).unwrap();
    (base, whole)
}

/// A copy of shard `from` with `edit` applied to its text, as `name`.
fn edited(d: &Path, from: &str, name: &str, edit: impl Fn(String) -> String) -> String {
    let text = std::fs::read_to_string(d.join(from)).unwrap();
    std::fs::write(d.join(name), edit(text)).unwrap();
    name.to_owned()
}

/// Shards that must not merge, beside the good ones in `d`: of other sweeps, cut, edited,
/// too big or endless.
fn hostile_shards(d: &Path, base: &[String]) {
    // A shard of another sweep: other values, other plants.
    let mut other = base.to_vec();
    other[3] = "plant.coulomb_n=0,0.1,0.2,0.4".into();
    run(d, &other, &["--shard", "2/2", "--csv", "values.csv"]);
    let (code, err) = run(
        d,
        &base[..4],
        &[
            "--plant",
            "engine",
            "--plant",
            "model",
            "--shard",
            "2/2",
            "--csv",
            "plants.csv",
        ],
    );
    assert_eq!(code, 0, "{err}");
    edited(d, "p2.csv", "cut.csv", |t| t[..t.len() - 3].to_owned());
    edited(d, "p2.csv", "header.csv", |t| {
        t.lines().take(2).map(|l| l.to_owned() + "\n").collect()
    });
    edited(d, "p2.csv", "status.csv", |t| {
        t.replacen(",ok,", ",okay,", 1)
    });
    edited(d, "p2.csv", "int.csv", |t| {
        t.replacen(",ok,", ",interrupted,", 1)
    });
    edited(d, "p2.csv", "index.csv", |t| {
        let mut l: Vec<String> = t.lines().map(str::to_owned).collect();
        l[2] = l[2].replacen("1,", "9,", 1);
        l.join("\n") + "\n"
    });
    edited(d, "p2.csv", "metric.csv", |t| {
        let mut l: Vec<String> = t.lines().map(str::to_owned).collect();
        let cells: Vec<&str> = l[2].split(',').collect();
        let mut c: Vec<String> = cells.iter().map(|s| s.to_string()).collect();
        // The last metric: the scenario's name and units follow it.
        let last = c.len() - 1 - ngpc_testbed::output::csv::SWEEP_TAIL.len();
        c[last] = "fast".into();
        l[2] = c.join(",");
        l.join("\n") + "\n"
    });
    edited(d, "p2.csv", "short.csv", |t| {
        let mut l: Vec<String> = t.lines().map(str::to_owned).collect();
        let k = l[2].rfind(',').unwrap();
        l[2].truncate(k);
        l.join("\n") + "\n"
    });
    edited(d, "p2.csv", "extra.csv", |t| {
        let last = t.lines().last().unwrap().to_owned();
        format!("{t}{last}\n")
    });
    // Inputs that never end or are too big: read within their limits, refused.
    let sparse = std::fs::File::create(d.join("sparse.csv")).unwrap();
    sparse.set_len((1 << 30) + 1).unwrap();
}

#[test]
fn merge_proves_it_rebuilt_the_whole_sweep_or_refuses() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (base, whole) = shards(d);
    // The good merge first: the whole sweep, byte for byte, and the shards left as they were.
    let p1 = std::fs::read(d.join("p1.csv")).unwrap();
    let (code, _, err) = ngpc(d, &["sweep", "merge", "p1.csv", "p2.csv", "--csv", "m.csv"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(d.join("m.csv")).unwrap(), whole);
    hostile_shards(d, &base);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec![], "no shard files given"),
        (vec!["p1.csv", "p1.csv"], "given twice"),
        (vec!["p1.csv", "p2.csv", "p2.csv"], "given twice"),
        (vec!["p1.csv"], "shard 2/2 missing"),
        (vec!["p2.csv"], "shard 1/2 missing"),
        (vec!["p1.csv", "values.csv"], "a shard of another sweep"),
        (vec!["p1.csv", "plants.csv"], "a shard of another sweep"),
        (vec!["p1.csv", "cut.csv"], "cut mid-row"),
        (vec!["p1.csv", "header.csv"], "ends before variant 1's rows"),
        (
            vec!["p1.csv", "status.csv"],
            "status `okay`; a row's status is one of ok, diverged, failed",
        ),
        (vec!["p1.csv", "int.csv"], "the shard was interrupted"),
        (
            vec!["p1.csv", "index.csv"],
            "variant `9` where variant 1's row is due",
        ),
        (vec!["p1.csv", "metric.csv"], "`fast` in column"),
        (vec!["p1.csv", "short.csv"], "cells, the header has"),
        (
            vec!["p1.csv", "extra.csv"],
            "a row after the shard's last variant",
        ),
        (vec!["p1.csv", "whole.csv"], "not a shard"),
        (vec!["p1.csv", "sparse.csv"], "a CSV may have at most"),
        (vec!["p1.csv", "/dev/zero"], "a record of more than"),
        (
            vec!["p1.csv", "p2.csv", "--csv", "p1.csv"],
            "an output must not overwrite an input",
        ),
    ];
    // The flags of a sweep that runs, each refused by a merge.
    let mut cases = cases;
    let flags = [
        ("--set", "plant.x=1"),
        ("--plant", "model"),
        ("--shard", "1/2"),
        ("--json", "m.json"),
        ("--record", "r"),
        ("--threads", "1"),
        ("--monte-carlo", "2"),
    ];
    let says: Vec<String> = flags
        .iter()
        .map(|(f, _)| format!("{f} is for the sweep"))
        .collect();
    for ((flag, value), says) in flags.iter().zip(&says) {
        cases.push((vec!["p1.csv", "p2.csv", flag, value], says));
    }
    assert_eq!(cases.len(), 26);
    for (files_, says) in cases {
        let mut args = vec!["sweep", "merge"];
        args.extend(&files_);
        if !files_.contains(&"--csv") {
            args.extend(["--csv", "out.csv"]);
        }
        let (code, _, err) = ngpc(d, &args);
        assert_eq!(code, 2, "{files_:?}: {err}");
        assert!(
            err.contains(says) && err.lines().count() == 1,
            "{files_:?}: {err}"
        );
        assert!(!d.join("out.csv").exists(), "{files_:?}");
    }
    assert_eq!(std::fs::read(d.join("p1.csv")).unwrap(), p1);
    assert!(partial_files(d).is_empty());
}

#[test]
fn a_variant_s_error_quotes_the_user_s_own_line_and_names_the_set_argument() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scenario_copy(d, "default", &[]);
    let text = std::fs::read_to_string(&sc).unwrap();
    let line_of = |needle: &str| text.lines().position(|l| l.starts_with(needle)).unwrap() + 1;
    let cases = [
        // A key the file lacks: its table's line.
        (
            "plant.nope=1",
            format!(
                "--set plant.nope=1: {sc}: line {}: unknown field `nope`",
                line_of("[plant]")
            ),
        ),
        // A key it has: its own line.
        (
            "model.mass_kg=1,-1",
            format!(
                "--set model.mass_kg=1,-1: {sc}:{}: `model.mass_kg` = -1",
                line_of("mass_kg")
            ),
        ),
        (
            "plant.coulomb_n=-1",
            format!("--set plant.coulomb_n=-1: {sc}:{}", line_of("coulomb_n")),
        ),
        (
            "controller.horizon_s=-2",
            format!(
                "--set controller.horizon_s=-2: {sc}:{}",
                line_of("horizon_s")
            ),
        ),
    ];
    for (set, says) in &cases {
        let (code, _, err) = ngpc(d, &["sweep", &sc, "--set", set, "--plant", "model"]);
        assert_eq!(code, 2, "{set}: {err}");
        assert!(err.contains(says.as_str()), "{set}: {err}\nwant: {says}");
    }
}

/// Starts `ngpc sweep` in `d` with `args`, waits until `ready`, sends SIGTERM and waits for
/// the exit (failing if it takes a minute); the exit code and stderr.
fn sigterm_when(d: &Path, args: &[&str], ready: impl Fn() -> bool) -> (Option<i32>, String) {
    let mut child = ngpc_cmd(d)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    crate::common::wait_until(&mut child, "the sweep under way", ready);
    signal(&child, libc::SIGTERM);
    let sent = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(sent.elapsed() < Duration::from_secs(60), "deaf to SIGTERM");
        std::thread::sleep(Duration::from_millis(10));
    };
    (status.code(), stderr_of(&mut child))
}

#[test]
fn a_million_variant_sweep_hears_sigterm_while_it_checks_and_while_it_runs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = short_scenario(d, "default", 0.2);
    // A million variants: the signal comes while they are being checked.
    let million = [
        "sweep",
        &sc,
        "--set",
        "plant.coulomb_n=0:0.5:1000",
        "--set",
        "controller.horizon_s=0.5:2:1000",
        "--plant",
        "model",
        "--csv",
        "s.csv",
    ];
    let start = Instant::now();
    let (code, err) = sigterm_when(d, &million, || start.elapsed() > Duration::from_secs(1));
    assert_eq!(code, Some(143), "{err}");
    assert!(
        err.contains("before any variant ran: nothing written"),
        "{err}"
    );
    assert!(!d.join("s.csv").exists() && partial_files(d).is_empty());
    // Two thousand: the signal comes once rows are being written.
    let some = [
        "sweep",
        &sc,
        "--set",
        "plant.coulomb_n=0:0.5:2000",
        "--plant",
        "model",
        "--csv",
        "s.csv",
    ];
    let (code, err) = sigterm_when(d, &some, || crate::common::grown(d, ".s.csv", 2000));
    assert_eq!(code, Some(143), "{err}");
    let rows = std::fs::read_to_string(d.join("s.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(rows > 0 && rows < 2000, "{rows}");
    assert!(
        err.contains(&format!("{rows} of 2000 variants started")),
        "{err}"
    );
    assert!(partial_files(d).is_empty());
}
