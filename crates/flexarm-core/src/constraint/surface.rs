//! The surface interface: a shape and its free side, the gap of the tip and its
//! derivatives on every shape.

use super::CentredCircle;
use crate::model::Model;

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
