//! The robot work held to what the issue promises, on the shipped arms: NGPC's decoupled error
//! dynamics on the nominal model plant, ref. [30]'s observer at its guaranteed rate, the
//! engine against the model plant, the friction and payload table on the engine, and `ngpc
//! run` on an arm scenario as a user meets it.

#![allow(clippy::needless_range_loop)] // joint-indexed checks read best with indices

use std::path::PathBuf;

use ngpc_core::arm::linalg::{self, Vec8};
use ngpc_core::arm::{ArmController, ArmDesign, ArmForm, JointPid, observer_bound};
use ngpc_core::reference::Reference;
use ngpc_core::rigid::MAX_DOF;
use ngpc_testbed::plant::LoadProfile;
use ngpc_testbed::plant::urdf::{ArmOptions, load_arm};
use ngpc_testbed::scenario::arm::ArmScenario;
use ngpc_testbed::sim::LoopMode;
use ngpc_testbed::sim::arm::{
    ArmJob, ArmModelConfig, ArmModelPlant, JointReference, run_arm_continuous,
};
use ngpc_testbed::sim::control::Gains;
use ngpc_testbed::study::arm::{ArmJobRequest, ArmOutputs, execute};

use crate::common::{ngpc_in, read_json, root};

/// The three shipped arms, as the scenarios load them (the Panda's fingers locked), with a
/// start pose inside their limits.
fn arms() -> Vec<(&'static str, ngpc_testbed::plant::ArmSpec, Vec8)> {
    let fingers = vec![
        ("panda_finger_joint1".to_owned(), 0.0),
        ("panda_finger_joint2".to_owned(), 0.0),
    ];
    [
        ("two-link-arm", Vec::new(), vec![0.2, -0.3]),
        ("scara-rrp", Vec::new(), vec![0.3, -0.5, 0.1]),
        (
            "panda-like",
            fingers,
            vec![0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
        ),
    ]
    .into_iter()
    .map(|(name, locked, q0)| {
        let path = root().join("models").join(format!("{name}.urdf"));
        let opts = ArmOptions {
            locked,
            ..Default::default()
        };
        let (spec, warnings) = load_arm(&path, &opts).unwrap();
        assert!(warnings.is_empty(), "{name}: {warnings:?}");
        let mut start = [0.0; MAX_DOF];
        start[..q0.len()].copy_from_slice(&q0);
        (name, spec, start)
    })
    .collect()
}

/// r = 3, T = 1 s on every joint (the paper's k0 = 280/3, k1 = 16), X for `rate`.
fn design(spec: &ngpc_testbed::plant::ArmSpec, q0: &Vec8, rate: f64) -> ArmDesign {
    let g = Gains::new(2, 3, 1.0).unwrap();
    let n = spec.dof();
    let ranges: Vec<[f64; 2]> = spec
        .joints
        .iter()
        .map(|j| j.limits.unwrap_or([-3.1, 3.1]))
        .collect();
    let b = observer_bound(&spec.chain, &q0[..n], &ranges, &vec![1.0; n], rate, 256).unwrap();
    ArmDesign {
        k0: [g.k[0]; MAX_DOF],
        k1: [g.k[1]; MAX_DOF],
        x: b.x,
        pid: [JointPid::default(); MAX_DOF],
    }
}

fn holds(start: &Vec8, n: usize) -> Vec<JointReference> {
    (0..n)
        .map(|i| {
            JointReference::Path(Reference::Step {
                amplitude: 0.0,
                time_s: 0.0,
                initial: start[i],
            })
        })
        .collect()
}

fn job<'a>(
    refs: &'a [JointReference],
    loads: &'a [LoadProfile],
    nominal: &'a ngpc_core::rigid::Chain,
    mode: LoopMode,
    duration_s: f64,
) -> ArmJob<'a> {
    ArmJob {
        references: refs,
        loads,
        nominal,
        period_steps: 1,
        duration_s,
        mode,
        keep_trace: true,
        poses_every: 0,
        stop: None,
        sink: None,
        sensors: &[],
        seed: 0,
    }
}

/// On the nominal model plant in the continuous loop, a step on one joint: that joint's error
/// is the solution of ë + k1 ė + k0 e = 0 to 1e-9 of the step, and no other joint's error
/// leaves 1e-9 of it — for every joint of the two-link, the SCARA and the seven-joint arm.
#[test]
fn ngpc_decouples_every_joint_of_the_shipped_arms() {
    for (name, spec, start) in arms() {
        let n = spec.dof();
        let d = design(&spec, &start, 20.0);
        let (k0, k1) = (d.k0[0], d.k1[0]);
        let (a, w) = (-k1 / 2.0, (k0 - k1 * k1 / 4.0).sqrt());
        for j in 0..n {
            let step = if spec.joints[j].kind == ngpc_core::rigid::JointKind::Prismatic {
                0.05
            } else {
                0.2
            };
            let mut refs = holds(&start, n);
            refs[j] = JointReference::Path(Reference::Step {
                amplitude: step,
                time_s: 0.0,
                initial: start[j],
            });
            let mut plant = ArmModelPlant::new(spec.chain, ArmModelConfig::at_rest(start));
            let mut c = ArmController::new(spec.chain, ArmForm::Ngpc, d).unwrap();
            let tr = run_arm_continuous(
                &mut plant,
                &mut c,
                &mut job(&refs, &[], &spec.chain, LoopMode::Continuous, 1.5),
            )
            .unwrap();
            let (mut own, mut others) = (0.0f64, 0.0f64);
            for row in &tr.rows {
                let want =
                    step * (a * row.t).exp() * ((w * row.t).cos() - a / w * (w * row.t).sin());
                for i in 0..n {
                    let e = row.q_ref[i] - row.q[i];
                    if i == j {
                        own = own.max((e - want).abs());
                    } else {
                        others = others.max(e.abs());
                    }
                }
            }
            eprintln!(
                "{name} joint {j}: own {:.2e}, others {:.2e} of the step",
                own / step,
                others / step
            );
            assert!(
                own <= 1e-9 * step,
                "{name} joint {j}: its error is {own} off its polynomial"
            );
            assert!(
                others <= 1e-9 * step,
                "{name} joint {j}: the others moved {others}"
            );
        }
    }
}

/// A constant torque on every joint of the seven-joint arm, held at its pose by NGPC with
/// ref. [30]'s observer: |X^{1/2}(d − d̂)| decays at least at the rate the chosen X guarantees.
#[test]
fn the_observer_converges_at_least_at_its_guaranteed_rate_on_the_seven_joint_arm() {
    let (_, spec, start) = arms().pop().unwrap();
    let n = spec.dof();
    let rate = 20.0;
    let ranges: Vec<[f64; 2]> = spec.joints.iter().map(|j| j.limits.unwrap()).collect();
    let bound =
        observer_bound(&spec.chain, &start[..n], &ranges, &vec![1.0; n], rate, 512).unwrap();
    let d = design(&spec, &start, rate);
    let dist: Vec8 = core::array::from_fn(|i| if i < n { 2.0 - 0.3 * i as f64 } else { 0.0 });
    let loads: Vec<LoadProfile> = (0..n)
        .map(|i| LoadProfile {
            parts: vec![ngpc_testbed::plant::Load::Step {
                time_s: 0.0,
                force_n: dist[i],
            }],
        })
        .collect();
    let refs = holds(&start, n);
    let mut plant = ArmModelPlant::new(spec.chain, ArmModelConfig::at_rest(start));
    let mut c = ArmController::new(spec.chain, ArmForm::NgpcObserver, d).unwrap();
    let tr = run_arm_continuous(
        &mut plant,
        &mut c,
        &mut job(&refs, &loads, &spec.chain, LoopMode::Continuous, 1.0),
    )
    .unwrap();
    let norm = |row: &ngpc_testbed::sim::arm::ArmRow| -> f64 {
        (0..n)
            .map(|i| d.x[i] * (dist[i] - row.d_hat[i]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let u0 = norm(&tr.rows[0]);
    for row in &tr.rows {
        assert!(
            norm(row) <= u0 * (-bound.rate * row.t).exp() * (1.0 + 1e-9),
            "at {} s",
            row.t
        );
    }
    // The measured rate over the first 0.2 s, beside the bound (the closing note quotes both).
    let at = tr.rows.iter().find(|r| r.t >= 0.2).unwrap();
    let measured = -(norm(at) / u0).ln() / at.t;
    eprintln!(
        "seven-joint observer: measured rate {measured:.3} /s, guaranteed {:.3} /s",
        bound.rate
    );
    assert!(measured >= bound.rate);
}

/// With friction, damping and limits off the engine and the model plant run the same closed
/// loop; their difference is the engine's first-order integrator: it halves with the step.
#[test]
fn engine_and_model_plant_agree_to_the_engines_order_with_friction_off() {
    let sc = ArmScenario::load(&root().join("models/arms/two-link-exact.toml")).unwrap();
    let diff = |step_s: f64| {
        let mut sc = sc.clone();
        sc.step_s = step_s;
        sc.period_steps = 1;
        let req = ArmJobRequest {
            plants: &[
                ngpc_testbed::plant::PlantKind::Engine,
                ngpc_testbed::plant::PlantKind::Model,
            ],
            only: &["ngpc".to_owned()],
            duration_s: Some(2.0),
            stop: None,
            outputs: &ArmOutputs::default(),
            keep_traces: true,
        };
        let done = execute(&sc, &req).unwrap();
        let (e, m) = (&done.runs[0].trace.rows, &done.runs[1].trace.rows);
        assert_eq!(e.len(), m.len());
        e.iter()
            .zip(m)
            .flat_map(|(a, b)| (0..2).map(move |i| (a.q[i] - b.q[i]).abs()))
            .fold(0.0, f64::max)
    };
    let (d1, d2) = (diff(1e-3), diff(5e-4));
    eprintln!(
        "engine − model, max |Δq|: {d1:.3e} rad at 1 ms, {d2:.3e} rad at 0.5 ms, ratio {:.3}",
        d1 / d2
    );
    assert!(d1 < 1e-3, "{d1}");
    assert!(
        (1.7..2.3).contains(&(d1 / d2)),
        "first order: ratio {}",
        d1 / d2
    );
}

/// NGPC's offset at rest, e = −K0⁻¹M(q)⁻¹d, for the disturbance d = g_nom(q) − g_true(q) + f
/// the payload error and a joint friction f leave (q̈ = q̇ = 0), from the plant's and the
/// model's chains alone.
fn predicted_offset(sc: &ArmScenario, q: &Vec8, f: &Vec8) -> Vec8 {
    let n = sc.spec.dof();
    let g_nom = sc.nominal.bias(q, &[0.0; MAX_DOF]);
    let g_true = sc.plant_chain.bias(q, &[0.0; MAX_DOF]);
    let d: Vec8 = core::array::from_fn(|i| g_nom[i] - g_true[i] + f[i]);
    let l = linalg::cholesky(&sc.nominal.mass_matrix(q), n).unwrap();
    let mid = linalg::cholesky_solve(&l, &d, n);
    core::array::from_fn(|i| {
        if i < n {
            -mid[i] / sc.controllers[0].design.k0[i]
        } else {
            0.0
        }
    })
}

/// The friction and payload table on the engine (the two-link arm, 1.2 kg carried where the
/// model has 1.0 kg, joint Coulomb friction on, observer rate 40 /s): the observer and integral
/// forms end within 1e-6 rad; NGPC alone keeps the offset −K0⁻¹M⁻¹d. Friction off, d is the
/// payload's weight error alone and the offset is predicted to 0.1 %; friction on, the friction
/// that would explain the measured offset is one the joints can give (|f_i| ≤ the URDF's
/// level). The per-joint PID runs beside them. On the SCARA (its quill's observer at 200 /s)
/// and the seven-joint arm (its wrist at 400 and 800 /s) both forms end within 1e-6 rad on
/// every joint too, in 40 s runs: their light joints stick against their friction and take the
/// last microradians in stick-slip (docs/robots.md gives the numbers).
#[test]
fn on_the_engine_the_observer_and_integral_forms_remove_friction_and_payload_error() {
    let mut sc =
        ArmScenario::load(&root().join("models/arms/two-link-payload-error.toml")).unwrap();
    let run = |sc: &ArmScenario| {
        let req = ArmJobRequest {
            plants: &[ngpc_testbed::plant::PlantKind::Engine],
            only: &[],
            duration_s: None,
            stop: None,
            outputs: &ArmOutputs::default(),
            keep_traces: false,
        };
        execute(sc, &req).unwrap()
    };
    for r in &run(&sc).runs {
        let last = r.trace.last.unwrap();
        let e: Vec8 = core::array::from_fn(|i| {
            if i < 2 {
                last.q_ref[i] - last.q[i]
            } else {
                0.0
            }
        });
        eprintln!("{}: final e = {:?}", r.label, &e[..2]);
        match r.label.as_str() {
            "ngpc-observer" | "ngpc-integral" => {
                assert!(e[..2].iter().all(|x| x.abs() <= 1e-6), "{}: {e:?}", r.label);
            }
            "ngpc" => {
                // The friction that explains the offset: f = −M K0 e − (g_nom − g_true).
                let m = sc.nominal.mass_matrix(&last.q);
                let g_nom = sc.nominal.bias(&last.q, &[0.0; MAX_DOF]);
                let g_true = sc.plant_chain.bias(&last.q, &[0.0; MAX_DOF]);
                for i in 0..2 {
                    let mk0e: f64 = (0..2)
                        .map(|j| m[i][j] * sc.controllers[0].design.k0[j] * e[j])
                        .sum();
                    let f = -mk0e - (g_nom[i] - g_true[i]);
                    let level = sc.spec.joints[i].friction;
                    eprintln!("ngpc joint {i}: implied friction {f:.4} N·m, level {level}");
                    assert!(
                        f.abs() <= level * (1.0 + 1e-6),
                        "joint {i}: {f} beyond ±{level}"
                    );
                }
            }
            _ => {}
        }
    }
    for arm in ["scara", "panda"] {
        let other =
            ArmScenario::load(&root().join(format!("models/arms/{arm}-payload-error.toml")))
                .unwrap();
        let done = run(&other);
        let worst = |label: &str| {
            let r = done.runs.iter().find(|r| r.label == label).unwrap();
            let last = r.trace.last.unwrap();
            (0..other.spec.dof())
                .map(|i| (last.q_ref[i] - last.q[i]).abs())
                .fold(0.0, f64::max)
        };
        let ngpc = worst("ngpc");
        // Their light joints (the SCARA's quill, the wrist) at a faster `observer_rate` per
        // joint, and 40 s: the last microradians are stick-slip.
        for label in ["ngpc-observer", "ngpc-integral"] {
            eprintln!(
                "{arm}: {label} final |e| {:.3e}, ngpc {ngpc:.3e}",
                worst(label)
            );
            assert!(worst(label) <= 1e-6, "{arm}: {label}: {}", worst(label));
        }
    }
    sc.friction = false;
    let done = run(&sc);
    let ngpc = done.runs.iter().find(|r| r.label == "ngpc").unwrap();
    let last = ngpc.trace.last.unwrap();
    let want = predicted_offset(&sc, &last.q, &[0.0; MAX_DOF]);
    for i in 0..2 {
        let e = last.q_ref[i] - last.q[i];
        eprintln!(
            "ngpc offset joint {i}, friction off: measured {e:.6e}, predicted {:.6e}",
            want[i]
        );
        assert!((e - want[i]).abs() <= 1e-3 * want[i].abs(), "joint {i}");
    }
}

fn scratch() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// `ngpc run` on an arm scenario: the table per joint and its worst, the CSV's columns per
/// joint with units, the summary's joints, a recording that decodes whole.
#[test]
fn ngpc_run_on_an_arm_scenario_writes_every_joint() {
    let dir = scratch();
    let sc = root().join("models/arms/two-link-friction.toml");
    let (code, out, err) = ngpc_in(
        dir.path(),
        &[
            "run",
            sc.to_str().unwrap(),
            "--controller",
            "ngpc-observer",
            "--csv",
            "a.csv",
            "--summary",
            "a.json",
            "--save",
            "a.rrd",
            "--plot",
            "a.svg",
            "--duration",
            "1",
        ],
    );
    assert_eq!(code, 0, "{err}");
    // The picture: a row per joint, each with its three plots, the legend naming what is drawn.
    let svg = std::fs::read_to_string(dir.path().join("a.svg")).unwrap();
    for text in [
        "shoulder: q and reference y_d",
        "elbow: d^ and true d",
        "elbow: effort tau (applied)",
        "ngpc-observer",
        "true d, engine",
    ] {
        assert!(svg.contains(text), "{text} in the picture");
    }
    assert!(!svg.contains("true d, model"), "no model plant ran");
    assert!(out.contains("ngpc-observer    engine  shoulder"), "{out}");
    assert!(out.contains("(worst)"), "{out}");
    assert!(out.contains("guaranteed observer rate"), "{out}");
    let csv = std::fs::read_to_string(dir.path().join("a.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "q_shoulder[rad]",
        "tau_elbow[N·m]",
        "d_hat_elbow[N·m]",
        "d_true_shoulder[N·m]",
    ] {
        assert!(header.split(',').any(|h| h == col), "{col} in {header}");
    }
    assert_eq!(
        csv.lines().count(),
        1 + 1001,
        "a row per tick of 1 s at 1 ms"
    );
    let json = read_json(&dir.path().join("a.json"));
    let joints = json[0]["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 2);
    assert_eq!(joints[1]["joint"], "elbow");
    assert!(json[0]["worst"]["iae"].as_f64().unwrap() >= joints[0]["iae"].as_f64().unwrap());
    let n = ngpc_testbed::output::recording::verify(&dir.path().join("a.rrd")).unwrap();
    assert!(n > 10, "{n} messages");
}

/// Bad input on an arm scenario: one error naming the file, the line and the key with what is
/// allowed, exit 2, and nothing written.
#[test]
fn an_arm_scenario_with_a_wrong_joint_or_flag_is_refused_by_name() {
    let dir = scratch();
    let text = std::fs::read_to_string(root().join("models/arms/two-link-friction.toml"))
        .unwrap()
        .replace(
            "../two-link-arm.urdf",
            &root()
                .join("models/two-link-arm.urdf")
                .display()
                .to_string(),
        )
        .replace("[reference.elbow]", "[reference.elbw]");
    let p: PathBuf = dir.path().join("bad.toml");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = ngpc_in(dir.path(), &["run", p.to_str().unwrap(), "--csv", "x.csv"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("bad.toml:") && err.contains("reference.elbw"),
        "{err}"
    );
    assert!(err.contains("`shoulder`, `elbow`"), "{err}");
    assert!(!dir.path().join("x.csv").exists());
    let sc = root().join("models/arms/two-link-exact.toml");
    let (code, _, err) = ngpc_in(
        dir.path(),
        &["run", sc.to_str().unwrap(), "--set", "controller.ordr=2"],
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("--set controller.ordr=2") && err.contains("order"),
        "{err}"
    );
}

/// A published Panda URDF (franka_ros's, as PyBullet ships it: meshes not present, a mimic
/// finger, safety controllers, materials in collisions) run as published: the seven arm
/// joints controlled, the fingers locked; every missing mesh is a warning naming it, and NGPC
/// tracks its quintic on the engine.
#[test]
fn a_published_seven_joint_urdf_with_meshes_runs_as_published() {
    let dir = scratch();
    let sc = root().join("tests/fixtures/public-panda/panda-published.toml");
    let (code, out, err) = ngpc_in(
        dir.path(),
        &[
            "run",
            sc.to_str().unwrap(),
            "--controller",
            "ngpc",
            "--no-save",
            "--summary",
            "s.json",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("7 joints: panda_joint1,"), "{out}");
    assert!(
        err.contains("mesh `package://meshes/visual/link1.obj` not found"),
        "{err}"
    );
    assert!(
        err.contains("panda.urdf:"),
        "warnings name the file and line: {err}"
    );
    let json = read_json(&dir.path().join("s.json"));
    let worst = json[0]["worst"]["steady_state_error"].as_f64().unwrap();
    assert!(worst < 1e-6, "worst steady-state error {worst}");
}

/// What a held-out probe of public arms found, each now told by name: a joint whose damping
/// the model plant's RK4 cannot integrate at the step (refused before any run, with the step
/// that fits; the engine runs it), a controlled joint that mimics another controlled one
/// (refused: the laws do not couple joints), a reference beyond a joint's limits (warned).
#[test]
fn a_stiff_damping_a_coupled_mimic_and_an_unreachable_reference_are_told_by_name() {
    let dir = scratch();
    let urdf = std::fs::read_to_string(root().join("models/two-link-arm.urdf")).unwrap();
    let scenario = std::fs::read_to_string(root().join("models/arms/two-link-friction.toml"))
        .unwrap()
        .replace("../two-link-arm.urdf", "arm.urdf");
    let run = |urdf_text: String, scenario_text: String, plant: &str| {
        std::fs::write(dir.path().join("arm.urdf"), urdf_text).unwrap();
        std::fs::write(dir.path().join("arm.toml"), scenario_text).unwrap();
        ngpc_in(
            dir.path(),
            &[
                "run",
                "arm.toml",
                "--plant",
                plant,
                "--no-save",
                "--duration",
                "0.5",
            ],
        )
    };
    let stiff = urdf.replace(
        r#"damping="0.05" friction="0.1""#,
        r#"damping="500" friction="0.1""#,
    );
    assert_ne!(stiff, urdf);
    let (code, _, err) = run(stiff.clone(), scenario.clone(), "model");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("joint `elbow`") && err.contains("timing.step_s <="),
        "{err}"
    );
    let (code, _, err) = run(stiff, scenario.clone(), "engine");
    assert_eq!(code, 0, "the engine treats damping implicitly: {err}");
    let coupled = urdf.replace(
        r#"<dynamics damping="0.05" friction="0.1"/>"#,
        r#"<dynamics damping="0.05" friction="0.1"/><mimic joint="shoulder"/>"#,
    );
    assert_ne!(coupled, urdf);
    let (code, _, err) = run(coupled, scenario.clone(), "engine");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("arm.urdf") && err.contains("mimics `shoulder`"),
        "{err}"
    );
    let far = scenario.replace("amplitude = -0.4", "amplitude = -3.5");
    assert_ne!(far, scenario);
    let (code, _, err) = run(urdf, far, "engine");
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("reference.elbow spans -3.5 to 0, beyond the joint's URDF limits"),
        "{err}"
    );
}
