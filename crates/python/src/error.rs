//! `SpacetimeError`: every failure, with the message the CLI prints.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::{PyErr, Python};

create_exception!(
    _spacetime,
    SpacetimeError,
    PyValueError,
    "A spacetime operation failed: bad input, an output refused, or a value out of range. The message is the \
     CLI's one line, naming the file, frame, vertex, face, field or value at fault."
);

/// `e` as a `SpacetimeError`, prefixed with `context` where given (as the CLI does).
pub fn to_py(e: &(dyn std::error::Error + 'static), context: Option<&str>) -> PyErr {
    let line = spacetime_io::error_line(e);
    SpacetimeError::new_err(match context {
        Some(c) if !line.starts_with(c) => format!("{c}: {line}"),
        _ => line,
    })
}

/// A `SpacetimeError` with this message.
pub fn message(text: impl Into<String>) -> PyErr {
    SpacetimeError::new_err(text.into())
}

/// A `UserWarning` with this text, reported at the caller of the Python wrapper that
/// called us (stack level 2), as the CLI's `note:` lines are.
pub fn warn_caller(py: Python<'_>, text: String) -> pyo3::PyResult<()> {
    let text = std::ffi::CString::new(text).unwrap_or_default();
    PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyUserWarning>(), &text, 2)
}
