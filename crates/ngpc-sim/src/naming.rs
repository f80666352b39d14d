//! What a job's signals are called and what units they carry: a family's names and units are
//! the signal table's own; a model written as formulas names its states' signals after its
//! states and takes its units from `[model] units` (each row's [`Role`] says how).

use std::borrow::Cow;

use super::signals::{Role, RunInfo, Signal};
use crate::plant::PlantKind;
use ngpc_core::model::SliderOutput;

/// The run CSV's first columns (`plant`, `controller`); one column per signal follows.
pub const RUN_KEYS: [&str; 2] = ["plant", "controller"];

/// The run CSV's last column: the scenario's name, on every row (so `ngpc plot` titles the
/// picture as `--plot` does, whatever the CSV is called).
pub const RUN_SCENARIO: &str = "scenario";

/// The names and units of a formula model, as its signals carry them.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ModelNames {
    /// The state names, in order (the first is the output).
    pub states: Vec<String>,
    /// Each state's unit (`None`: not given).
    pub units: Vec<Option<String>>,
    /// The input's unit (`units.u`; `None`: not given, shown as `u`).
    pub input: Option<String>,
    /// The disturbance's unit: d of `ẋ = f + g·u + p·d` (`units.d`; the input's when p is g;
    /// `None`: not known).
    pub disturbance: Option<String>,
    /// Whether the model reads as a carriage on a rail (`slider`): its loads are forces in N.
    pub slider: bool,
}

/// How a job's signals are named: a family's (the table's names, its units for the family's
/// output), or a formula model's ([`ModelNames`]). Every output of a job (CSV, recording,
/// picture, summary) names its signals through this one value.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Naming {
    output: SliderOutput,
    model: Option<ModelNames>,
}

impl Default for Naming {
    fn default() -> Self {
        Self::family(SliderOutput::Position)
    }
}

/// `unit` in a compound: parenthesised when it is itself one (`m/s` → `(m/s)`).
fn factor(unit: &str) -> Cow<'_, str> {
    if unit.contains(['/', '*', '·', ' ']) {
        Cow::Owned(format!("({unit})"))
    } else {
        Cow::Borrowed(unit)
    }
}

impl Naming {
    /// A family's naming, for a model whose output is `output`.
    pub fn family(output: SliderOutput) -> Self {
        Self {
            output,
            model: None,
        }
    }

    /// A formula model's naming (its output is its first state).
    pub fn formula(names: ModelNames) -> Self {
        Self {
            output: SliderOutput::Position,
            model: Some(names),
        }
    }

    /// The formula model's names, if the model is one.
    pub fn model(&self) -> Option<&ModelNames> {
        self.model.as_ref()
    }

    /// The model's output (which state the metrics are of).
    pub fn output(&self) -> SliderOutput {
        self.output
    }

    /// A signal's name: its CSV column (without the unit) and the name in its recording label.
    pub fn name(&self, s: Signal) -> Cow<'static, str> {
        let def = s.def();
        match (&self.model, def.role) {
            (Some(m), Role::State(i)) => m
                .states
                .get(i)
                .map_or(Cow::Borrowed(def.name), |n| Cow::Owned(n.clone())),
            (Some(m), Role::Measured(i)) => m.states.get(i).map_or(Cow::Borrowed(def.name), |n| {
                Cow::Owned(format!("measured_{n}"))
            }),
            _ => Cow::Borrowed(def.name),
        }
    }

    /// A signal's entity path under `/<plant>/<controller>/` (`None`: not a series).
    pub fn entity(&self, s: Signal) -> Option<Cow<'static, str>> {
        let def = s.def();
        let entity = def.entity?;
        Some(match (&self.model, def.role) {
            (Some(m), Role::State(i)) => m
                .states
                .get(i)
                .map_or(Cow::Borrowed(entity), |n| Cow::Owned(n.clone())),
            (Some(m), Role::Measured(i)) => m.states.get(i).map_or(Cow::Borrowed(entity), |n| {
                Cow::Owned(format!("measured/{n}"))
            }),
            _ => Cow::Borrowed(entity),
        })
    }

    /// A signal's unit (empty: none is known, for a formula model that gives none).
    pub fn unit(&self, s: Signal) -> Cow<'_, str> {
        let def = s.def();
        let Some(m) = &self.model else {
            return Cow::Borrowed(s.unit(self.output));
        };
        let state = |i: usize| m.units.get(i).and_then(|u| u.as_deref()).unwrap_or("");
        match def.role {
            Role::Fixed => Cow::Borrowed(def.unit.0),
            Role::State(i) | Role::Measured(i) => Cow::Borrowed(state(i)),
            Role::Output => Cow::Borrowed(state(0)),
            Role::Input => Cow::Borrowed(self.input_unit()),
            Role::Gain(template) => match state(0) {
                "" => Cow::Borrowed(""),
                y => Cow::Owned(
                    template
                        .replace("{u}", &factor(self.input_unit()))
                        .replace("{y}", &factor(y)),
                ),
            },
            Role::Disturbance => Cow::Borrowed(self.disturbance_unit()),
            Role::Load if m.slider => Cow::Borrowed(def.unit.0),
            Role::Load => Cow::Borrowed(self.disturbance_unit()),
        }
    }

    /// A signal's CSV heading: `name[unit]`, or `name` where no unit is known.
    pub fn heading(&self, s: Signal) -> String {
        match self.unit(s).as_ref() {
            "" => self.name(s).into_owned(),
            u => format!("{}[{u}]", self.name(s)),
        }
    }

    /// A signal's label in a legend: `name [unit]`, or `name` where no unit is known.
    pub fn label(&self, s: Signal) -> String {
        match self.unit(s).as_ref() {
            "" => self.name(s).into_owned(),
            u => format!("{} [{u}]", self.name(s)),
        }
    }

    /// The output's name: `position` or `velocity` for a family, the first state's for a
    /// formula model.
    pub fn output_name(&self) -> &str {
        match &self.model {
            Some(m) => m.states.first().map_or("y", String::as_str),
            None => self.output.name(),
        }
    }

    /// The output's unit (empty: none given).
    pub fn output_unit(&self) -> &str {
        match &self.model {
            Some(m) => m.units.first().and_then(|u| u.as_deref()).unwrap_or(""),
            None => self.output.unit(),
        }
    }

    /// The input's unit: `u` unless a formula model gives one.
    pub fn input_unit(&self) -> &str {
        self.model
            .as_ref()
            .and_then(|m| m.input.as_deref())
            .unwrap_or("u")
    }

    /// The disturbance's unit: N for a family, d's for a formula model (empty: not known).
    pub fn disturbance_unit(&self) -> &str {
        match &self.model {
            Some(m) => m.disturbance.as_deref().unwrap_or(""),
            None => "N",
        }
    }

    /// The recording's plot of the output: `position and reference` (a family), `h and
    /// reference` (a formula model's output h).
    pub fn output_plot_title(&self) -> String {
        format!("{} and reference", self.output_name())
    }

    /// The first state of a formula model whose column or entity would be another signal's
    /// (or one of [`RUN_KEYS`]): its index and what it would clash with.
    pub fn clash(&self) -> Option<(usize, String)> {
        let m = self.model.as_ref()?;
        // The widest run of this model: every signal it can have.
        let info = RunInfo {
            plant: PlantKind::Engine,
            output: self.output,
            has_estimate: true,
            force_state: None,
            has_load: true,
            states: m.states.len(),
            carriage: m.slider,
        };
        let present: Vec<Signal> = Signal::ALL
            .iter()
            .copied()
            .filter(|s| s.present(&info))
            .collect();
        for (i, _) in m.states.iter().enumerate() {
            let own_signals = present
                .iter()
                .filter(|s| matches!(s.def().role, Role::State(j) | Role::Measured(j) if j == i));
            for &own in own_signals {
                let name = self.name(own);
                if RUN_KEYS.contains(&name.as_ref()) || name == RUN_SCENARIO {
                    return Some((i, format!("the CSV's `{name}` column")));
                }
                let entity = self.entity(own);
                for &other in present.iter().filter(|s| **s != own) {
                    if self.name(other) == name {
                        return Some((i, format!("the CSV column `{name}`")));
                    }
                    // An entity, or the root of one (`control` of `control/applied`).
                    if let (Some(a), Some(b)) = (&entity, self.entity(other))
                        && (*a == b || b.split('/').next() == Some(a.as_ref()))
                    {
                        return Some((i, format!("the recording's entity `{b}`")));
                    }
                }
            }
        }
        None
    }
}
