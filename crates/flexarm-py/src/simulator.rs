//! `flexarm.Simulator`: the core simulator, with the GIL released while it runs.

use crate::error::PyFlexarmError;
use crate::scenario::PyScenario;
use flexarm_core::sim::{Log, Simulator};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::time::{Duration, Instant};

/// Time integration of a scenario, from its initial state to `sim.duration`.
///
/// `step()` advances one control period (`1 / controller.rate_hz`, or `sim.dt` when
/// the rate is 0) with the torques held, exactly as the CLI does; `run()` goes to
/// the end. Both release the GIL. Samples are logged every `1 / sim.log_rate_hz`
/// seconds from t = 0, so a full run logs `duration * log_rate_hz + 1` rows.
/// Raises `flexarm.SimulationError` (a RuntimeError) if the integration fails.
#[pyclass(name = "Simulator", module = "flexarm")]
pub struct PySimulator {
    inner: Simulator,
}

/// A flat row-major log field as an (N, width) array.
fn rows<'py>(py: Python<'py>, v: &[f64], width: usize) -> PyResult<Bound<'py, PyAny>> {
    let n = v.len().checked_div(width).unwrap_or(0);
    let a = Array2::from_shape_vec((n, width), v.to_vec())
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any())
}

/// The log as a dict of arrays, keyed like the `/arm/state` fields.
fn log_dict<'py>(py: Python<'py>, log: &Log) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col = |v: &[f64]| PyArray1::from_slice(py, v).into_any();
    d.set_item("t", col(&log.t))?;
    d.set_item("theta", rows(py, &log.theta, 2)?)?;
    d.set_item("theta_dot", rows(py, &log.theta_dot, 2)?)?;
    d.set_item("q", rows(py, &log.q, log.modes)?)?;
    d.set_item("q_dot", rows(py, &log.q_dot, log.modes)?)?;
    d.set_item("tip", rows(py, &log.tip, 2)?)?;
    d.set_item("tip_deflection", col(&log.tip_deflection))?;
    d.set_item("energy", col(&log.energy))?;
    d.set_item("tau", rows(py, &log.tau, 2)?)?;
    d.set_item("theta_desired", rows(py, &log.theta_desired, 2)?)?;
    d.set_item("lambda", rows(py, &log.lambda, 2)?)?;
    d.set_item("lambda_desired", rows(py, &log.lambda_desired, 2)?)?;
    let phase: Vec<&str> = log.phase.iter().map(|p| p.name()).collect();
    d.set_item("phase", phase)?;
    let in_contact: Vec<bool> = log.in_contact.clone();
    d.set_item("in_contact", numpy::PyArray1::from_vec(py, in_contact).into_any())?;
    d.set_item("normal_force", col(&log.normal_force))?;
    d.set_item("radius_error", col(&log.radius_error))?;
    Ok(d)
}

/// Wall time between two checks of Python's signals in `Simulator.run()`.
const SIGNAL_CHECK_EVERY: Duration = Duration::from_millis(50);

/// Steps `sim` for about `budget` of wall time (the clock read every 16 periods)
/// or to its end.
fn run_for(sim: &mut Simulator, budget: Duration) -> Result<(), flexarm_core::Error> {
    let start = Instant::now();
    while !sim.finished() {
        for _ in 0..16 {
            sim.step()?;
        }
        if start.elapsed() >= budget {
            break;
        }
    }
    Ok(())
}

#[pymethods]
impl PySimulator {
    /// Builds the model, the integrator and the initial state (`[initial]`) of
    /// `scenario`, and logs the sample at t = 0.
    ///
    /// Raises `flexarm.ScenarioError` for settings the simulator cannot run.
    #[new]
    fn new(scenario: &Bound<'_, PyScenario>) -> PyResult<Self> {
        let inner = Simulator::new(&scenario.get().inner).map_err(PyFlexarmError::from)?;
        Ok(Self { inner })
    }

    /// Advances by one control period (torques held), logging every sample instant
    /// passed. Does nothing once `finished`. Releases the GIL.
    fn step(&mut self, py: Python<'_>) -> PyResult<()> {
        let sim = &mut self.inner;
        py.detach(|| sim.step()).map_err(PyFlexarmError::from)?;
        Ok(())
    }

    /// Runs to `duration` and returns the whole log since t = 0 (samples logged by
    /// earlier `step()` calls included) as a dict of arrays, N rows each:
    ///
    /// `t` (N,) s; `theta` (N, 2) rad; `theta_dot` (N, 2) rad/s; `q` (N, n) m;
    /// `q_dot` (N, n) m/s; `tip` (N, 2) m, base frame; `tip_deflection` (N,) m, in
    /// link 2's frame; `energy` (N,) J, the free Hamiltonian; `tau` (N, 2) N m.
    /// Releases the GIL while integrating. Ctrl-C (SIGINT) raises
    /// `KeyboardInterrupt` within about 50 ms: the run stops between two control
    /// periods, `t` and `log()` hold what was simulated, and `run()` or `step()` go
    /// on from there.
    fn run<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        while !self.inner.finished() {
            let sim = &mut self.inner;
            // A slice of the run without the GIL, then the interpreter's signals.
            py.detach(|| run_for(sim, SIGNAL_CHECK_EVERY)).map_err(PyFlexarmError::from)?;
            py.check_signals()?;
        }
        log_dict(py, self.inner.log())
    }

    /// The log so far, as returned by `run()`, without advancing.
    fn log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        log_dict(py, self.inner.log())
    }

    /// Work counters so far: dict with `t` (s, simulated time reached), `samples`
    /// (log rows), `steps`, `rejected`, `rhs_evals`, `jacobians`, `factorizations`,
    /// `contact_events` (touches and releases), `first_touch` (s, None before one) and
    /// `max_contact_radius_error` (m, largest |tip| - R logged in rigid contact).
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.stats();
        let d = PyDict::new(py);
        d.set_item("t", s.t)?;
        d.set_item("samples", s.samples)?;
        d.set_item("steps", s.integrator.steps)?;
        d.set_item("rejected", s.integrator.rejected)?;
        d.set_item("rhs_evals", s.integrator.rhs_evals)?;
        d.set_item("jacobians", s.integrator.jacobians)?;
        d.set_item("factorizations", s.integrator.factorizations)?;
        d.set_item("contact_events", s.contact_events)?;
        d.set_item("first_touch", s.first_touch)?;
        d.set_item("max_contact_radius_error", s.max_contact_radius_error)?;
        Ok(d)
    }

    /// Current simulated time, s, float.
    #[getter]
    fn t(&self) -> f64 {
        self.inner.t()
    }

    /// Final time `sim.duration`, s, float.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// True once `t` has reached `duration`.
    #[getter]
    fn finished(&self) -> bool {
        self.inner.finished()
    }

    /// Current coordinates a = [theta1, theta2, q1..qn] (rad, rad, m), shape (d,).
    #[getter]
    fn a<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.a())
    }

    /// Current momenta p = M(a) a_dot, shape (d,).
    #[getter]
    fn p<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.p())
    }

    /// Current velocities a_dot = M(a)^-1 p (rad/s, rad/s, m/s), shape (d,).
    #[getter]
    fn a_dot<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = self.inner.a_dot().map_err(PyFlexarmError::from)?;
        Ok(v.into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulator(t={}, duration={})",
            self.inner.t(),
            self.inner.duration()
        )
    }
}
