//! Numbers as the program shows them, in one place: rounding to significant digits (a value a
//! message suggests or echoes), the ticks of a linear and of a log10 axis, and the text of a tick,
//! a heat map's axis value and cell. Every picture and table takes its numbers from here; nothing
//! here depends on the rest of the crate.
//!
//! The texts differ where their readers do: a tick or a margin drops trailing zeros (`0.5`), a
//! heat map's cells keep them so neighbouring cells read alike (`0.500`), an axis value of a
//! sweep is the shortest text that reads back as the value (`0.30000000000000004`).

use ngpc_core::echo::Sig;

/// The decimal exponent of `x`'s leading digit: ⌊log10 |x|⌋ (`x` finite and not 0).
fn exponent(x: f64) -> i32 {
    x.abs().log10().floor() as i32
}

/// The power of ten that moves `digits` significant digits of `v` before the point.
fn sig_scale(v: f64, digits: i32) -> f64 {
    10f64.powi(digits - 1 - exponent(v))
}

/// The decimals that show `x` to `sig` significant digits in plain form (0 for a value with
/// that many digits before the point).
fn sig_decimals(x: f64, sig: usize) -> usize {
    (sig as i32 - 1 - exponent(x)).max(0) as usize
}

/// `v` rounded to `digits` significant digits, for echoing a difference: 0.2, not
/// 0.19999999999999996 (`v` itself where it is 0 or not finite, or the rounding overflows).
pub fn round_sig(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = sig_scale(v, digits);
    let r = (v * scale).round() / scale;
    if r.is_finite() { r } else { v }
}

/// `v` rounded down to `digits` significant digits, for a value a message suggests (a step to
/// use, a T to write): never above `v`, so a bound it keeps still holds (`v` itself where the
/// rounding would reach 0 or `v` is 0, negative or not finite).
pub fn floor_sig(v: f64, digits: i32) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return v;
    }
    let scale = sig_scale(v, digits);
    let r = (v * scale).floor() / scale;
    if r > v || r <= 0.0 { v } else { r }
}

/// A number to `sig` significant digits, trailing zeros dropped, as a message writes it: the
/// house's one formatter ([`Sig`]), its plain form trimmed (`0.5`); 1e5 and beyond, and below
/// 1e−3, in exponent form with its digits (`1.0e6`).
pub fn sig_text(x: f64, sig: usize) -> String {
    let full = Sig::digits(x, sig).to_string();
    if full.contains('e') {
        full
    } else {
        Sig::digits(x, sig).trim().to_string()
    }
}

/// A number to `sig` significant digits with its trailing zeros (`1.50`), so that a grid of
/// them reads alike: in exponent form if `exponent` or outside [0.01, 1e4) (`1.50e-3`); 0 is
/// `0`.
pub fn sig_text_fixed(x: f64, sig: usize, exponent: bool) -> String {
    if x == 0.0 {
        "0".into()
    } else if !exponent && (1e-2..1e4).contains(&x.abs()) {
        let d = sig_decimals(x, sig);
        format!("{x:.d$}")
    } else {
        format!("{:.*e}", sig.saturating_sub(1), x)
    }
}

/// A value's shortest text that reads back as the value (plain, or in exponent form where that
/// is shorter: `3.3333333333333334e-8`), for an axis whose values are the user's own.
pub fn shortest_text(v: f64) -> String {
    let (plain, exp) = (format!("{v}"), format!("{v:e}"));
    if exp.len() < plain.len() { exp } else { plain }
}

/// A tick's label on a linear axis spanning `span`: as many decimals as the ticks' spacing
/// (about a tenth of the span) needs, more where the value needs them (a 0.25 step), in
/// exponent form for a span below 1e-3 or values beyond 1e5; a value that rounds to zero is
/// `0` (never `-0.0`).
pub fn tick_label(v: f64, span: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let span = if span.is_finite() && span > 0.0 {
        span
    } else {
        v.abs().max(1.0)
    };
    if v.abs() <= span * 1e-9 {
        return "0".into();
    }
    if span < 1e-3 || v.abs() >= 1e5 {
        return format!("{v:.2e}");
    }
    let base = (-(span / 10.0).log10()).ceil().max(0.0) as usize;
    (base..base + 4)
        .map(|d| format!("{v:.d$}"))
        .find(|t| t.parse::<f64>().is_ok_and(|p| (p - v).abs() <= span * 1e-6))
        .unwrap_or_else(|| format!("{v:.*}", base + 3))
}

/// Ticks of a linear axis over `range`: the multiples of the first of `steps` (ascending) that
/// gives at most 8; where none does, of the last step's multiple that does.
pub fn linear_ticks(range: (f64, f64), steps: &[f64]) -> Vec<f64> {
    let span = range.1 - range.0;
    let step = steps
        .iter()
        .copied()
        .find(|s| span / s <= 8.0)
        .unwrap_or_else(|| {
            let last = steps.last().copied().unwrap_or(1.0);
            last * (span / last / 8.0).ceil()
        });
    let first = (range.0 / step).ceil() as i64;
    let last = (range.1 / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// The ticks of a log10 axis over `lw` (in decades), each its log10: (labelled, light): each
/// decade, with 2× and 5× labelled too when the range holds fewer than two decades, and 2..9×
/// as light lines.
pub fn decade_ticks(lw: (f64, f64)) -> (Vec<f64>, Vec<f64>) {
    let (d0, d1) = (lw.0.floor() as i32, lw.1.ceil() as i32);
    let within = |v: &f64| *v >= lw.0 && *v <= lw.1;
    let decades: Vec<f64> = (d0..=d1).map(f64::from).filter(within).collect();
    let at = |m: f64| -> Vec<f64> {
        (d0..=d1)
            .map(|d| f64::from(d) + m.log10())
            .filter(within)
            .collect()
    };
    let mut bold = decades;
    if bold.len() < 2 {
        bold.extend(at(2.0));
        bold.extend(at(5.0));
        bold.sort_by(f64::total_cmp);
    }
    let light: Vec<f64> = (2..=9).flat_map(|m| at(f64::from(m))).collect();
    (bold, light)
}

/// Labelled ticks of a log10 axis from `lo` to `hi` (in decades), at values a reader can read:
/// every integer exponent (`1e-3`), thinned to at most 6; where fewer than two fit, the 1-2-5
/// steps; where fewer than two of those fit either, the ends, each the value to 2 digits. Each
/// is (its log10, its label).
pub fn log_ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
    if !(lo.is_finite() && hi.is_finite()) || hi < lo {
        return Vec::new();
    }
    let decades: Vec<i32> = ((lo.ceil() as i32)..=(hi.floor() as i32)).collect();
    if decades.len() >= 2 {
        let every = decades.len().div_ceil(6);
        return decades
            .iter()
            .step_by(every)
            .map(|&e| (e as f64, power_label(1.0, e)))
            .collect();
    }
    let steps: Vec<(f64, String)> = ((lo.floor() as i32)..=(hi.ceil() as i32))
        .flat_map(|e| [1.0, 2.0, 5.0].map(|d: f64| (e, d)))
        .map(|(e, d)| ((d.log10() + e as f64), power_label(d, e)))
        .filter(|(v, _)| *v >= lo - 1e-12 && *v <= hi + 1e-12)
        .collect();
    if steps.len() >= 2 {
        return steps;
    }
    [lo, hi]
        .iter()
        .map(|&v| (v, Sig::digits(10f64.powf(v), 2).to_string()))
        .collect()
}

/// `d`·10^`e` as the tables write it (`0.1`, `10`, `0.002`, `1e-5`), not `1e1`.
fn power_label(d: f64, e: i32) -> String {
    let v: f64 = format!("{d}e{e}").parse().unwrap_or(f64::NAN);
    Sig::digits(v, 1).trim().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_to_significant_digits_by_hand() {
        assert_eq!(round_sig(72.713, 3), 72.7);
        assert_eq!(round_sig(0.19999999999999996, 3), 0.2);
        assert_eq!(round_sig(-0.004567, 2), -0.0046);
        assert_eq!(round_sig(0.0, 3), 0.0);
        assert!(round_sig(f64::NAN, 3).is_nan());
        // Rounding down: never above the value, never to 0.
        assert_eq!(floor_sig(72.789, 3), 72.7);
        assert_eq!(floor_sig(0.0999, 1), 0.09);
        assert_eq!(floor_sig(1234.5, 2), 1200.0);
        assert_eq!(floor_sig(f64::INFINITY, 2), f64::INFINITY);
        assert_eq!(floor_sig(-1.5, 2), -1.5);
        assert_eq!(floor_sig(0.0, 2), 0.0);
        for v in [0.123_456, 7.77, 1e-9 * 4.2, 9.999_999] {
            assert!(floor_sig(v, 2) <= v && floor_sig(v, 2) > 0.0, "{v}");
        }
    }

    #[test]
    fn texts_to_significant_digits_by_hand() {
        assert_eq!(sig_text(12.345, 3), "12.3");
        assert_eq!(sig_text(72.713, 3), "72.7");
        assert_eq!(sig_text(0.5, 3), "0.5");
        assert_eq!(sig_text(100.0, 2), "100");
        assert_eq!(sig_text(1e6, 2), "1.0e6");
        assert_eq!(sig_text(0.000_123_4, 2), "1.2e-4");
        assert_eq!(sig_text(0.0, 3), "0");
        // Trailing zeros kept, plain from 0.01 to 1e4.
        assert_eq!(sig_text_fixed(1.5, 3, false), "1.50");
        assert_eq!(sig_text_fixed(72.713, 3, false), "72.7");
        assert_eq!(sig_text_fixed(1234.0, 3, false), "1234");
        assert_eq!(sig_text_fixed(0.001_234, 3, false), "1.23e-3");
        assert_eq!(sig_text_fixed(12_345.0, 3, false), "1.23e4");
        assert_eq!(sig_text_fixed(1234.0, 2, true), "1.2e3");
        assert_eq!(sig_text_fixed(0.0, 2, true), "0");
    }

    #[test]
    fn an_axis_value_is_its_shortest_text_that_reads_back() {
        for (v, want) in [
            (0.3, "0.3"),
            (0.1 + 0.2, "0.30000000000000004"),
            (1e-7 / 3.0, "3.3333333333333334e-8"),
            (2.0, "2"),
            (1e21, "1e21"),
            (-0.25, "-0.25"),
        ] {
            assert_eq!(shortest_text(v), want);
            assert_eq!(shortest_text(v).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn tick_labels_carry_the_decimals_their_spacing_needs() {
        // A span of 10: ticks 2 apart, no decimals; 0.25 needs its two.
        assert_eq!(tick_label(4.0, 10.0), "4");
        assert_eq!(tick_label(0.25, 1.0), "0.25");
        // A span of 0.05: spacing 0.005, three decimals.
        assert_eq!(tick_label(0.01, 0.05), "0.010");
        // Zero, however it is reached, is `0`.
        assert_eq!(tick_label(-1e-12, 1.0), "0");
        assert_eq!(tick_label(2e5, 1e6), "2.00e5");
        assert_eq!(tick_label(3e-4, 5e-4), "3.00e-4");
        assert_eq!(tick_label(f64::NAN, 1.0), "");
    }

    #[test]
    fn linear_ticks_are_round_values() {
        // 8.74 wide: steps of 1 give 9, of 2 give 4: 2, 4, 6, 8.
        assert_eq!(
            linear_ticks((0.13, 8.87), &[1.0, 2.0, 5.0, 10.0]),
            [2.0, 4.0, 6.0, 8.0]
        );
        // The first step that gives at most 8 ticks: 120° / 15° = 8; 300° needs 45°.
        assert_eq!(
            linear_ticks((-200.0, -80.0), &[15.0, 30.0, 45.0, 90.0]),
            [
                -195.0, -180.0, -165.0, -150.0, -135.0, -120.0, -105.0, -90.0
            ]
        );
        assert_eq!(
            linear_ticks((-300.0, 0.0), &[15.0, 30.0, 45.0, 90.0]),
            [-270.0, -225.0, -180.0, -135.0, -90.0, -45.0, 0.0]
        );
        // Wider than 8 of the last step: a multiple of it, 200 dB / (8 · 10 dB) → 30 dB.
        assert_eq!(
            linear_ticks((-100.0, 100.0), &[5.0, 10.0]),
            [-90.0, -60.0, -30.0, 0.0, 30.0, 60.0, 90.0]
        );
    }

    #[test]
    fn decade_ticks_label_decades_or_1_2_5() {
        let (bold, light) = decade_ticks((-1.2, 2.3));
        assert_eq!(bold, [-1.0, 0.0, 1.0, 2.0]);
        assert!(light.iter().all(|v| *v > -1.2 && *v < 2.3));
        // 2..9× in the three whole decades, and 7×, 8×, 9× of 10^-2 (log10 7 = 0.845 > 0.8).
        assert_eq!(light.len(), 3 * 8 + 3, "{light:?}");
        // Under two decades: 2× and 5× are labelled too (log10 2 = 0.301, log10 5 = 0.699).
        let (bold, _) = decade_ticks((0.1, 0.9));
        assert_eq!(bold, [2f64.log10(), 5f64.log10()]);
    }

    #[test]
    fn log_ticks_are_whole_decades_or_1_2_5_steps() {
        let labels = |lo: f64, hi: f64| -> Vec<String> {
            log_ticks(lo, hi).into_iter().map(|(_, l)| l).collect()
        };
        assert_eq!(labels(-1.4, 2.6), ["0.1", "1", "10", "100"]);
        assert_eq!(labels(-3.2, -2.1), ["0.001", "0.002", "0.005"]);
        assert_eq!(labels(-7.2, -6.1), ["1e-7", "2e-7", "5e-7"]);
        assert_eq!(labels(-12.0, 12.0).len(), 5);
        // Less than a factor 2: the ends, to 2 digits.
        assert_eq!(labels(0.1, 0.2), ["1.3", "1.6"]);
        assert!(labels(1.0, 0.0).is_empty());
        for (v, l) in log_ticks(-3.2, -2.1)
            .into_iter()
            .chain(log_ticks(-7.2, -6.1))
        {
            let want = l.parse::<f64>().unwrap().log10();
            assert!((v - want).abs() < 1e-12, "{v} {l}");
        }
    }
}
