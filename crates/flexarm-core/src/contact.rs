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
//!
//! **Coulomb friction** ([`Friction`], scenario `contact.friction_static`,
//! `friction_kinetic`, `friction_speed`; docs/contact.md has the whole model). The
//! tip force is `f = F_n n + F_t t` (n the unit normal into the free side, t the
//! tangent of [`Surface::frame`]), the generalised force `G^T F_n + T^T F_t` with
//! the tangential row `T = t^T J` (J the tip Jacobian); the slip speed is
//! `v_s = T a_dot`.
//!
//! - rigid, slipping in the direction `sigma = sign(v_s)`: `F_t = -sigma mu_k F_n`,
//!   so the force is `(G - sigma mu_k T)^T mu` and
//!   `mu = -(G a_ddot_free + kappa + 2 alpha g_dot + alpha^2 g) / (G M^-1 (G - sigma mu_k T)^T)`.
//!   A denominator at or below [`PAINLEVE_MARGIN`] `G M^-1 G^T` is the Painlevé
//!   case (no solution or several), which stops the run;
//! - rigid, sticking at the arc length `s0`: a second row `T a_dot = 0`, held by
//!   `T a_ddot + kappa_t + 2 alpha v_s + alpha^2 (s - s0) = 0` (kappa_t the
//!   velocity-product part of `v_s_dot`), and the 2 x 2 system
//!   `[G; T] M^-1 [G; T]^T [mu_n; mu_t] = -[b_n; b_t]`; `F_t = mu_t`;
//! - compliant: `F_t = -mu_k F_n v_s / sqrt(v_s^2 + v_reg^2)`.

use crate::constraint::{CentredCircle, Gap, Surface};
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

/// Coulomb friction of the surface (zero: frictionless).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Friction {
    /// Static coefficient mu_s (>= 0): a sticking tip slips once |F_t| would exceed
    /// mu_s F_n.
    pub static_coefficient: f64,
    /// Kinetic coefficient mu_k (>= 0): a slipping tip feels mu_k F_n against its
    /// slip speed.
    pub kinetic_coefficient: f64,
    /// Regularisation speed v_reg of the compliant law, m/s (> 0): below about
    /// this slip speed the friction force falls linearly to zero.
    pub regularisation_speed: f64,
}

impl Friction {
    /// No friction.
    pub const NONE: Friction = Friction { static_coefficient: 0.0, kinetic_coefficient: 0.0, regularisation_speed: 1e-3 };

    /// True when either coefficient is positive: the friction code runs only then.
    #[inline]
    pub fn is_on(&self) -> bool {
        self.static_coefficient > 0.0 || self.kinetic_coefficient > 0.0
    }

    /// Checks the values: finite coefficients >= 0 and a finite speed > 0.
    pub fn check(&self) -> Result<(), Error> {
        for (name, v) in [("static_coefficient", self.static_coefficient), ("kinetic_coefficient", self.kinetic_coefficient)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidArgument(format!("friction {name} must be finite and >= 0, got {v}")));
            }
        }
        let v = self.regularisation_speed;
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::InvalidArgument(format!("friction regularisation_speed must be finite and > 0 m/s, got {v}")));
        }
        Ok(())
    }
}

impl Default for Friction {
    fn default() -> Self {
        Friction::NONE
    }
}

/// The tangential state of a rigid contact with friction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tangential {
    /// Slipping with the slip speed's sign `direction` (+1 along the tangent, -1
    /// against it; 0: frictionless or not in contact).
    Slip {
        /// sigma = sign(v_s): -1, 0 or +1.
        direction: f64,
    },
    /// Sticking: the tip held at the arc length `anchor` (m, [`Surface::arc_length`]).
    Stick {
        /// Arc length of the stick point, m.
        anchor: f64,
    },
}

impl Default for Tangential {
    fn default() -> Self {
        Tangential::Slip { direction: 0.0 }
    }
}

/// Slip with friction is refused (the Painlevé case) when its denominator
/// `G M^-1 (G - sigma mu_k T)^T` is at or below this fraction of the frictionless
/// `G M^-1 G^T`: the normal force would be amplified a thousandfold or more by the
/// friction, or have no or two solutions.
pub const PAINLEVE_MARGIN: f64 = 1e-3;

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
    /// Rigid contact: the gap g (m) at the state, the constraint's drift;
    /// compliant contact: the gap, -penetration (0 off the surface).
    pub gap: f64,
    /// The gap's rate g_dot (m/s) at the state, in contact (0 off the surface):
    /// the power of the normal force is `normal_force * gap_rate`.
    pub gap_rate: f64,
    /// Rigid slip with friction: `G M^-1 (G - sigma mu_k T)^T / (G M^-1 G^T)`, the
    /// factor friction puts on the normal force's denominator (1 without friction;
    /// at or below [`PAINLEVE_MARGIN`] the Painlevé case). 1 in the other modes.
    pub slip_denominator_ratio: f64,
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
    /// Tangential row T = t^T J, d (friction only).
    pub t_a: Vec<f64>,
    /// M^-1 T^T, d (friction only).
    pub w_t: Vec<f64>,
    /// `G M^-1 G^T` of the last [`rigid_multiplier`], 1/kg.
    pub gmg: f64,
}

impl ContactWork {
    /// Workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let d = model.dof();
        Self {
            jt: vec![0.0; 2 * d],
            g_a: vec![0.0; d],
            w: vec![0.0; d],
            acc: vec![0.0; d],
            v: vec![0.0; d],
            t_a: vec![0.0; d],
            w_t: vec![0.0; d],
            gmg: 0.0,
        }
    }
}

/// The circle about joint 1's gap terms and `M^-1 G^T` into `work` with the tip's
/// axial shortening (`arm.link2.axial_shortening`): the gap depends on theta2, dE
/// and u_l.
#[cold]
#[inline(never)]
fn centred_gap_with_shortening(model: &Model, data: &Data, c: &CentredCircle, work: &mut ContactWork, a: &[f64], v: &[f64]) -> Gap {
    let (s2, c2) = data.elbow_sin_cos();
    let gt = c.gap_terms_trig(model, s2, c2, model.tip_deflection(a), model.tip_shortening(a));
    let gap = gt.gap_into(model, c, a, v, &mut work.g_a);
    model.solve_elbow_tip_factored(data, a, gt.g_theta2, gt.g_de, gt.g_ul(c), &mut work.w);
    gap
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
        // The key tested once: without it the paper case's path as before the key
        // (no u_l computed, passed or tested again; docs/performance.md).
        Some(c) if !model.has_axial_shortening() => {
            // The gap depends on theta2 and dE only; sin and cos of theta2 come
            // with the factorisation of M at this `a`, and M^-1 G^T has a
            // two-column solve.
            let (s2, c2) = data.elbow_sin_cos();
            let gt = c.gap_terms_at_length(model, s2, c2, model.tip_deflection(a), model.params.link2.length);
            let gap = gt.gap_into_without_shortening(model, &c, v, &mut work.g_a);
            model.solve_elbow_tip_factored(data, a, gt.g_theta2, gt.g_de, 0.0, &mut work.w);
            gap
        }
        Some(c) => centred_gap_with_shortening(model, data, &c, work, a, v),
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
        slip_denominator_ratio: 1.0,
    }
}

/// The gap and the tangential terms at one state, by the tip Jacobian (all shapes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TangentTerms {
    /// The gap, its rate, its velocity-product acceleration and the slip speed,
    /// as [`Surface::gap_terms_general_into`] computes them.
    pub gap: Gap,
    /// The velocity-product part of the slip acceleration, m/s^2:
    /// `v_s_dot = T a_ddot + kappa_t`, `kappa_t = t . (J_dot a_dot) + t_dot . v_tip`
    /// with `t_dot . v_tip = -v_n v_s / |x - c|` on a circle (0 on a line).
    pub kappa_t: f64,
    /// Arc length of the tip's foot, m ([`Surface::arc_length`]).
    pub arc_length: f64,
}

/// The gap terms, G into `g_a` (length d), the tangential row `T = t^T J` into
/// `t_a` (length d) and the tip Jacobian into `jac` (2 x d) at `(a, v)`: the
/// general path of [`Surface::gap_terms_general_into`] (equal to it to rounding)
/// with the tangent's terms. Allocates nothing.
pub fn tangent_terms_into(
    model: &Model,
    surface: &Surface,
    a: &[f64],
    v: &[f64],
    jac: &mut [f64],
    g_a: &mut [f64],
    t_a: &mut [f64],
) -> TangentTerms {
    let d = model.dof();
    let (tip, bias) = model.tip_terms_into(a, v, jac);
    let (phi, n) = surface.outward_distance(tip);
    let s = surface.side.sign();
    // The tangent: the outward normal turned by +90 degrees.
    let t = [-n[1], n[0]];
    let mut vt = [0.0; 2];
    for i in 0..d {
        let (jx, jy) = (jac[i], jac[d + i]);
        g_a[i] = s * (n[0] * jx + n[1] * jy);
        t_a[i] = t[0] * jx + t[1] * jy;
        vt[0] += jx * v[i];
        vt[1] += jy * v[i];
    }
    let vn = n[0] * vt[0] + n[1] * vt[1];
    let vs = t[0] * vt[0] + t[1] * vt[1];
    // Curvature terms: n_dot = t v_s / rho and t_dot = -n v_s / rho, rho the radius
    // of the level set through the tip (|x - c| on a circle; zero terms on a line).
    let (hess_n, hess_t) = surface.curvature_terms(tip, phi, vn, vs);
    TangentTerms {
        gap: Gap { g: s * phi, g_dot: s * vn, kappa: s * (hess_n + n[0] * bias[0] + n[1] * bias[1]), tangent_speed: vs },
        kappa_t: t[0] * bias[0] + t[1] * bias[1] + hess_t,
        arc_length: surface.arc_length(tip),
    }
}

/// Rigid contact with Coulomb friction in the tangential state `state`: adds the
/// contact force to `y_dot`'s momentum rows and returns it (see the module
/// documentation for the equations).
///
/// Slip with `direction` sigma: the force `(G - sigma mu_k T)^T mu`, mu from the
/// Baumgarte condition on the gap; `slip_denominator_ratio` reports how close it
/// is to the Painlevé case (the caller decides). Stick: `G^T mu_n + T^T mu_t` from
/// the 2 x 2 system; a singular system (G and T dependent: the arm singular)
/// gives non-finite multipliers. `y_dot` must hold the free dynamics of `y` with
/// M factored in `data`, as for [`rigid_multiplier`]. Allocates nothing.
#[allow(clippy::too_many_arguments)]
pub fn rigid_friction_multiplier(
    model: &Model,
    data: &Data,
    surface: &Surface,
    friction: &Friction,
    state: Tangential,
    work: &mut ContactWork,
    y: &[f64],
    y_dot: &mut [f64],
) -> ContactForce {
    let d = model.dof();
    let a = &y[..d];
    let v = data.velocity();
    let tt = tangent_terms_into(model, surface, a, v, &mut work.jt, &mut work.g_a, &mut work.t_a);
    let gap = tt.gap;
    work.w.copy_from_slice(&work.g_a);
    model.solve_factored(data, &mut work.w);
    // Free momentum rate p_dot - M_dot v; G a_ddot_free = (M^-1 G^T) . it.
    model.mass_matrix_rate_times_factored_into(data, a, v, &mut work.acc);
    for i in 0..d {
        work.acc[i] = y_dot[d + i] - work.acc[i];
    }
    let alpha = BAUMGARTE_RATE;
    let gmg = dot(&work.g_a, &work.w);
    work.gmg = gmg;
    // G M^-1 T^T = T M^-1 G^T (M symmetric).
    let gmt = dot(&work.t_a, &work.w);
    let b_n = dot(&work.w, &work.acc) + gap.kappa + 2.0 * alpha * gap.g_dot + alpha * alpha * gap.g;
    let (mu_n, mu_t, ratio) = match state {
        Tangential::Slip { direction } => {
            // Tangential force per newton of normal force.
            let ft = -direction * friction.kinetic_coefficient;
            let den = gmg + ft * gmt;
            let mu = -b_n / den;
            (mu, ft * mu, den / gmg)
        }
        Tangential::Stick { anchor } => {
            work.w_t.copy_from_slice(&work.t_a);
            model.solve_factored(data, &mut work.w_t);
            let tmt = dot(&work.t_a, &work.w_t);
            let drift = surface.arc_difference(tt.arc_length, anchor);
            let b_t = dot(&work.w_t, &work.acc) + tt.kappa_t + 2.0 * alpha * gap.tangent_speed + alpha * alpha * drift;
            // [gmg gmt; gmt tmt] [mu_n; mu_t] = -[b_n; b_t] (symmetric positive
            // definite unless G and T are dependent).
            let det = gmg * tmt - gmt * gmt;
            if !(det > 1e-12 * gmg * tmt) {
                (f64::NAN, f64::NAN, 1.0)
            } else {
                ((gmt * b_t - tmt * b_n) / det, (gmt * b_n - gmg * b_t) / det, 1.0)
            }
        }
    };
    for i in 0..d {
        y_dot[d + i] += mu_n * work.g_a[i] + mu_t * work.t_a[i];
    }
    ContactForce {
        mu: mu_n,
        normal_force: mu_n,
        tangential_force: mu_t,
        slip_speed: gap.tangent_speed,
        gap: gap.g,
        gap_rate: gap.g_dot,
        slip_denominator_ratio: ratio,
    }
}

/// Compliant contact: adds the spring-damper force and, with kinetic friction,
/// the regularised Coulomb force `F_t = -mu_k F_n v_s / sqrt(v_s^2 + v_reg^2)`
/// along T to `y_dot` and returns them.
#[allow(clippy::too_many_arguments)]
pub fn compliant_force(
    model: &Model,
    data: &Data,
    surface: &Surface,
    stiffness: f64,
    damping: f64,
    friction: &Friction,
    work: &mut ContactWork,
    y: &[f64],
    y_dot: &mut [f64],
) -> ContactForce {
    let d = model.dof();
    let a = &y[..d];
    let v = data.velocity();
    if friction.kinetic_coefficient > 0.0 {
        let tt = tangent_terms_into(model, surface, a, v, &mut work.jt, &mut work.g_a, &mut work.t_a);
        let gap = tt.gap;
        let fn_ = (-stiffness * gap.g - damping * gap.g_dot).max(0.0);
        let vs = gap.tangent_speed;
        let ft = -friction.kinetic_coefficient * fn_ * vs / vs.hypot(friction.regularisation_speed);
        for i in 0..d {
            y_dot[d + i] += fn_ * work.g_a[i] + ft * work.t_a[i];
        }
        return ContactForce {
            mu: fn_,
            normal_force: fn_,
            tangential_force: ft,
            slip_speed: vs,
            gap: gap.g,
            gap_rate: gap.g_dot,
            slip_denominator_ratio: 1.0,
        };
    }
    let gap = surface.gap_terms_into(model, a, v, &mut work.jt, &mut work.g_a);
    let fn_ = (-stiffness * gap.g - damping * gap.g_dot).max(0.0);
    for i in 0..d {
        y_dot[d + i] += fn_ * work.g_a[i];
    }
    ContactForce {
        mu: fn_,
        normal_force: fn_,
        tangential_force: 0.0,
        slip_speed: gap.tangent_speed,
        gap: gap.g,
        gap_rate: gap.g_dot,
        slip_denominator_ratio: 1.0,
    }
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

/// The impulse that stops the tip on the surface: changes the momenta `p` by
/// `G^T i_n + T^T i_t` so that both `G a_dot` and `T a_dot` vanish (the
/// M-orthogonal projection of the velocity onto the stick constraint; plastic in
/// both directions). Returns `(i_n, i_t)` (N s); non-finite for a singular `[G; T]`.
pub fn stick_impact(model: &Model, data: &mut Data, surface: &Surface, work: &mut ContactWork, y: &mut [f64]) -> Result<(f64, f64), Error> {
    let d = model.dof();
    let (a, p) = y.split_at_mut(d);
    model.velocity_into(data, a, p, &mut work.v)?;
    let tt = tangent_terms_into(model, surface, a, &work.v, &mut work.jt, &mut work.g_a, &mut work.t_a);
    work.w.copy_from_slice(&work.g_a);
    model.solve_factored(data, &mut work.w);
    work.w_t.copy_from_slice(&work.t_a);
    model.solve_factored(data, &mut work.w_t);
    let (gmg, gmt, tmt) = (dot(&work.g_a, &work.w), dot(&work.t_a, &work.w), dot(&work.t_a, &work.w_t));
    let (bn, bt) = (tt.gap.g_dot, tt.gap.tangent_speed);
    let det = gmg * tmt - gmt * gmt;
    let i_n = (gmt * bt - tmt * bn) / det;
    let i_t = (gmt * bn - gmg * bt) / det;
    for i in 0..d {
        p[i] += i_n * work.g_a[i] + i_t * work.t_a[i];
    }
    Ok((i_n, i_t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraint::{Shape, Side};
    use crate::model::ArmParams;

    fn surfaces() -> [Surface; 3] {
        [
            Surface { shape: Shape::Line { point: [0.7, 0.0], normal: [-1.0, 0.0] }, side: Side::Outside },
            Surface { shape: Shape::Circle { center: [0.2, 0.3], radius: 0.4 }, side: Side::Inside },
            Surface { shape: Shape::Circle { center: [-0.1, 0.05], radius: 0.6 }, side: Side::Outside },
        ]
    }

    /// The tangential terms' gap equals the general path's, T is t^T J, and the
    /// slip acceleration's velocity part kappa_t is the derivative of T(a) v
    /// along v (a_ddot = 0), by central differences.
    #[test]
    fn tangent_terms_match_the_gap_and_finite_differences() {
        let model = Model::new(ArmParams::choi1998(2)).unwrap();
        let d = model.dof();
        let a = [0.4, 1.1, 2e-3, -4e-4];
        let v = [0.7, -1.3, 0.05, -0.02];
        let (mut jac, mut g_a, mut t_a) = (vec![0.0; 2 * d], vec![0.0; d], vec![0.0; d]);
        let (mut jac2, mut g_b) = (vec![0.0; 2 * d], vec![0.0; d]);
        for s in surfaces() {
            let tt = tangent_terms_into(&model, &s, &a, &v, &mut jac, &mut g_a, &mut t_a);
            let gap = s.gap_terms_general_into(&model, &a, &v, &mut jac2, &mut g_b);
            for (x, y) in [(tt.gap.g, gap.g), (tt.gap.g_dot, gap.g_dot), (tt.gap.kappa, gap.kappa), (tt.gap.tangent_speed, gap.tangent_speed)] {
                assert!((x - y).abs() <= 1e-14 * (1.0 + y.abs()), "{x} vs {y}");
            }
            for i in 0..d {
                assert!((g_a[i] - g_b[i]).abs() <= 1e-15);
            }
            let vs = |a: &[f64]| {
                let (mut j, mut g, mut t) = (vec![0.0; 2 * d], vec![0.0; d], vec![0.0; d]);
                tangent_terms_into(&model, &s, a, &v, &mut j, &mut g, &mut t).gap.tangent_speed
            };
            let h = 1e-6;
            let ap: Vec<f64> = a.iter().zip(&v).map(|(x, y)| x + h * y).collect();
            let am: Vec<f64> = a.iter().zip(&v).map(|(x, y)| x - h * y).collect();
            let fd = (vs(&ap) - vs(&am)) / (2.0 * h);
            assert!((tt.kappa_t - fd).abs() < 1e-7 * (1.0 + fd.abs()), "{}: kappa_t {} vs {fd}", s.describe(), tt.kappa_t);
            // T a_dot is the slip speed.
            assert!((dot(&t_a, &v) - tt.gap.tangent_speed).abs() < 1e-15);
        }
    }
}
