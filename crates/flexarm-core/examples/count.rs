use flexarm_core::sim::Simulator;
use flexarm_core::Scenario;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let text = std::fs::read_to_string(&path).unwrap().replace("log_rate_hz = 500.0", "log_rate_hz = 0.0667");
    let sc = Scenario::parse(&text, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    let t0 = std::time::Instant::now();
    let st = sim.run().unwrap();
    let el = t0.elapsed();
    println!("{:?} {:?}", el, st.integrator);
    let mut best = el;
    for _ in 0..30 { let mut sim = Simulator::new(&sc).unwrap(); let t0 = std::time::Instant::now(); sim.run().unwrap(); best = best.min(t0.elapsed()); }
    println!("best {:?}", best);
    let mut bn = std::time::Duration::from_secs(1);
    for _ in 0..30 { let t0 = std::time::Instant::now(); let s = Simulator::new(&sc).unwrap(); bn = bn.min(t0.elapsed()); drop(s); }
    println!("new {:?}", bn);
}
#[allow(dead_code)]
fn unused() {}
