//! The logged signals of a run, defined once: one row per signal in [`signals!`]'s invocation
//! below (name, units, entity path, shade, what it is in terms of the model, how it is read
//! from a tick, when a run has it), from which the CSV columns, the recording's entity paths,
//! styles and plots, the pictures' axes and the table in docs/outputs.md follow. A signal a run does not
//! have (a lag force on a slider without a lag, a contact normal on the model plant, an estimate
//! of a controller without one, a second state of a one-state model) is absent, not zero.
//!
//! The table's names and units are a family's; a model written as formulas names its signals
//! after its states and its `units` ([`crate::naming::Naming`], from each row's [`Role`]).

use crate::control::ControlOutput;
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::plant::{PlantKind, StateVector, Truth};
use ngpc_core::model::SliderOutput;
use ngpc_core::reference::Reference;

/// What one control tick produced: the row every signal is read from.
#[derive(Clone, Copy, Debug)]
pub struct Tick {
    /// Time of the tick in s.
    pub t: f64,
    /// The plant's true state at the tick, in the model's layout.
    pub state: StateVector,
    /// What the controller saw (the state with noise, where there is noise).
    pub seen: StateVector,
    /// The true output y at the tick.
    pub y: f64,
    /// The reference y_d at the tick.
    pub r: f64,
    /// The controller's output, with its terms.
    pub out: ControlOutput,
    /// The u the actuator applied (after the effort limit).
    pub u_applied: f64,
    /// The plant's truths of the last physics step of the tick's period.
    pub truth: Truth,
    /// The controller's internal state ξ at the tick.
    pub xi: f64,
    /// Which state is the actuator's force (a lag), if the model has one.
    pub force_state: Option<usize>,
}

/// What decides which signals a run has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunInfo {
    /// The plant.
    pub plant: PlantKind,
    /// The model's output.
    pub output: SliderOutput,
    /// Whether the controller has a disturbance estimate.
    pub has_estimate: bool,
    /// Whether the model's actuator has a force state (a lag), at this index.
    pub force_state: Option<usize>,
    /// Whether the plant has an external load profile (`[[load]]`).
    pub has_load: bool,
    /// How many of the model's states are logged as states: every state before the actuator's
    /// force state (which is a signal of its own), so a family's position and velocity, a
    /// formula model's every state.
    pub states: usize,
    /// Whether the plant is a carriage on a rail, whose forces (the actuator's, friction) are
    /// logged: a family or a formula model's `slider` reading; not a formula model without one.
    pub carriage: bool,
}

impl RunInfo {
    /// The states logged as states of a model with `dim` states and its actuator's force
    /// state `force_state` (see [`RunInfo::states`]).
    pub fn logged_states(dim: usize, force_state: Option<usize>) -> usize {
        force_state.map_or(dim, |i| i.min(dim))
    }
}

/// How a signal is coloured relative to its run's colour in the recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shade {
    /// The run's colour.
    Plain,
    /// Grey, whatever the run (the reference).
    Grey,
    /// Darker: truths and the applied u.
    Dark,
    /// Lighter: what was commanded or seen, and friction.
    Light,
}

/// What a signal is in terms of the model: how a formula model names it and what unit it
/// carries (a family's name and unit are the table's own).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Named and united as the table says, whatever the model.
    Fixed,
    /// The model's state `i`: a formula model's under the state's name, in its unit.
    State(usize),
    /// What the controller saw of state `i`: `measured_NAME`, entity `measured/NAME`.
    Measured(usize),
    /// In the output's unit (the reference, the error).
    Output,
    /// In the input's unit (u and its terms).
    Input,
    /// The input's unit per the output's: the template with `{u}` and `{y}` replaced.
    Gain(&'static str),
    /// In the disturbance's unit (b̂ and b: d of `ẋ = f + g·u + p·d`).
    Disturbance,
    /// The load: a force on a carriage (N), d along p for a formula model without `slider`.
    Load,
}

/// One row of the signal table.
#[derive(Clone, Copy, Debug)]
pub struct SignalDef {
    /// A family's column name (CSV header, without the unit); a formula model's follows from
    /// the role.
    pub name: &'static str,
    /// A family's unit for a model whose output is the position, and for one whose output is
    /// the velocity (they differ for the reference, the error and the coefficients).
    pub unit: (&'static str, &'static str),
    /// A family's entity path under `/<plant>/<controller>/`, or `None` if it is not a series
    /// (time is the timeline itself).
    pub entity: Option<&'static str>,
    /// Colour relative to the run's.
    pub shade: Shade,
    /// What it is in terms of the model (a formula model's name and unit follow from it).
    pub role: Role,
    /// What it means (docs/outputs.md).
    pub doc: &'static str,
    /// How it is read from a tick.
    pub read: fn(&Tick) -> f64,
    /// Whether a run has it.
    pub present: fn(&RunInfo) -> bool,
}

fn always(_: &RunInfo) -> bool {
    true
}
fn with_estimate(i: &RunInfo) -> bool {
    i.has_estimate
}
fn on_engine(i: &RunInfo) -> bool {
    i.plant == PlantKind::Engine
}
fn with_load(i: &RunInfo) -> bool {
    i.has_load
}
fn with_lag(i: &RunInfo) -> bool {
    i.force_state.is_some()
}
fn on_carriage(i: &RunInfo) -> bool {
    i.carriage
}
/// State `i` of a tick (NaN where the model has fewer).
#[inline]
fn state(k: &Tick, i: usize) -> f64 {
    k.state.state().get(i).copied().unwrap_or(f64::NAN)
}
fn lag_force(k: &Tick) -> f64 {
    k.force_state.map_or(f64::NAN, |i| k.state.state()[i])
}
fn seen_lag_force(k: &Tick) -> f64 {
    k.force_state.map_or(f64::NAN, |i| k.seen.state()[i])
}

macro_rules! signals {
    ($($variant:ident {
        name: $name:literal, unit: $unit:expr, entity: $entity:expr, shade: $shade:ident,
        role: $role:expr, doc: $doc:literal, read: $read:expr, present: $present:expr $(,)?
    })*) => {
        /// One logged signal of a run: a column of the trace, a column of the CSV, a Rerun
        /// series. Its definition is [`Signal::def`].
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        #[allow(missing_docs)]
        pub enum Signal { $($variant),* }

        impl Signal {
            /// Every signal, in column order.
            pub const ALL: &'static [Signal] = &[$(Signal::$variant),*];
            /// The signal table, in [`Signal::ALL`] order.
            pub const TABLE: &'static [SignalDef] = &[$(SignalDef {
                name: $name,
                unit: $unit,
                entity: $entity,
                shade: Shade::$shade,
                role: $role,
                doc: $doc,
                read: $read,
                present: $present,
            }),*];
        }
    };
}

signals! {
    Time { name: "time", unit: ("s", "s"), entity: None, shade: Plain, role: Role::Fixed,
        doc: "time of the control tick", read: |k| k.t, present: always }
    Position { name: "position", unit: ("m", "m"), entity: Some("position"), shade: Plain, role: Role::State(0),
        doc: "joint position (the plant's truth)", read: |k| k.state.position_m(), present: always }
    Velocity { name: "velocity", unit: ("m/s", "m/s"), entity: Some("velocity"), shade: Plain, role: Role::State(1),
        doc: "joint velocity (the plant's truth)", read: |k| k.state.velocity_m_s(), present: |i| i.states >= 2 }
    State2 { name: "state_2", unit: ("", ""), entity: Some("state_2"), shade: Plain, role: Role::State(2),
        doc: "a formula model's third to eighth states (the plant's truth; the controller sees them as they are)",
        read: |k| state(k, 2), present: |i| i.states >= 3 }
    State3 { name: "state_3", unit: ("", ""), entity: Some("state_3"), shade: Plain, role: Role::State(3),
        doc: "", read: |k| state(k, 3), present: |i| i.states >= 4 }
    State4 { name: "state_4", unit: ("", ""), entity: Some("state_4"), shade: Plain, role: Role::State(4),
        doc: "", read: |k| state(k, 4), present: |i| i.states >= 5 }
    State5 { name: "state_5", unit: ("", ""), entity: Some("state_5"), shade: Plain, role: Role::State(5),
        doc: "", read: |k| state(k, 5), present: |i| i.states >= 6 }
    State6 { name: "state_6", unit: ("", ""), entity: Some("state_6"), shade: Plain, role: Role::State(6),
        doc: "", read: |k| state(k, 6), present: |i| i.states >= 7 }
    State7 { name: "state_7", unit: ("", ""), entity: Some("state_7"), shade: Plain, role: Role::State(7),
        doc: "", read: |k| state(k, 7), present: |i| i.states >= 8 }
    Reference { name: "reference", unit: ("m", "m/s"), entity: Some("reference"), shade: Grey, role: Role::Output,
        doc: "y_d: the reference for the model's output", read: |k| k.r, present: always }
    Error { name: "error", unit: ("m", "m/s"), entity: Some("error"), shade: Plain, role: Role::Output,
        doc: "e = y_d − y", read: |k| k.r - k.y, present: always }
    UCommanded { name: "u_commanded", unit: ("u", "u"), entity: Some("control/commanded"), shade: Light, role: Role::Input,
        doc: "u before the effort limit", read: |k| k.out.u, present: always }
    UApplied { name: "u_applied", unit: ("u", "u"), entity: Some("control/applied"), shade: Dark, role: Role::Input,
        doc: "u after the effort limit", read: |k| k.u_applied, present: always }
    TermP { name: "term_p", unit: ("u", "u"), entity: Some("control/p"), shade: Plain, role: Role::Input,
        doc: "P·e", read: |k| k.out.p, present: always }
    TermI { name: "term_i", unit: ("u", "u"), entity: Some("control/i"), shade: Plain, role: Role::Input,
        doc: "I·∫e (or −G2·b̂/G1)", read: |k| k.out.i, present: always }
    TermD { name: "term_d", unit: ("u", "u"), entity: Some("control/d"), shade: Plain, role: Role::Input,
        doc: "D·ė (and the higher error derivatives for ρ > 2)", read: |k| k.out.d, present: always }
    TermFf { name: "term_ff", unit: ("u", "u"), entity: Some("control/ff"), shade: Plain, role: Role::Input,
        doc: "y_d^[ρ]/G1; the terms sum to u", read: |k| k.out.ff, present: always }
    TermN { name: "term_n", unit: ("u", "u"), entity: Some("control/n"), shade: Plain, role: Role::Input,
        doc: "−N(x), the prediction", read: |k| k.out.n, present: always }
    GainP { name: "gain_p", unit: ("u/m", "u/(m/s)"), entity: Some("coefficients/P"), shade: Plain, role: Role::Gain("{u}/{y}"),
        doc: "P(x) of eq. (41) (analogues for NGPC)", read: |k| k.out.gain_p, present: always }
    GainI { name: "gain_i", unit: ("u/(m*s)", "u/m"), entity: Some("coefficients/I"), shade: Plain, role: Role::Gain("{u}/({y}*s)"),
        doc: "I(x)", read: |k| k.out.gain_i, present: always }
    GainD { name: "gain_d", unit: ("u/(m/s)", "u/(m/s^2)"), entity: Some("coefficients/D"), shade: Plain, role: Role::Gain("{u}/({y}/s)"),
        doc: "D(x)", read: |k| k.out.gain_d, present: always }
    PredictionN { name: "prediction_n", unit: ("u", "u"), entity: Some("coefficients/N"), shade: Plain, role: Role::Input,
        doc: "N(x)", read: |k| k.out.pred_n, present: always }
    DisturbanceEstimate { name: "disturbance_estimate", unit: ("N", "N"), entity: Some("disturbance/estimate"), shade: Plain, role: Role::Disturbance,
        doc: "b̂ (controllers with an observer or integral action only)",
        read: |k| k.out.disturbance_estimate.unwrap_or(f64::NAN), present: with_estimate }
    ActuatorForce { name: "actuator_force", unit: ("N", "N"), entity: Some("actuator_force"), shade: Plain, role: Role::Fixed,
        doc: "the actuator's force on the carriage (kt·u after the limit, after the lag where there is one)",
        read: |k| k.truth.actuator_force_n, present: on_carriage }
    FrictionForce { name: "contact_friction", unit: ("N", "N"), entity: Some("disturbance/contact_friction"), shade: Light, role: Role::Fixed,
        doc: "friction on the carriage along the axis", read: |k| k.truth.friction_force_n, present: on_carriage }
    NormalForce { name: "normal_force", unit: ("N", "N"), entity: Some("contact/normal_force"), shade: Plain, role: Role::Fixed,
        doc: "contact normal force (engine only)", read: |k| k.truth.normal_force_n, present: on_engine }
    LoadForce { name: "load", unit: ("N", "N"), entity: Some("disturbance/load"), shade: Light, role: Role::Load,
        doc: "the external load on the carriage along the axis (the scenario's `[[load]]`; part of the true lumped disturbance)",
        read: |k| k.truth.load_force_n, present: with_load }
    TrueLumpedDisturbance { name: "true_lumped_disturbance", unit: ("N", "N"), entity: Some("disturbance/true_lumped"), shade: Dark, role: Role::Disturbance,
        doc: "b of y^(ρ) = L_f^ρ h + G1·u + G2·b for the true motion, against the nominal model",
        read: |k| k.truth.lumped_disturbance_n, present: always }
    ControllerState { name: "controller_state", unit: ("state", "state"), entity: Some("controller_state"), shade: Plain, role: Role::Fixed,
        doc: "the controller's internal state (observer z or ∫e)", read: |k| k.xi, present: always }
    MeasuredPosition { name: "measured_position", unit: ("m", "m"), entity: Some("measured/position"), shade: Light, role: Role::Measured(0),
        doc: "the position the controller saw", read: |k| k.seen.position_m(), present: always }
    MeasuredVelocity { name: "measured_velocity", unit: ("m/s", "m/s"), entity: Some("measured/velocity"), shade: Light, role: Role::Measured(1),
        doc: "the velocity the controller saw", read: |k| k.seen.velocity_m_s(), present: |i| i.states >= 2 }
    LagForce { name: "lag_force", unit: ("N", "N"), entity: Some("actuator/lag_force"), shade: Plain, role: Role::Fixed,
        doc: "the lagged actuator's force state F (lagged models only)", read: lag_force, present: with_lag }
    MeasuredLagForce { name: "measured_lag_force", unit: ("N", "N"), entity: Some("measured/lag_force"), shade: Light, role: Role::Fixed,
        doc: "the lag force the controller saw (lagged models only)", read: seen_lag_force, present: with_lag }
}

impl Signal {
    /// The signal's row of the table.
    #[inline]
    pub fn def(self) -> &'static SignalDef {
        &Self::TABLE[self as usize]
    }
    /// A family's column name (a job's: [`crate::naming::Naming::name`]).
    pub fn name(self) -> &'static str {
        self.def().name
    }
    /// A family's unit for a model with this output (a job's:
    /// [`crate::naming::Naming::unit`]).
    pub fn unit(self, output: SliderOutput) -> &'static str {
        match output {
            SliderOutput::Position => self.def().unit.0,
            SliderOutput::Velocity => self.def().unit.1,
        }
    }
    /// A family's entity path suffix, if it is a series (a job's:
    /// [`crate::naming::Naming::entity`]).
    pub fn entity(self) -> Option<&'static str> {
        self.def().entity
    }
    /// Whether a run with `info` has it.
    pub fn present(self, info: &RunInfo) -> bool {
        (self.def().present)(info)
    }
}

/// The record of one run: one row per control tick (time `k·period`, the state at the tick,
/// the u computed from it, and the truths of the last physics step of that period), for the
/// signals the run has.
#[derive(Clone, Debug)]
pub struct Trace {
    /// What decides its signals.
    pub info: RunInfo,
    /// The controller's label (its kind's name unless the scenario named it).
    pub label: String,
    /// Physics steps taken.
    pub steps: u64,
    /// Control period in s.
    pub period_s: f64,
    /// The true state at the end of the run.
    pub final_state: StateVector,
    /// The true output at the end.
    pub final_output: f64,
    /// Simulated time at the end, in s.
    pub end_time_s: f64,
    /// The run's metrics, accumulated tick by tick.
    pub metrics: Option<Metrics>,
    /// The truths of the last physics step of the run.
    pub final_truth: Truth,
    keep: bool,
    /// The tick number of the first row held (rows handed to a sink may be dropped).
    first_tick: usize,
    /// Why the run ended before its duration, if it did (an interrupt).
    pub interrupted: Option<i32>,
    /// Which signals the run has, by [`Signal`] index (from `info`).
    mask: Vec<bool>,
    cols: Vec<Vec<f64>>,
}

impl Trace {
    /// An empty trace; `keep` decides whether rows are stored.
    pub(crate) fn new(
        info: RunInfo,
        label: &str,
        period_s: f64,
        capacity: usize,
        keep: bool,
    ) -> Self {
        Self {
            info,
            label: label.to_owned(),
            steps: 0,
            period_s,
            final_state: StateVector::default(),
            final_output: f64::NAN,
            end_time_s: 0.0,
            metrics: None,
            final_truth: Truth::default(),
            keep,
            first_tick: 0,
            interrupted: None,
            mask: Signal::ALL.iter().map(|s| s.present(&info)).collect(),
            cols: Signal::ALL.iter().map(|_| Vec::new()).collect(),
        }
        .with_capacity(capacity)
    }

    fn with_capacity(mut self, n: usize) -> Self {
        if self.keep {
            for (c, on) in self.cols.iter_mut().zip(&self.mask) {
                if *on {
                    c.reserve_exact(n);
                }
            }
        }
        self
    }

    /// Sets whether the controller has an estimate (known from its first output, before the
    /// first row is pushed).
    pub(crate) fn set_has_estimate(&mut self, has: bool) {
        self.info.has_estimate = has;
        self.mask = Signal::ALL.iter().map(|s| s.present(&self.info)).collect();
    }

    /// The plant it ran on.
    pub fn plant(&self) -> PlantKind {
        self.info.plant
    }

    /// A column (empty when the run kept no trace or does not have the signal).
    pub fn col(&self, s: Signal) -> &[f64] {
        &self.cols[s as usize]
    }

    /// Whether the run has the signal.
    pub fn has(&self, s: Signal) -> bool {
        self.mask[s as usize]
    }

    /// The tick number of the first row held.
    pub fn first_tick(&self) -> usize {
        self.first_tick
    }

    /// Drops the rows held (after a sink has them), so that memory does not grow with the
    /// run's length.
    pub(crate) fn drop_rows(&mut self) {
        self.first_tick += self.len();
        for c in &mut self.cols {
            c.clear();
        }
    }

    /// Number of rows held (control ticks; 0 when the run kept no trace).
    pub fn len(&self) -> usize {
        self.cols[Signal::Time as usize].len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Recomputes the metrics from the stored rows (the same accumulation as the loop's), for
    /// `reference`, the run's reference.
    pub fn recompute_metrics(&self, reference: &Reference) -> Metrics {
        let t = self.col(Signal::Time);
        let t0 = t.first().copied().unwrap_or(0.0);
        let mut acc = MetricsAccumulator::new(reference, t0, self.end_time_s, self.period_s);
        let est = self.col(Signal::DisturbanceEstimate);
        let y = match self.info.output {
            SliderOutput::Position => self.col(Signal::Position),
            SliderOutput::Velocity => self.col(Signal::Velocity),
        };
        let (e, u, applied) = (
            self.col(Signal::Error),
            self.col(Signal::UCommanded),
            self.col(Signal::UApplied),
        );
        for k in 0..self.len() {
            let estimate = self.info.has_estimate.then(|| est[k]);
            acc.push(t[k], y[k], e[k], (u[k], applied[k]), estimate);
        }
        acc.finish(
            self.final_output,
            reference.sample(self.end_time_s).d[0],
            self.end_time_s,
        )
    }

    /// The metrics of the run.
    pub fn metrics(&self) -> &Metrics {
        self.metrics.as_ref().expect("a finished run has metrics")
    }

    #[inline]
    pub(crate) fn keeps(&self) -> bool {
        self.keep
    }

    #[inline]
    pub(crate) fn push(&mut self, tick: &Tick) {
        for ((c, on), def) in self.cols.iter_mut().zip(&self.mask).zip(Signal::TABLE) {
            if *on {
                c.push((def.read)(tick));
            }
        }
    }
}

/// Receives a run's rows while it runs (a recorder): every `batch_rows()` ticks and at the
/// end, with the range of new rows of the trace. It only reads; nothing flows back.
pub trait RowSink {
    /// How many rows to gather before a call.
    fn batch_rows(&self) -> usize;
    /// New rows `range` of `trace`.
    fn rows(&mut self, trace: &Trace, range: std::ops::Range<usize>);
}

/// What a formula model makes of a row (the last column of docs/outputs.md's table).
fn formula_form(def: &SignalDef) -> String {
    let wide = |plant, carriage| RunInfo {
        plant,
        output: SliderOutput::Position,
        has_estimate: true,
        force_state: None,
        has_load: true,
        states: ngpc_core::model::MAX_STATE,
        carriage,
    };
    match def.role {
        Role::Fixed => {
            let with_slider = (def.present)(&wide(PlantKind::Engine, true));
            let without = (def.present)(&wide(PlantKind::Model, false));
            match (with_slider, without) {
                (true, true) => "the same".into(),
                (true, false) => "the same with `slider`; absent without".into(),
                _ => "absent".into(),
            }
        }
        Role::State(0) => "`NAME`: the first state (the output), in its unit".into(),
        Role::State(1) => "`NAME`: the second state, in its unit; absent for one state".into(),
        Role::State(_) => "`NAME`, in its unit".into(),
        Role::Measured(0) => "`measured/NAME`, `measured_NAME`: the first state seen".into(),
        Role::Measured(_) => "`measured/NAME`, `measured_NAME`; absent for one state".into(),
        Role::Output => "the output's unit".into(),
        Role::Input => "the input's unit (`units.u`; else u)".into(),
        Role::Gain(t) => format!(
            "`{}` (u, y: the input's, the output's unit)",
            t.replace(['{', '}'], "")
        ),
        Role::Disturbance => "d's unit (`units.d`; u's where p is g)".into(),
        Role::Load => "N with `slider`; d's unit without".into(),
    }
}

/// The entity table of docs/outputs.md, rendered from the signal table (a test keeps that page equal
/// to it). A formula model's further states (the third to the eighth) are one row.
pub fn markdown_table() -> String {
    let mut s = String::from(
        "| path (under `/<plant>/<controller>/`) | CSV column | meaning | unit | a formula model's |\n|---|---|---|---|---|\n",
    );
    for def in Signal::TABLE {
        let Some(entity) = def.entity else { continue };
        if def.doc.is_empty() {
            continue;
        }
        let unit = if def.unit.0 == def.unit.1 {
            def.unit.0.to_owned()
        } else {
            format!("{} ({} for a velocity output)", def.unit.0, def.unit.1)
        };
        let (entity, name, unit) = match def.role {
            Role::State(i) if i >= 2 => ("NAME", "NAME", "—".to_owned()),
            _ => (entity, def.name, unit),
        };
        s.push_str(&format!(
            "| `{entity}` | `{name}` | {} | {unit} | {} |\n",
            def.doc,
            formula_form(def)
        ));
    }
    s
}
