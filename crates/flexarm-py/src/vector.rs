//! The binding of the Gymnasium task `flexarm/PressTrack-v0` (`flexarm.gym`):
//! `flexarm._PressTrackBatch` wraps the core's
//! [`flexarm_core::tasks::press_track::PressTrackBatch`] (the control periods
//! of a step, the reward's parts, the observation and the termination rules),
//! converting NumPy arrays and releasing the GIL while the simulators run.
//! Errors map through `crate::error` (docs/gym.md defines the environment).

use crate::error::{guard, PyTaskError};
use crate::scenario::PyScenario;
use flexarm_core::tasks::press_track::{
    ActionMode, Episode, PressTrackBatch, PressTrackConfig, TaskError, INFO, INFO_NAMES, OBS, OBSERVATION_NAMES,
};
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArrayLike2, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// N episodes of `flexarm/PressTrack-v0`, stepped together (the engine of
/// `flexarm.gym`; not meant to be used directly).
///
/// `reset(i, scenario)` starts slot i's episode from the scenario the
/// environment built for it (its targets are the scenario's
/// `controller.force_desired`, `controller.theta1_desired` and `surface.radius`);
/// `step(actions, mask)` advances every slot of `mask` by one environment step in
/// one call, releasing the GIL.
#[pyclass(name = "_PressTrackBatch", module = "flexarm")]
pub struct PyPressTrackBatch {
    inner: PressTrackBatch,
}

/// The step's arrays: obs, reward, terminated, truncated, info, errors.
type StepArrays<'py> =
    (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Vec<Option<String>>);

#[pymethods]
impl PyPressTrackBatch {
    /// `num_envs` empty slots with the settings of the environment (docs/gym.md).
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (num_envs, *, control_periods, residual, action_scale, weights, cost_scales, observation_scales, loss_time, gap_limit, termination_penalty, episode_steps, threads = 1, observation_offsets = None, observation_clip = 1.0, alive_reward = 0.0, touch_deadline = None))]
    fn new(
        num_envs: usize,
        control_periods: usize,
        residual: bool,
        action_scale: [f64; 2],
        weights: [f64; 4],
        cost_scales: [f64; 3],
        observation_scales: Vec<f64>,
        loss_time: f64,
        gap_limit: f64,
        termination_penalty: Option<f64>,
        episode_steps: u64,
        threads: usize,
        observation_offsets: Option<Vec<f64>>,
        observation_clip: f64,
        alive_reward: f64,
        touch_deadline: Option<f64>,
    ) -> PyResult<Self> {
        guard(|| {
            let table = |what: &'static str, v: Vec<f64>| -> Result<[f64; OBS], PyTaskError> {
                let n = v.len();
                v.try_into().map_err(|_| PyTaskError(TaskError::Shape { what, expected: format!("({OBS},)"), got: format!("({n},)") }))
            };
            let observation_scales = table("observation_scales", observation_scales)?;
            let observation_offsets = table("observation_offsets", observation_offsets.unwrap_or_else(|| vec![0.0; OBS]))?;
            let action_mode = if residual { ActionMode::Residual } else { ActionMode::Torque };
            let cfg = PressTrackConfig {
                control_periods,
                action_mode,
                action_scale,
                weights,
                cost_scales,
                observation_scales,
                observation_offsets,
                observation_clip,
                alive_reward,
                loss_time,
                gap_limit,
                touch_deadline,
                termination_penalty,
                episode_steps,
            };
            Ok(Self { inner: PressTrackBatch::new(num_envs, cfg, threads).map_err(PyTaskError)? })
        })
    }

    /// The observation's entry names, in order.
    #[staticmethod]
    fn observation_names() -> Vec<&'static str> {
        OBSERVATION_NAMES.to_vec()
    }

    /// The names of the columns of `step`'s info array, in order.
    #[staticmethod]
    fn info_names() -> Vec<&'static str> {
        INFO_NAMES.to_vec()
    }

    /// Number of slots.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Starts slot `i`'s episode from `scenario` (a circle about joint 1; its
    /// law with a residual, or `controller.kind = "external"` for plain torques)
    /// and returns the first observation, float32, shape (19,). Releases the GIL
    /// while the simulator is built.
    fn reset<'py>(&mut self, py: Python<'py>, i: usize, scenario: &Bound<'py, PyScenario>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        guard(|| {
            let sc = &scenario.get().inner;
            self.inner.check_slot(i).map_err(PyTaskError)?;
            let cfg = self.inner.config();
            let ep = py.detach(|| Episode::new(cfg, sc)).map_err(PyTaskError)?;
            Ok(PyArray1::from_slice(py, &self.inner.install(i, ep).map_err(PyTaskError)?))
        })
    }

    /// Advances every slot with `mask[i]` (all when None) by one environment step
    /// with `actions[i]` (shape (num_envs, 2), clipped to [-1, 1]) and returns
    /// `(obs, reward, terminated, truncated, info, errors)`: obs float32 (N, 19),
    /// reward float64 (N,), terminated and truncated bool (N,), info float64
    /// (N, 10) (columns `info_names()`), errors a list of N `str | None` (the
    /// simulator's message where it failed). Rows outside the mask are zeros.
    /// Raises ValueError for a non-finite action, a slot never reset or one whose
    /// episode ended, before anything is stepped.
    #[pyo3(signature = (actions, mask = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyArrayLike2<'py, f64, AllowTypeChange>,
        mask: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<StepArrays<'py>> {
        guard(|| {
            let n = self.inner.num_envs();
            let a = actions.as_array();
            if a.ncols() != 2 {
                let got = format!("({}, {})", a.nrows(), a.ncols());
                Err(PyTaskError(TaskError::Shape { what: "actions", expected: format!("({n}, 2)"), got }))?;
            }
            let acts: Vec<[f64; 2]> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
            let mask: Vec<bool> = mask.map_or_else(|| vec![true; n], |m| m.as_array().iter().copied().collect());
            let inner = &mut self.inner;
            let outs = py.detach(|| inner.step(&acts, &mask)).map_err(PyTaskError)?;
            let mut obs = Array2::<f32>::zeros((n, OBS));
            let mut info = Array2::<f64>::zeros((n, INFO));
            let mut reward = vec![0.0; n];
            let mut terminated = vec![false; n];
            let mut truncated = vec![false; n];
            let mut errors = vec![None; n];
            for (i, o) in outs.into_iter().enumerate() {
                let Some(o) = o else { continue };
                obs.row_mut(i).iter_mut().zip(o.obs).for_each(|(x, v)| *x = v);
                info.row_mut(i).iter_mut().zip(o.info).for_each(|(x, v)| *x = v);
                (reward[i], terminated[i], truncated[i], errors[i]) = (o.reward, o.terminated, o.truncated, o.error);
            }
            Ok((
                obs.into_pyarray(py).into_any(),
                PyArray1::from_vec(py, reward).into_any(),
                PyArray1::from_vec(py, terminated).into_any(),
                PyArray1::from_vec(py, truncated).into_any(),
                info.into_pyarray(py).into_any(),
                errors,
            ))
        })
    }

    /// What slot `i`'s drawing needs, as a dict: `t` (s), `a` (d,), `tip` (2,) m,
    /// `normal_force` N, `in_contact`, `force_desired` N, `surface_radius` m,
    /// `reference_angle` rad (the polar angle phi*(t) of the tangential
    /// reference), `tau` (2,) N m (held over the last period), `l1`, `l2` m.
    fn render_state<'py>(&mut self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let s = self.inner.render_state(i).map_err(PyTaskError)?;
            let d = PyDict::new(py);
            d.set_item("t", s.sensors.t)?;
            d.set_item("a", PyArray1::from_slice(py, &s.sensors.a))?;
            d.set_item("tip", PyArray1::from_slice(py, &s.sensors.tip))?;
            d.set_item("normal_force", s.sensors.normal_force)?;
            d.set_item("in_contact", s.sensors.in_contact)?;
            d.set_item("force_desired", s.force_desired)?;
            d.set_item("surface_radius", s.surface_radius)?;
            d.set_item("reference_angle", s.reference_angle)?;
            d.set_item("tau", PyArray1::from_slice(py, &s.tau))?;
            d.set_item("l1", s.lengths[0])?;
            d.set_item("l2", s.lengths[1])?;
            Ok(d)
        })
    }

    fn __repr__(&self) -> String {
        format!("_PressTrackBatch(num_envs={}, control_periods={})", self.inner.num_envs(), self.inner.config().control_periods)
    }
}
