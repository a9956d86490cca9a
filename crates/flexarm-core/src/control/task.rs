//! What the baseline laws (`hybrid`, `impedance`, `force-pi`, `pd`) share, so that
//! their comparison is fair: the rigid arm (tip `r_R(theta)`, Jacobian `J_R`, joint
//! terms of the rigid model), the surface frame, one tangential reference, the set
//! force and one approach law (docs/controller.md, "Baseline force controllers").
//!
//! Everything here is collocated: it reads the joint angles and rates only. The
//! rigid tip is where the tip would be with the beam straight (`dE = 0`).

use super::{lambda_in_form, ControlPhase, ControllerSettings, Sensors};
use crate::beam::MAX_MODES;
use crate::error::Error;
use crate::constraint::{CentredCircle, JointConstraint, Surface};
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place};
use crate::model::Model;

/// The rigid tip `r_R(theta) = [l1 c1 + l2 c12, l1 s1 + l2 s12]` in the base
/// frame, m.
#[inline]
pub fn rigid_tip(model: &Model, theta: [f64; 2]) -> [f64; 2] {
    rigid_tip_jacobian(model, theta).0
}

/// The rigid tip (m) and its Jacobian `J_R = d r_R / d theta` (2 x 2, row-major
/// `[[dX/dtheta1, dX/dtheta2], [dY/dtheta1, dY/dtheta2]]`, m/rad).
#[inline]
pub fn rigid_tip_jacobian(model: &Model, theta: [f64; 2]) -> ([f64; 2], [[f64; 2]; 2]) {
    let l1 = model.params.link1.length;
    let l2 = model.params.link2.length;
    let (s1, c1) = theta[0].sin_cos();
    let (s12, c12) = (theta[0] + theta[1]).sin_cos();
    let r = [l1 * c1 + l2 * c12, l1 * s1 + l2 * s12];
    let j = [[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]];
    (r, j)
}

/// `J_R_dot theta_dot`, the rigid tip's acceleration at zero joint acceleration,
/// m/s^2 (base frame).
#[inline]
pub fn rigid_tip_bias(model: &Model, theta: [f64; 2], w: [f64; 2]) -> [f64; 2] {
    let l1 = model.params.link1.length;
    let l2 = model.params.link2.length;
    let (s1, c1) = theta[0].sin_cos();
    let (s12, c12) = (theta[0] + theta[1]).sin_cos();
    let w12 = (w[0] + w[1]) * (w[0] + w[1]);
    let w11 = w[0] * w[0];
    [-l1 * c1 * w11 - l2 * c12 * w12, -l1 * s1 * w11 - l2 * s12 * w12]
}

/// The surface frame at a point `p` (m, base frame) of a circle about joint 1:
/// the unit normal `n` pointing into the free side (`p / |p|` outside, `-p / |p|`
/// inside) and the tangent `t`, `n` turned by +90 degrees.
#[inline]
pub fn surface_frame(surface: &CentredCircle, p: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let s = surface.side.sign();
    let r = p[0].hypot(p[1]);
    let n = if r > 0.0 { [s * p[0] / r, s * p[1] / r] } else { [s, 0.0] };
    (n, [-n[1], n[0]])
}

/// `J^T f` for a 2 x 2 Jacobian, N m.
#[inline]
pub fn jt_times(j: &[[f64; 2]; 2], f: [f64; 2]) -> [f64; 2] {
    [j[0][0] * f[0] + j[1][0] * f[1], j[0][1] * f[0] + j[1][1] * f[1]]
}

/// `J v`, m/s.
#[inline]
pub fn j_times(j: &[[f64; 2]; 2], v: [f64; 2]) -> [f64; 2] {
    [j[0][0] * v[0] + j[0][1] * v[1], j[1][0] * v[0] + j[1][1] * v[1]]
}

/// `J^-1 x`, or `None` at a singular Jacobian (elbow straight or folded:
/// `|det J| = l1 l2 |sin theta2|` below 1e-9 m^2).
#[inline]
pub fn j_solve(j: &[[f64; 2]; 2], x: [f64; 2]) -> Option<[f64; 2]> {
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    if det.abs() < 1e-9 {
        return None;
    }
    Some([(j[1][1] * x[0] - j[0][1] * x[1]) / det, (-j[1][0] * x[0] + j[0][0] * x[1]) / det])
}

#[inline]
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Angle wrapped to (-pi, pi].
#[inline]
pub fn wrap(x: f64) -> f64 {
    let tau = 2.0 * std::f64::consts::PI;
    let y = x.rem_euclid(tau);
    if y > std::f64::consts::PI {
        y - tau
    } else {
        y
    }
}

/// The rigid model's joint block of M `[M11, M12, M22]` (kg m^2) and joint rows of
/// the velocity and gravity terms `n` (N m) at joint angles `theta` and rates `w`,
/// the beam straight and at rest (`q = q_dot = 0`): the joint terms a collocated law
/// can compute. Allocates nothing.
#[inline]
pub fn rigid_joint_terms(model: &Model, theta: [f64; 2], w: [f64; 2]) -> ([f64; 3], [f64; 2]) {
    let d = model.dof();
    let mut a = [0.0; 2 + MAX_MODES];
    let mut v = [0.0; 2 + MAX_MODES];
    a[..2].copy_from_slice(&theta);
    v[..2].copy_from_slice(&w);
    let (s2, c2) = theta[1].sin_cos();
    model.joint_terms_trig(&a[..d], &v[..d], s2, c2)
}

/// The rigid model's gravity torques `dV/dtheta` (N m; zero when `arm.gravity = 0`).
#[inline]
pub fn rigid_gravity(model: &Model, theta: [f64; 2]) -> [f64; 2] {
    if model.params.gravity == 0.0 {
        return [0.0; 2];
    }
    let d = model.dof();
    let mut a = [0.0; 2 + MAX_MODES];
    let mut out = [0.0; 2 + MAX_MODES];
    a[..2].copy_from_slice(&theta);
    model.potential_gradient_into(&a[..d], &mut out[..d]);
    [out[0], out[1]]
}

/// `M [u1, u2]` for the joint block `[M11, M12, M22]`.
#[inline]
pub fn mjj_times(m: &[f64; 3], u: [f64; 2]) -> [f64; 2] {
    [m[0] * u[0] + m[1] * u[1], m[1] * u[0] + m[2] * u[1]]
}

/// The tangential task at one sample: the rigid tip, its Jacobian, the surface
/// frame there and the tangential error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskState {
    /// Rigid tip, m.
    pub r: [f64; 2],
    /// Its Jacobian, m/rad.
    pub jac: [[f64; 2]; 2],
    /// Normal into the free side at the rigid tip.
    pub n: [f64; 2],
    /// Tangent: on the circle about joint 1 `n` turned by +90 degrees; on any
    /// other surface the outward normal turned by +90 degrees (the direction of
    /// increasing arc length, [`Surface::frame`]).
    pub t: [f64; 2],
    /// Rigid-tip velocity `J_R theta_dot`, m/s.
    pub r_dot: [f64; 2],
    /// Tangential error along `t`, m (arc length): `s |r_R| (phi_R - phi*)` on the
    /// circle about joint 1; `arc_length(r_R) - s*(t)` (wrapped on a circle)
    /// elsewhere.
    pub e_t: f64,
    /// Its rate, m/s: `t . r_dot - s |r_R| theta1_rate` on the circle about joint
    /// 1; `t . r_dot - arc_rate` elsewhere.
    pub e_t_dot: f64,
}

/// The shared task: surface, elbow branch, tangential reference, set force and the
/// approach law, on the settings every baseline law shares (the `[controller]`
/// table: `theta1_desired`, `arc_length_desired`, `force_desired`,
/// `approach_margin`, the approach gains `ki[0..2]` (1/s^2) and `kp[0..2]` (1/s),
/// `lambda_form`). Built once; read-only in the loop.
///
/// On the circle about joint 1 (the paper's surface) the tangential reference is
/// `theta1*(t)` and the elbow references are fixed; on every other surface it is
/// the arc length `s*(t)` and the joint references come from the rigid arm's
/// inverse kinematics to a point that moves along the surface.
#[derive(Clone, Debug)]
pub struct Task {
    /// The `[controller]` settings.
    pub settings: ControllerSettings,
    /// `s*(0)`, m: `arc_length_desired.offset`, or the arc length of the initial
    /// tip's foot on the laws' surface when the file leaves it out (every surface
    /// but the circle about joint 1).
    pub arc_offset: f64,
    /// The surface the laws know (the plant's, moved by `controller.surface_error`).
    pub surface: Surface,
    /// Elbow branch sigma: +1 for theta2 > 0, -1 for theta2 < 0.
    pub branch: f64,
    /// The joint constraint on the circle about joint 1; `None` on every other
    /// surface.
    pub constraint: Option<JointConstraint>,
    /// The rigid elbow on the surface (`dE = 0`), rad: on the circle about joint
    /// 1; elsewhere at the reference point of t = 0.
    pub elbow_on_surface: f64,
    /// The rigid elbow on the approach circle (`approach_margin` past the
    /// surface), rad; elsewhere at the approach point of t = 0.
    pub elbow_approach: f64,
    /// Polar angle of the rigid tip in link 1's frame with the rigid elbow on the
    /// surface, rad: `phi*(t) = theta1*(t) + psi_s` (circle about joint 1; 0
    /// elsewhere).
    pub psi_surface: f64,
    /// Static tip compliance of the beam, `phi(l2)^T K^-1 phi(l2)`, m/N: the tip
    /// deflection per newton of tip force across the beam.
    pub tip_compliance: f64,
    /// With `arm.link2.axial_shortening`, `(K^-1 phi(l2))^T S_l (K^-1 phi(l2))`,
    /// m/N^2: the static deflection under a tip force F across the beam shortens it
    /// at the tip by `u_l = -1/2 F^2` times this (0 without the key).
    pub tip_shortening_compliance: f64,
}

/// A joint-space reference of the rigid arm: angles (rad) and rates (rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointReference {
    /// `[theta1*, theta2*]`, rad.
    pub theta: [f64; 2],
    /// `[theta1_dot*, theta2_dot*]`, rad/s.
    pub theta_dot: [f64; 2],
}

/// The rigid arm's inverse kinematics: the joint angles that put the rigid tip at
/// `p` (m, base frame) on the elbow branch `branch` (sign of theta2), and whether
/// `p` is reachable (`l1 - l2| <= |p| <= l1 + l2`; otherwise the nearest reachable
/// elbow, the arm pointing at `p`).
#[inline]
pub fn rigid_ik(model: &Model, p: [f64; 2], branch: f64) -> ([f64; 2], bool) {
    rigid_ik_lengths(model.params.link1.length, model.params.link2.length, p, branch)
}

/// [`rigid_ik`] of the arm with link lengths `l1`, `l2` (m).
#[inline]
pub fn rigid_ik_lengths(l1: f64, l2: f64, p: [f64; 2], branch: f64) -> ([f64; 2], bool) {
    let c2 = (p[0] * p[0] + p[1] * p[1] - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    let th2 = branch * c2.clamp(-1.0, 1.0).acos();
    let th1 = p[1].atan2(p[0]) - (l2 * th2.sin()).atan2(l1 + l2 * th2.cos());
    ([th1, th2], c2.abs() <= 1.0)
}

impl Task {
    /// The task for `model` with `settings`, on `surface` (the one the laws know),
    /// on the elbow branch of sign `branch`, the arc-length reference starting at
    /// `arc_offset` (m).
    pub fn new(model: &Model, settings: &ControllerSettings, arc_offset: f64, surface: Surface, branch: f64) -> Self {
        let constraint = surface.centred().map(|c| JointConstraint::new(c, branch));
        let branch = if branch < 0.0 { -1.0 } else { 1.0 };
        let (th2s, th2a, psi) = match constraint {
            Some(constraint) => {
                let surface = constraint.surface;
                let (th2s, _) = constraint.elbow_angle_at_radius(model, surface.radius, 0.0, 0.0);
                let margin_radius = surface.radius - surface.side.sign() * settings.approach_margin;
                let (th2a, _) = constraint.elbow_angle_at_radius(model, margin_radius, 0.0, 0.0);
                let l1 = model.params.link1.length;
                let l2 = model.params.link2.length;
                (th2s, th2a, (l2 * th2s.sin()).atan2(l1 + l2 * th2s.cos()))
            }
            None => {
                let on = Self::point_on(&surface, arc_offset, 0.0);
                let aim = Self::point_on(&surface, arc_offset, settings.approach_margin);
                (rigid_ik(model, on, branch).0[1], rigid_ik(model, aim, branch).0[1], 0.0)
            }
        };
        // phi^T K^-1 phi by a Cholesky solve of the modal stiffness.
        let n = model.modes();
        let mut k = model.beam.k.clone();
        let mut x = model.beam.tip.clone();
        let (tip_compliance, tip_shortening_compliance) = if cholesky_in_place(&mut k, n) {
            cholesky_solve_in_place(&k, n, &mut x);
            let c: f64 = x.iter().zip(&model.beam.tip).map(|(a, b)| a * b).sum();
            let cs = if model.has_axial_shortening() { crate::beam::quadratic_form(&model.beam.s_l, &x) } else { 0.0 };
            (c, cs)
        } else {
            (0.0, 0.0)
        };
        Self {
            settings: settings.clone(),
            arc_offset,
            surface,
            branch,
            constraint,
            elbow_on_surface: th2s,
            elbow_approach: th2a,
            psi_surface: psi,
            tip_compliance,
            tip_shortening_compliance,
        }
    }

    /// The point of `surface` at arc length `s` moved `depth` (m) past it (against
    /// the normal into the free side).
    #[inline]
    fn point_on(surface: &Surface, s: f64, depth: f64) -> [f64; 2] {
        let p = surface.point_at(s);
        let (n, _) = surface.frame(p);
        [p[0] - depth * n[0], p[1] - depth * n[1]]
    }

    /// The circle about joint 1 the laws know, if the surface is one.
    #[inline]
    pub fn centred(&self) -> Option<CentredCircle> {
        self.constraint.map(|c| c.surface)
    }

    /// `theta1*(t)`, rad (the circle about joint 1).
    #[inline]
    pub fn theta1_desired(&self, t: f64) -> f64 {
        self.settings.theta1_desired.offset + self.settings.theta1_desired.rate * t
    }

    /// `s*(t)`, m (every other surface).
    #[inline]
    pub fn arc_desired(&self, t: f64) -> f64 {
        self.arc_offset + self.settings.arc_length_desired.rate * t
    }

    /// The surface frame at the point `p`: the normal into the free side and the
    /// tangent of [`TaskState::t`].
    #[inline]
    pub fn frame(&self, p: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        match self.centred() {
            Some(c) => surface_frame(&c, p),
            None => self.surface.frame(p),
        }
    }

    /// The tangential task at time `t`, joint angles `theta` and rates `w`.
    pub fn state(&self, model: &Model, t: f64, theta: [f64; 2], w: [f64; 2]) -> TaskState {
        let (r, jac) = rigid_tip_jacobian(model, theta);
        let r_dot = j_times(&jac, w);
        match self.centred() {
            Some(surface) => {
                let s = surface.side.sign();
                let (n, tv) = surface_frame(&surface, r);
                let rho = r[0].hypot(r[1]);
                let phi = r[1].atan2(r[0]);
                let phi_des = self.theta1_desired(t) + self.psi_surface;
                let e_t = s * rho * wrap(phi - phi_des);
                let e_t_dot = dot(tv, r_dot) - s * rho * self.settings.theta1_desired.rate;
                TaskState { r, jac, n, t: tv, r_dot, e_t, e_t_dot }
            }
            None => {
                let (n, tv) = self.surface.frame(r);
                let e_t = self.surface.arc_difference(self.surface.arc_length(r), self.arc_desired(t));
                let e_t_dot = dot(tv, r_dot) - self.settings.arc_length_desired.rate;
                TaskState { r, jac, n, t: tv, r_dot, e_t, e_t_dot }
            }
        }
    }

    /// Normal error of the rigid tip from the surface moved `depth` (m) past it
    /// (into the body), along `n` (m; > 0 on the free side of that moved surface),
    /// and its rate (m/s).
    #[inline]
    pub fn normal_error(&self, ts: &TaskState, depth: f64) -> (f64, f64) {
        let e = match self.centred() {
            Some(c) => {
                let s = c.side.sign();
                s * (ts.r[0].hypot(ts.r[1]) - (c.radius - s * depth))
            }
            None => self.surface.distance(ts.r) + depth,
        };
        (e, dot(ts.n, ts.r_dot))
    }

    /// The velocity-product part of the normal error's second derivative at zero
    /// rigid-tip acceleration besides `n . J_R_dot theta_dot`, m/s^2: moving along
    /// a curved surface needs the centripetal part `s (t . r_dot)^2 / |r - c|`
    /// (zero on a line).
    #[inline]
    pub fn normal_curvature_term(&self, ts: &TaskState) -> f64 {
        let vt = dot(ts.t, ts.r_dot);
        self.surface.side.sign() * self.surface.normal_curvature_term(ts.r, vt)
    }

    /// The depth (m) the approach aims past the surface: `approach_margin`.
    #[inline]
    pub fn approach_depth(&self) -> f64 {
        self.settings.approach_margin
    }

    /// The radius the approach aims the rigid tip at, m (the circle about joint 1;
    /// `None` elsewhere).
    #[inline]
    pub fn approach_radius(&self) -> Option<f64> {
        self.centred().map(|c| c.radius - c.side.sign() * self.settings.approach_margin)
    }

    /// On a surface other than the circle about joint 1: the joint reference that
    /// puts the rigid tip on the point of the surface at `s*(t)` moved `depth` (m)
    /// past it, and its rate (the point moves along the surface at `arc_rate`).
    /// Where the point is out of reach, the nearest reachable elbow; at a singular
    /// rigid Jacobian, zero rates.
    pub fn cartesian_reference(&self, model: &Model, t: f64, depth: f64) -> JointReference {
        let s = self.arc_desired(t);
        let p = Self::point_on(&self.surface, s, depth);
        let (theta, _) = rigid_ik(model, p, self.branch);
        // dp/ds = t (1 - depth s kappa): the moved point of a circle runs on a
        // circle of radius R - s depth.
        let (_, tv) = self.surface.frame(p);
        let scale = 1.0 - depth * self.surface.side.sign() * self.surface.curvature_at(p);
        let p_dot = [tv[0] * scale * self.settings.arc_length_desired.rate, tv[1] * scale * self.settings.arc_length_desired.rate];
        let (_, jac) = rigid_tip_jacobian(model, theta);
        let theta_dot = j_solve(&jac, p_dot).unwrap_or([0.0; 2]);
        JointReference { theta, theta_dot }
    }

    /// The acceleration of the reference point `depth` (m) past the surface at
    /// `s*(t)`, m/s^2 (base frame): zero on a line; on a circle the centripetal
    /// `-v^2 / rho` towards the centre, `rho = R - s depth` and `v = arc_rate rho /
    /// R` its radius and speed (every surface but the circle about joint 1).
    pub fn reference_acceleration(&self, t: f64, depth: f64) -> [f64; 2] {
        let p = Self::point_on(&self.surface, self.arc_desired(t), depth);
        self.surface.follower_acceleration(p, self.settings.arc_length_desired.rate)
    }

    /// The baselines' start of a sample: checks the state, latches the phase at
    /// the first sample in contact ([`Latch::update`]) and, before it, returns the
    /// shared approach law's torques ([`Task::approach_torque`]); `None` in the
    /// contact phase, where each law computes its own.
    #[inline]
    pub fn approach_sample(&self, latch: &mut Latch, model: &Model, s: &Sensors) -> Result<Option<[f64; 2]>, Error> {
        model.check_state(s.a, s.a_dot)?;
        latch.update(s.t, s.in_contact);
        if latch.phase == ControlPhase::Approach {
            return Ok(Some(self.approach_torque(model, s.t, s.theta(), s.theta_dot())));
        }
        Ok(None)
    }

    /// The shared approach law: the realisable law's approach on the rigid model
    /// (computed torque on the joint block with the paper's error dynamics about
    /// `[theta1*(t), elbow_approach]` on the circle about joint 1; elsewhere about
    /// the inverse kinematics of the point `approach_margin` past the surface at
    /// `s*(t)`, with its rates), torques N m. Joint space, because the paper's arm
    /// starts stretched out, where `J_R` is singular.
    pub fn approach_torque(&self, model: &Model, t: f64, theta: [f64; 2], w: [f64; 2]) -> [f64; 2] {
        let c = &self.settings;
        let (mjj, nj) = rigid_joint_terms(model, theta, w);
        let (u1, u2) = if self.constraint.is_some() {
            (
                -c.kp[0] * (w[0] - c.theta1_desired.rate) - c.ki[0] * (theta[0] - self.theta1_desired(t)),
                -c.kp[1] * w[1] - c.ki[1] * (theta[1] - self.elbow_approach),
            )
        } else {
            let r = self.cartesian_reference(model, t, c.approach_margin);
            (
                -c.kp[0] * (w[0] - r.theta_dot[0]) - c.ki[0] * wrap(theta[0] - r.theta[0]),
                -c.kp[1] * (w[1] - r.theta_dot[1]) - c.ki[1] * (theta[1] - r.theta[1]),
            )
        };
        let m = mjj_times(&mjj, [u1, u2]);
        [m[0] + nj[0], m[1] + nj[1]]
    }

    /// `[theta1*, theta2*]` in a phase: on the approach aim before the touch, on
    /// the surface (rigid tip) after.
    pub fn theta_desired(&self, model: &Model, t: f64, phase: ControlPhase) -> [f64; 2] {
        let depth = match phase {
            ControlPhase::Approach => self.settings.approach_margin,
            ControlPhase::Contact => 0.0,
        };
        if self.constraint.is_none() {
            return self.cartesian_reference(model, t, depth).theta;
        }
        let th2 = match phase {
            ControlPhase::Approach => self.elbow_approach,
            ControlPhase::Contact => self.elbow_on_surface,
        };
        [self.theta1_desired(t), th2]
    }

    /// The set force in the log's multiplier form at `a`: `F*` (cartesian, N) or
    /// `|dg/dtheta2| F*` (joint, N m; the circle about joint 1 only).
    pub fn lambda_desired(&self, model: &Model, a: &[f64]) -> [f64; 2] {
        [lambda_in_form(self.settings.lambda_form, &self.surface, model, a, self.settings.force_desired), 0.0]
    }

    /// The beam's static compliance along the normal at joint angles `theta`, m/N:
    /// a tip force `F n` bends the beam by `dE = c_tip F (n . b)` across it (`b =
    /// [-sin theta12, cos theta12]`), which moves the true tip by `c_tip (n . b)^2 F`
    /// along `n` from the rigid tip.
    pub fn normal_compliance(&self, model: &Model, theta: [f64; 2]) -> f64 {
        let (n, _) = self.frame(rigid_tip(model, theta));
        let (s12, c12) = (theta[0] + theta[1]).sin_cos();
        let nb = -n[0] * s12 + n[1] * c12;
        self.tip_compliance * nb * nb
    }

    /// The elbow at which the true tip rests on the circle about joint 1 while
    /// pressing with `force` (N), the beam bent by it, and the joint-2 torque that
    /// balances that force there (N m): a fixed point of `theta2 = f(dE, u_l)`, `dE =
    /// c_tip F (n . b)` (`u_l` the static deflection's axial shortening, 0 without
    /// `arm.link2.axial_shortening`). `None` on other surfaces
    /// ([`Task::loaded_configuration`]).
    pub fn loaded_elbow(&self, model: &Model, force: f64) -> Option<(f64, f64)> {
        let constraint = self.constraint?;
        let surface = constraint.surface;
        let mut th2 = self.elbow_on_surface;
        let (mut de, mut ul) = (0.0, 0.0);
        for _ in 0..50 {
            // The true tip in link 1's frame (theta1 = 0) and the normal there.
            let (s2, c2) = th2.sin_cos();
            let l1 = model.params.link1.length;
            let l2 = model.params.link2.length + ul;
            let tip = [l1 + l2 * c2 - de * s2, l2 * s2 + de * c2];
            let (n, _) = surface_frame(&surface, tip);
            let nb = -n[0] * s2 + n[1] * c2;
            let de_new = self.tip_compliance * force * nb;
            let ul_new = -0.5 * self.tip_shortening_compliance * (force * nb) * (force * nb);
            th2 = constraint.elbow_angle_at_radius(model, surface.radius, de_new, ul_new).0;
            if (de_new - de).abs() < 1e-15 {
                break;
            }
            (de, ul) = (de_new, ul_new);
        }
        let (s2, c2) = th2.sin_cos();
        let g_theta2 = surface.gap_terms_trig(model, s2, c2, de, ul).g_theta2;
        Some((th2, -g_theta2 * force))
    }

    /// The loaded configuration on any surface at time `t`: the joint angles at
    /// which the true tip, the beam bent by the tip force `force n` (N), rests on
    /// the surface at `s*(t)`, and the joint torques that balance that force there
    /// at rest (N m): `tau = -J_theta^T n F`, with `J_theta` the true tip's joint
    /// Jacobian. A fixed point of `r_R(theta) = p - dE b(theta)`, `dE = c_tip F (n .
    /// b)`, solved by the rigid inverse kinematics.
    pub fn loaded_configuration(&self, model: &Model, t: f64, force: f64) -> ([f64; 2], [f64; 2]) {
        let p = self.surface.point_at(self.arc_desired(t));
        let (n, _) = self.surface.frame(p);
        let mut theta = rigid_ik(model, p, self.branch).0;
        let (mut de, mut ul) = (0.0, 0.0);
        for _ in 0..50 {
            let (s12, c12) = (theta[0] + theta[1]).sin_cos();
            let nb = -n[0] * s12 + n[1] * c12;
            let de_new = self.tip_compliance * force * nb;
            // The static deflection's axial shortening along link 2 (0 without the key).
            let ul_new = -0.5 * self.tip_shortening_compliance * (force * nb) * (force * nb);
            let target = if ul_new == 0.0 {
                [p[0] + de_new * s12, p[1] - de_new * c12]
            } else {
                [p[0] + de_new * s12 - ul_new * c12, p[1] - de_new * c12 - ul_new * s12]
            };
            theta = rigid_ik(model, target, self.branch).0;
            if (de_new - de).abs() < 1e-15 {
                (de, ul) = (de_new, ul_new);
                break;
            }
            (de, ul) = (de_new, ul_new);
        }
        // J_theta = J_R + dE d b / d theta + u_l d e / d theta, d b / d theta_i =
        // -[cos theta12, sin theta12], d e / d theta_i = [-sin theta12, cos theta12].
        let (_, mut jac) = rigid_tip_jacobian(model, theta);
        let (s12, c12) = (theta[0] + theta[1]).sin_cos();
        for k in 0..2 {
            jac[0][k] -= de * c12;
            jac[1][k] -= de * s12;
            if ul != 0.0 {
                jac[0][k] -= ul * s12;
                jac[1][k] += ul * c12;
            }
        }
        let jn = jt_times(&jac, n);
        (theta, [-jn[0] * force, -jn[1] * force])
    }
}

/// The phase of a baseline contact law and its first touch: latched to contact at
/// the first sample that sees contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Latch {
    /// The phase.
    pub phase: ControlPhase,
    /// Time of the first sample in contact, s.
    pub first_touch: Option<f64>,
}

impl Default for Latch {
    fn default() -> Self {
        Self { phase: ControlPhase::Approach, first_touch: None }
    }
}

impl Latch {
    /// Latches at the first sample in contact.
    #[inline]
    pub fn update(&mut self, t: f64, in_contact: bool) {
        if self.phase == ControlPhase::Approach && in_contact {
            self.phase = ControlPhase::Contact;
            self.first_touch = Some(t);
        }
    }
}

/// The name of a law's force-error integral in its internal state.
pub const FORCE_INTEGRAL: &str = "force_integral (N s)";

/// Sets a law's one internal state, its force-error integral `z`, from `x`
/// (checked: one finite value; `law` names the law in the error).
pub fn set_force_integral(law: &str, z: &mut f64, x: &[f64]) -> Result<(), Error> {
    super::check_internal_state(law, x, 1)?;
    *z = x[0];
    Ok(())
}

/// A force-error integral `z = int (F* - F) dt` (N s), frozen unless `run`.
#[inline]
pub fn integrate_force(z: &mut f64, run: bool, force_desired: f64, force: f64, dt: f64) {
    if run {
        *z += dt * (force_desired - force);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraint::Side;
    use crate::model::ArmParams;

    #[test]
    fn frame_is_unit_orthogonal_and_points_into_the_free_side() {
        for side in [Side::Outside, Side::Inside] {
            let surface = CentredCircle { radius: 0.5, side };
            let p = [0.3, -0.4];
            let (n, t) = surface_frame(&surface, p);
            assert!((n[0].hypot(n[1]) - 1.0).abs() < 1e-15 && dot(n, t).abs() < 1e-15);
            // n . p > 0 outside, < 0 inside; t = n turned by +90 degrees.
            assert_eq!(dot(n, p).signum(), side.sign());
            assert!((n[0] * t[1] - n[1] * t[0] - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn rigid_jacobian_and_bias_match_finite_differences() {
        let model = Model::new(ArmParams::choi1998(2)).unwrap();
        let th = [0.7, 2.0];
        let w = [0.4, -1.1];
        let (_, j) = rigid_tip_jacobian(&model, th);
        let h = 1e-6;
        for k in 0..2 {
            let mut p = th;
            let mut m = th;
            p[k] += h;
            m[k] -= h;
            let (rp, rm) = (rigid_tip(&model, p), rigid_tip(&model, m));
            for i in 0..2 {
                assert!(((rp[i] - rm[i]) / (2.0 * h) - j[i][k]).abs() < 1e-8, "J[{i}][{k}]");
            }
        }
        // J_dot w by differentiating J w along the motion theta + w s.
        let (_, jp) = rigid_tip_jacobian(&model, [th[0] + h * w[0], th[1] + h * w[1]]);
        let (_, jm) = rigid_tip_jacobian(&model, [th[0] - h * w[0], th[1] - h * w[1]]);
        let b = rigid_tip_bias(&model, th, w);
        let (vp, vm) = (j_times(&jp, w), j_times(&jm, w));
        for i in 0..2 {
            assert!(((vp[i] - vm[i]) / (2.0 * h) - b[i]).abs() < 1e-7, "J_dot w [{i}]");
        }
        // The rigid tip is the model's tip with the beam straight.
        let tip = model.tip_position(&[th[0], th[1], 0.0, 0.0]);
        let r = rigid_tip(&model, th);
        assert!((tip[0] - r[0]).abs() < 1e-15 && (tip[1] - r[1]).abs() < 1e-15);
    }

    #[test]
    fn circle_about_joint_1_is_tangential_to_joint_1_and_normal_to_joint_2() {
        // On a circle about joint 1, J_R^-1 t moves joint 1 alone and J_R^T n is zero
        // on joint 1: the tangential task and the normal force decouple.
        let model = Model::new(ArmParams::choi1998(2)).unwrap();
        let surface = CentredCircle { radius: 0.5, side: Side::Outside };
        let th = [1.2, 2.094];
        let (r, j) = rigid_tip_jacobian(&model, th);
        let (n, t) = surface_frame(&surface, r);
        let dq = j_solve(&j, t).unwrap();
        assert!(dq[1].abs() < 1e-14 && (dq[0] - 1.0 / r[0].hypot(r[1])).abs() < 1e-12);
        assert!(jt_times(&j, n)[0].abs() < 1e-15);
    }

    #[test]
    fn tip_compliance_is_the_cantilevers() {
        // 3 E I / l^3 = 80.1 N/m for the paper's beam; two assumed modes of the
        // clamped-mass beam come within 1 %.
        let model = Model::new(ArmParams::choi1998(2)).unwrap();
        let surface = CentredCircle { radius: 0.5, side: Side::Outside };
        let task = Task::new(&model, &ControllerSettings::default(), 0.0, surface.into(), 1.0);
        let b = &model.params.link2;
        let k = 3.0 * b.youngs_modulus * b.area_moment / b.length.powi(3);
        assert!((task.tip_compliance * k - 1.0).abs() < 0.01, "{} vs {}", 1.0 / task.tip_compliance, k);
    }
}
