//! The continuous-time linearisation of the plant (`analysis::linearize`): A and B
//! against the closed form at rest and against finite differences of an
//! independently written right-hand side, C against the tip kinematics, and the
//! frequencies against closed forms: the clamped beam (joints locked) and a
//! flexible link on a free hub of inertia J_h (joint 1 locked), each frequency
//! equation solved here by root finding.

use flexarm_core::analysis::{linearize, linearize_locked, Linearization, LINEAR_OUTPUTS};
use flexarm_core::model::{ArmParams, Model};

fn model(f: impl FnOnce(&mut ArmParams)) -> Model {
    let mut p = ArmParams::choi1998(3);
    f(&mut p);
    Model::new(p).unwrap()
}

fn at(m: &[f64], n: usize, i: usize, j: usize) -> f64 {
    m[i * n + j]
}

/// Dense solve of a small SPD system (independent of the model's block solve).
fn solve(m: &[f64], n: usize, b: &[f64]) -> Vec<f64> {
    let mm = nalgebra::DMatrix::from_row_slice(n, n, m);
    mm.lu().solve(&nalgebra::DVector::from_column_slice(b)).unwrap().iter().copied().collect()
}

/// Accelerations from the Lagrangian form, written without the model's
/// Hamiltonian right-hand side: `M a_ddot = S tau - b o theta_dot - D q_dot - dV/da
/// - M_dot v + 1/2 [v^T M_,k v]_k`, with M's partials `dM/da_k` as matrices
/// (`mass_matrix_partial_into`, checked against differences in crates/flexarm-core/tests/model.rs)
/// and dV/da from the stiffness matrix (no gravity here).
fn lagrange_acceleration(m: &Model, a: &[f64], v: &[f64], tau: [f64; 2], zeta: f64, b: [f64; 2]) -> Vec<f64> {
    let d = m.dof();
    let mut mk = Vec::with_capacity(d);
    for k in 0..d {
        let mut out = vec![0.0; d * d];
        m.mass_matrix_partial_into(a, k, &mut out);
        mk.push(out);
    }
    let kmat = m.stiffness_matrix();
    let mut f = vec![0.0; d];
    f[0] = tau[0] - b[0] * v[0];
    f[1] = tau[1] - b[1] * v[1];
    for i in 0..d {
        for j in 0..d {
            f[i] -= kmat[i * d + j] * a[j];
            // - M_dot v = - sum_k M_,k v_k v
            for k in 0..d {
                f[i] -= mk[k][i * d + j] * v[k] * v[j];
            }
        }
        f[i] += 0.5 * (0..d).map(|j| (0..d).map(|l| v[j] * mk[i][j * d + l] * v[l]).sum::<f64>()).sum::<f64>();
    }
    let mb = m.params.link2.beam_mass();
    for (j, mode) in m.beam.modes.iter().enumerate() {
        f[2 + j] -= 2.0 * zeta * mode.omega * mb * v[2 + j];
    }
    solve(&m.mass_matrix(a).unwrap(), d, &f)
}

#[test]
fn at_rest_a_and_b_are_the_closed_form() {
    // x_dot = [[0, I], [-M^-1 K, -M^-1 Dfull]] x + [0; M^-1 S] tau at rest, for
    // the loaded arm with modal and joint damping (the velocity terms vanish).
    let zeta = 0.03;
    let bj = [0.2, 0.05];
    let m = model(|p| {
        p.damping_ratio = zeta;
        p.joint_damping = bj;
        p.hub_inertia = 2e-3;
        p.hub_mass = 0.3;
        p.link2.tip_inertia = 1e-5;
    });
    let d = m.dof();
    let a = [0.4, 1.1, 0.0, 0.0, 0.0];
    let lin = linearize(&m, &a, &[0.0; 5], [0.0; 2]).unwrap();
    let nx = 2 * d;
    assert_eq!(lin.states(), nx);
    assert_eq!(lin.names[..3], ["theta1", "theta2", "q1"]);
    assert_eq!(lin.names[d], "theta1_dot");
    let mm = m.mass_matrix(&a).unwrap();
    let kmat = m.stiffness_matrix();
    let mut dfull = vec![0.0; d * d];
    dfull[0] = bj[0];
    dfull[d + 1] = bj[1];
    for (j, mode) in m.beam.modes.iter().enumerate() {
        dfull[(2 + j) * d + 2 + j] = 2.0 * zeta * mode.omega * m.params.link2.beam_mass();
    }
    let mut worst: f64 = 0.0;
    for c in 0..d {
        let kc: Vec<f64> = (0..d).map(|i| -kmat[i * d + c]).collect();
        let dc: Vec<f64> = (0..d).map(|i| -dfull[i * d + c]).collect();
        let (ka, da) = (solve(&mm, d, &kc), solve(&mm, d, &dc));
        for r in 0..d {
            let (ga, gv) = (at(&lin.a, nx, d + r, c), at(&lin.a, nx, d + r, d + c));
            let scale_a = ka.iter().map(|x| x.abs()).fold(1.0, f64::max);
            let scale_v = da.iter().map(|x| x.abs()).fold(1.0, f64::max);
            worst = worst.max((ga - ka[r]).abs() / scale_a).max((gv - da[r]).abs() / scale_v);
            // The kinematic rows are exact.
            assert_eq!(at(&lin.a, nx, r, d + c), if r == c { 1.0 } else { 0.0 });
            assert_eq!(at(&lin.a, nx, r, c), 0.0);
        }
    }
    println!("at rest: max |A - closed form| / column scale = {worst:.2e}");
    assert!(worst < 1e-11, "{worst:e}");
    for u in 0..2 {
        let e: Vec<f64> = (0..d).map(|i| if i == u { 1.0 } else { 0.0 }).collect();
        let col = solve(&mm, d, &e);
        for r in 0..d {
            assert!((at(&lin.b, 2, d + r, u) - col[r]).abs() < 1e-10 * col.iter().map(|x| x.abs()).fold(0.0, f64::max));
            assert_eq!(at(&lin.b, 2, r, u), 0.0);
        }
    }
    assert!(lin.d.iter().all(|&x| x == 0.0) && lin.d.len() == 14);
}

#[test]
fn moving_a_matches_finite_differences_of_an_independent_right_hand_side() {
    // A moving, bent arm with every term on: A's velocity rows against central
    // differences of the Lagrangian-form accelerations written above.
    let (zeta, bj) = (0.02, [0.1, 0.03]);
    let m = model(|p| {
        p.damping_ratio = zeta;
        p.joint_damping = bj;
        p.hub_inertia = 1e-3;
        p.hub_mass = 0.5;
    });
    let d = m.dof();
    let a = [0.3, 0.9, 3e-3, -4e-4, 1e-4];
    let v = [0.8, -1.5, 0.05, -0.2, 0.3];
    let tau = [0.4, -0.1];
    let lin = linearize(&m, &a, &v, tau).unwrap();
    let nx = 2 * d;
    let mut worst: f64 = 0.0;
    for j in 0..nx {
        let h = 1e-5 * (1.0 + if j < d { a[j].abs() } else { v[j - d].abs() });
        let shifted = |s: f64| {
            let (mut aa, mut vv) = (a.to_vec(), v.to_vec());
            if j < d {
                aa[j] += s;
            } else {
                vv[j - d] += s;
            }
            lagrange_acceleration(&m, &aa, &vv, tau, zeta, bj)
        };
        let (fp, fm) = (shifted(h), shifted(-h));
        for r in 0..d {
            let fd = (fp[r] - fm[r]) / (2.0 * h);
            let got = at(&lin.a, nx, d + r, j);
            worst = worst.max((got - fd).abs() / (1.0 + fd.abs()));
        }
    }
    println!("moving: max |A - FD of the Lagrangian RHS| / (1 + |FD|) = {worst:.2e}");
    assert!(worst < 1e-6, "{worst:e}");
    // B does not depend on the velocity: M^-1 S.
    let mm = m.mass_matrix(&a).unwrap();
    let col = solve(&mm, d, &[1.0, 0.0, 0.0, 0.0, 0.0]);
    assert!((0..d).all(|r| (at(&lin.b, 2, d + r, 0) - col[r]).abs() < 1e-9 * col[0].abs()));
}

#[test]
fn c_is_the_tip_kinematics() {
    let m = model(|_| {});
    let d = m.dof();
    let a = [0.3, 0.9, 3e-3, -4e-4, 1e-4];
    let lin = linearize(&m, &a, &[0.0; 5], [0.0; 2]).unwrap();
    let nx = 2 * d;
    assert_eq!(LINEAR_OUTPUTS.len() * nx, lin.c.len());
    for j in 0..d {
        let h = 1e-6;
        let (mut ap, mut am) = (a.to_vec(), a.to_vec());
        ap[j] += h;
        am[j] -= h;
        let (tp, tm) = (m.tip_position(&ap), m.tip_position(&am));
        for k in 0..2 {
            let fd = (tp[k] - tm[k]) / (2.0 * h);
            assert!((at(&lin.c, nx, 4 + k, j) - fd).abs() < 1e-8, "tip {k} / a{j}");
        }
        let fd = (m.tip_deflection(&ap) - m.tip_deflection(&am)) / (2.0 * h);
        assert!((at(&lin.c, nx, 6, j) - fd).abs() < 1e-9);
        // Outputs never depend on the rates except the joint rates.
        assert_eq!(at(&lin.c, nx, 4, d + j), 0.0);
    }
    assert_eq!((at(&lin.c, nx, 0, 0), at(&lin.c, nx, 1, 1), at(&lin.c, nx, 2, d), at(&lin.c, nx, 3, d + 1)), (1.0, 1.0, 1.0, 1.0));
}

fn hz(lin: &Linearization) -> Vec<f64> {
    lin.oscillatory.iter().map(|o| o.frequency_hz).collect()
}

#[test]
fn joints_locked_give_the_clamped_beam_frequencies() {
    // Without tip body the clamped-mass and clamped-free problems coincide:
    // omega = (beta l)^2 sqrt(E I / rho A) / l^2 with beta l = 1.8751, 4.6941, 7.8548
    // (Blevins table 8-1).
    let m = model(|p| {
        p.link2.tip_mass = 0.0;
        p.damping_ratio = 0.01;
    });
    let b = &m.params.link2;
    let c = (b.youngs_modulus * b.area_moment / b.mass_per_length()).sqrt() / b.length.powi(2);
    let a = [0.2, 0.7, 0.0, 0.0, 0.0];
    let lin = linearize_locked(&m, &a, &[0.0; 5], [0.0; 2], [true, true]).unwrap();
    assert_eq!(lin.names, ["q1", "q2", "q3", "q1_dot", "q2_dot", "q3_dot"]);
    assert!(lin.b.iter().all(|&x| x == 0.0));
    let f = hz(&lin);
    for (k, bl) in [1.875104068711961, 4.694091132974175, 7.854757438237613].iter().enumerate() {
        let want = bl * bl * c / (2.0 * std::f64::consts::PI);
        println!("clamped mode {}: {:.6} Hz, closed form {want:.6} Hz, zeta {:.6}", k + 1, f[k], lin.oscillatory[k].damping_ratio);
        assert!((f[k] - want).abs() < 1e-7 * want, "{} vs {want}", f[k]);
        // Modal damping: each clamped mode has exactly the scenario's ratio.
        assert!((lin.oscillatory[k].damping_ratio - 0.01).abs() < 1e-7);
    }
    // With the tip mass and a tip inertia, the clamped-mass eigenproblem's.
    let m = model(|p| p.link2.tip_inertia = 2e-4);
    let lin = linearize_locked(&m, &a, &[0.0; 5], [0.0; 2], [true, true]).unwrap();
    for (o, w) in lin.oscillatory.iter().zip(m.natural_frequencies()) {
        assert!((o.frequency_hz * 2.0 * std::f64::consts::PI - w).abs() < 1e-7 * w);
    }
    // A locked joint must be at rest.
    assert!(linearize_locked(&m, &a, &[0.1, 0.0, 0.0, 0.0, 0.0], [0.0; 2], [true, false]).is_err());
}

/// The frequency equation of a uniform beam on a pinned hub of inertia `jh` with a
/// tip mass `mt` (no tip inertia), written here: y = c1 cosh + c2 sinh + c3 cos +
/// c4 sin (beta x); y(0) = 0, E I y''(0) = -J_h omega^2 y'(0), y''(l) = 0,
/// E I y'''(l) = -m_t omega^2 y(l). Rows 3 and 4 divided by cosh L.
fn hub_determinant(bl: f64, l: f64, rho_a: f64, jh: f64, mt: f64) -> f64 {
    let beta = bl / l;
    let (ch, sh, c, s) = (bl.cosh(), bl.sinh(), bl.cos(), bl.sin());
    let j3 = jh * beta.powi(3) / rho_a;
    let m1 = mt * beta / rho_a;
    let r = [
        [1.0, 0.0, 1.0, 0.0],
        [1.0, j3, -1.0, j3],
        [ch / ch, sh / ch, -c / ch, -s / ch],
        [(sh + m1 * ch) / ch, (ch + m1 * sh) / ch, (s + m1 * c) / ch, (-c + m1 * s) / ch],
    ];
    nalgebra::Matrix4::from_fn(|i, j| r[i][j]).determinant()
}

fn hub_roots(count: usize, l: f64, rho_a: f64, jh: f64, mt: f64) -> Vec<f64> {
    let f = |x: f64| hub_determinant(x, l, rho_a, jh, mt);
    let mut roots = Vec::new();
    let mut x = 1e-2;
    while roots.len() < count {
        let (fa, fb) = (f(x), f(x + 1e-2));
        if fa * fb < 0.0 {
            let (mut lo, mut hi) = (x, x + 1e-2);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if f(lo) * f(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        x += 1e-2;
    }
    roots
}

#[test]
fn a_free_hub_gives_the_hub_inertia_frequency_equation_and_converges_with_the_modes() {
    // Joint 1 locked, joint 2 free with hub inertia J_h: link 2 is a flexible link
    // on a free hub. Its flexible frequencies solve the hub frequency equation; the
    // assumed-modes model converges to them from above as modes are added.
    let jh = 2e-3;
    let p0 = ArmParams::choi1998(1);
    let b = &p0.link2;
    let (l, rho_a) = (b.length, b.mass_per_length());
    let c = (b.youngs_modulus * b.area_moment / rho_a).sqrt() / (l * l);
    let want: Vec<f64> =
        hub_roots(2, l, rho_a, jh, b.tip_mass).iter().map(|bl| bl * bl * c / (2.0 * std::f64::consts::PI)).collect();
    let mut last_err = [f64::INFINITY; 2];
    for n in [2, 4, 8, 12] {
        let mut p = ArmParams::choi1998(n);
        p.hub_inertia = jh;
        let m = Model::new(p).unwrap();
        let d = m.dof();
        let mut a = vec![0.0; d];
        a[0] = 0.5;
        a[1] = 1.0;
        let lin = linearize_locked(&m, &a, &vec![0.0; d], [0.0; 2], [true, false]).unwrap();
        assert_eq!(lin.names[0], "theta2");
        let f = hz(&lin);
        for k in 0..2 {
            let err = (f[k] - want[k]) / want[k];
            println!("n = {n}: mode {} {:.6} Hz, hub equation {:.6} Hz, rel. error {err:.2e}", k + 1, f[k], want[k]);
            assert!(err > -1e-9, "assumed modes bound the frequency from above");
            assert!(err <= last_err[k] + 1e-12, "converges: {err} after {}", last_err[k]);
            last_err[k] = err;
        }
    }
    assert!(last_err[0] < 1e-4 && last_err[1] < 1e-3, "{last_err:?}");
    // A hub far heavier than the beam tends to the clamped beam; none to pinned-free.
    let clamped: Vec<f64> = hub_roots(1, l, rho_a, 1e6, b.tip_mass);
    let cm = Model::new(ArmParams::choi1998(2)).unwrap();
    assert!((clamped[0].powi(2) * c - cm.natural_frequencies()[0]).abs() < 1e-6 * cm.natural_frequencies()[0]);
}
