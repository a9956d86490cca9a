//! The interface of a surface's geometry, [`SurfaceShape`]: what the plant, the laws,
//! the checks, the plots and the log ask of a shape, so that none of them needs to
//! know which shape it is.
//!
//! A shape is a curve in the arm's plane (base frame, m) that divides it into two
//! sides: a closed curve ([`SurfaceShape::perimeter`] is `Some`) or an unbounded open
//! one. It is described by its **level set** `phi(p)`, the outward signed distance
//! of the point `p` from the curve (m, > 0 on the side the outward normal points to),
//! whose gradient is the unit outward normal `n` at the foot of `p` (`|grad phi| = 1`:
//! then the multiplier of the gap is the normal force in newtons, docs/contact.md).
//!
//! Curvature. The unit tangent is `t = n` turned by +90 degrees, the direction of
//! increasing arc length `s`. Along the curve `dt/ds = -kappa n`: `kappa`
//! ([`SurfaceShape::curvature_at`], 1/m) is positive where the curve bends away from
//! its outward normal (a circle seen from outside: 1/R) and 0 on a line. The level
//! set through a point at outward distance `phi` is the parallel curve of radius
//! `rho = 1/kappa + phi` ([`SurfaceShape::level_radius_at`]), so that `Hess(phi) = t
//! t^T / rho`: the velocity-product term of the gap of a point moving with velocity
//! `v` is `v^T Hess(phi) v = v_s^2 / rho`, with `v_s = t . v` (docs/controller.md,
//! section 1).
//!
//! A new shape implements the required methods; the provided ones are built from
//! them (and are what a shipped shape overrides with its closed forms: `Circle`,
//! `Line`).

use super::Shape;
use std::fmt;

/// Where a drawing of a surface must lie.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Region {
    /// The axis-aligned window `[x0, x1, y0, y1]` (m, base frame): a plot's. An
    /// open shape is drawn where it crosses the window.
    Window([f64; 4]),
    /// The arm's reach: an open shape is drawn where it lies within `radius` (m) of
    /// joint 1, and at least `min_half` (m) of arc length either side of the foot
    /// of joint 1 on it.
    Reach {
        /// Distance from joint 1, m.
        radius: f64,
        /// Least half-length either side of the foot of joint 1, m.
        min_half: f64,
    },
}

/// A surface drawn as a polyline (m, base frame).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawing {
    /// The vertices in order of arc length (possibly none: an open shape that
    /// misses the region).
    pub points: Vec<[f64; 2]>,
    /// The last vertex joins the first (a line loop): a closed shape.
    pub closed: bool,
}

impl Drawing {
    /// The vertices as a path to stroke: a closed drawing's first vertex again at
    /// the end.
    pub fn path(&self) -> Vec<[f64; 2]> {
        let mut path = self.points.clone();
        if self.closed {
            path.extend(self.points.first().copied());
        }
        path
    }
}

/// One parameter of a shape (its value as the scenario's `[surface]` table gives it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Parameter {
    /// A number (m, or 1/m, as the shape says).
    Number(f64),
    /// A point or a direction `[x, y]` (base frame).
    Vector([f64; 2]),
}

/// What a shape is, for reports (`flexarm check --json`): its name as in
/// `surface.shape` and its parameters by their scenario keys.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeParameters {
    /// `"circle"`, `"line"`, or a custom shape's name.
    pub shape: &'static str,
    /// `(key, value)` in the order the shape lists them, e.g. `("radius", 0.5)`.
    pub values: Vec<(&'static str, Parameter)>,
}

impl ShapeParameters {
    /// The number of key `key`, if the shape has one.
    pub fn number(&self, key: &str) -> Option<f64> {
        self.values.iter().find_map(|(k, v)| match v {
            Parameter::Number(x) if *k == key => Some(*x),
            _ => None,
        })
    }

    /// The vector of key `key`, if the shape has one.
    pub fn vector(&self, key: &str) -> Option<[f64; 2]> {
        self.values.iter().find_map(|(k, v)| match v {
            Parameter::Vector(x) if *k == key => Some(*x),
            _ => None,
        })
    }
}

/// Step (m of arc length) of the finite difference of the curvature in the provided
/// [`SurfaceShape::follower_acceleration`].
const CURVATURE_RATE_STEP: f64 = 1e-5;

/// Samples of the provided search of [`SurfaceShape::arc_range_within`] along each
/// way (at `radius / 16` each: 256 radii of arc), and of the provided far distance
/// of a closed shape.
const SEARCH_STEPS: usize = 4096;

/// The geometry of a surface, without its free side (which [`super::Surface`]
/// adds). Implement it for a shape of your own and use it through
/// [`Shape::custom`] or [`Shape::Custom`]; `flexarm_core` itself needs no change.
///
/// Every point and vector is in the base frame (m); `p` need not lie on the shape.
/// The required methods are the shape's geometry (level set, curvature, arc length
/// and its inverse, how it is named and moved); the others are provided from them
/// and may be overridden by closed forms (they must then agree to rounding).
/// `tests/custom_surface.rs` builds a parabola this way and checks the plant on it.
///
/// A circle of one's own, through the provided forms, on the general path:
///
/// ```
/// use flexarm_core::constraint::{Parameter, Shape, ShapeParameters, Side, Surface, SurfaceShape};
/// use flexarm_core::model::{ArmParams, Model};
///
/// #[derive(Debug)]
/// struct Hoop {
///     c: [f64; 2],
///     r: f64,
/// }
///
/// impl SurfaceShape for Hoop {
///     fn level_set(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
///         let d = [p[0] - self.c[0], p[1] - self.c[1]];
///         let rho = d[0].hypot(d[1]);
///         (rho - self.r, [d[0] / rho, d[1] / rho])
///     }
///     fn curvature_at(&self, _p: [f64; 2]) -> f64 {
///         1.0 / self.r
///     }
///     fn arc_length(&self, p: [f64; 2]) -> f64 {
///         self.r * (p[1] - self.c[1]).atan2(p[0] - self.c[0])
///     }
///     fn point_at(&self, s: f64) -> [f64; 2] {
///         [self.c[0] + self.r * (s / self.r).cos(), self.c[1] + self.r * (s / self.r).sin()]
///     }
///     fn perimeter(&self) -> Option<f64> {
///         Some(std::f64::consts::TAU * self.r)
///     }
///     fn describe(&self) -> String {
///         format!("hoop of radius {} m", self.r)
///     }
///     fn parameters(&self) -> ShapeParameters {
///         ShapeParameters { shape: "hoop", values: vec![("radius", Parameter::Number(self.r))] }
///     }
///     fn shifted(&self, e: f64) -> Shape {
///         Shape::custom(Hoop { c: self.c, r: self.r + e })
///     }
/// }
///
/// let model = Model::new(ArmParams::choi1998(2)).unwrap();
/// let mine = Surface::new(Shape::custom(Hoop { c: [0.3, 0.2], r: 0.35 }), Side::Outside);
/// let shipped = Surface::new(Shape::Circle { center: [0.3, 0.2], radius: 0.35 }, Side::Outside);
/// let (a, v) = ([0.4, 1.9, 1e-3, -2e-4], [0.5, -0.3, 0.01, 0.0]);
/// let (mut jac, mut g_a) = (vec![0.0; 8], vec![0.0; 4]);
/// let g1 = mine.gap_terms_into(&model, &a, &v, &mut jac, &mut g_a);
/// let g2 = shipped.gap_terms_into(&model, &a, &v, &mut jac, &mut g_a);
/// assert!((g1.g - g2.g).abs() < 1e-15 && (g1.kappa - g2.kappa).abs() < 1e-12);
/// assert_eq!(mine.label(), "surface (hoop)");
/// ```
pub trait SurfaceShape: fmt::Debug + Send + Sync {
    /// `phi(p)`, the outward signed distance of `p` from the shape (m), and its
    /// gradient, the unit outward normal at the foot of `p`.
    fn level_set(&self, p: [f64; 2]) -> (f64, [f64; 2]);

    /// The signed curvature of the shape at the foot of `p`, 1/m: positive where the
    /// shape bends away from its outward normal (1/R on a circle), 0 on a line.
    fn curvature_at(&self, p: [f64; 2]) -> f64;

    /// The arc length of the foot of `p` along the shape, m (increasing along the
    /// outward normal turned by +90 degrees).
    fn arc_length(&self, p: [f64; 2]) -> f64;

    /// The point of the shape at arc length `s` (m): the inverse of
    /// [`SurfaceShape::arc_length`] on the shape.
    fn point_at(&self, s: f64) -> [f64; 2];

    /// The shape in words, without its free side (`flexarm check`, error messages):
    /// e.g. "circle of radius 0.5 m about (0, 0) m".
    fn describe(&self) -> String;

    /// The shape's name and parameters (`flexarm check --json`).
    fn parameters(&self) -> ShapeParameters;

    /// This shape moved by `e` (m) along its outward normal: the surface a
    /// controller believes in when the real one is off by `e`
    /// (`controller.surface_error`). A shape whose parallel curves are not of its
    /// kind returns the nearest of its kind and says so in its documentation (a
    /// translation by `e` times the outward normal at a reference point, say).
    fn shifted(&self, e: f64) -> Shape;

    /// The length of a closed shape (the period of its arc length), m; `None` for an
    /// open shape (unbounded both ways).
    fn perimeter(&self) -> Option<f64> {
        None
    }

    /// The radius of the level set of `phi` through `p` (m), signed as the
    /// curvature: `1 / kappa + phi` (+inf where it is straight).
    #[inline]
    fn level_radius(&self, p: [f64; 2]) -> f64 {
        self.level_radius_at(p, self.level_set(p).0)
    }

    /// [`SurfaceShape::level_radius`] with `phi(p)` already at hand.
    #[inline]
    fn level_radius_at(&self, p: [f64; 2], phi: f64) -> f64 {
        1.0 / self.curvature_at(p) + phi
    }

    /// The velocity-product terms of a point at `p` (outward distance `phi`) moving
    /// with a velocity of components `vn` along the outward normal and `vs` along
    /// the tangent (m/s): `(v^T Hess(phi) v, (dt/dt) . v)`, m/s^2, with `t` the
    /// tangent at the foot: `(vs^2 / rho, -vn vs / rho)`. The first is the curvature
    /// part of the outward distance's second derivative, the second that of the
    /// tangential speed's.
    #[inline]
    fn curvature_terms(&self, p: [f64; 2], phi: f64, vn: f64, vs: f64) -> (f64, f64) {
        let r = self.level_radius_at(p, phi);
        (vs * vs / r, -vn * vs / r)
    }

    /// `v^T Hess(phi) v` (m/s^2) at `p` for a velocity of tangential component `vs`
    /// (m/s), `phi` not at hand: `vs^2 / rho` (the first of
    /// [`SurfaceShape::curvature_terms`], to rounding).
    #[inline]
    fn normal_curvature_term(&self, p: [f64; 2], vs: f64) -> f64 {
        vs * vs / self.level_radius(p)
    }

    /// The acceleration (m/s^2, base frame) of the point at `p` that keeps its
    /// outward distance `phi(p)` while its foot moves along the shape at the
    /// constant arc rate `rate` (m/s): `rate^2 (phi kappa' t - kappa (1 + kappa phi)
    /// n)` (`kappa' = d kappa / ds`; zero on a line, centripetal on a circle). The
    /// provided form takes `kappa'` by a central difference along the shape.
    fn follower_acceleration(&self, p: [f64; 2], rate: f64) -> [f64; 2] {
        let (phi, n) = self.level_set(p);
        let s = self.arc_length(p);
        let h = CURVATURE_RATE_STEP;
        let k = self.curvature_at(p);
        let dk = (self.curvature_at(self.point_at(s + h)) - self.curvature_at(self.point_at(s - h))) / (2.0 * h);
        let (at, an) = (rate * rate * phi * dk, -rate * rate * k * (1.0 + k * phi));
        [at * -n[1] + an * n[0], at * n[0] + an * n[1]]
    }

    /// The arc-length difference `s1 - s0` (m) the shortest way round: wrapped to
    /// (-P/2, P/2] on a closed shape of perimeter P, plain on an open one.
    #[inline]
    fn arc_difference(&self, s1: f64, s0: f64) -> f64 {
        match self.perimeter() {
            Some(period) => {
                let x = (s1 - s0).rem_euclid(period);
                if x > 0.5 * period {
                    x - period
                } else {
                    x
                }
            }
            None => s1 - s0,
        }
    }

    /// The distances of the shape's points from `from` (m), `(near, far)`: `near =
    /// |phi(from)|`; `far` is +inf on an open shape, on a closed one the largest over
    /// 4096 points of the shape (closed forms override).
    fn distance_range(&self, from: [f64; 2]) -> (f64, f64) {
        let near = self.level_set(from).0.abs();
        let far = match self.perimeter() {
            Some(length) => (0..SEARCH_STEPS)
                .map(|k| {
                    let q = self.point_at(length * k as f64 / SEARCH_STEPS as f64);
                    (q[0] - from[0]).hypot(q[1] - from[1])
                })
                .fold(near, f64::max),
            None => f64::INFINITY,
        };
        (near, far)
    }

    /// The arc-length interval `(s0, s1)` (m) of the part of the shape within
    /// `radius` (m) of `from`: what a check must sample. A closed shape gives one
    /// whole turn (about the foot of `from`, closed forms choose their own), an open
    /// one the arc from its first exit of the disc before the foot of `from` to its
    /// first exit after it (a zero-length interval at the foot when the shape misses
    /// the disc). The provided search walks out in steps of `radius / 16` and
    /// bisects the crossing.
    fn arc_range_within(&self, from: [f64; 2], radius: f64) -> (f64, f64) {
        let s0 = self.arc_length(from);
        if let Some(length) = self.perimeter() {
            return (s0 - 0.5 * length, s0 + 0.5 * length);
        }
        let inside = |s: f64| {
            let q = self.point_at(s);
            (q[0] - from[0]).hypot(q[1] - from[1]) <= radius
        };
        if !(radius > 0.0) || !inside(s0) {
            return (s0, s0);
        }
        let h = radius / 16.0;
        let exit = |dir: f64| {
            let mut s = s0;
            for _ in 0..SEARCH_STEPS {
                if !inside(s + dir * h) {
                    break;
                }
                s += dir * h;
            }
            // Bisect between the last point inside (s) and the next step.
            let (mut a, mut b) = (s, s + dir * h);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if inside(m) {
                    a = m;
                } else {
                    b = m;
                }
            }
            a
        };
        (exit(-1.0), exit(1.0))
    }

    /// The shape drawn within `region` with about `vertices` vertices: a closed
    /// shape whole (`vertices` of them, at equal arc length, a line loop); an open
    /// one sampled at equal arc length over its part in the region (see [`Region`]).
    fn drawing(&self, region: &Region, vertices: usize) -> Drawing {
        if let Some(length) = self.perimeter() {
            let n = vertices.max(3);
            let points = (0..n).map(|k| self.point_at(length * k as f64 / n as f64)).collect();
            return Drawing { points, closed: true };
        }
        let n = vertices.max(2);
        let sample = |(lo, hi): (f64, f64)| -> Vec<[f64; 2]> {
            (0..n).map(|k| self.point_at(lo + (hi - lo) * k as f64 / (n - 1) as f64)).collect()
        };
        let points = match *region {
            Region::Reach { radius, min_half } => {
                let (lo, hi) = self.arc_range_within([0.0, 0.0], radius);
                let foot = self.arc_length([0.0, 0.0]);
                sample((lo.min(foot - min_half), hi.max(foot + min_half)))
            }
            Region::Window([x0, x1, y0, y1]) => {
                let centre = [0.5 * (x0 + x1), 0.5 * (y0 + y1)];
                let radius = 0.5 * (x1 - x0).hypot(y1 - y0);
                let within = |q: &[f64; 2]| q[0] >= x0 && q[0] <= x1 && q[1] >= y0 && q[1] <= y1;
                let all = sample(self.arc_range_within(centre, radius));
                match (all.iter().position(within), all.iter().rposition(within)) {
                    (Some(first), Some(last)) => all[first..=last].to_vec(),
                    _ => Vec::new(),
                }
            }
        };
        Drawing { points, closed: false }
    }

    /// The free side as an inequality on the tip, with `cmp` ">=" (outside) or "<="
    /// (inside), e.g. `|tip| >= 0.5 m`.
    fn free_side(&self, cmp: &str) -> String {
        format!("phi(tip) {cmp} 0 m ({})", self.describe())
    }

    /// A short label for plots' legends, e.g. "surface, R = 0.5 m".
    fn label(&self) -> String {
        format!("surface ({})", self.parameters().shape)
    }

    /// The radius of a circle; `None` on other shapes (the log's `radius_error` is
    /// written only where there is one).
    fn radius(&self) -> Option<f64> {
        None
    }
}
