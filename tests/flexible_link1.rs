//! A flexible link 1 (`ArmParams::link1_beam`, issue 16) checked against physics:
//! the inertia matrix against the kinetic energy by quadrature over both beams,
//! dM/da against central differences, energy conservation and the energy balance
//! with damping, the rigid-link-1 limit, and the locked frequencies against the
//! clamped beam's closed form and their convergence in the number of modes.

use flexarm::beam::{frequency_roots_with_inertia, Boundary, Quadrature};
use flexarm::integrate::{IntegratorKind, IntegratorOptions};
use flexarm::model::{ArmParams, Link1Beam, Model};
use flexarm::sim::Simulator;

#[path = "support/rng.rs"]
mod rng;
use rng::Rng;

/// Link 1: an aluminium bar 20 mm x 20 mm (0.56 kg), link 2 the paper's beam.
fn link1_beam(modes: usize, boundary: Boundary) -> Link1Beam {
    Link1Beam {
        density: 2800.0,
        area: 4e-4,
        area_moment: 0.02f64.powi(4) / 12.0,
        youngs_modulus: 70e9,
        modes,
        boundary,
        damping_ratio: 0.0,
        gauge_position: 0.0,
        axial_shortening: false,
    }
}

/// Two flexible links with every distal inertia switched on.
fn params(n1: usize, n2: usize, boundary: Boundary) -> ArmParams {
    let mut p = ArmParams::choi1998(n2);
    // A small rigid body at link 1's root (the clamp): counts in M11 only.
    p.link1.mass = 0.1;
    p.link1.inertia = 2e-4;
    p.link1.com = 0.02;
    p.hub_mass = 0.4;
    p.hub_inertia = 2e-4;
    p.link1_tip_inertia = 3e-4;
    p.link2.tip_inertia = 1e-5;
    p.link1_beam = Some(link1_beam(n1, boundary));
    p
}

fn model(n1: usize, n2: usize) -> Model {
    Model::new(params(n1, n2, Boundary::ClampedMass)).unwrap()
}

/// Kinetic energy at (a, v) from the point velocities, by Gauss quadrature over both
/// beams plus the lumped bodies: positions written here from the mode shapes,
/// velocities by central differences of the positions along v. Independent of the
/// model's inertia code.
fn kinetic_energy_by_quadrature(m: &Model, a: &[f64], v: &[f64]) -> f64 {
    let p = &m.params;
    let b1 = m.link1_beam().unwrap();
    let n1 = m.link1_modes();
    let (l1, l2) = (p.link1.length, p.link2.length);
    // Frame angles and points as functions of the coordinates.
    let w1 = |a: &[f64], x: f64| -> [f64; 2] {
        let (mut w, mut s) = (0.0, 0.0);
        for (i, md) in b1.modes.iter().enumerate() {
            let e = md.eval(x);
            w += e[0] * a[2 + i];
            s += e[1] * a[2 + i];
        }
        [w, s]
    };
    let w2 = |a: &[f64], x: f64| -> [f64; 2] {
        let (mut w, mut s) = (0.0, 0.0);
        for (j, md) in m.beam.modes.iter().enumerate() {
            let e = md.eval(x);
            w += e[0] * a[2 + n1 + j];
            s += e[1] * a[2 + n1 + j];
        }
        [w, s]
    };
    let on_link1 = |a: &[f64], x: f64| -> [f64; 2] {
        let (s1, c1) = a[0].sin_cos();
        let w = w1(a, x)[0];
        [x * c1 - w * s1, x * s1 + w * c1]
    };
    let phi2 = |a: &[f64]| a[0] + a[1] + w1(a, l1)[1];
    let on_link2 = |a: &[f64], x: f64| -> [f64; 2] {
        let base = on_link1(a, l1);
        let (s, c) = phi2(a).sin_cos();
        let w = w2(a, x)[0];
        [base[0] + x * c - w * s, base[1] + x * s + w * c]
    };
    let h = 1e-6;
    let shifted = |sgn: f64| -> Vec<f64> { a.iter().zip(v).map(|(ai, vi)| ai + sgn * h * vi).collect() };
    let (ap, am) = (shifted(1.0), shifted(-1.0));
    let rate2 = |f: &dyn Fn(&[f64]) -> [f64; 2]| -> f64 {
        let (rp, rm) = (f(&ap), f(&am));
        ((rp[0] - rm[0]) / (2.0 * h)).powi(2) + ((rp[1] - rm[1]) / (2.0 * h)).powi(2)
    };
    let rate = |f: &dyn Fn(&[f64]) -> f64| -> f64 { (f(&ap) - f(&am)) / (2.0 * h) };
    let fb = p.link1_beam.as_ref().unwrap();
    let (rho1, rho2) = (fb.density * fb.area, p.link2.mass_per_length());
    let (q1, q2) = (Quadrature::new(l1, 24, 12), Quadrature::new(l2, 24, 12));
    let mut t = 0.0;
    t += 0.5 * rho1 * q1.integrate(|x| rate2(&|a| on_link1(a, x)));
    t += 0.5 * rho2 * q2.integrate(|x| rate2(&|a| on_link2(a, x)));
    // Root body on link 1's undeformed frame, hub at joint 2, tip body.
    t += 0.5 * (p.link1.inertia + p.link1.mass * p.link1.com.powi(2)) * v[0] * v[0];
    t += 0.5 * p.hub_mass * rate2(&|a| on_link1(a, l1));
    t += 0.5 * p.hub_inertia * rate(&|a| phi2(a)).powi(2);
    // The housing on link 1's tip turns with link 1's tip slope, not with link 2.
    t += 0.5 * p.link1_tip_inertia * rate(&|a| a[0] + w1(a, l1)[1]).powi(2);
    t += 0.5 * p.link2.tip_mass * rate2(&|a| on_link2(a, l2));
    t += 0.5 * p.link2.tip_inertia * rate(&|a| phi2(a) + w2(a, l2)[1]).powi(2);
    t
}

/// Random states with large deflections (up to 5 % of the lengths at the tips).
fn random_state(rng: &mut Rng, m: &Model, scale: f64) -> (Vec<f64>, Vec<f64>) {
    let d = m.dof();
    let mut a: Vec<f64> = (0..d).map(|_| rng.uniform(-scale, scale)).collect();
    a[0] = rng.uniform(-3.0, 3.0);
    a[1] = rng.uniform(-3.0, 3.0);
    let v: Vec<f64> = (0..d).map(|_| rng.uniform(-1.0, 1.0)).collect();
    (a, v)
}

#[test]
fn mass_matrix_equals_the_kinetic_energy_by_quadrature() {
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    for (n1, n2) in [(1, 1), (2, 3), (3, 2)] {
        let m = model(n1, n2);
        let d = m.dof();
        assert_eq!((d, m.modes(), m.link1_modes(), m.link2_modes()), (2 + n1 + n2, n1 + n2, n1, n2));
        for _ in 0..4 {
            let (a, _) = random_state(&mut rng, &m, 0.02);
            let mm = m.mass_matrix(&a).unwrap();
            // Polarisation: M_ij = T(e_i + e_j) - T(e_i) - T(e_j).
            let unit = |i: usize| -> Vec<f64> { (0..d).map(|k| if k == i { 1.0 } else { 0.0 }).collect() };
            let ti: Vec<f64> = (0..d).map(|i| kinetic_energy_by_quadrature(&m, &a, &unit(i))).collect();
            let scale = mm.iter().fold(0.0f64, |s, x| s.max(x.abs()));
            let mut worst = 0.0f64;
            for i in 0..d {
                assert!((2.0 * ti[i] - mm[i * d + i]).abs() < 1e-7 * scale, "M[{i}][{i}]");
                for j in 0..i {
                    let e: Vec<f64> = unit(i).iter().zip(unit(j)).map(|(x, y)| x + y).collect();
                    let mij = kinetic_energy_by_quadrature(&m, &a, &e) - ti[i] - ti[j];
                    worst = worst.max((mij - mm[i * d + j]).abs() / scale);
                    assert_eq!(mm[i * d + j], mm[j * d + i], "symmetric");
                }
            }
            println!("n1 {n1} n2 {n2}: max |M - M_quadrature| / max|M| = {worst:.2e}");
            assert!(worst < 1e-7, "{worst:e}");
        }
    }
}

#[test]
fn mass_matrix_partials_equal_central_differences() {
    let mut rng = Rng(0x5eed_1234_abcd_0002);
    let m = model(2, 2);
    let d = m.dof();
    for _ in 0..4 {
        let (a, v) = random_state(&mut rng, &m, 0.02);
        let scale = m.mass_matrix(&a).unwrap().iter().fold(0.0f64, |s, x| s.max(x.abs()));
        let mut dm = vec![0.0; d * d];
        let mut mdot = vec![0.0; d];
        let mut expect = vec![0.0; d];
        for k in 0..d {
            m.mass_matrix_partial_into(&a, k, &mut dm);
            let h = 1e-5 * if k < 2 { 1.0 } else { 0.01 };
            let (mut ap, mut am) = (a.clone(), a.clone());
            ap[k] += h;
            am[k] -= h;
            let (mp, mmn) = (m.mass_matrix(&ap).unwrap(), m.mass_matrix(&am).unwrap());
            for i in 0..d * d {
                let fd = (mp[i] - mmn[i]) / (2.0 * h);
                assert!(
                    (fd - dm[i]).abs() < 1e-6 * scale / if k < 2 { 1.0 } else { 0.01 },
                    "dM/da_{k}[{i}]: {} vs {fd}",
                    dm[i]
                );
            }
            for i in 0..d {
                expect[i] += v[k] * (0..d).map(|j| dm[i * d + j] * v[j]).sum::<f64>();
            }
        }
        // M_dot v against sum_k v_k (dM/da_k) v.
        m.mass_matrix_rate_times_into(&a, &v, &mut mdot);
        for i in 0..d {
            assert!((mdot[i] - expect[i]).abs() < 1e-9 * scale * 1e2, "M_dot v [{i}]");
        }
    }
}

/// A swing with both links bent and both joints turning.
fn swing(m: &Model) -> (Vec<f64>, Vec<f64>) {
    let d = m.dof();
    let n1 = m.link1_modes();
    let (mut a, mut ad) = (vec![0.0; d], vec![0.0; d]);
    a[0] = 0.3;
    a[1] = 0.8;
    ad[0] = 2.0;
    ad[1] = -1.5;
    a[2] = 1e-3;
    a[2 + n1] = 2e-3;
    ad[2 + n1] = 0.05;
    (a, ad)
}

fn run(m: Model, a: &[f64], ad: &[f64], rtol: f64, duration: f64) -> Simulator {
    let opts = IntegratorOptions { rtol, atol: rtol * 1e-4, dt: 0.01, ..Default::default() };
    let mut sim = Simulator::from_parts(m, IntegratorKind::Rk45, &opts, a, ad, duration, 0.01, 0.01).unwrap();
    sim.run().unwrap();
    sim
}

#[test]
fn free_motion_conserves_energy_and_damping_balances_it() {
    let m = model(2, 2);
    let (a, ad) = swing(&m);
    let drift_of = |log: &flexarm::sim::Log| {
        let e0 = log.energy[0];
        log.energy.iter().map(|e| ((e - e0) / e0).abs()).fold(0.0, f64::max)
    };
    let sim = run(m.clone(), &a, &ad, 1e-11, 2.0);
    let log = sim.log();
    let drift = drift_of(log);
    println!("two flexible links, rk45 rtol 1e-11: max |H - H0| / H0 over 2 s = {drift:.2e}");
    assert!(drift < 1e-8, "{drift:e}");
    // The drift is integration error: it grows with the tolerance.
    let loose = drift_of(run(m.clone(), &a, &ad, 1e-8, 2.0).log());
    println!("rk45 rtol 1e-8: {loose:.2e}");
    assert!(loose > 10.0 * drift, "{loose:e} vs {drift:e}");
    // Both links vibrate: link 1's first modal coordinate changes sign.
    let q1: Vec<f64> = (0..log.t.len()).map(|i| log.q[i * log.modes]).collect();
    assert!(q1.iter().any(|&x| x < -1e-4) && q1.iter().any(|&x| x > 1e-4), "link 1 vibrates");

    // Damping on both links and at the joints: H falls by what the dampers took.
    let mut p = params(2, 2, Boundary::ClampedMass);
    p.damping_ratio = 0.02;
    p.link1_beam.as_mut().unwrap().damping_ratio = 0.03;
    p.joint_damping = [0.01, 0.005];
    let log = run(Model::new(p).unwrap(), &a, &ad, 1e-10, 2.0).log().clone();
    let last = log.t.len() - 1;
    let dh = log.energy[last] - log.energy[0];
    let worst = log.residual.iter().fold(0.0f64, |s, r| s.max(r.abs()));
    println!(
        "damped: dH = {dh:.4e} J, dissipated {:.4e} J, max |residual| = {worst:.2e} J",
        log.dissipation_modal[last]
    );
    assert!(dh < -1e-3, "energy falls: {dh}");
    assert!(worst < 1e-7 * dh.abs(), "balance residual {worst:e} vs dH {dh:e}");
}

#[test]
fn a_very_stiff_link1_is_the_rigid_link1() {
    // The stiff beam and the rigid link of the same mass, inertia m l^2 / 12, com l / 2.
    let mut stiff = params(1, 2, Boundary::ClampedMass);
    stiff.link1 = flexarm::model::Link1Params { mass: 0.0, length: 0.5, inertia: 0.0, com: 0.0 };
    let fb = stiff.link1_beam.as_mut().unwrap();
    fb.youngs_modulus *= 1e4;
    let mb = fb.density * fb.area * 0.5;
    let mut rigid = stiff.clone();
    rigid.link1_beam = None;
    rigid.link1 = flexarm::model::Link1Params { mass: mb, length: 0.5, inertia: mb * 0.25 / 12.0, com: 0.25 };
    let (ms, mr) = (Model::new(stiff).unwrap(), Model::new(rigid).unwrap());
    let (a, ad) = swing(&ms);
    // Same joint and link-2 state, link 1 undeformed.
    let mut a_s = a.clone();
    a_s[2] = 0.0;
    let (mut a_r, mut ad_r) = (vec![0.0; mr.dof()], vec![0.0; mr.dof()]);
    a_r[..2].copy_from_slice(&a_s[..2]);
    a_r[2..].copy_from_slice(&a_s[3..]);
    ad_r[..2].copy_from_slice(&ad[..2]);
    ad_r[2..].copy_from_slice(&ad[3..]);
    let (ls, lr) = (run(ms, &a_s, &ad, 1e-9, 2.0).log().clone(), run(mr, &a_r, &ad_r, 1e-9, 2.0).log().clone());
    let mut worst = 0.0f64;
    for i in 0..ls.t.len() {
        for j in 0..2 {
            worst = worst.max((ls.theta[2 * i + j] - lr.theta[2 * i + j]).abs());
        }
    }
    println!("link 1 x1e4 stiffer vs rigid: max |theta - theta_rigid| over 2 s = {worst:.2e} rad");
    assert!(worst < 1e-6, "{worst:e}");
    // And the flexible model is not trivially the rigid one: the soft beam differs.
    assert!(worst > 0.0);
}

#[test]
fn locked_frequencies_match_the_clamped_beam_with_the_distal_body() {
    // A nearly massless, stiff link 2: link 1 carries the hub (mass, rotary inertia)
    // at its tip, whose clamped-mass frequency equation is closed-form. Clamped-free
    // shapes (no tip body in the eigenproblem) converge to it as modes are added, so
    // the distal body's coupling in M is what is tested.
    let build = |n1: usize, boundary: Boundary| {
        let mut p = params(n1, 1, boundary);
        p.link1 = flexarm::model::Link1Params { mass: 0.0, length: 0.5, inertia: 0.0, com: 0.0 };
        p.link2.density = 1e-3;
        p.link2.tip_mass = 0.0;
        p.link2.tip_inertia = 0.0;
        p.link2.youngs_modulus = 70e12;
        Model::new(p).unwrap()
    };
    let fb = link1_beam(1, Boundary::ClampedMass);
    let rho_a = fb.density * fb.area;
    let (l, ei) = (0.5, fb.youngs_modulus * fb.area_moment);
    let m0 = build(1, Boundary::ClampedMass);
    let (mh, jh) = (m0.params.hub_mass, m0.params.hub_inertia + m0.params.link1_tip_inertia);
    let roots = frequency_roots_with_inertia(3, mh / (rho_a * l), jh / (rho_a * l.powi(3))).unwrap();
    let exact: Vec<f64> = roots.iter().map(|r| r * r / (l * l) * (ei / rho_a).sqrt()).collect();
    let locked = |m: &Model| {
        let d = m.dof();
        let lin = flexarm::analysis::linearize_locked(m, &vec![0.0; d], &vec![0.0; d], [0.0; 2], [true, true]).unwrap();
        let w_lin: Vec<f64> = lin.oscillatory.iter().map(|o| o.frequency_hz * 2.0 * std::f64::consts::PI).collect();
        let w_gen = m.linearized_frequencies(&vec![0.0; d], true).unwrap();
        (w_lin, w_gen)
    };
    // Clamped-mass shapes are the exact modes.
    let (w_lin, w_gen) = locked(&build(3, Boundary::ClampedMass));
    println!("closed form {exact:?}\nclamped-mass 3 modes {w_gen:?}\nlinearize_locked {w_lin:?}");
    for k in 0..3 {
        assert!((w_gen[k] / exact[k] - 1.0).abs() < 1e-5, "mode {k}: {} vs {}", w_gen[k], exact[k]);
        assert!((w_lin[k] / exact[k] - 1.0).abs() < 1e-4, "linearize mode {k}: {} vs {}", w_lin[k], exact[k]);
    }
    // Clamped-free shapes converge to it from above (Rayleigh-Ritz).
    let mut prev = f64::INFINITY;
    for n1 in [1, 2, 4, 8] {
        let w = locked(&build(n1, Boundary::ClampedFree)).1[0];
        let err = w / exact[0] - 1.0;
        println!("clamped-free {n1} modes: w1 = {w:.6} rad/s, relative error {err:.2e}");
        assert!(err > -1e-9 && err < prev, "{n1} modes: {err:e}");
        prev = err;
    }
    assert!(prev < 1e-3, "{prev:e}");
}

#[test]
fn two_flexible_link_frequencies_converge_with_the_modes() {
    // Both links' real parameters: locked and free-joint frequencies settle as modes
    // are added to either link (Rayleigh-Ritz: from above).
    let lowest = |n1: usize, n2: usize, locked: bool| -> Vec<f64> {
        let m = model(n1, n2);
        let mut a = vec![0.0; m.dof()];
        a[1] = 0.7;
        m.linearized_frequencies(&a, locked).unwrap().into_iter().filter(|w| *w > 1e-6).take(2).collect()
    };
    for locked in [true, false] {
        let reference = lowest(8, 8, locked);
        let mut prev = f64::INFINITY;
        for n in [1, 2, 4] {
            let w = lowest(n, n, locked);
            let err = (0..2.min(w.len())).map(|k| w[k] / reference[k] - 1.0).fold(0.0, f64::max);
            println!("locked {locked}: {n} + {n} modes {w:?} (8 + 8: {reference:?}), error {err:.2e}");
            assert!(err > -1e-9 && err <= prev, "{n} modes: {err:e}");
            prev = err;
        }
        assert!(prev < 1e-3, "{prev:e}");
    }
}

#[test]
fn refusals_name_the_key() {
    let mut p = params(2, 2, Boundary::ClampedMass);
    p.geometric_stiffening = true;
    let e = Model::new(p).unwrap_err().to_string();
    assert!(e.contains("geometric_stiffening") && e.contains("arm.link1.modes"), "{e}");
    let mut p = params(2, 2, Boundary::ClampedMass);
    p.gravity = 9.81;
    let e = Model::new(p).unwrap_err().to_string();
    assert!(e.contains("arm.gravity") && e.contains("arm.link1.modes"), "{e}");
    let mut p = params(0, 2, Boundary::ClampedMass);
    let e = Model::new(p.clone()).unwrap_err().to_string();
    assert!(e.contains("arm.link1.modes"), "{e}");
    p.link1_beam.as_mut().unwrap().modes = 2;
    p.link1_beam.as_mut().unwrap().area_moment = -1.0;
    let e = Model::new(p).unwrap_err().to_string();
    assert!(e.contains("arm.link1.area_moment"), "{e}");
}

/// Link 1's strain gauge (`Model::link1_strain_gauge_angle`) against statics: a
/// force F normal to the straight arm at link 2's tip, held by the locked joints,
/// bends link 1 with the moment `F (l1 + l2 - x)` (force and lever of link 2), so
/// the gauge at x_g reads `((l1 - x_g) / 3) F (l1 + l2 - x_g) / EI1`, and link 2's
/// `((l2 - x_g2) / 3) F (l2 - x_g2) / EI2`. The modal equilibrium `K q = J^T F`
/// (the tip Jacobian's modal columns: link 1's psi(l1) + l2 psi'(l1)) is solved
/// here; the curvature's modal series converges like 1/n^2 (as link 2's,
/// crates/flexarm-core/tests/strain_gauge.rs), so the error must shrink as modes are added.
#[test]
fn link1_gauge_reads_the_static_moment_of_a_tip_force() {
    let f = 2.0; // N
    let (x_g1, x_g2) = (0.05, 0.1);
    let reading = |n1: usize, n2: usize| {
        let mut p = params(n1, n2, Boundary::ClampedMass);
        p.link1_beam.as_mut().unwrap().gauge_position = x_g1;
        p.gauge_position = x_g2;
        let m = Model::new(p).unwrap();
        let d = m.dof();
        let a0 = vec![0.0; d];
        let mut jac = vec![0.0; 2 * d];
        m.tip_jacobian_into(&a0, &mut jac);
        let nq = d - 2;
        let k = m.stiffness_matrix();
        let kq = nalgebra::DMatrix::from_fn(nq, nq, |i, j| k[(2 + i) * d + 2 + j]);
        // The tip moves along +Y for theta = 0: F along +Y does the work J_Y^T F.
        let rhs = nalgebra::DVector::from_fn(nq, |i, _| jac[d + 2 + i] * f);
        let q = kq.lu().solve(&rhs).unwrap();
        let mut a = a0.clone();
        a[2..].copy_from_slice(q.as_slice());
        (m.link1_strain_gauge_angle(&a), m.strain_gauge_angle(&a), m)
    };
    let (_, _, m) = reading(1, 1);
    let fb = m.params.link1_beam.as_ref().unwrap();
    let (l1, l2) = (m.params.link1.length, m.params.link2.length);
    let ei1 = fb.youngs_modulus * fb.area_moment;
    let ei2 = m.params.link2.youngs_modulus * m.params.link2.area_moment;
    let exact1 = (l1 - x_g1) / 3.0 * f * (l1 + l2 - x_g1) / ei1;
    let exact2 = (l2 - x_g2) / 3.0 * f * (l2 - x_g2) / ei2;
    let mut errors = Vec::new();
    for n in [2, 4, 8, 16] {
        let (g1, g2, _) = reading(n, n);
        let (e1, e2) = ((g1 / exact1 - 1.0).abs(), (g2 / exact2 - 1.0).abs());
        println!("{n} + {n} modes: link 1 {g1:.6e} rad (closed form {exact1:.6e}, rel {e1:.1e}); link 2 {g2:.6e} ({exact2:.6e}, rel {e2:.1e})");
        errors.push((e1, e2));
    }
    // Measured: link 1 5.1e-3, 1.4e-5, 3.7e-5, 3.9e-6 (its error changes sign
    // between 2 and 4 modes: the clamped-mass shapes carry most of the tip moment);
    // link 2 falls by about 4 a doubling.
    let (e1_16, e2_16) = errors[3];
    assert!(e1_16 < 1e-4 && e1_16 < errors[0].0 / 10.0, "link 1 with 16 modes: rel {e1_16:e} ({errors:?})");
    for w in errors.windows(2) {
        assert!(w[1].1 < w[0].1, "link 2's error did not shrink: {errors:?}");
    }
    assert!(e2_16 < 2e-4, "link 2 with 16 modes: rel {e2_16:e}");
    // A rigid link 1 reads 0.
    let rigid = Model::new(ArmParams::choi1998(2)).unwrap();
    assert_eq!(rigid.link1_strain_gauge_angle(&[0.1, 0.2, 1e-3, 1e-4]), 0.0);
}

/// `arm.link1.tip_inertia`, the body on link 1's tip that turns with it (motor 2's
/// housing): on a rigid link 1 it is joint 1's inertia; on a flexible one, with
/// joint 2 locked, it is the same body as a hub inertia (which turns with link 2),
/// and with joint 2 free it is not (the housing does not turn with theta2).
#[test]
fn the_housing_turns_with_link1s_tip_not_with_link2() {
    let js = 0.05;
    // Rigid link 1: M equals the one with js added to link 1's inertia.
    let mut a = ArmParams::choi1998(2);
    a.link1_tip_inertia = js;
    let mut b = ArmParams::choi1998(2);
    b.link1.inertia += js;
    let (ma, mb) = (Model::new(a).unwrap(), Model::new(b).unwrap());
    let q = [0.3, -1.1, 2e-3, -4e-4];
    let (xa, xb) = (ma.mass_matrix(&q).unwrap(), mb.mass_matrix(&q).unwrap());
    for (x, y) in xa.iter().zip(&xb) {
        assert!((x - y).abs() <= 1e-15 * y.abs().max(1.0), "{x} vs {y}");
    }
    // Flexible link 1: the housing against the same inertia as link 2's hub.
    let build = |housing: bool| {
        let mut p = params(4, 3, Boundary::ClampedMass);
        if housing {
            p.link1_tip_inertia += js;
        } else {
            p.hub_inertia += js;
        }
        Model::new(p).unwrap()
    };
    let (mh, mr) = (build(true), build(false));
    let d = mh.dof();
    let freqs = |m: &Model, locked: [bool; 2]| -> Vec<f64> {
        flexarm::analysis::linearize_locked(m, &vec![0.0; d], &vec![0.0; d], [0.0; 2], locked)
            .unwrap()
            .oscillatory
            .iter()
            .map(|o| o.frequency_hz)
            .collect()
    };
    for locked in [[true, true], [false, true]] {
        let (fh, fr) = (freqs(&mh, locked), freqs(&mr, locked));
        println!("joint 2 locked, joint 1 locked {}: housing {fh:.6?} Hz, hub {fr:.6?} Hz", locked[0]);
        for (x, y) in fh.iter().zip(&fr) {
            // Equal bodies: the linearisation's central differences differ by 1e-9.
            assert!((x / y - 1.0).abs() < 1e-8, "{locked:?}: {x} vs {y}");
        }
    }
    let (fh, fr) = (freqs(&mh, [true, false]), freqs(&mr, [true, false]));
    println!("joint 2 free: housing {fh:.6?} Hz, hub {fr:.6?} Hz");
    // With joint 2 free the hub's inertia is on joint 2's axis and slows link 2's
    // swing; the housing's is not: the first free mode is higher with the housing.
    assert!(fh[0] > fr[0] * 1.05, "{fh:?} vs {fr:?}");
}
