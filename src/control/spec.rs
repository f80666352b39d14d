//! A controller as a scenario names it — a label, the NGPC gains' control order and predictive
//! time, and its kind's own tuning — and [`build_controller`], which builds it for the nominal
//! model of whatever family the scenario names.

use std::any::Any;

use super::{
    ControlError, Controller, ControllerKind, DisturbanceMode, GainError, Gains, LinearPid, Ngpc,
    PiPredictive, PidGains, PidPredictive, Start,
};
use crate::model::{DuffingModel, ModelFamily, ModelSpec, ModelVisitor, SliderOutput};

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

/// A controller kind with the tuning only it has (`kind = "..."` in a scenario).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Law {
    /// NGPC (eqs. 3/9) with a known disturbance.
    Ngpc {
        /// The disturbance it assumes, in N (0 by default).
        disturbance_n: f64,
    },
    /// NGPC with the nonlinear disturbance observer (eqs. 20, 21, 23).
    NgpcObserver {
        /// Observer constant p0 of eq. (25) (default 20; rate p0·G2).
        p0: f64,
        /// Start rule (default bumpless).
        start: Start,
    },
    /// NGPC with integral action (eq. 32), any relative degree.
    NgpcIntegral {
        /// Observer constant p0 of eq. (25) (default 20).
        p0: f64,
        /// Start rule (default paper: the integrator at 0, as printed).
        start: Start,
    },
    /// The nonlinear PI predictive controller (eq. 40), relative degree 1.
    PiPredictive {
        /// Observer constant p0 of eq. (25) (default 20).
        p0: f64,
        /// Start rule (default paper).
        start: Start,
    },
    /// The nonlinear PID predictive controller (eq. 41 with ERRATA E3, E4), the Duffing slider.
    PidPredictive {
        /// Observer constant p0 of eq. (25) (default 20).
        p0: f64,
        /// Start rule (default paper).
        start: Start,
    },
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
            Law::NgpcObserver { .. } => ControllerKind::NgpcObserver,
            Law::NgpcIntegral { .. } => ControllerKind::NgpcIntegral,
            Law::PiPredictive { .. } => ControllerKind::PiPredictive,
            Law::PidPredictive { .. } => ControllerKind::PidPredictive,
            Law::Pid { .. } => ControllerKind::Pid,
        }
    }

    /// The observer constant p0, for the kinds that have one.
    pub fn p0(&self) -> Option<f64> {
        match *self {
            Law::Ngpc { .. } => None,
            Law::NgpcObserver { p0, .. }
            | Law::NgpcIntegral { p0, .. }
            | Law::PiPredictive { p0, .. }
            | Law::PidPredictive { p0, .. }
            | Law::Pid { p0, .. } => Some(p0),
        }
    }
}

/// The keys a `[[controller]]` table of `kind` may have.
pub fn scenario_keys(kind: ControllerKind) -> &'static [&'static str] {
    match kind {
        ControllerKind::Ngpc => &["kind", "label", "order", "horizon_s", "disturbance_n"],
        ControllerKind::NgpcObserver => &["kind", "label", "order", "horizon_s", "p0", "start"],
        ControllerKind::NgpcIntegral
        | ControllerKind::PiPredictive
        | ControllerKind::PidPredictive => &[
            "kind",
            "label",
            "order",
            "horizon_s",
            "p0",
            "start",
            "anti_windup",
            "tracking_time_s",
        ],
        ControllerKind::Pid => &[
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
    }
}

impl ControllerSpec {
    /// A controller of `kind` with the scenario file's defaults: r = 3, T = 1 s, p0 = 20, the
    /// observer started bumpless and the integral forms with their integrator at zero (as the
    /// printed laws (32), (40), (41)), no assumed disturbance, pole-matched PID gains.
    pub fn with_defaults(kind: ControllerKind) -> Self {
        let p0 = 20.0;
        let law = match kind {
            ControllerKind::Ngpc => Law::Ngpc { disturbance_n: 0.0 },
            ControllerKind::NgpcObserver => Law::NgpcObserver {
                p0,
                start: Start::Bumpless,
            },
            ControllerKind::NgpcIntegral => Law::NgpcIntegral {
                p0,
                start: Start::Paper,
            },
            ControllerKind::PiPredictive => Law::PiPredictive {
                p0,
                start: Start::Paper,
            },
            ControllerKind::PidPredictive => Law::PidPredictive {
                p0,
                start: Start::Paper,
            },
            ControllerKind::Pid => Law::Pid { p0, gains: None },
        };
        Self {
            label: kind.name().to_owned(),
            order: 3,
            horizon_s: 1.0,
            law,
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
                    got: M::KIND,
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
        Law::NgpcObserver { p0, start } => Box::new(Ngpc::new(
            model.clone(),
            gains()?,
            DisturbanceMode::Observer { p0, start },
        )?),
        Law::NgpcIntegral { p0, start } => Box::new(Ngpc::new(
            model.clone(),
            gains()?,
            DisturbanceMode::Integral { p0, start },
        )?),
        Law::PiPredictive { p0, start } => {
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
        Law::PidPredictive { p0, start } => {
            let d = duffing(&model)?;
            Box::new(PidPredictive::new(&d, &gains()?, p0, start)?)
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
