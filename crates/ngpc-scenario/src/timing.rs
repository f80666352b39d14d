//! `[timing]`: the physics step, the control period as a whole number of steps, the duration
//! and the model plant's loop mode.

use serde::Deserialize;
use toml::Spanned;

use super::error::ScenarioError;
use super::read::Ctx;
use ngpc_sim::LoopMode;
use ngpc_sim::input::Num;

/// `[timing]` as written (its keys do not depend on a kind, so serde checks them).
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTiming {
    step_s: Spanned<f64>,
    control_period_s: Spanned<f64>,
    duration_s: Spanned<f64>,
    model_loop: Option<Spanned<LoopMode>>,
    check_step: Option<bool>,
}

/// `[timing]`, validated.
pub(super) struct Timing {
    pub(super) step_s: f64,
    /// The line of `step_s` (a refusal of the step against the plant's stiffness names it).
    pub(super) step_line: usize,
    pub(super) period_steps: u32,
    pub(super) duration_s: f64,
    pub(super) model_loop: LoopMode,
    /// Whether the step is checked against the plant's stiffness (default true).
    pub(super) check_step: bool,
}

impl Timing {
    /// The control period in s.
    pub(super) fn period_s(&self) -> f64 {
        self.step_s * self.period_steps as f64
    }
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
            "must be at least one control period ({} s)",
            Num(period_s)
        ));
    }
    let steps = (duration_s / step_s).round();
    if steps > MAX_STEPS {
        return Err(format!(
            "{} s at a physics step of {} s is {steps:e} steps; allowed up to {MAX_STEPS:e} (a \
             longer step or a shorter run)",
            Num(duration_s),
            Num(step_s)
        ));
    }
    Ok(())
}

/// `[timing]`: the step within [`MIN_STEP_S`]..=[`MAX_STEP_S`], the period a whole number of
/// steps, the duration by [`check_duration`]; the loop mode sampled unless given.
pub(super) fn timing(cx: &Ctx<'_>, t: &RawTiming) -> Result<Timing, ScenarioError> {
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
            format!(
                "must be an integer multiple (1..=1e6) of timing.step_s = {} s (it is {} steps)",
                Num(step_s),
                Num(ratio)
            ),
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
        step_line: cx.line(t.step_s.span()),
        period_steps: n as u32,
        duration_s,
        model_loop: t
            .model_loop
            .as_ref()
            .map(|m| *m.get_ref())
            .unwrap_or_default(),
        check_step: t.check_step.unwrap_or(true),
    })
}
