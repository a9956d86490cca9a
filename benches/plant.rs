//! Cost of the plant's equations of motion and of one integrator step.
//!
//! `cargo bench --bench plant` (add `-- --quick` for a run of seconds). The numbers
//! and the machine are recorded in `docs/performance.md`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexarm::integrate::{AnyIntegrator, IntegratorKind, IntegratorOptions, OdeSystem};
use flexarm::model::{ArmParams, Model};
use flexarm::sim::Plant;
use std::hint::black_box;

/// The paper's arm with n modes, moving and bent, with torques applied.
fn plant(n: usize) -> (Plant, Vec<f64>) {
    let model = Model::new(ArmParams::choi1998(n)).unwrap();
    let d = model.dof();
    let mut plant = Plant::new(model);
    plant.tau = [0.5, -0.05];
    let mut y = vec![0.0; 2 * d];
    y[0] = 1.5;
    y[1] = 0.6;
    y[2] = 2e-3;
    y[d] = 0.8;
    y[d + 1] = 0.01;
    (plant, y)
}

fn plant_rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant_rhs");
    for n in [1, 2, 4, 8] {
        let (mut p, y) = plant(n);
        let mut dy = vec![0.0; y.len()];
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| p.rhs(0.0, black_box(&y), black_box(&mut dy)))
        });
    }
    g.finish();
}

fn integrator_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    for kind in [IntegratorKind::Rk45, IntegratorKind::Implicit] {
        for n in [2, 8] {
            let (mut p, y0) = plant(n);
            let opts = IntegratorOptions { rtol: 1e-8, atol: 1e-10, dt: 1e-3, ..Default::default() };
            let mut integ = AnyIntegrator::new(kind, y0.len(), &opts).unwrap();
            let mut y = y0.clone();
            let mut t = 0.0;
            g.bench_function(BenchmarkId::new(kind.name(), n), |b| {
                b.iter(|| {
                    // One accepted step; restart from the initial state now and then so
                    // the state stays representative.
                    if t > 0.5 {
                        t = 0.0;
                        y.copy_from_slice(&y0);
                    }
                    integ.step(&mut p, &mut t, &mut y, 1e9).unwrap();
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, plant_rhs, integrator_step);
criterion_main!(benches);
