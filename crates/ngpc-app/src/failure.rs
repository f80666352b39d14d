//! What a failure means to a process: the one place exit codes are decided.

use ngpc_output::OutputError;
use ngpc_scenario::ScenarioError;
use ngpc_study::StudyError;

/// Exit code of bad input: usage, scenario, URDF, outputs that collide.
const BAD_INPUT: u8 = 2;
/// Exit code of a run or an output that failed.
const FAILED: u8 = 1;

/// A failure with the exit code it means; an empty message prints nothing (a closed pipe, a
/// signal whose handler has already said what the outputs keep).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Failure {
    /// The process exit code.
    pub code: u8,
    /// What to tell the user (one line or more; empty: nothing).
    pub message: String,
}

/// The exit code a study's error means: 2 for what was refused before any work (bad input),
/// 1 for work that failed, 128 + n for work signal n stopped.
pub fn exit_code(e: &StudyError) -> u8 {
    match e {
        StudyError::Refused(_) | StudyError::Scenario(_) => BAD_INPUT,
        StudyError::Output(o) => output_code(o),
        StudyError::Failed(_) => FAILED,
        StudyError::Interrupted(sig) => (128 + sig) as u8,
    }
}

fn output_code(e: &OutputError) -> u8 {
    match e {
        OutputError::Refused(_) => BAD_INPUT,
        OutputError::Write(_) => FAILED,
    }
}

impl Failure {
    /// Bad input: usage, scenario, URDF, colliding outputs (exit 2).
    pub fn bad_input(e: impl std::fmt::Display) -> Self {
        Failure {
            code: BAD_INPUT,
            message: e.to_string(),
        }
    }

    /// A run or an output that failed (exit 1).
    pub fn failed(e: impl std::fmt::Display) -> Self {
        Failure {
            code: FAILED,
            message: e.to_string(),
        }
    }

    /// Stopped by signal `sig`: the shell's 128 + sig, with nothing more to say.
    pub fn interrupted(sig: i32) -> Self {
        Failure {
            code: (128 + sig) as u8,
            message: String::new(),
        }
    }

    /// Nothing more to say and nothing wrong (stdout closed by its reader: `ngpc … | head`).
    pub fn quiet() -> Self {
        Failure {
            code: 0,
            message: String::new(),
        }
    }

    /// Whether it is bad input (the Python bindings raise `ScenarioError` for it, `RunError`
    /// otherwise).
    pub fn is_bad_input(&self) -> bool {
        self.code == BAD_INPUT
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl From<StudyError> for Failure {
    fn from(e: StudyError) -> Self {
        Failure {
            code: exit_code(&e),
            message: e.to_string(),
        }
    }
}

impl From<ScenarioError> for Failure {
    fn from(e: ScenarioError) -> Self {
        Failure::bad_input(e)
    }
}

impl From<ngpc_study::bench::BenchError> for Failure {
    fn from(e: ngpc_study::bench::BenchError) -> Self {
        use ngpc_study::bench::BenchError;
        match e {
            BenchError::Interrupted(sig) => Failure::interrupted(sig),
            BenchError::Failed(e) => Failure::failed(e),
        }
    }
}

impl From<OutputError> for Failure {
    fn from(e: OutputError) -> Self {
        Failure {
            code: output_code(&e),
            message: e.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_are_bad_input_and_failed_work_is_exit_1() {
        let cases = [
            (StudyError::Refused("r".into()), 2),
            (StudyError::Failed("f".into()), 1),
            (StudyError::Scenario(ScenarioError::Set("s".into())), 2),
            (StudyError::Output(OutputError::Refused("o".into())), 2),
            (StudyError::Output(OutputError::Write("w".into())), 1),
        ];
        for (e, code) in cases {
            let f = Failure::from(e.clone());
            assert_eq!((f.code, f.message.as_str()), (code, e.to_string().as_str()));
        }
        assert_eq!(Failure::interrupted(15).code, 143);
        assert_eq!(Failure::from(StudyError::Interrupted(2)).code, 130);
    }
}
