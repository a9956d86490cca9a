//! `flexarm linearize`: the closed loop over one control period, as a user runs it
//! (the physics of the map is tested in tests/linearize.rs).

mod common;

use common::{assert_input_error, example, example_with, flexarm_in, stderr, TempDir};
use serde_json::Value;

/// The paper case at 8 s: in rigid contact, theta2 eliminated, the law's state and
/// the held torques in the state, an n x n matrix, multipliers sorted by modulus,
/// every one inside the unit circle (the run holds the surface).
#[test]
fn the_paper_case_linearises_stable_in_contact() {
    let dir = TempDir::new("linearize");
    let out = flexarm_in(&dir.0, &[std::path::Path::new("linearize"), &example("choi1998.toml"), "--at".as_ref(), "8".as_ref(), "--json".as_ref()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let js: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(js["contact"], "rigid");
    assert_eq!(js["eliminated"], "theta2");
    assert!((js["t"].as_f64().unwrap() - 8.0).abs() < 1e-9 && js["period"] == 1e-3);
    let names: Vec<&str> = js["names"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(names[..3], ["theta1", "q1", "q2"]);
    assert!(names.contains(&"force_integral (N m s)") && names.ends_with(&["tau1_held", "tau2_held"]), "{names:?}");
    let n = names.len();
    let rows = js["matrix"].as_array().unwrap();
    assert!(rows.len() == n && rows.iter().all(|r| r.as_array().unwrap().len() == n));
    let moduli: Vec<f64> = js["multipliers"].as_array().unwrap().iter().map(|m| m["modulus"].as_f64().unwrap()).collect();
    assert!(moduli.windows(2).all(|w| w[0] >= w[1]), "{moduli:?}");
    let rho = js["spectral_radius"].as_f64().unwrap();
    assert_eq!(rho, moduli[0]);
    assert!(rho < 1.0 && js["stable"] == true, "{rho}");

    // The table says the same.
    let out = flexarm_in(&dir.0, &[std::path::Path::new("linearize"), &example("choi1998.toml"), "--at".as_ref(), "8".as_ref()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("spectral radius 0.9989") && text.contains("locally stable"), "{text}");
}

/// Bad --at is input (exit 2, naming the option and the range); a run that fails
/// before T is a simulation failure (exit 1, naming when).
#[test]
fn bad_times_and_failing_runs_are_reported() {
    let dir = TempDir::new("linearize-bad");
    for at in ["-1", "15", "nan"] {
        let out = flexarm_in(&dir.0, &[std::path::Path::new("linearize"), &example("choi1998.toml"), "--at".as_ref(), at.as_ref()]);
        assert_input_error(&out, &["choi1998.toml", "--at", "0 <= T < sim.duration = 15 s"]);
    }
    // No law, no periods.
    let out = flexarm_in(&dir.0, &[std::path::Path::new("linearize"), &example("free-vibration.toml")]);
    assert_input_error(&out, &["free-vibration.toml", "controller.kind"]);
    // Four undamped modes: the sampled law diverges at 0.179 s.
    let text = example_with(
        "choi1998.toml",
        &[("modes =", "modes = 4"), ("q =", "q = [0.0, 0.0, 0.0, 0.0]"), ("q_dot =", "q_dot = [0.0, 0.0, 0.0, 0.0]")],
    );
    std::fs::write(dir.join("four.toml"), text).unwrap();
    let out = flexarm_in(&dir.0, &["linearize", "four.toml", "--at", "1"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("four.toml") && err.contains("failed before --at 1 s") && err.contains("0.179"), "{err}");
    // Before it diverges, the map says it will.
    let out = flexarm_in(&dir.0, &["linearize", "four.toml", "--at", "0.05", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let js: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(js["contact"], "free");
    assert!(js["spectral_radius"].as_f64().unwrap() > 1.0 && js["stable"] == false);
    assert_eq!(js["frozen"][0], "force_integral (N m s)");
}
