//! A model written as formulas (`[model] kind = "formula"`): the states, the parameters, the
//! vector fields f, g, p and the output h as text; every derivative by automatic
//! differentiation, the relative degrees found, not declared (the paper's design Step 1).

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

use super::expr::{FUNCTIONS, Names, ParseError, Program};
use crate::ad::{self, Derivatives, Dual, Fields, Quantities, Scalar};
#[cfg(test)]
use crate::ad::{Degree, relative_degree};
use crate::model::{
    ControlAffineModel, MAX_RELATIVE_DEGREE, MAX_STATE, SliderDynamics, SliderOutput,
};

/// A formula model as written: names and formula texts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FormulaText {
    /// The state names, in order.
    pub states: Vec<String>,
    /// The parameters: names and values.
    pub params: Vec<(String, f64)>,
    /// The drift, one formula per state.
    pub f: Vec<String>,
    /// The input field, one per state.
    pub g: Vec<String>,
    /// The disturbance field, one per state (`None`: g).
    pub disturbance: Option<Vec<String>>,
    /// The output.
    pub h: String,
    /// Its reading as a slider on a rail, for the engine plant.
    pub slider: Option<SliderText>,
}

/// `slider = { position, velocity, mass, force }`: which states are the carriage's, its mass,
/// and the force the testbed applies to it beside the actuator's (the model's own: springs,
/// dampers; the world adds friction and contact).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SliderText {
    /// The position state's name (the first state).
    pub position: String,
    /// The velocity state's name (the second state).
    pub velocity: String,
    /// The mass, a constant (parameters and numbers).
    pub mass: String,
    /// The model's own force on the carriage.
    pub force: String,
}

/// The slider reading compiled.
#[derive(Clone, Debug, PartialEq)]
struct SliderMap {
    mass: Program,
    force: Program,
}

/// Which formula of a model an error is in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Where {
    /// `states[i]`.
    State(usize),
    /// `params.NAME`.
    Param(String),
    /// `f[i]`, `g[i]`, `disturbance[i]`.
    Entry(&'static str, usize),
    /// `h`.
    Output,
    /// The whole key (a vector of the wrong length).
    Key(&'static str),
    /// `slider.KEY`.
    Slider(&'static str),
}

/// Why a formula model was refused: where, and what (with the column in the formula when the
/// formula itself is wrong).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FormulaError {
    /// Which formula or key.
    pub at: Where,
    /// The formula's text, where one is at fault.
    pub text: Option<String>,
    /// The parse error's column in that text.
    pub column: Option<usize>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl FormulaError {
    fn key(at: Where, message: String) -> Self {
        Self {
            at,
            text: None,
            column: None,
            message,
        }
    }
}

/// The model compiled.
#[derive(Clone, Debug, PartialEq)]
pub struct FormulaModel {
    states: Vec<String>,
    param_names: Vec<String>,
    values: Vec<f64>,
    f: Vec<Program>,
    g: Vec<Program>,
    p: Vec<Program>,
    h: Program,
    /// Whether p was given (otherwise it is g).
    p_given: bool,
    rho: usize,
    slider: Option<SliderMap>,
    /// Where the model is meant to run (its initial state; zeros unless set).
    nominal: Vec<f64>,
}

/// A name a state or parameter may have: a letter or `_`, then letters, digits, `_`; not a
/// function's or a constant's name.
fn check_name(name: &str, at: Where) -> Result<(), FormulaError> {
    let ok = name
        .chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_alphanumeric() || c == '_');
    if !ok {
        return Err(FormulaError::key(
            at,
            format!("`{name}` is not a name: a letter or `_`, then letters, digits or `_`"),
        ));
    }
    if FUNCTIONS.iter().any(|f| f.0 == name) || name == "pi" || name == "e" {
        return Err(FormulaError::key(
            at,
            format!(
                "`{name}` is a function's or a constant's name; call the state or parameter otherwise"
            ),
        ));
    }
    Ok(())
}

fn compile(
    key: &'static str,
    texts: &[String],
    n: usize,
    names: &Names<'_>,
) -> Result<Vec<Program>, FormulaError> {
    if texts.len() != n {
        return Err(FormulaError::key(
            Where::Key(key),
            format!(
                "{} formulas for {n} states; give one per state, in the order of `states`",
                texts.len()
            ),
        ));
    }
    texts
        .iter()
        .enumerate()
        .map(|(i, t)| {
            Program::parse(t, names).map_err(|e: ParseError| FormulaError {
                at: Where::Entry(key, i),
                text: Some(t.clone()),
                column: Some(e.column),
                message: e.message,
            })
        })
        .collect()
}

impl FormulaModel {
    /// Compiles the formulas (relative degree not yet known: see [`FormulaModel::with_relative_degree`]).
    pub fn compile(def: &FormulaText) -> Result<Self, FormulaError> {
        let n = def.states.len();
        if n == 0 || n > MAX_STATE {
            return Err(FormulaError::key(
                Where::Key("states"),
                format!("{n} states; a model has 1 to {MAX_STATE}"),
            ));
        }
        for (i, s) in def.states.iter().enumerate() {
            check_name(s, Where::State(i))?;
            if def.states[..i].contains(s) {
                return Err(FormulaError::key(
                    Where::State(i),
                    format!("`{s}` is named twice"),
                ));
            }
        }
        let param_names: Vec<String> = def.params.iter().map(|(k, _)| k.clone()).collect();
        for (k, v) in &def.params {
            check_name(k, Where::Param(k.clone()))?;
            if def.states.contains(k) {
                return Err(FormulaError::key(
                    Where::Param(k.clone()),
                    format!("`{k}` is a state's name too; give the parameter another"),
                ));
            }
            if !v.is_finite() {
                return Err(FormulaError::key(
                    Where::Param(k.clone()),
                    format!("{v}: a parameter is a finite number"),
                ));
            }
        }
        let names = Names {
            states: &def.states,
            params: &param_names,
        };
        let f = compile("f", &def.f, n, &names)?;
        let g = compile("g", &def.g, n, &names)?;
        let p = match &def.disturbance {
            Some(d) => compile("disturbance", d, n, &names)?,
            None => g.clone(),
        };
        let h = Program::parse(&def.h, &names).map_err(|e| FormulaError {
            at: Where::Output,
            text: Some(def.h.clone()),
            column: Some(e.column),
            message: e.message,
        })?;
        let slider = def
            .slider
            .as_ref()
            .map(|sl| compile_slider(sl, &def.states, &names))
            .transpose()?;
        Ok(Self {
            states: def.states.clone(),
            param_names,
            values: def.params.iter().map(|(_, v)| *v).collect(),
            f,
            g,
            p,
            h,
            p_given: def.disturbance.is_some(),
            rho: 1,
            slider,
            nominal: alloc::vec![0.0; def.states.len()],
        })
    }

    /// Whether it reads as a slider (it declares `slider`): the engine can run it.
    pub fn has_slider(&self) -> bool {
        self.slider.is_some()
    }

    /// `m·f_v(x) − force(x)` at `x`: what the slider reading leaves of the velocity's drift
    /// (0 when `force` is the model's own force on the carriage), and `m·|f_v(x)|` for scale.
    pub fn slider_mismatch(&self, x: &[f64]) -> Option<(f64, f64)> {
        let sl = self.slider.as_ref()?;
        let m = sl.mass.eval::<f64>(x, &self.values);
        let fv = self.f[1].eval::<f64>(x, &self.values);
        Some((
            m * fv - sl.force.eval::<f64>(x, &self.values),
            (m * fv).abs(),
        ))
    }

    /// The same model meant to run from the state `x` (one value per state, else ignored): where
    /// controllers check their gains at build ([`ControlAffineModel::nominal_state`]).
    pub fn with_nominal_state(mut self, x: &[f64]) -> Self {
        if x.len() == self.states.len() {
            self.nominal = x.to_vec();
        }
        self
    }

    /// The same model with relative degree `rho` (found by [`crate::ad::relative_degree`]).
    pub fn with_relative_degree(mut self, rho: usize) -> Self {
        self.rho = rho.clamp(1, self.states.len().min(MAX_RELATIVE_DEGREE));
        self
    }

    /// The state names.
    pub fn states(&self) -> &[String] {
        &self.states
    }

    /// The parameter names and values.
    pub fn params(&self) -> impl Iterator<Item = (&str, f64)> {
        self.param_names
            .iter()
            .map(String::as_str)
            .zip(self.values.iter().copied())
    }

    /// The value of parameter `name`.
    pub fn param(&self, name: &str) -> Option<f64> {
        self.param_names
            .iter()
            .position(|k| k == name)
            .map(|i| self.values[i])
    }

    /// The same model with parameter `name` set to `value` (`false` if it has none so named).
    pub fn set_param(&mut self, name: &str, value: f64) -> bool {
        match self.param_names.iter().position(|k| k == name) {
            Some(i) => {
                self.values[i] = value;
                true
            }
            None => false,
        }
    }

    /// Whether some formula reads parameter `i`.
    pub fn reads_param(&self, i: usize) -> bool {
        self.f
            .iter()
            .chain(&self.g)
            .chain(&self.p)
            .chain(core::iter::once(&self.h))
            .chain(self.slider.iter().flat_map(|s| [&s.mass, &s.force]))
            .any(|e| e.reads_param(i))
    }

    /// Whether the disturbance field was given (otherwise it is g).
    pub fn has_own_disturbance_field(&self) -> bool {
        self.p_given
    }

    /// The output formula.
    pub fn output_formula(&self) -> &Program {
        &self.h
    }
}

/// `slider`: its position the first state, its velocity the second (the engine's layout), its
/// mass a constant.
fn compile_slider(
    sl: &SliderText,
    states: &[String],
    names: &Names<'_>,
) -> Result<SliderMap, FormulaError> {
    let key = |k: &'static str, m: String| FormulaError::key(Where::Slider(k), m);
    for (k, name, i) in [("position", &sl.position, 0), ("velocity", &sl.velocity, 1)] {
        if !states.contains(name) {
            return Err(key(
                k,
                format!("`{name}` is not a state; the states: {}", states.join(", ")),
            ));
        }
        if states.get(i) != Some(name) {
            return Err(key(
                k,
                format!(
                    "`{name}`: the slider's {k} is the {} state (the engine's layout: position, \
                     velocity, then the others); order `states` so",
                    if i == 0 { "first" } else { "second" }
                ),
            ));
        }
    }
    let parse = |k: &'static str, t: &String| {
        Program::parse(t, names).map_err(|e| FormulaError {
            at: Where::Slider(k),
            text: Some(t.clone()),
            column: Some(e.column),
            message: e.message,
        })
    };
    let mass = parse("mass", &sl.mass)?;
    if (0..states.len()).any(|i| mass.reads_state(i)) {
        return Err(key(
            "mass",
            "the mass is a constant: parameters and numbers only".into(),
        ));
    }
    Ok(SliderMap {
        mass,
        force: parse("force", &sl.force)?,
    })
}

impl Fields for FormulaModel {
    fn dim(&self) -> usize {
        self.states.len()
    }
    #[inline]
    fn f<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        for (o, e) in out.iter_mut().zip(&self.f) {
            *o = e.eval(x, &self.values);
        }
    }
    #[inline]
    fn g<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        for (o, e) in out.iter_mut().zip(&self.g) {
            *o = e.eval(x, &self.values);
        }
    }
    #[inline]
    fn p<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        for (o, e) in out.iter_mut().zip(&self.p) {
            *o = e.eval(x, &self.values);
        }
    }
    #[inline]
    fn h<S: Scalar>(&self, x: &[S]) -> S {
        self.h.eval(x, &self.values)
    }
}

/// [`ad::derivatives`] for a model of `n` states and relative degree `k` known only at run time:
/// one statically sized pass per (n, ρ) with ρ ≤ n ≤ [`MAX_STATE`].
fn derivatives_sized(m: &FormulaModel, n: usize, k: usize, x: &[f64]) -> Derivatives {
    macro_rules! sized {
        ($(($n:literal, $k:literal)),* $(,)?) => {
            match (n, k) {
                $(($n, $k) => ad::derivatives::<FormulaModel, $n, $k>(m, x),)*
                _ => unreachable!("1 <= rho <= n <= MAX_STATE"),
            }
        };
    }
    sized!(
        (1, 1),
        (2, 1),
        (2, 2),
        (3, 1),
        (3, 2),
        (3, 3),
        (4, 1),
        (4, 2),
        (4, 3),
        (4, 4),
        (5, 1),
        (5, 2),
        (5, 3),
        (5, 4),
        (5, 5),
        (6, 1),
        (6, 2),
        (6, 3),
        (6, 4),
        (6, 5),
        (6, 6),
        (7, 1),
        (7, 2),
        (7, 3),
        (7, 4),
        (7, 5),
        (7, 6),
        (7, 7),
        (8, 1),
        (8, 2),
        (8, 3),
        (8, 4),
        (8, 5),
        (8, 6),
        (8, 7),
        (8, 8),
    )
}

impl ControlAffineModel for FormulaModel {
    fn state_dim(&self) -> usize {
        self.states.len()
    }
    fn relative_degree(&self) -> usize {
        self.rho
    }
    fn nominal_state(&self, out: &mut [f64]) {
        let n = out.len().min(self.nominal.len());
        out[..n].copy_from_slice(&self.nominal[..n]);
        out[n..].fill(0.0);
    }
    #[inline]
    fn derivatives(&self, x: &[f64]) -> Derivatives {
        derivatives_sized(self, self.states.len(), self.rho, x)
    }
    fn lie_derivatives(&self, x: &[f64], out: &mut [f64]) {
        let d = self.derivatives(x);
        out[..=self.rho].copy_from_slice(&d.lie[..=self.rho]);
    }
    fn input_gain(&self, x: &[f64]) -> f64 {
        self.derivatives(x).g1
    }
    fn disturbance_gain(&self, x: &[f64]) -> f64 {
        self.derivatives(x).g2
    }
    fn drift(&self, x: &[f64], out: &mut [f64]) {
        Fields::f::<f64>(self, x, out)
    }
    fn input_field(&self, x: &[f64], out: &mut [f64]) {
        Fields::g::<f64>(self, x, out)
    }
    fn disturbance_field(&self, x: &[f64], out: &mut [f64]) {
        Fields::p::<f64>(self, x, out)
    }
    fn observer_gradient(&self, x: &[f64], out: &mut [f64]) {
        let n = self.states.len();
        out[..n].copy_from_slice(&self.derivatives(x).grad[..n]);
    }
    fn output_of(&self, x: &[f64]) -> f64 {
        self.h.eval(x, &self.values)
    }
    fn tangent_quantities(&self, x: &[Dual]) -> Option<Quantities<Dual>> {
        // One pass sized for MAX_STATE per ρ (the linearisation is not the hot path; the
        // control update's f64 pass is sized exactly, above).
        let n = self.states.len();
        macro_rules! padded {
            ($($k:literal),*) => {
                match self.rho {
                    $($k => ad::derivatives_padded::<Self, Dual, MAX_STATE, $k>(self, x, n),)*
                    _ => unreachable!("1 <= rho <= MAX_RELATIVE_DEGREE"),
                }
            };
        }
        Some(Quantities::from(&padded!(1, 2, 3, 4, 5, 6, 7, 8)))
    }
    fn tangent_fields(&self, x: &[Dual], out: ad::FieldsOut<'_>) -> bool {
        ad::fields(self, x, out);
        true
    }
}

/// A formula model read as a slider. With `slider` declared: its mass, the actuator's force
/// `m·g_v(x)·u` (u acts as itself: `kt` = 1), the declared force on the carriage, and the other
/// states' rates `f_i + g_i·u` integrated beside the engine. Without it (the formula plant
/// only): its output is its first state (logged in the position's place), no mass, spring or
/// damper of a slider's.
impl SliderDynamics for FormulaModel {
    fn mass_kg(&self) -> f64 {
        self.slider.as_ref().map_or(1.0, |sl| {
            sl.mass.eval::<f64>(&[0.0; MAX_STATE], &self.values)
        })
    }
    fn kt_n_per_u(&self) -> f64 {
        1.0
    }
    fn output(&self) -> SliderOutput {
        SliderOutput::Position
    }
    fn spring_force_n(&self, _x_m: f64) -> f64 {
        0.0
    }
    fn has_spring(&self) -> bool {
        false
    }
    fn damping_force_n(&self, _v_m_s: f64) -> f64 {
        0.0
    }
    fn actuator_force_n(&self, x: &[f64], command_n: f64) -> f64 {
        self.mass_kg() * self.g[1].eval::<f64>(x, &self.values) * command_n
    }
    fn actuator_rates(&self, x: &[f64], command_n: f64, out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            let i = k + 2;
            *o = self.f[i].eval::<f64>(x, &self.values)
                + self.g[i].eval::<f64>(x, &self.values) * command_n;
        }
    }
    fn internal_force_n(&self, x: &[f64]) -> f64 {
        self.slider
            .as_ref()
            .map_or(0.0, |sl| sl.force.eval::<f64>(x, &self.values))
    }
    fn carriage_force_n(&self, x: &[f64], actuator_n: f64) -> f64 {
        actuator_n + self.internal_force_n(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{DuffingModel, DuffingParams};
    use alloc::string::ToString;
    use alloc::vec;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    /// The Duffing slider as formulas (the paper's values).
    pub(crate) fn duffing_text() -> FormulaText {
        FormulaText {
            states: s(&["x", "v"]),
            params: [
                ("m", 1.0),
                ("c", 5.0),
                ("k1", 100.0),
                ("k3", 500000.0),
                ("kt", 1.0),
            ]
            .iter()
            .map(|(k, v)| (k.to_string(), *v))
            .collect(),
            f: s(&["v", "(-c*v - k1*x - k3*x^3)/m"]),
            g: s(&["0", "kt/m"]),
            disturbance: Some(s(&["0", "1/m"])),
            h: "x".into(),
            slider: None,
        }
    }

    #[test]
    fn the_duffing_slider_as_formulas_is_the_duffing_family() {
        let m = FormulaModel::compile(&duffing_text()).unwrap();
        let samples = [[0.0, 0.0], [0.01, 0.2], [-0.03, -1.0]];
        let samples: Vec<&[f64]> = samples.iter().map(|s| &s[..]).collect();
        assert_eq!(relative_degree(&m, &samples, false), Degree::Is(2));
        assert_eq!(relative_degree(&m, &samples, true), Degree::Is(2));
        let m = m.with_relative_degree(2);
        let d = DuffingModel::new(DuffingParams::PAPER).unwrap();
        for x in &samples {
            let (a, b) = (m.derivatives(x), d.derivatives(x));
            for i in 0..=2 {
                assert!(
                    (a.lie[i] - b.lie[i]).abs() <= 1e-12 * b.lie[i].abs().max(1e-300),
                    "{i}"
                );
            }
            assert!((a.g1 - b.g1).abs() <= 1e-15 && (a.g2 - b.g2).abs() <= 1e-15);
        }
    }

    #[test]
    fn a_relative_degree_that_vanishes_somewhere_is_reported_with_the_state() {
        // y = x, ẋ = x·u: the input gain x vanishes at x = 0.
        let t = FormulaText {
            states: s(&["x"]),
            params: vec![],
            f: s(&["0"]),
            g: s(&["x"]),
            disturbance: None,
            h: "x".into(),
            slider: None,
        };
        let m = FormulaModel::compile(&t).unwrap();
        let got = relative_degree(&m, &[&[1.0][..], &[0.0][..]], false);
        assert!(
            matches!(got, Degree::Differs { ref state, first: Some(1), here: None, .. } if state[..1] == [0.0]),
            "{got:?}"
        );
    }

    #[test]
    fn bad_definitions_are_refused_naming_the_formula() {
        let mut t = duffing_text();
        t.f[1] = "(-c*v - k1*x - k9*x^3)/m".into();
        let e = FormulaModel::compile(&t).unwrap_err();
        assert_eq!((e.at.clone(), e.column), (Where::Entry("f", 1), Some(16)));
        assert!(e.message.contains("unknown name `k9`"), "{e:?}");
        let mut t = duffing_text();
        t.g = s(&["kt/m"]);
        assert_eq!(FormulaModel::compile(&t).unwrap_err().at, Where::Key("g"));
        let mut t = duffing_text();
        t.states[1] = "sin".into();
        assert_eq!(FormulaModel::compile(&t).unwrap_err().at, Where::State(1));
        let mut t = duffing_text();
        t.params.push(("x".into(), 1.0));
        assert_eq!(
            FormulaModel::compile(&t).unwrap_err().at,
            Where::Param("x".into())
        );
    }
}
