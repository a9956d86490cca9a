//! Free motion of the flexible arm (no torque, no damping, no surface): energy
//! conservation by each integrator, agreement between integrators, and convergence
//! in the number of assumed modes.

use flexarm::integrate::{AnyIntegrator, IntegratorKind, IntegratorOptions, OdeSystem};
use flexarm::model::{ArmParams, Model};
use flexarm::sim::{Plant, Simulator};

/// Joint rates and a deflection that excite both joints and both modes.
fn initial(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = vec![0.0; 2 + n];
    let mut ad = vec![0.0; 2 + n];
    a[0] = 1.5;
    a[1] = 0.4;
    ad[0] = 0.5;
    ad[1] = -0.3;
    a[2] = 2e-3;
    if n > 1 {
        a[3] = -1e-4;
        ad[3] = 1e-2;
    }
    (a, ad)
}

fn simulate(kind: IntegratorKind, opts: IntegratorOptions, n: usize, duration: f64, log_period: f64) -> Simulator {
    let model = Model::new(ArmParams::choi1998(n)).unwrap();
    let (a, ad) = initial(n);
    let mut sim = Simulator::from_parts(model, kind, &opts, &a, &ad, duration, 0.01, log_period).unwrap();
    sim.run().unwrap();
    sim
}

fn max_relative_drift(energy: &[f64]) -> f64 {
    let e0 = energy[0];
    energy.iter().map(|e| ((e - e0) / e0).abs()).fold(0.0, f64::max)
}

#[test]
fn rk45_conserves_the_hamiltonian_over_10_s() {
    // The modal coordinates are ~1e-4 m and their momenta ~1e-3 kg m/s, so the
    // absolute tolerance, not rtol, sets their accuracy: it is set well below them.
    let opts = IntegratorOptions { rtol: 1e-10, atol: 1e-14, dt: 0.01, ..Default::default() };
    let sim = simulate(IntegratorKind::Rk45, opts, 2, 10.0, 0.01);
    let log = sim.log();
    assert_eq!(log.len(), 1001);
    assert!((log.t[1000] - 10.0).abs() < 1e-12);
    let drift = max_relative_drift(&log.energy);
    println!("rk45 rtol 1e-10 atol 1e-14: max |H - H0| / H0 over 10 s = {drift:.3e}");
    assert!(drift < 1e-8, "drift {drift:e}");
    // The beam really vibrates: the tip deflection changes sign.
    let (lo, hi) = log.tip_deflection.iter().fold((0.0f64, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(lo < -1e-3 && hi > 1e-3, "tip deflection range {lo} .. {hi}");

    // The drift is integration error, not model error: it falls with the tolerances.
    let loose = IntegratorOptions { rtol: 1e-8, atol: 1e-12, dt: 0.01, ..Default::default() };
    let drift_loose = max_relative_drift(&simulate(IntegratorKind::Rk45, loose, 2, 10.0, 0.01).log().energy);
    println!("rk45 rtol 1e-8 atol 1e-12: max |H - H0| / H0 over 10 s = {drift_loose:.3e}");
    assert!(drift_loose > 10.0 * drift, "{drift_loose:e} vs {drift:e}");
}

#[test]
fn rk853_conserves_the_hamiltonian_over_10_s_with_fewer_evaluations() {
    // As rk45_conserves_the_hamiltonian_over_10_s, with DOP853 at the same tight
    // tolerances, its steps uncut (no control periods, no largest step).
    let model = Model::new(ArmParams::choi1998(2)).unwrap();
    let (a, ad) = initial(2);
    let run = |kind, rtol: f64, atol: f64| {
        let opts = IntegratorOptions { rtol, atol, max_step: Some(f64::INFINITY), ..Default::default() };
        let mut sim = Simulator::from_parts(model.clone(), kind, &opts, &a, &ad, 10.0, 0.01, 0.01).unwrap();
        sim.set_free_running(true).unwrap();
        sim.run().unwrap();
        sim
    };
    let sim = run(IntegratorKind::Rk853, 1e-10, 1e-14);
    let log = sim.log();
    assert_eq!(log.len(), 1001);
    let drift = max_relative_drift(&log.energy);
    let evals = sim.stats().integrator.rhs_evals;
    println!("dop853 rtol 1e-10 atol 1e-14: max |H - H0| / H0 over 10 s = {drift:.3e}, {evals} evaluations");
    assert!(drift < 1e-8, "drift {drift:e}");
    // The drift is integration error: it falls with the tolerances.
    let tight = run(IntegratorKind::Rk853, 1e-12, 1e-16);
    let drift_tight = max_relative_drift(&tight.log().energy);
    println!("dop853 rtol 1e-12 atol 1e-16: {drift_tight:.3e}, {} evaluations", tight.stats().integrator.rhs_evals);
    assert!(drift_tight < 0.1 * drift, "{drift_tight:e} vs {drift:e}");
    // Where the 8th order pays: rk45 needs more evaluations for the same tolerance.
    let rk45 = run(IntegratorKind::Rk45, 1e-10, 1e-14);
    let evals45 = rk45.stats().integrator.rhs_evals;
    println!("rk45 rtol 1e-10 atol 1e-14: {:.3e}, {evals45} evaluations", max_relative_drift(&rk45.log().energy));
    assert!(evals < evals45, "{evals} vs rk45 {evals45}");
}

#[test]
fn symplectic_keeps_the_hamiltonian_bounded_over_100_s() {
    let opts = IntegratorOptions { dt: 1e-3, ..Default::default() };
    let sim = simulate(IntegratorKind::Symplectic, opts, 2, 100.0, 0.05);
    let e = &sim.log().energy;
    let e0 = e[0];
    let tenth = e.len() / 10;
    let err = |s: &[f64]| s.iter().map(|x| ((x - e0) / e0).abs()).fold(0.0, f64::max);
    let (first, last) = (err(&e[..tenth]), err(&e[e.len() - tenth..]));
    println!("symplectic dt 1e-3: max rel. energy error first 10 s {first:.3e}, last 10 s {last:.3e}");
    // Bounded: no secular growth from the first tenth to the last.
    assert!(last < 2.0 * first.max(1e-12), "energy error grew from {first:e} to {last:e}");
    assert!(last < 1e-5, "energy error {last:e}");
}

#[test]
fn integrators_agree_on_the_final_state() {
    let runs = [
        (IntegratorKind::Rk45, IntegratorOptions { rtol: 1e-11, atol: 1e-13, dt: 0.01, ..Default::default() }),
        (IntegratorKind::Rk4, IntegratorOptions { dt: 2e-5, ..Default::default() }),
        (IntegratorKind::Implicit, IntegratorOptions { rtol: 1e-10, atol: 1e-12, dt: 0.01, ..Default::default() }),
        (IntegratorKind::Symplectic, IntegratorOptions { dt: 5e-5, ..Default::default() }),
    ];
    let finals: Vec<Vec<f64>> = runs
        .iter()
        .map(|(k, o)| simulate(*k, o.clone(), 2, 2.0, 0.01).a().to_vec())
        .collect();
    let reference = &finals[0];
    for ((kind, _), a) in runs.iter().zip(&finals) {
        let dtheta = (0..2).map(|i| (a[i] - reference[i]).abs()).fold(0.0, f64::max);
        let dq = (2..4).map(|i| (a[i] - reference[i]).abs()).fold(0.0, f64::max);
        println!("{}: |d theta| = {dtheta:.2e} rad, |d q| = {dq:.2e} m", kind.name());
        assert!(dtheta < 1e-8, "{}: theta differs by {dtheta:e}", kind.name());
        // Relative to the 2 mm initial deflection: agreement to 1e-6 of it.
        assert!(dq < 1e-6 * 2e-3, "{}: q differs by {dq:e}", kind.name());
    }
}

/// The plant driven by a half-sine torque pulse on both joints for the first 0.1 s.
struct Pulsed(Plant);

impl OdeSystem for Pulsed {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        let s = if t < 0.1 { (std::f64::consts::PI * t / 0.1).sin() } else { 0.0 };
        self.0.tau = [2.0 * s, -0.3 * s];
        self.0.rhs(t, y, dydt);
    }
}

/// Tip deflection at t = 0.2 .. 1.0 s (every 0.1 s) after the pulse, for n modes.
fn pulse_response(n: usize) -> Vec<f64> {
    let model = Model::new(ArmParams::choi1998(n)).unwrap();
    let d = model.dof();
    let mut sys = Pulsed(Plant::new(model));
    let opts = IntegratorOptions { rtol: 1e-10, atol: 1e-13, dt: 1e-3, ..Default::default() };
    let mut integ = AnyIntegrator::new(IntegratorKind::Implicit, 2 * d, &opts).unwrap();
    let mut y = vec![0.0; 2 * d];
    y[0] = 1.5;
    let mut t = 0.0;
    let mut out = Vec::new();
    // Land exactly on the pulse's end, where the torque has a kink.
    for t_end in [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0] {
        while t < t_end {
            integ.step(&mut sys, &mut t, &mut y, t_end).unwrap();
        }
        if t_end > 0.15 {
            out.push(sys.0.model.tip_deflection(&y[..d]));
        }
    }
    out
}

#[test]
fn tip_response_converges_in_mode_count() {
    // Against a reference with many more modes (12): the error of n modes must fall
    // with n, at a rate (a power of n, fitted) that an assumed-modes series of a
    // smooth load shows, down to a small fraction of the response.
    let ns = [2usize, 4, 6, 8];
    let reference = pulse_response(12);
    let responses: Vec<Vec<f64>> = ns.iter().map(|&n| pulse_response(n)).collect();
    let err: Vec<f64> = responses
        .iter()
        .map(|r| r.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
        .collect();
    let peak = reference.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // Fitted order: slope of log(error) against log(n).
    let lx: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
    let le: Vec<f64> = err.iter().map(|e| e.ln()).collect();
    let (mx, me) = (lx.iter().sum::<f64>() / 4.0, le.iter().sum::<f64>() / 4.0);
    let order = -lx.iter().zip(&le).map(|(x, e)| (x - mx) * (e - me)).sum::<f64>() / lx.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    println!("peak tip deflection {peak:.4e} m; max error against 12 modes, n = {ns:?}: {err:?}; fitted order {order:.2}");
    assert!(peak > 1e-4, "the pulse should bend the beam");
    assert!(err.windows(2).all(|w| w[1] < w[0]), "errors must shrink with n: {err:?}");
    // Measured: 2.8e-4, 3.9e-5, 1.8e-5, 7.6e-6 m against a 2.0e-4 m peak, order 2.5.
    // Mostly phase: each added mode lowers the coupled arm's first frequency a
    // little (see `coupled_frequencies_converge_from_above`), so the 2-mode error
    // exceeds the peak itself while 8 modes are within 4 % of it.
    assert!(order > 2.0, "convergence order in n {order}");
    assert!(err[3] < 0.1 * peak, "8 modes not converged: {:e} vs peak {peak:e}", err[3]);
}

fn simulate_params(params: ArmParams, duration: f64) -> Simulator {
    let n = params.link2.modes;
    let model = Model::new(params).unwrap();
    let (a, ad) = initial(n);
    let opts = IntegratorOptions { rtol: 1e-10, atol: 1e-14, dt: 0.01, ..Default::default() };
    let mut sim = Simulator::from_parts(model, IntegratorKind::Rk45, &opts, &a, &ad, duration, 0.01, 0.01).unwrap();
    sim.run().unwrap();
    sim
}

#[test]
fn gravity_in_a_vertical_plane_conserves_energy_and_swings_the_arm() {
    let mut params = ArmParams::choi1998(2);
    params.gravity = 9.81;
    let sim = simulate_params(params, 5.0);
    let log = sim.log();
    // H includes the gravitational potential, so it stays constant while the arm
    // swings: the total energy is checked, not just the elastic part.
    let e = &log.energy;
    let scale = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / scale;
    println!("gravity: max |H - H0| / max|H| over 5 s = {drift:.3e}");
    assert!(drift < 1e-8, "{drift:e}");
    // Starting near the top (theta1 = 1.5 rad), the arm falls: theta1 changes by
    // far more than the 2.5 rad of the gravity-free run's initial rate alone.
    let th1: Vec<f64> = log.theta.chunks(2).map(|c| c[0]).collect();
    let swing = th1.iter().fold(0.0f64, |m, x| m.max((x - th1[0]).abs()));
    assert!(swing > 3.0, "theta1 swing {swing}");
}

#[test]
fn modal_damping_only_removes_energy() {
    // dH/dt = -q_dot^T D q_dot <= 0 without torque.
    let mut params = ArmParams::choi1998(3);
    params.damping_ratio = 0.02;
    let sim = simulate_params(params, 3.0);
    let e = &sim.log().energy;
    for w in e.windows(2) {
        assert!(w[1] <= w[0] * (1.0 + 1e-12), "energy rose: {} -> {}", w[0], w[1]);
    }
    // The strain energy of the 2 mm bend (about 5e-4 J) is dissipated; the rigid
    // rotation's kinetic energy is not.
    let lost = e[0] - e[e.len() - 1];
    println!("damping 0.02: energy {:.6e} -> {:.6e} J", e[0], e[e.len() - 1]);
    assert!(lost > 1e-4 && lost < 2e-3, "lost {lost:e} J");
}

/// Issue 14: without a law (`controller.kind = "none"`) there are no control
/// periods: the integrator's steps are not cut at 1 ms, the log keeps its grid, and
/// the motion is the one a zero-torque law sampled at 1 kHz gives, to the tolerance.
#[test]
fn without_a_law_the_steps_are_not_cut_at_periods() {
    let sc = flexarm::Scenario::parse(include_str!("../benches/paper-free.toml"), None).unwrap();
    let mut free = Simulator::new(&sc).unwrap();
    assert!(free.free_running() && free.period().is_infinite());
    let mut steps = 0;
    while !free.finished() {
        free.step().unwrap();
        steps += 1;
    }
    let fs = free.stats();
    assert_eq!(fs.integrator.steps, steps, "one integrator step per step()");
    // A zero-torque law in the loop: 1 ms periods, steps of at most 1 ms.
    let mut cut = Simulator::with_controller(&sc, flexarm::control::registry::zero_torque()).unwrap();
    assert!(!cut.free_running() && cut.period() == 1e-3);
    let cs = cut.run().unwrap();
    println!("free running: {:?}; cut at periods: {:?}", fs.integrator, cs.integrator);
    assert!(fs.integrator.steps < cs.integrator.steps && fs.integrator.rhs_evals < cs.integrator.rhs_evals);
    let (lf, lc) = (free.log(), cut.log());
    assert_eq!(lf.t, lc.t);
    // The group bound of docs/performance.md: 100 (rtol peak + atol) N, N = f_max
    // duration the periods of the fastest mode (223.6 rad/s over 2 s: 71).
    let n_periods = 223.6 / (2.0 * std::f64::consts::PI) * 2.0;
    let bound = |v: &[f64]| 100.0 * (1e-8 * v.iter().fold(0.0f64, |m, x| m.max(x.abs())) + 1e-10) * n_periods;
    for (name, a, b) in [("theta", &lf.theta, &lc.theta), ("q", &lf.q, &lc.q), ("theta_dot", &lf.theta_dot, &lc.theta_dot)] {
        let diff = max_abs_diff(a, b);
        println!("{name}: {diff:.2e} (bound {:.2e})", bound(b));
        assert!(diff < bound(b), "{name}: {diff:e}");
    }
    // The energy stays conserved to the tolerance.
    assert!(max_relative_drift(&lf.energy) < 1e-6, "{:e}", max_relative_drift(&lf.energy));
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Composite Simpson rule over equally spaced samples (an even number of intervals).
fn simpson(y: &[f64], h: f64) -> f64 {
    let n = y.len() - 1;
    assert!(n % 2 == 0 && n >= 2);
    let odd: f64 = (1..n).step_by(2).map(|i| y[i]).sum();
    let even: f64 = (2..n).step_by(2).map(|i| y[i]).sum();
    h / 3.0 * (y[0] + y[n] + 4.0 * odd + 2.0 * even)
}

#[test]
fn joint_friction_dissipates_exactly_b_theta_dot_squared() {
    // arm.joint_damping = [b1, b2]: the Hamiltonian falls by the work of the
    // friction torques, int (b1 theta1_dot^2 + b2 theta2_dot^2) dt, and by nothing
    // else (no torque, no modal damping). The integral is Simpson's rule over the
    // log at 5 kHz (its error ~ (w h)^4 / 180 ~ 1e-8 of it for the 35 rad/s mode,
    // smaller for the joints' slower motion).
    let mut p = ArmParams::choi1998(2);
    p.joint_damping = [0.3, 0.02];
    p.link2.tip_inertia = 1e-5;
    let model = Model::new(p).unwrap();
    let (a, ad) = initial(2);
    let opts = IntegratorOptions { rtol: 1e-11, atol: 1e-14, dt: 0.01, ..Default::default() };
    let h = 2e-4;
    let mut sim = Simulator::from_parts(model, IntegratorKind::Rk45, &opts, &a, &ad, 2.0, 0.01, h).unwrap();
    sim.run().unwrap();
    let log = sim.log();
    assert_eq!(log.len(), 10001);
    let power: Vec<f64> = (0..log.len()).map(|i| 0.3 * log.theta_dot[2 * i].powi(2) + 0.02 * log.theta_dot[2 * i + 1].powi(2)).collect();
    let dissipated = simpson(&power, h);
    let drop = log.energy[0] - log.energy[log.len() - 1];
    println!("H0 = {:.9} J, H drop over 2 s = {drop:.12} J, int b theta_dot^2 dt = {dissipated:.12} J", log.energy[0]);
    assert!(dissipated > 0.1 * log.energy[0], "friction takes a real share of the energy: {dissipated} of {}", log.energy[0]);
    assert!((drop - dissipated).abs() < 1e-8 * log.energy[0], "{drop} vs {dissipated}");
    // At every sample, H never rises (friction only takes energy).
    assert!(log.energy.windows(2).all(|w| w[1] <= w[0] + 1e-10 * log.energy[0]));
    // Without friction the same arm keeps its energy: the drop is the friction's.
    let mut q = ArmParams::choi1998(2);
    q.link2.tip_inertia = 1e-5;
    let mut free = Simulator::from_parts(Model::new(q).unwrap(), IntegratorKind::Rk45, &opts, &a, &ad, 2.0, 0.01, 0.01).unwrap();
    free.run().unwrap();
    assert!(max_relative_drift(&free.log().energy) < 1e-8);
}
