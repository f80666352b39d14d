//! Which plants a command runs on: those asked for, each once, or the command's default.

use std::path::Path;

use ngpc_scenario::Scenario;
use ngpc_sim::plant::PlantKind;

use crate::Failure;

/// A plant by its name, `"engine"` or `"model"`; `what` names the argument in the refusal.
pub fn named(name: &str, what: &str) -> Result<PlantKind, Failure> {
    match name {
        "engine" => Ok(PlantKind::Engine),
        "model" => Ok(PlantKind::Model),
        _ => Err(Failure::bad_input(format!(
            "{what} {name:?}: a plant is \"engine\" or \"model\""
        ))),
    }
}

/// The plants asked for, each once, in the order first given (`--plant model --plant model`
/// runs once).
pub fn once(asked: impl IntoIterator<Item = PlantKind>) -> Vec<PlantKind> {
    let mut v: Vec<PlantKind> = Vec::new();
    for p in asked {
        if !v.contains(&p) {
            v.push(p);
        }
    }
    v
}

/// `run`: those asked for, else the scenario's first plant (the engine; the model plant for a
/// formula model without a slider, which runs on it only).
pub fn for_run(sc: &Scenario, asked: &[PlantKind]) -> Vec<PlantKind> {
    if asked.is_empty() {
        sc.plants()[..1].to_vec()
    } else {
        once(asked.iter().copied())
    }
}

/// `compare`: every plant the scenario's model runs on.
pub fn for_compare(sc: &Scenario) -> Vec<PlantKind> {
    sc.plants()
}

/// `analyze`: none where only the linearisation is asked for (`measured` false), else those
/// asked for, else every plant the scenario's model runs on.
pub fn for_analyze(sc: &Scenario, asked: &[PlantKind], measured: bool) -> Vec<PlantKind> {
    if !measured {
        Vec::new()
    } else if asked.is_empty() {
        sc.plants()
    } else {
        once(asked.iter().copied())
    }
}

/// `sweep`: those asked for, else the scenario file's first plant as [`for_run`] has it (read
/// from the file: a sweep's variants are made from its text).
pub fn for_sweep(scenario: &Path, asked: &[PlantKind]) -> Vec<PlantKind> {
    if asked.is_empty() {
        ngpc_study::sweep::default_plants(scenario)
    } else {
        once(asked.iter().copied())
    }
}

/// `tune --scenario`: those asked for, each one the scenario's model runs on, else all of them.
pub fn for_tune(
    sc: &Scenario,
    asked: &[PlantKind],
    file: &Path,
) -> Result<Vec<PlantKind>, Failure> {
    let plants = for_analyze(sc, asked, true);
    if let Some(p) = plants.iter().find(|p| !sc.plants().contains(p)) {
        return Err(Failure::bad_input(format!(
            "--plant {}: {} runs on the model plant only (its model has no slider)",
            p.name(),
            file.display()
        )));
    }
    Ok(plants)
}
