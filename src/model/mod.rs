//! The nominal models the controllers know: a SISO control-affine abstraction and the Duffing
//! slider of the paper's eq. (42), the only home of its equations. URDF loading lives in
//! [`urdf`].

mod duffing;
pub mod urdf;

pub use duffing::{CubicDamper, DuffingModel, DuffingParams};

/// Largest state dimension a [`ControlAffineModel`] may have (stack buffers are this size).
pub const MAX_STATE: usize = 8;

/// Largest relative degree a controller can be built for (reference derivatives are carried up
/// to this order).
pub const MAX_RELATIVE_DEGREE: usize = 8;

/// A single-input single-output control-affine model (eq. 1):
///
/// ```text
/// ẋ = f(x) + g1(x)·u + g2(x)·b,    y = h(x)
/// ```
///
/// with a well-defined relative degree ρ for both the input and the disturbance (assumption A2
/// and section 2.2). Everything the NGPC family needs is read through this trait, so a
/// controller knows a plant only through the model it was given.
pub trait ControlAffineModel: Send + Sync {
    /// Dimension n of the state x (at most [`MAX_STATE`]).
    fn state_dim(&self) -> usize;
    /// Relative degree ρ of u → y and of b → y (at most [`MAX_RELATIVE_DEGREE`]).
    fn relative_degree(&self) -> usize;
    /// `L_f^i h(x)` for `i = 0..=ρ`, written to `out[0..=ρ]`.
    fn lie_derivatives(&self, x: &[f64], out: &mut [f64]);
    /// `G1(x) = L_{g1} L_f^{ρ-1} h(x)` (eq. 4).
    fn input_gain(&self, x: &[f64]) -> f64;
    /// `G2(x) = L_{g2} L_f^{ρ-1} h(x)` (eq. 10).
    fn disturbance_gain(&self, x: &[f64]) -> f64;
    /// The drift vector field f(x), written to `out[0..n]`.
    fn drift(&self, x: &[f64], out: &mut [f64]);
    /// The input vector field g1(x).
    fn input_field(&self, x: &[f64], out: &mut [f64]);
    /// The disturbance vector field g2(x).
    fn disturbance_field(&self, x: &[f64], out: &mut [f64]);
    /// The gradient `∂(L_f^{ρ-1} h)/∂x`, so that the observer gain is
    /// `l(x) = p0·∂(L_f^{ρ-1} h)/∂x` (eq. 26, ERRATA E6).
    fn observer_gradient(&self, x: &[f64], out: &mut [f64]);
}

/// The observer's terms `l(x)f(x)`, `l(x)g1(x)` and `l(x)g2(x)` with
/// `l(x) = p0·∂(L_f^{ρ-1} h)/∂x` (eqs. 20 and 26; ERRATA E5: the `h(x)` printed in (19)–(20) is
/// this gain `l(x)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverTerms {
    /// `l(x)·f(x)`; equals `p0·L_f^ρ h(x)`.
    pub lf: f64,
    /// `l(x)·g1(x)`; equals `p0·G1(x)`.
    pub lg1: f64,
    /// `l(x)·g2(x)`; equals `p0·G2(x)`, the estimate's convergence rate (Lemma 1).
    pub lg2: f64,
}

/// Computes [`ObserverTerms`] from the vector fields, by the dot products of the paper's
/// observer (not through the identities `l·f = p0·L_f^ρ h` etc., which tests check).
pub fn observer_terms<M: ControlAffineModel + ?Sized>(
    model: &M,
    p0: f64,
    x: &[f64],
) -> ObserverTerms {
    let n = model.state_dim();
    let mut grad = [0.0; MAX_STATE];
    let mut v = [0.0; MAX_STATE];
    model.observer_gradient(x, &mut grad[..n]);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    model.drift(x, &mut v[..n]);
    let lf = p0 * dot(&grad[..n], &v[..n]);
    model.input_field(x, &mut v[..n]);
    let lg1 = p0 * dot(&grad[..n], &v[..n]);
    model.disturbance_field(x, &mut v[..n]);
    let lg2 = p0 * dot(&grad[..n], &v[..n]);
    ObserverTerms { lf, lg1, lg2 }
}

/// Why a model's parameters were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter is not finite or outside its physical range.
    #[error("model parameter `{name}` = {value} is invalid: {allowed}")]
    Parameter {
        /// The parameter's name, with its unit.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

pub(crate) fn check_param(
    name: &'static str,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), ModelError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ModelError::Parameter {
            name,
            value,
            allowed,
        })
    }
}
