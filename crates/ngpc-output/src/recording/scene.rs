//! What a recording shows of a run: every signal it has as a time series (runs of equal values
//! thinned to their ends), and the 3D scene (the rail, the carriage on its lane, the spring)
//! at a fixed frame rate.

use rerun::RecordingStream;

use crate::RunDesc;
use ngpc_scenario::Scenario;
use ngpc_sim::naming::Naming;
use ngpc_sim::signals::{RunInfo, Shade, Signal};

/// The timeline all samples live on.
pub const TIMELINE: &str = "sim_time";

/// The 3D scene's frame period in simulated s (0.01: 100 frames per simulated second; the
/// series keep every tick). Measured: 50 frames instead saves < 1 % of the file and no time.
pub const FRAME_PERIOD_S: f64 = 0.01;

/// The entity path of a signal of a run, as `naming` names it (`None` for the time, which is
/// the timeline).
pub fn entity_path(run: &RunDesc, s: Signal, naming: &Naming) -> Option<String> {
    naming
        .entity(s)
        .map(|suf| format!("{}/{}/{}", run.plant.name(), run.label, suf))
}

/// The colour of run number `i`: its colour in the pictures too.
fn color(i: usize) -> rerun::Color {
    let [r, g, b] = crate::style::run_colour(i);
    rerun::Color::from_rgb(r, g, b)
}

/// The run's colour, shaded by the signal's role (its [`Shade`] in the table) so that a plot
/// of one run's signals stays readable: the reference grey, truths darker, commanded and
/// friction lighter.
fn shade(c: rerun::Color, s: Signal) -> rerun::Color {
    let [r, g, b, _] = c.to_array();
    let (target, f) = match s.def().shade {
        Shade::Grey => return rerun::Color::from_rgb(150, 150, 150),
        Shade::Dark => (0, 0.45),
        Shade::Light => (255, 0.45),
        Shade::Plain => return c,
    };
    let m = |ch: u8| (ch as f32 * (1.0 - f) + target as f32 * f).round() as u8;
    rerun::Color::from_rgb(m(r), m(g), m(b))
}

/// Shapes drawn as their bounding boxes, placed by their origins (rotations not drawn).
fn boxes(shapes: &[ngpc_sim::plant::urdf::ShapeSpec]) -> rerun::Boxes3D {
    let f = |v: [f64; 3]| v.map(|x| x as f32);
    rerun::Boxes3D::from_centers_and_sizes(
        shapes.iter().map(|s| f(s.origin.xyz)),
        shapes.iter().map(|s| f(s.geometry.extent_m())),
    )
}

/// Logs the scenario's static scene: the axes, the rail, the scenario's description (a model
/// that is not a carriage on a rail, a formula model without `slider`, has no 3D scene).
pub(super) fn log_scene(rec: &RecordingStream, sc: &Scenario) -> anyhow::Result<()> {
    let s = &sc.slider;
    if sc.has_carriage() {
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    }
    // Each collision of the base as its bounding box.
    if sc.has_carriage() && !s.base_shapes.is_empty() {
        rec.log_static(
            "world/rail",
            &boxes(&s.base_shapes)
                .with_colors([rerun::Color::from_rgb(120, 120, 120)])
                .with_fill_mode(rerun::FillMode::Solid)
                .with_labels([format!("rail ({})", s.base_link)]),
        )?;
    }
    let plant = if sc.has_carriage() {
        format!(
            "- URDF: `{}` (joint `{}`)\n- plant: {}, Coulomb b0 = {} N\n",
            s.source.display(),
            s.joint_name,
            sc.true_model.describe(),
            sc.coulomb_n,
        )
    } else {
        format!(
            "- plant: {} (its formulas alone)\n",
            sc.true_model.describe()
        )
    };
    let text = format!(
        "# {}\n\n{}\n\n{plant}- nominal model: {}\n- physics step {} s, control period {} s, duration {} s\n",
        sc.name,
        sc.description,
        sc.nominal.describe(),
        sc.step_s,
        sc.period_s(),
        sc.duration_s,
    );
    rec.log_static("scenario", &rerun::TextDocument::from_markdown(text))?;
    Ok(())
}

/// Rows of one run to log: columns for ticks `first_tick..first_tick + len`.
pub struct Rows<'a> {
    /// Controller label.
    pub label: &'a str,
    /// Position of the run in the recording (its colour and lane).
    pub index: usize,
    /// Which signals the run has.
    pub info: RunInfo,
    /// Control period in s.
    pub period_s: f64,
    /// Tick number of the first row.
    pub first_tick: usize,
    /// Whether these are the run's first rows (the series styles are logged with them).
    pub first: bool,
    /// The columns, in [`Signal::ALL`] order (empty for a signal the run does not have), all
    /// the signals it has of one length.
    pub cols: Vec<&'a [f64]>,
}

impl Rows<'_> {
    pub(super) fn col(&self, s: Signal) -> &[f64] {
        self.cols[s as usize]
    }
}

/// Logs a batch of rows of one run: every series, and the 3D scene at ≤ 100 frames per
/// simulated second.
pub fn log_rows(rec: &RecordingStream, sc: &Scenario, rows: &Rows<'_>) -> anyhow::Result<()> {
    if rows.col(Signal::Time).is_empty() {
        return Ok(());
    }
    let base = format!("{}/{}", rows.info.plant.name(), rows.label);
    log_series(rec, rows, &base, &sc.naming)?;
    if !rows.info.carriage {
        return Ok(());
    }
    log_slider(rec, sc, rows, &base)
}

/// Every series the run has (styled with its first rows, named and united as `naming` says),
/// each thinned by [`kept_samples`].
fn log_series(
    rec: &RecordingStream,
    rows: &Rows<'_>,
    base: &str,
    naming: &Naming,
) -> anyhow::Result<()> {
    let t = rows.col(Signal::Time);
    let c = color(rows.index);
    for &s in Signal::ALL {
        if !s.present(&rows.info) {
            continue;
        }
        let Some(suffix) = naming.entity(s) else {
            continue;
        };
        let path = format!("{base}/{suffix}");
        if rows.first {
            let name = format!("{base}: {}", naming.label(s));
            let style = super::series_style()
                .with_names([name])
                .with_colors([shade(c, s)])
                .with_widths([1.5]);
            rec.log_static(path.as_str(), &style)?;
        }
        let v = rows.col(s);
        let keep = kept_samples(v);
        let (times, values) = if keep.len() == v.len() {
            (
                rerun::TimeColumn::new_duration_secs(TIMELINE, t.iter().copied()),
                rerun::Scalars::new(v.iter().copied()),
            )
        } else {
            (
                rerun::TimeColumn::new_duration_secs(TIMELINE, keep.iter().map(|k| t[*k])),
                rerun::Scalars::new(keep.iter().map(|k| v[*k])),
            )
        };
        rec.send_columns(path.as_str(), [times], values.columns_of_unit_batches()?)?;
    }
    Ok(())
}

/// Where run number `index` draws a carriage position on the rail: each run on its own lateral
/// lane, so that overlays do not hide each other.
struct Lane {
    origin: [f64; 3],
    axis: [f64; 3],
    lateral: [f64; 3],
    offset_m: f64,
}

impl Lane {
    fn of(sc: &Scenario, index: usize) -> Self {
        let spec = &sc.slider;
        let axis = spec.axis_in_base();
        Self {
            origin: spec.joint_origin.xyz,
            axis,
            lateral: [-axis[1], axis[0], 0.0],
            offset_m: index as f64 * (spec.carriage_extent_m()[1].max(0.05) * 1.5),
        }
    }

    fn at(&self, x: f64) -> [f32; 3] {
        [0, 1, 2]
            .map(|k| (self.origin[k] + self.axis[k] * x + self.lateral[k] * self.offset_m) as f32)
    }
}

/// 3D: the carriage moving along the rail, and the spring from an anchor at the rail's end
/// to the carriage, on the ticks of the frame rate.
fn log_slider(
    rec: &RecordingStream,
    sc: &Scenario,
    rows: &Rows<'_>,
    base: &str,
) -> anyhow::Result<()> {
    let spec = &sc.slider;
    let lane = Lane::of(sc, rows.index);
    let c = color(rows.index);
    let carriage = format!("world/{base}/carriage");
    let spring = format!("world/{base}/spring");
    let has_spring = sc.true_model.slider().has_spring();
    if rows.first {
        rec.log_static(
            carriage.as_str(),
            &boxes(&spec.carriage_shapes)
                .with_colors([c])
                .with_fill_mode(rerun::FillMode::Solid)
                .with_labels([base.to_owned()]),
        )?;
        if has_spring {
            rec.log_static(
                spring.as_str(),
                &rerun::LineStrips3D::update_fields()
                    .with_colors([c])
                    .with_radii([0.002]),
            )?;
        }
    }
    let t = rows.col(Signal::Time);
    let every = ((FRAME_PERIOD_S / rows.period_s).round() as usize).max(1);
    let picked: Vec<usize> = (0..t.len())
        .filter(|k| (rows.first_tick + k).is_multiple_of(every))
        .collect();
    if picked.is_empty() {
        return Ok(());
    }
    let x = rows.col(Signal::Position);
    let times3d = || rerun::TimeColumn::new_duration_secs(TIMELINE, picked.iter().map(|k| t[*k]));
    let translations: Vec<[f32; 3]> = picked.iter().map(|k| lane.at(x[*k])).collect();
    rec.send_columns(
        carriage.as_str(),
        [times3d()],
        rerun::Transform3D::update_fields()
            .with_many_translation(translations)
            .columns_of_unit_batches()?,
    )?;
    if !has_spring {
        return Ok(());
    }
    let anchor_x = spec.lower_m.max(-0.3);
    let half = spec.carriage_extent_m()[0] / 2.0;
    let strips: Vec<Vec<[f32; 3]>> = picked
        .iter()
        .map(|k| spring_strip(&lane, anchor_x, x[*k] - half))
        .collect();
    rec.send_columns(
        spring.as_str(),
        [times3d()],
        rerun::LineStrips3D::update_fields()
            .with_strips(strips)
            .columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// A zig-zag of 12 coils from `a` to `b` along the lane.
fn spring_strip(lane: &Lane, a: f64, b: f64) -> Vec<[f32; 3]> {
    let coils = 12;
    (0..=2 * coils)
        .map(|q| {
            let f = q as f64 / (2 * coils) as f64;
            let mut p = lane.at(a + (b - a) * f);
            if q != 0 && q != 2 * coils {
                p[2] += if q % 2 == 0 { -0.01 } else { 0.01 };
            }
            p
        })
        .collect()
}

/// The samples of a batch a recording keeps: every one but those inside a run of equal
/// values (bit for bit) — the first and the last of each run stay, and the batch's first and
/// last. Lossless for rerun: the latest-at value at every tick is the tick's own value, and the
/// line drawn between kept samples is the line through all of them.
fn kept_samples(v: &[f64]) -> Vec<usize> {
    let n = v.len();
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
    (0..n)
        .filter(|&k| k == 0 || k + 1 == n || !same(v[k], v[k - 1]) || !same(v[k], v[k + 1]))
        .collect()
}
