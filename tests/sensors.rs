//! The loop between the arm and its law (`[sensors]`, `[actuator]`), checked
//! against arithmetic and closed forms: the encoder's counts, the delays as exact
//! shifts, saturation and the slew limit at every sample, the current loop's lag
//! at its time constant, the noise's statistics and its seed.

use flexarm::sim::Simulator;
use flexarm::Scenario;

/// The paper case, `duration` s, with `extra` TOML appended (new tables) and the
/// dotted `edits` applied.
fn paper(duration: f64, extra: &str, edits: &[(&str, toml::Value)]) -> Scenario {
    let path = format!("{}/examples/choi1998.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap() + "\n" + extra;
    let sc = Scenario::parse(&text, Some("choi1998.toml".into())).unwrap();
    let mut all: Vec<(String, toml::Value)> = vec![("sim.duration".into(), toml::Value::Float(duration))];
    all.extend(edits.iter().map(|(k, v)| (k.to_string(), v.clone())));
    sc.replace(&all).unwrap()
}

/// Per control period (before its step): the reading the law got, the truth,
/// and after the step the commanded and applied torques.
struct Trace {
    measured: Vec<flexarm::sim::SensorReading>,
    truth: Vec<flexarm::sim::SensorReading>,
    commanded: Vec<[f64; 2]>,
    applied: Vec<[f64; 2]>,
}

fn trace(sc: &Scenario) -> Trace {
    let mut sim = Simulator::new(sc).unwrap();
    let mut tr = Trace { measured: vec![], truth: vec![], commanded: vec![], applied: vec![] };
    while !sim.finished() {
        tr.truth.push(sim.true_sensors().unwrap());
        tr.measured.push(sim.sensors().unwrap());
        sim.step().unwrap();
        tr.commanded.push(sim.commanded_torque());
        tr.applied.push(sim.torque());
    }
    tr
}

#[test]
fn every_measured_angle_is_whole_counts_plus_bias() {
    let res = 2.0 * std::f64::consts::PI / 4096.0 / 100.0;
    let bias = [0.013, -0.021];
    let extra = format!(
        "[sensors]\nseed = 3\n[sensors.joint_angle]\nresolution = {res:e}\nnoise_std = 2.0e-5\nbias = [{}, {}]\n",
        bias[0], bias[1]
    );
    let sc = paper(0.5, &extra, &[]);
    let mut sim = Simulator::new(&sc).unwrap();
    sim.run().unwrap();
    let log = sim.log();
    assert_eq!(log.theta_measured.len(), 2 * log.len());
    for (k, m) in log.theta_measured.iter().enumerate() {
        let counts = (m - bias[k % 2]) / res;
        // Counts up to 1e5 here: representable to far better than 1e-6.
        assert!((counts - counts.round()).abs() < 1e-6, "row {}: {counts} counts", k / 2);
        // The count is of the true angle: within half a count plus the noise (5 sigma).
        let truth = log.theta[k];
        assert!((m - bias[k % 2] - truth).abs() <= 0.5 * res + 5.0 * 2.0e-5 + 1e-2, "row {}", k / 2);
    }
}

#[test]
fn actuator_delay_shifts_the_command_by_exactly_d_periods() {
    let d = 3;
    let extra = format!("[actuator]\ntorque_constant = [1.0, 1.0]\ncurrent_limit = [100.0, 100.0]\ndelay_periods = {d}\n");
    let tr = trace(&paper(0.1, &extra, &[]));
    assert!(tr.commanded.iter().any(|c| c[0] != 0.0));
    for k in 0..tr.applied.len() {
        let want = if k < d { [0.0; 2] } else { tr.commanded[k - d] };
        assert_eq!(tr.applied[k], want, "period {k}");
    }
}

#[test]
fn force_sensor_delay_shifts_the_force_the_law_reads_by_exactly_d_periods() {
    let d = 4;
    // From 3.6 s: the touch (3.64 s) and the pressing, where the force moves.
    let sc = paper(4.0, &format!("[sensors]\n[sensors.force]\ndelay_periods = {d}\n"), &[]);
    let tr = trace(&sc);
    let force = |r: &flexarm::sim::SensorReading| r.normal_force;
    assert!(tr.truth.iter().any(|r| force(r) > 0.1), "the tip presses on the surface");
    for k in 0..tr.measured.len() {
        let want = if k < d { force(&tr.truth[0]) } else { force(&tr.truth[k - d]) };
        assert_eq!(force(&tr.measured[k]).to_bits(), want.to_bits(), "period {k}");
    }
}

#[test]
fn saturation_and_slew_limit_hold_at_every_sample() {
    let (limit, rate) = ([3.0, 0.5], [40.0, 10.0]);
    let extra = format!(
        "[actuator]\ntorque_constant = [1.0, 1.0]\ncurrent_limit = [{}, {}]\nrate_limit = [{}, {}]\nbandwidth_hz = [30.0, 30.0]\n",
        limit[0], limit[1], rate[0], rate[1]
    );
    // Logged at 20 kHz: 20 samples per control period, inside the ramps.
    let sc = paper(4.0, &extra, &[("sim.log_rate_hz", toml::Value::Float(20_000.0))]);
    let mut sim = Simulator::new(&sc).unwrap();
    sim.run().unwrap();
    let log = sim.log();
    let (mut clipped, mut slewing) = (false, false);
    for i in 0..log.len() {
        for j in 0..2 {
            let tau = log.tau[2 * i + j];
            assert!(tau.abs() <= limit[j] * (1.0 + 1e-15), "row {i} joint {j}: {tau}");
            clipped |= log.saturated[2 * i + j];
            if i > 0 {
                let dt = log.t[i] - log.t[i - 1];
                let slope = (tau - log.tau[2 * (i - 1) + j]) / dt;
                assert!(slope.abs() <= rate[j] * (1.0 + 1e-9), "row {i} joint {j}: {slope} N m/s");
                slewing |= slope.abs() > 0.999 * rate[j];
            }
        }
    }
    assert!(clipped && slewing, "the run saturates ({clipped}) and slews ({slewing})");
}

#[test]
fn current_loop_lag_reaches_one_minus_one_over_e_at_its_time_constant() {
    // A constant command of 1 N m through a lag of w_c = 100 rad/s: a log row at
    // the time constant 1 / w_c = 10 ms (log rate 100 Hz), the lag restarted at
    // every control period from where it stands (the exponential's semigroup).
    let wc: f64 = 100.0;
    let path = format!("{}/examples/free-vibration.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("kind = \"none\"", "kind = \"external\"\nrate_hz = 1000.0")
        .replace("duration = 5.0", "duration = 0.05")
        .replace("log_rate_hz = 500.0", &format!("log_rate_hz = {wc:e}"))
        + &format!(
            "\n[actuator]\ntorque_constant = [1.0, 1.0]\ncurrent_limit = [10.0, 10.0]\nbandwidth_hz = [{0:e}, {0:e}]\n",
            wc / (2.0 * std::f64::consts::PI)
        );
    let sc = Scenario::parse(&text, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    while !sim.finished() {
        sim.step_with_torque([1.0, 0.5]).unwrap();
    }
    let log = sim.log();
    assert!((log.t[1] - 1.0 / wc).abs() < 1e-15);
    let want = 1.0 - (-1.0f64).exp();
    assert!((log.tau[2] - want).abs() < 1e-12, "{} vs {want}", log.tau[2]);
    assert!((log.tau[3] - 0.5 * want).abs() < 1e-12, "{} vs {}", log.tau[3], 0.5 * want);
    for i in 0..log.len() {
        let want = 1.0 - (-wc * log.t[i]).exp();
        assert!((log.tau[2 * i] - want).abs() < 1e-12, "row {i}");
    }
}

/// Chi-square bounds on s / sigma for `n` samples at 99.9 % (Wilson–Hilferty).
fn chi_bounds(n: usize) -> (f64, f64) {
    let k = (n - 1) as f64;
    let z = 3.29;
    let q = |z: f64| k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3);
    ((q(-z) / k).sqrt(), (q(z) / k).sqrt())
}

#[test]
fn noise_has_its_standard_deviation_and_follows_its_seed() {
    let (sg, ja) = (2.0e-4, 3.0e-5);
    let extra = |seed: u64| {
        format!("[sensors]\nseed = {seed}\n[sensors.strain_gauge]\nnoise_std = {sg:e}\n[sensors.joint_angle]\nnoise_std = {ja:e}\n")
    };
    let a = trace(&paper(2.0, &extra(7), &[]));
    let b = trace(&paper(2.0, &extra(7), &[]));
    let c = trace(&paper(2.0, &extra(8), &[]));
    let bits = |t: &Trace| -> Vec<u64> {
        t.measured.iter().flat_map(|r| [r.strain_gauge_angle, r.a[0], r.a[1]]).chain(t.applied.iter().flatten().copied()).map(f64::to_bits).collect()
    };
    assert_eq!(bits(&a), bits(&b), "the same seed gives the same run to the bit");
    assert_ne!(bits(&a), bits(&c), "another seed another run");
    let n = a.measured.len();
    let (lo, hi) = chi_bounds(n);
    let sd = |e: Vec<f64>| {
        let m = e.iter().sum::<f64>() / e.len() as f64;
        (e.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (e.len() - 1) as f64).sqrt()
    };
    for (name, std, err) in [
        ("gauge", sg, a.measured.iter().zip(&a.truth).map(|(m, t)| m.strain_gauge_angle - t.strain_gauge_angle).collect::<Vec<_>>()),
        ("theta1", ja, a.measured.iter().zip(&a.truth).map(|(m, t)| m.a[0] - t.a[0]).collect()),
        ("theta2", ja, a.measured.iter().zip(&a.truth).map(|(m, t)| m.a[1] - t.a[1]).collect()),
    ] {
        let r = sd(err) / std;
        assert!(lo < r && r < hi, "{name}: s / sigma = {r} outside the 99.9 % interval ({lo}, {hi}) for n = {n}");
    }
}

#[test]
fn ideal_sensors_table_reads_the_truth_where_it_can() {
    // [sensors] with every element at its default: angles, rates, gauge and
    // force as the truth to the bit; the modal coordinates from the estimator.
    let tr = trace(&paper(0.3, "[sensors]\n", &[]));
    for (m, t) in tr.measured.iter().zip(&tr.truth) {
        assert_eq!(&m.a[..2], &t.a[..2]);
        assert_eq!(&m.a_dot[..2], &t.a_dot[..2]);
        assert_eq!(m.strain_gauge_angle.to_bits(), t.strain_gauge_angle.to_bits());
        assert_eq!(m.normal_force.to_bits(), t.normal_force.to_bits());
    }
}

#[test]
fn static_gauge_inversion_recovers_a_static_tip_load_shape() {
    // The estimator's shape is K^-1 phi(l) scaled to a unit gauge reading: the
    // modal vector that a static tip force F gives, q = K^-1 phi(l) F, is read back
    // exactly from its own gauge reading.
    let sc = paper(0.1, "[sensors]\n", &[]);
    let model = sc.model().unwrap();
    let chain = flexarm::sensors::SensorChain::new(sc.experiment.sensors.as_ref().unwrap(), &model, 1e-3);
    let k = model.stiffness_matrix();
    let d = model.dof();
    // K is diagonal in the modes of the paper's beam (orthogonal eigenmodes).
    let n = d - 2;
    let mut a = vec![0.0; d];
    let phi: Vec<f64> = (0..n)
        .map(|j| {
            let mut u = vec![0.0; d];
            u[2 + j] = 1.0;
            model.tip_deflection(&u)
        })
        .collect();
    let kq = nalgebra::DMatrix::from_fn(n, n, |i, j| k[(2 + i) * d + 2 + j]);
    let q = kq.lu().solve(&nalgebra::DVector::from_column_slice(&phi)).unwrap() * 0.7;
    a[2..].copy_from_slice(q.as_slice());
    let g = model.strain_gauge_angle(&a);
    for (j, s) in chain.estimator.shape().iter().enumerate() {
        assert!((s * g - q[j]).abs() <= 1e-12 * q[j].abs().max(1e-30), "mode {j}: {} vs {}", s * g, q[j]);
    }
}
