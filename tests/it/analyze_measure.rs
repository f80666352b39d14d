//! The measured loop transfer by stepped-sine injection (`study::analyze::measure`): on a
//! linear, frictionless model plant it equals the sampled loop's analytic L(e^{jωT}), derived
//! here from the ZOH discretisation of the mass-spring-damper; on the engine with contact
//! friction its gain depends on the amplitude as the describing function of Coulomb friction
//! says it should; bad points are refused; the results do not depend on the threads or on the
//! other points; the recording holds the injection and the response.

use std::path::Path;

use nalgebra::{Complex, Matrix2, Matrix3, Vector2};
use ngpc_testbed::app::Failure;
use ngpc_testbed::control::{ControllerKind, ControllerSpec, Gains};
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::study::StudyError;
use ngpc_testbed::study::analyze::measure::{
    self, MeasureError, MeasureOptions, Measured, OperatingPoint, Point, Record, Recorder,
};

use super::common::{scenario_path, scenario_text};

/// The default scenario's plant made linear and frictionless (f3 = 0 on the plant and in the
/// nominal model, no contact friction): m = 1 kg, c = 5 N·s/m, k = 100 N/m, kt = 1.
fn linear_scenario() -> Scenario {
    let text = scenario_text(
        "default",
        &[
            ("coulomb_n = 0.2", "coulomb_n = 0.0\nf3_n_m3 = 0.0"),
            ("f3_n_m3 = 500000.0", "f3_n_m3 = 0.0"),
        ],
    );
    Scenario::parse(&text, &scenario_path("default")).unwrap()
}

const M: f64 = 1.0;
const C: f64 = 5.0;
const K: f64 = 100.0;
const KT: f64 = 1.0;
const X0: f64 = 0.01;

/// At rest at 10 mm, u holding the spring: k·x0/kt.
fn linear_op() -> OperatingPoint {
    OperatingPoint {
        state: vec![X0, 0.0],
        u: K * X0 / KT,
        output: X0,
    }
}

/// The ZOH discretisation of m·ẍ = −c·ẋ − k·x + kt·u over `t` s: `(Ad, Bd)` from the
/// exponential of the augmented matrix [[A, B], [0, 0]]·t.
fn zoh(t: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let aug = Matrix3::new(0.0, 1.0, 0.0, -K / M, -C / M, KT / M, 0.0, 0.0, 0.0) * t;
    let e = aug.exp();
    (
        Matrix2::new(e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]),
        Vector2::new(e[(0, 2)], e[(1, 2)]),
    )
}

/// `(zI − Ad)⁻¹·Bd` at `z = e^{jωT}`: the plant's (x, v) per unit of u_plant, sampled.
fn plant_response(omega: f64, t: f64) -> (Complex<f64>, Complex<f64>) {
    let (ad, bd) = zoh(t);
    let z = Complex::new(0.0, omega * t).exp();
    let c = |x: f64| Complex::new(x, 0.0);
    let m = Matrix2::new(
        z - c(ad[(0, 0)]),
        -c(ad[(0, 1)]),
        -c(ad[(1, 0)]),
        z - c(ad[(1, 1)]),
    );
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    let (b0, b1) = (c(bd[0]), c(bd[1]));
    (
        (m[(1, 1)] * b0 - m[(0, 1)] * b1) / det,
        (-m[(1, 0)] * b0 + m[(0, 0)] * b1) / det,
    )
}

/// The sampled loop's L(e^{jωT}) of plain NGPC (ρ = 2, eq. 9) with the nominal model exact:
/// u = (m/kt)·(k0·e + k1·ė) + (c·ẋ + k·x)/kt for a constant reference, so
/// u_c = Kx·x + Kv·v + const with Kx = (k − m·k0)/kt, Kv = (c − m·k1)/kt, and
/// L = −U_c/U_p = −(Kx·X + Kv·V)/U_p.
fn ngpc_loop(omega: f64, t: f64) -> Complex<f64> {
    let g = Gains::new(2, 3, 1.0).unwrap().k;
    let (x, v) = plant_response(omega, t);
    let (kx, kv) = ((K - M * g[0]) / KT, (C - M * g[1]) / KT);
    -(x * kx + v * kv)
}

/// The sampled loop's L of the linear PID pole-matched to pid-predictive (docs/controllers.md: Kp =
/// (m·k0 + k1·p0 − f1)/kt, Ki = k0·p0/kt, Kd = (m·k1 + p0 − c)/kt), its integral advanced by
/// a forward-Euler step per tick (ξ_{k+1} = ξ_k + T·e_k, so Ξ = T/(z − 1)·E): with e = −x̃ and
/// ė = −v, u_c = −(Kp + Ki·T/(z − 1))·X − Kd·V.
fn pid_loop(omega: f64, t: f64) -> Complex<f64> {
    let g = Gains::new(2, 3, 1.0).unwrap().k;
    let p0 = 20.0;
    let (kp, ki, kd) = (
        (M * g[0] + g[1] * p0 - K) / KT,
        g[0] * p0 / KT,
        (M * g[1] + p0 - C) / KT,
    );
    let z = Complex::new(0.0, omega * t).exp();
    let (x, v) = plant_response(omega, t);
    x * (Complex::new(kp, 0.0) + ki * t / (z - 1.0)) + v * kd
}

fn compare(m: &[Measured], analytic: impl Fn(f64) -> Complex<f64>, what: &str) {
    for r in m {
        let l = analytic(r.omega_rad_s);
        let gain_err = (r.loop_re.hypot(r.loop_im) / l.norm() - 1.0).abs();
        let mut dphase = r.phase_deg - l.arg().to_degrees();
        dphase -= 360.0 * (dphase / 360.0).round();
        println!(
            "{what}: ω = {} rad/s: measured {:.4} dB {:.3}°, analytic {:.4} dB {:.3}°; |ΔL|/|L| \
             {gain_err:.2e}, Δphase {dphase:.2e}°, distortion {:.1e}",
            r.omega_rad_s,
            r.gain_db,
            r.phase_deg,
            20.0 * l.norm().log10(),
            l.arg().to_degrees(),
            r.distortion
        );
        assert!(
            gain_err < 0.01,
            "{what} at {} rad/s: gain off by {gain_err}",
            r.omega_rad_s
        );
        assert!(
            dphase.abs() < 1.0,
            "{what} at {} rad/s: phase off by {dphase}°",
            r.omega_rad_s
        );
        assert!(r.phase_deg <= 0.0 && r.phase_deg > -360.0, "{r:?}");
        assert!(r.distortion < 1e-6, "a linear loop: {r:?}");
    }
}

fn points(omegas: &[f64], amplitude: f64) -> Vec<Point> {
    omegas
        .iter()
        .map(|&omega_rad_s| Point {
            omega_rad_s,
            amplitude,
        })
        .collect()
}

/// Settling 2 s: the slowest closed-loop pole is NGPC's −8 s⁻¹ (r = 3, T = 1 s), e⁻¹⁶.
fn short_opts() -> MeasureOptions<'static> {
    MeasureOptions {
        settle_s: 2.0,
        ..Default::default()
    }
}

#[test]
fn on_the_linear_model_plant_the_measured_loop_is_the_analytic_sampled_loop() {
    let sc = linear_scenario();
    let t = sc.period_s();
    let pts = points(&[2.0, 10.0, 40.0, 300.0], 0.05);
    let ngpc = ControllerSpec::with_defaults(ControllerKind::Ngpc);
    let m = measure::measure(
        &sc,
        &ngpc,
        PlantKind::Model,
        &linear_op(),
        &pts,
        &short_opts(),
    )
    .unwrap();
    compare(&m, |w| ngpc_loop(w, t), "ngpc");
    // With a state (the integral), started bumpless at the operating point's u.
    let pid = ControllerSpec::with_defaults(ControllerKind::Pid);
    let m = measure::measure(
        &sc,
        &pid,
        PlantKind::Model,
        &linear_op(),
        &pts,
        &short_opts(),
    )
    .unwrap();
    compare(&m, |w| pid_loop(w, t), "pid");
}

#[test]
fn a_controller_with_a_state_starts_at_the_operating_point_s_u() {
    use ngpc_testbed::control::{ControlInput, RefSample, build_controller};
    let sc = linear_scenario();
    let r = RefSample::constant(0.01);
    // Off the reference and moving: every start rule would give another u here.
    let state = [0.012, 0.3];
    let input = ControlInput {
        time_s: 0.0,
        period_s: 1e-3,
        state: &state,
        reference: &r,
    };
    for kind in [
        ControllerKind::Pid,
        ControllerKind::NgpcIntegral,
        ControllerKind::NgpcObserver,
        ControllerKind::PidPredictive,
    ] {
        let spec = ControllerSpec::with_defaults(kind);
        let c = measure::started_at(build_controller(&spec, &sc.nominal).unwrap(), 0.7);
        let xi = c.initial_state(&input);
        let u = c.law(&input, xi).u;
        assert!((u - 0.7).abs() < 1e-12, "{kind}: u = {u}");
    }
}

/// The describing function of Coulomb friction b0 on a sine of velocity amplitude V is a
/// damper 4·b0/(π·V). For plain NGPC on the slider at rest at x0 (stiffness k = f1 +
/// 3·f3·x0², the nominal model exact but for the friction) the closed loop from the injection
/// to x is 1/(m·s² + (m·k1 + c_eq)·s + m·k0); its velocity amplitude V = ω·A·|that| is solved
/// with c_eq(V) by fixed-point iteration, and L = −(Kx + Kv·jω)/(m·(jω)² + (c + c_eq)·jω + k).
fn describing_function_gain_db(omega: f64, amplitude: f64, b0: f64) -> f64 {
    let g = Gains::new(2, 3, 1.0).unwrap().k;
    let (m, c, k) = (1.0, 5.0, 100.0 + 3.0 * 500000.0 * X0 * X0);
    let s = Complex::new(0.0, omega);
    let mut v = omega * amplitude / (m * (s * s + g[1] * s + g[0])).norm();
    let mut c_eq = 0.0;
    for _ in 0..200 {
        c_eq = 4.0 * b0 / (std::f64::consts::PI * v);
        let v_next = omega * amplitude / (m * s * s + (m * g[1] + c_eq) * s + m * g[0]).norm();
        v = 0.5 * (v + v_next);
    }
    let (kx, kv) = (k - m * g[0], c - m * g[1]);
    let l = -(kv * s + kx) / (m * s * s + (c + c_eq) * s + k);
    20.0 * l.norm().log10()
}

#[test]
fn with_contact_friction_the_engine_s_loop_gain_depends_on_the_amplitude() {
    let path = scenario_path("coulomb-friction");
    let sc = Scenario::load(&path).unwrap();
    let ngpc = sc
        .controllers
        .iter()
        .find(|c| c.label == "ngpc")
        .unwrap()
        .clone();
    // At rest at the reference, u holding the cubic spring: f1·x0 + f3·x0³ = 1.5.
    let op = OperatingPoint {
        state: vec![X0, 0.0],
        u: 100.0 * X0 + 500000.0 * X0.powi(3),
        output: X0,
    };
    // Near the plant's resonance (√(k/m) = 15.8 rad/s at 10 mm), where damping, hence
    // friction's equivalent damping, sets the plant's response.
    let omega = 15.0;
    let (small, large) = (0.3, 1.5);
    let pts = points(&[omega], small)
        .into_iter()
        .chain(points(&[omega], large))
        .collect::<Vec<_>>();
    let m = measure::measure(&sc, &ngpc, PlantKind::Engine, &op, &pts, &short_opts()).unwrap();
    let (df_small, df_large) = (
        describing_function_gain_db(omega, small, sc.coulomb_n),
        describing_function_gain_db(omega, large, sc.coulomb_n),
    );
    // The same loop without friction, for what the cubic spring alone does with amplitude.
    let text = scenario_text(
        "coulomb-friction",
        &[("coulomb_n = 0.2", "coulomb_n = 0.0")],
    );
    let smooth = Scenario::parse(&text, &path).unwrap();
    let f = measure::measure(&smooth, &ngpc, PlantKind::Engine, &op, &pts, &short_opts()).unwrap();
    for (r, df) in m.iter().zip([df_small, df_large]) {
        println!(
            "engine, b0 = 0.2 N, A = {}: {:.3} dB {:.2}°, distortion {:.4}; describing function \
             {df:.3} dB",
            r.amplitude, r.gain_db, r.phase_deg, r.distortion
        );
    }
    for r in &f {
        println!(
            "engine, no friction, A = {}: {:.3} dB {:.2}°, distortion {:.4}",
            r.amplitude, r.gain_db, r.phase_deg, r.distortion
        );
    }
    let measured = m[1].gain_db - m[0].gain_db;
    let without = (f[1].gain_db - f[0].gain_db).abs();
    // The describing function: at A = 0.3 the carriage's velocity amplitude is 2.8 mm/s and
    // friction's equivalent damping 4·b0/(π·V) = 92 N·s/m, 18 times the viscous 5; at A = 1.5
    // it is 70 mm/s and 3.7 N·s/m. The plant's resonance is damped down and the small
    // amplitude's gain falls by ≈ 21 dB. Asked: more than 10 dB, half of that, and each gain
    // within 3 dB of the describing function's, which neglects the harmonics (8 % of u's AC
    // energy at the small amplitude) and the carriage sticking near its turning points; the
    // frictionless loop, whose only nonlinearity is the cubic spring the controller cancels,
    // moves by less than a tenth of it.
    assert!(df_large - df_small > 20.0, "{df_small} {df_large}");
    assert!(
        measured > 10.0,
        "friction: the gains differ by {measured} dB"
    );
    for (r, df) in m.iter().zip([df_small, df_large]) {
        assert!(
            (r.gain_db - df).abs() < 3.0,
            "A = {}: {} dB, the describing function {df} dB",
            r.amplitude,
            r.gain_db
        );
    }
    assert!(
        without < 0.1 * measured,
        "no friction: the gains differ by {without} dB"
    );
    assert!(
        m[0].distortion > m[1].distortion,
        "the small amplitude sticks more: {} against {}",
        m[0].distortion,
        m[1].distortion
    );
}

#[test]
fn a_frequency_at_or_above_the_control_rate_s_nyquist_frequency_is_refused() {
    let sc = linear_scenario();
    let ngpc = ControllerSpec::with_defaults(ControllerKind::Ngpc);
    let nyquist = std::f64::consts::PI / sc.period_s();
    for omega in [nyquist, 1.5 * nyquist] {
        let pts = [
            Point {
                omega_rad_s: 10.0,
                amplitude: 0.1,
            },
            Point {
                omega_rad_s: omega,
                amplitude: 0.1,
            },
        ];
        let e = measure::measure(
            &sc,
            &ngpc,
            PlantKind::Model,
            &linear_op(),
            &pts,
            &short_opts(),
        )
        .unwrap_err();
        assert!(
            matches!(e, MeasureError::AboveNyquist { index: 1, .. }),
            "{e:?}"
        );
        let msg = e.to_string();
        assert!(msg.contains(&format!("{omega}")), "{msg}");
        assert!(msg.contains("3141.59"), "{msg}");
        assert_eq!(Failure::from(StudyError::from(e)).code, 2);
    }
    for (p, field) in [
        ((0.0, 0.1), "omega_rad_s"),
        ((f64::NAN, 0.1), "omega_rad_s"),
        ((10.0, -1.0), "amplitude"),
        ((10.0, f64::INFINITY), "amplitude"),
    ] {
        let pts = [Point {
            omega_rad_s: p.0,
            amplitude: p.1,
        }];
        let e = measure::measure(
            &sc,
            &ngpc,
            PlantKind::Model,
            &linear_op(),
            &pts,
            &short_opts(),
        )
        .unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
        assert_eq!(Failure::from(StudyError::from(e)).code, 2);
    }
    // A frequency whose periods would outlast any run.
    let pts = [Point {
        omega_rad_s: 1e-9,
        amplitude: 0.1,
    }];
    let e = measure::measure(
        &sc,
        &ngpc,
        PlantKind::Model,
        &linear_op(),
        &pts,
        &short_opts(),
    )
    .unwrap_err();
    assert!(matches!(e, MeasureError::TooLong { .. }), "{e}");
    // An operating point of the wrong size.
    let mut op = linear_op();
    op.state.push(0.0);
    let pts = points(&[10.0], 0.1);
    let e = measure::measure(&sc, &ngpc, PlantKind::Model, &op, &pts, &short_opts()).unwrap_err();
    assert!(e.to_string().contains("3 state entries"), "{e}");
}

#[test]
fn engine_results_do_not_depend_on_the_threads_or_on_the_other_points() {
    let sc = Scenario::load(&scenario_path("coulomb-friction")).unwrap();
    let spec = sc.controllers[1].clone();
    let op = OperatingPoint {
        state: vec![X0, 0.0],
        u: 1.5,
        output: X0,
    };
    // Three durations: the batch runs them side by side, each ending at its own tick.
    let pts = points(&[20.0, 45.0, 90.0], 0.5);
    let opts = |threads| MeasureOptions {
        settle_s: 0.2,
        threads,
        ..Default::default()
    };
    let one = measure::measure(&sc, &spec, PlantKind::Engine, &op, &pts, &opts(1)).unwrap();
    let two = measure::measure(&sc, &spec, PlantKind::Engine, &op, &pts, &opts(2)).unwrap();
    let alone: Vec<Measured> = pts
        .iter()
        .map(|p| {
            measure::measure(&sc, &spec, PlantKind::Engine, &op, &[*p], &opts(1)).unwrap()[0]
                .clone()
        })
        .collect();
    let bits = |m: &[Measured]| -> Vec<[u64; 3]> {
        m.iter()
            .map(|r| {
                [
                    r.loop_re.to_bits(),
                    r.loop_im.to_bits(),
                    r.distortion.to_bits(),
                ]
            })
            .collect()
    };
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(bits(&one), bits(&alone));
}

#[test]
fn the_recording_holds_the_injection_as_the_difference_of_the_plant_s_and_the_controller_s_u() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("measure.rrd");
    let sc = linear_scenario();
    let ngpc = ControllerSpec::with_defaults(ControllerKind::Ngpc);
    let pts = points(&[30.0, 80.0], 0.05);
    let opts = MeasureOptions {
        settle_s: 0.1,
        ..Default::default()
    };
    let mut rec = Recorder::create(&sc, &file, Record::Point(1)).unwrap();
    let recorded = rec
        .measure(&sc, &ngpc, PlantKind::Model, &linear_op(), &pts, &opts)
        .unwrap();
    assert!(
        !file.exists(),
        "written under a temporary name until finished"
    );
    rec.finish().unwrap();
    ngpc_testbed::output::recording::verify(&file).unwrap();
    // The recording does not change what is measured.
    let plain = measure::measure(&sc, &ngpc, PlantKind::Model, &linear_op(), &pts, &opts).unwrap();
    assert_eq!(recorded, plain);
    let series = super::recording::series(&file);
    assert!(
        !series.keys().any(|k| k.contains("point-0")),
        "only point 1 is recorded"
    );
    let get = |suffix: &str| &series[&format!("/model/ngpc/point-1/{suffix}")];
    let injection = get("injection");
    let (uc, up) = (get("control/commanded"), get("control/applied"));
    let expected_ticks =
        (plain[1].settle_s / sc.period_s()).round() as usize + plain[1].window_ticks;
    assert_eq!(injection.len(), expected_ticks);
    // The latest sample at or before each tick (the recording keeps the ends of equal runs).
    let at = |s: &[(i64, f64)], t: i64| s.iter().rev().find(|p| p.0 <= t).unwrap().1;
    for (k, (t, d)) in injection.iter().enumerate() {
        let want = 0.05 * (80.0 * (k as f64 * sc.period_s())).sin();
        assert_eq!(d.to_bits(), want.to_bits(), "tick {k}");
        let diff = at(up, *t) - at(uc, *t);
        assert!((diff - d).abs() < 1e-12, "tick {k}: {diff} against {d}");
    }
    assert_recording_refuses_the_scenario(&sc);
}

fn assert_recording_refuses_the_scenario(sc: &Scenario) {
    let e = Recorder::create(sc, Path::new(&sc.slider.source), Record::All)
        .err()
        .unwrap();
    assert!(e.to_string().contains("must not overwrite an input"), "{e}");
}
