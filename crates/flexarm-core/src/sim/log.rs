//! The log: one row per sample instant, taken from the integrator's dense output,
//! with the energy balance accumulated along the run.

use super::plant::{ContactMode, SurfaceContact};
use super::simulator::Simulator;
use crate::contact::{self, ContactLaw, Tangential};
use crate::control::{lambda_in_form, Phase};
use crate::energy::{self, EnergyBalance};
use crate::error::Error;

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
    /// Strain-gauge deflection angle of link 2, `((l2 - x_g) / 3) delta''(x_g)`, rad
    /// (unfiltered: the rig's 2 Hz low-pass belongs to the comparison).
    pub strain_gauge_angle: Vec<f64>,
    /// Strain-gauge deflection angle of a flexible link 1, `((l1 - x_g1) / 3)
    /// w1''(x_g1)`, rad (0 for a rigid link 1; unfiltered).
    pub link1_strain_gauge_angle: Vec<f64>,
    /// Free Hamiltonian H(a, p), J.
    pub energy: Vec<f64>,
    /// Joint torques applied, N m, 2 per row.
    pub tau: Vec<f64>,
    /// Joint torques the law commanded for the period holding the row (before the
    /// actuators: delay, clip, lag, slew), N m, 2 per row.
    pub tau_cmd: Vec<f64>,
    /// Whether each joint's command, as it reached the actuator, was clipped by
    /// the current limit, 2 per row.
    pub saturated: Vec<bool>,
    /// What the sensors reported at the sample the law read for the period
    /// holding the row: empty without `[sensors]` (the law read the truth).
    /// Measured joint angles, rad, 2 per row.
    pub theta_measured: Vec<f64>,
    /// Measured joint rates, rad/s, 2 per row.
    pub theta_dot_measured: Vec<f64>,
    /// Measured link 2's gauge angle, rad.
    pub strain_gauge_angle_measured: Vec<f64>,
    /// Measured link 1's gauge angle, rad (0 for a rigid link 1).
    pub link1_strain_gauge_angle_measured: Vec<f64>,
    /// Measured normal force, N.
    pub normal_force_measured: Vec<f64>,
    /// Desired joint angles [theta1*, theta2*], rad, 2 per row (zero without a
    /// controller).
    pub theta_desired: Vec<f64>,
    /// Contact multipliers [lambda1, lambda2] in the scenario's `lambda_form`
    /// (joint: N m, of Phi1 and Phi2; cartesian: N, of the gap, the signed
    /// distance), signed so that a positive lambda1 presses the tip onto the
    /// surface; 2 per row.
    pub lambda: Vec<f64>,
    /// Desired multipliers, same form and units as `lambda`, 2 per row.
    pub lambda_desired: Vec<f64>,
    /// The normal force the law is asked to press with, N ([`Report::force_desired`]
    /// at the row's instant: NaN for a law with none): what the metrics judge the
    /// normal force against.
    ///
    /// [`Report::force_desired`]: crate::control::Report::force_desired
    pub force_desired: Vec<f64>,
    /// Controller phase of each row.
    pub phase: Vec<Phase>,
    /// Whether the tip touches the surface.
    pub in_contact: Vec<bool>,
    /// Normal contact force on the tip, N (>= 0 pushes the tip out of the surface).
    pub normal_force: Vec<f64>,
    /// Tip radius minus surface radius `|tip - c| - R`, m, on a circle (zero
    /// without a surface, NaN on a line).
    pub radius_error: Vec<f64>,
    /// The gap: the tip's signed distance from the surface, m (>= 0 on the free
    /// side; zero without a surface).
    pub gap: Vec<f64>,
    /// Friction force on the tip along the surface's tangent, N.
    pub tangential_force: Vec<f64>,
    /// The tip's speed along the surface's tangent, m/s (the slip speed in contact).
    pub slip_speed: Vec<f64>,
    /// Whether the contact sticks (rigid contact with friction, zero slip speed).
    pub stick: Vec<bool>,
    /// The energy balance ([`crate::energy`]), cumulative from the first row, J:
    /// the work of the joint torques on the arm.
    pub work_torque: Vec<f64>,
    /// Energy dissipated by the modal damping, J.
    pub dissipation_modal: Vec<f64>,
    /// Energy dissipated by friction, J.
    pub dissipation_friction: Vec<f64>,
    /// Energy lost in impacts (the jumps of H at contact events), J.
    pub dissipation_impact: Vec<f64>,
    /// Spring energy stored in a compliant surface, `k delta^2 / 2`, J (0 for the
    /// other laws).
    pub contact_potential: Vec<f64>,
    /// Energy dissipated by a compliant surface (its damper, and the spring energy
    /// not returned while its force is clamped at zero), J.
    pub dissipation_contact: Vec<f64>,
    /// `H - H0 - work_torque + dissipation_modal + dissipation_friction +
    /// dissipation_impact + (contact_potential - contact_potential0) +
    /// dissipation_contact`, J: zero for the exact solution, the integrator's error
    /// (and the rigid contact's drift control) otherwise.
    pub residual: Vec<f64>,
    /// The rigid contact's events, one entry per impact or stick impulse, in time
    /// order (not one per row: events fall between the sample instants). Empty
    /// for a compliant surface (its force is finite) and without a surface.
    pub impacts: Vec<ImpactEvent>,
}

/// What a rigid contact's event was (the `/arm/impact` field `kind`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ImpactKind {
    /// The impact map at a touch ([`crate::contact::impact`], bounces included):
    /// a normal impulse only.
    #[default]
    Impact,
    /// The impulse at a stick's end ([`crate::contact::stick_impact`]): normal and
    /// tangential parts.
    Stick,
}

impl ImpactKind {
    /// The name in the log: "impact" or "stick".
    pub fn name(self) -> &'static str {
        match self {
            ImpactKind::Impact => "impact",
            ImpactKind::Stick => "stick",
        }
    }

    /// The kind named `name` in a log.
    pub fn from_name(name: &str) -> Option<Self> {
        [ImpactKind::Impact, ImpactKind::Stick].into_iter().find(|k| k.name() == name)
    }
}

/// One impulsive event of a rigid contact (the `/arm/impact` message): what
/// [`crate::sim::ImpulseStats`] sums, event by event.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImpactEvent {
    /// Time of the event, s (the located event time).
    pub t: f64,
    /// Impact or stick impulse.
    pub kind: ImpactKind,
    /// Normal impulse, N s, along the surface normal into the free side (> 0
    /// pushes the tip out).
    pub normal_impulse: f64,
    /// Tangential impulse, N s, along the surface tangent (the stick impulse; 0 at
    /// a plain impact).
    pub tangential_impulse: f64,
    /// What the event takes out of the free Hamiltonian, `H- - H+`, J: the
    /// balance's `dissipation_impact` increment at this event.
    pub energy_loss: f64,
}

/// Impact events the log reserves room for when it is built (40 kB): a run
/// that bounces and rests a few hundred times (the paper case under a plain
/// holding law) allocates nothing for them. Beyond, the simulator grows the
/// column at a period's start, before it could fill within the period
/// ([`crate::sim::MAX_EVENTS_PER_PERIOD`]), never inside one.
pub const IMPACTS_RESERVED: usize = 1024;

impl Log {
    pub(super) fn with_capacity(modes: usize, rows: usize, measured: bool) -> Self {
        Self {
            modes,
            t: Vec::with_capacity(rows),
            theta: Vec::with_capacity(2 * rows),
            theta_dot: Vec::with_capacity(2 * rows),
            q: Vec::with_capacity(modes * rows),
            q_dot: Vec::with_capacity(modes * rows),
            tip: Vec::with_capacity(2 * rows),
            tip_deflection: Vec::with_capacity(rows),
            strain_gauge_angle: Vec::with_capacity(rows),
            link1_strain_gauge_angle: Vec::with_capacity(rows),
            energy: Vec::with_capacity(rows),
            tau: Vec::with_capacity(2 * rows),
            tau_cmd: Vec::with_capacity(2 * rows),
            saturated: Vec::with_capacity(2 * rows),
            theta_measured: Vec::with_capacity(if measured { 2 * rows } else { 0 }),
            theta_dot_measured: Vec::with_capacity(if measured { 2 * rows } else { 0 }),
            strain_gauge_angle_measured: Vec::with_capacity(if measured { rows } else { 0 }),
            link1_strain_gauge_angle_measured: Vec::with_capacity(if measured { rows } else { 0 }),
            normal_force_measured: Vec::with_capacity(if measured { rows } else { 0 }),
            theta_desired: Vec::with_capacity(2 * rows),
            lambda: Vec::with_capacity(2 * rows),
            lambda_desired: Vec::with_capacity(2 * rows),
            force_desired: Vec::with_capacity(rows),
            phase: Vec::with_capacity(rows),
            in_contact: Vec::with_capacity(rows),
            normal_force: Vec::with_capacity(rows),
            radius_error: Vec::with_capacity(rows),
            gap: Vec::with_capacity(rows),
            tangential_force: Vec::with_capacity(rows),
            slip_speed: Vec::with_capacity(rows),
            stick: Vec::with_capacity(rows),
            work_torque: Vec::with_capacity(rows),
            dissipation_modal: Vec::with_capacity(rows),
            dissipation_friction: Vec::with_capacity(rows),
            dissipation_impact: Vec::with_capacity(rows),
            contact_potential: Vec::with_capacity(rows),
            dissipation_contact: Vec::with_capacity(rows),
            residual: Vec::with_capacity(rows),
            impacts: Vec::with_capacity(IMPACTS_RESERVED),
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

    /// Removes every row, keeping `modes` and the vectors' capacity (so that a
    /// log emptied after each write allocates nothing more).
    pub fn clear(&mut self) {
        let Log {
            modes: _,
            t,
            theta,
            theta_dot,
            q,
            q_dot,
            tip,
            tip_deflection,
            strain_gauge_angle,
            link1_strain_gauge_angle,
            energy,
            tau,
            tau_cmd,
            saturated,
            theta_measured,
            theta_dot_measured,
            strain_gauge_angle_measured,
            link1_strain_gauge_angle_measured,
            normal_force_measured,
            theta_desired,
            lambda,
            lambda_desired,
            force_desired,
            phase,
            in_contact,
            normal_force,
            radius_error,
            gap,
            tangential_force,
            slip_speed,
            stick,
            work_torque,
            dissipation_modal,
            dissipation_friction,
            dissipation_impact,
            contact_potential,
            dissipation_contact,
            residual,
            impacts,
        } = self;
        for v in [t, theta, theta_dot, q, q_dot, tip, tip_deflection, strain_gauge_angle, link1_strain_gauge_angle, energy, tau] {
            v.clear();
        }
        for v in [tau_cmd, theta_measured, theta_dot_measured, strain_gauge_angle_measured, link1_strain_gauge_angle_measured, normal_force_measured] {
            v.clear();
        }
        saturated.clear();
        for v in [theta_desired, lambda, lambda_desired] {
            v.clear();
        }
        for v in [force_desired, normal_force, radius_error, gap, tangential_force, slip_speed] {
            v.clear();
        }
        for v in [work_torque, dissipation_modal, dissipation_friction, dissipation_impact, contact_potential, dissipation_contact, residual] {
            v.clear();
        }
        phase.clear();
        in_contact.clear();
        stick.clear();
        impacts.clear();
    }
}

/// Rows the simulator's log reserves room for at most when it is built (a longer
/// run's log grows as it goes): 2^20 rows, about 200 MB of address space with two
/// modes, so that a long run streamed by the CLI (which empties the log as it
/// writes it) does not reserve its whole length.
pub const LOG_ROWS_RESERVED: usize = 1 << 20;

/// What a run logs at its sample instants, and its energy balance.
impl Simulator {
    /// Logs every sample instant in (t_last, t_hi]: from the dense output when
    /// `dense` (or when the instant is before the current time), else the state.
    pub(super) fn record_samples(&mut self, t_hi: f64, dense: bool) -> Result<(), Error> {
        loop {
            if self.log_index > self.log_last {
                return Ok(());
            }
            let ts = self.t0 + self.log_index as f64 * self.log_period;
            // The last sample may exceed the duration by a rounding error.
            let last_at_end = self.finished() && self.log_index == self.log_last && !dense;
            if ts > t_hi && !last_at_end {
                return Ok(());
            }
            if !dense && (ts >= self.t || last_at_end) {
                self.y_sample.copy_from_slice(&self.y);
            } else {
                self.integrator.interpolate(ts, &mut self.y_sample);
            }
            self.record(ts)?;
        }
    }

    /// The balance's increments over `[balance_t, tb]` along the last step's dense
    /// output, `theta_b` the joint angles at `tb` (rad): the zero-order hold's torque
    /// work exactly, the rest by Gauss–Legendre quadrature where there is any.
    fn balance_increment(&mut self, tb: f64, theta_b: [f64; 2]) -> Result<EnergyBalance, Error> {
        let mut inc = EnergyBalance::default();
        let ta = self.balance_t;
        if !(tb > ta) {
            return Ok(inc);
        }
        if !self.plant.continuous && self.plant.profile.is_none() {
            let (tau, th) = (self.plant.tau, self.balance_theta);
            inc.work_torque = tau[0] * (theta_b[0] - th[0]) + tau[1] * (theta_b[1] - th[1]);
        }
        if self.plant.energy_needs_quadrature() {
            let (mid, half) = (0.5 * (ta + tb), 0.5 * (tb - ta));
            for (x, w) in energy::GAUSS3 {
                let tn = mid + half * x;
                self.integrator.interpolate(tn, &mut self.y_quad);
                let rate = self.plant.energy_rate(tn, &self.y_quad, &mut self.dy_quad)?;
                inc.add_scaled(&rate, w * half);
            }
        }
        Ok(inc)
    }

    /// Adds the balance's increments up to the current state (after an accepted
    /// step, or at an event before its transition).
    pub(super) fn advance_balance(&mut self) -> Result<(), Error> {
        let theta = [self.y[0], self.y[1]];
        let inc = self.balance_increment(self.t, theta)?;
        self.balance.add_scaled(&inc, 1.0);
        self.balance_t = self.t;
        self.balance_theta = theta;
        Ok(())
    }

    /// The energy balance from the start to the current time (see
    /// [`crate::energy`]; the log's rows hold it at each sample instant).
    pub fn energy_balance(&self) -> EnergyBalance {
        self.balance
    }

    /// Spring energy stored in a compliant surface at coordinates `a`, J (0 for
    /// the other laws and without a surface).
    fn contact_potential_at(&self, a: &[f64]) -> f64 {
        match self.plant.surface {
            Some(SurfaceContact { surface, law: ContactLaw::Compliant { stiffness, .. } }) => {
                energy::contact_potential(stiffness, contact::penetration(&self.plant.model, &surface, a))
            }
            _ => 0.0,
        }
    }

    pub(super) fn record(&mut self, ts: f64) -> Result<(), Error> {
        let d = self.plant.model.dof();
        // The energy balance at the sample: accumulated to the last step's start,
        // plus this step up to the sample (the state's time, when the sample is the
        // current state).
        let inc = self.balance_increment(ts.min(self.t), [self.y_sample[0], self.y_sample[1]])?;
        let mut balance = self.balance;
        balance.add_scaled(&inc, 1.0);
        // Contact force (and, in continuous time, the torques) at the sample.
        self.plant.eval(ts, &self.y_sample, &mut self.dy_sample)?;
        let m = &self.plant.model;
        let (a, p) = self.y_sample.split_at(d);
        let energy = m.hamiltonian(&mut self.plant.data, a, p)?;
        self.v_sample.copy_from_slice(self.plant.data.velocity());
        let tip = m.tip_position(a);
        let report = self.plant.control.report(m, ts, a);
        let (phase, theta_desired) = (report.phase, report.theta_desired);
        let (lambda, lambda_desired, radius_error, gap) = match &self.plant.surface {
            Some(sc) => {
                let lam = lambda_in_form(report.lambda_form, &sc.surface, m, a, self.plant.contact.mu);
                let gap = sc.surface.gap(m, a);
                ([lam, 0.0], report.lambda_desired, sc.surface.radius_error(m, a).unwrap_or(f64::NAN), gap)
            }
            None => ([0.0; 2], [0.0; 2], 0.0, 0.0),
        };
        if self.plant.mode == ContactMode::Rigid {
            self.max_contact_radius_error = self.max_contact_radius_error.max(gap.abs());
        }
        let log = &mut self.log;
        log.t.push(ts);
        log.theta.extend_from_slice(&a[..2]);
        log.theta_dot.extend_from_slice(&self.v_sample[..2]);
        log.q.extend_from_slice(&a[2..]);
        log.q_dot.extend_from_slice(&self.v_sample[2..]);
        log.tip.extend_from_slice(&tip);
        log.tip_deflection.push(m.tip_deflection(a));
        log.strain_gauge_angle.push(m.strain_gauge_angle(a));
        log.link1_strain_gauge_angle.push(m.link1_strain_gauge_angle(a));
        log.energy.push(energy);
        log.tau.extend_from_slice(&self.plant.tau);
        log.tau_cmd.extend_from_slice(&self.tau_cmd);
        log.saturated.extend_from_slice(&self.saturated);
        if let Some(m) = self.chains.as_ref().and_then(|c| c.sensors.as_ref()).map(|s| s.measured) {
            log.theta_measured.extend_from_slice(&m.theta);
            log.theta_dot_measured.extend_from_slice(&m.theta_dot);
            log.strain_gauge_angle_measured.push(m.strain_gauge_angle);
            log.link1_strain_gauge_angle_measured.push(m.link1_strain_gauge_angle);
            log.normal_force_measured.push(m.normal_force);
        }
        log.theta_desired.extend_from_slice(&theta_desired);
        log.lambda.extend_from_slice(&lambda);
        log.lambda_desired.extend_from_slice(&lambda_desired);
        log.force_desired.push(report.force_desired);
        log.phase.push(phase);
        log.in_contact.push(self.plant.mode != ContactMode::Free && self.plant.contact.normal_force > 0.0);
        log.normal_force.push(self.plant.contact.normal_force);
        log.radius_error.push(radius_error);
        log.gap.push(gap);
        log.tangential_force.push(self.plant.contact.tangential_force);
        log.slip_speed.push(if self.plant.surface.is_some() { self.plant.contact.slip_speed } else { 0.0 });
        let stick = self.plant.mode == ContactMode::Rigid
            && self.plant.friction.is_on()
            && matches!(self.plant.tangential, Tangential::Stick { .. });
        log.stick.push(stick);
        let potential = self.contact_potential_at(&self.y_sample[..d]);
        if self.log_index == 0 {
            (self.energy0, self.contact_potential0) = (energy, potential);
        }
        let log = &mut self.log;
        let stored = potential - self.contact_potential0;
        log.work_torque.push(balance.work_torque);
        log.dissipation_modal.push(balance.dissipation_modal);
        log.dissipation_friction.push(balance.dissipation_friction);
        log.dissipation_impact.push(balance.dissipation_impact);
        log.contact_potential.push(potential);
        log.dissipation_contact.push(balance.work_contact - stored);
        log.residual.push(balance.residual(energy - self.energy0));
        self.log_index += 1;
        Ok(())
    }
}
