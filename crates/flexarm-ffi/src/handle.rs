//! Handles: a heap record with a magic number, the last error message and the
//! object, behind an opaque pointer; and the one wrapper every entry point runs
//! in (pointer checks, `catch_unwind`, the status and the message).

use crate::status::*;
use crate::types::{Versioned, FLEXARM_ABI_VERSION};
use std::ffi::{c_char, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The magic numbers of the three kinds of handle ("FXSCENAR", "FXCONTRL",
/// "FXPLANT!" as little-endian bytes). A free overwrites the handle's with
/// [`FREED`] before the memory goes back to the allocator.
pub(crate) const SCENARIO: u64 = u64::from_le_bytes(*b"FXSCENAR");
pub(crate) const CONTROLLER: u64 = u64::from_le_bytes(*b"FXCONTRL");
pub(crate) const PLANT: u64 = u64::from_le_bytes(*b"FXPLANT!");
const FREED: u64 = u64::from_le_bytes(*b"FXFREED!");

/// What every handle begins with (`#[repr(C)]`: at offset 0 of the handle, so
/// that [`crate::flexarm_last_error`] reads it whatever the handle's kind).
#[repr(C)]
pub(crate) struct Head {
    magic: u64,
    /// A panic escaped an earlier call: the object may be half-updated, so
    /// every later call but the free is refused.
    poisoned: bool,
    /// The message of the last call that did not return `FLEXARM_OK` (empty
    /// after a call that did).
    error: CString,
}

/// A handle: the head, then the object.
#[repr(C)]
pub(crate) struct Handle<T> {
    head: Head,
    pub(crate) inner: T,
}

/// A failed call: its status and message.
#[derive(Debug)]
pub(crate) struct Fail {
    pub status: FlexarmStatus,
    pub message: String,
}

impl Fail {
    pub(crate) fn new(status: FlexarmStatus, message: impl Into<String>) -> Self {
        Self { status, message: message.into() }
    }
    pub(crate) fn invalid(message: impl Into<String>) -> Self {
        Self::new(FLEXARM_ERROR_INVALID, message)
    }
}

impl From<flexarm_core::Error> for Fail {
    fn from(e: flexarm_core::Error) -> Self {
        use flexarm_core::Error as E;
        let status = match &e {
            E::Scenario(_) | E::UnreachableSurface { .. } | E::SingularSurface { .. } | E::SurfaceOutOfReach { .. } => {
                FLEXARM_ERROR_SCENARIO
            }
            E::InvalidArgument(_) | E::Model(_) => FLEXARM_ERROR_INVALID,
            _ => FLEXARM_ERROR_SIMULATION,
        };
        Self::new(status, e.to_string())
    }
}

impl From<flexarm_core::ScenarioError> for Fail {
    fn from(e: flexarm_core::ScenarioError) -> Self {
        Self::new(FLEXARM_ERROR_SCENARIO, e.to_string())
    }
}

pub(crate) type Outcome<R = ()> = Result<R, Fail>;

/// A message as a C string (interior NULs, which no message should have,
/// replaced).
fn c_message(message: String) -> CString {
    CString::new(message).unwrap_or_else(|e| {
        let bytes: Vec<u8> = e.into_vec().into_iter().map(|b| if b == 0 { b'?' } else { b }).collect();
        CString::new(bytes).expect("NULs replaced")
    })
}

/// A new handle holding `inner`, as the raw pointer given to C.
pub(crate) fn new_handle<T>(magic: u64, inner: T) -> *mut Handle<T> {
    Box::into_raw(Box::new(Handle { head: Head { magic, poisoned: false, error: CString::default() }, inner }))
}

/// The head of `ptr` if it points at a live handle of one of the `magics`;
/// else the status and message of the failure. A null, misaligned pointer or
/// an unknown magic is refused; a freed handle is refused while its memory
/// still holds the cleared magic (the allocator may have reused it: calling
/// with a freed handle is undefined behaviour that this check catches only
/// in the common case).
///
/// # Safety
/// `ptr` is null or points at readable memory of at least 8 bytes.
unsafe fn head<'a>(ptr: *const c_void, magics: &[u64]) -> Result<&'a mut Head, (FlexarmStatus, &'static CStr)> {
    if ptr.is_null() {
        return Err((FLEXARM_ERROR_NULL, c"null handle"));
    }
    if !(ptr as usize).is_multiple_of(std::mem::align_of::<Head>()) {
        return Err((FLEXARM_ERROR_HANDLE, c"not a flexarm handle (misaligned pointer)"));
    }
    let magic = std::ptr::read(ptr as *const u64);
    if magic == FREED {
        return Err((FLEXARM_ERROR_HANDLE, c"the handle has been freed"));
    }
    if !magics.contains(&magic) {
        return Err((FLEXARM_ERROR_HANDLE, c"not a live flexarm handle of the kind this call takes (freed, or another kind)"));
    }
    Ok(&mut *(ptr as *mut Head))
}


/// Runs `f` on the object of the handle `ptr` (of kind `magic`): the pointer
/// checked, panics caught (the handle then poisoned), the outcome turned into
/// a status and the handle's message.
///
/// # Safety
/// `ptr` is null, or a pointer this library returned for a handle of kind
/// `magic` (freed ones are caught as [`head`] says).
pub(crate) unsafe fn call<T>(ptr: *mut c_void, magic: u64, f: impl FnOnce(&mut T) -> Outcome) -> FlexarmStatus {
    let head = match head(ptr, &[magic]) {
        Ok(h) => h,
        Err((status, _)) => return status,
    };
    if head.poisoned {
        head.error = c_message("the handle is unusable: an earlier call failed inside flexarm (a bug); free it".into());
        return FLEXARM_ERROR_PANIC;
    }
    let handle = &mut *(ptr as *mut Handle<T>);
    let outcome = catch_unwind(AssertUnwindSafe(|| f(&mut handle.inner)));
    let head = &mut handle.head;
    match outcome {
        Ok(Ok(())) => {
            head.error = CString::default();
            FLEXARM_OK
        }
        Ok(Err(fail)) => {
            head.error = c_message(fail.message);
            fail.status
        }
        Err(payload) => {
            head.poisoned = true;
            head.error = c_message(format!("internal error: {} (a bug in flexarm)", panic_text(&payload)));
            FLEXARM_ERROR_PANIC
        }
    }
}

/// Frees the handle `ptr` of kind `magic` (null: nothing). A panic in a drop is
/// caught (the memory is then leaked).
///
/// # Safety
/// As [`call`].
pub(crate) unsafe fn free<T>(ptr: *mut c_void, magic: u64) -> FlexarmStatus {
    if ptr.is_null() {
        return FLEXARM_OK;
    }
    if let Err((status, _)) = head(ptr, &[magic]) {
        return status;
    }
    let handle = ptr as *mut Handle<T>;
    (*handle).head.magic = FREED;
    match catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(handle)))) {
        Ok(()) => FLEXARM_OK,
        Err(_) => FLEXARM_ERROR_PANIC,
    }
}

/// The message of handle `ptr` (any kind), or a static one for a pointer that
/// is no live handle.
///
/// # Safety
/// As [`call`].
pub(crate) unsafe fn last_error(ptr: *const c_void) -> *const c_char {
    let caught = catch_unwind(|| match head(ptr, &[SCENARIO, CONTROLLER, PLANT]) {
        Ok(h) => h.error.as_ptr(),
        Err((_, message)) => message.as_ptr(),
    });
    caught.unwrap_or(c"internal error reading the message".as_ptr())
}

/// Writes a new handle to the out-pointer `out` (checked non-null first).
pub(crate) fn check_out<T>(out: *mut *mut T) -> Outcome {
    if out.is_null() {
        return Err(Fail::new(FLEXARM_ERROR_NULL, "the out-pointer for the new handle is null"));
    }
    Ok(())
}

/// Runs a call that creates something without a handle of its own to report
/// on (the status only): panics caught.
pub(crate) fn guard(f: impl FnOnce() -> FlexarmStatus) -> FlexarmStatus {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(FLEXARM_ERROR_PANIC)
}

fn panic_text(payload: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic".into()
    }
}

/// The struct behind `ptr`, read after its header is checked: non-null,
/// aligned, `size` equal to this layout's, `version` known.
///
/// # Safety
/// `ptr` is null or points at memory readable for the `size` bytes its first
/// field gives (at least the 8 bytes of the header).
pub(crate) unsafe fn read_in<'a, S: Versioned>(ptr: *const S, what: &str) -> Outcome<&'a S> {
    check_header(ptr as *const c_void, std::mem::size_of::<S>(), std::mem::align_of::<S>(), S::NAME, what)?;
    Ok(&*ptr)
}

/// Checks the header of the struct an output pointer points at, as [`read_in`]
/// does, writing nothing.
///
/// # Safety
/// As [`read_in`].
pub(crate) unsafe fn check_out_struct<S: Versioned>(ptr: *mut S, what: &str) -> Outcome {
    check_header(ptr as *const c_void, std::mem::size_of::<S>(), std::mem::align_of::<S>(), S::NAME, what)
}

/// Writes `value` to `ptr` after checking its header as [`read_in`] does.
///
/// # Safety
/// `ptr` is null or points at writable memory of the `size` bytes its first
/// field gives.
pub(crate) unsafe fn write_out<S: Versioned>(ptr: *mut S, what: &str, value: S) -> Outcome {
    check_header(ptr as *const c_void, std::mem::size_of::<S>(), std::mem::align_of::<S>(), S::NAME, what)?;
    std::ptr::write(ptr, value);
    Ok(())
}

unsafe fn check_header(ptr: *const c_void, size: usize, align: usize, name: &str, what: &str) -> Outcome {
    if ptr.is_null() {
        return Err(Fail::new(FLEXARM_ERROR_NULL, format!("{what}: the {name} pointer is null")));
    }
    if !(ptr as usize).is_multiple_of(align) {
        return Err(Fail::new(FLEXARM_ERROR_INVALID, format!("{what}: the {name} pointer is not aligned to {align} bytes")));
    }
    let header = std::ptr::read(ptr as *const [u32; 2]);
    if header[0] as usize != size {
        return Err(Fail::new(
            FLEXARM_ERROR_SIZE,
            format!(
                "{what}: {name}.size is {}, this library's {name} has {size} bytes (set it to sizeof({name}), e.g. with the _init function)",
                header[0]
            ),
        ));
    }
    if header[1] != FLEXARM_ABI_VERSION {
        return Err(Fail::new(
            FLEXARM_ERROR_SIZE,
            format!("{what}: {name}.version is {}, this library knows version {FLEXARM_ABI_VERSION}", header[1]),
        ));
    }
    Ok(())
}

/// A C string argument as UTF-8 text (`what` names it in messages).
///
/// # Safety
/// `ptr` is null or a NUL-terminated string.
pub(crate) unsafe fn c_str<'a>(ptr: *const c_char, what: &str) -> Outcome<Option<&'a str>> {
    if ptr.is_null() {
        return Ok(None);
    }
    CStr::from_ptr(ptr).to_str().map(Some).map_err(|e| Fail::invalid(format!("{what} is not UTF-8 text: {e}")))
}
