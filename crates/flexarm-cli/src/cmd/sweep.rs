//! `flexarm sweep SWEEP.toml [-o results.csv|results.parquet] [--force] [-j N]`:
//! many runs of one scenario, the keys of a grid or of random draws replaced in
//! each, measured with the metrics of `flexarm.sweep` ([`flexarm_core::batch`]) on
//! a pool of local threads, written as CSV or Parquet (one row per run in input
//! order; the Parquet file has the columns and `flexarm.*` metadata of the Python
//! API's, so `flexarm.read_sweep` reads it), with a progress line on stderr when it
//! is a terminal (docs/sweeps.md, "The command line").
//!
//! The sweep file:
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
//! With both tables, each grid point runs with each draw. A run that fails is a
//! row (`ok = false` and its `error`); the command still exits 0. Bad input (an
//! unreadable or malformed sweep file, a key the scenario does not have, an
//! unknown metric, an existing output without `--force`, an output that is
//! neither `.csv` nor `.parquet`) exits 2 before any run.

use crate::error::CliError;
use crate::output;
use crate::cmd::sweep_parquet::{self, Values};
use flexarm_core::batch::{run_batch, MetricValue, RunOutput, METRIC_NAMES};
use flexarm_core::Scenario;
use serde::Deserialize;
use std::io::{self, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Arguments of `flexarm sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Sweep file (TOML): the base scenario and the grid or the distributions.
    pub sweep: PathBuf,
    /// Results, `.csv` or `.parquet` [default: `<sweep file stem>.csv` in the current directory].
    #[arg(short = 'o', long = "output", value_name = "FILE.csv|FILE.parquet")]
    pub output: Option<PathBuf>,
    /// Overwrite the results if the file exists.
    #[arg(long)]
    pub force: bool,
    /// Runs at once [default: the machine's available parallelism].
    #[arg(short = 'j', long = "jobs", value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
}

/// The sweep file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    scenario: String,
    seed: Option<u64>,
    samples: Option<usize>,
    metrics: Option<Vec<String>>,
    grid: Option<toml::Table>,
    sample: Option<toml::Table>,
}

/// A distribution of `[sample]`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Distribution {
    Uniform(f64, f64),
    Normal(f64, f64),
}

/// The sweep, checked: the base scenario, the runs' edits and the metrics.
struct Sweep {
    base: Scenario,
    /// The sweep file's `seed`, and its grid, draws and count as JSON (the Parquet
    /// file's `flexarm.seed` and `flexarm.params`).
    seed: Option<u64>,
    spec: serde_json::Value,
    keys: Vec<String>,
    runs: Vec<Vec<(String, toml::Value)>>,
    metrics: Vec<usize>,
}

/// `file: key `k`: message` (the sweep file and the key at fault).
fn bad(file: &Path, key: &str, message: impl std::fmt::Display) -> CliError {
    CliError::Input(format!("{}: key `{key}`: {message}", file.display()))
}

/// A number of a TOML value (integers too).
fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn distribution(file: &Path, key: &str, v: &toml::Value) -> Result<Distribution, CliError> {
    let expected = "give { uniform = [low, high] } or { normal = [mean, std] }";
    let t = v
        .as_table()
        .ok_or_else(|| bad(file, key, format!("a distribution is a table: {expected}")))?;
    if t.len() != 1 {
        return Err(bad(
            file,
            key,
            format!("one distribution per key: {expected}"),
        ));
    }
    let (kind, args) = t.iter().next().expect("one entry");
    let pair = args
        .as_array()
        .filter(|a| a.len() == 2)
        .and_then(|a| Some([number(&a[0])?, number(&a[1])?]))
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .ok_or_else(|| bad(file, &format!("{key}.{kind}"), "must be two finite numbers"))?;
    match kind.as_str() {
        "uniform" if pair[0] <= pair[1] => Ok(Distribution::Uniform(pair[0], pair[1])),
        "uniform" => Err(bad(file, &format!("{key}.uniform"), "needs low <= high")),
        "normal" if pair[1] >= 0.0 => Ok(Distribution::Normal(pair[0], pair[1])),
        "normal" => Err(bad(file, &format!("{key}.normal"), "needs std >= 0")),
        other => Err(bad(
            file,
            key,
            format!("unknown distribution `{other}`: {expected}"),
        )),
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

impl Sweep {
    fn load(path: &Path) -> Result<Self, CliError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            CliError::Input(format!(
                "{}: cannot read the sweep file: {e}",
                path.display()
            ))
        })?;
        let file: SweepFile = toml::from_str(&text).map_err(|e| {
            CliError::Input(format!("{}: {}", path.display(), e.to_string().trim_end()))
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let base = Scenario::load(&dir.join(&file.scenario))?;

        // The grid: every combination, the keys in sorted order (a TOML table's
        // order here), the first slowest.
        let mut keys = Vec::new();
        let mut points: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
        for (key, values) in file.grid.iter().flatten() {
            let values = values.as_array().filter(|a| !a.is_empty()).ok_or_else(|| {
                bad(
                    path,
                    &format!("grid.{key}"),
                    "must be a non-empty array of values",
                )
            })?;
            points = points
                .iter()
                .flat_map(|p| {
                    values
                        .iter()
                        .map(move |v| [p.clone(), vec![(key.clone(), v.clone())]].concat())
                })
                .collect();
            keys.push(key.clone());
        }
        // The draws.
        let mut dists = Vec::new();
        for (key, v) in file.sample.iter().flatten() {
            if keys.contains(key) {
                return Err(bad(path, &format!("sample.{key}"), "is in [grid] too"));
            }
            dists.push((
                key.clone(),
                distribution(path, &format!("sample.{key}"), v)?,
            ));
            keys.push(key.clone());
        }
        if keys.is_empty() {
            return Err(CliError::Input(format!(
                "{}: nothing to sweep: give a [grid] table of arrays or a [sample] table of distributions",
                path.display()
            )));
        }
        let runs = if dists.is_empty() {
            if file.samples.is_some() || file.seed.is_some() {
                return Err(bad(
                    path,
                    if file.samples.is_some() {
                        "samples"
                    } else {
                        "seed"
                    },
                    "is for [sample], which is absent",
                ));
            }
            points
        } else {
            let n = file.samples.ok_or_else(|| {
                bad(
                    path,
                    "samples",
                    "is required with [sample]: the number of draws",
                )
            })?;
            let seed = file
                .seed
                .ok_or_else(|| bad(path, "seed", "is required with [sample]: the draws' seed"))?;
            if n == 0 {
                return Err(bad(path, "samples", "must be at least 1"));
            }
            let mut rng = Rng::new(seed);
            // All draws of one key, then the next: the draws do not depend on the grid.
            let columns: Vec<Vec<f64>> = dists
                .iter()
                .map(|(_, d)| (0..n).map(|_| rng.draw(*d)).collect())
                .collect();
            let mut runs = Vec::with_capacity(points.len() * n);
            for p in &points {
                for i in 0..n {
                    let mut r = p.clone();
                    r.extend(
                        dists
                            .iter()
                            .zip(&columns)
                            .map(|((k, _), c)| (k.clone(), toml::Value::Float(c[i]))),
                    );
                    runs.push(r);
                }
            }
            runs
        };
        // Each key must be one of the scenario's: checked with a first value now,
        // so that a misspelt key is bad input and not a failed row per run.
        for key in &keys {
            let first = runs[0]
                .iter()
                .find(|(k, _)| k == key)
                .expect("every run has every key");
            if let Err(e) = base.replace(std::slice::from_ref(first)) {
                let msg = e.to_string();
                if msg.contains("unknown") {
                    return Err(bad(path, key, format!("the scenario refuses it: {msg}")));
                }
            }
        }
        let metrics = match &file.metrics {
            None => (0..METRIC_NAMES.len()).collect(),
            Some(names) => names
                .iter()
                .map(|m| {
                    METRIC_NAMES.iter().position(|n| n == m).ok_or_else(|| {
                        bad(
                            path,
                            "metrics",
                            format!(
                                "no metric `{m}`; the metrics are {}",
                                METRIC_NAMES.join(", ")
                            ),
                        )
                    })
                })
                .collect::<Result<_, _>>()?,
        };
        let spec = serde_json::json!({
            "kind": "cli",
            "file": path.display().to_string(),
            "grid": file.grid,
            "sample": file.sample,
            "samples": file.samples,
            "seed": file.seed,
        });
        Ok(Self {
            base,
            seed: file.seed,
            spec,
            keys,
            runs,
            metrics,
        })
    }
}

/// A CSV cell (RFC 4180 quoting when needed).
fn cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A TOML value as a CSV cell: numbers in their shortest round-trip form, strings
/// bare, arrays and tables as TOML.
fn value_cell(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => format!("{x:?}"),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::String(s) => cell(s),
        toml::Value::Boolean(b) => b.to_string(),
        other => cell(&other.to_string()),
    }
}

fn metric_cell(v: MetricValue) -> String {
    match v {
        MetricValue::Float(x) => format!("{x:?}"),
        MetricValue::Int(n) => n.to_string(),
        MetricValue::Missing => String::new(),
    }
}

/// The CSV text: header, then one row per run.
fn csv(sweep: &Sweep, outs: &[RunOutput]) -> String {
    let mut s = String::new();
    let mut header = vec!["run".to_string()];
    header.extend(sweep.keys.iter().map(|k| cell(k)));
    header.extend(["ok", "error", "wall_time_s"].map(String::from));
    header.extend(sweep.metrics.iter().map(|&i| METRIC_NAMES[i].to_string()));
    s.push_str(&header.join(","));
    s.push('\n');
    for (i, (run, out)) in sweep.runs.iter().zip(outs).enumerate() {
        let mut row = vec![i.to_string()];
        for k in &sweep.keys {
            row.push(
                run.iter()
                    .find(|(key, _)| key == k)
                    .map_or_else(String::new, |(_, v)| value_cell(v)),
            );
        }
        row.push(out.ok().to_string());
        row.push(out.error.as_deref().map_or_else(String::new, cell));
        row.push(format!("{:?}", out.wall_time_s));
        let values = out.metrics.values();
        row.extend(sweep.metrics.iter().map(|&m| metric_cell(values[m])));
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// A parameter's column: integers, numbers, booleans or strings when all its
/// values are of that kind (integers and floats mixed: numbers), else each value's
/// TOML text.
fn param_column(sweep: &Sweep, key: &str) -> Values {
    let vals: Vec<Option<&toml::Value>> =
        sweep.runs.iter().map(|run| run.iter().find(|(k, _)| k == key).map(|(_, v)| v)).collect();
    let all = |f: fn(&toml::Value) -> bool| vals.iter().flatten().all(|v| f(v));
    if all(toml::Value::is_integer) {
        Values::Int(vals.iter().map(|v| v.and_then(toml::Value::as_integer)).collect())
    } else if all(|v| v.is_float() || v.is_integer()) {
        Values::Float(vals.iter().map(|v| v.and_then(number)).collect())
    } else if all(toml::Value::is_bool) {
        Values::Bool(vals.iter().map(|v| v.and_then(toml::Value::as_bool)).collect())
    } else if all(toml::Value::is_str) {
        Values::Text(vals.iter().map(|v| v.and_then(toml::Value::as_str).map(String::from)).collect())
    } else {
        Values::Text(vals.iter().map(|v| v.map(toml::Value::to_string)).collect())
    }
}

/// The results table's columns, in the CSV's order: `run`, the parameters, `ok`,
/// `error`, `wall_time_s`, the metrics (counts as integers; a metric a run does
/// not define is null).
fn columns(sweep: &Sweep, outs: &[RunOutput]) -> Vec<(String, Values)> {
    let mut cols = vec![("run".to_string(), Values::Int((0..outs.len() as i64).map(Some).collect()))];
    cols.extend(sweep.keys.iter().map(|k| (k.clone(), param_column(sweep, k))));
    cols.push(("ok".into(), Values::Bool(outs.iter().map(|o| Some(o.ok())).collect())));
    cols.push(("error".into(), Values::Text(outs.iter().map(|o| o.error.clone()).collect())));
    cols.push(("wall_time_s".into(), Values::Float(outs.iter().map(|o| Some(o.wall_time_s)).collect())));
    let values: Vec<_> = outs.iter().map(|o| o.metrics.values()).collect();
    for &m in &sweep.metrics {
        let column: Vec<MetricValue> = values.iter().map(|v| v[m]).collect();
        let int = column.iter().any(|v| matches!(v, MetricValue::Int(_)));
        let col = if int {
            Values::Int(column.iter().map(|v| if let MetricValue::Int(n) = v { i64::try_from(*n).ok() } else { None }).collect())
        } else {
            Values::Float(column.iter().map(|v| if let MetricValue::Float(x) = v { Some(*x) } else { None }).collect())
        };
        cols.push((METRIC_NAMES[m].to_string(), col));
    }
    cols
}

/// The Parquet file's `flexarm.*` metadata, as the Python API writes it.
fn metadata(sweep: &Sweep) -> Vec<(&'static str, String)> {
    let metrics: Vec<&str> = sweep.metrics.iter().map(|&m| METRIC_NAMES[m]).collect();
    vec![
        ("flexarm.scenario", sweep.base.text.clone()),
        ("flexarm.params", sweep.spec.to_string()),
        ("flexarm.param_keys", serde_json::json!(sweep.keys).to_string()),
        ("flexarm.metrics", serde_json::json!(metrics).to_string()),
        ("flexarm.seed", serde_json::json!(sweep.seed).to_string()),
        ("flexarm.version", env!("CARGO_PKG_VERSION").to_string()),
    ]
}

/// The output path of `args`, checked.
fn output_path(args: &Args) -> Result<PathBuf, CliError> {
    let path = match &args.output {
        Some(p) => p.clone(),
        None => {
            let stem = args
                .sweep
                .file_stem()
                .map_or_else(|| "sweep".into(), |s| s.to_string_lossy().into_owned());
            PathBuf::from(format!("{stem}.csv"))
        }
    };
    if !matches!(path.extension().and_then(|e| e.to_str()), Some("csv" | "parquet")) {
        return Err(CliError::Input(format!(
            "{}: the results are a .csv or a .parquet file: give -o FILE.csv or -o FILE.parquet",
            path.display()
        )));
    }
    if path.exists() && !args.force {
        return Err(CliError::Input(format!(
            "{}: exists already; pass --force to overwrite it, or choose another with -o",
            path.display()
        )));
    }
    Ok(path)
}

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let started = Instant::now();
    let sweep = Sweep::load(&args.sweep)?;
    let path = output_path(args)?;
    let threads = args.jobs.map_or(0, |j| j as usize);
    let total = sweep.runs.len();
    let done = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let progress = Mutex::new(Progress::new(total));
    let outs = run_batch(&sweep.base, &sweep.runs, threads, false, &|_, out| {
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        let f =
            failed.fetch_add(usize::from(!out.ok()), Ordering::Relaxed) + usize::from(!out.ok());
        if let Ok(mut p) = progress.lock() {
            p.update(d, f);
        }
    });
    if let Ok(mut p) = progress.lock() {
        p.clear();
    }
    // Written to `<path>.partial`, then renamed: a results file on disk is whole.
    let mut partial = path.clone().into_os_string();
    partial.push(".partial");
    let partial = PathBuf::from(partial);
    let written = if path.extension().is_some_and(|e| e == "parquet") {
        sweep_parquet::write(&partial, &columns(&sweep, &outs), &metadata(&sweep)).map_err(io::Error::other)
    } else {
        std::fs::write(&partial, csv(&sweep, &outs))
    };
    written.and_then(|()| std::fs::rename(&partial, &path)).map_err(|e| {
        let _ = std::fs::remove_file(&partial);
        CliError::Output(io::Error::other(format!("{}: {e}", path.display())))
    })?;
    let n_failed = outs.iter().filter(|o| !o.ok()).count();
    let wall = started.elapsed().as_secs_f64();
    output::print(&format!(
        "{total} runs of {} ({} ok, {n_failed} failed) in {} s, {} runs/s; results in {}\n",
        sweep.base.file.name,
        total - n_failed,
        output::num(wall, 3),
        output::num(total as f64 / wall.max(1e-9), 3),
        path.display()
    ))?;
    Ok(())
}

/// `[#####     ] 40/100 runs, 2 failed` on stderr, drawn only when it is a terminal.
struct Progress {
    enabled: bool,
    total: usize,
    last: Option<Instant>,
    width: usize,
}

impl Progress {
    fn new(total: usize) -> Self {
        Self {
            enabled: io::stderr().is_terminal(),
            total,
            last: None,
            width: 0,
        }
    }

    fn update(&mut self, done: usize, failed: usize) {
        if !self.enabled
            || self
                .last
                .is_some_and(|l| l.elapsed() < Duration::from_millis(100))
                && done < self.total
        {
            return;
        }
        self.last = Some(Instant::now());
        let bar = 30;
        let filled = (bar * done).checked_div(self.total).unwrap_or(bar);
        let line = format!(
            "[{}{}] {done}/{} runs, {failed} failed",
            "#".repeat(filled),
            " ".repeat(bar - filled),
            self.total
        );
        self.width = self.width.max(line.len());
        let _ = write!(io::stderr(), "\r{line}");
    }

    fn clear(&mut self) {
        if self.enabled && self.last.is_some() {
            let _ = write!(io::stderr(), "\r{}\r", " ".repeat(self.width));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_draws_have_the_moments_of_their_distributions() {
        let mut rng = Rng::new(42);
        let n = 200_000;
        let u: Vec<f64> = (0..n)
            .map(|_| rng.draw(Distribution::Uniform(2.0, 4.0)))
            .collect();
        let g: Vec<f64> = (0..n)
            .map(|_| rng.draw(Distribution::Normal(1.0, 0.5)))
            .collect();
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
