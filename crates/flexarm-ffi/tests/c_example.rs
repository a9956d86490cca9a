//! examples/c/paper_case.c and tests/c/checks.c compiled with the system C
//! compiler (`cc`) against the library cargo built for these tests, and run:
//! the paper case through the C interface equals `flexarm run`'s to the bit
//! (the final normal force, and the torques of each of the 15,000 control
//! periods against `--record-torques`), with the shared and with the static
//! library; bad input from C is a status.
//!
//! `flexarm run` is the binary cargo built beside this test (target/<profile>/
//! flexarm: the workspace test command builds it in the same invocation), or
//! `FLEXARM_BIN`. Without either, the C run is compared with the simulator's
//! own run in this process (the computation `flexarm run` makes) only, and the
//! test says so on stderr.

use flexarm_core::sim::Simulator;
use flexarm_core::Scenario;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// target/<profile>/deps, where cargo put this test and the libflexarm_ffi.so
/// and .a it built with it (`cargo build` copies them up to target/<profile>;
/// `cargo test` does not: the copies there may be older).
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().to_path_buf()
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("flexarm-ffi-c");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Compiles `source` into `out` with `cc`, linked to the shared library
/// (rpath set) or the static one.
fn compile(source: &Path, out: &Path, shared: bool) {
    let lib = lib_dir();
    let mut cc = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()));
    cc.args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o"])
        .arg(out)
        .arg(source)
        .arg("-I")
        .arg(repo().join("crates/flexarm-ffi/include"));
    if shared {
        assert!(lib.join("libflexarm_ffi.so").exists(), "no libflexarm_ffi.so in {}", lib.display());
        cc.arg("-L").arg(&lib).arg("-lflexarm_ffi").arg(format!("-Wl,-rpath,{}", lib.display()));
    } else {
        // The static library and what Rust's standard library needs from the system.
        cc.arg(lib.join("libflexarm_ffi.a")).args(["-lgcc_s", "-lutil", "-lrt", "-lpthread", "-lm", "-ldl", "-lc"]);
    }
    cc.arg("-lm");
    let status = cc.status().expect("the system C compiler `cc` runs");
    assert!(status.success(), "cc failed on {}", source.display());
}

/// A command running a compiled C program with the library its rpath names:
/// cargo runs tests with LD_LIBRARY_PATH holding target/<profile> (whose copy
/// of the library may be older than this build's), and LD_LIBRARY_PATH comes
/// before the rpath (RUNPATH) in the loader's search.
fn c_program(exe: &Path) -> Command {
    let mut cmd = Command::new(exe);
    cmd.env_remove("LD_LIBRARY_PATH");
    cmd
}

/// Runs the compiled paper case; returns its printed final normal force and
/// its rows (t, theta_1, theta_2, normal_force, tau_1, tau_2) per period.
fn run_paper_case(exe: &Path, rows: Option<&Path>) -> (f64, Vec<[f64; 6]>) {
    let mut cmd = c_program(exe);
    cmd.current_dir(repo()).arg("examples/choi1998.toml");
    if let Some(r) = rows {
        cmd.arg(r);
    }
    let out = cmd.output().unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    let force = stdout
        .lines()
        .find_map(|l| l.strip_prefix("normal force = ").and_then(|v| v.strip_suffix(" N")))
        .unwrap_or_else(|| panic!("no final force in {stdout:?}"));
    let rows = rows.map_or_else(Vec::new, |r| read_rows(r, 6).into_iter().map(|v| v.try_into().unwrap()).collect());
    (force.parse().unwrap(), rows)
}

/// The numeric rows of a CSV file with a header line (`n` columns).
fn read_rows(path: &Path, n: usize) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            assert_eq!(v.len(), n, "{l}");
            v
        })
        .collect()
}

/// The `flexarm` binary of this build, if there is one.
fn flexarm_binary() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("FLEXARM_BIN") {
        return Some(PathBuf::from(p));
    }
    let p = lib_dir().parent().unwrap().join("flexarm");
    p.exists().then_some(p)
}

/// The simulator's own run of the paper case in this process: each period's
/// (t, theta_1, theta_2, normal force) at its start and torques, and the log's
/// final normal force.
fn own_run() -> (Vec<[f64; 6]>, f64) {
    let sc = Scenario::load(repo().join("examples/choi1998.toml")).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    let mut rows = Vec::new();
    while !sim.finished() {
        let s = sim.sensors().unwrap();
        sim.step().unwrap();
        let tau = sim.commanded_torque();
        rows.push([s.t, s.a[0], s.a[1], s.normal_force, tau[0], tau[1]]);
    }
    (rows, *sim.log().normal_force.last().unwrap())
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn the_paper_case_in_c_is_flexarm_runs_to_the_bit() {
    let exe = scratch("paper_case");
    compile(&repo().join("examples/c/paper_case.c"), &exe, true);
    let rows_path = scratch("paper_case_rows.csv");
    let (force, rows) = run_paper_case(&exe, Some(&rows_path));
    assert_eq!(rows.len(), 15_000, "one row per 1 ms period over 15 s");

    // The simulator's own loop in this process: every period's sample and torques.
    let (own_rows, own_force) = own_run();
    assert_eq!(rows.len(), own_rows.len());
    for (k, (c, o)) in rows.iter().zip(&own_rows).enumerate() {
        assert!(same_bits(c, o), "period {k}: C {c:?}, simulator {o:?}");
    }
    assert_eq!(force.to_bits(), own_force.to_bits(), "C {force}, simulator {own_force}");
    // The paper case presses with its 2.3 N at the end (docs/reproduction.md).
    assert!((force - 2.3).abs() < 0.05, "{force}");

    let Some(bin) = flexarm_binary() else {
        eprintln!("no flexarm binary beside the test (build it: cargo build -p flexarm-cli): compared with the in-process run only");
        return;
    };
    let tau_path = scratch("paper_case_torques.csv");
    let out = Command::new(&bin)
        .current_dir(repo())
        .args(["run", "examples/choi1998.toml", "--json", "--force", "-o"])
        .arg(scratch("paper_case.mcap"))
        .arg("--record-torques")
        .arg(&tau_path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cli_force = summary["normal_force_final_n"].as_f64().unwrap();
    let stale = format!("(if {} is older than this build: cargo build -p flexarm-cli)", bin.display());
    assert_eq!(force.to_bits(), cli_force.to_bits(), "C {force}, flexarm run {cli_force} {stale}");
    let recorded = read_rows(&tau_path, 3);
    assert_eq!(recorded.len(), rows.len());
    for (k, (c, r)) in rows.iter().zip(&recorded).enumerate() {
        assert!(same_bits(&[c[0], c[4], c[5]], r), "period {k}: C t, tau {:?}, --record-torques {r:?} {stale}", [c[0], c[4], c[5]]);
    }
}

#[test]
fn the_static_library_gives_the_same_run() {
    let exe = scratch("paper_case_static");
    compile(&repo().join("examples/c/paper_case.c"), &exe, false);
    let (force, _) = run_paper_case(&exe, None);
    let (_, own_force) = own_run();
    assert_eq!(force.to_bits(), own_force.to_bits());
}

#[test]
fn bad_input_from_c_is_a_status() {
    let exe = scratch("checks");
    compile(&repo().join("crates/flexarm-ffi/tests/c/checks.c"), &exe, true);
    let out = c_program(&exe).arg(repo().join("examples/choi1998.toml")).output().unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.ends_with("0 failures\n"), "{stdout}");
    assert_eq!(stdout.lines().filter(|l| l.starts_with("ok ")).count(), 20, "{stdout}");
}
