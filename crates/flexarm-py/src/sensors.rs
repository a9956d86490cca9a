//! `flexarm.Sensors`: one sensor sample, as a law sees it at a period's start.

use flexarm_core::sim::SensorReading;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// One sensor sample of the arm: what a controller sees at the start of a control
/// period: the plant's true values without a `[sensors]` table; with one, the
/// measurements (and the modal coordinates from the static gauge inversion;
/// `Simulator.true_sensors()` gives the truth). Read-only.
///
/// Attributes: `t` (s), `theta` (2,) rad, `theta_dot` (2,) rad/s, `q` (n,) m,
/// `q_dot` (n,) m/s, `a` (d,) and `a_dot` (d,) (the same as one state vector),
/// `tip` (2,) m in the base frame, `tip_deflection` m in link 2's frame,
/// `strain_gauge_angle` rad (link 2's gauge, `((l2 - x_g)/3) w''(x_g)`, unfiltered),
/// `link1_strain_gauge_angle` rad (a flexible link 1's gauge; 0 for a rigid one),
/// `in_contact` (bool), `normal_force` N (>= 0 pushes the tip out of the surface).
#[pyclass(name = "Sensors", module = "flexarm", frozen)]
pub struct PySensors(SensorReading);

impl PySensors {
    /// From the core's sample.
    pub fn from_core(s: &flexarm_core::control::Sensors<'_>) -> Self {
        Self(SensorReading::from(s))
    }

    /// From the simulator's owned reading.
    pub fn from_reading(s: SensorReading) -> Self {
        Self(s)
    }
}

#[pymethods]
impl PySensors {
    /// Time of the sample, s.
    #[getter]
    fn t(&self) -> f64 {
        self.0.t
    }

    /// Joint angles [theta1, theta2], rad, shape (2,).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.a[..2])
    }

    /// Joint rates, rad/s, shape (2,).
    #[getter]
    fn theta_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.a_dot[..2])
    }

    /// Modal coordinates of link 2, m, shape (n,).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.a[2..])
    }

    /// Modal rates of link 2, m/s, shape (n,).
    #[getter]
    fn q_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.a_dot[2..])
    }

    /// All coordinates [theta1, theta2, q1..qn], shape (d,).
    #[getter]
    fn a<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.a)
    }

    /// All velocities, shape (d,).
    #[getter]
    fn a_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.a_dot)
    }

    /// Tip position [X, Y] in the base frame, m, shape (2,).
    #[getter]
    fn tip<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.tip)
    }

    /// Tip deflection in link 2's rotating frame, m.
    #[getter]
    fn tip_deflection(&self) -> f64 {
        self.0.tip_deflection
    }

    /// Strain-gauge deflection angle of link 2, `((l2 - x_g) / 3) w''(x_g)`, rad
    /// (unfiltered).
    #[getter]
    fn strain_gauge_angle(&self) -> f64 {
        self.0.strain_gauge_angle
    }

    /// Strain-gauge deflection angle of a flexible link 1, `((l1 - x_g1) / 3)
    /// w1''(x_g1)`, rad (unfiltered; 0 for a rigid link 1).
    #[getter]
    fn link1_strain_gauge_angle(&self) -> f64 {
        self.0.link1_strain_gauge_angle
    }

    /// Whether the tip touches the surface.
    #[getter]
    fn in_contact(&self) -> bool {
        self.0.in_contact
    }

    /// Normal contact force, N (0 off the surface).
    #[getter]
    fn normal_force(&self) -> f64 {
        self.0.normal_force
    }

    /// The sample as a dict of the attributes above (arrays as numpy arrays).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("t", self.0.t)?;
        d.set_item("theta", self.theta(py))?;
        d.set_item("theta_dot", self.theta_dot(py))?;
        d.set_item("q", self.q(py))?;
        d.set_item("q_dot", self.q_dot(py))?;
        d.set_item("tip", self.tip(py))?;
        d.set_item("tip_deflection", self.0.tip_deflection)?;
        d.set_item("strain_gauge_angle", self.0.strain_gauge_angle)?;
        d.set_item("link1_strain_gauge_angle", self.0.link1_strain_gauge_angle)?;
        d.set_item("in_contact", self.0.in_contact)?;
        d.set_item("normal_force", self.0.normal_force)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Sensors(t={}, theta={:?}, theta_dot={:?}, tip={:?}, tip_deflection={}, in_contact={}, normal_force={})",
            self.0.t,
            &self.0.a[..2],
            &self.0.a_dot[..2],
            self.0.tip,
            self.0.tip_deflection,
            if self.0.in_contact { "True" } else { "False" },
            self.0.normal_force
        )
    }
}
