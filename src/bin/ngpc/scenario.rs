//! `ngpc scenario`: a scenario resolved — its `--set` overrides spliced in, the program's
//! defaults filled in, the URDF's path written for where the text goes — printed as TOML, or
//! written to a file, to start a scenario of one's own from.

use std::path::PathBuf;

use crate::cli::{self, Failure};

pub const EXAMPLES: &str = "Examples:\n  ngpc scenario models/scenarios/coulomb-friction.toml --set plant.coulomb_n=0.3\n  ngpc scenario models/scenarios/coulomb-friction.toml --set plant.coulomb_n=0.3 --out my/friction.toml\n  ngpc run my/friction.toml";

#[derive(clap::Args, Debug)]
pub struct ScenarioArgs {
    // The scenario file and its --set overrides.
    #[command(flatten)]
    scenario: cli::ScenarioArg,
    /// Write the resolved scenario to FILE.toml (its URDF path relative to FILE's folder)
    /// instead of stdout (where the URDF path is relative to the current folder).
    #[arg(long, short = 'o', value_name = "FILE.toml")]
    out: Option<PathBuf>,
}

pub fn exec(args: ScenarioArgs) -> Result<(), Failure> {
    let a = &args.scenario;
    let o = a.set.overridden(Some(&a.scenario))?;
    let sc = o.scenario()?;
    for w in &sc.warnings {
        eprintln!("warning: {w}");
    }
    let dir = match &args.out {
        Some(f) => f.parent().unwrap_or(std::path::Path::new(".")).to_owned(),
        None => PathBuf::from("."),
    };
    let dir = if dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        dir
    };
    let said = if args.out.is_some() {
        "this file's folder"
    } else {
        "the current folder (save it there, or use --out)"
    };
    let text = o.resolved_toml(&sc, &dir, said)?;
    match &args.out {
        Some(f) => {
            let inputs = [
                ("the scenario", a.scenario.as_path()),
                ("the URDF", sc.slider.source.as_path()),
            ];
            ngpc_testbed::output::atomic::check_distinct(&[("--out", f.as_path())], &inputs)
                .map_err(Failure::from)?;
            cli::write_file(f, text.as_bytes())?;
            cli::emit(&format!("scenario: {}\n", f.display()))
        }
        None => cli::emit(&text),
    }
}
