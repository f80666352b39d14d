//! Numbers echoed back to a user, in messages and tables: [`Num`].
//!
//! `{}` of an `f64` never uses an exponent: `1e308` prints as 309 digits and `1e-300` as 302
//! characters, which turns a one-line refusal into a screenful. [`Num`] keeps the plain digits
//! where they are short and switches to the exponent form beyond, so an echoed number is at most
//! about 25 characters whatever the user wrote.

use core::fmt;

/// From this magnitude up, a number is written in exponent form (`1e9`; below it the plain
/// digits are at most 9 before the point).
pub const EXPONENT_FROM: f64 = 1e9;

/// Below this magnitude (and above 0), a number without a precision is written in exponent
/// form (`1e-7`; `1e-6` is still `0.000001`). With a precision (`{:.3}`) small numbers keep
/// the plain form: they round to `0.000`, which is short already.
pub const EXPONENT_BELOW: f64 = 1e-6;

/// An `f64` as a message echoes it: `{}` between [`EXPONENT_BELOW`] and [`EXPONENT_FROM`] in
/// magnitude (and for 0, infinities and NaN), `{:e}` beyond; a precision (`{:.3}`) applies to
/// either form and a width (`{:>10}`) pads the result.
///
/// ```
/// use ngpc_core::echo::Num;
/// assert_eq!(Num(0.2).to_string(), "0.2");
/// assert_eq!(Num(1e308).to_string(), "1e308");
/// assert_eq!(Num(-1.5e-300).to_string(), "-1.5e-300");
/// assert_eq!(format!("{:>8.3}", Num(2.0)), "   2.000");
/// assert_eq!(format!("{:.3}", Num(1e308)), "1.000e308");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl Num {
    /// Whether `x` is written in exponent form (`precise`: a precision was asked for).
    fn exponent(x: f64, precise: bool) -> bool {
        let a = x.abs();
        x.is_finite() && (a >= EXPONENT_FROM || (!precise && a != 0.0 && a < EXPONENT_BELOW))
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
        let exponent = Self::exponent(x, f.precision().is_some());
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
        assert_eq!(format!("{:.3}", Num(1e-9)), "0.000");
        assert_eq!(format!("{:>4}", Num(123456.0)), "123456");
    }
}
