//! `adhsmm._adhsmm`: the Python bindings of the ADHSMM toolkit (Rozo et al.
//! 2016). A thin layer: every function converts numpy arrays to the rows
//! the `adhsmm` command reads from its CSV files and calls the same
//! function of the `adhsmm` crate the command calls, so the numbers are the same
//! bits and the errors (raised as `ValueError`) the same one-line messages.
//! Long computations run without the GIL.
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.

use adhsmm::frames::Frames;
use adhsmm::{
    durations, fit, forward, gains, reproduce, retrieve, score, states, Error, Inputs, Origin,
};
use csv_table::Table;
use duration::DurationKind;
use hsmm::{Adhsmm, Emission, Topology};
use model_file::{AdhsmmFile, AdhsmmModel, AnyFile, TpModel};
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

mod online;

/// A float64 array of any shape, and one of shape (K,).
pub(crate) type Array<'py> = Bound<'py, PyArrayDyn<f64>>;
type Vector<'py> = Bound<'py, PyArray1<f64>>;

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
fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(adhsmm::printable(&e.to_string()))
}

/// [`value_error`] of an error about demonstrations given as arrays: a
/// row named without the line it would have in a CSV file.
fn array_error(e: impl std::fmt::Display) -> PyErr {
    value_error(adhsmm::frames::without_lines(&e.to_string()))
}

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
fn finite(rows: Vec<Vec<f64>>, name: &str, ndim: usize) -> PyResult<Vec<Vec<f64>>> {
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
fn numpy_text(v: f64) -> &'static str {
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
fn rows(obj: &Bound<'_, PyAny>, name: &str, one_row: bool) -> PyResult<Table> {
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
fn vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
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
fn table(rows: Vec<Vec<f64>>, width: usize) -> Table {
    Table {
        header: (0..width).map(|j| j.to_string()).collect(),
        rows,
    }
}

/// A count or seed given from Python (a negative number is a `ValueError`).
fn whole<T: TryFrom<i128>>(value: Whole, name: &str) -> PyResult<T> {
    let Whole(value) = value;
    T::try_from(value).map_err(|_| value_error(format!("{name}: {value} is out of range")))
}

/// A whole-number argument: a Python or numpy integer. A bool, which
/// Python counts as an int, is refused (`steps=True` is not one step).
pub(crate) struct Whole(i128);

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

/// An exception raised while a Python object was read, as the error of
/// the argument `name`: a `ValueError` naming it, except for those that
/// are not about the value (`KeyboardInterrupt`, `SystemExit`,
/// `MemoryError`), which propagate as they are.
fn reading_error(py: Python<'_>, e: PyErr, name: &str) -> PyErr {
    let about_the_value = e.is_instance_of::<pyo3::exceptions::PyException>(py)
        && !e.is_instance_of::<pyo3::exceptions::PyMemoryError>(py);
    if about_the_value {
        value_error(format!("{name}: {e}"))
    } else {
        e
    }
}

/// `states`: a whole number K, or `"auto"` / `"auto:MIN-MAX"` (K by BIC, as
/// `adhsmm fit --states auto`).
fn states_arg(states: &Bound<'_, PyAny>) -> PyResult<fit::States> {
    if let Ok(text) = states.extract::<String>() {
        if !text.starts_with("auto") {
            return Err(value_error(format!(
                "states: {text:?} is not a number of states or auto[:MIN-MAX]"
            )));
        }
        return text
            .parse()
            .map_err(|e: String| value_error(format!("states: {e}")));
    }
    let k: Whole = states
        .extract()
        .map_err(|_| value_error("states: expected a whole number or \"auto[:MIN-MAX]\""))?;
    Ok(fit::States::Fixed(whole(k, "states")?))
}

fn input_rows(inputs: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<Table>> {
    inputs.map(|u| rows(u, name, true)).transpose()
}

fn read_inputs<E: Emission>(
    inputs: Option<&Bound<'_, PyAny>>,
    name: &str,
    model: &hsmm::Model<E, DurationKind>,
) -> PyResult<Option<Inputs>> {
    input_rows(inputs, name)?
        .map(|t| Inputs::from_table(t, name, model).map_err(value_error))
        .transpose()
}

fn read_states(states: &Bound<'_, PyAny>, k: usize) -> PyResult<Vec<usize>> {
    let (data, shape) = float_array(states, "states", true)?;
    if shape.len() != 1 {
        return Err(wrong_ndim("states", shape.len(), "1-D"));
    }
    let t = table(
        finite(data.into_iter().map(|s| vec![s]).collect(), "states", 1)?,
        1,
    );
    states::from_table(&t, Origin::Array("states"), k).map_err(value_error)
}

/// `frames` for a task-parameterised model: one row (1-D, or 2-D of one
/// row) or one per step, of `P (D + D^2)` columns, frame by frame its
/// origin `b_j` then its matrix `A_j` row by row
/// ([`adhsmm::frames::column_names`]).
fn read_frames(frames: &Bound<'_, PyAny>, model: &TpModel) -> PyResult<Frames> {
    let mut table = rows(frames, "frames", true)?;
    let (p, d) = (model.num_frames(), model.base_position_dim());
    let names = adhsmm::frames::column_names(p, d);
    if table.width() != names.len() {
        return Err(value_error(format!(
            "frames: {} columns, expected P (D + D^2) = {}: for each of the {p} frames, its \
             origin b_j ({d} values) then its matrix A_j row by row ({} values)",
            table.width(),
            names.len(),
            d * d
        )));
    }
    table.header = names;
    Frames::from_table(&table, Origin::Array("frames"), model).map_err(value_error)
}

/// Demonstrations with `p` task frames in their last columns, each frame
/// its origin (`d` values) then its matrix row by row (`d^2`): those
/// columns named as the CLI's files name them (`f{j}_b{k}`,
/// `f{j}_a{r}{c}`); `input_cols` must be among the others.
fn name_frame_columns(
    tables: &mut [(String, Table)],
    input_cols: &[String],
    p: usize,
    d: usize,
) -> PyResult<()> {
    let names = adhsmm::frames::column_names(p, d);
    for (name, table) in tables.iter_mut() {
        let w = table.width();
        // Too few columns: `recordings` says the tables differ.
        let Some(first) = w.checked_sub(names.len()).filter(|&f| f > 0) else {
            return Err(value_error(format!(
                "{name}: {w} columns, fewer than the {} of {p} frames (each D + D^2 = {}) and a \
                 position",
                names.len(),
                d + d * d
            )));
        };
        if let Some(c) = input_cols
            .iter()
            .find(|c| c.parse::<usize>().is_ok_and(|c| c >= first))
        {
            return Err(value_error(format!(
                "input column {c} is a frame column: the last {} of the {w} columns of {name} \
                 are the {p} frames",
                names.len()
            )));
        }
        table.header[first..].clone_from_slice(&names);
    }
    Ok(())
}

/// The position dimension `D` of demonstrations of `width` columns, of
/// which `inputs` are inputs and the last `P (D + D^2)` the frames.
fn frame_position_dim(width: usize, inputs: usize, p: usize) -> PyResult<usize> {
    (1..=hsmm::learn::MAX_FRAME_DIM)
        .find(|d| d + inputs + p * (d + d * d) == width)
        .ok_or_else(|| {
            value_error(format!(
                "demos[0]: {width} columns do not split into D positions, {inputs} input \
                 columns and {p} frames of D + D^2 columns each (D <= {})",
                hsmm::learn::MAX_FRAME_DIM
            ))
        })
}

/// `data` (row-major) as an array of `shape`.
pub(crate) fn array<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Array<'py>> {
    PyArray1::from_vec(py, data).reshape(shape)
}

/// A read-only copy of `data` (row-major) as an array of `shape`.
fn frozen<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Array<'py>> {
    let a = array(py, data, shape)?;
    a.call_method1("setflags", (false,))?;
    Ok(a)
}

/// A trajectory as `(reference (T, E), covariance (T, D, D))`.
fn trajectory_arrays<'py>(
    py: Python<'py>,
    traj: &trajectory::Trajectory,
) -> PyResult<(Array<'py>, Array<'py>)> {
    let (t, d, e) = (traj.len(), traj.position_dim(), traj.emission_dim());
    Ok((
        array(py, traj.zeta_hat().to_vec(), &[t, e])?,
        array(py, traj.position_covariances().to_vec(), &[t, d, d])?,
    ))
}

/// `$body` with `$m` the model of the file `$file`, of either kind.
macro_rules! either {
    ($file:expr, $m:ident => $body:expr) => {
        match $file {
            AnyFile::Plain(f) => {
                let $m = &f.model;
                $body
            }
            AnyFile::Tp(f) => {
                let $m = &f.model;
                $body
            }
        }
    };
}

/// An ADHSMM as the model file `adhsmm/1` holds it (eq. 2-9, 12), its
/// emissions Gaussian or task-parameterised.
#[pyclass(module = "adhsmm", frozen)]
struct Model {
    inner: Arc<AnyFile>,
}

impl Model {
    /// A model of the file `file`.
    fn of(file: impl Into<AnyFile>) -> Self {
        Model {
            inner: Arc::new(file.into()),
        }
    }

    /// The plain model, or for a task-parameterised one an error saying
    /// that `what` needs the frames of a situation.
    pub(crate) fn plain(&self, what: &str) -> PyResult<&AdhsmmModel> {
        match &*self.inner {
            AnyFile::Plain(f) => Ok(&f.model),
            AnyFile::Tp(f) => Err(value_error(format!(
                "{what}: a task-parameterised model ({} frames) needs the frames of its \
                 situation: make its model with Model.given(frames)",
                f.model.num_frames()
            ))),
        }
    }

    /// The error of `frames` given to a model without frames, or of a
    /// task-parameterised one whose `what` is called without them.
    fn frames_error(&self, what: &str) -> PyErr {
        match &*self.inner {
            AnyFile::Plain(_) => value_error(
                "frames: the model is not task-parameterised (its emissions have no frames)",
            ),
            AnyFile::Tp(f) => value_error(format!(
                "{what}: a task-parameterised model ({} frames) needs them: pass frames=, one \
                 row of P (D + D^2) values (each frame's origin b_j, then A_j row by row) or one \
                 per step",
                f.model.num_frames()
            )),
        }
    }

    /// The trajectory of `states` (eq. 19-20), a task-parameterised
    /// model's under `frames`.
    fn trajectory(
        &self,
        py: Python<'_>,
        states: &Bound<'_, PyAny>,
        scale: f64,
        frames: Option<&Bound<'_, PyAny>>,
        what: &str,
    ) -> PyResult<trajectory::Trajectory> {
        let k = either!(&*self.inner, m => m.num_states());
        let states = read_states(states, k)?;
        match (&*self.inner, frames) {
            (AnyFile::Plain(f), None) => py.detach(|| retrieve::retrieve(&f.model, &states, scale)),
            (AnyFile::Tp(f), Some(frames)) => {
                let frames = read_frames(frames, &f.model)?;
                py.detach(|| adhsmm::frames::retrieve(&f.model, &states, &frames, scale))
            }
            _ => return Err(self.frames_error(what)),
        }
        .map_err(value_error)
    }

    /// Every Gaussian of the emissions, state by state (and, for a
    /// task-parameterised model, frame by frame within a state).
    fn gaussians(&self) -> Vec<&gauss::Gaussian> {
        match &*self.inner {
            AnyFile::Plain(f) => f.model.emissions().iter().collect(),
            AnyFile::Tp(f) => (f.model.emissions().iter())
                .flat_map(|e| e.frames())
                .collect(),
        }
    }

    /// `dims` (states first) with the frames after the states, for a
    /// task-parameterised model.
    fn shape(&self, dims: &[usize]) -> Vec<usize> {
        let mut shape = dims.to_vec();
        if self.num_frames() > 0 {
            shape.insert(1, self.num_frames());
        }
        shape
    }

    /// The model file's top-level field `key` beside the model (training
    /// records), as Python objects.
    fn metadata<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(value) = self.inner.metadata().get(key) else {
            return Ok(None);
        };
        let json = py.import("json")?;
        Ok(Some(json.call_method1("loads", (value.to_string(),))?))
    }
}

#[pymethods]
impl Model {
    /// Number of states K.
    #[getter]
    fn num_states(&self) -> usize {
        either!(&*self.inner, m => m.num_states())
    }

    /// Derivative blocks per observation (1: x, 2: x, dx, 3: x, dx, ddx; eq. 10-12).
    #[getter]
    fn nb_deriv(&self) -> usize {
        either!(&*self.inner, m => m.nb_deriv().get())
    }

    /// Time step of the demonstrations (s).
    #[getter]
    fn dt(&self) -> f64 {
        either!(&*self.inner, m => m.dt())
    }

    /// Dimension of the duration input u (0 without input).
    #[getter]
    fn input_dim(&self) -> usize {
        either!(&*self.inner, m => m.input_dim())
    }

    /// Position dimension D (of the base frame).
    #[getter]
    fn dim(&self) -> usize {
        match &*self.inner {
            AnyFile::Plain(f) => f.model.position_dim(),
            AnyFile::Tp(f) => f.model.base_position_dim(),
        }
    }

    /// Observation dimension E = D * nb_deriv (of the base frame, and of
    /// each frame's Gaussian).
    #[getter]
    fn emission_dim(&self) -> usize {
        self.dim() * self.nb_deriv()
    }

    /// Task frames P of a task-parameterised model (`fit(frames=P)`); 0
    /// for a model without.
    #[getter]
    fn num_frames(&self) -> usize {
        self.inner.num_frames()
    }

    /// Initial state probabilities Pi, shape (K,).
    #[getter]
    fn prior<'py>(&self, py: Python<'py>) -> PyResult<Array<'py>> {
        let prior = either!(&*self.inner, m => m.prior().to_vec());
        let k = prior.len();
        frozen(py, prior, &[k])
    }

    /// Transition matrix a_{i,j}, shape (K, K); for a model whose
    /// transitions read the input, their topology (the weights are the
    /// model file's `transition_input`).
    #[getter]
    fn transition<'py>(&self, py: Python<'py>) -> PyResult<Array<'py>> {
        let k = self.num_states();
        let rows = either!(&*self.inner, m => m.transition().concat());
        frozen(py, rows, &[k, k])
    }

    /// Emission means mu_i over [x, dx, ddx] (eq. 12), shape (K, E); for a
    /// task-parameterised model each frame's, in its coordinates, (K, P, E).
    #[getter]
    fn means<'py>(&self, py: Python<'py>) -> PyResult<Array<'py>> {
        let (k, e) = (self.num_states(), self.emission_dim());
        let gaussians = self.gaussians();
        let data = gaussians
            .iter()
            .flat_map(|g| g.mean().iter().copied())
            .collect();
        frozen(py, data, &self.shape(&[k, e]))
    }

    /// Emission covariances Sigma_i (eq. 12), shape (K, E, E); for a
    /// task-parameterised model each frame's, (K, P, E, E).
    #[getter]
    fn covariances<'py>(&self, py: Python<'py>) -> PyResult<Array<'py>> {
        let (k, e) = (self.num_states(), self.emission_dim());
        // nalgebra is column-major; a covariance is symmetric, but copy row by row anyway.
        let data = self
            .gaussians()
            .iter()
            .flat_map(|g| g.cov().transpose().iter().copied().collect::<Vec<_>>())
            .collect();
        frozen(py, data, &self.shape(&[k, e, e]))
    }

    /// The plain model of a situation: every state's Gaussian the product
    /// of its frames' Gaussians mapped into the base frame by the frames
    /// given, one row of P (D + D^2) values (each frame's origin b_j, then
    /// A_j row by row). For the online controller, the filter, and every
    /// function of a plain model.
    fn given(&self, frames: &Bound<'_, PyAny>) -> PyResult<Model> {
        let AnyFile::Tp(f) = &*self.inner else {
            return Err(self.frames_error("given"));
        };
        let frames = read_frames(frames, &f.model)?;
        let plain = frames.fixed_model(&f.model, "given").map_err(value_error)?;
        Ok(Model::of(AdhsmmFile::new(plain)))
    }

    /// Writes the model file (the CLI's `adhsmm/1` file, byte for byte).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.inner.save(&path).map_err(value_error)
    }

    /// The model file's text.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// The model a model file's text holds (the inverse of `to_json`),
    /// validated as `load` validates a file.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Model> {
        let file = AnyFile::from_json_within(text, adhsmm::budget::memory())
            .map_err(|e| value_error(Error::from(e)))?;
        Ok(Model::of(file))
    }

    /// A model from its parameters, validated as a model file is (a message
    /// names the field, e.g. `emissions[1].cov: not positive definite`), so
    /// that parameters learned elsewhere (pbdlib, hmmlearn) come in:
    /// `prior` (K,), `transition` (K, K), `means` (K, E), `covariances`
    /// (K, E, E), `durations` the model file's entries (a list of dicts,
    /// as :attr:`duration_models` gives them) or a (K, 2) array of the
    /// lognormal `(mu, var)` of `log d` per state, and the sampling
    /// `nb_deriv`, `dt`.
    #[staticmethod]
    #[pyo3(signature = (prior, transition, means, covariances, durations, nb_deriv, dt))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        py: Python<'_>,
        prior: &Bound<'_, PyAny>,
        transition: &Bound<'_, PyAny>,
        means: &Bound<'_, PyAny>,
        covariances: &Bound<'_, PyAny>,
        durations: &Bound<'_, PyAny>,
        nb_deriv: Whole,
        dt: f64,
    ) -> PyResult<Model> {
        use serde_json::{json, Value};
        // Arrays as nested JSON lists, each checked finite as the file's
        // numbers are.
        let nested = |obj: &Bound<'_, PyAny>, name: &str, ndim: usize| -> PyResult<Value> {
            let (data, shape) = float_array(obj, name, false)?;
            if shape.len() != ndim {
                return Err(wrong_ndim(name, shape.len(), &format!("{ndim}-D")));
            }
            if let Some(i) = data.iter().position(|v| !v.is_finite()) {
                let mut index = Vec::with_capacity(shape.len());
                let mut rest = i;
                for &n in shape.iter().rev() {
                    index.push((rest % n.max(1)).to_string());
                    rest /= n.max(1);
                }
                index.reverse();
                return Err(value_error(format!(
                    "{name}[{}]: {} is not a finite number",
                    index.join(", "),
                    numpy_text(data[i])
                )));
            }
            fn build(data: &[f64], shape: &[usize]) -> Value {
                match shape {
                    [] | [_] => Value::from(data.to_vec()),
                    [n, rest @ ..] => {
                        let size = rest.iter().product::<usize>();
                        Value::Array(
                            (0..*n)
                                .map(|i| build(&data[i * size..(i + 1) * size], rest))
                                .collect(),
                        )
                    }
                }
            }
            Ok(build(&data, &shape))
        };
        let means = nested(means, "means", 2)?;
        let covs = nested(covariances, "covariances", 3)?;
        let (Value::Array(means), Value::Array(covs)) = (means, covs) else {
            return Err(value_error("means and covariances: expected arrays"));
        };
        if means.len() != covs.len() {
            return Err(value_error(format!(
                "means: {} states, covariances: {}",
                means.len(),
                covs.len()
            )));
        }
        let emissions: Vec<Value> = means
            .into_iter()
            .zip(covs)
            .map(|(m, c)| json!({"mean": m, "cov": c}))
            .collect();
        let sequence = durations.is_instance_of::<pyo3::types::PyList>()
            || durations.is_instance_of::<pyo3::types::PyTuple>();
        let entries = sequence
            && durations
                .get_item(0)
                .is_ok_and(|d| d.is_instance_of::<pyo3::types::PyDict>());
        let durations: Value = if entries {
            let text: String = py
                .import("json")?
                .call_method1("dumps", (durations,))
                .map_err(|e| reading_error(py, e, "durations"))?
                .extract()?;
            serde_json::from_str(&text).map_err(|e| value_error(format!("durations: {e}")))?
        } else {
            let Value::Array(rows) = nested(durations, "durations", 2)? else {
                return Err(value_error("durations: expected a (K, 2) array"));
            };
            let entries = rows
                .into_iter()
                .map(|r| match r.as_array().map(Vec::as_slice) {
                    Some([mu, var]) => Ok(json!({"type": "lognormal", "mu": mu, "var": var})),
                    _ => Err(value_error(
                        "durations: a (K, 2) array of (mu, var) per state, or the model \
                         file's entries",
                    )),
                })
                .collect::<PyResult<Vec<Value>>>()?;
            Value::Array(entries)
        };
        let nb_deriv: usize = whole(nb_deriv, "nb_deriv")?;
        let doc = json!({
            "format": "adhsmm/1",
            "nb_deriv": nb_deriv,
            "dt": dt,
            "prior": nested(prior, "prior", 1)?,
            "transition": nested(transition, "transition", 2)?,
            "emissions": emissions,
            "durations": durations,
        });
        // serde_json refuses non-finite numbers: dt is checked here.
        if !dt.is_finite() {
            return Err(value_error(format!("dt: {dt} is not finite")));
        }
        Model::from_json(&doc.to_string())
    }

    /// The duration model of every state as the model file writes it (a
    /// list of dicts: `{"type": "lognormal", "mu", "var"}` or `{"type":
    /// "gmm", "input_dim", "weights", "means", "covs", ...}`), the
    /// `durations` argument of :meth:`from_arrays`.
    #[getter]
    fn duration_models<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let doc = py
            .import("json")?
            .call_method1("loads", (self.inner.to_json(),))?;
        doc.get_item("durations")
    }

    /// Pickling and `copy.deepcopy`: the model file's text, read back by
    /// :meth:`from_json`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = py.get_type::<Model>().getattr("from_json")?;
        Ok((from_json, (self.inner.to_json(),)))
    }

    /// How the model was trained (the model file's `training` record: the
    /// method, iterations, convergence, log-likelihood, parameters, ...),
    /// as a dict; None for a model that was not fitted.
    #[getter]
    fn training<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.metadata(py, "training")
    }

    /// How `fit(states="auto")` chose K: one record per candidate
    /// (`states`, `log_likelihood`, `parameters`, `bic`, or `error`), in
    /// the order tried; None where K was given.
    #[getter]
    fn states_selection<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(training) = self.metadata(py, "training")? else {
            return Ok(None);
        };
        match training.get_item("states_selection") {
            Ok(sel) => Ok(Some(sel.get_item("candidates")?)),
            Err(_) => Ok(None),
        }
    }

    /// The duration of every state given the input u (eq. 5-9): mean and
    /// variance of log d, and dmax = max(1, floor(exp(mu + 2 sqrt(var)))),
    /// each of shape (K,).
    #[pyo3(signature = (u=None))]
    fn durations<'py>(
        &self,
        py: Python<'py>,
        u: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Vector<'py>, Vector<'py>, Vector<'py>)> {
        let u = match u {
            Some(u) => vector(u, "u")?,
            None => Vec::new(),
        };
        let width = u.len();
        let rows = either!(&*self.inner, m => {
            let inputs = Inputs::from_table(table(vec![u], width), "u", m).map_err(value_error)?;
            durations::at(m, &inputs, 0).map_err(value_error)?
        });
        let col = |j: usize| PyArray1::from_vec(py, rows.iter().map(|r| r[j]).collect());
        Ok((col(0), col(1), col(2)))
    }

    /// The rescaled forward variable h_t of eq. (2)-(3), shape (T, K);
    /// T = rows of obs, else of a several-row input, else steps. A
    /// task-parameterised model filters obs with the Gaussians of the
    /// situation `frames` (one row); without obs it needs none.
    #[pyo3(signature = (obs=None, inputs=None, steps=None, frames=None))]
    fn forward<'py>(
        &self,
        py: Python<'py>,
        obs: Option<&Bound<'py, PyAny>>,
        inputs: Option<&Bound<'py, PyAny>>,
        steps: Option<Whole>,
        frames: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let steps = steps.map(|s| whole(s, "steps")).transpose()?;
        match (&*self.inner, frames) {
            (AnyFile::Plain(f), None) => forward_of(py, &f.model, obs, inputs, steps),
            // Without observations the emissions play no part.
            (AnyFile::Tp(f), None) if obs.is_none() => forward_of(py, &f.model, obs, inputs, steps),
            (AnyFile::Tp(f), Some(frames)) => {
                let frames = read_frames(frames, &f.model)?;
                let plain = frames
                    .fixed_model(&f.model, "forward")
                    .map_err(value_error)?;
                forward_of(py, &plain, obs, inputs, steps)
            }
            _ => Err(self.frames_error("forward")),
        }
    }

    /// The state sequence without observations (argmax of h_t, eq. 3) and
    /// its retrieved trajectory (eq. 19-20): states (T,), reference (T, E),
    /// covariance (T, D, D). A task-parameterised model needs `frames`: one
    /// row (fixed), or one per step (they set the length).
    #[pyo3(signature = (inputs=None, steps=None, scale=1.0, frames=None))]
    fn reproduce<'py>(
        &self,
        py: Python<'py>,
        inputs: Option<&Bound<'py, PyAny>>,
        steps: Option<Whole>,
        scale: f64,
        frames: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<i64>>, Array<'py>, Array<'py>)> {
        let steps = steps.map(|s| whole(s, "steps")).transpose()?;
        let (states, traj) = match (&*self.inner, frames) {
            (AnyFile::Plain(f), None) => {
                let m = &f.model;
                let inputs = read_inputs(inputs, "inputs", m)?;
                py.detach(|| -> Result<_, Error> {
                    let rep = reproduce::states(m, inputs.as_ref(), steps)?;
                    let traj = retrieve::retrieve(m, &rep.states, scale)?;
                    Ok((rep.states, traj))
                })
            }
            (AnyFile::Tp(f), Some(frames)) => {
                let m = &f.model;
                let inputs = read_inputs(inputs, "inputs", m)?;
                let frames = read_frames(frames, m)?;
                py.detach(|| reproduce::with_frames(m, &frames, inputs.as_ref(), steps, scale))
            }
            _ => return Err(self.frames_error("reproduce")),
        }
        .map_err(value_error)?;
        let states = PyArray1::from_vec(py, states.iter().map(|&s| s as i64).collect());
        let (reference, cov) = trajectory_arrays(py, &traj)?;
        Ok((states, reference, cov))
    }

    /// The most likely trajectory of a state sequence and its covariance
    /// (eq. 19-20, covariance scaled by sigma = scale): reference (T, E)
    /// [x, dx, ddx] and the position block Sigma^x_t (T, D, D). A
    /// task-parameterised model needs `frames`: one row, or one per state.
    #[pyo3(signature = (states, scale=1.0, frames=None))]
    fn retrieve<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        scale: f64,
        frames: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Array<'py>, Array<'py>)> {
        let traj = self.trajectory(py, states, scale, frames, "retrieve")?;
        trajectory_arrays(py, &traj)
    }

    /// Infinite-horizon LQR gains K_t (eq. 21-22, Q_t = diag((Sigma^x_t)^-1, 0),
    /// R = r I) tracking the retrieved trajectory, shape (T, D, 2D); `frames`
    /// as for :meth:`retrieve`.
    #[pyo3(signature = (states, r, scale=1.0, frames=None))]
    fn lqr_gains<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        r: f64,
        scale: f64,
        frames: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Array<'py>> {
        let traj = self.trajectory(py, states, scale, frames, "lqr_gains")?;
        let (t, d, dt) = (traj.len(), traj.position_dim(), self.dt());
        let k = py
            .detach(|| -> Result<Vec<f64>, Error> {
                Ok(gains::tracker(&traj, dt, r, false)?.gains().to_vec())
            })
            .map_err(value_error)?;
        array(py, k, &[t, d, 2 * d])
    }

    /// The log-likelihood of demonstrations under the model (`adhsmm
    /// score`): each a 2-D array as `fit` takes it (the columns
    /// `input_cols` are the input u, all others positions; the derivatives
    /// by forward differences), scored by the normaliser of the forward
    /// variable (eq. 3). `prefix`: they may stop in any state (else they
    /// end in a final state, as whole tasks).
    #[pyo3(signature = (demos, input_cols=None, prefix=false))]
    fn score(
        &self,
        py: Python<'_>,
        demos: Vec<Bound<'_, PyAny>>,
        input_cols: Option<Vec<Whole>>,
        prefix: bool,
    ) -> PyResult<Score> {
        let mut tables = demo_tables(&demos)?;
        let cols = column_names(input_cols);
        self.name_frames(&mut tables, &cols)?;
        let ending = score::ending(prefix);
        let scores = py
            .detach(|| either!(&*self.inner, m => score::score_tables(m, &tables, &cols, ending)))
            .map_err(array_error)?;
        Ok(Score { scores })
    }

    /// The decoding of one demonstration (`adhsmm decode`), read as
    /// :meth:`score` reads it: the most likely state sequence
    /// (explicit-duration Viterbi), its segments, and the posterior of every
    /// state at every step (forward-backward).
    #[pyo3(signature = (demo, input_cols=None, prefix=false))]
    fn decode(
        &self,
        py: Python<'_>,
        demo: &Bound<'_, PyAny>,
        input_cols: Option<Vec<Whole>>,
        prefix: bool,
    ) -> PyResult<Decoding> {
        let name = "demo";
        let mut tables = vec![(name.to_string(), rows(demo, name, false)?)];
        let cols = column_names(input_cols);
        self.name_frames(&mut tables, &cols)?;
        let (_, table) = tables.remove(0);
        let ending = score::ending(prefix);
        let decoding = py
            .detach(
                || either!(&*self.inner, m => score::decode_table(m, name, table, &cols, ending)),
            )
            .map_err(array_error)?;
        Ok(Decoding { decoding })
    }

    fn __repr__(&self) -> String {
        let frames = match self.num_frames() {
            0 => String::new(),
            p => format!(", num_frames={p}"),
        };
        format!(
            "adhsmm.Model(num_states={}, dim={}, nb_deriv={}, dt={:?}, input_dim={}{frames})",
            self.num_states(),
            self.dim(),
            self.nb_deriv(),
            self.dt(),
            self.input_dim()
        )
    }
}

impl Model {
    /// For a task-parameterised model, the frame columns of `tables` (the
    /// last of each) named as the CLI's files name them.
    fn name_frames(&self, tables: &mut [(String, Table)], input_cols: &[String]) -> PyResult<()> {
        match &*self.inner {
            AnyFile::Plain(_) => Ok(()),
            AnyFile::Tp(f) => name_frame_columns(
                tables,
                input_cols,
                f.model.num_frames(),
                f.model.base_position_dim(),
            ),
        }
    }
}

/// `Model.forward` of a model of either kind.
fn forward_of<'py, E: Emission + Sync>(
    py: Python<'py>,
    m: &hsmm::Model<E, DurationKind>,
    obs: Option<&Bound<'py, PyAny>>,
    inputs: Option<&Bound<'py, PyAny>>,
    steps: Option<usize>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let obs = obs
        .map(|o| forward::observations(rows(o, "obs", false)?, "obs", m).map_err(value_error))
        .transpose()?;
    let inputs = read_inputs(inputs, "inputs", m)?;
    let k = m.num_states();
    // The rows computed, for the error of a run that vanishes (a run
    // started again with a longer history hands over step 0 again).
    let mut partial: Vec<f64> = Vec::new();
    let mut keep = |t: usize, h: &[f64]| {
        if t == 0 {
            partial.clear();
        }
        partial.extend_from_slice(h);
    };
    let run = py.detach(|| {
        let obs = obs.as_deref();
        forward::compute_each(
            m,
            obs,
            Origin::Array("obs"),
            inputs.as_ref(),
            steps,
            &mut keep,
        )
    });
    let h = match run {
        Ok(h) => h,
        Err(Error::Vanished { step, message }) => {
            let err = VanishedError::new_err(adhsmm::printable(&message));
            let value = err.value(py);
            value.setattr("step", step)?;
            value.setattr("h", array(py, partial, &[step, k])?)?;
            return Err(err);
        }
        Err(e) => return Err(value_error(e)),
    };
    let data: Vec<f64> = h.rows().flatten().copied().collect();
    PyArray1::from_vec(py, data).reshape([h.len(), k])
}

/// The online forward filter: one step of eq. (3) per call.
#[pyclass(module = "adhsmm")]
struct Filter {
    /// Owns its share of the model (`'static`).
    filter: hsmm::Filter<'static, gauss::Gaussian, duration::DurationKind>,
    vanished: bool,
    clamped: bool,
}

#[pymethods]
impl Filter {
    #[new]
    fn new(model: &Model) -> PyResult<Self> {
        let hsmm: Arc<Adhsmm> = Arc::new(model.plain("Filter")?.hsmm().clone());
        Ok(Filter {
            filter: hsmm::Filter::new(hsmm),
            vanished: false,
            clamped: false,
        })
    }

    /// Advances one step: h_t of eq. (3) given the observation zeta_t
    /// (None: every N_{t,i} = 1) and the input u_t (None for a model
    /// without input), shape (K,). When every alpha_t is 0 the last h is
    /// returned and `vanished` is True.
    #[pyo3(signature = (*, observation=None, input=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        observation: Option<&Bound<'py, PyAny>>,
        input: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Vector<'py>> {
        let x = observation.map(|o| vector(o, "observation")).transpose()?;
        let u = input.map(|u| vector(u, "input")).transpose()?;
        let step = self
            .filter
            .step(x.as_deref(), u.as_deref().unwrap_or_default())
            .map_err(value_error)?;
        (self.vanished, self.clamped) = (step.vanished, step.clamped);
        Ok(PyArray1::from_slice(py, step.h))
    }

    /// The last h (the prior before the first step), shape (K,).
    #[getter]
    fn h<'py>(&self, py: Python<'py>) -> Vector<'py> {
        PyArray1::from_slice(py, self.filter.h())
    }

    /// Whether the last step found every alpha_t = 0 (h was kept).
    #[getter]
    fn vanished(&self) -> bool {
        self.vanished
    }

    /// Whether the last step conditioned a duration on the input clamped to
    /// the range learned in training (the model file's `learned_range`).
    #[getter]
    fn clamped(&self) -> bool {
        self.clamped
    }

    /// Number of steps done.
    #[getter]
    fn steps(&self) -> usize {
        self.filter.steps()
    }
}

/// Demonstrations given from Python as the tables `fit` reads: `demos[n]`.
fn demo_tables(demos: &[Bound<'_, PyAny>]) -> PyResult<Vec<(String, Table)>> {
    if demos.is_empty() {
        return Err(value_error("no demonstration given"));
    }
    demos
        .iter()
        .enumerate()
        .map(|(n, d)| {
            let name = format!("demos[{n}]");
            let t = rows(d, &name, false)?;
            Ok((name, t))
        })
        .collect()
}

/// Column indices as the names of [`table`]'s columns.
fn column_names(cols: Option<Vec<Whole>>) -> Vec<String> {
    cols.unwrap_or_default()
        .iter()
        .map(|Whole(c)| c.to_string())
        .collect()
}

/// The log-likelihood of demonstrations (:meth:`Model.score`); `float()`
/// of it is the total.
#[pyclass(module = "adhsmm", frozen)]
struct Score {
    scores: score::Scores,
}

#[pymethods]
impl Score {
    /// The total log-likelihood, `-inf` where the model cannot produce a
    /// demonstration.
    #[getter]
    fn log_likelihood(&self) -> f64 {
        self.scores.log_likelihood
    }

    /// Each demonstration's log-likelihood, shape (n,).
    #[getter]
    fn per_demo<'py>(&self, py: Python<'py>) -> Vector<'py> {
        PyArray1::from_iter(py, self.scores.each.iter().map(|s| s.log_likelihood))
    }

    /// Each demonstration's log-likelihood as a prefix of a task, over the
    /// steps before its forward variable vanished (all, if it did not).
    #[getter]
    fn prefix_log_likelihood<'py>(&self, py: Python<'py>) -> Vector<'py> {
        PyArray1::from_iter(py, self.scores.each.iter().map(|s| s.prefix_log_likelihood))
    }

    /// Each demonstration's observations (rows less `nb_deriv - 1`), int64.
    #[getter]
    fn steps<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_iter(py, self.scores.each.iter().map(|s| s.steps as i64))
    }

    /// Per demonstration, the step where its forward variable vanished
    /// (the steps from it on are not scored), or None.
    #[getter]
    fn vanished_at(&self) -> Vec<Option<usize>> {
        self.scores.each.iter().map(|s| s.vanished_at).collect()
    }

    /// The observations scored, N.
    #[getter]
    fn observations(&self) -> usize {
        self.scores.observations
    }

    /// The model's free parameters p (as `fit` counts them for BIC).
    #[getter]
    fn parameters(&self) -> usize {
        self.scores.parameters
    }

    /// ``-2 ln L + p ln N`` (lower is better).
    #[getter]
    fn bic(&self) -> f64 {
        self.scores.bic()
    }

    /// ``-2 ln L + 2 p`` (lower is better).
    #[getter]
    fn aic(&self) -> f64 {
        self.scores.aic()
    }

    fn __float__(&self) -> f64 {
        self.scores.log_likelihood
    }

    fn __repr__(&self) -> String {
        format!("adhsmm.Score({})", self.scores)
    }
}

/// The decoding of a demonstration (:meth:`Model.decode`).
#[pyclass(module = "adhsmm", frozen)]
struct Decoding {
    decoding: hsmm::Decoding,
}

#[pymethods]
impl Decoding {
    /// The most likely state of every decoded step (explicit-duration
    /// Viterbi), shape (T,), int64.
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_iter(py, self.decoding.states.iter().map(|&s| s as i64))
    }

    /// Its segments, one row each: state, first step, duration; shape (n, 3), int64.
    #[getter]
    fn segments<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let s = &self.decoding.segments;
        let data: Vec<i64> = s
            .iter()
            .flat_map(|g| [g.state, g.start, g.duration].map(|v| v as i64))
            .collect();
        PyArray1::from_vec(py, data).reshape([s.len(), 3])
    }

    /// ``ln P(states, data)`` of that path.
    #[getter]
    fn log_probability(&self) -> f64 {
        self.decoding.log_probability
    }

    /// ``P(s_t = i | data)`` of every decoded step, shape (T, K).
    #[getter]
    fn posteriors<'py>(&self, py: Python<'py>) -> PyResult<Array<'py>> {
        let p = &self.decoding.posteriors;
        let data: Vec<f64> = p.rows().flatten().copied().collect();
        array(py, data, &[p.len(), p.num_states()])
    }

    /// ``ln P(data)`` of the decoded steps.
    #[getter]
    fn log_likelihood(&self) -> f64 {
        self.decoding.log_likelihood
    }

    /// The step where the forward variable vanished (the steps before it
    /// are decoded as a prefix, the others not), or None.
    #[getter]
    fn vanished_at(&self) -> Option<usize> {
        self.decoding.vanished_at
    }

    fn __repr__(&self) -> String {
        format!("adhsmm.Decoding({})", score::summary(&self.decoding))
    }
}

/// Learns a model from demonstrations (`adhsmm fit`): each a 2-D array,
/// rows = time steps; the columns `input_cols` are the input u, all others
/// positions; velocities and accelerations by forward differences (eq. 10-11).
#[pyfunction]
#[pyo3(name = "fit", signature = (demos, states, nb_deriv, dt, input_cols=None, duration_components=Whole(1), topology="left-right", seed=Whole(0), transition_input_cols=None, frames=Whole(0)))]
#[allow(clippy::too_many_arguments)]
fn fit_model(
    py: Python<'_>,
    demos: Vec<Bound<'_, PyAny>>,
    states: &Bound<'_, PyAny>,
    nb_deriv: Whole,
    dt: f64,
    input_cols: Option<Vec<Whole>>,
    duration_components: Whole,
    topology: &str,
    seed: Whole,
    transition_input_cols: Option<Vec<Whole>>,
    frames: Whole,
) -> PyResult<Model> {
    let args = fit::FitArgs {
        states: states_arg(states)?,
        nb_deriv: whole(nb_deriv, "nb_deriv")?,
        dt,
        duration_components: whole(duration_components, "duration_components")?,
        input_cols: column_names(input_cols),
        transition_input: column_names(transition_input_cols),
        topology: topology.parse::<Topology>().map_err(value_error)?,
        seed: whole(seed, "seed")?,
        frames: whole(frames, "frames")?,
        out: PathBuf::new(),
        demos: Vec::new(),
    };
    let mut tables = demo_tables(&demos)?;
    if args.frames > 0 {
        // The input row: the input columns, then the transitions' others.
        let mut inputs = args.input_cols.clone();
        inputs.extend(args.transition_input.iter().cloned());
        inputs.sort();
        inputs.dedup();
        let d = frame_position_dim(tables[0].1.width(), inputs.len(), args.frames)?;
        name_frame_columns(&mut tables, &inputs, args.frames, d)?;
    }
    let mut notes = Vec::new();
    let fitted = py.detach(|| fit::from_tables_noting(&args, &tables, &mut |n| notes.push(n)));
    log_notes(py, notes)?;
    let fitted = fitted.map_err(array_error)?;
    Ok(Model::of(fitted.file()))
}

/// What a fit said, to the logger `adhsmm` of Python's `logging`
/// (warnings at WARNING, the rest, the candidates' table among it, at INFO),
/// where the command prints it on stderr.
fn log_notes(py: Python<'_>, notes: Vec<fit::Note>) -> PyResult<()> {
    if notes.is_empty() {
        return Ok(());
    }
    let logger = py
        .import("logging")?
        .call_method1("getLogger", ("adhsmm",))?;
    for note in notes {
        let level = match note.kind {
            fit::NoteKind::Table | fit::NoteKind::Info => "info",
            fit::NoteKind::Warning => "warning",
        };
        logger.call_method1(level, ("fit: %s", note.text))?;
    }
    Ok(())
}

/// Reads a model file (`adhsmm/1`, validated as the CLI does).
#[pyfunction]
fn load(path: PathBuf) -> PyResult<Model> {
    let m = adhsmm::budget::load_any(&path).map_err(value_error)?;
    Ok(Model::of(m))
}

#[pymodule]
fn _adhsmm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_class::<Filter>()?;
    m.add_class::<Score>()?;
    m.add("VanishedError", m.py().get_type::<VanishedError>())?;
    m.add_class::<Decoding>()?;
    m.add_class::<online::OnlineController>()?;
    m.add_function(wrap_pyfunction!(fit_model, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    Ok(())
}
