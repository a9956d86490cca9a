//! What the baseline laws (`hybrid`, `impedance`, `force-pi`, `pd`) share, so that
//! their comparison is fair: the rigid arm (tip `r_R(theta)`, Jacobian `J_R`, joint
//! terms of the rigid model), the surface frame, one tangential reference, the set
//! force and one approach law (docs/controller.md, "Baseline force controllers").
//!
//! Everything here is collocated: it reads the joint angles and rates only. The
//! rigid tip is where the tip would be with the beam straight (`dE = 0`).

use super::{lambda_in_form, ControlPhase, LambdaForm};
use crate::beam::MAX_MODES;
use crate::constraint::{CentredCircle, JointConstraint};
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
fn wrap(x: f64) -> f64 {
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

/// The settings every baseline law shares (scenario `[controller]`).
#[derive(Clone, Debug, PartialEq)]
pub struct TaskConfig {
    /// `theta1*(t) = offset + rate t`: offset, rad.
    pub theta1_offset: f64,
    /// Rate, rad/s.
    pub theta1_rate: f64,
    /// Set normal force, N.
    pub force_desired: f64,
    /// Approach aim past the surface, m.
    pub approach_margin: f64,
    /// Approach gains `[ki1, ki2]` (1/s^2) and `[kp1, kp2]` (1/s): the paper's,
    /// `controller.ki` and `controller.kp` (joints 1 and 2).
    pub approach_ki: [f64; 2],
    /// See `approach_ki`.
    pub approach_kp: [f64; 2],
    /// The form in which the log writes the multipliers.
    pub lambda_form: LambdaForm,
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
    /// Tangent (`n` turned by +90 degrees).
    pub t: [f64; 2],
    /// Rigid-tip velocity `J_R theta_dot`, m/s.
    pub r_dot: [f64; 2],
    /// Tangential error `e_t = s |r_R| (phi_R - phi*)` along `t`, m (arc length).
    pub e_t: f64,
    /// Its rate `t . r_dot - s |r_R| theta1_rate`, m/s.
    pub e_t_dot: f64,
}

/// The shared task: surface, elbow branch, tangential reference, set force and the
/// approach law. Built once; read-only in the loop.
#[derive(Clone, Debug)]
pub struct Task {
    /// Settings.
    pub config: TaskConfig,
    /// The surface and the elbow branch.
    pub constraint: JointConstraint,
    /// The rigid elbow on the surface (`dE = 0`), rad.
    pub elbow_on_surface: f64,
    /// The rigid elbow on the approach circle (`approach_margin` past the
    /// surface), rad.
    pub elbow_approach: f64,
    /// Polar angle of the rigid tip in link 1's frame with the rigid elbow on the
    /// surface, rad: `phi*(t) = theta1*(t) + psi_s`.
    pub psi_surface: f64,
    /// Static tip compliance of the beam, `phi(l2)^T K^-1 phi(l2)`, m/N: the tip
    /// deflection per newton of tip force across the beam.
    pub tip_compliance: f64,
}

impl Task {
    /// The task for `model` and the surface of `constraint`.
    pub fn new(model: &Model, config: TaskConfig, constraint: JointConstraint) -> Self {
        let surface = constraint.surface;
        let (th2s, _) = constraint.elbow_angle_at_radius(model, surface.radius, 0.0);
        let margin_radius = surface.radius - surface.side.sign() * config.approach_margin;
        let (th2a, _) = constraint.elbow_angle_at_radius(model, margin_radius, 0.0);
        let l1 = model.params.link1.length;
        let l2 = model.params.link2.length;
        let psi = (l2 * th2s.sin()).atan2(l1 + l2 * th2s.cos());
        // phi^T K^-1 phi by a Cholesky solve of the modal stiffness.
        let n = model.modes();
        let mut k = model.beam.k.clone();
        let mut x = model.beam.tip.clone();
        let tip_compliance = if cholesky_in_place(&mut k, n) {
            cholesky_solve_in_place(&k, n, &mut x);
            x.iter().zip(&model.beam.tip).map(|(a, b)| a * b).sum()
        } else {
            0.0
        };
        Self { config, constraint, elbow_on_surface: th2s, elbow_approach: th2a, psi_surface: psi, tip_compliance }
    }

    /// The surface.
    pub fn surface(&self) -> CentredCircle {
        self.constraint.surface
    }

    /// `theta1*(t)`, rad.
    #[inline]
    pub fn theta1_desired(&self, t: f64) -> f64 {
        self.config.theta1_offset + self.config.theta1_rate * t
    }

    /// The tangential task at time `t`, joint angles `theta` and rates `w`.
    pub fn state(&self, model: &Model, t: f64, theta: [f64; 2], w: [f64; 2]) -> TaskState {
        let surface = self.surface();
        let s = surface.side.sign();
        let (r, jac) = rigid_tip_jacobian(model, theta);
        let (n, tv) = surface_frame(&surface, r);
        let rho = r[0].hypot(r[1]);
        let phi = r[1].atan2(r[0]);
        let phi_des = self.theta1_desired(t) + self.psi_surface;
        let r_dot = j_times(&jac, w);
        let e_t = s * rho * wrap(phi - phi_des);
        let e_t_dot = dot(tv, r_dot) - s * rho * self.config.theta1_rate;
        TaskState { r, jac, n, t: tv, r_dot, e_t, e_t_dot }
    }

    /// Normal error of the rigid tip from the circle of radius `radius` about
    /// joint 1, along `n` (m; > 0 on the free side of that circle), and its rate
    /// (m/s).
    #[inline]
    pub fn normal_error(&self, ts: &TaskState, radius: f64) -> (f64, f64) {
        let s = self.surface().side.sign();
        (s * (ts.r[0].hypot(ts.r[1]) - radius), dot(ts.n, ts.r_dot))
    }

    /// The radius the approach aims the rigid tip at, m.
    #[inline]
    pub fn approach_radius(&self) -> f64 {
        let surface = self.surface();
        surface.radius - surface.side.sign() * self.config.approach_margin
    }

    /// The shared approach law: the realisable law's approach on the rigid model
    /// (computed torque on the joint block with the paper's error dynamics about
    /// `[theta1*(t), elbow_approach]`), torques N m. Joint space, because the
    /// paper's arm starts stretched out, where `J_R` is singular.
    pub fn approach_torque(&self, model: &Model, t: f64, theta: [f64; 2], w: [f64; 2]) -> [f64; 2] {
        let c = &self.config;
        let (mjj, nj) = rigid_joint_terms(model, theta, w);
        let u1 = -c.approach_kp[0] * (w[0] - c.theta1_rate) - c.approach_ki[0] * (theta[0] - self.theta1_desired(t));
        let u2 = -c.approach_kp[1] * w[1] - c.approach_ki[1] * (theta[1] - self.elbow_approach);
        let m = mjj_times(&mjj, [u1, u2]);
        [m[0] + nj[0], m[1] + nj[1]]
    }

    /// `[theta1*(t), theta2*]` in a phase: the approach elbow before the touch, the
    /// rigid elbow on the surface after.
    pub fn theta_desired(&self, t: f64, phase: ControlPhase) -> [f64; 2] {
        let th2 = match phase {
            ControlPhase::Approach => self.elbow_approach,
            ControlPhase::Contact => self.elbow_on_surface,
        };
        [self.theta1_desired(t), th2]
    }

    /// The set force in the log's multiplier form at `a`: `F*` (cartesian, N) or
    /// `|dg/dtheta2| F*` (joint, N m).
    pub fn lambda_desired(&self, model: &Model, a: &[f64]) -> [f64; 2] {
        let surface = self.surface().into();
        [lambda_in_form(self.config.lambda_form, &surface, model, a, self.config.force_desired), 0.0]
    }

    /// The beam's static compliance along the normal at joint angles `theta`, m/N:
    /// a tip force `F n` bends the beam by `dE = c_tip F (n . b)` across it (`b =
    /// [-sin theta12, cos theta12]`), which moves the true tip by `c_tip (n . b)^2 F`
    /// along `n` from the rigid tip.
    pub fn normal_compliance(&self, model: &Model, theta: [f64; 2]) -> f64 {
        let (n, _) = surface_frame(&self.surface(), rigid_tip(model, theta));
        let (s12, c12) = (theta[0] + theta[1]).sin_cos();
        let nb = -n[0] * s12 + n[1] * c12;
        self.tip_compliance * nb * nb
    }

    /// The elbow at which the true tip rests on the surface while pressing with
    /// `force` (N), the beam bent by it, and the joint-2 torque that balances that
    /// force there (N m): a fixed point of `theta2 = f(dE)`, `dE = c_tip F (n . b)`.
    pub fn loaded_elbow(&self, model: &Model, force: f64) -> (f64, f64) {
        let surface = self.surface();
        let l2 = model.params.link2.length;
        let mut th2 = self.elbow_on_surface;
        let mut de = 0.0;
        for _ in 0..50 {
            // The true tip in link 1's frame (theta1 = 0) and the normal there.
            let (s2, c2) = th2.sin_cos();
            let l1 = model.params.link1.length;
            let tip = [l1 + l2 * c2 - de * s2, l2 * s2 + de * c2];
            let (n, _) = surface_frame(&surface, tip);
            let nb = -n[0] * s2 + n[1] * c2;
            let de_new = self.tip_compliance * force * nb;
            th2 = self.constraint.elbow_angle_at_radius(model, surface.radius, de_new).0;
            if (de_new - de).abs() < 1e-15 {
                break;
            }
            de = de_new;
        }
        let (s2, c2) = th2.sin_cos();
        let g_theta2 = surface.gap_terms_trig(model, s2, c2, de).g_theta2;
        (th2, -g_theta2 * force)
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
        let config = TaskConfig {
            theta1_offset: 0.0,
            theta1_rate: 0.5,
            force_desired: 1.0,
            approach_margin: 0.01,
            approach_ki: [5.0; 2],
            approach_kp: [5.0; 2],
            lambda_form: LambdaForm::Joint,
        };
        let task = Task::new(&model, config, JointConstraint::new(surface, 1.0));
        let b = &model.params.link2;
        let k = 3.0 * b.youngs_modulus * b.area_moment / b.length.powi(3);
        assert!((task.tip_compliance * k - 1.0).abs() < 0.01, "{} vs {}", 1.0 / task.tip_compliance, k);
    }
}
