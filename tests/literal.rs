//! The paper's printed law rebuilt (crates/flexarm-core/src/literal.rs): its
//! phase-space functions and multipliers against direct computations, the lemma
//! against the plant's contact multiplier, and its instability on the physical plant
//! (docs/controller-literal.md).

use flexarm::constraint::{JointConstraint, Side, Surface};
use flexarm::control::{ControllerConfig, ControllerKind, LambdaForm};
use flexarm::literal::analysis::{self, ContactLoop, Law};
use flexarm::literal::{LiteralOptions, MomentumReference, MultiplierSolve};
use flexarm::model::{ArmParams, Model};

fn paper_config(kind: ControllerKind, rate: f64) -> ControllerConfig {
    ControllerConfig {
        kind,
        ki: [5.0; 4],
        kp: [5.0; 4],
        lambda_desired: [1.0, 0.0],
        lambda_form: LambdaForm::Joint,
        theta1_offset: 0.0,
        theta1_rate: rate,
        approach_margin: 0.01,
        force_integral_gain: 1.0,
        joint2_damping: 0.1,
    }
}

fn surface(radius: f64) -> Surface {
    Surface { radius, side: Side::Outside }
}

fn model(modes: usize) -> Model {
    Model::new(ArmParams::choi1998(modes)).unwrap()
}

fn eig(modes: usize, radius: f64, rate: f64, law: Law) -> Vec<(f64, f64)> {
    let kind = match law {
        Law::Literal(_) => ControllerKind::HamiltonianLiteral,
        Law::Realisable => ControllerKind::Hamiltonian,
    };
    let cfg = paper_config(kind, rate);
    let mut lp = ContactLoop::new(model(modes), surface(radius), 1.0, cfg.clone(), law);
    let t = 1.0;
    let z = analysis::operating_point(&lp, cfg.theta1_offset + rate * t, rate);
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
    use flexarm::sim::{Control, Simulator};
    let sc = flexarm::Scenario::parse(&scenario_text(modes, radius, "hamiltonian", t_end), None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    sim.run().ok()?;
    let d = 2 + modes;
    let v = sim.a_dot().unwrap();
    let a = sim.a().to_vec();
    let fi = match &sim.plant().control {
        Control::Hamiltonian(c) => c.force_integral,
        _ => unreachable!(),
    };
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
            let t = 10.0;
            let Some(z) = realisable_steady_state(modes, radius, t) else {
                println!("n {modes} R {radius}: realisable run failed");
                continue;
            };
            let cfg = paper_config(ControllerKind::Hamiltonian, 0.5);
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
            for o in [LiteralOptions::default(), LiteralOptions { rate_terms: false, ..Default::default() }] {
                let mut lp = ContactLoop::new(model(modes), surface(radius), 1.0, paper_config(ControllerKind::HamiltonianLiteral, 0.5), Law::Literal(o));
                let e = lp.eigenvalues(t, &zl).unwrap();
                println!("   literal rate_terms={} {:?}", o.rate_terms, &e[..3]);
            }
        }
    }
}
