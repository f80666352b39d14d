//! The plants and the sensor a scenario builds: the engine plant's and the model plant's
//! configurations, from the scenario's URDF, true model, friction, loads and start.

use ngpc_core::model::SliderDynamics;
use ngpc_sim::plant::{EngineConfig, EnginePlant, ModelPlantConfig, PlantKind};
use ngpc_sim::sensor::Sensor;

use crate::Scenario;

impl Scenario {
    /// The sensor of this scenario (`None` for an ideal one: the controller sees the truth).
    pub fn sensor(&self) -> Option<Sensor> {
        if self.sensor_spec.is_ideal() {
            None
        } else {
            Sensor::new(self.sensor_spec, self.period_s(), self.seed)
        }
    }

    /// The engine plant of this scenario (its true model; the URDF's geometry and limits).
    ///
    /// # Panics
    /// Where the carriage does not rest on the rail ([`Scenario::try_engine_plant`] says why).
    pub fn engine_plant(&self) -> EnginePlant {
        self.try_engine_plant().unwrap_or_else(|e| panic!("{e}"))
    }

    /// The engine plant, or why it cannot be built (the carriage does not rest on the rail).
    pub fn try_engine_plant(&self) -> Result<EnginePlant, String> {
        EnginePlant::try_new(self.engine_config())
    }

    /// The engine plant's configuration of this scenario.
    pub fn engine_config(&self) -> EngineConfig {
        let mut cfg = EngineConfig::from_spec(self.slider.clone(), self.step_s);
        cfg.model = self.true_model.clone();
        cfg.coulomb_n = self.coulomb_n;
        cfg.nominal = self.nominal.clone();
        cfg.solver_iterations = self.solver_iterations;
        cfg.solver = self.solver;
        cfg.initial_position_m = self.initial_position_m;
        cfg.construction = self.construction;
        cfg.load = self.load.clone();
        cfg.stiff_guard = self.stiff_guard(PlantKind::Engine);
        cfg
    }

    /// The model plant's configuration for `model` (the scenario's true model, statically
    /// typed; same friction, effort limit and start as the engine).
    pub fn model_plant_config<M: SliderDynamics>(&self, model: M) -> ModelPlantConfig<M> {
        let mut cfg = ModelPlantConfig::for_model(model, self.step_s);
        cfg.nominal = self.nominal.clone();
        cfg.coulomb_n = self.coulomb_n;
        cfg.effort_limit_n = self.slider.effort_limit_n;
        cfg.initial_state = self.initial_state();
        cfg.limits_m = [self.slider.lower_m, self.slider.upper_m];
        cfg.velocity_limit_m_s = self.slider.velocity_limit_m_s;
        cfg.load = self.load.clone();
        cfg.stiff_guard = self.stiff_guard(PlantKind::Model);
        // Gravity along the axis (a vertical or inclined slide) is a constant load.
        cfg.gravity_n = cfg.model.mass_kg()
            * self
                .slider
                .gravity_along_axis_m_s2(ngpc_sim::plant::engine::GRAVITY_M_S2);
        cfg
    }
}
