//! The surface interface checked against geometry computed another way: finite
//! differences of the level set and of the arc-length parametrisation, brute-force
//! sampling of the extent, and the trait's provided forms against the shipped
//! shapes' closed forms.

use super::*;

fn circle(center: [f64; 2], radius: f64) -> Surface {
    Surface { shape: Shape::Circle { center, radius }, side: Side::Outside }
}

fn line(point: [f64; 2], angle: f64) -> Surface {
    Surface { shape: Shape::Line { point, normal: [angle.cos(), angle.sin()] }, side: Side::Inside }
}

/// The shipped shapes of these tests: circles about joint 1 and elsewhere, lines.
fn shapes() -> Vec<Surface> {
    vec![circle([0.0, 0.0], 0.5), circle([0.3, 0.2], 0.35), circle([-1.0, 2.0], 3.0), line([0.7, 0.0], 0.0), line([0.2, -0.4], 2.0)]
}

/// Points about the arm's workspace, on no shape in particular.
const POINTS: [[f64; 2]; 5] = [[0.9, 0.3], [0.2, 0.6], [-0.4, -0.1], [0.05, -0.8], [1.3, 1.1]];

/// Only the required methods of `S`: every provided method runs its default.
#[derive(Debug)]
struct Plain<S>(S);

impl<S: SurfaceShape> SurfaceShape for Plain<S> {
    fn level_set(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.0.level_set(p)
    }
    fn curvature_at(&self, p: [f64; 2]) -> f64 {
        self.0.curvature_at(p)
    }
    fn arc_length(&self, p: [f64; 2]) -> f64 {
        self.0.arc_length(p)
    }
    fn point_at(&self, s: f64) -> [f64; 2] {
        self.0.point_at(s)
    }
    fn describe(&self) -> String {
        self.0.describe()
    }
    fn parameters(&self) -> ShapeParameters {
        self.0.parameters()
    }
    fn shifted(&self, e: f64) -> Shape {
        self.0.shifted(e)
    }
    fn perimeter(&self) -> Option<f64> {
        self.0.perimeter()
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn curvature_is_one_over_r_on_a_circle_and_zero_on_a_line() {
    for r in [0.35, 0.5, 3.0] {
        let c = circle([0.3, -0.2], r);
        for p in POINTS {
            assert_eq!(c.curvature_at(p), 1.0 / r);
        }
        // The level set through p is the concentric circle of radius |p - c|.
        assert_eq!(c.shape.level_radius([1.3, -0.2]), 1.0);
    }
    let l = line([0.7, 0.0], 0.4);
    for p in POINTS {
        assert_eq!(l.curvature_at(p), 0.0);
        assert_eq!(l.shape.level_radius(p), f64::INFINITY);
    }
}

#[test]
fn curvature_matches_the_second_derivative_of_the_arc_length_parametrisation() {
    // |x''(s)| along the unit-speed parametrisation, signed by -x'' . n: an
    // independent curvature (point_at alone).
    let h = 1e-4;
    for surface in shapes() {
        for s in [-0.3, 0.1, 0.6] {
            let (xm, x0, xp) = (surface.point_at(s - h), surface.point_at(s), surface.point_at(s + h));
            let acc = [(xp[0] - 2.0 * x0[0] + xm[0]) / (h * h), (xp[1] - 2.0 * x0[1] + xm[1]) / (h * h)];
            let (_, n) = surface.outward_distance(x0);
            let kappa = -(acc[0] * n[0] + acc[1] * n[1]);
            assert!((kappa - surface.curvature_at(x0)).abs() < 1e-6, "{}: {kappa} vs {}", surface.describe(), surface.curvature_at(x0));
            // Unit speed: s is arc length.
            let speed = (xp[0] - xm[0]).hypot(xp[1] - xm[1]) / (2.0 * h);
            assert!((speed - 1.0).abs() < 1e-7, "{speed}");
            assert!(close(surface.arc_length(x0), s, 1e-14), "{} {s}", surface.arc_length(x0));
        }
    }
}

#[test]
fn level_set_gradient_and_curvature_terms_match_finite_differences() {
    let h = 1e-5;
    for surface in shapes() {
        let phi = |p: [f64; 2]| surface.outward_distance(p).0;
        for p in POINTS {
            let (f, n) = surface.outward_distance(p);
            let grad = [(phi([p[0] + h, p[1]]) - phi([p[0] - h, p[1]])) / (2.0 * h), (phi([p[0], p[1] + h]) - phi([p[0], p[1] - h])) / (2.0 * h)];
            assert!((grad[0] - n[0]).abs() < 1e-8 && (grad[1] - n[1]).abs() < 1e-8, "{}: {grad:?} {n:?}", surface.describe());
            assert!((n[0].hypot(n[1]) - 1.0).abs() < 1e-15);
            // The foot lies on the surface, phi away along the normal.
            assert!(phi(surface.foot(p)).abs() < 1e-14);
            // v^T Hess(phi) v by the second difference of phi along v, and the
            // tangent's rate t_dot . v by the first difference of t along v.
            for v in [[0.3, -0.7], [1.1, 0.4]] {
                let at = |e: f64| [p[0] + e * v[0], p[1] + e * v[1]];
                let h2 = 1e-4;
                let hess_fd = (phi(at(h2)) - 2.0 * f + phi(at(-h2))) / (h2 * h2);
                let tangent = |q: [f64; 2]| {
                    let (_, m) = surface.outward_distance(q);
                    [-m[1], m[0]]
                };
                let (tp, tm) = (tangent(at(h)), tangent(at(-h)));
                let tdot_fd = ((tp[0] - tm[0]) * v[0] + (tp[1] - tm[1]) * v[1]) / (2.0 * h);
                let (vn, vs) = (n[0] * v[0] + n[1] * v[1], -n[1] * v[0] + n[0] * v[1]);
                let (hess, tdot) = surface.curvature_terms(p, f, vn, vs);
                assert!((hess - hess_fd).abs() < 1e-6 * (1.0 + hess.abs()), "{}: {hess} vs {hess_fd}", surface.describe());
                assert!((tdot - tdot_fd).abs() < 1e-7 * (1.0 + tdot.abs()), "{}: {tdot} vs {tdot_fd}", surface.describe());
                assert!(close(surface.normal_curvature_term(p, vs), hess, 1e-14));
            }
        }
    }
}

#[test]
fn follower_acceleration_matches_the_second_difference_of_the_parallel_path() {
    // The point phi away from the surface whose foot moves at `rate`: x(t) =
    // point_at(s0 + rate t) + phi n.
    let (h, rate) = (1e-4, 0.3);
    for surface in shapes() {
        for p in POINTS {
            let (phi, _) = surface.outward_distance(p);
            let s0 = surface.arc_length(p);
            let x = |t: f64| {
                let q = surface.point_at(s0 + rate * t);
                let (_, n) = surface.outward_distance(q);
                [q[0] + phi * n[0], q[1] + phi * n[1]]
            };
            let (xm, x0, xp) = (x(-h), x(0.0), x(h));
            let fd = [(xp[0] - 2.0 * x0[0] + xm[0]) / (h * h), (xp[1] - 2.0 * x0[1] + xm[1]) / (h * h)];
            let acc = surface.follower_acceleration(p, rate);
            assert!((acc[0] - fd[0]).abs() < 1e-6 && (acc[1] - fd[1]).abs() < 1e-6, "{}: {acc:?} vs {fd:?}", surface.describe());
        }
    }
}

#[test]
fn drawings_lie_on_the_surface() {
    for surface in shapes() {
        for region in [Region::Window([-0.2, 1.1, -0.9, 1.2]), Region::Reach { radius: 1.2, min_half: 0.2 }] {
            let drawing = surface.drawing(&region, 72);
            assert_eq!(drawing.closed, surface.perimeter().is_some());
            assert!(drawing.points.len() >= 2, "{}", surface.describe());
            for p in &drawing.points {
                assert!(surface.outward_distance(*p).0.abs() < 1e-12, "{}: {p:?}", surface.describe());
            }
            if let Region::Window([x0, x1, y0, y1]) = region {
                if !drawing.closed {
                    // A line's two ends lie on the window's border.
                    for p in &drawing.points {
                        let border = [p[0] - x0, x1 - p[0], p[1] - y0, y1 - p[1]].iter().fold(f64::INFINITY, |m, d| m.min(d.abs()));
                        assert!(border < 1e-12, "{}: {p:?}", surface.describe());
                    }
                }
            }
        }
        // A closed drawing's path returns to its start.
        let path = surface.drawing(&Region::Reach { radius: 1.0, min_half: 0.0 }, 72).path();
        assert_eq!(path.first() == path.last(), surface.perimeter().is_some());
    }
    // A line that misses the window is not drawn there.
    assert!(line([2.0, 0.0], 0.0).drawing(&Region::Window([0.0, 1.0, 0.0, 1.0]), 72).points.is_empty());
}

#[test]
fn extent_matches_brute_force_sampling() {
    for surface in shapes() {
        // The closed forms against the points of the surface sampled at `spacing` m of
        // arc (all round a closed one; an open one's 40 m about arc length 0), which
        // find the extremes to within the spacing.
        let (samples, spacing): (Vec<[f64; 2]>, f64) = match surface.perimeter() {
            Some(length) => ((0..100_000).map(|k| surface.point_at(length * k as f64 / 100_000.0)).collect(), length / 100_000.0),
            None => ((0..400_000).map(|k| surface.point_at(-20.0 + 40.0 * k as f64 / 400_000.0)).collect(), 1e-4),
        };
        for from in [[0.0, 0.0], [0.4, -0.3]] {
            let dist = |q: &[f64; 2]| (q[0] - from[0]).hypot(q[1] - from[1]);
            let (near, far) = surface.distance_range(from);
            let (lo, hi) = samples.iter().map(dist).fold((f64::INFINITY, 0.0f64), |(lo, hi), d| (lo.min(d), hi.max(d)));
            assert!(near <= lo + 1e-12 && lo - near < spacing, "{}: near {near} vs {lo}", surface.describe());
            match surface.perimeter() {
                Some(_) => assert!(far >= hi - 1e-12 && far - hi < spacing, "{}: far {far} vs {hi}", surface.describe()),
                None => assert_eq!(far, f64::INFINITY),
            }
            // The arc-length range within 1.1 m holds every sampled point within it.
            let radius = 1.1;
            let (s0, s1) = surface.arc_range_within(from, radius);
            let h = 1e-4;
            let mut s = s0 - 1.0;
            while s < s1 + 1.0 {
                let q = surface.point_at(s);
                if dist(&q) < radius - 1e-9 {
                    let wrapped = surface.arc_difference(s, s0);
                    assert!((-1e-12..=s1 - s0 + 1e-12).contains(&(if wrapped < 0.0 { wrapped + surface.perimeter().unwrap_or(0.0) } else { wrapped })), "{}: s = {s} outside [{s0}, {s1}]", surface.describe());
                }
                s += h;
            }
            if surface.perimeter().is_none() {
                // An open shape's ends are where it leaves the disc.
                for end in [s0, s1] {
                    assert!((dist(&surface.point_at(end)) - radius).abs() < 1e-12, "{}", surface.describe());
                }
            }
        }
    }
}

#[test]
fn provided_forms_agree_with_the_shipped_closed_forms() {
    for surface in shapes() {
        let plain = Surface { shape: match surface.shape {
            Shape::Circle { center, radius } => Shape::custom(Plain(Circle { center, radius })),
            Shape::Line { point, normal } => Shape::custom(Plain(Line { point, normal })),
            Shape::Custom(_) => unreachable!(),
        }, side: surface.side };
        let what = surface.describe();
        assert_eq!(plain.describe(), what);
        for p in POINTS {
            let (phi, _) = surface.outward_distance(p);
            let (vn, vs) = (0.4, -0.9);
            let (a, b) = (surface.curvature_terms(p, phi, vn, vs), plain.curvature_terms(p, phi, vn, vs));
            assert!(close(a.0, b.0, 1e-12) && close(a.1, b.1, 1e-12), "{what}: {a:?} {b:?}");
            assert!(close(surface.normal_curvature_term(p, vs), plain.normal_curvature_term(p, vs), 1e-12), "{what}");
            let (fa, fb) = (surface.follower_acceleration(p, 0.5), plain.follower_acceleration(p, 0.5));
            assert!((fa[0] - fb[0]).abs() < 1e-9 && (fa[1] - fb[1]).abs() < 1e-9, "{what}: {fa:?} {fb:?}");
            let (da, db) = (surface.distance_range(p), plain.distance_range(p));
            assert!(close(da.0, db.0, 1e-12) && (da.1 == db.1 || (da.1 - db.1).abs() < 1e-6), "{what}: {da:?} {db:?}");
        }
        // An open shape's searched arc range is the closed-form chord.
        if surface.perimeter().is_none() {
            let (a, b) = (surface.arc_range_within([0.1, 0.2], 1.3), plain.arc_range_within([0.1, 0.2], 1.3));
            assert!((a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12, "{what}: {a:?} {b:?}");
        }
        assert_eq!(surface.arc_difference(0.9, -0.4), plain.arc_difference(0.9, -0.4));
        assert_eq!(plain.radius(), None);
        assert_eq!(plain.label(), format!("surface ({})", surface.parameters().shape));
    }
}

#[test]
fn labels_parameters_and_words_of_the_shipped_shapes() {
    assert_eq!(circle([0.0, 0.0], 0.5).label(), "surface, R = 0.5 m");
    assert_eq!(circle([0.3, 0.2], 0.35).label(), "surface, R = 0.35 m about (0.3, 0.2)");
    assert_eq!(line([0.7, 0.0], 0.0).label(), "surface (line)");
    let p = circle([0.3, 0.2], 0.35).parameters();
    assert_eq!((p.shape, p.number("radius"), p.vector("center"), p.vector("point")), ("circle", Some(0.35), Some([0.3, 0.2]), None));
    let p = line([0.7, 0.0], 0.0).parameters();
    assert_eq!((p.shape, p.number("radius"), p.vector("point"), p.vector("normal")), ("line", None, Some([0.7, 0.0]), Some([1.0, 0.0])));
    assert_eq!(circle([0.0, 0.0], 0.5).free_side(), "|tip| >= 0.5 m");
    assert_eq!(line([0.7, 0.0], 0.0).free_side(), "(tip - (0.7, 0)) . (1.000000, 0.000000) <= 0");
    assert_eq!(circle([0.3, 0.2], 0.35).describe(), "circle of radius 0.35 m about (0.3, 0.2) m, free side outside");
    assert_eq!(circle([0.0, 0.0], 0.5).radius(), Some(0.5));
    assert_eq!(line([0.7, 0.0], 0.0).radius(), None);
}

#[test]
fn custom_shapes_compare_by_identity() {
    let a = Shape::custom(Plain(Circle { center: [0.0, 0.0], radius: 0.5 }));
    let b = Shape::custom(Plain(Circle { center: [0.0, 0.0], radius: 0.5 }));
    assert_eq!(a, a);
    assert_ne!(a, b);
    // A custom circle about joint 1 takes the general path, not the fast one.
    assert!(Surface::new(a, Side::Outside).centred().is_none());
    assert!(Surface::new(Circle { center: [0.0, 0.0], radius: 0.5 }, Side::Outside).centred().is_some());
}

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
