//! A heat map per (plant, controller) of a sweep over two keys on a grid: the metric's mean in
//! each cell, in viridis, with a colour bar.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor as text;

use super::sweep::{SweepPlan, axis_values, shown_metric};
use super::{DrawResult, SweepTable, axis_label, err, unit_of};

/// Viridis, by linear interpolation between nine of its colours; `f` in [0, 1].
fn viridis(f: f64) -> RGBColor {
    const V: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = f * (V.len() - 1) as f64;
    let i = (x.floor() as usize).min(V.len() - 2);
    let a = x - i as f64;
    let mix = |p: u8, q: u8| (p as f64 + a * (q as f64 - p as f64)).round() as u8;
    RGBColor(
        mix(V[i].0, V[i + 1].0),
        mix(V[i].1, V[i + 1].1),
        mix(V[i].2, V[i + 1].2),
    )
}

/// The grid's values and the metric's range, shared by every panel.
struct Grid<'a> {
    t: &'a SweepTable,
    plan: &'a SweepPlan,
    /// The y axis's key.
    yk: usize,
    /// The distinct values on each axis, sorted.
    xv: Vec<f64>,
    yv: Vec<f64>,
    /// Each row's metric as drawn.
    shown: Vec<f64>,
    /// The lowest and highest metric as drawn.
    lo: f64,
    hi: f64,
}

impl Grid<'_> {
    /// Where `v` lies in the metric's range (0.5 for a flat one).
    fn frac(&self, v: f64) -> f64 {
        if self.hi > self.lo {
            (v - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        }
    }

    /// Each series' metric (sum, count) over its runs in each cell, row by row of y, in one
    /// pass over the rows (each sum in the rows' order).
    fn cells(&self) -> Vec<Vec<(f64, usize)>> {
        let (xv, yv) = (&self.xv, &self.yv);
        let mut cells = vec![vec![(0.0, 0usize); xv.len() * yv.len()]; self.plan.series.len()];
        for ((r, m), &s) in self
            .t
            .rows
            .iter()
            .zip(&self.shown)
            .zip(&self.plan.series_of)
        {
            if !m.is_finite() {
                continue;
            }
            let (Ok(x), Ok(y)) = (
                r.values[self.plan.x].parse::<f64>(),
                r.values[self.yk].parse::<f64>(),
            ) else {
                continue;
            };
            let (Some(i), Some(j)) = (index_of(xv, x), index_of(yv, y)) else {
                continue;
            };
            cells[s][j * xv.len() + i].0 += m;
            cells[s][j * xv.len() + i].1 += 1;
        }
        cells
    }
}

/// The first place where `v == x` in `values` (sorted by `total_cmp`, equal values removed),
/// by binary search: a NaN matches nothing, 0 and −0 match each other.
fn index_of(values: &[f64], x: f64) -> Option<usize> {
    if x.is_nan() {
        return None;
    }
    // NaNs sort to the ends (by their sign); between them the values rise strictly.
    let start = values.partition_point(|v| v.is_nan() && v.is_sign_negative());
    let end = start + values[start..].partition_point(|v| !v.is_nan());
    let i = start + values[start..end].partition_point(|v| *v < x);
    (i < end && values[i] == x).then_some(i)
}

pub(super) fn draw_heat_maps<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    t: &SweepTable,
    plan: &SweepPlan,
    yk: usize,
) -> DrawResult {
    let (w, _) = root.dim_in_pixel();
    let (plots, bar) = root.split_horizontally(w.saturating_sub(170));
    let n = plan.series.len().max(1);
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let panels = plots.split_evenly((rows, cols));
    let shown = shown_metric(t, plan);
    let finite = || shown.iter().copied().filter(|v| v.is_finite());
    let (lo, hi) = (
        finite().fold(f64::INFINITY, f64::min),
        finite().fold(f64::NEG_INFINITY, f64::max),
    );
    let grid = Grid {
        t,
        plan,
        yk,
        xv: axis_values(t, plan.x),
        yv: axis_values(t, yk),
        shown,
        lo,
        hi,
    };
    for ((si, s), cells) in plan.series.iter().enumerate().zip(grid.cells()) {
        draw_panel(&panels[si], &grid, s, &cells)?;
    }
    draw_colour_bar(&bar, &grid)
}

/// The heat map of one series.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    g: &Grid<'_>,
    s: &(String, String),
    cells: &[(f64, usize)],
) -> DrawResult {
    let (xv, yv) = (&g.xv, &g.yv);
    let mut ch = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .caption(format!("{} / {}", s.0, s.1), ("sans-serif", 16))
        .build_cartesian_2d(
            // A segmented 0..n has n + 1 cells: one per value is 0..n − 1.
            (0..xv.len().saturating_sub(1)).into_segmented(),
            (0..yv.len().saturating_sub(1)).into_segmented(),
        )
        .map_err(err)?;
    let fmt = |vals: &[f64], i: &SegmentValue<usize>| match i {
        SegmentValue::CenterOf(i) => vals.get(*i).map_or(String::new(), |v| format!("{v}")),
        _ => String::new(),
    };
    ch.configure_mesh()
        .disable_mesh()
        .x_desc(axis_label(&g.t.keys[g.plan.x]))
        .y_desc(axis_label(&g.t.keys[g.yk]))
        .x_labels(xv.len())
        .y_labels(yv.len())
        .x_label_formatter(&|i| fmt(xv, i))
        .y_label_formatter(&|i| fmt(yv, i))
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(err)?;
    // The mean of the runs in each cell.
    ch.draw_series(
        (0..xv.len())
            .flat_map(|i| (0..yv.len()).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (sum, k) = cells[j * xv.len() + i];
                let c = if k == 0 {
                    RGBColor(230, 230, 230)
                } else {
                    viridis(g.frac(sum / k as f64))
                };
                Rectangle::new(
                    [
                        (SegmentValue::Exact(i), SegmentValue::Exact(j)),
                        (SegmentValue::Exact(i + 1), SegmentValue::Exact(j + 1)),
                    ],
                    c.filled(),
                )
            }),
    )
    .map_err(err)?;
    // The value in each cell, where they fit.
    if xv.len() * yv.len() > 144 {
        return Ok(());
    }
    for i in 0..xv.len() {
        for j in 0..yv.len() {
            let (sum, k) = cells[j * xv.len() + i];
            if k == 0 {
                continue;
            }
            let m = sum / k as f64;
            let text = if g.plan.log {
                format!("{:.1e}", 10f64.powf(m))
            } else {
                format!("{m:.2e}")
            };
            let ink = if g.frac(m) > 0.6 { BLACK } else { WHITE };
            ch.draw_series(std::iter::once(Text::new(
                text,
                (SegmentValue::CenterOf(i), SegmentValue::CenterOf(j)),
                ("sans-serif", 11)
                    .into_font()
                    .color(&ink)
                    .pos(text::Pos::new(text::HPos::Center, text::VPos::Center)),
            )))
            .map_err(err)?;
        }
    }
    Ok(())
}

/// Ticks of a log10 axis from `lo` to `hi` (in decades), at values a reader can read: every
/// integer exponent (`1e-3`), thinned to at most 6; where fewer than two fit, the 1-2-5 steps;
/// where fewer than two of those fit either, the ends, each the value to 2 digits. Each is
/// (its log10, its label).
pub(super) fn log_ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
    if !(lo.is_finite() && hi.is_finite()) || hi < lo {
        return Vec::new();
    }
    let decades: Vec<i32> = ((lo.ceil() as i32)..=(hi.floor() as i32)).collect();
    if decades.len() >= 2 {
        let every = decades.len().div_ceil(6);
        return decades
            .iter()
            .step_by(every)
            .map(|&e| (e as f64, format!("1e{e}")))
            .collect();
    }
    let steps: Vec<(f64, String)> = ((lo.floor() as i32)..=(hi.ceil() as i32))
        .flat_map(|e| [1.0, 2.0, 5.0].map(|d: f64| (e, d)))
        .map(|(e, d)| ((d.log10() + e as f64), format!("{d}e{e}")))
        .filter(|(v, _)| *v >= lo - 1e-12 && *v <= hi + 1e-12)
        .collect();
    if steps.len() >= 2 {
        return steps;
    }
    [lo, hi]
        .iter()
        .map(|&v| (v, format!("{:.1e}", 10f64.powf(v))))
        .collect()
}

/// The colour bar, with its ticks and the metric's name and unit.
fn draw_colour_bar<DB: DrawingBackend>(bar: &DrawingArea<DB, Shift>, g: &Grid<'_>) -> DrawResult {
    let plan = g.plan;
    let (lo, hi) = (g.lo, g.hi);
    let (_, bh) = bar.dim_in_pixel();
    let (top, bottom) = (60_i32, bh as i32 - 60);
    let steps = 100;
    for k in 0..steps {
        let y = bottom - (bottom - top) * (k + 1) / steps;
        let y2 = bottom - (bottom - top) * k / steps;
        bar.draw(&Rectangle::new(
            [(20, y), (45, y2)],
            viridis(k as f64 / (steps - 1) as f64).filled(),
        ))
        .map_err(err)?;
    }
    let font = ("sans-serif", 13).into_font();
    let ticks: Vec<(f64, String)> = if plan.log {
        log_ticks(lo, hi)
    } else {
        (0..=4)
            .map(|k| {
                let v = lo + k as f64 / 4.0 * (hi - lo);
                (v, format!("{v:.3e}"))
            })
            .collect()
    };
    for (v, text) in ticks {
        let f = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        let y = bottom - ((bottom - top) as f64 * f) as i32;
        bar.draw(&Text::new(text, (50, y - 6), font.clone()))
            .map_err(err)?;
    }
    bar.draw(&Text::new(
        plan.metric_name.clone(),
        (5, top - 40),
        ("sans-serif", 14).into_font(),
    ))
    .map_err(err)?;
    bar.draw(&Text::new(
        format!(
            "[{}]{}",
            unit_of(&plan.metric_name).split(' ').next().unwrap_or(""),
            if plan.log { " log" } else { "" }
        ),
        (5, top - 22),
        ("sans-serif", 13).into_font(),
    ))
    .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_is_found_where_the_search_of_the_axis_finds_it() {
        // An axis as `axis_values` makes it: sorted by total_cmp, equal values once; with the
        // NaNs of a text "NaN" or "-NaN" at its ends.
        let mut axis = vec![
            f64::NAN,
            -f64::NAN,
            -1.0,
            -0.0,
            0.0,
            0.25,
            1e300,
            f64::INFINITY,
        ];
        axis.sort_by(f64::total_cmp);
        axis.dedup();
        let probes = [
            -1.0,
            -0.0,
            0.0,
            0.25,
            0.5,
            1e300,
            f64::INFINITY,
            -f64::INFINITY,
            f64::NAN,
        ];
        for x in probes {
            let search = axis.iter().position(|v| *v == x);
            assert_eq!(index_of(&axis, x), search, "x = {x}");
        }
        assert_eq!(index_of(&[], 1.0), None);
    }

    #[test]
    fn log_ticks_are_whole_decades_or_1_2_5_steps() {
        let labels = |lo: f64, hi: f64| -> Vec<String> {
            log_ticks(lo, hi).into_iter().map(|(_, l)| l).collect()
        };
        assert_eq!(labels(-1.4, 2.6), ["1e-1", "1e0", "1e1", "1e2"]);
        assert_eq!(labels(-3.2, -2.1), ["1e-3", "2e-3", "5e-3"]);
        assert_eq!(labels(-12.0, 12.0).len(), 5);
        // Less than a factor 2: the ends, to 2 digits.
        assert_eq!(labels(0.1, 0.2), ["1.3e0", "1.6e0"]);
        for (v, l) in log_ticks(-3.2, -2.1) {
            let (d, e) = l.split_once('e').unwrap();
            let want = d.parse::<f64>().unwrap().log10() + e.parse::<f64>().unwrap();
            assert!((v - want).abs() < 1e-12);
        }
    }

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }
}
