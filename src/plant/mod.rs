//! Plants the controllers drive: the model plant (RK4 over the Duffing equation) and the engine
//! plant (a URDF slider in rapier), behind one [`Plant`] trait.

pub mod engine;
pub(crate) mod model_plant;

pub use engine::{EngineConfig, EnginePlant};
pub use model_plant::{ModelPlant, ModelPlantConfig};

/// What a controller may see: the slider's joint position and velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Measurement {
    /// Joint position in m (0 at the joint origin).
    pub position_m: f64,
    /// Joint velocity in m/s.
    pub velocity_m_s: f64,
}

impl Measurement {
    /// As the state vector `[position, velocity]` of the Duffing model.
    pub fn state(&self) -> [f64; 2] {
        [self.position_m, self.velocity_m_s]
    }
}

/// What only recordings and tests see: the truths of the last physics step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Truth {
    /// Actuator force applied, in N (after the effort clamp).
    pub actuator_force_n: f64,
    /// Friction force on the slider along the joint axis, in N.
    pub friction_force_n: f64,
    /// Contact normal force on the slider, in N (NaN where the plant has no contact).
    pub normal_force_n: f64,
    /// The true lumped disturbance `b = m_nom·a − kt·u + c_nom·ẋ + f1_nom·x + f3_nom·x³`: all
    /// that the nominal model does not explain, which is what an observer estimates.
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
    /// The measurement a controller may use.
    fn measure(&self) -> Measurement;
    /// Holds the control signal `u` from now on; returns the applied u (after saturation).
    fn command(&mut self, u: f64) -> f64;
    /// Advances one physics step.
    fn step(&mut self);
    /// The truths of the last physics step.
    fn truth(&self) -> Truth;
}
