//! The residual law (`Simulator::with_residual`): each period's torques are the
//! base law's plus the caller's residual for that period.
//!
//! Checked against independent runs: a zero residual is the base law itself, bit
//! for bit; on the zero-torque base a residual is the external law with the same
//! torques, bit for bit; on a law with state (hybrid: phase latch, force
//! integral) each period's held torque is the residual plus what a separate copy
//! of the base law, fed the sensors of that period's start, returns.

use flexarm::control::{Controller, Residual};
use flexarm::sim::{Log, Simulator};
use flexarm::{Error, Scenario};

const PAPER: &str = include_str!("../examples/choi1998.toml");

/// The paper case with `kind`, F* = 2.31 N, for `duration` s.
fn scenario(kind: &str, duration: f64) -> Scenario {
    let text = PAPER
        .replacen("kind = \"hamiltonian\"", &format!("kind = \"{kind}\"\nforce_desired = 2.31"), 1)
        .replacen("duration = 15.0", &format!("duration = {duration}"), 1);
    Scenario::parse(&text, None).unwrap()
}

/// The residual commanded for the period starting at `t`, N m.
fn residual_at(t: f64) -> [f64; 2] {
    [0.8 * (7.0 * t).sin(), -0.2 * (3.0 * t).cos()]
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn assert_same_log(a: &Log, b: &Log) {
    assert_eq!(a.len(), b.len());
    for (name, x, y) in [
        ("theta", &a.theta, &b.theta),
        ("theta_dot", &a.theta_dot, &b.theta_dot),
        ("q", &a.q, &b.q),
        ("q_dot", &a.q_dot, &b.q_dot),
        ("tau", &a.tau, &b.tau),
        ("normal_force", &a.normal_force, &b.normal_force),
        ("lambda", &a.lambda, &b.lambda),
    ] {
        assert_eq!(bits(x), bits(y), "{name} differs");
    }
    assert_eq!(a.in_contact, b.in_contact);
}

#[test]
fn a_zero_residual_is_the_base_law_bit_for_bit() {
    // Through the touch (about 3.6 s) and the force ramp.
    for kind in ["hybrid", "hamiltonian"] {
        let sc = scenario(kind, 4.5);
        let mut base = Simulator::new(&sc).unwrap();
        base.run().unwrap();
        let mut res = Simulator::with_residual(&sc).unwrap();
        assert_eq!(res.controller().name(), "residual");
        while !res.finished() {
            res.step_with_torque([0.0, 0.0]).unwrap();
        }
        assert!(base.stats().first_touch.is_some(), "{kind}: the run must reach the surface");
        assert_same_log(base.log(), res.log());
        // The log's references and phase are the base law's.
        assert_eq!(bits(&base.log().theta_desired), bits(&res.log().theta_desired));
        assert_eq!(base.log().phase, res.log().phase);
    }
}

#[test]
fn a_residual_on_zero_torque_is_the_external_law() {
    let sc = scenario("none", 0.5);
    let mut res = Simulator::with_residual(&sc).unwrap();
    let mut ext = Simulator::new(&scenario("external", 0.5)).unwrap();
    while !res.finished() {
        let r = residual_at(res.t());
        res.step_with_torque(r).unwrap();
        ext.step_with_torque(r).unwrap();
    }
    assert_same_log(ext.log(), res.log());
    // It moved: the residual torques did work on the arm.
    let th = &res.log().theta;
    assert!((th[th.len() - 2] - th[0]).abs() > 1e-3);
}

#[test]
fn each_period_holds_the_base_laws_torque_plus_the_residual() {
    let sc = scenario("hybrid", 4.0);
    let mut sim = Simulator::with_residual(&sc).unwrap();
    // A separate copy of the base law as built, fed the same sensor samples.
    let mut base: Box<dyn Controller> = Simulator::new(&sc).unwrap().controller().clone_box();
    let period = sim.period();
    let mut periods = 0;
    let mut touched = false;
    while !sim.finished() {
        let reading = sim.sensors().unwrap();
        let expected = base.sample(sim.model(), &reading.as_sensors(), period).unwrap();
        let r = residual_at(sim.t());
        sim.step_with_torque(r).unwrap();
        let held = sim.torque();
        assert_eq!(held[0].to_bits(), (expected[0] + r[0]).to_bits(), "tau1 at t = {}", reading.t);
        assert_eq!(held[1].to_bits(), (expected[1] + r[1]).to_bits(), "tau2 at t = {}", reading.t);
        let law = sim.controller().as_any().downcast_ref::<Residual>().unwrap();
        assert_eq!(law.base_torque(), expected);
        assert_eq!(law.residual(), r);
        touched |= reading.in_contact;
        periods += 1;
    }
    assert_eq!(periods, 4000);
    assert!(touched, "the check must cover the contact phase");
}

#[test]
fn a_period_without_a_residual_is_refused_and_can_be_sampled_again() {
    let sc = scenario("hybrid", 0.1);
    let mut sim = Simulator::with_residual(&sc).unwrap();
    let err = sim.step().unwrap_err().to_string();
    assert!(err.contains("no residual torques given"), "{err}");
    assert_eq!(sim.t(), 0.0);
    sim.step_with_torque([0.1, 0.0]).unwrap();
    assert!(sim.t() > 0.0);
    let err = sim.step_with_torque([f64::NAN, 0.0]).unwrap_err().to_string();
    assert!(err.contains("finite"), "{err}");
}

#[test]
fn residuals_are_refused_on_the_external_law_and_in_continuous_time() {
    let err = Simulator::with_residual(&scenario("external", 0.1)).unwrap_err();
    assert!(matches!(err, Error::Scenario(_)), "{err}");
    assert!(err.to_string().contains("controller.kind"), "{err}");
    let text = PAPER.replacen("rate_hz = 1000.0", "rate_hz = 0.0", 1);
    let err = Simulator::with_residual(&Scenario::parse(&text, None).unwrap()).unwrap_err();
    assert!(err.to_string().contains("controller.rate_hz"), "{err}");
    let external = Box::new(flexarm::control::External::new(flexarm::control::LambdaForm::Joint));
    assert!(Residual::new(external).is_err());
}
