//! The C API called in-process as a master would, through its raw pointers:
//! the statuses of good and bad calls (a null instance, null arrays, a wrong
//! step, a NaN input, model exchange, a GUID of another FMU, the unsupported
//! state functions), the error state and fmi2Reset. No logger is given (a
//! variadic callback cannot be written in stable Rust): FMPy's tests read the
//! messages (tests/python/test_fmi.py).

use flexarm_fmi::api::*;
use flexarm_fmi::{Description, Part};
use std::ffi::{c_void, CString};
use std::ptr::{null, null_mut};

const OK: i32 = 0;
const ERROR: i32 = 3;

/// An FMU's resources folder for `part` of the paper case, and its GUID.
fn resources(part: Part) -> (std::path::PathBuf, String) {
    let sc = flexarm_core::Scenario::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/choi1998.toml")).unwrap();
    let model = sc.model().unwrap();
    let d = Description::new(part, &sc, &model);
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("flexarm-fmi-api-{}-{n}-{}", std::process::id(), part.name()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("scenario.toml"), &sc.text).unwrap();
    std::fs::write(dir.join("flexarm-fmu.toml"), format!("part = \"{}\"\nguid = \"{}\"\n", part.name(), d.guid)).unwrap();
    (dir, d.guid)
}

fn instantiate(part: Part, fmu_type: i32, guid: Option<&str>) -> *mut c_void {
    let (dir, own) = resources(part);
    let uri = CString::new(format!("file://{}", dir.display())).unwrap();
    let guid = CString::new(guid.unwrap_or(&own)).unwrap();
    let name = CString::new("test").unwrap();
    let c = unsafe { fmi2Instantiate(name.as_ptr(), fmu_type, guid.as_ptr(), uri.as_ptr(), null(), 0, 0) };
    // The unit has read its resources.
    let _ = std::fs::remove_dir_all(&dir);
    c
}

#[test]
fn good_and_bad_calls_give_their_statuses() {
    assert_eq!(fmi2DoStep(null_mut(), 0.0, 0.001, 0), ERROR);
    assert!(instantiate(Part::Plant, 0, None).is_null(), "model exchange is refused");
    assert!(instantiate(Part::Plant, 1, Some("{00000000-0000-0000-0000-000000000000}")).is_null(), "another FMU's GUID");
    let c = instantiate(Part::Plant, 1, None);
    assert!(!c.is_null());
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 0.01), OK);
    assert_eq!(fmi2EnterInitializationMode(c), OK);
    assert_eq!(fmi2ExitInitializationMode(c), OK);
    let (tau, vr_out) = ([0u32, 1], [100u32]);
    let mut theta = [0.0];
    unsafe {
        assert_eq!(fmi2GetReal(c, vr_out.as_ptr(), 1, theta.as_mut_ptr()), OK);
        assert_eq!(theta[0], 1.5, "theta_1 at the start");
        assert_eq!(fmi2SetReal(c, tau.as_ptr(), 2, [1.0, 0.0].as_ptr()), OK);
        assert_eq!(fmi2DoStep(c, 0.0, 0.001, 1), OK);
        assert_eq!(fmi2GetReal(c, vr_out.as_ptr(), 1, theta.as_mut_ptr()), OK);
        assert!(theta[0] > 1.5, "a positive torque turns joint 1 on");
        // A step of another size: fmi2Error, and the error state until fmi2Reset.
        assert_eq!(fmi2DoStep(c, 0.001, 0.0005, 1), ERROR);
        assert_eq!(fmi2DoStep(c, 0.001, 0.001, 1), ERROR);
        assert_eq!(fmi2Reset(c), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2ExitInitializationMode(c), OK);
        assert_eq!(fmi2DoStep(c, 0.0, 0.001, 1), OK);
        // Null arrays with elements, a NaN input, an unknown reference.
        assert_eq!(fmi2GetReal(c, null(), 1, theta.as_mut_ptr()), ERROR);
        assert_eq!(fmi2Reset(c), OK);
        assert_eq!(fmi2SetReal(c, tau.as_ptr(), 1, [f64::NAN].as_ptr()), ERROR);
        assert_eq!(fmi2Reset(c), OK);
        assert_eq!(fmi2SetReal(c, [99u32].as_ptr(), 1, [0.0].as_ptr()), ERROR);
        assert_eq!(fmi2Reset(c), OK);
        // Zero elements and null arrays: nothing to do.
        assert_eq!(fmi2GetReal(c, null(), 0, null_mut()), OK);
        // The state functions are not supported.
        let mut state = null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut state), ERROR);
        assert_eq!(std::ffi::CStr::from_ptr(fmi2GetVersion()).to_str(), Ok("2.0"));
        assert_eq!(std::ffi::CStr::from_ptr(fmi2GetTypesPlatform()).to_str(), Ok("default"));
        fmi2FreeInstance(c);
        fmi2FreeInstance(null_mut());
    }
}

#[test]
fn the_plant_stops_at_the_stop_time() {
    let c = instantiate(Part::Plant, 1, None);
    assert!(!c.is_null());
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 0.002), OK);
    assert_eq!(fmi2EnterInitializationMode(c), OK);
    assert_eq!(fmi2ExitInitializationMode(c), OK);
    assert_eq!(fmi2DoStep(c, 0.0, 0.001, 1), OK);
    assert_eq!(fmi2DoStep(c, 0.001, 0.001, 1), OK);
    let mut done = 0;
    unsafe {
        assert_eq!(fmi2GetBooleanStatus(c, 3, &mut done), OK);
        assert_eq!(done, 1);
        assert_eq!(fmi2DoStep(c, 0.002, 0.001, 1), ERROR, "no step past sim.duration");
        fmi2FreeInstance(c);
    }
}

#[test]
fn resource_locations_are_uris_or_paths() {
    assert_eq!(resource_path("file:///a/b%20c"), std::path::PathBuf::from("/a/b c"));
    assert_eq!(resource_path("file:/a/b"), std::path::PathBuf::from("/a/b"));
    assert_eq!(resource_path("file://localhost/a/b"), std::path::PathBuf::from("/a/b"));
    assert_eq!(resource_path("/a/b"), std::path::PathBuf::from("/a/b"));
}
