//! The control periods: sampling the law at a period's start (the ideal loop and
//! the one through the sensor and actuator chains alike), the step that carries
//! the state across a period with its contact events, the run, and placing a
//! state between periods.

use super::plant::{saturate, ContactMode};
use super::simulator::{RunStats, Simulator, MAX_EVENTS_PER_PERIOD, PROJECTION_TOLERANCE};
use crate::contact::BAUMGARTE_RATE;
use crate::control::{Controller, Sensors};
use crate::error::Error;
use crate::model::Model;

/// Samples `law` on `sensors` (time `t`, s) for a period of `period` s: its
/// torques `[tau1, tau2]` (N m), its error or non-finite torques reported as a
/// divergence at `t`. The one sampling of the law, for the ideal loop and the
/// loop through the chains alike. Always inlined: out of line, it and
/// [`Simulator::hold_torque`] cost the paper case 0.7 % more instructions in
/// `Simulator::step` (callgrind; docs/performance.md, "Issue 24").
#[inline(always)]
pub(super) fn sample_law(law: &mut dyn Controller, model: &Model, sensors: &Sensors, period: f64, t: f64) -> Result<[f64; 2], Error> {
    let tau = law.sample(model, sensors, period).map_err(|e| Error::Diverged { t, reason: format!("controller: {e}") })?;
    if !(tau[0].is_finite() && tau[1].is_finite()) {
        return Err(Error::Diverged {
            t,
            reason: format!("controller: the {} law returned non-finite torques [{}, {}]", law.name(), tau[0], tau[1]),
        });
    }
    Ok(tau)
}

impl Simulator {
    /// Samples the sensors at the current state and lets the law choose the torques
    /// of the coming period (zero-order hold): the ideal loop here, the loop
    /// through the sensor and actuator chains in
    /// [`Simulator::sample_through_chains`] (docs/controller.md, "What each law
    /// sees"); both sample the law by [`Simulator::sample_law`] and hold its torque
    /// by [`Simulator::hold_torque`]. On an error nothing has changed: the period
    /// is sampled again at the next step.
    fn sample_controller(&mut self) -> Result<(), Error> {
        if self.chains.is_some() {
            return self.sample_through_chains();
        }
        // The force sensor reads the contact force under the torque held so far.
        self.sample_truth()?;
        let d = self.plant.model.dof();
        let p = &self.plant;
        let sensors =
            Sensors::at(&p.model, self.t, &self.y[..d], &self.v_sample, p.contact.normal_force, p.mode != ContactMode::Free);
        let tau = sample_law(&mut *self.plant.control, &self.plant.model, &sensors, self.period, self.t)?;
        self.tau_cmd = tau;
        let applied = saturate(tau, self.plant.torque_limit);
        self.saturated = [applied[0] != tau[0], applied[1] != tau[1]];
        if self.plant.continuous {
            self.integrator.reset();
        } else {
            self.hold_torque(applied);
        }
        Ok(())
    }

    /// Holds `tau` (N m) over the coming period. A torque change is a
    /// discontinuity of the right-hand side, so the integrator drops its FSAL;
    /// the evaluation at (t, y) carried over to the new torques is the next step's
    /// first stage, which the integrator then need not evaluate again.
    #[inline(always)]
    pub(super) fn hold_torque(&mut self, tau: [f64; 2]) {
        if tau == self.plant.tau {
            return;
        }
        self.plant.set_torque(tau);
        let last = &self.plant.last;
        if last.valid && last.t.to_bits() == self.t.to_bits() && last.y == self.y {
            self.integrator.reset_at_end(self.t, &self.y, &last.dydt);
        } else {
            self.integrator.reset();
        }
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

    /// [`Simulator::step`]'s work: one control period (or, free running, one
    /// integrator step).
    #[inline]
    pub(super) fn advance(&mut self) -> Result<(), Error> {
        // Room for this period's events before it starts (events are rare: the
        // column grows here, a doubling at a time, never inside the period).
        self.reserve_impacts();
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
            // A slew-limited torque's ramp ends within the period: its rate jumps there.
            let t_stop = match &self.plant.profile {
                None => t_next,
                Some(p) => p.next_kink(self.t).min(t_next),
            };
            if let Err(e) = self.integrator.step(&mut self.plant, &mut self.t, &mut self.y, t_stop) {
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
        // The range of validity's monitor, on the same deflection.
        self.deflection.observe_link2(de, &self.plant.model, &self.y);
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
        self.plant.profile = None;
        if let Some(c) = self.chains.as_deref_mut() {
            c.measured_at = None;
        }
        self.integrator.reset();
        Ok(())
    }
}
