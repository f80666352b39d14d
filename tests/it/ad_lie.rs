//! The families' Lie derivatives come from automatic differentiation (`ngpc_core::ad`): here
//! they are held against the derivatives worked by hand (the formulas the families carried
//! before), over a grid of states, to 1e-12 relative (relative to the size of the terms a
//! value sums, where they nearly cancel: a value of 3e-16 made of terms of 1 is rounding).

use ngpc_testbed::model::{
    ControlAffineModel, CubicDamper, DuffingLagModel, DuffingModel, DuffingParams,
};

/// What a model's derivatives are at one state, worked by hand.
struct Hand {
    lie: Vec<f64>,
    /// The size of the terms each `lie` entry sums.
    size: Vec<f64>,
    g1: f64,
    g2: f64,
    grad: Vec<f64>,
}

fn close(what: &str, ad: f64, hand: f64, size: f64) -> f64 {
    let err = if ad == hand {
        0.0
    } else {
        (ad - hand).abs() / hand.abs().max(size).max(f64::MIN_POSITIVE)
    };
    assert!(
        err <= 1e-12,
        "{what}: AD {ad:e}, by hand {hand:e} ({err:e} relative)"
    );
    err
}

/// Checks `m` against `hand` at `x`; the largest relative error.
fn check(name: &str, m: &dyn ControlAffineModel, x: &[f64], hand: Hand) -> f64 {
    let n = m.state_dim();
    let rho = m.relative_degree();
    let d = m.derivatives(x);
    let mut worst: f64 = 0.0;
    let at = format!("{name} at {x:?}");
    for i in 0..=rho {
        worst = worst.max(close(
            &format!("{at}: L_f^{i} h"),
            d.lie[i],
            hand.lie[i],
            hand.size[i],
        ));
    }
    worst = worst.max(close(&format!("{at}: G1"), d.g1, hand.g1, 0.0));
    worst = worst.max(close(&format!("{at}: G2"), d.g2, hand.g2, 0.0));
    for i in 0..n {
        worst = worst.max(close(
            &format!("{at}: grad {i}"),
            d.grad[i],
            hand.grad[i],
            0.0,
        ));
    }
    // The trait's single-value methods say the same.
    let mut lie = [0.0; 9];
    m.lie_derivatives(x, &mut lie[..=rho]);
    assert_eq!(&lie[..=rho], &d.lie[..=rho]);
    assert_eq!((m.input_gain(x), m.disturbance_gain(x)), (d.g1, d.g2));
    worst
}

fn grid() -> impl Iterator<Item = (f64, f64, f64)> {
    (0..11).flat_map(|i| {
        (0..11).flat_map(move |j| {
            (0..5).map(move |k| {
                (
                    -0.05 + 0.01 * i as f64,
                    -1.0 + 0.2 * j as f64,
                    -5.0 + 2.5 * k as f64,
                )
            })
        })
    })
}

#[test]
fn the_families_ad_derivatives_equal_the_hand_derived_ones_to_1e_12() {
    let mut worst: f64 = 0.0;
    let mut states = 0;
    let odd = DuffingParams {
        mass_kg: 0.37,
        damping_ns_m: 1.3,
        f1_n_m: 17.0,
        f3_n_m3: 2.5e4,
        kt_n_per_u: -2.0,
    };
    for p in [DuffingParams::PAPER, DuffingParams::PAPER_PLUS_20, odd] {
        let (m, c, f1, f3, kt) = (p.mass_kg, p.damping_ns_m, p.f1_n_m, p.f3_n_m3, p.kt_n_per_u);
        let duffing = DuffingModel::new(p).unwrap();
        let lag = DuffingLagModel {
            mass_kg: m,
            damping_ns_m: c,
            f1_n_m: f1,
            f3_n_m3: f3,
            kt_n_per_u: kt,
            tau_s: 0.02,
        };
        let damper = CubicDamper {
            mass_kg: m,
            damping_ns_m: c,
            damping3_ns3_m3: f3 * 1e-4,
            kt_n_per_u: kt,
        };
        for (x, v, force) in grid() {
            states += 1;
            let a = -(c * v + f1 * x + f3 * x * x * x) / m;
            let a_size = ((c * v).abs() + (f1 * x).abs() + (f3 * x * x * x).abs()) / m;
            worst = worst.max(check(
                "duffing",
                &duffing,
                &[x, v],
                Hand {
                    lie: vec![x, v, a],
                    size: vec![0.0, 0.0, a_size],
                    g1: kt / m,
                    g2: 1.0 / m,
                    grad: vec![0.0, 1.0],
                },
            ));
            let tau = lag.tau_s;
            let a_lag = (force - c * v - f1 * x - f3 * x * x * x) / m;
            let g = [-(f1 + 3.0 * f3 * x * x) / m, -c / m, 1.0 / m];
            let lag_size = [
                0.0,
                0.0,
                force.abs() / m + a_size,
                (g[0] * v).abs() + (g[1] * a_lag).abs() + (g[2] * force / tau).abs(),
            ];
            worst = worst.max(check(
                "duffing-lag",
                &lag,
                &[x, v, force],
                Hand {
                    lie: vec![x, v, a_lag, g[0] * v + g[1] * a_lag + g[2] * (-force / tau)],
                    size: lag_size.to_vec(),
                    g1: kt / (m * tau),
                    g2: 1.0 / (m * tau),
                    grad: g.to_vec(),
                },
            ));
            let c3 = damper.damping3_ns3_m3;
            worst = worst.max(check(
                "damper",
                &damper,
                &[x, v],
                Hand {
                    lie: vec![v, -(c * v + c3 * v * v * v) / m],
                    size: vec![0.0, ((c * v).abs() + (c3 * v * v * v).abs()) / m],
                    g1: kt / m,
                    g2: 1.0 / m,
                    grad: vec![0.0, 1.0],
                },
            ));
        }
    }
    assert_eq!(states, 3 * 605);
    eprintln!("{states} states × 3 families: worst relative error {worst:e}");
}
