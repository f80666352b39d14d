//! Scenario files (TOML) → a validated [`Scenario`]: the plant, the nominal model the
//! controllers know, the controllers, the reference, the timing and a seed.
//!
//! One validator per table. An unknown key or a wrong type is an error naming the file, the
//! line and the key (with what is allowed); a value out of range is an error naming the file,
//! the line of the key and what is allowed. The keys a `[model]`, `[plant]` or
//! `[[controller]]` table may have depend on its `kind`, so those tables are read as maps
//! with spans and checked against the kind's own key list.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::control::{
    AntiWindup, ControllerKind, ControllerSpec, Law, PidGains, Start, build_controller,
};
use crate::model::{ControlAffineModel, MAX_STATE, ModelSpec, SliderOutput};
use crate::plant::engine::{Construction, DEFAULT_SOLVER_ITERATIONS, SolverSettings};
use crate::plant::urdf::{
    SliderOptions, SliderSpec, Support, UrdfError, load_slider_with, parse_slider_with,
};
use crate::plant::{Load, LoadProfile};
use crate::reference::Reference;
use crate::sim::LoopMode;
use crate::sim::sensor::{SensorSpec, VelocitySource};

/// Why a scenario was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{file}: cannot read the scenario: {reason}")]
    Io {
        /// File.
        file: PathBuf,
        /// OS error.
        reason: String,
    },
    /// Not TOML, an unknown key, or a wrong type (toml's message has the line and the key).
    #[error("{file}: {message}")]
    Syntax {
        /// File.
        file: PathBuf,
        /// toml/serde's message.
        message: String,
    },
    /// A value outside what is allowed.
    #[error("{file}:{line}: `{key}` = {value}: {allowed}")]
    Value {
        /// File.
        file: PathBuf,
        /// Line of the key (1-based; the table's line when the key is absent).
        line: usize,
        /// Dotted key, e.g. `timing.step_s`.
        key: String,
        /// The value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The URDF the scenario names is invalid.
    #[error("{file}: plant.urdf: {source}")]
    Urdf {
        /// Scenario file.
        file: PathBuf,
        /// The URDF's own error.
        source: Box<UrdfError>,
    },
}

// ---------------------------------------------------------------------------------------------
// The file as written.

/// A table whose keys depend on its kind: read with spans, checked by its validator.
type RawTable = BTreeMap<String, Spanned<toml::Value>>;

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    #[serde(default)]
    seed: u64,
    plant: Spanned<RawTable>,
    #[serde(default)]
    model: Option<Spanned<RawTable>>,
    #[serde(rename = "controller")]
    controllers: Spanned<Vec<Spanned<RawTable>>>,
    reference: Spanned<RawTable>,
    timing: RawTiming,
    #[serde(default)]
    noise: Option<Spanned<RawNoise>>,
    #[serde(default)]
    sensor: Option<Spanned<RawTable>>,
    #[serde(rename = "load", default)]
    loads: Vec<Spanned<RawTable>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawTiming {
    step_s: Spanned<f64>,
    control_period_s: Spanned<f64>,
    duration_s: Spanned<f64>,
    model_loop: Option<Spanned<LoopMode>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawNoise {
    position_std_m: Option<Spanned<f64>>,
    velocity_std_m_s: Option<Spanned<f64>>,
}

// ---------------------------------------------------------------------------------------------
// The validated scenario.

/// Measurement noise added to what the controller sees (the plant's truth is logged).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseSpec {
    /// Standard deviation of the position noise in m.
    pub position_std_m: f64,
    /// Standard deviation of the velocity noise in m/s.
    pub velocity_std_m_s: f64,
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Name (the file stem unless given).
    pub name: String,
    /// Free text.
    pub description: String,
    /// The file it came from.
    pub source: PathBuf,
    /// An FNV-1a hash of the scenario's text (the recording id is derived from it).
    pub text_hash: u64,
    /// Seed of the noise generator.
    pub seed: u64,
    /// The URDF slider (its mass is the plant model's).
    pub slider: SliderSpec,
    /// The plant's true model: the nominal model's family with the URDF's values, then the
    /// `[plant]` overrides, then the scale.
    pub plant: ModelSpec,
    /// How the engine builds the slide (`[plant] construction`).
    pub construction: Construction,
    /// Coulomb friction level in N (the contact's, or the joint's where the joint carries the
    /// weight).
    pub coulomb_n: f64,
    /// Where the friction level came from.
    pub friction_source: &'static str,
    /// What was skipped, assumed or looks wrong (the URDF's, and a plant that differs from the
    /// nominal model in kind).
    pub warnings: Vec<String>,
    /// Engine solver iterations.
    pub solver_iterations: usize,
    /// Further engine solver settings (the measured defaults; not part of the file format).
    pub solver: SolverSettings,
    /// Initial position in m.
    pub initial_position_m: f64,
    /// The nominal model the controllers know.
    pub nominal: ModelSpec,
    /// The controllers.
    pub controllers: Vec<ControllerSpec>,
    /// The reference for the model's output.
    pub reference: Reference,
    /// Physics step in s.
    pub step_s: f64,
    /// Control period in physics steps.
    pub period_steps: u32,
    /// Duration in s.
    pub duration_s: f64,
    /// Loop mode on the model plant.
    pub model_loop: LoopMode,
    /// What the controller sees: noise (`[noise]`), encoder, velocity source, bias, delay
    /// (`[sensor]`).
    pub sensor: SensorSpec,
    /// External loads on the carriage (`[[load]]`).
    pub load: LoadProfile,
}

/// Maximum number of controllers in one scenario.
pub const MAX_CONTROLLERS: usize = 16;

/// The default scenario and its URDF, built into the binary.
const BUILTIN_SCENARIO: &str = include_str!("../models/scenarios/default.toml");
const BUILTIN_URDF: &str = include_str!("../models/slider.urdf");

/// The largest scenario file, in bytes.
pub const MAX_SCENARIO_BYTES: usize = 1 << 20;

/// The widest line of input a message echoes, in characters.
const MAX_ECHO_CHARS: usize = 120;

/// toml's message with every echoed line cut to a window around the error's column (its `^`
/// marker on the next line), so that a 1 MB line gives a short message.
fn shorten_snippet(message: &str) -> String {
    let lines: Vec<&str> = message.lines().collect();
    let mut out: Vec<String> = Vec::with_capacity(lines.len());
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        let chars: Vec<char> = line.chars().collect();
        if chars.len() <= MAX_ECHO_CHARS {
            out.push(line.to_owned());
            i += 1;
            continue;
        }
        let next: Option<Vec<char>> = lines.get(i + 1).map(|l| l.chars().collect());
        let caret = next.as_ref().and_then(|n| n.iter().position(|c| *c == '^'));
        // Keep a "  N | " gutter, then a window around the caret.
        let gutter = chars
            .iter()
            .position(|c| *c == '|')
            .filter(|p| *p < 12)
            .map_or(0, |p| p + 2);
        let col = caret.unwrap_or(gutter).max(gutter);
        let half = MAX_ECHO_CHARS / 2;
        let from = col.saturating_sub(half).max(gutter);
        let to = (from + MAX_ECHO_CHARS).min(chars.len());
        let mut cut: String = chars[..gutter].iter().collect();
        if from > gutter {
            cut.push('…');
        }
        cut.extend(&chars[from..to]);
        if to < chars.len() {
            cut.push('…');
        }
        out.push(cut);
        if let (Some(n), Some(c)) = (next, caret) {
            let shift = from - gutter - usize::from(from > gutter);
            let mut m: String = n[..gutter.min(n.len())].iter().collect();
            m.extend(std::iter::repeat_n(' ', c.saturating_sub(gutter + shift)));
            let marks: String = n[c..]
                .iter()
                .take_while(|ch| **ch == '^')
                .take(MAX_ECHO_CHARS)
                .collect();
            m.push_str(&marks);
            out.push(m);
            i += 2;
        } else {
            i += 1;
        }
    }
    out.join("\n")
}

/// FNV-1a over `bytes`.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

struct Ctx<'a> {
    file: &'a Path,
    text: &'a str,
    /// The built-in URDF, for the built-in scenario.
    builtin_urdf: Option<&'a str>,
    /// The control period in s (known once `[timing]` is read; 0 before).
    period_s: f64,
}

impl Ctx<'_> {
    fn line(&self, span: Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    fn err(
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

    fn syntax(&self, span: Range<usize>, message: impl std::fmt::Display) -> ScenarioError {
        ScenarioError::Syntax {
            file: self.file.to_owned(),
            message: format!("line {}: {message}", self.line(span)),
        }
    }

    fn bad<T: std::fmt::Display>(
        &self,
        key: &str,
        v: &Spanned<T>,
        allowed: impl Into<String>,
    ) -> ScenarioError {
        self.err(self.line(v.span()), key, v.get_ref().to_string(), allowed)
    }

    /// A finite number satisfying `ok`.
    fn num(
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

    fn opt(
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
struct Entries<'a> {
    cx: &'a Ctx<'a>,
    /// The dotted prefix of its keys, e.g. `plant` or `controller[1]`.
    prefix: String,
    line: usize,
    map: RawTable,
}

impl<'a> Entries<'a> {
    fn new(cx: &'a Ctx<'a>, prefix: impl Into<String>, table: Spanned<RawTable>) -> Self {
        let line = cx.line(table.span());
        Self {
            cx,
            prefix: prefix.into(),
            line,
            map: table.into_inner(),
        }
    }

    fn key(&self, k: &str) -> String {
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

    fn f64(&mut self, k: &str) -> Result<Option<Spanned<f64>>, ScenarioError> {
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

    fn i64(&mut self, k: &str) -> Result<Option<Spanned<i64>>, ScenarioError> {
        let Some(v) = self.map.remove(k) else {
            return Ok(None);
        };
        match v.get_ref() {
            toml::Value::Integer(i) => Ok(Some(Spanned::new(v.span(), *i))),
            _ => Err(self.type_error(k, &v, "an integer")),
        }
    }

    fn string(&mut self, k: &str) -> Result<Option<Spanned<String>>, ScenarioError> {
        let Some(v) = self.map.remove(k) else {
            return Ok(None);
        };
        match v.get_ref() {
            toml::Value::String(s) => Ok(Some(Spanned::new(v.span(), s.clone()))),
            _ => Err(self.type_error(k, &v, "a string")),
        }
    }

    fn strings(&mut self, k: &str) -> Result<Vec<String>, ScenarioError> {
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
    fn choice<T>(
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

    /// Every key left must have been one of `allowed` (which were all taken).
    fn finish(self, allowed: &[&str], of_what: &str) -> Result<(), ScenarioError> {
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

fn quoted(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io {
            file: path.to_owned(),
            reason: e.to_string(),
        })?;
        Self::parse(&text, path)
    }

    /// Validates scenario text; `path` is used for messages and to resolve the URDF.
    pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        Self::parse_with(text, path, None)
    }

    /// The default scenario (`models/scenarios/default.toml` with `models/slider.urdf`), built
    /// into the binary so that `ngpc run` works from any folder.
    pub fn builtin_default() -> Result<Scenario, ScenarioError> {
        Self::parse_with(
            BUILTIN_SCENARIO,
            Path::new("models/scenarios/default.toml (built in)"),
            Some(BUILTIN_URDF),
        )
    }

    fn parse_with(
        text: &str,
        path: &Path,
        builtin_urdf: Option<&str>,
    ) -> Result<Scenario, ScenarioError> {
        if text.len() > MAX_SCENARIO_BYTES {
            return Err(ScenarioError::Io {
                file: path.to_owned(),
                reason: format!(
                    "{} bytes; a scenario may have at most {MAX_SCENARIO_BYTES}",
                    text.len()
                ),
            });
        }
        let raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError::Syntax {
            file: path.to_owned(),
            message: shorten_snippet(e.to_string().trim_end()),
        })?;
        let mut cx = Ctx {
            file: path,
            text,
            builtin_urdf,
            period_s: 0.0,
        };
        let timing = timing(&cx, &raw.timing)?;
        cx.period_s = timing.step_s * timing.period_steps as f64;
        let cx = cx;
        let nominal = model(&cx, raw.model)?;
        let plant = plant(&cx, raw.plant, &nominal)?;
        let controllers = controllers(&cx, raw.controllers, &nominal)?;
        let mut warnings = plant.slider.warnings.clone();
        warnings.extend(mismatches(&plant.model, &nominal));
        let output = nominal.slider().output();
        let reference = reference(&cx, raw.reference, output)?;
        let noise_line = raw.noise.as_ref().map(|n| cx.line(n.span()));
        let noise = noise(&cx, raw.noise.as_ref().map(|n| n.get_ref()))?;
        let sensor_line = raw.sensor.as_ref().map(|n| cx.line(n.span()));
        let sensor = sensor(&cx, raw.sensor, noise, noise_line)?;
        let load = loads(&cx, raw.loads, timing.duration_s)?;
        let model_loop = raw
            .timing
            .model_loop
            .as_ref()
            .map(|m| *m.get_ref())
            .unwrap_or_default();
        if model_loop == LoopMode::Continuous && !sensor.is_ideal() {
            let (line, what) = if noise != NoiseSpec::default() {
                (noise_line, "noise")
            } else {
                (sensor_line, "sensor")
            };
            return Err(cx.err(
                line.unwrap_or(0),
                what,
                "given",
                "a sensor model (noise, encoder, estimated velocity, bias, delay) needs timing.model_loop = \"sampled\" (the continuous loop has no samples to corrupt)",
            ));
        }
        let name = raw.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into())
        });
        Ok(Scenario {
            name,
            description: raw.description.clone().unwrap_or_default(),
            source: path.to_owned(),
            text_hash: fnv1a(text.as_bytes()),
            seed: raw.seed,
            slider: plant.slider,
            plant: plant.model,
            construction: plant.construction,
            coulomb_n: plant.coulomb_n,
            friction_source: plant.friction_source,
            warnings,
            solver_iterations: plant.solver_iterations,
            solver: SolverSettings::default(),
            initial_position_m: plant.initial_position_m,
            nominal,
            controllers,
            reference,
            step_s: timing.step_s,
            period_steps: timing.period_steps,
            duration_s: timing.duration_s,
            model_loop,
            sensor,
            load,
        })
    }

    /// Control period in s.
    pub fn period_s(&self) -> f64 {
        self.step_s * self.period_steps as f64
    }

    /// What plant was built, beside the nominal model, one line each (the run's header).
    pub fn describe_plant(&self) -> Vec<String> {
        let s = &self.slider;
        let m = self.plant.slider();
        let lumped = if s.carriage_links.len() > 1 {
            format!(" (carriage links lumped: {})", s.carriage_links.join(", "))
        } else {
            String::new()
        };
        let limits = if s.has_limit {
            format!("travel [{}, {}] m", s.lower_m, s.upper_m)
        } else {
            "unlimited travel".into()
        };
        let axis = s.axis_in_base();
        let mut out = vec![
            format!("plant:   {}{lumped}", self.plant.describe()),
            format!(
                "         {} `{}` on `{}`: carried by the {}, friction {} N ({}), effort <= {} N, \
                 velocity <= {} m/s, {limits}",
                s.robot_name,
                s.joint_name,
                s.base_link,
                match s.support {
                    Support::Contact => "contact with the rail",
                    Support::Joint => "joint",
                },
                self.coulomb_n,
                self.friction_source,
                s.effort_limit_n,
                s.velocity_limit_m_s,
            ),
            format!(
                "         axis ({:.3}, {:.3}, {:.3}), gravity along it {:.4} m/s^2, m = {} kg",
                axis[0],
                axis[1],
                axis[2],
                s.gravity_along_axis_m_s2(crate::plant::engine::GRAVITY_M_S2),
                m.mass_kg()
            ),
            format!("nominal: {}", self.nominal.describe()),
        ];
        if !self.load.is_empty() {
            let parts: Vec<String> = self.load.parts.iter().map(|l| l.describe()).collect();
            out.push(format!("load:    {}", parts.join(" + ")));
        }
        if let Some(s) = self.sensor.describe() {
            out.push(format!("sensor:  {s}"));
        }
        out
    }

    /// The initial state of the plant, in the model's layout.
    pub fn initial_state(&self) -> [f64; MAX_STATE] {
        let mut s = [0.0; MAX_STATE];
        s[0] = self.initial_position_m;
        s
    }
}

struct Timing {
    step_s: f64,
    period_steps: u32,
    duration_s: f64,
}

/// The shortest physics step, in s (a bound on the settle phase and on the run's steps).
pub const MIN_STEP_S: f64 = 1e-6;
/// The longest physics step, in s.
pub const MAX_STEP_S: f64 = 0.1;
/// The longest run, in s.
pub const MAX_DURATION_S: f64 = 1e6;
/// The most physics steps one run may take.
pub const MAX_STEPS: f64 = 1e9;

/// Checks a duration against the physics step and the control period: at least one period,
/// at most [`MAX_DURATION_S`] and [`MAX_STEPS`] steps.
pub fn check_duration(duration_s: f64, step_s: f64, period_s: f64) -> Result<(), String> {
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= MAX_DURATION_S) {
        return Err(format!(
            "the duration must be > 0 and <= {MAX_DURATION_S} s"
        ));
    }
    if duration_s < period_s {
        return Err(format!(
            "must be at least one control period ({period_s} s)"
        ));
    }
    let steps = (duration_s / step_s).round();
    if steps > MAX_STEPS {
        return Err(format!(
            "{duration_s} s at a physics step of {step_s} s is {steps:e} steps; allowed up to \
             {MAX_STEPS:e} (a longer step or a shorter run)"
        ));
    }
    Ok(())
}

fn timing(cx: &Ctx<'_>, t: &RawTiming) -> Result<Timing, ScenarioError> {
    let step_s = cx.num(
        "timing.step_s",
        &t.step_s,
        |x| (MIN_STEP_S..=MAX_STEP_S).contains(&x),
        &format!("the physics step must be > 0 and from {MIN_STEP_S} to {MAX_STEP_S} s"),
    )?;
    let period_s = cx.num(
        "timing.control_period_s",
        &t.control_period_s,
        |x| x > 0.0,
        "the control period must be > 0 s",
    )?;
    let ratio = period_s / step_s;
    let n = ratio.round();
    if n < 1.0 || (ratio - n).abs() > 1e-9 * n || n > 1e6 {
        return Err(cx.bad(
            "timing.control_period_s",
            &t.control_period_s,
            format!("must be an integer multiple (1..=1e6) of timing.step_s = {step_s} s (it is {ratio} steps)"),
        ));
    }
    let duration_s = *t.duration_s.get_ref();
    if !duration_s.is_finite() {
        return Err(cx.bad(
            "timing.duration_s",
            &t.duration_s,
            "must be a finite number",
        ));
    }
    check_duration(duration_s, step_s, period_s)
        .map_err(|e| cx.bad("timing.duration_s", &t.duration_s, e))?;
    Ok(Timing {
        step_s,
        period_steps: n as u32,
        duration_s,
    })
}

/// `[model]`: the family (`kind`, default `duffing`) and every one of its parameters; absent,
/// the paper's Duffing slider.
fn model(cx: &Ctx<'_>, table: Option<Spanned<RawTable>>) -> Result<ModelSpec, ScenarioError> {
    let Some(table) = table else {
        return Ok(ModelSpec::default());
    };
    let mut e = Entries::new(cx, "model", table);
    let kind = e.choice(
        "kind",
        |s| ModelSpec::KINDS.iter().find(|k| **k == s).copied(),
        ModelSpec::KINDS,
    )?;
    let kind = kind.map(Spanned::into_inner).unwrap_or("duffing");
    let params = ModelSpec::params_of(kind).expect("a registered kind");
    let mut values = Vec::with_capacity(params.len());
    for p in params {
        let key = e.key(p.key);
        let v = e.f64(p.key)?.ok_or_else(|| {
            cx.err(
                e.line,
                &key,
                "missing",
                format!(
                    "the nominal model of kind \"{kind}\" needs every one of {} ({})",
                    quoted(&params.iter().map(|p| p.key).collect::<Vec<_>>()),
                    p.what
                ),
            )
        })?;
        values.push(cx.num(&key, &v, p.check, p.allowed)?);
    }
    let mut allowed = vec!["kind"];
    allowed.extend(params.iter().map(|p| p.key));
    e.finish(&allowed, &format!("the parameters of kind \"{kind}\""))?;
    ModelSpec::from_values(kind, &values)
        .expect("a registered kind")
        .map_err(|err| cx.err(0, "model", kind, err.to_string()))
}

struct PlantSetup {
    slider: SliderSpec,
    model: ModelSpec,
    construction: Construction,
    coulomb_n: f64,
    friction_source: &'static str,
    solver_iterations: usize,
    initial_position_m: f64,
}

/// The keys every `[plant]` table may have, whatever the model's family.
const PLANT_KEYS: &[&str] = &[
    "urdf",
    "construction",
    "joint",
    "lock",
    "support",
    "coulomb_n",
    "scale",
    "solver_iterations",
    "initial_position_m",
    "effort_limit_n",
];

/// The URDF's value for a model parameter, where the URDF has one.
fn urdf_value(slider: &SliderSpec, key: &str) -> Option<f64> {
    let ext = &slider.extension;
    match key {
        "mass_kg" => Some(slider.mass_kg),
        "damping_ns_m" => Some(slider.damping_ns_m),
        "f1_n_m" => Some(ext.f1_n_m.unwrap_or(0.0)),
        "f3_n_m3" => Some(ext.f3_n_m3.unwrap_or(0.0)),
        "kt_n_per_u" => Some(ext.kt_n_per_u.unwrap_or(1.0)),
        _ => None,
    }
}

/// `[plant]`: the URDF and the plant's own values of the nominal family's parameters (the
/// URDF's where it has them, else the nominal model's), then the scale.
fn plant(
    cx: &Ctx<'_>,
    table: Spanned<RawTable>,
    nominal: &ModelSpec,
) -> Result<PlantSetup, ScenarioError> {
    let mut e = Entries::new(cx, "plant", table);
    let urdf = e.string("urdf")?.ok_or_else(|| {
        cx.err(
            e.line,
            "plant.urdf",
            "missing",
            "every plant needs its URDF: urdf = \"path/relative/to/this/file.urdf\"",
        )
    })?;
    let joint = e.string("joint")?;
    let lock = e.strings("lock")?;
    let support = e.choice(
        "support",
        |s| match s {
            "contact" => Some(Support::Contact),
            "joint" => Some(Support::Joint),
            _ => None,
        },
        &["contact", "joint"],
    )?;
    let urdf_path = cx
        .file
        .parent()
        .unwrap_or(Path::new("."))
        .join(urdf.get_ref());
    let opts = SliderOptions {
        joint: joint.as_ref().map(|j| j.get_ref().as_str()),
        lock: &lock,
        support: support.map(Spanned::into_inner),
    };
    let loaded = match cx.builtin_urdf {
        Some(text) => parse_slider_with(text, Path::new("models/slider.urdf (built in)"), &opts),
        None => load_slider_with(&urdf_path, &opts),
    };
    let mut slider = loaded.map_err(|source| ScenarioError::Urdf {
        file: cx.file.to_owned(),
        source: Box::new(source),
    })?;
    let kind = nominal.kind();
    let params = nominal.params();
    let has = |k: &str| params.iter().any(|p| p.key == k);
    if !has("f1_n_m") && (slider.extension.f1_n_m.is_some() || slider.extension.f3_n_m3.is_some()) {
        return Err(cx.err(
            cx.line(urdf.span()),
            "plant.urdf",
            format!("\"{}\"", urdf.get_ref()),
            format!(
                "the URDF declares a <cubic_spring>, but a plant of kind \"{kind}\" has none; \
                 use a URDF without it"
            ),
        ));
    }
    let scale_v = e.f64("scale")?;
    let scale = cx.opt(
        "plant.scale",
        &scale_v,
        1.0,
        |x| x > 0.0 && x <= 100.0,
        "the parameter scale must be > 0 and <= 100",
    )?;
    let mut values = Vec::with_capacity(params.len());
    for p in params {
        let default = urdf_value(&slider, p.key)
            .or_else(|| nominal.get(p.key))
            .expect("a value for every parameter");
        let v = e.f64(p.key)?;
        values.push(cx.opt(&e.key(p.key), &v, default, p.check, p.allowed)?);
    }
    let base = ModelSpec::from_values(kind, &values)
        .expect("a registered kind")
        .map_err(|err| cx.err(e.line, "plant", kind, err.to_string()))?;
    let model = base
        .scaled(scale)
        .map_err(|err| cx.err(e.line, "plant.scale", scale.to_string(), err.to_string()))?;
    let coulomb_v = e.f64("coulomb_n")?;
    // The friction level: the scenario's, else the testbed's extension, else URDF's own
    // <dynamics friction>.
    let (default_friction, friction_source) =
        match (slider.extension.coulomb_n, slider.joint_friction_n) {
            (Some(v), _) => (v, "<ngpc_testbed><coulomb_friction>"),
            (None, Some(v)) => (v, "<dynamics friction>"),
            (None, None) => (0.0, "none given"),
        };
    let coulomb_n = cx.opt(
        "plant.coulomb_n",
        &coulomb_v,
        default_friction,
        |x| x >= 0.0,
        "the Coulomb level must be >= 0 N",
    )?;
    let friction_source = if coulomb_v.is_some() {
        "[plant] coulomb_n"
    } else {
        friction_source
    };
    let solver_iterations = match e.i64("solver_iterations")? {
        None => DEFAULT_SOLVER_ITERATIONS,
        Some(v) if (1..=64).contains(v.get_ref()) => *v.get_ref() as usize,
        Some(v) => {
            return Err(cx.bad(
                "plant.solver_iterations",
                &v,
                "must be an integer from 1 to 64",
            ));
        }
    };
    let construction = e
        .choice(
            "construction",
            |s| match s {
                "body-locked" => Some(Construction::BodyLocked),
                "joint-locked" => Some(Construction::JointLocked),
                _ => None,
            },
            &["body-locked", "joint-locked"],
        )?
        .map(Spanned::into_inner)
        .unwrap_or_default();
    let init_v = e.f64("initial_position_m")?;
    let initial_position_m = cx.opt(
        "plant.initial_position_m",
        &init_v,
        0.0,
        |x| x >= slider.lower_m && x <= slider.upper_m,
        "must lie within the URDF joint limits",
    )?;
    let effort_v = e.f64("effort_limit_n")?;
    let urdf_effort = slider.effort_limit_n;
    let effort_limit_n = cx.opt(
        "plant.effort_limit_n",
        &effort_v,
        urdf_effort,
        |x| x > 0.0 && x <= urdf_effort,
        &format!(
            "the actuator's force limit may only be lowered: > 0 N and at most the URDF's \
             <limit effort> ({urdf_effort} N)"
        ),
    )?;
    slider.effort_limit_n = effort_limit_n;
    let mut allowed = PLANT_KEYS.to_vec();
    allowed.extend(params.iter().map(|p| p.key));
    e.finish(
        &allowed,
        &format!("the URDF, friction, solver and the parameters of kind \"{kind}\""),
    )?;
    // The engine takes the carriage's mass (and inertia, scaled alike) from the description.
    let m = model.slider().mass_kg();
    let s = m / slider.mass_kg;
    slider.mass_kg = m;
    slider.inertia = slider.inertia.map(|v| v * s);
    if let Some(c) = model.get("damping_ns_m") {
        slider.damping_ns_m = c;
    }
    Ok(PlantSetup {
        slider,
        model,
        construction,
        coulomb_n,
        friction_source,
        solver_iterations,
        initial_position_m,
    })
}

/// Where the plant differs from the nominal model in kind, not degree: a parameter one of
/// them has and the other not (the URDF has no spring while the nominal model has one), or one
/// more than twice the other.
fn mismatches(plant: &ModelSpec, nominal: &ModelSpec) -> Vec<String> {
    let mut out = Vec::new();
    for ((p, v), n) in plant
        .params()
        .iter()
        .zip(plant.values())
        .zip(nominal.values())
    {
        let differs =
            (v == 0.0) != (n == 0.0) || (v != 0.0 && n != 0.0 && (v / n > 2.0 || n / v > 2.0));
        if differs {
            out.push(format!(
                "the plant's {} ({}) is {v} but the nominal model's is {n}: the controllers will \
                 see the difference as a disturbance",
                p.what, p.key
            ));
        }
    }
    out
}

/// `[[controller]]` tables: the kind, its own keys, and a build for the nominal model.
fn controllers(
    cx: &Ctx<'_>,
    tables: Spanned<Vec<Spanned<RawTable>>>,
    nominal: &ModelSpec,
) -> Result<Vec<ControllerSpec>, ScenarioError> {
    let line = cx.line(tables.span());
    let tables = tables.into_inner();
    if tables.is_empty() || tables.len() > MAX_CONTROLLERS {
        return Err(cx.err(
            line,
            "controller",
            format!("{} entries", tables.len()),
            format!("give 1 to {MAX_CONTROLLERS} [[controller]] tables"),
        ));
    }
    let zeros = [0.0; MAX_STATE];
    let g2 = nominal
        .slider()
        .disturbance_gain(&zeros[..nominal.slider().state_dim()]);
    let mut out: Vec<ControllerSpec> = Vec::new();
    for (idx, table) in tables.into_iter().enumerate() {
        let mut e = Entries::new(cx, format!("controller[{idx}]"), table);
        let key = |k: &str| format!("controller[{idx}].{k}");
        let names: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
        let kind_v = e
            .choice("kind", ControllerKind::from_name, &names)?
            .ok_or_else(|| {
                cx.err(
                    e.line,
                    &key("kind"),
                    "missing",
                    format!("every controller needs a kind: one of {}", quoted(&names)),
                )
            })?;
        let kind = *kind_v.get_ref();
        let defaults = ControllerSpec::with_defaults(kind);
        let order = match e.i64("order")? {
            None => defaults.order,
            Some(v)
                if (0..=crate::control::gains::MAX_CONTROL_ORDER as i64).contains(v.get_ref()) =>
            {
                *v.get_ref() as usize
            }
            Some(v) => {
                return Err(cx.bad(
                    &key("order"),
                    &v,
                    format!(
                        "the control order r must be an integer from 0 to {}",
                        crate::control::gains::MAX_CONTROL_ORDER
                    ),
                ));
            }
        };
        let hv = e.f64("horizon_s")?;
        let horizon_s = cx.opt(
            &key("horizon_s"),
            &hv,
            defaults.horizon_s,
            |x| x > 0.0,
            "the predictive time T must be > 0 s",
        )?;
        let label_v = e.string("label")?;
        let label_line = label_v
            .as_ref()
            .map(|l| cx.line(l.span()))
            .unwrap_or(cx.line(kind_v.span()));
        let label = label_v
            .map(Spanned::into_inner)
            .unwrap_or_else(|| kind.name().to_owned());
        if label.is_empty()
            || label.len() > 64
            || !label
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
        {
            return Err(cx.err(
                label_line,
                &key("label"),
                format!("{label:?}"),
                "1 to 64 letters, digits, '-' and '_' (it is an entity path part)",
            ));
        }
        if out.iter().any(|o| o.label == label) {
            return Err(cx.err(
                label_line,
                &key("label"),
                format!("{label:?}"),
                "each controller needs a distinct label (set `label` to tell two of one kind apart)",
            ));
        }
        // Keys of other kinds are named as such before the generic unknown-key check.
        for (k, others) in [("kp", "pid"), ("ki", "pid"), ("kd", "pid")] {
            if kind != ControllerKind::Pid
                && let Some(v) = e.map.get(k)
            {
                return Err(cx.err(
                    cx.line(v.span()),
                    &key(k),
                    "given",
                    format!("kp, ki, kd are for kind = \"{others}\", not \"{kind}\""),
                ));
            }
        }
        let p0_allowed = format!(
            "p0 must be non-zero with the sign of G2 = {g2} (Lemma 1: the estimate converges \
             at the rate p0·G2 > 0), e.g. 20"
        );
        let p0 = |e: &mut Entries<'_>| -> Result<f64, ScenarioError> {
            let v = e.f64("p0")?;
            cx.opt(
                &key("p0"),
                &v,
                defaults.law.p0().unwrap_or(20.0),
                |x| x * g2.signum() > 0.0,
                &p0_allowed,
            )
        };
        let start = |e: &mut Entries<'_>, default: Start| -> Result<Start, ScenarioError> {
            Ok(e.choice(
                "start",
                |s| match s {
                    "bumpless" => Some(Start::Bumpless),
                    "paper" => Some(Start::Paper),
                    _ => None,
                },
                &["bumpless", "paper"],
            )?
            .map(Spanned::into_inner)
            .unwrap_or(default))
        };
        let law = match defaults.law {
            Law::Ngpc { .. } => {
                let v = e.f64("disturbance_n")?;
                Law::Ngpc {
                    disturbance_n: cx.opt(
                        &key("disturbance_n"),
                        &v,
                        0.0,
                        |_| true,
                        "any finite force in N",
                    )?,
                }
            }
            Law::NgpcObserver { start: s0, .. } => Law::NgpcObserver {
                p0: p0(&mut e)?,
                start: start(&mut e, s0)?,
            },
            Law::NgpcIntegral { start: s0, .. } => Law::NgpcIntegral {
                p0: p0(&mut e)?,
                start: start(&mut e, s0)?,
            },
            Law::PiPredictive { start: s0, .. } => Law::PiPredictive {
                p0: p0(&mut e)?,
                start: start(&mut e, s0)?,
            },
            Law::PidPredictive { start: s0, .. } => Law::PidPredictive {
                p0: p0(&mut e)?,
                start: start(&mut e, s0)?,
            },
            Law::Pid { .. } => {
                let p0 = p0(&mut e)?;
                let (kp, ki, kd) = (e.f64("kp")?, e.f64("ki")?, e.f64("kd")?);
                let gains = match (&kp, &ki, &kd) {
                    (None, None, None) => None,
                    (Some(kp), Some(ki), Some(kd)) => Some(PidGains {
                        kp: cx.num(&key("kp"), kp, |_| true, "finite")?,
                        ki: cx.num(&key("ki"), ki, |_| true, "finite")?,
                        kd: cx.num(&key("kd"), kd, |_| true, "finite")?,
                    }),
                    _ => {
                        let span = kp
                            .as_ref()
                            .or(ki.as_ref())
                            .or(kd.as_ref())
                            .map(|v| v.span())
                            .expect("one is given");
                        return Err(cx.err(
                            cx.line(span),
                            &key("kp/ki/kd"),
                            "partly given",
                            "give all three of kp, ki, kd, or none (pole-matched tuning)",
                        ));
                    }
                };
                Law::Pid { p0, gains }
            }
        };
        // Anti-windup: for the integral forms only.
        if !kind.is_integral_form()
            && let Some(v) = e.map.get("anti_windup").or(e.map.get("tracking_time_s"))
        {
            return Err(cx.err(
                cx.line(v.span()),
                &key("anti_windup"),
                "given",
                format!(
                    "anti-windup is for the integral forms (ngpc-integral, pi-predictive, \
                     pid-predictive, pid); \"{kind}\" {}",
                    if kind == ControllerKind::NgpcObserver {
                        "is driven by the applied u and needs none"
                    } else {
                        "has no integral"
                    }
                ),
            ));
        }
        let aw_v = e.choice(
            "anti_windup",
            |s| AntiWindup::NAMES.contains(&s).then_some(s.to_owned()),
            &AntiWindup::NAMES,
        )?;
        let tt_v = e.f64("tracking_time_s")?;
        let period = cx.period_s;
        let anti_windup = match aw_v.as_ref().map(|v| v.get_ref().as_str()) {
            Some("back-calculation") => AntiWindup::BackCalculation {
                tracking_time_s: cx.opt(
                    &key("tracking_time_s"),
                    &tt_v,
                    (0.1 * horizon_s).max(period),
                    |x| x >= period,
                    &format!(
                        "the tracking time T_t must be at least the control period ({period} s) \
                         for the sampled back-calculation to be stable (default 0.1·horizon_s)"
                    ),
                )?,
            },
            other => {
                if let Some(v) = &tt_v {
                    return Err(cx.bad(
                        &key("tracking_time_s"),
                        v,
                        "tracking_time_s is the back-calculation's: set anti_windup = \"back-calculation\"".to_owned(),
                    ));
                }
                match other {
                    Some("conditional") => AntiWindup::Conditional,
                    _ => AntiWindup::None,
                }
            }
        };
        e.finish(
            crate::control::scenario_keys(kind),
            &format!("the keys of kind \"{kind}\""),
        )?;
        let spec = ControllerSpec {
            label,
            order,
            horizon_s,
            law,
            anti_windup,
        };
        // Build it once now, so gain and model errors surface here with the key.
        if let Err(err) = build_controller(&spec, nominal) {
            return Err(cx.err(
                cx.line(kind_v.span()),
                &key("kind"),
                format!("\"{kind}\""),
                format!("for the nominal model \"{}\": {err}", nominal.kind()),
            ));
        }
        out.push(spec);
    }
    Ok(out)
}

/// `[reference]`, for the model's output (keys in m for a position, m/s for a velocity), with
/// the keys of its kind only.
fn reference(
    cx: &Ctx<'_>,
    table: Spanned<RawTable>,
    output: SliderOutput,
) -> Result<Reference, ScenarioError> {
    let mut e = Entries::new(cx, "reference", table);
    let kinds = ["step", "smooth-step", "sine"];
    let kind_v = e
        .choice("kind", |s| kinds.iter().find(|k| **k == s).copied(), &kinds)?
        .ok_or_else(|| {
            cx.err(
                e.line,
                "reference.kind",
                "missing",
                format!("the reference needs a kind: one of {}", quoted(&kinds)),
            )
        })?;
    let kind = *kind_v.get_ref();
    let (amp, init, other_amp, other_init) = match output {
        SliderOutput::Position => ("amplitude_m", "initial_m", "amplitude_m_s", "initial_m_s"),
        SliderOutput::Velocity => ("amplitude_m_s", "initial_m_s", "amplitude_m", "initial_m"),
    };
    let unit = output.unit();
    for k in [other_amp, other_init] {
        if let Some(v) = e.map.get(k) {
            return Err(cx.err(
                cx.line(v.span()),
                &e.key(k),
                v.get_ref().to_string(),
                format!(
                    "the model's output is the {} in {unit}: write {amp} and {init}",
                    output.name()
                ),
            ));
        }
    }
    let limit = 1.0;
    let within = format!("within ±{limit} {unit}");
    let amp_v = e.f64(amp)?;
    let amplitude = match &amp_v {
        Some(v) => cx.num(
            &e.key(amp),
            v,
            |x| x.abs() <= limit,
            &format!("the amplitude must be {within}"),
        )?,
        None => {
            return Err(cx.err(
                cx.line(kind_v.span()),
                &e.key(amp),
                "missing",
                format!("the reference needs its amplitude in {unit}"),
            ));
        }
    };
    let init_v = e.f64(init)?;
    let initial = cx.opt(&e.key(init), &init_v, 0.0, |x| x.abs() <= limit, &within)?;
    let mut keys = vec!["kind", amp, init];
    let reference = match kind {
        "step" => {
            keys.push("time_s");
            let t = e.f64("time_s")?;
            Reference::Step {
                amplitude,
                time_s: cx.opt(
                    "reference.time_s",
                    &t,
                    0.0,
                    |x| x >= 0.0,
                    "the step time must be >= 0 s",
                )?,
                initial,
            }
        }
        "smooth-step" => {
            keys.extend(["time_s", "duration_s"]);
            let t = e.f64("time_s")?;
            let d = e.f64("duration_s")?;
            Reference::SmoothStep {
                amplitude,
                start_s: cx.opt(
                    "reference.time_s",
                    &t,
                    0.0,
                    |x| x >= 0.0,
                    "the start time must be >= 0 s",
                )?,
                duration_s: match &d {
                    Some(v) => cx.num(
                        "reference.duration_s",
                        v,
                        |x| x > 0.0,
                        "the transition must last > 0 s",
                    )?,
                    None => {
                        return Err(cx.err(
                            cx.line(kind_v.span()),
                            "reference.duration_s",
                            "missing",
                            "a smooth-step needs duration_s > 0",
                        ));
                    }
                },
                initial,
            }
        }
        _ => {
            keys.extend(["frequency_hz", "phase_rad"]);
            let f = e.f64("frequency_hz")?;
            let ph = e.f64("phase_rad")?;
            Reference::Sine {
                amplitude,
                frequency_hz: cx.opt(
                    "reference.frequency_hz",
                    &f,
                    1.0,
                    |x| x >= 0.0,
                    "the frequency must be >= 0 Hz",
                )?,
                phase_rad: cx.opt("reference.phase_rad", &ph, 0.0, |_| true, "finite")?,
                offset: initial,
            }
        }
    };
    e.finish(&keys, &format!("the keys of a \"{kind}\" reference"))?;
    Ok(reference)
}

fn noise(cx: &Ctx<'_>, n: Option<&RawNoise>) -> Result<NoiseSpec, ScenarioError> {
    let Some(n) = n else {
        return Ok(NoiseSpec::default());
    };
    let nonneg = |x: f64| x >= 0.0;
    Ok(NoiseSpec {
        position_std_m: cx.opt(
            "noise.position_std_m",
            &n.position_std_m,
            0.0,
            nonneg,
            "a standard deviation >= 0 m",
        )?,
        velocity_std_m_s: cx.opt(
            "noise.velocity_std_m_s",
            &n.velocity_std_m_s,
            0.0,
            nonneg,
            "a standard deviation >= 0 m/s",
        )?,
    })
}

/// `[sensor]`, with the `[noise]` already read: the encoder, the velocity's source, the
/// biases and the delay.
fn sensor(
    cx: &Ctx<'_>,
    table: Option<Spanned<RawTable>>,
    noise: NoiseSpec,
    noise_line: Option<usize>,
) -> Result<SensorSpec, ScenarioError> {
    let mut spec = SensorSpec {
        position_std_m: noise.position_std_m,
        velocity_std_m_s: noise.velocity_std_m_s,
        ..Default::default()
    };
    let Some(table) = table else {
        return Ok(spec);
    };
    let mut e = Entries::new(cx, "sensor", table);
    let counts = e.f64("counts_per_m")?;
    if let Some(c) = &counts {
        spec.counts_per_m = Some(cx.num(
            "sensor.counts_per_m",
            c,
            |x| x > 0.0 && x <= 1e12,
            "the encoder resolution in counts per m, > 0 (e.g. 1e5 for 10 µm counts)",
        )?);
    }
    let bias = e.f64("position_bias_m")?;
    spec.position_bias_m = cx.opt(
        "sensor.position_bias_m",
        &bias,
        0.0,
        |x| x.abs() <= 1.0,
        "a constant offset in m, |bias| <= 1",
    )?;
    let vbias = e.f64("velocity_bias_m_s")?;
    let source = e.choice(
        "velocity",
        |s| match s {
            "measured" | "backward-difference" | "filtered-difference" => Some(s.to_owned()),
            _ => None,
        },
        &["measured", "backward-difference", "filtered-difference"],
    )?;
    let cutoff = e.f64("velocity_cutoff_hz")?;
    let period = cx.period_s;
    let nyquist = 0.5 / period;
    spec.velocity = match source.as_ref().map(|s| s.get_ref().as_str()) {
        Some("filtered-difference") => {
            let c = cutoff.as_ref().ok_or_else(|| {
                cx.err(
                    e.line,
                    "sensor.velocity_cutoff_hz",
                    "missing",
                    "a filtered difference needs its cut-off frequency in Hz",
                )
            })?;
            VelocitySource::FilteredDifference {
                cutoff_hz: cx.num(
                    "sensor.velocity_cutoff_hz",
                    c,
                    |x| x > 0.0 && x <= nyquist,
                    &format!(
                        "the cut-off must be > 0 Hz and at most half the control rate ({nyquist} Hz)"
                    ),
                )?,
            }
        }
        other => {
            if let Some(c) = &cutoff {
                return Err(cx.bad(
                    "sensor.velocity_cutoff_hz",
                    c,
                    "the cut-off is the filtered difference's: set velocity = \"filtered-difference\"".to_owned(),
                ));
            }
            match other {
                Some("backward-difference") => VelocitySource::BackwardDifference,
                _ => VelocitySource::Measured,
            }
        }
    };
    if spec.velocity != VelocitySource::Measured {
        if let Some(v) = &vbias {
            return Err(cx.bad(
                "sensor.velocity_bias_m_s",
                v,
                "a velocity bias is for a measured velocity; an estimated one carries the position's".to_owned(),
            ));
        }
        if spec.velocity_std_m_s != 0.0 {
            return Err(cx.err(
                noise_line.unwrap_or(e.line),
                "noise.velocity_std_m_s",
                spec.velocity_std_m_s.to_string(),
                "velocity noise is for a measured velocity; an estimated one carries the position's noise",
            ));
        }
    }
    spec.velocity_bias_m_s = cx.opt(
        "sensor.velocity_bias_m_s",
        &vbias,
        0.0,
        |x| x.abs() <= 10.0,
        "a constant offset in m/s, |bias| <= 10",
    )?;
    spec.delay_ticks = match e.i64("delay_ticks")? {
        None => 0,
        Some(v) if (0..=10_000).contains(v.get_ref()) => *v.get_ref() as u32,
        Some(v) => {
            return Err(cx.bad(
                "sensor.delay_ticks",
                &v,
                "the delay in whole control ticks, an integer from 0 to 10000",
            ));
        }
    };
    e.finish(
        &[
            "counts_per_m",
            "position_bias_m",
            "velocity",
            "velocity_cutoff_hz",
            "velocity_bias_m_s",
            "delay_ticks",
        ],
        "the sensor; its noise is in [noise]",
    )?;
    Ok(spec)
}

/// The keys of each kind of `[[load]]`.
const LOAD_KINDS: &[(&str, &[&str])] = &[
    ("step", &["kind", "time_s", "force_n"]),
    ("ramp", &["kind", "start_s", "end_s", "force_n"]),
    (
        "sine",
        &[
            "kind",
            "amplitude_n",
            "frequency_hz",
            "phase_rad",
            "start_s",
        ],
    ),
    ("table", &["kind", "time_s", "force_n"]),
];

/// The largest load force a scenario may give, in N.
const MAX_LOAD_N: f64 = 1e6;

/// The `[[load]]` entries.
fn loads(
    cx: &Ctx<'_>,
    tables: Vec<Spanned<RawTable>>,
    duration_s: f64,
) -> Result<LoadProfile, ScenarioError> {
    if tables.len() > 64 {
        return Err(cx.err(
            cx.line(tables[64].span()),
            "load",
            format!("{} entries", tables.len()),
            "at most 64 [[load]] entries",
        ));
    }
    let names: Vec<&str> = LOAD_KINDS.iter().map(|k| k.0).collect();
    let force_ok = |x: f64| x.abs() <= MAX_LOAD_N;
    let force_allowed = format!("a force in N along the axis, |F| <= {MAX_LOAD_N}");
    let time_allowed = format!("a time in s, 0 to the duration ({duration_s} s)");
    let time_ok = |x: f64| (0.0..=duration_s).contains(&x);
    let mut parts = Vec::new();
    for (i, table) in tables.into_iter().enumerate() {
        let mut e = Entries::new(cx, format!("load[{i}]"), table);
        let key = |k: &str| format!("load[{i}].{k}");
        let kind = e
            .choice("kind", |s| names.contains(&s).then(|| s.to_owned()), &names)?
            .ok_or_else(|| {
                cx.err(
                    e.line,
                    &key("kind"),
                    "missing",
                    format!("every load needs a kind: one of {}", quoted(&names)),
                )
            })?
            .into_inner();
        let need = |e: &mut Entries<'_>, k: &str| -> Result<Spanned<f64>, ScenarioError> {
            e.f64(k)?.ok_or_else(|| {
                cx.err(
                    e.line,
                    &key(k),
                    "missing",
                    format!("a \"{kind}\" load needs `{k}`"),
                )
            })
        };
        let load = match kind.as_str() {
            "step" => {
                let t = need(&mut e, "time_s")?;
                let f = need(&mut e, "force_n")?;
                Load::Step {
                    time_s: cx.num(&key("time_s"), &t, time_ok, &time_allowed)?,
                    force_n: cx.num(&key("force_n"), &f, force_ok, &force_allowed)?,
                }
            }
            "ramp" => {
                let (a, b) = (need(&mut e, "start_s")?, need(&mut e, "end_s")?);
                let f = need(&mut e, "force_n")?;
                let start_s = cx.num(&key("start_s"), &a, time_ok, &time_allowed)?;
                Load::Ramp {
                    start_s,
                    end_s: cx.num(
                        &key("end_s"),
                        &b,
                        |x| x > start_s,
                        &format!("the ramp's end must come after its start ({start_s} s)"),
                    )?,
                    force_n: cx.num(&key("force_n"), &f, force_ok, &force_allowed)?,
                }
            }
            "sine" => {
                let a = need(&mut e, "amplitude_n")?;
                let fr = need(&mut e, "frequency_hz")?;
                let ph = e.f64("phase_rad")?;
                let st = e.f64("start_s")?;
                Load::Sine {
                    amplitude_n: cx.num(&key("amplitude_n"), &a, force_ok, &force_allowed)?,
                    frequency_hz: cx.num(
                        &key("frequency_hz"),
                        &fr,
                        |x| x > 0.0 && x <= 1e6,
                        "a frequency in Hz, > 0",
                    )?,
                    phase_rad: cx.opt(&key("phase_rad"), &ph, 0.0, |_| true, "a phase in rad")?,
                    start_s: cx.opt(&key("start_s"), &st, 0.0, time_ok, &time_allowed)?,
                }
            }
            _ => {
                let list =
                    |e: &mut Entries<'_>, k: &str| -> Result<(usize, Vec<f64>), ScenarioError> {
                        let v = e.map.remove(k).ok_or_else(|| {
                            cx.err(
                                e.line,
                                &key(k),
                                "missing",
                                format!("a \"table\" load needs `{k}` = [ ... ]"),
                            )
                        })?;
                        let line = cx.line(v.span());
                        let xs: Option<Vec<f64>> = v.get_ref().as_array().and_then(|a| {
                            a.iter()
                                .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
                                .collect()
                        });
                        match xs {
                            Some(xs) if !xs.is_empty() && xs.len() <= 100_000 => Ok((line, xs)),
                            _ => Err(cx.err(
                                line,
                                &key(k),
                                v.get_ref().type_str(),
                                "an array of 1 to 100000 numbers",
                            )),
                        }
                    };
                let (tl, times) = list(&mut e, "time_s")?;
                let (fl, forces) = list(&mut e, "force_n")?;
                if times.len() != forces.len() {
                    return Err(cx.err(
                        fl,
                        &key("force_n"),
                        format!("{} values", forces.len()),
                        format!("one force per time: time_s has {}", times.len()),
                    ));
                }
                if let Some(w) = times
                    .windows(2)
                    .position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
                {
                    return Err(cx.err(
                        tl,
                        &key("time_s"),
                        format!("{} then {}", times[w], times[w + 1]),
                        "the times must increase",
                    ));
                }
                if let Some(t) = times.iter().find(|t| !(t.is_finite() && time_ok(**t))) {
                    return Err(cx.err(tl, &key("time_s"), t.to_string(), &time_allowed));
                }
                if let Some(f) = forces.iter().find(|f| !(f.is_finite() && force_ok(**f))) {
                    return Err(cx.err(fl, &key("force_n"), f.to_string(), &force_allowed));
                }
                Load::Table {
                    times_s: times,
                    forces_n: forces,
                }
            }
        };
        let allowed = LOAD_KINDS
            .iter()
            .find(|k| k.0 == kind)
            .map(|k| k.1)
            .unwrap_or_default();
        e.finish(allowed, &format!("the keys of a \"{kind}\" load"))?;
        parts.push(load);
    }
    Ok(LoadProfile { parts })
}
