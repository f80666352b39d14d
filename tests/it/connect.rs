//! `ngpc run --connect` with no viewer listening (issue 29 §6): it says at once which address it
//! waits at and what to start, stops on the first SIGINT or SIGTERM (130 / 143) and fails after
//! `--connect-timeout` with one error; in every case nothing ran and no file was left behind.
//! The port is one nothing listens on (bound and released by the test).

use std::io::BufRead as _;
use std::path::Path;
use std::process::{Child, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use crate::common::{READY_TIMEOUT, ngpc_cmd, ngpc_in, signal, walk};

/// A port on 127.0.0.1 that nothing listens on (bound, then released).
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

/// `ngpc run` with the built-in scenario, streaming to `url`, the other outputs asked for in
/// `dir`, its stderr read line by line on a thread (each line sent to the receiver).
fn spawn_run(dir: &Path, url: &str, extra: &[&str]) -> (Child, Receiver<String>) {
    let mut child = ngpc_cmd(dir)
        .args([
            "run",
            "--connect",
            url,
            "--csv",
            "out/run.csv",
            "--summary",
            "out/run.json",
            "--plot",
            "out/run.png",
        ])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(err).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    (child, rx)
}

/// Waits for a stderr line holding every one of `needles` while the child still runs: fails,
/// with what it said, if the child exits first (or after [`READY_TIMEOUT`], as a fail-safe).
fn wait_for_line(child: &mut Child, rx: &Receiver<String>, needles: &[&str]) -> String {
    let start = Instant::now();
    let mut said = Vec::new();
    loop {
        match rx.recv_timeout(Duration::from_millis(20)) {
            Ok(line) => {
                if needles.iter().all(|n| line.contains(n)) {
                    assert!(
                        child.try_wait().unwrap().is_none(),
                        "the child had exited when it said: {line}"
                    );
                    return line;
                }
                said.push(line);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                let status = child.wait().unwrap();
                panic!("the child exited ({status}) without saying {needles:?}: {said:?}");
            }
        }
        if start.elapsed() > READY_TIMEOUT {
            let _ = child.kill();
            panic!("no line with {needles:?} after {READY_TIMEOUT:?}: {said:?}");
        }
    }
}

/// The rest of the child's stderr once it has exited.
fn rest(rx: &Receiver<String>) -> String {
    rx.iter().collect::<Vec<_>>().join("\n")
}

/// Nothing of the job is left in `dir`: no output, no temporary file, no folder it made.
fn assert_nothing_left(dir: &Path) {
    let left = walk(dir);
    assert!(left.is_empty(), "files left behind: {left:?}");
    assert!(!dir.join("out").exists(), "the outputs' folder was made");
    assert!(
        !dir.join("recordings").exists(),
        "a recordings folder was made"
    );
}

#[test]
fn with_no_viewer_it_says_what_it_waits_for_and_the_first_signal_stops_it() {
    for (sig, code, name) in [
        (libc::SIGINT, 130, "SIGINT"),
        (libc::SIGTERM, 143, "SIGTERM"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let port = free_port();
        let url = format!("rerun+http://127.0.0.1:{port}/proxy");
        // A wait far beyond the test's: only the signal can end it.
        let (mut child, rx) = spawn_run(dir.path(), &url, &["--connect-timeout", "100000"]);
        let line = wait_for_line(
            &mut child,
            &rx,
            &[
                "waiting for a Rerun viewer at",
                &url,
                &format!("`rerun --port {port}`"),
                "--connect-timeout",
            ],
        );
        assert!(line.contains("100000 s"), "the wait is stated: {line}");
        // Nothing is made while it waits.
        assert_nothing_left(dir.path());
        signal(&child, sig);
        let status = child.wait().unwrap();
        let err = rest(&rx);
        assert_eq!(status.code(), Some(code), "{name}: {err}");
        assert!(
            err.contains(&format!(
                "interrupted by {name} while waiting for the viewer: nothing ran and nothing was \
                 written"
            )),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert_nothing_left(dir.path());
    }
}

#[test]
fn with_no_viewer_the_timeout_ends_it_with_one_error_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    // 1 s: past the half second after which it says what it waits for.
    let (mut child, rx) = spawn_run(dir.path(), &url, &["--connect-timeout", "1"]);
    wait_for_line(&mut child, &rx, &["waiting for a Rerun viewer at", &url]);
    let status = child.wait().unwrap();
    let err = rest(&rx);
    assert_eq!(status.code(), Some(1), "{err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    for needle in [
        url.as_str(),
        "no Rerun viewer answered within 1 s (--connect-timeout)",
        "nothing ran and nothing was written",
        &format!("`rerun --port {port}`"),
        "--save FILE.rrd",
    ] {
        assert!(errors[0].contains(needle), "{needle}: {}", errors[0]);
    }
    assert_nothing_left(dir.path());

    // The default address names plain `rerun` (checked where nothing listens on its port).
    if std::net::TcpListener::bind("127.0.0.1:9876").is_ok() {
        let (code, _, err) = ngpc_in(
            dir.path(),
            &["run", "--connect", "--connect-timeout", "0.2"],
        );
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains("rerun+http://127.0.0.1:9876/proxy") && err.contains("Start `rerun` in"),
            "{err}"
        );
        assert_nothing_left(dir.path());
    }
}

#[test]
fn the_wait_has_a_stated_default_and_refuses_what_is_not_a_wait() {
    let dir = tempfile::tempdir().unwrap();
    let (code, help, _) = ngpc_in(dir.path(), &["run", "--help"]);
    assert_eq!(code, 0);
    let flag = help
        .split("--connect-timeout")
        .nth(1)
        .expect("--connect-timeout in run's help");
    assert!(flag.contains("[default: 30]"), "{flag}");
    let url = format!("rerun+http://127.0.0.1:{}/proxy", free_port());
    for bad in ["0", "-1", "nan", "inf", "abc", ""] {
        let flag = format!("--connect-timeout={bad}");
        let (code, _, err) = ngpc_in(dir.path(), &["run", "--connect", &url, &flag]);
        assert_eq!(code, 2, "{bad:?}: {err}");
        assert!(err.contains("a wait in seconds"), "{bad:?}: {err}");
    }
    // Without --connect there is nothing to wait for.
    let (code, _, err) = ngpc_in(dir.path(), &["run", "--connect-timeout", "5"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--connect"), "{err}");
    // Not a viewer's address: bad input at once.
    let (code, _, err) = ngpc_in(dir.path(), &["run", "--connect", "http://[::1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a viewer address"), "{err}");
    assert_nothing_left(dir.path());
}
