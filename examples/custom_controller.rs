//! Bring your own controller: a joint PD law, written outside the library, runs on
//! the flexible arm through the same interface as the shipped laws.
//!
//! `cargo run --example custom_controller` brings the paper's arm (free motion,
//! examples/free-vibration.toml: moving, link 2 bent) to the pose theta = [0.8, 0.6]
//! rad and prints how close it got. tests/custom_controller.rs runs it.

use flexarm::control::{Controller, Sensors};
use flexarm::model::Model;
use flexarm::sim::Simulator;
use flexarm::{Error, Scenario};

/// tau_i = kp_i (theta_i* - theta_i) - kd_i theta_dot_i, N m.
#[derive(Clone, Debug)]
struct JointPd {
    target: [f64; 2],
    kp: [f64; 2],
    kd: [f64; 2],
}

impl Controller for JointPd {
    fn name(&self) -> &str {
        "joint-pd"
    }

    fn sample(&mut self, _model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        let (theta, rate) = (s.theta(), s.theta_dot());
        Ok([0, 1].map(|i| self.kp[i] * (self.target[i] - theta[i]) - self.kd[i] * rate[i]))
    }
}

pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenario = Scenario::load(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/free-vibration.toml"))?;
    let law = JointPd { target: [0.8, 0.6], kp: [20.0, 0.5], kd: [8.0, 0.1] };
    let mut sim = Simulator::with_controller(&scenario, Box::new(law))?;
    let stats = sim.run()?;
    let (a, v) = (sim.a().to_vec(), sim.a_dot()?);
    let error = [a[0] - 0.8, a[1] - 0.6];
    println!(
        "t = {} s ({} steps): theta - theta* = [{:.2e}, {:.2e}] rad, theta_dot = [{:.2e}, {:.2e}] rad/s, tip deflection {:.2e} m",
        stats.t,
        stats.integrator.steps,
        error[0],
        error[1],
        v[0],
        v[1],
        sim.model().tip_deflection(&a)
    );
    if error.iter().chain(&v[..2]).any(|e| e.abs() > 1e-3) {
        return Err("the PD law did not bring the arm to the pose within 1e-3".into());
    }
    Ok(())
}
