//! The exact linearisation of a loop at an operating point: the nominal model's f, g and each
//! controller's law, rate and update differentiated by forward-mode AD
//! ([`ngpc_core::ad::derivatives_of`] on dual numbers), never by finite differences, and assembled into the loop transfer
//! broken at the plant input.
//!
//! The loop: the plant receives `u_p`, the controller commands `u_c` (its own state reads the
//! u it commanded, as the actuator applies it when nothing saturates), and
//! `L = −u_c/u_p`, so the closed loop's sensitivity from an input disturbance to u_p is
//! `(1 + L)⁻¹` (python-control's `margin(L)` convention). Run sampled (the default) the loop
//! is linearised in discrete time at the control period: the plant by zero-order hold
//! (`e^{A·T}`, exact), the controller's update as the code advances it, the sensor's
//! difference and filter exactly, and its delay line of d ticks as the factor `z^-d` it is
//! (the controller is linear at the point, so delaying all it measures by d ticks delays its
//! u by d ticks: `L = z^-d·L0` exactly, [`StateSpace::delay_ticks`]); run continuous
//! (`model_loop = "continuous"`) it is the continuous loop.

use nalgebra::{Complex, DMatrix, DVector};
use ngpc_core::ad::dual;
use ngpc_core::control::TangentInput;
use ngpc_core::control::{Controller, RefSample};
use ngpc_core::model::MAX_STATE;

pub use ngpc_sim::control::equilibrium::{
    EquilibriumError, OperatingPoint, linearise as plant, operating_point,
};
use ngpc_sim::input::Num;
use ngpc_sim::sensor::{SensorSpec, VelocitySource};

/// Why a loop could not be linearised.
#[derive(Debug, thiserror::Error)]
pub enum LinearError {
    /// The nominal model at rest: no equilibrium, or not differentiable there.
    #[error(transparent)]
    Equilibrium(#[from] EquilibriumError),
    /// The controller cannot be differentiated.
    #[error("{0} cannot be linearised (its law is not written for automatic differentiation)")]
    Controller(String),
    /// The controller does not hold the operating point.
    #[error(
        "{controller} does not hold the operating point: at rest there it commands u = {} where \
         the equilibrium needs u = {} (its state cannot make up the difference)",
        Num(*.commanded), Num(*.needed)
    )]
    NotHeld {
        /// The controller's label.
        controller: String,
        /// u it commands.
        commanded: f64,
        /// u the equilibrium needs.
        needed: f64,
    },
}

/// A linear state-space system `x⁺ = A·x + B·u`, `y = C·x + D·u` (x⁺ = ẋ when continuous),
/// its output delayed by [`StateSpace::delay_ticks`] samples when sampled.
#[derive(Clone, Debug)]
pub struct StateSpace {
    /// A.
    pub a: DMatrix<f64>,
    /// B (one column).
    pub b: DMatrix<f64>,
    /// C (one row).
    pub c: DMatrix<f64>,
    /// D (1×1).
    pub d: DMatrix<f64>,
    /// The sample time in s; `None` when continuous.
    pub sample_time_s: Option<f64>,
    /// The output delayed by this many samples (a sampled system only): the transfer is
    /// `z^-d·(C·(zI − A)⁻¹·B + D)`, the delay kept as the factor it is rather than as d
    /// states ([`StateSpace::realised`] builds those).
    pub delay_ticks: usize,
}

impl StateSpace {
    /// The transfer at the angular frequency ω: `C·(sI − A)⁻¹·B + D` at `s = jω`, or at
    /// `z = e^{jωT}` when sampled (times `z^-d` for the delay).
    pub fn response(&self, omega_rad_s: f64) -> Complex<f64> {
        let l = self.undelayed(omega_rad_s);
        match self.sample_time_s {
            Some(t) if self.delay_ticks > 0 => {
                l * Complex::from_polar(1.0, -(self.delay_ticks as f64) * omega_rad_s * t)
            }
            _ => l,
        }
    }

    /// The transfer without the output delay (whose gain is 1 at every frequency).
    pub fn undelayed(&self, omega_rad_s: f64) -> Complex<f64> {
        let n = self.a.nrows();
        let s = match self.sample_time_s {
            None => Complex::new(0.0, omega_rad_s),
            Some(t) => Complex::from_polar(1.0, omega_rad_s * t),
        };
        let d = Complex::new(self.d[(0, 0)], 0.0);
        if n == 0 {
            return d;
        }
        let m = DMatrix::from_fn(n, n, |i, j| {
            let v = Complex::new(-self.a[(i, j)], 0.0);
            if i == j { v + s } else { v }
        });
        let b = DVector::from_fn(n, |i, _| Complex::new(self.b[(i, 0)], 0.0));
        match m.lu().solve(&b) {
            Some(x) => (0..n).map(|i| x[i] * self.c[(0, i)]).sum::<Complex<f64>>() + d,
            None => Complex::new(f64::INFINITY, 0.0),
        }
    }

    /// The same transfer with the delay as states: `w_1⁺ = C·x + D·u`, `w_{j+1}⁺ = w_j`,
    /// `y = w_d` (d states, one per tick: the delay on the scalar output); itself when there
    /// is no delay.
    pub fn realised(&self) -> StateSpace {
        let d = self.delay_ticks;
        if d == 0 || self.sample_time_s.is_none() {
            return StateSpace {
                delay_ticks: 0,
                ..self.clone()
            };
        }
        let n = self.a.nrows();
        let mut a = DMatrix::zeros(n + d, n + d);
        let mut b = DMatrix::zeros(n + d, 1);
        let mut c = DMatrix::zeros(1, n + d);
        a.view_mut((0, 0), (n, n)).copy_from(&self.a);
        b.view_mut((0, 0), (n, 1)).copy_from(&self.b);
        a.view_mut((n, 0), (1, n)).copy_from(&self.c);
        b[(n, 0)] = self.d[(0, 0)];
        for j in 1..d {
            a[(n + j, n + j - 1)] = 1.0;
        }
        c[(0, n + d - 1)] = 1.0;
        StateSpace {
            a,
            b,
            c,
            d: DMatrix::zeros(1, 1),
            sample_time_s: self.sample_time_s,
            delay_ticks: 0,
        }
    }

    /// The closed loop's state matrix with `u = −y` (negative unity feedback; D = 0), the
    /// delay realised.
    pub fn closed_loop(&self) -> DMatrix<f64> {
        let r = self.realised();
        &r.a - &r.b * &r.c
    }

    /// Eigenvalues of a square matrix, sorted by real then imaginary part.
    pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
        if a.nrows() == 0 {
            return Vec::new();
        }
        let mut v: Vec<Complex<f64>> = a.clone().complex_eigenvalues().iter().copied().collect();
        v.sort_by(|p, q| p.re.total_cmp(&q.re).then(p.im.total_cmp(&q.im)));
        v
    }
}

/// A controller linearised at an operating point, with `s` the state it measures:
/// `u = Kx·s + Kξ·ξ`, `ξ̇ = Rx·s + Rξ·ξ + Ru·u`, `ξ⁺ = Nx·s + Nξ·ξ + Nu·u`.
#[derive(Clone, Debug)]
pub struct ControllerJacobian {
    /// Whether the controller has a state ξ.
    pub has_state: bool,
    /// ξ at the operating point.
    pub xi: f64,
    /// ∂u/∂s.
    pub kx: Vec<f64>,
    /// ∂u/∂ξ.
    pub kxi: f64,
    /// ∂ξ̇/∂s.
    pub rx: Vec<f64>,
    /// ∂ξ̇/∂ξ.
    pub rxi: f64,
    /// ∂ξ̇/∂u.
    pub ru: f64,
    /// ∂ξ⁺/∂s.
    pub nx: Vec<f64>,
    /// ∂ξ⁺/∂ξ.
    pub nxi: f64,
    /// ∂ξ⁺/∂u.
    pub nu: f64,
}

/// Where a controller is linearised: the state it measures, its reference, its state ξ and
/// the u it applied.
#[derive(Clone, Copy, Debug)]
pub struct ControllerPoint<'a> {
    /// The measured state.
    pub state: &'a [f64],
    /// The reference and its derivatives.
    pub reference: &'a RefSample,
    /// ξ.
    pub xi: f64,
    /// The applied u.
    pub u: f64,
    /// The control period in s.
    pub period_s: f64,
}

/// The law, rate and update along direction `dir` (state components, then ξ, then u).
fn tangent_at(
    ctrl: &dyn Controller,
    label: &str,
    at: &ControllerPoint<'_>,
    dir: Option<usize>,
) -> Result<ngpc_core::control::Tangent, LinearError> {
    let n = at.state.len();
    let d = |k: usize| if dir == Some(k) { 1.0 } else { 0.0 };
    let mut x = [dual(0.0, 0.0); MAX_STATE];
    for (i, xi) in x.iter_mut().enumerate().take(n) {
        *xi = dual(at.state[i], d(i));
    }
    let input = TangentInput {
        time_s: 0.0,
        period_s: at.period_s,
        state: &x[..n],
        reference: at.reference,
        xi: dual(at.xi, d(n)),
        u_applied: dual(at.u, d(n + 1)),
    };
    ctrl.tangent(&input)
        .ok_or_else(|| LinearError::Controller(label.to_owned()))
}

/// The controller's Jacobian at `at` (any point: an equilibrium or a moment of a run).
pub fn controller_at(
    ctrl: &dyn Controller,
    label: &str,
    at: &ControllerPoint<'_>,
) -> Result<ControllerJacobian, LinearError> {
    let n = at.state.len();
    let cols: Vec<_> = (0..n + 2)
        .map(|k| tangent_at(ctrl, label, at, Some(k)))
        .collect::<Result<_, _>>()?;
    let part = |k: usize| &cols[k];
    Ok(ControllerJacobian {
        has_state: ctrl.has_state(),
        xi: at.xi,
        kx: (0..n).map(|k| part(k).out.u.c[1]).collect(),
        kxi: part(n).out.u.c[1],
        rx: (0..n).map(|k| part(k).rate.c[1]).collect(),
        rxi: part(n).rate.c[1],
        ru: part(n + 1).rate.c[1],
        nx: (0..n).map(|k| part(k).next.c[1]).collect(),
        nxi: part(n).next.c[1],
        nu: part(n + 1).next.c[1],
    })
}

/// The controller's Jacobian at the operating point, its state ξ* set so that it commands u*
/// there (the law is affine in ξ: one Newton step, checked).
pub fn controller(
    ctrl: &dyn Controller,
    label: &str,
    op: &OperatingPoint,
    period_s: f64,
) -> Result<ControllerJacobian, LinearError> {
    let n = op.state.len();
    let reference = RefSample::constant(op.output);
    let mut at = ControllerPoint {
        state: &op.state,
        reference: &reference,
        xi: 0.0,
        u: op.u,
        period_s,
    };
    if ctrl.has_state() {
        for _ in 0..3 {
            let t = tangent_at(ctrl, label, &at, Some(n))?;
            if t.out.u.c[1] == 0.0 || !t.out.u.c[1].is_finite() {
                break;
            }
            at.xi -= (t.out.u.c[0] - op.u) / t.out.u.c[1];
        }
    }
    let commanded = tangent_at(ctrl, label, &at, None)?.out.u.c[0];
    if !(commanded - op.u).abs().le(&(1e-9 * (1.0 + op.u.abs()))) {
        return Err(LinearError::NotHeld {
            controller: label.to_owned(),
            commanded,
            needed: op.u,
        });
    }
    controller_at(ctrl, label, &at)
}

/// The sensor as a discrete linear system from the true state x (n) to the state the
/// controller sees (n): `σ⁺ = Aσ·σ + Bσ·x`, `s = Cσ·σ + Dσ·x`. The position and the other
/// states pass; the velocity is measured, differenced or filtered. Its delay line
/// (`spec.delay_ticks`) is not in it: [`loop_transfer`] takes it as the loop's `z^-d`.
/// Bias, noise and the encoder's rounding are not linear and are left out (the caller notes
/// them).
pub fn sensor(spec: &SensorSpec, n: usize, period_s: f64) -> StateSpaceMimo {
    // The measurement before the delay: states [last position, filter] as needed.
    let mut m = StateSpaceMimo::pass(n);
    if n >= 2 {
        match spec.velocity {
            VelocitySource::Measured => {}
            VelocitySource::BackwardDifference => {
                // q⁺ = x0; v = (x0 − q)/T.
                m = StateSpaceMimo::zeros(1, n, n);
                m.b[(0, 0)] = 1.0;
                m.d = DMatrix::identity(n, n);
                m.d[(1, 1)] = 0.0;
                m.d[(1, 0)] = 1.0 / period_s;
                m.c[(1, 0)] = -1.0 / period_s;
            }
            VelocitySource::FilteredDifference { cutoff_hz } => {
                // v = α·F + (1 − α)(x0 − q)/T, F⁺ = v, q⁺ = x0 (the code's filter).
                let alpha = (-2.0 * std::f64::consts::PI * cutoff_hz * period_s).exp();
                let k = (1.0 - alpha) / period_s;
                m = StateSpaceMimo::zeros(2, n, n);
                m.d = DMatrix::identity(n, n);
                m.d[(1, 1)] = 0.0;
                m.d[(1, 0)] = k;
                m.c[(1, 0)] = -k;
                m.c[(1, 1)] = alpha;
                m.b[(0, 0)] = 1.0;
                m.a[(1, 0)] = -k;
                m.a[(1, 1)] = alpha;
                m.b[(1, 0)] = k;
            }
        }
    }
    m
}

/// A linear system with several inputs and outputs (the sensor).
#[derive(Clone, Debug)]
pub struct StateSpaceMimo {
    /// A.
    pub a: DMatrix<f64>,
    /// B.
    pub b: DMatrix<f64>,
    /// C.
    pub c: DMatrix<f64>,
    /// D.
    pub d: DMatrix<f64>,
}

impl StateSpaceMimo {
    fn zeros(states: usize, inputs: usize, outputs: usize) -> Self {
        Self {
            a: DMatrix::zeros(states, states),
            b: DMatrix::zeros(states, inputs),
            c: DMatrix::zeros(outputs, states),
            d: DMatrix::zeros(outputs, inputs),
        }
    }

    /// The identity, no state.
    fn pass(n: usize) -> Self {
        let mut s = Self::zeros(0, n, n);
        s.d = DMatrix::identity(n, n);
        s
    }
}

/// `e^{A·T}` and `∫₀ᵀ e^{A·s} ds·B`: the zero-order hold, from the exponential of
/// `[[A, B], [0, 0]]·T`.
pub fn zero_order_hold(a: &DMatrix<f64>, b: &DMatrix<f64>, t: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let mut m = DMatrix::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * t));
    m.view_mut((0, n), (n, 1)).copy_from(&(b * t));
    let e = m.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, 1)).into_owned(),
    )
}

/// The loop transfer `L = −u_c/u_p` of the plant `(A, B)` (continuous) under the controller
/// `k` seeing the state through `sensor` and `delay_ticks` ticks of delay, sampled at
/// `period_s` or continuous (no delay).
///
/// State: `[x; ξ; σ]`. Sampled: `x⁺ = Ad·x + Bd·u_p`, `s = Cσ·σ + Dσ·x`,
/// `u_c = Kx·s + Kξ·ξ`, `ξ⁺ = Nx·s + Nξ·ξ + Nu·u_c`, `σ⁺ = Aσ·σ + Bσ·x`, then `z^-d`.
/// Continuous: the same with the rates (no sensor dynamics).
pub fn loop_transfer(
    plant: (&DMatrix<f64>, &DMatrix<f64>),
    k: &ControllerJacobian,
    sensor: &StateSpaceMimo,
    delay_ticks: usize,
    period_s: Option<f64>,
) -> StateSpace {
    let (a, b) = plant;
    let n = a.nrows();
    let nx = usize::from(k.has_state);
    let ns = sensor.a.nrows();
    let size = n + nx + ns;
    let kx = DMatrix::from_row_slice(1, n, &k.kx);
    // u_c as a row over [x; ξ; σ].
    let mut u_row = DMatrix::zeros(1, size);
    u_row.view_mut((0, 0), (1, n)).copy_from(&(&kx * &sensor.d));
    if nx == 1 {
        u_row[(0, n)] = k.kxi;
    }
    if ns > 0 {
        u_row
            .view_mut((0, n + nx), (1, ns))
            .copy_from(&(&kx * &sensor.c));
    }
    let (ap, bp, gx, gxi, gu) = match period_s {
        Some(t) => {
            let (ad, bd) = zero_order_hold(a, b, t);
            (ad, bd, &k.nx, k.nxi, k.nu)
        }
        None => (a.clone(), b.clone(), &k.rx, k.rxi, k.ru),
    };
    let mut big = DMatrix::zeros(size, size);
    let mut bb = DMatrix::zeros(size, 1);
    big.view_mut((0, 0), (n, n)).copy_from(&ap);
    bb.view_mut((0, 0), (n, 1)).copy_from(&bp);
    if nx == 1 {
        // ξ's row: G_s·s + G_ξ·ξ + G_u·u_c, with s and u_c expanded over the state.
        let gs = DMatrix::from_row_slice(1, n, gx);
        let mut row = DMatrix::zeros(1, size);
        row.view_mut((0, 0), (1, n)).copy_from(&(&gs * &sensor.d));
        if ns > 0 {
            row.view_mut((0, n + 1), (1, ns))
                .copy_from(&(&gs * &sensor.c));
        }
        row[(0, n)] += gxi;
        row += &u_row * gu;
        big.view_mut((n, 0), (1, size)).copy_from(&row);
    }
    if ns > 0 {
        big.view_mut((n + nx, n + nx), (ns, ns))
            .copy_from(&sensor.a);
        big.view_mut((n + nx, 0), (ns, n)).copy_from(&sensor.b);
    }
    StateSpace {
        a: big,
        b: bb,
        c: -u_row,
        d: DMatrix::zeros(1, 1),
        sample_time_s: period_s,
        delay_ticks: if period_s.is_some() { delay_ticks } else { 0 },
    }
}
