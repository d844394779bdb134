//! `adhsmm.OnlineController`: the online controller of the `online` crate
//! (ours, for the handover of 4.2), one control period per call, for a user's own robot loop.

use crate::{
    float_array, raw_vector, value_error, vector, whole, wrong_ndim, Array, Model, Vector, Whole,
};
use duration::DurationKind;
use gauss::{Frame, Gaussian};
use model_file::{AnyFile, TpModel};
use numpy::PyArray1;
use online::{
    InputUse, OnlineController as Controller, OnlineError, OnlineOptions, OnlineStep, SafeStop,
    Sample, TpController,
};
use pyo3::prelude::*;
use std::sync::Arc;
use trajectory::Retriever;

/// What the last step gave.
#[derive(Default)]
struct Last {
    state: Option<usize>,
    h: Vec<f64>,
    reference: Vec<f64>,
    vanished: bool,
    ended: bool,
    finished: bool,
    clamped: bool,
    /// The step's command was a safe stop (why) or was clipped.
    safe_stop: Option<&'static str>,
    command_clipped: bool,
    /// What `step_sensed` did with its samples.
    observation_skipped: bool,
    input_use: Option<&'static str>,
}

impl Last {
    fn of(s: &OnlineStep<'_>) -> Self {
        Last {
            state: Some(s.state),
            h: s.h.to_vec(),
            reference: s.reference.to_vec(),
            vanished: s.vanished,
            ended: s.ended,
            finished: s.finished,
            clamped: s.clamped,
            safe_stop: s.faults.safe_stop.map(|why| match why {
                SafeStop::PlantState => "plant_state",
                SafeStop::NoInput => "no_input",
                SafeStop::Command => "command",
            }),
            command_clipped: s.faults.command_clipped,
            observation_skipped: s.faults.observation_skipped,
            input_use: Some(match s.faults.input {
                InputUse::Fresh => "fresh",
                InputUse::Held { .. } => "held",
                InputUse::Fallback => "fallback",
                InputUse::None => "none",
            }),
        }
    }
}

/// `(A, B)` from Python as a linear system.
fn plant_system(plant: &Bound<'_, PyAny>) -> PyResult<lqr::LinearSystem> {
    let (a, b): (Bound<'_, PyAny>, Bound<'_, PyAny>) = plant
        .extract()
        .map_err(|_| value_error("plant: expected a pair (A, B) of 2-D arrays"))?;
    let matrix = |obj: &Bound<'_, PyAny>, name: &str| -> PyResult<nalgebra::DMatrix<f64>> {
        let (data, shape) = float_array(obj, name, false)?;
        match *shape.as_slice() {
            [r, c] => Ok(nalgebra::DMatrix::from_row_slice(r, c, &data)),
            _ => Err(wrong_ndim(name, shape.len(), "2-D")),
        }
    };
    lqr::LinearSystem::new(matrix(&a, "plant A")?, matrix(&b, "plant B")?)
        .map_err(|e| value_error(format!("plant: {e}")))
}

/// The controller of a plain model, or of a task-parameterised one with
/// the frames of its situation; each owns its share of the model
/// (`'static`).
enum Inner {
    Plain(Box<Controller<'static, Gaussian, DurationKind>>),
    Tp(Box<TpController<'static, DurationKind>>),
}

/// `$body` on the plain controller underneath either kind, as `$c`.
macro_rules! underneath {
    ($inner:expr, $c:ident => $body:expr) => {
        match $inner {
            Inner::Plain($c) => $body,
            Inner::Tp(tp) => {
                let $c = tp.controller();
                $body
            }
        }
    };
}

impl Inner {
    fn step(
        &mut self,
        x: Option<&[f64]>,
        u: &[f64],
        xi: &[f64],
    ) -> Result<OnlineStep<'_>, OnlineError> {
        match self {
            Inner::Plain(c) => c.step(x, u, xi),
            Inner::Tp(c) => c.step(x, u, xi),
        }
    }

    fn step_sensed(
        &mut self,
        x: Option<Sample<'_>>,
        u: Sample<'_>,
        xi: &[f64],
    ) -> Result<OnlineStep<'_>, OnlineError> {
        match self {
            Inner::Plain(c) => c.step_sensed(x, u, xi),
            Inner::Tp(c) => c.step_sensed(x, u, xi),
        }
    }
}

/// One row of frames for `model` (`P (D + D^2)` values, each frame's origin
/// then its matrix row by row).
fn frames_row(frames: &Bound<'_, PyAny>, model: &TpModel) -> PyResult<Vec<Frame>> {
    let frames = crate::read_frames(frames, model)?;
    match (frames.is_fixed(), frames.row(0)) {
        (true, Some(row)) => Ok(row.to_vec()),
        _ => Err(value_error(format!(
            "frames: {} rows; the controller takes the frames of one step (one row), set_frames \
             the next ones",
            frames.len()
        ))),
    }
}

/// Every control period: one step of the forward filter (eq. 3, durations
/// conditioned on the input), a look-ahead predictor (the filter run ahead
/// without observations, the input held), a receding-horizon retrieval
/// (eq. 19-20) over `past` + `ahead` steps, and the infinite-horizon LQR
/// command (eq. 21-22) on the double integrator. A task-parameterised
/// model takes the frames of its situation (`frames=`, one row) and new
/// ones at any step (`set_frames`).
#[pyclass(module = "adhsmm")]
pub struct OnlineController {
    inner: Inner,
    /// The model's file (a TP model reads its new frames by it).
    file: Arc<AnyFile>,
    last: Last,
}

#[pymethods]
impl OnlineController {
    #[new]
    #[pyo3(signature = (
        model, r, past=Whole(10), ahead=Whole(50), scale=1.0, feedforward=false,
        max_command=None, *, plant=None, input_range=None, fallback_input=None,
        input_hold=Whole(25), frames=None, start=None, end=None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &Model,
        r: f64,
        past: Whole,
        ahead: Whole,
        scale: f64,
        feedforward: bool,
        max_command: Option<f64>,
        plant: Option<&Bound<'_, PyAny>>,
        input_range: Option<(Bound<'_, PyAny>, Bound<'_, PyAny>)>,
        fallback_input: Option<&Bound<'_, PyAny>>,
        input_hold: Whole,
        frames: Option<&Bound<'_, PyAny>>,
        start: Option<&Bound<'_, PyAny>>,
        end: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let start = start.map(|x| vector(x, "start")).transpose()?;
        let end = end.map(|x| vector(x, "end")).transpose()?;
        let (past, ahead) = (whole(past, "past")?, whole(ahead, "ahead")?);
        let mut options = OnlineOptions::new(r)
            .and_then(|o| o.with_window(past, ahead))
            .and_then(|o| o.with_scale(scale))
            .map_err(value_error)?
            .with_feedforward(feedforward)
            .with_input_hold(whole(input_hold, "input_hold")?);
        let plant = plant.map(plant_system).transpose()?;
        // The model's bound on the double integrator's accelerations unless
        // one is given (`OnlineController::from_model` and `TpController` do
        // the same; this controller shares the model through an `Arc`);
        // another plant's commands are in its own units: no default bound
        // but f64's.
        let max = match (max_command, &plant) {
            (Some(max), _) => Some(max),
            (None, None) => None,
            (None, Some(_)) => Some(f64::MAX),
        };
        if let Some(max) = max {
            options = options.with_max_command(max).map_err(value_error)?;
        }
        let mut inner = match (&*model.inner, frames) {
            (AnyFile::Plain(f), None) => {
                let m = &f.model;
                let (nb_deriv, dt) = (m.nb_deriv().get(), m.dt());
                if max.is_none() {
                    let bound = online::command_bound(m.emissions(), nb_deriv, dt);
                    options = options.with_max_command(bound).map_err(value_error)?;
                }
                let retriever = Retriever::new(m.emissions(), nb_deriv, dt).map_err(value_error)?;
                let ctrl = Controller::new(Arc::new(m.hsmm().clone()), retriever, options)
                    .and_then(|c| c.with_ends(start.as_deref(), end.as_deref()))
                    .map_err(value_error)?;
                Inner::Plain(Box::new(ctrl))
            }
            (AnyFile::Tp(_), Some(_)) if start.is_some() || end.is_some() => {
                return Err(value_error(adhsmm::retrieve::ends_need_a_plain_model(
                    "start and end",
                )))
            }
            (AnyFile::Tp(f), Some(frames)) => {
                let m = &f.model;
                let frames = frames_row(frames, m)?;
                let shared = Arc::new(m.hsmm().clone());
                let ctrl = TpController::new(shared, m.nb_deriv(), m.dt(), &frames, options)
                    .map_err(value_error)?;
                Inner::Tp(Box::new(ctrl))
            }
            (AnyFile::Plain(_), Some(_)) => return Err(model.frames_error("OnlineController")),
            (AnyFile::Tp(_), None) => return Err(model.frames_error("OnlineController")),
        };
        if let Some(plant) = plant {
            let plant_error = |e: OnlineError| value_error(format!("plant: {e}"));
            inner = match inner {
                Inner::Plain(c) => {
                    Inner::Plain(Box::new(c.with_plant(plant).map_err(plant_error)?))
                }
                Inner::Tp(c) => Inner::Tp(Box::new(c.with_plant(plant).map_err(plant_error)?)),
            };
        }
        if let Some((low, high)) = input_range {
            let (low, high) = (
                vector(&low, "input_range low")?,
                vector(&high, "input_range high")?,
            );
            match &mut inner {
                Inner::Plain(c) => c.set_input_range(&low, &high),
                Inner::Tp(c) => c.set_input_range(&low, &high),
            }
            .map_err(value_error)?;
        }
        if let Some(f) = fallback_input {
            let f = vector(f, "fallback_input")?;
            match &mut inner {
                Inner::Plain(c) => c.set_fallback_input(&f),
                Inner::Tp(c) => c.set_fallback_input(&f),
            }
            .map_err(value_error)?;
        }
        Ok(OnlineController {
            inner,
            file: Arc::clone(&model.inner),
            last: Last::default(),
        })
    }

    /// New frames of a task-parameterised model's situation (one row of P
    /// (D + D^2) values, as `frames=`): the next step re-plans from their
    /// product Gaussians (a goal already held moves with them). Refused
    /// frames leave the controller unchanged.
    fn set_frames(&mut self, frames: &Bound<'_, PyAny>) -> PyResult<()> {
        let (Inner::Tp(ctrl), AnyFile::Tp(f)) = (&mut self.inner, &*self.file) else {
            return Err(value_error(
                "set_frames: the model is not task-parameterised (its emissions have no frames)",
            ));
        };
        let frames = frames_row(frames, &f.model)?;
        ctrl.set_frames(&frames).map_err(value_error)
    }

    /// One control period: the measured plant state xi_t ([x, dx], 2D
    /// values, on the double integrator; the plant's n otherwise), the
    /// observation zeta_t (E,) or None (every N = 1) and the input u_t
    /// (None without input) give the command nu_t: on the double
    /// integrator an acceleration (D,), nu_t = K_t ([x_hat_t, dx_hat_t] -
    /// xi_t) (eq. 21-22).
    #[pyo3(signature = (plant_state, *, observation=None, input=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        plant_state: &Bound<'py, PyAny>,
        observation: Option<&Bound<'py, PyAny>>,
        input: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Vector<'py>> {
        let xi = vector(plant_state, "plant_state")?;
        let x = observation.map(|o| vector(o, "observation")).transpose()?;
        let u = input.map(|u| vector(u, "input")).transpose()?;
        let s = self
            .inner
            .step(x.as_deref(), u.as_deref().unwrap_or_default(), &xi)
            .map_err(value_error)?;
        self.last = Last::of(&s);
        Ok(PyArray1::from_slice(py, s.command))
    }

    /// One control period with faulty sensors (the fault policy of
    /// docs/sensor-faults.md): `observation` None is a dropped frame (with
    /// `observed=False`, the controller runs without observations, which is
    /// no fault), `input` None a missing input; `*_stale` marks a reading
    /// known to repeat an earlier one; the samples and the plant state may
    /// hold NaN. The command is always finite and within the limit;
    /// `observation_skipped`, `input_use` and `safe_stop` say what was done.
    #[pyo3(signature = (
        plant_state, *, observation=None, input=None, observation_stale=false,
        input_stale=false, observed=true
    ))]
    #[allow(clippy::too_many_arguments)]
    fn step_sensed<'py>(
        &mut self,
        py: Python<'py>,
        plant_state: &Bound<'py, PyAny>,
        observation: Option<&Bound<'py, PyAny>>,
        input: Option<&Bound<'py, PyAny>>,
        observation_stale: bool,
        input_stale: bool,
        observed: bool,
    ) -> PyResult<Vector<'py>> {
        let xi = raw_vector(plant_state, "plant_state")?;
        if !observed && observation.is_some() {
            return Err(value_error(
                "observation: given with observed=False (the controller runs without observations)",
            ));
        }
        let x = observation
            .map(|o| raw_vector(o, "observation"))
            .transpose()?;
        let u = input.map(|u| raw_vector(u, "input")).transpose()?;
        fn sample(v: Option<&[f64]>, stale: bool) -> Sample<'_> {
            match (v, stale) {
                (None, _) => Sample::Missing,
                (Some(v), false) => Sample::Fresh(v),
                (Some(v), true) => Sample::Stale(v),
            }
        }
        let obs = observed.then(|| sample(x.as_deref(), observation_stale));
        // A model without input reads none: an absent input is no fault.
        let input_dim = underneath!(&self.inner, c => c.filter().model().input_dim());
        let input = match (u.as_deref(), input_dim) {
            (None, 0) => Sample::Fresh(&[]),
            (u, _) => sample(u, input_stale),
        };
        let s = self
            .inner
            .step_sensed(obs, input, &xi)
            .map_err(value_error)?;
        self.last = Last::of(&s);
        Ok(PyArray1::from_slice(py, s.command))
    }

    /// The position covariance Sigma^x_t of the last step's reference, shape
    /// (D, D) (eq. 20, scaled): Q_t of eq. (22) is its inverse. Empty
    /// (shape (0, 0)) before the first step.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Array<'py>> {
        match underneath!(&self.inner, c => c.covariance().map(<[f64]>::to_vec)) {
            Some(c) => {
                let d = (c.len() as f64).sqrt() as usize;
                crate::array(py, c, &[d, d])
            }
            None => crate::array(py, Vec::new(), &[0, 0]),
        }
    }

    /// The LQR gain K_t of the last step (eq. 22), shape (m, n): the
    /// command was K_t (target_t - xi_t).
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> PyResult<Array<'py>> {
        let (g, m) = underneath!(&self.inner, c => (c.gain().to_vec(), c.command_dim()));
        let n = g.len() / m.max(1);
        crate::array(py, g, &[m, n])
    }

    /// Whether the last `step_sensed` stepped the filter without its
    /// observation (missing, stale, not finite, or an outlier no state can have).
    #[getter]
    fn observation_skipped(&self) -> bool {
        self.last.observation_skipped
    }

    /// Which input conditioned the durations at the last step: "fresh",
    /// "held" (the last valid one, within the hold), "fallback" (past it),
    /// or "none" (no valid input yet and no fallback: a safe stop); None
    /// before the first step.
    #[getter]
    fn input_use(&self) -> Option<&'static str> {
        self.last.input_use
    }

    /// The state followed at the last step (None before the first): in a
    /// left-right model s_t = max(s_{t-1}, argmax_i h_t,i), else the argmax.
    #[getter]
    fn state(&self) -> Option<usize> {
        self.last.state
    }

    /// h_t of the last step (eq. 3), shape (K,); empty before the first.
    #[getter]
    fn h<'py>(&self, py: Python<'py>) -> Vector<'py> {
        PyArray1::from_slice(py, &self.last.h)
    }

    /// The reference zeta_hat_t = [x, dx, ddx] of the last step (E,), from
    /// the re-planned window (eq. 19); empty before the first.
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> Vector<'py> {
        PyArray1::from_slice(py, &self.last.reference)
    }

    /// Whether every alpha_t was 0 at the last step (the state is held).
    #[getter]
    fn vanished(&self) -> bool {
        self.last.vanished
    }

    /// Whether the task's natural end has been reached (a final state most
    /// likely for its median duration): from then on the controller holds
    /// the goal, the end of the plan over the states so far, at rest.
    #[getter]
    fn ended(&self) -> bool {
        self.last.ended
    }

    /// Whether the task is done: ended, and the plant settled at the goal
    /// (its position within one standard deviation of it, and on the double
    /// integrator its velocity within one a second). Stepping on holds the goal.
    #[getter]
    fn finished(&self) -> bool {
        self.last.finished
    }

    /// Whether the last step conditioned a duration on the input clamped to
    /// the range learned in training (the model file's `learned_range`).
    #[getter]
    fn clamped(&self) -> bool {
        self.last.clamped
    }

    /// Why the last command was a safe stop (on the double integrator
    /// `-dx / dt`, at rest one period later; on another plant the zero
    /// command): "command" (the LQR command overflowed), "plant_state" (it
    /// held NaN), "no_input" (no valid input yet), or None.
    #[getter]
    fn safe_stop(&self) -> Option<&'static str> {
        self.last.safe_stop
    }

    /// Whether an entry of the last command was clipped to `max_command`
    /// (every command is finite; without `max_command`, within the model's
    /// bound, `online::command_bound`).
    #[getter]
    fn command_clipped(&self) -> bool {
        self.last.command_clipped
    }

    /// Number of steps done.
    #[getter]
    fn steps(&self) -> usize {
        underneath!(&self.inner, c => c.steps())
    }

    /// The task frames in use (one row of P (D + D^2) values, as
    /// `frames=`), None for a plain model.
    #[getter]
    fn frames<'py>(&self, py: Python<'py>) -> Option<Vector<'py>> {
        let Inner::Tp(ctrl) = &self.inner else {
            return None;
        };
        let mut row = Vec::new();
        for f in ctrl.frames() {
            row.extend(f.b().iter());
            row.extend(f.a().transpose().iter());
        }
        Some(PyArray1::from_vec(py, row))
    }
}
