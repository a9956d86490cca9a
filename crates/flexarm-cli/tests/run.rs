//! `flexarm run` and `flexarm export` end to end: the free-vibration example's log
//! read back as CSV (row count, times, initial state, energy conservation), the
//! `.partial` file renamed, no overwriting without `--force`, refused settings leaving
//! no file, and a diverging run still leaving a closed, readable log (exit 1).

mod common;

use common::{column, example, example_with, flexarm_in, number, parse_csv, stderr, with_duration, TempDir};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

#[test]
fn run_free_vibration_writes_a_log_that_exports_to_the_expected_csv() {
    let dir = TempDir::new("free");
    let scenario = example("free-vibration.toml");
    let out = flexarm_in(&dir.0, &["run", scenario.to_str().unwrap(), "-o", "tmp.mcap", "--json"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    assert_eq!(stderr(&out), "", "stderr is no terminal: no progress bar");

    // The summary: one JSON object.
    let summary: Value = serde_json::from_slice(&out.stdout).expect("the summary is JSON");
    assert_eq!(summary["status"], "ok");
    assert_eq!(summary["samples"], 2501);
    assert_eq!(summary["t_end_s"], 5.0);
    assert!(summary["steps"].as_u64().unwrap() > 0);
    assert!(summary["rhs_evals"].as_u64().unwrap() > summary["steps"].as_u64().unwrap());
    assert!(summary["wall_time_s"].as_f64().unwrap() > 0.0);
    assert!(summary["real_time_factor"].as_f64().unwrap() > 0.0);
    assert!(summary["energy_drift"].as_f64().unwrap().abs() < 1e-8);
    assert_eq!(summary["messages"]["/arm/state"], 2501);
    assert_eq!(summary["messages"]["/arm/control"], 2501);
    // 500 Hz log, 50 Hz scene: every 10th row.
    assert_eq!(summary["messages"]["/arm/scene"], 251);
    assert!(summary["messages"].get("/arm/contact").is_none(), "no surface, no contact channel");
    // No controller, no surface: no tracking or force figures; deflection and torques
    // from the log (zero torque, the initial 2 mm bend of mode 1 and more).
    for key in [
        "theta_error_max_rad",
        "contact_time_s",
        "normal_force_mean_n",
        "normal_force_final_n",
        "lambda_error_mean",
        "lambda_error_final",
        "gap_min_m",
        "tangential_force_peak_n",
    ] {
        assert!(summary[key].is_null(), "{key}: {}", summary[key]);
    }
    assert_eq!(summary["tau_peak_nm"], serde_json::json!([0.0, 0.0]));
    let peak = summary["tip_deflection_peak_m"].as_f64().unwrap();
    assert!(peak > 2e-3 && peak < 1e-2 && summary["tip_deflection_final_m"].as_f64().unwrap() <= peak, "{peak}");

    // The log is in place, the partial file gone.
    assert_eq!(dir.entries(), vec!["tmp.mcap"]);
    assert_eq!(std::fs::metadata(dir.join("tmp.mcap")).unwrap().len(), summary["log_bytes"].as_u64().unwrap());

    // export: stdout and --csv agree.
    let exported = flexarm_in(&dir.0, &["export", "tmp.mcap"]);
    assert_eq!(exported.status.code(), Some(0), "stderr: {}", stderr(&exported));
    let to_file = flexarm_in(&dir.0, &["export", "tmp.mcap", "--csv", "out.csv"]);
    assert_eq!(to_file.status.code(), Some(0), "stderr: {}", stderr(&to_file));
    let text = String::from_utf8(exported.stdout).unwrap();
    assert_eq!(std::fs::read_to_string(dir.join("out.csv")).unwrap(), text);

    let (header, cells) = parse_csv(&text);
    let names = [
        "t",
        "theta_1",
        "theta_2",
        "theta_dot_1",
        "theta_dot_2",
        "q_1",
        "q_2",
        "q_dot_1",
        "q_dot_2",
        "tip_x",
        "tip_y",
        "tip_deflection",
        "energy",
        "strain_gauge_angle",
        "link1_strain_gauge_angle",
        "tau_1",
        "tau_2",
        "theta_desired_1",
        "theta_desired_2",
        "lambda_1",
        "lambda_2",
        "lambda_desired_1",
        "lambda_desired_2",
        "phase",
        "force_desired",
        "work_torque",
        "dissipation_modal",
        "dissipation_friction",
        "dissipation_impact",
        "contact_potential",
        "dissipation_contact",
        "residual",
        "tau_cmd_1",
        "tau_cmd_2",
        "saturated_1",
        "saturated_2",
    ];
    assert_eq!(header, names, "no surface: no contact columns; the energy balance's; the commanded torque's (no [sensors]: no measured columns)");
    // duration * log_rate_hz + 1 rows: both ends sampled.
    assert_eq!(cells.len(), 5 * 500 + 1);
    let col = |n: &str| column(&header, n);
    let (phase, force_desired) = (col("phase"), col("force_desired"));
    assert!(cells.iter().all(|r| r[phase] == "free"), "no controller: phase \"free\"");
    assert!(cells.iter().all(|r| r[force_desired].is_empty()), "no controller: no set force");
    assert!(cells.iter().all(|r| r[col("saturated_1")] == "false" && r[col("saturated_2")] == "false"), "no actuator: no clip");
    let rows: Vec<Vec<f64>> = cells
        .iter()
        .map(|r| r.iter().enumerate().map(|(j, c)| if j == phase || j == force_desired || header[j].starts_with("saturated_") { 0.0 } else { number(c) }).collect())
        .collect();
    for (i, r) in rows.iter().enumerate() {
        assert!((r[col("t")] - i as f64 / 500.0).abs() < 1e-12, "row {i}: t = {}", r[col("t")]);
        assert_eq!([r[col("tau_1")], r[col("tau_2")]], [0.0, 0.0], "free motion: zero torque");
        for c in ["theta_desired_1", "theta_desired_2", "lambda_1", "lambda_2", "lambda_desired_1", "lambda_desired_2"]
        {
            assert_eq!(r[col(c)], 0.0, "no controller: {c} = 0");
        }
    }
    // First row: the initial state of the example.
    let r0 = &rows[0];
    assert_eq!([r0[col("theta_1")], r0[col("theta_2")]], [0.0, 0.0]);
    assert!((r0[col("theta_dot_1")] - 0.5).abs() < 1e-9 && (r0[col("theta_dot_2")] + 0.3).abs() < 1e-9);
    assert_eq!([r0[col("q_1")], r0[col("q_2")]], [0.002, 0.0]);
    // Undeformed reach l1 + l2 = 1 m along x, bent up by the tip deflection.
    assert!((r0[col("tip_x")] - 1.0).abs() < 1e-12);
    assert!((r0[col("tip_y")] - r0[col("tip_deflection")]).abs() < 1e-15);
    // No damping, no torque: the free Hamiltonian is conserved to the tolerances.
    let e0 = r0[col("energy")];
    assert!(e0 > 0.0);
    let drift = rows.iter().map(|r| (r[col("energy")] - e0).abs() / e0).fold(0.0, f64::max);
    assert!(drift < 1e-8, "relative energy drift {drift}");
    // And the arm did move: the elbow swung and the beam vibrated.
    let last = rows.last().unwrap();
    assert!(last[col("theta_1")].abs() > 0.1);
    assert!(rows.iter().any(|r| r[col("q_1")] < 0.0));
}

/// Every key `flexarm run --json` prints, in order: those of earlier versions
/// (documented, read by scripts), then the comparison's figures.
const SUMMARY_KEYS: [&str; 69] = [
    "scenario",
    "name",
    "status",
    "error",
    "log",
    "log_bytes",
    "messages",
    "integrator",
    "t_end_s",
    "duration_s",
    "steps",
    "rejected_steps",
    "rhs_evals",
    "samples",
    "wall_time_s",
    "simulation_time_s",
    "logging_time_s",
    "paced_time_s",
    "log_writer_time_s",
    "log_writer_cpu_s",
    "real_time_factor",
    "energy_initial_j",
    "energy_final_j",
    "energy_conserved",
    "energy_drift",
    "energy_drift_max",
    "energy_balance",
    "theta_error_max_rad",
    "contact_time_s",
    "normal_force_mean_n",
    "normal_force_final_n",
    "gap_min_m",
    "tangential_force_peak_n",
    "lambda_error_mean",
    "lambda_error_final",
    "tip_deflection_peak_m",
    "tip_deflection_final_m",
    "first_touch_s",
    "impact_peak_n",
    "lift_offs",
    "lift_off_time_s",
    "force_overshoot_pct",
    "settling_time_s",
    "steady_force_error_mean_n",
    "steady_force_error_rms_n",
    "tracking_error_rms_m",
    "tracking_error_max_m",
    "constraint_drift_max_m",
    "tip_deflection_peak_mm",
    "tip_deflection_ripple_mm",
    "tau_peak_nm",
    "tau_rms_nm",
    "deflection_ratio_max",
    "deflection_ratio_link",
    "beyond_linear_range",
    "impact_impulse_ns",
    "impact_impulse_total_ns",
    "impact_energy_loss_j",
    "force_noise_floor_n",
    "steady_force_error_mean_at_noise_floor",
    "steady_force_error_rms_at_noise_floor",
    "force_overshoot_at_noise_floor",
    "settling_time_at_noise_floor",
    "tracking_error_rigid_rms_m",
    "tracking_error_rigid_max_m",
    "joint_error_rms_rad",
    "joint_error_max_rad",
    "deflection_warn",
    "linear_range_warning",
];

#[test]
fn the_summary_keeps_its_keys_and_shows_the_comparisons_figures_to_the_bit() {
    let dir = TempDir::new("keys");
    std::fs::write(dir.join("wall.toml"), with_duration(&std::fs::read_to_string(example("wall.toml")).unwrap(), 4.0))
        .unwrap();
    let out = flexarm_in(&dir.0, &["run", "wall.toml", "-o", "run.mcap", "--json"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let summary: serde_json::Map<String, Value> = serde_json::from_slice(&out.stdout).unwrap();
    let keys: Vec<&str> = summary.keys().map(String::as_str).collect();
    let mut sorted = SUMMARY_KEYS.to_vec();
    sorted.sort();
    let mut got = keys.clone();
    got.sort();
    assert_eq!(got, sorted, "the summary's keys");
    let balance: Vec<&str> = summary["energy_balance"].as_object().unwrap().keys().map(String::as_str).collect();
    let mut expected = vec![
        "energy_change_j",
        "work_torque_j",
        "dissipation_modal_j",
        "dissipation_friction_j",
        "dissipation_impact_j",
        "contact_stored_j",
        "dissipation_contact_j",
        "residual_j",
        "residual_max_j",
    ];
    expected.sort();
    let mut balance = balance.clone();
    balance.sort();
    assert_eq!(balance, expected);

    // The same law through `flexarm compare`: every figure of its row is the run's,
    // to the bit (the CSV's numbers are shortest round-trip decimals).
    let cmp = flexarm_in(&dir.0, &["compare", "wall.toml", "--controllers", "hamiltonian", "-o", "cmp"]);
    assert_eq!(cmp.status.code(), Some(0), "stderr: {}", stderr(&cmp));
    let (header, rows) = parse_csv(&std::fs::read_to_string(dir.join("cmp/comparison.csv")).unwrap());
    let mut compared = 0;
    for (k, cell) in header.iter().zip(&rows[0]) {
        let run = match k.as_str() {
            "tau1_peak_nm" | "tau2_peak_nm" => summary["tau_peak_nm"][usize::from(k.starts_with("tau2"))].clone(),
            "tau1_rms_nm" | "tau2_rms_nm" => summary["tau_rms_nm"][usize::from(k.starts_with("tau2"))].clone(),
            "joint1_error_rms_rad" | "joint2_error_rms_rad" => {
                summary["joint_error_rms_rad"][usize::from(k.starts_with("joint2"))].clone()
            }
            "status" => continue,
            _ if summary.contains_key(k) => summary[k].clone(),
            _ => continue,
        };
        compared += 1;
        match (run.as_f64(), run.as_bool()) {
            (Some(x), _) => assert_eq!(x, number(cell), "{k}"),
            (None, Some(b)) => assert_eq!(cell, &b.to_string(), "{k}"),
            (None, None) => assert!(run.is_null() && cell.is_empty(), "{k}: run {run}, compare {cell:?}"),
        }
    }
    // The comparison's 18, the range of validity's 3 (deflection_ratio_max, its
    // link, beyond_linear_range), the impact's 3 (impulse, its total, the energy
    // lost), the noise floor's 5 (the floor and its four flags) and the tracking's
    // 4 (the rigid tip's RMS and max, the joints' RMS).
    assert_eq!(compared, 33, "{header:?}");
    assert!(summary["settling_time_s"].as_f64().is_some() && summary["tracking_error_rms_m"].as_f64().is_some());
}

#[test]
fn run_refuses_to_overwrite_a_log_without_force() {
    let dir = TempDir::new("force");
    std::fs::write(dir.join("free-vibration.mcap"), b"precious").unwrap();
    let scenario = example("free-vibration.toml");

    // The default output is `<name>.mcap` in the current directory: it exists.
    let out = flexarm_in(&dir.0, &["run", scenario.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "stderr: {}", stderr(&out));
    let err = stderr(&out);
    assert!(err.starts_with("error: ") && err.contains("free-vibration.mcap") && err.contains("--force"), "{err}");
    assert!(!err.contains("panicked") && !err.contains("backtrace"), "{err}");
    assert_eq!(std::fs::read(dir.join("free-vibration.mcap")).unwrap(), b"precious");
    assert_eq!(dir.entries(), vec!["free-vibration.mcap"]);

    // With --force it is replaced by a readable log.
    let out = flexarm_in(&dir.0, &["run", scenario.to_str().unwrap(), "--force"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    assert_eq!(dir.entries(), vec!["free-vibration.mcap"]);
    let exported = flexarm_in(&dir.0, &["export", "free-vibration.mcap"]);
    assert_eq!(exported.status.code(), Some(0), "stderr: {}", stderr(&exported));
    assert_eq!(String::from_utf8(exported.stdout).unwrap().lines().count(), 1 + 2501);
}

#[test]
fn run_refuses_a_controller_without_a_surface_and_leaves_no_file() {
    let dir = TempDir::new("ctrl");
    let text = example_with("free-vibration.toml", &[("kind = \"none\"", "kind = \"hamiltonian\"")]);
    std::fs::write(dir.join("ctrl.toml"), text).unwrap();
    for extra in [&[][..], &["-o", "x.mcap"][..]] {
        let mut args = vec!["run", "ctrl.toml"];
        args.extend(extra);
        let out = flexarm_in(&dir.0, &args);
        assert_eq!(out.status.code(), Some(2), "stderr: {}", stderr(&out));
        let err = stderr(&out);
        assert!(err.starts_with("error: ctrl.toml:") && err.contains("controller.kind"), "{err}");
        assert_eq!(dir.entries(), vec!["ctrl.toml"], "no log, no partial file");
    }
}

#[test]
fn a_diverging_run_exits_1_with_its_log_closed() {
    // RK4 at a 1 ms step is unstable for the 8th mode (omega * dt = 6.1 > 2.83).
    let dir = TempDir::new("diverge");
    let zeros = "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]";
    let text = example_with(
        "free-vibration.toml",
        &[
            ("integrator =", "integrator = \"rk4\""),
            ("modes = 2", "modes = 8"),
            ("q = ", "q = [0.002, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"),
            ("q_dot = ", &format!("q_dot = {zeros}")),
        ],
    );
    std::fs::write(dir.join("diverge.toml"), text).unwrap();
    let out = flexarm_in(&dir.0, &["run", "diverge.toml", "-o", "d.mcap", "--json"]);
    assert_eq!(out.status.code(), Some(1), "stderr: {}", stderr(&out));
    let err = stderr(&out);
    // The divergence bound (tip deflection beyond the link) stops it first.
    assert!(
        err.starts_with("error: ") && err.contains("diverged") && err.contains("t = ") && !err.contains("panicked"),
        "{err}"
    );
    let summary: Value = serde_json::from_slice(&out.stdout).expect("the summary is JSON");
    assert_eq!(summary["status"], "failed");
    let samples = summary["samples"].as_u64().unwrap();
    assert!((1..2501).contains(&samples));
    assert_eq!(dir.entries(), vec!["d.mcap", "diverge.toml"]);
    // The log is closed (summary section written): the reader accepts it.
    let exported = flexarm_in(&dir.0, &["export", "d.mcap"]);
    assert_eq!(exported.status.code(), Some(0), "stderr: {}", stderr(&exported));
    assert_eq!(String::from_utf8(exported.stdout).unwrap().lines().count() as u64, 1 + samples);
}

#[test]
fn export_of_a_file_that_is_not_mcap_is_bad_input() {
    let dir = TempDir::new("bad");
    std::fs::write(dir.join("x.mcap"), b"not an mcap file").unwrap();
    for args in [&["export", "x.mcap"][..], &["export", "missing.mcap"][..]] {
        let out = flexarm_in(&dir.0, args);
        assert_eq!(out.status.code(), Some(2), "stderr: {}", stderr(&out));
        let err = stderr(&out);
        assert!(err.starts_with("error: ") && err.contains(".mcap") && !err.contains("panicked"), "{err}");
    }
}

/// The free-vibration example lengthened to 1000 s of simulated time (minutes of
/// wall time), with a 100 Hz log: a run to interrupt.
fn long_scenario(dir: &TempDir) -> PathBuf {
    let text = example_with(
        "free-vibration.toml",
        &[("duration =", "duration = 1000.0"), ("log_rate_hz =", "log_rate_hz = 100.0")],
    );
    let path = dir.join("long.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Starts `flexarm run long.toml -o long.mcap` in `dir` and waits until it is
/// writing its log: the `.partial` file exists (the signal handlers are installed
/// by then) and has grown past its first size (rows after t = 0 are on their way).
/// Events, not sleeps: bounded at 60 s, however slow the machine.
fn start_long_run(dir: &TempDir) -> std::process::Child {
    start_long_run_in(dir, "protobuf")
}

/// The same with `--encoding encoding`: the rows are streamed to the file (and
/// dropped) as the run goes, in either encoding.
fn start_long_run_in(dir: &TempDir, encoding: &str) -> std::process::Child {
    let scenario = long_scenario(dir);
    let child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(["run", scenario.to_str().unwrap(), "-o", "long.mcap", "--encoding", encoding])
        .current_dir(&dir.0)
        .env("RUST_BACKTRACE", "1")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the flexarm binary runs");
    let started = std::time::Instant::now();
    let partial = dir.join("long.mcap.partial");
    let size = || std::fs::metadata(&partial).map(|m| m.len()).ok();
    let first = loop {
        assert!(started.elapsed().as_secs() < 60, "the run never started its log");
        if let Some(n) = size() {
            break n;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    while size().is_some_and(|n| n <= first) {
        assert!(started.elapsed().as_secs() < 60, "the run's log never grew past {first} bytes");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child
}

#[cfg(unix)]
fn send(child: &std::process::Child, signal: libc::c_int) {
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: kill(2) on the pid of a child this test spawned and has not waited for.
    let rc = unsafe { libc::kill(pid, signal) };
    assert_eq!(rc, 0, "kill({pid}, {signal})");
}

/// The log's summary section, read with the mcap crate's seeking reader (which
/// refuses a truncated file), and the log time of its last message, s.
fn read_summary(path: &Path) -> (mcap::Summary, f64) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).expect("a readable summary").expect("a summary section");
    let mut last = 0u64;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        last = last.max(m.expect("every message reads").log_time);
    }
    (summary, last as f64 * 1e-9)
}

#[cfg(unix)]
#[test]
fn sigterm_and_sigint_close_the_log_and_exit_128_plus_the_signal() {
    let cases = [(libc::SIGTERM, 143, "SIGTERM", "protobuf"), (libc::SIGINT, 130, "SIGINT", "json")];
    for (signal, code, name, encoding) in cases {
        let dir = TempDir::new("signal");
        let child = start_long_run_in(&dir, encoding);
        send(&child, signal);
        let out = child.wait_with_output().unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(code), "{name}: stderr: {err}");
        assert!(err.starts_with("error: ") && err.contains(&format!("interrupted by {name} at t = ")), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(String::from_utf8_lossy(&out.stdout).contains("INTERRUPTED at t = "));

        // At the final name, the partial file gone, and complete: summary, statistics.
        assert_eq!(dir.entries(), vec!["long.mcap", "long.toml"], "{name}");
        let (summary, t_last) = read_summary(&dir.join("long.mcap"));
        let stats = summary.stats.expect("statistics");
        assert!(stats.message_count > 0);
        assert!(t_last > 0.0 && t_last < 1000.0, "{name}: last message at {t_last} s");
        assert_eq!(stats.message_end_time as f64 * 1e-9, t_last);
        assert!(summary.channels.len() >= 3);
        // export reads it too, a row per 100 Hz sample up to the interruption.
        let exported = flexarm_in(&dir.0, &["export", "long.mcap"]);
        assert_eq!(exported.status.code(), Some(0), "stderr: {}", stderr(&exported));
        let rows = String::from_utf8(exported.stdout).unwrap().lines().count() - 1;
        assert_eq!(rows, (t_last * 100.0).round() as usize + 1, "{name}");
        // The message names the time reached: that of the last sample or after it.
        let t_msg: f64 = err.split("at t = ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        // (t_last comes from nanoseconds times 1e-9: allow its rounding.)
        assert!(t_msg >= t_last - 1e-9 && t_msg < t_last + 0.01 + 1e-9, "{t_msg} vs {t_last}");
    }
}

#[cfg(unix)]
#[test]
fn sigkill_leaves_no_file_at_the_final_name() {
    let dir = TempDir::new("sigkill");
    let mut child = start_long_run(&dir);
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert_eq!(status.code(), None, "killed by a signal");
    // Only the partial file: nothing claims to be a complete log.
    assert_eq!(dir.entries(), vec!["long.mcap.partial", "long.toml"]);

    // A later run replaces the stale partial file and needs no --force (no log
    // exists at the final name).
    let short = example_with("free-vibration.toml", &[("duration =", "duration = 0.1")]);
    std::fs::write(dir.join("long.toml"), short).unwrap();
    let out = flexarm_in(&dir.0, &["run", "long.toml", "-o", "long.mcap"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    assert_eq!(dir.entries(), vec!["long.mcap", "long.toml"]);
    let (_, t_last) = read_summary(&dir.join("long.mcap"));
    assert!((t_last - 0.1).abs() < 1e-9);
}

/// Runs `edits` of the free-vibration example to its failure: exit status 1, the
/// error naming `why` and the simulated time, the summary's `t_end_s` that time,
/// and the log closed at its final name, its last message at or before it.
fn assert_fails(tag: &str, edits: &[(&str, &str)], why: &str) -> f64 {
    let dir = TempDir::new(tag);
    std::fs::write(dir.join("s.toml"), example_with("free-vibration.toml", edits)).unwrap();
    let out = flexarm_in(&dir.0, &["run", "s.toml", "-o", "s.mcap", "--json"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{tag}: stderr: {err}");
    assert!(err.starts_with("error: s.toml: the simulation failed: ") && err.contains(why), "{tag}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let summary: Value = serde_json::from_slice(&out.stdout).expect("the summary is JSON");
    assert_eq!(summary["status"], "failed");
    let t_end = summary["t_end_s"].as_f64().unwrap();
    assert!(err.contains(&format!("at t = {} s", flexarm_core::error::Time(t_end))), "{tag}: the error says when: {err}");
    assert_eq!(dir.entries(), vec!["s.mcap", "s.toml"]);
    let (summary_section, t_last) = read_summary(&dir.join("s.mcap"));
    assert!(summary_section.stats.unwrap().message_count >= 2, "at least the t = 0 sample");
    assert!(t_last <= t_end + 1e-9, "{tag}: last message {t_last} s after the failure at {t_end} s");
    t_end
}

#[test]
fn a_stiff_beam_collapses_the_adaptive_step_and_exits_1() {
    // E 1e30 times the paper's: omega_1 ~ 3e16 rad/s needs steps below h_min = 1e-14 s.
    let t = assert_fails("h-min", &[("youngs_modulus =", "youngs_modulus = 7.0e40")], "fell below the minimum 1e-14 s");
    assert_eq!(t, 0.0);
}

#[test]
fn an_absurd_modal_velocity_diverges_mid_run() {
    // 30 m/s of the first mode with the 1 ms fixed Gauss-Legendre step: the tip
    // deflection passes the link's length after some milliseconds (before this
    // bound, the Newton iteration failed at t = 0.089 s).
    let t = assert_fails(
        "diverged",
        &[("integrator =", "integrator = \"symplectic\""), ("q_dot = ", "q_dot = [30.0, 0.0]")],
        "diverged: the tip deflection",
    );
    assert!(t > 0.0 && t < 5.0, "{t}");
}

/// Every CSV cell of `export` equals, bit for bit, the value the simulator logged:
/// the core's `Log` of the same scenario run in this process, for a log in either
/// encoding. The path is Log -> protobuf double (the 8 bytes) or JSON message
/// (shortest round-trip form, parsed to the nearest f64) in the MCAP -> CSV
/// (shortest round-trip form) -> parsed here.
#[test]
fn export_rows_equal_the_simulators_log_bit_for_bit() {
    let dir = TempDir::new("bits");
    // Free vibration with all 8 modes excited (many digits in every column), 0.2 s.
    let eight = "[0.002, -0.0003, 1.0e-5, 3.0e-6, -2.0e-7, 1.0e-7, 5.0e-8, -1.0e-8]";
    let text = common::with_duration(
        &example_with(
            "free-vibration.toml",
            &[("modes = 2", "modes = 8"), ("q = ", &format!("q = {eight}")), ("q_dot = ", &format!("q_dot = {eight}"))],
        ),
        0.2,
    );
    std::fs::write(dir.join("bits.toml"), &text).unwrap();
    // Every encoding with every chunk compression (zstd the default).
    for (encoding, compression) in [("protobuf", "zstd"), ("json", "zstd"), ("protobuf", "lz4"), ("protobuf", "none")] {
        let out = flexarm_in(
            &dir.0,
            &["run", "bits.toml", "-o", "bits.mcap", "--force", "--encoding", encoding, "--compression", compression],
        );
        assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
        let (summary, _) = read_summary(&dir.join("bits.mcap"));
        let want = if compression == "none" { "" } else { compression };
        assert!(summary.chunk_indexes.iter().all(|c| c.compression == want), "{compression}");
        let exported = flexarm_in(&dir.0, &["export", "bits.mcap"]);
        assert_eq!(exported.status.code(), Some(0), "stderr: {}", stderr(&exported));
        assert_export_is_the_log(&text, &String::from_utf8(exported.stdout).unwrap(), encoding);
    }
}

/// The CSV `csv` of `flexarm export` equals the simulator's log of scenario `text`.
fn assert_export_is_the_log(text: &str, csv: &str, encoding: &str) {
    use flexarm_core::sim::Simulator;
    let (header, rows) = parse_csv(csv);

    let scenario = flexarm_core::Scenario::parse(text, Some("bits.toml".into())).unwrap();
    let mut sim = Simulator::new(&scenario).unwrap();
    sim.run().unwrap();
    let log = sim.log();
    let n = log.modes;
    assert_eq!(n, 8);
    assert_eq!(rows.len(), log.len());
    assert_eq!(rows.len(), 101);

    // Column name -> the log's value at row i.
    let value = |name: &str, i: usize| -> f64 {
        let (field, k) = match name.rsplit_once('_') {
            Some((f, k)) if k.parse::<usize>().is_ok() => (f, k.parse::<usize>().unwrap() - 1),
            _ => (name, 0),
        };
        match field {
            "t" => log.t[i],
            "theta" => log.theta[2 * i + k],
            "theta_dot" => log.theta_dot[2 * i + k],
            "q" => log.q[n * i + k],
            "q_dot" => log.q_dot[n * i + k],
            "tip_x" => log.tip[2 * i],
            "tip_y" => log.tip[2 * i + 1],
            "tip_deflection" => log.tip_deflection[i],
            "energy" => log.energy[i],
            "strain_gauge_angle" => log.strain_gauge_angle[i],
            "link1_strain_gauge_angle" => log.link1_strain_gauge_angle[i],
            "tau" => log.tau[2 * i + k],
            "tau_cmd" => log.tau_cmd[2 * i + k],
            "theta_desired" => log.theta_desired[2 * i + k],
            "lambda" => log.lambda[2 * i + k],
            "lambda_desired" => log.lambda_desired[2 * i + k],
            "work_torque" => log.work_torque[i],
            "dissipation_modal" => log.dissipation_modal[i],
            "dissipation_friction" => log.dissipation_friction[i],
            "dissipation_impact" => log.dissipation_impact[i],
            "contact_potential" => log.contact_potential[i],
            "dissipation_contact" => log.dissipation_contact[i],
            "residual" => log.residual[i],
            other => panic!("unexpected column {other}"),
        }
    };
    assert_eq!(header.len(), 1 + 4 + 2 * n + 6 + 8 + 1 + 1 + 7 + 4, "{header:?}");
    let mut compared = 0;
    for (i, row) in rows.iter().enumerate() {
        for (name, cell) in header.iter().zip(row) {
            if name == "phase" {
                assert_eq!(cell, log.phase[i].name(), "row {i}");
                continue;
            }
            if let Some(j) = name.strip_prefix("saturated_") {
                let j: usize = j.parse().unwrap();
                assert_eq!(cell, &log.saturated[2 * i + j - 1].to_string(), "row {i}: {name}");
                continue;
            }
            if name == "force_desired" {
                // Empty for a law with no set force (NaN in the log).
                let f = log.force_desired[i];
                assert!(if f.is_nan() { cell.is_empty() } else { number(cell).to_bits() == f.to_bits() }, "row {i}: {cell} vs {f}");
                continue;
            }
            let got = number(cell);
            let want = value(name, i);
            assert_eq!(got.to_bits(), want.to_bits(), "{encoding}: row {i}, {name}: CSV {cell} vs log {want:?}");
            compared += 1;
        }
    }
    // Every cell but the phase's, the set force's and the two clip flags', compared as numbers.
    assert_eq!(compared, rows.len() * (header.len() - 4));
}
