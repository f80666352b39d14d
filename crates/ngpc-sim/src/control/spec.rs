//! A controller as a scenario names it — a label, the NGPC gains' control order and predictive
//! time, and its kind's own tuning — and [`build_controller`], which builds it for the nominal
//! model of whatever family the scenario names.

use std::any::Any;

use super::{
    ControlError, Controller, ControllerKind, DisturbanceMode, DuffingPidPredictive, GainError,
    Gains, LinearPid, Ngpc, PiPredictive, PidGains, PidPredictive, Start,
};
use ngpc_core::formula::FormulaModel;
use ngpc_core::model::{
    DuffingModel, ModelFamily, ModelSpec, ModelVisitor, SliderDynamics, SliderOutput,
};

/// One controller of a scenario.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ControllerSpec {
    /// Label used in entity paths and tables (the kind's name unless given).
    pub label: String,
    /// Control order r of the NGPC gains (eq. 5).
    pub order: usize,
    /// Predictive time T of the NGPC gains, in s.
    pub horizon_s: f64,
    /// The kind and its own tuning.
    #[serde(flatten)]
    pub law: Law,
    /// Anti-windup of an integral form (none by default, and for the other kinds).
    #[serde(flatten)]
    pub anti_windup: super::AntiWindup,
}

/// The tuning every kind with a disturbance estimate b̂ shares.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// Observer constant p0 of eq. (25) (default 20; the estimate converges at p0·G2).
    pub p0: f64,
    /// Start rule of b̂.
    pub start: Start,
}

/// A controller kind with the tuning only it has (`kind = "..."` in a scenario).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Law {
    /// NGPC (eqs. 3/9) with a known disturbance.
    Ngpc {
        /// The disturbance it assumes, in N (0 by default).
        disturbance_n: f64,
    },
    /// NGPC with the nonlinear disturbance observer (eqs. 20, 21, 23); starts bumpless by
    /// default.
    NgpcObserver(Estimate),
    /// NGPC with integral action (eq. 32), any relative degree; starts with the integrator at
    /// zero by default, as printed.
    NgpcIntegral(Estimate),
    /// The nonlinear PI predictive controller (eq. 40), relative degree 1.
    PiPredictive(Estimate),
    /// The nonlinear PID predictive controller (eq. 41 with ERRATA E3, E4), relative degree 2
    /// (the Duffing family in its closed form, every other model from its Lie derivatives).
    PidPredictive(Estimate),
    /// A linear PID: given gains, or pole-matched to pid-predictive on the Duffing slider.
    Pid {
        /// p0 of the pid-predictive it is matched to (default 20).
        p0: f64,
        /// Given gains (pole-matched when absent).
        gains: Option<PidGains>,
    },
}

impl Law {
    /// The kind.
    pub fn kind(&self) -> ControllerKind {
        match self {
            Law::Ngpc { .. } => ControllerKind::Ngpc,
            Law::NgpcObserver(_) => ControllerKind::NgpcObserver,
            Law::NgpcIntegral(_) => ControllerKind::NgpcIntegral,
            Law::PiPredictive(_) => ControllerKind::PiPredictive,
            Law::PidPredictive(_) => ControllerKind::PidPredictive,
            Law::Pid { .. } => ControllerKind::Pid,
        }
    }

    /// The estimate's tuning, for the kinds with a disturbance estimate.
    pub fn estimate(&self) -> Option<&Estimate> {
        match self {
            Law::NgpcObserver(e)
            | Law::NgpcIntegral(e)
            | Law::PiPredictive(e)
            | Law::PidPredictive(e) => Some(e),
            Law::Ngpc { .. } | Law::Pid { .. } => None,
        }
    }

    /// The observer constant p0, for the kinds that have one (pid: of the pid-predictive it is
    /// matched to).
    pub fn p0(&self) -> Option<f64> {
        match *self {
            Law::Pid { p0, .. } => Some(p0),
            _ => self.estimate().map(|e| e.p0),
        }
    }

    /// The law of `kind` with `tuning` (the parts `kind` has no use for are dropped).
    pub fn new(kind: ControllerKind, tuning: Tuning) -> Law {
        let Tuning {
            disturbance_n,
            p0,
            start,
            gains,
        } = tuning;
        match kind {
            ControllerKind::Ngpc => Law::Ngpc { disturbance_n },
            ControllerKind::NgpcObserver => Law::NgpcObserver(Estimate { p0, start }),
            ControllerKind::NgpcIntegral => Law::NgpcIntegral(Estimate { p0, start }),
            ControllerKind::PiPredictive => Law::PiPredictive(Estimate { p0, start }),
            ControllerKind::PidPredictive => Law::PidPredictive(Estimate { p0, start }),
            ControllerKind::Pid => Law::Pid { p0, gains },
        }
    }
}

/// A kind's own tuning before it becomes its [`Law`]: every part any kind has, of which
/// [`Law::new`] keeps the ones its kind has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tuning {
    /// The assumed disturbance in N (`ngpc`).
    pub disturbance_n: f64,
    /// The observer constant p0 of eq. (25).
    pub p0: f64,
    /// The start rule of the disturbance estimate.
    pub start: Start,
    /// Given PID gains (`pid`; pole-matched when `None`).
    pub gains: Option<PidGains>,
}

/// What a scenario's `[[controller]]` table of one kind may hold, and the defaults that differ
/// by kind: one row of [`KindKeys::all`]. The defaults every kind shares are
/// [`KindKeys::DEFAULT_ORDER`], [`KindKeys::DEFAULT_HORIZON_S`], [`KindKeys::DEFAULT_P0`], no
/// assumed disturbance, pole-matched PID gains and no anti-windup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KindKeys {
    /// The kind (`kind = "..."`).
    pub kind: ControllerKind,
    /// Every key its table may have, in the order an unknown key's message lists them.
    pub keys: &'static [&'static str],
    /// The start rule when `start` is not given (`None`: the kind has no estimate b̂).
    pub start: Option<Start>,
    /// Why the kind takes no anti-windup (`None`: an integral form, which does).
    pub no_anti_windup: Option<&'static str>,
}

/// The keys of the integral forms with the start rule (ngpc-integral, pi-predictive,
/// pid-predictive).
const INTEGRAL_FORM_KEYS: &[&str] = &[
    "kind",
    "label",
    "order",
    "horizon_s",
    "p0",
    "start",
    "anti_windup",
    "tracking_time_s",
];

/// The keys of each controller kind, in [`ControllerKind::ALL`] order: a plain data table, in
/// one piece so that a kind's keys and defaults are read in one place. The observer starts
/// bumpless; the integral forms start with their integrator at zero, as the printed laws (32),
/// (40), (41).
static KIND_KEYS: [KindKeys; 6] = [
    KindKeys {
        kind: ControllerKind::Ngpc,
        keys: &["kind", "label", "order", "horizon_s", "disturbance_n"],
        start: None,
        no_anti_windup: Some("has no integral"),
    },
    KindKeys {
        kind: ControllerKind::NgpcObserver,
        keys: &["kind", "label", "order", "horizon_s", "p0", "start"],
        start: Some(Start::Bumpless),
        no_anti_windup: Some("is driven by the applied u and needs none"),
    },
    KindKeys {
        kind: ControllerKind::NgpcIntegral,
        keys: INTEGRAL_FORM_KEYS,
        start: Some(Start::Paper),
        no_anti_windup: None,
    },
    KindKeys {
        kind: ControllerKind::PiPredictive,
        keys: INTEGRAL_FORM_KEYS,
        start: Some(Start::Paper),
        no_anti_windup: None,
    },
    KindKeys {
        kind: ControllerKind::PidPredictive,
        keys: INTEGRAL_FORM_KEYS,
        start: Some(Start::Paper),
        no_anti_windup: None,
    },
    KindKeys {
        kind: ControllerKind::Pid,
        keys: &[
            "kind",
            "label",
            "order",
            "horizon_s",
            "p0",
            "kp",
            "ki",
            "kd",
            "anti_windup",
            "tracking_time_s",
        ],
        start: None,
        no_anti_windup: None,
    },
];

impl KindKeys {
    /// The control order r when a table gives none.
    pub const DEFAULT_ORDER: usize = 3;
    /// The predictive time T in s when a table gives none.
    pub const DEFAULT_HORIZON_S: f64 = 1.0;
    /// The observer constant p0 when a table gives none.
    pub const DEFAULT_P0: f64 = 20.0;

    /// Every kind's row, in [`ControllerKind::ALL`] order.
    pub fn all() -> &'static [KindKeys] {
        &KIND_KEYS
    }

    /// The row of `kind`.
    pub fn of(kind: ControllerKind) -> &'static KindKeys {
        KIND_KEYS
            .iter()
            .find(|k| k.kind == kind)
            .expect("a row per controller kind")
    }

    /// Whether a table of this kind may have `key`.
    pub fn takes(&self, key: &str) -> bool {
        self.keys.contains(&key)
    }

    /// The tuning of a table of this kind that gives none of its own keys.
    pub fn default_tuning(&self) -> Tuning {
        Tuning {
            disturbance_n: 0.0,
            p0: Self::DEFAULT_P0,
            start: self.start.unwrap_or_default(),
            gains: None,
        }
    }
}

impl ControllerSpec {
    /// A controller of `kind` with the scenario file's defaults ([`KindKeys`]).
    pub fn with_defaults(kind: ControllerKind) -> Self {
        Self {
            label: kind.name().to_owned(),
            order: KindKeys::DEFAULT_ORDER,
            horizon_s: KindKeys::DEFAULT_HORIZON_S,
            law: Law::new(kind, KindKeys::of(kind).default_tuning()),
            anti_windup: super::AntiWindup::None,
        }
    }

    /// The kind.
    pub fn kind(&self) -> ControllerKind {
        self.law.kind()
    }
}

/// Why a scenario's controller could not be built: its gains, or the law with them.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The gains could not be designed.
    #[error(transparent)]
    Gains(#[from] GainError),
    /// The law refused the model or its tuning (boxed: the core crate's errors carry the
    /// gains by value).
    #[error(transparent)]
    Control(Box<ControlError>),
}

impl From<ControlError> for BuildError {
    fn from(e: ControlError) -> Self {
        BuildError::Control(Box::new(e))
    }
}

/// Builds a controller for the nominal model of whatever family `nominal` is.
pub fn build_controller(
    spec: &ControllerSpec,
    nominal: &ModelSpec,
) -> Result<Box<dyn Controller>, BuildError> {
    struct Build<'a>(&'a ControllerSpec);
    impl ModelVisitor for Build<'_> {
        type Output = Result<Box<dyn Controller>, BuildError>;
        fn visit<M: ModelFamily>(self, model: M) -> Self::Output {
            build_for(self.0, model)
        }
        fn visit_formula(self, model: std::sync::Arc<FormulaModel>) -> Self::Output {
            build_law(self.0, (*model).clone(), "formula")
        }
    }
    let ctrl = nominal.visit(Build(spec))?;
    Ok(match spec.anti_windup {
        super::AntiWindup::None => ctrl,
        mode => Box::new(super::WithAntiWindup::new(ctrl, mode)),
    })
}

/// Builds a controller for a nominal model of family `M` (statically typed, so the law's calls
/// into the model are inlined).
pub fn build_for<M: ModelFamily>(
    spec: &ControllerSpec,
    model: M,
) -> Result<Box<dyn Controller>, BuildError> {
    build_law(spec, model, M::KIND)
}

/// [`build_for`] for any model the laws can use, named `model_kind` in messages.
fn build_law<M: SliderDynamics + Clone + 'static>(
    spec: &ControllerSpec,
    model: M,
    model_kind: &'static str,
) -> Result<Box<dyn Controller>, BuildError> {
    let kind = spec.kind();
    let gains = || Gains::new(model.relative_degree(), spec.order, spec.horizon_s);
    let duffing = |model: &M| -> Result<DuffingModel, BuildError> {
        (model as &dyn Any)
            .downcast_ref::<DuffingModel>()
            .copied()
            .ok_or_else(|| {
                ControlError::ModelKind {
                    kind,
                    needs: DuffingModel::KIND,
                    got: model_kind,
                }
                .into()
            })
    };
    Ok(match spec.law {
        Law::Ngpc { disturbance_n } => Box::new(Ngpc::new(
            model.clone(),
            gains()?,
            DisturbanceMode::Known { b_n: disturbance_n },
        )?),
        Law::NgpcObserver(Estimate { p0, start }) => Box::new(Ngpc::new(
            model.clone(),
            gains()?,
            DisturbanceMode::Observer { p0, start },
        )?),
        Law::NgpcIntegral(Estimate { p0, start }) => Box::new(Ngpc::new(
            model.clone(),
            gains()?,
            DisturbanceMode::Integral { p0, start },
        )?),
        Law::PiPredictive(Estimate { p0, start }) => {
            if model.relative_degree() != 1 {
                return Err(ControlError::RelativeDegree {
                    kind,
                    needed: 1,
                    got: model.relative_degree(),
                }
                .into());
            }
            Box::new(PiPredictive::new(model.clone(), &gains()?, p0, start)?)
        }
        Law::PidPredictive(Estimate { p0, start }) => {
            if model.relative_degree() != 2 {
                return Err(ControlError::RelativeDegree {
                    kind,
                    needed: 2,
                    got: model.relative_degree(),
                }
                .into());
            }
            // The Duffing family keeps its closed form (eq. 43's terms, a second formulation of
            // the generic law, which equals it to rounding: tests/it/pid_predictive.rs).
            match (&model as &dyn Any).downcast_ref::<DuffingModel>() {
                Some(d) => Box::new(DuffingPidPredictive::new(d, &gains()?, p0, start)?),
                None => Box::new(PidPredictive::new(model.clone(), &gains()?, p0, start)?),
            }
        }
        Law::Pid { p0, gains: given } => {
            // e = y_d − x and ė = ẏ_d − ẋ from the measured position and velocity: a position
            // output of relative degree ≥ 2.
            if model.output() != SliderOutput::Position || model.relative_degree() < 2 {
                return Err(ControlError::RelativeDegree {
                    kind,
                    needed: 2,
                    got: model.relative_degree(),
                }
                .into());
            }
            let g = match given {
                Some(g) => g,
                None => PidGains::pole_matched(duffing(&model)?.params(), &gains()?, p0)?,
            };
            Box::new(LinearPid::new(g)?)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spec_serialises_flat_with_its_kind_and_tuning() {
        let spec = ControllerSpec::with_defaults(ControllerKind::NgpcObserver);
        let v = serde_json::to_value(&spec).unwrap();
        assert_eq!(v["kind"], "ngpc-observer");
        assert_eq!(v["p0"], 20.0);
        assert_eq!(v["start"], "bumpless");
        assert_eq!(v["order"], 3);
    }

    #[test]
    fn one_row_per_kind_in_order() {
        let kinds: Vec<ControllerKind> = KindKeys::all().iter().map(|r| r.kind).collect();
        assert_eq!(kinds, ControllerKind::ALL);
    }

    #[test]
    fn rows_agree_with_the_kinds() {
        for row in KindKeys::all() {
            let k = row.kind;
            assert_eq!(
                row.keys[..4],
                ["kind", "label", "order", "horizon_s"],
                "{k}"
            );
            assert_eq!(row.start.is_some(), row.takes("start"), "{k}");
            assert_eq!(row.start.is_some(), k.has_estimate(), "{k}");
            assert_eq!(
                row.no_anti_windup.is_none(),
                row.takes("anti_windup"),
                "{k}"
            );
            assert_eq!(row.no_anti_windup.is_none(), k.is_integral_form(), "{k}");
            assert_eq!(
                row.takes("anti_windup"),
                row.takes("tracking_time_s"),
                "{k}"
            );
            assert_eq!(row.takes("kp"), row.takes("ki"), "{k}");
            assert_eq!(row.takes("kp"), row.takes("kd"), "{k}");
            assert_eq!(
                row.takes("p0"),
                Law::new(k, row.default_tuning()).p0().is_some(),
                "{k}"
            );
            assert_eq!(Law::new(k, row.default_tuning()).kind(), k);
        }
    }
}
