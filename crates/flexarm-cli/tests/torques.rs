//! `controller.kind = "external"` through the command line: a run's torques
//! recorded with `--record-torques` and replayed with `--torques` give the same
//! trajectory bit for bit (the paper case over its 15 s, and shorter variants); bad
//! torque files refused with exit status 2, one `error: FILE:LINE:COL: ...` line
//! and no file written; a hand-written step profile held period by period; and
//! `flexarm check` on an external scenario.

mod common;

use common::{assert_input_error, column, example, example_with, flexarm_in, number, parse_csv, stderr, stdout, with_duration, TempDir};
use serde_json::Value;
use std::process::Output;

const HAMILTONIAN: &str = "kind = \"hamiltonian\"";
const EXTERNAL: &str = "kind = \"external\"";

/// The columns the plant alone sets: equal, as text, in a run and its replay.
const PLANT_COLUMNS: &[&str] = &[
    "t", "theta_1", "theta_2", "theta_dot_1", "theta_dot_2", "q_1", "q_2", "q_dot_1", "q_dot_2", "tip_x", "tip_y",
    "tip_deflection", "energy", "strain_gauge_angle", "link1_strain_gauge_angle", "tau_1", "tau_2", "lambda_1", "lambda_2", "in_contact", "normal_force", "radius_error", "gap",
    "tangential_force", "slip_speed", "stick", "work_torque", "dissipation_modal", "dissipation_friction",
    "dissipation_impact", "contact_potential", "dissipation_contact", "residual",
    // Without an actuator the command is the torque applied: the same in the replay.
    "tau_cmd_1", "tau_cmd_2", "saturated_1", "saturated_2",
];
/// The columns the law reports: the Hamiltonian law's references and phase; the
/// external law has none (zeros, phase "free").
const LAW_COLUMNS: &[&str] = &["theta_desired_1", "theta_desired_2", "lambda_desired_1", "lambda_desired_2", "phase", "force_desired"];

/// Runs `flexarm ARGS` in `dir` and asserts exit status 0.
fn ok(dir: &TempDir, args: &[&str]) -> Output {
    let o = flexarm_in(&dir.0, args);
    assert_eq!(o.status.code(), Some(0), "flexarm {args:?}: {}", stderr(&o));
    o
}

/// `flexarm export LOG --csv CSV` in `dir`, read back.
fn export(dir: &TempDir, log: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let csv = format!("{log}.csv");
    ok(dir, &["export", log, "--csv", &csv]);
    parse_csv(&std::fs::read_to_string(dir.join(&csv)).unwrap())
}

/// The column `name` of an exported CSV as text.
fn cells<'a>(csv: &'a (Vec<String>, Vec<Vec<String>>), name: &str) -> Vec<&'a str> {
    let j = column(&csv.0, name);
    csv.1.iter().map(|r| r[j].as_str()).collect()
}

/// Runs `text` (a Hamiltonian scenario) recording its torques, then the same text
/// with the external law replaying them, and compares the two logs: the plant's
/// columns identical as text, the law's as expected. Returns the replay's CSV and
/// the number of data rows of the torque file.
fn record_and_replay(tag: &str, text: &str) -> ((Vec<String>, Vec<Vec<String>>), usize) {
    let dir = TempDir::new(tag);
    std::fs::write(dir.join("a.toml"), text).unwrap();
    std::fs::write(dir.join("b.toml"), common::replace_line(text, HAMILTONIAN, EXTERNAL)).unwrap();
    let a = ok(&dir, &["run", "a.toml", "-o", "a.mcap", "--record-torques", "tau.csv", "--json"]);
    let b = ok(&dir, &["run", "b.toml", "-o", "b.mcap", "--torques", "tau.csv", "--json"]);
    assert_eq!(dir.entries(), ["a.mcap", "a.toml", "b.mcap", "b.toml", "tau.csv"], "no partial file left");
    let (sa, sb): (Value, Value) = (serde_json::from_slice(&a.stdout).unwrap(), serde_json::from_slice(&b.stdout).unwrap());
    for key in ["status", "t_end_s", "samples", "steps", "rejected_steps", "rhs_evals", "energy_final_j", "tau_peak_nm"] {
        assert_eq!(sa[key], sb[key], "{tag}: summary {key}");
    }

    // The torque file: the header and one row per control period, at k * period.
    let tau = std::fs::read_to_string(dir.join("tau.csv")).unwrap();
    let mut lines = tau.lines();
    assert_eq!(lines.next(), Some("t,tau_1,tau_2"));
    let rows: Vec<&str> = lines.collect();
    for (k, row) in rows.iter().enumerate() {
        let t: f64 = row.split(',').next().unwrap().parse().unwrap();
        assert_eq!(t, k as f64 * 0.001, "{tag}: row {k}: {row}");
    }

    let (ca, cb) = (export(&dir, "a.mcap"), export(&dir, "b.mcap"));
    assert_eq!(ca.0, cb.0, "{tag}: the same columns");
    assert_eq!(ca.1.len(), cb.1.len(), "{tag}: the same rows");
    for name in PLANT_COLUMNS {
        let (x, y) = (cells(&ca, name), cells(&cb, name));
        if let Some(i) = (0..x.len()).find(|&i| x[i] != y[i]) {
            panic!("{tag}: column {name} differs first at row {i} (t = {}): {} vs {}", ca.1[i][0], x[i], y[i]);
        }
    }
    // Every column is a plant's or a law's.
    for h in &ca.0 {
        let (h, modal) = (h.as_str(), h.starts_with("q_"));
        assert!(modal || PLANT_COLUMNS.contains(&h) || LAW_COLUMNS.contains(&h), "{tag}: unexpected column {h}");
    }
    // The law's columns: the Hamiltonian law's references and phases; none for the
    // external law.
    let phases = cells(&ca, "phase");
    assert!(phases.contains(&"approach") && phases.contains(&"contact"), "{tag}: the Hamiltonian law's phases");
    assert!(cells(&cb, "phase").iter().all(|p| *p == "free"), "{tag}: the external law has no phase");
    for name in &LAW_COLUMNS[..4] {
        assert!(cells(&cb, name).iter().all(|c| *c == "0.0"), "{tag}: external: {name} = 0");
    }
    assert!(cells(&ca, "theta_desired_1").iter().any(|c| number(c) != 0.0), "{tag}: the reference moves");
    assert!(cells(&ca, "lambda_desired_1").iter().all(|c| number(c) == 1.0), "{tag}: lambda_desired = [1, 0]");
    // The set normal force: the Hamiltonian law's, lambda1* as a force (4 / sqrt(3)
    // N for 1 N m in the joint form at the undeformed elbow, 1 N in the Cartesian
    // form); the external law has none.
    let set_force: Vec<f64> = cells(&ca, "force_desired").iter().map(|c| number(c)).collect();
    assert!(set_force.iter().all(|f| (0.99..2.4).contains(f)), "{tag}: set force {:?}", &set_force[..3]);
    assert!(cells(&cb, "force_desired").iter().all(|c| c.is_empty()), "{tag}: external: no set force");
    (cb, rows.len())
}

/// Whether the tip touched the surface in the run: some row in contact with a
/// positive normal force.
fn touched(csv: &(Vec<String>, Vec<Vec<String>>)) -> bool {
    let (contact, force) = (cells(csv, "in_contact"), cells(csv, "normal_force"));
    contact.iter().zip(&force).any(|(c, f)| *c == "true" && number(f) > 0.0)
}

#[test]
fn the_paper_case_replayed_from_its_recorded_torques_is_bit_identical() {
    // The full 15 s of examples/choi1998.toml (about a second in the test profile).
    let text = std::fs::read_to_string(example("choi1998.toml")).unwrap();
    let (csv, periods) = record_and_replay("paper", &text);
    assert_eq!(periods, 15_000, "one row per 1 ms period");
    assert_eq!(csv.1.len(), 15 * 500 + 1);
    assert!(touched(&csv), "the replayed arm reaches the surface");
}

#[test]
fn replay_is_bit_identical_with_other_integrators_forms_and_contact_models() {
    // Shortened to 6 s: the tip touches at about 3-4 s.
    for (tag, base, edits) in [
        ("rk4-cartesian", "choi1998.toml", &[("integrator =", "integrator = \"rk4\""), ("lambda_form =", "lambda_form = \"cartesian\"")][..]),
        ("implicit", "choi1998.toml", &[("integrator =", "integrator = \"implicit\"")][..]),
        ("compliant", "compliant-surface.toml", &[][..]),
    ] {
        let text = with_duration(&example_with(base, edits), 6.0);
        let (csv, periods) = record_and_replay(tag, &text);
        assert_eq!(periods, 6000, "{tag}");
        assert!(touched(&csv), "{tag}: contact within 6 s");
    }
}

/// The paper case with the external law, shortened to `duration` s.
fn external_paper_case(duration: f64) -> String {
    with_duration(&example_with("choi1998.toml", &[(HAMILTONIAN, EXTERNAL)]), duration)
}

/// A valid torque file for `external_paper_case(15.0)`.
const GOOD: &str = "t,tau_1,tau_2\n0,0,0\n15,0,0\n";

/// One bad torque file: its text, where the error must point (`"LINE:COL"`,
/// `"LINE"`, or `""` for the file alone) and what the message must say.
struct Bad {
    tag: &'static str,
    text: &'static [u8],
    at: &'static str,
    needles: &'static [&'static str],
}

const BAD: &[Bad] = &[
    Bad { tag: "missing-column", text: b"t,tau_1\n0,0\n15,0\n", at: "1:8", needles: &["missing column `tau_2`", "t, tau_1, tau_2 (s, N m, N m)"] },
    Bad { tag: "missing-t", text: b"tau_2, tau_1\n0,0\n", at: "1:13", needles: &["missing column `t`"] },
    Bad { tag: "extra-column", text: b"t,tau_1,tau_2,tau_3\n0,0,0,0\n15,0,0,0\n", at: "1:15", needles: &["unknown column `tau_3`", "each once, in any order"] },
    Bad { tag: "duplicate-column", text: b"t,tau_1,tau_2,t\n", at: "1:15", needles: &["column `t` appears twice"] },
    Bad { tag: "commented-header", text: b"# t,tau_1,tau_2\n0,0,0\n15,0,0\n", at: "2:1", needles: &["where the header should be", "line 1 looks like the header"] },
    Bad { tag: "text", text: b"t,tau_1,tau_2\n0,0,0\n0.5,abc,0\n15,0,0\n", at: "3:5", needles: &["column `tau_1`: must be a finite number, found \"abc\""] },
    Bad { tag: "nan", text: b"t,tau_1,tau_2\n0,0,0\n0.5,0,NaN\n15,0,0\n", at: "3:7", needles: &["column `tau_2`: must be a finite number, found \"NaN\""] },
    Bad { tag: "inf", text: b"t,tau_1,tau_2\n0,0,0\n0.5,-inf,0\n15,0,0\n", at: "3:5", needles: &["column `tau_1`: must be a finite number, found \"-inf\""] },
    Bad { tag: "overflow", text: b"t,tau_1,tau_2\n0,0,0\n1e999,0,0\n", at: "3:1", needles: &["column `t`", "beyond the largest f64"] },
    Bad { tag: "empty-field", text: b"t,tau_1,tau_2\n0,0,0\n0.5,,0\n15,0,0\n", at: "3:5", needles: &["column `tau_1`: must be a finite number, found an empty field"] },
    Bad { tag: "too-few-fields", text: b"t,tau_1,tau_2\n0,0,0\n0.5,0\n15,0,0\n", at: "3:6", needles: &["2 fields, expected 3", "column `tau_2` is missing"] },
    Bad { tag: "too-many-fields", text: b"t,tau_1,tau_2\n0,0,0\n0.5,0,0,1\n15,0,0\n", at: "3:9", needles: &["4 fields, expected 3"] },
    Bad { tag: "repeated-time", text: b"t,tau_1,tau_2\n0,0,0\n0.5,1,0\n0.5,2,0\n15,0,0\n", at: "4:1", needles: &["times must increase strictly", "found t = 0.5 s after t = 0.5 s on line 3"] },
    Bad { tag: "decreasing-time", text: b"tau_1,tau_2,t\n0,0,0\n1,0,0.5\n2,0,0.25\n0,0,15\n", at: "4:5", needles: &["found t = 0.25 s after t = 0.5 s on line 3"] },
    Bad { tag: "header-only", text: b"# torques\nt,tau_1,tau_2\n", at: "2", needles: &["no data rows after the header", "e.g. `0,0,0`"] },
    Bad { tag: "empty-file", text: b"", at: "", needles: &["no header", "t,tau_1,tau_2"] },
    Bad { tag: "starts-late", text: b"t,tau_1,tau_2\n# from 0.5 s\n0.5,0,0\n15,0,0\n", at: "3:1", needles: &["the file starts at t = 0.5 s but the run starts at t = 0 s", "add a row at t = 0 s"] },
    Bad { tag: "not-utf8", text: b"t,tau_1,tau_2\n0,0,\xff\n", at: "2:5", needles: &["not UTF-8 text: byte 0xff", "a readable UTF-8 text file"] },
    Bad { tag: "nul-byte", text: b"t,tau_1,tau_2\n0,0,0\n1\x00,0,0\n", at: "3:2", needles: &["a NUL byte", "not text"] },
];

/// Asserts that `o` is bad input about `file` (exit 2, one `error:` line starting
/// with `error: FILE:AT: `, holding `needles`, no panic).
fn assert_refused_at(o: &Output, file: &str, at: &str, needles: &[&str]) {
    assert_input_error(o, needles);
    let place = if at.is_empty() { format!("error: {file}: ") } else { format!("error: {file}:{at}: ") };
    let err = stderr(o);
    assert!(err.starts_with(&place), "should start with {place:?}: {err}");
    assert!(!err.contains("internal error"), "{err}");
}

#[test]
fn bad_torque_files_are_refused_naming_file_line_column_and_nothing_is_written() {
    for bad in BAD {
        let dir = TempDir::new(bad.tag);
        std::fs::write(dir.join("x.toml"), external_paper_case(15.0)).unwrap();
        std::fs::write(dir.join("bad.csv"), bad.text).unwrap();
        for extra in [&["-o", "out.mcap", "--record-torques", "rec.csv"][..], &["--json", "--force"][..]] {
            let mut args = vec!["run", "x.toml", "--torques", "bad.csv"];
            args.extend(extra);
            let o = flexarm_in(&dir.0, &args);
            assert_refused_at(&o, "bad.csv", bad.at, bad.needles);
            assert!(o.stdout.is_empty(), "{}: {}", bad.tag, stdout(&o));
            assert_eq!(dir.entries(), ["bad.csv", "x.toml"], "{}: no log, partial or torque file", bad.tag);
        }
    }
    // The good file, for contrast: the same scenario runs (shortened to 0.1 s).
    let dir = TempDir::new("good");
    std::fs::write(dir.join("x.toml"), external_paper_case(0.1)).unwrap();
    std::fs::write(dir.join("good.csv"), GOOD).unwrap();
    ok(&dir, &["run", "x.toml", "--torques", "good.csv", "-o", "out.mcap"]);
}

#[test]
fn a_missing_file_or_a_directory_is_refused_and_nothing_is_written() {
    let dir = TempDir::new("unreadable");
    std::fs::write(dir.join("x.toml"), external_paper_case(15.0)).unwrap();
    std::fs::create_dir(dir.join("torques")).unwrap();
    for (file, needles) in [
        ("missing.csv", &["cannot read the file", "No such file", "CSV with the columns t, tau_1, tau_2"][..]),
        ("torques", &["cannot read the file", "directory"][..]),
        ("torques/", &["cannot read the file"][..]),
    ] {
        let o = flexarm_in(&dir.0, &["run", "x.toml", "--torques", file, "-o", "out.mcap", "--record-torques", "rec.csv"]);
        assert_refused_at(&o, file, "", needles);
        assert_eq!(dir.entries(), ["torques", "x.toml"], "{file}: nothing written");
    }
}

#[test]
fn torques_and_the_controller_kind_must_agree() {
    let dir = TempDir::new("kinds");
    std::fs::write(dir.join("ext.toml"), external_paper_case(15.0)).unwrap();
    std::fs::write(dir.join("good.csv"), GOOD).unwrap();
    let before = dir.entries();
    // An external scenario without --torques.
    let o = flexarm_in(&dir.0, &["run", "ext.toml", "-o", "out.mcap", "--record-torques", "rec.csv"]);
    assert_input_error(&o, &["ext.toml", "controller.kind = \"external\"", "--torques FILE.csv", "t, tau_1, tau_2"]);
    assert_eq!(dir.entries(), before);
    // --torques with a law that computes its own.
    let choi = example("choi1998.toml");
    let o = flexarm_in(&dir.0, &["run", choi.to_str().unwrap(), "--torques", "good.csv", "-o", "out.mcap"]);
    assert_input_error(&o, &["--torques good.csv", "controller.kind = \"external\"", "\"hamiltonian\""]);
    let free = example("free-vibration.toml");
    let o = flexarm_in(&dir.0, &["run", free.to_str().unwrap(), "--torques", "good.csv", "-o", "out.mcap"]);
    assert_input_error(&o, &["--torques good.csv", "\"none\""]);
    assert_eq!(dir.entries(), before);
    // The rate 0 is refused for the external law in the scenario itself.
    std::fs::write(dir.join("rate0.toml"), common::replace_line(&external_paper_case(15.0), "rate_hz =", "rate_hz = 0.0")).unwrap();
    let o = flexarm_in(&dir.0, &["run", "rate0.toml", "--torques", "good.csv", "-o", "out.mcap"]);
    assert_input_error(&o, &["rate0.toml:", "key `controller.rate_hz`", "must be > 0 for controller.kind = \"external\""]);
    assert_eq!(dir.entries(), ["ext.toml", "good.csv", "rate0.toml"]);
}

#[test]
fn record_torques_does_not_overwrite_a_file_without_force() {
    let dir = TempDir::new("record-force");
    let text = with_duration(&std::fs::read_to_string(example("free-vibration.toml")).unwrap(), 0.01);
    std::fs::write(dir.join("x.toml"), text).unwrap();
    std::fs::write(dir.join("tau.csv"), b"precious").unwrap();
    let o = flexarm_in(&dir.0, &["run", "x.toml", "-o", "out.mcap", "--record-torques", "tau.csv"]);
    assert_input_error(&o, &["tau.csv", "exists already", "--force"]);
    assert_eq!(std::fs::read(dir.join("tau.csv")).unwrap(), b"precious");
    assert_eq!(dir.entries(), ["tau.csv", "x.toml"], "no log either");
    // With --force it is replaced: ten 1 ms periods of zero torque.
    ok(&dir, &["run", "x.toml", "-o", "out.mcap", "--record-torques", "tau.csv", "--force"]);
    let tau = std::fs::read_to_string(dir.join("tau.csv")).unwrap();
    let want: String = std::iter::once("t,tau_1,tau_2\n".to_string()).chain((0..10).map(|k| format!("{},0,0\n", k as f64 * 0.001))).collect();
    assert_eq!(tau, want);
    assert_eq!(dir.entries(), ["out.mcap", "tau.csv", "x.toml"]);
}

#[test]
fn record_torques_leaves_no_partial_file_when_the_log_cannot_be_created() {
    // Regression: the torque file's `.partial` was created before the log and left
    // behind when the log's directory did not exist (exit status 2).
    let dir = TempDir::new("record-no-log");
    let text = with_duration(&std::fs::read_to_string(example("free-vibration.toml")).unwrap(), 0.01);
    std::fs::write(dir.join("x.toml"), text).unwrap();
    let o = flexarm_in(&dir.0, &["run", "x.toml", "-o", "no/such/dir/out.mcap", "--record-torques", "tau.csv"]);
    assert_input_error(&o, &["no/such/dir/out.mcap.partial", "cannot create the log"]);
    assert_eq!(dir.entries(), ["x.toml"]);
}

/// The free-vibration example with the external law, 1 s, logged at `log_rate_hz`.
fn external_free_motion(log_rate_hz: f64) -> String {
    let text = example_with(
        "free-vibration.toml",
        &[("kind = \"none\"", EXTERNAL), ("log_rate_hz =", &format!("log_rate_hz = {log_rate_hz:?}"))],
    );
    with_duration(&text, 1.0)
}

#[test]
fn a_hand_written_step_profile_is_held_period_by_period() {
    let dir = TempDir::new("step");
    std::fs::write(dir.join("x.toml"), external_free_motion(500.0)).unwrap();
    std::fs::write(dir.join("step.csv"), "# 0.5 N m on joint 1 for 0.2 s\nt, tau_1, tau_2\n0, 0.5, 0\n0.2, 0, 0\n1.0, 0, 0\n").unwrap();
    ok(&dir, &["run", "x.toml", "--torques", "step.csv", "-o", "x.mcap", "--record-torques", "held.csv"]);
    let csv = export(&dir, "x.mcap");
    let (t, tau_1, tau_2) = (cells(&csv, "t"), cells(&csv, "tau_1"), cells(&csv, "tau_2"));
    assert_eq!(t.len(), 501);
    assert!(tau_2.iter().all(|c| *c == "0.0"));
    // A row at t holds the torques applied just before t (those of the period
    // ending at t; at t = 0 the first period's): the log's instants 0.002 k fall on
    // the 1 ms period boundaries exactly, and the row at a boundary is written
    // when the integration reaches it, before the next period's torques are
    // sampled. So the row at t = 0.2 s carries the 0.5 N m of the period
    // [0.199, 0.2] s, and the zero torque of the row at 0.2 s shows from 0.202 s.
    for (i, (t, tau)) in t.iter().zip(&tau_1).enumerate() {
        let want = if number(t) <= 0.2 { "0.5" } else { "0.0" };
        assert_eq!(*tau, want, "row {i}, t = {t}");
    }
    assert_eq!(t[100], "0.2");
    // The torques held in each period: 0.5 N m in the 200 periods from 0 to 0.199 s.
    let held = std::fs::read_to_string(dir.join("held.csv")).unwrap();
    let rows: Vec<&str> = held.lines().skip(1).collect();
    assert_eq!(rows.len(), 1000);
    assert_eq!((rows[0], rows[199], rows[200], rows[999]), ("0,0.5,0", "0.199,0.5,0", "0.2,0,0", "0.999,0,0"));
    // The plant got them: the torque did work on the arm up to 0.2 s, and after it
    // the free Hamiltonian is conserved (no damping, no torque).
    let energy: Vec<f64> = cells(&csv, "energy").iter().map(|c| number(c)).collect();
    assert!((energy[100] - energy[0]).abs() > 1e-3, "work done: {} J -> {} J", energy[0], energy[100]);
    let e = energy[100];
    let drift = energy[100..].iter().map(|x| (x - e).abs() / e.abs()).fold(0.0, f64::max);
    assert!(drift < 1e-8, "energy drift after the step {drift}");
}

/// The torque-file example of docs/scenario.md, as printed there.
const DOCS_EXAMPLE: &str = "# step on joint 1, then a release of joint 2\nt,tau_1,tau_2\n0,0.5,0\n0.25,0.5,-0.1\n1,0,0\n";

#[test]
fn the_last_row_holds_to_the_end_of_a_longer_run_with_a_note() {
    // The docs' example, run for 2 s: its last row (t = 1 s) holds zero torque
    // for the second half, as every earlier row holds until the next.
    let doc = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scenario.md")).unwrap();
    assert!(doc.contains(&format!("```text\n{DOCS_EXAMPLE}```")), "the example in docs/scenario.md changed");
    let dir = TempDir::new("held-last");
    std::fs::write(dir.join("x.toml"), with_duration(&external_free_motion(500.0), 2.0)).unwrap();
    std::fs::write(dir.join("torques.csv"), DOCS_EXAMPLE).unwrap();
    let o = ok(&dir, &["run", "x.toml", "--torques", "torques.csv", "-o", "x.mcap", "--record-torques", "held.csv"]);
    assert!(
        stderr(&o).contains("note: torques.csv: its last row (t = 1 s) holds tau = (0, 0) N m to the end of the run (t = 2 s)"),
        "{}",
        stderr(&o)
    );
    let held = std::fs::read_to_string(dir.join("held.csv")).unwrap();
    let rows: Vec<&str> = held.lines().skip(1).collect();
    assert_eq!(rows.len(), 2000);
    assert_eq!((rows[249], rows[250], rows[999], rows[1000], rows[1999]), ("0.249,0.5,0", "0.25,0.5,-0.1", "0.999,0.5,-0.1", "1,0,0", "1.999,0,0"));
    // A file that reaches the last period gets no note.
    std::fs::write(dir.join("x1.toml"), external_free_motion(500.0)).unwrap();
    let o = ok(&dir, &["run", "x1.toml", "--torques", "held.csv", "-o", "x1.mcap", "--force"]);
    assert!(!stderr(&o).contains("holds tau"), "{}", stderr(&o));
}

#[test]
fn a_row_off_the_period_grid_takes_effect_at_the_next_period_start() {
    // 1 kHz control, logged at 2 kHz so that a row falls mid-period.
    let dir = TempDir::new("off-grid");
    std::fs::write(dir.join("x.toml"), external_free_motion(2000.0)).unwrap();
    std::fs::write(dir.join("off.csv"), "t,tau_1,tau_2\n0,0,0\n0.2005,0.25,-0.125\n1,0,0\n").unwrap();
    ok(&dir, &["run", "x.toml", "--torques", "off.csv", "-o", "x.mcap", "--record-torques", "held.csv"]);
    // The period starting at 0.2 s was sampled before the row's time: it holds the
    // zero torque; the row acts from the next period start, 0.201 s.
    let held = std::fs::read_to_string(dir.join("held.csv")).unwrap();
    let rows: Vec<&str> = held.lines().skip(1).collect();
    assert_eq!((rows[200], rows[201], rows[999]), ("0.2,0,0", "0.201,0.25,-0.125", "0.999,0.25,-0.125"));
    let csv = export(&dir, "x.mcap");
    let (t, tau_1, tau_2) = (cells(&csv, "t"), cells(&csv, "tau_1"), cells(&csv, "tau_2"));
    assert_eq!((t[401], t[402], t[403]), ("0.2005", "0.201", "0.2015"));
    for i in 0..t.len() {
        // The log rows at 0.2005 s (mid-period) and 0.201 s (the period's end)
        // carry the zero torque of the period [0.2, 0.201] s.
        let want = if i <= 402 { ["0.0", "0.0"] } else { ["0.25", "-0.125"] };
        assert_eq!([tau_1[i], tau_2[i]], want, "row {i}, t = {}", t[i]);
    }
}

#[test]
fn check_says_where_an_external_scenarios_torques_come_from() {
    let dir = TempDir::new("check");
    std::fs::write(dir.join("ext.toml"), external_paper_case(15.0)).unwrap();
    let o = ok(&dir, &["check", "ext.toml"]);
    let text = stdout(&o);
    let line = text.lines().find(|l| l.trim_start().starts_with("controller")).unwrap_or_else(|| panic!("{text}"));
    assert!(
        line.contains("external") && line.contains("1000 Hz") && line.contains("flexarm run ext.toml --torques FILE.csv"),
        "{line}"
    );
    assert_eq!(stderr(&o), "", "no warning");
    let o = ok(&dir, &["check", "ext.toml", "--json"]);
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["controller"]["kind"], "external");
    assert_eq!(doc["controller"]["rate_hz"], 1000.0);
    assert_eq!(doc["controller"]["torques"], "external");
    // The other laws: their torques are computed, or zero.
    for (name, kind, torques, words) in [
        ("choi1998.toml", "hamiltonian", "law", &["hamiltonian", "1000 Hz"][..]),
        ("free-vibration.toml", "none", "zero", &["none", "zero"][..]),
    ] {
        let path = example(name);
        let o = ok(&dir, &["check", path.to_str().unwrap()]);
        let text = stdout(&o);
        let line = text.lines().find(|l| l.trim_start().starts_with("controller")).unwrap_or_else(|| panic!("{text}"));
        assert!(words.iter().all(|w| line.contains(w)) && !line.contains("--torques"), "{name}: {line}");
        let o = ok(&dir, &["check", path.to_str().unwrap(), "--json"]);
        let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!((doc["controller"]["kind"].as_str(), doc["controller"]["torques"].as_str()), (Some(kind), Some(torques)), "{name}");
    }
}
