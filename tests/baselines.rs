//! The baseline force controllers (`hybrid`, `impedance`, `force-pi`, `pd`) on the
//! paper's case (examples/choi1998.toml with `controller.kind` replaced, set force
//! 1 N): each reaches its set force within 2 % after settling, on the circle,
//! following the shared tangential reference (docs/controller.md, "Baseline force
//! controllers").

use flexarm::control::{task, ForcePi, Hybrid, Impedance, Pd};
use flexarm::sim::{Log, Phase, RunStats, Simulator};
use flexarm::Scenario;

const PAPER: &str = include_str!("../examples/choi1998.toml");

fn scenario(kind: &str, extra: &[(&str, &str)]) -> Scenario {
    edited(PAPER, kind, extra, "choi1998")
}

/// `base` with `controller.kind = kind`, `force_desired = 1.0` and the keys of
/// `extra` (each an existing line `key = ...`) set.
fn edited(base: &str, kind: &str, extra: &[(&str, &str)], name: &str) -> Scenario {
    let mut text = base.replacen("kind = \"hamiltonian\"", &format!("kind = \"{kind}\"\nforce_desired = 1.0"), 1);
    for (key, value) in extra {
        let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
        let i = lines.iter().position(|l| l.split('=').next().map(str::trim) == Some(*key)).unwrap();
        lines[i] = format!("{key} = {value}");
        text = lines.join("\n");
    }
    Scenario::parse(&text, Some(format!("{name} ({kind})"))).unwrap()
}

/// The paper's arm against the wall X = 0.7 m approached from inside (the free
/// side X <= 0.7 m), the tip sliding along +Y at 0.1 m/s from Y = -0.25 m, 1 N,
/// 1 kHz, 8 s (the foot ends at Y = 0.55 m, |tip| = 0.89 m, clear of the
/// stretched-out arm). The arm starts at rest 10 cm from the wall, elbow up
/// (theta2 > 0): link 2 makes 22 to 61 degrees with the wall's normal along the
/// way (at Y = -0.45 m it would lie along the normal, where joint 2 cannot press).
fn wall_text() -> String {
    PAPER
        .replacen(
            "shape = \"circle\"     # the constraint surface\nradius = 0.5         # m, centred on joint 1\nside = \"outside\"",
            "shape = \"line\"\npoint = [0.7, 0.0]\nnormal = [1.0, 0.0]\nside = \"inside\"",
            1,
        )
        .replacen("theta = [1.5, 0.0]", "theta = [-1.26, 1.73]", 1)
        .replacen("duration = 15.0", "duration = 8.0", 1)
        .replacen(
            "theta1_desired = { offset = 0.0, rate = 0.5 }",
            "theta1_desired = { offset = 0.0, rate = 0.5 }\narc_length_desired = { offset = -0.25, rate = 0.1 }",
            1,
        )
}

fn wall(kind: &str, extra: &[(&str, &str)]) -> Scenario {
    let text = wall_text();
    assert!(text.contains("shape = \"line\"") && text.contains("arc_length_desired"), "the wall edit did not apply");
    edited(&text, kind, extra, "wall")
}

/// What the tests assert, measured on a run.
#[derive(Debug)]
struct Measured {
    first_touch: f64,
    /// Mean normal force over the last 3 s, N.
    force_mean: f64,
    /// Its peak-to-peak ripple, N.
    force_ripple: f64,
    /// Largest |tangential error| of the rigid tip over the last 3 s (arc length
    /// from the shared reference), m.
    tangential_error: f64,
    /// Largest |gap| of the tip (its distance from the surface) over the last 3 s, m.
    gap: f64,
    #[allow(dead_code)] // printed
    peak_tau: [f64; 2],
    contact_events: u64,
    /// Last time the tip was off the surface, s.
    last_release: f64,
}

fn measure(sim: &Simulator, log: &Log, stats: &RunStats) -> Measured {
    let n = log.len();
    let t_end = log.t[n - 1];
    let last: Vec<usize> = (0..n).filter(|&i| log.t[i] >= t_end - 3.0).collect();
    let f: Vec<f64> = last.iter().map(|&i| log.normal_force[i]).collect();
    let force_mean = f.iter().sum::<f64>() / f.len() as f64;
    let (lo, hi) = f.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
    let model = sim.model();
    // The shared tangential error, from the logged joint angles.
    let sc_task = tangential_task(sim);
    let tangential_error = last
        .iter()
        .map(|&i| sc_task.state(model, log.t[i], [log.theta[2 * i], log.theta[2 * i + 1]], [0.0; 2]).e_t.abs())
        .fold(0.0, f64::max);
    let gap = last.iter().map(|&i| log.gap[i].abs()).fold(0.0, f64::max);
    let peak = |k: usize| (0..n).map(|i| log.tau[2 * i + k].abs()).fold(0.0, f64::max);
    let last_release = (0..n).rev().find(|&i| !log.in_contact[i]).map(|i| log.t[i]).unwrap_or(0.0);
    Measured {
        first_touch: stats.first_touch.unwrap_or(f64::NAN),
        force_mean,
        force_ripple: hi - lo,
        tangential_error,
        gap,
        peak_tau: [peak(0), peak(1)],
        contact_events: stats.contact_events,
        last_release,
    }
}

fn tangential_task(sim: &Simulator) -> task::Task {
    let c = sim.controller().as_any();
    if let Some(l) = c.downcast_ref::<Hybrid>() {
        l.task.clone()
    } else if let Some(l) = c.downcast_ref::<Impedance>() {
        l.task.clone()
    } else if let Some(l) = c.downcast_ref::<ForcePi>() {
        l.task.clone()
    } else {
        c.downcast_ref::<Pd>().unwrap().task.clone()
    }
}

/// The integrator state of a law (zero for the laws without one).
fn integral(sim: &Simulator) -> f64 {
    let c = sim.controller().as_any();
    if let Some(l) = c.downcast_ref::<Hybrid>() {
        l.force_integral
    } else if let Some(l) = c.downcast_ref::<ForcePi>() {
        l.force_integral
    } else {
        0.0
    }
}

/// Runs `kind` on the paper case period by period, checking that the integrator
/// stays zero and the phase "approach" until the first touch, and the phase
/// "contact" from then on; returns what `measure` finds.
fn check_law(kind: &str) -> Measured {
    check_run(&scenario(kind, &[]), kind, 1.0)
}

/// [`check_law`] on any scenario `sc` running `kind` with the set force `f_set`
/// (N): the checks of the phases and integrators, then the tip on the surface at
/// the end and in contact from 5 s on, the mean force over the last 3 s within
/// 2 % of `f_set`, its ripple under 0.01 N, and the rigid tip within 1 cm of the
/// shared tangential reference over the last 3 s.
fn check_run(sc: &Scenario, kind: &str, f_set: f64) -> Measured {
    let m = run_checked(sc, kind);
    assert!(m.last_release < 5.0, "{kind}: contact lost at {} s", m.last_release);
    assert!((m.force_mean - f_set).abs() < 0.02 * f_set, "{kind}: mean force {} N over the last 3 s", m.force_mean);
    assert!(m.force_ripple < 0.01, "{kind}: force ripple {} N over the last 3 s", m.force_ripple);
    // The tangential task: the rigid tip within 1 cm of the reference.
    assert!(m.tangential_error < 0.01, "{kind}: tangential error {} m", m.tangential_error);
    m
}

/// Runs `sc` period by period with the phase and integrator checks and the tip on
/// the surface at the end; returns what `measure` finds.
fn run_checked(sc: &Scenario, kind: &str) -> Measured {
    let mut sim = Simulator::new(sc).unwrap();
    let mut touched = false;
    while !sim.finished() {
        let before = sim.stats().first_touch.is_some();
        if !before {
            assert_eq!(integral(&sim), 0.0, "{kind}: integrator wound up before the touch, t = {}", sim.t());
        }
        sim.step().unwrap();
        touched |= before;
    }
    assert!(touched, "{kind}: no touch");
    let stats = sim.stats();
    let log = sim.take_log();
    let t_touch = stats.first_touch.unwrap();
    // Phase: approach up to the first touch, contact after (latched at the first
    // control sample that sees contact: within a few periods of the touch, since
    // the beam's rebound can lift the tip off before the next sample).
    let first = log.phase.iter().position(|p| *p == Phase::Contact).expect("contact phase");
    assert!(log.phase[..first].iter().all(|p| *p == Phase::Approach), "{kind}");
    assert!(log.phase[first..].iter().all(|p| *p == Phase::Contact), "{kind}");
    assert!(log.t[first] >= t_touch && log.t[first] <= t_touch + 0.01, "{kind}: contact phase from {} s, touch {t_touch} s", log.t[first]);
    let m = measure(&sim, &log, &stats);
    println!("{} {kind}: {m:?}", sc.path.as_deref().unwrap_or(&sc.file.name));
    // The tip ends on the surface.
    let n = log.len();
    assert!(log.in_contact[n - 1] && m.gap < 1e-9, "{kind}: tip off the surface, {m:?}");
    m
}

#[test]
fn hybrid_reaches_the_set_force_on_the_paper_case() {
    let m = check_law("hybrid");
    // The force ramp keeps the tip on the surface from the touch on.
    assert!(m.contact_events <= 2, "{m:?}");
}

#[test]
fn impedance_reaches_the_set_force_on_the_paper_case() {
    check_law("impedance");
}

#[test]
fn force_pi_reaches_the_set_force_on_the_paper_case() {
    check_law("force-pi");
}

#[test]
fn pd_reaches_the_set_force_on_the_paper_case() {
    let m = check_law("pd");
    // The PD is its own approach: it folds the elbow from the start and touches early.
    assert!(m.first_touch < 1.0, "{m:?}");
}

/// Without the beam's series compliance in its set point, the impedance presses
/// with F* / (1 + K_n c_n): about 16 % short at K_n = 20 N/m.
#[test]
fn impedance_without_beam_compensation_falls_short_by_the_series_compliance() {
    let sc = scenario("impedance", &[]);
    let mut sc_text = sc.to_toml();
    sc_text = sc_text.replacen("compensate_beam = true", "compensate_beam = false", 1);
    let sc = Scenario::parse(&sc_text, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    let stats = sim.run().unwrap();
    let log = sim.take_log();
    let m = measure(&sim, &log, &stats);
    let l = sim.controller().as_any().downcast_ref::<Impedance>().unwrap();
    let n = log.len();
    let c_n = l.task.normal_compliance(sim.model(), [log.theta[2 * (n - 1)], log.theta[2 * (n - 1) + 1]]);
    let expected = 1.0 / (1.0 + l.settings.normal_stiffness * c_n);
    assert!((m.force_mean - expected).abs() < 0.02 * expected, "force {} N, series-spring estimate {expected} N", m.force_mean);
    assert!(m.force_mean < 0.9);
}

#[test]
fn hybrid_reaches_the_set_force_on_the_wall() {
    check_run(&wall("hybrid", &[]), "hybrid", 1.0);
}

#[test]
fn impedance_reaches_the_set_force_on_the_wall() {
    check_run(&wall("impedance", &[]), "impedance", 1.0);
}

#[test]
fn force_pi_reaches_the_set_force_on_the_wall() {
    check_run(&wall("force-pi", &[]), "force-pi", 1.0);
}

#[test]
fn pd_reaches_the_set_force_on_the_wall() {
    check_run(&wall("pd", &[]), "pd", 1.0);
}

/// `sc` with `controller.surface_error = e` (m): the laws know the surface moved
/// by `e` along its outward normal; the plant keeps the true one.
fn with_surface_error(sc: &Scenario, e: f64) -> Scenario {
    let text = sc.text.replacen("force_desired = 1.0", &format!("force_desired = 1.0\nsurface_error = {e:?}"), 1);
    assert!(text.contains("surface_error"));
    Scenario::parse(&text, sc.path.clone()).unwrap()
}

/// The series spring along the surface normal between the set point a law
/// presses from and the tip, N/m: the law's own compliance along the normal at
/// the rigid tip (impedance: `1 / K_n`; pd: `n^T J_R Kp^-1 J_R^T n`, the joint
/// springs seen at the tip, which the frictionless surface loads along `n` only)
/// plus the beam's `c_n`, at the run's last joint angles.
fn series_stiffness(sim: &Simulator, theta: [f64; 2]) -> f64 {
    let model = sim.model();
    let c = sim.controller().as_any();
    let (law_compliance, task) = if let Some(l) = c.downcast_ref::<Impedance>() {
        (1.0 / l.settings.normal_stiffness, &l.task)
    } else {
        // The joint springs against the contact force's own change with the
        // configuration: Kp dtheta = d(J_R^T n F)/dtheta dtheta + J_R^T n dF, so the
        // joints' stiffness is Kp - F H with H = d(J_R^T n)/dtheta (by central
        // differences), and the compliance along n is n^T J_R (Kp - F H)^-1 J_R^T n.
        let l = c.downcast_ref::<Pd>().unwrap();
        let jtn = |th: [f64; 2]| {
            let (r, j) = task::rigid_tip_jacobian(model, th);
            task::jt_times(&j, l.task.frame(r).0)
        };
        let h = 1e-6;
        let mut k = [[l.settings.stiffness[0], 0.0], [0.0, l.settings.stiffness[1]]];
        for col in 0..2 {
            let (mut p, mut m) = (theta, theta);
            p[col] += h;
            m[col] -= h;
            let (gp, gm) = (jtn(p), jtn(m));
            for row in 0..2 {
                k[row][col] -= l.task.settings.force_desired * (gp[row] - gm[row]) / (2.0 * h);
            }
        }
        let jn = jtn(theta);
        let x = task::j_solve(&k, jn).unwrap();
        (jn[0] * x[0] + jn[1] * x[1], &l.task)
    };
    1.0 / (law_compliance + task.normal_compliance(model, theta))
}

/// Runs `sc` to its end and returns the mean normal force over the last 3 s, the
/// simulator (its law) and the last joint angles.
fn mean_force(sc: &Scenario) -> (f64, Simulator, [f64; 2]) {
    let mut sim = Simulator::new(sc).unwrap();
    let stats = sim.run().unwrap();
    let log = sim.take_log();
    let m = measure(&sim, &log, &stats);
    let n = log.len();
    assert!(log.in_contact[n - 1] && m.gap < 1e-9 && m.last_release < 5.0, "{m:?}");
    let theta = [log.theta[2 * (n - 1)], log.theta[2 * (n - 1) + 1]];
    (m.force_mean, sim, theta)
}

/// A 5 mm error in the surface the laws know (robustness, issue 13). The laws
/// that measure the force (hybrid, force-pi) still press with the set force:
/// their integral removes any offset. The two that press through a spring from
/// a set point placed by the believed surface (impedance, pd) are off by the
/// error times the series stiffness between set point and tip, `-s e / (c_law +
/// c_n)`, with `s` the free side's sign: on the circle (free side outside) the
/// believed surface lies 5 mm out, so they press less; on the wall (free side
/// inside) 5 mm into the wall, so they press more.
fn surface_error_case(make: fn(&str, &[(&str, &str)]) -> Scenario, side: f64) {
    let e = 0.005;
    for kind in ["hybrid", "force-pi"] {
        let sc = with_surface_error(&make(kind, &[]), e);
        if kind == "hybrid" && side < 0.0 {
            // On the wall the hybrid law fails: the wall is 5 mm nearer than it
            // believes, so the approach (aimed 15 mm into the true wall) still
            // closes at about 19 mm/s at the touch (12 mm/s on the exact wall);
            // the tip rebounds, and after the 0.5 s ramp each new touch gets the
            // whole set force as a step, which lifts the tip off again (the beam
            // is non-minimum phase) while the selection returns the normal to
            // position control: it chatters on the wall and never presses
            // (docs/comparison.md).
            let mut sim = Simulator::new(&sc).unwrap();
            let stats = sim.run().unwrap();
            let log = sim.take_log();
            let m = measure(&sim, &log, &stats);
            println!("{kind}, e = 5 mm: {m:?}");
            assert!(m.contact_events > 20 && m.force_mean < 0.1, "{m:?}");
            continue;
        }
        let (f, _, _) = mean_force(&sc);
        println!("{kind}, e = 5 mm: mean force {f} N");
        assert!((f - 1.0).abs() < 0.02, "{kind}: {f} N with a 5 mm surface error");
    }
    for kind in ["impedance", "pd"] {
        let exact = make(kind, &[]);
        let (f0, _, _) = mean_force(&exact);
        let (f, sim, theta) = mean_force(&with_surface_error(&exact, e));
        if kind == "pd" && side < 0.0 {
            // On the wall the pd fails: it folds its elbow from the start and hits
            // the wall, 5 mm nearer than its design, at 0.5 s still swinging; on the
            // frictionless wall nothing holds the tip along it but the joint
            // springs, and it slides down to Y = -0.71 m, through the stretched-out
            // arm onto the other elbow branch, where it presses with about 3 N
            // against a design of 1 N (docs/comparison.md).
            println!("{kind}, e = 5 mm: mean force {f} N (exact surface {f0} N), theta {theta:?}");
            assert!(theta[1] < 0.0 && f > 2.0, "{kind}: theta {theta:?}, {f} N");
            continue;
        }
        let k = series_stiffness(&sim, theta);
        let expected = -side * e * k;
        println!("{kind}, e = 5 mm: mean force {f} N (exact surface {f0} N), shift {} N, series spring {k} N/m: {expected} N", f - f0);
        assert!(((f - f0) - expected).abs() < 0.1 * expected.abs(), "{kind}: force shift {} N, series-spring estimate {expected} N", f - f0);
    }
}

#[test]
fn a_5_mm_surface_error_on_the_circle_leaves_the_force_sensing_laws_on_the_force() {
    surface_error_case(scenario, 1.0);
}

#[test]
fn a_5_mm_surface_error_on_the_wall_leaves_force_pi_on_the_force_and_makes_hybrid_and_pd_fail() {
    surface_error_case(wall, -1.0);
}
