//! `ngpc run` and `ngpc compare`: one job of runs (a scenario on some plants, some
//! controllers), the summary table, and the exit the runs decide.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ngpc_testbed::app::{plants, run as app_run};
use ngpc_testbed::output::recording::{Sink, Viewer};
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run;
use ngpc_testbed::scenario::Scenario;

use crate::cli::{self, Failure, PlantArg};
use crate::table;

pub const RUN_EXAMPLES: &str = "Examples:
  ngpc run                                    # the built-in default scenario on the engine
  ngpc run models/scenarios/model-error.toml --plant model --plant engine
  ngpc run models/scenarios/coulomb-friction.toml --controller ngpc --summary out.json --csv out.csv
  ngpc run --spawn                            # also open the Rerun viewer on the recording
  ngpc run --save /some/where/run.rrd --duration 3
  ngpc run models/scenarios/coulomb-friction.toml --set plant.coulomb_n=0.3 --set controller.horizon_s=0.8

The table's columns (one row per plant and controller; `-` where a value is not defined):
  final x     the output at the end of the run
  ss |e|      mean |reference - output| over the control ticks of the last 10 % of the run
  peak        the output furthest in the direction of the step
  overshoot%  beyond the final reference, in % of the step (- for a sine or a zero step)
  settle [s]  the first time after which the output stays within 2 % of the step of its final
              value (- : it never settles, or the reference does not settle)
  IAE         the integral of |e| over the run
  max|u|      the largest effort the law asked for
  b_hat       the controller's disturbance estimate at the end (- : it has none)
  b_true      the true lumped disturbance against the nominal model at the end
  b_eq        (rho_d < rho) an integral form's equivalent input disturbance
  sat [s]     the time the effort limit cut u (shown when any run saturated)
An arm scenario's table has a row per run and joint, and each run's worst: IAE, ss |e|, settle
and max|tau cmd| per joint, the final d^ (its disturbance estimate).";

pub const COMPARE_EXAMPLES: &str = "Examples:
  ngpc compare models/scenarios/coulomb-friction.toml     # the paper's Figure 5
  ngpc compare models/scenarios/model-error.toml --summary fig6.json";

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The scenario file (default: the built-in models/scenarios/default.toml).
    scenario: Option<PathBuf>,
    /// Plant(s) to run on; repeat for both (default engine; model for a formula model, which
    /// runs on the model plant only).
    #[arg(long, value_enum)]
    plant: Vec<PlantArg>,
    /// Only the named controller(s) of the scenario (by label); repeatable.
    #[arg(long, value_name = "NAME")]
    controller: Vec<String>,
    #[command(flatten)]
    set: cli::SetArgs,
    #[command(flatten)]
    out: Outputs,
}

#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// The scenario file.
    scenario: PathBuf,
    #[command(flatten)]
    set: cli::SetArgs,
    #[command(flatten)]
    out: Outputs,
}

// The outputs and run options `run` and `compare` share (a plain comment: a doc comment on a
// flattened struct could become the command's about text).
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
    /// Stream the recording to a running viewer instead of a file (default URL if none given:
    /// rerun+http://127.0.0.1:9876/proxy, where `rerun` listens); nothing runs until it answers.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "")]
    connect: Option<String>,
    /// With --connect: how long to wait for the viewer to answer before failing (exit 1, nothing
    /// run or written).
    #[arg(long, value_name = "SECONDS", requires = "connect",
          default_value_t = ngpc_testbed::output::recording::DEFAULT_CONNECT_TIMEOUT_S,
          value_parser = seconds)]
    connect_timeout: f64,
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

impl Outputs {
    /// What the job writes: `--connect` wins over `--save` (clap keeps them apart anyway).
    fn job_outputs(&self) -> run::Outputs {
        let recording = match (&self.connect, &self.save) {
            (Some(url), _) => Some(Sink::Connect(Viewer {
                url: (!url.is_empty()).then(|| url.clone()),
                timeout_s: self.connect_timeout,
            })),
            (None, Some(p)) => Some(Sink::File(p.clone())),
            (None, None) => None,
        };
        run::Outputs {
            recording,
            no_recording: self.no_save,
            summary: self.summary.clone(),
            csv: self.csv.clone(),
            plot: self.plot.clone(),
        }
    }
}

/// A wait in seconds: a finite number > 0.
fn seconds(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err("a wait in seconds: a finite number > 0, e.g. 30".to_owned()),
    }
}

/// `ngpc run`.
pub fn exec_run(args: RunArgs) -> Result<(), Failure> {
    if let Some(p) = &args.scenario
        && ngpc_testbed::app::arm::is_arm_file(p)
    {
        let o = &args.out;
        let other = [(o.connect.is_some(), "--connect"), (o.spawn, "--spawn")]
            .into_iter()
            .find_map(|(given, flag)| given.then_some(flag));
        let a = crate::arm::ArmArgs {
            plants: cli::plants(&args.plant),
            only: args.controller.clone(),
            set: &args.set.set,
            duration_s: o.duration,
            save: o.save.clone(),
            no_save: o.no_save,
            csv: o.csv.clone(),
            summary: o.summary.clone(),
            plot: o.plot.clone(),
            other,
        };
        return crate::arm::exec(p, a);
    }
    let sc = args.set.load(args.scenario.as_deref())?;
    let plants = plants::for_run(&sc, &cli::plants(&args.plant));
    execute(&sc, plants, args.controller, &args.out)
}

/// `ngpc compare`: every controller on both plants (a formula model's on the model plant).
pub fn exec_compare(args: CompareArgs) -> Result<(), Failure> {
    let sc = args.set.load(Some(&args.scenario))?;
    execute(&sc, plants::for_compare(&sc), Vec::new(), &args.out)
}

fn execute(
    sc: &Scenario,
    plants: Vec<PlantKind>,
    only: Vec<String>,
    out: &Outputs,
) -> Result<(), Failure> {
    for w in &sc.warnings {
        eprintln!("warning: {w}");
    }
    let req = app_run::Request {
        plants,
        only,
        duration_s: out.duration,
        outputs: out.job_outputs(),
        interrupt: cli::catch_signals()?,
        threads: out.threads as usize,
        keep_traces: false,
    };
    let done = crate::progress::during("runs", || app_run::execute(sc, req))?;
    for w in done.summaries.iter().filter_map(|s| s.saturation_warning()) {
        eprintln!("warning: {w}");
    }
    let mut o = sc.describe_plant().join("\n") + "\n";
    o.push_str(&table::runs(
        sc,
        out.duration.unwrap_or(sc.duration_s),
        &done.summaries,
    ));
    if let Some(p) = &done.recording {
        let _ = writeln!(o, "recording: {}", p.display());
    }
    // Every file the job wrote, as the recording is named.
    for (what, p) in [
        ("picture", &out.plot),
        ("csv", &out.csv),
        ("summary", &out.summary),
    ] {
        if let Some(p) = p.as_ref().filter(|_| done.written) {
            let _ = writeln!(o, "{what}: {}", p.display());
        }
    }
    // A closed stdout does not hide a failure or an interrupt: they decide the exit first.
    let emitted = cli::emit(&o);
    if let Some(sig) = done.interrupted
        && !done.written
    {
        eprintln!(
            "interrupted by {} while waiting for the viewer: nothing ran and nothing was written",
            run::signal_name(sig)
        );
        return Err(cli::interrupted(sig));
    }
    if let Some(sig) = done.interrupted {
        // The time the interrupted runs reached (the skipped ones did not start).
        let t = app_run::interrupted_at_s(&done);
        eprintln!(
            "interrupted by {} at t = {t} s: the outputs hold the runs up to there",
            run::signal_name(sig)
        );
        return Err(cli::interrupted(sig));
    }
    if let Some(all) = app_run::failures(&done) {
        return Err(cli::failed(format!(
            "{all} (the other runs' results and the outputs up to the failure are kept)"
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
