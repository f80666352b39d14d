//! Scenario files (TOML) → a validated [`Scenario`]: the plant, the nominal model the
//! controllers know, the controllers, the reference, the timing and a seed.
//!
//! An unknown key or a wrong type is an error naming the file, the line and the key (serde's
//! `deny_unknown_fields` with toml's spans); a value out of range is an error naming the file,
//! the line of the key and what is allowed.

use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::control::{
    Controller, ControllerKind, DisturbanceMode, Gains, LinearPid, Ngpc, PidGains, PidPredictive,
    Start,
};
use crate::model::urdf::{SliderSpec, UrdfError, load_slider};
use crate::model::{DuffingModel, DuffingParams};
use crate::plant::engine::{DEFAULT_SOLVER_ITERATIONS, SolverSettings};
use crate::plant::{EngineConfig, EnginePlant, ModelPlant, ModelPlantConfig, Plant, PlantKind};
use crate::reference::Reference;
use crate::sim::LoopMode;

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
        /// Line of the key (1-based; 0 when the key is absent).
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

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    #[serde(default)]
    seed: u64,
    plant: RawPlant,
    #[serde(default)]
    model: Option<RawModel>,
    #[serde(rename = "controller")]
    controllers: Vec<RawController>,
    reference: RawReference,
    timing: RawTiming,
    #[serde(default)]
    noise: Option<RawNoise>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawPlant {
    urdf: Spanned<String>,
    joint: Option<String>,
    f1_n_m: Option<Spanned<f64>>,
    f3_n_m3: Option<Spanned<f64>>,
    coulomb_n: Option<Spanned<f64>>,
    kt_n_per_u: Option<Spanned<f64>>,
    mass_kg: Option<Spanned<f64>>,
    damping_ns_m: Option<Spanned<f64>>,
    scale: Option<Spanned<f64>>,
    solver_iterations: Option<Spanned<i64>>,
    initial_position_m: Option<Spanned<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawModel {
    mass_kg: Spanned<f64>,
    damping_ns_m: Spanned<f64>,
    f1_n_m: Spanned<f64>,
    f3_n_m3: Spanned<f64>,
    kt_n_per_u: Spanned<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawController {
    kind: ControllerKind,
    label: Option<String>,
    order: Option<Spanned<i64>>,
    horizon_s: Option<Spanned<f64>>,
    p0: Option<Spanned<f64>>,
    start: Option<Start>,
    disturbance_n: Option<Spanned<f64>>,
    kp: Option<Spanned<f64>>,
    ki: Option<Spanned<f64>>,
    kd: Option<Spanned<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
enum RawRefKind {
    Step,
    SmoothStep,
    Sine,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawReference {
    kind: RawRefKind,
    amplitude_m: Spanned<f64>,
    time_s: Option<Spanned<f64>>,
    duration_s: Option<Spanned<f64>>,
    initial_m: Option<Spanned<f64>>,
    frequency_hz: Option<Spanned<f64>>,
    phase_rad: Option<Spanned<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawTiming {
    step_s: Spanned<f64>,
    control_period_s: Spanned<f64>,
    duration_s: Spanned<f64>,
    model_loop: Option<LoopMode>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawNoise {
    position_std_m: Option<Spanned<f64>>,
    velocity_std_m_s: Option<Spanned<f64>>,
}

// ---------------------------------------------------------------------------------------------
// The validated scenario.

/// One controller of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    /// Kind.
    pub kind: ControllerKind,
    /// Label used in entity paths and tables (the kind's name unless given).
    pub label: String,
    /// Control order r.
    pub order: usize,
    /// Predictive time T in s.
    pub horizon_s: f64,
    /// Observer constant p0 (eq. 25).
    pub p0: f64,
    /// Start rule.
    pub start: Start,
    /// The disturbance plain NGPC assumes, in N.
    pub disturbance_n: f64,
    /// Linear PID gains (pole-matched unless given).
    pub pid: Option<PidGains>,
}

impl ControllerSpec {
    /// A controller of `kind` with the scenario file's defaults: r = 3, T = 1 s, p0 = 20, the
    /// observer started bumpless and the integral forms with their integrator at zero (as the
    /// printed laws (32), (41)), no assumed disturbance, pole-matched PID gains.
    pub fn with_defaults(kind: ControllerKind) -> Self {
        Self {
            kind,
            label: kind.name().to_owned(),
            order: 3,
            horizon_s: 1.0,
            p0: 20.0,
            start: if kind == ControllerKind::NgpcObserver {
                Start::Bumpless
            } else {
                Start::Paper
            },
            disturbance_n: 0.0,
            pid: None,
        }
    }
}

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
    /// Seed of the noise generator.
    pub seed: u64,
    /// The URDF slider.
    pub slider: SliderSpec,
    /// The plant's true parameters (URDF, then overrides, then scale).
    pub plant: DuffingParams,
    /// Coulomb friction level in N.
    pub coulomb_n: f64,
    /// Engine solver iterations.
    pub solver_iterations: usize,
    /// Further engine solver settings (the measured defaults; not part of the file format).
    pub solver: SolverSettings,
    /// Initial position in m.
    pub initial_position_m: f64,
    /// The nominal model the controllers know.
    pub nominal: DuffingParams,
    /// The controllers.
    pub controllers: Vec<ControllerSpec>,
    /// The reference.
    pub reference: Reference,
    /// Physics step in s.
    pub step_s: f64,
    /// Control period in physics steps.
    pub period_steps: u32,
    /// Duration in s.
    pub duration_s: f64,
    /// Loop mode on the model plant.
    pub model_loop: LoopMode,
    /// Measurement noise.
    pub noise: NoiseSpec,
}

/// Maximum number of controllers in one scenario.
pub const MAX_CONTROLLERS: usize = 16;

struct Ctx<'a> {
    file: &'a Path,
    text: &'a str,
}

impl Ctx<'_> {
    fn line(&self, span: Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    fn bad<T: std::fmt::Display>(
        &self,
        key: &str,
        v: &Spanned<T>,
        allowed: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError::Value {
            file: self.file.to_owned(),
            line: self.line(v.span()),
            key: key.to_owned(),
            value: v.get_ref().to_string(),
            allowed: allowed.into(),
        }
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
        let raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError::Syntax {
            file: path.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        let cx = Ctx { file: path, text };

        // Timing.
        let t = &raw.timing;
        let step_s = cx.num(
            "timing.step_s",
            &t.step_s,
            |x| x > 0.0 && x <= 0.1,
            "the physics step must be > 0 and <= 0.1 s",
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
        let duration_s = cx.num(
            "timing.duration_s",
            &t.duration_s,
            |x| x > 0.0 && x <= 1e6,
            "the duration must be > 0 and <= 1e6 s",
        )?;
        if duration_s < period_s {
            return Err(cx.bad(
                "timing.duration_s",
                &t.duration_s,
                format!("must be at least one control period ({period_s} s)"),
            ));
        }

        // Plant.
        let p = &raw.plant;
        let urdf_path = path
            .parent()
            .unwrap_or(Path::new("."))
            .join(p.urdf.get_ref());
        let slider =
            load_slider(&urdf_path, p.joint.as_deref()).map_err(|source| ScenarioError::Urdf {
                file: path.to_owned(),
                source: Box::new(source),
            })?;
        let ext = slider.extension;
        let nonneg = |x: f64| x >= 0.0;
        let scale = cx.opt(
            "plant.scale",
            &p.scale,
            1.0,
            |x| x > 0.0 && x <= 100.0,
            "the parameter scale must be > 0 and <= 100",
        )?;
        let base = DuffingParams {
            mass_kg: cx.opt(
                "plant.mass_kg",
                &p.mass_kg,
                slider.mass_kg,
                |x| x > 0.0,
                "the mass must be > 0 kg",
            )?,
            damping_ns_m: cx.opt(
                "plant.damping_ns_m",
                &p.damping_ns_m,
                slider.damping_ns_m,
                nonneg,
                "damping must be >= 0 N*s/m",
            )?,
            f1_n_m: cx.opt(
                "plant.f1_n_m",
                &p.f1_n_m,
                ext.f1_n_m.unwrap_or(0.0),
                nonneg,
                "f1 must be >= 0 N/m",
            )?,
            f3_n_m3: cx.opt(
                "plant.f3_n_m3",
                &p.f3_n_m3,
                ext.f3_n_m3.unwrap_or(0.0),
                nonneg,
                "f3 must be >= 0 N/m^3",
            )?,
            kt_n_per_u: cx.opt(
                "plant.kt_n_per_u",
                &p.kt_n_per_u,
                ext.kt_n_per_u.unwrap_or(1.0),
                |x| x != 0.0,
                "kt must be non-zero",
            )?,
        };
        let plant = base.scaled(scale);
        let coulomb_n = cx.opt(
            "plant.coulomb_n",
            &p.coulomb_n,
            ext.coulomb_n.unwrap_or(0.0),
            nonneg,
            "the Coulomb level must be >= 0 N",
        )?;
        let solver_iterations = match &p.solver_iterations {
            None => DEFAULT_SOLVER_ITERATIONS,
            Some(v) if (1..=64).contains(v.get_ref()) => *v.get_ref() as usize,
            Some(v) => {
                return Err(cx.bad(
                    "plant.solver_iterations",
                    v,
                    "must be an integer from 1 to 64",
                ));
            }
        };
        let initial_position_m = cx.opt(
            "plant.initial_position_m",
            &p.initial_position_m,
            0.0,
            |x| x >= slider.lower_m && x <= slider.upper_m,
            "must lie within the URDF joint limits",
        )?;

        // The nominal model.
        let nominal = match &raw.model {
            None => DuffingParams::PAPER,
            Some(m) => DuffingParams {
                mass_kg: cx.num(
                    "model.mass_kg",
                    &m.mass_kg,
                    |x| x > 0.0,
                    "the mass must be > 0 kg",
                )?,
                damping_ns_m: cx.num(
                    "model.damping_ns_m",
                    &m.damping_ns_m,
                    nonneg,
                    "damping must be >= 0 N*s/m",
                )?,
                f1_n_m: cx.num("model.f1_n_m", &m.f1_n_m, nonneg, "f1 must be >= 0 N/m")?,
                f3_n_m3: cx.num("model.f3_n_m3", &m.f3_n_m3, nonneg, "f3 must be >= 0 N/m^3")?,
                kt_n_per_u: cx.num(
                    "model.kt_n_per_u",
                    &m.kt_n_per_u,
                    |x| x != 0.0,
                    "kt must be non-zero (G1 = kt/m must not vanish)",
                )?,
            },
        };

        // Controllers.
        if raw.controllers.is_empty() || raw.controllers.len() > MAX_CONTROLLERS {
            return Err(ScenarioError::Value {
                file: path.to_owned(),
                line: 0,
                key: "controller".into(),
                value: format!("{} entries", raw.controllers.len()),
                allowed: format!("give 1 to {MAX_CONTROLLERS} [[controller]] tables"),
            });
        }
        let mut controllers: Vec<ControllerSpec> = Vec::new();
        for (idx, c) in raw.controllers.iter().enumerate() {
            let key = |k: &str| format!("controller[{idx}].{k}");
            if c.kind == ControllerKind::PiPredictive {
                return Err(ScenarioError::Value {
                    file: path.to_owned(),
                    line: cx.line(c.order.as_ref().map(|o| o.span()).unwrap_or(0..0)),
                    key: key("kind"),
                    value: "\"pi-predictive\"".into(),
                    allowed: "pi-predictive needs relative degree 1; the slider's position has relative degree 2 \
                              (use pid-predictive)"
                        .into(),
                });
            }
            let defaults = ControllerSpec::with_defaults(c.kind);
            let order = match &c.order {
                None => defaults.order,
                Some(v)
                    if (0..=crate::control::gains::MAX_CONTROL_ORDER as i64)
                        .contains(v.get_ref()) =>
                {
                    *v.get_ref() as usize
                }
                Some(v) => {
                    return Err(cx.bad(
                        &key("order"),
                        v,
                        format!(
                            "the control order r must be an integer from 0 to {}",
                            crate::control::gains::MAX_CONTROL_ORDER
                        ),
                    ));
                }
            };
            let horizon_s = cx.opt(
                &key("horizon_s"),
                &c.horizon_s,
                defaults.horizon_s,
                |x| x > 0.0,
                "the predictive time T must be > 0 s",
            )?;
            let p0 = cx.opt(
                &key("p0"),
                &c.p0,
                defaults.p0,
                |x| x * nominal.mass_kg.recip().signum() > 0.0,
                "p0 must be non-zero with the sign of G2 = 1/m > 0 (Lemma 1), e.g. 20",
            )?;
            let disturbance_n = cx.opt(
                &key("disturbance_n"),
                &c.disturbance_n,
                0.0,
                |_| true,
                "any finite force in N",
            )?;
            let pid = match (&c.kp, &c.ki, &c.kd) {
                (None, None, None) => None,
                (Some(kp), Some(ki), Some(kd)) => Some(PidGains {
                    kp: cx.num(&key("kp"), kp, |_| true, "finite")?,
                    ki: cx.num(&key("ki"), ki, |_| true, "finite")?,
                    kd: cx.num(&key("kd"), kd, |_| true, "finite")?,
                }),
                _ => {
                    return Err(ScenarioError::Value {
                        file: path.to_owned(),
                        line: cx.line(
                            c.kp.as_ref()
                                .or(c.ki.as_ref())
                                .or(c.kd.as_ref())
                                .map(|v| v.span())
                                .unwrap_or(0..0),
                        ),
                        key: key("kp/ki/kd"),
                        value: "partly given".into(),
                        allowed: "give all three of kp, ki, kd, or none (pole-matched tuning)"
                            .into(),
                    });
                }
            };
            if pid.is_some() && c.kind != ControllerKind::Pid {
                return Err(ScenarioError::Value {
                    file: path.to_owned(),
                    line: cx.line(c.kp.as_ref().map(|v| v.span()).unwrap_or(0..0)),
                    key: key("kp"),
                    value: "given".into(),
                    allowed: format!("kp, ki, kd are for kind = \"pid\", not \"{}\"", c.kind),
                });
            }
            let label = c.label.clone().unwrap_or_else(|| c.kind.name().to_owned());
            if label.is_empty()
                || !label
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
            {
                return Err(ScenarioError::Value {
                    file: path.to_owned(),
                    line: 0,
                    key: key("label"),
                    value: format!("{label:?}"),
                    allowed: "letters, digits, '-' and '_' only (it is an entity path part)".into(),
                });
            }
            if controllers.iter().any(|o| o.label == label) {
                return Err(ScenarioError::Value {
                    file: path.to_owned(),
                    line: 0,
                    key: key("label"),
                    value: format!("{label:?}"),
                    allowed: "each controller needs a distinct label (set `label` to tell two of one kind apart)".into(),
                });
            }
            let start = c.start.unwrap_or(defaults.start);
            let spec = ControllerSpec {
                kind: c.kind,
                label,
                order,
                horizon_s,
                p0,
                start,
                disturbance_n,
                pid,
            };
            // Build it once now, so gain and model errors surface here with the key.
            if let Err(e) = build_controller(&spec, &nominal) {
                let v = c.order.as_ref().map(|o| o.span()).unwrap_or(0..0);
                return Err(ScenarioError::Value {
                    file: path.to_owned(),
                    line: if v.is_empty() { 0 } else { cx.line(v) },
                    key: key("kind"),
                    value: format!("\"{}\"", spec.kind),
                    allowed: e.to_string(),
                });
            }
            controllers.push(spec);
        }

        // Reference.
        let r = &raw.reference;
        let amplitude_m = cx.num(
            "reference.amplitude_m",
            &r.amplitude_m,
            |x| x.abs() <= 1.0,
            "the amplitude must be within ±1 m",
        )?;
        let initial_m = cx.opt(
            "reference.initial_m",
            &r.initial_m,
            0.0,
            |x| x.abs() <= 1.0,
            "within ±1 m",
        )?;
        let reference = match r.kind {
            RawRefKind::Step => Reference::Step {
                amplitude_m,
                time_s: cx.opt(
                    "reference.time_s",
                    &r.time_s,
                    0.0,
                    |x| x >= 0.0,
                    "the step time must be >= 0 s",
                )?,
                initial_m,
            },
            RawRefKind::SmoothStep => Reference::SmoothStep {
                amplitude_m,
                start_s: cx.opt(
                    "reference.time_s",
                    &r.time_s,
                    0.0,
                    |x| x >= 0.0,
                    "the start time must be >= 0 s",
                )?,
                duration_s: match &r.duration_s {
                    Some(v) => cx.num(
                        "reference.duration_s",
                        v,
                        |x| x > 0.0,
                        "the transition must last > 0 s",
                    )?,
                    None => {
                        return Err(ScenarioError::Value {
                            file: path.to_owned(),
                            line: cx.line(r.amplitude_m.span()),
                            key: "reference.duration_s".into(),
                            value: "missing".into(),
                            allowed: "a smooth-step needs duration_s > 0".into(),
                        });
                    }
                },
                initial_m,
            },
            RawRefKind::Sine => Reference::Sine {
                amplitude_m,
                frequency_hz: cx.opt(
                    "reference.frequency_hz",
                    &r.frequency_hz,
                    1.0,
                    |x| x >= 0.0,
                    "the frequency must be >= 0 Hz",
                )?,
                phase_rad: cx.opt("reference.phase_rad", &r.phase_rad, 0.0, |_| true, "finite")?,
                offset_m: initial_m,
            },
        };

        let noise = match &raw.noise {
            None => NoiseSpec::default(),
            Some(n) => NoiseSpec {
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
            },
        };

        let model_loop = t.model_loop.unwrap_or_default();
        if model_loop == LoopMode::Continuous && noise != NoiseSpec::default() {
            return Err(ScenarioError::Value {
                file: path.to_owned(),
                line: 0,
                key: "noise".into(),
                value: "given".into(),
                allowed: "measurement noise needs timing.model_loop = \"sampled\" (the continuous loop has no samples to corrupt)".into(),
            });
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
            seed: raw.seed,
            slider,
            plant,
            coulomb_n,
            solver_iterations,
            solver: SolverSettings::default(),
            initial_position_m,
            nominal,
            controllers,
            reference,
            step_s,
            period_steps: n as u32,
            duration_s,
            model_loop,
            noise,
        })
    }

    /// Control period in s.
    pub fn period_s(&self) -> f64 {
        self.step_s * self.period_steps as f64
    }

    /// The engine plant of this scenario.
    pub fn engine_plant(&self) -> EnginePlant {
        let mut spec = self.slider.clone();
        // The engine takes mass and damping from the description: apply overrides and scale.
        let s = self.plant.mass_kg / spec.mass_kg;
        spec.mass_kg = self.plant.mass_kg;
        spec.inertia = spec.inertia.map(|v| v * s);
        spec.damping_ns_m = self.plant.damping_ns_m;
        let mut cfg = EngineConfig::from_spec(spec, self.step_s);
        cfg.f1_n_m = self.plant.f1_n_m;
        cfg.f3_n_m3 = self.plant.f3_n_m3;
        cfg.kt_n_per_u = self.plant.kt_n_per_u;
        cfg.coulomb_n = self.coulomb_n;
        cfg.nominal = self.nominal;
        cfg.solver_iterations = self.solver_iterations;
        cfg.solver = self.solver;
        cfg.initial_position_m = self.initial_position_m;
        EnginePlant::new(cfg)
    }

    /// The model plant of this scenario (same true parameters, ideal Coulomb friction).
    pub fn model_plant(&self) -> ModelPlant {
        let mut cfg = ModelPlantConfig::new(self.plant, self.step_s);
        cfg.nominal = self.nominal;
        cfg.coulomb_n = self.coulomb_n;
        cfg.effort_limit_n = self.slider.effort_n;
        cfg.initial_position_m = self.initial_position_m;
        ModelPlant::new(cfg)
    }

    /// A plant of either kind.
    pub fn plant(&self, kind: PlantKind) -> Box<dyn Plant> {
        match kind {
            PlantKind::Engine => Box::new(self.engine_plant()),
            PlantKind::Model => Box::new(self.model_plant()),
        }
    }
}

/// Builds a controller for the slider's nominal model.
pub fn build_controller(
    spec: &ControllerSpec,
    nominal: &DuffingParams,
) -> Result<Box<dyn Controller>, crate::control::ControlError> {
    let model = DuffingModel::new(*nominal)?;
    let gains = Gains::new(2, spec.order, spec.horizon_s)?;
    Ok(match spec.kind {
        ControllerKind::Ngpc => Box::new(Ngpc::new(
            model,
            gains,
            DisturbanceMode::Known {
                b_n: spec.disturbance_n,
            },
        )?),
        ControllerKind::NgpcObserver => Box::new(Ngpc::new(
            model,
            gains,
            DisturbanceMode::Observer {
                p0: spec.p0,
                start: spec.start,
            },
        )?),
        ControllerKind::NgpcIntegral => Box::new(Ngpc::new(
            model,
            gains,
            DisturbanceMode::Integral {
                p0: spec.p0,
                start: spec.start,
            },
        )?),
        ControllerKind::PidPredictive => {
            Box::new(PidPredictive::new(&model, &gains, spec.p0, spec.start)?)
        }
        ControllerKind::Pid => {
            let g = match spec.pid {
                Some(g) => g,
                None => PidGains::pole_matched(nominal, &gains, spec.p0)?,
            };
            Box::new(LinearPid::new(g)?)
        }
        ControllerKind::PiPredictive => {
            return Err(crate::control::ControlError::RelativeDegree {
                kind: spec.kind,
                needed: 1,
                got: 2,
            });
        }
    })
}
