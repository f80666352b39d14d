//! Helpers shared by the integration tests.
#![allow(dead_code)]

use ngpc_testbed::control::{
    Controller, DisturbanceMode, Gains, LinearPid, Ngpc, PidGains, PidPredictive, Start,
};
use ngpc_testbed::model::{DuffingModel, DuffingParams};
use ngpc_testbed::plant::{ModelPlant, ModelPlantConfig, Plant};
use ngpc_testbed::reference::Reference;
use ngpc_testbed::sim::signals::Trace;
use ngpc_testbed::sim::{LoopMode, LoopOptions, run_loop};

pub const P0: f64 = 20.0;

pub fn gains() -> Gains {
    Gains::new(2, 3, 1.0).unwrap()
}

pub fn nominal() -> DuffingModel {
    DuffingModel::new(DuffingParams::PAPER).unwrap()
}

pub fn ngpc() -> Box<dyn Controller> {
    Box::new(Ngpc::new(nominal(), gains(), DisturbanceMode::Known { b_n: 0.0 }).unwrap())
}

pub fn observer(start: Start) -> Box<dyn Controller> {
    Box::new(
        Ngpc::new(
            nominal(),
            gains(),
            DisturbanceMode::Observer { p0: P0, start },
        )
        .unwrap(),
    )
}

pub fn integral(start: Start) -> Box<dyn Controller> {
    Box::new(
        Ngpc::new(
            nominal(),
            gains(),
            DisturbanceMode::Integral { p0: P0, start },
        )
        .unwrap(),
    )
}

pub fn pid_predictive(start: Start) -> Box<dyn Controller> {
    Box::new(PidPredictive::new(&nominal(), gains(), P0, start).unwrap())
}

pub fn pid() -> Box<dyn Controller> {
    Box::new(
        LinearPid::new(PidGains::pole_matched(&DuffingParams::PAPER, gains(), P0).unwrap())
            .unwrap(),
    )
}

pub fn model_plant(params: DuffingParams, step_s: f64) -> ModelPlant<DuffingModel> {
    ModelPlant::new(ModelPlantConfig::new(params, step_s))
}

pub fn sampled<P: Plant>(
    plant: &mut P,
    c: Box<dyn Controller>,
    period_steps: u32,
    duration_s: f64,
) -> Trace {
    run_loop(
        plant,
        c,
        &Reference::step(0.01),
        LoopOptions::new(period_steps, duration_s),
    )
    .unwrap()
}

pub fn continuous<P: Plant>(
    plant: &mut P,
    c: Box<dyn Controller>,
    period_steps: u32,
    duration_s: f64,
) -> Trace {
    run_loop(
        plant,
        c,
        &Reference::step(0.01),
        LoopOptions::new(period_steps, duration_s).mode(LoopMode::Continuous),
    )
    .unwrap()
}

/// The closed-form solution of `e'' + k1 e' + k0 e = 0`, `e(0) = e0`, `e'(0) = 0`
/// (underdamped for the paper's gains).
pub fn analytic_error(k0: f64, k1: f64, e0: f64, t: f64) -> f64 {
    let sigma = k1 / 2.0;
    let w = (k0 - sigma * sigma).sqrt();
    e0 * (-sigma * t).exp() * ((w * t).cos() + sigma / w * (w * t).sin())
}

/// The steady position of plain NGPC on a plant `true_p` when the controller knows `nom`:
/// the static balance `m_n·k0·(r − x) + f1_n·x + f3_n·x³ = f1·x + f3·x³`, solved by bisection.
pub fn ngpc_static_position(nom: &DuffingParams, true_p: &DuffingParams, k0: f64, r: f64) -> f64 {
    let f = |x: f64| {
        nom.mass_kg * k0 * (r - x) + nom.spring_force_n(x)
            - true_p.spring_force_n(x) * nom.kt_n_per_u / true_p.kt_n_per_u
    };
    let (mut lo, mut hi) = (0.0, r);
    assert!(f(lo) > 0.0 && f(hi) < 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// The largest |a − b| over two equally long columns.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(
        a.len(),
        b.len(),
        "columns of different runs differ in length"
    );
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// Runs the `ngpc` binary in `dir`: (exit code, stdout, stderr).
pub fn ngpc_in(dir: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ngpc"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The path of shipped scenario `name` (`models/scenarios/<name>.toml`), as text.
pub fn scenario_file(name: &str) -> String {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models/scenarios")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}
