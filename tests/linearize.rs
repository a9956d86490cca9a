//! The linearised sampled loop (`analysis::sampled_map`): the map over one control
//! period of the simulator's own step, on the constraint manifold, against the
//! continuous-time linearisation of `analysis::ContactLoop`, its difference step, and what it
//! predicts against what the runs do.

use flexarm::analysis::{self, ContactLoop, Law};
use flexarm::control::Realisable;
use flexarm::sim::{ContactMode, Simulator};
use flexarm::Scenario;

const PAPER: &str = include_str!("../examples/choi1998.toml");

fn edited(edits: &[(&str, toml::Value)]) -> Scenario {
    let sc = Scenario::parse(PAPER, Some("choi1998.toml".into())).unwrap();
    sc.replace(&edits.iter().map(|(k, v)| (k.to_string(), v.clone())).collect::<Vec<_>>()).unwrap()
}

/// The simulator of `sc` run to the period boundary at `t`.
fn at(sc: &Scenario, t: f64) -> Simulator {
    let mut sim = Simulator::new(sc).unwrap();
    while sim.t() < t - 1e-9 {
        sim.step().unwrap();
    }
    sim
}

/// The continuous-time law (rate_hz = 0, its period sim.dt = 1 ms, no rate filter):
/// the map's multipliers are exp(lambda T) of the field's eigenvalues of
/// analysis::ContactLoop at the same state, up to the law's Euler update of its
/// force integral once a period (an O(k T) change of the slow integral's rate).
#[test]
fn the_continuous_law_s_map_is_the_exponential_of_its_field() {
    let sc = edited(&[
        ("controller.rate_hz", 0.0.into()),
        ("controller.velocity_filter_hz", 0.0.into()),
        ("sim.dt", 1e-3.into()),
    ]);
    let sim = at(&sc, 8.0);
    assert_eq!(sim.plant().mode, ContactMode::Rigid);
    let map = analysis::sampled_map(&sim).unwrap();
    assert_eq!(map.eliminated, Some(1), "theta2 eliminated on the circle about joint 1");
    let law = sim.controller().as_any().downcast_ref::<Realisable>().unwrap().clone();
    let model = sim.model().clone();
    let d = model.dof();
    let mut lp = ContactLoop::new(model, law.constraint.surface, law.constraint.branch, law.settings.clone(), Law::Realisable);
    let a = sim.a().to_vec();
    let v = map.x[d - 1..2 * (d - 1)].to_vec();
    let mut z = vec![a[0]];
    z.extend_from_slice(&a[2..]);
    z.push(v[0]);
    z.extend_from_slice(&v[1..]);
    z.push(law.force_integral);
    let field = lp.eigenvalues(sim.t(), &z).unwrap();
    let modes = map.modes();
    eprintln!("map: {:?}", map.names);
    for (re, im) in &field {
        // The closest map rate to this eigenvalue.
        let best = modes
            .iter()
            .map(|m| ((m.rate.0 - re).hypot(m.rate.1 - im), m.rate))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .unwrap();
        let scale = re.hypot(*im).max(1.0);
        eprintln!("field {re:.4}{im:+.4}i   map {:.4}{:+.4}i   |diff| {:.2e}", best.1 .0, best.1 .1, best.0);
        assert!(best.0 < 1e-4 * scale, "eigenvalue {re}{im:+}i: nearest map rate {:?}", best.1);
    }
}

/// The difference step: from 1e-4 to 1e-8 the spectral radius of the paper case
/// (1 kHz, in contact, the rate filter on) stays within 3e-9 of 0.998995 (the
/// test allows a thousandth of its distance from the unit circle; the matrix
/// entries agree to about 1e-5 relative, the multipliers to 4e-6). The loop that holds the surface
/// in the run has every multiplier inside the unit circle.
#[test]
fn the_map_of_the_paper_case_is_independent_of_the_step_and_stable() {
    let sim = at(&edited(&[]), 8.0);
    let maps: Vec<_> = [1e-4, 1e-6, 1e-8].iter().map(|&h| analysis::sampled_map_with_step(&sim, h).unwrap()).collect();
    let fine = &maps[1];
    let rho = fine.spectral_radius();
    for m in &maps {
        assert!((m.spectral_radius() - rho).abs() < 1e-3 * (1.0 - rho), "{} vs {rho}", m.spectral_radius());
    }
    assert_eq!(fine.names.len(), 2 * (sim.model().dof() - 1) + 3 + 2, "reduced plant, law state, held torques");
    assert!(fine.frozen.is_empty(), "{:?}", fine.frozen);
    eprintln!("paper case at 8 s: spectral radius {rho:.8}");
    for m in fine.modes().iter().filter(|m| m.modulus > 1e-9 && m.multiplier.1 >= 0.0) {
        eprintln!("  |mu| {:.6}  {:.3} Hz  zeta {:.4}", m.modulus, m.frequency_hz, m.damping_ratio);
    }
    assert!(rho < 1.0, "spectral radius {rho}");
    // The simulator it came from is untouched.
    assert_eq!(sim.t(), fine.t);
}

/// What the runs of docs/comparison.md show, the map predicts: with four undamped
/// modes the law sampled at 1 kHz diverges in the approach (0.179 s), and its map
/// there has a multiplier outside the unit circle; with 1 % modal damping, or the
/// law evaluated continuously, it holds, and every multiplier is inside.
#[test]
fn the_map_predicts_the_four_mode_divergence_of_the_sampled_law() {
    let four = |zeta: f64, rate: f64| {
        edited(&[
            ("arm.link2.modes", 4.into()),
            ("arm.link2.damping_ratio", zeta.into()),
            ("initial.q", toml::Value::Array(vec![0.0.into(); 4])),
            ("initial.q_dot", toml::Value::Array(vec![0.0.into(); 4])),
            ("controller.rate_hz", rate.into()),
        ])
    };
    let rho = |sc: &Scenario| {
        let sim = at(sc, 0.05);
        assert_eq!(sim.plant().mode, ContactMode::Free);
        let map = analysis::sampled_map(&sim).unwrap();
        // The force integral does not run before the touch.
        assert_eq!(map.frozen, ["force_integral (N m s)"]);
        map.spectral_radius()
    };
    let undamped = rho(&four(0.0, 1000.0));
    let damped = rho(&four(0.01, 1000.0));
    let continuous = rho(&four(0.0, 0.0));
    eprintln!("approach at 0.05 s, 4 modes: zeta 0 {undamped:.6}, zeta 0.01 {damped:.6}, continuous {continuous:.6}");
    assert!(undamped > 1.0, "{undamped}");
    assert!(damped < 1.0, "{damped}");
    assert!(continuous < 1.0, "{continuous}");
}

