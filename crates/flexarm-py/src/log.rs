//! `flexarm.read_log(path)`: an MCAP log written by `flexarm run` (either encoding)
//! read back into the dict of arrays `Simulator.run()` returns. The reading is
//! `flexarm-log`'s, the one `flexarm export` and `flexarm plot` use, a log that
//! ends early (a killed run's `.partial` file) included. The Python function
//! (`python/flexarm/__init__.py`) wraps `_read_log` here: it makes the dict a
//! `flexarm.Log` with its `recovery`, and warns when the log was not closed.

use crate::error::LogError;
use crate::simulator::log_dict;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Reads an MCAP log written by `flexarm run` (`--encoding protobuf` or `json`):
/// the dict `Simulator.run()` returns for the same scenario (the same keys, dtypes
/// and shapes, and the same values to the bit; one row per `/arm/state`
/// message), and `None` for a closed log or, for one that ends early, a dict of
/// what was recovered (`t_first`, `t_last`, `duration`, `rows`, `dropped_rows`,
/// `valid_bytes`, `file_bytes`, `dropped`, `message`), and the `/arm/impact`
/// events (`None` without the channel: no rigid surface) as a dict of `t`,
/// `normal_impulse`, `tangential_impulse`, `energy_loss` (float64 arrays, one entry
/// per event) and `kind` (a list of "impact" or "stick"). `path` is a str or an
/// `os.PathLike`.
///
/// Raises FileNotFoundError (or another OSError) when the file cannot be read, and
/// `flexarm.LogError` (a ValueError) when it is no MCAP file, is damaged, or is
/// not a flexarm log; the message names the file.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn _read_log<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>, Option<Bound<'py, PyDict>>)> {
    crate::error::guard(|| {
        let file = py.detach(|| flexarm_log::read(&path)).map_err(|e| match e {
            flexarm_log::LogError::Io { message, kind } if kind == std::io::ErrorKind::NotFound => {
                PyFileNotFoundError::new_err(message)
            }
            flexarm_log::LogError::Io { message, .. } => PyOSError::new_err(message),
            flexarm_log::LogError::Invalid(message) => LogError::new_err(message),
        })?;
        let recovery = match &file.recovery {
            None => None,
            Some(r) => {
                let d = PyDict::new(py);
                d.set_item("t_first", r.t_first)?;
                d.set_item("t_last", r.t_last)?;
                d.set_item("duration", r.duration)?;
                d.set_item("rows", r.rows)?;
                d.set_item("dropped_rows", r.dropped_rows)?;
                d.set_item("valid_bytes", r.valid_bytes)?;
                d.set_item("file_bytes", r.file_bytes)?;
                d.set_item("dropped", &r.dropped)?;
                d.set_item("message", r.message())?;
                Some(d)
            }
        };
        let impacts = match file.impact_channel {
            false => None,
            true => {
                let events = &file.log.impacts;
                let d = PyDict::new(py);
                let col = |f: fn(&flexarm_core::sim::ImpactEvent) -> f64| {
                    numpy::PyArray1::from_iter(py, events.iter().map(f)).into_any()
                };
                d.set_item("t", col(|e| e.t))?;
                d.set_item("normal_impulse", col(|e| e.normal_impulse))?;
                d.set_item("tangential_impulse", col(|e| e.tangential_impulse))?;
                d.set_item("kind", events.iter().map(|e| e.kind.name()).collect::<Vec<_>>())?;
                d.set_item("energy_loss", col(|e| e.energy_loss))?;
                Some(d)
            }
        };
        Ok((log_dict(py, &file.log)?, recovery, impacts))
    })
}
