//! The realisable Hamiltonian law on surfaces other than the circle about joint 1
//! (control/realisable_surface.rs, docs/controller.md "The realisable law on a
//! general surface"): the wall and the off-centre circle of the examples reach the
//! set normal force and track the arc-length reference with the tip on the
//! surface; the general law run on the paper's circle behaves like the fast law;
//! and the settings that have no meaning off the centred circle are refused.

use flexarm::control::RealisableSurface;
use flexarm::error::Error;
use flexarm::sim::{Log, RunStats, Simulator};
use flexarm::Scenario;

const WALL: &str = include_str!("../examples/wall.toml");
const OFFSET_CIRCLE: &str = include_str!("../examples/offset-circle.toml");
const PAPER: &str = include_str!("../examples/choi1998.toml");

/// `text` with the line of `key` replaced by `key = value`.
fn with(text: &str, key: &str, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let i = lines.iter().position(|l| l.split('=').next().map(str::trim) == Some(key)).unwrap();
    lines[i] = format!("{key} = {value}");
    lines.join("\n")
}

fn run(sc: &Scenario) -> (Log, RunStats) {
    let mut sim = Simulator::new(sc).unwrap();
    let stats = sim.run().unwrap();
    (sim.take_log(), stats)
}

/// Mean of `f(i)` over the rows from `t0` on.
fn mean_from(log: &Log, t0: f64, f: impl Fn(usize) -> f64) -> f64 {
    let rows: Vec<usize> = (0..log.len()).filter(|&i| log.t[i] >= t0).collect();
    rows.iter().map(|&i| f(i)).sum::<f64>() / rows.len() as f64
}

/// The checks both examples must pass: first touch in the approach, in contact from
/// 0.5 s after it, the tip on the surface, the mean normal force of the last 2 s
/// within 2 % of the set 1 N, and the arc-length error (from `arc`, the arc length
/// of the tip at row i minus s*(t)) under 2 mm over the last 2 s.
fn assert_presses_and_tracks(name: &str, log: &Log, stats: &RunStats, arc_error: impl Fn(usize) -> f64) {
    let t_end = *log.t.last().unwrap();
    let touch = stats.first_touch.unwrap_or_else(|| panic!("{name}: the tip never touches"));
    assert!(touch < t_end - 4.0, "{name}: first touch at {touch} s");
    let settled = log.t.iter().position(|t| *t >= touch + 0.5).unwrap();
    assert!(log.in_contact[settled..].iter().all(|c| *c), "{name}: contact lost after {} s", touch + 0.5);
    // Rigid contact: the tip stays on the surface (the gap, m).
    assert!(stats.max_contact_radius_error < 1e-9, "{name}: |gap| up to {:e} m", stats.max_contact_radius_error);
    let last = (0..log.len()).filter(|&i| log.t[i] >= t_end - 2.0);
    assert!(last.clone().all(|i| log.gap[i].abs() < 1e-9), "{name}: tip off the surface");
    let force = mean_from(log, t_end - 2.0, |i| log.normal_force[i]);
    assert!((force - 1.0).abs() < 0.02, "{name}: mean normal force {force} N over the last 2 s");
    let worst = last.clone().map(|i| arc_error(i).abs()).fold(0.0, f64::max);
    let rms = mean_from(log, t_end - 2.0, |i| arc_error(i).powi(2)).sqrt();
    assert!(worst < 2e-3, "{name}: arc-length error up to {worst} m over the last 2 s (rms {rms} m)");
    // The tip moved along the surface as asked: 0.1 m/s for the time since the touch.
    assert!(log.phase[settled..].iter().all(|p| *p == flexarm::sim::Phase::Contact), "{name}: phase");
}

#[test]
fn the_wall_example_presses_with_1_n_and_slides_along_it() {
    let sc = Scenario::parse(WALL, Some("wall.toml".into())).unwrap();
    let (offset, rate) = sc.arc_length_reference().unwrap();
    // The default offset is the initial tip's foot on the wall: its Y.
    let model = sc.model().unwrap();
    let (a0, _) = sc.initial_state();
    assert!((offset - model.tip_position(&a0)[1]).abs() < 1e-15);
    let (log, stats) = run(&sc);
    // On the wall X = 0.7 m (outward normal +X) the arc length is Y.
    assert_presses_and_tracks("wall", &log, &stats, |i| log.tip[2 * i + 1] - (offset + rate * log.t[i]));
    let n = log.len();
    assert!((log.tip[2 * (n - 1)] - 0.7).abs() < 1e-9, "final tip X {}", log.tip[2 * (n - 1)]);
    // The force presses the beam: the static bending of the normal force's share
    // across link 2 (P l^3 / 3EI with P = F |n x link2| at most 1 N: under 12.5 mm).
    let de = log.tip_deflection[n - 1].abs();
    assert!(de > 1e-3 && de < 0.0125, "final tip deflection {de} m");
}

#[test]
fn the_offset_circle_example_presses_with_1_n_and_moves_along_it() {
    let sc = Scenario::parse(OFFSET_CIRCLE, Some("offset-circle.toml".into())).unwrap();
    let (offset, rate) = sc.arc_length_reference().unwrap();
    let surface = sc.file.surface.surface().unwrap();
    assert!(surface.centred().is_none());
    let (log, stats) = run(&sc);
    assert_presses_and_tracks("offset-circle", &log, &stats, |i| {
        let tip = [log.tip[2 * i], log.tip[2 * i + 1]];
        surface.arc_difference(surface.arc_length(tip), offset + rate * log.t[i])
    });
    // Off joint 1, the contact force loads joint 1 too: the steady tau1 is not zero.
    let n = log.len();
    assert!(log.tau[2 * (n - 1)].abs() > 1e-2, "tau1 {}", log.tau[2 * (n - 1)]);
}

#[test]
fn the_general_law_on_the_centred_circle_behaves_like_the_fast_law() {
    // The paper's case with the multiplier read as the normal force (1 N).
    let text = with(PAPER, "lambda_form", "\"cartesian\"");
    let sc = Scenario::parse(&text, None).unwrap();
    let (fast, fast_stats) = run(&sc);
    let n = fast.len();
    // The fast law tracks theta1* = 0.5 t; the tip's arc length is R (theta1 +
    // psi), psi the tip's polar angle in link 1's frame: the general law's
    // reference is R (theta1* + psi) with psi of the fast law's steady state.
    let model = sc.model().unwrap();
    let radius = 0.5;
    let psi_of = |i: usize| {
        let (t1, tip) = (fast.theta[2 * i], [fast.tip[2 * i], fast.tip[2 * i + 1]]);
        tip[1].atan2(tip[0]) - t1
    };
    let psi = psi_of(n - 1);
    let k = &sc.file.controller;
    let surface = sc.file.surface.surface().unwrap();
    let law = RealisableSurface::new(
        &model,
        sc.experiment.controller.clone(),
        surface,
        1.0,
        radius * (k.theta1_desired.offset + psi),
        radius * k.theta1_desired.rate,
    );
    let mut sim = Simulator::with_controller(&sc, Box::new(law)).unwrap();
    let general_stats = sim.run().unwrap();
    let general = sim.take_log();
    assert_eq!(general.len(), n);
    assert!(general_stats.max_contact_radius_error < 1e-9);
    assert!(fast_stats.max_contact_radius_error < 1e-9);
    // The same steady state over the last 3 s: force, joint angles (tracking),
    // deflection.
    let late = |log: &Log, f: &dyn Fn(usize) -> f64| mean_from(log, 12.0, f);
    let f_fast = late(&fast, &|i| fast.normal_force[i]);
    let f_gen = late(&general, &|i| general.normal_force[i]);
    assert!((f_fast - 1.0).abs() < 1e-3 && (f_gen - 1.0).abs() < 1e-3, "force {f_fast} (fast), {f_gen} (general) N");
    for j in 0..2 {
        let d = late(&general, &|i| (general.theta[2 * i + j] - fast.theta[2 * i + j]).abs());
        assert!(d < 2e-3, "theta{}: mean difference {d} rad over the last 3 s", j + 1);
    }
    let dd = late(&general, &|i| (general.tip_deflection[i] - fast.tip_deflection[i]).abs());
    assert!(dd < 2e-4, "tip deflection: mean difference {dd} m over the last 3 s");
    // The general law's own reference error is small too.
    let es = late(&general, &|i| {
        let tip = [general.tip[2 * i], general.tip[2 * i + 1]];
        surface.arc_difference(surface.arc_length(tip), radius * (k.theta1_desired.offset + psi + k.theta1_desired.rate * general.t[i])).abs()
    });
    assert!(es < 1e-3, "arc-length error {es} m");
}

/// The scenario error of building `text`'s law, with its key.
fn refusal(text: &str) -> (String, String) {
    let built = Scenario::parse(text, Some("refused.toml".into())).map_err(Error::Scenario).and_then(|sc| Simulator::new(&sc));
    match built {
        Err(Error::Scenario(e)) => (e.key.clone().unwrap_or_default(), e.to_string()),
        Err(e) => panic!("not a scenario error (exit 2): {e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn the_joint_form_and_the_literal_law_are_refused_off_the_centred_circle() {
    let (key, msg) = refusal(&with(WALL, "lambda_form", "\"joint\""));
    assert_eq!(key, "controller.lambda_form");
    assert!(msg.contains("refused.toml") && msg.contains("exists only for the circle about joint 1"), "{msg}");
    let (key, msg) = refusal(&with(OFFSET_CIRCLE, "kind", "\"hamiltonian-literal\""));
    assert_eq!(key, "controller.kind");
    assert!(msg.contains("runs there only"), "{msg}");
    // A reference that leaves the reach within the run: the wall past |Y| = 0.71 m.
    let (key, msg) = refusal(&with(WALL, "duration", "20.0"));
    assert_eq!(key, "controller.arc_length_desired");
    assert!(msg.contains("leaves the arm's reach at t ="), "{msg}");
}

/// Eigenvalues `(re, im)` of the closed loop linearised at the state the example
/// reaches at `t_lin` (rigid contact, the continuous-time law without the rate
/// filter, time frozen): the state is `[a; p]` and the force integral, the plant's
/// right-hand side with the Baumgarte terms (which add the pair -alpha, -alpha of
/// the constraint directions), the Jacobian a central difference. Largest real
/// part first.
fn frozen_eigenvalues(text: &str, t_lin: f64) -> Vec<(f64, f64)> {
    use flexarm::contact::ContactLaw;
    use flexarm::sim::{ContactMode, Plant, SurfaceContact};
    let sc = Scenario::parse(text, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    while sim.t() < t_lin - 1e-9 {
        sim.step().unwrap();
    }
    assert!(sim.plant().mode == ContactMode::Rigid, "in contact at {t_lin} s");
    let model = sim.model().clone();
    let d = model.dof();
    let mut law = sim.controller().as_any().downcast_ref::<RealisableSurface>().unwrap().clone();
    law.settings.velocity_filter_hz = 0.0;
    let set_force = law.settings.normal_force_desired_off_centre();
    let mut x0 = sim.state().to_vec();
    x0.push(law.force_integral);
    let t = sim.t();
    let mut plant = Plant::new(model);
    plant.surface = Some(SurfaceContact { surface: sc.file.surface.surface().unwrap(), law: ContactLaw::Rigid { restitution: 0.0 } });
    plant.mode = ContactMode::Rigid;
    plant.continuous = true;
    plant.control = Box::new(law);
    let mut field = |x: &[f64]| -> Vec<f64> {
        plant.control.as_any_mut().downcast_mut::<RealisableSurface>().unwrap().force_integral = x[2 * d];
        let mut dy = vec![0.0; 2 * d];
        plant.eval(t, &x[..2 * d], &mut dy).unwrap();
        dy.push(set_force - plant.contact.normal_force);
        dy
    };
    let nz = x0.len();
    let mut jac = vec![0.0; nz * nz];
    let mut x = x0.clone();
    for j in 0..nz {
        let h = 1e-7 * (1.0 + x0[j].abs());
        x[j] = x0[j] + h;
        let fp = field(&x);
        x[j] = x0[j] - h;
        let fm = field(&x);
        x[j] = x0[j];
        for i in 0..nz {
            jac[i * nz + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let m = nalgebra::DMatrix::from_row_slice(nz, nz, &jac);
    let mut ev: Vec<(f64, f64)> = m.complex_eigenvalues().iter().map(|c| (c.re, c.im)).collect();
    ev.sort_by(|a, b| b.0.total_cmp(&a.0));
    ev
}

#[test]
fn the_linearised_closed_loop_is_stable_on_the_wall_and_the_offset_circle() {
    for (name, text) in [("wall", WALL), ("offset-circle", OFFSET_CIRCLE)] {
        for t_lin in [4.0, 6.0, 8.0] {
            let ev = frozen_eigenvalues(text, t_lin);
            let shown: Vec<String> = ev.iter().map(|(re, im)| format!("{re:.3}{im:+.3}i")).collect();
            eprintln!("{name} at {t_lin} s: {}", shown.join(", "));
            assert!(ev[0].0 < 0.0, "{name} at {t_lin} s: eigenvalue {:?} in the right half-plane", ev[0]);
        }
    }
}
