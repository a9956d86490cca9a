//! `flexarm compare` through the binary: the paper case shortened to 6 s with the
//! realisable Hamiltonian law, no torque and the literal law (which diverges within
//! milliseconds of the touch); its files, its rows against `flexarm run`, and bad
//! input.

mod common;

use common::{assert_input_error, example, flexarm_in, png_size, stderr, stdout, with_duration, TempDir};
use std::path::Path;

const CONTROLLERS: &str = "hamiltonian,none,hamiltonian-literal";

/// The paper case shortened to 6 s (the realisable law touches at about 3.6 s),
/// written to `dir/short.toml`.
fn short_scenario(dir: &TempDir) -> std::path::PathBuf {
    let text = std::fs::read_to_string(example("choi1998.toml")).unwrap();
    let path = dir.join("short.toml");
    std::fs::write(&path, with_duration(&text, 6.0)).unwrap();
    path
}

/// CSV with quoted fields (RFC 4180): header and rows.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let split = |line: &str| -> Vec<String> {
        let (mut cells, mut cell, mut quoted, mut chars) = (Vec::new(), String::new(), false, line.chars().peekable());
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', true) if chars.peek() == Some(&'"') => {
                    cell.push('"');
                    chars.next();
                }
                ('"', _) => quoted = !quoted,
                (',', false) => cells.push(std::mem::take(&mut cell)),
                (c, _) => cell.push(c),
            }
        }
        cells.push(cell);
        cells
    };
    let mut lines = text.lines();
    let header = split(lines.next().unwrap());
    let rows: Vec<Vec<String>> = lines.map(split).collect();
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{r:?}");
    }
    (header, rows)
}

#[test]
fn compares_three_controllers_and_a_diverging_one_is_a_failed_row() {
    let dir = TempDir::new("compare");
    let scenario = short_scenario(&dir);
    let o = flexarm_in(&dir.0, &["compare", "short.toml", "--controllers", CONTROLLERS, "-o", "out"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let out = dir.join("out");

    // Every file, the figures valid PNGs of one or two 500 px panels (the
    // tracking error and its magnitude on a log axis; tau1 and tau2).
    for f in ["comparison.csv", "comparison.json", "hamiltonian.mcap", "none.mcap", "hamiltonian-literal.mcap"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    for (f, size) in [("normal_force.png", (1000, 500)), ("tracking_error.png", (1000, 1000)), ("tip_deflection.png", (1000, 500)), ("torques.png", (1000, 1000))] {
        let png = std::fs::read(out.join(f)).unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000, "{f}");
        assert_eq!(png_size(&png), size, "{f}");
    }
    assert!(!std::fs::read_dir(&out).unwrap().any(|e| e.unwrap().file_name().to_string_lossy().ends_with(".partial")));

    // One row per controller, in order.
    let (header, rows) = read_csv(&out.join("comparison.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    let names: Vec<&str> = rows.iter().map(|r| r[col("controller")].as_str()).collect();
    assert_eq!(names, ["hamiltonian", "none", "hamiltonian-literal"]);
    let (ham, none, lit) = (&rows[0], &rows[1], &rows[2]);
    assert_eq!(ham[col("status")], "ok");
    assert_eq!(none[col("status")], "ok");
    // The literal law diverges just after its touch: the row says when and why.
    let status = &lit[col("status")];
    assert!(status.starts_with("failed: simulation stopped at t = 3.6"), "{status}");
    assert!(status.contains("diverged"), "{status}");
    assert!(lit[col("first_touch_s")].parse::<f64>().unwrap() > 3.0);
    // No torque: the arm at rest never touches.
    assert_eq!(none[col("first_touch_s")], "");
    assert_eq!(none[col("impact_peak_n")], "");
    assert_eq!(none[col("tau1_peak_nm")], "0.0");
    for k in ["first_touch_s", "impact_peak_n", "tracking_error_rms_m", "constraint_drift_max_m", "tip_deflection_ripple_mm"] {
        assert!(ham[col(k)].parse::<f64>().is_ok(), "{k}: {:?}", ham[col(k)]);
    }
    // A rigid contact holds the surface to the projection tolerance.
    assert!(ham[col("constraint_drift_max_m")].parse::<f64>().unwrap() < 1e-9);

    // The same simulator as `flexarm run`: the same figures.
    let o = flexarm_in(&dir.0, &["run", scenario.to_str().unwrap(), "-o", "run.mcap", "--json"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let num = |row: &[String], k: &str| row[col(k)].parse::<f64>().unwrap();
    assert_eq!(num(ham, "first_touch_s"), summary["first_touch_s"].as_f64().unwrap());
    assert_eq!(num(ham, "tau1_peak_nm"), summary["tau_peak_nm"][0].as_f64().unwrap());
    assert_eq!(num(ham, "tau2_peak_nm"), summary["tau_peak_nm"][1].as_f64().unwrap());
    let peak = 1e3 * summary["tip_deflection_peak_m"].as_f64().unwrap();
    assert!((num(ham, "tip_deflection_peak_mm") - peak).abs() <= 1e-12 * peak);
    assert_eq!(num(ham, "t_end_s"), summary["t_end_s"].as_f64().unwrap());

    // The JSON holds the same rows, the set force and the definitions' parameters.
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap()).unwrap();
    assert_eq!(json["set_force"]["force_desired_n"], 1.0);
    assert_eq!(json["definitions"]["impact_window_s"], 0.2);
    assert_eq!(json["rows"][0]["first_touch_s"].as_f64(), Some(num(ham, "first_touch_s")));
    assert_eq!(json["rows"][1]["first_touch_s"], serde_json::Value::Null);
    assert_eq!(json["rows"][2]["status"].as_str(), Some(status.as_str()));

    // Every log exports, the failed one up to its failure.
    for name in ["hamiltonian", "none", "hamiltonian-literal"] {
        let log = out.join(format!("{name}.mcap"));
        let csv = dir.join(&format!("{name}.csv"));
        let o = flexarm_in(&dir.0, &["export", log.to_str().unwrap(), "--csv", csv.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
        let rows = std::fs::read_to_string(&csv).unwrap().lines().count() - 1;
        let expected = if name == "hamiltonian-literal" { 1000..3001 } else { 3001..3002 };
        assert!(expected.contains(&rows), "{name}: {rows} rows");
    }

    // Again with --json and --force: stdout is comparison.json's content.
    let o = flexarm_in(&dir.0, &["compare", "short.toml", "--controllers", CONTROLLERS, "-o", "out", "--json", "--force", "-j", "1"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let printed: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap()).unwrap();
    assert_eq!(printed, written);
    assert_eq!(printed["jobs"], 1);
    // The runs are deterministic: the same rows, whatever the threads.
    assert_eq!(read_csv(&out.join("comparison.csv")).1, rows);
}

#[test]
fn a_controller_the_scenario_refuses_is_a_failed_row() {
    // Free vibration has no surface: the Hamiltonian law refuses it.
    let dir = TempDir::new("compare-refused");
    let o = flexarm_in(
        &dir.0,
        &["compare", example("free-vibration.toml").to_str().unwrap(), "--controllers", "none,hamiltonian", "-o", "out"],
    );
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let out = dir.join("out");
    let (header, rows) = read_csv(&out.join("comparison.csv"));
    let status = header.iter().position(|h| h == "status").unwrap();
    assert_eq!(rows[0][status], "ok");
    assert!(rows[1][status].starts_with("failed: the scenario refuses it: ") && rows[1][status].contains("needs a surface"), "{}", rows[1][status]);
    // No log for the refused run; no surface, so no force or tracking figure.
    assert!(out.join("none.mcap").is_file() && !out.join("hamiltonian.mcap").exists());
    assert!(out.join("torques.png").is_file() && !out.join("normal_force.png").exists());
    assert!(stderr(&o).contains("not drawn: the scenario has no surface"));
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = TempDir::new("compare-bad");
    short_scenario(&dir);
    std::fs::write(dir.join("a-file"), "x").unwrap();
    let before = dir.entries();
    let cases: [(&[&str], &[&str]); 8] = [
        (&["--controllers", "hamiltonian,pid"], &["unknown controller \"pid\"", "valid names: \"none\", \"hamiltonian\", \"hamiltonian-literal\""]),
        (&["--controllers", ""], &["the list is empty"]),
        (&["--controllers", "none,,hamiltonian"], &["an empty name"]),
        (&["--controllers", "none,none"], &["\"none\" is named twice"]),
        (&["--controllers", "hamiltonian,external"], &["\"external\" takes its torques from the caller"]),
        (&["--controllers", "none", "-o", "a-file"], &["a-file", "is not a directory"]),
        (&["--controllers", "none", "-j", "0"], &["-j"]),
        (&["--controllers", "none", "--bogus"], &["--bogus"]),
    ];
    for (args, needles) in cases {
        let mut all = vec!["compare", "short.toml"];
        all.extend(args);
        let o = flexarm_in(&dir.0, &all);
        if args.contains(&"-j") || args.contains(&"--bogus") {
            // clap's usage errors: status 2, its own multi-line message.
            assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
            assert!(needles.iter().all(|n| stderr(&o).contains(n)), "{}", stderr(&o));
        } else {
            assert_input_error(&o, needles);
        }
        assert_eq!(dir.entries(), before, "{args:?} wrote something");
    }
    // An unreadable scenario.
    let o = flexarm_in(&dir.0, &["compare", "missing.toml", "--controllers", "none"]);
    assert_input_error(&o, &["missing.toml", "cannot read the file"]);
    assert_eq!(dir.entries(), before);

    // Existing outputs are kept without --force.
    std::fs::create_dir(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/none.mcap"), "keep").unwrap();
    let o = flexarm_in(&dir.0, &["compare", "short.toml", "--controllers", "none", "-o", "out"]);
    assert_input_error(&o, &["none.mcap", "exists already", "--force"]);
    let mut entries: Vec<String> = std::fs::read_dir(dir.join("out")).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    entries.sort();
    assert_eq!(entries, ["none.mcap"]);
    assert_eq!(std::fs::read_to_string(dir.join("out/none.mcap")).unwrap(), "keep");
}

/// The paper's arm against the wall X = 0.7 m approached from inside, the tip
/// sliding along +Y at 0.1 m/s from Y = -0.25 m, 1 N, 8 s (the wall of
/// tests/baselines.rs), written to `dir/wall.toml`.
fn wall_scenario(dir: &TempDir) -> std::path::PathBuf {
    let text = std::fs::read_to_string(example("choi1998.toml")).unwrap();
    let wall = text
        .replacen(
            "shape = \"circle\"     # the constraint surface\nradius = 0.5         # m, centred on joint 1\nside = \"outside\"",
            "shape = \"line\"\npoint = [0.7, 0.0]\nnormal = [1.0, 0.0]\nside = \"inside\"",
            1,
        )
        .replacen("theta = [1.5, 0.0]", "theta = [-1.26, 1.73]", 1)
        .replacen("kind = \"hamiltonian\"", "kind = \"hamiltonian\"\nforce_desired = 1.0", 1)
        // On the wall the Hamiltonian law's lambda_desired is the normal force.
        .replacen("lambda_form = \"joint\"", "lambda_form = \"cartesian\"", 1)
        .replacen(
            "theta1_desired = { offset = 0.0, rate = 0.5 }",
            "theta1_desired = { offset = 0.0, rate = 0.5 }\narc_length_desired = { offset = -0.25, rate = 0.1 }",
            1,
        );
    assert!(wall.contains("shape = \"line\"") && wall.contains("theta = [-1.26"), "the wall edit did not apply");
    let path = dir.join("wall.toml");
    std::fs::write(&path, with_duration(&wall, 8.0)).unwrap();
    path
}

#[test]
fn compares_the_four_baseline_laws_on_a_wall() {
    let dir = TempDir::new("compare-wall");
    wall_scenario(&dir);
    let laws = ["hybrid", "impedance", "force-pi", "pd"];
    let o = flexarm_in(&dir.0, &["compare", "wall.toml", "--controllers", &laws.join(","), "-o", "out"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let out = dir.join("out");
    let (header, rows) = read_csv(&out.join("comparison.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    let num = |r: &Vec<String>, name: &str| -> f64 { r[col(name)].parse().unwrap_or_else(|_| panic!("{name}: {:?}", r[col(name)])) };
    assert_eq!(rows.iter().map(|r| r[col("controller")].as_str()).collect::<Vec<_>>(), laws);
    for r in &rows {
        let law = &r[col("controller")];
        assert_eq!(r[col("status")], "ok", "{law}");
        // Every law ends on the wall pressing with 1 N within 2 %; the tip stays on
        // the wall (the gap, not a radius, on a line) and follows s*(t) along it.
        assert!(num(r, "steady_force_error_mean_n").abs() < 0.02, "{law}: {}", r[col("steady_force_error_mean_n")]);
        assert!(num(r, "settling_time_s") < 3.0, "{law}");
        assert!(num(r, "constraint_drift_max_m") < 1e-9, "{law}");
        let (rms, max) = (num(r, "tracking_error_rms_m"), num(r, "tracking_error_max_m"));
        assert!(rms > 0.0 && rms <= max, "{law}: tracking RMS {rms} m, max {max} m");
        if law != "pd" {
            // The laws of the shared approach touch near s*(t), and put the rigid tip
            // on it: the bent tip is off by the bend's share along the wall, dE cos
            // theta12 (11 mm x 0.5 at most), under 1 cm. pd folds its elbow from the
            // start and touches at 0.55 s, tens of centimetres from the reference.
            assert!(max < 0.01, "{law}: tracking max {max} m");
        }
        assert!(num(r, "tau1_peak_nm") > 0.0 && num(r, "tau2_peak_nm") > 0.0, "{law}");
    }
    // The JSON names the arc-length reference the tracking error is measured against.
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap()).unwrap();
    let reference = &doc["definitions"]["tracking_reference"];
    assert_eq!(reference["arc_offset_m"], -0.25);
    assert_eq!(reference["arc_rate_m_s"], 0.1);
    assert!(reference["surface"].as_str().unwrap().starts_with("line through (0.7, 0)"), "{reference}");
}
