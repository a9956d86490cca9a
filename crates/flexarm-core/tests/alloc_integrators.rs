//! The integrators allocate nothing after construction: a counting global allocator
//! (per thread, so the test harness's other threads do not interfere) sees no
//! allocation during 10,000 steps, dense-output queries and resets of each.

use flexarm_core::integrate::*;

#[path = "../../../tests/support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocs;

/// Four nonlinear pendulums in a ring coupled by springs, `y = [q; p]`, dimension 8.
struct PendulumRing;

impl OdeSystem for PendulumRing {
    fn dim(&self) -> usize {
        8
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) {
        let (q, p) = y.split_at(4);
        for i in 0..4 {
            let (l, r) = (q[(i + 3) % 4], q[(i + 1) % 4]);
            f[i] = p[i];
            f[4 + i] = -q[i].sin() + 0.3 * (l - 2.0 * q[i] + r);
        }
    }
}

#[test]
fn no_allocation_while_stepping() {
    let o = IntegratorOptions {
        rtol: 1e-8,
        atol: 1e-10,
        dt: 0.01,
        ..Default::default()
    };
    for kind in IntegratorKind::ALL {
        let mut it = AnyIntegrator::new(kind, 8, &o).unwrap();
        let mut sys = PendulumRing;
        let mut t = 0.0;
        let mut y = vec![0.5, -0.2, 0.1, 0.3, 0.0, 0.4, -0.1, 0.2];
        let mut out = vec![0.0; 8];
        let before = allocs();
        for k in 0..10_000u32 {
            it.step(&mut sys, &mut t, &mut y, 1e9).unwrap();
            it.interpolate(0.5 * (it.t_prev() + t), &mut out);
            if k % 1000 == 999 {
                it.reset();
            }
        }
        // Short intervals that end inside a step (zero-order-hold style).
        for k in 1..=100 {
            let t_end = t + 1e-3 * f64::from(k);
            it.integrate_to(&mut sys, &mut t, &mut y, t_end).unwrap();
        }
        let stats = it.stats();
        let n = allocs() - before;
        assert!(out.iter().all(|v| v.is_finite()));
        assert_eq!(n, 0, "{kind}: {n} allocations in 10,000 steps ({stats:?})");
        assert!(stats.steps >= 10_000);
    }
}
