//! A sweep's picture: a summary metric against the swept value, one curve per (plant,
//! controller), Monte Carlo points as dots around their mean (a heat map of two keys:
//! `heat_map`).

use std::collections::HashMap;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{DrawResult, LEGEND_W, axis_label, colour, draw_legend, err, range_of};
use crate::output::Failure;

/// A sweep's rows as read back.
#[derive(Clone, Debug, Default)]
pub struct SweepTable {
    /// The swept keys, in column order.
    pub keys: Vec<String>,
    /// The metric columns.
    pub metrics: Vec<String>,
    /// Each row: swept values (text), plant, controller, status, metrics (NaN when empty).
    pub rows: Vec<SweepRow>,
}

/// One row of a sweep table.
#[derive(Clone, Debug, Default)]
pub struct SweepRow {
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
    /// The series: (plant, controller), in first-appearance order.
    pub(super) series: Vec<(String, String)>,
    /// Each row's series (an index into `series`).
    pub(super) series_of: Vec<usize>,
}

pub(super) fn plan_sweep(
    path: &Path,
    t: &SweepTable,
    how: &SweepPlot,
) -> Result<SweepPlan, Failure> {
    let metric_name = how
        .metric
        .clone()
        .unwrap_or_else(|| "steady_state_error".into());
    let metric = t
        .metrics
        .iter()
        .position(|m| *m == metric_name)
        .ok_or_else(|| {
            Failure::BadInput(format!(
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
            return Err(Failure::BadInput(format!(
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
            return Err(Failure::BadInput(format!(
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
        return Err(Failure::BadInput(format!(
            "{}: no row has a value of {metric_name}",
            path.display()
        )));
    }
    let log = how.log.unwrap_or_else(|| spans_decades(&values));
    let (series, series_of) = series_of_rows(t);
    Ok(SweepPlan {
        metric,
        metric_name,
        x,
        y,
        log,
        series,
        series_of,
    })
}

/// The series (plant, controller) in first-appearance order, and each row's series: one hash
/// look-up a row.
fn series_of_rows(t: &SweepTable) -> (Vec<(String, String)>, Vec<usize>) {
    let mut series: Vec<(String, String)> = Vec::new();
    let mut index: HashMap<(&str, &str), usize> = HashMap::new();
    let of = t
        .rows
        .iter()
        .map(|r| {
            *index
                .entry((r.plant.as_str(), r.controller.as_str()))
                .or_insert_with(|| {
                    series.push((r.plant.clone(), r.controller.clone()));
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
) -> Result<(usize, Option<usize>), Failure> {
    let key = |name: &str, flag: &str| {
        t.keys.iter().position(|k| k == name).ok_or_else(|| {
            Failure::BadInput(format!(
                "{flag} {name}: not a swept key of {} (it has: {})",
                path.display(),
                t.keys.join(", ")
            ))
        })
    };
    let distinct = |i: usize| {
        let mut v: Vec<&str> = t.rows.iter().map(|r| r.values[i].as_str()).collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    let varied: Vec<usize> = (0..t.keys.len())
        .filter(|&i| t.keys[i] != "monte_carlo_run" && distinct(i) > 1)
        .collect();
    Ok(match (&how.x, &how.y) {
        (Some(x), y) => (
            key(x, "--x")?,
            y.as_deref().map(|y| key(y, "--y")).transpose()?,
        ),
        (None, Some(y)) => {
            let y = key(y, "--y")?;
            let x = varied.iter().copied().find(|&i| i != y).ok_or_else(|| {
                Failure::BadInput(format!(
                    "--y: {} has no other swept key for x",
                    path.display()
                ))
            })?;
            (x, Some(y))
        }
        (None, None) => match varied.as_slice() {
            [] => {
                return Err(Failure::BadInput(format!(
                    "{}: no swept key takes more than one value; nothing to plot against",
                    path.display()
                )));
            }
            [x] => (*x, None),
            [x, y] if distinct(*x) * distinct(*y) == distinct_pairs(t, *x, *y) => (*x, Some(*y)),
            _ => {
                return Err(Failure::BadInput(format!(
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
    let (x0, x1) = range_of(xs.iter());
    let (y0, y1) = range_of(shown_ms.iter());
    let key = &t.keys[plan.x];
    let mut ch = ChartBuilder::on(&plots)
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(95)
        .caption(
            format!("{} against {key}", plan.metric_name),
            ("sans-serif", 20),
        )
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    let log = plan.log;
    let y_label = |v: &f64| {
        if log {
            format!("1e{v:.0}")
        } else {
            format!("{v:.3e}")
        }
    };
    ch.configure_mesh()
        .x_desc(axis_label(key))
        .y_desc(if log {
            format!("{} (log scale)", axis_label(&plan.metric_name))
        } else {
            axis_label(&plan.metric_name)
        })
        .y_label_formatter(&y_label)
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let mut entries = Vec::new();
    for ((si, s), rows) in plan.series.iter().enumerate().zip(rows_by_series(plan)) {
        let c = colour(si);
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .map(|&i| (xs[i], shown_ms[i]))
            .filter(|(x, m)| x.is_finite() && m.is_finite())
            .collect();
        // The mean at each x (Monte Carlo points around it).
        let by_x = means_by_x(&pts);
        let several = by_x.iter().any(|e| e.2 > 1);
        if several {
            ch.draw_series(pts.iter().map(|&p| Circle::new(p, 2, c.mix(0.35).filled())))
                .map_err(err)?;
        }
        // The model plant's curves narrower: where both plants agree, both show.
        let (width, dot) = if s.0 == "model" { (1, 3) } else { (3, 5) };
        ch.draw_series(LineSeries::new(
            by_x.iter().map(|e| (e.0, e.1 / e.2 as f64)),
            c.stroke_width(width),
        ))
        .map_err(err)?;
        ch.draw_series(
            by_x.iter()
                .map(|e| Circle::new((e.0, e.1 / e.2 as f64), dot, c.filled())),
        )
        .map_err(err)?;
        entries.push((
            format!("{} / {}", s.0, s.1),
            c.stroke_width(width + 1),
            false,
        ));
    }
    let mut notes = vec!["model plant: the narrower line"];
    if log {
        notes.push("values ≤ 0 drawn at the smallest > 0");
    }
    if t.keys.iter().any(|k| k == "monte_carlo_run") {
        notes.push("dots: Monte Carlo runs; line: their mean");
    }
    draw_legend(&legend, "plant / controller", &entries, &notes)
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
        let (series, of) = series_of_rows(&t);
        let names: Vec<(&str, &str)> = series
            .iter()
            .map(|(p, c)| (p.as_str(), c.as_str()))
            .collect();
        assert_eq!(names, [("model", "b"), ("engine", "a"), ("model", "a")]);
        assert_eq!(of, [0, 1, 0, 2]);
    }
}
