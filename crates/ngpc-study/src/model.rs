//! `ngpc model SCENARIO`: the paper's design Step 1 for the scenario's nominal model — the
//! relative degrees of the input and of the disturbance found by automatic differentiation at
//! sampled states, the internal dimension n − ρ, and at one state the Lie derivatives
//! `L_f^i h`, the gains `G1`, `G2` and the observer's gradient.

use std::collections::BTreeMap;

use ngpc_core::ad::{Degree, Fields, relative_degree};

use super::sweep::Overridden;
use crate::run::StudyError;
use ngpc_core::model::{ControlAffineModel, ModelFamily, ModelVisitor};
use ngpc_scenario::{self, Scenario};
use ngpc_sim::input::Num;

/// What `ngpc model` reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ModelReport {
    /// The scenario file.
    pub scenario: String,
    /// The model's kind (`formula`, `duffing`, …).
    pub kind: String,
    /// The state names, in order.
    pub states: Vec<String>,
    /// Units by state name, where given.
    pub units: BTreeMap<String, String>,
    /// The nominal model's parameters.
    pub params: BTreeMap<String, f64>,
    /// ρ, the input's relative degree.
    pub rho: usize,
    /// ρ_d, the disturbance's (`null`: it never reaches the output).
    pub disturbance_rho: Option<usize>,
    /// n − ρ: the internal states.
    pub internal_states: usize,
    /// How many states the relative degrees were checked at.
    pub samples: usize,
    /// The state the derivatives below are at, in the order of `states`.
    pub at: Vec<f64>,
    /// `L_f^i h` for `i = 0..=ρ` at that state.
    pub lie_derivatives: Vec<f64>,
    /// `G1 = L_g L_f^{ρ−1} h`.
    pub input_gain: f64,
    /// `G2 = L_p L_f^{ρ−1} h`.
    pub disturbance_gain: f64,
    /// `∂(L_f^{ρ−1} h)/∂x`.
    pub observer_gradient: Vec<f64>,
    /// The zero dynamics at the operating point (n > ρ, where they could be found).
    pub zero_dynamics: Option<ngpc_sim::control::zero_dynamics::Zeros>,
    /// What the user should know.
    pub warnings: Vec<String>,
}

/// `x=0.01,v=0` as a state: named states set, the others from `x0`.
fn state_at(arg: &str, names: &[String], x0: &[f64]) -> Result<Vec<f64>, StudyError> {
    let mut x = x0.to_vec();
    let mut seen: Vec<usize> = Vec::new();
    for part in arg.split(',').filter(|p| !p.trim().is_empty()) {
        let bad = |why: String| StudyError::Refused(format!("--at {arg}: {why}"));
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| bad(format!("`{part}`: write NAME=VALUE, e.g. {}=0", names[0])))?;
        let i = names.iter().position(|n| n == k.trim()).ok_or_else(|| {
            bad(format!(
                "`{}` is not a state; the states: {}",
                k.trim(),
                names.join(", ")
            ))
        })?;
        if seen.contains(&i) {
            return Err(bad(format!(
                "`{}` is given twice; give each state once",
                k.trim()
            )));
        }
        seen.push(i);
        x[i] = v
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| bad(format!("`{}` is not a finite number", v.trim())))?;
    }
    Ok(x)
}

/// The report's derivative part for `m` at `x`.
fn fill<M: ControlAffineModel + ?Sized>(r: &mut ModelReport, m: &M, x: &[f64]) {
    let n = m.state_dim();
    let d = m.derivatives(x);
    r.at = x[..n].to_vec();
    // `+ 0.0` shows a negative zero as 0.
    r.lie_derivatives = d.lie[..=r.rho].iter().map(|v| v + 0.0).collect();
    r.input_gain = d.g1 + 0.0;
    r.disturbance_gain = d.g2 + 0.0;
    r.observer_gradient = d.grad[..n].iter().map(|v| v + 0.0).collect();
    if !(d.g1.is_finite() && d.g1 != 0.0) {
        r.warnings.push(format!(
            "at this state G1 = L_g L_f^{} h = {}: the input does not reach y^(ρ) here, so the \
             relative degree ρ = {} found at the sampled states does not hold at this state \
             (assumption A2 fails), and every law of the paper divides by G1",
            r.rho - 1,
            Num(d.g1),
            r.rho
        ));
    }
}

/// The report for a formula model.
fn formula_report(o: &Overridden, at: Option<&str>) -> Result<ModelReport, StudyError> {
    let path = o.file();
    let s = ngpc_scenario::read_formula(o.text(), path).map_err(|e| o.explain(e))?;
    let m = &s.nominal;
    let mut r = ModelReport {
        scenario: path.display().to_string(),
        kind: "formula".into(),
        states: m.states().to_vec(),
        units: s.units.clone(),
        params: m.params().map(|(k, v)| (k.to_owned(), v)).collect(),
        rho: s.rho,
        disturbance_rho: s.disturbance_rho,
        internal_states: m.state_dim() - s.rho,
        samples: s.samples.len(),
        at: Vec::new(),
        lie_derivatives: Vec::new(),
        input_gain: 0.0,
        disturbance_gain: 0.0,
        observer_gradient: Vec::new(),
        zero_dynamics: s.zeros.clone(),
        warnings: s.warnings.clone(),
    };
    let x = match at {
        Some(a) => state_at(a, m.states(), &s.initial)?,
        None => s.initial.clone(),
    };
    fill(&mut r, m, &x);
    Ok(r)
}

/// The names a family's states have.
fn family_states(n: usize, force_state: Option<usize>) -> Vec<String> {
    (0..n)
        .map(|i| match i {
            0 => "position".to_owned(),
            1 => "velocity".to_owned(),
            i if Some(i) == force_state => "force".to_owned(),
            i => format!("x{i}"),
        })
        .collect()
}

/// The report for a registered family's nominal model (its relative degree declared by the
/// family, checked here by AD at the initial state and beside it).
fn family_report(sc: &Scenario, at: Option<&str>) -> Result<ModelReport, StudyError> {
    struct Report<'a>(&'a Scenario, Option<&'a str>);
    impl ModelVisitor for Report<'_> {
        type Output = Result<ModelReport, StudyError>;
        fn visit<M: ModelFamily>(self, m: M) -> Self::Output {
            let (sc, at) = (self.0, self.1);
            let n = Fields::dim(&m);
            let states = family_states(n, m.force_state());
            let mut x0 = vec![0.0; n];
            x0[0] = sc.initial_position_m;
            let mut xs = vec![x0.clone()];
            for i in 0..n {
                for s in [-0.01, 0.01] {
                    let mut x = x0.clone();
                    x[i] += s;
                    xs.push(x);
                }
            }
            let refs: Vec<&[f64]> = xs.iter().map(Vec::as_slice).collect();
            let rho = m.relative_degree();
            let found = relative_degree(&m, &refs, false);
            if found != Degree::Is(rho) {
                return Err(StudyError::Failed(format!(
                    "{}: the family declares ρ = {rho}, AD finds {found:?}",
                    sc.nominal.kind()
                )));
            }
            let disturbance_rho = match relative_degree(&m, &refs, true) {
                Degree::Is(r) => Some(r),
                _ => None,
            };
            let mut r = ModelReport {
                scenario: sc.source.display().to_string(),
                kind: sc.nominal.kind().to_owned(),
                units: states
                    .iter()
                    .filter_map(|s| {
                        let u = match s.as_str() {
                            "position" => "m",
                            "velocity" => "m/s",
                            "force" => "N",
                            _ => return None,
                        };
                        Some((s.clone(), u.to_owned()))
                    })
                    .collect(),
                states,
                params: sc
                    .nominal
                    .params()
                    .iter()
                    .map(|p| p.key.to_owned())
                    .zip(sc.nominal.values())
                    .collect(),
                rho,
                disturbance_rho,
                internal_states: n - rho,
                samples: xs.len(),
                at: Vec::new(),
                lie_derivatives: Vec::new(),
                input_gain: 0.0,
                disturbance_gain: 0.0,
                observer_gradient: Vec::new(),
                zero_dynamics: None,
                warnings: ngpc_scenario::formula_warnings(rho, disturbance_rho),
            };
            let zero_check =
                ngpc_sim::control::zero_dynamics::check_zeros(&m, &x0, m.output_of(&x0), &r.states);
            if let Some(z) = zero_check {
                r.zero_dynamics = z.zeros;
                r.warnings.extend(z.warning);
            }
            let x = match at {
                Some(a) => state_at(a, &r.states, &x0)?,
                None => x0,
            };
            fill(&mut r, &m, &x);
            Ok(r)
        }
        fn visit_formula(
            self,
            _: std::sync::Arc<ngpc_core::formula::FormulaModel>,
        ) -> Self::Output {
            // A formula model's report is `formula_report`'s, made from its file.
            Err(StudyError::Failed(
                "a formula model is reported from its file".into(),
            ))
        }
    }
    sc.nominal.visit(Report(sc, at))
}

/// The report for a scenario (its `--set` overrides spliced in: [`Overridden`]): a formula
/// model's, or a registered family's.
pub fn report(o: &Overridden, at: Option<&str>) -> Result<ModelReport, StudyError> {
    let is_formula = toml::from_str::<toml::Table>(o.text())
        .ok()
        .is_some_and(|t| {
            t.get("model")
                .and_then(|m| m.get("kind"))
                .and_then(|k| k.as_str())
                == Some("formula")
        });
    if is_formula {
        return formula_report(o, at);
    }
    family_report(&o.scenario()?, at)
}

impl ModelReport {
    /// The report as `ngpc model` prints it.
    pub fn text(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let unit = |s: &str| self.units.get(s).map_or(String::new(), |u| format!(" {u}"));
        let params: Vec<String> = self
            .params
            .iter()
            .map(|(k, v)| format!("{k} = {}", Num(*v)))
            .collect();
        let _ = writeln!(o, "model: {} ({})", self.kind, self.scenario);
        let _ = writeln!(o, "  states: {}", self.states.join(", "));
        let _ = writeln!(
            o,
            "  parameters: {}",
            if params.is_empty() {
                "none".into()
            } else {
                params.join(", ")
            }
        );
        let rho_d = self
            .disturbance_rho
            .map_or("none (it never reaches the output)".to_owned(), |r| {
                r.to_string()
            });
        let _ = writeln!(
            o,
            "relative degree: ρ = {} (input), ρ_d = {rho_d} (disturbance); n − ρ = {} internal \
             state(s); checked at {} states",
            self.rho, self.internal_states, self.samples
        );
        let at: Vec<String> = self
            .states
            .iter()
            .zip(&self.at)
            .map(|(k, v)| format!("{k} = {}{}", Num(*v), unit(k)))
            .collect();
        let _ = writeln!(o, "at {}:", at.join(", "));
        for (i, l) in self.lie_derivatives.iter().enumerate() {
            let _ = writeln!(o, "  L_f^{i} h = {}", Num(*l));
        }
        let r1 = self.rho - 1;
        let _ = writeln!(o, "  G1 = L_g L_f^{r1} h = {}", Num(self.input_gain));
        let _ = writeln!(o, "  G2 = L_p L_f^{r1} h = {}", Num(self.disturbance_gain));
        let grad: Vec<String> = self
            .observer_gradient
            .iter()
            .map(|v| Num(*v).to_string())
            .collect();
        let _ = writeln!(o, "  ∂(L_f^{r1} h)/∂x = [{}]", grad.join(", "));
        if let Some(z) = &self.zero_dynamics {
            let list: Vec<String> = z
                .zeros
                .iter()
                .map(|(re, im)| match *im {
                    0.0 => Num(*re).to_string(),
                    im => format!("{} ± {}j", Num(*re), Num(im.abs())),
                })
                .collect();
            let _ = writeln!(
                o,
                "zero dynamics at the operating point: zero(s) {} rad/s ({})",
                list.join(", "),
                match z.verdict {
                    ngpc_sim::control::zero_dynamics::Verdict::Stable => "stable",
                    ngpc_sim::control::zero_dynamics::Verdict::Marginal => "marginal",
                    ngpc_sim::control::zero_dynamics::Verdict::Unstable => "unstable",
                }
            );
        }
        for w in &self.warnings {
            let _ = writeln!(o, "warning: {w}");
        }
        o
    }
}
