//! `ngpc analyze`'s outputs: the analysis (the library's, `ngpc_study::analyze`) with its JSON,
//! its Bode and Nyquist picture and the recording of its measurement, each planned before any
//! work and all written or none.

use ngpc_output::OutputError;
use ngpc_scenario::Scenario;
use ngpc_sim::input::Num;
use ngpc_study::StudyError;
use ngpc_study::analyze::{self, Options, Report, measure};
use num_complex::Complex;

use crate::Failure;

/// Where `ngpc analyze` writes: each output planned (distinct, never an input, a PNG or SVG
/// name for the picture) before any work, and all written or none.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    /// The analysis as JSON.
    pub json: Option<std::path::PathBuf>,
    /// The Bode and Nyquist picture (PNG or SVG).
    pub plot: Option<std::path::PathBuf>,
    /// The recording of the measurement's runs (`--save`).
    pub save: Option<std::path::PathBuf>,
}

/// Points of each linear curve in the picture (log-spaced over the table's range).
pub const PICTURE_POINTS: usize = 600;

/// The picture of `report`: each loop's linear L over the union of the loops' table ranges,
/// measured points.
pub fn picture(
    report: &Report,
    (output_unit, input_unit): (&str, &str),
    format: ngpc_output::plot::Format,
) -> Result<Vec<u8>, OutputError> {
    use ngpc_output::plot::{LoopCurve, Margins as PlotMargins, MeasuredPoint, frequency_picture};
    // Every loop's line over the union of the loops' ranges, so that controllers whose
    // default grids do not overlap (ngpc 0.2–80 rad/s, ngpc-observer 19–2827 rad/s on the
    // default plant) are compared over one span.
    let (lo, hi) = report
        .controllers
        .iter()
        .filter_map(|l| Some((l.linear.first()?.omega_rad_s, l.linear.last()?.omega_rad_s)))
        .fold(None, |acc: Option<(f64, f64)>, (a, b)| {
            Some(acc.map_or((a, b), |(lo, hi)| (lo.min(a), hi.max(b))))
        })
        .unwrap_or((1.0, 10.0));
    let lines: Vec<Vec<(f64, Complex<f64>)>> = report
        .controllers
        .iter()
        .map(|l| {
            let sys = l.system.as_ref().expect("an analysed loop has its system");
            analyze::log_space(lo, hi, PICTURE_POINTS)
                .into_iter()
                .map(|w| (w, sys.response(w)))
                .collect()
        })
        .collect();
    let points: Vec<Vec<MeasuredPoint<'_>>> = report
        .controllers
        .iter()
        .map(|l| {
            l.measured
                .iter()
                .filter(|m| m.gain_db.is_finite())
                .map(|m| MeasuredPoint {
                    plant: m.plant.name(),
                    amplitude: m.amplitude,
                    omega_rad_s: m.omega_rad_s,
                    l: Complex::new(m.loop_re, m.loop_im),
                })
                .collect()
        })
        .collect();
    // A loop whose L equals an earlier one's (to 1e-6 at every point: far below a pixel) is
    // hidden under it: its legend says whose L it is, so that the curve is not read as missing.
    let names: Vec<String> = report
        .controllers
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let same = (0..i).find(|&j| {
                lines[j].len() == lines[i].len()
                    && lines[j]
                        .iter()
                        .zip(&lines[i])
                        .all(|(a, b)| (a.1 - b.1).norm() <= 1e-6 * a.1.norm().max(1e-300))
            });
            match same {
                Some(j) => format!(
                    "{} (L = {}'s)",
                    l.controller, report.controllers[j].controller
                ),
                None => l.controller.clone(),
            }
        })
        .collect();
    let curves: Vec<LoopCurve<'_>> = report
        .controllers
        .iter()
        .zip(&names)
        .zip(&lines)
        .zip(&points)
        .map(|(((l, name), line), pts)| LoopCurve {
            controller: name,
            linear: line,
            measured: pts,
            margins: PlotMargins {
                gain_margin_db: l.margins.gain_margin_db,
                phase_crossover_rad_s: l.margins.phase_crossover_rad_s,
                phase_margin_deg: l.margins.phase_margin_deg,
                gain_crossover_rad_s: l.margins.gain_crossover_rad_s,
                disk_margin: l.margins.disk_margin,
            },
        })
        .collect();
    // The output's value with its unit (none for a formula model without one), and the
    // injection's amplitudes in u's own unit.
    let at = match output_unit {
        "" => format!("{}", Num(report.operating_point.output)),
        unit => format!("{} {unit}", Num(report.operating_point.output)),
    };
    let title = format!(
        "{}: loop L = -u_c/u_p at rest at {at} ({} loop, T = {} s)",
        report.scenario,
        report.loop_mode,
        Num(report.period_s)
    );
    frequency_picture(&title, input_unit, &curves, format)
}

/// `ngpc analyze` of a loaded scenario: linearises and measures its loops, and writes the
/// outputs (each to a temporary name first; all renamed into place once all are written).
pub fn run(sc: &Scenario, opts: &Options<'_>, out: &Outputs) -> Result<Report, Failure> {
    use ngpc_output::atomic::{Target, check_distinct};
    let mut inputs: Vec<(&str, &std::path::Path)> = vec![("the URDF", &sc.slider.source)];
    if sc.source.exists() {
        inputs.push(("the scenario", &sc.source));
    }
    let named: Vec<(&str, &std::path::Path)> = [
        ("--json", &out.json),
        ("--plot", &out.plot),
        ("--save", &out.save),
    ]
    .into_iter()
    .filter_map(|(n, p)| p.as_deref().map(|p| (n, p)))
    .collect();
    check_distinct(&named, &inputs)?;
    let format = out
        .plot
        .as_deref()
        .map(ngpc_output::plot::Format::of)
        .transpose()?;
    for p in &opts.plants {
        if !sc.plants().contains(p) {
            return Err(Failure::bad_input(format!(
                "--plant {}: {} runs on the model plant only (a formula model without `slider`)",
                p.name(),
                sc.source.display(),
            )));
        }
    }
    if out.save.is_some() && opts.plants.is_empty() {
        return Err(Failure::bad_input(
            "--save records the measurement's runs, and there is none: drop --linear-only or --at (or --save)",
        ));
    }
    let json = out.json.as_deref().map(Target::plan).transpose()?;
    let plot = out.plot.as_deref().map(Target::plan).transpose()?;
    let mut rec = out
        .save
        .as_deref()
        .map(|p| measure::Recorder::create(sc, p, measure::Record::All))
        .transpose()
        .map_err(StudyError::from)?;
    let mut report = analyze::analyze(sc, opts)?;
    analyze::measure_loops(sc, &mut report, opts, rec.as_mut())?;
    analyze::check_stop(opts.stop)?;
    if let Some(t) = &json {
        let text = serde_json::to_string_pretty(&report).map_err(Failure::failed)?;
        t.write_all((text + "\n").as_bytes())?;
    }
    if let (Some(t), Some(f)) = (&plot, format) {
        let units = (sc.naming.output_unit(), sc.naming.input_unit());
        t.write_all(&picture(&report, units, f)?)?;
    }
    let save = rec
        .map(measure::Recorder::finish_uncommitted)
        .transpose()
        .map_err(StudyError::from)?;
    // The last look: a signal that came while the outputs were written keeps the old ones.
    analyze::check_stop(opts.stop)?;
    // The recording joins the JSON and the picture: all three renamed into place, or none
    // (a failed rename puts back those renamed before it).
    ngpc_output::atomic::commit_all([json, plot, save].into_iter().flatten())?;
    Ok(report)
}
