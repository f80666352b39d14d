//! The integration tests, in one binary: each module is one behaviour, `common` holds the
//! shared helpers. One binary links rapier and rerun once (twenty binaries linked them twenty
//! times, for tests that themselves run in seconds).

mod ad_lie;
mod analyze_linear;
mod analyze_measure;
mod analyze_promise;
mod arms;
mod bad_controller_input;
mod bode_plot;
mod bounded_input;
mod check_baselines;
mod cli;
mod common;
mod connect;
mod core_loop;
mod docs;
mod engine_batch;
mod engine_closed_loop;
mod engine_open_loop;
mod examples;
mod formula_models;
mod formula_outputs;
mod formula_runs;
mod fuzz_parsers;
mod gains_exact;
mod harsh_world;
mod input_round4;
mod layout;
mod model_checks;
mod model_families;
mod model_plant_loop;
mod pid_predictive;
mod plot;
mod real_files_round3;
mod real_urdfs;
mod recording;
mod robustness;
mod scenario_errors;
mod set_override;
mod stiff_and_outputs;
mod sweep;
mod sweep_promise;
mod tune_scenario;
mod tune_tables;
mod urdf_ecosystems;
mod urdf_errors;
