//! `ngpc plot`: a picture of a run CSV (Figures 5/6) or of a sweep CSV (a metric against the
//! swept key, or a heat map over two).

use std::path::PathBuf;

use ngpc_testbed::output::atomic::check_distinct;
use ngpc_testbed::output::plot;

use crate::cli::{self, Failure};

pub const EXAMPLES: &str = "Examples:\n  ngpc compare models/scenarios/coulomb-friction.toml --csv fig5.csv && ngpc plot fig5.csv -o fig5.png\n  ngpc sweep models/scenarios/coulomb-friction.toml --set plant.coulomb_n=0:0.5:11 --plant engine --plant model --csv b0.csv && ngpc plot b0.csv -o b0.svg\n  ngpc plot grid.csv --metric overshoot_pct --x controller.horizon_s --y controller.order";

#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// A CSV of `ngpc run/compare --csv` or of `ngpc sweep --csv`; several run CSVs are
    /// overlaid in one figure, each run labelled by its scenario and controller.
    #[arg(required = true, num_args = 1..)]
    inputs: Vec<PathBuf>,
    /// The picture: FILE.png or FILE.svg (default: the input's name with .png).
    #[arg(short, long, value_name = "FILE.png")]
    out: Option<PathBuf>,
    /// Sweeps: the summary metric to draw (default: steady_state_error).
    #[arg(long, value_name = "METRIC")]
    metric: Option<String>,
    /// Sweeps: the swept key on the x axis (default: the one that varies).
    #[arg(long, value_name = "KEY")]
    x: Option<String>,
    /// Sweeps: a second swept key, for a heat map.
    #[arg(long, value_name = "KEY")]
    y: Option<String>,
    /// Sweeps: a logarithmic metric axis (default: when the values span > 2 decades).
    #[arg(long, conflicts_with = "linear")]
    log: bool,
    /// Sweeps: a linear metric axis.
    #[arg(long)]
    linear: bool,
}

pub fn exec(args: PlotArgs) -> Result<(), Failure> {
    if args.inputs.len() > 1 {
        return overlay(&args);
    }
    let input = args.inputs[0].as_path();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| input.with_extension("png"));
    let format = plot::Format::of(&out)?;
    check_distinct(&[("-o", &out)], &[("the input", input)])?;
    let bytes = match plot::read_csv(input)? {
        plot::Table::Runs(fig) => {
            refuse_sweep_flags(&args)?;
            plot::run_picture(&fig, format)?
        }
        plot::Table::Sweep(t) => {
            let how = plot::SweepPlot {
                metric: args.metric,
                x: args.x,
                y: args.y,
                // Neither flag: the plot decides from the values' span.
                log: if args.log {
                    Some(true)
                } else if args.linear {
                    Some(false)
                } else {
                    None
                },
            };
            plot::sweep_picture(input, &t, &how, format)?
        }
    };
    cli::write_file(&out, &bytes)?;
    cli::emit(&format!("wrote {}\n", out.display()))
}

/// A run CSV draws the paper's figure: the sweep flags would be ignored, so they are refused.
fn refuse_sweep_flags(args: &PlotArgs) -> Result<(), Failure> {
    let given = [
        ("--metric", args.metric.is_some()),
        ("--x", args.x.is_some()),
        ("--y", args.y.is_some()),
        ("--log", args.log),
        ("--linear", args.linear),
    ];
    match given.iter().find(|(_, on)| *on) {
        Some((flag, _)) => Err(cli::bad_input(format!(
            "{flag}: only for a sweep CSV; {} is a run CSV (`ngpc run --csv`), drawn as the \
             paper's figure",
            args.inputs[0].display()
        ))),
        None => Ok(()),
    }
}

/// Several run CSVs overlaid: one figure, each run labelled by its source and controller.
fn overlay(args: &PlotArgs) -> Result<(), Failure> {
    refuse_sweep_flags(args)?;
    let first = args.inputs[0].as_path();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| first.with_extension("png"));
    let format = plot::Format::of(&out)?;
    let inputs: Vec<(&str, &std::path::Path)> = args
        .inputs
        .iter()
        .map(|p| ("an input", p.as_path()))
        .collect();
    check_distinct(&[("-o", &out)], &inputs)?;
    let mut figs = Vec::new();
    for p in &args.inputs {
        match plot::read_csv(p)? {
            plot::Table::Runs(fig) => figs.push((p.display().to_string(), fig)),
            plot::Table::Sweep(_) => {
                return Err(cli::bad_input(format!(
                    "{}: a sweep CSV: several inputs overlay run CSVs (`ngpc run --csv`); plot a \
                     sweep CSV alone",
                    p.display()
                )));
            }
        }
    }
    let fig = plot::overlay(figs).map_err(cli::bad_input)?;
    let bytes = plot::run_picture(&fig, format)?;
    cli::write_file(&out, &bytes)?;
    cli::emit(&format!("wrote {}\n", out.display()))
}
