//! `ngpc bench --rss`: the peak memory of a long `ngpc run`, measured on the `ngpc` binary run
//! as a child process (the in-process measurements are the library's, `ngpc_study::bench`).
//! It spawns the binary, so it lives here, above the library, beside the front ends that know
//! it.

use std::path::Path;
use std::time::Instant;

use ngpc_sim::plant::PlantKind;
use ngpc_study::bench::{BenchError, stopped, temp_dir};
use ngpc_study::run::Interrupt;

/// The peak memory of a long `ngpc run` on the engine (the model plant for a scenario that
/// does not run on the engine), with and without outputs.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RssReport {
    /// The plant it ran on.
    pub plant: PlantKind,
    /// Simulated seconds.
    pub simulated_s: f64,
    /// Peak resident set of `--no-save`, in MiB.
    pub peak_rss_mib_no_outputs: f64,
    /// Peak resident set with the recording and the CSV, in MiB.
    pub peak_rss_mib_recording_and_csv: f64,
    /// Wall time of `--no-save`, in s.
    pub wall_s_no_outputs: f64,
    /// Wall time with the recording and the CSV, in s.
    pub wall_s_recording_and_csv: f64,
    /// The recording's size in MiB.
    pub recording_mib: f64,
    /// The CSV's size in MiB.
    pub csv_mib: f64,
}

/// The peak memory and wall time of `ngpc run [SCENARIO] [--set KEY=VALUE]... --plant PLANT
/// --duration SECONDS`,
/// run as a child of `exe` (the `ngpc` binary), with `--no-save` and with a recording and CSV
/// into a temporary folder. A signal caught by `interrupt` kills the child, waits for it and
/// removes the folder before it returns [`BenchError::Interrupted`]; the child dies with this
/// process too, however that ends (`PR_SET_PDEATHSIG`).
pub fn rss(
    exe: &Path,
    scenario: Option<&Path>,
    set: &[String],
    plant: PlantKind,
    seconds: f64,
    interrupt: &Interrupt,
) -> Result<RssReport, BenchError> {
    let dir = temp_dir()?;
    let d = seconds.to_string();
    let rrd = dir.path().join("rss.rrd");
    let csv = dir.path().join("rss.csv");
    let scenario: Vec<String> = scenario.iter().map(|p| p.display().to_string()).collect();
    let mut base: Vec<&str> = vec!["run"];
    base.extend(scenario.iter().map(String::as_str));
    for s in set {
        base.extend(["--set", s.as_str()]);
    }
    base.extend(["--plant", plant.name(), "--duration", &d]);
    let mut plain = base.clone();
    plain.push("--no-save");
    let (bare, t_bare) = child_peak_rss(exe, &plain, interrupt)?;
    let mut full = base.clone();
    full.extend([
        "--save",
        rrd.to_str().unwrap_or_default(),
        "--csv",
        csv.to_str().unwrap_or_default(),
    ]);
    let (with, t_with) = child_peak_rss(exe, &full, interrupt)?;
    let size = |p: &Path| {
        std::fs::metadata(p)
            .map(|m| m.len() as f64 / (1 << 20) as f64)
            .unwrap_or(0.0)
    };
    let report = RssReport {
        plant,
        simulated_s: seconds,
        peak_rss_mib_no_outputs: bare,
        peak_rss_mib_recording_and_csv: with,
        wall_s_no_outputs: t_bare,
        wall_s_recording_and_csv: t_with,
        recording_mib: size(&rrd),
        csv_mib: size(&csv),
    };
    dir.close()?;
    Ok(report)
}

/// How often the wait for a child looks for a signal, in ms (default 20: a signal is acted on
/// within that).
const CHILD_POLL_MS: u64 = 20;

/// Runs `exe ARGS` as a child and returns its peak resident set in MiB and its wall time; a
/// signal caught by `interrupt` meanwhile kills the child and waits for it.
fn child_peak_rss(
    exe: &Path,
    args: &[&str],
    interrupt: &Interrupt,
) -> Result<(f64, f64), BenchError> {
    use std::os::unix::process::CommandExt as _;
    stopped(interrupt)?;
    let t = Instant::now();
    // SAFETY: getpid is async-signal-safe.
    let parent = unsafe { libc::getpid() };
    let mut cmd = std::process::Command::new(exe);
    cmd.args(args).stdout(std::process::Stdio::null());
    // SAFETY: between fork and exec the child calls only prctl, getppid and raise, which are
    // async-signal-safe. It dies with its parent, also when the parent is killed outright or
    // exits at a second signal; a parent gone before the prctl is seen by getppid.
    unsafe {
        cmd.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            if libc::getppid() != parent {
                libc::raise(libc::SIGKILL);
            }
            Ok(())
        });
    }
    let child = cmd.spawn().map_err(anyhow::Error::from)?;
    let pid = child.id() as i32;
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value; wait4 fills it for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: wait4 on our own child, with valid out-pointers.
        let got = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if got < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return Err(anyhow::anyhow!("wait4: {e}").into());
        }
        if let Some(sig) = interrupt.caught() {
            if got == 0 {
                // SAFETY: kill and a blocking wait4 on our own child, not yet reaped.
                unsafe {
                    libc::kill(pid, libc::SIGKILL);
                    while libc::wait4(pid, &mut status, 0, &mut usage) < 0
                        && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted
                    {
                    }
                }
            }
            return Err(BenchError::Interrupted(sig));
        }
        if got == pid {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(CHILD_POLL_MS));
    }
    if !(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0) {
        return Err(anyhow::anyhow!("ngpc {} failed (status {status})", args.join(" ")).into());
    }
    // ru_maxrss is in KiB on Linux.
    Ok((usage.ru_maxrss as f64 / 1024.0, t.elapsed().as_secs_f64()))
}
