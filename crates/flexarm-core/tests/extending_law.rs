//! docs/extending.md's recipe for a law, followed once: the test-only law
//! `test-pd` (crates/flexarm-core/src/control/test_pd.rs, cargo feature `test-law`,
//! which only this crate's tests enable) is chosen by a scenario's
//! `controller.kind`, its `[controller.test_pd]` table is parsed and checked by
//! the scenario, the registry builds it, and the simulator runs it: its torques are
//! its formula, `tau = Kp (theta* - theta) - Kd theta_dot`, at every logged sample,
//! and it brings joint 1 to its target.

#[path = "../../../tests/support/paper.rs"]
mod paper;

use flexarm_core::scenario::Scenario;
use flexarm_core::sim::Simulator;

const KP: [f64; 2] = [10.0, 0.5];
const KD: [f64; 2] = [5.0, 0.2];
// Joint 2 slow beside the beam (4.8 against 34 rad/s): the PD moves the arm, not the modes.
const TARGET: [f64; 2] = [0.3, 0.6];

/// The paper's arm (damped a little, with a hub at joint 2) off any surface, run by
/// the test law.
fn scenario(rate_hz: f64, stiffness: &str) -> String {
    let mut arm = paper::paper_arm();
    let link2 = arm["link2"].as_table_mut().expect("[arm.link2]");
    link2.insert("damping_ratio".into(), 0.01.into());
    link2.insert("hub_inertia".into(), 0.01.into());
    format!(
        r#"name = "test-pd"
{}
[surface]
shape = "none"
[controller]
kind = "test-pd"
rate_hz = {rate_hz:?}
[controller.test_pd]
target = [{}, {}]
stiffness = {stiffness}
damping = [{}, {}]
[initial]
theta = [0.0, 0.5]
[sim]
duration = 15.0
integrator = "rk45"
rtol = 1.0e-9
atol = 1.0e-12
dt = 1.0e-3
log_rate_hz = {rate_hz:?}
"#,
        paper::arm_tables(arm),
        TARGET[0],
        TARGET[1],
        KD[0],
        KD[1]
    )
}

fn stiffness() -> String {
    format!("[{}, {}]", KP[0], KP[1])
}

#[test]
fn the_test_law_is_chosen_by_its_kind_and_checks_its_table() {
    let sc = Scenario::parse(&scenario(100.0, &stiffness()), Some("test-pd.toml".into())).unwrap();
    assert_eq!(sc.experiment.controller.kind.name(), "test-pd");
    assert_eq!(sc.experiment.controller.test_pd.stiffness, KP);
    // Its table is checked like a shipped law's: the key, the file, the range.
    let err = Scenario::parse(&scenario(100.0, "[-1.0, 2.0]"), Some("bad.toml".into())).unwrap_err().to_string();
    assert!(err.contains("bad.toml") && err.contains("controller.test_pd.stiffness") && err.contains(">= 0"), "{err}");
    let err = Scenario::parse(&scenario(100.0, "[1.0]"), Some("bad.toml".into())).unwrap_err().to_string();
    assert!(err.contains("controller.test_pd.stiffness") && err.contains("2 values"), "{err}");
}

#[test]
fn the_registry_builds_the_test_law_and_its_torques_are_its_formula() {
    // At 1 kHz, as the shipped laws run, and 200 Hz; the hub's rotor inertia keeps
    // the sampled joint-2 damping away from the beam root's fast motion.
    for rate_hz in [200.0, 1000.0] {
        let sc = Scenario::parse(&scenario(rate_hz, &stiffness()), None).unwrap();
        let mut sim = Simulator::new(&sc).unwrap();
        sim.run().unwrap();
        let log = sim.take_log();
        let n = log.len();
        assert_eq!(n, (15.0 * rate_hz) as usize + 1);
        let mut worst = 0.0f64;
        for i in 0..n - 1 {
            for j in 0..2 {
                // A row per sample: the torque held over the period from row i on
                // (logged with the next row, the period's end) is the formula at
                // row i's state.
                let want = KP[j] * (TARGET[j] - log.theta[2 * i + j]) - KD[j] * log.theta_dot[2 * i + j];
                worst = worst.max((log.tau[2 * (i + 1) + j] - want).abs());
            }
        }
        assert!(worst < 1e-12, "rate {rate_hz} Hz: torque differs from Kp e - Kd theta_dot by {worst:e} N m");
        // Joint 1 (overdamped against the arm's inertia, zeta 0.5) ends on its target.
        let e = log.theta[2 * (n - 1)] - TARGET[0];
        assert!(e.abs() < 1e-3, "rate {rate_hz} Hz: joint 1 ends {e:e} rad off its target");
    }
}
