//! What a study runs: a slider (or formula) scenario, or an arm's (`[model] kind =
//! "rigid-chain"`). `ngpc check` and `ngpc sweep` take either; each asks the scenario's text
//! which reader it needs, so a variant or an override reads as the file would.

use std::path::{Path, PathBuf};

use ngpc_scenario::arm::ArmScenario;
use ngpc_scenario::{Overridden, Scenario, ScenarioError};
use ngpc_sim::plant::PlantKind;

/// A validated scenario of either reader.
#[derive(Clone, Debug)]
pub enum Subject {
    /// A slider or formula scenario.
    Slider(Box<Scenario>),
    /// An arm scenario.
    Arm(Box<ArmScenario>),
}

impl Subject {
    /// The scenario in `text` (named by `path`, whose folder its URDFs resolve from), read by
    /// the reader its `[model] kind` asks for.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        Ok(if ngpc_scenario::arm::is_arm(text) {
            Self::Arm(Box::new(ArmScenario::parse(text, path)?))
        } else {
            Self::Slider(Box::new(Scenario::parse(text, path)?))
        })
    }

    /// The scenario of `o` (a file with its `--set` overrides) and the hash of what makes its
    /// runs ([`Overridden::content_hash`]).
    pub fn overridden(o: &Overridden) -> Result<(Self, u64), ScenarioError> {
        Ok(if o.is_arm() {
            let sc = o.arm_scenario()?;
            let h = o.arm_content_hash(&sc);
            (Self::Arm(Box::new(sc)), h)
        } else {
            let sc = o.scenario()?;
            let h = o.content_hash(&sc);
            (Self::Slider(Box::new(sc)), h)
        })
    }

    /// Its name.
    pub fn name(&self) -> &str {
        match self {
            Self::Slider(sc) => &sc.name,
            Self::Arm(sc) => &sc.name,
        }
    }

    /// The URDF files its runs read (the plant's first).
    pub fn urdfs(&self) -> Vec<&Path> {
        match self {
            Self::Slider(sc) => vec![sc.slider.source.as_path()],
            Self::Arm(sc) => sc.urdfs.iter().map(PathBuf::as_path).collect(),
        }
    }

    /// The rows a run of each controller on each of `plants` gives a sweep: one per
    /// (plant, controller), and for an arm one per joint of each.
    pub fn rows_per_variant(&self, plants: &[PlantKind]) -> usize {
        match self {
            Self::Slider(sc) => plants.len() * sc.controllers.len(),
            Self::Arm(sc) => plants.len() * sc.controllers.len() * sc.spec.dof(),
        }
    }
}
