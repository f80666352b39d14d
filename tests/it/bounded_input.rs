//! Every input file is read within its limit and as text the same way: a device, a FIFO fed
//! forever or a sparse file of gigabytes is refused with exit 2 and one message naming the file
//! and the limit, at a few MB of memory (the child's peak RSS, from wait4); a file of exactly
//! its limit is read; text that is not UTF-8 is refused naming the line of the first bad byte,
//! and a byte-order mark is skipped for scenarios, URDFs, baselines and CSVs alike.

use std::ffi::CString;
use std::io::Write;
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use ngpc_testbed::output::csv::MAX_CSV_BYTES;
use ngpc_testbed::scenario::MAX_SCENARIO_BYTES;
use ngpc_testbed::study::check::MAX_BASELINE_BYTES;

use crate::common::{
    READY_TIMEOUT, ngpc_cmd, ngpc_in, ngpc_ok, root, scenario_text, short_scenario,
};

/// A refused input costs the binary's own few MB and at most the limit it reads (1 MiB for a
/// scenario, a baseline or a CSV record, 8 MiB for a URDF, twice that while a buffer grows).
const MAX_REFUSAL_RSS_KIB: i64 = 64 << 10;

/// `ngpc ARGS` in `dir`: (exit code, stderr, peak RSS in KiB), waited for by `wait4` so the
/// peak is the child's own; killed (and the test failed) if it runs past [`READY_TIMEOUT`].
// The child is reaped by wait4 (which std's wait does not give the RSS of).
#[allow(clippy::zombie_processes)]
fn measured(dir: &Path, args: &[&str]) -> (i32, String, i64) {
    let mut child = ngpc_cmd(dir)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let start = Instant::now();
    let (status, usage) = loop {
        let mut status = 0;
        // SAFETY: a zeroed rusage is a valid value for wait4 to fill.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        // SAFETY: wait4 on our own child, with valid pointers; WNOHANG returns 0 while it runs.
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        assert!(r >= 0, "wait4: {}", std::io::Error::last_os_error());
        if r == pid {
            break (status, usage);
        }
        if start.elapsed() > READY_TIMEOUT {
            let _ = child.kill();
            panic!("{args:?} still running after {READY_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        -libc::WTERMSIG(status)
    };
    (code, err, usage.ru_maxrss)
}

/// A FIFO at `path` fed with `head` and then `chunk` forever by a thread, until its reader
/// goes away; the thread, to join once the reader has gone.
fn fed_fifo(path: &Path, head: &'static [u8], chunk: &'static [u8]) -> std::thread::JoinHandle<()> {
    let c = CString::new(path.as_os_str().as_bytes()).unwrap();
    // SAFETY: mkfifo with a valid C string.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let path = path.to_owned();
    std::thread::spawn(move || {
        // Blocks until the reader opens it; a write fails (EPIPE: Rust ignores SIGPIPE) once
        // the reader has closed it.
        let Ok(mut w) = std::fs::OpenOptions::new().write(true).open(&path) else {
            return;
        };
        if w.write_all(head).is_err() {
            return;
        }
        while w.write_all(chunk).is_ok() {}
    })
}

/// Lets a writer blocked opening `fifo` go on (if its reader never opened it), then joins it.
fn release(fifo: &Path, writer: std::thread::JoinHandle<()>) {
    use std::os::unix::fs::OpenOptionsExt;
    let r = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(fifo)
        .unwrap();
    drop(r);
    writer.join().unwrap();
}

/// A sparse file of `bytes` (no disk used).
fn sparse(path: &Path, bytes: u64) {
    std::fs::File::create(path).unwrap().set_len(bytes).unwrap();
}

/// The refusal is exit 2, one line naming `file` and `limit`, at a bounded peak RSS.
fn assert_refused(what: &str, (code, err, rss_kib): (i32, String, i64), file: &str, limit: &str) {
    assert_eq!(code, 2, "{what}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
    assert!(
        err.contains(file) && err.contains(limit),
        "{what}: names {file} and {limit}: {err}"
    );
    assert!(
        rss_kib < MAX_REFUSAL_RSS_KIB,
        "{what}: peak RSS {rss_kib} KiB (at most {MAX_REFUSAL_RSS_KIB})"
    );
}

/// The default scenario in `dir` with its plant's URDF at `urdf`.
fn scenario_with_urdf(dir: &Path, urdf: &Path) -> PathBuf {
    let text = scenario_text("default", &[]);
    let line = text.lines().find(|l| l.starts_with("urdf = ")).unwrap();
    let text = text.replacen(line, &format!("urdf = \"{}\"", urdf.display()), 1);
    let p = dir.join("u.toml");
    std::fs::write(&p, text).unwrap();
    p
}

// 10 hostile cases: /dev/zero, a FIFO fed forever and a 4 GiB sparse file as a scenario;
// /dev/zero and a 4 GiB sparse file as its URDF; a 2 MB baseline and /dev/zero as one; /dev/zero,
// a sparse file one byte over the limit and a FIFO of one endless record as a CSV to plot.
#[test]
fn devices_fifos_and_sparse_files_are_refused_at_their_limit_in_a_few_mb() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenario_limit = format!("at most {MAX_SCENARIO_BYTES} bytes");
    assert_refused(
        "run /dev/zero",
        measured(d, &["run", "/dev/zero"]),
        "/dev/zero",
        &scenario_limit,
    );
    let fifo = d.join("fed.toml");
    let writer = fed_fifo(&fifo, b"", b"# a comment line that never ends the file\n");
    assert_refused(
        "run FIFO",
        measured(d, &["run", fifo.to_str().unwrap()]),
        "fed.toml",
        &scenario_limit,
    );
    release(&fifo, writer);
    sparse(&d.join("sparse.toml"), 4 << 30);
    assert_refused(
        "run sparse",
        measured(d, &["run", "sparse.toml"]),
        "sparse.toml: cannot read the scenario: 4294967296 bytes",
        &scenario_limit,
    );

    let urdf_limit = "a URDF may have at most 8388608 bytes (8 MiB)";
    let sc = scenario_with_urdf(d, Path::new("/dev/zero"));
    let (code, err, rss) = measured(d, &["run", sc.to_str().unwrap(), "--no-save"]);
    assert_refused(
        "URDF /dev/zero",
        (code, err, rss),
        "plant.urdf: /dev/zero",
        urdf_limit,
    );
    sparse(&d.join("sparse.urdf"), 4 << 30);
    let sc = scenario_with_urdf(d, &d.join("sparse.urdf"));
    assert_refused(
        "URDF sparse",
        measured(d, &["run", sc.to_str().unwrap(), "--no-save"]),
        "sparse.urdf: cannot read the URDF: 4294967296 bytes",
        urdf_limit,
    );

    let baselines = d.join("baselines");
    std::fs::create_dir(&baselines).unwrap();
    let mut big = b"{\"scenario\": \"x\", \"description\": \"".to_vec();
    big.resize(2_000_000, b'x');
    big.extend_from_slice(b"\"}\n");
    std::fs::write(baselines.join("big.json"), big).unwrap();
    let baseline_limit = format!("at most {MAX_BASELINE_BYTES} bytes");
    assert_refused(
        "2 MB baseline",
        measured(d, &["check", "--baseline", "baselines"]),
        "big.json: cannot read the baseline: 2000003 bytes",
        &baseline_limit,
    );
    std::fs::remove_file(baselines.join("big.json")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", baselines.join("zero.json")).unwrap();
    assert_refused(
        "/dev/zero baseline",
        measured(d, &["check", "--baseline", "baselines"]),
        "zero.json: cannot read the baseline: more than",
        &baseline_limit,
    );

    assert_refused(
        "plot /dev/zero",
        measured(d, &["plot", "/dev/zero", "-o", "z.png"]),
        "/dev/zero: cannot read the CSV: line 1: a record of more than 1048576 bytes",
        "1 MiB",
    );
    sparse(&d.join("big.csv"), MAX_CSV_BYTES + 1);
    assert_refused(
        "plot sparse",
        measured(d, &["plot", "big.csv"]),
        &format!("big.csv: cannot read the CSV: {} bytes", MAX_CSV_BYTES + 1),
        &format!("at most {MAX_CSV_BYTES} bytes (1 GiB)"),
    );
    let fifo = d.join("fed.csv");
    let header: &[u8] = b"plant,controller,time[s],reference[m],error[m],disturbance_estimate[N],\
        true_lumped_disturbance[N],u_applied[u]\nengine,";
    let writer = fed_fifo(&fifo, header, b"aaaaaaaaaaaaaaaa");
    assert_refused(
        "plot FIFO",
        measured(d, &["plot", fifo.to_str().unwrap(), "-o", "f.png"]),
        "fed.csv: cannot read the CSV: line 2: a record of more than",
        "1 MiB",
    );
    release(&fifo, writer);
    assert!(!d.join("z.png").exists() && !d.join("f.png").exists());
}

// 2 cases: a scenario of exactly MAX_SCENARIO_BYTES runs, one byte more is refused.
#[test]
fn a_scenario_of_exactly_its_limit_is_read_and_one_byte_more_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut text = scenario_text("default", &[]);
    text.push('#');
    let pad = MAX_SCENARIO_BYTES - text.len() - 1;
    text.push_str(&"x".repeat(pad));
    text.push('\n');
    assert_eq!(text.len(), MAX_SCENARIO_BYTES);
    std::fs::write(d.join("full.toml"), &text).unwrap();
    let args = ["--no-save", "--plant", "model", "--duration", "0.01"];
    ngpc_ok(d, &[&["run", "full.toml"][..], &args].concat());
    text.insert(text.len() - 1, 'x');
    std::fs::write(d.join("over.toml"), &text).unwrap();
    let (code, _, err) = ngpc_in(d, &[&["run", "over.toml"][..], &args].concat());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!(
            "over.toml: cannot read the scenario: {} bytes",
            MAX_SCENARIO_BYTES + 1
        )),
        "{err}"
    );
}

/// `bytes` with a byte-order mark in front.
fn with_bom(bytes: &[u8]) -> Vec<u8> {
    [&b"\xEF\xBB\xBF"[..], bytes].concat()
}

/// `text` with its `line`-th line (1-based) given a 0xFF byte after `col - 1` characters.
fn bad_byte_at(text: &str, line: usize, col: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            let at = l.char_indices().nth(col - 1).map_or(l.len(), |(b, _)| b);
            out.extend_from_slice(&l.as_bytes()[..at]);
            out.push(0xFF);
            out.extend_from_slice(&l.as_bytes()[at..]);
        } else {
            out.extend_from_slice(l.as_bytes());
        }
    }
    out
}

// 8 cases: a byte that is not UTF-8 in a scenario, a URDF, a baseline and a CSV is refused
// naming its line; a byte-order mark in front of each of the four is skipped (the baseline's
// was refused before).
#[test]
fn a_bad_byte_is_located_and_a_byte_order_mark_is_skipped_in_every_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let short = ["--no-save", "--plant", "model", "--duration", "0.01"];

    // Scenario: the bad byte in the description's string.
    let text = scenario_text("default", &[]);
    let line = text
        .lines()
        .position(|l| l.starts_with("description"))
        .unwrap()
        + 1;
    std::fs::write(d.join("bad.toml"), bad_byte_at(&text, line, 20)).unwrap();
    let (code, _, err) = ngpc_in(d, &["run", "bad.toml"]);
    assert_eq!(code, 2, "{err}");
    let at =
        format!("bad.toml: cannot read the scenario: line {line}, column 20: byte 0xff is not");
    assert!(err.contains(&at), "{err}");
    std::fs::write(d.join("bom.toml"), with_bom(text.as_bytes())).unwrap();
    ngpc_ok(d, &[&["run", "bom.toml"][..], &short].concat());

    // URDF.
    let urdf = std::fs::read_to_string(root().join("models/slider.urdf")).unwrap();
    std::fs::write(d.join("bad.urdf"), bad_byte_at(&urdf, 5, 1)).unwrap();
    let sc = scenario_with_urdf(d, &d.join("bad.urdf"));
    let (code, _, err) = ngpc_in(d, &["run", sc.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("bad.urdf: cannot read the URDF: line 5, column 1: byte 0xff"),
        "{err}"
    );
    std::fs::write(d.join("bom.urdf"), with_bom(urdf.as_bytes())).unwrap();
    let sc = scenario_with_urdf(d, &d.join("bom.urdf"));
    ngpc_ok(d, &[&["run", sc.to_str().unwrap()][..], &short].concat());

    // Baseline: bless a short scenario, then spoil or mark the file.
    let sc = short_scenario(d, "default", 0.02);
    ngpc_ok(d, &["check", &sc, "--baseline", "b", "--bless"]);
    let path = d.join("b/default.json");
    let json = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, with_bom(json.as_bytes())).unwrap();
    let out = ngpc_ok(d, &["check", "--baseline", "b"]);
    assert!(out.starts_with("ok "), "{out}");
    std::fs::write(&path, bad_byte_at(&json, 2, 3)).unwrap();
    let (code, _, err) = ngpc_in(d, &["check", "--baseline", "b"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("default.json: cannot read the baseline: line 2, column 3: byte 0xff"),
        "{err}"
    );

    // CSV.
    ngpc_ok(
        d,
        &[&["run", "bom.toml", "--csv", "r.csv"][..], &short].concat(),
    );
    let csv = std::fs::read_to_string(d.join("r.csv")).unwrap();
    std::fs::write(d.join("bom.csv"), with_bom(csv.as_bytes())).unwrap();
    ngpc_ok(d, &["plot", "bom.csv", "-o", "bom.png"]);
    assert!(d.join("bom.png").exists());
    std::fs::write(d.join("bad.csv"), bad_byte_at(&csv, 4, 3)).unwrap();
    let (code, _, err) = ngpc_in(d, &["plot", "bad.csv", "-o", "bad.png"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("bad.csv: cannot read the CSV: line 4, cell 1: not UTF-8"),
        "{err}"
    );
}
