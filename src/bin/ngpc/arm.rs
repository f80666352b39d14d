//! `ngpc run` on an arm scenario: the arm's lines, one table row per run and joint with each
//! run's worst, and where the outputs went.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ngpc_testbed::app::arm::{self as app_arm, ArmRequest};
use ngpc_testbed::numbers::sig_text;
use ngpc_testbed::output::arm::worst;
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run;
use ngpc_testbed::scenario::arm::{ArmScenario, joint_unit};

use crate::cli::{self, Failure};

/// What `ngpc run` hands an arm scenario.
pub struct ArmArgs<'a> {
    pub plants: Vec<PlantKind>,
    pub only: Vec<String>,
    pub set: &'a [String],
    pub duration_s: Option<f64>,
    pub save: Option<PathBuf>,
    pub no_save: bool,
    pub csv: Option<PathBuf>,
    pub summary: Option<PathBuf>,
    pub plot: Option<PathBuf>,
    pub other: Option<&'static str>,
}

fn num(x: f64) -> String {
    sig_text(x, 4)
}

fn opt(x: Option<f64>) -> String {
    x.map_or("-".to_owned(), num)
}

/// The table: a row per run and joint, then the run's worst.
pub fn table(sc: &ArmScenario, done: &ngpc_testbed::study::arm::ArmDone) -> String {
    let mut o = String::new();
    // The joint column as wide as the longest joint name (and "(worst)").
    let w = sc
        .spec
        .joints
        .iter()
        .map(|j| j.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(14);
    let _ = writeln!(
        o,
        "{:<16} {:<7} {:<w$} {:>5} {:>11} {:>11} {:>10} {:>11} {:>11}",
        "controller",
        "plant",
        "joint",
        "unit",
        "IAE",
        "ss |e|",
        "settle",
        "max|tau cmd|",
        "final d^"
    );
    for r in &done.runs {
        for (i, (j, m)) in sc.spec.joints.iter().zip(&r.trace.metrics).enumerate() {
            let _ = i;
            let _ = writeln!(
                o,
                "{:<16} {:<7} {:<w$} {:>5} {:>11} {:>11} {:>10} {:>11} {:>11}",
                r.label,
                r.plant.name(),
                j.name,
                joint_unit(j.kind).0,
                num(m.iae),
                num(m.steady_state_error),
                opt(m.settling_time_s),
                num(m.max_abs_u),
                opt(m.final_disturbance_estimate_n),
            );
        }
        let all = worst(&r.trace.metrics);
        let _ = writeln!(
            o,
            "{:<16} {:<7} {:<w$} {:>5} {:>11} {:>11} {:>10} {:>11} {:>11}",
            r.label,
            r.plant.name(),
            "(worst)",
            "",
            num(all.iae),
            num(all.steady_state_error),
            opt(all.settling_time_s),
            num(all.max_abs_tau),
            "",
        );
    }
    o
}

/// Runs an arm scenario as `ngpc run` does a slider's.
pub fn exec(path: &Path, a: ArmArgs<'_>) -> Result<(), Failure> {
    if let Some(flag) = a.other {
        return Err(cli::bad_input(format!(
            "{}: an arm scenario: `ngpc run` writes its recording, --csv, --summary and --plot; {flag} is \
             for slider scenarios",
            path.display()
        )));
    }
    let settings = a
        .set
        .iter()
        .map(|s| ngpc_testbed::scenario::parse_fixed(s))
        .collect::<Result<Vec<_>, _>>()?;
    let sc = ngpc_testbed::scenario::Overridden::read(Some(path), &settings)?.arm_scenario()?;
    for w in &sc.warnings {
        eprintln!("warning: {w}");
    }
    let req = ArmRequest {
        plants: a.plants,
        only: a.only,
        duration_s: a.duration_s,
        recording: a.save,
        no_recording: a.no_save,
        csv: a.csv.clone(),
        summary: a.summary.clone(),
        plot: a.plot.clone(),
        interrupt: cli::catch_signals()?,
        keep_traces: false,
    };
    let fin = crate::progress::during("runs", || app_arm::execute(&sc, req))?;
    for w in &fin.done.warnings {
        eprintln!("warning: {w}");
    }
    let mut o = sc.describe().join("\n") + "\n";
    o.push_str(&table(&sc, &fin.done));
    if let Some(p) = &fin.recording {
        let _ = writeln!(o, "recording: {}", p.display());
    }
    for (what, p) in [
        ("picture", &a.plot),
        ("csv", &a.csv),
        ("summary", &a.summary),
    ] {
        if let Some(p) = p {
            let _ = writeln!(o, "{what}: {}", p.display());
        }
    }
    let emitted = cli::emit(&o);
    if let Some(sig) = fin.done.interrupted {
        eprintln!(
            "interrupted by {}: the outputs hold the runs up to there",
            run::signal_name(sig as i32)
        );
        return Err(cli::interrupted(sig as i32));
    }
    if !fin.done.failures.is_empty() {
        return Err(cli::failed(format!(
            "{} (the other runs' results and the outputs are kept)",
            fin.done
                .failures
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join("; ")
        )));
    }
    emitted
}
