//! `flexarm.Simulator`: the core simulator, with the GIL released while it runs.

use crate::args::{state_names, vector};
use crate::error::PyFlexarmError;
use crate::law::{ErrorSlot, PyLaw};
use crate::scenario::PyScenario;
use crate::sensors::PySensors;
use flexarm_core::sim::{Log, Simulator};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Time integration of a scenario, from its initial state to `sim.duration`.
///
/// `step()` advances one control period (`1 / controller.rate_hz`, or `sim.dt` when
/// the rate is 0) with the torques held, exactly as the CLI does; with
/// `controller.kind = "none"` (and no Python controller) there are no periods and
/// it takes one integrator step. `run()` goes to the end. Both release the GIL. Samples are logged every `1 / sim.log_rate_hz`
/// seconds from t = 0, so a full run logs `duration * log_rate_hz + 1` rows.
/// Raises `flexarm.SimulationError` (a RuntimeError) if the integration fails.
#[pyclass(name = "Simulator", module = "flexarm")]
pub struct PySimulator {
    inner: Simulator,
    scenario: Py<PyScenario>,
    /// The exception of a Python controller's failed call, if one is in the loop.
    slot: Option<ErrorSlot>,
}

impl PySimulator {
    /// A core error as a Python exception: the Python controller's own exception
    /// when it is what stopped the core.
    fn raise(&self, e: flexarm_core::Error) -> PyErr {
        if let Some(err) = self.slot.as_ref().and_then(|s| s.lock().ok().and_then(|mut g| g.take())) {
            return err;
        }
        PyFlexarmError::from(e).into()
    }

    /// One period: with the caller's torques `tau` (external law) or the law's own.
    fn advance(&mut self, py: Python<'_>, tau: Option<[f64; 2]>) -> PyResult<()> {
        let sim = &mut self.inner;
        let stepped = match tau {
            Some(tau) => py.detach(|| sim.step_with_torque(tau)),
            None => py.detach(|| sim.step()),
        };
        stepped.map_err(|e| self.raise(e))
    }
}

/// The torques given to `step`: two finite numbers.
fn torque_argument(obj: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    if obj.is_instance_of::<pyo3::types::PyString>() || obj.is_instance_of::<pyo3::types::PyBytes>() {
        return Err(PyTypeError::new_err(format!(
            "tau must be a sequence of two numbers (tau1, tau2 in N m), got {}",
            obj.get_type().name().map_or_else(|_| "object".to_string(), |n| n.to_string())
        )));
    }
    if let Ok(tau) = obj.extract::<[f64; 2]>() {
        if tau[0].is_finite() && tau[1].is_finite() {
            return Ok(tau);
        }
    }
    let v = vector(obj, "tau", 2, "tau1, tau2 in N m")?;
    Ok([v[0], v[1]])
}

/// A flat row-major log field as an (N, width) array.
fn rows<'py>(py: Python<'py>, v: &[f64], width: usize) -> PyResult<Bound<'py, PyAny>> {
    let n = v.len().checked_div(width).unwrap_or(0);
    let a = Array2::from_shape_vec((n, width), v.to_vec())
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any())
}

/// The log as a dict of arrays, keyed like the `/arm/state` fields.
pub(crate) fn log_dict<'py>(py: Python<'py>, log: &Log) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col = |v: &[f64]| PyArray1::from_slice(py, v).into_any();
    d.set_item("t", col(&log.t))?;
    d.set_item("theta", rows(py, &log.theta, 2)?)?;
    d.set_item("theta_dot", rows(py, &log.theta_dot, 2)?)?;
    d.set_item("q", rows(py, &log.q, log.modes)?)?;
    d.set_item("q_dot", rows(py, &log.q_dot, log.modes)?)?;
    d.set_item("tip", rows(py, &log.tip, 2)?)?;
    d.set_item("tip_deflection", col(&log.tip_deflection))?;
    d.set_item("strain_gauge_angle", col(&log.strain_gauge_angle))?;
    d.set_item("link1_strain_gauge_angle", col(&log.link1_strain_gauge_angle))?;
    d.set_item("energy", col(&log.energy))?;
    d.set_item("tau", rows(py, &log.tau, 2)?)?;
    if log.tau_cmd.len() == log.tau.len() {
        d.set_item("tau_cmd", rows(py, &log.tau_cmd, 2)?)?;
    }
    // What the law read, with [sensors] only.
    if !log.normal_force_measured.is_empty() {
        d.set_item("theta_measured", rows(py, &log.theta_measured, 2)?)?;
        d.set_item("theta_dot_measured", rows(py, &log.theta_dot_measured, 2)?)?;
        d.set_item("strain_gauge_angle_measured", col(&log.strain_gauge_angle_measured))?;
        d.set_item("link1_strain_gauge_angle_measured", col(&log.link1_strain_gauge_angle_measured))?;
        d.set_item("normal_force_measured", col(&log.normal_force_measured))?;
    }
    d.set_item("theta_desired", rows(py, &log.theta_desired, 2)?)?;
    d.set_item("lambda", rows(py, &log.lambda, 2)?)?;
    d.set_item("lambda_desired", rows(py, &log.lambda_desired, 2)?)?;
    d.set_item("force_desired", col(&log.force_desired))?;
    let phase: Vec<&str> = log.phase.iter().map(|p| p.name()).collect();
    d.set_item("phase", phase)?;
    let in_contact: Vec<bool> = log.in_contact.clone();
    d.set_item("in_contact", numpy::PyArray1::from_vec(py, in_contact).into_any())?;
    d.set_item("normal_force", col(&log.normal_force))?;
    d.set_item("radius_error", col(&log.radius_error))?;
    d.set_item("gap", col(&log.gap))?;
    d.set_item("tangential_force", col(&log.tangential_force))?;
    d.set_item("slip_speed", col(&log.slip_speed))?;
    d.set_item("stick", numpy::PyArray1::from_vec(py, log.stick.clone()).into_any())?;
    // The energy balance (the /arm/energy fields, cumulative, J).
    d.set_item("work_torque", col(&log.work_torque))?;
    d.set_item("dissipation_modal", col(&log.dissipation_modal))?;
    d.set_item("dissipation_friction", col(&log.dissipation_friction))?;
    d.set_item("dissipation_impact", col(&log.dissipation_impact))?;
    d.set_item("contact_potential", col(&log.contact_potential))?;
    d.set_item("dissipation_contact", col(&log.dissipation_contact))?;
    d.set_item("residual", col(&log.residual))?;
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
    /// Raises `flexarm.ScenarioError` for settings the simulator cannot run, and for
    /// a log longer than 1e7 samples (`sim.duration * sim.log_rate_hz`): the whole
    /// log is kept in memory (`flexarm run` streams it to its file instead).
    ///
    /// `residual=True` puts a residual on the scenario's law: `step(tau)` then
    /// takes the residual torques (N m) of each period, added to the law's own
    /// (the torques held are the law's plus `tau`). Not with `controller=f`, with
    /// `controller.kind = "external"` or with `controller.rate_hz = 0`.
    #[new]
    #[pyo3(signature = (scenario, controller = None, *, residual = false))]
    fn new(scenario: &Bound<'_, PyScenario>, controller: Option<Bound<'_, PyAny>>, residual: bool) -> PyResult<Self> {
        crate::error::guard(|| {
            let sc = &scenario.get().inner;
            // The Python simulator keeps its whole log in memory.
            sc.check_log_fits_in_memory().map_err(PyFlexarmError::from)?;
            if residual && controller.is_some() {
                return Err(PyTypeError::new_err(
                    "residual=True adds the torques of step(tau) to the scenario's law: it takes no controller=f",
                ));
            }
            let (inner, slot) = match controller {
                None if residual => (Simulator::with_residual(sc).map_err(PyFlexarmError::from)?, None),
                None => (Simulator::new(sc).map_err(PyFlexarmError::from)?, None),
                Some(f) => {
                    if !f.is_callable() {
                        return Err(PyTypeError::new_err(format!(
                            "controller must be a callable f(sensors) -> (tau1, tau2), got {}",
                            f.get_type().name().map_or_else(|_| "object".to_string(), |n| n.to_string())
                        )));
                    }
                    let slot: ErrorSlot = Arc::new(Mutex::new(None));
                    let law = PyLaw::new(f.unbind(), slot.clone());
                    (Simulator::with_controller(sc, Box::new(law)).map_err(PyFlexarmError::from)?, Some(slot))
                }
            };
            Ok(Self { inner, scenario: scenario.clone().unbind(), slot })
        })
    }

    /// Advances by one control period with the torques held, logging every sample
    /// instant passed, and returns the sensors at the period's end (`Sensors`).
    ///
    /// With `controller.kind = "external"` (and no Python controller), `tau`
    /// (two finite numbers, N m) is required and held over the period; with
    /// `residual=True` it is required and added to the law's torques; with any
    /// other law it must be None. Does nothing once `finished`. Releases the GIL.
    /// Raises TypeError (tau missing, given where it is not taken, or not a
    /// sequence) or ValueError (wrong length, NaN), the state untouched; an
    /// exception raised by a Python controller propagates, the state kept at the
    /// period's start.
    #[pyo3(signature = (tau = None))]
    fn step(&mut self, py: Python<'_>, tau: Option<Bound<'_, PyAny>>) -> PyResult<PySensors> {
        crate::error::guard(|| {
            let takes = self.inner.controller().takes_commands();
            let tau = match (tau, takes) {
                (Some(obj), true) => Some(torque_argument(&obj)?),
                (None, true) if !self.inner.finished() => {
                    return Err(PyTypeError::new_err(if self.inner.controller().base_torque().is_some() {
                        "residual=True: step(tau) needs the residual torques of the period, tau = (tau1, tau2) in N m"
                    } else {
                        "controller.kind = \"external\": step(tau) needs the torques of the period, tau = (tau1, tau2) in N m"
                    }))
                }
                (Some(_), false) => {
                    return Err(PyTypeError::new_err(format!(
                        "the {} law computes its own torques: step() takes no tau (only controller.kind = \"external\" does)",
                        self.inner.controller().name()
                    )))
                }
                (None, _) => None,
            };
            self.advance(py, tau)?;
            self.sensors()
        })
    }

    /// The sensors at the current state, without stepping (`Sensors`): what the law
    /// sees at the start of the coming period. With a `[sensors]` table these are
    /// the measurements (taken once per period: asking again returns the same
    /// sample) and the modal coordinates the estimator gives; without one, the
    /// truth. The true state is `true_sensors()`.
    fn sensors(&mut self) -> PyResult<PySensors> {
        crate::error::guard(|| {
            let reading = self.inner.sensors().map_err(PyFlexarmError::from)?;
            Ok(PySensors::from_reading(reading))
        })
    }

    /// The true state's sensors at the current state (`Sensors`): what ideal
    /// sensors read. Equal to `sensors()` without a `[sensors]` table; with one,
    /// the truth the law does not see.
    fn true_sensors(&mut self) -> PyResult<PySensors> {
        crate::error::guard(|| {
            let reading = self.inner.true_sensors().map_err(PyFlexarmError::from)?;
            Ok(PySensors::from_reading(reading))
        })
    }

    /// True when the law reads measurements (the scenario has `[sensors]`).
    #[getter]
    fn measures(&self) -> bool {
        self.inner.measures()
    }

    /// The torques the law commanded for the last period, before the actuators
    /// (delay, current limit, lag, slew limit), N m, shape (2,).
    #[getter]
    fn commanded_torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.commanded_torque())
    }

    /// Gives every noise source of `[sensors]` the streams of `seed` (an integer
    /// >= 0), before the first step or after `reset()`. Raises ValueError
    /// without a `[sensors]` table or once the run has started.
    fn set_sensor_seed(&mut self, seed: u64) -> PyResult<()> {
        crate::error::guard(|| Ok(self.inner.set_sensor_seed(seed).map_err(PyFlexarmError::from)?))
    }

    /// Restarts from `a` = [theta1, theta2, q...] and `a_dot` (each None: the
    /// scenario's initial state) at time `t` (s, 0 <= t < duration), keeping the
    /// model: the log, the counters and the law's own state (phase, integrators,
    /// filters) restart too, so the run goes exactly as a new simulator's started
    /// there would. Raises ValueError for a state of the wrong length, non-finite,
    /// or with the tip on the wrong side of a rigid surface, and leaves the
    /// simulator as it was.
    #[pyo3(signature = (a = None, a_dot = None, t = 0.0))]
    fn reset(&mut self, a: Option<Bound<'_, PyAny>>, a_dot: Option<Bound<'_, PyAny>>, t: f64) -> PyResult<()> {
        crate::error::guard(|| {
            let d = self.inner.model().dof();
            let names = state_names(d - 2);
            let a = a.map(|o| vector(&o, "a", d, &names)).transpose()?;
            let a_dot = a_dot.map(|o| vector(&o, "a_dot", d, &names)).transpose()?;
            if let Some(slot) = &self.slot {
                if let Ok(mut g) = slot.lock() {
                    g.take();
                }
            }
            self.inner.reset(a.as_deref(), a_dot.as_deref(), t).map_err(PyFlexarmError::from)?;
            Ok(())
        })
    }

    /// The scenario this simulator was built from (`Scenario`).
    #[getter]
    fn scenario(&self, py: Python<'_>) -> Py<PyScenario> {
        self.scenario.clone_ref(py)
    }

    /// Torques held over the current control period (the last one run), N m,
    /// shape (2,).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.torque())
    }

    /// Control period, s: `1 / controller.rate_hz` (or `sim.dt` when the rate is 0);
    /// `inf` with `controller.kind = "none"`, which has no periods.
    #[getter]
    fn period(&self) -> f64 {
        self.inner.period()
    }

    /// Runs to `duration` and returns the whole log since t = 0 (samples logged by
    /// earlier `step()` calls included) as a dict of arrays, N rows each:
    ///
    /// `t` (N,) s; `theta` (N, 2) rad; `theta_dot` (N, 2) rad/s; `q` (N, n) m;
    /// `q_dot` (N, n) m/s; `tip` (N, 2) m, base frame; `tip_deflection` (N,) m, in
    /// link 2's frame; `strain_gauge_angle` (N,) rad, `((l2 - x_g)/3) w''(x_g)`; `link1_strain_gauge_angle` (N,) rad, a flexible link 1's (0 if rigid); `energy` (N,) J, the free Hamiltonian; `tau` (N, 2) N m.
    /// Releases the GIL while integrating. Ctrl-C (SIGINT) raises
    /// `KeyboardInterrupt` within about 50 ms: the run stops between two control
    /// periods, `t` and `log()` hold what was simulated, and `run()` or `step()` go
    /// on from there.
    fn run<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::error::guard(|| {
            while !self.inner.finished() {
                let sim = &mut self.inner;
                // A slice of the run without the GIL, then the interpreter's signals.
                if sim.controller().takes_commands() && !sim.controller().has_command() {
                    return Err(PyTypeError::new_err(
                        "controller.kind = \"external\": run() has no torques to hold; step(tau) once per period, \
                         or pass controller=f",
                    ));
                }
                let ran = py.detach(|| run_for(sim, SIGNAL_CHECK_EVERY));
                ran.map_err(|e| self.raise(e))?;
                py.check_signals()?;
            }
            log_dict(py, self.inner.log())
        })
    }

    /// The linearisation at the current state (docs/python.md):
    ///
    /// - with a law in the loop (a sampled one, or a continuous one over `sim.dt`),
    ///   the linearised loop over one control period (`flexarm linearize`): dict
    ///   with `kind = "sampled"`, `t`, `period`, `matrix`, `states`, `x`,
    ///   `multipliers` (complex), `frozen`, `spectral_radius`, and per oscillatory
    ///   pair `frequencies_hz` and `damping_ratios`; in rigid contact on the
    ///   constraint manifold. It also holds `plant`, the open-loop plant's dict
    ///   below at the same state and held torques (None where it cannot be
    ///   linearised: a sticking contact).
    /// - with `controller.kind = "none"`: the open-loop plant's continuous-time
    ///   dict (`kind = "continuous"`): off the surface `Model.linearize(a, a_dot,
    ///   tau)`'s; in compliant contact with the surface's spring in it; in rigid
    ///   contact on the constraint manifold (one joint angle eliminated, named by
    ///   `eliminated`; outputs gain `normal_force`, with a non-zero row of `D`). A
    ///   sticking contact raises `ValueError`.
    fn linearize<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let lin = flexarm_core::analysis::linearize_at(&mut self.inner);
        if self.inner.free_running() {
            let lin = lin.map_err(|e| self.raise(e))?;
            return crate::linear::linearization_dict(py, &lin);
        }
        // With a law: the sampled loop's map, and the open-loop plant beside it
        // where it can be linearised (None where it cannot: a sticking contact).
        let plant = match lin {
            Ok(lin) => Some(crate::linear::linearization_dict(py, &lin)?),
            Err(_) => None,
        };
        let map = flexarm_core::analysis::sampled_map(&self.inner).map_err(PyFlexarmError::from)?;
        let d = crate::linear::sampled_map_dict(py, &map)?;
        d.set_item("plant", plant)?;
        Ok(d)
    }

    /// The log so far, as returned by `run()`, without advancing.
    fn log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::error::guard(|| {
            log_dict(py, self.inner.log())
        })
    }

    /// Work counters so far: dict with `t` (s, simulated time reached), `samples`
    /// (log rows), `steps`, `rejected`, `rhs_evals`, `jacobians`, `factorizations`,
    /// `contact_events` (touches and releases), `first_touch` (s, None before one) and
    /// `max_contact_radius_error` (m, largest |tip| - R logged in rigid contact).
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::error::guard(|| {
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
            d.set_item("impact_impulse", s.impulses.first)?;
            d.set_item("impacts", s.impulses.impacts)?;
            d.set_item("impulse_normal_sum", s.impulses.normal_sum)?;
            d.set_item("impulse_tangential_sum", s.impulses.tangential_sum)?;
            Ok(d)
        })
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
        crate::error::guard(|| {
            let v = self.inner.a_dot().map_err(PyFlexarmError::from)?;
            Ok(v.into_pyarray(py))
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulator(t={}, duration={})",
            self.inner.t(),
            self.inner.duration()
        )
    }
}
