//! The habits of a command-line tool: shell completions that a shell sources and that complete
//! a command and a flag, manual pages that `man` renders (both made from the command table), a
//! recommendation printed as the command that applies it, help that defines the table's
//! columns, and a flag of another command answered with what this one does.

use std::process::Command;

use crate::common::{ngpc_ok, root};

/// Completion replies of bash for the words typed (the last one being completed).
fn bash_completes(script: &std::path::Path, words: &[&str]) -> Vec<String> {
    let line = words.join(" ");
    let quoted: Vec<String> = words.iter().map(|w| format!("'{w}'")).collect();
    let prog = format!(
        "source '{}' || exit 3; COMP_WORDS=({}); COMP_CWORD={}; COMP_LINE='{line}'; \
         COMP_POINT={}; _ngpc ngpc '{}' '{}'; printf '%s\\n' \"${{COMPREPLY[@]}}\"",
        script.display(),
        quoted.join(" "),
        words.len() - 1,
        line.len(),
        words[words.len() - 1],
        words[words.len() - 2],
    );
    let out = Command::new("bash").arg("-c").arg(prog).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_owned)
        .collect()
}

#[test]
fn the_bash_completion_sources_and_completes_a_command_and_a_flag() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("ngpc.bash");
    std::fs::write(&script, ngpc_ok(&root(), &["completions", "bash"])).unwrap();
    assert_eq!(bash_completes(&script, &["ngpc", "ru"]), ["run"]);
    let flags = bash_completes(&script, &["ngpc", "sweep", "--pl"]);
    assert_eq!(flags, ["--plant"]);
    let all = bash_completes(&script, &["ngpc", ""]);
    for c in ["run", "sweep", "analyze", "completions", "man"] {
        assert!(all.iter().any(|x| x == c), "{c} in {all:?}");
    }
    for shell in ["zsh", "fish", "powershell", "elvish"] {
        let s = ngpc_ok(&root(), &["completions", shell]);
        assert!(s.contains("ngpc") && s.contains("sweep"), "{shell}");
    }
}

/// `man -l FILE` of a page: its text, as a reader sees it.
fn man(page: &std::path::Path) -> String {
    let out = Command::new("man")
        .arg("-l")
        .arg(page)
        .env("MANWIDTH", "100")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The text without a terminal's overstrikes (bold as `N\bN`, underline as `_\bx`).
    let mut text = String::new();
    for c in String::from_utf8_lossy(&out.stdout).chars() {
        if c == '\u{8}' {
            text.pop();
        } else {
            text.push(c);
        }
    }
    text
}

#[test]
fn the_man_pages_render_with_man() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("ngpc.1");
    std::fs::write(&one, ngpc_ok(&root(), &["man"])).unwrap();
    let text = man(&one);
    for s in ["NAME", "SYNOPSIS", "ngpc-run(1)", "ngpc-sweep(1)"] {
        assert!(text.contains(s), "{s} in {text}");
    }
    let pages = dir.path().join("man1");
    let said = ngpc_ok(&root(), &["man", "--out", pages.to_str().unwrap()]);
    assert!(said.contains("man pages:"), "{said}");
    let run = man(&pages.join("ngpc-run.1"));
    assert!(
        run.contains("--plant") && run.contains("--summary"),
        "{run}"
    );
    assert!(pages.join("ngpc-sweep.1").exists() && pages.join("ngpc.1").exists());
}

/// The words of a pasted shell command, for the quoting `apply:` uses (single quotes).
fn shell_words(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let (mut word, mut quoted, mut any) = (String::new(), false, false);
    for c in line.chars() {
        match c {
            '\'' => {
                quoted = !quoted;
                any = true;
            }
            ' ' if !quoted => {
                if any || !word.is_empty() {
                    out.push(std::mem::take(&mut word));
                }
                any = false;
            }
            c => word.push(c),
        }
    }
    if any || !word.is_empty() {
        out.push(word);
    }
    out
}

/// `tune --scenario` prints the command that applies its recommendation, ready to paste: run
/// as printed, it runs the scenario with the user's own `--set` and the recommended (r, T),
/// which the run's header lists.
#[test]
fn tune_prints_the_command_that_applies_its_recommendation() {
    let out = ngpc_ok(
        &root(),
        &[
            "tune",
            "--scenario",
            "models/scenarios/default.toml",
            "--set",
            "controller[pid-predictive].start=bumpless",
            "--settling-s",
            "2",
            "--overshoot-max",
            "5",
        ],
    );
    let line = out
        .lines()
        .find_map(|l| l.strip_prefix("apply: "))
        .unwrap_or_else(|| panic!("{out}"));
    let words = shell_words(line);
    assert_eq!(words[..2], ["ngpc", "run"], "{line}");
    let mut args: Vec<&str> = words[1..].iter().map(String::as_str).collect();
    args.extend(["--no-save", "--duration", "1"]);
    let ran = ngpc_ok(&root(), &args);
    let set = ran
        .lines()
        .find(|l| l.starts_with("set:"))
        .unwrap_or_else(|| panic!("{ran}"));
    for want in [
        "controller[pid-predictive].start = \"bumpless\"",
        "controller[pid-predictive].order = ",
        "controller[pid-predictive].horizon_s = ",
    ] {
        assert!(set.contains(want), "{want} in {set}");
    }
}

/// `run --help` defines the table's columns; `sweep --no-save` says what a sweep records.
#[test]
fn the_help_defines_the_columns_and_sweep_says_what_it_records() {
    let help = ngpc_ok(&root(), &["run", "--help"]);
    for col in [
        "ss |e|      mean |reference - output| over the control ticks of the last 10 %",
        "settle [s]  the first time after which the output stays within 2 %",
        "(- : it never settles",
    ] {
        assert!(help.contains(col), "{col} in {help}");
    }
    let (code, _, err) = crate::common::ngpc_in(
        &root(),
        &[
            "sweep",
            "models/scenarios/default.toml",
            "--set",
            "plant.coulomb_n=0.1",
            "--no-save",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--record DIR") && err.lines().count() == 1,
        "{err}"
    );
}

/// A formula model's header gives its true and its nominal parameters, as a family's does: the
/// maglev's ball is 10 % heavier than the controller thinks.
#[test]
fn a_formula_model_s_header_prints_its_true_and_nominal_parameters() {
    let out = ngpc_ok(
        &root(),
        &[
            "run",
            "models/scenarios/maglev.toml",
            "--no-save",
            "--duration",
            "0.1",
        ],
    );
    let line = |head: &str| {
        out.lines()
            .find(|l| l.starts_with(head))
            .unwrap_or_else(|| panic!("no `{head}` in {out}"))
            .to_owned()
    };
    assert!(line("plant:").contains("m = 0.055"), "{out}");
    let nominal = line("nominal:");
    assert!(
        nominal.contains("m = 0.05,") && nominal.contains("k = 0.0001"),
        "{out}"
    );
}

/// The run's header prints no negative zero (a rounding residue of −1e-16 is no direction).
#[test]
fn the_run_header_prints_no_negative_zero() {
    for sc in [
        "models/scenarios/default.toml",
        "models/scenarios/formula-duffing.toml",
    ] {
        let out = ngpc_ok(&root(), &["run", sc, "--no-save", "--duration", "0.2"]);
        let header: Vec<&str> = out
            .lines()
            .take_while(|l| !l.starts_with("plant "))
            .collect();
        for l in &header {
            assert!(!l.contains("-0.000"), "{sc}: {l}");
        }
        assert!(
            header
                .iter()
                .any(|l| l.contains("gravity along it 0.0000 m/s^2")),
            "{out}"
        );
    }
}

/// What `ngpc ARGS` shows on a terminal, run in `dir` under `script(1)` (a pseudo-terminal): its
/// stdout and stderr as the terminal got them; it must succeed.
fn on_a_terminal(dir: &std::path::Path, args: &[&str]) -> String {
    let line = format!("{} {}", env!("CARGO_BIN_EXE_ngpc"), args.join(" "));
    let o = Command::new("script")
        .args(["-qec", &line, "/dev/null"])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `check` says how far it is on a terminal (indicatif, on stderr), and writes nothing of it
/// into a pipe: run under `script` (a pseudo-terminal) the bar is there, piped it is not.
#[test]
fn check_shows_its_progress_on_a_terminal_only() {
    let args = [
        "check",
        "models/scenarios/default.toml",
        "models/scenarios/damper.toml",
        "--baseline",
        "models/baselines",
    ];
    let (code, out, err) = crate::common::ngpc_in(&root(), &args);
    assert_eq!(code, 0, "{out}{err}");
    assert!(err.is_empty(), "nothing on a piped stderr: {err:?}");
    assert_eq!(out.matches("ok ").count(), 2, "{out}");
    let seen = on_a_terminal(&root(), &args);
    assert!(seen.contains("baselines checked"), "{seen}");
}

/// A long `run` shows the simulated time done of that planned on a terminal (after its first
/// second) and nothing piped; a short one shows nothing even on a terminal.
#[test]
fn a_long_run_shows_its_progress_on_a_terminal_only() {
    let dir = tempfile::tempdir().unwrap();
    let sc = root()
        .join("models/scenarios/default.toml")
        .display()
        .to_string();
    // About 2.5 s of work on this machine: 600 simulated seconds.
    let args = ["run", &sc, "--no-save", "--duration", "600"];
    let (code, out, err) = crate::common::ngpc_in(dir.path(), &args);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        !err.contains("simulated"),
        "nothing on a piped stderr: {err:?}"
    );
    let seen = on_a_terminal(dir.path(), &args);
    assert!(seen.contains("of 600 s simulated (runs)"), "{seen}");
    let short = on_a_terminal(dir.path(), &["run", &sc, "--no-save", "--duration", "1"]);
    assert!(!short.contains("simulated (runs)"), "{short}");
}

/// `analyze`'s measurement plans its whole simulated time before it starts: every frame of its
/// bar on a terminal shows one total, over every controller, amplitude and plant.
#[test]
fn analyze_s_progress_is_planned_for_the_whole_measurement() {
    let sc = root()
        .join("models/scenarios/load-step.toml")
        .display()
        .to_string();
    // Four controllers, two amplitudes, the engine: about 2.5 s of work on this machine.
    let seen = on_a_terminal(
        &root(),
        &["analyze", &sc, "--amplitude", "0.05", "--amplitude", "0.1"],
    );
    let mut totals: Vec<&str> = seen
        .split(" s simulated (measured)")
        .filter_map(|chunk| chunk.rsplit(" of ").next())
        .filter(|t| t.parse::<f64>().is_ok())
        .collect();
    assert!(!totals.is_empty(), "no progress shown: {seen}");
    totals.dedup();
    assert_eq!(
        totals.len(),
        1,
        "the total changed while it ran: {totals:?}"
    );
}

/// A run CSV holds no negative zero, a slider's or an arm's: a cell of −0.0 is written `0`.
#[test]
fn a_run_csv_holds_no_negative_zero() {
    let dir = tempfile::tempdir().unwrap();
    for (sc, csv) in [
        ("models/scenarios/default.toml", "s.csv"),
        ("models/arms/two-link-exact.toml", "a.csv"),
    ] {
        let sc = root().join(sc).display().to_string();
        crate::common::ngpc_ok(
            dir.path(),
            &["run", &sc, "--no-save", "--duration", "2", "--csv", csv],
        );
        let text = std::fs::read_to_string(dir.path().join(csv)).unwrap();
        let zeros = text
            .lines()
            .flat_map(|l| l.split(','))
            .filter(|c| *c == "-0" || *c == "-0.0")
            .count();
        assert_eq!(zeros, 0, "{csv}");
        assert!(
            text.lines().flat_map(|l| l.split(',')).any(|c| c == "0"),
            "{csv} has zeros"
        );
    }
}

/// A formula model's names and units make headings longer than the default columns (`final
/// theta [rad]`): each column widens to its heading, so every value ends where its heading does.
#[test]
fn every_value_of_the_run_table_ends_under_its_heading() {
    let sc = root().join("tests/fixtures/dc-motor.toml");
    let out = ngpc_ok(
        &root(),
        &[
            "run",
            sc.to_str().unwrap(),
            "--no-save",
            "--duration",
            "0.5",
        ],
    );
    let lines: Vec<&str> = out.lines().collect();
    let h = lines.iter().position(|l| l.starts_with("plant ")).unwrap();
    let (head, row): (Vec<char>, Vec<char>) =
        (lines[h].chars().collect(), lines[h + 1].chars().collect());
    assert!(lines[h].contains("final theta [rad]"), "{out}");
    // The value cells after plant and controller: each ends (a non-space followed by a space
    // or the line's end) at a column where a heading ends too.
    let ends = |l: &[char]| -> Vec<usize> {
        (0..l.len())
            .filter(|&i| l[i] != ' ' && l.get(i + 1).is_none_or(|c| *c == ' '))
            .collect()
    };
    let value_ends: Vec<usize> = ends(&row).into_iter().skip(2).collect();
    assert_eq!(value_ends.len(), 9, "{out}");
    let head_ends = ends(&head);
    for e in value_ends {
        assert!(
            head_ends.contains(&e),
            "a value ends at column {e}, no heading does:\n{out}"
        );
    }
}
