//! The C interface called as C calls it (the `extern "C"` functions through
//! raw pointers): the loops it builds against the simulator's own, to the bit,
//! and every kind of bad input turned into a status and a message.

use flexarm_core::sim::Simulator;
use flexarm_core::Scenario;
use flexarm_ffi::*;
use std::ffi::{c_void, CStr};
use std::path::PathBuf;
use std::ptr::{null, null_mut};

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(name)
}

/// The message a handle keeps.
fn message(handle: *const c_void) -> String {
    unsafe { CStr::from_ptr(flexarm_last_error(handle)) }.to_str().unwrap().to_string()
}

/// A scenario handle of `text` (edited by `edit` first), named `name`.
fn scenario_of_text(text: &str, name: &str) -> (*mut FlexarmScenario, FlexarmStatus) {
    let mut sc = null_mut();
    unsafe {
        assert_eq!(flexarm_scenario_new(&mut sc), FLEXARM_OK);
        let name = std::ffi::CString::new(name).unwrap();
        let st = flexarm_scenario_parse(sc, text.as_ptr().cast(), text.len(), name.as_ptr());
        (sc, st)
    }
}

fn scenario(file: &str, edit: impl Fn(String) -> String) -> *mut FlexarmScenario {
    let path = example(file);
    let text = edit(std::fs::read_to_string(&path).unwrap());
    let (sc, st) = scenario_of_text(&text, path.to_str().unwrap());
    assert_eq!(st, FLEXARM_OK, "{}", message(sc as *const c_void));
    sc
}

fn shorter(seconds: f64) -> impl Fn(String) -> String {
    move |t| t.replace("duration = 15.0", &format!("duration = {seconds}"))
}

/// Runs the loop plant + law through the C interface to the end; returns the
/// torques of every period and the final state.
fn c_loop(sc: *mut FlexarmScenario, kind: Option<&str>) -> (Vec<[f64; 2]>, FlexarmState, FlexarmSensors) {
    unsafe {
        let (mut ctrl, mut plant) = (null_mut(), null_mut());
        let kind = kind.map(|k| std::ffi::CString::new(k).unwrap());
        let st = flexarm_controller_new(sc, kind.as_ref().map_or(null(), |k| k.as_ptr()), &mut ctrl);
        assert_eq!(st, FLEXARM_OK, "{}", message(sc as *const c_void));
        assert_eq!(flexarm_plant_new(sc, &mut plant), FLEXARM_OK, "{}", message(sc as *const c_void));
        let (mut s, mut tau, mut state) = (FlexarmSensors::new(), FlexarmTorques::default(), FlexarmState::default());
        assert_eq!(flexarm_plant_sensors(plant, &mut s), FLEXARM_OK);
        let mut torques = Vec::new();
        loop {
            assert_eq!(flexarm_plant_state(plant, &mut state), FLEXARM_OK);
            if state.finished != 0 {
                break;
            }
            let st = flexarm_controller_step(ctrl, &s, &mut tau);
            assert_eq!(st, FLEXARM_OK, "{}", message(ctrl as *const c_void));
            torques.push(tau.tau);
            let st = flexarm_plant_step(plant, &tau, &mut s);
            assert_eq!(st, FLEXARM_OK, "{}", message(plant as *const c_void));
        }
        // Past the end: nothing done, a status that says so.
        assert_eq!(flexarm_plant_step(plant, &tau, &mut s), FLEXARM_FINISHED);
        assert!(message(plant as *const c_void).contains("reached its duration"));
        assert_eq!(flexarm_plant_free(plant), FLEXARM_OK);
        assert_eq!(flexarm_controller_free(ctrl), FLEXARM_OK);
        (torques, state, s)
    }
}

/// The simulator's own run of the same scenario text: commanded torques per
/// period, final state, final normal force of the log.
fn own_loop(file: &str, edit: impl Fn(String) -> String) -> (Vec<[f64; 2]>, Vec<f64>, f64) {
    let path = example(file);
    let text = edit(std::fs::read_to_string(&path).unwrap());
    let sc = Scenario::parse(&text, Some(path.display().to_string())).unwrap();
    let mut sim = Simulator::new(&sc).unwrap();
    let mut torques = Vec::new();
    while !sim.finished() {
        sim.step().unwrap();
        torques.push(sim.commanded_torque());
    }
    let force = *sim.log().normal_force.last().unwrap();
    (torques, sim.state().to_vec(), force)
}

/// The paper case for 0.1 s: its scenario, a controller, a plant and the
/// plant's first sample.
unsafe fn short_paper_case() -> (*mut FlexarmScenario, *mut FlexarmController, *mut FlexarmPlant, FlexarmSensors) {
    let sc = scenario("choi1998.toml", shorter(0.1));
    let (mut ctrl, mut plant) = (null_mut(), null_mut());
    assert_eq!(flexarm_controller_new(sc, null(), &mut ctrl), FLEXARM_OK);
    assert_eq!(flexarm_plant_new(sc, &mut plant), FLEXARM_OK);
    let mut s = FlexarmSensors::new();
    assert_eq!(flexarm_plant_sensors(plant, &mut s), FLEXARM_OK);
    (sc, ctrl, plant, s)
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn ideal_loop_through_the_c_interface_is_the_simulators_to_the_bit() {
    // 4 s: the approach, the touch at 3.64 s and the start of contact.
    let edit = shorter(4.0);
    let sc = scenario("choi1998.toml", &edit);
    let (c_tau, state, s) = c_loop(sc, None);
    let (own_tau, own_state, own_force) = own_loop("choi1998.toml", &edit);
    assert_eq!(c_tau.len(), 4000);
    assert_eq!(c_tau.len(), own_tau.len());
    for (k, (a, b)) in c_tau.iter().zip(&own_tau).enumerate() {
        assert_eq!(bits(a), bits(b), "period {k}: torques differ");
    }
    let d = state.dof as usize;
    let mut y = state.a[..d].to_vec();
    y.extend_from_slice(&state.p[..d]);
    assert_eq!(bits(&y), bits(&own_state), "final state [a; p]");
    assert_eq!(s.normal_force.to_bits(), own_force.to_bits());
    assert!(s.normal_force > 1.0, "in contact at the end: {}", s.normal_force);
    unsafe { flexarm_scenario_free(sc) };
}

#[test]
fn loop_through_sensor_and_actuator_chains_is_the_simulators_to_the_bit() {
    // rig-loop.toml: [sensors] (encoder counts, a 40 Hz rate filter, gauge
    // noise) and an actuator (1 ms delay, current limits); the plant hands out
    // the measured sample. The Hamiltonian law does not survive that loop (the
    // run stops at t = 2.779 s, on purpose: docs/controller.md): to 2.5 s the
    // loops agree to the bit, and the C loop diverges where the simulator does.
    let edit = shorter(2.5);
    let sc = scenario("rig-loop.toml", &edit);
    let mut info = FlexarmInfo::default();
    assert_eq!(unsafe { flexarm_scenario_info(sc, &mut info) }, FLEXARM_OK);
    assert_eq!(info.measures, 1);
    let (c_tau, state, _) = c_loop(sc, None);
    let (own_tau, own_state, _) = own_loop("rig-loop.toml", &edit);
    assert_eq!(c_tau.len(), 2500);
    assert_eq!(c_tau.len(), own_tau.len());
    for (k, (a, b)) in c_tau.iter().zip(&own_tau).enumerate() {
        assert_eq!(bits(a), bits(b), "period {k}: torques differ");
    }
    let d = state.dof as usize;
    let mut y = state.a[..d].to_vec();
    y.extend_from_slice(&state.p[..d]);
    assert_eq!(bits(&y), bits(&own_state));
    unsafe { flexarm_scenario_free(sc) };

    let sc = scenario("rig-loop.toml", shorter(3.0));
    let own = Simulator::new(&Scenario::load(example("rig-loop.toml")).unwrap()).unwrap().run().unwrap_err().to_string();
    assert!(own.contains("t = 2.779 s"), "{own}");
    unsafe {
        let (mut ctrl, mut plant) = (null_mut(), null_mut());
        assert_eq!(flexarm_controller_new(sc, null(), &mut ctrl), FLEXARM_OK);
        assert_eq!(flexarm_plant_new(sc, &mut plant), FLEXARM_OK);
        let (mut s, mut tau) = (FlexarmSensors::new(), FlexarmTorques::default());
        assert_eq!(flexarm_plant_sensors(plant, &mut s), FLEXARM_OK);
        let status = loop {
            assert_eq!(flexarm_controller_step(ctrl, &s, &mut tau), FLEXARM_OK);
            let st = flexarm_plant_step(plant, &tau, &mut s);
            if st != FLEXARM_OK {
                break st;
            }
        };
        assert_eq!(status, FLEXARM_ERROR_SIMULATION);
        assert_eq!(message(plant as *const c_void), own);
        flexarm_plant_free(plant);
        flexarm_controller_free(ctrl);
        flexarm_scenario_free(sc);
    }
}

#[test]
fn every_other_shipped_law_builds_and_runs_through_the_registry() {
    // The laws that need nothing beyond the paper case's scenario; a short run
    // each, compared with the simulator running the same law.
    for kind in ["hybrid", "impedance", "force-pi", "pd", "hamiltonian-literal", "none"] {
        let edit = move |t: String| shorter(0.5)(t).replace("kind = \"hamiltonian\"", &format!("kind = \"{kind}\""));
        let sc = scenario("choi1998.toml", shorter(0.5));
        let (c_tau, _, _) = c_loop(sc, Some(kind));
        let (own_tau, _, _) = own_loop("choi1998.toml", edit);
        if kind != "none" {
            // (The simulator runs "none" without periods.)
            assert_eq!(c_tau.len(), own_tau.len(), "{kind}");
            for (k, (a, b)) in c_tau.iter().zip(&own_tau).enumerate() {
                assert_eq!(bits(a), bits(b), "{kind}, period {k}");
            }
        }
        assert!(c_tau.iter().all(|t| t[0].is_finite() && t[1].is_finite()));
        unsafe { flexarm_scenario_free(sc) };
    }
}

#[test]
fn resets_start_the_loop_again_exactly() {
    let sc = scenario("choi1998.toml", shorter(0.2));
    unsafe {
        let (mut ctrl, mut plant) = (null_mut(), null_mut());
        assert_eq!(flexarm_controller_new(sc, null(), &mut ctrl), FLEXARM_OK);
        assert_eq!(flexarm_plant_new(sc, &mut plant), FLEXARM_OK);
        let mut runs = Vec::new();
        for _ in 0..2 {
            let (mut s, mut tau) = (FlexarmSensors::new(), FlexarmTorques::default());
            assert_eq!(flexarm_plant_sensors(plant, &mut s), FLEXARM_OK);
            let mut trace = Vec::new();
            loop {
                assert_eq!(flexarm_controller_step(ctrl, &s, &mut tau), FLEXARM_OK);
                match flexarm_plant_step(plant, &tau, &mut s) {
                    FLEXARM_OK => trace.extend([s.t, s.a[0], s.a[1], tau.tau[0], tau.tau[1]].map(f64::to_bits)),
                    FLEXARM_FINISHED => break,
                    st => panic!("{st}: {}", message(plant as *const c_void)),
                }
            }
            runs.push(trace);
            assert_eq!(flexarm_plant_reset(plant), FLEXARM_OK);
            assert_eq!(flexarm_controller_reset(ctrl), FLEXARM_OK);
        }
        assert_eq!(runs[0].len(), 200 * 5);
        assert_eq!(runs[0], runs[1]);
        flexarm_plant_free(plant);
        flexarm_controller_free(ctrl);
        flexarm_scenario_free(sc);
    }
}

#[test]
fn bad_toml_is_a_scenario_status_naming_the_key_and_range() {
    let path = example("choi1998.toml");
    let text = std::fs::read_to_string(&path).unwrap().replace("rate_hz = 1000.0", "rate_hz = -5.0");
    let (sc, st) = scenario_of_text(&text, "bad.toml");
    assert_eq!(st, FLEXARM_ERROR_SCENARIO);
    let m = message(sc as *const c_void);
    assert!(m.starts_with("bad.toml:") && m.contains("key `controller.rate_hz`") && m.contains("-5"), "{m}");
    // The handle holds no scenario: building on it says so.
    let mut plant = null_mut();
    assert_eq!(unsafe { flexarm_plant_new(sc, &mut plant) }, FLEXARM_ERROR_INVALID);
    assert!(message(sc as *const c_void).contains("holds no scenario"));
    assert!(plant.is_null());
    // Not TOML at all; not UTF-8.
    let (sc2, st) = scenario_of_text("[arm\nx = ", "broken.toml");
    assert_eq!(st, FLEXARM_ERROR_SCENARIO);
    assert!(message(sc2 as *const c_void).starts_with("broken.toml:1:"), "{}", message(sc2 as *const c_void));
    let bytes = [b'a', 0xff, b'b'];
    let st = unsafe { flexarm_scenario_parse(sc2, bytes.as_ptr().cast(), 3, null()) };
    assert_eq!(st, FLEXARM_ERROR_SCENARIO);
    assert!(message(sc2 as *const c_void).contains("not UTF-8"));
    // A bad law name is checked as the key would be.
    let good = scenario("choi1998.toml", |t| t);
    let mut ctrl = null_mut();
    let st = unsafe { flexarm_controller_new(good, c"no-such-law".as_ptr(), &mut ctrl) };
    assert_eq!(st, FLEXARM_ERROR_SCENARIO);
    assert!(message(good as *const c_void).contains("controller.kind"), "{}", message(good as *const c_void));
    // A law that takes its torques from the caller has no place in a controller handle.
    let st = unsafe { flexarm_controller_new(good, c"external".as_ptr(), &mut ctrl) };
    assert_eq!(st, FLEXARM_ERROR_INVALID);
    assert!(ctrl.is_null());
    unsafe {
        flexarm_scenario_free(sc);
        flexarm_scenario_free(sc2);
        flexarm_scenario_free(good);
    }
}

#[test]
fn null_pointers_are_a_status_never_a_crash() {
    unsafe {
        let mut s = FlexarmSensors::new();
        let mut tau = FlexarmTorques::default();
        assert_eq!(flexarm_plant_step(null_mut(), &tau, &mut s), FLEXARM_ERROR_NULL);
        assert_eq!(flexarm_controller_step(null_mut(), &s, &mut tau), FLEXARM_ERROR_NULL);
        assert_eq!(flexarm_scenario_parse(null_mut(), c"".as_ptr(), 0, null()), FLEXARM_ERROR_NULL);
        assert_eq!(flexarm_scenario_new(null_mut()), FLEXARM_ERROR_NULL);
        assert_eq!(flexarm_sensors_init(null_mut()), FLEXARM_ERROR_NULL);
        assert_eq!(message(null()), "null handle");
        // Frees of NULL do nothing, as free(NULL) does.
        assert_eq!(flexarm_plant_free(null_mut()), FLEXARM_OK);

        let sc = scenario("choi1998.toml", shorter(0.1));
        let (mut ctrl, mut plant) = (null_mut(), null_mut());
        assert_eq!(flexarm_controller_new(sc, null(), null_mut()), FLEXARM_ERROR_NULL);
        assert_eq!(flexarm_controller_new(sc, null(), &mut ctrl), FLEXARM_OK);
        assert_eq!(flexarm_plant_new(sc, &mut plant), FLEXARM_OK);
        assert_eq!(flexarm_scenario_parse(sc, null(), 4, null()), FLEXARM_ERROR_NULL);
        assert_eq!(flexarm_plant_step(plant, null(), &mut s), FLEXARM_ERROR_NULL);
        assert!(message(plant as *const c_void).contains("FlexarmTorques pointer is null"));
        assert_eq!(flexarm_plant_sensors(plant, null_mut()), FLEXARM_ERROR_NULL);
        assert_eq!(flexarm_controller_step(ctrl, null(), &mut tau), FLEXARM_ERROR_NULL);
        assert_eq!(flexarm_controller_step(ctrl, &s, null_mut()), FLEXARM_ERROR_NULL);
        // The sensors out-pointer of a plant step may be NULL.
        assert_eq!(flexarm_plant_sensors(plant, &mut s), FLEXARM_OK);
        assert_eq!(flexarm_controller_step(ctrl, &s, &mut tau), FLEXARM_OK);
        assert_eq!(flexarm_plant_step(plant, &tau, null_mut()), FLEXARM_OK);
        // A handle of another kind is refused by its magic number.
        assert_eq!(flexarm_plant_step(ctrl as *mut FlexarmPlant, &tau, &mut s), FLEXARM_ERROR_HANDLE);
        assert_eq!(flexarm_controller_free(plant as *mut FlexarmController), FLEXARM_ERROR_HANDLE);
        let not_a_handle = [0u64; 4];
        assert_eq!(flexarm_plant_reset(not_a_handle.as_ptr() as *mut FlexarmPlant), FLEXARM_ERROR_HANDLE);
        assert!(message(not_a_handle.as_ptr().cast()).contains("not a live flexarm handle"));
        // A message is cleared by the next call that succeeds.
        assert_eq!(flexarm_plant_sensors(plant, &mut s), FLEXARM_OK);
        assert_eq!(message(plant as *const c_void), "");
        flexarm_plant_free(plant);
        flexarm_controller_free(ctrl);
        flexarm_scenario_free(sc);
    }
}

#[test]
fn nan_and_out_of_range_inputs_are_invalid_and_change_nothing() {
    unsafe {
        let (sc, ctrl, plant, mut s) = short_paper_case();
        let mut tau = FlexarmTorques::default();
        let d = s.dof as usize;

        // Each field of the sample made NaN in turn; then a wrong dof, a contact
        // flag other than 0/1. The law's state is untouched: its torques at the
        // good sample afterwards are those of a fresh law.
        let mut bad: Vec<(FlexarmSensors, &str)> = Vec::new();
        for (i, name) in ["t", "tip_x", "tip_y", "tip_deflection", "strain_gauge_angle", "link1_strain_gauge_angle", "normal_force"]
            .iter()
            .enumerate()
        {
            let mut b = s;
            match i {
                0 => b.t = f64::NAN,
                1 => b.tip_x = f64::NAN,
                2 => b.tip_y = f64::INFINITY,
                3 => b.tip_deflection = f64::NAN,
                4 => b.strain_gauge_angle = f64::NAN,
                5 => b.link1_strain_gauge_angle = f64::NEG_INFINITY,
                _ => b.normal_force = f64::NAN,
            }
            bad.push((b, name));
        }
        for i in 0..d {
            let mut b = s;
            b.a[i] = f64::NAN;
            bad.push((b, "a["));
            let mut b = s;
            b.a_dot[i] = f64::NAN;
            bad.push((b, "a_dot["));
        }
        let mut b = s;
        b.dof += 1;
        bad.push((b, "dof"));
        let mut b = s;
        b.in_contact = 2;
        bad.push((b, "in_contact"));
        for (b, name) in &bad {
            assert_eq!(flexarm_controller_step(ctrl, b, &mut tau), FLEXARM_ERROR_INVALID, "{name}");
            assert!(message(ctrl as *const c_void).contains(name), "{name}: {}", message(ctrl as *const c_void));
        }
        // Unused coordinates beyond dof are not read.
        let mut b = s;
        b.a[d] = f64::NAN;
        assert_eq!(flexarm_controller_step(ctrl, &b, &mut tau), FLEXARM_OK);
        let mut fresh = null_mut();
        assert_eq!(flexarm_controller_new(sc, null(), &mut fresh), FLEXARM_OK);
        let mut tau_fresh = FlexarmTorques::default();
        assert_eq!(flexarm_controller_step(fresh, &s, &mut tau_fresh), FLEXARM_OK);
        assert_eq!(bits(&tau.tau), bits(&tau_fresh.tau));

        // NaN torques to the plant: refused, the plant still at the period's start.
        let mut st = FlexarmState::default();
        for t in [[f64::NAN, 0.0], [0.0, f64::INFINITY]] {
            assert_eq!(flexarm_plant_step(plant, &FlexarmTorques::new(t), &mut s), FLEXARM_ERROR_INVALID);
            assert!(message(plant as *const c_void).contains("must be finite"));
        }
        assert_eq!(flexarm_plant_state(plant, &mut st), FLEXARM_OK);
        assert_eq!(st.t, 0.0);
        // Seeding sensors the scenario lacks.
        assert_eq!(flexarm_plant_set_sensor_seed(plant, 3), FLEXARM_ERROR_INVALID);
        flexarm_plant_free(plant);
        flexarm_controller_free(ctrl);
        flexarm_controller_free(fresh);
        flexarm_scenario_free(sc);
    }
}

#[test]
fn wrong_size_or_version_is_refused_before_anything_is_read_or_written() {
    unsafe {
        let (sc, ctrl, plant, mut s) = short_paper_case();
        let mut tau = FlexarmTorques::default();

        // A smaller (older or mistaken) struct: only its 8-byte header is read.
        let mut small = [0u64; 2];
        small[0] = 16 | (u64::from(FLEXARM_ABI_VERSION) << 32);
        assert_eq!(flexarm_plant_sensors(plant, small.as_mut_ptr().cast()), FLEXARM_ERROR_SIZE);
        assert_eq!(small[1], 0, "nothing written past the header");
        assert!(message(plant as *const c_void).contains("FlexarmSensors.size is 16"));
        assert_eq!(flexarm_controller_step(ctrl, small.as_ptr().cast(), &mut tau), FLEXARM_ERROR_SIZE);
        let mut b = s;
        b.version = FLEXARM_ABI_VERSION + 1;
        assert_eq!(flexarm_controller_step(ctrl, &b, &mut tau), FLEXARM_ERROR_SIZE);
        assert!(message(ctrl as *const c_void).contains("version"));
        let mut t = FlexarmTorques { size: 0, ..FlexarmTorques::default() };
        assert_eq!(flexarm_controller_step(ctrl, &s, &mut t), FLEXARM_ERROR_SIZE);
        assert_eq!(flexarm_plant_step(plant, &t, &mut s), FLEXARM_ERROR_SIZE);
        let mut info = FlexarmInfo::default();
        info.size += 8;
        assert_eq!(flexarm_scenario_info(sc, &mut info), FLEXARM_ERROR_SIZE);
        let mut state = FlexarmState { version: 0, ..FlexarmState::default() };
        assert_eq!(flexarm_plant_state(plant, &mut state), FLEXARM_ERROR_SIZE);
        // The plant did not move.
        let mut state = FlexarmState::default();
        assert_eq!(flexarm_plant_state(plant, &mut state), FLEXARM_OK);
        assert_eq!(state.t, 0.0);
        flexarm_plant_free(plant);
        flexarm_controller_free(ctrl);
        flexarm_scenario_free(sc);
    }
}

#[test]
fn the_documented_layouts_hold() {
    use std::mem::{offset_of, size_of};
    assert_eq!(size_of::<FlexarmSensors>(), 1096);
    assert_eq!(offset_of!(FlexarmSensors, t), 16);
    assert_eq!(offset_of!(FlexarmSensors, normal_force), 64);
    assert_eq!(offset_of!(FlexarmSensors, a), 72);
    assert_eq!(offset_of!(FlexarmSensors, a_dot), 584);
    assert_eq!(size_of::<FlexarmTorques>(), 24);
    assert_eq!(offset_of!(FlexarmTorques, tau), 8);
    assert_eq!(size_of::<FlexarmInfo>(), 48);
    assert_eq!(offset_of!(FlexarmInfo, period), 24);
    assert_eq!(offset_of!(FlexarmInfo, rate_hz), 40);
    assert_eq!(size_of::<FlexarmState>(), 1600);
    assert_eq!(offset_of!(FlexarmState, t), 24);
    assert_eq!(offset_of!(FlexarmState, tau_commanded), 48);
    assert_eq!(offset_of!(FlexarmState, a), 64);
    assert_eq!(offset_of!(FlexarmState, a_dot), 576);
    assert_eq!(offset_of!(FlexarmState, p), 1088);
}

#[test]
fn handles_are_independent_and_can_move_between_threads() {
    // Two plants and laws of one scenario, each pair on its own thread, equal.
    let sc = scenario("choi1998.toml", shorter(0.3));
    let sc_addr = sc as usize;
    let run = move || {
        let (tau, _, _) = c_loop(sc_addr as *mut FlexarmScenario, None);
        tau
    };
    // (The scenario handle is only read by the builders here, one thread at a time.)
    let first = run();
    let second = std::thread::spawn(run).join().unwrap();
    assert_eq!(first.len(), 300);
    assert_eq!(first, second);
    unsafe { flexarm_scenario_free(sc) };
}

