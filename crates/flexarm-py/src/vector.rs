//! The stepping of the Gymnasium environment `flexarm/PressTrack-v0`
//! (`flexarm.gym`): N simulators advanced by one environment step each in one
//! call, with the GIL released.
//!
//! One code path serves the single environment (N = 1) and the native vector
//! environment: the control periods of a step, the reward's parts, the
//! observation and the termination rules are all computed here, so the two give
//! the same numbers to the bit, and a step costs one call from Python instead
//! of `k` `Simulator.step` calls plus the arithmetic in NumPy. What stays in
//! Python (`flexarm/gym/`) is what runs once per episode (drawing the targets,
//! building the scenario with `Scenario.replace`), the spaces, the info dicts
//! and the drawing. docs/gym.md defines the environment.

use crate::error::PyFlexarmError;
use crate::scenario::PyScenario;
use flexarm_core::constraint::Surface;
use flexarm_core::sim::{SensorReading, Simulator};
use flexarm_core::Scenario;
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArrayLike2, PyReadonlyArray1};
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The observation's entries in order (docs/gym.md gives units and scales).
pub const OBSERVATION_NAMES: [&str; 19] = [
    "force_error",
    "force_desired",
    "tracking_error",
    "speed_error",
    "speed_desired",
    "gap",
    "gap_rate",
    "elbow_error",
    "theta1_rate",
    "theta2_rate",
    "tip_deflection",
    "tip_deflection_rate",
    "in_contact",
    "base_torque1",
    "base_torque2",
    "last_action1",
    "last_action2",
    "time_fraction",
    "surface_radius",
];

/// Length of the observation.
const OBS: usize = OBSERVATION_NAMES.len();

/// The per-step numbers behind the info dict, in order (`INFO_NAMES`).
pub const INFO_NAMES: [&str; 10] = [
    "reward_force",
    "reward_tracking",
    "reward_effort",
    "reward_vibration",
    "termination_penalty",
    "normal_force",
    "tracking_error",
    "t",
    "in_contact",
    "lost_surface",
];

const INFO: usize = INFO_NAMES.len();

/// The bounded quadratic cost of a normalised error `x`: `x^2 / (1 + x^2)`, about
/// `x^2` for small errors, tending to 1 for large ones (so that one huge error,
/// an impact's force peak, does not swamp the return).
#[inline]
fn bounded_square(x: f64) -> f64 {
    let s = x * x;
    s / (1.0 + s)
}

/// The settings every slot shares (the environment's kwargs).
#[derive(Clone, Debug)]
struct Config {
    /// Control periods per environment step.
    periods: usize,
    /// Residual on the scenario's law (true) or plain torques (the external law).
    residual: bool,
    /// N m per unit of action, per joint.
    action_scale: [f64; 2],
    /// Weights of the force, tracking, effort and vibration costs.
    weights: [f64; 4],
    /// Normalisers of the force error (N), tracking error (m) and tip-deflection
    /// rate (m/s) in the costs.
    cost_scales: [f64; 3],
    /// Observation entry i is `raw_i / observation_scales[i]`, clipped to [-1, 1].
    observation_scales: [f64; OBS],
    /// Time off the surface after the first touch that ends the episode, s.
    loss_time: f64,
    /// Gap after the first touch that ends the episode, m.
    gap_limit: f64,
    /// Reward subtracted at termination; None: the weights' sum times the steps
    /// left (the worst cost of the rest of the episode).
    termination_penalty: Option<f64>,
    /// Steps of a full episode.
    episode_steps: u64,
    /// Worker threads for the slots of one call.
    threads: usize,
}

/// The task of an episode, read from its scenario.
#[derive(Clone, Copy, Debug)]
struct Task {
    /// The plant's surface: a circle about joint 1.
    surface: Surface,
    /// Its radius, m.
    radius: f64,
    /// Set normal force F*, N.
    force: f64,
    /// theta1*(t) = offset + rate t, rad and rad/s.
    theta1_offset: f64,
    theta1_rate: f64,
    /// The undeformed arm's elbow with its tip on the circle, rad (positive branch).
    theta2_star: f64,
    /// The polar angle of that tip from link 1, rad: phi*(t) = theta1*(t) + beta.
    beta: f64,
}

impl Task {
    fn from_scenario(sc: &Scenario) -> PyResult<Self> {
        let f = &sc.file;
        let surface = f.surface.surface().ok_or_else(|| PyValueError::new_err("the PressTrack task needs a surface (surface.shape = \"circle\")"))?;
        let Some(circle) = surface.centred() else {
            return Err(PyValueError::new_err(format!(
                "the PressTrack task runs on a circle about joint 1 (surface.shape = \"circle\", center = [0, 0]); this surface is a {}",
                surface.describe()
            )));
        };
        let (l1, l2) = (f.arm.link1.length, f.arm.link2.length);
        let r = circle.radius;
        let z = (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(z > -1.0 && z < 1.0) {
            return Err(PyValueError::new_err(format!("surface.radius = {r} m is out of the arm's reach ({} m ..= {} m)", (l1 - l2).abs(), l1 + l2)));
        }
        let theta2_star = z.acos();
        let beta = (l2 * theta2_star.sin()).atan2(l1 + l2 * theta2_star.cos());
        let k = &f.controller;
        Ok(Self {
            surface,
            radius: r,
            force: k.force_desired,
            theta1_offset: k.theta1_desired.offset,
            theta1_rate: k.theta1_desired.rate,
            theta2_star,
            beta,
        })
    }

    /// The tangential reference's arc length at `t`, m.
    fn arc_reference(&self, t: f64) -> f64 {
        self.radius * (self.theta1_offset + self.theta1_rate * t + self.beta)
    }
}

/// One episode in progress.
#[derive(Clone, Debug)]
struct Episode {
    sim: Simulator,
    task: Task,
    /// Steps taken.
    steps: u64,
    /// Time off the surface since the last period that ended in contact (after
    /// the first touch), s.
    off_time: f64,
    /// The last action (clipped), unitless.
    last_action: [f64; 2],
    /// The last observation before scaling.
    raw: [f64; OBS],
    /// Terminated or truncated: no more steps before a reset.
    done: bool,
}

/// What one step of one slot gives back.
#[derive(Clone, Debug)]
struct StepOut {
    obs: [f32; OBS],
    reward: f64,
    terminated: bool,
    truncated: bool,
    info: [f64; INFO],
    error: Option<String>,
}

impl Episode {
    /// The unscaled observation at the sensors `r` (docs/gym.md, "Observation").
    fn observe(&self, r: &SensorReading) -> [f64; OBS] {
        let m = self.sim.model();
        let task = &self.task;
        let t = r.t;
        let tip_v = m.tip_velocity(&r.a, &r.a_dot);
        let (normal, tangent) = task.surface.frame(r.tip);
        let s = task.surface.arc_length(r.tip);
        let base = self.sim.controller().base_torque().unwrap_or([0.0; 2]);
        let speed_desired = task.radius * task.theta1_rate;
        [
            r.normal_force - task.force,
            task.force,
            task.surface.arc_difference(s, task.arc_reference(t)),
            tangent[0] * tip_v[0] + tangent[1] * tip_v[1] - speed_desired,
            speed_desired,
            task.surface.distance(r.tip),
            normal[0] * tip_v[0] + normal[1] * tip_v[1],
            r.a[1] - task.theta2_star,
            r.a_dot[0],
            r.a_dot[1],
            r.tip_deflection,
            m.tip_deflection(&r.a_dot),
            if r.in_contact { 1.0 } else { 0.0 },
            base[0],
            base[1],
            self.last_action[0],
            self.last_action[1],
            t / self.sim.duration(),
            task.radius,
        ]
    }

    fn scaled(cfg: &Config, raw: &[f64; OBS]) -> [f32; OBS] {
        let mut out = [0.0f32; OBS];
        for i in 0..OBS {
            out[i] = (raw[i] / cfg.observation_scales[i]).clamp(-1.0, 1.0) as f32;
        }
        out
    }

    /// One environment step: `cfg.periods` control periods with the action held.
    fn step(&mut self, cfg: &Config, action: [f64; 2]) -> StepOut {
        let act = [action[0].clamp(-1.0, 1.0), action[1].clamp(-1.0, 1.0)];
        let tau = [act[0] * cfg.action_scale[0], act[1] * cfg.action_scale[1]];
        self.last_action = act;
        let effort = 0.5 * (act[0] * act[0] + act[1] * act[1]);
        let period = self.sim.period();
        let mut sums = [0.0f64; 4];
        let mut periods = 0usize;
        let mut error = None;
        let mut lost = false;
        let mut last = None;
        for _ in 0..cfg.periods {
            if self.sim.finished() {
                break;
            }
            let reading = self.sim.step_with_torque(tau).and_then(|_| self.sim.sensors());
            let r = match reading {
                Ok(r) => r,
                Err(e) => {
                    error = Some(format!("simulation stopped at t = {} s: {e}", flexarm_core::error::Time(self.sim.t())));
                    break;
                }
            };
            let raw = self.observe(&r);
            // The costs at the period's end (docs/gym.md, "Reward").
            sums[0] += bounded_square(raw[0] / cfg.cost_scales[0]);
            sums[1] += bounded_square(raw[2] / cfg.cost_scales[1]);
            sums[2] += effort;
            sums[3] += bounded_square(raw[11] / cfg.cost_scales[2]);
            periods += 1;
            self.raw = raw;
            // Losing the surface: only after the first touch.
            if self.sim.stats().first_touch.is_some() {
                self.off_time = if r.in_contact { 0.0 } else { self.off_time + period };
                if self.off_time > cfg.loss_time + 0.5 * period || raw[5] > cfg.gap_limit {
                    lost = true;
                }
            }
            last = Some(r);
            if lost {
                break;
            }
        }
        // The log is not read here: keep it from growing.
        self.sim.clear_log();
        self.steps += 1;
        let terminated = error.is_some() || lost;
        let truncated = !terminated && self.sim.finished();
        self.done = terminated || truncated;
        let mut info = [0.0; INFO];
        let n = periods.max(1) as f64;
        for i in 0..4 {
            info[i] = -cfg.weights[i] * sums[i] / n;
        }
        let penalty = if terminated {
            cfg.termination_penalty
                .unwrap_or_else(|| cfg.weights.iter().sum::<f64>() * cfg.episode_steps.saturating_sub(self.steps) as f64)
        } else {
            0.0
        };
        info[4] = -penalty;
        let reward = info[0] + info[1] + info[2] + info[3] + info[4];
        info[5] = self.raw[0] + self.raw[1];
        info[6] = self.raw[2];
        info[7] = last.as_ref().map_or(self.sim.t(), |r| r.t);
        info[8] = self.raw[12];
        info[9] = if lost { 1.0 } else { 0.0 };
        StepOut { obs: Self::scaled(cfg, &self.raw), reward, terminated, truncated, info, error }
    }
}

/// A float setting: finite and > 0.
fn positive(name: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!("{name} must be a finite number > 0, got {v}")))
    }
}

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
    cfg: Config,
    slots: Vec<Option<Episode>>,
}

#[pymethods]
impl PyPressTrackBatch {
    /// `num_envs` empty slots with the settings of the environment (docs/gym.md).
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (num_envs, *, control_periods, residual, action_scale, weights, cost_scales, observation_scales, loss_time, gap_limit, termination_penalty, episode_steps, threads = 1))]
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
    ) -> PyResult<Self> {
        crate::error::guard(|| {
            if num_envs == 0 || control_periods == 0 || episode_steps == 0 || threads == 0 {
                return Err(PyValueError::new_err("num_envs, control_periods, episode_steps and threads must be >= 1"));
            }
            for (i, v) in action_scale.iter().enumerate() {
                positive(&format!("action_scale[{i}]"), *v)?;
            }
            for (i, v) in cost_scales.iter().enumerate() {
                positive(&format!("cost_scales[{i}]"), *v)?;
            }
            if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
                return Err(PyValueError::new_err(format!("the reward weights must be finite and >= 0, got {w}")));
            }
            let scales: [f64; OBS] = observation_scales
                .try_into()
                .map_err(|v: Vec<f64>| PyValueError::new_err(format!("observation_scales must have {OBS} entries, got {}", v.len())))?;
            for (name, v) in OBSERVATION_NAMES.iter().zip(&scales) {
                positive(&format!("the observation scale of {name}"), *v)?;
            }
            positive("loss_time", loss_time)?;
            positive("gap_limit", gap_limit)?;
            if let Some(p) = termination_penalty {
                if !(p.is_finite() && p >= 0.0) {
                    return Err(PyValueError::new_err(format!("termination_penalty must be finite and >= 0 (or None), got {p}")));
                }
            }
            let cfg = Config {
                periods: control_periods,
                residual,
                action_scale,
                weights,
                cost_scales,
                observation_scales: scales,
                loss_time,
                gap_limit,
                termination_penalty,
                episode_steps,
                threads,
            };
            Ok(Self { cfg, slots: vec![None; num_envs] })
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
        self.slots.len()
    }

    /// Starts slot `i`'s episode from `scenario` (a circle about joint 1; its
    /// law with a residual, or `controller.kind = "external"` for plain torques)
    /// and returns the first observation, float32, shape (19,). Releases the GIL
    /// while the simulator is built.
    fn reset<'py>(&mut self, py: Python<'py>, i: usize, scenario: &Bound<'py, PyScenario>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        crate::error::guard(|| {
            let n = self.slots.len();
            let slot = self.slots.get_mut(i).ok_or_else(|| PyIndexError::new_err(format!("slot {i} out of range (num_envs = {n})")))?;
            let sc = &scenario.get().inner;
            let task = Task::from_scenario(sc)?;
            let residual = self.cfg.residual;
            let built = py.detach(|| {
                let mut sim = if residual { Simulator::with_residual(sc)? } else { Simulator::new(sc)? };
                let r = sim.sensors()?;
                Ok::<_, flexarm_core::Error>((sim, r))
            });
            let (sim, r) = built.map_err(PyFlexarmError::from)?;
            if !residual && !sim.controller().takes_commands() {
                return Err(PyValueError::new_err(format!(
                    "action_mode = \"torque\" needs controller.kind = \"external\", got the {} law",
                    sim.controller().name()
                )));
            }
            let mut ep = Episode { sim, task, steps: 0, off_time: 0.0, last_action: [0.0; 2], raw: [0.0; OBS], done: false };
            ep.raw = ep.observe(&r);
            let obs = Episode::scaled(&self.cfg, &ep.raw);
            *slot = Some(ep);
            Ok(PyArray1::from_slice(py, &obs))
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
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyArrayLike2<'py, f64, AllowTypeChange>,
        mask: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Vec<Option<String>>)> {
        crate::error::guard(|| {
            let n = self.slots.len();
            let actions = actions.as_array();
            if actions.shape() != [n, 2] {
                return Err(PyValueError::new_err(format!("actions must have shape ({n}, 2), got {:?}", actions.shape())));
            }
            let mask: Vec<bool> = match &mask {
                Some(m) => {
                    let m = m.as_array();
                    if m.len() != n {
                        return Err(PyValueError::new_err(format!("mask must have shape ({n},), got ({},)", m.len())));
                    }
                    m.iter().copied().collect()
                }
                None => vec![true; n],
            };
            let mut acts = vec![[0.0; 2]; n];
            for i in 0..n {
                if !mask[i] {
                    continue;
                }
                let a = [actions[[i, 0]], actions[[i, 1]]];
                if !(a[0].is_finite() && a[1].is_finite()) {
                    return Err(PyValueError::new_err(format!("actions[{i}] must be finite, got [{}, {}]", a[0], a[1])));
                }
                match &self.slots[i] {
                    None => return Err(PyValueError::new_err(format!("slot {i} has not been reset"))),
                    Some(ep) if ep.done => return Err(PyValueError::new_err(format!("slot {i}'s episode has ended: reset it first"))),
                    Some(_) => {}
                }
                acts[i] = a;
            }
            let cfg = &self.cfg;
            let slots = &mut self.slots;
            let outs = py.detach(|| step_slots(cfg, slots, &acts, &mask)).map_err(PyRuntimeError::new_err)?;
            let mut obs = Array2::<f32>::zeros((n, OBS));
            let mut info = Array2::<f64>::zeros((n, INFO));
            let mut reward = vec![0.0; n];
            let mut terminated = vec![false; n];
            let mut truncated = vec![false; n];
            let mut errors = vec![None; n];
            for (i, o) in outs.into_iter().enumerate() {
                let Some(o) = o else { continue };
                for j in 0..OBS {
                    obs[[i, j]] = o.obs[j];
                }
                for j in 0..INFO {
                    info[[i, j]] = o.info[j];
                }
                reward[i] = o.reward;
                terminated[i] = o.terminated;
                truncated[i] = o.truncated;
                errors[i] = o.error;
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
        crate::error::guard(|| {
            let n = self.slots.len();
            let ep = self
                .slots
                .get_mut(i)
                .ok_or_else(|| PyIndexError::new_err(format!("slot {i} out of range (num_envs = {n})")))?
                .as_mut()
                .ok_or_else(|| PyValueError::new_err(format!("slot {i} has not been reset")))?;
            let r = ep.sim.sensors().map_err(PyFlexarmError::from)?;
            let d = PyDict::new(py);
            d.set_item("t", r.t)?;
            d.set_item("a", PyArray1::from_slice(py, &r.a))?;
            d.set_item("tip", PyArray1::from_slice(py, &r.tip))?;
            d.set_item("normal_force", r.normal_force)?;
            d.set_item("in_contact", r.in_contact)?;
            d.set_item("force_desired", ep.task.force)?;
            d.set_item("surface_radius", ep.task.radius)?;
            d.set_item("reference_angle", ep.task.arc_reference(r.t) / ep.task.radius)?;
            d.set_item("tau", PyArray1::from_slice(py, &ep.sim.torque()))?;
            let p = &ep.sim.model().params;
            d.set_item("l1", p.link1.length)?;
            d.set_item("l2", p.link2.length)?;
            Ok(d)
        })
    }

    fn __repr__(&self) -> String {
        format!("_PressTrackBatch(num_envs={}, control_periods={})", self.slots.len(), self.cfg.periods)
    }
}

/// Steps the masked slots, on `cfg.threads` scoped threads (each takes a
/// contiguous block of slots; the slots share nothing, so the results do not
/// depend on the split).
fn step_slots(cfg: &Config, slots: &mut [Option<Episode>], acts: &[[f64; 2]], mask: &[bool]) -> Result<Vec<Option<StepOut>>, String> {
    let run = |slots: &mut [Option<Episode>], acts: &[[f64; 2]], mask: &[bool]| -> Vec<Option<StepOut>> {
        slots
            .iter_mut()
            .zip(acts)
            .zip(mask)
            .map(|((slot, a), &m)| if m { slot.as_mut().map(|ep| ep.step(cfg, *a)) } else { None })
            .collect()
    };
    let n = slots.len();
    let threads = cfg.threads.min(n);
    if threads <= 1 {
        return Ok(run(slots, acts, mask));
    }
    let chunk = n.div_ceil(threads);
    std::thread::scope(|scope| {
        let handles: Vec<_> = slots
            .chunks_mut(chunk)
            .zip(acts.chunks(chunk))
            .zip(mask.chunks(chunk))
            .map(|((s, a), m)| scope.spawn(move || run(s, a, m)))
            .collect();
        let mut outs = Vec::with_capacity(n);
        for h in handles {
            outs.extend(h.join().map_err(|_| "internal error: a stepping thread panicked".to_string())?);
        }
        Ok(outs)
    })
}
