//! The controller's end of the loop (`flexarm serve-controller`): the scenario's
//! law, built through the registry as `flexarm run` builds it, answering each
//! sensor packet with a torque packet and each report request with its report.
//!
//! One session at a time: the first hello opens it (and its sender is the peer);
//! datagrams from anywhere else are dropped and counted (`foreign`), and so are
//! malformed ones (`bad`) and samples not newer than the last one answered
//! (`stale`). The loop stops on the peer's end packet, on the caller's stop flag
//! (Ctrl-C), after `max_idle` without a datagram from the peer, or when the law
//! fails (an error or non-finite torques); it then sends its own end packet to
//! the peer, so that the simulator stops too.

use crate::packet::{decode_into, encode_into, Kind, MAX_PACKET, MAX_VALUES, REPORT_LEN, SENSOR_EXTRA};
use crate::remote::report_values;
use crate::Counts;
use flexarm_core::control::{registry, Controller, Sensors};
use flexarm_core::error::Error;
use flexarm_core::model::Model;
use flexarm_core::Scenario;
use std::io::{self, ErrorKind};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// How the loop runs.
#[derive(Clone, Copy, Debug)]
pub struct ServeOptions {
    /// Stop after this long without a datagram from the peer (before the first
    /// hello: from anyone). `None`: wait for ever (until Ctrl-C or the end packet).
    pub max_idle: Option<Duration>,
    /// How often the stop flag is polled while no datagram comes.
    pub poll: Duration,
}

impl Default for ServeOptions {
    fn default() -> Self {
        Self { max_idle: None, poll: Duration::from_millis(50) }
    }
}

/// Why the loop stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum ServeStop {
    /// The peer sent its end packet.
    PeerEnded,
    /// The stop flag (Ctrl-C, SIGTERM).
    Stopped,
    /// `max_idle` passed without a datagram.
    Idle,
    /// The law failed at a sample: the message.
    LawFailed(String),
}

/// What a served session did.
#[derive(Clone, Debug, PartialEq)]
pub struct ServeSummary {
    /// Why it stopped.
    pub stop: ServeStop,
    /// The session's peer (the simulator), if a hello came.
    pub peer: Option<SocketAddr>,
    /// The packets answered and dropped.
    pub counts: Counts,
    /// The time of the last sample answered, s.
    pub t_last: f64,
}

/// Serves the law of `scenario` on `socket` until the peer's end, `stop()`, the
/// idle limit or the law's failure (see the module's documentation):
/// [`ServedLaw::new`], then [`ServedLaw::serve`].
pub fn serve(socket: &UdpSocket, scenario: &Scenario, options: &ServeOptions, stop: &dyn Fn() -> bool) -> Result<ServeSummary, Error> {
    ServedLaw::new(scenario)?.serve(socket, options, stop)
}

/// A scenario's law, built and ready to serve.
#[derive(Clone, Debug)]
pub struct ServedLaw {
    model: Model,
    /// The law in its initial state (each session starts from a copy).
    initial: Box<dyn Controller>,
    period: f64,
}

impl ServedLaw {
    /// Builds the law of `scenario` through the registry, as `flexarm run` does. An
    /// error for a law that cannot be served: one that takes its torques from the
    /// caller (`external`), a continuous-time one (`controller.rate_hz = 0`), a
    /// model too large for a packet.
    pub fn new(scenario: &Scenario) -> Result<Self, Error> {
        let ex = &scenario.experiment;
        if ex.controller.rate_hz <= 0.0 {
            return Err(scenario
                .error_at("controller.rate_hz", "must be > 0 for a served law: the loop exchanges one packet per control period")
                .into());
        }
        let model = scenario.model()?;
        let initial = registry::from_scenario(scenario, &model, ex.surface.map(|s| s.surface))?;
        if initial.takes_commands() {
            return Err(scenario
                .error_at("controller.kind", format!("\"{}\" takes its torques from the caller: there is no law to serve", initial.name()))
                .into());
        }
        let d = model.dof();
        if 2 * d + SENSOR_EXTRA > MAX_VALUES {
            return Err(Error::InvalidArgument(format!("a model of {d} coordinates does not fit a sensor packet")));
        }
        Ok(Self { model, initial, period: ex.clock.period })
    }

    /// The law's name.
    pub fn name(&self) -> &str {
        self.initial.name()
    }

    /// Serves one session on `socket` (see the module's documentation).
    pub fn serve(&self, socket: &UdpSocket, options: &ServeOptions, stop: &dyn Fn() -> bool) -> Result<ServeSummary, Error> {
        let (model, initial, period) = (&self.model, &self.initial, self.period);
        let d = model.dof();
        let io_err = |e: io::Error| Error::InvalidArgument(format!("the controller's socket: {e}"));
        socket.set_read_timeout(Some(options.poll)).map_err(io_err)?;

        let mut law: Box<dyn Controller> = initial.clone();
        let mut counts = Counts::default();
        let mut peer: Option<SocketAddr> = None;
        let mut last_seq = 0u64;
        let mut t_last = f64::NAN;
        let mut last_heard = Instant::now();
        let mut rx = [0u8; MAX_PACKET];
        let mut tx = [0u8; MAX_PACKET];
        let mut v = [0.0; MAX_VALUES];
        let send = |tx: &mut [u8], to: SocketAddr, kind: Kind, seq: u64, t: f64, values: &[f64]| {
            let len = encode_into(tx, kind, seq, t, values);
            // A send that fails (the peer gone) is the peer's loss: it times out.
            let _ = socket.send_to(&tx[..len], to);
        };
        let finish = |stop: ServeStop, peer: Option<SocketAddr>, counts: Counts, t_last: f64, tx: &mut [u8]| {
            if let (Some(p), false) = (peer, stop == ServeStop::PeerEnded) {
                let len = encode_into(tx, Kind::End, 0, 0.0, &[]);
                let _ = socket.send_to(&tx[..len], p);
            }
            Ok(ServeSummary { stop, peer, counts, t_last })
        };
        loop {
            if stop() {
                return finish(ServeStop::Stopped, peer, counts, t_last, &mut tx);
            }
            if options.max_idle.is_some_and(|m| last_heard.elapsed() >= m) {
                return finish(ServeStop::Idle, peer, counts, t_last, &mut tx);
            }
            let (n, from) = match socket.recv_from(&mut rx) {
                Ok(x) => x,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => continue,
                // An ICMP port unreachable of an earlier send (a peer gone).
                Err(e) if matches!(e.kind(), ErrorKind::ConnectionRefused | ErrorKind::ConnectionReset) => continue,
                Err(e) => return Err(io_err(e)),
            };
            if peer.is_some_and(|p| p != from) {
                counts.foreign += 1;
                continue;
            }
            let h = match decode_into(&rx[..n], &mut v) {
                Ok(h) => h,
                Err(_) => {
                    counts.bad += 1;
                    continue;
                }
            };
            match h.kind {
                Kind::Hello if h.count == 2 => {
                    if peer.is_none() {
                        // The session opens: the law from its initial state.
                        law = initial.clone();
                        peer = Some(from);
                    }
                    last_heard = Instant::now();
                    send(&mut tx, from, Kind::Welcome, h.seq, 0.0, &[d as f64, period]);
                }
                Kind::End if peer.is_some() => return finish(ServeStop::PeerEnded, peer, counts, t_last, &mut tx),
                Kind::Sensors | Kind::ReportRequest if peer.is_none() => counts.foreign += 1,
                Kind::Sensors if h.count == 2 * d + SENSOR_EXTRA => {
                    last_heard = Instant::now();
                    if h.seq <= last_seq {
                        counts.stale += 1;
                        continue;
                    }
                    let (a, rest) = v[1..].split_at(d);
                    let (a_dot, rest) = rest.split_at(d);
                    let in_contact = match rest[6] {
                        0.0 => false,
                        1.0 => true,
                        _ => {
                            counts.bad += 1;
                            continue;
                        }
                    };
                    let s = Sensors {
                        t: h.t,
                        a,
                        a_dot,
                        tip: [rest[0], rest[1]],
                        tip_deflection: rest[2],
                        strain_gauge_angle: rest[3],
                        link1_strain_gauge_angle: rest[4],
                        normal_force: rest[5],
                        in_contact,
                    };
                    let dt = v[0];
                    last_seq = h.seq;
                    let tau = match law.sample(model, &s, dt) {
                        Ok(tau) if tau[0].is_finite() && tau[1].is_finite() => tau,
                        Ok(tau) => {
                            let m = format!("the {} law returned non-finite torques [{}, {}] at t = {} s", law.name(), tau[0], tau[1], h.t);
                            return finish(ServeStop::LawFailed(m), peer, counts, t_last, &mut tx);
                        }
                        Err(e) => return finish(ServeStop::LawFailed(format!("at t = {} s: {e}", h.t)), peer, counts, t_last, &mut tx),
                    };
                    counts.samples += 1;
                    t_last = h.t;
                    send(&mut tx, from, Kind::Torque, h.seq, h.t, &tau);
                }
                Kind::ReportRequest if h.count == d => {
                    last_heard = Instant::now();
                    if h.seq <= last_seq {
                        counts.stale += 1;
                        continue;
                    }
                    last_seq = h.seq;
                    let r = law.report(model, h.t, &v[..d]);
                    counts.reports += 1;
                    let values: [f64; REPORT_LEN] = report_values(&r);
                    send(&mut tx, from, Kind::Report, h.seq, h.t, &values);
                }
                _ => counts.bad += 1,
            }
        }
    }
}
