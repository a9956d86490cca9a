//! The open-loop plant linearised in contact (`analysis::linearize_at`): in rigid
//! contact on the constraint manifold, in compliant contact with the surface's
//! spring. Checked against the simulator's own flow: the map over one short period
//! of a zero-torque law (`analysis::sampled_map`, which integrates the constrained
//! motion with the simulator's integrator, events and lifting) against
//! `exp(A T)` of the continuous-time A at the same state. Their difference is the
//! drift of A along the moving state within the period, of second order in T or
//! higher (halving T quarters it, or better); an error in A would leave a
//! first-order difference.

use flexarm::analysis::{self, Linearization};
use flexarm::control::zero::ZeroTorque;
use flexarm::sim::{ContactMode, Simulator};
use flexarm::Scenario;

const PAPER: &str = include_str!("../examples/choi1998.toml");

/// The paper's arm in a vertical plane over a floor 0.5 m below joint 1: it falls
/// onto it and stays there, the tip sliding (frictionless), link 2 ringing.
fn floor(model: &str, rate_hz: f64) -> Scenario {
    let sc = Scenario::parse(PAPER, Some("choi1998.toml".into())).unwrap();
    let mut edits: Vec<(String, toml::Value)> = vec![
        ("controller.kind".into(), "pd".into()),
        ("controller.rate_hz".into(), rate_hz.into()),
        ("surface.shape".into(), "line".into()),
        ("surface.point".into(), toml::Value::Array(vec![0.0.into(), (-0.5).into()])),
        ("surface.normal".into(), toml::Value::Array(vec![0.0.into(), 1.0.into()])),
        ("arm.gravity".into(), 9.81.into()),
        ("initial.theta".into(), toml::Value::Array(vec![(-0.3).into(), 0.0.into()])),
        ("sim.duration".into(), 3.0.into()),
        ("sim.dt".into(), (0.5 / rate_hz).into()),
        ("sim.rtol".into(), 1e-11.into()),
        ("sim.atol".into(), 1e-13.into()),
        ("contact.model".into(), model.into()),
    ];
    if model == "compliant" {
        edits.push(("contact.stiffness".into(), 2e4.into()));
        edits.push(("contact.damping".into(), 5.0.into()));
    }
    sc.replace(&edits).unwrap()
}

/// The zero-torque simulator of `sc` run to the period boundary at `t`.
fn at(sc: &Scenario, t: f64) -> Simulator {
    let mut sim = Simulator::with_controller(sc, Box::new(ZeroTorque)).unwrap();
    while sim.t() < t - 1e-9 {
        sim.step().unwrap();
    }
    sim
}

/// exp(M) of an n x n row-major matrix of small norm: scaling and squaring of a
/// 16-term Taylor series.
fn expm(n: usize, m: &[f64]) -> Vec<f64> {
    let norm = m.iter().map(|x| x.abs()).fold(0.0, f64::max) * n as f64;
    let squarings = (norm.max(1e-300).log2().ceil().max(0.0)) as i32 + 1;
    let scale = 0.5f64.powi(squarings);
    let mul = |x: &[f64], y: &[f64]| -> Vec<f64> {
        let mut z = vec![0.0; n * n];
        for i in 0..n {
            for k in 0..n {
                let xik = x[i * n + k];
                for j in 0..n {
                    z[i * n + j] += xik * y[k * n + j];
                }
            }
        }
        z
    };
    let ms: Vec<f64> = m.iter().map(|x| x * scale).collect();
    let mut sum = vec![0.0; n * n];
    let mut term = vec![0.0; n * n];
    for i in 0..n {
        sum[i * n + i] = 1.0;
        term[i * n + i] = 1.0;
    }
    for k in 1..=16 {
        term = mul(&term, &ms).iter().map(|x| x / k as f64).collect();
        for (s, t) in sum.iter_mut().zip(&term) {
            *s += t;
        }
    }
    for _ in 0..squarings {
        sum = mul(&sum, &sum);
    }
    sum
}

/// The largest |exp(A T) - map| over the reduced state's block and the largest
/// |map - I| there (what the motion over the period does), for the simulator of
/// `sc` at `t`.
fn flow_mismatch(sc: &Scenario, t: f64) -> (f64, f64, Linearization) {
    let mut sim = at(sc, t);
    let map = analysis::sampled_map(&sim).unwrap();
    let lin = analysis::linearize_at(&mut sim).unwrap();
    let nx = lin.states();
    assert_eq!(&map.names[..nx], &lin.names[..], "the same reduced coordinates");
    let e = expm(nx, &lin.a.iter().map(|x| x * map.period).collect::<Vec<_>>());
    let n = map.names.len();
    let mut worst = 0.0f64;
    let mut big = 0.0f64;
    for i in 0..nx {
        for j in 0..nx {
            worst = worst.max((e[i * nx + j] - map.matrix[i * n + j]).abs());
            let identity = if i == j { 1.0 } else { 0.0 };
            big = big.max((map.matrix[i * n + j] - identity).abs());
        }
    }
    (worst, big, lin)
}

#[test]
fn rigid_contact_linearisation_is_the_flow_of_the_constrained_motion() {
    let t = 2.0;
    let (e1, s1, lin) = flow_mismatch(&floor("rigid", 1e4), t);
    let (e2, _, _) = flow_mismatch(&floor("rigid", 2e4), t);
    assert_eq!(at(&floor("rigid", 1e4), t).plant().mode, ContactMode::Rigid);
    // One joint angle eliminated: 2 + 2 modes - 1 coordinates, their rates.
    assert_eq!(lin.states(), 6, "{:?}", lin.names);
    assert!(lin.eliminated.is_some());
    assert_eq!(lin.outputs.last().map(String::as_str), Some("normal_force"));
    // The torques feed the normal force through (D's last row), no other output.
    let no = lin.outputs.len();
    assert!(lin.d[(no - 1) * 2..].iter().any(|x| x.abs() > 1e-3), "{:?}", &lin.d[(no - 1) * 2..]);
    assert!(lin.d[..(no - 1) * 2].iter().all(|&x| x == 0.0));
    eprintln!(
        "rigid: |exp(A T) - map| = {e1:.3e} at T = 1e-4 s (of |map - I| = {s1:.3e}), {e2:.3e} at 5e-5 s (ratio {:.2})",
        e1 / e2
    );
    assert!(e1 < 1e-3 * s1, "{e1:e} of {s1:e}");
    // The difference is the drift of A within the period: O(T^2) (4.03 measured);
    // a wrong A would leave a first-order difference (ratio 2).
    assert!(e1 / e2 > 3.0 && e1 / e2 < 5.0, "ratio {}", e1 / e2);
}

#[test]
fn compliant_contact_linearisation_is_the_flow_with_the_surface_spring() {
    let t = 2.0;
    let sim = at(&floor("compliant", 1e4), t);
    assert_eq!(sim.plant().mode, ContactMode::Compliant);
    let (e1, s1, lin) = flow_mismatch(&floor("compliant", 1e4), t);
    let (e2, _, _) = flow_mismatch(&floor("compliant", 2e4), t);
    assert_eq!(lin.states(), 8, "no coordinate eliminated: {:?}", lin.names);
    assert!(lin.eliminated.is_none());
    eprintln!("compliant: |exp(A T) - map| = {e1:.3e} at T = 1e-4 s (of |map - I| = {s1:.3e}), {e2:.3e} at 5e-5 s (ratio {:.2})", e1 / e2);
    assert!(e1 < 1e-3 * s1, "{e1:e} of {s1:e}");
    // At least second order in T (8.2 measured: the O(T^2) drift term is not the
    // leading one here); a wrong A would leave a first-order difference (ratio 2).
    assert!(e1 / e2 > 3.0, "ratio {}", e1 / e2);
}

/// Free motion: linearize_at is linearize at the simulator's state.
#[test]
fn off_the_surface_it_is_the_free_linearisation() {
    let mut sim = at(&floor("rigid", 1e4), 0.1);
    assert_eq!(sim.plant().mode, ContactMode::Free);
    let a = sim.a().to_vec();
    let v = sim.a_dot().unwrap();
    let free = analysis::linearize(sim.model(), &a, &v, sim.torque()).unwrap();
    let lin = analysis::linearize_at(&mut sim).unwrap();
    assert_eq!(lin.a, free.a);
    assert_eq!(lin.outputs.len(), 7);
}
