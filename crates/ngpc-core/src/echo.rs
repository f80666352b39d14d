//! Numbers echoed back to a user, in messages and tables: [`Num`].
//!
//! `{}` of an `f64` never uses an exponent: `1e308` prints as 309 digits and `1e-300` as 302
//! characters, which turns a one-line refusal into a screenful; and `{:.4}` of `1e-7` prints
//! `0.0000`, which reads as zero. [`Num`] keeps the plain digits where they are short and show
//! the number, and switches to the exponent form beyond, so an echoed number is at most about
//! 25 characters whatever the user wrote, and a number that is not zero never reads as zero.

use core::fmt;

/// From this magnitude up, a number is written in exponent form (`1e9`; below it the plain
/// digits are at most 9 before the point).
pub const EXPONENT_FROM: f64 = 1e9;

/// Below this magnitude (and above 0), a number without a precision is written in exponent
/// form (`1e-7`; `1e-6` is still `0.000001`). With a precision `p` (`{:.3}`) the bound is
/// `10^-p` instead: a number whose first significant digit the fixed form would not show
/// (`0.0004` at 3 decimals, which reads `0.000`) is written `4.000e-4`.
pub const EXPONENT_BELOW: f64 = 1e-6;

/// An `f64` as a message or a table echoes it: `{}` between [`EXPONENT_BELOW`] and
/// [`EXPONENT_FROM`] in magnitude (and for 0, infinities and NaN), `{:e}` beyond; a precision
/// (`{:.3}`) applies to either form (and moves the lower bound to `10^-p`) and a width
/// (`{:>10}`) pads the result.
///
/// ```
/// use ngpc_core::echo::Num;
/// assert_eq!(Num(0.2).to_string(), "0.2");
/// assert_eq!(Num(1e308).to_string(), "1e308");
/// assert_eq!(Num(-1.5e-300).to_string(), "-1.5e-300");
/// assert_eq!(format!("{:>8.3}", Num(2.0)), "   2.000");
/// assert_eq!(format!("{:.3}", Num(1e308)), "1.000e308");
/// assert_eq!(format!("{:.4}", Num(1e-7)), "1.0000e-7");
/// assert_eq!(format!("{:.4}", Num(0.0)), "0.0000");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl Num {
    /// Whether `x` is written in exponent form (`precision`: the decimals asked for, if any).
    fn exponent(x: f64, precision: Option<usize>) -> bool {
        let a = x.abs();
        let below = match precision {
            // 10^-p, exactly as the fixed form's last decimal (0 for a precision beyond f64's).
            Some(p) => crate::math::powi(10.0, -(p.min(400) as i32)),
            None => EXPONENT_BELOW,
        };
        x.is_finite() && (a >= EXPONENT_FROM || (a != 0.0 && a < below))
    }
}

/// A stack buffer a number is written into before it is padded (no allocator needed).
struct Buf {
    bytes: [u8; 64],
    len: usize,
}

impl fmt::Write for Buf {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.len + s.len();
        if end > self.bytes.len() {
            return Err(fmt::Error);
        }
        self.bytes[self.len..end].copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use fmt::Write as _;
        let x = self.0;
        let mut buf = Buf {
            bytes: [0; 64],
            len: 0,
        };
        let exponent = Self::exponent(x, f.precision());
        let written = match (f.precision(), exponent) {
            (Some(p), true) => write!(buf, "{x:.p$e}"),
            (Some(p), false) => write!(buf, "{x:.p$}"),
            (None, true) => write!(buf, "{x:e}"),
            (None, false) => write!(buf, "{x}"),
        };
        if written.is_err() {
            // Longer than the buffer (a precision of dozens of digits): unpadded, as asked.
            return match f.precision() {
                Some(p) if exponent => write!(f, "{x:.p$e}"),
                Some(p) => write!(f, "{x:.p$}"),
                None => write!(f, "{x:e}"),
            };
        }
        // Only ASCII was written.
        let s = core::str::from_utf8(&buf.bytes[..buf.len]).map_err(|_| fmt::Error)?;
        // `pad` would apply the precision again, as a length: pad by hand to the width.
        let width = f.width().unwrap_or(0);
        if s.len() >= width {
            return f.write_str(s);
        }
        let fill = width - s.len();
        let (before, after) = match f.align() {
            Some(fmt::Alignment::Left) => (0, fill),
            Some(fmt::Alignment::Center) => (fill / 2, fill - fill / 2),
            // Numbers align right by default.
            _ => (fill, 0),
        };
        for _ in 0..before {
            f.write_char(f.fill())?;
        }
        f.write_str(s)?;
        for _ in 0..after {
            f.write_char(f.fill())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::format;
    use std::string::ToString;

    #[test]
    fn short_numbers_print_as_before_and_long_ones_in_exponent_form() {
        for (x, s) in [
            (0.0, "0"),
            (-0.0, "-0"),
            (1.0, "1"),
            (0.001, "0.001"),
            (1e-6, "0.000001"),
            (500000.0, "500000"),
            (999_999_999.0, "999999999"),
            (1e9, "1e9"),
            (1e15, "1e15"),
            (1e-7, "1e-7"),
            (-1e308, "-1e308"),
            (f64::MAX, "1.7976931348623157e308"),
            (f64::MIN_POSITIVE, "2.2250738585072014e-308"),
            (f64::INFINITY, "inf"),
            (f64::NAN, "NaN"),
        ] {
            assert_eq!(Num(x).to_string(), s, "{x:e}");
            assert!(Num(x).to_string().len() <= 25);
        }
    }

    #[test]
    fn width_and_precision_apply_to_both_forms() {
        assert_eq!(format!("{:>10.6}", Num(0.0125)), "  0.012500");
        assert_eq!(format!("{:>10.3}", Num(1e300)), " 1.000e300");
        assert_eq!(format!("{:<6}|", Num(2.5)), "2.5   |");
        assert_eq!(format!("{:>4}", Num(123456.0)), "123456");
    }

    #[test]
    fn a_number_that_is_not_zero_never_reads_as_zero() {
        // With a precision, a number whose first digit the decimals would not show.
        assert_eq!(format!("{:.3}", Num(1e-9)), "1.000e-9");
        assert_eq!(format!("{:.4}", Num(-4.2e-5)), "-4.2000e-5");
        assert_eq!(format!("{:.3}", Num(0.001)), "0.001");
        assert_eq!(format!("{:.3}", Num(0.00099)), "9.900e-4");
        assert_eq!(format!("{:.0}", Num(0.4)), "4e-1");
        assert_eq!(format!("{:.2}", Num(0.0)), "0.00");
        assert_eq!(format!("{:>10.4}", Num(1e-300)), "1.0000e-300");
        // Every precision and magnitude: the text parses back within its last digit, and
        // reads as zero only for zero.
        for p in 0..8usize {
            for k in -320..=308 {
                let x = 1.234 * 10f64.powi(k);
                if !x.is_finite() || x == 0.0 {
                    continue;
                }
                let s = format!("{:.p$}", Num(x));
                let back: f64 = s.parse().unwrap();
                assert!(back != 0.0, "{x:e} at {p}: {s}");
                assert!(s.len() <= 25 + p, "{x:e} at {p}: {s}");
                assert!((back - x).abs() <= x.abs() * 0.5, "{x:e} at {p}: {s}");
            }
        }
    }
}
