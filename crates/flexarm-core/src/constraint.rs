//! Stage `constraint`: the surface the tip presses on, as a signed distance (the
//! gap), and the paper's joint constraints and Poisson brackets of the constraint
//! Hamiltonian system on the circle about joint 1.
//!
//! A [`Surface`] is a shape (a circle anywhere, or a straight line) and a free side
//! with sign `s`: +1 when the tip lives on the side the shape's outward normal
//! points to (outside the circle; the side of the line its `normal` points to), -1
//! on the other. Its **gap** is the signed distance of the tip from the surface,
//! `g(a) = s phi(tip(a))` (m), >= 0 on the free side, with `phi = |x - c| - R` for
//! a circle and `phi = n . (x - p0)` for a line. The contact force on the arm is
//! `G^T mu` with `G = dg/da`; since |grad phi| = 1, `mu` is the normal force on
//! the tip in newtons. [`Surface::gap_terms_into`] gives g, G, the gap's rate and
//! its velocity-product acceleration on every shape, through the tip Jacobian.
//!
//! The paper's surface, a circle about joint 1 ([`CentredCircle`], paper eq. 11), is
//! the one case where the gap does not depend on theta1; it keeps a fast path
//! ([`CentredCircle::gap_terms_trig`], no tip Jacobian) equal to the general one to
//! rounding, and two descriptions of the constraint:
//!
//! - the gap `g = s (|tip| - R)` (m) and its Cartesian multiplier `mu` (N);
//! - the **joint constraint** of eq. 13-15, `Phi1(a) = k (theta2 - f(dE))`, where
//!   `f(dE)` is the elbow angle that puts the tip on the circle for the tip
//!   deflection `dE` (the paper's `acos z`) and `k = s sigma` with `sigma` = +1 on
//!   the elbow branch theta2 > 0, -1 on theta2 < 0. The sign `k` makes a positive
//!   multiplier `lambda1` press the tip onto the surface whatever the side and the
//!   branch; for the paper's case (outside, theta2 > 0) `k = 1` and Phi1 is the
//!   printed `theta2 - acos z`. `Phi2 = {Phi1, H} = dPhi1/da . M^-1 p` is its
//!   phase-space velocity form (eq. 16).
//!
//! `f` is written without the paper's closed form of z: with `rho = sqrt(l2^2 +
//! dE^2)` and `beta = atan2(dE, l2)`, the tip radius is `|tip|^2 = l1^2 + rho^2 +
//! 2 l1 rho cos(theta2 + beta)`, so `f(dE) = sigma acos(zt) - beta` with
//! `zt = (R^2 - l1^2 - rho^2) / (2 l1 rho)`. It is singular where `|zt| -> 1`
//! (elbow straight or folded: `d f / d dE` grows without bound).
//!
//! Poisson brackets are over the whole phase space (joints and modes):
//! `{F, G} = sum_i dF/da_i dG/dp_i - dF/dp_i dG/da_i`, so that `F_dot = {F, H}`.

use crate::error::Error;
use crate::model::{Data, Model};

/// Which side of the surface is free.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The side the outward normal points to: `|tip - c| >= R` for a circle,
    /// `n . (tip - p0) >= 0` for a line.
    Outside,
    /// The other side: `|tip - c| <= R`, `n . (tip - p0) <= 0`.
    Inside,
}

impl Side {
    /// +1 outside, -1 inside.
    pub fn sign(self) -> f64 {
        match self {
            Side::Outside => 1.0,
            Side::Inside => -1.0,
        }
    }
}

/// The geometry of a surface, without its free side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A circle of `radius` (m) about `center` (m, base frame); its outward normal
    /// points away from the centre.
    Circle {
        /// Centre, m.
        center: [f64; 2],
        /// Radius, m (> 0).
        radius: f64,
    },
    /// The straight line through `point` (m) with the unit outward normal `normal`.
    Line {
        /// A point of the line, m.
        point: [f64; 2],
        /// Unit normal, the outward direction.
        normal: [f64; 2],
    },
}

/// A surface: a shape and its free side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// The geometry.
    pub shape: Shape,
    /// The free side.
    pub side: Side,
}

/// The gap of a surface and its derivatives at one state (all shapes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gap {
    /// The signed distance `g` of the tip from the surface, m (>= 0 on the free side).
    pub g: f64,
    /// Its rate `g_dot = G a_dot`, m/s: the tip's normal speed.
    pub g_dot: f64,
    /// The velocity-product acceleration `kappa = a_dot^T (d^2 g/da^2) a_dot`, m/s^2,
    /// so that `g_ddot = G a_ddot + kappa`.
    pub kappa: f64,
    /// The tip's speed along the surface's tangent (the outward normal turned by
    /// +90 degrees, the direction of increasing arc length), m/s.
    pub tangent_speed: f64,
}

impl Surface {
    /// The circle of `radius` about joint 1 (the paper's surface).
    pub fn centred_circle(radius: f64, side: Side) -> Self {
        Self { shape: Shape::Circle { center: [0.0, 0.0], radius }, side }
    }

    /// The circle about joint 1 this surface is, if it is one (centre exactly at
    /// the origin): the paper's case, with its fast path and joint constraint.
    pub fn centred(&self) -> Option<CentredCircle> {
        match self.shape {
            Shape::Circle { center: [x, y], radius } if x == 0.0 && y == 0.0 => Some(CentredCircle { radius, side: self.side }),
            _ => None,
        }
    }

    /// This surface moved by `e` (m) along its outward normal: a circle's radius
    /// grows by `e`, a line's point moves by `e n`. The surface a controller
    /// believes in when the real one is off by `e` (`controller.surface_error`);
    /// `shifted(0.0)` is the surface itself, to the bit.
    pub fn shifted(&self, e: f64) -> Surface {
        let shape = match self.shape {
            Shape::Circle { center, radius } => Shape::Circle { center, radius: radius + e },
            Shape::Line { point, normal } => Shape::Line { point: [point[0] + e * normal[0], point[1] + e * normal[1]], normal },
        };
        Surface { shape, side: self.side }
    }

    /// `phi` of the shape at the point `p` (m: outward signed distance) and its
    /// unit gradient (the outward normal at the foot of `p`).
    #[inline]
    pub fn outward_distance(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        match self.shape {
            Shape::Circle { center, radius } => {
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                let r = dx.hypot(dy);
                // At the centre every direction is a normal; pick +X.
                let n = if r > 0.0 { [dx / r, dy / r] } else { [1.0, 0.0] };
                (r - radius, n)
            }
            Shape::Line { point, normal } => (normal[0] * (p[0] - point[0]) + normal[1] * (p[1] - point[1]), normal),
        }
    }

    /// The signed distance of the point `p` from the surface, m: >= 0 on the free side.
    #[inline]
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.side.sign() * self.outward_distance(p).0
    }

    /// The frame at the foot of `p` on the surface: the unit normal into the free
    /// side and the unit tangent (outward normal turned by +90 degrees).
    #[inline]
    pub fn frame(&self, p: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let (_, n) = self.outward_distance(p);
        let s = self.side.sign();
        ([s * n[0], s * n[1]], [-n[1], n[0]])
    }

    /// Arc length of the foot of `p` along the surface, m: for a line `t . (p -
    /// p0)`, for a circle `R` times the angle of `p - c` from +X, in (-pi R, pi R].
    #[inline]
    pub fn arc_length(&self, p: [f64; 2]) -> f64 {
        match self.shape {
            Shape::Circle { center, radius } => radius * (p[1] - center[1]).atan2(p[0] - center[0]),
            Shape::Line { point, normal } => -normal[1] * (p[0] - point[0]) + normal[0] * (p[1] - point[1]),
        }
    }

    /// The point of the surface at arc length `s` (m), the inverse of
    /// [`Surface::arc_length`] on the surface.
    #[inline]
    pub fn point_at(&self, s: f64) -> [f64; 2] {
        match self.shape {
            Shape::Circle { center, radius } => {
                let (sn, cs) = (s / radius).sin_cos();
                [center[0] + radius * cs, center[1] + radius * sn]
            }
            Shape::Line { point, normal } => [point[0] - s * normal[1], point[1] + s * normal[0]],
        }
    }

    /// The arc-length difference `s1 - s0` (m) the shortest way round: wrapped to
    /// (-pi R, pi R] on a circle, plain on a line.
    #[inline]
    pub fn arc_difference(&self, s1: f64, s0: f64) -> f64 {
        match self.shape {
            Shape::Circle { radius, .. } => {
                let period = 2.0 * std::f64::consts::PI * radius;
                let x = (s1 - s0).rem_euclid(period);
                if x > 0.5 * period {
                    x - period
                } else {
                    x
                }
            }
            Shape::Line { .. } => s1 - s0,
        }
    }

    /// Curvature of the shape, 1/m (1/R for a circle, 0 for a line).
    pub fn curvature(&self) -> f64 {
        match self.shape {
            Shape::Circle { radius, .. } => 1.0 / radius,
            Shape::Line { .. } => 0.0,
        }
    }

    /// The gap `g(a)` (m): the signed distance of the tip from the surface.
    pub fn gap(&self, model: &Model, a: &[f64]) -> f64 {
        match self.centred() {
            Some(c) => c.gap_terms(model, a).g,
            None => self.distance(model.tip_position(a)),
        }
    }

    /// The gap and its derivatives at `(a, v)` by the general path, for every
    /// shape: `G = s grad(phi)^T J` into `g_a` (length d), with the tip Jacobian `J`
    /// into `jac` (2 x d). `kappa = s (v_tip^T Hess(phi) v_tip + grad(phi) . J_dot v)`
    /// with `Hess(phi) = (I - n n^T) / |x - c|` on a circle and zero on a line.
    /// Allocates nothing.
    pub fn gap_terms_general_into(&self, model: &Model, a: &[f64], v: &[f64], jac: &mut [f64], g_a: &mut [f64]) -> Gap {
        let d = model.dof();
        let (tip, bias) = model.tip_terms_into(a, v, jac);
        let (phi, n) = self.outward_distance(tip);
        let s = self.side.sign();
        let mut vt = [0.0; 2];
        for i in 0..d {
            g_a[i] = s * (n[0] * jac[i] + n[1] * jac[d + i]);
            vt[0] += jac[i] * v[i];
            vt[1] += jac[d + i] * v[i];
        }
        let vn = n[0] * vt[0] + n[1] * vt[1];
        let vs = -n[1] * vt[0] + n[0] * vt[1];
        let hess = match self.shape {
            Shape::Circle { radius, .. } => vs * vs / (phi + radius),
            Shape::Line { .. } => 0.0,
        };
        Gap {
            g: s * phi,
            g_dot: s * vn,
            kappa: s * (hess + n[0] * bias[0] + n[1] * bias[1]),
            tangent_speed: vs,
        }
    }

    /// [`Surface::gap_terms_general_into`], through the fast path of
    /// [`CentredCircle`] on a circle about joint 1 (then `jac` is left untouched).
    #[inline]
    pub fn gap_terms_into(&self, model: &Model, a: &[f64], v: &[f64], jac: &mut [f64], g_a: &mut [f64]) -> Gap {
        match self.centred() {
            Some(c) => {
                let (s2, c2) = a[1].sin_cos();
                c.gap_terms_trig(model, s2, c2, model.tip_deflection(a)).gap_into(model, &c, v, g_a)
            }
            None => self.gap_terms_general_into(model, a, v, jac, g_a),
        }
    }

    /// The gap gradient `G` (length d) into `g_a` and the gap; `jac` is scratch (2 x d).
    pub fn gap_gradient_into(&self, model: &Model, a: &[f64], jac: &mut [f64], g_a: &mut [f64]) -> f64 {
        match self.centred() {
            Some(c) => {
                let t = c.gap_terms(model, a);
                t.gradient_into(model, g_a);
                t.g
            }
            None => {
                let d = model.dof();
                let tip = model.tip_jacobian_position_into(a, jac);
                let (phi, n) = self.outward_distance(tip);
                let s = self.side.sign();
                for i in 0..d {
                    g_a[i] = s * (n[0] * jac[i] + n[1] * jac[d + i]);
                }
                s * phi
            }
        }
    }

    /// Radius error `|tip - c| - R` (m) on a circle; `None` on a line.
    pub fn radius_error(&self, model: &Model, a: &[f64]) -> Option<f64> {
        match self.shape {
            Shape::Circle { .. } => Some(self.outward_distance(model.tip_position(a)).0),
            Shape::Line { .. } => None,
        }
    }

    /// The free side as an inequality on the tip, e.g. `|tip| >= 0.5 m` or
    /// `(tip - (0.7, 0)) . (1, 0) <= 0`.
    pub fn free_side(&self) -> String {
        let cmp = match self.side {
            Side::Outside => ">=",
            Side::Inside => "<=",
        };
        match self.shape {
            Shape::Circle { center: [x, y], radius } if x == 0.0 && y == 0.0 => format!("|tip| {cmp} {radius} m"),
            Shape::Circle { center, radius } => format!("|tip - ({}, {})| {cmp} {radius} m", center[0], center[1]),
            Shape::Line { point, normal } => {
                format!("(tip - ({}, {})) . ({:.6}, {:.6}) {cmp} 0", point[0], point[1], normal[0], normal[1])
            }
        }
    }

    /// What `flexarm check` and the docs say the surface is, in words.
    pub fn describe(&self) -> String {
        let side = match self.side {
            Side::Outside => "outside",
            Side::Inside => "inside",
        };
        match self.shape {
            Shape::Circle { center, radius } => {
                format!("circle of radius {radius} m about ({}, {}) m, free side {side}", center[0], center[1])
            }
            Shape::Line { point, normal } => format!(
                "line through ({}, {}) m with outward normal ({:.6}, {:.6}), free side {side}",
                point[0], point[1], normal[0], normal[1]
            ),
        }
    }
}

impl From<CentredCircle> for Surface {
    fn from(c: CentredCircle) -> Self {
        Surface::centred_circle(c.radius, c.side)
    }
}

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
    /// [`Surface::gap_terms_into`].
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

/// Scratch space of [`Brackets`]: everything is allocated once, from the model.
#[derive(Clone, Debug)]
pub struct BracketWork {
    dm: Vec<f64>,
    tmp: Vec<f64>,
}

impl BracketWork {
    /// Workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let d = model.dof();
        Self { dm: vec![0.0; d * d], tmp: vec![0.0; d] }
    }
}

/// Phase-space gradients of H, Phi1 and Phi2 at one state, and the brackets built
/// from them. All vectors have length d.
#[derive(Clone, Debug)]
pub struct Brackets {
    /// dH/da.
    pub h_a: Vec<f64>,
    /// dH/dp = M^-1 p.
    pub h_p: Vec<f64>,
    /// dPhi1/da (dPhi1/dp = 0).
    pub phi1_a: Vec<f64>,
    /// dPhi2/da.
    pub phi2_a: Vec<f64>,
    /// dPhi2/dp = M^-1 dPhi1/da.
    pub phi2_p: Vec<f64>,
    /// Phi1, rad.
    pub phi1: f64,
    /// Phi2, rad/s.
    pub phi2: f64,
    /// The elbow on the surface at this state's deflection.
    pub elbow: Option<ElbowOnSurface>,
}

/// `{F, G}` from the phase-space gradients of F and G.
pub fn bracket(f_a: &[f64], f_p: &[f64], g_a: &[f64], g_p: &[f64]) -> f64 {
    let mut s = 0.0;
    for i in 0..f_a.len() {
        s += f_a[i] * g_p[i] - f_p[i] * g_a[i];
    }
    s
}

impl Brackets {
    /// Buffers for `model`.
    pub fn new(model: &Model) -> Self {
        let d = model.dof();
        Self {
            h_a: vec![0.0; d],
            h_p: vec![0.0; d],
            phi1_a: vec![0.0; d],
            phi2_a: vec![0.0; d],
            phi2_p: vec![0.0; d],
            phi1: 0.0,
            phi2: 0.0,
            elbow: None,
        }
    }

    /// Evaluates every gradient at `(a, p)`. Allocates nothing.
    ///
    /// `dPhi2/da_k = (Hess Phi1 v)_k - (M^-1 dPhi1/da)^T (dM/da_k) v` with
    /// `v = M^-1 p` and `Hess Phi1 = -k f'' phi(l) phi(l)^T` in the modal block.
    pub fn evaluate(
        &mut self,
        model: &Model,
        data: &mut Data,
        work: &mut BracketWork,
        constraint: &JointConstraint,
        a: &[f64],
        p: &[f64],
    ) -> Result<(), Error> {
        let d = model.dof();
        model.hamiltonian_gradient_into(data, a, p, &mut self.h_a, &mut self.h_p)?;
        let (phi1, elbow) = constraint.phi1_into(model, a, &mut self.phi1_a)?;
        self.phi1 = phi1;
        self.elbow = Some(elbow);
        self.phi2 = crate::linalg::dot(&self.phi1_a, &self.h_p);
        // dPhi2/dp = M^-1 dPhi1/da (the factor of M is still in `data`).
        self.phi2_p.copy_from_slice(&self.phi1_a);
        model.solve_factored(data, &mut self.phi2_p);
        // Hessian part: only the modal block, rank one along phi(l).
        let k = constraint.k();
        let de_dot = model.beam.tip_deflection(&self.h_p[2..]);
        self.phi2_a[0] = 0.0;
        self.phi2_a[1] = 0.0;
        for (j, t) in model.beam.tip.iter().enumerate() {
            self.phi2_a[2 + j] = -k * elbow.d2 * t * de_dot;
        }
        // Inertia part: -(phi2_p)^T (dM/da_k) v.
        for kk in 1..d {
            model.mass_matrix_partial_into(a, kk, &mut work.dm);
            crate::linalg::mat_vec(&work.dm, d, d, &self.h_p, &mut work.tmp);
            self.phi2_a[kk] -= crate::linalg::dot(&self.phi2_p, &work.tmp);
        }
        Ok(())
    }

    /// `{Phi1, Phi2} = dPhi1/da M^-1 dPhi1/da^T`, rad^2/(kg m^2) (> 0 off the
    /// singular elbow).
    pub fn phi1_phi2(&self) -> f64 {
        crate::linalg::dot(&self.phi1_a, &self.phi2_p)
    }

    /// `{Phi2, H}`: the rate of Phi2 along the free Hamiltonian flow, rad/s^2.
    pub fn phi2_h(&self) -> f64 {
        bracket(&self.phi2_a, &self.phi2_p, &self.h_a, &self.h_p)
    }

    /// The lemma (paper eq. 22) rebuilt from its definition: the multipliers
    /// `[lambda1, lambda2]` that keep the flow of `H + lambda1 Phi1 + lambda2 Phi2`
    /// tangent to the surface, solving `sum_k {Phi_j, Phi_k} lambda_k = -dPhi_j/dt`
    /// with the bracket matrix `[[0, W], [-W, 0]]`, `W = {Phi1, Phi2}`.
    ///
    /// `force` is a non-Hamiltonian generalised force acting too (joint torques,
    /// modal damping; length d), or `None`. Then `lambda1 = (dPhi2/dt)_free / W`
    /// and `lambda2 = -Phi2 / W` (zero on the surface). The contact force on the
    /// arm is `-lambda1 dPhi1/da` (N m on theta2).
    pub fn lemma_multipliers(&self, force: Option<&[f64]>) -> Result<[f64; 2], Error> {
        let w = self.phi1_phi2();
        if !(w.is_finite() && w > 0.0) {
            return Err(Error::InvalidArgument(format!("singular Poisson bracket matrix: {{Phi1, Phi2}} = {w:e}")));
        }
        let mut rate = self.phi2_h();
        if let Some(f) = force {
            rate += crate::linalg::dot(&self.phi2_p, f);
        }
        Ok([rate / w, -self.phi2 / w])
    }
}

#[cfg(test)]
mod shifted_tests {
    use super::*;

    #[test]
    fn shifted_surface_moves_every_point_by_e_along_the_outward_normal() {
        let circle = Surface { shape: Shape::Circle { center: [0.1, -0.2], radius: 0.5 }, side: Side::Outside };
        let line = Surface { shape: Shape::Line { point: [0.7, 0.0], normal: [0.6, 0.8] }, side: Side::Inside };
        for surface in [circle, line] {
            assert_eq!(surface.shifted(0.0), surface);
            let e = 5e-3;
            let moved = surface.shifted(e);
            // A point's outward distance from the moved surface is e less, and the
            // foot's normal is the same.
            for p in [[0.9, 0.3], [0.2, 0.6], [-0.4, -0.1]] {
                let (d0, n0) = surface.outward_distance(p);
                let (d1, n1) = moved.outward_distance(p);
                assert!((d0 - d1 - e).abs() < 1e-15, "{d0} {d1}");
                assert!((n0[0] - n1[0]).abs() < 1e-15 && (n0[1] - n1[1]).abs() < 1e-15);
            }
        }
    }
}
