//! The cost table of `docs/performance.md`: for n = 1, 2, 4, 8 modes, explicit
//! (rk45) and implicit (SDIRK4), the work of 1 s of the `simulate_1s` case
//! (`common::free_motion`): accepted and rejected steps, RHS evaluations, and the
//! median wall and thread CPU times of a few runs (criterion's `simulate_1s` group measures the
//! same runs more carefully). A second table repeats it with modal damping 0.02; a
//! third gives the same counts for the paper case (`examples/choi1998.toml`).
//!
//! `cargo bench --bench cost` (about 20 s). Prints Markdown.

use flexarm::integrate::IntegratorKind;
use flexarm::sim::Simulator;
use flexarm::Scenario;
use std::time::Instant;

mod common;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

fn table(damping_ratio: f64, runs: usize) {
    println!("\n1 s of free motion, damping ratio {damping_ratio}, rtol 1e-8, atol 1e-10, max step 1 ms, median of {runs} runs\n");
    println!("| n | integrator | steps | rejected | RHS evaluations | jacobians | wall time (ms) | CPU time (ms) | real-time factor (CPU) |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for n in common::MODES {
        for kind in [IntegratorKind::Rk45, IntegratorKind::Implicit] {
            let (model, a, ad) = common::free_motion(n, damping_ratio);
            let mut wall = Vec::with_capacity(runs);
            let mut cpu = Vec::with_capacity(runs);
            let mut stats = None;
            for _ in 0..runs {
                let (t0, c0) = (Instant::now(), common::thread_cpu_time());
                let s = common::simulate(&model, &a, &ad, kind, 1.0);
                cpu.push((common::thread_cpu_time() - c0).as_secs_f64());
                wall.push(t0.elapsed().as_secs_f64());
                stats = Some(s);
            }
            let s = stats.unwrap().integrator;
            let (w, c) = (median(wall), median(cpu));
            println!(
                "| {n} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.0} |",
                kind.name(),
                s.steps,
                s.rejected,
                s.rhs_evals,
                s.jacobians,
                w * 1e3,
                c * 1e3,
                1.0 / c
            );
        }
    }
}

/// The paper case (`examples/choi1998.toml`, closed loop with contact), 15 s, with
/// the 500 Hz log and with (almost) none, as `benches/control.rs` runs it.
fn paper(runs: usize) {
    let text = include_str!("../examples/choi1998.toml");
    println!("\nThe paper case, examples/choi1998.toml (15 s), median of {runs} runs\n");
    println!("| log | steps | rejected | RHS evaluations | contact events | CPU time (ms) | per step (µs) | real-time factor (CPU) |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    for (name, t) in
        [("500 Hz", text.to_owned()), ("none", text.replace("log_rate_hz = 500.0", "log_rate_hz = 0.0667"))]
    {
        let sc = Scenario::parse(&t, None).unwrap();
        let mut cpu = Vec::with_capacity(runs);
        let mut stats = None;
        for _ in 0..runs {
            let c0 = common::thread_cpu_time();
            let mut sim = Simulator::new(&sc).unwrap();
            let s = sim.run().unwrap();
            cpu.push((common::thread_cpu_time() - c0).as_secs_f64());
            stats = Some(s);
        }
        let s = stats.unwrap();
        let c = median(cpu);
        let i = s.integrator;
        println!(
            "| {name} | {} | {} | {} | {} | {:.1} | {:.2} | {:.0} |",
            i.steps,
            i.rejected,
            i.rhs_evals,
            s.contact_events,
            c * 1e3,
            c / i.steps as f64 * 1e6,
            s.t / c
        );
    }
}

fn main() {
    // `cargo bench` passes `--bench` and any filter; run only when the filter (if
    // any) names this target, so `cargo bench -- plant_rhs` skips it.
    let filters: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    if !filters.is_empty() && !filters.iter().any(|f| "cost".contains(f.as_str())) {
        return;
    }
    let runs = 5;
    table(0.0, runs);
    table(0.02, runs);
    paper(runs);
}
