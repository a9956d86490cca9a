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
    // No law in the loop, in rigid contact (an arm in a vertical plane falls onto a
    // floor and stays there): the open-loop plant on the constraint manifold, one
    // joint angle eliminated, the normal force an output fed through by the torques
    // (tests/linearize_contact.rs checks A against the simulator's flow).
    let text = example_with(
        "choi1998.toml",
        &[
            ("kind =", "kind = \"none\""),
            ("shape =", "shape = \"line\"\npoint = [0.0, -0.5]\nnormal = [0.0, 1.0]"),
            ("radius =", ""),
            ("theta =", "theta = [-0.3, 0.0]"),
            ("duration =", "duration = 3.0"),
            ("[arm.link1]", "[arm]\ngravity = 9.81\n[arm.link1]"),
        ],
    );
    std::fs::write(dir.join("floor.toml"), text).unwrap();
    let out = flexarm_in(&dir.0, &["linearize", "floor.toml", "--at", "2", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let js: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((&js["contact"], &js["kind"]), (&Value::from("rigid"), &Value::from("continuous")));
    assert!(js["eliminated"] == "theta1" || js["eliminated"] == "theta2", "{}", js["eliminated"]);
    assert_eq!(js["a"].as_array().unwrap().len(), 6);
    assert_eq!(js["outputs"].as_array().unwrap().last().unwrap(), "normal_force");
    let d_force = js["d"].as_array().unwrap().last().unwrap().as_array().unwrap().clone();
    assert!(d_force.iter().any(|x| x.as_f64().unwrap().abs() > 1e-3), "{d_force:?}");
    let out = flexarm_in(&dir.0, &["linearize", "floor.toml", "--at", "2"]);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("on the constraint manifold"));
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

/// Without a law (controller.kind = "none", which used to be refused: issue 16)
/// the command linearises the open-loop plant in continuous time: A, B, C, D at
/// the state reached at T. At rest and straight, undamped: the kinematic rows of A
/// are [0, I], B acts on the accelerations only, D = 0, one undamped pair per mode,
/// each above the clamped beam's frequency (free joints raise the frequencies).
#[test]
fn without_a_law_the_open_loop_plant_is_linearised() {
    let dir = TempDir::new("linearize-none");
    let text = example_with("free-vibration.toml", &[("theta_dot =", "theta_dot = [0.0, 0.0]"), ("q =", "q = [0.0, 0.0]")]);
    std::fs::write(dir.join("rest.toml"), text).unwrap();
    let out = flexarm_in(&dir.0, &["linearize", "rest.toml", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let js: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((&js["kind"], &js["controller"], &js["contact"]), (&Value::from("continuous"), &Value::from("none"), &Value::from("free")));
    assert_eq!(js["t"], 0.0);
    let m = |key: &str| -> Vec<Vec<f64>> {
        js[key].as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect()).collect()
    };
    let (a, b, c, d) = (m("a"), m("b"), m("c"), m("d"));
    assert_eq!((a.len(), b.len(), c.len(), d.len()), (8, 8, 7, 7));
    for i in 0..4 {
        for j in 0..8 {
            assert_eq!(a[i][j], if j == i + 4 { 1.0 } else { 0.0 });
        }
        assert_eq!(b[i], [0.0, 0.0]);
    }
    assert!(d.iter().flatten().all(|&x| x == 0.0));
    assert!(b[4][0] > 0.0, "torque 1 accelerates joint 1");
    let pairs = js["oscillatory"].as_array().unwrap();
    assert_eq!(pairs.len(), 2);
    let out = flexarm_in(&dir.0, &["modes", "rest.toml", "--json"]);
    let modes: Value = serde_json::from_slice(&out.stdout).unwrap();
    for (p, clamped) in pairs.iter().zip(modes["modes"].as_array().unwrap()) {
        let (f, fc) = (p["frequency_hz"].as_f64().unwrap(), clamped["hz"].as_f64().unwrap());
        // Between the clamped beam and the pinned-free one ((3.9266 / 1.8751)^2 =
        // 4.39 times the clamped first frequency without tip mass): joint 2 has no
        // hub inertia and heavy link 1 barely moves.
        assert!(f > fc && f < 5.0 * fc, "{f} Hz against clamped {fc} Hz");
        assert!(p["damping_ratio"].as_f64().unwrap().abs() < 1e-6);
    }
    // The table says the same.
    let out = flexarm_in(&dir.0, &["linearize", "rest.toml"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("open-loop plant") && text.contains("f (Hz)"), "{text}");
}
