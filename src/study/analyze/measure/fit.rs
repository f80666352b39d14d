//! The fundamental of a sampled signal over a window: correlation with a sine and a cosine,
//! exact for a tone plus a constant whatever the window (the 3×3 normal equations of the fit
//! `a + b·cos θ_k + c·sin θ_k`), and the share of the signal's AC energy it leaves.

use nalgebra::{Matrix3, Vector3};

/// The phases `θ_k = ω·t_k` of a window's samples and their cosines and sines.
pub(super) struct Basis {
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// The Gram matrix of (1, cos θ, sin θ) over the window, factorised once for every signal.
    lu: nalgebra::LU<f64, nalgebra::U3, nalgebra::U3>,
}

/// The fundamental of one signal over the window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Fundamental {
    /// The phasor `X` (real, imaginary part) with `x_k ≈ mean + Re(X·e^{jθ_k})`.
    pub phasor: (f64, f64),
    /// The share of the signal's AC energy (after removing its mean) that the fundamental
    /// does not explain, in [0, 1] (0 for a signal without AC energy).
    pub distortion: f64,
}

impl Basis {
    /// The basis of a window of `ticks` ticks from tick `first`, the phase of tick `k` being
    /// `omega_rad_s · (k·period_s)` (the injection's own phase, bit for bit); `None` where the
    /// window cannot separate the cosine from the sine (fewer than three ticks, or a frequency
    /// the ticks alias onto 0 or π).
    pub(super) fn new(first: usize, ticks: usize, omega_rad_s: f64, period_s: f64) -> Option<Self> {
        let mut cos = Vec::with_capacity(ticks);
        let mut sin = Vec::with_capacity(ticks);
        for k in first..first + ticks {
            let (s, c) = (omega_rad_s * (k as f64 * period_s)).sin_cos();
            cos.push(c);
            sin.push(s);
        }
        let sum = |f: &dyn Fn(usize) -> f64| (0..ticks).map(f).sum::<f64>();
        let (sc, ss) = (sum(&|k| cos[k]), sum(&|k| sin[k]));
        let (scc, sss, scs) = (
            sum(&|k| cos[k] * cos[k]),
            sum(&|k| sin[k] * sin[k]),
            sum(&|k| cos[k] * sin[k]),
        );
        let n = ticks as f64;
        let gram = Matrix3::new(n, sc, ss, sc, scc, scs, ss, scs, sss);
        // Relative to a whole-period window's diagonal (N, N/2, N/2): a determinant this
        // small means the sine and the cosine are one column on these ticks.
        let whole = n * n * n / 4.0;
        if ticks < 3 || gram.determinant().abs() < 1e-9 * whole {
            return None;
        }
        Some(Self {
            cos,
            sin,
            lu: gram.lu(),
        })
    }

    /// The fundamental of `x` (one sample per tick of the window).
    pub(super) fn fundamental(&self, x: &[f64]) -> Fundamental {
        assert_eq!(x.len(), self.cos.len(), "one sample per tick of the window");
        let n = x.len() as f64;
        // Centred first: u carries a large constant (the force that holds the operating
        // point) beside a small sine, and the sums would lose the sine's digits to it.
        let mean = x.iter().sum::<f64>() / n;
        let y: Vec<f64> = x.iter().map(|v| v - mean).collect();
        let rhs = Vector3::new(
            y.iter().sum::<f64>(),
            y.iter().zip(&self.cos).map(|(v, c)| v * c).sum::<f64>(),
            y.iter().zip(&self.sin).map(|(v, s)| v * s).sum::<f64>(),
        );
        let coef = self.lu.solve(&rhs).unwrap_or_else(Vector3::zeros);
        let (a, b, c) = (coef[0], coef[1], coef[2]);
        let ac: f64 = y.iter().map(|v| v * v).sum();
        let residual: f64 = y
            .iter()
            .zip(self.cos.iter().zip(&self.sin))
            .map(|(v, (cs, sn))| {
                let r = v - a - b * cs - c * sn;
                r * r
            })
            .sum();
        let distortion = if ac > 0.0 {
            (residual / ac).clamp(0.0, 1.0)
        } else {
            0.0
        };
        // b·cos θ + c·sin θ = Re((b − j·c)·e^{jθ}).
        Fundamental {
            phasor: (b, -c),
            distortion,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tone_on_a_constant_is_found_exactly_in_a_window_of_no_whole_periods() {
        // 2.37 periods of 0.7 rad/s sampled at 0.05 s: far from whole, yet the fit is exact.
        let (omega, t, first) = (0.7, 0.05, 13);
        let ticks = (2.37 * std::f64::consts::TAU / omega / t) as usize;
        let basis = Basis::new(first, ticks, omega, t).unwrap();
        let (amp, phase) = (0.3, 0.4);
        let x: Vec<f64> = (first..first + ticks)
            .map(|k| 5.0 + amp * (omega * (k as f64 * t) + phase).cos())
            .collect();
        let f = basis.fundamental(&x);
        assert!((f.phasor.0 - amp * phase.cos()).abs() < 1e-12, "{f:?}");
        assert!((f.phasor.1 - amp * phase.sin()).abs() < 1e-12, "{f:?}");
        assert!(f.distortion < 1e-20, "{f:?}");
    }

    #[test]
    fn a_harmonic_is_counted_as_distortion_by_its_energy_share() {
        // Whole periods: the third harmonic is orthogonal, its share of the AC energy is
        // h²/(1 + h²).
        let (omega, t) = (1.0, std::f64::consts::TAU / 400.0);
        let basis = Basis::new(0, 2000, omega, t).unwrap();
        let h = 0.2;
        let x: Vec<f64> = (0..2000)
            .map(|k| {
                let th = omega * (k as f64 * t);
                th.sin() + h * (3.0 * th).sin()
            })
            .collect();
        let f = basis.fundamental(&x);
        assert!((f.phasor.0).abs() < 1e-12 && (f.phasor.1 + 1.0).abs() < 1e-12);
        assert!(
            (f.distortion - h * h / (1.0 + h * h)).abs() < 1e-12,
            "{f:?}"
        );
    }

    #[test]
    fn a_constant_signal_has_no_fundamental_and_no_distortion() {
        let basis = Basis::new(0, 100, 2.0, 0.01).unwrap();
        let f = basis.fundamental(&[1.5; 100]);
        assert_eq!(f.distortion, 0.0);
        assert!(f.phasor.0.abs() < 1e-15 && f.phasor.1.abs() < 1e-15);
    }

    #[test]
    fn the_nyquist_frequency_cannot_be_separated() {
        // At ω·T = π every sine sample is 0.
        assert!(Basis::new(0, 64, std::f64::consts::PI / 0.01, 0.01).is_none());
    }
}
