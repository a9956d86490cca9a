//! The beam's axial shortening in full (`arm.link2.axial_shortening`,
//! `arm.link1.axial_shortening`; docs/model.md, "Axial shortening"): the model's
//! closed forms against central differences of M, H and the tip (rigid and flexible
//! link 1, gravity), the block solve against a dense one, the joint rows against
//! the equations of motion, the points' shortening against a quadrature of its own,
//! the circle's fast gap path against the general one and against differences, the
//! joint constraint f(dE, u_l) and its brackets against differences, energy
//! conservation in free motion, the closed loop on the paper's surface, and the
//! scenario's keys. The comparison with an independent model and with a
//! geometrically exact beam is in tests/python (test_axial_reference.py,
//! test_exudyn_axial.py).

#[path = "support/diff.rs"]
mod diff;
#[path = "support/rng.rs"]
mod rng;

use flexarm::beam::{Boundary, ShorteningTable};
use flexarm::constraint::{Brackets, BracketWork, JointConstraint, Side, Surface};
use flexarm::integrate::{IntegratorKind, IntegratorOptions};
use flexarm::model::{ArmParams, Data, Link1Beam, Model};
use flexarm::sim::Simulator;
use flexarm::Scenario;
use rng::Rng;

/// The paper's arm with the key, a tip body with rotary inertia, a hub at joint 2
/// and (optionally) gravity: every term of the rigid link 1's path.
fn rigid(modes: usize, gravity: f64) -> Model {
    let mut p = ArmParams::choi1998(modes);
    p.axial_shortening = true;
    p.link2.tip_inertia = 1e-5;
    p.hub_mass = 0.1;
    p.hub_inertia = 1e-4;
    p.gravity = gravity;
    Model::new(p).unwrap()
}

/// Both links flexible (link 1 a 20 x 20 mm aluminium bar on a hub), either key.
fn flexible(n1: usize, n2: usize, axial1: bool, axial2: bool) -> Model {
    let mut p = ArmParams::choi1998(n2);
    p.link1.mass = 0.0;
    p.link1.inertia = 5e-3;
    p.link1.com = 0.0;
    p.link2.tip_inertia = 1e-5;
    p.hub_mass = 0.1;
    p.hub_inertia = 1e-4;
    p.link1_tip_inertia = 2e-5;
    p.axial_shortening = axial2;
    p.link1_beam = Some(Link1Beam {
        density: 2800.0,
        area: 4e-4,
        area_moment: 0.02f64.powi(4) / 12.0,
        youngs_modulus: 70e9,
        modes: n1,
        boundary: Boundary::ClampedMass,
        damping_ratio: 0.0,
        gauge_position: 0.0,
        axial_shortening: axial1,
    });
    Model::new(p).unwrap()
}

/// Every model of the checks below.
fn models() -> Vec<(&'static str, Model)> {
    vec![
        ("rigid link 1, 3 modes", rigid(3, 0.0)),
        ("rigid link 1, 3 modes, gravity", rigid(3, 9.81)),
        ("both links, link 2's key", flexible(2, 2, false, true)),
        ("both links, link 1's key", flexible(2, 2, true, false)),
        ("both links, both keys", flexible(2, 3, true, true)),
    ]
}

/// A state with deflections of up to 5 mm in each link's first mode, falling as
/// `1/k^2` in its k-th (a smooth shape: the shortening's terms far above rounding,
/// and M positive definite, which the second-order T does not guarantee for any
/// deflection: with 1 cm in both links' modes the soft direction of the clamp
/// turning against link 2's modes, of inertia 1e-4 kg m^2 here, can lose it), and
/// rates of a few rad/s.
fn random_state(rng: &mut Rng, m: &Model) -> (Vec<f64>, Vec<f64>) {
    let d = m.dof();
    let n1 = m.link1_modes();
    let order = |i: usize| (if i < 2 + n1 { i - 1 } else { i - 1 - n1 }) as f64;
    let a = (0..d).map(|i| if i < 2 { rng.uniform(-1.5, 1.5) } else { rng.uniform(-0.005, 0.005) / order(i).powi(2) }).collect();
    let v = (0..d).map(|i| if i < 2 { rng.uniform(-3.0, 3.0) } else { rng.uniform(-0.3, 0.3) / order(i) }).collect();
    (a, v)
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |s, v| s.max(v.abs()))
}

#[test]
fn mass_matrix_partials_and_rate_equal_central_differences() {
    let mut rng = Rng(0xa11a_1000_0000_0001);
    for (name, m) in models() {
        let d = m.dof();
        for _ in 0..4 {
            let (a, v) = random_state(&mut rng, &m);
            let scale = max_abs(&m.mass_matrix(&a).unwrap());
            let mut dm = vec![0.0; d * d];
            let mut expect = vec![0.0; d];
            let mut worst = 0.0f64;
            for k in 0..d {
                m.mass_matrix_partial_into(&a, k, &mut dm);
                let h = if k < 2 { 1e-5 } else { 1e-7 };
                let (mut ap, mut am) = (a.clone(), a.clone());
                ap[k] += h;
                am[k] -= h;
                let (mp, mn) = (m.mass_matrix(&ap).unwrap(), m.mass_matrix(&am).unwrap());
                for i in 0..d * d {
                    let fd = (mp[i] - mn[i]) / (2.0 * h);
                    worst = worst.max((fd - dm[i]).abs() * if k < 2 { 1.0 } else { 0.01 } / scale);
                }
                for i in 0..d {
                    expect[i] += v[k] * (0..d).map(|j| dm[i * d + j] * v[j]).sum::<f64>();
                }
            }
            assert!(worst < 1e-8, "{name}: dM/da against differences, {worst:e} of max |M|");
            let mut mdot = vec![0.0; d];
            m.mass_matrix_rate_times_into(&a, &v, &mut mdot);
            let e = (0..d).map(|i| (mdot[i] - expect[i]).abs()).fold(0.0, f64::max) / (scale * (1.0 + max_abs(&v)).powi(2));
            assert!(e < 1e-13, "{name}: M_dot v against sum_k v_k (dM/da_k) v: {e:e}");
        }
    }
}

/// `dH/da` (the closed-form velocity terms and the potential's gradient, gravity's
/// on the shortened first moment) and `dH/dp` against central differences of H.
#[test]
fn hamiltonian_gradient_equals_differences_of_h() {
    let mut rng = Rng(0xa11a_1000_0000_0002);
    for (name, m) in models() {
        let d = m.dof();
        let mut data = Data::new(&m);
        for _ in 0..4 {
            let (a, v) = random_state(&mut rng, &m);
            let mut p = vec![0.0; d];
            m.momentum_into(&mut data, &a, &v, &mut p).unwrap();
            let (mut ha, mut hp) = (vec![0.0; d], vec![0.0; d]);
            m.hamiltonian_gradient_into(&mut data, &a, &p, &mut ha, &mut hp).unwrap();
            let mut h = |a: &[f64], p: &[f64]| m.hamiltonian(&mut data, a, p).unwrap();
            let hscale = h(&a, &p).abs() + 1.0;
            for k in 0..d {
                let s = if k < 2 { 1e-5 } else { 1e-7 };
                let (mut ap, mut am) = (a.clone(), a.clone());
                ap[k] += s;
                am[k] -= s;
                let fd = (h(&ap, &p) - h(&am, &p)) / (2.0 * s);
                let tol = 1e-8 * hscale / if k < 2 { 1.0 } else { 0.01 };
                assert!((fd - ha[k]).abs() < tol, "{name}: dH/da_{k} {} vs {fd}", ha[k]);
                let (mut pp, mut pm) = (p.clone(), p.clone());
                pp[k] += 1e-6;
                pm[k] -= 1e-6;
                let fd = (h(&a, &pp) - h(&a, &pm)) / 2e-6;
                assert!((fd - hp[k]).abs() < 1e-7 * (1.0 + hp[k].abs()), "{name}: dH/dp_{k} {} vs {fd}", hp[k]);
                assert!((hp[k] - v[k]).abs() < 1e-9 * (1.0 + v[k].abs()), "{name}: dH/dp = M^-1 p");
            }
        }
    }
}

/// The block elimination (the modal block stays the constant C; `M1q` gains `-l1
/// s2 G1 q`) against a dense LU solve of M, and the two-column solve of the gap's
/// gradient (theta2, dE and u_l) against the general one.
#[test]
fn block_solve_equals_the_dense_solve() {
    let mut rng = Rng(0xa11a_1000_0000_0003);
    for n in [1, 3, 8, 20] {
        let m = rigid(n, 9.81);
        let d = m.dof();
        let mut data = Data::new(&m);
        for _ in 0..5 {
            let (a, _) = random_state(&mut rng, &m);
            let b: Vec<f64> = (0..d).map(|_| rng.uniform(-1.0, 1.0)).collect();
            m.factor_mass_matrix(&mut data, &a).unwrap();
            let mut x = b.clone();
            m.solve_factored(&data, &mut x);
            let mm = nalgebra::DMatrix::from_row_slice(d, d, &m.mass_matrix(&a).unwrap());
            let r = mm.clone().lu().solve(&nalgebra::DVector::from_column_slice(&b)).unwrap();
            let e = (0..d).map(|i| (x[i] - r[i]).abs()).fold(0.0, f64::max) / max_abs(r.as_slice());
            assert!(e < 1e-11, "n = {n}: block solve against dense, {e:e}");
            // M^-1 [0, g1, g_de phi(l2) + g_ul du_l/dq].
            let (g1, g_de, g_ul) = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
            let mut du = vec![0.0; n];
            m.tip_shortening_gradient_into(&a, &mut du);
            let mut rhs = vec![0.0; d];
            rhs[1] = g1;
            for j in 0..n {
                rhs[2 + j] = g_de * m.beam.tip[j] + g_ul * du[j];
            }
            let mut x2 = vec![0.0; d];
            m.solve_elbow_tip_factored(&data, &a, g1, g_de, g_ul, &mut x2);
            m.solve_factored(&data, &mut rhs);
            let e = (0..d).map(|i| (x2[i] - rhs[i]).abs()).fold(0.0, f64::max) / max_abs(&rhs);
            assert!(e < 1e-12, "n = {n}: solve_elbow_tip_factored against solve_factored, {e:e}");
        }
    }
}

/// `joint_terms` (the laws' computed torque) against the equations of motion: with
/// zero torque, `M_jj theta_ddot + M_jq q_ddot + n = 0` at the accelerations of
/// `dynamics_into`.
#[test]
fn joint_terms_close_the_equations_of_motion() {
    let mut rng = Rng(0xa11a_1000_0000_0004);
    for (name, m) in models() {
        let d = m.dof();
        let mut data = Data::new(&m);
        for _ in 0..4 {
            let (a, v) = random_state(&mut rng, &m);
            let mut y = vec![0.0; 2 * d];
            y[..d].copy_from_slice(&a);
            let (ya, yp) = y.split_at_mut(d);
            m.momentum_into(&mut data, ya, &v, yp).unwrap();
            let mut yd = vec![0.0; 2 * d];
            m.dynamics_into(&mut data, &y, [0.0; 2], None, &mut yd).unwrap();
            let mut acc = vec![0.0; d];
            m.mass_matrix_rate_times_into(&a, &v, &mut acc);
            for i in 0..d {
                acc[i] = yd[d + i] - acc[i];
            }
            m.factor_mass_matrix(&mut data, &a).unwrap();
            m.solve_factored(&data, &mut acc);
            let mm = m.mass_matrix(&a).unwrap();
            let (mjj, nn) = m.joint_terms(&a, &v).unwrap();
            assert!((mjj[0] - mm[0]).abs() < 1e-15 * mm[0] && (mjj[1] - mm[1]).abs() < 1e-15 * mm[0] && mjj[2] == mm[d + 1]);
            for r in 0..2 {
                let lhs: f64 = (0..d).map(|j| mm[r * d + j] * acc[j]).sum::<f64>() + nn[r];
                let scale = max_abs(&nn) + (0..d).map(|j| (mm[r * d + j] * acc[j]).abs()).sum::<f64>();
                assert!(lhs.abs() < 1e-11 * scale, "{name}: joint row {r}: {lhs:e} (scale {scale:e})");
            }
        }
    }
}

/// The tip (at `(l2 + u_l, dE)` in link 2's frame), its Jacobian and `J_dot v`
/// against differences; the point at `l2` is the tip to the bit; joint 2 sits at
/// `(l1 + U, u)` in link 1's root frame.
#[test]
fn tip_kinematics_match_differences() {
    let mut rng = Rng(0xa11a_1000_0000_0005);
    for (name, m) in models() {
        let d = m.dof();
        let mut jac = vec![0.0; 2 * d];
        for _ in 0..6 {
            let (a, v) = random_state(&mut rng, &m);
            let tip = m.tip_jacobian_position_into(&a, &mut jac);
            let pt = m.point_position(&a, m.params.link2.length);
            if m.link1_modes() == 0 {
                assert_eq!(tip, m.tip_position(&a), "{name}");
                assert_eq!(pt, tip, "{name}: the point at l2 is the tip");
            } else {
                // The flexible path sums the tip in another order (as without the keys).
                let tp = m.tip_position(&a);
                assert!((tp[0] - tip[0]).abs() < 1e-15 && (tp[1] - tip[1]).abs() < 1e-15 && pt == tp, "{name}");
            }
            for k in 0..d {
                let fd = diff::central(|x| m.tip_position(x), &a, k, 1e-6);
                for r in 0..2 {
                    let fd = fd[r];
                    assert!((fd - jac[r * d + k]).abs() < 1e-8, "{name}: d tip_{r}/da_{k} {} vs {fd}", jac[r * d + k]);
                }
            }
            // With a_ddot = 0 the tip's acceleration is v^T (d^2 tip / da^2) v.
            let h = 1e-4;
            let at = |s: f64| -> Vec<f64> { a.iter().zip(&v).map(|(x, y)| x + s * y).collect() };
            let (tp, t0, tm) = (m.tip_position(&at(h)), m.tip_position(&a), m.tip_position(&at(-h)));
            let bias = m.tip_bias_acceleration(&a, &v);
            for r in 0..2 {
                let fd = (tp[r] - 2.0 * t0[r] + tm[r]) / (h * h);
                assert!((fd - bias[r]).abs() < 1e-5 * (1.0 + bias[r].abs()), "{name}: J_dot v [{r}] {} vs {fd}", bias[r]);
            }
            // Joint 2: link 1's point at l1, and link 2's point at 0.
            let l1 = m.params.link1.length;
            let (p1, p2) = (m.link1_point_position(&a, l1), m.point_position(&a, 0.0));
            assert!((p1[0] - p2[0]).abs() < 1e-15 && (p1[1] - p2[1]).abs() < 1e-15, "{name}: joint 2 {p1:?} vs {p2:?}");
        }
    }
    // The tip's shortening itself: u_l = -1/2 q^T S_l q, and its gradient.
    let m = rigid(3, 0.0);
    let a = [0.3, 0.7, 2e-3, -4e-4, 1e-4];
    let ul = m.tip_shortening(&a);
    let mut du = vec![0.0; 3];
    m.tip_shortening_gradient_into(&a, &mut du);
    for j in 0..3 {
        let (mut ap, mut am) = (a, a);
        ap[2 + j] += 1e-7;
        am[2 + j] -= 1e-7;
        let fd = (m.tip_shortening(&ap) - m.tip_shortening(&am)) / 2e-7;
        assert!((fd - du[j]).abs() < 1e-9, "du_l/dq_{j} {} vs {fd}", du[j]);
    }
    assert!(ul < 0.0 && ul > -1e-4, "u_l = {ul}");
    // The tip's distance along link 2's axis: l2 + u_l with the key, l2 itself
    // (to the bit, nothing added) without it.
    assert_eq!(m.tip_axis_length(&a), m.params.link2.length + ul);
    let off = Model::new(ArmParams::choi1998(3)).unwrap();
    assert_eq!(off.tip_axis_length(&a).to_bits(), off.params.link2.length.to_bits());
    assert_eq!(off.tip_shortening(&a), 0.0);
    // The paper's beam with q1 = 2 mm in its first clamped-mass mode: -13.57 um
    // (docs/model.md; S_l,11 = 6.78532 1/m).
    let p = Model::new(ArmParams { axial_shortening: true, ..ArmParams::choi1998(2) }).unwrap();
    assert!((p.beam.s_l[0] - 6.78532).abs() < 1e-5, "S_l,11 = {}", p.beam.s_l[0]);
    assert!((p.beam.g1[0] - 0.58427).abs() < 1e-5, "G1_11 = {}", p.beam.g1[0]);
    let ul = p.tip_shortening(&[0.0, 0.0, 2e-3, 0.0]);
    assert!((ul + 13.5706e-6).abs() < 1e-9, "u_l = {ul}");
}

/// The points' shortening `u(x) = -1/2 int_0^x w'^2` from the table (panel ends and
/// the Gauss rule on the last part) against composite Simpson on 20000 panels of
/// the modes' slopes.
#[test]
fn point_shortening_matches_an_independent_quadrature() {
    let m = rigid(6, 0.0);
    let beam = &m.beam;
    let table = ShorteningTable::new(beam);
    let q = [3e-3, -1e-3, 4e-4, 2e-4, -1e-4, 5e-5];
    let slope2 = |x: f64| -> f64 {
        let w: f64 = beam.modes.iter().zip(&q).map(|(md, qj)| md.eval(x)[1] * qj).sum();
        w * w
    };
    let l = beam.params.length;
    for x in [0.0, 1e-3, 0.0078125, 0.1, 0.2345, 0.25, 0.4999, l] {
        let n = 20000;
        let h = x / n as f64;
        let simpson = if x == 0.0 {
            0.0
        } else {
            (0..=n).map(|i| slope2(i as f64 * h) * if i == 0 || i == n { 1.0 } else if i % 2 == 1 { 4.0 } else { 2.0 }).sum::<f64>() * h / 3.0
        };
        let u = table.shortening(beam, x, &q);
        assert!((u + 0.5 * simpson).abs() < 1e-12 * (1e-9 + simpson), "x = {x}: u {u:e} vs {:e}", -0.5 * simpson);
    }
    assert_eq!(table.shortening(beam, l, &q), m.tip_shortening(&[0.0, 0.0, q[0], q[1], q[2], q[3], q[4], q[5]]));
}

/// The circle about joint 1 with the shortening: the fast path (theta2, dE, u_l)
/// against the general one through the tip Jacobian, and the gap's rate and kappa
/// against differences along the velocity.
#[test]
fn gap_fast_path_matches_the_general_path_and_differences() {
    let mut rng = Rng(0xa11a_1000_0000_0006);
    for n in [1, 3, 8] {
        let m = rigid(n, 0.0);
        let d = m.dof();
        for side in [Side::Outside, Side::Inside] {
            for _ in 0..20 {
                let surface = Surface::centred_circle(rng.uniform(0.5, 0.9), side);
                let (a, v) = random_state(&mut rng, &m);
                let mut jt = vec![0.0; 2 * d];
                let (mut g_fast, mut g_gen) = (vec![0.0; d], vec![0.0; d]);
                let fast = surface.gap_terms_into(&m, &a, &v, &mut jt, &mut g_fast);
                let gen = surface.gap_terms_general_into(&m, &a, &v, &mut jt, &mut g_gen);
                let scale = 1.0 + v.iter().map(|x| x * x).sum::<f64>();
                for (x, y, what) in [(fast.g, gen.g, "g"), (fast.g_dot, gen.g_dot, "g_dot"), (fast.kappa, gen.kappa, "kappa"), (fast.tangent_speed, gen.tangent_speed, "tangent speed")] {
                    assert!((x - y).abs() < 1e-12 * scale, "n = {n}: {what} {x} vs general {y}");
                }
                for i in 0..d {
                    assert!((g_fast[i] - g_gen[i]).abs() < 1e-12, "n = {n}: G[{i}] {} vs {}", g_fast[i], g_gen[i]);
                }
                let h = 1e-6;
                let at = |s: f64| -> Vec<f64> { a.iter().zip(&v).map(|(x, y)| x + s * y).collect() };
                let fd = (surface.gap(&m, &at(h)) - surface.gap(&m, &at(-h))) / (2.0 * h);
                assert!((fast.g_dot - fd).abs() < 1e-7 * scale, "n = {n}: g_dot {} vs {fd}", fast.g_dot);
                let (mut gp, mut gm) = (vec![0.0; d], vec![0.0; d]);
                surface.gap_gradient_into(&m, &at(h), &mut jt, &mut gp);
                surface.gap_gradient_into(&m, &at(-h), &mut jt, &mut gm);
                let fd: f64 = (0..d).map(|i| (gp[i] - gm[i]) / (2.0 * h) * v[i]).sum();
                assert!((fast.kappa - fd).abs() < 1e-7 * (scale + fast.kappa.abs()), "n = {n}: kappa {} vs {fd}", fast.kappa);
            }
        }
    }
}

/// The joint constraint `Phi1 = k (theta2 - f(dE, u_l))`: f puts the tip on the
/// circle, its derivatives in dE and u_l against differences, Phi1's gradient and
/// Phi2's phase-space gradient (the brackets) against differences.
#[test]
fn joint_constraint_with_the_shortening_matches_differences() {
    let mut rng = Rng(0xa11a_1000_0000_0007);
    let m = rigid(3, 0.0);
    let d = m.dof();
    let mut data = Data::new(&m);
    let mut work = BracketWork::new(&m);
    let mut br = Brackets::new(&m);
    for (branch, side) in [(1.0, Side::Outside), (-1.0, Side::Outside), (1.0, Side::Inside)] {
        let surface = Surface::centred_circle(0.75, side);
        let c = JointConstraint::new(surface.centred().unwrap(), branch);
        for _ in 0..6 {
            let (mut a, v) = random_state(&mut rng, &m);
            let (de, ul) = (m.tip_deflection(&a), m.tip_shortening(&a));
            let e = c.elbow(&m, de, ul).unwrap();
            a[1] = e.theta2;
            assert!(surface.radius_error(&m, &a).unwrap().abs() < 1e-15, "f(dE, u_l) puts the tip on the circle");
            let f = |de: f64, ul: f64| c.elbow(&m, de, ul).unwrap().theta2;
            let h = 1e-5;
            let fe = (f(de + h, ul) - f(de - h, ul)) / (2.0 * h);
            let fu = (f(de, ul + h) - f(de, ul - h)) / (2.0 * h);
            let fee = (f(de + h, ul) - 2.0 * f(de, ul) + f(de - h, ul)) / (h * h);
            let fuu = (f(de, ul + h) - 2.0 * f(de, ul) + f(de, ul - h)) / (h * h);
            let feu = (f(de + h, ul + h) - f(de + h, ul - h) - f(de - h, ul + h) + f(de - h, ul - h)) / (4.0 * h * h);
            for (x, y, what) in [(e.d1, fe, "f_dE"), (e.d_ul, fu, "f_ul"), (e.d2, fee, "f_dEdE"), (e.d2_ul, fuu, "f_ulul"), (e.d2_de_ul, feu, "f_dEul")] {
                assert!((x - y).abs() < 1e-5 * (1.0 + x.abs()), "{what} {x} vs {y}");
            }
            // Phi1's gradient and Phi2 = dPhi1/da . M^-1 p's, against differences.
            let mut p = vec![0.0; d];
            m.momentum_into(&mut data, &a, &v, &mut p).unwrap();
            br.evaluate(&m, &mut data, &mut work, &c, &a, &p).unwrap();
            let (phi1_a, phi2_a, phi2_p) = (br.phi1_a.clone(), br.phi2_a.clone(), br.phi2_p.clone());
            let mut grad = vec![0.0; d];
            let mut phi = |a: &[f64], p: &[f64]| {
                br.evaluate(&m, &mut data, &mut work, &c, a, p).unwrap();
                (br.phi1, br.phi2)
            };
            for k in 0..d {
                let h = if k < 2 { 1e-6 } else { 1e-8 };
                let (mut ap, mut am) = (a.clone(), a.clone());
                ap[k] += h;
                am[k] -= h;
                let ((f1p, f2p), (f1m, f2m)) = (phi(&ap, &p), phi(&am, &p));
                let (fd1, fd2) = ((f1p - f1m) / (2.0 * h), (f2p - f2m) / (2.0 * h));
                assert!((fd1 - phi1_a[k]).abs() < 1e-6 * (1.0 + phi1_a[k].abs()), "dPhi1/da_{k} {} vs {fd1}", phi1_a[k]);
                assert!((fd2 - phi2_a[k]).abs() < 1e-5 * (1.0 + phi2_a[k].abs()), "dPhi2/da_{k} {} vs {fd2}", phi2_a[k]);
                let (mut pp, mut pm) = (p.clone(), p.clone());
                pp[k] += 1e-6;
                pm[k] -= 1e-6;
                let fd = (phi(&a, &pp).1 - phi(&a, &pm).1) / 2e-6;
                assert!((fd - phi2_p[k]).abs() < 1e-6 * (1.0 + phi2_p[k].abs()), "dPhi2/dp_{k} {} vs {fd}", phi2_p[k]);
            }
            c.phi1_into(&m, &a, &mut grad).unwrap();
            assert_eq!(grad, phi1_a);
        }
    }
}

/// Free motion with the key conserves the Hamiltonian to the integrator's
/// tolerance (and the drift falls with it): the rigid link 1 in a horizontal and
/// in a vertical plane, both links flexible with both keys.
#[test]
fn free_motion_with_the_key_conserves_energy() {
    for (name, m) in [("rigid link 1", rigid(3, 0.0)), ("rigid link 1, gravity", rigid(3, 9.81)), ("both links, both keys", flexible(2, 2, true, true))] {
        let d = m.dof();
        let (mut a, mut ad) = (vec![0.0; d], vec![0.0; d]);
        a[1] = 0.7;
        ad[0] = 4.0;
        ad[1] = -1.0;
        a[d - 1] = 1e-4;
        a[2] = 2e-3;
        let drift = |rtol: f64| {
            let opts = IntegratorOptions { rtol, atol: rtol * 1e-4, dt: 0.01, ..Default::default() };
            let mut sim = Simulator::from_parts(m.clone(), IntegratorKind::Rk853, &opts, &a, &ad, 2.0, 0.01, 0.01).unwrap();
            sim.run().unwrap();
            let log = sim.log();
            let e0 = log.energy[0];
            log.energy.iter().map(|e| ((e - e0) / e0).abs()).fold(0.0, f64::max)
        };
        let (tight, loose) = (drift(1e-11), drift(1e-7));
        println!("{name}: max |H - H0| / H0 over 2 s: {tight:.2e} at rtol 1e-11, {loose:.2e} at 1e-7");
        assert!(tight < 1e-9, "{name}: {tight:e}");
        assert!(loose > 10.0 * tight, "{name}: the drift is the integrator's: {loose:e} vs {tight:e}");
    }
}

/// With zero deflection the key changes nothing (M at q = 0, the tip with the
/// beam straight), and the Southwell term alone is what geometric_stiffening adds.
#[test]
fn at_zero_deflection_the_key_changes_nothing() {
    let off = Model::new(ArmParams::choi1998(3)).unwrap();
    let on = Model::new(ArmParams { axial_shortening: true, ..ArmParams::choi1998(3) }).unwrap();
    let both = Model::new(ArmParams { axial_shortening: true, geometric_stiffening: true, ..ArmParams::choi1998(3) }).unwrap();
    let a = [0.4, 1.1, 0.0, 0.0, 0.0];
    let (m0, m1) = (off.mass_matrix(&a).unwrap(), on.mass_matrix(&a).unwrap());
    for i in 0..m0.len() {
        assert!((m0[i] - m1[i]).abs() <= 1e-15 * m0[0], "M[{i}]");
    }
    assert_eq!(off.tip_position(&a), on.tip_position(&a));
    // Both keys are the new key alone, to the bit.
    let a = [0.4, 1.1, 2e-3, -1e-4, 3e-5];
    assert_eq!(on.mass_matrix(&a).unwrap(), both.mass_matrix(&a).unwrap());
    assert_eq!(on.tip_position(&a), both.tip_position(&a));
}

const PAPER: &str = include_str!("../examples/choi1998.toml");
const TWO_LINKS: &str = include_str!("../examples/two-flexible-links.toml");

/// `text` with `line` inserted after the first line that starts with `table`
/// (appended, `table` and all, where there is none).
fn with(text: &str, edits: &[(&str, &str)]) -> Result<Scenario, String> {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    for (table, line) in edits {
        match lines.iter().position(|l| l.trim_start().starts_with(table)) {
            Some(i) => lines.insert(i + 1, (*line).to_owned()),
            None => lines.extend([table.to_string(), line.to_string()]),
        }
    }
    Scenario::parse(&lines.join("\n"), Some("variant.toml".into())).map_err(|e| e.to_string())
}

/// The keys: `arm.link2.axial_shortening` with a surface, gravity and every law
/// (refused before only because the stiffening term was partial);
/// `geometric_stiffening` alone keeps its refusals; `arm.link1.axial_shortening`
/// needs a flexible link 1; with a flexible link 1 link 2's key runs.
#[test]
fn the_keys_lift_the_partial_terms_refusals() {
    let on = "axial_shortening = true";
    let gs = "geometric_stiffening = true";
    // The paper's case (a surface, the Hamiltonian law) with the key.
    let sc = with(PAPER, &[("[arm.link2]", on)]).unwrap();
    assert!(sc.experiment.arm.axial_shortening);
    let e = with(PAPER, &[("[arm.link2]", gs)]).unwrap_err();
    assert!(e.contains("arm.link2.geometric_stiffening") && e.contains("surface"), "{e}");
    let both = with(PAPER, &[("[arm.link2]", gs), ("[arm.link2]", on)]).unwrap();
    assert!(both.experiment.arm.axial_shortening && both.experiment.arm.geometric_stiffening);
    // Gravity.
    let free = with(PAPER, &[("[arm.link2]", on), ("[arm]", "gravity = 9.81")]).unwrap().replace(&[]).unwrap();
    assert_eq!(free.experiment.arm.gravity, 9.81);
    // Link 1's key without a flexible link 1.
    let e = with(PAPER, &[("[arm.link1]", on)]).unwrap_err();
    assert!(e.contains("arm.link1.axial_shortening") && e.contains("arm.link1.modes"), "{e}");
    // A flexible link 1: either key, both; geometric_stiffening alone is refused.
    let sc = with(TWO_LINKS, &[("[arm.link1]", on), ("[arm.link2]", on)]).unwrap();
    assert!(sc.experiment.arm.axial_shortening && sc.experiment.arm.link1_beam.as_ref().unwrap().axial_shortening);
    Model::new(sc.experiment.arm.clone()).unwrap();
    let e = with(TWO_LINKS, &[("[arm.link2]", gs)]).unwrap_err();
    assert!(e.contains("arm.link1.modes") && e.contains("geometric_stiffening"), "{e}");
    with(TWO_LINKS, &[("[arm.link2]", gs), ("[arm.link2]", on)]).unwrap();
    // The resolved file keeps the keys (to_toml reads back the same experiment).
    let sc = with(TWO_LINKS, &[("[arm.link1]", on)]).unwrap();
    let back = Scenario::parse(&sc.to_toml(), None).unwrap();
    assert!(back.same_experiment(&sc) && back.experiment.arm.link1_beam.as_ref().unwrap().axial_shortening);
}

/// The paper's closed loop (the Hamiltonian law on the circle, the plastic impact,
/// contact to the end), 5 s, with the key: the tip stays on the surface (the fast
/// gap path and the constraint with u_l), the law holds its multiplier as without
/// the key (the shortening of a beam bent by millimetres moves the force little),
/// and the energy balance closes.
#[test]
fn the_paper_case_runs_in_contact_with_the_key() {
    let short = PAPER.replace("duration = 15.0 ", "duration = 5.0 ");
    let run = |key: bool| {
        let edits: &[(&str, &str)] = if key { &[("[arm.link2]", "axial_shortening = true")] } else { &[] };
        let sc = with(&short, edits).unwrap();
        let mut sim = Simulator::new(&sc).unwrap();
        sim.run().unwrap();
        (sim.stats().max_contact_radius_error, sim.take_log())
    };
    let ((err_on, on), (_, off)) = (run(true), run(false));
    let last = on.len() - 1;
    let worst = on.residual.iter().fold(0.0f64, |s, r| s.max(r.abs()));
    println!(
        "paper case, 5 s, with the key: max radius error {err_on:.2e} m, lambda1 at the end {:.6} N m (without the key {:.6}), \
         max |residual| {worst:.2e} J",
        on.lambda[2 * last], off.lambda[2 * last]
    );
    assert!(on.t[last] > 4.99 && on.in_contact[last]);
    assert!(err_on < 1e-9, "{err_on:e}");
    assert!((on.lambda[2 * last] - 1.0).abs() < 1e-2, "lambda1 {}", on.lambda[2 * last]);
    assert!((on.lambda[2 * last] - off.lambda[2 * last]).abs() < 1e-3);
    assert!(worst < 1e-6, "{worst:e}");
}

