//! `flexarm.Scenario`: a parsed and validated scenario file.

use crate::error::PyFlexarmError;
use flexarm_core::Scenario;
use pyo3::prelude::*;
use std::path::PathBuf;

/// A parsed and validated experiment (one TOML scenario file, SI units).
///
/// Build one with `Scenario.load(path)` or `Scenario.from_toml(text)`; both raise
/// `flexarm.ScenarioError` (a `ValueError`) naming the file, key, line and column of
/// the first problem. Immutable.
#[pyclass(name = "Scenario", module = "flexarm", frozen)]
pub struct PyScenario {
    pub inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Reads and validates the scenario file at `path` (str or os.PathLike).
    ///
    /// Raises `flexarm.ScenarioError` if the file is unreadable or invalid.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py
            .detach(|| Scenario::load(&path))
            .map_err(PyFlexarmError::from)?;
        Ok(Self { inner })
    }

    /// Parses and validates scenario TOML text (no file: errors name `<scenario>`).
    ///
    /// Raises `flexarm.ScenarioError` if the text is invalid.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        let inner = Scenario::parse(text, None).map_err(PyFlexarmError::from)?;
        Ok(Self { inner })
    }

    /// Name of the experiment (the top-level `name` key), str.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.file.name
    }

    /// Number of assumed modes n of link 2 (`arm.link2.modes`), int.
    #[getter]
    fn modes(&self) -> usize {
        self.inner.modes()
    }

    /// The TOML text the scenario was parsed from, str.
    #[getter]
    fn text(&self) -> &str {
        &self.inner.text
    }

    /// The path the scenario was read from, or None if it came from `from_toml`.
    #[getter]
    fn path(&self) -> Option<&str> {
        self.inner.path.as_deref()
    }

    fn __repr__(&self) -> String {
        let path = self
            .inner
            .path
            .as_deref()
            .map_or_else(String::new, |p| format!(", path={p:?}"));
        format!(
            "Scenario(name={:?}, modes={}{path})",
            self.inner.file.name,
            self.inner.modes()
        )
    }
}
