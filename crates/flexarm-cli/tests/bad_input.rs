//! Every class of bad scenario (docs/reliability.md, "Bad input"), through both
//! `flexarm check` and `flexarm run`: exit status 2, one line `error: FILE:LINE:COL:
//! key `KEY`: ...` naming what was found and what is valid, no panic, and for `run`
//! no log (nor partial file) left behind.

mod common;

use common::{example, flexarm_in, TempDir};
use std::process::Output;

fn example_text(name: &str) -> String {
    std::fs::read_to_string(example(name)).unwrap()
}

/// One bad scenario: the example it starts from, its edits (the one line starting
/// with `.0` becomes `.1`; an empty `.1` deletes it), the key the error must name
/// (None: a syntax error), the start of the line it must point at, and more text
/// the message must hold (what was found, what is valid).
struct Case {
    tag: &'static str,
    base: &'static str,
    edits: &'static [(&'static str, &'static str)],
    key: Option<&'static str>,
    line: &'static str,
    needles: &'static [&'static str],
}

const CHOI: &str = "choi1998.toml";
const FREE: &str = "free-vibration.toml";
const TWO: &str = "two-flexible-links.toml";

const CASES: &[Case] = &[
    // Syntax.
    Case { tag: "syntax", base: CHOI, edits: &[("inertia =", "inertia = = 1.6")], key: None, line: "inertia = = 1.6", needles: &["text after the value: a line holds one key = value", "(TOML syntax: extra `=`, expected nothing)"] },
    Case { tag: "syntax-number", base: CHOI, edits: &[("inertia =", "inertia = 1.6.2")], key: None, line: "inertia = 1.6.2", needles: &["this is not a number: a number is written like 0.5", "(TOML syntax: invalid float"] },
    Case { tag: "syntax-unit", base: CHOI, edits: &[("inertia =", "inertia = 1.6 kg")], key: None, line: "inertia = 1.6 kg", needles: &["no unit after it", "(TOML syntax:"] },
    Case { tag: "syntax-table", base: CHOI, edits: &[("[controller]", "[controller")], key: None, line: "[controller", needles: &["a table header is not closed"] },
    Case { tag: "unclosed-table", base: FREE, edits: &[("[sim]", "[sim")], key: None, line: "[sim", needles: &[] },
    // Unknown keys and tables: what is valid is listed.
    Case { tag: "unknown-key", base: CHOI, edits: &[("damping = 100.0", "stiffnes = 3.0")], key: Some("contact.stiffnes"), line: "stiffnes = 3.0", needles: &["unknown key `stiffnes`: did you mean `stiffness`?", "`damping`"] },
    Case { tag: "unknown-table", base: FREE, edits: &[("[controller]", "[controler]")], key: Some("controler"), line: "[controler]", needles: &["unknown key `controler`: did you mean `controller`?", "The valid keys here are `name`"] },
    // Wrong types.
    Case { tag: "type-string", base: CHOI, edits: &[("mass = 10.0", "mass = \"heavy\"")], key: Some("arm.link1.mass"), line: "mass = \"heavy\"", needles: &["must be a number (like 0.5 or 2), found the text \"heavy\""] },
    Case { tag: "type-float-modes", base: CHOI, edits: &[("modes = 2", "modes = 2.5")], key: Some("arm.link2.modes"), line: "modes = 2.5", needles: &["must be an integer in 1..=20, found the number 2.5"] },
    Case { tag: "type-array", base: FREE, edits: &[("theta = [", "theta = 1.5")], key: Some("initial.theta"), line: "theta = 1.5", needles: &["must be an array (like [0.1, 0.4]), found the number 1.5"] },
    Case { tag: "table-as-array", base: CHOI, edits: &[("theta1_desired =", "theta1_desired = [0.0, 0.5]")], key: Some("controller.theta1_desired"), line: "theta1_desired = [", needles: &["must be a table", "found array"] },
    // Missing required values: named by their full key, at their table.
    Case { tag: "missing-inertia", base: CHOI, edits: &[("inertia = 1.6", "")], key: Some("arm.link1.inertia"), line: "[arm.link1]", needles: &["missing key `inertia`: a required key, write it in [arm.link1]"] },
    Case { tag: "missing-youngs", base: FREE, edits: &[("youngs_modulus =", "")], key: Some("arm.link2.youngs_modulus"), line: "[arm.link2]", needles: &["missing key `youngs_modulus`"] },
    // Non-finite and negative physical values.
    Case { tag: "nan-mass", base: CHOI, edits: &[("mass = 10.0", "mass = nan")], key: Some("arm.link1.mass"), line: "mass = nan", needles: &["finite number > 0", "NaN"] },
    Case { tag: "inf-youngs", base: FREE, edits: &[("youngs_modulus =", "youngs_modulus = inf")], key: Some("arm.link2.youngs_modulus"), line: "youngs_modulus = inf", needles: &["inf"] },
    Case { tag: "negative-density", base: CHOI, edits: &[("density =", "density = -2800.0")], key: Some("arm.link2.density"), line: "density = -2800.0", needles: &["> 0", "-2800"] },
    Case { tag: "negative-tip-mass", base: FREE, edits: &[("tip_mass =", "tip_mass = -0.02")], key: Some("arm.link2.tip_mass"), line: "tip_mass = -0.02", needles: &[">= 0"] },
    Case { tag: "negative-tip-inertia", base: FREE, edits: &[("tip_mass =", "tip_mass = 0.02\ntip_inertia = -1e-3")], key: Some("arm.link2.tip_inertia"), line: "tip_inertia = -1e-3", needles: &[">= 0"] },
    Case { tag: "stiffening-with-surface", base: CHOI, edits: &[("tip_mass =", "tip_mass = 0.02\ngeometric_stiffening = true")], key: Some("arm.link2.geometric_stiffening"), line: "geometric_stiffening = true", needles: &["surface.shape = \"none\"", "circle"] },
    Case { tag: "stiffening-with-gravity", base: FREE, edits: &[("tip_mass =", "tip_mass = 0.02\ngeometric_stiffening = true"), ("[arm.link1]", "[arm]\ngravity = 9.81\n[arm.link1]          # rigid link")], key: Some("arm.link2.geometric_stiffening"), line: "geometric_stiffening = true", needles: &["arm.gravity = 0", "9.81"] },
    Case { tag: "negative-joint-damping", base: FREE, edits: &[("[arm.link1]", "[arm]\njoint_damping = [0.1, -0.2]\n[arm.link1]          # rigid link")], key: Some("arm.joint_damping"), line: "joint_damping = [0.1, -0.2]", needles: &[">= 0", "joint 2"] },
    Case { tag: "joint-damping-length", base: FREE, edits: &[("[arm.link1]", "[arm]\njoint_damping = [0.1]\n[arm.link1]          # rigid link")], key: Some("arm.joint_damping"), line: "joint_damping = [0.1]", needles: &["2"] },
    Case { tag: "nan-initial", base: FREE, edits: &[("q = [", "q = [nan, 0.0]")], key: Some("initial.q"), line: "q = [nan", needles: &["finite"] },
    Case { tag: "huge-deflection", base: FREE, edits: &[("q = [", "q = [1e200, 0.0]")], key: Some("initial.q"), line: "q = [1e200", needles: &["deflection", "small deflections"] },
    Case { tag: "huge-initial", base: FREE, edits: &[("q_dot = [", "q_dot = [1e300, 0.0]")], key: Some("initial"), line: "[initial]", needles: &["non-finite energy"] },
    // Array lengths against the mode count and the joints.
    Case { tag: "q-length", base: CHOI, edits: &[("q = [", "q = [0.0, 0.0, 0.0]")], key: Some("initial.q"), line: "q = [0.0, 0.0, 0.0]", needles: &["must have 2 values", "arm.link2.modes = 2", "found 3"] },
    Case { tag: "q-dot-length", base: FREE, edits: &[("modes = 2", "modes = 3")], key: Some("initial.q"), line: "q = [", needles: &["must have 3 values"] },
    Case { tag: "theta-length", base: FREE, edits: &[("theta = [", "theta = [0.0]")], key: Some("initial.theta"), line: "theta = [0.0]", needles: &["2 values"] },
    Case { tag: "gains-length", base: CHOI, edits: &[("ki = [", "ki = [5.0, 5.0, 5.0]")], key: Some("controller.ki"), line: "ki = [5.0, 5.0, 5.0]", needles: &["4 values"] },
    // Mode counts out of range.
    Case { tag: "modes-0", base: CHOI, edits: &[("modes = 2", "modes = 0")], key: Some("arm.link2.modes"), line: "modes = 0", needles: &["1..=20", "found 0"] },
    Case { tag: "modes-30", base: FREE, edits: &[("modes = 2", "modes = 30")], key: Some("arm.link2.modes"), line: "modes = 30", needles: &["1..=20", "found 30"] },
    // Surfaces the arm cannot reach, or reaches only at a singular elbow.
    Case { tag: "unreachable", base: CHOI, edits: &[("radius =", "radius = 1.2")], key: Some("surface.radius"), line: "radius = 1.2", needles: &["cannot reach", "1.2", "0 m ..= l1 + l2 = 1 m"] },
    Case { tag: "singular-stretched", base: CHOI, edits: &[("radius =", "radius = 1.0")], key: Some("surface.radius"), line: "radius = 1.0", needles: &["singular", "0.01 rad", "use a radius in"] },
    Case { tag: "singular-folded", base: CHOI, edits: &[("radius =", "radius = 0.001")], key: Some("surface.radius"), line: "radius = 0.001", needles: &["folded", "use a radius in 0.005"] },
    Case { tag: "radius-negative", base: CHOI, edits: &[("radius =", "radius = -0.5")], key: Some("surface.radius"), line: "radius = -0.5", needles: &["> 0"] },
    // The initial tip on the wrong side of the surface.
    Case { tag: "inside-penetrating", base: CHOI, edits: &[("side =", "side = \"inside\""), ("radius =", "radius = 0.6")], key: Some("initial.theta"), line: "theta = [", needles: &["penetrates", "|tip| <= 0.6 m"] },
    Case { tag: "outside-penetrating", base: CHOI, edits: &[("theta = [", "theta = [1.5, 2.5]")], key: Some("initial.theta"), line: "theta = [1.5, 2.5]", needles: &["penetrates", "|tip| >= 0.5 m"] },
    // Names that are not one of the valid values.
    Case { tag: "side", base: CHOI, edits: &[("side =", "side = \"above\"")], key: Some("surface.side"), line: "side = \"above\"", needles: &["\"outside\", \"inside\"", "\"above\""] },
    Case { tag: "integrator", base: FREE, edits: &[("integrator =", "integrator = \"euler\"")], key: Some("sim.integrator"), line: "integrator = \"euler\"", needles: &["\"rk45\"", "\"euler\""] },
    Case { tag: "empty-name", base: FREE, edits: &[("name =", "name = \" \"")], key: Some("name"), line: "name =", needles: &["non-empty"] },
    // Tolerances and rates that make no sense.
    Case { tag: "rtol-0", base: CHOI, edits: &[("rtol =", "rtol = 0.0")], key: Some("sim.rtol"), line: "rtol = 0.0", needles: &["1e-14..=1e-1"] },
    Case { tag: "rtol-1", base: FREE, edits: &[("rtol =", "rtol = 1.0")], key: Some("sim.rtol"), line: "rtol = 1.0", needles: &["found 1"] },
    Case { tag: "atol-negative", base: CHOI, edits: &[("atol =", "atol = -1e-10")], key: Some("sim.atol"), line: "atol = -1e-10", needles: &["1e-18..=1e0"] },
    Case { tag: "dt-above-period", base: CHOI, edits: &[("dt =", "dt = 0.01")], key: Some("sim.dt"), line: "dt = 0.01", needles: &["control period", "0.001 s", "found 0.01"] },
    Case { tag: "dt-0", base: FREE, edits: &[("dt =", "dt = 0.0")], key: Some("sim.dt"), line: "dt = 0.0", needles: &["1e-9 s"] },
    Case { tag: "max-step-0", base: FREE, edits: &[("dt =", "max_step = 0.0")], key: Some("sim.max_step"), line: "max_step = 0.0", needles: &[">= 1e-9 s", "largest step", "found 0"] },
    Case { tag: "max-step-nan", base: CHOI, edits: &[("dt =", "max_step = nan")], key: Some("sim.max_step"), line: "max_step = nan", needles: &["finite", "found NaN"] },
    Case { tag: "max-step-inf", base: FREE, edits: &[("dt =", "max_step = inf")], key: Some("sim.max_step"), line: "max_step = inf", needles: &["finite", "found inf"] },
    Case { tag: "duration-negative", base: FREE, edits: &[("duration =", "duration = -5.0")], key: Some("sim.duration"), line: "duration = -5.0", needles: &["> 0"] },
    Case { tag: "log-rate-0", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 0.0")], key: Some("sim.log_rate_hz"), line: "log_rate_hz = 0.0", needles: &["(0, 1e6] Hz"] },
    Case { tag: "deflection-warn-0", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\ndeflection_warn = 0.0")], key: Some("sim.deflection_warn"), line: "deflection_warn = 0.0", needles: &["ratio > 0", "found 0"] },
    Case { tag: "deflection-warn-negative", base: FREE, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\ndeflection_warn = -0.1")], key: Some("sim.deflection_warn"), line: "deflection_warn = -0.1", needles: &["ratio > 0", "found -0.1"] },
    Case { tag: "log-rate-too-low", base: FREE, edits: &[("log_rate_hz =", "log_rate_hz = 0.1")], key: Some("sim.log_rate_hz"), line: "log_rate_hz = 0.1", needles: &[">= 1 / sim.duration = 0.2 Hz"] },
    Case { tag: "controller-rate-negative", base: CHOI, edits: &[("rate_hz = 1000.0", "rate_hz = -1.0")], key: Some("controller.rate_hz"), line: "rate_hz = -1.0", needles: &[">= 0"] },
    Case { tag: "reference-offset", base: CHOI, edits: &[("theta1_desired =", "theta1_desired = { offset = 1e12, rate = 0.5 }")], key: Some("controller.theta1_desired.offset"), line: "theta1_desired =", needles: &["-1e3..=1e3 rad", "found 1000000000000"] },
    // A flexible link 1 (issue 16): what is not derived with it, and its keys.
    Case { tag: "flex1-hamiltonian", base: TWO, edits: &[("kind = \"none\"", "kind = \"hamiltonian\"")], key: Some("arm.link1.modes"), line: "modes = 2", needles: &["hamiltonian", "rigid link 1"] },
    Case { tag: "flex1-stiffening", base: TWO, edits: &[("hub_inertia = 1.0e-4", "hub_inertia = 1.0e-4\ngeometric_stiffening = true")], key: Some("arm.link1.modes"), line: "modes = 2", needles: &["geometric_stiffening"] },
    Case { tag: "flex1-surface", base: TWO, edits: &[("shape = \"none\"", "shape = \"circle\"\nradius = 0.7")], key: Some("arm.link1.modes"), line: "modes = 2", needles: &["surface.shape = \"circle\""] },
    Case { tag: "flex1-modes", base: TWO, edits: &[("modes = 2                #", "modes = 0")], key: Some("arm.link1.modes"), line: "modes = 0", needles: &["1..=20", "found 0"] },
    Case { tag: "flex1-area-moment", base: TWO, edits: &[("area_moment = 2.13e-10", "area_moment = -1.0")], key: Some("arm.link1.area_moment"), line: "area_moment = -1.0", needles: &["> 0"] },
    Case { tag: "link1-beam-key-without-modes", base: FREE, edits: &[("com = 0.25", "com = 0.25\nyoungs_modulus = 70.0e9")], key: Some("arm.link1.youngs_modulus"), line: "youngs_modulus = 70.0e9", needles: &["arm.link1.modes"] },
    // The loop between the arm and its law (issue 25): [sensors] and [actuator].
    Case { tag: "sensors-noise-negative", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[sensors]\n[sensors.force]\nnoise_std = -1.0")], key: Some("sensors.force.noise_std"), line: "noise_std = -1.0", needles: &[">= 0", "-1"] },
    Case { tag: "sensors-delay-negative", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[sensors.joint_angle]\ndelay_periods = -1")], key: Some("sensors.joint_angle.delay_periods"), line: "delay_periods = -1", needles: &["0..=10000", "found -1"] },
    Case { tag: "sensors-gain-error", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[sensors.strain_gauge]\ngain_error = -1.5")], key: Some("sensors.strain_gauge.gain_error"), line: "gain_error = -1.5", needles: &["> -1", "-1.5"] },
    Case { tag: "sensors-rate-source", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[sensors.joint_rate]\nsource = \"spline\"")], key: Some("sensors.joint_rate.source"), line: "source = \"spline\"", needles: &["\"true\", \"difference\"", "\"spline\""] },
    Case { tag: "sensors-damping-without-cutoff", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[sensors.joint_rate]\ndamping = 0.9")], key: Some("sensors.joint_rate.damping"), line: "damping = 0.9", needles: &["cutoff_hz > 0"] },
    Case { tag: "sensors-unknown-key", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[sensors.force]\nrnage = 10.0")], key: Some("sensors.force.rnage"), line: "rnage = 10.0", needles: &["unknown key", "did you mean `range`"] },
    Case { tag: "sensors-seed-negative", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[sensors]\nseed = -3")], key: Some("sensors.seed"), line: "seed = -3", needles: &[">= 0", "-3"] },
    Case { tag: "sensors-without-sampled-law", base: FREE, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[sensors]\nseed = 1")], key: Some("sensors"), line: "[sensors]", needles: &["sampled law", "controller.rate_hz > 0"] },
    Case { tag: "actuator-rate-limit-negative", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[actuator]\ntorque_constant = [1.0, 1.0]\ncurrent_limit = [10.0, 3.0]\nrate_limit = [-1.0, 0.0]")], key: Some("actuator.rate_limit"), line: "rate_limit = [-1.0", needles: &[">= 0", "0 = none"] },
    Case { tag: "actuator-bandwidth-length", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[actuator]\ntorque_constant = [1.0, 1.0]\ncurrent_limit = [10.0, 3.0]\nbandwidth_hz = [100.0]")], key: Some("actuator.bandwidth_hz"), line: "bandwidth_hz = [100.0]", needles: &["2 values", "found 1"] },
    Case { tag: "actuator-delay-huge", base: CHOI, edits: &[("log_rate_hz =", "log_rate_hz = 500.0\n[actuator]\ntorque_constant = [1.0, 1.0]\ncurrent_limit = [10.0, 3.0]\ndelay_periods = 20000")], key: Some("actuator.delay_periods"), line: "delay_periods = 20000", needles: &["0..=10000", "found 20000"] },
    Case { tag: "restitution", base: CHOI, edits: &[("model = \"rigid\"", "restitution = 1.5")], key: Some("contact.restitution"), line: "restitution = 1.5", needles: &["0..=1"] },
];

/// The case's scenario text (each edited line must exist exactly once).
fn text_of(case: &Case) -> String {
    let mut text = example_text(case.base);
    for (old, new) in case.edits {
        let hits = text.lines().filter(|l| l.trim_start().starts_with(old)).count();
        assert_eq!(hits, 1, "{}: expected one line starting with {old:?}", case.tag);
        let lines: Vec<&str> = text
            .lines()
            .filter(|l| !(new.is_empty() && l.trim_start().starts_with(old)))
            .map(|l| if l.trim_start().starts_with(old) { *new } else { l })
            .collect();
        text = lines.join("\n") + "\n";
    }
    text
}

fn check_message(case: &Case, text: &str, file: &str, o: &Output) {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let tag = case.tag;
    assert_eq!(o.status.code(), Some(2), "{tag}: stderr: {err}");
    assert!(o.stdout.is_empty(), "{tag}: nothing on stdout: {}", String::from_utf8_lossy(&o.stdout));
    assert!(!err.contains("panicked") && !err.contains("backtrace") && !err.contains("internal error"), "{tag}: {err}");
    assert_eq!(err.lines().count(), 1, "{tag}: one line: {err}");
    let line = text.lines().position(|l| l.trim_start().starts_with(case.line)).expect("line present") + 1;
    let place = format!("error: {file}:{line}:");
    assert!(err.starts_with(&place), "{tag}: should start with {place:?}: {err}");
    // file:line:col: a column too.
    let col = err[place.len()..].split(':').next().unwrap();
    assert!(col.parse::<usize>().is_ok_and(|c| c >= 1), "{tag}: column {col:?}: {err}");
    match case.key {
        Some(key) => assert!(err.contains(&format!(": key `{key}`: ")), "{tag}: should name key `{key}`: {err}"),
        None => assert!(!err.contains("key `"), "{tag}: a syntax error names no key: {err}"),
    }
    for n in case.needles {
        assert!(err.contains(n), "{tag}: should contain {n:?}: {err}");
    }
}

#[test]
fn check_refuses_every_bad_input_class_naming_file_line_column_and_key() {
    let dir = TempDir::new("check");
    for case in CASES {
        let text = text_of(case);
        let name = format!("{}.toml", case.tag);
        std::fs::write(dir.0.join(&name), &text).unwrap();
        for extra in [&[][..], &["--json"][..]] {
            let mut args = vec!["check", name.as_str()];
            args.extend(extra);
            check_message(case, &text, &name, &flexarm_in(&dir.0, &args));
        }
    }
}

#[test]
fn run_refuses_every_bad_input_class_and_leaves_no_file() {
    for case in CASES {
        let dir = TempDir::new(case.tag);
        let text = text_of(case);
        let name = format!("{}.toml", case.tag);
        std::fs::write(dir.0.join(&name), &text).unwrap();
        // With -o, and with the default `<name>.mcap` in the current directory.
        for extra in [&["-o", "out.mcap"][..], &[][..], &["--json", "--force"][..]] {
            let mut args = vec!["run", name.as_str()];
            args.extend(extra);
            check_message(case, &text, &name, &flexarm_in(&dir.0, &args));
            assert_eq!(dir.entries(), vec![name.clone()], "{}: no log, no partial file", case.tag);
        }
    }
}

#[test]
fn the_unmodified_examples_pass_check() {
    // The cases' bases are valid: each error above is the edit's alone.
    let dir = TempDir::new("bases");
    for base in [CHOI, FREE] {
        std::fs::write(dir.0.join(base), example_text(base)).unwrap();
        let o = flexarm_in(&dir.0, &["check", base]);
        assert_eq!(o.status.code(), Some(0), "{base}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

#[test]
fn a_log_longer_than_the_in_memory_cap_is_valid_for_the_cli_but_not_for_compare() {
    // 1e8 samples: `flexarm run` streams its log (no cap); `compare` keeps every
    // run's log in memory and refuses it, naming the key and the cap.
    let dir = TempDir::new("long-log");
    let text = example_text(CHOI).replace("duration = 15.0", "duration = 200000.0");
    assert!(text.contains("duration = 200000.0"));
    std::fs::write(dir.0.join("long.toml"), &text).unwrap();
    let o = flexarm_in(&dir.0, &["check", "long.toml"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let o = flexarm_in(&dir.0, &["compare", "long.toml", "--controllers", "none", "-o", "cmp"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("long.toml") && err.contains("sim.log_rate_hz") && err.contains("1e8 log samples"), "{err}");
    assert!(!dir.0.join("cmp").exists());
}
