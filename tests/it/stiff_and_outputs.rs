//! Stiff plants at coarse steps (refused at the step's line, with the step to use; a sweep's
//! too-stiff variant fails its own rows), the engine's consistency fault (the reported velocity
//! against the position's change over the step), and outputs finished: a second signal leaves
//! no temporary file, several outputs are committed all or none, and a `pid` with given gains
//! refuses the keys it would ignore.

use std::path::Path;
use std::process::Stdio;

use ngpc_testbed::control::build_controller;
use ngpc_testbed::output::atomic::{Target, commit_all};
use ngpc_testbed::plant::{EnginePlant, Plant, PlantKind};
use ngpc_testbed::scenario::{ENGINE_OMEGA_H, RK4_OMEGA_H, Scenario};
use ngpc_testbed::sim::{LoopOptions, RunError, run_loop};

use crate::common::{
    grown, ngpc_cmd, ngpc_in, partial_files, root, scenario_path, scenario_text, signal, stderr_of,
    wait_until,
};

/// The default scenario with the paper's spring made stiff (f1 = 1e6 N/m, f3 = 1e9 N/m³ on the
/// plant) at a 50 ms step, as the issue ran it.
fn stiff_text(check: bool) -> String {
    let check = if check { "" } else { "\ncheck_step = false" };
    scenario_text(
        "default",
        &[
            (
                "coulomb_n = 0.2           # contact friction level: mu = b0 / (m g)",
                "coulomb_n = 0.2\nf1_n_m = 1e6\nf3_n_m3 = 1e9",
            ),
            ("step_s = 0.001", "step_s = 0.05"),
            ("control_period_s = 0.001", "control_period_s = 0.05"),
            ("duration_s = 10.0", &format!("duration_s = 10.0{check}")),
        ],
    )
}

/// The line of `step_s` in `text`, 1-based.
fn step_line(text: &str) -> usize {
    text.lines().position(|l| l.starts_with("step_s")).unwrap() + 1
}

/// The step a refusal suggests (`use timing.step_s <= H s`).
fn suggested(err: &str) -> f64 {
    let tail = err.split("use timing.step_s <= ").nth(1).expect(err);
    tail.split(' ').next().unwrap().parse().expect(err)
}

#[test]
fn a_spring_too_stiff_for_the_step_is_refused_at_its_line_with_the_step_to_use() {
    let dir = tempfile::tempdir().unwrap();
    let text = stiff_text(true);
    let path = dir.path().join("stiff.toml");
    std::fs::write(&path, &text).unwrap();
    let p = path.to_str().unwrap();
    // ω = √(k_eff/m) with k_eff = f1 + 3·f3·x_max² over the travel the 50 N actuator can
    // reach (f1·x + f3·x³ = 50 N, by Cardano's formula: |x| = 5.0e-5 m), m = 1 kg.
    let x_max = {
        let (p, q) = (1e6_f64 / 1e9, -50.0 / 1e9);
        let d = (q * q / 4.0 + p * p * p / 27.0).sqrt();
        (-q / 2.0 + d).cbrt() + (-q / 2.0 - d).cbrt()
    };
    let omega = (1e6_f64 + 3.0 * 1e9 * x_max * x_max).sqrt();
    for (plant, bound) in [("engine", ENGINE_OMEGA_H), ("model", RK4_OMEGA_H)] {
        let (code, _, err) = ngpc_in(dir.path(), &["run", p, "--plant", plant, "--no-save"]);
        assert_eq!(code, 2, "{plant}: {err}");
        // The plant differs from the nominal model in kind: warned, then the one error.
        let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
        assert_eq!(errors.len(), 1, "one error: {err}");
        let at = format!("stiff.toml:{}: `timing.step_s` = 0.05:", step_line(&text));
        assert!(
            err.contains(&at),
            "names the file, the line and the key: {err}"
        );
        assert!(
            err.contains(&format!("on the {plant}")) && err.contains("too coarse"),
            "{err}"
        );
        let wh = format!("ω·h = {:.3}", omega * 0.05);
        assert!(err.contains(&wh), "{wh}: {err}");
        // The step suggested: below the analytic bound (the damping, 5 N·s/m, lowers it by a
        // few parts in 1e4), rounded down to two digits.
        let h = suggested(&err);
        let analytic = bound / omega;
        assert!(
            h <= analytic && h > 0.85 * analytic,
            "{plant}: {h} vs {analytic}"
        );
        // And the scenario at that step passes the check on that plant.
        let at_h = text
            .replace("step_s = 0.05", &format!("step_s = {h:e}"))
            .replace(
                "control_period_s = 0.05",
                &format!("control_period_s = {h:e}"),
            );
        let sc = Scenario::parse(&at_h, &path).unwrap();
        let kind = if plant == "engine" {
            PlantKind::Engine
        } else {
            PlantKind::Model
        };
        sc.check_step(kind).unwrap();
    }
    // The shipped scenarios all pass on every plant they run on.
    for e in std::fs::read_dir(root().join("models/scenarios")).unwrap() {
        let sc = Scenario::load(&e.unwrap().path()).unwrap();
        for plant in sc.plants() {
            sc.check_step(plant).unwrap();
        }
    }
}

#[test]
fn a_sweep_variant_too_stiff_for_its_step_fails_its_own_rows() {
    let dir = tempfile::tempdir().unwrap();
    // The paper's spring over the travel its 50 N actuator can reach (100·x + 5e5·x³ = 50 at
    // |x| = 0.045 m): ω = √(100 + 3·5e5·0.045²) = 56 rad/s, so a 1 ms step (ω·h = 0.056) runs
    // and a 50 ms step (2.80 > 2) is too coarse for the engine.
    let text = scenario_text(
        "default",
        &[
            ("control_period_s = 0.001", "control_period_s = 0.05"),
            ("duration_s = 10.0", "duration_s = 0.2"),
        ],
    );
    let sc = dir.path().join("s.toml");
    std::fs::write(&sc, text).unwrap();
    let csv = dir.path().join("rows.csv");
    let args = [
        "sweep",
        sc.to_str().unwrap(),
        "--set",
        "timing.step_s=0.001,0.05",
        "--csv",
        csv.to_str().unwrap(),
    ];
    let (code, _, err) = ngpc_in(dir.path(), &args);
    assert_eq!(code, 1, "a failed row, as a diverged one: {err}");
    assert!(
        err.contains("1 of 2 rows did not run to the end (0 diverged, 1 failed)")
            && err.contains("too coarse")
            && err.contains("use timing.step_s <="),
        "{err}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), 2, "{text}");
    assert!(rows[0].contains(",ok"), "{text}");
    assert!(rows[1].contains(",failed"), "{text}");
}

/// Runs every controller of `sc` on the engine for `duration_s` (the step check not asked);
/// each result with the engine's largest velocity mismatch.
fn engine_runs(sc: &Scenario, duration_s: f64) -> Vec<(Result<(), RunError>, f64)> {
    sc.controllers
        .iter()
        .map(|spec| {
            let mut plant: EnginePlant = sc.engine_plant();
            let ctrl = build_controller(spec, &sc.nominal).unwrap();
            let r = run_loop(
                &mut plant,
                ctrl,
                &sc.reference,
                LoopOptions::new(sc.period_steps, duration_s),
            );
            (r.map(|_| ()), plant.max_velocity_mismatch_m())
        })
        .collect()
}

#[test]
fn the_engine_velocity_agrees_with_its_motion_on_every_shipped_scenario_and_not_when_too_stiff() {
    let tol = ngpc_testbed::plant::engine::CONSISTENCY_TOLERANCE_M;
    let mut worst = (0.0_f64, String::new());
    for e in std::fs::read_dir(root().join("models/scenarios")).unwrap() {
        let path = e.unwrap().path();
        let sc = Scenario::load(&path).unwrap();
        if !sc.plants().contains(&PlantKind::Engine) {
            continue;
        }
        for (r, mismatch) in engine_runs(&sc, sc.duration_s) {
            r.unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            if mismatch > worst.0 {
                worst = (mismatch, sc.name.clone());
            }
        }
    }
    eprintln!(
        "largest |x1 - x0 - h*v1| on the shipped scenarios: {:.3e} m ({})",
        worst.0, worst.1
    );
    assert!(worst.0 < tol / 10.0, "{worst:?}");
    // The stiff plant with the step check off: pinned at its end stop while its
    // velocity reads -400 m/s, which the consistency fault ends as diverged.
    let sc = Scenario::parse(&stiff_text(false), &scenario_path("default")).unwrap();
    let (r, mismatch) = engine_runs(&sc, 10.0).remove(0);
    match r {
        Err(RunError::Diverged { what, .. }) => {
            assert!(
                what.contains("not consistent") && what.contains("v = -4.0000e2 m/s"),
                "{what}"
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(mismatch > tol, "{mismatch}");
    // From the command line: exit 1, the row `diverged` with the reason.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stiff.toml");
    std::fs::write(&path, stiff_text(false)).unwrap();
    let args = [
        "run",
        path.to_str().unwrap(),
        "--plant",
        "engine",
        "--no-save",
        "--summary",
        "s.json",
    ];
    let (code, _, err) = ngpc_in(dir.path(), &args);
    assert_eq!(code, 1, "{err}");
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert_eq!(rows[0]["status"], "diverged", "{rows}");
    assert!(
        rows[0]["reason"]
            .as_str()
            .unwrap()
            .contains("not consistent"),
        "{rows}"
    );
}

/// A free carriage (no friction, no damping, a linear spring chosen for ω·h on a 1 ms step,
/// `iterations` solver iterations) released 0.1 mm from rest: whether it stays within 100
/// times that over 4000 steps (symplectic Euler's orbit below ω·h = 2 is an ellipse elongated
/// by at most 1/√(1 − (ωh/2)²): 32 at ω·h = 1.999; above it a root leaves the unit circle, by
/// |z| = 1.065 a step at 2.001, so 100 times is passed within about 75 steps).
fn stays_bounded(omega_h: f64, iterations: usize) -> bool {
    let text = scenario_text("default", &[]);
    let sc = Scenario::parse(&text, &scenario_path("default")).unwrap();
    let h = sc.step_s;
    let k = (omega_h / h).powi(2);
    let mut cfg = sc.engine_config().with_duffing(|p| {
        p.f1_n_m = k;
        p.f3_n_m3 = 0.0;
        p.damping_ns_m = 0.0;
    });
    cfg.coulomb_n = 0.0;
    cfg.solver_iterations = iterations;
    let x0 = 1e-4;
    cfg.initial_position_m = x0;
    let mut plant = EnginePlant::new(cfg);
    plant.command(0.0);
    for _ in 0..4000 {
        plant.step();
        if plant.measure().position_m().abs() > 100.0 * x0 || plant.fault().is_some() {
            return false;
        }
    }
    true
}

/// The largest ω·h in [lo, hi] at which the engine's free oscillation stays bounded
/// (bisection to 1e-4; bounded at `lo`, growing at `hi`).
fn measured_bound(iterations: usize, lo: f64, hi: f64) -> f64 {
    let (mut lo, mut hi) = (lo, hi);
    assert!(stays_bounded(lo, iterations), "bounded at {lo}");
    assert!(!stays_bounded(hi, iterations), "growing at {hi}");
    while hi - lo > 1e-4 {
        let mid = 0.5 * (lo + hi);
        if stays_bounded(mid, iterations) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn rapier_holds_a_spring_to_omega_h_2_as_symplectic_euler_does() {
    // One solver iteration (the default): the engine's step is symplectic Euler, whose bound
    // is ω·h = 2; measured, not assumed.
    let bound = measured_bound(1, 1.0, 3.0);
    eprintln!("engine, 1 solver iteration: free oscillation bounded to ω·h = {bound:.4}");
    assert!((bound - ENGINE_OMEGA_H).abs() < 2e-3, "{bound}");
}

/// A FIFO at `path`, opened here for reading without blocking (so that the binary's open for
/// writing does not wait).
fn fifo_reader(path: &Path) -> std::fs::File {
    use std::os::unix::fs::OpenOptionsExt;
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo(3) on a NUL-terminated path in our temporary folder.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .unwrap()
}

/// Whether `f` (a FIFO opened without blocking) has bytes to read; reads at most a few.
fn has_bytes(f: &mut std::fs::File) -> bool {
    let mut buf = [0u8; 64];
    matches!(std::io::Read::read(f, &mut buf), Ok(n) if n > 0)
}

#[test]
fn a_second_signal_leaves_no_temporary_file() {
    // The CSV goes to a FIFO this test stops reading: after the first signal the job finishes
    // its outputs and blocks joining the CSV rows into the full pipe, with its recording, its
    // summary and the CSV's row segment still under their temporary names. The second signal
    // comes then, at a point the test knows: no timing is assumed.
    for (sig, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143)] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let mut reader = fifo_reader(&d.join("c.csv"));
        let mut child = ngpc_cmd(d)
            .args([
                "run",
                "--plant",
                "engine",
                "--duration",
                "600",
                "--save",
                "r.rrd",
                "--summary",
                "s.json",
                "--csv",
                "c.csv",
            ])
            // The segment of a CSV written to a FIFO goes to the temporary folder: this one.
            .env("TMPDIR", d)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Rows well beyond the CSV's 1 MiB buffer and the pipe's 64 KiB, so the join blocks.
        wait_until(&mut child, "4 MiB of CSV rows", || {
            grown(d, ".ngpc-csv-run.", 4 << 20)
        });
        signal(&child, sig);
        wait_until(&mut child, "the CSV joined into the FIFO", || {
            has_bytes(&mut reader)
        });
        let partial = partial_files(d);
        assert!(
            partial.len() >= 3,
            "recording, summary, CSV rows: {partial:?}"
        );
        signal(&child, sig);
        let status = child.wait().unwrap();
        let err = stderr_of(&mut child);
        assert_eq!(status.code(), Some(code), "{err}");
        assert!(err.contains("a second"), "{err}");
        let left: Vec<_> = crate::common::walk(d)
            .into_iter()
            .filter(|p| {
                let n = p.to_string_lossy();
                n.ends_with(".partial") || n.ends_with(".backup")
            })
            .collect();
        assert!(left.is_empty(), "{left:?}: {err}");
        // Stopped before the commit: no output at all, all or none.
        for f in ["r.rrd", "s.json"] {
            assert!(!d.join(f).exists(), "{f}: {err}");
        }
    }
}

#[test]
fn a_failing_rename_puts_back_every_target_renamed_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (a, b, c) = (d.join("a.json"), d.join("b.csv"), d.join("c.png"));
    std::fs::write(&a, "the earlier a\n").unwrap();
    // Each target planned and its new text written, not yet committed.
    let written = || -> Vec<Target> {
        let targets: Vec<Target> = [&a, &b, &c]
            .iter()
            .map(|p| Target::plan(p).unwrap())
            .collect();
        for (t, text) in targets.iter().zip(["new a", "new b", "new c"]) {
            t.write_all(text.as_bytes()).unwrap();
        }
        targets
    };
    let targets = written();
    // The last target becomes a folder with a file in it: its rename must fail.
    std::fs::create_dir(&c).unwrap();
    std::fs::write(c.join("inside"), "kept").unwrap();
    let e = commit_all(targets).unwrap_err();
    assert!(e.to_string().contains("c.png"), "{e}");
    assert_eq!(std::fs::read(&a).unwrap(), b"the earlier a\n", "a put back");
    assert!(!b.exists(), "b had no file before: removed");
    assert_eq!(std::fs::read(c.join("inside")).unwrap(), b"kept");
    let mut names: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["a.json", "c.png"],
        "no temporary file or backup left"
    );
    // Without the folder in the way, all three are committed.
    std::fs::remove_dir_all(&c).unwrap();
    let targets = written();
    commit_all(targets).unwrap();
    for (p, text) in [(&a, "new a"), (&b, "new b"), (&c, "new c")] {
        assert_eq!(std::fs::read_to_string(p).unwrap(), text);
    }
}

#[test]
fn a_pid_with_given_gains_refuses_order_horizon_and_p0_at_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pid.toml");
    for key in ["order = 3", "horizon_s = 1.0", "p0 = 20.0"] {
        let text = scenario_text(
            "default",
            &[(
                "kind = \"pid-predictive\"\norder = 3          # control order r\nhorizon_s = 1.0    # predictive time T\np0 = 20.0          # observer constant of eq. (25); convergence rate p0/m",
                &format!("kind = \"pid\"\nkp = 300.0\nki = 900.0\nkd = 20.0\n{key}"),
            )],
        );
        let line = text.lines().position(|l| l == key).unwrap() + 1;
        let e = Scenario::parse(&text, &path).unwrap_err().to_string();
        let name = key.split(' ').next().unwrap();
        assert!(
            e.contains(&format!("pid.toml:{line}: `controller[0].{name}`")),
            "{key}: {e}"
        );
        assert!(
            e.contains("order, horizon_s and p0 are for its pole-matched tuning"),
            "{e}"
        );
    }
    // Without the gains they tune it (pole-matched), and are taken.
    let text = scenario_text(
        "default",
        &[("kind = \"pid-predictive\"", "kind = \"pid\"")],
    );
    Scenario::parse(&text, &path).unwrap();
}

/// A 1 kg carriage without spring pushed with 50 N (the URDF's effort limit) into its upper
/// end stop for 3 s at step `h`: the largest |x1 − x0 − h·v1|, m, and the fault if any.
fn pushed_into_the_stop(joint_locked: bool, h: f64) -> (f64, Option<String>) {
    let construction = if joint_locked {
        "[plant]\nconstruction = \"joint-locked\"\n"
    } else {
        "[plant]\n"
    };
    let text = scenario_text("default", &[]).replacen("[plant]\n", construction, 1);
    let sc = Scenario::parse(&text, &scenario_path("default")).unwrap();
    let mut cfg = sc.engine_config().with_duffing(|p| {
        p.f1_n_m = 0.0;
        p.f3_n_m3 = 0.0;
    });
    cfg.step_s = h;
    let mut plant = EnginePlant::new(cfg);
    plant.command(50.0);
    let mut x_max = 0.0_f64;
    for _ in 0..(3.0 / h) as usize {
        plant.step();
        x_max = x_max.max(plant.measure().position_m());
    }
    assert!(x_max > 0.5, "it reached the stop: {x_max}");
    (plant.max_velocity_mismatch_m(), plant.fault())
}

#[test]
fn a_carriage_pushed_against_its_end_stop_is_not_an_inconsistency() {
    // The contact's own corrections (measured 2.2 mm and 5.5 mm when the constant was set) stay
    // within the tolerance; they are not zero, so the check does see them.
    let tol = ngpc_testbed::plant::engine::CONSISTENCY_TOLERANCE_M;
    for (joint_locked, h) in [(true, 0.001), (false, 0.01)] {
        let (mismatch, fault) = pushed_into_the_stop(joint_locked, h);
        eprintln!("pushed into the stop, joint-locked {joint_locked}, h = {h} s: {mismatch:.3e} m");
        assert!(fault.is_none(), "{fault:?}");
        assert!(mismatch > 1e-4 && mismatch < tol, "{mismatch}");
    }
}
