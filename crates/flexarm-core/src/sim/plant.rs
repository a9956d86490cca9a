//! The plant: the flexible arm, its surface (rigid or compliant, in the current
//! contact mode) and the joint torques, as the ODE system the integrators step.

use crate::constraint::Surface;
use crate::contact::{self, ContactForce, ContactLaw, ContactWork, Friction, Tangential, PAINLEVE_MARGIN};
use crate::control::{registry, Controller, Sensors};
use crate::energy::EnergyBalance;
use crate::error::Error;
use crate::integrate::OdeSystem;
use crate::model::{Data, Model};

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
pub(super) enum Event {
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
/// plant (and a clone of [`Simulator::plant`](super::Simulator::plant)) keeps its last evaluation, keyed by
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
    /// The applied torque as a function of time over the current period, when the
    /// actuators lag or slew (`[actuator]` `bandwidth_hz`, `rate_limit`): `tau`
    /// is then set from it at every evaluation. `None`: `tau` is held.
    pub profile: Option<crate::sensors::TorqueProfile>,
    /// Coulomb friction of the surface ([`Friction::NONE`]: frictionless, and none
    /// of the friction code runs).
    pub friction: Friction,
    /// Rigid contact with friction: slipping (and which way) or sticking (and where).
    pub tangential: Tangential,
    /// A failure met inside a right-hand side (the Painlevé case, a singular stick
    /// constraint), reported if the integrator then fails; cleared after each
    /// accepted step.
    pub(super) pending: Option<Error>,
    pub(super) work: ContactWork,
    v: Vec<f64>,
    /// The last evaluation, answered again for the same point (see [`Plant::eval`]).
    pub(super) last: LastEval,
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
pub(super) struct LastEval {
    /// Off for a plant used on its own (its public fields may change between calls).
    pub(super) enabled: bool,
    pub(super) valid: bool,
    pub(super) t: f64,
    tau: [f64; 2],
    mode: ContactMode,
    surface: Option<SurfaceContact>,
    friction: Friction,
    tangential: Tangential,
    pub(super) y: Vec<f64>,
    pub(super) dydt: Vec<f64>,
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
            profile: None,
            friction: Friction::NONE,
            tangential: Tangential::default(),
            pending: None,
            work,
            v,
            last,
        }
    }

    /// Forgets the last evaluation (after the plant's settings change).
    pub(super) fn forget(&mut self) {
        self.last.valid = false;
    }

    /// Evaluates the equations of motion in the current mode; sets `contact` and
    /// leaves the factorisation of M(a) and the velocity in `data`.
    pub fn eval(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), Error> {
        self.eval_keep(t, y, dydt, true)
    }

    /// [`Plant::eval`]; `keep` says whether to remember this evaluation for a
    /// repeated request (the integrator's inner stages are never asked again).
    pub(super) fn eval_keep(&mut self, t: f64, y: &[f64], dydt: &mut [f64], keep: bool) -> Result<(), Error> {
        let memo = self.last.enabled && !self.continuous;
        if let Some(p) = &self.profile {
            self.tau = p.at(t);
        }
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
    pub(super) fn energy_rate(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<EnergyBalance, Error> {
        let (tau, contact) = (self.tau, self.contact);
        let pending = self.pending.take();
        if let Some(p) = &self.profile {
            self.tau = p.at(t);
        }
        let evaluated = self.eval_uncached(t, y, dydt);
        let in_contact = self.mode != ContactMode::Free;
        let rate = crate::energy::power(
            &self.model,
            self.data.velocity(),
            self.tau,
            &self.contact,
            self.continuous || self.profile.is_some(),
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
    pub(super) fn energy_needs_quadrature(&self) -> bool {
        self.model.has_modal_damping()
            || self.model.has_joint_friction()
            || self.continuous
            || self.profile.is_some()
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
                                "singular stick constraint at t = {} s: the gap and tangential rows [G; T] M^-1 [G; T]^T are dependent (the arm is singular at the tip)",
                                crate::error::Time(t)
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
    pub(super) fn painleve_error(&self, t: f64) -> Error {
        let direction = match self.tangential {
            Tangential::Slip { direction } => direction,
            Tangential::Stick { .. } => 0.0,
        };
        let c = &self.contact;
        let gmg = self.work.gmg;
        Error::Diverged {
            t,
            reason: format!(
                "Painlevé paradox at t = {} s: G M^-1 (G - sigma mu_k T)^T = {:.6e} 1/kg <= {PAINLEVE_MARGIN} G M^-1 G^T = {:.6e} 1/kg \
                 with mu_k = {}, sigma = {direction}: rigid slip with this friction has no consistent normal force (none or several); \
                 use a smaller contact.friction_kinetic or contact.model = \"compliant\"",
                crate::error::Time(t),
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
    pub(super) fn event_value_kind(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(f64, Event), Error> {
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
