//! The one place where core errors become Python exceptions.
//!
//! | core error | Python exception |
//! | --- | --- |
//! | `ScenarioError`, `Error::Scenario` | `flexarm.ScenarioError` (a `ValueError`) |
//! | `Error::UnreachableSurface`, `Error::SingularSurface` | `flexarm.ScenarioError` |
//! | `Error::InvalidArgument`, `Error::Model`, `Error::SingularInertia` | `ValueError` |
//! | `Error::Integrate`, `Error::Diverged` | `flexarm.SimulationError` (a `RuntimeError`) |
//! | `flexarm_log::LogError` (`read_log`) | `FileNotFoundError` / `OSError`, or `flexarm.LogError` (a `ValueError`) |
//!
//! The message is always the core error's `Display` text, so Python shows what the
//! CLI prints.

use flexarm_core::{Error, ScenarioError as CoreScenarioError};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

create_exception!(
    flexarm,
    ScenarioError,
    PyValueError,
    "A scenario is unreadable, malformed or physically invalid. The message names the \
     file, the dotted key, the line and column where known, and what would be valid."
);

create_exception!(
    flexarm,
    SimulationError,
    PyRuntimeError,
    "The time integration failed (step size too small, non-finite state). The state and \
     the log up to the failure remain readable."
);

create_exception!(
    flexarm,
    LogError,
    PyValueError,
    "A file given to `flexarm.read_log` is no MCAP file, a truncated or corrupt one, or \
     an MCAP file that `flexarm run` did not write. The message names the file and what \
     is wrong."
);

/// A core error on its way to Python: `?` on a core `Result` after
/// `.map_err(PyFlexarmError::from)` raises the matching exception.
#[derive(Debug)]
pub struct PyFlexarmError(pub Error);

impl From<Error> for PyFlexarmError {
    fn from(e: Error) -> Self {
        Self(e)
    }
}

impl From<CoreScenarioError> for PyFlexarmError {
    fn from(e: CoreScenarioError) -> Self {
        Self(Error::Scenario(e))
    }
}

impl From<PyFlexarmError> for PyErr {
    fn from(e: PyFlexarmError) -> Self {
        let msg = e.0.to_string();
        match e.0 {
            Error::Scenario(_) | Error::UnreachableSurface { .. } | Error::SingularSurface { .. } | Error::SurfaceOutOfReach { .. } => {
                ScenarioError::new_err(msg)
            }
            Error::Integrate(_) | Error::Diverged { .. } => SimulationError::new_err(msg),
            Error::InvalidArgument(_) | Error::Model(_) | Error::SingularInertia => {
                PyValueError::new_err(msg)
            }
        }
    }
}
