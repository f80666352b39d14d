//! Numbers as the tables and messages print them (issue 32): one formatter, a stated number of
//! significant digits, the exponent form only outside [1e-3, 1e5), never a negative zero. Every
//! number in the text of `run`, `tune --scenario`, `analyze`, `gains` and a moved `check` is
//! read back and held to those rules; the files keep every digit (the CSV and JSON tests).

use crate::common::{ngpc_in, ngpc_ok, root};

/// The numbers of `text` that stand alone (not part of a word such as `k0` or `v12`): each as
/// written.
fn numbers(text: &str) -> Vec<String> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        let after_word = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b"_.^[".contains(&b[i - 1]));
        if !starts || after_word {
            i += 1;
            continue;
        }
        let mut j = i + 1;
        while j < b.len()
            && (b[j].is_ascii_digit()
                || (b[j] == b'.' && b.get(j + 1).is_some_and(u8::is_ascii_digit))
                || (b[j] == b'e'
                    && (b.get(j + 1).is_some_and(u8::is_ascii_digit)
                        || (b.get(j + 1) == Some(&b'-')
                            && b.get(j + 2).is_some_and(u8::is_ascii_digit))))
                || (b[j] == b'-' && b[j - 1] == b'e'))
        {
            j += 1;
        }
        // A number glued to letters (`3rd`, `2x`, a path's `v3.rrd`) is not a table's number.
        if !b
            .get(j)
            .is_some_and(|c| c.is_ascii_alphabetic() || *c == b'_')
        {
            out.push(text[i..j].to_owned());
        }
        i = j;
    }
    out
}

/// Significant digits of a number as written (`0.01243` has 4, `24.30` 4, `1500` 4).
fn significant(n: &str) -> usize {
    let mantissa = n.trim_start_matches('-').split('e').next().unwrap();
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    digits.trim_start_matches('0').len().max(1)
}

/// Holds every number of `text` to the rules, at most `max_digits` significant digits.
fn held(what: &str, text: &str, max_digits: usize) {
    let found = numbers(text);
    assert!(found.len() >= 3, "{what}: too few numbers read: {text}");
    for n in &found {
        let v: f64 = n
            .parse()
            .unwrap_or_else(|_| panic!("{what}: `{n}` is not a number"));
        assert!(
            !(n.starts_with('-') && v == 0.0),
            "{what}: a negative zero `{n}` in\n{text}"
        );
        if let Some((_, e)) = n.split_once('e') {
            let e: i32 = e.parse().unwrap();
            assert!(
                !(-3..5).contains(&e),
                "{what}: `{n}` in exponent form where the plain form reads well, in\n{text}"
            );
        }
        assert!(
            significant(n) <= max_digits,
            "{what}: `{n}` has more than {max_digits} significant digits, in\n{text}"
        );
    }
}

#[test]
fn the_reader_of_this_test_reads_numbers_as_a_person_does() {
    assert_eq!(
        numbers("k0 93.33, x = -0.0005 at 2.074e-5 s, v3.rrd 1e300 -7"),
        ["93.33", "-0.0005", "2.074e-5", "1e300", "-7"]
    );
    assert_eq!(significant("0.01243"), 4);
    assert_eq!(significant("24.30"), 4);
    assert_eq!(significant("-2.074e-5"), 4);
}

#[test]
fn run_tune_analyze_and_gains_print_their_stated_digits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = root().join("models/scenarios/coulomb-friction.toml");
    let sc = sc.to_str().unwrap();
    let run = ngpc_ok(d, &["compare", sc, "--no-save"]);
    // The table (the header echoes the plant's values as the file has them).
    let table: String = run
        .lines()
        .skip_while(|l| !l.starts_with("plant "))
        .collect::<Vec<_>>()
        .join("\n");
    assert!(table.lines().count() >= 5, "{run}");
    held("compare's table", &table, 4);
    let tune = ngpc_ok(d, &["tune", "--scenario", sc]);
    let rows: String = tune
        .lines()
        .filter(|l| l.contains('|'))
        .collect::<Vec<_>>()
        .join("\n");
    held("tune's table", &rows, 4);
    let analyze = ngpc_ok(
        d,
        &[
            "analyze",
            &root()
                .join("models/scenarios/default.toml")
                .to_string_lossy(),
            "--linear-only",
        ],
    );
    // Poles in z have six digits (four would read 0.99996 as 1).
    held("analyze", &analyze, 6);
    let gains = ngpc_ok(
        d,
        &["gains", "--rho", "2", "--order", "3", "--horizon", "1"],
    );
    // The k_i column; the next is the f64 itself, every digit, to paste.
    let k: String = gains
        .lines()
        .skip(2)
        .take(2)
        .map(|l| l.split_whitespace().nth(1).unwrap().to_owned())
        .collect::<Vec<_>>()
        .join(" ");
    assert_eq!(k, "93.3333 16.0000", "{gains}");
    assert!(gains.contains(" 93.33333333333333\n"), "{gains}");
    assert!(
        gains.contains("poles: -8.000-5.416i, -8.000+5.416i"),
        "{gains}"
    );
}

#[test]
fn a_moved_check_shows_the_digits_that_tell_baseline_and_now_apart() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = root().join("models/scenarios/default.toml");
    let sc = sc.to_str().unwrap();
    ngpc_ok(d, &["check", sc, "--baseline", "b", "--bless"]);
    // The baseline's IAE moved by 1e-5 of itself, ten times its tolerance: four digits would
    // print both the same.
    let file = std::fs::read_dir(d.join("b"))
        .unwrap()
        .flatten()
        .next()
        .unwrap()
        .path();
    let mut b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let iae = &mut b["runs"][0]["metrics"]["iae"];
    *iae = serde_json::json!(iae.as_f64().unwrap() * (1.0 + 1e-5));
    std::fs::write(&file, serde_json::to_string_pretty(&b).unwrap()).unwrap();
    let (code, out, _) = ngpc_in(d, &["check", sc, "--baseline", "b"]);
    assert_eq!(code, 1, "{out}");
    let row = out
        .lines()
        .find(|l| l.contains(" iae "))
        .unwrap_or_else(|| panic!("{out}"));
    let cells: Vec<&str> = row.split_whitespace().collect();
    let (base, now) = (cells[4], cells[5]);
    assert_ne!(base, now, "{row}");
    assert!(significant(base) >= 4 && significant(base) < 17, "{row}");
    held("check's moved row", row, 17);
}
