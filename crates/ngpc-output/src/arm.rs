//! What an arm job leaves: the CSV (one row per tick, every signal of every joint), the summary
//! JSON (each joint's metrics and their worst), and the Rerun recording (each joint's series
//! and the 3D scene of the arm from its URDF's shapes). Every signal an arm run logs is defined
//! once, in [`ARM_SIGNALS`].

use std::path::Path;

use ngpc_scenario::arm::{ArmScenario, joint_unit};
use ngpc_sim::arm::{ArmRow, ArmTrace, Poses};
use ngpc_sim::metrics::Metrics;
use ngpc_sim::numbers::shortest_text;
use ngpc_sim::plant::PlantKind;
use ngpc_sim::plant::urdf::Geometry;

use crate::OutputError;
use crate::atomic::Target;

/// One run of an arm job.
pub struct ArmRun<'a> {
    /// Its controller's label.
    pub label: &'a str,
    /// The plant.
    pub plant: PlantKind,
    /// What it left.
    pub trace: &'a ArmTrace,
}

/// One logged signal of a joint: its column and entity suffix, its meaning, its unit kind
/// (position, velocity or effort), how it is read from a row.
pub struct ArmSignal {
    /// The CSV column's stem (`<stem>_<joint>`) and the entity's last part.
    pub name: &'static str,
    /// What it is.
    pub meaning: &'static str,
    /// 0: the joint's position unit, 1: its velocity unit, 2: its effort unit.
    pub unit: u8,
    /// Whether the forms without an estimate leave it out (NaN).
    pub estimate: bool,
    /// Whether it is what a sensor gave the controller: logged only for a scenario with a
    /// sensor model ([`arm_signals`]).
    pub sensed: bool,
    read: fn(&ArmRow, usize) -> f64,
}

impl ArmSignal {
    /// The value in `row` for joint `i`.
    pub fn of(&self, row: &ArmRow, i: usize) -> f64 {
        (self.read)(row, i)
    }
}

/// Every signal an arm run logs per joint, in column order.
pub const ARM_SIGNALS: [ArmSignal; 11] = [
    ArmSignal {
        name: "q",
        meaning: "joint position",
        unit: 0,
        estimate: false,
        sensed: false,
        read: |r, i| r.q[i],
    },
    ArmSignal {
        name: "q_ref",
        meaning: "reference y_d",
        unit: 0,
        estimate: false,
        sensed: false,
        read: |r, i| r.q_ref[i],
    },
    ArmSignal {
        name: "qd",
        meaning: "joint velocity",
        unit: 1,
        estimate: false,
        sensed: false,
        read: |r, i| r.qd[i],
    },
    ArmSignal {
        name: "tau",
        meaning: "effort applied (after the effort limit)",
        unit: 2,
        estimate: false,
        sensed: false,
        read: |r, i| r.tau[i],
    },
    ArmSignal {
        name: "tau_cmd",
        meaning: "effort the law asked for",
        unit: 2,
        estimate: false,
        sensed: false,
        read: |r, i| r.tau_commanded[i],
    },
    ArmSignal {
        name: "d_hat",
        meaning: "disturbance estimate",
        unit: 2,
        estimate: true,
        sensed: false,
        read: |r, i| r.d_hat[i],
    },
    ArmSignal {
        name: "d_true",
        meaning: "true lumped disturbance against the nominal model",
        unit: 2,
        estimate: false,
        sensed: false,
        read: |r, i| r.d_true[i],
    },
    ArmSignal {
        name: "load",
        meaning: "external load on the joint",
        unit: 2,
        estimate: false,
        sensed: false,
        read: |r, i| r.load[i],
    },
    ArmSignal {
        name: "friction",
        meaning: "joint friction and damping",
        unit: 2,
        estimate: false,
        sensed: false,
        read: |r, i| r.friction[i],
    },
    ArmSignal {
        name: "q_meas",
        meaning: "joint position the controller saw (its sensor)",
        unit: 0,
        estimate: false,
        sensed: true,
        read: |r, i| r.q_meas[i],
    },
    ArmSignal {
        name: "qd_meas",
        meaning: "joint velocity the controller saw (its sensor)",
        unit: 1,
        estimate: false,
        sensed: true,
        read: |r, i| r.qd_meas[i],
    },
];

/// The signals `sc`'s runs log per joint, in column order: every one of [`ARM_SIGNALS`], but
/// what the sensors gave only where a joint has a sensor model (else it is the truth).
pub fn arm_signals(sc: &ArmScenario) -> impl Iterator<Item = &'static ArmSignal> + Clone {
    let sensed = sc.sensors.iter().any(|s| !s.is_ideal());
    ARM_SIGNALS.iter().filter(move |s| sensed || !s.sensed)
}

/// The unit of signal `s` of joint `joint`.
pub fn unit_of(sc: &ArmScenario, joint: usize, s: &ArmSignal) -> String {
    let (pos, effort) = joint_unit(sc.spec.joints[joint].kind);
    match s.unit {
        0 => pos.to_owned(),
        1 => format!("{pos}/s"),
        _ => effort.to_owned(),
    }
}

/// The CSV's header: scenario, controller, plant, t_s, then each signal of each joint.
pub fn csv_header(sc: &ArmScenario) -> Vec<String> {
    let mut h = vec![
        "scenario".to_owned(),
        "controller".into(),
        "plant".into(),
        "t_s".into(),
    ];
    for (i, j) in sc.spec.joints.iter().enumerate() {
        for s in arm_signals(sc) {
            h.push(format!("{}_{}[{}]", s.name, j.name, unit_of(sc, i, s)));
        }
    }
    h
}

fn cell(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        // No negative zero in a file (+ 0.0 turns −0.0 into 0.0 and nothing else).
        shortest_text(x + 0.0)
    }
}

/// Which run a batch belongs to.
#[derive(Clone, Copy, Debug)]
pub struct RunTag<'a> {
    /// Its position in the job (its colour).
    pub index: usize,
    /// Its controller's label.
    pub label: &'a str,
    /// The plant.
    pub plant: PlantKind,
}

/// The outputs of an arm job, open: each planned before any run (a temporary file beside its
/// target), fed batch by batch while the runs run, committed all or none by the job.
pub struct ArmWriter {
    /// The picture: its target, format and the curves gathered (one per run, in order).
    plot: Option<(Target, crate::plot::Format, Vec<crate::plot::ArmCurves>)>,
    csv: Option<(Target, csv::Writer<std::io::BufWriter<std::fs::File>>)>,
    rec: Option<(Target, crate::recording::Recording)>,
    summary: Option<Target>,
}

fn write_err(path: &Path) -> impl Fn(anyhow::Error) -> OutputError + '_ {
    move |e| OutputError::Write(format!("{}: {e:#}", path.display()))
}

impl ArmWriter {
    /// Plans the outputs asked for and opens them.
    pub fn open(
        sc: &ArmScenario,
        csv_path: Option<&Path>,
        summary: Option<&Path>,
        recording: Option<&Path>,
        plot: Option<&Path>,
    ) -> Result<Self, OutputError> {
        let plot = match plot {
            None => None,
            Some(p) => {
                let format = crate::plot::Format::of(p)?;
                Some((Target::plan(p)?, format, Vec::new()))
            }
        };
        let csv = match csv_path {
            None => None,
            Some(p) => {
                let t = Target::plan(p)?;
                let f = t.open()?;
                let mut w = crate::csv::writer(std::io::BufWriter::with_capacity(1 << 20, f));
                w.write_record(csv_header(sc))
                    .map_err(|e| OutputError::Write(format!("{}: {e}", p.display())))?;
                Some((t, w))
            }
        };
        let rec = match recording {
            None => None,
            Some(p) => {
                let t = Target::plan(p)?;
                let id = format!("{}-{:016x}", sc.name, sc.text_hash);
                let sink = crate::recording::Sink::File(t.write_path().to_owned());
                let r = crate::recording::open_id(id, &sink, None).map_err(write_err(p))?;
                Some((t, r))
            }
        };
        let summary = summary.map(Target::plan).transpose()?;
        Ok(Self {
            plot,
            csv,
            rec,
            summary,
        })
    }

    /// A batch of a run's rows and kept poses; the first batch of a run (`first`) also logs
    /// its series' styles and its arm's shapes.
    pub fn rows(
        &mut self,
        sc: &ArmScenario,
        run: RunTag<'_>,
        first: bool,
        rows: &[ArmRow],
        poses: &[Poses],
    ) -> Result<(), OutputError> {
        if let Some((t, w)) = &mut self.csv {
            let fail = |e: csv::Error| OutputError::Write(format!("{}: {e}", t.path().display()));
            for row in rows {
                let mut rec = vec![
                    sc.name.clone(),
                    run.label.to_owned(),
                    run.plant.name().to_owned(),
                    shortest_text(row.t),
                ];
                for i in 0..sc.spec.dof() {
                    rec.extend(arm_signals(sc).map(|s| cell(s.of(row, i))));
                }
                w.write_record(&rec).map_err(fail)?;
            }
        }
        if let Some((t, r)) = &self.rec {
            log_batch(&r.rec, sc, run, first, rows, poses).map_err(write_err(t.path()))?;
        }
        if let Some((_, _, curves)) = &mut self.plot {
            gather(sc, run, first, rows, curves);
        }
        Ok(())
    }

    /// Writes what is left (the summary of `runs`), closes every file and hands back the
    /// targets for the job to commit.
    pub fn finish(self, sc: &ArmScenario, runs: &[ArmRun<'_>]) -> Result<Vec<Target>, OutputError> {
        let mut targets = Vec::new();
        if let Some((t, w)) = self.csv {
            let buf = w
                .into_inner()
                .map_err(|e| OutputError::cannot_write(t.path(), e.error()))?;
            let f = buf
                .into_inner()
                .map_err(|e| OutputError::cannot_write(t.path(), e.error()))?;
            crate::atomic::sync(&f).map_err(|e| OutputError::cannot_write(t.path(), e))?;
            targets.push(t);
        }
        if let Some((t, r)) = self.rec {
            let joints: Vec<(String, String, String)> = sc
                .spec
                .joints
                .iter()
                .map(|j| {
                    let (pos, effort) = joint_unit(j.kind);
                    (j.name.clone(), pos.to_owned(), effort.to_owned())
                })
                .collect();
            let bases: Vec<String> = runs
                .iter()
                .map(|r| format!("{}/{}", r.plant.name(), r.label))
                .collect();
            crate::recording::send_arm_blueprint(&r.rec, &joints, &bases)
                .map_err(write_err(t.path()))?;
            r.close().map_err(write_err(t.path()))?;
            targets.push(t);
        }
        if let Some((t, format, curves)) = self.plot {
            let fig = crate::plot::ArmFigure {
                title: format!("{}: {}", sc.name, sc.description),
                joints: sc
                    .spec
                    .joints
                    .iter()
                    .map(|j| {
                        let (pos, effort) = joint_unit(j.kind);
                        (j.name.clone(), pos.to_owned(), effort.to_owned())
                    })
                    .collect(),
                runs: curves,
            };
            t.write_all(&crate::plot::arm_picture(&fig, format)?)?;
            targets.push(t);
        }
        if let Some(t) = self.summary {
            t.write_all(summary_json(sc, runs).as_bytes())?;
            targets.push(t);
        }
        Ok(targets)
    }
}

/// Adds a batch of a run's rows to the picture's curves (a new run's curves on its first batch).
fn gather(
    sc: &ArmScenario,
    run: RunTag<'_>,
    first: bool,
    rows: &[ArmRow],
    curves: &mut Vec<crate::plot::ArmCurves>,
) {
    let n = sc.spec.dof();
    if first || curves.is_empty() {
        curves.push(crate::plot::ArmCurves {
            plant: run.plant.name().to_owned(),
            label: run.label.to_owned(),
            t: Vec::new(),
            joints: (0..n).map(|_| Default::default()).collect(),
        });
    }
    let Some(c) = curves.last_mut() else {
        return;
    };
    c.t.extend(rows.iter().map(|r| r.t));
    for (i, j) in c.joints.iter_mut().enumerate() {
        j[0].extend(rows.iter().map(|r| r.q[i]));
        j[1].extend(rows.iter().map(|r| r.q_ref[i]));
        if rows.iter().any(|r| !r.d_hat[i].is_nan()) {
            j[2].extend(rows.iter().map(|r| r.d_hat[i]));
        }
        j[3].extend(rows.iter().map(|r| r.d_true[i]));
        j[4].extend(rows.iter().map(|r| r.tau[i]));
    }
}

/// One joint's metrics in the summary, named for a joint: positions in its unit (rad or m),
/// efforts in its effort unit (N·m or N).
#[derive(serde::Serialize)]
struct JointSummary<'a> {
    joint: &'a str,
    unit: &'static str,
    effort_unit: &'static str,
    final_output: f64,
    final_error: f64,
    steady_state_error: f64,
    peak_output: f64,
    overshoot_pct: Option<f64>,
    settling_time_s: Option<f64>,
    iae: f64,
    ise: f64,
    max_abs_tau: f64,
    final_disturbance_estimate: Option<f64>,
    saturated_fraction: f64,
    saturated_time_s: f64,
}

impl<'a> JointSummary<'a> {
    fn of(joint: &'a ngpc_sim::plant::ArmJoint, m: &Metrics) -> Self {
        let (unit, effort_unit) = joint_unit(joint.kind);
        Self {
            joint: &joint.name,
            unit,
            effort_unit,
            final_output: m.final_output,
            final_error: m.final_error,
            steady_state_error: m.steady_state_error,
            peak_output: m.peak_output,
            overshoot_pct: m.overshoot_pct,
            settling_time_s: m.settling_time_s,
            iae: m.iae,
            ise: m.ise,
            max_abs_tau: m.max_abs_u,
            final_disturbance_estimate: m.final_disturbance_estimate_n,
            saturated_fraction: m.saturated_fraction,
            saturated_time_s: m.saturated_time_s,
        }
    }
}

/// The per-joint metrics of the summary JSON (every number of a joint's object), in its order:
/// what a baseline keeps of an arm's run for each joint.
pub const JOINT_METRICS: &[&str] = &[
    "final_output",
    "final_error",
    "steady_state_error",
    "peak_output",
    "overshoot_pct",
    "settling_time_s",
    "iae",
    "ise",
    "max_abs_tau",
    "final_disturbance_estimate",
    "saturated_fraction",
    "saturated_time_s",
];

/// A run's metrics per joint as `(JOINT.METRIC, value)`, joints base to tip and
/// [`JOINT_METRICS`] in order (`None` where the metric has no value: a joint that never
/// settles), read from the summary JSON's own objects.
pub fn joint_metrics(sc: &ArmScenario, metrics: &[Metrics]) -> Vec<(String, Option<f64>)> {
    let mut out = Vec::new();
    for (j, m) in sc.spec.joints.iter().zip(metrics) {
        let v = serde_json::to_value(JointSummary::of(j, m)).unwrap_or_default();
        for k in JOINT_METRICS {
            out.push((
                format!("{}.{k}", j.name),
                v.get(*k).and_then(|x| x.as_f64()),
            ));
        }
    }
    out
}

/// The worst of the joints' metrics (largest errors, longest settling, largest effort).
#[derive(serde::Serialize, Clone, Copy, Debug, PartialEq)]
pub struct Worst {
    /// Largest steady-state |e| over the joints.
    pub steady_state_error: f64,
    /// Largest IAE.
    pub iae: f64,
    /// Longest 2 % settling time (None: a joint never settles).
    pub settling_time_s: Option<f64>,
    /// Largest |τ| over the joints.
    pub max_abs_tau: f64,
}

/// The worst over a run's joints.
pub fn worst(m: &[Metrics]) -> Worst {
    let settle = m
        .iter()
        .try_fold(0.0f64, |a, x| x.settling_time_s.map(|s| a.max(s)));
    Worst {
        steady_state_error: m.iter().map(|x| x.steady_state_error).fold(0.0, f64::max),
        iae: m.iter().map(|x| x.iae).fold(0.0, f64::max),
        settling_time_s: settle,
        max_abs_tau: m.iter().map(|x| x.max_abs_u).fold(0.0, f64::max),
    }
}

#[derive(serde::Serialize)]
struct RunSummary<'a> {
    scenario: &'a str,
    controller: &'a str,
    plant: &'static str,
    interrupted: bool,
    joints: Vec<JointSummary<'a>>,
    worst: Worst,
}

/// Each run's summary as a JSON object (its joints' metrics and their worst), in order.
pub fn summary_runs(sc: &ArmScenario, runs: &[ArmRun<'_>]) -> Vec<String> {
    summaries(sc, runs)
        .iter()
        .map(|r| serde_json::to_string(r).unwrap_or_default())
        .collect()
}

fn summaries<'a>(sc: &'a ArmScenario, runs: &'a [ArmRun<'_>]) -> Vec<RunSummary<'a>> {
    runs.iter()
        .map(|r| RunSummary {
            scenario: &sc.name,
            controller: r.label,
            plant: r.plant.name(),
            interrupted: r.trace.interrupted.is_some(),
            joints: sc
                .spec
                .joints
                .iter()
                .zip(&r.trace.metrics)
                .map(|(j, m)| JointSummary::of(j, m))
                .collect(),
            worst: worst(&r.trace.metrics),
        })
        .collect()
}

/// The summary JSON of `runs`: one object per run, each joint's metrics and their worst.
pub fn summary_json(sc: &ArmScenario, runs: &[ArmRun<'_>]) -> String {
    serde_json::to_string_pretty(&summaries(sc, runs)).unwrap_or_default() + "\n"
}

/// A run's colour for one of its signals: the reference grey, the truths darker, the
/// commanded effort and the friction lighter (as the slider's recording shades them).
fn shade(c: rerun::Color, signal: &str) -> rerun::Color {
    let [r, g, b, _] = c.to_array();
    let mix = |x: u8, to: u8, k: f32| (x as f32 + (to as f32 - x as f32) * k) as u8;
    let towards =
        |to: u8| rerun::Color::from_rgb(mix(r, to, 0.45), mix(g, to, 0.45), mix(b, to, 0.45));
    match signal {
        "q_ref" => rerun::Color::from_rgb(128, 128, 128),
        "d_true" | "load" => towards(0),
        "tau_cmd" | "friction" => towards(255),
        _ => c,
    }
}

/// The distance between two runs' arms in the 3D scene, m.
pub const LANE_M: f64 = 1.0;

fn color(i: usize) -> rerun::Color {
    let [r, g, b] = crate::style::run_colour(i);
    rerun::Color::from_rgb(r, g, b)
}

/// One batch of a run in the recording: per joint every signal as a series at
/// `<plant>/<controller>/<joint>/<signal>`, and the 3D scene `world/<plant>/<controller>`, each
/// moving body's pose at the kept poses, under which its URDF shapes are logged once.
fn log_batch(
    rec: &rerun::RecordingStream,
    sc: &ArmScenario,
    run: RunTag<'_>,
    first: bool,
    rows: &[ArmRow],
    poses: &[Poses],
) -> anyhow::Result<()> {
    use crate::recording::TIMELINE;
    let base = format!("{}/{}", run.plant.name(), run.label);
    let t: Vec<f64> = rows.iter().map(|r| r.t).collect();
    for (i, j) in sc.spec.joints.iter().enumerate() {
        for s in arm_signals(sc) {
            if s.estimate && !rows.iter().any(|r| !s.of(r, i).is_nan()) {
                continue;
            }
            let path = format!("{base}/{}/{}", j.name, s.name);
            if first {
                rec.log_static(
                    path.as_str(),
                    &crate::recording::series_style()
                        .with_names([format!(
                            "{base} {}: {} [{}]",
                            j.name,
                            s.name,
                            unit_of(sc, i, s)
                        )])
                        .with_colors([shade(color(run.index), s.name)])
                        .with_widths([1.5]),
                )?;
            }
            let v: Vec<f64> = rows.iter().map(|r| s.of(r, i)).collect();
            rec.send_columns(
                path.as_str(),
                [rerun::TimeColumn::new_duration_secs(
                    TIMELINE,
                    t.iter().copied(),
                )],
                rerun::Scalars::new(v).columns_of_unit_batches()?,
            )?;
        }
    }
    let world = format!("world/{base}");
    if first {
        // Each run's arm on its own lane, LANE_M apart along y, so that overlays do not hide
        // each other.
        let lane = [0.0, (LANE_M * run.index as f64) as f32, 0.0];
        rec.log_static(world.as_str(), &rerun::Transform3D::from_translation(lane))?;
        log_shapes(rec, sc, run.index, &world)?;
    }
    log_poses(rec, sc, poses, &world)
}

fn f32s(a: [f64; 3]) -> [f32; 3] {
    a.map(|x| x as f32)
}

fn quat(r: [[f64; 3]; 3]) -> rerun::Quaternion {
    // A rotation matrix (row-major) to a unit quaternion (x, y, z, w).
    let tr = r[0][0] + r[1][1] + r[2][2];
    let (x, y, z, w) = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        (
            (r[2][1] - r[1][2]) / s,
            (r[0][2] - r[2][0]) / s,
            (r[1][0] - r[0][1]) / s,
            0.25 * s,
        )
    } else if r[0][0] > r[1][1] && r[0][0] > r[2][2] {
        let s = (1.0 + r[0][0] - r[1][1] - r[2][2]).sqrt() * 2.0;
        (
            0.25 * s,
            (r[0][1] + r[1][0]) / s,
            (r[0][2] + r[2][0]) / s,
            (r[2][1] - r[1][2]) / s,
        )
    } else if r[1][1] > r[2][2] {
        let s = (1.0 + r[1][1] - r[0][0] - r[2][2]).sqrt() * 2.0;
        (
            (r[0][1] + r[1][0]) / s,
            0.25 * s,
            (r[1][2] + r[2][1]) / s,
            (r[0][2] - r[2][0]) / s,
        )
    } else {
        let s = (1.0 + r[2][2] - r[0][0] - r[1][1]).sqrt() * 2.0;
        (
            (r[0][2] + r[2][0]) / s,
            (r[1][2] + r[2][1]) / s,
            0.25 * s,
            (r[1][0] - r[0][1]) / s,
        )
    };
    rerun::Quaternion::from_xyzw([x as f32, y as f32, z as f32, w as f32])
}

fn log_shapes(
    rec: &rerun::RecordingStream,
    sc: &ArmScenario,
    k: usize,
    world: &str,
) -> anyhow::Result<()> {
    let c = color(k);
    for (v_i, v) in sc.spec.visuals.iter().enumerate() {
        let body = if v.body == 0 {
            format!("{world}/base")
        } else {
            format!("{world}/body{}", v.body)
        };
        let path = format!("{body}/shape{v_i}");
        rec.log_static(
            path.as_str(),
            &rerun::Transform3D::from_translation_rotation(
                f32s(v.origin.xyz),
                quat(v.origin.rotation()),
            ),
        )?;
        match (&v.mesh, v.geometry) {
            (Some(m), _) if Path::new(m).is_file() => {
                rec.log_static(path.as_str(), &rerun::Asset3D::from_file_path(m)?)?;
            }
            (_, Geometry::Box(s)) => {
                rec.log_static(
                    path.as_str(),
                    &rerun::Boxes3D::from_sizes([f32s(s)])
                        .with_colors([c])
                        .with_fill_mode(rerun::FillMode::Solid),
                )?;
            }
            (_, Geometry::Cylinder { radius_m, length_m }) => {
                rec.log_static(
                    path.as_str(),
                    &rerun::Cylinders3D::from_lengths_and_radii(
                        [length_m as f32],
                        [radius_m as f32],
                    )
                    .with_colors([c])
                    .with_fill_mode(rerun::FillMode::Solid),
                )?;
            }
            (_, Geometry::Sphere(r)) => {
                rec.log_static(
                    path.as_str(),
                    &rerun::Ellipsoids3D::from_radii([r as f32])
                        .with_colors([c])
                        .with_fill_mode(rerun::FillMode::Solid),
                )?;
            }
        }
    }
    Ok(())
}

fn log_poses(
    rec: &rerun::RecordingStream,
    sc: &ArmScenario,
    poses: &[Poses],
    world: &str,
) -> anyhow::Result<()> {
    use crate::recording::TIMELINE;
    if poses.is_empty() {
        return Ok(());
    }
    for b in 0..sc.spec.dof() {
        let path = format!("{world}/body{}", b + 1);
        let times = rerun::TimeColumn::new_duration_secs(TIMELINE, poses.iter().map(|p| p.0));
        let tr: Vec<[f32; 3]> = poses.iter().map(|p| f32s(p.1[b].0)).collect();
        let rot: Vec<rerun::Quaternion> = poses.iter().map(|p| quat(p.1[b].1)).collect();
        rec.send_columns(
            path.as_str(),
            [times],
            rerun::Transform3D::update_fields()
                .with_many_translation(tr)
                .with_many_quaternion(rot)
                .columns_of_unit_batches()?,
        )?;
    }
    Ok(())
}
