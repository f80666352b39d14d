//! A heat map per (plant, controller) of a sweep over two keys on a grid: the metric's mean in
//! each cell, in viridis, with a colour bar.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor as text;

use super::sweep::{Series, SweepPlan, axis_values, never_settled, shown_metric};
use super::{DrawResult, SweepTable, axis_label, cut_to, err, fitting_size, text_width, wrap};
use ngpc_sim::numbers::{log_ticks, shortest_text, sig_text_fixed};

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
    /// The lowest and highest metric as drawn.
    lo: f64,
    hi: f64,
    /// The smallest positive metric: where a log scale draws the values ≤ 0.
    floor: f64,
}

/// One cell of a series: the metric's sum over its runs (the values as they are, not as
/// drawn), how many runs have one, and how many never settled.
#[derive(Clone, Copy, Debug, Default)]
struct Cell {
    sum: f64,
    n: usize,
    never: usize,
}

impl Cell {
    /// The mean of the cell's runs (`None`: none has a value).
    fn mean(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum / self.n as f64)
    }
}

impl Grid<'_> {
    /// Where the metric `v` (as it is) lies on the colour scale (0.5 for a flat one).
    fn frac(&self, v: f64) -> f64 {
        let v = if self.plan.log {
            v.max(self.floor).log10()
        } else {
            v
        };
        if self.hi > self.lo {
            (v - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        }
    }

    /// Whether `v` is off a log scale (≤ 0): drawn hatched, labelled with its value.
    fn off_scale(&self, v: f64) -> bool {
        self.plan.log && v <= 0.0
    }

    /// Each series' cells, row by row of y, in one pass over the rows (each sum in the rows'
    /// order).
    fn cells(&self) -> Vec<Vec<Cell>> {
        let (xv, yv) = (&self.xv, &self.yv);
        let mut cells = vec![vec![Cell::default(); xv.len() * yv.len()]; self.plan.series.len()];
        for (r, &s) in self.t.rows.iter().zip(&self.plan.series_of) {
            let m = r.metrics[self.plan.metric];
            let never = never_settled(self.plan, r);
            if !m.is_finite() && !never {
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
            let c = &mut cells[s][j * xv.len() + i];
            if never {
                c.never += 1;
            } else {
                c.sum += m;
                c.n += 1;
            }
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
    // The figure's title: the metric over both keys, and the scenario where the CSV says it.
    let title = match &t.about.scenario {
        Some(sc) => format!(
            "{} over {} and {} ({sc})",
            plan.metric_name, t.keys[plan.x], t.keys[yk]
        ),
        None => format!(
            "{} over {} and {}",
            plan.metric_name, t.keys[plan.x], t.keys[yk]
        ),
    };
    let size = fitting_size(root, &title, 20, 11, w.saturating_sub(20)).unwrap_or(11);
    let root = root
        .titled(
            &cut_to(root, &title, size, w.saturating_sub(20)),
            ("sans-serif", size),
        )
        .map_err(err)?;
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
        lo,
        hi,
        floor: t
            .rows
            .iter()
            .map(|r| r.metrics[plan.metric])
            .filter(|v| *v > 0.0)
            .fold(f64::INFINITY, f64::min),
    };
    let all = grid.cells();
    for ((si, s), cells) in plan.series.iter().enumerate().zip(&all) {
        draw_panel(&panels[si], &grid, s, cells)?;
    }
    let cells = || all.iter().flatten();
    let mut notes = Vec::new();
    if cells().any(|c| c.mean().is_some_and(|m| grid.off_scale(m))) {
        notes.push("hatched: ≤ 0, off the log scale (its value written)".to_owned());
    }
    if cells().any(|c| c.n == 0 && c.never > 0) {
        notes.push("never: no run in the cell settles".to_owned());
    }
    if cells().any(|c| c.n > 0 && c.never > 0) {
        notes.push("*: some runs never settle (the mean of the others)".to_owned());
    }
    draw_colour_bar(&bar, &grid, &notes)
}

/// A linear colour bar's ticks: round values (a step of 1, 2 or 5 times a power of ten, four
/// to ten of them) inside `[lo, hi]`, each labelled to the step's digits; one for a flat metric.
fn round_ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
    if !(hi > lo && lo.is_finite() && hi.is_finite()) {
        return vec![(lo, sig_text_fixed(lo, 3, false))];
    }
    let raw = (hi - lo) / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step + 0.0;
            let text = if (1e-3..1e6).contains(&step) {
                format!("{v:.decimals$}")
            } else {
                sig_text_fixed(v, 3, false)
            };
            (v, text)
        })
        .collect()
}

/// The font size of a heat map's tick labels, px, before they are shrunk to fit.
const TICK_SIZE: u32 = 12;
/// The smallest font size a label is shrunk to, px (below it, labels are thinned or left out).
const MIN_SIZE: u32 = 8;

/// The labels of an axis with `values` along `length` px: the font size at which the widest
/// fits its share (`room`: the px each label may take; `across`: the labels lie side by side
/// along the axis), and every how many-th value is labelled (1: all).
fn fit_axis<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    values: &[f64],
    length: u32,
    across: bool,
) -> (u32, usize) {
    let n = values.len().max(1);
    let widest = |size: u32| {
        values
            .iter()
            .map(|v| text_width(area, &shortest_text(*v), size))
            .max()
            .unwrap_or(0)
    };
    for size in (MIN_SIZE..=TICK_SIZE).rev() {
        let need = if across { widest(size) + 6 } else { size + 2 };
        if need as usize * n <= length as usize {
            return (size, 1);
        }
    }
    let need = if across {
        widest(MIN_SIZE) + 6
    } else {
        MIN_SIZE + 2
    } as usize;
    (MIN_SIZE, (need * n).div_ceil(length.max(1) as usize).max(1))
}

/// The heat map of one series: every label sized to stay inside the panel (the caption to its
/// width, the tick labels to their cells or thinned, the axis titles to their axis, the values
/// to their cells or left out); a cell off the log scale (≤ 0) hatched and labelled with its
/// value; a cell whose runs never settle labelled `never`.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    g: &Grid<'_>,
    s: &Series,
    cells: &[Cell],
) -> DrawResult {
    let (xv, yv) = (&g.xv, &g.yv);
    let (pw, _) = area.dim_in_pixel();
    let caption = format!("{} / {}", s.0, s.1);
    let cap_size = fitting_size(area, &caption, 16, 9, pw.saturating_sub(24)).unwrap_or(9);
    let caption = cut_to(area, &caption, cap_size, pw.saturating_sub(24));
    // The y labels' width sets their area (a quarter of the panel at most), the title beside.
    let y_room = pw / 4;
    let y_size = (MIN_SIZE..=TICK_SIZE)
        .rev()
        .find(|&sz| {
            yv.iter()
                .all(|v| text_width(area, &shortest_text(*v), sz) + 28 <= y_room)
        })
        .unwrap_or(MIN_SIZE);
    let y_label_w = yv
        .iter()
        .map(|v| text_width(area, &shortest_text(*v), y_size))
        .max()
        .unwrap_or(0)
        .min(y_room.saturating_sub(28));
    let mut ch = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(y_label_w + 30)
        .caption(caption, ("sans-serif", cap_size))
        .build_cartesian_2d(
            // A segmented 0..n has n + 1 cells: one per value is 0..n − 1.
            (0..xv.len().saturating_sub(1)).into_segmented(),
            (0..yv.len().saturating_sub(1)).into_segmented(),
        )
        .map_err(err)?;
    let (plot_w, plot_h) = ch.plotting_area().dim_in_pixel();
    let (x_size, x_every) = fit_axis(area, xv, plot_w, true);
    let (_, y_every) = fit_axis(area, yv, plot_h, false);
    // Every `every`-th value labelled; a y label cut to its area's width. Measured here: while
    // the mesh is drawn, the backend cannot measure text.
    let x_texts: Vec<String> = xv.iter().map(|v| shortest_text(*v)).collect();
    let y_texts: Vec<String> = yv
        .iter()
        .map(|v| cut_to(area, &shortest_text(*v), y_size, y_label_w))
        .collect();
    let label = |texts: &[String], every: usize, i: &SegmentValue<usize>| match i {
        SegmentValue::CenterOf(i) if i % every == 0 => texts.get(*i).cloned().unwrap_or_default(),
        _ => String::new(),
    };
    let x_fmt = |i: &SegmentValue<usize>| label(&x_texts, x_every, i);
    let y_fmt = |i: &SegmentValue<usize>| label(&y_texts, y_every, i);
    let (x_desc, y_desc) = (axis_label(&g.t.keys[g.plan.x]), axis_label(&g.t.keys[g.yk]));
    let x_desc_size = fitting_size(area, &x_desc, 12, MIN_SIZE, plot_w).unwrap_or(MIN_SIZE);
    let y_desc_size = fitting_size(area, &y_desc, 12, MIN_SIZE, plot_h).unwrap_or(MIN_SIZE);
    let desc_size = x_desc_size.min(y_desc_size);
    ch.configure_mesh()
        .disable_mesh()
        .x_desc(cut_to(area, &x_desc, desc_size, plot_w))
        .y_desc(cut_to(area, &y_desc, desc_size, plot_h))
        .axis_desc_style(("sans-serif", desc_size))
        .x_labels(xv.len())
        .y_labels(yv.len())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_label_style(("sans-serif", x_size))
        .y_label_style(("sans-serif", y_size))
        .draw()
        .map_err(err)?;
    fill_cells(area, &mut ch, g, cells)?;
    write_values(area, &mut ch, g, cells, (plot_w, plot_h))
}

/// A heat map's chart: a segment per value on each axis.
type HeatChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<
        plotters::coord::ranged1d::SegmentedCoord<plotters::coord::types::RangedCoordusize>,
        plotters::coord::ranged1d::SegmentedCoord<plotters::coord::types::RangedCoordusize>,
    >,
>;

/// Each cell filled with its mean's colour; off the log scale: pale and hatched; no run with a
/// value (or only runs that never settle): grey.
fn fill_cells<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ch: &mut HeatChart<'_, DB>,
    g: &Grid<'_>,
    cells: &[Cell],
) -> DrawResult {
    let (xv, yv) = (&g.xv, &g.yv);
    ch.draw_series(
        (0..xv.len())
            .flat_map(|i| (0..yv.len()).map(move |j| (i, j)))
            .map(|(i, j)| {
                let c = match cells[j * xv.len() + i].mean() {
                    Some(m) if !g.off_scale(m) => viridis(g.frac(m)),
                    Some(_) => OFF_SCALE,
                    None => RGBColor(230, 230, 230),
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
    let corner = |i: usize, j: usize| {
        let (x, y) = ch.backend_coord(&(SegmentValue::Exact(i), SegmentValue::Exact(j)));
        let (bx, by) = area.get_base_pixel();
        (x - bx, y - by)
    };
    for i in 0..xv.len() {
        for j in 0..yv.len() {
            if cells[j * xv.len() + i]
                .mean()
                .is_some_and(|m| g.off_scale(m))
            {
                hatch(area, corner(i, j + 1), corner(i + 1, j))?;
            }
        }
    }
    Ok(())
}

/// The value in each cell (`0` for a zero, `never` where no run settles, a `*` where some do
/// not), all at one size at which every one fits its cell, or none.
fn write_values<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ch: &mut HeatChart<'_, DB>,
    g: &Grid<'_>,
    cells: &[Cell],
    (plot_w, plot_h): (u32, u32),
) -> DrawResult {
    let (xv, yv) = (&g.xv, &g.yv);
    let cell_w = plot_w / xv.len().max(1) as u32;
    let cell_h = plot_h / yv.len().max(1) as u32;
    // A cell's value: to 2 significant digits on a log scale, 3 on a linear one; in one form
    // for the whole map (the exponent form where any cell needs it, or on a log scale), so
    // that neighbouring cells read alike (never `3.52e-3` beside `0.0105`).
    let log = g.plan.log;
    let exponent = log
        || cells
            .iter()
            .filter_map(|c| c.mean())
            .any(|m| m != 0.0 && !(1e-2..1e4).contains(&m.abs()));
    let cell_text = |m: f64| sig_text_fixed(m, if log { 2 } else { 3 }, exponent);
    let texts: Vec<(usize, usize, String, RGBColor)> = (0..xv.len())
        .flat_map(|i| (0..yv.len()).map(move |j| (i, j)))
        .filter_map(|(i, j)| {
            let c = cells[j * xv.len() + i];
            let (text, ink) = match c.mean() {
                None if c.never > 0 => ("never".to_owned(), BLACK),
                None => return None,
                Some(m) if g.off_scale(m) => (cell_text(m), BLACK),
                Some(m) => (cell_text(m), if g.frac(m) > 0.6 { BLACK } else { WHITE }),
            };
            let text = if c.never > 0 && c.n > 0 {
                format!("{text}*")
            } else {
                text
            };
            Some((i, j, text, ink))
        })
        .collect();
    let size = (MIN_SIZE..=11).rev().find(|&sz| {
        sz + 2 <= cell_h
            && texts
                .iter()
                .all(|(_, _, t, _)| text_width(area, t, sz) + 4 <= cell_w)
    });
    let Some(size) = size else {
        return Ok(());
    };
    for (i, j, text, ink) in texts {
        ch.draw_series(std::iter::once(Text::new(
            text,
            (SegmentValue::CenterOf(i), SegmentValue::CenterOf(j)),
            ("sans-serif", size)
                .into_font()
                .color(&ink)
                .pos(text::Pos::new(text::HPos::Center, text::VPos::Center)),
        )))
        .map_err(err)?;
    }
    Ok(())
}

/// The fill of a cell off the log scale (its mean ≤ 0), under the hatch.
const OFF_SCALE: RGBColor = RGBColor(245, 245, 245);
/// The hatch of a cell off the log scale.
pub const HATCH: RGBColor = RGBColor(150, 150, 150);

/// Diagonal lines 7 px apart across the box from `(x0, y0)` (top left) to `(x1, y1)`, in
/// `area`'s pixels.
fn hatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x0, y0): (i32, i32),
    (x1, y1): (i32, i32),
) -> DrawResult {
    let (w, h) = (x1 - x0, y1 - y0);
    // The line through (x0 + c, y1) rising to the right, clipped to the box.
    for c in (-h..w).step_by(7) {
        let (s0, s1) = ((-c).max(0), h.min(w - c));
        if s1 <= s0 {
            continue;
        }
        area.draw(&PathElement::new(
            vec![(x0 + c + s0, y1 - s0), (x0 + c + s1, y1 - s1)],
            HATCH.stroke_width(1),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The colour bar, with its ticks, the metric's name and unit (shrunk to the bar's column),
/// and the notes on the cells that are not on it.
fn draw_colour_bar<DB: DrawingBackend>(
    bar: &DrawingArea<DB, Shift>,
    g: &Grid<'_>,
    notes: &[String],
) -> DrawResult {
    let plan = g.plan;
    let (lo, hi) = (g.lo, g.hi);
    let (bw, bh) = bar.dim_in_pixel();
    let room = bw.saturating_sub(10);
    let note_lines: Vec<String> = notes.iter().flat_map(|n| wrap(bar, n, 11, room)).collect();
    let (top, bottom) = (60_i32, bh as i32 - 40 - 14 * note_lines.len() as i32);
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
        round_ticks(lo, hi)
    };
    for (v, text) in ticks {
        let f = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        let y = bottom - ((bottom - top) as f64 * f) as i32;
        bar.draw(&Text::new(text, (50, y - 6), font.clone()))
            .map_err(err)?;
    }
    let name = &plan.metric_name;
    let size = fitting_size(bar, name, 14, MIN_SIZE, room).unwrap_or(MIN_SIZE);
    bar.draw(&Text::new(
        cut_to(bar, name, size, room),
        (5, top - 40),
        ("sans-serif", size).into_font(),
    ))
    .map_err(err)?;
    let unit = match (g.t.about.unit(name).as_str(), plan.log) {
        ("", false) => String::new(),
        ("", true) => "log scale".into(),
        (u, false) => format!("[{u}]"),
        (u, true) => format!("[{u}], log scale"),
    };
    let size = fitting_size(bar, &unit, 13, MIN_SIZE, room).unwrap_or(MIN_SIZE);
    bar.draw(&Text::new(
        cut_to(bar, &unit, size, room),
        (5, top - 22),
        ("sans-serif", size).into_font(),
    ))
    .map_err(err)?;
    for (k, line) in note_lines.into_iter().enumerate() {
        bar.draw(&Text::new(
            line,
            (5, bottom + 22 + 14 * k as i32),
            ("sans-serif", 11).into_font(),
        ))
        .map_err(err)?;
    }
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
    fn a_linear_colour_bar_reads_round_values() {
        let texts =
            |lo, hi| -> Vec<String> { round_ticks(lo, hi).into_iter().map(|(_, t)| t).collect() };
        // The bar: 4.54 to 8.87 reads 5, 6, 7, 8 (not 4.54, 5.62, 6.71, …).
        assert_eq!(texts(4.54, 8.87), ["5", "6", "7", "8"]);
        assert_eq!(texts(0.0, 1.0), ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!(texts(-0.013, 0.021), ["-0.01", "0.00", "0.01", "0.02"]);
        assert_eq!(texts(3.0, 3.0).len(), 1);
        for (v, _) in round_ticks(4.54, 8.87) {
            assert!((4.54..=8.87).contains(&v));
        }
    }

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }
}
