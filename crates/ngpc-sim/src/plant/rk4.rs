//! The one classical Runge–Kutta step both plants integrate with (the model plant's motion,
//! its stuck actuator and controller states, the engine's actuator states).

use std::ops::Range;

/// One RK4 step of length `h` from `(t, s)` over the entries `active` of a fixed-size state:
/// `rate(t, state)` is the derivative, of which only the `active` entries are read; the entries
/// outside `active` are carried over unchanged.
///
/// The operation order is fixed, since the baselines and the bit-for-bit tests compare runs to
/// the last bit: stages at `t`, `t + 0.5·h`, `t + 0.5·h`, `t + h` (called in that order: a
/// drive may be stateful), each stage state `s[i] + c·k[i]`, and the result
/// `s[i] + h / 6 · (k1[i] + 2·k2[i] + 2·k3[i] + k4[i])`.
#[inline]
pub(crate) fn step<const N: usize>(
    s: &[f64; N],
    active: Range<usize>,
    t: f64,
    h: f64,
    mut rate: impl FnMut(f64, &[f64; N]) -> [f64; N],
) -> [f64; N] {
    let add = |a: &[f64; N], k: &[f64; N], c: f64| {
        let mut o = *a;
        for i in active.clone() {
            o[i] = a[i] + c * k[i];
        }
        o
    };
    let k1 = rate(t, s);
    let k2 = rate(t + 0.5 * h, &add(s, &k1, 0.5 * h));
    let k3 = rate(t + 0.5 * h, &add(s, &k2, 0.5 * h));
    let k4 = rate(t + h, &add(s, &k3, h));
    let mut o = *s;
    for i in active {
        o[i] = s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    o
}

#[cfg(test)]
mod tests {
    /// Exact for a cubic in t (RK4 is fourth order): ẋ = 3t² from x(0) = 0 gives x(h) = h³.
    #[test]
    fn integrates_a_polynomial_exactly() {
        let x = super::step(&[0.0, 7.0], 0..1, 0.0, 0.5, |t, _| [3.0 * t * t, 99.0]);
        assert!((x[0] - 0.125).abs() < 1e-15, "{}", x[0]);
        assert_eq!(x[1], 7.0, "outside the active range: unchanged");
    }

    /// ẋ = x over one step is the exponential's Taylor series to fourth order.
    #[test]
    fn matches_the_taylor_series_of_the_exponential() {
        let h = 0.1f64;
        let x = super::step(&[1.0], 0..1, 0.0, h, |_, s| *s);
        let taylor = 1.0 + h + h * h / 2.0 + h.powi(3) / 6.0 + h.powi(4) / 24.0;
        assert!((x[0] - taylor).abs() < 1e-15, "{} vs {taylor}", x[0]);
    }
}
