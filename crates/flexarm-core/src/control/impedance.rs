//! Impedance control (`controller.kind = "impedance"`): Hogan's (1985) impedance
//! in its stiffness form, without a force sensor. A Cartesian spring on the rigid
//! tip, `K = K_t t t^T + K_n n n^T`, pulls it towards a set point on the
//! tangential reference placed behind the surface (any shape) by `F* / K_n` (and by the beam's
//! static compliance along the normal times `F*`, `compensate_beam`, since the
//! beam is a spring in series); the damper is `d Lambda_R` (the rigid arm's
//! Cartesian inertia times a rate), whose joint image is `d M_R (theta_dot -
//! theta_dot*)`; the rigid model's velocity and gravity terms are compensated.
//! Before the first touch: the shared approach (`task::Task::approach_torque`); the
//! impedance is latched at first touch. docs/controller.md, "Baseline force
//! controllers".

use super::task::{j_solve, jt_times, mjj_times, rigid_joint_terms, rigid_tip_bias, Latch, Task};
use super::{ControlPhase, Controller, Report, Sensors};
use crate::error::{Error, ScenarioError};
use crate::model::Model;
use crate::scenario::{Settings, Validator};
use serde::{Deserialize, Serialize};

/// The impedance law's settings, the `[controller.impedance]` table: Hogan's
/// impedance control, stiffness form.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImpedanceSettings {
    /// Tangential stiffness of the Cartesian spring, N/m.
    pub tangential_stiffness: f64,
    /// Normal stiffness of the Cartesian spring, N/m (> 0).
    pub normal_stiffness: f64,
    /// Damping rate: the damper is this times the rigid arm's Cartesian inertia
    /// (`d Lambda_R`), 1/s.
    pub damping: f64,
    /// Place the set point deeper by the beam's static compliance along the
    /// normal times the set force, so that the spring in series with the beam
    /// presses with `force_desired`.
    pub compensate_beam: bool,
}

impl Default for ImpedanceSettings {
    fn default() -> Self {
        Self { tangential_stiffness: 45.0, normal_stiffness: 20.0, damping: 5.0, compensate_beam: true }
    }
}

impl Settings for ImpedanceSettings {
    fn validate(&self, v: &Validator, _active: bool) -> Result<(), ScenarioError> {
        crate::non_negative_fields!(v, self, tangential_stiffness, damping)?;
        // The set point lies force_desired / normal_stiffness behind the surface.
        v.positive("normal_stiffness", self.normal_stiffness)
    }
}

/// The impedance law.
#[derive(Clone, Debug)]
pub struct Impedance {
    /// The shared task.
    pub task: Task,
    /// Settings.
    pub settings: ImpedanceSettings,
    /// Phase (latched at first touch).
    pub latch: Latch,
}

impl Impedance {
    /// The law in the approach phase.
    pub fn new(task: Task, settings: ImpedanceSettings) -> Self {
        Self { task, settings, latch: Latch::default() }
    }

    /// Depth of the set point past the surface at joint angles `theta`, m:
    /// `F* / K_n + c_n F*` (the second term with `compensate_beam`).
    pub fn set_point_depth(&self, model: &Model, theta: [f64; 2]) -> f64 {
        let f = self.task.settings.force_desired;
        let beam = if self.settings.compensate_beam { self.task.normal_compliance(model, theta) * f } else { 0.0 };
        f / self.settings.normal_stiffness + beam
    }
}

impl Controller for Impedance {
    fn name(&self) -> &str {
        "impedance"
    }

    fn sample(&mut self, model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        if let Some(tau) = self.task.approach_sample(&mut self.latch, model, s)? {
            return Ok(tau);
        }
        let (theta, w) = (s.theta(), s.theta_dot());
        let g = &self.settings;
        let ts = self.task.state(model, s.t, theta, w);
        let (e_n, _) = self.task.normal_error(&ts, self.set_point_depth(model, theta));
        // The spring on the rigid tip, in the surface frame.
        let f_t = -g.tangential_stiffness * ts.e_t;
        let f_n = -g.normal_stiffness * e_n;
        let f = jt_times(&ts.jac, [ts.t[0] * f_t + ts.n[0] * f_n, ts.t[1] * f_t + ts.n[1] * f_n]);
        // The damper d Lambda_R on the rigid tip's velocity error: J^T d Lambda J
        // (theta_dot - theta_dot*) = d M_R (theta_dot - theta_dot*). The set point
        // moves with theta_dot* = [theta1 rate, 0] on the circle about joint 1, and
        // elsewhere with J_R^-1 t s*_dot (its speed along the surface).
        let (mjj, nj) = rigid_joint_terms(model, theta, w);
        let w_set = if self.task.constraint.is_some() {
            [self.task.settings.theta1_desired.rate, 0.0]
        } else {
            let v = self.task.settings.arc_length_desired.rate;
            j_solve(&ts.jac, [ts.t[0] * v, ts.t[1] * v]).unwrap_or([0.0; 2])
        };
        let mut u = [-g.damping * (w[0] - w_set[0]), -g.damping * (w[1] - w_set[1])];
        if self.task.constraint.is_none() {
            // The set point's own motion: along a line at constant speed the joints
            // accelerate, J_R^-1 (a* - J_R_dot theta_dot), which the velocity terms
            // n_R do not cover (on the circle about joint 1 the steady motion is a
            // rotation of joint 1 at constant rate, and this is zero). Without it
            // the spring pays for the acceleration: on the paper's arm at 0.1 m/s
            // along the wall a few per cent of 1 N.
            let depth = self.set_point_depth(model, theta);
            let a_set = self.task.reference_acceleration(s.t, depth);
            let bias = rigid_tip_bias(model, theta, w);
            if let Some(qdd) = j_solve(&ts.jac, [a_set[0] - bias[0], a_set[1] - bias[1]]) {
                u[0] += qdd[0];
                u[1] += qdd[1];
            }
        }
        let d = mjj_times(&mjj, u);
        Ok([f[0] + d[0] + nj[0], f[1] + d[1] + nj[1]])
    }

    fn report(&self, model: &Model, t: f64, a: &[f64]) -> Report {
        // In contact: the joint angles that put the rigid tip on the set point.
        let theta_desired = match (self.latch.phase, self.task.constraint) {
            (ControlPhase::Approach, _) => self.task.theta_desired(model, t, self.latch.phase),
            (ControlPhase::Contact, Some(constraint)) => {
                let c = constraint.surface;
                let radius = c.radius - c.side.sign() * self.set_point_depth(model, [a[0], a[1]]);
                let (th2, _) = constraint.elbow_angle_at_radius(model, radius, 0.0, 0.0);
                [self.task.theta1_desired(t), th2]
            }
            (ControlPhase::Contact, None) => {
                self.task.cartesian_reference(model, t, self.set_point_depth(model, [a[0], a[1]])).theta
            }
        };
        Report {
            theta_desired,
            lambda_desired: self.task.lambda_desired(model, a),
            lambda_form: self.task.settings.lambda_form,
            phase: self.latch.phase.into(),
            force_desired: self.task.settings.force_desired,
        }
    }
}
