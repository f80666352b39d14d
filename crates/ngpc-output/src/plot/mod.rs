//! Pictures without a viewer (plotters; PNG or SVG by the file's extension):
//!
//! - a run or a comparison as the paper's Figures 5/6: the output with its reference, the
//!   disturbance estimate b̂ against the true lumped disturbance b, and the applied control
//!   effort, one colour per run, the legend in a column of its own beside the plots;
//! - a sweep: a summary metric against the swept value, one curve per (plant, controller)
//!   (Monte Carlo points as dots around their mean), or a heat map per (plant, controller)
//!   when two keys are swept on a grid;
//! - a loop's frequency response (`ngpc analyze`): Bode and Nyquist side by side, the linear
//!   prediction as lines, the measured points as markers, the margins marked.
//!
//! The font (DejaVu Sans) is embedded, so a picture is the same on every machine.

mod arm;
mod bode;
mod heat_map;
mod output;
mod read;
mod runs;
mod sweep;

pub use bode::{
    Complex64, DiskRegion, FREQUENCY_SIZE, LoopCurve, Margins, MeasuredPoint, NYQUIST_MAX_ABS,
    disk_margin_region, frequency_pictures, unwrap_phase_deg,
};
pub use output::RunPlot;
// The pictures' ticks and their labels, shared with every picture (the numbers module's).
pub use arm::{ArmCurves, ArmFigure, arm_size};
pub(crate) use ngpc_sim::numbers::{log_ticks, tick_label};
pub use read::{Table, read_csv};
pub use runs::{CurveSink, Curves, RunFigure, overlay, overlay_named};
pub use sweep::{SweepAbout, SweepPlot, SweepRow, SweepTable};

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::OutputError;

/// The picture's size in pixels, width × height (default for a run: 1200 × 900).
pub const RUN_SIZE: (u32, u32) = (1200, 900);
/// The picture's size for a sweep, in pixels.
pub const SWEEP_SIZE: (u32, u32) = (1100, 650);
/// Width of the legend column, in pixels.
const LEGEND_W: u32 = 250;
/// At most this many points per curve are drawn: beyond it, each bucket of ticks is drawn as
/// its minimum and maximum (the envelope stays exact, the file stays small).
const MAX_POINTS: usize = 3000;

/// The colour of run (or series) number `i`: the recording's colour of the same run.
fn colour(i: usize) -> RGBColor {
    let [r, g, b] = crate::style::run_colour(i);
    RGBColor(r, g, b)
}

/// The unit of a scenario key or a metric, from its name's suffix (`coulomb_n` → N); the
/// metrics of the output and of u by what the sweep says ([`SweepAbout::unit`]).
pub fn unit_of(name: &str) -> &'static str {
    const SUFFIXES: &[(&str, &str)] = &[
        ("_ns3_m3", "N·s³/m³"),
        ("_ns_m", "N·s/m"),
        ("_n_m3", "N/m³"),
        ("_n_per_u", "N/u"),
        ("_n_m", "N/m"),
        ("_m_s", "m/s"),
        ("_pct", "%"),
        ("_kg", "kg"),
        ("_hz", "Hz"),
        ("_rad", "rad"),
        ("_s", "s"),
        ("_n", "N"),
        ("_m", "m"),
    ];
    if name == "steps" {
        return "ticks";
    }
    let last = name.rsplit('.').next().unwrap_or(name);
    SUFFIXES
        .iter()
        .find(|(s, _)| last.ends_with(s))
        .map_or("", |(_, u)| u)
}

fn axis_label(name: &str) -> String {
    match unit_of(name) {
        "" => name.to_owned(),
        u => format!("{name} [{u}]"),
    }
}

/// The picture's format, from the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// PNG.
    Png,
    /// SVG.
    Svg,
}

impl Format {
    /// From `path`'s extension (`.png` or `.svg`, any case).
    pub fn of(path: &Path) -> Result<Self, OutputError> {
        match path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("svg") => Ok(Format::Svg),
            _ => Err(OutputError::Refused(format!(
                "{}: a picture is .png or .svg",
                path.display()
            ))),
        }
    }
}

fn font_once() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The font is a valid TrueType file: it cannot fail.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

macro_rules! render_with {
    ($format:expr, $size:expr, $draw:path $(, $arg:expr)*) => {{
        font_once();
        let (w, h) = $size;
        match $format {
            Format::Svg => {
                let mut s = String::new();
                {
                    let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
                    $draw(&root $(, $arg)*).map_err(|e| OutputError::Write(format!("drawing: {e}")))?;
                    root.present().map_err(|e| OutputError::Write(format!("drawing: {e}")))?;
                }
                Ok::<Vec<u8>, OutputError>(s.into_bytes())
            }
            Format::Png => {
                let mut buf = vec![0u8; (w * h * 3) as usize];
                {
                    let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
                    $draw(&root $(, $arg)*).map_err(|e| OutputError::Write(format!("drawing: {e}")))?;
                    root.present().map_err(|e| OutputError::Write(format!("drawing: {e}")))?;
                }
                encode_png(&buf, w, h)
            }
        }
    }};
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, OutputError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let fail = |e: png::EncodingError| OutputError::Write(format!("PNG encoding: {e}"));
        let mut wr = enc.write_header().map_err(fail)?;
        wr.write_image_data(rgb).map_err(fail)?;
        wr.finish().map_err(fail)?;
    }
    Ok(out)
}

/// The run figure as a picture in `format`: its bytes.
pub fn run_picture(fig: &RunFigure, format: Format) -> Result<Vec<u8>, OutputError> {
    if fig.runs.is_empty() {
        return Err(OutputError::Refused("nothing to plot: no runs".into()));
    }
    render_with!(format, RUN_SIZE, runs::draw_runs, fig)
}

/// The arm figure as a picture in `format`: its bytes (one row per joint).
pub fn arm_picture(fig: &ArmFigure, format: Format) -> Result<Vec<u8>, OutputError> {
    if fig.runs.is_empty() {
        return Err(OutputError::Refused("nothing to plot: no runs".into()));
    }
    render_with!(format, arm_size(fig.joints.len()), arm::draw_arm, fig)
}

/// The sweep picture in `format`: its bytes.
pub fn sweep_picture(
    path: &Path,
    t: &SweepTable,
    how: &SweepPlot,
    format: Format,
) -> Result<Vec<u8>, OutputError> {
    let plan = sweep::plan_sweep(path, t, how)?;
    render_with!(format, SWEEP_SIZE, draw_sweep, t, &plan)
}

/// The loops' Bode and Nyquist picture in `format`: its bytes (see [`frequency_pictures`],
/// which writes it to a file).
pub fn frequency_picture(
    title: &str,
    amplitude_unit: &str,
    curves: &[LoopCurve],
    format: Format,
) -> Result<Vec<u8>, OutputError> {
    let fig = bode::Figure::new(title, amplitude_unit, curves)?;
    render_with!(format, FREQUENCY_SIZE, bode::draw_frequency, &fig)
}

/// A sweep: its metric against one key, or a heat map per series for two.
fn draw_sweep<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    t: &SweepTable,
    plan: &sweep::SweepPlan,
) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    match plan.y {
        None => sweep::draw_sweep_curves(root, t, plan),
        Some(y) => heat_map::draw_heat_maps(root, t, plan, y),
    }
}

type DrawResult = Result<(), String>;

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Min and max of every bucket of ticks, in time order: at most [`MAX_POINTS`] points that
/// keep the curve's envelope.
fn envelope(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    let n = t.len().min(v.len());
    if n <= MAX_POINTS {
        return (0..n)
            .filter(|&k| v[k].is_finite())
            .map(|k| (t[k], v[k]))
            .collect();
    }
    let per = n.div_ceil(MAX_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_POINTS + 2);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let (mut lo, mut hi) = (None::<usize>, None::<usize>);
        for k in start..end {
            if !v[k].is_finite() {
                continue;
            }
            if lo.is_none_or(|l| v[k] < v[l]) {
                lo = Some(k);
            }
            if hi.is_none_or(|h| v[k] > v[h]) {
                hi = Some(k);
            }
        }
        if let (Some(a), Some(b)) = (lo, hi) {
            let (a, b) = (a.min(b), a.max(b));
            out.push((t[a], v[a]));
            if b != a {
                out.push((t[b], v[b]));
            }
        }
    }
    out
}

/// A padded range over the finite values (a flat or empty one widened to be drawable).
fn range_of<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in values {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
        0.06 * span
    } else {
        0.5 * hi.abs().max(1e-9)
    };
    (lo - pad, hi + pad)
}

/// How a line is drawn: the plant of a run by its style (engine solid, model dashed), the true
/// disturbance as a pale band (engine) or dotted (model).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stroke {
    /// A solid line.
    Solid,
    /// Dashes of 8 px, gaps of 5 px.
    Dashed,
    /// Dots: dashes of 2 px, gaps of 4 px.
    Dotted,
    /// A wide, pale band (4 px wider than the line, a quarter of its colour).
    Band,
}

impl Stroke {
    /// A plant's line: `engine` solid, `model` (and anything else) dashed.
    pub(crate) fn of_plant(plant: &str) -> Self {
        if plant == "engine" {
            Stroke::Solid
        } else {
            Stroke::Dashed
        }
    }
}

/// The chart every plot of a run or a sweep draws on.
pub(crate) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Draws `pts` on `ch` in `colour`, `width` px wide, as `stroke`.
pub(crate) fn draw_line<DB: DrawingBackend>(
    ch: &mut Chart<'_, DB>,
    pts: Vec<(f64, f64)>,
    colour: RGBColor,
    width: u32,
    stroke: Stroke,
) -> DrawResult {
    let style = colour.stroke_width(width);
    match stroke {
        Stroke::Solid => ch.draw_series(LineSeries::new(pts, style)).map(|_| ()),
        Stroke::Dashed => ch
            .draw_series(DashedLineSeries::new(pts, 8, 5, style))
            .map(|_| ()),
        Stroke::Dotted => ch
            .draw_series(DashedLineSeries::new(pts, 2, 4, style))
            .map(|_| ()),
        Stroke::Band => ch
            .draw_series(LineSeries::new(
                pts,
                colour.mix(0.25).stroke_width(width + 4),
            ))
            .map(|_| ()),
    }
    .map_err(err)
}

/// The width in pixels of `text` at `size` px (DejaVu Sans, the embedded font's metrics).
pub(crate) fn text_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: u32,
) -> u32 {
    let style: TextStyle = ("sans-serif", size).into_font().into();
    area.estimate_text_size(text, &style)
        .map_or(text.chars().count() as u32 * size, |(w, _)| w)
}

/// The largest font size from `size` down to `min` px at which `text` is at most `width` px
/// wide (`None`: not even at `min`).
pub(crate) fn fitting_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: u32,
    min: u32,
    width: u32,
) -> Option<u32> {
    (min..=size)
        .rev()
        .find(|&s| text_width(area, text, s) <= width)
}

/// `text` cut (with `…`) to at most `width` px at `size` px.
pub(crate) fn cut_to<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: u32,
    width: u32,
) -> String {
    if text_width(area, text, size) <= width {
        return text.to_owned();
    }
    let chars: Vec<char> = text.chars().collect();
    (0..chars.len())
        .rev()
        .map(|n| format!("{}…", chars[..n].iter().collect::<String>()))
        .find(|t| text_width(area, t, size) <= width)
        .unwrap_or_default()
}

/// A stretch of a curve off the plot's range: where it leaves, and its furthest value there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct OffScale {
    /// When it leaves the range.
    pub(crate) t: f64,
    /// Its furthest value while off it.
    pub(crate) extreme: f64,
    /// Above the range (else below).
    pub(crate) above: bool,
}

/// `pts` cut where they leave `[lo, hi]`: the stretches inside (each drawn as its own line,
/// never a flat line along the edge that was not there) and each stretch outside.
pub(crate) fn within(
    pts: &[(f64, f64)],
    lo: f64,
    hi: f64,
) -> (Vec<Vec<(f64, f64)>>, Vec<OffScale>) {
    let (mut inside, mut off) = (Vec::new(), Vec::new());
    let mut run: Vec<(f64, f64)> = Vec::new();
    let mut out: Option<OffScale> = None;
    for &(t, v) in pts {
        if (lo..=hi).contains(&v) {
            if let Some(o) = out.take() {
                off.push(o);
            }
            run.push((t, v));
            continue;
        }
        if !run.is_empty() {
            inside.push(std::mem::take(&mut run));
        }
        let above = v > hi;
        match &mut out {
            Some(o) if o.above == above => {
                if (above && v > o.extreme) || (!above && v < o.extreme) {
                    o.extreme = v;
                }
            }
            _ => {
                if let Some(o) = out.take() {
                    off.push(o);
                }
                out = Some(OffScale {
                    t,
                    extreme: v,
                    above,
                });
            }
        }
    }
    if !run.is_empty() {
        inside.push(run);
    }
    off.extend(out);
    (inside, off)
}

/// The colour of a legend's line-style keys (solid: the engine plant, dashed: the model plant):
/// a grey no curve is drawn in, so that a key is not read as a black line on the panels (the
/// reference is black).
pub(super) const STYLE_KEY: RGBColor = RGBColor(130, 130, 130);

/// The plants of a figure's runs, each once, in name order (`engine`, `model`).
pub(super) fn plants_of<'a>(plants: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    let mut v: Vec<&str> = plants.collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// Each plant's line-style key in a legend (`engine plant (line style)`, solid or dashed as
/// its runs are drawn, `width` px), in [`STYLE_KEY`]'s grey.
pub(super) fn style_keys(plants: &[&str], width: u32) -> Vec<Entry> {
    plants
        .iter()
        .map(|p| {
            (
                format!("{p} plant (line style)"),
                STYLE_KEY,
                width,
                Stroke::of_plant(p),
            )
        })
        .collect()
}

/// The reference's legend entry: black, bold, dashed, as every time plot draws it.
pub(super) fn reference_entry() -> Entry {
    (
        "reference y_d".into(),
        REFERENCE,
        REFERENCE_WIDTH,
        Stroke::Dashed,
    )
}

/// The reference's colour in every time plot: black, a colour no controller has (the palette
/// has none), drawn dashed on top of the runs so that an output on it does not hide it.
pub(crate) const REFERENCE: RGBColor = RGBColor(0, 0, 0);

/// The reference's width, px.
pub(crate) const REFERENCE_WIDTH: u32 = 2;

/// A time figure's area: white, `title` across its top (shrunk from 24 px to fit, cut below
/// 12 px), the rest of it returned for the plots and the legend.
pub(crate) fn titled_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, String> {
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = root.dim_in_pixel();
    let size = fitting_size(root, title, 24, 12, w.saturating_sub(20)).unwrap_or(12);
    root.titled(
        &cut_to(root, title, size, w.saturating_sub(20)),
        ("sans-serif", size),
    )
    .map_err(err)
}

/// The distinct `labels` in first-appearance order, and each label's index among them (a
/// colour per controller, whatever its plant).
pub(crate) fn first_appearance<'a>(
    labels: impl Iterator<Item = &'a str>,
) -> (Vec<&'a str>, Vec<usize>) {
    let mut names: Vec<&str> = Vec::new();
    let of = labels
        .map(|l| match names.iter().position(|n| *n == l) {
            Some(i) => i,
            None => {
                names.push(l);
                names.len() - 1
            }
        })
        .collect();
    (names, of)
}

/// A legend entry: its text, colour, line width and stroke.
pub(crate) type Entry = (String, RGBColor, u32, Stroke);

/// The legend in its own column: `title`, an entry per line (its text shrunk to fit the
/// column, cut with `…` below 10 px), then `notes` (each wrapped at the column's width).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    entries: &[Entry],
    notes: &[String],
) -> DrawResult {
    let (w, _) = area.dim_in_pixel();
    let room = w.saturating_sub(58);
    let mut y = 40;
    let title_size = fitting_size(area, title, 15, 10, w.saturating_sub(14)).unwrap_or(10);
    let title = cut_to(area, title, title_size, w.saturating_sub(14));
    area.draw(&Text::new(
        title,
        (10, y),
        ("sans-serif", title_size).into_font(),
    ))
    .map_err(err)?;
    y += 26;
    for (text, colour, width, stroke) in entries {
        let mid = y + 8;
        let style = colour.stroke_width(*width);
        let segment = |a: i32, b: i32, style: ShapeStyle| {
            area.draw(&PathElement::new(vec![(a, mid), (b, mid)], style))
                .map_err(err)
        };
        match stroke {
            Stroke::Solid => segment(10, 40, style)?,
            Stroke::Dashed => {
                segment(10, 18, style)?;
                segment(23, 31, style)?;
                segment(36, 40, style)?;
            }
            Stroke::Dotted => {
                for a in (10..40).step_by(6) {
                    segment(a, a + 2, style)?;
                }
            }
            Stroke::Band => segment(10, 40, colour.mix(0.25).stroke_width(width + 4))?,
        }
        let size = fitting_size(area, text, 15, 10, room).unwrap_or(10);
        area.draw(&Text::new(
            cut_to(area, text, size, room),
            (48, y + (15 - size as i32) / 2),
            ("sans-serif", size).into_font(),
        ))
        .map_err(err)?;
        y += 24;
    }
    y += 10;
    for n in notes {
        for line in wrap(area, n, 13, w.saturating_sub(14)) {
            area.draw(&Text::new(line, (10, y), ("sans-serif", 13).into_font()))
                .map_err(err)?;
            y += 18;
        }
        y += 4;
    }
    Ok(())
}

/// `text` in lines of at most `width` px at `size` px, broken at spaces.
pub(crate) fn wrap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: u32,
    width: u32,
) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let longer = if line.is_empty() {
            word.to_owned()
        } else {
            format!("{line} {word}")
        };
        if !line.is_empty() && text_width(area, &longer, size) > width {
            lines.push(std::mem::replace(&mut line, word.to_owned()));
        } else {
            line = longer;
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
        .into_iter()
        .map(|l| cut_to(area, &l, size, width))
        .collect()
}

#[cfg(test)]
mod tests {

    #[test]
    fn a_curve_off_the_range_is_cut_there_and_its_extreme_kept() {
        let pts = [
            (0.0, -5.0),
            (1.0, -3.0),
            (2.0, 0.5),
            (3.0, 0.9),
            (4.0, 7.0),
            (5.0, 2.0),
            (6.0, 0.1),
        ];
        let (inside, off) = super::within(&pts, -1.0, 1.0);
        assert_eq!(inside, [vec![(2.0, 0.5), (3.0, 0.9)], vec![(6.0, 0.1)]]);
        let o: Vec<(f64, f64, bool)> = off.iter().map(|o| (o.t, o.extreme, o.above)).collect();
        assert_eq!(o, [(0.0, -5.0, false), (4.0, 7.0, true)]);
        // All inside: one stretch, nothing off.
        let (inside, off) = super::within(&pts[2..4], -1.0, 1.0);
        assert_eq!((inside.len(), off.len()), (1, 0));
    }

    use super::*;

    #[test]
    fn the_envelope_keeps_every_bucket_s_extremes() {
        let n = 1_000_000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|t| (7.0 * t).sin() + 0.01 * (997.0 * t).sin())
            .collect();
        let e = envelope(&t, &v);
        assert!(e.len() <= MAX_POINTS + 2, "{} points", e.len());
        let max = v.iter().copied().fold(f64::MIN, f64::max);
        let min = v.iter().copied().fold(f64::MAX, f64::min);
        assert_eq!(e.iter().map(|p| p.1).fold(f64::MIN, f64::max), max);
        assert_eq!(e.iter().map(|p| p.1).fold(f64::MAX, f64::min), min);
        assert!(e.windows(2).all(|w| w[0].0 < w[1].0), "in time order");
        // Short curves are drawn whole.
        assert_eq!(envelope(&t[..10], &v[..10]).len(), 10);
    }

    #[test]
    fn units_come_from_the_key_s_suffix() {
        assert_eq!(unit_of("plant.coulomb_n"), "N");
        assert_eq!(unit_of("controller.horizon_s"), "s");
        assert_eq!(unit_of("plant.damping_ns_m"), "N·s/m");
        assert_eq!(unit_of("reference.amplitude_m_s"), "m/s");
        assert_eq!(unit_of("plant.kt_n_per_u"), "N/u");
        assert_eq!(unit_of("overshoot_pct"), "%");
        assert_eq!(unit_of("plant.scale"), "");
    }
}
