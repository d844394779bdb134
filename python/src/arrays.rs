//! Conversions between Python objects (numpy arrays, whole numbers) and the
//! Rust types the crates read and give: rows as the CLI's CSV tables,
//! vectors, counts, and arrays back to Python.

use crate::error::{reading_error, value_error};
use csv_table::Table;
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

/// A float64 array of any shape, and one of shape (K,).
pub(crate) type Array<'py> = Bound<'py, PyArrayDyn<f64>>;
pub(crate) type Vector<'py> = Bound<'py, PyArray1<f64>>;

/// `obj` as a float64 array: its values in row-major order and its shape.
/// Where `column`, a 1-D array is read as one value a row (a state file),
/// else as one row.
pub(crate) fn float_array(
    obj: &Bound<'_, PyAny>,
    name: &str,
    column: bool,
) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let numpy = obj.py().import("numpy")?;
    // As given (no copy of an array), so that its kind and size are known
    // before anything is converted or copied.
    let given = numpy
        .call_method1("asarray", (obj,))
        .map_err(|e| reading_error(obj.py(), e, name))?;
    let dtype = given.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(value_error(format!(
            "{name}: an array of {}, expected real numbers",
            dtype.str()?
        )));
    }
    let shape: Vec<usize> = given.getattr("shape")?.extract()?;
    check_array_budget(name, &shape, column)?;
    let arr = numpy
        .call_method1("asarray", (given, "float64"))
        .map_err(|e| reading_error(obj.py(), e, name))?
        .cast_into::<PyArrayDyn<f64>>()?;
    let view = arr.readonly();
    let view = view.as_array();
    Ok((view.iter().copied().collect(), view.shape().to_vec()))
}

/// The memory an array of `shape` takes once read: its values copied, then
/// its rows as a CSV table's ([`csv_table::limits::table_bytes`]), checked
/// against the memory budget before any copy: a broadcast or zero-width
/// array of a huge shape is refused, not allocated.
fn check_array_budget(name: &str, shape: &[usize], column: bool) -> PyResult<()> {
    let product = |dims: &[usize]| dims.iter().fold(1u64, |a, &b| a.saturating_mul(b as u64));
    // A 1-D array is one row (or a column); otherwise the first axis counts
    // the rows.
    let (rows, width) = match shape {
        [n, rest @ ..] if !rest.is_empty() => (*n as u64, product(rest)),
        [n] if column => (*n as u64, 1),
        _ => (1, product(shape)),
    };
    let width = usize::try_from(width).unwrap_or(usize::MAX);
    let values = rows.saturating_mul(width as u64).saturating_mul(8);
    let bytes = values.saturating_add(csv_table::limits::table_bytes(rows, width));
    adhsmm::budget::check(&format!("{name} (shape {shape:?})"), bytes).map_err(value_error)
}

/// Refuses non-finite values as the CLI refuses them in a CSV file, the
/// value named by its index as numpy names it (`obs[3, 1]`; `u[1]` for a
/// vector).
pub(crate) fn finite(rows: Vec<Vec<f64>>, name: &str, ndim: usize) -> PyResult<Vec<Vec<f64>>> {
    for (t, row) in rows.iter().enumerate() {
        if let Some(c) = row.iter().position(|v| !v.is_finite()) {
            let at = match ndim {
                1 => format!("{name}[{}]", t.max(c)),
                _ => format!("{name}[{t}, {c}]"),
            };
            let shown = numpy_text(row[c]);
            return Err(value_error(format!("{at}: {shown} is not a finite number")));
        }
    }
    Ok(rows)
}

/// A value that is not finite as numpy prints it: `nan`, `inf`, `-inf`.
pub(crate) fn numpy_text(v: f64) -> &'static str {
    if v.is_nan() {
        "nan"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

pub(crate) fn wrong_ndim(name: &str, ndim: usize, expected: &str) -> PyErr {
    value_error(format!("{name}: a {ndim}-D array, expected {expected}"))
}

/// `obj` as the CSV table the CLI would read: a 2-D array (rows = time
/// steps), or, where `one_row`, a 1-D array as a single row.
pub(crate) fn rows(obj: &Bound<'_, PyAny>, name: &str, one_row: bool) -> PyResult<Table> {
    let (data, shape) = float_array(obj, name, false)?;
    let (rows, width) = match *shape.as_slice() {
        [w] if one_row => (vec![data], w),
        [n, 0] => (vec![Vec::new(); n], 0),
        [_, w] => (data.chunks(w).map(<[f64]>::to_vec).collect(), w),
        _ => {
            let expected = if one_row { "1-D or 2-D" } else { "2-D" };
            return Err(wrong_ndim(name, shape.len(), expected));
        }
    };
    Ok(table(finite(rows, name, shape.len())?, width))
}

/// `obj` as one vector (a 1-D array).
pub(crate) fn vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let data = raw_vector(obj, name)?;
    Ok(finite(vec![data], name, 1)?.remove(0))
}

/// Most values of a float64 vector read without the checks of
/// [`float_array`] (a sample of a control loop: its size is no budget's
/// concern, and the calls into numpy would cost more than the step).
const SMALL_VECTOR: usize = 4096;

/// `obj` as one vector (a 1-D array) whose values may be NaN or infinite
/// (a faulty sensor's sample). A float64 ndarray of at most
/// [`SMALL_VECTOR`] values is read directly; anything else through
/// [`float_array`].
pub(crate) fn raw_vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        if let Ok(view) = arr.try_readonly() {
            let view = view.as_array();
            if view.len() <= SMALL_VECTOR {
                return Ok(view.iter().copied().collect());
            }
        }
    }
    let (data, shape) = float_array(obj, name, false)?;
    if shape.len() != 1 {
        return Err(wrong_ndim(name, shape.len(), "1-D"));
    }
    Ok(data)
}

/// Rows of `width` values as a CSV table: columns named by their index.
pub(crate) fn table(rows: Vec<Vec<f64>>, width: usize) -> Table {
    Table {
        header: (0..width).map(|j| j.to_string()).collect(),
        rows,
    }
}

/// A count or seed given from Python (a negative number is a `ValueError`).
pub(crate) fn whole<T: TryFrom<i128>>(value: Whole, name: &str) -> PyResult<T> {
    let Whole(value) = value;
    T::try_from(value).map_err(|_| value_error(format!("{name}: {value} is out of range")))
}

/// A whole-number argument: a Python or numpy integer. A bool, which
/// Python counts as an int, is refused (`steps=True` is not one step).
pub(crate) struct Whole(pub(crate) i128);

impl<'a, 'py> FromPyObject<'a, 'py> for Whole {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if obj.is_instance_of::<pyo3::types::PyBool>() {
            return Err(pyo3::exceptions::PyTypeError::new_err(
                "expected a whole number, not a bool",
            ));
        }
        Ok(Whole(obj.extract()?))
    }
}

/// `data` (row-major) as an array of `shape`.
pub(crate) fn array<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Array<'py>> {
    PyArray1::from_vec(py, data).reshape(shape)
}

/// A read-only copy of `data` (row-major) as an array of `shape`.
pub(crate) fn frozen<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    shape: &[usize],
) -> PyResult<Array<'py>> {
    let a = array(py, data, shape)?;
    a.call_method1("setflags", (false,))?;
    Ok(a)
}

/// A trajectory as `(reference (T, E), covariance (T, D, D))`.
pub(crate) fn trajectory_arrays<'py>(
    py: Python<'py>,
    traj: &trajectory::Trajectory,
) -> PyResult<(Array<'py>, Array<'py>)> {
    let (t, d, e) = (traj.len(), traj.position_dim(), traj.emission_dim());
    Ok((
        array(py, traj.zeta_hat().to_vec(), &[t, e])?,
        array(py, traj.position_covariances().to_vec(), &[t, d, d])?,
    ))
}
