//! Replay: the paper case run by the realisable law, its torques recorded per
//! control period, then run again as `controller.kind = "external"` with those
//! torques, gives the same trajectory to the bit: every logged signal of the plant
//! (state, energy, torques, contact) is identical; the law's own signals
//! (references, desired multipliers, phase) are the external law's defaults.

use flexarm::sim::{Log, Phase, Simulator};
use flexarm::Scenario;

const PAPER: &str = include_str!("../examples/choi1998.toml");

fn external(text: &str) -> Scenario {
    Scenario::parse(&text.replacen("kind = \"hamiltonian\"", "kind = \"external\"", 1), None).unwrap()
}

/// The bits of every plant signal of `log`.
fn plant_signals(log: &Log) -> Vec<(&'static str, Vec<u64>)> {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    vec![
        ("t", bits(&log.t)),
        ("theta", bits(&log.theta)),
        ("theta_dot", bits(&log.theta_dot)),
        ("q", bits(&log.q)),
        ("q_dot", bits(&log.q_dot)),
        ("tip", bits(&log.tip)),
        ("tip_deflection", bits(&log.tip_deflection)),
        ("energy", bits(&log.energy)),
        ("tau", bits(&log.tau)),
        ("lambda", bits(&log.lambda)),
        ("normal_force", bits(&log.normal_force)),
        ("radius_error", bits(&log.radius_error)),
        ("in_contact", log.in_contact.iter().map(|&b| b as u64).collect()),
    ]
}

fn assert_same_plant(a: &Log, b: &Log) {
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in plant_signals(a).into_iter().zip(plant_signals(b)) {
        if let Some(i) = x.iter().zip(&y).position(|(p, q)| p != q) {
            panic!("{name} differs first at element {i}");
        }
    }
}

/// Runs `sc` with its own law, returning the log and the torques of each period.
fn record(sc: &Scenario) -> (Log, Vec<[f64; 2]>, u64) {
    let mut sim = Simulator::new(sc).unwrap();
    let mut tau = Vec::new();
    while !sim.finished() {
        sim.step().unwrap();
        tau.push(sim.torque());
    }
    let events = sim.stats().contact_events;
    (sim.take_log(), tau, events)
}

#[test]
fn paper_case_replayed_through_step_with_torque_is_identical() {
    let (log, tau, events) = record(&Scenario::parse(PAPER, None).unwrap());
    assert_eq!(tau.len(), 15_000);
    let mut sim = Simulator::new(&external(PAPER)).unwrap();
    for t in &tau {
        sim.step_with_torque(*t).unwrap();
    }
    assert!(sim.finished());
    assert_eq!(sim.stats().contact_events, events);
    assert_same_plant(&log, sim.log());
    // The external law has no references or phase.
    assert!(sim.log().phase.iter().all(|p| *p == Phase::Free));
    assert!(sim.log().theta_desired.iter().all(|x| *x == 0.0));
    // The realisable law's run had both phases.
    assert!(log.phase.contains(&Phase::Contact));
}

/// The compliant surface and the cartesian multiplier form replay to the bit too.
#[test]
fn compliant_and_cartesian_cases_replay_identically() {
    for (from, to) in [("model = \"rigid\"", "model = \"compliant\""), ("lambda_form = \"joint\"", "lambda_form = \"cartesian\"")] {
        let text = PAPER.replacen(from, to, 1).replacen("duration = 15.0", "duration = 6.0", 1);
        let (log, tau, _) = record(&Scenario::parse(&text, None).unwrap());
        let mut sim = Simulator::new(&external(&text)).unwrap();
        for t in &tau {
            sim.step_with_torque(*t).unwrap();
        }
        assert_same_plant(&log, sim.log());
    }
}

#[test]
fn external_law_refuses_a_missing_torque_and_other_laws_refuse_one() {
    let mut sim = Simulator::new(&external(PAPER)).unwrap();
    let err = sim.step().unwrap_err().to_string();
    assert!(err.contains("no torques given"), "{err}");
    assert_eq!(sim.t(), 0.0);
    // A non-finite torque is refused, the state untouched.
    assert!(sim.step_with_torque([f64::NAN, 0.0]).is_err());
    assert_eq!(sim.t(), 0.0);
    sim.step_with_torque([0.1, 0.0]).unwrap();
    assert!((sim.t() - 1e-3).abs() < 1e-15);

    let mut own = Simulator::new(&Scenario::parse(PAPER, None).unwrap()).unwrap();
    let err = own.step_with_torque([0.0, 0.0]).unwrap_err().to_string();
    assert!(err.contains("computes its own torques"), "{err}");
    assert_eq!(own.t(), 0.0);
}

#[test]
fn external_law_refuses_continuous_time() {
    let text = PAPER.replacen("kind = \"hamiltonian\"", "kind = \"external\"", 1).replacen("rate_hz = 1000.0", "rate_hz = 0.0", 1);
    let err = Scenario::parse(&text, None).map(|sc| Simulator::new(&sc).map(drop));
    let msg = match err {
        Err(e) => e.to_string(),
        Ok(Err(e)) => e.to_string(),
        Ok(Ok(())) => panic!("rate_hz = 0 accepted for external"),
    };
    assert!(msg.contains("controller.rate_hz") && msg.contains("zero-order hold"), "{msg}");
}

/// A reset simulator runs exactly like a new one: to the start, and to a state
/// taken from the middle of a run.
#[test]
fn reset_runs_like_a_new_simulator() {
    let text = PAPER.replacen("duration = 15.0", "duration = 6.0", 1);
    let sc = Scenario::parse(&text, None).unwrap();
    let mut fresh = Simulator::new(&sc).unwrap();
    fresh.run().unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    for _ in 0..3500 {
        sim.step().unwrap();
    }
    let (a_mid, v_mid) = (sim.a().to_vec(), sim.a_dot().unwrap());
    sim.reset(None, None, 0.0).unwrap();
    assert_eq!(sim.log().len(), 0);
    sim.run().unwrap();
    assert_eq!(sim.stats(), fresh.stats());
    assert_same_plant(fresh.log(), sim.log());
    assert_eq!(fresh.log().phase, sim.log().phase);
    assert_eq!(fresh.log().theta_desired, sim.log().theta_desired);

    // Restarted mid-way at t = 1 s from the state at 3.5 s (in contact): the
    // law's latched phase and integral restart too, so it approaches again.
    sim.reset(Some(&a_mid), Some(&v_mid), 1.0).unwrap();
    assert_eq!(sim.t(), 1.0);
    sim.step().unwrap();
    assert_eq!(sim.log().t[0], 1.0);
    assert_eq!(sim.log().phase[0], Phase::Approach);

    // Bad states leave the simulator as it was.
    let before = (sim.t(), sim.state().to_vec(), sim.log().len());
    let mut inside = a_mid.clone();
    inside[1] += 0.3; // elbow folded: the tip inside the circle, the wrong side
    for (a, v, t) in [
        (vec![0.0; 3], v_mid.clone(), 0.0),
        (vec![f64::NAN, 0.0, 0.0, 0.0], v_mid.clone(), 0.0),
        (inside, v_mid.clone(), 0.0),
        (a_mid.clone(), v_mid.clone(), 6.0),
        (a_mid.clone(), v_mid.clone(), f64::NAN),
    ] {
        assert!(sim.reset(Some(&a), Some(&v), t).is_err());
        assert_eq!((sim.t(), sim.state().to_vec(), sim.log().len()), before);
    }
}

/// The torques played back from a schedule (what `flexarm run --torques` does),
/// written out as CSV text and read back, replay the paper case to the bit too.
#[test]
fn paper_case_replayed_from_a_torque_file_is_identical() {
    use flexarm::control::external::{External, TorqueSchedule};
    use flexarm::control::LambdaForm;
    let text = PAPER.replacen("duration = 15.0", "duration = 5.0", 1);
    let (log, tau, _) = record(&Scenario::parse(&text, None).unwrap());
    let times: Vec<f64> = (0..tau.len()).map(|k| k as f64 * 1e-3).collect();
    let csv = TorqueSchedule::new(times, tau).unwrap().to_csv();
    let schedule = TorqueSchedule::parse_csv(&csv, "tau.csv").unwrap();
    let ext = external(&text);
    let mut sim = Simulator::with_controller(&ext, Box::new(External::with_schedule(LambdaForm::Joint, schedule))).unwrap();
    sim.run().unwrap();
    assert_same_plant(&log, sim.log());
}
