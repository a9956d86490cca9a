//! The composite hybrid law (`controller.kind = "composite"`, docs/controller.md,
//! "The composite law"): the hybrid law plus the fast deflection-rate correction.
//! Off, it is the hybrid law to the bit; on, the pinned contact mode of the
//! linearised loop is better damped and the paper's circle still converges to the
//! set force with the energy balance closed; under the rig's loop it reads the
//! measured gauge, never the true modal state.

use flexarm::analysis;
use flexarm::control::composite::{Composite, DEFAULT_FAST_GAIN};
use flexarm::sim::{ContactMode, Simulator};
use flexarm::Scenario;

const PAPER: &str = include_str!("../examples/choi1998.toml");
const RIG: &str = include_str!("../examples/rig-loop.toml");

/// `base` with `controller.kind = kind` and the dotted keys of `edits` set.
fn scenario(base: &str, kind: &str, edits: &[(&str, toml::Value)]) -> Scenario {
    let sc = Scenario::parse(base, Some("composite test".into())).unwrap();
    let mut all = vec![("controller.kind".to_string(), toml::Value::String(kind.into()))];
    all.extend(edits.iter().map(|(k, v)| (k.to_string(), v.clone())));
    sc.replace(&all).unwrap()
}

/// The simulator of `sc` run to the period boundary at `t`.
fn at(sc: &Scenario, t: f64) -> Simulator {
    let mut sim = Simulator::new(sc).unwrap();
    while sim.t() < t - 1e-9 {
        sim.step().unwrap();
    }
    sim
}

/// The pinned contact mode of the linearised loop at `t`: the oscillatory pair
/// between 10 and 40 Hz (18.5 Hz under the hybrid law), its frequency (Hz) and
/// damping ratio.
fn pinned_mode(sc: &Scenario, t: f64) -> (f64, f64) {
    let sim = at(sc, t);
    assert_eq!(sim.plant().mode, ContactMode::Rigid, "the tip is on the surface at {t} s");
    let map = analysis::sampled_map(&sim).unwrap();
    let pairs: Vec<_> =
        map.modes().into_iter().filter(|m| m.multiplier.1 > 0.0 && (10.0..40.0).contains(&m.frequency_hz)).collect();
    assert_eq!(pairs.len(), 1, "one pinned contact mode: {pairs:?}");
    (pairs[0].frequency_hz, pairs[0].damping_ratio)
}

#[test]
fn with_its_fast_gain_zero_the_composite_law_is_the_hybrid_law_to_the_bit() {
    let run = |kind: &str| {
        let mut sim = Simulator::new(&scenario(PAPER, kind, &[("controller.composite.fast_gain", 0.0.into())])).unwrap();
        sim.run().unwrap();
        sim
    };
    let (h, c) = (run("hybrid"), run("composite"));
    let (lh, lc) = (h.log(), c.log());
    assert_eq!(lh.len(), lc.len());
    assert!(h.stats().first_touch.is_some());
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&lh.tau), bits(&lc.tau), "torques");
    assert_eq!(bits(&lh.theta), bits(&lc.theta), "joint angles");
    assert_eq!(bits(&lh.normal_force), bits(&lc.normal_force), "normal force");
    assert_eq!(bits(&lh.force_desired), bits(&lc.force_desired), "force reference");
}

#[test]
fn the_fast_gain_raises_the_pinned_contact_mode_s_damping_ratio() {
    let (f_h, zeta_h) = pinned_mode(&scenario(PAPER, "hybrid", &[]), 8.0);
    let (f_c, zeta_c) = pinned_mode(&scenario(PAPER, "composite", &[]), 8.0);
    eprintln!("pinned contact mode at 8 s: hybrid {f_h:.3} Hz zeta {zeta_h:.4}; composite {f_c:.3} Hz zeta {zeta_c:.4}");
    // The mode is the same one (the damper moves it little), and the damping
    // ratio rises with the gain, monotonically over the accepted default range.
    assert!((f_c - f_h).abs() < 0.1 * f_h, "{f_h} Hz vs {f_c} Hz");
    // The ratio rises by about 0.3 per N s/m here (0.05 N s/m: 0.168 -> 0.184),
    // 0.061 at the default gain (docs/controller.md, 5a).
    assert!(zeta_c > zeta_h + 0.04, "zeta {zeta_h} -> {zeta_c}");
    let (_, zeta_half) =
        pinned_mode(&scenario(PAPER, "composite", &[("controller.composite.fast_gain", (0.5 * DEFAULT_FAST_GAIN).into())]), 8.0);
    assert!(zeta_h < zeta_half && zeta_half < zeta_c, "{zeta_h} < {zeta_half} < {zeta_c}");
    // The hybrid law's own modal_damping_gain (the deflection rate on joint 2 with
    // the opposite sign) takes damping away from the same mode.
    let (_, zeta_m) = pinned_mode(&scenario(PAPER, "hybrid", &[("controller.hybrid.modal_damping_gain", 0.05.into())]), 8.0);
    assert!(zeta_m < zeta_h, "modal_damping_gain 0.05: zeta {zeta_h} -> {zeta_m}");
}

#[test]
fn the_paper_circle_converges_to_the_set_force_with_the_energy_balance_closed() {
    let residual = |kind: &str| {
        let mut sim = Simulator::new(&scenario(PAPER, kind, &[])).unwrap();
        let stats = sim.run().unwrap();
        assert!((sim.t() - 15.0).abs() < 1e-9, "{kind} ran to the end");
        let log = sim.log();
        let n = log.len();
        let last: Vec<usize> = (0..n).filter(|&i| log.t[i] >= 12.0).collect();
        let mean = last.iter().map(|&i| log.normal_force[i]).sum::<f64>() / last.len() as f64;
        assert!((mean - 1.0).abs() < 1e-6, "{kind}: mean force over the last 3 s {mean} N");
        assert!(last.iter().all(|&i| log.in_contact[i]), "{kind}: in contact over the last 3 s");
        if kind == "composite" {
            // The law did act: its fast torque is not zero in contact.
            let c = sim.controller().as_any().downcast_ref::<Composite>().unwrap();
            assert!(c.fast_torque[1] != 0.0);
        }
        assert!(stats.first_touch.is_some());
        log.residual.iter().fold(0.0f64, |m, r| m.max(r.abs()))
    };
    let (r_h, r_c) = (residual("hybrid"), residual("composite"));
    eprintln!("largest |energy residual|: hybrid {r_h:.3e} J, composite {r_c:.3e} J");
    // The simulator's usual level: the hybrid law's on the same case (3e-11 J).
    assert!(r_c < 1e-9 && r_c < 10.0 * r_h, "{r_c} J vs hybrid's {r_h} J");
}

/// Through the sensor chains the law reads the measured gauge through the shared
/// estimator: a change of the true modal rates, which the gauge does not see at
/// this sample, leaves its correction unchanged to the bit (and its torque to
/// round-off), while under the ideal loop
/// the same change moves the torque by exactly the fast correction of the changed
/// deflection rate. The paper case with a `[sensors]` table (the rig's encoder
/// counts, tacho rates, a noise-free gauge), a compliant surface (the state can
/// be placed freely) and a force sensor one period late (its reading is the last
/// sample's), so that no other measured signal depends on the change.
#[test]
fn through_the_sensors_it_reads_the_measured_gauge_not_the_true_modes() {
    let text = PAPER.to_owned()
        + "\n[sensors]\nseed = 2026\n[sensors.joint_angle]\nresolution = 3.068e-5\n[sensors.joint_rate]\nsource = \"true\"\n[sensors.force]\ndelay_periods = 1\n";
    let measured = scenario(&text, "composite", &[("contact.model", toml::Value::String("compliant".into()))]);
    assert!(measured.experiment.sensors.is_some());
    let mut ideal = measured.clone();
    ideal.experiment.sensors = None;
    for (sc, measures) in [(&measured, true), (&ideal, false)] {
        // The first period boundary past the force ramp (where the correction has
        // its whole gain) at which the tip presses and the law's normal is
        // force-controlled (the correction acts).
        let mut sim = Simulator::new(sc).unwrap();
        let pressing = |s: &Simulator| {
            let h = &s.controller().as_any().downcast_ref::<Composite>().unwrap().slow;
            let ramped = h.latch.first_touch.is_some_and(|tc| s.t() > tc + h.settings.force_ramp_time);
            s.plant().mode != ContactMode::Free && h.force_selected && ramped
        };
        while !pressing(&sim) {
            sim.step().unwrap();
        }
        let (a, v) = (sim.a().to_vec(), sim.a_dot().unwrap());
        let tau = sim.torque();
        let step = |a_dot: &[f64]| {
            let mut s = sim.clone();
            s.place_state(&a, a_dot, tau).unwrap();
            s.step().unwrap();
            let c = s.controller().as_any().downcast_ref::<Composite>().unwrap();
            (s.commanded_torque(), c.fast_torque, c.slow.normal, c.slow.normal_lever)
        };
        let (tau0, fast0, n, lever) = step(&v);
        let mut v1 = v.clone();
        v1[2] += 1e-3; // the first mode's rate, m/s
        let (tau1, fast1, _, _) = step(&v1);
        let model = sim.model();
        let de = model.beam.tip_deflection(&[1e-3, 0.0]);
        let df = Composite::fast_correction(DEFAULT_FAST_GAIN, [a[0], a[1]], n, lever, de);
        // Its size (on the circle about joint 1 it is joint 2's: J_R^T n has no joint-1 row).
        let scale = df[0].abs().max(df[1].abs());
        assert!(scale > 1e-6, "{df:?}");
        if measures {
            // The correction reads the estimator's rate and the encoder's theta2:
            // unchanged to the bit. The rest of the torque reads the tacho rates,
            // which the state placement (p = M a_dot, then a_dot = M^-1 p) moves by
            // round-off only.
            assert!(fast0 != [0.0; 2], "the correction acts at this sample");
            assert_eq!(fast0.map(f64::to_bits), fast1.map(f64::to_bits), "the true modal rate reached the correction");
            for j in 0..2 {
                assert!((tau1[j] - tau0[j]).abs() < 1e-9 * scale, "{tau0:?} -> {tau1:?}, the change {df:?} unmeasured");
            }
        } else {
            for j in 0..2 {
                assert!(((fast1[j] - fast0[j]) - df[j]).abs() < 1e-9 * scale, "{fast0:?} -> {fast1:?}, expected + {df:?}");
            }
            assert!(tau1 != tau0);
        }
    }
}

/// examples/rig-loop.toml (the rig's sensors, its one-period computation delay
/// and torque limits) with the composite law runs to its end through the chains.
/// Neither it nor the hybrid law it is built on holds the surface there
/// (docs/controller.md, "The composite law"); the test asserts the run through the
/// chains, not a force.
#[test]
fn the_rig_loop_example_runs_with_the_composite_law() {
    for kind in ["hybrid", "composite"] {
        let mut sim = Simulator::new(&scenario(RIG, kind, &[])).unwrap();
        assert!(sim.measures());
        let stats = sim.run().unwrap();
        assert!((stats.t - 15.0).abs() < 1e-9, "{kind} ran to the end");
        assert!(stats.first_touch.is_some(), "{kind} touched");
    }
}

#[test]
fn bad_composite_keys_name_the_key_and_the_range() {
    for (text, key) in [
        ("[controller.composite]\nfast_gain = -0.1\n", "controller.composite.fast_gain"),
        ("[controller.composite]\nfast_gain = 1e9\n", "controller.composite.fast_gain"),
        ("[controller.composite]\nfast_gian = 0.1\n", "fast_gian"),
    ] {
        let src = format!("{}\n{text}", PAPER.replacen("kind = \"hamiltonian\"", "kind = \"composite\"", 1));
        let e = Scenario::parse(&src, Some("bad.toml".into())).unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
        assert!(e.contains("bad.toml"), "{e}");
    }
}
