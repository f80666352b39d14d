//! `ngpc analyze`'s exact linearisation against closed forms: the loop transfer of the PI
//! predictive law on a first-order plant and of a PID on the (linearised) Duffing slider,
//! derived by hand; the NGPC family's closed-loop poles against the design polynomial's roots;
//! the sampled loop's phase margin against the control period; the CLI's refusals and JSON.

use nalgebra::Complex;
use ngpc_testbed::control::Gains;
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::study::analyze::{self, LoopReport, Options, Report};

use crate::common::{bisect, ngpc_in, root, scenario_text};

fn analyse(text: &str) -> Report {
    let sc = Scenario::parse(text, &root().join("models/scenarios/test.toml")).unwrap();
    analyze::analyze(&sc, &Options::default()).unwrap()
}

fn loop_of<'a>(r: &'a Report, label: &str) -> &'a LoopReport {
    r.controllers
        .iter()
        .find(|l| l.controller == label)
        .unwrap()
}

fn l_of(l: &LoopReport, w: f64) -> Complex<f64> {
    l.system.as_ref().unwrap().response(w)
}

fn rel(a: Complex<f64>, b: Complex<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// ẋ = −a·x + b·u, y = x, with pi-predictive (eq. 40): k0 from the design, p0·G2 = p0·b.
fn first_order(a: f64, b: f64, p0: f64) -> String {
    format!(
        r#"name = "first-order"
[model]
kind = "formula"
states = ["x"]
params = {{ a = {a}, b = {b} }}
f = ["-a*x"]
g = ["b"]
h = "x"
[plant]
[[controller]]
kind = "pi-predictive"
order = 2
horizon_s = 0.5
p0 = {p0}
[reference]
kind = "step"
amplitude_m = 1.0
[timing]
step_s = 0.001
control_period_s = 0.001
duration_s = 1.0
model_loop = "continuous"
"#
    )
}

#[test]
fn pi_predictive_on_a_first_order_plant_has_the_closed_form_loop_and_margins() {
    let (a, b, p0) = (2.0, 0.5, 20.0);
    let r = analyse(&first_order(a, b, p0));
    let l = loop_of(&r, "pi-predictive");
    let k0 = Gains::new(1, 2, 0.5).unwrap().k[0];
    // By hand: δu_c = −(P − a/b)·δx + I·δξ, δξ = −δx/s, δx = b/(s + a)·δu_p, so
    // L(s) = ((k0 + p0·b − a)·s + k0·p0·b) / (s·(s + a)).
    let (c1, c0) = (k0 + p0 * b - a, k0 * p0 * b);
    let closed = |w: f64| {
        let s = Complex::new(0.0, w);
        (s * c1 + c0) / (s * (s + a))
    };
    for w in [0.01, 0.3, 1.0, 7.0, 40.0, 900.0] {
        assert!(rel(l_of(l, w), closed(w)) < 1e-12, "L at {w} rad/s");
    }
    // |L(jω)| = 1: ω⁴ + (a² − c1²)·ω² − c0² = 0; PM = 180° + ∠(c1·jω + c0) − 90° − ∠(jω + a).
    let q = a * a - c1 * c1;
    let wc = ((-q + (q * q + 4.0 * c0 * c0).sqrt()) / 2.0).sqrt();
    let pm = 180.0 + (c1 * wc).atan2(c0).to_degrees() - 90.0 - wc.atan2(a).to_degrees();
    let m = &l.margins;
    assert!((m.gain_crossover_rad_s.unwrap() - wc).abs() < 1e-9 * wc);
    assert!(
        (m.phase_margin_deg.unwrap() - pm).abs() < 1e-8,
        "{:?} vs {pm}",
        m.phase_margin_deg
    );
    assert!((m.delay_margin_s.unwrap() - pm.to_radians() / wc).abs() < 1e-10);
    // The phase runs from −90° to −90° and never reaches −180°: no gain margin, and why.
    assert_eq!(m.gain_margin_db, None);
    assert!(m.notes.iter().any(|n| n.contains("gain margin: infinite")));
    // 1 + L = 0: s² + (k0 + p0·b)·s + k0·p0·b = (s + k0)(s + p0·b).
    let mut poles: Vec<f64> = l.closed_loop_poles.iter().map(|p| p[0]).collect();
    poles.sort_by(f64::total_cmp);
    let mut want = [-k0, -p0 * b];
    want.sort_by(f64::total_cmp);
    for (p, w) in poles.iter().zip(want) {
        assert!((p - w).abs() < 1e-9 * w.abs(), "{poles:?} vs {want:?}");
    }
    assert!(l.closed_loop_poles.iter().all(|p| p[1].abs() < 1e-9));
}

#[test]
fn a_pid_on_the_duffing_slider_sees_the_spring_linearised_at_the_operating_point() {
    let (kp, ki, kd) = (300.0, 900.0, 20.0);
    let text = scenario_text(
        "default",
        &[
            (
                "kind = \"pid-predictive\"\norder = 3          # control order r\nhorizon_s = 1.0    # predictive time T\np0 = 20.0",
                &format!("kind = \"pid\"\nkp = {kp}\nki = {ki}\nkd = {kd}"),
            ),
            (
                "duration_s = 10.0",
                "duration_s = 1.0\nmodel_loop = \"continuous\"",
            ),
        ],
    );
    let r = analyse(&text);
    let l = loop_of(&r, "pid");
    // m·ẍ + c·ẋ + (f1 + 3·f3·r²)·x = kt·u about x = r; L = kt(Kd s² + Kp s + Ki)/(s·(m s² + c s + k)).
    let (m, c, k, kt) = (1.0, 5.0, 100.0 + 3.0 * 500_000.0 * 0.01f64.powi(2), 1.0);
    assert!((r.operating_point.u - (100.0 * 0.01 + 500_000.0 * 1e-6)).abs() < 1e-12);
    let closed = |w: f64| {
        let s = Complex::new(0.0, w);
        (s * s * kd + s * kp + ki) * kt / (s * (s * s * m + s * c + k))
    };
    for w in [0.05, 1.0, 15.8, 100.0, 4000.0] {
        assert!(rel(l_of(l, w), closed(w)) < 1e-12, "L at {w} rad/s");
    }
    // The crossover and the margins of the closed form, found independently (bisection on
    // the formula above; the phase crosses −180° nowhere, so only |L| = 1 matters).
    let wc = bisect(|w| closed(w).norm() - 1.0, 1.0, 1e4);
    let pm = 180.0 + closed(wc).arg().to_degrees();
    assert!((l.margins.gain_crossover_rad_s.unwrap() - wc).abs() < 1e-8 * wc);
    assert!((l.margins.phase_margin_deg.unwrap() - pm).abs() < 1e-7);
    let ms = (0..20000)
        .map(|i| 1e-2 * 1e6f64.powf(i as f64 / 19999.0))
        .map(|w| 1.0 / (1.0 + closed(w)).norm())
        .fold(0.0, f64::max);
    assert!(
        (l.margins.ms.unwrap() - ms).abs() < 1e-6 * ms,
        "{:?} vs {ms}",
        l.margins.ms
    );
}

#[test]
fn the_ngpc_family_places_the_design_polynomials_roots_among_the_closed_loop_poles() {
    // Continuous loops on the nominal model: the error dynamics are exactly the design's.
    let cases = [
        scenario_text(
            "default",
            &[(
                "duration_s = 10.0",
                "duration_s = 1.0\nmodel_loop = \"continuous\"",
            )],
        ),
        scenario_text("maglev", &[]),
        scenario_text(
            "duffing-lag",
            &[("[timing]", "[timing]\nmodel_loop = \"continuous\"")],
        ),
        first_order(2.0, 0.5, 20.0),
    ];
    for text in cases {
        let r = analyse(&text);
        for l in &r.controllers {
            let Some(design) = &l.design_poles else {
                continue;
            };
            for d in design {
                let near = l
                    .closed_loop_poles
                    .iter()
                    .map(|p| (p[0] - d[0]).hypot(p[1] - d[1]))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    near < 1e-8 * (1.0 + d[0].hypot(d[1])),
                    "{}: {} has no closed-loop pole at {d:?}: {:?}",
                    r.scenario,
                    l.controller,
                    l.closed_loop_poles
                );
            }
        }
    }
}

#[test]
fn the_sampled_loops_phase_margin_falls_with_the_control_period() {
    // control-period.toml's two controllers at 1, 5, 10 and 20 ms (1 ms physics steps).
    let mut last: Option<[f64; 2]> = None;
    for ms in [1, 5, 10, 20] {
        let text = scenario_text(
            "control-period",
            &[(
                "control_period_s = 0.01",
                &format!("control_period_s = {}", ms as f64 / 1000.0),
            )],
        );
        let r = analyse(&text);
        let pm: Vec<f64> = r
            .controllers
            .iter()
            .map(|l| l.margins.phase_margin_deg.unwrap())
            .collect();
        if let Some(prev) = last {
            assert!(
                pm[0] < prev[0] && pm[1] < prev[1],
                "{ms} ms: {pm:?} after {prev:?}"
            );
        }
        last = Some([pm[0], pm[1]]);
        assert_eq!(r.controllers[0].matrices.dt, Some(ms as f64 / 1000.0));
    }
}

#[test]
fn the_sampled_loop_tends_to_the_continuous_one_as_the_period_shrinks() {
    let at = |period: &str, mode: &str| {
        let text = scenario_text(
            "default",
            &[
                ("step_s = 0.001", &format!("step_s = {period}")),
                (
                    "control_period_s = 0.001",
                    &format!("control_period_s = {period}"),
                ),
                (
                    "duration_s = 10.0",
                    &format!("duration_s = 1.0\nmodel_loop = \"{mode}\""),
                ),
            ],
        );
        analyse(&text)
    };
    let cont = at("0.001", "continuous");
    let lc = loop_of(&cont, "pid-predictive");
    // The sampled loop's extra phase lag at ω is about ω·T/2 (the hold) plus the Euler
    // integral's; both vanish with T: the error shrinks about tenfold with T.
    let err = |period: &str| {
        let r = at(period, "sampled");
        let ls = loop_of(&r, "pid-predictive");
        [1.0, 10.0, 50.0]
            .iter()
            .map(|&w| rel(l_of(ls, w), l_of(lc, w)))
            .fold(0.0, f64::max)
    };
    let (e1, e01) = (err("0.001"), err("0.0001"));
    assert!(e1 < 0.05, "{e1}");
    assert!(e01 < e1 / 5.0, "{e01} vs {e1}");
}

#[test]
fn analyze_refuses_frequencies_above_nyquist_and_unknown_controllers() {
    let dir = tempfile::tempdir().unwrap();
    let sc = root().join("models/scenarios/default.toml");
    let sc = sc.to_str().unwrap();
    let (code, _, err) = ngpc_in(dir.path(), &["analyze", sc, "--frequencies", "1:4000:10"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("Nyquist") && err.contains("3141.59"), "{err}");
    let (code, _, err) = ngpc_in(dir.path(), &["analyze", sc, "--controller", "nope"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--controller nope") && err.contains("pid-predictive"),
        "{err}"
    );
    let (code, _, err) = ngpc_in(dir.path(), &["analyze", sc, "--frequencies", "10:1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("LO:HI:N"), "{err}");
}

#[test]
fn the_json_has_the_loop_the_margins_and_null_for_an_infinite_margin() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("first-order.toml");
    std::fs::write(&sc, first_order(2.0, 0.5, 20.0)).unwrap();
    let json = dir.path().join("loop.json");
    let (code, out, err) = ngpc_in(
        dir.path(),
        &[
            "analyze",
            sc.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("phase margin"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["scenario"], "first-order");
    assert_eq!(v["operating_point"]["state"][0], 1.0);
    let c = &v["controllers"][0];
    for key in [
        "controller",
        "loop",
        "closed_loop_poles",
        "gain_margin_db",
        "phase_crossover_rad_s",
        "phase_margin_deg",
        "gain_crossover_rad_s",
        "delay_margin_s",
        "disk_margin",
        "ms",
        "mt",
        "bandwidth_rad_s",
        "linear",
        "notes",
    ] {
        assert!(c.get(key).is_some(), "no {key} in {c}");
    }
    assert!(c["gain_margin_db"].is_null());
    // The loop's A is 2×2 (x and ∫e), B a column, C a row: python-control's ss(a, b, c, d).
    assert_eq!(c["loop"]["a"].as_array().unwrap().len(), 2);
    assert_eq!(c["loop"]["b"][1].as_array().unwrap().len(), 1);
    assert_eq!(
        c["linear"].as_array().unwrap().len(),
        analyze::DEFAULT_FREQUENCIES
    );
}

#[test]
fn a_sensor_delay_of_d_ticks_multiplies_the_sampled_loop_by_z_to_the_minus_d() {
    // The controller is linear time-invariant at the point: delaying all it measures by d
    // ticks delays its output by d ticks, L_d(z) = z^(−d)·L(z), exactly.
    let base = |delay: &str| {
        scenario_text(
            "control-period",
            &[(
                "duration_s = 5.0",
                &format!("duration_s = 1.0\n[sensor]\ndelay_ticks = {delay}"),
            )],
        )
    };
    let (r0, r3) = (analyse(&base("0")), analyse(&base("3")));
    let t = r0.period_s;
    for (l0, l3) in r0.controllers.iter().zip(&r3.controllers) {
        for w in [0.5, 5.0, 50.0, 250.0] {
            let want = l_of(l0, w) * Complex::from_polar(1.0, -3.0 * w * t);
            assert!(rel(l_of(l3, w), want) < 1e-9, "{} at {w}", l0.controller);
        }
        // The delay line adds one state per tick (the delay on the loop's scalar u, which the
        // loop moves off z = 0), and the JSON's matrices are that realisation.
        let (z0, z3) = (
            l0.closed_loop_poles_z.as_ref().unwrap(),
            l3.closed_loop_poles_z.as_ref().unwrap(),
        );
        assert_eq!(z3.len(), z0.len() + 3, "{}", l3.controller);
        assert_eq!(l3.matrices.a.len(), l0.matrices.a.len() + 3);
    }
}

#[test]
fn analyze_refuses_a_point_where_the_input_gain_vanishes() {
    // ẋ = x·u: at the reference's final value x = 0 the input cannot move the output.
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("vanishing.toml");
    std::fs::write(
        &sc,
        r#"name = "vanishing"
[model]
kind = "formula"
states = ["x"]
f = ["-x"]
g = ["x"]
h = "x"
initial = [1.0]
[plant]
[[controller]]
kind = "ngpc"
[reference]
kind = "step"
initial_m = 1.0
amplitude_m = -1.0
[timing]
step_s = 0.001
control_period_s = 0.001
duration_s = 1.0
"#,
    )
    .unwrap();
    let (code, _, err) = ngpc_in(dir.path(), &["analyze", sc.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    // The scenario's own check finds it first, over the states the run meets.
    assert!(
        err.contains("relative degree") && err.contains("x = 0"),
        "{err}"
    );
}

#[test]
fn the_loop_measured_on_the_frictionless_model_plant_is_the_linearisation() {
    // The default slider without friction (its cubic spring kept: the small amplitude keeps
    // it linear), four controllers — two with an observer that reads u — measured by
    // stepped-sine injection and predicted by the exact linearisation.
    let mut text = scenario_text("default", &[("coulomb_n = 0.2", "coulomb_n = 0.0")]);
    for kind in ["ngpc", "ngpc-observer", "ngpc-integral"] {
        text += &format!("\n[[controller]]\nkind = \"{kind}\"\norder = 3\nhorizon_s = 1.0\n");
    }
    let sc = Scenario::parse(&text, &root().join("models/scenarios/test.toml")).unwrap();
    let opts = Options {
        frequencies: Some((2.0, 600.0, 7)),
        plants: vec![ngpc_testbed::plant::PlantKind::Model],
        amplitudes: vec![0.02],
        ..Default::default()
    };
    let mut r = analyze::analyze(&sc, &opts).unwrap();
    analyze::measure_loops(&sc, &mut r, &opts, None).unwrap();
    let mut worst = (0.0_f64, 0.0_f64);
    for l in &r.controllers {
        assert_eq!(l.measured.len(), 7, "{}", l.controller);
        for (m, p) in l.measured.iter().zip(&l.linear) {
            assert_eq!(m.omega_rad_s, p.omega_rad_s);
            let lm = Complex::new(m.loop_re, m.loop_im);
            let gain = (lm.norm() / p.l.norm() - 1.0).abs();
            let phase = (lm / p.l).arg().to_degrees().abs();
            worst = (worst.0.max(gain), worst.1.max(phase));
            assert!(
                gain < 0.01 && phase < 1.0,
                "{} at {} rad/s: {gain} {phase} deg",
                l.controller,
                m.omega_rad_s
            );
        }
    }
    eprintln!(
        "measured vs linear: worst gain {:.2e}, worst phase {:.2e} deg",
        worst.0, worst.1
    );
}

#[test]
fn frozen_at_the_end_of_a_settled_run_the_loop_is_the_rest_loop() {
    // The frictionless nominal slider settles on the reference within its 10 s: frozen at
    // t = 10 s its loop is the loop at rest, to how far the run has settled.
    let text = scenario_text("default", &[("coulomb_n = 0.2", "coulomb_n = 0.0")]);
    let sc = Scenario::parse(&text, &root().join("models/scenarios/test.toml")).unwrap();
    let rest = analyze::analyze(&sc, &Options::default()).unwrap();
    let at = |t: f64| {
        let o = Options {
            at: analyze::At::Time(t),
            ..Default::default()
        };
        analyze::analyze(&sc, &o).unwrap()
    };
    let end = at(10.0);
    let (lr, le) = (&rest.controllers[0], &end.controllers[0]);
    assert!(
        (le.operating_point.state[0] - 0.01).abs() < 1e-9,
        "{:?}",
        le.operating_point
    );
    assert!((le.operating_point.u - rest.operating_point.u).abs() < 1e-6);
    for w in [1.0, 10.0, 100.0] {
        assert!(rel(l_of(le, w), l_of(lr, w)) < 1e-6, "at {w} rad/s");
    }
    // At t = 0 the point is the initial state: at rest at 0, the spring slack.
    let start = at(0.0);
    assert_eq!(start.operating_point.state, vec![0.0, 0.0]);
    assert_eq!(start.at_time_s, Some(0.0));
    // The loop at 0 sees the linear spring f1 alone, at 10 mm the stiffened one: they differ.
    assert!(rel(l_of(&start.controllers[0], 15.0), l_of(lr, 15.0)) > 0.1);
}

#[test]
fn at_a_moment_is_refused_for_the_continuous_loop_and_for_a_measurement() {
    let dir = tempfile::tempdir().unwrap();
    let tank = root().join("models/scenarios/tank-level.toml");
    let (code, _, err) = ngpc_in(
        dir.path(),
        &["analyze", tank.to_str().unwrap(), "--at", "t=2"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("continuous loop") && err.contains("--at-rest"),
        "{err}"
    );
    let sc = root().join("models/scenarios/default.toml");
    let (code, _, err) = ngpc_in(
        dir.path(),
        &[
            "analyze",
            sc.to_str().unwrap(),
            "--at",
            "t=0.2",
            "--plant",
            "model",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--at t=S"), "{err}");
    let (code, _, err) = ngpc_in(
        dir.path(),
        &["analyze", sc.to_str().unwrap(), "--at", "0.2"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("expected t=S"), "{err}");
    let (code, _, err) = ngpc_in(
        dir.path(),
        &["analyze", sc.to_str().unwrap(), "--at", "t=11"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("duration 10 s"), "{err}");
}

#[test]
fn measured_points_cut_by_the_effort_limit_are_saturated_and_a_limit_below_the_hold_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Holding 10 mm takes 1.5 N: a 1.52 N limit cuts the larger injections.
    let sc = crate::common::scenario_copy(
        dir.path(),
        "default",
        &[("coulomb_n = 0.2", "coulomb_n = 0.0\neffort_limit_n = 1.52")],
    );
    let json = dir.path().join("a.json");
    let (code, out, err) = ngpc_in(
        dir.path(),
        &[
            "analyze",
            &sc,
            "--plant",
            "model",
            "--frequencies",
            "5:50:3",
            "--amplitude",
            "0.001",
            "--amplitude",
            "1.6",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("saturated: the effort limit cut u_plant"),
        "{out}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for m in v["controllers"][0]["measured"].as_array().unwrap() {
        let cut = m["saturated_fraction"].as_f64().unwrap() > 0.0;
        assert_eq!(m["gain_db"].is_null(), cut, "{m}");
        if !cut {
            // The small injection measures the linear loop; its phase is on the linear turn.
            assert!(m["gain_db"].as_f64().unwrap().is_finite());
        }
    }
    let low = crate::common::scenario_copy(
        dir.path(),
        "default",
        &[("coulomb_n = 0.2", "coulomb_n = 0.0\neffort_limit_n = 1.0")],
    );
    let (code, _, err) = ngpc_in(dir.path(), &["analyze", &low, "--plant", "model"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("effort limit 1 N") && err.contains("1.5 N"),
        "{err}"
    );
}

#[test]
fn a_continuous_loop_is_measured_below_the_control_rates_nyquist_frequency() {
    // maglev's continuous loop crosses over near 480 rad/s: the default table stays below
    // π/T = 3141.6 rad/s, where the (sampled) measurement can go.
    let dir = tempfile::tempdir().unwrap();
    let sc = root().join("models/scenarios/maglev.toml");
    let (code, out, err) = ngpc_in(dir.path(), &["analyze", sc.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("the measurement runs the sampled loop"),
        "{out}"
    );
}

/// A sampled loop whose phase reaches −180° only at the Nyquist frequency π/T (a DC motor under
/// the PID predictive law at T = 1 ms: L(e^{jπ}) is real and negative there): the gain margin
/// is read at the grid's end, and equals −|L| in dB at π/T as the linear table gives it
/// (evaluated independently, at a frequency a hair below π/T). Before, the last grid point was
/// dropped by rounding and the margin reported infinite.
#[test]
fn a_phase_crossover_at_the_nyquist_frequency_gives_the_gain_margin() {
    let dir = tempfile::tempdir().unwrap();
    let sc = crate::common::root().join("tests/fixtures/dc-motor.toml");
    let sc = sc.to_str().unwrap();
    crate::common::ngpc_ok(
        dir.path(),
        &["analyze", sc, "--linear-only", "--json", "a.json"],
    );
    crate::common::ngpc_ok(
        dir.path(),
        &[
            "analyze",
            sc,
            "--linear-only",
            "--frequencies",
            "3141.59:3141.5926:2",
            "--json",
            "end.json",
        ],
    );
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(f)).unwrap()).unwrap()
    };
    let (a, end) = (read("a.json"), read("end.json"));
    let c = &a["controllers"][0];
    let gm = c["gain_margin_db"].as_f64().expect("a gain margin");
    let w = c["phase_crossover_rad_s"].as_f64().unwrap();
    assert!((w - std::f64::consts::PI / 1e-3).abs() < 1e-3, "{w}");
    let last = end["controllers"][0]["linear"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .clone();
    assert!(
        (last["phase_deg"].as_f64().unwrap() + 180.0).abs() < 1e-4,
        "{last}"
    );
    let want = -last["gain_db"].as_f64().unwrap();
    assert!((gm - want).abs() < 1e-6, "GM {gm} dB against {want} dB");
    assert!(gm > 11.0 && gm < 13.0, "{gm}");
}
