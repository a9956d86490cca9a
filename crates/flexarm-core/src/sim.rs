//! Stage `sim`: the plant as an ODE, the simulator loop and the sampled log.
//!
//! The state is the Hamiltonian one, `y = [a; p]` (length 2d). The simulator
//! advances in control periods (`1 / controller.rate_hz`, or `sim.dt` when the rate
//! is 0); inside a period the torques are held (zero-order hold) and the chosen
//! integrator takes as many steps as its accuracy needs. Without a law to sample
//! (`controller.kind = "none"`) there are no periods: the integrator's steps run
//! uncut, as long as `sim.max_step` and the tolerance allow. Log samples are taken at
//! exact multiples of `1 / sim.log_rate_hz` from the integrator's dense output, not
//! at integrator steps, so logging costs only the samples it writes.

use crate::constraint::Surface;
use crate::contact::{self, ContactForce, ContactLaw, ContactWork, Friction, Tangential, BAUMGARTE_RATE, PAINLEVE_MARGIN};
use crate::control::{lambda_in_form, registry, Controller, Residual, Sensors};
use crate::energy::{self, EnergyBalance};
use crate::error::Error;
use crate::integrate::{AnyIntegrator, IntegratorKind, IntegratorOptions, OdeSystem, Stats};
use crate::model::{Data, Model};
use crate::scenario::Scenario;

/// Where the tip is with respect to the surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactMode {
    /// Off the surface (or no surface).
    Free,
    /// On the rigid surface: the constraint `g = 0` holds, with multiplier mu >= 0.
    Rigid,
    /// Penetrating the compliant surface (delta > 0): the spring-damper acts.
    Compliant,
}

/// Which of the current mode's event functions crossed zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Event {
    /// The gap (touch), the normal force (release) or the penetration.
    Boundary,
    /// Rigid slip with friction: the slip speed reached zero (stick or reverse).
    SlipEnds,
    /// Rigid stick: |F_t| reached mu_s F_n (slip starts).
    StickEnds,
    /// Rigid slip with friction: the normal force's denominator reached the
    /// Painlevé margin.
    Painleve,
}

/// Rigid slip with friction: the slip-end event fires when the slip speed has
/// reversed by this much (m/s), so that a slip started from rest (speed 0) is not
/// taken for its own end.
pub const SLIP_REVERSAL_SPEED: f64 = 1e-9;

/// A rigid contact with friction starts (at a touch or a slip's end) by testing
/// stick when its slip speed is at most this, m/s; above it, it slips.
pub const STICK_SPEED: f64 = 2.0 * SLIP_REVERSAL_SPEED;

/// The surface and its contact law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceContact {
    /// The circle.
    pub surface: Surface,
    /// How it reacts.
    pub law: ContactLaw,
}

/// The physical arm as an ODE system `y_dot = f(t, y)`: the flexible arm, the
/// surface (rigid or compliant, in its current contact mode) and the joint torques,
/// held over the control period or, in the continuous-time form, computed by the
/// controller at every evaluation.
///
/// A plant built by [`Plant::new`] evaluates afresh every time. The simulator's
/// plant (and a clone of [`Simulator::plant`]) keeps its last evaluation, keyed by
/// the time, the state, the torques, the contact mode and the surface (bitwise),
/// and answers the same request from it; change `model` of such a plant and
/// nothing notices, so build a new one instead.
#[derive(Clone, Debug)]
pub struct Plant {
    /// The arm.
    pub model: Model,
    /// Workspace of the model.
    pub data: Data,
    /// Joint torques held over the current control period, N m.
    pub tau: [f64; 2],
    /// The surface, if any.
    pub surface: Option<SurfaceContact>,
    /// Current contact mode.
    pub mode: ContactMode,
    /// The contact force of the last evaluation.
    pub contact: ContactForce,
    /// The control law (only its interface is known here), evaluated in the RHS
    /// when `continuous`.
    pub control: Box<dyn Controller>,
    /// Controller evaluated continuously (rate_hz = 0) instead of held.
    pub continuous: bool,
    /// Largest torque magnitude each joint's actuator gives, N m: the `[actuator]`
    /// section's `torque_constant * current_limit` (infinite without one). The
    /// law's torques are clipped to it before they are applied.
    pub torque_limit: [f64; 2],
    /// Coulomb friction of the surface ([`Friction::NONE`]: frictionless, and none
    /// of the friction code runs).
    pub friction: Friction,
    /// Rigid contact with friction: slipping (and which way) or sticking (and where).
    pub tangential: Tangential,
    /// A failure met inside a right-hand side (the Painlevé case, a singular stick
    /// constraint), reported if the integrator then fails; cleared after each
    /// accepted step.
    pending: Option<Error>,
    work: ContactWork,
    v: Vec<f64>,
    /// The last evaluation, answered again for the same point (see [`Plant::eval`]).
    last: LastEval,
}

/// The inputs and outputs of the plant's last evaluation. The simulator asks for
/// the same point several times: the event function after a step is evaluated at
/// the state where Dormand-Prince's last stage (FSAL) has just evaluated, the
/// sensor sample at the period's end at the same state again, and the first stage
/// after a torque change at the state where the contact check has just evaluated
/// with the new torques. A repeat is answered from here bit for bit; an
/// evaluation carried over to new torques ([`Plant::set_torque`]) equals a fresh
/// one to rounding.
#[derive(Clone, Debug)]
struct LastEval {
    /// Off for a plant used on its own (its public fields may change between calls).
    enabled: bool,
    valid: bool,
    t: f64,
    tau: [f64; 2],
    mode: ContactMode,
    surface: Option<SurfaceContact>,
    friction: Friction,
    tangential: Tangential,
    y: Vec<f64>,
    dydt: Vec<f64>,
    data: Data,
    contact: ContactForce,
    /// Rigid contact: G and the joint rows of M^-1 G^T and G M^-1 G^T at `y`, for
    /// carrying the evaluation over to new torques ([`Plant::set_torque`]).
    g: Vec<f64>,
    w_joint: [f64; 2],
    gmg: f64,
}

impl LastEval {
    fn new(model: &Model) -> Self {
        let d = model.dof();
        Self {
            enabled: false,
            valid: false,
            t: 0.0,
            tau: [0.0; 2],
            mode: ContactMode::Free,
            surface: None,
            friction: Friction::NONE,
            tangential: Tangential::default(),
            y: vec![0.0; 2 * d],
            dydt: vec![0.0; 2 * d],
            data: Data::new(model),
            contact: ContactForce::default(),
            g: vec![0.0; d],
            w_joint: [0.0; 2],
            gmg: 0.0,
        }
    }

    fn matches(&self, t: f64, y: &[f64], tau: [f64; 2], plant: &Plant) -> bool {
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        self.valid
            && same(self.t, t)
            && plant.mode == self.mode
            && plant.surface == self.surface
            && plant.friction == self.friction
            && plant.tangential == self.tangential
            && same(self.tau[0], tau[0])
            && same(self.tau[1], tau[1])
            && self.y.iter().zip(y).all(|(a, b)| same(*a, *b))
    }
}

/// `tau` clipped to `[-limit_i, limit_i]` per joint (the actuator's saturation);
/// the identity (the same bits) for an infinite limit.
#[inline]
pub fn saturate(tau: [f64; 2], limit: [f64; 2]) -> [f64; 2] {
    [0, 1].map(|i| if limit[i].is_finite() { tau[i].clamp(-limit[i], limit[i]) } else { tau[i] })
}

impl Plant {
    /// A plant for `model` with zero torque, no surface, no controller.
    pub fn new(model: Model) -> Self {
        let data = Data::new(&model);
        let work = ContactWork::new(&model);
        let v = vec![0.0; model.dof()];
        let last = LastEval::new(&model);
        Self {
            model,
            data,
            tau: [0.0; 2],
            surface: None,
            mode: ContactMode::Free,
            contact: ContactForce::default(),
            control: registry::zero_torque(),
            continuous: false,
            torque_limit: [f64::INFINITY; 2],
            friction: Friction::NONE,
            tangential: Tangential::default(),
            pending: None,
            work,
            v,
            last,
        }
    }

    /// Forgets the last evaluation (after the plant's settings change).
    fn forget(&mut self) {
        self.last.valid = false;
    }

    /// Evaluates the equations of motion in the current mode; sets `contact` and
    /// leaves the factorisation of M(a) and the velocity in `data`.
    pub fn eval(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), Error> {
        self.eval_keep(t, y, dydt, true)
    }

    /// [`Plant::eval`]; `keep` says whether to remember this evaluation for a
    /// repeated request (the integrator's inner stages are never asked again).
    fn eval_keep(&mut self, t: f64, y: &[f64], dydt: &mut [f64], keep: bool) -> Result<(), Error> {
        let memo = self.last.enabled && !self.continuous;
        if memo && self.last.matches(t, y, self.tau, self) {
            dydt.copy_from_slice(&self.last.dydt);
            self.data.copy_from(&self.last.data);
            self.contact = self.last.contact;
            return Ok(());
        }
        // An evaluation that is not kept leaves the kept one (its own copies) valid:
        // DOP853's dense stages come after its FSAL stage.
        if keep {
            self.last.valid = false;
        }
        self.eval_uncached(t, y, dydt)?;
        if memo && keep {
            let last = &mut self.last;
            last.t = t;
            last.tau = self.tau;
            last.mode = self.mode;
            last.surface = self.surface;
            last.friction = self.friction;
            last.tangential = self.tangential;
            last.y.copy_from_slice(y);
            last.dydt.copy_from_slice(dydt);
            last.data.copy_from(&self.data);
            last.contact = self.contact;
            if self.mode == ContactMode::Rigid {
                last.g.copy_from_slice(&self.work.g_a);
                last.w_joint = [self.work.w[0], self.work.w[1]];
                last.gmg = self.work.gmg;
            }
            last.valid = true;
        }
        Ok(())
    }

    /// Holds the torques `tau` from now on. The right-hand side is affine in the
    /// torques: `p_dot` gains `[dtau, 0]` and, in rigid contact, the multiplier
    /// changes by `-(M^-1 G^T)_joint . dtau / (G M^-1 G^T)` along `G`. So the last
    /// evaluation carries over to the new torques (equal to a fresh one to
    /// rounding) and the first stage after a torque change costs nothing. A rigid
    /// contact with friction (whose force direction and stick system the carry does
    /// not know) evaluates afresh instead.
    pub fn set_torque(&mut self, tau: [f64; 2]) {
        self.tau = tau;
        let last = &mut self.last;
        if !last.valid {
            return;
        }
        // From the torques the kept evaluation was made (or carried) with.
        let dtau = [tau[0] - last.tau[0], tau[1] - last.tau[1]];
        let rigid_friction = last.mode == ContactMode::Rigid && last.friction.is_on();
        if self.continuous || rigid_friction || !(dtau[0].is_finite() && dtau[1].is_finite()) {
            last.valid = false;
            return;
        }
        let d = last.g.len();
        last.dydt[d] += dtau[0];
        last.dydt[d + 1] += dtau[1];
        if last.mode == ContactMode::Rigid {
            let dmu = -(last.w_joint[0] * dtau[0] + last.w_joint[1] * dtau[1]) / last.gmg;
            for i in 0..d {
                last.dydt[d + i] += dmu * last.g[i];
            }
            last.contact.mu += dmu;
            last.contact.normal_force = last.contact.mu;
        }
        last.tau = tau;
    }

    /// The rates of the energy balance's terms at `(t, y)` (scratch `dydt`), for the
    /// quadrature along an accepted step ([`crate::energy::power`]). A measurement:
    /// the kept evaluation, the torques held, the contact force and a pending
    /// failure are left as they were, so that the run goes exactly as without it.
    fn energy_rate(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<EnergyBalance, Error> {
        let (tau, contact) = (self.tau, self.contact);
        let pending = self.pending.take();
        let evaluated = self.eval_uncached(t, y, dydt);
        let in_contact = self.mode != ContactMode::Free;
        let rate = crate::energy::power(
            &self.model,
            self.data.velocity(),
            self.tau,
            &self.contact,
            self.continuous,
            in_contact && self.friction.is_on(),
            self.mode == ContactMode::Compliant,
        );
        self.pending = pending;
        (self.tau, self.contact) = (tau, contact);
        evaluated.map(|()| rate)
    }

    /// Whether the balance needs quadrature in the current mode: modal damping, a
    /// continuous-time law, a compliant contact or friction in contact. (Otherwise
    /// the torque work of the zero-order hold is exact and nothing else flows.)
    fn energy_needs_quadrature(&self) -> bool {
        self.model.has_modal_damping()
            || self.model.has_joint_friction()
            || self.continuous
            || self.mode == ContactMode::Compliant
            || (self.mode == ContactMode::Rigid && self.friction.is_on())
    }

    fn eval_uncached(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), Error> {
        let d = self.model.dof();
        if self.continuous {
            let (a, p) = y.split_at(d);
            self.model.velocity_into(&mut self.data, a, p, &mut self.v)?;
            let s = Sensors {
                t,
                a,
                a_dot: &self.v,
                tip: self.model.tip_position(a),
                tip_deflection: self.model.tip_deflection(a),
                strain_gauge_angle: self.model.strain_gauge_angle(a),
                link1_strain_gauge_angle: self.model.link1_strain_gauge_angle(a),
                normal_force: self.contact.normal_force,
                in_contact: self.mode != ContactMode::Free,
            };
            self.tau = saturate(self.control.continuous_torque(&self.model, &s)?, self.torque_limit);
        }
        self.model.dynamics_into(&mut self.data, y, self.tau, None, dydt)?;
        self.contact = ContactForce::default();
        if let Some(sc) = &self.surface {
            match (self.mode, sc.law) {
                (ContactMode::Rigid, _) if self.friction.is_on() => {
                    let c = contact::rigid_friction_multiplier(
                        &self.model,
                        &self.data,
                        &sc.surface,
                        &self.friction,
                        self.tangential,
                        &mut self.work,
                        y,
                        dydt,
                    );
                    self.contact = c;
                    if !c.mu.is_finite() {
                        let e = Error::Diverged {
                            t,
                            reason: format!(
                                "singular stick constraint at t = {t} s: the gap and tangential rows [G; T] M^-1 [G; T]^T are dependent (the arm is singular at the tip)"
                            ),
                        };
                        self.pending = Some(e.clone());
                        return Err(e);
                    }
                    if matches!(self.tangential, Tangential::Slip { direction } if direction != 0.0)
                        && self.friction.kinetic_coefficient > 0.0
                        && c.slip_denominator_ratio <= PAINLEVE_MARGIN
                    {
                        self.pending = Some(self.painleve_error(t));
                    }
                }
                (ContactMode::Rigid, _) => {
                    self.contact = contact::rigid_multiplier(&self.model, &self.data, &sc.surface, &mut self.work, y, dydt);
                }
                (ContactMode::Compliant, ContactLaw::Compliant { stiffness, damping }) => {
                    self.contact = contact::compliant_force(
                        &self.model,
                        &self.data,
                        &sc.surface,
                        stiffness,
                        damping,
                        &self.friction,
                        &mut self.work,
                        y,
                        dydt,
                    );
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The message of the Painlevé case at the last evaluation (rigid slip with
    /// friction).
    fn painleve_error(&self, t: f64) -> Error {
        let direction = match self.tangential {
            Tangential::Slip { direction } => direction,
            Tangential::Stick { .. } => 0.0,
        };
        let c = &self.contact;
        let gmg = self.work.gmg;
        Error::Diverged {
            t,
            reason: format!(
                "Painlevé paradox at t = {t} s: G M^-1 (G - sigma mu_k T)^T = {:.6e} 1/kg <= {PAINLEVE_MARGIN} G M^-1 G^T = {:.6e} 1/kg \
                 with mu_k = {}, sigma = {direction}: rigid slip with this friction has no consistent normal force (none or several); \
                 use a smaller contact.friction_kinetic or contact.model = \"compliant\"",
                c.slip_denominator_ratio * gmg,
                PAINLEVE_MARGIN * gmg,
                self.friction.kinetic_coefficient,
            ),
        }
    }

    /// The event function of the current mode at `y` (scratch `dydt`): positive
    /// while the mode holds, crossing zero where it must change. Free: the gap
    /// (m; -penetration for the compliant law); rigid contact: the multiplier mu,
    /// and with friction the smallest of mu and, slipping, `sigma v_s +`
    /// [`SLIP_REVERSAL_SPEED`] and the Painlevé ratio minus [`PAINLEVE_MARGIN`],
    /// sticking, `mu_s mu - |mu_t|`; compliant contact: the penetration.
    pub fn event_value(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<f64, Error> {
        Ok(self.event_value_kind(t, y, dydt)?.0)
    }

    /// [`Plant::event_value`] and which event function it is: the one crossed
    /// (negative) first in the order Painlevé, boundary, tangential; when none is
    /// negative, the smallest.
    fn event_value_kind(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(f64, Event), Error> {
        let Some(sc) = self.surface else { return Ok((1.0, Event::Boundary)) };
        let d = self.model.dof();
        let a = &y[..d];
        Ok(match (self.mode, sc.law) {
            (ContactMode::Free, ContactLaw::Rigid { .. }) => (sc.surface.gap(&self.model, a), Event::Boundary),
            (ContactMode::Free, ContactLaw::Compliant { .. }) => (-contact::penetration(&self.model, &sc.surface, a), Event::Boundary),
            (ContactMode::Rigid, _) => {
                self.eval(t, y, dydt)?;
                let c = self.contact;
                if !self.friction.is_on() {
                    return Ok((c.mu, Event::Boundary));
                }
                // Candidates in the order of precedence.
                let mut values = [(f64::INFINITY, Event::Painleve), (c.mu, Event::Boundary), (f64::INFINITY, Event::SlipEnds)];
                match self.tangential {
                    Tangential::Slip { direction } if direction != 0.0 => {
                        if self.friction.kinetic_coefficient > 0.0 {
                            values[0].0 = c.slip_denominator_ratio - PAINLEVE_MARGIN;
                        }
                        values[2].0 = direction * c.slip_speed + SLIP_REVERSAL_SPEED;
                    }
                    Tangential::Slip { .. } => {}
                    Tangential::Stick { .. } => {
                        values[2] = (self.friction.static_coefficient * c.mu - c.tangential_force.abs(), Event::StickEnds);
                    }
                }
                let crossed = values.iter().find(|(v, _)| *v < 0.0);
                let smallest = values.iter().fold(values[0], |m, x| if x.0 < m.0 { *x } else { m });
                match crossed {
                    Some(&(_, kind)) => (smallest.0, kind),
                    None => smallest,
                }
            }
            (ContactMode::Compliant, _) => (contact::penetration(&self.model, &sc.surface, a), Event::Boundary),
        })
    }
}

impl OdeSystem for Plant {
    fn dim(&self) -> usize {
        2 * self.model.dof()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        if self.eval_keep(t, y, dydt, false).is_err() {
            // A singular inertia matrix only arises from a non-finite state; the
            // integrator's finiteness check turns this into a typed error.
            dydt.fill(f64::NAN);
        }
    }

    fn rhs_at_end(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        if self.eval_keep(t, y, dydt, true).is_err() {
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
}

pub use crate::control::Phase;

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
            strain_gauge_angle: Vec::with_capacity(rows),
            link1_strain_gauge_angle: Vec::with_capacity(rows),
            energy: Vec::with_capacity(rows),
            tau: Vec::with_capacity(2 * rows),
            theta_desired: Vec::with_capacity(2 * rows),
            lambda: Vec::with_capacity(2 * rows),
            lambda_desired: Vec::with_capacity(2 * rows),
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
            theta_desired,
            lambda,
            lambda_desired,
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
        } = self;
        for v in [t, theta, theta_dot, q, q_dot, tip, tip_deflection, strain_gauge_angle, link1_strain_gauge_angle, energy, tau] {
            v.clear();
        }
        for v in [theta_desired, lambda, lambda_desired] {
            v.clear();
        }
        for v in [normal_force, radius_error, gap, tangential_force, slip_speed] {
            v.clear();
        }
        for v in [work_torque, dissipation_modal, dissipation_friction, dissipation_impact, contact_potential, dissipation_contact, residual] {
            v.clear();
        }
        phase.clear();
        in_contact.clear();
        stick.clear();
    }
}

/// Rows the simulator's log reserves room for at most when it is built (a longer
/// run's log grows as it goes): 2^20 rows, about 200 MB of address space with two
/// modes, so that a long run streamed by the CLI (which empties the log as it
/// writes it) does not reserve its whole length.
pub const LOG_ROWS_RESERVED: usize = 1 << 20;

/// Largest number of contact events (touch, release) in one control period before
/// the run is declared chattering.
pub const MAX_EVENTS_PER_PERIOD: usize = 64;

/// A rigid contact whose tip leaves the surface by more than this (m) after the
/// projection has failed stops the run.
pub const CONSTRAINT_DRIFT_LIMIT: f64 = 1e-6;

/// A rigid contact is projected back onto the surface at a control period's start
/// when its radius error exceeds this (m), or its normal speed this times the
/// Baumgarte rate (m/s). Below it the Baumgarte term alone keeps the drift down
/// (about 1e-12 m in the paper case).
pub const PROJECTION_TOLERANCE: f64 = 1e-10;

/// Normal approach speed below which an impact is plastic whatever the restitution,
/// m/s: bounces on a wall the arm is pressed against shrink geometrically, infinitely
/// many in finite time (Zeno); below this speed the tip comes to rest instead.
pub const RESTING_SPEED: f64 = 1e-4;

/// Penetration tolerated before a touch is declared (m): a release leaves the tip
/// on the surface with zero approach rate, and integration noise must not make it
/// touch again at once.
const TOUCH_TOLERANCE: f64 = 1e-10;

/// The simulator: plant, control law, integrator, state, clock and log. The same
/// `step` runs in the CLI and in Python.
///
/// Each control period starts with a sensor sample: the law reads it and returns
/// the torques held over the period (an external law takes them from the caller).
/// The log's row at the start time is written with the first period's torques, at
/// the first step.
#[derive(Clone, Debug)]
pub struct Simulator {
    plant: Plant,
    integrator: AnyIntegrator,
    integrator_kind: IntegratorKind,
    integrator_options: IntegratorOptions,
    /// The law as built, restored by [`Simulator::reset`].
    initial_control: Box<dyn Controller>,
    /// Default start state of [`Simulator::reset`]: `a` and `a_dot`, length d each.
    initial_a: Vec<f64>,
    initial_a_dot: Vec<f64>,
    /// State `[a; p]`, length 2d.
    y: Vec<f64>,
    /// Dense-output scratch, length 2d.
    y_sample: Vec<f64>,
    /// Derivative scratch, length 2d.
    dy_sample: Vec<f64>,
    /// Velocity scratch, length d.
    v_sample: Vec<f64>,
    /// Event root-finding scratch, length 2d.
    y_event: Vec<f64>,
    t: f64,
    /// Start time: control periods begin at `t0 + k period`, log samples at
    /// `t0 + k log_period`.
    t0: f64,
    duration: f64,
    period: f64,
    /// No control periods (`controller.kind = "none"`): the law is sampled once,
    /// the integrator's steps run uncut, and [`Simulator::step`] takes one of them.
    free_running: bool,
    /// Free running: consecutive steps that ended at a contact event.
    event_streak: usize,
    /// Index of the next control period boundary.
    period_index: u64,
    /// The law has been sampled for the period starting at `t`.
    sampled: bool,
    log_period: f64,
    /// Index of the next log sample.
    log_index: u64,
    /// Index of the last log sample (at or just before `duration`).
    log_last: u64,
    log: Log,
    /// Touches and releases so far.
    events: u64,
    /// Time of the first touch, s.
    first_touch: Option<f64>,
    /// Largest |gap| seen at a log sample in rigid contact, m.
    max_contact_radius_error: f64,
    /// The energy balance accumulated from the start to `balance_t` (the end of the
    /// last accepted step, or an event).
    balance: EnergyBalance,
    balance_t: f64,
    /// Joint angles at `balance_t`, rad (the zero-order hold's torque work).
    balance_theta: [f64; 2],
    /// H and the compliant surface's spring energy at the first row, J.
    energy0: f64,
    contact_potential0: f64,
    /// Quadrature scratch, length 2d each.
    y_quad: Vec<f64>,
    dy_quad: Vec<f64>,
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

/// The surface and contact law of `scenario`, if it has a surface.
fn surface_of(scenario: &Scenario) -> Option<SurfaceContact> {
    let f = &scenario.file;
    if f.surface.shape == "none" {
        return None;
    }
    let law = if f.contact.model == "compliant" {
        ContactLaw::Compliant { stiffness: f.contact.stiffness, damping: f.contact.damping }
    } else {
        ContactLaw::Rigid { restitution: f.contact.restitution }
    };
    Some(SurfaceContact { surface: f.surface.surface()?, law })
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
    /// initial state of `scenario`.
    pub fn new(scenario: &Scenario) -> Result<Self, Error> {
        let model = scenario.model()?;
        let surface = surface_of(scenario);
        let control = registry::from_scenario(scenario, &model, surface.map(|s| s.surface))?;
        Self::build(scenario, model, surface, control, scenario.free_running())
    }

    /// Like [`Simulator::new`], with the user's law `control` in the loop instead of
    /// the one `controller.kind` names. A law without a continuous-time form
    /// ([`Controller::continuous`]) needs `controller.rate_hz > 0`.
    pub fn with_controller(scenario: &Scenario, control: Box<dyn Controller>) -> Result<Self, Error> {
        let model = scenario.model()?;
        let surface = surface_of(scenario);
        Self::build(scenario, model, surface, control, false)
    }

    /// Like [`Simulator::new`], with the law `controller.kind` names wrapped in a
    /// [`Residual`]: each period's torques are the law's plus the residual the
    /// caller gives for that period ([`Simulator::step_with_torque`]). An error
    /// for `controller.kind = "external"` (its torques already come from the
    /// caller) and for a continuous-time law (`controller.rate_hz = 0`: a residual
    /// is held over a period).
    pub fn with_residual(scenario: &Scenario) -> Result<Self, Error> {
        let k = &scenario.file.controller;
        if k.kind == "external" {
            return Err(scenario
                .error_at("controller.kind", "a residual needs a law that computes its own torques, not \"external\"")
                .into());
        }
        if k.rate_hz == 0.0 {
            return Err(scenario
                .error_at("controller.rate_hz", "must be > 0 for a residual: the residual is held over a control period")
                .into());
        }
        let model = scenario.model()?;
        let surface = surface_of(scenario);
        let base = registry::from_scenario(scenario, &model, surface.map(|s| s.surface))?;
        Self::build(scenario, model, surface, Box::new(Residual::new(base)?), false)
    }

    fn build(
        scenario: &Scenario,
        model: Model,
        surface: Option<SurfaceContact>,
        control: Box<dyn Controller>,
        free_running: bool,
    ) -> Result<Self, Error> {
        let f = &scenario.file;
        let kind: IntegratorKind = f.sim.integrator.parse().map_err(|_| {
            Error::Scenario(scenario.error_at("sim.integrator", "unknown integrator"))
        })?;
        let continuous = f.controller.rate_hz == 0.0 && !free_running;
        if continuous && !control.continuous() {
            return Err(scenario
                .error_at(
                    "controller.rate_hz",
                    format!("must be > 0 for the {} law: it is sampled only (a rate of 0 asks for a continuous-time law)", control.name()),
                )
                .into());
        }
        let opts = IntegratorOptions {
            rtol: f.sim.rtol,
            atol: f.sim.atol,
            dt: f.sim.dt(),
            max_step: Some(scenario.max_step()),
            ..Default::default()
        };
        let (a, a_dot) = scenario.initial_state();
        let period = if f.controller.rate_hz > 0.0 { 1.0 / f.controller.rate_hz } else { f.sim.dt() };
        let mut sim = Self::from_parts(model, kind, &opts, &a, &a_dot, f.sim.duration, period, 1.0 / f.sim.log_rate_hz)?;
        sim.free_running = free_running;
        sim.plant.surface = surface;
        if surface.is_some() {
            let (mu_s, mu_k) = f.contact.friction();
            sim.plant.friction =
                Friction { static_coefficient: mu_s, kinetic_coefficient: mu_k, regularisation_speed: f.contact.friction_speed };
        }
        sim.initial_control = control.clone();
        sim.plant.control = control;
        sim.plant.continuous = continuous;
        if let Some(act) = &f.actuator {
            sim.plant.torque_limit = [0, 1].map(|i| act.torque_constant[i] * act.current_limit[i]);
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
            log: Log::with_capacity(modes, rows),
            events: 0,
            first_touch: None,
            max_contact_radius_error: 0.0,
            balance: EnergyBalance::default(),
            balance_t: 0.0,
            balance_theta: [0.0; 2],
            energy0: 0.0,
            contact_potential0: 0.0,
            y_quad: vec![0.0; 2 * d],
            dy_quad: vec![0.0; 2 * d],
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
        self.log = Log::with_capacity(self.log.modes, self.log.t.capacity());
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
    pub fn torque(&self) -> [f64; 2] {
        self.plant.tau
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
    /// coming period (the normal force under the torques held so far).
    pub fn sensors(&mut self) -> Result<SensorReading, Error> {
        self.y_sample.copy_from_slice(&self.y);
        self.plant.eval(self.t, &self.y_sample, &mut self.dy_sample)?;
        let d = self.plant.model.dof();
        let a = &self.y[..d];
        Ok(SensorReading {
            t: self.t,
            a: a.to_vec(),
            a_dot: self.plant.data.velocity().to_vec(),
            tip: self.plant.model.tip_position(a),
            tip_deflection: self.plant.model.tip_deflection(a),
            strain_gauge_angle: self.plant.model.strain_gauge_angle(a),
            link1_strain_gauge_angle: self.plant.model.link1_strain_gauge_angle(a),
            normal_force: self.plant.contact.normal_force,
            in_contact: self.plant.mode != ContactMode::Free,
        })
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

    /// Counters so far.
    pub fn stats(&self) -> RunStats {
        RunStats {
            t: self.t,
            integrator: self.integrator.stats(),
            samples: self.log_index as usize,
            contact_events: self.events,
            first_touch: self.first_touch,
            max_contact_radius_error: self.max_contact_radius_error,
        }
    }

    /// Samples the sensors at the current state and lets the law choose the torques
    /// of the coming period (zero-order hold). A torque change is a discontinuity
    /// of the right-hand side, so the integrator drops its FSAL. On an error
    /// nothing has changed: the period is sampled again at the next step.
    fn sample_controller(&mut self) -> Result<(), Error> {
        let d = self.plant.model.dof();
        // The force sensor reads the contact force under the torque held so far.
        self.y_sample.copy_from_slice(&self.y);
        self.plant.eval(self.t, &self.y_sample, &mut self.dy_sample)?;
        let normal_force = self.plant.contact.normal_force;
        self.v_sample.copy_from_slice(self.plant.data.velocity());
        let a = &self.y[..d];
        let m = &self.plant.model;
        let sensors = Sensors {
            t: self.t,
            a,
            a_dot: &self.v_sample,
            tip: m.tip_position(a),
            tip_deflection: m.tip_deflection(a),
            strain_gauge_angle: m.strain_gauge_angle(a),
            link1_strain_gauge_angle: m.link1_strain_gauge_angle(a),
            normal_force,
            in_contact: self.plant.mode != ContactMode::Free,
        };
        let tau = self
            .plant
            .control
            .sample(m, &sensors, self.period)
            .map_err(|e| Error::Diverged { t: self.t, reason: format!("controller: {e}") })?;
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(Error::Diverged {
                t: self.t,
                reason: format!("controller: the {} law returned non-finite torques [{}, {}]", self.plant.control.name(), tau[0], tau[1]),
            });
        }
        let tau = saturate(tau, self.plant.torque_limit);
        if self.plant.continuous {
            self.integrator.reset();
        } else if tau != self.plant.tau {
            self.plant.set_torque(tau);
            // The evaluation at (t, y) carried over to the new torques is the next
            // step's first stage: the integrator need not evaluate it again.
            let last = &self.plant.last;
            if last.valid && last.t.to_bits() == self.t.to_bits() && last.y == self.y {
                self.integrator.reset_at_end(self.t, &self.y, &last.dydt);
            } else {
                self.integrator.reset();
            }
        }
        Ok(())
    }

    /// Gives the law that takes its torques from the caller (`external`) the
    /// torques `[tau1, tau2]` (N m, finite) for the coming period, then advances by
    /// it ([`Simulator::step`]). An error, the state untouched, for a law that
    /// computes its own torques.
    pub fn step_with_torque(&mut self, tau: [f64; 2]) -> Result<(), Error> {
        if self.finished() {
            return Ok(());
        }
        if !self.plant.control.takes_commands() {
            return Err(Error::InvalidArgument(format!(
                "the {} law computes its own torques: step() takes none (only controller.kind = \"external\" does)",
                self.plant.control.name()
            )));
        }
        if self.sampled {
            return Err(Error::InvalidArgument("the current control period's torques are already held".into()));
        }
        self.plant.control.command(tau)?;
        self.step()
    }

    /// Advances by one control period (held torques), logging every sample instant
    /// passed on the way, locating contact events on the dense output. Without
    /// periods ([`Simulator::free_running`]: `controller.kind = "none"`) it takes
    /// one integrator step instead (ending early at a contact event), as long as
    /// the integrator's accuracy allows, never past the duration. Does nothing
    /// once the run is finished.
    pub fn step(&mut self) -> Result<(), Error> {
        if self.finished() {
            return Ok(());
        }
        if !self.sampled {
            self.sample_controller()?;
            self.sampled = true;
            if self.log_index == 0 {
                // The first row, with the first period's torques.
                self.y_sample.copy_from_slice(&self.y);
                self.record(self.t0)?;
            }
        }
        let t_next = if self.free_running {
            self.duration
        } else {
            self.period_index += 1;
            (self.t0 + self.period_index as f64 * self.period).min(self.duration)
        };
        // Drift control of a rigid contact, and a release forced by the new torques
        // (free running: before every step).
        if self.plant.mode == ContactMode::Rigid {
            let (mut v, mut kind) = self.event_value_kind_at_current()?;
            let drift = self.plant.contact;
            let (normal, speed) = (drift.gap.abs(), drift.gap_rate.abs());
            if normal > PROJECTION_TOLERANCE || speed > PROJECTION_TOLERANCE * BAUMGARTE_RATE {
                self.project()?;
                (v, kind) = self.event_value_kind_at_current()?;
            }
            if v < 0.0 {
                self.transition(kind)?;
                self.integrator.reset();
            }
        }
        let mut events_here = 0;
        while self.t < t_next {
            if let Err(e) = self.integrator.step(&mut self.plant, &mut self.t, &mut self.y, t_next) {
                // A failure the right-hand side met (Painlevé, singular stick) says
                // more than the integrator's non-finite state.
                return Err(self.plant.pending.take().unwrap_or(e.into()));
            }
            self.plant.pending = None;
            let (value, _) = self.event_value_kind_at_current()?;
            let threshold = self.event_threshold();
            if value < threshold {
                events_here += 1;
                if events_here > MAX_EVENTS_PER_PERIOD {
                    return Err(Error::Diverged {
                        t: self.t,
                        reason: format!(
                            "contact chattering: more than {MAX_EVENTS_PER_PERIOD} contact events (touch, release, stick, slip) in one control period"
                        ),
                    });
                }
                let (t_event, kind) = self.locate_event(threshold)?;
                // Samples up to the event come from this step's dense output.
                self.record_samples(t_event, true)?;
                self.integrator.interpolate(t_event, &mut self.y_event);
                self.y.copy_from_slice(&self.y_event);
                self.t = t_event;
                self.advance_balance()?;
                self.transition(kind)?;
                self.integrator.reset();
                if self.free_running {
                    self.event_streak += 1;
                    if self.event_streak > MAX_EVENTS_PER_PERIOD {
                        return Err(Error::Diverged {
                            t: self.t,
                            reason: format!(
                                "contact chattering: more than {MAX_EVENTS_PER_PERIOD} contact events (touch, release, stick, slip) in a row, each within one integrator step of the last"
                            ),
                        });
                    }
                    break;
                }
                // A sample exactly at the event instant is already logged.
                continue;
            }
            self.record_samples(self.t, false)?;
            self.advance_balance()?;
            if self.free_running {
                self.event_streak = 0;
                break;
            }
        }
        // Divergence: a tip deflection beyond the link's length is far outside the
        // small-deflection beam model (an unstable loop gets there in milliseconds,
        // and would otherwise grind on with ever smaller steps).
        let de = self.plant.model.tip_deflection(&self.y[..self.plant.model.dof()]);
        let l2 = self.plant.model.params.link2.length;
        if !(de.abs() <= l2) {
            return Err(Error::Diverged {
                t: self.t,
                reason: format!("diverged: the tip deflection {de:.3e} m exceeds the link length {l2} m"),
            });
        }
        // Free running: the law was sampled once, for the whole run.
        self.sampled = self.free_running;
        Ok(())
    }

    /// Runs to the end.
    pub fn run(&mut self) -> Result<RunStats, Error> {
        while !self.finished() {
            self.step()?;
        }
        Ok(self.stats())
    }

    fn event_value_at_current(&mut self) -> Result<f64, Error> {
        Ok(self.event_value_kind_at_current()?.0)
    }

    fn event_value_kind_at_current(&mut self) -> Result<(f64, Event), Error> {
        self.y_sample.copy_from_slice(&self.y);
        self.plant.event_value_kind(self.t, &self.y_sample, &mut self.dy_sample)
    }

    /// The event fires below this value: a touch of the rigid surface needs a
    /// penetration of [`TOUCH_TOLERANCE`]; other events fire at zero.
    fn event_threshold(&self) -> f64 {
        match (self.plant.mode, self.plant.surface) {
            (ContactMode::Free, Some(SurfaceContact { law: ContactLaw::Rigid { .. }, .. })) => -TOUCH_TOLERANCE,
            _ => 0.0,
        }
    }

    /// Finds the event time in the last step `[t_prev, t]` where the event value
    /// crosses `threshold`, by the Illinois variant of regula falsi on the dense
    /// output; returns a time at which the value is at or above the threshold's
    /// crossing to within 1e-13 s, and which event function crossed (at the other
    /// end of the final bracket).
    fn locate_event(&mut self, threshold: f64) -> Result<(f64, Event), Error> {
        let mut t0 = self.integrator.t_prev();
        let mut t1 = self.t;
        self.integrator.interpolate(t0, &mut self.y_event);
        let (v0, kind0) = self.plant.event_value_kind(t0, &self.y_event, &mut self.dy_sample)?;
        let mut f0 = v0 - threshold;
        self.y_event.copy_from_slice(&self.y);
        let (v1, mut kind) = self.plant.event_value_kind(t1, &self.y_event, &mut self.dy_sample)?;
        let mut f1 = v1 - threshold;
        if f0 < 0.0 {
            // Already past at the step start (e.g. right after a transition): the
            // event is at the start.
            return Ok((t0, kind0));
        }
        let mut side = 0i8;
        for _ in 0..100 {
            if t1 - t0 <= 1e-13 * t1.abs().max(1.0) {
                break;
            }
            let mut tm = (t0 * f1 - t1 * f0) / (f1 - f0);
            if !(tm > t0 && tm < t1) {
                tm = 0.5 * (t0 + t1);
            }
            self.integrator.interpolate(tm, &mut self.y_event);
            let (vm, kind_m) = self.plant.event_value_kind(tm, &self.y_event, &mut self.dy_sample)?;
            let fm = vm - threshold;
            if fm >= 0.0 {
                t0 = tm;
                f0 = fm;
                if side == 1 {
                    f1 *= 0.5;
                }
                side = 1;
            } else {
                t1 = tm;
                f1 = fm;
                kind = kind_m;
                if side == -1 {
                    f0 *= 0.5;
                }
                side = -1;
            }
        }
        // The end at which the mode still holds, so the transition starts from a
        // consistent state.
        Ok((t0, kind))
    }

    /// Applies the event `kind` of the current mode at the current state: touch
    /// (impact, then contact if the multiplier pushes; with friction, stick or slip
    /// chosen by [`Simulator::choose_tangential`]), release, compliant engage or
    /// release; with friction, a slip's end (stick, or slip on the other way), a
    /// stick's end (slip the way the force drives) and the Painlevé case (an error).
    fn transition(&mut self, kind: Event) -> Result<(), Error> {
        // The energy balance: what the event takes out of H (an impact, a stick's
        // impulse; nothing at a release or a compliant engage).
        let d = self.plant.model.dof();
        let before = self.plant.model.hamiltonian(&mut self.plant.data, &self.y[..d], &self.y[d..])?;
        self.apply_transition(kind)?;
        let after = self.plant.model.hamiltonian(&mut self.plant.data, &self.y[..d], &self.y[d..])?;
        self.balance.dissipation_impact += before - after;
        Ok(())
    }

    /// See [`Simulator::transition`].
    fn apply_transition(&mut self, kind: Event) -> Result<(), Error> {
        let Some(sc) = self.plant.surface else { return Ok(()) };
        self.events += 1;
        let t = self.t;
        match (self.plant.mode, sc.law) {
            (ContactMode::Free, ContactLaw::Rigid { restitution }) => {
                self.first_touch.get_or_insert(t);
                let m = &self.plant.model;
                let g_dot = contact::gap_rate(m, &mut self.plant.data, &sc.surface, &mut self.plant.work, &self.y)?;
                let speed = g_dot.abs();
                let e = if speed < RESTING_SPEED { 0.0 } else { restitution };
                contact::impact(m, &mut self.plant.data, &sc.surface, e, &mut self.plant.work, &mut self.y)?;
                if e == 0.0 {
                    self.plant.mode = ContactMode::Rigid;
                    self.project()?;
                    if self.plant.friction.is_on() {
                        // The impulse is frictionless (along G); the tangential
                        // state follows from the slip speed after it.
                        self.choose_tangential()?;
                    } else if self.event_value_at_current()? < 0.0 {
                        // Stay on the surface only if it pushes.
                        self.plant.mode = ContactMode::Free;
                    }
                }
            }
            (ContactMode::Rigid, _) if self.plant.friction.is_on() && kind != Event::Boundary => match kind {
                Event::Painleve => {
                    // Afresh, so that the message's G M^-1 G^T is this state's.
                    self.plant.forget();
                    self.contact_in(self.plant.tangential)?;
                    return Err(self.plant.painleve_error(t));
                }
                Event::SlipEnds => self.choose_tangential()?,
                _ => {
                    // Stick ends: slip the way the tangential force needed to hold
                    // the tip would push it back, from exactly zero slip speed.
                    let c = self.contact_in(self.plant.tangential)?;
                    let direction = -c.tangential_force.signum();
                    contact::stick_impact(&self.plant.model, &mut self.plant.data, &sc.surface, &mut self.plant.work, &mut self.y)?;
                    self.start_slip(direction)?;
                }
            },
            (ContactMode::Free, ContactLaw::Compliant { .. }) => {
                self.first_touch.get_or_insert(t);
                self.plant.mode = ContactMode::Compliant;
            }
            (ContactMode::Rigid, _) | (ContactMode::Compliant, _) => {
                self.plant.mode = ContactMode::Free;
                self.plant.tangential = Tangential::default();
            }
        }
        Ok(())
    }

    /// The contact force at the current state in the tangential state `state`
    /// (which the plant keeps).
    fn contact_in(&mut self, state: Tangential) -> Result<ContactForce, Error> {
        self.plant.tangential = state;
        self.y_sample.copy_from_slice(&self.y);
        self.plant.eval(self.t, &self.y_sample, &mut self.dy_sample)?;
        Ok(self.plant.contact)
    }

    /// Rigid contact with friction, at a touch or a slip's end: slip on if the slip
    /// speed exceeds [`STICK_SPEED`]; else stick if the stick multipliers lie in
    /// the friction cone (`mu_n >= 0`, `|mu_t| <= mu_s mu_n`), else slip the way
    /// the force drives (against the tangential force stick would need).
    fn choose_tangential(&mut self) -> Result<(), Error> {
        let Some(sc) = self.plant.surface else { return Ok(()) };
        let vs = self.contact_in(Tangential::Slip { direction: 0.0 })?.slip_speed;
        if vs.abs() > STICK_SPEED {
            return self.start_slip(vs.signum());
        }
        let tip = self.plant.model.tip_position(&self.y[..self.plant.model.dof()]);
        let anchor = sc.surface.arc_length(tip);
        let c = self.contact_in(Tangential::Stick { anchor })?;
        if c.mu >= 0.0 && c.tangential_force.abs() <= self.plant.friction.static_coefficient * c.mu {
            return Ok(());
        }
        if c.tangential_force == 0.0 {
            self.plant.mode = ContactMode::Free;
            self.plant.tangential = Tangential::default();
            return Ok(());
        }
        self.start_slip(-c.tangential_force.signum())
    }

    /// Rigid contact with friction: slip with the slip speed's sign `direction`;
    /// an error in the Painlevé case, a release if the normal force would pull.
    fn start_slip(&mut self, direction: f64) -> Result<(), Error> {
        self.plant.forget();
        let c = self.contact_in(Tangential::Slip { direction })?;
        if self.plant.friction.kinetic_coefficient > 0.0 && c.slip_denominator_ratio <= PAINLEVE_MARGIN {
            return Err(self.plant.painleve_error(self.t));
        }
        if c.mu < 0.0 {
            self.plant.mode = ContactMode::Free;
            self.plant.tangential = Tangential::default();
        }
        Ok(())
    }

    /// Projects a rigid contact's state onto `g = g_dot = 0`.
    fn project(&mut self) -> Result<(), Error> {
        let Some(sc) = self.plant.surface else { return Ok(()) };
        let g = contact::project(&self.plant.model, &mut self.plant.data, &sc.surface, &mut self.plant.work, &mut self.y)?;
        let drift = g;
        // The torque work from here on starts at the projected angles (the
        // projection's own change of H is left in the balance's residual).
        self.balance_theta = [self.y[0], self.y[1]];
        if drift > CONSTRAINT_DRIFT_LIMIT {
            return Err(Error::Diverged {
                t: self.t,
                reason: format!("constraint drift: the tip is {drift:.3e} m off the surface after projection"),
            });
        }
        Ok(())
    }

    /// Logs every sample instant in (t_last, t_hi]: from the dense output when
    /// `dense` (or when the instant is before the current time), else the state.
    fn record_samples(&mut self, t_hi: f64, dense: bool) -> Result<(), Error> {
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
        if !self.plant.continuous {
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
    fn advance_balance(&mut self) -> Result<(), Error> {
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

    fn record(&mut self, ts: f64) -> Result<(), Error> {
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
        log.theta_desired.extend_from_slice(&theta_desired);
        log.lambda.extend_from_slice(&lambda);
        log.lambda_desired.extend_from_slice(&lambda_desired);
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

/// Placing a state in the middle of a run, for the linearised loop
/// ([`crate::analysis::sampled_map`]).
impl Simulator {
    /// Whether the simulator stands at the start of a control period whose law has
    /// not been sampled yet (between two [`Simulator::step`] calls).
    pub fn at_period_start(&self) -> bool {
        !self.sampled && !self.finished()
    }

    /// Replaces the coordinates `a`, velocities `a_dot` and the torques held over the
    /// period that just ended, `tau` (the force sensor reads the contact force under
    /// them at the coming sample), keeping everything else: the time, the law and
    /// its state, the contact mode, the friction state, the log and the counters.
    /// Only between periods ([`Simulator::at_period_start`]). The caller keeps a
    /// rigid contact's constraint (`g = 0`, `G a_dot = 0`): the state is not
    /// projected. A state of the wrong length or non-finite is an error and changes
    /// nothing.
    pub fn place_state(&mut self, a: &[f64], a_dot: &[f64], tau: [f64; 2]) -> Result<(), Error> {
        if !self.at_period_start() {
            return Err(Error::InvalidArgument(
                "a state can be placed only between control periods (after a step, before the run's end)".into(),
            ));
        }
        self.plant.model.check_state(a, a_dot)?;
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(Error::InvalidArgument(format!("the torques must be finite, got [{}, {}]", tau[0], tau[1])));
        }
        let d = self.plant.model.dof();
        let mut y = vec![0.0; 2 * d];
        y[..d].copy_from_slice(a);
        let (ya, yp) = y.split_at_mut(d);
        self.plant.model.momentum_into(&mut self.plant.data, ya, a_dot, yp)?;
        self.y = y;
        self.plant.forget();
        self.plant.tau = tau;
        self.integrator.reset();
        Ok(())
    }
}
