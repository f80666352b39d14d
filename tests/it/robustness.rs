//! Nothing lost, nothing silently wrong: outputs are all or nothing and never overwrite an
//! input or each other, devices are written, not replaced, a full disk is an error naming the
//! file, interrupts finish the outputs, and hostile input gets one short message.

use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::Path;
use std::process::{Child, Stdio};

use ngpc_testbed::output::recording;

use crate::common::{
    assert_success, grown, ngpc_cmd, ngpc_in, partial_files, read_json, root, scenario_copy,
    scenario_file, scenario_text, signal, stderr_of, wait_until, walk, without_wall_time,
};

/// `ngpc ARGS` in `dir`, stdout and stderr piped.
fn spawn(dir: &Path, args: &[&str]) -> Child {
    ngpc_cmd(dir)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until a run has written its first megabyte of CSV rows (the rows go through a 1 MiB
/// buffer into a `.ngpc-csv-run.*.partial` segment beside the CSV): it is in its loop.
fn wait_in_the_loop(child: &mut Child, dir: &Path) {
    wait_until(child, "CSV rows of the running loop", || {
        grown(dir, ".ngpc-csv-run.", 0)
    });
}

#[test]
fn two_outputs_on_one_path_or_an_output_on_an_input_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let x = d.join("x");
    let xs = x.to_str().unwrap();
    for args in [
        vec!["run", "--save", xs, "--csv", xs],
        vec!["run", "--save", xs, "--summary", xs],
        vec!["run", "--summary", xs, "--csv", "./x"],
    ] {
        let (code, _, err) = ngpc_in(d, &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("are the same file"), "{err}");
        assert!(!x.exists(), "nothing written");
    }
    // Onto the scenario or the URDF it reads.
    let sc = scenario_copy(d, "default", &[]);
    let text = std::fs::read_to_string(&sc).unwrap();
    let (code, _, err) = ngpc_in(d, &["run", "default.toml", "--csv", "default.toml"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is the scenario"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&sc).unwrap(),
        text,
        "the input is untouched"
    );
    std::fs::copy(root().join("models/slider.urdf"), d.join("slider.urdf")).unwrap();
    let urdf = root().join("models/slider.urdf").display().to_string();
    std::fs::write(&sc, text.replace(&urdf, "slider.urdf")).unwrap();
    let (code, _, err) = ngpc_in(d, &["run", "default.toml", "--save", "slider.urdf"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is the URDF"), "{err}");
    // A folder is not a file.
    let (code, _, err) = ngpc_in(d, &["run", "--summary", d.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a folder"), "{err}");
}

#[test]
fn two_processes_saving_to_one_path_each_leave_a_complete_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = [
        "run",
        "--duration",
        "2",
        "--save",
        "same.rrd",
        "--summary",
        "same.json",
    ];
    let (a, b) = (spawn(d, &args), spawn(d, &args));
    for c in [a, b] {
        assert_success(&c.wait_with_output().unwrap());
    }
    assert!(recording::verify(&d.join("same.rrd")).unwrap() > 10);
    assert_eq!(read_json(&d.join("same.json"))[0]["status"], "ok");
    assert!(partial_files(d).is_empty(), "{:?}", partial_files(d));
}

#[test]
fn a_device_is_written_not_replaced_and_a_full_disk_is_an_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (code, _, err) = ngpc_in(d, &["run", "--duration", "0.5", "--save", "/dev/null"]);
    assert_eq!(code, 0, "{err}");
    // A FIFO of our own (replaceable by anyone, root or not, unlike a node in /dev): the rows
    // come out of it, and it is still a FIFO after.
    let fifo = d.join("rows.csv");
    let c_path = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo(3) on a NUL-terminated path in our temporary folder.
    assert_eq!(unsafe { libc::mkfifo(c_path.as_ptr(), 0o600) }, 0);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let (code, _, err) = ngpc_in(
        d,
        &["run", "--duration", "0.5", "--no-save", "--csv", "rows.csv"],
    );
    // Should the binary not have opened the FIFO, open its other end so the reader sees EOF.
    let _ = std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(&fifo);
    let rows = reader.join().unwrap();
    assert_eq!(code, 0, "{err}");
    assert!(
        rows.starts_with("plant,controller,time[s],position[m]"),
        "{}",
        &rows[..rows.len().min(200)]
    );
    assert_eq!(rows.lines().count(), 1 + 500, "a header and 500 ticks");
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    assert!(partial_files(d).is_empty(), "{:?}", partial_files(d));
    // ENOSPC on every write, the last flush included: exit 1, the file and the OS error named,
    // and no other output committed.
    for (flag, what) in [
        ("--save", "recording"),
        ("--csv", "csv"),
        ("--summary", "summary"),
    ] {
        let mut args = vec!["run", "--duration", "0.5", flag, "/dev/full"];
        if flag != "--save" {
            args.extend(["--save", "kept.rrd"]);
        }
        let (code, _, err) = ngpc_in(d, &args);
        assert_eq!(code, 1, "{what}: {err}");
        assert!(
            err.contains("/dev/full") && err.contains("No space left on device"),
            "{err}"
        );
        assert!(!d.join("kept.rrd").exists(), "{what}: all outputs or none");
        assert!(partial_files(d).is_empty(), "{:?}", partial_files(d));
    }
}

#[test]
fn file_names_from_scenario_names_stay_in_their_folder() {
    use ngpc_testbed::run::file_name_for;
    assert_eq!(file_name_for("../../etc/passwd"), "____etc_passwd");
    assert_eq!(file_name_for("/abs/name"), "_abs_name");
    assert_eq!(file_name_for(".hidden"), "hidden");
    assert_eq!(file_name_for(""), "scenario");
    assert_eq!(file_name_for(&"x".repeat(300)).len(), 100);
    assert_eq!(file_name_for("Fig. 5: b0=0.2 N"), "Fig._5__b0_0.2_N");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let long = format!("name = \"../../{}\"", "n".repeat(300));
    let text = scenario_text("default", &[("name = \"default\"", &long)]);
    std::fs::write(d.join("s.toml"), text).unwrap();
    let sub = d.join("work");
    std::fs::create_dir(&sub).unwrap();
    let (code, out, err) = ngpc_in(&sub, &["run", "../s.toml", "--duration", "0.2"]);
    assert_eq!(code, 0, "{err}");
    let files = walk(d);
    assert!(
        files
            .iter()
            .all(|f| f.starts_with(&sub) || f.ends_with("s.toml")),
        "{files:?}"
    );
    let rec: Vec<_> = walk(&sub.join("recordings"));
    assert_eq!(rec.len(), 1, "{rec:?} {out}");
    assert!(rec[0].file_name().unwrap().len() <= 104);
}

#[test]
fn sigint_and_sigterm_finish_a_recording_that_verifies_and_the_summary_and_csv() {
    for (sig, code, name) in [
        (libc::SIGINT, 130, "SIGINT"),
        (libc::SIGTERM, 143, "SIGTERM"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let mut child = spawn(
            d,
            &[
                "run",
                "--duration",
                "600",
                "--save",
                "r.rrd",
                "--summary",
                "s.json",
                "--csv",
                "c.csv",
            ],
        );
        wait_in_the_loop(&mut child, d);
        signal(&child, sig);
        let status = child.wait().unwrap();
        let err = stderr_of(&mut child);
        assert_eq!(status.code(), Some(code), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(err.contains(&format!("interrupted by {name}")), "{err}");
        assert!(
            recording::verify(&d.join("r.rrd")).unwrap() > 10,
            "{name}: the recording verifies"
        );
        let row = &read_json(&d.join("s.json"))[0];
        assert_eq!(row["status"], "interrupted");
        let t = row["sim_time_s"].as_f64().unwrap();
        assert!(t > 0.0 && t < 600.0, "{t}");
        // The CSV holds every tick up to the time reached.
        let csv = std::fs::read_to_string(d.join("c.csv")).unwrap();
        let ticks = csv.lines().count() - 1;
        assert_eq!(ticks as f64, (t / 0.001).round(), "{ticks} rows for {t} s");
        assert!(partial_files(d).is_empty(), "{:?}", partial_files(d));
    }
}

#[test]
fn an_interrupt_leaves_a_row_for_every_planned_run_the_unstarted_ones_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let both = ["--plant", "engine", "--plant", "model", "--no-save"];
    // How many runs the job plans: the same job, short enough to finish.
    let (code, _, err) = ngpc_in(
        d,
        &[
            &["run", "--duration", "0.01", "--summary", "all.json"][..],
            &both[..],
        ]
        .concat(),
    );
    assert_eq!(code, 0, "{err}");
    let all = read_json(&d.join("all.json"));
    let planned = all.as_array().unwrap().len();
    assert!(planned >= 2, "{all}");
    // One thread: the engine runs (one batch) go first and last for minutes, so the model runs
    // have not started when the signal comes (the CSV is there to show the batch has begun).
    let mut child = spawn(
        d,
        &[
            &[
                "run",
                "--duration",
                "600",
                "--threads",
                "1",
                "--summary",
                "s.json",
                "--csv",
                "c.csv",
            ][..],
            &both[..],
        ]
        .concat(),
    );
    wait_in_the_loop(&mut child, d);
    signal(&child, libc::SIGINT);
    assert_eq!(
        child.wait().unwrap().code(),
        Some(130),
        "{}",
        stderr_of(&mut child)
    );
    let rows = read_json(&d.join("s.json"));
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), planned, "{rows:?}");
    let mut skipped = 0;
    for (row, full) in rows.iter().zip(all.as_array().unwrap()) {
        assert_eq!(row["plant"], full["plant"]);
        assert_eq!(row["controller"], full["controller"]);
        match row["status"].as_str().unwrap() {
            "interrupted" => assert!(row["sim_time_s"].as_f64().unwrap() > 0.0, "{row}"),
            "skipped" => {
                skipped += 1;
                assert_eq!(row["sim_time_s"].as_f64(), Some(0.0), "{row}");
                assert!(row.get("final_output").is_none(), "no metrics: {row}");
                let reason = row["reason"].as_str().unwrap();
                assert!(reason.contains("SIGINT before it started"), "{reason}");
            }
            other => panic!("status {other}: {row}"),
        }
    }
    assert!(skipped >= 1, "{rows:?}");
    assert!(partial_files(d).is_empty(), "{:?}", partial_files(d));
}

#[test]
fn a_closed_stdout_ends_quietly() {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let gains = ["gains", "--rho", "2", "--order", "3", "--horizon", "1"];
    let out = ngpc_cmd(&root())
        .args(gains)
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // A full stdout is an error.
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = ngpc_cmd(&root()).args(gains).stdout(full).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("stdout"));
}

#[test]
fn timing_and_gain_ranges_are_usage_errors_with_the_allowed_range() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = scenario_text("default", &[]);
    for (from, to, says) in [
        (
            "step_s = 0.001",
            "step_s = 1e-308",
            "from 0.000001 to 0.1 s",
        ),
        ("duration_s = 10.0", "duration_s = 1e7", "<= 1000000 s"),
        (
            "duration_s = 10.0\n",
            "duration_s = 5000.0\n",
            "allowed up to 1e9",
        ),
    ] {
        let text = if to.contains("5000") {
            base.replace(
                "step_s = 0.001\ncontrol_period_s = 0.001",
                "step_s = 0.000001\ncontrol_period_s = 0.000001",
            )
            .replace(from, to)
        } else {
            base.replace(from, to)
        };
        std::fs::write(d.join("t.toml"), text).unwrap();
        let (code, _, err) = ngpc_in(d, &["run", "t.toml"]);
        assert_eq!(code, 2, "{to}: {err}");
        assert!(
            err.contains("t.toml") && err.contains("timing.") && err.contains(says),
            "{err}"
        );
    }
    for args in [
        vec!["run", "--duration", "1e7"],
        vec!["run", "--duration", "inf"],
        vec!["run", "--connect", "notaurl"],
        vec!["gains", "--rho", "2", "--order", "3", "--horizon", "1e-300"],
        vec!["gains", "--rho", "2", "--order", "3", "--horizon", "nan"],
    ] {
        let (code, _, err) = ngpc_in(d, &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "one message: {err}");
    }
    // Tiny and huge T that f64 can carry still work (the poles are scaled from T = 1).
    for t in ["1e-6", "1e6"] {
        let (code, _, err) = ngpc_in(d, &["gains", "--rho", "4", "--order", "3", "--horizon", t]);
        assert_eq!(code, 0, "{t}: {err}");
    }
}

#[test]
fn hostile_input_gets_one_short_message_naming_the_file() {
    use ngpc_testbed::plant::urdf::parse_slider;
    use ngpc_testbed::scenario::Scenario;
    // A 1 MB line: the message shows a window around the error.
    let text = format!("name = \"{}\" = 3\n", "a".repeat(1 << 20));
    let e = Scenario::parse(&text, Path::new("long.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("long.toml") && e.len() < 600,
        "{} bytes",
        e.len()
    );
    // 15,000 nested elements: refused before any recursive parser sees them.
    let deep = format!(
        "<robot name=\"r\">{}{}</robot>",
        "<a>".repeat(15_000),
        "</a>".repeat(15_000)
    );
    let e = parse_slider(&deep, Path::new("deep.urdf"), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("deep.urdf") && e.contains("nested 15001 deep"),
        "{e}"
    );
    // urdf-rs's vague errors get their element, attribute and line.
    let urdf = std::fs::read_to_string(root().join("models/slider.urdf")).unwrap();
    for (from, to, says) in [
        (
            "<mass value=\"1.0\"/>",
            "<mass value=\"one\"/>",
            "s.urdf:20: <mass> attribute `value`: \"one\" is not a number",
        ),
        (
            "<mass value=\"1.0\"/>",
            "<mass/>",
            "s.urdf:20: <mass> attribute `value`: missing",
        ),
        (
            // (A missing inertia value reads as zero with a warning, as Drake and PyBullet
            // read it: tests/it/urdf_ecosystems.rs.)
            "<child link=\"carriage\"/>",
            "<child/>",
            "<child> attribute `link`: missing",
        ),
        (
            "<axis xyz=\"1 0 0\"/>",
            "<axis xyz=\"1 0\"/>",
            "<axis> attribute `xyz`: \"1 0\" has 2 number(s); it needs 3",
        ),
        (
            "type=\"prismatic\"",
            "type=\"prismatc\"",
            "<joint> attribute `type`: \"prismatc\" is not one of",
        ),
        (
            "<link name=\"carriage\">",
            "<link>",
            "<link> attribute `name`: missing",
        ),
        (
            "effort=\"50\"",
            "effort=\"lots\"",
            "<limit> attribute `effort`",
        ),
    ] {
        assert!(urdf.contains(from), "{from}");
        let e = parse_slider(&urdf.replacen(from, to, 1), Path::new("s.urdf"), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains(says), "{to}: {e}");
    }
}

#[test]
fn the_default_scenario_is_built_in_and_runs_from_any_folder() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = ngpc_in(dir.path(), &["run", "--duration", "0.2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("(built in)"), "{out}");
    assert!(recording::verify(&dir.path().join("recordings/default.rrd")).unwrap() > 0);
}

#[test]
fn no_save_writes_no_recording() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = ngpc_in(dir.path(), &["run", "--duration", "0.2", "--no-save"]);
    assert_eq!(code, 0, "{err}");
    assert!(!out.contains("recording:"), "{out}");
    assert!(walk(dir.path()).is_empty());
}

#[test]
fn the_model_plant_holds_the_joint_limits_as_the_engine_does() {
    use ngpc_testbed::plant::{ModelPlant, ModelPlantConfig, Plant};
    let mut cfg = ModelPlantConfig::new(crate::common::free_params(), 1e-3);
    cfg.limits_m = [-0.5, 0.5];
    cfg.initial_state[0] = 0.45;
    let mut p = ModelPlant::new(cfg);
    p.command(10.0);
    for _ in 0..2000 {
        p.step();
        assert!(p.measure().position_m() <= 0.5);
    }
    assert_eq!(p.measure().position_m(), 0.5);
    assert_eq!(p.measure().velocity_m_s(), 0.0, "an inelastic stop");
    // Pulled back, it leaves the stop at once.
    p.command(-10.0);
    p.step();
    assert!(p.measure().position_m() < 0.5 && p.measure().velocity_m_s() < 0.0);
}

#[test]
fn runs_on_one_or_two_threads_give_the_same_results() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let (code, _, err) = ngpc_in(
            d,
            &[
                "compare",
                &scenario_file("coulomb-friction"),
                "--duration",
                "2",
                "--threads",
                threads,
                "--summary",
                &format!("s{threads}.json"),
                "--csv",
                &format!("c{threads}.csv"),
                "--save",
                &format!("r{threads}.rrd"),
            ],
        );
        assert_eq!(code, 0, "{err}");
        let rows = without_wall_time(read_json(&d.join(format!("s{threads}.json"))));
        let csv = std::fs::read(d.join(format!("c{threads}.csv"))).unwrap();
        assert!(recording::verify(&d.join(format!("r{threads}.rrd"))).unwrap() > 10);
        outs.push((rows, csv));
    }
    assert_eq!(outs[0].0, outs[1].0, "summaries");
    assert!(outs[0].1 == outs[1].1, "CSV bytes");
    assert_eq!(outs[0].0.as_array().unwrap().len(), 4);
    assert!(partial_files(d).is_empty(), "{:?}", partial_files(d));
}
