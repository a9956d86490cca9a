//! Dynamic hybrid position/force control (`controller.kind = "hybrid"`): Raibert
//! and Craig (1981) in the operational-space form of Khatib (1987) with the rigid
//! arm's model. Along the tangent `t` the rigid tip is position-controlled
//! (computed torque through `M_R J_R^-1`); along the normal `n` it is
//! force-controlled (feed-forward of the set force, PI on the measured normal
//! force, active damping of the normal velocity, through `J_R^T`). The selection
//! follows the contact: force along `n` while the tip touches, position (the
//! approach aim, `approach_margin` past the surface) after a release. Any surface:
//! the frame and the errors are the shared task's. Before the first touch: the shared approach
//! (`task::Task::approach_torque`), integrator frozen. An optional
//! `modal_damping_gain` feeds the tip-deflection rate back through joint 2 (the
//! composite variant of Siciliano and Book 1988). docs/controller.md, "Baseline
//! force controllers".

use super::task::{set_force_integral, FORCE_INTEGRAL, j_solve, jt_times, mjj_times, rigid_joint_terms, rigid_tip_bias, Latch, Task};
use super::{Controller, Report, Sensors};
use crate::error::{Error, ScenarioError};
use crate::model::Model;
use crate::scenario::{Settings, Validator};
use serde::{Deserialize, Serialize};

/// The hybrid law's settings, the `[controller.hybrid]` table (docs/controller.md,
/// "Baseline force controllers").
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct HybridSettings {
    /// Tangential position gain (operational-space acceleration per metre), 1/s^2.
    pub position_gain: f64,
    /// Tangential velocity gain, 1/s.
    pub velocity_gain: f64,
    /// Proportional gain on the normal-force error, N/N.
    pub force_gain: f64,
    /// Integral gain on the normal-force error, 1/s.
    pub force_integral_gain: f64,
    /// Damping along the normal in contact (active damping of the force
    /// direction), N s/m.
    pub normal_damping: f64,
    /// Gain on the tip-deflection rate fed back through joint 2, N s (0: off).
    pub modal_damping_gain: f64,
    /// Rise time of the force reference after the first touch, s (0: a step).
    pub force_ramp_time: f64,
}

impl Default for HybridSettings {
    fn default() -> Self {
        Self {
            position_gain: 5.0,
            velocity_gain: 5.0,
            force_gain: 0.0,
            force_integral_gain: 2.0,
            normal_damping: 0.5,
            modal_damping_gain: 0.0,
            force_ramp_time: 0.5,
        }
    }
}

impl Settings for HybridSettings {
    fn validate(&self, v: &Validator, _active: bool) -> Result<(), ScenarioError> {
        let s = self;
        crate::non_negative_fields!(v, s, position_gain, velocity_gain, force_gain, force_integral_gain, normal_damping, modal_damping_gain, force_ramp_time)
    }
}

/// The hybrid position/force law.
#[derive(Clone, Debug)]
pub struct Hybrid {
    /// The shared task.
    pub task: Task,
    /// Settings.
    pub settings: HybridSettings,
    /// Phase (latched at first touch) and the first touch.
    pub latch: Latch,
    /// Integral of the force error `int (F* - F) dt`, N s; runs only in contact.
    pub force_integral: f64,
    /// Whether the normal is force-controlled at the last sample (the tip touches).
    pub force_selected: bool,
    /// The surface normal `n` at the rigid tip at the last sample after the touch
    /// and its joint image `J_R^T n` (m): what a law built on this one (the
    /// composite law) adds its torques through.
    pub normal: [f64; 2],
    /// `J_R^T n` at the last sample after the touch, m.
    pub normal_lever: [f64; 2],
}

impl Hybrid {
    /// The law in the approach phase.
    pub fn new(task: Task, settings: HybridSettings) -> Self {
        Self {
            task,
            settings,
            latch: Latch::default(),
            force_integral: 0.0,
            force_selected: false,
            normal: [0.0; 2],
            normal_lever: [0.0; 2],
        }
    }
}

impl Hybrid {
    /// The force reference at time `t`, N: from the first touch on, the set force
    /// `force_desired` reached along a ramp of `force_ramp_time` (a step for 0);
    /// before the touch, the set force it is asked for.
    pub fn force_reference(&self, t: f64) -> f64 {
        let f_set = self.task.settings.force_desired;
        let ramp = self.settings.force_ramp_time;
        match self.latch.first_touch {
            Some(tc) if ramp > 0.0 => f_set * ((t - tc) / ramp).min(1.0),
            _ => f_set,
        }
    }
}

impl Controller for Hybrid {
    fn internal_state(&self) -> Vec<(&'static str, f64)> {
        vec![(FORCE_INTEGRAL, self.force_integral)]
    }

    fn set_internal_state(&mut self, x: &[f64]) -> Result<(), Error> {
        set_force_integral("hybrid", &mut self.force_integral, x)
    }

    fn name(&self) -> &str {
        "hybrid"
    }

    fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        if let Some(tau) = self.task.approach_sample(&mut self.latch, model, s)? {
            return Ok(tau);
        }
        let (theta, w) = (s.theta(), s.theta_dot());
        // Selection: force along n while touching; position after a release.
        self.force_selected = s.in_contact;
        // The force reference: a ramp from the first touch to the set force.
        let f_des = self.force_reference(s.t);
        let g = &self.settings;
        super::task::integrate_force(&mut self.force_integral, self.force_selected, f_des, s.normal_force, dt);
        let ts = self.task.state(model, s.t, theta, w);
        self.normal = ts.n;
        self.normal_lever = jt_times(&ts.jac, ts.n);
        let (mjj, nj) = rigid_joint_terms(model, theta, w);
        let bias = rigid_tip_bias(model, theta, w);
        let bias_t = ts.t[0] * bias[0] + ts.t[1] * bias[1];
        let bias_n = ts.n[0] * bias[0] + ts.n[1] * bias[1];
        // Tangential acceleration command (operational space), m/s^2.
        let a_t = -g.position_gain * ts.e_t - g.velocity_gain * ts.e_t_dot - bias_t;
        let (e_n, e_n_dot) = self.task.normal_error(&ts, self.task.approach_depth());
        let (a_n, f_n) = if self.force_selected {
            // The arm pushes on the surface with -F_c n; damping of the normal rate.
            let fc = f_des + g.force_gain * (f_des - s.normal_force) + g.force_integral_gain * self.force_integral;
            (0.0, -fc - g.normal_damping * e_n_dot)
        } else {
            // Released: the normal back under position control, towards the
            // approach aim (`approach_margin` past the surface), with the
            // approach's gains. The normal error's second derivative is n . r_ddot
            // + s (t . r_dot)^2 / |r - c| on a circle: moving along it needs the
            // centripetal part (none on a line).
            let c = &self.task.settings;
            let centripetal = self.task.normal_curvature_term(&ts);
            (-c.ki[1] * e_n - c.kp[1] * e_n_dot - centripetal - bias_n, 0.0)
        };
        let acc = [ts.t[0] * a_t + ts.n[0] * a_n, ts.t[1] * a_t + ts.n[1] * a_n];
        // M_R J_R^-1 acc = J_R^T Lambda_R acc (Khatib), the force through J_R^T.
        let Some(qdd) = j_solve(&ts.jac, acc) else {
            return Err(Error::InvalidArgument(format!(
                "the hybrid law needs a regular rigid-arm Jacobian: theta2 = {} rad is a straight or folded elbow",
                theta[1]
            )));
        };
        let m = mjj_times(&mjj, qdd);
        let f = jt_times(&ts.jac, [ts.n[0] * f_n, ts.n[1] * f_n]);
        let mut tau = [m[0] + f[0] + nj[0], m[1] + f[1] + nj[1]];
        if g.modal_damping_gain != 0.0 {
            let de_dot: f64 = s.q_dot().iter().zip(&model.beam.tip).map(|(a, b)| a * b).sum();
            tau[1] -= g.modal_damping_gain * de_dot;
        }
        Ok(tau)
    }

    fn report(&self, model: &Model, t: f64, a: &[f64]) -> Report {
        Report {
            theta_desired: self.task.theta_desired(model, t, self.latch.phase),
            lambda_desired: self.task.lambda_desired(model, a),
            lambda_form: self.task.settings.lambda_form,
            phase: self.latch.phase.into(),
            force_desired: self.force_reference(t),
        }
    }
}
