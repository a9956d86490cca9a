//! The simulator: its state, construction (from a scenario or from parts), the
//! settings changed between runs, and what it reads out (state, sensors, log,
//! counters). The control periods, the step and the run are in [`super::period`].

use super::log::{Log, LOG_ROWS_RESERVED};
use super::plant::{ContactMode, Plant, SurfaceContact};
use crate::contact::{self, ContactForce, ContactLaw, Friction, Tangential};
use crate::control::{registry, Controller, Sensors};
use crate::energy::EnergyBalance;
use crate::metrics::{DeflectionMonitor, DEFAULT_DEFLECTION_WARN};
use crate::error::Error;
use crate::integrate::{AnyIntegrator, IntegratorKind, IntegratorOptions, Stats};
use crate::model::Model;
use crate::scenario::{InitialState, Scenario};
use super::loop_chain::LoopChains;

/// Largest number of contact events (touch, release) in one control period before
/// the run is declared chattering.
pub const MAX_EVENTS_PER_PERIOD: usize = 64;

/// A rigid contact is projected back onto the surface at a control period's start
/// when its radius error exceeds this (m), or its normal speed this times the
/// Baumgarte rate (m/s). Below it the Baumgarte term alone keeps the drift down
/// (about 1e-12 m in the paper case).
pub const PROJECTION_TOLERANCE: f64 = 1e-10;

/// Penetration tolerated before a touch is declared (m): a release leaves the tip
/// on the surface with zero approach rate, and integration noise must not make it
/// touch again at once.
pub(super) const TOUCH_TOLERANCE: f64 = 1e-10;

/// The simulator: plant, control law, integrator, state, clock and log. The same
/// `step` runs in the CLI and in Python.
///
/// Each control period starts with a sensor sample: the law reads it and returns
/// the torques held over the period (an external law takes them from the caller).
/// The log's row at the start time is written with the first period's torques, at
/// the first step.
#[derive(Clone, Debug)]
pub struct Simulator {
    pub(super) plant: Plant,
    pub(super) integrator: AnyIntegrator,
    pub(super) integrator_kind: IntegratorKind,
    pub(super) integrator_options: IntegratorOptions,
    /// The law as built, restored by [`Simulator::reset`].
    pub(super) initial_control: Box<dyn Controller>,
    /// Default start state of [`Simulator::reset`]: `a` and `a_dot`, length d each.
    pub(super) initial_a: Vec<f64>,
    pub(super) initial_a_dot: Vec<f64>,
    /// State `[a; p]`, length 2d.
    pub(super) y: Vec<f64>,
    /// Dense-output scratch, length 2d.
    pub(super) y_sample: Vec<f64>,
    /// Derivative scratch, length 2d.
    pub(super) dy_sample: Vec<f64>,
    /// Velocity scratch, length d.
    pub(super) v_sample: Vec<f64>,
    /// Event root-finding scratch, length 2d.
    pub(super) y_event: Vec<f64>,
    pub(super) t: f64,
    /// Start time: control periods begin at `t0 + k period`, log samples at
    /// `t0 + k log_period`.
    pub(super) t0: f64,
    pub(super) duration: f64,
    pub(super) period: f64,
    /// No control periods (`controller.kind = "none"`): the law is sampled once,
    /// the integrator's steps run uncut, and [`Simulator::step`] takes one of them.
    pub(super) free_running: bool,
    /// Free running: consecutive steps that ended at a contact event.
    pub(super) event_streak: usize,
    /// Index of the next control period boundary.
    pub(super) period_index: u64,
    /// The law has been sampled for the period starting at `t`.
    pub(super) sampled: bool,
    pub(super) log_period: f64,
    /// Index of the next log sample.
    pub(super) log_index: u64,
    /// Index of the last log sample (at or just before `duration`).
    pub(super) log_last: u64,
    pub(super) log: Log,
    /// Touches and releases so far.
    pub(super) events: u64,
    /// Time of the first touch, s.
    pub(super) first_touch: Option<f64>,
    /// The impulses the rigid contact's events applied so far.
    pub(super) impulses: ImpulseStats,
    /// Largest |gap| seen at a log sample in rigid contact, m.
    pub(super) max_contact_radius_error: f64,
    /// The energy balance accumulated from the start to `balance_t` (the end of the
    /// last accepted step, or an event).
    pub(super) balance: EnergyBalance,
    pub(super) balance_t: f64,
    /// Joint angles at `balance_t`, rad (the zero-order hold's torque work).
    pub(super) balance_theta: [f64; 2],
    /// H and the compliant surface's spring energy at the first row, J.
    pub(super) energy0: f64,
    pub(super) contact_potential0: f64,
    /// Quadrature scratch, length 2d each.
    pub(super) y_quad: Vec<f64>,
    pub(super) dy_quad: Vec<f64>,
    /// The sensors and actuators between plant and law when the scenario has
    /// `[sensors]` or an actuator with a delay, lag or slew limit
    /// ([`super::loop_chain`]); `None`: the ideal loop (the law reads the truth,
    /// its torques clipped are applied at once).
    pub(super) chains: Option<Box<LoopChains>>,
    /// The torques the law commanded for the current period, N m.
    pub(super) tau_cmd: [f64; 2],
    /// Whether each joint's command was clipped by its current limit.
    pub(super) saturated: [bool; 2],
    /// The largest tip deflection of each flexible link so far (the model's range
    /// of validity, `sim.deflection_warn`).
    pub(super) deflection: DeflectionMonitor,
}

/// Summary of a finished (or failed) run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunStats {
    /// Simulated time reached, s.
    pub t: f64,
    /// Integrator counters.
    pub integrator: Stats,
    /// Log rows recorded since the start (rows cleared or taken out of the log
    /// since included).
    pub samples: usize,
    /// Contact events (touches and releases).
    pub contact_events: u64,
    /// Time of the first touch, s.
    pub first_touch: Option<f64>,
    /// Largest |gap| (the tip's distance from the surface; on a circle |tip - c|
    /// - R) at a logged instant in rigid contact, m.
    pub max_contact_radius_error: f64,
    /// The largest tip deflection over link length so far, at the start and at
    /// the end of every control period (of every step without periods: the
    /// model's range of validity, `deflection_ratio_max`, `beyond_linear_range`).
    pub deflection: DeflectionMonitor,
    /// The impulses of the rigid contact's events (impacts, stick impulses).
    pub impulses: ImpulseStats,
}

/// The impulses a rigid surface's events applied over a run: the impact map at
/// every touch ([`crate::contact::impact`]: an impulse along the constraint
/// gradient G that sets `g_dot+ = -e g_dot-`) and the stick impulse at a
/// stick's end ([`crate::contact::stick_impact`]: normal and tangential parts).
/// Impulses are N s along the surface normal into the free side (> 0 pushes the
/// tip out) and along the tangent. A compliant surface applies none (its force
/// is finite: see `impact_energy_loss_j`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImpulseStats {
    /// The normal impulse of the first impact (the first touch), N s.
    pub first: Option<f64>,
    /// Impacts (touches of the rigid surface, bounces included).
    pub impacts: u64,
    /// Sum of the normal impulses of every impact and stick impulse, N s.
    pub normal_sum: f64,
    /// Sum of |tangential impulse| of the stick impulses, N s.
    pub tangential_sum: f64,
}

impl ImpulseStats {
    /// Records an impact's normal impulse `i_n` (N s).
    #[inline]
    pub(super) fn impact(&mut self, i_n: f64) {
        self.first.get_or_insert(i_n);
        self.impacts += 1;
        self.normal_sum += i_n;
    }

    /// Records a stick impulse (normal `i_n`, tangential `i_t`, N s).
    #[inline]
    pub(super) fn stick(&mut self, i_n: f64, i_t: f64) {
        self.normal_sum += i_n;
        self.tangential_sum += i_t.abs();
    }
}

/// The sensors at the simulator's current state, owned (see [`Sensors`] for the
/// fields' meaning).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorReading {
    /// Time, s.
    pub t: f64,
    /// Coordinates `[theta1, theta2, q1..qn]`, length d.
    pub a: Vec<f64>,
    /// Velocities, length d.
    pub a_dot: Vec<f64>,
    /// Tip position in the base frame, m.
    pub tip: [f64; 2],
    /// Tip deflection in link 2's frame, m.
    pub tip_deflection: f64,
    /// Strain-gauge deflection angle of link 2, rad (unfiltered).
    pub strain_gauge_angle: f64,
    /// Strain-gauge deflection angle of a flexible link 1, rad (unfiltered; 0 for a
    /// rigid link 1).
    pub link1_strain_gauge_angle: f64,
    /// Normal contact force, N, under the torques held so far.
    pub normal_force: f64,
    /// The tip touches the surface.
    pub in_contact: bool,
}

impl SensorReading {
    /// The reading as the sample a law takes ([`Controller::sample`]), borrowing
    /// its coordinates and rates: the inverse of `SensorReading::from(&Sensors)`.
    pub fn as_sensors(&self) -> Sensors<'_> {
        Sensors {
            t: self.t,
            a: &self.a,
            a_dot: &self.a_dot,
            tip: self.tip,
            tip_deflection: self.tip_deflection,
            strain_gauge_angle: self.strain_gauge_angle,
            link1_strain_gauge_angle: self.link1_strain_gauge_angle,
            normal_force: self.normal_force,
            in_contact: self.in_contact,
        }
    }
}

impl From<&Sensors<'_>> for SensorReading {
    fn from(s: &Sensors<'_>) -> Self {
        Self {
            t: s.t,
            a: s.a.to_vec(),
            a_dot: s.a_dot.to_vec(),
            tip: s.tip,
            tip_deflection: s.tip_deflection,
            strain_gauge_angle: s.strain_gauge_angle,
            link1_strain_gauge_angle: s.link1_strain_gauge_angle,
            normal_force: s.normal_force,
            in_contact: s.in_contact,
        }
    }
}

impl Simulator {
    /// Builds the model, the plant (surface and contact law), the law named by
    /// `controller.kind` ([`registry::from_scenario`]), the integrator and the
    /// initial state of `scenario`'s compiled experiment ([`Scenario::experiment`]).
    pub fn new(scenario: &Scenario) -> Result<Self, Error> {
        let model = scenario.model()?;
        let ex = &scenario.experiment;
        let control = registry::from_scenario(scenario, &model, ex.surface.map(|s| s.surface))?;
        Self::build(scenario, model, control, ex.clock.free_running)
    }

    /// Like [`Simulator::new`], with the user's law `control` in the loop instead of
    /// the one `controller.kind` names. A law without a continuous-time form
    /// ([`Controller::continuous`]) needs `controller.rate_hz > 0`.
    pub fn with_controller(scenario: &Scenario, control: Box<dyn Controller>) -> Result<Self, Error> {
        let model = scenario.model()?;
        Self::build(scenario, model, control, false)
    }

    /// Like [`Simulator::new`], with the law `controller.kind` names wrapped in a
    /// [`Residual`](crate::control::Residual): each period's torques are the law's
    /// plus the residual the caller gives for that period
    /// ([`Simulator::step_with_torque`]). An error for a continuous-time law
    /// (`controller.rate_hz = 0`: a residual is held over a period) and for a law
    /// that takes its torques from the caller already (`controller.kind =
    /// "external"`).
    pub fn with_residual(scenario: &Scenario) -> Result<Self, Error> {
        let ex = &scenario.experiment;
        if ex.controller.rate_hz == 0.0 {
            return Err(scenario
                .error_at("controller.rate_hz", "must be > 0 for a residual: the residual is held over a control period")
                .into());
        }
        let model = scenario.model()?;
        let control = registry::residual_from_scenario(scenario, &model, ex.surface.map(|s| s.surface))?;
        Self::build(scenario, model, control, false)
    }

    /// The simulator of `scenario`'s experiment with `control` in the loop.
    fn build(scenario: &Scenario, model: Model, control: Box<dyn Controller>, free_running: bool) -> Result<Self, Error> {
        let ex = &scenario.experiment;
        let continuous = ex.controller.rate_hz == 0.0 && !free_running;
        if continuous && !control.continuous() {
            return Err(scenario
                .error_at(
                    "controller.rate_hz",
                    format!("must be > 0 for the {} law: it is sampled only (a rate of 0 asks for a continuous-time law)", control.name()),
                )
                .into());
        }
        let InitialState { a, a_dot } = &ex.initial;
        let clock = &ex.clock;
        let mut sim =
            Self::from_parts(model, ex.integrator, &ex.integrator_options, a, a_dot, clock.duration, clock.period, clock.log_period)?;
        sim.free_running = free_running;
        sim.plant.surface = ex.surface;
        sim.plant.friction = ex.friction;
        sim.initial_control = control.clone();
        sim.plant.control = control;
        sim.plant.continuous = continuous;
        sim.deflection.warn = scenario.file.sim.deflection_warn();
        if let Some(act) = &ex.actuator {
            sim.plant.torque_limit = act.torque_limit();
        }
        if ex.sensors.is_some() || ex.actuator.is_some_and(|a| a.has_dynamics()) {
            if continuous {
                return Err(scenario.error_at("controller.rate_hz", "must be > 0 with [sensors] or an actuator delay, lag or slew limit").into());
            }
            let model = &sim.plant.model;
            sim.chains = Some(Box::new(LoopChains::new(ex.sensors.as_ref(), ex.actuator.as_ref(), model, clock.period)));
            sim.log = Log::with_capacity(sim.log.modes, sim.log.t.capacity(), ex.sensors.is_some());
        }
        sim.restart()?;
        Ok(sim)
    }

    /// Builds a free-motion simulator from its parts (no scenario file): no surface,
    /// zero torque. See [`Simulator::set_surface`] and [`Simulator::set_control`].
    #[allow(clippy::too_many_arguments)]
    pub fn from_parts(
        model: Model,
        kind: IntegratorKind,
        opts: &IntegratorOptions,
        a: &[f64],
        a_dot: &[f64],
        duration: f64,
        period: f64,
        log_period: f64,
    ) -> Result<Self, Error> {
        let d = model.dof();
        model.check_state(a, a_dot)?;
        for (name, v) in [("duration", duration), ("period", period), ("log_period", log_period)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidArgument(format!("{name} must be finite and > 0, got {v}")));
            }
        }
        let mut plant = Plant::new(model);
        let mut y = vec![0.0; 2 * d];
        y[..d].copy_from_slice(a);
        let (ya, yp) = y.split_at_mut(d);
        plant.model.momentum_into(&mut plant.data, ya, a_dot, yp)?;
        let integrator = AnyIntegrator::new(kind, 2 * d, opts)?;
        let rows = ((duration / log_period).floor() as usize).saturating_add(2).min(LOG_ROWS_RESERVED);
        let modes = plant.model.modes();
        let deflection = DeflectionMonitor::new(&plant.model, DEFAULT_DEFLECTION_WARN);
        let mut sim = Self {
            plant,
            integrator,
            integrator_kind: kind,
            integrator_options: opts.clone(),
            initial_control: registry::zero_torque(),
            initial_a: a.to_vec(),
            initial_a_dot: a_dot.to_vec(),
            y,
            y_sample: vec![0.0; 2 * d],
            dy_sample: vec![0.0; 2 * d],
            v_sample: vec![0.0; d],
            y_event: vec![0.0; 2 * d],
            t: 0.0,
            t0: 0.0,
            duration,
            period,
            free_running: false,
            event_streak: 0,
            period_index: 0,
            sampled: false,
            log_period,
            log_index: 0,
            log_last: (duration / log_period + 1e-9).floor() as u64,
            log: Log::with_capacity(modes, rows, false),
            events: 0,
            first_touch: None,
            impulses: ImpulseStats::default(),
            max_contact_radius_error: 0.0,
            balance: EnergyBalance::default(),
            balance_t: 0.0,
            balance_theta: [0.0; 2],
            energy0: 0.0,
            contact_potential0: 0.0,
            y_quad: vec![0.0; 2 * d],
            dy_quad: vec![0.0; 2 * d],
            chains: None,
            tau_cmd: [0.0; 2],
            saturated: [false; 2],
            deflection,
        };
        sim.restart()?;
        Ok(sim)
    }

    /// Puts a surface in the plant (before the first step).
    pub fn set_surface(&mut self, surface: Option<SurfaceContact>) -> Result<(), Error> {
        self.plant.surface = surface;
        self.restart()
    }

    /// Gives the surface Coulomb friction (before the first step; checked by
    /// [`Friction::check`]). [`Friction::NONE`] is frictionless.
    pub fn set_friction(&mut self, friction: Friction) -> Result<(), Error> {
        friction.check()?;
        let old = self.plant.friction;
        self.plant.friction = friction;
        let restarted = self.restart();
        if restarted.is_err() {
            self.plant.friction = old;
        }
        restarted
    }

    /// Puts a law in the loop (before the first step); `continuous` evaluates it at
    /// every right-hand side instead of holding it over the period (the law must
    /// have a continuous-time form). The run then has control periods.
    pub fn set_control(&mut self, control: Box<dyn Controller>, continuous: bool) -> Result<(), Error> {
        if continuous && !control.continuous() {
            return Err(Error::InvalidArgument(format!("the {} law has no continuous-time form", control.name())));
        }
        self.initial_control = control.clone();
        self.plant.control = control;
        self.plant.continuous = continuous;
        // A law in the loop is sampled every period.
        self.free_running = false;
        self.restart()
    }

    /// The contact mode a start at coordinates `a` begins in; an error for a tip on
    /// the wrong side of a rigid surface.
    fn start_mode(&self, a: &[f64]) -> Result<ContactMode, Error> {
        let Some(sc) = self.plant.surface else { return Ok(ContactMode::Free) };
        let m = &self.plant.model;
        if let ContactLaw::Compliant { .. } = sc.law {
            if contact::penetration(m, &sc.surface, a) > 0.0 {
                return Ok(ContactMode::Compliant);
            }
        } else if sc.surface.gap(m, a) < -TOUCH_TOLERANCE {
            return Err(Error::InvalidArgument(format!(
                "the initial tip is {:.3e} m on the wrong side of the rigid surface",
                sc.surface.gap(m, a).abs()
            )));
        }
        Ok(ContactMode::Free)
    }

    /// Re-derives the contact mode from the state at the start and empties the log
    /// (its first row is written at the first step, with the first torques).
    fn restart(&mut self) -> Result<(), Error> {
        if self.t != self.t0 || self.period_index != 0 {
            return Err(Error::InvalidArgument("the simulator has already started".into()));
        }
        self.plant.last.enabled = true;
        self.plant.forget();
        self.plant.tangential = Tangential::default();
        self.plant.pending = None;
        let d = self.plant.model.dof();
        self.plant.mode = self.start_mode(&self.y[..d])?;
        self.deflection.clear();
        self.deflection.observe(&self.plant.model, &self.y[..d]);
        let measured = self.chains.as_ref().is_some_and(|c| c.sensors.is_some());
        self.log = Log::with_capacity(self.log.modes, self.log.t.capacity(), measured);
        if let Some(c) = self.chains.as_deref_mut() {
            c.reset();
        }
        self.plant.profile = None;
        self.tau_cmd = [0.0; 2];
        self.saturated = [false; 2];
        self.log_index = 0;
        self.plant.tau = [0.0; 2];
        self.sampled = false;
        self.balance = EnergyBalance::default();
        self.balance_t = self.t;
        self.balance_theta = [self.y[0], self.y[1]];
        self.event_streak = 0;
        Ok(())
    }

    /// Restarts from coordinates `a` and velocities `a_dot` (length d each; `None`:
    /// the scenario's initial state) at time `t` (s, `0 <= t < duration`), keeping
    /// the model: the log, the counters, the contact events and the law's own
    /// state (phase, integrators, filters: the law as built) start afresh, so that
    /// the run goes exactly as a new simulator's started there would. A state of the
    /// wrong length, non-finite, or with the tip on the wrong side of a rigid
    /// surface is an error, and leaves the simulator as it was.
    pub fn reset(&mut self, a: Option<&[f64]>, a_dot: Option<&[f64]>, t: f64) -> Result<(), Error> {
        let d = self.plant.model.dof();
        let a = a.unwrap_or(&self.initial_a).to_vec();
        let a_dot = a_dot.unwrap_or(&self.initial_a_dot).to_vec();
        self.plant.model.check_state(&a, &a_dot)?;
        if !(t.is_finite() && t >= 0.0 && t < self.duration) {
            return Err(Error::InvalidArgument(format!(
                "t must be a finite time in 0 <= t < duration = {} s, got {t}",
                self.duration
            )));
        }
        let mode = self.start_mode(&a)?;
        let mut y = vec![0.0; 2 * d];
        y[..d].copy_from_slice(&a);
        let (ya, yp) = y.split_at_mut(d);
        self.plant.model.momentum_into(&mut self.plant.data, ya, &a_dot, yp)?;
        let integrator = AnyIntegrator::new(self.integrator_kind, 2 * d, &self.integrator_options)?;
        // Nothing can fail from here on.
        self.y = y;
        self.integrator = integrator;
        self.t0 = t;
        self.t = t;
        self.period_index = 0;
        self.log_last = ((self.duration - t) / self.log_period + 1e-9).floor() as u64;
        self.events = 0;
        self.first_touch = None;
        self.impulses = ImpulseStats::default();
        self.max_contact_radius_error = 0.0;
        self.plant.control = self.initial_control.clone();
        self.plant.contact = ContactForce::default();
        let restarted = self.restart();
        debug_assert!(restarted.is_ok());
        self.plant.mode = mode;
        self.plant.tangential = Tangential::default();
        Ok(())
    }

    /// The model being simulated.
    pub fn model(&self) -> &Model {
        &self.plant.model
    }

    /// The plant (surface, contact mode, law).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The law in the loop (reach its own type with `controller().as_any()`).
    pub fn controller(&self) -> &dyn Controller {
        self.plant.control.as_ref()
    }

    /// The law in the loop, mutable.
    pub fn controller_mut(&mut self) -> &mut dyn Controller {
        self.plant.control.as_mut()
    }

    /// Current simulated time, s.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Start time, s (0, or the time given to [`Simulator::reset`]).
    pub fn start_time(&self) -> f64 {
        self.t0
    }

    /// Final time, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Control period, s (`1 / controller.rate_hz`, or `sim.dt` when the rate is 0);
    /// infinite when the run has no periods ([`Simulator::free_running`]).
    pub fn period(&self) -> f64 {
        if self.free_running {
            f64::INFINITY
        } else {
            self.period
        }
    }

    /// True when the run has no control periods (`controller.kind = "none"` in
    /// the scenario, or [`Simulator::set_free_running`]): the integrator's steps
    /// are not cut at period boundaries, and [`Simulator::step`] advances one
    /// integrator step.
    pub fn free_running(&self) -> bool {
        self.free_running
    }

    /// Runs without control periods (before the first step; the law in the loop
    /// is sampled once, at the start, so it should be one whose torques do not
    /// change: zero torque, as the simulator of [`Simulator::from_parts`] has).
    /// The adaptive integrators' largest step stays what the options gave.
    pub fn set_free_running(&mut self, on: bool) -> Result<(), Error> {
        let old = self.free_running;
        self.free_running = on;
        let restarted = self.restart();
        if restarted.is_err() {
            self.free_running = old;
        }
        restarted
    }

    /// True once `t` has reached the duration.
    pub fn finished(&self) -> bool {
        self.t >= self.duration
    }

    /// Current coordinates a, length d.
    pub fn a(&self) -> &[f64] {
        &self.y[..self.plant.model.dof()]
    }

    /// Current momenta p, length d.
    pub fn p(&self) -> &[f64] {
        &self.y[self.plant.model.dof()..]
    }

    /// Current state `[a; p]`, length 2d.
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// Torques held over the current (or, before its first step, the last) control
    /// period, N m.
    /// With an actuator lag or slew limit, the torque applied at the current time.
    pub fn torque(&self) -> [f64; 2] {
        match &self.plant.profile {
            None => self.plant.tau,
            Some(p) => p.at(self.t),
        }
    }

    /// Torques the law commanded for the current (or, before its first step, the
    /// last) control period, before the actuators (delay, current limit, lag, slew
    /// limit), N m.
    pub fn commanded_torque(&self) -> [f64; 2] {
        self.tau_cmd
    }

    /// Whether each joint's command, as it reached the actuator this period, was
    /// clipped by its current limit.
    pub fn saturated(&self) -> [bool; 2] {
        self.saturated
    }

    /// Current velocities a_dot = M^-1 p, length d.
    pub fn a_dot(&mut self) -> Result<Vec<f64>, Error> {
        let d = self.plant.model.dof();
        let mut v = vec![0.0; d];
        let (a, p) = self.y.split_at(d);
        self.plant.model.velocity_into(&mut self.plant.data, a, p, &mut v)?;
        Ok(v)
    }

    /// The sensors at the current state, as the law sees them at the start of the
    /// coming period (the normal force under the torques held so far): with
    /// `[sensors]` the measured sample (taken once per period: asking again
    /// returns the same sample), else the truth ([`Simulator::true_sensors`]).
    pub fn sensors(&mut self) -> Result<SensorReading, Error> {
        if self.measures() {
            return self.measured_reading();
        }
        self.true_sensors()
    }

    /// The true state's sensors at the current state (what an ideal sensor reads;
    /// with `[sensors]`, not what the law reads).
    pub fn true_sensors(&mut self) -> Result<SensorReading, Error> {
        self.sample_truth()?;
        let d = self.plant.model.dof();
        let p = &self.plant;
        let s = Sensors::at(&p.model, self.t, &self.y[..d], &self.v_sample, p.contact.normal_force, p.mode != ContactMode::Free);
        Ok(SensorReading::from(&s))
    }

    /// Evaluates the plant at the current state (in the sample buffers): the
    /// contact force under the torques held so far, and the velocities, copied to
    /// `v_sample`.
    #[inline]
    pub(super) fn sample_truth(&mut self) -> Result<(), Error> {
        self.y_sample.copy_from_slice(&self.y);
        self.plant.eval(self.t, &self.y_sample, &mut self.dy_sample)?;
        self.v_sample.copy_from_slice(self.plant.data.velocity());
        Ok(())
    }

    /// The log so far.
    pub fn log(&self) -> &Log {
        &self.log
    }

    /// Empties the log, keeping its capacity, and goes on logging into it: a
    /// caller that streams the log (the CLI's `flexarm run` writes each period's
    /// rows to its file, then clears) holds a bounded log whatever the duration.
    /// [`RunStats::samples`] still counts every row since the start.
    pub fn clear_log(&mut self) {
        self.log.clear();
    }

    /// Swaps the log for `log`, emptied first (its capacity kept): the caller gets
    /// the rows logged so far and the simulator goes on logging into `log`'s
    /// buffers (the CLI hands each period's rows to its writer thread this way and
    /// gets the buffers back). [`RunStats::samples`] still counts every row.
    pub fn swap_log(&mut self, log: &mut Log) {
        log.clear();
        log.modes = self.log.modes;
        std::mem::swap(&mut self.log, log);
    }

    /// Takes the log out, leaving an empty one.
    pub fn take_log(&mut self) -> Log {
        let modes = self.log.modes;
        std::mem::replace(&mut self.log, Log { modes, ..Default::default() })
    }

    /// Advances by one control period (held torques), logging every sample instant
    /// passed on the way, locating contact events on the dense output. Without
    /// periods ([`Simulator::free_running`]: `controller.kind = "none"`) it takes
    /// one integrator step instead (ending early at a contact event), as long as
    /// the integrator's accuracy allows, never past the duration. Does nothing
    /// once the run is finished.
    ///
    /// (Defined here, its work in [`super::period`], so that a profile finds it as
    /// `Simulator::step`: docs/performance.md measures the loop by that name.)
    pub fn step(&mut self) -> Result<(), Error> {
        self.advance()
    }

    /// Counters so far.
    pub fn stats(&self) -> RunStats {
        RunStats {
            t: self.t,
            integrator: self.integrator.stats(),
            samples: self.log_index as usize,
            contact_events: self.events,
            first_touch: self.first_touch,
            max_contact_radius_error: self.max_contact_radius_error,
            deflection: self.deflection,
            impulses: self.impulses,
        }
    }
}
