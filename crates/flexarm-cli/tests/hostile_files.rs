//! Hostile input files through the binary: a torque file (`--torques`), an angle
//! file (`controller.servo.reference`), a sweep file and a scenario that is huge
//! (a sparse file over its limit), endless (`/dev/zero`, a pipe), binary (NUL
//! bytes, bytes that are not UTF-8) or absurd in its counts exit with status 2 and
//! one line that names the file (and the line and column, or the key), quickly,
//! and leave nothing behind (docs/reliability.md, "Hostile files"). The parsers'
//! own tests, with memory measured, are in crates/flexarm-core/tests/hostile_files.rs.

mod common;

use common::{assert_input_error, example, flexarm_in, replace_line, stderr, TempDir};
use std::time::{Duration, Instant};

/// The free-vibration example with `controller.kind = "external"`, 0.1 s.
fn external() -> String {
    let text = std::fs::read_to_string(example("free-vibration.toml")).unwrap();
    let text = replace_line(&text, "kind = \"none\"", "kind = \"external\"\nrate_hz = 1000.0");
    replace_line(&text, "duration = 5.0", "duration = 0.1")
}

/// `flexarm ARGS` in `dir`: exit 2 naming `needles`, within 10 s (on a loaded
/// machine; each takes milliseconds), nothing written but `keep`.
fn refused(dir: &TempDir, args: &[&str], needles: &[&str], keep: &[&str]) {
    let start = Instant::now();
    let o = flexarm_in(&dir.0, args);
    let took = start.elapsed();
    assert_input_error(&o, needles);
    assert!(took < Duration::from_secs(10), "{args:?} took {took:?}");
    assert!(!stderr(&o).chars().filter(|&c| c != '\n').any(char::is_control), "{}", stderr(&o));
    assert_eq!(dir.entries(), keep, "{args:?}: nothing written");
}

/// A sparse file of `len` bytes.
fn sparse(path: &std::path::Path, len: u64) {
    std::fs::File::create(path).unwrap().set_len(len).unwrap();
}

#[test]
fn hostile_torque_files_exit_2_naming_the_place() {
    let dir = TempDir::new("hostile-torques");
    std::fs::write(dir.join("x.toml"), external()).unwrap();
    fn run(file: &str) -> [&str; 8] {
        ["run", "x.toml", "--torques", file, "-o", "x.mcap", "--record-torques", "rec.csv"]
    }
    // Larger than the 1 GiB limit: refused from its size, not read.
    sparse(&dir.join("big.csv"), (1 << 30) + 1);
    refused(&dir, &run("big.csv"), &["big.csv: the file is 1.0 GiB", "larger than the limit of 1 GiB"], &["big.csv", "x.toml"]);
    std::fs::remove_file(dir.join("big.csv")).unwrap();
    // Endless: /dev/zero (NUL at once).
    refused(&dir, &run("/dev/zero"), &["/dev/zero:1:1: a NUL byte"], &["x.toml"]);
    // Binary, terminal escapes, a field of a million digits, a million fields.
    let cases: [(&str, Vec<u8>, &[&str]); 4] = [
        ("bin.csv", b"t,tau_1,tau_2\n0,0,0\n\x89PNG\r\n\x1a\n".to_vec(), &["bin.csv:3:1: not UTF-8 text: byte 0x89"]),
        ("esc.csv", b"t,tau_1,tau_2\n0,\x1b[2J,0\n".to_vec(), &["esc.csv:2:3:", "\\u{1b}[2J"]),
        ("long.csv", format!("t,tau_1,tau_2\n0,{}x,0\n", "9".repeat(1 << 20)).into_bytes(), &["long.csv:2:3:", "(1048577 characters)"]),
        ("wide.csv", format!("t,tau_1,tau_2\n0,0,0{}\n", ",0".repeat(1 << 20)).into_bytes(), &["wide.csv:2:7: 1048579 fields, expected 3"]),
    ];
    for (name, bytes, needles) in cases {
        std::fs::write(dir.join(name), bytes).unwrap();
        refused(&dir, &run(name), needles, &[name, "x.toml"]);
        std::fs::remove_file(dir.join(name)).unwrap();
    }
}

#[test]
fn a_torque_file_from_a_pipe_is_read_like_a_file() {
    // A FIFO written by a shell: read to its end, then checked as any file.
    let dir = TempDir::new("torque-pipe");
    std::fs::write(dir.join("x.toml"), external()).unwrap();
    let fifo = dir.join("tau.csv");
    if !std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
        eprintln!("no mkfifo: skipped");
        return;
    }
    let writer = std::thread::spawn(move || std::fs::write(&fifo, "t,tau_1,tau_2\n0,0,0\n0.05,nan,0\n"));
    let o = flexarm_in(&dir.0, &["run", "x.toml", "--torques", "tau.csv", "-o", "x.mcap"]);
    assert_input_error(&o, &["tau.csv:3:6: column `tau_1`: must be a finite number, found \"nan\""]);
    writer.join().unwrap().unwrap();
}

#[test]
fn a_hostile_angle_file_is_refused_under_its_key() {
    let dir = TempDir::new("hostile-angles");
    let text = std::fs::read_to_string(example("free-vibration.toml")).unwrap();
    let servo = |reference: &str| {
        let t = replace_line(
            &text,
            "kind = \"none\"",
            &format!(
                "kind = \"servo\"\nrate_hz = 1000.0\n[controller.servo]\nreference = \"{reference}\"\nstiffness = [10.0, 10.0]\ndamping = [1.0, 1.0]"
            ),
        );
        replace_line(&t, "duration = 5.0", "duration = 0.1")
    };
    std::fs::write(dir.join("zero.toml"), servo("/dev/zero")).unwrap();
    std::fs::write(dir.join("over.toml"), servo("over.csv")).unwrap();
    std::fs::write(dir.join("over.csv"), "t,theta1,theta2\n0,0,0\n1e-300,1e300,0\n1,0,0\n").unwrap();
    for (scenario, needles) in [
        ("zero.toml", &["key `controller.servo.reference`", "/dev/zero:1:1: a NUL byte"][..]),
        ("over.toml", &["key `controller.servo.reference`", "over.csv:3:1: the reference between this row"][..]),
    ] {
        // `run` (`check` does not build the controller, so reads no angle file).
        assert_input_error(&flexarm_in(&dir.0, &["run", scenario, "-o", "x.mcap"]), needles);
    }
    assert!(!dir.join("x.mcap").exists());
}

#[test]
fn hostile_sweep_files_and_scenarios_exit_2_quickly() {
    let dir = TempDir::new("hostile-sweeps");
    std::fs::write(dir.join("base.toml"), std::fs::read_to_string(example("free-vibration.toml")).unwrap()).unwrap();
    let axes: String = (0..20).map(|i| format!("\"k{i:02}\" = [0,1,2,3,4,5,6,7,8,9]\n")).collect();
    let deep = format!("\"sim.duration\" = {}0{}\n", "[".repeat(100_000), "]".repeat(100_000));
    let cases: [(&str, String, &[&str]); 5] = [
        ("grid.toml", format!("scenario = \"base.toml\"\n[grid]\n{axes}"), &["grid.toml: 1e20 grid points: 1e20 runs"]),
        (
            "draws.toml",
            "scenario = \"base.toml\"\nsamples = 1000000000000000000\nseed = 1\n[sample]\n\"sim.duration\" = { uniform = [0.1, 0.2] }\n".into(),
            &["1e18 runs, more than the 1000000"],
        ),
        ("deep.toml", format!("scenario = \"base.toml\"\n[grid]\n{deep}"), &["deep.toml:3:", "recursion"]),
        ("zero.toml", "scenario = \"/dev/zero\"\n[grid]\n\"sim.duration\" = [0.1]\n".into(), &["/dev/zero:1:1: a NUL byte"]),
        (
            "bin.toml",
            "scenario = \"base.toml\"\n[grid]\n\"sim.duration\" = [0.1]\n# \u{0}\n".into(),
            &["bin.toml:4:3: a NUL byte", "a sweep file is a TOML text file"],
        ),
    ];
    for (name, text, needles) in cases {
        std::fs::write(dir.join(name), text).unwrap();
        refused(&dir, &["sweep", name, "-o", "out.csv"], needles, &["base.toml", name]);
        std::fs::remove_file(dir.join(name)).unwrap();
    }
    // The same limits for scenarios run directly.
    refused(&dir, &["run", "/dev/zero", "-o", "x.mcap"], &["/dev/zero:1:1: a NUL byte"], &["base.toml"]);
    sparse(&dir.join("big.toml"), (16 << 20) + 1);
    refused(&dir, &["check", "big.toml"], &["big.toml: the file is 16.0 MiB", "larger than the limit of 16 MiB"], &["base.toml", "big.toml"]);
}
