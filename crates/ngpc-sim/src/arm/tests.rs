//! The arm loop on the model plant, against the closed-loop dynamics the laws promise.

use super::*;
use crate::control::Gains;
use ngpc_core::arm::{ArmDesign, ArmForm, JointPid, observer_bound};
use ngpc_core::reference::Reference;
use ngpc_core::rigid::{Joint, JointKind};

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// A vertical two-link arm (revolute about y, links along x, gravity −z).
fn two_link(m2: f64) -> Chain {
    let link = |x: f64, m: f64| Joint {
        kind: JointKind::Revolute,
        origin_xyz: [x, 0.0, 0.0],
        origin_rot: I3,
        axis: [0.0, 1.0, 0.0],
        mass: m,
        com: [0.25, 0.0, 0.0],
        inertia: [[1e-3, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.02]],
    };
    Chain::new(&[link(0.0, 1.2), link(0.5, m2)], [0.0, 0.0, -9.81]).unwrap()
}

fn design(chain: &Chain, order: usize, horizon_s: f64, rate: f64) -> ArmDesign {
    let g = Gains::new(2, order, horizon_s).unwrap();
    let (k0, k1) = (g.k[0], g.k[1]);
    let n = chain.dof();
    let b = observer_bound(
        chain,
        &[0.0; MAX_DOF][..n],
        &[[-3.2, 3.2]; MAX_DOF][..n],
        &[2.0; MAX_DOF][..n],
        rate,
        64,
    )
    .unwrap();
    ArmDesign {
        k0: [k0; MAX_DOF],
        k1: [k1; MAX_DOF],
        x: b.x,
        pid: [JointPid::default(); MAX_DOF],
    }
}

fn steps(targets: &[(f64, f64)]) -> Vec<JointReference> {
    targets
        .iter()
        .map(|&(from, to)| {
            JointReference::Path(Reference::Step {
                amplitude: to - from,
                time_s: 0.0,
                initial: from,
            })
        })
        .collect()
}

#[test]
fn ngpc_in_the_continuous_loop_gives_each_joint_its_error_polynomial() {
    let chain = two_link(0.8);
    let d = design(&chain, 3, 1.0, 20.0);
    let q0 = [0.1, -0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let refs = steps(&[(0.1, 0.3), (-0.4, -0.4)]);
    let mut job = ArmJob {
        references: &refs,
        loads: &[],
        nominal: &chain,
        period_steps: 1,
        duration_s: 2.0,
        mode: LoopMode::Continuous,
        keep_trace: true,
        poses_every: 0,
        stop: None,
        sink: None,
        sensors: &[],
        seed: 0,
    };
    let mut plant = ArmModelPlant::new(chain, ArmModelConfig::at_rest(q0));
    let mut c = ArmController::new(chain, ArmForm::Ngpc, d).unwrap();
    let trace = run_arm_continuous(&mut plant, &mut c, &mut job).unwrap();
    let (k0, k1) = (d.k0[0], d.k1[0]);
    let (a, w) = (-k1 / 2.0, (k0 - k1 * k1 / 4.0).sqrt());
    for row in &trace.rows {
        let want = 0.2 * (a * row.t).exp() * ((w * row.t).cos() - a / w * (w * row.t).sin());
        assert!(
            ((row.q_ref[0] - row.q[0]) - want).abs() < 1e-9 * 0.2,
            "t {}",
            row.t
        );
        assert!(
            (row.q[1] + 0.4).abs() < 1e-9 * 0.2,
            "joint 2 moved at {}",
            row.t
        );
    }
}

/// A constant load on every joint and a heavier true arm: the integral form holds the
/// reference (sampled loop, 1 ms), NGPC keeps an offset, and the observer's d̂ meets the true d.
#[test]
fn the_integral_form_removes_a_constant_load_that_ngpc_leaves() {
    let nominal = two_link(0.8);
    let truth = two_link(0.96);
    let d = design(&nominal, 3, 1.0, 20.0);
    let q0 = [0.3, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let refs = steps(&[(0.3, 0.3), (0.5, 0.5)]);
    let loads = vec![
        LoadProfile {
            parts: vec![crate::plant::Load::Step {
                force_n: 0.7,
                time_s: 0.0,
            }],
        },
        LoadProfile::default(),
    ];
    let run = |form| {
        let mut job = ArmJob {
            references: &refs,
            loads: &loads,
            nominal: &nominal,
            period_steps: 1,
            duration_s: 6.0,
            mode: LoopMode::Sampled,
            keep_trace: true,
            poses_every: 0,
            stop: None,
            sink: None,
            sensors: &[],
            seed: 0,
        };
        let mut plant = ArmModelPlant::new(truth, ArmModelConfig::at_rest(q0));
        let mut c = ArmController::new(nominal, form, d).unwrap();
        run_arm(&mut plant, &mut c, &mut job).unwrap()
    };
    let integral = run(ArmForm::NgpcIntegral);
    let observer = run(ArmForm::NgpcObserver);
    let ngpc = run(ArmForm::Ngpc);
    let last = integral.last.unwrap();
    for i in 0..2 {
        let e = last.q_ref[i] - last.q[i];
        assert!(e.abs() < 1e-6, "integral: joint {i}: {e}");
        // The last row has no step after it, so no true d: the one before.
        let o = observer.rows[observer.rows.len() - 2];
        assert!((o.q_ref[i] - o.q[i]).abs() < 1e-6, "observer: joint {i}");
        assert!(
            (o.d_hat[i] - o.d_true[i]).abs() < 1e-6,
            "d̂ against d, joint {i}: {} {}",
            o.d_hat[i],
            o.d_true[i]
        );
    }
    let off = ngpc.last.unwrap();
    assert!(
        (off.q_ref[0] - off.q[0]).abs() > 1e-3,
        "ngpc keeps an offset"
    );
}
