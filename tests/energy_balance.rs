//! The energy balance of a run (crate flexarm_core::energy): the change of the free
//! Hamiltonian against the work of the torques, the dissipation (modal damping,
//! friction, impacts, a compliant surface's damper) and the stored spring energy.
//! The residual is the integrator's error: it falls with `sim.rtol` on the paper
//! case (rigid contact with a plastic impact, zero-order hold), with the law
//! evaluated continuously, on a compliant surface, on the wall with friction and
//! with modal damping.

use flexarm::sim::{Log, Simulator};
use flexarm::Scenario;

/// `example` with the `key = value` lines replaced (keys unique in the file).
fn scenario(example: &str, replace: &[(&str, &str)]) -> Scenario {
    let path = format!("{}/examples/{example}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    for (key, value) in replace {
        let i = lines
            .iter()
            .position(|l| l.split('=').next().map(str::trim) == Some(*key))
            .unwrap_or_else(|| panic!("{example}: no key {key}"));
        lines[i] = format!("{key} = {value}");
    }
    Scenario::parse(&lines.join("\n"), Some(example.into())).unwrap()
}

fn run(sc: &Scenario) -> Log {
    let mut sim = Simulator::new(sc).unwrap();
    sim.run().unwrap();
    sim.take_log()
}

/// max |residual| over the rows, J.
fn residual_max(log: &Log) -> f64 {
    log.residual.iter().fold(0.0, |m, r| m.max(r.abs()))
}

/// The energy scale of a run: the largest of |H - H0|, the torque work and the
/// dissipations over the rows, J.
fn scale(log: &Log) -> f64 {
    let h0 = log.energy[0];
    let mut s: f64 = 0.0;
    for i in 0..log.len() {
        for x in [
            log.energy[i] - h0,
            log.work_torque[i],
            log.dissipation_modal[i],
            log.dissipation_friction[i],
            log.dissipation_impact[i],
            log.contact_potential[i],
            log.dissipation_contact[i],
        ] {
            s = s.max(x.abs());
        }
    }
    s
}

/// The residual's definition holds on every row (the log's own columns).
fn check_rows(log: &Log) {
    let (h0, v0) = (log.energy[0], log.contact_potential[0]);
    for i in 0..log.len() {
        let r = log.energy[i] - h0 - log.work_torque[i]
            + log.dissipation_modal[i]
            + log.dissipation_friction[i]
            + log.dissipation_impact[i]
            + (log.contact_potential[i] - v0)
            + log.dissipation_contact[i];
        assert!((r - log.residual[i]).abs() <= 1e-12 * (1.0 + scale(log)), "row {i}: {r} vs {}", log.residual[i]);
    }
    assert_eq!(log.residual[0], 0.0);
}

/// Runs `example` (with `replace`) at rtol 1e-6, 1e-8 and 1e-10 (atol 1e-2 rtol)
/// and returns the logs, printing max |residual| against rtol.
fn convergence(name: &str, example: &str, replace: &[(&str, &str)]) -> Vec<Log> {
    let mut logs = Vec::new();
    for rtol in [1e-6, 1e-8, 1e-10] {
        let (r, a) = (format!("{rtol:e}"), format!("{:e}", 1e-2 * rtol));
        let mut edits: Vec<(&str, &str)> = replace.to_vec();
        edits.push(("rtol", &r));
        edits.push(("atol", &a));
        let log = run(&scenario(example, &edits));
        check_rows(&log);
        println!(
            "{name}: rtol {rtol:e}: max |residual| {:.3e} J, scale {:.4} J (relative {:.3e}); final W_tau {:.6} D_modal {:.3e} D_friction {:.6} D_impact {:.6} V_c {:.3e} D_contact {:.6}",
            residual_max(&log),
            scale(&log),
            residual_max(&log) / scale(&log),
            log.work_torque.last().unwrap(),
            log.dissipation_modal.last().unwrap(),
            log.dissipation_friction.last().unwrap(),
            log.dissipation_impact.last().unwrap(),
            log.contact_potential.last().unwrap(),
            log.dissipation_contact.last().unwrap(),
        );
        logs.push(log);
    }
    logs
}

/// The residual falls with rtol: tenfold or more per hundredfold in rtol, and at
/// the tightest tolerance it is below `bound` of the run's energy scale.
fn assert_converges(name: &str, logs: &[Log], bound: f64) {
    let r: Vec<f64> = logs.iter().map(residual_max).collect();
    assert!(r[1] < 0.1 * r[0] && r[2] < 0.1 * r[1], "{name}: max |residual| {r:?} for rtol 1e-6, 1e-8, 1e-10");
    let s = scale(&logs[2]);
    assert!(r[2] < bound * s, "{name}: residual {:e} J of a scale {s} J", r[2]);
}

#[test]
fn paper_case_balance_converges_with_rtol() {
    // 5 s: the approach, the touch at 3.64 s (a plastic impact) and the switch.
    let logs = convergence("paper case", "choi1998.toml", &[("duration", "5.0")]);
    let log = &logs[2];
    let last = log.len() - 1;
    // The torques did work, the plastic impact took energy out, nothing else flows.
    assert!(log.work_torque[last] > 0.0);
    assert!(log.dissipation_impact[last] > 0.0);
    assert_eq!((log.dissipation_modal[last], log.dissipation_friction[last], log.dissipation_contact[last]), (0.0, 0.0, 0.0));
    assert_converges("paper case", &logs, 1e-8);
}

/// The paper case with the axial shortening (`arm.link2.axial_shortening`, issue
/// 30): the closed loop's balance (torque work, the impact) converges with rtol as
/// without it.
#[test]
fn axial_shortening_balance_converges_with_rtol() {
    let logs = convergence("paper case with the axial shortening", "choi1998.toml", &[("duration", "5.0"), ("hub_inertia", "0.0\naxial_shortening = true")]);
    assert!(logs[0].dissipation_impact.last().unwrap() > &1e-3);
    assert_converges("paper case with the axial shortening", &logs, 1e-8);
}

#[test]
fn continuous_law_balance_converges_with_rtol() {
    // rate_hz = 0: the torque work by quadrature on the dense output.
    let logs = convergence("paper case, continuous", "choi1998.toml", &[("duration", "5.0"), ("rate_hz", "0.0"), ("dt", "1.0e-2")]);
    assert!(logs[2].work_torque.last().unwrap() > &0.0);
    assert_converges("paper case, continuous", &logs, 1e-8);
}

#[test]
fn actuator_lag_and_slew_limit_balance_converges_with_rtol() {
    // The applied torque moves within each period (a ramp at the slew limit, then
    // the current loop's exponential): its work by quadrature along the steps,
    // the steps cut where a ramp ends. Through the touch and the pressing.
    let mut logs = Vec::new();
    for rtol in [1e-6, 1e-8, 1e-10] {
        let base = scenario("choi1998.toml", &[("duration", "4.0"), ("rtol", &format!("{rtol:e}")), ("atol", &format!("{:e}", 1e-2 * rtol))]);
        let text = base.text.clone()
            + "\n[actuator]\ntorque_constant = [1.0, 1.0]\ncurrent_limit = [40.0, 10.0]\nrate_limit = [1000.0, 200.0]\nbandwidth_hz = [500.0, 500.0]\n";
        let log = run(&Scenario::parse(&text, Some("choi1998.toml".into())).unwrap());
        check_rows(&log);
        println!("lag and slew: rtol {rtol:e}: max |residual| {:.3e} J, scale {:.4} J", residual_max(&log), scale(&log));
        logs.push(log);
    }
    assert!(logs[2].work_torque.last().unwrap() > &0.0);
    // The slew limit binds on some rows (the torque's rate at the limit), the
    // current limit on some commands.
    let log = &logs[2];
    let slewing = (1..log.len())
        .filter(|&i| (0..2).any(|j| ((log.tau[2 * i + j] - log.tau[2 * (i - 1) + j]) / (log.t[i] - log.t[i - 1])).abs() > 0.99 * [1000.0, 200.0][j]))
        .count();
    assert!(slewing > 50, "{slewing} rows at the slew limit");
    assert!(log.saturated.iter().any(|s| *s), "a command clipped");
    assert_converges("lag and slew limit", &logs, 1e-8);
}

#[test]
fn compliant_surface_balance_converges_with_rtol() {
    let logs = convergence("compliant", "compliant-surface.toml", &[("duration", "5.0")]);
    let log = &logs[2];
    let last = log.len() - 1;
    // Pressed into the pad: spring energy stored, the damper dissipated some.
    assert!(log.contact_potential[last] > 0.0);
    assert!(log.dissipation_contact[last] > 0.0);
    assert!(log.dissipation_contact.iter().all(|d| *d >= -1e-9), "the pad's dissipation is never negative");
    assert_converges("compliant", &logs, 1e-8);
}

#[test]
fn wall_friction_balance_converges_with_rtol() {
    let logs = convergence("wall with friction", "wall-friction.toml", &[("duration", "4.0")]);
    let log = &logs[2];
    let last = log.len() - 1;
    assert!(log.dissipation_friction[last] > 0.0, "friction took energy out");
    assert_converges("wall with friction", &logs, 1e-8);
}

#[test]
fn modal_damping_balance_converges_with_rtol() {
    // Free vibration, zero torque, 2 % modal damping: H falls by D_modal alone.
    let logs = convergence("modal damping", "free-vibration.toml", &[("damping_ratio", "0.02"), ("duration", "2.0")]);
    let log = &logs[2];
    let last = log.len() - 1;
    assert_eq!(log.work_torque[last], 0.0);
    let dh = log.energy[last] - log.energy[0];
    assert!(dh < 0.0 && log.dissipation_modal[last] > 0.0);
    assert!((dh + log.dissipation_modal[last]).abs() < 1e-6 * dh.abs(), "dH {dh} vs D_modal {}", log.dissipation_modal[last]);
    assert_converges("modal damping", &logs, 1e-8);
}

/// `text` (free-vibration.toml edited) run at rtol 1e-6, 1e-8 and 1e-10 (atol
/// 1e-2 of each), in that order.
fn runs_at_rtols(text: &str) -> Vec<Log> {
    ["1.0e-6", "1.0e-8", "1.0e-10"]
        .iter()
        .map(|rtol| {
            let atol = format!("{:e}", rtol.parse::<f64>().unwrap() * 1e-2);
            let t = text
                .lines()
                .map(|l| match l.split('=').next().map(str::trim) {
                    Some("rtol") => format!("rtol = {rtol}"),
                    Some("atol") => format!("atol = {atol}"),
                    _ => l.to_owned(),
                })
                .collect::<Vec<_>>()
                .join("\n");
            run(&Scenario::parse(&t, Some("free-vibration.toml".into())).unwrap())
        })
        .collect()
}

#[test]
fn joint_damping_balance_converges_with_rtol() {
    // Free vibration, zero torque, joint viscous friction alone (arm.joint_damping):
    // H falls by the joints' b theta_dot^2, counted in D_modal. The example has no
    // such key: an [arm] table with it goes before [arm.link1].
    let base = scenario("free-vibration.toml", &[("duration", "2.0")]);
    let text = base.text.replacen("[arm.link1]", "[arm]\njoint_damping = [0.3, 0.02]\n\n[arm.link1]", 1);
    assert_ne!(text, base.text, "free-vibration.toml has an [arm.link1] table");
    let logs = runs_at_rtols(&text);
    let log = &logs[2];
    let last = log.len() - 1;
    let dh = log.energy[last] - log.energy[0];
    assert!(dh < 0.0 && log.dissipation_modal[last] > 0.0);
    assert!((dh + log.dissipation_modal[last]).abs() < 1e-6 * dh.abs(), "dH {dh} vs D {}", log.dissipation_modal[last]);
    assert_converges("joint damping", &logs, 1e-8);
}

#[test]
fn conservative_run_residual_is_the_energy_change() {
    let log = run(&scenario("free-vibration.toml", &[("duration", "1.0")]));
    let h0 = log.energy[0];
    for i in 0..log.len() {
        assert_eq!(log.work_torque[i], 0.0);
        assert_eq!(log.dissipation_modal[i] + log.dissipation_friction[i] + log.dissipation_impact[i], 0.0);
        assert_eq!(log.residual[i], log.energy[i] - h0);
    }
}

#[test]
fn joint_coulomb_balance_converges_with_rtol() {
    // Free vibration, zero torque, joint Coulomb friction alone (arm.joint_coulomb,
    // regularised over 1e-2 rad/s): H falls by c_i theta_i_dot tanh(theta_i_dot /
    // v_s), counted in D_friction.
    let base = scenario("free-vibration.toml", &[("duration", "2.0")]);
    let text = base.text.replacen("[arm.link1]", "[arm]\njoint_coulomb = [0.2, 0.01]\njoint_coulomb_speed = 1.0e-2\n\n[arm.link1]", 1);
    assert_ne!(text, base.text);
    let logs = runs_at_rtols(&text);
    let log = &logs[2];
    let last = log.len() - 1;
    let dh = log.energy[last] - log.energy[0];
    assert!(dh < 0.0 && log.dissipation_friction[last] > 0.0 && log.dissipation_modal[last] == 0.0);
    assert!((dh + log.dissipation_friction[last]).abs() < 1e-6 * dh.abs(), "dH {dh} vs D {}", log.dissipation_friction[last]);
    assert_converges("joint Coulomb friction", &logs, 1e-8);
}
