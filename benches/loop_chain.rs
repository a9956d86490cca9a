//! Cost per control period of the loop between the arm and its law, with every
//! element on (`[sensors]`: encoder counts, noise on every signal, the rig's
//! second-order rate filter on differenced angles, low-passes, delays, the
//! force's range; the modal estimator; `[actuator]`: delay, clip, and the lag
//! and slew limit's closed-form profile with one evaluation of it), against the
//! realisable Hamiltonian law's own step on the same sample (`law_step`), in one
//! run.
//!
//! `cargo bench --bench loop_chain` (`FLEXARM_BENCH_CLOCK=cpu` for the thread's
//! CPU time on a busy machine). Numbers: docs/performance.md.

use criterion::{criterion_group, criterion_main, Criterion};
use flexarm::control::{Realisable, Sensors};
use flexarm::sensors::{ActuatorChain, SensorChain};
use flexarm::sim::Simulator;
use flexarm::Scenario;
use std::hint::black_box;

mod common;

const PAPER: &str = include_str!("../examples/choi1998.toml");

/// Every element of the loop on: the same tables as tests/alloc.rs runs.
const EVERY_ELEMENT: &str = include_str!("../tests/support/every_loop_element.toml");

fn loop_chain(c: &mut Criterion) {
    // The ideal paper case at t = 10 s (in contact): the true sample.
    let sc = Scenario::parse(PAPER, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    while sim.t() < 10.0 {
        sim.step().unwrap();
    }
    let a = sim.a().to_vec();
    let a_dot = sim.a_dot().unwrap();
    let model = sim.model().clone();
    let mut law = sim.controller().as_any().downcast_ref::<Realisable>().expect("the paper case's law").clone();
    let full = Scenario::parse(&(PAPER.to_owned() + EVERY_ELEMENT), None).unwrap();
    let ex = &full.experiment;
    let mut chain = SensorChain::new(ex.sensors.as_ref().unwrap(), &model, 1e-3);
    let mut act = ActuatorChain::new(ex.actuator.as_ref());
    let d = model.dof();
    let (mut q, mut q_dot) = (vec![0.0; d - 2], vec![0.0; d - 2]);
    let (g1, g2) = (model.link1_strain_gauge_angle(&a), model.strain_gauge_angle(&a));
    let mut g = c.benchmark_group("loop_chain");
    g.bench_function("law_step", |b| {
        common::iter(b, || {
            let s = Sensors {
                t: 10.0,
                a: black_box(&a),
                a_dot: black_box(&a_dot),
                tip: model.tip_position(&a),
                tip_deflection: model.tip_deflection(&a),
                strain_gauge_angle: g2,
                link1_strain_gauge_angle: 0.0,
                normal_force: 2.3,
                in_contact: true,
            };
            black_box(law.sample(&model, &s, 1e-3).unwrap())
        })
    });
    let mut t = 10.0;
    let mut applied = [1.0, 0.1];
    g.bench_function("chains_all_on", |b| {
        common::iter(b, || {
            let m = chain.sample([a[0], a[1]], [a_dot[0], a_dot[1]], g1, black_box(g2), black_box(2.3));
            chain.estimator.estimate_into(m.link1_strain_gauge_angle, m.strain_gauge_angle, &mut q, &mut q_dot);
            let (target, sat) = act.set_point(black_box([11.0, 0.9]));
            let p = act.profile(t, applied, target);
            t += 1e-3;
            applied = p.at(t);
            black_box(q[0] + q_dot[0]);
            black_box((sat, applied))
        })
    });
    g.finish();
}

criterion_group!(benches, loop_chain);
criterion_main!(benches);
