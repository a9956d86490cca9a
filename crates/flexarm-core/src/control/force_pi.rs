//! Explicit force control (`controller.kind = "force-pi"`): PI on the measured
//! normal force plus the feed-forward of the set force, through `J_R^T`, with
//! active damping of the normal velocity (Volpe and Khosla 1993, whose
//! experiments found integral force control with damping the robust choice), and
//! a tangential PD mapped to the joints through `J_R^-1` as in Raibert and
//! Craig's joint-space form. No dynamic model beyond gravity compensation. Before
//! the first touch: the shared approach (`task::Task::approach_torque`),
//! integrator frozen; the contact law is latched at first touch.
//! docs/controller.md, "Baseline force controllers".

use super::task::{set_force_integral, FORCE_INTEGRAL, integrate_force, j_solve, jt_times, rigid_gravity, rigid_joint_terms, Latch, Task};
use super::{Controller, Report, Sensors};
use crate::error::{Error, ScenarioError};
use crate::model::Model;
use crate::scenario::{Settings, Validator};
use serde::{Deserialize, Serialize};

/// The explicit force law's settings, the `[controller.force_pi]` table: PI plus
/// feed-forward on the normal force, with a tangential PD.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForcePiSettings {
    /// Proportional gain on the normal-force error, N/N.
    pub force_gain: f64,
    /// Integral gain on the normal-force error, 1/s.
    pub force_integral_gain: f64,
    /// Damping along the normal in contact, N s/m.
    pub normal_damping: f64,
    /// Tangential stiffness, as a joint-1 stiffness on the arc error over the
    /// radius (the joint image `J_R^-1 t e_t` of the arc error), N m/rad.
    pub tangential_stiffness: f64,
    /// Tangential damping, as a joint-1 damping on its rate, N m s/rad.
    pub tangential_damping: f64,
}

impl Default for ForcePiSettings {
    fn default() -> Self {
        Self { force_gain: 0.0, force_integral_gain: 2.0, normal_damping: 0.5, tangential_stiffness: 11.5, tangential_damping: 11.5 }
    }
}

impl Settings for ForcePiSettings {
    fn validate(&self, v: &Validator, _active: bool) -> Result<(), ScenarioError> {
        crate::non_negative_fields!(v, self, force_gain, force_integral_gain, normal_damping, tangential_stiffness, tangential_damping)
    }
}

/// The explicit force (PI) law.
#[derive(Clone, Debug)]
pub struct ForcePi {
    /// The shared task.
    pub task: Task,
    /// Settings.
    pub settings: ForcePiSettings,
    /// Phase (latched at first touch).
    pub latch: Latch,
    /// Integral of the force error `int (F* - F) dt`, N s; zero until the touch.
    pub force_integral: f64,
}

impl ForcePi {
    /// The law in the approach phase.
    pub fn new(task: Task, settings: ForcePiSettings) -> Self {
        Self { task, settings, latch: Latch::default(), force_integral: 0.0 }
    }
}

impl Controller for ForcePi {
    fn internal_state(&self) -> Vec<(&'static str, f64)> {
        vec![(FORCE_INTEGRAL, self.force_integral)]
    }

    fn set_internal_state(&mut self, x: &[f64]) -> Result<(), Error> {
        set_force_integral("force-pi", &mut self.force_integral, x)
    }

    fn name(&self) -> &str {
        "force-pi"
    }

    fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        if let Some(tau) = self.task.approach_sample(&mut self.latch, model, s)? {
            return Ok(tau);
        }
        let (theta, w) = (s.theta(), s.theta_dot());
        let f_des = self.task.settings.force_desired;
        integrate_force(&mut self.force_integral, true, f_des, s.normal_force, dt);
        let g = &self.settings;
        let ts = self.task.state(model, s.t, theta, w);
        // Tangential PD in joint space: the joint image of the arc error.
        let Some(dq) = j_solve(&ts.jac, ts.t) else {
            return Err(Error::InvalidArgument(format!(
                "the force-pi law needs a regular rigid-arm Jacobian: theta2 = {} rad is a straight or folded elbow",
                theta[1]
            )));
        };
        let (_, e_n_dot) = self.task.normal_error(&ts, 0.0);
        let fc = f_des + g.force_gain * (f_des - s.normal_force) + g.force_integral_gain * self.force_integral;
        let f_n = -fc - g.normal_damping * e_n_dot;
        let f = jt_times(&ts.jac, [ts.n[0] * f_n, ts.n[1] * f_n]);
        let grav = rigid_gravity(model, theta);
        // The joint gains: the settings are joint 1's. On the circle about joint 1
        // the tangential task moves joint 1 alone (J_R^-1 t has no joint-2 row), so
        // they are the whole PD; elsewhere it moves joint 2 as well, and joint 2
        // gets the same error dynamics on its own inertia, the gains times M22 /
        // M11 (0.0096 on the paper's arm: 0.11 N m s/rad, at joint 2's damping
        // limit, where joint 1's 11.5 would make it chatter and diverge).
        let weight = if self.task.constraint.is_some() {
            [1.0, 1.0]
        } else {
            let (mjj, _) = rigid_joint_terms(model, theta, [0.0; 2]);
            [1.0, mjj[2] / mjj[0]]
        };
        let mut tau = [0.0; 2];
        for i in 0..2 {
            let pd = -weight[i] * (g.tangential_stiffness * dq[i] * ts.e_t + g.tangential_damping * dq[i] * ts.e_t_dot);
            tau[i] = pd + f[i] + grav[i];
        }
        Ok(tau)
    }

    fn report(&self, model: &Model, t: f64, a: &[f64]) -> Report {
        Report {
            theta_desired: self.task.theta_desired(model, t, self.latch.phase),
            lambda_desired: self.task.lambda_desired(model, a),
            lambda_form: self.task.settings.lambda_form,
            phase: self.latch.phase.into(),
            force_desired: self.task.settings.force_desired,
        }
    }
}
