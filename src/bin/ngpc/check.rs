//! `ngpc check`: scenarios against their stored baselines (a table of the metrics that moved,
//! exit 1 when any did), or `--bless` to write them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ngpc_testbed::run;
use ngpc_testbed::study::check::{self, Moved};

use crate::cli::{self, Failure};

pub const EXAMPLES: &str = "Examples:\n  ngpc check --baseline models/baselines            # every baseline there\n  ngpc check models/scenarios/default.toml --baseline models/baselines\n  ngpc check models/scenarios/*.toml --baseline models/baselines --bless";

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Scenarios to check (default: every baseline in the folder).
    scenarios: Vec<PathBuf>,
    /// The folder of baseline files (one JSON per scenario).
    #[arg(long, value_name = "DIR")]
    baseline: PathBuf,
    /// Write (or update) the baselines instead of checking them.
    #[arg(long)]
    bless: bool,
}

pub fn exec(args: CheckArgs) -> Result<(), Failure> {
    let dir = args.baseline.as_path();
    if args.bless {
        return bless(&args.scenarios, dir);
    }
    let interrupt = cli::catch_signals()?;
    let plan = check::plan_check(&args.scenarios, dir)?;
    // Each baseline's line as it is checked; a closed stdout does not stop the check, and
    // does not hide what moved or an interrupt.
    let mut emitted = Ok(());
    let mut each = |f: &Path, m: &[Moved]| {
        if emitted.is_ok() {
            let ok = if m.is_empty() { "ok" } else { "MOVED" };
            emitted = cli::emit(&format!("{ok:<4} {}\n", f.display()));
        }
    };
    let done = check::check_all(&plan, Some(&interrupt), &mut each)?;
    let checked = done.results.len();
    let moved: Vec<Moved> = done.results.into_iter().flat_map(|(_, m)| m).collect();
    let mut o = String::new();
    moved_table(&mut o, &moved);
    if emitted.is_ok() {
        emitted = cli::emit(&o);
    }
    if let Some(sig) = done.interrupted {
        eprintln!(
            "interrupted by {}: {} of {} baselines checked ({} metric(s) moved), the rest not run",
            run::signal_name(sig),
            checked,
            done.planned,
            moved.len()
        );
        return Err(cli::interrupted(sig));
    }
    if !moved.is_empty() {
        return Err(cli::failed(format!(
            "{} metric(s) moved beyond their tolerance",
            moved.len()
        )));
    }
    emitted
}

/// `--bless`: every scenario run, then all their baselines written, or none.
fn bless(scenarios: &[PathBuf], dir: &Path) -> Result<(), Failure> {
    let interrupt = cli::catch_signals()?;
    let done = check::bless_all(scenarios, dir, Some(&interrupt))?;
    if let Some(sig) = done.interrupted {
        eprintln!(
            "interrupted by {}: {} of {} scenarios run, none blessed (every baseline is as it was)",
            run::signal_name(sig),
            done.run,
            done.planned
        );
        return Err(cli::interrupted(sig));
    }
    let mut o = String::new();
    for p in &done.written {
        let _ = writeln!(o, "blessed {}", p.display());
    }
    cli::emit(&o)
}

/// The metrics that moved, one line each, after a blank line; nothing when none did.
fn moved_table(o: &mut String, moved: &[Moved]) {
    if moved.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "\n{:<18} {:<7} {:<16} {:<30} {:>24} {:>24}  allowed",
        "scenario", "plant", "controller", "metric", "baseline", "now"
    );
    for m in moved {
        let _ = writeln!(
            o,
            "{:<18} {:<7} {:<16} {:<30} {:>24} {:>24}  {}",
            m.scenario, m.plant, m.controller, m.metric, m.baseline, m.now, m.allowed
        );
    }
}
