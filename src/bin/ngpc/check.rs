//! `ngpc check`: scenarios against their stored baselines (a table of the metrics that moved,
//! exit 1 when any did), or `--bless` to write them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ngpc_testbed::scenario::Scenario;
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
    let files = baseline_files(&args.scenarios, dir)?;
    let mut o = String::new();
    let mut moved = Vec::new();
    for f in &files {
        let m = check::check(f)?;
        let _ = writeln!(
            o,
            "{:<4} {}",
            if m.is_empty() { "ok" } else { "MOVED" },
            f.display()
        );
        moved.extend(m);
    }
    moved_table(&mut o, &moved);
    cli::emit(&o)?;
    if moved.is_empty() {
        Ok(())
    } else {
        Err(cli::failed(format!(
            "{} metric(s) moved beyond their tolerance",
            moved.len()
        )))
    }
}

fn bless(scenarios: &[PathBuf], dir: &Path) -> Result<(), Failure> {
    if scenarios.is_empty() {
        return Err(cli::bad_input("--bless needs the scenario files to bless"));
    }
    let mut o = String::new();
    for s in scenarios {
        let p = check::bless(s, dir)?;
        let _ = writeln!(o, "blessed {}", p.display());
    }
    cli::emit(&o)
}

/// The baselines to check: those of the scenarios named, or every `*.json` in `dir`, sorted.
fn baseline_files(scenarios: &[PathBuf], dir: &Path) -> Result<Vec<PathBuf>, Failure> {
    let files: Vec<PathBuf> = if scenarios.is_empty() {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| cli::bad_input(format!("{}: {e}", dir.display())))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        v.sort();
        v
    } else {
        scenarios
            .iter()
            .map(|s| {
                Scenario::load(s)
                    .map(|sc| check::baseline_path(dir, &sc))
                    .map_err(cli::bad_input)
            })
            .collect::<Result<_, _>>()?
    };
    if files.is_empty() {
        return Err(cli::bad_input(format!("{}: no baselines", dir.display())));
    }
    Ok(files)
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
