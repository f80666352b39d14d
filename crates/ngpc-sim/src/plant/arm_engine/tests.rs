use std::path::Path;

use nalgebra::{DMatrix, DVector};

use super::*;
use crate::plant::urdf::{ArmOptions, load_arm};

fn arm(file: &str, opts: ArmOptions) -> ArmSpec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models")
        .join(file);
    load_arm(&path, &opts).unwrap().0
}

fn panda() -> ArmSpec {
    arm(
        "panda-like.urdf",
        ArmOptions {
            locked: vec![
                ("panda_finger_joint1".into(), 0.02),
                ("panda_finger_joint2".into(), 0.02),
            ],
            ..Default::default()
        },
    )
}

fn shipped() -> Vec<ArmSpec> {
    vec![
        arm("two-link-arm.urdf", ArmOptions::default()),
        arm("scara-rrp.urdf", ArmOptions::default()),
        panda(),
    ]
}

/// Friction, damping and limits off, from `q0` at rest.
fn bare(q: &[f64], step_s: f64) -> ArmEngineConfig {
    let mut q0 = [0.0; MAX_DOF];
    q0[..q.len()].copy_from_slice(q);
    ArmEngineConfig {
        step_s,
        friction: false,
        damping: false,
        limits: false,
        q0,
        qd0: [0.0; MAX_DOF],
        ..Default::default()
    }
}

/// M(q)⁻¹ (τ − bias(q, q̇)) of the nominal chain (nalgebra's LU).
fn forward(spec: &ArmSpec, q: &[f64], qd: &[f64], tau: &[f64]) -> Vec<f64> {
    let n = spec.dof();
    let m = spec.chain.mass_matrix(q);
    let b = spec.chain.bias(q, qd);
    let mm = DMatrix::from_fn(n, n, |r, c| m[r][c]);
    let rhs = DVector::from_fn(n, |r, _| tau[r] - b[r]);
    mm.lu()
        .solve(&rhs)
        .expect("M is invertible")
        .iter()
        .copied()
        .collect()
}

/// A few poses inside each arm's limits.
fn poses(spec: &ArmSpec) -> Vec<Vec<f64>> {
    let n = spec.dof();
    let mid: Vec<f64> = spec
        .joints
        .iter()
        .map(|j| j.limits.map_or(0.0, |[lo, hi]| 0.5 * (lo + hi)))
        .collect();
    let mut out = vec![mid.clone()];
    for k in 1..=3 {
        out.push(
            (0..n)
                .map(|i| {
                    let [lo, hi] = spec.joints[i].limits.unwrap_or([-3.0, 3.0]);
                    lo + (hi - lo) * (0.2 + 0.6 * ((0.37 * (k * (i + 1)) as f64).sin().abs()))
                })
                .collect(),
        );
    }
    out
}

/// From rest, one step under τ: (q̇₁ − q̇₀)/h is M(q)⁻¹(τ − g(q)) of the nominal chain.
#[test]
fn one_step_from_rest_accelerates_as_the_nominal_model_says() {
    let mut worst: f64 = 0.0;
    for spec in shipped() {
        let n = spec.dof();
        for q in poses(&spec) {
            let mut e = ArmEngine::new(&spec, bare(&q, 1e-3)).unwrap();
            let tau: Vec<f64> = (0..n)
                .map(|i| 0.3 * spec.joints[i].effort * ((i as f64) * 1.7).cos())
                .collect();
            e.command(&tau);
            e.step();
            let qd = e.measure().qd;
            let want = forward(&spec, &q, &[0.0; MAX_DOF], &tau);
            let scale = want.iter().fold(0.0f64, |a, w| a.max(w.abs()));
            for i in 0..n {
                let rel = (qd[i] / 1e-3 - want[i]).abs() / scale;
                worst = worst.max(rel);
                assert!(
                    rel < 1e-9,
                    "{} joint {i} at {q:?}: {} against {}",
                    spec.name,
                    qd[i] / 1e-3,
                    want[i]
                );
            }
        }
    }
    println!("one-step q̈ against M⁻¹(τ − g): worst relative difference {worst:.3e}");
}

/// The body frames are the URDF link frames moved by q: the two-link arm's elbow body sits
/// 0.5 m out along the upper arm, which turns about +y (x towards −z).
#[test]
fn body_poses_are_the_link_frames() {
    let spec = arm("two-link-arm.urdf", ArmOptions::default());
    let e = ArmEngine::new(&spec, bare(&[0.6, -0.4], 1e-3)).unwrap();
    let p = e.body_poses();
    let want = [0.5 * 0.6f64.cos(), 0.0, 1.0 - 0.5 * 0.6f64.sin()];
    for (got, want) in p[1].0.iter().zip(want) {
        assert!((got - want).abs() < 1e-12, "{:?}", p[1].0);
    }
    // The forearm's x axis is turned by q1 + q2 about y.
    let c = 0.2f64.cos();
    assert!((p[1].1[0][0] - c).abs() < 1e-12 && (p[1].1[2][0] + 0.2f64.sin()).abs() < 1e-12);
    let s = e.measure();
    assert_eq!((s.q(), s.qd()), (&[0.6, -0.4][..], &[0.0, 0.0][..]));
}

/// RK4 of q̈ = M(q)⁻¹(τ − C(q, q̇)q̇ − g(q)) over `t_s`.
fn rk4(spec: &ArmSpec, q0: &[f64], tau: &[f64], h: f64, t_s: f64) -> Vec<f64> {
    let n = spec.dof();
    let f = |x: &[f64]| -> Vec<f64> {
        let acc = forward(spec, &x[..n], &x[n..], tau);
        x[n..].iter().copied().chain(acc).collect()
    };
    let mut x: Vec<f64> = q0
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, n))
        .collect();
    let steps = (t_s / h).round() as usize;
    let add = |x: &[f64], k: &[f64], s: f64| -> Vec<f64> {
        x.iter().zip(k).map(|(a, b)| a + s * b).collect()
    };
    for _ in 0..steps {
        let k1 = f(&x);
        let k2 = f(&add(&x, &k1, h / 2.0));
        let k3 = f(&add(&x, &k2, h / 2.0));
        let k4 = f(&add(&x, &k3, h));
        for i in 0..2 * n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    x
}

/// A pose where gravity holds the arm in a stable (or neutral) equilibrium, near `q`: down the
/// potential's gradient g(q).
fn hanging(spec: &ArmSpec, q: &[f64]) -> Vec<f64> {
    let mut q = q.to_vec();
    for _ in 0..20_000 {
        let g = spec.chain.bias(&q, &[0.0; MAX_DOF]);
        for (qi, gi) in q.iter_mut().zip(g) {
            *qi -= 1e-3 * gi;
        }
    }
    q
}

/// The engine's largest joint-position difference from the RK4 reference over `t_s`, at step h.
fn engine_error(
    spec: &ArmSpec,
    q0: &[f64],
    tau: &[f64],
    h: f64,
    t_s: f64,
    reference: &[f64],
) -> f64 {
    let n = spec.dof();
    let mut e = ArmEngine::new(spec, bare(q0, h)).unwrap();
    e.command(tau);
    for _ in 0..(t_s / h).round() as usize {
        e.step();
    }
    let s = e.measure();
    (0..n).fold(0.0, |a, i| a.max((s.q[i] - reference[i]).abs()))
}

/// Over 2 s of a constant torque (friction, damping and limits off) the engine follows the
/// nominal model's RK4 solution with a first-order error: halving the step halves it.
#[test]
fn the_engine_converges_to_the_rk4_solution_at_first_order() {
    for spec in shipped() {
        let n = spec.dof();
        // The two-link arm and the Panda near hanging down (links off, a pendulum swing rather
        // than a tumble from an unstable pose, where 2 s would amplify any difference e^10-fold).
        let q0 = match n {
            2 => vec![1.2, 0.3],
            7 => hanging(&spec, &[0.1, 3.0, 0.1, -0.1, 0.1, 0.1, 0.1]),
            _ => poses(&spec)[1].clone(),
        };
        // Gravity held at the start pose, and a torque for about ±0.5 rad/s² more.
        let g = spec.chain.bias(&q0, &[0.0; MAX_DOF]);
        let m = spec.chain.mass_matrix(&q0);
        let tau: Vec<f64> = (0..n)
            .map(|i| g[i] + 0.1 * m[i][i] * if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let t = 2.0;
        let reference = rk4(&spec, &q0, &tau, 1e-4, t);
        let e1 = engine_error(&spec, &q0, &tau, 1e-3, t, &reference);
        let e2 = engine_error(&spec, &q0, &tau, 5e-4, t, &reference);
        println!(
            "{}: |q − q_rk4| after {t} s: {e1:.3e} at h = 1 ms, {e2:.3e} at 0.5 ms, ratio {:.3}",
            spec.name,
            e1 / e2
        );
        assert!(
            e1 / e2 > 1.7 && e1 / e2 < 2.3,
            "{}: ratio {}",
            spec.name,
            e1 / e2
        );
    }
}

/// The SCARA's first joint alone (the others locked): its axis is vertical, so gravity does
/// not torque it, and its inertia about the axis is M₁₁.
fn scara_first_joint() -> ArmSpec {
    arm(
        "scara-rrp.urdf",
        ArmOptions {
            locked: vec![("j2".into(), 0.3), ("j3".into(), 0.1)],
            ..Default::default()
        },
    )
}

fn run(e: &mut ArmEngine, tau: f64, steps: usize) {
    e.command(&[tau]);
    for _ in 0..steps {
        e.step();
    }
}

#[test]
fn coulomb_friction_holds_below_its_level_and_slides_above_it() {
    let spec = scara_first_joint();
    let f = spec.joints[0].friction;
    let m11 = spec.chain.mass_matrix(&[0.0])[0][0];
    let cfg = ArmEngineConfig {
        damping: false,
        limits: false,
        ..Default::default()
    };
    // Held: 0.9 F for 1 s.
    let mut e = ArmEngine::new(&spec, cfg).unwrap();
    run(&mut e, 0.9 * f, 1000);
    let s = e.measure();
    println!(
        "held at 0.9 F: |q̇| = {:.3e} rad/s, q = {:.3e} rad after 1 s; friction read {:.9} N·m",
        s.qd[0].abs(),
        s.q[0],
        e.joint_friction()[0]
    );
    assert!(s.qd[0].abs() < 1e-9, "{}", s.qd[0]);
    assert!((e.joint_friction()[0] + 0.9 * f).abs() < 1e-9 * f);
    // Sliding: 1.5 F from rest; the acceleration over the second half second.
    let mut e = ArmEngine::new(&spec, cfg).unwrap();
    run(&mut e, 1.5 * f, 500);
    let v0 = e.measure().qd[0];
    run(&mut e, 1.5 * f, 500);
    let a = (e.measure().qd[0] - v0) / 0.5;
    let want = 0.5 * f / m11;
    println!(
        "sliding at 1.5 F: q̈ = {a:.6} rad/s² against (τ − F)/M₁₁ = {want:.6} ({:.2e} relative); \
         friction read {:.6} N·m (F = {f})",
        (a - want).abs() / want,
        e.joint_friction()[0]
    );
    assert!((a - want).abs() < 0.01 * want, "{a} against {want}");
    assert!((e.joint_friction()[0] + f).abs() < 1e-6 * f);
}

#[test]
fn viscous_damping_gives_the_terminal_velocity_tau_over_b() {
    let spec = scara_first_joint();
    let b = spec.joints[0].damping;
    let m11 = spec.chain.mass_matrix(&[0.0])[0][0];
    let cfg = ArmEngineConfig {
        friction: false,
        limits: false,
        ..Default::default()
    };
    let mut e = ArmEngine::new(&spec, cfg).unwrap();
    let tau = 2.0;
    // Twenty time constants M₁₁/b.
    run(&mut e, tau, (20.0 * m11 / b / 1e-3) as usize);
    let v = e.measure().qd[0];
    println!(
        "terminal velocity {v:.9} rad/s against τ/b = {:.9} (time constant {:.3} s); damping \
         read {:.9} N·m",
        tau / b,
        m11 / b,
        e.joint_friction()[0]
    );
    assert!((v - tau / b).abs() < 0.01 * tau / b, "{v}");
    assert!((e.joint_friction()[0] + tau).abs() < 0.01 * tau);
}

#[test]
fn efforts_are_clamped_at_the_urdf_limits() {
    let spec = panda();
    let mut e = ArmEngine::new(
        &spec,
        ArmEngineConfig {
            q0: [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0, 0.0],
            ..Default::default()
        },
    )
    .unwrap();
    let applied = e.command(&[1e3, -1e3, 10.0, f64::NAN, 100.0, -100.0, 1.0]);
    assert_eq!(&applied[..7], &[87.0, -87.0, 10.0, 0.0, 12.0, -12.0, 1.0]);
    // A start outside the limits is refused, naming the joint.
    let err = ArmEngine::new(&spec, ArmEngineConfig::default()).unwrap_err();
    assert!(
        err.contains("joint `panda_joint4`: start position 0 is outside"),
        "{err}"
    );
}

/// Two runs of 2000 steps, everything on, a varying torque: bit for bit the same.
#[test]
fn two_runs_are_bit_identical() {
    let spec = panda();
    let cfg = ArmEngineConfig {
        q0: [0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.4, 0.0],
        ..Default::default()
    };
    let trace = || {
        let mut e = ArmEngine::new(&spec, cfg).unwrap();
        let mut out = Vec::new();
        for k in 0..2000 {
            let t = k as f64 * 1e-3;
            let tau: Vec<f64> = (0..7).map(|i| 5.0 * (3.0 * t + i as f64).sin()).collect();
            e.command(&tau);
            e.step();
            let s = e.measure();
            out.extend(s.q[..7].iter().chain(&s.qd[..7]).map(|v| v.to_bits()));
            out.extend(e.joint_friction()[..7].iter().map(|v| v.to_bits()));
        }
        out
    };
    assert_eq!(trace(), trace());
}

/// Steps per second of the seven-joint engine plant alone at 1 ms (everything on, a torque
/// each step): `cargo test --release --lib -p ngpc-sim arm_engine_speed -- --ignored --nocapture`.
#[test]
#[ignore = "a measurement, not a test"]
fn arm_engine_speed() {
    let spec = panda();
    let cfg = ArmEngineConfig {
        q0: [0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.4, 0.0],
        ..Default::default()
    };
    for pgs in [1, DEFAULT_PGS_ITERATIONS] {
        let cfg = ArmEngineConfig {
            pgs_iterations: pgs,
            ..cfg
        };
        let mut e = ArmEngine::new(&spec, cfg).unwrap();
        let g = spec.chain.bias(&cfg.q0, &[0.0; MAX_DOF]);
        let n = 20_000;
        let start = std::time::Instant::now();
        let mut sum = 0.0;
        for _ in 0..n {
            e.command(&g[..7]);
            e.step();
            sum += e.measure().q[0];
        }
        let dt = start.elapsed().as_secs_f64();
        println!(
            "7-joint arm engine, pgs {pgs}: {n} steps in {dt:.3} s, {:.0} steps/s ({:.2} µs a step; checksum {sum:.6})",
            n as f64 / dt,
            dt / n as f64 * 1e6
        );
    }
}

/// Every Panda joint held by friction (gravity held, then half the friction level on top):
/// the joints' friction constraints are coupled through M(q) and solved by Gauss–Seidel passes,
/// so they creep; measured: 1.7e-3 rad in 1 s with 1 pass, 2.5e-4 with 10 (the default),
/// 2.1e-7 with 100. A single joint is held exactly (the SCARA test above).
#[test]
fn joints_held_together_by_friction_creep_as_the_passes_allow() {
    let spec = panda();
    let q: [f64; 8] = [0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.4, 0.0];
    let g = spec.chain.bias(&q, &[0.0; MAX_DOF]);
    let tau: Vec<f64> = (0..7)
        .map(|i| g[i] + 0.5 * spec.joints[i].friction * if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let drift = |pgs: usize| {
        let cfg = ArmEngineConfig {
            q0: q,
            damping: false,
            limits: false,
            pgs_iterations: pgs,
            ..Default::default()
        };
        let mut e = ArmEngine::new(&spec, cfg).unwrap();
        e.command(&tau);
        for _ in 0..1000 {
            e.step();
        }
        let s = e.measure();
        (0..7).fold(0.0f64, |a, i| a.max((s.q[i] - q[i]).abs()))
    };
    let (d1, d10, d100) = (drift(1), drift(DEFAULT_PGS_ITERATIONS), drift(100));
    println!("held by friction, drift in 1 s: {d1:.2e} (1 pass), {d10:.2e} (10), {d100:.2e} (100)");
    assert!(d10 < 5e-4 && d100 < 1e-6 && d1 > d10, "{d1}, {d10}, {d100}");
    // Without friction the same torques move the arm by far more.
    let cfg = ArmEngineConfig {
        q0: q,
        friction: false,
        damping: false,
        limits: false,
        ..Default::default()
    };
    let mut e = ArmEngine::new(&spec, cfg).unwrap();
    e.command(&tau);
    for _ in 0..1000 {
        e.step();
    }
    let s = e.measure();
    assert!((0..7).any(|i| (s.q[i] - q[i]).abs() > 0.05));
}

/// The SCARA's quill (0.8 kg, sliding down along −z, friction 5 N below its 7.8 N weight)
/// falls onto its lower end stop, q = 0.2 m, and rests there with limits on; without them it
/// falls through.
#[test]
fn the_quill_stops_at_its_urdf_limit() {
    let spec = arm("scara-rrp.urdf", ArmOptions::default());
    let fall = |limits: bool| {
        let mut q0 = [0.0; MAX_DOF];
        q0[2] = 0.1;
        let mut e = ArmEngine::new(
            &spec,
            ArmEngineConfig {
                limits,
                q0,
                ..Default::default()
            },
        )
        .unwrap();
        for _ in 0..1000 {
            e.step();
        }
        (e.measure(), e.joint_friction())
    };
    let (s, f) = fall(true);
    println!(
        "quill on its limit: q = {:.6} m, q̇ = {:.2e} m/s, friction read {:.4} N",
        s.q[2], s.qd[2], f[2]
    );
    assert!(
        (s.q[2] - 0.2).abs() < 1e-3 && s.qd[2].abs() < 1e-6,
        "{:?}",
        s
    );
    assert!(f[2].abs() <= spec.joints[2].friction);
    let (s, _) = fall(false);
    assert!(s.q[2] > 0.5, "{:?}", s);
}

/// A massless body between two joints (a two-axis wrist) steps as the nominal model says.
#[test]
fn a_massless_body_between_joints_steps_as_the_model_says() {
    let text = r#"<robot name="wrist">
  <link name="base"/>
  <joint name="pitch" type="revolute"><parent link="base"/><child link="mid"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
  <link name="mid"/>
  <joint name="roll" type="revolute"><origin xyz="0 0 0.05"/><parent link="mid"/><child link="tool"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
  <link name="tool"><inertial><origin xyz="0.02 0 0.1"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005"/></inertial></link>
</robot>"#;
    let spec = crate::plant::urdf::parse_arm(text, Path::new("w.urdf"), &ArmOptions::default())
        .unwrap()
        .0;
    let q = [0.4, -0.7];
    let mut e = ArmEngine::new(&spec, bare(&q, 1e-3)).unwrap();
    e.command(&[0.3, -0.01]);
    e.step();
    let want = forward(&spec, &q, &[0.0; 2], &[0.3, -0.01]);
    let got = e.measure().qd;
    for i in 0..2 {
        assert!(
            (got[i] / 1e-3 - want[i]).abs() < 1e-9 * want[i].abs().max(1.0),
            "{got:?} {want:?}"
        );
    }
}

/// A payload picked up mid-run: 0.5 kg at the SCARA quill's tip. Its one-step response from
/// rest is that of the chain with the payload lumped in (by the engine's `spec`), and differs
/// from the bare chain's.
#[test]
fn a_payload_added_mid_run_changes_the_dynamics_as_lumped() {
    let spec = arm("scara-rrp.urdf", ArmOptions::default());
    let q = [0.3, -0.8, 0.1];
    let tau = [2.0, -1.0, 5.0];
    let mut e = ArmEngine::new(&spec, bare(&q, 1e-3)).unwrap();
    e.add_payload(3, 0.5, [0.0, 0.0, -0.1]).unwrap();
    assert!((e.spec().chain_joints[2].mass - 1.3).abs() < 1e-15);
    e.command(&tau);
    e.step();
    let got = e.measure().qd;
    let want = forward(e.spec(), &q, &[0.0; 3], &tau);
    let bare_model = forward(&spec, &q, &[0.0; 3], &tau);
    for i in 0..3 {
        assert!(
            (got[i] / 1e-3 - want[i]).abs() < 1e-9 * want[i].abs().max(1.0),
            "{got:?} {want:?}"
        );
    }
    assert!((want[2] - bare_model[2]).abs() > 0.1 * bare_model[2].abs());
    assert!(e.add_payload(4, 1.0, [0.0; 3]).is_err());
    assert!(e.add_payload(1, 0.0, [0.0; 3]).is_err());
}
