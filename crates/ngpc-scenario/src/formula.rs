//! `[model] kind = "formula"`: a model written as formulas in the scenario file, read with every
//! error located (file, line, the formula, its column, what is allowed), its relative degrees
//! found at sampled states (the paper's design Step 1), `[plant] params` giving the true
//! plant's own parameter values.
//!
//! The states sampled: the initial state x0 (`initial`, zeros by default); x0 with each state
//! moved by ±10 % of its value (±0.001 where it is 0); and, when the output is a state and
//! `[reference]` gives `initial_*` / `amplitude_*` levels, that state at five points across the
//! levels' range (the others at x0).

use std::collections::BTreeMap;
use std::path::Path;

use ngpc_core::ad::{Degree, relative_degree};
use ngpc_core::formula::{FormulaError, FormulaModel, FormulaText, Where};
use toml::Spanned;

use super::error::ScenarioError;
use ngpc_core::model::{ControlAffineModel, MAX_STATE};
use ngpc_sim::control::zero_dynamics::{Zeros, check_zeros};
use ngpc_sim::input::{Num, named_state};
use ngpc_sim::naming::{ModelNames, Naming};

/// What `[model] kind = "formula"` describes, checked.
#[derive(Clone, Debug)]
pub struct FormulaSetup {
    /// The nominal model (the controllers'), its relative degree set.
    pub nominal: FormulaModel,
    /// The true plant's model: the nominal one with `[plant] params`.
    pub true_model: FormulaModel,
    /// The initial state.
    pub initial: Vec<f64>,
    /// Units by state name, and of the input (`u`) and the disturbance (`d`) where no state
    /// has that name (as given; none by default).
    pub units: BTreeMap<String, String>,
    /// ρ, the input's relative degree.
    pub rho: usize,
    /// ρ_d, the disturbance's (`None`: it never reaches the output).
    pub disturbance_rho: Option<usize>,
    /// The states the relative degrees were checked at.
    pub samples: Vec<Vec<f64>>,
    /// What the user should know (internal dynamics, a disturbance the observer cannot remove).
    pub warnings: Vec<String>,
    /// The zero dynamics at the operating point, where n > ρ and they could be found.
    pub zeros: Option<Zeros>,
    /// The refusal of a model whose zero dynamics are unstable, told at `[model] h`, for the
    /// scenario to raise when a controller of the paper's family would invert it (the linear
    /// PID does not, and gets a warning).
    pub unstable_zeros: Option<ScenarioError>,
    /// The line of `[model] h` in the file (for a refusal that blames the output).
    pub h_line: usize,
}

type Strings = Spanned<Vec<Spanned<String>>>;
type Numbers = Spanned<BTreeMap<String, Spanned<f64>>>;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFormula {
    #[allow(dead_code)]
    kind: Spanned<String>,
    states: Strings,
    #[serde(default)]
    params: Option<Numbers>,
    f: Strings,
    g: Strings,
    h: Spanned<String>,
    #[serde(default)]
    disturbance: Option<Strings>,
    #[serde(default)]
    initial: Option<Spanned<Vec<Spanned<f64>>>>,
    #[serde(default)]
    units: Option<Spanned<BTreeMap<String, Spanned<String>>>>,
    #[serde(default)]
    slider: Option<Spanned<RawSlider>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSlider {
    position: Spanned<String>,
    velocity: Spanned<String>,
    mass: Spanned<String>,
    force: Spanned<String>,
}

#[derive(serde::Deserialize)]
struct RawPlant {
    #[serde(default)]
    params: Option<Numbers>,
}

#[derive(serde::Deserialize)]
struct RawDoc {
    model: Spanned<RawFormula>,
    #[serde(default)]
    plant: Option<RawPlant>,
    #[serde(default)]
    reference: Option<toml::Table>,
}

/// The formula reader reads in the scenario reader's context (file, text, lines).
use super::read::Ctx as Cx;

fn texts(v: &Strings) -> Vec<String> {
    v.get_ref().iter().map(|s| s.get_ref().clone()).collect()
}

/// A formula error at its key's line, the formula quoted, its column named.
fn locate(cx: &Cx<'_>, raw: &RawFormula, e: FormulaError) -> ScenarioError {
    let elem = |v: &Strings, i: usize| v.get_ref().get(i).map_or(v.span(), |s| s.span());
    let (key, span) = match &e.at {
        Where::State(i) => (format!("model.states[{i}]"), elem(&raw.states, *i)),
        Where::Param(p) => (
            format!("model.params.{p}"),
            raw.params.as_ref().map_or(raw.states.span(), |t| {
                t.get_ref().get(p).map_or(t.span(), |v| v.span())
            }),
        ),
        Where::Entry(k, i) => {
            let v = match *k {
                "f" => &raw.f,
                "g" => &raw.g,
                _ => raw.disturbance.as_ref().unwrap_or(&raw.g),
            };
            (format!("model.{k}[{i}]"), elem(v, *i))
        }
        Where::Output => ("model.h".to_owned(), raw.h.span()),
        Where::Slider(k) => {
            let span = raw.slider.as_ref().map_or(raw.h.span(), |sl| {
                let s = sl.get_ref();
                match *k {
                    "position" => s.position.span(),
                    "velocity" => s.velocity.span(),
                    "mass" => s.mass.span(),
                    _ => s.force.span(),
                }
            });
            (format!("model.slider.{k}"), span)
        }
        Where::Key(k) => {
            let span = match *k {
                "f" => raw.f.span(),
                "g" => raw.g.span(),
                "disturbance" => raw.disturbance.as_ref().map_or(raw.g.span(), |d| d.span()),
                _ => raw.states.span(),
            };
            (format!("model.{k}"), span)
        }
    };
    // A long formula is echoed as a window around its column (the column counts in the whole).
    let value = e.text.as_ref().map_or_else(
        || "…".to_owned(),
        |t| toml::Value::String(ngpc_sim::input::window(t, e.column)).to_string(),
    );
    let allowed = match e.column {
        Some(c) => format!("column {c}: {}", e.message),
        None => e.message,
    };
    cx.err_at(span, &key, value, allowed)
}

/// The states the relative degrees are checked at (see the module's documentation).
fn samples(
    x0: &[f64],
    output_state: Option<usize>,
    reference: Option<&toml::Table>,
) -> Vec<Vec<f64>> {
    let mut out = vec![x0.to_vec()];
    for i in 0..x0.len() {
        let d = if x0[i] == 0.0 {
            0.001
        } else {
            0.1 * x0[i].abs()
        };
        for s in [-1.0, 1.0] {
            let mut x = x0.to_vec();
            x[i] += s * d;
            out.push(x);
        }
    }
    if let (Some(j), Some(r)) = (output_state, reference) {
        let level = |prefix: &str| {
            r.iter()
                .find(|(k, _)| k.starts_with(prefix))
                .and_then(|(_, v)| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
        };
        let from = level("initial_").unwrap_or(x0[j]);
        let to = from + level("amplitude_").unwrap_or(0.0);
        if to != from && from.is_finite() && to.is_finite() {
            for k in 0..5 {
                let mut x = x0.to_vec();
                x[j] = from + (to - from) * k as f64 / 4.0;
                out.push(x);
            }
        }
    }
    out
}

/// The output state's range `(from, to)` the reference spans (`initial_*`, `amplitude_*`; a
/// sine's both ways about its initial value), if the output is a state.
fn levels(
    output_state: Option<usize>,
    x0: &[f64],
    reference: Option<&toml::Table>,
) -> Option<(usize, f64, f64)> {
    let (j, r) = (output_state?, reference?);
    let level = |prefix: &str| {
        r.iter()
            .find(|(k, _)| k.starts_with(prefix))
            .and_then(|(_, v)| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
    };
    let initial = level("initial_").unwrap_or(x0[j]);
    let amplitude = level("amplitude_").unwrap_or(0.0);
    // A sine swings both ways about its initial value; a step goes from it to the sum.
    let (from, to) = match r.get("kind").and_then(|k| k.as_str()) {
        Some("sine") => (initial - amplitude.abs(), initial + amplitude.abs()),
        _ => (initial, initial + amplitude),
    };
    (from.is_finite() && to.is_finite()).then_some((j, from, to))
}

/// Points per segment of [`check_gain_along`]'s scan.
const GAIN_SCAN_POINTS: usize = 1024;

/// G1 = L_g L_f^{ρ−1} h keeps one sign along the way the run goes: from the initial state to the
/// reference's first level, then to its last (the output state moved, the others at x0), scanned
/// at [`GAIN_SCAN_POINTS`] points a segment and bisected where the sign changes. A model whose
/// G1 vanishes between two states it meets has no relative degree there (assumption A2), and
/// every law of the paper divides by G1.
fn check_gain_along(
    cx: &Cx<'_>,
    raw: &RawFormula,
    m: &FormulaModel,
    x0: &[f64],
    span: Option<(usize, f64, f64)>,
    names: &[String],
) -> Result<(), ScenarioError> {
    let Some((j, from, to)) = span else {
        return Ok(());
    };
    let at = |v: f64| {
        let mut x = x0.to_vec();
        x[j] = v;
        x
    };
    let g1 = |v: f64| m.input_gain(&at(v));
    let describe = |x: &[f64]| named_state(names, x);
    for (a, b) in [(x0[j], from), (from, to)] {
        if a == b {
            continue;
        }
        let mut prev = (a, g1(a));
        for k in 1..=GAIN_SCAN_POINTS {
            let v = a + (b - a) * k as f64 / GAIN_SCAN_POINTS as f64;
            let g = g1(v);
            let bad_here = !(g.is_finite() && g != 0.0);
            if bad_here || g.signum() != prev.1.signum() {
                // Bisect between the last good point and this one.
                let (mut lo, mut hi) = (prev.0, v);
                let s0 = prev.1.signum();
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if mid == lo || mid == hi {
                        break;
                    }
                    let gm = g1(mid);
                    if gm.is_finite() && gm != 0.0 && gm.signum() == s0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let x = at(hi);
                let text = raw.g.get_ref().iter().map(|g| g.get_ref().clone());
                let value = toml::Value::Array(text.map(toml::Value::String).collect());
                return Err(cx.err_at(
                    raw.g.span(),
                    "model.g",
                    value.to_string(),
                    format!(
                        "the input gain G1 = L_g L_f^(rho-1) h is {} at the state ({}) but {} at \
                         ({}), on the way from the initial state ({}) to the reference's level \
                         {}: G1 {} near ({}), where the input stops reaching the output \
                         (assumption A2) and every law of the paper divides by it; keep the \
                         states the run meets on one side of it",
                        Num(prev.1),
                        describe(&at(prev.0)),
                        Num(g),
                        describe(&at(v)),
                        describe(x0),
                        Num(b),
                        if g.is_finite() && g != 0.0 {
                            "changes sign"
                        } else {
                            "vanishes or is not finite"
                        },
                        describe(&x),
                    ),
                ));
            }
            prev = (v, g);
        }
    }
    Ok(())
}

/// The zero dynamics at the operating point (the output at the reference's last level, else at
/// the initial state's), for a model with n > ρ: the zeros, the warning to print and the
/// refusal to raise when they are unstable.
fn zero_dynamics(
    cx: &Cx<'_>,
    raw: &RawFormula,
    m: &FormulaModel,
    x0: &[f64],
    output_state: Option<usize>,
    span: Option<(usize, f64, f64)>,
    names: &[String],
) -> (Option<Zeros>, Option<String>, Option<ScenarioError>) {
    let mut guess = x0.to_vec();
    let output = match (span, output_state) {
        (Some((j, _, to)), _) => {
            guess[j] = to;
            to
        }
        _ => m.output_of(x0),
    };
    let Some(r) = check_zeros(m, &guess, output, names) else {
        return (None, None, None);
    };
    let refusal = r.refusal.map(|why| {
        cx.err_at(
            raw.h.span(),
            "model.h",
            toml::Value::String(raw.h.get_ref().clone()).to_string(),
            why,
        )
    });
    (r.zeros, r.warning, refusal)
}

/// What a relative degree that cannot be used says.
fn degree_error(
    cx: &Cx<'_>,
    raw: &RawFormula,
    which: &str,
    d: &Degree,
    names: &[String],
) -> ScenarioError {
    let allowed = match d {
        Degree::Differs {
            state,
            first,
            here,
            value,
            order,
        } => {
            let at = named_state(names, state);
            let deg = |r: &Option<usize>| r.map_or("none".to_owned(), |r| r.to_string());
            let field = if which == "input's" { "g" } else { "p" };
            if !value.is_finite() {
                format!(
                    "L_{field} L_f^{order} h is not finite at ({}): a formula's derivative is \
                     not finite there (a square root at 0, a division by 0, …); write the model \
                     so that it is smooth over the states it meets",
                    at
                )
            } else {
                format!(
                    "the {which} relative degree is not the same at every state sampled: {} at \
                     the initial state, {} at ({}), where L_{field} L_f^{order} h = {}; a \
                     controller needs one relative degree over the states it meets",
                    deg(first),
                    deg(here),
                    at,
                    Num(*value)
                )
            }
        }
        _ => format!(
            "the input does not reach the output: L_g L_f^i h = 0 for every i below {} at every \
             state sampled; h must depend on the states g moves",
            ngpc_core::model::MAX_RELATIVE_DEGREE
        ),
    };
    cx.err_at(
        raw.h.span(),
        "model.h",
        toml::Value::String(raw.h.get_ref().clone()).to_string(),
        allowed,
    )
}

/// The formulas as written.
fn text_of(raw: &RawFormula) -> FormulaText {
    FormulaText {
        states: texts(&raw.states),
        params: raw
            .params
            .as_ref()
            .map(|t| {
                t.get_ref()
                    .iter()
                    .map(|(k, v)| (k.clone(), *v.get_ref()))
                    .collect()
            })
            .unwrap_or_default(),
        f: texts(&raw.f),
        g: texts(&raw.g),
        disturbance: raw.disturbance.as_ref().map(texts),
        h: raw.h.get_ref().clone(),
        slider: raw.slider.as_ref().map(|sl| {
            let s = sl.get_ref();
            ngpc_core::formula::SliderText {
                position: s.position.get_ref().clone(),
                velocity: s.velocity.get_ref().clone(),
                mass: s.mass.get_ref().clone(),
                force: s.force.get_ref().clone(),
            }
        }),
    }
}

/// The longest unit text, in characters.
const MAX_UNIT_CHARS: usize = 32;

/// `units`: each for a state, or for the input (`u`) and the disturbance (`d`) where no state
/// has that name; each 1 to [`MAX_UNIT_CHARS`] characters, no brackets (a CSV heading is
/// `name[unit]`) and no control, format or bidirectional control character
/// ([`ngpc_sim::input::is_hidden_control`]: a unit is printed in every table and heading).
fn units_of(
    cx: &Cx<'_>,
    raw: &RawFormula,
    states: &[String],
) -> Result<BTreeMap<String, String>, ScenarioError> {
    let mut units = BTreeMap::new();
    let Some(u) = &raw.units else {
        return Ok(units);
    };
    let mut keys: Vec<&str> = states.iter().map(String::as_str).collect();
    for k in [INPUT_UNIT, DISTURBANCE_UNIT] {
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for (k, v) in u.get_ref() {
        let text = v.get_ref();
        let bad = |allowed: String| {
            cx.err_at(
                v.span(),
                &format!("model.units.{k}"),
                // Escaped as Rust writes strings: a bidi override shows as `\u{202e}` and does
                // not turn the message around.
                format!("{:?}", ngpc_sim::input::window(text, None)),
                allowed,
            )
        };
        if !keys.contains(&k.as_str()) {
            return Err(bad(format!(
                "units are given for the states, the input `u` and the disturbance `d` (where \
                 no state has that name): {}",
                keys.join(", ")
            )));
        }
        let n = text.chars().count();
        if let Some(c) = text
            .chars()
            .find(|c| ngpc_sim::input::is_hidden_control(*c))
        {
            return Err(bad(format!(
                "character U+{:04X} is a control, format or bidirectional control character, \
                 which would print as nothing or turn the text around it; a unit is 1 to \
                 {MAX_UNIT_CHARS} printable characters without `[` or `]`",
                c as u32
            )));
        }
        if n == 0 || n > MAX_UNIT_CHARS || text.chars().any(|c| "[]".contains(c)) {
            return Err(bad(format!(
                "a unit is 1 to {MAX_UNIT_CHARS} characters, without `[`, `]` or control \
                 characters (a CSV heading is name[unit]); leave the key out for none"
            )));
        }
        units.insert(k.clone(), text.clone());
    }
    Ok(units)
}

/// The `units` key of the input's unit.
const INPUT_UNIT: &str = "u";
/// The `units` key of the disturbance's unit.
const DISTURBANCE_UNIT: &str = "d";

impl FormulaSetup {
    /// The names and units its signals carry: the states', the input's (`units.u`), the
    /// disturbance's (`units.d`, or the input's where p is g: then d is in u's units).
    pub fn names(&self) -> ModelNames {
        let states = self.nominal.states();
        let extra = |k: &str| {
            (!states.iter().any(|s| s == k))
                .then(|| self.units.get(k).cloned())
                .flatten()
        };
        let input = extra(INPUT_UNIT);
        let disturbance = extra(DISTURBANCE_UNIT).or_else(|| {
            (!self.nominal.has_own_disturbance_field())
                .then(|| input.clone().unwrap_or_else(|| "u".to_owned()))
        });
        ModelNames {
            states: states.to_vec(),
            units: states.iter().map(|s| self.units.get(s).cloned()).collect(),
            input,
            disturbance,
            slider: self.nominal.has_slider(),
        }
    }
}

/// A state whose signals would carry another signal's name (a CSV column, an entity of the
/// recording) is refused at its name.
fn check_names(cx: &Cx<'_>, raw: &RawFormula, names: ModelNames) -> Result<(), ScenarioError> {
    let Some((i, what)) = Naming::formula(names.clone()).clash() else {
        return Ok(());
    };
    let span = raw
        .states
        .get_ref()
        .get(i)
        .map_or(raw.states.span(), |s| s.span());
    Err(cx.err_at(
        span,
        &format!("model.states[{i}]"),
        toml::Value::String(names.states[i].clone()).to_string(),
        format!(
            "its signals would be {what} as well: a run logs each state under its name (the CSV \
             column `{0}`, the entity `{0}`, `measured_{0}`); call the state otherwise",
            names.states[i]
        ),
    ))
}

/// Reads `[model] kind = "formula"` of scenario `text` (read from `file`).
pub fn read_formula(text: &str, file: &Path) -> Result<FormulaSetup, ScenarioError> {
    let cx = Cx::of(file, text);
    // toml's message on one line: the line and column of its span, then what it says.
    let doc: RawDoc = toml::from_str(text).map_err(|e| ScenarioError::Syntax {
        file: file.to_owned(),
        message: match e.span() {
            Some(sp) => {
                let line = cx.line(sp.clone());
                let col = text[..sp.start.min(text.len())]
                    .rsplit('\n')
                    .next()
                    .map_or(1, |l| l.chars().count() + 1);
                format!("line {line}, column {col}: {}", e.message().trim())
            }
            None => super::error::shorten_snippet(e.to_string().trim_end()),
        },
    })?;
    let raw = doc.model.get_ref();
    let def = text_of(raw);
    let model = FormulaModel::compile(&def).map_err(|e| locate(&cx, raw, e))?;
    let n = def.states.len();
    let initial = match &raw.initial {
        Some(v) if v.get_ref().len() != n => {
            return Err(cx.err_at(
                v.span(),
                "model.initial",
                format!("{} values", v.get_ref().len()),
                format!("one value per state ({n}: {})", def.states.join(", ")),
            ));
        }
        Some(v) => v.get_ref().iter().map(|x| *x.get_ref()).collect(),
        None => vec![0.0; n],
    };
    if let Some(bad) = raw
        .initial
        .iter()
        .flat_map(|v| v.get_ref())
        .find(|x| !x.get_ref().is_finite())
    {
        return Err(cx.err_at(
            bad.span(),
            "model.initial",
            Num(*bad.get_ref()).to_string(),
            "finite numbers",
        ));
    }
    let units = units_of(&cx, raw, &def.states)?;
    let xs = samples(
        &initial,
        model.output_formula().as_state(),
        doc.reference.as_ref(),
    );
    check_finite(&cx, raw, &model, &xs, &def.states)?;
    let refs: Vec<&[f64]> = xs.iter().map(Vec::as_slice).collect();
    let rho = match relative_degree(&model, &refs, false) {
        Degree::Is(r) if r <= n => r,
        d => return Err(degree_error(&cx, raw, "input's", &d, &def.states)),
    };
    let disturbance_rho = match relative_degree(&model, &refs, true) {
        Degree::Is(r) => Some(r),
        Degree::Never => None,
        d => return Err(degree_error(&cx, raw, "disturbance's", &d, &def.states)),
    };
    check_slider(&cx, raw, &model, &xs, &def.states)?;
    let nominal = model.with_relative_degree(rho).with_nominal_state(&initial);
    let output_state = nominal.output_formula().as_state();
    let span = levels(output_state, &initial, doc.reference.as_ref());
    check_gain_along(&cx, raw, &nominal, &initial, span, &def.states)?;
    let true_model = true_model(&cx, raw, doc.plant.as_ref(), &nominal, &xs, &def.states)?;
    let (zeros, zero_warning, unstable_zeros) = zero_dynamics(
        &cx,
        raw,
        &nominal,
        &initial,
        output_state,
        span,
        &def.states,
    );
    let mut warnings = warnings(rho, disturbance_rho);
    warnings.extend(zero_warning);
    let unused: Vec<&str> = nominal
        .params()
        .enumerate()
        .filter(|(i, _)| !nominal.reads_param(*i))
        .map(|(_, (k, _))| k)
        .collect();
    if !unused.is_empty() {
        warnings.push(format!(
            "[model] params {} are used by no formula",
            unused.join(", ")
        ));
    }
    debug_assert!(n <= MAX_STATE && nominal.state_dim() == n);
    let setup = FormulaSetup {
        nominal,
        true_model,
        initial,
        units,
        rho,
        disturbance_rho,
        samples: xs,
        warnings,
        zeros,
        unstable_zeros,
        h_line: cx.line(raw.h.span()),
    };
    check_names(&cx, raw, setup.names())?;
    Ok(setup)
}

/// The true plant's model: the nominal one with `[plant] params` (each a parameter the model
/// has, finite), checked at the sampled states `xs` as the nominal one is.
fn true_model(
    cx: &Cx<'_>,
    raw: &RawFormula,
    plant: Option<&RawPlant>,
    nominal: &FormulaModel,
    xs: &[Vec<f64>],
    names: &[String],
) -> Result<FormulaModel, ScenarioError> {
    let mut true_model = nominal.clone();
    if let Some(p) = plant.and_then(|p| p.params.as_ref()) {
        for (k, v) in p.get_ref() {
            if !true_model.set_param(k, *v.get_ref()) || !v.get_ref().is_finite() {
                let names: Vec<&str> = nominal.params().map(|(k, _)| k).collect();
                return Err(cx.err_at(
                    v.span(),
                    &format!("plant.params.{k}"),
                    Num(*v.get_ref()).to_string(),
                    format!(
                        "a finite value of a parameter of [model] params ({})",
                        if names.is_empty() {
                            "none".to_owned()
                        } else {
                            names.join(", ")
                        }
                    ),
                ));
            }
        }
    }
    if let Some(p) = plant.and_then(|p| p.params.as_ref()) {
        check_finite(cx, raw, &true_model, xs, names)?;
        check_slider(cx, raw, &true_model, xs, names).map_err(|e| retarget(e, cx, p.span()))?;
    }
    Ok(true_model)
}

/// An error about the true plant's model told at `[plant] params`.
fn retarget(e: ScenarioError, cx: &Cx<'_>, span: std::ops::Range<usize>) -> ScenarioError {
    match e {
        ScenarioError::Value {
            file,
            key,
            value,
            allowed,
            ..
        } => ScenarioError::Value {
            file,
            line: cx.line(span),
            key: format!("plant.params ({key} of the true plant)"),
            value,
            allowed,
        },
        e => e,
    }
}

/// Every formula finite at every state sampled; the first that is not is named with the state.
fn check_finite(
    cx: &Cx<'_>,
    raw: &RawFormula,
    m: &FormulaModel,
    samples: &[Vec<f64>],
    names: &[String],
) -> Result<(), ScenarioError> {
    use ngpc_core::model::ControlAffineModel;
    let n = names.len();
    for x in samples {
        let (mut f, mut g, mut p) = ([0.0; MAX_STATE], [0.0; MAX_STATE], [0.0; MAX_STATE]);
        m.drift(x, &mut f[..n]);
        m.input_field(x, &mut g[..n]);
        m.disturbance_field(x, &mut p[..n]);
        let h = m.output_of(x);
        let bad = (0..n)
            .find_map(|i| (!f[i].is_finite()).then_some((Where::Entry("f", i), f[i])))
            .or_else(|| {
                (0..n).find_map(|i| (!g[i].is_finite()).then_some((Where::Entry("g", i), g[i])))
            })
            .or_else(|| {
                (0..n).find_map(|i| {
                    (!p[i].is_finite()).then_some((Where::Entry("disturbance", i), p[i]))
                })
            })
            .or_else(|| (!h.is_finite()).then_some((Where::Output, h)));
        if let Some((at, v)) = bad {
            let state = named_state(names, x);
            let e = FormulaError {
                at,
                text: None,
                column: None,
                message: format!(
                    "{} at the state ({}), one of those sampled (the initial state and beside \
                     it); a model's formulas must be finite over the states it meets",
                    Num(v),
                    state
                ),
            };
            let mut e = locate(cx, raw, e);
            if let ScenarioError::Value { value, .. } = &mut e {
                *value = "…".into();
            }
            return Err(e);
        }
    }
    Ok(())
}

/// A slider's declared force must be the model's own force on the carriage, `m·f_v(x)` (the
/// input's part is the actuator's, `m·g_v(x)·u`), at every state sampled; its mass > 0.
fn check_slider(
    cx: &Cx<'_>,
    raw: &RawFormula,
    m: &FormulaModel,
    samples: &[Vec<f64>],
    names: &[String],
) -> Result<(), ScenarioError> {
    let Some(sl) = raw.slider.as_ref() else {
        return Ok(());
    };
    use ngpc_core::model::SliderDynamics;
    let mass = m.mass_kg();
    if !(mass.is_finite() && mass > 0.0) {
        let t = sl.get_ref().mass.get_ref().clone();
        return Err(cx.err_at(
            sl.get_ref().mass.span(),
            "model.slider.mass",
            toml::Value::String(t).to_string(),
            format!("{}: a carriage's mass is finite and > 0 kg", Num(mass)),
        ));
    }
    for x in samples {
        let Some((gap, size)) = m.slider_mismatch(x) else {
            continue;
        };
        if gap.abs() > 1e-9 * size.max(1e-12) {
            let at = named_state(names, x);
            let t = sl.get_ref().force.get_ref().clone();
            return Err(cx.err_at(
                sl.get_ref().force.span(),
                "model.slider.force",
                toml::Value::String(t).to_string(),
                format!(
                    "it must be the model's own force on the carriage, mass·f[1] ({} off at {}): \
                     the engine applies it beside the actuator's mass·g[1]·u",
                    Num(gap),
                    at
                ),
            ));
        }
    }
    Ok(())
}

/// What a formula model's relative degrees mean for its control.
pub fn warnings(rho: usize, rho_d: Option<usize>) -> Vec<String> {
    let mut w = Vec::new();
    match rho_d {
        Some(d) if d < rho => w.push(format!(
            "the disturbance's relative degree ρ_d = {d} is below ρ = {rho} (the paper, section \
             8, leaves this case open): ngpc and ngpc-observer leave an offset under a constant \
             disturbance; the integral forms (ngpc-integral, and pi-/pid-predictive where ρ \
             fits) remove it, their b̂ then being the equivalent input disturbance their \
             integral holds (the run's table shows it as b_eq), not b in y^(ρ)'s frame as b_true"
        )),
        Some(d) if d > rho => w.push(format!(
            "ρ_d = {d} > ρ = {rho}: the disturbance does not reach y^(ρ), so NGPC rejects it \
             completely (Theorem 1); the observer has nothing to estimate (G2 = 0)"
        )),
        None => w.push("the disturbance field does not reach the output at all".to_owned()),
        _ => {}
    }
    w
}

/// What a run needs of a formula model beyond `ngpc model`: its output is its first state (the
/// loop logs and scores the first state as the output).
pub(super) fn check_runnable(f: &FormulaSetup, file: &Path) -> Result<(), ScenarioError> {
    let h = f.nominal.output_formula();
    if h.as_state() == Some(0) {
        return Ok(());
    }
    Err(ScenarioError::Value {
        file: file.to_owned(),
        line: f.h_line,
        key: "model.h".into(),
        value: toml::Value::String(h.text.clone()).to_string(),
        allowed: format!(
            "to run, the output is the first state (h = \"{}\"; order `states` so): the loop logs \
             and scores the first state as the output; `ngpc model` checks any h",
            f.nominal.states()[0]
        ),
    })
}
