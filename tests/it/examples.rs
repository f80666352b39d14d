//! The examples run and their own checks hold: each ends in `anyhow::ensure!`s (or asserts) on
//! what it computed, and `cargo test` builds them beside this binary, so running them here puts
//! those checks in CI. The list is every example of the workspace's default members.

use std::path::PathBuf;
use std::process::Command;

use crate::common::root;

/// Where `cargo test` put example `name`: beside this test binary's `deps/` folder.
fn built(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile = exe.parent().unwrap().parent().unwrap();
    profile.join("examples").join(name)
}

/// The examples the workspace's default members have: `examples/*.rs` and the core crate's
/// `examples/<name>/main.rs`.
fn examples() -> Vec<String> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(root().join("examples")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "rs") {
            names.push(p.file_stem().unwrap().to_string_lossy().into_owned());
        }
    }
    for entry in std::fs::read_dir(root().join("crates/ngpc-core/examples")).unwrap() {
        let p = entry.unwrap().path();
        if p.join("main.rs").is_file() {
            names.push(p.file_name().unwrap().to_string_lossy().into_owned());
        }
    }
    names.sort();
    names
}

#[test]
fn every_example_runs_and_its_checks_hold() {
    let names = examples();
    assert!(names.len() >= 4, "{names:?}");
    let dir = tempfile::tempdir().unwrap();
    for name in &names {
        let exe = built(name);
        assert!(
            exe.is_file(),
            "example {name} is not built at {}: `cargo test --release` builds the examples with \
             the tests (a filtered `--test it` run does not)",
            exe.display()
        );
        let out = Command::new(&exe).current_dir(dir.path()).output().unwrap();
        assert!(
            out.status.success(),
            "example {name} failed ({}):\n{}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.stdout.is_empty(), "example {name} printed nothing");
    }
}
