//! An arm scenario: a serial-chain URDF driven by the joint-space controllers, recognised by
//! `[model] kind = "rigid-chain"` (the nominal model is the chain's rigid-body dynamics,
//! computed from a URDF).
//!
//! ```toml
//! seed = 0                         # the sensors' noise (the same seed, the same run)
//!
//! [plant]
//! urdf = "../two-link-arm.urdf"
//! joints = ["shoulder", "elbow"]   # the controlled joints, base to tip (default: all that move)
//! lock = { finger = 0.0 }          # joints held at a position
//! start = [0.0, 0.0]               # the start pose, rad or m per controlled joint
//! friction = true                  # the URDF's <dynamics friction> (engine plant)
//! damping = true                   # the URDF's <dynamics damping>
//! limits = true                    # the URDF's joint limits (engine plant)
//! payload = { link = "link2", mass_kg = 0.5, com_m = [0.5, 0.0, 0.0], at_s = 1.0 }
//!
//! [model]
//! kind = "rigid-chain"
//! urdf = "other.urdf"              # the nominal from another file (default: the plant's)
//! mass_scale = 1.0                 # every link's mass and inertia scaled (a stated error)
//! payload = { link = "link2", mass_kg = 0.1, com_m = [0.5, 0.0, 0.0] }
//!
//! [[controller]]
//! kind = "ngpc"                    # ngpc, ngpc-observer, ngpc-integral, pid-predictive, pid
//! order = 3                        # the paper's r (default 3)
//! horizon_s = 1.0                  # the paper's T, one for all or one per joint
//! observer_rate = 20.0             # 1/s, one for all or one per joint: x_i = 1/(rate_i·M_ii(start)) (default 20)
//!
//! [reference.shoulder]             # one per joint; a joint without one holds its start
//! kind = "quintic"                 # step, smooth-step, sine, quintic, table
//! target = 0.5
//! duration_s = 1.0
//!
//! [[load]]
//! joint = "elbow"                  # the slider's load kinds, in N·m (N) on that joint
//! kind = "step"
//! time_s = 2.0
//! force_n = 0.5
//!
//! [sensor.shoulder]                # what the controller sees of a joint, in its units
//! counts_per_rev = 4096            # an encoder (counts_per_m for a prismatic joint)
//! position_std = 1e-4              # noise, rad; position_bias, velocity_std, velocity_bias
//! velocity = "backward-difference" # measured (default), backward-difference, filtered-difference
//! delay_ticks = 1                  # [sensor.all]: every joint without its own table
//!
//! [timing]
//! step_s = 0.001
//! control_period_s = 0.001
//! duration_s = 4.0
//! model_loop = "sampled"           # the model plant's loop; a sensor model needs "sampled"
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use super::error::{self, ScenarioError};
use super::read::{Ctx, Entries, RawTable, quoted};
use super::timing;
use ngpc_core::arm::linalg::Vec8;
use ngpc_core::arm::{
    ArmDesign, ArmForm, JointPid, ObserverBound, observer_bound_per_joint, pole_matched_pid,
};
use ngpc_core::reference::Reference;
use ngpc_core::rigid::{Chain, JointKind, MAX_DOF};
use ngpc_sim::LoopMode;
use ngpc_sim::arm::JointReference;
use ngpc_sim::control::Gains;
use ngpc_sim::input::Num;
use ngpc_sim::plant::urdf::{ArmOptions, load_arm};
use ngpc_sim::plant::{ArmSpec, LoadProfile};
use ngpc_sim::sensor::SensorSpec;

/// The `[model] kind` of an arm scenario.
pub const ARM_MODEL_KIND: &str = "rigid-chain";

/// The largest control order r an arm controller takes (r from 1).
pub const MAX_ARM_ORDER: usize = 12;

/// The longest predictive time T an arm controller takes, s.
pub const MAX_ARM_HORIZON_S: f64 = 1000.0;

/// The default observer rate, 1/s.
pub const DEFAULT_OBSERVER_RATE: f64 = 20.0;

/// Poses sampled for the bounds of M over the joint ranges.
pub const BOUND_SAMPLES: usize = 512;

/// The joint velocity assumed where the URDF states none (0), rad/s or m/s.
pub const DEFAULT_VELOCITY_LIMIT: f64 = 2.0;

/// Whether the text's `[model]` is `kind = "rigid-chain"`.
pub fn is_arm(text: &str) -> bool {
    text.contains(ARM_MODEL_KIND)
        && toml::from_str::<toml::Table>(text).ok().is_some_and(|t| {
            t.get("model")
                .and_then(|m| m.get("kind"))
                .and_then(|k| k.as_str())
                == Some(ARM_MODEL_KIND)
        })
}

/// A payload: a point mass at a link, picked up at a time (the plant's) or known from the start
/// (the model's).
#[derive(Clone, Debug, PartialEq)]
pub struct Payload {
    /// The link's name.
    pub link: String,
    /// Its mass, kg.
    pub mass_kg: f64,
    /// Where it sits in the link's frame, m.
    pub com_m: [f64; 3],
    /// When it is picked up, s (0: from the start).
    pub at_s: f64,
}

/// One controller of an arm scenario, designed.
#[derive(Clone, Debug)]
pub struct ArmControllerSpec {
    /// Its label (its kind unless given).
    pub label: String,
    /// The law.
    pub form: ArmForm,
    /// The paper's r.
    pub order: usize,
    /// The paper's T per joint, s.
    pub horizon_s: Vec<f64>,
    /// The observer rate asked for, 1/s.
    pub observer_rate: f64,
    /// The gains.
    pub design: ArmDesign,
    /// The bounds of M over the ranges and what X guarantees.
    pub bound: ObserverBound,
}

/// A validated arm scenario.
#[derive(Clone, Debug)]
pub struct ArmScenario {
    /// Name (the file stem unless given).
    pub name: String,
    /// Free text.
    pub description: String,
    /// The file.
    pub source: PathBuf,
    /// FNV-1a of the text.
    pub text_hash: u64,
    /// The plant's arm, from its URDF.
    pub spec: ArmSpec,
    /// The true chain at the start (the plant's URDF, a payload at 0 s included).
    pub plant_chain: Chain,
    /// The true chain from a time on (a payload picked up then).
    pub picked_up: Option<(f64, Chain)>,
    /// The plant's payload as written.
    pub payload: Option<Payload>,
    /// The nominal chain the controllers know.
    pub nominal: Chain,
    /// How the nominal was made, in words.
    pub nominal_source: String,
    /// The URDF's joint friction on (engine plant).
    pub friction: bool,
    /// The URDF's joint damping on.
    pub damping: bool,
    /// The URDF's joint limits on (engine plant).
    pub limits: bool,
    /// The engine's Gauss–Seidel passes over the joint constraints (`[plant] solver_passes`).
    pub solver_passes: usize,
    /// The start pose.
    pub start: Vec8,
    /// The controllers.
    pub controllers: Vec<ArmControllerSpec>,
    /// One reference per joint.
    pub references: Vec<JointReference>,
    /// One load profile per joint.
    pub loads: Vec<LoadProfile>,
    /// Physics step, s.
    pub step_s: f64,
    /// Control period in physics steps.
    pub period_steps: u32,
    /// Length, s.
    pub duration_s: f64,
    /// The model plant's loop.
    pub model_loop: LoopMode,
    /// What the URDF or the reader warns of.
    pub warnings: Vec<String>,
    /// The URDF files the runs are made from: the plant's, then the model's where it is
    /// another file.
    pub urdfs: Vec<PathBuf>,
    /// The `--set` overrides it was read with, each as `key = value` (none: the file as
    /// written).
    pub set: Vec<String>,
    /// What the controller sees of each joint (`[sensor.<joint>]`; ideal where none is given).
    pub sensors: Vec<SensorSpec>,
    /// The seed of the sensors' noise.
    pub seed: u64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawArm {
    name: Option<String>,
    description: Option<String>,
    #[serde(default)]
    seed: u64,
    plant: Spanned<RawTable>,
    model: Spanned<RawTable>,
    #[serde(rename = "controller")]
    controllers: Spanned<Vec<Spanned<RawTable>>>,
    #[serde(default)]
    reference: BTreeMap<Spanned<String>, Spanned<RawTable>>,
    timing: timing::RawTiming,
    #[serde(rename = "load", default)]
    loads: Vec<Spanned<RawTable>>,
    #[serde(default)]
    sensor: BTreeMap<Spanned<String>, Spanned<RawTable>>,
}

impl ArmScenario {
    /// Reads and validates an arm scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::parse(&super::read_file(path)?, path)
    }

    /// Validates arm scenario text; `path` names it and resolves its URDFs.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let raw: RawArm = toml::from_str(text).map_err(|e| ScenarioError::Syntax {
            file: path.to_owned(),
            message: error::toml_error(text, &e),
        })?;
        let mut cx = Ctx::of(path, text);
        let t = timing::timing(&cx, &raw.timing)?;
        cx.period_s = t.period_s();
        cx.step_s = t.step_s;
        cx.duration_s = t.duration_s;
        let cx = cx;
        let plant = read_plant(&cx, raw.plant)?;
        let n = plant.spec.dof();
        let (nominal, nominal_source, model_file) = read_model(&cx, raw.model, &plant.spec)?;
        let names: Vec<&str> = plant.spec.joints.iter().map(|j| j.name.as_str()).collect();
        let references = read_references(&cx, raw.reference, &names, &plant.start)?;
        let loads = read_loads(&cx, raw.loads, &names)?;
        let sensors = super::arm_sensor::read_sensors(&cx, raw.sensor, &plant.spec)?;
        if t.model_loop == LoopMode::Continuous && sensors.iter().any(|s| !s.is_ideal()) {
            let at = text.find("[sensor").unwrap_or(0);
            return Err(cx.err(
                cx.line(at..at + 1),
                "sensor",
                "given",
                "a sensor model (noise, encoder, estimated velocity, bias, delay) needs \
                 timing.model_loop = \"sampled\" (the continuous loop has no samples to corrupt)",
            ));
        }
        let mut warnings = plant.warnings.clone();
        warnings.extend(beyond_limits(&cx, &plant.spec, &references));
        let controllers =
            read_controllers(&cx, raw.controllers, &plant.spec, &nominal, &plant.start)?;
        let name = raw.name.unwrap_or_else(|| {
            path.file_stem()
                .map_or("arm".to_owned(), |s| s.to_string_lossy().into_owned())
        });
        let _ = n;
        Ok(ArmScenario {
            name,
            description: raw.description.unwrap_or_default(),
            source: path.to_owned(),
            text_hash: super::fnv1a(text.as_bytes()),
            plant_chain: plant.chain,
            picked_up: plant.picked_up,
            payload: plant.payload,
            spec: plant.spec,
            nominal,
            nominal_source,
            friction: plant.friction,
            damping: plant.damping,
            limits: plant.limits,
            solver_passes: plant.passes,
            start: plant.start,
            controllers,
            references,
            loads,
            step_s: t.step_s,
            period_steps: t.period_steps,
            duration_s: t.duration_s,
            model_loop: t.model_loop,
            warnings,
            urdfs: std::iter::once(plant.urdf).chain(model_file).collect(),
            set: Vec::new(),
            sensors,
            seed: raw.seed,
        })
    }

    /// The controlled joints' names, base to tip.
    pub fn joint_names(&self) -> Vec<&str> {
        self.spec.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// The lines `ngpc run` prints above its table: the arm, the model, each observer's bound.
    pub fn describe(&self) -> Vec<String> {
        let mut out = vec![format!(
            "arm: {} ({} joints: {}), friction {}, damping {}, limits {}",
            self.spec.name,
            self.spec.dof(),
            self.joint_names().join(", "),
            on(self.friction),
            on(self.damping),
            on(self.limits),
        )];
        if let Some(p) = &self.payload {
            out.push(format!(
                "payload: {} kg at link {} from t = {} s",
                Num(p.mass_kg),
                p.link,
                Num(p.at_s)
            ));
        }
        out.push(format!("nominal: {}", self.nominal_source));
        if !self.set.is_empty() {
            out.push(format!("set: {}", self.set.join(", ")));
        }
        for (j, s) in self.spec.joints.iter().zip(&self.sensors) {
            if let Some(d) = super::arm_sensor::describe(s, j.kind) {
                out.push(format!("sensor {}: {d}", j.name));
            }
        }
        for c in self.controllers.iter().filter(|c| c.form.has_estimate()) {
            let b = &c.bound;
            out.push(format!(
                "{}: M over the joint ranges ({} poses): eigenvalues {}..{}; X = 1/({} /s · M_ii(start)); \
                 guaranteed observer rate {} /s; ref. [30]'s condition at the velocity limits: \
                 min Γ = {} ({})",
                c.label,
                b.samples,
                sig(b.m_min),
                sig(b.m_max),
                Num(c.observer_rate),
                sig(b.rate),
                sig(b.gamma_30),
                if b.gamma_30 > 0.0 { "holds" } else { "not shown there" }
            ));
        }
        out
    }
}

fn on(b: bool) -> &'static str {
    if b { "on" } else { "off" }
}

fn sig(x: f64) -> String {
    ngpc_sim::numbers::sig_text(x, 4)
}

struct Plant {
    urdf: PathBuf,
    passes: usize,
    spec: ArmSpec,
    chain: Chain,
    picked_up: Option<(f64, Chain)>,
    payload: Option<Payload>,
    friction: bool,
    damping: bool,
    limits: bool,
    start: Vec8,
    warnings: Vec<String>,
}

const PLANT_KEYS: [&str; 9] = [
    "urdf",
    "joints",
    "lock",
    "start",
    "friction",
    "damping",
    "limits",
    "payload",
    "solver_passes",
];

/// The most Gauss–Seidel passes `solver_passes` may ask of the engine.
pub const MAX_SOLVER_PASSES: i64 = 1000;

fn resolve(cx: &Ctx<'_>, rel: &str) -> PathBuf {
    cx.file.parent().unwrap_or(Path::new(".")).join(rel)
}

fn bool_key(e: &mut Entries<'_>, k: &str, default: bool) -> Result<bool, ScenarioError> {
    match e.map.remove(k) {
        None => Ok(default),
        Some(v) => v.get_ref().as_bool().ok_or_else(|| {
            e.cx.syntax(
                v.span(),
                format!(
                    "`{}`: invalid type: {}, expected a boolean",
                    e.key(k),
                    v.get_ref().type_str()
                ),
            )
        }),
    }
}

fn urdf_err(
    cx: &Ctx<'_>,
    line: usize,
    key: &'static str,
    err: ngpc_sim::plant::urdf::UrdfError,
) -> ScenarioError {
    ScenarioError::Urdf {
        file: cx.file.to_owned(),
        line,
        key,
        source: Box::new(err),
    }
}

fn read_plant(cx: &Ctx<'_>, table: Spanned<RawTable>) -> Result<Plant, ScenarioError> {
    let mut e = Entries::new(cx, "plant", table);
    let urdf = e.string("urdf")?.ok_or_else(|| {
        cx.err(
            e.line,
            "plant.urdf",
            "missing",
            "an arm needs its URDF: urdf = \"path/relative/to/this/file.urdf\"",
        )
    })?;
    let urdf_line = cx.line(urdf.span());
    let joints = e.strings("joints")?;
    let lock = read_lock(&mut e)?;
    let start_v = e.map.remove("start");
    let friction = bool_key(&mut e, "friction", true)?;
    let damping = bool_key(&mut e, "damping", true)?;
    let limits = bool_key(&mut e, "limits", true)?;
    let payload_v = e.map.remove("payload");
    let passes = e
        .int_in(
            "solver_passes",
            1..=MAX_SOLVER_PASSES,
            &format!("the engine's Gauss–Seidel passes over the joint constraints: 1 to {MAX_SOLVER_PASSES} (default {})", ngpc_sim::plant::arm_engine::DEFAULT_PGS_ITERATIONS),
        )?
        .map_or(ngpc_sim::plant::arm_engine::DEFAULT_PGS_ITERATIONS, |p| p as usize);
    e.finish(&PLANT_KEYS, "an arm's plant")?;
    let opts = ArmOptions {
        joints: (!joints.is_empty()).then_some(joints),
        locked: lock,
        tip: None,
    };
    let urdf_path = resolve(cx, urdf.get_ref());
    let (spec, warnings) =
        load_arm(&urdf_path, &opts).map_err(|err| urdf_err(cx, urdf_line, "urdf", err))?;
    let n = spec.dof();
    let start = read_start(cx, start_v, &spec)?;
    let payload = match payload_v {
        None => None,
        Some(v) => Some(read_payload(cx, "plant.payload", v, &spec, true)?),
    };
    let (chain, picked_up) = match &payload {
        Some(p) if p.at_s > 0.0 => (
            spec.chain,
            Some((p.at_s, with_payload(&spec, &spec.chain, p))),
        ),
        Some(p) => (with_payload(&spec, &spec.chain, p), None),
        None => (spec.chain, None),
    };
    let _ = n;
    Ok(Plant {
        urdf: urdf_path,
        passes,
        spec,
        chain,
        picked_up,
        payload,
        friction,
        damping,
        limits,
        start,
        warnings,
    })
}

fn read_lock(e: &mut Entries<'_>) -> Result<Vec<(String, f64)>, ScenarioError> {
    let Some(v) = e.map.remove("lock") else {
        return Ok(Vec::new());
    };
    let Some(t) = v.get_ref().as_table() else {
        return Err(e.cx.syntax(
            v.span(),
            "`plant.lock`: expected a table of joint = position, e.g. lock = { finger = 0.0 }",
        ));
    };
    let mut out = Vec::new();
    for (k, x) in t {
        let pos = x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
        match pos {
            Some(p) if p.is_finite() => out.push((k.clone(), p)),
            _ => {
                return Err(e.cx.err_at(
                    v.span(),
                    &format!("plant.lock.{k}"),
                    x.to_string(),
                    "a finite position in rad (m for a prismatic joint)",
                ));
            }
        }
    }
    Ok(out)
}

fn numbers(v: &toml::Value) -> Option<Vec<f64>> {
    v.as_array()?
        .iter()
        .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
        .collect()
}

fn read_start(
    cx: &Ctx<'_>,
    v: Option<Spanned<toml::Value>>,
    spec: &ArmSpec,
) -> Result<Vec8, ScenarioError> {
    let n = spec.dof();
    let mut start = [0.0; MAX_DOF];
    let Some(v) = v else {
        // 0, or the nearest limit where 0 is outside the range.
        for (i, j) in spec.joints.iter().enumerate() {
            if let Some([lo, hi]) = j.limits {
                start[i] = 0.0f64.clamp(lo, hi);
            }
        }
        return Ok(start);
    };
    let xs = numbers(v.get_ref()).filter(|x| x.len() == n && x.iter().all(|v| v.is_finite()));
    let Some(xs) = xs else {
        return Err(cx.err_at(
            v.span(),
            "plant.start",
            v.get_ref().to_string(),
            format!(
                "the start pose: {n} finite numbers, one per controlled joint ({})",
                spec.joints
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    };
    for (i, (x, j)) in xs.iter().zip(&spec.joints).enumerate() {
        if let Some([lo, hi]) = j.limits
            && !(lo..=hi).contains(x)
        {
            return Err(cx.err_at(
                v.span(),
                &format!("plant.start[{i}]"),
                Num(*x).to_string(),
                format!(
                    "joint `{}` moves within its URDF limits, {} to {}",
                    j.name,
                    Num(lo),
                    Num(hi)
                ),
            ));
        }
        start[i] = *x;
    }
    Ok(start)
}

/// The body a link rides on and its pose there: a controlled joint's child link is its body
/// (the payload's `com_m` is in that link's frame).
fn body_of(spec: &ArmSpec, link: &str) -> Option<usize> {
    spec.joints.iter().position(|j| j.link == link)
}

fn read_payload(
    cx: &Ctx<'_>,
    key: &str,
    v: Spanned<toml::Value>,
    spec: &ArmSpec,
    with_time: bool,
) -> Result<Payload, ScenarioError> {
    let allowed: &[&str] = if with_time {
        &["link", "mass_kg", "com_m", "at_s"]
    } else {
        &["link", "mass_kg", "com_m"]
    };
    let Some(t) = v.get_ref().as_table() else {
        return Err(cx.syntax(
            v.span(),
            format!(
                "`{key}`: expected a table {{ link = \"...\", mass_kg = ..., com_m = [x, y, z] }}"
            ),
        ));
    };
    if let Some(k) = t.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(cx.syntax(
            v.span(),
            format!(
                "unknown field `{k}` in `{key}`, expected one of {}",
                quoted(allowed)
            ),
        ));
    }
    let links: Vec<&str> = spec.joints.iter().map(|j| j.link.as_str()).collect();
    let link = t.get("link").and_then(|l| l.as_str()).unwrap_or("");
    if body_of(spec, link).is_none() {
        return Err(cx.err_at(
            v.span(),
            &format!("{key}.link"),
            format!("\"{link}\""),
            format!("a link a controlled joint moves: one of {}", quoted(&links)),
        ));
    }
    let num = |k: &str| {
        t.get(k)
            .and_then(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
    };
    let mass_kg = num("mass_kg")
        .filter(|m| m.is_finite() && *m >= 0.0 && *m <= 1e4)
        .ok_or_else(|| {
            cx.err_at(
                v.span(),
                &format!("{key}.mass_kg"),
                t.get("mass_kg")
                    .map_or("missing".to_owned(), |x| x.to_string()),
                "the payload's mass in kg, 0 to 1e4",
            )
        })?;
    let com_m = match t.get("com_m") {
        None => [0.0; 3],
        Some(c) => match numbers(c) {
            Some(x) if x.len() == 3 && x.iter().all(|v| v.is_finite() && v.abs() <= 100.0) => {
                [x[0], x[1], x[2]]
            }
            _ => {
                return Err(cx.err_at(
                    v.span(),
                    &format!("{key}.com_m"),
                    c.to_string(),
                    "where it sits in the link's frame: [x, y, z] in m, each within ±100",
                ));
            }
        },
    };
    let at_s = num("at_s").unwrap_or(0.0);
    if !(0.0..cx.duration_s).contains(&at_s) {
        return Err(cx.err_at(
            v.span(),
            &format!("{key}.at_s"),
            Num(at_s).to_string(),
            format!(
                "when it is picked up: 0 to before the end of the run ({} s)",
                Num(cx.duration_s)
            ),
        ));
    }
    Ok(Payload {
        link: link.to_owned(),
        mass_kg,
        com_m,
        at_s,
    })
}

/// The chain with a point mass added to the body of the payload's link.
fn with_payload(spec: &ArmSpec, chain: &Chain, p: &Payload) -> Chain {
    let i = body_of(spec, &p.link).unwrap_or(0);
    chain.with_point_mass(i, p.mass_kg, p.com_m)
}

fn read_model(
    cx: &Ctx<'_>,
    table: Spanned<RawTable>,
    plant: &ArmSpec,
) -> Result<(Chain, String, Option<PathBuf>), ScenarioError> {
    let mut e = Entries::new(cx, "model", table);
    let _ = e.string("kind")?;
    let other = e.string("urdf")?;
    let scale = e.opt_num(
        "mass_scale",
        1.0,
        |x| x > 0.0 && x <= 100.0,
        "every link's mass and inertia scaled by it: > 0 and <= 100",
    )?;
    let payload_v = e.map.remove("payload");
    e.finish(
        &["kind", "urdf", "mass_scale", "payload"],
        "a rigid-chain model",
    )?;
    let mut words = Vec::new();
    let mut model_file = None;
    let (spec, chain) = match &other {
        None => {
            words.push("the plant's URDF".to_owned());
            (plant.clone(), plant.chain)
        }
        Some(u) => {
            let names: Vec<String> = plant.joints.iter().map(|j| j.name.clone()).collect();
            let opts = ArmOptions {
                joints: Some(names),
                locked: plant.locked.clone(),
                tip: None,
            };
            let file = resolve(cx, u.get_ref());
            let (s, _) = load_arm(&file, &opts)
                .map_err(|err| urdf_err(cx, cx.line(u.span()), "urdf", err))?;
            model_file = Some(file);
            words.push(format!("the URDF {}", u.get_ref()));
            let c = s.chain;
            (s, c)
        }
    };
    let mut chain = chain;
    if scale != 1.0 {
        chain = chain.scaled(scale);
        words.push(format!("masses and inertias × {}", Num(scale)));
    }
    if let Some(v) = payload_v {
        let p = read_payload(cx, "model.payload", v, &spec, false)?;
        chain = with_payload(&spec, &chain, &p);
        words.push(format!("a {} kg payload at {}", Num(p.mass_kg), p.link));
    }
    Ok((chain, words.join(", "), model_file))
}

const REFERENCE_KINDS: [&str; 5] = ["step", "smooth-step", "sine", "quintic", "table"];

fn read_references(
    cx: &Ctx<'_>,
    tables: BTreeMap<Spanned<String>, Spanned<RawTable>>,
    names: &[&str],
    start: &Vec8,
) -> Result<Vec<JointReference>, ScenarioError> {
    let mut out: Vec<JointReference> = (0..names.len())
        .map(|i| {
            JointReference::Path(Reference::Step {
                amplitude: 0.0,
                time_s: 0.0,
                initial: start[i],
            })
        })
        .collect();
    for (joint, table) in tables {
        let Some(i) = names.iter().position(|n| *n == joint.get_ref().as_str()) else {
            return Err(cx.err_at(
                joint.span(),
                &format!("reference.{}", joint.get_ref()),
                "a table",
                format!("a reference per controlled joint: one of {}", quoted(names)),
            ));
        };
        let mut e = Entries::new(cx, format!("reference.{}", joint.get_ref()), table);
        let kind = e
            .choice(
                "kind",
                |s| REFERENCE_KINDS.iter().find(|k| **k == s).copied(),
                &REFERENCE_KINDS,
            )?
            .ok_or_else(|| {
                cx.err(
                    e.line,
                    &e.key("kind"),
                    "missing",
                    format!(
                        "a reference needs a kind: one of {}",
                        quoted(&REFERENCE_KINDS)
                    ),
                )
            })?
            .into_inner();
        let (r, keys) = one_reference(&mut e, kind, start[i])?;
        e.finish(keys, &format!("a {kind} reference"))?;
        out[i] = r;
    }
    Ok(out)
}

/// One joint's `[reference.<joint>]` of `kind`, from the joint's start `from`, with the keys
/// its kind has.
fn one_reference(
    e: &mut Entries<'_>,
    kind: &str,
    from: f64,
) -> Result<(JointReference, &'static [&'static str]), ScenarioError> {
    let cx = e.cx;
    let in_run = format!(
        "from 0 s to before the end of the run ({} s)",
        Num(cx.duration_s)
    );
    let during = |x: f64| (0.0..cx.duration_s).contains(&x);
    let level = "a joint position in rad (m for a prismatic joint), within ±100";
    let (r, keys): (JointReference, &[&str]) = match kind {
        "step" | "smooth-step" | "sine" => {
            let amplitude = e.opt_num("amplitude", 0.0, |x| x.abs() <= 100.0, level)?;
            let r = match kind {
                "step" => Reference::Step {
                    amplitude,
                    time_s: e.opt_num("time_s", 0.0, during, &in_run)?,
                    initial: from,
                },
                "smooth-step" => Reference::SmoothStep {
                    amplitude,
                    start_s: e.opt_num("time_s", 0.0, during, &in_run)?,
                    duration_s: e.opt_num(
                        "duration_s",
                        1.0,
                        |x| x > 0.0 && x <= cx.duration_s,
                        "the transition's length: > 0 s, at most the run's",
                    )?,
                    initial: from,
                },
                _ => Reference::Sine {
                    amplitude,
                    frequency_hz: e.opt_num(
                        "frequency_hz",
                        1.0,
                        |x| x > 0.0 && x < cx.control_nyquist_hz(),
                        &format!(
                            "> 0 Hz and below the control rate's Nyquist frequency ({} Hz)",
                            Num(cx.control_nyquist_hz())
                        ),
                    )?,
                    phase_rad: e.opt_num(
                        "phase_rad",
                        0.0,
                        |x| x.abs() <= 1e3,
                        "a phase in rad, within ±1000",
                    )?,
                    offset: from,
                },
            };
            let keys: &[&str] = match kind {
                "step" => &["kind", "amplitude", "time_s"],
                "smooth-step" => &["kind", "amplitude", "time_s", "duration_s"],
                _ => &["kind", "amplitude", "frequency_hz", "phase_rad"],
            };
            (JointReference::Path(r), keys)
        }
        "quintic" => {
            let to = e.need_f64(
                "target",
                "a quintic needs its target (rad, or m for a prismatic joint)",
            )?;
            let to = cx.num(&e.key("target"), &to, |x| x.abs() <= 100.0, level)?;
            (
                JointReference::Quintic {
                    from,
                    to,
                    start_s: e.opt_num("time_s", 0.0, during, &in_run)?,
                    duration_s: e.opt_num(
                        "duration_s",
                        1.0,
                        |x| x > 0.0 && x <= cx.duration_s,
                        "the motion's length: > 0 s, at most the run's",
                    )?,
                },
                &["kind", "target", "time_s", "duration_s"],
            )
        }
        _ => (read_table(e)?, &["kind", "time_s", "value"]),
    };
    Ok((r, keys))
}

/// A warning for each reference that leaves its joint's URDF limits (sampled at 1000 times over
/// the run): the engine's joint stops at its limit, so the error there cannot close.
fn beyond_limits(cx: &Ctx<'_>, spec: &ArmSpec, refs: &[JointReference]) -> Vec<String> {
    let mut out = Vec::new();
    for (j, r) in spec.joints.iter().zip(refs) {
        let Some([lo, hi]) = j.limits else {
            continue;
        };
        let (a, b) = (0..=1000)
            .map(|k| r.sample(cx.duration_s * k as f64 / 1000.0).d[0])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                (a.min(y), b.max(y))
            });
        if a < lo || b > hi {
            out.push(format!(
                "{}: reference.{} spans {} to {}, beyond the joint's URDF limits {} to {}: on \
                 the engine plant the joint stops at its limit and the error there stays",
                cx.file.display(),
                j.name,
                Num(a),
                Num(b),
                Num(lo),
                Num(hi)
            ));
        }
    }
    out
}

fn read_table(e: &mut Entries<'_>) -> Result<JointReference, ScenarioError> {
    let line = e.line;
    let mut get = |k: &str| -> Result<Vec<f64>, ScenarioError> {
        let v = e.map.remove(k).ok_or_else(|| {
            e.cx.err(
                line,
                &e.key(k),
                "missing",
                "a table reference needs time_s = [...] and value = [...] of one length",
            )
        })?;
        numbers(v.get_ref())
            .filter(|x| !x.is_empty() && x.len() <= 100_000 && x.iter().all(|v| v.is_finite()))
            .ok_or_else(|| {
                e.cx.err_at(
                    v.span(),
                    &e.key(k),
                    "not a list of numbers",
                    "1 to 100000 finite numbers",
                )
            })
    };
    let t = get("time_s")?;
    let y = get("value")?;
    if t.len() != y.len() || t.windows(2).any(|w| w[1] <= w[0]) {
        return Err(e.cx.err(
            line,
            &e.key("time_s"),
            format!("{} times, {} values", t.len(), y.len()),
            "as many times as values, the times strictly increasing",
        ));
    }
    Ok(JointReference::Table { t, y })
}

fn read_loads(
    cx: &Ctx<'_>,
    tables: Vec<Spanned<RawTable>>,
    names: &[&str],
) -> Result<Vec<LoadProfile>, ScenarioError> {
    let mut per: Vec<Vec<(usize, Spanned<RawTable>)>> = vec![Vec::new(); names.len()];
    for (k, t) in tables.into_iter().enumerate() {
        let span = t.span();
        let mut map = t.into_inner();
        let joint = map.remove("joint");
        let Some(j) = joint
            .as_ref()
            .and_then(|j| j.get_ref().as_str())
            .and_then(|j| names.iter().position(|n| *n == j))
        else {
            let v = joint.map_or("missing".to_owned(), |j| j.get_ref().to_string());
            return Err(cx.err_at(
                span,
                &format!("load[{k}].joint"),
                v,
                format!("the joint the load acts on: one of {}", quoted(names)),
            ));
        };
        per[j].push((k, Spanned::new(span, map)));
    }
    per.into_iter()
        .map(|group| super::loads::loads_indexed(cx, group, cx.duration_s))
        .collect()
}

/// The box M is sampled over (the URDF's limits; [−π, π] for a continuous joint) and the
/// velocity limits (the URDF's; [`DEFAULT_VELOCITY_LIMIT`] where it states 0).
fn joint_bounds(spec: &ArmSpec) -> (Vec<[f64; 2]>, Vec<f64>) {
    let pi = std::f64::consts::PI;
    let ranges = spec
        .joints
        .iter()
        .map(|j| j.limits.unwrap_or([-pi, pi]))
        .collect();
    let qd_max = spec
        .joints
        .iter()
        .map(|j| {
            if j.velocity > 0.0 {
                j.velocity
            } else {
                DEFAULT_VELOCITY_LIMIT
            }
        })
        .collect();
    (ranges, qd_max)
}

fn read_controllers(
    cx: &Ctx<'_>,
    tables: Spanned<Vec<Spanned<RawTable>>>,
    spec: &ArmSpec,
    nominal: &Chain,
    start: &Vec8,
) -> Result<Vec<ArmControllerSpec>, ScenarioError> {
    let n = spec.dof();
    let tables = tables.into_inner();
    if tables.is_empty() {
        return Err(cx.err(1, "controller", "none", "at least one [[controller]]"));
    }
    let (ranges, qd_max) = joint_bounds(spec);
    let kinds: Vec<&str> = ArmForm::ALL.iter().map(|f| f.name()).collect();
    let mut out: Vec<ArmControllerSpec> = Vec::new();
    for (ci, table) in tables.into_iter().enumerate() {
        let mut e = Entries::new(cx, format!("controller[{ci}]"), table);
        let form = e
            .choice("kind", ArmForm::from_name, &kinds)?
            .ok_or_else(|| {
                cx.err(
                    e.line,
                    &e.key("kind"),
                    "missing",
                    format!("every controller needs a kind: one of {}", quoted(&kinds)),
                )
            })?
            .into_inner();
        let label = e
            .string("label")?
            .map_or_else(|| form.name().to_owned(), |s| s.into_inner());
        if out.iter().any(|c| c.label == label) {
            return Err(cx.err(
                e.line,
                &e.key("label"),
                format!("\"{label}\""),
                "each controller's label is its own: give this one a `label`",
            ));
        }
        let order = e
            .int_in(
                "order",
                1..=MAX_ARM_ORDER as i64,
                &format!("the control order r: an integer from 1 to {MAX_ARM_ORDER}"),
            )?
            .unwrap_or(3) as usize;
        let horizon_s = read_horizons(&mut e, n)?;
        let rates = read_rates(&mut e, n)?;
        let rate = rates[0];
        let (line, order_key) = (e.line, e.key("order"));
        e.finish(
            &["kind", "label", "order", "horizon_s", "observer_rate"],
            "an arm controller",
        )?;
        let mut k0 = [0.0; MAX_DOF];
        let mut k1 = [0.0; MAX_DOF];
        for (i, &t) in horizon_s.iter().enumerate() {
            let g = Gains::stable(2, order, t, false)
                .map_err(|err| cx.err(line, &order_key, order.to_string(), err.to_string()))?;
            k0[i] = g.k[0];
            k1[i] = g.k[1];
        }
        let bound = observer_bound_per_joint(
            nominal,
            &start[..n],
            &ranges,
            &qd_max,
            &rates,
            BOUND_SAMPLES,
        )
        .map_err(|err| {
            cx.err(
                line,
                &format!("controller[{ci}]"),
                form.name(),
                arm_error(spec, err),
            )
        })?;
        let mut design = ArmDesign {
            k0,
            k1,
            x: bound.x,
            pid: [JointPid::default(); MAX_DOF],
        };
        if form == ArmForm::Pid {
            design.pid = pole_matched_pid(nominal, start, &design).map_err(|err| {
                cx.err(
                    line,
                    &format!("controller[{ci}]"),
                    form.name(),
                    arm_error(spec, err),
                )
            })?;
        }
        out.push(ArmControllerSpec {
            label,
            form,
            order,
            horizon_s,
            observer_rate: rate,
            design,
            bound,
        });
    }
    Ok(out)
}

/// `observer_rate`: one rate for every joint or one per joint, 1/s (default
/// [`DEFAULT_OBSERVER_RATE`]).
fn read_rates(e: &mut Entries<'_>, n: usize) -> Result<Vec<f64>, ScenarioError> {
    let allowed =
        format!("the observer's rate in 1/s (> 0 and <= 1e5): one number, or {n}, one per joint");
    match e.map.remove("observer_rate") {
        None => Ok(vec![DEFAULT_OBSERVER_RATE; n]),
        Some(v) => {
            let xs = match v.get_ref() {
                toml::Value::Float(x) => Some(vec![*x; n]),
                toml::Value::Integer(i) => Some(vec![*i as f64; n]),
                other => numbers(other).filter(|x| x.len() == n),
            };
            xs.filter(|x| x.iter().all(|r| r.is_finite() && *r > 0.0 && *r <= 1e5))
                .ok_or_else(|| {
                    e.cx.err_at(
                        v.span(),
                        &e.key("observer_rate"),
                        v.get_ref().to_string(),
                        allowed,
                    )
                })
        }
    }
}

fn read_horizons(e: &mut Entries<'_>, n: usize) -> Result<Vec<f64>, ScenarioError> {
    let allowed = format!(
        "the predictive time T in s (> 0 and <= {MAX_ARM_HORIZON_S}): one number, or {n}, one \
         per joint"
    );
    match e.map.remove("horizon_s") {
        None => Ok(vec![1.0; n]),
        Some(v) => {
            let xs = match v.get_ref() {
                toml::Value::Float(x) => Some(vec![*x; n]),
                toml::Value::Integer(i) => Some(vec![*i as f64; n]),
                other => numbers(other).filter(|x| x.len() == n),
            };
            xs.filter(|x| {
                x.iter()
                    .all(|t| t.is_finite() && *t > 0.0 && *t <= MAX_ARM_HORIZON_S)
            })
            .ok_or_else(|| {
                e.cx.err_at(
                    v.span(),
                    &e.key("horizon_s"),
                    v.get_ref().to_string(),
                    allowed,
                )
            })
        }
    }
}

/// A core refusal in the joints' names.
fn arm_error(spec: &ArmSpec, err: ngpc_core::arm::ArmError) -> String {
    use ngpc_core::arm::ArmError;
    let name = |j: usize| {
        spec.joints
            .get(j)
            .map_or("?".to_owned(), |x| format!("`{}`", x.name))
    };
    match err {
        ArmError::Gain {
            name: g,
            joint,
            value,
        } => format!(
            "joint {}: {g} = {} must be finite and > 0",
            name(joint),
            Num(value)
        ),
        ArmError::Singular { joint } => format!(
            "the nominal M(q) is not invertible over the joint ranges (its factorisation fails at joint {}): every joint must carry inertia",
            name(joint)
        ),
    }
}

/// What the kinds of joints are, for units: rad for a revolute joint, m for a prismatic one.
pub fn joint_unit(kind: JointKind) -> (&'static str, &'static str) {
    match kind {
        JointKind::Revolute => ("rad", "N·m"),
        JointKind::Prismatic => ("m", "N"),
    }
}
