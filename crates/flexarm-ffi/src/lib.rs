//! The C interface of flexarm: a scenario, a controller (any shipped law) and a
//! plant (the simulator with the caller's torques), each behind a handle
//! (docs/c.md).
//!
//! - `flexarm_scenario_new` + `flexarm_scenario_parse`: scenario TOML text,
//!   checked as `flexarm check` checks a file (errors name the key, the line
//!   and column, the valid range).
//! - `flexarm_controller_new`: the law `controller.kind` names (or another
//!   shipped one), built by the core's one registry; `flexarm_controller_step`
//!   maps a sensor sample to two torques, `flexarm_controller_reset` restores
//!   the law as built.
//! - `flexarm_plant_new`: the scenario's simulator with the law replaced by the
//!   caller (`controller.kind = "external"` in effect): `flexarm_plant_step`
//!   holds two torques over one control period and returns the sensors at its
//!   end, through the simulator's own sampling (`[sensors]` and `[actuator]`
//!   chains included); `flexarm_plant_state` reads the true state,
//!   `flexarm_plant_reset` starts the run again.
//!
//! Every entry point returns a `FlexarmStatus` (0 success) and runs inside
//! `catch_unwind`: no panic crosses the boundary. A call's message is kept on
//! the handle it was given (`flexarm_last_error`); a constructor's on the
//! scenario handle it was given. No global state: handles are independent, and
//! each is used by one thread at a time (a handle may move between threads;
//! two threads calling on one handle at once is undefined behaviour).
//!
//! The ideal loop through this interface is flexarm's own to the bit: the plant
//! hands out the sample the simulator hands its law, the controller gives that
//! sample to the law unchanged, and the plant holds the torques as the
//! simulator holds its law's (crates/flexarm-ffi/tests/c_example.rs).

#![allow(clippy::missing_safety_doc)]

mod handle;
mod status;
mod types;

pub use status::*;
pub use types::*;

use flexarm_core::control::{registry, Controller, External};
use flexarm_core::sim::{ContactMode, SensorReading, Simulator};
use flexarm_core::{Model, Scenario};
use handle::{c_str, call, check_out, check_out_struct, free, guard, new_handle, read_in, write_out, Fail, Outcome, CONTROLLER, PLANT, SCENARIO};
use std::ffi::{c_char, c_void};

/// A scenario handle (opaque).
pub struct FlexarmScenario {
    _opaque: [u8; 0],
}

/// A controller handle (opaque).
pub struct FlexarmController {
    _opaque: [u8; 0],
}

/// A plant handle (opaque).
pub struct FlexarmPlant {
    _opaque: [u8; 0],
}

/// What a scenario handle holds.
struct ScenarioObj {
    scenario: Option<Scenario>,
}

impl ScenarioObj {
    fn get(&self) -> Outcome<&Scenario> {
        self.scenario.as_ref().ok_or_else(|| Fail::invalid("the scenario handle holds no scenario yet: call flexarm_scenario_parse first"))
    }
}

/// What a controller handle holds.
struct ControllerObj {
    model: Model,
    law: Box<dyn Controller>,
    /// The law as built, for the reset.
    initial: Box<dyn Controller>,
    /// The control period handed to the law, s.
    period: f64,
}

/// What a plant handle holds.
struct PlantObj {
    sim: Simulator,
}

// ---------------------------------------------------------------------------
// Library-wide

/// The library's version ("0.1.0"), a static string.
#[no_mangle]
pub extern "C" fn flexarm_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr() as *const c_char
}

/// The name of `status` ("FLEXARM_OK", "FLEXARM_ERROR_NULL", ...), a static string.
#[no_mangle]
pub extern "C" fn flexarm_status_name(status: FlexarmStatus) -> *const c_char {
    status::name(status).as_ptr()
}

/// The message of the last call on `handle` (a scenario, controller or plant
/// handle) that did not return `FLEXARM_OK`; an empty string after a call that
/// did. Valid until the next call on the handle or its free. For a null
/// pointer or a pointer that is no live handle, a static message saying so
/// (such calls store no message: there is no handle to keep it).
#[no_mangle]
pub unsafe extern "C" fn flexarm_last_error(handle: *const c_void) -> *const c_char {
    handle::last_error(handle)
}

/// Zeroes `*sensors` and sets its `size` and `version`.
#[no_mangle]
pub unsafe extern "C" fn flexarm_sensors_init(sensors: *mut FlexarmSensors) -> FlexarmStatus {
    init(sensors)
}

/// Zeroes `*torques` and sets its `size` and `version`.
#[no_mangle]
pub unsafe extern "C" fn flexarm_torques_init(torques: *mut FlexarmTorques) -> FlexarmStatus {
    init(torques)
}

/// Zeroes `*info` and sets its `size` and `version`.
#[no_mangle]
pub unsafe extern "C" fn flexarm_info_init(info: *mut FlexarmInfo) -> FlexarmStatus {
    init(info)
}

/// Zeroes `*state` and sets its `size` and `version`.
#[no_mangle]
pub unsafe extern "C" fn flexarm_state_init(state: *mut FlexarmState) -> FlexarmStatus {
    init(state)
}

/// Writes the default (zeroed, header set) value to `ptr`: null or misaligned
/// is `FLEXARM_ERROR_NULL` / `FLEXARM_ERROR_INVALID`.
unsafe fn init<S: Default>(ptr: *mut S) -> FlexarmStatus {
    guard(|| {
        if ptr.is_null() {
            return FLEXARM_ERROR_NULL;
        }
        if !(ptr as usize).is_multiple_of(std::mem::align_of::<S>()) {
            return FLEXARM_ERROR_INVALID;
        }
        std::ptr::write(ptr, S::default());
        FLEXARM_OK
    })
}

impl Default for FlexarmInfo {
    fn default() -> Self {
        Self {
            size: std::mem::size_of::<Self>() as u32,
            version: FLEXARM_ABI_VERSION,
            dof: 0,
            modes: 0,
            measures: 0,
            reserved: 0,
            period: 0.0,
            duration: 0.0,
            rate_hz: 0.0,
        }
    }
}

impl Default for FlexarmState {
    fn default() -> Self {
        Self {
            size: std::mem::size_of::<Self>() as u32,
            version: FLEXARM_ABI_VERSION,
            dof: 0,
            contact_mode: 0,
            finished: 0,
            saturated: 0,
            t: 0.0,
            tau: [0.0; 2],
            tau_commanded: [0.0; 2],
            a: [0.0; FLEXARM_MAX_DOF],
            a_dot: [0.0; FLEXARM_MAX_DOF],
            p: [0.0; FLEXARM_MAX_DOF],
        }
    }
}

// ---------------------------------------------------------------------------
// Scenario

/// Creates an empty scenario handle in `*out` (fill it with
/// `flexarm_scenario_parse`; free it with `flexarm_scenario_free`).
#[no_mangle]
pub unsafe extern "C" fn flexarm_scenario_new(out: *mut *mut FlexarmScenario) -> FlexarmStatus {
    guard(|| {
        if check_out(out).is_err() {
            return FLEXARM_ERROR_NULL;
        }
        *out = new_handle(SCENARIO, ScenarioObj { scenario: None }) as *mut FlexarmScenario;
        FLEXARM_OK
    })
}

/// Parses and checks the scenario TOML `text` (`len` bytes of UTF-8, no NUL
/// needed) into `scenario`, replacing what it held. `name` (NUL-terminated, or
/// NULL) names the text in messages and is the path relative files in the
/// scenario (angle files) are found from; NULL: "<scenario>" and the current
/// directory. On an error the handle keeps what it held.
#[no_mangle]
pub unsafe extern "C" fn flexarm_scenario_parse(
    scenario: *mut FlexarmScenario,
    text: *const c_char,
    len: usize,
    name: *const c_char,
) -> FlexarmStatus {
    call(scenario as *mut c_void, SCENARIO, |obj: &mut ScenarioObj| {
        if text.is_null() {
            return Err(Fail::new(FLEXARM_ERROR_NULL, "flexarm_scenario_parse: the text pointer is null"));
        }
        let name = c_str(name, "the scenario's name")?.map(str::to_string);
        let label = name.clone().unwrap_or_else(|| "<scenario>".into());
        let max = flexarm_core::text_file::MAX_SCENARIO_BYTES;
        if len as u64 > max {
            return Err(Fail::new(FLEXARM_ERROR_SCENARIO, format!("{label}: the scenario text has {len} bytes, more than the {max} a scenario may have")));
        }
        let bytes = std::slice::from_raw_parts(text as *const u8, len);
        let text = std::str::from_utf8(bytes)
            .map_err(|e| Fail::new(FLEXARM_ERROR_SCENARIO, format!("{label}: the scenario text is not UTF-8 (byte {})", e.valid_up_to())))?;
        obj.scenario = Some(Scenario::parse(text, name)?);
        Ok(())
    })
}

/// What the scenario sets up: coordinate count, control period, duration
/// (`info->size` and `info->version` set by the caller).
#[no_mangle]
pub unsafe extern "C" fn flexarm_scenario_info(scenario: *mut FlexarmScenario, info: *mut FlexarmInfo) -> FlexarmStatus {
    call(scenario as *mut c_void, SCENARIO, |obj: &mut ScenarioObj| {
        let sc = obj.get()?;
        let ex = &sc.experiment;
        let modes = sc.modes();
        let value = FlexarmInfo {
            dof: (2 + modes) as u32,
            modes: modes as u32,
            measures: ex.sensors.is_some() as u32,
            period: ex.clock.period,
            duration: ex.clock.duration,
            rate_hz: ex.controller.rate_hz,
            ..FlexarmInfo::default()
        };
        write_out(info, "flexarm_scenario_info", value)
    })
}

/// Frees a scenario handle (NULL: nothing). Controllers and plants built from
/// it stay valid (they keep their own copy).
#[no_mangle]
pub unsafe extern "C" fn flexarm_scenario_free(scenario: *mut FlexarmScenario) -> FlexarmStatus {
    free::<ScenarioObj>(scenario as *mut c_void, SCENARIO)
}

// ---------------------------------------------------------------------------
// Controller

/// Builds the law of `scenario` into `*out`: `kind` NULL for the one
/// `controller.kind` names, or the name of another shipped law ("hamiltonian",
/// "hybrid", "pd", ...), checked as the key `controller.kind` would be. The
/// law's settings are the scenario's `[controller]` table. Refused: a law that
/// takes its torques from the caller ("external"). A failure's message is on
/// the scenario handle.
#[no_mangle]
pub unsafe extern "C" fn flexarm_controller_new(
    scenario: *mut FlexarmScenario,
    kind: *const c_char,
    out: *mut *mut FlexarmController,
) -> FlexarmStatus {
    call(scenario as *mut c_void, SCENARIO, |obj: &mut ScenarioObj| {
        check_out(out)?;
        let base = obj.get()?;
        let edited;
        let sc = match c_str(kind, "the law's kind")? {
            None => base,
            Some(kind) => {
                edited = base.replace(&[("controller.kind".to_string(), toml::Value::String(kind.to_string()))])?;
                &edited
            }
        };
        let model = sc.model()?;
        let law = registry::from_scenario(sc, &model, sc.experiment.surface.map(|s| s.surface))?;
        if law.takes_commands() {
            return Err(Fail::invalid(format!(
                "the {} law takes its torques from the caller: a controller handle needs a law that computes them",
                law.name()
            )));
        }
        let period = sc.experiment.clock.period;
        let initial = law.clone();
        *out = new_handle(CONTROLLER, ControllerObj { model, law, initial, period }) as *mut FlexarmController;
        Ok(())
    })
}

/// The law's torques for the control period that starts at the sample
/// `*sensors`, into `*torques`: the law's state (phase, integrators, filters)
/// advances by one period. `sensors->dof` must be the scenario's coordinate
/// count, every used value finite, `in_contact` 0 or 1.
#[no_mangle]
pub unsafe extern "C" fn flexarm_controller_step(
    controller: *mut FlexarmController,
    sensors: *const FlexarmSensors,
    torques: *mut FlexarmTorques,
) -> FlexarmStatus {
    call(controller as *mut c_void, CONTROLLER, |obj: &mut ControllerObj| {
        const WHAT: &str = "flexarm_controller_step";
        let s = read_in(sensors, WHAT)?;
        check_out_struct(torques, WHAT)?;
        check_sample(s, obj.model.dof())?;
        let tau = obj.law.sample(&obj.model, &s.as_core(), obj.period)?;
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(Fail::new(
                FLEXARM_ERROR_SIMULATION,
                format!("the {} law returned non-finite torques [{}, {}] at t = {} s", obj.law.name(), tau[0], tau[1], s.t),
            ));
        }
        (*torques).tau = tau;
        Ok(())
    })
}

/// Restores the law as built (its state at the start of a run).
#[no_mangle]
pub unsafe extern "C" fn flexarm_controller_reset(controller: *mut FlexarmController) -> FlexarmStatus {
    call(controller as *mut c_void, CONTROLLER, |obj: &mut ControllerObj| {
        obj.law = obj.initial.clone();
        Ok(())
    })
}

/// Frees a controller handle (NULL: nothing).
#[no_mangle]
pub unsafe extern "C" fn flexarm_controller_free(controller: *mut FlexarmController) -> FlexarmStatus {
    free::<ControllerObj>(controller as *mut c_void, CONTROLLER)
}

/// Checks a sample given to a law: its coordinate count, finite values, a
/// boolean contact flag.
fn check_sample(s: &FlexarmSensors, dof: usize) -> Outcome {
    if s.dof as usize != dof {
        return Err(Fail::invalid(format!("FlexarmSensors.dof is {}, the scenario has d = {dof} coordinates", s.dof)));
    }
    if s.in_contact > 1 {
        return Err(Fail::invalid(format!("FlexarmSensors.in_contact must be 0 or 1, got {}", s.in_contact)));
    }
    let named = [
        ("t", s.t),
        ("tip_x", s.tip_x),
        ("tip_y", s.tip_y),
        ("tip_deflection", s.tip_deflection),
        ("strain_gauge_angle", s.strain_gauge_angle),
        ("link1_strain_gauge_angle", s.link1_strain_gauge_angle),
        ("normal_force", s.normal_force),
    ];
    if let Some((name, v)) = named.iter().find(|(_, v)| !v.is_finite()) {
        return Err(Fail::invalid(format!("FlexarmSensors.{name} must be finite, got {v}")));
    }
    for (name, values) in [("a", &s.a[..dof]), ("a_dot", &s.a_dot[..dof])] {
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(Fail::invalid(format!("FlexarmSensors.{name}[{i}] must be finite, got {}", values[i])));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Plant

/// Builds the plant of `scenario` into `*out`: its arm, surface, contact law,
/// integrator, initial state, `[sensors]` and `[actuator]`, with the torques of
/// each control period given by the caller (`flexarm_plant_step`) instead of
/// the scenario's law. The scenario needs `controller.rate_hz > 0`. A failure's
/// message is on the scenario handle.
#[no_mangle]
pub unsafe extern "C" fn flexarm_plant_new(scenario: *mut FlexarmScenario, out: *mut *mut FlexarmPlant) -> FlexarmStatus {
    call(scenario as *mut c_void, SCENARIO, |obj: &mut ScenarioObj| {
        check_out(out)?;
        let sc = obj.get()?;
        let law = External::new(sc.experiment.controller.lambda_form);
        let sim = Simulator::with_controller(sc, Box::new(law))?;
        *out = new_handle(PLANT, PlantObj { sim }) as *mut FlexarmPlant;
        Ok(())
    })
}

/// The sensors at the plant's current state into `*sensors`: what a law reads
/// at the start of the coming period (with `[sensors]` the measured sample,
/// taken once per period; else the truth).
#[no_mangle]
pub unsafe extern "C" fn flexarm_plant_sensors(plant: *mut FlexarmPlant, sensors: *mut FlexarmSensors) -> FlexarmStatus {
    plant_reading(plant, sensors, "flexarm_plant_sensors", Simulator::sensors)
}

/// The true state's sensors (what ideal sensors read) into `*sensors`; equal to
/// `flexarm_plant_sensors` without `[sensors]`.
#[no_mangle]
pub unsafe extern "C" fn flexarm_plant_true_sensors(plant: *mut FlexarmPlant, sensors: *mut FlexarmSensors) -> FlexarmStatus {
    plant_reading(plant, sensors, "flexarm_plant_true_sensors", Simulator::true_sensors)
}

/// Writes a reading of the plant (`read`) to `*sensors`, its header checked first.
unsafe fn plant_reading(
    plant: *mut FlexarmPlant,
    sensors: *mut FlexarmSensors,
    what: &str,
    read: fn(&mut Simulator) -> Result<SensorReading, flexarm_core::Error>,
) -> FlexarmStatus {
    call(plant as *mut c_void, PLANT, |obj: &mut PlantObj| {
        check_out_struct(sensors, what)?;
        let reading = read(&mut obj.sim)?;
        write_out(sensors, what, FlexarmSensors::from_reading(&reading))
    })
}

/// Holds `*torques` (finite, N m) over the coming control period (through the
/// `[actuator]` chain: delay, current limit, lag, slew limit, as the simulator
/// applies its law's), advances the plant to the period's end, and writes the
/// sensors there to `*sensors` (NULL: not written), as
/// `flexarm_plant_sensors` would. `FLEXARM_FINISHED` once the run has reached
/// its duration (nothing done). On an error the plant stays at the period's
/// start when the arguments were refused; after `FLEXARM_ERROR_SIMULATION` (a
/// divergence, an integration failure) reset the plant.
#[no_mangle]
pub unsafe extern "C" fn flexarm_plant_step(
    plant: *mut FlexarmPlant,
    torques: *const FlexarmTorques,
    sensors: *mut FlexarmSensors,
) -> FlexarmStatus {
    call(plant as *mut c_void, PLANT, |obj: &mut PlantObj| {
        const WHAT: &str = "flexarm_plant_step";
        let tau = read_in(torques, WHAT)?.tau;
        if !sensors.is_null() {
            check_out_struct(sensors, WHAT)?;
        }
        if obj.sim.finished() {
            return Err(Fail::new(
                FLEXARM_FINISHED,
                format!("the run has reached its duration ({} s): flexarm_plant_reset starts it again", obj.sim.duration()),
            ));
        }
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(Fail::invalid(format!("FlexarmTorques.tau must be finite, got [{}, {}]", tau[0], tau[1])));
        }
        obj.sim.step_with_torque(tau)?;
        // The plant keeps no log: the caller reads what it wants each period.
        obj.sim.clear_log();
        if !sensors.is_null() {
            let reading = obj.sim.sensors()?;
            write_out(sensors, WHAT, FlexarmSensors::from_reading(&reading))?;
        }
        Ok(())
    })
}

/// The plant's true state into `*state`: time, coordinates, rates, momenta,
/// the torques applied and commanded, the contact mode, whether the run is over.
#[no_mangle]
pub unsafe extern "C" fn flexarm_plant_state(plant: *mut FlexarmPlant, state: *mut FlexarmState) -> FlexarmStatus {
    call(plant as *mut c_void, PLANT, |obj: &mut PlantObj| {
        const WHAT: &str = "flexarm_plant_state";
        check_out_struct(state, WHAT)?;
        let sim = &mut obj.sim;
        let a_dot = sim.a_dot()?;
        let d = a_dot.len();
        let sat = sim.saturated();
        let mut s = FlexarmState {
            dof: d as u32,
            contact_mode: match sim.plant().mode {
                ContactMode::Free => 0,
                ContactMode::Rigid => 1,
                ContactMode::Compliant => 2,
            },
            finished: sim.finished() as u32,
            saturated: sat[0] as u32 | (sat[1] as u32) << 1,
            t: sim.t(),
            tau: sim.torque(),
            tau_commanded: sim.commanded_torque(),
            ..FlexarmState::default()
        };
        s.a[..d].copy_from_slice(sim.a());
        s.a_dot[..d].copy_from_slice(&a_dot);
        s.p[..d].copy_from_slice(sim.p());
        write_out(state, WHAT, s)
    })
}

/// Gives every noise source of `[sensors]` the streams of `seed` (< 2^63), before
/// the first step or after a reset; an error without `[sensors]`.
#[no_mangle]
pub unsafe extern "C" fn flexarm_plant_set_sensor_seed(plant: *mut FlexarmPlant, seed: u64) -> FlexarmStatus {
    call(plant as *mut c_void, PLANT, |obj: &mut PlantObj| Ok(obj.sim.set_sensor_seed(seed)?))
}

/// Starts the run again from the scenario's initial state at t = 0 (contact
/// state, sensor and actuator chains and counters as at the start).
#[no_mangle]
pub unsafe extern "C" fn flexarm_plant_reset(plant: *mut FlexarmPlant) -> FlexarmStatus {
    call(plant as *mut c_void, PLANT, |obj: &mut PlantObj| {
        obj.sim.reset(None, None, 0.0)?;
        obj.sim.clear_log();
        Ok(())
    })
}

/// Frees a plant handle (NULL: nothing).
#[no_mangle]
pub unsafe extern "C" fn flexarm_plant_free(plant: *mut FlexarmPlant) -> FlexarmStatus {
    free::<PlantObj>(plant as *mut c_void, PLANT)
}
