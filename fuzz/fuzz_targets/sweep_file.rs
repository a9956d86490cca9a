//! Fuzz target: the sweep-file parser (`SweepFile::parse`, what `flexarm sweep`
//! reads) and the runs it lists.
//!
//! Any panic is a bug. Beyond that it asserts the contract (docs/reliability.md,
//! "Fuzzing"):
//!
//! - refused: the error names the file, a line of the text and a column inside it
//!   when it has them, and holds no control character;
//! - accepted: the counts within the limits (runs, keys, runs times keys), checked
//!   against the grid's product and `samples` recounted from the TOML; the keys
//!   distinct, the metrics distinct and known; each run holds every key once, in
//!   order, its grid values taken from the axes (run 0 the first of each, the
//!   last run the last of each, the first key slowest) and its draws finite and
//!   inside their distribution's range; `runs()` lists exactly `run(r)`; the keys
//!   checked against a real scenario (the free-vibration example) are accepted or
//!   refused naming one of them.
#![no_main]

use flexarm_core::batch::METRIC_NAMES;
use flexarm_core::sweep_file::{Distribution, SweepFile, MAX_KEYS, MAX_RUNS, MAX_VALUES};
use flexarm_core::Scenario;
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn base() -> &'static Scenario {
    static BASE: OnceLock<Scenario> = OnceLock::new();
    BASE.get_or_init(|| {
        Scenario::parse(include_str!("../../examples/free-vibration.toml"), Some("base.toml".into())).unwrap()
    })
}

fn check_error(text: &str, e: &flexarm_core::sweep_file::SweepFileError) {
    let shown = e.to_string();
    assert_eq!(e.file, "fuzz.toml", "{shown}");
    assert!(!shown.chars().any(char::is_control), "a control character in {shown:?}");
    if let Some(key) = &e.key {
        assert!(!key.is_empty(), "{shown}");
    }
    let lines: Vec<&str> = text.split('\n').collect();
    match (e.line, e.column) {
        (Some(line), Some(col)) => {
            assert!(line >= 1 && line <= lines.len(), "line {line} of {} in {shown}", lines.len());
            let width = lines[line - 1].chars().count();
            assert!(col >= 1 && col <= width + 1, "column {col} of a line of {width} in {shown}");
        }
        (None, None) => {}
        _ => panic!("a line without a column or a column without a line: {shown}"),
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let sweep = match SweepFile::parse(text, "fuzz.toml") {
        Err(e) => return check_error(text, &e),
        Ok(s) => s,
    };
    // The counts, recounted from the TOML.
    let raw: toml::Table = text.parse().expect("an accepted sweep file is TOML");
    let table = |name: &str| raw.get(name).and_then(|v| v.as_table()).cloned().unwrap_or_default();
    let (grid, sample) = (table("grid"), table("sample"));
    let points: usize = grid.values().map(|v| v.as_array().expect("an axis is an array").len()).product();
    let draws = if sample.is_empty() { 1 } else { raw["samples"].as_integer().expect("samples") as usize };
    let keys = sweep.keys();
    assert_eq!(sweep.run_count(), points * draws);
    assert_eq!(keys.len(), grid.len() + sample.len());
    assert!(sweep.run_count() >= 1 && sweep.run_count() <= MAX_RUNS);
    assert!(keys.len() <= MAX_KEYS && sweep.run_count() * keys.len() <= MAX_VALUES);
    let mut sorted = keys.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), keys.len(), "keys twice: {keys:?}");
    let mut metrics = sweep.metrics.clone();
    metrics.sort_unstable();
    metrics.dedup();
    assert_eq!(metrics.len(), sweep.metrics.len(), "a metric twice");
    assert!(sweep.metrics.iter().all(|&m| m < METRIC_NAMES.len()));
    let dists = sweep.distributions();

    // Each run: every key once, in order; grid values from their axes; draws
    // finite and in range.
    let n = sweep.run_count();
    let check_run = |r: usize| {
        let run = sweep.run(r);
        assert_eq!(run.len(), keys.len());
        for (j, ((k, v), key)) in run.iter().zip(&keys).enumerate() {
            assert_eq!(k, key);
            if j < grid.len() {
                assert!(grid[key].as_array().unwrap().iter().any(|a| bits(a) == bits(v)), "run {r}: {key} = {v}");
            } else {
                let x = v.as_float().expect("a draw is a float");
                assert!(x.is_finite(), "run {r}: {key} = {x}");
                match dists[j - grid.len()].1 {
                    Distribution::Uniform(lo, hi) => assert!(lo <= x && x <= hi, "run {r}: {key} = {x} outside [{lo}, {hi}]"),
                    // |x - mean| <= 8.58 std, twice that with the rounding of the sum.
                    Distribution::Normal(mean, std) => assert!((x - mean).abs() <= 18.0 * std, "run {r}: {key} = {x}"),
                }
            }
        }
        run
    };
    let first = check_run(0);
    let last = check_run(n - 1);
    for (j, axis) in grid.values().enumerate() {
        let axis = axis.as_array().unwrap();
        assert_eq!(bits(&first[j].1), bits(&axis[0]));
        assert_eq!(bits(&last[j].1), bits(&axis[axis.len() - 1]));
    }
    // The first key slowest: the next value of the first axis starts after
    // points / len(first axis) * draws runs.
    if let Some(axis) = grid.values().next().and_then(|a| a.as_array()).filter(|a| a.len() > 1) {
        assert_eq!(bits(&check_run(n / axis.len())[0].1), bits(&axis[1]));
    }
    // The same draw at every grid point.
    if points > 1 && !sample.is_empty() {
        let next = check_run(draws);
        assert_eq!(run_bits(&next[grid.len()..]), run_bits(&first[grid.len()..]));
    }
    if n <= 256 {
        let runs = sweep.runs();
        assert_eq!(runs.len(), n);
        for (r, run) in runs.iter().enumerate() {
            assert_eq!(run_bits(run), run_bits(&check_run(r)));
        }
    }
    // Against a real scenario.
    if keys.len() <= 16 {
        if let Err(e) = sweep.check_keys(base()) {
            check_error(text, &e);
            assert!(e.key.as_ref().is_some_and(|k| keys.contains(k)), "{e}");
        }
    }
});

/// A value as its bits (floats by `to_bits`), so that a grid value `nan` (taken:
/// its run fails as a row, as any value the scenario refuses) equals itself.
fn bits(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("f{:016x}", f.to_bits()),
        toml::Value::Array(a) => format!("[{}]", a.iter().map(bits).collect::<Vec<_>>().join(",")),
        toml::Value::Table(t) => format!("{{{}}}", t.iter().map(|(k, v)| format!("{k:?}={}", bits(v))).collect::<Vec<_>>().join(",")),
        other => other.to_string(),
    }
}

/// A run's keys and values as bits.
fn run_bits(run: &[(String, toml::Value)]) -> Vec<(String, String)> {
    run.iter().map(|(k, v)| (k.clone(), bits(v))).collect()
}
