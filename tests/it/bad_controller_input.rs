//! Bad controller input gives clear errors, never a panic.

use ngpc_testbed::control::{
    ControlError, DisturbanceMode, DuffingPidPredictive, Gains, Ngpc, PiPredictive, Start,
};
use ngpc_testbed::model::{ControlAffineModel, CubicDamper, DuffingModel, DuffingParams};

fn model(kt: f64) -> DuffingModel {
    DuffingModel::new(DuffingParams {
        kt_n_per_u: kt,
        ..DuffingParams::PAPER
    })
    .unwrap()
}

#[test]
fn p0_of_the_wrong_sign_or_zero_is_refused() {
    let g = Gains::new(2, 3, 1.0).unwrap();
    for p0 in [-20.0, 0.0, f64::NAN] {
        for mode in [
            DisturbanceMode::Observer {
                p0,
                start: Start::Bumpless,
            },
            DisturbanceMode::Integral {
                p0,
                start: Start::Paper,
            },
        ] {
            let e = Ngpc::new(model(1.0), g.clone(), mode).unwrap_err();
            assert!(matches!(e, ControlError::ObserverGain { .. }), "{e}");
            assert!(e.to_string().contains("sign of G2"), "{e}");
        }
        let e = DuffingPidPredictive::new(&model(1.0), &g, p0, Start::Paper).unwrap_err();
        assert!(e.to_string().contains("p0"), "{e}");
    }
}

#[test]
fn zero_input_gain_is_refused() {
    let g = Gains::new(2, 3, 1.0).unwrap();
    let e = Ngpc::new(model(0.0), g.clone(), DisturbanceMode::Known { b_n: 0.0 }).unwrap_err();
    assert!(matches!(e, ControlError::InputGain { .. }), "{e}");
    assert!(e.to_string().contains("G1"), "{e}");
    let e = DuffingPidPredictive::new(&model(0.0), &g, 20.0, Start::Paper).unwrap_err();
    assert!(e.to_string().contains("G1"), "{e}");
    let damper = CubicDamper {
        mass_kg: 1.0,
        damping_ns_m: 1.0,
        damping3_ns3_m3: 0.0,
        kt_n_per_u: 0.0,
    };
    let e =
        PiPredictive::new(damper, Gains::new(1, 0, 1.0).unwrap(), 1.0, Start::Paper).unwrap_err();
    assert!(e.to_string().contains("G1"), "{e}");
}

/// `y^{[n]} = u + b`: an integrator chain of relative degree n.
#[derive(Debug)]
struct Chain(usize);

impl ControlAffineModel for Chain {
    fn state_dim(&self) -> usize {
        self.0
    }
    fn relative_degree(&self) -> usize {
        self.0
    }
    fn lie_derivatives(&self, x: &[f64], out: &mut [f64]) {
        out[..self.0].copy_from_slice(x);
        out[self.0] = 0.0;
    }
    fn input_gain(&self, _x: &[f64]) -> f64 {
        1.0
    }
    fn disturbance_gain(&self, _x: &[f64]) -> f64 {
        1.0
    }
    fn drift(&self, x: &[f64], out: &mut [f64]) {
        out[..self.0 - 1].copy_from_slice(&x[1..]);
        out[self.0 - 1] = 0.0;
    }
    fn input_field(&self, _x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        out[self.0 - 1] = 1.0;
    }
    fn disturbance_field(&self, x: &[f64], out: &mut [f64]) {
        self.input_field(x, out);
    }
    fn observer_gradient(&self, _x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        out[self.0 - 1] = 1.0;
    }
}

#[test]
fn non_hurwitz_gains_are_refused_unless_allowed() {
    let g5 = Gains::new(5, 0, 1.0).unwrap();
    assert!(!g5.hurwitz);
    let e = Ngpc::new(Chain(5), g5.clone(), DisturbanceMode::Known { b_n: 0.0 }).unwrap_err();
    assert!(e.to_string().contains("not Hurwitz"), "{e}");
    assert!(Ngpc::new_allow_unstable(Chain(5), g5, DisturbanceMode::Known { b_n: 0.0 }).is_ok());
    // A degree mismatch between the gains and the model is its own error.
    let e = Ngpc::new(
        model(1.0),
        Gains::new(3, 1, 1.0).unwrap(),
        DisturbanceMode::Known { b_n: 0.0 },
    )
    .unwrap_err();
    assert!(matches!(e, ControlError::RelativeDegree { .. }), "{e}");
}

#[test]
fn wrong_relative_degree_is_refused() {
    let g1 = Gains::new(1, 0, 1.0).unwrap();
    let e = DuffingPidPredictive::new(&model(1.0), &g1, 20.0, Start::Paper).unwrap_err();
    assert!(e.to_string().contains("relative degree 2"), "{e}");
    let e = PiPredictive::new(model(1.0), &g1, 20.0, Start::Paper).unwrap_err();
    assert!(e.to_string().contains("relative degree 1"), "{e}");
}

#[test]
fn invalid_model_parameters_are_refused() {
    for (p, field) in [
        (
            DuffingParams {
                mass_kg: 0.0,
                ..DuffingParams::PAPER
            },
            "mass_kg",
        ),
        (
            DuffingParams {
                mass_kg: f64::NAN,
                ..DuffingParams::PAPER
            },
            "mass_kg",
        ),
        (
            DuffingParams {
                damping_ns_m: -1.0,
                ..DuffingParams::PAPER
            },
            "damping_ns_m",
        ),
        (
            DuffingParams {
                f3_n_m3: f64::INFINITY,
                ..DuffingParams::PAPER
            },
            "f3_n_m3",
        ),
    ] {
        let e = DuffingModel::new(p).unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
    }
}
