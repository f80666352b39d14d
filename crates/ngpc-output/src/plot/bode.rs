//! The loop's frequency response as one picture (`ngpc analyze --plot`): (a) Bode, the gain in
//! dB above the phase in degrees against log ω, the linear prediction L(jω) as one line per
//! controller and the measured points as markers (shape by plant, size by amplitude), the
//! crossovers and the classical margins marked on the 0 dB and −180° guide lines; (b) Nyquist,
//! Re/Im of L with its mirror for ω < 0, the unit circle, the critical point −1 and each
//! controller's disk-margin exclusion disk, once whole (far points clipped) and once zoomed
//! around −1.
//!
//! The loop is broken at the plant input with negative feedback: the closed loop's sensitivity
//! is S = (1 + L)⁻¹, python-control's convention for `margin(L)` and `disk_margins(L)`.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::{DrawResult, Format, colour, err, range_of};
use crate::OutputError;
use ngpc_sim::numbers::{decade_ticks, linear_ticks, sig_text};

/// A complex number of f64 (nalgebra's re-export of num-complex's `Complex<f64>`).
pub type Complex64 = num_complex::Complex<f64>;

/// One controller's loop: its linear prediction, what was measured, its margins.
#[derive(Clone, Debug)]
pub struct LoopCurve<'a> {
    /// The legend's name; one colour per controller, in the order given.
    pub controller: &'a str,
    /// (ω in rad/s, L(jω)): the linear prediction, drawn as lines (any order; sorted by ω).
    pub linear: &'a [(f64, Complex64)],
    /// The measured loop transfer, one marker each.
    pub measured: &'a [MeasuredPoint<'a>],
    /// The margins the picture marks.
    pub margins: Margins,
}

/// One measured value of the loop transfer.
#[derive(Clone, Copy, Debug)]
pub struct MeasuredPoint<'a> {
    /// The plant it was measured on (`engine` or `model`): the marker's shape.
    pub plant: &'a str,
    /// The injection's amplitude, in the unit given to [`frequency_pictures`]: the marker's
    /// size (larger for a larger amplitude).
    pub amplitude: f64,
    /// The injection's frequency, rad/s.
    pub omega_rad_s: f64,
    /// −u_controller / u_plant at the fundamental.
    pub l: Complex64,
}

/// The classical and disk margins of one loop; `None` where the margin is infinite (no
/// crossing: the picture shows ∞) or, for the disk margin, not known.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Margins {
    /// Gain margin, dB: −20·log10 |L| at the phase crossover.
    pub gain_margin_db: Option<f64>,
    /// Where the phase crosses −180°, rad/s.
    pub phase_crossover_rad_s: Option<f64>,
    /// Phase margin, degrees: 180° + ∠L at the gain crossover.
    pub phase_margin_deg: Option<f64>,
    /// Where |L| crosses 1 (0 dB), rad/s.
    pub gain_crossover_rad_s: Option<f64>,
    /// Symmetric (skew σ = 0) disk margin α, dimensionless: see [`disk_margin_region`].
    pub disk_margin: Option<f64>,
}

/// The picture's size in pixels, width × height.
pub const FREQUENCY_SIZE: (u32, u32) = (1600, 940);
/// The whole Nyquist view leaves out the points with |L| above this (dimensionless; default
/// 20, python-control's `max_curve_magnitude`); the lines towards them are cut at its edge.
pub const NYQUIST_MAX_ABS: f64 = 20.0;
/// The zoomed Nyquist view: at least this box around the critical point, ((Re from, to),
/// (Im from, to)), widened to the panel's aspect so that circles stay round.
const ZOOM_BOX: ((f64, f64), (f64, f64)) = ((-2.4, 1.1), (-1.5, 1.5));
/// Width of the legend column, in pixels.
const LEGEND_W: u32 = 300;
/// The smallest and largest marker radius, pixels (the smallest and the largest amplitude).
const MARKER_PX: (i32, i32) = (3, 8);

/// Draws the loops' Bode and Nyquist pictures to `path` (PNG or SVG by its extension),
/// written whole or not at all. `title` heads the picture; `amplitude_unit` is the unit of
/// the measured points' amplitudes (the legend's).
///
/// Refused: an extension other than `.png`/`.svg`, a folder, no curves. A file that
/// cannot be written fails naming it.
pub fn frequency_pictures(
    path: &Path,
    title: &str,
    amplitude_unit: &str,
    curves: &[LoopCurve],
) -> Result<(), OutputError> {
    let format = Format::of(path)?;
    let bytes = super::frequency_picture(title, amplitude_unit, curves, format)?;
    crate::atomic::write_file(path, &bytes)
}

/// The phase of each L in degrees, unwrapped along the slice (consecutive values differ by
/// at most 180°): the first in (−270°, 90°] (a lagging loop starts at −90° for an
/// integrator, −180° for a double one), a non-finite L as NaN (skipped by the unwrapping).
pub fn unwrap_phase_deg(l: &[Complex64]) -> Vec<f64> {
    let mut prev: Option<f64> = None;
    l.iter()
        .map(|z| {
            let raw = z.im.atan2(z.re).to_degrees();
            if !raw.is_finite() || !z.re.is_finite() || !z.im.is_finite() {
                return f64::NAN;
            }
            let p = match prev {
                Some(q) => nearest_branch(raw, q),
                None if raw > 90.0 => raw - 360.0,
                None => raw,
            };
            prev = Some(p);
            p
        })
        .collect()
}

/// `raw` shifted by a whole number of turns to lie within 180° of `reference`, degrees.
fn nearest_branch(raw: f64, reference: f64) -> f64 {
    raw + 360.0 * ((reference - raw) / 360.0).round()
}

/// Where L(jω) must not go for a symmetric disk margin α: the L plane's part outside the
/// margin's region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DiskRegion {
    /// α < 2: the closed disk of this centre (on the real axis) and radius.
    Disk {
        /// The centre's real part (the imaginary part is 0).
        centre: f64,
        /// The radius.
        radius: f64,
    },
    /// α = 2: the closed left half plane, Re L ≤ 0.
    LeftHalfPlane,
    /// α > 2: everything outside the open disk of this centre and radius (which holds +1).
    OutsideDisk {
        /// The centre's real part.
        centre: f64,
        /// The radius.
        radius: f64,
    },
}

/// The L values a loop of symmetric disk margin `alpha` keeps out of (None for α ≤ 0 or not
/// finite).
///
/// Seiler, Packard & Gahinet (2020), "An introduction to disk margins", skew σ = 0 (MATLAB's
/// `diskmargin`, python-control's `disk_margins(L, ω, skew=0)`): the loop stays stable for every
/// gain-and-phase factor f = (1 + δ/2)/(1 − δ/2), |δ| < α, and the largest such α is
/// α = 1 / max_ω |S − 1/2| with S = 1/(1 + L). Since S − 1/2 = (1 − L) / (2(1 + L)), the loop
/// has margin α exactly while every L(jω) keeps |1 − L| < (2/α)·|1 + L|; the set where
/// |1 − L| ≥ r·|1 + L|, r = 2/α, is bounded by an Apollonius circle about −1 and +1. On the
/// real axis it meets x = −(r + 1)/(r − 1) and x = −(r − 1)/(r + 1), that is
/// x = −(2 + α)/(2 − α) and x = −(2 − α)/(2 + α) (the points −1/f for the disk's real factors
/// f, its gain margins (2 − α)/(2 + α) and (2 + α)/(2 − α)). So for α < 2 the excluded set
/// is the disk of centre −(4 + α²)/(4 − α²) and radius 4α/(4 − α²); α = 2 (r = 1) makes it
/// the half plane Re L ≤ 0; α > 2 (r < 1, only when |L| does not fall off at high frequency)
/// turns it inside out: L must stay in the disk of centre (4 + α²)/(α² − 4) and radius
/// 4α/(α² − 4), around +1.
pub fn disk_margin_region(alpha: f64) -> Option<DiskRegion> {
    if !(alpha.is_finite() && alpha > 0.0) {
        return None;
    }
    let a2 = alpha * alpha;
    let d = 4.0 - a2;
    // α = 2 to rounding: the circle's radius would pass 10¹⁵.
    if d.abs() <= 1e-12 {
        return Some(DiskRegion::LeftHalfPlane);
    }
    let (centre, radius) = (-(4.0 + a2) / d, 4.0 * alpha / d.abs());
    Some(if d > 0.0 {
        DiskRegion::Disk { centre, radius }
    } else {
        DiskRegion::OutsideDisk { centre, radius }
    })
}

/// One point of a curve as drawn.
#[derive(Clone, Copy, Debug)]
struct Pt {
    /// log10 ω.
    lw: f64,
    db: f64,
    deg: f64,
    re: f64,
    im: f64,
}

/// A measured point as drawn: its plant's and amplitude's index.
#[derive(Clone, Copy, Debug)]
struct Marked {
    plant: usize,
    amplitude: usize,
    pt: Pt,
}

struct Loop<'a> {
    name: &'a str,
    linear: Vec<Pt>,
    measured: Vec<Marked>,
    margins: Margins,
}

/// Everything drawn, computed once.
pub(super) struct Figure<'a> {
    title: &'a str,
    amplitude_unit: &'a str,
    loops: Vec<Loop<'a>>,
    /// The plants, in first-appearance order.
    plants: Vec<&'a str>,
    /// The amplitudes, ascending, each once.
    amplitudes: Vec<f64>,
    /// log10 ω's range.
    lw: (f64, f64),
    db: (f64, f64),
    deg: (f64, f64),
}

/// The linear curve sorted by ω, the points of non-positive or non-finite ω or L left out,
/// its phase unwrapped along ω.
fn linear_points(linear: &[(f64, Complex64)]) -> Vec<Pt> {
    let mut v: Vec<(f64, Complex64)> = linear
        .iter()
        .copied()
        .filter(|(w, l)| *w > 0.0 && w.is_finite() && l.re.is_finite() && l.im.is_finite())
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let deg = unwrap_phase_deg(&v.iter().map(|p| p.1).collect::<Vec<_>>());
    v.iter()
        .zip(deg)
        .map(|(&(w, l), deg)| Pt {
            lw: w.log10(),
            db: 20.0 * l.norm().log10(),
            deg,
            re: l.re,
            im: l.im,
        })
        .collect()
}

/// The unwrapped linear phase at log10 ω `lw` (linear in log ω between points; the end
/// values beyond them), None without points.
fn phase_at(linear: &[Pt], lw: f64) -> Option<f64> {
    let k = linear.partition_point(|p| p.lw < lw);
    match (k.checked_sub(1).map(|i| linear[i]), linear.get(k)) {
        (Some(a), Some(b)) if b.lw > a.lw => {
            Some(a.deg + (b.deg - a.deg) * (lw - a.lw) / (b.lw - a.lw))
        }
        (_, Some(b)) => Some(b.deg),
        (Some(a), None) => Some(a.deg),
        (None, None) => None,
    }
}

impl<'a> Figure<'a> {
    pub(super) fn new(
        title: &'a str,
        amplitude_unit: &'a str,
        curves: &[LoopCurve<'a>],
    ) -> Result<Self, OutputError> {
        if curves.is_empty() {
            return Err(OutputError::Refused(
                "nothing to plot: no loop curves".into(),
            ));
        }
        let mut plants: Vec<&str> = Vec::new();
        let mut amplitudes: Vec<f64> = Vec::new();
        for p in curves.iter().flat_map(|c| c.measured) {
            if !plants.contains(&p.plant) {
                plants.push(p.plant);
            }
            amplitudes.push(p.amplitude);
        }
        amplitudes.sort_by(f64::total_cmp);
        amplitudes.dedup();
        let loops: Vec<Loop> = curves
            .iter()
            .map(|c| {
                let linear = linear_points(c.linear);
                let measured = measured_points(c.measured, &linear, &plants, &amplitudes);
                Loop {
                    name: c.controller,
                    linear,
                    measured,
                    margins: c.margins,
                }
            })
            .collect();
        let mut fig = Figure {
            title,
            amplitude_unit,
            loops,
            plants,
            amplitudes,
            lw: (0.0, 0.0),
            db: (0.0, 0.0),
            deg: (0.0, 0.0),
        };
        fig.ranges();
        Ok(fig)
    }

    /// Every point drawn, linear and measured.
    fn points(&self) -> impl Iterator<Item = &Pt> {
        self.loops
            .iter()
            .flat_map(|l| l.linear.iter().chain(l.measured.iter().map(|m| &m.pt)))
    }

    /// The Bode axes' ranges: every point, the crossovers, 0 dB and −180°.
    fn ranges(&mut self) {
        let mut lw: Vec<f64> = self.points().map(|p| p.lw).collect();
        let mut db: Vec<f64> = self.points().map(|p| p.db).collect();
        let mut deg: Vec<f64> = self.points().map(|p| p.deg).collect();
        for l in &self.loops {
            let m = &l.margins;
            for w in [m.gain_crossover_rad_s, m.phase_crossover_rad_s]
                .into_iter()
                .flatten()
            {
                if w > 0.0 {
                    lw.push(w.log10());
                }
            }
            db.extend(m.gain_margin_db.map(|g| -g));
        }
        db.push(0.0);
        deg.push(-180.0);
        let (lo, hi) = finite_span(&lw).unwrap_or((-1.0, 1.0));
        // A decade at least, and a little room beyond the first and last point.
        let pad = (0.5 - 0.5 * (hi - lo)).max(0.0) + 0.04 * (hi - lo).max(1.0);
        self.lw = (lo - pad, hi + pad);
        self.db = range_of(db.iter());
        self.deg = range_of(deg.iter());
    }
}

/// The measured points as drawn: each phase on the turn nearest the linear prediction's at
/// its ω (or in (−270°, 90°] without one), points of non-positive ω or non-finite L left out.
fn measured_points(
    measured: &[MeasuredPoint],
    linear: &[Pt],
    plants: &[&str],
    amplitudes: &[f64],
) -> Vec<Marked> {
    let mut out: Vec<Marked> = measured
        .iter()
        .filter(|p| {
            p.omega_rad_s > 0.0
                && p.omega_rad_s.is_finite()
                && p.l.re.is_finite()
                && p.l.im.is_finite()
        })
        .map(|p| {
            let lw = p.omega_rad_s.log10();
            let raw = p.l.im.atan2(p.l.re).to_degrees();
            Marked {
                plant: plants.iter().position(|q| *q == p.plant).unwrap_or(0),
                amplitude: amplitudes
                    .iter()
                    .position(|a| a.total_cmp(&p.amplitude).is_eq())
                    .unwrap_or(0),
                pt: Pt {
                    lw,
                    db: 20.0 * p.l.norm().log10(),
                    deg: nearest_branch(raw, phase_at(linear, lw).unwrap_or(-90.0)),
                    re: p.l.re,
                    im: p.l.im,
                },
            }
        })
        .collect();
    // The largest markers first: a smaller one at the same place stays visible on top.
    out.sort_by_key(|m| std::cmp::Reverse(m.amplitude));
    out
}

/// The smallest and largest finite value, None without one.
fn finite_span(v: &[f64]) -> Option<(f64, f64)> {
    let mut it = v.iter().copied().filter(|x| x.is_finite());
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), x| (lo.min(x), hi.max(x))))
}

/// A linear axis whose ticks are given: labelled (with a bold mesh line) and light lines.
#[derive(Clone)]
struct Axis {
    coord: RangedCoordf64,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl Axis {
    fn new(range: (f64, f64), bold: Vec<f64>, light: Vec<f64>) -> Self {
        Axis {
            coord: (range.0..range.1).into(),
            bold,
            light,
        }
    }
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.coord.map(v, limit)
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.coord.range()
    }
}

type BodeChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Axis, Axis>>;
type PlaneChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The whole picture: the title, Bode on the left, Nyquist in the middle, the legend.
pub(super) fn draw_frequency<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = root.dim_in_pixel();
    let root = root.titled(fig.title, ("sans-serif", 24)).map_err(err)?;
    let (plots, legend) = root.split_horizontally(w.saturating_sub(LEGEND_W));
    let (bode, nyquist) = plots.split_horizontally((w.saturating_sub(LEGEND_W)) * 54 / 100);
    let (gain, phase) = bode.split_vertically(bode.dim_in_pixel().1 / 2);
    let (whole, zoom) = nyquist.split_vertically(nyquist.dim_in_pixel().1 / 2);
    draw_gain(&gain, fig)?;
    draw_phase(&phase, fig)?;
    let whole_box = whole_view(fig);
    draw_nyquist(
        &whole,
        fig,
        &format!("(b) Nyquist: L(jω), |L| ≤ {}", sig_text(NYQUIST_MAX_ABS, 3)),
        whole_box,
    )?;
    draw_nyquist(&zoom, fig, "Nyquist around the critical point −1", ZOOM_BOX)?;
    draw_frequency_legend(&legend, fig)
}

/// A Bode panel: log ω across, `y` with its ticks up; the ω axis labelled on the lower one.
fn bode_panel<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    fig: &Figure,
    caption: &str,
    y_desc: &str,
    y: (f64, f64),
    y_ticks: Vec<f64>,
    last: bool,
) -> Result<BodeChart<'a, DB>, String> {
    let (bold, light) = decade_ticks(fig.lw);
    let mut ch = ChartBuilder::on(area)
        .margin(8)
        .margin_right(20)
        .x_label_area_size(if last { 45 } else { 28 })
        .y_label_area_size(62)
        .caption(caption, ("sans-serif", 17))
        .build_cartesian_2d(
            Axis::new(fig.lw, bold, light),
            Axis::new(y, y_ticks, Vec::new()),
        )
        .map_err(err)?;
    let omega = |v: &f64| sig_text(10f64.powf(*v), 2);
    let mut mesh = ch.configure_mesh();
    mesh.y_desc(y_desc)
        .x_label_formatter(&omega)
        .y_label_formatter(&|v| sig_text(*v, 4))
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(238, 238, 238));
    if last {
        mesh.x_desc("frequency ω [rad/s] (log scale)");
    }
    mesh.draw().map_err(err)?;
    Ok(ch)
}

/// A dashed black guide line across a Bode panel at `y`.
fn guide<DB: DrawingBackend>(ch: &mut BodeChart<DB>, lw: (f64, f64), y: f64) -> DrawResult {
    ch.draw_series(DashedLineSeries::new(
        [(lw.0, y), (lw.1, y)],
        7,
        5,
        BLACK.mix(0.7).stroke_width(1),
    ))
    .map_err(err)?;
    Ok(())
}

/// The marker of plant `shape` (filled circle, filled triangle, cross, ring) at `at`, on a
/// white halo: a marker over another of its colour (the other plant's, at the same ω) shows.
fn marker<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    shape: usize,
    at: CT::From,
    size: i32,
    c: RGBColor,
) -> DrawResult
where
    CT::From: Clone,
{
    let halo = WHITE.filled();
    let r = match shape % 4 {
        0 => area
            .draw(&Circle::new(at.clone(), size + 1, halo))
            .and_then(|()| area.draw(&Circle::new(at, size, c.filled()))),
        1 => area
            .draw(&TriangleMarker::new(at.clone(), size + 3, halo))
            .and_then(|()| area.draw(&TriangleMarker::new(at, size + 1, c.filled()))),
        2 => area
            .draw(&Cross::new(at.clone(), size, WHITE.stroke_width(4)))
            .and_then(|()| area.draw(&Cross::new(at, size, c.stroke_width(2)))),
        _ => area
            .draw(&Circle::new(at.clone(), size, WHITE.stroke_width(4)))
            .and_then(|()| area.draw(&Circle::new(at, size, c.stroke_width(2)))),
    };
    r.map_err(err)
}

/// A measured point's marker radius: larger for a larger amplitude.
fn marker_size(fig: &Figure, amplitude: usize) -> i32 {
    let n = fig.amplitudes.len();
    if n < 2 {
        return (MARKER_PX.0 + MARKER_PX.1) / 2;
    }
    MARKER_PX.0 + ((MARKER_PX.1 - MARKER_PX.0) as usize * amplitude / (n - 1)) as i32
}

/// (a) The gain: the lines, the measured points, 0 dB, each gain crossover's dot and each gain
/// margin as a bar from 0 dB down to the gain at the phase crossover.
fn draw_gain<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &Figure) -> DrawResult {
    let mut ch = bode_panel(
        area,
        fig,
        "(a) Bode: gain |L(jω)| (lines: linear; markers: measured)",
        "gain [dB]",
        fig.db,
        linear_ticks(fig.db, &[5.0, 10.0, 20.0, 40.0, 50.0, 100.0]),
        false,
    )?;
    guide(&mut ch, fig.lw, 0.0)?;
    // Every loop's markers under every line: the measured points never hide a linear curve.
    for (i, l) in fig.loops.iter().enumerate() {
        for m in &l.measured {
            let s = marker_size(fig, m.amplitude);
            marker(
                ch.plotting_area(),
                m.plant,
                (m.pt.lw, m.pt.db),
                s,
                colour(i),
            )?;
        }
    }
    for (i, l) in fig.loops.iter().enumerate() {
        let c = colour(i);
        line_on_halo(&mut ch, l.linear.iter().map(|p| (p.lw, p.db)), c)?;
        let m = &l.margins;
        if let (Some(gm), Some(w)) = (m.gain_margin_db, m.phase_crossover_rad_s) {
            margin_bar(&mut ch, w.log10(), 0.0, -gm, c)?;
        }
        if let Some(w) = m.gain_crossover_rad_s.filter(|w| *w > 0.0) {
            ch.plotting_area()
                .draw(&Circle::new((w.log10(), 0.0), 5, c.stroke_width(2)))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// (a) The phase: the lines, the measured points, −180° (each turn of it in range), each
/// phase crossover's dot and each phase margin as a bar from −180° up to the phase at the
/// gain crossover.
fn draw_phase<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &Figure) -> DrawResult {
    let mut ch = bode_panel(
        area,
        fig,
        "phase ∠L(jω), unwrapped along ω",
        "phase [deg]",
        fig.deg,
        linear_ticks(
            fig.deg,
            &[15.0, 30.0, 45.0, 90.0, 180.0, 360.0, 720.0, 1440.0],
        ),
        true,
    )?;
    let first = ((fig.deg.0 + 180.0) / 360.0).ceil() as i64;
    let last = ((fig.deg.1 + 180.0) / 360.0).floor() as i64;
    for k in first..=last {
        guide(&mut ch, fig.lw, -180.0 + 360.0 * k as f64)?;
    }
    for (i, l) in fig.loops.iter().enumerate() {
        for m in &l.measured {
            let s = marker_size(fig, m.amplitude);
            marker(
                ch.plotting_area(),
                m.plant,
                (m.pt.lw, m.pt.deg),
                s,
                colour(i),
            )?;
        }
    }
    for (i, l) in fig.loops.iter().enumerate() {
        let c = colour(i);
        line_on_halo(&mut ch, l.linear.iter().map(|p| (p.lw, p.deg)), c)?;
        // The −180° turn nearest the curve where the margin is read.
        let turn = |lw: f64| {
            let p = phase_at(&l.linear, lw).unwrap_or(-180.0);
            -180.0 + 360.0 * ((p + 180.0) / 360.0).round()
        };
        let m = &l.margins;
        if let (Some(pm), Some(w)) = (m.phase_margin_deg, m.gain_crossover_rad_s) {
            let lw = w.log10();
            margin_bar(&mut ch, lw, turn(lw), turn(lw) + pm, c)?;
        }
        if let Some(w) = m.phase_crossover_rad_s.filter(|w| *w > 0.0) {
            let lw = w.log10();
            ch.plotting_area()
                .draw(&Circle::new((lw, turn(lw)), 5, c.stroke_width(2)))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// A linear curve drawn over the markers: a white halo, then the line, so that it reads where
/// markers of its own colour lie under it.
fn line_on_halo<DB: DrawingBackend>(
    ch: &mut BodeChart<DB>,
    points: impl Iterator<Item = (f64, f64)> + Clone,
    c: RGBColor,
) -> DrawResult {
    ch.draw_series(LineSeries::new(points.clone(), WHITE.stroke_width(4)))
        .map_err(err)?;
    ch.draw_series(LineSeries::new(points, c.stroke_width(2)))
        .map_err(err)?;
    Ok(())
}

/// A margin: a bar at log10 ω `lw` from `from` to `to`, with a tick across each end.
fn margin_bar<DB: DrawingBackend>(
    ch: &mut BodeChart<DB>,
    lw: f64,
    from: f64,
    to: f64,
    c: RGBColor,
) -> DrawResult {
    if !(lw.is_finite() && from.is_finite() && to.is_finite()) {
        return Ok(());
    }
    ch.draw_series(LineSeries::new([(lw, from), (lw, to)], c.stroke_width(3)))
        .map_err(err)?;
    let dx = 0.012 * (ch.x_range().end - ch.x_range().start);
    for y in [from, to] {
        ch.draw_series(LineSeries::new(
            [(lw - dx, y), (lw + dx, y)],
            c.stroke_width(2),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The whole Nyquist view's box: every point (and its mirror) with |L| ≤ [`NYQUIST_MAX_ABS`],
/// the unit circle, a little room.
fn whole_view(fig: &Figure) -> ((f64, f64), (f64, f64)) {
    let near: Vec<&Pt> = fig
        .points()
        .filter(|p| p.re.hypot(p.im) <= NYQUIST_MAX_ABS)
        .collect();
    let mut re: Vec<f64> = near.iter().map(|p| p.re).collect();
    let mut im: Vec<f64> = near.iter().flat_map(|p| [p.im, -p.im]).collect();
    re.extend([-1.2, 1.2]);
    im.extend([-1.2, 1.2]);
    (range_of(re.iter()), range_of(im.iter()))
}

/// `want` widened about its centre to the aspect of a `px` pixel plot: one unit of Re is as
/// many pixels as one of Im.
fn equal_aspect(want: ((f64, f64), (f64, f64)), px: (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let ((x0, x1), (y0, y1)) = want;
    let (w, h) = (f64::from(px.0.max(1)), f64::from(px.1.max(1)));
    let per_px = ((x1 - x0) / w).max((y1 - y0) / h);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (hx, hy) = (0.5 * per_px * w, 0.5 * per_px * h);
    ((cx - hx, cx + hx), (cy - hy, cy + hy))
}

/// A Nyquist plane on `area` (its caption already drawn) showing at least `want`, circles
/// round.
fn plane<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    want: ((f64, f64), (f64, f64)),
) -> Result<PlaneChart<'a, DB>, String> {
    let build = |x: (f64, f64), y: (f64, f64)| {
        ChartBuilder::on(area)
            .margin(8)
            .margin_right(20)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)
            .map_err(err)
    };
    // The plot's size in pixels is known once built: a first build draws nothing.
    let px = build((0.0, 1.0), (0.0, 1.0))?
        .plotting_area()
        .dim_in_pixel();
    let (x, y) = equal_aspect(want, px);
    let mut ch = build(x, y)?;
    ch.configure_mesh()
        .x_desc("Re L")
        .y_desc("Im L")
        .x_label_formatter(&|v| sig_text(*v, 3))
        .y_label_formatter(&|v| sig_text(*v, 3))
        .label_style(("sans-serif", 13))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(err)?;
    Ok(ch)
}

/// Points of the L plane, (Re, Im).
type Path2 = Vec<(f64, f64)>;

/// A view's rectangle: (x0, x1, y0, y1).
#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Rect {
    fn of<DB: DrawingBackend>(ch: &PlaneChart<DB>) -> Self {
        let (x, y) = (ch.x_range(), ch.y_range());
        Rect {
            x0: x.start,
            x1: x.end,
            y0: y.start,
            y1: y.end,
        }
    }
    fn holds(&self, p: (f64, f64)) -> bool {
        p.0 >= self.x0 && p.0 <= self.x1 && p.1 >= self.y0 && p.1 <= self.y1
    }
}

/// The part of segment a→b inside `r` (Liang–Barsky), None when none is.
fn clip_segment(a: (f64, f64), b: (f64, f64), r: Rect) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - r.x0),
        (dx, r.x1 - a.0),
        (-dy, a.1 - r.y0),
        (dy, r.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

/// A polyline cut to `r`: the pieces inside, each a polyline.
fn clip_polyline(pts: &[(f64, f64)], r: Rect) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in pts.windows(2) {
        match clip_segment(w[0], w[1], r) {
            Some((a, b)) => {
                if cur.last() != Some(&a) {
                    if cur.len() > 1 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur = vec![a];
                }
                cur.push(b);
                if b != w[1] {
                    out.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    if out.is_empty() && pts.len() == 1 && r.holds(pts[0]) {
        out.push(pts.to_vec());
    }
    out
}

/// A convex polygon cut to `r` (Sutherland–Hodgman: against each edge in turn).
fn clip_polygon(poly: &[(f64, f64)], r: Rect) -> Vec<(f64, f64)> {
    // Each edge keeps the side where its signed distance is ≥ 0.
    let sides: [&dyn Fn((f64, f64)) -> f64; 4] =
        [&|p| p.0 - r.x0, &|p| r.x1 - p.0, &|p| p.1 - r.y0, &|p| {
            r.y1 - p.1
        }];
    let mut v = poly.to_vec();
    for s in sides {
        let input = std::mem::take(&mut v);
        let n = input.len();
        for k in 0..n {
            let (a, b) = (input[(k + n - 1) % n], input[k]);
            let (sa, sb) = (s(a), s(b));
            let cross = || {
                let t = sa / (sa - sb);
                (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
            };
            if sb >= 0.0 {
                if sa < 0.0 {
                    v.push(cross());
                }
                v.push(b);
            } else if sa >= 0.0 {
                v.push(cross());
            }
        }
    }
    v
}

/// A circle as a closed polygon of 240 points.
fn circle(centre: (f64, f64), radius: f64) -> Vec<(f64, f64)> {
    (0..=240)
        .map(|k| {
            let t = std::f64::consts::TAU * f64::from(k) / 240.0;
            (centre.0 + radius * t.cos(), centre.1 + radius * t.sin())
        })
        .collect()
}

/// A polyline drawn cut to the view.
fn clipped_line<DB: DrawingBackend>(
    ch: &mut PlaneChart<DB>,
    pts: &[(f64, f64)],
    style: ShapeStyle,
    dashed: bool,
) -> DrawResult {
    let r = Rect::of(ch);
    for piece in clip_polyline(pts, r) {
        if dashed {
            ch.draw_series(DashedLineSeries::new(piece, 6, 4, style))
                .map_err(err)?;
        } else {
            ch.draw_series(LineSeries::new(piece, style)).map_err(err)?;
        }
    }
    Ok(())
}

/// A controller's disk-margin exclusion region, shaded in its colour (`shade`: the fill's
/// opacity) with a dashed edge.
fn exclusion<DB: DrawingBackend>(
    ch: &mut PlaneChart<DB>,
    alpha: f64,
    c: RGBColor,
    shade: f64,
) -> DrawResult {
    let r = Rect::of(ch);
    let (fill, edge): (Path2, Path2) = match disk_margin_region(alpha) {
        None => return Ok(()),
        Some(DiskRegion::Disk { centre, radius }) => {
            let e = circle((centre, 0.0), radius);
            (clip_polygon(&e, r), e)
        }
        Some(DiskRegion::LeftHalfPlane) => {
            let (lo, hi) = (r.y0 - 1.0, r.y1 + 1.0);
            let half = [(r.x0 - 1.0, lo), (0.0, lo), (0.0, hi), (r.x0 - 1.0, hi)];
            (clip_polygon(&half, r), vec![(0.0, lo), (0.0, hi)])
        }
        // Inside out: only the edge (L stays within it).
        Some(DiskRegion::OutsideDisk { centre, radius }) => {
            (Vec::new(), circle((centre, 0.0), radius))
        }
    };
    if fill.len() > 2 {
        ch.draw_series(std::iter::once(Polygon::new(fill, c.mix(shade).filled())))
            .map_err(err)?;
    }
    clipped_line(ch, &edge, c.mix(0.8).stroke_width(1), true)
}

/// (b) A Nyquist plane: the exclusion disks, the axes, the unit circle, each loop and its
/// mirror (dashed), the measured points, the critical point.
fn draw_nyquist<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    caption: &str,
    want: ((f64, f64), (f64, f64)),
) -> DrawResult {
    let area = area.titled(caption, ("sans-serif", 17)).map_err(err)?;
    let mut ch = plane(&area, want)?;
    let r = Rect::of(&ch);
    // Every disk holds −1, so the shades add up: fainter each for more controllers, the part
    // that all of them exclude darkest.
    let shade = (0.16 / fig.loops.len() as f64).clamp(0.03, 0.10);
    for (i, l) in fig.loops.iter().enumerate() {
        if let Some(a) = l.margins.disk_margin {
            exclusion(&mut ch, a, colour(i), shade)?;
        }
    }
    let grey = RGBColor(150, 150, 150);
    clipped_line(
        &mut ch,
        &[(r.x0, 0.0), (r.x1, 0.0)],
        grey.stroke_width(1),
        false,
    )?;
    clipped_line(
        &mut ch,
        &[(0.0, r.y0), (0.0, r.y1)],
        grey.stroke_width(1),
        false,
    )?;
    let unit = RGBColor(90, 90, 90);
    clipped_line(
        &mut ch,
        &circle((0.0, 0.0), 1.0),
        unit.stroke_width(1),
        false,
    )?;
    // Labelled where it is large enough to hold its label clear of the curves near 0.
    let label = (0.5_f64.sqrt(), 0.5_f64.sqrt());
    let px_per_unit = {
        let (a, b) = (ch.backend_coord(&(0.0, 0.0)), ch.backend_coord(&(1.0, 0.0)));
        b.0 - a.0
    };
    if r.holds(label) && px_per_unit >= 60 {
        ch.plotting_area()
            .draw(&Text::new(
                "|L| = 1",
                label,
                ("sans-serif", 13).into_font().color(&unit),
            ))
            .map_err(err)?;
    }
    for (i, l) in fig.loops.iter().enumerate() {
        let c = colour(i);
        let pts: Vec<(f64, f64)> = l.linear.iter().map(|p| (p.re, p.im)).collect();
        let mirror: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, -p.1)).collect();
        clipped_line(&mut ch, &mirror, c.mix(0.35).stroke_width(1), true)?;
        clipped_line(&mut ch, &pts, c.stroke_width(2), false)?;
        for m in l.measured.iter().filter(|m| r.holds((m.pt.re, m.pt.im))) {
            let s = marker_size(fig, m.amplitude);
            marker(ch.plotting_area(), m.plant, (m.pt.re, m.pt.im), s, c)?;
        }
    }
    if r.holds((-1.0, 0.0)) {
        let a = ch.plotting_area();
        a.draw(&Cross::new((-1.0, 0.0), 6, RED.stroke_width(3)))
            .map_err(err)?;
        a.draw(
            &(EmptyElement::at((-1.0, 0.0))
                + Text::new("−1", (-22, 6), ("sans-serif", 15).into_font().color(&RED))),
        )
        .map_err(err)?;
    }
    Ok(())
}

/// `text` cut (with "…") to fit `max_px` pixels in `font` on `area`.
fn fit<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    font: &TextStyle,
    max_px: u32,
) -> String {
    let width = |s: &str| area.estimate_text_size(s, font).map_or(0, |d| d.0);
    if width(text) <= max_px {
        return text.to_owned();
    }
    let mut chars: Vec<char> = text.chars().collect();
    while !chars.is_empty() {
        chars.pop();
        let s: String = chars.iter().collect::<String>() + "…";
        if width(&s) <= max_px {
            return s;
        }
    }
    "…".into()
}

/// A margin's text: its value and where, ∞ without a crossing.
fn margin_text(name: &str, value: Option<f64>, unit: &str, at: Option<f64>) -> String {
    match (value, at) {
        (Some(v), Some(w)) => format!(
            "{name} {}{unit} at {} rad/s",
            sig_text(v, 3),
            sig_text(w, 3)
        ),
        (Some(v), None) => format!("{name} {}{unit}", sig_text(v, 3)),
        (None, _) => format!("{name} ∞ (no crossing)"),
    }
}

/// The legend column: each controller with its margins, the markers' plants and amplitudes,
/// what the Nyquist planes' lines and shades are.
fn draw_frequency_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
) -> DrawResult {
    let font = TextStyle::from(("sans-serif", 15).into_font());
    let small = TextStyle::from(("sans-serif", 13).into_font());
    let w = area.dim_in_pixel().0;
    // Each line cut to the column, 10 pixels short of its right edge.
    let text = |s: &str, x: i32, y: i32, f: &TextStyle| {
        let room = w.saturating_sub(x.max(0) as u32 + 10);
        area.draw(&Text::new(fit(area, s, f, room), (x, y), f.clone()))
            .map_err(err)
    };
    let mut y = 40;
    text("controllers (linear L: lines)", 10, y, &font)?;
    y += 26;
    for (i, l) in fig.loops.iter().enumerate() {
        let c = colour(i);
        area.draw(&PathElement::new(
            vec![(10, y + 8), (40, y + 8)],
            c.stroke_width(3),
        ))
        .map_err(err)?;
        text(l.name, 48, y, &font)?;
        y += 20;
        let m = &l.margins;
        let gm = margin_text("GM", m.gain_margin_db, " dB", m.phase_crossover_rad_s);
        let pm = margin_text("PM", m.phase_margin_deg, "°", m.gain_crossover_rad_s);
        let dm = match m.disk_margin {
            Some(a) => format!("disk margin α {}", sig_text(a, 3)),
            None => "disk margin: none given".to_owned(),
        };
        for s in [gm, pm, dm] {
            text(&s, 48, y, &small)?;
            y += 17;
        }
        y += 8;
    }
    y += 6;
    if !fig.plants.is_empty() {
        y = measured_legend(area, fig, y, &text)?;
    }
    let ink = RGBColor(90, 90, 90);
    area.draw(&PathElement::new(
        vec![(10, y + 8), (40, y + 8)],
        ink.stroke_width(1),
    ))
    .map_err(err)?;
    text("unit circle |L| = 1", 48, y, &small)?;
    y += 20;
    area.draw(&Cross::new((25, y + 8), 6, RED.stroke_width(3)))
        .map_err(err)?;
    text("critical point −1", 48, y, &small)?;
    y += 20;
    for note in [
        "Bode: ○ crossover; bar: gain or phase margin",
        "Nyquist: dashed, ω < 0 (the mirror)",
        "shaded: disk-margin exclusion disk",
        "(L must stay out of its controller's)",
    ] {
        text(note, 10, y, &small)?;
        y += 18;
    }
    Ok(())
}

type LegendText<'t> = dyn Fn(&str, i32, i32, &TextStyle) -> DrawResult + 't;

/// The measured points' part of the legend from `y` on: a marker per plant, a size per
/// amplitude (at most six listed). Returns the next free `y`.
fn measured_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    mut y: i32,
    text: &LegendText,
) -> Result<i32, String> {
    let font = TextStyle::from(("sans-serif", 15).into_font());
    let small = TextStyle::from(("sans-serif", 13).into_font());
    let ink = RGBColor(60, 60, 60);
    text("measured (markers)", 10, y, &font)?;
    y += 24;
    for (p, name) in fig.plants.iter().enumerate() {
        marker(area, p, (25, y + 8), 5, ink)?;
        text(&format!("plant: {name}"), 48, y, &small)?;
        y += 20;
    }
    let n = fig.amplitudes.len();
    let shown: Vec<usize> = if n <= 6 {
        (0..n).collect()
    } else {
        vec![0, 1, 2, n - 3, n - 2, n - 1]
    };
    for (k, &a) in shown.iter().enumerate() {
        if n > 6 && k == 3 {
            text("…", 48, y - 4, &small)?;
            y += 14;
        }
        area.draw(&Circle::new((25, y + 8), marker_size(fig, a), ink.filled()))
            .map_err(err)?;
        let unit = fig.amplitude_unit;
        text(
            &format!("amplitude {} {unit}", sig_text(fig.amplitudes[a], 3)),
            48,
            y,
            &small,
        )?;
        y += 20;
    }
    Ok(y + 10)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    #[test]
    fn the_phase_of_a_delayed_integrator_unwraps_to_its_closed_form() {
        // L(jω) = e^{−jωτ}/(jω): ∠L = −90° − ωτ (in degrees), through many turns.
        let tau = 0.7;
        let w: Vec<f64> = (0..400).map(|k| 0.05 * 1.02f64.powi(k)).collect();
        let l: Vec<Complex64> = w
            .iter()
            .map(|&w| c(0.0, -w * tau).exp() / c(0.0, w))
            .collect();
        let p = unwrap_phase_deg(&l);
        for (w, p) in w.iter().zip(&p) {
            let want = -90.0 - (w * tau).to_degrees();
            assert!((p - want).abs() < 1e-9, "ω {w}: {p} against {want}");
        }
        assert!(*p.last().unwrap() < -5_000.0, "many turns down");
    }

    #[test]
    fn the_first_phase_is_taken_in_minus_270_to_90_degrees() {
        // A double integrator with a lag starts just past −180° (atan2 says +179°).
        let p = unwrap_phase_deg(&[c(-1.0, 0.02), c(-1.0, 0.05)]);
        assert!(p[0] < -180.0 && p[0] > -182.0, "{p:?}");
        // A leading type-0 loop starts a little above 0°.
        let p = unwrap_phase_deg(&[c(1.0, 0.1)]);
        assert!(p[0] > 0.0 && p[0] < 10.0, "{p:?}");
        // A non-finite L is NaN and does not break the unwrapping.
        let p = unwrap_phase_deg(&[c(0.0, -1.0), c(f64::NAN, 0.0), c(-1.0, -0.01)]);
        assert!(p[1].is_nan());
        assert!((p[2] - (-180.0 + 0.57295)).abs() < 1e-3, "{p:?}");
    }

    /// |S − 1/2| = |(1 − L) / (2(1 + L))|: 1/α on the exclusion region's edge.
    fn s_minus_half(l: Complex64) -> f64 {
        ((c(1.0, 0.0) - l) / (c(2.0, 0.0) * (c(1.0, 0.0) + l))).norm()
    }

    #[test]
    fn the_exclusion_disk_s_edge_is_where_the_sensitivity_reaches_the_margin() {
        for alpha in [0.1, 0.5, 1.0, 1.5, 1.9, 2.5, 4.0] {
            let (centre, radius) = match disk_margin_region(alpha).unwrap() {
                DiskRegion::Disk { centre, radius } => {
                    assert!(alpha < 2.0);
                    (centre, radius)
                }
                DiskRegion::OutsideDisk { centre, radius } => {
                    assert!(alpha > 2.0);
                    (centre, radius)
                }
                DiskRegion::LeftHalfPlane => unreachable!(),
            };
            for k in 0..36 {
                let t = f64::from(k) * 10f64.to_radians();
                let l = c(centre + radius * t.cos(), radius * t.sin());
                let got = s_minus_half(l);
                assert!(
                    (got * alpha - 1.0).abs() < 1e-9,
                    "α {alpha}, θ {k}0°: |S − 1/2| = {got}"
                );
            }
            // The real-axis ends: −1/γ for the disk's gain margins (2 ∓ α)/(2 ± α).
            let ends = [centre - radius, centre + radius];
            let mut want = [
                -(2.0 + alpha) / (2.0 - alpha),
                -(2.0 - alpha) / (2.0 + alpha),
            ];
            want.sort_by(f64::total_cmp);
            for (e, w) in ends.iter().zip(want) {
                assert!(
                    (e - w).abs() < 1e-9 * w.abs().max(1.0),
                    "α {alpha}: {e} vs {w}"
                );
            }
            // Outside the disk (α < 2): a loop value of a larger margin than α.
            if alpha < 2.0 {
                assert!(1.0 / s_minus_half(c(0.3, 0.0)) > alpha);
                assert!(
                    1.0 / s_minus_half(c(centre, 0.0)) < alpha,
                    "its centre is in"
                );
            }
        }
        // The disk margin's phase margin, 2·atan(α/2): where the edge crosses the unit circle.
        let alpha: f64 = 0.8;
        let phi = 2.0 * (alpha / 2.0).atan();
        let DiskRegion::Disk { centre, radius } = disk_margin_region(alpha).unwrap() else {
            unreachable!()
        };
        let on_circle = c(-phi.cos(), phi.sin());
        assert!(((on_circle - c(centre, 0.0)).norm() - radius).abs() < 1e-12);
        // α = 2 is a half plane, bounded by the imaginary axis (|S − 1/2| = 1/2 on it, the
        // integrator's loop); nonsense is none.
        assert!(matches!(
            disk_margin_region(2.0),
            Some(DiskRegion::LeftHalfPlane)
        ));
        assert!((s_minus_half(c(0.0, 3.0)) - 0.5).abs() < 1e-12);
        assert_eq!(disk_margin_region(0.0), None);
        assert_eq!(disk_margin_region(f64::NAN), None);
    }

    #[test]
    fn clipping_keeps_the_parts_inside_and_cuts_at_the_edge() {
        let r = Rect {
            x0: -1.0,
            x1: 1.0,
            y0: -1.0,
            y1: 1.0,
        };
        // In, out, in again: two pieces, cut exactly at x = 1.
        let pieces = clip_polyline(&[(0.0, 0.0), (2.0, 0.0), (0.0, 0.5), (0.0, 0.9)], r);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        assert_eq!(pieces[0], vec![(0.0, 0.0), (1.0, 0.0)]);
        assert_eq!(pieces[1].first().unwrap().0, 1.0);
        assert_eq!(*pieces[1].last().unwrap(), (0.0, 0.9));
        // Wholly outside: nothing.
        assert!(clip_polyline(&[(2.0, 2.0), (3.0, 2.0)], r).is_empty());
        // A square bigger than the view is the view.
        let sq = clip_polygon(&[(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)], r);
        let area: f64 = (0..sq.len())
            .map(|k| {
                let (a, b) = (sq[k], sq[(k + 1) % sq.len()]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum::<f64>()
            / 2.0;
        assert!((area - 4.0).abs() < 1e-12, "{sq:?}");
    }
}
