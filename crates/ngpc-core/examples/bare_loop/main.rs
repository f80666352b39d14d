//! NGPC with the disturbance observer on a simulated Duffing slider, with nothing but
//! `ngpc-core`: the loop in `control_loop.rs` (fixed-size arrays, no allocation), the plant a
//! few lines of RK4 over the true model (+20 % on every mechanical parameter, a 0.5 N load the
//! controller does not know), and a self-check at the end.
//!
//! ```text
//! cargo run -p ngpc-core --example bare_loop
//! ```

mod control_loop;

use control_loop::Hardware;
use ngpc_core::control::{Controller, DisturbanceMode, LawGains, Ngpc, Start};
use ngpc_core::model::{DuffingModel, DuffingParams, SliderDynamics};
use ngpc_core::reference::Reference;

/// The true slider: `m·a = kt·u − c·v − f1·x − f3·x³ + load`, RK4 at `step_s`, u held over
/// `steps` physics steps per control period.
struct SimulatedSlider {
    model: DuffingModel,
    load_n: f64,
    x: [f64; 2],
    step_s: f64,
    steps: u32,
}

impl SimulatedSlider {
    fn rate(&self, x: [f64; 2], u: f64) -> [f64; 2] {
        let force = self.model.kt_n_per_u() * u + self.model.internal_force_n(&x) + self.load_n;
        [x[1], force / self.model.mass_kg()]
    }
}

impl Hardware<2> for SimulatedSlider {
    fn measure(&mut self) -> [f64; 2] {
        self.x
    }
    fn apply_and_hold(&mut self, u: f64) -> f64 {
        let h = self.step_s;
        for _ in 0..self.steps {
            let x = self.x;
            let k1 = self.rate(x, u);
            let k2 = self.rate([x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]], u);
            let k3 = self.rate([x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]], u);
            let k4 = self.rate([x[0] + h * k3[0], x[1] + h * k3[1]], u);
            for i in 0..2 {
                self.x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        u
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The paper's design: rho = 2, r = 3, T = 1 s gives k0 = 280/3, k1 = 16 (ERRATA E1, E2);
    // a deployed controller is handed its gains as numbers.
    let gains = LawGains::new(2, &[280.0 / 3.0, 16.0]);
    let nominal = DuffingModel::new(DuffingParams::PAPER)?;
    let ngpc = Ngpc::new(
        nominal,
        gains,
        DisturbanceMode::Observer {
            p0: 20.0,
            start: Start::Bumpless,
        },
    )?;
    let mut plant = SimulatedSlider {
        model: DuffingModel::new(DuffingParams::PAPER_PLUS_20)?,
        load_n: 0.5,
        x: [0.0, 0.0],
        step_s: 1e-4,
        steps: 10,
    };
    let reference = Reference::step(0.01);
    let mut last_estimate = 0.0;
    let running = control_loop::run(
        ngpc,
        &mut plant,
        &reference,
        (0.0, 1e-3, 5000),
        |_, _, out, _| last_estimate = out.disturbance_estimate.unwrap_or(f64::NAN),
    );
    let x = plant.x;
    println!(
        "{}: after 5 s position {:.9} m (reference 0.01 m), b̂ = {last_estimate:.6} N",
        running.controller().kind(),
        x[0]
    );
    // The observer's integral action removes the offset the model error and load would cause.
    assert!((x[0] - 0.01).abs() < 1e-6, "position {}", x[0]);
    // At rest b̂ explains what the nominal model misses: the load plus the +20 % spring.
    let p = DuffingParams::PAPER_PLUS_20;
    let q = DuffingParams::PAPER;
    let spring_gap = (p.f1_n_m - q.f1_n_m) * x[0] + (p.f3_n_m3 - q.f3_n_m3) * x[0].powi(3);
    let expected = 0.5 - spring_gap;
    assert!(
        (last_estimate - expected).abs() < 1e-4,
        "b̂ {last_estimate} vs {expected}"
    );
    Ok(())
}
