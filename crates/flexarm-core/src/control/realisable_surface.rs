//! The realisable Hamiltonian law on a general surface (a line, or a circle whose
//! centre is not joint 1): `controller.kind = "hamiltonian"` on any surface but the
//! circle about joint 1, which keeps the fast law of [`super::realisable`].
//!
//! The structure is the centred law's (docs/controller.md, "The realisable law on a
//! general surface"):
//!
//! - **Approach**: each joint follows `e_ddot + kp e_dot + ki e = 0` about joint
//!   references that put the tip on the surface point `point_at(s*(t))` moved
//!   `approach_margin` past the surface (into the material), found by the inverse
//!   kinematics of the tip with the measured deflection dE (the paper's `acos z(dE)`
//!   read on the circle about joint 1 through that point), with the reference's
//!   joint rates as feed-forward; computed torque on the joint block of M plus the
//!   joint rows of the velocity terms. Latched to the contact phase at the first
//!   sample in contact.
//! - **Contact**: the constraint is the gap `Phi1 = g(tip(a))` (m), with joint
//!   columns `G_theta`. The tangential task is the arc-length error `e_s = s(tip) -
//!   s*(t)` with the poles of joint 1 (`kp[0]`, `ki[0]`), realised as a computed
//!   torque `M_jj (w_t u_s - w_n kappa)`: `w_t` is the joint direction that keeps g
//!   constant (`G_theta w_t = 0`, `T_theta w_t = 1`), `w_n` the one across
//!   (`G_theta w_n = 1`, `T_theta w_n = 0`) and `kappa` the gap's velocity-product
//!   acceleration, the part the constraint imposes. On the rigid arm the contact
//!   force is then the pressing force alone and leaves the tangential task
//!   untouched. The normal force
//!   is pressed with `-G_theta^T (lambda1* + kf z)`, `z` the integral of the force
//!   error (N s), and the normal joint direction is damped with `-c G_theta^T
//!   (G_theta w) / |G_theta|^2` (on the centred circle: the fast law's `-c w2`).

use super::{hamiltonian_report, ControlPhase, Controller, ControllerSettings, Report, Sensors};
use super::realisable::{filtered_state, set_filtered_state};
use crate::constraint::Surface;
use crate::error::{Error, ScenarioError};
use crate::model::Model;
use crate::scenario::Validator;

/// Smallest `|det [G_theta; T_theta]| / (l1 rho)` (the sine of the effective elbow
/// angle) the contact law accepts: closer to the straight or folded elbow the joint
/// direction along the surface is unbounded.
pub const SINGULAR_ARM: f64 = 1e-3;

/// Smallest `|G_theta|` (m/rad) the contact law accepts: below it the joint torques
/// have no lever on the normal force.
pub const SINGULAR_LEVER: f64 = 1e-6;

/// The realisable Hamiltonian controller on a general surface.
#[derive(Clone, Debug)]
pub struct RealisableSurface {
    /// The `[controller]` settings, shared with the centred law (the set normal
    /// force is `force_desired`, or a `lambda_desired[0]` in N; `theta1_desired`
    /// is not used).
    pub settings: ControllerSettings,
    /// The surface.
    pub surface: Surface,
    /// Elbow branch of the inverse kinematics: +1 for theta2 > 0, -1 for theta2 < 0.
    pub branch: f64,
    /// `s*(t) = arc_offset + arc_rate t`: offset, m.
    pub arc_offset: f64,
    /// Rate, m/s.
    pub arc_rate: f64,
    /// Phase (latched at first touch).
    pub phase: ControlPhase,
    /// Integral of the normal-force error `lambda1* - F_n`, N s.
    pub force_integral: f64,
    /// Filtered joint rates, rad/s (the damping terms use these).
    pub rate_filtered: [f64; 2],
    filter_started: bool,
    filter_gain: (f64, f64),
    /// Scratch: tip Jacobian (2 x d), the joint-rate velocity (length d).
    jac: Vec<f64>,
    v_joint: Vec<f64>,
}

/// The joint-space terms of the contact law at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceTerms {
    /// The gap, m.
    pub gap: f64,
    /// Joint columns of `G = dg/da`, m/rad.
    pub g_theta: [f64; 2],
    /// Joint columns of the tangential Jacobian `T = t^T J`, m/rad.
    pub t_theta: [f64; 2],
    /// The joint direction along the surface, rad/m (`G_theta w_t = 0`, `T_theta w_t = 1`).
    pub w_t: [f64; 2],
    /// `det [G_theta; T_theta] / (l1 rho)`: the sine of the effective elbow angle.
    pub arm_sine: f64,
    /// The arc-length error `s(tip) - s*(t)`, m (wrapped on a circle).
    pub arc_error: f64,
    /// The tangential velocity-product acceleration `t . (J_dot theta_dot)` of the
    /// reference motion, m/s^2.
    pub tangential_bias: f64,
    /// The gap's velocity-product acceleration `kappa` of the reference motion, m/s^2: what the constraint force must supply to keep the
    /// tip on the surface (`G_theta theta_ddot = -kappa`).
    pub normal_bias: f64,
    /// The joint direction across the surface, rad/m (`G_theta w_n = 1`, `T_theta w_n = 0`).
    pub w_n: [f64; 2],
}

impl RealisableSurface {
    /// A controller in the approach phase on `surface`, elbow branch `branch`,
    /// arc-length reference `s*(t) = arc_offset + arc_rate t` (m, m/s).
    pub fn new(model: &Model, settings: ControllerSettings, surface: Surface, branch: f64, arc_offset: f64, arc_rate: f64) -> Self {
        let d = model.dof();
        Self {
            settings,
            surface,
            branch: if branch < 0.0 { -1.0 } else { 1.0 },
            arc_offset,
            arc_rate,
            phase: ControlPhase::Approach,
            force_integral: 0.0,
            rate_filtered: [0.0; 2],
            filter_started: false,
            filter_gain: (f64::NAN, 0.0),
            jac: vec![0.0; 2 * d],
            v_joint: vec![0.0; d],
        }
    }

    /// The arc-length reference `s*(t)`, m.
    #[inline]
    pub fn arc_desired(&self, t: f64) -> f64 {
        self.arc_offset + self.arc_rate * t
    }

    /// The joints `[theta1, theta2]` that put the tip, deflected by `de` (m) and
    /// shortened along link 2 by `ul` (m; [`Model::tip_shortening`], 0 without
    /// `arm.link2.axial_shortening`), at `p` (m), on this law's elbow branch (the
    /// nearest reachable elbow where `p` is out of reach), and the joint rates that
    /// move it at `p_dot` (m/s) with the deflection frozen (zero where the arm is
    /// singular).
    pub fn inverse_kinematics(&self, model: &Model, p: [f64; 2], p_dot: [f64; 2], de: f64, ul: f64) -> ([f64; 2], [f64; 2]) {
        let l1 = model.params.link1.length;
        let l2 = model.params.link2.length + ul;
        let rho2 = l2 * l2 + de * de;
        let rho = rho2.sqrt();
        let beta = de.atan2(l2);
        let r2 = p[0] * p[0] + p[1] * p[1];
        let z = ((r2 - l1 * l1 - rho2) / (2.0 * l1 * rho)).clamp(-1.0, 1.0);
        // phi = theta2 + beta, the angle of [l2, dE] from link 1.
        let phi = self.branch * z.acos();
        let (sp, cp) = phi.sin_cos();
        let th1 = p[1].atan2(p[0]) - (rho * sp).atan2(l1 + rho * cp);
        let th2 = phi - beta;
        // J_theta at the reference: d tip/d theta1 = perp(tip), d tip/d theta2 =
        // perp(tip - elbow); det = l1 rho sin(phi).
        let (s1, c1) = th1.sin_cos();
        let (e0, e1) = (l1 * c1, l1 * s1);
        let (x, y) = (p[0], p[1]);
        let det = l1 * rho * sp;
        let rates = if det.abs() > SINGULAR_ARM * l1 * rho {
            // [[-y, -(y - e1)], [x, x - e0]] w = p_dot.
            let (a, b, c, d) = (-y, -(y - e1), x, x - e0);
            let det2 = a * d - b * c;
            [(d * p_dot[0] - b * p_dot[1]) / det2, (-c * p_dot[0] + a * p_dot[1]) / det2]
        } else {
            [0.0, 0.0]
        };
        ([th1, th2], rates)
    }

    /// The target of the tip at time t and its velocity: the surface point at
    /// `s*(t)`, moved `margin` (m) past the surface along the normal into the free
    /// side's opposite.
    pub fn target(&self, t: f64, margin: f64) -> ([f64; 2], [f64; 2]) {
        let p = self.surface.point_at(self.arc_desired(t));
        let (n, tan) = self.surface.frame(p);
        // A point at distance `margin` behind a curve moves at (1 - s kappa margin)
        // times the foot's speed (kappa: the outward curvature).
        let scale = self.arc_rate * (1.0 - self.surface.side.sign() * self.surface.curvature_at(p) * margin);
        ([p[0] - margin * n[0], p[1] - margin * n[1]], [scale * tan[0], scale * tan[1]])
    }

    /// The joint references `[theta1*, theta2*]` and their rates at time t and
    /// state a: the inverse kinematics, for the measured deflection, of the target
    /// `approach_margin` past the surface (approach) or on it (contact).
    pub fn references(&self, model: &Model, t: f64, a: &[f64]) -> ([f64; 2], [f64; 2]) {
        let margin = match self.phase {
            ControlPhase::Approach => self.settings.approach_margin,
            ControlPhase::Contact => 0.0,
        };
        let (p, p_dot) = self.target(t, margin);
        let (mut th, rates) = self.inverse_kinematics(model, p, p_dot, model.tip_deflection(a), model.tip_shortening(a));
        // theta1* on the turn of the measured theta1.
        th[0] = a[0] + wrap_angle(th[0] - a[0]);
        (th, rates)
    }

    /// The contact law's joint-space terms at time t and configuration a. The
    /// velocity-product accelerations are those of the reference motion, the joint
    /// rates `w_t rate` that slide the tip at `s*_dot` with the gap constant: a
    /// feed-forward (the measured rates, which jump at an impact and carry the
    /// beam's ringing, would make it a stiff quadratic feedback).
    pub fn surface_terms(&mut self, model: &Model, t: f64, a: &[f64]) -> SurfaceTerms {
        let d = model.dof();
        let tip = model.tip_jacobian_position_into(a, &mut self.jac);
        let (phi, n) = self.surface.outward_distance(tip);
        let s = self.surface.side.sign();
        let tan = [-n[1], n[0]];
        let jac = &self.jac;
        let g_theta = [s * (n[0] * jac[0] + n[1] * jac[d]), s * (n[0] * jac[1] + n[1] * jac[d + 1])];
        let t_theta = [tan[0] * jac[0] + tan[1] * jac[d], tan[0] * jac[1] + tan[1] * jac[d + 1]];
        let det = g_theta[0] * t_theta[1] - g_theta[1] * t_theta[0];
        let w_t = [-g_theta[1] / det, g_theta[0] / det];
        let l1 = model.params.link1.length;
        let l2 = model.params.link2.length + model.tip_shortening(a);
        let de = model.tip_deflection(a);
        let rho = l2.hypot(de);
        let arc_error = self.surface.arc_difference(self.surface.arc_length(tip), self.arc_desired(t));
        // The reference joint rates and their velocity-product accelerations.
        self.v_joint[0] = w_t[0] * self.arc_rate;
        self.v_joint[1] = w_t[1] * self.arc_rate;
        for x in &mut self.v_joint[2..] {
            *x = 0.0;
        }
        let bias = model.tip_bias_acceleration(a, &self.v_joint);
        // kappa = s (v_tip^T Hess(phi) v_tip + n . J_dot v); the tip slides at `rate`.
        let (hess, _) = self.surface.curvature_terms(tip, phi, 0.0, self.arc_rate);
        SurfaceTerms {
            gap: s * phi,
            g_theta,
            t_theta,
            w_t,
            arm_sine: det / (l1 * rho),
            arc_error,
            tangential_bias: tan[0] * bias[0] + tan[1] * bias[1],
            normal_bias: s * (hess + n[0] * bias[0] + n[1] * bias[1]),
            w_n: [t_theta[1] / det, -t_theta[0] / det],
        }
    }

    /// Advances the controller's own state to the sample `s` (filter, phase latch,
    /// force integral over the period `dt`) and returns the torques.
    pub fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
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
        if self.phase == ControlPhase::Contact {
            self.force_integral += dt * (self.settings.normal_force_desired_off_centre() - s.normal_force);
        }
        self.torque(model, s.t, s.a, s.a_dot)
    }

    /// The torques at time t and state (a, a_dot) with the current controller state
    /// (no state change but scratch: the continuous-time form evaluates this in the
    /// RHS).
    pub fn torque(&mut self, model: &Model, t: f64, a: &[f64], v: &[f64]) -> Result<[f64; 2], Error> {
        model.check_state(a, v)?;
        // The gains by value: the contact terms below borrow the law mutably.
        let c = &self.settings;
        let (kp, ki) = ([c.kp[0], c.kp[1]], [c.ki[0], c.ki[1]]);
        let (force_integral_gain, joint2_damping) = (c.force_integral_gain, c.joint2_damping);
        let force = c.normal_force_desired_off_centre();
        let (mjj, n) = model.joint_terms(a, v)?;
        let w = if c.rate_filter_hz() > 0.0 && self.filter_started { self.rate_filtered } else { [v[0], v[1]] };
        match self.phase {
            ControlPhase::Approach => {
                let (th, rate) = self.references(model, t, a);
                let u1 = -kp[0] * (w[0] - rate[0]) - ki[0] * (a[0] - th[0]);
                let u2 = -kp[1] * (w[1] - rate[1]) - ki[1] * (a[1] - th[1]);
                Ok([mjj[0] * u1 + mjj[1] * u2 + n[0], mjj[1] * u1 + mjj[2] * u2 + n[1]])
            }
            ControlPhase::Contact => {
                let st = self.surface_terms(model, t, a);
                let g = st.g_theta;
                let g2 = g[0] * g[0] + g[1] * g[1];
                if !(st.arm_sine.abs() >= SINGULAR_ARM) {
                    return Err(Error::Diverged {
                        t,
                        reason: format!(
                            "the arm is singular on the surface (elbow straight or folded: sine of the effective elbow \
                             angle {:.3e}); the surface's tangent has no joint direction",
                            st.arm_sine
                        ),
                    });
                }
                if !(g2.sqrt() >= SINGULAR_LEVER) {
                    return Err(Error::Diverged {
                        t,
                        reason: format!("the joints have no lever on the normal force (|G_theta| = {:.3e} m/rad)", g2.sqrt()),
                    });
                }
                // Tangential task: e_s_ddot + kp e_s_dot + ki e_s = 0 through the joint
                // direction along the surface.
                let es_dot = st.t_theta[0] * w[0] + st.t_theta[1] * w[1] - self.arc_rate;
                let u_s = -kp[0] * es_dot - ki[0] * st.arc_error - st.tangential_bias;
                // The joint acceleration with that tangential part and the normal part
                // the constraint imposes (G_theta theta_ddot = -kappa): with it in the
                // computed torque the constraint force is the pressing force alone
                // and does not reach the tangential task.
                let acc = [st.w_t[0] * u_s - st.w_n[0] * st.normal_bias, st.w_t[1] * u_s - st.w_n[1] * st.normal_bias];
                let tau_t = [mjj[0] * acc[0] + mjj[1] * acc[1], mjj[1] * acc[0] + mjj[2] * acc[1]];
                // Pressing: the static balance of the set force plus the slow integral.
                let press = force + force_integral_gain * self.force_integral;
                // Damping along the normal joint direction.
                let damp = joint2_damping * (g[0] * w[0] + g[1] * w[1]) / g2;
                Ok([
                    tau_t[0] + n[0] - g[0] * press - g[0] * damp,
                    tau_t[1] + n[1] - g[1] * press - g[1] * damp,
                ])
            }
        }
    }
}

/// Checks that the arc-length reference `s*(t) = offset + rate t` (m, m/s) stays,
/// over `duration` s, where `model`'s arm reaches `surface` with the elbow away
/// from straight and folded (`v` scoped to `[controller]`): the law's inverse
/// kinematics has no solution beyond.
pub fn check_reference(
    v: &Validator,
    model: &Model,
    surface: &Surface,
    offset: f64,
    rate: f64,
    duration: f64,
) -> Result<(), ScenarioError> {
    // The reference path must stay in the usable band of tip distances from joint 1.
    let (l1, l2) = (model.params.link1.length, model.params.link2.length);
    let margin = crate::reach::SINGULAR_ELBOW_MARGIN;
    let (lo, hi) = (
        crate::reach::tip_radius(l1, l2, std::f64::consts::PI - margin),
        crate::reach::tip_radius(l1, l2, margin),
    );
    let steps = 1000;
    for i in 0..=steps {
        let t = duration * i as f64 / steps as f64;
        let p = surface.point_at(offset + rate * t);
        let r = p[0].hypot(p[1]);
        if !(r >= lo && r <= hi) {
            return Err(v.err(
                "arc_length_desired",
                format!(
                    "the reference s*(t) = {offset:.6} m + {rate} m/s * t leaves the arm's reach at t = {t:.3} s: \
                     the surface point ({:.4}, {:.4}) m is {r:.4} m from joint 1, and the tip reaches {lo:.4} m ..= \
                     {hi:.4} m with the elbow at least {margin} rad from straight and folded; shorten sim.duration \
                     or change the offset or rate",
                    p[0], p[1]
                ),
            ));
        }
    }
    Ok(())
}

/// `x` wrapped to (-pi, pi].
fn wrap_angle(x: f64) -> f64 {
    let tau = 2.0 * std::f64::consts::PI;
    let y = x.rem_euclid(tau);
    if y > std::f64::consts::PI {
        y - tau
    } else {
        y
    }
}

impl Controller for RealisableSurface {
    fn internal_state(&self) -> Vec<(&'static str, f64)> {
        filtered_state(("force_integral (N s)", self.force_integral), self.rate_filtered)
    }

    fn set_internal_state(&mut self, x: &[f64]) -> Result<(), Error> {
        set_filtered_state(x, &mut self.force_integral, &mut self.rate_filtered)
    }

    fn name(&self) -> &str {
        "hamiltonian"
    }

    fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        RealisableSurface::sample(self, model, s, dt)
    }

    fn continuous(&self) -> bool {
        true
    }

    fn continuous_torque(&mut self, model: &Model, s: &Sensors) -> Result<[f64; 2], Error> {
        self.torque(model, s.t, s.a, s.a_dot)
    }

    fn report(&self, model: &Model, t: f64, a: &[f64]) -> Report {
        let force = self.settings.normal_force_desired_off_centre();
        hamiltonian_report(&self.settings, &self.surface, model, a, self.references(model, t, a).0, self.phase, force)
    }
}
