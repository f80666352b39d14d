//! What the loop sees of a plant: the [`Plant`] trait (and its continuous form), its true
//! state (which a sensor turns into what the controller sees) and the truths only recordings
//! and tests see.

use super::actuator::Actuator;
use ngpc_core::model::{MAX_STATE, SliderOutput};

/// A state in the model's layout: the plant's true state ([`Plant::measure`]), or what a sensor
/// makes of it for the controller. For every slider model `x[0]` is the joint position in m,
/// `x[1]` the joint velocity in m/s, then the actuator's states (e.g. a lag's force in N).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StateVector {
    state: [f64; MAX_STATE],
    dim: usize,
}

impl StateVector {
    /// The state vector `state` (at most [`MAX_STATE`] entries).
    pub fn new(state: &[f64]) -> Self {
        let mut s = [0.0; MAX_STATE];
        s[..state.len()].copy_from_slice(state);
        Self {
            state: s,
            dim: state.len(),
        }
    }

    /// The state, in the model's layout.
    #[inline]
    pub fn state(&self) -> &[f64] {
        &self.state[..self.dim]
    }

    /// The state, writable (noise, sensors).
    #[inline]
    pub fn state_mut(&mut self) -> &mut [f64] {
        &mut self.state[..self.dim]
    }

    /// The joint position in m (`x[0]`).
    #[inline]
    pub fn position_m(&self) -> f64 {
        self.state[0]
    }

    /// The joint velocity in m/s (`x[1]`).
    #[inline]
    pub fn velocity_m_s(&self) -> f64 {
        self.state[1]
    }

    /// The first entry that is not finite, by index.
    pub fn first_non_finite(&self) -> Option<usize> {
        self.state().iter().position(|v| !v.is_finite())
    }
}

/// What only recordings and tests see: the truths of the last physics step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Truth {
    /// Actuator force on the carriage, in N (after the effort limit, and after the lag where
    /// the actuator has one).
    pub actuator_force_n: f64,
    /// Friction force on the slider along the joint axis, in N.
    pub friction_force_n: f64,
    /// Contact normal force on the slider, in N (NaN where the plant has no contact).
    pub normal_force_n: f64,
    /// The external load profile's force on the carriage along the axis, in N (0 without one).
    pub load_force_n: f64,
    /// The true lumped disturbance against the nominal model: the b of
    /// `y^{(ρ)} = L_f^ρ h(x) + G1·u + G2·b` for the true `y^{(ρ)}` (for the Duffing slider
    /// `b = m_nom·a − kt·u + c_nom·ẋ + f1_nom·x + f3_nom·x³`): all that the nominal model does not
    /// explain, which is what an observer estimates.
    pub lumped_disturbance_n: f64,
}

/// Which plant.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum PlantKind {
    /// The rapier engine plant.
    Engine,
    /// The RK4 model plant.
    Model,
}

impl PlantKind {
    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            PlantKind::Engine => "engine",
            PlantKind::Model => "model",
        }
    }
}

impl std::fmt::Display for PlantKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A fixed-step plant driven by a held control signal.
///
/// Per physics step the loop calls [`Plant::step`]; per control tick it reads
/// [`Plant::measure`] and sets the command with [`Plant::command`], which returns the u the
/// actuator really applies (after the effort limit).
pub trait Plant {
    /// Which plant this is.
    fn kind(&self) -> PlantKind;
    /// The fixed physics step in s.
    fn step_s(&self) -> f64;
    /// Simulated time in s.
    fn time_s(&self) -> f64;
    /// The true state, in the model's layout (a sensor, if any, turns it into what the
    /// controller sees).
    fn measure(&self) -> StateVector;
    /// Holds the control signal `u` from now on; returns the applied u (after saturation).
    fn command(&mut self, u: f64) -> f64;
    /// Advances one physics step.
    fn step(&mut self);
    /// The truths of the last physics step.
    fn truth(&self) -> Truth;
    /// Which state of its model is the output.
    fn output(&self) -> SliderOutput;
    /// Which state of its model is an actuator force (a lag), if any.
    fn force_state(&self) -> Option<usize>;
    /// Whether an external load profile acts on it.
    fn has_load(&self) -> bool {
        false
    }
    /// Whether it is a carriage on a rail (whose actuator and friction forces are logged): the
    /// engine and the families' model plant are; a formula model's plant without `slider` is
    /// not.
    fn carriage(&self) -> bool {
        true
    }
    /// What is wrong with the plant's state, if something is that a finite state does not show
    /// (the engine's carriage far outside its joint limits: the simulation exploded).
    fn fault(&self) -> Option<String> {
        None
    }
    /// The plant as one that can integrate a controller's state with its own (the continuous
    /// loop of the paper's simulations), if it can.
    fn continuous(&mut self) -> Option<&mut dyn ContinuousPlant> {
        None
    }
    /// The name of state `i` in messages: a formula model's own, else the slider's.
    fn state_name(&self, i: usize) -> String {
        match i {
            0 => "the position".into(),
            1 => "the velocity".into(),
            2 => "the actuator force".into(),
            i => format!("state {}", i + 1),
        }
    }
}

/// What drives a plant within a step in the continuous loop: the control law evaluated at the
/// integrator's stages.
pub trait Drive {
    /// `(actuator command in N after the limit, applied u, dξ/dt)` at time `t`, plant state
    /// `x` and controller state `xi`.
    fn eval(&mut self, t: f64, x: &[f64], xi: f64) -> (f64, f64, f64);
    /// Whether ξ moves at all (a held command has no ξ to integrate).
    fn moves_state(&self) -> bool {
        true
    }
}

/// A plant that integrates the controller's state ξ together with its own.
pub trait ContinuousPlant: Plant {
    /// The actuator (the law's u is limited by it inside the stages).
    fn actuator(&self) -> Actuator;
    /// The velocity limit in m/s (no actuator force beyond it; infinite for none).
    fn velocity_limit_m_s(&self) -> f64;
    /// ξ now.
    fn controller_state(&self) -> f64;
    /// Sets ξ (at start-up).
    fn set_controller_state(&mut self, xi: f64);
    /// Advances one physics step under `drive`.
    fn step_driven(&mut self, drive: &mut dyn Drive);
}
