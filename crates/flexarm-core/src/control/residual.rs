//! A residual on a shipped law: the base law's torques plus torques from the
//! caller, both for the same control period ([`Residual`]).
//!
//! Residual reinforcement learning (Johannink et al. 2019, "Residual
//! Reinforcement Learning for Robot Control"; Silver et al. 2018) learns a
//! correction `tau_r` added to a working controller's `tau_base`: the plant gets
//! `tau_base + tau_r`. Both must be of the same period: the base law samples the
//! sensors at the period's start, and the caller's correction for that period is
//! added before the torques are held. [`Residual`] wraps any law and takes the
//! correction through [`Controller::command`], as the external law takes its
//! torques, so `Simulator::step_with_torque` (Python `Simulator.step(tau)`, and
//! the Gymnasium environment) drives it.

use super::{Controller, Report, Sensors};
use crate::error::Error;
use crate::model::Model;

/// The torques of a base law plus the caller's residual, held over one period.
#[derive(Clone, Debug)]
pub struct Residual {
    /// The law whose torques the residual corrects.
    base: Box<dyn Controller>,
    /// The caller's residual `[tau_r1, tau_r2]` (N m) for the coming period.
    pending: Option<[f64; 2]>,
    /// The base law's torques at the last sample, N m (zeros before one).
    base_torque: [f64; 2],
    /// The residual added at the last sample, N m (zeros before one).
    residual: [f64; 2],
}

impl Residual {
    /// The residual law on `base`, which must compute its own torques (not
    /// `external`, whose torques already come from the caller).
    pub fn new(base: Box<dyn Controller>) -> Result<Self, Error> {
        if base.takes_commands() {
            return Err(Error::InvalidArgument(format!(
                "a residual needs a base law that computes its own torques; the {} law takes them from the caller",
                base.name()
            )));
        }
        Ok(Self {
            base,
            pending: None,
            base_torque: [0.0; 2],
            residual: [0.0; 2],
        })
    }

    /// The base law (its own state included).
    pub fn base(&self) -> &dyn Controller {
        self.base.as_ref()
    }

    /// The base law's torques at the last sample, N m: the torques held over the
    /// last period are `base_torque() + residual()`.
    pub fn base_torque(&self) -> [f64; 2] {
        self.base_torque
    }

    /// The residual added at the last sample, N m.
    pub fn residual(&self) -> [f64; 2] {
        self.residual
    }
}

impl Controller for Residual {
    fn name(&self) -> &str {
        "residual"
    }

    /// The base law's torques at `s`, plus the residual given for this period.
    /// Without one, an error naming the period (as the external law), and neither
    /// the base law's state nor the residual is touched: the period can be
    /// sampled again.
    fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        let Some(r) = self.pending else {
            return Err(Error::InvalidArgument(format!(
                "residual controller: no residual torques given for the control period starting at t = {} s \
                 (give them with step(tau))",
                crate::error::Time(s.t)
            )));
        };
        let base = self.base.sample(model, s, dt)?;
        self.pending = None;
        self.base_torque = base;
        self.residual = r;
        Ok([base[0] + r[0], base[1] + r[1]])
    }

    fn report(&self, model: &Model, t: f64, a: &[f64]) -> Report {
        self.base.report(model, t, a)
    }

    fn takes_commands(&self) -> bool {
        true
    }

    fn command(&mut self, tau: [f64; 2]) -> Result<(), Error> {
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "the residual torques must be two finite numbers (N m), got [{}, {}]",
                tau[0], tau[1]
            )));
        }
        self.pending = Some(tau);
        Ok(())
    }

    fn has_command(&self) -> bool {
        self.pending.is_some()
    }

    fn internal_state(&self) -> Vec<(&'static str, f64)> {
        self.base.internal_state()
    }

    fn set_internal_state(&mut self, x: &[f64]) -> Result<(), Error> {
        self.base.set_internal_state(x)
    }

    fn base_torque(&self) -> Option<[f64; 2]> {
        Some(self.base_torque)
    }
}
