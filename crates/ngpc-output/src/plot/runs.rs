//! The run figure (the paper's Figures 5/6): the output with its reference, the disturbance
//! estimate against the true lumped disturbance, the applied effort: one colour per controller,
//! the plant by the line's style (engine solid, model dashed).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    Chart, DrawResult, Entry, LEGEND_W, OffScale, REFERENCE, REFERENCE_WIDTH, Stroke, colour,
    cut_to, draw_legend, draw_line, envelope, err, first_appearance, fitting_size, range_of,
    tick_label, titled_figure, within,
};
use crate::style::DISTURBANCE_RANGE_FROM;
use ngpc_sim::numbers::sig_text;
use ngpc_sim::signals::{RowSink, Signal, Trace};

/// The curves of one run that a figure draws.
#[derive(Clone, Debug, Default)]
pub struct Curves {
    /// `engine` or `model`.
    pub plant: String,
    /// The controller's label.
    pub label: String,
    /// Time of each point, s.
    pub t: Vec<f64>,
    /// The output y.
    pub y: Vec<f64>,
    /// The reference y_d.
    pub r: Vec<f64>,
    /// b̂, N (controllers with an estimate only).
    pub estimate: Option<Vec<f64>>,
    /// The true lumped disturbance b, N.
    pub truth: Vec<f64>,
    /// The applied effort u.
    pub u: Vec<f64>,
    /// Which of the overlaid run CSVs it came from (0 for a figure of one job): each source's
    /// reference is drawn.
    pub source: usize,
}

/// A run figure: its title, names, units and runs.
#[derive(Clone, Debug, Default)]
pub struct RunFigure {
    /// Drawn above the plots.
    pub title: String,
    /// The output's name on its axis: `y` for a family, a formula model's first state's name.
    pub y_name: String,
    /// The output's unit (m, or m/s for a velocity output; a formula model's, empty if none).
    pub y_unit: String,
    /// The disturbance's unit (N; a formula model's d, empty if not known).
    pub b_unit: String,
    /// The effort's unit.
    pub u_unit: String,
    /// The runs, in legend order.
    pub runs: Vec<Curves>,
}

/// Collects a run's curves while it runs (a [`RowSink`]).
#[derive(Default)]
pub struct CurveSink {
    /// What it has gathered.
    pub curves: Curves,
}

impl CurveSink {
    /// For the run of `label` on `plant`.
    pub fn new(plant: &str, label: &str) -> Self {
        Self {
            curves: Curves {
                plant: plant.to_owned(),
                label: label.to_owned(),
                ..Default::default()
            },
        }
    }
}

impl RowSink for CurveSink {
    fn batch_rows(&self) -> usize {
        crate::BATCH_ROWS
    }
    fn rows(&mut self, trace: &Trace, range: std::ops::Range<usize>) {
        let c = &mut self.curves;
        let col = |s| &trace.col(s)[range.clone()];
        c.t.extend_from_slice(col(Signal::Time));
        c.r.extend_from_slice(col(Signal::Reference));
        c.y.extend(
            col(Signal::Reference)
                .iter()
                .zip(col(Signal::Error))
                .map(|(r, e)| r - e),
        );
        if trace.has(Signal::DisturbanceEstimate) {
            c.estimate
                .get_or_insert_with(Vec::new)
                .extend_from_slice(col(Signal::DisturbanceEstimate));
        }
        c.truth
            .extend_from_slice(col(Signal::TrueLumpedDisturbance));
        c.u.extend_from_slice(col(Signal::UApplied));
    }
}

/// An axis's label: `name [unit]`, or `name` without a unit.
fn axis(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        name.to_owned()
    } else {
        format!("{name} [{unit}]")
    }
}

/// The effort's axis label: `u [V]` where the model gives u a unit; a family's u (and a formula
/// model's without `units.u`) is a command without one.
fn effort_axis(unit: &str) -> String {
    match unit {
        "" | "u" => "u (actuator command, no unit)".into(),
        u => axis("u", u),
    }
}

/// One of a run figure's plots against time: its caption (shrunk to the panel's width), the y
/// axis's label, the time axis's label on the `last` one only; ticks labelled by
/// [`tick_label`].
pub(super) fn time_panel<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    last: bool,
    t: (f64, f64),
    y: (f64, f64),
) -> Result<Chart<'a, DB>, String> {
    let (w, _) = area.dim_in_pixel();
    let size = fitting_size(area, caption, 17, 11, w.saturating_sub(20)).unwrap_or(11);
    let mut ch = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(if last { 40 } else { 30 })
        .y_label_area_size(80)
        .caption(
            cut_to(area, caption, size, w.saturating_sub(20)),
            ("sans-serif", size),
        )
        .build_cartesian_2d(t.0..t.1, y.0..y.1)
        .map_err(err)?;
    let (t_span, y_span) = (t.1 - t.0, y.1 - y.0);
    let (x_fmt, y_fmt) = (
        |v: &f64| tick_label(*v, t_span),
        |v: &f64| tick_label(*v, y_span),
    );
    let mut mesh = ch.configure_mesh();
    mesh.y_desc(y_desc)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235));
    if last {
        mesh.x_desc("time [s]");
    }
    mesh.draw().map_err(err)?;
    Ok(ch)
}

/// What the three plots share: the time axis and each run's colour (its controller's).
struct Axes {
    t: (f64, f64),
    /// Each run's colour index: its controller's place among the figure's controllers.
    colour: Vec<usize>,
}

impl Axes {
    fn colour(&self, run: usize) -> RGBColor {
        colour(self.colour[run])
    }
}

/// The line width of every run's curve, px.
const WIDTH: u32 = 2;

/// The controllers of `fig` in first-appearance order, and each run's index among them.
fn controllers(fig: &RunFigure) -> (Vec<&str>, Vec<usize>) {
    first_appearance(fig.runs.iter().map(|c| c.label.as_str()))
}

/// The runs in drawing order: the engine's first, so the model's dashes lie on them and the
/// engine shows through the gaps where the two agree.
fn drawing_order(fig: &RunFigure) -> Vec<usize> {
    let mut order: Vec<usize> = (0..fig.runs.len()).collect();
    order.sort_by_key(|&i| Stroke::of_plant(&fig.runs[i].plant) == Stroke::Dashed);
    order
}

pub(super) fn draw_runs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &RunFigure,
) -> DrawResult {
    let (w, _) = root.dim_in_pixel();
    let root = titled_figure(root, &fig.title)?;
    let (plots, legend) = root.split_horizontally(w.saturating_sub(LEGEND_W));
    let panels = plots.split_evenly((3, 1));
    let last = |c: &Curves| {
        // The run's end: its last tick plus one period (so the duration's tick shows).
        let n = c.t.len();
        let dt = if n >= 2 { c.t[n - 1] - c.t[n - 2] } else { 0.0 };
        c.t.last().map(|t| t + dt.max(0.0))
    };
    let t_end = fig.runs.iter().filter_map(last).fold(0.0_f64, f64::max);
    let (names, of) = controllers(fig);
    let axes = Axes {
        t: (
            fig.runs
                .iter()
                .filter_map(|c| c.t.first().copied())
                .fold(f64::INFINITY, f64::min)
                .min(t_end),
            t_end.max(1e-9),
        ),
        colour: of,
    };
    draw_output(&panels[0], fig, &axes)?;
    draw_disturbance(&panels[1], fig, &axes)?;
    draw_effort(&panels[2], fig, &axes)?;

    // The legend: its own column, off the data; a colour per controller, a style per plant.
    let mut entries: Vec<Entry> = names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.to_string(), colour(i), WIDTH + 1, Stroke::Solid))
        .collect();
    let plants = super::plants_of(fig.runs.iter().map(|c| c.plant.as_str()));
    entries.extend(super::style_keys(&plants, WIDTH));
    entries.push(super::reference_entry());
    // Only the truths drawn: a plant's where one of its runs has a finite true b.
    let truth_of = |plant: &str| {
        fig.runs
            .iter()
            .any(|c| c.plant == plant && c.truth.iter().any(|b| b.is_finite()))
    };
    let mut said = Vec::new();
    if truth_of("engine") {
        entries.push(("true b, engine".into(), BLACK, 1, Stroke::Band));
        said.push("a pale band (engine)");
    }
    if truth_of("model") {
        entries.push(("true b, model".into(), BLACK, 1, Stroke::Dotted));
        said.push("dots (model)");
    }
    let note = if said.is_empty() {
        "b_est: the run's own line".to_owned()
    } else {
        format!("b_est: the run's own line; true b: {}", said.join(", "))
    };
    draw_legend(&legend, "controller", &entries, &[note])
}

/// (a) The output and the reference.
fn draw_output<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &RunFigure,
    axes: &Axes,
) -> DrawResult {
    let y = range_of(fig.runs.iter().flat_map(|c| c.y.iter().chain(&c.r)));
    let mut ch = time_panel(
        area,
        &format!("output {} and reference y_d", fig.y_name),
        &axis(&fig.y_name, &fig.y_unit),
        false,
        axes.t,
        y,
    )?;
    for i in drawing_order(fig) {
        let c = &fig.runs[i];
        draw_line(
            &mut ch,
            envelope(&c.t, &c.y),
            axes.colour(i),
            WIDTH,
            Stroke::of_plant(&c.plant),
        )?;
    }
    // The reference last, on top: each source's (its first run's).
    for (k, reference) in fig.runs.iter().enumerate() {
        if fig.runs[..k].iter().any(|c| c.source == reference.source) {
            continue;
        }
        draw_line(
            &mut ch,
            envelope(&reference.t, &reference.r),
            REFERENCE,
            REFERENCE_WIDTH,
            Stroke::Dashed,
        )?;
    }
    Ok(())
}

/// (b) The disturbance: b̂ in each run's line, the true b as a band (engine) or dots (model),
/// the range set by the steady state.
fn draw_disturbance<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &RunFigure,
    axes: &Axes,
) -> DrawResult {
    let t_range = axes.t;
    let t_skip = t_range.0 + DISTURBANCE_RANGE_FROM * (t_range.1 - t_range.0);
    let late = |c: &Curves| -> Vec<f64> {
        let mut v: Vec<f64> =
            c.t.iter()
                .zip(&c.truth)
                .filter(|(t, _)| **t >= t_skip)
                .map(|(_, b)| *b)
                .collect();
        if let Some(e) = &c.estimate {
            v.extend(
                c.t.iter()
                    .zip(e)
                    .filter(|(t, _)| **t >= t_skip)
                    .map(|(_, b)| *b),
            );
        }
        v
    };
    let late_all: Vec<f64> = fig.runs.iter().flat_map(late).collect();
    let (b0, b1) = range_of(late_all.iter());
    let mut ch = time_panel(
        area,
        &format!(
            "disturbance: estimate b_est, true lumped b; range from t ≥ {} s",
            tick_label(t_skip, t_range.1 - t_range.0)
        ),
        &axis("b", &fig.b_unit),
        false,
        t_range,
        (b0, b1),
    )?;
    // What leaves the range is cut there and marked at the edge with its furthest value.
    let mut marks: Vec<(OffScale, RGBColor)> = Vec::new();
    let mut draw = |ch: &mut Chart<'_, DB>, pts: Vec<(f64, f64)>, colour: RGBColor, stroke| {
        let (inside, off) = within(&pts, b0, b1);
        for part in inside {
            draw_line(ch, part, colour, WIDTH, stroke)?;
        }
        marks.extend(off.into_iter().map(|o| (o, colour)));
        Ok::<(), String>(())
    };
    // The truths first (the engine's bands under the model's dots), the estimates on them.
    let order = drawing_order(fig);
    for &i in &order {
        let c = &fig.runs[i];
        let stroke = match Stroke::of_plant(&c.plant) {
            Stroke::Solid => Stroke::Band,
            _ => Stroke::Dotted,
        };
        draw(&mut ch, envelope(&c.t, &c.truth), axes.colour(i), stroke)?;
    }
    for &i in &order {
        let c = &fig.runs[i];
        if let Some(e) = &c.estimate {
            draw(
                &mut ch,
                envelope(&c.t, e),
                axes.colour(i),
                Stroke::of_plant(&c.plant),
            )?;
        }
    }
    draw_off_scale(&mut ch, &marks, (b0, b1), t_range)
}

/// The share of a panel's time range an off-scale label takes (about 110 px of 800).
const OFF_SCALE_LABEL_SHARE: f64 = 0.15;

/// The share of a panel's value range between two stacked off-scale labels (a line of text).
const OFF_SCALE_ROW_SHARE: f64 = 0.09;

/// Each stretch off the range marked where it leaves: an arrow at the edge it crossed and its
/// furthest value ("▼ -0.29 off scale"); marks of one colour closer than 8 % of the time range
/// are one (the furthest value of them).
fn draw_off_scale<DB: DrawingBackend>(
    ch: &mut Chart<'_, DB>,
    marks: &[(OffScale, RGBColor)],
    (b0, b1): (f64, f64),
    (t0, t1): (f64, f64),
) -> DrawResult {
    let mut kept: Vec<(OffScale, RGBColor)> = Vec::new();
    for &(m, c) in marks {
        match kept
            .iter_mut()
            .find(|(k, kc)| *kc == c && k.above == m.above && (k.t - m.t).abs() < 0.08 * (t1 - t0))
        {
            Some((k, _)) => {
                if (m.above && m.extreme > k.extreme) || (!m.above && m.extreme < k.extreme) {
                    k.extreme = m.extreme;
                }
            }
            None => kept.push((m, c)),
        }
    }
    let span = b1 - b0;
    // Marks on one edge nearer in time than a label's width are stacked a line apart, inwards,
    // so that two runs' marks never print over each other.
    let mut placed: Vec<(bool, f64, usize)> = Vec::new();
    for (m, c) in kept {
        let row = (0..)
            .find(|r| {
                !placed.iter().any(|&(above, t, pr)| {
                    above == m.above
                        && pr == *r
                        && (t - m.t).abs() < OFF_SCALE_LABEL_SHARE * (t1 - t0)
                })
            })
            .unwrap_or(0);
        placed.push((m.above, m.t, row));
        let step = OFF_SCALE_ROW_SHARE * span * row as f64;
        let (arrow, y) = if m.above {
            ("▲", b1 - 0.02 * span - step)
        } else {
            ("▼", b0 + 0.1 * span + step)
        };
        let label = format!("{arrow} {} off scale", sig_text(m.extreme, 3));
        ch.draw_series(std::iter::once(Text::new(
            label,
            (m.t, y),
            ("sans-serif", 12).into_font().color(&c),
        )))
        .map_err(err)?;
    }
    Ok(())
}

/// (c) The applied effort.
fn draw_effort<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &RunFigure,
    axes: &Axes,
) -> DrawResult {
    let u = range_of(fig.runs.iter().flat_map(|c| c.u.iter()));
    let mut ch = time_panel(
        area,
        "control effort u (applied)",
        &effort_axis(&fig.u_unit),
        true,
        axes.t,
        u,
    )?;
    for i in drawing_order(fig) {
        let c = &fig.runs[i];
        draw_line(
            &mut ch,
            envelope(&c.t, &c.u),
            axes.colour(i),
            WIDTH,
            Stroke::of_plant(&c.plant),
        )?;
    }
    Ok(())
}

/// Several run CSVs' figures as one: each run labelled by its source (the scenario's name, or
/// the file's where two sources share it) and its controller, a colour per such label, each
/// source's reference drawn. Refused (naming both files) when their units differ: one axis
/// cannot carry two units.
pub fn overlay(figs: Vec<(String, RunFigure)>) -> Result<RunFigure, String> {
    let names: Vec<String> = figs
        .iter()
        .map(|(file, f)| {
            let shared = figs.iter().filter(|(_, g)| g.title == f.title).count() > 1;
            if shared || f.title.is_empty() {
                file.clone()
            } else {
                f.title.clone()
            }
        })
        .collect();
    let title = names.join(" vs ");
    overlay_named(figs, &names, title)
}

/// Run figures as one, each run labelled `NAME: controller` by its figure's name in `names`
/// (a sweep variant's swept values), under `title`. Refused (naming both files) when their
/// units differ.
pub fn overlay_named(
    figs: Vec<(String, RunFigure)>,
    names: &[String],
    title: String,
) -> Result<RunFigure, String> {
    let Some((first_file, first)) = figs.first() else {
        return Err("no run CSV to overlay".into());
    };
    for (file, f) in &figs[1..] {
        for (what, a, b) in [
            ("the output", &first.y_unit, &f.y_unit),
            ("the disturbance", &first.b_unit, &f.b_unit),
            ("the effort", &first.u_unit, &f.u_unit),
        ] {
            if a != b || (what == "the output" && first.y_name != f.y_name) {
                return Err(format!(
                    "{file}: {what} is `{} [{b}]` where {first_file} has `{} [{a}]`: runs on one \
                     axis must share its quantity and unit",
                    if what == "the output" {
                        &f.y_name
                    } else {
                        what
                    },
                    if what == "the output" {
                        &first.y_name
                    } else {
                        what
                    },
                ));
            }
        }
    }
    let mut out = RunFigure {
        title,
        y_name: first.y_name.clone(),
        y_unit: first.y_unit.clone(),
        b_unit: first.b_unit.clone(),
        u_unit: first.u_unit.clone(),
        runs: Vec::new(),
    };
    for (k, ((_, f), name)) in figs.into_iter().zip(names).enumerate() {
        for mut c in f.runs {
            c.label = format!("{name}: {}", c.label);
            c.source = k;
            out.runs.push(c);
        }
    }
    Ok(out)
}
