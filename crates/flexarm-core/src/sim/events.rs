//! Contact events: located on the integrator's dense output, the transitions
//! between contact modes (touch, impact, release, stick and slip), and the
//! projection of a rigid contact back onto its surface.

use super::log::{ImpactEvent, ImpactKind};
use super::plant::{ContactMode, Event, SurfaceContact, STICK_SPEED};
use super::simulator::{Simulator, TOUCH_TOLERANCE};
use crate::contact::{self, ContactForce, ContactLaw, Tangential, PAINLEVE_MARGIN};
use crate::error::Error;

/// A rigid contact whose tip leaves the surface by more than this (m) after the
/// projection has failed stops the run.
pub const CONSTRAINT_DRIFT_LIMIT: f64 = 1e-6;

/// Normal approach speed below which an impact is plastic whatever the restitution,
/// m/s: bounces on a wall the arm is pressed against shrink geometrically, infinitely
/// many in finite time (Zeno); below this speed the tip comes to rest instead.
pub const RESTING_SPEED: f64 = 1e-4;

impl Simulator {
    pub(super) fn event_value_at_current(&mut self) -> Result<f64, Error> {
        Ok(self.event_value_kind_at_current()?.0)
    }

    pub(super) fn event_value_kind_at_current(&mut self) -> Result<(f64, Event), Error> {
        self.y_sample.copy_from_slice(&self.y);
        self.plant.event_value_kind(self.t, &self.y_sample, &mut self.dy_sample)
    }

    /// The event fires below this value: a touch of the rigid surface needs a
    /// penetration of [`TOUCH_TOLERANCE`]; other events fire at zero.
    pub(super) fn event_threshold(&self) -> f64 {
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
    pub(super) fn locate_event(&mut self, threshold: f64) -> Result<(f64, Event), Error> {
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
    pub(super) fn transition(&mut self, kind: Event) -> Result<(), Error> {
        // The energy balance: what the event takes out of H (an impact, a stick's
        // impulse; nothing at a release or a compliant engage).
        let d = self.plant.model.dof();
        let before = self.plant.model.hamiltonian(&mut self.plant.data, &self.y[..d], &self.y[d..])?;
        let impulse = self.apply_transition(kind)?;
        let after = self.plant.model.hamiltonian(&mut self.plant.data, &self.y[..d], &self.y[d..])?;
        self.balance.dissipation_impact += before - after;
        if let Some((kind, normal_impulse, tangential_impulse)) = impulse {
            // The log's events column: room was made before the step
            // (Simulator::reserve_impacts), so this push does not allocate.
            self.log.impacts.push(ImpactEvent { t: self.t, kind, normal_impulse, tangential_impulse, energy_loss: before - after });
        }
        Ok(())
    }

    /// See [`Simulator::transition`]; returns the event's impulse (kind, normal,
    /// tangential, N s) when it applied one.
    fn apply_transition(&mut self, kind: Event) -> Result<Option<(ImpactKind, f64, f64)>, Error> {
        let Some(sc) = self.plant.surface else { return Ok(None) };
        let mut applied = None;
        self.events += 1;
        let t = self.t;
        match (self.plant.mode, sc.law) {
            (ContactMode::Free, ContactLaw::Rigid { restitution }) => {
                self.first_touch.get_or_insert(t);
                let m = &self.plant.model;
                let g_dot = contact::gap_rate(m, &mut self.plant.data, &sc.surface, &mut self.plant.work, &self.y)?;
                let speed = g_dot.abs();
                let e = if speed < RESTING_SPEED { 0.0 } else { restitution };
                let impulse = contact::impact(m, &mut self.plant.data, &sc.surface, e, &mut self.plant.work, &mut self.y)?;
                self.impulses.impact(impulse);
                applied = Some((ImpactKind::Impact, impulse, 0.0));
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
                    let (i_n, i_t) = contact::stick_impact(&self.plant.model, &mut self.plant.data, &sc.surface, &mut self.plant.work, &mut self.y)?;
                    self.impulses.stick(i_n, i_t);
                    applied = Some((ImpactKind::Stick, i_n, i_t));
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
        Ok(applied)
    }

    /// Makes room in the log's events column for the most events a step can have
    /// ([`super::MAX_EVENTS_PER_PERIOD`] and the one that stops it), before the
    /// step: the column grows (rarely: events are few) here, never inside it.
    pub(super) fn reserve_impacts(&mut self) {
        let need = super::MAX_EVENTS_PER_PERIOD + 1;
        let impacts = &mut self.log.impacts;
        if impacts.capacity() - impacts.len() < need {
            impacts.reserve(impacts.capacity().max(need));
        }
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
    pub(super) fn project(&mut self) -> Result<(), Error> {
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

}
