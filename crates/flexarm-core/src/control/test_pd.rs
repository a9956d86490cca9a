//! A test-only law (`controller.kind = "test-pd"`, cargo feature `test-law`):
//! the joint-space PD `tau = Kp (theta* - theta) - Kd theta_dot` towards a fixed
//! `theta*`, with its own `[controller.test_pd]` table. It exists to check that
//! docs/extending.md's recipe for a law is whole: it was added by following it
//! (its file, a `pub mod` line, a [`super::ControllerKind`] variant, a
//! [`super::ControllerSettings`] field and its check, one registry arm) and
//! `crates/flexarm-core/tests/extending_law.rs` runs it through the scenario and
//! the registry. Users' builds do not have it: only that test enables the feature.

use super::{Controller, Sensors};
use crate::error::{Error, ScenarioError};
use crate::model::Model;
use crate::scenario::{Settings, Validator};
use serde::{Deserialize, Serialize};

/// The `[controller.test_pd]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TestPdSettings {
    /// The joint angles held, `[theta1*, theta2*]`, rad.
    pub target: Vec<f64>,
    /// `[kp1, kp2]`, N m/rad.
    pub stiffness: Vec<f64>,
    /// `[kd1, kd2]`, N m s/rad.
    pub damping: Vec<f64>,
}

impl Default for TestPdSettings {
    fn default() -> Self {
        Self { target: vec![0.0, 0.0], stiffness: vec![10.0, 2.0], damping: vec![5.0, 0.5] }
    }
}

impl Settings for TestPdSettings {
    fn validate(&self, v: &Validator, _active: bool) -> Result<(), ScenarioError> {
        v.length("target", &self.target, 2, "theta1*, theta2*")?;
        v.gains("stiffness", &self.stiffness, 2, "kp1, kp2")?;
        v.gains("damping", &self.damping, 2, "kd1, kd2")
    }
}

/// The test-only joint PD.
#[derive(Clone, Debug)]
pub struct TestPd {
    /// Its settings.
    pub settings: TestPdSettings,
}

impl TestPd {
    /// The law of `settings`.
    pub fn new(settings: TestPdSettings) -> Self {
        Self { settings }
    }

    fn torque(&self, s: &Sensors) -> [f64; 2] {
        let k = &self.settings;
        [0, 1].map(|j| k.stiffness[j] * (k.target[j] - s.a[j]) - k.damping[j] * s.a_dot[j])
    }
}

impl Controller for TestPd {
    fn name(&self) -> &str {
        "test-pd"
    }

    fn sample(&mut self, _model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        Ok(self.torque(s))
    }
}
