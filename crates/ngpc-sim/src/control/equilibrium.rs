//! The nominal model at rest: an equilibrium with the output at a given value (the operating
//! point), the model linearised there by forward-mode AD (never finite differences), for the
//! analysis of a loop (`ngpc analyze`) and the checks a scenario's model gets before it runs.

use nalgebra::{DMatrix, DVector};
use ngpc_core::ad::Scalar;
use ngpc_core::ad::{Dual, dual};
use ngpc_core::model::SliderDynamics;

use crate::input::Num;

/// Why the nominal model has no operating point, or cannot be linearised at one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EquilibriumError {
    /// The model has no [`ngpc_core::ad::Fields`] to differentiate.
    #[error("the nominal model cannot be differentiated (it is not written with Fields)")]
    NotDifferentiable,
    /// Newton's method found no equilibrium.
    #[error(
        "no equilibrium with the output at {} found near the state {guess:?} (f + g·u = 0 and \
         h = {} from the initial state, {iterations} Newton steps: {why})",
        Num(*.output), Num(*.output)
    )]
    NoEquilibrium {
        /// The output asked for.
        output: f64,
        /// The start of the search.
        guess: Vec<f64>,
        /// Steps taken.
        iterations: usize,
        /// What stopped it.
        why: String,
    },
    /// The input gain vanishes at the operating point.
    #[error(
        "the input gain G1 = L_g L_f^(rho-1) h vanishes at the operating point {state:?} \
         (G1 = {}): u does not reach the output there, so no controller of the family can hold it",
        Num(*.g1)
    )]
    InputGain {
        /// The state.
        state: Vec<f64>,
        /// G1 there.
        g1: f64,
    },
}

/// An equilibrium of the nominal model: `f(x) + g(x)·u = 0` with the output at its value.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct OperatingPoint {
    /// The state x*.
    pub state: Vec<f64>,
    /// The input u* that holds it.
    pub u: f64,
    /// The output h(x*).
    pub output: f64,
}

/// Newton's method on `F(x, u) = (f(x) + g(x)·u, h(x) − output) = 0` from `guess` (u from 0),
/// every Jacobian by forward-mode AD.
pub fn operating_point(
    model: &dyn SliderDynamics,
    output: f64,
    guess: &[f64],
) -> Result<OperatingPoint, EquilibriumError> {
    let n = model.state_dim();
    let mut z: Vec<f64> = guess[..n].iter().copied().chain([0.0]).collect();
    let fail = |iterations: usize, why: String| EquilibriumError::NoEquilibrium {
        output,
        guess: guess[..n].to_vec(),
        iterations,
        why,
    };
    const STEPS: usize = 60;
    for it in 0..STEPS {
        let (value, jac) = residual(model, &z, output)?;
        let size = value.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let scale = 1.0 + z.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if !size.is_finite() {
            return Err(fail(it, "the model is not finite there".into()));
        }
        if size <= 1e-13 * scale {
            let op = OperatingPoint {
                state: z[..n].to_vec(),
                u: z[n],
                output,
            };
            return check_input_gain(model, op);
        }
        // An isolated equilibrium: Newton's step. A manifold of them (an internal state the
        // equilibrium does not fix, such as a position under a velocity output's integrator):
        // the least-norm step, which stays near the guess along the manifold.
        let step = match jac.clone().lu().solve(&value) {
            Some(step) => step,
            None => jac
                .svd(true, true)
                .solve(&value, 1e-12 * scale)
                .map_err(|_| fail(it, "the Jacobian of (f + g·u, h) is singular".into()))?,
        };
        for (zi, si) in z.iter_mut().zip(step.iter()) {
            *zi -= si;
        }
    }
    Err(fail(STEPS, "it did not converge".into()))
}

/// `F(z)` and its Jacobian at `z = (x, u)`, one dual pass per column.
fn residual(
    model: &dyn SliderDynamics,
    z: &[f64],
    output: f64,
) -> Result<(DVector<f64>, DMatrix<f64>), EquilibriumError> {
    let n = model.state_dim();
    let mut value = DVector::zeros(n + 1);
    let mut jac = DMatrix::zeros(n + 1, n + 1);
    for col in 0..=n {
        let x: Vec<Dual> = (0..n)
            .map(|i| dual(z[i], if i == col { 1.0 } else { 0.0 }))
            .collect();
        let u = dual(z[n], if col == n { 1.0 } else { 0.0 });
        let (f, g, _) = fields(model, &x)?;
        let q = model
            .tangent_quantities(&x)
            .ok_or(EquilibriumError::NotDifferentiable)?;
        for i in 0..n {
            let r = f[i] + g[i] * u;
            value[i] = r.c[0];
            jac[(i, col)] = r.c[1];
        }
        value[n] = q.lie[0].c[0] - output;
        jac[(n, col)] = q.lie[0].c[1];
    }
    Ok((value, jac))
}

type Fields3 = (Vec<Dual>, Vec<Dual>, Vec<Dual>);

/// f, g, p at a dual state.
fn fields(model: &dyn SliderDynamics, x: &[Dual]) -> Result<Fields3, EquilibriumError> {
    let n = x.len();
    let zero = dual(0.0, 0.0);
    let (mut f, mut g, mut p) = (vec![zero; n], vec![zero; n], vec![zero; n]);
    if !model.tangent_fields(x, (&mut f, &mut g, &mut p)) {
        return Err(EquilibriumError::NotDifferentiable);
    }
    Ok((f, g, p))
}

fn check_input_gain(
    model: &dyn SliderDynamics,
    op: OperatingPoint,
) -> Result<OperatingPoint, EquilibriumError> {
    let g1 = model.input_gain(&op.state);
    if g1.is_finite() && g1.abs() > 1e-12 * (1.0 + model.output_of(&op.state).abs()) {
        Ok(op)
    } else {
        Err(EquilibriumError::InputGain {
            state: op.state,
            g1,
        })
    }
}

/// The plant linearised at the operating point: `ẋ = A·x + B·u`, `A = ∂(f + g·u*)/∂x`, `B = g`.
pub fn linearise(
    model: &dyn SliderDynamics,
    op: &OperatingPoint,
) -> Result<(DMatrix<f64>, DMatrix<f64>), EquilibriumError> {
    let n = op.state.len();
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, 1);
    for col in 0..n {
        let x: Vec<Dual> = (0..n)
            .map(|i| dual(op.state[i], if i == col { 1.0 } else { 0.0 }))
            .collect();
        let (f, g, _) = fields(model, &x)?;
        for i in 0..n {
            a[(i, col)] = (f[i] + g[i].mul_cst(op.u)).c[1];
            b[(i, 0)] = g[i].c[0];
        }
    }
    Ok((a, b))
}
