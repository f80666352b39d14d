//! `ngpc analyze`: margins, poles and the frequency response of each controller's loop at an
//! operating point — the exact linearisation beside the response measured on the plants.

use std::path::PathBuf;

use ngpc_testbed::app::analyze as app_analyze;
use ngpc_testbed::study::analyze;

use crate::cli::{self, Failure};

pub const EXAMPLES: &str = "Examples:\n  ngpc analyze models/scenarios/default.toml\n  ngpc analyze models/scenarios/default.toml --controller ngpc-observer --json loop.json\n  ngpc analyze models/scenarios/control-period.toml --frequencies 1:1000:40";

#[derive(clap::Args, Debug)]
pub struct AnalyzeArgs {
    // The scenario file and its --set overrides.
    #[command(flatten)]
    scenario: cli::ScenarioArg,
    /// A controller to analyse, by label or kind (repeatable; default: all of the scenario's).
    #[arg(long = "controller", value_name = "NAME")]
    controllers: Vec<String>,
    /// The linear table's frequencies, LO:HI:N in rad/s, log-spaced (default: 30 around each
    /// loop's gain crossover).
    #[arg(long, value_name = "LO:HI:N")]
    frequencies: Option<String>,
    /// Linearise at rest with the output at the reference's final value (the default).
    #[arg(long, conflicts_with = "at")]
    at_rest: bool,
    /// Linearise each loop frozen at time S of its run on the model plant, `t=S` (sampled
    /// loops; the linearisation only).
    #[arg(long, value_name = "t=S")]
    at: Option<String>,
    /// Measure the loop on this plant by stepped-sine injection (repeatable; default: every
    /// plant the scenario runs on).
    #[arg(long = "plant", value_name = "PLANT")]
    plants: Vec<cli::PlantArg>,
    /// The linearisation only: measure on no plant.
    #[arg(long, conflicts_with = "plants")]
    linear_only: bool,
    /// The injection's amplitude in u's unit (repeatable; default 5 % of the loop's u scale).
    #[arg(long = "amplitude", value_name = "A")]
    amplitudes: Vec<f64>,
    /// Threads for the measurement (default: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Write the analysis as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Draw Bode and Nyquist (PNG or SVG by the extension).
    #[arg(long, value_name = "FILE.png|svg")]
    plot: Option<PathBuf>,
    /// Record the measurement's runs (injection and response) for the Rerun viewer.
    #[arg(long, value_name = "FILE.rrd")]
    save: Option<PathBuf>,
}

/// `t=S`.
fn at_time(s: &str) -> Result<f64, Failure> {
    s.strip_prefix("t=")
        .and_then(|v| v.trim().parse::<f64>().ok())
        .ok_or_else(|| {
            cli::bad_input(format!(
                "--at {s}: expected t=S, a time of the run in s (e.g. t=0.2)"
            ))
        })
}

pub fn exec(args: AnalyzeArgs) -> Result<(), Failure> {
    if ngpc_testbed::app::arm::is_arm_file(&args.scenario.scenario) {
        return exec_arm(&args);
    }
    let sc = args.scenario.load()?;
    let interrupt = cli::catch_signals()?;
    let at = match args.at.as_deref().map(at_time).transpose()? {
        Some(t) => analyze::At::Time(t),
        None => analyze::At::Rest,
    };
    if at != analyze::At::Rest && !args.plants.is_empty() {
        return Err(cli::bad_input(
            "--at t=S freezes a moving loop, which has no steady sine response to measure: drop --plant (the linearisation only), or measure --at-rest",
        ));
    }
    let measured = !args.linear_only && at == analyze::At::Rest;
    let plants = ngpc_testbed::app::plants::for_analyze(&sc, &cli::plants(&args.plants), measured);
    let opts = analyze::Options {
        controllers: args.controllers,
        frequencies: args
            .frequencies
            .as_deref()
            .map(analyze::parse_frequencies)
            .transpose()?,
        plants,
        amplitudes: args.amplitudes,
        threads: args.threads,
        stop: Some(interrupt.token()),
        at,
    };
    let out = app_analyze::Outputs {
        json: args.json.clone(),
        plot: args.plot.clone(),
        save: args.save.clone(),
    };
    let report = crate::progress::during("measured", || app_analyze::run(&sc, &opts, &out));
    let report = match report {
        Err(_) if interrupt.caught().is_some() => {
            eprintln!("interrupted: nothing written");
            return Err(cli::interrupted(interrupt.caught().unwrap_or(2)));
        }
        r => r?,
    };
    let mut text = report.text();
    for (what, p) in [
        ("json", &args.json),
        ("picture", &args.plot),
        ("recording", &args.save),
    ] {
        if let Some(p) = p {
            text += &format!("{what}: {}\n", p.display());
        }
    }
    cli::emit(&text)
}

/// `ngpc analyze` on an arm scenario: each controller's loop broken at one joint at a time
/// (the others closed), linearised at rest; its margins per joint, the text table or JSON.
fn exec_arm(args: &AnalyzeArgs) -> Result<(), Failure> {
    let path = &args.scenario.scenario;
    let given = [
        (args.frequencies.is_some(), "--frequencies"),
        (args.at.is_some(), "--at"),
        (!args.plants.is_empty(), "--plant"),
        (!args.amplitudes.is_empty(), "--amplitude"),
        (args.plot.is_some(), "--plot"),
        (args.save.is_some(), "--save"),
    ];
    if let Some((_, flag)) = given.iter().find(|(g, _)| *g) {
        return Err(cli::bad_input(format!(
            "{}: an arm scenario: `ngpc analyze` gives each joint's loop margins from the \
             linearised loop at rest (--controller, --json); {flag} is for slider scenarios",
            path.display()
        )));
    }
    let sc = args.scenario.set.overridden(Some(path))?.arm_scenario()?;
    let interrupt = cli::catch_signals()?;
    let report = crate::progress::during("settling to rest", || {
        ngpc_testbed::study::arm_analyze::analyze(&sc, &args.controllers, Some(interrupt.token()))
    })?;
    let mut text = arm_text(&report);
    if let Some(p) = &args.json {
        let json = serde_json::to_string_pretty(&report).expect("a report serialises") + "\n";
        ngpc_testbed::output::atomic::write_file(p, json.as_bytes())?;
        text += &format!("json: {}\n", p.display());
    }
    cli::emit(&text)
}

/// The arm report as text: the convention, then per controller its rest point, stability and
/// a row per joint.
fn arm_text(r: &ngpc_testbed::study::arm_analyze::ArmAnalysis) -> String {
    use ngpc_testbed::numbers::sig_text;
    let num = |x: Option<f64>| x.map_or("-".to_owned(), |v| sig_text(v, 4));
    let mut o = format!("{}: {}\n", r.scenario, r.convention);
    for c in &r.controllers {
        if c.loops.is_empty() {
            o += &format!(
                "{} ({}): {}: {}\n",
                c.controller, c.kind, c.stability, c.stability_reason
            );
            continue;
        }
        o += &format!(
            "{} ({}): closed loop {} ({}); rest q* = [{}]\n",
            c.controller,
            c.kind,
            c.stability,
            c.stability_reason,
            c.rest
                .iter()
                .map(|v| sig_text(*v, 6))
                .collect::<Vec<_>>()
                .join(", ")
        );
        o += &format!(
            "  {:<16} {:>9} {:>11} {:>9} {:>11} {:>10} {:>8} {:>8}\n",
            "joint", "GM [dB]", "at [rad/s]", "PM [deg]", "at [rad/s]", "DM [s]", "disk a", "Ms"
        );
        for l in &c.loops {
            let m = &l.margins;
            o += &format!(
                "  {:<16} {:>9} {:>11} {:>9} {:>11} {:>10} {:>8} {:>8}\n",
                l.joint,
                num(m.gain_margin_db),
                num(m.phase_crossover_rad_s),
                num(m.phase_margin_deg),
                num(m.gain_crossover_rad_s),
                num(m.delay_margin_s),
                num(m.disk_margin),
                num(m.ms),
            );
        }
    }
    o
}
