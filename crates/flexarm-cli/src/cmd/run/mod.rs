//! `flexarm run SCENARIO [-o LOG.mcap] [--json] [--force]`: simulates a scenario and
//! writes its MCAP log (`flexarm_log::write`).
//!
//! The log is streamed: the simulator's rows are handed to the writer thread
//! (`flexarm_log::LogThread`) every 20 ms of wall time or 256 rows and written to
//! `LOG.mcap.partial`, then dropped, so that memory stays bounded whatever the
//! duration (the summary's figures are accumulated row by row by the core's
//! accumulators, `flexarm_core::metrics`: the run renders them). The file is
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
use crate::output;
use flexarm_core::control::external::TorqueSchedule;
use flexarm_core::control::registry;
use flexarm_core::control::ControllerKind;
use flexarm_core::sim::Simulator;
use flexarm_core::error::Time;
use flexarm_core::Scenario;
use flexarm_log::{Compression, Encoding, HandOver, LogThread, LogWriter};
use std::fs::File;
use std::io::{self, BufWriter, Cursor, Seek, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

mod files;
mod progress;
mod summary;

use files::{Sink, Target, TorqueRecorder};
use progress::{Pacing, Progress};
use summary::{render, summarise, Figures, Stop, Times};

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
    /// Run with the law `flexarm serve-controller` serves at this UDP address
    /// instead of the scenario's own (docs/network.md).
    #[arg(long, value_name = "ADDR:PORT", value_parser = crate::cmd::remote::parse_remote, conflicts_with = "torques")]
    pub remote_controller: Option<std::net::SocketAddr>,
    /// With --remote-controller: the wait for each answer, ms; a period without
    /// one holds zero torque, and the summary counts it.
    #[arg(long, value_name = "MS", default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=60_000), requires = "remote_controller")]
    pub timeout_ms: u64,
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
    let mut figures = Figures::new(&scenario);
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
    let drain = |figures: &mut Figures, log: &mut LogThread<Sink>, sim: &mut Simulator, now: Instant, all: bool| {
        if all || log.batch_ready(sim, now) {
            figures.add_rows(sim);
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
        // The contact trace of the lift-off figures: at the start, then at the end
        // of every control period.
        figures.add_contact(&sim);
        drain(&mut figures, &mut log, &mut sim, Instant::now(), true);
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
            figures.add_contact(&sim);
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
            drain(&mut figures, &mut log, &mut sim, t2, false);
            t_log += t2.elapsed();
            if let Err(e) = stepped {
                failure = Some(e.to_string());
                break;
            }
            progress.update(sim.t());
        }
    }
    progress.clear();
    // A remote law's peer stops with the run; its counts close the log.
    crate::cmd::remote::end(&sim);
    if let Some(meta) = crate::cmd::remote::log_metadata(&sim) {
        log.add_closing_metadata("remote_controller", meta);
    }
    // The writer finishes what was handed over (also after an interruption).
    let t0 = Instant::now();
    drain(&mut figures, &mut log, &mut sim, t0, true);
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
            summary.scenario,
            Time(summary.t_end_s),
            summary.log
        ))),
        Stop::Interrupted(sig) => Err(CliError::Interrupted {
            message: format!(
                "{}: interrupted by {} at t = {} s of {} s (log up to then written to {})",
                summary.scenario,
                sig.name(),
                Time(summary.t_end_s),
                Time(summary.duration_s),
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
    if let Some(peer) = args.remote_controller {
        return crate::cmd::remote::simulator(scenario, peer, args.timeout_ms);
    }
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
                    "{}: its last row (t = {t_last} s) holds tau = ({}, {}) N m to the end of the run (t = {} s)",
                    path.display(),
                    tau[0],
                    tau[1],
                    Time(t_end)
                ));
            }
            Ok(Simulator::with_controller(scenario, registry::external_playback(scenario, schedule))?)
        }
    }
}

