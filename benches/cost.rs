//! The cost table of `docs/performance.md`: for n = 1, 2, 4, 8 modes, explicit
//! (rk45) and implicit (SDIRK4), the work of 1 s of the `simulate_1s` case
//! (`common::free_motion`): accepted and rejected steps, RHS evaluations, and the
//! median wall and thread CPU times of a few runs (criterion's `simulate_1s` group measures the
//! same runs more carefully). A second table repeats it with modal damping 0.02.
//!
//! `cargo bench --bench cost` (about 20 s). Prints Markdown.

use flexarm::integrate::IntegratorKind;
use std::time::Instant;

mod common;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 { v[m] } else { 0.5 * (v[m - 1] + v[m]) }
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
}
