//! `flexarm run` on a rigid ceiling with strong kinetic friction: the Painlevé
//! case (tests/friction.rs in the root package has the physics) stops the run
//! with exit 1 and a message naming the time and the quantity, the log written
//! so far kept.

mod common;

use common::{example_with, flexarm_in, stderr, TempDir};
use serde_json::Value;

#[test]
fn the_painleve_case_exits_1_and_keeps_its_log() {
    let dir = TempDir::new("painleve");
    // The ceiling y = 0.6465 m through the tip at theta = [0.3, 1.2] rad, free
    // below (joint 1's side); the tip thrown onto it at 0.05 m/s while sliding
    // along it at 0.1 m/s. There G M^-1 T^T / G M^-1 G^T = 7.9, so slip with
    // mu_k = 0.5 has a negative normal-force denominator.
    let text = example_with(
        "free-vibration.toml",
        &[
            ("shape = ", "shape = \"line\"\npoint = [0.5130368453966544, 0.646507596632697]\nnormal = [0.0, -1.0]\nside = \"outside\"\n\n[contact]\nmodel = \"rigid\"\nfriction_static = 0.5\nfriction_kinetic = 0.5"),
            ("theta = ", "theta = [0.3, 1.2]"),
            ("theta_dot = ", "theta_dot = [0.12220189121762967, -0.3589079712660933]"),
            ("q = ", "q = [0.0, 0.0]"),
            ("duration = ", "duration = 0.05"),
        ],
    );
    std::fs::write(dir.join("painleve.toml"), text).unwrap();
    let out = flexarm_in(&dir.0, &["run", "painleve.toml", "-o", "p.mcap", "--json"]);
    assert_eq!(out.status.code(), Some(1), "stderr: {}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.starts_with("error: ") && err.contains("Painlevé") && err.contains("t = ") && err.contains("mu_k = 0.5") && !err.contains("panicked"),
        "{err}"
    );
    let summary: Value = serde_json::from_slice(&out.stdout).expect("the summary is JSON");
    assert_eq!(summary["status"], "failed");
    let samples = summary["samples"].as_u64().unwrap();
    assert!(samples >= 1, "{samples} samples");
    assert_eq!(dir.entries(), vec!["p.mcap", "painleve.toml"]);
    assert!(std::fs::metadata(dir.join("p.mcap")).unwrap().len() > 0);
}
