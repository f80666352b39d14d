use std::path::Path;
use std::time::Instant;
use ngpc_testbed::model::urdf::load_slider;
use ngpc_testbed::plant::engine::SolverSettings;
use ngpc_testbed::plant::{EngineConfig, EnginePlant, Plant};

fn free(b0: f64, v0: f64, iters: usize, h: f64, s: SolverSettings) -> EnginePlant {
    let mut sp = load_slider(Path::new("models/slider.urdf"), None).unwrap();
    sp.damping_ns_m = 0.0;
    let mut cfg = EngineConfig::from_spec(sp, h);
    cfg.f1_n_m = 0.0; cfg.f3_n_m3 = 0.0; cfg.coulomb_n = b0; cfg.initial_velocity_m_s = v0;
    cfg.solver_iterations = iters; cfg.solver = s;
    EnginePlant::new(cfg)
}

fn eval(iters: usize, s: SolverSettings) {
    let mut creep: f64 = 0.0; let mut frerr: f64 = 0.0;
    for f in [0.05, 0.1, 0.19] {
        let mut p = free(0.2, 0.0, iters, 1e-3, s);
        p.command(f);
        for k in 0..2000 { p.step(); if k > 10 { creep = creep.max(p.measure().velocity_m_s.abs()); frerr = frerr.max((p.truth().friction_force_n + f).abs()/f); } }
    }
    let mut slide_fr: f64 = 0.0; let mut nerr: f64 = 0.0; let mut aerr: f64 = 0.0;
    for f in [0.21, 0.3, 0.5, 1.0] {
        let mut p = free(0.2, 0.0, iters, 1e-3, s);
        p.command(f);
        for _ in 0..100 { p.step(); }
        let v0 = p.measure().velocity_m_s;
        for _ in 0..1000 { p.step(); slide_fr = slide_fr.max((p.truth().friction_force_n + 0.2).abs()/0.2); nerr = nerr.max((p.truth().normal_force_n - 9.81).abs()/9.81); }
        let a = p.measure().velocity_m_s - v0; aerr = aerr.max((a - (f-0.2)).abs()/(f-0.2));
    }
    let mut p = free(0.2, 0.0, iters, 1e-3, s);
    p.command(0.5);
    let t = Instant::now();
    let n = 100_000;
    for _ in 0..n { p.step(); if p.measure().position_m > 0.4 { p.command(-0.5); } else if p.measure().position_m < -0.4 { p.command(0.5); } }
    let sps = n as f64 / t.elapsed().as_secs_f64();
    let spring = {
        let mut sp = load_slider(Path::new("models/slider.urdf"), None).unwrap();
        sp.damping_ns_m = 0.0;
        let mut cfg = EngineConfig::from_spec(sp, 1e-3);
        cfg.coulomb_n = 0.0; cfg.initial_position_m = 0.01; cfg.solver_iterations = iters; cfg.solver = s;
        let params = cfg.true_params();
        let mut e = EnginePlant::new(cfg);
        let mut mc = ngpc_testbed::plant::ModelPlantConfig::new(params, 1e-5); mc.initial_position_m = 0.01;
        let mut m = ngpc_testbed::plant::ModelPlant::new(mc);
        e.command(0.0); m.command(0.0);
        let mut worst: f64 = 0.0;
        for _ in 0..2000 { e.step(); for _ in 0..100 { m.step(); } worst = worst.max((e.measure().position_m - m.measure().position_m).abs()); }
        worst / 0.01 * 100.0
    };
    println!("spring {spring:.3}% it {iters} pgs {} stab {} hz {} z {} wj {}: creep {creep:.2e}, stuckfr {:.2}%, slidefr {:.3}%, normal {:.3}%, accel {:.3}%, {sps:.0}/s",
        s.pgs_iterations, s.stabilization_iterations, s.static_contact_hz, s.static_contact_damping, s.warmstart_joints, frerr*100.0, slide_fr*100.0, nerr*100.0, aerr*100.0);
}

fn windows(it: usize, s: SolverSettings) {
    for f in [0.05, 0.19] {
        let mut p = free(0.2, 0.0, it, 1e-3, s);
        p.command(f);
        let mut w = [0.0f64; 5];
        for k in 0..3000 { p.step(); let i = if k < 3 { 0 } else if k < 10 { 1 } else if k < 30 { 2 } else if k < 300 { 3 } else { 4 }; w[i] = w[i].max(p.measure().velocity_m_s.abs()); }
        println!("  it {it} pgs {} stab {} rec {} push {f}: max|v| [0,3) [3,10) [10,30) [30,300) [300,3000): {w:?} x_end {:.2e}", s.pgs_iterations, s.stabilization_iterations, s.contact_recycling, p.measure().position_m);
    }
}
fn main() {
    let d = SolverSettings::default();
    for (pgs, stab) in [(2, 2), (1, 2), (1, 3), (2, 3)] {
        let s = SolverSettings { pgs_iterations: pgs, stabilization_iterations: stab, ..d };
        windows(1, s);
        eval(1, s);
    }
}
