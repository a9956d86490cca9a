//! Accuracy, stiffness, long-time energy and error-path tests of the integrators,
//! through the public API only.

use flexarm_core::integrate::*;

// ---------------------------------------------------------------- test systems

/// Kepler problem `y = [q1, q2, p1, p2]`, `H = |p|^2 / 2 - 1 / |q|`, started at the
/// pericentre of the orbit with semi-major axis 1 and eccentricity `e` (period 2 pi).
struct Kepler;

impl OdeSystem for Kepler {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) {
        let r3 = (y[0] * y[0] + y[1] * y[1]).powf(1.5);
        f[0] = y[2];
        f[1] = y[3];
        f[2] = -y[0] / r3;
        f[3] = -y[1] / r3;
    }
}

const ECC: f64 = 0.5;

/// Exact Kepler state at `t` (Kepler's equation solved by Newton).
fn kepler_exact(t: f64) -> [f64; 4] {
    let e = ECC;
    let mut ea = t;
    for _ in 0..50 {
        ea -= (ea - e * ea.sin() - t) / (1.0 - e * ea.cos());
    }
    let (s, c) = ea.sin_cos();
    let b = (1.0 - e * e).sqrt();
    let d = 1.0 - e * c;
    [c - e, b * s, -s / d, b * c / d]
}

fn kepler_y0() -> Vec<f64> {
    kepler_exact(0.0).to_vec()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn opts(rtol: f64, atol: f64, dt: f64) -> IntegratorOptions {
    IntegratorOptions {
        rtol,
        atol,
        dt,
        ..Default::default()
    }
}

/// Integrates Kepler over [0, t_end] and returns (max error at the end, steps).
fn kepler_run(kind: IntegratorKind, o: &IntegratorOptions, t_end: f64) -> (f64, u64) {
    let mut it = AnyIntegrator::new(kind, 4, o).unwrap();
    let (mut t, mut y) = (0.0, kepler_y0());
    it.integrate_to(&mut Kepler, &mut t, &mut y, t_end).unwrap();
    assert_eq!(t, t_end);
    (max_diff(&y, &kepler_exact(t_end)), it.stats().steps)
}

/// Least-squares slope of log(err) against log(x).
fn log_slope(x: &[f64], err: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let le: Vec<f64> = err.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let (mx, me) = (lx.iter().sum::<f64>() / n, le.iter().sum::<f64>() / n);
    let num: f64 = lx.iter().zip(&le).map(|(a, b)| (a - mx) * (b - me)).sum();
    let den: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    num / den
}

// ---------------------------------------------------------------- convergence

/// Observed order of a fixed-step method on one Kepler period.
fn fixed_step_order(kind: IntegratorKind) -> (f64, Vec<f64>) {
    let t_end = 2.0 * std::f64::consts::PI;
    let ns = [100.0, 200.0, 400.0, 800.0];
    let errs: Vec<f64> = ns
        .iter()
        .map(|n| kepler_run(kind, &opts(1e-8, 1e-10, t_end / n), t_end).0)
        .collect();
    (-log_slope(&ns, &errs), errs)
}

#[test]
fn rk4_converges_with_order_4() {
    let (p, errs) = fixed_step_order(IntegratorKind::Rk4);
    println!("rk4 errors {errs:?}, order {p:.3}");
    assert!((3.8..4.3).contains(&p), "order {p}");
}

#[test]
fn gauss_legendre_converges_with_order_4() {
    let (p, errs) = fixed_step_order(IntegratorKind::Symplectic);
    println!("gauss4 errors {errs:?}, order {p:.3}");
    assert!((3.8..4.3).contains(&p), "order {p}");
}

/// Errors and step counts of an adaptive method on one Kepler period for a range of
/// tolerances; the slope of error against steps estimates the order.
fn adaptive_order(kind: IntegratorKind, rtols: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
    let t_end = 2.0 * std::f64::consts::PI;
    let (mut errs, mut steps) = (vec![], vec![]);
    for &rtol in rtols {
        let (e, s) = kepler_run(kind, &opts(rtol, rtol * 1e-2, 1.0), t_end);
        errs.push(e);
        steps.push(s as f64);
    }
    for w in errs.windows(2) {
        assert!(w[1] < w[0], "{kind}: error must shrink with rtol: {errs:?}");
    }
    (-log_slope(&steps, &errs), errs, steps)
}

#[test]
fn rk45_error_shrinks_with_rtol() {
    let rtols = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
    let (p, errs, steps) = adaptive_order(IntegratorKind::Rk45, &rtols);
    println!("rk45 errors {errs:?} steps {steps:?}, order {p:.3}");
    // Order 5 (local extrapolation): the window excludes the embedded order 4 a
    // propagation of the wrong solution would show; the tolerance-driven step
    // sizes put the measured slope a little above 5 (5.47 here).
    assert!((4.8..5.8).contains(&p), "order {p}");
    assert!(errs[rtols.len() - 1] < 1e-7);
}

#[test]
fn rk853_error_shrinks_with_rtol() {
    let rtols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12];
    let (p, errs, steps) = adaptive_order(IntegratorKind::Rk853, &rtols);
    println!("dop853 errors {errs:?} steps {steps:?}, order {p:.3}");
    assert!((7.0..9.5).contains(&p), "order {p}");
    assert!(errs[rtols.len() - 1] < 1e-9);
    // Fewer steps than Dormand-Prince 5(4) at every tolerance from 1e-6 down.
    let (_, errs5, steps5) = adaptive_order(IntegratorKind::Rk45, &rtols[1..]);
    for i in 0..steps5.len() {
        assert!(steps[i + 1] < steps5[i], "rtol {}: {} vs rk45 {}", rtols[i + 1], steps[i + 1], steps5[i]);
        println!("rtol {:e}: dop853 {} steps err {:.2e}, rk45 {} steps err {:.2e}", rtols[i + 1], steps[i + 1], errs[i + 1], steps5[i], errs5[i]);
    }
}

/// The harmonic oscillator `x'' = -x`, `y = [x, x']`: exact `[cos t, -sin t]`.
struct Harmonic;
impl OdeSystem for Harmonic {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) {
        f[0] = y[1];
        f[1] = -y[0];
    }
}

/// Global error of the harmonic oscillator after one period in `n` steps of
/// exactly `h = 2 pi / n` (tolerances so loose that every step is accepted, the
/// largest step `h` setting its size; the target of each call is the next
/// multiple of h, so the short first steps of the automatic start stay inside
/// the first one).
fn fixed_h_error(kind: IntegratorKind, n: usize) -> f64 {
    let t_end = 2.0 * std::f64::consts::PI;
    let h = t_end / n as f64;
    let o = IntegratorOptions { rtol: 1e3, atol: 1e3, max_step: Some(h), ..Default::default() };
    let mut it = AnyIntegrator::new(kind, 2, &o).unwrap();
    let (mut t, mut y) = (0.0, vec![1.0, 0.0]);
    for k in 1..=n {
        let target = if k == n { t_end } else { k as f64 * h };
        it.integrate_to(&mut Harmonic, &mut t, &mut y, target).unwrap();
    }
    assert!(it.stats().steps < n as u64 + 10);
    max_diff(&y, &[t_end.cos(), -t_end.sin()])
}

#[test]
fn rk853_converges_with_order_8() {
    let ns = [10.0, 14.0, 20.0, 28.0];
    let errs: Vec<f64> = ns.iter().map(|&n| fixed_h_error(IntegratorKind::Rk853, n as usize)).collect();
    let p = -log_slope(&ns, &errs);
    println!("dop853 fixed-step errors {errs:?}, order {p:.3}");
    assert!((7.6..8.6).contains(&p), "order {p}");
    // Dormand-Prince 5(4) in the same steps: order 5, and far larger errors.
    let errs5: Vec<f64> = ns.iter().map(|&n| fixed_h_error(IntegratorKind::Rk45, n as usize)).collect();
    let p5 = -log_slope(&ns, &errs5);
    println!("dopri5 fixed-step errors {errs5:?}, order {p5:.3}");
    assert!((4.6..5.6).contains(&p5), "rk45 order {p5}");
}

#[test]
fn implicit_error_shrinks_with_rtol() {
    let rtols = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9];
    let (p, errs, steps) = adaptive_order(IntegratorKind::Implicit, &rtols);
    println!("sdirk4 errors {errs:?} steps {steps:?}, order {p:.3}");
    // Order 4; the window excludes the embedded order 3 (measured 4.26).
    assert!((3.7..4.6).contains(&p), "order {p}");
    assert!(errs[rtols.len() - 1] < 1e-6);
}

#[test]
fn implicit_converges_with_order_4_in_fixed_steps() {
    // SDIRK4 in steps of exactly h on the harmonic oscillator (linear: Newton
    // solves each stage exactly, so the error is the method's alone).
    let ns = [20.0, 28.0, 40.0, 56.0, 80.0];
    let errs: Vec<f64> = ns.iter().map(|&n| fixed_h_error(IntegratorKind::Implicit, n as usize)).collect();
    let p = -log_slope(&ns, &errs);
    println!("sdirk4 fixed-step errors {errs:?}, order {p:.3}");
    assert!((3.8..4.3).contains(&p), "order {p}");
}

// ---------------------------------------------------------------- dense output

/// Largest dense-output error at interior points of every step over one period,
/// and the largest error at the step ends.
fn dense_errors(kind: IntegratorKind, o: &IntegratorOptions) -> (f64, f64) {
    let mut it = AnyIntegrator::new(kind, 4, o).unwrap();
    let (mut t, mut y) = (0.0, kepler_y0());
    let t_end = 2.0 * std::f64::consts::PI;
    let (mut dense, mut ends) = (0.0f64, 0.0f64);
    let mut out = [0.0; 4];
    while t < t_end {
        it.step(&mut Kepler, &mut t, &mut y, t_end).unwrap();
        let t0 = it.t_prev();
        assert!(t0 < t);
        for th in [0.0, 0.25, 0.5, 0.75, 1.0] {
            let tq = t0 + th * (t - t0);
            it.try_interpolate(tq, &mut out).unwrap();
            dense = dense.max(max_diff(&out, &kepler_exact(tq)));
        }
        it.try_interpolate(t, &mut out).unwrap();
        assert!(
            max_diff(&out, &y) < 1e-13,
            "{kind}: dense output must end at y"
        );
        ends = ends.max(max_diff(&y, &kepler_exact(t)));
    }
    (dense, ends)
}

#[test]
fn fixed_step_dense_output_is_fourth_order() {
    for kind in [IntegratorKind::Rk4, IntegratorKind::Symplectic] {
        let dt = 2.0 * std::f64::consts::PI / 400.0;
        let (d1, e1) = dense_errors(kind, &opts(1e-8, 1e-10, dt));
        let (d2, e2) = dense_errors(kind, &opts(1e-8, 1e-10, dt / 2.0));
        println!("{kind}: dense {d1:.3e} -> {d2:.3e}, ends {e1:.3e} -> {e2:.3e}");
        assert!(d1 / d2 > 12.0, "{kind}: dense error ratio {}", d1 / d2);
        assert!(
            d1 < 3.0 * e1 + 1e-12,
            "{kind}: dense error {d1} vs step ends {e1}"
        );
    }
}

#[test]
fn adaptive_dense_output_matches_exact_solution() {
    for kind in [IntegratorKind::Rk45, IntegratorKind::Implicit, IntegratorKind::Rk853] {
        let (d, e) = dense_errors(kind, &opts(1e-8, 1e-10, 1.0));
        println!("{kind}: dense {d:.3e}, ends {e:.3e}");
        assert!(
            d < 3.0 * e + 1e-9,
            "{kind}: dense error {d} vs step ends {e}"
        );
        assert!(d < 1e-5, "{kind}: dense error {d}");
    }
}

/// Error of the dense output at `theta h` after one step of size `h` from the exact
/// initial state (huge tolerances make the adaptive method take the step whole).
fn one_step_dense_error(kind: IntegratorKind, h: f64) -> f64 {
    let o = if kind.is_adaptive() {
        opts(1e3, 1e3, 1.0)
    } else {
        opts(1e-8, 1e-10, h)
    };
    let mut it = AnyIntegrator::new(kind, 4, &o).unwrap();
    let (mut t, mut y) = (0.0, kepler_y0());
    it.step(&mut Kepler, &mut t, &mut y, h).unwrap();
    assert_eq!((t, it.stats().steps), (h, 1));
    let mut out = [0.0; 4];
    [0.3, 0.5, 0.8]
        .iter()
        .map(|th| {
            it.try_interpolate(th * h, &mut out).unwrap();
            max_diff(&out, &kepler_exact(th * h))
        })
        .fold(0.0, f64::max)
}

#[test]
fn dense_output_local_order() {
    // Local dense error O(h^5) for DOPRI5's 4th-order extension, O(h^4) for Hermite,
    // O(h^8) for DOP853's 7th-order one.
    for (kind, order) in [
        (IntegratorKind::Rk853, 8.0),
        (IntegratorKind::Rk45, 5.0),
        (IntegratorKind::Rk4, 4.0),
        (IntegratorKind::Symplectic, 4.0),
    ] {
        // DOP853 reaches rounding below h = 0.05.
        let hs = if kind == IntegratorKind::Rk853 { [0.08, 0.056, 0.04, 0.028] } else { [0.04, 0.02, 0.01, 0.005] };
        let errs: Vec<f64> = hs.iter().map(|&h| one_step_dense_error(kind, h)).collect();
        let p = log_slope(&hs, &errs);
        println!("{kind}: one-step dense errors {errs:?}, local order {p:.3}");
        assert!(
            (p - order).abs() < 0.35,
            "{kind}: local dense order {p}, expected {order}"
        );
    }
}

#[test]
fn systems_may_be_trait_objects() {
    let mut it =
        AnyIntegrator::new(IntegratorKind::Rk45, 4, &IntegratorOptions::default()).unwrap();
    let mut kepler = Kepler;
    let sys: &mut dyn OdeSystem = &mut kepler;
    let (mut t, mut y) = (0.0, kepler_y0());
    it.integrate_to(sys, &mut t, &mut y, 1.0).unwrap();
    assert!(max_diff(&y, &kepler_exact(1.0)) < 1e-7);
}

// ---------------------------------------------------------------- stiff problems

/// Prothero–Robinson-type linear stiff system `y' = M (y - phi(t)) + phi'(t)` with
/// exact solution `phi`; `M` has the eigenvalue -1e6, an undamped oscillation
/// +-1e5 i, and a lightly damped one -10 +- 1e6 i (a stiff beam mode).
struct StiffLinear;

fn phi(t: f64) -> [f64; 5] {
    [
        t.sin(),
        t.cos(),
        (2.0 * t).sin(),
        (0.5 * t).cos(),
        (-t).exp(),
    ]
}

fn phi_dot(t: f64) -> [f64; 5] {
    [
        t.cos(),
        -t.sin(),
        2.0 * (2.0 * t).cos(),
        -0.5 * (0.5 * t).sin(),
        -(-t).exp(),
    ]
}

impl OdeSystem for StiffLinear {
    fn dim(&self) -> usize {
        5
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) {
        let (p, pd) = (phi(t), phi_dot(t));
        let d: [f64; 5] = std::array::from_fn(|i| y[i] - p[i]);
        f[0] = -1e6 * d[0];
        f[1] = 1e5 * d[2];
        f[2] = -1e5 * d[1];
        f[3] = -10.0 * d[3] + 1e6 * d[4];
        f[4] = -1e6 * d[3] - 10.0 * d[4];
        for i in 0..5 {
            f[i] += pd[i];
        }
    }
}

#[test]
fn implicit_handles_stiff_oscillatory_system() {
    let o = opts(1e-6, 1e-8, 1.0);
    let mut imp = AnyIntegrator::new(IntegratorKind::Implicit, 5, &o).unwrap();
    let (mut t, mut y) = (0.0, phi(0.0).to_vec());
    imp.integrate_to(&mut StiffLinear, &mut t, &mut y, 10.0)
        .unwrap();
    let err = max_diff(&y, &phi(10.0));
    let si = imp.stats();
    println!("implicit over [0, 10]: error {err:.3e}, {si:?}");
    assert!(err < 1e-5, "error {err}");
    assert!(si.steps < 1500, "{si:?}");
    assert!(
        si.jacobians <= 3,
        "a linear system needs one Jacobian: {si:?}"
    );

    // The explicit method, limited by stability, on 1/1000 of the interval.
    let mut rk = AnyIntegrator::new(IntegratorKind::Rk45, 5, &o).unwrap();
    let (mut t, mut y) = (0.0, phi(0.0).to_vec());
    rk.integrate_to(&mut StiffLinear, &mut t, &mut y, 0.01)
        .unwrap();
    let sr = rk.stats();
    println!(
        "rk45 over [0, 0.01]: error {:.3e}, {sr:?}",
        max_diff(&y, &phi(0.01))
    );
    // Steps per unit time differ by more than three orders of magnitude.
    assert!(
        sr.steps * 1000 > 1000 * si.steps,
        "rk45 {sr:?} vs implicit {si:?}"
    );
}

/// Robertson's chemical kinetics (Hairer–Wanner II, §IV.1).
struct Robertson;

impl OdeSystem for Robertson {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) {
        let r1 = 0.04 * y[0];
        let r2 = 1e4 * y[1] * y[2];
        let r3 = 3e7 * y[1] * y[1];
        f[0] = -r1 + r2;
        f[1] = r1 - r2 - r3;
        f[2] = r3;
    }
}

#[test]
fn implicit_solves_robertson() {
    let t_end = 40.0;
    let mut imp =
        AnyIntegrator::new(IntegratorKind::Implicit, 3, &opts(1e-7, 1e-10, 10.0)).unwrap();
    let (mut t, mut y) = (0.0, vec![1.0, 0.0, 0.0]);
    imp.integrate_to(&mut Robertson, &mut t, &mut y, t_end)
        .unwrap();
    let si = imp.stats();

    let mut rk = AnyIntegrator::new(IntegratorKind::Rk45, 3, &opts(1e-10, 1e-14, 10.0)).unwrap();
    let (mut t, mut yr) = (0.0, vec![1.0, 0.0, 0.0]);
    rk.integrate_to(&mut Robertson, &mut t, &mut yr, t_end)
        .unwrap();
    let sr = rk.stats();
    println!("robertson y(40): implicit {y:?} {si:?}\n                 rk45     {yr:?} {sr:?}");
    // Reference y(40) of Hairer–Wanner's test set: 0.7158271, 9.185535e-6, 0.2841637.
    let reference = [0.715_827_068_7, 9.185_534_765e-6, 0.284_163_745_7];
    for i in 0..3 {
        assert!(
            (y[i] - reference[i]).abs() < 1e-6 * reference[i] + 1e-10,
            "implicit y[{i}] = {}",
            y[i]
        );
        assert!(
            (yr[i] - reference[i]).abs() < 1e-6 * reference[i] + 1e-12,
            "rk45 y[{i}] = {}",
            yr[i]
        );
    }
    assert!((y.iter().sum::<f64>() - 1.0).abs() < 1e-10);
    assert!(sr.steps > 100 * si.steps, "rk45 {sr:?} vs implicit {si:?}");
}

// ---------------------------------------------------------------- symplectic

/// Non-separable Hamiltonian `H = p^2 / (2 m(q)) + q^2 / 2`, `m(q) = 1 + q^2 / 2`.
struct VariableMass;

fn vm_energy(y: &[f64]) -> f64 {
    let (q, p) = (y[0], y[1]);
    p * p / (2.0 * (1.0 + 0.5 * q * q)) + 0.5 * q * q
}

impl OdeSystem for VariableMass {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) {
        let (q, p) = (y[0], y[1]);
        let m = 1.0 + 0.5 * q * q;
        f[0] = p / m;
        f[1] = -q + p * p * q / (2.0 * m * m);
    }
}

/// Max |H - H0| over the first and the last tenth of `steps` steps of size `dt`.
fn energy_drift(kind: IntegratorKind, dt: f64, steps: usize) -> (f64, f64) {
    let mut it = AnyIntegrator::new(kind, 2, &opts(1e-8, 1e-10, dt)).unwrap();
    let (mut t, mut y) = (0.0, vec![1.0, 0.5]);
    let h0 = vm_energy(&y);
    let (mut first, mut last) = (0.0f64, 0.0f64);
    for k in 0..steps {
        it.step(&mut VariableMass, &mut t, &mut y, f64::MAX)
            .unwrap();
        let e = (vm_energy(&y) - h0).abs();
        if k < steps / 10 {
            first = first.max(e);
        } else if k >= steps - steps / 10 {
            last = last.max(e);
        }
    }
    (first, last)
}

#[test]
fn gauss_legendre_energy_error_is_bounded_while_rk4_drifts() {
    let (dt, steps) = (0.2, 50_000);
    let (g1, g2) = energy_drift(IntegratorKind::Symplectic, dt, steps);
    let (r1, r2) = energy_drift(IntegratorKind::Rk4, dt, steps);
    println!("energy error first/last tenth: gauss4 {g1:.3e} / {g2:.3e}, rk4 {r1:.3e} / {r2:.3e}");
    assert!(g2 < 1.2 * g1 + 1e-13, "gauss4 drifts: {g1} -> {g2}");
    assert!(r2 > 5.0 * r1, "rk4 expected to drift: {r1} -> {r2}");
    assert!(g2 < r2);
}

// ---------------------------------------------------------------- landing, reset

#[test]
fn steps_land_exactly_on_t_end() {
    for kind in IntegratorKind::ALL {
        let mut it = AnyIntegrator::new(kind, 4, &opts(1e-6, 1e-9, 0.3)).unwrap();
        let (mut t, mut y) = (0.0, kepler_y0());
        let mut n = 0;
        while t < 1.0 {
            it.step(&mut Kepler, &mut t, &mut y, 1.0).unwrap();
            assert!(t <= 1.0);
            n += 1;
        }
        assert_eq!(t, 1.0, "{kind}");
        if !kind.is_adaptive() {
            assert_eq!(n, 4, "{kind}: 0.3, 0.6, 0.9, 1.0");
            assert!((it.t_prev() - 0.9).abs() < 1e-15);
        }
    }
}

#[test]
fn long_fixed_step_runs_leave_no_sliver_step() {
    // 0.05 is not a binary fraction: t accumulates rounding over 20,000 steps.
    for kind in [IntegratorKind::Rk4, IntegratorKind::Symplectic] {
        let mut it = AnyIntegrator::new(kind, 2, &opts(1e-8, 1e-10, 0.05)).unwrap();
        let (mut t, mut y) = (0.0, vec![0.0, 0.0]);
        it.integrate_to(&mut Held { u: [1.0, 2.0] }, &mut t, &mut y, 1000.0)
            .unwrap();
        assert_eq!((t, it.stats().steps), (1000.0, 20_000), "{kind}");
    }
}

#[test]
fn short_intervals_land_exactly_and_stay_accurate() {
    // Many intervals shorter than dt, as in a zero-order-hold control loop.
    for kind in IntegratorKind::ALL {
        let mut it = AnyIntegrator::new(kind, 4, &opts(1e-9, 1e-12, 0.01)).unwrap();
        let (mut t, mut y) = (0.0, kepler_y0());
        for k in 1..=1000 {
            let t_end = k as f64 * 1e-3;
            it.integrate_to(&mut Kepler, &mut t, &mut y, t_end).unwrap();
            assert_eq!(t, t_end, "{kind}");
        }
        let err = max_diff(&y, &kepler_exact(1.0));
        assert!(err < 1e-8, "{kind}: {err}");
    }
}

/// `y' = u` with `u` held piecewise constant: every method is exact on it, provided
/// `reset` drops the stale derivative when `u` jumps.
struct Held {
    u: [f64; 2],
}

impl OdeSystem for Held {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, _y: &[f64], f: &mut [f64]) {
        f.copy_from_slice(&self.u);
    }
}

#[test]
fn reset_drops_the_cached_derivative() {
    for kind in IntegratorKind::ALL {
        let mut it = AnyIntegrator::new(kind, 2, &opts(1e-8, 1e-10, 0.1)).unwrap();
        let mut sys = Held { u: [1.0, -2.0] };
        let (mut t, mut y) = (0.0, vec![0.0, 0.0]);
        it.integrate_to(&mut sys, &mut t, &mut y, 1.0).unwrap();
        let before = it.stats().rhs_evals;
        sys.u = [3.0, 0.5];
        it.reset();
        it.integrate_to(&mut sys, &mut t, &mut y, 2.0).unwrap();
        assert!(it.stats().rhs_evals > before, "{kind}");
        assert!(max_diff(&y, &[4.0, -1.5]) < 1e-12, "{kind}: {y:?}");
        // The dense output of the last step survives a reset.
        it.reset();
        let mut out = [0.0; 2];
        let tm = 0.5 * (it.t_prev() + t);
        it.try_interpolate(tm, &mut out).unwrap();
        assert!(
            max_diff(&out, &[1.0 + 3.0 * (tm - 1.0), -2.0 + 0.5 * (tm - 1.0)]) < 1e-12,
            "{kind}"
        );
    }
}

#[test]
fn fsal_is_reused_only_at_the_step_end() {
    let o = opts(1e-8, 1e-10, 0.1);
    let mut it = Rk4::new(2, &o).unwrap();
    let mut sys = Held { u: [1.0, 1.0] };
    let (mut t, mut y) = (0.0, vec![0.0, 0.0]);
    it.step(&mut sys, &mut t, &mut y, 1.0).unwrap();
    let e1 = it.stats().rhs_evals;
    it.step(&mut sys, &mut t, &mut y, 1.0).unwrap();
    assert_eq!(it.stats().rhs_evals - e1, 4, "FSAL: 4 evaluations per step");
    // A state moved by the caller (an impact) is noticed without reset.
    y[0] += 1.0;
    let e2 = it.stats().rhs_evals;
    it.step(&mut sys, &mut t, &mut y, 1.0).unwrap();
    assert_eq!(it.stats().rhs_evals - e2, 5);
}

// ---------------------------------------------------------------- error paths

#[test]
fn wrong_lengths_and_intervals_are_invalid_input() {
    let o = IntegratorOptions::default();
    for kind in IntegratorKind::ALL {
        let mut it = AnyIntegrator::new(kind, 4, &o).unwrap();
        assert_eq!(it.kind(), kind);
        assert_eq!(it.dim(), 4);
        let mut t = 0.0;
        let mut short = vec![1.0; 3];
        let invalid =
            |r: Result<(), IntegrateError>| matches!(r, Err(IntegrateError::InvalidInput(_)));
        assert!(
            invalid(it.step(&mut Kepler, &mut t, &mut short, 1.0)),
            "{kind}"
        );
        let mut y = kepler_y0();
        assert!(
            invalid(it.step(&mut Held { u: [0.0; 2] }, &mut t, &mut y, 1.0)),
            "{kind}"
        );
        assert!(invalid(it.step(&mut Kepler, &mut t, &mut y, 0.0)), "{kind}");
        assert!(
            invalid(it.step(&mut Kepler, &mut t, &mut y, f64::NAN)),
            "{kind}"
        );
        assert!(
            invalid(it.integrate_to(&mut Kepler, &mut t, &mut y, -1.0)),
            "{kind}"
        );
        let mut out = [0.0; 4];
        assert!(
            invalid(it.try_interpolate(0.0, &mut out)),
            "{kind}: no step yet"
        );
        it.interpolate(0.0, &mut out);
        assert!(out.iter().all(|v| v.is_nan()));
        it.step(&mut Kepler, &mut t, &mut y, 1.0).unwrap();
        assert!(invalid(it.try_interpolate(t, &mut [0.0; 3])), "{kind}");
        assert!(invalid(it.try_interpolate(t + 1.0, &mut out)), "{kind}");
        y[1] = f64::NAN;
        assert!(matches!(
            it.step(&mut Kepler, &mut t, &mut y, 2.0),
            Err(IntegrateError::NonFinite { .. })
        ));

        for bad in [
            IntegratorOptions {
                rtol: 0.0,
                ..o.clone()
            },
            IntegratorOptions {
                atol: -1.0,
                ..o.clone()
            },
            IntegratorOptions {
                dt: 0.0,
                ..o.clone()
            },
            IntegratorOptions {
                dt: f64::INFINITY,
                ..o.clone()
            },
            IntegratorOptions {
                h_min: -1.0,
                ..o.clone()
            },
        ] {
            assert!(
                matches!(
                    AnyIntegrator::new(kind, 4, &bad),
                    Err(IntegrateError::InvalidInput(_))
                ),
                "{kind} {bad:?}"
            );
        }
        assert!(matches!(
            AnyIntegrator::new(kind, 0, &o),
            Err(IntegrateError::InvalidInput(_))
        ));
    }
}

/// `y' = y^2`, `y(0) = 1`: `y = 1 / (1 - t)` blows up at `t = 1`.
struct BlowUp;

impl OdeSystem for BlowUp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) {
        f[0] = y[0] * y[0];
    }
}

#[test]
fn blow_up_is_an_error_not_a_panic() {
    for kind in IntegratorKind::ALL {
        let mut it = AnyIntegrator::new(kind, 1, &opts(1e-8, 1e-10, 1e-3)).unwrap();
        let (mut t, mut y) = (0.0, vec![1.0]);
        let r = it.integrate_to(&mut BlowUp, &mut t, &mut y, 2.0);
        println!("{kind}: {r:?} at t = {t}, y = {y:?}, {:?}", it.stats());
        match r {
            Err(IntegrateError::NonFinite { .. } | IntegrateError::StepSizeTooSmall { .. }) => {}
            Err(IntegrateError::NewtonFailed { .. }) if kind == IntegratorKind::Symplectic => {}
            other => panic!("{kind}: {other:?}"),
        }
        assert!(
            t < 1.01 && y[0].is_finite(),
            "{kind}: state left as before the failed step"
        );
    }
}

// ---------------------------------------------------------------- names

#[test]
fn kinds_parse_and_print() {
    for kind in IntegratorKind::ALL {
        assert_eq!(kind.name().parse::<IntegratorKind>(), Ok(kind));
        assert_eq!(
            kind.method().to_uppercase().parse::<IntegratorKind>(),
            Ok(kind)
        );
        assert_eq!(kind.to_string(), kind.name());
    }
    let names: Vec<&str> = IntegratorKind::ALL.iter().map(|k| k.name()).collect();
    assert_eq!(names, ["rk45", "rk4", "implicit", "symplectic", "rk853"]);
    assert_eq!(Sdirk4::NAME, "sdirk4");
    assert_eq!(Rk853::NAME, "dop853");
    assert_eq!(GaussLegendre4::NAME, "gauss4");
    assert!(" implicit ".parse::<IntegratorKind>().is_ok());
    assert!(matches!("euler".parse::<IntegratorKind>(), Err(UnknownIntegrator(n)) if n == "euler"));
}
