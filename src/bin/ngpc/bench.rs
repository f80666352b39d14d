//! `ngpc bench`: parses its flags and prints what `ngpc_testbed::study::bench` measures.

use ngpc_testbed::app::bench::{self as app_bench, RssReport};
use ngpc_testbed::run::{Interrupt, signal_name};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::scenario::arm::ArmScenario;
use ngpc_testbed::study::arm_bench::{self, ArmReport};
use ngpc_testbed::study::bench::{self, BenchError, BenchOptions, Report};

use crate::cli::{self, Failure};

pub const EXAMPLES: &str = "Examples:\n  ngpc bench\n  ngpc bench --json --steps 200000";

// Arguments of `ngpc bench` (a plain comment: the variant's doc comment is the help text).
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Closed-loop steps per repetition (engine; the model plant runs 20 times as many, and
    /// each update-time measurement as many updates).
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u64).range(1000..=100_000_000), conflicts_with = "rss")]
    steps: u64,
    /// Repetitions; the median is reported.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=100), conflicts_with = "rss")]
    repeat: u32,
    /// The scenario (default: the built-in default scenario): its first controller runs the
    /// closed loops, on the plants the scenario runs on; every controller kind its model takes
    /// is timed.
    #[arg(long)]
    scenario: Option<std::path::PathBuf>,
    #[command(flatten)]
    set: cli::SetArgs,
    /// Instead: the peak resident memory of `ngpc run` over a long simulated run on the engine
    /// (the model plant for a formula model without `slider`), with the recording and the CSV,
    /// and with neither (`--no-save`); S simulated seconds.
    #[arg(long, value_name = "S", num_args = 0..=1, default_missing_value = "3600")]
    rss: Option<f64>,
}

/// The longest `--rss` run, in simulated s (the default hour is 3600; a day is the most).
const MAX_RSS_SECONDS: f64 = 86_400.0;

/// `ngpc bench`; any failure is exit 1 with its message, a signal 128 + its number (the runs
/// stopped, a child killed and reaped, the temporary folder removed).
pub fn exec(args: BenchArgs) -> Result<(), Failure> {
    // Bad input before any child or temporary folder: exit 2, as `run` refuses a duration.
    if let Some(seconds) = args.rss
        && !(seconds.is_finite() && seconds > 0.0 && seconds <= MAX_RSS_SECONDS)
    {
        return Err(cli::bad_input(format!(
            "--rss {seconds:e}: the simulated seconds must be finite, > 0 and <= {MAX_RSS_SECONDS}"
        )));
    }
    // The scenario too (the --rss child would refuse it only after the folder is made).
    let o = args.set.overridden(args.scenario.as_deref())?;
    let subject = if o.is_arm() {
        Measured::Arm(Box::new(o.arm_scenario()?))
    } else {
        Measured::Slider(Box::new(o.scenario()?))
    };
    let interrupt = cli::catch_signals()?;
    match run(&args, &subject, &interrupt) {
        Ok(()) => Ok(()),
        Err(BenchError::Interrupted(sig)) => {
            let kept = if args.rss.is_some() {
                "the child `ngpc run` killed and reaped, its temporary folder removed"
            } else {
                "the run at hand stopped, the temporary folder removed"
            };
            eprintln!(
                "interrupted by {}: nothing measured; {kept}",
                signal_name(sig)
            );
            Err(BenchError::Interrupted(sig).into())
        }
        Err(e) => Err(e.into()),
    }
}

/// What `ngpc bench` measures: a slider (or formula) scenario, or an arm's.
enum Measured {
    Slider(Box<Scenario>),
    Arm(Box<ArmScenario>),
}

fn run(args: &BenchArgs, sc: &Measured, interrupt: &Interrupt) -> Result<(), BenchError> {
    if let Some(seconds) = args.rss {
        let exe = std::env::current_exe()?;
        let plant = match sc {
            Measured::Slider(sc) => ngpc_testbed::app::plants::for_run(sc, &[])[0],
            Measured::Arm(_) => ngpc_testbed::plant::PlantKind::Engine,
        };
        let report = app_bench::rss(
            &exe,
            args.scenario.as_deref(),
            &args.set.set,
            plant,
            seconds,
            interrupt,
        )?;
        return Ok(print_rss(&report, args.json)?);
    }
    let options = BenchOptions {
        steps: args.steps,
        repeat: args.repeat,
    };
    match sc {
        Measured::Slider(sc) => Ok(print_report(
            &bench::measure(sc, options, interrupt)?,
            args.json,
        )?),
        Measured::Arm(sc) => Ok(print_arm_report(
            &arm_bench::measure(sc, options, interrupt)?,
            args.json,
        )?),
    }
}

/// An arm's report as one JSON object or as a table.
fn print_arm_report(r: &ArmReport, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(r)?);
        return Ok(());
    }
    println!(
        "ngpc bench: arm scenario {} ({} joints), controller {} ({}) in the closed loops, {} steps x {} (median)",
        r.scenario, r.joints, r.controller, r.controller_kind, r.steps, r.repeat
    );
    println!(
        "  engine closed loop, recording off : {:>12.0} steps/s ({:.2} µs a step)",
        r.engine_steps_per_s,
        1e6 / r.engine_steps_per_s
    );
    println!(
        "  engine closed loop, recording on  : {:>12.0} steps/s ({:+.1} % time)",
        r.engine_recorded_steps_per_s, r.recording_overhead_pct
    );
    match (r.model_steps_per_s, &r.model_refused) {
        (Some(m), _) => println!("  model plant closed loop           : {m:>12.0} steps/s"),
        (None, why) => println!(
            "  model plant: not measured: {}",
            why.as_deref().unwrap_or("refused")
        ),
    }
    for (k, v) in &r.controller_ns_per_update {
        println!("  {k:<16} update              : {v:>12.1} ns");
    }
    Ok(())
}

/// The memory report as one JSON object or as three lines.
fn print_rss(r: &RssReport, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string(r)?);
    } else {
        let (bare, t_bare, with, t_with) = (
            r.peak_rss_mib_no_outputs,
            r.wall_s_no_outputs,
            r.peak_rss_mib_recording_and_csv,
            r.wall_s_recording_and_csv,
        );
        println!(
            "ngpc bench --rss: {} s simulated on the {} plant (ngpc run)",
            r.simulated_s, r.plant
        );
        println!("  --no-save               : peak RSS {bare:>8.1} MiB ({t_bare:.1} s)");
        println!(
            "  recording + CSV         : peak RSS {with:>8.1} MiB ({t_with:.1} s; recording {:.0} MiB, CSV {:.0} MiB)",
            r.recording_mib, r.csv_mib
        );
    }
    Ok(())
}

/// The report as one JSON object or as a table.
fn print_report(report: &Report, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(report)?);
        return Ok(());
    }
    println!(
        "ngpc bench: scenario {}, controller {} ({}) in the closed loops, {} steps x {} (median)",
        report.scenario, report.controller, report.controller_kind, report.steps, report.repeat
    );
    match (
        report.engine_steps_per_s,
        report.engine_joint_locked_steps_per_s,
        report.engine_batch_slider_steps_per_s,
        report.engine_recorded_steps_per_s,
    ) {
        (Some(single), Some(old), Some(batch), Some(recorded)) => {
            let or_nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
            println!("  engine closed loop, recording off : {single:>12.0} steps/s");
            println!(
                "  engine, old joint-locked build    : {old:>12.0} steps/s (new is {:.2}x)",
                or_nan(report.engine_speedup_over_joint_locked)
            );
            println!(
                "  8 independent runs, 2 threads / 1 : {:>12.2}x",
                or_nan(report.parallel_speedup)
            );
            println!(
                "  engine batch of {} sliders         : {batch:>12.0} slider-steps/s ({:.2}x one alone)",
                report.engine_batch_sliders,
                or_nan(report.engine_batch_over_single)
            );
            println!(
                "  engine closed loop, recording on  : {recorded:>12.0} steps/s ({:+.1} % time)",
                or_nan(report.recording_overhead_pct)
            );
        }
        _ => println!(
            "  engine: not measured (the scenario runs on the model plant only: a formula model \
             without `slider`)"
        ),
    }
    println!(
        "  model plant closed loop           : {:>12.0} steps/s",
        report.model_steps_per_s
    );
    for (k, v) in &report.controller_ns_per_update {
        println!("  {k:<16} update + commit     : {v:>12.1} ns");
    }
    for (k, why) in &report.controllers_refused {
        println!("  {k:<16} not measured        : {why}");
    }
    // The same laws on the Duffing slider written as formulas (models/scenarios/formula-duffing.toml).
    for (k, v) in &report.formula_controller_ns_per_update {
        println!("  {k:<16} on formula-duffing  : {v:>12.1} ns");
    }
    Ok(())
}
