//! A seeded mutation test of the parsers: thousands of mutants of the shipped scenario and URDF
//! (bytes flipped, deleted, duplicated; lines dropped and repeated; numbers replaced by extreme
//! or malformed ones; keys and tags misspelt) go through `Scenario::parse` and `parse_slider`.
//! None may panic, and every refusal names the file.

use std::path::Path;

use ngpc_testbed::plant::urdf::parse_slider;
use ngpc_testbed::scenario::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const NASTY: &[&str] = &[
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1e-308",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "\"x\"",
    "[]",
    "{}",
    "true",
    "18446744073709551617",
    "-1",
    "0.0000001",
    "\"\"",
    "1_0",
    "0x10",
    "",
    "\u{202e}",
];

fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut s = text.to_owned();
    for _ in 0..rng.random_range(1..=4) {
        let len = s.len().max(1);
        let at = (0..=s.len())
            .filter(|i| s.is_char_boundary(*i))
            .nth(rng.random_range(0..len))
            .unwrap_or(0);
        match rng.random_range(0..8) {
            0 => {
                // Delete a run of characters.
                let end = (at + rng.random_range(1..20)).min(s.len());
                let end = (end..=s.len()).find(|i| s.is_char_boundary(*i)).unwrap();
                s.replace_range(at..end, "");
            }
            1 => s.insert(
                at,
                ['<', '>', '"', '=', '[', ']', '\n', '/', '#', '\0'][rng.random_range(0..10)],
            ),
            2 => {
                // Replace a number with a nasty value.
                let nums: Vec<(usize, usize)> = s
                    .char_indices()
                    .filter(|(_, c)| c.is_ascii_digit())
                    .map(|(i, _)| (i, i + 1))
                    .collect();
                if let Some(&(i, j)) = nums.get(rng.random_range(0..nums.len().max(1))) {
                    s.replace_range(i..j, NASTY[rng.random_range(0..NASTY.len())]);
                }
            }
            3 => {
                // Drop a line.
                let lines: Vec<&str> = s.lines().collect();
                let k = rng.random_range(0..lines.len().max(1));
                s = lines
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != k)
                    .map(|(_, l)| *l)
                    .collect::<Vec<_>>()
                    .join("\n");
            }
            4 => {
                // Repeat a line.
                let lines: Vec<&str> = s.lines().collect();
                if !lines.is_empty() {
                    let k = rng.random_range(0..lines.len());
                    let mut v: Vec<&str> = lines.clone();
                    v.insert(k, lines[k]);
                    s = v.join("\n");
                }
            }
            5 => {
                // Misspell a word (a key or a tag).
                if let Some(p) = s[at..].find(|c: char| c.is_ascii_alphabetic()) {
                    let i = at + p;
                    s.insert(i + 1, 'q');
                }
            }
            6 => s = s.repeat(2),
            _ => {
                // Flip a byte to another ASCII character.
                if at < s.len() && s.as_bytes()[at].is_ascii() {
                    let c = (rng.random_range(32u8..127)) as char;
                    s.replace_range(at..at + 1, &c.to_string());
                }
            }
        }
    }
    s
}

/// The longest run of decimal digits in `s`.
fn digit_run(s: &str) -> usize {
    s.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

#[test]
fn thousands_of_mutants_never_panic_and_every_refusal_names_the_file() {
    let urdf = std::fs::read_to_string(crate::common::root().join("models/slider.urdf")).unwrap();
    let scenario = crate::common::scenario_text("duffing-lag", &[]);
    let mut rng = ChaCha8Rng::seed_from_u64(20261214);
    let (mut refused, mut accepted) = (0, 0);
    let start = std::time::Instant::now();
    for i in 0..2500 {
        let (text, file, is_urdf) = if i % 2 == 0 {
            (mutate(&scenario, &mut rng), "mutant.toml", false)
        } else {
            (mutate(&urdf, &mut rng), "mutant.urdf", true)
        };
        let result = std::panic::catch_unwind(|| {
            if is_urdf {
                parse_slider(&text, Path::new(file), None)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            } else {
                Scenario::parse(&text, Path::new(file))
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            }
        });
        match result {
            Err(_) => panic!("mutant {i} panicked:\n{text}"),
            Ok(Ok(())) => accepted += 1,
            Ok(Err(msg)) => {
                refused += 1;
                assert!(
                    msg.starts_with(file),
                    "mutant {i}: the message names the file: {msg}"
                );
                assert!(
                    msg.len() < 2000,
                    "mutant {i}: a short message ({} bytes)",
                    msg.len()
                );
                // A number is echoed in exponent form once its digits run long (1e308, not 309
                // digits): no longer run of digits than the mutant itself has.
                assert!(
                    digit_run(&msg) <= digit_run(&text).max(24),
                    "mutant {i}: a number echoed in {} digits: {msg}",
                    digit_run(&msg)
                );
            }
        }
    }
    eprintln!(
        "2500 mutants: {refused} refused, {accepted} accepted, {:.1} s",
        start.elapsed().as_secs_f64()
    );
    assert!(refused > 1000, "the mutations reach the validators");
}
