//! `flexarm fmu`: the archive's entries (model description, the shared library
//! for linux64, the scenario and the angle files it names), refusals with exit
//! status 2 (a scenario without control periods, an external law as a
//! controller, an existing output without --force, a missing library named by
//! FLEXARM_FMI_LIBRARY). FMPy checks the units themselves
//! (tests/python/test_fmi.py).

mod common;

use common::{assert_input_error, example, flexarm_in, replace_line, TempDir};
use std::io::Read;

fn entries(path: &std::path::Path) -> Vec<(String, Vec<u8>, Option<u32>)> {
    let mut zip = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    (0..zip.len())
        .map(|i| {
            let mut f = zip.by_index(i).unwrap();
            let mut bytes = Vec::new();
            f.read_to_end(&mut bytes).unwrap();
            (f.name().unwrap().to_string(), bytes, f.unix_mode())
        })
        .collect()
}

#[test]
fn the_fmu_holds_the_description_the_library_and_the_scenario() {
    let dir = TempDir::new("fmu");
    let out = flexarm_in(&dir.0, &["fmu", example("choi1998.toml").to_str().unwrap(), "--part", "plant", "-o", "p.fmu"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let e = entries(&dir.join("p.fmu"));
    let names: Vec<&str> = e.iter().map(|x| x.0.as_str()).collect();
    assert_eq!(
        names,
        ["modelDescription.xml", "binaries/linux64/flexarm_plant.so", "resources/scenario.toml", "resources/flexarm-fmu.toml"]
    );
    let xml = String::from_utf8(e[0].1.clone()).unwrap();
    assert!(xml.contains(r#"fmiVersion="2.0""#) && xml.contains(r#"modelIdentifier="flexarm_plant""#));
    assert!(e[1].1.starts_with(b"\x7fELF"), "the library is an ELF shared object");
    assert_eq!(e[1].2.map(|m| m & 0o777), Some(0o755));
    assert_eq!(e[2].1, std::fs::read(example("choi1998.toml")).unwrap(), "the scenario as given");
    let meta = String::from_utf8(e[3].1.clone()).unwrap();
    let guid = xml.split("guid=\"").nth(1).unwrap().split('"').next().unwrap();
    assert!(meta.contains("part = \"plant\"") && meta.contains(guid), "{meta}");
    // The same inputs give the same file; an existing one needs --force.
    let again = flexarm_in(&dir.0, &["fmu", example("choi1998.toml").to_str().unwrap(), "--part", "plant", "-o", "p.fmu"]);
    assert_input_error(&again, &["p.fmu: exists (give --force to overwrite it)"]);
    let forced =
        flexarm_in(&dir.0, &["fmu", example("choi1998.toml").to_str().unwrap(), "--part", "plant", "-o", "q.fmu", "--force"]);
    assert!(forced.status.success());
    assert_eq!(std::fs::read(dir.join("p.fmu")).unwrap(), std::fs::read(dir.join("q.fmu")).unwrap());
}

#[test]
fn a_servo_controllers_angle_file_goes_into_the_resources() {
    let dir = TempDir::new("fmu-servo");
    let text = std::fs::read_to_string(example("free-vibration.toml")).unwrap();
    let text = replace_line(
        &text,
        "kind = \"none\"",
        "kind = \"servo\"\nrate_hz = 1000.0\n[controller.servo]\nreference = \"angles/ref.csv\"\nstiffness = [10.0, 10.0]\ndamping = [1.0, 1.0]",
    );
    std::fs::create_dir_all(dir.join("angles")).unwrap();
    std::fs::write(dir.join("angles/ref.csv"), "t,theta1,theta2\n0,0,0\n10,0.1,0\n").unwrap();
    std::fs::write(dir.join("servo.toml"), &text).unwrap();
    let out = flexarm_in(&dir.0, &["fmu", "servo.toml", "--part", "controller", "-o", "c.fmu"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let e = entries(&dir.join("c.fmu"));
    let csv = e.iter().find(|x| x.0 == "resources/ref.csv").expect("the angle file under its plain name");
    assert_eq!(csv.1, std::fs::read(dir.join("angles/ref.csv")).unwrap());
    let scenario = e.iter().find(|x| x.0 == "resources/scenario.toml").unwrap();
    assert!(String::from_utf8_lossy(&scenario.1).contains("reference = \"ref.csv\""));
}

#[test]
fn scenarios_a_unit_cannot_run_are_refused() {
    let dir = TempDir::new("fmu-bad");
    let free = example("free-vibration.toml");
    let out = flexarm_in(&dir.0, &["fmu", free.to_str().unwrap(), "--part", "plant", "-o", "x.fmu"]);
    assert_input_error(&out, &["cannot make a plant unit of it", "controller.rate_hz must be > 0"]);
    let text = replace_line(&std::fs::read_to_string(example("choi1998.toml")).unwrap(), "kind = ", "kind = \"external\"");
    std::fs::write(dir.join("ext.toml"), text).unwrap();
    let out = flexarm_in(&dir.0, &["fmu", "ext.toml", "--part", "controller", "-o", "x.fmu"]);
    assert_input_error(&out, &["cannot make a controller unit of it", "takes its torques from the caller"]);
    // The plant of the same scenario is fine: the plant takes the master's torques whatever the law.
    let out = flexarm_in(&dir.0, &["fmu", "ext.toml", "--part", "plant", "-o", "x.fmu"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = flexarm_in(&dir.0, &["fmu", "ext.toml", "--part", "arm", "-o", "y.fmu"]);
    assert_eq!(out.status.code(), Some(2), "a bad --part is a usage error");
    assert!(!dir.join("y.fmu").exists());
}

#[test]
fn a_missing_library_named_by_the_environment_is_an_input_error() {
    let dir = TempDir::new("fmu-lib");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(["fmu", example("choi1998.toml").to_str().unwrap(), "--part", "plant", "-o", "x.fmu"])
        .current_dir(&dir.0)
        .env("FLEXARM_FMI_LIBRARY", dir.join("nowhere.so"))
        .output()
        .unwrap();
    assert_input_error(&out, &["nowhere.so", "named by FLEXARM_FMI_LIBRARY"]);
    assert!(!dir.join("x.fmu").exists());
}
