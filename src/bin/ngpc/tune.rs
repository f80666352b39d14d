//! `ngpc tune`: the step-response look-up tables per (rho, r) in units of T, or the (r, T)
//! that meet an overshoot and settling specification.

use std::fmt::Write as _;

use std::path::PathBuf;

use ngpc_testbed::study::tune::scenario::{self as on_scenario, DEFAULT_MARGIN_PCT};
use ngpc_testbed::study::tune::{self, Choice, StepShape};

use crate::cli::{self, Failure};
use ngpc_testbed::input::{Num, Sig};

pub const EXAMPLES: &str = "Examples:\n  ngpc tune --rho 2\n  ngpc tune --rho 2 --overshoot-max 5 --settling-s 0.8\n  ngpc tune --json\n  ngpc tune --scenario models/scenarios/default.toml\n  ngpc tune --scenario models/scenarios/coulomb-friction.toml --settling-s 1 --overshoot-max 5\n  ngpc tune --scenario models/scenarios/coulomb-friction.toml --set controller[pid-predictive].start=bumpless --settling-s 1";

#[derive(clap::Args, Debug)]
pub struct TuneArgs {
    /// Relative degree (1..=8; default: 1 to 4; with --scenario: its model's).
    #[arg(long, conflicts_with = "scenario", value_parser = clap::value_parser!(u8).range(1..=8))]
    rho: Option<u8>,
    /// Largest control order r in the table (0..=16).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u8).range(0..=16))]
    max_order: u8,
    /// With --settling-s: the largest overshoot allowed, % (finite, >= 0; default: no bound).
    #[arg(long, value_name = "PCT", requires = "settling_s", value_parser = overshoot_pct, allow_negative_numbers = true)]
    overshoot_max: Option<f64>,
    /// The 2 % settling time wanted, s (finite, > 0, and giving a T whose gains `ngpc gains`
    /// accepts): lists the (r, T) that meet it, best first.
    #[arg(long, value_name = "S", value_parser = settling_s, allow_negative_numbers = true)]
    settling_s: Option<f64>,
    /// The table for this scenario: its model's rho, each of its controllers tuned by (r, T)
    /// run on its plants, the measured overshoot and settling beside the table's, and warnings
    /// for friction and effort the table cannot see. With --settling-s: every (r, T) meeting
    /// the spec less --margin, each checked on the plants, and the best per controller.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    #[command(flatten)]
    set: cli::SetArgs,
    /// With --scenario --settling-s: the safety margin on the settling time, % (0 <= PCT <
    /// 100): the design aims at settling within (1 - PCT/100)·S, the runs must meet S.
    #[arg(long, value_name = "PCT", default_value_t = DEFAULT_MARGIN_PCT, requires = "scenario", value_parser = margin_pct, allow_negative_numbers = true)]
    margin: f64,
    /// With --scenario: run on this plant (repeatable; default: every plant the scenario runs
    /// on).
    #[arg(long = "plant", value_name = "PLANT", requires = "scenario")]
    plants: Vec<cli::PlantArg>,
    /// With --scenario: threads for the runs (0: one per core).
    #[arg(long, default_value_t = 0, value_name = "N", requires = "scenario")]
    threads: usize,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// `--margin PCT`: a finite percentage in [0, 100).
fn margin_pct(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..100.0).contains(&v) => Ok(v),
        _ => Err("the safety margin must be a percentage >= 0 and < 100".into()),
    }
}

/// `--overshoot-max PCT`: a finite percentage >= 0 (clap names the flag in its error).
fn overshoot_pct(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err("the overshoot bound must be a finite percentage >= 0".into()),
    }
}

/// `--settling-s S`: a finite time > 0 in s (whether its T gives usable gains is checked
/// per (rho, r) by [`tune::choose`]).
fn settling_s(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err("the 2 % settling time must be finite and > 0 s".into()),
    }
}

pub fn exec(args: TuneArgs) -> Result<(), Failure> {
    if !args.set.set.is_empty() && args.scenario.is_none() {
        return Err(cli::bad_input(
            "--set overrides a key of the scenario: it needs --scenario FILE",
        ));
    }
    if let Some(path) = &args.scenario {
        return scenario_table(path, &args);
    }
    let rhos: Vec<usize> = match args.rho {
        Some(r) => vec![r as usize],
        None => (1..=4).collect(),
    };
    let max_order = args.max_order as usize;
    if let Some(s) = args.settling_s {
        return choices(&rhos, max_order, args.overshoot_max, s, args.json);
    }
    let mut tables = Vec::new();
    for r in &rhos {
        tables.push(tune::table(*r, max_order).map_err(cli::bad_input)?);
    }
    let o = if args.json {
        serde_json::to_string_pretty(&tables.concat()).map_err(cli::failed)? + "\n"
    } else {
        shape_tables(&tables)
    };
    cli::emit(&o)
}

/// `--scenario FILE [--settling-s S [--overshoot-max PCT] [--margin PCT]]`.
fn scenario_table(path: &std::path::Path, args: &TuneArgs) -> Result<(), Failure> {
    if ngpc_testbed::app::arm::is_arm_file(path) {
        return arm_table(path, args);
    }
    let sc = args.set.load(Some(path))?;
    for w in &sc.warnings {
        eprintln!("warning: {w}");
    }
    let plants = ngpc_testbed::app::plants::for_tune(&sc, &cli::plants(&args.plants), path)?;
    let req = on_scenario::Request {
        scenario: &sc,
        plants,
        spec: args.settling_s.map(|settling_s| on_scenario::Spec {
            settling_s,
            overshoot_max_pct: args.overshoot_max,
            margin_pct: args.margin,
        }),
        max_order: args.max_order as usize,
        threads: args.threads,
    };
    let report = crate::progress::during("runs", || on_scenario::scenario_table(&req))?;
    let text = report.text();
    show(
        &report,
        &report.warnings,
        &report.recommended,
        text,
        path,
        args,
    )
}

/// A `tune --scenario` report printed: its warnings on stderr, then the JSON, or the table
/// with the command that applies its recommendations.
fn show(
    report: &impl serde::Serialize,
    warnings: &[String],
    recommended: &[on_scenario::Recommendation],
    text: String,
    path: &std::path::Path,
    args: &TuneArgs,
) -> Result<(), Failure> {
    for w in warnings {
        eprintln!("warning: {w}");
    }
    if args.json {
        return cli::emit(&(serde_json::to_string_pretty(report).map_err(cli::failed)? + "\n"));
    }
    let picks: Vec<(&str, Option<usize>, Option<f64>)> = recommended
        .iter()
        .map(|r| (r.controller.as_str(), r.order, r.horizon_s))
        .collect();
    cli::emit(&(text + &apply_line(path, &args.set.set, &picks)))
}

/// The command that runs the scenario with every recommendation applied: the user's own
/// `--set` arguments, then each recommended controller's order and horizon, ready to paste
/// (empty when nothing is recommended).
fn apply_line(
    path: &std::path::Path,
    own: &[String],
    picks: &[(&str, Option<usize>, Option<f64>)],
) -> String {
    let mut sets: Vec<String> = own.to_vec();
    for (label, order, horizon) in picks {
        if let (Some(r), Some(t)) = (order, horizon) {
            sets.push(format!("controller[{label}].order={r}"));
            sets.push(format!("controller[{label}].horizon_s={}", Num(*t)));
        }
    }
    if sets.len() == own.len() {
        return String::new();
    }
    let quote = |s: &str| {
        if s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "._-/=:,".contains(c))
        {
            s.to_owned()
        } else {
            format!("'{}'", s.replace('\'', "'\\''"))
        }
    };
    let mut line = format!("apply: ngpc run {}", quote(&path.display().to_string()));
    for s in &sets {
        line += &format!(" --set {}", quote(s));
    }
    line + "\n"
}

/// `--settling-s S [--overshoot-max PCT]`: the (r, T) meeting them for each rho, best first.
fn choices(
    rhos: &[usize],
    max_order: usize,
    overshoot_max: Option<f64>,
    settling_s: f64,
    json: bool,
) -> Result<(), Failure> {
    let s = settling_s;
    // Both ranges were checked by clap; no bound is an infinite one.
    let max = overshoot_max.unwrap_or(f64::INFINITY);
    let mut all = Vec::new();
    for r in rhos {
        all.extend(tune::choose(*r, max_order, max, s).map_err(|e| match e {
            e @ tune::TuneError::Horizon { .. } => cli::bad_input(format!("--settling-s: {e}")),
            e => cli::bad_input(e),
        })?);
    }
    let o = if json {
        serde_json::to_string_pretty(&all).map_err(cli::failed)? + "\n"
    } else {
        choice_table(&all, max, s)
    };
    cli::emit(&o)
}

fn choice_table(all: &[Choice], overshoot_max: f64, settling_s: f64) -> String {
    let mut o = String::new();
    let bound = if overshoot_max.is_finite() {
        format!("overshoot <= {} %", num(overshoot_max))
    } else {
        "any overshoot".to_owned()
    };
    let _ = writeln!(
        o,
        "(r, T) meeting {bound} and 2 % settling <= {} s, best (smallest k0 at T) first",
        num(settling_s)
    );
    let _ = writeln!(
        o,
        "{:>4} {:>3} {:>10} {:>11} {:>10} {:>10}  gains at T",
        "rho", "r", "T [s]", "overshoot%", "settle [s]", "rise [s]"
    );
    for c in all {
        let t = c.horizon_s;
        let k: Vec<String> = c
            .gains_at_horizon()
            .iter()
            .map(|k| Sig::new(*k).to_string())
            .collect();
        let _ = writeln!(
            o,
            "{:>4} {:>3} {:>10} {:>11} {:>10} {:>10}  [{}]",
            c.shape.rho,
            c.shape.order,
            Sig::new(t),
            Sig::new(c.shape.overshoot_pct),
            Sig::new(c.settling_s),
            Sig::new(c.rise_s),
            k.join(", ")
        );
    }
    if all.is_empty() {
        let _ = writeln!(o, "(none: relax the overshoot bound)");
    }
    o
}

/// A number as the user typed it (1e300 is not 301 digits).
fn num(v: f64) -> String {
    Num(v).to_string()
}

/// One table per rho of the step response's shape, times in units of T.
fn shape_tables(tables: &[Vec<StepShape>]) -> String {
    let mut o = String::new();
    for t in tables {
        let Some(first) = t.first() else { continue };
        let _ = writeln!(
            o,
            "rho = {}: step response of the nominal error dynamics, times in units of T",
            first.rho
        );
        let _ = writeln!(
            o,
            "{:>3} {:>11} {:>12} {:>10}",
            "r", "overshoot%", "settle 2%/T", "rise/T"
        );
        for s in t {
            let _ = writeln!(
                o,
                "{:>3} {:>11} {:>12} {:>10}",
                s.order,
                Sig::new(s.overshoot_pct),
                Sig::new(s.settling_per_t),
                Sig::new(s.rise_per_t)
            );
        }
    }
    o
}

/// `--scenario ARM.toml`: the arm's table, its worst joint per run.
fn arm_table(path: &std::path::Path, args: &TuneArgs) -> Result<(), Failure> {
    use ngpc_testbed::study::tune::arm;
    let settings = args.set.settings()?;
    let asked = cli::plants(&args.plants);
    let plants = if asked.is_empty() {
        vec![ngpc_testbed::plant::PlantKind::Engine]
    } else {
        ngpc_testbed::app::plants::once(asked)
    };
    let report = crate::progress::during("runs", || {
        arm::arm_table(&arm::ArmRequest {
            path,
            settings: &settings,
            plants,
            spec: args.settling_s.map(|settling_s| on_scenario::Spec {
                settling_s,
                overshoot_max_pct: args.overshoot_max,
                margin_pct: args.margin,
            }),
            max_order: args.max_order as usize,
        })
    })?;
    let text = report.text();
    show(
        &report,
        &report.warnings,
        &report.recommended,
        text,
        path,
        args,
    )
}
