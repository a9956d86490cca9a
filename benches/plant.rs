//! Criterion benches of the plant and the simulator (numbers and machine in
//! `docs/performance.md`). Groups, each runnable alone by its name as the filter:
//!
//! | group | what |
//! | --- | --- |
//! | `plant_rhs/{1,2,4,8}` | one evaluation of the equations of motion, n modes |
//! | `rk45_step/{2,8}` | one accepted Dormand–Prince step |
//! | `implicit_step/{2,8}` | one accepted SDIRK4 step |
//! | `simulate_1s/{rk45,implicit}/{1,2,4,8}` | 1 s of the excited free-motion case (`common::free_motion`) from scratch |
//!
//! ```sh
//! cargo bench --bench plant -- plant_rhs --quick     # one group, seconds
//! cargo bench --bench plant                          # everything, 2 to 3 min on 2 cores
//! FLEXARM_BENCH_CLOCK=cpu cargo bench --bench plant   # thread CPU time: for a busy machine
//! ```
//!
//! The controller's benches slot in as two more functions in `criterion_group!`
//! below: `control_step` (one controller update at the paper's state) and
//! `paper_scenario` (`Simulator::new(&Scenario::load("examples/choi1998.toml"))`
//! run to the end, as `simulate_1s` does for free motion).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode};
use flexarm::integrate::{AnyIntegrator, IntegratorKind, OdeSystem};
use std::hint::black_box;
use std::time::Duration;

mod common;

fn plant_rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant_rhs");
    g.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    for n in common::MODES {
        let (mut p, y) = common::plant(n);
        let mut dy = vec![0.0; y.len()];
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            common::iter(b, || p.rhs(0.0, black_box(&y), black_box(&mut dy)))
        });
    }
    g.finish();
}

/// One accepted step of `kind` (group `<kind>_step`), restarting from the initial
/// state every 0.5 s of simulated time so that the state stays representative.
fn step_group(c: &mut Criterion, kind: IntegratorKind) {
    let mut g = c.benchmark_group(format!("{}_step", kind.name()));
    g.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    for n in [2, 8] {
        let (mut p, y0) = common::plant(n);
        let mut integ = AnyIntegrator::new(kind, y0.len(), &common::options()).unwrap();
        let mut y = y0.clone();
        let mut t = 0.0;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            common::iter(b, || {
                if t > 0.5 {
                    t = 0.0;
                    y.copy_from_slice(&y0);
                }
                integ.step(&mut p, &mut t, &mut y, 1e9).unwrap();
            })
        });
    }
    g.finish();
}

fn rk45_step(c: &mut Criterion) {
    step_group(c, IntegratorKind::Rk45);
}

fn implicit_step(c: &mut Criterion) {
    step_group(c, IntegratorKind::Implicit);
}

/// 1 s of simulated free motion, n modes, explicit and implicit: wall time per
/// simulated second (its inverse is the real-time factor).
fn simulate_1s(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulate_1s");
    // Runs take 2 ms (rk45, 1 mode) to 3 s (implicit, 8 modes): one run per sample,
    // 10 samples (criterion's minimum), so the slowest bench takes about 30 s.
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for kind in [IntegratorKind::Rk45, IntegratorKind::Implicit] {
        for n in common::MODES {
            let (model, a, ad) = common::free_motion(n, 0.0);
            g.bench_function(BenchmarkId::new(kind.name(), n), |b| {
                common::iter(b, || common::simulate(&model, &a, &ad, kind, 1.0))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, plant_rhs, rk45_step, implicit_step, simulate_1s);
criterion_main!(benches);
