//! The simulator's end of the loop: a law that sends each sensor sample to a
//! controller served elsewhere (`flexarm serve-controller`) and holds the torques it
//! answers.
//!
//! One request in flight: a sample is sent, and the law waits for the answer with
//! the same sequence number, at most [`RemoteController::timeout`]. Meanwhile it
//! drops and counts every other datagram ([`Counts`]): malformed ones (`bad`) and
//! answers to earlier requests (`stale`: an answer that came too late). Without an
//! answer in time the period holds [`SAFE_TORQUE`] (zero) and counts a timeout.
//! The log's references come from the served law too, one report request per
//! logged row; unanswered, the row logs the defaults of a law without references
//! (zeros, phase free, no force set point) and counts a report timeout.
//!
//! The socket is connected to the controller's address, so the system drops
//! datagrams from anywhere else. A controller that stops sends an end packet: the
//! next sample is then an error (the run stops, its log closed); this end sends
//! its own when [`RemoteController::end`] is called or its last copy is dropped.

use crate::packet::{decode_into, encode_into, Kind, MAX_PACKET, MAX_VALUES, REPORT_LEN, SENSOR_EXTRA};
use crate::{Counts, SAFE_TORQUE};
use flexarm_core::control::{Controller, LambdaForm, Phase, Report, Sensors};
use flexarm_core::error::Error;
use flexarm_core::model::Model;
use std::io::{self, ErrorKind};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The default wait for an answer: 100 ms, a hundred periods of the paper's 1 kHz
/// loop (a loopback round trip takes tens of microseconds, docs/performance.md);
/// a tighter loop sets its own (`--timeout-ms`).
pub const DEFAULT_TIMEOUT: Duration = Duration::from_millis(100);

/// How long [`RemoteController::connect`] waits for the controller's welcome,
/// in all (the hello is sent again every [`HELLO_EVERY`]).
pub const HELLO_WAIT: Duration = Duration::from_secs(5);
/// Between two hellos.
const HELLO_EVERY: Duration = Duration::from_millis(200);

/// Why the loop could not start.
#[derive(Debug)]
pub enum ConnectError {
    /// A socket operation failed.
    Io(io::Error),
    /// No welcome within [`HELLO_WAIT`].
    NoAnswer(SocketAddr, Duration),
    /// The system says nothing listens at the address (its port is closed).
    Refused(SocketAddr),
    /// The controller's scenario has another model size or control period.
    Mismatch(String),
}

impl std::fmt::Display for ConnectError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConnectError::Io(e) => write!(f, "{e}"),
            ConnectError::NoAnswer(addr, wait) => write!(
                f,
                "no controller answered at {addr} within {} s (is `flexarm serve-controller` running there?)",
                wait.as_secs_f64()
            ),
            ConnectError::Refused(addr) => write!(
                f,
                "no controller answered at {addr}: nothing listens on that port (start `flexarm serve-controller` there first)"
            ),
            ConnectError::Mismatch(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for ConnectError {}

impl From<io::Error> for ConnectError {
    fn from(e: io::Error) -> Self {
        ConnectError::Io(e)
    }
}

/// The counters, shared by every copy of the law.
#[derive(Debug, Default)]
struct AtomicCounts {
    samples: AtomicU64,
    timeouts: AtomicU64,
    reports: AtomicU64,
    report_timeouts: AtomicU64,
    bad: AtomicU64,
    stale: AtomicU64,
}

fn bump(c: &AtomicU64) {
    c.fetch_add(1, Ordering::Relaxed);
}

/// The session: the connected socket and what it has seen.
#[derive(Debug)]
struct Link {
    socket: UdpSocket,
    peer: SocketAddr,
    timeout: Duration,
    seq: AtomicU64,
    counts: AtomicCounts,
    /// The controller has sent its end packet.
    peer_ended: AtomicBool,
    /// This end has sent its own.
    ended: AtomicBool,
    /// Held over an exchange: one request in flight, also for a copy of the law
    /// (a report is asked through `&self`).
    rx: Mutex<()>,
}

impl Drop for Link {
    fn drop(&mut self) {
        self.send_end();
    }
}

/// What came back for one request.
enum Answer {
    /// The answer, its values in the buffer given.
    Values,
    /// Nothing in time.
    Timeout,
    /// The peer's end packet.
    Ended,
    /// The system says nothing listens on the peer's port (an ICMP port
    /// unreachable).
    Refused,
}

impl Link {
    fn send_end(&self) {
        if !self.ended.swap(true, Ordering::Relaxed) && !self.peer_ended.load(Ordering::Relaxed) {
            let mut buf = [0u8; MAX_PACKET];
            let len = encode_into(&mut buf, Kind::End, self.seq.load(Ordering::Relaxed) + 1, 0.0, &[]);
            let _ = self.socket.send(&buf[..len]);
        }
    }

    /// After the system's "port unreachable": [`Answer::Ended`] if the peer's end
    /// packet is among the datagrams still queued, else [`Answer::Refused`].
    fn after_refusal(&self, buf: &mut [u8], out: &mut [f64]) -> io::Result<Answer> {
        self.socket.set_nonblocking(true)?;
        let mut answer = Answer::Refused;
        loop {
            match self.socket.recv(buf) {
                Ok(n) => {
                    if decode_into(&buf[..n], out).is_ok_and(|h| h.kind == Kind::End) {
                        self.peer_ended.store(true, Ordering::Relaxed);
                        answer = Answer::Ended;
                        break;
                    }
                }
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => {}
                Err(_) => break,
            }
        }
        self.socket.set_nonblocking(false)?;
        Ok(answer)
    }

    /// Sends a request of `kind` with `values` at time `t` and waits for the answer
    /// of kind `want` with the same sequence number and `want_len` values, into
    /// `out`. Other datagrams are dropped and counted.
    fn exchange(&self, kind: Kind, t: f64, values: &[f64], want: Kind, want_len: usize, out: &mut [f64]) -> io::Result<Answer> {
        let _guard = self.rx.lock().unwrap_or_else(|p| p.into_inner());
        let seq = self.seq.fetch_add(1, Ordering::Relaxed) + 1;
        let mut buf = [0u8; MAX_PACKET];
        let len = encode_into(&mut buf, kind, seq, t, values);
        let deadline = Instant::now() + self.timeout;
        match self.socket.send(&buf[..len]) {
            Ok(_) => {}
            // The controller's port unreachable (an ICMP to an earlier datagram).
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => return Ok(Answer::Refused),
            Err(e) => return Err(e),
        }
        loop {
            let now = Instant::now();
            if now >= deadline {
                return Ok(Answer::Timeout);
            }
            self.socket.set_read_timeout(Some(deadline - now))?;
            let n = match self.socket.recv(&mut buf) {
                Ok(n) => n,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => continue,
                // Nothing listens on the controller's port (it stopped, was killed,
                // or never started): no answer will come; its end packet, if it
                // sent one, may still wait behind the error.
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => return self.after_refusal(&mut buf, out),
                Err(e) => return Err(e),
            };
            let h = match decode_into(&buf[..n], out) {
                Ok(h) => h,
                Err(_) => {
                    bump(&self.counts.bad);
                    continue;
                }
            };
            if h.kind == Kind::End {
                self.peer_ended.store(true, Ordering::Relaxed);
                return Ok(Answer::Ended);
            }
            if h.seq < seq && matches!(h.kind, Kind::Torque | Kind::Report) {
                bump(&self.counts.stale);
                continue;
            }
            if h.kind != want || h.seq != seq || h.count != want_len {
                bump(&self.counts.bad);
                continue;
            }
            return Ok(Answer::Values);
        }
    }
}

/// A law served elsewhere, reached over UDP (see the module's documentation).
/// Copies share the session and its counts.
#[derive(Clone, Debug)]
pub struct RemoteController {
    link: Arc<Link>,
}

impl RemoteController {
    /// Opens a session with the controller at `peer` for a model of `dof`
    /// coordinates sampled every `period` s: binds an ephemeral port (on 127.0.0.1
    /// for a loopback peer, on every interface otherwise), sends hellos until the
    /// welcome comes (at most [`HELLO_WAIT`]) and checks that the controller's
    /// scenario has the same model size and period. Answers are awaited `timeout`
    /// at most.
    pub fn connect(peer: SocketAddr, dof: usize, period: f64, timeout: Duration) -> Result<Self, ConnectError> {
        if 2 * dof + SENSOR_EXTRA > MAX_VALUES {
            return Err(ConnectError::Mismatch(format!(
                "a model of {dof} coordinates does not fit a sensor packet (at most {} coordinates)",
                (MAX_VALUES - SENSOR_EXTRA) / 2
            )));
        }
        let local: SocketAddr = match (peer.ip().is_loopback(), peer) {
            (true, SocketAddr::V4(_)) => "127.0.0.1:0".parse().expect("an address"),
            (true, SocketAddr::V6(_)) => "[::1]:0".parse().expect("an address"),
            (false, SocketAddr::V4(_)) => "0.0.0.0:0".parse().expect("an address"),
            (false, SocketAddr::V6(_)) => "[::]:0".parse().expect("an address"),
        };
        let socket = UdpSocket::bind(local)?;
        socket.connect(peer)?;
        let link = Link {
            socket,
            peer,
            timeout: HELLO_EVERY,
            seq: AtomicU64::new(0),
            counts: AtomicCounts::default(),
            peer_ended: AtomicBool::new(false),
            ended: AtomicBool::new(false),
            rx: Mutex::new(()),
        };
        let started = Instant::now();
        let mut out = [0.0; MAX_VALUES];
        loop {
            match link.exchange(Kind::Hello, 0.0, &[dof as f64, period], Kind::Welcome, 2, &mut out)? {
                Answer::Values => break,
                Answer::Ended => return Err(ConnectError::Mismatch(format!("the controller at {peer} ended the session at once"))),
                Answer::Refused => return Err(ConnectError::Refused(peer)),
                Answer::Timeout if started.elapsed() >= HELLO_WAIT => return Err(ConnectError::NoAnswer(peer, HELLO_WAIT)),
                Answer::Timeout => {}
            }
        }
        let (their_dof, their_period) = (out[0], out[1]);
        if their_dof != dof as f64 || their_period.to_bits() != period.to_bits() {
            return Err(ConnectError::Mismatch(format!(
                "the controller at {peer} runs a scenario with {their_dof} coordinates and a control period of {their_period} s; \
                 this one has {dof} and {period} s (serve the same scenario at both ends)"
            )));
        }
        // The hellos are not counted against the run.
        link.counts.bad.store(0, Ordering::Relaxed);
        link.counts.stale.store(0, Ordering::Relaxed);
        let mut link = link;
        link.timeout = timeout;
        Ok(Self { link: Arc::new(link) })
    }

    /// The controller's address.
    pub fn peer(&self) -> SocketAddr {
        self.link.peer
    }

    /// The wait for an answer.
    pub fn timeout(&self) -> Duration {
        self.link.timeout
    }

    /// What the session has seen so far.
    pub fn counts(&self) -> Counts {
        let c = &self.link.counts;
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed);
        Counts {
            samples: get(&c.samples),
            timeouts: get(&c.timeouts),
            reports: get(&c.reports),
            report_timeouts: get(&c.report_timeouts),
            bad: get(&c.bad),
            stale: get(&c.stale),
            foreign: 0,
        }
    }

    /// Whether the controller has ended the session.
    pub fn peer_ended(&self) -> bool {
        self.link.peer_ended.load(Ordering::Relaxed)
    }

    /// Tells the controller this end stops (its end packet; once).
    pub fn end(&self) {
        self.link.send_end();
    }

    fn ended_error(&self) -> Error {
        Error::InvalidArgument(format!("the remote controller at {} ended the session", self.link.peer))
    }
}

impl Controller for RemoteController {
    fn name(&self) -> &str {
        "remote"
    }

    fn sample(&mut self, _model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        if self.peer_ended() {
            return Err(self.ended_error());
        }
        let d = s.a.len();
        let mut v = [0.0; MAX_VALUES];
        v[0] = dt;
        v[1..1 + d].copy_from_slice(s.a);
        v[1 + d..1 + 2 * d].copy_from_slice(s.a_dot);
        let rest = [
            s.tip[0],
            s.tip[1],
            s.tip_deflection,
            s.strain_gauge_angle,
            s.link1_strain_gauge_angle,
            s.normal_force,
            if s.in_contact { 1.0 } else { 0.0 },
        ];
        v[1 + 2 * d..2 * d + SENSOR_EXTRA].copy_from_slice(&rest);
        let mut out = [0.0; MAX_VALUES];
        bump(&self.link.counts.samples);
        let answer = self
            .link
            .exchange(Kind::Sensors, s.t, &v[..2 * d + SENSOR_EXTRA], Kind::Torque, 2, &mut out)
            .map_err(|e| Error::InvalidArgument(format!("the remote controller at {}: {e}", self.link.peer)))?;
        match answer {
            Answer::Values => Ok([out[0], out[1]]),
            Answer::Timeout => {
                bump(&self.link.counts.timeouts);
                Ok(SAFE_TORQUE)
            }
            Answer::Ended => Err(self.ended_error()),
            Answer::Refused => Err(Error::InvalidArgument(format!(
                "the remote controller at {} is gone: nothing listens on its port any more",
                self.link.peer
            ))),
        }
    }

    fn report(&self, _model: &Model, t: f64, a: &[f64]) -> Report {
        if self.peer_ended() || a.len() > MAX_VALUES {
            return Report::default();
        }
        let mut out = [0.0; MAX_VALUES];
        bump(&self.link.counts.reports);
        match self.link.exchange(Kind::ReportRequest, t, a, Kind::Report, REPORT_LEN, &mut out) {
            Ok(Answer::Values) => report_from(&out[..REPORT_LEN]),
            _ => {
                bump(&self.link.counts.report_timeouts);
                Report::default()
            }
        }
    }
}

/// The values of a report packet (see [`crate::packet`]).
pub fn report_values(r: &Report) -> [f64; REPORT_LEN] {
    let form = match r.lambda_form {
        LambdaForm::Joint => 0.0,
        LambdaForm::Cartesian => 1.0,
    };
    let phase = match r.phase {
        Phase::Free => 0.0,
        Phase::Approach => 1.0,
        Phase::Contact => 2.0,
    };
    [r.theta_desired[0], r.theta_desired[1], r.lambda_desired[0], r.lambda_desired[1], form, phase, r.force_desired]
}

/// The report a report packet's values give (an unknown form or phase: the defaults).
pub fn report_from(v: &[f64]) -> Report {
    Report {
        theta_desired: [v[0], v[1]],
        lambda_desired: [v[2], v[3]],
        lambda_form: if v[4] == 1.0 { LambdaForm::Cartesian } else { LambdaForm::Joint },
        phase: match v[5] {
            1.0 => Phase::Approach,
            2.0 => Phase::Contact,
            _ => Phase::Free,
        },
        force_desired: v[6],
    }
}
