//! Stage `contact`: the force the surface puts on the tip.
//!
//! Two laws (scenario `[contact]`), on every shape of [`Surface`]:
//!
//! - **rigid**: a one-sided holonomic constraint `g(a) >= 0` on the gap, the
//!   tip's signed distance from the surface ([`Surface::gap`], m). While in
//!   contact, the multiplier `mu` (the normal force, N) of the generalised force
//!   `G^T mu`, `G = dg/da`, is the one that makes the gap's acceleration obey
//!   `g_ddot + 2 alpha g_dot + alpha^2 g = 0` (Baumgarte, index reduction with drift
//!   control; the simulator also projects the state back onto `g = g_dot = 0` at a
//!   control period's start where the drift exceeds
//!   [`crate::sim::PROJECTION_TOLERANCE`]):
//!
//!   `mu = -(G a_ddot_free + kappa + 2 alpha g_dot + alpha^2 g) / (G M^-1 G^T)`,
//!
//!   with `a_ddot_free = M^-1 (p_dot_free - M_dot a_dot)` and the velocity term
//!   `kappa = G_dot a_dot` ([`Surface::gap_terms_into`]; on the circle about joint
//!   1 by the fast path of [`crate::constraint::GapTerms`]). Contact holds while
//!   `mu >= 0`; touch is an impact (plastic by default, restitution e:
//!   `g_dot+ = -e g_dot-`) that changes the momenta by an impulse along `G`.
//! - **compliant**: a spring-damper on the penetration `delta = -g`:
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
    /// The multiplier of the gap: the normal force, N.
    pub mu: f64,
    /// Normal force on the tip, N (>= 0 pushes the tip out of the surface).
    pub normal_force: f64,
    /// Tangential (friction) force on the tip along the surface's tangent, N.
    pub tangential_force: f64,
    /// The tip's speed along the surface's tangent, m/s (the slip speed in contact).
    pub slip_speed: f64,
    /// Rigid contact: the gap g (m) at the state, the constraint's drift (0 for
    /// the other laws).
    pub gap: f64,
    /// Rigid contact: the gap's rate g_dot (m/s) at the state (0 otherwise).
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
    /// `G M^-1 G^T` of the last [`rigid_multiplier`], 1/kg.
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
    let gap = match surface.centred() {
        Some(c) => {
            // The gap depends on theta2 and dE only; sin and cos of theta2 come
            // with the factorisation of M at this `a`, and M^-1 G^T has a
            // two-column solve.
            let (s2, c2) = data.elbow_sin_cos();
            let gt = c.gap_terms_trig(model, s2, c2, model.tip_deflection(a));
            let gap = gt.gap_into(model, &c, v, &mut work.g_a);
            model.solve_elbow_tip_factored(data, gt.g_theta2, gt.g_de, &mut work.w);
            gap
        }
        None => {
            let gap = surface.gap_terms_general_into(model, a, v, &mut work.jt, &mut work.g_a);
            work.w.copy_from_slice(&work.g_a);
            model.solve_factored(data, &mut work.w);
            gap
        }
    };
    // Free acceleration M^-1 (p_dot - M_dot v), needed only as G a_ddot_free =
    // (M^-1 G^T)^T (p_dot - M_dot v) (M is symmetric).
    model.mass_matrix_rate_times_factored_into(data, a, v, &mut work.acc);
    for i in 0..d {
        work.acc[i] = y_dot[d + i] - work.acc[i];
    }
    let alpha = BAUMGARTE_RATE;
    work.gmg = dot(&work.g_a, &work.w);
    let mu = -(dot(&work.w, &work.acc) + gap.kappa + 2.0 * alpha * gap.g_dot + alpha * alpha * gap.g) / work.gmg;
    for i in 0..d {
        y_dot[d + i] += mu * work.g_a[i];
    }
    ContactForce {
        mu,
        normal_force: mu,
        tangential_force: 0.0,
        slip_speed: gap.tangent_speed,
        gap: gap.g,
        gap_rate: gap.g_dot,
    }
}

/// Compliant contact: adds the spring-damper force to `y_dot` and returns it.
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
    let gap = surface.gap_terms_into(model, a, v, &mut work.jt, &mut work.g_a);
    let fn_ = (-stiffness * gap.g - damping * gap.g_dot).max(0.0);
    for i in 0..d {
        y_dot[d + i] += fn_ * work.g_a[i];
    }
    ContactForce { mu: fn_, normal_force: fn_, tangential_force: 0.0, slip_speed: gap.tangent_speed, gap: 0.0, gap_rate: 0.0 }
}

/// Penetration `delta = -g`, m (> 0 inside the surface's material).
pub fn penetration(model: &Model, surface: &Surface, a: &[f64]) -> f64 {
    -surface.gap(model, a)
}

/// Rate of the gap `g_dot = G a_dot` at `y`, m/s (the tip's normal speed).
pub fn gap_rate(model: &Model, data: &mut Data, surface: &Surface, work: &mut ContactWork, y: &[f64]) -> Result<f64, Error> {
    let d = model.dof();
    let (a, p) = y.split_at(d);
    model.velocity_into(data, a, p, &mut work.v)?;
    surface.gap_gradient_into(model, a, &mut work.jt, &mut work.g_a);
    Ok(dot(&work.g_a, &work.v))
}

/// Impact at touch: changes the momenta `p` by an impulse along G so that
/// `g_dot+ = -e g_dot-` (plastic for e = 0). `work.v` receives the velocity before
/// the impact. Returns the impulse (N s).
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
    surface.gap_gradient_into(model, a, &mut work.jt, &mut work.g_a);
    work.w.copy_from_slice(&work.g_a);
    model.solve_factored(data, &mut work.w);
    let g_dot = dot(&work.g_a, &work.v);
    let impulse = -(1.0 + restitution) * g_dot / dot(&work.g_a, &work.w);
    for i in 0..d {
        p[i] += impulse * work.g_a[i];
    }
    Ok(impulse)
}

/// |g| (m) below which [`project`] stops its Newton steps.
const PROJECTION_GAP_TOL: f64 = 1e-14;

/// Projects a state in rigid contact back onto `g = 0` (Newton steps along
/// M^-1 G^T, at fixed velocity) and `g_dot = 0` (the M-orthogonal velocity
/// projection, which is also the plastic impact). Returns the final |g| in m.
pub fn project(model: &Model, data: &mut Data, surface: &Surface, work: &mut ContactWork, y: &mut [f64]) -> Result<f64, Error> {
    let d = model.dof();
    {
        let (a, p) = y.split_at(d);
        model.velocity_into(data, a, p, &mut work.v)?;
    }
    let mut g = surface.gap(model, &y[..d]);
    for _ in 0..8 {
        if g.abs() <= PROJECTION_GAP_TOL {
            break;
        }
        model.factor_mass_matrix(data, &y[..d])?;
        surface.gap_gradient_into(model, &y[..d], &mut work.jt, &mut work.g_a);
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
