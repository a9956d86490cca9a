//! The FMI 2.0 co-simulation C API (`fmi2*`), written from the standard's
//! fmi2FunctionTypes.h and fmi2TypesPlatform.h ("default" platform types:
//! `fmi2Real` double, `fmi2Integer` and `fmi2Boolean` int, `fmi2String` const
//! char*, `fmi2ValueReference` unsigned int).
//!
//! Every entry point catches panics (`catch_unwind`): none crosses into the
//! master; a panic is reported through the logger and returns `fmi2Fatal`. Every
//! error is a status (`fmi2Error`) with a message through the master's logger
//! callback. A null instance, or a null array with a non-zero count, is an error,
//! never a dereference.

use crate::unit::{Mode, Unit};
use crate::variables::Part;
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

type Fmi2Status = c_int;
const OK: Fmi2Status = 0;
const DISCARD: Fmi2Status = 2;
const ERROR: Fmi2Status = 3;
const FATAL: Fmi2Status = 4;

const CO_SIMULATION: c_int = 1;

type Logger = unsafe extern "C" fn(*mut c_void, *const c_char, Fmi2Status, *const c_char, *const c_char, ...);

/// fmi2CallbackFunctions.
#[repr(C)]
pub struct CallbackFunctions {
    logger: Option<Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    component_environment: *mut c_void,
}

/// An instance: what fmi2Component points to.
pub struct Instance {
    name: CString,
    logger: Option<Logger>,
    environment: *mut c_void,
    logging_on: bool,
    unit: Unit,
    /// The strings fmi2GetString hands out stay valid until the next call.
    strings: Vec<CString>,
}

impl Instance {
    fn log(&self, status: Fmi2Status, category: &str, message: &str) {
        if status == OK && !self.logging_on {
            return;
        }
        log_to(self.logger, self.environment, &self.name, status, category, message);
    }
}

/// Sends `message` to the master's logger. The message is the logger's format
/// string (a `printf` format in the standard): '%' is doubled, and no
/// arguments follow.
fn log_to(logger: Option<Logger>, env: *mut c_void, name: &CStr, status: Fmi2Status, category: &str, message: &str) {
    let Some(logger) = logger else { return };
    let category = CString::new(category).unwrap_or_default();
    let text = CString::new(message.replace('%', "%%").replace('\0', " ")).unwrap_or_default();
    // SAFETY: the logger is the master's, called as fmi2CallbackLogger with valid
    // NUL-terminated strings that live across the call.
    unsafe { logger(env, name.as_ptr(), status, category.as_ptr(), text.as_ptr()) };
}

/// Runs `f` on the instance `c`: a null instance is an error; a failure is
/// logged and returns fmi2Error (the instance then only takes fmi2Reset and
/// fmi2FreeInstance); a panic returns fmi2Fatal.
fn with(c: *mut c_void, call: &str, f: impl FnOnce(&mut Instance) -> Result<Fmi2Status, String>) -> Fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: a non-null fmi2Component is one fmi2Instantiate returned (the
    // standard's contract: one thread per instance, not used after
    // fmi2FreeInstance).
    let inst = unsafe { &mut *(c as *mut Instance) };
    if inst.unit.mode == Mode::Error && call != "fmi2Reset" && !call.starts_with("fmi2Get") {
        inst.log(ERROR, "logStatusError", &format!("{call}: the instance is in its error state after an earlier error (fmi2Reset it)"));
        return ERROR;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut *inst))) {
        Ok(Ok(status)) => status,
        Ok(Err(message)) => {
            inst.unit.mode = Mode::Error;
            inst.log(ERROR, "logStatusError", &format!("{call}: {message}"));
            ERROR
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("(no message)");
            inst.unit.mode = Mode::Error;
            inst.log(FATAL, "logStatusError", &format!("{call}: internal error (a panic in flexarm, please report it): {what}"));
            FATAL
        }
    }
}

/// `n` elements at `p` as a slice (empty for n = 0; an error for a null `p`).
///
/// # Safety
/// `p` must point to `n` valid elements when not null.
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is null with {n} elements"));
    }
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A mutable slice, as [`slice`].
///
/// # Safety
/// `p` must point to `n` valid elements when not null.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(format!("{what} is null with {n} elements"));
    }
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// The path of a resource location URI (`file:///a/b`, `file:/a/b`,
/// `file://localhost/a/b`; percent-escapes decoded), or a plain path.
pub fn resource_path(uri: &str) -> PathBuf {
    let rest = if let Some(r) = uri.strip_prefix("file://localhost/") {
        format!("/{r}")
    } else if let Some(r) = uri.strip_prefix("file://") {
        r.to_string()
    } else if let Some(r) = uri.strip_prefix("file:") {
        r.to_string()
    } else {
        return PathBuf::from(uri);
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let Ok(b) = u8::from_str_radix(&rest[i + 1..i + 3], 16) {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    PathBuf::from(String::from_utf8_lossy(&out).into_owned())
}

/// The unit described by the FMU's resources: `flexarm-fmu.toml` (part, guid)
/// and `scenario.toml`.
pub fn load_unit(resources: &Path, guid: Option<&str>) -> Result<Unit, String> {
    let meta_path = resources.join("flexarm-fmu.toml");
    let meta = std::fs::read_to_string(&meta_path).map_err(|e| format!("{}: {e}", meta_path.display()))?;
    let meta: toml::Table = meta.parse().map_err(|e| format!("{}: {e}", meta_path.display()))?;
    let part = meta.get("part").and_then(|v| v.as_str()).and_then(Part::parse);
    let part = part.ok_or_else(|| format!("{}: part must be \"plant\" or \"controller\"", meta_path.display()))?;
    if let (Some(given), Some(own)) = (guid, meta.get("guid").and_then(|v| v.as_str())) {
        if given != own {
            return Err(format!("the GUID {given} is not this FMU's ({own}): the model description and the resources differ"));
        }
    }
    let scenario = flexarm_core::Scenario::load(resources.join("scenario.toml")).map_err(|e| e.to_string())?;
    Unit::new(part, scenario)
}

fn cstr<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        return None;
    }
    // SAFETY: a non-null fmi2String is NUL-terminated (the standard's contract).
    unsafe { CStr::from_ptr(p) }.to_str().ok()
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// fmi2Instantiate: co-simulation only; the resources name the part and hold
/// the scenario. Null on failure, with the reason through the logger.
///
/// # Safety
/// The pointers are as the standard has them (NUL-terminated strings, a valid
/// callback struct).
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    let r = catch_unwind(|| {
        let (logger, env) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            // SAFETY: non-null: the master's callback struct (copied: the standard
            // does not ask the master to keep it).
            let f = unsafe { &*functions };
            (f.logger, f.component_environment)
        };
        let name = CString::new(cstr(instance_name).unwrap_or("flexarm")).unwrap_or_default();
        let fail = |m: &str| {
            log_to(logger, env, &name, ERROR, "logStatusError", &format!("fmi2Instantiate: {m}"));
            std::ptr::null_mut()
        };
        if fmu_type != CO_SIMULATION {
            return fail("this FMU is for co-simulation only (fmi2CoSimulation), not model exchange");
        }
        let Some(location) = cstr(resource_location) else {
            return fail("no resource location given (the FMU's resources/ folder holds the scenario)");
        };
        match load_unit(&resource_path(location), cstr(guid)) {
            Ok(unit) => {
                let inst = Box::new(Instance { name, logger, environment: env, logging_on: logging_on != 0, unit, strings: Vec::new() });
                Box::into_raw(inst) as *mut c_void
            }
            Err(m) => fail(&m),
        }
    });
    r.unwrap_or(std::ptr::null_mut())
}

/// fmi2FreeInstance.
///
/// # Safety
/// `c` is null or an instance fmi2Instantiate returned, not freed yet.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(|| {
        // SAFETY: as the function's contract says.
        drop(unsafe { Box::from_raw(c as *mut Instance) });
    });
}

#[no_mangle]
pub extern "C" fn fmi2SetDebugLogging(c: *mut c_void, logging_on: c_int, _n: usize, _categories: *const *const c_char) -> Fmi2Status {
    with(c, "fmi2SetDebugLogging", |i| {
        i.logging_on = logging_on != 0;
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start: f64,
    stop_defined: c_int,
    stop: f64,
) -> Fmi2Status {
    with(c, "fmi2SetupExperiment", |i| {
        i.unit.setup(start, (stop_defined != 0).then_some(stop))?;
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Fmi2Status {
    with(c, "fmi2EnterInitializationMode", |i| i.unit.enter_initialization().map(|_| OK))
}

#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Fmi2Status {
    with(c, "fmi2ExitInitializationMode", |i| i.unit.exit_initialization().map(|_| OK))
}

#[no_mangle]
pub extern "C" fn fmi2Terminate(c: *mut c_void) -> Fmi2Status {
    with(c, "fmi2Terminate", |i| i.unit.terminate().map(|_| OK))
}

#[no_mangle]
pub extern "C" fn fmi2Reset(c: *mut c_void) -> Fmi2Status {
    with(c, "fmi2Reset", |i| {
        i.unit.reset();
        Ok(OK)
    })
}

/// # Safety
/// `vr` and `value` point to `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(c: *mut c_void, vr: *const c_uint, nvr: usize, value: *mut f64) -> Fmi2Status {
    with(c, "fmi2GetReal", |i| {
        let (vr, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        for (r, o) in vr.iter().zip(out) {
            *o = i.unit.get_real(*r)?;
        }
        Ok(OK)
    })
}

/// # Safety
/// `vr` and `value` point to `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(c: *mut c_void, vr: *const c_uint, nvr: usize, _value: *mut c_int) -> Fmi2Status {
    with(c, "fmi2GetInteger", |_| if nvr == 0 { Ok(OK) } else { Err(format!("the unit has no Integer variables (value reference {})", unsafe { *vr })) })
}

/// # Safety
/// `vr` and `value` point to `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(c: *mut c_void, vr: *const c_uint, nvr: usize, value: *mut c_int) -> Fmi2Status {
    with(c, "fmi2GetBoolean", |i| {
        let (vr, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        for (r, o) in vr.iter().zip(out) {
            *o = c_int::from(i.unit.get_boolean(*r)?);
        }
        Ok(OK)
    })
}

/// # Safety
/// `vr` and `value` point to `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: *mut c_void, vr: *const c_uint, nvr: usize, value: *mut *const c_char) -> Fmi2Status {
    with(c, "fmi2GetString", |i| {
        i.strings.clear();
        if nvr == 0 {
            return Ok(OK);
        }
        let vr = unsafe { slice(vr, nvr, "vr")? };
        let _ = value;
        Err(format!("the unit has no String variables (value reference {})", vr[0]))
    })
}

/// # Safety
/// `vr` and `value` point to `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(c: *mut c_void, vr: *const c_uint, nvr: usize, value: *const f64) -> Fmi2Status {
    with(c, "fmi2SetReal", |i| {
        let (vr, v) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        for (r, x) in vr.iter().zip(v) {
            i.unit.set_real(*r, *x)?;
        }
        Ok(OK)
    })
}

/// # Safety
/// `vr` and `value` point to `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(c: *mut c_void, vr: *const c_uint, nvr: usize, _value: *const c_int) -> Fmi2Status {
    with(c, "fmi2SetInteger", |_| if nvr == 0 { Ok(OK) } else { Err(format!("the unit has no Integer variables (value reference {})", unsafe { *vr })) })
}

/// # Safety
/// `vr` and `value` point to `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(c: *mut c_void, vr: *const c_uint, nvr: usize, value: *const c_int) -> Fmi2Status {
    with(c, "fmi2SetBoolean", |i| {
        let (vr, v) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        for (r, x) in vr.iter().zip(v) {
            i.unit.set_boolean(*r, *x != 0)?;
        }
        Ok(OK)
    })
}

/// # Safety
/// `vr` and `value` point to `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(c: *mut c_void, vr: *const c_uint, nvr: usize, _value: *const *const c_char) -> Fmi2Status {
    with(c, "fmi2SetString", |_| if nvr == 0 { Ok(OK) } else { Err(format!("the unit has no String variables (value reference {})", unsafe { *vr })) })
}

/// The calls the unit declares it does not support (canGetAndSetFMUstate,
/// canSerializeFMUstate, providesDirectionalDerivative and
/// maxOutputDerivativeOrder false or 0): fmi2Error with a message, the instance
/// left as it was.
fn unsupported(c: *mut c_void, call: &str) -> Fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: as in `with`.
    let inst = unsafe { &*(c as *const Instance) };
    inst.log(ERROR, "logStatusError", &format!("{call}: not supported by this FMU (see its modelDescription.xml capabilities)"));
    ERROR
}

#[no_mangle]
pub extern "C" fn fmi2GetFMUstate(c: *mut c_void, _state: *mut *mut c_void) -> Fmi2Status {
    unsupported(c, "fmi2GetFMUstate")
}
#[no_mangle]
pub extern "C" fn fmi2SetFMUstate(c: *mut c_void, _state: *mut c_void) -> Fmi2Status {
    unsupported(c, "fmi2SetFMUstate")
}
#[no_mangle]
pub extern "C" fn fmi2FreeFMUstate(c: *mut c_void, _state: *mut *mut c_void) -> Fmi2Status {
    unsupported(c, "fmi2FreeFMUstate")
}
#[no_mangle]
pub extern "C" fn fmi2SerializedFMUstateSize(c: *mut c_void, _state: *mut c_void, _size: *mut usize) -> Fmi2Status {
    unsupported(c, "fmi2SerializedFMUstateSize")
}
#[no_mangle]
pub extern "C" fn fmi2SerializeFMUstate(c: *mut c_void, _state: *mut c_void, _bytes: *mut c_char, _size: usize) -> Fmi2Status {
    unsupported(c, "fmi2SerializeFMUstate")
}
#[no_mangle]
pub extern "C" fn fmi2DeSerializeFMUstate(c: *mut c_void, _bytes: *const c_char, _size: usize, _state: *mut *mut c_void) -> Fmi2Status {
    unsupported(c, "fmi2DeSerializeFMUstate")
}
#[no_mangle]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: *mut c_void,
    _unknown: *const c_uint,
    _n_unknown: usize,
    _known: *const c_uint,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Fmi2Status {
    unsupported(c, "fmi2GetDirectionalDerivative")
}
#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(c: *mut c_void, _vr: *const c_uint, _n: usize, _order: *const c_int, _v: *const f64) -> Fmi2Status {
    unsupported(c, "fmi2SetRealInputDerivatives")
}
#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(c: *mut c_void, _vr: *const c_uint, _n: usize, _order: *const c_int, _v: *mut f64) -> Fmi2Status {
    unsupported(c, "fmi2GetRealOutputDerivatives")
}
#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: *mut c_void) -> Fmi2Status {
    unsupported(c, "fmi2CancelStep (steps are synchronous)")
}

/// fmi2DoStep: one control period from `t`; any other step size is refused.
#[no_mangle]
pub extern "C" fn fmi2DoStep(c: *mut c_void, t: f64, h: f64, _no_set_prior: c_int) -> Fmi2Status {
    with(c, "fmi2DoStep", |i| i.unit.do_step(t, h).map(|_| OK))
}

/// # Safety
/// `value` points to one fmi2Status.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: *mut c_void, _kind: c_int, value: *mut Fmi2Status) -> Fmi2Status {
    with(c, "fmi2GetStatus", |_| {
        let v = unsafe { slice_mut(value, 1, "value")? };
        v[0] = OK;
        Ok(DISCARD)
    })
}

/// fmi2GetRealStatus: fmi2LastSuccessfulTime only.
///
/// # Safety
/// `value` points to one fmi2Real.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: *mut c_void, kind: c_int, value: *mut f64) -> Fmi2Status {
    with(c, "fmi2GetRealStatus", |i| {
        let v = unsafe { slice_mut(value, 1, "value")? };
        if kind != 2 {
            return Ok(DISCARD);
        }
        v[0] = i.unit.time();
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(c: *mut c_void, _kind: c_int, _value: *mut c_int) -> Fmi2Status {
    with(c, "fmi2GetIntegerStatus", |_| Ok(DISCARD))
}

/// fmi2GetBooleanStatus: fmi2Terminated (the scenario's end reached).
///
/// # Safety
/// `value` points to one fmi2Boolean.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: *mut c_void, kind: c_int, value: *mut c_int) -> Fmi2Status {
    with(c, "fmi2GetBooleanStatus", |i| {
        let v = unsafe { slice_mut(value, 1, "value")? };
        if kind != 3 {
            return Ok(DISCARD);
        }
        v[0] = c_int::from(i.unit.finished());
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(c: *mut c_void, _kind: c_int, _value: *mut *const c_char) -> Fmi2Status {
    with(c, "fmi2GetStringStatus", |_| Ok(DISCARD))
}
