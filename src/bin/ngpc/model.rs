//! `ngpc model`: the paper's design Step 1 for a scenario's nominal model — its relative
//! degrees, internal dimension, and its Lie derivatives and gains at a state.

use ngpc_testbed::study::model;

use crate::cli::{self, Failure};

pub const EXAMPLES: &str = "Examples:\n  ngpc model models/scenarios/formula-duffing.toml\n  ngpc model models/scenarios/formula-duffing.toml --at x=0.01,v=0 --json\n  ngpc model models/scenarios/default.toml";

#[derive(clap::Args, Debug)]
pub struct ModelArgs {
    // The scenario file (a `[model] kind = "formula"` or a registered family) and --set.
    #[command(flatten)]
    scenario: cli::ScenarioArg,
    /// The state to evaluate at, `NAME=VALUE,...` (the others at the initial state).
    #[arg(long, value_name = "NAME=VALUE,...")]
    at: Option<String>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

pub fn exec(args: ModelArgs) -> Result<(), Failure> {
    let o = args
        .scenario
        .set
        .overridden(Some(&args.scenario.scenario))?;
    let r = model::report(&o, args.at.as_deref())?;
    let text = if args.json {
        serde_json::to_string_pretty(&r).map_err(cli::failed)? + "\n"
    } else {
        r.text()
    };
    cli::emit(&text)
}
