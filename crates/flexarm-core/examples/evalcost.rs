use flexarm_core::sim::Simulator;
use flexarm_core::Scenario;
use flexarm_core::integrate::OdeSystem;
use std::hint::black_box;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let sc = Scenario::parse(&text, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    while sim.t() < 10.0 { sim.step().unwrap(); }
    let mut plant = sim.plant().clone();
    println!("mode {:?}", plant.mode);
    let y = sim.state().to_vec();
    let mut dy = vec![0.0; y.len()];
    let n = 2_000_000;
    for _ in 0..3 {
        let t0 = std::time::Instant::now();
        for i in 0..n { plant.rhs(black_box(i as f64), black_box(&y), &mut dy); black_box(&dy); }
        println!("rigid eval {:.1} ns", t0.elapsed().as_nanos() as f64 / n as f64);
    }
    let model = sim.model().clone();
    let mut data = flexarm_core::model::Data::new(&model);
    let t0 = std::time::Instant::now();
    for _ in 0..n { model.dynamics_into(&mut data, black_box(&y), [0.1, 0.2], None, &mut dy).unwrap(); black_box(&dy); }
    println!("dynamics_into {:.1} ns", t0.elapsed().as_nanos() as f64 / n as f64);
}
