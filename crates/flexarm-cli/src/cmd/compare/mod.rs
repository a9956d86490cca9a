//! `flexarm compare SCENARIO --controllers a,b,c [-o DIR] [--json] [--force] [-j N]`:
//! runs one scenario once per controller kind, in parallel, and compares them
//! (docs/comparison.md).
//!
//! Each run is the scenario with `controller.kind` replaced
//! ([`Scenario::replace`]), simulated in-process by its own [`Simulator`] on a pool
//! of `-j` threads (default: the machine's cores), each thread running whole runs.
//! It writes `DIR/<controller>.mcap` (via `.partial` and a rename, like `run`), then
//! `DIR/comparison.csv`, `DIR/comparison.json` and the overlay figures, and prints
//! the table (or, with `--json`, the content of `comparison.json`).
//!
//! A run that fails (diverges, or its scenario refuses the kind) is a row whose
//! status says why; the comparison still completes and exits with status 0. Bad
//! input (an unknown, repeated or external controller, an empty list, an unreadable
//! scenario, an output directory that is a file, existing outputs without
//! `--force`) exits with status 2 before anything is written.

mod figures;

use crate::error::CliError;
use crate::cmd::run::EncodingArg;
use crate::output::{self, sig, Table};
use flexarm_core::control::ControllerKind;
use flexarm_core::sim::{ContactMode, Log, RunStats, Simulator};
use flexarm_core::names::Named;
use flexarm_core::Scenario;
use flexarm_core::metrics::{ContactTrace, Metrics, Task, IMPACT_WINDOW_S, SETTLING_BAND, STEADY_WINDOW_S};
use flexarm_log::{Encoding, LogWriter};
use serde_json::{json, Map, Value};
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Arguments of `flexarm compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML); its `controller.kind` is replaced by each controller.
    pub scenario: PathBuf,
    /// The controller kinds to compare, comma-separated, in the order of the rows
    /// (any `controller.kind` but "external", e.g. hamiltonian,none).
    #[arg(long, value_name = "A,B,...")]
    pub controllers: String,
    /// Directory for the outputs, created if missing [default: `<scenario
    /// name>-compare/` in the current directory].
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Print the content of comparison.json on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Overwrite the comparison's files if they exist.
    #[arg(long)]
    pub force: bool,
    /// Runs at once [default: the machine's available parallelism].
    #[arg(short = 'j', long = "jobs", value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// Encoding of the logs' messages, as `flexarm run --encoding`.
    #[arg(long, value_enum, default_value_t = EncodingArg::Protobuf)]
    pub encoding: EncodingArg,
}

/// The comparison's own files in DIR (beside one `<controller>.mcap` per row).
const CSV_FILE: &str = "comparison.csv";
const JSON_FILE: &str = "comparison.json";

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let started = Instant::now();
    // Input first: nothing is written before it is all accepted.
    let names = parse_controllers(&args.controllers)?;
    let scenario = Scenario::load(&args.scenario)?;
    // The comparison keeps every run's whole log in memory (its metrics need them).
    scenario.check_log_fits_in_memory()?;
    let source = scenario.path.clone().unwrap_or_else(|| scenario.file.name.clone());
    let dir = args.output.clone().unwrap_or_else(|| default_dir(&scenario));
    let outputs = output_files(&dir, &names);
    check_outputs(&dir, &outputs, args.force)?;
    let task = task_of(&scenario);
    let force_desired = set_force(&scenario);
    std::fs::create_dir_all(&dir)
        .map_err(|e| CliError::Input(format!("{}: cannot create the output directory: {e}", dir.display())))?;

    // The runs, on a pool of threads each taking the next run.
    let jobs = args
        .jobs
        .map(|j| j as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .min(names.len())
        .max(1);
    let runs_started = Instant::now();
    let outcomes = run_all(&scenario, &names, &dir, jobs, args.encoding.into());
    let runs_wall = runs_started.elapsed();

    // The rows, the files, the figures.
    let rows: Vec<Row> = outcomes.iter().map(|o| Row::of(o, &task)).collect();
    for row in rows.iter().filter(|r| r.error.is_some()) {
        output::note(&format!("{}: {}", row.controller, row.status()));
    }
    let csv = render_csv(&rows);
    let doc = comparison_json(&source, &scenario, &task, force_desired, &rows, jobs, runs_wall, started.elapsed());
    let json_text = serde_json::to_string_pretty(&doc).map_err(|e| CliError::Output(io::Error::other(e)))? + "\n";
    write_atomically(&dir.join(CSV_FILE), csv.as_bytes())?;
    write_atomically(&dir.join(JSON_FILE), json_text.as_bytes())?;
    let curves: Vec<figures::Run> = outcomes
        .iter()
        .map(|o| figures::Run { name: &o.name, log: &o.log, ok: o.failure.is_none(),
            tracking_error: tracking_error_of(&o.log, &task),
            first_touch: o.stats.and_then(|s| s.first_touch),
        })
        .collect();
    let written = figures::write_all(&curves, &dir, &set_force_lines(&rows), task.surface.is_some())?;
    let write_failures: Vec<&str> = outcomes.iter().filter_map(|o| o.write_error.as_deref()).collect();

    if args.json {
        output::print(&json_text)?;
    } else {
        output::print(&render_text(&source, &dir, force_desired, &rows, &written, jobs, runs_wall))?;
    }
    match write_failures.first() {
        None => Ok(()),
        Some(e) => Err(CliError::Output(io::Error::other(e.to_string()))),
    }
}

/// The controller list: names of `controller.kind` ([`ControllerKind`]) but
/// "external", each once, at least one.
fn parse_controllers(list: &str) -> Result<Vec<String>, CliError> {
    let valid: Vec<&str> =
        ControllerKind::ALL.iter().filter(|k| **k != ControllerKind::External).map(|k| k.name()).collect();
    let valid_list = valid.iter().map(|k| format!("\"{k}\"")).collect::<Vec<_>>().join(", ");
    let names: Vec<String> = list.split(',').map(|s| s.trim().to_string()).collect();
    if names.iter().all(|n| n.is_empty()) {
        return Err(CliError::Input(format!("--controllers: the list is empty; name one or more of {valid_list}, comma-separated")));
    }
    let mut seen: Vec<String> = Vec::new();
    for name in &names {
        if name.is_empty() {
            return Err(CliError::Input(format!("--controllers {list:?}: an empty name between commas; valid names: {valid_list}")));
        }
        match ControllerKind::from_name(name) {
            None => {
                return Err(CliError::Input(format!("--controllers: unknown controller \"{name}\"; valid names: {valid_list}")))
            }
            Some(ControllerKind::External) => {
                return Err(CliError::Input(
                    "--controllers: \"external\" takes its torques from the caller (flexarm run --torques), which a \
                     comparison cannot give; compare the laws that compute their own torques: "
                        .to_string()
                        + &valid_list,
                ))
            }
            Some(_) => {}
        }
        if seen.contains(name) {
            return Err(CliError::Input(format!("--controllers: \"{name}\" is named twice; name each controller once")));
        }
        seen.push(name.clone());
    }
    Ok(seen)
}

/// `<scenario name>-compare`, the name made a file name.
fn default_dir(scenario: &Scenario) -> PathBuf {
    let name: String =
        scenario.file.name.chars().map(|c| if std::path::is_separator(c) || c == '\0' { '_' } else { c }).collect();
    PathBuf::from(format!("{name}-compare"))
}

/// Every file the comparison writes in `dir`.
fn output_files(dir: &Path, names: &[String]) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = [CSV_FILE, JSON_FILE].iter().map(|f| dir.join(f)).collect();
    files.extend(names.iter().map(|n| dir.join(log_name(n))));
    files.extend(figures::FILES.iter().map(|f| dir.join(f)));
    files
}

/// The log file of a controller's run.
fn log_name(controller: &str) -> String {
    format!("{controller}.mcap")
}

/// Refuses an output directory that is not a directory, and existing outputs
/// without `--force`.
fn check_outputs(dir: &Path, files: &[PathBuf], force: bool) -> Result<(), CliError> {
    if let Ok(m) = std::fs::metadata(dir) {
        if !m.is_dir() {
            return Err(CliError::Input(format!(
                "{}: the output directory exists and is not a directory; choose another with -o",
                dir.display()
            )));
        }
    }
    if force {
        return Ok(());
    }
    let existing: Vec<String> = files.iter().filter(|f| f.exists()).map(|f| f.display().to_string()).collect();
    match existing.as_slice() {
        [] => Ok(()),
        [one] => Err(CliError::Input(format!("{one}: exists already; pass --force to overwrite the comparison, or choose another -o"))),
        [first, rest @ ..] => Err(CliError::Input(format!(
            "{first} and {} more of the comparison's files exist already; pass --force to overwrite them, or choose another -o",
            rest.len()
        ))),
    }
}

/// The set normal force F* of the metrics, N: `controller.force_desired`.
fn set_force(scenario: &Scenario) -> f64 {
    scenario.file.controller.force_desired
}

/// The set forces the rows were asked for, one dashed line each with the rows
/// that share it (`set force 1 N (hybrid, pd)`): each law's own, as logged.
fn set_force_lines(rows: &[Row]) -> Vec<(f64, String)> {
    let mut lines: Vec<(f64, Vec<&str>)> = Vec::new();
    for r in rows {
        let Some(f) = r.force_desired else { continue };
        match lines.iter_mut().find(|(g, _)| (g - f).abs() <= 1e-9 * f.abs().max(1.0)) {
            Some((_, names)) => names.push(&r.controller),
            None => lines.push((f, vec![&r.controller])),
        }
    }
    lines.into_iter().map(|(f, names)| (f, format!("set force {} N ({})", output::num(f, 4), names.join(", ")))).collect()
}

/// The task the metrics measure against ([`Task::of`], in the core: `flexarm
/// sweep` and `flexarm.sweep` measure the same way).
fn task_of(scenario: &Scenario) -> Task {
    Task::of(scenario)
}

/// The tangential tracking error of every row, m (`None` without a surface).
fn tracking_error_of(log: &Log, task: &Task) -> Option<Vec<f64>> {
    task.tracking_errors(log)
}

/// What one run left: its log, contact trace and counters, how it ended.
struct Outcome {
    name: String,
    /// The failure (a refused setup, a simulation failure, a panic), if any.
    failure: Option<String>,
    log: Log,
    trace: ContactTrace,
    stats: Option<RunStats>,
    finished: bool,
    /// The MCAP log written, if any.
    log_path: Option<PathBuf>,
    /// Writing the log failed (the command then exits with status 1).
    write_error: Option<String>,
    wall: Duration,
}

impl Outcome {
    fn failed(name: &str, failure: String, wall: Duration) -> Self {
        Self { failure: Some(failure), wall, ..Self::empty(name) }
    }

    /// A run not yet started: no failure, no log.
    fn empty(name: &str) -> Self {
        Self {
            name: name.to_string(),
            failure: None,
            log: Log::default(),
            trace: ContactTrace::default(),
            stats: None,
            finished: false,
            log_path: None,
            write_error: None,
            wall: Duration::ZERO,
        }
    }
}

/// Runs every controller on `jobs` threads; the outcomes in the order of `names`.
fn run_all(scenario: &Scenario, names: &[String], dir: &Path, jobs: usize, encoding: Encoding) -> Vec<Outcome> {
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<Outcome>>> = Mutex::new((0..names.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(name) = names.get(i) else { break };
                let t0 = Instant::now();
                // The last line of defence: a panic (a bug) is this row's failure,
                // not the end of the other runs.
                let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_one(scenario, name, dir, encoding)))
                    .unwrap_or_else(|payload| {
                        let _ = std::fs::remove_file(partial_path(&dir.join(log_name(name))));
                        let why = payload
                            .downcast_ref::<&str>()
                            .map(|s| s.to_string())
                            .or_else(|| payload.downcast_ref::<String>().cloned())
                            .unwrap_or_else(|| "unknown cause".into());
                        Outcome::failed(name, format!("internal error: {why} (a bug in flexarm)"), t0.elapsed())
                    });
                if let Ok(mut slots) = slots.lock() {
                    slots[i] = Some(outcome);
                }
            });
        }
    });
    let slots = slots.into_inner().unwrap_or_else(|p| p.into_inner());
    slots
        .into_iter()
        .zip(names)
        .map(|(o, name)| o.unwrap_or_else(|| Outcome::failed(name, "internal error: the run did not report".into(), Duration::ZERO)))
        .collect()
}

/// `path.partial`.
fn partial_path(path: &Path) -> PathBuf {
    let mut p = path.as_os_str().to_owned();
    p.push(".partial");
    PathBuf::from(p)
}

/// One run: the scenario with `controller.kind = name`, simulated to its end or its
/// failure, its MCAP log written as it goes.
fn run_one(scenario: &Scenario, name: &str, dir: &Path, encoding: Encoding) -> Outcome {
    let t0 = Instant::now();
    let variant = match scenario.replace(&[("controller.kind".to_string(), toml::Value::String(name.to_string()))]) {
        Ok(v) => v,
        Err(e) => return Outcome::failed(name, format!("the scenario refuses it: {e}"), t0.elapsed()),
    };
    let mut sim = match Simulator::new(&variant) {
        Ok(s) => s,
        Err(e) => return Outcome::failed(name, format!("the scenario refuses it: {e}"), t0.elapsed()),
    };
    let path = dir.join(log_name(name));
    let partial = partial_path(&path);
    let mut outcome = Outcome::empty(name);

    let writer = File::create(&partial)
        .map_err(|e| e.to_string())
        .and_then(|f| LogWriter::new(BufWriter::new(f), &variant, sim.model(), encoding).map_err(|e| e.to_string()));
    let mut writer = match writer {
        Ok(w) => Some(w),
        Err(e) => {
            outcome.write_error = Some(format!("{}: cannot create the log: {e}", partial.display()));
            None
        }
    };

    // The loop: one control period a step, the new rows written, the contact mode
    // traced at the end of each period.
    let in_contact = |sim: &Simulator| sim.plant().mode != ContactMode::Free;
    outcome.trace.t.push(sim.t());
    outcome.trace.in_contact.push(in_contact(&sim));
    while !sim.finished() {
        let stepped = sim.step();
        outcome.trace.t.push(sim.t());
        outcome.trace.in_contact.push(in_contact(&sim));
        if let Some(w) = &mut writer {
            if let Err(e) = w.write_new_rows(sim.model(), sim.log()) {
                outcome.write_error = Some(format!("{}: {e}", partial.display()));
                writer = None;
            }
        }
        if let Err(e) = stepped {
            outcome.failure = Some(e.to_string());
            break;
        }
    }
    outcome.finished = outcome.failure.is_none();
    outcome.stats = Some(sim.stats());

    // Close the log and move it to its final name; a log that could not be
    // written is removed.
    if let Some(w) = writer {
        let closed = w
            .finish()
            .map_err(|e| e.to_string())
            .and_then(|(buf, _)| buf.into_inner().map_err(|e| e.into_error().to_string()))
            .and_then(|_| std::fs::rename(&partial, &path).map_err(|e| format!("cannot rename it to {}: {e}", path.display())));
        match closed {
            Ok(()) => outcome.log_path = Some(path),
            Err(e) => outcome.write_error = Some(format!("{}: {e}", partial.display())),
        }
    }
    if outcome.write_error.is_some() {
        let _ = std::fs::remove_file(&partial);
    }
    outcome.log = sim.take_log();
    outcome.wall = t0.elapsed();
    outcome
}

/// One row of the comparison.
#[derive(Debug)]
struct Row {
    controller: String,
    /// Why the run failed, if it did.
    error: Option<String>,
    /// Simulated time reached, s (`None`: the run never started).
    t_end_s: Option<f64>,
    metrics: Metrics,
    /// The normal force its law was asked for at the last logged row, N (`None`:
    /// a law with no set force, or no rows).
    force_desired: Option<f64>,
    /// The simulator's contact events: touches, releases and bounces.
    contact_events: Option<u64>,
    /// The MCAP log written.
    log: Option<String>,
    wall_time_s: f64,
    /// Why the run left the beam model's linear range (`sim.deflection_warn`), if it did.
    linear_range_warning: Option<String>,
}

/// A cell of a row: text, a number or a count (`None`: an empty cell).
#[derive(Debug, Clone, PartialEq)]
enum Cell {
    Text(String),
    Num(Option<f64>),
    Count(Option<u64>),
    /// A yes/no figure (`beyond_linear_range`): CSV `true`/`false`, JSON a bool.
    Flag(Option<bool>),
    /// A force figure and whether it is below the force sensor's noise floor:
    /// the number in the CSV and JSON (its flag beside it), "at noise floor" in
    /// the text table.
    Floored(Option<f64>, Option<bool>),
}

impl Row {
    fn of(o: &Outcome, task: &Task) -> Self {
        let first_touch = o.stats.and_then(|s| s.first_touch);
        Self {
            controller: o.name.clone(),
            error: o.failure.clone(),
            t_end_s: o.stats.map(|s| s.t),
            metrics: {
                let m = Metrics::of(&o.log, &o.trace, first_touch, o.finished, task);
                match &o.stats {
                    Some(s) => m.with_stats(s),
                    None => m,
                }
            },
            linear_range_warning: o.stats.and_then(|s| s.deflection.warning()),
            force_desired: o.log.force_desired.last().copied().filter(|f| !f.is_nan()),
            contact_events: o.stats.map(|s| s.contact_events),
            log: o.log_path.as_ref().map(|p| p.display().to_string()),
            wall_time_s: o.wall.as_secs_f64(),
        }
    }

    /// "ok", "ok, beyond the linear range" (past `sim.deflection_warn`: the
    /// figures are those of a model outside its validity), or "failed: <why>".
    fn status(&self) -> String {
        match &self.error {
            None if self.metrics.beyond_linear_range == Some(true) => "ok, beyond the linear range".into(),
            None => "ok".into(),
            Some(e) => format!("failed: {e}"),
        }
    }

    /// The columns of comparison.csv (and the fields of a JSON row), in order, with
    /// the labels and units of the text table.
    fn cells(&self) -> Vec<(&'static str, &'static str, Cell)> {
        let m = &self.metrics;
        let pair = |v: Option<[f64; 2]>, k: usize| Cell::Num(v.map(|v| v[k]));
        vec![
            ("controller", "controller", Cell::Text(self.controller.clone())),
            ("first_touch_s", "first touch (s)", Cell::Num(m.first_touch_s)),
            ("impact_peak_n", "largest force, 0.2 s after touch (N)", Cell::Num(m.impact_peak_n)),
            ("impact_impulse_ns", "impact impulse (N s)", Cell::Num(m.impact_impulse_ns)),
            ("impact_impulse_total_ns", "impulses, run total (N s)", Cell::Num(m.impact_impulse_total_ns)),
            ("impact_energy_loss_j", "energy lost in first touch (J)", Cell::Num(m.impact_energy_loss_j)),
            ("lift_offs", "lift-offs", Cell::Count(m.lift_offs)),
            ("lift_off_time_s", "time off the surface (s)", Cell::Num(m.lift_off_time_s)),
            ("force_desired_n", "set force (N)", Cell::Num(self.force_desired)),
            ("force_overshoot_pct", "force overshoot (%)", Cell::Floored(m.force_overshoot_pct, m.force_overshoot_at_noise_floor)),
            ("settling_time_s", "settling time, 5 % (s)", Cell::Floored(m.settling_time_s, m.settling_time_at_noise_floor)),
            (
                "steady_force_error_mean_n",
                "force error mean, last 3 s (N)",
                Cell::Floored(m.steady_force_error_mean_n, m.steady_force_error_mean_at_noise_floor),
            ),
            (
                "steady_force_error_rms_n",
                "force error RMS, last 3 s (N)",
                Cell::Floored(m.steady_force_error_rms_n, m.steady_force_error_rms_at_noise_floor),
            ),
            ("force_noise_floor_n", "force noise floor (N)", Cell::Num(m.force_noise_floor_n)),
            ("force_overshoot_at_noise_floor", "overshoot at noise floor", Cell::Flag(m.force_overshoot_at_noise_floor)),
            ("settling_time_at_noise_floor", "settling at noise floor", Cell::Flag(m.settling_time_at_noise_floor)),
            (
                "steady_force_error_mean_at_noise_floor",
                "error mean at noise floor",
                Cell::Flag(m.steady_force_error_mean_at_noise_floor),
            ),
            ("steady_force_error_rms_at_noise_floor", "error RMS at noise floor", Cell::Flag(m.steady_force_error_rms_at_noise_floor)),
            ("tracking_error_rms_m", "tracking error RMS, true tip (m)", Cell::Num(m.tracking_error_rms_m)),
            ("tracking_error_max_m", "tracking error max, true tip (m)", Cell::Num(m.tracking_error_max_m)),
            ("tracking_error_rigid_rms_m", "tracking error RMS, rigid tip (m)", Cell::Num(m.tracking_error_rigid_rms_m)),
            ("tracking_error_rigid_max_m", "tracking error max, rigid tip (m)", Cell::Num(m.tracking_error_rigid_max_m)),
            ("joint1_error_rms_rad", "joint 1 error RMS (rad)", pair(m.joint_error_rms_rad, 0)),
            ("joint2_error_rms_rad", "joint 2 error RMS (rad)", pair(m.joint_error_rms_rad, 1)),
            ("constraint_drift_max_m", "constraint drift max |gap| (m)", Cell::Num(m.constraint_drift_max_m)),
            ("tip_deflection_peak_mm", "tip deflection peak (mm)", Cell::Num(m.tip_deflection_peak_mm)),
            ("tip_deflection_ripple_mm", "tip deflection ripple, last 3 s (mm)", Cell::Num(m.tip_deflection_ripple_mm)),
            ("deflection_ratio_max", "tip deflection / link length, max", Cell::Num(m.deflection_ratio_max)),
            ("deflection_ratio_link", "link of that maximum", Cell::Count(m.deflection_ratio_link)),
            ("beyond_linear_range", "beyond the linear range", Cell::Flag(m.beyond_linear_range)),
            ("tau1_peak_nm", "peak |tau1| (N m)", pair(m.tau_peak_nm, 0)),
            ("tau2_peak_nm", "peak |tau2| (N m)", pair(m.tau_peak_nm, 1)),
            ("tau1_rms_nm", "RMS tau1 (N m)", pair(m.tau_rms_nm, 0)),
            ("tau2_rms_nm", "RMS tau2 (N m)", pair(m.tau_rms_nm, 1)),
            ("t_end_s", "simulated to (s)", Cell::Num(self.t_end_s)),
            ("status", "status", Cell::Text(self.status())),
        ]
    }
}

/// A CSV field: numbers in their shortest round-trip form (as `flexarm export`),
/// empty for `None`, text quoted when it holds a comma, a quote or a line break.
fn csv_cell(c: &Cell) -> String {
    match c {
        Cell::Num(Some(x)) | Cell::Floored(Some(x), _) => format!("{x:?}"),
        Cell::Count(Some(n)) => n.to_string(),
        Cell::Flag(Some(b)) => b.to_string(),
        Cell::Num(None) | Cell::Count(None) | Cell::Flag(None) | Cell::Floored(None, _) => String::new(),
        Cell::Text(s) if s.contains([',', '"', '\n', '\r']) => format!("\"{}\"", s.replace('"', "\"\"")),
        Cell::Text(s) => s.clone(),
    }
}

fn render_csv(rows: &[Row]) -> String {
    let header: Vec<&str> = match rows.first() {
        Some(r) => r.cells().iter().map(|(k, _, _)| *k).collect(),
        None => Vec::new(),
    };
    let mut text = header.join(",") + "\n";
    for r in rows {
        let cells: Vec<String> = r.cells().iter().map(|(_, _, c)| csv_cell(c)).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    text
}

fn cell_json(c: &Cell) -> Value {
    match c {
        Cell::Text(s) => json!(s),
        Cell::Num(x) | Cell::Floored(x, _) => json!(x),
        Cell::Count(n) => json!(n),
        Cell::Flag(b) => json!(b),
    }
}

/// The content of comparison.json.
#[allow(clippy::too_many_arguments)]
fn comparison_json(
    source: &str,
    scenario: &Scenario,
    task: &Task,
    force_desired: f64,
    rows: &[Row],
    jobs: usize,
    runs_wall: Duration,
    wall: Duration,
) -> Value {
    let k = &scenario.file.controller;
    let hamiltonian_force = rows
        .iter()
        .find(|r| ControllerKind::from_name(&r.controller).is_some_and(|k| k.is_hamiltonian()))
        .and_then(|r| r.force_desired);
    let rows: Vec<Value> = rows
        .iter()
        .map(|r| {
            let mut obj = Map::new();
            for (key, _, cell) in r.cells() {
                obj.insert(key.into(), cell_json(&cell));
            }
            obj.insert("error".into(), json!(r.error));
            obj.insert("contact_events".into(), json!(r.contact_events));
            obj.insert("log".into(), json!(r.log));
            obj.insert("wall_time_s".into(), json!(r.wall_time_s));
            Value::Object(obj)
        })
        .collect();
    let period = if k.rate_hz > 0.0 { 1.0 / k.rate_hz } else { scenario.file.sim.dt() };
    json!({
        "scenario": source,
        "name": scenario.file.name,
        "set_force": {
            "force_desired_n": force_desired,
            "key": "controller.force_desired",
            "hamiltonian_lambda_desired": k.lambda_desired,
            "hamiltonian_lambda_form": k.lambda_form,
            // What a Hamiltonian law was asked for, as its run logged it.
            "hamiltonian_force_n": hamiltonian_force,
        },
        "definitions": {
            "impact_window_s": IMPACT_WINDOW_S,
            "steady_window_s": STEADY_WINDOW_S,
            "settling_band": SETTLING_BAND,
            "contact_trace_period_s": period,
            "tracking_reference": match (task.circle, task.surface) {
                (Some(c), _) => json!({
                    "radius_m": c.radius,
                    "beta_rad": c.beta,
                    "theta1_offset_rad": task.theta1_offset,
                    "theta1_rate_rad_s": task.theta1_rate,
                }),
                (None, Some(surface)) => json!({
                    "surface": surface.describe(),
                    "arc_offset_m": task.arc_offset,
                    "arc_rate_m_s": task.arc_rate,
                }),
                (None, None) => Value::Null,
            },
            "docs": "docs/comparison.md",
        },
        "jobs": jobs,
        "runs_wall_time_s": runs_wall.as_secs_f64(),
        "wall_time_s": wall.as_secs_f64(),
        "rows": rows,
    })
}

/// The text report: the metrics side by side, one column per controller, then the
/// failures and the files.
fn render_text(
    source: &str,
    dir: &Path,
    force_desired: f64,
    rows: &[Row],
    figures: &[PathBuf],
    jobs: usize,
    runs_wall: Duration,
) -> String {
    let mut text = format!(
        "{source}: {} controllers, set force {} N, {} runs at once, {} s\n",
        rows.len(),
        output::num(force_desired, 6),
        jobs,
        output::num(runs_wall.as_secs_f64(), 3)
    );
    let mut columns = vec![""];
    columns.extend(rows.iter().map(|r| r.controller.as_str()));
    let mut table = Table::new(&columns);
    let per_row: Vec<Vec<(&str, &str, Cell)>> = rows.iter().map(Row::cells).collect();
    if let Some(first) = per_row.first() {
        for (j, (key, label, _)) in first.iter().enumerate() {
            if *key == "controller" {
                continue;
            }
            let mut line = vec![label.to_string()];
            for (r, cells) in rows.iter().zip(&per_row) {
                line.push(match &cells[j].2 {
                    _ if *key == "status" => match (&r.error, r.metrics.beyond_linear_range) {
                        (Some(_), _) => "failed".into(),
                        (None, Some(true)) => "ok, beyond linear range".into(),
                        (None, _) => "ok".into(),
                    },
                    Cell::Flag(Some(b)) => if *b { "yes".into() } else { "no".into() },
                    Cell::Floored(_, Some(true)) => "at noise floor".into(),
                    Cell::Floored(Some(x), _) => sig(*x, 4),
                    Cell::Num(Some(x)) => sig(*x, 4),
                    Cell::Count(Some(n)) => n.to_string(),
                    Cell::Text(s) => s.clone(),
                    _ => "-".into(),
                });
            }
            table.row(line);
        }
    }
    text.push_str(&table.render(2));
    for r in rows.iter().filter(|r| r.error.is_some()) {
        text.push_str(&format!("{}: {}\n", r.controller, r.status()));
    }
    for r in rows {
        if let Some(w) = &r.linear_range_warning {
            text.push_str(&format!("{}: {w}\n", r.controller));
        }
    }
    let mut files = vec![dir.join(CSV_FILE), dir.join(JSON_FILE)];
    files.extend(rows.iter().filter_map(|r| r.log.as_ref().map(PathBuf::from)));
    files.extend(figures.iter().cloned());
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    text.push_str(&format!("wrote {}\n", names.join(", ")));
    text
}

/// Writes `bytes` to `path.partial`, then renames it to `path`.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let partial = partial_path(path);
    let fail = |e: io::Error| CliError::Output(io::Error::other(format!("{}: {e}", path.display())));
    std::fs::write(&partial, bytes).map_err(fail)?;
    std::fs::rename(&partial, path).map_err(|e| {
        let _ = std::fs::remove_file(&partial);
        fail(e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controller_lists_are_checked() {
        assert_eq!(parse_controllers("hamiltonian, none").unwrap(), ["hamiltonian", "none"]);
        let msg = |s: &str| match parse_controllers(s) {
            Err(CliError::Input(m)) => m,
            other => panic!("{other:?}"),
        };
        assert!(msg("").contains("the list is empty"));
        assert!(msg(" , ").contains("the list is empty"));
        assert!(msg("none,,hamiltonian").contains("empty name"));
        assert!(msg("pid").contains("unknown controller \"pid\"; valid names: \"none\", \"hamiltonian\""));
        assert!(msg("none,none").contains("named twice"));
        assert!(msg("external").contains("takes its torques from the caller"));
    }

    #[test]
    fn csv_cells_round_trip_and_quote() {
        assert_eq!(csv_cell(&Cell::Num(Some(0.1))), "0.1");
        assert_eq!(csv_cell(&Cell::Num(Some(1e-12))), "1e-12");
        assert_eq!(csv_cell(&Cell::Num(None)), "");
        assert_eq!(csv_cell(&Cell::Count(Some(3))), "3");
        assert_eq!(csv_cell(&Cell::Text("a, \"b\"".into())), "\"a, \"\"b\"\"\"");
        let x = 2.3094010767585034_f64;
        assert_eq!(csv_cell(&Cell::Num(Some(x))).parse::<f64>().unwrap().to_bits(), x.to_bits());
    }
}
