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
    /// Sweeps: draw the time responses of variant K (repeatable; its index in the CSV's
    /// `variant` column), each run labelled by its swept values; needs --record.
    #[arg(long, value_name = "K", requires = "record")]
    variant: Vec<usize>,
    /// Sweeps: the folder `ngpc sweep --record DIR` kept the variants' runs in.
    #[arg(long, value_name = "DIR", requires = "variant")]
    record: Option<PathBuf>,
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
            if !args.variant.is_empty() {
                return Err(cli::bad_input(format!(
                    "--variant: only for a sweep CSV; {} is a run CSV (`ngpc run --csv`)",
                    input.display()
                )));
            }
            refuse_sweep_flags(&args)?;
            plot::run_picture(&fig, format)?
        }
        plot::Table::Sweep(t) if !args.variant.is_empty() => {
            refuse_sweep_flags(&args)?;
            let fig = variants(input, &t, &args)?;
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

/// The time responses of the chosen variants of a sweep, from the run CSVs its `--record`
/// folder kept: one figure, each run labelled by its variant's swept values.
fn variants(
    input: &std::path::Path,
    t: &plot::SweepTable,
    args: &PlotArgs,
) -> Result<plot::RunFigure, Failure> {
    let dir = args.record.as_deref().unwrap_or(std::path::Path::new("."));
    let Some(scenario) = t.about.scenario.as_deref() else {
        return Err(cli::bad_input(format!(
            "--variant: {} does not say its scenario (a sweep CSV of an older version, or one \
             over several scenarios): its variants' files cannot be found",
            input.display()
        )));
    };
    let (lo, hi) = t.rows.iter().fold((usize::MAX, 0), |(lo, hi), r| {
        (lo.min(r.variant), hi.max(r.variant))
    });
    let mut rows = Vec::new();
    for &k in &args.variant {
        let Some(row) = t.rows.iter().find(|r| r.variant == k) else {
            return Err(cli::bad_input(format!(
                "--variant {k}: {} has no such variant (it has {lo} to {hi})",
                input.display()
            )));
        };
        rows.push((k, row));
    }
    // The label names the keys whose values differ among the variants drawn (every key when
    // they agree on all, or one variant is drawn).
    let differs = |i: usize| rows.iter().any(|(_, r)| r.values[i] != rows[0].1.values[i]);
    let mut shown_keys: Vec<usize> = (0..t.keys.len()).filter(|i| differs(*i)).collect();
    if shown_keys.is_empty() {
        shown_keys = (0..t.keys.len()).collect();
    }
    let mut figs = Vec::new();
    let mut names = Vec::new();
    for (k, row) in rows {
        let file = ngpc_testbed::study::sweep::variant_file(dir, scenario, k, "csv");
        if !file.is_file() {
            return Err(cli::bad_input(format!(
                "--variant {k}: no {} (a sweep keeps its variants' runs only with --record DIR: \
                 `ngpc sweep … --record {}`)",
                file.display(),
                dir.display()
            )));
        }
        let fig = match plot::read_csv(&file)? {
            plot::Table::Runs(f) => f,
            plot::Table::Sweep(_) => {
                return Err(cli::bad_input(format!(
                    "--variant {k}: {} is a sweep CSV, not a variant's run CSV",
                    file.display()
                )));
            }
        };
        let values: Vec<String> = shown_keys
            .iter()
            .map(|&i| format!("{}={}", t.keys[i], row.values[i]))
            .collect();
        names.push(values.join(" "));
        figs.push((file.display().to_string(), fig));
    }
    let shown: Vec<String> = args.variant.iter().map(usize::to_string).collect();
    let title = format!("{scenario}: sweep variants {}", shown.join(", "));
    plot::overlay_named(figs, &names, title).map_err(cli::bad_input)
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
    if !args.variant.is_empty() {
        // With --variant the picture is of runs: the sweep-picture flags do not apply.
        return match given.iter().find(|(_, on)| *on) {
            Some((flag, _)) => Err(cli::bad_input(format!(
                "{flag}: draws a sweep's metric; --variant draws its variants' time responses"
            ))),
            None => Ok(()),
        };
    }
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
