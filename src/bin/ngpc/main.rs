//! `ngpc`: the testbed's command line. Parsing and printing only; the work is in the library,
//! what a failure means (its exit code) in the app layer (`ngpc_app::Failure`). This file holds the command table; each subcommand is a file with its
//! arguments and an `exec` (run.rs: `exec_run`, `exec_compare`); what they share is in
//! [`cli`], the run summary table in [`table`].
//!
//! Exit codes (as the app layer decides them): 0 success; 2 bad input (usage, scenario, URDF, colliding outputs); 1 a run that
//! failed (diverged, non-finite state) or an output that could not be written; 130/143
//! stopped by SIGINT/SIGTERM (each command says on stderr what it kept).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// `eprintln!` for the whole binary (declared before the modules, so every one of them uses
/// it): std's panics when stderr is a closed pipe (`ngpc … 2>&1 | head -0`), which turns an
/// error's exit 2 into a panic's 101. This one writes through [`stderr_line`], which ignores
/// a failure to write: what cannot be said is lost, the exit code stays.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        $crate::stderr_line(format_args!($($arg)*))
    };
}

/// Writes one line to stderr; a closed pipe (or any other failure) is ignored.
fn stderr_line(args: std::fmt::Arguments<'_>) {
    use std::io::Write as _;
    let mut e = std::io::stderr().lock();
    let _ = e.write_fmt(args);
    let _ = e.write_all(b"\n");
    let _ = e.flush();
}

mod analyze;
mod arm;
mod bench;
mod check;
mod cli;
mod gains;
mod model;
mod plot;
mod progress;
mod run;
mod scenario;
mod shell;
mod sweep;
mod table;
mod tune;

#[derive(Parser, Debug)]
#[command(
    name = "ngpc",
    version,
    about = "Nonlinear PID predictive control on URDF sliders and arms in rapier, recorded for Rerun"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scenario: one run per (plant, controller), a recording, and a summary table.
    #[command(after_help = run::RUN_EXAMPLES)]
    Run(run::RunArgs),
    /// Every controller of a scenario on both plants, overlaid in one recording, with metrics.
    #[command(after_help = run::COMPARE_EXAMPLES)]
    Compare(run::CompareArgs),
    /// Print the NGPC gains k_0..k_{rho-1}, the error polynomial's poles and its stability.
    #[command(after_help = gains::EXAMPLES)]
    Gains(gains::GainsArgs),
    /// A study: a grid over scenario keys and/or Monte Carlo over distributions, one row per
    /// (variant, plant, controller); `ngpc sweep merge SHARD.csv... --csv OUT` joins shards.
    #[command(after_help = sweep::EXAMPLES)]
    Sweep(sweep::SweepArgs),
    /// A picture (PNG or SVG) of a run CSV (as the paper's Figures 5/6) or of a sweep CSV (a
    /// metric against the swept value, or a heat map for two swept keys).
    #[command(after_help = plot::EXAMPLES)]
    Plot(plot::PlotArgs),
    /// Regression baselines: run scenarios and compare every summary metric with its stored
    /// baseline (exit 1 when any moved beyond its tolerance), or --bless them.
    #[command(after_help = check::EXAMPLES)]
    Check(check::CheckArgs),
    /// The design look-up tables: the nominal error dynamics' step response per (rho, r) in
    /// units of T, or the (r, T) that meet a specification.
    #[command(after_help = tune::EXAMPLES)]
    Tune(tune::TuneArgs),
    /// A scenario's nominal model as the design's Step 1 sees it: its relative degrees found by
    /// automatic differentiation, n − ρ, and its Lie derivatives and gains at a state.
    #[command(after_help = model::EXAMPLES)]
    Model(model::ModelArgs),
    /// Each controller's loop at an operating point: gain, phase, delay and disk margins, the
    /// closed-loop poles and the frequency response, linearised exactly (AD).
    #[command(after_help = analyze::EXAMPLES)]
    Analyze(analyze::AnalyzeArgs),
    /// Closed-loop steps per second on both plants, with and without recording.
    #[command(after_help = bench::EXAMPLES)]
    Bench(bench::BenchArgs),
    /// A scenario resolved: its --set overrides spliced in, the program's defaults filled in and
    /// the URDF path written for where it goes, printed as TOML (or written with --out).
    #[command(after_help = scenario::EXAMPLES)]
    Scenario(scenario::ScenarioArgs),
    /// The completion script for a shell (bash, zsh, fish, powershell, elvish), on stdout.
    #[command(after_help = shell::COMPLETIONS_EXAMPLES)]
    Completions(shell::CompletionsArgs),
    /// The manual pages: `ngpc.1` on stdout, or every page into a folder (--out DIR).
    #[command(after_help = shell::MAN_EXAMPLES)]
    Man(shell::ManArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // `--help` and `--version` are clap "errors" printed to stdout: nothing wrong.
            let f = if e.use_stderr() {
                cli::bad_input("")
            } else {
                cli::Failure::quiet()
            };
            let _ = e.print();
            return ExitCode::from(f.code);
        }
    };
    let result = match cli.command {
        Command::Run(args) => run::exec_run(args),
        Command::Compare(args) => run::exec_compare(args),
        Command::Gains(args) => gains::exec(args),
        Command::Sweep(args) => sweep::exec(args),
        Command::Plot(args) => plot::exec(args),
        Command::Check(args) => check::exec(args),
        Command::Tune(args) => tune::exec(args),
        Command::Model(args) => model::exec(args),
        Command::Analyze(args) => analyze::exec(args),
        Command::Bench(args) => bench::exec(args),
        Command::Scenario(args) => scenario::exec(args),
        Command::Completions(args) => shell::completions(args),
        Command::Man(args) => shell::man(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            if !f.message.is_empty() {
                eprintln!("error: {}", f.message);
            }
            ExitCode::from(f.code)
        }
    }
}
