//! Python bindings of flexarm (`import flexarm`): thin `#[pyclass]` wrappers
//! around the core's `Scenario`, `Model` and `Simulator`.
//!
//! Layout: [`error`] maps core errors to Python exceptions, [`args`] checks and
//! converts arguments, one module per class. Nothing here computes physics.

mod args;
mod batch;
mod error;
mod law;
mod linear;
mod log;
mod model;
mod scenario;
mod sensors;
mod simulator;
// The Gymnasium environment's stepping (flexarm.gym).
mod vector;

use pyo3::prelude::*;

/// Simulator of a planar two-link arm whose second link is a flexible
/// Euler-Bernoulli beam (Choi, Lee and Thompson 1998). SI units throughout.
///
/// Classes: Scenario (a validated TOML experiment), Model (inertia, stiffness,
/// Hamiltonian, modes), Simulator (time integration and the sampled log);
/// read_log (an MCAP log of `flexarm run` as the dict `Simulator.run()` returns).
/// Exceptions: ScenarioError (a ValueError), SimulationError (a RuntimeError),
/// LogError (a ValueError).
#[pymodule]
fn _flexarm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<simulator::PySimulator>()?;
    m.add_class::<sensors::PySensors>()?;
    m.add("ScenarioError", py.get_type::<error::ScenarioError>())?;
    m.add("SimulationError", py.get_type::<error::SimulationError>())?;
    m.add("LogError", py.get_type::<error::LogError>())?;
    m.add_function(wrap_pyfunction!(log::_read_log, m)?)?;
    // flexarm.gym: the stepping of flexarm/PressTrack-v0 (single and vector envs).
    m.add_class::<vector::PyPressTrackBatch>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // Sweeps (flexarm.sweep's in-process engine, python/flexarm/sweeps.py).
    m.add_function(wrap_pyfunction!(batch::_run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(batch::_metric_names, m)?)?;
    m.add_function(wrap_pyfunction!(batch::_panic_for_test, m)?)?;
    Ok(())
}

/// The wrapped core types must stay shareable between threads: `#[pyclass]`
/// requires it, and so does releasing the GIL around long computations.
#[allow(dead_code)]
fn assert_send_sync() {
    fn check<T: Send + Sync>() {}
    check::<flexarm_core::Scenario>();
    check::<flexarm_core::Model>();
    check::<flexarm_core::sim::Simulator>();
}
