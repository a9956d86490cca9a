//! The arm model checked against physics: closed-form beam eigenvalues, orthogonality,
//! mode integrals against their closed forms, the inertia matrix against kinetic
//! energy by quadrature, and every derivative against central differences.

use flexarm_core::beam::{frequency_roots, BeamModes, Boundary, Quadrature};
use flexarm_core::model::{ArmParams, Data, Model};

#[path = "../../../tests/support/diff.rs"]
mod diff;
#[path = "../../../tests/support/rng.rs"]
mod rng;
use rng::Rng;

fn paper(modes: usize, boundary: Boundary) -> Model {
    let mut p = ArmParams::choi1998(modes);
    p.link2.boundary = boundary;
    Model::new(p).unwrap()
}

/// The paper's arm with every optional inertia switched on, so that each term counts.
fn loaded(modes: usize) -> Model {
    let mut p = ArmParams::choi1998(modes);
    p.hub_inertia = 3e-3;
    p.hub_mass = 0.7;
    // A tip body of rotary inertia (in the eigenproblem and the dynamics).
    p.link2.tip_inertia = 2e-5;
    Model::new(p).unwrap()
}

/// The loaded arm with modal damping and gravity as well: every term of the
/// equations of motion counts.
fn loaded_damped_in_gravity(modes: usize) -> Model {
    let mut p = ArmParams::choi1998(modes);
    p.hub_inertia = 3e-3;
    p.hub_mass = 0.7;
    p.damping_ratio = 0.02;
    p.gravity = 9.81;
    Model::new(p).unwrap()
}

fn random_state(rng: &mut Rng, d: usize, q_scale: f64) -> Vec<f64> {
    (0..d)
        .map(|i| if i < 2 { rng.uniform(-3.2, 3.2) } else { rng.uniform(-q_scale, q_scale) })
        .collect()
}

#[test]
fn clamped_free_frequencies_reproduce_the_paper() {
    let m = paper(2, Boundary::ClampedFree);
    let w = m.natural_frequencies();
    for (got, paper) in w.iter().zip([40.63, 254.65]) {
        assert!((got / paper - 1.0).abs() < 1e-3, "omega {got} vs paper {paper}");
    }
}

#[test]
fn clamped_mass_frequencies_match_the_checked_values() {
    let m = paper(2, Boundary::ClampedMass);
    let w = m.natural_frequencies();
    for (got, want) in w.iter().zip([34.29, 223.60]) {
        assert!((got / want - 1.0).abs() < 5e-4, "omega {got} vs {want}");
    }
    let bl: Vec<f64> = m.beam.modes.iter().map(|md| md.beta_l).collect();
    assert!((bl[0] - 1.7229).abs() < 1e-4 && (bl[1] - 4.3997).abs() < 1e-4, "{bl:?}");
}

#[test]
fn clamped_free_eigenvalues_match_the_tabulated_roots() {
    // Blevins, Formulas for Natural Frequency and Mode Shape, table 8-1.
    let table = [1.875104069, 4.694091133, 7.854757438, 10.99554073, 14.13716839, 17.27875953,
        20.42035225, 23.56194490];
    let roots = frequency_roots(8, 0.0).unwrap();
    for (r, t) in roots.iter().zip(table) {
        assert!((r - t).abs() < 2e-8, "{r} vs {t}");
    }
    // Asymptotically (2k - 1) pi / 2.
    let r20 = frequency_roots(20, 0.0).unwrap()[19];
    // k = 20: 39 pi / 2.
    assert!((r20 - 19.5 * std::f64::consts::PI).abs() < 1e-12, "{r20}");
}

#[test]
fn heavy_tip_mass_tends_to_the_pinned_limit() {
    // mu -> infinity: tan L = tanh L for the higher roots (clamped-pinned beam).
    let roots = frequency_roots(3, 1e9).unwrap();
    assert!(roots[0] < 1e-2, "first root {}", roots[0]);
    assert!((roots[1] - 3.926602312).abs() < 1e-6, "{}", roots[1]);
    assert!((roots[2] - 7.068582745).abs() < 1e-6, "{}", roots[2]);
}

#[test]
fn eight_modes_are_finite_and_orthonormal() {
    for boundary in [Boundary::ClampedMass, Boundary::ClampedFree] {
        let m = paper(8, boundary);
        let b = &m.beam;
        let n = 8;
        let mb = m.params.link2.beam_mass();
        // Orthogonality in the eigenproblem's mass: the dynamic C minus the tip
        // mass for the clamped-free case.
        let mt = if boundary == Boundary::ClampedFree { m.params.link2.tip_mass } else { 0.0 };
        for j in 0..n {
            for k in 0..n {
                let c = (b.c[j * n + k] - mt * b.tip[j] * b.tip[k]) / mb;
                let want = if j == k { 1.0 } else { 0.0 };
                assert!((c - want).abs() < 1e-10, "{boundary:?} C[{j}][{k}] = {c}");
                // Stiffness: rho A l omega_j^2 on the diagonal.
                let kk = b.k[j * n + k] / (mb * b.modes[j].omega * b.modes[k].omega);
                assert!((kk - want).abs() < 1e-10, "{boundary:?} K[{j}][{k}] = {kk}");
            }
            let mode = &b.modes[j];
            for x in [0.0, 0.1, 0.25, 0.4, 0.5] {
                assert!(mode.eval(x).iter().all(|v| v.is_finite()));
            }
            // Clamped root: phi(0) = phi'(0) = 0; free moment at the tip: phi''(l) = 0.
            let e0 = mode.eval(0.0);
            let el = mode.eval(0.5);
            let s = mode.beta * mode.beta;
            assert!(e0[0].abs() < 1e-12 && e0[1].abs() < 1e-12 * mode.beta);
            assert!(el[2].abs() < 1e-9 * s, "{boundary:?} mode {j}: phi''(l) = {}", el[2]);
            assert!(b.tip[j] > 0.0);
        }
    }
}

#[test]
fn shear_condition_at_the_tip_holds() {
    // EI phi'''(l) = -omega^2 m_t phi(l) for the clamped-mass eigenproblem
    // (sign: the tip mass's inertia force opposes the deflection).
    let m = paper(8, Boundary::ClampedMass);
    let p = &m.params.link2;
    let ei = p.youngs_modulus * p.area_moment;
    for mode in &m.beam.modes {
        let e = mode.eval(p.length);
        let lhs = ei * e[3];
        let rhs = -mode.omega.powi(2) * p.tip_mass * e[0];
        assert!((lhs - rhs).abs() < 1e-8 * rhs.abs(), "{lhs} vs {rhs}");
    }
}

#[test]
fn mode_integrals_match_their_closed_forms() {
    // phi'''' = beta^4 phi gives int phi dx = [phi''']_0^l / beta^4 and
    // int x phi dx = [x phi''' - phi'']_0^l / beta^4.
    let m = paper(8, Boundary::ClampedMass);
    let p = &m.params.link2;
    let (rho_a, l, mt) = (p.mass_per_length(), p.length, p.tip_mass);
    for (j, mode) in m.beam.modes.iter().enumerate() {
        let b4 = mode.beta.powi(4);
        let (e0, el) = (mode.eval(0.0), mode.eval(l));
        let int_phi = (el[3] - e0[3]) / b4;
        let int_xphi = (l * el[3] - el[2] + e0[2]) / b4;
        let a = rho_a * int_phi + mt * el[0];
        let b = rho_a * int_xphi + mt * l * el[0];
        assert!((m.beam.a[j] - a).abs() < 1e-12 * a.abs().max(1e-3), "A[{j}] {} vs {a}", m.beam.a[j]);
        assert!((m.beam.b[j] - b).abs() < 1e-12 * b.abs().max(1e-3), "B[{j}] {} vs {b}", m.beam.b[j]);
    }
}

#[test]
fn high_modes_keep_full_precision() {
    // The naive cosh - sinh form loses ~L/ln(10) digits; ours must match a
    // high-precision evaluation of the same function. Check phi(l) of mode 20
    // against the closed form 2 (sin L ...)/... via the tip identity: for the
    // clamped-free beam, phi(l) = 2 for the unnormalised shape when int phi^2 = l.
    let mut p = ArmParams::choi1998(20);
    p.link2.boundary = Boundary::ClampedFree;
    let m = Model::new(p).unwrap();
    for (j, tip) in m.beam.tip.iter().enumerate() {
        assert!((tip - 2.0).abs() < 1e-11, "mode {j}: phi(l) = {tip}");
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for n in [1, 2, 4, 8] {
        let m = loaded(n);
        let d = m.dof();
        for _ in 0..200 {
            let a = random_state(&mut rng, d, 0.05);
            let mm = m.mass_matrix(&a).unwrap();
            for i in 0..d {
                for j in 0..d {
                    assert_eq!(mm[i * d + j], mm[j * d + i]);
                }
            }
            let mut l = mm.clone();
            assert!(flexarm_core::linalg::cholesky_in_place(&mut l, d), "not SPD at {a:?}");
        }
    }
}

/// Kinetic energy integrated over the arm point by point, from the velocity of each
/// material point written as rigid-body kinematics, independent of M(a).
fn kinetic_energy_by_quadrature(m: &Model, a: &[f64], ad: &[f64]) -> f64 {
    let p = &m.params;
    let (l1, l2) = (p.link1.length, p.link2.length);
    let rho_a = p.link2.mass_per_length();
    let (th1, th12) = (a[0], a[0] + a[1]);
    let (w1, w12) = (ad[0], ad[0] + ad[1]);
    let e = |t: f64| [t.cos(), t.sin()];
    let nrm = |t: f64| [-t.sin(), t.cos()];
    let cross = |w: f64, r: [f64; 2]| [-w * r[1], w * r[0]]; // (w k) x r
    let joint2 = [l1 * e(th1)[0], l1 * e(th1)[1]];
    let v_joint2 = cross(w1, joint2);
    let velocity = |x: f64| {
        let delta: f64 = (0..m.modes()).map(|j| m.beam.modes[j].phi(x) * a[2 + j]).sum();
        let delta_dot: f64 = (0..m.modes()).map(|j| m.beam.modes[j].phi(x) * ad[2 + j]).sum();
        let rel = [x * e(th12)[0] + delta * nrm(th12)[0], x * e(th12)[1] + delta * nrm(th12)[1]];
        let rot = cross(w12, rel);
        [
            v_joint2[0] + rot[0] + delta_dot * nrm(th12)[0],
            v_joint2[1] + rot[1] + delta_dot * nrm(th12)[1],
        ]
    };
    let sq = |v: [f64; 2]| v[0] * v[0] + v[1] * v[1];
    let quad = Quadrature::new(l2, 40, 20);
    let beam = 0.5 * rho_a * quad.integrate(|x| sq(velocity(x)));
    let tip = 0.5 * p.link2.tip_mass * sq(velocity(l2));
    // The tip body turns at the beam end's absolute rate, w12 + d/dt delta'(l2).
    let slope_rate: f64 = (0..m.modes()).map(|j| m.beam.modes[j].eval(l2)[1] * ad[2 + j]).sum();
    let tip_turn = 0.5 * p.link2.tip_inertia * (w12 + slope_rate).powi(2);
    let link1 = 0.5 * (p.link1.inertia + p.link1.mass * p.link1.com.powi(2)) * w1 * w1;
    let hub = 0.5 * p.hub_mass * sq(v_joint2) + 0.5 * p.hub_inertia * w12 * w12;
    beam + tip + tip_turn + link1 + hub
}

#[test]
fn kinetic_energy_equals_quadrature_over_the_beam() {
    let mut rng = Rng(42);
    for n in [1, 2, 5, 8] {
        let m = loaded(n);
        let mut data = Data::new(&m);
        let d = m.dof();
        for _ in 0..50 {
            let a = random_state(&mut rng, d, 0.08);
            let ad: Vec<f64> = (0..d).map(|i| rng.uniform(-3.0, 3.0) * if i < 2 { 1.0 } else { 0.2 }).collect();
            let t_m = m.kinetic_energy(&mut data, &a, &ad).unwrap();
            let t_q = kinetic_energy_by_quadrature(&m, &a, &ad);
            assert!((t_m - t_q).abs() <= 1e-10 * t_q, "n = {n}: {t_m} vs {t_q}");
        }
    }
}

#[test]
fn rigid_block_matches_the_two_link_textbook_formula() {
    // With q = 0 the joint block is the rigid two-link arm (Spong, Robot Modeling and
    // Control, eq. 7.87) with link 2 = beam + tip mass.
    let m = loaded(3);
    let p = &m.params;
    let (l1, l2) = (p.link1.length, p.link2.length);
    let (mb, mt) = (p.link2.beam_mass(), p.link2.tip_mass);
    let m2 = mb + mt;
    let r2 = (mb * l2 / 2.0 + mt * l2) / m2;
    let i2c = mb * l2 * l2 / 3.0 + mt * l2 * l2 - m2 * r2 * r2 + p.hub_inertia + p.link2.tip_inertia;
    let i1 = p.link1.inertia + p.link1.mass * p.link1.com.powi(2) + p.hub_mass * l1 * l1;
    for th2 in [-2.0, -0.3, 0.0, 1.1, 2.9] {
        let a = [0.7, th2, 0.0, 0.0, 0.0];
        let mm = m.mass_matrix(&a).unwrap();
        let c2 = th2.cos();
        let m11 = i1 + i2c + m2 * (l1 * l1 + r2 * r2 + 2.0 * l1 * r2 * c2);
        let m12 = i2c + m2 * (r2 * r2 + l1 * r2 * c2);
        let m22 = i2c + m2 * r2 * r2;
        for (got, want) in [(mm[0], m11), (mm[1], m12), (mm[5 + 1], m22)] {
            assert!((got - want).abs() < 1e-13 * want.abs(), "{got} vs {want}");
        }
    }
}

#[test]
fn mass_matrix_partials_match_central_differences() {
    let mut rng = Rng(7);
    let m = loaded(4);
    let d = m.dof();
    let mut dm = vec![0.0; d * d];
    for _ in 0..20 {
        let a = random_state(&mut rng, d, 0.05);
        for k in 0..d {
            m.mass_matrix_partial_into(&a, k, &mut dm);
            let h = 1e-6;
            let (mut ap, mut am) = (a.clone(), a.clone());
            ap[k] += h;
            am[k] -= h;
            let (mp, mm) = (m.mass_matrix(&ap).unwrap(), m.mass_matrix(&am).unwrap());
            for i in 0..d * d {
                let fd = (mp[i] - mm[i]) / (2.0 * h);
                assert!((dm[i] - fd).abs() < 1e-8 * (1.0 + fd.abs()), "dM/da{k}[{i}] = {} vs {fd}", dm[i]);
            }
        }
    }
}

#[test]
fn hamiltonian_gradients_match_central_differences() {
    let mut rng = Rng(99);
    for gravity in [0.0, 9.81] {
        let mut params = ArmParams::choi1998(3);
        params.gravity = gravity;
        params.hub_mass = 0.4;
        let m = Model::new(params).unwrap();
        let mut data = Data::new(&m);
        let d = m.dof();
        let (mut ga, mut gp) = (vec![0.0; d], vec![0.0; d]);
        for _ in 0..20 {
            let a = random_state(&mut rng, d, 0.05);
            // Realistic velocities (joint rates of rad/s, modal rates of dm/s).
            let ad: Vec<f64> = (0..d).map(|i| rng.uniform(-2.0, 2.0) * if i < 2 { 1.0 } else { 0.1 }).collect();
            let mut p = vec![0.0; d];
            m.momentum_into(&mut data, &a, &ad, &mut p).unwrap();
            m.hamiltonian_gradient_into(&mut data, &a, &p, &mut ga, &mut gp).unwrap();
            for k in 0..d {
                // Five-point stencil: truncation O(h^4), so h can stay large enough
                // that round-off in H (|H| ~ 1e3 J here) does not dominate.
                let h = 1e-4;
                let mut fd = |x: &[f64], y: &[f64], on_a: bool| {
                    let mut eval = |s: f64| {
                        let (mut xs, mut ys) = (x.to_vec(), y.to_vec());
                        if on_a { xs[k] += s * h } else { ys[k] += s * h }
                        m.hamiltonian(&mut data, &xs, &ys).unwrap()
                    };
                    (-eval(2.0) + 8.0 * eval(1.0) - 8.0 * eval(-1.0) + eval(-2.0)) / (12.0 * h)
                };
                let (fa, fp) = (fd(&a, &p, true), fd(&a, &p, false));
                assert!((ga[k] - fa).abs() < 1e-7 * (1.0 + fa.abs()), "g = {gravity}: dH/da{k}: {} vs {fa}", ga[k]);
                assert!((gp[k] - fp).abs() < 1e-7 * (1.0 + fp.abs()), "dH/dp{k}: {} vs {fp}", gp[k]);
            }
        }
    }
}

#[test]
fn tip_jacobian_matches_central_differences_and_eq12() {
    let mut rng = Rng(3);
    let m = loaded(3);
    let d = m.dof();
    let mut jac = vec![0.0; 2 * d];
    for _ in 0..20 {
        let a = random_state(&mut rng, d, 0.05);
        // Paper eq. 12 written out.
        let de = m.tip_deflection(&a);
        let (c1, s1, c12, s12) = (a[0].cos(), a[0].sin(), (a[0] + a[1]).cos(), (a[0] + a[1]).sin());
        let x = 0.5 * c1 + 0.5 * c12 - de * s12;
        let y = 0.5 * s1 + 0.5 * s12 + de * c12;
        let tip = m.tip_position(&a);
        assert!((tip[0] - x).abs() < 1e-15 && (tip[1] - y).abs() < 1e-15);
        assert_eq!(m.point_position(&a, 0.5), tip);
        // |tip|^2 depends on theta2 and dE only (paper notes).
        let r2 = 0.25 + 0.25 + de * de + 2.0 * 0.5 * (0.5 * a[1].cos() - de * a[1].sin());
        assert!((tip[0].powi(2) + tip[1].powi(2) - r2).abs() < 1e-14);
        m.tip_jacobian_into(&a, &mut jac);
        for k in 0..d {
            let fd = diff::central(|x| m.tip_position(x), &a, k, 1e-6);
            for r in 0..2 {
                assert!((jac[r * d + k] - fd[r]).abs() < 1e-9, "J[{r}][{k}]");
            }
        }
    }
}

#[test]
fn bad_sizes_are_errors_not_panics() {
    let m = paper(2, Boundary::ClampedMass);
    let mut data = Data::new(&m);
    assert!(m.mass_matrix(&[0.0; 3]).is_err());
    assert!(m.hamiltonian(&mut data, &[0.0; 4], &[0.0; 5]).is_err());
    assert!(m.hamiltonian(&mut data, &[f64::NAN, 0.0, 0.0, 0.0], &[0.0; 4]).is_err());
    let mut p = ArmParams::choi1998(0);
    assert!(Model::new(p.clone()).is_err());
    p.link2.modes = 2;
    p.link2.youngs_modulus = -1.0;
    assert!(Model::new(p).is_err());
    assert!(BeamModes::new(&ArmParams::choi1998(21).link2).is_err());
}

#[test]
fn coupled_frequencies_converge_from_above() {
    // Rayleigh-Ritz: the mode sets are nested, so every coupled frequency of the arm
    // with free joints can only fall as modes are added.
    let a_of = |n: usize| {
        let mut a = vec![0.0; 2 + n];
        a[1] = 0.8;
        a
    };
    let mut previous: Option<Vec<f64>> = None;
    let mut first = Vec::new();
    for n in 1..=8 {
        let m = paper(n, Boundary::ClampedMass);
        let w = m.linearized_frequencies(&a_of(n), false).unwrap();
        assert_eq!(w.len(), n);
        if let Some(prev) = &previous {
            for k in 0..prev.len() {
                assert!(w[k] <= prev[k] * (1.0 + 1e-12), "n = {n}, mode {k}: {} > {}", w[k], prev[k]);
            }
        }
        // Locked joints give back the clamped-mass beam's own frequencies.
        let locked = m.linearized_frequencies(&a_of(n), true).unwrap();
        for (x, y) in locked.iter().zip(m.natural_frequencies()) {
            assert!((x / y - 1.0).abs() < 1e-10, "locked {x} vs beam {y}");
        }
        first.push(w[0]);
        previous = Some(w);
    }
    let steps: Vec<f64> = first.windows(2).map(|p| p[0] - p[1]).collect();
    println!("first coupled frequency, 1..8 modes: {first:.6?} rad/s");
    // The corrections shrink with each mode added.
    for s in steps.windows(2) {
        assert!(s[1] < s[0], "corrections do not shrink: {steps:?}");
    }
    // With joint 2 free, link 2 is nearly a pinned-free beam (link 1 is 40 times
    // heavier, so joint 2 hardly moves): its first flexible mode lies above the
    // clamped-mass beam's 34.29 rad/s and below the pinned-free beam without tip
    // mass, (3.9266 / 1.8751)^2 x 40.61 = 178.1 rad/s, which the tip mass lowers.
    assert!(first[7] > 34.29 && first[7] < 178.1, "{}", first[7]);
}

/// Dense reference: `M(a)^-1 b` by nalgebra's Cholesky of [`Model::mass_matrix`].
fn dense_solve(m: &Model, a: &[f64], b: &[f64]) -> Vec<f64> {
    let d = m.dof();
    let mm = nalgebra::DMatrix::from_row_slice(d, d, &m.mass_matrix(a).unwrap());
    let chol = nalgebra::Cholesky::new(mm).expect("M positive definite");
    chol.solve(&nalgebra::DVector::from_column_slice(b)).as_slice().to_vec()
}

/// Normwise relative difference `|x - r|_inf / |r|_inf`.
fn rel_diff(x: &[f64], r: &[f64]) -> f64 {
    let num = x.iter().zip(r).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    num / r.iter().map(|v| v.abs()).fold(0.0, f64::max)
}

/// The block elimination of M (constant modal block, 2 x 2 Schur complement)
/// against a dense Cholesky solve of the assembled M, on random states and
/// right-hand sides, for 1..=20 modes, both boundaries and the loaded arm.
#[test]
fn block_solve_matches_dense_cholesky() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut worst: f64 = 0.0;
    let mut worst_res: f64 = 0.0;
    for n in [1, 2, 4, 8, 20] {
        for m in [paper(n, Boundary::ClampedMass), paper(n, Boundary::ClampedFree), loaded(n)] {
            let d = m.dof();
            let mut data = Data::new(&m);
            for _ in 0..50 {
                let a = random_state(&mut rng, d, 0.02);
                let b: Vec<f64> = (0..d).map(|_| rng.uniform(-1.0, 1.0)).collect();
                let r = dense_solve(&m, &a, &b);
                let mut x = vec![0.0; d];
                m.velocity_into(&mut data, &a, &b, &mut x).unwrap();
                let mut x2 = b.clone();
                m.factor_mass_matrix(&mut data, &a).unwrap();
                m.solve_factored(&data, &mut x2);
                assert_eq!(x, x2, "velocity_into and solve_factored agree exactly");
                // Residual of the block solve against the assembled M.
                let mm = m.mass_matrix(&a).unwrap();
                let res: Vec<f64> = (0..d).map(|i| (0..d).map(|k| mm[i * d + k] * x[k]).sum::<f64>() - b[i]).collect();
                let mnorm = (0..d).map(|i| (0..d).map(|k| mm[i * d + k].abs()).sum::<f64>()).fold(0.0, f64::max);
                let xnorm = x.iter().map(|v| v.abs()).fold(0.0, f64::max);
                let res_rel = res.iter().map(|v| v.abs()).fold(0.0, f64::max) / (mnorm * xnorm);
                let e = rel_diff(&x, &r);
                worst = worst.max(e);
                assert!(e < 1e-12, "n = {n}: block vs dense solve {e:e} (residual {res_rel:e})");
                worst_res = worst_res.max(res_rel);
                assert!(res_rel < 1e-14, "n = {n}: relative residual {res_rel:e}");
            }
        }
    }
    eprintln!("block solve vs dense Cholesky: max normwise rel diff {worst:e}, max relative residual {worst_res:e}");
}

/// `dynamics_into` against the equations of motion assembled densely with nalgebra
/// from `mass_matrix`, `mass_matrix_partial_into` and `potential_gradient_into`:
/// `a_dot = M^-1 p`, `p_dot = 1/2 v^T M_,a v - V_,a + [tau, -D v_q]`.
#[test]
fn dynamics_matches_dense_reference() {
    let mut rng = Rng(0xD1B5_4A32_D192_ED03);
    let mut worst: f64 = 0.0;
    for n in [1, 2, 4, 8, 20] {
        for m in [paper(n, Boundary::ClampedMass), loaded_damped_in_gravity(n)] {
            let d = m.dof();
            let mut data = Data::new(&m);
            let tau = [0.7, -0.2];
            for _ in 0..50 {
                let a = random_state(&mut rng, d, 0.02);
                let mom: Vec<f64> = (0..d).map(|_| rng.uniform(-1.0, 1.0)).collect();
                let y: Vec<f64> = a.iter().chain(&mom).copied().collect();
                let mut got = vec![0.0; 2 * d];
                m.dynamics_into(&mut data, &y, tau, None, &mut got).unwrap();
                let v = dense_solve(&m, &a, &mom);
                let mut dv = vec![0.0; d];
                m.potential_gradient_into(&a, &mut dv);
                let mut dm = vec![0.0; d * d];
                let mut p_dot = vec![0.0; d];
                for k in 0..d {
                    m.mass_matrix_partial_into(&a, k, &mut dm);
                    let vmv: f64 = (0..d).map(|i| v[i] * (0..d).map(|j| dm[i * d + j] * v[j]).sum::<f64>()).sum();
                    p_dot[k] = 0.5 * vmv - dv[k];
                }
                p_dot[0] += tau[0];
                p_dot[1] += tau[1];
                let damp = m.damping_matrix();
                for j in 0..n {
                    p_dot[2 + j] -= (0..n).map(|k| damp[j * n + k] * v[2 + k]).sum::<f64>();
                }
                let e_v = rel_diff(&got[..d], &v);
                let e_p = rel_diff(&got[d..], &p_dot);
                worst = worst.max(e_v).max(e_p);
                assert!(e_v < 1e-12 && e_p < 1e-12, "n = {n}: a_dot {e_v:e}, p_dot {e_p:e}");
            }
        }
    }
    eprintln!("dynamics_into vs dense reference: max normwise rel diff {worst:e}");
}

/// `solve_elbow_tip_factored` (M^-1 of a force on theta2 and along phi(l2), with
/// the precomputed C^-1 phi(l2)) against a dense Cholesky solve of the same
/// right-hand side, and against `solve_factored`: 1..=20 modes, both boundaries,
/// the loaded arm.
#[test]
fn elbow_tip_solve_matches_dense_cholesky() {
    let mut rng = Rng(0x2F6B_D3A1_55C0_9E1B);
    let mut worst: f64 = 0.0;
    for n in [1, 2, 4, 8, 20] {
        for m in [paper(n, Boundary::ClampedMass), paper(n, Boundary::ClampedFree), loaded(n)] {
            let d = m.dof();
            let mut data = Data::new(&m);
            for _ in 0..50 {
                let a = random_state(&mut rng, d, 0.02);
                let (g1, g_de) = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
                let mut b = vec![0.0; d];
                b[1] = g1;
                for (j, t) in m.beam.tip.iter().enumerate() {
                    b[2 + j] = g_de * t;
                }
                m.factor_mass_matrix(&mut data, &a).unwrap();
                let mut x = vec![0.0; d];
                m.solve_elbow_tip_factored(&data, &a, g1, g_de, 0.0, &mut x);
                let mut x2 = b.clone();
                m.solve_factored(&data, &mut x2);
                let r = dense_solve(&m, &a, &b);
                let (e, e2) = (rel_diff(&x, &r), rel_diff(&x, &x2));
                worst = worst.max(e);
                assert!(e < 1e-12 && e2 < 1e-12, "n = {n}: vs dense {e:e}, vs solve_factored {e2:e}");
            }
        }
    }
    eprintln!("elbow-tip solve vs dense Cholesky: max normwise rel diff {worst:e}");
}

/// `Model::joint_terms` (the controller's M_jj and joint velocity terms in closed
/// form) against the same quantities composed from the assembled M, its partial
/// derivatives and the potential gradient: `n_k = (M_dot v)_k - 1/2 v^T M_,k v +
/// V_,k`, with gravity, the hub terms and damping switched on.
#[test]
fn joint_terms_match_the_dense_reference() {
    let mut rng = Rng(0x7A3C_11E5_0B9D_4F27);
    for n in [1, 2, 4, 8, 20] {
        for m in [paper(n, Boundary::ClampedMass), paper(n, Boundary::ClampedFree), loaded_damped_in_gravity(n)] {
            let d = m.dof();
            for _ in 0..50 {
                let a = random_state(&mut rng, d, 0.02);
                let v: Vec<f64> = (0..d).map(|i| rng.uniform(-2.0, 2.0) * if i < 2 { 1.0 } else { 0.05 }).collect();
                let (mjj, nj) = m.joint_terms(&a, &v).unwrap();
                let mm = m.mass_matrix(&a).unwrap();
                assert_eq!(mjj, [mm[0], mm[1], mm[d + 1]], "n = {n}: joint block of M");
                let mut dv = vec![0.0; d];
                m.potential_gradient_into(&a, &mut dv);
                let mut dm = vec![0.0; d * d];
                let mut want = [0.0; 2];
                let mut scale: f64 = 0.0;
                for k in 0..d {
                    m.mass_matrix_partial_into(&a, k, &mut dm);
                    for (row, w) in want.iter_mut().enumerate() {
                        // (M_dot v)_row = sum_k (dM/da_k v)_row v_k
                        let mdot: f64 = (0..d).map(|j| dm[row * d + j] * v[j]).sum::<f64>() * v[k];
                        *w += mdot;
                        scale = scale.max(mdot.abs());
                    }
                    if k < 2 {
                        let vmv: f64 = (0..d).map(|i| v[i] * (0..d).map(|j| dm[i * d + j] * v[j]).sum::<f64>()).sum();
                        want[k] += -0.5 * vmv + dv[k];
                        scale = scale.max(vmv.abs()).max(dv[k].abs());
                    }
                }
                for r in 0..2 {
                    let e = (nj[r] - want[r]).abs() / scale.max(1e-300);
                    assert!(e < 1e-13, "n = {n}: velocity term {r}: {} vs {} ({e:e} of the largest term)", nj[r], want[r]);
                }
            }
        }
    }
}

/// The frequency equation of a clamped beam with a tip body of mass ratio `mu` and
/// rotary-inertia ratio `kappa = J_t / (rho A l^3)`, written independently of
/// `flexarm_core::beam`: the 2 x 2 determinant of the tip conditions
/// `E I w'' = J_t omega^2 w'` and `E I w''' = -m_t omega^2 w` on
/// `w = c1 (cosh - cos) + c2 (sinh - sin)`, in `L = beta l`, over cosh^2 L.
fn tip_body_determinant(bl: f64, mu: f64, kappa: f64) -> f64 {
    let (ch, sh, c, s) = (bl.cosh(), bl.sinh(), bl.cos(), bl.sin());
    // Rows: moment (/beta^2) and shear (/beta^3) conditions; J beta^3 / (rho A) = kappa L^3.
    let k3 = kappa * bl.powi(3);
    let ml = mu * bl;
    let m11 = (ch + c) - k3 * (sh + s);
    let m12 = (sh + s) - k3 * (ch - c);
    let m21 = (sh - s) + ml * (ch - c);
    let m22 = (ch + c) + ml * (sh - s);
    (m11 * m22 - m12 * m21) / (ch * ch)
}

/// First root of [`tip_body_determinant`] by a fine scan and the secant method.
fn first_tip_body_root(mu: f64, kappa: f64) -> f64 {
    let f = |x: f64| tip_body_determinant(x, mu, kappa);
    let mut x0 = 1e-3;
    while f(x0) * f(x0 + 1e-3) > 0.0 {
        x0 += 1e-3;
    }
    let (mut a, mut b) = (x0, x0 + 1e-3);
    for _ in 0..100 {
        let (fa, fb) = (f(a), f(b));
        if fb == 0.0 || fb == fa || (b - a).abs() < 1e-15 {
            break;
        }
        let c = b - fb * (b - a) / (fb - fa);
        a = b;
        b = c;
    }
    b
}

#[test]
fn tip_rotary_inertia_lowers_the_first_clamped_frequency_as_the_frequency_equation_says() {
    // The paper's beam and 0.02 kg tip mass with a tip body's rotary inertia from
    // small to heavy (kappa = J_t / (rho A l^3) from 0.002 to 1).
    let base = ArmParams::choi1998(4);
    let b = &base.link2;
    let (rho_a, l) = (b.mass_per_length(), b.length);
    let ei_over = (b.youngs_modulus * b.area_moment / rho_a).sqrt() / (l * l);
    let mu = b.tip_mass / (rho_a * l);
    let mut last = f64::INFINITY;
    for jt in [1e-4, 1e-3, 1e-2, 5e-2] {
        let mut p = base.clone();
        p.link2.tip_inertia = jt;
        let m = Model::new(p).unwrap();
        let kappa = jt / (rho_a * l.powi(3));
        let bl = first_tip_body_root(mu, kappa);
        let want = bl * bl * ei_over;
        let got = m.natural_frequencies()[0];
        println!("J_t = {jt:e} kg m^2 (kappa {kappa:.4}): omega1 = {got:.6} rad/s, frequency equation {want:.6}");
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        assert!(got < last, "the first frequency falls as J_t grows");
        last = got;
        // The modes satisfy both tip conditions and are orthonormal in the
        // eigenproblem's mass (C includes m_t and J_t: C = rho A l I); K diagonal.
        let pl = &m.params.link2;
        let ei = pl.youngs_modulus * pl.area_moment;
        let mb = pl.beam_mass();
        for (j, mode) in m.beam.modes.iter().enumerate() {
            let e = mode.eval(l);
            let w2 = mode.omega.powi(2);
            assert!((ei * e[2] - jt * w2 * e[1]).abs() < 1e-7 * (jt * w2 * e[1]).abs(), "moment, mode {j}");
            assert!((ei * e[3] + pl.tip_mass * w2 * e[0]).abs() < 1e-7 * (pl.tip_mass * w2 * e[0]).abs(), "shear, mode {j}");
            for k in 0..4 {
                let want = if j == k { 1.0 } else { 0.0 };
                assert!((m.beam.c[j * 4 + k] / mb - want).abs() < 1e-10, "C[{j}][{k}]");
                let kk = m.beam.k[j * 4 + k] / (mb * mode.omega * m.beam.modes[k].omega);
                assert!((kk - want).abs() < 1e-9, "K[{j}][{k}] = {kk}");
            }
        }
        // Joints locked, the coupled model has the beam's frequencies.
        let locked = m.linearized_frequencies(&[0.3, 0.7, 0.0, 0.0, 0.0, 0.0], true).unwrap();
        assert!((locked[0] - want).abs() < 1e-8 * want);
    }
}

#[test]
fn zero_tip_inertia_is_the_point_mass_model_bit_for_bit() {
    let a = ArmParams::choi1998(3);
    let mut b = a.clone();
    b.link2.tip_inertia = 0.0;
    b.joint_damping = [0.0; 2];
    let (ma, mb) = (Model::new(a).unwrap(), Model::new(b).unwrap());
    assert_eq!(ma.beam.c, mb.beam.c);
    assert_eq!(ma.beam.b, mb.beam.b);
    assert_eq!(ma.natural_frequencies(), mb.natural_frequencies());
    // The kappa = 0 equation is the point-mass one.
    let r = flexarm_core::beam::frequency_roots_with_inertia(5, 0.2, 0.0).unwrap();
    assert_eq!(r, frequency_roots(5, 0.2).unwrap());
}

#[test]
fn a_heavy_tip_body_with_rotary_inertia_has_its_two_low_roots_found() {
    // The Quanser stage-1 strip at a vanishing density (0.01 kg/m^3) carrying the
    // stage-2 lump: tip-mass ratio 8.07e6, tip-inertia ratio 1.33e7. Its two lowest
    // roots (the body's translation and rotation on the strip) lie closer to 0 and
    // to each other than the scan's pi/64 step; missing them gave a first frequency
    // of 145 kHz. The limit of a massless beam carrying the body: the cantilever's
    // stiffness EI/l^3 [[12, -6], [-6, 4]] (deflection, slope times l) against
    // diag(mu, kappa) rho A l, so L^4 are the eigenvalues of diag(1/mu, 1/kappa) K.
    let (mu, kappa) = (8.07e6, 1.33e7);
    let roots = flexarm_core::beam::frequency_roots_with_inertia(3, mu, kappa).unwrap();
    let (a, b, c, d) = (12.0 / mu, -6.0 / mu, -6.0 / kappa, 4.0 / kappa);
    let (tr, det) = (a + d, a * d - b * c);
    let disc = (tr * tr / 4.0 - det).sqrt();
    let (l1, l2) = ((tr / 2.0 - disc).powf(0.25), (tr / 2.0 + disc).powf(0.25));
    assert!((roots[0] / l1 - 1.0).abs() < 1e-5, "{} against {l1}", roots[0]);
    assert!((roots[1] / l2 - 1.0).abs() < 1e-5, "{} against {l2}", roots[1]);
    // The third: the beam between a clamp and a body that neither moves nor turns,
    // the clamped-clamped beam's first root 4.7300.
    assert!((roots[2] - 4.730041).abs() < 1e-3, "{}", roots[2]);
}
