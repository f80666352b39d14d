//! The `ngpc` binary end to end: exit codes, outputs, determinism, and the paper's two cases
//! as assertions on the shipped scenarios.

use std::time::Instant;

use crate::common::{ngpc_cmd, ngpc_in, ngpc_ok, read_json, root, scenario_copy, scenario_path};

fn ngpc() -> std::process::Command {
    ngpc_cmd(&root())
}

fn run_ok(args: &[&str]) -> String {
    ngpc_ok(&root(), args)
}

#[test]
fn gains_json_has_the_documented_fields() {
    let out = run_ok(&[
        "gains",
        "--rho",
        "2",
        "--order",
        "3",
        "--horizon",
        "1",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["rho"], 2);
    assert_eq!(v["order"], 3);
    assert_eq!(v["horizon_s"], 1.0);
    assert_eq!(v["k"][0].as_f64().unwrap(), 280.0 / 3.0);
    assert_eq!(v["k"][1].as_f64().unwrap(), 16.0);
    assert_eq!(v["hurwitz"], true);
    assert_eq!(v["poles"].as_array().unwrap().len(), 2);
    let table = run_ok(&["gains", "--rho", "5", "--order", "0", "--horizon", "1"]);
    assert!(table.contains("Hurwitz: NO"), "{table}");
}

#[test]
fn bad_input_exits_2_with_one_message() {
    for args in [
        vec!["gains", "--rho", "0", "--order", "3", "--horizon", "1"],
        vec!["gains", "--rho", "2", "--order", "3", "--horizon", "-1"],
        vec!["run", "no/such/scenario.toml"],
        vec!["run", "--plant", "moon"],
        vec!["run", "--controller", "nope"],
        vec!["run", "--duration", "-1"],
        vec!["run", "--save", "a.rrd", "--connect"],
        vec!["frobnicate"],
    ] {
        let out = ngpc().args(&args).output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("error"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// The longest run of decimal digits in `s`.
fn longest_digit_run(s: &str) -> usize {
    s.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

// 16 cases: 1e308, -1e308 and 1e-300 in ten scenario keys, a URDF attribute, `--duration`,
// `gains --horizon` and a baseline's tolerance are echoed in exponent form, in one short line;
// an accepted 1e300 N friction is shown so in the run's header; `tune` names the flag that is
// wrong.
#[test]
fn huge_and_tiny_numbers_are_echoed_in_exponent_form_and_the_right_flag_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let short = |err: &str, echo: &str, what: &str| {
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: {err}");
        assert!(
            err.contains(echo) && err.len() < 500 && longest_digit_run(err) < 20,
            "{what}: echoes {echo} shortly: {err}"
        );
    };
    let sensor = "[sensor]\ncounts_per_m = 1e15\n\n[timing]";
    let load = "[[load]]\nkind = \"step\"\ntime_s = 1\nforce_n = 1e308\n\n[timing]";
    for (from, to, echo) in [
        (
            "control_period_s = 0.001",
            "control_period_s = 1e308",
            "= 1e308",
        ),
        ("duration_s = 10.0", "duration_s = 1e308", "= 1e308"),
        ("amplitude_m = 0.01", "amplitude_m = 1e308", "= 1e308"),
        ("p0 = 20.0", "p0 = -1e308", "= -1e308"),
        ("coulomb_n = 0.2", "coulomb_n = -1e308", "= -1e308"),
        ("step_s = 0.001", "step_s = 1e-300", "= 1e-300"),
        ("mass_kg = 1.0", "mass_kg = -1e308", "= -1e308"),
        ("horizon_s = 1.0", "horizon_s = -1e308", "= -1e308"),
        ("[timing]", sensor, "at most 1e12"),
        ("[timing]", load, "= 1e308"),
    ] {
        let sc = scenario_copy(d, "default", &[(from, to)]);
        let (code, _, err) = ngpc_in(d, &["run", &sc, "--no-save", "--plant", "model"]);
        assert_eq!(code, 2, "{to}: {err}");
        short(&err, echo, to);
    }
    let urdf = std::fs::read_to_string(root().join("models/slider.urdf"))
        .unwrap()
        .replace("damping=\"5\"", "damping=\"-1e308\"");
    std::fs::write(d.join("s.urdf"), urdf).unwrap();
    let sc = scenario_copy(d, "default", &[]);
    let text = std::fs::read_to_string(&sc).unwrap();
    let line = text.lines().find(|l| l.starts_with("urdf = ")).unwrap();
    std::fs::write(&sc, text.replacen(line, "urdf = \"s.urdf\"", 1)).unwrap();
    let (code, _, err) = ngpc_in(d, &["run", &sc, "--no-save"]);
    assert_eq!(code, 2, "{err}");
    short(&err, "damping = -1e308", "URDF damping");
    for args in [
        vec!["run", "--duration", "1e308", "--no-save"],
        vec!["gains", "--rho", "2", "--order", "3", "--horizon=-1e308"],
    ] {
        let (code, _, err) = ngpc_in(d, &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        short(&err, "1e308", &args.join(" "));
    }
    // A baseline's tolerance.
    let mut b: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("models/baselines/default.json")).unwrap(),
    )
    .unwrap();
    b["tolerances"]["iae"]["abs"] = (-1e308).into();
    std::fs::create_dir(d.join("b")).unwrap();
    std::fs::write(d.join("b/default.json"), b.to_string()).unwrap();
    let (code, _, err) = ngpc_in(d, &["check", "--baseline", "b"]);
    assert_eq!(code, 2, "{err}");
    short(&err, "tolerances.iae.abs = -1e308", "tolerance");
    // An accepted huge value in the run's header (the carriage never breaks away).
    let sc = scenario_copy(d, "default", &[("coulomb_n = 0.2", "coulomb_n = 1e300")]);
    let out = ngpc_ok(
        d,
        &[
            "run",
            &sc,
            "--no-save",
            "--plant",
            "model",
            "--duration",
            "0.01",
        ],
    );
    assert!(
        out.contains("friction 1e300 N") && longest_digit_run(&out) < 20,
        "{out}"
    );
    // Each of tune's flags is named by its own message.
    let (code, _, err) = ngpc_in(d, &["tune", "--settling-s", "1", "--overshoot-max", "NaN"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("'NaN' for '--overshoot-max") && !err.contains("--settling-s"),
        "{err}"
    );
}

#[test]
fn a_diverging_run_exits_1_and_keeps_what_was_good() {
    let dir = tempfile::tempdir().unwrap();
    // The joint-locked carriage flies through its joint limits within a step; the model plant
    // holds its end stop and runs to the end (so does the body-locked engine plant, whose end
    // stops are walls: below).
    let sc = crate::common::diverging_scenario(dir.path(), 30.0);
    let rrd = dir.path().join("out.rrd");
    let json = dir.path().join("out.json");
    let out = ngpc()
        .args([
            "run",
            sc.to_str().unwrap(),
            "--plant",
            "model",
            "--plant",
            "engine",
            "--save",
            rrd.to_str().unwrap(),
            "--summary",
            json.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("engine/ngpc run diverged at t = 0.01 s") && err.contains("joint limits"),
        "names plant, controller, time and what: {err}"
    );
    // The other run's row, and the failed one's with its status, reason and time.
    let rows = read_json(&json);
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["status"], "ok");
    assert_eq!(rows[0]["sim_time_s"], 30.0);
    assert_eq!(rows[1]["status"], "diverged");
    assert_eq!(rows[1]["sim_time_s"], 0.01);
    assert!(rows[1]["reason"].as_str().unwrap().contains("joint limits"));
    assert!(
        rows[1].get("final_output").is_none(),
        "no metrics for a failed run"
    );
    // The recording is complete and holds both runs up to where they got.
    let n = ngpc_testbed::output::recording::verify(&rrd).unwrap();
    assert!(n > 10, "{n} messages");

    // The body-locked construction's end stops hold the same carriage at the upper stop, but
    // its velocity then reads the spring's push of the step (h·F/m, far beyond the step's
    // motion): the consistency fault ends it as diverged.
    std::fs::write(
        &sc,
        std::fs::read_to_string(&sc)
            .unwrap()
            .replace("construction = \"joint-locked\"\n", ""),
    )
    .unwrap();
    let out = ngpc()
        .args([
            "run",
            sc.to_str().unwrap(),
            "--no-save",
            "--summary",
            json.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let row = &read_json(&json)[0];
    assert_eq!(row["status"], "diverged", "{row}");
    let reason = row["reason"].as_str().unwrap();
    assert!(reason.contains("not consistent"), "{reason}");
}

#[test]
fn summary_and_csv_are_bit_identical_across_runs() {
    let dir = tempfile::tempdir().unwrap();
    let mut outs = Vec::new();
    for k in 0..2 {
        let j = dir.path().join(format!("s{k}.json"));
        let c = dir.path().join(format!("s{k}.csv"));
        let r = dir.path().join(format!("s{k}.rrd"));
        let sc = scenario_path("coulomb-friction");
        let started = Instant::now();
        run_ok(&[
            "run",
            sc.to_str().unwrap(),
            "--plant",
            "engine",
            "--plant",
            "model",
            "--duration",
            "2",
            "--summary",
            j.to_str().unwrap(),
            "--csv",
            c.to_str().unwrap(),
            "--save",
            r.to_str().unwrap(),
        ]);
        let elapsed_s = started.elapsed().as_secs_f64();
        let mut v = read_json(&j);
        let arr = v.as_array_mut().unwrap();
        assert_eq!(arr.len(), 4);
        for o in arr.iter_mut() {
            // A run's wall time is its own: some time, within what the whole process took.
            let wall = o["wall_time_s"].as_f64().unwrap();
            assert!(wall > 0.0 && wall <= elapsed_s, "{wall} s of {elapsed_s} s");
            o.as_object_mut().unwrap().remove("wall_time_s");
        }
        outs.push((v, std::fs::read(&c).unwrap()));
    }
    assert_eq!(outs[0].0, outs[1].0);
    assert!(outs[0].1 == outs[1].1, "CSV differs");
    // The CSV: a header with units, then one row per control tick of each run.
    let csv = String::from_utf8(outs[0].1.clone()).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("plant,controller,time[s],position[m],velocity[m/s]"),
        "{header}"
    );
    assert!(
        header.contains("disturbance_estimate[N]") && header.contains("contact_friction[N]"),
        "{header}"
    );
    assert_eq!(lines.count(), 4 * 2000);
    // Every documented summary field is there.
    let o = &outs[0].0[0];
    for k in [
        "scenario",
        "plant",
        "controller",
        "steps",
        "sim_time_s",
        "final_output",
        "final_error",
        "steady_state_error",
        "peak_output",
        "overshoot_pct",
        "settling_time_s",
        "iae",
        "ise",
        "max_abs_u",
        "final_disturbance_estimate_n",
        "final_true_disturbance_n",
    ] {
        assert!(o.get(k).is_some(), "missing {k}");
    }
}

/// Runs a shipped scenario on both plants and returns the summary rows.
fn compare(name: &str) -> Vec<serde_json::Value> {
    let dir = tempfile::tempdir().unwrap();
    let j = dir.path().join("s.json");
    let r = dir.path().join("s.rrd");
    run_ok(&[
        "compare",
        scenario_path(name).to_str().unwrap(),
        "--summary",
        j.to_str().unwrap(),
        "--save",
        r.to_str().unwrap(),
    ]);
    assert!(r.exists());
    read_json(&j).as_array().unwrap().clone()
}

fn row<'a>(rows: &'a [serde_json::Value], plant: &str, ctrl: &str) -> &'a serde_json::Value {
    rows.iter()
        .find(|r| r["plant"] == plant && r["controller"] == ctrl)
        .unwrap()
}

/// The steady-state |e| of `ctrl` on `plant`.
fn offset(rows: &[serde_json::Value], plant: &str, ctrl: &str) -> f64 {
    row(rows, plant, ctrl)["steady_state_error"]
        .as_f64()
        .unwrap()
}

#[test]
fn the_lagged_slider_and_the_damper_run_on_both_plants() {
    for (name, output, unit) in [
        ("duffing-lag", "position", "m"),
        ("damper", "velocity", "m/s"),
    ] {
        let rows = compare(name);
        assert!(rows.len() >= 4, "{name}");
        for r in &rows {
            assert_eq!(r["model"], name);
            assert_eq!(
                (r["output"].as_str(), r["output_unit"].as_str()),
                (Some(output), Some(unit))
            );
            assert!(
                r["final_true_disturbance_n"].as_f64().unwrap().is_finite(),
                "{name} {r}"
            );
        }
    }
    // The integral form removes the lag slider's friction offset that ngpc and the observer
    // form (the friction is unmatched at ρ = 3) keep.
    let rows = compare("duffing-lag");
    for plant in ["engine", "model"] {
        let e = |c: &str| offset(&rows, plant, c);
        assert!(
            e("ngpc-integral") < 0.01 * e("ngpc").min(e("ngpc-observer")),
            "{plant}"
        );
    }
}

#[test]
fn a_vertical_stage_ngpc_keeps_gravity_s_offset_pid_predictive_removes_it() {
    let rows = compare("vertical-stage");
    for plant in ["engine", "model"] {
        let e = |c: &str| offset(&rows, plant, c);
        // About g/k0 = 9.81/1037 m, less what the spring takes.
        assert!(e("ngpc") > 5e-3, "{plant}: ngpc {}", e("ngpc"));
        assert!(
            e("pid-predictive") < 1e-6,
            "{plant}: pid-predictive {}",
            e("pid-predictive")
        );
        // The estimate is gravity plus the friction that holds: the true lumped disturbance.
        let r = row(&rows, plant, "pid-predictive");
        let (b, t) = (
            r["final_disturbance_estimate_n"].as_f64().unwrap(),
            r["final_true_disturbance_n"].as_f64().unwrap(),
        );
        assert!(
            (b - t).abs() < 0.01 && (t + 0.2 * 9.81).abs() < 0.06,
            "{plant}: {b} vs {t}"
        );
    }
}

#[test]
fn paper_figure_6_model_error_ngpc_keeps_an_offset_pid_predictive_removes_it() {
    let rows = compare("model-error");
    for plant in ["engine", "model"] {
        let (ngpc, pid) = (
            offset(&rows, plant, "ngpc"),
            offset(&rows, plant, "pid-predictive"),
        );
        assert!(ngpc > 2e-3, "{plant}: ngpc offset {ngpc}");
        assert!(pid < 1e-6, "{plant}: pid-predictive offset {pid}");
    }
}

#[test]
fn paper_figure_5_contact_friction_ngpc_keeps_an_offset_pid_predictive_removes_it() {
    let rows = compare("coulomb-friction");
    for plant in ["engine", "model"] {
        let (ngpc, pid) = (
            offset(&rows, plant, "ngpc"),
            offset(&rows, plant, "pid-predictive"),
        );
        // ngpc sticks where k0·m·|e| no longer beats b0: |e| up to b0/(m·k0) = 2.14 mm.
        assert!(
            ngpc > 1e-3 && ngpc <= 0.2 / (280.0 / 3.0) * 1.01,
            "{plant}: ngpc offset {ngpc}"
        );
        assert!(
            pid < 0.05 * ngpc,
            "{plant}: pid-predictive offset {pid} vs ngpc {ngpc}"
        );
    }
}

#[test]
fn spawn_without_a_viewer_says_how_to_install_it_and_keeps_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("spawned.rrd");
    let out = ngpc()
        .env("PATH", dir.path()) // no `rerun` on this PATH
        .args([
            "run",
            "--duration",
            "0.2",
            "--save",
            rrd.to_str().unwrap(),
            "--spawn",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("pip install rerun-sdk==0.36.3")
            && err.contains("cargo install rerun-cli --version 0.36.3"),
        "{err}"
    );
    assert!(rrd.exists() && std::fs::metadata(&rrd).unwrap().len() > 0);
}

#[test]
fn impossible_bench_and_sweep_limits_are_bad_input_before_any_work() {
    // A temporary folder of its own, so that no other bench on the machine is counted.
    let tmp = tempfile::tempdir().unwrap();
    let bench_dirs = || {
        std::fs::read_dir(tmp.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with("ngpc-bench-"))
            .count()
    };
    let before = bench_dirs();
    for v in ["0", "NaN", "1e308", "inf"] {
        let out = crate::common::ngpc_cmd(&crate::common::root())
            .args(["bench", "--rss", v])
            .env("TMPDIR", tmp.path())
            .output()
            .unwrap();
        let (code, err) = (
            out.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&out.stderr),
        );
        assert_eq!(code, 2, "--rss {v}: {err}");
        assert!(
            err.contains("--rss") && err.contains("finite, > 0 and <= 86400"),
            "{err}"
        );
        assert!(err.len() < 200, "a short message: {err}");
    }
    assert_eq!(bench_dirs(), before, "no temporary folder left behind");
    let sc = crate::common::scenario_path("default");
    let (code, _, err) = crate::common::ngpc_in(
        &crate::common::root(),
        &[
            "sweep",
            sc.to_str().unwrap(),
            "--set",
            "plant.coulomb_n=0,0.1",
            "--threads",
            "5000",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--threads") && err.contains("0..=256"),
        "{err}"
    );
}

/// The processes whose parent is `pid`, each with its start time (field 22 of its stat, which
/// tells a reused pid from the one seen).
fn children_of(pid: u32) -> Vec<(u32, String)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(child) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if let Some(f) = stat_fields(child)
            && f[1] == pid.to_string()
        {
            out.push((child, f[19].clone()));
        }
    }
    out
}

/// The fields of /proc/PID/stat after the command name: state, ppid, … (None once it is gone).
fn stat_fields(pid: u32) -> Option<Vec<String>> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let after = stat.rsplit_once(')')?.1;
    Some(after.split_whitespace().map(str::to_owned).collect())
}

/// Whether the process `(pid, start)` still exists (a zombie counts: it was not reaped).
fn alive(pid: u32, start: &str) -> bool {
    stat_fields(pid).is_some_and(|f| f[19] == start)
}

/// The `ngpc-bench-*` folders in `dir`.
fn bench_dirs(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("ngpc-bench-")
        })
        .collect()
}

#[test]
fn sigterm_to_bench_kills_and_reaps_its_child_and_removes_the_temporary_folder() {
    use crate::common::{signal, stderr_of, wait_until};
    let tmp = tempfile::tempdir().unwrap();
    // 2 cases: `--rss` (a child `ngpc run` of an hour) and the in-process measurements.
    for (args, kept) in [
        (
            &["bench", "--rss", "3600"][..],
            "child `ngpc run` killed and reaped",
        ),
        (
            &["bench", "--steps", "100000000", "--repeat", "1"],
            "run at hand stopped",
        ),
    ] {
        let mut child = ngpc()
            .args(args)
            .env("TMPDIR", tmp.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let (rss, parent) = (args[1] == "--rss", child.id());
        let mut grandchild = None;
        wait_until(&mut child, "the measurement under way", || {
            if rss {
                grandchild = children_of(parent).pop();
                grandchild.is_some()
            } else {
                !bench_dirs(tmp.path()).is_empty()
            }
        });
        signal(&child, libc::SIGTERM);
        let status = child.wait().unwrap();
        let err = stderr_of(&mut child);
        assert_eq!(status.code(), Some(143), "{args:?}: {err}");
        assert!(
            err.contains("interrupted by SIGTERM") && err.contains(kept),
            "{err}"
        );
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        if let Some((pid, start)) = &grandchild {
            assert!(!alive(*pid, start), "the child {pid} outlived its parent");
        }
        assert!(
            bench_dirs(tmp.path()).is_empty(),
            "{:?}",
            bench_dirs(tmp.path())
        );
    }
}

/// (A command line, what its message must name): 13 contradictions, 10 repeats; `SC` stands
/// for the default scenario.
const FLAG_CASES: &[(&[&str], &[&str])] = &[
    (
        &["run", "SC", "--no-save", "--save", "x.rrd"],
        &["--no-save", "--save"],
    ),
    (
        &["run", "SC", "--save", "x.rrd", "--connect"],
        &["--save", "--connect"],
    ),
    (
        &["run", "SC", "--no-save", "--connect"],
        &["--no-save", "--connect"],
    ),
    (
        &["run", "SC", "--no-save", "--spawn"],
        &["--no-save", "--spawn"],
    ),
    (
        &["run", "SC", "--spawn", "--connect"],
        &["--spawn", "--connect"],
    ),
    (
        &["compare", "SC", "--no-save", "--save", "x.rrd"],
        &["--no-save", "--save"],
    ),
    (
        &["compare", "SC", "--connect", "--spawn"],
        &["--connect", "--spawn"],
    ),
    (
        &["bench", "--rss", "1", "--steps", "5000"],
        &["--rss", "--steps"],
    ),
    (
        &["bench", "--rss", "1", "--repeat", "2"],
        &["--rss", "--repeat"],
    ),
    (
        &["bench", "--steps", "5000", "--rss"],
        &["--rss", "--steps"],
    ),
    (
        &["plot", "x.csv", "--log", "--linear"],
        &["--log", "--linear"],
    ),
    (&["tune", "--overshoot-max", "5"], &["--settling-s"]),
    (&["run", "SC", "SC"], &["unexpected argument"]),
    (
        &["run", "SC", "--no-save", "--no-save"],
        &["--no-save", "multiple times"],
    ),
    (
        &["run", "SC", "--csv", "a.csv", "--csv", "b.csv"],
        &["--csv", "multiple times"],
    ),
    (
        &["run", "SC", "--duration", "1", "--duration", "2"],
        &["--duration", "multiple times"],
    ),
    (
        &["run", "SC", "--connect", "--connect"],
        &["--connect", "multiple times"],
    ),
    (
        &["bench", "--rss", "1", "--rss", "2"],
        &["--rss", "multiple times"],
    ),
    (
        &[
            "gains",
            "--rho",
            "2",
            "--rho",
            "3",
            "--order",
            "1",
            "--horizon",
            "1",
        ],
        &["--rho", "multiple times"],
    ),
    (
        &["tune", "--settling-s", "1", "--settling-s", "2"],
        &["--settling-s", "multiple times"],
    ),
    (
        &["plot", "x.csv", "-o", "a.png", "-o", "b.png"],
        &["--out", "multiple times"],
    ),
    (
        &["plot", "x.csv", "--metric", "iae", "--metric", "ise"],
        &["--metric", "multiple times"],
    ),
    (
        &["check", "--baseline", "a", "--baseline", "b"],
        &["--baseline", "multiple times"],
    ),
];

#[test]
fn contradictory_or_repeated_flags_are_exit_2_naming_them_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let sc = scenario_path("default").display().to_string();
    let sc = sc.as_str();
    for (args, names) in FLAG_CASES {
        let args: Vec<&str> = args
            .iter()
            .map(|a| if *a == "SC" { sc } else { a })
            .collect();
        let (code, out, err) = crate::common::ngpc_in(tmp.path(), &args);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
        for n in *names {
            assert!(err.contains(n), "{args:?}: no `{n}` in {err}");
        }
        assert!(out.is_empty(), "{args:?}: {out}");
    }
    // Nothing was written, no folder made.
    assert!(crate::common::walk(tmp.path()).is_empty());
    // A repeatable flag stays repeatable.
    let (code, _, err) = crate::common::ngpc_in(
        tmp.path(),
        &[
            "run",
            sc,
            "--no-save",
            "--duration",
            "0.01",
            "--plant",
            "model",
            "--plant",
            "model",
        ],
    );
    assert_eq!(code, 0, "{err}");
}

#[test]
fn bench_json_reports_the_formula_models_update_time_per_kind_from_any_folder() {
    // Run in an empty folder: the formula scenario is built in, not looked up beside the user.
    let tmp = tempfile::tempdir().unwrap();
    let out = crate::common::ngpc_ok(
        tmp.path(),
        &["bench", "--json", "--steps", "1000", "--repeat", "1"],
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // 2 fields: the families' kinds (pi-predictive needs relative degree 1) and the formula
    // model's (the kinds a relative-degree-2 model other than the Duffing family takes).
    for (field, kinds) in [
        (
            "controller_ns_per_update",
            &[
                "ngpc",
                "ngpc-integral",
                "ngpc-observer",
                "pid",
                "pid-predictive",
            ][..],
        ),
        (
            "formula_controller_ns_per_update",
            &["ngpc", "ngpc-integral", "ngpc-observer", "pid-predictive"][..],
        ),
    ] {
        let map = v[field]
            .as_object()
            .unwrap_or_else(|| panic!("{field}: {out}"));
        let keys: Vec<&str> = map.keys().map(String::as_str).collect();
        assert_eq!(keys, kinds, "{field}");
        for (k, ns) in map {
            let ns = ns.as_f64().unwrap();
            assert!(ns.is_finite() && ns > 0.0, "{field}.{k} = {ns}");
        }
    }
}
