//! The press-and-track task (`flexarm/PressTrack-v0`, docs/gym.md): press the tip
//! on a circle about joint 1 with a set normal force F* while the tip tracks a
//! reference moving along the circle.
//!
//! [`PressTrackBatch`] holds N episodes ("slots") and steps the ones asked for
//! by one environment step each: [`PressTrackConfig::control_periods`] control
//! periods with the action held, the reward's parts averaged over them, the
//! termination rules checked at each period's end and the observation read at
//! the last one. N = 1 is the single environment. The episode's targets come
//! from its scenario (`controller.force_desired`, `controller.theta1_desired`,
//! `surface.radius`): what runs once per episode (drawing them, building the
//! scenario) is the caller's.
//!
//! The observation is built in one place, [`observe`]; its entries are
//! [`OBSERVATION_NAMES`], each scaled by [`PressTrackConfig::observation_scales`]
//! and clipped to [-1, 1].

use crate::constraint::Surface;
use crate::error::Error;
use crate::scenario::Scenario;
use crate::sim::{SensorReading, Simulator};
use std::fmt;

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
pub const OBS: usize = OBSERVATION_NAMES.len();

/// The per-step numbers of [`StepOutcome::info`], in order.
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

/// Length of [`StepOutcome::info`].
pub const INFO: usize = INFO_NAMES.len();

/// What a bad setting, a bad call or a failed build of the task is. The
/// simulator's own failures during a step are not errors: they end the episode
/// (`terminated`, [`StepOutcome::error`]).
#[derive(Clone, Debug, PartialEq)]
pub enum TaskError {
    /// A setting out of its range: its name, the value given, what is valid.
    Setting {
        /// The setting, e.g. `loss_time` or `action_scale[1]`.
        name: String,
        /// The value given, as text.
        value: String,
        /// What would be valid, e.g. "a finite number > 0".
        valid: &'static str,
    },
    /// An array of the wrong shape: what it is, the shape wanted and given.
    Shape {
        /// The array, e.g. `actions` or `mask`.
        what: &'static str,
        /// The shape wanted, e.g. "(16, 2)".
        expected: String,
        /// The shape given.
        got: String,
    },
    /// The scenario has no surface, or one other than a circle about joint 1.
    Surface(String),
    /// The circle is out of the undeformed arm's reach.
    Reach {
        /// The circle's radius, m.
        radius: f64,
        /// |l1 - l2|, m.
        min: f64,
        /// l1 + l2, m.
        max: f64,
    },
    /// Torque mode on a law that computes its own torques.
    TorqueModeLaw(String),
    /// A slot index past the last slot.
    SlotOutOfRange {
        /// The index given.
        slot: usize,
        /// The number of slots.
        num_envs: usize,
    },
    /// A step of a slot that was never reset.
    NotReset(usize),
    /// A step of a slot whose episode has ended.
    EpisodeEnded(usize),
    /// A non-finite action.
    NonFiniteAction {
        /// The slot.
        slot: usize,
        /// The action given.
        action: [f64; 2],
    },
    /// Building the episode's simulator failed (a core error: the scenario's).
    Core(Error),
    /// A worker thread panicked (a bug).
    Internal(String),
}

impl fmt::Display for TaskError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TaskError::Setting { name, value, valid } => write!(f, "{name} must be {valid}, got {value}"),
            TaskError::Shape { what, expected, got } => write!(f, "{what} must have shape {expected}, got {got}"),
            TaskError::Surface(msg) => f.write_str(msg),
            TaskError::Reach { radius, min, max } => {
                write!(f, "surface.radius = {radius} m is out of the arm's reach ({min} m ..= {max} m)")
            }
            TaskError::TorqueModeLaw(law) => {
                write!(f, "action_mode = \"torque\" needs controller.kind = \"external\", got the {law} law")
            }
            TaskError::SlotOutOfRange { slot, num_envs } => write!(f, "slot {slot} out of range (num_envs = {num_envs})"),
            TaskError::NotReset(slot) => write!(f, "slot {slot} has not been reset"),
            TaskError::EpisodeEnded(slot) => write!(f, "slot {slot}'s episode has ended: reset it first"),
            TaskError::NonFiniteAction { slot, action } => {
                write!(f, "actions[{slot}] must be finite, got [{}, {}]", action[0], action[1])
            }
            TaskError::Core(e) => write!(f, "{e}"),
            TaskError::Internal(msg) => write!(f, "internal error: {msg}"),
        }
    }
}

impl std::error::Error for TaskError {}

impl From<Error> for TaskError {
    fn from(e: Error) -> Self {
        TaskError::Core(e)
    }
}

/// What the action commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActionMode {
    /// A residual added to the scenario's law's torques (`control::Residual`).
    Residual,
    /// Plain torques, through the external law.
    Torque,
}

/// The settings every slot shares (the environment's kwargs, docs/gym.md).
#[derive(Clone, Debug, PartialEq)]
pub struct PressTrackConfig {
    /// Control periods per environment step (>= 1).
    pub control_periods: usize,
    /// Residual on the scenario's law, or plain torques.
    pub action_mode: ActionMode,
    /// N m per unit of action, per joint (> 0).
    pub action_scale: [f64; 2],
    /// Weights of the force, tracking, effort and vibration costs (>= 0).
    pub weights: [f64; 4],
    /// Normalisers of the force error (N), the tracking error (m) and the
    /// tip-deflection rate (m/s) in the costs (> 0).
    pub cost_scales: [f64; 3],
    /// Observation entry i is `(raw_i - observation_offsets[i]) /
    /// observation_scales[i]`, clipped to `[-observation_clip, observation_clip]`.
    pub observation_scales: [f64; OBS],
    /// The offsets of the observation (finite; zeros in `PressTrack-v0`).
    pub observation_offsets: [f64; OBS],
    /// The observation's bound (> 0; 1 in `PressTrack-v0`).
    pub observation_clip: f64,
    /// Reward added to every step (finite, >= 0; 0 in `PressTrack-v0`, 1 in
    /// `PressTrack-v1`, whose costs' weights sum to 1: every step's reward is in
    /// [0, 1], so ending an episode early never pays without a penalty).
    pub alive_reward: f64,
    /// Time off the surface after the first touch that ends the episode, s.
    pub loss_time: f64,
    /// Gap after the first touch that ends the episode, m.
    pub gap_limit: f64,
    /// Time by which the tip must have touched the surface, s, or the episode
    /// ends as lost (`None`: no deadline, as in `PressTrack-v0`). Without it, a
    /// policy paid for every step played (`alive_reward`) can keep its tip off
    /// the surface for the whole episode, where losing it cannot end the episode.
    pub touch_deadline: Option<f64>,
    /// Reward subtracted at termination; None: the weights' sum times the steps
    /// left (the worst cost of the rest of the episode).
    pub termination_penalty: Option<f64>,
    /// Steps of a full episode (>= 1).
    pub episode_steps: u64,
}

/// `v` finite and > 0, or the error naming `name`.
fn positive(name: impl Into<String>, v: f64) -> Result<(), TaskError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(TaskError::Setting { name: name.into(), value: v.to_string(), valid: "a finite number > 0" })
    }
}

impl PressTrackConfig {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), TaskError> {
        for (name, v) in [("control_periods", self.control_periods as u64), ("episode_steps", self.episode_steps)] {
            if v == 0 {
                return Err(TaskError::Setting { name: name.into(), value: "0".into(), valid: ">= 1" });
            }
        }
        for (i, v) in self.action_scale.iter().enumerate() {
            positive(format!("action_scale[{i}]"), *v)?;
        }
        for (i, v) in self.cost_scales.iter().enumerate() {
            positive(format!("cost_scales[{i}]"), *v)?;
        }
        for (i, w) in self.weights.iter().enumerate() {
            if !(w.is_finite() && *w >= 0.0) {
                return Err(TaskError::Setting { name: format!("weights[{i}]"), value: w.to_string(), valid: "finite and >= 0" });
            }
        }
        for (name, v) in OBSERVATION_NAMES.iter().zip(&self.observation_scales) {
            positive(format!("the observation scale of {name}"), *v)?;
        }
        for (name, v) in OBSERVATION_NAMES.iter().zip(&self.observation_offsets) {
            if !v.is_finite() {
                return Err(TaskError::Setting {
                    name: format!("the observation offset of {name}"),
                    value: v.to_string(),
                    valid: "a finite number",
                });
            }
        }
        positive("observation_clip", self.observation_clip)?;
        if !(self.alive_reward.is_finite() && self.alive_reward >= 0.0) {
            return Err(TaskError::Setting {
                name: "alive_reward".into(),
                value: self.alive_reward.to_string(),
                valid: "finite and >= 0",
            });
        }
        positive("loss_time", self.loss_time)?;
        positive("gap_limit", self.gap_limit)?;
        if let Some(d) = self.touch_deadline {
            positive("touch_deadline", d)?;
        }
        if let Some(p) = self.termination_penalty {
            if !(p.is_finite() && p >= 0.0) {
                return Err(TaskError::Setting {
                    name: "termination_penalty".into(),
                    value: p.to_string(),
                    valid: "finite and >= 0 (or None)",
                });
            }
        }
        Ok(())
    }

    /// The observation of `raw` (from [`observe`]): entry i less its offset,
    /// divided by its scale and clipped to the bound. (`x - 0.0` is `x` to the
    /// bit, signed zeros included: `PressTrack-v0`'s zero offsets change nothing.)
    pub fn scaled(&self, raw: &[f64; OBS]) -> [f32; OBS] {
        let mut out = [0.0f32; OBS];
        let c = self.observation_clip;
        for (i, o) in out.iter_mut().enumerate() {
            *o = ((raw[i] - self.observation_offsets[i]) / self.observation_scales[i]).clamp(-c, c) as f32;
        }
        out
    }
}

/// The bounded quadratic cost of a normalised error `x`: `x^2 / (1 + x^2)`, about
/// `x^2` for small errors, tending to 1 for large ones (so that one huge error,
/// an impact's force peak, does not swamp the return).
#[inline]
pub fn bounded_square(x: f64) -> f64 {
    let s = x * x;
    s / (1.0 + s)
}

/// The task of an episode, read from its scenario.
#[derive(Clone, Copy, Debug)]
pub struct Targets {
    /// The plant's surface: a circle about joint 1.
    pub surface: Surface,
    /// Its radius R, m.
    pub radius: f64,
    /// Set normal force F*, N.
    pub force: f64,
    /// theta1*(t) = offset + rate t, rad and rad/s.
    pub theta1_offset: f64,
    /// Rate of theta1*(t), rad/s.
    pub theta1_rate: f64,
    /// The undeformed arm's elbow with its tip on the circle, rad (positive branch).
    pub theta2_star: f64,
    /// The polar angle of that tip from link 1, rad: phi*(t) = theta1*(t) + beta.
    pub beta: f64,
}

impl Targets {
    /// The targets of `sc`: its set force, its reference theta1*(t) and its
    /// circle about joint 1 (the reference's geometry as
    /// [`crate::metrics::Task`] measures tracking against it: the same circle and
    /// beta).
    pub fn of(sc: &Scenario) -> Result<Self, TaskError> {
        let f = &sc.file;
        let surface = f
            .surface
            .surface()
            .ok_or_else(|| TaskError::Surface("the PressTrack task needs a surface (surface.shape = \"circle\")".into()))?;
        let Some(circle) = surface.centred() else {
            return Err(TaskError::Surface(format!(
                "the PressTrack task runs on a circle about joint 1 (surface.shape = \"circle\", center = [0, 0]); this surface is a {}",
                surface.describe()
            )));
        };
        let (l1, l2) = (f.arm.link1.length, f.arm.link2.length);
        let r = circle.radius;
        let z = (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(z > -1.0 && z < 1.0) {
            return Err(TaskError::Reach { radius: r, min: (l1 - l2).abs(), max: l1 + l2 });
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

    /// The tangential reference's arc length at `t`, m: s*(t) = R (theta1*(t) + beta).
    pub fn arc_reference(&self, t: f64) -> f64 {
        self.radius * (self.theta1_offset + self.theta1_rate * t + self.beta)
    }

    /// The reference's polar angle phi*(t) = s*(t) / R, rad (the drawing).
    pub fn reference_angle(&self, t: f64) -> f64 {
        self.arc_reference(t) / self.radius
    }

    /// The tracking error of the tip at `tip` at `t`, m: its arc length minus
    /// s*(t), the shortest way round (positive: the tip leads). The same
    /// figure as [`crate::metrics::Task::tracking_errors`] (docs/comparison.md), per
    /// sample.
    #[inline]
    pub fn tracking_error(&self, t: f64, tip: [f64; 2]) -> f64 {
        self.surface.arc_difference(self.surface.arc_length(tip), self.arc_reference(t))
    }
}

/// The unscaled observation of the episode of `sim` (targets `task`, last
/// action `last_action`) at the sensors `r` (docs/gym.md, "Observation"): the one
/// place the observation is built.
pub fn observe(sim: &Simulator, task: &Targets, last_action: [f64; 2], r: &SensorReading) -> [f64; OBS] {
    let m = sim.model();
    let t = r.t;
    let tip_v = m.tip_velocity(&r.a, &r.a_dot);
    let (normal, tangent) = task.surface.frame(r.tip);
    let base = sim.controller().base_torque().unwrap_or([0.0; 2]);
    let speed_desired = task.radius * task.theta1_rate;
    [
        r.normal_force - task.force,
        task.force,
        task.tracking_error(t, r.tip),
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
        last_action[0],
        last_action[1],
        t / sim.duration(),
        task.radius,
    ]
}

/// Indices into the raw observation that the reward and the termination read.
mod idx {
    pub const FORCE_ERROR: usize = 0;
    pub const FORCE_DESIRED: usize = 1;
    pub const TRACKING_ERROR: usize = 2;
    pub const GAP: usize = 5;
    pub const TIP_DEFLECTION_RATE: usize = 11;
    pub const IN_CONTACT: usize = 12;
}

/// What one step of one slot gives back.
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutcome {
    /// The observation at the step's end, scaled and clipped.
    pub obs: [f32; OBS],
    /// The step's reward: the sum of `info[0..5]`, plus the alive reward.
    pub reward: f64,
    /// The episode ended: the simulation failed or the tip lost the surface.
    pub terminated: bool,
    /// The episode reached its time limit.
    pub truncated: bool,
    /// The numbers of [`INFO_NAMES`], in order (bools as 0 or 1).
    pub info: [f64; INFO],
    /// The simulator's message when the simulation failed.
    pub error: Option<String>,
}

/// One episode in progress.
#[derive(Clone, Debug)]
pub struct Episode {
    sim: Simulator,
    task: Targets,
    /// Steps taken.
    steps: u64,
    /// Time off the surface since the last period that ended in contact (after
    /// the first touch), s.
    off_time: f64,
    /// The last action (clipped), unitless.
    last_action: [f64; 2],
    /// The last observation before scaling.
    raw: [f64; OBS],
    /// The same entries of the true state (equal to `raw` without `[sensors]`):
    /// what the reward, the termination and the info read.
    raw_true: [f64; OBS],
    /// Terminated or truncated: no more steps before a reset.
    done: bool,
}

impl Episode {
    /// A new episode of `sc` (its law with a residual in residual mode; the
    /// external law in torque mode) and its first raw observation.
    pub fn new(cfg: &PressTrackConfig, sc: &Scenario) -> Result<Self, TaskError> {
        let task = Targets::of(sc)?;
        let mut sim = match cfg.action_mode {
            ActionMode::Residual => Simulator::with_residual(sc)?,
            ActionMode::Torque => Simulator::new(sc)?,
        };
        let r = sim.sensors()?;
        if cfg.action_mode == ActionMode::Torque && !sim.controller().takes_commands() {
            return Err(TaskError::TorqueModeLaw(sim.controller().name().to_string()));
        }
        let raw = observe(&sim, &task, [0.0; 2], &r);
        let raw_true = if sim.measures() {
            let truth = sim.true_sensors()?;
            observe(&sim, &task, [0.0; 2], &truth)
        } else {
            raw
        };
        Ok(Self { sim, task, steps: 0, off_time: 0.0, last_action: [0.0; 2], raw, raw_true, done: false })
    }

    /// The episode's simulator.
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// The episode's targets.
    pub fn targets(&self) -> &Targets {
        &self.task
    }

    /// The last observation before scaling.
    pub fn raw_observation(&self) -> &[f64; OBS] {
        &self.raw
    }

    /// The last observation's entries of the true state, before scaling: what the
    /// reward, the termination and the info read (equal to
    /// [`Episode::raw_observation`] without `[sensors]`).
    pub fn raw_truth(&self) -> &[f64; OBS] {
        &self.raw_true
    }

    /// The episode has ended (terminated or truncated).
    pub fn done(&self) -> bool {
        self.done
    }

    /// One environment step: `cfg.control_periods` control periods with the
    /// action (clipped to [-1, 1]) held.
    pub fn step(&mut self, cfg: &PressTrackConfig, action: [f64; 2]) -> StepOutcome {
        let act = [action[0].clamp(-1.0, 1.0), action[1].clamp(-1.0, 1.0)];
        let tau = [act[0] * cfg.action_scale[0], act[1] * cfg.action_scale[1]];
        self.last_action = act;
        let effort = 0.5 * (act[0] * act[0] + act[1] * act[1]);
        let period = self.sim.period();
        let mut sums = [0.0f64; 4];
        let mut periods = 0usize;
        let mut error = None;
        let mut lost = false;
        let mut last_t = None;
        for _ in 0..cfg.control_periods {
            if self.sim.finished() {
                break;
            }
            let reading = self.sim.step_with_torque(tau).and_then(|_| self.sim.sensors());
            let r = match reading {
                Ok(r) => r,
                Err(e) => {
                    error = Some(format!("simulation stopped at t = {} s: {e}", crate::error::Time(self.sim.t())));
                    break;
                }
            };
            let raw = observe(&self.sim, &self.task, self.last_action, &r);
            // The reward and the loss of the surface judge the arm, not its
            // sensors: with `[sensors]` the observation is the measured sample and
            // they read the truth at the same instant; without, both are the truth.
            let truth = if self.sim.measures() {
                match self.sim.true_sensors() {
                    Ok(t) => Some(t),
                    Err(e) => {
                        error = Some(format!("simulation stopped at t = {} s: {e}", crate::error::Time(self.sim.t())));
                        break;
                    }
                }
            } else {
                None
            };
            let (judged, raw_true) = match &truth {
                Some(t) => (t, observe(&self.sim, &self.task, self.last_action, t)),
                None => (&r, raw),
            };
            // The costs at the period's end (docs/gym.md, "Reward").
            sums[0] += bounded_square(raw_true[idx::FORCE_ERROR] / cfg.cost_scales[0]);
            sums[1] += bounded_square(raw_true[idx::TRACKING_ERROR] / cfg.cost_scales[1]);
            sums[2] += effort;
            sums[3] += bounded_square(raw_true[idx::TIP_DEFLECTION_RATE] / cfg.cost_scales[2]);
            periods += 1;
            self.raw = raw;
            self.raw_true = raw_true;
            // Losing the surface: after the first touch; before it, only by
            // missing the touch deadline.
            if self.sim.stats().first_touch.is_some() {
                self.off_time = if judged.in_contact { 0.0 } else { self.off_time + period };
                if self.off_time > cfg.loss_time + 0.5 * period || raw_true[idx::GAP] > cfg.gap_limit {
                    lost = true;
                }
            } else if cfg.touch_deadline.is_some_and(|d| r.t > d + 0.5 * period) {
                lost = true;
            }
            last_t = Some(r.t);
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
        let mut reward = info[0] + info[1] + info[2] + info[3] + info[4];
        // Added only when set: -0.0 + 0.0 would turn PressTrack-v0's -0.0 into +0.0.
        if cfg.alive_reward != 0.0 {
            reward += cfg.alive_reward;
        }
        // The info's force, tracking error and contact: the truth's (as the reward).
        info[5] = self.raw_true[idx::FORCE_ERROR] + self.raw_true[idx::FORCE_DESIRED];
        info[6] = self.raw_true[idx::TRACKING_ERROR];
        info[7] = last_t.unwrap_or(self.sim.t());
        info[8] = self.raw_true[idx::IN_CONTACT];
        info[9] = if lost { 1.0 } else { 0.0 };
        StepOutcome { obs: cfg.scaled(&self.raw), reward, terminated, truncated, info, error }
    }
}

/// What a drawing of a slot needs (the Python package draws it).
#[derive(Clone, Debug, PartialEq)]
pub struct RenderState {
    /// The sensors now.
    pub sensors: SensorReading,
    /// The set force F*, N.
    pub force_desired: f64,
    /// The circle's radius R, m.
    pub surface_radius: f64,
    /// The reference's polar angle phi*(t), rad.
    pub reference_angle: f64,
    /// The torques held over the last period, N m.
    pub tau: [f64; 2],
    /// Link lengths l1, l2, m.
    pub lengths: [f64; 2],
}

/// N episodes stepped together (the engine of the Python package's
/// `flexarm.gym`; N = 1 is the single environment).
#[derive(Clone, Debug)]
pub struct PressTrackBatch {
    cfg: PressTrackConfig,
    slots: Vec<Option<Episode>>,
    threads: usize,
}

impl PressTrackBatch {
    /// `num_envs` empty slots with the settings `cfg`, stepped on `threads`
    /// worker threads (the results do not depend on it).
    pub fn new(num_envs: usize, cfg: PressTrackConfig, threads: usize) -> Result<Self, TaskError> {
        for (name, v) in [("num_envs", num_envs), ("threads", threads)] {
            if v == 0 {
                return Err(TaskError::Setting { name: name.into(), value: "0".into(), valid: ">= 1" });
            }
        }
        cfg.validate()?;
        Ok(Self { cfg, slots: vec![None; num_envs], threads })
    }

    /// The settings.
    pub fn config(&self) -> &PressTrackConfig {
        &self.cfg
    }

    /// Number of slots.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// `i` is a slot of this batch, or [`TaskError::SlotOutOfRange`].
    pub fn check_slot(&self, i: usize) -> Result<(), TaskError> {
        if i < self.slots.len() {
            Ok(())
        } else {
            Err(TaskError::SlotOutOfRange { slot: i, num_envs: self.slots.len() })
        }
    }

    /// Builds slot `i`'s episode from `sc` without installing it (the caller
    /// may build without a lock and [`PressTrackBatch::install`] after).
    pub fn build(&self, i: usize, sc: &Scenario) -> Result<Episode, TaskError> {
        self.check_slot(i)?;
        Episode::new(&self.cfg, sc)
    }

    /// Installs `ep` in slot `i` and returns its first observation.
    pub fn install(&mut self, i: usize, ep: Episode) -> Result<[f32; OBS], TaskError> {
        self.check_slot(i)?;
        let obs = self.cfg.scaled(&ep.raw);
        self.slots[i] = Some(ep);
        Ok(obs)
    }

    /// Starts slot `i`'s episode from `sc` and returns its first observation.
    pub fn reset(&mut self, i: usize, sc: &Scenario) -> Result<[f32; OBS], TaskError> {
        let ep = self.build(i, sc)?;
        self.install(i, ep)
    }

    /// Checks a step's arguments: `actions` (one per slot), `mask` (one per
    /// slot), every masked slot reset and not ended, its action finite.
    pub fn check_step(&self, actions: &[[f64; 2]], mask: &[bool]) -> Result<(), TaskError> {
        let n = self.slots.len();
        if actions.len() != n {
            return Err(TaskError::Shape { what: "actions", expected: format!("({n}, 2)"), got: format!("({}, 2)", actions.len()) });
        }
        if mask.len() != n {
            return Err(TaskError::Shape { what: "mask", expected: format!("({n},)"), got: format!("({},)", mask.len()) });
        }
        for i in (0..n).filter(|&i| mask[i]) {
            let a = actions[i];
            if !(a[0].is_finite() && a[1].is_finite()) {
                return Err(TaskError::NonFiniteAction { slot: i, action: a });
            }
            match &self.slots[i] {
                None => return Err(TaskError::NotReset(i)),
                Some(ep) if ep.done => return Err(TaskError::EpisodeEnded(i)),
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// Advances every slot with `mask[i]` by one environment step with
    /// `actions[i]`; `None` for the others. Checks everything
    /// ([`PressTrackBatch::check_step`]) before anything is stepped.
    pub fn step(&mut self, actions: &[[f64; 2]], mask: &[bool]) -> Result<Vec<Option<StepOutcome>>, TaskError> {
        self.check_step(actions, mask)?;
        step_slots(&self.cfg, self.threads, &mut self.slots, actions, mask)
    }

    /// Slot `i`'s episode, if it was reset.
    pub fn episode(&self, i: usize) -> Result<&Episode, TaskError> {
        self.check_slot(i)?;
        self.slots[i].as_ref().ok_or(TaskError::NotReset(i))
    }

    /// What slot `i`'s drawing needs.
    pub fn render_state(&mut self, i: usize) -> Result<RenderState, TaskError> {
        self.check_slot(i)?;
        let ep = self.slots[i].as_mut().ok_or(TaskError::NotReset(i))?;
        let sensors = ep.sim.sensors()?;
        let p = &ep.sim.model().params;
        Ok(RenderState {
            force_desired: ep.task.force,
            surface_radius: ep.task.radius,
            reference_angle: ep.task.reference_angle(sensors.t),
            tau: ep.sim.torque(),
            lengths: [p.link1.length, p.link2.length],
            sensors,
        })
    }
}

/// Steps the masked slots, on `threads` scoped threads (each takes a contiguous
/// block of slots; the slots share nothing, so the results do not depend on
/// the split).
fn step_slots(
    cfg: &PressTrackConfig,
    threads: usize,
    slots: &mut [Option<Episode>],
    acts: &[[f64; 2]],
    mask: &[bool],
) -> Result<Vec<Option<StepOutcome>>, TaskError> {
    let run = |slots: &mut [Option<Episode>], acts: &[[f64; 2]], mask: &[bool]| -> Vec<Option<StepOutcome>> {
        slots
            .iter_mut()
            .zip(acts)
            .zip(mask)
            .map(|((slot, a), &m)| if m { slot.as_mut().map(|ep| ep.step(cfg, *a)) } else { None })
            .collect()
    };
    let n = slots.len();
    let threads = threads.min(n);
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
            outs.extend(h.join().map_err(|_| TaskError::Internal("a stepping thread panicked".into()))?);
        }
        Ok(outs)
    })
}

#[cfg(test)]
mod tests;
