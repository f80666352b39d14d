//! What an engine slider is built from: the URDF slider, the true and nominal models, the step,
//! the solver settings and the construction.

use crate::plant::load::LoadProfile;
use crate::plant::stiff_guard::StiffGuard;
use crate::plant::urdf::SliderSpec;
use ngpc_core::model::{DuffingModel, DuffingParams, MAX_STATE, ModelSpec};

/// Standard gravity in m/s².
pub const GRAVITY_M_S2: f64 = 9.81;

/// Default number of solver iterations (rapier's substeps). One: the spring, damping and
/// actuator forces are computed once per step from the measured state and held over the
/// substeps, and holding them over several substeps pumps energy into the oscillation (the
/// docs/urdf-and-engine.md's table); with one the step is symplectic Euler.
pub const DEFAULT_SOLVER_ITERATIONS: usize = 1;

/// Configuration of an [`EnginePlant`](super::EnginePlant).
#[derive(Clone, Debug, PartialEq)]
pub struct EngineConfig {
    /// The validated URDF slider (its mass is the carriage's; keep it equal to the model's).
    pub spec: SliderSpec,
    /// The plant's true model: the engine integrates its mechanics (inertia, contact, limits);
    /// the testbed adds its spring, damping and actuator (with the actuator's own states, e.g. a
    /// lag) as forces each step.
    pub model: ModelSpec,
    /// Coulomb friction level b0 in N (sets μ = b0/(m·g)); 0 for a frictionless contact.
    pub coulomb_n: f64,
    /// The nominal model against which the true lumped disturbance is reported.
    pub nominal: ModelSpec,
    /// Physics step in s.
    pub step_s: f64,
    /// Solver iterations per step (rapier's substeps).
    pub solver_iterations: usize,
    /// Further solver settings.
    pub solver: SolverSettings,
    /// Initial joint position in m.
    pub initial_position_m: f64,
    /// Initial joint velocity in m/s.
    pub initial_velocity_m_s: f64,
    /// The actuator's own states at t = 0 (a lag's force, N), in the model's layout: entries
    /// 2.. are used, 0 and 1 are the position and velocity above; zeros by default.
    pub initial_actuator_state: [f64; MAX_STATE],
    /// How the slide is built in rapier.
    pub construction: Construction,
    /// An external load profile along the axis, sampled at each step's start (none by default).
    pub load: LoadProfile,
    /// The run-time stiff-step guard: the first step that ends beyond its travel is a fault
    /// (none by default; a scenario's plant has one, `Scenario::stiff_guard`).
    pub stiff_guard: Option<StiffGuard>,
}

/// How the slider is built in rapier (both give the same contact physics within the accuracy
/// bars of `tests/it/engine_open_loop.rs`; docs/urdf-and-engine.md's engine table compares them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Construction {
    /// The carriage's rotations locked on the body, gyroscopic forces and CCD off, no
    /// stabilisation passes, and no joint: the travel limits are end stops (frictionless walls
    /// across the axis at the rail's ends), the lateral axis is free (nothing pushes across it;
    /// a carriage more than 1 mm off its axis is a fault).
    #[default]
    BodyLocked,
    /// The first construction: a generic joint locks the lateral axis and every rotation, three
    /// stabilisation passes hold a stuck carriage. Kept for one release for comparison.
    JointLocked,
}

impl EngineConfig {
    /// A Duffing slider from a slider description: mass and damping from the URDF, the
    /// spring, friction and kt from its `<ngpc_testbed>` element (f1 = f3 = b0 = 0 and kt = 1
    /// where it is silent), reported against the paper's nominal model.
    pub fn from_spec(spec: SliderSpec, step_s: f64) -> Self {
        let ext = spec.extension;
        let params = DuffingParams {
            mass_kg: spec.mass_kg,
            damping_ns_m: spec.damping_ns_m,
            f1_n_m: ext.f1_n_m.unwrap_or(0.0),
            f3_n_m3: ext.f3_n_m3.unwrap_or(0.0),
            kt_n_per_u: ext.kt_n_per_u.unwrap_or(1.0),
        };
        Self {
            model: ModelSpec::Duffing(DuffingModel::new(params).expect("a validated URDF")),
            coulomb_n: ext.coulomb_n.unwrap_or(0.0),
            nominal: ModelSpec::default(),
            step_s,
            solver_iterations: DEFAULT_SOLVER_ITERATIONS,
            solver: SolverSettings::default(),
            initial_position_m: 0.0,
            initial_velocity_m_s: 0.0,
            initial_actuator_state: [0.0; MAX_STATE],
            construction: Construction::default(),
            load: Default::default(),
            stiff_guard: None,
            spec,
        }
    }

    /// The same plant with its Duffing parameters changed by `change` (a Duffing slider only;
    /// a stiff-step guard is rebuilt for the new spring).
    pub fn with_duffing(mut self, change: impl FnOnce(&mut DuffingParams)) -> Self {
        let mut p = self
            .duffing_params()
            .expect("with_duffing needs a Duffing slider");
        change(&mut p);
        self.model = ModelSpec::Duffing(DuffingModel::new(p).expect("valid Duffing parameters"));
        self.stiff_guard = self.stiff_guard.and_then(|g| {
            StiffGuard::new(
                g.integrator,
                p.mass_kg,
                p.damping_ns_m,
                [p.f1_n_m, p.f3_n_m3],
                g.step_s,
                g.x_reach_m,
            )
        });
        self
    }

    /// The Duffing parameters this plant realises, if its model is a Duffing slider.
    pub fn duffing_params(&self) -> Option<DuffingParams> {
        match &self.model {
            ModelSpec::Duffing(m) => Some(*m.params()),
            _ => None,
        }
    }
}

/// Solver settings beyond the iteration count (rapier's defaults unless changed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    /// PGS iterations inside each solver iteration.
    pub pgs_iterations: usize,
    /// Stabilisation iterations inside each solver iteration.
    pub stabilization_iterations: usize,
    /// Natural frequency of contacts with the fixed rail, Hz.
    pub static_contact_hz: f64,
    /// Damping ratio of contacts with the fixed rail.
    pub static_contact_damping: f64,
    /// Warm-start the joint constraints.
    pub warmstart_joints: bool,
    /// Let rapier reuse a contact pair's points while the pair has moved little.
    pub contact_recycling: bool,
    /// How little: the relative drift below which a pair is reused, in m.
    pub contact_recycle_distance_m: f64,
    /// Let rapier merge manifolds of one normal into clusters.
    pub contact_clustering: bool,
    /// Use rapier's per-point Coulomb friction model instead of the simplified one.
    pub coulomb_friction_model: bool,
    /// Solve friction in the biased (position-correcting) pass too, not only in the relax pass.
    pub friction_in_bias_pass: bool,
}

impl Default for SolverSettings {
    /// The testbed's defaults, chosen by measurement (docs/urdf-and-engine.md, "Engine solver settings"); they
    /// depart from rapier's in these:
    /// - contact recycling off: a recycled sliding contact keeps its stale friction after the
    ///   carriage stops (in a coast-down it went on pushing at −b0 and drove the carriage
    ///   backwards, or let it drift with no friction at all);
    /// - 3 stabilisation iterations (rapier: 1) and 1 PGS iteration: a push below the
    ///   Coulomb level then holds the carriage to |v| ≤ 1e-8 m/s after a 10 ms onset
    ///   (0.4 µm of pre-sliding slip), where rapier's 1 gives 6e-5 m/s of steady creep;
    /// - a contact damping ratio of 1 (rapier: 10), which keeps the normal force at m·g
    ///   instead of ringing by ~10 %.
    fn default() -> Self {
        Self {
            pgs_iterations: 1,
            stabilization_iterations: 3,
            static_contact_hz: 60.0,
            static_contact_damping: 1.0,
            warmstart_joints: false,
            contact_recycling: false,
            contact_recycle_distance_m: 0.05,
            contact_clustering: true,
            coulomb_friction_model: false,
            friction_in_bias_pass: false,
        }
    }
}
