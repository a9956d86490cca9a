//! The realisable Hamiltonian law (`controller.kind = "hamiltonian"`), the
//! default controller: the paper's references, gains, multiplier set point and error
//! dynamics, realised with joint torques alone. Each joint follows
//! `e_ddot + kp e_dot + ki e = 0` (the closed loop the Lyapunov design of eq. 43-45
//! asks for) through a computed torque on the joint block of M plus the joint rows
//! of the velocity terms; the approach aims the tip `approach_margin` past the
//! surface; at first touch the law is latched to the contact law, where joint 2
//! presses with the feed-forward torque of lambda1*, a slow integral of the force
//! error and damping (docs/controller.md).

use super::{hamiltonian_nominal_force, hamiltonian_report, references, ControlPhase, Controller, ControllerSettings, Report, Sensors};
use crate::constraint::JointConstraint;
use crate::error::Error;
use crate::model::Model;

/// The realisable Hamiltonian controller (`controller.kind = "hamiltonian"`).
#[derive(Clone, Debug)]
pub struct Realisable {
    /// The `[controller]` settings: gains, references, the set point
    /// (`force_desired`, or `lambda_desired` as an override).
    pub settings: ControllerSettings,
    /// The joint constraint (surface and elbow branch).
    pub constraint: JointConstraint,
    /// Phase (latched at first touch).
    pub phase: ControlPhase,
    /// Integral of the force error in joint-torque units, N m s.
    pub force_integral: f64,
    /// Filtered joint rates, rad/s (the damping terms use these).
    pub rate_filtered: [f64; 2],
    filter_started: bool,
    /// The filter's gain `1 - exp(-2 pi fc dt)` for the period `dt`: `(dt, gain)`.
    filter_gain: (f64, f64),
    /// The set normal force of the last evaluation in contact (before the touch,
    /// the nominal one, [`hamiltonian_nominal_force`]), N: what the log reports.
    set_force: f64,
}

impl Realisable {
    /// A controller in the approach phase.
    pub fn new(model: &Model, settings: ControllerSettings, constraint: JointConstraint) -> Self {
        Self {
            set_force: hamiltonian_nominal_force(&settings, &constraint, model),
            settings,
            constraint,
            phase: ControlPhase::Approach,
            force_integral: 0.0,
            rate_filtered: [0.0; 2],
            filter_started: false,
            filter_gain: (f64::NAN, 0.0),
        }
    }

    /// The references `[theta1*, theta2*]` at time t and state a: theta2* is the
    /// elbow that puts the tip on the surface for the measured deflection (the
    /// paper's `acos z(dE)`); in the approach, on the circle `approach_margin`
    /// past the surface. The radius is clamped to the reachable range.
    // Inlined into the law's sample and report (as before the axial shortening's
    // test made it a call per sample; docs/performance.md).
    #[inline]
    pub fn theta_desired(&self, model: &Model, t: f64, a: &[f64]) -> [f64; 2] {
        references(&self.settings, &self.constraint, self.phase, model, t, a)
    }

    /// Advances the controller's own state to the sample `s` (phase latch, force
    /// integral over the period `dt`) and returns the torques.
    pub fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        // Joint-rate filter, exact discretisation of 1 / (1 + s / w_c) at the sample
        // period; started at the first sample's rates.
        let fc = self.settings.rate_filter_hz();
        if fc > 0.0 && self.filter_started {
            if self.filter_gain.0 != dt {
                self.filter_gain = (dt, 1.0 - (-2.0 * std::f64::consts::PI * fc * dt).exp());
            }
            let alpha = self.filter_gain.1;
            for i in 0..2 {
                self.rate_filtered[i] += alpha * (s.a_dot[i] - self.rate_filtered[i]);
            }
        } else {
            self.rate_filtered = [s.a_dot[0], s.a_dot[1]];
            self.filter_started = true;
        }
        if self.phase == ControlPhase::Approach && s.in_contact {
            self.phase = ControlPhase::Contact;
        }
        let (s2, c2) = s.a[1].sin_cos();
        if self.phase == ControlPhase::Contact {
            // Force error in joint-torque units: the torque that would press with
            // the set force minus the one that presses with the measured force.
            let surface = self.constraint.surface;
            let mu_meas = s.normal_force;
            let g_theta2 = surface.gap_elbow_derivative_trig(model, s.a, s2, c2);
            let mu_des = self.settings.normal_force_desired(|| g_theta2);
            self.set_force = mu_des;
            // surface.pressing_torque(mu_des - mu_meas)
            let err = -g_theta2 * (mu_des - mu_meas);
            self.force_integral += dt * err;
        }
        self.torque_trig(model, s.t, s.a, s.a_dot, s2, c2)
    }

    /// The torques at time t and state (a, a_dot) with the current controller state
    /// (no state change: the continuous-time form evaluates this in the RHS).
    pub fn torque(&mut self, model: &Model, t: f64, a: &[f64], v: &[f64]) -> Result<[f64; 2], Error> {
        let (s2, c2) = a[1].sin_cos();
        self.torque_trig(model, t, a, v, s2, c2)
    }

    fn torque_trig(&mut self, model: &Model, t: f64, a: &[f64], v: &[f64], s2: f64, c2: f64) -> Result<[f64; 2], Error> {
        model.check_state(a, v)?;
        let c = &self.settings;
        let [th1d, th2d] = self.theta_desired(model, t, a);
        let (mjj, n) = model.joint_terms_trig(a, v, s2, c2);
        // The damping terms use the filtered joint rates (without a filter, the
        // measured ones).
        let w = if c.rate_filter_hz() > 0.0 && self.filter_started { self.rate_filtered } else { [v[0], v[1]] };
        // theta1: e_ddot + kp e_dot + ki e = 0 about the ramp.
        let u1 = -c.kp[0] * (w[0] - c.theta1_desired.rate) - c.ki[0] * (a[0] - th1d);
        match self.phase {
            ControlPhase::Approach => {
                let u2 = -c.kp[1] * w[1] - c.ki[1] * (a[1] - th2d);
                Ok([mjj[0] * u1 + mjj[1] * u2 + n[0], mjj[1] * u1 + mjj[2] * u2 + n[1]])
            }
            ControlPhase::Contact => {
                let surface = self.constraint.surface;
                let g_theta2 = surface.gap_elbow_derivative_trig(model, a, s2, c2);
                let mu_des = c.normal_force_desired(|| g_theta2);
                // surface.pressing_torque(mu_des)
                let press = -g_theta2 * mu_des;
                let tau2 = n[1] + press + c.force_integral_gain * self.force_integral - c.joint2_damping * w[1];
                self.set_force = mu_des;
                Ok([mjj[0] * u1 + n[0], tau2])
            }
        }
    }
}

/// The internal state of a realisable Hamiltonian law (this one and
/// [`super::RealisableSurface`]): its force integral, named with its unit, then the
/// filtered joint rates.
pub(super) fn filtered_state(integral: (&'static str, f64), rate_filtered: [f64; 2]) -> Vec<(&'static str, f64)> {
    vec![integral, ("rate_filtered[0] (rad/s)", rate_filtered[0]), ("rate_filtered[1] (rad/s)", rate_filtered[1])]
}

/// Sets [`filtered_state`] from `x` (checked: three finite values).
pub(super) fn set_filtered_state(x: &[f64], force_integral: &mut f64, rate_filtered: &mut [f64; 2]) -> Result<(), Error> {
    super::check_internal_state("hamiltonian", x, 3)?;
    *force_integral = x[0];
    *rate_filtered = [x[1], x[2]];
    Ok(())
}

impl Controller for Realisable {
    fn internal_state(&self) -> Vec<(&'static str, f64)> {
        filtered_state(("force_integral (N m s)", self.force_integral), self.rate_filtered)
    }

    fn set_internal_state(&mut self, x: &[f64]) -> Result<(), Error> {
        set_filtered_state(x, &mut self.force_integral, &mut self.rate_filtered)
    }

    fn name(&self) -> &str {
        "hamiltonian"
    }

    fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        Realisable::sample(self, model, s, dt)
    }

    fn continuous(&self) -> bool {
        true
    }

    fn continuous_torque(&mut self, model: &Model, s: &Sensors) -> Result<[f64; 2], Error> {
        self.torque(model, s.t, s.a, s.a_dot)
    }

    /// The force integral (N m s).
    fn contact_states(&self) -> usize {
        1
    }

    fn set_contact_states(&mut self, w: &[f64]) -> Result<(), Error> {
        super::check_internal_state(self.name(), w, 1)?;
        self.force_integral = w[0];
        Ok(())
    }

    /// The force error in joint-torque units, `-dg/dtheta2 (mu* - mu)`
    /// (`surface.pressing_torque(mu* - mu)`), N m.
    fn contact_state_rates(&mut self, model: &Model, s: &Sensors, rates: &mut [f64]) -> Result<(), Error> {
        super::check_internal_state(self.name(), rates, 1)?;
        let surface = self.constraint.surface;
        let g_theta2 = surface.gap_elbow_derivative(model, s.a);
        rates[0] = -g_theta2 * (self.settings.normal_force_desired(|| g_theta2) - s.normal_force);
        Ok(())
    }

    fn report(&self, model: &Model, t: f64, a: &[f64]) -> Report {
        let surface = self.constraint.surface.into();
        hamiltonian_report(&self.settings, &surface, model, a, self.theta_desired(model, t, a), self.phase, self.set_force)
    }
}
