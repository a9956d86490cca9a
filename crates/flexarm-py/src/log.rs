//! `flexarm.read_log(path)`: an MCAP log written by `flexarm run` (either encoding)
//! read back into the dict of arrays `Simulator.run()` returns. The reading is
//! `flexarm-log`'s, the one `flexarm export` and `flexarm plot` use.

use crate::error::LogError;
use crate::simulator::log_dict;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Reads an MCAP log written by `flexarm run` (`--encoding protobuf` or `json`)
/// and returns the dict `Simulator.run()` returns for the same scenario: the same
/// keys, dtypes and shapes, and the same values to the bit (one row per
/// `/arm/state` message). `path` is a str or an `os.PathLike`.
///
/// Raises FileNotFoundError (or another OSError) when the file cannot be read, and
/// `flexarm.LogError` (a ValueError) when it is no MCAP file, is truncated or
/// corrupt, or is not a flexarm log; the message names the file.
#[pyfunction]
pub fn read_log<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    crate::error::guard(|| {
        let file = py.detach(|| flexarm_log::read(&path)).map_err(|e| match e {
            flexarm_log::LogError::Io { message, kind } if kind == std::io::ErrorKind::NotFound => {
                PyFileNotFoundError::new_err(message)
            }
            flexarm_log::LogError::Io { message, .. } => PyOSError::new_err(message),
            flexarm_log::LogError::Invalid(message) => LogError::new_err(message),
        })?;
        log_dict(py, &file.log)
    })
}
