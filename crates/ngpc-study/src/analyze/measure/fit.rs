//! The fundamental of a sampled signal over a window: correlation with a sine and a cosine,
//! exact for a tone plus a constant whatever the window (the 3×3 normal equations of the fit
//! `a + b·cos θ_k + c·sin θ_k`), and the share of the signal's AC energy it leaves.
//!
//! The sums are accumulated tick by tick as the run goes ([`Accumulator`]): memory does not
//! grow with the window (a window of 4 periods at 1e-4 rad/s holds 2.5e8 ticks). Each half of
//! the window keeps its own sums, so that the fit over each half can be compared with the fit
//! over the whole: a steady response gives the same phasor in both, a start-up transient not.

use nalgebra::{Matrix3, Vector3};

/// The fundamental of one signal over the window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Fundamental {
    /// The phasor `X` (real, imaginary part) with `x_k ≈ mean + Re(X·e^{jθ_k})`.
    pub phasor: (f64, f64),
    /// The share of the signal's AC energy (after removing its mean) that the fundamental
    /// does not explain, in [0, 1] (0 for a signal without AC energy).
    pub distortion: f64,
    /// The RMS of what the fit leaves (the signal less its constant and its tone), in the
    /// signal's unit.
    pub residual_rms: f64,
}

/// One signal's sums over some ticks: Σy, Σy·cos θ, Σy·sin θ, Σy², with `y` the sample less
/// the first sample of the window (so that a large constant, the force that holds the
/// operating point beside a small sine, does not take the sums' digits).
#[derive(Clone, Copy, Debug, Default)]
struct SignalSums {
    y: f64,
    yc: f64,
    ys: f64,
    yy: f64,
}

/// The sums of some ticks: the basis's Gram entries and each signal's.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    n: f64,
    c: f64,
    s: f64,
    cc: f64,
    ss: f64,
    cs: f64,
    signal: [SignalSums; 2],
}

impl Sums {
    fn gram(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.n, self.c, self.s, self.c, self.cc, self.cs, self.s, self.cs, self.ss,
        )
    }

    /// Whether the cosine and the sine are two columns on these ticks: the Gram determinant
    /// relative to a whole-period window's (diagonal N, N/2, N/2).
    fn separable(&self) -> bool {
        let whole = self.n * self.n * self.n / 4.0;
        self.n >= 3.0 && self.gram().determinant().abs() >= 1e-9 * whole
    }

    fn add(&self, o: &Sums) -> Sums {
        let mut signal = self.signal;
        for (a, b) in signal.iter_mut().zip(&o.signal) {
            a.y += b.y;
            a.yc += b.yc;
            a.ys += b.ys;
            a.yy += b.yy;
        }
        Sums {
            n: self.n + o.n,
            c: self.c + o.c,
            s: self.s + o.s,
            cc: self.cc + o.cc,
            ss: self.ss + o.ss,
            cs: self.cs + o.cs,
            signal,
        }
    }

    /// Both signals' fundamentals over these ticks (`None`: not separable).
    fn fit(&self) -> Option<[Fundamental; 2]> {
        if !self.separable() {
            return None;
        }
        let lu = self.gram().lu();
        let one = |g: &SignalSums| {
            let rhs = Vector3::new(g.y, g.yc, g.ys);
            let coef = lu.solve(&rhs).unwrap_or_else(Vector3::zeros);
            let (b, c) = (coef[1], coef[2]);
            // ‖y − Xβ‖² = Σy² − βᵀ·Xᵀy at the least-squares β; the AC energy Σ(y − ȳ)².
            let residual = g.yy - coef.dot(&rhs);
            let ac = g.yy - g.y * g.y / self.n;
            let distortion = if ac > 0.0 {
                (residual / ac).clamp(0.0, 1.0)
            } else {
                0.0
            };
            // b·cos θ + c·sin θ = Re((b − j·c)·e^{jθ}).
            Fundamental {
                phasor: (b, -c),
                distortion,
                residual_rms: (residual.max(0.0) / self.n).sqrt(),
            }
        };
        Some([one(&self.signal[0]), one(&self.signal[1])])
    }
}

/// The sums of a window of `ticks` ticks from tick `first`, the phase of tick `k` being
/// `omega_rad_s · (k·period_s)` (the injection's own phase, bit for bit), for two signals,
/// pushed one tick at a time.
pub(super) struct Accumulator {
    first: usize,
    ticks: usize,
    omega_rad_s: f64,
    period_s: f64,
    offset: [f64; 2],
    seen: usize,
    halves: [Sums; 2],
}

impl Accumulator {
    pub(super) fn new(first: usize, ticks: usize, omega_rad_s: f64, period_s: f64) -> Self {
        Self {
            first,
            ticks,
            omega_rad_s,
            period_s,
            offset: [0.0; 2],
            seen: 0,
            halves: [Sums::default(); 2],
        }
    }

    /// The samples of tick `k` (within the window) of the two signals.
    pub(super) fn push(&mut self, k: usize, x: [f64; 2]) {
        if self.seen == 0 {
            self.offset = x;
        }
        self.seen += 1;
        let (s, c) = (self.omega_rad_s * (k as f64 * self.period_s)).sin_cos();
        let h = &mut self.halves[usize::from(k - self.first >= self.ticks / 2)];
        h.n += 1.0;
        h.c += c;
        h.s += s;
        h.cc += c * c;
        h.ss += s * s;
        h.cs += c * s;
        for (g, (v, o)) in h.signal.iter_mut().zip(x.iter().zip(&self.offset)) {
            let y = v - o;
            g.y += y;
            g.yc += y * c;
            g.ys += y * s;
            g.yy += y * y;
        }
    }

    /// Ticks pushed.
    pub(super) fn seen(&self) -> usize {
        self.seen
    }

    /// The fundamentals over the whole window (`None`: the ticks cannot tell the sine from
    /// the cosine).
    pub(super) fn fit(&self) -> Option<[Fundamental; 2]> {
        self.halves[0].add(&self.halves[1]).fit()
    }

    /// The fundamentals over each half of the window.
    pub(super) fn fit_halves(&self) -> Option<[[Fundamental; 2]; 2]> {
        Some([self.halves[0].fit()?, self.halves[1].fit()?])
    }
}

/// Whether a window of `ticks` ticks from `first` tells the sine at ω from its cosine
/// (it does not where the ticks alias ω onto 0 or π/T).
pub(super) fn separable(first: usize, ticks: usize, omega_rad_s: f64, period_s: f64) -> bool {
    let mut a = Accumulator::new(first, ticks, omega_rad_s, period_s);
    for k in first..first + ticks {
        a.push(k, [0.0, 0.0]);
    }
    a.halves[0].add(&a.halves[1]).separable()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fundamental of the samples `x(k)` of a window, pushed tick by tick.
    fn fundamental(
        first: usize,
        ticks: usize,
        omega: f64,
        t: f64,
        x: impl Fn(usize) -> f64,
    ) -> Fundamental {
        let mut a = Accumulator::new(first, ticks, omega, t);
        for k in first..first + ticks {
            a.push(k, [x(k), 0.0]);
        }
        a.fit().unwrap()[0]
    }

    #[test]
    fn a_tone_on_a_constant_is_found_exactly_in_a_window_of_no_whole_periods() {
        // 2.37 periods of 0.7 rad/s sampled at 0.05 s: far from whole, yet the fit is exact.
        let (omega, t, first) = (0.7, 0.05, 13);
        let ticks = (2.37 * std::f64::consts::TAU / omega / t) as usize;
        let f = fundamental(first, ticks, omega, t, |k| {
            5.0 + 0.3 * (omega * (k as f64 * t) + 0.4).cos()
        });
        let (amp, phase) = (0.3_f64, 0.4_f64);
        assert!((f.phasor.0 - amp * phase.cos()).abs() < 1e-12, "{f:?}");
        assert!((f.phasor.1 - amp * phase.sin()).abs() < 1e-12, "{f:?}");
        // Online sums leave rounding of the AC energy's size, not of the constant's.
        assert!(f.distortion < 1e-12, "{f:?}");
    }

    #[test]
    fn a_harmonic_is_counted_as_distortion_by_its_energy_share() {
        // Whole periods: the third harmonic is orthogonal, its share of the AC energy is
        // h²/(1 + h²).
        let (omega, t) = (1.0, std::f64::consts::TAU / 400.0);
        let h = 0.2;
        let f = fundamental(0, 2000, omega, t, |k| {
            let th = omega * (k as f64 * t);
            th.sin() + h * (3.0 * th).sin()
        });
        assert!((f.phasor.0).abs() < 1e-12 && (f.phasor.1 + 1.0).abs() < 1e-12);
        assert!(
            (f.distortion - h * h / (1.0 + h * h)).abs() < 1e-12,
            "{f:?}"
        );
    }

    #[test]
    fn a_constant_signal_has_no_fundamental_and_no_distortion() {
        let f = fundamental(0, 100, 2.0, 0.01, |_| 1.5);
        assert_eq!(f.distortion, 0.0);
        assert!(f.phasor.0.abs() < 1e-15 && f.phasor.1.abs() < 1e-15);
    }

    #[test]
    fn the_nyquist_frequency_cannot_be_separated() {
        // At ω·T = π every sine sample is 0.
        assert!(!separable(0, 64, std::f64::consts::PI / 0.01, 0.01));
        assert!(separable(0, 64, 0.9 * std::f64::consts::PI / 0.01, 0.01));
    }

    #[test]
    fn the_halves_agree_on_a_steady_tone_and_not_under_a_transient() {
        let (omega, t, first, ticks) = (3.0, 0.01, 500, 4000);
        let run = |transient: f64| {
            let mut a = Accumulator::new(first, ticks, omega, t);
            for k in first..first + ticks {
                let tk = k as f64 * t;
                let x = 2.0 + (omega * tk).sin() + transient * (-(tk - 5.0) / 10.0).exp();
                a.push(k, [x, x]);
            }
            a.fit_halves().unwrap()
        };
        let gap = |h: [[Fundamental; 2]; 2]| {
            let (p, q) = (h[0][0].phasor, h[1][0].phasor);
            (p.0 - q.0).hypot(p.1 - q.1)
        };
        assert!(gap(run(0.0)) < 1e-12);
        assert!(gap(run(20.0)) > 0.05, "{}", gap(run(20.0)));
    }
}
