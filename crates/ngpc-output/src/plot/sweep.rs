//! A sweep's picture: a summary metric against the swept value, one curve per (plant,
//! controller) — a colour per controller, the plant by the line's style — and per value of a
//! second swept key, Monte Carlo points as dots around their mean, the runs that never settle
//! marked at the top (a heat map of two keys: `heat_map`).

use std::collections::HashMap;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor as text;

use super::{
    Chart, DrawResult, Entry, LEGEND_W, Stroke, axis_label, colour, cut_to, draw_legend, draw_line,
    err, fitting_size, log_ticks, range_of, tick_label,
};
use crate::OutputError;
use ngpc_sim::input::Sig;

/// A sweep's rows as read back.
#[derive(Clone, Debug, Default)]
pub struct SweepTable {
    /// The swept keys, in column order.
    pub keys: Vec<String>,
    /// The metric columns.
    pub metrics: Vec<String>,
    /// Each row: swept values (text), plant, controller, status, metrics (NaN when empty).
    pub rows: Vec<SweepRow>,
    /// What the metrics are of and in, as the CSV's last columns say.
    pub about: SweepAbout,
}

/// A sweep's scenario, output and units, from the CSV's last columns
/// ([`crate::csv::SWEEP_TAIL`]): each `None` where a CSV has no such column or its rows
/// differ (a sweep over `model.kind`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SweepAbout {
    /// The scenario's name.
    pub scenario: Option<String>,
    /// The output the metrics are of (`position`, `velocity`, a formula model's state).
    pub output: Option<String>,
    /// Its unit.
    pub output_unit: Option<String>,
    /// The unit of u.
    pub input_unit: Option<String>,
    /// The unit of the disturbance.
    pub disturbance_unit: Option<String>,
}

/// `unit` in a compound: parenthesised when it is itself one (`m/s` → `(m/s)`).
fn factor(unit: &str) -> String {
    if unit.contains(['/', '*', '·', ' ']) {
        format!("({unit})")
    } else {
        unit.to_owned()
    }
}

impl SweepAbout {
    /// A metric's unit: the output's for the output's metrics (`m·s` for the IAE of a
    /// position), u's for `max_abs_u` (none for a command without one), the disturbance's;
    /// else by the name's suffix ([`super::unit_of`]). Without the CSV's say: the family's
    /// possibilities.
    pub fn unit(&self, metric: &str) -> String {
        let y = self.output_unit.as_deref();
        match metric {
            "final_output" | "final_error" | "steady_state_error" | "peak_output" => {
                y.unwrap_or("m or m/s").to_owned()
            }
            "iae" => y.map_or("m·s or m".into(), |y| match y {
                "" => "s".into(),
                y => format!("{}·s", factor(y)),
            }),
            "ise" => y.map_or("m²·s or m²/s".into(), |y| match y {
                "" => "s".into(),
                y => format!("{}²·s", factor(y)),
            }),
            "max_abs_u" => match self.input_unit.as_deref() {
                None | Some("u") => String::new(),
                Some(u) => u.to_owned(),
            },
            "final_disturbance_estimate_n" | "final_true_disturbance_n" => {
                self.disturbance_unit.clone().unwrap_or_else(|| "N".into())
            }
            _ => super::unit_of(metric).to_owned(),
        }
    }

    /// A metric's axis label: `name of output [unit]` for the output's metrics, else
    /// `name [unit]` (`name` without a unit).
    pub fn label(&self, metric: &str) -> String {
        let of = match (metric, &self.output) {
            (
                "final_output" | "final_error" | "steady_state_error" | "peak_output" | "iae"
                | "ise",
                Some(o),
            ) => format!("{metric} of {o}"),
            _ => metric.to_owned(),
        };
        match self.unit(metric) {
            u if u.is_empty() => of,
            u => format!("{of} [{u}]"),
        }
    }
}

/// One row of a sweep table.
#[derive(Clone, Debug, Default)]
pub struct SweepRow {
    /// The variant's index (the CSV's first column).
    pub variant: usize,
    /// The swept keys' values, as written.
    pub values: Vec<String>,
    /// `engine` or `model`.
    pub plant: String,
    /// The controller's label.
    pub controller: String,
    /// The run's status.
    pub status: String,
    /// The metrics (NaN where the cell is empty).
    pub metrics: Vec<f64>,
}
/// What a sweep picture shows.
#[derive(Clone, Debug, Default)]
pub struct SweepPlot {
    /// The metric (a summary field; default `steady_state_error`).
    pub metric: Option<String>,
    /// The key on the x axis (default: the one swept key with more than one value).
    pub x: Option<String>,
    /// The key on the y axis of a heat map (default: the second swept key, when there are two).
    pub y: Option<String>,
    /// A logarithmic metric axis: `None` decides from the data (positive, spanning more than
    /// two decades).
    pub log: Option<bool>,
}

/// The most cells a heat map has (x values × y values): the picture has 1100 × 650 pixels,
/// and each series keeps a sum and a count per cell.
pub const MAX_HEAT_MAP_CELLS: usize = 1_000_000;

/// The distinct numbers key `k` takes, sorted (`total_cmp`; equal ones once): a heat map's
/// axis.
pub(super) fn axis_values(t: &SweepTable, k: usize) -> Vec<f64> {
    let mut v: Vec<f64> = t
        .rows
        .iter()
        .filter_map(|r| r.values[k].parse().ok())
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// What a sweep picture draws, decided from the table and the options.
pub(super) struct SweepPlan {
    pub(super) metric: usize,
    pub(super) metric_name: String,
    pub(super) x: usize,
    pub(super) y: Option<usize>,
    pub(super) log: bool,
    /// A second swept key drawn as one curve per value (a curve plot only).
    pub(super) group: Option<usize>,
    /// The series: (plant, controller, the group key's value or empty), in first-appearance
    /// order.
    pub(super) series: Vec<Series>,
    /// Each row's series (an index into `series`).
    pub(super) series_of: Vec<usize>,
}

/// A series: (plant, controller, the value of the key its curves are split by, or empty).
pub(super) type Series = (String, String, String);

/// The most values a second swept key may take to be drawn as one curve per value beside
/// `--x` (beyond it: a heat map, `--y`).
pub const MAX_CURVE_GROUPS: usize = 8;

/// Whether a row never settled: an `ok` run without a settling time (it did not stay within
/// 2 % by its end), drawn as "never" rather than left out.
pub(super) fn never_settled(plan: &SweepPlan, r: &SweepRow) -> bool {
    plan.metric_name == "settling_time_s" && r.status == "ok" && r.metrics[plan.metric].is_nan()
}

pub(super) fn plan_sweep(
    path: &Path,
    t: &SweepTable,
    how: &SweepPlot,
) -> Result<SweepPlan, OutputError> {
    let metric_name = how
        .metric
        .clone()
        .unwrap_or_else(|| "steady_state_error".into());
    let metric = t
        .metrics
        .iter()
        .position(|m| *m == metric_name)
        .ok_or_else(|| {
            OutputError::Refused(format!(
                "--metric {metric_name}: not a column of {} (it has: {})",
                path.display(),
                t.metrics.join(", ")
            ))
        })?;
    let (x, y) = choose_axes(path, t, how)?;
    for (i, flag) in [(Some(x), "--x"), (y, "--y")] {
        let Some(i) = i else { continue };
        if let Some((n, r)) = t
            .rows
            .iter()
            .enumerate()
            .find(|(_, r)| r.values[i].parse::<f64>().is_err())
        {
            return Err(OutputError::Refused(format!(
                "{flag} {}: row {} has `{}`, not a number",
                t.keys[i],
                n + 1,
                r.values[i]
            )));
        }
    }
    if let Some(y) = y {
        let (nx, ny) = (axis_values(t, x).len(), axis_values(t, y).len());
        if nx.saturating_mul(ny) > MAX_HEAT_MAP_CELLS {
            return Err(OutputError::Refused(format!(
                "--x {} --y {}: a heat map of {nx} × {ny} cells in {}; at most \
                 {MAX_HEAT_MAP_CELLS} (more than the picture has pixels)",
                t.keys[x],
                t.keys[y],
                path.display()
            )));
        }
    }
    let values: Vec<f64> = t
        .rows
        .iter()
        .map(|r| r.metrics[metric])
        .filter(|v| v.is_finite())
        .collect();
    if values.is_empty() {
        return Err(OutputError::Refused(format!(
            "{}: no row has a value of {metric_name}",
            path.display()
        )));
    }
    let log = how.log.unwrap_or_else(|| spans_decades(&values));
    let group = match y {
        Some(_) => None,
        None => curve_group(path, t, x)?,
    };
    let (series, series_of) = series_of_rows(t, group);
    Ok(SweepPlan {
        metric,
        metric_name,
        x,
        y,
        log,
        group,
        series,
        series_of,
    })
}

/// How many distinct texts key `k` takes.
fn distinct(t: &SweepTable, k: usize) -> usize {
    let mut v: Vec<&str> = t.rows.iter().map(|r| r.values[k].as_str()).collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}

/// The keys of a grid that vary: not `monte_carlo_run`, and not drawn per Monte Carlo run (a
/// drawn key takes more values than the grid has points: about one per row).
fn grid_keys_varied(t: &SweepTable) -> Vec<usize> {
    let mc = t.keys.iter().position(|k| k == "monte_carlo_run");
    let runs = mc.map_or(1, |k| distinct(t, k));
    let (series, _) = series_of_rows(t, None);
    let per_series = t.rows.len() / series.len().max(1);
    (0..t.keys.len())
        .filter(|&k| Some(k) != mc)
        .filter(|&k| {
            let d = distinct(t, k);
            d > 1 && d * runs <= per_series
        })
        .collect()
}

/// Whether key `k` takes more than one value among the rows of one (plant, controller) at
/// one value of key `x`: a curve against `x` alone would pool them.
fn pooled(t: &SweepTable, x: usize, k: usize) -> bool {
    let mut first: HashMap<(&str, &str, &str), &str> = HashMap::new();
    t.rows.iter().any(|r| {
        let v = r.values[k].as_str();
        let at = (
            r.plant.as_str(),
            r.controller.as_str(),
            r.values[x].as_str(),
        );
        *first.entry(at).or_insert(v) != v
    })
}

/// The second grid key that varies beside `--x` alone (and would be pooled: see [`pooled`]),
/// drawn as one curve per value; refused (naming it and `--y`) where it takes more than
/// [`MAX_CURVE_GROUPS`] values, or where more than one other key would be pooled.
fn curve_group(path: &Path, t: &SweepTable, x: usize) -> Result<Option<usize>, OutputError> {
    let others: Vec<usize> = grid_keys_varied(t)
        .into_iter()
        .filter(|&k| k != x && pooled(t, x, k))
        .collect();
    let named = |ks: &[usize]| {
        ks.iter()
            .map(|&k| format!("{} ({} values)", t.keys[k], distinct(t, k)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match others.as_slice() {
        [] => Ok(None),
        [k] if distinct(t, *k) <= MAX_CURVE_GROUPS => Ok(Some(*k)),
        [k] => Err(OutputError::Refused(format!(
            "--x {}: {} also sweeps {}, more than {MAX_CURVE_GROUPS} curves per controller; \
             draw a heat map with --y {}",
            t.keys[x],
            path.display(),
            named(&others),
            t.keys[*k]
        ))),
        _ => Err(OutputError::Refused(format!(
            "--x {}: {} also sweeps {}; their rows would be pooled into one curve: a curve \
             per value takes one other key, a heat map takes --y KEY (one of them)",
            t.keys[x],
            path.display(),
            named(&others)
        ))),
    }
}

/// The series (plant, controller, the `group` key's value) in first-appearance order, and
/// each row's series: one hash look-up a row.
fn series_of_rows(t: &SweepTable, group: Option<usize>) -> (Vec<Series>, Vec<usize>) {
    let mut series: Vec<Series> = Vec::new();
    let mut index: HashMap<(&str, &str, &str), usize> = HashMap::new();
    let of = t
        .rows
        .iter()
        .map(|r| {
            let g = group.map_or("", |k| r.values[k].as_str());
            *index
                .entry((r.plant.as_str(), r.controller.as_str(), g))
                .or_insert_with(|| {
                    series.push((r.plant.clone(), r.controller.clone(), g.to_owned()));
                    series.len() - 1
                })
        })
        .collect();
    (series, of)
}

/// The rows of each series, in row order.
pub(super) fn rows_by_series(plan: &SweepPlan) -> Vec<Vec<usize>> {
    let mut rows = vec![Vec::new(); plan.series.len()];
    for (i, &s) in plan.series_of.iter().enumerate() {
        rows[s].push(i);
    }
    rows
}

/// The mean of the points at each x, sorted by x: `(x, sum, count)`, each sum in the points'
/// order. Points whose x are equal (`==`: 0 and −0 are one x, shown as the first seen) are one
/// group; a stable sort on the x with −0 made 0 keeps each group's points in their order, so
/// this is n·log n where a search of the groups per point was quadratic.
pub(super) fn means_by_x(pts: &[(f64, f64)]) -> Vec<(f64, f64, usize)> {
    let key = |x: f64| x + 0.0; // −0 + 0 = +0
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.sort_by(|&a, &b| key(pts[a].0).total_cmp(&key(pts[b].0)));
    let mut out: Vec<(f64, f64, usize)> = Vec::new();
    for i in order {
        let (x, m) = pts[i];
        match out.last_mut() {
            Some(e) if e.0 == x => {
                e.1 += m;
                e.2 += 1;
            }
            _ => out.push((x, m, 1)),
        }
    }
    out
}

/// Log when no value is negative and the positive ones span more than two decades (zeros,
/// such as an exactly rejected offset, are drawn at the smallest positive value).
fn spans_decades(values: &[f64]) -> bool {
    let lo = values
        .iter()
        .copied()
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    values.iter().all(|v| *v >= 0.0) && lo.is_finite() && hi / lo > 100.0
}

/// The keys on the x axis and (for a heat map) the y axis: as asked, or the keys that vary
/// (two only where they form a full grid).
fn choose_axes(
    path: &Path,
    t: &SweepTable,
    how: &SweepPlot,
) -> Result<(usize, Option<usize>), OutputError> {
    let key = |name: &str, flag: &str| {
        t.keys.iter().position(|k| k == name).ok_or_else(|| {
            OutputError::Refused(format!(
                "{flag} {name}: not a swept key of {} (it has: {})",
                path.display(),
                t.keys.join(", ")
            ))
        })
    };
    let distinct = |i: usize| distinct(t, i);
    // The grid's keys that vary; a Monte Carlo sweep without a grid: its drawn keys.
    let varied = match grid_keys_varied(t) {
        g if g.is_empty() => (0..t.keys.len())
            .filter(|&i| t.keys[i] != "monte_carlo_run" && distinct(i) > 1)
            .collect(),
        g => g,
    };
    Ok(match (&how.x, &how.y) {
        (Some(x), y) => (
            key(x, "--x")?,
            y.as_deref().map(|y| key(y, "--y")).transpose()?,
        ),
        (None, Some(y)) => {
            let y = key(y, "--y")?;
            let x = varied.iter().copied().find(|&i| i != y).ok_or_else(|| {
                OutputError::Refused(format!(
                    "--y: {} has no other swept key for x",
                    path.display()
                ))
            })?;
            (x, Some(y))
        }
        (None, None) => match varied.as_slice() {
            [] => {
                return Err(OutputError::Refused(format!(
                    "{}: no swept key takes more than one value; nothing to plot against",
                    path.display()
                )));
            }
            [x] => (*x, None),
            [x, y] if distinct(*x) * distinct(*y) == distinct_pairs(t, *x, *y) => (*x, Some(*y)),
            _ => {
                return Err(OutputError::Refused(format!(
                    "{}: several keys vary ({}); choose with --x KEY (and --y KEY for a heat map)",
                    path.display(),
                    varied
                        .iter()
                        .map(|&i| t.keys[i].as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        },
    })
}

/// How many distinct (key `x`, key `y`) value pairs the rows have.
fn distinct_pairs(t: &SweepTable, x: usize, y: usize) -> usize {
    let mut pairs: Vec<(&str, &str)> = t
        .rows
        .iter()
        .map(|r| (r.values[x].as_str(), r.values[y].as_str()))
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    pairs.len()
}

/// The metric as drawn: its log10 on a log axis (non-positive values at the floor).
fn shown(v: f64, log: bool, floor: f64) -> f64 {
    if log { v.max(floor).log10() } else { v }
}

/// Each row's metric as drawn (see [`shown`]; the floor is the smallest positive value).
pub(super) fn shown_metric(t: &SweepTable, plan: &SweepPlan) -> Vec<f64> {
    let ms: Vec<f64> = t.rows.iter().map(|r| r.metrics[plan.metric]).collect();
    let floor = ms
        .iter()
        .copied()
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    ms.iter().map(|&v| shown(v, plan.log, floor)).collect()
}

/// The colour of each series: one per (controller, group value), the plants sharing it.
fn series_colours(plan: &SweepPlan) -> (Vec<usize>, Vec<(String, String)>) {
    let mut kinds: Vec<(String, String)> = Vec::new();
    let of = plan
        .series
        .iter()
        .map(|(_, c, g)| {
            let k = (c.clone(), g.clone());
            match kinds.iter().position(|x| *x == k) {
                Some(i) => i,
                None => {
                    kinds.push(k);
                    kinds.len() - 1
                }
            }
        })
        .collect();
    (of, kinds)
}

/// The curves of a sweep: per series the mean at each x (Monte Carlo runs as dots around it),
/// a colour per (controller, group value), the plant by the line's style; the runs that never
/// settle as triangles on a line marked `never` at the top.
pub(super) fn draw_sweep_curves<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    t: &SweepTable,
    plan: &SweepPlan,
) -> DrawResult {
    let (w, _) = root.dim_in_pixel();
    let (plots, legend) = root.split_horizontally(w.saturating_sub(LEGEND_W + 40));
    let xs: Vec<f64> = t
        .rows
        .iter()
        .map(|r| r.values[plan.x].parse().unwrap_or(f64::NAN))
        .collect();
    let shown_ms = shown_metric(t, plan);
    let never: Vec<bool> = t.rows.iter().map(|r| never_settled(plan, r)).collect();
    let (x0, x1) = range_of(xs.iter());
    let (y0, mut y1) = range_of(shown_ms.iter());
    let any_never = never.iter().any(|n| *n);
    // Room at the top for the runs that never settle.
    let y_never = y1 + 0.04 * (y1 - y0);
    if any_never {
        y1 += 0.08 * (y1 - y0);
    }
    let mut ch = sweep_chart(&plots, t, plan, (x0, x1), (y0, y1))?;
    if plan.log {
        floor_note(&plots, &ch, t, plan)?;
    }
    if any_never {
        never_line(&plots, &mut ch, (x0, x1), y_never)?;
    }
    let (colour_of, kinds) = series_colours(plan);
    let mut order: Vec<usize> = (0..plan.series.len()).collect();
    order.sort_by_key(|&s| Stroke::of_plant(&plan.series[s].0) == Stroke::Dashed);
    let rows = rows_by_series(plan);
    for si in order {
        let s = &plan.series[si];
        let c = colour(colour_of[si]);
        let pts: Vec<(f64, f64)> = rows[si]
            .iter()
            .map(|&i| (xs[i], shown_ms[i]))
            .filter(|(x, m)| x.is_finite() && m.is_finite())
            .collect();
        // The mean at each x (Monte Carlo points around it).
        let by_x = means_by_x(&pts);
        if by_x.iter().any(|e| e.2 > 1) {
            ch.draw_series(pts.iter().map(|&p| Circle::new(p, 2, c.mix(0.35).filled())))
                .map_err(err)?;
        }
        let means: Vec<(f64, f64)> = by_x.iter().map(|e| (e.0, e.1 / e.2 as f64)).collect();
        draw_line(&mut ch, means.clone(), c, 2, Stroke::of_plant(&s.0))?;
        let dot = if s.0 == "engine" { 5 } else { 3 };
        // A point whose every value is ≤ 0 sits at a log axis's floor, not at its value: a ring,
        // not a dot, so it is not read as the floor's value (`floor_note` says so in words).
        let floored = |x: f64| {
            plan.log
                && rows[si]
                    .iter()
                    .filter(|&&i| xs[i] == x)
                    .all(|&i| t.rows[i].metrics[plan.metric] <= 0.0)
        };
        for &p in &means {
            let style = if floored(p.0) {
                c.stroke_width(2)
            } else {
                c.filled()
            };
            ch.draw_series(std::iter::once(Circle::new(p, dot, style)))
                .map_err(err)?;
        }
        ch.draw_series(
            rows[si]
                .iter()
                .filter(|&&i| never[i] && xs[i].is_finite())
                .map(|&i| TriangleMarker::new((xs[i], y_never), 5, c.filled())),
        )
        .map_err(err)?;
    }
    let never_count = never.iter().filter(|n| **n).count();
    draw_sweep_legend(&legend, t, plan, &kinds, never_count)
}

/// The chart of a sweep's curves: its caption (the scenario, the metric, the key; shrunk to
/// fit), the axes labelled with the key's and the metric's names and units, a log axis ticked
/// at whole decades or 1-2-5 steps.
fn sweep_chart<'a, DB: DrawingBackend>(
    plots: &'a DrawingArea<DB, Shift>,
    t: &SweepTable,
    plan: &SweepPlan,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<Chart<'a, DB>, String> {
    let key = &t.keys[plan.x];
    let caption = match &t.about.scenario {
        Some(sc) => format!("{sc}: {} against {key}", plan.metric_name),
        None => format!("{} against {key}", plan.metric_name),
    };
    let (pw, _) = plots.dim_in_pixel();
    let size = fitting_size(plots, &caption, 20, 11, pw.saturating_sub(30)).unwrap_or(11);
    let mut ch = ChartBuilder::on(plots)
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(95)
        .caption(
            cut_to(plots, &caption, size, pw.saturating_sub(30)),
            ("sans-serif", size),
        )
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    let log = plan.log;
    let (x_span, y_span) = (x1 - x0, y1 - y0);
    let (x_fmt, y_fmt) = (
        |v: &f64| tick_label(*v, x_span),
        |v: &f64| tick_label(*v, y_span),
    );
    let mut mesh = ch.configure_mesh();
    mesh.x_desc(axis_label(key))
        .y_desc(if log {
            format!("{} (log scale)", t.about.label(&plan.metric_name))
        } else {
            t.about.label(&plan.metric_name)
        })
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235));
    if log {
        // Labelled at whole decades (or 1-2-5 steps) below, not at plotters' steps.
        mesh.y_labels(0);
    }
    mesh.draw().map_err(err)?;
    if log {
        log_axis(plots, &mut ch, (x0, x1), (y0, y1))?;
    }
    Ok(ch)
}

/// On a log axis, the values ≤ 0 (an offset rejected exactly, no overshoot) are drawn at the
/// floor, the smallest positive value: said on the picture, inside the plot's top left, with
/// how many there are, so that a point at the floor is not read as that value.
fn floor_note<DB: DrawingBackend>(
    plots: &DrawingArea<DB, Shift>,
    ch: &Chart<'_, DB>,
    t: &SweepTable,
    plan: &SweepPlan,
) -> DrawResult {
    let ms: Vec<f64> = t.rows.iter().map(|r| r.metrics[plan.metric]).collect();
    let zeros = ms.iter().filter(|v| **v <= 0.0).count();
    if zeros == 0 {
        return Ok(());
    }
    let floor = ms
        .iter()
        .copied()
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    let (x, y) = ch.plotting_area().get_base_pixel();
    let (bx, by) = plots.get_base_pixel();
    let text = format!(
        "{zeros} value{} ≤ 0 drawn as rings at the floor {} (log axis)",
        if zeros == 1 { "" } else { "s" },
        Sig::digits(floor, 3).trim()
    );
    plots
        .draw(&Text::new(
            text,
            (x - bx + 8, y - by + 6),
            ("sans-serif", 13).into_font().color(&RGBColor(90, 90, 90)),
        ))
        .map_err(err)
}

/// The line the runs that never settle are drawn on, at `y`, labelled `never` left of the axis.
fn never_line<DB: DrawingBackend>(
    plots: &DrawingArea<DB, Shift>,
    ch: &mut Chart<'_, DB>,
    (x0, x1): (f64, f64),
    y: f64,
) -> DrawResult {
    let left = ch.backend_coord(&(x0, y));
    let (bx, by) = plots.get_base_pixel();
    plots
        .draw(&Text::new(
            "never",
            (left.0 - bx - 6, left.1 - by),
            ("sans-serif", 13)
                .into_font()
                .color(&BLACK)
                .pos(text::Pos::new(text::HPos::Right, text::VPos::Center)),
        ))
        .map_err(err)?;
    ch.draw_series(DashedLineSeries::new(
        [(x0, y), (x1, y)],
        3,
        3,
        RGBColor(170, 170, 170).stroke_width(1),
    ))
    .map_err(err)?;
    Ok(())
}

/// A sweep's legend: a colour per (controller, group value), a line style per plant, and notes
/// on the log scale, the Monte Carlo dots and the `never_count` runs that never settle.
fn draw_sweep_legend<DB: DrawingBackend>(
    legend: &DrawingArea<DB, Shift>,
    t: &SweepTable,
    plan: &SweepPlan,
    kinds: &[(String, String)],
    never_count: usize,
) -> DrawResult {
    let group = plan
        .group
        .map(|k| t.keys[k].rsplit('.').next().unwrap_or(""));
    let mut entries: Vec<Entry> = kinds
        .iter()
        .enumerate()
        .map(|(i, (c, g))| {
            let text = match group {
                Some(k) => format!("{c}, {k} = {g}"),
                None => c.clone(),
            };
            (text, colour(i), 3, Stroke::Solid)
        })
        .collect();
    let plants = super::plants_of(plan.series.iter().map(|s| s.0.as_str()));
    entries.extend(super::style_keys(&plants, 2));
    // (Values ≤ 0 on a log axis are noted inside the plot, with their count: `floor_note`.)
    let mut notes: Vec<String> = Vec::new();
    if t.keys.iter().any(|k| k == "monte_carlo_run") {
        notes.push("dots: Monte Carlo runs; line: their mean".into());
    }
    if never_count > 0 {
        notes.push(format!(
            "▲ at \"never\": {never_count} run(s) that never settle (not within 2 % at the end)"
        ));
    }
    draw_legend(legend, "controller", &entries, &notes)
}

/// A log10 axis's ticks at whole decades or 1-2-5 steps ([`log_ticks`]): a light line across
/// the plot and the label left of the axis.
fn log_axis<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ch: &mut Chart<'_, DB>,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> DrawResult {
    for (v, label) in log_ticks(y0, y1) {
        if v < y0 || v > y1 {
            continue;
        }
        ch.draw_series(LineSeries::new(
            [(x0, v), (x1, v)],
            RGBColor(220, 220, 220).stroke_width(1),
        ))
        .map_err(err)?;
        let p = ch.backend_coord(&(x0, v));
        let (bx, by) = area.get_base_pixel();
        area.draw(&Text::new(
            label,
            (p.0 - bx - 6, p.1 - by),
            ("sans-serif", 13)
                .into_font()
                .color(&BLACK)
                .pos(text::Pos::new(text::HPos::Right, text::VPos::Center)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The means as the picture computed them before (a search of the groups per point:
    /// quadratic): the second formulation the grouping is checked against.
    fn means_by_search(pts: &[(f64, f64)]) -> Vec<(f64, f64, usize)> {
        let mut by_x: Vec<(f64, f64, usize)> = Vec::new();
        for &(x, m) in pts {
            match by_x.iter_mut().find(|e| e.0 == x) {
                Some(e) => {
                    e.1 += m;
                    e.2 += 1;
                }
                None => by_x.push((x, m, 1)),
            }
        }
        by_x.sort_by(|a, b| a.0.total_cmp(&b.0));
        by_x
    }

    #[test]
    fn the_means_by_x_are_those_of_the_search_bit_for_bit() {
        // Repeated x in any order (Monte Carlo), 0 and −0, infinities, sums whose order shows.
        let xs = [
            0.5,
            -0.0,
            0.0,
            1e-300,
            -2.0,
            0.5,
            f64::INFINITY,
            0.1 + 0.2,
            0.3,
            -0.0,
        ];
        let pts: Vec<(f64, f64)> = (0..5000)
            .map(|i| {
                let x = xs[(i * 7 + i / 13) % xs.len()];
                (x, (i as f64 * 0.37).sin() * 10f64.powi((i % 9) as i32 - 4))
            })
            .collect();
        let (a, b) = (means_by_x(&pts), means_by_search(&pts));
        assert_eq!(a.len(), b.len());
        for (p, q) in a.iter().zip(&b) {
            assert_eq!(
                (p.0.to_bits(), p.1.to_bits(), p.2),
                (q.0.to_bits(), q.1.to_bits(), q.2)
            );
        }
        assert!(means_by_x(&[]).is_empty());
    }

    #[test]
    fn each_row_has_its_series_in_first_appearance_order() {
        let row = |p: &str, c: &str| SweepRow {
            plant: p.into(),
            controller: c.into(),
            ..Default::default()
        };
        let t = SweepTable {
            rows: vec![
                row("model", "b"),
                row("engine", "a"),
                row("model", "b"),
                row("model", "a"),
            ],
            ..Default::default()
        };
        let (series, of) = series_of_rows(&t, None);
        let names: Vec<(&str, &str)> = series
            .iter()
            .map(|(p, c, _)| (p.as_str(), c.as_str()))
            .collect();
        assert_eq!(names, [("model", "b"), ("engine", "a"), ("model", "a")]);
        assert_eq!(of, [0, 1, 0, 2]);
    }
}
