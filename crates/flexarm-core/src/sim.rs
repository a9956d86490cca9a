//! Stage `sim`: the plant as an ODE, the simulator loop and the sampled log.
//!
//! The state is the Hamiltonian one, `y = [a; p]` (length 2d). The simulator
//! advances in control periods (`1 / controller.rate_hz`, or `sim.dt` when the rate
//! is 0); inside a period the torques are held (zero-order hold) and the chosen
//! integrator takes as many steps as its accuracy needs. Log samples are taken at
//! exact multiples of `1 / sim.log_rate_hz` from the integrator's dense output, not
//! at integrator steps, so logging costs only the samples it writes.

use crate::error::Error;
use crate::integrate::{AnyIntegrator, IntegratorKind, IntegratorOptions, OdeSystem, Stats};
use crate::model::{Data, Model};
use crate::scenario::Scenario;

/// The physical arm as an ODE system `y_dot = f(t, y)` with held joint torques.
#[derive(Clone, Debug)]
pub struct Plant {
    /// The arm.
    pub model: Model,
    /// Workspace of the model.
    pub data: Data,
    /// Joint torques held over the current control period, N m.
    pub tau: [f64; 2],
}

impl Plant {
    /// A plant for `model` with zero torque.
    pub fn new(model: Model) -> Self {
        let data = Data::new(&model);
        Self { model, data, tau: [0.0; 2] }
    }
}

impl OdeSystem for Plant {
    fn dim(&self) -> usize {
        2 * self.model.dof()
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        if self.model.dynamics_into(&mut self.data, y, self.tau, None, dydt).is_err() {
            // A singular inertia matrix only arises from a non-finite state; the
            // integrator's finiteness check turns this into a typed error.
            dydt.fill(f64::NAN);
        }
    }
}

/// Logged signals, one row per sample instant (the `/arm/state` fields).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Log {
    /// Number of modes n (row width of `q` and `q_dot`).
    pub modes: usize,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Joint angles, rad, 2 per row.
    pub theta: Vec<f64>,
    /// Joint rates, rad/s, 2 per row.
    pub theta_dot: Vec<f64>,
    /// Modal amplitudes, m, n per row.
    pub q: Vec<f64>,
    /// Modal rates, m/s, n per row.
    pub q_dot: Vec<f64>,
    /// Tip position in the base frame, m, 2 per row.
    pub tip: Vec<f64>,
    /// Tip deflection in link 2's frame, m.
    pub tip_deflection: Vec<f64>,
    /// Free Hamiltonian H(a, p), J.
    pub energy: Vec<f64>,
    /// Joint torques applied, N m, 2 per row.
    pub tau: Vec<f64>,
    /// Desired joint angles [theta1*, theta2*], rad, 2 per row (zero without a
    /// controller).
    pub theta_desired: Vec<f64>,
    /// Contact multipliers [lambda1, lambda2] in the scenario's `lambda_form`
    /// (joint: N m, of Phi1 and Phi2; cartesian: N/m, of X^2 + Y^2 - R^2), signed so
    /// that a positive lambda1 presses the tip onto the surface; 2 per row.
    pub lambda: Vec<f64>,
    /// Desired multipliers, same form and units as `lambda`, 2 per row.
    pub lambda_desired: Vec<f64>,
    /// Controller phase of each row.
    pub phase: Vec<Phase>,
    /// Whether the tip touches the surface.
    pub in_contact: Vec<bool>,
    /// Normal contact force on the tip, N (>= 0 pushes the tip out of the surface).
    pub normal_force: Vec<f64>,
    /// Tip radius minus surface radius, m (zero without a surface).
    pub radius_error: Vec<f64>,
}

/// The phase of the controller at a logged instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Phase {
    /// No controller (`controller.kind = "none"`).
    #[default]
    Free,
    /// Steering the tip onto the surface (before first touch).
    Approach,
    /// Force and position control on the surface (after first touch).
    Contact,
}

impl Phase {
    /// The name written to logs: "free", "approach" or "contact".
    pub fn name(self) -> &'static str {
        match self {
            Phase::Free => "free",
            Phase::Approach => "approach",
            Phase::Contact => "contact",
        }
    }
}

impl Log {
    fn with_capacity(modes: usize, rows: usize) -> Self {
        Self {
            modes,
            t: Vec::with_capacity(rows),
            theta: Vec::with_capacity(2 * rows),
            theta_dot: Vec::with_capacity(2 * rows),
            q: Vec::with_capacity(modes * rows),
            q_dot: Vec::with_capacity(modes * rows),
            tip: Vec::with_capacity(2 * rows),
            tip_deflection: Vec::with_capacity(rows),
            energy: Vec::with_capacity(rows),
            tau: Vec::with_capacity(2 * rows),
            theta_desired: Vec::with_capacity(2 * rows),
            lambda: Vec::with_capacity(2 * rows),
            lambda_desired: Vec::with_capacity(2 * rows),
            phase: Vec::with_capacity(rows),
            in_contact: Vec::with_capacity(rows),
            normal_force: Vec::with_capacity(rows),
            radius_error: Vec::with_capacity(rows),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing has been logged.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// One sampled instant of the state, derived quantities included.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Coordinates a, length d.
    pub a: Vec<f64>,
    /// Velocities a_dot, length d.
    pub a_dot: Vec<f64>,
}

/// The simulator: model, integrator, state, clock and log. The same `step` runs in
/// the CLI and in Python.
#[derive(Clone, Debug)]
pub struct Simulator {
    plant: Plant,
    integrator: AnyIntegrator,
    /// State `[a; p]`, length 2d.
    y: Vec<f64>,
    /// Dense-output scratch, length 2d.
    y_sample: Vec<f64>,
    /// Velocity scratch, length d.
    v_sample: Vec<f64>,
    t: f64,
    duration: f64,
    period: f64,
    /// Index of the next control period boundary.
    period_index: u64,
    log_period: f64,
    /// Index of the next log sample.
    log_index: u64,
    /// Index of the last log sample (at or just before `duration`).
    log_last: u64,
    log: Log,
}

/// Summary of a finished (or failed) run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunStats {
    /// Simulated time reached, s.
    pub t: f64,
    /// Integrator counters.
    pub integrator: Stats,
    /// Log rows written.
    pub samples: usize,
}

impl Simulator {
    /// Builds the model, the integrator and the initial state of `scenario`.
    ///
    /// This version simulates free motion: `controller.kind = "none"` and
    /// `surface.shape = "none"`; other settings are refused with a scenario error.
    pub fn new(scenario: &Scenario) -> Result<Self, Error> {
        let f = &scenario.file;
        if f.controller.kind != "none" {
            return Err(scenario
                .error_at("controller.kind", format!("\"{}\" is not implemented in this version; use \"none\"", f.controller.kind))
                .into());
        }
        if f.surface.shape != "none" {
            return Err(scenario
                .error_at("surface.shape", format!("\"{}\" is not implemented in this version; use \"none\"", f.surface.shape))
                .into());
        }
        let model = scenario.model()?;
        let kind: IntegratorKind = f.sim.integrator.parse().map_err(|_| {
            Error::Scenario(scenario.error_at("sim.integrator", "unknown integrator"))
        })?;
        let opts = IntegratorOptions { rtol: f.sim.rtol, atol: f.sim.atol, dt: f.sim.dt, ..Default::default() };
        let (a, a_dot) = scenario.initial_state();
        let period = if f.controller.rate_hz > 0.0 { 1.0 / f.controller.rate_hz } else { f.sim.dt };
        Self::from_parts(model, kind, &opts, &a, &a_dot, f.sim.duration, period, 1.0 / f.sim.log_rate_hz)
    }

    /// Builds a simulator from its parts (no scenario file).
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
        let rows = (duration / log_period).floor() as usize + 2;
        let modes = plant.model.modes();
        let mut sim = Self {
            plant,
            integrator,
            y,
            y_sample: vec![0.0; 2 * d],
            v_sample: vec![0.0; d],
            t: 0.0,
            duration,
            period,
            period_index: 0,
            log_period,
            log_index: 0,
            log_last: (duration / log_period + 1e-9).floor() as u64,
            log: Log::with_capacity(modes, rows),
        };
        sim.record_current()?;
        Ok(sim)
    }

    /// The model being simulated.
    pub fn model(&self) -> &Model {
        &self.plant.model
    }

    /// Current simulated time, s.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Final time, s.
    pub fn duration(&self) -> f64 {
        self.duration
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

    /// Current velocities a_dot = M^-1 p, length d.
    pub fn a_dot(&mut self) -> Result<Vec<f64>, Error> {
        let d = self.plant.model.dof();
        let mut v = vec![0.0; d];
        let (a, p) = self.y.split_at(d);
        self.plant.model.velocity_into(&mut self.plant.data, a, p, &mut v)?;
        Ok(v)
    }

    /// The log so far.
    pub fn log(&self) -> &Log {
        &self.log
    }

    /// Takes the log out, leaving an empty one.
    pub fn take_log(&mut self) -> Log {
        let modes = self.log.modes;
        std::mem::replace(&mut self.log, Log { modes, ..Default::default() })
    }

    /// Integrator counters so far.
    pub fn stats(&self) -> RunStats {
        RunStats { t: self.t, integrator: self.integrator.stats(), samples: self.log.len() }
    }

    /// Advances by one control period (held torques), logging every sample instant
    /// passed on the way. Does nothing once the run is finished.
    pub fn step(&mut self) -> Result<(), Error> {
        if self.finished() {
            return Ok(());
        }
        self.period_index += 1;
        let t_next = (self.period_index as f64 * self.period).min(self.duration);
        // The torques of the period are fixed here (free motion: zero). A change is a
        // discontinuity of the right-hand side: the integrator must drop its FSAL.
        let tau = [0.0; 2];
        if tau != self.plant.tau {
            self.plant.tau = tau;
            self.integrator.reset();
        }
        while self.t < t_next {
            self.integrator.step(&mut self.plant, &mut self.t, &mut self.y, t_next)?;
            self.record_samples()?;
        }
        Ok(())
    }

    /// Runs to the end.
    pub fn run(&mut self) -> Result<RunStats, Error> {
        while !self.finished() {
            self.step()?;
        }
        Ok(self.stats())
    }

    /// Logs every sample instant in (t_prev, t] from the dense output.
    fn record_samples(&mut self) -> Result<(), Error> {
        loop {
            if self.log_index > self.log_last {
                return Ok(());
            }
            let ts = self.log_index as f64 * self.log_period;
            // The last sample may exceed the duration by a rounding error.
            let last_at_end = self.finished() && self.log_index == self.log_last;
            if ts > self.t && !last_at_end {
                return Ok(());
            }
            if ts >= self.t || last_at_end {
                self.y_sample.copy_from_slice(&self.y);
            } else {
                self.integrator.interpolate(ts, &mut self.y_sample);
            }
            self.record(ts)?;
        }
    }

    fn record_current(&mut self) -> Result<(), Error> {
        self.y_sample.copy_from_slice(&self.y);
        self.record(self.t)
    }

    fn record(&mut self, ts: f64) -> Result<(), Error> {
        let m = &self.plant.model;
        let d = m.dof();
        let (a, p) = self.y_sample.split_at(d);
        let energy = m.hamiltonian(&mut self.plant.data, a, p)?;
        self.v_sample.copy_from_slice(self.plant.data.velocity());
        let tip = m.tip_position(a);
        let log = &mut self.log;
        log.t.push(ts);
        log.theta.extend_from_slice(&a[..2]);
        log.theta_dot.extend_from_slice(&self.v_sample[..2]);
        log.q.extend_from_slice(&a[2..]);
        log.q_dot.extend_from_slice(&self.v_sample[2..]);
        log.tip.extend_from_slice(&tip);
        log.tip_deflection.push(m.tip_deflection(a));
        log.energy.push(energy);
        log.tau.extend_from_slice(&self.plant.tau);
        log.theta_desired.extend_from_slice(&[0.0; 2]);
        log.lambda.extend_from_slice(&[0.0; 2]);
        log.lambda_desired.extend_from_slice(&[0.0; 2]);
        log.phase.push(Phase::Free);
        log.in_contact.push(false);
        log.normal_force.push(0.0);
        log.radius_error.push(0.0);
        self.log_index += 1;
        Ok(())
    }
}
