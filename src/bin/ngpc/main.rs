//! `ngpc`: the testbed's command line. Parsing, printing and exit codes only; the work is in
//! the library.
//!
//! Exit codes: 0 success; 2 bad input (usage, scenario, URDF, colliding outputs); 1 a run that
//! failed (diverged, non-finite state) or an output that could not be written; 130/143 a run
//! stopped by SIGINT/SIGTERM (its outputs are kept).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use ngpc_testbed::control::Gains;
use ngpc_testbed::output::recording::Sink;
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{self, Job, Summary};
use ngpc_testbed::scenario::Scenario;

mod bench;

const RUN_EXAMPLES: &str = "Examples:
  ngpc run                                    # the built-in default scenario on the engine
  ngpc run models/scenarios/model-error.toml --plant model --plant engine
  ngpc run models/scenarios/coulomb-friction.toml --controller ngpc --summary out.json --csv out.csv
  ngpc run --spawn                            # also open the Rerun viewer on the recording
  ngpc run --save /some/where/run.rrd --duration 3";

const COMPARE_EXAMPLES: &str = "Examples:
  ngpc compare models/scenarios/coulomb-friction.toml     # the paper's Figure 5
  ngpc compare models/scenarios/model-error.toml --summary fig6.json";

#[derive(Parser, Debug)]
#[command(
    name = "ngpc",
    version,
    about = "Nonlinear PID predictive control on a URDF slider in rapier, recorded for Rerun"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum PlantArg {
    Engine,
    Model,
}

impl From<PlantArg> for PlantKind {
    fn from(p: PlantArg) -> Self {
        match p {
            PlantArg::Engine => PlantKind::Engine,
            PlantArg::Model => PlantKind::Model,
        }
    }
}

#[derive(clap::Args, Debug)]
struct Outputs {
    /// Write the recording to FILE.rrd (default: recordings/<scenario>.rrd).
    #[arg(long, value_name = "FILE.rrd", conflicts_with_all = ["connect", "no_save"])]
    save: Option<PathBuf>,
    /// Write no recording at all.
    #[arg(long, conflicts_with_all = ["connect", "spawn"])]
    no_save: bool,
    /// Save the recording, then open it in the Rerun viewer (must match rerun 0.36.3).
    #[arg(long, conflicts_with_all = ["connect"])]
    spawn: bool,
    /// Stream the recording to a running viewer instead of a file (default URL if none given).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "")]
    connect: Option<String>,
    /// Write the summary as a JSON array, one object per run.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Write every logged signal, one row per control tick.
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Draw the runs as the paper's Figures 5/6 (output, disturbance, effort) to FILE.png or .svg.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Override the scenario's duration (s).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Threads for the runs (0: one per core); the results do not depend on it.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=256))]
    threads: u16,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scenario: one run per (plant, controller), a recording, and a summary table.
    #[command(after_help = RUN_EXAMPLES)]
    Run {
        /// The scenario file (default: the built-in models/scenarios/default.toml).
        scenario: Option<PathBuf>,
        /// Plant(s) to run on; repeat for both.
        #[arg(long, value_enum, default_values_t = [PlantArg::Engine])]
        plant: Vec<PlantArg>,
        /// Only the named controller(s) of the scenario (by label); repeatable.
        #[arg(long, value_name = "NAME")]
        controller: Vec<String>,
        #[command(flatten)]
        out: Outputs,
    },
    /// Every controller of a scenario on both plants, overlaid in one recording, with metrics.
    #[command(after_help = COMPARE_EXAMPLES)]
    Compare {
        /// The scenario file.
        scenario: PathBuf,
        #[command(flatten)]
        out: Outputs,
    },
    /// Print the NGPC gains k_0..k_{rho-1}, the error polynomial's poles and its stability.
    #[command(
        after_help = "Examples:\n  ngpc gains --rho 2 --order 3 --horizon 1\n  ngpc gains --rho 5 --order 0 --horizon 1 --json"
    )]
    Gains {
        /// Relative degree rho (1..=8).
        #[arg(long)]
        rho: usize,
        /// Control order r (0..=16).
        #[arg(long)]
        order: usize,
        /// Predictive time T in seconds (> 0).
        #[arg(long)]
        horizon: f64,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// A study: a grid over scenario keys and/or Monte Carlo over distributions, one row per
    /// (variant, plant, controller); `ngpc sweep merge SHARD.csv... --csv OUT` joins shards.
    #[command(
        after_help = "Examples:\n  ngpc sweep models/scenarios/coulomb-friction.toml --set plant.coulomb_n=0:0.5:11 --plant engine --plant model --csv b0.csv\n  ngpc sweep models/scenarios/model-error.toml --set plant.scale=0.7,0.85,1,1.15,1.3 --json scale.json\n  ngpc sweep models/scenarios/default.toml --set 'plant.mass_kg~normal(1,0.05)' --monte-carlo 100 --csv mc.csv\n  ngpc sweep models/scenarios/default.toml --set controller.horizon_s=0.5:2:4 --shard 1/4 --csv part1.csv\n  ngpc sweep merge part1.csv part2.csv part3.csv part4.csv --csv all.csv"
    )]
    Sweep {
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
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// A picture (PNG or SVG) of a run CSV (as the paper's Figures 5/6) or of a sweep CSV (a
    /// metric against the swept value, or a heat map for two swept keys).
    #[command(
        after_help = "Examples:\n  ngpc compare models/scenarios/coulomb-friction.toml --csv fig5.csv && ngpc plot fig5.csv -o fig5.png\n  ngpc sweep models/scenarios/coulomb-friction.toml --set plant.coulomb_n=0:0.5:11 --plant engine --plant model --csv b0.csv && ngpc plot b0.csv -o b0.svg\n  ngpc plot grid.csv --metric overshoot_pct --x controller.horizon_s --y controller.order"
    )]
    Plot {
        /// A CSV of `ngpc run/compare --csv` or of `ngpc sweep --csv`.
        input: PathBuf,
        /// The picture: FILE.png or FILE.svg (default: the input's name with .png).
        #[arg(short, long, value_name = "FILE.png")]
        out: Option<PathBuf>,
        /// Sweeps: the summary metric to draw.
        #[arg(long, default_value = "steady_state_error")]
        metric: String,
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
    },
    /// Regression baselines: run scenarios and compare every summary metric with its stored
    /// baseline (exit 1 when any moved beyond its tolerance), or --bless them.
    #[command(
        after_help = "Examples:\n  ngpc check --baseline models/baselines            # every baseline there\n  ngpc check models/scenarios/default.toml --baseline models/baselines\n  ngpc check models/scenarios/*.toml --baseline models/baselines --bless"
    )]
    Check {
        /// Scenarios to check (default: every baseline in the folder).
        scenarios: Vec<PathBuf>,
        /// The folder of baseline files (one JSON per scenario).
        #[arg(long, value_name = "DIR")]
        baseline: PathBuf,
        /// Write (or update) the baselines instead of checking them.
        #[arg(long)]
        bless: bool,
    },
    /// The design look-up tables: the nominal error dynamics' step response per (rho, r) in
    /// units of T, or the (r, T) that meet a specification.
    #[command(
        after_help = "Examples:\n  ngpc tune --rho 2\n  ngpc tune --rho 2 --overshoot-max 5 --settling-s 0.8\n  ngpc tune --json"
    )]
    Tune {
        /// Relative degree (1..=4; default: all four).
        #[arg(long, value_parser = clap::value_parser!(u8).range(1..=8))]
        rho: Option<u8>,
        /// Largest control order r in the table.
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u8).range(0..=16))]
        max_order: u8,
        /// With --settling-s: the largest overshoot allowed, %.
        #[arg(long, value_name = "PCT", requires = "settling_s")]
        overshoot_max: Option<f64>,
        /// The 2 % settling time wanted, s: lists the (r, T) that meet it, best first.
        #[arg(long, value_name = "S")]
        settling_s: Option<f64>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Closed-loop steps per second on both plants, with and without recording.
    #[command(after_help = "Examples:\n  ngpc bench\n  ngpc bench --json --steps 200000")]
    Bench(bench::BenchArgs),
}

/// A failure with its exit code.
struct Failure {
    code: u8,
    message: String,
}

fn bad_input(e: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        message: e.to_string(),
    }
}

fn failed(e: impl std::fmt::Display) -> Failure {
    Failure {
        code: 1,
        message: e.to_string(),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Gains {
            rho,
            order,
            horizon,
            json,
        } => gains(rho, order, horizon, json),
        Command::Run {
            scenario,
            plant,
            controller,
            out,
        } => {
            let plants: Vec<PlantKind> = dedup(plant.into_iter().map(Into::into).collect());
            run(scenario.as_deref(), plants, controller, &out)
        }
        Command::Compare { scenario, out } => run(
            Some(&scenario),
            vec![PlantKind::Engine, PlantKind::Model],
            Vec::new(),
            &out,
        ),
        Command::Check {
            scenarios,
            baseline,
            bless,
        } => check(&scenarios, &baseline, bless),
        Command::Sweep {
            inputs,
            settings,
            monte_carlo,
            plant,
            shard,
            csv,
            json,
            record,
            threads,
        } => sweep(
            inputs,
            settings,
            monte_carlo,
            plant,
            shard,
            (csv, json, record),
            threads,
        ),
        Command::Plot {
            input,
            out,
            metric,
            x,
            y,
            log,
            linear,
        } => plot(&input, out, metric, x, y, (log, linear)),
        Command::Tune {
            rho,
            max_order,
            overshoot_max,
            settling_s,
            json,
        } => tune(rho, max_order, overshoot_max, settling_s, json),
        Command::Bench(args) => bench::bench(&args).map_err(failed),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            if !f.message.is_empty() {
                eprintln!("error: {}", f.message);
            }
            ExitCode::from(f.code)
        }
    }
}

/// Writes to stdout; a closed pipe (`ngpc … | head -1`) ends the program quietly, any other
/// error (a full disk) is exit 1.
fn emit(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Failure {
            code: 0,
            message: String::new(),
        }),
        Err(e) => Err(failed(format!("cannot write to stdout: {e}"))),
    }
}

fn dedup(mut v: Vec<PlantKind>) -> Vec<PlantKind> {
    let mut seen = Vec::new();
    v.retain(|p| {
        let new = !seen.contains(p);
        seen.push(*p);
        new
    });
    v
}

fn gains(rho: usize, order: usize, horizon: f64, json: bool) -> Result<(), Failure> {
    let g = Gains::new(rho, order, horizon).map_err(bad_input)?;
    let mut o = String::new();
    if json {
        o = serde_json::to_string(&g).map_err(failed)? + "\n";
    } else {
        let _ = writeln!(
            o,
            "NGPC gains for rho = {}, r = {}, T = {} s (ERRATA E1: first row of M1^-1 M2)",
            g.rho, g.order, g.horizon_s
        );
        let _ = writeln!(o, "{:>4}  {:>24}", "i", "k_i");
        for (i, k) in g.k.iter().enumerate() {
            let _ = writeln!(o, "{:>4}  {:>24.17e}", i, k);
        }
        let _ = writeln!(o, "{:>4}  {:>24}", g.rho, "1 (k_rho)");
        let _ = writeln!(o, "error polynomial poles: {}", g.poles_string());
        let _ = writeln!(
            o,
            "Hurwitz: {}",
            if g.hurwitz {
                "yes"
            } else {
                "NO: the error dynamics are unstable"
            }
        );
    }
    emit(&o)
}

/// Writes `text` to `path` through a temporary file beside it.
fn plot(
    input: &Path,
    out: Option<PathBuf>,
    metric: String,
    x: Option<String>,
    y: Option<String>,
    (log, linear): (bool, bool),
) -> Result<(), Failure> {
    use ngpc_testbed::output::plot;
    let fail = |e: run::Failure| Failure {
        code: e.exit_code(),
        message: e.to_string(),
    };
    let out = out.unwrap_or_else(|| input.with_extension("png"));
    let format = plot::Format::of(&out).map_err(fail)?;
    if out == input
        || std::fs::canonicalize(&out)
            .ok()
            .is_some_and(|o| std::fs::canonicalize(input).ok() == Some(o))
    {
        return Err(bad_input(format!(
            "-o {}: is the input; give the picture another name",
            out.display()
        )));
    }
    let bytes = match plot::read_csv(input).map_err(fail)? {
        plot::Table::Runs(fig) => plot::run_picture(&fig, format).map_err(fail)?,
        plot::Table::Sweep(t) => {
            let how = plot::SweepPlot {
                metric: Some(metric),
                x,
                y,
                log: if log {
                    Some(true)
                } else if linear {
                    Some(false)
                } else {
                    None
                },
            };
            plot::sweep_picture(input, &t, &how, format).map_err(fail)?
        }
    };
    write_bytes(&out, &bytes)?;
    emit(&format!("wrote {}\n", out.display()))
}

fn write_file(path: &Path, text: &str) -> Result<(), Failure> {
    write_bytes(path, text.as_bytes())
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    run::write_file(path, bytes).map_err(|e| Failure {
        code: e.exit_code(),
        message: e.to_string(),
    })
}

#[allow(clippy::too_many_arguments)]
fn sweep(
    inputs: Vec<PathBuf>,
    settings: Vec<String>,
    monte_carlo: usize,
    plant: Vec<PlantArg>,
    shard: Option<String>,
    (csv, json, record): (Option<PathBuf>, Option<PathBuf>, Option<PathBuf>),
    threads: usize,
) -> Result<(), Failure> {
    use ngpc_testbed::study::sweep;
    let fail = |e: run::Failure| Failure {
        code: e.exit_code(),
        message: e.to_string(),
    };
    if inputs.first().is_some_and(|p| p.as_os_str() == "merge") {
        let out = csv.ok_or_else(|| bad_input("sweep merge needs --csv OUT"))?;
        let text = sweep::merge(&inputs[1..]).map_err(fail)?;
        return write_file(&out, &text);
    }
    let [scenario] = inputs.as_slice() else {
        return Err(bad_input(
            "sweep takes one scenario file (or `merge` and shard files)",
        ));
    };
    let shard = match shard {
        None => None,
        Some(s) => {
            let parsed = s
                .split_once('/')
                .and_then(|(k, n)| Some((k.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
            match parsed {
                Some((k, n)) if n >= 1 && (1..=n).contains(&k) => Some((k, n)),
                _ => {
                    return Err(bad_input(format!(
                        "--shard {s}: write K/N with 1 <= K <= N"
                    )));
                }
            }
        }
    };
    let sw = sweep::Sweep {
        scenario: scenario.clone(),
        settings: settings
            .iter()
            .map(|a| sweep::parse_setting(a))
            .collect::<Result<_, _>>()
            .map_err(fail)?,
        monte_carlo,
        plants: dedup(plant.into_iter().map(Into::into).collect()),
        shard,
        threads,
        interrupt: Some(
            run::Interrupt::install()
                .map_err(|e| failed(format!("cannot catch SIGINT/SIGTERM: {e}")))?,
        ),
        record,
    };
    let n = sweep::count(&sw).map_err(fail)?;
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} variants, {per_sec}, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let done = sweep::run(&sw, &|| bar.inc(1)).map_err(fail)?;
    bar.finish_and_clear();
    let rows = done.rows;
    if let Some(p) = &csv {
        let mut buf = Vec::new();
        sweep::write_csv(&rows, &mut buf).map_err(failed)?;
        write_file(p, &String::from_utf8_lossy(&buf))?;
    }
    if let Some(p) = &json {
        let text = serde_json::to_string_pretty(&rows).map_err(failed)? + "\n";
        write_file(p, &text)?;
    }
    let mut o = String::new();
    let _ = writeln!(o, "{} variants, {} rows", n, rows.len());
    for r in rows.iter().take(50) {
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
    if rows.len() > 50 {
        let _ = writeln!(o, "… ({} more rows in the outputs)", rows.len() - 50);
    }
    let emitted = emit(&o);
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
        return Err(Failure {
            code: (128 + sig) as u8,
            message: String::new(),
        });
    }
    emitted
}

fn check(scenarios: &[PathBuf], dir: &Path, bless: bool) -> Result<(), Failure> {
    use ngpc_testbed::study::check;
    let fail = |e: run::Failure| Failure {
        code: e.exit_code(),
        message: e.to_string(),
    };
    let mut o = String::new();
    if bless {
        if scenarios.is_empty() {
            return Err(bad_input("--bless needs the scenario files to bless"));
        }
        for s in scenarios {
            let p = check::bless(s, dir).map_err(fail)?;
            let _ = writeln!(o, "blessed {}", p.display());
        }
        return emit(&o);
    }
    let files: Vec<PathBuf> = if scenarios.is_empty() {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| bad_input(format!("{}: {e}", dir.display())))?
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
                    .map_err(bad_input)
            })
            .collect::<Result<_, _>>()?
    };
    if files.is_empty() {
        return Err(bad_input(format!("{}: no baselines", dir.display())));
    }
    let mut moved = Vec::new();
    for f in &files {
        let m = check::check(f).map_err(fail)?;
        let _ = writeln!(
            o,
            "{:<4} {}",
            if m.is_empty() { "ok" } else { "MOVED" },
            f.display()
        );
        moved.extend(m);
    }
    if !moved.is_empty() {
        let _ = writeln!(
            o,
            "\n{:<18} {:<7} {:<16} {:<30} {:>24} {:>24}  allowed",
            "scenario", "plant", "controller", "metric", "baseline", "now"
        );
        for m in &moved {
            let _ = writeln!(
                o,
                "{:<18} {:<7} {:<16} {:<30} {:>24} {:>24}  {}",
                m.scenario, m.plant, m.controller, m.metric, m.baseline, m.now, m.allowed
            );
        }
    }
    emit(&o)?;
    if moved.is_empty() {
        Ok(())
    } else {
        Err(failed(format!(
            "{} metric(s) moved beyond their tolerance",
            moved.len()
        )))
    }
}

fn tune(
    rho: Option<u8>,
    max_order: u8,
    overshoot_max: Option<f64>,
    settling_s: Option<f64>,
    json: bool,
) -> Result<(), Failure> {
    use ngpc_testbed::study::tune;
    let rhos: Vec<usize> = match rho {
        Some(r) => vec![r as usize],
        None => (1..=4).collect(),
    };
    let mut o = String::new();
    if let Some(s) = settling_s {
        let max = overshoot_max.unwrap_or(f64::INFINITY);
        if !(s.is_finite() && s > 0.0) || max.is_nan() || max < 0.0 {
            return Err(bad_input(format!(
                "--settling-s {s} must be finite and > 0, --overshoot-max >= 0"
            )));
        }
        let mut all = Vec::new();
        for r in &rhos {
            all.extend(tune::choose(*r, max_order as usize, max, s).map_err(bad_input)?);
        }
        if json {
            o = serde_json::to_string_pretty(&all).map_err(failed)? + "\n";
        } else {
            let _ = writeln!(
                o,
                "(r, T) meeting overshoot <= {max} % and 2 % settling <= {s} s, best (smallest k0 at T) first"
            );
            let _ = writeln!(
                o,
                "{:>4} {:>3} {:>10} {:>11} {:>10} {:>10}  gains at T",
                "rho", "r", "T [s]", "overshoot%", "settle [s]", "rise [s]"
            );
            for c in &all {
                let t = c.horizon_s;
                let k: Vec<String> = c
                    .shape
                    .k
                    .iter()
                    .enumerate()
                    .map(|(i, k)| format!("{:.4e}", k * t.powi(-((c.shape.rho - i) as i32))))
                    .collect();
                let _ = writeln!(
                    o,
                    "{:>4} {:>3} {:>10.4} {:>11.3} {:>10.4} {:>10.4}  [{}]",
                    c.shape.rho,
                    c.shape.order,
                    t,
                    c.shape.overshoot_pct,
                    c.settling_s,
                    c.rise_s,
                    k.join(", ")
                );
            }
            if all.is_empty() {
                let _ = writeln!(o, "(none: relax the overshoot bound)");
            }
        }
        return emit(&o);
    }
    let mut tables = Vec::new();
    for r in &rhos {
        tables.push(tune::table(*r, max_order as usize).map_err(bad_input)?);
    }
    if json {
        o = serde_json::to_string_pretty(&tables.concat()).map_err(failed)? + "\n";
    } else {
        for t in &tables {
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
                    "{:>3} {:>11.3} {:>12.4} {:>10.4}",
                    s.order, s.overshoot_pct, s.settling_per_t, s.rise_per_t
                );
            }
        }
    }
    emit(&o)
}

fn run(
    path: Option<&Path>,
    plants: Vec<PlantKind>,
    only: Vec<String>,
    out: &Outputs,
) -> Result<(), Failure> {
    let sc = match path {
        Some(p) => Scenario::load(p),
        None => Scenario::builtin_default(),
    }
    .map_err(bad_input)?;
    let recording = match (&out.connect, &out.save) {
        (Some(url), _) => Some(Sink::Connect(if url.is_empty() {
            None
        } else {
            Some(url.clone())
        })),
        (None, Some(p)) => Some(Sink::File(p.clone())),
        (None, None) => None,
    };
    for w in &sc.warnings {
        eprintln!("warning: {w}");
    }
    let interrupt = run::Interrupt::install()
        .map_err(|e| failed(format!("cannot catch SIGINT/SIGTERM: {e}")))?;
    let job = Job {
        plants,
        only,
        duration_s: out.duration,
        outputs: run::Outputs {
            recording,
            no_recording: out.no_save,
            summary: out.summary.clone(),
            csv: out.csv.clone(),
            plot: out.plot.clone(),
        },
        interrupt: Some(interrupt),
        threads: out.threads as usize,
    };
    let done = run::execute(&sc, &job).map_err(|e| Failure {
        code: e.exit_code(),
        message: e.to_string(),
    })?;
    let mut o = sc.describe_plant().join("\n") + "\n";
    o.push_str(&table(
        &sc,
        out.duration.unwrap_or(sc.duration_s),
        &done.summaries,
    ));
    if let Some(p) = &done.recording {
        let _ = writeln!(o, "recording: {}", p.display());
    }
    // A closed stdout does not hide a failure or an interrupt: they decide the exit first.
    let emitted = emit(&o);
    if let Some(sig) = done.interrupted {
        // The time the interrupted runs reached (the skipped ones did not start).
        let t = done
            .summaries
            .iter()
            .filter(|s| s.status == run::Status::Interrupted)
            .map(|s| s.sim_time_s)
            .fold(0.0, f64::max);
        eprintln!(
            "interrupted by {} at t = {t} s: the outputs hold the runs up to there",
            run::signal_name(sig)
        );
        return Err(Failure {
            code: (128 + sig) as u8,
            message: String::new(),
        });
    }
    if !done.failures.is_empty() {
        let all: Vec<String> = done.failures.iter().map(|e| e.to_string()).collect();
        return Err(failed(format!(
            "{} (the other runs' results and the outputs up to the failure are kept)",
            all.join("; ")
        )));
    }
    emitted?;
    if out.spawn
        && let Some(p) = &done.recording
    {
        spawn_viewer(p);
    }
    Ok(())
}

fn spawn_viewer(path: &Path) {
    match std::process::Command::new("rerun").arg(path).spawn() {
        Ok(_) => println!("viewer: started `rerun {}`", path.display()),
        Err(e) => {
            eprintln!(
                "warning: could not start the Rerun viewer ({e}); the recording is saved at {}.\n\
                 Install the matching viewer (0.36.3) with one of:\n  \
                 pip install rerun-sdk==0.36.3\n  \
                 cargo install rerun-cli --version 0.36.3 --locked\n\
                 then open it with: rerun {}",
                path.display(),
                path.display()
            );
        }
    }
}

fn opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) => format!("{x:.prec$}"),
        None => "-".into(),
    }
}

/// The run header and one line per summary row; `duration_s` is the simulated time asked for.
fn table(sc: &Scenario, duration_s: f64, rows: &[Summary]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "scenario {} ({}), {} s, physics step {} s, control period {} s",
        sc.name,
        sc.source.display(),
        duration_s,
        sc.step_s,
        sc.period_s()
    );
    let unit = rows.first().map(|r| r.output_unit.as_str()).unwrap_or("m");
    let y = if unit == "m" { "x" } else { "v" };
    // The controller column fits the longest label; the time in saturation shows where any
    // run's effort was cut.
    let w = rows
        .iter()
        .map(|r| r.controller.len())
        .max()
        .unwrap_or(0)
        .max(16);
    let saturated = rows
        .iter()
        .any(|r| r.metrics.as_ref().is_some_and(|m| m.saturated_time_s > 0.0));
    let _ = writeln!(
        o,
        "{:<7} {:<w$} {:>12} {:>12} {:>10} {:>10} {:>10} {:>11} {:>9} {:>10} {:>10}{}",
        "plant",
        "controller",
        format!("final {y} [{unit}]"),
        format!("ss |e| [{unit}]"),
        format!("peak [{unit}]"),
        "overshoot%",
        "settle [s]",
        format!("IAE [{unit}*s]"),
        "max|u|",
        "b_hat [N]",
        "b_true [N]",
        if saturated { "    sat [s]" } else { "" }
    );
    for r in rows {
        let Some(m) = &r.metrics else {
            let _ = writeln!(
                o,
                "{:<7} {:<w$} {}: {}",
                r.plant.name(),
                r.controller,
                r.status.name(),
                r.reason.as_deref().unwrap_or("")
            );
            continue;
        };
        let _ = writeln!(
            o,
            "{:<7} {:<w$} {:>12.6e} {:>12.3e} {:>10.6} {:>10} {:>10} {:>11.4e} {:>9.3} {:>10} {:>10}{}{}",
            r.plant.name(),
            r.controller,
            m.final_output,
            m.steady_state_error,
            m.peak_output,
            opt(m.overshoot_pct, 2),
            opt(m.settling_time_s, 3),
            m.iae,
            m.max_abs_u,
            opt(m.final_disturbance_estimate_n, 4),
            opt(r.final_true_disturbance_n, 4),
            if saturated {
                format!(" {:>10.3}", m.saturated_time_s)
            } else {
                String::new()
            },
            match r.status {
                run::Status::Interrupted => format!("  (interrupted at t = {} s)", r.sim_time_s),
                _ => String::new(),
            }
        );
    }
    o
}
