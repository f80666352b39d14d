//! Reference signals with analytic derivatives: step, smooth step, sine, and the sample of
//! one at an instant that a controller reads ([`RefSample`]).

use crate::dims::MAX_RELATIVE_DEGREE;

/// The reference and its time derivatives at one instant: `d[i]` is `y_d^{[i]}(t)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefSample {
    /// `y_d`, `ẏ_d`, … up to order [`MAX_RELATIVE_DEGREE`].
    pub d: [f64; MAX_RELATIVE_DEGREE + 1],
}

impl RefSample {
    /// A constant reference (all derivatives zero).
    pub fn constant(y: f64) -> Self {
        let mut d = [0.0; MAX_RELATIVE_DEGREE + 1];
        d[0] = y;
        Self { d }
    }
}

/// Smoothness of [`Reference::SmoothStep`]: derivatives up to this order are continuous
/// everywhere (the transition is the degree-`2n+1` "smoothstep" polynomial).
pub const SMOOTH_STEP_CONTINUITY: usize = MAX_RELATIVE_DEGREE;

/// A reference trajectory `y_d(t)` for the model's output, in the output's unit (m for a
/// position, m/s for a velocity).
#[derive(Clone, Debug, PartialEq)]
pub enum Reference {
    /// `initial` before `time_s`, `initial + amplitude` from `time_s` on; derivatives zero.
    Step {
        /// Height of the step.
        amplitude: f64,
        /// When it happens, in s.
        time_s: f64,
        /// The value before the step, in the output's unit.
        initial: f64,
    },
    /// A transition from `initial` to `initial + amplitude` over `[start, start + duration]`
    /// whose derivatives up to [`SMOOTH_STEP_CONTINUITY`] are continuous.
    SmoothStep {
        /// Height in the output's unit.
        amplitude: f64,
        /// Start of the transition in s.
        start_s: f64,
        /// Length of the transition in s (> 0).
        duration_s: f64,
        /// The value before the transition, in the output's unit.
        initial: f64,
    },
    /// `offset + amplitude·sin(2π·f·t + phase)`.
    Sine {
        /// Amplitude in the output's unit.
        amplitude: f64,
        /// Frequency in Hz.
        frequency_hz: f64,
        /// Phase in rad.
        phase_rad: f64,
        /// Offset in the output's unit.
        offset: f64,
    },
}

impl Reference {
    /// A step of `amplitude` at t = 0 from 0.
    pub fn step(amplitude: f64) -> Self {
        Reference::Step {
            amplitude,
            time_s: 0.0,
            initial: 0.0,
        }
    }

    /// The value the reference settles at (its last value for a sine: the offset).
    pub fn final_value(&self) -> f64 {
        match *self {
            Reference::Step {
                amplitude, initial, ..
            }
            | Reference::SmoothStep {
                amplitude, initial, ..
            } => initial + amplitude,
            Reference::Sine { offset, .. } => offset,
        }
    }

    /// Whether the reference settles at a constant (step-response metrics apply).
    pub fn is_step_like(&self) -> bool {
        !matches!(self, Reference::Sine { .. })
    }

    /// `y_d` and its derivatives at `t_s`.
    #[inline]
    pub fn sample(&self, t_s: f64) -> RefSample {
        let mut out = RefSample::default();
        match *self {
            Reference::Step {
                amplitude,
                time_s,
                initial,
            } => {
                out.d[0] = if t_s >= time_s {
                    initial + amplitude
                } else {
                    initial
                };
            }
            Reference::SmoothStep {
                amplitude,
                start_s,
                duration_s,
                initial,
            } => {
                let tau = (t_s - start_s) / duration_s;
                if tau <= 0.0 {
                    out.d[0] = initial;
                } else if tau >= 1.0 {
                    out.d[0] = initial + amplitude;
                } else {
                    let c = smoothstep_coefficients();
                    let mut scale = amplitude;
                    for (j, dj) in out.d.iter_mut().enumerate() {
                        *dj = scale * poly_derivative(&c, j, tau);
                        scale /= duration_s;
                    }
                    out.d[0] += initial;
                }
            }
            Reference::Sine {
                amplitude,
                frequency_hz,
                phase_rad,
                offset,
            } => {
                let w = core::f64::consts::TAU * frequency_hz;
                let arg = w * t_s + phase_rad;
                let mut amp = amplitude;
                for (j, dj) in out.d.iter_mut().enumerate() {
                    *dj = amp * crate::math::sin(arg + j as f64 * core::f64::consts::FRAC_PI_2);
                    amp *= w;
                }
                out.d[0] += offset;
            }
        }
        out
    }
}

/// Coefficients `c[m]` of `S_n(τ) = Σ_k C(n+k,k)·C(2n+1,n−k)·(−1)^k·τ^{n+1+k}` with
/// `n = SMOOTH_STEP_CONTINUITY`: 0 at τ = 0, 1 at τ = 1, derivatives 1..=n zero at both ends.
fn smoothstep_coefficients() -> [f64; 2 * SMOOTH_STEP_CONTINUITY + 2] {
    let n = SMOOTH_STEP_CONTINUITY;
    let binom = |a: usize, b: usize| -> f64 {
        (0..b).fold(1.0, |acc, i| acc * (a - i) as f64 / (i + 1) as f64)
    };
    let mut c = [0.0; 2 * SMOOTH_STEP_CONTINUITY + 2];
    for k in 0..=n {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        c[n + 1 + k] = sign * binom(n + k, k) * binom(2 * n + 1, n - k);
    }
    c
}

/// The j-th derivative of `Σ c[m]·τ^m` at τ, by Horner's rule.
fn poly_derivative(c: &[f64], j: usize, tau: f64) -> f64 {
    let mut acc = 0.0;
    for m in (j..c.len()).rev() {
        let falling: f64 = ((m - j + 1)..=m).map(|q| q as f64).product();
        acc = acc * tau + c[m] * falling;
    }
    acc
}
