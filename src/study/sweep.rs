//! Studies: a grid over any scenario key by its dotted TOML path, Monte Carlo over
//! distributions, every variant validated like a scenario file and run on the pool, one row per
//! (variant, plant, controller); deterministic slices (`--shard K/N`) that merge back into exactly
//! what the whole sweep writes.
//!
//! Keys: `plant.coulomb_n`, `timing.control_period_s`, `model.mass_kg`, … ; `controller.KEY` sets
//! KEY on every controller, `controller[LABEL].KEY` on the one with that label (its `label`, or
//! its kind where it has none). Specs: `start:stop:count` (evenly spaced, both ends included),
//! `a,b,c` (a list), a single value; `~normal(mean,std)` and `~uniform(low,high)` draw one value per
//! Monte Carlo run from a ChaCha8 generator seeded by the scenario's seed and the run's index.

use std::path::PathBuf;

use rand::SeedableRng;
use rand_distr::Distribution;

use crate::output::csv;
use crate::plant::PlantKind;
use crate::run::{self, Failure, Job, Status, Summary};
use crate::scenario::Scenario;

/// How one key varies.
#[derive(Clone, Debug, PartialEq)]
pub enum Spec {
    /// These values, one variant each (a grid axis).
    Values(Vec<toml::Value>),
    /// A normal distribution (Monte Carlo).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (≥ 0).
        std: f64,
    },
    /// A uniform distribution on `[low, high)` (Monte Carlo).
    Uniform {
        /// Low end.
        low: f64,
        /// High end.
        high: f64,
    },
}

/// `KEY=SPEC` or `KEY~DIST`, parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The dotted key as written.
    pub key: String,
    /// How it varies.
    pub spec: Spec,
}

fn bad(arg: &str, why: impl std::fmt::Display) -> Failure {
    Failure::BadInput(format!("--set {arg}: {why}"))
}

fn value(s: &str) -> toml::Value {
    let s = s.trim();
    if let Ok(i) = s.parse::<i64>() {
        return toml::Value::Integer(i);
    }
    if let Ok(x) = s.parse::<f64>() {
        return toml::Value::Float(x);
    }
    match s {
        "true" => toml::Value::Boolean(true),
        "false" => toml::Value::Boolean(false),
        _ => toml::Value::String(s.trim_matches('"').to_owned()),
    }
}

/// Parses `KEY=SPEC` / `KEY~normal(m,s)` / `KEY~uniform(a,b)`.
pub fn parse_setting(arg: &str) -> Result<Setting, Failure> {
    let (key, spec) = if let Some((k, d)) = arg.split_once('~') {
        let d = d.trim();
        let args = |name: &str| -> Result<(f64, f64), Failure> {
            let inner = d
                .strip_prefix(name)
                .and_then(|r| r.strip_prefix('('))
                .and_then(|r| r.strip_suffix(')'))
                .ok_or_else(|| bad(arg, format!("write {name}(a,b)")))?;
            let v: Vec<f64> = inner
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad(arg, format!("{name}(a,b) takes two numbers")))?;
            match v.as_slice() {
                [a, b] if a.is_finite() && b.is_finite() => Ok((*a, *b)),
                _ => Err(bad(arg, format!("{name}(a,b) takes two finite numbers"))),
            }
        };
        let spec = if d.starts_with("normal") {
            let (mean, std) = args("normal")?;
            if std < 0.0 {
                return Err(bad(arg, "the standard deviation must be >= 0"));
            }
            Spec::Normal { mean, std }
        } else if d.starts_with("uniform") {
            let (low, high) = args("uniform")?;
            if low >= high {
                return Err(bad(arg, "uniform(low,high) needs low < high"));
            }
            Spec::Uniform { low, high }
        } else {
            return Err(bad(
                arg,
                "the distributions are normal(mean,std) and uniform(low,high)",
            ));
        };
        (k, spec)
    } else if let Some((k, v)) = arg.split_once('=') {
        let parts: Vec<&str> = v.split(':').collect();
        let spec = if parts.len() == 3 {
            let nums: Vec<f64> = parts
                .iter()
                .map(|p| p.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad(arg, "start:stop:count takes three numbers"))?;
            let n = nums[2];
            if !(nums[0].is_finite() && nums[1].is_finite())
                || n.fract() != 0.0
                || !(1.0..=100_000.0).contains(&n)
            {
                return Err(bad(
                    arg,
                    "start:stop:count needs finite ends and a count from 1 to 100000",
                ));
            }
            let n = n as usize;
            Spec::Values(
                (0..n)
                    .map(|i| {
                        let f = if n == 1 {
                            0.0
                        } else {
                            i as f64 / (n - 1) as f64
                        };
                        toml::Value::Float(nums[0] + (nums[1] - nums[0]) * f)
                    })
                    .collect(),
            )
        } else {
            Spec::Values(v.split(',').map(value).collect())
        };
        (k, spec)
    } else {
        return Err(bad(
            arg,
            "write KEY=SPEC (a:b:n, a list a,b,c, or a value) or KEY~normal(m,s) / KEY~uniform(a,b)",
        ));
    };
    let key = key.trim();
    if key.is_empty() || !key.contains('.') {
        return Err(bad(
            arg,
            "the key is a dotted path such as plant.coulomb_n or controller.horizon_s",
        ));
    }
    Ok(Setting {
        key: key.to_owned(),
        spec,
    })
}

/// Sets `key` to `v` in the scenario's TOML (`controller.KEY` on every controller,
/// `controller[LABEL].KEY` on one).
fn set(doc: &mut toml::Table, key: &str, v: toml::Value) -> Result<(), String> {
    let (head, rest) = key.split_once('.').ok_or("a dotted key")?;
    if let Some(label) = head
        .strip_prefix("controller[")
        .and_then(|h| h.strip_suffix(']'))
    {
        let list = doc
            .get_mut("controller")
            .and_then(|c| c.as_array_mut())
            .ok_or("the scenario has no [[controller]]")?;
        let mut found = false;
        for c in list.iter_mut().filter_map(|c| c.as_table_mut()) {
            let name = c
                .get("label")
                .or_else(|| c.get("kind"))
                .and_then(|x| x.as_str())
                .unwrap_or_default()
                .to_owned();
            if name == label {
                c.insert(rest.to_owned(), v.clone());
                found = true;
            }
        }
        return if found {
            Ok(())
        } else {
            Err(format!("no controller labelled `{label}`"))
        };
    }
    if head == "controller" {
        let list = doc
            .get_mut("controller")
            .and_then(|c| c.as_array_mut())
            .ok_or("the scenario has no [[controller]]")?;
        for c in list.iter_mut().filter_map(|c| c.as_table_mut()) {
            c.insert(rest.to_owned(), v.clone());
        }
        return Ok(());
    }
    let mut t = doc;
    let parts: Vec<&str> = key.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` is not a table"))?;
    }
    t.insert(parts[parts.len() - 1].to_owned(), v);
    Ok(())
}

/// A sweep: the scenario, its settings, how many Monte Carlo runs, the plants.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The settings.
    pub settings: Vec<Setting>,
    /// Monte Carlo runs per grid point (0: none).
    pub monte_carlo: usize,
    /// The plants.
    pub plants: Vec<PlantKind>,
    /// This slice `(K, N)`: the variants whose index is K−1 modulo N.
    pub shard: Option<(usize, usize)>,
    /// Threads (0: one per core).
    pub threads: usize,
    /// Stops the sweep when a signal comes: the variants running finish their rows as
    /// `interrupted`, those not started are `skipped`.
    pub interrupt: Option<run::Interrupt>,
    /// A folder for each variant's recording (`<scenario>-v<index>.rrd`); `None`: no recordings.
    pub record: Option<PathBuf>,
}

/// A sweep's rows, and the signal that stopped it if one did.
pub struct SweepDone {
    /// One row per (variant, plant, controller), in that order.
    pub rows: Vec<Row>,
    /// The signal caught, if the sweep was interrupted (its rows are then incomplete).
    pub interrupted: Option<i32>,
}

impl SweepDone {
    /// What went wrong in the rows that ran, as one line, if any did not run to the end:
    /// diverged or failed (a sweep exits 1 then, as `ngpc run` does for a failed run, with every
    /// row in its outputs). `None` when every row that ran is `ok` (interrupted and skipped rows
    /// are the interrupt's, reported by it).
    pub fn failures(&self) -> Option<String> {
        let bad: Vec<&Row> = self
            .rows
            .iter()
            .filter(|r| matches!(r.summary.status, Status::Diverged | Status::Failed))
            .collect();
        let first = bad.first()?;
        let count = |st: Status| bad.iter().filter(|r| r.summary.status == st).count();
        Some(format!(
            "{} of {} rows did not run to the end ({} diverged, {} failed); the first: variant {} \
             {}/{}: {}; every row is in the outputs with its status",
            bad.len(),
            self.rows.len(),
            count(Status::Diverged),
            count(Status::Failed),
            first.variant,
            first.summary.plant,
            first.summary.controller,
            first.summary.reason.as_deref().unwrap_or("no reason given"),
        ))
    }
}

/// One variant: its index, its swept values (key, value as text), the scenario.
pub struct Variant {
    /// Index in the whole sweep.
    pub index: usize,
    /// The swept keys' values.
    pub values: Vec<(String, String)>,
    /// The validated scenario.
    pub scenario: Scenario,
}

/// Every variant of the sweep (or of its shard), validated.
pub fn variants(sw: &Sweep) -> Result<Vec<Variant>, Failure> {
    let text = std::fs::read_to_string(&sw.scenario)
        .map_err(|e| Failure::BadInput(format!("{}: cannot read: {e}", sw.scenario.display())))?;
    let base: toml::Table = toml::from_str(&text)
        .map_err(|e| Failure::BadInput(format!("{}: {e}", sw.scenario.display())))?;
    let seed = base.get("seed").and_then(|s| s.as_integer()).unwrap_or(0) as u64;
    // The grid: the cartesian product of every Values axis.
    let axes: Vec<(&Setting, &Vec<toml::Value>)> = sw
        .settings
        .iter()
        .filter_map(|s| match &s.spec {
            Spec::Values(v) => Some((s, v)),
            _ => None,
        })
        .collect();
    let dists: Vec<&Setting> = sw
        .settings
        .iter()
        .filter(|s| !matches!(s.spec, Spec::Values(_)))
        .collect();
    if !dists.is_empty() && sw.monte_carlo == 0 {
        return Err(Failure::BadInput(format!(
            "--set {}: a distribution needs --monte-carlo N",
            dists[0].key
        )));
    }
    let grid: usize = axes.iter().map(|(_, v)| v.len()).product();
    let mc = sw.monte_carlo.max(1);
    let total = grid * mc;
    if total > 1_000_000 {
        return Err(Failure::BadInput(format!(
            "{total} variants; a sweep may have at most 1000000"
        )));
    }
    let mut out = Vec::new();
    for index in 0..total {
        if let Some((k, n)) = sw.shard
            && index % n != k - 1
        {
            continue;
        }
        let (mut g, sample) = (index / mc, index % mc);
        let mut doc = base.clone();
        let mut values = Vec::new();
        for (s, vals) in axes.iter().rev() {
            let v = vals[g % vals.len()].clone();
            g /= vals.len();
            values.push((s.key.clone(), v.to_string()));
            set(&mut doc, &s.key, v)
                .map_err(|e| Failure::BadInput(format!("--set {}: {e}", s.key)))?;
        }
        values.reverse();
        if !dists.is_empty() {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
                seed ^ (index as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15),
            );
            for s in &dists {
                let x = match s.spec {
                    Spec::Normal { mean, std } => rand_distr::Normal::new(mean, std)
                        .map(|d| d.sample(&mut rng))
                        .unwrap_or(mean),
                    Spec::Uniform { low, high } => rand_distr::Uniform::new(low, high)
                        .map(|d| d.sample(&mut rng))
                        .unwrap_or(low),
                    Spec::Values(_) => unreachable!(),
                };
                values.push((s.key.clone(), x.to_string()));
                set(&mut doc, &s.key, toml::Value::Float(x))
                    .map_err(|e| Failure::BadInput(format!("--set {}: {e}", s.key)))?;
            }
            values.push(("monte_carlo_run".into(), sample.to_string()));
        }
        let text = toml::to_string(&doc).expect("a table serialises");
        let scenario = Scenario::parse(&text, &sw.scenario).map_err(|e| {
            let what: Vec<String> = values.iter().map(|(k, v)| format!("{k}={v}")).collect();
            Failure::BadInput(format!("variant {index} ({}): {e}", what.join(", ")))
        })?;
        out.push(Variant {
            index,
            values,
            scenario,
        });
    }
    Ok(out)
}

/// One row of a sweep.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// The variant's index in the whole sweep.
    pub variant: usize,
    /// Its swept values, by key.
    pub values: Vec<(String, String)>,
    /// The run's summary (status, metrics).
    pub summary: Summary,
}

/// Runs every variant on the plants (variants on the pool; each variant's runs as in `ngpc
/// run`, without recording); rows in (variant, plant, controller) order whatever the threads.
/// `progress` is told each finished variant.
pub fn run(sw: &Sweep, progress: &(dyn Fn() + Sync)) -> Result<SweepDone, Failure> {
    use rayon::prelude::*;
    let vs = variants(sw)?;
    if let Some(dir) = &sw.record {
        if dir.exists() && !dir.is_dir() {
            return Err(Failure::BadInput(format!(
                "--record {}: not a folder; give a folder for the recordings",
                dir.display()
            )));
        }
        std::fs::create_dir_all(dir).map_err(|e| {
            Failure::Failed(format!("--record {}: cannot create: {e}", dir.display()))
        })?;
    }
    let go = || {
        vs.par_iter()
            .map(|v| {
                let recording = sw.record.as_ref().map(|dir| {
                    crate::output::recording::Sink::File(dir.join(format!(
                        "{}-v{}.rrd",
                        run::file_name_for(&v.scenario.name),
                        v.index
                    )))
                });
                let job = Job {
                    plants: sw.plants.clone(),
                    outputs: run::Outputs {
                        no_recording: recording.is_none(),
                        recording,
                        ..Default::default()
                    },
                    threads: 1,
                    interrupt: sw.interrupt.clone(),
                    ..Default::default()
                };
                let done = run::execute(&v.scenario, &job);
                progress();
                done.map(|d| {
                    d.summaries
                        .into_iter()
                        .map(|summary| Row {
                            variant: v.index,
                            values: v.values.clone(),
                            summary,
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect::<Vec<_>>()
    };
    let results = run::on_pool(sw.threads, go);
    let mut rows = Vec::new();
    for r in results {
        rows.extend(r?);
    }
    Ok(SweepDone {
        rows,
        interrupted: sw.interrupt.as_ref().and_then(run::Interrupt::caught),
    })
}

/// The number of variants (after the shard), for a progress bar.
pub fn count(sw: &Sweep) -> Result<usize, Failure> {
    Ok(variants(sw)?.len())
}

/// Writes rows as CSV: `variant`, the swept keys, `plant,controller,kind,status`, the metrics
/// (the columns of [`csv::sweep_header`]); a swept string is its text, quoted where it must be
/// (a comma, a quote).
pub fn write_csv(rows: &[Row], out: &mut dyn std::io::Write) -> std::io::Result<()> {
    let keys: Vec<String> = rows
        .first()
        .map(|r| r.values.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let mut w = csv::writer(out);
    w.write_record(csv::sweep_header(&keys))?;
    for r in rows {
        let v = serde_json::to_value(&r.summary).expect("serialises");
        let mut cells = vec![r.variant.to_string()];
        cells.extend(r.values.iter().map(|(_, x)| cell_of(x)));
        cells.extend([
            r.summary.plant.to_string(),
            r.summary.controller.clone(),
            r.summary.kind.clone(),
            r.summary.status.name().to_owned(),
        ]);
        for m in Summary::METRICS {
            cells.push(match v.get(*m) {
                Some(serde_json::Value::Number(n)) => n.to_string(),
                _ => String::new(),
            });
        }
        w.write_record(&cells)?;
    }
    w.flush()
}

/// A swept value's CSV cell: a string as itself (the writer quotes it where it must), any
/// other value as its TOML text.
fn cell_of(text: &str) -> String {
    if !text.starts_with(['"', '\'']) {
        return text.to_owned();
    }
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|t| t.get("v")?.as_str().map(str::to_owned))
        .unwrap_or_else(|| text.to_owned())
}

/// Joins shard CSVs into what the whole sweep writes: one header, rows by variant.
pub fn merge(files: &[PathBuf]) -> Result<String, Failure> {
    let mut header: Option<::csv::StringRecord> = None;
    let mut rows: Vec<(usize, usize, ::csv::StringRecord)> = Vec::new();
    for (fi, f) in files.iter().enumerate() {
        let mut r = csv::CsvReader::open(f)?;
        let h = r
            .next_any()?
            .cloned()
            .ok_or_else(|| Failure::BadInput(format!("{}: empty", f.display())))?;
        match &header {
            None => header = Some(h),
            Some(x) if *x != h => {
                return Err(Failure::BadInput(format!(
                    "{}: its columns differ from {}'s: shards of one sweep share them",
                    f.display(),
                    files[0].display()
                )));
            }
            _ => {}
        }
        while let Some(rec) = r.next_any()?.cloned() {
            let line = r.line();
            let v: usize = rec.get(0).and_then(|x| x.parse().ok()).ok_or_else(|| {
                Failure::BadInput(format!("{}:{line}: no variant index", f.display()))
            })?;
            rows.push((v, fi * 1_000_000_000 + line, rec));
        }
    }
    rows.sort_by_key(|r| (r.0, r.1));
    let mut out = header.map_or_else(|| "\n".to_owned(), |h| csv::line(&h));
    for r in rows {
        out.push_str(&csv::line(&r.2));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::cell_of;

    #[test]
    fn a_swept_string_is_its_text_in_the_csv() {
        let s = |x: &str| toml::Value::String(x.into()).to_string();
        assert_eq!(cell_of(&s("body-locked")), "body-locked");
        assert_eq!(cell_of(&s("a, \"b\"")), "a, \"b\"");
        assert_eq!(cell_of("0.25"), "0.25");
        assert_eq!(cell_of("true"), "true");
    }
}
