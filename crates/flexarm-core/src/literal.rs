//! Stage `control`, the paper's printed law rebuilt (`controller.kind =
//! "hamiltonian-literal"`). Work in progress: see docs/controller.md.

use crate::constraint::JointConstraint;
use crate::control::{ControlPhase, ControllerConfig, Sensors};
use crate::error::Error;
use crate::model::Model;

/// The literal controller.
#[derive(Clone, Debug)]
pub struct Literal {
    /// Settings.
    pub config: ControllerConfig,
    /// The joint constraint.
    pub constraint: JointConstraint,
    /// Phase.
    pub phase: ControlPhase,
}

impl Literal {
    /// A controller in the approach phase.
    pub fn new(_model: &Model, config: ControllerConfig, constraint: JointConstraint) -> Self {
        Self { config, constraint, phase: ControlPhase::Approach }
    }

    /// References.
    pub fn theta_desired(&self, _model: &Model, t: f64, _a: &[f64]) -> [f64; 2] {
        [self.config.theta1_offset + self.config.theta1_rate * t, 0.0]
    }

    /// Sample.
    pub fn sample(&mut self, model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        self.torque(model, s.t, s.a, s.a_dot, s.normal_force)
    }

    /// Torques.
    pub fn torque(&mut self, _model: &Model, _t: f64, _a: &[f64], _v: &[f64], _f: f64) -> Result<[f64; 2], Error> {
        Err(Error::InvalidArgument("hamiltonian-literal is not built yet".into()))
    }
}
