//! The lockstep network loop on the command line (docs/network.md):
//! `flexarm serve-controller SCENARIO [--bind ADDR[:PORT]] [--max-idle S] [--json]`
//! serves the scenario's law over UDP (`flexarm_net::serve`), and `flexarm run
//! SCENARIO --remote-controller ADDR:PORT [--timeout-ms MS]` runs the simulator with
//! that law in the loop (`flexarm_net::RemoteController`); this module holds the
//! few pieces `run` calls.

use crate::error::CliError;
use crate::interrupt::Interrupt;
use crate::output::{self, num, Report};
use flexarm_core::sim::Simulator;
use flexarm_core::Scenario;
use flexarm_net::{Counts, RemoteController, ServeOptions, ServeStop, ServedLaw};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{self, Write};
use std::net::{IpAddr, SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `flexarm serve-controller`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML): its `[controller]` is the law served, and the
    /// simulator's end must run the same model and control period.
    pub scenario: PathBuf,
    /// The UDP address to listen on, `IP:PORT` or `IP` (port 0 or none: any free
    /// port, printed on stderr). 127.0.0.1: this machine only; another interface
    /// only when given.
    #[arg(long, value_name = "ADDR[:PORT]", default_value = "127.0.0.1:0", value_parser = parse_bind)]
    pub bind: SocketAddr,
    /// Stop after this many seconds without a packet from the simulator (before
    /// the first: from anyone) [default: wait until Ctrl-C or the simulator's end].
    #[arg(long, value_name = "SECONDS", value_parser = parse_idle)]
    pub max_idle: Option<f64>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `--bind`: `IP:PORT` or `IP`.
fn parse_bind(s: &str) -> Result<SocketAddr, String> {
    s.parse::<SocketAddr>().or_else(|_| s.parse::<IpAddr>().map(|ip| SocketAddr::new(ip, 0))).map_err(|_| {
        format!("must be IP:PORT or IP of this host (127.0.0.1:5700; 127.0.0.1: this machine only, port 0: any free port), got \"{s}\"")
    })
}

/// `--max-idle`: a finite number of seconds > 0.
fn parse_idle(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("must be a finite number of seconds > 0, got \"{s}\"")),
    }
}

/// `--remote-controller`: `HOST:PORT`, resolved (the first address).
pub fn parse_remote(s: &str) -> Result<SocketAddr, String> {
    let bad = || format!("must be the ADDR:PORT `flexarm serve-controller` prints (127.0.0.1:5700), got \"{s}\"");
    s.to_socket_addrs().map_err(|_| bad())?.next().ok_or_else(bad)
}

/// The summary `serve-controller` prints (and serialises for `--json`).
#[derive(Debug, Serialize)]
struct ServeReport {
    scenario: String,
    /// The law served.
    controller: String,
    /// The address served on.
    address: String,
    /// `"peer_ended"`, `"interrupted"`, `"idle"` or `"law_failed"`.
    status: &'static str,
    /// The law's failure, when `status = "law_failed"`.
    error: Option<String>,
    /// The simulator's address, if one said hello.
    peer: Option<String>,
    /// The time of the last sample answered, s (null: none).
    t_last_s: Option<f64>,
    #[serde(flatten)]
    counts: Counts,
}

/// Runs `flexarm serve-controller`.
pub fn serve(args: &Args) -> Result<(), CliError> {
    let scenario = Scenario::load(&args.scenario)?;
    let name = scenario.path.clone().unwrap_or_else(|| scenario.file.name.clone());
    let socket = UdpSocket::bind(args.bind).map_err(|e| CliError::Input(format!("--bind {}: cannot listen there: {e}", args.bind)))?;
    let address = socket.local_addr()?;
    // Built before the address is announced: a refused scenario never looks served.
    let law = ServedLaw::new(&scenario)?;
    let interrupt = Interrupt::install()
        .map_err(|e| CliError::Output(io::Error::other(format!("cannot install the signal handlers: {e}"))))?;
    let options = ServeOptions { max_idle: args.max_idle.map(Duration::from_secs_f64), ..ServeOptions::default() };
    let kind = scenario.experiment.controller.kind;
    let _ = writeln!(
        io::stderr(),
        "serve-controller: serving the {} law of {name} on udp://{address}; run: flexarm run {name} --remote-controller {address}",
        law.name()
    );
    let summary = law
        .serve(&socket, &options, &|| interrupt.received().is_some())
        .map_err(|e| CliError::Output(io::Error::other(e.to_string())))?;
    let (status, error) = match &summary.stop {
        ServeStop::PeerEnded => ("peer_ended", None),
        ServeStop::Stopped => ("interrupted", None),
        ServeStop::Idle => ("idle", None),
        ServeStop::LawFailed(m) => ("law_failed", Some(m.clone())),
    };
    let report = ServeReport {
        scenario: name.clone(),
        controller: kind.to_string(),
        address: address.to_string(),
        status,
        error: error.clone(),
        peer: summary.peer.map(|p| p.to_string()),
        t_last_s: summary.t_last.is_finite().then_some(summary.t_last),
        counts: summary.counts,
    };
    if args.json {
        output::print_json(&report)?;
    } else {
        let mut rep = Report::default();
        rep.line("scenario", format!("{} ({kind} law) on udp://{address}", report.scenario));
        let why = match &summary.stop {
            ServeStop::PeerEnded => "the simulator ended the session".to_string(),
            ServeStop::Stopped => "interrupted".to_string(),
            ServeStop::Idle => format!("no packet for {} s (--max-idle)", args.max_idle.unwrap_or(0.0)),
            ServeStop::LawFailed(m) => format!("the law failed: {m}"),
        };
        rep.line("stopped", why);
        rep.line("peer", report.peer.clone().unwrap_or_else(|| "none".into()));
        rep.line("answered", format!("{} samples, {} reports", report.counts.samples, report.counts.reports));
        rep.line("dropped", dropped(&report.counts));
        output::print(&rep.render())?;
    }
    match (summary.stop, interrupt.received()) {
        (ServeStop::LawFailed(m), _) => Err(CliError::Simulation(format!("{name}: the served law failed {m}"))),
        (ServeStop::Stopped, Some(sig)) => Err(CliError::Interrupted {
            message: format!("{name}: serve-controller interrupted by {}", sig.name()),
            code: sig.exit_code(),
        }),
        _ => Ok(()),
    }
}

/// The dropped datagrams, in words.
fn dropped(c: &Counts) -> String {
    format!("{} malformed, {} stale, {} from another address", c.bad, c.stale, c.foreign)
}

/// `flexarm run --remote-controller`: the simulator of `scenario` with the law
/// served at `peer`, answers awaited `timeout_ms` at most.
pub fn simulator(scenario: &Scenario, peer: SocketAddr, timeout_ms: u64) -> Result<Simulator, CliError> {
    let ex = &scenario.experiment;
    let name = scenario.path.clone().unwrap_or_else(|| scenario.file.name.clone());
    if ex.controller.rate_hz <= 0.0 {
        return Err(CliError::Input(format!(
            "{name}: --remote-controller needs controller.rate_hz > 0 (one packet per control period), got {}",
            ex.controller.rate_hz
        )));
    }
    let model = scenario.model()?;
    let law = RemoteController::connect(peer, model.dof(), ex.clock.period, Duration::from_millis(timeout_ms))
        .map_err(|e| CliError::Input(format!("--remote-controller {peer}: {e}")))?;
    Ok(Simulator::with_controller(scenario, Box::new(law))?)
}

/// The remote law of `sim`, if it runs one.
fn remote(sim: &Simulator) -> Option<&RemoteController> {
    sim.controller().as_any().downcast_ref::<RemoteController>()
}

/// Tells the remote controller, if any, that the run is over (its end packet).
pub fn end(sim: &Simulator) {
    if let Some(r) = remote(sim) {
        r.end();
    }
}

/// The run summary's `remote_controller` (null without one).
#[derive(Debug, Serialize)]
pub struct RemoteSummary {
    /// The controller's address.
    pub address: String,
    /// The wait for each answer, ms.
    pub timeout_ms: f64,
    /// The safe torque held over a period without an answer, N m.
    pub safe_torque: [f64; 2],
    /// The counts (`flexarm_net::Counts`).
    #[serde(flatten)]
    pub counts: Counts,
}

/// The summary of `sim`'s remote law, if it runs one.
pub fn summary(sim: &Simulator) -> Option<RemoteSummary> {
    remote(sim).map(|r| RemoteSummary {
        address: r.peer().to_string(),
        timeout_ms: r.timeout().as_secs_f64() * 1e3,
        safe_torque: flexarm_net::SAFE_TORQUE,
        counts: r.counts(),
    })
}

/// The summary's line for `s`.
pub fn render(s: &RemoteSummary, rep: &mut Report) {
    let c = &s.counts;
    let missed = if c.timeouts > 0 {
        format!("{} SAMPLES UNANSWERED within {} ms: zero torque held over them", c.timeouts, num(s.timeout_ms, 3))
    } else {
        format!("every sample answered within {} ms", num(s.timeout_ms, 3))
    };
    rep.line(
        "remote law",
        format!(
            "{}: {} samples, {missed}; {} reports ({} unanswered); dropped {}",
            s.address,
            c.samples,
            c.reports,
            c.report_timeouts,
            dropped(c)
        ),
    );
}

/// The log's `remote_controller` metadata record of `sim`'s remote law, if any.
pub fn log_metadata(sim: &Simulator) -> Option<BTreeMap<String, String>> {
    let s = summary(sim)?;
    let c = s.counts;
    let mut m = BTreeMap::new();
    m.insert("address".to_string(), s.address);
    m.insert("timeout_ms".to_string(), s.timeout_ms.to_string());
    m.insert("safe_torque".to_string(), "0 0".to_string());
    for (k, v) in [
        ("samples", c.samples),
        ("timeouts", c.timeouts),
        ("reports", c.reports),
        ("report_timeouts", c.report_timeouts),
        ("bad", c.bad),
        ("stale", c.stale),
    ] {
        m.insert(k.to_string(), v.to_string());
    }
    Some(m)
}
