//! The zero-torque law (`controller.kind = "none"`): the arm moves freely.

use super::{Controller, Sensors};
use crate::error::Error;
use crate::model::Model;

/// Zero torque at every sample, in continuous time too.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ZeroTorque;

impl Controller for ZeroTorque {
    fn name(&self) -> &str {
        "none"
    }

    fn sample(&mut self, _model: &Model, _s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        Ok([0.0; 2])
    }

    fn continuous(&self) -> bool {
        true
    }

    fn continuous_torque(&mut self, _model: &Model, _s: &Sensors) -> Result<[f64; 2], Error> {
        Ok([0.0; 2])
    }
}
