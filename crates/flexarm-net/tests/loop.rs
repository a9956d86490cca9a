//! The loop's two ends against hand-made peers on loopback: a fake controller that
//! answers garbage, late or not at all, a client that sends garbage to the served
//! law, and both ends stopping on the other's end packet. Every socket is bound to
//! an ephemeral port on 127.0.0.1; every wait is bounded (timeouts, `max_idle`).

use flexarm_core::control::Phase;
use flexarm_core::sim::Simulator;
use flexarm_core::Scenario;
use flexarm_net::packet::{decode_into, encode_into, Header, Kind, MAX_PACKET, MAX_VALUES, SENSOR_EXTRA};
use flexarm_net::{serve, Counts, RemoteController, ServeOptions, ServeStop};
use std::net::{SocketAddr, UdpSocket};
use std::thread;
use std::time::Duration;

/// The paper case, its duration cut to `duration` s.
fn paper_case(duration: f64) -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/choi1998.toml");
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains("duration = 15.0"));
    let text = text.replace("duration = 15.0", &format!("duration = {duration}"));
    Scenario::parse(&text, Some(path.to_string())).unwrap()
}

fn loopback() -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s
}

/// A fake controller's receive: the next datagram and its header (none within 5 s:
/// the test fails rather than hangs).
fn recv(s: &UdpSocket, v: &mut [f64]) -> (Header, SocketAddr) {
    let mut buf = [0u8; MAX_PACKET];
    let (n, from) = s.recv_from(&mut buf).expect("a datagram within 5 s");
    (decode_into(&buf[..n], v).expect("the simulator's packets are well formed"), from)
}

fn send(s: &UdpSocket, to: SocketAddr, kind: Kind, seq: u64, t: f64, values: &[f64]) {
    let mut buf = [0u8; MAX_PACKET];
    let len = encode_into(&mut buf, kind, seq, t, values);
    s.send_to(&buf[..len], to).unwrap();
}

/// The next sensor packet, answering the report requests before it (the log asks
/// one per row) with a report of zeros (phase free, no force set point).
fn next_sample(s: &UdpSocket, v: &mut [f64]) -> (Header, SocketAddr) {
    loop {
        let (h, from) = recv(s, v);
        if h.kind != Kind::ReportRequest {
            return (h, from);
        }
        send(s, from, Kind::Report, h.seq, h.t, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, f64::NAN]);
    }
}

/// Answers the hello with the welcome of `dof` coordinates and `period` s.
fn welcome(s: &UdpSocket, dof: usize, period: f64) {
    let mut v = [0.0; MAX_VALUES];
    let (h, from) = recv(s, &mut v);
    assert_eq!((h.kind, h.count, v[0], v[1]), (Kind::Hello, 2, dof as f64, period));
    send(s, from, Kind::Welcome, h.seq, 0.0, &[dof as f64, period]);
}

/// A fake controller that answers each of 10 samples after garbage of every kind
/// the law must drop, and one sample not at all (then late): the law holds the
/// right torques, zero for the unanswered one, and counts each drop.
#[test]
fn a_fake_controller_answering_garbage_and_late_is_counted() {
    let scenario = paper_case(0.01);
    let model = scenario.model().unwrap();
    let (d, period) = (model.dof(), scenario.experiment.clock.period);
    let server = loopback();
    let addr = server.local_addr().unwrap();
    let fake = thread::spawn(move || {
        welcome(&server, d, period);
        let mut v = [0.0; MAX_VALUES];
        let mut late = None;
        for k in 0..10u64 {
            let (h, from) = next_sample(&server, &mut v);
            assert_eq!((h.kind, h.count), (Kind::Sensors, 2 * d + SENSOR_EXTRA));
            let tau = [k as f64, -(k as f64)];
            if let Some(seq) = late.take() {
                // The answer to the unanswered sample, too late: stale.
                send(&server, from, Kind::Torque, seq, 0.0, &[9.0, 9.0]);
            }
            match k {
                // Wrong size: a torque packet cut by one byte.
                1 => {
                    let mut buf = [0u8; MAX_PACKET];
                    let len = encode_into(&mut buf, Kind::Torque, h.seq, h.t, &tau);
                    server.send_to(&buf[..len - 1], from).unwrap();
                }
                // Another version.
                2 => {
                    let mut buf = [0u8; MAX_PACKET];
                    let len = encode_into(&mut buf, Kind::Torque, h.seq, h.t, &tau);
                    buf[4] = 9;
                    server.send_to(&buf[..len], from).unwrap();
                }
                // A NaN torque, then noise.
                3 => {
                    send(&server, from, Kind::Torque, h.seq, h.t, &[f64::NAN, 0.0]);
                    server.send_to(b"hello there", from).unwrap();
                }
                // No answer: the law times out.
                5 => {
                    late = Some(h.seq);
                    continue;
                }
                _ => {}
            }
            send(&server, from, Kind::Torque, h.seq, h.t, &tau);
        }
        // The last row's report, then the simulator's end.
        let (h, _) = next_sample(&server, &mut v);
        assert_eq!(h.kind, Kind::End);
    });
    let law = RemoteController::connect(addr, d, period, Duration::from_millis(200)).unwrap();
    let mut sim = Simulator::with_controller(&scenario, Box::new(law.clone())).unwrap();
    let mut held = Vec::new();
    for _ in 0..10 {
        sim.step().unwrap();
        held.push(sim.torque());
    }
    law.end();
    fake.join().unwrap();
    for (k, tau) in held.iter().enumerate() {
        let want = if k == 5 { [0.0, 0.0] } else { [k as f64, -(k as f64)] };
        assert_eq!(*tau, want, "period {k}");
    }
    let c = law.counts();
    assert_eq!(c.samples, 10);
    assert_eq!(c.report_timeouts, 0, "{c:?}");
    assert_eq!(c.timeouts, 1, "{c:?}");
    assert_eq!(c.bad, 4, "{c:?}");
    assert_eq!(c.stale, 1, "{c:?}");
}

/// A controller that welcomes and then never answers: every period holds zero
/// torque and counts a timeout; the log's rows ask their reports in vain.
#[test]
fn without_answers_every_period_holds_zero_torque_and_counts_a_timeout() {
    let scenario = paper_case(0.02);
    let model = scenario.model().unwrap();
    let (d, period) = (model.dof(), scenario.experiment.clock.period);
    let server = loopback();
    let addr = server.local_addr().unwrap();
    let fake = thread::spawn(move || {
        welcome(&server, d, period);
        // Reads until the simulator's end packet, answering nothing.
        let mut v = [0.0; MAX_VALUES];
        let mut seen = Counts::default();
        loop {
            match recv(&server, &mut v).0.kind {
                Kind::Sensors => seen.samples += 1,
                Kind::ReportRequest => seen.reports += 1,
                Kind::End => return seen,
                k => panic!("unexpected {k:?}"),
            }
        }
    });
    let law = RemoteController::connect(addr, d, period, Duration::from_millis(2)).unwrap();
    let mut sim = Simulator::with_controller(&scenario, Box::new(law.clone())).unwrap();
    let mut periods = 0;
    while !sim.finished() {
        sim.step().unwrap();
        assert_eq!(sim.torque(), flexarm_net::SAFE_TORQUE);
        periods += 1;
    }
    let log = sim.log();
    let rows = log.len() as u64;
    // The rows log the references of a law without them.
    assert!(log.phase.iter().all(|p| *p == Phase::Free) && log.force_desired.iter().all(|f| f.is_nan()));
    assert!(log.theta_desired.iter().all(|x| *x == 0.0));
    drop(sim);
    law.end();
    let seen = fake.join().unwrap();
    let c = law.counts();
    assert_eq!(periods, 20);
    assert_eq!((c.samples, c.timeouts), (20, 20), "{c:?}");
    assert_eq!((c.reports, c.report_timeouts), (rows, rows), "{c:?}");
    assert_eq!((seen.samples, seen.reports), (20, rows));
}

/// A client that sends the served law garbage of every kind, and a stranger that
/// sends it samples: each is dropped and counted, the good samples answered, and
/// the server stops on the client's end packet (sending none back).
#[test]
fn the_served_law_drops_and_counts_garbage_and_stops_on_the_peers_end() {
    let scenario = paper_case(1.0);
    let model = scenario.model().unwrap();
    let (d, period) = (model.dof(), scenario.experiment.clock.period);
    let socket = loopback();
    let addr = socket.local_addr().unwrap();
    let options = ServeOptions { max_idle: Some(Duration::from_secs(10)), ..ServeOptions::default() };
    let served = scenario.clone();
    let server = thread::spawn(move || serve(&socket, &served, &options, &|| false).unwrap());

    let client = loopback();
    client.connect(addr).unwrap();
    let stranger = loopback();
    let mut buf = [0u8; MAX_PACKET];
    let mut v = [0.0; MAX_VALUES];
    let exchange = |kind: Kind, seq: u64, values: &[f64], buf: &mut [u8; MAX_PACKET], v: &mut [f64; MAX_VALUES]| {
        let len = encode_into(buf, kind, seq, 0.0, values);
        client.send(&buf[..len]).unwrap();
        let n = client.recv(buf).expect("an answer within 5 s");
        decode_into(&buf[..n], v).unwrap()
    };
    let h = exchange(Kind::Hello, 1, &[d as f64, period], &mut buf, &mut v);
    assert_eq!((h.kind, h.seq, v[0], v[1]), (Kind::Welcome, 1, d as f64, period));
    // A sample of the initial state (the law's torques at t = 0).
    let (a, a_dot) = scenario.initial_state();
    let mut sample = vec![period];
    sample.extend_from_slice(&a);
    sample.extend_from_slice(&a_dot);
    sample.extend_from_slice(&[model.tip_position(&a)[0], model.tip_position(&a)[1], 0.0, 0.0, 0.0, 0.0, 0.0]);
    let h = exchange(Kind::Sensors, 2, &sample, &mut buf, &mut v);
    assert_eq!((h.kind, h.seq, h.count), (Kind::Torque, 2, 2));
    assert!(v[0].is_finite() && v[1].is_finite() && (v[0], v[1]) != (0.0, 0.0));

    // Garbage, none answered: too short, wrong length, another version, another
    // magic, NaN, a sample of the wrong size, in_contact neither 0 nor 1, a torque
    // packet (not a request); then an old sequence number; then a stranger's sample.
    let len = encode_into(&mut buf, Kind::Sensors, 3, 0.0, &sample);
    let good = buf[..len].to_vec();
    client.send(&good[..20]).unwrap();
    client.send(&good[..len - 8]).unwrap();
    let mut bad = good.clone();
    bad[4] = 7;
    client.send(&bad).unwrap();
    let mut bad = good.clone();
    bad[0] = 0;
    client.send(&bad).unwrap();
    let mut nan = sample.clone();
    nan[3] = f64::NAN;
    let len = encode_into(&mut buf, Kind::Sensors, 3, 0.0, &nan);
    client.send(&buf[..len]).unwrap();
    let len = encode_into(&mut buf, Kind::Sensors, 3, 0.0, &sample[..sample.len() - 1]);
    client.send(&buf[..len]).unwrap();
    let mut touch = sample.clone();
    *touch.last_mut().unwrap() = 0.5;
    let len = encode_into(&mut buf, Kind::Sensors, 3, 0.0, &touch);
    client.send(&buf[..len]).unwrap();
    let len = encode_into(&mut buf, Kind::Torque, 3, 0.0, &[1.0, 2.0]);
    client.send(&buf[..len]).unwrap();
    let len = encode_into(&mut buf, Kind::Sensors, 2, 0.0, &sample);
    client.send(&buf[..len]).unwrap();
    let len = encode_into(&mut buf, Kind::Sensors, 9, 0.0, &sample);
    stranger.send_to(&buf[..len], addr).unwrap();
    // The next good sample is answered (and so every datagram before it was read).
    let h = exchange(Kind::Sensors, 4, &sample, &mut buf, &mut v);
    assert_eq!((h.kind, h.seq), (Kind::Torque, 4));
    // A report request.
    let h = exchange(Kind::ReportRequest, 5, &a, &mut buf, &mut v);
    assert_eq!((h.kind, h.seq, h.count), (Kind::Report, 5, 7));
    assert_eq!(v[5], 1.0, "the Hamiltonian law approaches the surface at t = 0");

    let len = encode_into(&mut buf, Kind::End, 6, 0.0, &[]);
    client.send(&buf[..len]).unwrap();
    let summary = server.join().unwrap();
    assert_eq!(summary.stop, ServeStop::PeerEnded);
    assert_eq!(summary.peer, Some(client.local_addr().unwrap()));
    let c = summary.counts;
    assert_eq!((c.samples, c.reports), (2, 1), "{c:?}");
    assert_eq!((c.bad, c.stale, c.foreign), (8, 1, 1), "{c:?}");
    // Nothing more came back: the server sends no end packet to a peer that ended.
    client.set_read_timeout(Some(Duration::from_millis(100))).unwrap();
    assert!(client.recv(&mut buf).is_err());
}

/// The simulator stops when the controller ends the session: the sample after its
/// end packet is an error naming it; the controller stops on the stop flag (Ctrl-C)
/// and sends that end packet.
#[test]
fn the_simulator_stops_on_the_controllers_end() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let scenario = paper_case(1.0);
    let socket = loopback();
    let addr = socket.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let served = scenario.clone();
    let server = thread::spawn(move || {
        serve(&socket, &served, &ServeOptions { max_idle: Some(Duration::from_secs(10)), ..ServeOptions::default() }, &|| {
            flag.load(Ordering::Relaxed)
        })
        .unwrap()
    });
    let model = scenario.model().unwrap();
    let law = RemoteController::connect(addr, model.dof(), scenario.experiment.clock.period, Duration::from_secs(1)).unwrap();
    let mut sim = Simulator::with_controller(&scenario, Box::new(law.clone())).unwrap();
    for _ in 0..5 {
        sim.step().unwrap();
    }
    stop.store(true, Ordering::Relaxed);
    let summary = server.join().unwrap();
    assert_eq!(summary.stop, ServeStop::Stopped);
    assert_eq!(summary.counts.samples, 5);
    let e = sim.step().unwrap_err().to_string();
    assert!(e.contains(&format!("the remote controller at {addr} ended the session")), "{e}");
    assert!(law.peer_ended());
    assert_eq!(law.counts().timeouts, 0);
}

/// A scenario of another model size than the controller's is refused at the
/// hello, naming both; and nobody at the address is a clear error in bounded time.
#[test]
fn mismatched_or_absent_controllers_are_refused_at_the_hello() {
    let scenario = paper_case(1.0);
    let socket = loopback();
    let addr = socket.local_addr().unwrap();
    let served = scenario.clone();
    let server = thread::spawn(move || {
        serve(&socket, &served, &ServeOptions { max_idle: Some(Duration::from_millis(500)), ..ServeOptions::default() }, &|| false)
            .unwrap()
    });
    let d = scenario.model().unwrap().dof();
    let e = RemoteController::connect(addr, d + 1, scenario.experiment.clock.period, Duration::from_secs(1)).unwrap_err().to_string();
    assert!(e.contains(&format!("{d} coordinates")) && e.contains(&format!("this one has {}", d + 1)), "{e}");
    // The refused session's end packet stops the controller.
    assert_eq!(server.join().unwrap().stop, ServeStop::PeerEnded);
    // Nobody there now (the port is closed): refused or unanswered, within the wait.
    let t0 = std::time::Instant::now();
    let e = RemoteController::connect(addr, d, 0.001, Duration::from_secs(1)).unwrap_err().to_string();
    assert!(e.contains("no controller answered"), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(10));
}

/// A controller killed without its end packet (its port closed): the next sample
/// is an error at once, not a timeout per period for the rest of the run.
#[test]
fn a_controller_gone_without_its_end_stops_the_simulator_at_once() {
    let scenario = paper_case(1.0);
    let model = scenario.model().unwrap();
    let (d, period) = (model.dof(), scenario.experiment.clock.period);
    let server = loopback();
    let addr = server.local_addr().unwrap();
    let fake = thread::spawn(move || welcome(&server, d, period));
    let law = RemoteController::connect(addr, d, period, Duration::from_secs(5)).unwrap();
    // The fake controller's socket is closed when its thread ends.
    fake.join().unwrap();
    let mut sim = Simulator::with_controller(&scenario, Box::new(law.clone())).unwrap();
    let t0 = std::time::Instant::now();
    let e = sim.step().unwrap_err().to_string();
    assert!(e.contains(&format!("the remote controller at {addr} is gone")), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(5), "waited for the timeout");
    assert_eq!(law.counts().timeouts, 0);
}
