//! The errors the bindings raise: a `ValueError` with the message the CLI
//! would print, and `VanishedError` of a forward variable that vanished.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

pyo3::create_exception!(
    adhsmm,
    VanishedError,
    PyValueError,
    "The forward variable vanished (every alpha_t is 0): the run has outlasted every \
     state's dmax, or an observation has zero density under every state. `step` is the \
     step, `h` the rows computed before it, shape (step, K)."
);

/// A `ValueError` with the message the CLI would print (one line, control
/// characters escaped, long words and the whole shortened with their length).
pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(adhsmm::printable(&e.to_string()))
}

/// [`value_error`] of an error about demonstrations given as arrays: a
/// row named without the line it would have in a CSV file.
pub(crate) fn array_error(e: impl std::fmt::Display) -> PyErr {
    value_error(adhsmm::frames::without_lines(&e.to_string()))
}

/// An exception raised while a Python object was read, as the error of
/// the argument `name`: a `ValueError` naming it, except for those that
/// are not about the value (`KeyboardInterrupt`, `SystemExit`,
/// `MemoryError`), which propagate as they are.
pub(crate) fn reading_error(py: Python<'_>, e: PyErr, name: &str) -> PyErr {
    let about_the_value = e.is_instance_of::<pyo3::exceptions::PyException>(py)
        && !e.is_instance_of::<pyo3::exceptions::PyMemoryError>(py);
    if about_the_value {
        value_error(format!("{name}: {e}"))
    } else {
        e
    }
}
