//! Plants the controllers drive — the model plant (RK4 over a model family's true dynamics)
//! and the engine plant (a URDF slider in rapier) — behind one [`Plant`] trait, with the one
//! [`Actuator`] both use, and the URDF loading that describes the engine's slider.

mod actuator;
pub mod arm;
pub mod arm_engine;
pub mod engine;
mod formula_plant;
mod interface;
pub mod load;
pub(crate) mod model_plant;
pub(crate) mod rk4;
pub mod stiff_guard;
pub mod urdf;

pub use actuator::Actuator;
pub use arm::{ArmJoint, ArmPlant, ArmSpec, ArmState, ArmVisual};
pub use arm_engine::{ArmEngine, ArmEngineConfig};
pub use engine::{BatchSlider, Construction, EngineBatch, EngineConfig, EnginePlant};
pub use formula_plant::{FormulaPlant, FormulaPlantConfig};
pub use interface::{ContinuousPlant, Drive, Plant, PlantKind, StateVector, Truth};
pub use load::{Load, LoadProfile};
pub use model_plant::{ModelPlant, ModelPlantConfig};
pub use stiff_guard::StiffGuard;
