//! `ngpc sweep`: the grammar, validation of every variant, determinism across thread counts and
//! reruns, Monte Carlo reproducible from the seed, and shards that merge into exactly the whole.

use crate::common;
use std::path::Path;
use std::process::Command;

use ngpc_testbed::study::sweep::{Spec, parse_setting};

fn ngpc(dir: &Path, args: &[&str]) -> (i32, String, String) {
    common::ngpc_in(dir, args)
}

fn scenario(name: &str) -> String {
    common::scenario_file(name)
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
    let (code, _, err) = ngpc(
        dir.path(),
        &[
            "sweep",
            &scenario("default"),
            "--set",
            "plant.coulomb_n=0.1,-1",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("variant 1 (plant.coulomb_n=-1)") && err.contains("plant.coulomb_n"),
        "{err}"
    );
    let (code, _, err) = ngpc(
        dir.path(),
        &["sweep", &scenario("default"), "--set", "plant.colomb_n=0.1"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown field `colomb_n`"), "{err}");
    let (code, _, err) = ngpc(
        dir.path(),
        &[
            "sweep",
            &scenario("default"),
            "--set",
            "controller[nope].p0=3",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no controller labelled `nope`"), "{err}");
}

#[test]
fn shards_merge_into_the_whole_sweep_bit_for_bit_whatever_the_threads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scenario("coulomb-friction");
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
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        let (code, _, err) = ngpc(d, &a);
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
    let (code, _, err) = ngpc(
        d,
        &[
            "sweep",
            "merge",
            "part2.csv",
            "part1.csv",
            "part3.csv",
            "--csv",
            "merged.csv",
        ],
    );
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
    let json: serde_json::Value =
        serde_json::from_str(&String::from_utf8(read("one.json")).unwrap()).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 32);
}

#[test]
fn monte_carlo_is_reproducible_from_the_seed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scenario("default");
    for f in ["a.csv", "b.csv"] {
        let (code, _, err) = ngpc(
            d,
            &[
                "sweep",
                &sc,
                "--set",
                "plant.mass_kg~normal(1,0.05)",
                "--set",
                "plant.coulomb_n~uniform(0.1,0.3)",
                "--monte-carlo",
                "6",
                "--plant",
                "model",
                "--csv",
                f,
            ],
        );
        assert_eq!(code, 0, "{err}");
    }
    let (a, b) = (
        std::fs::read_to_string(d.join("a.csv")).unwrap(),
        std::fs::read_to_string(d.join("b.csv")).unwrap(),
    );
    assert_eq!(a, b);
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
        .replace("seed = 0", "seed = 7")
        .replace(
            "../slider.urdf",
            &Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("models/slider.urdf")
                .display()
                .to_string(),
        );
    std::fs::write(d.join("s7.toml"), other).unwrap();
    let (code, _, err) = ngpc(
        d,
        &[
            "sweep",
            "s7.toml",
            "--set",
            "plant.mass_kg~normal(1,0.05)",
            "--set",
            "plant.coulomb_n~uniform(0.1,0.3)",
            "--monte-carlo",
            "6",
            "--plant",
            "model",
            "--csv",
            "c.csv",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert_ne!(std::fs::read_to_string(d.join("c.csv")).unwrap(), a);
}

#[test]
fn the_slurm_array_script_runs_the_slices_that_merge_into_the_whole() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/cluster/sweep.slurm");
    let sc = scenario("model-error");
    let args = "--set plant.scale=0.9,1,1.1 --plant model";
    for k in 1..=2 {
        let out = Command::new("bash")
            .arg(&script)
            .current_dir(d)
            .env("SCENARIO", &sc)
            .env("SWEEP_ARGS", args)
            .env("NGPC", env!("CARGO_BIN_EXE_ngpc"))
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "2")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let (code, _, err) = ngpc(
        d,
        &[
            "sweep",
            "merge",
            "shards/part-1.csv",
            "shards/part-2.csv",
            "--csv",
            "merged.csv",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let mut whole: Vec<&str> = vec!["sweep", sc.as_str()];
    whole.extend(args.split(' '));
    whole.extend(["--csv", "whole.csv"]);
    let (code, _, err) = ngpc(d, &whole);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read(d.join("merged.csv")).unwrap(),
        std::fs::read(d.join("whole.csv")).unwrap()
    );
    // The Kubernetes manifest is an Indexed Job that passes the 1-based shard.
    let k8s = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/cluster/sweep-job.yaml"),
    )
    .unwrap();
    assert!(
        k8s.contains("completionMode: Indexed")
            && k8s.contains("--shard $((JOB_COMPLETION_INDEX + 1))/$SLICES")
    );
}

#[test]
fn an_interrupted_sweep_keeps_the_rows_finished_and_marks_the_others() {
    use ngpc_testbed::run::{Interrupt, Status};
    use ngpc_testbed::study::sweep::{Sweep, run};
    use std::sync::atomic::Ordering;
    let interrupt = Interrupt::manual();
    let sw = Sweep {
        scenario: scenario("coulomb-friction").into(),
        settings: vec![parse_setting("plant.coulomb_n=0:0.5:6").unwrap()],
        monte_carlo: 0,
        plants: vec![ngpc_testbed::plant::PlantKind::Model],
        shard: None,
        threads: 1,
        interrupt: Some(interrupt.clone()),
        record: None,
    };
    // The "signal" comes when the second variant has finished.
    let done = std::sync::atomic::AtomicUsize::new(0);
    let out = run(&sw, &|| {
        if done.fetch_add(1, Ordering::SeqCst) == 1 {
            interrupt
                .token()
                .store(libc::SIGINT as usize, Ordering::SeqCst);
        }
    })
    .unwrap();
    assert_eq!(out.interrupted, Some(libc::SIGINT));
    // Every planned row is there, in order: 6 variants × 2 controllers.
    assert_eq!(out.rows.len(), 12);
    for (k, r) in out.rows.iter().enumerate() {
        assert_eq!(r.variant, k / 2);
        let want = if k < 4 { Status::Ok } else { Status::Skipped };
        assert_eq!(r.summary.status, want, "row {k}");
        assert_eq!(r.summary.metrics.is_some(), k < 4, "row {k}");
    }
    // The finished rows are the rows of the whole sweep.
    let whole = run(
        &Sweep {
            interrupt: None,
            ..sw.clone()
        },
        &|| {},
    )
    .unwrap();
    for k in 0..4 {
        let row = |r: &ngpc_testbed::study::sweep::Row| {
            let mut v = serde_json::to_value(&r.summary).unwrap();
            v.as_object_mut().unwrap().remove("wall_time_s");
            v
        };
        assert_eq!(row(&out.rows[k]), row(&whole.rows[k]));
    }
}

#[test]
fn sigint_to_a_sweep_writes_every_row_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_ngpc"))
        .current_dir(dir.path())
        .args([
            "sweep",
            &scenario("coulomb-friction"),
            "--set",
            "plant.coulomb_n=0:0.5:400",
            "--csv",
            "s.csv",
            "--json",
            "s.json",
            "--threads",
            "1",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1200));
    // SAFETY: kill(2) on a child we spawned.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted by SIGINT"), "{err}");
    let csv = std::fs::read_to_string(dir.path().join("s.csv")).unwrap();
    let statuses: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(5).unwrap())
        .collect();
    assert_eq!(statuses.len(), 800, "a row per planned run");
    let ok = statuses.iter().filter(|s| **s == "ok").count();
    assert!(ok > 0 && ok < 800, "{ok} ok");
    // Finished rows first, then at most one variant in flight, then the skipped ones.
    assert!(statuses[..ok].iter().all(|s| *s == "ok"));
    assert!(
        statuses[ok..]
            .iter()
            .all(|s| *s == "interrupted" || *s == "skipped")
    );
    assert!(
        statuses[ok..]
            .iter()
            .filter(|s| **s == "interrupted")
            .count()
            <= 2
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 800);
}

#[test]
fn record_keeps_each_variant_s_recording() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = ngpc(
        dir.path(),
        &[
            "sweep",
            &scenario("coulomb-friction"),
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
        let p = dir.path().join(format!("recs/coulomb-friction-v{v}.rrd"));
        assert!(
            ngpc_testbed::output::recording::verify(&p).unwrap() > 10,
            "{}",
            p.display()
        );
    }
    // A file where the folder should be is refused before anything runs.
    std::fs::write(dir.path().join("file"), "x").unwrap();
    let (code, _, err) = ngpc(
        dir.path(),
        &[
            "sweep",
            &scenario("coulomb-friction"),
            "--set",
            "plant.coulomb_n=0",
            "--record",
            "file",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--record file: not a folder"), "{err}");
}
