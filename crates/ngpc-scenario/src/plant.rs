//! `[plant]`: the URDF, and the plant's true model — the nominal family with the URDF's values,
//! the table's overrides and a scale — with its friction, solver and actuator limit.

use std::path::Path;

use toml::Spanned;

use super::error::ScenarioError;
use super::read::{Ctx, Entries, RawTable};
use ngpc_core::model::ModelSpec;
use ngpc_sim::input::Num;
use ngpc_sim::plant::engine::{Construction, DEFAULT_SOLVER_ITERATIONS};
use ngpc_sim::plant::urdf::{
    SliderOptions, SliderSpec, Support, load_slider_with, parse_slider_with,
};

/// `[plant]`, validated.
pub(super) struct PlantSetup {
    pub(super) slider: SliderSpec,
    pub(super) true_model: ModelSpec,
    pub(super) construction: Construction,
    pub(super) coulomb_n: f64,
    pub(super) friction_source: String,
    pub(super) solver_iterations: usize,
    pub(super) initial_position_m: f64,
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

/// `[plant]`: the URDF and the plant's own values of the nominal family's parameters (the
/// URDF's where it has them, else the nominal model's), then the scale.
pub(super) fn plant(
    cx: &Ctx<'_>,
    table: Spanned<RawTable>,
    nominal: &ModelSpec,
    formula: Option<&super::FormulaSetup>,
) -> Result<PlantSetup, ScenarioError> {
    let mut e = Entries::new(cx, "plant", table);
    if let Some(f) = formula
        && !f.nominal.has_slider()
    {
        return formula_plant(e, f);
    }
    let mut slider = slider(&mut e, nominal)?;
    // A formula model's true plant is its `[plant] params` (read with the model).
    let true_model = match formula {
        Some(f) => {
            e.map.remove("params");
            ModelSpec::Formula(std::sync::Arc::new(f.true_model.clone()))
        }
        None => true_model(&mut e, &slider, nominal)?,
    };
    let (coulomb_n, friction_source) = friction(&mut e, &slider, true_model.slider().mass_kg())?;
    let solver_iterations = e
        .int_in(
            "solver_iterations",
            1..=64,
            "must be an integer from 1 to 64",
        )?
        .map_or(DEFAULT_SOLVER_ITERATIONS, |n| n as usize);
    let construction = e
        .named(
            "construction",
            &[
                ("body-locked", Construction::BodyLocked),
                ("joint-locked", Construction::JointLocked),
            ],
        )?
        .map(Spanned::into_inner)
        .unwrap_or_default();
    let given = e.map.contains_key("initial_position_m");
    let initial_position_m = e.opt_num(
        "initial_position_m",
        formula.map_or(0.0, |f| f.initial[0]),
        |x| x >= slider.lower_m && x <= slider.upper_m,
        "must lie within the URDF joint limits",
    )?;
    if let Some(f) = formula {
        slider_start(cx, e.line, f, given)?;
    }
    slider.effort_limit_n = effort_limit_n(&mut e, &slider)?;
    let mut allowed = PLANT_KEYS.to_vec();
    allowed.extend(nominal.params().iter().map(|p| p.key));
    if formula.is_some() {
        allowed.retain(|k| *k != "scale");
        allowed.push("params");
    }
    e.finish(
        &allowed,
        &format!(
            "the URDF, friction, solver and the parameters of kind \"{}\"",
            nominal.kind()
        ),
    )?;
    carry_model(&mut slider, &true_model);
    Ok(PlantSetup {
        slider,
        true_model,
        construction,
        coulomb_n,
        friction_source,
        solver_iterations,
        initial_position_m,
    })
}

/// A slider reading starts at rest, as the engine's carriage does: one initial position, from
/// `[plant] initial_position_m` or `[model] initial`, not both; the other states at 0.
fn slider_start(
    cx: &Ctx<'_>,
    line: usize,
    f: &super::FormulaSetup,
    position_given: bool,
) -> Result<(), ScenarioError> {
    let bad = |why: &str| {
        Err(cx.err(
            line,
            "model.initial",
            format!("{:?}", f.initial),
            why.to_owned(),
        ))
    };
    if f.initial[1..].iter().any(|v| *v != 0.0) {
        return bad(
            "a model with a `slider` reading starts at rest, as the engine's carriage does: its \
             velocity and other states start at 0; give the position only",
        );
    }
    if position_given && f.initial[0] != 0.0 {
        return bad(
            "the initial position is given twice, by [model] initial and [plant] \
             initial_position_m; give it once",
        );
    }
    Ok(())
}

/// The plant of a model written as formulas: its `params` (read with the model), nothing of a
/// slider's. The built-in slider stands in where a run asks for one (the 3D view), its limits
/// lifted: a formula model's states are not a joint's.
fn formula_plant(mut e: Entries<'_>, f: &super::FormulaSetup) -> Result<PlantSetup, ScenarioError> {
    let cx = e.cx;
    let line = e.line;
    e.map.remove("params");
    e.finish(
        &["params"],
        "a formula model's plant: its `params`, the true values of [model] params",
    )?;
    let mut slider = parse_slider_with(
        include_str!("../../../models/slider.urdf"),
        Path::new("models/slider.urdf (built in)"),
        &SliderOptions::default(),
    )
    .map_err(|err| ScenarioError::Urdf {
        file: cx.file.to_owned(),
        line,
        key: "urdf",
        source: Box::new(err),
    })?;
    slider.lower_m = f64::NEG_INFINITY;
    slider.upper_m = f64::INFINITY;
    slider.velocity_limit_m_s = f64::INFINITY;
    slider.effort_limit_n = f64::INFINITY;
    Ok(PlantSetup {
        slider,
        true_model: ModelSpec::Formula(std::sync::Arc::new(f.true_model.clone())),
        construction: Construction::default(),
        coulomb_n: 0.0,
        friction_source: "none (a formula model's friction is in its formulas)".into(),
        solver_iterations: DEFAULT_SOLVER_ITERATIONS,
        initial_position_m: f.initial[0],
    })
}

/// `urdf`, `joint`, `lock` and `support`: the slider the URDF describes (the built-in one for
/// the built-in scenario), refused when it has a spring the nominal family lacks.
fn slider(e: &mut Entries<'_>, nominal: &ModelSpec) -> Result<SliderSpec, ScenarioError> {
    let cx = e.cx;
    let urdf = e.string("urdf")?.ok_or_else(|| {
        cx.err(
            e.line,
            "plant.urdf",
            "missing",
            "every plant needs its URDF: urdf = \"path/relative/to/this/file.urdf\"",
        )
    })?;
    let joint = e.string("joint")?;
    let lock_line = e.line_of("lock");
    let lock = e.strings("lock")?;
    let support = e.named(
        "support",
        &[("contact", Support::Contact), ("joint", Support::Joint)],
    )?;
    let urdf_path = cx
        .file
        .parent()
        .unwrap_or(Path::new("."))
        .join(urdf.get_ref());
    let opts = SliderOptions {
        joint: joint.as_ref().map(|j| j.get_ref().as_str()),
        lock: &lock,
        support: support.as_ref().map(|s| *s.get_ref()),
    };
    let loaded = match cx.builtin_urdf {
        Some(text) => parse_slider_with(text, Path::new("models/slider.urdf (built in)"), &opts),
        None => load_slider_with(&urdf_path, &opts),
    };
    // The refusal names the scenario's line: the key that asked for what the URDF lacks
    // (`joint`, `lock`, `support`), else `urdf`.
    let slider = loaded.map_err(|source| {
        let line_of = |key: &str| match key {
            "joint" => joint.as_ref().map(|j| cx.line(j.span())),
            "support" => support.as_ref().map(|s| cx.line(s.span())),
            "lock" => lock_line,
            _ => None,
        };
        let (key, line) = match source.asked_key() {
            Some(k) if line_of(k).is_some() => (k, line_of(k).unwrap_or(0)),
            _ => ("urdf", cx.line(urdf.span())),
        };
        ScenarioError::Urdf {
            file: cx.file.to_owned(),
            line,
            key,
            source: Box::new(source),
        }
    })?;
    // A formula model's force law is its `slider.force`: the URDF's spring is the families'.
    let has_spring =
        nominal.kind() == "formula" || nominal.params().iter().any(|p| p.key == "f1_n_m");
    if !has_spring && (slider.extension.f1_n_m.is_some() || slider.extension.f3_n_m3.is_some()) {
        return Err(cx.err(
            cx.line(urdf.span()),
            "plant.urdf",
            format!("\"{}\"", urdf.get_ref()),
            format!(
                "the URDF declares a <cubic_spring>, but a plant of kind \"{}\" has none; \
                 use a URDF without it",
                nominal.kind()
            ),
        ));
    }
    Ok(slider)
}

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

/// `scale` and the nominal family's parameters: the plant's true model.
fn true_model(
    e: &mut Entries<'_>,
    slider: &SliderSpec,
    nominal: &ModelSpec,
) -> Result<ModelSpec, ScenarioError> {
    let cx = e.cx;
    let kind = nominal.kind();
    let scale = e.opt_num(
        "scale",
        1.0,
        |x| x > 0.0 && x <= 100.0,
        "the parameter scale must be > 0 and <= 100",
    )?;
    let params = nominal.params();
    let mut values = Vec::with_capacity(params.len());
    let tau_line = e.line_of("tau_s");
    for p in params {
        let default = urdf_value(slider, p.key)
            .or_else(|| nominal.get(p.key))
            .expect("a value for every parameter");
        values.push(e.opt_num(p.key, default, p.check, p.allowed)?);
    }
    let base = ModelSpec::from_values(kind, &values)
        .expect("a registered kind")
        .map_err(|err| cx.err(e.line, "plant", kind, err.to_string()))?;
    let model = base.scaled(scale).map_err(|err| {
        cx.err(
            e.line,
            "plant.scale",
            Num(scale).to_string(),
            err.to_string(),
        )
    })?;
    check_lag(cx, &model, tau_line.unwrap_or(e.line), tau_line.is_some())?;
    Ok(model)
}

/// The real-axis stability bound of the classical RK4 step: on `ẋ = −x/τ` a step `h` keeps
/// `|1 + z + z²/2 + z³/6 + z⁴/24| ≤ 1` (`z = −h/τ`) while `h/τ ≤ 2.785` (2.7853 to five
/// figures); beyond it every step multiplies the lag's error.
const RK4_REAL_STABILITY: f64 = 2.785;

/// The plant's actuator lag (`tau_s`) against the physics step: both plants advance the lag
/// by RK4 at the step, which diverges for `step_s / tau_s` beyond [`RK4_REAL_STABILITY`].
fn check_lag(
    cx: &Ctx<'_>,
    model: &ModelSpec,
    line: usize,
    given: bool,
) -> Result<(), ScenarioError> {
    let Some(tau_s) = model.get("tau_s") else {
        return Ok(());
    };
    let min_s = cx.step_s / RK4_REAL_STABILITY;
    if tau_s >= min_s {
        return Ok(());
    }
    let whose = if given {
        ""
    } else {
        " (the nominal model's, which [plant] does not override)"
    };
    Err(cx.err(
        line,
        "plant.tau_s",
        Num(tau_s).to_string(),
        format!(
            "the plant's lag{whose} must be at least timing.step_s / {RK4_REAL_STABILITY} = \
             {min_s:.3e} s: both plants advance it by RK4 at the physics step, which is unstable \
             for a shorter lag"
        ),
    ))
}

/// `coulomb_n`: the friction level and where it came from — the scenario's, else the
/// testbed's URDF extension, else PyBullet's `<contact><lateral_friction>` μ (b0 = μ·m·g with
/// the plant's mass `mass_kg`), else the URDF's own `<dynamics friction>`.
fn friction(
    e: &mut Entries<'_>,
    slider: &SliderSpec,
    mass_kg: f64,
) -> Result<(f64, String), ScenarioError> {
    let given = e.f64("coulomb_n")?;
    let g = ngpc_sim::plant::engine::GRAVITY_M_S2;
    let (default_n, source) = match (
        slider.extension.coulomb_n,
        &slider.lateral_friction,
        slider.joint_friction_n,
    ) {
        (Some(v), _, _) => (v, "<ngpc_testbed><coulomb_friction>".to_owned()),
        (None, Some((mu, from)), _) => (
            mu * mass_kg * g,
            format!(
                "<contact><lateral_friction> mu = {} of {from}: b0 = mu*m*g",
                Num(*mu)
            ),
        ),
        (None, None, Some(v)) => (v, "<dynamics friction>".to_owned()),
        (None, None, None) => (0.0, "none given".to_owned()),
    };
    let coulomb_n = e.cx.opt(
        "plant.coulomb_n",
        &given,
        default_n,
        |x| x >= 0.0,
        "the Coulomb level must be >= 0 N",
    )?;
    Ok((
        coulomb_n,
        if given.is_some() {
            "[plant] coulomb_n".to_owned()
        } else {
            source
        },
    ))
}

/// `effort_limit_n`: the actuator's force limit, the URDF's or lower.
fn effort_limit_n(e: &mut Entries<'_>, slider: &SliderSpec) -> Result<f64, ScenarioError> {
    let urdf_effort = slider.effort_limit_n;
    e.opt_num(
        "effort_limit_n",
        urdf_effort,
        |x| x > 0.0 && x <= urdf_effort,
        &format!(
            "the actuator's force limit may only be lowered: > 0 N and at most the URDF's \
             <limit effort> ({} N)",
            Num(urdf_effort)
        ),
    )
}

/// The engine takes the carriage's mass (and inertia, scaled alike) and damping from the
/// description, so the description carries the true model's.
fn carry_model(slider: &mut SliderSpec, true_model: &ModelSpec) {
    let m = true_model.slider().mass_kg();
    let s = m / slider.mass_kg;
    slider.mass_kg = m;
    slider.inertia = slider.inertia.map(|v| v * s);
    if let Some(c) = true_model.get("damping_ns_m") {
        slider.damping_ns_m = c;
    }
}

/// Where the plant differs from the nominal model in kind, not degree: a parameter one of
/// them has and the other not (the URDF has no spring while the nominal model has one), or one
/// more than twice the other.
pub(super) fn mismatches(true_model: &ModelSpec, nominal: &ModelSpec) -> Vec<String> {
    let mut out = Vec::new();
    for ((p, v), n) in true_model
        .params()
        .iter()
        .zip(true_model.values())
        .zip(nominal.values())
    {
        let differs =
            (v == 0.0) != (n == 0.0) || (v != 0.0 && n != 0.0 && (v / n > 2.0 || n / v > 2.0));
        if differs {
            out.push(format!(
                "the plant's {} ({}) is {} but the nominal model's is {}: the controllers will \
                 see the difference as a disturbance",
                p.what,
                p.key,
                Num(v),
                Num(n)
            ));
        }
    }
    out
}
