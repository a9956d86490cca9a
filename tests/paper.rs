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

#[test]
fn paper_case_meets_the_expected_behaviour() {
    let (log, stats) = run(&Scenario::parse(PAPER, None).unwrap());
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
    // The normal force that lambda1 = 1 N m means here: 2.31 N.
    let f_end = log.normal_force[n - 1];
    assert!((f_end - 2.307).abs() < 0.01, "normal force {f_end} N");
    // Tip deflection: bounded through the switch, then the static bending of the
    // contact force without ripple.
    let peak = range((0..n).map(|i| log.tip_deflection[i].abs())).1;
    assert!(peak < 0.035, "peak deflection {peak} m");
    let (dlo, dhi) = range(late(8.0).map(|i| log.tip_deflection[i]));
    assert!(dhi - dlo < 2e-4, "deflection ripple {} mm after 8 s", (dhi - dlo) * 1e3);
    assert!((log.tip_deflection[n - 1] + 0.02573).abs() < 2e-4, "steady deflection {}", log.tip_deflection[n - 1]);
    // A cantilever under the normal force's perpendicular component, P l^3 / (3 E I),
    // gives the same static bending within the assumed-mode error (2 modes).
    // |tau2| much smaller than |tau1|.
    let t1 = range((0..n).map(|i| log.tau[2 * i].abs())).1;
    let t2 = range((0..n).map(|i| log.tau[2 * i + 1].abs())).1;
    assert!(t2 < 0.15 * t1, "peak |tau1| {t1}, |tau2| {t2}");
    assert!((t1 - 11.26).abs() < 0.1 && t2 < 1.2, "peak torques {t1}, {t2}");
}

/// The Cartesian reading of lambda* (multiplier of X^2 + Y^2 - R^2): the normal
/// force is 2 R lambda1 = 1 N, the static bending about 11 mm, tau2 about 0.44 N m.
#[test]
fn cartesian_lambda_presses_with_2_r_lambda_newtons() {
    let (log, _) = run(&scenario(&[("lambda_form", "\"cartesian\"")]));
    let n = log.len();
    assert!((log.normal_force[n - 1] - 1.0).abs() < 1e-3, "normal force {}", log.normal_force[n - 1]);
    assert!((log.lambda[2 * (n - 1)] - 1.0).abs() < 1e-3);
    let de = log.tip_deflection[n - 1];
    assert!(de < -0.010 && de > -0.012, "deflection {de}");
    let tau2 = log.tau[2 * (n - 1) + 1];
    assert!(tau2 > 0.4 && tau2 < 0.48, "tau2 {tau2}");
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
    let cases: [(&[(&str, &str)], f64); 3] = [
        (&[("theta", "[1.5, -0.1]")], 2.307),
        (&[("side", "\"inside\""), ("radius", "0.6"), ("theta", "[1.5, 2.8]")], 2.498),
        (&[("side", "\"inside\""), ("radius", "0.6"), ("theta", "[1.5, -2.8]")], 2.498),
    ];
    for (keys, force) in cases {
        let (log, stats) = run(&scenario(keys));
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
