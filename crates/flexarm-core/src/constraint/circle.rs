//! The circle of radius R about a centre c: `phi = |x - c| - R`, the outward normal
//! pointing away from the centre, curvature 1/R, arc length R times the angle of
//! `x - c` from +X. The paper's surface is the circle about joint 1 (eq. 11), which
//! also has the joint-space fast path of [`super::CentredCircle`].

use super::shape::{Drawing, Parameter, Region, ShapeParameters, SurfaceShape};
use super::Shape;
use std::f64::consts::{PI, TAU};

/// A circle of `radius` (m) about `center` (m, base frame): [`Shape::Circle`]'s
/// geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Centre, m.
    pub center: [f64; 2],
    /// Radius, m (> 0).
    pub radius: f64,
}

impl Circle {
    /// The centre is joint 1 (exactly).
    #[inline]
    fn centred(&self) -> bool {
        self.center[0] == 0.0 && self.center[1] == 0.0
    }
}

impl SurfaceShape for Circle {
    #[inline]
    fn level_set(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let (dx, dy) = (p[0] - self.center[0], p[1] - self.center[1]);
        let r = dx.hypot(dy);
        // At the centre every direction is a normal; pick +X.
        let n = if r > 0.0 { [dx / r, dy / r] } else { [1.0, 0.0] };
        (r - self.radius, n)
    }

    #[inline]
    fn curvature_at(&self, _p: [f64; 2]) -> f64 {
        1.0 / self.radius
    }

    /// `R` times the angle of `p - c` from +X, in (-pi R, pi R].
    #[inline]
    fn arc_length(&self, p: [f64; 2]) -> f64 {
        self.radius * (p[1] - self.center[1]).atan2(p[0] - self.center[0])
    }

    #[inline]
    fn point_at(&self, s: f64) -> [f64; 2] {
        let (sn, cs) = (s / self.radius).sin_cos();
        [self.center[0] + self.radius * cs, self.center[1] + self.radius * sn]
    }

    fn describe(&self) -> String {
        format!("circle of radius {} m about ({}, {}) m", self.radius, self.center[0], self.center[1])
    }

    fn parameters(&self) -> ShapeParameters {
        ShapeParameters { shape: "circle", values: vec![("radius", Parameter::Number(self.radius)), ("center", Parameter::Vector(self.center))] }
    }

    /// The concentric circle of radius `R + e`.
    fn shifted(&self, e: f64) -> Shape {
        Shape::Circle { center: self.center, radius: self.radius + e }
    }

    #[inline]
    fn perimeter(&self) -> Option<f64> {
        Some(2.0 * PI * self.radius)
    }

    /// `|p - c|`, by `hypot`.
    #[inline]
    fn level_radius(&self, p: [f64; 2]) -> f64 {
        (p[0] - self.center[0]).hypot(p[1] - self.center[1])
    }

    /// `phi + R` (no square root: the hot path's form).
    #[inline]
    fn level_radius_at(&self, _p: [f64; 2], phi: f64) -> f64 {
        phi + self.radius
    }

    /// The centripetal `-v^2 / rho` towards the centre, `rho = |p - c|` and `v =
    /// rate rho / R` the point's radius and speed (zero at the centre).
    #[inline]
    fn follower_acceleration(&self, p: [f64; 2], rate: f64) -> [f64; 2] {
        let (dx, dy) = (p[0] - self.center[0], p[1] - self.center[1]);
        let rho = dx.hypot(dy);
        let v = rate * rho / self.radius;
        if rho > 0.0 {
            [-v * v * dx / (rho * rho), -v * v * dy / (rho * rho)]
        } else {
            [0.0; 2]
        }
    }

    /// `(| |c - from| - R |, |c - from| + R)`.
    fn distance_range(&self, from: [f64; 2]) -> (f64, f64) {
        let c = (self.center[0] - from[0]).hypot(self.center[1] - from[1]);
        ((c - self.radius).abs(), c + self.radius)
    }

    /// The whole circle, `(-pi R, pi R)`: the branch of [`SurfaceShape::arc_length`].
    fn arc_range_within(&self, _from: [f64; 2], _radius: f64) -> (f64, f64) {
        (-PI * self.radius, PI * self.radius)
    }

    /// `vertices` points at the angles `2 pi k / vertices` from +X (a line loop),
    /// whatever the region.
    fn drawing(&self, _region: &Region, vertices: usize) -> Drawing {
        let n = vertices.max(3);
        let points = (0..n)
            .map(|k| {
                let phi = TAU * k as f64 / n as f64;
                [self.center[0] + self.radius * phi.cos(), self.center[1] + self.radius * phi.sin()]
            })
            .collect();
        Drawing { points, closed: true }
    }

    /// `|tip| >= R m` about joint 1, `|tip - (cx, cy)| >= R m` elsewhere.
    fn free_side(&self, cmp: &str) -> String {
        if self.centred() {
            format!("|tip| {cmp} {} m", self.radius)
        } else {
            format!("|tip - ({}, {})| {cmp} {} m", self.center[0], self.center[1], self.radius)
        }
    }

    /// "surface, R = 0.5 m", with "about (cx, cy)" off joint 1.
    fn label(&self) -> String {
        if self.centred() {
            format!("surface, R = {} m", self.radius)
        } else {
            format!("surface, R = {} m about ({}, {})", self.radius, self.center[0], self.center[1])
        }
    }

    fn radius(&self) -> Option<f64> {
        Some(self.radius)
    }
}
