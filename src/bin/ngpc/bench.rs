//! `ngpc bench`: closed-loop steps per second on the engine and the model plant, with the
//! recording off and on, and each controller's update time. Medians of several repetitions;
//! the numbers are measurements of this machine, never assertions.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use ngpc_testbed::control::{
    ControlInput, ControllerKind, ControllerSpec, RefSample, Running, build_controller,
};
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run::{RunOptions, run};
use ngpc_testbed::scenario::Scenario;
use ngpc_testbed::output::recording;

/// Arguments of `ngpc bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Closed-loop steps per repetition (engine; the model plant runs 20 times as many).
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u64).range(1000..=100_000_000))]
    pub steps: u64,
    /// Repetitions; the median is reported.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub repeat: u32,
    /// The scenario (default: the built-in default scenario); its first controller is used.
    #[arg(long)]
    pub scenario: Option<std::path::PathBuf>,
    /// Instead: the peak resident memory of `ngpc run` over a long simulated run on the engine,
    /// with the recording and the CSV, and with neither (`--no-save`); S simulated seconds.
    #[arg(long, value_name = "S", num_args = 0..=1, default_missing_value = "3600")]
    pub rss: Option<f64>,
}

#[derive(serde::Serialize)]
struct Report {
    scenario: String,
    controller: String,
    steps: u64,
    repeat: u32,
    engine_steps_per_s: f64,
    engine_joint_locked_steps_per_s: f64,
    engine_speedup_over_joint_locked: f64,
    parallel_speedup: f64,
    engine_batch_sliders: usize,
    engine_batch_slider_steps_per_s: f64,
    engine_batch_over_single: f64,
    engine_recorded_steps_per_s: f64,
    recording_overhead_pct: f64,
    model_steps_per_s: f64,
    controller_ns_per_update: std::collections::BTreeMap<String, f64>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs the closed loop for `steps` physics steps and returns steps per second.
fn loop_rate(
    sc: &Scenario,
    plant: PlantKind,
    spec: &ControllerSpec,
    steps: u64,
    record: Option<&Path>,
) -> anyhow::Result<f64> {
    let duration = steps as f64 * sc.step_s;
    let t = Instant::now();
    let steps = match record {
        None => {
            let opts = RunOptions {
                keep_trace: false,
                ..RunOptions::new(duration)
            };
            run(sc, plant, spec, opts)?.trace.steps
        }
        Some(p) => {
            // Exactly what `ngpc run` does: every stream, streamed to a file while it runs.
            let streamer = recording::Streamer::start(sc, &recording::Sink::File(p.to_owned()))?;
            let mut rows = streamer.run_sink(&spec.label, 0);
            let opts = RunOptions {
                sink: Some(&mut rows),
                ..RunOptions::new(duration)
            };
            let r = run(sc, plant, spec, opts)?;
            drop(rows); // the recording thread ends when every sink is gone
            streamer.finish(&[r.desc(0)])?;
            r.trace.steps
        }
    };
    Ok(steps as f64 / t.elapsed().as_secs_f64())
}

/// Sliders in the batch benchmark.
const BATCH: usize = 64;

/// Slider-steps per second of `n` copies of the run as one engine batch.
fn batch_rate(sc: &Scenario, spec: &ControllerSpec, steps: u64, n: usize) -> anyhow::Result<f64> {
    let duration = steps as f64 * sc.step_s;
    let items = (0..n)
        .map(|_| {
            (
                sc,
                spec,
                RunOptions {
                    keep_trace: false,
                    ..RunOptions::new(duration)
                },
            )
        })
        .collect();
    let t = Instant::now();
    let results = ngpc_testbed::run::run_engine_batch(items)?;
    steps_per_s(results, t)
}

/// Engine steps per second of 8 independent runs on `threads` threads.
fn parallel_rate(
    sc: &Scenario,
    spec: &ControllerSpec,
    steps: u64,
    threads: usize,
) -> anyhow::Result<f64> {
    let duration = steps as f64 * sc.step_s;
    let jobs: Vec<(PlantKind, &ControllerSpec)> =
        (0..8).map(|_| (PlantKind::Engine, spec)).collect();
    let t = Instant::now();
    let results = ngpc_testbed::run::run_many(sc, &jobs, duration, threads);
    steps_per_s(results, t)
}

/// Physics steps per second of `results`, all of them timed from `since`; the first failed run
/// fails the measurement.
fn steps_per_s(
    results: Vec<Result<ngpc_testbed::run::RunResult, ngpc_testbed::sim::RunError>>,
    since: Instant,
) -> anyhow::Result<f64> {
    let elapsed = since.elapsed().as_secs_f64();
    let mut total = 0u64;
    for r in results {
        total += r?.trace.steps;
    }
    Ok(total as f64 / elapsed)
}

/// Nanoseconds per `update` + `commit` of one controller, over a sweep of states.
fn controller_ns(sc: &Scenario, kind: ControllerKind, n: usize) -> anyhow::Result<f64> {
    let spec = ControllerSpec::with_defaults(kind);
    let mut c = Running::new(build_controller(&spec, &sc.nominal)?);
    let reference = RefSample::constant(0.01);
    let states: Vec<[f64; 2]> = (0..1024)
        .map(|i| {
            [
                0.01 * ((i as f64) * 0.37).sin(),
                0.1 * ((i as f64) * 0.11).cos(),
            ]
        })
        .collect();
    let t = Instant::now();
    let mut acc = 0.0;
    for k in 0..n {
        let state = &states[k & 1023];
        let input = ControlInput {
            time_s: k as f64 * 1e-3,
            period_s: 1e-3,
            state,
            reference: &reference,
        };
        let out = c.update(black_box(&input));
        c.commit(&input, out.u);
        acc += out.u;
    }
    black_box(acc);
    Ok(t.elapsed().as_secs_f64() * 1e9 / n as f64)
}

/// Runs `ngpc run ARGS` as a child and returns its peak resident set in MiB and its wall time.
fn child_peak_rss(args: &[&str]) -> anyhow::Result<(f64, f64)> {
    let exe = std::env::current_exe()?;
    let t = Instant::now();
    let child = std::process::Command::new(exe)
        .args(args)
        .stdout(std::process::Stdio::null())
        .spawn()?;
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value; wait4 fills it for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    anyhow::ensure!(pid > 0, "wait4: {}", std::io::Error::last_os_error());
    anyhow::ensure!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "ngpc {} failed (status {status})",
        args.join(" ")
    );
    // ru_maxrss is in KiB on Linux.
    Ok((usage.ru_maxrss as f64 / 1024.0, t.elapsed().as_secs_f64()))
}

fn rss(args: &BenchArgs, seconds: f64) -> anyhow::Result<()> {
    let dir = tempfile_dir()?;
    let d = seconds.to_string();
    let rrd = dir.join("rss.rrd");
    let csv = dir.join("rss.csv");
    let scenario: Vec<String> = args
        .scenario
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let mut base: Vec<&str> = vec!["run"];
    base.extend(scenario.iter().map(String::as_str));
    base.extend(["--plant", "engine", "--duration", &d]);
    let mut plain = base.clone();
    plain.push("--no-save");
    let (bare, t_bare) = child_peak_rss(&plain)?;
    let mut full = base.clone();
    full.extend([
        "--save",
        rrd.to_str().unwrap_or_default(),
        "--csv",
        csv.to_str().unwrap_or_default(),
    ]);
    let (with, t_with) = child_peak_rss(&full)?;
    let size = |p: &Path| {
        std::fs::metadata(p)
            .map(|m| m.len() as f64 / (1 << 20) as f64)
            .unwrap_or(0.0)
    };
    let (rrd_mib, csv_mib) = (size(&rrd), size(&csv));
    let _ = std::fs::remove_dir_all(&dir);
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "simulated_s": seconds,
                "peak_rss_mib_no_outputs": bare,
                "peak_rss_mib_recording_and_csv": with,
                "wall_s_no_outputs": t_bare,
                "wall_s_recording_and_csv": t_with,
                "recording_mib": rrd_mib,
                "csv_mib": csv_mib,
            })
        );
    } else {
        println!("ngpc bench --rss: {seconds} s simulated on the engine (ngpc run)");
        println!("  --no-save               : peak RSS {bare:>8.1} MiB ({t_bare:.1} s)");
        println!(
            "  recording + CSV         : peak RSS {with:>8.1} MiB ({t_with:.1} s; recording {rrd_mib:.0} MiB, CSV {csv_mib:.0} MiB)"
        );
    }
    Ok(())
}

pub fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    if let Some(seconds) = args.rss {
        return rss(args, seconds);
    }
    let sc = match &args.scenario {
        Some(p) => Scenario::load(p)?,
        None => Scenario::builtin_default()?,
    };
    let spec = sc.controllers[0].clone();
    let dir = tempfile_dir()?;
    let rrd = dir.join("bench.rrd");
    let mut old_sc = sc.clone();
    old_sc.construction = ngpc_testbed::plant::Construction::JointLocked;
    let (mut engine, mut recorded, mut model) = (Vec::new(), Vec::new(), Vec::new());
    let (mut old, mut par1, mut par2) = (Vec::new(), Vec::new(), Vec::new());
    let mut batch = Vec::new();
    for _ in 0..args.repeat {
        engine.push(loop_rate(&sc, PlantKind::Engine, &spec, args.steps, None)?);
        old.push(loop_rate(
            &old_sc,
            PlantKind::Engine,
            &spec,
            args.steps,
            None,
        )?);
        par1.push(parallel_rate(&sc, &spec, args.steps, 1)?);
        batch.push(batch_rate(&sc, &spec, args.steps, BATCH)?);
        par2.push(parallel_rate(&sc, &spec, args.steps, 2)?);
        recorded.push(loop_rate(
            &sc,
            PlantKind::Engine,
            &spec,
            args.steps,
            Some(&rrd),
        )?);
        model.push(loop_rate(
            &sc,
            PlantKind::Model,
            &spec,
            args.steps * 20,
            None,
        )?);
    }
    let _ = std::fs::remove_dir_all(&dir);
    let mut ns = std::collections::BTreeMap::new();
    for kind in ControllerKind::ALL {
        if kind == ControllerKind::PiPredictive {
            continue; // needs a relative-degree-1 model; the slider has 2
        }
        let reps: Vec<f64> = (0..args.repeat)
            .map(|_| controller_ns(&sc, kind, 2_000_000))
            .collect::<anyhow::Result<_>>()?;
        ns.insert(kind.name().to_owned(), median(reps));
    }
    let (e, r) = (median(engine), median(recorded));
    let report = Report {
        scenario: sc.name.clone(),
        controller: spec.label.clone(),
        steps: args.steps,
        repeat: args.repeat,
        engine_steps_per_s: e,
        engine_joint_locked_steps_per_s: median(old.clone()),
        engine_speedup_over_joint_locked: e / median(old),
        parallel_speedup: median(par2) / median(par1),
        engine_batch_sliders: BATCH,
        engine_batch_slider_steps_per_s: median(batch.clone()),
        engine_batch_over_single: median(batch) / e,
        engine_recorded_steps_per_s: r,
        recording_overhead_pct: (e / r - 1.0) * 100.0,
        model_steps_per_s: median(model),
        controller_ns_per_update: ns,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "ngpc bench: scenario {}, controller {}, {} steps x {} (median)",
            report.scenario, report.controller, report.steps, report.repeat
        );
        println!(
            "  engine closed loop, recording off : {:>12.0} steps/s",
            report.engine_steps_per_s
        );
        println!(
            "  engine, old joint-locked build    : {:>12.0} steps/s (new is {:.2}x)",
            report.engine_joint_locked_steps_per_s, report.engine_speedup_over_joint_locked
        );
        println!(
            "  8 independent runs, 2 threads / 1 : {:>12.2}x",
            report.parallel_speedup
        );
        println!(
            "  engine batch of {} sliders         : {:>12.0} slider-steps/s ({:.2}x one alone)",
            report.engine_batch_sliders,
            report.engine_batch_slider_steps_per_s,
            report.engine_batch_over_single
        );
        println!(
            "  engine closed loop, recording on  : {:>12.0} steps/s ({:+.1} % time)",
            report.engine_recorded_steps_per_s, report.recording_overhead_pct
        );
        println!(
            "  model plant closed loop           : {:>12.0} steps/s",
            report.model_steps_per_s
        );
        for (k, v) in &report.controller_ns_per_update {
            println!("  {k:<16} update + commit     : {v:>12.1} ns");
        }
    }
    Ok(())
}

fn tempfile_dir() -> anyhow::Result<std::path::PathBuf> {
    let d = std::env::temp_dir().join(format!("ngpc-bench-{}", std::process::id()));
    std::fs::create_dir_all(&d)?;
    Ok(d)
}
