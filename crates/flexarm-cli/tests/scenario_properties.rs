//! Property test of the scenario validator, `flexarm check` and short runs: random
//! mutations of the examples (a key dropped, a value of another type, NaN,
//! infinities, negative, zero, huge and tiny numbers, arrays of other lengths,
//! unknown keys), asserting that
//!
//! - nothing panics (the validator in-process; `check` never prints a panic);
//! - an invalid mutation is an error that names a key of the mutated file (or the
//!   key it dropped), with a line and column when that key is written;
//! - `flexarm check` agrees: exit 2 and the same message for an invalid file, exit
//!   0 for a valid one;
//! - a valid mutation builds a simulator (or is refused as not implemented with a
//!   scenario error) and its first control periods either run or fail with a
//!   typed simulation error.

use flexarm_core::sim::Simulator;
use flexarm_core::{Error, Scenario};
use proptest::prelude::*;
use proptest::sample::Index;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use toml::{Table, Value};

const EXAMPLES: [&str; 4] = ["choi1998.toml", "choi1998-printed.toml", "free-vibration.toml", "rig-loop.toml"];

fn example_table(name: &str) -> Table {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(name);
    std::fs::read_to_string(path).unwrap().parse().unwrap()
}

/// Every dotted key path in `t`: tables (inline ones included) and their values.
fn paths(t: &Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        out.push(p.clone());
        if let Value::Table(inner) = v {
            paths(inner, &p, out);
        }
    }
}

fn get<'a>(t: &'a Table, path: &str) -> Option<&'a Value> {
    let mut parts = path.split('.');
    let mut v = t.get(parts.next()?)?;
    for part in parts {
        v = v.as_table()?.get(part)?;
    }
    Some(v)
}

/// The table holding `path`'s last part, and that part.
fn parent_mut<'a>(t: &'a mut Table, path: &'a str) -> Option<(&'a mut Table, &'a str)> {
    let (head, last) = match path.rsplit_once('.') {
        Some((h, l)) => (Some(h), l),
        None => (None, path),
    };
    let mut table = t;
    if let Some(head) = head {
        for part in head.split('.') {
            table = table.get_mut(part)?.as_table_mut()?;
        }
    }
    Some((table, last))
}

/// A replacement value.
#[derive(Clone, Debug)]
enum NewValue {
    Float(f64),
    /// The old number times this factor (a plain value if the old is not a number).
    Scaled(f64),
    Int(i64),
    Str(&'static str),
    Bool,
    /// An array of this many 0.001 values.
    Array(usize),
    /// The old array with one value more (true) or less.
    Resize(bool),
    EmptyTable,
}

#[derive(Clone, Debug)]
enum Mutation {
    Drop(Index),
    Set(Index, NewValue),
    Unknown(Index),
}

fn new_value() -> impl Strategy<Value = NewValue> {
    prop_oneof![
        prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 0.0, 1e300, -1e300, 1e-300, 0.5, 3.0])
            .prop_map(NewValue::Float),
        prop::sample::select(vec![-1.0, 0.0, 1e-6, 0.1, 0.5, 2.0, 10.0, 1e6]).prop_map(NewValue::Scaled),
        prop::sample::select(vec![0i64, 1, -1, 2, 8, 21, 1 << 40, i64::MIN]).prop_map(NewValue::Int),
        prop::sample::select(vec!["", "none", "circle", "inside", "rk4", "symplectic", "implicit", "x"]).prop_map(NewValue::Str),
        Just(NewValue::Bool),
        (0usize..10).prop_map(NewValue::Array),
        any::<bool>().prop_map(NewValue::Resize),
        Just(NewValue::EmptyTable),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => any::<Index>().prop_map(Mutation::Drop),
        6 => (any::<Index>(), new_value()).prop_map(|(i, v)| Mutation::Set(i, v)),
        // Mild changes, mostly valid: these reach the simulator.
        3 => (any::<Index>(), 0.8..1.25f64).prop_map(|(i, f)| Mutation::Set(i, NewValue::Scaled(f))),
        1 => any::<Index>().prop_map(Mutation::Unknown),
    ]
}

/// Applies `m` to `t`; returns the key it dropped, if any.
fn apply(t: &mut Table, m: &Mutation) -> Option<String> {
    let mut all = Vec::new();
    paths(t, "", &mut all);
    match m {
        Mutation::Drop(i) => {
            let path = i.get(&all).clone();
            let (table, last) = parent_mut(t, &path)?;
            table.remove(last);
            Some(path)
        }
        Mutation::Set(i, v) => {
            let path = i.get(&all).clone();
            let old = get(t, &path).cloned()?;
            let new = match v {
                NewValue::Float(x) => Value::Float(*x),
                NewValue::Scaled(f) => match old {
                    Value::Float(x) => Value::Float(x * f),
                    Value::Integer(n) => Value::Integer((n as f64 * f) as i64),
                    _ => Value::Float(*f),
                },
                NewValue::Int(n) => Value::Integer(*n),
                NewValue::Str(s) => Value::String(s.to_string()),
                NewValue::Bool => Value::Boolean(true),
                NewValue::Array(n) => Value::Array(vec![Value::Float(0.001); *n]),
                NewValue::Resize(longer) => match old {
                    Value::Array(mut a) => {
                        if *longer {
                            a.push(Value::Float(0.0));
                        } else {
                            a.pop();
                        }
                        Value::Array(a)
                    }
                    _ => Value::Array(vec![]),
                },
                NewValue::EmptyTable => Value::Table(Table::new()),
            };
            let (table, last) = parent_mut(t, &path)?;
            table.insert(last.to_string(), new);
            None
        }
        Mutation::Unknown(i) => {
            let tables: Vec<&String> =
                all.iter().filter(|p| matches!(get(t, p), Some(Value::Table(_)))).collect();
            let path = i.get(&tables).to_string();
            let (table, last) = parent_mut(t, &path)?;
            table.get_mut(last)?.as_table_mut()?.insert("frobnicate".into(), Value::Float(1.0));
            None
        }
    }
}

/// A scenario file in the temporary directory, removed on drop.
struct TempFile(PathBuf);

impl TempFile {
    fn new(text: &str) -> Self {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("flexarm-prop-{}-{n}.toml", std::process::id()));
        std::fs::write(&path, text).unwrap();
        Self(path)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Control periods run of each valid mutation.
const PERIODS: usize = 3;

fn check_case(base: usize, mutations: &[Mutation]) -> Result<(), TestCaseError> {
    let mut t = example_table(EXAMPLES[base]);
    let mut dropped = Vec::new();
    for m in mutations {
        dropped.extend(apply(&mut t, m));
    }
    let text = toml::to_string(&t).unwrap();
    let file = TempFile::new(&text);
    let name = file.0.display().to_string();
    let parsed = Scenario::parse(&text, Some(name.clone()));

    // The command line says the same.
    let out = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(["check", &name])
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    prop_assert!(!stderr.contains("panicked") && !stderr.contains("internal error"), "{}", stderr);

    match parsed {
        Err(e) => {
            prop_assert_eq!(out.status.code(), Some(2), "{}", stderr);
            prop_assert_eq!(stderr.as_ref(), format!("error: {e}\n"));
            let key = e.key.clone();
            prop_assert!(key.is_some(), "serialised TOML has no syntax errors: every error names a key: {}\n{}", e, text);
            let key = key.unwrap();
            let exists = get(&t, &key).is_some();
            // A missing key was in the example, and the mutation took it out
            // (dropped it, or replaced its table).
            let removed = dropped.contains(&key)
                || (e.message.starts_with("missing key") && get(&example_table(EXAMPLES[base]), &key).is_some());
            prop_assert!(exists || removed, "error names `{}`, not in the mutation: {}\n{}", key, e, text);
            if exists {
                prop_assert!(e.line.is_some() && e.column.is_some(), "a written key has a place: {}", e);
            }
        }
        Ok(scenario) => {
            prop_assert_eq!(out.status.code(), Some(0), "{}", stderr);
            match Simulator::new(&scenario) {
                // Contact and controllers are refused until implemented.
                Err(Error::Scenario(_)) => {}
                Err(e) => prop_assert!(false, "a valid scenario's simulator failed to build: {}\n{}", e, text),
                Ok(mut sim) => {
                    let f = &scenario.file;
                    let period = if f.controller.rate_hz > 0.0 { 1.0 / f.controller.rate_hz } else { f.sim.dt() };
                    // Keep the runs short: fixed-step integrators take period / dt steps
                    // a period, adaptive ones about 10 omega_max period at these
                    // tolerances (a stiff beam of valid but absurd parameters needs
                    // millions).
                    let omega_max = sim.model().natural_frequencies().iter().copied().fold(0.0, f64::max);
                    if period / f.sim.dt() <= 1e4 && 10.0 * omega_max * period <= 1e4 {
                        for _ in 0..PERIODS {
                            match sim.step() {
                                Ok(()) => {}
                                Err(e) => {
                                    prop_assert!(e.is_simulation_failure(), "untyped failure: {}", e);
                                    prop_assert!(e.time().is_some_and(|t| t >= 0.0), "{}", e);
                                    break;
                                }
                            }
                        }
                        prop_assert!(sim.log().energy.iter().all(|h| h.is_finite()));
                    }
                }
            }
        }
    }
    Ok(())
}

proptest! {
    // A fixed seed keeps CI deterministic; PROPTEST_RNG_SEED does not override a
    // fixed one, so explore other seeds by editing it (docs/reliability.md).
    #![proptest_config(ProptestConfig {
        cases: 1000,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_f1e7),
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_examples_are_refused_by_key_or_run(
        base in 0..EXAMPLES.len(),
        mutations in prop::collection::vec(mutation(), 1..=2),
    ) {
        check_case(base, &mutations)?;
    }
}

#[test]
fn the_unmutated_examples_are_valid_and_run() {
    for base in 0..EXAMPLES.len() {
        check_case(base, &[]).unwrap();
    }
}
