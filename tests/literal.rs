//! The paper's printed law rebuilt (crates/flexarm-core/src/literal.rs): its
//! phase-space functions and multipliers against direct computations, the lemma
//! against the plant's contact multiplier, and its instability on the physical plant
//! (docs/controller-literal.md).

#[path = "support/counting_alloc.rs"]
mod counting_alloc;

use flexarm::constraint::{CentredCircle, JointConstraint, Side};
use flexarm::control::{ControllerKind, ControllerSettings, Ramp};
use flexarm::analysis::{self, ContactLoop, Law};
use flexarm::control::literal::{LiteralOptions, MomentumReference, MultiplierSolve};
use flexarm::control::literal::{Literal, PhaseFunctions};
use flexarm::model::{ArmParams, Data, Model};
use flexarm::sim::{ContactMode, Plant, Simulator, SurfaceContact};
use flexarm::contact::ContactLaw;
use flexarm::constraint::{BracketWork, Brackets};
use flexarm::control::ControlPhase;

#[path = "support/rng.rs"]
mod rng;
use rng::Rng;

/// A random state on the surface: theta1, q, theta1_dot, q_dot at random, theta2 =
/// f(dE) (tip on the circle) and theta2_dot = f'(dE) dE_dot (g_dot = Phi2 = 0).
fn state_on_surface(rng: &mut Rng, m: &Model, c: &JointConstraint) -> (Vec<f64>, Vec<f64>) {
    let d = m.dof();
    let mut a = vec![0.0; d];
    let mut v = vec![0.0; d];
    a[0] = rng.uniform(-3.0, 3.0);
    v[0] = rng.uniform(-1.0, 1.0);
    for j in 2..d {
        let s = 1e-2 / ((j - 1) * (j - 1)) as f64;
        a[j] = rng.uniform(-s, s);
        v[j] = rng.uniform(-10.0 * s, 10.0 * s);
    }
    let e = c.elbow(m, m.tip_deflection(&a), m.tip_shortening(&a)).unwrap();
    a[1] = e.theta2;
    v[1] = e.d1 * m.beam.tip_deflection(&v[2..]);
    (a, v)
}

/// A random state near the surface (Phi1, Phi2 != 0), with momenta.
fn state_near_surface(rng: &mut Rng, m: &Model, c: &JointConstraint) -> (Vec<f64>, Vec<f64>) {
    let (mut a, mut v) = state_on_surface(rng, m, c);
    a[1] += rng.uniform(-0.05, 0.05);
    v[1] += rng.uniform(-0.5, 0.5);
    let d = m.dof();
    let mut p = vec![0.0; d];
    m.momentum_into(&mut Data::new(m), &a, &v, &mut p).unwrap();
    (a, p)
}

/// The four functions C = (Phi1, Phi2, Psi1, Psi2) and H evaluated directly.
fn direct_values(m: &Model, c: &JointConstraint, a: &[f64], p: &[f64]) -> [f64; 5] {
    let d = m.dof();
    let mut data = Data::new(m);
    let mut v = vec![0.0; d];
    m.velocity_into(&mut data, a, p, &mut v).unwrap();
    let mut g = vec![0.0; d];
    let (phi1, _) = c.phi1_into(m, a, &mut g).unwrap();
    let phi2: f64 = g.iter().zip(&v).map(|(x, y)| x * y).sum();
    let h = m.hamiltonian(&mut data, a, p).unwrap();
    [phi1, phi2, v[0], a[0], h]
}

/// Central-difference phase-space gradients (d/da, d/dp) of the five functions.
fn fd_gradients(m: &Model, c: &JointConstraint, a: &[f64], p: &[f64], h: f64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let d = m.dof();
    let mut out = vec![(vec![0.0; d], vec![0.0; d]); 5];
    for i in 0..2 * d {
        let (mut ap, mut pp, mut am, mut pm) = (a.to_vec(), p.to_vec(), a.to_vec(), p.to_vec());
        let hi = if i < d { h } else { h * 10.0 };
        if i < d {
            ap[i] += hi;
            am[i] -= hi;
        } else {
            pp[i - d] += hi;
            pm[i - d] -= hi;
        }
        let fp = direct_values(m, c, &ap, &pp);
        let fm = direct_values(m, c, &am, &pm);
        for f in 0..5 {
            let g = (fp[f] - fm[f]) / (2.0 * hi);
            if i < d {
                out[f].0[i] = g;
            } else {
                out[f].1[i - d] = g;
            }
        }
    }
    out
}

fn br(f: &(Vec<f64>, Vec<f64>), g: &(Vec<f64>, Vec<f64>)) -> f64 {
    flexarm::constraint::bracket(&f.0, &f.1, &g.0, &g.1)
}

/// The sum of the absolute terms of a bracket: the scale its rounding and
/// finite-difference errors are relative to (its terms cancel).
fn br_scale(f: &(Vec<f64>, Vec<f64>), g: &(Vec<f64>, Vec<f64>)) -> f64 {
    (0..f.0.len()).map(|i| (f.0[i] * g.1[i]).abs() + (f.1[i] * g.0[i]).abs()).sum::<f64>().max(1e-300)
}

fn det3(m: [[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

fn det4(m: &[[f64; 4]; 4]) -> f64 {
    let mut s = 0.0;
    for c in 0..4 {
        let mut minor = [[0.0; 3]; 3];
        for i in 1..4 {
            let mut k = 0;
            for j in 0..4 {
                if j != c {
                    minor[i - 1][k] = m[i][j];
                    k += 1;
                }
            }
        }
        s += if c % 2 == 0 { 1.0 } else { -1.0 } * m[0][c] * det3(minor);
    }
    s
}

/// Cramer's rule.
fn cramer4(m: &[[f64; 4]; 4], r: &[f64; 4]) -> [f64; 4] {
    let d = det4(m);
    let mut x = [0.0; 4];
    for c in 0..4 {
        let mut mc = *m;
        for i in 0..4 {
            mc[i][c] = r[i];
        }
        x[c] = det4(&mc) / d;
    }
    x
}

/// The paper's `[controller]`: gains 5, lambda1* = 1 N m in the joint form,
/// theta1* = rate t.
fn paper_config(rate: f64) -> ControllerSettings {
    ControllerSettings {
        kind: ControllerKind::Hamiltonian,
        lambda_desired: Some(vec![1.0, 0.0]),
        theta1_desired: Ramp { offset: 0.0, rate },
        ..ControllerSettings::default()
    }
}

fn surface(radius: f64) -> CentredCircle {
    CentredCircle { radius, side: Side::Outside }
}

fn model(modes: usize) -> Model {
    Model::new(ArmParams::choi1998(modes)).unwrap()
}

fn eig(modes: usize, radius: f64, rate: f64, law: Law) -> Vec<(f64, f64)> {
    let cfg = paper_config(rate);
    let mut lp = ContactLoop::new(model(modes), surface(radius), 1.0, cfg.clone(), law);
    let t = 1.0;
    let z = analysis::operating_point(&lp, cfg.theta1_desired.offset + rate * t, rate);
    lp.eigenvalues(t, &z).unwrap()
}

#[test]
#[ignore]
fn print_eigenvalue_tables() {
    let readings = [
        ("joint, rate, JointMotion", LiteralOptions::default()),
        ("joint, no rate", LiteralOptions { rate_terms: false, ..Default::default() }),
        ("joint, rate, p*=0", LiteralOptions { momentum_reference: MomentumReference::Zero, ..Default::default() }),
        ("joint, rate, compensate", LiteralOptions { compensate: true, ..Default::default() }),
        ("block, rate", LiteralOptions { solve: MultiplierSolve::Block, ..Default::default() }),
    ];
    for rate in [0.5, 0.0] {
        for modes in [1, 2, 3] {
            for radius in [0.5, 0.6, 0.7, 0.8] {
                let r = eig(modes, radius, rate, Law::Realisable);
                println!("rate {rate} n {modes} R {radius} realisable max re {:.4} : {:?}", r[0].0, &r[..r.len().min(4)]);
                for (name, o) in readings {
                    let e = eig(modes, radius, rate, Law::Literal(o));
                    println!("   {name:28} max re {:10.3} : {:?}", e[0].0, &e[..e.len().min(3)]);
                }
            }
        }
    }
}

/// The paper scenario with `modes` modes, radius R and controller `kind`.
fn scenario_text(modes: usize, radius: f64, kind: &str, duration: f64) -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/choi1998.toml")).unwrap();
    let zeros = vec!["0.0"; modes].join(", ");
    text.replace("modes = 2 ", &format!("modes = {modes} "))
        .replace("q = [0.0, 0.0]", &format!("q = [{zeros}]"))
        .replace("q_dot = [0.0, 0.0]", &format!("q_dot = [{zeros}]"))
        .replace("radius = 0.5 ", &format!("radius = {radius} "))
        .replace("kind = \"hamiltonian\"", &format!("kind = \"{kind}\""))
        .replace("duration = 15.0", &format!("duration = {duration}"))
}

/// The realisable controller's state in contact at time `t_end` of the paper run,
/// as the reduced state z of [`ContactLoop`] (force integral last).
fn realisable_steady_state(modes: usize, radius: f64, t_end: f64) -> Option<Vec<f64>> {
    use flexarm::control::Realisable;
    use flexarm::sim::Simulator;
    let sc = flexarm::Scenario::parse(&scenario_text(modes, radius, "hamiltonian", t_end), None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    sim.run().ok()?;
    let d = 2 + modes;
    let v = sim.a_dot().unwrap();
    let a = sim.a().to_vec();
    let fi = sim.controller().as_any().downcast_ref::<Realisable>().expect("the hamiltonian law").force_integral;
    let mut z = vec![a[0]];
    z.extend_from_slice(&a[2..d]);
    z.push(v[0]);
    z.extend_from_slice(&v[2..d]);
    z.push(fi);
    Some(z)
}

#[test]
#[ignore]
fn print_steady_state_tables() {
    for modes in [1, 2, 3] {
        for radius in [0.5, 0.6, 0.7, 0.8] {
            if modes == 3 && radius > 0.5 {
                continue; // the sampled realisable run blows up (docs/controller-literal.md)
            }
            let t = 10.0;
            let Some(z) = realisable_steady_state(modes, radius, t) else {
                println!("n {modes} R {radius}: realisable run failed");
                continue;
            };
            let cfg = paper_config(0.5);
            let mut lp = ContactLoop::new(model(modes), surface(radius), 1.0, cfg.clone(), Law::Realisable);
            let (r, f) = match (lp.eigenvalues(t, &z), lp.field(t, &z)) {
                (Ok(r), Ok(f)) => (r, f),
                (e, _) => {
                    println!("n {modes} R {radius}: z {z:?}: {e:?}");
                    continue;
                }
            };
            println!("n {modes} R {radius} z {:?}\n   field {:?}\n   realisable {:?}", z, f, &r[..r.len().min(4)]);
            let zl = z[..z.len() - 1].iter().copied().chain([0.0; 4]).collect::<Vec<_>>();
            for o in [
                LiteralOptions::default(),
                LiteralOptions { rate_terms: false, ..Default::default() },
                LiteralOptions { momentum_reference: MomentumReference::Zero, ..Default::default() },
                LiteralOptions { compensate: true, ..Default::default() },
                LiteralOptions { solve: MultiplierSolve::Block, ..Default::default() },
            ] {
                let mut lp = ContactLoop::new(model(modes), surface(radius), 1.0, paper_config(0.5), Law::Literal(o));
                let e = lp.eigenvalues(t, &zl).unwrap();
                println!("   literal {o:?} {:?}", &e[..3]);
            }
        }
    }
}

fn close(got: &[f64], want: &[f64], tol: f64, what: &str) {
    let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol * scale, "{what}[{i}]: {g:e} vs {w:e} (scale {scale:e})");
    }
}

/// Gradients of Psi1 = (M^-1 p)_1, Psi2 = theta1 and of Phi1, Phi2, and the brackets
/// {Phi2, H}, {Psi1, H} and the cross brackets, against central differences of the
/// functions themselves. The step 1e-6 (a) and 1e-5 (p) leaves a truncation error
/// ~ h^2 |f'''| < 1e-10 and a rounding error ~ 1e-16 |f| / h ~ 1e-10 relative: 1e-7.
#[test]
fn phase_functions_and_brackets_match_finite_differences() {
    let mut rng = Rng(0x5eed_1234);
    for modes in 1..=4 {
        let m = model(modes);
        let c = JointConstraint::new(surface(0.5), 1.0);
        let mut f = PhaseFunctions::new(&m);
        let mut data = Data::new(&m);
        for _ in 0..5 {
            let (a, p) = state_near_surface(&mut rng, &m, &c);
            f.evaluate(&m, &mut data, &c, &a, &p).unwrap();
            let fd = fd_gradients(&m, &c, &a, &p, 1e-6);
            for j in 0..4 {
                let (ga, gp) = f.grad(j);
                close(ga, &fd[j].0, 1e-7, &format!("n={modes} dC{j}/da"));
                close(gp, &fd[j].1, 1e-7, &format!("n={modes} dC{j}/dp"));
            }
            close(&f.values(), &direct_values(&m, &c, &a, &p)[..4], 1e-12, "values");
            // Brackets with H and among the C's.
            let hb = f.h_brackets();
            let bm = f.matrix();
            for j in 0..4 {
                let want = br(&fd[4], &fd[j]);
                let sc = br_scale(&fd[4], &fd[j]);
                assert!((hb[j] - want).abs() <= 1e-7 * sc, "n={modes} {{H, C{j}}}: {} vs {want} (scale {sc:e})", hb[j]);
                for k in 0..4 {
                    let want = br(&fd[j], &fd[k]);
                    let sc = br_scale(&fd[j], &fd[k]);
                    assert!((bm[j][k] - want).abs() <= 1e-7 * sc, "n={modes} {{C{j}, C{k}}}: {} vs {want} (scale {sc:e})", bm[j][k]);
                }
            }
            // The lead's check: {Phi2, H} of constraint.rs.
            let want = br(&fd[1], &fd[4]);
            assert!((f.brackets.phi2_h() - want).abs() <= 1e-7 * br_scale(&fd[1], &fd[4]));
            // The cross brackets that the printed block form drops are not zero.
            assert!(bm[0][2].abs() + bm[1][2].abs() + bm[1][3].abs() > 1e-3, "cross brackets {bm:?}");
        }
    }
}

/// The joint 4 x 4 solve equals Cramer's rule on the bracket matrix built from
/// finite-difference gradients, and its flow keeps every C_j constant (rates of the
/// functions themselves along X_H + sum q_k X_{C_k}, by central differences); the
/// printed block form does not.
#[test]
fn joint_multiplier_solve_matches_a_direct_computation() {
    let mut rng = Rng(0xfeed_5678);
    for modes in 1..=3 {
        let m = model(modes);
        let d = m.dof();
        let c = JointConstraint::new(surface(0.5), 1.0);
        let mut f = PhaseFunctions::new(&m);
        let mut data = Data::new(&m);
        for _ in 0..4 {
            let (a, p) = state_near_surface(&mut rng, &m, &c);
            f.evaluate(&m, &mut data, &c, &a, &p).unwrap();
            let q = f.joint_multipliers().unwrap();
            let fd = fd_gradients(&m, &c, &a, &p, 1e-6);
            let mut b = [[0.0; 4]; 4];
            let mut r = [0.0; 4];
            for j in 0..4 {
                r[j] = br(&fd[4], &fd[j]);
                for k in 0..4 {
                    b[j][k] = br(&fd[j], &fd[k]);
                }
            }
            let want = cramer4(&b, &r);
            close(&q, &want, 1e-5, &format!("n={modes} q"));
            // Tangency: the rate of each C_j along the flow of H + q.C.
            let rates = |mult: &[f64; 4]| -> [f64; 4] {
                let (mut xa, mut xp) = (fd[4].1.clone(), fd[4].0.iter().map(|v| -v).collect::<Vec<_>>());
                for k in 0..4 {
                    for i in 0..d {
                        xa[i] += mult[k] * fd[k].1[i];
                        xp[i] -= mult[k] * fd[k].0[i];
                    }
                }
                let h = 1e-6;
                let ap: Vec<f64> = (0..d).map(|i| a[i] + h * xa[i]).collect();
                let pp: Vec<f64> = (0..d).map(|i| p[i] + h * xp[i]).collect();
                let am: Vec<f64> = (0..d).map(|i| a[i] - h * xa[i]).collect();
                let pm: Vec<f64> = (0..d).map(|i| p[i] - h * xp[i]).collect();
                let (vp, vm) = (direct_values(&m, &c, &ap, &pp), direct_values(&m, &c, &am, &pm));
                [0, 1, 2, 3].map(|j| (vp[j] - vm[j]) / (2.0 * h))
            };
            let free = rates(&[0.0; 4]);
            let scale = free.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let joint = rates(&q);
            let worst_joint = joint.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            assert!(worst_joint <= 1e-6 * scale, "n={modes} joint solve: rates {joint:?} (free {scale})");
            // The printed block form leaves the Phi rates non-zero (the Psi
            // multipliers move Phi through the cross brackets).
            let block = f.block_multipliers().unwrap();
            let br_ = rates(&block);
            let worst = br_[0].abs().max(br_[1].abs());
            assert!(worst > 1e3 * worst_joint.max(1e-12), "n={modes} block form tangent too? {br_:?} vs {joint:?}");
        }
    }
}

/// Theorem 1 (eq. 27) from its definition, u = [{Phi_j, Phi_k}]^-1 [{H_lambda*,
/// Phi_j}] with H_lambda* = H + lambda*.Phi, equals lambda - lambda* (lambda by the
/// lemma) on the surface; the literal law's own terms obey the same identity and eq.
/// 39's e = lambda* - lambda cancels u.
#[test]
fn theorem1_force_controller_is_lambda_minus_lambda_star_on_the_surface() {
    let mut rng = Rng(0xabcd_ef01);
    let lam_d = [1.0, 0.0];
    for modes in 1..=3 {
        let m = model(modes);
        let c = JointConstraint::new(surface(0.5), 1.0);
        let mut f = PhaseFunctions::new(&m);
        let mut data = Data::new(&m);
        let mut lit = Literal::with_options(
            &m,
            paper_config(0.5),
            c,
            LiteralOptions { solve: MultiplierSolve::Block, ..Default::default() },
        );
        lit.phase = ControlPhase::Contact;
        for _ in 0..5 {
            let (a, v) = state_on_surface(&mut rng, &m, &c);
            let mut p = vec![0.0; m.dof()];
            m.momentum_into(&mut data, &a, &v, &mut p).unwrap();
            f.evaluate(&m, &mut data, &c, &a, &p).unwrap();
            let lam = f.brackets.lemma_multipliers(None).unwrap();
            let b = f.matrix();
            let hb = f.h_brackets();
            // {H_lambda*, Phi_j} = {H, Phi_j} + sum_k lambda*_k {Phi_k, Phi_j}.
            let r = [hb[0] + lam_d[0] * b[0][0] + lam_d[1] * b[1][0], hb[1] + lam_d[0] * b[0][1] + lam_d[1] * b[1][1]];
            // [[0, W], [-W, 0]] u = r.
            let w = b[0][1];
            let u = [-r[1] / w, r[0] / w];
            close(&u, &[lam[0] - lam_d[0], lam[1] - lam_d[1]], 1e-12, "u = lambda - lambda*");
            assert!(lam[1].abs() < 1e-9 * lam[0].abs().max(1.0), "lambda2 on the surface {}", lam[1]);
            let t = lit.contact_terms(&m, 0.3, &a, &v).unwrap();
            close(&t.lambda, &lam, 1e-12, "literal lambda (block solve) = lemma");
            close(&t.u, &[lam[0] - lam_d[0], lam[1] - lam_d[1]], 1e-12, "literal u");
            close(&[t.u[0] + t.e_force[0], t.u[1] + t.e_force[1]], &[0.0, 0.0], 1e-12, "u + e");
        }
    }
}

/// The lead's check: the lemma's multiplier (constraint.rs, with and without the
/// joint torques and the modal damping passed as `force`) equals the plant's contact
/// multiplier in rigid contact (sim/, Cartesian mu converted to the joint form) at
/// random states on the surface, 1-4 modes. Both are exact formulas (no finite
/// difference): they agree to rounding. The Baumgarte terms of the plant vanish on
/// the surface (g = g_dot = 0 to rounding: alpha^2 g ~ 1e4 x 1e-17).
#[test]
fn lemma_multiplier_equals_the_plant_contact_multiplier() {
    let mut rng = Rng(0x1eaf_2024);
    let mut worst = 0.0f64;
    for modes in 1..=4 {
        for damping in [0.0, 0.02] {
            let mut params = ArmParams::choi1998(modes);
            params.damping_ratio = damping;
            let m = Model::new(params).unwrap();
            let d = m.dof();
            for radius in [0.5, 0.7] {
                let sf = surface(radius);
                let c = JointConstraint::new(sf, 1.0);
                let mut plant = Plant::new(m.clone());
                plant.surface = Some(SurfaceContact { surface: sf.into(), law: ContactLaw::Rigid { restitution: 0.0 } });
                plant.mode = ContactMode::Rigid;
                let mut brk = Brackets::new(&m);
                let mut work = BracketWork::new(&m);
                let mut data = Data::new(&m);
                for trial in 0..6 {
                    let (a, v) = state_on_surface(&mut rng, &m, &c);
                    let mut y = vec![0.0; 2 * d];
                    y[..d].copy_from_slice(&a);
                    m.momentum_into(&mut data, &a, &v, &mut y[d..]).unwrap();
                    let tau = if trial % 2 == 0 { [0.0, 0.0] } else { [rng.uniform(-5.0, 5.0), rng.uniform(-2.0, 2.0)] };
                    plant.tau = tau;
                    let mut dy = vec![0.0; 2 * d];
                    plant.eval(0.0, &y, &mut dy).unwrap();
                    let lam_plant = sf.joint_multiplier(&m, &a, plant.contact.mu);
                    brk.evaluate(&m, &mut data, &mut work, &c, &a, &y[d..]).unwrap();
                    let mut force = vec![0.0; d];
                    force[0] = tau[0];
                    force[1] = tau[1];
                    let dm = m.damping_matrix();
                    let n = d - 2;
                    for j in 0..n {
                        force[2 + j] = -(0..n).map(|k| dm[j * n + k] * v[2 + k]).sum::<f64>();
                    }
                    let with = brk.lemma_multipliers(Some(&force)).unwrap();
                    let err = (with[0] - lam_plant).abs() / lam_plant.abs().max(1e-3);
                    worst = worst.max(err);
                    assert!(err < 1e-9, "n={modes} R={radius} zeta={damping} tau={tau:?}: lemma {} plant {lam_plant}", with[0]);
                    assert!(with[1].abs() < 1e-9 * with[0].abs().max(1.0), "lambda2 {}", with[1]);
                    if tau == [0.0, 0.0] && damping == 0.0 {
                        let without = brk.lemma_multipliers(None).unwrap();
                        assert!((without[0] - lam_plant).abs() <= 1e-9 * lam_plant.abs().max(1e-3), "no force: {} vs {lam_plant}", without[0]);
                    }
                }
            }
        }
    }
    println!("worst relative disagreement lemma vs plant: {worst:e}");
}

/// The realisable controller's steady contact state of the paper run (2 modes,
/// R = 0.5 m, at t = 10 s) is a consistent operating point (on the surface, pressing
/// with lambda*, theta1 on its ramp): linearised there on the constraint manifold,
/// the realisable loop is stable and every reading of the literal law is unstable.
#[test]
fn literal_law_is_unstable_where_the_realisable_is_stable() {
    let t = 10.0;
    let z = realisable_steady_state(2, 0.5, t).expect("the realisable paper run");
    let cfg = paper_config(0.5);
    let mut lp = ContactLoop::new(model(2), surface(0.5), 1.0, cfg, Law::Realisable);
    let ev = lp.eigenvalues(t, &z).unwrap();
    assert!(ev[0].0 < -0.5, "realisable: {ev:?}");
    // The theta1 error poles e_ddot + 5 e_dot + 5 e = 0: -1.382 and -3.618.
    assert!(ev.iter().any(|e| (e.0 + 1.382).abs() < 1e-2) && ev.iter().any(|e| (e.0 + 3.618).abs() < 1e-2), "{ev:?}");
    let zl: Vec<f64> = z[..z.len() - 1].iter().copied().chain([0.0; 4]).collect();
    for o in [
        LiteralOptions::default(),
        LiteralOptions { rate_terms: false, ..Default::default() },
        LiteralOptions { momentum_reference: MomentumReference::Zero, ..Default::default() },
        LiteralOptions { compensate: true, ..Default::default() },
        LiteralOptions { solve: MultiplierSolve::Block, ..Default::default() },
    ] {
        let mut lp = ContactLoop::new(model(2), surface(0.5), 1.0, paper_config(0.5), Law::Literal(o));
        let ev = lp.eigenvalues(t, &zl).unwrap();
        assert!(ev[0].0 > 30.0, "{o:?}: {:?}", &ev[..3]);
    }
}

/// The paper scenario with the literal law: the approach brings the tip onto the
/// surface, and within 50 ms of the first touch the run stops (controller error:
/// the deflection runs off until the surface is out of reach) or leaves the surface.
#[test]
fn literal_paper_run_diverges_soon_after_first_touch() {
    let sc = flexarm::Scenario::parse(&scenario_text(2, 0.5, "hamiltonian-literal", 15.0), None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    let res = sim.run();
    let st = sim.stats();
    let touch = st.first_touch.expect("the approach touches the surface");
    println!("first touch {touch} s, stopped at {} s: {res:?}", st.t);
    assert!(touch > 0.5 && touch < 5.0, "first touch {touch}");
    assert!(res.is_err(), "the literal run finished");
    assert!(st.t - touch < 0.05, "diverged {} s after the touch", st.t - touch);
}

/// `sample` and `torque` allocate nothing, in both phases.
#[test]
fn literal_sample_and_torque_allocate_nothing() {
    use flexarm::control::Sensors;
    let m = model(2);
    let c = JointConstraint::new(surface(0.5), 1.0);
    let mut lit = Literal::new(&m, paper_config(0.5), c);
    let mut rng = Rng(7);
    let (a, v) = state_on_surface(&mut rng, &m, &c);
    let mut s = Sensors { t: 0.1, a: &a, a_dot: &v, tip: m.tip_position(&a), tip_deflection: m.tip_deflection(&a), strain_gauge_angle: m.strain_gauge_angle(&a), link1_strain_gauge_angle: 0.0, normal_force: 0.0, in_contact: false };
    lit.sample(&m, &s, 1e-3).unwrap();
    lit.torque(&m, 0.1, &a, &v, 0.0).unwrap();
    s.in_contact = true;
    lit.sample(&m, &s, 1e-3).unwrap();
    let before = counting_alloc::allocs();
    for i in 0..100 {
        s.t = 0.1 + 1e-3 * i as f64;
        lit.sample(&m, &s, 1e-3).unwrap();
        lit.torque(&m, s.t, &a, &v, 0.0).unwrap();
    }
    let n = counting_alloc::allocs() - before;
    assert_eq!(lit.phase, ControlPhase::Contact);
    assert_eq!(n, 0, "{n} allocations in 100 samples");
}

/// Singular elbow (|z| -> 1: the circle at full reach) is an error, not a panic.
#[test]
fn singular_elbow_is_an_error() {
    let m = model(2);
    let c = JointConstraint::new(surface(1.0 - 1e-12), 1.0);
    let mut lit = Literal::new(&m, paper_config(0.5), c);
    lit.phase = ControlPhase::Contact;
    let a = vec![0.3, 1e-6, 0.0, 0.0];
    let v = vec![0.5, 0.0, 0.0, 0.0];
    assert!(lit.torque(&m, 0.0, &a, &v, 0.0).is_err());
}
