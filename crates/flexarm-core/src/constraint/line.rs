//! The straight line through a point p0 with unit outward normal n: `phi = n . (x -
//! p0)`, curvature 0, arc length `t . (x - p0)` along the tangent `t` (n turned by
//! +90 degrees).

use super::shape::{Drawing, Parameter, Region, ShapeParameters, SurfaceShape};
use super::Shape;

/// The straight line through `point` (m) with the unit outward normal `normal`:
/// [`Shape::Line`]'s geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// A point of the line, m.
    pub point: [f64; 2],
    /// Unit normal, the outward direction.
    pub normal: [f64; 2],
}

impl SurfaceShape for Line {
    #[inline]
    fn level_set(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let (point, normal) = (self.point, self.normal);
        (normal[0] * (p[0] - point[0]) + normal[1] * (p[1] - point[1]), normal)
    }

    #[inline]
    fn curvature_at(&self, _p: [f64; 2]) -> f64 {
        0.0
    }

    #[inline]
    fn arc_length(&self, p: [f64; 2]) -> f64 {
        let (point, normal) = (self.point, self.normal);
        -normal[1] * (p[0] - point[0]) + normal[0] * (p[1] - point[1])
    }

    #[inline]
    fn point_at(&self, s: f64) -> [f64; 2] {
        let (point, normal) = (self.point, self.normal);
        [point[0] - s * normal[1], point[1] + s * normal[0]]
    }

    fn describe(&self) -> String {
        format!(
            "line through ({}, {}) m with outward normal ({:.6}, {:.6})",
            self.point[0], self.point[1], self.normal[0], self.normal[1]
        )
    }

    fn parameters(&self) -> ShapeParameters {
        ShapeParameters { shape: "line", values: vec![("point", Parameter::Vector(self.point)), ("normal", Parameter::Vector(self.normal))] }
    }

    /// The parallel line through `p0 + e n`.
    fn shifted(&self, e: f64) -> Shape {
        let (point, normal) = (self.point, self.normal);
        Shape::Line { point: [point[0] + e * normal[0], point[1] + e * normal[1]], normal }
    }

    #[inline]
    fn level_radius(&self, _p: [f64; 2]) -> f64 {
        f64::INFINITY
    }

    #[inline]
    fn level_radius_at(&self, _p: [f64; 2], _phi: f64) -> f64 {
        f64::INFINITY
    }

    /// Zero: a straight line has no curvature terms.
    #[inline]
    fn curvature_terms(&self, _p: [f64; 2], _phi: f64, _vn: f64, _vs: f64) -> (f64, f64) {
        (0.0, 0.0)
    }

    #[inline]
    fn normal_curvature_term(&self, _p: [f64; 2], _vs: f64) -> f64 {
        0.0
    }

    #[inline]
    fn follower_acceleration(&self, _p: [f64; 2], _rate: f64) -> [f64; 2] {
        [0.0; 2]
    }

    /// `(|n . (p0 - from)|, +inf)`.
    fn distance_range(&self, from: [f64; 2]) -> (f64, f64) {
        let (point, normal) = (self.point, self.normal);
        ((normal[0] * (point[0] - from[0]) + normal[1] * (point[1] - from[1])).abs(), f64::INFINITY)
    }

    /// The chord of the disc: `sqrt(radius^2 - d^2)` either side of the foot of
    /// `from`, `d = n . (p0 - from)` its distance.
    fn arc_range_within(&self, from: [f64; 2], radius: f64) -> (f64, f64) {
        let (point, normal) = (self.point, self.normal);
        let d = normal[0] * (point[0] - from[0]) + normal[1] * (point[1] - from[1]);
        let foot = self.arc_length([from[0] + d * normal[0], from[1] + d * normal[1]]);
        let half = (radius * radius - d * d).max(0.0).sqrt();
        (foot - half, foot + half)
    }

    /// Two points: the segment clipped to a window (none when the line misses it),
    /// or the segment of [`segment_within`] for the reach.
    fn drawing(&self, region: &Region, _vertices: usize) -> Drawing {
        let points = match *region {
            Region::Window(window) => clip_to_window(self.point, self.normal, window).map(|(a, b)| vec![a, b]).unwrap_or_default(),
            Region::Reach { radius, min_half } => {
                let (a, b) = segment_within(self.point, self.normal, radius, min_half);
                vec![a, b]
            }
        };
        Drawing { points, closed: false }
    }

    /// `(tip - (px, py)) . (nx, ny) >= 0`.
    fn free_side(&self, cmp: &str) -> String {
        let (point, normal) = (self.point, self.normal);
        format!("(tip - ({}, {})) . ({:.6}, {:.6}) {cmp} 0", point[0], point[1], normal[0], normal[1])
    }

    fn label(&self) -> String {
        "surface (line)".to_string()
    }
}

/// The ends of the segment of the line through `point` with unit normal `normal`
/// that lies within `radius` (m) of the origin, at least `min_half` (m) either side
/// of the foot of the origin on the line.
pub fn segment_within(point: [f64; 2], normal: [f64; 2], radius: f64, min_half: f64) -> ([f64; 2], [f64; 2]) {
    let d = normal[0] * point[0] + normal[1] * point[1];
    let foot = [d * normal[0], d * normal[1]];
    let tangent = [-normal[1], normal[0]];
    let half = (radius * radius - d * d).max(0.0).sqrt().max(min_half);
    (
        [foot[0] - half * tangent[0], foot[1] - half * tangent[1]],
        [foot[0] + half * tangent[0], foot[1] + half * tangent[1]],
    )
}

/// The part of the line through `point` with unit normal `normal` inside the window
/// `[x0, x1, y0, y1]` (Liang-Barsky clipping of the parametric line `point + u t`),
/// or `None` when the line misses it.
pub fn clip_to_window(point: [f64; 2], normal: [f64; 2], [x0, x1, y0, y1]: [f64; 4]) -> Option<([f64; 2], [f64; 2])> {
    let t = [-normal[1], normal[0]];
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (p, d, a, b) in [(point[0], t[0], x0, x1), (point[1], t[1], y0, y1)] {
        if d.abs() < 1e-15 {
            if p < a || p > b {
                return None;
            }
            continue;
        }
        let (u0, u1) = ((a - p) / d, (b - p) / d);
        lo = lo.max(u0.min(u1));
        hi = hi.min(u0.max(u1));
    }
    (lo < hi).then(|| ([point[0] + lo * t[0], point[1] + lo * t[1]], [point[0] + hi * t[0], point[1] + hi * t[1]]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_clipped_to_the_window() {
        // The wall X = 0.7 in the window [0, 1] x [-1, 2].
        let (a, b) = clip_to_window([0.7, 0.3], [1.0, 0.0], [0.0, 1.0, -1.0, 2.0]).unwrap();
        assert_eq!((a, b), ([0.7, -1.0], [0.7, 2.0]));
        // A diagonal through the corner region: both ends on the window's border.
        let n = std::f64::consts::FRAC_1_SQRT_2;
        let (a, b) = clip_to_window([0.5, 0.5], [n, n], [0.0, 1.0, 0.0, 1.0]).unwrap();
        for p in [a, b] {
            assert!((p[0] + p[1] - 1.0).abs() < 1e-12 && (0.0..=1.0).contains(&p[0]), "{p:?}");
        }
        assert!(((a[0] - b[0]).abs() - 1.0).abs() < 1e-12);
        // A line outside the window.
        assert!(clip_to_window([2.0, 0.0], [1.0, 0.0], [0.0, 1.0, 0.0, 1.0]).is_none());
    }

    #[test]
    fn a_line_is_drawn_across_the_reach() {
        // The wall X = 0.7 m, reach 1 m: the segment within 1.2 m of joint 1.
        let (a, b) = segment_within([0.7, 0.3], [1.0, 0.0], 1.2, 0.2);
        let half = (1.2f64 * 1.2 - 0.7 * 0.7).sqrt();
        assert_eq!((a[0], b[0]), (0.7, 0.7));
        assert!((a[1] + half).abs() < 1e-12 && (b[1] - half).abs() < 1e-12, "{a:?} {b:?}");
        // A line beyond the radius still gets the minimum half-length.
        let (a, b) = segment_within([0.0, 2.0], [0.0, -1.0], 1.0, 0.2);
        assert!((a[1] - 2.0).abs() < 1e-12 && (b[1] - 2.0).abs() < 1e-12);
        assert!(((a[0] - b[0]).abs() - 0.4).abs() < 1e-12);
    }
}
