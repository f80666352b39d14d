//! Scenario files (TOML) → a validated [`Scenario`]: the plant, the nominal model the
//! controllers know, the controllers, the reference, the sensor, the loads, the timing and a
//! seed; and `--set KEY=VALUE` overrides spliced into the user's own text
//! (`setting.rs`: the grammar; `splice.rs`: the splice; `overrides.rs`: one scenario with fixed
//! overrides).
//!
//! One file per table (`timing.rs`, `model.rs`, `plant.rs`, `controllers.rs`, `reference.rs`,
//! `sensor.rs`, `loads.rs`), over `read.rs`: an unknown key or a wrong type is an error naming the
//! file, the line and the key (with what is allowed); a value out of range is an error naming
//! the file, the line of the key and what is allowed. The keys a `[model]`, `[plant]`,
//! `[[controller]]`, `[reference]`, `[sensor]` or `[[load]]` table may have depend on its
//! `kind` (or on the nominal model's), so those tables are read as maps with spans and checked
//! against the kind's own key list.
//!
//! ## Its wall
//!
//! Its manifest names the core crate, the plant and simulation crate and TOML, nothing above
//! it: the outputs, the studies and the app layer are out of its reach, so code here that
//! reached up would not compile:
//!
//! ```compile_fail,E0433
//! let _ = ngpc_output::csv::MAX_CSV_BYTES;
//! ```

pub mod arm;
mod arm_sensor;
mod controllers;
mod error;
mod formula;
mod loads;
mod model;
mod overrides;
mod plant;
mod plants;
mod read;
mod reference;
mod sensor;
mod setting;
mod splice;
mod stiffness;
mod timing;

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use ngpc_core::model::{MAX_STATE, ModelSpec};
use ngpc_core::reference::Reference;
use ngpc_sim::LoopMode;
use ngpc_sim::control::ControllerSpec;
use ngpc_sim::input::Num;
use ngpc_sim::naming::Naming;
use ngpc_sim::plant::LoadProfile;
use ngpc_sim::plant::engine::{Construction, SolverSettings};
use ngpc_sim::plant::urdf::{SliderSpec, Support};
use ngpc_sim::sensor::SensorSpec;

pub use controllers::MAX_CONTROLLERS;
pub use error::ScenarioError;
pub use formula::{FormulaSetup, read_formula, warnings as formula_warnings};
pub use overrides::{Overridden, absolute, load_with, parse_fixed, relative_path};
pub use setting::{Setting, Spec, grid_point, parse_setting, shown};
pub use splice::{Spliced, Template};
pub use stiffness::{ENGINE_OMEGA_H, RK4_OMEGA_H};
pub use timing::{MAX_DURATION_S, MAX_STEP_S, MAX_STEPS, MIN_STEP_S, check_duration};

use read::{Ctx, RawTable};

/// The keys a scenario has at its top level that are values, not tables (`--set seed=3`).
pub const TOP_LEVEL_KEYS: [&str; 3] = ["name", "description", "seed"];

/// The tables (and arrays of tables) a scenario has at its top level (`--set plant.KEY=…`).
pub const TOP_LEVEL_TABLES: [&str; 8] = [
    "plant",
    "model",
    "controller",
    "reference",
    "timing",
    "noise",
    "sensor",
    "load",
];

/// The file as written: the tables whose keys do not depend on a kind are typed (serde checks
/// them); the others are read with spans by their validators. The field order is the order
/// serde lists the allowed keys in ([`TOP_LEVEL_KEYS`], then [`TOP_LEVEL_TABLES`]).
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    #[serde(default)]
    seed: u64,
    /// Optional for a formula model without `slider` (its true plant is the nominal one);
    /// a slider's needs its `urdf`, which the plant's reader asks for.
    #[serde(default)]
    plant: Option<Spanned<RawTable>>,
    #[serde(default)]
    model: Option<Spanned<RawTable>>,
    #[serde(rename = "controller")]
    controllers: Spanned<Vec<Spanned<RawTable>>>,
    reference: Spanned<RawTable>,
    timing: timing::RawTiming,
    #[serde(default)]
    noise: Option<Spanned<sensor::RawNoise>>,
    #[serde(default)]
    sensor: Option<Spanned<RawTable>>,
    #[serde(rename = "load", default)]
    loads: Vec<Spanned<RawTable>>,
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
    pub true_model: ModelSpec,
    /// How the engine builds the slide (`[plant] construction`).
    pub construction: Construction,
    /// Coulomb friction level in N (the contact's, or the joint's where the joint carries the
    /// weight).
    pub coulomb_n: f64,
    /// Where the friction level came from.
    pub friction_source: String,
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
    /// The line of `timing.step_s` in the file (where a step too coarse for the plant's
    /// stiffness is refused: [`Scenario::check_step`]).
    pub step_line: usize,
    /// Whether the step is checked against the plant's stiffness (`[timing] check_step`,
    /// default true; false runs a step the check refuses, to watch the integrator go unstable).
    pub step_check: bool,
    /// Control period in physics steps.
    pub period_steps: u32,
    /// Duration in s.
    pub duration_s: f64,
    /// Loop mode on the model plant.
    pub model_loop: LoopMode,
    /// What the controller sees: noise (`[noise]`), encoder, velocity source, bias, delay
    /// (`[sensor]`); [`Scenario::sensor`] builds the sensor from it.
    pub sensor_spec: SensorSpec,
    /// External loads on the carriage (`[[load]]`).
    pub load: LoadProfile,
    /// A formula model's initial state (`[model] initial`; empty for a registered family,
    /// whose initial state is `initial_position_m` and zeros).
    pub formula_initial: Vec<f64>,
    /// What its runs' signals are called and what units they carry (a family's, or a formula
    /// model's states and `units`).
    pub naming: Naming,
    /// The `--set KEY=VALUE` overrides it was loaded with, as `key = value` (empty for a file
    /// as written; see [`load_with`]).
    pub set: Vec<String>,
}

/// The default scenario and its URDF, built into the binary.
const BUILTIN_SCENARIO: &str = include_str!("../../../models/scenarios/default.toml");
const BUILTIN_URDF: &str = include_str!("../../../models/slider.urdf");

/// The largest scenario file, in bytes (1 MiB): the shipped ones are under 2 kB, and 1 MiB
/// still holds a `table` load of tens of thousands of points; it bounds what reading costs.
pub const MAX_SCENARIO_BYTES: usize = 1 << 20;

/// The text of a scenario file, read within [`MAX_SCENARIO_BYTES`] (see [`ngpc_sim::input`]):
/// UTF-8, a leading byte-order mark skipped.
pub fn read_file(path: &Path) -> Result<String, ScenarioError> {
    ngpc_sim::input::read_text(path, "scenario", MAX_SCENARIO_BYTES as u64).map_err(|e| {
        ScenarioError::Io {
            file: path.to_owned(),
            reason: e.reason(),
        }
    })
}

/// Whether the text's `[model]` is `kind = "formula"`.
pub(crate) fn is_formula(text: &str) -> bool {
    text.contains("formula")
        && toml::from_str::<toml::Table>(text).ok().is_some_and(|t| {
            t.get("model")
                .and_then(|m| m.get("kind"))
                .and_then(|k| k.as_str())
                == Some("formula")
        })
}

/// `x` rounded to `decimals` with the sign of a rounded zero dropped: printed with that many
/// decimals it never reads `-0.000` (a rounding residue of −1e-16 is not a direction).
fn no_negative_zero(x: f64, decimals: i32) -> f64 {
    let p = 10f64.powi(decimals);
    (x * p).round() / p + 0.0
}

/// An arm scenario is refused by the slider's reader, by name and line.
fn refuse_arm(text: &str, path: &Path) -> Result<(), ScenarioError> {
    if !arm::is_arm(text) {
        return Ok(());
    }
    let at = text.find(arm::ARM_MODEL_KIND).unwrap_or(0);
    Err(ScenarioError::Value {
        file: path.to_owned(),
        line: text[..at].matches('\n').count() + 1,
        key: "model.kind".to_owned(),
        value: format!("\"{}\"", arm::ARM_MODEL_KIND),
        allowed: "an arm scenario: this command reads slider and formula scenarios; \
                  `ngpc run` runs an arm scenario"
            .to_owned(),
    })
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

/// Unstable zero dynamics: refused when a controller inverts the model (every kind but the
/// linear pid).
fn refuse_unstable_zeros(
    formula: Option<&FormulaSetup>,
    controllers: &[ControllerSpec],
) -> Result<(), ScenarioError> {
    match formula.and_then(|f| f.unstable_zeros.clone()) {
        Some(e)
            if controllers
                .iter()
                .any(|c| c.kind() != ngpc_sim::control::ControllerKind::Pid) =>
        {
            Err(e)
        }
        _ => Ok(()),
    }
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        Self::parse(&read_file(path)?, path)
    }

    /// Validates scenario text; `path` is used for messages and to resolve the URDF.
    pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        Self::parse_with(text, path, None)
    }

    /// The default scenario (`models/scenarios/default.toml` with `models/slider.urdf`), built
    /// into the binary so that `ngpc run` works from any folder.
    pub fn builtin_default() -> Result<Scenario, ScenarioError> {
        Self::parse_builtin(BUILTIN_SCENARIO)
    }

    /// The text of the built-in default scenario (`models/scenarios/default.toml`).
    pub fn builtin_text() -> &'static str {
        BUILTIN_SCENARIO
    }

    /// Validates `text` as the built-in scenario is: its URDF the built-in
    /// `models/slider.urdf` (for the built-in text with overrides spliced in).
    pub fn parse_builtin(text: &str) -> Result<Scenario, ScenarioError> {
        Self::parse_with(
            text,
            Path::new("models/scenarios/default.toml (built in)"),
            Some(BUILTIN_URDF),
        )
    }

    /// The tables in the order their errors take precedence: timing first (the control period
    /// bounds the sensor and anti-windup keys), the nominal model before what depends on it.
    fn parse_with(
        text: &str,
        path: &Path,
        builtin_urdf: Option<&str>,
    ) -> Result<Scenario, ScenarioError> {
        if text.len() > MAX_SCENARIO_BYTES {
            let e = ngpc_sim::input::InputError::TooLarge {
                file: path.to_owned(),
                what: "scenario",
                size: Some(text.len() as u64),
                max_bytes: MAX_SCENARIO_BYTES as u64,
            };
            return Err(ScenarioError::Io {
                file: path.to_owned(),
                reason: e.reason(),
            });
        }
        // As a file is read (`ngpc_sim::input`): a leading byte-order mark is not part of the text.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        refuse_arm(text, path)?;
        // A model written as formulas is read (and its relative degrees found) first.
        let formula = if is_formula(text) {
            let f = formula::read_formula(text, path)?;
            formula::check_runnable(&f, path)?;
            Some(f)
        } else {
            None
        };
        let raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError::Syntax {
            file: path.to_owned(),
            message: error::toml_error(text, &e),
        })?;
        let mut cx = Ctx {
            file: path,
            text,
            builtin_urdf,
            period_s: 0.0,
            step_s: 0.0,
            duration_s: 0.0,
        };
        let timing = timing::timing(&cx, &raw.timing)?;
        cx.period_s = timing.period_s();
        cx.step_s = timing.step_s;
        cx.duration_s = timing.duration_s;
        let cx = cx;
        let nominal = model::model(&cx, raw.model, formula.as_ref())?;
        let plant_table = raw
            .plant
            .unwrap_or_else(|| Spanned::new(0..0, RawTable::new()));
        let plant = plant::plant(&cx, plant_table, &nominal, formula.as_ref())?;
        let controllers = controllers::controllers(&cx, raw.controllers, &nominal)?;
        refuse_unstable_zeros(formula.as_ref(), &controllers)?;
        let mut warnings = plant.slider.warnings.clone();
        warnings.extend(formula.iter().flat_map(|f| f.warnings.iter().cloned()));
        warnings.extend(plant::mismatches(&plant.true_model, &nominal));
        let output = nominal.slider().output();
        // A formula model's output in its own unit (`units`), for the reference's level keys.
        let own_unit = formula.as_ref().and_then(|f| {
            let j = f.nominal.output_formula().as_state()?;
            f.units.get(&f.nominal.states()[j]).map(String::as_str)
        });
        let reference = reference::reference(&cx, raw.reference, output, &plant.slider, own_unit)?;
        let sensor = sensor::SensorTables::read(&cx, raw.noise, raw.sensor, &plant.slider)?;
        let load = loads::loads(&cx, raw.loads, timing.duration_s)?;
        sensor.check_loop(&cx, timing.model_loop)?;
        let naming = formula
            .as_ref()
            .map_or(Naming::family(output), |f| Naming::formula(f.names()));
        let name = raw.name.unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into())
        });
        let family = formula.is_none();
        let sc = Scenario {
            name,
            description: raw.description.unwrap_or_default(),
            source: path.to_owned(),
            text_hash: fnv1a(text.as_bytes()),
            seed: raw.seed,
            slider: plant.slider,
            true_model: plant.true_model,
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
            step_line: timing.step_line,
            step_check: timing.check_step,
            period_steps: timing.period_steps,
            duration_s: timing.duration_s,
            model_loop: timing.model_loop,
            sensor_spec: sensor.spec,
            load,
            // A slider reading starts where `[plant] initial_position_m` says, at rest.
            formula_initial: formula
                .map(|f| {
                    let mut x = f.initial;
                    if f.nominal.has_slider() {
                        x[0] = plant.initial_position_m;
                    }
                    x
                })
                .unwrap_or_default(),
            naming,
            set: Vec::new(),
        };
        Ok(sc.with_carriage_warnings(family))
    }

    /// A carriage's forces entering below the input (the actuator lag's friction on the
    /// carriage, ρ_d = 2 < ρ = 3) are told as a formula model's ρ_d < ρ is (`family`: the model
    /// itself was not already told).
    fn with_carriage_warnings(mut self, family: bool) -> Self {
        let (rho, model_rho_d) = self.relative_degrees();
        let d = self.effective_disturbance_rho();
        let told = !family && model_rho_d.is_some_and(|m| m < rho);
        if d.is_some_and(|d| d < rho) && !told {
            let mut w = formula::warnings(rho, d);
            if model_rho_d != d {
                for s in &mut w {
                    *s = format!("the carriage's forces (friction, loads): {s}");
                }
            }
            self.warnings.extend(w);
        }
        self
    }

    /// The nominal model's relative degrees at its initial state: ρ (the input's) and ρ_d (the
    /// disturbance's; `None` where it never reaches the output).
    pub fn relative_degrees(&self) -> (usize, Option<usize>) {
        use ngpc_core::ad::{Degree, relative_degree};
        struct Rd<'a>(&'a [f64]);
        impl ngpc_core::model::ModelVisitor for Rd<'_> {
            type Output = Option<usize>;
            fn visit<M: ngpc_core::model::ModelFamily>(self, m: M) -> Option<usize> {
                let n = ngpc_core::ad::Fields::dim(&m);
                match relative_degree(&m, &[&self.0[..n]], true) {
                    Degree::Is(r) => Some(r),
                    _ => None,
                }
            }
            fn visit_formula(
                self,
                m: std::sync::Arc<ngpc_core::formula::FormulaModel>,
            ) -> Option<usize> {
                let n = ngpc_core::model::ControlAffineModel::state_dim(&*m);
                match relative_degree(&*m, &[&self.0[..n]], true) {
                    Degree::Is(r) => Some(r),
                    _ => None,
                }
            }
        }
        let x = self.initial_state();
        let rho = self.nominal.slider().relative_degree();
        (rho, self.nominal.visit(Rd(&x)))
    }

    /// The lowest relative degree at which a disturbance of the run reaches the output: the
    /// model's ρ_d, or lower where the plant is a carriage, whose forces (friction, loads, the
    /// true plant's own spring) enter at its acceleration: y^(2) for a position output, y^(1)
    /// for a velocity (the actuator-lag slider's friction is below its ρ = 3).
    pub fn effective_disturbance_rho(&self) -> Option<usize> {
        let model = self.relative_degrees().1;
        if !self.has_carriage() {
            return model;
        }
        let carriage = match self.nominal.slider().output() {
            ngpc_core::model::SliderOutput::Position => 2,
            ngpc_core::model::SliderOutput::Velocity => 1,
        };
        Some(model.map_or(carriage, |d| d.min(carriage)))
    }

    /// With ρ_d < ρ (the [effective](Self::effective_disturbance_rho) ρ_d), the kinds whose
    /// estimate b̂ is the equivalent input disturbance their integral holds (eq. 29), not b in
    /// y^(ρ)'s frame as b_true and the observer's are: the integral forms. Empty when ρ_d ≥ ρ
    /// (every estimate is then in b_true's frame).
    pub fn equivalent_estimate_kinds(&self) -> &'static [ngpc_sim::control::ControllerKind] {
        use ngpc_sim::control::ControllerKind as K;
        let rho = self.relative_degrees().0;
        match self.effective_disturbance_rho() {
            Some(d) if d < rho => &[K::NgpcIntegral, K::PiPredictive, K::PidPredictive],
            _ => &[],
        }
    }

    /// Whether its plant is a carriage on a rail: a family's, or a formula model's `slider`
    /// reading (a formula model without one is its formulas alone).
    pub fn has_carriage(&self) -> bool {
        !matches!(&self.true_model, ngpc_core::model::ModelSpec::Formula(m) if !m.has_slider())
    }

    /// The plants its model runs on: both, but a formula model without a `slider` reading
    /// runs on the model plant only.
    pub fn plants(&self) -> Vec<ngpc_sim::plant::PlantKind> {
        use ngpc_sim::plant::PlantKind;
        match &self.nominal {
            ngpc_core::model::ModelSpec::Formula(m) if !m.has_slider() => vec![PlantKind::Model],
            _ => vec![PlantKind::Engine, PlantKind::Model],
        }
    }

    /// Control period in s.
    pub fn period_s(&self) -> f64 {
        self.step_s * self.period_steps as f64
    }

    /// What plant was built, beside the nominal model, one line each (the run's header).
    pub fn describe_plant(&self) -> Vec<String> {
        if let ngpc_core::model::ModelSpec::Formula(m) = &self.true_model
            && !m.has_slider()
        {
            // The true and the nominal parameters, as a family's header gives them.
            let mut out = vec![
                format!(
                    "plant:   {} on the formula plant (RK4 of f + g·u + p·d; no slider)",
                    self.true_model.describe()
                ),
                format!("nominal: {}", self.nominal.describe()),
            ];
            if !self.set.is_empty() {
                out.push(format!("set:     {}", self.set.join(", ")));
            }
            return out;
        }
        let s = &self.slider;
        let m = self.true_model.slider();
        let mut lumped = if s.carriage_links.len() > 1 {
            format!(" (carriage links lumped: {})", s.carriage_links.join(", "))
        } else {
            String::new()
        };
        if !s.mimic_links.is_empty() {
            lumped.push_str(&format!(
                " (mimic links lumped as k^2*m = {} kg: {})",
                Num(s.mimic_mass_kg),
                s.mimic_links.join(", ")
            ));
        }
        let limits = if s.has_limit {
            format!("travel [{}, {}] m", Num(s.lower_m), Num(s.upper_m))
        } else {
            "unlimited travel".into()
        };
        let axis = s.axis_in_base();
        let mut out = vec![
            format!("plant:   {}{lumped}", self.true_model.describe()),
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
                Num(self.coulomb_n),
                self.friction_source,
                Num(s.effort_limit_n),
                Num(s.velocity_limit_m_s),
            ),
            format!(
                "         axis ({:.3}, {:.3}, {:.3}), gravity along it {:.4} m/s^2, m = {} kg",
                no_negative_zero(axis[0], 3),
                no_negative_zero(axis[1], 3),
                no_negative_zero(axis[2], 3),
                no_negative_zero(
                    s.gravity_along_axis_m_s2(ngpc_sim::plant::engine::GRAVITY_M_S2),
                    4
                ),
                Num(m.mass_kg())
            ),
            format!("nominal: {}", self.nominal.describe()),
        ];
        if !self.load.is_empty() {
            let parts: Vec<String> = self.load.parts.iter().map(|l| l.describe()).collect();
            out.push(format!("load:    {}", parts.join(" + ")));
        }
        if let Some(s) = self.sensor_spec.describe() {
            out.push(format!("sensor:  {s}"));
        }
        if !self.set.is_empty() {
            out.push(format!("set:     {}", self.set.join(", ")));
        }
        out
    }

    /// What decides the signals of a run of `spec` on `plant`.
    pub fn run_info(
        &self,
        plant: ngpc_sim::plant::PlantKind,
        spec: &ngpc_sim::control::ControllerSpec,
    ) -> ngpc_sim::signals::RunInfo {
        let truth = self.true_model.slider();
        ngpc_sim::signals::RunInfo {
            plant,
            output: self.nominal.slider().output(),
            has_estimate: spec.kind().has_estimate(),
            force_state: truth.force_state(),
            has_load: !self.load.is_empty(),
            states: ngpc_sim::signals::RunInfo::logged_states(
                truth.state_dim(),
                truth.force_state(),
            ),
            carriage: self.has_carriage(),
        }
    }

    /// The initial state of the plant, in the model's layout.
    pub fn initial_state(&self) -> [f64; MAX_STATE] {
        let mut s = [0.0; MAX_STATE];
        if self.formula_initial.is_empty() {
            s[0] = self.initial_position_m;
        } else {
            s[..self.formula_initial.len()].copy_from_slice(&self.formula_initial);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_top_level_key_lists_are_the_ones_serde_reads() {
        // serde's refusal of an unknown top-level key lists every field the file may have.
        let e = toml::from_str::<RawScenario>("zzz = 1")
            .unwrap_err()
            .message()
            .to_owned();
        let listed: Vec<&str> = TOP_LEVEL_KEYS
            .iter()
            .chain(TOP_LEVEL_TABLES.iter())
            .copied()
            .collect();
        for k in &listed {
            assert!(e.contains(&format!("`{k}`")), "{k}: {e}");
        }
        let expected = e.matches('`').count() / 2;
        // `zzz` itself is quoted once more.
        assert_eq!(expected, listed.len() + 1, "{e}");
    }
}
