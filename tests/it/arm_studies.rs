//! The study commands on arm scenarios, through the binary as a user meets them: `--set` on
//! `ngpc run` (the same runs as the file edited by hand), `ngpc check` (baselines per joint,
//! tolerances per metric, a move named by joint), `ngpc sweep` (a row per joint, the same
//! numbers `ngpc run` gives for each variant, shards that merge into the whole).

use std::path::Path;

use crate::common::{ngpc_in, read_json, root};

/// A folder holding `arms/two-link-exact.toml` and the URDF it names (`two-link-arm.urdf`,
/// beside `arms/`), copies that a test may edit.
fn two_link_copy() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("arms")).unwrap();
    for (from, to) in [
        (
            "models/arms/two-link-exact.toml",
            "arms/two-link-exact.toml",
        ),
        ("models/two-link-arm.urdf", "two-link-arm.urdf"),
    ] {
        std::fs::copy(root().join(from), dir.path().join(to)).unwrap();
    }
    dir
}

/// The file at `path` with `from` replaced by `to` once (which must be there).
fn edit(path: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{from} in {}", path.display());
    std::fs::write(path, text.replacen(from, to, 1)).unwrap();
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let (code, out, err) = ngpc_in(dir, args);
    assert_eq!(code, 0, "{args:?}: {out}{err}");
    out
}

/// `--set` on an arm scenario runs what the file edited by hand runs (its summary equal to
/// the last digit), says what it set, and a wrong key is one error naming the `--set`.
#[test]
fn set_on_an_arm_scenario_is_the_file_edited_by_hand() {
    let dir = two_link_copy();
    let d = dir.path();
    let run = |file: &str, out: &str, set: &[&str]| {
        let mut args = vec![
            "run",
            file,
            "--no-save",
            "--duration",
            "2",
            "--summary",
            out,
        ];
        for s in set {
            args.extend(["--set", s]);
        }
        ok(d, &args)
    };
    let said = run(
        "arms/two-link-exact.toml",
        "set.json",
        &[
            "controller[ngpc].horizon_s=0.25",
            "reference.elbow.target=-0.5",
        ],
    );
    assert!(
        said.contains("set: controller[ngpc].horizon_s = 0.25, reference.elbow.target = -0.5"),
        "{said}"
    );
    std::fs::copy(
        d.join("arms/two-link-exact.toml"),
        d.join("arms/edited.toml"),
    )
    .unwrap();
    let edited = d.join("arms/edited.toml");
    // The first controller is the ngpc one; its horizon, then the elbow's target.
    edit(&edited, "horizon_s = 0.5", "horizon_s = 0.25");
    edit(&edited, "target = -0.9", "target = -0.5");
    run("arms/edited.toml", "edited.json", &[]);
    run("arms/two-link-exact.toml", "plain.json", &[]);
    let (set, by_hand, plain) = (
        read_json(&d.join("set.json")),
        read_json(&d.join("edited.json")),
        read_json(&d.join("plain.json")),
    );
    assert_eq!(set, by_hand);
    assert_ne!(set, plain, "the overrides change the runs");
    let elbow = set[0]["joints"][1]["final_output"].as_f64().unwrap();
    assert!(
        (elbow + 0.5).abs() < 1e-6,
        "the elbow at its new target: {elbow}"
    );

    let (code, out, err) = ngpc_in(
        d,
        &[
            "run",
            "arms/two-link-exact.toml",
            "--no-save",
            "--set",
            "plant.frction=true",
        ],
    );
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("--set plant.frction=true"), "{err}");
    assert!(err.contains("friction"), "the allowed keys: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one error: {err}");
}

/// `ngpc check` on an arm scenario: a baseline per joint (`JOINT.METRIC`), which holds; a
/// changed reference moves that joint's metrics and the check names them and says the
/// scenario changed; a tolerance written for a metric holds for every joint.
#[test]
fn check_keeps_an_arm_per_joint_and_names_the_joint_that_moved() {
    let dir = two_link_copy();
    let d = dir.path();
    ok(
        d,
        &[
            "check",
            "arms/two-link-exact.toml",
            "--baseline",
            "base",
            "--bless",
        ],
    );
    let b = read_json(&d.join("base/two-link-exact.json"));
    let runs = b["runs"].as_array().unwrap();
    let labels: Vec<&str> = runs
        .iter()
        .map(|r| r["controller"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["ngpc", "pid"]);
    for r in runs {
        assert_eq!(r["plant"], "engine");
        assert_eq!(r["status"], "ok");
        for key in ["shoulder.iae", "elbow.final_output", "elbow.max_abs_tau"] {
            assert!(r["metrics"][key].is_number(), "{key} in {r}");
        }
    }
    // Its values are what `ngpc run` reports for the joint.
    ok(
        d,
        &[
            "run",
            "arms/two-link-exact.toml",
            "--no-save",
            "--summary",
            "s.json",
        ],
    );
    let s = read_json(&d.join("s.json"));
    assert_eq!(
        runs[1]["metrics"]["elbow.iae"], s[1]["joints"][1]["iae"],
        "the baseline's pid elbow IAE is the run's"
    );
    let out = ok(d, &["check", "--baseline", "base"]);
    assert!(out.contains("ok "), "{out}");

    // The elbow's target moves: its final position moves by 0.1 rad, named by joint.
    edit(
        &d.join("arms/two-link-exact.toml"),
        "target = -0.9",
        "target = -0.8",
    );
    let (code, out, err) = ngpc_in(d, &["check", "--baseline", "base"]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(out.contains("elbow.final_output"), "{out}");
    assert!(out.contains("changed since"), "{out}{err}");
    // A tolerance for final_output wide enough holds for every joint's; the others still move.
    let path = d.join("base/two-link-exact.json");
    let mut b = read_json(&path);
    b["tolerances"]["final_output"] = serde_json::json!({"abs": 0.2, "rel": 0.0});
    std::fs::write(&path, b.to_string()).unwrap();
    let (code, out, err) = ngpc_in(d, &["check", "--baseline", "base"]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(!out.contains("final_output"), "{out}");
    assert!(out.contains("elbow.iae"), "{out}");
    // A tolerance naming no metric is refused, listing the arm's.
    b["tolerances"]["iea"] = serde_json::json!({"abs": 0.0, "rel": 0.0});
    std::fs::write(&path, b.to_string()).unwrap();
    let (code, out, err) = ngpc_in(d, &["check", "--baseline", "base"]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(
        err.contains("tolerances.iea") && err.contains("max_abs_tau"),
        "{err}"
    );
}

/// `ngpc sweep` on an arm scenario: a row per (variant, plant, controller, joint), each with
/// the numbers `ngpc run` gives that variant's joint, and shards that merge into the whole
/// sweep byte for byte.
#[test]
fn a_sweep_of_an_arm_has_a_row_per_joint_and_its_shards_merge() {
    let dir = two_link_copy();
    let d = dir.path();
    let sweep = |extra: &[&str]| {
        let mut args = vec![
            "sweep",
            "arms/two-link-exact.toml",
            "--set",
            "reference.elbow.target=-0.9,-0.5",
            "--set",
            "timing.duration_s=2",
            "--threads",
            "1",
        ];
        args.extend(extra);
        ok(d, &args)
    };
    let out = sweep(&["--csv", "all.csv", "--json", "all.json"]);
    assert!(out.starts_with("2 variants, 8 rows"), "{out}");
    assert!(out.contains("ngpc elbow"), "{out}");
    let rows = read_json(&d.join("all.json"));
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2 * 2 * 2, "variants × controllers × joints");
    let key = |r: &serde_json::Value| {
        (
            r["variant"].as_u64().unwrap(),
            r["summary"]["controller"].as_str().unwrap().to_owned(),
            r["summary"]["output"].as_str().unwrap().to_owned(),
        )
    };
    assert_eq!(key(&rows[0]), (0, "ngpc".into(), "shoulder".into()));
    assert_eq!(key(&rows[3]), (0, "pid".into(), "elbow".into()));
    assert_eq!(key(&rows[5]), (1, "ngpc".into(), "elbow".into()));
    // Variant 1 is `ngpc run` with the same overrides: each joint's metrics as it gives them.
    ok(
        d,
        &[
            "run",
            "arms/two-link-exact.toml",
            "--no-save",
            "--summary",
            "v1.json",
            "--set",
            "reference.elbow.target=-0.5",
            "--set",
            "timing.duration_s=2",
        ],
    );
    let v1 = read_json(&d.join("v1.json"));
    for (r, (run, joint)) in rows[4..].iter().zip([(0, 0), (0, 1), (1, 0), (1, 1)]) {
        let j = &v1[run]["joints"][joint];
        for m in ["iae", "steady_state_error", "final_output", "max_abs_tau"] {
            let sweep_name = if m == "max_abs_tau" { "max_abs_u" } else { m };
            assert_eq!(r["summary"][sweep_name], j[m], "{m} of {:?}", key(r));
        }
        assert_eq!(r["summary"]["output_unit"], "rad");
        assert_eq!(r["summary"]["input_unit"], "N·m");
    }
    // Two shards merge into the whole, byte for byte.
    sweep(&["--shard", "1/2", "--csv", "s1.csv"]);
    sweep(&["--shard", "2/2", "--csv", "s2.csv"]);
    ok(
        d,
        &["sweep", "merge", "s2.csv", "s1.csv", "--csv", "merged.csv"],
    );
    assert_eq!(
        std::fs::read(d.join("merged.csv")).unwrap(),
        std::fs::read(d.join("all.csv")).unwrap()
    );
    // A variant that cannot be read is refused before any runs, naming the variant, and
    // nothing is written.
    let (code, out, err) = ngpc_in(
        d,
        &[
            "sweep",
            "arms/two-link-exact.toml",
            "--set",
            "plant.urdf=\"../two-link-arm.urdf\",\"../no-such-arm.urdf\"",
            "--csv",
            "refused.csv",
        ],
    );
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("variant 1"), "{err}");
    assert!(!d.join("refused.csv").exists());
}

/// `ngpc bench --scenario` on an arm scenario: its closed loop on both plants and each
/// controller's update, measured (numbers of this machine: only their presence and sense are
/// held), and `--rss` of a run of it.
#[test]
fn bench_measures_an_arm_scenario() {
    let dir = two_link_copy();
    let d = dir.path();
    let out = ok(
        d,
        &[
            "bench",
            "--scenario",
            "arms/two-link-exact.toml",
            "--steps",
            "2000",
            "--repeat",
            "1",
            "--json",
        ],
    );
    let r: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(r["joints"], 2);
    assert_eq!(r["controller"], "ngpc");
    for k in [
        "engine_steps_per_s",
        "engine_recorded_steps_per_s",
        "model_steps_per_s",
    ] {
        let v = r[k].as_f64().unwrap_or_else(|| panic!("{k} in {r}"));
        assert!(v.is_finite() && v > 0.0, "{k} = {v}");
    }
    let ns = r["controller_ns_per_update"].as_object().unwrap();
    let labels: Vec<&str> = ns.keys().map(String::as_str).collect();
    assert_eq!(labels, ["ngpc", "pid"]);
    assert!(ns.values().all(|v| v.as_f64().is_some_and(|x| x > 0.0)));
    let out = ok(
        d,
        &[
            "bench",
            "--scenario",
            "arms/two-link-exact.toml",
            "--rss",
            "2",
            "--json",
        ],
    );
    let r: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(
        r["peak_rss_mib_recording_and_csv"].as_f64().unwrap() > 0.0,
        "{r}"
    );
}

/// A folder holding `arms/scara.toml` (the SCARA's exact scenario with `extra` appended, the
/// sampled loop) and the URDF it names.
fn scara_with(extra: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("arms")).unwrap();
    std::fs::copy(
        root().join("models/scara-rrp.urdf"),
        dir.path().join("scara-rrp.urdf"),
    )
    .unwrap();
    let text = std::fs::read_to_string(root().join("models/arms/scara-exact.toml"))
        .unwrap()
        .replace(
            "duration_s = 4.0",
            "duration_s = 4.0\nmodel_loop = \"sampled\"",
        );
    std::fs::write(
        dir.path().join("arms/scara.toml"),
        format!("{text}\n{extra}\n"),
    )
    .unwrap();
    dir
}

/// The CSV's column `name` as numbers, the rows of controller `ctrl` only.
fn column(csv: &str, name: &str, ctrl: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |h: &str| {
        head.iter()
            .position(|c| *c == h)
            .unwrap_or_else(|| panic!("{h}"))
    };
    let (k, c) = (at(name), at("controller"));
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|cells| cells[c] == ctrl)
        .map(|cells| cells[k].parse().unwrap())
        .collect()
}

/// `ngpc run` of the SCARA scenario in `d` on the model plant, NGPC alone: its CSV and
/// summary.
fn scara_run(d: &Path, csv: &str, json: &str) -> String {
    ok(
        d,
        &[
            "run",
            "arms/scara.toml",
            "--plant",
            "model",
            "--controller",
            "ngpc",
            "--no-save",
            "--csv",
            csv,
            "--summary",
            json,
        ],
    )
}

/// A position bias on one joint of the SCARA, whose gravity does not depend on its pose (its
/// revolute axes are vertical): NGPC on the exact model brings what it sees to the target, so
/// at rest that joint stands at its target − bias and the others at their targets (the law
/// at rest is τ = g, the same at the seen and the true pose).
#[test]
fn a_position_bias_on_one_joint_moves_that_joint_by_the_bias() {
    let bias = 0.01;
    let dir = scara_with(&format!("[sensor.j1]\nposition_bias = {bias}\n"));
    let d = dir.path();
    let said = scara_run(d, "a.csv", "a.json");
    assert!(said.contains("sensor j1: position bias 0.01 rad"), "{said}");
    let s = read_json(&d.join("a.json"));
    let finals: Vec<f64> = (0..3)
        .map(|i| s[0]["joints"][i]["final_output"].as_f64().unwrap())
        .collect();
    for (got, want) in finals.iter().zip([1.0 - bias, 0.6, 0.15]) {
        assert!((got - want).abs() < 1e-9, "{finals:?}");
    }
    let csv = std::fs::read_to_string(d.join("a.csv")).unwrap();
    let (q1, m1) = (
        column(&csv, "q_j1[rad]", "ngpc"),
        column(&csv, "q_meas_j1[rad]", "ngpc"),
    );
    assert!(
        q1.iter()
            .zip(&m1)
            .all(|(q, m)| (m - q - bias).abs() < 1e-12)
    );
}

/// An encoder hands the controller whole counts within half a count of the truth, and the
/// joint settles within a count or two of its target; noise has the deviation asked for and
/// a delay hands over the truth of `delay` ticks before; the same seed gives the same run bit
/// for bit, another seed other noise.
#[test]
fn an_encoder_noise_and_a_delay_do_what_their_model_says() {
    let dir = scara_with(
        "[sensor.j2]\ncounts_per_rev = 4096\n\n[sensor.j3]\nposition_std = 1e-4\ndelay_ticks = 3\n",
    );
    let d = dir.path();
    let path = d.join("arms/scara.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, format!("seed = 7\n{text}")).unwrap();
    let said = scara_run(d, "a.csv", "a.json");
    assert!(
        said.contains("sensor j2: encoder 4096 counts/rev"),
        "{said}"
    );
    assert!(
        said.contains("sensor j3: position noise σ = 0.0001 m"),
        "{said}"
    );
    let count = std::f64::consts::TAU / 4096.0;
    let s = read_json(&d.join("a.json"));
    let final2 = s[0]["joints"][1]["final_output"].as_f64().unwrap();
    assert!((final2 - 0.6).abs() < 2.0 * count, "{final2}");
    let csv = std::fs::read_to_string(d.join("a.csv")).unwrap();
    let (q2, m2) = (
        column(&csv, "q_j2[rad]", "ngpc"),
        column(&csv, "q_meas_j2[rad]", "ngpc"),
    );
    for (q, m) in q2.iter().zip(&m2) {
        let counts = m / count;
        assert!(
            (counts - counts.round()).abs() < 1e-6,
            "{m} is not a whole count"
        );
        assert!(
            (q - m).abs() <= 0.5 * count * (1.0 + 1e-9),
            "{q} read as {m}"
        );
    }
    let (q3, m3) = (
        column(&csv, "q_j3[m]", "ngpc"),
        column(&csv, "q_meas_j3[m]", "ngpc"),
    );
    let noise: Vec<f64> = (3..q3.len()).map(|k| m3[k] - q3[k - 3]).collect();
    let n = noise.len() as f64;
    let mean = noise.iter().sum::<f64>() / n;
    let std = (noise.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!((std / 1e-4 - 1.0).abs() < 0.05, "σ measured {std:e}");
    assert!(mean.abs() < 4.0 * 1e-4 / n.sqrt(), "mean {mean:e}");

    scara_run(d, "b.csv", "b.json");
    assert_eq!(csv, std::fs::read_to_string(d.join("b.csv")).unwrap());
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.replace("seed = 7", "seed = 8")).unwrap();
    scara_run(d, "c.csv", "c.json");
    assert_ne!(csv, std::fs::read_to_string(d.join("c.csv")).unwrap());
}

/// A sensor table for no joint, an encoder of the other kind and a sensor on the continuous
/// loop: each one error naming the table or key and what is allowed.
#[test]
fn a_wrong_sensor_table_is_refused_by_name() {
    for (extra, said) in [
        ("[sensor.elbow]\nposition_std = 1e-3", "sensor.elbow"),
        ("[sensor.j1]\ncounts_per_m = 1000", "counts_per_rev"),
        ("[sensor.j3]\ncounts_per_rev = 1000", "counts_per_m"),
        (
            "[sensor.j1]\nvelocity = \"backward-difference\"\nvelocity_std = 0.1",
            "velocity_std",
        ),
        ("[sensor.j1]\npositon_std = 1e-3", "position_std"),
    ] {
        let dir = scara_with(extra);
        let (code, out, err) = ngpc_in(dir.path(), &["run", "arms/scara.toml", "--no-save"]);
        assert_eq!(code, 2, "{extra}: {out}{err}");
        assert!(err.contains(said), "{extra}: {err}");
    }
    // The continuous loop has no samples to corrupt.
    let dir = scara_with("[sensor.j1]\nposition_std = 1e-3");
    let path = dir.path().join("arms/scara.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        &path,
        text.replace("model_loop = \"sampled\"", "model_loop = \"continuous\""),
    )
    .unwrap();
    let (code, _, err) = ngpc_in(dir.path(), &["run", "arms/scara.toml", "--no-save"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("model_loop = \"sampled\""), "{err}");
}

/// The loop transfer of NGPC on the exact two-link arm broken at joint i, in closed form:
/// linearised at rest, the plant is `M0 δq̈ + G δq = τ_p` and the law `τ_c = (G − M0(K0 +
/// K1 s)) δq` (G = ∂g/∂q, by dual numbers); with joint i's input free (τ_p = τ_c but τ_p,i = w)
/// `M0 D(s) δq = e_i (w − τ_c,i)`, D = diag(s² + k1 s + k0), so `τ_c,i = H (w − τ_c,i)` with
/// `H = e_iᵀ(G − M0(K0 + K1 s)) D⁻¹ M0⁻¹ e_i`, and `L_i = −τ_c,i / w = −H / (1 + H)`.
fn closed_form_loop(
    sc: &ngpc_testbed::scenario::arm::ArmScenario,
    q: &[f64],
    i: usize,
) -> impl Fn(f64) -> nalgebra::Complex<f64> {
    use nalgebra::{Complex, DMatrix};
    let n = sc.spec.dof();
    let chain = sc.nominal;
    let m = chain.mass_matrix(q);
    let mut g = DMatrix::<f64>::zeros(n, n);
    for k in 0..n {
        let qd: [_; 8] = core::array::from_fn(|j| {
            ngpc_core::ad::dual(
                q.get(j).copied().unwrap_or(0.0),
                if j == k { 1.0 } else { 0.0 },
            )
        });
        let b = chain.bias(&qd, &[ngpc_core::ad::dual(0.0, 0.0); 8]);
        for r in 0..n {
            g[(r, k)] = b[r].c[1];
        }
    }
    let d = sc
        .controllers
        .iter()
        .find(|c| c.label == "ngpc")
        .unwrap()
        .design;
    let m0 = DMatrix::from_fn(n, n, |r, c| Complex::new(m[r][c], 0.0));
    let m0_inv = m0.clone().try_inverse().unwrap();
    move |w: f64| {
        let s = Complex::new(0.0, w);
        let kk = DMatrix::from_fn(n, n, |r, c| {
            if r == c {
                d.k0[r] + d.k1[r] * s
            } else {
                Complex::new(0.0, 0.0)
            }
        });
        let dinv = DMatrix::from_fn(n, n, |r, c| {
            if r == c {
                1.0 / (s * s + d.k1[r] * s + d.k0[r])
            } else {
                Complex::new(0.0, 0.0)
            }
        });
        let gc = g.map(|x| Complex::new(x, 0.0));
        let h = (gc - &m0 * kk) * dinv * &m0_inv;
        let h = h[(i, i)];
        -h / (1.0 + h)
    }
}

/// `ngpc analyze` on an arm: NGPC's loop on the exact two-link arm, broken at each joint with
/// the other closed, is its closed form (to 1e-6 at every frequency), its closed-loop poles are
/// the design's (each joint's roots of s² + k1 s + k0), and its phase margin is the closed
/// form's; through the binary it writes its JSON and refuses the slider's flags.
#[test]
fn analyze_of_ngpc_on_the_exact_two_link_arm_is_its_closed_form() {
    use ngpc_testbed::study::analyze::margins;
    use ngpc_testbed::study::arm_analyze::{analyze, loop_at};
    let dir = two_link_copy();
    let d = dir.path();
    let path = d.join("arms/two-link-exact.toml");
    edit(&path, "start = [0.0, 0.0]", "start = [0.3, -0.4]");
    let sc = ngpc_testbed::scenario::arm::ArmScenario::load(&path).unwrap();
    let report = analyze(&sc, &["ngpc".to_owned()], None).unwrap();
    let ngpc = &report.controllers[0];
    assert_eq!(ngpc.stability, "stable");
    let design = sc.controllers[0].design;
    let mut want: Vec<[f64; 2]> = Vec::new();
    for j in 0..2 {
        let (k0, k1) = (design.k0[j], design.k1[j]);
        let disc = k1 * k1 - 4.0 * k0;
        assert!(disc < 0.0, "complex design poles");
        for sign in [-1.0, 1.0] {
            want.push([-k1 / 2.0, sign * (-disc).sqrt() / 2.0]);
        }
    }
    let key = |p: &[f64; 2]| (p[1] * 1e6).round() as i64;
    let mut got = ngpc.poles.clone();
    got.sort_by_key(key);
    want.sort_by_key(key);
    for (g, w) in got.iter().zip(&want) {
        assert!(
            (g[0] - w[0]).abs() < 1e-6 && (g[1] - w[1]).abs() < 1e-6,
            "{got:?} {want:?}"
        );
    }
    for i in 0..2 {
        let (sys, q) = loop_at(&sc, "ngpc", i).unwrap();
        assert!(
            (q[0] - 0.3).abs() < 1e-12 && (q[1] + 0.4).abs() < 1e-12,
            "rest at the start"
        );
        let cf = closed_form_loop(&sc, &q, i);
        for k in 0..25 {
            let w = 0.1 * 10f64.powf(4.0 * k as f64 / 24.0);
            let (a, b) = (sys.response(w), cf(w));
            assert!(
                (a - b).norm() <= 1e-6 * b.norm(),
                "joint {i} at {w} rad/s: {a} vs {b}"
            );
        }
        let m = margins::margins(&cf, 1e-2, 1e5);
        let pm = ngpc.loops[i].margins.phase_margin_deg.unwrap();
        assert!((pm - m.phase_margin_deg.unwrap()).abs() < 1e-6, "{pm}");
    }
    let (code, out, err) = ngpc_in(
        d,
        &["analyze", "arms/two-link-exact.toml", "--json", "a.json"],
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("broken at one joint's input"), "{out}");
    let j = read_json(&d.join("a.json"));
    assert_eq!(j["controllers"].as_array().unwrap().len(), 2);
    assert_eq!(j["controllers"][1]["loops"][1]["joint"], "elbow");
    let (code, _, err) = ngpc_in(
        d,
        &["analyze", "arms/two-link-exact.toml", "--plot", "a.svg"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--plot is for slider scenarios"), "{err}");
}

/// The two-link arm's exact scenario with steps (0.3 rad, −0.4 rad at 0.2 s) instead of its
/// quintics, on the model plant's continuous loop (the paper's simulations).
fn two_link_steps() -> tempfile::TempDir {
    let dir = two_link_copy();
    let path = dir.path().join("arms/two-link-exact.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let a = text.find("[reference.shoulder]").unwrap();
    let b = text.find("[timing]").unwrap();
    let steps = "[reference.shoulder]\nkind = \"step\"\namplitude = 0.3\ntime_s = 0.2\n\n\
                 [reference.elbow]\nkind = \"step\"\namplitude = -0.4\ntime_s = 0.2\n\n";
    let text = format!("{}{steps}{}", &text[..a], &text[b..]).replace(
        "duration_s = 4.0",
        "duration_s = 4.0\nmodel_loop = \"continuous\"",
    );
    std::fs::write(&path, text).unwrap();
    dir
}

/// `ngpc tune --scenario` on an arm: NGPC on the exact model in the continuous loop decouples
/// the joints into the table's error dynamics, so its worst joint's measured overshoot and
/// settling time are the table's promise; with a spec, the (r, T) it recommends, applied with
/// the `--set` it prints, settles every joint within the spec in `ngpc run`; a reference that
/// is not a step is refused by name.
#[test]
fn tune_on_an_arm_measures_the_tables_promise_on_every_joint() {
    let dir = two_link_steps();
    let d = dir.path();
    let out = ok(
        d,
        &[
            "tune",
            "--scenario",
            "arms/two-link-exact.toml",
            "--plant",
            "model",
            "--json",
        ],
    );
    let r: serde_json::Value = serde_json::from_str(&out).unwrap();
    let row = &r["rows"][0];
    assert_eq!(row["controller"], "ngpc");
    let (os, settle) = (
        row["runs"][0]["overshoot_pct"].as_f64().unwrap(),
        row["runs"][0]["settling_s"].as_f64().unwrap(),
    );
    let (nos, nsettle) = (
        row["nominal_overshoot_pct"].as_f64().unwrap(),
        row["nominal_settling_s"].as_f64().unwrap(),
    );
    assert!(
        (os - nos).abs() < 1e-3,
        "overshoot {os} % against the table's {nos} %"
    );
    assert!(
        (settle - nsettle).abs() <= 1.5e-3,
        "settling {settle} s against {nsettle} s"
    );

    let out = ok(
        d,
        &[
            "tune",
            "--scenario",
            "arms/two-link-exact.toml",
            "--plant",
            "model",
            "--settling-s",
            "0.5",
            "--overshoot-max",
            "2",
        ],
    );
    let line = out
        .lines()
        .find(|l| l.starts_with("recommended for ngpc:"))
        .unwrap_or_else(|| panic!("{out}"));
    let sets: Vec<&str> = line
        .split("--set ")
        .skip(1)
        .map(|s| s.trim_end_matches(')').trim())
        .collect();
    assert_eq!(sets.len(), 2, "{line}");
    let mut args = vec![
        "run",
        "arms/two-link-exact.toml",
        "--plant",
        "model",
        "--controller",
        "ngpc",
        "--no-save",
        "--summary",
        "rec.json",
    ];
    for s in &sets {
        args.extend(["--set", s]);
    }
    ok(d, &args);
    let s = read_json(&d.join("rec.json"));
    for j in s[0]["joints"].as_array().unwrap() {
        let t = j["settling_time_s"].as_f64().unwrap() - 0.2;
        assert!(t <= 0.5, "{} settles in {t} s", j["joint"]);
        assert!(j["overshoot_pct"].as_f64().unwrap() <= 2.0, "{j}");
    }

    let quintic = two_link_copy();
    let (code, _, err) = ngpc_in(
        quintic.path(),
        &["tune", "--scenario", "arms/two-link-exact.toml"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("reference.shoulder") && err.contains("\"step\""),
        "{err}"
    );
}

/// What a hostile-input probe of the arm commands found, held: a duration that is not one is
/// refused; a per-joint array is one `--set` value and an integer range sweeps an integer key;
/// `tune --settling-s` offers only the (r, T) an arm controller takes; an encoder in
/// `[sensor.all]` that fits no joint is refused; a label that does not exist is named with the
/// scenario's, and a label with a dot can be addressed.
#[test]
fn what_the_probe_found_is_refused_or_taken() {
    let dir = two_link_copy();
    let d = dir.path();
    let sc = "arms/two-link-exact.toml";
    for bad in ["-1", "0", "nan", "inf", "0.0004"] {
        let (code, _, err) = ngpc_in(d, &["run", sc, "--no-save", &format!("--duration={bad}")]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.contains("--duration"), "{bad}: {err}");
    }
    let out = ok(
        d,
        &[
            "run",
            sc,
            "--no-save",
            "--duration",
            "0.5",
            "--set",
            "plant.start=[0.1,0.2]",
        ],
    );
    assert!(out.contains("set: plant.start = [0.1, 0.2]"), "{out}");
    let out = ok(
        d,
        &[
            "sweep",
            sc,
            "--set",
            "controller[ngpc].order=1:3:3",
            "--set",
            "timing.duration_s=2",
            "--set",
            "plant.start=[0.0,0.0],[0.1,-0.1]",
        ],
    );
    assert!(out.starts_with("6 variants, 24 rows"), "{out}");
    let (code, out, err) = ngpc_in(
        d,
        &["run", sc, "--no-save", "--set", "controller[nope].order=2"],
    );
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("`ngpc`, `pid`"), "{err}");
    let path = d.join(sc);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        &path,
        text.replacen("kind = \"ngpc\"", "kind = \"ngpc\"\nlabel = \"a.b\"", 1),
    )
    .unwrap();
    let out = ok(
        d,
        &[
            "run",
            sc,
            "--no-save",
            "--duration",
            "0.5",
            "--set",
            "controller[a.b].order=2",
        ],
    );
    assert!(out.contains("controller[a.b].order = 2"), "{out}");
    std::fs::write(&path, format!("{text}\n[sensor.all]\ncounts_per_m = 1e5\n")).unwrap();
    let (code, _, err) = ngpc_in(d, &["run", sc, "--no-save"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("sensor.all.counts_per_m") && err.contains("prismatic"),
        "{err}"
    );

    let steps = two_link_steps();
    let out = ok(
        steps.path(),
        &[
            "tune",
            "--scenario",
            sc,
            "--plant",
            "model",
            "--settling-s",
            "0.3",
        ],
    );
    assert!(out.contains("recommended for ngpc: r = "), "{out}");
}
