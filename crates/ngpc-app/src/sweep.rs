//! The request of `ngpc sweep` and Python's `sweep`: the settings parsed, the plants chosen
//! (`crate::plants::for_sweep`), the sweep built; each front end runs it and shows its rows.

use std::path::Path;

use ngpc_sim::plant::PlantKind;
use ngpc_study::run::Interrupt;
use ngpc_study::sweep::{self, Sweep, SweepOutputs};

use crate::Failure;

/// What a front end asks of a sweep.
pub struct Request<'a> {
    /// The scenario file.
    pub scenario: &'a Path,
    /// The `KEY=SPEC` / `KEY~dist(…)` arguments, as `--set` takes them.
    pub settings: &'a [String],
    /// Monte Carlo runs per grid point (0: none).
    pub monte_carlo: usize,
    /// The plants asked for (none: the command's default).
    pub plants: &'a [PlantKind],
    /// This slice `(K, N)` only.
    pub shard: Option<(usize, usize)>,
    /// Threads (0: one per core); the rows do not depend on it.
    pub threads: usize,
    /// What stops it.
    pub interrupt: Interrupt,
    /// What it writes.
    pub outputs: SweepOutputs,
    /// Rows kept in memory (the outputs get every row).
    pub keep_rows: usize,
}

/// The sweep `req` asks for: its settings parsed (the first bad one refused, naming it) and its
/// plants chosen.
pub fn sweep_of(req: Request<'_>) -> Result<Sweep, Failure> {
    let settings = req
        .settings
        .iter()
        .map(|a| sweep::parse_setting(a))
        .collect::<Result<_, _>>()?;
    Ok(Sweep {
        scenario: req.scenario.to_owned(),
        settings,
        monte_carlo: req.monte_carlo,
        plants: crate::plants::for_sweep(req.scenario, req.plants),
        shard: req.shard,
        threads: req.threads,
        interrupt: Some(req.interrupt),
        outputs: req.outputs,
        keep_rows: req.keep_rows,
    })
}

/// The variables a scheduler sets for one task of an array (`--shard auto`): Slurm's job-array
/// index and bounds, and a Kubernetes Indexed Job's completion index.
pub const SHARD_ENV: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_TASK_COUNT",
    "JOB_COMPLETION_INDEX",
];

/// `--shard SPEC` as `(K, N)`, 1 ≤ K ≤ N:
///
/// - `K/N`, given;
/// - `auto`: from a Slurm job array, K = (SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN) /
///   SLURM_ARRAY_TASK_STEP + 1 and N = SLURM_ARRAY_TASK_COUNT (so `--array=0-7`, `1-8` and
///   `0-14:2` each give the slices 1 to 8);
/// - `auto/N`: the same, N checked against Slurm's count; or from a Kubernetes Indexed Job,
///   K = JOB_COMPLETION_INDEX + 1 (0-based there), N given, since the Job's `completions` is
///   not in its pods' environment.
///
/// `env` reads a variable (the process's environment in the CLI, a map in tests). Refused, with
/// what to write: a malformed spec, `auto` with neither scheduler's variables or with both, a
/// variable that is not a whole number, an index outside its array, `auto` alone under
/// Kubernetes.
pub fn parse_shard(
    spec: &str,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<(usize, usize), String> {
    let bad = || {
        format!(
            "--shard {spec}: write K/N with 1 <= K <= N, or auto (or auto/N) in a Slurm array task or a Kubernetes Indexed Job"
        )
    };
    let within = |k: usize, n: usize| (n >= 1 && (1..=n).contains(&k)).then_some((k, n));
    let (head, n_given) = match spec.split_once('/') {
        Some((h, n)) => (h, Some(n.parse::<usize>().map_err(|_| bad())?)),
        None => (spec, None),
    };
    if head != "auto" {
        let k = head.parse::<usize>().map_err(|_| bad())?;
        return n_given.and_then(|n| within(k, n)).ok_or_else(bad);
    }
    let number = |name: &str| -> Result<Option<i64>, String> {
        match env(name) {
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse::<i64>()
                .map(Some)
                .map_err(|_| format!("--shard {spec}: {name} = `{v}` is not a whole number")),
        }
    };
    let slurm = number("SLURM_ARRAY_TASK_ID")?;
    let kube = number("JOB_COMPLETION_INDEX")?;
    match (slurm, kube) {
        (Some(_), Some(_)) => Err(format!(
            "--shard {spec}: both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set; give \
             the slice as K/N"
        )),
        (None, None) => Err(format!(
            "--shard {spec}: neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor \
             JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set; outside a scheduler give \
             the slice as K/N"
        )),
        (Some(id), None) => {
            let need = |name: &str| {
                number(name)?.ok_or_else(|| {
                    format!("--shard {spec}: SLURM_ARRAY_TASK_ID is set but {name} is not")
                })
            };
            let (min, count) = (
                need("SLURM_ARRAY_TASK_MIN")?,
                need("SLURM_ARRAY_TASK_COUNT")?,
            );
            let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
            if step < 1 || count < 1 || id < min || (id - min) % step != 0 {
                return Err(format!(
                    "--shard {spec}: SLURM_ARRAY_TASK_ID = {id} is not a task of the array \
                     {min} + {step}·i, i < {count}"
                ));
            }
            let k = ((id - min) / step + 1) as usize;
            let n = count as usize;
            if let Some(g) = n_given
                && g != n
            {
                return Err(format!(
                    "--shard {spec}: the Slurm array has {n} tasks (SLURM_ARRAY_TASK_COUNT), not {g}"
                ));
            }
            within(k, n).ok_or_else(|| {
                format!(
                    "--shard {spec}: SLURM_ARRAY_TASK_ID = {id} is beyond the array's {n} tasks"
                )
            })
        }
        (None, Some(index)) => {
            let Some(n) = n_given else {
                return Err(format!(
                    "--shard {spec}: a Kubernetes Indexed Job gives its pods the index \
                     (JOB_COMPLETION_INDEX = {index}), not the count: write --shard auto/N with \
                     N the Job's completions"
                ));
            };
            usize::try_from(index)
                .ok()
                .and_then(|i| within(i + 1, n))
                .ok_or_else(|| {
                    format!(
                        "--shard {spec}: JOB_COMPLETION_INDEX = {index} is not one of 0 to {}",
                        n.saturating_sub(1)
                    )
                })
        }
    }
}

/// An output path with `{shard}` replaced by the slice's K (`part-{shard}.csv` → `part-3.csv`),
/// for a scheduler's tasks that share one command line.
pub fn shard_path(path: &Path, shard: Option<(usize, usize)>) -> std::path::PathBuf {
    match (shard, path.to_str()) {
        (Some((k, _)), Some(s)) if s.contains("{shard}") => {
            s.replace("{shard}", &k.to_string()).into()
        }
        _ => path.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn with(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> + use<> {
        let m: HashMap<String, String> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    #[test]
    fn a_slurm_array_gives_every_slice_once_whatever_its_numbering() {
        for (min, step) in [(0, 1), (1, 1), (5, 3)] {
            let mut got = Vec::new();
            for i in 0..8 {
                let id = (min + step * i).to_string();
                let (min, step) = (min.to_string(), step.to_string());
                let env = with(&[
                    ("SLURM_ARRAY_TASK_ID", &id),
                    ("SLURM_ARRAY_TASK_MIN", &min),
                    ("SLURM_ARRAY_TASK_STEP", &step),
                    ("SLURM_ARRAY_TASK_COUNT", "8"),
                ]);
                got.push(parse_shard("auto", &env).unwrap());
                assert_eq!(parse_shard("auto/8", &env), Ok(got[i as usize]));
                assert!(
                    parse_shard("auto/7", &env)
                        .unwrap_err()
                        .contains("has 8 tasks")
                );
            }
            assert_eq!(got, (1..=8).map(|k| (k, 8)).collect::<Vec<_>>());
        }
    }

    #[test]
    fn a_kubernetes_index_needs_the_count_and_every_refusal_says_what_to_write() {
        let env = with(&[("JOB_COMPLETION_INDEX", "2")]);
        assert_eq!(parse_shard("auto/4", &env), Ok((3, 4)));
        assert!(
            parse_shard("auto", &env)
                .unwrap_err()
                .contains("write --shard auto/N")
        );
        assert!(
            parse_shard("auto/2", &env)
                .unwrap_err()
                .contains("not one of 0 to 1")
        );
        let none = with(&[]);
        assert!(
            parse_shard("auto", &none)
                .unwrap_err()
                .contains("neither SLURM_ARRAY_TASK_ID")
        );
        assert_eq!(parse_shard("2/5", &none), Ok((2, 5)));
        assert!(parse_shard("6/5", &none).unwrap_err().contains("write K/N"));
        let both = with(&[("JOB_COMPLETION_INDEX", "0"), ("SLURM_ARRAY_TASK_ID", "1")]);
        assert!(parse_shard("auto/2", &both).unwrap_err().contains("both"));
        let junk = with(&[("SLURM_ARRAY_TASK_ID", "x")]);
        assert!(
            parse_shard("auto", &junk)
                .unwrap_err()
                .contains("`x` is not a whole number")
        );
        let partial = with(&[("SLURM_ARRAY_TASK_ID", "1")]);
        assert!(
            parse_shard("auto", &partial)
                .unwrap_err()
                .contains("SLURM_ARRAY_TASK_MIN is not")
        );
        assert_eq!(
            shard_path(Path::new("out/part-{shard}.csv"), Some((3, 8))),
            Path::new("out/part-3.csv")
        );
    }
}
