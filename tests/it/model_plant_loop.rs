//! Closed loops on the RK4 model plant against analytic error dynamics (eq. 59), the paper's
//! identities (eqs. 29, 33, Lemma 1) and static force balances.

use crate::common::*;

use ngpc_testbed::control::{ControlInput, Controller, RefSample, Start};
use ngpc_testbed::model::DuffingParams;
use ngpc_testbed::plant::{ModelPlant, ModelPlantConfig};
use ngpc_testbed::reference::Reference;
use ngpc_testbed::sim::signals::Signal;

#[test]
fn continuous_ngpc_matches_closed_form_error_dynamics_within_1e_8() {
    let g = gains();
    let mut plant = model_plant(DuffingParams::PAPER, 1e-3);
    let c = ngpc();
    let tr = continuous(&mut plant, c, 1, 5.0);
    let end = 0.01 - analytic_error(g.k[0], g.k[1], 0.01, tr.end_time_s);
    let worst = analytic_deviation(&tr).max((tr.final_output - end).abs());
    assert!(worst < 1e-8, "worst deviation {worst:e} m");
}

fn sampled_deviation(period_steps: u32, step_s: f64) -> f64 {
    let mut plant = model_plant(DuffingParams::PAPER, step_s);
    analytic_deviation(&sampled(&mut plant, ngpc(), period_steps, 5.0))
}

#[test]
fn sampled_ngpc_at_1ms_is_within_2e_5_and_first_order_in_the_period() {
    // Physics at 0.1 ms so that the deviation is the zero-order hold's, not the integrator's.
    let d1 = sampled_deviation(10, 1e-4);
    let d2 = sampled_deviation(5, 1e-4);
    assert!(d1 < 2e-5, "1 ms: {d1:e}");
    let ratio = d1 / d2;
    assert!(
        (1.8..2.2).contains(&ratio),
        "1 ms {d1:e}, 0.5 ms {d2:e}, ratio {ratio}"
    );
}

#[test]
fn observer_with_paper_start_equals_integral_form_in_continuous_mode() {
    // +20 % plant and an unknown constant force, so the estimate has work to do.
    let mut cfg = ModelPlantConfig::new(DuffingParams::PAPER_PLUS_20, 1e-3);
    cfg.load_n = 0.3;
    let a = continuous(
        &mut ModelPlant::new(cfg.clone()),
        observer(Start::Paper),
        1,
        5.0,
    );
    let b = continuous(&mut ModelPlant::new(cfg), integral(Start::Paper), 1, 5.0);
    let worst = max_abs_diff(a.col(Signal::Position), b.col(Signal::Position));
    assert!(worst < 1e-9, "worst {worst:e}");
    let est = max_abs_diff(
        a.col(Signal::DisturbanceEstimate),
        b.col(Signal::DisturbanceEstimate),
    );
    assert!(est < 1e-6, "b̂ differs by {est:e} N");
}

#[test]
fn bumpless_observer_reproduces_plain_ngpc_on_the_nominal_plant() {
    for continuous_mode in [false, true] {
        let run = |c: Box<dyn Controller>| {
            let mut p = model_plant(DuffingParams::PAPER, 1e-3);
            if continuous_mode {
                continuous(&mut p, c, 1, 3.0)
            } else {
                sampled(&mut p, c, 1, 3.0)
            }
        };
        let a = run(ngpc());
        let b = run(observer(Start::Bumpless));
        let worst = max_abs_diff(a.col(Signal::Position), b.col(Signal::Position));
        let est = b
            .col(Signal::DisturbanceEstimate)
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        if continuous_mode {
            // Lemma 1 with e1(0) = 0 and b = 0: the estimate stays zero and the laws coincide.
            assert!(worst < 1e-12, "continuous: {worst:e}");
            assert!(est < 1e-9, "continuous: b̂ up to {est:e}");
        } else {
            // Sampled, the observer sees the zero-order hold's error (the plant's acceleration
            // changes within a period, the observer's model holds it) as a small disturbance.
            assert!(worst < 1e-4, "sampled: {worst:e}");
            assert!(est < 0.05, "sampled: b̂ up to {est:e}");
        }
    }
}

#[test]
fn estimate_converges_to_a_constant_force_at_rate_p0_g2() {
    // Lemma 1: d(b − b̂)/dt = −p0·G2·(b − b̂) along any trajectory; G2 = 1/m (nominal m = 1).
    let b = 0.5;
    let mut cfg = ModelPlantConfig::new(DuffingParams::PAPER, 1e-4);
    cfg.load_n = b;
    let tr = continuous(
        &mut ModelPlant::new(cfg),
        observer(Start::Bumpless),
        10,
        1.0,
    );
    let rate = P0 / DuffingParams::PAPER.mass_kg;
    for (t, est) in tr
        .col(Signal::Time)
        .iter()
        .zip(tr.col(Signal::DisturbanceEstimate))
    {
        let expect = b * (1.0 - (-rate * t).exp());
        assert!((est - expect).abs() < 1e-9, "t {t}: b̂ {est} vs {expect}");
    }
}

#[test]
fn model_error_ngpc_settles_at_the_static_balance_and_integral_forms_at_the_setpoint() {
    let xs = plus20_ngpc_static_position();
    let mut plant = model_plant(DuffingParams::PAPER_PLUS_20, 1e-3);
    let tr = sampled(&mut plant, ngpc(), 1, 10.0);
    let x = tr.final_output;
    assert!(
        ((x - xs) / xs).abs() < 1e-3,
        "ngpc {x} vs static balance {xs}"
    );
    assert!((0.01 - x) > 1e-3, "ngpc keeps a visible offset: {x}");
    for c in [
        integral(Start::Paper),
        integral(Start::Bumpless),
        observer(Start::Bumpless),
        pid_predictive(Start::Paper),
    ] {
        let name = c.kind();
        let mut plant = model_plant(DuffingParams::PAPER_PLUS_20, 1e-3);
        let tr = sampled(&mut plant, c, 1, 10.0);
        let e = 0.01 - tr.final_output;
        assert!(e.abs() < 1e-6, "{name}: offset {e:e}");
    }
}

#[test]
fn pid_predictive_equals_ngpc_integral_term_by_term() {
    let a = pid_predictive(Start::Paper);
    let b = integral(Start::Paper);
    for x in [-0.02, -0.004, 0.0, 0.003, 0.011] {
        for v in [-0.3, 0.0, 0.07] {
            for r in [0.0, 0.01, -0.005] {
                for rd in [0.0, 0.02] {
                    for xi in [-0.01, 0.0, 0.002] {
                        let mut refs = RefSample::constant(r);
                        refs.d[1] = rd;
                        refs.d[2] = -0.4;
                        let state = [x, v];
                        let input = ControlInput {
                            time_s: 0.3,
                            period_s: 1e-3,
                            state: &state,
                            reference: &refs,
                        };
                        let (p, q) = (a.law(&input, xi), b.law(&input, xi));
                        let close =
                            |u: f64, w: f64| (u - w).abs() <= 1e-12 * (1.0 + u.abs().max(w.abs()));
                        for (name, u, w) in [
                            ("u", p.u, q.u),
                            ("P·e", p.p, q.p),
                            ("I·∫e", p.i, q.i),
                            ("D·ė", p.d, q.d),
                            ("−N", p.n, q.n),
                            ("ff", p.ff, q.ff),
                            ("P", p.gain_p, q.gain_p),
                            ("I", p.gain_i, q.gain_i),
                            ("D", p.gain_d, q.gain_d),
                            ("N", p.pred_n, q.pred_n),
                            (
                                "b̂",
                                p.disturbance_estimate.unwrap(),
                                q.disturbance_estimate.unwrap(),
                            ),
                        ] {
                            assert!(
                                close(u, w),
                                "{name}: {u} vs {w} at x {x} v {v} r {r} ξ {xi}"
                            );
                        }
                        assert!(close(
                            a.state_rate(&input, xi, p.u),
                            b.state_rate(&input, xi, q.u)
                        ));
                        assert!(close(a.initial_state(&input), b.initial_state(&input)));
                        // And u is the sum of its terms (eq. 41: P·e + I·∫e + D·ė − N + ff),
                        // to the rounding of the terms.
                        let terms = [p.p, p.i, p.d, p.n, p.ff];
                        let sum: f64 = terms.iter().sum();
                        let scale: f64 = terms.iter().map(|t| t.abs()).sum();
                        assert!(
                            (p.u - sum).abs() <= 1e-12 * (1.0 + scale),
                            "u {} vs its terms' sum {sum} at x {x} v {v} r {r} ξ {xi}",
                            p.u
                        );
                    }
                }
            }
        }
    }
    // And in closed loop the trajectories coincide.
    let ta = sampled(
        &mut model_plant(DuffingParams::PAPER_PLUS_20, 1e-3),
        pid_predictive(Start::Paper),
        1,
        3.0,
    );
    let tb = sampled(
        &mut model_plant(DuffingParams::PAPER_PLUS_20, 1e-3),
        integral(Start::Paper),
        1,
        3.0,
    );
    let worst = max_abs_diff(ta.col(Signal::Position), tb.col(Signal::Position));
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn the_paper_start_overshoots_on_the_exact_nominal_plant_and_the_bumpless_start_does_not() {
    let g = gains();
    let r = Reference::step(0.01);
    let run = |c: Box<dyn Controller>| {
        let mut p = model_plant(DuffingParams::PAPER, 1e-4);
        let tr = continuous(&mut p, c, 10, 10.0);
        tr.recompute_metrics(&r)
    };
    let bumpless = run(observer(Start::Bumpless));
    let paper = run(integral(Start::Paper));
    let paper_obs = run(observer(Start::Paper));
    // Bumpless on the exact plant is plain NGPC: the overshoot of e'' + k1 e' + k0 e = 0.
    let zeta = g.k[1] / (2.0 * g.k[0].sqrt());
    let analytic = 100.0 * (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    let ob = bumpless.overshoot_pct.unwrap();
    eprintln!(
        "overshoot: bumpless {ob:.3} % (analytic {analytic:.3} %), paper start {:.3} % (integral form), {:.3} % (observer)",
        paper.overshoot_pct.unwrap(),
        paper_obs.overshoot_pct.unwrap()
    );
    assert!(
        (ob - analytic).abs() < 0.02,
        "bumpless {ob} % vs analytic {analytic} %"
    );
    let op = paper.overshoot_pct.unwrap();
    assert!(op > ob + 5.0, "paper start {op} % vs bumpless {ob} %");
    assert!((paper_obs.overshoot_pct.unwrap() - op).abs() < 0.5);
}

#[test]
fn metrics_match_the_analytic_second_order_response() {
    let g = gains();
    let mut plant = model_plant(DuffingParams::PAPER, 1e-4);
    let tr = continuous(&mut plant, ngpc(), 10, 5.0);
    let m = tr.recompute_metrics(&Reference::step(0.01));
    // Settling: the last time |e(t)| leaves 2 % of the step, from the closed form on a fine grid.
    let band = 0.02 * 0.01;
    let mut last_out = 0.0;
    let mut t: f64 = 0.0;
    while t < 5.0 {
        if analytic_error(g.k[0], g.k[1], 0.01, t).abs() > band {
            last_out = t;
        }
        t += 1e-6;
    }
    let ts = m.settling_time_s.unwrap();
    assert!(
        (ts - last_out).abs() <= 1.1e-3,
        "settling {ts} vs analytic {last_out}"
    );
    // IAE of the closed form, by the same rectangle rule on a much finer grid.
    let iae: f64 = (0..5_000_000)
        .map(|k| analytic_error(g.k[0], g.k[1], 0.01, k as f64 * 1e-6).abs() * 1e-6)
        .sum();
    assert!(((m.iae - iae) / iae).abs() < 1e-2, "IAE {} vs {iae}", m.iae);
    assert!(m.steady_state_error < 1e-9);
    assert!(m.final_disturbance_estimate_n.is_none());
    // At rest at the setpoint the actuator holds the spring: u = f1·r + f3·r³ = 1.5.
    let u_end = *tr.col(Signal::UCommanded).last().unwrap();
    assert!((u_end - 1.5).abs() < 1e-6, "{u_end}");
    assert!(m.max_abs_u >= u_end);
}

#[test]
fn pi_predictive_equals_the_integral_form_for_relative_degree_one() {
    use ngpc_testbed::control::{DisturbanceMode, Gains, Ngpc, PiPredictive};
    use ngpc_testbed::model::CubicDamper;
    let m = CubicDamper {
        mass_kg: 2.0,
        damping_ns_m: 3.0,
        damping3_ns3_m3: 40.0,
        kt_n_per_u: 0.5,
    };
    let g = Gains::new(1, 2, 0.5).unwrap();
    let pi = PiPredictive::new(m, &g, 6.0, Start::Paper).unwrap();
    let ng = Ngpc::new(
        m,
        g.clone(),
        DisturbanceMode::Integral {
            p0: 6.0,
            start: Start::Paper,
        },
    )
    .unwrap();
    for v in [-0.5, 0.0, 0.2, 1.3] {
        for r in [0.0, 0.7] {
            for xi in [-0.2, 0.0, 0.4] {
                let mut refs = RefSample::constant(r);
                refs.d[1] = 0.1;
                let state = [0.3, v]; // (position, velocity): the output is v
                let input = ControlInput {
                    time_s: 0.0,
                    period_s: 1e-3,
                    state: &state,
                    reference: &refs,
                };
                let (a, b) = (pi.law(&input, xi), ng.law(&input, xi));
                for (u, w) in [
                    (a.u, b.u),
                    (a.p, b.p),
                    (a.i, b.i),
                    (a.n, b.n),
                    (a.ff, b.ff),
                    (a.gain_p, b.gain_p),
                    (a.gain_i, b.gain_i),
                ] {
                    assert!((u - w).abs() <= 1e-12 * (1.0 + u.abs()), "{u} vs {w}");
                }
                // P = (k0 + p0·G2)/G1 and I = G2·k0·p0/G1 (eq. 40) with G1 = kt/m, G2 = 1/m.
                let (g1, g2) = (m.kt_n_per_u / m.mass_kg, 1.0 / m.mass_kg);
                assert!((a.gain_p - (g.k[0] + 6.0 * g2) / g1).abs() < 1e-12);
                assert!((a.gain_i - g2 * g.k[0] * 6.0 / g1).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn observer_terms_satisfy_the_paper_identities() {
    // l·f = p0·L_f^ρ h, l·g1 = p0·G1, l·g2 = p0·G2 (section 4, after eq. 26).
    use ngpc_testbed::model::{ControlAffineModel, observer_terms};
    let model = nominal();
    for x in [[0.0, 0.0], [0.01, -0.2], [-0.03, 0.5]] {
        let t = observer_terms(&model, P0, &x);
        let mut lie = [0.0; 3];
        model.lie_derivatives(&x, &mut lie);
        assert!((t.lf - P0 * lie[2]).abs() < 1e-12);
        assert!((t.lg1 - P0 * model.input_gain(&x)).abs() < 1e-12);
        assert!((t.lg2 - P0 * model.disturbance_gain(&x)).abs() < 1e-12);
    }
}

#[test]
fn smooth_step_reference_has_continuous_derivatives_and_analytic_values() {
    let r = Reference::SmoothStep {
        amplitude: 0.02,
        start_s: 0.5,
        duration_s: 0.4,
        initial: 0.001,
    };
    // Ends: value and all derivatives continuous.
    for t in [0.5, 0.9] {
        let (a, b) = (r.sample(t - 1e-9), r.sample(t + 1e-9));
        for j in 0..=4 {
            let scale = 0.02 / 0.4f64.powi(j as i32);
            assert!(
                (a.d[j] - b.d[j]).abs() < 1e-6 * scale.max(1.0),
                "t {t} j {j}: {} vs {}",
                a.d[j],
                b.d[j]
            );
        }
    }
    // Derivatives agree with central differences of the value.
    for t in [0.55, 0.7, 0.81] {
        let h = 1e-6;
        for j in 0..4 {
            let fd = (r.sample(t + h).d[j] - r.sample(t - h).d[j]) / (2.0 * h);
            let an = r.sample(t).d[j + 1];
            assert!(
                (fd - an).abs() < 1e-5 * (1.0 + an.abs()),
                "t {t} j {j}: fd {fd} vs {an}"
            );
        }
    }
    // Midpoint is half-way by symmetry.
    assert!((r.sample(0.7).d[0] - (0.001 + 0.01)).abs() < 1e-15);
    let s = Reference::Sine {
        amplitude: 0.01,
        frequency_hz: 2.0,
        phase_rad: 0.3,
        offset: 0.0,
    };
    let w = std::f64::consts::TAU * 2.0;
    let v = s.sample(0.1);
    assert!((v.d[2] + w * w * v.d[0]).abs() < 1e-12);
}

#[test]
fn coulomb_friction_on_the_model_plant_sticks_below_and_slides_above_b0() {
    use ngpc_testbed::plant::Plant;
    let mut cfg = ModelPlantConfig::new(free_params(), 1e-3);
    cfg.coulomb_n = 0.2;
    // Below b0: stuck, friction equal and opposite.
    let mut p = ModelPlant::new(cfg.clone());
    p.command(0.19);
    for _ in 0..1000 {
        p.step();
    }
    assert_eq!(p.measure().velocity_m_s(), 0.0);
    assert!((p.truth().friction_force_n + 0.19).abs() < 1e-15);
    // Above: a = (F − b0)/m.
    let mut p = ModelPlant::new(cfg.clone());
    p.command(0.5);
    for _ in 0..1000 {
        p.step();
    }
    assert!((p.measure().velocity_m_s() - 0.3).abs() < 1e-12);
    // Coast-down from 0.3 m/s stops at v0·m/b0 = 1.5 s and stays.
    let mut c2 = cfg;
    c2.initial_state[1] = 0.3;
    let mut p = ModelPlant::new(c2);
    p.command(0.0);
    let mut stop = None;
    for k in 0..3000 {
        p.step();
        if stop.is_none() && p.measure().velocity_m_s() == 0.0 {
            stop = Some((k + 1) as f64 * 1e-3);
        }
    }
    assert!((stop.unwrap() - 1.5).abs() <= 1e-3 + 1e-12, "{stop:?}");
    // Distance v0²/(2·b0/m) = 0.225 m, exact at the located stop.
    assert!(
        (p.measure().position_m() - 0.225).abs() < 1e-9,
        "{}",
        p.measure().position_m()
    );
}
