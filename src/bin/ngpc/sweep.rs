//! `ngpc sweep`: a grid and/or Monte Carlo study with a progress bar, its rows written as
//! CSV/JSON and the first of them printed; `ngpc sweep merge` joins shard CSVs.

use std::fmt::Write as _;
use std::path::PathBuf;

use ngpc_testbed::input::Sig;
use ngpc_testbed::run;
use ngpc_testbed::study::sweep::{self, Progress};

use crate::cli::{self, Failure, PlantArg};

pub const EXAMPLES: &str = "Examples:\n  ngpc sweep models/scenarios/coulomb-friction.toml --set plant.coulomb_n=0:0.5:11 --plant engine --plant model --csv b0.csv\n  ngpc sweep models/scenarios/model-error.toml --set plant.scale=0.7,0.85,1,1.15,1.3 --json scale.json\n  ngpc sweep models/scenarios/default.toml --set 'plant.mass_kg~normal(1,0.05)' --monte-carlo 100 --csv mc.csv\n  ngpc sweep models/scenarios/default.toml --set controller.horizon_s=0.5:2:4 --shard 1/4 --csv part1.csv\n  ngpc sweep merge part1.csv part2.csv part3.csv part4.csv --csv all.csv";

/// Rows printed to stdout; the outputs hold all of them.
const SHOWN_ROWS: usize = 50;

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// The scenario file (or `merge` followed by shard CSV files).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// KEY=SPEC (start:stop:count, a,b,c, or a value) or KEY~normal(m,s) / KEY~uniform(a,b).
    #[arg(long = "set", value_name = "KEY=SPEC")]
    settings: Vec<String>,
    /// Monte Carlo runs per grid point (the distributions are drawn per run; default none).
    #[arg(long, value_name = "N")]
    monte_carlo: Option<usize>,
    /// Plant(s); repeat for both (default engine; model for a formula model without `slider`).
    #[arg(long, value_enum)]
    plant: Vec<PlantArg>,
    /// Only the K-th of N deterministic slices of the sweep ("K/N"); "auto" in a Slurm array
    /// task (SLURM_ARRAY_TASK_ID, _MIN, _STEP, _COUNT), "auto/N" in a Kubernetes Indexed Job
    /// (JOB_COMPLETION_INDEX, 0-based). `{shard}` in an output's path is replaced by K.
    #[arg(long, value_name = "K/N|auto[/N]")]
    shard: Option<String>,
    /// Write the rows as CSV.
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Write the rows as JSON.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Keep each variant's recording and run CSV in this folder (`<scenario>-v<index>.rrd`, `.csv`; `ngpc plot SWEEP.csv --variant K --record DIR` draws them).
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Threads (default 0: one per core); the rows do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(0..=256))]
    threads: Option<u16>,
    /// `run`'s flag, taken to say what a sweep does instead.
    #[arg(long, hide = true)]
    no_save: bool,
}

pub fn exec(args: SweepArgs) -> Result<(), Failure> {
    if args.no_save {
        return Err(cli::bad_input(
            "--no-save: a sweep writes no recording unless asked: it records each variant only \
             with --record DIR; drop --no-save",
        ));
    }
    if args
        .inputs
        .first()
        .is_some_and(|p| p.as_os_str() == "merge")
    {
        return merge(&args);
    }
    let [scenario] = args.inputs.as_slice() else {
        return Err(cli::bad_input(
            "sweep takes one scenario file (or `merge` and shard files)",
        ));
    };
    // The shard is checked before the settings, as it always was: the first error reported.
    let shard = args
        .shard
        .as_deref()
        .map(|s| {
            ngpc_testbed::app::sweep::parse_shard(s, &|name| std::env::var(name).ok())
                .map_err(cli::bad_input)
        })
        .transpose()?;
    let slice = |p: Option<PathBuf>| p.map(|p| ngpc_testbed::app::sweep::shard_path(&p, shard));
    let sw = ngpc_testbed::app::sweep::sweep_of(ngpc_testbed::app::sweep::Request {
        scenario,
        settings: &args.settings,
        monte_carlo: args.monte_carlo.unwrap_or(0),
        plants: &cli::plants(&args.plant),
        shard,
        threads: args.threads.map_or(0, usize::from),
        interrupt: cli::catch_signals()?,
        outputs: sweep::SweepOutputs {
            csv: slice(args.csv),
            json: slice(args.json),
            record: slice(args.record),
        },
        keep_rows: SHOWN_ROWS,
    })?;
    let bar = indicatif::ProgressBar::new(0);
    let style = |what: &str| {
        crate::progress::style(&format!(
            "{{bar:40}} {{pos}}/{{len}} variants {what}, {{rate}}, ETA {{eta}}"
        ))
    };
    let done = sweep::run(&sw, &|p| match p {
        Progress::Checking(n) | Progress::Running(n) => {
            bar.set_style(style(if matches!(p, Progress::Checking(_)) {
                "checked"
            } else {
                "run"
            }));
            bar.set_length(n as u64);
            bar.set_position(0);
        }
        Progress::Checked | Progress::Ran => bar.inc(1),
    })?;
    bar.finish_and_clear();
    let emitted = cli::emit(&shown_rows(&done));
    if let Some(sig) = done.interrupted {
        eprintln!("{}", interrupted_note(sig, &done));
        return Err(cli::interrupted(sig));
    }
    emitted?;
    match done.failures() {
        Some(what) => Err(cli::failed(what)),
        None => Ok(()),
    }
}

/// `sweep merge SHARDS… --csv OUT`: the flags of a sweep that runs are refused (a merge runs
/// nothing; each shard already says which sweep it is of).
fn merge(args: &SweepArgs) -> Result<(), Failure> {
    let given = [
        ("--set", !args.settings.is_empty()),
        ("--monte-carlo", args.monte_carlo.is_some()),
        ("--plant", !args.plant.is_empty()),
        ("--shard", args.shard.is_some()),
        ("--json", args.json.is_some()),
        ("--record", args.record.is_some()),
        ("--threads", args.threads.is_some()),
    ];
    if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
        return Err(cli::bad_input(format!(
            "sweep merge takes shard files and --csv OUT only; {flag} is for the sweep that \
             wrote the shards"
        )));
    }
    let out = args
        .csv
        .as_deref()
        .ok_or_else(|| cli::bad_input("sweep merge needs --csv OUT"))?;
    let m = sweep::merge(&args.inputs[1..], out)?;
    cli::emit(&format!(
        "{} shards merged: {} variants, {} rows in {}\n",
        m.shards,
        m.variants,
        m.rows,
        out.display()
    ))
}

/// What an interrupted sweep kept.
fn interrupted_note(sig: i32, done: &sweep::SweepDone) -> String {
    let sig = run::signal_name(sig);
    if done.started == 0 && done.row_count == 0 {
        return format!("interrupted by {sig} before any variant ran: nothing written");
    }
    format!(
        "interrupted by {sig}: {} of {} variants started; the outputs keep their {} rows \
         ({} ok, {} interrupted, the unfinished marked `interrupted` in their status); the {} \
         variants not started are not in them",
        done.started,
        done.variants,
        done.row_count,
        done.count(run::Status::Ok),
        done.count(run::Status::Interrupted),
        done.variants - done.started
    )
}

/// The count line and the first [`SHOWN_ROWS`] rows: swept values, plant, controller, ss |e|.
fn shown_rows(done: &sweep::SweepDone) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{} variants, {} rows", done.variants, done.row_count);
    for r in &done.rows {
        let v: Vec<String> = r.values.iter().map(|(k, x)| format!("{k}={x}")).collect();
        let m = r.summary.metrics.as_ref();
        // An arm's rows are per joint: the joint beside the controller.
        let who = if r.summary.model == ngpc_testbed::scenario::arm::ARM_MODEL_KIND {
            format!("{} {}", r.summary.controller, r.summary.output)
        } else {
            r.summary.controller.clone()
        };
        let _ = writeln!(
            o,
            "{:>5} {:<40} {:<7} {:<16} ss |e| {}",
            r.variant,
            v.join(" "),
            r.summary.plant.name(),
            who,
            m.map_or("-".into(), |m| Sig::new(m.steady_state_error).to_string())
        );
    }
    if done.row_count > done.rows.len() {
        let _ = writeln!(
            o,
            "… ({} more rows in the outputs)",
            done.row_count - done.rows.len()
        );
    }
    o
}
