//! The compiled experiment: one typed value that a simulator is built from,
//! made once from a validated file.

use super::file::{InitialSection, ScenarioFile};
use crate::contact::Friction;
use crate::control::{ControllerKind, ControllerSettings};
use crate::integrate::{IntegratorKind, IntegratorOptions};
use crate::model::ArmParams;
use crate::sim::SurfaceContact;

/// One experiment, compiled from a scenario file ([`super::Scenario::experiment`]):
/// what [`crate::sim::Simulator::new`] builds the run from, with no names left to
/// compare.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// The experiment's name (`name`).
    pub name: String,
    /// The arm's parameters (`[arm]`), from which the model is built.
    pub arm: ArmParams,
    /// The plant's surface and its contact law (`[surface]`, `[contact]`); `None`:
    /// free motion.
    pub surface: Option<SurfaceContact>,
    /// The surface's Coulomb friction ([`Friction::NONE`] without a surface).
    pub friction: Friction,
    /// The law and its settings (`[controller]`; `kind` names the law).
    pub controller: ControllerSettings,
    /// The integrator (`sim.integrator`).
    pub integrator: IntegratorKind,
    /// Its options (`sim.rtol`, `sim.atol`, `sim.dt`; the largest step of
    /// [`super::Scenario::max_step`]).
    pub integrator_options: IntegratorOptions,
    /// Duration, control period and log period.
    pub clock: Clock,
    /// The state at t = 0 (`[initial]`, omitted values zero).
    pub initial: InitialState,
    /// The joints' actuators (`[actuator]`; `None`: the laws' torques are applied
    /// as they are).
    pub actuator: Option<Actuator>,
    /// The sensors between the plant and the law (`[sensors]`; `None`: the law
    /// reads the true state).
    pub sensors: Option<crate::sensors::SensorSettings>,
}

/// The run's clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    /// Simulated time, s (`sim.duration`).
    pub duration: f64,
    /// The control period, s: `1 / controller.rate_hz`, or `sim.dt` for a
    /// continuous-time law (rate 0).
    pub period: f64,
    /// The log period `1 / sim.log_rate_hz`, s.
    pub log_period: f64,
    /// No control periods (`controller.kind = "none"`): the integrator's steps run
    /// uncut. A law in the loop (`controller.rate_hz = 0`) is otherwise evaluated
    /// in continuous time.
    pub free_running: bool,
}

/// The initial state.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialState {
    /// Coordinates `a = [theta1, theta2, q1..qn]`, length 2 + n.
    pub a: Vec<f64>,
    /// Velocities `a_dot`, length 2 + n.
    pub a_dot: Vec<f64>,
}

/// The joints' actuators: torque = torque constant x current, the current limited.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuator {
    /// `[Kt1, Kt2]`, N m/A.
    pub torque_constant: [f64; 2],
    /// `[I1, I2]`, A: the largest current magnitude.
    pub current_limit: [f64; 2],
    /// Slew limits on the applied torque, N m/s (0: none).
    pub rate_limit: [f64; 2],
    /// The current loops' bandwidths, Hz (0: none).
    pub bandwidth_hz: [f64; 2],
    /// The computation delay, control periods.
    pub delay_periods: usize,
}

impl Actuator {
    /// The largest torque magnitude of each joint, `torque_constant * current_limit`, N m.
    pub fn torque_limit(&self) -> [f64; 2] {
        [0, 1].map(|i| self.torque_constant[i] * self.current_limit[i])
    }

    /// True when the actuator is more than a clip: a delay, a lag or a slew limit.
    pub fn has_dynamics(&self) -> bool {
        self.delay_periods > 0 || self.rate_limit.iter().chain(&self.bandwidth_hz).any(|x| *x > 0.0)
    }
}

impl ScenarioFile {
    /// True when the run has no control periods: `controller.kind = "none"`.
    pub fn free_running(&self) -> bool {
        self.controller.kind == ControllerKind::None
    }

    /// The largest step of the adaptive integrators, s ([`super::Scenario::max_step`]).
    pub fn max_step(&self) -> f64 {
        if let Some(m) = self.sim.max_step {
            m
        } else if let Some(dt) = self.sim.dt {
            dt
        } else if !self.free_running() && self.controller.rate_hz > 0.0 {
            1.0 / self.controller.rate_hz
        } else {
            f64::INFINITY
        }
    }
}

/// `(a, a_dot)` of `[initial]` (lengths already validated), omitted values zero.
pub(super) fn initial_state(init: &InitialSection, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = vec![0.0; 2 + n];
    let mut a_dot = vec![0.0; 2 + n];
    let fill = |dst: &mut [f64], src: &Option<Vec<f64>>| {
        if let Some(v) = src {
            dst.copy_from_slice(v);
        }
    };
    fill(&mut a[..2], &init.theta);
    fill(&mut a_dot[..2], &init.theta_dot);
    fill(&mut a[2..], &init.q);
    fill(&mut a_dot[2..], &init.q_dot);
    (a, a_dot)
}

/// The experiment of a validated file and its arm.
pub(super) fn compile(f: &ScenarioFile, arm: ArmParams) -> Experiment {
    let n = arm.link2.modes + arm.link1_beam.as_ref().map_or(0, |b| b.modes);
    let (a, a_dot) = initial_state(&f.initial, n);
    let surface = f.surface.surface().map(|surface| SurfaceContact { surface, law: f.contact.law() });
    let rate = f.controller.rate_hz;
    Experiment {
        name: f.name.clone(),
        arm,
        friction: if surface.is_some() { f.contact.coulomb() } else { Friction::NONE },
        surface,
        controller: f.controller.clone(),
        integrator: f.sim.integrator,
        integrator_options: IntegratorOptions {
            rtol: f.sim.rtol,
            atol: f.sim.atol,
            dt: f.sim.dt(),
            max_step: Some(f.max_step()),
            ..Default::default()
        },
        clock: Clock {
            duration: f.sim.duration,
            period: if rate > 0.0 { 1.0 / rate } else { f.sim.dt() },
            log_period: 1.0 / f.sim.log_rate_hz,
            free_running: f.free_running(),
        },
        initial: InitialState { a, a_dot },
        actuator: f.actuator.as_ref().map(|act| Actuator {
            torque_constant: [act.torque_constant[0], act.torque_constant[1]],
            current_limit: [act.current_limit[0], act.current_limit[1]],
            rate_limit: [act.rate_limit[0], act.rate_limit[1]],
            bandwidth_hz: [act.bandwidth_hz[0], act.bandwidth_hz[1]],
            delay_periods: act.delay_periods as usize,
        }),
        sensors: f.sensors.clone(),
    }
}
