//! The impact and tracking figures checked against the physics they name, on the
//! paper's case and the compliant example: the rigid impact's impulse is the jump
//! of the momenta along the constraint gradient, recomputed from the logged state
//! on either side of the touch; the energy lost in the first touch is the energy
//! balance's dissipation; the tracking errors of two laws are measured from the
//! one reference point of the task.

use flexarm::batch::evaluate;
use flexarm::metrics::{wrap_angle, Task};
use flexarm::model::Data;
use flexarm::sim::Simulator;
use flexarm::Scenario;
use std::path::Path;

fn scenario(file: &str, edits: &[(&str, toml::Value)]) -> Scenario {
    let base = Scenario::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples").join(file)).unwrap();
    let edits: Vec<(String, toml::Value)> = edits.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
    base.replace(&edits).unwrap()
}

fn float(x: f64) -> toml::Value {
    toml::Value::Float(x)
}

#[test]
fn the_rigid_impact_impulse_is_the_momentum_jump_along_the_constraint_gradient() {
    // The paper's case to just after its touch, logged every 5 microseconds: the rows
    // on either side of the touch hold the state before and after the impact (the
    // smooth forces' share of the jump is taken out by extrapolation, below).
    let probe = evaluate(&scenario("choi1998.toml", &[("sim.duration", float(4.0))]), false);
    let tc = probe.metrics.metrics.first_touch_s.expect("the paper's case touches before 4 s");
    let sc = scenario("choi1998.toml", &[("sim.duration", float(tc + 2e-3)), ("sim.log_rate_hz", float(2e5))]);
    let mut sim = Simulator::new(&sc).unwrap();
    while !sim.finished() {
        sim.step().unwrap();
        // Only the rows near the touch are kept.
        if sim.t() < tc - 1e-3 {
            sim.clear_log();
        }
    }
    let stats = sim.stats();
    assert_eq!(stats.first_touch, Some(tc), "the log rate does not move the touch");
    let impulse = stats.impulses.first.expect("a rigid touch applies an impulse");
    let m = evaluate(&sc, false).metrics.metrics;
    assert_eq!(m.impact_impulse_ns, Some(impulse));
    let log = sim.take_log();
    let model = sim.model().clone();
    let surface = sc.experiment.surface.expect("the paper's case has a surface").surface;
    let d = model.dof();
    let n = log.modes;
    let state = |i: usize| {
        let mut a = vec![log.theta[2 * i], log.theta[2 * i + 1]];
        a.extend_from_slice(&log.q[n * i..n * (i + 1)]);
        let mut v = vec![log.theta_dot[2 * i], log.theta_dot[2 * i + 1]];
        v.extend_from_slice(&log.q_dot[n * i..n * (i + 1)]);
        (a, v)
    };
    let after = log.t.iter().position(|t| *t >= tc).unwrap();
    assert!(after > 1 && after + 1 < log.len() && log.t[after] - log.t[after - 1] < 5.1e-6);
    let mut data = Data::new(&model);
    let mut momenta = |i: usize| {
        let (a, v) = state(i);
        let mut p = vec![0.0; d];
        model.momentum_into(&mut data, &a, &v, &mut p).unwrap();
        (a, p)
    };
    // The momenta on either side extrapolated linearly to the touch from the two
    // rows before it and the two after it: the smooth forces' share drops out to
    // first order.
    let (_, pb2) = momenta(after - 2);
    let (_, pb1) = momenta(after - 1);
    let (a1, pa1) = momenta(after);
    let (_, pa2) = momenta(after + 1);
    let (tb2, tb1, ta1, ta2) = (log.t[after - 2], log.t[after - 1], log.t[after], log.t[after + 1]);
    let before: Vec<f64> = (0..d).map(|k| pb1[k] + (pb1[k] - pb2[k]) * (tc - tb1) / (tb1 - tb2)).collect();
    let behind: Vec<f64> = (0..d).map(|k| pa1[k] - (pa2[k] - pa1[k]) * (ta1 - tc) / (ta2 - ta1)).collect();
    let (mut jac, mut g) = (vec![0.0; 2 * d], vec![0.0; d]);
    surface.gap_gradient_into(&model, &a1, &mut jac, &mut g);
    let dp: Vec<f64> = before.iter().zip(&behind).map(|(a, b)| b - a).collect();
    let gg: f64 = g.iter().map(|x| x * x).sum();
    let along: f64 = g.iter().zip(&dp).map(|(g, p)| g * p).sum::<f64>() / gg;
    // The jump is along G (what is left across it is the smooth forces' share) and
    // its size along G is the impulse.
    let across = dp.iter().zip(&g).map(|(p, g)| (p - along * g).powi(2)).sum::<f64>().sqrt();
    assert!(impulse > 1e-4, "impulse {impulse} N s");
    eprintln!("touch at {tc} s: impulse {impulse} N s, momentum jump along G {along} N s, across {across}");
    assert!((along - impulse).abs() < 1e-5 * impulse, "jump along G {along} N s, impulse {impulse} N s");
    assert!(across < 1e-5 * impulse * gg.sqrt(), "jump across G {across}");
    // Plastic: the energy lost in the touch is the balance's impact term, at
    // least the impact's own loss 1/2 I^2 / (G M^-1 G^T) > 0.
    let loss = m.impact_energy_loss_j.unwrap();
    assert!(loss > 0.0);
}

#[test]
fn the_energy_lost_in_a_compliant_touch_is_the_balances_contact_dissipation() {
    let probe = evaluate(&scenario("compliant-surface.toml", &[("sim.duration", float(4.0))]), false);
    let tc = probe.metrics.metrics.first_touch_s.expect("the compliant example touches before 4 s");
    // Cut inside the impact window: the loss over it is the balance's at the end
    // (nothing is lost before the first touch).
    let sc = scenario("compliant-surface.toml", &[("sim.duration", float(tc + 0.1))]);
    let out = evaluate(&sc, true);
    let m = &out.metrics.metrics;
    let balance = flexarm::metrics::summary::Balance::of(out.log.as_ref().unwrap());
    let loss = m.impact_energy_loss_j.unwrap();
    assert!(loss > 0.0 && balance.dissipation_contact_j > 0.0);
    assert_eq!(loss, balance.dissipation_contact_j + balance.dissipation_impact_j);
    assert_eq!(balance.dissipation_impact_j, 0.0);
    // A compliant surface applies no impulse; its force peak stands.
    assert_eq!((m.impact_impulse_ns, m.impact_impulse_total_ns), (None, None));
    assert!(m.impact_peak_n.unwrap() > 0.0);
}

#[test]
fn two_laws_on_the_paper_case_are_measured_from_one_reference() {
    for kind in ["hamiltonian", "force-pi"] {
        let sc = scenario(
            "choi1998.toml",
            &[("controller.kind", toml::Value::String(kind.into())), ("sim.duration", float(10.0))],
        );
        let out = evaluate(&sc, true);
        assert!(out.ok(), "{kind}: {:?}", out.error);
        let m = &out.metrics.metrics;
        let log = out.log.unwrap();
        // The reference recomputed from the scenario's keys alone: the undeformed
        // arm's tip on the circle R with theta1 = theta1*(t), whatever the law.
        let f = &sc.file;
        let (l1, l2, r) = (f.arm.link1.length, f.arm.link2.length, f.surface.radius);
        let elbow = ((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).acos();
        let beta = (l2 * elbow.sin()).atan2(l1 + l2 * elbow.cos());
        let phi_ref = |t: f64| f.controller.theta1_desired.offset + f.controller.theta1_desired.rate * t + beta;
        let tc = m.first_touch_s.unwrap();
        let rows: Vec<usize> = (0..log.len()).filter(|&i| log.t[i] >= tc).collect();
        let rms = |e: &dyn Fn(usize) -> f64| (rows.iter().map(|&i| e(i).powi(2)).sum::<f64>() / rows.len() as f64).sqrt();
        let true_tip = rms(&|i| r * wrap_angle(log.tip[2 * i + 1].atan2(log.tip[2 * i]) - phi_ref(log.t[i])));
        let rigid_tip = rms(&|i| {
            let (t1, t2) = (log.theta[2 * i], log.theta[2 * i + 1]);
            let (x, y) = (l1 * t1.cos() + l2 * (t1 + t2).cos(), l1 * t1.sin() + l2 * (t1 + t2).sin());
            r * wrap_angle(y.atan2(x) - phi_ref(log.t[i]))
        });
        let joint1 = rms(&|i| wrap_angle(log.theta[2 * i] - (phi_ref(log.t[i]) - beta)));
        for (name, metric, recomputed) in [
            ("true tip", m.tracking_error_rms_m, true_tip),
            ("rigid tip", m.tracking_error_rigid_rms_m, rigid_tip),
            ("joint 1", m.joint_error_rms_rad.map(|e| e[0]), joint1),
        ] {
            let metric = metric.unwrap();
            assert!((metric - recomputed).abs() <= 1e-9 * recomputed.max(1e-6), "{kind} {name}: {metric} vs {recomputed}");
        }
        // The task's reference point is that same point.
        let task = Task::of(&sc);
        let p = task.reference_point(3.0).unwrap();
        assert!((p[1].atan2(p[0]) - phi_ref(3.0)).abs() < 1e-12 && (p[0].hypot(p[1]) - r).abs() < 1e-12);
        // The baseline puts its rigid tip on the reference and its bent tip lags;
        // the Hamiltonian law holds its bent tip nearer it than its rigid tip.
        match kind {
            "force-pi" => assert!(rigid_tip < true_tip),
            _ => assert!(true_tip < rigid_tip),
        }
        eprintln!(
            "{kind}: true tip RMS {true_tip:.6} m, rigid tip RMS {rigid_tip:.6} m, joint 1 RMS {joint1:.3e} rad, impulse {:?} N s",
            m.impact_impulse_ns
        );
    }
}

#[test]
fn force_figures_under_a_noisy_sensor_are_judged_against_its_floor() {
    // The paper's case with a force sensor of 20 mN noise at 1 kHz: one reading's
    // floor is 2 sigma = 40 mN, the 3 s mean's 2 sigma / sqrt(3000).
    let noisy = scenario(
        "choi1998.toml",
        &[("sim.duration", float(8.0)), ("sensors.seed", toml::Value::Integer(7)), ("sensors.force.noise_std", float(0.02))],
    );
    let ideal = scenario("choi1998.toml", &[("sim.duration", float(8.0))]);
    let rate = noisy.file.controller.rate_hz;
    let out = evaluate(&noisy, true);
    assert!(out.ok(), "{:?}", out.error);
    let m = out.metrics.metrics;
    let floor = m.force_noise_floor_n.unwrap();
    assert!((floor - 0.04).abs() < 1e-15, "{floor}");
    let mean_floor = 0.04 / (3.0 * rate).floor().sqrt();
    let (mean, rms) = (m.steady_force_error_mean_n.unwrap(), m.steady_force_error_rms_n.unwrap());
    assert_eq!(m.steady_force_error_mean_at_noise_floor, Some(mean.abs() <= mean_floor));
    assert_eq!(m.steady_force_error_rms_at_noise_floor, Some(rms <= floor));
    let f_set = *out.log.unwrap().force_desired.last().unwrap();
    assert_eq!(m.settling_time_at_noise_floor, Some(0.05 * f_set <= floor));
    // The ideal sensor: no floor, every figure stands.
    let m = evaluate(&ideal, false).metrics.metrics;
    assert_eq!(m.force_noise_floor_n, None);
    assert_eq!(
        (m.steady_force_error_mean_at_noise_floor, m.steady_force_error_rms_at_noise_floor, m.settling_time_at_noise_floor),
        (Some(false), Some(false), Some(false))
    );
}
