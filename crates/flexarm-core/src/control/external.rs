//! Torques from the caller (`controller.kind = "external"`): one pair per control
//! period, held over it (zero-order hold at `controller.rate_hz`).
//!
//! The torques come either from a schedule read from a torque file (the command
//! line's `flexarm run --torques FILE.csv`, [`TorqueSchedule`]: each row held from
//! its time until the next row's, sampled at each period's start) or one period at
//! a time from [`Controller::command`] (Python's `Simulator.step(tau)`). A torque
//! given by `command` takes precedence over the schedule for its period.

use super::{Controller, LambdaForm, Report, Sensors};
use crate::error::Error;
use crate::model::Model;
pub use crate::torque_file::{TorqueFileError, TorqueSchedule};

/// The external law.
#[derive(Clone, Debug)]
pub struct External {
    /// Torques for the coming period, given by the caller.
    pending: Option<[f64; 2]>,
    /// The schedule of a torque file, if any.
    schedule: Option<TorqueSchedule>,
    /// Index of the schedule's row in force at the last sample.
    cursor: usize,
    /// The form in which the log writes the measured multiplier (the scenario's
    /// `controller.lambda_form`).
    lambda_form: LambdaForm,
}

impl External {
    /// A law that waits for the caller's torques; the log writes the multiplier in
    /// `lambda_form`.
    pub fn new(lambda_form: LambdaForm) -> Self {
        Self { pending: None, schedule: None, cursor: 0, lambda_form }
    }

    /// A law that plays back `schedule`.
    pub fn with_schedule(lambda_form: LambdaForm, schedule: TorqueSchedule) -> Self {
        Self { pending: None, schedule: Some(schedule), cursor: 0, lambda_form }
    }

    /// The schedule played back, if any.
    pub fn schedule(&self) -> Option<&TorqueSchedule> {
        self.schedule.as_ref()
    }
}

impl Controller for External {
    fn name(&self) -> &str {
        "external"
    }

    fn sample(&mut self, _model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        if let Some(tau) = self.pending.take() {
            return Ok(tau);
        }
        match &self.schedule {
            Some(schedule) => Ok(schedule.at(s.t, &mut self.cursor)),
            None => Err(Error::InvalidArgument(format!(
                "external controller: no torques given for the control period starting at t = {} s \
                 (give them with step(tau), or a torque file)",
                crate::error::Time(s.t)
            ))),
        }
    }

    fn report(&self, _model: &Model, _t: f64, _a: &[f64]) -> Report {
        Report { lambda_form: self.lambda_form, ..Report::default() }
    }

    fn takes_commands(&self) -> bool {
        true
    }

    fn command(&mut self, tau: [f64; 2]) -> Result<(), Error> {
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(Error::InvalidArgument(format!("tau must hold two finite torques (N m), got [{}, {}]", tau[0], tau[1])));
        }
        self.pending = Some(tau);
        Ok(())
    }

    fn has_command(&self) -> bool {
        self.pending.is_some()
    }
}
