//! The contact plant: kinematic terms against finite differences, energy of a
//! frictionless contact, the touch instant located on the dense output, the
//! plastic impact, release when the force would pull, and the compliant surface
//! tending to the rigid one.

use flexarm_core::constraint::{CentredCircle, Shape, Side, Surface};
use flexarm_core::contact::ContactLaw;
use flexarm_core::integrate::{IntegratorKind, IntegratorOptions};
use flexarm_core::model::{ArmParams, Model};
use flexarm_core::sim::{ContactMode, Simulator, SurfaceContact};
use flexarm_core::Scenario;

const PAPER: &str = include_str!("../../../examples/choi1998.toml");

/// The paper's scenario text with `key = value` lines replaced (key as written
/// in the file, e.g. "duration") and extra lines appended to a table.
fn paper_with(replace: &[(&str, &str)], append: &[(&str, &str)]) -> Scenario {
    let mut lines: Vec<String> = PAPER.lines().map(str::to_owned).collect();
    for (key, value) in replace {
        let i = lines
            .iter()
            .position(|l| l.split('=').next().map(str::trim) == Some(*key))
            .unwrap_or_else(|| panic!("no key {key}"));
        lines[i] = format!("{key} = {value}");
    }
    for (table, line) in append {
        let i = lines.iter().position(|l| l.trim_start().starts_with(table)).unwrap();
        lines.insert(i + 1, (*line).to_owned());
    }
    Scenario::parse(&lines.join("\n"), Some("paper-variant.toml".into())).unwrap()
}

/// The inside of the circle R = 0.8 m, and the arm on it (theta2 on the circle for
/// zero deflection) spinning about joint 1 at 3 rad/s: centrifugal force presses
/// the tip outward onto the surface.
fn spinning_inside_the_circle(model: &Model) -> (Surface, Vec<f64>, Vec<f64>) {
    let d = model.dof();
    let surface = Surface::centred_circle(0.8, Side::Inside);
    let c = flexarm_core::constraint::JointConstraint::new(surface.centred().unwrap(), 1.0);
    let mut a = vec![0.0; d];
    a[1] = c.elbow(model, 0.0, 0.0).unwrap().theta2;
    let mut ad = vec![0.0; d];
    ad[0] = 3.0;
    (surface, a, ad)
}

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn mass_matrix_rate_and_tip_bias_match_finite_differences() {
    let mut seed = 7;
    for n in [1, 2, 4] {
        let model = Model::new(ArmParams::choi1998(n)).unwrap();
        let d = model.dof();
        for _ in 0..20 {
            let a: Vec<f64> = (0..d).map(|i| if i < 2 { 3.0 * lcg(&mut seed) } else { 0.02 * lcg(&mut seed) }).collect();
            let v: Vec<f64> = (0..d).map(|i| if i < 2 { 2.0 * lcg(&mut seed) } else { 0.5 * lcg(&mut seed) }).collect();
            let h = 1e-6;
            let shift = |s: f64| -> Vec<f64> { a.iter().zip(&v).map(|(x, y)| x + s * y).collect() };
            let (ap, am) = (shift(h), shift(-h));
            // M_dot v by central differences of M along v.
            let (mp, mm) = (model.mass_matrix(&ap).unwrap(), model.mass_matrix(&am).unwrap());
            let mut got = vec![0.0; d];
            model.mass_matrix_rate_times_into(&a, &v, &mut got);
            for i in 0..d {
                let fd: f64 = (0..d).map(|j| (mp[i * d + j] - mm[i * d + j]) / (2.0 * h) * v[j]).sum();
                assert!((got[i] - fd).abs() < 1e-7 * (1.0 + fd.abs()), "n={n} row {i}: {} vs {fd}", got[i]);
            }
            // J_dot v by central differences of J along v.
            let mut jp = vec![0.0; 2 * d];
            let mut jm = vec![0.0; 2 * d];
            model.tip_jacobian_into(&ap, &mut jp);
            model.tip_jacobian_into(&am, &mut jm);
            let bias = model.tip_bias_acceleration(&a, &v);
            for r in 0..2 {
                let fd: f64 = (0..d).map(|j| (jp[r * d + j] - jm[r * d + j]) / (2.0 * h) * v[j]).sum();
                assert!((bias[r] - fd).abs() < 1e-7 * (1.0 + fd.abs()), "n={n}: {} vs {fd}", bias[r]);
            }
        }
    }
}

/// A spinning arm whose tip rides on the inside of the circle: centrifugal force
/// presses it outward onto the surface, the torques are zero and there is no
/// damping, so the frictionless contact must conserve the free Hamiltonian.
#[test]
fn frictionless_rigid_contact_conserves_energy_and_stays_on_the_surface() {
    for n in [1, 2, 3] {
        let model = Model::new(ArmParams::choi1998(n)).unwrap();
        let (surface, a, ad) = spinning_inside_the_circle(&model);
        let opts = IntegratorOptions { rtol: 1e-11, atol: 1e-13, dt: 1e-3, ..Default::default() };
        let mut sim = Simulator::from_parts(model, IntegratorKind::Rk45, &opts, &a, &ad, 2.0, 1e-3, 1e-3).unwrap();
        sim.set_surface(Some(SurfaceContact { surface, law: ContactLaw::Rigid { restitution: 0.0 } })).unwrap();
        // Starts exactly on the surface: the first period's event puts it in contact.
        sim.run().unwrap();
        let log = sim.log();
        let h0 = log.energy[0];
        let rows = log.len();
        let in_contact = log.in_contact.iter().filter(|c| **c).count();
        assert!(in_contact >= rows - 2, "n={n}: in contact for {in_contact} of {rows} rows");
        let drift = log.energy.iter().map(|h| (h - h0).abs() / h0).fold(0.0, f64::max);
        assert!(drift < 1e-7, "n={n}: energy drift {drift:e}");
        let r_err = log.radius_error.iter().zip(&log.in_contact).filter(|(_, c)| **c).map(|(r, _)| r.abs()).fold(0.0, f64::max);
        assert!(r_err < 1e-9, "n={n}: radius error {r_err:e} m");
        assert!(log.normal_force.iter().all(|f| *f >= 0.0));
        assert_eq!(sim.plant().mode, ContactMode::Rigid);
    }
}

/// The touch instant is the root of the gap on the dense output: it agrees with
/// the crossing of a run without surface, and the plastic impact leaves no normal
/// velocity.
#[test]
fn touch_is_located_on_the_dense_output_and_the_impact_is_plastic() {
    let model = Model::new(ArmParams::choi1998(2)).unwrap();
    let d = model.dof();
    let mut a = vec![0.0; d];
    a[0] = 0.3;
    a[1] = 1.2;
    let mut ad = vec![0.0; d];
    ad[1] = 1.5; // folding: the tip radius falls towards R
    let surface = Surface::centred_circle(0.6, Side::Outside);
    let opts = IntegratorOptions { rtol: 1e-10, atol: 1e-12, dt: 1e-2, ..Default::default() };
    // Reference: the same motion without a surface, its gap crossing by bisection
    // on a fine log.
    let mut free = Simulator::from_parts(model.clone(), IntegratorKind::Rk45, &opts, &a, &ad, 1.0, 0.05, 1e-5).unwrap();
    free.run().unwrap();
    let log = free.log();
    let gap = |k: usize| surface.gap(&model, &[log.theta[2 * k], log.theta[2 * k + 1], log.q[2 * k], log.q[2 * k + 1]]);
    let k = (0..log.len()).find(|&k| gap(k) < 0.0).expect("the free arm crosses the circle");
    let (g0, g1) = (gap(k - 1), gap(k));
    let t_ref = log.t[k - 1] + (log.t[k] - log.t[k - 1]) * g0 / (g0 - g1);

    // The same touch on DOP853's 7th-order dense output.
    let mut sim8 = Simulator::from_parts(model.clone(), IntegratorKind::Rk853, &opts, &a, &ad, 1.0, 0.05, 1e-3).unwrap();
    sim8.set_surface(Some(SurfaceContact { surface, law: ContactLaw::Rigid { restitution: 0.0 } })).unwrap();
    sim8.run().unwrap();
    let t_touch8 = sim8.stats().first_touch.expect("touches");
    assert!((t_touch8 - t_ref).abs() < 1e-8, "dop853: touch at {t_touch8}, reference {t_ref}");
    let mut sim = Simulator::from_parts(model.clone(), IntegratorKind::Rk45, &opts, &a, &ad, 1.0, 0.05, 1e-3).unwrap();
    sim.set_surface(Some(SurfaceContact { surface, law: ContactLaw::Rigid { restitution: 0.0 } })).unwrap();
    sim.run().unwrap();
    let t_touch = sim.stats().first_touch.expect("touches");
    // The control period is 50 ms and the steps are up to 10 ms: the event is
    // located far below both.
    assert!((t_touch - t_ref).abs() < 1e-8, "touch at {t_touch}, reference {t_ref}");
    println!("touch: reference {t_ref}, rk45 {t_touch}, dop853 {t_touch8}");
    // After the plastic impact: no penetration and no normal velocity.
    let log = sim.log();
    let after: Vec<usize> = (0..log.len()).filter(|&i| log.t[i] > t_touch + 1e-3 && log.in_contact[i]).collect();
    assert!(!after.is_empty());
    for &i in &after {
        assert!(log.radius_error[i].abs() < 1e-9, "radius error {:e} at {}", log.radius_error[i], log.t[i]);
    }
    // Restitution 0.5: the tip bounces (leaves the surface after the touch).
    let mut bouncy = Simulator::from_parts(model, IntegratorKind::Rk45, &opts, &a, &ad, 1.0, 0.05, 1e-3).unwrap();
    bouncy.set_surface(Some(SurfaceContact { surface, law: ContactLaw::Rigid { restitution: 0.5 } })).unwrap();
    bouncy.run().unwrap();
    let log = bouncy.log();
    let t_b = bouncy.stats().first_touch.unwrap();
    assert!((t_b - t_ref).abs() < 1e-8);
    let i = log.t.iter().position(|t| *t > t_b + 0.01).unwrap();
    assert!(log.radius_error[i] > 0.0, "bounced off: radius error {}", log.radius_error[i]);
}

/// With a pulling set point the contact force would turn negative after the
/// first touch: the contact is released, the force logged never pulls.
#[test]
fn contact_is_released_when_the_force_would_pull() {
    let sc = paper_with(&[("duration", "5.0"), ("lambda_desired", "[-1.0, 0.0]")], &[]);
    let mut sim = Simulator::new(&sc).unwrap();
    sim.run().unwrap();
    let stats = sim.stats();
    let t_touch = stats.first_touch.expect("touches the surface");
    assert!(stats.contact_events >= 2, "touch then release: {} events", stats.contact_events);
    let log = sim.log();
    assert!(log.normal_force.iter().all(|f| *f >= 0.0));
    // After the touch and the latch of the pulling law, the tip leaves the circle.
    let last = log.len() - 1;
    assert!(!log.in_contact[last]);
    assert!(log.radius_error[last] > 1e-3, "tip pulled off: {}", log.radius_error[last]);
    assert!(t_touch < 4.0);
}

/// The compliant surface tends to the rigid one as its stiffness grows: the
/// spinning arm of the energy test, pressed outward by centrifugal force, with a
/// spring-damper wall instead of the rigid one. The mean normal force and tip
/// deflection over the last second (of three) converge to the rigid values, and the
/// penetration is the force over the stiffness.
#[test]
fn compliant_surface_tends_to_the_rigid_one() {
    // Structural damping lets the beam's transient of the first touch die out.
    let mut params = ArmParams::choi1998(2);
    params.damping_ratio = 0.05;
    let model = Model::new(params).unwrap();
    let (surface, a, ad) = spinning_inside_the_circle(&model);
    let opts = IntegratorOptions { rtol: 1e-9, atol: 1e-12, dt: 1e-4, ..Default::default() };
    let run = |law: ContactLaw| {
        let mut sim = Simulator::from_parts(model.clone(), IntegratorKind::Rk45, &opts, &a, &ad, 3.0, 1e-3, 1e-3).unwrap();
        sim.set_surface(Some(SurfaceContact { surface, law })).unwrap();
        sim.run().unwrap();
        let log = sim.log();
        let late: Vec<usize> = (0..log.len()).filter(|&i| log.t[i] >= 2.0).collect();
        let mean = |v: &[f64]| late.iter().map(|&i| v[i]).sum::<f64>() / late.len() as f64;
        (mean(&log.normal_force), mean(&log.tip_deflection), mean(&log.radius_error))
    };
    let rigid = run(ContactLaw::Rigid { restitution: 0.0 });
    assert!(rigid.0 > 0.1, "the rigid wall pushes: {} N", rigid.0);
    let mut errors = vec![];
    for k in [1.0e4, 1.0e5, 1.0e6] {
        // Damping near critical for the tip mass on the wall's spring.
        let damping = 2.0 * (k * 0.05f64).sqrt();
        let (f, de, re) = run(ContactLaw::Compliant { stiffness: k, damping });
        // Penetration F / k (for the inside side the radius error is +penetration).
        assert!((re - f / k).abs() < 0.05 * f / k, "k={k}: radius error {re:e}, F/k {:e}", f / k);
        errors.push(((f - rigid.0).abs(), (de - rigid.1).abs()));
    }
    // First order in 1/k: each tenfold stiffness cuts both errors about tenfold
    // (measured: 8.1e-5, 8.1e-6, 8.1e-7 N against 0.864 N).
    for w in errors.windows(2) {
        assert!(w[0].0 > 5.0 * w[1].0 && w[0].1 > 5.0 * w[1].1, "errors do not fall as 1/k: {errors:?}");
    }
    let (ef, ed) = errors[2];
    assert!(ef < 1e-5 * rigid.0 && ed < 1e-5 * rigid.1.abs(), "k = 1e6: {ef:e} N, {ed:e} m against {rigid:?}");
}

/// The contact stage's shortcuts equal the plain functions bit for bit.
#[test]
fn contact_shortcuts_equal_plain_functions() {
    use flexarm_core::model::Data;
    for n in [1, 2, 8] {
        let model = Model::new(ArmParams::choi1998(n)).unwrap();
        let d = model.dof();
        let mut data = Data::new(&model);
        let a: Vec<f64> = (0..d).map(|i| if i < 2 { 0.7 - 1.3 * i as f64 } else { 1e-3 / (i as f64) }).collect();
        let v: Vec<f64> = (0..d).map(|i| 0.3 + 0.1 * i as f64).collect();
        model.factor_mass_matrix(&mut data, &a).unwrap();
        let (mut r1, mut r2) = (vec![0.0; d], vec![0.0; d]);
        model.mass_matrix_rate_times_into(&a, &v, &mut r1);
        model.mass_matrix_rate_times_factored_into(&data, &a, &v, &mut r2);
        assert_eq!(r1, r2);
        let (mut j1, mut j2) = (vec![0.0; 2 * d], vec![0.0; 2 * d]);
        model.tip_jacobian_into(&a, &mut j1);
        let (tip, bias) = model.tip_terms_into(&a, &v, &mut j2);
        assert_eq!(j1, j2);
        assert_eq!(tip, model.tip_position(&a));
        assert_eq!(bias, model.tip_bias_acceleration(&a, &v));
    }
}

/// Bouncing on a wall that the arm is pressed against (centrifugal force, inside
/// side) with restitution 0.5: the bounces shrink geometrically, infinitely many in
/// finite time (Zeno); an impact slower than the threshold is plastic, so the tip
/// comes to rest on the surface instead of the run stopping as chattering.
#[test]
fn bounces_on_a_pressed_wall_end_in_contact() {
    let model = Model::new(ArmParams::choi1998(2)).unwrap();
    let d = model.dof();
    let surface = Surface::centred_circle(0.8, Side::Inside);
    let c = flexarm_core::constraint::JointConstraint::new(surface.centred().unwrap(), 1.0);
    let mut a = vec![0.0; d];
    // Start 1 mm inside the circle, spinning: the tip flies out onto the wall.
    a[1] = c.elbow_at_radius(&model, 0.799, 0.0, 0.0).unwrap().theta2;
    let mut ad = vec![0.0; d];
    ad[0] = 3.0;
    let opts = IntegratorOptions { rtol: 1e-10, atol: 1e-12, dt: 1e-3, ..Default::default() };
    let mut sim = Simulator::from_parts(model, IntegratorKind::Rk45, &opts, &a, &ad, 1.0, 1e-3, 1e-3).unwrap();
    sim.set_surface(Some(SurfaceContact { surface, law: ContactLaw::Rigid { restitution: 0.5 } })).unwrap();
    sim.run().unwrap();
    let stats = sim.stats();
    assert!(stats.contact_events >= 3, "bounces: {} events", stats.contact_events);
    assert_eq!(sim.plant().mode, ContactMode::Rigid, "at rest on the wall at the end");
    let log = sim.log();
    let n = log.len();
    assert!(log.in_contact[n - 1] && log.radius_error[n - 1].abs() < 1e-9);
}

/// The gap on every shape (the circle about joint 1, circles elsewhere, lines):
/// the fast path of the centred circle against the general path through the tip
/// Jacobian (to 1e-12), the gap against the signed distance of the tip, and its
/// rate and velocity term kappa against central differences along the velocity:
/// random states, both sides, 1, 2 and 8 modes, both boundaries.
#[test]
fn gap_terms_match_the_general_path_and_finite_differences() {
    use flexarm_core::beam::Boundary;
    let mut seed = 11;
    for n in [1, 2, 8] {
        for boundary in [Boundary::ClampedMass, Boundary::ClampedFree] {
            let mut p = ArmParams::choi1998(n);
            p.link2.boundary = boundary;
            let model = Model::new(p).unwrap();
            let d = model.dof();
            for side in [Side::Outside, Side::Inside] {
                let s = side.sign();
                for trial in 0..40 {
                    let radius = 0.5 + 0.4 * lcg(&mut seed).abs();
                    // The circle about joint 1 (fast path), a circle elsewhere and a line.
                    let surface = match trial % 3 {
                        0 => Surface::centred_circle(radius, side),
                        1 => Surface { shape: Shape::Circle { center: [0.3 * lcg(&mut seed), 0.3 * lcg(&mut seed)], radius }, side },
                        _ => {
                            let ang = 3.0 * lcg(&mut seed);
                            Surface { shape: Shape::Line { point: [0.5 * lcg(&mut seed), 0.5 * lcg(&mut seed)], normal: [ang.cos(), ang.sin()] }, side }
                        }
                    };
                    let a: Vec<f64> = (0..d).map(|i| if i < 2 { 3.0 * lcg(&mut seed) } else { 0.02 * lcg(&mut seed) }).collect();
                    let v: Vec<f64> = (0..d).map(|i| if i < 2 { 2.0 * lcg(&mut seed) } else { 0.5 * lcg(&mut seed) }).collect();
                    let mut jt = vec![0.0; 2 * d];
                    let (mut grad, mut grad_gen) = (vec![0.0; d], vec![0.0; d]);
                    let gap = surface.gap_terms_into(&model, &a, &v, &mut jt, &mut grad);
                    let gen = surface.gap_terms_general_into(&model, &a, &v, &mut jt, &mut grad_gen);
                    // The fast path of the circle about joint 1 equals the general one.
                    let scale = 1.0 + v.iter().map(|x| x * x).sum::<f64>();
                    for (x, y, what) in [
                        (gap.g, gen.g, "g"),
                        (gap.g_dot, gen.g_dot, "g_dot"),
                        (gap.kappa, gen.kappa, "kappa"),
                        (gap.tangent_speed, gen.tangent_speed, "tangent speed"),
                    ] {
                        assert!((x - y).abs() < 1e-12 * scale, "n = {n}, {surface:?}: {what} {x} vs general {y}");
                    }
                    for i in 0..d {
                        assert!((grad[i] - grad_gen[i]).abs() < 1e-12, "n = {n}: G[{i}] {} vs general {}", grad[i], grad_gen[i]);
                    }
                    if surface.centred().is_some() {
                        assert_eq!(grad[0], 0.0, "the gap of the circle about joint 1 does not depend on theta1");
                    }
                    // g is the signed distance of the tip: |tip - c| - R or n . (tip - p0).
                    let tip = model.tip_position(&a);
                    let phi = match surface.shape {
                        Shape::Circle { center, radius } => (tip[0] - center[0]).hypot(tip[1] - center[1]) - radius,
                        Shape::Line { point, normal } => normal[0] * (tip[0] - point[0]) + normal[1] * (tip[1] - point[1]),
                        _ => unreachable!("this test builds circles and lines only"),
                    };
                    assert!((gap.g - s * phi).abs() < 1e-15, "g {} vs {}", gap.g, s * phi);
                    if let Some(re) = surface.radius_error(&model, &a) {
                        assert!((re - phi).abs() < 1e-15);
                    }
                    // Finite differences: G . v = d/de g(a + e v), kappa = d/de [G(a + e v) . v].
                    let h = 1e-6;
                    let shift = |e: f64| -> Vec<f64> { a.iter().zip(&v).map(|(x, y)| x + e * y).collect() };
                    let fd_g = (surface.gap(&model, &shift(h)) - surface.gap(&model, &shift(-h))) / (2.0 * h);
                    assert!((gap.g_dot - fd_g).abs() < 1e-7 * scale, "n = {n}: g_dot {} vs finite difference {fd_g}", gap.g_dot);
                    let (mut gp, mut gm) = (vec![0.0; d], vec![0.0; d]);
                    surface.gap_gradient_into(&model, &shift(h), &mut jt, &mut gp);
                    surface.gap_gradient_into(&model, &shift(-h), &mut jt, &mut gm);
                    let fd: f64 = (0..d).map(|i| (gp[i] - gm[i]) / (2.0 * h) * v[i]).sum();
                    assert!((gap.kappa - fd).abs() < 1e-7 * (scale + gap.kappa.abs()), "n = {n}: kappa {} vs finite difference {fd}", gap.kappa);
                    // The tangent speed is the tip velocity along the tangent (outward normal + 90 deg).
                    let vt = model.tip_velocity(&a, &v);
                    let (_, t) = Surface { side: Side::Outside, ..surface }.frame(tip);
                    assert!((gap.tangent_speed - (t[0] * vt[0] + t[1] * vt[1])).abs() < 1e-12 * scale);
                }
            }
        }
    }
}

/// The controller's reference elbow (`elbow_angle_at_radius`) is the elbow of
/// `elbow_at_radius` to the bit where the circle is in reach, and the nearest
/// reachable elbow (straight or folded) where it is not.
#[test]
fn elbow_angle_alone_equals_the_full_elbow() {
    use flexarm_core::constraint::JointConstraint;
    let model = Model::new(ArmParams::choi1998(2)).unwrap();
    let mut seed = 5;
    for branch in [1.0, -1.0] {
        for side in [Side::Outside, Side::Inside] {
            let c = JointConstraint::new(CentredCircle { radius: 0.6, side }, branch);
            for _ in 0..200 {
                let radius = 0.5 * (1.0 + lcg(&mut seed));
                let de = 0.05 * lcg(&mut seed);
                let (angle, reachable) = c.elbow_angle_at_radius(&model, radius, de, 0.0);
                match c.elbow_at_radius(&model, radius, de, 0.0) {
                    Some(e) => {
                        assert!(reachable);
                        assert_eq!(angle.to_bits(), e.theta2.to_bits(), "R = {radius}, dE = {de}");
                    }
                    None => {
                        assert!(!reachable);
                        // Out of reach: the elbow straight (outside the annulus) or folded.
                        let l2 = model.params.link2.length;
                        let far = radius > 0.5;
                        let want = branch * if far { 0.0 } else { std::f64::consts::PI } - de.atan2(l2);
                        assert_eq!(angle, want, "R = {radius}, dE = {de}");
                    }
                }
            }
        }
    }
}

/// The simulator's plant answers a repeated request from its last evaluation and
/// carries that evaluation over a torque change (the right-hand side is affine in
/// the held torques; in rigid contact the multiplier moves along G). Both must
/// equal a fresh evaluation by a plant that keeps nothing: along the paper case (in
/// the approach, at the touch, in contact) and on the compliant surface.
#[test]
fn kept_and_carried_evaluations_equal_fresh_ones() {
    use flexarm_core::sim::Plant;
    let compliant = Scenario::parse(include_str!("../../../examples/compliant-surface.toml"), None).unwrap();
    let paper = Scenario::parse(PAPER, None).unwrap();
    let mut seed = 3;
    let mut modes_seen = Vec::new();
    for (sc, times) in [(&paper, &[0.5, 2.0, 3.65, 5.0, 10.0, 14.0][..]), (&compliant, &[1.0, 4.0, 8.0][..])] {
        let mut sim = Simulator::new(sc).unwrap();
        for &t in times {
            while sim.t() < t {
                sim.step().unwrap();
            }
            let (t, y) = (sim.t(), sim.state().to_vec());
            let mut kept = sim.plant().clone();
            let mut fresh = Plant::new(sim.model().clone());
            fresh.surface = kept.surface;
            fresh.mode = kept.mode;
            fresh.tau = kept.tau;
            modes_seen.push(kept.mode);
            let compare = |kept: &mut Plant, fresh: &mut Plant, what: &str| {
                let (mut dk, mut df) = (vec![0.0; y.len()], vec![0.0; y.len()]);
                kept.eval(t, &y, &mut dk).unwrap();
                fresh.eval(t, &y, &mut df).unwrap();
                let scale = df.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let diff = dk.iter().zip(&df).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(diff <= 1e-13 * scale, "t = {t} ({:?}, {what}): {diff:e} of {scale:e}", kept.mode);
                let (mk, mf) = (kept.contact.mu, fresh.contact.mu);
                assert!((mk - mf).abs() <= 1e-12 * mf.abs().max(1e-3), "t = {t}: mu {mk} vs {mf}");
                assert_eq!(kept.data.velocity(), fresh.data.velocity(), "t = {t}: the velocity does not depend on the torque");
            };
            compare(&mut kept, &mut fresh, "as left by the simulator");
            for _ in 0..3 {
                let tau = [kept.tau[0] + 2.0 * lcg(&mut seed), kept.tau[1] + 0.5 * lcg(&mut seed)];
                kept.set_torque(tau);
                fresh.tau = tau;
                compare(&mut kept, &mut fresh, "after a torque change");
            }
            // Torques assigned directly in between: the carry starts from the
            // torques of the kept evaluation, not from the field.
            let tau = [kept.tau[0] - 1.0, kept.tau[1] + 0.25];
            kept.tau = [7.0, -7.0];
            kept.set_torque(tau);
            fresh.tau = tau;
            compare(&mut kept, &mut fresh, "after a direct assignment and a torque change");
        }
    }
    for mode in [ContactMode::Free, ContactMode::Rigid, ContactMode::Compliant] {
        assert!(modes_seen.contains(&mode), "{mode:?} not covered: {modes_seen:?}");
    }
}
