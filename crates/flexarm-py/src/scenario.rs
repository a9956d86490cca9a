//! `flexarm.Scenario`: a parsed and validated scenario file.

use crate::error::PyFlexarmError;
use flexarm_core::Scenario;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};
use std::path::PathBuf;

/// A parsed and validated experiment (one TOML scenario file, SI units).
///
/// Build one with `Scenario.load(path)` or `Scenario.from_toml(text)`; both raise
/// `flexarm.ScenarioError` (a `ValueError`) naming the file, key, line and column of
/// the first problem. Immutable: `replace` returns a new scenario.
///
/// Two scenarios are equal (`==`) when they describe the same experiment: every
/// key equal once defaults are filled in; `path` and `text` are not compared.
/// Unhashable. Pickles with its text and path (the file is not read again).
#[pyclass(name = "Scenario", module = "flexarm", frozen)]
pub struct PyScenario {
    pub inner: Scenario,
}

/// What `__reduce__` carries: the text, the path and the replaced keys.
type Parts = (String, Option<String>, Vec<String>);

/// Deepest nesting of lists and dicts `replace` converts (a list holding itself
/// would never end).
const MAX_DEPTH: usize = 32;

/// The TOML value of a Python value: bool, int (64-bit), float, str, list or tuple
/// (array), dict with str keys (table), numpy scalars and arrays (by `tolist()`).
/// The error says what cannot be converted.
pub(crate) fn toml_value(obj: &Bound<'_, PyAny>, depth: usize) -> Result<toml::Value, String> {
    if depth > MAX_DEPTH {
        return Err(format!(
            "lists and tables nested more than {MAX_DEPTH} deep"
        ));
    }
    // bool before int: a Python bool is an int.
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(
            obj.extract::<bool>().map_err(|e| e.to_string())?,
        ));
    }
    if obj.is_instance_of::<PyInt>() {
        return obj
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| format!("the integer {obj} does not fit in 64 bits"));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(
            obj.extract::<f64>().map_err(|e| e.to_string())?,
        ));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(toml::Value::String(
            s.to_str().map_err(|e| e.to_string())?.to_string(),
        ));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let Ok(k) = k.cast::<PyString>() else {
                return Err(format!(
                    "a table's keys must be str, found {}",
                    type_name(&k)
                ));
            };
            let k = k.to_str().map_err(|e| e.to_string())?.to_string();
            let v = toml_value(&v, depth + 1).map_err(|e| format!("at `{k}`: {e}"))?;
            table.insert(k, v);
        }
        return Ok(toml::Value::Table(table));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items = obj
            .try_iter()
            .map_err(|e| e.to_string())?
            .map(|item| toml_value(&item.map_err(|e| e.to_string())?, depth + 1))
            .collect::<Result<Vec<_>, _>>()?;
        return Ok(toml::Value::Array(items));
    }
    // numpy scalars and arrays: their Python values (an int64 to int, an array to
    // a list), then as above.
    if obj.hasattr("dtype").unwrap_or(false) {
        if let Ok(plain) = obj.call_method0("tolist") {
            if !plain.is(obj) && !plain.hasattr("dtype").unwrap_or(true) {
                return toml_value(&plain, depth + 1);
            }
        }
    }
    Err(format!(
        "{} has no TOML form: give a bool, int, float, str, list, tuple, dict or numpy array",
        type_name(obj)
    ))
}

/// `float`, `NoneType`: the type of `obj`, for messages.
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "object".to_string(), |n| n.to_string())
}

/// The Python value of a TOML value: float, int, str, bool, list, dict.
fn py_value<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| py_value(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        toml::Value::Table(t) => py_table(py, t)?.into_any(),
    })
}

fn py_table<'py>(py: Python<'py>, t: &toml::Table) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in t {
        d.set_item(k, py_value(py, v)?)?;
    }
    Ok(d)
}

#[pymethods]
impl PyScenario {
    /// Reads and validates the scenario file at `path` (str or os.PathLike).
    ///
    /// Raises `flexarm.ScenarioError` if the file is unreadable or invalid.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        crate::error::guard(|| {
            let inner = py
                .detach(|| Scenario::load(&path))
                .map_err(PyFlexarmError::from)?;
            Ok(Self { inner })
        })
    }

    /// Parses and validates scenario TOML text (no file: errors name `<scenario>`).
    ///
    /// Raises `flexarm.ScenarioError` if the text is invalid.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        crate::error::guard(|| {
            let inner = Scenario::parse(text, None).map_err(PyFlexarmError::from)?;
            Ok(Self { inner })
        })
    }

    /// A new scenario with the values at dotted keys replaced, e.g.
    /// `sc.replace({"surface.radius": 0.6, "controller.kind": "hamiltonian"})`,
    /// validated as a file would be; this one is unchanged.
    ///
    /// Keys are the dotted names of docs/scenario.md. Values: bool, int, float,
    /// str, list or tuple, dict (a whole table, replacing it: keys left out take
    /// their defaults), numpy scalars and arrays. An int is accepted where a float
    /// is wanted. The new scenario keeps `path`; its `text` is the TOML written
    /// with the edits (comments dropped). Raises `flexarm.ScenarioError` for an
    /// unknown key, a wrong type, an out-of-range or non-finite value, with the
    /// message a file would get, named `<path> (replaced: <keys>)` without a line;
    /// `TypeError` if `edits` is not a mapping with str keys.
    fn replace(&self, edits: &Bound<'_, PyAny>) -> PyResult<Self> {
        crate::error::guard(|| {
            let mapping = edits.cast::<PyMapping>().map_err(|_| {
                PyTypeError::new_err(format!(
                    "edits must be a mapping of dotted keys to values, got {}",
                    type_name(edits)
                ))
            })?;
            let mut pairs = Vec::new();
            for item in mapping.items()?.iter() {
                let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
                let key: String = k.extract().map_err(|_| {
                    PyTypeError::new_err(format!(
                        "the keys of edits must be str (dotted keys such as \"surface.radius\"), got {}",
                        type_name(&k)
                    ))
                })?;
                pairs.push((key, v));
            }
            let keys: Vec<String> = pairs.iter().map(|(k, _)| k.clone()).collect();
            let mut values = Vec::with_capacity(pairs.len());
            for (key, v) in &pairs {
                let value = toml_value(v, 0)
                    .map_err(|m| PyFlexarmError::from(self.inner.replace_error(&keys, key, m)))?;
                values.push((key.clone(), value));
            }
            let inner = self.inner.replace(&values).map_err(PyFlexarmError::from)?;
            Ok(Self { inner })
        })
    }

    /// The whole scenario as nested dicts, every section and key with defaults
    /// filled in (floats, ints, str, lists; keys sorted).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::error::guard(|| {
            py_table(py, &self.inner.to_table())
        })
    }

    /// The whole scenario as TOML text, every key with defaults filled in;
    /// `Scenario.from_toml` reads it back into an equal scenario.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// Name of the experiment (the top-level `name` key), str.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.file.name
    }

    /// Number of modal coordinates n (`arm.link2.modes`, plus `arm.link1.modes` when link 1 is flexible), int.
    #[getter]
    fn modes(&self) -> usize {
        self.inner.modes()
    }

    /// The TOML text the scenario was parsed from (after `replace`, the text
    /// written with the edits), str.
    #[getter]
    fn text(&self) -> &str {
        &self.inner.text
    }

    /// The path the scenario was read from, or None if it came from `from_toml`;
    /// kept by `replace`.
    #[getter]
    fn path(&self) -> Option<&str> {
        self.inner.path.as_deref()
    }

    /// Same experiment: equal keys once defaults are filled in.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let py = other.py();
        Ok(match other.cast::<PyScenario>() {
            Ok(o) => self
                .inner
                .same_experiment(&o.get().inner)
                .into_pyobject(py)?
                .to_owned()
                .into_any()
                .unbind(),
            Err(_) => py.NotImplemented(),
        })
    }

    /// Pickling: the text, path and replaced keys; unpickling parses the text
    /// again (never the file).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Parts)> {
        let restore = py.get_type::<PyScenario>().getattr("_from_parts")?;
        Ok((
            restore,
            (
                self.inner.text.clone(),
                self.inner.path.clone(),
                self.inner.replaced.clone(),
            ),
        ))
    }

    /// Unpickling: the scenario of `text`, named `path`, edited at `replaced`.
    #[staticmethod]
    fn _from_parts(text: &str, path: Option<String>, replaced: Vec<String>) -> PyResult<Self> {
        crate::error::guard(|| {
            let inner = Scenario::from_parts(text, path, replaced).map_err(PyFlexarmError::from)?;
            Ok(Self { inner })
        })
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
