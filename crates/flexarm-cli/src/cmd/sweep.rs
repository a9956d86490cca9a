//! `flexarm sweep SWEEP.toml [-o results.csv|results.parquet] [--force] [-j N]`:
//! many runs of one scenario, the keys of a grid or of random draws replaced in
//! each, measured with the metrics of `flexarm.sweep` ([`flexarm_core::batch`]) on
//! a pool of local threads, written as CSV or Parquet (one row per run in input
//! order; the Parquet file has the columns and `flexarm.*` metadata of the Python
//! API's, so `flexarm.read_sweep` reads it), with a progress line on stderr when it
//! is a terminal (docs/sweeps.md, "The command line").
//!
//! The sweep file (its format, checks and limits) is read by
//! [`flexarm_core::sweep_file`]; this command runs it and writes the results.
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
use flexarm_core::sweep_file::{SweepFile, SweepFileError};
use flexarm_core::Scenario;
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

/// The sweep, checked: the base scenario, the runs' edits and the metrics.
struct Sweep {
    base: Scenario,
    /// The sweep file's `seed`, and its grid, draws and count as JSON (the Parquet
    /// file's `flexarm.seed` and `flexarm.params`).
    seed: Option<u64>,
    spec: serde_json::Value,
    keys: Vec<String>,
    /// Each run's edits, one per key in `keys` order.
    runs: Vec<Vec<(String, toml::Value)>>,
    metrics: Vec<usize>,
}

impl Sweep {
    /// Reads and checks the sweep file ([`SweepFile`]: its limits, its keys against
    /// the base scenario), then lists the runs.
    fn load(path: &Path) -> Result<Self, CliError> {
        let input = |e: SweepFileError| CliError::Input(e.to_string());
        let file = SweepFile::load(path).map_err(input)?;
        let base = Scenario::load(file.scenario_path(path))?;
        file.check_keys(&base).map_err(input)?;
        let spec = serde_json::json!({
            "kind": "cli",
            "file": path.display().to_string(),
            "grid": file.grid,
            "sample": file.sample,
            "samples": file.samples,
            "seed": file.seed,
        });
        Ok(Self { base, seed: file.seed, spec, keys: file.keys(), runs: file.runs(), metrics: file.metrics })
    }
}

/// A number of a TOML value (integers too).
fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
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
        MetricValue::Bool(b) => b.to_string(),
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
        // Each run holds one value per key, in `keys` order.
        row.extend(run.iter().map(|(_, v)| value_cell(v)));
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
fn param_column(sweep: &Sweep, j: usize) -> Values {
    let vals: Vec<Option<&toml::Value>> = sweep.runs.iter().map(|run| run.get(j).map(|(_, v)| v)).collect();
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
    cols.extend(sweep.keys.iter().enumerate().map(|(j, k)| (k.clone(), param_column(sweep, j))));
    cols.push(("ok".into(), Values::Bool(outs.iter().map(|o| Some(o.ok())).collect())));
    cols.push(("error".into(), Values::Text(outs.iter().map(|o| o.error.clone()).collect())));
    cols.push(("wall_time_s".into(), Values::Float(outs.iter().map(|o| Some(o.wall_time_s)).collect())));
    let values: Vec<_> = outs.iter().map(|o| o.metrics.values()).collect();
    for &m in &sweep.metrics {
        let column: Vec<MetricValue> = values.iter().map(|v| v[m]).collect();
        let int = column.iter().any(|v| matches!(v, MetricValue::Int(_)));
        let flag = column.iter().any(|v| matches!(v, MetricValue::Bool(_)));
        let col = if flag {
            Values::Bool(column.iter().map(|v| if let MetricValue::Bool(b) = v { Some(*b) } else { None }).collect())
        } else if int {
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
    // A finished run past sim.deflection_warn is not a success: its figures are
    // those of a model outside its validity.
    let n_beyond = outs.iter().filter(|o| o.ok() && o.metrics.metrics.beyond_linear_range == Some(true)).count();
    let beyond = if n_beyond > 0 { format!("{n_beyond} beyond the linear range, ") } else { String::new() };
    let wall = started.elapsed().as_secs_f64();
    output::print(&format!(
        "{total} runs of {} ({} ok, {beyond}{n_failed} failed) in {} s, {} runs/s; results in {}\n",
        sweep.base.file.name,
        total - n_failed - n_beyond,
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
