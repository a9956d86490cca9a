//! A surface of the user's own, built through the public path only (the
//! `SurfaceShape` trait and `Shape::custom`; nothing in flexarm-core knows it): a
//! parabola, with its own closed-form signed distance (the foot from the cubic of
//! the nearest point), curvature and arc length. The plant on it is checked against
//! physics: the gap terms against finite differences of the parabola's own signed
//! distance at random states, the contact force holding the tip on it while it
//! slides over changing curvature (the gap within the projection tolerance), and the
//! energy balance closing, its residual falling with the integrator's tolerance.

use flexarm::constraint::{Parameter, Region, Shape, ShapeParameters, Side, Surface, SurfaceShape};
use flexarm::contact::{tangent_terms_into, ContactLaw};
use flexarm::control::external::External;
use flexarm::control::task::{rigid_ik, rigid_tip_jacobian};
use flexarm::control::LambdaForm;
use flexarm::integrate::{IntegratorKind, IntegratorOptions};
use flexarm::model::{ArmParams, Model};
use flexarm::sim::{Log, Simulator, SurfaceContact, PROJECTION_TOLERANCE};

#[path = "support/rng.rs"]
mod rng;
use rng::Rng;

/// The parabola `eta = c xi^2` in the frame of its vertex: `eta` along the unit
/// `axis` (the side it opens to, its inside), `xi` along the axis turned by -90
/// degrees, so that (xi, eta) is right-handed. Its outward normal points away from
/// the inside (at the vertex: `-axis`), so its curvature `2 c / (1 + 4 c^2 xi^2)^1.5`
/// is positive, like a circle's seen from outside.
#[derive(Clone, Copy, Debug)]
struct Parabola {
    vertex: [f64; 2],
    axis: [f64; 2],
    c: f64,
}

impl Parabola {
    /// The unit along xi.
    fn w(&self) -> [f64; 2] {
        [self.axis[1], -self.axis[0]]
    }

    /// `(xi, eta)` of the point `p`.
    fn local(&self, p: [f64; 2]) -> (f64, f64) {
        let (d, w, u) = ([p[0] - self.vertex[0], p[1] - self.vertex[1]], self.w(), self.axis);
        (d[0] * w[0] + d[1] * w[1], d[0] * u[0] + d[1] * u[1])
    }

    /// The point of the parabola at `xi`.
    fn at(&self, xi: f64) -> [f64; 2] {
        let (w, u, eta) = (self.w(), self.axis, self.c * xi * xi);
        [self.vertex[0] + xi * w[0] + eta * u[0], self.vertex[1] + xi * w[1] + eta * u[1]]
    }

    /// The unit outward normal at `xi`: `(2 c xi w - u) / sqrt(1 + 4 c^2 xi^2)`.
    fn normal(&self, xi: f64) -> [f64; 2] {
        let (w, u, k) = (self.w(), self.axis, 2.0 * self.c * xi);
        let norm = k.hypot(1.0);
        [(k * w[0] - u[0]) / norm, (k * w[1] - u[1]) / norm]
    }

    /// `xi` of the foot of `p`: the real root of `d/dxi |p - at(xi)|^2 / 2 = 0`,
    /// the cubic `xi^3 + P xi + Q = 0` with `P = (1 - 2 c eta_p) / (2 c^2)`, `Q =
    /// -xi_p / (2 c^2)`, by Cardano (one real root) or the trigonometric form (three:
    /// the nearest), polished by two Newton steps.
    fn foot(&self, p: [f64; 2]) -> f64 {
        let (xp, ep) = self.local(p);
        let c2 = 2.0 * self.c * self.c;
        let (pp, qq) = ((1.0 - 2.0 * self.c * ep) / c2, -xp / c2);
        let disc = 0.25 * qq * qq + pp * pp * pp / 27.0;
        let mut xi = if disc >= 0.0 {
            let r = disc.sqrt();
            (-0.5 * qq + r).cbrt() + (-0.5 * qq - r).cbrt()
        } else {
            let m = 2.0 * (-pp / 3.0).sqrt();
            let theta = ((3.0 * qq / (pp * m)).clamp(-1.0, 1.0)).acos() / 3.0;
            let dist = |x: f64| {
                let q = self.at(x);
                (q[0] - p[0]).hypot(q[1] - p[1])
            };
            (0..3).map(|k| m * (theta - 2.0 * std::f64::consts::PI * k as f64 / 3.0).cos()).min_by(|a, b| dist(*a).total_cmp(&dist(*b))).unwrap()
        };
        for _ in 0..2 {
            let f = xi * xi * xi + pp * xi + qq;
            let df = 3.0 * xi * xi + pp;
            if df != 0.0 {
                xi -= f / df;
            }
        }
        xi
    }

    /// Arc length from the vertex to `xi`: `xi/2 sqrt(1 + 4 c^2 xi^2) + asinh(2 c
    /// xi) / (4 c)`.
    fn arc(&self, xi: f64) -> f64 {
        let k = 2.0 * self.c * xi;
        0.5 * xi * k.hypot(1.0) + k.asinh() / (4.0 * self.c)
    }
}

impl SurfaceShape for Parabola {
    fn level_set(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let xi = self.foot(p);
        let (q, n) = (self.at(xi), self.normal(xi));
        // p - foot is along the normal: its projection is the signed distance.
        ((p[0] - q[0]) * n[0] + (p[1] - q[1]) * n[1], n)
    }

    fn curvature_at(&self, p: [f64; 2]) -> f64 {
        let k = 2.0 * self.c * self.foot(p);
        2.0 * self.c / (1.0 + k * k).powf(1.5)
    }

    fn arc_length(&self, p: [f64; 2]) -> f64 {
        self.arc(self.foot(p))
    }

    /// The inverse of the arc length by Newton's method (`d arc / d xi = sqrt(1 +
    /// 4 c^2 xi^2)`), from `xi = s`.
    fn point_at(&self, s: f64) -> [f64; 2] {
        let mut xi = s;
        for _ in 0..100 {
            let step = (self.arc(xi) - s) / (2.0 * self.c * xi).hypot(1.0);
            xi -= step;
            if step.abs() <= 1e-16 * (1.0 + xi.abs()) {
                break;
            }
        }
        self.at(xi)
    }

    fn describe(&self) -> String {
        format!("parabola with vertex ({}, {}) m opening along ({}, {}), c = {} 1/m", self.vertex[0], self.vertex[1], self.axis[0], self.axis[1], self.c)
    }

    fn parameters(&self) -> ShapeParameters {
        ShapeParameters {
            shape: "parabola",
            values: vec![("vertex", Parameter::Vector(self.vertex)), ("axis", Parameter::Vector(self.axis)), ("c", Parameter::Number(self.c))],
        }
    }

    /// A translation by `e` along the outward normal at the vertex (the parallel
    /// curve of a parabola is not a parabola).
    fn shifted(&self, e: f64) -> Shape {
        Shape::custom(Parabola { vertex: [self.vertex[0] - e * self.axis[0], self.vertex[1] - e * self.axis[1]], ..*self })
    }
}

/// The wall-like parabola of these tests: vertex 0.75 m from joint 1 on +X, opening
/// away from the arm, curvature 2 1/m at the vertex (radius 0.5 m), free on the
/// arm's side.
const PARABOLA: Parabola = Parabola { vertex: [0.75, 0.0], axis: [1.0, 0.0], c: 1.0 };

fn surface() -> Surface {
    static SHAPE: Parabola = PARABOLA;
    Surface::new(Shape::Custom(&SHAPE), Side::Outside)
}

/// The arm with its rigid tip at the point of the parabola at `xi`, moved `offset`
/// (m) along its outward normal, elbow up.
fn arm_at(model: &Model, xi: f64, offset: f64) -> Vec<f64> {
    let (q, n) = (PARABOLA.at(xi), PARABOLA.normal(xi));
    let (theta, reachable) = rigid_ik(model, [q[0] + offset * n[0], q[1] + offset * n[1]], 1.0);
    assert!(reachable);
    let mut a = vec![0.0; model.dof()];
    a[..2].copy_from_slice(&theta);
    a
}

#[test]
fn the_parabola_is_its_own_signed_distance() {
    // The closed forms of the test shape against its parametrisation: the foot's
    // point is on the curve and nearest (against a dense scan), the curvature is
    // |x''(s)|, the arc length inverts point_at.
    let shape = PARABOLA;
    let mut rng = Rng(7);
    for _ in 0..200 {
        // Beyond x = 1.25 m, about the axis, three normals meet (the evolute).
        let p = [rng.uniform(0.3, 1.6), rng.uniform(-0.6, 0.6)];
        let (phi, n) = shape.level_set(p);
        let xi = shape.foot(p);
        let q = shape.at(xi);
        assert!(((p[0] - q[0]).hypot(p[1] - q[1]) - phi.abs()).abs() < 1e-12);
        assert!((n[0].hypot(n[1]) - 1.0).abs() < 1e-15);
        // A scan of xi in [-2, 2] by 5e-4, refined by 1e-7 about its best.
        let dist = |x: f64| {
            let r = shape.at(x);
            (r[0] - p[0]).hypot(r[1] - p[1])
        };
        let coarse = (-4000..=4000).map(|k| k as f64 * 5e-4).min_by(|a, b| dist(*a).total_cmp(&dist(*b))).unwrap();
        let scan = (-10_000..=10_000).map(|k| dist(coarse + k as f64 * 1e-7)).fold(f64::INFINITY, f64::min);
        assert!(phi.abs() <= scan + 1e-12 && scan - phi.abs() < 1e-7, "{p:?}: {phi} vs {scan}");
        // Outside (the arm's side, towards -X at the vertex) is positive.
        let (xp, ep) = shape.local(p);
        assert_eq!(phi > 0.0, ep < shape.c * xp * xp);
    }
    let h = 1e-4;
    for s in [-0.4, -0.1, 0.0, 0.2, 0.5] {
        let (xm, x0, xp) = (shape.point_at(s - h), shape.point_at(s), shape.point_at(s + h));
        assert!((shape.arc_length(x0) - s).abs() < 1e-14 && shape.level_set(x0).0.abs() < 1e-14);
        let acc = [(xp[0] - 2.0 * x0[0] + xm[0]) / (h * h), (xp[1] - 2.0 * x0[1] + xm[1]) / (h * h)];
        let (_, n) = shape.level_set(x0);
        assert!((-(acc[0] * n[0] + acc[1] * n[1]) - shape.curvature_at(x0)).abs() < 1e-6, "s = {s}");
        assert!(((xp[0] - xm[0]).hypot(xp[1] - xm[1]) / (2.0 * h) - 1.0).abs() < 1e-7);
    }
}

#[test]
fn gap_terms_match_finite_differences_of_the_shapes_own_distance() {
    let model = Model::new(ArmParams::choi1998(2)).unwrap();
    let surface = surface();
    let d = model.dof();
    // g(a) from the parabola itself, not through the surface interface.
    let g = |a: &[f64]| PARABOLA.level_set(model.tip_position(a)).0;
    let arc = |a: &[f64]| PARABOLA.arc_length(model.tip_position(a));
    let shifted = |a: &[f64], dir: &[f64], e: f64| a.iter().zip(dir).map(|(x, y)| x + e * y).collect::<Vec<f64>>();
    let mut rng = Rng(0x5eed);
    let (mut jac, mut g_a, mut t_a) = (vec![0.0; 2 * d], vec![0.0; d], vec![0.0; d]);
    for _ in 0..50 {
        // A state near the parabola, bent and moving.
        let mut a = arm_at(&model, rng.uniform(-0.3, 0.3), rng.uniform(-0.02, 0.02));
        for x in &mut a[2..] {
            *x = rng.uniform(-5e-3, 5e-3);
        }
        let v: Vec<f64> = (0..d).map(|i| if i < 2 { rng.uniform(-1.0, 1.0) } else { rng.uniform(-0.05, 0.05) }).collect();
        let gap = surface.gap_terms_into(&model, &a, &v, &mut jac, &mut g_a);
        assert!((gap.g - g(&a)).abs() < 1e-15);
        assert_eq!(surface.gap(&model, &a), gap.g);
        // G by central differences, coordinate by coordinate.
        let h = 1e-6;
        for i in 0..d {
            let mut e = vec![0.0; d];
            e[i] = 1.0;
            let fd = (g(&shifted(&a, &e, h)) - g(&shifted(&a, &e, -h))) / (2.0 * h);
            assert!((g_a[i] - fd).abs() < 1e-7 * (1.0 + fd.abs()), "G[{i}] {} vs {fd}", g_a[i]);
        }
        // g_dot = G v; kappa = d^2/de^2 g(a + e v) (a_ddot = 0); the tangent speed.
        let g_dot_fd = (g(&shifted(&a, &v, h)) - g(&shifted(&a, &v, -h))) / (2.0 * h);
        assert!((gap.g_dot - g_dot_fd).abs() < 1e-7 * (1.0 + g_dot_fd.abs()), "{} vs {g_dot_fd}", gap.g_dot);
        let h2 = 1e-4;
        let kappa_fd = (g(&shifted(&a, &v, h2)) - 2.0 * g(&a) + g(&shifted(&a, &v, -h2))) / (h2 * h2);
        assert!((gap.kappa - kappa_fd).abs() < 1e-5 * (1.0 + kappa_fd.abs()), "kappa {} vs {kappa_fd}", gap.kappa);
        // The tangent speed is the tip's velocity (by differences) along the tangent;
        // the foot's arc length runs at it over 1 + kappa phi (the parallel curve).
        let (tp, tm) = (model.tip_position(&shifted(&a, &v, h)), model.tip_position(&shifted(&a, &v, -h)));
        let (_, n) = PARABOLA.level_set(model.tip_position(&a));
        let vs_fd = (-n[1] * (tp[0] - tm[0]) + n[0] * (tp[1] - tm[1])) / (2.0 * h);
        assert!((gap.tangent_speed - vs_fd).abs() < 1e-7 * (1.0 + vs_fd.abs()), "{} vs {vs_fd}", gap.tangent_speed);
        let arc_rate = (arc(&shifted(&a, &v, h)) - arc(&shifted(&a, &v, -h))) / (2.0 * h);
        let k = PARABOLA.curvature_at(model.tip_position(&a));
        assert!((arc_rate * (1.0 + k * gap.g) - vs_fd).abs() < 1e-7 * (1.0 + vs_fd.abs()), "{arc_rate} vs {vs_fd}");
        // The friction path's tangential row: the same gap, and kappa_t = d/de (T(a
        // + e v) v).
        let tt = tangent_terms_into(&model, &surface, &a, &v, &mut jac, &mut g_a, &mut t_a);
        assert!((tt.gap.kappa - gap.kappa).abs() < 1e-12 * (1.0 + gap.kappa.abs()));
        assert!((tt.arc_length - arc(&a)).abs() < 1e-15);
        let row = |b: &[f64]| {
            let mut t = vec![0.0; d];
            tangent_terms_into(&model, &surface, b, &v, &mut jac.clone(), &mut g_a.clone(), &mut t);
            t.iter().zip(&v).map(|(x, y)| x * y).sum::<f64>()
        };
        let kt_fd = (row(&shifted(&a, &v, h)) - row(&shifted(&a, &v, -h))) / (2.0 * h);
        assert!((tt.kappa_t - kt_fd).abs() < 1e-6 * (1.0 + kt_fd.abs()), "kappa_t {} vs {kt_fd}", tt.kappa_t);
    }
}

/// The arm on the parabola with its tip sliding along it at 0.3 m/s, pressed on by
/// constant joint torques `J_R^T (-F_n n)` (F_n = 3 N at the start), for `duration`
/// s at `rtol`: the log (the modes lightly damped, ratio 0.05).
fn pressed_slide(rtol: f64, duration: f64) -> Log {
    let mut params = ArmParams::choi1998(2);
    params.damping_ratio = 0.05;
    let model = Model::new(params).unwrap();
    let a = arm_at(&model, -0.2, 0.0);
    let (n, t) = surface().frame(model.tip_position(&a));
    let (_, j) = rigid_tip_jacobian(&model, [a[0], a[1]]);
    // Joint rates that move the (undeformed) tip at `speed` along the tangent.
    let speed = 0.3;
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let mut v = vec![0.0; model.dof()];
    v[0] = speed * (j[1][1] * t[0] - j[0][1] * t[1]) / det;
    v[1] = speed * (-j[1][0] * t[0] + j[0][0] * t[1]) / det;
    let f = [-3.0 * n[0], -3.0 * n[1]];
    let tau = [j[0][0] * f[0] + j[1][0] * f[1], j[0][1] * f[0] + j[1][1] * f[1]];
    let opts = IntegratorOptions { rtol, atol: 1e-2 * rtol, dt: 1e-3, ..Default::default() };
    let mut sim = Simulator::from_parts(model, IntegratorKind::Rk45, &opts, &a, &v, duration, 1e-3, 1e-3).unwrap();
    sim.set_surface(Some(SurfaceContact { surface: surface(), law: ContactLaw::Rigid { restitution: 0.0 } })).unwrap();
    sim.set_control(Box::new(External::new(LambdaForm::Cartesian)), false).unwrap();
    while !sim.finished() {
        sim.step_with_torque(tau).unwrap();
    }
    sim.take_log()
}

#[test]
fn the_contact_force_holds_the_tip_on_the_parabola_and_the_energy_balance_closes() {
    let log = pressed_slide(1e-10, 0.6);
    // The torques act at the joints: the beam first rings and the tip bounces once
    // (touch, release, touch); from the last touch on it stays on the parabola.
    let touches: Vec<usize> = (0..log.len()).filter(|&i| log.in_contact[i] && (i == 0 || !log.in_contact[i - 1])).collect();
    let touch = *touches.last().expect("the tip touches the parabola");
    assert!(touches.len() <= 2 && log.t[touch] < 0.05, "touches at {:?} s", touches.iter().map(|&i| log.t[i]).collect::<Vec<_>>());
    for i in touch..log.len() {
        assert!(log.in_contact[i], "released again at t = {}", log.t[i]);
        assert!(log.gap[i].abs() <= PROJECTION_TOLERANCE, "gap {} m at t = {}", log.gap[i], log.t[i]);
        assert!(log.normal_force[i] > 0.0, "normal force {} N at t = {}", log.normal_force[i], log.t[i]);
        // The gap the log holds is the parabola's own distance of the logged tip.
        let tip = [log.tip[2 * i], log.tip[2 * i + 1]];
        assert!((log.gap[i] - PARABOLA.level_set(tip).0).abs() < 1e-15);
    }
    // The tip slid along the parabola (through its vertex) over changing curvature.
    let s = |i: usize| PARABOLA.arc_length([log.tip[2 * i], log.tip[2 * i + 1]]);
    let (k0, k1) = (PARABOLA.curvature_at([log.tip[0], log.tip[1]]), PARABOLA.curvature_at([log.tip[2 * (log.len() - 1)], log.tip[2 * log.len() - 1]]));
    assert!(s(log.len() - 1) - s(0) > 0.05, "slid {} m", s(log.len() - 1) - s(0));
    assert!((k1 - k0).abs() > 0.1, "curvature {k0} -> {k1} 1/m");
    // The energy balance closes to the integrator's error, and falls with rtol.
    let h0 = log.energy[0];
    let scale = (0..log.len()).map(|i| (log.energy[i] - h0).abs().max(log.work_torque[i].abs())).fold(0.0, f64::max);
    let residual = |l: &Log| l.residual.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    let coarse = pressed_slide(1e-7, 0.6);
    println!("scale {scale:e} J; residual {:e} J at rtol 1e-10, {:e} J at 1e-7", residual(&log), residual(&coarse));
    assert!(residual(&log) < 1e-9 * scale, "{:e} vs {scale:e}", residual(&log));
    assert!(100.0 * residual(&log) < residual(&coarse));
}

#[test]
fn the_interface_of_a_custom_shape_works_from_its_required_methods() {
    let surface = surface();
    // Words and parameters.
    assert_eq!(surface.label(), "surface (parabola)");
    assert_eq!(surface.parameters().vector("vertex"), Some([0.75, 0.0]));
    assert_eq!(surface.radius(), None);
    assert!(surface.describe().starts_with("parabola with vertex (0.75, 0) m") && surface.describe().ends_with("free side outside"));
    // Drawings lie on the parabola, within the region.
    for region in [Region::Window([0.4, 1.2, -0.6, 0.6]), Region::Reach { radius: 1.2, min_half: 0.2 }] {
        let drawing = surface.drawing(&region, 200);
        assert!(!drawing.closed && drawing.points.len() >= 100, "{region:?}: {} points", drawing.points.len());
        for p in &drawing.points {
            assert!(PARABOLA.level_set(*p).0.abs() < 1e-12, "{p:?}");
            match region {
                Region::Window([x0, x1, y0, y1]) => assert!(p[0] >= x0 && p[0] <= x1 && p[1] >= y0 && p[1] <= y1),
                Region::Reach { radius, .. } => assert!(p[0].hypot(p[1]) <= radius + 1e-9),
            }
        }
    }
    // The extent against brute-force sampling of the parabola.
    let samples: Vec<(f64, [f64; 2])> = (-30_000..=30_000).map(|k| k as f64 * 1e-4).map(|s| (s, PARABOLA.point_at(s))).collect();
    for from in [[0.0, 0.0], [0.5, 0.3]] {
        let dist = |p: &[f64; 2]| (p[0] - from[0]).hypot(p[1] - from[1]);
        let (near, far) = surface.distance_range(from);
        let lo = samples.iter().map(|(_, p)| dist(p)).fold(f64::INFINITY, f64::min);
        assert!(near <= lo + 1e-12 && lo - near < 1e-6 && far == f64::INFINITY, "{near} vs {lo}");
        let radius = 1.0;
        let (s0, s1) = surface.arc_range_within(from, radius);
        let within: Vec<f64> = samples.iter().filter(|(_, p)| dist(p) <= radius).map(|(s, _)| *s).collect();
        let (first, last) = (within[0], within[within.len() - 1]);
        assert!((s0 - first).abs() < 2e-4 && (s1 - last).abs() < 2e-4, "[{s0}, {s1}] vs [{first}, {last}]");
        assert!((dist(&surface.point_at(s0)) - radius).abs() < 1e-12 && (dist(&surface.point_at(s1)) - radius).abs() < 1e-12);
    }
    // The curvature terms of the provided forms: the level set through a point
    // (outward distance phi) has radius 1 / kappa + phi.
    let p = [0.7, 0.2];
    let (phi, _) = surface.outward_distance(p);
    let k = surface.curvature_at(p);
    assert!((surface.shape.level_radius(p) - (1.0 / k + phi)).abs() < 1e-12);
    // The controller's belief: shifted by 5 mm, the vertex moves 5 mm towards the arm.
    let moved = surface.shifted(5e-3);
    assert!((moved.outward_distance([0.5, 0.0]).0 - (surface.outward_distance([0.5, 0.0]).0 - 5e-3)).abs() < 1e-15);
    assert_eq!(surface.shifted(0.0), surface);
}
