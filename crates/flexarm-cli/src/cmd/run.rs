//! `flexarm run SCENARIO [-o LOG.mcap] [--json] [--force]`: simulates a scenario and
//! writes its MCAP log (`flexarm_log::write`).
//!
//! The log is streamed: the simulator's rows are handed to the writer thread
//! (`flexarm_log::LogThread`) every 20 ms of wall time or 256 rows and written to
//! `LOG.mcap.partial`, then dropped, so that memory stays bounded whatever the
//! duration (the summary's figures are accumulated row by row, [`Figures`]). The file is
//! renamed to `LOG.mcap` once closed. `--encoding` chooses protobuf (the default)
//! or JSON messages (`flexarm_log::write`). Should the
//! simulation fail (diverged, singular constraint), the log up to that point is
//! closed and renamed all the same, and the command exits with status 1; so it is
//! on SIGINT or SIGTERM (polled between control periods, [`crate::interrupt`]),
//! with exit status 130 or 143. A run killed outright (SIGKILL) leaves only the
//! `.partial` file, never a file at the final name; its chunks close between rows
//! at 1 s of simulated time or 1 MiB and at every [`FLUSH_EVERY`], so that
//! `flexarm export` and `flexarm recover` (`crate::cmd::recover`) lose at most the
//! last of them. An existing log is never overwritten without `--force`. An
//! output that exists and is not a regular file (`-o /dev/null`, a pipe) is built
//! in memory and copied to it at the end, without the rename.

use crate::error::CliError;
use crate::interrupt::{Interrupt, Signal};
use crate::output::{self, num, Report};
use flexarm_core::control::external::TorqueSchedule;
use flexarm_core::control::registry;
use flexarm_core::sim::{Log, Phase, Simulator};
use flexarm_core::control::ControllerKind;
use flexarm_core::scenario::{ContactModel, ShapeKind};
use flexarm_core::Scenario;
use flexarm_log::{Compression, Encoding, HandOver, LogThread, LogWriter};
use serde::Serialize;
use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::{self, BufWriter, Cursor, IsTerminal, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Arguments of `flexarm run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// The MCAP log to write [default: `<scenario name>.mcap` in the current directory].
    #[arg(short = 'o', long = "output", value_name = "LOG.mcap")]
    pub output: Option<PathBuf>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Overwrite the log (and the `--record-torques` file) if it exists.
    #[arg(long)]
    pub force: bool,
    /// Torque file of a `controller.kind = "external"` scenario: CSV with the
    /// columns `t, tau_1, tau_2` (s, N m, N m), each row held from its `t` until
    /// the next row's (sampled at each control period's start).
    #[arg(long, value_name = "FILE.csv")]
    pub torques: Option<PathBuf>,
    /// Write the torques held in each control period to this CSV file (the
    /// columns of `--torques`): a run replayed from it with `controller.kind =
    /// "external"` gives the same trajectory, bit for bit.
    #[arg(long, value_name = "FILE.csv")]
    pub record_torques: Option<PathBuf>,
    /// Encoding of the log's messages: protobuf (protobuf schemas, the Foxglove
    /// SDK's SceneUpdate) or json (JSON Schemas, the format of earlier versions);
    /// Foxglove reads both, and so do `flexarm export`, `flexarm plot` and
    /// `flexarm.read_log`.
    #[arg(long, value_enum, default_value_t = EncodingArg::Protobuf)]
    pub encoding: EncodingArg,
    /// Compression of the log's chunks: zstd (the default), lz4 (faster to read,
    /// larger), or none. Foxglove and the mcap readers read all three.
    #[arg(long, value_enum, default_value_t = CompressionArg::Zstd)]
    pub compression: CompressionArg,
    /// Serve the running simulation to the Foxglove app over the Foxglove
    /// WebSocket protocol (the log's topics), paced at --speed times real time;
    /// the log file is written as well. The address is printed on stderr.
    #[arg(long)]
    pub live: bool,
    /// With --live: simulated seconds per wall second (> 0).
    #[arg(long, value_name = "X", default_value = "1", value_parser = parse_speed, requires = "live")]
    pub speed: f64,
    /// With --live: the server's TCP port (0: any free port).
    #[arg(long, value_name = "P", default_value_t = 8765, requires = "live")]
    pub port: u16,
    /// With --live: the address to listen on (127.0.0.1: this machine only;
    /// 0.0.0.0: every interface).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1", value_parser = parse_bind, requires = "live")]
    pub bind: std::net::IpAddr,
}

/// `--encoding` of `flexarm run` and `flexarm compare`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EncodingArg {
    /// Protobuf messages and schemas.
    Protobuf,
    /// JSON messages with JSON Schemas.
    Json,
}

impl From<EncodingArg> for Encoding {
    fn from(e: EncodingArg) -> Self {
        match e {
            EncodingArg::Protobuf => Encoding::Protobuf,
            EncodingArg::Json => Encoding::Json,
        }
    }
}

/// `--compression` of `flexarm run`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CompressionArg {
    /// Zstandard (level 1).
    Zstd,
    /// LZ4 frames.
    Lz4,
    /// Uncompressed chunks.
    None,
}

impl From<CompressionArg> for Option<Compression> {
    fn from(c: CompressionArg) -> Self {
        match c {
            CompressionArg::Zstd => Some(Compression::Zstd),
            CompressionArg::Lz4 => Some(Compression::Lz4),
            CompressionArg::None => None,
        }
    }
}

/// `--speed`: a finite number > 0.
fn parse_speed(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => {
            Err(format!("must be a finite number > 0 (simulated seconds per wall second, e.g. 1 or 0.1), got \"{s}\""))
        }
    }
}

/// `--bind`: an IP address.
fn parse_bind(s: &str) -> Result<std::net::IpAddr, String> {
    s.parse().map_err(|_| {
        format!(
            "must be an IP address of this host (127.0.0.1: this machine only; 0.0.0.0: every interface), got \"{s}\""
        )
    })
}

/// Wall time between flushes of the log at most (each flush closes an MCAP chunk,
/// so that a killed run leaves every chunk before it to `flexarm recover`; a fast
/// run closes them more often, at each second of simulated time).
const FLUSH_EVERY: Duration = Duration::from_secs(1);
/// Wall time between redraws of the progress line.
const PROGRESS_EVERY: Duration = Duration::from_millis(100);

/// What `run` prints (and serialises for `--json`).
#[derive(Debug, Serialize)]
struct RunSummary {
    /// The scenario file.
    scenario: String,
    /// The scenario's `name`.
    name: String,
    /// `"ok"`, `"failed"` when the simulation stopped with an error, or
    /// `"interrupted"` by SIGINT or SIGTERM.
    status: &'static str,
    /// The simulation error, when `status = "failed"`; the signal, when
    /// `"interrupted"`.
    error: Option<String>,
    /// The MCAP log written.
    log: String,
    /// Size of the log, bytes.
    log_bytes: u64,
    /// Messages per topic.
    messages: BTreeMap<String, u64>,
    /// `sim.integrator`.
    integrator: String,
    /// Simulated time reached, s.
    t_end_s: f64,
    /// `sim.duration`, s.
    duration_s: f64,
    /// Accepted integrator steps.
    steps: u64,
    /// Rejected step attempts.
    rejected_steps: u64,
    /// Right-hand-side evaluations.
    rhs_evals: u64,
    /// Log rows (sample instants).
    samples: usize,
    /// Wall time of the whole command, s.
    wall_time_s: f64,
    /// Wall time spent in the simulator's steps alone, s.
    simulation_time_s: f64,
    /// Wall time the run loop spent on the log, s: taking each period's rows into
    /// the summary's figures and handing them to the writer thread (waiting when
    /// it is behind), then waiting for it to finish the file.
    logging_time_s: f64,
    /// Wall time the run loop waited to hold `--live --speed` (0 without
    /// `--live`), s: the simulation ran ahead of the requested pace by that much.
    paced_time_s: f64,
    /// Wall time the writer thread spent encoding, compressing and writing the
    /// log (messages, flushes, summary), s; concurrent with the simulation.
    log_writer_time_s: f64,
    /// The writer thread's CPU time, s (null where the platform has no per-thread
    /// CPU clock): what the log costs, whatever the machine's other load.
    log_writer_cpu_s: Option<f64>,
    /// Simulated seconds per wall second of the whole command.
    real_time_factor: f64,
    /// Free Hamiltonian at the first and last sample, J.
    energy_initial_j: f64,
    energy_final_j: f64,
    /// Whether the scenario conserves energy (zero torque, no damping, no friction,
    /// no surface or a frictionless one that stores no energy and loses none:
    /// rigid with restitution 1, or compliant without damping). Only then is the
    /// energy's change a drift.
    energy_conserved: bool,
    /// With `energy_conserved` (else null): (E_final - E_initial) / |E_initial| (or
    /// absolute, J, when E_initial = 0), E = H plus a compliant surface's spring
    /// energy.
    energy_drift: Option<f64>,
    /// With `energy_conserved` (else null): max |E - E_initial| / |E_initial| over
    /// the samples.
    energy_drift_max: Option<f64>,
    /// The energy balance at the last sample (every run).
    energy_balance: Balance,
    /// Tracking, force, deflection and torque figures of the log.
    #[serde(flatten)]
    performance: Performance,
}

/// The energy balance of a run at its last sample, J (flexarm_core::energy):
/// `energy_change = work_torque - dissipation_modal - dissipation_friction -
/// dissipation_impact - contact_stored - dissipation_contact + residual`.
#[derive(Debug, Default, PartialEq, Serialize)]
struct Balance {
    /// H_final - H_initial.
    energy_change_j: f64,
    /// Work of the joint torques on the arm.
    work_torque_j: f64,
    /// Dissipated by the modal damping.
    dissipation_modal_j: f64,
    /// Dissipated by friction.
    dissipation_friction_j: f64,
    /// Lost in impacts.
    dissipation_impact_j: f64,
    /// Change of the spring energy stored in a compliant surface.
    contact_stored_j: f64,
    /// Dissipated by a compliant surface.
    dissipation_contact_j: f64,
    /// What the terms leave unexplained: the integrator's error.
    residual_j: f64,
    /// max |residual| over the samples.
    residual_max_j: f64,
}

impl Balance {
    /// The balance at the last row of a whole `log` (zeros for an empty log, or
    /// one without the balance's columns): the reference that [`Figures::balance`],
    /// fed the rows in pieces, equals to the bit.
    #[cfg(test)]
    fn of(log: &Log) -> Self {
        let Some(last) = log.len().checked_sub(1) else {
            return Self::default();
        };
        if log.residual.len() != log.len() {
            return Self::default();
        }
        Self {
            energy_change_j: log.energy[last] - log.energy[0],
            work_torque_j: log.work_torque[last],
            dissipation_modal_j: log.dissipation_modal[last],
            dissipation_friction_j: log.dissipation_friction[last],
            dissipation_impact_j: log.dissipation_impact[last],
            contact_stored_j: log.contact_potential[last] - log.contact_potential[0],
            dissipation_contact_j: log.dissipation_contact[last],
            residual_j: log.residual[last],
            residual_max_j: log.residual.iter().fold(0.0, |m, r| m.max(r.abs())),
        }
    }
}

/// Whether `scenario` conserves energy: the law applies no torque and nothing
/// dissipates or stores energy outside H (see [`RunSummary::energy_conserved`]).
fn conserves_energy(scenario: &Scenario) -> bool {
    let f = &scenario.file;
    let (mu_s, mu_k) = f.contact.friction();
    let surface = f.surface.shape == ShapeKind::None
        || (mu_s == 0.0
            && mu_k == 0.0
            && match f.contact.model {
                ContactModel::Compliant => f.contact.damping == 0.0,
                ContactModel::Rigid => f.contact.restitution == 1.0,
            });
    f.controller.kind == ControllerKind::None
        && f.arm.link2.damping_ratio == 0.0
        && f.arm.link1.damping_ratio.unwrap_or(0.0) == 0.0
        && f.arm.joint_damping == [0.0; 2]
        && f.arm.joint_coulomb == [0.0; 2]
        && surface
}

/// Figures of merit of a run, from the core's log (JSON `null`, "-" in the text,
/// where the run has no controller or no surface).
#[derive(Debug, Default, PartialEq, Serialize)]
struct Performance {
    /// max |theta_i - theta_i*| over the last 20 % of the simulated time, rad
    /// (with a controller).
    theta_error_max_rad: Option<[f64; 2]>,
    /// Time of the first row in the contact phase, s (with a controller that
    /// reached the surface).
    contact_time_s: Option<f64>,
    /// Time of the first touch of the surface, s: the simulator's contact event,
    /// located on the integrator's dense output (with a surface the tip touched).
    first_touch_s: Option<f64>,
    /// Mean normal force over the rows in contact, N (with a surface the tip touched).
    normal_force_mean_n: Option<f64>,
    /// Normal force at the last row, N (with a surface).
    normal_force_final_n: Option<f64>,
    /// Smallest gap (signed distance of the tip from the surface) over the rows, m
    /// (with a surface; negative: the largest penetration).
    gap_min_m: Option<f64>,
    /// max |tangential (friction) force| over the rows, N (with a surface).
    tangential_force_peak_n: Option<f64>,
    /// Mean |lambda_i - lambda_i*| over the contact phase (with a controller that
    /// reached the surface); units of lambda (joint form: N m).
    lambda_error_mean: Option<[f64; 2]>,
    /// lambda_i - lambda_i* at the last row (with a controller).
    lambda_error_final: Option<[f64; 2]>,
    /// max |tip deflection|, m.
    tip_deflection_peak_m: f64,
    /// |tip deflection| at the last row, m.
    tip_deflection_final_m: f64,
    /// max |tau_i|, N m.
    tau_peak_nm: [f64; 2],
}

impl Performance {
    /// The figures of a whole `log`; `controller` and `surface` say whether the
    /// scenario has them. An empty log gives the defaults (zeros and nulls).
    #[cfg(test)]
    fn of(log: &Log, controller: bool, surface: bool) -> Self {
        let mut f = Figures::new(controller, surface);
        f.add(log);
        f.performance()
    }
}

/// The summary's figures of a log fed to it in pieces ([`Figures::add`], each row
/// once, in order), so that the run need not keep its rows: the same numbers, to
/// the bit, as from the whole log at once (the sums add the rows in the same order).
///
/// "The last 20 % of the simulated time" is known only at the end (a run may be
/// interrupted or fail): the largest tracking error over it comes from a queue of
/// the rows whose error exceeds every later row's (a monotonic deque), rows older
/// than the earliest start the tail can still have dropped. Its length is the
/// number of such "records" in the tail: a handful for an error that settles or
/// oscillates; it grows only for an error that falls at every row.
#[derive(Debug)]
struct Figures {
    controller: bool,
    surface: bool,
    rows: usize,
    /// Time of the first and of the last row, s.
    t_first: f64,
    t_last: f64,
    /// Per joint: (t, |theta - theta*|) of the rows whose error exceeds every later
    /// row's, the errors decreasing from front to back.
    tail: [VecDeque<(f64, f64)>; 2],
    contact_time: Option<f64>,
    contact_rows: usize,
    lambda_error_sum: [f64; 2],
    lambda_error_last: [f64; 2],
    touching_rows: usize,
    touching_force_sum: f64,
    normal_force_last: f64,
    gap_min: f64,
    tangential_peak: f64,
    tip_deflection_peak: f64,
    tip_deflection_last: f64,
    tau_peak: [f64; 2],
    energy_first: f64,
    energy_last: f64,
    /// The conserved energy E = H plus a compliant surface's spring energy, at the
    /// first and the last row, J.
    total_first: f64,
    total_last: f64,
    /// |E_first|, or 1 J when E_first = 0: the scale of the energy drift.
    total_scale: f64,
    /// max |E - E_first| / total_scale over the rows.
    total_drift_max: f64,
    /// Every row so far had the energy balance's columns.
    balance_complete: bool,
    /// The balance's columns at the last row (`contact_potential` also at the
    /// first), and max |residual| over the rows.
    potential_first: f64,
    potential_last: f64,
    work_torque_last: f64,
    dissipation_modal_last: f64,
    dissipation_friction_last: f64,
    dissipation_impact_last: f64,
    dissipation_contact_last: f64,
    residual_last: f64,
    residual_max: f64,
}

impl Figures {
    fn new(controller: bool, surface: bool) -> Self {
        Self {
            controller,
            surface,
            rows: 0,
            t_first: f64::NAN,
            t_last: f64::NAN,
            tail: [VecDeque::new(), VecDeque::new()],
            contact_time: None,
            contact_rows: 0,
            // -0.0: the neutral element of f64's `Sum`, as the sums of a whole log.
            lambda_error_sum: [-0.0; 2],
            lambda_error_last: [0.0; 2],
            touching_rows: 0,
            touching_force_sum: -0.0,
            normal_force_last: 0.0,
            gap_min: f64::INFINITY,
            tangential_peak: 0.0,
            tip_deflection_peak: 0.0,
            tip_deflection_last: 0.0,
            tau_peak: [0.0; 2],
            energy_first: f64::NAN,
            energy_last: f64::NAN,
            total_first: f64::NAN,
            total_last: f64::NAN,
            total_scale: f64::NAN,
            total_drift_max: 0.0,
            balance_complete: true,
            potential_first: f64::NAN,
            potential_last: f64::NAN,
            work_torque_last: f64::NAN,
            dissipation_modal_last: f64::NAN,
            dissipation_friction_last: f64::NAN,
            dissipation_impact_last: f64::NAN,
            dissipation_contact_last: f64::NAN,
            residual_last: f64::NAN,
            residual_max: 0.0,
        }
    }

    /// Takes in every row of `log` (the rows after those of earlier calls).
    fn add(&mut self, log: &Log) {
        let balance = log.residual.len() == log.len();
        if !balance {
            self.balance_complete = false;
        }
        for i in 0..log.len() {
            let t = log.t[i];
            // The conserved energy: H and a compliant surface's spring energy.
            let total = log.energy[i] + log.contact_potential.get(i).copied().unwrap_or(0.0);
            if self.rows == 0 {
                self.t_first = t;
                self.energy_first = log.energy[i];
                self.total_first = total;
                self.total_scale = if total != 0.0 { total.abs() } else { 1.0 };
                if balance {
                    self.potential_first = log.contact_potential[i];
                }
            }
            self.rows += 1;
            self.t_last = t;
            self.energy_last = log.energy[i];
            self.total_last = total;
            self.total_drift_max = self.total_drift_max.max((total - self.total_first).abs() / self.total_scale);
            if balance {
                self.potential_last = log.contact_potential[i];
                self.work_torque_last = log.work_torque[i];
                self.dissipation_modal_last = log.dissipation_modal[i];
                self.dissipation_friction_last = log.dissipation_friction[i];
                self.dissipation_impact_last = log.dissipation_impact[i];
                self.dissipation_contact_last = log.dissipation_contact[i];
                self.residual_last = log.residual[i];
                self.residual_max = self.residual_max.max(log.residual[i].abs());
            }
            self.tip_deflection_peak = self.tip_deflection_peak.max(log.tip_deflection[i].abs());
            self.tip_deflection_last = log.tip_deflection[i].abs();
            for k in 0..2 {
                self.tau_peak[k] = self.tau_peak[k].max(log.tau[2 * i + k].abs());
            }
            if self.controller {
                // The tail starts at t1 - 0.2 (t1 - t0) with t1 >= t: never before this.
                let earliest = t - 0.2 * (t - self.t_first);
                for k in 0..2 {
                    let e = (log.theta[2 * i + k] - log.theta_desired[2 * i + k]).abs();
                    let q = &mut self.tail[k];
                    if !e.is_nan() {
                        while q.back().is_some_and(|&(_, b)| b <= e) {
                            q.pop_back();
                        }
                        q.push_back((t, e));
                    }
                    while q.len() > 1 && q.front().is_some_and(|&(tf, _)| tf < earliest) {
                        q.pop_front();
                    }
                }
                let error = |k: usize| log.lambda[2 * i + k] - log.lambda_desired[2 * i + k];
                if log.phase[i] == Phase::Contact {
                    self.contact_time.get_or_insert(t);
                    self.contact_rows += 1;
                    for k in 0..2 {
                        self.lambda_error_sum[k] += error(k).abs();
                    }
                }
                self.lambda_error_last = [error(0), error(1)];
            }
            if self.surface {
                if log.in_contact[i] {
                    self.touching_rows += 1;
                    self.touching_force_sum += log.normal_force[i];
                }
                self.normal_force_last = log.normal_force[i];
                self.gap_min = self.gap_min.min(log.gap[i]);
                self.tangential_peak = self.tangential_peak.max(log.tangential_force[i].abs());
            }
        }
    }

    /// The energy balance at the last row so far (zeros without rows, or when a
    /// row lacked the balance's columns), as [`Balance::of`] the whole log.
    fn balance(&self) -> Balance {
        if self.rows == 0 || !self.balance_complete {
            return Balance::default();
        }
        Balance {
            energy_change_j: self.energy_last - self.energy_first,
            work_torque_j: self.work_torque_last,
            dissipation_modal_j: self.dissipation_modal_last,
            dissipation_friction_j: self.dissipation_friction_last,
            dissipation_impact_j: self.dissipation_impact_last,
            contact_stored_j: self.potential_last - self.potential_first,
            dissipation_contact_j: self.dissipation_contact_last,
            residual_j: self.residual_last,
            residual_max_j: self.residual_max,
        }
    }

    /// With a scenario that conserves energy: the drift of E = H plus a compliant
    /// surface's spring energy over the rows so far, (final, largest), relative to
    /// |E_first| (absolute, J, when E_first = 0); `None` without rows.
    fn drift(&self) -> Option<(f64, f64)> {
        (self.rows > 0).then(|| ((self.total_last - self.total_first) / self.total_scale, self.total_drift_max))
    }

    /// The figures of the rows so far.
    fn performance(&self) -> Performance {
        if self.rows == 0 {
            return Performance::default();
        }
        let mut perf = Performance {
            tip_deflection_peak_m: self.tip_deflection_peak,
            tip_deflection_final_m: self.tip_deflection_last,
            tau_peak_nm: self.tau_peak,
            ..Performance::default()
        };
        if self.controller {
            // The last 20 % of the simulated time (the last row at least).
            let from = self.t_last - 0.2 * (self.t_last - self.t_first);
            perf.theta_error_max_rad =
                Some([0, 1].map(|k| self.tail[k].iter().find(|&&(t, _)| t >= from).map_or(0.0, |&(_, e)| e.max(0.0))));
            perf.contact_time_s = self.contact_time;
            if self.contact_rows > 0 {
                let n = self.contact_rows as f64;
                perf.lambda_error_mean = Some(self.lambda_error_sum.map(|s| s / n));
            }
            perf.lambda_error_final = Some(self.lambda_error_last);
        }
        if self.surface {
            if self.touching_rows > 0 {
                perf.normal_force_mean_n = Some(self.touching_force_sum / self.touching_rows as f64);
            }
            perf.normal_force_final_n = Some(self.normal_force_last);
            perf.gap_min_m = Some(self.gap_min);
            perf.tangential_force_peak_n = Some(self.tangential_peak);
        }
        perf
    }
}

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let started = Instant::now();
    let scenario = Scenario::load(&args.scenario)?;
    // Built before any file is touched: refused settings leave nothing behind.
    let mut sim = simulator(args, &scenario)?;
    let target = Target::choose(args, &scenario)?;
    let mut recorder = match &args.record_torques {
        Some(path) => Some(TorqueRecorder::create(path, args.force)?),
        None => None,
    };
    // Installed before the file exists: a signal before then leaves nothing.
    let interrupt = Interrupt::install()
        .map_err(|e| CliError::Output(io::Error::other(format!("cannot install the signal handlers: {e}"))))?;

    let file = File::create(target.write_path())
        .map_err(|e| CliError::Input(format!("{}: cannot create the log: {e}", target.write_path().display())))?;
    let sink =
        if target.partial.is_some() { Sink::File(BufWriter::new(file)) } else { Sink::Memory(file, Cursor::default()) };
    let io_err =
        |e: io::Error| CliError::Output(io::Error::other(format!("{}: {e}", target.write_path().display())));
    let mut log = match LogWriter::with_compression(
        sink,
        &scenario,
        sim.model(),
        args.encoding.into(),
        args.compression.into(),
    ) {
        Ok(w) => w,
        Err(e) => return Err(target.abandon(io_err(e))),
    };
    if args.live {
        if let Err(e) = live(args, &scenario, &mut log) {
            return Err(target.abandon(e));
        }
    }

    // Without periods (controller.kind = "none": a step is one integrator step)
    // the torques, zero, are recorded on the grid of controller.rate_hz (or
    // sim.dt), the periods at which a replay by the external law holds them.
    let k = &scenario.file.controller;
    let record_grid = if k.rate_hz > 0.0 { 1.0 / k.rate_hz } else { scenario.file.sim.dt() };
    let mut record_index: u64 = 0;
    // The loop: one control period per step, its new log rows written at once and
    // taken into the summary's figures, then dropped from the simulator's log.
    let mut figures = Figures::new(
        scenario.experiment.controller.kind.is_hamiltonian(),
        scenario.experiment.surface.is_some(),
    );
    // The rows go to the writer thread (flexarm_log::LogThread): the loop only takes
    // them into the summary's figures and hands them over, every 20 ms of wall
    // time (HandOver::default: a few wake-ups of the writer a run); a live run
    // hands each control period's rows over as soon as its pacing lets it, so
    // that the view follows the simulation.
    let hand_over = if args.live { HandOver { every: Duration::ZERO, ..HandOver::default() } } else { HandOver::default() };
    let mut log = match LogThread::spawn(log, sim.model().clone(), FLUSH_EVERY, hand_over) {
        Ok(log) => log,
        Err(e) => return Err(target.abandon(CliError::Output(e))),
    };
    // A batch (or, `all`, whatever is left) goes into the figures and to the writer.
    let mut drain = |log: &mut LogThread<Sink>, sim: &mut Simulator, now: Instant, all: bool| {
        if all || log.batch_ready(sim, now) {
            figures.add(sim.log());
            log.send_all(sim);
        }
    };
    // --live --speed X: simulated time t is handed to the writer (and so published)
    // no earlier than (t - t0) / X after the start; the loop waits for it here,
    // and the summary books that wait as pacing, not as the log's.
    let mut pacing = args.live.then(|| Pacing { started: Instant::now(), t0: sim.t(), speed: args.speed });
    let mut progress = Progress::new(sim.duration());
    let (mut t_sim, mut t_log, mut t_paced) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    let mut failure = None;
    let mut interrupted: Option<Signal> = None;
    {
        drain(&mut log, &mut sim, Instant::now(), true);
        while !sim.finished() && !log.failed() {
            // Between control periods: stop on SIGINT / SIGTERM, the log closed below.
            if let Some(sig) = interrupt.received() {
                interrupted = Some(sig);
                break;
            }
            let t0 = Instant::now();
            let t_period = sim.t();
            let stepped = sim.step();
            let t1 = Instant::now();
            if let Some(r) = &mut recorder {
                if sim.free_running() {
                    loop {
                        let tg = sim.start_time() + record_index as f64 * record_grid;
                        if !(tg < sim.t()) {
                            break;
                        }
                        r.push(tg, sim.torque());
                        record_index += 1;
                    }
                } else if stepped.is_ok() || sim.t() > t_period {
                    // The torques held over the period just run (also when it
                    // failed after its sample: they are what the plant got).
                    r.push(t_period, sim.torque());
                }
            }
            t_sim += t1 - t0;
            let t2 = match &mut pacing {
                Some(p) => {
                    p.wait_for(sim.t());
                    // The wait as it was (a sleep overshoots what it asked for).
                    let t2 = Instant::now();
                    t_paced += t2 - t1;
                    t2
                }
                None => t1,
            };
            // Rows logged before a failure are written too.
            drain(&mut log, &mut sim, t2, false);
            t_log += t2.elapsed();
            if let Err(e) = stepped {
                failure = Some(e.to_string());
                break;
            }
            progress.update(sim.t());
        }
    }
    progress.clear();
    // The writer finishes what was handed over (also after an interruption).
    let t0 = Instant::now();
    drain(&mut log, &mut sim, t0, true);
    let (finished, t_writer) = log.finish();
    let counts = match finished {
        Ok((sink, counts)) => match sink.close() {
            Ok(()) => counts,
            Err(e) => return Err(target.abandon(CliError::Output(e))),
        },
        Err(e) => return Err(target.abandon(io_err(e))),
    };
    t_log += t0.elapsed();
    target.commit()?;
    if let Some(r) = recorder {
        r.finish()?;
    }

    let stop = match (failure, interrupted) {
        (Some(e), _) => Stop::Failed(e),
        (None, Some(sig)) => Stop::Interrupted(sig),
        (None, None) => Stop::Finished,
    };
    let times = Times { wall: started.elapsed(), sim: t_sim, log: t_log, paced: t_paced, writer: t_writer };
    let summary = summarise(&scenario, &sim, &figures, &target, counts.messages, &stop, times);
    if args.json {
        output::print_json(&summary)?;
    } else {
        output::print(&render(&summary))?;
    }
    match stop {
        Stop::Finished => Ok(()),
        Stop::Failed(e) => Err(CliError::Simulation(format!(
            "{}: the simulation failed: {e} (log up to t = {} s written to {})",
            summary.scenario, summary.t_end_s, summary.log
        ))),
        Stop::Interrupted(sig) => Err(CliError::Interrupted {
            message: format!(
                "{}: interrupted by {} at t = {} s of {} s (log up to then written to {})",
                summary.scenario,
                sig.name(),
                summary.t_end_s,
                summary.duration_s,
                summary.log
            ),
            code: sig.exit_code(),
        }),
    }
}

/// Starts the live view (`--live`) and sends it a copy of every message of `log`,
/// on channels of the log's encoding and schemas.
#[cfg(feature = "live")]
fn live<W: Write + Seek>(args: &Args, scenario: &Scenario, log: &mut LogWriter<W>) -> Result<(), CliError> {
    let server = crate::live::LiveServer::start(args.bind, args.port, scenario, log.channels())?;
    let _ = writeln!(
        io::stderr(),
        "live: serving {} on ws://{} (Foxglove WebSocket protocol) at {} x real time; \
         in the Foxglove app: Open connection, Foxglove WebSocket, ws://{}",
        scenario.file.name,
        server.address,
        args.speed,
        server.address
    );
    log.set_tee(Box::new(server));
    Ok(())
}

/// Without the `live` feature: `--live` is refused.
#[cfg(not(feature = "live"))]
fn live<W: Write + Seek>(_: &Args, _: &Scenario, _: &mut LogWriter<W>) -> Result<(), CliError> {
    Err(CliError::Input("--live: this flexarm was built without the `live` feature (cargo install --path crates/flexarm-cli builds it in by default)".into()))
}

/// The simulator of `args`: an external scenario plays its torque file; any other
/// refuses one.
fn simulator(args: &Args, scenario: &Scenario) -> Result<Simulator, CliError> {
    let external = scenario.experiment.controller.kind == ControllerKind::External;
    match (&args.torques, external) {
        (None, false) => Ok(Simulator::new(scenario)?),
        (None, true) => Err(CliError::Input(format!(
            "{}: controller.kind = \"external\" takes its torques from the caller: give them with \
             --torques FILE.csv (columns t, tau_1, tau_2), or choose another controller.kind",
            args.scenario.display()
        ))),
        (Some(path), false) => Err(CliError::Input(format!(
            "{}: --torques {} is for controller.kind = \"external\"; this scenario's is \"{}\"",
            args.scenario.display(),
            path.display(),
            scenario.file.controller.kind
        ))),
        (Some(path), true) => {
            let schedule = TorqueSchedule::load(path).map_err(|e| CliError::Input(e.to_string()))?;
            // Checked before anything is written: the file must cover every period.
            let sim = Simulator::new(scenario)?;
            schedule
                .check_covers(sim.start_time(), sim.duration(), sim.period())
                .map_err(|e| CliError::Input(e.with_file(path.display().to_string()).to_string()))?;
            if let Some((t_last, t_end)) = schedule.holds_last(sim.start_time(), sim.duration(), sim.period()) {
                let tau = schedule.torques()[schedule.len() - 1];
                crate::output::note(&format!(
                    "{}: its last row (t = {t_last} s) holds tau = ({}, {}) N m to the end of the run (t = {t_end} s)",
                    path.display(),
                    tau[0],
                    tau[1]
                ));
            }
            Ok(Simulator::with_controller(scenario, registry::external_playback(scenario, schedule))?)
        }
    }
}

/// The `--record-torques` file: written to `FILE.partial` as the run goes and
/// renamed when the run ends (finished, failed or interrupted), like the log. A
/// recorder dropped without [`TorqueRecorder::finish`] (the log could not be
/// created or written) removes its partial file: bad input leaves nothing behind.
struct TorqueRecorder {
    path: PathBuf,
    partial: PathBuf,
    out: BufWriter<File>,
    error: Option<io::Error>,
    finished: bool,
    /// One row's text (kept, so that writing a row allocates nothing).
    line: String,
}

impl TorqueRecorder {
    fn create(path: &Path, force: bool) -> Result<Self, CliError> {
        if path.exists() && !force {
            return Err(CliError::Input(format!(
                "{}: the torque file exists already; pass --force to overwrite it",
                path.display()
            )));
        }
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let file = File::create(&partial)
            .map_err(|e| CliError::Input(format!("{}: cannot create the torque file: {e}", partial.display())))?;
        let mut out = BufWriter::new(file);
        let error = writeln!(out, "t,tau_1,tau_2").err();
        Ok(Self { path: path.to_path_buf(), partial, out, error, finished: false, line: String::with_capacity(80) })
    }

    /// One period's torques, held from `t` (s); numbers in their shortest
    /// round-trip form (the core's torque-file writer), so that the file replays
    /// bit for bit.
    fn push(&mut self, t: f64, tau: [f64; 2]) {
        if self.error.is_none() {
            self.line.clear();
            // Writing to a String cannot fail.
            let _ = TorqueSchedule::write_row(&mut self.line, t, tau);
            self.error = self.out.write_all(self.line.as_bytes()).err();
        }
    }

    fn finish(mut self) -> Result<(), CliError> {
        self.finished = true;
        let flushed = self.out.flush();
        if let Some(e) = self.error.take().or(flushed.err()) {
            let _ = std::fs::remove_file(&self.partial);
            return Err(CliError::Output(io::Error::other(format!("{}: {e}", self.partial.display()))));
        }
        std::fs::rename(&self.partial, &self.path).map_err(|e| {
            CliError::Output(io::Error::other(format!(
                "cannot rename {} to {}: {e}",
                self.partial.display(),
                self.path.display()
            )))
        })
    }
}

impl Drop for TorqueRecorder {
    fn drop(&mut self) {
        if !self.finished {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// How the run loop ended.
enum Stop {
    /// At `sim.duration`.
    Finished,
    /// The simulation failed (the error's text).
    Failed(String),
    /// SIGINT or SIGTERM.
    Interrupted(Signal),
}

/// What the log is written to: a (buffered) regular file, or memory copied to a
/// non-seekable output at the end.
enum Sink {
    File(BufWriter<File>),
    Memory(File, Cursor<Vec<u8>>),
}

impl Sink {
    /// Flushes the file, or copies the memory to the output.
    fn close(self) -> io::Result<()> {
        match self {
            Sink::File(w) => w.into_inner().map_err(|e| e.into_error()).map(drop),
            Sink::Memory(mut f, c) => f.write_all(c.get_ref()).and_then(|()| f.flush()),
        }
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Sink::File(w) => w.write(buf),
            Sink::Memory(_, c) => c.write(buf),
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        match self {
            Sink::File(w) => w.flush(),
            Sink::Memory(..) => Ok(()),
        }
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        match self {
            Sink::File(w) => w.seek(pos),
            Sink::Memory(_, c) => c.seek(pos),
        }
    }
}

/// `--live --speed X`'s clock: simulated time t is due (t - t0) / X after `started`.
struct Pacing {
    started: Instant,
    t0: f64,
    speed: f64,
}

impl Pacing {
    /// Sleeps until simulated time `t` is due (at once if it is).
    fn wait_for(&mut self, t: f64) {
        let due = Duration::try_from_secs_f64((t - self.t0).max(0.0) / self.speed)
            .ok()
            .and_then(|d| self.started.checked_add(d));
        if let Some(due) = due {
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
    }
}

/// Where the log goes: the final path, and the `.partial` file written first when
/// the final path is (to be) a regular file.
struct Target {
    path: PathBuf,
    partial: Option<PathBuf>,
}

impl Target {
    /// The output path of `args`, checked against overwriting.
    fn choose(args: &Args, scenario: &Scenario) -> Result<Self, CliError> {
        let path = match &args.output {
            Some(p) => p.clone(),
            None => {
                // The name becomes a file name in the current directory.
                let name: String = scenario
                    .file
                    .name
                    .chars()
                    .map(|c| if std::path::is_separator(c) || c == '\0' { '_' } else { c })
                    .collect();
                PathBuf::from(format!("{name}.mcap"))
            }
        };
        match std::fs::metadata(&path) {
            // A device or pipe (`-o /dev/null`): written in place, nothing overwritten.
            Ok(m) if !m.is_file() => Ok(Self { path, partial: None }),
            Ok(_) if !args.force => Err(CliError::Input(format!(
                "{}: the log exists already; pass --force to overwrite it, or choose another with -o",
                path.display()
            ))),
            _ => {
                let mut partial = path.clone().into_os_string();
                partial.push(".partial");
                Ok(Self { path, partial: Some(PathBuf::from(partial)) })
            }
        }
    }

    /// The file written while the run goes on.
    fn write_path(&self) -> &Path {
        self.partial.as_deref().unwrap_or(&self.path)
    }

    /// Moves the closed log to its final name.
    fn commit(&self) -> Result<(), CliError> {
        if let Some(partial) = &self.partial {
            std::fs::rename(partial, &self.path).map_err(|e| {
                CliError::Output(io::Error::other(format!(
                    "cannot rename {} to {}: {e}",
                    partial.display(),
                    self.path.display()
                )))
            })?;
        }
        Ok(())
    }

    /// Removes the partial file after a write error (the log is unusable then) and
    /// passes the error on.
    fn abandon(&self, e: CliError) -> CliError {
        if let Some(partial) = &self.partial {
            let _ = std::fs::remove_file(partial);
        }
        e
    }
}

/// Wall times of a run: the whole command, the simulator's steps, the loop's
/// share of the log, the writer thread's work.
struct Times {
    wall: Duration,
    sim: Duration,
    log: Duration,
    /// Waited to hold `--live --speed`.
    paced: Duration,
    writer: flexarm_log::WriterTimes,
}

fn summarise(
    scenario: &Scenario,
    sim: &Simulator,
    figures: &Figures,
    target: &Target,
    messages: BTreeMap<String, u64>,
    stop: &Stop,
    times: Times,
) -> RunSummary {
    let Times { wall, sim: t_sim, log: t_log, paced: t_paced, writer: t_writer } = times;
    let stats = sim.stats();
    let (e0, e1) = (figures.energy_first, figures.energy_last);
    let conserved = conserves_energy(scenario);
    let (drift, drift_max) = match figures.drift() {
        Some((drift, max)) if conserved => (Some(drift), Some(max)),
        _ => (None, None),
    };
    let wall_s = wall.as_secs_f64();
    RunSummary {
        scenario: args_name(scenario),
        name: scenario.file.name.clone(),
        status: match stop {
            Stop::Finished => "ok",
            Stop::Failed(_) => "failed",
            Stop::Interrupted(_) => "interrupted",
        },
        error: match stop {
            Stop::Finished => None,
            Stop::Failed(e) => Some(e.clone()),
            Stop::Interrupted(sig) => Some(format!("interrupted by {}", sig.name())),
        },
        log: target.path.display().to_string(),
        log_bytes: std::fs::metadata(&target.path).map(|m| m.len()).unwrap_or(0),
        messages,
        integrator: scenario.experiment.integrator.to_string(),
        t_end_s: stats.t,
        duration_s: sim.duration(),
        steps: stats.integrator.steps,
        rejected_steps: stats.integrator.rejected,
        rhs_evals: stats.integrator.rhs_evals,
        samples: stats.samples,
        wall_time_s: wall_s,
        simulation_time_s: t_sim.as_secs_f64(),
        logging_time_s: t_log.as_secs_f64(),
        paced_time_s: t_paced.as_secs_f64(),
        log_writer_time_s: t_writer.busy.as_secs_f64(),
        log_writer_cpu_s: t_writer.cpu.map(|c| c.as_secs_f64()),
        real_time_factor: if wall_s > 0.0 { stats.t / wall_s } else { f64::INFINITY },
        energy_initial_j: e0,
        energy_final_j: e1,
        energy_conserved: conserved,
        energy_drift: drift,
        energy_drift_max: drift_max,
        energy_balance: figures.balance(),
        performance: Performance { first_touch_s: stats.first_touch, ..figures.performance() },
    }
}

fn args_name(scenario: &Scenario) -> String {
    scenario.path.clone().unwrap_or_else(|| scenario.file.name.clone())
}

/// The human-readable summary.
fn render(s: &RunSummary) -> String {
    let mut rep = Report::default();
    rep.line("scenario", format!("{} ({})", s.name, s.scenario));
    let status = match &s.error {
        None => format!("ok: simulated {} s", num(s.t_end_s, 6)),
        Some(e) if s.status == "interrupted" => {
            format!("INTERRUPTED at t = {} s of {} s: {e}", num(s.t_end_s, 6), num(s.duration_s, 6))
        }
        Some(e) => format!("FAILED at t = {} s of {} s: {e}", num(s.t_end_s, 6), num(s.duration_s, 6)),
    };
    rep.line("result", status);
    rep.line(
        "integrator",
        format!(
            "{}: {} steps ({} rejected), {} RHS evaluations, {} samples",
            s.integrator, s.steps, s.rejected_steps, s.rhs_evals, s.samples
        ),
    );
    let paced = if s.paced_time_s > 0.0 {
        format!(", {} s waiting to hold the live view's pace", num(s.paced_time_s, 3))
    } else {
        String::new()
    };
    rep.line(
        "wall time",
        format!(
            "{} s ({} s simulating, {} s handing rows to the log writer{paced}; the writer thread {} s); \
             real-time factor {}",
            num(s.wall_time_s, 3),
            num(s.simulation_time_s, 3),
            num(s.logging_time_s, 3),
            num(s.log_writer_time_s, 3),
            num(s.real_time_factor, 3)
        ),
    );
    let b = &s.energy_balance;
    rep.line(
        "energy",
        match (s.energy_drift, s.energy_drift_max) {
            (Some(drift), Some(max)) => format!(
                "H = {} J -> {} J, drift {} (largest {})",
                num(s.energy_initial_j, 10),
                num(s.energy_final_j, 10),
                num(drift, 3),
                num(max, 3)
            ),
            _ => format!(
                "H = {} J -> {} J: change {} J = torque work {} J\n\
                 - dissipated: modal {} J, friction {} J, impacts {} J, contact {} J\n\
                 - stored in the contact {} J\n\
                 + residual {} J (largest |residual| {} J)",
                num(s.energy_initial_j, 10),
                num(s.energy_final_j, 10),
                num(b.energy_change_j, 6),
                num(b.work_torque_j, 6),
                num(b.dissipation_modal_j, 4),
                num(b.dissipation_friction_j, 4),
                num(b.dissipation_impact_j, 4),
                num(b.dissipation_contact_j, 4),
                num(b.contact_stored_j, 4),
                num(b.residual_j, 3),
                num(b.residual_max_j, 3)
            ),
        },
    );
    let p = &s.performance;
    let dash = || "-".to_string();
    let pair = |v: [f64; 2], digits| format!("{}, {}", num(v[0], digits), num(v[1], digits));
    rep.line(
        "tracking",
        p.theta_error_max_rad
            .map_or_else(dash, |e| format!("max |theta - theta*| over the last 20 %: {} rad", pair(e, 3))),
    );
    let opt = |x: Option<f64>, unit: &str| x.map_or_else(dash, |x| format!("{} {unit}", num(x, 4)));
    let mut contact = match (p.contact_time_s, p.normal_force_mean_n, p.normal_force_final_n) {
        (None, None, None) => dash(),
        (t, mean, last) => {
            format!("from t = {}; normal force mean {}, final {}", opt(t, "s"), opt(mean, "N"), opt(last, "N"))
        }
    };
    if p.gap_min_m.is_some() {
        contact.push_str(&format!(
            "\nfirst touch at t = {}; gap min {}; friction peak {}",
            opt(p.first_touch_s, "s"),
            opt(p.gap_min_m, "m"),
            opt(p.tangential_force_peak_n, "N")
        ));
    }
    rep.line("contact", contact);
    rep.line(
        "force error",
        match (p.lambda_error_mean, p.lambda_error_final) {
            (None, None) => dash(),
            (mean, last) => format!(
                "lambda - lambda*: mean |.| over contact {}, final {}",
                mean.map_or_else(dash, |m| format!("[{}]", pair(m, 3))),
                last.map_or_else(dash, |l| format!("[{}]", pair(l, 3)))
            ),
        },
    );
    rep.line(
        "deflection",
        format!(
            "tip |deflection| peak {} mm, final {} mm",
            num(1e3 * p.tip_deflection_peak_m, 4),
            num(1e3 * p.tip_deflection_final_m, 4)
        ),
    );
    rep.line("torques", format!("peak |tau1|, |tau2|: {} N m", pair(p.tau_peak_nm, 4)));
    let topics: Vec<String> = s.messages.iter().map(|(t, n)| format!("{t} {n}")).collect();
    rep.line("log", format!("{} ({} bytes)\n{}", s.log, s.log_bytes, topics.join(", ")));
    rep.render()
}

/// A one-line progress display on stderr, drawn only when stderr is a terminal.
struct Progress {
    enabled: bool,
    duration: f64,
    last: Option<Instant>,
    /// Characters of the last line drawn (to blank it out).
    width: usize,
}

impl Progress {
    fn new(duration: f64) -> Self {
        Self { enabled: io::stderr().is_terminal(), duration, last: None, width: 0 }
    }

    fn update(&mut self, t: f64) {
        if !self.enabled || self.last.is_some_and(|l| l.elapsed() < PROGRESS_EVERY) {
            return;
        }
        self.last = Some(Instant::now());
        let frac = (t / self.duration).clamp(0.0, 1.0);
        let width = 30;
        let filled = (frac * width as f64).round() as usize;
        let line = format!(
            "[{}{}] {:>3.0}%  t = {:.3} / {} s",
            "#".repeat(filled),
            " ".repeat(width - filled),
            100.0 * frac,
            t,
            self.duration
        );
        self.width = self.width.max(line.chars().count());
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

    /// A 3-row log by hand: t = 0, 1, 2 s, contact phase from the second row.
    fn log() -> Log {
        Log {
            modes: 1,
            t: vec![0.0, 1.0, 2.0],
            theta: vec![0.0, 0.0, 1.0, 1.0, 2.0, 0.5],
            theta_dot: vec![0.0; 6],
            q: vec![0.0; 3],
            q_dot: vec![0.0; 3],
            tip: vec![0.0; 6],
            tip_deflection: vec![0.001, -0.004, 0.002],
            strain_gauge_angle: vec![0.0; 3],
            link1_strain_gauge_angle: vec![0.0; 3],
            energy: vec![1.0; 3],
            tau: vec![1.0, -3.0, -2.0, 0.5, 0.0, 0.0],
            theta_desired: vec![0.0, 0.0, 1.5, 1.0, 2.25, 0.0],
            lambda: vec![0.0, 0.0, 0.5, 0.1, 0.75, -0.1],
            lambda_desired: vec![1.0, 0.0, 1.0, 0.0, 1.0, 0.0],
            phase: vec![Phase::Approach, Phase::Contact, Phase::Contact],
            in_contact: vec![false, true, true],
            normal_force: vec![0.0, 2.0, 4.0],
            radius_error: vec![0.0; 3],
            gap: vec![0.2, 0.0, -1e-9],
            tangential_force: vec![0.0, -0.5, 0.25],
            slip_speed: vec![0.0; 3],
            stick: vec![false; 3],
            ..Log::default()
        }
    }

    #[test]
    fn performance_with_controller_and_surface() {
        let p = Performance::of(&log(), true, true);
        // Last 20 % of [0, 2] s: t >= 1.6, the last row only.
        assert_eq!(p.theta_error_max_rad, Some([0.25, 0.5]));
        assert_eq!(p.contact_time_s, Some(1.0));
        assert_eq!(p.normal_force_mean_n, Some(3.0));
        assert_eq!(p.normal_force_final_n, Some(4.0));
        assert_eq!((p.gap_min_m, p.tangential_force_peak_n), (Some(-1e-9), Some(0.5)));
        assert_eq!(p.lambda_error_mean, Some([0.375, 0.1]));
        assert_eq!(p.lambda_error_final, Some([-0.25, -0.1]));
        assert_eq!(p.tip_deflection_peak_m, 0.004);
        assert_eq!(p.tip_deflection_final_m, 0.002);
        assert_eq!(p.tau_peak_nm, [2.0, 3.0]);
    }

    /// Row `i` of `log` as a log of its own.
    fn row(log: &Log, i: usize) -> Log {
        rows(log, i..i + 1)
    }

    /// Rows `r` of `log` as a log of their own (the balance's columns where the log
    /// has them).
    fn rows(log: &Log, r: std::ops::Range<usize>) -> Log {
        let n = log.modes;
        let one = |v: &[f64]| v.get(r.clone()).map_or(Vec::new(), <[f64]>::to_vec);
        let two = |v: &[f64]| v[2 * r.start..2 * r.end].to_vec();
        Log {
            modes: n,
            t: one(&log.t),
            theta: two(&log.theta),
            theta_dot: two(&log.theta_dot),
            q: log.q[n * r.start..n * r.end].to_vec(),
            q_dot: log.q_dot[n * r.start..n * r.end].to_vec(),
            tip: two(&log.tip),
            tip_deflection: one(&log.tip_deflection),
            strain_gauge_angle: one(&log.strain_gauge_angle),
            link1_strain_gauge_angle: one(&log.link1_strain_gauge_angle),
            energy: one(&log.energy),
            tau: two(&log.tau),
            theta_desired: two(&log.theta_desired),
            lambda: two(&log.lambda),
            lambda_desired: two(&log.lambda_desired),
            force_desired: one(&log.force_desired),
            phase: log.phase[r.clone()].to_vec(),
            in_contact: log.in_contact[r.clone()].to_vec(),
            normal_force: one(&log.normal_force),
            radius_error: one(&log.radius_error),
            gap: one(&log.gap),
            tangential_force: one(&log.tangential_force),
            slip_speed: one(&log.slip_speed),
            stick: log.stick[r.clone()].to_vec(),
            work_torque: one(&log.work_torque),
            dissipation_modal: one(&log.dissipation_modal),
            dissipation_friction: one(&log.dissipation_friction),
            dissipation_impact: one(&log.dissipation_impact),
            contact_potential: one(&log.contact_potential),
            dissipation_contact: one(&log.dissipation_contact),
            residual: one(&log.residual),
            ..Log::default()
        }
    }

    /// The energy drift of a whole `log` as `flexarm run` computed it before it
    /// streamed (E = H plus the spring energy): (final, largest).
    fn whole_log_drift(log: &Log) -> (f64, f64) {
        let total = |i: usize| log.energy[i] + log.contact_potential.get(i).copied().unwrap_or(0.0);
        let t0 = total(0);
        let scale = if t0 != 0.0 { t0.abs() } else { 1.0 };
        let max = (0..log.len()).map(|i| (total(i) - t0).abs() / scale).fold(0.0, f64::max);
        ((total(log.len() - 1) - t0) / scale, max)
    }

    #[test]
    fn the_energy_balance_and_drift_fed_row_by_row_equal_the_whole_logs() {
        let mut l = log();
        l.energy = vec![2.0, 1.5, 1.25];
        l.work_torque = vec![0.0, 0.1, 0.3];
        l.dissipation_modal = vec![0.0, 0.2, 0.5];
        l.dissipation_friction = vec![0.0, 0.05, 0.125];
        l.dissipation_impact = vec![0.0, 0.25, 0.25];
        l.contact_potential = vec![0.5, 0.75, 0.625];
        l.dissipation_contact = vec![0.0, 0.01, 0.02];
        l.residual = vec![0.0, -3e-9, 1e-9];
        let mut f = Figures::new(true, true);
        for i in 0..l.len() {
            f.add(&row(&l, i));
        }
        let b = f.balance();
        assert_eq!(b, Balance::of(&l));
        assert_eq!((b.energy_change_j, b.contact_stored_j, b.residual_j, b.residual_max_j), (-0.75, 0.125, 1e-9, 3e-9));
        assert_eq!(f.drift(), Some(whole_log_drift(&l)));
        // In two pieces, as the run streams them: the same, to the bit.
        let mut g = Figures::new(true, true);
        g.add(&rows(&l, 0..1));
        g.add(&rows(&l, 1..3));
        assert_eq!((g.balance(), g.drift()), (b, f.drift()));
        assert_eq!(g.performance(), f.performance());
        // A log without the balance's columns (read back from an older file): zeros.
        let mut h = Figures::new(false, false);
        h.add(&log());
        assert_eq!(h.balance(), Balance::default());
        assert_eq!(Figures::new(false, false).drift(), None);
    }

    #[test]
    fn figures_fed_row_by_row_equal_the_whole_logs() {
        // A tracking error that falls, rises and falls again: the tail's maximum
        // comes from the queue of later maxima.
        let mut l = log();
        l.theta = vec![0.0, 0.0, 3.0, 1.0, 2.0, 0.5];
        for (c, s) in [(true, true), (true, false), (false, true), (false, false)] {
            let mut f = Figures::new(c, s);
            for i in 0..l.len() {
                f.add(&row(&l, i));
            }
            assert_eq!(f.performance(), Performance::of(&l, c, s), "controller {c}, surface {s}");
            assert_eq!((f.energy_first, f.energy_last, f.rows), (1.0, 1.0, 3));
        }
        // Over the last 20 % (t >= 1.6 s): the last row's error alone.
        assert_eq!(Performance::of(&l, true, true).theta_error_max_rad, Some([0.25, 0.5]));
    }

    #[test]
    fn performance_without_controller_or_surface_has_no_tracking_or_force() {
        let p = Performance::of(&log(), false, false);
        assert_eq!(
            (p.theta_error_max_rad, p.contact_time_s, p.normal_force_mean_n, p.lambda_error_final),
            (None, None, None, None)
        );
        assert_eq!(p.tau_peak_nm, [2.0, 3.0]);
        // A surface the tip never touched: a final force, no mean.
        let mut l = log();
        l.in_contact = vec![false; 3];
        let p = Performance::of(&l, false, true);
        assert_eq!((p.normal_force_mean_n, p.normal_force_final_n), (None, Some(4.0)));
        assert_eq!(Performance::of(&log(), false, false).gap_min_m, None);
        assert_eq!(Performance::of(&Log::default(), true, true), Performance::default());
    }
}
