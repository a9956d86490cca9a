//! The `flexarm` binary end to end: `modes` against the paper's frequencies, `check`
//! on every example, and every kind of bad input giving exit status 2 and a one-line
//! `error:` naming the file, key and line, never a panic or a backtrace.

mod common;
#[path = "../../../tests/support/roots.rs"]
mod roots;

use common::{example, replace_line, stderr, stdout};

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

fn example_text(name: &str) -> String {
    std::fs::read_to_string(example(name)).unwrap()
}

/// Runs `flexarm ARGS` with `RUST_BACKTRACE=1`, as this environment sets it.
fn flexarm<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("the flexarm binary runs")
}

/// A scenario file under the temporary directory, unique to this process and call,
/// removed on drop.
struct TempScenario(PathBuf);

impl TempScenario {
    fn new(tag: &str, text: &str) -> Self {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("flexarm-cli-test-{}-{n}-{tag}.toml", std::process::id()));
        std::fs::write(&path, text).unwrap();
        Self(path)
    }
    fn path(&self) -> &Path {
        &self.0
    }
    fn name(&self) -> String {
        self.0.display().to_string()
    }
}

impl Drop for TempScenario {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// 1-based line of the first line of `text` starting with `start`.
fn line_of(text: &str, start: &str) -> usize {
    text.lines().position(|l| l.trim_start().starts_with(start)).expect("line present") + 1
}

fn choi_modified(old: &str, new: &str) -> String {
    replace_line(&example_text("choi1998.toml"), old, new)
}

fn assert_close(got: f64, want: f64, rel: f64, what: &str) {
    assert!(((got - want) / want).abs() <= rel, "{what}: got {got}, want {want} within {rel:e}");
}

/// No panic, no backtrace, whatever RUST_BACKTRACE says.
fn assert_no_panic(o: &Output) {
    let err = stderr(o);
    assert!(!err.contains("panicked"), "stderr: {err}");
    assert!(!err.contains("stack backtrace"), "stderr: {err}");
    assert!(!err.contains("internal error"), "stderr: {err}");
}

/// Exit status 2, nothing on stdout, and one line `error: ...` on stderr containing
/// every one of `needles`.
fn assert_input_error(o: &Output, needles: &[&str]) {
    assert_no_panic(o);
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(stdout(o), "", "nothing on stdout on error");
    assert!(err.starts_with("error: "), "stderr: {err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr should contain {n:?}: {err}");
    }
}

/// `modes --json`: the document as a list of (index, beta_l, omega, hz).
fn modes_json(path: &Path) -> Vec<(u64, f64, f64, f64)> {
    let o = flexarm(&[Path::new("modes"), path, Path::new("--json")]);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let doc: Value = serde_json::from_str(&stdout(&o)).expect("stdout is exactly one JSON document");
    let top = doc.as_object().unwrap();
    assert_eq!(top.keys().collect::<Vec<_>>(), ["modes"]);
    doc["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let keys: Vec<&String> = m.as_object().unwrap().keys().collect();
            assert_eq!(keys.len(), 4, "{m}");
            (
                m["index"].as_u64().unwrap(),
                m["beta_l"].as_f64().unwrap(),
                m["omega_rad_s"].as_f64().unwrap(),
                m["hz"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// The paper's beam (examples/choi1998.toml): sqrt(E I / (rho A)), the tip-mass
/// ratio mu = m_tip / (rho A l), and l.
const BEAM_L: f64 = 0.5;
fn beam_ei_rho_a() -> f64 {
    70.0e9 * 4.77e-11 / (2800.0 * 1.43e-4)
}
fn beam_mu() -> f64 {
    0.02 / (2800.0 * 1.43e-4 * BEAM_L)
}

/// The frequency equation of a clamped beam with a tip mass (no rotary inertia),
/// in L = beta l: 1 + cos L cosh L + mu L (cos L sinh L - sin L cosh L) = 0;
/// mu = 0 is the clamped-free beam's 1 + cos L cosh L = 0. Divided by cosh L so
/// that its size stays of order one.
fn frequency_equation(l: f64, mu: f64) -> f64 {
    (1.0 + l.cos() * l.cosh() + mu * l * (l.cos() * l.sinh() - l.sin() * l.cosh())) / l.cosh()
}

/// The first `n` roots of the frequency equation, found here by scanning for sign
/// changes and bisecting (independently of the library's root finder).
fn frequency_roots(mu: f64, n: usize) -> Vec<f64> {
    roots::roots(n, 1e-3, |l| frequency_equation(l, mu))
}

/// omega = (beta l)^2 / l^2 sqrt(E I / (rho A)).
fn omega_of(beta_l: f64) -> f64 {
    beta_l * beta_l / (BEAM_L * BEAM_L) * beam_ei_rho_a().sqrt()
}

#[test]
fn modes_json_clamped_mass_matches_the_tip_mass_eigenproblem() {
    let modes = modes_json(&example("choi1998.toml"));
    assert_eq!(modes.len(), 2);
    let roots = frequency_roots(beam_mu(), 2);
    for (j, (root, (index, beta_l, omega, hz))) in roots.iter().zip(&modes).enumerate() {
        assert_eq!(*index, j as u64 + 1);
        // beta l is the j-th root of the tip-mass frequency equation: it makes the
        // equation vanish, and it is the root found here.
        assert!(frequency_equation(*beta_l, beam_mu()).abs() < 1e-10, "mode {}: residual {:e}", j + 1, frequency_equation(*beta_l, beam_mu()));
        assert_close(*beta_l, *root, 1e-10, "beta_l");
        assert_close(*omega, omega_of(*root), 1e-9, "omega");
        assert_close(*hz, omega / std::f64::consts::TAU, 1e-12, "hz");
    }
    // The numbers the docs quote: 34.29 and 223.60 rad/s.
    assert_close(modes[0].2, 34.29, 5e-4, "omega_1");
    assert_close(modes[1].2, 223.60, 5e-4, "omega_2");
}

#[test]
fn modes_json_clamped_free_gives_the_clamped_free_roots_near_the_papers_frequencies() {
    let file = TempScenario::new("clamped-free", &choi_modified("boundary =", "boundary = \"clamped-free\""));
    let modes = modes_json(file.path());
    assert_eq!(modes.len(), 2);
    // Clamped-free roots of 1 + cos L cosh L = 0: 1.8751 and 4.6941.
    let roots = frequency_roots(0.0, 2);
    for (j, root) in roots.iter().enumerate() {
        assert_close(modes[j].1, *root, 1e-10, "beta_l");
        assert_close(modes[j].2, omega_of(*root), 1e-9, "omega");
    }
    assert_close(modes[0].1, 1.875104068711961, 1e-9, "beta_l 1");
    assert_close(modes[1].1, 4.694091132974175, 1e-9, "beta_l 2");
    // That is 40.61 and 254.52 rad/s; the paper prints 40.63 and 254.65 rad/s
    // (Table 1's parameters rounded): within 0.06 %.
    assert_close(modes[0].2, 40.61, 5e-4, "omega_1");
    assert_close(modes[1].2, 254.52, 5e-4, "omega_2");
    assert_close(modes[0].2, 40.63, 6e-4, "the paper's omega_1");
    assert_close(modes[1].2, 254.65, 6e-4, "the paper's omega_2");
}

#[test]
fn modes_table_names_the_boundary_condition() {
    let o = flexarm(&[Path::new("modes"), &example("choi1998.toml")]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("clamped-mass"), "{out}");
    assert!(out.contains("beta*l") && out.contains("rad/s") && out.contains("Hz"), "{out}");
    assert!(out.contains("34.28") && out.contains("223.5"), "{out}");
    assert_eq!(stderr(&o), "");
}

#[test]
fn check_succeeds_on_every_example() {
    let names = common::example_scenarios();
    for wanted in ["choi1998.toml", "choi1998-printed.toml", "free-vibration.toml", "stiff-many-modes.toml"] {
        assert!(names.iter().any(|p| p.ends_with(wanted)), "examples/{wanted} exists");
    }
    for path in &names {
        let o = flexarm(&[Path::new("check"), path]);
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(0), "{}: {}", path.display(), stderr(&o));
        assert_eq!(stderr(&o), "", "{}: no warnings", path.display());
        assert!(stdout(&o).contains("result       ok"), "{}", stdout(&o));

        let o = flexarm(&[Path::new("check"), path, Path::new("--json")]);
        assert_eq!(o.status.code(), Some(0));
        let doc: Value = serde_json::from_str(&stdout(&o)).unwrap();
        let modes = flexarm_core::Scenario::load(path).unwrap().modes();
        assert_eq!(doc["model"]["dof"], 2 + modes as u64, "{}", path.display());
        assert_eq!(doc["warnings"].as_array().unwrap().len(), 0);
    }
}

#[test]
fn check_reports_the_circle_and_the_initial_tip() {
    let o = flexarm(&[Path::new("check"), &example("choi1998.toml"), Path::new("--json")]);
    assert_eq!(o.status.code(), Some(0));
    let doc: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let s = &doc["surface"];
    // R = 0.5 = l1 = l2: cos theta2* = (0.25 - 0.5) / 0.5, theta2* = 2 pi / 3.
    assert_close(s["elbow_angle_rad"].as_f64().unwrap(), 2.0 * std::f64::consts::FRAC_PI_3, 1e-12, "theta2*");
    assert_eq!(s["reach_max_m"], 1.0);
    // Stretched arm: |tip| = l1 + l2 = 1 m, 0.5 m clear of the surface.
    assert_close(doc["initial"]["tip_radius_m"].as_f64().unwrap(), 1.0, 1e-12, "|tip|");
    assert_close(doc["initial"]["clearance_m"].as_f64().unwrap(), 0.5, 1e-12, "clearance");
    assert_close(doc["step"]["omega_max_rad_s"].as_f64().unwrap(), 223.60, 5e-4, "omega_max");
    assert_close(doc["model"]["link2_beam_mass_kg"].as_f64().unwrap(), 2800.0 * 1.43e-4 * 0.5, 1e-12, "beam mass");

    let free = flexarm(&[Path::new("check"), &example("free-vibration.toml"), Path::new("--json")]);
    let doc: Value = serde_json::from_str(&stdout(&free)).unwrap();
    assert!(doc["surface"].is_null());
    assert!(doc["initial"]["energy_j"].as_f64().unwrap() > 0.0);
}

#[test]
fn syntax_error_names_file_and_line() {
    let text = choi_modified("inertia = 1.6", "inertia = = 1.6");
    let file = TempScenario::new("syntax", &text);
    let line = line_of(&text, "inertia = = 1.6");
    let o = flexarm(&[Path::new("check"), file.path()]);
    assert_input_error(&o, &[&format!("{}:{line}:", file.name())]);
}

#[test]
fn unknown_key_names_file_key_and_line() {
    let text = choi_modified("damping = 100.0", "damping = 100.0\nstiffnes = 3.0");
    let file = TempScenario::new("unknown-key", &text);
    let line = line_of(&text, "stiffnes =");
    for cmd in ["check", "modes"] {
        let o = flexarm(&[Path::new(cmd), file.path()]);
        assert_input_error(&o, &[&format!("{}:{line}:", file.name()), "stiffnes"]);
    }
}

#[test]
fn mode_count_out_of_range_names_the_key() {
    for bad in ["modes = 0", "modes = 30"] {
        let text = choi_modified("modes =", bad);
        let file = TempScenario::new("modes", &text);
        let line = line_of(&text, bad);
        for cmd in ["check", "modes"] {
            let o = flexarm(&[Path::new(cmd), file.path(), Path::new("--json")]);
            assert_input_error(&o, &[&format!("{}:{line}:", file.name()), "key `arm.link2.modes`"]);
        }
    }
}

#[test]
fn wrong_length_initial_q_names_the_key() {
    let text = choi_modified("q = [", "q = [0.0, 0.0, 0.0]");
    let file = TempScenario::new("initial-q", &text);
    let line = line_of(&text, "q = [0.0, 0.0, 0.0]");
    let o = flexarm(&[Path::new("check"), file.path()]);
    assert_input_error(&o, &[&format!("{}:{line}:", file.name()), "key `initial.q`", "2"]);
}

#[test]
fn unreachable_radius_names_the_key() {
    let text = choi_modified("radius =", "radius = 1.2");
    let file = TempScenario::new("radius", &text);
    let line = line_of(&text, "radius = 1.2");
    let o = flexarm(&[Path::new("check"), file.path()]);
    assert_input_error(&o, &[&format!("{}:{line}:", file.name()), "key `surface.radius`", "1.2"]);
}

#[test]
fn missing_file_names_the_file() {
    let path = std::env::temp_dir().join(format!("flexarm-cli-test-{}-does-not-exist.toml", std::process::id()));
    for cmd in ["check", "modes"] {
        let o = flexarm(&[Path::new(cmd), &path]);
        assert_input_error(&o, &[&path.display().to_string(), "cannot read"]);
    }
}

#[test]
fn initial_tip_inside_the_surface_is_an_error_on_initial_theta() {
    // Free side inside |tip| <= 0.6 m, but the stretched arm starts at |tip| = 1 m.
    let text = choi_modified("side =", "side = \"inside\"");
    let text = replace_line(&text, "radius =", "radius = 0.6");
    let file = TempScenario::new("penetrating", &text);
    let line = line_of(&text, "theta = [");
    let o = flexarm(&[Path::new("check"), file.path()]);
    assert_input_error(&o, &[&format!("{}:{line}:", file.name()), "key `initial.theta`", "penetrates"]);

    // Outside the 0.5 m circle, with the arm folded to |tip| = 2 l sin(theta2' / 2) < 0.5 m.
    let text = choi_modified("theta = [", "theta = [1.5, 2.5]");
    let file = TempScenario::new("penetrating-outside", &text);
    let o = flexarm(&[Path::new("check"), file.path()]);
    assert_input_error(&o, &["key `initial.theta`"]);
}

#[test]
fn near_singular_circle_warns() {
    // R = 0.9999 m: theta2* = acos(0.9996) = 0.028 rad from the stretched arm.
    let file = TempScenario::new("singular", &choi_modified("radius =", "radius = 0.9999"));
    let o = flexarm(&[Path::new("check"), file.path()]);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.starts_with("warning: ") && err.contains("key `surface.radius`") && err.contains("singular"), "{err}");
    assert!(stdout(&o).contains("1 warning"));

    let o = flexarm(&[Path::new("check"), file.path(), Path::new("--json")]);
    let doc: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(doc["warnings"].as_array().unwrap().len(), 1);
}

#[test]
fn fixed_step_too_large_for_the_highest_mode_warns() {
    // A 40 Hz controller: its 25 ms period admits the 20 ms step (sim.dt may not
    // exceed the control period).
    let slow = choi_modified("rate_hz =", "rate_hz = 40.0");
    for integrator in ["rk4", "symplectic"] {
        let text = replace_line(&slow, "integrator =", &format!("integrator = \"{integrator}\""));
        // dt * omega_max = 0.02 * 223.6 = 4.5 > 2.5.
        let file = TempScenario::new("big-step", &replace_line(&text, "dt =", "dt = 0.02"));
        let o = flexarm(&[Path::new("check"), file.path()]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains("warning: ") && err.contains("key `sim.dt`") && err.contains("too large"), "{err}");
    }

    // The same step with the adaptive integrator is only a largest step: no warning.
    let file = TempScenario::new("big-step-rk45", &replace_line(&slow, "dt =", "dt = 0.02"));
    let o = flexarm(&[Path::new("check"), file.path()]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(stderr(&o), "");
}

#[test]
fn usage_errors_exit_2_without_panic() {
    let cases: &[&[&str]] = &[&[], &["modes"], &["check"], &["frobnicate"], &["modes", "--jsn", "x.toml"]];
    for args in cases {
        let o = flexarm(args);
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        // clap: `error: ...` for a bad argument, the usage alone for no argument.
        assert!(stderr(&o).contains("error") || stderr(&o).contains("Usage"), "{args:?}");
    }
    let help = flexarm(&["--help"]);
    assert_eq!(help.status.code(), Some(0));
    assert!(stdout(&help).contains("modes") && stdout(&help).contains("check"));
}
