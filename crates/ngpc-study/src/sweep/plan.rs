//! A sweep planned: the grid and the draws laid out so that any variant can be made from its
//! index alone (nothing is kept per variant: a million variants cost no memory), every variant
//! checked before any runs, the sweep's hash that its shards carry.

use std::path::Path;

use rand::SeedableRng;
use rand_distr::Distribution;

use super::{Spec, Sweep};
use crate::Subject;
use crate::run::{Interrupt, StudyError};
use ngpc_scenario;
use ngpc_scenario::Template;

/// The most variants a sweep may have.
pub const MAX_VARIANTS: usize = 1_000_000;

/// One variant: its index, its swept values (key, value as TOML text), the scenario.
pub struct Variant {
    /// Index in the whole sweep.
    pub index: usize,
    /// The swept keys' values (and `monte_carlo_run` for a Monte Carlo sweep).
    pub values: Vec<(String, String)>,
    /// The validated scenario (a slider's or an arm's, as the text's `[model] kind` says).
    pub scenario: Subject,
}

/// The sweep laid out.
pub struct Plan {
    template: Template,
    /// The `--set` arguments, for messages.
    args: Vec<String>,
    /// The settings' keys, in order.
    keys: Vec<String>,
    /// Grid axes: (setting, its values), in the order given.
    axes: Vec<(usize, Vec<toml::Value>)>,
    /// Distributions: (setting, spec).
    dists: Vec<(usize, Spec)>,
    /// Monte Carlo runs per grid point (1 without Monte Carlo).
    mc: usize,
    seed: u64,
    /// Variants in the whole sweep.
    pub total: usize,
    /// This slice `(K, N)`.
    pub shard: Option<(usize, usize)>,
    /// Rows per variant: plants × controllers (× joints for an arm: [`Subject::rows_per_variant`]).
    pub rows_per_variant: usize,
    /// The joints of an arm's variants (every variant must have as many: its rows are the
    /// shards' unit); `None` for a slider.
    pub arm_joints: Option<usize>,
    /// The hash of what makes the sweep's rows: the scenario's text, the settings, the Monte
    /// Carlo count, the plants and this program's version (not the shard, threads or outputs).
    pub hash: u64,
}

impl Plan {
    /// Lays out `sw`, reading its scenario (no variant is made yet).
    pub fn new(sw: &Sweep) -> Result<Self, StudyError> {
        let text = ngpc_scenario::read_file(&sw.scenario)
            .map_err(|e| StudyError::Refused(e.to_string()))?;
        let keys: Vec<(&str, &str)> = sw
            .settings
            .iter()
            .map(|s| (s.arg.as_str(), s.key.as_str()))
            .collect();
        let template = Template::new(&text, &sw.scenario, &keys).map_err(StudyError::Refused)?;
        let base: toml::Table = toml::from_str(&text)
            .map_err(|e| StudyError::Refused(format!("{}: {e}", sw.scenario.display())))?;
        let seed = base.get("seed").and_then(|s| s.as_integer()).unwrap_or(0) as u64;
        let controllers = base
            .get("controller")
            .and_then(|c| c.as_array())
            .map_or(0, Vec::len);
        let mut axes = Vec::new();
        let mut dists = Vec::new();
        for (i, s) in sw.settings.iter().enumerate() {
            match &s.spec {
                Spec::Values(v) => axes.push((i, v.clone())),
                d => dists.push((i, d.clone())),
            }
        }
        if let Some((i, _)) = dists.first()
            && sw.monte_carlo == 0
        {
            return Err(StudyError::Refused(format!(
                "--set {}: a distribution needs --monte-carlo N",
                sw.settings[*i].arg
            )));
        }
        let mc = sw.monte_carlo.max(1);
        let total = axes
            .iter()
            .try_fold(mc, |n: usize, (_, v)| n.checked_mul(v.len()))
            .filter(|n| *n <= MAX_VARIANTS)
            .ok_or_else(|| {
                StudyError::Refused(format!(
                    "{} variants; a sweep may have at most {MAX_VARIANTS}",
                    axes.iter().map(|(_, v)| v.len() as f64).product::<f64>() * mc as f64
                ))
            })?;
        let mut h = Vec::from(text.as_bytes());
        for s in &sw.settings {
            h.extend(format!("\n--set {}", s.arg).bytes());
        }
        let plants: Vec<&str> = sw.plants.iter().map(|p| p.name()).collect();
        h.extend(
            format!(
                "\n--monte-carlo {}\n--plant {}\n{}",
                sw.monte_carlo,
                plants.join(","),
                env!("CARGO_PKG_VERSION")
            )
            .bytes(),
        );
        let mut plan = Self {
            template,
            args: sw.settings.iter().map(|s| s.arg.clone()).collect(),
            keys: sw.settings.iter().map(|s| s.key.clone()).collect(),
            axes,
            dists,
            mc,
            seed,
            total,
            shard: sw.shard,
            rows_per_variant: sw.plants.len() * controllers,
            arm_joints: None,
            hash: ngpc_scenario::fnv1a(&h),
        };
        // An arm's rows are per joint: as many as its first variant has (a variant that
        // cannot be read leaves it for the check of every variant to report).
        if ngpc_scenario::arm::is_arm(&text) {
            let first = plan.indices().next().unwrap_or(0);
            if let Ok(v) = plan.variant(first, &sw.scenario)
                && let Subject::Arm(a) = &v.scenario
            {
                plan.arm_joints = Some(a.spec.dof());
                plan.rows_per_variant = v.scenario.rows_per_variant(&sw.plants);
            }
        }
        Ok(plan)
    }

    /// The indices of this sweep's variants (its shard's), in order.
    pub fn indices(&self) -> std::iter::StepBy<std::ops::Range<usize>> {
        let (skip, step) = self.shard.map_or((0, 1), |(k, n)| (k - 1, n));
        (skip..self.total).step_by(step)
    }

    /// How many variants [`Plan::indices`] has.
    pub fn count(&self) -> usize {
        self.indices().len()
    }

    /// The CSV columns of the swept values: the keys, then `monte_carlo_run` if there are
    /// distributions.
    pub fn value_keys(&self) -> Vec<String> {
        let mut k: Vec<String> = self
            .axes
            .iter()
            .map(|(i, _)| self.keys[*i].clone())
            .collect();
        k.extend(self.dists.iter().map(|(i, _)| self.keys[*i].clone()));
        if !self.dists.is_empty() {
            k.push("monte_carlo_run".into());
        }
        k
    }

    /// Variant `index`'s value for every setting, as TOML text, by setting.
    fn values_of(&self, index: usize) -> Vec<String> {
        let mut by_setting = vec![String::new(); self.keys.len()];
        let (mut g, _) = (index / self.mc, index % self.mc);
        // The last axis varies fastest.
        for (i, vals) in self.axes.iter().rev() {
            by_setting[*i] = ngpc_sim::input::toml_text(&vals[g % vals.len()]);
            g /= vals.len();
        }
        if !self.dists.is_empty() {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
                self.seed ^ (index as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15),
            );
            for (i, spec) in &self.dists {
                let x = match *spec {
                    Spec::Normal { mean, std } => rand_distr::Normal::new(mean, std)
                        .map(|d| d.sample(&mut rng))
                        .unwrap_or(mean),
                    Spec::Uniform { low, high } => rand_distr::Uniform::new(low, high)
                        .map(|d| d.sample(&mut rng))
                        .unwrap_or(low),
                    Spec::Values(_) => unreachable!("axes are not distributions"),
                };
                by_setting[*i] = ngpc_sim::input::toml_text(&toml::Value::Float(x));
            }
        }
        by_setting
    }

    /// Variant `index`, validated like a scenario file; its error names the variant, the
    /// `--set` argument and the user's line.
    pub fn variant(&self, index: usize, path: &Path) -> Result<Variant, StudyError> {
        let by_setting = self.values_of(index);
        let mut values: Vec<(String, String)> = Vec::new();
        for (i, _) in &self.axes {
            values.push((self.keys[*i].clone(), by_setting[*i].clone()));
        }
        for (i, _) in &self.dists {
            values.push((self.keys[*i].clone(), by_setting[*i].clone()));
        }
        if !self.dists.is_empty() {
            values.push(("monte_carlo_run".into(), (index % self.mc).to_string()));
        }
        let spliced = self.template.splice(&by_setting);
        let scenario = Subject::parse(&spliced.text, path).map_err(|e| {
            let args: Vec<&str> = self.args.iter().map(String::as_str).collect();
            let what: Vec<String> = values.iter().map(|(k, v)| format!("{k}={v}")).collect();
            StudyError::Refused(format!(
                "variant {index} ({}): {}",
                what.join(", "),
                self.template.explain(&spliced, e, &args)
            ))
        })?;
        Ok(Variant {
            index,
            values,
            scenario,
        })
    }

    /// Makes and checks every variant of the plan before any runs, on `threads` threads, none
    /// kept; the first bad one by index is the error. A signal stops it at once (`Err(Ok(sig))`).
    pub fn check_all(
        &self,
        path: &Path,
        threads: usize,
        interrupt: Option<&Interrupt>,
        each: &(dyn Fn(&Variant) -> Result<(), StudyError> + Sync),
        progress: &(dyn Fn() + Sync),
    ) -> Result<(), Result<i32, StudyError>> {
        use rayon::prelude::*;
        let indices: Vec<usize> = self.indices().collect();
        let caught = || interrupt.and_then(Interrupt::caught);
        let first_bad = crate::run::on_pool(threads, || {
            indices.par_iter().find_map_first(|&i| {
                if caught().is_some() {
                    return Some(None);
                }
                let r = self.variant(i, path).and_then(|v| each(&v));
                progress();
                r.err().map(Some)
            })
        });
        if let Some(sig) = caught() {
            return Err(Ok(sig));
        }
        match first_bad {
            Some(Some(e)) => Err(Err(e)),
            _ => Ok(()),
        }
    }
}
