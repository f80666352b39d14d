//! The run figure (the paper's Figures 5/6): the output with its reference, the disturbance
//! estimate against the true lumped disturbance, the applied effort, one colour per run.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::{DrawResult, LEGEND_W, colour, draw_legend, envelope, err, range_of};
use crate::output::style::DISTURBANCE_RANGE_FROM;
use crate::sim::signals::{RowSink, Signal, Trace};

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
        crate::output::BATCH_ROWS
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

/// One of a run figure's plots against time: its caption, the y axis's label, the time axis's
/// label on the `last` one only.
fn time_panel<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    last: bool,
    t: (f64, f64),
    y: (f64, f64),
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, String> {
    let mut ch = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(if last { 40 } else { 30 })
        .y_label_area_size(80)
        .caption(caption, ("sans-serif", 17))
        .build_cartesian_2d(t.0..t.1, y.0..y.1)
        .map_err(err)?;
    let mut mesh = ch.configure_mesh();
    mesh.y_desc(y_desc)
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235));
    if last {
        mesh.x_desc("time [s]");
    }
    mesh.draw().map_err(err)?;
    Ok(ch)
}

/// What the three plots share: the time axis and how each run is drawn.
struct Axes {
    t: (f64, f64),
}

/// The model plant's curves narrower than the engine's: where the two agree, both show.
fn width(c: &Curves) -> u32 {
    if c.plant == "model" { 1 } else { 3 }
}

pub(super) fn draw_runs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &RunFigure,
) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = root.dim_in_pixel();
    let root = root.titled(&fig.title, ("sans-serif", 24)).map_err(err)?;
    let (plots, legend) = root.split_horizontally(w.saturating_sub(LEGEND_W));
    let panels = plots.split_evenly((3, 1));
    let t_end = fig
        .runs
        .iter()
        .filter_map(|c| c.t.last().copied())
        .fold(0.0_f64, f64::max);
    let axes = Axes {
        t: (
            fig.runs
                .iter()
                .filter_map(|c| c.t.first().copied())
                .fold(f64::INFINITY, f64::min)
                .min(t_end),
            t_end.max(1e-9),
        ),
    };
    draw_output(&panels[0], fig, &axes)?;
    draw_disturbance(&panels[1], fig, &axes)?;
    draw_effort(&panels[2], fig, &axes)?;

    // The legend: its own column, off the data.
    let mut entries: Vec<(String, ShapeStyle, bool)> = fig
        .runs
        .iter()
        .enumerate()
        .map(|(i, c)| {
            (
                format!("{} / {}", c.plant, c.label),
                colour(i).stroke_width(width(c) + 1),
                false,
            )
        })
        .collect();
    entries.push(("reference y_d".into(), BLACK.stroke_width(1), true));
    draw_legend(
        &legend,
        "runs",
        &entries,
        &[
            "b_est solid, true b dashed",
            "model plant: the narrower line",
        ],
    )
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
    let reference = &fig.runs[0];
    ch.draw_series(DashedLineSeries::new(
        envelope(&reference.t, &reference.r),
        6,
        4,
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    for (i, c) in fig.runs.iter().enumerate() {
        ch.draw_series(LineSeries::new(
            envelope(&c.t, &c.y),
            colour(i).stroke_width(width(c)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// (b) The disturbance: b̂ solid, the true b dashed, the range set by the steady state.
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
            "disturbance: estimate b_est (solid), true lumped b (dashed); range from t ≥ {t_skip:.3} s"
        ),
        &axis("b", &fig.b_unit),
        false,
        t_range,
        (b0, b1),
    )?;
    let clip = |pts: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        pts.into_iter().map(|(t, b)| (t, b.clamp(b0, b1))).collect()
    };
    for (i, c) in fig.runs.iter().enumerate() {
        ch.draw_series(DashedLineSeries::new(
            clip(envelope(&c.t, &c.truth)),
            5,
            4,
            colour(i).mix(0.8).stroke_width(1),
        ))
        .map_err(err)?;
        if let Some(e) = &c.estimate {
            ch.draw_series(LineSeries::new(
                clip(envelope(&c.t, e)),
                colour(i).stroke_width(width(c)),
            ))
            .map_err(err)?;
        }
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
        &axis("u", &fig.u_unit),
        true,
        axes.t,
        u,
    )?;
    for (i, c) in fig.runs.iter().enumerate() {
        ch.draw_series(LineSeries::new(
            envelope(&c.t, &c.u),
            colour(i).stroke_width(width(c)),
        ))
        .map_err(err)?;
    }
    Ok(())
}
