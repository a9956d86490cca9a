//! Cost of the control loop: one controller evaluation from a sensor sample to two
//! torques (`control_step`), one evaluation of the plant in rigid contact
//! (`contact_rhs`), one step of the hybrid law and of the composite law built on it
//! on the same contact sample (`baseline_step`), and the whole 15 s paper case (`paper_scenario`), with the log
//! at 500 Hz and with (almost) no log.
//!
//! `cargo bench --bench control` (add `-- --quick` for a short run, or a group name:
//! `cargo bench --bench control -- control_step`; `FLEXARM_BENCH_CLOCK=cpu` for the
//! thread's CPU time on a busy machine). Numbers: docs/performance.md.

use criterion::{criterion_group, criterion_main, Criterion};
use flexarm::control::{Realisable, Sensors};
use flexarm::sim::Simulator;
use flexarm::Scenario;
use std::hint::black_box;
use std::time::Duration;

mod common;

const PAPER: &str = include_str!("../examples/choi1998.toml");

/// The paper case run to `t` s, returning the simulator there.
fn paper_at(t: f64) -> Simulator {
    run_to(PAPER, t)
}

/// The scenario `text` run to `t` s, returning the simulator there.
fn run_to(text: &str, t: f64) -> Simulator {
    let sc = Scenario::parse(text, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    while sim.t() < t {
        sim.step().unwrap();
    }
    sim
}

/// A simulator's state with its tip, deflection and gauge computed once, outside
/// the timed loop: `sensors` builds the law's sample from them (a struct literal,
/// as each bench built it before).
struct State {
    a: Vec<f64>,
    a_dot: Vec<f64>,
    tip: [f64; 2],
    tip_deflection: f64,
    strain_gauge_angle: f64,
}

impl State {
    fn of(sim: &mut Simulator) -> Self {
        let a = sim.a().to_vec();
        let a_dot = sim.a_dot().unwrap();
        let m = sim.model();
        Self { tip: m.tip_position(&a), tip_deflection: m.tip_deflection(&a), strain_gauge_angle: m.strain_gauge_angle(&a), a, a_dot }
    }

    fn sensors(&self, t: f64, normal_force: f64, in_contact: bool) -> Sensors<'_> {
        Sensors {
            t,
            a: black_box(&self.a),
            a_dot: black_box(&self.a_dot),
            tip: self.tip,
            tip_deflection: self.tip_deflection,
            strain_gauge_angle: self.strain_gauge_angle,
            link1_strain_gauge_angle: 0.0,
            normal_force,
            in_contact,
        }
    }
}

fn control_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("control_step");
    // A sensor sample in the approach (t = 2 s) and in contact (t = 10 s), n = 2.
    for (name, t) in [("approach", 2.0), ("contact", 10.0)] {
        let mut sim = paper_at(t);
        let state = State::of(&mut sim);
        let model = sim.model().clone();
        let Some(ctrl) = sim.controller().as_any().downcast_ref::<Realisable>() else {
            panic!("the paper case runs the hamiltonian controller")
        };
        let mut ctrl = ctrl.clone();
        let in_contact = t > 5.0;
        g.bench_function(name, |b| {
            common::iter(b, || {
                let s = state.sensors(t, 2.3, in_contact);
                black_box(ctrl.sample(&model, &s, 1e-3).unwrap())
            })
        });
    }
    g.finish();
}

/// One sample of the hybrid law and of the composite law (the hybrid law plus its
/// fast deflection-rate correction) on the paper case in contact at t = 10 s, each
/// from its own run to there: the composite's cost over the hybrid's is what its
/// correction adds (docs/performance.md).
fn baseline_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("baseline_step");
    for kind in ["hybrid", "composite"] {
        let mut sim = run_to(&PAPER.replacen("kind = \"hamiltonian\"", &format!("kind = \"{kind}\""), 1), 10.0);
        let state = State::of(&mut sim);
        let model = sim.model().clone();
        let mut ctrl = sim.controller().clone_box();
        g.bench_function(kind, |b| {
            common::iter(b, || {
                let s = state.sensors(10.0, 1.0, true);
                black_box(ctrl.sample(&model, &s, 1e-3).unwrap())
            })
        });
    }
    g.finish();
}

/// One evaluation of the closed-loop plant's right-hand side in rigid contact (the
/// paper case at t = 10 s, 2 modes): the free dynamics, the rigid multiplier and
/// its generalised force. A plant of its own, which keeps no evaluation (the
/// simulator's answers repeated requests from its last one).
fn contact_rhs(c: &mut Criterion) {
    use flexarm::integrate::OdeSystem;
    use flexarm::sim::Plant;
    let sim = paper_at(10.0);
    let y = sim.state().to_vec();
    let kept = sim.plant();
    let mut plant = Plant::new(sim.model().clone());
    plant.surface = kept.surface;
    plant.mode = kept.mode;
    plant.tau = kept.tau;
    let mut dy = vec![0.0; y.len()];
    let mut g = c.benchmark_group("contact_rhs");
    g.bench_function("rigid/2", |b| common::iter(b, || plant.rhs(10.0, black_box(&y), black_box(&mut dy))));
    g.finish();
}

fn paper_scenario(c: &mut Criterion) {
    let mut g = c.benchmark_group("paper_scenario");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for (name, text) in
        [("log_500hz", PAPER.to_owned()), ("no_log", PAPER.replace("log_rate_hz = 500.0", "log_rate_hz = 0.0667"))]
    {
        let sc = Scenario::parse(&text, None).unwrap();
        g.bench_function(name, |b| {
            common::iter(b, || {
                let mut sim = Simulator::new(&sc).unwrap();
                black_box(sim.run().unwrap())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, control_step, contact_rhs, baseline_step, paper_scenario);
criterion_main!(benches);
