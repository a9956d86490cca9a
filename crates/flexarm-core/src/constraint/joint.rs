//! The paper's surface, the circle about joint 1 (eq. 11): its fast gap path and the
//! joint constraint Phi1 of eq. 13-15 on one elbow branch.

use super::{Gap, Side};
use crate::error::Error;
use crate::model::Model;

/// The circle about joint 1 (the paper's surface, eq. 11), whose gap depends on
/// the elbow angle and the tip deflection only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CentredCircle {
    /// Radius R, m.
    pub radius: f64,
    /// The free side.
    pub side: Side,
}

/// The gap of a circle about joint 1 and its first derivatives at one
/// configuration. The tip's distance from joint 1 does not depend on theta1, so
/// everything follows from the elbow angle, the tip deflection dE and the tip's
/// axial shortening u_l ([`Model::tip_shortening`], 0 without
/// `arm.link2.axial_shortening`): in link 1's frame the tip is at `r = [l1 + L cos
/// theta2 - dE sin theta2, L sin theta2 + dE cos theta2]`, `L = l2 + u_l` (the
/// base-frame tip of [`Model::tip_position`] rotated by -theta1), one `sin_cos`
/// instead of two and no tip Jacobian.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GapTerms {
    /// `g = s (|r| - R)`, m.
    pub g: f64,
    /// `dg/dtheta2 = -s l1 r_y / |r|`, m/rad (`dg/dtheta1 = 0`).
    pub g_theta2: f64,
    /// `dg/d dE = s (dE - l1 sin theta2) / |r|`; `dg/dq_j = dg/d dE phi_j(l2) +
    /// dg/d u_l du_l/dq_j` ([`GapTerms::g_ul`]; `du_l/dq = -S_l q`, zero without
    /// the shortening).
    pub g_de: f64,
    /// The tip in link 1's frame, m.
    pub r: [f64; 2],
    /// `|r|`, m.
    pub rho: f64,
    /// sin theta2.
    pub s2: f64,
    /// cos theta2.
    pub c2: f64,
}

impl CentredCircle {
    /// [`GapTerms`] from the sine and cosine of theta2, the tip deflection `de` and
    /// the tip's axial shortening `ul` (m; [`Model::tip_shortening`], 0 without
    /// `arm.link2.axial_shortening`).
    // Always inlined: the key's test and its out-of-line branch made LLVM keep
    // this out of line, a call per evaluation on the paper case's path.
    #[inline(always)]
    pub fn gap_terms_trig(&self, model: &Model, s2: f64, c2: f64, de: f64, ul: f64) -> GapTerms {
        self.gap_terms_at_length(model, s2, c2, de, model.params.link2.length + ul)
    }

    /// [`CentredCircle::gap_terms_trig`] for the tip at `(l, de)` in link 2's frame,
    /// `l` its distance along link 2's axis ([`Model::tip_axis_length`]: exactly
    /// `l2` without the axial shortening, so that the paths without the key do the
    /// paper case's arithmetic as before it, with no u_l added, passed or tested;
    /// docs/performance.md).
    #[inline(always)]
    pub(crate) fn gap_terms_at_length(&self, model: &Model, s2: f64, c2: f64, de: f64, l2: f64) -> GapTerms {
        let l1 = model.params.link1.length;
        let s = self.side.sign();
        let rx = l1 + l2 * c2 - de * s2;
        let ry = l2 * s2 + de * c2;
        // sqrt of the sum, not hypot: |r| is of order l1 + l2, far from overflow, and
        // hypot is several times slower on this hot path.
        let rho = (rx * rx + ry * ry).sqrt();
        let inv = s / rho;
        GapTerms { g: s * (rho - self.radius), g_theta2: -l1 * ry * inv, g_de: (de - l1 * s2) * inv, r: [rx, ry], rho, s2, c2 }
    }

    /// [`GapTerms`] at `a`.
    // Inlined as before flexible link 1 (its tip deflection's offset tipped LLVM's
    // choice): about 100 instructions a call on the per-sample path (docs/performance.md).
    #[inline(always)]
    pub fn gap_terms(&self, model: &Model, a: &[f64]) -> GapTerms {
        let (s2, c2) = a[1].sin_cos();
        self.gap_terms_at_length(model, s2, c2, model.tip_deflection(a), model.tip_axis_length(a))
    }

    /// Gap `g = s (|tip| - R)`, m: >= 0 on the free side.
    pub fn gap(&self, model: &Model, a: &[f64]) -> f64 {
        self.gap_terms(model, a).g
    }

    /// Radius error `|tip| - R`, m.
    pub fn radius_error(&self, model: &Model, a: &[f64]) -> f64 {
        self.gap_terms(model, a).rho - self.radius
    }

    /// Gap gradient `G = dg/da` (length d) into `out`; returns the gap terms.
    pub fn gap_gradient_into(&self, model: &Model, a: &[f64], out: &mut [f64]) -> GapTerms {
        let t = self.gap_terms(model, a);
        t.gradient_into(model, self, a, out);
        t
    }

    /// `dg/dtheta2 = -s l1 (l2 sin theta2 + dE cos theta2) / |tip|`, m/rad: how the
    /// gap changes with the elbow. Zero at the singular (straight or folded) elbow.
    pub fn gap_elbow_derivative(&self, model: &Model, a: &[f64]) -> f64 {
        let (s2, c2) = a[1].sin_cos();
        self.gap_elbow_derivative_trig(model, a, s2, c2)
    }

    /// [`CentredCircle::gap_elbow_derivative`] with `(sin theta2, cos theta2)` given.
    pub fn gap_elbow_derivative_trig(&self, model: &Model, a: &[f64], s2: f64, c2: f64) -> f64 {
        self.gap_terms_at_length(model, s2, c2, model.tip_deflection(a), model.tip_axis_length(a)).g_theta2
    }

    /// The joint-form multiplier `lambda1` (N m) equivalent to the Cartesian one
    /// `mu` (the normal force, N) at `a` on the surface: `lambda1 = |dg/dtheta2| mu`.
    pub fn joint_multiplier(&self, model: &Model, a: &[f64], mu: f64) -> f64 {
        self.gap_elbow_derivative(model, a).abs() * mu
    }

    /// The joint torque on theta2 that balances the normal force `mu` (N) at rest
    /// on the surface (N m): `-dg/dtheta2 mu`. Positive `mu` presses.
    pub fn pressing_torque(&self, model: &Model, a: &[f64], mu: f64) -> f64 {
        -self.gap_elbow_derivative(model, a) * mu
    }
}

impl GapTerms {
    /// `dg/d u_l = s (L + l1 cos theta2) / |r| = s (r . e12) / |r|` (e12 link 2's
    /// axis in link 1's frame), m/m: computed on demand from the stored terms, so
    /// that the paths without the shortening carry nothing more than before it.
    #[inline]
    pub fn g_ul(&self, surface: &CentredCircle) -> f64 {
        surface.side.sign() * (self.r[0] * self.c2 + self.r[1] * self.s2) / self.rho
    }

    /// `G = dg/da = [0, g_theta2, g_de phi(l2) + g_ul du_l/dq]` (length d) into
    /// `out`, at the `a` these terms are of.
    #[inline]
    pub fn gradient_into(&self, model: &Model, surface: &CentredCircle, a: &[f64], out: &mut [f64]) {
        out[0] = 0.0;
        out[1] = self.g_theta2;
        for (o, t) in out[2..].iter_mut().zip(&model.beam.tip) {
            *o = self.g_de * t;
        }
        if model.has_axial_shortening() {
            // By value: the terms stay in registers on the path without the key.
            Self::add_shortening_gradient(*self, model, surface, a, out);
        }
    }

    /// `+ g_ul du_l/dq` on the modes (the shortening's part of G).
    #[cold]
    #[inline(never)]
    fn add_shortening_gradient(self, model: &Model, surface: &CentredCircle, a: &[f64], out: &mut [f64]) {
        let n = model.link2_modes();
        let mut du = [0.0; crate::beam::MAX_MODES];
        model.tip_shortening_gradient_into(a, &mut du[..n]);
        let g_ul = self.g_ul(surface);
        for (o, du) in out[2..2 + n].iter_mut().zip(&du[..n]) {
            *o += g_ul * du;
        }
    }

    /// The gap's rate `g_dot = G a_dot` and its velocity-product acceleration
    /// `kappa = a_dot^T (d^2 g / da^2) a_dot` (so that `g_ddot = G a_ddot + kappa`)
    /// at `(a, v)` (length d), m/s and m/s^2. With `U = |r|^2`, `w2 =
    /// theta2_dot` and `e = dE_dot`: `U_ddot = -2 l1 (r_x - l1) w2^2 - 4 l1 cos
    /// theta2 w2 e + 2 e^2` at zero accelerations, and `rho_ddot = (U_ddot / 2 -
    /// rho_dot^2) / rho`; with the shortening, `U_ddot / 2 = r . r_ddot + |r_dot|^2`
    /// with the tip's axial rate `u_l_dot = -(S_l q).q_dot` and acceleration
    /// `-q_dot^T S_l q_dot` in link 2's frame.
    #[inline(always)]
    pub fn rates(&self, model: &Model, surface: &CentredCircle, a: &[f64], v: &[f64]) -> (f64, f64) {
        if model.has_axial_shortening() {
            let (g_dot, kappa, _) = Self::shortening_rates(*self, model, surface, a, v);
            return (g_dot, kappa);
        }
        self.rates_without_shortening(model, surface, v)
    }

    #[inline(always)]
    fn rates_without_shortening(&self, model: &Model, surface: &CentredCircle, v: &[f64]) -> (f64, f64) {
        let l1 = model.params.link1.length;
        let s = surface.side.sign();
        let w2 = v[1];
        let e = model.tip_deflection(v);
        let g_dot = self.g_theta2 * w2 + self.g_de * e;
        let u_ddot = -2.0 * l1 * (self.r[0] - l1) * w2 * w2 - 4.0 * l1 * self.c2 * w2 * e + 2.0 * e * e;
        // rho_dot = s g_dot (s = +-1).
        let kappa = s * (0.5 * u_ddot - g_dot * g_dot) / self.rho;
        (g_dot, kappa)
    }

    /// `(g_dot, kappa, r_dot)` with the tip's axial shortening (r_dot: the tip's
    /// velocity in link 1's frame relative to it, m/s).
    #[cold]
    #[inline(never)]
    fn shortening_rates(self, model: &Model, surface: &CentredCircle, a: &[f64], v: &[f64]) -> (f64, f64, [f64; 2]) {
        let n = model.link2_modes();
        let n1 = model.link1_modes();
        let l1 = model.params.link1.length;
        let s = surface.side.sign();
        let (w2, e) = (v[1], model.tip_deflection(v));
        let (q, vq) = (&a[2 + n1..2 + n1 + n], &v[2 + n1..2 + n1 + n]);
        let mut du = [0.0; crate::beam::MAX_MODES];
        model.tip_shortening_gradient_into(a, &mut du[..n]);
        let ld = crate::linalg::dot(&du[..n], vq);
        let ldd = -crate::beam::quadratic_form(&model.beam.s_l, vq);
        let ll = model.params.link2.length + model.tip_shortening(a);
        let de = model.beam.tip_deflection(q);
        let g_dot = self.g_theta2 * w2 + self.g_de * e + self.g_ul(surface) * ld;
        // In link 2's frame (rotated by theta2 from link 1's): rho = (L, dE),
        // rho_dot = (ld, e); r_dot = Rot(theta2) (rho_dot + w2 z x rho), r_ddot =
        // Rot(theta2) (rho_ddot + 2 w2 z x rho_dot - w2^2 rho).
        let (zx, zy) = (ldd - 2.0 * w2 * e - w2 * w2 * ll, 2.0 * w2 * ld - w2 * w2 * de);
        let r_rdd = l1 * (self.c2 * zx - self.s2 * zy) + ll * zx + de * zy;
        let (px, py) = (ld - w2 * de, e + w2 * ll);
        let half_u_ddot = r_rdd + px * px + py * py;
        let kappa = s * (half_u_ddot - g_dot * g_dot) / self.rho;
        (g_dot, kappa, [self.c2 * px - self.s2 * py, self.s2 * px + self.c2 * py])
    }

    /// The [`Gap`] of these terms at `(a, v)`, with `G` into `g_a`: the fast path of
    /// [`Surface::gap_terms_into`](super::Surface::gap_terms_into).
    // Always inlined: the key's test and its out-of-line branch made LLVM keep
    // this out of line, a call per evaluation on the paper case's path.
    #[inline(always)]
    pub fn gap_into(&self, model: &Model, surface: &CentredCircle, a: &[f64], v: &[f64], g_a: &mut [f64]) -> Gap {
        if model.has_axial_shortening() {
            // By value: the terms stay in registers on the path without the key.
            return Self::shortening_gap_into(*self, model, surface, a, v, g_a);
        }
        self.gap_into_without_shortening(model, surface, v, g_a)
    }

    /// [`GapTerms::gap_into`] without the axial shortening, for the paths that have
    /// tested the key once (terms of [`CentredCircle::gap_terms_at_length`] at l2).
    #[inline]
    pub(crate) fn gap_into_without_shortening(&self, model: &Model, surface: &CentredCircle, v: &[f64], g_a: &mut [f64]) -> Gap {
        self.gradient_without_shortening(model, g_a);
        let (g_dot, kappa) = self.rates_without_shortening(model, surface, v);
        // The tangential speed |r| times the tip's angular rate about joint 1,
        // w1 + (r x r_dot) / |r|^2, with r_dot = [-r_y w2 - sin theta2 e, (r_x -
        // l1) w2 + cos theta2 e] in link 1's frame.
        let l1 = model.params.link1.length;
        let e = model.tip_deflection(v);
        let w2 = v[1];
        let rdot = [-self.r[1] * w2 - self.s2 * e, (self.r[0] - l1) * w2 + self.c2 * e];
        let vs = self.rho * v[0] + (self.r[0] * rdot[1] - self.r[1] * rdot[0]) / self.rho;
        Gap { g: self.g, g_dot, kappa, tangent_speed: vs }
    }

    #[inline(always)]
    fn gradient_without_shortening(&self, model: &Model, out: &mut [f64]) {
        out[0] = 0.0;
        out[1] = self.g_theta2;
        for (o, t) in out[2..].iter_mut().zip(&model.beam.tip) {
            *o = self.g_de * t;
        }
    }

    #[cold]
    #[inline(never)]
    fn shortening_gap_into(self, model: &Model, surface: &CentredCircle, a: &[f64], v: &[f64], g_a: &mut [f64]) -> Gap {
        self.gradient_into(model, surface, a, g_a);
        let (g_dot, kappa, rdot) = Self::shortening_rates(self, model, surface, a, v);
        let vs = self.rho * v[0] + (self.r[0] * rdot[1] - self.r[1] * rdot[0]) / self.rho;
        Gap { g: self.g, g_dot, kappa, tangent_speed: vs }
    }
}

/// The elbow angle on the surface and its first two derivatives in dE and in the
/// tip's axial shortening u_l.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElbowOnSurface {
    /// `f(dE, u_l)`, rad.
    pub theta2: f64,
    /// `df/d dE`, rad/m.
    pub d1: f64,
    /// `d2f/d dE^2`, rad/m^2.
    pub d2: f64,
    /// `df/d u_l`, rad/m.
    pub d_ul: f64,
    /// `d2f/d dE d u_l`, rad/m^2.
    pub d2_de_ul: f64,
    /// `d2f/d u_l^2`, rad/m^2.
    pub d2_ul: f64,
    /// `zt`, the cosine of `theta2 + beta` (|zt| -> 1 is the singularity).
    pub z: f64,
}

/// The paper's joint constraints Phi1, Phi2 of a surface, on one elbow branch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointConstraint {
    /// The surface, a circle about joint 1.
    pub surface: CentredCircle,
    /// Elbow branch sigma: +1 for theta2 > 0, -1 for theta2 < 0.
    pub branch: f64,
}

impl JointConstraint {
    /// The constraint of `surface` on the elbow branch of sign `branch` (+1 or -1).
    pub fn new(surface: CentredCircle, branch: f64) -> Self {
        Self { surface, branch: if branch < 0.0 { -1.0 } else { 1.0 } }
    }

    /// The sign k = s sigma of Phi1.
    pub fn k(&self) -> f64 {
        self.surface.side.sign() * self.branch
    }

    /// `f(dE, u_l)` for radius `radius` (usually the surface's), with derivatives;
    /// `None` where the circle is out of reach for this tip (|zt| > 1). `ul` is the
    /// tip's axial shortening ([`Model::tip_shortening`], 0 without
    /// `arm.link2.axial_shortening`): the tip sits at `(L, dE)` in link 2's frame,
    /// `L = l2 + u_l`, `rho = sqrt(L^2 + dE^2)`, `beta = atan2(dE, L)`.
    pub fn elbow_at_radius(&self, model: &Model, radius: f64, de: f64, ul: f64) -> Option<ElbowOnSurface> {
        let l1 = model.params.link1.length;
        let l2 = model.params.link2.length + ul;
        let (rho2, rho, nn, u, z) = elbow_cosine(model, radius, de, l2);
        if !(z.abs() <= 1.0) {
            return None;
        }
        // Derivatives of zt = N u: N' = -2 dE, N'' = -2; u' and u'' from rho' = dE/rho.
        let n1 = -2.0 * de;
        let u1 = -de / (2.0 * l1 * rho * rho2);
        let u2 = -1.0 / (2.0 * l1 * rho * rho2) + 3.0 * de * de / (2.0 * l1 * rho * rho2 * rho2);
        let z1 = n1 * u + nn * u1;
        let z2 = -2.0 * u + 2.0 * n1 * u1 + nn * u2;
        let w = (1.0 - z * z).sqrt();
        // acos'' = -z''/w - z z'^2 / w^3; beta = atan(dE/L).
        let (acos1, acos2) = if w > 0.0 { (-z1 / w, -z2 / w - z * z1 * z1 / (w * w * w)) } else { (f64::INFINITY, f64::INFINITY) };
        let beta = de.atan2(l2);
        let beta1 = l2 / rho2;
        let beta2 = -2.0 * l2 * de / (rho2 * rho2);
        // In u_l (L) and across: zt depends on (dE, L) through rho only, zt = h(rho),
        // h' = -(R^2 - l1^2 + rho^2) / (2 l1 rho^2), h'' = (R^2 - l1^2) / (l1 rho^3);
        // acos(h)' = -h'/w, acos(h)'' = -h''/w - h h'^2/w^3 in rho; rho_L = L/rho,
        // rho_LL = dE^2/rho^3, rho_EL = -dE L/rho^3; beta_L = -dE/rho^2, beta_LL = 2 L
        // dE/rho^4, beta_EL = (dE^2 - L^2)/rho^4.
        let k2 = radius * radius - l1 * l1;
        let h1 = -(k2 + rho2) / (2.0 * l1 * rho2);
        let h2 = k2 / (l1 * rho2 * rho);
        let (a1, a2) = if w > 0.0 { (-h1 / w, -h2 / w - z * h1 * h1 / (w * w * w)) } else { (f64::INFINITY, f64::INFINITY) };
        let (re, rl) = (de / rho, l2 / rho);
        let (rll, rel) = (de * de / (rho2 * rho), -de * l2 / (rho2 * rho));
        let d_ul = self.branch * a1 * rl + de / rho2;
        let d2_ul = self.branch * (a2 * rl * rl + a1 * rll) - 2.0 * l2 * de / (rho2 * rho2);
        let d2_de_ul = self.branch * (a2 * re * rl + a1 * rel) - (de * de - l2 * l2) / (rho2 * rho2);
        Some(ElbowOnSurface {
            theta2: self.branch * z.acos() - beta,
            d1: self.branch * acos1 - beta1,
            d2: self.branch * acos2 - beta2,
            d_ul,
            d2_de_ul,
            d2_ul,
            z,
        })
    }

    /// The elbow angle alone of [`JointConstraint::elbow_at_radius`] (the same
    /// value to the bit, without the derivatives), or, where the circle is out of
    /// reach (|zt| > 1), the nearest reachable elbow (zt clamped to [-1, 1]) as the
    /// second member `false`.
    #[inline]
    pub fn elbow_angle_at_radius(&self, model: &Model, radius: f64, de: f64, ul: f64) -> (f64, bool) {
        self.elbow_angle_at_length(model, radius, de, model.params.link2.length + ul)
    }

    /// [`JointConstraint::elbow_angle_at_radius`] for the tip at `(l2, de)` in link
    /// 2's frame ([`Model::tip_axis_length`]: l2 itself without the axial
    /// shortening, nothing added on the laws' path without the key).
    #[inline]
    pub(crate) fn elbow_angle_at_length(&self, model: &Model, radius: f64, de: f64, l2: f64) -> (f64, bool) {
        let (.., z) = elbow_cosine(model, radius, de, l2);
        (self.branch * z.clamp(-1.0, 1.0).acos() - de.atan2(l2), z.abs() <= 1.0)
    }

    /// `f(dE, u_l)` on the surface.
    pub fn elbow(&self, model: &Model, de: f64, ul: f64) -> Option<ElbowOnSurface> {
        self.elbow_at_radius(model, self.surface.radius, de, ul)
    }

    /// `Phi1(a) = k (theta2 - f(dE, u_l))`, rad, and its gradient (length d) into
    /// `grad`: `[0, k, -k (f_dE phi(l2) + f_ul du_l/dq)]`. Errors where the surface
    /// is out of reach (|zt| > 1) or singular.
    pub fn phi1_into(&self, model: &Model, a: &[f64], grad: &mut [f64]) -> Result<(f64, ElbowOnSurface), Error> {
        let de = model.tip_deflection(a);
        let ul = model.tip_shortening(a);
        let e = self.elbow(model, de, ul).ok_or_else(|| {
            Error::InvalidArgument(format!("the surface (R = {} m) is out of reach at tip deflection {de:.3e} m", self.surface.radius))
        })?;
        if !e.d1.is_finite() {
            return Err(Error::InvalidArgument("singular joint constraint: the elbow is straight or folded on the surface".into()));
        }
        let k = self.k();
        grad[0] = 0.0;
        grad[1] = k;
        for (j, t) in model.beam.tip.iter().enumerate() {
            grad[2 + j] = -k * e.d1 * t;
        }
        if model.has_axial_shortening() {
            let n = model.link2_modes();
            let mut du = [0.0; crate::beam::MAX_MODES];
            model.tip_shortening_gradient_into(a, &mut du[..n]);
            for (g, du) in grad[2..2 + n].iter_mut().zip(&du[..n]) {
                *g -= k * e.d_ul * du;
            }
        }
        Ok((k * (a[1] - e.theta2), e))
    }
}

/// `(rho^2, rho, N, u, zt)` of the elbow on the circle of radius `radius` for the
/// tip at `(l2, de)` in link 2's frame (`l2` the tip's distance along link 2's
/// axis, `l2 + u_l` with the shortening): `rho = sqrt(l2^2 + dE^2)`, `N =
/// R^2 - l1^2 - rho^2`, `u = 1 / (2 l1 rho)`, `zt = N u` (the cosine of theta2 + beta).
#[inline]
fn elbow_cosine(model: &Model, radius: f64, de: f64, l2: f64) -> (f64, f64, f64, f64, f64) {
    let l1 = model.params.link1.length;
    let rho2 = l2 * l2 + de * de;
    let rho = rho2.sqrt();
    let nn = radius * radius - l1 * l1 - rho2;
    let u = 1.0 / (2.0 * l1 * rho);
    (rho2, rho, nn, u, nn * u)
}
