//! Reading a scenario's TOML with the lines of its keys: errors that name the file, the line and
//! the key, and typed getters for the tables whose keys depend on their kind.

use std::collections::BTreeMap;
use std::ops::{Range, RangeInclusive};
use std::path::Path;

use toml::Spanned;

use super::error::ScenarioError;
use ngpc_sim::input::Num;

/// A table whose keys depend on its kind: read with spans, checked by its validator.
pub(super) type RawTable = BTreeMap<String, Spanned<toml::Value>>;

/// The file being read: where a value's line is, and how an error names it.
pub(super) struct Ctx<'a> {
    pub(super) file: &'a Path,
    pub(super) text: &'a str,
    /// The built-in URDF, for the built-in scenario.
    pub(super) builtin_urdf: Option<&'a str>,
    /// The control period in s (known once `[timing]` is read; 0 before).
    pub(super) period_s: f64,
    /// The physics step in s (known once `[timing]` is read; 0 before).
    pub(super) step_s: f64,
    /// The run's duration in s (known once `[timing]` is read; 0 before).
    pub(super) duration_s: f64,
}

impl<'a> Ctx<'a> {
    /// The context of `text` read from `file` before `[timing]` is known (a formula model read
    /// alone, as `ngpc model` does).
    pub(super) fn of(file: &'a Path, text: &'a str) -> Self {
        Ctx {
            file,
            text,
            builtin_urdf: None,
            period_s: 0.0,
            step_s: 0.0,
            duration_s: 0.0,
        }
    }

    /// [`Ctx::err`] at the line where `span` starts.
    pub(super) fn err_at(
        &self,
        span: Range<usize>,
        key: &str,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) -> ScenarioError {
        self.err(self.line(span), key, value, allowed)
    }

    /// The 1-based line where `span` starts.
    pub(super) fn line(&self, span: Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    pub(super) fn err(
        &self,
        line: usize,
        key: &str,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError::Value {
            file: self.file.to_owned(),
            line,
            key: key.to_owned(),
            value: value.into(),
            allowed: allowed.into(),
        }
    }

    pub(super) fn syntax(
        &self,
        span: Range<usize>,
        message: impl std::fmt::Display,
    ) -> ScenarioError {
        ScenarioError::Syntax {
            file: self.file.to_owned(),
            message: format!("line {}: {message}", self.line(span)),
        }
    }

    /// The Nyquist frequency of the control rate, in Hz: what the controller's samples can
    /// carry (known once `[timing]` is read).
    pub(super) fn control_nyquist_hz(&self) -> f64 {
        0.5 / self.period_s
    }

    /// The control ticks of the run (known once `[timing]` is read).
    pub(super) fn run_ticks(&self) -> f64 {
        (self.duration_s / self.period_s).round()
    }

    /// `v` is not allowed: the error names its line and echoes it (through [`Num`], so 1e308
    /// is not 309 digits).
    pub(super) fn bad(
        &self,
        key: &str,
        v: &Spanned<f64>,
        allowed: impl Into<String>,
    ) -> ScenarioError {
        self.err(
            self.line(v.span()),
            key,
            Num(*v.get_ref()).to_string(),
            allowed,
        )
    }

    /// A finite number satisfying `ok`.
    pub(super) fn num(
        &self,
        key: &str,
        v: &Spanned<f64>,
        ok: impl Fn(f64) -> bool,
        allowed: &str,
    ) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if !x.is_finite() {
            return Err(self.bad(key, v, format!("must be a finite number ({allowed})")));
        }
        if !ok(x) {
            return Err(self.bad(key, v, allowed.to_owned()));
        }
        Ok(x)
    }

    /// [`Ctx::num`] of `v` if given, else `default`.
    pub(super) fn opt(
        &self,
        key: &str,
        v: &Option<Spanned<f64>>,
        default: f64,
        ok: impl Fn(f64) -> bool,
        allowed: &str,
    ) -> Result<f64, ScenarioError> {
        match v {
            Some(v) => self.num(key, v, ok, allowed),
            None => Ok(default),
        }
    }
}

/// A kind-dependent table being read: typed getters that name the key and line, and a final
/// check that every key was one the kind has.
pub(super) struct Entries<'a> {
    pub(super) cx: &'a Ctx<'a>,
    /// The dotted prefix of its keys, e.g. `plant` or `controller[1]`.
    prefix: String,
    /// The line of the table's header.
    pub(super) line: usize,
    /// The keys not taken yet.
    pub(super) map: RawTable,
}

impl<'a> Entries<'a> {
    pub(super) fn new(
        cx: &'a Ctx<'a>,
        prefix: impl Into<String>,
        table: Spanned<RawTable>,
    ) -> Self {
        let line = cx.line(table.span());
        Self {
            cx,
            prefix: prefix.into(),
            line,
            map: table.into_inner(),
        }
    }

    /// The dotted key of `k` in this table, e.g. `controller[1].p0`.
    pub(super) fn key(&self, k: &str) -> String {
        format!("{}.{k}", self.prefix)
    }

    fn type_error(&self, k: &str, v: &Spanned<toml::Value>, expected: &str) -> ScenarioError {
        self.cx.syntax(
            v.span(),
            format!(
                "`{}`: invalid type: {}, expected {expected}",
                self.key(k),
                v.get_ref().type_str()
            ),
        )
    }

    /// A number (an integer is taken as one).
    pub(super) fn f64(&mut self, k: &str) -> Result<Option<Spanned<f64>>, ScenarioError> {
        let Some(v) = self.map.remove(k) else {
            return Ok(None);
        };
        let x = match v.get_ref() {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(i) => *i as f64,
            _ => return Err(self.type_error(k, &v, "a number")),
        };
        Ok(Some(Spanned::new(v.span(), x)))
    }

    /// [`Entries::f64`], then [`Ctx::opt`]: a finite number satisfying `ok`, or `default`.
    pub(super) fn opt_num(
        &mut self,
        k: &str,
        default: f64,
        ok: impl Fn(f64) -> bool,
        allowed: &str,
    ) -> Result<f64, ScenarioError> {
        let v = self.f64(k)?;
        self.cx.opt(&self.key(k), &v, default, ok, allowed)
    }

    /// A number the table must have: `missing` says why when it is absent (at the table's line).
    pub(super) fn need_f64(
        &mut self,
        k: &str,
        missing: &str,
    ) -> Result<Spanned<f64>, ScenarioError> {
        match self.f64(k)? {
            Some(v) => Ok(v),
            None => Err(self.cx.err(self.line, &self.key(k), "missing", missing)),
        }
    }

    pub(super) fn i64(&mut self, k: &str) -> Result<Option<Spanned<i64>>, ScenarioError> {
        let Some(v) = self.map.remove(k) else {
            return Ok(None);
        };
        match v.get_ref() {
            toml::Value::Integer(i) => Ok(Some(Spanned::new(v.span(), *i))),
            _ => Err(self.type_error(k, &v, "an integer")),
        }
    }

    /// An integer within `range`, or `None` when absent.
    pub(super) fn int_in(
        &mut self,
        k: &str,
        range: RangeInclusive<i64>,
        allowed: &str,
    ) -> Result<Option<i64>, ScenarioError> {
        match self.i64(k)? {
            None => Ok(None),
            Some(v) if range.contains(v.get_ref()) => Ok(Some(*v.get_ref())),
            Some(v) => Err(self.cx.err(
                self.cx.line(v.span()),
                &self.key(k),
                v.get_ref().to_string(),
                allowed,
            )),
        }
    }

    pub(super) fn string(&mut self, k: &str) -> Result<Option<Spanned<String>>, ScenarioError> {
        let Some(v) = self.map.remove(k) else {
            return Ok(None);
        };
        match v.get_ref() {
            toml::Value::String(s) => Ok(Some(Spanned::new(v.span(), s.clone()))),
            _ => Err(self.type_error(k, &v, "a string")),
        }
    }

    pub(super) fn strings(&mut self, k: &str) -> Result<Vec<String>, ScenarioError> {
        let Some(v) = self.map.remove(k) else {
            return Ok(Vec::new());
        };
        match v.get_ref() {
            toml::Value::Array(a) if a.iter().all(|x| x.is_str()) => Ok(a
                .iter()
                .filter_map(|x| x.as_str().map(str::to_owned))
                .collect()),
            _ => Err(self.type_error(k, &v, "an array of strings")),
        }
    }

    /// One of `names`, as a string.
    pub(super) fn choice<T>(
        &mut self,
        k: &str,
        parse: impl Fn(&str) -> Option<T>,
        names: &[&str],
    ) -> Result<Option<Spanned<T>>, ScenarioError> {
        let Some(s) = self.string(k)? else {
            return Ok(None);
        };
        match parse(s.get_ref()) {
            Some(t) => Ok(Some(Spanned::new(s.span(), t))),
            None => Err(self.cx.syntax(
                s.span(),
                format!(
                    "`{}`: unknown variant `{}`, expected one of {}",
                    self.key(k),
                    s.get_ref(),
                    quoted(names)
                ),
            )),
        }
    }

    /// One of the `(name, value)` pairs of `table`, by name.
    pub(super) fn named<T: Copy>(
        &mut self,
        k: &str,
        table: &[(&str, T)],
    ) -> Result<Option<Spanned<T>>, ScenarioError> {
        let names: Vec<&str> = table.iter().map(|(n, _)| *n).collect();
        self.choice(
            k,
            |s| table.iter().find(|(n, _)| *n == s).map(|(_, t)| *t),
            &names,
        )
    }

    /// The line of key `k`, if the table (still) has it.
    pub(super) fn line_of(&self, k: &str) -> Option<usize> {
        self.map.get(k).map(|v| self.cx.line(v.span()))
    }

    /// Every key left must have been one of `allowed` (which were all taken).
    pub(super) fn finish(self, allowed: &[&str], of_what: &str) -> Result<(), ScenarioError> {
        let first = self.map.iter().min_by_key(|(_, v)| v.span().start);
        match first {
            None => Ok(()),
            Some((k, v)) => Err(self.cx.syntax(
                v.span(),
                format!(
                    "unknown field `{k}` in [{}] ({of_what}), expected one of {}",
                    self.prefix,
                    quoted(allowed)
                ),
            )),
        }
    }
}

/// `names` in backquotes, comma-separated (as serde lists what it expected).
pub(super) fn quoted(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}
