//! `ngpc check`: scenarios against their stored baselines (a table of the metrics that moved,
//! the largest first, exit 1 when any did), or `--bless` to write them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ngpc_testbed::run;
use ngpc_testbed::study::check::{self, CheckResult, Moved};

use crate::cli::{self, Failure};
use ngpc_testbed::input::Sig;

pub const EXAMPLES: &str = "Examples:\n  ngpc check --baseline models/baselines            # every baseline there\n  ngpc check models/scenarios/default.toml --baseline models/baselines\n  ngpc check models/scenarios/*.toml --baseline models/baselines --bless\n  ngpc check models/scenarios/coulomb-friction.toml --set plant.coulomb_n=0.3 --baseline my-baselines --bless";

/// The most moves the table shows (about one screen); the rest are counted.
const SHOWN_MOVES: usize = 20;

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Scenarios to check (default: every baseline in the folder).
    scenarios: Vec<PathBuf>,
    /// The folder of baseline files (one JSON per scenario).
    #[arg(long, value_name = "DIR")]
    baseline: PathBuf,
    /// Write (or update) the baselines instead of checking them (with --set: every scenario
    /// blessed with those overrides, stored in its baseline, so its check runs with them too).
    #[arg(long)]
    bless: bool,
    // --set KEY=VALUE, with --bless only.
    #[command(flatten)]
    set: cli::SetArgs,
}

pub fn exec(args: CheckArgs) -> Result<(), Failure> {
    let dir = args.baseline.as_path();
    if args.bless {
        return bless(&args.scenarios, dir, &args.set);
    }
    if let Some(first) = args.set.set.first() {
        return Err(cli::bad_input(format!(
            "--set {first}: goes with --bless only (a baseline stores the overrides it was \
             blessed with, and its check runs with them)"
        )));
    }
    let interrupt = cli::catch_signals()?;
    let plan = check::plan_check(&args.scenarios, dir)?;
    // Each baseline's line as it is checked; a closed stdout does not stop the check, and
    // does not hide what moved or an interrupt.
    let mut emitted = Ok(());
    // How far it is, on stderr and only on a terminal (indicatif draws nothing into a pipe or
    // a file), the baselines' lines printed above it.
    let bar = indicatif::ProgressBar::new(plan.len() as u64);
    bar.set_style(crate::progress::style(
        "{bar:40} {pos}/{len} baselines checked, ETA {eta}",
    ));
    let mut each = |r: &CheckResult| {
        if emitted.is_ok() {
            let ok = if r.moved.is_empty() { "ok" } else { "MOVED" };
            let note = if r.changed {
                "  (the scenario changed since it was blessed)"
            } else {
                ""
            };
            emitted = bar.suspend(|| cli::emit(&format!("{ok:<4} {}{note}\n", r.path.display())));
        }
        bar.inc(1);
    };
    let done = check::check_all(&plan, Some(&interrupt), &mut each);
    bar.finish_and_clear();
    let done = done?;
    let checked = done.results.len();
    let named = |keep: fn(&CheckResult) -> bool| -> Vec<String> {
        let r = done.results.iter().filter(|r| keep(r));
        r.map(|r| r.path.display().to_string()).collect()
    };
    let changed = named(|r| r.changed);
    let moved_in = named(|r| !r.moved.is_empty());
    let mut moved: Vec<Moved> = done.results.into_iter().flat_map(|r| r.moved).collect();
    check::worst_first(&mut moved);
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
    if !changed.is_empty() {
        eprintln!(
            "warning: the scenario changed since it was blessed (its keys and values, its \
             --set or its URDF): {}; the check compared all the same, and a move may be the scenario's: \
             bless again if the change is intended",
            changed.join(", ")
        );
    }
    if !moved.is_empty() {
        return Err(cli::failed(format!(
            "{} metric(s) moved beyond their tolerance, in {}",
            moved.len(),
            moved_in.join(", ")
        )));
    }
    emitted
}

/// `--bless`: every scenario run, then all their baselines written, or none.
fn bless(scenarios: &[PathBuf], dir: &Path, set: &cli::SetArgs) -> Result<(), Failure> {
    let settings = set.settings()?;
    let interrupt = cli::catch_signals()?;
    let done = check::bless_all(scenarios, dir, &settings, Some(&interrupt))?;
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

/// The metrics that moved (in the order given: the largest first), one line each, after a
/// blank line, at most [`SHOWN_MOVES`] and the number of the rest; nothing when none did.
fn moved_table(o: &mut String, moved: &[Moved]) {
    if moved.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "\n{:<18} {:<7} {:<16} {:<28} {:>23} {:>23} {:>10} {:>11} {:>11}",
        "scenario",
        "plant",
        "controller",
        "metric",
        "baseline",
        "now",
        "rel change",
        "abs bound",
        "|now-b|/bd"
    );
    let _ = writeln!(
        o,
        "(rel change: (now - baseline)/|baseline|; abs bound: the tolerance, abs + rel·max(|baseline|, |now|), in the metric's unit; the last column how many bounds it moved, which orders the table)"
    );
    for m in moved.iter().take(SHOWN_MOVES) {
        // How many times its bound it moved (what orders the table); `-` for a run, a status
        // or a metric that appeared or vanished.
        let times = if m.excess.is_finite() {
            Sig::digits(m.excess, 2).to_string()
        } else {
            "-".into()
        };
        // Two numbers to the digits that tell them apart (the JSON keeps every digit).
        let (baseline, now) = match (m.baseline.parse::<f64>(), m.now.parse::<f64>()) {
            (Ok(a), Ok(b)) => {
                let (a, b) = Sig::apart(a, b);
                (a.to_string(), b.to_string())
            }
            _ => (m.baseline.clone(), m.now.clone()),
        };
        let _ = writeln!(
            o,
            "{:<18} {:<7} {:<16} {:<28} {:>23} {:>23} {:>10} {:>11} {:>11}",
            m.scenario, m.plant, m.controller, m.metric, baseline, now, m.change, m.bound, times
        );
    }
    if moved.len() > SHOWN_MOVES {
        let _ = writeln!(o, "… and {} more", moved.len() - SHOWN_MOVES);
    }
}
