//! The surface interface: a shape and its free side, the gap of the tip and its
//! derivatives on every shape.

use super::shape::{Drawing, Region, ShapeParameters, SurfaceShape};
use super::{CentredCircle, Circle, Line};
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

/// The geometry of a surface, without its free side: a shipped shape (its
/// parameters in the variant, its geometry in `circle.rs`, `line.rs`) or one of the
/// user's own ([`SurfaceShape`], through [`Shape::custom`]). Every caller asks the
/// shape through its [`SurfaceShape`] methods (or [`Surface`]'s); the one `match`
/// on it is the dispatch below.
///
/// The enum is `non_exhaustive`: a match outside flexarm-core needs a `_` arm, so
/// that a shape shipped later breaks no caller.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Shape {
    /// A circle of `radius` (m) about `center` (m, base frame); its outward normal
    /// points away from the centre ([`Circle`]).
    Circle {
        /// Centre, m.
        center: [f64; 2],
        /// Radius, m (> 0).
        radius: f64,
    },
    /// The straight line through `point` (m) with the unit outward normal `normal`
    /// ([`Line`]).
    Line {
        /// A point of the line, m.
        point: [f64; 2],
        /// Unit normal, the outward direction.
        normal: [f64; 2],
    },
    /// A shape of the user's own, kept for the program's lifetime (so that a
    /// [`Surface`] stays `Copy`, as the plant's evaluation cache and the laws hold
    /// it by value). Two custom shapes are equal when they are the same object.
    Custom(&'static dyn SurfaceShape),
}

impl Shape {
    /// `shape` as a [`Shape::Custom`]: it is moved to the heap and kept for the rest
    /// of the program (leaked: make a shape once per experiment, not per step). A
    /// `static` shape can be given to [`Shape::Custom`] directly.
    pub fn custom(shape: impl SurfaceShape + 'static) -> Shape {
        Shape::Custom(Box::leak(Box::new(shape)))
    }
}

impl From<Circle> for Shape {
    fn from(c: Circle) -> Self {
        Shape::Circle { center: c.center, radius: c.radius }
    }
}

impl From<Line> for Shape {
    fn from(l: Line) -> Self {
        Shape::Line { point: l.point, normal: l.normal }
    }
}

/// Custom shapes compare by identity (the same object: address and type).
impl PartialEq for dyn SurfaceShape {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other)
    }
}

/// `$body` with `$s` bound to a reference to the shape's geometry: a [`Circle`] or
/// a [`Line`] (static dispatch, inlined: the shipped shapes' arithmetic as written
/// in their files) or the custom shape (dynamic dispatch). A generic function of
/// `S: SurfaceShape + ?Sized` called in `$body` is compiled once per shipped shape,
/// so that a hot path matches on the shape once, not at every call.
macro_rules! dispatch {
    ($shape:expr, $s:ident => $body:expr) => {
        match $shape {
            Shape::Circle { center, radius } => {
                let $s = &Circle { center, radius };
                $body
            }
            Shape::Line { point, normal } => {
                let $s = &Line { point, normal };
                $body
            }
            Shape::Custom($s) => $body,
        }
    };
}

/// The dispatch: every method forwards to the shape's own (none of the provided
/// forms runs on a shape that overrides it).
impl SurfaceShape for Shape {
    #[inline]
    fn level_set(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        dispatch!(*self, s => s.level_set(p))
    }
    #[inline]
    fn curvature_at(&self, p: [f64; 2]) -> f64 {
        dispatch!(*self, s => s.curvature_at(p))
    }
    #[inline]
    fn arc_length(&self, p: [f64; 2]) -> f64 {
        dispatch!(*self, s => s.arc_length(p))
    }
    #[inline]
    fn point_at(&self, arc: f64) -> [f64; 2] {
        dispatch!(*self, s => s.point_at(arc))
    }
    fn describe(&self) -> String {
        dispatch!(*self, s => s.describe())
    }
    fn parameters(&self) -> ShapeParameters {
        dispatch!(*self, s => s.parameters())
    }
    fn shifted(&self, e: f64) -> Shape {
        dispatch!(*self, s => s.shifted(e))
    }
    #[inline]
    fn perimeter(&self) -> Option<f64> {
        dispatch!(*self, s => s.perimeter())
    }
    #[inline]
    fn level_radius(&self, p: [f64; 2]) -> f64 {
        dispatch!(*self, s => s.level_radius(p))
    }
    #[inline]
    fn level_radius_at(&self, p: [f64; 2], phi: f64) -> f64 {
        dispatch!(*self, s => s.level_radius_at(p, phi))
    }
    #[inline]
    fn curvature_terms(&self, p: [f64; 2], phi: f64, vn: f64, vs: f64) -> (f64, f64) {
        dispatch!(*self, s => s.curvature_terms(p, phi, vn, vs))
    }
    #[inline]
    fn normal_curvature_term(&self, p: [f64; 2], vs: f64) -> f64 {
        dispatch!(*self, s => s.normal_curvature_term(p, vs))
    }
    #[inline]
    fn follower_acceleration(&self, p: [f64; 2], rate: f64) -> [f64; 2] {
        dispatch!(*self, s => s.follower_acceleration(p, rate))
    }
    #[inline]
    fn arc_difference(&self, s1: f64, s0: f64) -> f64 {
        dispatch!(*self, s => s.arc_difference(s1, s0))
    }
    fn distance_range(&self, from: [f64; 2]) -> (f64, f64) {
        dispatch!(*self, s => s.distance_range(from))
    }
    fn arc_range_within(&self, from: [f64; 2], radius: f64) -> (f64, f64) {
        dispatch!(*self, s => s.arc_range_within(from, radius))
    }
    fn drawing(&self, region: &Region, vertices: usize) -> Drawing {
        dispatch!(*self, s => s.drawing(region, vertices))
    }
    fn free_side(&self, cmp: &str) -> String {
        dispatch!(*self, s => s.free_side(cmp))
    }
    fn label(&self) -> String {
        dispatch!(*self, s => s.label())
    }
    fn radius(&self) -> Option<f64> {
        dispatch!(*self, s => s.radius())
    }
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
    /// The surface of `shape` free on `side`.
    pub fn new(shape: impl Into<Shape>, side: Side) -> Self {
        Self { shape: shape.into(), side }
    }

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

    /// This surface moved by `e` (m) along its outward normal
    /// ([`SurfaceShape::shifted`]: a circle's radius grows by `e`, a line's point
    /// moves by `e n`). The surface a controller believes in when the real one is
    /// off by `e` (`controller.surface_error`); `shifted(0.0)` is the surface
    /// itself, to the bit.
    pub fn shifted(&self, e: f64) -> Surface {
        if e == 0.0 {
            return *self;
        }
        Surface { shape: self.shape.shifted(e), side: self.side }
    }

    /// `phi` of the shape at the point `p` (m: outward signed distance) and its
    /// unit gradient (the outward normal at the foot of `p`).
    #[inline]
    pub fn outward_distance(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.shape.level_set(p)
    }

    /// The signed distance of the point `p` from the surface, m: >= 0 on the free side.
    #[inline]
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.side.sign() * self.outward_distance(p).0
    }

    /// The foot of `p` on the surface, m: `p - phi(p) n`.
    #[inline]
    pub fn foot(&self, p: [f64; 2]) -> [f64; 2] {
        let (phi, n) = self.outward_distance(p);
        [p[0] - phi * n[0], p[1] - phi * n[1]]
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
        self.shape.arc_length(p)
    }

    /// The point of the surface at arc length `s` (m), the inverse of
    /// [`Surface::arc_length`] on the surface.
    #[inline]
    pub fn point_at(&self, s: f64) -> [f64; 2] {
        self.shape.point_at(s)
    }

    /// The arc-length difference `s1 - s0` (m) the shortest way round: wrapped to
    /// (-pi R, pi R] on a circle, plain on a line.
    #[inline]
    pub fn arc_difference(&self, s1: f64, s0: f64) -> f64 {
        self.shape.arc_difference(s1, s0)
    }

    /// The length of a closed surface (2 pi R on a circle), m; `None` on an open one.
    #[inline]
    pub fn perimeter(&self) -> Option<f64> {
        self.shape.perimeter()
    }

    /// Curvature of the shape, 1/m (1/R for a circle, 0 for a line): the curvature
    /// at arc length 0 on a shape whose curvature varies.
    #[deprecated(note = "the curvature of a general shape varies: use `Surface::curvature_at`")]
    pub fn curvature(&self) -> f64 {
        self.curvature_at(self.point_at(0.0))
    }

    /// The signed curvature at the foot of `p`, 1/m (1/R on a circle, 0 on a line;
    /// [`SurfaceShape::curvature_at`]).
    #[inline]
    pub fn curvature_at(&self, p: [f64; 2]) -> f64 {
        self.shape.curvature_at(p)
    }

    /// The curvature terms of a point at `p` (outward distance `phi`) moving with a
    /// velocity of components `vn` along the outward normal and `vs` along the
    /// tangent: `(v^T Hess(phi) v, (dt/dt) . v)`, m/s^2 (zero on a line;
    /// [`SurfaceShape::curvature_terms`]). Without the side's sign.
    #[inline]
    pub fn curvature_terms(&self, p: [f64; 2], phi: f64, vn: f64, vs: f64) -> (f64, f64) {
        self.shape.curvature_terms(p, phi, vn, vs)
    }

    /// `v^T Hess(phi) v` at `p` for a velocity of tangential component `vs`, m/s^2:
    /// `vs^2 / |p - c|` on a circle, 0 on a line ([`SurfaceShape::normal_curvature_term`]).
    /// Without the side's sign.
    #[inline]
    pub fn normal_curvature_term(&self, p: [f64; 2], vs: f64) -> f64 {
        self.shape.normal_curvature_term(p, vs)
    }

    /// The acceleration (m/s^2) of the point at `p` that keeps its distance from the
    /// surface while its foot slides along it at the arc rate `rate` (m/s)
    /// ([`SurfaceShape::follower_acceleration`]).
    #[inline]
    pub fn follower_acceleration(&self, p: [f64; 2], rate: f64) -> [f64; 2] {
        self.shape.follower_acceleration(p, rate)
    }

    /// Distances of the surface's points from `from`, `(near, far)`, m (far = +inf
    /// on an open shape; [`SurfaceShape::distance_range`]).
    pub fn distance_range(&self, from: [f64; 2]) -> (f64, f64) {
        self.shape.distance_range(from)
    }

    /// The arc-length interval (m) of the part of the surface within `radius` of
    /// `from` (a closed shape whole; [`SurfaceShape::arc_range_within`]).
    pub fn arc_range_within(&self, from: [f64; 2], radius: f64) -> (f64, f64) {
        self.shape.arc_range_within(from, radius)
    }

    /// The surface drawn within `region` with about `vertices` vertices (a circle
    /// whole, as a line loop; a line as a segment; [`SurfaceShape::drawing`]).
    pub fn drawing(&self, region: &Region, vertices: usize) -> Drawing {
        self.shape.drawing(region, vertices)
    }

    /// A closed surface drawn whole with `vertices` vertices (a line loop), `None`
    /// for an open one (which a plot draws within its window, [`Surface::drawing`]).
    pub fn outline(&self, vertices: usize) -> Option<Drawing> {
        self.perimeter().map(|_| self.drawing(&Region::Reach { radius: f64::INFINITY, min_half: 0.0 }, vertices))
    }

    /// A short label for plots' legends: "surface, R = 0.5 m", "surface (line)".
    pub fn label(&self) -> String {
        self.shape.label()
    }

    /// The shape's name and parameters by their scenario keys (`flexarm check --json`).
    pub fn parameters(&self) -> ShapeParameters {
        self.shape.parameters()
    }

    /// The radius of a circle; `None` on other shapes (then the log has no
    /// `radius_error`).
    pub fn radius(&self) -> Option<f64> {
        self.shape.radius()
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
    /// with `Hess(phi) = t t^T / rho` ([`SurfaceShape::curvature_terms`]: `(I - n
    /// n^T) / |x - c|` on a circle, zero on a line). Allocates nothing.
    pub fn gap_terms_general_into(&self, model: &Model, a: &[f64], v: &[f64], jac: &mut [f64], g_a: &mut [f64]) -> Gap {
        // One match for the whole path (the shape's terms inlined in each arm).
        dispatch!(self.shape, shape => general_gap_terms(shape, self.side, model, a, v, jac, g_a))
    }

    /// [`Surface::gap_terms_general_into`], through the fast path of
    /// [`CentredCircle`] on a circle about joint 1 (then `jac` is left untouched).
    #[inline]
    pub fn gap_terms_into(&self, model: &Model, a: &[f64], v: &[f64], jac: &mut [f64], g_a: &mut [f64]) -> Gap {
        match self.centred() {
            Some(c) => {
                let (s2, c2) = a[1].sin_cos();
                c.gap_terms_trig(model, s2, c2, model.tip_deflection(a), model.tip_shortening(a)).gap_into(model, &c, a, v, g_a)
            }
            None => self.gap_terms_general_into(model, a, v, jac, g_a),
        }
    }

    /// The gap gradient `G` (length d) into `g_a` and the gap; `jac` is scratch (2 x d).
    pub fn gap_gradient_into(&self, model: &Model, a: &[f64], jac: &mut [f64], g_a: &mut [f64]) -> f64 {
        match self.centred() {
            Some(c) => {
                let t = c.gap_terms(model, a);
                t.gradient_into(model, &c, a, g_a);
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

    /// Radius error `|tip - c| - R` (m) on a circle; `None` on other shapes.
    pub fn radius_error(&self, model: &Model, a: &[f64]) -> Option<f64> {
        self.radius().map(|_| self.outward_distance(model.tip_position(a)).0)
    }

    /// The free side as an inequality on the tip, e.g. `|tip| >= 0.5 m` or
    /// `(tip - (0.7, 0)) . (1, 0) <= 0`.
    pub fn free_side(&self) -> String {
        let cmp = match self.side {
            Side::Outside => ">=",
            Side::Inside => "<=",
        };
        self.shape.free_side(cmp)
    }

    /// What `flexarm check` and the docs say the surface is, in words.
    pub fn describe(&self) -> String {
        let side = match self.side {
            Side::Outside => "outside",
            Side::Inside => "inside",
        };
        format!("{}, free side {side}", self.shape.describe())
    }
}

/// [`Surface::gap_terms_general_into`] for one shape (compiled for each shipped
/// shape).
#[inline(always)]
fn general_gap_terms<S: SurfaceShape + ?Sized>(shape: &S, side: Side, model: &Model, a: &[f64], v: &[f64], jac: &mut [f64], g_a: &mut [f64]) -> Gap {
    let d = model.dof();
    let (tip, bias) = model.tip_terms_into(a, v, jac);
    let (phi, n) = shape.level_set(tip);
    let s = side.sign();
    let mut vt = [0.0; 2];
    for i in 0..d {
        g_a[i] = s * (n[0] * jac[i] + n[1] * jac[d + i]);
        vt[0] += jac[i] * v[i];
        vt[1] += jac[d + i] * v[i];
    }
    let vn = n[0] * vt[0] + n[1] * vt[1];
    let vs = -n[1] * vt[0] + n[0] * vt[1];
    let (hess, _) = shape.curvature_terms(tip, phi, vn, vs);
    Gap { g: s * phi, g_dot: s * vn, kappa: s * (hess + n[0] * bias[0] + n[1] * bias[1]), tangent_speed: vs }
}

impl From<CentredCircle> for Surface {
    fn from(c: CentredCircle) -> Self {
        Surface::centred_circle(c.radius, c.side)
    }
}
