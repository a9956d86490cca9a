//! Round-trip latency of the lockstep network loop on loopback (docs/network.md),
//! per control period: the paper case's law served by `flexarm_net::serve` on one
//! thread, the simulator's end (`flexarm_net::RemoteController::sample`: encode,
//! send, wait for the torque packet, decode) on another, timed around each call;
//! against the law's own step on the same samples, in process, in the same run.
//!
//! The samples are the paper case's own (recorded from an in-process run: the
//! first 10 s, 10,000 periods), so the served law walks the same path as in a run
//! and its answers are checked against the in-process torques, to the bit.
//!
//! - paced: one sample per millisecond of wall time (1 kHz, the paper's rate) for
//!   10 s, as a rig's loop would send them (sleep to 150 us before the period's
//!   start, then spin);
//! - unpaced: the same samples back to back;
//! - law: the law's `sample` alone, in process.
//!
//! Prints median, 99th and 99.9th percentiles and the largest, in microseconds,
//! and the law's share of the round trip (median over median). Not a criterion
//! bench (criterion reports means and confidence intervals, not tail
//! percentiles); it ignores criterion's flags but `--quick` (1 s paced).
//!
//! `cargo bench --bench net_loop`. Numbers: docs/performance.md.

use flexarm::control::{registry, Controller, Sensors};
use flexarm::error::Error;
use flexarm::model::Model;
use flexarm::sim::{SensorReading, Simulator};
use flexarm::Scenario;
use flexarm_net::{serve, RemoteController, ServeOptions};
use std::net::UdpSocket;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const PAPER: &str = include_str!("../examples/choi1998.toml");

/// One recorded sample: what the law read and what it answered.
#[derive(Clone, Debug)]
struct Recorded {
    read: SensorReading,
    tau: [f64; 2],
}

/// The paper case's law, recording each sample it reads.
#[derive(Clone, Debug)]
struct Recorder {
    law: Box<dyn Controller>,
    samples: Arc<Mutex<Vec<Recorded>>>,
}

impl Controller for Recorder {
    fn name(&self) -> &str {
        "recorder"
    }
    fn sample(&mut self, model: &Model, s: &Sensors, dt: f64) -> Result<[f64; 2], Error> {
        let tau = self.law.sample(model, s, dt)?;
        self.samples.lock().unwrap().push(Recorded { read: SensorReading::from(s), tau });
        Ok(tau)
    }
}

/// Median, p99, p99.9 and max of `x` (ns), in us.
fn percentiles(x: &mut [u64]) -> [f64; 4] {
    x.sort_unstable();
    let at = |q: f64| x[((x.len() as f64 * q).ceil() as usize).clamp(1, x.len()) - 1] as f64 / 1e3;
    [at(0.5), at(0.99), at(0.999), *x.last().unwrap() as f64 / 1e3]
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let paced_periods = if quick { 1_000 } else { 10_000 };
    let scenario = Scenario::parse(PAPER, Some("examples/choi1998.toml".into())).unwrap();
    let model = scenario.model().unwrap();
    let period = scenario.experiment.clock.period;

    // The paper case's first 10 s of samples, recorded in process.
    let samples = Arc::new(Mutex::new(Vec::new()));
    let law = registry::from_scenario(&scenario, &model, scenario.experiment.surface.map(|s| s.surface)).unwrap();
    let recorder = Recorder { law: law.clone(), samples: Arc::clone(&samples) };
    let mut sim = Simulator::with_controller(&scenario, Box::new(recorder)).unwrap();
    while sim.t() < 10.0 - 0.5 * period {
        sim.step().unwrap();
    }
    let samples = samples.lock().unwrap().clone();
    assert_eq!(samples.len(), 10_000);

    // The law alone, in process.
    let mut own = Vec::with_capacity(samples.len());
    let mut local = law.clone();
    for r in &samples {
        let s = r.read.as_sensors();
        let t0 = Instant::now();
        let tau = local.sample(&model, &s, period).unwrap();
        own.push(t0.elapsed().as_nanos() as u64);
        assert_eq!(tau, r.tau);
    }

    // Through the loop: a served session per measurement.
    let measure = |n: usize, paced: bool| -> Vec<u64> {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = socket.local_addr().unwrap();
        let served = scenario.clone();
        let server = std::thread::spawn(move || {
            let options = ServeOptions { max_idle: Some(Duration::from_secs(30)), ..ServeOptions::default() };
            serve(&socket, &served, &options, &|| false).unwrap()
        });
        let mut remote = RemoteController::connect(addr, model.dof(), period, Duration::from_secs(1)).unwrap();
        let mut rtt = Vec::with_capacity(n);
        let start = Instant::now() + Duration::from_millis(10);
        for (k, r) in samples.iter().take(n).enumerate() {
            if paced {
                let due = start + Duration::from_secs_f64(k as f64 * 1e-3);
                let now = Instant::now();
                if due > now + Duration::from_micros(150) {
                    std::thread::sleep(due - now - Duration::from_micros(150));
                }
                while Instant::now() < due {
                    std::hint::spin_loop();
                }
            }
            let s = r.read.as_sensors();
            let t0 = Instant::now();
            let tau = remote.sample(&model, &s, period).unwrap();
            rtt.push(t0.elapsed().as_nanos() as u64);
            assert_eq!(tau, r.tau, "the served law's torques at t = {}", r.read.t);
        }
        let counts = remote.counts();
        assert_eq!((counts.timeouts, counts.bad, counts.stale), (0, 0, 0), "{counts:?}");
        remote.end();
        drop(remote);
        server.join().unwrap();
        rtt
    };
    let mut paced = measure(paced_periods, true);
    let mut unpaced = measure(samples.len(), false);

    let law_p = percentiles(&mut own);
    println!("net_loop: the paper case's law over UDP on loopback, {} periods each (us)", samples.len());
    println!("{:<28} {:>9} {:>9} {:>9} {:>9}", "", "median", "p99", "p99.9", "max");
    for (name, x) in [("round trip, paced 1 kHz", &mut paced), ("round trip, unpaced", &mut unpaced), ("law's own step", &mut own)] {
        let n = x.len();
        let p = percentiles(x);
        println!("{:<28} {:>9.2} {:>9.2} {:>9.2} {:>9.2}   ({n} periods)", name, p[0], p[1], p[2], p[3]);
    }
    let (pp, up) = (percentiles(&mut paced), percentiles(&mut unpaced));
    println!("law's share of the median round trip: paced {:.2} %, unpaced {:.2} %", 100.0 * law_p[0] / pp[0], 100.0 * law_p[0] / up[0]);
}
