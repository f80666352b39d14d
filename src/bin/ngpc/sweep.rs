//! `ngpc sweep`: a grid and/or Monte Carlo study with a progress bar, its rows written as
//! CSV/JSON and the first of them printed; `ngpc sweep merge` joins shard CSVs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ngpc_testbed::run;
use ngpc_testbed::study::sweep::{self, Row};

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
    /// Monte Carlo runs per grid point (the distributions are drawn per run).
    #[arg(long, value_name = "N", default_value_t = 0)]
    monte_carlo: usize,
    /// Plant(s); repeat for both (default engine).
    #[arg(long, value_enum, default_values_t = [PlantArg::Engine])]
    plant: Vec<PlantArg>,
    /// Only the K-th of N deterministic slices of the sweep ("K/N").
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Write the rows as CSV.
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Write the rows as JSON.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Keep each variant's recording in this folder (`<scenario>-v<index>.rrd`).
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Threads (0: one per core); the rows do not depend on it.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=256))]
    threads: u16,
}

pub fn exec(args: SweepArgs) -> Result<(), Failure> {
    if args
        .inputs
        .first()
        .is_some_and(|p| p.as_os_str() == "merge")
    {
        let out = args
            .csv
            .ok_or_else(|| cli::bad_input("sweep merge needs --csv OUT"))?;
        let text = sweep::merge(&args.inputs[1..])?;
        return cli::write_file(&out, text.as_bytes());
    }
    let [scenario] = args.inputs.as_slice() else {
        return Err(cli::bad_input(
            "sweep takes one scenario file (or `merge` and shard files)",
        ));
    };
    // The shard is checked before the settings, as it always was: the first error reported.
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    let sw = sweep::Sweep {
        scenario: scenario.clone(),
        settings: args
            .settings
            .iter()
            .map(|a| sweep::parse_setting(a))
            .collect::<Result<_, _>>()?,
        monte_carlo: args.monte_carlo,
        plants: cli::plants(&args.plant),
        shard,
        threads: args.threads as usize,
        interrupt: Some(cli::catch_signals()?),
        record: args.record,
    };
    let n = sweep::count(&sw)?;
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} variants, {per_sec}, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let done = sweep::run(&sw, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let rows = &done.rows;
    write_rows(rows, args.csv.as_deref(), args.json.as_deref())?;
    let emitted = cli::emit(&shown_rows(n, rows));
    if let Some(sig) = done.interrupted {
        let complete = rows
            .iter()
            .filter(|r| r.summary.status == run::Status::Ok)
            .count();
        eprintln!(
            "interrupted by {}: {complete} of {} rows complete; the outputs keep every row, the unfinished ones marked `interrupted` or `skipped` in their status",
            run::signal_name(sig),
            rows.len()
        );
        return Err(cli::interrupted(sig));
    }
    emitted?;
    match done.failures() {
        Some(what) => Err(cli::failed(what)),
        None => Ok(()),
    }
}

/// `--shard K/N` with 1 <= K <= N.
fn parse_shard(s: &str) -> Result<(usize, usize), Failure> {
    let parsed = s
        .split_once('/')
        .and_then(|(k, n)| Some((k.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
    match parsed {
        Some((k, n)) if n >= 1 && (1..=n).contains(&k) => Ok((k, n)),
        _ => Err(cli::bad_input(format!(
            "--shard {s}: write K/N with 1 <= K <= N"
        ))),
    }
}

/// `--csv` and `--json`, each written whole or not at all.
fn write_rows(rows: &[Row], csv: Option<&Path>, json: Option<&Path>) -> Result<(), Failure> {
    if let Some(p) = csv {
        let mut buf = Vec::new();
        sweep::write_csv(rows, &mut buf).map_err(cli::failed)?;
        cli::write_file(p, String::from_utf8_lossy(&buf).as_bytes())?;
    }
    if let Some(p) = json {
        let text = serde_json::to_string_pretty(rows).map_err(cli::failed)? + "\n";
        cli::write_file(p, text.as_bytes())?;
    }
    Ok(())
}

/// The count line and the first [`SHOWN_ROWS`] rows: swept values, plant, controller, ss |e|.
fn shown_rows(variants: usize, rows: &[Row]) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{} variants, {} rows", variants, rows.len());
    for r in rows.iter().take(SHOWN_ROWS) {
        let v: Vec<String> = r.values.iter().map(|(k, x)| format!("{k}={x}")).collect();
        let m = r.summary.metrics.as_ref();
        let _ = writeln!(
            o,
            "{:>5} {:<40} {:<7} {:<16} ss |e| {}",
            r.variant,
            v.join(" "),
            r.summary.plant.name(),
            r.summary.controller,
            m.map_or("-".into(), |m| format!("{:.3e}", m.steady_state_error))
        );
    }
    if rows.len() > SHOWN_ROWS {
        let _ = writeln!(
            o,
            "… ({} more rows in the outputs)",
            rows.len() - SHOWN_ROWS
        );
    }
    o
}
