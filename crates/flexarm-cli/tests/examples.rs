//! Every `examples/*.toml` is checked (`flexarm check`) and run (`flexarm run`, its
//! duration cut to 0.1 s in a temporary copy), and its log exported and plotted; and
//! the claim of `examples/stiff-many-modes.toml`, that rk45 needs many times the
//! steps of the implicit integrator, holds.

mod common;

use common::{example, example_scenarios, flexarm_in, stderr, TempDir};
use serde_json::Value;

#[test]
fn every_example_checks_and_runs() {
    let examples = example_scenarios();
    assert!(examples.len() >= 4, "{examples:?}");
    let dir = TempDir::new("examples");
    let mut ran = Vec::new();
    for path in &examples {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let out = flexarm_in(&dir.0, &[std::path::Path::new("check"), path]);
        assert_eq!(out.status.code(), Some(0), "check {}: {}", path.display(), stderr(&out));

        // A short run of a copy.
        let text = common::with_duration(&std::fs::read_to_string(path).unwrap(), 0.1);
        let copy = format!("{name}.toml");
        std::fs::write(dir.join(&copy), text).unwrap();
        let log = format!("{name}.mcap");
        let out = flexarm_in(&dir.0, &["run", &copy, "-o", &log, "--json"]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(0), "run {}: {err}", path.display());
        let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(summary["status"], "ok", "{name}");
        assert!((summary["t_end_s"].as_f64().unwrap() - 0.1).abs() < 1e-12, "{name}");

        // Its log exports and plots.
        let out = flexarm_in(&dir.0, &["export", &log, "--csv", &format!("{name}.csv")]);
        assert_eq!(out.status.code(), Some(0), "export {name}: {}", stderr(&out));
        let csv = std::fs::read_to_string(dir.join(&format!("{name}.csv"))).unwrap();
        assert_eq!(csv.lines().count() as u64, 1 + summary["samples"].as_u64().unwrap(), "{name}");
        let out = flexarm_in(&dir.0, &["plot", &log]);
        assert_eq!(out.status.code(), Some(0), "plot {name}: {}", stderr(&out));
        assert!(dir.join(&format!("{name}-plots/joint_angles.png")).is_file(), "{name}");
        ran.push(name);
    }
    for wanted in [
        "free-vibration",
        "stiff-many-modes",
        "choi1998",
        "choi1998-printed",
        "compliant-surface",
        "wall",
        "offset-circle",
        "wall-friction",
        "two-flexible-links",
    ] {
        assert!(ran.iter().any(|n| n == wanted), "{wanted} runs: ran {ran:?}");
    }
}

/// Off the circle about joint 1 the realisable law refuses the joint form of the
/// multiplier, and the literal law refuses to run: exit 2, naming the key.
#[test]
fn the_general_surface_examples_refuse_what_exists_on_the_centred_circle_only() {
    let dir = TempDir::new("surface-refusals");
    let wall = std::fs::read_to_string(example("wall.toml")).unwrap();
    for (name, text, key) in [
        ("joint-form", common::replace_line(&wall, "lambda_form =", "lambda_form = \"joint\""), "controller.lambda_form"),
        ("literal", common::replace_line(&wall, "kind =", "kind = \"hamiltonian-literal\""), "controller.kind"),
    ] {
        std::fs::write(dir.join(&format!("{name}.toml")), text).unwrap();
        let out = flexarm_in(&dir.0, &["run", &format!("{name}.toml"), "-o", &format!("{name}.mcap")]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(&format!("{name}.toml")) && err.contains(key), "{name}: {err}");
    }
}

/// `flexarm run --json` of `text` in `dir`: the summary.
fn run_json(dir: &TempDir, name: &str, text: &str) -> Value {
    std::fs::write(dir.join(&format!("{name}.toml")), text).unwrap();
    let out = flexarm_in(&dir.0, &["run", &format!("{name}.toml"), "-o", &format!("{name}.mcap"), "--json"]);
    assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_stiff_example_needs_the_implicit_integrator() {
    // The example as written (implicit) and with rk45: about a second of wall time.
    // (Over its first second alone the ratio is under 3: the implicit steps are small
    // while the first mode still swings by millimetres, and grow as it dies out.)
    let dir = TempDir::new("stiff");
    let text = std::fs::read_to_string(example("stiff-many-modes.toml")).unwrap();
    let rk45 = common::replace_line(&text, "integrator =", "integrator = \"rk45\"");
    let implicit = run_json(&dir, "implicit", &text);
    let explicit = run_json(&dir, "rk45", &rk45);
    assert_eq!(implicit["integrator"], "implicit");
    assert_eq!(explicit["integrator"], "rk45");
    let steps = |s: &Value| s["steps"].as_u64().unwrap();
    assert!(
        steps(&explicit) >= 5 * steps(&implicit),
        "rk45 {} steps, implicit {} steps",
        steps(&explicit),
        steps(&implicit)
    );
    // The same motion: the tip deflection agrees to well within its size.
    let d = |s: &Value| s["tip_deflection_final_m"].as_f64().unwrap();
    assert!((d(&implicit) - d(&explicit)).abs() < 1e-2 * d(&explicit).abs().max(1e-6), "{} vs {}", d(&implicit), d(&explicit));
}

/// `docs/scenario.md` stays true to the parser: its TOML examples, put together, are
/// one valid scenario, and every field of the scenario tables is documented there:
/// the file's sections (`crates/flexarm-core/src/scenario/file.rs`), the
/// `[controller]` table and every law's own table (the `...Settings` structs of
/// `crates/flexarm-core/src/control/`).
#[test]
fn the_scenario_format_doc_matches_the_parser() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let doc = std::fs::read_to_string(root.join("docs/scenario.md")).unwrap();
    let blocks: Vec<&str> = doc.split("```toml\n").skip(1).map(|b| b.split("```").next().unwrap()).collect();
    assert!(blocks.len() >= 8, "one example per section");
    let text = blocks.concat();
    if let Err(e) = flexarm_core::Scenario::parse(&text, Some("docs/scenario.md".into())) {
        panic!("the examples of docs/scenario.md do not parse: {e}\n{text}");
    }
    let dir = TempDir::new("doc");
    std::fs::write(dir.join("doc.toml"), &text).unwrap();
    let out = flexarm_in(&dir.0, &["check", "doc.toml"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));

    // Fields `pub name: ...` of the structs deserialised from the file.
    let mut sources = vec![std::fs::read_to_string(root.join("crates/flexarm-core/src/scenario/file.rs")).unwrap()];
    // (Not the test-only law of docs/extending.md, cargo feature `test-law`: no
    // user's build has its keys.)
    for entry in std::fs::read_dir(root.join("crates/flexarm-core/src/control")).unwrap() {
        let text = std::fs::read_to_string(entry.unwrap().path()).unwrap();
        if !text.starts_with("//! A test-only law") {
            sources.push(text);
        }
    }
    let source = sources.concat();
    let mut fields = Vec::new();
    for chunk in source.split("pub struct ").skip(1) {
        let (name, body) = chunk.split_once('{').unwrap();
        let name = name.trim();
        let table = name.ends_with("Section") || name.ends_with("Settings") || name.ends_with("Ramp") || name == "ScenarioFile";
        if !table {
            continue;
        }
        let body = body.split("\n}").next().unwrap();
        let mut test_only = false;
        for line in body.lines() {
            test_only |= line.contains("#[cfg(feature = \"test-law\")]");
            if let Some(rest) = line.trim().strip_prefix("pub ") {
                if !std::mem::take(&mut test_only) {
                    fields.push(rest.split(':').next().unwrap().trim().to_string());
                }
            }
        }
    }
    assert!(fields.len() > 40, "{fields:?}");
    for f in &fields {
        let documented = doc.contains(&format!("| `{f}` |"))
            || doc.contains(&format!(".{f}` |"))
            || doc.contains(&format!("`[{f}]`"))
            || doc.contains(&format!("`[controller.{f}]`"))
            || doc.contains(&format!("[arm.{f}]"));
        assert!(documented, "scenario key `{f}` is not documented in docs/scenario.md");
    }
}
