//! The `/arm/impact` topic: each rigid-contact event's impulse in the log, at the
//! event. On the paper case (the circle) and the walls (with and without
//! friction), in both encodings: the logged normal impulses are the simulator's
//! (the first is `impact_impulse_ns`, their sum `impact_impulse_total_ns`), their
//! energy losses add up to the balance's impact term (`dissipation_impact`), each
//! event's time lies in the
//! run, and the two encodings read back the very same events. A compliant
//! surface and a run without a surface have no such channel.

mod common;

use common::{example, flexarm_in, stderr, stdout, TempDir};
use flexarm_core::sim::{ImpactEvent, ImpactKind};
use serde_json::Value;

/// Runs example `name` into `name-ENCODING.mcap` in `dir`: the run's summary
/// (`--json`) and the log's events as read back.
fn run(dir: &TempDir, name: &str, encoding: &str) -> (Value, flexarm_log::LogFile) {
    let log = format!("{name}-{encoding}.mcap");
    let scenario = example(&format!("{name}.toml"));
    let out = flexarm_in(&dir.0, &["run", scenario.to_str().unwrap(), "-o", &log, "--encoding", encoding, "--json"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let summary: Value = serde_json::from_str(&stdout(&out)).unwrap();
    (summary, flexarm_log::read(&dir.join(&log)).unwrap())
}

/// The sum of `f` over `events` in their order (the simulator's own order).
fn sum(events: &[ImpactEvent], f: fn(&ImpactEvent) -> f64) -> f64 {
    events.iter().fold(0.0, |s, e| s + f(e))
}

#[test]
fn every_impact_is_logged_with_the_impulse_the_metrics_report() {
    let dir = TempDir::new("impact");
    for name in ["choi1998", "wall", "wall-friction"] {
        let (summary, json) = run(&dir, name, "json");
        let (summary_pb, pb) = run(&dir, name, "protobuf");
        assert_eq!(summary["impact_impulse_ns"], summary_pb["impact_impulse_ns"], "{name}");
        let events = &json.log.impacts;
        assert!(json.impact_channel && pb.impact_channel, "{name}: a rigid surface has the channel");
        assert!(!events.is_empty(), "{name}: the tip reaches the surface");
        // Both encodings read back the same events, to the bit.
        assert_eq!(events, &pb.log.impacts, "{name}");
        let count = summary["messages"]["/arm/impact"].as_u64().unwrap();
        assert_eq!(events.len() as u64, count, "{name}: one message per event");

        // The metrics are the simulator's sums over the same events, in the same
        // order: equal to the bit.
        let first = summary["impact_impulse_ns"].as_f64().unwrap();
        let total = summary["impact_impulse_total_ns"].as_f64().unwrap();
        assert_eq!(events[0].normal_impulse, first, "{name}: the first impulse");
        assert_eq!(events[0].kind, ImpactKind::Impact, "{name}: the first event is a touch");
        assert_eq!(sum(events, |e| e.normal_impulse), total, "{name}: the normal impulses' sum");
        // Energy: the balance's impact term over the run is these losses plus
        // nothing else (releases and slip changes leave H unchanged), in the
        // same order of addition, up to the zeros of those other events.
        let loss = summary["energy_balance"]["dissipation_impact_j"].as_f64().unwrap();
        let logged = sum(events, |e| e.energy_loss);
        assert!(loss > 0.0, "{name}: the impacts dissipate");
        assert!((logged - loss).abs() <= 1e-12 * loss, "{name}: {logged} J logged, {loss} J lost");
        // The last row's cumulative /arm/energy dissipation_impact is the same.
        let last = *json.log.dissipation_impact.last().unwrap();
        assert!((last - logged).abs() <= 1e-12 * loss, "{name}: {last} J in /arm/energy");

        let t_end = *json.log.t.last().unwrap();
        for (i, e) in events.iter().enumerate() {
            assert!(e.t > json.log.t[0] && e.t <= t_end, "{name}: event {i} at {} s", e.t);
            assert!(i == 0 || e.t >= events[i - 1].t, "{name}: events in time order");
            // Frictionless impacts and the wall's touches: normal impulses only,
            // pushing the tip out (the impact map removes the approach speed).
            if e.kind == ImpactKind::Impact {
                assert_eq!(e.tangential_impulse, 0.0, "{name}: event {i}");
                assert!(e.normal_impulse >= 0.0, "{name}: event {i} pulls: {}", e.normal_impulse);
            }
        }
    }
}

#[test]
fn a_compliant_surface_and_a_free_arm_have_no_impact_channel() {
    let dir = TempDir::new("noimpact");
    for name in ["compliant-surface", "free-vibration"] {
        for encoding in ["json", "protobuf"] {
            let (summary, file) = run(&dir, name, encoding);
            assert!(summary["messages"].get("/arm/impact").is_none(), "{name} {encoding}");
            assert!(!file.impact_channel && file.log.impacts.is_empty(), "{name} {encoding}");
        }
    }
}
