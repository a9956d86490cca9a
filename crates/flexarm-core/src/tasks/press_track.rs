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
mod tests {
    use super::*;

    /// The paper's arm on a circle of 0.5 m, the tip 2 mm outside it at rest,
    /// F* = 1.5 N, a reference at 0.2 m/s, 1 s (the Python package's
    /// `PAPER_CASE` with one episode's edits).
    fn scenario(kind: &str, surface: &str) -> Scenario {
        let (l1, l2, r, gap) = (0.5f64, 0.5f64, 0.5f64, 0.002f64);
        let r0 = r + gap;
        let theta2 = ((r0 * r0 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).acos();
        let elbow = ((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).acos();
        let phi0 = (l2 * theta2.sin()).atan2(l1 + l2 * theta2.cos());
        let beta = (l2 * elbow.sin()).atan2(l1 + l2 * elbow.cos());
        let text = format!(
            r#"
[arm.link1]
mass = 10.0
length = 0.5
inertia = 1.6
com = 0.25
[arm.link2]
length = 0.5
density = 2800.0
area = 1.43e-4
area_moment = 4.77e-11
youngs_modulus = 70.0e9
tip_mass = 0.02
modes = 2
boundary = "clamped-mass"
[surface]
{surface}
side = "outside"
[contact]
model = "rigid"
[controller]
kind = "{kind}"
rate_hz = 1000.0
force_desired = 1.5
theta1_desired = {{ offset = {}, rate = {} }}
[initial]
theta = [0.0, {theta2}]
[sim]
duration = 1.0
integrator = "rk45"
rtol = 1.0e-8
atol = 1.0e-10
log_rate_hz = 10.0
"#,
            phi0 - beta,
            0.2 / r
        );
        Scenario::parse(&text, None).expect("the test scenario parses")
    }

    const CIRCLE: &str = "shape = \"circle\"\nradius = 0.5";

    fn config(mode: ActionMode) -> PressTrackConfig {
        PressTrackConfig {
            control_periods: 10,
            action_mode: mode,
            action_scale: [2.0, 0.5],
            weights: [1.0, 1.0, 0.1, 0.1],
            cost_scales: [1.0, 0.01, 0.05],
            observation_scales: [5.0, 5.0, 0.1, 1.0, 1.0, 0.1, 1.0, 1.0, 5.0, 5.0, 0.1, 1.0, 1.0, 20.0, 5.0, 1.0, 1.0, 1.0, 1.0],
            observation_offsets: [0.0; OBS],
            observation_clip: 1.0,
            alive_reward: 0.0,
            loss_time: 0.1,
            gap_limit: 0.02,
            touch_deadline: None,
            termination_penalty: None,
            episode_steps: 100,
        }
    }

    #[test]
    fn a_bad_setting_is_a_typed_error_naming_it_and_its_range() {
        let mut c = config(ActionMode::Residual);
        c.loss_time = -1.0;
        let e = c.validate().unwrap_err();
        assert_eq!(e, TaskError::Setting { name: "loss_time".into(), value: "-1".into(), valid: "a finite number > 0" });
        assert_eq!(e.to_string(), "loss_time must be a finite number > 0, got -1");
        let mut c = config(ActionMode::Residual);
        c.observation_scales[2] = f64::NAN;
        assert!(c.validate().unwrap_err().to_string().starts_with("the observation scale of tracking_error must be"));
        let mut c = config(ActionMode::Residual);
        c.weights[3] = -0.1;
        assert!(matches!(c.validate(), Err(TaskError::Setting { ref name, .. }) if name == "weights[3]"));
        assert!(matches!(PressTrackBatch::new(0, config(ActionMode::Residual), 1), Err(TaskError::Setting { .. })));
    }

    #[test]
    fn calls_out_of_order_and_wrong_surfaces_are_refused_before_anything_runs() {
        let mut b = PressTrackBatch::new(2, config(ActionMode::Residual), 1).unwrap();
        assert_eq!(b.step(&[[0.0; 2]; 2], &[true, false]).unwrap_err(), TaskError::NotReset(0));
        assert_eq!(b.reset(2, &scenario("hybrid", CIRCLE)).unwrap_err(), TaskError::SlotOutOfRange { slot: 2, num_envs: 2 });
        let off_centre = "shape = \"circle\"\nradius = 0.5\ncenter = [0.0, -0.01]";
        assert!(matches!(b.reset(0, &scenario("hybrid", off_centre)), Err(TaskError::Surface(_))));
        b.reset(0, &scenario("hybrid", CIRCLE)).unwrap();
        let bad = b.step(&[[f64::NAN, 0.0], [0.0; 2]], &[true, false]).unwrap_err();
        assert!(matches!(bad, TaskError::NonFiniteAction { slot: 0, .. }));
        assert!(matches!(b.step(&[[0.0; 2]], &[true]), Err(TaskError::Shape { what: "actions", .. })));
        let mut t = PressTrackBatch::new(1, config(ActionMode::Torque), 1).unwrap();
        assert_eq!(t.reset(0, &scenario("hybrid", CIRCLE)).unwrap_err(), TaskError::TorqueModeLaw("hybrid".into()));
    }

    /// A zero residual is the base law to the bit, so the reward's parts and
    /// the observation can be recomputed from a plain run of the hybrid law,
    /// read period by period: the force and tracking parts from the sensors
    /// (the tracking error as `metrics::arc_errors` defines it on the circle),
    /// and the episode truncates at its time limit.
    #[test]
    fn a_zero_action_scores_the_base_law_recomputed_from_a_plain_run() {
        let sc = scenario("hybrid", CIRCLE);
        let cfg = config(ActionMode::Residual);
        let mut b = PressTrackBatch::new(1, cfg.clone(), 1).unwrap();
        b.reset(0, &sc).unwrap();
        let mut plain = Simulator::new(&sc).unwrap();
        let task = Targets::of(&sc).unwrap();
        let (r, l1, l2) = (0.5f64, 0.5f64, 0.5f64);
        let elbow = ((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).acos();
        let beta = (l2 * elbow.sin()).atan2(l1 + l2 * elbow.cos());
        let mut touched = false;
        for step in 1..=100u64 {
            let out = b.step(&[[0.0; 2]], &[true]).unwrap().pop().unwrap().unwrap();
            let (mut force, mut track) = (0.0, 0.0);
            let mut last = None;
            for _ in 0..10 {
                plain.step().unwrap();
                let s = plain.sensors().unwrap();
                force += bounded_square((s.normal_force - 1.5) / 1.0);
                // R (phi - phi*(t)), wrapped: the tip is near phi* here, no wrap.
                let e = r * (s.tip[1].atan2(s.tip[0]) - (task.theta1_offset + task.theta1_rate * s.t + beta));
                track += bounded_square(e / 0.01);
                last = Some((s, e));
            }
            let (s, e) = last.unwrap();
            touched |= s.in_contact;
            assert!((out.info[0] + force / 10.0).abs() < 1e-12, "step {step}: force part {} vs {}", out.info[0], -force / 10.0);
            assert!((out.info[1] + track / 10.0).abs() < 1e-9, "step {step}: tracking part {} vs {}", out.info[1], -track / 10.0);
            assert_eq!(out.info[2], 0.0, "a zero action costs no effort");
            assert!((out.info[5] - s.normal_force).abs() < 1e-12);
            assert!((out.info[6] - e).abs() < 1e-12);
            assert_eq!(out.info[7], s.t);
            assert!((out.obs[0] - ((s.normal_force - 1.5) / 5.0).clamp(-1.0, 1.0) as f32).abs() < 1e-6);
            assert!(!out.terminated, "step {step}: the hybrid law keeps the tip on the circle");
            assert_eq!(out.truncated, step == 100, "step {step}: truncated only at the time limit");
        }
        assert!(touched, "the tip reached the circle");
        assert_eq!(b.step(&[[0.0; 2]], &[true]).unwrap_err(), TaskError::EpisodeEnded(0));
    }

    /// The survival form (`PressTrack-v1`): the reward is the alive reward
    /// plus the parts, the observation is offset; a tip that never touches by
    /// the deadline ends the episode as lost.
    #[test]
    fn the_alive_reward_offsets_and_the_touch_deadline() {
        let sc = scenario("hybrid", CIRCLE);
        let base = config(ActionMode::Residual);
        let mut cfg = base.clone();
        cfg.alive_reward = 1.0;
        cfg.observation_offsets[1] = 1.5;
        cfg.observation_clip = 5.0;
        let (mut a, mut b) = (PressTrackBatch::new(1, base, 1).unwrap(), PressTrackBatch::new(1, cfg.clone(), 1).unwrap());
        let (oa, ob) = (a.reset(0, &sc).unwrap(), b.reset(0, &sc).unwrap());
        assert_eq!(oa[1], 0.3, "v0: F* / 5 N");
        assert_eq!(ob[1], 0.0, "F* less its offset");
        for _ in 0..20 {
            let x = a.step(&[[0.3, -0.2]], &[true]).unwrap().pop().unwrap().unwrap();
            let y = b.step(&[[0.3, -0.2]], &[true]).unwrap().pop().unwrap().unwrap();
            assert_eq!(x.info, y.info, "the same physics and parts");
            assert_eq!(y.reward, x.reward + 1.0);
        }
        // Pulled back hard from the start, the tip never touches: lost at the deadline.
        cfg.touch_deadline = Some(0.05);
        cfg.action_scale = [10.0, 5.0];
        let mut c = PressTrackBatch::new(1, cfg, 1).unwrap();
        c.reset(0, &sc).unwrap();
        let mut steps = 0;
        let out = loop {
            let o = c.step(&[[-1.0, -1.0]], &[true]).unwrap().pop().unwrap().unwrap();
            steps += 1;
            if o.terminated || o.truncated {
                break o;
            }
        };
        assert!(out.terminated && out.info[9] == 1.0 && out.info[8] == 0.0);
        assert_eq!(steps, 6, "ends in the first step past 0.05 s");
        assert!((out.info[7] - 0.051).abs() < 1e-9, "at the first period past the deadline, t = {}", out.info[7]);
    }

    /// The termination penalty is the worst the rest could cost, the episode's
    /// steps left times the weights' sum; the results do not depend on how many
    /// threads step the slots.
    #[test]
    fn losing_the_surface_terminates_with_the_worst_rest_and_threads_do_not_change_bits() {
        let sc = scenario("hybrid", CIRCLE);
        let mut cfg = config(ActionMode::Residual);
        cfg.loss_time = 0.001;
        cfg.action_scale = [10.0, 5.0];
        let mut one = PressTrackBatch::new(4, cfg.clone(), 1).unwrap();
        let mut two = PressTrackBatch::new(4, cfg.clone(), 2).unwrap();
        for i in 0..4 {
            one.reset(i, &sc).unwrap();
            two.reset(i, &sc).unwrap();
        }
        // Joint 2 pulled back hard: the tip leaves the circle after the touch.
        let acts = [[0.0, -1.0], [0.0, 0.0], [1.0, -1.0], [-1.0, 1.0]];
        let mut ended = [false; 4];
        let mut terminated = 0;
        for _ in 0..100 {
            let mask: Vec<bool> = ended.iter().map(|e| !e).collect();
            let a = one.step(&acts, &mask).unwrap();
            let b = two.step(&acts, &mask).unwrap();
            assert_eq!(a, b);
            for (i, o) in a.iter().enumerate() {
                let Some(o) = o else { continue };
                if o.terminated {
                    let steps_left = 100 - one.episode(i).unwrap().steps;
                    assert_eq!(o.info[4], -(2.2 * steps_left as f64));
                    assert!(o.info[9] == 1.0 || o.error.is_some());
                    assert!(steps_left > 0, "a termination before the time limit");
                    terminated += 1;
                } else {
                    assert_eq!(o.info[4], 0.0);
                }
                ended[i] |= o.terminated || o.truncated;
            }
            if ended.iter().all(|e| *e) {
                break;
            }
        }
        assert!(ended.iter().all(|e| *e));
        assert!(terminated >= 2, "the pulled-back slots lose the surface ({terminated} terminated)");
    }
}
