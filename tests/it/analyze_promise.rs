//! `ngpc analyze` under run's promise (issue 29 §7), driven as a user drives it: `--save` joined
//! to the all-or-none commit of the JSON and the picture; SIGINT and SIGTERM heard in every
//! stage; the delay as the `z^-d` it is; every gain crossing of a light resonance against a
//! second method and python-control; stability verdicts said before any margin; `--at` at the
//! tick it names; frequencies at π/T refused as bad input; a measurement a start-up transient
//! swamps marked unreliable.

use std::path::Path;
use std::process::Stdio;
use std::sync::atomic::AtomicUsize;

use nalgebra::{Complex, DMatrix, DVector};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::study::analyze::{self, Options};

use crate::common::{
    ngpc_cmd, ngpc_in, partial_files, read_json, root, scenario_copy, scenario_text, signal,
    stderr_of, wait_until, walk,
};

/// A FIFO at `path` (the binary's open of it for writing waits for a reader).
fn fifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo(3) on a NUL-terminated path in our temporary folder.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

/// The temporary and backup files below `dir`.
fn leftovers(dir: &Path) -> Vec<std::path::PathBuf> {
    walk(dir)
        .into_iter()
        .filter(|p| {
            let n = p.to_string_lossy();
            n.ends_with(".partial") || n.ends_with(".backup")
        })
        .collect()
}

/// `analyze` of the default scenario on the model plant at two frequencies, into `dir`, with
/// extra arguments; spawned with a piped stderr.
fn spawn_analyze(dir: &Path, extra: &[&str]) -> std::process::Child {
    let sc = scenario_copy(dir, "default", &[("coulomb_n = 0.2", "coulomb_n = 0.0")]);
    ngpc_cmd(dir)
        .args([
            "analyze",
            &sc,
            "--plant",
            "model",
            "--frequencies",
            "5:50:2",
        ])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// `ngpc analyze` with all three outputs, held where the test knows: `fifo` is a FIFO (the
/// binary blocks writing it, after every output is planned and the measurement done); once the
/// temporary file of `blocked` is there, a folder is put where `blocked` goes, so its rename
/// fails. The exit status, stderr, and what the FIFO got.
fn commit_blocked(d: &Path, fifo_at: &str, blocked: &str) -> (Option<i32>, String, String) {
    fifo(&d.join(fifo_at));
    let mut child = spawn_analyze(
        d,
        &["--json", "a.json", "--plot", "a.svg", "--save", "r.rrd"],
    );
    wait_until(&mut child, "the blocked output planned", || {
        partial_files(d)
            .iter()
            .any(|p| p.to_string_lossy().contains(&format!(".{blocked}.")))
    });
    let target = d.join(blocked);
    if target.is_file() {
        std::fs::remove_file(&target).unwrap();
    }
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("inside"), b"kept").unwrap();
    let got = std::fs::read_to_string(d.join(fifo_at)).unwrap();
    let status = child.wait().unwrap();
    (status.code(), stderr_of(&mut child), got)
}

#[test]
fn a_failed_commit_leaves_the_old_recording_json_and_picture() {
    // The issue's loss: the JSON's or the picture's rename fails after the recording was
    // renamed into place: that rename must fail, and every old file stay, byte for byte.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Case 1: the JSON goes to a FIFO; the picture's rename fails; the old recording stays.
    std::fs::write(d.join("r.rrd"), b"the old recording").unwrap();
    let (code, err, json) = commit_blocked(d, "a.json", "a.svg");
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("a.svg"), "{err}");
    assert!(json.contains("\"controllers\""), "the FIFO got the JSON");
    assert_eq!(
        std::fs::read(d.join("r.rrd")).unwrap(),
        b"the old recording"
    );
    assert_eq!(std::fs::read(d.join("a.svg/inside")).unwrap(), b"kept");
    assert!(leftovers(d).is_empty(), "{:?}", leftovers(d));
    // Case 2: the picture goes to a FIFO; the recording's rename fails; the old JSON (renamed
    // before it) is put back.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("a.json"), b"the old json").unwrap();
    std::fs::write(d.join("r.rrd"), b"the old recording").unwrap();
    let (code, err, svg) = commit_blocked(d, "a.svg", "r.rrd");
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("r.rrd"), "{err}");
    assert!(svg.contains("<svg"), "the FIFO got the picture");
    assert_eq!(std::fs::read(d.join("a.json")).unwrap(), b"the old json");
    assert!(leftovers(d).is_empty(), "{:?}", leftovers(d));
    // Without a folder in the way all three are written.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("r.rrd"), b"the old recording").unwrap();
    let mut child = spawn_analyze(
        d,
        &["--json", "a.json", "--plot", "a.svg", "--save", "r.rrd"],
    );
    let status = child.wait().unwrap();
    assert!(status.success(), "{}", stderr_of(&mut child));
    assert!(std::fs::metadata(d.join("r.rrd")).unwrap().len() > 1000);
    assert!(read_json(&d.join("a.json"))["controllers"].is_array());
    assert!(leftovers(d).is_empty());
}

/// The default scenario with a long run, its copy in `dir`.
fn long_scenario(dir: &Path) -> String {
    scenario_copy(
        dir,
        "default",
        &[
            ("coulomb_n = 0.2", "coulomb_n = 0.0"),
            ("duration_s = 10.0", "duration_s = 100000.0"),
        ],
    )
}

#[test]
fn a_signal_stops_the_run_to_at_and_the_measurement_with_nothing_written() {
    // The run to --at t=S (1e8 ticks) and a measurement at 0.01 rad/s (some 3000 s a point)
    // are far longer than the test: the signal comes once the outputs are planned (their
    // temporary files exist), so it falls inside the stage, with no timing assumed.
    let cases: [(&[&str], i32, i32); 2] = [
        (&["--at", "t=90000", "--linear-only"], libc::SIGINT, 130),
        (
            &["--plant", "model", "--frequencies", "0.01:0.02:2"],
            libc::SIGTERM,
            143,
        ),
    ];
    for (args, sig, code) in cases {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let sc = long_scenario(d);
        std::fs::write(d.join("a.json"), b"the old json").unwrap();
        let mut child = ngpc_cmd(d)
            .args(["analyze", &sc, "--json", "a.json", "--plot", "a.png"])
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_until(&mut child, "the outputs planned", || {
            partial_files(d).len() >= 2
        });
        // Let the stage get going, then stop it.
        std::thread::sleep(std::time::Duration::from_millis(300));
        signal(&child, sig);
        let status = child.wait().unwrap();
        let err = stderr_of(&mut child);
        assert_eq!(status.code(), Some(code), "{args:?}: {err}");
        assert!(err.contains("interrupted: nothing written"), "{err}");
        assert_eq!(std::fs::read(d.join("a.json")).unwrap(), b"the old json");
        assert!(!d.join("a.png").exists());
        assert!(leftovers(d).is_empty(), "{:?}", leftovers(d));
    }
}

#[test]
fn a_signal_set_before_any_stage_stops_the_linearisation() {
    // The token a signal sets is read before each loop's linearisation, between its poles
    // and its margins, and every 256 evaluations of L in the margins' search.
    let text = scenario_text(
        "control-period",
        &[(
            "duration_s = 5.0",
            "duration_s = 5.0\n[sensor]\ndelay_ticks = 100",
        )],
    );
    let sc = Scenario::parse(&text, &root().join("models/scenarios/test.toml")).unwrap();
    let stop = AtomicUsize::new(libc::SIGINT as usize);
    let opts = Options {
        stop: Some(&stop),
        ..Default::default()
    };
    let e = analyze::analyze(&sc, &opts).unwrap_err();
    assert!(e.to_string().contains("interrupted by SIGINT"), "{e}");
    let stop = AtomicUsize::new(0);
    let opts = Options {
        stop: Some(&stop),
        ..Default::default()
    };
    assert!(analyze::analyze(&sc, &opts).is_ok());
}

#[test]
fn a_long_delay_is_z_to_the_minus_d_and_beyond_the_bound_a_clear_refusal() {
    let text = |d: u32| {
        scenario_text(
            "control-period",
            &[(
                "duration_s = 5.0",
                &format!("duration_s = 5.0\n[sensor]\ndelay_ticks = {d}"),
            )],
        )
    };
    let analyse = |d: u32| {
        let sc = Scenario::parse(&text(d), &root().join("models/scenarios/test.toml")).unwrap();
        analyze::analyze(&sc, &Options::default()).unwrap()
    };
    let (r0, r) = (analyse(0), analyse(analyze::MAX_DELAY_TICKS));
    let d = analyze::MAX_DELAY_TICKS as f64;
    let t = r0.period_s;
    for (l0, l) in r0.controllers.iter().zip(&r.controllers) {
        let (s0, s) = (l0.system.as_ref().unwrap(), l.system.as_ref().unwrap());
        // The exported matrices are the realisation: L from them by a plain complex solve.
        let a = &l.matrices.a;
        let n = a.len();
        assert_eq!(n, l0.matrices.a.len() + analyze::MAX_DELAY_TICKS as usize);
        for w in [0.5, 5.0, 50.0, 250.0] {
            let want = s0.response(w) * Complex::from_polar(1.0, -d * w * t);
            assert!((s.response(w) - want).norm() < 1e-9 * want.norm(), "{w}");
            let z = Complex::from_polar(1.0, w * t);
            let m = DMatrix::from_fn(n, n, |i, j| {
                let v = Complex::new(-a[i][j], 0.0);
                if i == j { v + z } else { v }
            });
            let b = DVector::from_fn(n, |i, _| Complex::new(l.matrices.b[i][0], 0.0));
            let x = m.lu().solve(&b).unwrap();
            let from_json: Complex<f64> = (0..n).map(|i| x[i] * l.matrices.c[0][i]).sum();
            assert!((from_json - want).norm() < 1e-6 * want.norm(), "{w}");
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("delay.toml");
    std::fs::write(&path, text(analyze::MAX_DELAY_TICKS + 1)).unwrap();
    let (code, _, err) = ngpc_in(
        dir.path(),
        &["analyze", path.to_str().unwrap(), "--linear-only"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("delay_ticks = 257") && err.contains("at most 256") && err.contains("O(d^3)"),
        "{err}"
    );
}

/// The light resonance: m·ẍ + c·ẋ + k·x = u (m = 1, k = 1e4) under a PI of kp, ki, sampled
/// at 0.1 ms.
fn resonance(c: f64, kp: f64) -> String {
    format!(
        r#"name = "resonance"
[model]
kind = "formula"
states = ["x", "v"]
params = {{ c = {c}, k = 1e4 }}
f = ["v", "-k*x - c*v"]
g = ["0", "1"]
h = "x"
[plant]
[[controller]]
kind = "pid"
kp = {kp}
ki = 1e-3
kd = 0.0
[reference]
kind = "step"
amplitude_m = 0.001
[timing]
step_s = 0.0001
control_period_s = 0.0001
duration_s = 1.0
"#
    )
}

/// L(e^{jωT}) of exported matrices, by a plain complex solve.
fn l_of_json(m: &serde_json::Value, w: f64) -> Complex<f64> {
    let rows = |k: &str| -> Vec<Vec<f64>> {
        m[k].as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    let (a, b, c) = (rows("a"), rows("b"), rows("c"));
    let n = a.len();
    let z = Complex::from_polar(1.0, w * m["dt"].as_f64().unwrap());
    let mm = DMatrix::from_fn(n, n, |i, j| {
        let v = Complex::new(-a[i][j], 0.0);
        if i == j { v + z } else { v }
    });
    let x = mm
        .lu()
        .solve(&DVector::from_fn(n, |i, _| Complex::new(b[i][0], 0.0)))
        .unwrap();
    (0..n).map(|i| x[i] * c[0][i]).sum()
}

#[test]
fn every_gain_crossing_of_a_light_resonance_is_found() {
    // python-control 0.10.2 on the exported matrices, on a dense grid (its default
    // `stability_margins(L)` misses these crossings: the 'poly' method loses them to
    // rounding, the 'frd' fallback to its grid):
    //   L = control.ss(a, b, c, d, dt)
    //   w = np.sort(np.concatenate([np.logspace(-9, 4.49, 200000),
    //                               np.linspace(99.9, 100.1, 200001)]))
    //   control.stability_margins(control.frd(L, w), returnall=True)
    // kp = 10, c = 0.02: PM 90.057, 168.182, 11.256 deg at 1.0e-7, 99.951, 100.049 rad/s; GM
    // 39.993 (32.04 dB) at 101.980 rad/s. kp = 1, c = 1e-4: PM 90.006, 179.140, 0.286 deg at
    // 1.0e-7, 99.995, 100.005 rad/s; GM 1.99603 (6.003 dB) at 100.00998 rad/s.
    let cases = [
        (0.02, 10.0, 11.256, 100.049, 39.993_f64, 101.980),
        (1e-4, 1.0, 0.286, 100.005, 1.99603, 100.00998),
    ];
    for (c, kp, pc_pm, pc_w, pc_gm, pc_wpc) in cases {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("resonance.toml");
        std::fs::write(&path, resonance(c, kp)).unwrap();
        let json = dir.path().join("a.json");
        let (code, out, err) = ngpc_in(
            dir.path(),
            &[
                "analyze",
                path.to_str().unwrap(),
                "--linear-only",
                "--json",
                json.to_str().unwrap(),
            ],
        );
        assert_eq!(code, 0, "{err}");
        let v = read_json(&json);
        let l = &v["controllers"][0];
        let pm = l["phase_margin_deg"].as_f64().unwrap();
        let wc = l["gain_crossover_rad_s"].as_f64().unwrap();
        assert!(
            (pm - pc_pm).abs() < 0.01,
            "PM {pm} vs python-control's {pc_pm}"
        );
        assert!((wc - pc_w).abs() < 1e-3, "{wc} vs python-control's {pc_w}");
        // A second method on the exported matrices: |L| − 1 scanned linearly at 1e-5 rad/s
        // steps around the resonance, each sign change bisected.
        let f = |w: f64| l_of_json(&l["loop"], w).norm() - 1.0;
        let mut roots = Vec::new();
        let (lo, step) = (99.0, 1e-5);
        for i in 0..200_000 {
            let (a, b) = (lo + i as f64 * step, lo + (i + 1) as f64 * step);
            if (f(a) > 0.0) != (f(b) > 0.0) {
                let (mut x, mut y) = (a, b);
                for _ in 0..60 {
                    let m = 0.5 * (x + y);
                    if (f(m) > 0.0) == (f(x) > 0.0) {
                        x = m
                    } else {
                        y = m
                    }
                }
                roots.push(0.5 * (x + y));
            }
        }
        assert_eq!(roots.len(), 2, "{roots:?}");
        let found: Vec<f64> = l["gain_crossings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["omega_rad_s"].as_f64().unwrap())
            .collect();
        for r in &roots {
            assert!(
                found.iter().any(|w| (w - r).abs() < 1e-8 * r),
                "{r} not in {found:?}"
            );
        }
        // The slow crossing where ki/(k·ω) = 1, and no other.
        assert_eq!(found.len(), 3, "{found:?}");
        assert!(
            found.iter().any(|w| (w / 1e-7 - 1.0).abs() < 1e-3),
            "{found:?}"
        );
        let pm_at = |w: f64| {
            let p = 180.0 + l_of_json(&l["loop"], w).arg().to_degrees();
            if p > 180.0 { p - 360.0 } else { p }
        };
        let binding = roots
            .iter()
            .map(|&w| pm_at(w))
            .min_by(|a, b| a.abs().total_cmp(&b.abs()))
            .unwrap();
        assert!((pm - binding).abs() < 1e-6, "{pm} vs {binding}");
        // The delay margin is the smallest over the crossings: far below the slow one's.
        assert!(l["delay_margin_s"].as_f64().unwrap() < 1.0);
        assert!(out.contains("gain crossings (|L| = 1): 3:"), "{out}");
        let gm = l["gain_margin_db"].as_f64().unwrap();
        assert!(
            (gm - 20.0 * pc_gm.log10()).abs() < 1e-3,
            "GM {gm} dB vs {pc_gm}"
        );
        let wpc = l["phase_crossover_rad_s"].as_f64().unwrap();
        assert!((wpc - pc_wpc).abs() < 1e-4 * pc_wpc, "{wpc} vs {pc_wpc}");
    }
}

#[test]
fn a_pole_at_z_1_the_loop_never_touches_is_marginal_not_unstable() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("a.json");
    let sc = root().join("models/scenarios/damper.toml");
    let (code, out, err) = ngpc_in(
        dir.path(),
        &[
            "analyze",
            sc.to_str().unwrap(),
            "--linear-only",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        !out.contains("UNSTABLE") && !out.contains("unstable at"),
        "{out}"
    );
    let v = read_json(&json);
    for l in v["controllers"].as_array().unwrap() {
        let st = &l["stability"];
        assert_eq!(st["verdict"], "marginal", "{st}");
        let why = st["reason"].as_str().unwrap();
        assert!(
            why.contains("z = 1") && why.contains("does not feed back"),
            "{why}"
        );
        // Independently, from the exported loop: the position's column of A is the unit
        // vector (nothing reads the position, it integrates the velocity) and C does not
        // read it: z = 1 with the eigenvector e0, unobservable.
        let a = l["loop"]["a"].as_array().unwrap();
        for (i, row) in a.iter().enumerate() {
            let want = if i == 0 { 1.0 } else { 0.0 };
            assert_eq!(row[0].as_f64().unwrap(), want, "A[{i}][0]");
        }
        assert_eq!(l["loop"]["c"][0][0].as_f64().unwrap(), 0.0);
        assert!(l["phase_margin_deg"].as_f64().is_some(), "{l}");
    }
}

#[test]
fn an_unstable_loop_says_so_first_and_gives_no_margin() {
    // ẋ = u under plain ngpc of order 1, whose k0 = 4/horizon_s: at horizon_s = 4/990,
    // u = 990·(r − x), and at T = 0.01 s x⁺ = (1 − 9.9)·x: a pole at z = −8.9.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unstable.toml");
    std::fs::write(
        &path,
        r#"name = "unstable"
[model]
kind = "formula"
states = ["x"]
f = ["0"]
g = ["1"]
h = "x"
[plant]
[[controller]]
kind = "ngpc"
order = 1
horizon_s = 0.00404040404040404
[reference]
kind = "step"
amplitude_m = 0.01
[timing]
step_s = 0.01
control_period_s = 0.01
duration_s = 1.0
"#,
    )
    .unwrap();
    let json = dir.path().join("a.json");
    let (code, out, err) = ngpc_in(
        dir.path(),
        &[
            "analyze",
            path.to_str().unwrap(),
            "--linear-only",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{err}");
    let v = read_json(&json);
    let l = &v["controllers"][0];
    assert_eq!(l["stability"]["verdict"], "unstable");
    assert!(
        l["stability"]["reason"]
            .as_str()
            .unwrap()
            .contains("z = -8.9"),
        "{}",
        l["stability"]
    );
    // The independent check: the exported closed loop A − B·C has the eigenvalue −8.9.
    let zs: Vec<f64> = l["closed_loop_poles_z"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p[0].as_f64().unwrap())
        .collect();
    assert!(zs.iter().any(|z| (z + 8.9).abs() < 1e-9), "{zs:?}");
    assert_eq!(l["design_poles"][0][0].as_f64().unwrap(), -990.0);
    for key in [
        "gain_margin_db",
        "phase_margin_deg",
        "delay_margin_s",
        "disk_margin",
        "disk_gain_margin_db",
        "disk_phase_margin_deg",
        "ms",
        "mt",
        "bandwidth_rad_s",
        "gain_crossover_rad_s",
    ] {
        assert!(l[key].is_null(), "{key}: {}", l[key]);
    }
    let notes = l["notes"].as_array().unwrap();
    assert!(notes[0].as_str().unwrap().contains("unstable"), "{notes:?}");
    let at = out.find("UNSTABLE").expect("UNSTABLE in the table");
    assert!(!out[at..].contains("inf"), "{out}");
    assert!(!out.contains("gain margin "), "{out}");
}

#[test]
fn at_a_time_freezes_the_tick_in_force_and_reports_that_tick() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scenario_copy(d, "default", &[("coulomb_n = 0.2", "coulomb_n = 0.0")]);
    let at = |s: &str| {
        let json = d.join(format!("at-{s}.json"));
        let (code, out, err) = ngpc_in(
            d,
            &[
                "analyze",
                &sc,
                "--at",
                &format!("t={s}"),
                "--json",
                json.to_str().unwrap(),
            ],
        );
        assert_eq!(code, 0, "{err}");
        (read_json(&json), out)
    };
    // 0.0004 s is within tick 0 (T = 1 ms): frozen there, and tick 0 at t = 0 reported.
    let (v, out) = at("0.0004");
    assert_eq!(v["at_tick"], 0);
    assert_eq!(v["at_time_s"].as_f64().unwrap(), 0.0);
    assert_eq!(v["operating_point"]["state"][0].as_f64().unwrap(), 0.0);
    assert!(
        out.contains("not a control tick") && out.contains("tick 0 at t = 0 s"),
        "{out}"
    );
    // 0.0505 s: tick 50, whose state is the model plant's run at t = 0.05 s (its CSV row).
    let (v, _) = at("0.0505");
    assert_eq!(v["at_tick"], 50);
    assert!((v["at_time_s"].as_f64().unwrap() - 0.05).abs() < 1e-15);
    let csv = d.join("run.csv");
    let (code, _, err) = ngpc_in(
        d,
        &[
            "run",
            &sc,
            "--plant",
            "model",
            "--controller",
            "pid-predictive",
            "--duration",
            "0.1",
            "--csv",
            csv.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{name} in {head:?}"))
    };
    let (ti, xi) = (col("time[s]"), col("position[m]"));
    let row: Vec<f64> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect::<Vec<f64>>()
        })
        .find(|r| (r[ti] - 0.05).abs() < 1e-9)
        .expect("a row at t = 0.05 s");
    let x = v["operating_point"]["state"][0].as_f64().unwrap();
    assert!(
        x != 0.0 && (x - row[xi]).abs() <= 1e-12 * x.abs().max(1e-9),
        "{x} vs {}",
        row[xi]
    );
}

#[test]
fn a_frequency_just_below_nyquist_is_bad_input_naming_the_bound() {
    // π/T = 3141.5927 rad/s at 1 ms: 3141.59 is below it, yet its window's ticks alias it
    // onto π/T.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = scenario_copy(d, "default", &[("coulomb_n = 0.2", "coulomb_n = 0.0")]);
    let (code, _, err) = ngpc_in(
        d,
        &[
            "analyze",
            &sc,
            "--plant",
            "model",
            "--frequencies",
            "3141.59:3141.59:1",
            "--json",
            "a.json",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("too close to the control rate's Nyquist frequency")
            && err.contains("3141.59")
            && err.contains("measure at most"),
        "{err}"
    );
    assert!(!d.join("a.json").exists());
    assert!(leftovers(d).is_empty());
}

#[test]
fn a_measurement_a_start_up_transient_swamps_is_marked_unreliable() {
    // model-error.toml: the plant is +20 % off the nominal model, so the runs, started at
    // the nominal operating point, set off a transient; a tiny injection drowns in it.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = root().join("models/scenarios/model-error.toml");
    let run = |amplitude: &str, json: &str| {
        let (code, out, err) = ngpc_in(
            d,
            &[
                "analyze",
                sc.to_str().unwrap(),
                "--plant",
                "model",
                "--controller",
                "pid-predictive",
                "--frequencies",
                "5:50:3",
                "--amplitude",
                amplitude,
                "--json",
                json,
            ],
        );
        assert_eq!(code, 0, "{err}");
        (read_json(&d.join(json)), out)
    };
    // A large injection outlasts the transient. Every plant parameter is +20 %, so about
    // the same point the plant is the nominal one over 1.2 and the loop L/1.2: 1.58 dB below
    // the linear loop at the same phase (pid-predictive's integral brings the plant to the
    // reference, where the nominal loop is linearised).
    let (v, _) = run("0.075", "large.json");
    let l = &v["controllers"][0];
    let large: Vec<f64> = l["measured"]
        .as_array()
        .unwrap()
        .iter()
        .zip(l["linear"].as_array().unwrap())
        .map(|(m, p)| {
            assert!(m["unreliable"].is_null(), "{m}");
            let (g, lg) = (
                m["gain_db"].as_f64().unwrap(),
                p["gain_db"].as_f64().unwrap(),
            );
            let want = lg - 20.0 * 1.2f64.log10();
            assert!((g - want).abs() < 0.1, "{g} vs {want}");
            let (ph, lp) = (
                m["phase_deg"].as_f64().unwrap(),
                p["phase_deg"].as_f64().unwrap(),
            );
            assert!((ph - lp).abs() < 0.5, "{ph} vs {lp}");
            g
        })
        .collect();
    // A tiny one drowns at 15.8 and 50 rad/s: those are marked, not tabled; at 5 rad/s the
    // window outlasts the transient, and the tiny injection measures what the large one did.
    let (v, out) = run("1e-9", "tiny.json");
    let measured = v["controllers"][0]["measured"].as_array().unwrap();
    assert_eq!(measured.len(), 3);
    assert!(measured[0]["unreliable"].is_null(), "{}", measured[0]);
    assert!((measured[0]["gain_db"].as_f64().unwrap() - large[0]).abs() < 0.01);
    for m in &measured[1..] {
        let why = m["unreliable"].as_str().unwrap_or_else(|| panic!("{m}"));
        assert!(why.contains("larger than the injection"), "{why}");
        assert!(m["gain_db"].is_null() && m["phase_deg"].is_null(), "{m}");
    }
    assert_eq!(out.matches("unreliable: swamped").count(), 2, "{out}");
}
