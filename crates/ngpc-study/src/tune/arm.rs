//! `ngpc tune --scenario` on an arm scenario: the look-up table's promise held against the
//! arm's own runs, joint by joint.
//!
//! Each joint of the arm is an output of relative degree 2 (ρ = 2), and NGPC on the exact
//! model gives every joint the table's error dynamics for its (r, T). So each (r, T) — the
//! controller's own, or with a spec every choice of [`choose`] — is run as each of the
//! scenario's controllers (one (r, T) on every joint, the design made again by the scenario's
//! reader from `controller[LABEL].order` and `.horizon_s`, as `--set` would), on each plant;
//! the row's measured overshoot and settling time are those of its worst stepping joint
//! (settling from that joint's own step). A choice "meets" the spec when every joint of every
//! run meets it.

use std::path::Path;

use super::scenario::{Measured, Recommendation, Row, Spec, promised, rows_table};
use super::{TuneError, choose};
use crate::StudyError;
use crate::arm::{ArmJobRequest, ArmOutputs, execute};
use ngpc_core::reference::Reference;
use ngpc_scenario::arm::{ArmScenario, MAX_ARM_HORIZON_S, MAX_ARM_ORDER};
use ngpc_scenario::{Overridden, Setting, parse_fixed};
use ngpc_sim::arm::JointReference;
use ngpc_sim::input::Num;
use ngpc_sim::plant::PlantKind;

/// The relative degree of every joint of an arm.
const RHO: usize = 2;

/// What `tune --scenario` on an arm is asked.
pub struct ArmRequest<'a> {
    /// The scenario file.
    pub path: &'a Path,
    /// The user's `--set` overrides.
    pub settings: &'a [Setting],
    /// The plants to run on (default: the engine).
    pub plants: Vec<PlantKind>,
    /// The spec; without one, each controller is checked at its own (r, T).
    pub spec: Option<Spec>,
    /// The largest control order r considered (with a spec).
    pub max_order: usize,
}

/// One joint's step.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct JointStep {
    /// The joint.
    pub joint: String,
    /// The step, from its start to the reference's final value (rad or m).
    pub step: f64,
    /// When it steps, s.
    pub time_s: f64,
}

/// The answer.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ArmReport {
    /// The scenario's name.
    pub scenario: String,
    /// ρ of every joint.
    pub rho: usize,
    /// The joints that step (the others hold their start).
    pub steps: Vec<JointStep>,
    /// The plants run.
    pub plants: Vec<PlantKind>,
    /// The spec, if any.
    pub spec: Option<Spec>,
    /// The rows: a row's runs hold its worst stepping joint on each plant.
    pub rows: Vec<Row>,
    /// With a spec: per controller, its best (r, T).
    pub recommended: Vec<Recommendation>,
    /// What holds for every row.
    pub warnings: Vec<String>,
}

/// The joints that step and when: every joint's reference a `step` (0 for a joint that holds).
fn steps_of(sc: &ArmScenario) -> Result<Vec<(usize, JointStep)>, StudyError> {
    let mut out = Vec::new();
    for (i, (j, r)) in sc.spec.joints.iter().zip(&sc.references).enumerate() {
        match r {
            JointReference::Path(Reference::Step {
                amplitude,
                time_s,
                initial,
            }) => {
                let step = initial + amplitude - sc.start[i];
                if step != 0.0 {
                    out.push((
                        i,
                        JointStep {
                            joint: j.name.clone(),
                            step,
                            time_s: *time_s,
                        },
                    ));
                }
            }
            _ => {
                return Err(StudyError::Refused(format!(
                    "{}: reference.{}: kind must be \"step\" for `tune --scenario` (the tables \
                     are step responses); a quintic, smooth step, sine or table has no settling \
                     time to compare",
                    sc.source.display(),
                    j.name
                )));
            }
        }
    }
    if out.is_empty() {
        return Err(StudyError::Refused(format!(
            "{}: no joint steps (every reference holds its start): a zero step has no overshoot \
             or settling time; give a joint a [reference.JOINT] step with an amplitude",
            sc.source.display()
        )));
    }
    Ok(out)
}

/// The scenario with the user's overrides and `extra` (`controller[LABEL].order=…`).
fn scenario_with(req: &ArmRequest<'_>, extra: &[String]) -> Result<ArmScenario, StudyError> {
    let mut settings = req.settings.to_vec();
    for e in extra {
        settings.push(parse_fixed(e)?);
    }
    Ok(Overridden::read(Some(req.path), &settings)?.arm_scenario()?)
}

/// One candidate's runs: controller `label` at (r, T) on every joint, on each plant, each
/// run's worst stepping joint.
fn measure(
    req: &ArmRequest<'_>,
    label: &str,
    order_horizon: Option<(usize, f64)>,
    steps: &[(usize, JointStep)],
) -> Result<(ArmScenario, Vec<Measured>), StudyError> {
    let extra: Vec<String> = order_horizon.map_or_else(Vec::new, |(r, t)| {
        vec![
            format!("controller[{label}].order={r}"),
            format!("controller[{label}].horizon_s={}", Num(t)),
        ]
    });
    let sc = scenario_with(req, &extra)?;
    let only = [label.to_owned()];
    let done = execute(
        &sc,
        &ArmJobRequest {
            plants: &req.plants,
            only: &only,
            duration_s: None,
            stop: None,
            outputs: &ArmOutputs::default(),
            keep_traces: false,
        },
    )?;
    let runs = req
        .plants
        .iter()
        .map(|&plant| {
            if let Some(f) = done.failures.iter().find(|f| f.plant == plant) {
                return Measured {
                    plant,
                    overshoot_pct: None,
                    settling_s: None,
                    saturated_fraction: 0.0,
                    failure: Some(f.message.clone()),
                };
            }
            let r = done.runs.iter().find(|r| r.plant == plant);
            let m = |i: usize| r.and_then(|r| r.trace.metrics.get(i));
            let mut worst = Measured {
                plant,
                overshoot_pct: Some(0.0),
                settling_s: Some(0.0),
                saturated_fraction: 0.0,
                failure: None,
            };
            for (i, s) in steps {
                let Some(m) = m(*i) else { continue };
                worst.overshoot_pct = match (worst.overshoot_pct, m.overshoot_pct) {
                    (Some(a), Some(b)) => Some(a.max(b)),
                    _ => None,
                };
                let settle = m.settling_time_s.map(|t| (t - s.time_s).max(0.0));
                worst.settling_s = match (worst.settling_s, settle) {
                    (Some(a), Some(b)) => Some(a.max(b)),
                    _ => None,
                };
                worst.saturated_fraction = worst.saturated_fraction.max(m.saturated_fraction);
            }
            worst
        })
        .collect();
    Ok((sc, runs))
}

/// A controller's label and the (r, T) to run it at (`None`: its own).
type Candidate = (String, Option<(usize, f64)>);

/// The (controller, (r, T)) to run: each controller at its own (`None`), or with a spec every
/// choice of the tables an arm controller takes, as each controller (what is left out, and a
/// run too short for the spec, in `warnings`).
fn candidates(
    req: &ArmRequest<'_>,
    sc: &ArmScenario,
    labels: &[String],
    steps: &[(usize, JointStep)],
    warnings: &mut Vec<String>,
) -> Result<Vec<Candidate>, StudyError> {
    let mut candidates: Vec<Candidate> = Vec::new();
    match req.spec {
        None => candidates.extend(labels.iter().map(|l| (l.clone(), None))),
        Some(spec) => {
            let max = spec.overshoot_max_pct.unwrap_or(f64::INFINITY);
            let choices =
                choose(RHO, req.max_order, max, spec.design_settling_s()).map_err(|e| match e {
                    e @ TuneError::Horizon { .. } => {
                        StudyError::Refused(format!("--settling-s: {e}"))
                    }
                    e => StudyError::Refused(e.to_string()),
                })?;
            // The choices an arm controller takes: r from 1 (r = 0 is the slider's), T within
            // the reader's range.
            let (taken, left): (Vec<_>, Vec<_>) = choices.into_iter().partition(|c| {
                (1..=MAX_ARM_ORDER).contains(&c.shape.order) && c.horizon_s <= MAX_ARM_HORIZON_S
            });
            for c in &left {
                warnings.push(format!(
                    "r = {}, T = {} s is not offered: an arm controller takes r from 1 to \
                     {MAX_ARM_ORDER} and T up to {MAX_ARM_HORIZON_S} s",
                    c.shape.order,
                    Num(c.horizon_s)
                ));
            }
            if taken.is_empty() {
                let asked = match spec.overshoot_max_pct {
                    Some(m) => format!(
                        "--settling-s {} --overshoot-max {}",
                        Num(spec.settling_s),
                        Num(m)
                    ),
                    None => format!("--settling-s {}", Num(spec.settling_s)),
                };
                return Err(StudyError::Refused(format!(
                    "{asked}: no (r, T) an arm controller takes (r = 1..={}, T <= \
                     {MAX_ARM_HORIZON_S} s) meets it for rho = 2; relax the spec or raise \
                     --max-order",
                    req.max_order.min(MAX_ARM_ORDER)
                )));
            }
            let choices = taken;
            for c in &choices {
                for l in labels {
                    candidates.push((l.clone(), Some((c.shape.order, c.horizon_s))));
                }
            }
            let end = steps.iter().map(|(_, s)| s.time_s).fold(0.0, f64::max) + spec.settling_s;
            if end > sc.duration_s {
                warnings.push(format!(
                    "the runs last {} s, less than the last step at {} s plus the spec's \
                     settling time {} s: a run cannot show that it settled; raise [timing] \
                     duration_s",
                    Num(sc.duration_s),
                    Num(end - spec.settling_s),
                    Num(spec.settling_s)
                ));
            }
        }
    }
    Ok(candidates)
}

/// The table for an arm scenario: each row's promise and its runs' worst joint per plant.
pub fn arm_table(req: &ArmRequest<'_>) -> Result<ArmReport, StudyError> {
    let sc = scenario_with(req, &[])?;
    let steps = steps_of(&sc)?;
    let mut warnings = Vec::new();
    let labels: Vec<String> = sc.controllers.iter().map(|c| c.label.clone()).collect();
    let candidates = candidates(req, &sc, &labels, &steps, &mut warnings)?;
    let mut rows = Vec::new();
    for (label, oh) in &candidates {
        let (run_sc, runs) = measure(req, label, *oh, &steps)?;
        let c = run_sc
            .controllers
            .iter()
            .find(|c| &c.label == label)
            .expect("the label is the scenario's");
        let (order, t) = (c.order, c.horizon_s[0]);
        let (shape, k0) = promised(RHO, order, t)?;
        let meets = req.spec.map(|spec| runs.iter().all(|m| spec.met_by(m)));
        let notes = runs
            .iter()
            .filter_map(|m| {
                m.failure
                    .as_ref()
                    .map(|f| format!("{}: {f}", m.plant.name()))
            })
            .collect();
        rows.push(Row {
            controller: label.clone(),
            kind: c.form.name().to_owned(),
            order,
            horizon_s: t,
            k0,
            nominal_overshoot_pct: shape.overshoot_pct,
            nominal_settling_s: shape.settling_per_t * t,
            nominal_rise_s: shape.rise_per_t * t,
            runs,
            meets,
            notes,
        });
    }
    let recommended = if req.spec.is_some() {
        labels
            .iter()
            .map(|l| {
                let best = rows
                    .iter()
                    .find(|r| &r.controller == l && r.meets == Some(true));
                Recommendation {
                    controller: l.clone(),
                    order: best.map(|r| r.order),
                    horizon_s: best.map(|r| ngpc_sim::numbers::floor_sig(r.horizon_s, 4)),
                    paper_start: false,
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    Ok(ArmReport {
        scenario: sc.name.clone(),
        rho: RHO,
        steps: steps.into_iter().map(|(_, s)| s).collect(),
        plants: req.plants.clone(),
        spec: req.spec,
        rows,
        recommended,
        warnings,
    })
}

impl ArmReport {
    /// The table as `ngpc tune --scenario` prints it for an arm.
    pub fn text(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let plants: Vec<&str> = self.plants.iter().map(|p| p.name()).collect();
        let steps: Vec<String> = self
            .steps
            .iter()
            .map(|s| {
                format!(
                    "{} {}",
                    s.joint,
                    Num(ngpc_sim::numbers::round_sig(s.step, 12))
                )
            })
            .collect();
        let _ = writeln!(
            o,
            "tune {}: an arm, rho = 2 on every joint, steps {}, on {}",
            self.scenario,
            steps.join(", "),
            plants.join(" and ")
        );
        if let Some(s) = &self.spec {
            let bound = s.overshoot_max_pct.map_or("any overshoot".to_owned(), |m| {
                format!("overshoot <= {} %", Num(m))
            });
            let _ = writeln!(
                o,
                "spec: 2 % settling <= {} s, {bound}, on every joint; designed for settling <= {} \
                 s (less a {} % margin, --margin); \"meets\": every joint of every run meets the \
                 spec itself",
                Num(s.settling_s),
                Num(s.design_settling_s()),
                Num(s.margin_pct)
            );
        }
        let _ = writeln!(
            o,
            "nominal: each joint's error dynamics from a bumpless start; measured: the worst \
             stepping joint of this scenario's runs (settling from its step)"
        );
        rows_table(&mut o, &self.rows, &plants, self.spec.is_some());
        for rec in &self.recommended {
            match (rec.order, rec.horizon_s) {
                (Some(r), Some(t)) => {
                    let _ = writeln!(
                        o,
                        "recommended for {}: r = {r}, T = {} s (--set controller[{}].order={r} \
                         --set controller[{}].horizon_s={})",
                        rec.controller,
                        Num(t),
                        rec.controller,
                        rec.controller,
                        Num(t)
                    );
                }
                _ => {
                    let _ = writeln!(
                        o,
                        "recommended for {}: none of these (r, T) meets the spec on every joint \
                         and plant; relax the spec, or see the notes",
                        rec.controller
                    );
                }
            }
        }
        o
    }
}
