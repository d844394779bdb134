//! `adhsmm.Model`: a model file's ADHSMM, plain or task-parameterised, its
//! parameters and the computations of the CLI on it; and `adhsmm.load`.

use crate::args::{
    column_names, demo_tables, name_frame_columns, read_frames, read_inputs, read_states,
};
use crate::arrays::{
    array, float_array, frozen, numpy_text, rows, table, trajectory_arrays, vector, whole,
    wrong_ndim, Array, Vector, Whole,
};
use crate::error::{array_error, reading_error, value_error, VanishedError};
use crate::results::{Decoding, Score};
use adhsmm::{durations, forward, gains, reproduce, retrieve, score, Error, Inputs, Origin};
use csv_table::Table;
use duration::DurationKind;
use hsmm::Emission;
use model_file::{AdhsmmFile, AdhsmmModel, AnyFile};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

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
pub(crate) struct Model {
    pub(crate) inner: Arc<AnyFile>,
}

impl Model {
    /// A model of the file `file`.
    pub(crate) fn of(file: impl Into<AnyFile>) -> Self {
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
    pub(crate) fn frames_error(&self, what: &str) -> PyErr {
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
    /// row (fixed), or one per step (they set the length). `start` and
    /// `end` (positions, beyond the conventions) make a plain model's
    /// trajectory start and end there.
    #[pyo3(signature = (inputs=None, steps=None, scale=1.0, frames=None, *, start=None, end=None))]
    #[allow(clippy::too_many_arguments)]
    fn reproduce<'py>(
        &self,
        py: Python<'py>,
        inputs: Option<&Bound<'py, PyAny>>,
        steps: Option<Whole>,
        scale: f64,
        frames: Option<&Bound<'py, PyAny>>,
        start: Option<&Bound<'py, PyAny>>,
        end: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<i64>>, Array<'py>, Array<'py>)> {
        let steps = steps.map(|s| whole(s, "steps")).transpose()?;
        let ends = retrieve::Ends {
            start: start.map(|x| vector(x, "start")).transpose()?,
            end: end.map(|x| vector(x, "end")).transpose()?,
        };
        let (states, traj) = match (&*self.inner, frames) {
            (AnyFile::Plain(f), None) => {
                let m = &f.model;
                let inputs = read_inputs(inputs, "inputs", m)?;
                py.detach(|| -> Result<_, Error> {
                    let rep = reproduce::states(m, inputs.as_ref(), steps)?;
                    let traj = retrieve::retrieve_between(m, &rep.states, scale, &ends)?;
                    Ok((rep.states, traj))
                })
            }
            (AnyFile::Tp(_), Some(_)) if ends != retrieve::Ends::default() => {
                return Err(value_error(retrieve::ends_need_a_plain_model(
                    "start and end",
                )))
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

/// Reads a model file (`adhsmm/1`, validated as the CLI does).
#[pyfunction]
pub(crate) fn load(path: PathBuf) -> PyResult<Model> {
    let m = adhsmm::budget::load_any(&path).map_err(value_error)?;
    Ok(Model::of(m))
}
