//! `ngpc tune --scenario`: the look-up table's promise held against a scenario's own plants.
//!
//! The tables ([`super::table`], [`super::choose`]) describe the nominal error dynamics from a
//! bumpless start, with no friction, no saturation and no observer. A scenario has all of
//! those. So each (r, T) is also run, as each of the scenario's predictive controllers, on each
//! of its plants, and the measured overshoot and settling time stand beside the promised ones.
//! With a specification the design aims inside it by a safety margin on the settling time, and
//! a choice "meets" only when every run meets the spec itself. Two causes the tables cannot
//! see are named before anything runs: a friction band wider than the step (plain NGPC's
//! stiffness cannot break away) and a holding force beyond the effort limit.

use crate::analyze::rest_point;
use crate::run::{StudyError, run_many};
use ngpc_core::reference::Reference;
use ngpc_scenario::Scenario;
use ngpc_sim::control::{ControllerKind, ControllerSpec, Gains, Law, Start};
use ngpc_sim::input::{Num, Sig};
use ngpc_sim::plant::PlantKind;

use super::{StepShape, TuneError, choose};

/// The safety margin on the spec's settling time by default, in % (the design aims at a
/// settling time this much shorter than the one asked for).
pub const DEFAULT_MARGIN_PCT: f64 = 10.0;

/// A run saturated for most of its duration, as `run` warns of it.
const MOSTLY_SATURATED: f64 = crate::run::Summary::MOSTLY_SATURATED;

/// The specification `--settling-s`/`--overshoot-max`, with its margin.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Spec {
    /// The 2 % settling time asked for, in s.
    pub settling_s: f64,
    /// The largest overshoot allowed, in % (`None`: no bound).
    pub overshoot_max_pct: Option<f64>,
    /// The margin on the settling time, in % of it (0 ≤ margin < 100).
    pub margin_pct: f64,
}

impl Spec {
    /// The settling time the design aims at: the spec's, less the margin, in s.
    pub fn design_settling_s(&self) -> f64 {
        self.settling_s * (1.0 - self.margin_pct / 100.0)
    }

    /// Whether a measured (overshoot, settling from the step) meets the spec itself.
    pub(super) fn met_by(&self, m: &Measured) -> bool {
        let settled = m.settling_s.is_some_and(|s| s <= self.settling_s);
        let overshoot = match (self.overshoot_max_pct, m.overshoot_pct) {
            (None, _) => true,
            (Some(max), Some(o)) => o <= max,
            (Some(_), None) => false,
        };
        m.failure.is_none() && settled && overshoot
    }
}

/// What `tune --scenario` is asked.
pub struct Request<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The plants to run on.
    pub plants: Vec<PlantKind>,
    /// The spec; without one, each controller is checked at its own (r, T).
    pub spec: Option<Spec>,
    /// The largest control order r considered (with a spec).
    pub max_order: usize,
    /// Threads for the runs (0: one per core).
    pub threads: usize,
}

/// One run of one row.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Measured {
    /// The plant.
    pub plant: PlantKind,
    /// Overshoot, % of the step (`None`: no overshoot defined, the run failed).
    pub overshoot_pct: Option<f64>,
    /// 2 % settling time from the step, in s (`None`: never settled).
    pub settling_s: Option<f64>,
    /// Fraction of the control ticks at which the effort limit cut u.
    pub saturated_fraction: f64,
    /// Why the run failed (diverged, setup), if it did.
    pub failure: Option<String>,
}

/// One (controller, r, T): the table's promise and the runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Row {
    /// The controller's label in the scenario.
    pub controller: String,
    /// Its kind.
    pub kind: String,
    /// Control order r.
    pub order: usize,
    /// Predictive time T, in s.
    pub horizon_s: f64,
    /// The stiffness gain k0 at T, in 1/s^ρ.
    pub k0: f64,
    /// The nominal error dynamics' overshoot, %.
    pub nominal_overshoot_pct: f64,
    /// The nominal 2 % settling time, in s.
    pub nominal_settling_s: f64,
    /// The nominal 10–90 % rise time, in s.
    pub nominal_rise_s: f64,
    /// One per plant.
    pub runs: Vec<Measured>,
    /// With a spec: whether every run meets it.
    pub meets: Option<bool>,
    /// What the table cannot see for this row (friction band, saturation, failure).
    pub notes: Vec<String>,
}

/// A controller's best (r, T): the first choice, in the table's order (the smallest k0), that
/// meets the spec on every plant.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Recommendation {
    /// The controller's label.
    pub controller: String,
    /// Its r, if any choice met the spec on every plant.
    pub order: Option<usize>,
    /// Its T in s, rounded down to 4 significant digits (a shorter T only settles sooner),
    /// if any choice met the spec on every plant.
    pub horizon_s: Option<f64>,
    /// Whether its rows start as printed (`start = "paper"`).
    pub paper_start: bool,
}

/// `tune --scenario`'s answer.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    /// The scenario's name.
    pub scenario: String,
    /// The nominal model's relative degree.
    pub rho: usize,
    /// The step the runs make, from the initial output to the reference's final value, in the
    /// output's unit.
    pub step: f64,
    /// The output's unit.
    pub output_unit: String,
    /// The plants run.
    pub plants: Vec<PlantKind>,
    /// The spec, if any.
    pub spec: Option<Spec>,
    /// The settling time designed for (the spec's less the margin), in s.
    pub design_settling_s: Option<f64>,
    /// The rows: without a spec, each controller at its own (r, T); with one, each choice of
    /// [`choose`] as each controller.
    pub rows: Vec<Row>,
    /// With a spec: per controller, its best (r, T).
    pub recommended: Vec<Recommendation>,
    /// What holds for every row: the holding force beyond the effort limit, the controllers
    /// not tuned by (r, T), runs shorter than the spec.
    pub warnings: Vec<String>,
}

/// The controllers (r, T) tunes: all but a `pid` with given gains.
fn tunable(sc: &Scenario) -> Vec<&ControllerSpec> {
    sc.controllers
        .iter()
        .filter(|c| !matches!(c.law, Law::Pid { gains: Some(_), .. }))
        .collect()
}

/// Whether `c` starts its estimate as printed (eq. 33), not bumpless as the tables assume, and
/// that shows in the step response: the step comes at the run's first tick. A step later than
/// that meets an estimate already settled at rest, whatever its start.
fn starts_as_printed(sc: &Scenario, c: &ControllerSpec) -> bool {
    let step_at_start = step_of(sc).is_ok_and(|(_, t)| t < sc.period_s());
    step_at_start && c.law.estimate().is_some_and(|e| e.start == Start::Paper)
}

/// The step of `sc`'s reference and when it happens: a `step` reference only (the tables
/// are step responses), from the initial output.
fn step_of(sc: &Scenario) -> Result<(f64, f64), StudyError> {
    let bad = |why: String| StudyError::Refused(format!("{}: {why}", sc.source.display()));
    let Reference::Step { time_s, .. } = sc.reference else {
        return Err(bad(
            "[reference] kind must be \"step\" for `tune --scenario` (the tables are step \
             responses); a smooth step or a sine has no settling time to compare"
                .into(),
        ));
    };
    let model = sc.nominal.slider();
    let y0 = model.output_of(&sc.initial_state()[..model.state_dim()]);
    let step = sc.reference.final_value() - y0;
    if step == 0.0 || !step.is_finite() {
        return Err(bad(format!(
            "the reference's final value {} is the initial output: a zero step has no overshoot \
             or settling time; set [reference] amplitude",
            Num(sc.reference.final_value())
        )));
    }
    Ok((step, time_s))
}

/// The Coulomb friction band of plain NGPC at stiffness `k0`, in the output's unit: at rest
/// its force over the holding force is kt·k0·e/G1 (m·k0·e on a slider), which breaks away
/// only once it exceeds b0 — so it stops anywhere within b0·G1/(kt·k0) of the setpoint.
/// `None` where there is no carriage or no friction.
fn friction_band(sc: &Scenario, k0: f64, g1: f64) -> Option<f64> {
    if !sc.has_carriage() || sc.coulomb_n <= 0.0 {
        return None;
    }
    let kt = sc.nominal.slider().kt_n_per_u();
    Some(sc.coulomb_n * g1.abs() / (kt * k0))
}

/// The notes a row gets before and after its runs.
fn row_notes(sc: &Scenario, row: &mut Row, step: f64, g1: Option<f64>) {
    if row.kind == ControllerKind::Ngpc.name()
        && let Some(band) = g1.and_then(|g| friction_band(sc, row.k0, g))
    {
        let unit = sc.naming.output_unit();
        if band >= step.abs() {
            row.notes.push(format!(
                "friction band b0·G1/(kt·k0) = {} {unit} > the step {} {unit}: plain ngpc \
                 never breaks away from b0 = {} N",
                Sig::new(band),
                Num(step.abs()),
                Num(sc.coulomb_n)
            ));
        } else if band > 0.02 * step.abs() {
            row.notes.push(format!(
                "friction band b0·G1/(kt·k0) = {} {unit} > 2 % of the step: plain ngpc may \
                 stop outside the settling band",
                Sig::new(band)
            ));
        }
    }

    for m in &row.runs {
        if let Some(f) = &m.failure {
            row.notes.push(format!("{}: {f}", m.plant.name()));
        } else if m.saturated_fraction > MOSTLY_SATURATED {
            row.notes.push(format!(
                "{}: saturated {:.0} % of the run",
                m.plant.name(),
                100.0 * m.saturated_fraction
            ));
        }
    }
}

/// The nominal shape of (ρ, r) at T, in s, and k0 at T.
pub(super) fn promised(
    rho: usize,
    order: usize,
    horizon_s: f64,
) -> Result<(StepShape, f64), StudyError> {
    let shape = StepShape::of(rho, order)
        .map_err(|e| StudyError::Refused(e.to_string()))?
        .ok_or_else(|| {
            StudyError::Refused(format!(
                "rho = {rho}, r = {order}: the error polynomial is not Hurwitz"
            ))
        })?;
    let k0 = Gains::new(rho, order, horizon_s)
        .map_err(|e| StudyError::Refused(e.to_string()))?
        .k[0];
    Ok((shape, k0))
}

/// The (controller, r, T) candidates: each controller at its own (r, T), or every choice
/// meeting the design settling time as each controller.
fn candidates(req: &Request<'_>, rho: usize) -> Result<Vec<ControllerSpec>, StudyError> {
    let mine = tunable(req.scenario);
    let Some(spec) = req.spec else {
        return Ok(mine.into_iter().cloned().collect());
    };
    let max = spec.overshoot_max_pct.unwrap_or(f64::INFINITY);
    let choices =
        choose(rho, req.max_order, max, spec.design_settling_s()).map_err(|e| match e {
            e @ TuneError::Horizon { .. } => StudyError::Refused(format!("--settling-s: {e}")),
            e => StudyError::Refused(e.to_string()),
        })?;
    let mut out = Vec::new();
    for c in &choices {
        for s in &mine {
            let mut s = (*s).clone();
            s.order = c.shape.order;
            s.horizon_s = c.horizon_s;
            out.push(s);
        }
    }
    Ok(out)
}

/// The table for the scenario: each row's promise, its runs on every plant and its notes.
pub fn scenario_table(req: &Request<'_>) -> Result<Report, StudyError> {
    let sc = req.scenario;
    let (step, step_time_s) = step_of(sc)?;
    let rho = sc.nominal.slider().relative_degree();
    let mut warnings = Vec::new();
    // The holding force at the setpoint, and G1 there (for the friction band).
    let g1 = match rest_point(sc) {
        Ok(op) => {
            let model = sc.nominal.slider();
            if sc.has_carriage() {
                let hold = (op.u * model.kt_n_per_u()).abs();
                if hold >= sc.slider.effort_limit_n {
                    warnings.push(format!(
                        "the force that holds the setpoint ({} N) is not below the effort limit \
                         ({} N): no (r, T) can settle there; raise effort_limit_n or lower the step",
                        Num(hold),
                        Num(sc.slider.effort_limit_n)
                    ));
                }
            }
            Some(model.input_gain(&op.state))
        }
        Err(e) => {
            warnings.push(format!(
                "no operating point at the setpoint ({e}): friction and holding force not checked"
            ));
            None
        }
    };
    for c in &sc.controllers {
        if starts_as_printed(sc, c) {
            warnings.push(format!(
                "{} starts as printed (start = \"paper\", eq. 33), not bumpless as the table \
                 assumes: expect overshoot the table does not show; start = \"bumpless\" \
                 follows it: --set controller[{}].start=bumpless",
                c.label, c.label
            ));
        }
        if matches!(c.law, Law::Pid { gains: Some(_), .. }) {
            warnings.push(format!(
                "{}: a pid with given gains is not tuned by (r, T); left out",
                c.label
            ));
        }
    }
    let specs = candidates(req, rho)?;
    if specs.is_empty() {
        if tunable(sc).is_empty() {
            return Err(StudyError::Refused(format!(
                "{}: no controller of the scenario is tuned by (r, T)",
                sc.source.display()
            )));
        }
        // Controllers to tune, but no control order meets the spec's overshoot bound.
        let max = req
            .spec
            .and_then(|s| s.overshoot_max_pct)
            .unwrap_or(f64::INFINITY);
        let least = (0..=req.max_order)
            .filter_map(|r| {
                StepShape::of(rho, r)
                    .ok()
                    .flatten()
                    .map(|s| (r, s.overshoot_pct))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        return Err(StudyError::Refused(match least {
            Some((r, o)) => format!(
                "--overshoot-max {}: no control order r = 0..={} meets it for rho = {rho} (the \
                 least overshoot of the nominal step is {} % at r = {r}); raise \
                 --overshoot-max to at least that, or --max-order",
                Num(max),
                req.max_order,
                Num(o)
            ),
            None => format!(
                "--overshoot-max {}: no control order r = 0..={} gives a Hurwitz error \
                 polynomial for rho = {rho}",
                Num(max),
                req.max_order
            ),
        }));
    }
    if let Some(spec) = req.spec
        && step_time_s + spec.settling_s > sc.duration_s
    {
        warnings.push(format!(
            "the runs last {} s, less than the step at {} s plus the spec's settling time {} s: \
             a run cannot show that it settled; raise [timing] duration_s",
            Num(sc.duration_s),
            Num(step_time_s),
            Num(spec.settling_s)
        ));
    }
    let mut rows = run_rows(req, &specs, rho, step, step_time_s, g1)?;
    best_first(&mut rows);
    let recommended = recommend(req, &rows);
    Ok(Report {
        scenario: sc.name.clone(),
        rho,
        step,
        output_unit: sc.naming.output_unit().to_owned(),
        plants: req.plants.clone(),
        spec: req.spec,
        design_settling_s: req.spec.map(|s| s.design_settling_s()),
        rows,
        recommended,
        warnings,
    })
}

/// Runs every candidate on every plant and makes its row.
fn run_rows(
    req: &Request<'_>,
    specs: &[ControllerSpec],
    rho: usize,
    step: f64,
    step_time_s: f64,
    g1: Option<f64>,
) -> Result<Vec<Row>, StudyError> {
    let sc = req.scenario;
    let jobs: Vec<(PlantKind, &ControllerSpec)> = specs
        .iter()
        .flat_map(|s| req.plants.iter().map(move |p| (*p, s)))
        .collect();
    let results = run_many(sc, &jobs, sc.duration_s, req.threads);
    let mut results = results.into_iter();
    let mut rows = Vec::with_capacity(specs.len());
    for s in specs {
        let (shape, k0) = promised(rho, s.order, s.horizon_s)?;
        let t = s.horizon_s;
        let runs = req
            .plants
            .iter()
            .map(|p| match results.next() {
                Some(Ok(r)) => Measured {
                    plant: *p,
                    overshoot_pct: r.metrics.overshoot_pct,
                    settling_s: r
                        .metrics
                        .settling_time_s
                        .map(|t| (t - step_time_s).max(0.0)),
                    saturated_fraction: r.metrics.saturated_fraction,
                    failure: None,
                },
                Some(Err(e)) => Measured {
                    plant: *p,
                    overshoot_pct: None,
                    settling_s: None,
                    saturated_fraction: 0.0,
                    failure: Some(e.to_string()),
                },
                None => unreachable!("run_many returns one result per job"),
            })
            .collect::<Vec<_>>();
        let meets = req.spec.map(|spec| runs.iter().all(|m| spec.met_by(m)));
        let mut row = Row {
            controller: s.label.clone(),
            kind: s.kind().name().to_owned(),
            order: s.order,
            horizon_s: t,
            k0,
            nominal_overshoot_pct: shape.overshoot_pct,
            nominal_settling_s: shape.settling_per_t * t,
            nominal_rise_s: shape.rise_per_t * t,
            runs,
            meets,
            notes: Vec::new(),
        };
        row_notes(sc, &mut row, step, g1);
        rows.push(row);
    }
    Ok(rows)
}

/// With a spec, each controller's rows that meet it first (each group still by its smallest
/// k0), the controllers in their order, so that the table reads best first; the
/// recommendation is the first row that meets it either way.
fn best_first(rows: &mut [Row]) {
    let first_of: Vec<String> = rows.iter().fold(Vec::new(), |mut v, r| {
        if !v.contains(&r.controller) {
            v.push(r.controller.clone());
        }
        v
    });
    rows.sort_by_key(|r| {
        let c = first_of.iter().position(|c| *c == r.controller);
        (c, r.meets == Some(false))
    });
}

/// Per controller, the first row (the table's order: the smallest k0 first) that meets the
/// spec on every plant.
fn recommend(req: &Request<'_>, rows: &[Row]) -> Vec<Recommendation> {
    if req.spec.is_none() {
        return Vec::new();
    }
    tunable(req.scenario)
        .iter()
        .map(|c| {
            let best = rows
                .iter()
                .find(|r| r.controller == c.label && r.meets == Some(true));
            Recommendation {
                controller: c.label.clone(),
                order: best.map(|r| r.order),
                horizon_s: best.map(|r| ngpc_sim::numbers::floor_sig(r.horizon_s, 4)),
                paper_start: starts_as_printed(req.scenario, c),
            }
        })
        .collect()
}

/// The table's header and a line per row (its notes under it): the promise, each plant's
/// measured overshoot and settling, whether it meets the spec (`with_spec`).
pub(super) fn rows_table(o: &mut String, rows: &[Row], plants: &[&str], with_spec: bool) {
    use std::fmt::Write as _;
    let w = rows
        .iter()
        .map(|r| r.controller.len())
        .max()
        .unwrap_or(0)
        .max(10);
    let mut head = format!(
        "{:<w$} {:>2} {:>8} {:>10} | {:>6} {:>8}",
        "controller", "r", "T [s]", "k0", "os %", "settle s"
    );
    for p in plants {
        let _ = write!(head, " | {:>6} {:>8}", format!("{p} os%"), "settle s");
    }
    if with_spec {
        head += " | meets";
    }
    let _ = writeln!(o, "{head}");
    for r in rows {
        let mut line = format!(
            "{:<w$} {:>2} {:>8} {:>10} | {:>6} {:>8}",
            r.controller,
            r.order,
            // T as the recommendation gives it: rounded down to four digits, so that the
            // settling bound it was chosen for still holds (and the table and `apply:` agree).
            Sig::new(ngpc_sim::numbers::floor_sig(r.horizon_s, 4)),
            Sig::new(r.k0),
            Sig::new(r.nominal_overshoot_pct),
            Sig::new(r.nominal_settling_s)
        );
        for m in &r.runs {
            let os = if m.failure.is_some() {
                "failed".to_owned()
            } else {
                cell(m.overshoot_pct, "-")
            };
            let settle = cell(m.settling_s, "never");
            let _ = write!(line, " | {os:>6} {settle:>8}");
        }
        if let Some(meets) = r.meets {
            line += if meets { " | yes" } else { " | no" };
        }
        let _ = writeln!(o, "{line}");
        for n in &r.notes {
            let _ = writeln!(o, "{:<w$}   note: {n}", "");
        }
    }
}

/// A measured value to the tables' digits, or `never`/`-` where it has none.
pub(super) fn cell(v: Option<f64>, none: &str) -> String {
    v.map_or_else(|| none.to_owned(), |x| Sig::new(x).to_string())
}

impl Report {
    /// The table as `ngpc tune --scenario` prints it.
    pub fn text(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let plants: Vec<&str> = self.plants.iter().map(|p| p.name()).collect();
        let unit = &self.output_unit;
        let _ = writeln!(
            o,
            "tune {}: rho = {}, a step of {} {unit}, on {}",
            self.scenario,
            self.rho,
            Num(ngpc_sim::numbers::round_sig(self.step, 12)),
            plants.join(" and ")
        );
        if let Some(s) = &self.spec {
            let bound = s.overshoot_max_pct.map_or("any overshoot".to_owned(), |m| {
                format!("overshoot <= {} %", Num(m))
            });
            let _ = writeln!(
                o,
                "spec: 2 % settling <= {} s, {bound}; designed for settling <= {} s (the spec's \
                 settling time less a {} % safety margin, --margin); \"meets\": every run meets \
                 the spec itself",
                Num(s.settling_s),
                Num(s.design_settling_s()),
                Num(s.margin_pct)
            );
        }
        let _ = writeln!(
            o,
            "nominal: the error dynamics from a bumpless start, no friction or saturation; \
             measured: this scenario's runs (settling from the step)"
        );
        rows_table(&mut o, &self.rows, &plants, self.spec.is_some());
        for rec in &self.recommended {
            match (rec.order, rec.horizon_s) {
                (Some(r), Some(t)) => {
                    let _ = writeln!(
                        o,
                        "recommended for {}: r = {r}, T = {} s (--set controller[{}].order={r} --set \
                         controller[{}].horizon_s={})",
                        rec.controller,
                        Num(t),
                        rec.controller,
                        rec.controller,
                        Num(t)
                    );
                }
                _ => {
                    let hint = if rec.paper_start {
                        format!(
                            "start = \"bumpless\" follows the table: --set controller[{}].start=bumpless",
                            rec.controller
                        )
                    } else {
                        "relax the spec, or see the notes".to_owned()
                    };
                    let _ = writeln!(
                        o,
                        "recommended for {}: none of these (r, T) meets the spec on every plant; {hint}",
                        rec.controller
                    );
                }
            }
        }
        o
    }
}
