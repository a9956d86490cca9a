//! Sweep files of `flexarm sweep` (docs/sweeps.md, section 4): the base scenario,
//! a grid of values and random draws of the keys to replace in each run, and the
//! metrics to write:
//!
//! ```toml
//! scenario = "choi1998.toml"   # the base scenario, relative to this file
//! seed = 1                     # the draws' seed (required with [sample])
//! samples = 100                # draws (required with [sample])
//! metrics = ["first_touch_s", "settling_time_s"]   # default: every metric
//!
//! [grid]                       # every combination (keys in sorted order, the first slowest)
//! "surface.radius" = [0.45, 0.5, 0.55]
//!
//! [sample]                     # random draws, { uniform = [low, high] } or { normal = [mean, std] }
//! "arm.link2.tip_mass" = { uniform = [0.01, 0.03] }
//! ```
//!
//! [`SweepFile::parse`] reads and checks the text without touching the disk or the
//! scenario; [`SweepFile::check_keys`] checks the keys against the base scenario;
//! [`SweepFile::runs`] gives each run's edits, in the order of the results. Every
//! error is a [`SweepFileError`] naming the file, the key and, where the key is
//! written, its line and column.
//!
//! **Limits.** A sweep has at most [`MAX_RUNS`] runs, [`MAX_KEYS`] keys and
//! [`MAX_VALUES`] values in all (runs times keys), checked from the counts before
//! anything is built: a grid of twenty axes of ten values is refused from its
//! product (1e20), not built. The draws are checked to stay finite (the uniform
//! width `high - low` and `|mean| + 9 std` must be finite numbers).

use crate::batch::METRIC_NAMES;
use crate::torque_file::short_code;
use crate::Scenario;
use serde::Deserialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// Most runs of one sweep (the grid's points times `samples`).
pub const MAX_RUNS: usize = 1_000_000;
/// Most keys one sweep replaces (`[grid]` and `[sample]` together).
pub const MAX_KEYS: usize = 1000;
/// Most values of one sweep in all: runs times keys (each run holds a value of
/// every key, about 100 bytes each: 1 GB at the limit).
pub const MAX_VALUES: usize = 10_000_000;

/// A problem with a sweep file: where it is and what would be valid.
///
/// Displayed as `FILE:LINE:COLUMN: key `KEY`: MESSAGE`, each part left out when
/// unknown.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepFileError {
    /// The sweep file.
    pub file: String,
    /// The dotted key at fault (`grid.surface.radius`, `samples`), if one is.
    pub key: Option<String>,
    /// 1-based line, if known.
    pub line: Option<usize>,
    /// 1-based character column, if known.
    pub column: Option<usize>,
    /// What was found and what would be valid.
    pub message: String,
}

impl fmt::Display for SweepFileError {
    /// As a scenario's errors are shown (the same parts, the same order), with
    /// the control characters of the key and the message escaped: a quoted TOML
    /// key may hold tabs or `\u001b`, which the message repeats.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let located = crate::ScenarioError {
            file: Some(self.file.clone()),
            key: self.key.as_deref().map(escape_controls),
            line: self.line,
            column: self.column,
            message: escape_controls(&self.message),
        };
        located.fmt(f)
    }
}

/// The parts of a key joined by dots, an empty part shown as `""` (a key `""` of
/// `[grid]` is `grid.""`, not `grid.`).
fn dotted(parts: &[&str]) -> String {
    parts.iter().map(|p| if p.is_empty() { "\"\"" } else { p }).collect::<Vec<_>>().join(".")
}

/// A sweep key must be a scenario's dotted key: names joined by single dots.
fn check_dotted(key: &str) -> Result<(), String> {
    if key.split('.').any(str::is_empty) {
        return Err("is not a dotted key: write the names of a scenario key joined by single dots, e.g. \
                    \"surface.radius\""
            .into());
    }
    Ok(())
}

/// `s` with its control characters escaped (`\t`, `\u{1b}`), the rest as it is.
fn escape_controls(s: &str) -> String {
    s.chars().map(|c| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() }).collect()
}

impl std::error::Error for SweepFileError {}

/// A distribution of `[sample]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distribution {
    /// Uniform on [low, high).
    Uniform(f64, f64),
    /// Normal with (mean, standard deviation).
    Normal(f64, f64),
}

/// The sweep file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    scenario: String,
    // i64, as TOML's integers are (64-bit signed): the toml crate would take a u64
    // past i64::MAX that no other TOML reader accepts (found by the sweep_file target).
    seed: Option<i64>,
    samples: Option<usize>,
    metrics: Option<Vec<String>>,
    grid: Option<toml::Table>,
    sample: Option<toml::Table>,
}

/// A checked sweep file: what [`SweepFile::parse`] accepted.
#[derive(Clone, Debug)]
pub struct SweepFile {
    /// The file's name, for errors.
    pub file: String,
    /// The base scenario's path as written (relative to the sweep file).
    pub scenario: String,
    /// The draws' seed.
    pub seed: Option<u64>,
    /// The number of draws.
    pub samples: Option<usize>,
    /// `[grid]` as written.
    pub grid: Option<toml::Table>,
    /// `[sample]` as written.
    pub sample: Option<toml::Table>,
    /// Indices into [`METRIC_NAMES`] of the metrics to write, in order, each once.
    pub metrics: Vec<usize>,
    /// The grid's axes: each key's values, in key order.
    axes: Vec<(String, Vec<toml::Value>)>,
    /// The drawn keys with their distributions and draws (`samples` each).
    draws: Vec<(String, Distribution, Vec<f64>)>,
    /// The number of grid points (1 without a grid).
    points: usize,
    /// The draws per grid point (1 without `[sample]`).
    per_point: usize,
    /// The text, to locate the errors of [`SweepFile::check_keys`].
    text: String,
}

impl SweepFile {
    /// Reads and parses the sweep file at `path` (UTF-8 text of at most
    /// [`MAX_SWEEP_BYTES`](crate::text_file::MAX_SWEEP_BYTES)).
    pub fn load(path: &Path) -> Result<Self, SweepFileError> {
        let file = path.display().to_string();
        let text = crate::text_file::read_text(path, crate::text_file::MAX_SWEEP_BYTES).map_err(|e| {
            let (line, column) = e.location().unzip();
            let message = match e {
                crate::text_file::ReadError::Io(io) => format!("cannot read the sweep file: {io}"),
                other => format!("{other}: a sweep file is a TOML text file"),
            };
            SweepFileError { file: file.clone(), key: None, line, column, message }
        })?;
        Self::parse(&text, &file)
    }

    /// Parses and checks the text of a sweep file; `file` names it in errors. Reads
    /// no file: the base scenario is checked by [`SweepFile::check_keys`].
    pub fn parse(text: &str, file: &str) -> Result<Self, SweepFileError> {
        let err = |key: &[&str], message: String| SweepFileError {
            file: file.to_string(),
            key: Some(dotted(key)),
            line: None,
            column: None,
            message,
        }
        .located(text, key);
        let raw: Raw = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| crate::scenario::locate::line_col(text, s.start)).unzip();
            // In a user's words, as a scenario's (scenario/messages.rs).
            let message = if toml::de::DeTable::parse(text).is_err() {
                crate::scenario::messages::syntax(e.message())
            } else {
                crate::scenario::messages::deserialize(e.message().trim(), None)
            };
            SweepFileError { file: file.to_string(), key: None, line, column, message }
        })?;
        let seed = match raw.seed {
            Some(s) if s < 0 => return Err(err(&["seed"], format!("must be an integer in 0..={}, found {s}", i64::MAX))),
            s => s.map(|s| s as u64),
        };

        // The grid's axes, the keys in sorted order (a TOML table's order here).
        let mut axes = Vec::new();
        // The product as a float too, for the message of one that overflows.
        let (mut points, mut points_f): (usize, f64) = (1, 1.0);
        for (key, values) in raw.grid.iter().flatten() {
            check_dotted(key).map_err(|m| err(&["grid", key], m))?;
            let values = values
                .as_array()
                .filter(|a| !a.is_empty())
                .ok_or_else(|| err(&["grid", key], "must be a non-empty array of values".into()))?;
            points = points.saturating_mul(values.len());
            points_f *= values.len() as f64;
            axes.push((key.clone(), values.clone()));
        }
        // The drawn keys.
        let mut dists = Vec::new();
        for (key, v) in raw.sample.iter().flatten() {
            check_dotted(key).map_err(|m| err(&["sample", key], m))?;
            if raw.grid.as_ref().is_some_and(|g| g.contains_key(key)) {
                return Err(err(&["sample", key], "is in [grid] too".into()));
            }
            dists.push((key.clone(), distribution(v).map_err(|(part, m)| {
                let mut at = vec!["sample", key.as_str()];
                at.extend(part);
                err(&at, m)
            })?));
        }
        let keys = axes.len() + dists.len();
        if keys == 0 {
            return Err(SweepFileError {
                file: file.to_string(),
                key: None,
                line: None,
                column: None,
                message: "nothing to sweep: give a [grid] table of arrays or a [sample] table of distributions".into(),
            });
        }
        if keys > MAX_KEYS {
            return Err(err(&[], format!("{keys} keys to sweep, more than the {MAX_KEYS} a sweep may have")).unkeyed());
        }
        let per_point = if dists.is_empty() {
            if let Some(k) = [("samples", raw.samples.is_some()), ("seed", seed.is_some())].iter().find(|k| k.1) {
                return Err(err(&[k.0], "is for [sample], which is absent".into()));
            }
            1
        } else {
            let n = raw.samples.ok_or_else(|| err(&["samples"], "is required with [sample]: the number of draws".into()))?;
            if seed.is_none() {
                return Err(err(&["seed"], "is required with [sample]: the draws' seed".into()));
            }
            if n == 0 {
                return Err(err(&["samples"], "must be at least 1".into()));
            }
            n
        };
        // The counts, before anything is built.
        let runs = points.saturating_mul(per_point);
        if runs > MAX_RUNS {
            let mut what = Vec::new();
            if !axes.is_empty() {
                what.push(format!("{} grid points", count(points_f)));
            }
            if !dists.is_empty() {
                what.push(format!("{per_point} draws"));
            }
            let message = format!(
                "{}: {} runs, more than the {MAX_RUNS} a sweep may have: split it into several sweeps",
                what.join(" times "),
                count(points_f * per_point as f64)
            );
            return Err(err(&[], message).unkeyed());
        }
        if runs * keys > MAX_VALUES {
            let message = format!(
                "{runs} runs of {keys} keys: {} values, more than the {MAX_VALUES} a sweep may hold: split it into \
                 several sweeps",
                runs * keys
            );
            return Err(err(&[], message).unkeyed());
        }
        let metrics = match &raw.metrics {
            None => (0..METRIC_NAMES.len()).collect(),
            Some(names) => {
                let mut out: Vec<usize> = Vec::with_capacity(names.len().min(METRIC_NAMES.len()));
                for m in names {
                    let Some(i) = METRIC_NAMES.iter().position(|n| n == m) else {
                        return Err(err(&["metrics"], format!(
                            "no metric {}; the metrics are {}",
                            short_code(m),
                            METRIC_NAMES.join(", ")
                        )));
                    };
                    if out.contains(&i) {
                        return Err(err(&["metrics"], format!("{} is named twice: name each metric once", short_code(m))));
                    }
                    out.push(i);
                }
                out
            }
        };
        // All draws of one key, then the next: the draws do not depend on the grid.
        let mut rng = Rng::new(seed.unwrap_or(0));
        let draws = dists
            .into_iter()
            .map(|(k, d)| {
                let column = (0..per_point).map(|_| rng.draw(d)).collect();
                (k, d, column)
            })
            .collect();
        Ok(Self {
            file: file.to_string(),
            scenario: raw.scenario,
            seed,
            samples: raw.samples,
            grid: raw.grid,
            sample: raw.sample,
            metrics,
            axes,
            draws,
            points,
            per_point,
            text: text.to_string(),
        })
    }

    /// The base scenario's path: [`SweepFile::scenario`] relative to the directory
    /// of `sweep_path`, the sweep file's own path.
    pub fn scenario_path(&self, sweep_path: &Path) -> PathBuf {
        sweep_path.parent().unwrap_or(Path::new("")).join(&self.scenario)
    }

    /// The keys replaced in every run: the grid's (sorted), then the drawn ones
    /// (sorted); each run's edits come in this order.
    pub fn keys(&self) -> Vec<String> {
        self.axes.iter().map(|a| a.0.clone()).chain(self.draws.iter().map(|d| d.0.clone())).collect()
    }

    /// The drawn keys with their distributions.
    pub fn distributions(&self) -> Vec<(String, Distribution)> {
        self.draws.iter().map(|(k, d, _)| (k.clone(), *d)).collect()
    }

    /// The number of runs: grid points times draws (at most [`MAX_RUNS`]).
    pub fn run_count(&self) -> usize {
        self.points * self.per_point
    }

    /// The edits of run `r` (< [`SweepFile::run_count`]): grid point `r / samples`
    /// (the first key slowest), draw `r % samples`, keys in [`SweepFile::keys`]
    /// order.
    pub fn run(&self, r: usize) -> Vec<(String, toml::Value)> {
        let (mut point, draw) = (r / self.per_point, r % self.per_point);
        let mut edits = Vec::with_capacity(self.axes.len() + self.draws.len());
        // Mixed radix, the last key fastest.
        let mut digits = vec![0; self.axes.len()];
        for (digit, (_, values)) in digits.iter_mut().zip(&self.axes).rev() {
            *digit = point % values.len();
            point /= values.len();
        }
        for (&digit, (key, values)) in digits.iter().zip(&self.axes) {
            edits.push((key.clone(), values[digit].clone()));
        }
        for (key, _, column) in &self.draws {
            edits.push((key.clone(), toml::Value::Float(column[draw])));
        }
        edits
    }

    /// Every run's edits, in order ([`SweepFile::run`]).
    pub fn runs(&self) -> Vec<Vec<(String, toml::Value)>> {
        (0..self.run_count()).map(|r| self.run(r)).collect()
    }

    /// Checks each key against the base scenario with the first run's value, so
    /// that a misspelt key is bad input and not a failed row per run: a key the
    /// scenario does not have, or one that cannot be set (not a dotted key, inside
    /// a value that is not a table). A value the scenario refuses is not an error
    /// here: that run is a failed row.
    pub fn check_keys(&self, base: &Scenario) -> Result<(), SweepFileError> {
        for (i, edit) in self.run(0).iter().enumerate() {
            let table = if i < self.axes.len() { "grid" } else { "sample" };
            if let Err(e) = base.replace(std::slice::from_ref(edit)) {
                let msg = e.to_string();
                let no_key = ["unknown", "is not a dotted key", "so no key can be set inside it"];
                if no_key.iter().any(|m| msg.contains(m)) {
                    return Err(SweepFileError {
                        file: self.file.clone(),
                        key: Some(edit.0.clone()),
                        line: None,
                        column: None,
                        message: format!("the scenario refuses it: {msg}"),
                    }
                    .located(&self.text, &[table, &edit.0]));
                }
            }
        }
        Ok(())
    }
}

impl SweepFileError {
    /// The error with the line and column of the value at `path` (table names,
    /// then a key; the nearest written parent when the key is not written).
    fn located(mut self, text: &str, path: &[&str]) -> Self {
        let Ok(root) = toml::de::DeTable::parse(text) else { return self };
        let mut table = root.get_ref();
        let mut best = None;
        for part in path {
            let Some((_, value)) = table.iter().find(|(k, _)| k.get_ref().as_ref() == *part) else { break };
            best = Some(value.span().start);
            match value.get_ref() {
                toml::de::DeValue::Table(t) => table = t,
                _ => break,
            }
        }
        (self.line, self.column) = best.map(|at| crate::scenario::locate::line_col(text, at)).unzip();
        self
    }

    fn unkeyed(mut self) -> Self {
        self.key = None;
        self
    }
}

/// A count for messages: the integer below 1e15, else `1e20`.
fn count(n: f64) -> String {
    if n < 1e15 {
        format!("{n}")
    } else {
        format!("{n:e}")
    }
}

/// The distribution of a `[sample]` value, or the part of the key at fault and
/// what would be valid.
fn distribution(v: &toml::Value) -> Result<Distribution, (Option<&str>, String)> {
    let expected = "give { uniform = [low, high] } or { normal = [mean, std] }";
    let t = v.as_table().ok_or((None, format!("a distribution is a table: {expected}")))?;
    if t.len() != 1 {
        return Err((None, format!("one distribution per key: {expected}")));
    }
    let (kind, args) = t.iter().next().expect("one entry");
    let kind = kind.as_str();
    let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    let pair = args
        .as_array()
        .filter(|a| a.len() == 2)
        .and_then(|a| Some([number(&a[0])?, number(&a[1])?]))
        .filter(|p| p[0].is_finite() && p[1].is_finite());
    let [a, b] = match (kind, pair) {
        ("uniform" | "normal", None) => return Err((Some(kind), "must be two finite numbers".into())),
        ("uniform" | "normal", Some(p)) => p,
        (other, _) => {
            return Err((None, format!("unknown distribution {}: {expected}", short_code(other))))
        }
    };
    match kind {
        // Both finite (checked above).
        "uniform" if a > b => Err((Some(kind), "needs low <= high".into())),
        "uniform" if !(b - a).is_finite() => {
            Err((Some(kind), format!("high - low = {} overflows: the draws would not be finite", b - a)))
        }
        "uniform" => Ok(Distribution::Uniform(a, b)),
        _ if b < 0.0 => Err((Some(kind), "needs std >= 0".into())),
        // Box-Muller's factor sqrt(-2 ln u) is at most 8.58 (u >= 2^-53).
        _ if !(a.abs() + 9.0 * b).is_finite() => {
            Err((Some(kind), "|mean| + 9 std overflows: the draws would not be finite".into()))
        }
        _ => Ok(Distribution::Normal(a, b)),
    }
}

/// xoshiro256** seeded by SplitMix64 (Blackman and Vigna): the draws of
/// `[sample]`, reproducible from `seed` on every machine. (Not numpy's stream:
/// the Python API's `flexarm.sample` draws other numbers from the same seed.)
struct Rng([u64; 4]);

impl Rng {
    fn new(seed: u64) -> Self {
        let mut x = seed;
        let mut split = || {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Self([split(), split(), split(), split()])
    }

    fn next_u64(&mut self) -> u64 {
        let s = &mut self.0;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform on [0, 1), 53 bits.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    fn draw(&mut self, d: Distribution) -> f64 {
        match d {
            Distribution::Uniform(lo, hi) => lo + (hi - lo) * self.unit(),
            // Box-Muller, one of the pair.
            Distribution::Normal(mean, std) => {
                let u1 = 1.0 - self.unit();
                let u2 = self.unit();
                mean + std * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by the fuzzer (docs/reliability.md, "Fuzzing"): a quoted key holding
    /// tabs was repeated raw in the error of `check_keys` (the scenario's message
    /// names it twice), writing control characters to the terminal.
    #[test]
    fn fuzz_control_characters_and_empty_keys_are_shown_plainly_in_errors() {
        let text = "scenario = \"s.toml\"\n[grid]\n\"impact\tpeak\\u001b[2J\" = [0.5]\n";
        let sweep = SweepFile::parse(text, "fuzz.toml").unwrap();
        let base = Scenario::parse(include_str!("../../../examples/free-vibration.toml"), Some("base.toml".into())).unwrap();
        let shown = sweep.check_keys(&base).unwrap_err().to_string();
        assert!(shown.starts_with("fuzz.toml:3:26: key `impact\\tpeak\\u{1b}[2J`: the scenario refuses it"), "{shown}");
        assert!(!shown.chars().any(char::is_control), "{shown:?}");
        // Found by the fuzzer too: an empty key was named `` (nothing between
        // the backticks); keys that are no dotted keys are refused where written.
        let e = SweepFile::parse("scenario = \"s\"\n[grid]\n\"\" = [1]\n", "f.toml").unwrap_err();
        assert_eq!(e.to_string(), "f.toml:3:6: key `grid.\"\"`: is not a dotted key: write the names of a scenario key joined by single dots, e.g. \"surface.radius\"");
        for bad in ["a..b", ".a", "a."] {
            let text = format!("scenario = \"s\"\nseed = 1\nsamples = 1\n[sample]\n\"{bad}\" = {{ uniform = [0, 1] }}\n");
            let e = SweepFile::parse(&text, "f.toml").unwrap_err();
            assert_eq!(e.key.as_deref(), Some(format!("sample.{bad}").as_str()), "{e}");
        }
        // Every other error naming such a key, too.
        let shown = SweepFile::parse("scenario = \"s\"\n[grid]\n\"\t\" = 1\n", "f.toml").unwrap_err().to_string();
        assert_eq!(shown, "f.toml:3:7: key `grid.\\t`: must be a non-empty array of values");
    }

    /// Found by the fuzzer (docs/reliability.md, "Fuzzing"): a seed past
    /// i64::MAX was accepted, though TOML's integers are 64-bit signed and no
    /// other TOML reader takes it. Refused where it is written, with the range;
    /// so is a negative seed; the largest seed TOML can write is taken.
    #[test]
    fn fuzz_a_seed_outside_tomls_integers_is_refused_with_its_range() {
        let file = |seed: &str| {
            format!("scenario = \"s\"\nseed = {seed}\nsamples = 2\n[sample]\n\"arm.link2.tip_mass\" = {{ uniform = [0.01, 0.03] }}\n")
        };
        let e = SweepFile::parse(&file("18446744073709551615"), "f.toml").unwrap_err();
        assert_eq!((e.line, e.column), (Some(2), Some(8)), "{e}");
        assert!(e.to_string().contains("9223372036854775807"), "{e}");
        let e = SweepFile::parse(&file("-1"), "f.toml").unwrap_err();
        assert_eq!(e.to_string(), "f.toml:2:8: key `seed`: must be an integer in 0..=9223372036854775807, found -1");
        let top = SweepFile::parse(&file("9223372036854775807"), "f.toml").unwrap();
        assert_eq!(top.seed, Some(i64::MAX as u64));
        assert_eq!(top.runs().len(), 2);
    }

    #[test]
    fn the_draws_have_the_moments_of_their_distributions() {
        let mut rng = Rng::new(42);
        let n = 200_000;
        let u: Vec<f64> = (0..n).map(|_| rng.draw(Distribution::Uniform(2.0, 4.0))).collect();
        let g: Vec<f64> = (0..n).map(|_| rng.draw(Distribution::Normal(1.0, 0.5))).collect();
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        let var = |x: &[f64]| {
            let m = mean(x);
            x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64
        };
        // Standard errors: uniform mean 3, var 1/3; normal mean 1, var 0.25.
        assert!((mean(&u) - 3.0).abs() < 5.0 * (1.0f64 / 3.0 / n as f64).sqrt());
        assert!((var(&u) - 1.0 / 3.0).abs() < 0.01);
        assert!(u.iter().all(|x| (2.0..4.0).contains(x)));
        assert!((mean(&g) - 1.0).abs() < 5.0 * 0.5 / (n as f64).sqrt());
        assert!((var(&g) - 0.25).abs() < 0.01);
        // Reproducible from the seed.
        let mut again = Rng::new(42);
        assert_eq!(again.draw(Distribution::Uniform(2.0, 4.0)), u[0]);
    }
}
