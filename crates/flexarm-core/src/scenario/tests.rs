//! The scenario module's unit tests.

use super::*;

/// Found by the fuzzer (docs/reliability.md): an empty key was reported as
/// key `` (nothing between the backticks).
#[test]
fn fuzz_empty_key_is_quoted_in_the_error() {
    let e = Scenario::parse("''=''", Some("f.toml".into())).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("\"\""));
    assert!(e.to_string().starts_with("f.toml:1:1: key `\"\"`: unknown key"), "{e}");
    // A quoted key with a dot stays one part.
    let e = Scenario::parse("[arm]\n\"link.1\" = 1\n", None).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("arm.\"link.1\""), "{e}");
}

/// Found by the property test: `sim = [0.001]` was read as sim.duration = 0.001
/// (serde takes a struct's fields from an array by position).
#[test]
fn proptest_a_section_written_as_an_array_is_refused() {
    let e = Scenario::parse("name = \"x\"\nsim = [0.001]\n", Some("f.toml".into())).unwrap_err();
    assert_eq!(e.to_string(), "f.toml:2:7: key `sim`: must be a table ([sim] or { ... }), found array");
    let e = Scenario::parse("[controller]\ntheta1_desired = [0.0, 0.5]\n", None).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("controller.theta1_desired"), "{e}");
    let e = Scenario::parse("arm = 3\n", None).unwrap_err();
    assert!(e.to_string().contains("key `arm`: must be a table"), "{e}");
}

/// Found by the property test: a key missing at the top of a file that starts
/// with a table header was reported in that table (`controller.arm`).
#[test]
fn proptest_missing_top_level_key_is_not_put_in_the_first_table() {
    let e = Scenario::parse("[controller]\nkind = \"none\"\n\n[sim]\ndt = 0.001\n", None).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("arm"), "{e}");
    assert!(e.message.contains("write it at the top of the file"), "{e}");
    // And one missing in a table is still named in it.
    let e = Scenario::parse("[arm.link1]\nmass = 1.0\n", None).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("arm.link1.length"), "{e}");
}

/// `sim.max_step` (issue 14): the default is the control period with a sampled
/// law and unbounded without one; an explicit `sim.dt` of an old file stays the
/// largest step; `max_step` wins over both; bad values name the key.
#[test]
fn max_step_defaults_and_the_old_meaning_of_dt() {
    let choi = example("choi1998.toml");
    let free = example("free-vibration.toml");
    let edit = |sc: &Scenario, k: &str, v: toml::Value| sc.replace(&[(k.into(), v)]).unwrap();
    // Both examples set dt = 1e-3: as before, the adaptive largest step.
    assert_eq!((choi.max_step(), free.max_step()), (1e-3, 1e-3));
    assert!(!choi.free_running() && free.free_running());
    // Without dt: the control period, or unbounded without a law.
    let mut c = choi.clone();
    c.file.sim.dt = None;
    assert_eq!(c.max_step(), 1e-3);
    let mut f = free.clone();
    f.file.sim.dt = None;
    assert_eq!(f.max_step(), f64::INFINITY);
    assert_eq!(f.file.sim.dt(), DEFAULT_DT);
    // max_step wins.
    assert_eq!(edit(&choi, "sim.max_step", toml::Value::Float(2e-4)).max_step(), 2e-4);
    assert_eq!(edit(&free, "sim.max_step", toml::Value::Float(0.5)).max_step(), 0.5);
    // A continuous-time law: unbounded (its periods of dt cut the steps).
    let mut k = c.clone();
    k.file.controller.rate_hz = 0.0;
    assert_eq!(k.max_step(), f64::INFINITY);
    for bad in [0.0, -1e-3, 1e-10, f64::NAN, f64::INFINITY] {
        let e = free.replace(&[("sim.max_step".into(), toml::Value::Float(bad))]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("sim.max_step"), "{bad}: {e}");
        assert!(e.message.contains(">= 1e-9 s"), "{e}");
    }
    // Absent keys stay absent through to_toml (so that an edit keeps the defaults).
    assert!(!f.to_toml().contains("max_step") && !f.to_toml().contains("dt ="));
}

fn example(name: &str) -> Scenario {
    Scenario::load(format!("../../examples/{name}")).unwrap()
}

fn edit(key: &str, value: impl Into<toml::Value>) -> (String, toml::Value) {
    (key.to_string(), value.into())
}

#[test]
fn replace_sets_the_keys_and_leaves_the_original() {
    let sc = example("choi1998.toml");
    let before = sc.clone();
    let new = sc.replace(&[edit("surface.radius", 0.6), edit("controller.kind", "hamiltonian-literal")]).unwrap();
    assert_eq!(sc, before);
    assert_eq!(new.file.surface.radius, 0.6);
    assert_eq!(new.file.controller.kind, ControllerKind::HamiltonianLiteral);
    assert_eq!(new.path, sc.path);
    assert_eq!(new.replaced, ["surface.radius", "controller.kind"]);
    // Everything else as before.
    let mut expected = sc.file.clone();
    expected.surface.radius = 0.6;
    expected.controller.kind = ControllerKind::HamiltonianLiteral;
    assert_eq!(new.file, expected);
    // The new text is the new scenario.
    assert!(Scenario::parse(&new.text, None).unwrap().same_experiment(&new));
    // Chained edits add to the replaced keys; an edited key is listed once.
    let again = new.replace(&[edit("sim.duration", 0.5), edit("surface.radius", 0.7)]).unwrap();
    assert_eq!(again.replaced, ["surface.radius", "controller.kind", "sim.duration"]);
    assert_eq!((again.file.surface.radius, again.file.sim.duration), (0.7, 0.5));
    // No edits: the same scenario.
    assert_eq!(sc.replace(&[]).unwrap(), sc);
}

#[test]
fn surface_error_defaults_to_zero_and_must_be_below_a_tenth_of_a_metre() {
    let sc = example("choi1998.toml");
    assert_eq!(sc.file.controller.surface_error, 0.0);
    assert_eq!(sc.replace(&[edit("controller.surface_error", -0.005)]).unwrap().file.controller.surface_error, -0.005);
    for bad in [0.1, -0.2, f64::NAN] {
        let e = sc.replace(&[edit("controller.surface_error", bad)]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("controller.surface_error"), "{e}");
    }
}

/// A TOML integer is a float key's value as in a file (`radius = 1`).
#[test]
fn force_desired_defaults_to_one_newton_and_must_be_finite_and_non_negative() {
    let sc = example("choi1998.toml");
    assert_eq!(sc.file.controller.force_desired, 1.0);
    assert_eq!(sc.replace(&[edit("controller.force_desired", 2.31)]).unwrap().file.controller.force_desired, 2.31);
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let e = sc.replace(&[edit("controller.force_desired", bad)]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("controller.force_desired"), "{e}");
        assert!(e.message.starts_with("must be a finite number >= 0"), "{e}");
    }
}

#[test]
fn replace_takes_an_integer_for_a_float_key() {
    let sc = example("free-vibration.toml");
    let new = sc.replace(&[edit("surface.radius", 1), edit("sim.duration", 2)]).unwrap();
    assert_eq!((new.file.surface.radius, new.file.sim.duration), (1.0, 2.0));
    // Three modes: the initial q of two values no longer fits.
    let e = sc.replace(&[edit("arm.link2.modes", 3)]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("initial.q"));
    assert_eq!(e.message, "must have 3 values (one per mode: arm.link2.modes = 3), found 2");
    // Integers in a list of floats too.
    let zeros = toml::Value::Array(vec![0.into(); 3]);
    let new = sc
        .replace(&[edit("arm.link2.modes", 3), edit("initial.q", zeros.clone()), edit("initial.q_dot", zeros)])
        .unwrap();
    assert_eq!((new.modes(), new.file.initial.q.as_deref()), (3, Some(&[0.0; 3][..])));
}

#[test]
fn replace_refuses_an_unknown_key_as_a_file_would() {
    let sc = example("choi1998.toml");
    let e = sc.replace(&[edit("surface.radus", 0.6)]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("surface.radus"));
    assert_eq!(e.file.as_deref(), Some("../../examples/choi1998.toml (replaced: surface.radus)"));
    assert_eq!((e.line, e.column), (None, None));
    assert_eq!(e.message, "unknown key `radus`: did you mean `radius`? The valid keys here are `shape`, `radius`, `center`, `point`, `normal`, `side`");
    // The same typo in a file: the same message, located in it.
    let text = sc.text.replace("radius = 0.5", "radus = 0.5");
    let in_file = Scenario::parse(&text, Some("f.toml".into())).unwrap_err();
    assert_eq!((in_file.key, in_file.message), (e.key, e.message));
    assert!(in_file.line.is_some());

    let e = sc.replace(&[edit("arm.link9.mass", 1.0)]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("arm.link9"));
    assert_eq!(e.message, "unknown key `link9`: did you mean `link1`? The valid keys here are `link1`, `link2`, `gravity`, `joint_damping`, `joint_coulomb`, `joint_coulomb_speed`");
    for key in ["", "surface..radius", ".x", "sim."] {
        let e = sc.replace(&[edit(key, 1.0)]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some(key));
        assert!(e.message.starts_with("is not a dotted key"), "{e}");
    }
}

#[test]
fn replace_refuses_a_bad_value_as_a_file_would() {
    let sc = example("choi1998.toml");
    let e = sc.replace(&[edit("surface.radius", -1)]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "../../examples/choi1998.toml (replaced: surface.radius): key `surface.radius`: \
         must be a finite number > 0, found -1"
    );
    let e = sc.replace(&[edit("surface.radius", "big")]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("surface.radius"));
    assert_eq!(e.message, "must be a number (like 0.5 or 2), found the text \"big\"");
    let e = sc.replace(&[edit("arm.link2.modes", 2.0)]).unwrap_err();
    assert_eq!(e.message, format!("must be an integer in 1..={}, found the number 2.0", crate::beam::MAX_MODES));
    let e = sc.replace(&[edit("controller.kind", "pid")]).unwrap_err();
    assert!(e.message.starts_with("must be one of \"none\", \"hamiltonian\""), "{e}");
    // An error of another key, caused by the edit: named, not located either.
    let e = sc.replace(&[edit("controller.rate_hz", 10.0), edit("sim.dt", 0.5)]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("sim.dt"));
    assert_eq!(e.file.as_deref(), Some("../../examples/choi1998.toml (replaced: controller.rate_hz, sim.dt)"));
    assert_eq!(e.line, None);
}

/// Every float key of the scenario refuses NaN and infinities, naming itself.
#[test]
fn replace_refuses_non_finite_values_at_every_float_key() {
    fn floats(table: &toml::Table, prefix: &str, out: &mut Vec<(String, usize)>) {
        for (k, v) in table {
            let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            match v {
                toml::Value::Table(t) => floats(t, &key, out),
                toml::Value::Float(_) => out.push((key, 0)),
                toml::Value::Array(a) => out.push((key, a.len())),
                _ => {}
            }
        }
    }
    let sc = example("choi1998.toml");
    let mut keys = Vec::new();
    floats(&sc.to_table(), "", &mut keys);
    assert!(keys.len() >= 37, "{keys:?}");
    for (key, len) in keys {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            // A list is given its length, with the bad value first.
            let value = if len == 0 {
                toml::Value::Float(bad)
            } else {
                let mut v = vec![toml::Value::Float(0.0); len];
                v[0] = toml::Value::Float(bad);
                toml::Value::Array(v)
            };
            let e = sc.replace(&[(key.clone(), value)]).unwrap_err();
            assert_eq!(e.key.as_deref(), Some(key.as_str()), "{e}");
            assert!(e.message.contains(&bad.to_string()), "{e}");
        }
    }
}

#[test]
fn replace_sets_a_whole_table_and_creates_missing_ones() {
    let sc = example("choi1998.toml");
    let mut ramp = toml::Table::new();
    ramp.insert("offset".into(), 0.0.into());
    ramp.insert("rate".into(), 0.2.into());
    let new = sc.replace(&[edit("controller.theta1_desired", ramp)]).unwrap();
    assert_eq!(new.file.controller.theta1_desired, Ramp { offset: 0.0, rate: 0.2 });
    // A table replaces the table: a key left out takes its default.
    let mut only_rate = toml::Table::new();
    only_rate.insert("rate".into(), 0.3.into());
    let new = new.replace(&[edit("controller.theta1_desired", only_rate.clone())]).unwrap();
    assert_eq!(new.file.controller.theta1_desired, Ramp { offset: 0.0, rate: 0.3 });
    // A key of a table the file does not write ([contact] in free-vibration).
    let free = example("free-vibration.toml");
    assert!(!free.text.contains("[contact]"));
    let new = free.replace(&[edit("contact.model", "compliant"), edit("arm.gravity", 9.81)]).unwrap();
    assert_eq!((new.file.contact.model, new.file.arm.gravity), (ContactModel::Compliant, 9.81));
    // A key below a value that is not a table.
    let e = sc.replace(&[edit("name.x", 1.0)]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("name.x"));
    assert_eq!(
        e.message,
        "`name` holds a string, not a table, so no key can be set inside it; replace `name` itself"
    );
    let e = sc.replace(&[edit("surface.radius.value", 1.0)]).unwrap_err();
    assert!(e.message.starts_with("`surface.radius` holds a float"), "{e}");
    // A section given as something else than a table, as in a file.
    let e = sc.replace(&[edit("controller.theta1_desired", 0.5)]).unwrap_err();
    assert_eq!(e.message, "must be a table ([controller.theta1_desired] or { ... }), found float");
}

/// After replace the text is generated: later errors name the source as replace
/// does, without a line in text the user never saw.
#[test]
fn errors_after_replace_are_not_located_in_the_generated_text() {
    let sc = example("free-vibration.toml");
    let new = sc.replace(&[edit("sim.duration", 0.5)]).unwrap();
    let e = new.error_at("controller.kind", "some message");
    assert_eq!(e.file.as_deref(), Some("../../examples/free-vibration.toml (replaced: sim.duration)"));
    assert_eq!((e.line, e.column), (None, None));
    assert!(sc.error_at("controller.kind", "m").line.is_some());
}

#[test]
fn from_parts_rebuilds_a_scenario_without_the_file() {
    let sc = example("choi1998.toml");
    let new = sc.replace(&[edit("sim.duration", 0.5)]).unwrap();
    for s in [&sc, &new] {
        let back = Scenario::from_parts(&s.text, s.path.clone(), s.replaced.clone()).unwrap();
        assert_eq!(&back, s);
    }
    let back = Scenario::from_parts(&sc.text, Some("/nonexistent/x.toml".into()), vec![]).unwrap();
    assert!(back.same_experiment(&sc));
    let e = Scenario::from_parts("name = 1", None, vec!["name".into()]).unwrap_err();
    assert_eq!(e.file.as_deref(), Some("<scenario> (replaced: name)"));
    assert_eq!(e.line, None);
}

/// `to_toml` writes every key, defaults filled in, and parses back into the same
/// experiment, float for float.
#[test]
fn to_toml_round_trips_every_example() {
    let mut n = 0;
    for entry in std::fs::read_dir("../../examples").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        n += 1;
        let sc = Scenario::load(&path).unwrap();
        let text = sc.to_toml();
        let back = Scenario::parse(&text, None).unwrap();
        assert!(back.same_experiment(&sc), "{}", path.display());
        assert_eq!(back.experiment, sc.experiment, "{}", path.display());
        assert_eq!(back.initial_state(), sc.initial_state());
        // Written in full: nothing left to default.
        assert_eq!(back.file, back.resolved_file());
        assert_eq!(back.to_toml(), text);
    }
    assert!(n >= 4);
    // Omitted optional keys are written with the values the model uses.
    let text = example("choi1998.toml").text;
    let start = text.find("[initial]").unwrap();
    let end = text.find("[sim]").unwrap();
    let bare = format!("{}{}", &text[..start], &text[end..]).replace("com = 0.25", "");
    let sc = Scenario::parse(&bare, None).unwrap();
    assert_eq!((sc.file.arm.link1.com, sc.file.initial.theta.as_ref()), (None, None));
    let full = sc.resolved_file();
    assert_eq!(full.arm.link1.com, Some(0.25));
    assert_eq!(full.initial.theta.as_deref(), Some(&[0.0, 0.0][..]));
    assert_eq!(full.initial.q.as_deref(), Some(&[0.0, 0.0][..]));
    assert!(Scenario::parse(&sc.to_toml(), None).unwrap().same_experiment(&sc));
}
