//! The user's files, read within a limit, and the user's numbers echoed back.
//!
//! Every input file — a scenario, a URDF, a baseline, a CSV for `plot` or `sweep merge` — is
//! opened by [`open`] (streamed) or [`read_text`] (whole), which read it through
//! `Read::take(limit + 1)`: a device (`/dev/zero`), a pipe, a FIFO fed forever or a 4 GiB
//! sparse file costs at most the limit in memory, and one over it is refused, naming the file
//! and the limit (a regular file by its size, before it is read). Each kind of file states its
//! limit where it is declared (`ngpc_scenario::MAX_SCENARIO_BYTES`,
//! [`crate::plant::urdf::MAX_URDF_BYTES`], `ngpc_study::check::MAX_BASELINE_BYTES`,
//! `ngpc_output::csv::MAX_CSV_BYTES`: the crates above this one).
//!
//! A leading UTF-8 byte-order mark is skipped, for every file alike (editors on Windows write
//! one); text that is not UTF-8 is refused, naming the line and column of the first bad byte.
//!
//! [`Num`] is how a number the user gave is echoed in a message or a table (`1e308`, not 309
//! digits); [`window`] is how a text is (a formula of 100 000 characters is echoed as the 120
//! around the column at fault); [`is_hidden_control`] is the test a text that is printed back
//! (a unit) passes: no control, format or bidirectional-override character.

use std::fmt;
use std::io::{self, Read};
use std::path::{Path, PathBuf};

pub use ngpc_core::echo::{DIGITS, Num, Sig};

/// A state told by its states' names, `x = 0.01, v = 0` (the values as [`Num`] writes them).
pub fn named_state<S: AsRef<str>>(names: &[S], x: &[f64]) -> String {
    names
        .iter()
        .zip(x)
        .map(|(k, v)| format!("{} = {}", k.as_ref(), Num(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `v` rounded down to `digits` significant digits, for a value a message suggests.
pub use crate::numbers::floor_sig;

/// A TOML value as the program writes it into a scenario's text and echoes it (a `--set`
/// override, a sweep's swept value, the `set:` line of a run's header): TOML's own text, but a
/// float outside [`Num`]'s plain range in exponent form (`1e300`, `1.5e-7`: TOML floats that read
/// back to the same number), not the 301 digits TOML writes for 1e300.
pub fn toml_text(v: &toml::Value) -> String {
    use ngpc_core::echo::{EXPONENT_BELOW, EXPONENT_FROM};
    match v {
        toml::Value::Float(x)
            if x.is_finite()
                && *x != 0.0
                && (x.abs() >= EXPONENT_FROM || x.abs() < EXPONENT_BELOW) =>
        {
            format!("{x:e}")
        }
        other => other.to_string(),
    }
}

/// The widest piece of a user's text a message echoes, in characters.
pub const MAX_ECHO_CHARS: usize = 120;

/// `text` as a message echoes it: whole up to [`MAX_ECHO_CHARS`] characters; beyond, the
/// [`MAX_ECHO_CHARS`] characters around character `column` (1-based; from the start where it
/// is `None`), with `…` where text is left out on either side.
pub fn window(text: &str, column: Option<usize>) -> String {
    let n = text.chars().count();
    if n <= MAX_ECHO_CHARS {
        return text.to_owned();
    }
    let at = column.unwrap_or(1).clamp(1, n) - 1;
    let from = at
        .saturating_sub(MAX_ECHO_CHARS / 2)
        .min(n - MAX_ECHO_CHARS);
    let to = from + MAX_ECHO_CHARS;
    let mut out = String::with_capacity(4 * MAX_ECHO_CHARS + 6);
    if from > 0 {
        out.push('…');
    }
    out.extend(text.chars().skip(from).take(MAX_ECHO_CHARS));
    if to < n {
        out.push('…');
    }
    out
}

/// Whether `c` is a character a text printed back to the user must not have: a control
/// character (Unicode Cc), a format character (Cf: the bidirectional embeddings, overrides and
/// isolates U+202A–U+202E and U+2066–U+2069, the marks U+200E, U+200F and U+061C, zero-width
/// characters, soft hyphens …), or a line or paragraph separator (U+2028, U+2029). A unit with
/// U+202E would print the rest of its line right to left, so `m/s` could be made to read `s/m`.
pub fn is_hidden_control(c: char) -> bool {
    if c.is_control() {
        return true;
    }
    // Unicode 16's general category Cf, with Zl and Zp.
    matches!(
        c,
        '\u{ad}'
            | '\u{600}'..='\u{605}'
            | '\u{61c}'
            | '\u{6dd}'
            | '\u{70f}'
            | '\u{890}'..='\u{891}'
            | '\u{8e2}'
            | '\u{180e}'
            | '\u{200b}'..='\u{200f}'
            | '\u{2028}'..='\u{202e}'
            | '\u{2060}'..='\u{2064}'
            | '\u{2066}'..='\u{206f}'
            | '\u{feff}'
            | '\u{fff9}'..='\u{fffb}'
            | '\u{110bd}'
            | '\u{110cd}'
            | '\u{13430}'..='\u{1343f}'
            | '\u{1bca0}'..='\u{1bca3}'
            | '\u{1d173}'..='\u{1d17a}'
            | '\u{e0001}'
            | '\u{e0020}'..='\u{e007f}'
    )
}

/// The UTF-8 byte-order mark.
const BOM: &[u8; 3] = b"\xEF\xBB\xBF";

/// Why an input file was refused (every variant names the file and what it was read as).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum InputError {
    /// It could not be opened or read.
    Io {
        /// File.
        file: PathBuf,
        /// What it was read as (`scenario`, `URDF`, …).
        what: &'static str,
        /// The OS error.
        reason: String,
    },
    /// It is longer than its limit.
    TooLarge {
        /// File.
        file: PathBuf,
        /// What it was read as.
        what: &'static str,
        /// Its size in bytes, where known (a regular file); else more than `max_bytes` came.
        size: Option<u64>,
        /// The limit in bytes.
        max_bytes: u64,
    },
    /// One record (a CSV line) is longer than any the testbed writes.
    RecordTooLong {
        /// File.
        file: PathBuf,
        /// What it was read as.
        what: &'static str,
        /// The record's line (1-based).
        line: usize,
        /// The limit in bytes.
        max_bytes: u64,
    },
    /// It is not UTF-8 text.
    NotUtf8 {
        /// File.
        file: PathBuf,
        /// What it was read as.
        what: &'static str,
        /// Line of the first bad byte (1-based).
        line: usize,
        /// Its column in characters (1-based).
        column: usize,
        /// The byte.
        byte: u8,
    },
}

impl InputError {
    /// The file.
    pub fn file(&self) -> &Path {
        match self {
            InputError::Io { file, .. }
            | InputError::TooLarge { file, .. }
            | InputError::RecordTooLong { file, .. }
            | InputError::NotUtf8 { file, .. } => file,
        }
    }

    /// What was wrong, without the file (for an error type that names the file itself).
    pub fn reason(&self) -> String {
        match self {
            InputError::Io { reason, .. } => reason.clone(),
            InputError::TooLarge {
                what,
                size,
                max_bytes,
                ..
            } => {
                let size = match size {
                    Some(s) => format!("{s} bytes"),
                    None => format!("more than {max_bytes} bytes"),
                };
                format!(
                    "{size}; a {what} may have at most {max_bytes} bytes ({})",
                    binary_size(*max_bytes)
                )
            }
            InputError::RecordTooLong {
                what,
                line,
                max_bytes,
                ..
            } => format!(
                "line {line}: a record of more than {max_bytes} bytes ({}); no {what} the \
                 testbed writes has one that long",
                binary_size(*max_bytes)
            ),
            InputError::NotUtf8 {
                what,
                line,
                column,
                byte,
                ..
            } => format!(
                "line {line}, column {column}: byte 0x{byte:02x} is not UTF-8; a {what} is UTF-8 \
                 text"
            ),
        }
    }

    fn what(&self) -> &'static str {
        match self {
            InputError::Io { what, .. }
            | InputError::TooLarge { what, .. }
            | InputError::RecordTooLong { what, .. }
            | InputError::NotUtf8 { what, .. } => what,
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: cannot read the {}: {}",
            self.file().display(),
            self.what(),
            self.reason()
        )
    }
}

impl std::error::Error for InputError {}

/// `bytes` in the largest binary unit that divides it (`1 MiB`), or in bytes.
fn binary_size(bytes: u64) -> String {
    for (shift, unit) in [(30, "GiB"), (20, "MiB"), (10, "KiB")] {
        if bytes >= 1 << shift && bytes.is_multiple_of(1 << shift) {
            return format!("{} {unit}", bytes >> shift);
        }
    }
    format!("{bytes} B")
}

/// Which limit stopped a [`Bounded`] reader.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exceeded {
    /// The file's.
    File,
    /// The record's (see [`Bounded::mark`]).
    Record,
}

/// A file being read within its limit: a [`Read`] that skips a leading byte-order mark and
/// fails once more than `max_bytes` came from the file (or more than the record limit since
/// the last [`Bounded::mark`]); [`Bounded::exceeded`] then says which, for the error to name.
pub struct Bounded {
    file: PathBuf,
    what: &'static str,
    inner: io::Take<std::fs::File>,
    max_bytes: u64,
    /// Bytes taken from the file so far.
    total: u64,
    /// The record limit in bytes (`u64::MAX`: none).
    max_record_bytes: u64,
    /// Bytes taken since the last mark.
    record: u64,
    /// The first bytes, read to look for a byte-order mark, not handed out yet.
    head: Vec<u8>,
    /// Whether the head has been read.
    started: bool,
    exceeded: Option<Exceeded>,
}

/// Opens `path`, read as a `what` (`scenario`, `CSV`, …) of at most `max_bytes`: a regular
/// file larger than that is refused now, anything else (a device, a pipe) when more comes.
pub fn open(path: &Path, what: &'static str, max_bytes: u64) -> Result<Bounded, InputError> {
    let io = |e: io::Error| InputError::Io {
        file: path.to_owned(),
        what,
        reason: e.to_string(),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if meta.is_file() && meta.len() > max_bytes {
        return Err(InputError::TooLarge {
            file: path.to_owned(),
            what,
            size: Some(meta.len()),
            max_bytes,
        });
    }
    Ok(Bounded {
        file: path.to_owned(),
        what,
        // One byte beyond the limit tells a file of exactly the limit from a longer one.
        inner: file.take(max_bytes.saturating_add(1)),
        max_bytes,
        total: 0,
        max_record_bytes: u64::MAX,
        record: 0,
        head: Vec::new(),
        started: false,
        exceeded: None,
    })
}

/// The whole of `path` as text, read as a `what` of at most `max_bytes` (see [`open`]):
/// UTF-8, its byte-order mark skipped.
pub fn read_text(path: &Path, what: &'static str, max_bytes: u64) -> Result<String, InputError> {
    let mut r = open(path, what, max_bytes)?;
    let mut bytes = Vec::new();
    if let Err(e) = r.read_to_end(&mut bytes) {
        return Err(r.error(&e, 0));
    }
    utf8(bytes, path, what)
}

/// `bytes` as text, or an error naming the line and column of the first byte that is not
/// UTF-8.
fn utf8(bytes: Vec<u8>, path: &Path, what: &'static str) -> Result<String, InputError> {
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        let before = &bytes[..at];
        let line_start = before
            .iter()
            .rposition(|b| *b == b'\n')
            .map_or(0, |i| i + 1);
        // The bytes before the bad one are valid UTF-8 (that is what valid_up_to says).
        let column =
            std::str::from_utf8(&before[line_start..]).map_or(0, |s| s.chars().count()) + 1;
        InputError::NotUtf8 {
            file: path.to_owned(),
            what,
            line: before.iter().filter(|b| **b == b'\n').count() + 1,
            column,
            byte: bytes[at],
        }
    })
}

impl Bounded {
    /// Also limits each record to `max_bytes` (counted from each [`Bounded::mark`]).
    pub fn with_record_limit(mut self, max_bytes: u64) -> Self {
        self.max_record_bytes = max_bytes;
        self
    }

    /// A record starts here: the record limit counts from here (a reader that buffers counts
    /// its buffer too, so set the limit a buffer above the longest record).
    pub fn mark(&mut self) {
        self.record = 0;
    }

    /// Which limit stopped the reading, if one did.
    pub fn exceeded(&self) -> Option<Exceeded> {
        self.exceeded
    }

    /// The error for a failed read: the limit's if one stopped it (`line`: the record's, for
    /// the record limit), else the OS error.
    pub fn error(&self, e: &io::Error, line: usize) -> InputError {
        match self.exceeded {
            Some(Exceeded::File) => InputError::TooLarge {
                file: self.file.clone(),
                what: self.what,
                size: None,
                max_bytes: self.max_bytes,
            },
            Some(Exceeded::Record) => InputError::RecordTooLong {
                file: self.file.clone(),
                what: self.what,
                line,
                max_bytes: self.max_record_bytes,
            },
            None => InputError::Io {
                file: self.file.clone(),
                what: self.what,
                reason: e.to_string(),
            },
        }
    }

    /// Counts `n` bytes taken from the file against both limits.
    fn count(&mut self, n: usize) -> io::Result<()> {
        self.total += n as u64;
        self.record += n as u64;
        if self.total > self.max_bytes {
            self.exceeded = Some(Exceeded::File);
        } else if self.record > self.max_record_bytes {
            self.exceeded = Some(Exceeded::Record);
        }
        self.check()
    }

    fn check(&self) -> io::Result<()> {
        match self.exceeded {
            None => Ok(()),
            Some(x) => Err(io::Error::other(format!("{x:?} limit exceeded"))),
        }
    }

    /// Reads the first three bytes (fewer at the end) and drops them if they are a BOM.
    fn start(&mut self) -> io::Result<()> {
        let mut head = [0u8; 3];
        let mut got = 0;
        while got < head.len() {
            match self.inner.read(&mut head[got..]) {
                Ok(0) => break,
                Ok(n) => {
                    self.count(n)?;
                    got += n;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        self.started = true;
        if &head[..got] != BOM {
            self.head = head[..got].to_vec();
        }
        Ok(())
    }
}

impl Read for Bounded {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.check()?;
        if !self.started {
            self.start()?;
        }
        if !self.head.is_empty() {
            let n = self.head.len().min(buf.len());
            buf[..n].copy_from_slice(&self.head[..n]);
            self.head.drain(..n);
            return Ok(n);
        }
        let n = self.inner.read(buf)?;
        self.count(n)?;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(bytes: &[u8]) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f");
        std::fs::write(&p, bytes).unwrap();
        (dir, p)
    }

    #[test]
    fn a_bom_is_skipped_and_a_bad_byte_is_located() {
        let (_d, p) = file(b"\xEF\xBB\xBFa = 1\n");
        assert_eq!(read_text(&p, "scenario", 100).unwrap(), "a = 1\n");
        let (_d, p) = file(b"a\nb\xC3\xA9c\xFFd\n");
        let e = read_text(&p, "scenario", 100).unwrap_err();
        assert!(
            matches!(
                e,
                InputError::NotUtf8 {
                    line: 2,
                    column: 4,
                    byte: 0xFF,
                    ..
                }
            ),
            "{e:?}"
        );
        // Fewer than three bytes, none of them a BOM, are kept.
        let (_d, p) = file(b"ab");
        assert_eq!(read_text(&p, "scenario", 100).unwrap(), "ab");
    }

    #[test]
    fn a_stream_stops_at_either_limit() {
        let zero = Path::new("/dev/zero");
        let mut r = open(zero, "CSV", 10).unwrap();
        let mut got = Vec::new();
        let e = r.read_to_end(&mut got).unwrap_err();
        assert_eq!(r.exceeded(), Some(Exceeded::File));
        assert!(got.len() <= 11, "{}", got.len());
        assert!(matches!(
            r.error(&e, 0),
            InputError::TooLarge {
                size: None,
                max_bytes: 10,
                ..
            }
        ));
        let mut r = open(zero, "CSV", 1 << 20).unwrap().with_record_limit(100);
        let mut buf = [0u8; 60];
        for _ in 0..5 {
            r.mark();
            r.read_exact(&mut buf).unwrap();
        }
        let e = (0..3).find_map(|_| r.read_exact(&mut buf).err()).unwrap();
        assert_eq!(r.exceeded(), Some(Exceeded::Record));
        assert!(matches!(
            r.error(&e, 7),
            InputError::RecordTooLong { line: 7, .. }
        ));
    }

    #[test]
    fn toml_floats_are_short_and_read_back_exactly() {
        for x in [
            1e300,
            -1e300,
            1e-7,
            1.5e-300,
            1e9,
            123456789.0,
            0.1,
            3.0,
            1e-6,
            f64::MAX,
        ] {
            let t = toml_text(&toml::Value::Float(x));
            assert!(t.len() <= 25, "{x:e}: {t}");
            let back: toml::Table = toml::from_str(&format!("v = {t}")).unwrap();
            assert_eq!(back["v"].as_float(), Some(x), "{t}");
        }
        assert_eq!(toml_text(&toml::Value::Float(1e300)), "1e300");
        assert_eq!(toml_text(&toml::Value::Float(3.0)), "3.0");
        assert_eq!(toml_text(&toml::Value::Integer(3)), "3");
    }

    #[test]
    fn a_long_text_is_echoed_as_a_window_around_its_column() {
        let short = "x + 1";
        assert_eq!(window(short, Some(3)), short);
        // Numbers in a row: every stretch of 120 characters occurs once.
        let long: String = (0..30_000)
            .map(|i: u32| format!("{i},"))
            .collect::<String>()
            .chars()
            .take(100_000)
            .collect();
        for col in [
            None,
            Some(1),
            Some(4097),
            Some(99_999),
            Some(100_000),
            Some(10_000_000),
        ] {
            let w = window(&long, col);
            let inner = w.trim_matches('…');
            assert_eq!(inner.chars().count(), MAX_ECHO_CHARS, "{col:?}");
            // The window is the text's own characters, around the column where there is room.
            let at = long.find(inner).unwrap();
            let c = col.unwrap_or(1).min(100_000) - 1;
            assert!(at <= c && c < at + MAX_ECHO_CHARS, "{col:?}: {at}");
            assert_eq!(w.starts_with('…'), at > 0, "{col:?}");
            assert_eq!(w.ends_with('…'), at + MAX_ECHO_CHARS < 100_000, "{col:?}");
        }
        // Characters, not bytes: a window never splits one.
        let wide = "é".repeat(1000);
        assert_eq!(
            window(&wide, Some(500)).trim_matches('…'),
            "é".repeat(MAX_ECHO_CHARS)
        );
    }

    #[test]
    fn bidi_and_format_characters_are_hidden_controls() {
        let refused = [
            '\u{0}',
            '\n',
            '\u{7f}',
            '\u{85}',
            '\u{202a}',
            '\u{202b}',
            '\u{202c}',
            '\u{202d}',
            '\u{202e}',
            '\u{2066}',
            '\u{2067}',
            '\u{2068}',
            '\u{2069}',
            '\u{200e}',
            '\u{200f}',
            '\u{61c}',
            '\u{200b}',
            '\u{200d}',
            '\u{2060}',
            '\u{feff}',
            '\u{ad}',
            '\u{2028}',
            '\u{2029}',
            '\u{e0001}',
        ];
        for c in refused {
            assert!(is_hidden_control(c), "U+{:04X}", c as u32);
        }
        for c in [
            'm', '/', '°', 'µ', 'Ω', '²', '·', ' ', '₀', 'é', '中', '\u{2070}', '\u{2065}',
        ] {
            assert!(!is_hidden_control(c), "U+{:04X}", c as u32);
        }
    }

    #[test]
    fn the_limit_is_exact() {
        let (_d, p) = file(&[b'x'; 10]);
        assert_eq!(read_text(&p, "CSV", 10).unwrap().len(), 10);
        let e = read_text(&p, "CSV", 9).unwrap_err();
        assert!(
            matches!(
                e,
                InputError::TooLarge {
                    size: Some(10),
                    max_bytes: 9,
                    ..
                }
            ),
            "{e:?}"
        );
        assert_eq!(binary_size(1 << 20), "1 MiB");
        assert_eq!(binary_size(1000), "1000 B");
    }
}
