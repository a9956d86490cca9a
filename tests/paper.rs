//! The paper's case closed with the realisable Hamiltonian controller
//! (examples/choi1998.toml): the behaviour docs/reproduction.md reports, asserted.

use flexarm::sim::{Log, Phase, Simulator};
use flexarm::Scenario;

const PAPER: &str = include_str!("../examples/choi1998.toml");

fn scenario(replace: &[(&str, &str)]) -> Scenario {
    let mut lines: Vec<String> = PAPER.lines().map(str::to_owned).collect();
    for (key, value) in replace {
        let i = lines.iter().position(|l| l.split('=').next().map(str::trim) == Some(*key)).unwrap();
        lines[i] = format!("{key} = {value}");
    }
    Scenario::parse(&lines.join("\n"), Some("choi1998-variant.toml".into())).unwrap()
}

fn run(sc: &Scenario) -> (Log, flexarm::sim::RunStats) {
    let mut sim = Simulator::new(sc).unwrap();
    let stats = sim.run().unwrap();
    (sim.take_log(), stats)
}

/// Time from which both joints stay within `tol` of their references.
fn settling_time(log: &Log, tol: f64) -> f64 {
    let bad = (0..log.len()).rev().find(|&i| {
        (log.theta[2 * i] - log.theta_desired[2 * i]).abs() > tol || (log.theta[2 * i + 1] - log.theta_desired[2 * i + 1]).abs() > tol
    });
    bad.map(|i| log.t[(i + 1).min(log.len() - 1)]).unwrap_or(0.0)
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
}

/// The paper's arm (examples/choi1998.toml): link lengths, EI, the gains and the
/// start, as the file gives them.
const L1: f64 = 0.5;
const L2: f64 = 0.5;
const EI: f64 = 70.0e9 * 4.77e-11;
const GAIN: f64 = 5.0; // ki = kp = 5
const RATE: f64 = 0.5; // theta1*(t) = 0.5 t
const THETA0: [f64; 2] = [1.5, 0.0];
const MARGIN: f64 = 0.01; // controller.approach_margin's default, m
const RHO_A: f64 = 2800.0 * 1.43e-4; // link 2's mass per length, kg/m
const TIP_MASS: f64 = 0.02;

/// The static contact state the law must settle in, derived by hand: the tip on
/// the circle of radius `r` (`outside`: the free side is |tip| > r), the beam bent
/// by the normal force's component across it through the tip compliance `c`
/// (m/N), the force `force(theta2, dE)`, and the shape held while the arm turns at
/// `spin` rad/s about joint 1 (theta1* = 0.5 t): in that steady turn every mass
/// point at p carries the centrifugal load m spin^2 p, whose component across the
/// beam (per unit mass spin^2 (p . e2_perp) = spin^2 (dE - l1 sin theta2) at the
/// tip, spin^2 (-l1 sin theta2) along the beam, its own bending neglected there)
/// bends it too: the tip mass's through c, the beam's own uniform load q through
/// q l^4 / (8 EI). Unknowns theta2, dE, F: the circle |l1 e1 + l2 e2 + dE
/// e2_perp|^2 = r^2, dE = c P + c m_tip spin^2 (dE - l1 sin theta2) + q l^4 / 8EI
/// with P = F (n . e2_perp) and the surface normal n = +-tip / r, solved by
/// fixed-point iteration (the coupling c F / r is about 0.06). `branch` is the
/// elbow's sign. Returns (theta2, dE, F).
fn static_contact(
    r: f64,
    outside: bool,
    branch: f64,
    c: f64,
    spin: f64,
    force: impl Fn(f64, f64) -> f64,
) -> (f64, f64, f64) {
    let (mut th2, mut de, mut f) = (0.0, 0.0, 0.0);
    for _ in 0..200 {
        // l2 cos th2 - dE sin th2 = k, i.e. A cos(th2 + phi) = k.
        let k = (r * r - L1 * L1 - L2 * L2 - de * de) / (2.0 * L1);
        let (amp, phi) = ((L2 * L2 + de * de).sqrt(), de.atan2(L2));
        th2 = branch * (k / amp).acos() - phi;
        f = force(th2, de);
        // n . e2_perp with e1 . e2_perp = -sin th2 and |tip| = r.
        let n_perp = if outside { 1.0 } else { -1.0 } * (de - L1 * th2.sin()) / r;
        let q = RHO_A * spin * spin * (-L1 * th2.sin());
        de = c * (f * n_perp + TIP_MASS * spin * spin * (de - L1 * th2.sin())) + q * L2.powi(4) / (8.0 * EI);
    }
    (th2, de, f)
}

/// The joint form's normal force: lambda1 is the multiplier of Phi1 = theta2 -
/// acos z, so F = lambda1 / |dg/dtheta2| with g = |tip|: F = r lambda1 / (l1 |l2
/// sin theta2 + dE cos theta2|).
fn joint_form_force(r: f64, lambda1: f64) -> impl Fn(f64, f64) -> f64 {
    move |th2: f64, de: f64| r * lambda1 / (L1 * (L2 * th2.sin() + de * th2.cos()).abs())
}

/// The tip compliance of the model's assumed modes, phi^T K^-1 phi (phi_i the tip
/// deflection of mode i, K the modal stiffness), m/N.
fn modal_tip_compliance(sc: &Scenario) -> f64 {
    let model = sc.model().unwrap();
    let d = model.dof();
    let k = model.stiffness_matrix();
    let n = d - 2;
    let phi: Vec<f64> = (0..n)
        .map(|i| {
            let mut a = vec![0.0; d];
            a[2 + i] = 1.0;
            model.tip_deflection(&a)
        })
        .collect();
    // Solve K_modal x = phi by Gaussian elimination (n is 2 here).
    let mut m: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| k[(2 + i) * d + 2 + j]).chain([phi[i]]).collect()).collect();
    for col in 0..n {
        for row in col + 1..n {
            let f = m[row][col] / m[col][col];
            for j in col..=n {
                m[row][j] -= f * m[col][j];
            }
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        x[i] = (m[i][n] - (i + 1..n).map(|j| m[i][j] * x[j]).sum::<f64>()) / m[i][i];
    }
    phi.iter().zip(&x).map(|(p, x)| p * x).sum()
}

/// The moment about joint 2 that joint 2 must supply against link 2's centrifugal
/// loads in a steady turn at `spin` about joint 1 (beam and tip mass, the beam
/// taken straight): each mass m at x e2 from the elbow, at l1 e1 + x e2 from the
/// axis, pulls with m spin^2 (l1 e1 + x e2), whose moment about the elbow is m
/// spin^2 x l1 (e2 x e1) = -m spin^2 x l1 sin theta2.
fn centrifugal_moment(theta2: f64, spin: f64) -> f64 {
    let w2 = spin * spin * L1 * theta2.sin();
    w2 * (RHO_A * L2 * L2 / 2.0 + TIP_MASS * L2)
}

/// The cantilever's tip compliance under a tip load, l^3 / (3 EI), m/N.
fn cantilever_compliance() -> f64 {
    L2.powi(3) / (3.0 * EI)
}

#[test]
fn paper_case_meets_the_expected_behaviour() {
    let sc = Scenario::parse(PAPER, None).unwrap();
    let (log, stats) = run(&sc);
    let n = log.len();
    // Touch in the approach, then the contact law (latched).
    let t_touch = stats.first_touch.expect("the tip reaches the surface");
    assert!(t_touch > 3.0 && t_touch < 3.8, "first touch at {t_touch} s");
    let first_contact = log.phase.iter().position(|p| *p == Phase::Contact).unwrap();
    assert!(log.phase[first_contact..].iter().all(|p| *p == Phase::Contact));
    assert!(log.phase[..first_contact].iter().all(|p| *p == Phase::Approach));
    // Both joints on their references within about 4 s, and they stay there.
    let ts = settling_time(&log, 0.01);
    assert!(ts < 4.1, "joints within 0.01 rad from {ts} s (about 4 s expected)");
    // Without oscillation: after a dip of 0.34 mrad in the first milliseconds (the
    // beam's reaction to link 1's start), theta2 rises monotonically to the surface.
    let touch_row = log.t.iter().position(|t| *t >= t_touch).unwrap();
    let th2: Vec<f64> = (0..touch_row).map(|i| log.theta[2 * i + 1]).collect();
    assert!(th2.iter().all(|x| *x > -1e-3), "theta2 dips below -1 mrad");
    let from = log.t.iter().position(|t| *t >= 0.05).unwrap();
    assert!(th2[from..].windows(2).all(|w| w[1] >= w[0]), "theta2 overshoots or oscillates in the approach");
    // The tip stays on the circle from the touch on (rigid surface, 1e-9 m).
    assert!(stats.max_contact_radius_error < 1e-9, "radius error {:e} m", stats.max_contact_radius_error);
    // The beam's rebound lifts the tip once, for about 22 ms, before the latched
    // law presses it back; from 0.1 s after the touch on, it never leaves.
    let settled = log.t.iter().position(|t| *t >= t_touch + 0.1).unwrap();
    assert!(log.in_contact[settled..].iter().all(|c| *c), "contact lost after the touch");
    assert!(stats.contact_events <= 4, "{} touches and releases", stats.contact_events);
    // Contact force settled at the set value lambda1* = 1 N m (joint form).
    let t = &log.t;
    let late = |t0: f64| (0..n).filter(move |&i| t[i] >= t0);
    let (lo, hi) = range(late(10.0).map(|i| log.lambda[2 * i]));
    assert!((lo - 1.0).abs() < 2e-3 && (hi - 1.0).abs() < 2e-3, "lambda1 in [{lo}, {hi}] after 10 s");
    assert!((log.lambda[2 * (n - 1)] - 1.0).abs() < 1e-4);

    // The steady state, derived (`static_contact`): lambda1 = 1 N m in the joint
    // form on R = 0.5 m is a normal force of R lambda1 / (l1 (l2 sin theta2 + dE
    // cos theta2)), and that force's component across the beam bends it by c P.
    // First the compliance: the two clamped-mass modes carry the cantilever's
    // static tip compliance P l^3 / (3 EI) to within their truncation error (the
    // first two clamped-free modes carry 99.5 % of it: 3 sum 4 / (beta_i l)^4).
    let (c_modes, c_beam) = (modal_tip_compliance(&sc), cantilever_compliance());
    println!("tip compliance: 2 modes {c_modes:e} m/N, P l^3 / 3EI {c_beam:e} m/N");
    assert!((c_modes / c_beam - 1.0).abs() < 0.01, "modal tip compliance {c_modes:e} vs l^3/3EI {c_beam:e}");
    // Then the state itself: the logged force, deflection and elbow against the
    // fixed point with the model's compliance, and against the cantilever's (the
    // turn's centrifugal load is 0.13 mm of the 25.7 mm; without it the deflection
    // would be 0.5 % off).
    let (th2_end, f_end, de_end) = (log.theta[2 * (n - 1) + 1], log.normal_force[n - 1], log.tip_deflection[n - 1]);
    let (th2_s, de_s, f_s) = static_contact(0.5, true, 1.0, c_modes, RATE, joint_form_force(0.5, 1.0));
    let (_, de_b, f_b) = static_contact(0.5, true, 1.0, c_beam, RATE, joint_form_force(0.5, 1.0));
    println!("steady: F {f_end} N (derived {f_s}, cantilever {f_b}), dE {de_end} m (derived {de_s}, cantilever {de_b}), theta2 {th2_end} (derived {th2_s})");
    assert!((f_end / f_s - 1.0).abs() < 1e-4, "normal force {f_end} N, derived {f_s} N");
    assert!((de_end / de_s - 1.0).abs() < 1e-3, "steady deflection {de_end} m, derived {de_s} m");
    assert!((de_end / de_b - 1.0).abs() < 3e-3, "steady deflection {de_end} m, cantilever {de_b} m");
    assert!((th2_end - th2_s).abs() < 1e-4, "theta2 {th2_end}, derived {th2_s}");
    // Tip deflection: bounded through the switch, then the static bending without
    // ripple. The switch applies the set force at once; an undamped oscillator under
    // a suddenly applied load peaks at twice its static response at most.
    let peak = range((0..n).map(|i| log.tip_deflection[i].abs())).1;
    assert!(peak < 2.0 * de_s.abs(), "peak deflection {peak} m, static {de_s} m");
    let (dlo, dhi) = range(late(8.0).map(|i| log.tip_deflection[i]));
    assert!(dhi - dlo < 2e-4, "deflection ripple {} mm after 8 s", (dhi - dlo) * 1e3);
    // Torques. The first sample is the approach's computed torque at rest,
    // tau = M_jj(a0) u with u1 = -kp (0 - rate) - ki (theta1 - 0) and u2 = -ki
    // (0 - theta2*), theta2* the elbow on the circle approach_margin inside R
    // (the velocity terms vanish at rest): the peak |tau1| of the run.
    let model = sc.model().unwrap();
    let d = model.dof();
    let mut a0 = vec![0.0; d];
    a0[..2].copy_from_slice(&THETA0);
    let m = model.mass_matrix(&a0).unwrap();
    let r_aim: f64 = 0.5 - MARGIN;
    let th2_star = ((r_aim * r_aim - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)).acos();
    assert!((log.theta_desired[1] - th2_star).abs() < 1e-12, "theta2*(0) {} vs {th2_star}", log.theta_desired[1]);
    let u = [GAIN * RATE - GAIN * THETA0[0], GAIN * th2_star];
    let tau0 = [m[0] * u[0] + m[1] * u[1], m[d] * u[0] + m[d + 1] * u[1]];
    for j in 0..2 {
        assert!((log.tau[j] - tau0[j]).abs() < 1e-9 * tau0[0].abs(), "tau{}(0) = {}, M u = {}", j + 1, log.tau[j], tau0[j]);
    }
    let t1 = range((0..n).map(|i| log.tau[2 * i].abs())).1;
    let t2 = range((0..n).map(|i| log.tau[2 * i + 1].abs())).1;
    assert_eq!(t1, tau0[0].abs(), "the peak |tau1| is the first sample's");
    // |tau2| much smaller than |tau1|.
    assert!(t2 < 0.15 * t1, "peak |tau1| {t1}, |tau2| {t2}");
    // In the steady turn the radial force has no moment about joint 1, and joint 2
    // holds the force's moment about the elbow, tau2 = -(tip - elbow) x F n, which
    // is lambda1 itself in the joint form, and the centrifugal loads' moment
    // (`centrifugal_moment`).
    let (s1, c1) = log.theta[2 * (n - 1)].sin_cos();
    let (s12, c12) = (log.theta[2 * (n - 1)] + th2_end).sin_cos();
    let tip = [L1 * c1 + L2 * c12 - de_end * s12, L1 * s1 + L2 * s12 + de_end * c12];
    let arm = [tip[0] - L1 * c1, tip[1] - L1 * s1];
    let r = (tip[0] * tip[0] + tip[1] * tip[1]).sqrt();
    let force = [f_end * tip[0] / r, f_end * tip[1] / r];
    let tau2_statics = -(arm[0] * force[1] - arm[1] * force[0]) + centrifugal_moment(th2_end, RATE);
    let tau_end = [log.tau[2 * (n - 1)], log.tau[2 * (n - 1) + 1]];
    println!("steady torques {tau_end:?}, statics tau2 {tau2_statics}");
    assert!((tau_end[1] / tau2_statics - 1.0).abs() < 1e-3, "steady tau2 {} vs statics {tau2_statics}", tau_end[1]);
    assert!(tau_end[0].abs() < 0.01 * tau_end[1].abs(), "steady tau1 {}", tau_end[0]);
}

/// The Cartesian reading of lambda* (multiplier of X^2 + Y^2 - R^2): the normal
/// force is 2 R lambda1 = 1 N, and the static bending and tau2 follow from it as in
/// the joint form (`static_contact`): about 11 mm and 0.44 N m.
#[test]
fn cartesian_lambda_presses_with_2_r_lambda_newtons() {
    let sc = scenario(&[("lambda_form", "\"cartesian\"")]);
    let (log, _) = run(&sc);
    let n = log.len();
    assert!((log.normal_force[n - 1] - 1.0).abs() < 1e-3, "normal force {}", log.normal_force[n - 1]);
    assert!((log.lambda[2 * (n - 1)] - 1.0).abs() < 1e-3);
    let (_, de_s, _) = static_contact(0.5, true, 1.0, modal_tip_compliance(&sc), RATE, |_, _| 1.0);
    let de = log.tip_deflection[n - 1];
    assert!((de / de_s - 1.0).abs() < 2e-3, "deflection {de}, derived {de_s}");
    // Joint 2 holds the 1 N force's moment about the elbow (see the paper case).
    let th = [log.theta[2 * (n - 1)], log.theta[2 * (n - 1) + 1]];
    let (s1, c1) = th[0].sin_cos();
    let (s12, c12) = (th[0] + th[1]).sin_cos();
    let tip = [L1 * c1 + L2 * c12 - de * s12, L1 * s1 + L2 * s12 + de * c12];
    let r = (tip[0] * tip[0] + tip[1] * tip[1]).sqrt();
    let f = log.normal_force[n - 1];
    let tau2_statics = -((tip[0] - L1 * c1) * f * tip[1] / r - (tip[1] - L1 * s1) * f * tip[0] / r) + centrifugal_moment(th[1], RATE);
    let tau2 = log.tau[2 * (n - 1) + 1];
    assert!((tau2 / tau2_statics - 1.0).abs() < 2e-3, "tau2 {tau2}, statics {tau2_statics}");
}

/// The sampled (1 kHz zero-order hold) and the continuous-time controller give the
/// same closed loop to within the sampling's effect: a hold delays the torque by
/// half a period on average, so the joint angles differ by about |theta_dot| T / 2
/// in the approach (1.5 rad/s x 0.5 ms), and the steady states coincide.
/// (The continuous-time law has no joint-rate filter: nothing to alias.)
#[test]
fn sampled_and_continuous_controllers_agree() {
    let (zoh, _) = run(&scenario(&[("duration", "8.0")]));
    let (cont, _) = run(&scenario(&[("duration", "8.0"), ("rate_hz", "0.0")]));
    assert_eq!(zoh.len(), cont.len());
    let n = zoh.len();
    let period = 1e-3;
    let max_rate = (0..2 * n).map(|i| zoh.theta_dot[i].abs()).fold(0.0, f64::max);
    let approach = zoh.t.iter().position(|t| *t >= 3.5).unwrap();
    let d_approach = (0..2 * approach).map(|i| (zoh.theta[i] - cont.theta[i]).abs()).fold(0.0, f64::max);
    assert!(d_approach < max_rate * period, "approach: theta differs by {d_approach} (bound {})", max_rate * period);
    let last = zoh.t.iter().position(|t| *t >= 7.0).unwrap();
    let d_end = (2 * last..2 * n).map(|i| (zoh.theta[i] - cont.theta[i]).abs()).fold(0.0, f64::max);
    let d_force = (last..n).map(|i| (zoh.normal_force[i] - cont.normal_force[i]).abs()).fold(0.0, f64::max);
    // What is left of the two switch transients (the sampled law filters the joint
    // rates, the continuous one does not), decaying as exp(-1.38 t): 4e-5 rad at 7 s.
    assert!(d_end < 1e-4, "steady theta differs by {d_end}");
    assert!(d_force < 2e-3, "steady normal force differs by {d_force}");
}

/// The same law on the other elbow branch and from inside the circle: the sign
/// conventions (Phi1's k = s sigma, lambda > 0 presses) make each case press with
/// the set force and track its references, mirror images of each other.
#[test]
fn other_sides_and_elbow_branches_press_with_the_set_force() {
    // (edits, radius, outside, elbow branch); the set force each must press with
    // is derived from lambda1* = 1 N m as in the paper case (`static_contact`).
    let cases: [(&[(&str, &str)], f64, bool, f64); 3] = [
        (&[("theta", "[1.5, -0.1]")], 0.5, true, -1.0),
        (&[("side", "\"inside\""), ("radius", "0.6"), ("theta", "[1.5, 2.8]")], 0.6, false, 1.0),
        (&[("side", "\"inside\""), ("radius", "0.6"), ("theta", "[1.5, -2.8]")], 0.6, false, -1.0),
    ];
    for (keys, radius, outside, branch) in cases {
        let sc = scenario(keys);
        let (_, _, force) = static_contact(radius, outside, branch, modal_tip_compliance(&sc), RATE, joint_form_force(radius, 1.0));
        println!("{keys:?}: derived force {force} N");
        let (log, stats) = run(&sc);
        let n = log.len();
        assert!(stats.first_touch.is_some(), "{keys:?}");
        assert!(settling_time(&log, 0.01) < 4.1, "{keys:?}: settles at {}", settling_time(&log, 0.01));
        assert!((log.lambda[2 * (n - 1)] - 1.0).abs() < 1e-4, "{keys:?}: lambda1 {}", log.lambda[2 * (n - 1)]);
        assert!((log.normal_force[n - 1] - force).abs() < 2e-3, "{keys:?}: force {}", log.normal_force[n - 1]);
        assert!(stats.max_contact_radius_error < 1e-9);
        // The elbow keeps its branch.
        let sign = log.theta[1].signum();
        assert!((0..n).all(|i| log.theta[2 * i + 1] * sign >= -1e-3), "{keys:?}: theta2 changes branch");
    }
}
