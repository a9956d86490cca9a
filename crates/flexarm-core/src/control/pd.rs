//! Joint PD with gravity compensation (`controller.kind = "pd"`), the free-motion
//! baseline: `tau = Kp (theta* - theta) - Kd (theta_dot - theta_dot*) + g_R(theta)`
//! towards `theta1*(t)` and a fixed elbow. With `press` (the default) the elbow
//! reference is a static design: the elbow at which the loaded beam puts the tip
//! on the surface under `F*`, plus the joint-2 torque that balances `F*` there over
//! kp2 (and the steady centrifugal torque of the rotation at theta1_dot = rate),
//! so that in the steady motion the PD presses with the set force; without it, the elbow
//! that puts the rigid tip `approach_margin` past the surface (it then presses
//! only through its stiffness). On any other surface the references move with
//! the point `s*(t)`: the loaded configuration there plus the balancing torques of
//! both joints over kp ([`Pd::reference`]). No phases in the law; the log's phase is latched
//! at first touch. docs/controller.md, "Baseline force controllers".

use super::task::{rigid_gravity, rigid_joint_terms, wrap, JointReference, Latch, Task};
use super::{Controller, Report, Sensors};
use crate::error::{Error, ScenarioError};
use crate::model::Model;
use crate::scenario::{Settings, Validator};
use serde::{Deserialize, Serialize};

/// The joint PD's settings, the `[controller.pd]` table.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PdSettings {
    /// Joint stiffnesses `[kp1, kp2]`, N m/rad.
    pub stiffness: Vec<f64>,
    /// Joint dampings `[kd1, kd2]`, N m s/rad.
    pub damping: Vec<f64>,
    /// Place the elbow reference past the loaded elbow on the surface by
    /// `force_desired` times the lever over kp2, so that the PD presses with the
    /// set force at rest (false: aim `approach_margin` past the surface).
    pub press: bool,
}

impl Default for PdSettings {
    fn default() -> Self {
        Self { stiffness: vec![11.5, 1.0], damping: vec![11.5, 0.1], press: true }
    }
}

impl Settings for PdSettings {
    fn validate(&self, v: &Validator, active: bool) -> Result<(), ScenarioError> {
        v.gains("stiffness", &self.stiffness, 2, "kp1, kp2")?;
        v.gains("damping", &self.damping, 2, "kd1, kd2")?;
        if active && self.press && self.stiffness[1] == 0.0 {
            return Err(v.err("stiffness", "kp2 must be > 0 with controller.pd.press = true: the set force is kp2 times the elbow offset"));
        }
        Ok(())
    }
}

/// The joint PD.
#[derive(Clone, Debug)]
pub struct Pd {
    /// The shared task (reference, surface).
    pub task: Task,
    /// Settings.
    pub settings: PdSettings,
    /// The elbow reference, rad.
    pub elbow_reference: f64,
    /// Phase for the log (latched at first touch).
    pub latch: Latch,
}

impl Pd {
    /// The PD and its elbow reference.
    pub fn new(model: &Model, task: Task, settings: PdSettings) -> Self {
        let elbow_reference = match task.loaded_elbow(model, task.settings.force_desired) {
            Some((th2, tau2)) if settings.press && settings.stiffness[1] > 0.0 => {
                // The joint-2 torque of the steady rotation along the reference (the
                // centrifugal load of link 2 at theta1_dot = rate), which the PD does
                // not compensate: 0.0066 N m, 1.5 % of the pressing torque, in the
                // paper's case.
                let rate = task.settings.theta1_desired.rate;
                let steady =
                    rigid_joint_terms(model, [0.0, th2], [rate, 0.0]).1[1] - rigid_joint_terms(model, [0.0, th2], [0.0; 2]).1[1];
                th2 + (tau2 + steady) / settings.stiffness[1]
            }
            _ => task.elbow_approach,
        };
        Self { task, settings, elbow_reference, latch: Latch::default() }
    }

    /// The joint reference at time `t` on a surface other than the circle about
    /// joint 1 (where the reference is `[theta1*(t), elbow_reference]`): with
    /// `press`, the loaded configuration at `s*(t)` ([`Task::loaded_configuration`])
    /// plus, on each joint with `kp > 0`, the torque that balances the set force
    /// there and the rigid arm's velocity torques of the steady motion along the
    /// reference, over kp; without it, the rigid tip `approach_margin` past the
    /// surface. The rates are those of the reference point moving along the
    /// surface.
    pub fn reference(&self, model: &Model, t: f64) -> JointReference {
        let task = &self.task;
        let g = &self.settings;
        if !g.press {
            return task.cartesian_reference(model, t, task.settings.approach_margin);
        }
        let moving = task.cartesian_reference(model, t, 0.0);
        let (theta_c, tau_c) = task.loaded_configuration(model, t, task.settings.force_desired);
        let steady = rigid_joint_terms(model, theta_c, moving.theta_dot).1;
        let rest = rigid_joint_terms(model, theta_c, [0.0; 2]).1;
        let mut theta = theta_c;
        for i in 0..2 {
            if g.stiffness[i] > 0.0 {
                theta[i] += (tau_c[i] + steady[i] - rest[i]) / g.stiffness[i];
            }
        }
        JointReference { theta, theta_dot: moving.theta_dot }
    }
}

impl Controller for Pd {
    fn name(&self) -> &str {
        "pd"
    }

    fn sample(&mut self, model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        model.check_state(s.a, s.a_dot)?;
        self.latch.update(s.t, s.in_contact);
        let (theta, w) = (s.theta(), s.theta_dot());
        let g = &self.settings;
        let grav = rigid_gravity(model, theta);
        if self.task.constraint.is_none() {
            let r = self.reference(model, s.t);
            // theta1 wrapped: the reference's angle is atan2's, the arm's is not.
            return Ok([
                g.stiffness[0] * wrap(r.theta[0] - theta[0]) - g.damping[0] * (w[0] - r.theta_dot[0]) + grav[0],
                g.stiffness[1] * (r.theta[1] - theta[1]) - g.damping[1] * (w[1] - r.theta_dot[1]) + grav[1],
            ]);
        }
        let th1d = self.task.theta1_desired(s.t);
        let rate = self.task.settings.theta1_desired.rate;
        Ok([
            g.stiffness[0] * (th1d - theta[0]) - g.damping[0] * (w[0] - rate) + grav[0],
            g.stiffness[1] * (self.elbow_reference - theta[1]) - g.damping[1] * w[1] + grav[1],
        ])
    }

    fn report(&self, model: &Model, t: f64, a: &[f64]) -> Report {
        Report {
            theta_desired: match self.task.constraint {
                Some(_) => [self.task.theta1_desired(t), self.elbow_reference],
                None => self.reference(model, t).theta,
            },
            lambda_desired: self.task.lambda_desired(model, a),
            lambda_form: self.task.settings.lambda_form,
            phase: self.latch.phase.into(),
            force_desired: self.task.settings.force_desired,
        }
    }
}
