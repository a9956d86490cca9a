//! Fuzz target: the C interface's inputs (crates/flexarm-ffi), called as C
//! calls it: scenario text, then a sequence of operations on a plant and a
//! controller built from it, with torques and sensor samples of any bits
//! (NaN, infinities, headers of any size, version, dof, contact flag).
//!
//! Input: a little-endian u16 n, n bytes of scenario text, then operations
//! (one byte each, with their operands). Any panic is a bug, and so is a
//! caught one (`FLEXARM_ERROR_PANIC`). Beyond that: every status is one of the
//! documented ones, every failed call on a handle leaves a message on it, and
//! what a call that succeeds writes is finite, of the scenario's size.
#![no_main]

use flexarm_ffi::*;
use libfuzzer_sys::fuzz_target;
use std::ffi::{c_void, CStr};
use std::ptr::{null, null_mut};

const KINDS: [&CStr; 12] = [
    c"hamiltonian",
    c"hamiltonian-literal",
    c"hybrid",
    c"impedance",
    c"force-pi",
    c"pd",
    c"none",
    c"external",
    c"servo",
    c"state-space",
    c"no-such-law",
    c"",
];

/// At most this many plant periods per input (each input stays fast).
const MAX_PERIODS: usize = 400;

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> Option<u8> {
        let (&b, rest) = self.0.split_first()?;
        self.0 = rest;
        Some(b)
    }
    fn u64(&mut self) -> Option<u64> {
        let (head, rest) = self.0.split_first_chunk::<8>()?;
        self.0 = rest;
        Some(u64::from_le_bytes(*head))
    }
    fn f64(&mut self) -> Option<f64> {
        self.u64().map(f64::from_bits)
    }
}

/// Checks a status of a call on `handle` (null: a call with no handle).
fn checked(st: FlexarmStatus, handle: *const c_void) -> FlexarmStatus {
    assert!((FLEXARM_OK..=FLEXARM_ERROR_SIMULATION).contains(&st), "status {st}: {}", message(handle));
    if st != FLEXARM_OK && !handle.is_null() {
        assert!(!message(handle).is_empty(), "status {st} left no message");
    }
    st
}

fn message(handle: *const c_void) -> String {
    unsafe { CStr::from_ptr(flexarm_last_error(handle)) }.to_string_lossy().into_owned()
}

fn check_sample(s: &FlexarmSensors, dof: u32) {
    assert_eq!(s.dof, dof);
    assert!(s.in_contact <= 1);
    let d = dof as usize;
    let fields = [s.t, s.tip_x, s.tip_y, s.tip_deflection, s.strain_gauge_angle, s.link1_strain_gauge_angle, s.normal_force];
    assert!(fields.iter().chain(&s.a[..d]).chain(&s.a_dot[..d]).all(|v| v.is_finite()), "{s:?}");
}

fuzz_target!(|data: &[u8]| {
    let mut input = Bytes(data);
    let (Some(lo), Some(hi)) = (input.u8(), input.u8()) else { return };
    let n = (usize::from(lo) | usize::from(hi) << 8).min(input.0.len());
    let (text, ops) = input.0.split_at(n);
    let mut ops = Bytes(ops);
    unsafe {
        let mut sc = null_mut();
        assert_eq!(flexarm_scenario_new(&mut sc), FLEXARM_OK);
        let scv = sc as *const c_void;
        if checked(flexarm_scenario_parse(sc, text.as_ptr().cast(), text.len(), c"fuzz.toml".as_ptr()), scv) != FLEXARM_OK {
            assert!(message(scv).starts_with("fuzz.toml"), "{}", message(scv));
            let mut plant = null_mut();
            assert_ne!(checked(flexarm_plant_new(sc, &mut plant), scv), FLEXARM_OK);
            assert!(plant.is_null());
            assert_eq!(flexarm_scenario_free(sc), FLEXARM_OK);
            return;
        }
        let mut info = FlexarmInfo::default();
        assert_eq!(checked(flexarm_scenario_info(sc, &mut info), scv), FLEXARM_OK);
        let (mut ctrl, mut plant) = (null_mut(), null_mut());
        checked(flexarm_controller_new(sc, null(), &mut ctrl), scv);
        checked(flexarm_plant_new(sc, &mut plant), scv);
        let (cv, pv) = (ctrl as *const c_void, plant as *const c_void);
        let mut s = FlexarmSensors::new();
        let mut tau = FlexarmTorques::default();
        if !plant.is_null() && checked(flexarm_plant_sensors(plant, &mut s), pv) == FLEXARM_OK {
            check_sample(&s, info.dof);
        }
        let mut periods = 0;
        while let Some(op) = ops.u8() {
            match op % 10 {
                0 => {
                    let (Some(a), Some(b)) = (ops.f64(), ops.f64()) else { break };
                    periods += 1;
                    let t = FlexarmTorques::new([a, b]);
                    if checked(flexarm_plant_step(plant, &t, &mut s), pv) == FLEXARM_OK {
                        check_sample(&s, info.dof);
                    }
                }
                1 => {
                    // A sample with one 8-byte word replaced (the header's too).
                    let (Some(k), Some(w)) = (ops.u8(), ops.u64()) else { break };
                    let mut b = s;
                    let words = std::mem::size_of::<FlexarmSensors>() / 8;
                    (&mut b as *mut FlexarmSensors as *mut u64).add(usize::from(k) % words).write(w);
                    if checked(flexarm_controller_step(ctrl, &b, &mut tau), cv) == FLEXARM_OK {
                        assert!(tau.tau.iter().all(|v| v.is_finite()));
                    }
                }
                2 => {
                    // The closed loop for up to 64 periods.
                    let Some(k) = ops.u8() else { break };
                    for _ in 0..(k % 64) {
                        if periods >= MAX_PERIODS || checked(flexarm_controller_step(ctrl, &s, &mut tau), cv) != FLEXARM_OK {
                            break;
                        }
                        periods += 1;
                        if checked(flexarm_plant_step(plant, &tau, &mut s), pv) != FLEXARM_OK {
                            break;
                        }
                        check_sample(&s, info.dof);
                    }
                }
                3 => {
                    checked(flexarm_plant_reset(plant), pv);
                }
                4 => {
                    checked(flexarm_controller_reset(ctrl), cv);
                }
                5 => {
                    let mut st = FlexarmState::default();
                    if checked(flexarm_plant_state(plant, &mut st), pv) == FLEXARM_OK {
                        let d = st.dof as usize;
                        assert_eq!(st.dof, info.dof);
                        assert!(st.a[..d].iter().chain(&st.a_dot[..d]).chain(&st.p[..d]).all(|v| v.is_finite()));
                        assert!(st.t >= 0.0 && st.t <= info.duration + info.period);
                    }
                }
                6 => {
                    let Some(seed) = ops.u64() else { break };
                    checked(flexarm_plant_set_sensor_seed(plant, seed), pv);
                }
                7 => {
                    let mut b = FlexarmSensors::new();
                    if checked(flexarm_plant_true_sensors(plant, &mut b), pv) == FLEXARM_OK {
                        check_sample(&b, info.dof);
                    }
                }
                8 => {
                    let Some(k) = ops.u8() else { break };
                    let mut other = null_mut();
                    if checked(flexarm_controller_new(sc, KINDS[usize::from(k) % KINDS.len()].as_ptr(), &mut other), scv) == FLEXARM_OK {
                        assert_eq!(flexarm_controller_free(ctrl), FLEXARM_OK);
                        ctrl = other;
                    }
                }
                _ => {
                    // A struct header of any size and version.
                    let Some(w) = ops.u64() else { break };
                    let mut b = s;
                    (&mut b as *mut FlexarmSensors as *mut u64).write(w);
                    let st = checked(flexarm_plant_sensors(plant, &mut b), pv);
                    if w as u32 as usize != std::mem::size_of::<FlexarmSensors>() || (w >> 32) as u32 != FLEXARM_ABI_VERSION {
                        assert!(st != FLEXARM_OK);
                    }
                }
            }
            if periods >= MAX_PERIODS {
                break;
            }
        }
        assert_eq!(flexarm_plant_free(plant), FLEXARM_OK);
        assert_eq!(flexarm_controller_free(ctrl), FLEXARM_OK);
        assert_eq!(flexarm_scenario_free(sc), FLEXARM_OK);
    }
});
