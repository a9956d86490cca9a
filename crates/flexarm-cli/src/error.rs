//! The CLI's error: a message for the user and the exit status it maps to.

use flexarm_core::ScenarioError;
use std::io::{self, Write};
use std::process::ExitCode;

/// Why a command failed.
#[derive(Debug)]
pub enum CliError {
    /// Bad input: unreadable or invalid scenario, unreachable surface, initial state
    /// inside the surface. Exit status 2. The message names the file, key, line and
    /// column where known.
    Input(String),
    /// Writing the output failed (exit status 1; a closed pipe exits quietly with 0).
    Output(io::Error),
    /// The simulation failed after the input was accepted (diverged, singular
    /// constraint): exit status 1. The log up to that point is still written and closed.
    Simulation(String),
    /// The run was interrupted by SIGINT or SIGTERM; its log up to that point is
    /// closed and in place. Exit status 128 + the signal (130, 143).
    Interrupted {
        /// What happened and when.
        message: String,
        /// The exit status.
        code: u8,
    },
}

impl CliError {
    /// Exit status of this error (README.md, "Command line").
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Output(_) | CliError::Simulation(_) => 1,
            CliError::Interrupted { code, .. } => *code,
        }
    }

    /// Prints `error: <message>` on stderr (nothing for a closed stdout pipe, as
    /// `flexarm modes x.toml | head -1` is not an error) and returns the exit status.
    pub fn report(&self) -> ExitCode {
        let message = match self {
            CliError::Output(e) if e.kind() == io::ErrorKind::BrokenPipe => return ExitCode::SUCCESS,
            CliError::Output(e) => format!("cannot write the output: {e}"),
            CliError::Input(m) | CliError::Simulation(m) | CliError::Interrupted { message: m, .. } => m.clone(),
        };
        // stderr may be closed too; there is nowhere left to complain then.
        let _ = writeln!(io::stderr(), "error: {message}");
        ExitCode::from(self.exit_code())
    }
}

impl From<ScenarioError> for CliError {
    fn from(e: ScenarioError) -> Self {
        // Display: `file:line:col: key `x.y`: message`.
        CliError::Input(e.to_string())
    }
}

impl From<io::Error> for CliError {
    fn from(e: io::Error) -> Self {
        CliError::Output(e)
    }
}

impl From<flexarm_core::Error> for CliError {
    /// A core error met while building a simulation is bad input (exit 2); a failure
    /// during the run is mapped to [`CliError::Simulation`] by the caller instead.
    fn from(e: flexarm_core::Error) -> Self {
        CliError::Input(e.to_string())
    }
}
