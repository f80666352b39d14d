//! `ngpc analyze`: margins, poles and the frequency response of each controller's loop at an
//! operating point — the exact linearisation beside the response measured on the plants.

use std::path::PathBuf;

use ngpc_testbed::study::analyze;

use crate::cli::{self, Failure};

pub const EXAMPLES: &str = "Examples:\n  ngpc analyze models/scenarios/default.toml\n  ngpc analyze models/scenarios/default.toml --controller ngpc-observer --json loop.json\n  ngpc analyze models/scenarios/control-period.toml --frequencies 1:1000:40";

#[derive(clap::Args, Debug)]
pub struct AnalyzeArgs {
    /// The scenario file.
    scenario: PathBuf,
    /// A controller to analyse, by label or kind (repeatable; default: all of the scenario's).
    #[arg(long = "controller", value_name = "NAME")]
    controllers: Vec<String>,
    /// The linear table's frequencies, LO:HI:N in rad/s, log-spaced (default: 30 around each
    /// loop's gain crossover).
    #[arg(long, value_name = "LO:HI:N")]
    frequencies: Option<String>,
    /// Linearise at rest with the output at the reference's final value (the default).
    #[arg(long)]
    at_rest: bool,
    /// Write the analysis as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

/// `LO:HI:N`.
fn frequencies(s: &str) -> Result<(f64, f64, usize), Failure> {
    let bad = || {
        cli::bad_input(format!(
            "--frequencies {s}: expected LO:HI:N, e.g. 1:1000:30 (rad/s, N points)"
        ))
    };
    let parts: Vec<&str> = s.split(':').collect();
    let [lo, hi, n] = parts[..] else {
        return Err(bad());
    };
    Ok((
        lo.trim().parse().map_err(|_| bad())?,
        hi.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    ))
}

pub fn exec(args: AnalyzeArgs) -> Result<(), Failure> {
    let opts = analyze::Options {
        controllers: args.controllers,
        frequencies: args.frequencies.as_deref().map(frequencies).transpose()?,
        ..Default::default()
    };
    let out = analyze::Outputs {
        json: args.json,
        save: None,
    };
    let report = analyze::run(&args.scenario, &opts, &out)?;
    cli::emit(&report.text())
}
