//! The cases the benches measure, shared by `benches/plant.rs` (criterion) and
//! `benches/cost.rs` (the cost table of docs/performance.md), so that both measure
//! exactly the same thing. Not a bench target itself (Cargo only discovers
//! `benches/*.rs` and `benches/*/main.rs`).
#![allow(dead_code)]

use criterion::Bencher;
use flexarm::integrate::{IntegratorKind, IntegratorOptions};
use flexarm::model::{ArmParams, Model};
use flexarm::sim::{Plant, RunStats, Simulator};
use std::hint::black_box;
use std::time::Duration;

/// Mode counts of the per-n groups.
pub const MODES: [usize; 4] = [1, 2, 4, 8];

/// The paper's arm with `n` modes, moving and bent, with torques applied: the state
/// of the `plant_rhs` and `*_step` benches.
pub fn plant(n: usize) -> (Plant, Vec<f64>) {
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

/// Tolerances of the step benches and of `simulate_1s`: the paper scenario's
/// (`examples/choi1998.toml`: rtol 1e-8, atol 1e-10), with the largest step equal
/// to the 1 kHz control period.
pub fn options() -> IntegratorOptions {
    IntegratorOptions { rtol: 1e-8, atol: 1e-10, dt: 1e-3, ..Default::default() }
}

/// The fixed excited free-motion case of `simulate_1s`: the paper's arm (undamped,
/// as in the paper) with `n` modes, zero torque, starting at theta = [1.5, 0.4] rad,
/// theta_dot = [0.5, -0.3] rad/s, first mode bent 2 mm; 1 kHz periods, 500 Hz log.
pub fn free_motion(n: usize, damping_ratio: f64) -> (Model, Vec<f64>, Vec<f64>) {
    let mut params = ArmParams::choi1998(n);
    params.damping_ratio = damping_ratio;
    let model = Model::new(params).unwrap();
    let d = model.dof();
    let mut a = vec![0.0; d];
    let mut ad = vec![0.0; d];
    a[0] = 1.5;
    a[1] = 0.4;
    a[2] = 2e-3;
    ad[0] = 0.5;
    ad[1] = -0.3;
    (model, a, ad)
}

/// Simulates `duration` seconds of [`free_motion`] from scratch (the simulator, its
/// preallocated log and the integrator are built inside: that is part of a run).
pub fn simulate(model: &Model, a: &[f64], ad: &[f64], kind: IntegratorKind, duration: f64) -> RunStats {
    let mut sim = Simulator::from_parts(model.clone(), kind, &options(), a, ad, duration, 1e-3, 2e-3).unwrap();
    sim.run().unwrap()
}

/// True when `FLEXARM_BENCH_CLOCK=cpu`: the benches then measure the thread's CPU
/// time instead of wall time, which a machine shared with other jobs inflates much
/// less (time the thread spends descheduled is not counted).
pub fn cpu_clock() -> bool {
    std::env::var_os("FLEXARM_BENCH_CLOCK").is_some_and(|v| v == "cpu")
}

/// CPU time consumed by the calling thread (`CLOCK_THREAD_CPUTIME_ID`).
pub fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// `b.iter(f)`, or the same loop timed by the thread's CPU clock when
/// [`cpu_clock`] is set.
pub fn iter<O>(b: &mut Bencher, mut f: impl FnMut() -> O) {
    if cpu_clock() {
        b.iter_custom(|iters| {
            let t0 = thread_cpu_time();
            for _ in 0..iters {
                black_box(f());
            }
            thread_cpu_time() - t0
        })
    } else {
        b.iter(f)
    }
}
