//! Stage `contact`: the force the surface puts on the tip.
//!
//! Two laws (scenario `[contact]`):
//!
//! - **rigid**: a one-sided holonomic constraint `g(a) >= 0`
//!   ([`crate::constraint::Surface::gap`]). While in contact, the multiplier `mu`
//!   (N/m) of the generalised force `G^T mu`, `G = dg/da`, is the one that makes
//!   the gap's acceleration obey `g_ddot + 2 alpha g_dot + alpha^2 g = 0`
//!   (Baumgarte, index reduction with drift control; the simulator also projects the
//!   state back onto `g = g_dot = 0` at a control period's start where the drift
//!   exceeds [`crate::sim::PROJECTION_TOLERANCE`]):
//!
//!   `mu = -(G a_ddot_free + kappa + 2 alpha g_dot + alpha^2 g) / (G M^-1 G^T)`,
//!
//!   with `a_ddot_free = M^-1 (p_dot_free - M_dot a_dot)` and the velocity term
//!   `kappa = G_dot a_dot` ([`crate::constraint::GapTerms::rates`]: the gap
//!   depends on theta2 and the tip deflection only). Contact holds
//!   while `mu >= 0`; touch is an impact (plastic by default, restitution e:
//!   `g_dot+ = -e g_dot-`) that changes the momenta by an impulse along `G`.
//! - **compliant**: a spring-damper on the penetration `delta = s (R - |tip|)`:
//!   `F_n = max(0, k delta + c delta_dot)` along the surface normal, while
//!   `delta > 0`. The rigid law is its limit of large k.

use crate::constraint::Surface;
use crate::error::Error;
use crate::linalg::dot;
use crate::model::{Data, Model};

/// Baumgarte rate alpha of the rigid contact's drift control, 1/s.
pub const BAUMGARTE_RATE: f64 = 100.0;

/// How the surface reacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactLaw {
    /// Unilateral rigid constraint with an impact law.
    Rigid {
        /// Coefficient of restitution e in [0, 1) (0: plastic).
        restitution: f64,
    },
    /// Spring-damper on the penetration.
    Compliant {
        /// Normal stiffness k, N/m.
        stiffness: f64,
        /// Normal damping c, N s/m.
        damping: f64,
    },
}

/// What the contact stage computed at one state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce {
    /// Cartesian multiplier mu, N/m (rigid), or `F_n / (2 R)` (compliant).
    pub mu: f64,
    /// Normal force on the tip, N (>= 0 pushes the tip out of the surface).
    pub normal_force: f64,
    /// Rigid contact: the gap g (m^2) at the state, the constraint's drift
    /// (0 for the other laws).
    pub gap: f64,
    /// Rigid contact: the gap's rate g_dot (m^2/s) at the state (0 otherwise).
    pub gap_rate: f64,
}

/// Scratch space of the contact stage, sized from the model.
#[derive(Clone, Debug)]
pub struct ContactWork {
    /// Tip Jacobian, 2 x d.
    pub jt: Vec<f64>,
    /// Gap gradient G, d.
    pub g_a: Vec<f64>,
    /// M^-1 G^T, d.
    pub w: Vec<f64>,
    /// Free momentum rate `p_dot - M_dot a_dot`, d.
    pub acc: Vec<f64>,
    /// Velocity scratch, d.
    pub v: Vec<f64>,
    /// `G M^-1 G^T` of the last [`rigid_multiplier`], m^4/(kg m^2).
    pub gmg: f64,
}

impl ContactWork {
    /// Workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let d = model.dof();
        Self { jt: vec![0.0; 2 * d], g_a: vec![0.0; d], w: vec![0.0; d], acc: vec![0.0; d], v: vec![0.0; d], gmg: 0.0 }
    }
}

/// Rigid contact: adds `G^T mu` to `y_dot`'s momentum rows and returns mu.
///
/// `y_dot` must hold the free dynamics of `y` just computed by
/// [`Model::dynamics_into`] (its factor of M is still in `data`).
#[inline]
pub fn rigid_multiplier(
    model: &Model,
    data: &Data,
    surface: &Surface,
    work: &mut ContactWork,
    y: &[f64],
    y_dot: &mut [f64],
) -> ContactForce {
    let d = model.dof();
    let a = &y[..d];
    let v = data.velocity();
    // The gap depends on theta2 and dE only; sin and cos of theta2 come with the
    // factorisation of M at this `a`.
    let (s2, c2) = data.elbow_sin_cos();
    let gt = surface.gap_terms_trig(model, s2, c2, model.tip_deflection(a));
    gt.gradient_into(model, &mut work.g_a);
    let (g_dot, kappa) = gt.rates(model, surface, v);
    // Free acceleration M^-1 (p_dot - M_dot v), needed only as G a_ddot_free =
    // (M^-1 G^T)^T (p_dot - M_dot v) (M is symmetric): one solve, for w.
    model.mass_matrix_rate_times_factored_into(data, a, v, &mut work.acc);
    for i in 0..d {
        work.acc[i] = y_dot[d + i] - work.acc[i];
    }
    model.solve_elbow_tip_factored(data, gt.g_theta2, gt.g_de, &mut work.w);
    let alpha = BAUMGARTE_RATE;
    work.gmg = dot(&work.g_a, &work.w);
    let mu = -(dot(&work.w, &work.acc) + kappa + 2.0 * alpha * g_dot + alpha * alpha * gt.g) / work.gmg;
    for i in 0..d {
        y_dot[d + i] += mu * work.g_a[i];
    }
    ContactForce { mu, normal_force: 2.0 * surface.radius * mu, gap: gt.g, gap_rate: g_dot }
}

/// Compliant contact: adds the spring-damper force to `y_dot` and returns it.
/// `engaged` says whether the contact is closed (between the events delta = 0).
#[allow(clippy::too_many_arguments)]
pub fn compliant_force(
    model: &Model,
    data: &Data,
    surface: &Surface,
    stiffness: f64,
    damping: f64,
    work: &mut ContactWork,
    y: &[f64],
    y_dot: &mut [f64],
) -> ContactForce {
    let d = model.dof();
    let a = &y[..d];
    let v = data.velocity();
    let [x, yy] = model.tip_jacobian_position_into(a, &mut work.jt);
    let r = x.hypot(yy);
    let s = surface.side.sign();
    let (nx, ny) = (s * x / r, s * yy / r); // unit normal into the free side
    let vx = dot(&work.jt[..d], v);
    let vy = dot(&work.jt[d..], v);
    let delta = s * (surface.radius - r);
    let delta_dot = -(nx * vx + ny * vy);
    let fn_ = (stiffness * delta + damping * delta_dot).max(0.0);
    for i in 0..d {
        y_dot[d + i] += fn_ * (nx * work.jt[i] + ny * work.jt[d + i]);
    }
    ContactForce { mu: fn_ / (2.0 * surface.radius), normal_force: fn_, gap: 0.0, gap_rate: 0.0 }
}

/// Penetration `delta = s (R - |tip|)`, m (> 0 inside the surface's material).
pub fn penetration(model: &Model, surface: &Surface, a: &[f64]) -> f64 {
    -surface.side.sign() * surface.radius_error(model, a)
}

/// Rate of the gap `g_dot = G a_dot` at `y`, m^2/s (the normal speed of the tip is
/// `|g_dot| / (2 R)` on the surface).
pub fn gap_rate(model: &Model, data: &mut Data, surface: &Surface, work: &mut ContactWork, y: &[f64]) -> Result<f64, Error> {
    let d = model.dof();
    let (a, p) = y.split_at(d);
    model.velocity_into(data, a, p, &mut work.v)?;
    surface.gap_gradient_into(model, a, &mut work.g_a);
    Ok(dot(&work.g_a, &work.v))
}

/// Impact at touch: changes the momenta `p` by an impulse along G so that
/// `g_dot+ = -e g_dot-` (plastic for e = 0). `v` receives the new velocity.
/// Returns the impulse (N s per unit of G).
pub fn impact(
    model: &Model,
    data: &mut Data,
    surface: &Surface,
    restitution: f64,
    work: &mut ContactWork,
    y: &mut [f64],
) -> Result<f64, Error> {
    let d = model.dof();
    let (a, p) = y.split_at_mut(d);
    model.velocity_into(data, a, p, &mut work.v)?;
    surface.gap_gradient_into(model, a, &mut work.g_a);
    work.w.copy_from_slice(&work.g_a);
    model.solve_factored(data, &mut work.w);
    let g_dot = dot(&work.g_a, &work.v);
    let impulse = -(1.0 + restitution) * g_dot / dot(&work.g_a, &work.w);
    for i in 0..d {
        p[i] += impulse * work.g_a[i];
    }
    Ok(impulse)
}

/// Projects a state in rigid contact back onto `g = 0` (Newton steps along
/// M^-1 G^T, at fixed velocity) and `g_dot = 0` (the M-orthogonal velocity
/// projection, which is also the plastic impact). Returns the final |g| in m^2.
pub fn project(model: &Model, data: &mut Data, surface: &Surface, work: &mut ContactWork, y: &mut [f64]) -> Result<f64, Error> {
    let d = model.dof();
    {
        let (a, p) = y.split_at(d);
        model.velocity_into(data, a, p, &mut work.v)?;
    }
    let tol = 1e-14 * surface.radius * surface.radius;
    let mut g = surface.gap(model, &y[..d]);
    for _ in 0..8 {
        if g.abs() <= tol {
            break;
        }
        model.factor_mass_matrix(data, &y[..d])?;
        surface.gap_gradient_into(model, &y[..d], &mut work.g_a);
        work.w.copy_from_slice(&work.g_a);
        model.solve_factored(data, &mut work.w);
        let step = -g / dot(&work.g_a, &work.w);
        for i in 0..d {
            y[i] += step * work.w[i];
        }
        g = surface.gap(model, &y[..d]);
    }
    // Momenta of the kept velocity at the new configuration, then the plastic
    // projection of the velocity.
    let v = std::mem::take(&mut work.v);
    {
        let (a, p) = y.split_at_mut(d);
        model.momentum_into(data, a, &v, p)?;
    }
    work.v = v;
    impact(model, data, surface, 0.0, work, y)?;
    Ok(g.abs())
}
