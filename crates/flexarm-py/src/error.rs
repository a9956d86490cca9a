//! The one place where core errors become Python exceptions.
//!
//! | core error | Python exception |
//! | --- | --- |
//! | `ScenarioError`, `Error::Scenario` | `flexarm.ScenarioError` (a `ValueError`) |
//! | `Error::UnreachableSurface`, `Error::SingularSurface` | `flexarm.ScenarioError` |
//! | `Error::InvalidArgument`, `Error::Model`, `Error::SingularInertia` | `ValueError` |
//! | `Error::Integrate`, `Error::Diverged` | `flexarm.SimulationError` (a `RuntimeError`) |
//! | `TaskError::SlotOutOfRange` (`flexarm.gym`'s engine) | `IndexError` |
//! | `TaskError::Core(e)` | as `e` above |
//! | `TaskError::Internal` | `flexarm.SimulationError` ("internal error: ...") |
//! | every other `TaskError` (a setting, a shape, a surface, a call out of order) | `ValueError` |
//! | `flexarm_log::LogError` (`read_log`) | `FileNotFoundError` / `OSError`, or `flexarm.LogError` (a `ValueError`) |
//!
//! The message is always the core error's `Display` text, so Python shows what the
//! CLI prints.
//!
//! A panic (a bug: no input should cause one) is `flexarm.SimulationError` too,
//! with `internal error: ... (a bug in flexarm)`, never pyo3's `PanicException`
//! (a `BaseException` that `except Exception` misses and that a Dask client
//! cannot unpickle): every entry point that calls into the core runs inside
//! [`guard`].

use flexarm_core::tasks::press_track::TaskError;
use flexarm_core::{Error, ScenarioError as CoreScenarioError};
use pyo3::create_exception;
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyValueError};
use pyo3::{PyErr, PyResult};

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

/// A task error (`flexarm.gym`'s engine) on its way to Python:
/// `.map_err(PyTaskError)?`.
#[derive(Debug)]
pub struct PyTaskError(pub TaskError);

impl From<PyTaskError> for PyErr {
    fn from(PyTaskError(e): PyTaskError) -> Self {
        match e {
            TaskError::Core(e) => PyFlexarmError(e).into(),
            TaskError::SlotOutOfRange { .. } => PyIndexError::new_err(e.to_string()),
            TaskError::Internal(_) => SimulationError::new_err(e.to_string()),
            _ => PyValueError::new_err(e.to_string()),
        }
    }
}

/// Runs `f`, a panic inside it becoming `flexarm.SimulationError` ("internal
/// error: <the panic's message> (a bug in flexarm)").
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|payload| {
        Err(SimulationError::new_err(format!(
            "internal error: {} (a bug in flexarm)",
            flexarm_core::batch::panic_message(payload.as_ref())
        )))
    })
}
