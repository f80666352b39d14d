//! The model families beyond the paper's slider (`duffing-lag`, ρ = 3; `damper`, ρ = 1): each
//! family's two readings agree (the plants' mechanics equal the control-affine vector fields,
//! the Lie derivatives equal directional derivatives), each follows its analytic error
//! dynamics on the nominal model plant, and the integral action removes the offset of a +20 %
//! plant on both plants.

use std::path::{Path, PathBuf};

use nalgebra::Matrix3;
use ngpc_testbed::control::{ControllerKind, ControllerSpec, Law, Start, build_controller};
use ngpc_testbed::model::{
    ControlAffineModel, CubicDamper, DuffingLagModel, MAX_STATE, ModelFamily, ModelSpec,
    ModelVisitor, SliderDynamics,
};
use ngpc_testbed::plant::{ModelPlant, ModelPlantConfig, PlantKind};
use ngpc_testbed::reference::Reference;
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::sim::signals::{Signal, Trace};
use ngpc_testbed::sim::{LoopMode, LoopOptions, run_loop};

const DAMPER: CubicDamper = CubicDamper {
    mass_kg: 1.0,
    damping_ns_m: 5.0,
    damping3_ns3_m3: 20.0,
    kt_n_per_u: 1.0,
};

fn families() -> Vec<ModelSpec> {
    vec![
        ModelSpec::default(),
        ModelSpec::DuffingLag(DuffingLagModel::PAPER_20MS),
        ModelSpec::Damper(DAMPER),
        // Other values, so no identity holds by accident of round numbers.
        ModelSpec::from_values("duffing-lag", &[1.7, 2.5, 80.0, 3.0e5, 0.6, 0.035])
            .unwrap()
            .unwrap(),
        ModelSpec::from_values("damper", &[0.4, 1.5, 7.0, 2.5])
            .unwrap()
            .unwrap(),
    ]
}

/// Every registered family is among those held to their identities below (the checklist's
/// step 5, "Adding a model" in docs/models.md).
#[test]
fn families_holds_every_registered_kind() {
    let held: Vec<&str> = families().iter().map(|f| f.kind()).collect();
    for kind in ModelSpec::KINDS {
        assert!(held.contains(kind), "families() lacks {kind}: add it");
    }
}

/// States spread over where the slider goes (positions ±30 mm, velocities ±0.3 m/s, lag
/// forces ±3 N).
fn states(n: usize) -> Vec<[f64; MAX_STATE]> {
    (0..40)
        .map(|i| {
            let f = i as f64;
            let mut s = [0.0; MAX_STATE];
            s[0] = 0.03 * (0.37 * f).sin();
            s[1] = 0.3 * (0.71 * f + 0.2).cos();
            if n > 2 {
                s[2] = 3.0 * (1.3 * f + 0.5).sin();
            }
            s
        })
        .collect()
}

fn lie<M: ControlAffineModel>(m: &M, x: &[f64], i: usize) -> f64 {
    let mut out = [0.0; 9];
    m.lie_derivatives(x, &mut out[..=m.relative_degree()]);
    out[i]
}

/// `∇φ(x)·v` by central differences.
fn directional(phi: impl Fn(&[f64]) -> f64, x: &[f64], v: &[f64]) -> f64 {
    let scale = v.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-300);
    let h = 1e-6 / scale;
    let (mut p, mut q) = (x.to_vec(), x.to_vec());
    for k in 0..x.len() {
        p[k] += h * v[k];
        q[k] -= h * v[k];
    }
    (phi(&p) - phi(&q)) / (2.0 * h)
}

fn close(a: f64, b: f64, rel: f64, what: &str) {
    assert!(
        (a - b).abs() <= rel * (1.0 + a.abs().max(b.abs())),
        "{what}: {a} vs {b}"
    );
}

struct Readings;
impl ModelVisitor for Readings {
    type Output = ();
    fn visit<M: ModelFamily>(self, m: M) {
        let n = m.state_dim();
        let rho = m.relative_degree();
        let what = M::KIND;
        let (mut f, mut g1, mut g2, mut grad) = ([0.0; 8], [0.0; 8], [0.0; 8], [0.0; 8]);
        for s in states(n) {
            let x = &s[..n];
            m.drift(x, &mut f[..n]);
            m.input_field(x, &mut g1[..n]);
            m.disturbance_field(x, &mut g2[..n]);
            for u in [-1.3, 0.0, 0.7] {
                // The plants' mechanics (what ModelPlant and the engine integrate) equal
                // f(x) + g1(x)·u.
                let cmd = m.kt_n_per_u() * u;
                let mut d = [0.0; 8];
                d[0] = x[1];
                d[1] = (m.actuator_force_n(x, cmd) + m.internal_force_n(x)) / m.mass_kg();
                if n > 2 {
                    m.actuator_rates(x, cmd, &mut d[2..n]);
                }
                for k in 0..n {
                    close(d[k], f[k] + g1[k] * u, 1e-12, &format!("{what} ẋ[{k}]"));
                }
            }
            // The modelled disturbance enters with the input: g2 = g1/kt (an offset in N).
            for k in 0..n {
                close(
                    g2[k],
                    g1[k] / m.kt_n_per_u(),
                    1e-15,
                    &format!("{what} g2[{k}]"),
                );
            }
            // L_f^{i+1} h = ∇(L_f^i h)·f, and the input reaches y first at ρ.
            for i in 0..rho {
                let num = directional(|y| lie(&m, y, i), x, &f[..n]);
                close(
                    lie(&m, x, i + 1),
                    num,
                    1e-6,
                    &format!("{what} L_f^{} h", i + 1),
                );
                let lg = directional(|y| lie(&m, y, i), x, &g1[..n]);
                if i + 1 < rho {
                    assert!(lg.abs() < 1e-6, "{what}: L_g1 L_f^{i} h = {lg} ≠ 0");
                } else {
                    close(m.input_gain(x), lg, 1e-6, &format!("{what} G1"));
                    let lg2 = directional(|y| lie(&m, y, i), x, &g2[..n]);
                    close(m.disturbance_gain(x), lg2, 1e-6, &format!("{what} G2"));
                }
            }
            // The observer's gradient is ∇(L_f^{ρ-1} h).
            m.observer_gradient(x, &mut grad[..n]);
            for k in 0..n {
                let mut e = [0.0; 8];
                e[k] = 1.0;
                let num = directional(|y| lie(&m, y, rho - 1), x, &e[..n]);
                close(grad[k], num, 1e-6, &format!("{what} ∂L_f^(ρ-1)h/∂x[{k}]"));
            }
            // The lumped disturbance is the b of y^(ρ) = L_f^ρ h + G1·u + G2·b.
            for (y_rho, u) in [(0.3, 0.2), (-2.0, 1.5)] {
                let b = (y_rho - lie(&m, x, rho) - m.input_gain(x) * u) / m.disturbance_gain(x);
                close(
                    m.lumped_disturbance(x, y_rho, u),
                    b,
                    1e-12,
                    &format!("{what} b"),
                );
            }
        }
    }
    fn visit_formula(self, _: std::sync::Arc<ngpc_testbed::model::FormulaModel>) {
        // Registered families only: a formula model has its own tests (formula_models).
    }
}

#[test]
fn every_family_s_plant_mechanics_equal_its_control_affine_description() {
    for spec in families() {
        spec.visit(Readings);
    }
}

fn spec(kind: ControllerKind, order: usize, horizon_s: f64) -> ControllerSpec {
    ControllerSpec {
        order,
        horizon_s,
        ..ControllerSpec::with_defaults(kind)
    }
}

fn bumpless(kind: ControllerKind) -> ControllerSpec {
    let mut s = spec(kind, 3, 1.0);
    if let Law::NgpcObserver(e) | Law::NgpcIntegral(e) | Law::PiPredictive(e) = &mut s.law {
        e.start = Start::Bumpless;
    }
    s
}

/// `e(t)` of `e''' + k2 e'' + k1 e' + k0 e = 0` with `e(0) = e0`, `e'(0) = e''(0) = 0`, by the
/// matrix exponential of the companion matrix.
fn cubic_error(k: &[f64], e0: f64, t: f64) -> f64 {
    let a = Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -k[0], -k[1], -k[2]);
    ((a * t).exp() * nalgebra::Vector3::new(e0, 0.0, 0.0))[0]
}

/// `kind` (bumpless) designed for `nominal` on a model plant of exactly that `model`, in the
/// continuous loop: a step of `step` in the output for `duration_s`.
fn on_its_nominal_plant<M: SliderDynamics>(
    model: M,
    nominal: &ModelSpec,
    kind: ControllerKind,
    step: f64,
    duration_s: f64,
) -> Trace {
    let ctrl = build_controller(&bumpless(kind), nominal).unwrap();
    let mut cfg = ModelPlantConfig::for_model(model, 1e-3);
    cfg.nominal = nominal.clone();
    run_loop(
        &mut ModelPlant::new(cfg),
        ctrl,
        &Reference::step(step),
        LoopOptions::new(1, duration_s).mode(LoopMode::Continuous),
    )
    .unwrap()
}

#[test]
fn duffing_lag_follows_its_third_order_error_dynamics_on_the_nominal_model_plant() {
    let model = DuffingLagModel::PAPER_20MS;
    let nominal = ModelSpec::DuffingLag(model);
    let gains = ngpc_testbed::control::Gains::new(3, 3, 1.0).unwrap();
    for kind in [
        ControllerKind::Ngpc,
        ControllerKind::NgpcObserver,
        ControllerKind::NgpcIntegral,
    ] {
        let tr = on_its_nominal_plant(model, &nominal, kind, 0.01, 3.0);
        let worst = tr
            .col(Signal::Time)
            .iter()
            .zip(tr.col(Signal::Position))
            .map(|(t, x)| (x - (0.01 - cubic_error(&gains.k, 0.01, *t))).abs())
            .fold(0.0, f64::max);
        eprintln!("{kind} on duffing-lag vs e''' + k2 e'' + k1 e' + k0 e = 0: {worst:e} m");
        assert!(worst < 1e-6 * 0.01, "{kind}: {worst:e} m");
        assert!(tr.has(Signal::LagForce) && tr.has(Signal::MeasuredLagForce));
    }
}

#[test]
fn damper_follows_its_first_order_error_dynamics_on_the_nominal_model_plant() {
    let nominal = ModelSpec::Damper(DAMPER);
    let k0 = ngpc_testbed::control::Gains::new(1, 3, 1.0).unwrap().k[0];
    for kind in [
        ControllerKind::Ngpc,
        ControllerKind::PiPredictive,
        ControllerKind::NgpcObserver,
        ControllerKind::NgpcIntegral,
    ] {
        let tr = on_its_nominal_plant(DAMPER, &nominal, kind, 0.02, 2.0);
        let worst = tr
            .col(Signal::Time)
            .iter()
            .zip(tr.col(Signal::Velocity))
            .map(|(t, v)| (v - 0.02 * (1.0 - (-k0 * t).exp())).abs())
            .fold(0.0, f64::max);
        eprintln!("{kind} on damper vs e' + k0 e = 0: {worst:e} m/s");
        assert!(worst < 1e-6 * 0.02, "{kind}: {worst:e} m/s");
        assert!(!tr.has(Signal::LagForce));
    }
}

fn root() -> PathBuf {
    crate::common::root().join("models")
}

/// A scenario for `kind` with a +20 % plant and no friction.
fn plus20(kind: &str, urdf: &str, reference: &str, controllers: &[&str]) -> Scenario {
    let model = match kind {
        "duffing-lag" => {
            "mass_kg = 1.0\ndamping_ns_m = 5.0\nf1_n_m = 100.0\nf3_n_m3 = 500000.0\nkt_n_per_u = 1.0\ntau_s = 0.02"
        }
        "damper" => "mass_kg = 1.0\ndamping_ns_m = 5.0\ndamping3_ns3_m3 = 20.0\nkt_n_per_u = 1.0",
        _ => unreachable!(),
    };
    let ctrls: String = controllers
        .iter()
        .map(|c| format!("[[controller]]\nkind = \"{c}\"\nstart = \"bumpless\"\n\n"))
        .collect::<String>()
        .replace("kind = \"ngpc\"\nstart = \"bumpless\"", "kind = \"ngpc\"");
    let text = format!(
        "[plant]\nurdf = \"{}\"\ncoulomb_n = 0.0\nscale = 1.2\n\n[model]\nkind = \"{kind}\"\n{model}\n\n{ctrls}[reference]\nkind = \"step\"\n{reference}\n\n[timing]\nstep_s = 0.001\ncontrol_period_s = 0.001\nduration_s = 8.0\n",
        root().join(urdf).display().to_string().replace('\\', "/")
    );
    Scenario::parse(&text, Path::new("plus20.toml")).unwrap()
}

/// The steady velocity of plain NGPC on the damper scenario `sc` (ρ = 1, no friction): the
/// law's `kt_n·u = m_n·k0·(r − v) + drag_n(v)` against the plant's `kt·u = drag(v)`.
fn damper_static_velocity(sc: &Scenario, c: &ControllerSpec, r: f64) -> f64 {
    let k0 = ngpc_testbed::control::Gains::new(1, c.order, c.horizon_s)
        .unwrap()
        .k[0];
    let value = |m: &ModelSpec, key: &str| m.get(key).unwrap();
    let drag = |m: &ModelSpec, v: f64| {
        value(m, "damping_ns_m") * v + value(m, "damping3_ns3_m3") * v * v * v
    };
    let (nom, plant) = (&sc.nominal, &sc.true_model);
    let kt_ratio = value(nom, "kt_n_per_u") / value(plant, "kt_n_per_u");
    crate::common::bisect(
        |v| value(nom, "mass_kg") * k0 * (r - v) + drag(nom, v) - drag(plant, v) * kt_ratio,
        0.0,
        r,
    )
}

#[test]
fn with_a_plus_20_percent_plant_the_integral_action_removes_the_offset_on_both_plants() {
    // ρ = 1: every disturbance is matched, so the observer and the integral forms both remove
    // the offset; plain NGPC keeps one.
    let sc = plus20(
        "damper",
        "slider-free.urdf",
        "amplitude_m_s = 0.02",
        &["ngpc", "pi-predictive", "ngpc-observer", "ngpc-integral"],
    );
    // ρ = 3: the mechanical model error is unmatched; only the integral form, whose state
    // integrates y_d − y itself, removes it.
    let lag = plus20(
        "duffing-lag",
        "slider.urdf",
        "amplitude_m = 0.01",
        &["ngpc", "ngpc-observer", "ngpc-integral"],
    );
    for (sc, removes) in [
        (
            &sc,
            &["pi-predictive", "ngpc-observer", "ngpc-integral"][..],
        ),
        (&lag, &["ngpc-integral"][..]),
    ] {
        for plant in [PlantKind::Model, PlantKind::Engine] {
            for c in &sc.controllers {
                let r = run(sc, plant, c, RunOptions::new(sc.duration_s)).unwrap();
                let m = &r.metrics;
                eprintln!(
                    "{} {plant} {}: final error {:e}, steady-state {:e} {}",
                    sc.nominal.kind(),
                    c.label,
                    m.final_error,
                    m.steady_state_error,
                    r.trace.info.output.unit()
                );
                if removes.contains(&c.label.as_str()) {
                    assert!(
                        m.final_error.abs() <= 1e-6,
                        "{}: {:e}",
                        c.label,
                        m.final_error
                    );
                    assert!(m.steady_state_error <= 1e-6, "{}", c.label);
                } else {
                    assert!(
                        m.final_error.abs() > 1e-4,
                        "{}: {:e}",
                        c.label,
                        m.final_error
                    );
                }
                if sc.nominal.kind() == "damper" && c.label == "ngpc" {
                    let want = damper_static_velocity(sc, c, 0.02);
                    let v = m.final_output;
                    assert!(
                        ((v - want) / want).abs() < 1e-3,
                        "{plant} ngpc: {v} m/s vs the static balance {want} m/s"
                    );
                }
            }
        }
    }
}

#[test]
fn an_unmatched_constant_load_on_the_lagged_slider_is_removed_by_the_integral_form_only() {
    let model = DuffingLagModel::PAPER_20MS;
    let nominal = ModelSpec::DuffingLag(model);
    let offset = |kind: ControllerKind| {
        let mut cfg = ModelPlantConfig::for_model(model, 1e-3);
        cfg.nominal = nominal.clone();
        cfg.gravity_n = 0.3;
        let ctrl = build_controller(&bumpless(kind), &nominal).unwrap();
        let tr = run_loop(
            &mut ModelPlant::new(cfg),
            ctrl,
            &Reference::step(0.01),
            LoopOptions::new(1, 8.0),
        )
        .unwrap();
        tr.metrics().final_error
    };
    let (ngpc, observer, integral) = (
        offset(ControllerKind::Ngpc),
        offset(ControllerKind::NgpcObserver),
        offset(ControllerKind::NgpcIntegral),
    );
    eprintln!(
        "0.3 N load behind the lag: ngpc {ngpc:e} m, observer {observer:e} m, integral {integral:e} m"
    );
    assert!(integral.abs() <= 1e-6, "{integral:e}");
    assert!(ngpc.abs() > 1e-4 && observer.abs() > 1e-4);
}
