//! A stiff joint servo along a prescribed angle history (`controller.kind =
//! "servo"`): `tau_i = kp_i (theta_i*(t) - theta_i) + kd_i (theta_i*'(t) -
//! theta_i')`, the reference the cubic Hermite interpolant of an angle file
//! ([`AngleHistory`]). It replays a measured joint motion without a model of the
//! motor and its friction: with gains far above the arm's own dynamics the joints
//! follow the history closely and the links' deflections respond to it
//! (docs/validation.md, "Prescribed joint motion"; the gains' choice there). Sampled
//! at `controller.rate_hz` (zero-order hold) or in continuous time (rate 0).

use super::{Controller, LambdaForm, Report, Sensors};
use crate::angle_file::AngleHistory;
use crate::error::Error;
use crate::model::Model;

/// The servo law.
#[derive(Clone, Debug)]
pub struct Servo {
    /// The reference.
    pub history: AngleHistory,
    /// `[kp1, kp2]`, N m/rad.
    pub stiffness: [f64; 2],
    /// `[kd1, kd2]`, N m s/rad.
    pub damping: [f64; 2],
    cursor: usize,
    lambda_form: LambdaForm,
}

impl Servo {
    /// A servo along `history` with the gains given.
    pub fn new(history: AngleHistory, stiffness: [f64; 2], damping: [f64; 2], lambda_form: LambdaForm) -> Self {
        Self { history, stiffness, damping, cursor: 0, lambda_form }
    }

    fn torque(&mut self, s: &Sensors) -> [f64; 2] {
        let (r, w) = self.history.at(s.t, &mut self.cursor);
        let (th, v) = (s.theta(), s.theta_dot());
        [0, 1].map(|i| self.stiffness[i] * (r[i] - th[i]) + self.damping[i] * (w[i] - v[i]))
    }
}

impl Controller for Servo {
    fn name(&self) -> &str {
        "servo"
    }

    fn sample(&mut self, _model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        Ok(self.torque(s))
    }

    fn continuous(&self) -> bool {
        true
    }

    fn continuous_torque(&mut self, _model: &Model, s: &Sensors) -> Result<[f64; 2], Error> {
        Ok(self.torque(s))
    }

    fn report(&self, _model: &Model, t: f64, _a: &[f64]) -> Report {
        let mut cursor = self.cursor;
        Report { theta_desired: self.history.at(t, &mut cursor).0, lambda_form: self.lambda_form, ..Report::default() }
    }
}
