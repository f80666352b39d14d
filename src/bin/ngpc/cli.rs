//! What every subcommand shares: the failure that becomes the exit code, stdout, atomic files,
//! the `--plant` choice and the signal handlers.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use clap::ValueEnum;
use ngpc_testbed::plant::PlantKind;
use ngpc_testbed::run;
use ngpc_testbed::scenario::{self, Overridden, Scenario, Setting};

pub use ngpc_testbed::app::Failure;

/// Bad input: usage, scenario, URDF, colliding outputs (exit 2).
pub fn bad_input(e: impl std::fmt::Display) -> Failure {
    Failure::bad_input(e)
}

/// A run or an output that failed (exit 1).
pub fn failed(e: impl std::fmt::Display) -> Failure {
    Failure::failed(e)
}

/// Stopped by signal `sig` (the handler has already said what the outputs keep).
pub fn interrupted(sig: i32) -> Failure {
    Failure::interrupted(sig)
}

/// Writes to stdout; a closed pipe (`ngpc … | head -1`) ends the program quietly, any other
/// error (a full disk) is exit 1.
pub fn emit(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Failure::quiet()),
        Err(e) => Err(failed(format!("cannot write to stdout: {e}"))),
    }
}

/// Writes `bytes` to `path` through a temporary file beside it.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    Ok(run::write_file(path, bytes)?)
}

/// Catches SIGINT/SIGTERM for a job that keeps its outputs when stopped.
pub fn catch_signals() -> Result<run::Interrupt, Failure> {
    ngpc_testbed::app::signals::catch()
        .map_err(|e| failed(format!("cannot catch SIGINT/SIGTERM: {e}")))
}

/// `--plant engine|model`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PlantArg {
    Engine,
    Model,
}

impl From<PlantArg> for PlantKind {
    fn from(p: PlantArg) -> Self {
        match p {
            PlantArg::Engine => PlantKind::Engine,
            PlantArg::Model => PlantKind::Model,
        }
    }
}

/// The plants asked for, each once, in the order first given.
pub fn plants(args: &[PlantArg]) -> Vec<PlantKind> {
    ngpc_testbed::app::plants::once(args.iter().map(|p| PlantKind::from(*p)))
}

// `--set KEY=VALUE`, repeatable, for every command that reads a scenario: flatten it into the
// command's arguments (one line) and load the scenario with [`SetArgs::load`]. (A plain comment:
// a doc comment on a flattened struct could become the command's about text.)
#[derive(clap::Args, Debug, Default, Clone)]
pub struct SetArgs {
    /// Override one key of the scenario (the dotted keys of `ngpc sweep`, one value each:
    /// plant.coulomb_n=0.3, controller.horizon_s=2, controller[pid-predictive].p0=30);
    /// repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl SetArgs {
    /// The settings, each checked to be one value.
    pub fn settings(&self) -> Result<Vec<Setting>, Failure> {
        Ok(self
            .set
            .iter()
            .map(|a| scenario::parse_fixed(a))
            .collect::<Result<_, _>>()?)
    }

    /// The scenario at `path` (the built-in default for `None`) with the overrides.
    pub fn overridden(&self, path: Option<&Path>) -> Result<Overridden, Failure> {
        Ok(Overridden::read(path, &self.settings()?)?)
    }

    /// The validated scenario at `path` (the built-in default for `None`) with the overrides.
    pub fn load(&self, path: Option<&Path>) -> Result<Scenario, Failure> {
        Ok(self.overridden(path)?.scenario()?)
    }
}

// A scenario file and its `--set` overrides (a plain comment, as for [`SetArgs`]).
#[derive(clap::Args, Debug)]
pub struct ScenarioArg {
    /// The scenario file.
    pub scenario: PathBuf,
    #[command(flatten)]
    pub set: SetArgs,
}

impl ScenarioArg {
    /// The validated scenario with its overrides.
    pub fn load(&self) -> Result<Scenario, Failure> {
        self.set.load(Some(&self.scenario))
    }
}
