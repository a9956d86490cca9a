//! The status every entry point returns: 0 is success, 1 says the plant's run
//! is over, every other value an error whose message `flexarm_last_error` gives.

/// The status of a call.
pub type FlexarmStatus = i32;

/// Success.
pub const FLEXARM_OK: FlexarmStatus = 0;
/// The plant's run has reached its duration: `flexarm_plant_step` did nothing
/// (`flexarm_plant_reset` starts again).
pub const FLEXARM_FINISHED: FlexarmStatus = 1;
/// A null handle or a null pointer argument.
pub const FLEXARM_ERROR_NULL: FlexarmStatus = 2;
/// A pointer that is no live handle of the kind the call takes (freed, of
/// another kind, or never a handle).
pub const FLEXARM_ERROR_HANDLE: FlexarmStatus = 3;
/// A struct whose `size` or `version` field this library does not know.
pub const FLEXARM_ERROR_SIZE: FlexarmStatus = 4;
/// An argument out of range: a NaN or infinite value, a coordinate count other
/// than the scenario's, a string that is not UTF-8, a law that cannot be used here.
pub const FLEXARM_ERROR_INVALID: FlexarmStatus = 5;
/// Scenario text that does not parse or validate (the message names the key,
/// the line and column and the valid range, as `flexarm check` does), or a
/// scenario that cannot build the law or plant asked for.
pub const FLEXARM_ERROR_SCENARIO: FlexarmStatus = 6;
/// The simulation or the law failed (divergence, integration failure, a law's
/// non-finite torques): the message says where and why.
pub const FLEXARM_ERROR_SIMULATION: FlexarmStatus = 7;
/// An internal error (a panic inside flexarm, caught at the boundary: a bug).
/// The handle is unusable afterwards: free it.
pub const FLEXARM_ERROR_PANIC: FlexarmStatus = 8;

/// The name of a status ("FLEXARM_OK", ...), or "unknown status".
pub(crate) fn name(status: FlexarmStatus) -> &'static std::ffi::CStr {
    match status {
        FLEXARM_OK => c"FLEXARM_OK",
        FLEXARM_FINISHED => c"FLEXARM_FINISHED",
        FLEXARM_ERROR_NULL => c"FLEXARM_ERROR_NULL",
        FLEXARM_ERROR_HANDLE => c"FLEXARM_ERROR_HANDLE",
        FLEXARM_ERROR_SIZE => c"FLEXARM_ERROR_SIZE",
        FLEXARM_ERROR_INVALID => c"FLEXARM_ERROR_INVALID",
        FLEXARM_ERROR_SCENARIO => c"FLEXARM_ERROR_SCENARIO",
        FLEXARM_ERROR_SIMULATION => c"FLEXARM_ERROR_SIMULATION",
        FLEXARM_ERROR_PANIC => c"FLEXARM_ERROR_PANIC",
        _ => c"unknown status",
    }
}
