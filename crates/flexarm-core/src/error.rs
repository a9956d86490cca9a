//! Typed errors of the core crate. Library code never panics on user input: every
//! public entry checks sizes and values and returns one of these.

use crate::integrate::IntegrateError;
use std::fmt;

/// A problem with a scenario: where it is (file, key, line, column) and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    /// File the scenario was read from, if any.
    pub file: Option<String>,
    /// Dotted key path, e.g. `arm.link2.modes`, if the error belongs to one key.
    pub key: Option<String>,
    /// 1-based line of the offending text, if known.
    pub line: Option<usize>,
    /// 1-based column of the offending text, if known.
    pub column: Option<usize>,
    /// What was found and what would be valid.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.file.as_deref().unwrap_or("<scenario>"))?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        f.write_str(": ")?;
        if let Some(key) = &self.key {
            write!(f, "key `{key}`: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// Every error of flexarm-core.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Error {
    /// The scenario file is unreadable, malformed or physically invalid.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// Model data that cannot build a model (reported when built without a scenario).
    #[error("invalid model: {0}")]
    Model(String),
    /// A function was called with arguments of the wrong size or value.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Time integration failed.
    #[error("integration failed: {0}")]
    Integrate(#[from] IntegrateError),
    /// The run cannot go on: contact chattering, constraint drift past its bound, a
    /// singular constraint or bracket matrix, a controller failure.
    #[error("simulation stopped at t = {t} s: {reason}")]
    Diverged {
        /// Simulated time, s.
        t: f64,
        /// What went wrong.
        reason: String,
    },
    /// The inertia matrix lost positive definiteness (non-finite or absurd state).
    #[error("inertia matrix is not positive definite at the given state")]
    SingularInertia,
}

/// Checks that a slice has the expected length, naming it in the error.
pub(crate) fn check_len(name: &str, got: usize, want: usize) -> Result<(), Error> {
    if got == want {
        Ok(())
    } else {
        Err(Error::InvalidArgument(format!("{name} must have length {want}, got {got}")))
    }
}
