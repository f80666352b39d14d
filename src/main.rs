//! `ngpc`: the testbed's command line. Parsing, printing and exit codes only; the work is in
//! the library.
//!
//! Exit codes: 0 success; 2 bad input (usage, scenario, URDF); 1 a run that failed (diverged,
//! non-finite state) or an output that could not be written.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use ngpc_testbed::control::Gains;
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::runs::{self, Job, Summary};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::telemetry::Sink;

mod bench;

const RUN_EXAMPLES: &str = "Examples:
  ngpc run                                    # models/scenarios/default.toml on the engine
  ngpc run models/scenarios/model-error.toml --plant model --plant engine
  ngpc run models/scenarios/coulomb-friction.toml --controller ngpc --summary out.json --csv out.csv
  ngpc run --spawn                            # also open the Rerun viewer on the recording
  ngpc run --save /some/where/run.rrd --duration 3";

const COMPARE_EXAMPLES: &str = "Examples:
  ngpc compare models/scenarios/coulomb-friction.toml     # the paper's Figure 5
  ngpc compare models/scenarios/model-error.toml --summary fig6.json";

#[derive(Parser, Debug)]
#[command(
    name = "ngpc",
    version,
    about = "Nonlinear PID predictive control on a URDF slider in rapier, recorded for Rerun"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum PlantArg {
    Engine,
    Model,
}

impl From<PlantArg> for PlantKind {
    fn from(p: PlantArg) -> Self {
        match p {
            PlantArg::Engine => PlantKind::Engine,
            PlantArg::Model => PlantKind::Model,
        }
    }
}

#[derive(clap::Args, Debug)]
struct Outputs {
    /// Write the recording to FILE.rrd (default: recordings/<scenario>.rrd).
    #[arg(long, value_name = "FILE.rrd", conflicts_with_all = ["connect"])]
    save: Option<PathBuf>,
    /// Save the recording, then open it in the Rerun viewer (must match rerun 0.36.3).
    #[arg(long, conflicts_with_all = ["connect"])]
    spawn: bool,
    /// Stream the recording to a running viewer instead of a file (default URL if none given).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "")]
    connect: Option<String>,
    /// Write the summary as a JSON array, one object per run.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Write every logged signal, one row per control tick.
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Override the scenario's duration (s).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scenario: one run per (plant, controller), a recording, and a summary table.
    #[command(after_help = RUN_EXAMPLES)]
    Run {
        /// The scenario file (default: models/scenarios/default.toml).
        scenario: Option<PathBuf>,
        /// Plant(s) to run on; repeat for both.
        #[arg(long, value_enum, default_values_t = [PlantArg::Engine])]
        plant: Vec<PlantArg>,
        /// Only the named controller(s) of the scenario (by label); repeatable.
        #[arg(long, value_name = "NAME")]
        controller: Vec<String>,
        #[command(flatten)]
        out: Outputs,
    },
    /// Every controller of a scenario on both plants, overlaid in one recording, with metrics.
    #[command(after_help = COMPARE_EXAMPLES)]
    Compare {
        /// The scenario file.
        scenario: PathBuf,
        #[command(flatten)]
        out: Outputs,
    },
    /// Print the NGPC gains k_0..k_{rho-1}, the error polynomial's poles and its stability.
    #[command(
        after_help = "Examples:\n  ngpc gains --rho 2 --order 3 --horizon 1\n  ngpc gains --rho 5 --order 0 --horizon 1 --json"
    )]
    Gains {
        /// Relative degree rho (1..=8).
        #[arg(long)]
        rho: usize,
        /// Control order r (0..=16).
        #[arg(long)]
        order: usize,
        /// Predictive time T in seconds (> 0).
        #[arg(long)]
        horizon: f64,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Closed-loop steps per second on both plants, with and without recording.
    #[command(after_help = "Examples:\n  ngpc bench\n  ngpc bench --json --steps 200000")]
    Bench(bench::BenchArgs),
}

/// A failure with its exit code.
struct Failure {
    code: u8,
    message: String,
}

fn bad_input(e: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        message: e.to_string(),
    }
}

fn failed(e: impl std::fmt::Display) -> Failure {
    Failure {
        code: 1,
        message: e.to_string(),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Gains {
            rho,
            order,
            horizon,
            json,
        } => gains(rho, order, horizon, json),
        Command::Run {
            scenario,
            plant,
            controller,
            out,
        } => {
            let path = scenario.unwrap_or_else(default_scenario);
            let plants: Vec<PlantKind> = dedup(plant.into_iter().map(Into::into).collect());
            run(&path, plants, controller, &out)
        }
        Command::Compare { scenario, out } => run(
            &scenario,
            vec![PlantKind::Engine, PlantKind::Model],
            Vec::new(),
            &out,
        ),
        Command::Bench(args) => bench::bench(&args).map_err(failed),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn dedup(mut v: Vec<PlantKind>) -> Vec<PlantKind> {
    let mut seen = Vec::new();
    v.retain(|p| {
        let new = !seen.contains(p);
        seen.push(*p);
        new
    });
    v
}

/// `models/scenarios/default.toml` of this checkout (the binary's build-time manifest folder),
/// or of the current folder when the binary was moved.
fn default_scenario() -> PathBuf {
    let local = Path::new("models/scenarios/default.toml");
    if local.exists() {
        return local.to_owned();
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join(local)
}

fn gains(rho: usize, order: usize, horizon: f64, json: bool) -> Result<(), Failure> {
    let g = Gains::new(rho, order, horizon).map_err(bad_input)?;
    if json {
        println!("{}", serde_json::to_string(&g).map_err(failed)?);
    } else {
        println!(
            "NGPC gains for rho = {}, r = {}, T = {} s (ERRATA E1: first row of M1^-1 M2)",
            g.rho, g.order, g.horizon_s
        );
        println!("{:>4}  {:>24}", "i", "k_i");
        for (i, k) in g.k.iter().enumerate() {
            println!("{:>4}  {:>24.17e}", i, k);
        }
        println!("{:>4}  {:>24}", g.rho, "1 (k_rho)");
        println!("error polynomial poles: {}", g.poles_string());
        println!(
            "Hurwitz: {}",
            if g.hurwitz {
                "yes"
            } else {
                "NO: the error dynamics are unstable"
            }
        );
    }
    Ok(())
}

fn run(
    path: &Path,
    plants: Vec<PlantKind>,
    only: Vec<String>,
    out: &Outputs,
) -> Result<(), Failure> {
    let sc = Scenario::load(path).map_err(bad_input)?;
    let recording = match (&out.connect, &out.save) {
        (Some(url), _) => Some(Sink::Connect(if url.is_empty() {
            None
        } else {
            Some(url.clone())
        })),
        (None, Some(p)) => Some(Sink::File(p.clone())),
        (None, None) => None,
    };
    let job = Job {
        plants,
        only,
        duration_s: out.duration,
        outputs: runs::Outputs {
            recording,
            summary: out.summary.clone(),
            csv: out.csv.clone(),
        },
    };
    let done = runs::execute(&sc, &job).map_err(|e| Failure {
        code: e.exit_code(),
        message: e.to_string(),
    })?;
    print_table(&sc, &done.summaries);
    if let Some(p) = &done.recording {
        println!("recording: {}", p.display());
        if out.spawn {
            spawn_viewer(p);
        }
    }
    Ok(())
}

fn spawn_viewer(path: &Path) {
    match std::process::Command::new("rerun").arg(path).spawn() {
        Ok(_) => println!("viewer: started `rerun {}`", path.display()),
        Err(e) => {
            eprintln!(
                "warning: could not start the Rerun viewer ({e}); the recording is saved at {}.\n\
                 Install the matching viewer (0.36.3) with one of:\n  \
                 pip install rerun-sdk==0.36.3\n  \
                 cargo install rerun-cli --version 0.36.3 --locked\n\
                 then open it with: rerun {}",
                path.display(),
                path.display()
            );
        }
    }
}

fn opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) => format!("{x:.prec$}"),
        None => "-".into(),
    }
}

fn print_table(sc: &Scenario, rows: &[Summary]) {
    println!(
        "scenario {} ({}), {} s, physics step {} s, control period {} s",
        sc.name,
        sc.source.display(),
        rows.first().map(|r| r.sim_time_s).unwrap_or(0.0),
        sc.step_s,
        sc.period_s()
    );
    let unit = rows.first().map(|r| r.output_unit.as_str()).unwrap_or("m");
    let y = if unit == "m" { "x" } else { "v" };
    println!(
        "{:<7} {:<16} {:>12} {:>12} {:>10} {:>10} {:>10} {:>11} {:>9} {:>10} {:>10}",
        "plant",
        "controller",
        format!("final {y} [{unit}]"),
        format!("ss |e| [{unit}]"),
        format!("peak [{unit}]"),
        "overshoot%",
        "settle [s]",
        format!("IAE [{unit}*s]"),
        "max|u|",
        "b_hat [N]",
        "b_true [N]"
    );
    for r in rows {
        println!(
            "{:<7} {:<16} {:>12.6e} {:>12.3e} {:>10.6} {:>10} {:>10} {:>11.4e} {:>9.3} {:>10} {:>10}",
            r.plant.name(),
            r.controller,
            r.metrics.final_output,
            r.metrics.steady_state_error,
            r.metrics.peak_output,
            opt(r.metrics.overshoot_pct, 2),
            opt(r.metrics.settling_time_s, 3),
            r.metrics.iae,
            r.metrics.max_abs_u,
            opt(r.metrics.final_disturbance_estimate_n, 4),
            opt(r.final_true_disturbance_n, 4),
        );
    }
}
