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
use crate::error::{Error, ScenarioError};
use crate::model::Model;
use crate::scenario::{Settings, Validator};
use serde::{Deserialize, Serialize};

/// The servo's settings, the `[controller.servo]` table (docs/scenario.md).
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSettings {
    /// The angle file (CSV `t, theta1, theta2`, s and rad); a relative path is
    /// taken from the scenario file's directory (the working directory for a
    /// scenario given as text).
    pub reference: String,
    /// `[kp1, kp2]`, N m/rad.
    pub stiffness: Vec<f64>,
    /// `[kd1, kd2]`, N m s/rad.
    pub damping: Vec<f64>,
}

impl Settings for ServoSettings {
    fn validate(&self, v: &Validator, _active: bool) -> Result<(), ScenarioError> {
        if self.reference.trim().is_empty() {
            return Err(v.err("reference", "must name an angle file (CSV with the columns t, theta1, theta2)"));
        }
        v.gains("stiffness", &self.stiffness, 2, "kp1, kp2")?;
        v.gains("damping", &self.damping, 2, "kd1, kd2")
    }
}

/// The servo law.
#[derive(Clone, Debug)]
pub struct Servo {
    /// The reference.
    pub history: AngleHistory,
    /// Settings (the gains; `reference` names the file `history` was read from).
    pub settings: ServoSettings,
    cursor: usize,
    lambda_form: LambdaForm,
}

impl Servo {
    /// A servo along `history` with the gains of `settings`; the log writes the
    /// multipliers in `lambda_form`.
    pub fn new(history: AngleHistory, settings: ServoSettings, lambda_form: LambdaForm) -> Self {
        Self { history, settings, cursor: 0, lambda_form }
    }

    fn torque(&mut self, s: &Sensors) -> [f64; 2] {
        let (r, w) = self.history.at(s.t, &mut self.cursor);
        let (th, v) = (s.theta(), s.theta_dot());
        let g = &self.settings;
        [0, 1].map(|i| g.stiffness[i] * (r[i] - th[i]) + g.damping[i] * (w[i] - v[i]))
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
