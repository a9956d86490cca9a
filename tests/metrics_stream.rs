//! The streaming metrics equal the batch ones to the bit: every example (and the
//! paper case under each law that presses), run once with its whole log kept and
//! measured by `Metrics::of`, `Summary::of` and `Balance::of`, and once with its
//! rows fed to the accumulators in pieces of 1 to 7 control periods and dropped, as
//! `flexarm run` streams them. The runs are cut to 4 s (the touch is before 1.5 s
//! in every example), so that the 3 s steady-state window drops rows as it moves.

use flexarm::metrics::summary::{normal_force_mean_n, Balance, Summary, SummaryAccumulator};
use flexarm::metrics::{Accumulator, ContactTrace, Metrics, Task};
use flexarm::sim::{ContactMode, Simulator};
use flexarm::Scenario;
use std::path::Path;

fn scenario(file: &str, edits: &[(&str, toml::Value)]) -> Scenario {
    let base = Scenario::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples").join(file)).unwrap();
    let duration = base.file.sim.duration.min(4.0);
    let mut all: Vec<(String, toml::Value)> = vec![("sim.duration".into(), toml::Value::Float(duration))];
    all.extend(edits.iter().map(|(k, v)| (k.to_string(), v.clone())));
    base.replace(&all).unwrap()
}

fn in_contact(sim: &Simulator) -> bool {
    sim.plant().mode != ContactMode::Free
}

/// The whole run, measured at once.
fn batch(sc: &Scenario) -> (Metrics, Summary, Balance, Option<(f64, f64)>) {
    let mut sim = Simulator::new(sc).unwrap();
    let mut trace = ContactTrace::default();
    trace.t.push(sim.t());
    trace.in_contact.push(in_contact(&sim));
    let mut finished = true;
    while !sim.finished() {
        let stepped = sim.step();
        trace.t.push(sim.t());
        trace.in_contact.push(in_contact(&sim));
        if stepped.is_err() {
            finished = false;
            break;
        }
    }
    let stats = sim.stats();
    let log = sim.take_log();
    let task = Task::of(sc);
    let controller = sc.experiment.controller.kind.is_hamiltonian();
    let surface = sc.experiment.surface.is_some();
    // The drift from the whole log (E = H plus the spring energy).
    let total = |i: usize| log.energy[i] + log.contact_potential[i];
    let scale = if total(0) != 0.0 { total(0).abs() } else { 1.0 };
    let max = (0..log.len()).map(|i| (total(i) - total(0)).abs() / scale).fold(0.0, f64::max);
    let drift = Some(((total(log.len() - 1) - total(0)) / scale, max));
    let summary = Summary::of(&log, controller, surface);
    // The sweeps' mean force (flexarm_core::batch) is the summary's.
    if surface {
        assert_eq!(
            format!("{:?}", summary.normal_force_mean_n),
            format!("{:?}", normal_force_mean_n(&log.in_contact, &log.normal_force))
        );
    }
    (
        Metrics::of(&log, &trace, stats.first_touch, finished, &task),
        summary,
        Balance::of(&log),
        drift,
    )
}

/// The same run, its rows fed in pieces and dropped.
fn streamed(sc: &Scenario) -> (Metrics, Summary, Balance, Option<(f64, f64)>) {
    let mut sim = Simulator::new(sc).unwrap();
    let mut acc = Accumulator::new(Task::of(sc));
    let mut sum = SummaryAccumulator::new(sc.experiment.controller.kind.is_hamiltonian(), sc.experiment.surface.is_some());
    acc.add_contact(sim.t(), in_contact(&sim), sim.stats().first_touch);
    let (mut periods, mut piece, mut finished) = (0u64, 1u64, true);
    while !sim.finished() {
        let stepped = sim.step();
        let touch = sim.stats().first_touch;
        acc.add_contact(sim.t(), in_contact(&sim), touch);
        periods += 1;
        if periods % piece == 0 || stepped.is_err() {
            acc.add_rows(sim.log(), touch);
            sum.add(sim.log());
            sim.clear_log();
            piece = 1 + (periods * 7919) % 7;
            periods = 0;
        }
        if stepped.is_err() {
            finished = false;
            break;
        }
    }
    acc.add_rows(sim.log(), sim.stats().first_touch);
    sum.add(sim.log());
    (acc.metrics(finished), sum.summary(), sum.balance(), sum.drift())
}

/// Compares to the bit (NaN = NaN): the Debug text of f64 is its shortest
/// round-trip form, one text per value.
fn same<T: std::fmt::Debug>(tag: &str, a: &T, b: &T) {
    assert_eq!(format!("{a:?}"), format!("{b:?}"), "{tag}");
}

#[test]
fn streamed_metrics_equal_the_batch_metrics_on_every_example() {
    let mut files: Vec<String> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples"))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 9, "{files:?}");
    let mut cases: Vec<(String, Scenario)> = files.iter().map(|f| (f.clone(), scenario(f, &[]))).collect();
    for law in ["impedance", "force-pi", "hybrid", "pd"] {
        cases.push((format!("choi1998.toml, {law}"), scenario("choi1998.toml", &[("controller.kind", law.into())])));
    }
    let mut touched = 0;
    for (tag, sc) in &cases {
        let (m, s, b, d) = batch(sc);
        let (m2, s2, b2, d2) = streamed(sc);
        same(&format!("{tag}: metrics"), &m, &m2);
        same(&format!("{tag}: summary"), &s, &s2);
        same(&format!("{tag}: balance"), &b, &b2);
        same(&format!("{tag}: drift"), &d, &d2);
        if m.first_touch_s.is_some() {
            touched += 1;
            assert!(m.tracking_error_rms_m.is_some() && m.impact_peak_n.is_some(), "{tag}: {m:?}");
        }
    }
    // The comparison is not empty: most cases touch, and the force figures of the
    // laws that press are there to compare.
    assert!(touched >= 8, "{touched}");
}
