//! A Python callable as a control law: `flexarm.Simulator(sc, controller=f)`.
//!
//! The core knows it only through its `Controller` interface. At each control
//! period's start the simulator (running without the GIL) calls `sample`, which
//! takes the GIL for the call alone: `f(sensors)` must return two finite torques
//! (N m). An exception raised by `f` (or a bad return value) is kept in a slot
//! shared with the `Simulator` object, which raises it once the core has stopped
//! with the simulator's state still at the period's start.

use crate::args::vector;
use crate::sensors::PySensors;
use flexarm_core::control::{Controller, Sensors};
use flexarm_core::model::Model;
use flexarm_core::Error;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// Where the exception of the last failed call waits for the `Simulator` to raise
/// it.
pub type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// The Python callable `f(sensors) -> tau`.
#[derive(Debug)]
pub struct PyLaw {
    f: Py<PyAny>,
    slot: ErrorSlot,
}

impl PyLaw {
    /// The law calling `f`, raising through `slot`.
    pub fn new(f: Py<PyAny>, slot: ErrorSlot) -> Self {
        Self { f, slot }
    }
}

impl Clone for PyLaw {
    fn clone(&self) -> Self {
        Python::attach(|py| Self { f: self.f.clone_ref(py), slot: self.slot.clone() })
    }
}

/// Two finite torques from what `f` returned: a fast path for a tuple, list or
/// array of two floats, the general conversion (and its message) otherwise.
fn torques(obj: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    if let Ok(tau) = obj.extract::<[f64; 2]>() {
        if tau[0].is_finite() && tau[1].is_finite() {
            return Ok(tau);
        }
        return Err(PyValueError::new_err(format!(
            "the controller must return two finite torques (tau1, tau2, N m), got [{}, {}]",
            tau[0], tau[1]
        )));
    }
    // A return value of text or complex numbers is refused as any other bad
    // return: a ValueError (docs/reliability.md, "Python").
    let v = vector(obj, "the controller's return value", 2, "tau1, tau2 in N m").map_err(|e| {
        if e.is_instance_of::<PyTypeError>(obj.py()) {
            PyValueError::new_err(e.value(obj.py()).to_string())
        } else {
            e
        }
    })?;
    Ok([v[0], v[1]])
}

impl Controller for PyLaw {
    fn name(&self) -> &str {
        "python"
    }

    fn sample(&mut self, _model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        Python::attach(|py| {
            let out = Bound::new(py, PySensors::from_core(s))
                .and_then(|sensors| self.f.bind(py).call1((sensors,)))
                .and_then(|r| torques(&r));
            out.map_err(|e| {
                let message = format!("the Python controller failed at t = {} s: {}", flexarm_core::error::Time(s.t), e.value(py));
                if let Ok(mut slot) = self.slot.lock() {
                    *slot = Some(e);
                }
                Error::InvalidArgument(message)
            })
        })
    }
}
