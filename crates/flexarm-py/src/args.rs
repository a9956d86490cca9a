//! Conversion of Python arguments to checked Rust values. Every failure is a
//! `ValueError` (or `IndexError`) that names the argument and what was expected,
//! so that nothing unchecked reaches the core's unchecked hot-path functions.

use numpy::ndarray::ArrayD;
use numpy::{AllowTypeChange, PyArrayLike1, PyArrayLikeDyn};
use pyo3::exceptions::{PyIndexError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyComplex, PyList, PyString, PyTuple};

/// A vector of `len` finite floats from a list, tuple or 1-D array of any numeric
/// dtype and any strides; `what` says what the entries are (e.g. "theta1, theta2,
/// q1..q2").
pub fn vector(obj: &Bound<'_, PyAny>, name: &str, len: usize, what: &str) -> PyResult<Vec<f64>> {
    refuse_non_real(obj, name, &format!("a 1-D sequence of length {len} ({what}) of real numbers"))?;
    let arr: PyArrayLike1<'_, f64, AllowTypeChange> = obj.extract().map_err(|e: PyErr| {
        PyValueError::new_err(format!(
            "{name} must be a 1-D sequence of length {len} ({what}) of numbers, got {} ({})",
            describe(obj),
            reason(obj.py(), &e)
        ))
    })?;
    // `iter` walks any strides; `as_slice` would fail on a non-contiguous view.
    let v: Vec<f64> = arr.as_array().iter().copied().collect();
    if v.len() != len {
        return Err(PyValueError::new_err(format!(
            "{name} must have length {len} ({what}), got length {}",
            v.len()
        )));
    }
    finite(name, v.iter().copied())?;
    Ok(v)
}

/// `list`, `ndarray of shape (2, 2)`: what the caller passed, for messages.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    let ty = obj
        .get_type()
        .name()
        .map_or_else(|_| "object".to_string(), |n| n.to_string());
    match obj.getattr("shape") {
        Ok(shape) => format!("{ty} of shape {shape}"),
        Err(_) => ty,
    }
}

/// The message of a conversion error on one line.
fn reason(py: Python<'_>, e: &PyErr) -> String {
    let msg = e.value(py).to_string();
    msg.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// An array of finite floats of any shape (a scalar gives a 0-d array).
pub fn array(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<ArrayD<f64>> {
    refuse_non_real(obj, name, "a real number or an array of real numbers")?;
    let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj.extract().map_err(|e: PyErr| {
        PyValueError::new_err(format!(
            "{name} must be a number or an array of numbers, got {} ({})",
            describe(obj),
            reason(obj.py(), &e)
        ))
    })?;
    let v = arr.as_array().to_owned();
    finite(name, v.iter().copied())?;
    Ok(v)
}

/// An array (or numpy scalar) of complex, string, bytes, date or void dtype is a
/// `TypeError`: numpy's cast to float would drop an imaginary part with only a
/// warning, or parse strings as numbers. A str, bytes or bytearray, and a list or
/// tuple holding (at any depth) one of those, a complex number or a numpy scalar
/// of those dtypes, is a `ValueError` (a non-numeric entry): numpy would cast
/// those the same way (`("1", "2")` read as the numbers 1 and 2, a datetime64 as
/// its count of seconds); so is an object array holding one of those.
/// `expected` says what `obj` should be, for the `ValueError`'s message.
fn refuse_non_real(obj: &Bound<'_, PyAny>, name: &str, expected: &str) -> PyResult<()> {
    let refuse = |what: String| Err(PyTypeError::new_err(format!("{name} must hold real numbers, got {what}")));
    let entry = |what: String| Err(PyValueError::new_err(format!("{name} must be {expected}, got {what}")));
    let mut stack = vec![];
    if obj.hasattr("dtype").unwrap_or(false) {
        match dtype_kind(obj).as_deref() {
            Some(k @ ("c" | "U" | "S" | "M" | "m" | "V")) => return refuse(format!("{} of dtype kind {k:?}", describe(obj))),
            // An object array's items, which numpy's cast would parse or cast.
            Some("O") => {
                if let Ok(items) = obj.call_method0("ravel").and_then(|r| r.try_iter()) {
                    stack.extend(items.flatten());
                }
            }
            _ => return Ok(()),
        }
    } else if let Some(what) = not_real(obj) {
        return entry(what);
    } else if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        stack.push(obj.clone());
    }
    {
        // Items as numpy would flatten them: nested lists and tuples, arrays.
        let mut seen = 0usize;
        while let Some(item) = stack.pop() {
            seen += 1;
            // A sequence too large to hold a state: the extraction says so.
            if seen > 1 << 16 {
                break;
            }
            if item.is_instance_of::<PyList>() || item.is_instance_of::<PyTuple>() {
                stack.extend(item.try_iter()?.flatten());
            } else if item.hasattr("dtype").unwrap_or(false) {
                // Its dtype only (an object array may hold itself).
                if dtype_kind(&item).is_some_and(|k| ["c", "U", "S", "M", "m", "V"].contains(&k.as_str())) {
                    return entry(format!("{} holding {}", describe(obj), describe(&item)));
                }
            } else if let Some(what) = not_real(&item) {
                return entry(format!("{} holding {what}", describe(obj)));
            }
        }
    }
    Ok(())
}

/// The numpy dtype kind of `obj` (`"f"`, `"U"`, ...), if it has one.
fn dtype_kind(obj: &Bound<'_, PyAny>) -> Option<String> {
    obj.getattr("dtype").and_then(|d| d.getattr("kind")).and_then(|k| k.extract::<String>()).ok()
}

/// `str '1'`, `complex`: what `obj` is when it is text, bytes or a complex
/// number, which numpy would parse or cast to a float; `None` otherwise.
fn not_real(obj: &Bound<'_, PyAny>) -> Option<String> {
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() || obj.is_instance_of::<PyByteArray>() {
        let shown = obj.repr().map_or_else(|_| "?".to_string(), |r| r.to_string());
        let shown: String = shown.chars().take(20).collect();
        return Some(format!("{} {shown}", describe(obj)));
    }
    obj.is_instance_of::<PyComplex>().then(|| describe(obj))
}

fn finite(name: &str, values: impl Iterator<Item = f64>) -> PyResult<()> {
    for (i, x) in values.enumerate() {
        if !x.is_finite() {
            return Err(PyValueError::new_err(format!(
                "{name}[{i}] must be finite, got {x}"
            )));
        }
    }
    Ok(())
}

/// A 0-based index below `len` from a Python int (or numpy integer); negative or
/// too large (however large) is an `IndexError`, anything but an integer a
/// `TypeError`.
pub fn index(obj: &Bound<'_, PyAny>, name: &str, len: usize, what: &str) -> PyResult<usize> {
    let out_of_range = |shown: String| {
        PyIndexError::new_err(format!(
            "{name} must be in 0..={} ({what}), got {shown}",
            len.saturating_sub(1)
        ))
    };
    // `__index__` accepts ints and numpy integers, refuses floats and strings.
    let as_int = obj.call_method0("__index__").map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be an integer ({what}), got {}",
            describe(obj)
        ))
    })?;
    match as_int.extract::<i64>() {
        Ok(j) => match usize::try_from(j) {
            Ok(i) if i < len => Ok(i),
            _ => Err(out_of_range(j.to_string())),
        },
        // Beyond i64: out of range all the same.
        Err(_) => Err(out_of_range(as_int.to_string())),
    }
}

/// Names the entries of a state vector of `n` modes, for messages.
pub fn state_names(n: usize) -> String {
    if n == 1 {
        "theta1, theta2, q1".to_string()
    } else {
        format!("theta1, theta2, q1..q{n}")
    }
}
