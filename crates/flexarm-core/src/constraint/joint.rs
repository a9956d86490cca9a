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
/// everything follows from the elbow angle and the tip deflection: in link 1's
/// frame the tip is at `r = [l1 + l2 cos theta2 - dE sin theta2, l2 sin theta2 +
/// dE cos theta2]` (the base-frame tip of [`Model::tip_position`] rotated by
/// -theta1), one `sin_cos` instead of two and no tip Jacobian.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GapTerms {
    /// `g = s (|r| - R)`, m.
    pub g: f64,
    /// `dg/dtheta2 = -s l1 r_y / |r|`, m/rad (`dg/dtheta1 = 0`).
    pub g_theta2: f64,
    /// `dg/d dE = s (dE - l1 sin theta2) / |r|`; `dg/dq_j = dg/d dE phi_j(l2)`.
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
    /// [`GapTerms`] from the sine and cosine of theta2 and the tip deflection `de`.
    #[inline]
    pub fn gap_terms_trig(&self, model: &Model, s2: f64, c2: f64, de: f64) -> GapTerms {
        let l1 = model.params.link1.length;
        let l2 = model.params.link2.length;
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
    #[inline]
    pub fn gap_terms(&self, model: &Model, a: &[f64]) -> GapTerms {
        let (s2, c2) = a[1].sin_cos();
        self.gap_terms_trig(model, s2, c2, model.tip_deflection(a))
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
        t.gradient_into(model, out);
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
        self.gap_terms_trig(model, s2, c2, model.tip_deflection(a)).g_theta2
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
    /// `G = dg/da = [0, g_theta2, g_de phi(l2)]` (length d) into `out`.
    #[inline]
    pub fn gradient_into(&self, model: &Model, out: &mut [f64]) {
        out[0] = 0.0;
        out[1] = self.g_theta2;
        for (o, t) in out[2..].iter_mut().zip(&model.beam.tip) {
            *o = self.g_de * t;
        }
    }

    /// The gap's rate `g_dot = G a_dot` and its velocity-product acceleration
    /// `kappa = a_dot^T (d^2 g / da^2) a_dot` (so that `g_ddot = G a_ddot + kappa`)
    /// for the velocity `v` (length d), m/s and m/s^2. With `u = |r|^2`, `w2 =
    /// theta2_dot` and `e = dE_dot`: `u_ddot = -2 l1 (r_x - l1) w2^2 - 4 l1 cos
    /// theta2 w2 e + 2 e^2` at zero accelerations, and `rho_ddot = (u_ddot / 2 -
    /// rho_dot^2) / rho`.
    #[inline]
    pub fn rates(&self, model: &Model, surface: &CentredCircle, v: &[f64]) -> (f64, f64) {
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

    /// The [`Gap`] of these terms at `(a, v)`, with `G` into `g_a`: the fast path of
    /// [`Surface::gap_terms_into`](super::Surface::gap_terms_into).
    #[inline]
    pub fn gap_into(&self, model: &Model, surface: &CentredCircle, v: &[f64], g_a: &mut [f64]) -> Gap {
        self.gradient_into(model, g_a);
        let (g_dot, kappa) = self.rates(model, surface, v);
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
}

/// The elbow angle on the surface and its first two derivatives in dE.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElbowOnSurface {
    /// `f(dE)`, rad.
    pub theta2: f64,
    /// `df/d dE`, rad/m.
    pub d1: f64,
    /// `d2f/d dE^2`, rad/m^2.
    pub d2: f64,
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

    /// `f(dE)` for radius `radius` (usually the surface's), with derivatives; `None`
    /// where the circle is out of reach for this deflection (|zt| > 1).
    pub fn elbow_at_radius(&self, model: &Model, radius: f64, de: f64) -> Option<ElbowOnSurface> {
        let l1 = model.params.link1.length;
        let l2 = model.params.link2.length;
        let (rho2, rho, nn, u, z) = elbow_cosine(model, radius, de);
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
        // acos'' = -z''/w - z z'^2 / w^3; beta = atan(dE/l2).
        let (acos1, acos2) = if w > 0.0 { (-z1 / w, -z2 / w - z * z1 * z1 / (w * w * w)) } else { (f64::INFINITY, f64::INFINITY) };
        let beta = de.atan2(l2);
        let beta1 = l2 / rho2;
        let beta2 = -2.0 * l2 * de / (rho2 * rho2);
        Some(ElbowOnSurface {
            theta2: self.branch * z.acos() - beta,
            d1: self.branch * acos1 - beta1,
            d2: self.branch * acos2 - beta2,
            z,
        })
    }

    /// The elbow angle alone of [`JointConstraint::elbow_at_radius`] (the same
    /// value to the bit, without the derivatives), or, where the circle is out of
    /// reach (|zt| > 1), the nearest reachable elbow (zt clamped to [-1, 1]) as the
    /// second member `false`.
    #[inline]
    pub fn elbow_angle_at_radius(&self, model: &Model, radius: f64, de: f64) -> (f64, bool) {
        let (.., z) = elbow_cosine(model, radius, de);
        let l2 = model.params.link2.length;
        (self.branch * z.clamp(-1.0, 1.0).acos() - de.atan2(l2), z.abs() <= 1.0)
    }

    /// `f(dE)` on the surface.
    pub fn elbow(&self, model: &Model, de: f64) -> Option<ElbowOnSurface> {
        self.elbow_at_radius(model, self.surface.radius, de)
    }

    /// `Phi1(a) = k (theta2 - f(dE))`, rad, and its gradient (length d) into
    /// `grad`. Errors where the surface is out of reach (|zt| > 1) or singular.
    pub fn phi1_into(&self, model: &Model, a: &[f64], grad: &mut [f64]) -> Result<(f64, ElbowOnSurface), Error> {
        let de = model.tip_deflection(a);
        let e = self.elbow(model, de).ok_or_else(|| {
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
        Ok((k * (a[1] - e.theta2), e))
    }
}

/// `(rho^2, rho, N, u, zt)` of the elbow on the circle of radius `radius` for the
/// tip deflection `de`: `rho = sqrt(l2^2 + dE^2)`, `N = R^2 - l1^2 - rho^2`,
/// `u = 1 / (2 l1 rho)`, `zt = N u` (the cosine of theta2 + beta).
#[inline]
fn elbow_cosine(model: &Model, radius: f64, de: f64) -> (f64, f64, f64, f64, f64) {
    let l1 = model.params.link1.length;
    let l2 = model.params.link2.length;
    let rho2 = l2 * l2 + de * de;
    let rho = rho2.sqrt();
    let nn = radius * radius - l1 * l1 - rho2;
    let u = 1.0 / (2.0 * l1 * rho);
    (rho2, rho, nn, u, nn * u)
}
