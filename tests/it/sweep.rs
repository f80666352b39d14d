//! `ngpc sweep`: the grammar, validation of every variant, determinism across thread counts and
//! reruns, Monte Carlo reproducible from the seed, and shards that merge into exactly the whole.
//! The sweeps run short copies of the scenarios: what they test is what a sweep does with its
//! runs, which a second of simulated time shows as well as ten.

use std::path::Path;
use std::process::Stdio;

use ngpc_testbed::study::sweep::{Spec, parse_setting};

use crate::common::{
    grown, ngpc_cmd, ngpc_in as ngpc, read_json, root, scenario_copy, scenario_file,
    short_scenario, signal, stderr_of, wait_until,
};

/// `ngpc sweep SCENARIO --set S…` in `dir` and `extra` after, which must be refused with exit
/// 2; its stderr.
fn refused(dir: &Path, scenario: &str, sets: &[&str], extra: &[&str]) -> String {
    let mut args = vec!["sweep", scenario];
    for s in sets {
        args.extend(["--set", s]);
    }
    args.extend(extra);
    let (code, _, err) = ngpc(dir, &args);
    assert_eq!(code, 2, "{args:?}: {err}");
    err
}

#[test]
fn the_sweep_grammar() {
    let s = parse_setting("plant.coulomb_n=0:1:5").unwrap();
    let Spec::Values(v) = s.spec else { panic!() };
    let xs: Vec<f64> = v.iter().map(|x| x.as_float().unwrap()).collect();
    assert_eq!(xs, [0.0, 0.25, 0.5, 0.75, 1.0]);
    let s = parse_setting("plant.scale=0.8,1,1.2").unwrap();
    assert!(matches!(s.spec, Spec::Values(ref v) if v.len() == 3));
    assert!(matches!(
        parse_setting("plant.mass_kg~normal(1,0.05)").unwrap().spec,
        Spec::Normal {
            mean: 1.0,
            std: 0.05
        }
    ));
    assert!(matches!(
        parse_setting("controller[ngpc].horizon_s~uniform(0.5,2)")
            .unwrap()
            .spec,
        Spec::Uniform {
            low: 0.5,
            high: 2.0
        }
    ));
    for bad in [
        "coulomb_n=1",
        "plant.coulomb_n",
        "plant.x=0:1:0",
        "plant.x=0:1:2.5",
        "plant.x~normal(1)",
        "plant.x~normal(1,-1)",
        "plant.x~uniform(2,1)",
        "plant.x~gamma(1,1)",
    ] {
        let e = parse_setting(bad).unwrap_err().to_string();
        assert!(e.starts_with(&format!("--set {bad}:")), "{bad}: {e}");
    }
}

#[test]
fn a_bad_key_or_value_in_a_variant_is_exit_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let (d, sc) = (dir.path(), scenario_file("default"));
    let err = refused(d, &sc, &["plant.coulomb_n=0.1,-1"], &[]);
    assert!(
        err.contains("variant 1 (plant.coulomb_n=-1)") && err.contains("plant.coulomb_n"),
        "{err}"
    );
    let err = refused(d, &sc, &["plant.colomb_n=0.1"], &[]);
    assert!(err.contains("unknown field `colomb_n`"), "{err}");
    let err = refused(d, &sc, &["controller[nope].p0=3"], &[]);
    assert!(err.contains("no controller labelled `nope`"), "{err}");
}

#[test]
fn shards_merge_into_the_whole_sweep_bit_for_bit_whatever_the_threads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = short_scenario(d, "coulomb-friction", 1.0);
    let base = [
        "sweep",
        sc.as_str(),
        "--set",
        "plant.coulomb_n=0:0.3:4",
        "--set",
        "controller.horizon_s=0.8,1.2",
        "--plant",
        "engine",
        "--plant",
        "model",
    ];
    let run = |extra: &[&str]| {
        let (code, _, err) = ngpc(d, &[&base[..], extra].concat());
        assert_eq!(code, 0, "{extra:?}: {err}");
    };
    run(&["--threads", "1", "--csv", "one.csv", "--json", "one.json"]);
    run(&["--threads", "2", "--csv", "two.csv"]);
    run(&["--threads", "2", "--csv", "again.csv"]);
    for k in 1..=3 {
        run(&[
            "--shard",
            &format!("{k}/3"),
            "--csv",
            &format!("part{k}.csv"),
        ]);
    }
    let merge = ["sweep", "merge", "part2.csv", "part1.csv", "part3.csv"];
    let (code, _, err) = ngpc(d, &[&merge[..], &["--csv", "merged.csv"]].concat());
    assert_eq!(code, 0, "{err}");
    let read = |f: &str| std::fs::read(d.join(f)).unwrap();
    let one = read("one.csv");
    assert_eq!(one, read("two.csv"), "1 and 2 threads");
    assert_eq!(one, read("again.csv"), "reruns");
    assert_eq!(one, read("merged.csv"), "merged shards");
    let text = String::from_utf8(one).unwrap();
    assert_eq!(
        text.lines().count(),
        1 + 8 * 4,
        "8 variants × 2 plants × 2 controllers"
    );
    assert!(
        text.lines()
            .next()
            .unwrap()
            .starts_with("variant,plant.coulomb_n,controller.horizon_s,plant,controller")
    );
    assert_eq!(read_json(&d.join("one.json")).as_array().unwrap().len(), 32);
}

#[test]
fn monte_carlo_is_reproducible_from_the_seed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let draws = |sc: &str, csv: &str| {
        let (code, _, err) = ngpc(
            d,
            &[
                "sweep",
                sc,
                "--set",
                "plant.mass_kg~normal(1,0.05)",
                "--set",
                "plant.coulomb_n~uniform(0.1,0.3)",
                "--monte-carlo",
                "6",
                "--plant",
                "model",
                "--csv",
                csv,
            ],
        );
        assert_eq!(code, 0, "{err}");
        std::fs::read_to_string(d.join(csv)).unwrap()
    };
    let sc = short_scenario(d, "default", 0.5);
    let a = draws(&sc, "a.csv");
    assert_eq!(a, draws(&sc, "b.csv"));
    let masses: Vec<f64> = a
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(masses.len(), 6);
    assert!(
        masses.windows(2).all(|w| w[0] != w[1]),
        "six draws: {masses:?}"
    );
    assert!(masses.iter().all(|m| (m - 1.0).abs() < 0.3));
    // Another scenario seed draws other values.
    let other = std::fs::read_to_string(&sc)
        .unwrap()
        .replacen("seed = 0", "seed = 7", 1);
    std::fs::write(d.join("s7.toml"), other).unwrap();
    assert_ne!(draws("s7.toml", "c.csv"), a);
}

#[test]
fn an_interrupted_sweep_keeps_the_rows_finished_and_runs_no_more_variants() {
    use ngpc_testbed::run::{Interrupt, Status};
    use ngpc_testbed::study::sweep::{Progress, Row, Sweep, run};
    use std::sync::atomic::Ordering;
    let dir = tempfile::tempdir().unwrap();
    let interrupt = Interrupt::manual();
    let sw = Sweep {
        scenario: short_scenario(dir.path(), "coulomb-friction", 1.0).into(),
        settings: vec![parse_setting("plant.coulomb_n=0:0.5:40").unwrap()],
        monte_carlo: 0,
        plants: vec![ngpc_testbed::plant::PlantKind::Model],
        shard: None,
        threads: 1,
        interrupt: Some(interrupt.clone()),
        outputs: Default::default(),
        keep_rows: usize::MAX,
    };
    // The "signal" comes when the second variant has finished.
    let done = std::sync::atomic::AtomicUsize::new(0);
    let out = run(&sw, &|p| {
        if p == Progress::Ran && done.fetch_add(1, Ordering::SeqCst) == 1 {
            interrupt
                .token()
                .store(libc::SIGINT as usize, Ordering::SeqCst);
        }
    })
    .unwrap();
    assert_eq!(out.interrupted, Some(libc::SIGINT));
    // The two variants finished, and at most those the worker had taken when the signal came
    // (it runs at most 4 variants ahead of the rows written; their runs stop at their next
    // tick): 2 controllers each; no variant after them ran.
    assert!((2..=2 + 4).contains(&out.started), "{}", out.started);
    assert_eq!(out.rows.len(), 2 * out.started);
    assert_eq!(out.row_count, out.rows.len());
    assert_eq!(out.variants, 40);
    // Every row of the variants started, in order: those finished `ok` (the first two at
    // least), then those the signal stopped.
    let ok = out
        .rows
        .iter()
        .take_while(|r| r.summary.status == Status::Ok)
        .count();
    assert!(ok >= 4, "{ok}");
    for (k, r) in out.rows.iter().enumerate() {
        assert_eq!(r.variant, k / 2);
        assert_eq!(
            r.summary.metrics.is_some(),
            k < ok || r.summary.status == Status::Interrupted
        );
        if k >= ok {
            assert!(
                matches!(r.summary.status, Status::Interrupted | Status::Skipped),
                "row {k}: {:?}",
                r.summary.status
            );
        }
    }
    // The finished rows are the rows of the whole sweep.
    let whole = run(
        &Sweep {
            interrupt: None,
            ..sw.clone()
        },
        &|_| {},
    )
    .unwrap();
    assert_eq!(
        (whole.row_count, whole.started, whole.interrupted),
        (80, 40, None)
    );
    let row = |r: &Row| {
        let mut v = serde_json::to_value(&r.summary).unwrap();
        v.as_object_mut().unwrap().remove("wall_time_s");
        v
    };
    for k in 0..4 {
        assert_eq!(row(&out.rows[k]), row(&whole.rows[k]));
    }
}

#[test]
fn sigint_to_a_sweep_keeps_the_variants_started_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scenario_copy(d, "coulomb-friction", &[]);
    // The variants' recordings show how far it got: one appears (in the folder the sweep fills
    // before it puts it in place) when its variant is done. On one thread the other 39
    // variants take seconds, time enough for the signal to come first.
    let mut child = ngpc_cmd(d)
        .args([
            "sweep",
            &sc,
            "--set",
            "plant.coulomb_n=0:0.5:40",
            "--csv",
            "s.csv",
            "--json",
            "s.json",
            "--record",
            "recs",
            "--threads",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_until(&mut child, "a finished variant's recording", || {
        grown(d, "coulomb-friction-v", 0)
    });
    signal(&child, libc::SIGINT);
    let status = child.wait().unwrap();
    let err = stderr_of(&mut child);
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted by SIGINT"), "{err}");
    let csv = std::fs::read_to_string(d.join("s.csv")).unwrap();
    let rows: Vec<(usize, &str)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[0].parse().unwrap(), c[5])
        })
        .collect();
    // Two rows (controllers) per variant started, in order from variant 0, none after.
    let started = rows.len() / 2;
    assert!(started > 0 && started < 40, "{started} variants started");
    assert_eq!(rows.len(), 2 * started);
    assert!(rows.iter().enumerate().all(|(k, r)| r.0 == k / 2));
    assert!(
        err.contains(&format!("{started} of 40 variants started"))
            && err.contains(&format!("the {} variants not started", 40 - started)),
        "{err}"
    );
    // Finished rows first, then at most the one variant in flight.
    let ok = rows.iter().filter(|r| r.1 == "ok").count();
    assert!(rows[..ok].iter().all(|r| r.1 == "ok"));
    assert!(
        rows[ok..]
            .iter()
            .all(|r| r.1 == "interrupted" || r.1 == "skipped")
    );
    assert!(rows.len() - ok <= 2, "{rows:?}");
    assert_eq!(
        read_json(&d.join("s.json")).as_array().unwrap().len(),
        rows.len()
    );
    // The folder holds a recording per variant started, and nothing is left half-made.
    let mut recs: Vec<String> = std::fs::read_dir(d.join("recs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    recs.sort();
    // Each variant's run CSV beside its recording.
    let csvs = recs.iter().filter(|n| n.ends_with(".csv")).count();
    recs.retain(|n| !n.ends_with(".csv"));
    assert_eq!(csvs, recs.len() - 1, "{recs:?}");
    assert_eq!(recs.len(), started + 1, "{recs:?}");
    assert!(recs.contains(&".ngpc-sweep".to_owned()), "{recs:?}");
    let partial = std::fs::read_dir(d)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .ends_with(".partial")
        })
        .count();
    assert_eq!(partial, 0);
}

#[test]
fn record_keeps_each_variant_s_recording() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = short_scenario(d, "coulomb-friction", 1.0);
    let (code, _, err) = ngpc(
        d,
        &[
            "sweep",
            &sc,
            "--set",
            "plant.coulomb_n=0,0.2",
            "--plant",
            "model",
            "--record",
            "recs",
        ],
    );
    assert_eq!(code, 0, "{err}");
    for v in 0..2 {
        let p = d.join(format!("recs/coulomb-friction-v{v}.rrd"));
        assert!(
            ngpc_testbed::output::recording::verify(&p).unwrap() > 10,
            "{}",
            p.display()
        );
    }
    // A file where the folder should be is refused before anything runs.
    std::fs::write(d.join("file"), "x").unwrap();
    let err = refused(d, &sc, &["plant.coulomb_n=0"], &["--record", "file"]);
    assert!(err.contains("--record file: not a folder"), "{err}");
}

#[test]
fn a_sweep_with_a_diverged_row_exits_1_and_keeps_every_row() {
    let dir = tempfile::tempdir().unwrap();
    let sc = crate::common::diverging_scenario(dir.path(), 0.5);
    let sc = sc.to_str().unwrap();
    let csv = dir.path().join("rows.csv");
    let set = "plant.initial_position_m=0.3,0.31";
    let args = [
        "sweep",
        sc,
        "--set",
        set,
        "--plant",
        "engine",
        "--plant",
        "model",
        "--csv",
        csv.to_str().unwrap(),
    ];
    let (code, _, err) = crate::common::ngpc_in(dir.path(), &args);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("2 of 4 rows did not run to the end (2 diverged, 0 failed)")
            && err.contains("variant 0 engine/ngpc")
            && err.contains("joint limits"),
        "{err}"
    );
    // Every row is written, each with its own status.
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with('#'))
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    assert_eq!(
        rows.iter().filter(|r| r.contains(",diverged,")).count(),
        2,
        "{text}"
    );
    assert_eq!(
        rows.iter().filter(|r| r.contains(",ok,")).count(),
        2,
        "{text}"
    );
    // The same sweep on the model plant alone, where every run holds, succeeds.
    let (code, _, err) =
        crate::common::ngpc_in(dir.path(), &["sweep", sc, "--set", set, "--plant", "model"]);
    assert_eq!(code, 0, "{err}");
}

/// A range written start:stop (no count) is refused saying what a range is, and one written
/// as MATLAB's start:step:stop (a count that is not whole) is told the difference.
#[test]
fn a_range_without_its_count_or_in_matlab_s_order_says_what_a_range_is() {
    let dir = tempfile::tempdir().unwrap();
    let sc = root()
        .join("models/scenarios/default.toml")
        .display()
        .to_string();
    let (code, _, err) = ngpc(dir.path(), &["sweep", &sc, "--set", "plant.coulomb_n=0:1"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("a range is start:stop:count") && err.contains("(0:1:5)"),
        "{err}"
    );
    let (code, _, err) = ngpc(
        dir.path(),
        &["sweep", &sc, "--set", "plant.coulomb_n=0:0.1:0.5"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not MATLAB's start:step:stop"), "{err}");
}
