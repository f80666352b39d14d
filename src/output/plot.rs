//! Pictures without a viewer (plotters; PNG or SVG by the file's extension):
//!
//! - a run or a comparison as the paper's Figures 5/6: the output with its reference, the
//!   disturbance estimate b̂ against the true lumped disturbance b, and the applied control
//!   effort, one colour per run, the legend in a column of its own beside the plots;
//! - a sweep: a summary metric against the swept value, one curve per (plant, controller)
//!   (Monte Carlo points as dots around their mean), or a heat map per (plant, controller)
//!   when two keys are swept on a grid.
//!
//! The font (DejaVu Sans) is embedded, so a picture is the same on every machine.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor as text;

use crate::run::Failure;
use crate::sim::signals::{RowSink, Signal, Trace};

/// The picture's size in pixels, width × height (default for a run: 1200 × 900).
pub const RUN_SIZE: (u32, u32) = (1200, 900);
/// The picture's size for a sweep, in pixels.
pub const SWEEP_SIZE: (u32, u32) = (1100, 650);
/// Width of the legend column, in pixels.
const LEGEND_W: u32 = 250;
/// At most this many points per curve are drawn: beyond it, each bucket of ticks is drawn as
/// its minimum and maximum (the envelope stays exact, the file stays small).
const MAX_POINTS: usize = 3000;
/// The disturbance panel's vertical range ignores this leading fraction of the run (the
/// start-up transient of b̂ is many times the steady state the panel is there to show).
const DISTURBANCE_SKIP: f64 = 0.1;

/// One colour per run (Tableau 10, colour-blind safe in its first eight).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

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

/// A run figure: its title, units and runs.
#[derive(Clone, Debug, Default)]
pub struct RunFigure {
    /// Drawn above the plots.
    pub title: String,
    /// The output's unit (m, or m/s for a velocity output).
    pub y_unit: String,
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
        crate::output::recording::BATCH_ROWS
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

/// What a CSV holds: the ticks of runs (`ngpc run/compare --csv`) or a sweep's rows.
pub enum Table {
    /// Runs.
    Runs(RunFigure),
    /// A sweep.
    Sweep(SweepTable),
}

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

fn bad(path: &Path, what: impl std::fmt::Display) -> Failure {
    Failure::BadInput(format!("{}: {what}", path.display()))
}

/// The cells of line number `line_no` of a CSV whose header has `width` columns.
fn cells_of<'l>(
    path: &Path,
    line: &'l str,
    line_no: usize,
    width: usize,
) -> Result<Vec<&'l str>, Failure> {
    let cells: Vec<&str> = line.split(',').collect();
    if cells.len() == width {
        Ok(cells)
    } else {
        Err(bad(
            path,
            format!(
                "line {line_no}: {} cells, the header has {width}",
                cells.len()
            ),
        ))
    }
}

/// Reads a run CSV or a sweep CSV (told apart by their header), line by line (a CSV of an
/// hour's run is gigabytes; only the curves are kept).
pub fn read_csv(path: &Path) -> Result<Table, Failure> {
    use std::io::BufRead;
    let file = std::fs::File::open(path).map_err(|e| bad(path, format!("cannot read: {e}")))?;
    let mut lines = std::io::BufReader::new(file).lines();
    let first = match lines.next() {
        Some(Ok(l)) => l,
        Some(Err(e)) => return Err(bad(path, format!("cannot read: {e}"))),
        None => {
            return Err(bad(
                path,
                "empty; expected the CSV of `ngpc run --csv` or `ngpc sweep --csv`",
            ));
        }
    };
    let header: Vec<&str> = first.split(',').collect();
    let rest = lines.map(|l| l.map_err(|e| bad(path, format!("cannot read: {e}"))));
    if header.first() == Some(&"plant") {
        read_runs(path, &header, rest).map(Table::Runs)
    } else if header.first() == Some(&"variant") {
        read_sweep(path, &header, rest).map(Table::Sweep)
    } else {
        Err(bad(
            path,
            "line 1: not a CSV of `ngpc run --csv` (first column `plant`) or `ngpc sweep --csv` (first column `variant`)",
        ))
    }
}

fn read_runs(
    path: &Path,
    header: &[&str],
    lines: impl Iterator<Item = Result<String, Failure>>,
) -> Result<RunFigure, Failure> {
    let find = |name: &str| {
        header
            .iter()
            .position(|h| h.split('[').next() == Some(name))
            .ok_or_else(|| bad(path, format!("line 1: no column `{name}`")))
    };
    let unit = |i: usize| {
        header[i]
            .split_once('[')
            .map(|(_, u)| u.trim_end_matches(']').to_owned())
            .unwrap_or_default()
    };
    let (t, r, e) = (find("time")?, find("reference")?, find("error")?);
    let (est, truth, u) = (
        find("disturbance_estimate")?,
        find("true_lumped_disturbance")?,
        find("u_applied")?,
    );
    let mut fig = RunFigure {
        title: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        y_unit: unit(r),
        u_unit: unit(u),
        runs: Vec::new(),
    };
    for (n, line) in lines.enumerate() {
        let line = line?;
        let cells = cells_of(path, &line, n + 2, header.len())?;
        let num = |i: usize| -> Result<f64, Failure> {
            if cells[i].is_empty() {
                return Ok(f64::NAN);
            }
            cells[i].parse().map_err(|_| {
                bad(
                    path,
                    format!(
                        "line {}: column {}: `{}` is not a number",
                        n + 2,
                        header[i],
                        cells[i]
                    ),
                )
            })
        };
        let pos = fig
            .runs
            .iter()
            .position(|c| c.plant == cells[0] && c.label == cells[1]);
        let c = match pos {
            Some(p) => &mut fig.runs[p],
            None => {
                fig.runs.push(Curves {
                    plant: cells[0].to_owned(),
                    label: cells[1].to_owned(),
                    ..Default::default()
                });
                fig.runs.last_mut().expect("just pushed")
            }
        };
        let (rv, ev) = (num(r)?, num(e)?);
        c.t.push(num(t)?);
        c.r.push(rv);
        c.y.push(rv - ev);
        let b = num(est)?;
        if !cells[est].is_empty() {
            c.estimate.get_or_insert_with(Vec::new).push(b);
        }
        c.truth.push(num(truth)?);
        c.u.push(num(u)?);
    }
    if fig.runs.is_empty() {
        return Err(bad(path, "no rows"));
    }
    Ok(fig)
}

fn read_sweep(
    path: &Path,
    header: &[&str],
    lines: impl Iterator<Item = Result<String, Failure>>,
) -> Result<SweepTable, Failure> {
    let plant = header
        .iter()
        .position(|h| *h == "plant")
        .ok_or_else(|| bad(path, "line 1: no column `plant`"))?;
    if header.get(plant + 1..plant + 4) != Some(&["controller", "kind", "status"][..]) {
        return Err(bad(
            path,
            "line 1: expected `plant,controller,kind,status` after the swept keys",
        ));
    }
    let mut t = SweepTable {
        keys: header[1..plant].iter().map(|s| s.to_string()).collect(),
        metrics: header[plant + 4..].iter().map(|s| s.to_string()).collect(),
        rows: Vec::new(),
    };
    for (n, line) in lines.enumerate() {
        let line = line?;
        let cells = cells_of(path, &line, n + 2, header.len())?;
        let metrics = cells[plant + 4..]
            .iter()
            .enumerate()
            .map(|(i, c)| {
                if c.is_empty() {
                    Ok(f64::NAN)
                } else {
                    c.parse().map_err(|_| {
                        bad(
                            path,
                            format!("line {}: {}: `{c}` is not a number", n + 2, t.metrics[i]),
                        )
                    })
                }
            })
            .collect::<Result<Vec<f64>, Failure>>()?;
        t.rows.push(SweepRow {
            values: cells[1..plant].iter().map(|s| s.to_string()).collect(),
            plant: cells[plant].to_owned(),
            controller: cells[plant + 1].to_owned(),
            status: cells[plant + 3].to_owned(),
            metrics,
        });
    }
    Ok(t)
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

/// The unit of a scenario key or a metric, from its name's suffix (`coulomb_n` → N).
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
    match name {
        "final_output" | "final_error" | "steady_state_error" | "peak_output" => {
            return "m or m/s";
        }
        "iae" => return "m·s",
        "ise" => return "m²·s",
        "max_abs_u" => return "u",
        "steps" => return "ticks",
        _ => {}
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
    pub fn of(path: &Path) -> Result<Self, Failure> {
        match path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("svg") => Ok(Format::Svg),
            _ => Err(Failure::BadInput(format!(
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
    ($format:expr, $size:expr, $draw:ident $(, $arg:expr)*) => {{
        font_once();
        let (w, h) = $size;
        match $format {
            Format::Svg => {
                let mut s = String::new();
                {
                    let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
                    $draw(&root $(, $arg)*).map_err(|e| Failure::Failed(format!("drawing: {e}")))?;
                    root.present().map_err(|e| Failure::Failed(format!("drawing: {e}")))?;
                }
                Ok::<Vec<u8>, Failure>(s.into_bytes())
            }
            Format::Png => {
                let mut buf = vec![0u8; (w * h * 3) as usize];
                {
                    let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
                    $draw(&root $(, $arg)*).map_err(|e| Failure::Failed(format!("drawing: {e}")))?;
                    root.present().map_err(|e| Failure::Failed(format!("drawing: {e}")))?;
                }
                encode_png(&buf, w, h)
            }
        }
    }};
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, Failure> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let fail = |e: png::EncodingError| Failure::Failed(format!("PNG encoding: {e}"));
        let mut wr = enc.write_header().map_err(fail)?;
        wr.write_image_data(rgb).map_err(fail)?;
        wr.finish().map_err(fail)?;
    }
    Ok(out)
}

/// The run figure as a picture in `format`: its bytes.
pub fn run_picture(fig: &RunFigure, format: Format) -> Result<Vec<u8>, Failure> {
    if fig.runs.is_empty() {
        return Err(Failure::BadInput("nothing to plot: no runs".into()));
    }
    render_with!(format, RUN_SIZE, draw_runs, fig)
}

/// The sweep picture in `format`: its bytes.
pub fn sweep_picture(
    path: &Path,
    t: &SweepTable,
    how: &SweepPlot,
    format: Format,
) -> Result<Vec<u8>, Failure> {
    let plan = plan_sweep(path, t, how)?;
    render_with!(format, SWEEP_SIZE, draw_sweep, t, &plan)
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

fn draw_runs<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &RunFigure) -> DrawResult {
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
    let t_range = (
        fig.runs
            .iter()
            .filter_map(|c| c.t.first().copied())
            .fold(f64::INFINITY, f64::min)
            .min(t_end),
        t_end.max(1e-9),
    );
    let colour = |i: usize| PALETTE[i % PALETTE.len()];
    // The model plant's curves narrower than the engine's: where the two agree, both show.
    let width = |i: usize| if fig.runs[i].plant == "model" { 1 } else { 3 };

    // (a) The output and the reference.
    let y = range_of(fig.runs.iter().flat_map(|c| c.y.iter().chain(&c.r)));
    let mut ch = time_panel(
        &panels[0],
        "output y and reference y_d",
        &format!("y [{}]", fig.y_unit),
        false,
        t_range,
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
            colour(i).stroke_width(width(i)),
        ))
        .map_err(err)?;
    }

    // (b) The disturbance: b̂ solid, the true b dashed, the range set by the steady state.
    let t_skip = t_range.0 + DISTURBANCE_SKIP * (t_range.1 - t_range.0);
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
        &panels[1],
        &format!(
            "disturbance: estimate b_est (solid), true lumped b (dashed); range from t ≥ {t_skip:.3} s"
        ),
        "b [N]",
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
                colour(i).stroke_width(width(i)),
            ))
            .map_err(err)?;
        }
    }

    // (c) The applied effort.
    let u = range_of(fig.runs.iter().flat_map(|c| c.u.iter()));
    let mut ch = time_panel(
        &panels[2],
        "control effort u (applied)",
        &format!("u [{}]", fig.u_unit),
        true,
        t_range,
        u,
    )?;
    for (i, c) in fig.runs.iter().enumerate() {
        ch.draw_series(LineSeries::new(
            envelope(&c.t, &c.u),
            colour(i).stroke_width(width(i)),
        ))
        .map_err(err)?;
    }

    // The legend: its own column, off the data.
    let mut entries: Vec<(String, ShapeStyle, bool)> = fig
        .runs
        .iter()
        .enumerate()
        .map(|(i, c)| {
            (
                format!("{} / {}", c.plant, c.label),
                colour(i).stroke_width(width(i) + 1),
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

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    entries: &[(String, ShapeStyle, bool)],
    notes: &[&str],
) -> DrawResult {
    let font = ("sans-serif", 15).into_font();
    let mut y = 40;
    area.draw(&Text::new(title.to_owned(), (10, y), font.clone()))
        .map_err(err)?;
    y += 26;
    for (text, style, dashed) in entries {
        let line: Vec<(i32, i32)> = if *dashed {
            vec![(10, y + 8), (20, y + 8)]
        } else {
            vec![(10, y + 8), (40, y + 8)]
        };
        area.draw(&PathElement::new(line, *style)).map_err(err)?;
        if *dashed {
            area.draw(&PathElement::new(vec![(26, y + 8), (40, y + 8)], *style))
                .map_err(err)?;
        }
        area.draw(&Text::new(text.clone(), (48, y), font.clone()))
            .map_err(err)?;
        y += 24;
    }
    y += 10;
    for n in notes {
        area.draw(&Text::new(
            n.to_string(),
            (10, y),
            ("sans-serif", 13).into_font(),
        ))
        .map_err(err)?;
        y += 20;
    }
    Ok(())
}

/// What a sweep picture draws, decided from the table and the options.
struct SweepPlan {
    metric: usize,
    metric_name: String,
    x: usize,
    y: Option<usize>,
    log: bool,
    /// The series: (plant, controller), in first-appearance order.
    series: Vec<(String, String)>,
}

fn plan_sweep(path: &Path, t: &SweepTable, how: &SweepPlot) -> Result<SweepPlan, Failure> {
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
    let (x, y) = match (&how.x, &how.y) {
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
            [x, y]
                if distinct(*x) * distinct(*y) == {
                    let mut pairs: Vec<(&str, &str)> = t
                        .rows
                        .iter()
                        .map(|r| (r.values[*x].as_str(), r.values[*y].as_str()))
                        .collect();
                    pairs.sort_unstable();
                    pairs.dedup();
                    pairs.len()
                } =>
            {
                (*x, Some(*y))
            }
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
    };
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
    // Log when no value is negative and the positive ones span more than two decades (zeros,
    // such as an exactly rejected offset, are drawn at the smallest positive value).
    let log = how.log.unwrap_or_else(|| {
        let lo = values
            .iter()
            .copied()
            .filter(|v| *v > 0.0)
            .fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        values.iter().all(|v| *v >= 0.0) && lo.is_finite() && hi / lo > 100.0
    });
    let mut series: Vec<(String, String)> = Vec::new();
    for r in &t.rows {
        let s = (r.plant.clone(), r.controller.clone());
        if !series.contains(&s) {
            series.push(s);
        }
    }
    Ok(SweepPlan {
        metric,
        metric_name,
        x,
        y,
        log,
        series,
    })
}

fn draw_sweep<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    t: &SweepTable,
    plan: &SweepPlan,
) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    match plan.y {
        None => draw_sweep_curves(root, t, plan),
        Some(y) => draw_heat_maps(root, t, plan, y),
    }
}

/// The metric as drawn: its log10 on a log axis (non-positive values at the floor).
fn shown(v: f64, log: bool, floor: f64) -> f64 {
    if log { v.max(floor).log10() } else { v }
}

/// Each row's metric as drawn (see [`shown`]; the floor is the smallest positive value).
fn shown_metric(t: &SweepTable, plan: &SweepPlan) -> Vec<f64> {
    let ms: Vec<f64> = t.rows.iter().map(|r| r.metrics[plan.metric]).collect();
    let floor = ms
        .iter()
        .copied()
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    ms.iter().map(|&v| shown(v, plan.log, floor)).collect()
}

fn draw_sweep_curves<DB: DrawingBackend>(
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
    for (si, s) in plan.series.iter().enumerate() {
        let c = PALETTE[si % PALETTE.len()];
        let pts: Vec<(f64, f64)> = t
            .rows
            .iter()
            .zip(xs.iter().zip(&shown_ms))
            .filter(|(r, (x, m))| {
                r.plant == s.0 && r.controller == s.1 && x.is_finite() && m.is_finite()
            })
            .map(|(_, (x, m))| (*x, *m))
            .collect();
        // The mean at each x (Monte Carlo points around it).
        let mut by_x: Vec<(f64, f64, usize)> = Vec::new();
        for &(x, m) in &pts {
            match by_x.iter_mut().find(|e| e.0 == x) {
                Some(e) => {
                    e.1 += m;
                    e.2 += 1;
                }
                None => by_x.push((x, m, 1)),
            }
        }
        by_x.sort_by(|a, b| a.0.total_cmp(&b.0));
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

fn draw_heat_maps<DB: DrawingBackend>(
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
    let axis = |k: usize| {
        let mut v: Vec<f64> = t
            .rows
            .iter()
            .filter_map(|r| r.values[k].parse().ok())
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (xv, yv) = (axis(plan.x), axis(yk));
    let shown_ms = shown_metric(t, plan);
    let lo = shown_ms
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    let hi = shown_ms
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let frac = |v: f64| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
    for (si, s) in plan.series.iter().enumerate() {
        let mut ch = ChartBuilder::on(&panels[si])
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
            .x_desc(axis_label(&t.keys[plan.x]))
            .y_desc(axis_label(&t.keys[yk]))
            .x_labels(xv.len())
            .y_labels(yv.len())
            .x_label_formatter(&|i| fmt(&xv, i))
            .y_label_formatter(&|i| fmt(&yv, i))
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        // The mean of the runs in each cell.
        let mut cells = vec![(0.0, 0usize); xv.len() * yv.len()];
        for (r, m) in t.rows.iter().zip(&shown_ms) {
            if r.plant != s.0 || r.controller != s.1 || !m.is_finite() {
                continue;
            }
            let (Ok(x), Ok(y)) = (r.values[plan.x].parse::<f64>(), r.values[yk].parse::<f64>())
            else {
                continue;
            };
            let (Some(i), Some(j)) = (
                xv.iter().position(|v| *v == x),
                yv.iter().position(|v| *v == y),
            ) else {
                continue;
            };
            cells[j * xv.len() + i].0 += m;
            cells[j * xv.len() + i].1 += 1;
        }
        ch.draw_series(
            (0..xv.len())
                .flat_map(|i| (0..yv.len()).map(move |j| (i, j)))
                .map(|(i, j)| {
                    let (sum, k) = cells[j * xv.len() + i];
                    let c = if k == 0 {
                        RGBColor(230, 230, 230)
                    } else {
                        viridis(frac(sum / k as f64))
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
        if xv.len() * yv.len() <= 144 {
            for i in 0..xv.len() {
                for j in 0..yv.len() {
                    let (sum, k) = cells[j * xv.len() + i];
                    if k == 0 {
                        continue;
                    }
                    let m = sum / k as f64;
                    let text = if plan.log {
                        format!("{:.1e}", 10f64.powf(m))
                    } else {
                        format!("{m:.2e}")
                    };
                    let ink = if frac(m) > 0.6 { BLACK } else { WHITE };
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
        }
    }
    // The colour bar.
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
    let label = |v: f64| {
        if plan.log {
            format!("1e{v:.1}")
        } else {
            format!("{v:.3e}")
        }
    };
    let font = ("sans-serif", 13).into_font();
    for k in 0..=4 {
        let f = k as f64 / 4.0;
        let y = bottom - ((bottom - top) as f64 * f) as i32;
        bar.draw(&Text::new(
            label(lo + f * (hi - lo)),
            (50, y - 6),
            font.clone(),
        ))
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

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }
}
