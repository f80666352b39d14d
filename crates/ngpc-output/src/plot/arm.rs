//! The arm figure: one row per joint — its position with the reference, its disturbance
//! estimate against the true lumped disturbance, its applied effort — one colour per
//! controller, the plant by the line's style (engine solid, model dashed), the legend in its
//! own column.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::runs::time_panel;
use super::{
    DrawResult, Entry, LEGEND_W, REFERENCE, REFERENCE_WIDTH, Stroke, colour, draw_legend,
    draw_line, envelope, first_appearance, range_of, titled_figure,
};

/// One run's curves, per joint.
#[derive(Clone, Debug, Default)]
pub struct ArmCurves {
    /// `engine` or `model`.
    pub plant: String,
    /// The controller's label.
    pub label: String,
    /// Time of each point, s.
    pub t: Vec<f64>,
    /// Per joint: q, y_d, d̂ (empty without an estimate), true d, τ applied.
    pub joints: Vec<[Vec<f64>; 5]>,
}

/// An arm figure.
#[derive(Clone, Debug, Default)]
pub struct ArmFigure {
    /// Drawn above the rows.
    pub title: String,
    /// Per joint: its name, its position unit, its effort unit.
    pub joints: Vec<(String, String, String)>,
    /// The runs, in legend order.
    pub runs: Vec<ArmCurves>,
}

/// The height of one joint's row, px.
pub const ROW_H: u32 = 250;

/// The figure's size for `joints` rows.
pub fn arm_size(joints: usize) -> (u32, u32) {
    (1500, 60 + ROW_H * joints.max(1) as u32)
}

fn controllers(fig: &ArmFigure) -> (Vec<&str>, Vec<usize>) {
    first_appearance(fig.runs.iter().map(|c| c.label.as_str()))
}

pub(super) fn draw_arm<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &ArmFigure,
) -> DrawResult {
    let (w, _) = root.dim_in_pixel();
    let root = titled_figure(root, &fig.title)?;
    let (plots, legend) = root.split_horizontally(w.saturating_sub(LEGEND_W));
    let rows = plots.split_evenly((fig.joints.len().max(1), 3));
    let t0 = fig
        .runs
        .iter()
        .filter_map(|c| c.t.first().copied())
        .fold(f64::INFINITY, f64::min);
    let t1 = fig
        .runs
        .iter()
        .filter_map(|c| c.t.last().copied())
        .fold(0.0_f64, f64::max);
    let t = (t0.min(t1), t1.max(t0 + 1e-9));
    let (names, of) = controllers(fig);
    // The engine's runs first, so the model's dashes lie on them.
    let mut order: Vec<usize> = (0..fig.runs.len()).collect();
    order.sort_by_key(|&i| Stroke::of_plant(&fig.runs[i].plant) == Stroke::Dashed);
    let last_row = fig.joints.len().saturating_sub(1);
    for j in 0..fig.joints.len() {
        let cells = [&rows[3 * j], &rows[3 * j + 1], &rows[3 * j + 2]];
        draw_row(
            cells,
            fig,
            j,
            &Row {
                t,
                of: &of,
                order: &order,
                last: j == last_row,
            },
        )?;
    }
    let mut entries: Vec<Entry> = names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.to_string(), colour(i), 3, Stroke::Solid))
        .collect();
    let plants = super::plants_of(fig.runs.iter().map(|c| c.plant.as_str()));
    entries.extend(super::style_keys(&plants, 2));
    entries.push(super::reference_entry());
    for p in &plants {
        let s = if *p == "engine" {
            Stroke::Band
        } else {
            Stroke::Dotted
        };
        entries.push((format!("true d, {p}"), BLACK, 1, s));
    }
    draw_legend(
        &legend,
        "controller",
        &entries,
        &["d^: the run's own line".into()],
    )
}

/// What every joint's row shares: the time axis, each run's colour, the drawing order, and
/// whether it is the last row (which labels the time axis).
struct Row<'a> {
    t: (f64, f64),
    of: &'a [usize],
    order: &'a [usize],
    last: bool,
}

/// Joint `j`'s row: its position with the reference, its disturbance, its effort.
fn draw_row<DB: DrawingBackend>(
    cells: [&DrawingArea<DB, Shift>; 3],
    fig: &ArmFigure,
    j: usize,
    row: &Row<'_>,
) -> DrawResult {
    let (name, pos, effort) = &fig.joints[j];
    // Position and reference.
    let y = range_of(
        fig.runs
            .iter()
            .flat_map(|c| c.joints[j][0].iter().chain(&c.joints[j][1])),
    );
    let mut ch = time_panel(
        cells[0],
        &format!("{name}: q and reference y_d"),
        &format!("q [{pos}]"),
        row.last,
        row.t,
        y,
    )?;
    for &i in row.order {
        let c = &fig.runs[i];
        draw_line(
            &mut ch,
            envelope(&c.t, &c.joints[j][0]),
            colour(row.of[i]),
            2,
            Stroke::of_plant(&c.plant),
        )?;
    }
    let r = &fig.runs[0];
    // The reference on top, dashed, in a colour no controller has.
    draw_line(
        &mut ch,
        envelope(&r.t, &r.joints[j][1]),
        REFERENCE,
        REFERENCE_WIDTH,
        Stroke::Dashed,
    )?;
    // Disturbance: estimates in each run's line, truths as bands (engine) or dots (model).
    let d = range_of(
        fig.runs
            .iter()
            .flat_map(|c| c.joints[j][2].iter().chain(&c.joints[j][3])),
    );
    let mut ch = time_panel(
        cells[1],
        &format!("{name}: d^ and true d"),
        &format!("d [{effort}]"),
        row.last,
        row.t,
        d,
    )?;
    for &i in row.order {
        let c = &fig.runs[i];
        let band = if Stroke::of_plant(&c.plant) == Stroke::Solid {
            Stroke::Band
        } else {
            Stroke::Dotted
        };
        draw_line(
            &mut ch,
            envelope(&c.t, &c.joints[j][3]),
            colour(row.of[i]),
            2,
            band,
        )?;
    }
    for &i in row.order {
        let c = &fig.runs[i];
        if !c.joints[j][2].is_empty() {
            draw_line(
                &mut ch,
                envelope(&c.t, &c.joints[j][2]),
                colour(row.of[i]),
                2,
                Stroke::of_plant(&c.plant),
            )?;
        }
    }
    // Effort.
    let u = range_of(fig.runs.iter().flat_map(|c| c.joints[j][4].iter()));
    let mut ch = time_panel(
        cells[2],
        &format!("{name}: effort tau (applied)"),
        &format!("tau [{effort}]"),
        row.last,
        row.t,
        u,
    )?;
    for &i in row.order {
        let c = &fig.runs[i];
        draw_line(
            &mut ch,
            envelope(&c.t, &c.joints[j][4]),
            colour(row.of[i]),
            2,
            Stroke::of_plant(&c.plant),
        )?;
    }
    Ok(())
}
