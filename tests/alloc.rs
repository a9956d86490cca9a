//! The plant and the simulator allocate nothing per step: a counting global
//! allocator (per thread) sees no allocation over 10,000 integrator steps of each
//! method on the arm, and over every control period of a simulator run with each
//! method (its log is preallocated); and the log writer allocates nothing per
//! message.

use flexarm::integrate::{AnyIntegrator, IntegratorKind, IntegratorOptions, OdeSystem};
use flexarm::model::{ArmParams, Model};
use flexarm::sim::{Plant, Simulator};

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocs;

/// The paper's arm with 4 modes, moving and bent.
fn plant_and_state() -> (Plant, Vec<f64>) {
    let model = Model::new(ArmParams::choi1998(4)).unwrap();
    let d = model.dof();
    let mut plant = Plant::new(model);
    plant.tau = [0.3, -0.05];
    let mut y = vec![0.0; 2 * d];
    y[0] = 1.5;
    y[1] = 0.4;
    y[2] = 1e-3;
    y[d] = 0.8;
    y[d + 3] = 1e-4;
    (plant, y)
}

/// Allocations while `sim` steps `periods` control periods (`None`: to the end
/// of its run).
fn control_period_allocations(sim: &mut Simulator, periods: Option<usize>) -> u64 {
    let before = allocs();
    match periods {
        Some(k) => (0..k).for_each(|_| sim.step().unwrap()),
        None => {
            while !sim.finished() {
                sim.step().unwrap();
            }
        }
    }
    allocs() - before
}

/// Allocations while integrator `kind`, made for `plant` (rtol 1e-8, atol 1e-10,
/// dt 1e-4), takes `steps` steps of 1e-4 s from `y` at t = 0, each followed by a
/// dense-output sample inside it, with a new zero-order-hold torque (and the
/// integrator's reset) every 100 steps. The integrator is made before counting.
fn held_steps_allocations(kind: IntegratorKind, plant: &mut Plant, y: &mut [f64], steps: usize) -> u64 {
    let dim = plant.dim();
    let opts = IntegratorOptions { rtol: 1e-8, atol: 1e-10, dt: 1e-4, ..Default::default() };
    let mut integ = AnyIntegrator::new(kind, dim, &opts).unwrap();
    let mut out = vec![0.0; dim];
    let mut t = 0.0;
    let before = allocs();
    for i in 0..steps {
        let t_end = t + 1e-4;
        integ.step(plant, &mut t, y, t_end).unwrap_or_else(|e| panic!("{}: {e}", kind.name()));
        integ.interpolate(t - 0.5e-4, &mut out);
        if i % 100 == 0 {
            // A new zero-order-hold torque.
            plant.tau[0] = -plant.tau[0];
            integ.reset();
        }
    }
    allocs() - before
}

#[test]
fn plant_stepping_allocates_nothing() {
    for kind in IntegratorKind::ALL {
        let (mut plant, mut y) = plant_and_state();
        let n = held_steps_allocations(kind, &mut plant, &mut y, 10_000);
        assert_eq!(n, 0, "{}: {n} allocations in 10,000 steps", kind.name());
    }
}

/// The simulator's control-period loop (zero-order hold, dense-output log samples)
/// with the integrators other than rk45, which `simulator_steps_allocate_nothing`
/// covers.
#[test]
fn simulator_steps_allocate_nothing_other_integrators() {
    for kind in [IntegratorKind::Rk4, IntegratorKind::Implicit, IntegratorKind::Symplectic] {
        let model = Model::new(ArmParams::choi1998(2)).unwrap();
        let a = [1.5, 0.4, 1e-3, 0.0];
        let ad = [0.5, -0.3, 0.0, 0.0];
        let opts = IntegratorOptions::default();
        let mut sim = Simulator::from_parts(model, kind, &opts, &a, &ad, 0.5, 1e-3, 2e-3).unwrap();
        let n = control_period_allocations(&mut sim, Some(500));
        assert!(sim.finished(), "{}", kind.name());
        assert_eq!(sim.log().len(), 251);
        assert_eq!(n, 0, "{}: {n} allocations in 500 control periods", kind.name());
    }
}

#[test]
fn simulator_steps_allocate_nothing() {
    let model = Model::new(ArmParams::choi1998(2)).unwrap();
    let a = [1.5, 0.4, 1e-3, 0.0];
    let ad = [0.5, -0.3, 0.0, 0.0];
    let opts = IntegratorOptions::default();
    let mut sim = Simulator::from_parts(model, IntegratorKind::Rk45, &opts, &a, &ad, 2.0, 1e-3, 2e-3).unwrap();
    let n = control_period_allocations(&mut sim, Some(2000));
    assert!(sim.finished());
    assert_eq!(sim.log().len(), 1001);
    assert_eq!(n, 0, "{n} allocations in 2000 control periods (log preallocated)");
}

/// The paper's closed loop: controller samples, contact events (touch, impact,
/// release, re-touch), projections and log rows, for all of the 15 s run and for
/// each contact law and controller timing.
#[test]
fn closed_loop_with_contact_allocates_nothing() {
    let text = include_str!("../examples/choi1998.toml");
    for (from, to) in [
        ("", ""),
        ("model = \"rigid\"", "model = \"compliant\""),
        ("rate_hz = 1000.0", "rate_hz = 0.0"),
        // Modal damping: the energy balance's quadrature on every step.
        ("damping_ratio = 0.0", "damping_ratio = 0.02"),
    ] {
        let sc = flexarm::Scenario::parse(&text.replacen(from, to, 1), None).unwrap();
        let mut sim = Simulator::new(&sc).unwrap();
        let n = control_period_allocations(&mut sim, None);
        assert!(sim.stats().first_touch.is_some());
        assert_eq!(sim.log().len(), 7501);
        assert_eq!(n, 0, "{to:?}: {n} allocations in the closed-loop run");
    }
    // The wall with friction: stick and slip events, the friction's quadrature.
    let sc = flexarm::Scenario::parse(include_str!("../examples/wall-friction.toml"), None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    let n = control_period_allocations(&mut sim, None);
    assert!(sim.energy_balance().dissipation_friction > 0.0);
    assert_eq!(n, 0, "wall-friction: {n} allocations in the closed-loop run");
}

/// Every element of the loop on (`[sensors]`: encoder counts, noise on every
/// signal, a differenced rate through the second-order filter, low-passes,
/// delays, force saturation; `[actuator]`: delay, clip, lag and slew limit): the
/// chains' rings and filters are sized at build, so a run through the touch
/// allocates nothing either.
#[test]
fn loop_with_every_sensor_and_actuator_element_allocates_nothing() {
    let text = include_str!("../examples/choi1998.toml").replacen("duration = 15.0", "duration = 4.0", 1)
        + include_str!("support/every_loop_element.toml");
    let sc = flexarm::Scenario::parse(&text, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    let n = control_period_allocations(&mut sim, None);
    assert!(sim.stats().first_touch.is_some());
    assert_eq!(sim.log().theta_measured.len(), 2 * sim.log().len());
    assert_eq!(n, 0, "{n} allocations in the run with every element of the loop on");
}

/// The composite law through the sensor chains (it reads the estimator's modal
/// rates): the paper case with encoder counts, tacho rates and the rig's gauge
/// noise, run through the touch (3.6 s) to 5 s, allocates nothing. (Under
/// every element of the loop above the hybrid law's approach, which it shares,
/// does not reach the surface: docs/controller.md, 5a.)
#[test]
fn composite_law_through_the_sensors_allocates_nothing() {
    let text = include_str!("../examples/choi1998.toml")
        .replacen("duration = 15.0", "duration = 5.0", 1)
        .replacen("kind = \"hamiltonian\"", "kind = \"composite\"", 1)
        + "\n[sensors]\nseed = 2026\n[sensors.joint_angle]\nresolution = 3.068e-5\n[sensors.joint_rate]\nsource = \"true\"\n[sensors.strain_gauge]\nnoise_std = 5.0e-4\n";
    let sc = flexarm::Scenario::parse(&text, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    assert!(sim.measures());
    let n = control_period_allocations(&mut sim, None);
    assert!(sim.stats().first_touch.is_some());
    assert_eq!(n, 0, "{n} allocations in the composite law's run through the sensors");
}

/// The paper case replayed through the external law (`step_with_torque`, the
/// torques of a recorded run) and run by a user's law (`with_controller`): the same
/// control periods, contact events and log rows, no allocation.
#[test]
fn external_and_user_laws_allocate_nothing() {
    use flexarm::control::{Controller, Sensors};
    #[derive(Clone, Debug)]
    struct Hold([f64; 2]);
    impl Controller for Hold {
        fn name(&self) -> &str {
            "hold"
        }
        fn sample(&mut self, _m: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], flexarm::Error> {
            Ok([self.0[0] * s.a[1].cos(), self.0[1]])
        }
    }
    let text = include_str!("../examples/choi1998.toml");
    let sc = flexarm::Scenario::parse(text, None).unwrap();
    let mut recorded = Vec::with_capacity(15_001);
    let mut sim = Simulator::new(&sc).unwrap();
    while !sim.finished() {
        sim.step().unwrap();
        recorded.push(sim.torque());
    }
    let ext = flexarm::Scenario::parse(&text.replacen("kind = \"hamiltonian\"", "kind = \"external\"", 1), None).unwrap();
    let mut sim = Simulator::new(&ext).unwrap();
    let before = allocs();
    for tau in &recorded {
        sim.step_with_torque(*tau).unwrap();
    }
    let n = allocs() - before;
    assert!(sim.finished() && sim.stats().first_touch.is_some());
    assert_eq!(sim.log().len(), 7501);
    assert_eq!(n, 0, "{n} allocations in the external replay");

    // The same torques played back from a schedule (the command line's torque file).
    use flexarm::control::external::{External, TorqueSchedule};
    use flexarm::control::LambdaForm;
    let times: Vec<f64> = (0..recorded.len()).map(|k| k as f64 * 1e-3).collect();
    let schedule = TorqueSchedule::new(times, recorded.clone()).unwrap();
    let mut sim = Simulator::with_controller(&ext, Box::new(External::with_schedule(LambdaForm::Joint, schedule))).unwrap();
    let before = allocs();
    sim.run().unwrap();
    let n = allocs() - before;
    assert_eq!(sim.log().len(), 7501);
    assert_eq!(n, 0, "{n} allocations in the torque-file playback");

    let mut sim = Simulator::with_controller(&sc, Box::new(Hold([0.4, -0.02]))).unwrap();
    let before = allocs();
    sim.run().unwrap();
    let n = allocs() - before;
    assert_eq!(sim.log().len(), 7501);
    assert_eq!(n, 0, "{n} allocations in the run of a user's law");
}

/// The paper case closed by each baseline law (hybrid, composite, impedance,
/// force-pi, pd):
/// no allocation over the whole run.
#[test]
fn baseline_laws_allocate_nothing() {
    let text = include_str!("../examples/choi1998.toml");
    for kind in ["hybrid", "composite", "impedance", "force-pi", "pd"] {
        let sc = flexarm::Scenario::parse(&text.replacen("kind = \"hamiltonian\"", &format!("kind = \"{kind}\""), 1), None).unwrap();
        let mut sim = Simulator::new(&sc).unwrap();
        let n = control_period_allocations(&mut sim, None);
        assert!(sim.stats().first_touch.is_some(), "{kind}");
        assert_eq!(sim.log().len(), 7501);
        assert_eq!(n, 0, "{kind}: {n} allocations in the closed-loop run");
    }
}

/// The two-flexible-link arm (flexible link 1, issue 16): its dense inertia path
/// (assembly, Cholesky, closed-form velocity terms) allocates nothing per step
/// either, with each integrator, and neither does its simulator run (the example
/// scenario, free motion with damping on both links).
#[test]
fn two_flexible_links_allocate_nothing() {
    let mut p = ArmParams::choi1998(3);
    p.hub_mass = 0.3;
    p.damping_ratio = 0.01;
    p.link1_beam = Some(flexarm::model::Link1Beam {
        density: 2800.0,
        area: 1.6e-4,
        area_moment: 2.13e-10,
        youngs_modulus: 70e9,
        modes: 2,
        boundary: flexarm::beam::Boundary::ClampedMass,
        damping_ratio: 0.02,
        gauge_position: 0.0,
        axial_shortening: false,
    });
    // Joint 1's hub (a rotor) on link 1's root: without it the clamp's rotation
    // against the modes is nearly free, a fast, stiff mode.
    p.link1.mass = 0.0;
    p.link1.inertia = 5e-3;
    let model = Model::new(p).unwrap();
    let d = model.dof();
    assert_eq!(d, 7);
    for kind in IntegratorKind::ALL {
        let mut plant = Plant::new(model.clone());
        plant.tau = [0.3, -0.05];
        let mut y = vec![0.0; 2 * d];
        (y[0], y[1], y[2], y[4], y[d]) = (1.5, 0.4, 1e-3, 1e-3, 0.8);
        let n = held_steps_allocations(kind, &mut plant, &mut y, 2_000);
        assert_eq!(n, 0, "{}: {n} allocations in 2,000 steps", kind.name());
    }
    let text = include_str!("../examples/two-flexible-links.toml").replace("damping_ratio = 0.0", "damping_ratio = 0.02");
    let sc = flexarm::Scenario::parse(&text, None).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    let n = control_period_allocations(&mut sim, Some(200));
    assert_eq!(n, 0, "{n} allocations in 200 control periods of examples/two-flexible-links.toml");
}

/// The axial shortening (`arm.link2.axial_shortening`, issue 30): the paper's
/// closed loop with it (the rigid link 1's path with its terms, the circle's fast
/// gap path and solve with u_l, the laws' references with f(dE, u_l): the
/// Hamiltonian law, the rebuilt printed law with its brackets, a baseline), and the
/// two flexible links with both keys, allocate nothing over the run.
#[test]
fn axial_shortening_allocates_nothing() {
    let text = include_str!("../examples/choi1998.toml").replacen("[arm.link2]", "[arm.link2]\naxial_shortening = true", 1);
    for kind in ["hamiltonian", "hamiltonian-literal", "hybrid"] {
        let sc = flexarm::Scenario::parse(&text.replacen("kind = \"hamiltonian\"", &format!("kind = \"{kind}\""), 1), None).unwrap();
        let mut sim = Simulator::new(&sc).unwrap();
        let before = allocs();
        let mut steps = 0;
        // The printed law diverges after a while (docs/controller-literal.md): its
        // first 3000 periods.
        while !sim.finished() && (kind != "hamiltonian-literal" || steps < 3000) {
            sim.step().unwrap();
            steps += 1;
        }
        let n = allocs() - before;
        assert_eq!(n, 0, "{kind} with the key: {n} allocations");
    }
    let text = include_str!("../examples/two-flexible-links.toml")
        .replacen("modes = 2                # link 1's", "axial_shortening = true\nmodes = 2                # link 1's", 1)
        .replacen("[arm.link2]", "[arm.link2]\naxial_shortening = true", 1);
    let sc = flexarm::Scenario::parse(&text, None).unwrap();
    assert!(sc.experiment.arm.axial_shortening && sc.experiment.arm.link1_beam.as_ref().unwrap().axial_shortening);
    let mut sim = Simulator::new(&sc).unwrap();
    let n = control_period_allocations(&mut sim, Some(200));
    assert_eq!(n, 0, "{n} allocations in 200 control periods of two flexible links with both keys");
}

/// The log writer (`flexarm run`'s writer thread) allocates nothing per message:
/// the paper case's rows, handed over in batches of 256 as the run loop hands them
/// to the thread, encoded into the open chunk, compressed (zstd, the default) and
/// written, allocate only when a chunk closes (its chunk index and its message
/// index offsets, a few allocations each), once the first chunk has sized the
/// reused buffers.
#[test]
fn log_writer_allocates_nothing_per_message() {
    use flexarm::sim::Log;
    use flexarm_log::write::ChunkOptions;
    use flexarm_log::{Encoding, LogWriter};

    let duration = 4.0;
    let scenario = flexarm::Scenario::parse(include_str!("../examples/choi1998.toml"), None)
        .unwrap()
        .replace(&[("sim.duration".to_string(), toml::Value::Float(duration))])
        .unwrap();
    let mut sim = Simulator::new(&scenario).unwrap();
    let model = sim.model().clone();
    // A sink that never grows: its reallocations are not the writer's.
    let sink = Vec::with_capacity(16 << 20);
    let mut writer =
        LogWriter::with_options(sink, &scenario, &model, Encoding::Protobuf, ChunkOptions::default()).unwrap();
    let mut batch = Log { modes: sim.log().modes, ..Default::default() };
    let (mut batches, mut quiet_batches, mut counted) = (0u64, 0u64, 0u64);
    let mut rows_counted = 0usize;
    while !sim.finished() {
        sim.step().unwrap();
        if sim.log().len() >= 256 || (sim.finished() && !sim.log().is_empty()) {
            sim.swap_log(&mut batch);
            // The first simulated second (the first chunk and a bit): the buffers
            // reach their size.
            let warm = batch.t[0] >= 1.5;
            let before = allocs();
            writer.write_new_rows(&model, &batch).unwrap();
            writer.log_cleared();
            let made = allocs() - before;
            if warm {
                batches += 1;
                quiet_batches += u64::from(made == 0);
                counted += made;
                rows_counted += batch.len();
            }
            batch.clear();
        }
    }
    let (_, counts) = writer.finish().unwrap();
    let messages: u64 = counts.messages.values().sum();
    // Rows from 1.5 s on: at 500 Hz, (duration - 1.5) s of rows, each 4 to 6 messages.
    assert!(rows_counted >= 1000, "{rows_counted} rows counted");
    assert!(messages as usize >= 4 * rows_counted, "{messages} messages for {rows_counted} rows");
    // Chunks close once a simulated second: at most duration - 1 of them after the
    // warm-up, each allowed a few allocations; nothing scales with the messages.
    let chunks_closed = (duration - 1.0) as u64;
    assert!(counted <= 4 * chunks_closed, "{counted} allocations over {rows_counted} rows ({batches} batches)");
    assert!(2 * quiet_batches >= batches, "{quiet_batches} of {batches} batches allocated nothing");
}
