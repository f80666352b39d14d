//! The cluster recipes of `examples/cluster/`, driven as their schedulers drive them (issue 33):
//! the Slurm job-array script run once per array task with the variables Slurm sets, and the
//! Kubernetes Indexed Job's container command run once per completion index; each set of
//! slices merged by `ngpc sweep merge` into the bytes the whole sweep writes on one machine.

use std::path::Path;
use std::process::Command;

use crate::common::{ngpc_ok, root};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_ngpc")
}

/// Runs `cmd`, which must succeed (else its stderr is the message).
fn ok(mut cmd: Command) {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{:?}: {}{}",
        cmd,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The slices in `dir` merged, and the whole sweep of `args` on one machine: the same bytes.
fn merged_equals_whole(d: &Path, dir: &str, args: &[&str]) {
    let mut parts: Vec<String> = std::fs::read_dir(d.join(dir))
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .collect();
    parts.sort();
    let mut merge = vec!["sweep", "merge"];
    merge.extend(parts.iter().map(String::as_str));
    merge.extend(["--csv", "merged.csv"]);
    ngpc_ok(d, &merge);
    let mut whole = vec!["sweep"];
    whole.extend(args);
    whole.extend(["--csv", "whole.csv"]);
    ngpc_ok(d, &whole);
    let (m, w) = (
        std::fs::read(d.join("merged.csv")).unwrap(),
        std::fs::read(d.join("whole.csv")).unwrap(),
    );
    assert!(w.len() > 1000, "a real sweep");
    assert!(m == w, "the merged slices differ from the whole sweep");
}

/// `examples/cluster/sweep.slurm` as a job array `--array=0-6:2` (four tasks, numbered 0, 2, 4
/// and 6): Slurm sets SLURM_ARRAY_TASK_ID, _MIN, _MAX, _STEP and _COUNT for each.
#[test]
fn the_slurm_job_array_script_s_slices_merge_into_the_whole_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = root().join("models/scenarios/coulomb-friction.toml");
    let sweep_args =
        "--set plant.coulomb_n=0:0.5:9 --set timing.duration_s=1 --plant engine --plant model";
    for id in [0, 2, 4, 6] {
        let mut c = Command::new("bash");
        c.arg(root().join("examples/cluster/sweep.slurm"))
            .current_dir(d)
            .env("SCENARIO", &sc)
            .env("SWEEP_ARGS", sweep_args)
            .env("NGPC", bin())
            .env("OUT", "shards")
            .env("SLURM_ARRAY_JOB_ID", "4242")
            .env("SLURM_ARRAY_TASK_ID", id.to_string())
            .env("SLURM_ARRAY_TASK_MIN", "0")
            .env("SLURM_ARRAY_TASK_MAX", "6")
            .env("SLURM_ARRAY_TASK_STEP", "2")
            .env("SLURM_ARRAY_TASK_COUNT", "4")
            .env("SLURM_CPUS_PER_TASK", "1");
        ok(c);
    }
    let names: Vec<String> = std::fs::read_dir(d.join("shards"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 4, "{names:?}");
    for k in 1..=4 {
        assert!(names.contains(&format!("part-{k}.csv")), "{names:?}");
    }
    let sc = sc.display().to_string();
    let mut args: Vec<&str> = vec![&sc];
    args.extend(sweep_args.split(' '));
    merged_equals_whole(d, "shards", &args);
}

/// The container command of `examples/cluster/sweep-job.yaml` (its `args` block, folded as YAML
/// folds `>-`), run in the scenario files' folder once per index 0..completions with
/// JOB_COMPLETION_INDEX set, as the Job's pods are; its `--shard auto/N` agrees with the Job's
/// `completions`.
#[test]
fn the_kubernetes_indexed_job_s_pods_slices_merge_into_the_whole_sweep() {
    let manifest = std::fs::read_to_string(root().join("examples/cluster/sweep-job.yaml")).unwrap();
    let completions: usize = manifest
        .lines()
        .find_map(|l| l.trim().strip_prefix("completions:"))
        .and_then(|v| v.split('#').next()?.trim().parse().ok())
        .expect("completions");
    let lines: Vec<&str> = manifest.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.trim() == "- >-")
        .expect("the args block");
    let indent = |l: &str| l.len() - l.trim_start().len();
    let block_indent = indent(lines[at + 1]);
    let command: Vec<&str> = lines[at + 1..]
        .iter()
        .take_while(|l| !l.trim().is_empty() && indent(l) >= block_indent)
        .map(|l| l.trim())
        .collect();
    let command = command.join(" ");
    assert!(
        command.contains(&format!("--shard auto/{completions}")),
        "{command}"
    );
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out");
    std::fs::create_dir(&out).unwrap();
    // `ngpc` on the PATH, as in the image; the scenario files in the working folder.
    let bin_dir = Path::new(bin()).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    for index in 0..completions {
        let mut c = Command::new("/bin/sh");
        c.args(["-c", &command])
            .current_dir(root())
            .env("PATH", &path)
            .env("OUT", &out)
            .env("JOB_COMPLETION_INDEX", index.to_string());
        ok(c);
    }
    // The whole sweep: the same command without its slice and its output.
    let words: Vec<&str> = command.split_whitespace().collect();
    let mut args = Vec::new();
    let mut i = 2; // after `ngpc sweep`
    while i < words.len() {
        match words[i] {
            "--shard" | "--csv" => i += 2,
            w => {
                args.push(if w.starts_with("models/") {
                    root().join(w).display().to_string()
                } else {
                    w.to_owned()
                });
                i += 1;
            }
        }
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    merged_equals_whole(d, "out", &args);
}

/// `--shard auto` outside a scheduler, or under Kubernetes without N, is one clear refusal
/// (exit 2) saying what to write, and nothing is run or written.
#[test]
fn shard_auto_without_a_scheduler_says_what_to_write() {
    let dir = tempfile::tempdir().unwrap();
    let sc = root()
        .join("models/scenarios/default.toml")
        .display()
        .to_string();
    let run = |env: &[(&str, &str)], shard: &str| {
        let mut c = Command::new(bin());
        c.args([
            "sweep",
            &sc,
            "--set",
            "plant.coulomb_n=0,0.1",
            "--shard",
            shard,
            "--csv",
            "p.csv",
        ])
        .current_dir(dir.path());
        for v in ngpc_testbed::app::sweep::SHARD_ENV {
            c.env_remove(v);
        }
        for (k, v) in env {
            c.env(k, v);
        }
        let o = c.output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, err) = run(&[], "auto");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("neither SLURM_ARRAY_TASK_ID"), "{err}");
    let (code, err) = run(&[("JOB_COMPLETION_INDEX", "1")], "auto");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("write --shard auto/N"), "{err}");
    assert!(!dir.path().join("p.csv").exists());
    let (code, err) = run(&[("JOB_COMPLETION_INDEX", "1")], "auto/2");
    assert_eq!(code, Some(0), "{err}");
    let text = std::fs::read_to_string(dir.path().join("p.csv")).unwrap();
    assert!(text.starts_with("# ngpc sweep shard 2/2"), "{text}");
}
