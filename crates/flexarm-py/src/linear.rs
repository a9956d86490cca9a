//! Linearisations as Python dicts: the plant's continuous-time `A, B, C, D`
//! (`analysis::linearize`) and the sampled loop's map (`analysis::sampled_map`).

use flexarm_core::analysis::{Linearization, SampledMap};
use numpy::ndarray::Array2;
use numpy::{Complex64, IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A rows x cols row-major matrix as a (rows, cols) array.
fn matrix<'py>(py: Python<'py>, rows: usize, cols: usize, m: &[f64]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = Array2::from_shape_vec((rows, cols), m.to_vec()).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(m.into_pyarray(py))
}

fn complex<'py>(py: Python<'py>, v: &[(f64, f64)]) -> Bound<'py, PyArray1<Complex64>> {
    let c: Vec<Complex64> = v.iter().map(|&(re, im)| Complex64::new(re, im)).collect();
    PyArray1::from_vec(py, c)
}

/// The dict of a continuous-time linearisation (keys in docs/python.md).
pub fn linearization_dict<'py>(py: Python<'py>, lin: &Linearization) -> PyResult<Bound<'py, PyDict>> {
    let nx = lin.states();
    let no = lin.outputs.len();
    let d = PyDict::new(py);
    d.set_item("kind", "continuous")?;
    d.set_item("A", matrix(py, nx, nx, &lin.a)?)?;
    d.set_item("B", matrix(py, nx, 2, &lin.b)?)?;
    d.set_item("C", matrix(py, no, nx, &lin.c)?)?;
    d.set_item("D", matrix(py, no, 2, &lin.d)?)?;
    d.set_item("states", lin.names.clone())?;
    d.set_item("inputs", vec!["tau1", "tau2"])?;
    d.set_item("outputs", lin.outputs.clone())?;
    d.set_item("eliminated", lin.eliminated.map(|k| ["theta1", "theta2"][k]))?;
    d.set_item("x", PyArray1::from_slice(py, &lin.x))?;
    d.set_item("tau", PyArray1::from_slice(py, &lin.tau))?;
    d.set_item("locked", lin.locked.to_vec())?;
    d.set_item("eigenvalues", complex(py, &lin.eigenvalues))?;
    let f: Vec<f64> = lin.oscillatory.iter().map(|o| o.frequency_hz).collect();
    let z: Vec<f64> = lin.oscillatory.iter().map(|o| o.damping_ratio).collect();
    d.set_item("frequencies_hz", PyArray1::from_vec(py, f))?;
    d.set_item("damping_ratios", PyArray1::from_vec(py, z))?;
    Ok(d)
}

/// The dict of a sampled map (keys in docs/python.md).
pub fn sampled_map_dict<'py>(py: Python<'py>, map: &SampledMap) -> PyResult<Bound<'py, PyDict>> {
    let n = map.names.len();
    let d = PyDict::new(py);
    d.set_item("kind", "sampled")?;
    d.set_item("t", map.t)?;
    d.set_item("period", map.period)?;
    d.set_item("matrix", matrix(py, n, n, &map.matrix)?)?;
    d.set_item("states", map.names.clone())?;
    d.set_item("x", PyArray1::from_slice(py, &map.x))?;
    d.set_item("multipliers", complex(py, &map.multipliers))?;
    d.set_item("frozen", map.frozen.clone())?;
    d.set_item("spectral_radius", map.spectral_radius())?;
    let modes = map.modes();
    let pairs: Vec<_> = modes.iter().filter(|m| m.multiplier.1 > 0.0 && m.frequency_hz.is_finite()).collect();
    d.set_item("frequencies_hz", PyArray1::from_vec(py, pairs.iter().map(|m| m.frequency_hz).collect()))?;
    d.set_item("damping_ratios", PyArray1::from_vec(py, pairs.iter().map(|m| m.damping_ratio).collect()))?;
    Ok(d)
}
