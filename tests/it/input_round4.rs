//! Input, once more (issue 29 §8), through the binary as a user drives it: a tower of constant
//! powers refused as nested too deep in `model`, `run` and `sweep`; a long formula echoed as a
//! window; numbers echoed in one format; bidi and format characters refused in a unit; a
//! closed stderr keeps the exit code; `--set` on top-level keys, on the URDF and with a line
//! break in its key; and `ngpc plot` reads every CSV `ngpc run --csv` writes.

use std::path::Path;
use std::process::Stdio;

use crate::common::{ngpc_cmd, ngpc_in, ngpc_ok, root, scenario_copy, scenario_file};

/// The tank's outflow formula, which the tests below edit.
const TANK_F: &str = "f = [\"-a*sqrt(2*g0*h)/A\"]";

/// A copy of the shipped tank with `f` replaced by `f`, in `dir`.
fn tank_with_f(dir: &Path, f: &str) -> String {
    scenario_copy(dir, "tank-level", &[(TANK_F, &format!("f = [\"{f}\"]"))])
}

/// Every way the three commands that read formulas refuse one: exit 2, the message holding
/// `needle`, no panic, at most `max_len` bytes of stderr.
fn refused_everywhere(dir: &Path, scenario: &str, needle: &str, max_len: usize) -> usize {
    let runs: [&[&str]; 3] = [
        &["model", scenario],
        &["run", scenario, "--no-save"],
        &[
            "sweep",
            scenario,
            "--set",
            "controller.horizon_s=1,2",
            "--csv",
            "sweep.csv",
        ],
    ];
    for args in runs {
        let (code, _, err) = ngpc_in(dir, args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.len() <= max_len, "{args:?}: {} bytes", err.len());
    }
    runs.len()
}

#[test]
fn a_tower_of_constant_powers_is_nested_too_deep_in_model_run_and_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut cases = 0;
    // 69 twos, 137 characters: the tower that panicked in the constant folding; and the same
    // beside a state, and a constant exponent whose stack is twice its nesting.
    let tower = vec!["2"; 69].join("^");
    assert_eq!(tower.len(), 137);
    let mut twice = String::from("1");
    for _ in 0..40 {
        twice = format!("1+1*({twice})");
    }
    for f in [
        format!("-a*sqrt(2*g0*h)/A + 0*{tower}"),
        format!("-a*sqrt(2*g0*h)/A + 0*h^{tower}"),
        format!("-a*sqrt(2*g0*h)/A + 0*2^({twice})"),
    ] {
        let s = tank_with_f(d, &f);
        cases += refused_everywhere(d, &s, "nested too deep", 4000);
    }
    // A short tower is the number it is: 2^2^2 = 16 (L_f h = f at h = 0.5, in the model's
    // own report), and 2^3^2 = 2^9.
    for (tower, value) in [("2^2^2", 16.0), ("2^3^2/512", 1.0)] {
        let s = tank_with_f(d, &format!("{tower} - a*sqrt(2*g0*h)/A"));
        let r: serde_json::Value =
            serde_json::from_str(&ngpc_ok(d, &["model", &s, "--json", "--at", "h=0.5"])).unwrap();
        let lfh = r["lie_derivatives"][1].as_f64().unwrap();
        let want = value - 0.002 * (2.0f64 * 9.81 * 0.5).sqrt() / 0.5;
        assert!((lfh - want).abs() <= 1e-12, "{tower}: {lfh} vs {want}");
        cases += 1;
    }
    println!("{cases} cases");
}

#[test]
fn a_long_formula_is_echoed_as_a_window_around_its_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 100 000 characters: refused for its length, the echo a window at the column it names.
    let mut f = String::from("-a*sqrt(2*g0*h)/A");
    while f.len() < 100_000 {
        f.push_str(" + 0*h");
    }
    let s = tank_with_f(d, &f);
    refused_everywhere(d, &s, "a formula may have at most 4096", 2000);
    let (_, _, err) = ngpc_in(d, &["model", &s]);
    assert!(err.contains("column 4097"), "{err}");
    assert!(err.contains('…'), "the window says it is cut: {err}");
    // A formula just under the limit with an unknown name far in: the window is around it.
    let mut f = String::from("-a*sqrt(2*g0*h)/A");
    while f.len() < 4000 {
        f.push_str(" + 0*h");
    }
    f.push_str(" + zz");
    let s = tank_with_f(d, &f);
    let (code, _, err) = ngpc_in(d, &["model", &s]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown name `zz`"), "{err}");
    let echoed = err.split(" = ").nth(1).unwrap_or("");
    assert!(echoed.contains("zz"), "the window holds the column: {err}");
    assert!(err.len() < 2000, "{} bytes: {err}", err.len());
}

#[test]
fn a_unit_with_a_bidi_override_or_a_format_character_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut cases = 0;
    for c in [
        '\u{202e}', '\u{202a}', '\u{202b}', '\u{202c}', '\u{202d}', '\u{2066}', '\u{2067}',
        '\u{2068}', '\u{2069}', '\u{200e}', '\u{200f}', '\u{061c}', '\u{200b}', '\u{feff}',
        '\u{2028}', '\u{7}',
    ] {
        let unit = format!("m{c}s");
        let s = scenario_copy(
            d,
            "tank-level",
            &[(
                "units = { h = \"m\" }",
                // TOML's escapes, so the file itself is plain ASCII.
                &format!(
                    "units = {{ h = \"{}\" }}",
                    unit.chars()
                        .map(|c| format!("\\U{:08X}", c as u32))
                        .collect::<String>()
                ),
            )],
        );
        let (code, _, err) = ngpc_in(d, &["model", &s]);
        assert_eq!(code, 2, "U+{:04X}: {err}", c as u32);
        assert!(
            err.contains(&format!("U+{:04X}", c as u32)) && err.contains("model.units.h"),
            "U+{:04X}: {err}",
            c as u32
        );
        assert!(
            !err.contains(c),
            "the message holds the character itself: {err:?}"
        );
        cases += 1;
    }
    // Printable units still pass, however exotic.
    for unit in ["m³", "µm", "Ω·m", "°C", "kg/m^3"] {
        let s = scenario_copy(
            d,
            "tank-level",
            &[(
                "units = { h = \"m\" }",
                &format!("units = {{ h = \"{unit}\" }}"),
            )],
        );
        ngpc_ok(d, &["model", &s]);
        cases += 1;
    }
    println!("{cases} cases");
}

/// `ngpc ARGS` in `dir` with its stderr a pipe whose reading end is closed before it starts:
/// its exit code.
fn code_with_closed_stderr(dir: &Path, args: &[&str]) -> i32 {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    ngpc_cmd(dir)
        .args(args)
        .stdout(Stdio::null())
        .stderr(writer)
        .status()
        .unwrap()
        .code()
        .unwrap_or(-1)
}

#[test]
fn a_closed_stderr_keeps_the_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bad = scenario_copy(d, "default", &[("duration_s = ", "duration_s = -")]);
    let diverging = crate::common::diverging_scenario(d, 0.5);
    let diverging = diverging.to_str().unwrap();
    let cases: [(&[&str], i32); 6] = [
        // Bad input: a scenario, a flag, an unknown key of --set.
        (&["run", &bad], 2),
        (&["run", "--duration", "-1"], 2),
        (&["model", &bad], 2),
        (&["run", "--set", "plant.nope.deeper=1"], 2),
        // A run that fails (exit 1), its warning and error both on the closed stderr.
        (&["run", diverging, "--plant", "engine", "--no-save"], 1),
        // Success with a warning on stderr.
        (
            &[
                "run",
                &scenario_file("tank-level"),
                "--no-save",
                "--duration",
                "0.1",
            ],
            0,
        ),
    ];
    for (args, want) in cases {
        // The same code as with a stderr that reads.
        let (code, _, err) = ngpc_in(d, args);
        assert_eq!(code, want, "{args:?}: {err}");
        assert_eq!(code_with_closed_stderr(d, args), want, "{args:?}");
    }
}

#[test]
fn set_takes_top_level_keys_names_itself_on_the_urdf_and_a_line_break_in_a_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // seed and name, on `scenario` (which prints them), `run` and `sweep`.
    let default = scenario_file("default");
    let out = ngpc_ok(
        d,
        &[
            "scenario",
            &default,
            "--set",
            "seed=3",
            "--set",
            "name=trial-7",
        ],
    );
    let doc: toml::Table = toml::from_str(&out).unwrap();
    assert_eq!(doc["seed"].as_integer(), Some(3), "{out}");
    assert_eq!(doc["name"].as_str(), Some("trial-7"), "{out}");
    let out = ngpc_ok(
        d,
        &[
            "run",
            "--set",
            "name=trial-7",
            "--no-save",
            "--duration",
            "0.1",
        ],
    );
    assert!(out.contains("scenario trial-7 "), "{out}");
    // A sweep over seeds: with sensor noise, the runs differ by seed and repeat with it.
    ngpc_ok(
        d,
        &[
            "sweep",
            &scenario_file("default"),
            "--set",
            "seed=1,2,1",
            "--set",
            "noise.position_std_m=1e-5",
            "--set",
            "timing.duration_s=0.3",
            "--csv",
            "seeds.csv",
        ],
    );
    let text = std::fs::read_to_string(d.join("seeds.csv")).unwrap();
    let mut rows = text.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    assert_eq!(header[1], "seed", "{text}");
    let iae = header.iter().position(|h| *h == "iae").unwrap();
    let by_seed = |seed: &str| -> Vec<String> {
        text.lines()
            .skip(1)
            .filter(|l| l.split(',').nth(1) == Some(seed))
            .map(|l| l.split(',').nth(iae).unwrap().to_owned())
            .collect()
    };
    let (one, two) = (by_seed("1"), by_seed("2"));
    assert_eq!(one.len(), 2 * two.len(), "{text}");
    assert_eq!(
        &one[..two.len()],
        &one[two.len()..],
        "one seed, one result: {text}"
    );
    assert_ne!(
        one[..two.len()],
        two[..],
        "another seed, another noise: {text}"
    );

    // Keys that are no top-level value, each told what is allowed.
    for (arg, says) in [
        ("plant=3", "`plant` is a table"),
        ("sede=3", "no top-level key `sede`"),
        ("=3", "no key before"),
    ] {
        let (code, _, err) = ngpc_in(d, &["run", "--set", arg]);
        assert_eq!(code, 2, "{arg}: {err}");
        assert!(
            err.contains(&format!("--set {arg}: ")) && err.contains(says),
            "{arg}: {err}"
        );
    }

    // The URDF: an error names the --set argument, as other keys' do.
    std::fs::write(d.join("broken.urdf"), "<robot name=\"r\"><link name=").unwrap();
    for urdf in ["missing.urdf", "broken.urdf"] {
        let arg = format!("plant.urdf={urdf}");
        let s = scenario_file("default");
        let (code, _, err) = ngpc_in(d, &["run", &s, "--set", &arg, "--no-save"]);
        assert_eq!(code, 2, "{arg}: {err}");
        assert!(err.contains(&format!("--set {arg}: ")), "{arg}: {err}");
        assert!(err.contains("plant.urdf"), "{arg}: {err}");
    }

    // A line break in a key: its own message, on one line, no TOML quoting.
    for key in [
        "plant.coulomb\n_n",
        "plant.\ncoulomb_n",
        "plant.coul\romb_n",
    ] {
        let arg = format!("{key}=0.3");
        let (code, _, err) = ngpc_in(d, &["run", "--set", &arg]);
        assert_eq!(code, 2, "{arg:?}: {err}");
        assert!(err.contains("a line break"), "{arg:?}: {err}");
        assert!(!err.contains("\"\"\""), "{arg:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{arg:?}: {err}");
    }
}

#[test]
fn plot_reads_every_csv_run_writes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut cases = 0;
    let scenarios = root().join("models/scenarios");
    let mut names: Vec<String> = std::fs::read_dir(&scenarios)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    for name in names {
        let file = scenarios.join(&name).display().to_string();
        let sc = ngpc_testbed::scenario::Scenario::load(Path::new(&file)).unwrap();
        let labels: Vec<String> = sc.controllers.iter().map(|c| c.label.clone()).collect();
        // Each controller alone (its own kind's columns), then all of them in one CSV.
        let mut jobs: Vec<Vec<&str>> = labels.iter().map(|l| vec![l.as_str()]).collect();
        jobs.push(Vec::new());
        for only in jobs {
            let csv = d.join("t.csv");
            let png = d.join("t.png");
            let _ = std::fs::remove_file(&png);
            let csv_s = csv.display().to_string();
            let mut args = vec![
                "run",
                &file,
                "--no-save",
                "--csv",
                &csv_s,
                "--duration",
                "0.05",
            ];
            for l in &only {
                args.extend(["--controller", l]);
            }
            for p in sc.plants() {
                args.extend(["--plant", p.name()]);
            }
            let (code, _, err) = ngpc_in(d, &args);
            assert!(code == 0 || code == 1, "{name} {only:?}: {err}");
            let (code, _, err) = ngpc_in(d, &["plot", &csv_s, "-o", png.to_str().unwrap()]);
            assert_eq!(code, 0, "{name} {only:?}: plot: {err}");
            assert!(
                std::fs::metadata(&png).unwrap().len() > 1000,
                "{name} {only:?}"
            );
            cases += 1;
        }
    }
    println!("{cases} CSVs plotted");
}

#[test]
fn numbers_are_echoed_in_one_format() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tank = scenario_file("tank-level");
    // A swept value that is refused: its variant named with 1e300, not 301 digits.
    let (code, _, err) = ngpc_in(
        d,
        &[
            "sweep",
            &tank,
            "--set",
            "reference.amplitude_m=1e300,0.1",
            "--csv",
            "s.csv",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("variant 0 (reference.amplitude_m=1e300)"),
        "{err}"
    );
    assert!(!err.contains("0000000000"), "{err}");
    // An override echoed in the run's header and written back by `ngpc scenario`: 1e-7, read
    // back exactly.
    let out = ngpc_ok(
        d,
        &[
            "run",
            &tank,
            "--no-save",
            "--duration",
            "0.01",
            "--set",
            "reference.amplitude_m=1e-7",
        ],
    );
    assert!(
        out.contains("set:     reference.amplitude_m = 1e-7\n"),
        "{out}"
    );
    let out = ngpc_ok(
        d,
        &["scenario", &tank, "--set", "reference.amplitude_m=1e-7"],
    );
    let doc: toml::Table = toml::from_str(&out).unwrap();
    assert_eq!(
        doc["reference"]["amplitude_m"].as_float(),
        Some(1e-7),
        "{out}"
    );
    // The run table: every cell is the summary's number as shown, and one that is not zero
    // never reads as zero (the tank's true disturbance ends at −8.7e-17).
    let out = ngpc_ok(
        d,
        &[
            "run",
            &tank,
            "--no-save",
            "--duration",
            "2",
            "--controller",
            "pi-predictive",
            "--summary",
            "t.json",
        ],
    );
    let row = crate::common::read_json(&d.join("t.json"))[0].clone();
    let line = out
        .lines()
        .find(|l| l.starts_with("model   pi-predictive"))
        .unwrap();
    let cells: Vec<&str> = line.split_whitespace().skip(2).collect();
    let keys = [
        "final_output",
        "steady_state_error",
        "peak_output",
        "overshoot_pct",
        "settling_time_s",
        "iae",
        "max_abs_u",
        "final_disturbance_estimate_n",
        "final_true_disturbance_n",
    ];
    assert_eq!(cells.len(), keys.len(), "{line}");
    let mut nonzero_small = 0;
    for (cell, key) in cells.iter().zip(keys) {
        match row[key].as_f64() {
            None => assert_eq!(*cell, "-", "{key}: {line}"),
            Some(v) => {
                let shown: f64 = cell.parse().unwrap_or_else(|_| panic!("{key}: {cell}"));
                assert_eq!(shown == 0.0, v == 0.0, "{key}: {cell} for {v:e}");
                // Each column shows at least three significant digits.
                assert!(
                    (shown - v).abs() <= 5e-3 * v.abs(),
                    "{key}: {cell} for {v:e}"
                );
                if v != 0.0 && v.abs() < 1e-4 {
                    nonzero_small += 1;
                }
            }
        }
    }
    assert!(
        nonzero_small >= 1,
        "the case of a tiny number is in the table: {line}"
    );
}
