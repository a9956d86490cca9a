//! `flexarm._flexarm._run_batch`: the in-process engine of `flexarm.sweep`, one
//! Rust call over a chunk of runs ([`flexarm_core::batch::run_batch`]) on a pool of
//! threads with the GIL released for the whole chunk.

use crate::error::guard;
use crate::scenario::{toml_value, PyScenario};
use crate::simulator::log_dict;
use flexarm_core::batch::{run_batch, MetricValue, RunOutput, METRIC_NAMES};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyMapping};

/// One run's edits, converted; or why they cannot be (the run's error).
type Edits = Result<Vec<(String, toml::Value)>, String>;

/// The edits of one parameter set (a mapping of dotted keys to values).
fn edits_of(sc: &PyScenario, params: &Bound<'_, PyAny>) -> PyResult<Edits> {
    let mapping = params.cast::<PyMapping>().map_err(|_| {
        PyTypeError::new_err("each parameter set must be a mapping of dotted keys to values")
    })?;
    let mut pairs = Vec::new();
    for item in mapping.items()?.iter() {
        let (k, v): (String, Bound<'_, PyAny>) = item.extract()?;
        pairs.push((k, v));
    }
    let keys: Vec<String> = pairs.iter().map(|(k, _)| k.clone()).collect();
    let mut edits = Vec::with_capacity(pairs.len());
    for (key, v) in &pairs {
        match toml_value(v, 0) {
            Ok(value) => edits.push((key.clone(), value)),
            Err(m) => return Ok(Err(sc.inner.replace_error(&keys, key, m).to_string())),
        }
    }
    Ok(Ok(edits))
}

/// The row of one run: `ok`, `error`, `wall_time_s`, the metrics by name
/// (float, int or None) and, when kept, `log` (the dict of `Simulator.run()`).
fn row<'py>(py: Python<'py>, out: &RunOutput) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("ok", out.ok())?;
    d.set_item("error", out.error.as_deref())?;
    d.set_item("wall_time_s", out.wall_time_s)?;
    for (name, v) in METRIC_NAMES.iter().zip(out.metrics.values()) {
        match v {
            MetricValue::Float(x) => d.set_item(name, x)?,
            MetricValue::Int(n) => d.set_item(name, n)?,
            MetricValue::Bool(b) => d.set_item(name, b)?,
            MetricValue::Missing => d.set_item(name, py.None())?,
        }
    }
    if let Some(log) = &out.log {
        d.set_item("log", log_dict(py, log)?)?;
    }
    Ok(d)
}

/// Runs `scenario` once per mapping of `params` (dotted keys to values, as
/// `Scenario.replace` takes) on `threads` threads (0: the machine's cores), the
/// GIL released throughout, and returns one dict per run in input order: `ok`,
/// `error` (None, or why the run failed: the refused key, the simulation failure
/// and its time, an internal error), `wall_time_s`, the metrics of
/// `metric_names()` (None where undefined) and, with `keep_logs`, `log`.
/// Never raises for a run's failure; TypeError if an entry is not a mapping.
#[pyfunction]
#[pyo3(signature = (scenario, params, threads = 0, keep_logs = false))]
pub fn _run_batch<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
    params: &Bound<'py, PyAny>,
    threads: usize,
    keep_logs: bool,
) -> PyResult<Bound<'py, PyList>> {
    let sc = scenario.get();
    let mut all: Vec<Edits> = Vec::new();
    for p in params.try_iter()? {
        all.push(edits_of(sc, &p?)?);
    }
    // The runs whose edits converted go to the engine; the others are rows at once.
    let good: Vec<Vec<(String, toml::Value)>> = all
        .iter()
        .filter_map(|e| e.as_ref().ok().cloned())
        .collect();
    let base = &sc.inner;
    let ran = guard(|| Ok(py.detach(|| run_batch(base, &good, threads, keep_logs, &|_, _| {}))))?;
    let mut ran = ran.into_iter();
    let rows = PyList::empty(py);
    for e in &all {
        let out = match e {
            Ok(_) => ran.next().unwrap_or_default(),
            Err(msg) => RunOutput {
                error: Some(msg.clone()),
                ..RunOutput::default()
            },
        };
        rows.append(row(py, &out)?)?;
    }
    Ok(rows)
}

/// The names of the metrics `_run_batch` returns, in order (a tuple of str).
#[pyfunction]
pub fn _metric_names() -> Vec<&'static str> {
    METRIC_NAMES.to_vec()
}

/// Panics inside the bindings' guard, for the tests of the panic mapping
/// (tests/python/test_sweeps.py): raises `flexarm.SimulationError`.
#[pyfunction]
pub fn _panic_for_test(message: &str) -> PyResult<()> {
    guard(|| -> PyResult<()> { panic!("{message}") })
}
