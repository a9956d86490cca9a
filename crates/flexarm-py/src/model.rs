//! `flexarm.Model`: the immutable arm model of a scenario.

use crate::args::{array, index, state_names, vector};
use crate::error::PyFlexarmError;
use crate::scenario::PyScenario;
use flexarm_core::model::Data;
use flexarm_core::Model;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The arm model of a scenario: geometry, the assumed modes of link 2 and the
/// constant matrices. Immutable.
///
/// Generalised coordinates are `a = [theta1, theta2, q1..qn]` (rad, rad, m),
/// `d = 2 + n` of them; momenta are `p = M(a) a_dot`. Vector arguments accept
/// lists, tuples and 1-D arrays of any numeric dtype; a wrong length, NaN or a
/// non-numeric entry raises `ValueError`.
///
/// Pickles as its scenario: unpickling builds the model again, bit for bit the same.
#[pyclass(name = "Model", module = "flexarm", frozen)]
pub struct PyModel {
    inner: Model,
    /// The scenario it was built from (for pickling).
    scenario: Py<PyScenario>,
}

impl PyModel {
    fn state(&self, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
        vector(
            obj,
            name,
            self.inner.dof(),
            &state_names(self.inner.modes()),
        )
    }
}

/// A d x d row-major matrix as a (d, d) array.
fn square<'py>(py: Python<'py>, d: usize, m: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = Array2::from_shape_vec((d, d), m).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(m.into_pyarray(py))
}

#[pymethods]
impl PyModel {
    /// Builds the model of `scenario` (solves link 2's eigenproblem).
    ///
    /// Raises `flexarm.ScenarioError` if the parameters cannot build a model.
    #[new]
    fn new(scenario: &Bound<'_, PyScenario>) -> PyResult<Self> {
        crate::error::guard(|| {
            let inner = scenario.get().inner.model().map_err(PyFlexarmError::from)?;
            Ok(Self {
                inner,
                scenario: scenario.clone().unbind(),
            })
        })
    }

    /// Pickling: `Model(scenario)` with the scenario pickled.
    fn __reduce__<'py>(&self, py: Python<'py>) -> (Bound<'py, PyAny>, (Py<PyScenario>,)) {
        (
            py.get_type::<PyModel>().into_any(),
            (self.scenario.clone_ref(py),),
        )
    }

    /// Number of generalised coordinates d = 2 + n, int.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }

    /// Number of modal coordinates n, int: link 2's assumed modes, plus link 1's
    /// when `[arm.link1]` has `modes` (coordinates `[theta1, theta2, q1, q2]`).
    #[getter]
    fn modes(&self) -> usize {
        self.inner.modes()
    }

    /// Natural frequencies of link 2's eigenproblem, rad/s, shape (n,), lowest first.
    fn natural_frequencies<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.natural_frequencies().into_pyarray(py)
    }

    /// Mode shape phi_j(x) of link 2 (dimensionless), mode `j` counted from 0.
    ///
    /// `x` (m, in [0, l2]) is a number or an array of any shape; the result is an
    /// array of the same shape (0-d for a number). Raises `IndexError` for `j`
    /// outside 0..n-1, `TypeError` for a `j` that is not an integer, and
    /// `ValueError` for `x` outside [0, l2] or non-finite.
    fn mode_shape<'py>(
        &self,
        py: Python<'py>,
        j: &Bound<'py, PyAny>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        crate::error::guard(|| {
            // Link 2's modes only (a flexible link 1's are not exposed here).
            let n = self.inner.link2_modes();
            let j = index(j, "j", n, &format!("{n} modes of link 2, counted from 0"))?;
            let x = array(x, "x")?;
            let l2 = self.inner.params.link2.length;
            // Allow the rounding of e.g. linspace(0, l2) at the ends.
            let slack = 1e-12 * l2;
            if let Some(bad) = x.iter().find(|&&v| v < -slack || v > l2 + slack) {
                return Err(PyValueError::new_err(format!(
                    "x must lie in [0, l2] = [0, {l2}] m, got {bad}"
                )));
            }
            let mode = &self.inner.beam.modes[j];
            Ok(x.mapv(|v| mode.phi(v)).into_pyarray(py))
        })
    }

    /// The arm's free motion linearised at `(a, a_dot, tau)`: `x_dot = A x + B u`,
    /// `y = C x + D u` with `x = [a, a_dot]`, `u = tau` (N m) and the outputs
    /// `y = [theta1, theta2, theta1_dot, theta2_dot, tip_x, tip_y, tip_deflection]`.
    /// Returns a dict: `A` (2d, 2d), `B` (2d, 2), `C` (7, 2d), `D` (7, 2) arrays,
    /// `states`, `inputs`, `outputs` (names), `x`, `tau`, `locked`, `eigenvalues`
    /// (complex, by modulus) and, per oscillatory pair, `frequencies_hz` (natural
    /// frequency |lambda| / 2 pi) and `damping_ratios`, lowest frequency first.
    ///
    /// `locked = (lock1, lock2)` holds joints fixed at their angles (their rates in
    /// `a_dot` must be 0; their rows and columns are removed): both locked, the
    /// clamped beam. Open loop, no contact (docs/python.md).
    #[pyo3(signature = (a, a_dot, tau, locked = (false, false)))]
    fn linearize<'py>(
        &self,
        py: Python<'py>,
        a: &Bound<'py, PyAny>,
        a_dot: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        locked: (bool, bool),
    ) -> PyResult<Bound<'py, PyDict>> {
        let a = self.state(a, "a")?;
        let a_dot = self.state(a_dot, "a_dot")?;
        let tau = vector(tau, "tau", 2, "tau1, tau2 in N m")?;
        let lin = flexarm_core::analysis::linearize_locked(&self.inner, &a, &a_dot, [tau[0], tau[1]], [locked.0, locked.1])
            .map_err(PyFlexarmError::from)?;
        crate::linear::linearization_dict(py, &lin)
    }

    /// Inertia matrix M(a), shape (d, d), symmetric positive definite
    /// (kg m^2 joint block, kg m joint-mode block, kg modal block).
    ///
    /// `a` = [theta1, theta2, q1..qn] (rad, rad, m), length d.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        a: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::error::guard(|| {
            let a = self.state(a, "a")?;
            let m = self.inner.mass_matrix(&a).map_err(PyFlexarmError::from)?;
            square(py, self.inner.dof(), m)
        })
    }

    /// Stiffness matrix K, shape (d, d): zero in the joint rows and columns, the
    /// modal stiffness (N/m) in the q block, so that the strain energy is 1/2 a^T K a.
    fn stiffness_matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::error::guard(|| {
            square(py, self.inner.dof(), self.inner.stiffness_matrix())
        })
    }

    /// Free Hamiltonian H(a, p) = 1/2 p^T M(a)^-1 p + V(a), J (paper eq. 8); V is the
    /// strain energy 1/2 q^T K q, plus gravity when `arm.gravity` > 0.
    ///
    /// `a` (rad, rad, m) and `p` (momenta, N m s, N m s, kg m/s), each length d.
    fn hamiltonian(&self, a: &Bound<'_, PyAny>, p: &Bound<'_, PyAny>) -> PyResult<f64> {
        crate::error::guard(|| {
            let a = self.state(a, "a")?;
            let p = vector(
                p,
                "p",
                self.inner.dof(),
                "momenta M(a) a_dot, one per coordinate",
            )?;
            let mut data = Data::new(&self.inner);
            Ok(self
                .inner
                .hamiltonian(&mut data, &a, &p)
                .map_err(PyFlexarmError::from)?)
        })
    }

    /// Tip position [X, Y] in the base frame, m, shape (2,), deflection included
    /// (paper eq. 12). `a` = [theta1, theta2, q1..qn], length d.
    fn tip_position<'py>(
        &self,
        py: Python<'py>,
        a: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::error::guard(|| {
            let a = self.state(a, "a")?;
            Ok(PyArray1::from_slice(py, &self.inner.tip_position(&a)))
        })
    }

    fn __repr__(&self) -> String {
        let b = self.inner.params.link2.boundary.name();
        format!(
            "Model(modes={}, dof={}, boundary={b:?})",
            self.inner.modes(),
            self.inner.dof()
        )
    }
}
