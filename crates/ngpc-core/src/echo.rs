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
        pad(f, s)
    }
}

/// `s` padded to the formatter's width and alignment (numbers align right by default). Not
/// `Formatter::pad`, which would apply the precision again, as a length.
fn pad(f: &mut fmt::Formatter<'_>, s: &str) -> fmt::Result {
    use fmt::Write as _;
    let width = f.width().unwrap_or(0);
    if s.len() >= width {
        return f.write_str(s);
    }
    let fill = width - s.len();
    let (before, after) = match f.align() {
        Some(fmt::Alignment::Left) => (0, fill),
        Some(fmt::Alignment::Center) => (fill / 2, fill - fill / 2),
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

/// The significant digits of every table and message the program prints (a metric, a gain, a
/// margin, a pole): [`Sig`]'s default.
pub const DIGITS: usize = 4;

/// From this decimal exponent of the leading digit up, [`Sig`] writes the exponent form (`1.235e5`:
/// the plain `123457` would claim six digits).
pub const SIG_EXPONENT_FROM: i32 = 5;

/// Below this decimal exponent of the leading digit, [`Sig`] writes the exponent form
/// (`2.074e-5`, not `0.00002074`, whose zeros are hard to count).
pub const SIG_EXPONENT_BELOW: i32 = -3;

/// An `f64` to a stated number of significant digits, as every table and message shows a
/// number: plain where the leading digit's decimal exponent is in
/// [[`SIG_EXPONENT_BELOW`], [`SIG_EXPONENT_FROM`]) (`0.01243`, `93.33`, `4.133`), the exponent
/// form beyond (`2.074e-5`, `1.235e5`); 0 (and −0) is `0`, never `-0`; a width (`{:>10}`) pads
/// it. [`Sig::trim`] drops trailing zeros (`0.5`, `1e6`) for a message; a table keeps them, so
/// a column reads alike. Files do not use it: they keep the shortest text that reads back.
///
/// ```
/// use ngpc_core::echo::Sig;
/// assert_eq!(Sig::new(9.979263e-3).to_string(), "0.009979");
/// assert_eq!(Sig::new(93.33333333333333).to_string(), "93.33");
/// assert_eq!(Sig::new(2.074e-5).to_string(), "2.074e-5");
/// assert_eq!(Sig::new(-0.0).to_string(), "0");
/// assert_eq!(Sig::new(1.0).to_string(), "1.000");
/// assert_eq!(Sig::new(1.0).trim().to_string(), "1");
/// assert_eq!(format!("{:>8}", Sig::digits(3141.592653589793, 6)), " 3141.59");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sig {
    x: f64,
    digits: usize,
    trim: bool,
}

impl Sig {
    /// `x` to [`DIGITS`] significant digits.
    pub fn new(x: f64) -> Self {
        Self::digits(x, DIGITS)
    }

    /// `x` to `digits` significant digits (at least 1).
    pub fn digits(x: f64, digits: usize) -> Self {
        Self {
            x,
            digits: digits.clamp(1, 17),
            trim: false,
        }
    }

    /// `a` and `b` to the fewest significant digits, at least [`DIGITS`], that tell them apart
    /// (all 17 when they are equal or one is not finite): a baseline and its move, `0.01000` and
    /// `0.01000001`, not both `0.01000`.
    pub fn apart(a: f64, b: f64) -> (Self, Self) {
        let differ = |d: usize| {
            let (x, y) = (Self::digits(a, d), Self::digits(b, d));
            let mut bx = Buf {
                bytes: [0; 64],
                len: 0,
            };
            let mut by = Buf {
                bytes: [0; 64],
                len: 0,
            };
            use fmt::Write as _;
            let _ = write!(bx, "{x}");
            let _ = write!(by, "{y}");
            bx.bytes[..bx.len] != by.bytes[..by.len]
        };
        let d = (DIGITS..=17).find(|d| differ(*d)).unwrap_or(17);
        (Self::digits(a, d), Self::digits(b, d))
    }

    /// Without trailing zeros (`0.5`, not `0.5000`; `1e6`, not `1.000e6`).
    pub fn trim(self) -> Self {
        Self { trim: true, ..self }
    }
}

impl fmt::Display for Sig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use fmt::Write as _;
        let x = self.x;
        if x == 0.0 {
            return pad(f, "0");
        }
        if !x.is_finite() {
            return pad(
                f,
                if x.is_nan() {
                    "NaN"
                } else if x > 0.0 {
                    "inf"
                } else {
                    "-inf"
                },
            );
        }
        let mut buf = Buf {
            bytes: [0; 64],
            len: 0,
        };
        let p = self.digits - 1;
        // The exponent of the rounded value (9.9996 to 4 digits is 1.000e1).
        write!(buf, "{x:.p$e}")?;
        let text = core::str::from_utf8(&buf.bytes[..buf.len]).map_err(|_| fmt::Error)?;
        let e_at = text.find('e').ok_or(fmt::Error)?;
        let e: i32 = text[e_at + 1..].parse().map_err(|_| fmt::Error)?;
        let mut out = Buf {
            bytes: [0; 64],
            len: 0,
        };
        if (SIG_EXPONENT_BELOW..SIG_EXPONENT_FROM).contains(&e) {
            let d = (self.digits as i32 - 1 - e).max(0) as usize;
            write!(out, "{x:.d$}")?;
        } else {
            out.write_str(text)?;
        }
        let s = core::str::from_utf8(&out.bytes[..out.len]).map_err(|_| fmt::Error)?;
        if !self.trim {
            return pad(f, s);
        }
        let (mantissa, exp) = match s.find('e') {
            Some(i) => (&s[..i], &s[i..]),
            None => (s, ""),
        };
        let mantissa = if mantissa.contains('.') {
            mantissa.trim_end_matches('0').trim_end_matches('.')
        } else {
            mantissa
        };
        let mut t = Buf {
            bytes: [0; 64],
            len: 0,
        };
        t.write_str(mantissa)?;
        t.write_str(exp)?;
        let s = core::str::from_utf8(&t.bytes[..t.len]).map_err(|_| fmt::Error)?;
        pad(f, s)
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

    #[test]
    fn sig_shows_its_digits_and_reads_back_within_the_last() {
        for (x, d, want) in [
            (0.012430, 4, "0.01243"),
            (-0.1498, 4, "-0.1498"),
            (1.7752e-3, 4, "0.001775"),
            (9.99996, 4, "10.00"),
            (99999.9, 4, "1.000e5"),
            (12345.0, 4, "12345"),
            (10.0 / 3.0, 6, "3.33333"),
            (-1e-300, 3, "-1.00e-300"),
            (f64::NEG_INFINITY, 4, "-inf"),
        ] {
            assert_eq!(Sig::digits(x, d).to_string(), want, "{x:e}");
        }
        assert_eq!(Sig::new(0.5).trim().to_string(), "0.5");
        let (a, b) = Sig::apart(0.01, 0.01 * (1.0 + 1e-6));
        assert_eq!(
            (a.to_string(), b.to_string()),
            ("0.01000000".into(), "0.01000001".into())
        );
        let (a, b) = Sig::apart(24.3, 30.0);
        assert_eq!(
            (a.to_string(), b.to_string()),
            ("24.30".into(), "30.00".into())
        );
        assert_eq!(Sig::new(2.5e-7).trim().to_string(), "2.5e-7");
        assert_eq!(format!("{:<7}|", Sig::new(-0.0)), "0      |");
        for d in 1..=17usize {
            for k in -320..=308 {
                for m in [1.0, -1.234_567_890_123_456_7, 9.999_999_999_999] {
                    let x = m * 10f64.powi(k);
                    if !x.is_finite() || x == 0.0 {
                        continue;
                    }
                    let s = Sig::digits(x, d).to_string();
                    let back: f64 = s.parse().unwrap();
                    assert!(back != 0.0 && !s.starts_with("-0.0e"), "{x:e} at {d}: {s}");
                    let digits = s
                        .split('e')
                        .next()
                        .unwrap()
                        .trim_start_matches(['-', '0', '.'])
                        .replace('.', "");
                    assert!(digits.len() >= d.min(5), "{x:e} at {d}: {s}");
                    let ulp = 10f64.powf((x.abs().log10().floor()) - d as f64 + 1.0);
                    assert!((back - x).abs() <= ulp, "{x:e} at {d}: {s}");
                }
            }
        }
    }
}
