//! `adhsmm.OnlineController`: the paper's online controller (section 3.3,
//! 4.2), one control period per call, for a user's own robot loop.

use crate::{value_error, vector, whole, Model, Vector, Whole};
use model_file::AdhsmmModel;
use numpy::PyArray1;
use online::{OnlineController as Controller, OnlineOptions, SafeStop};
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
    finished: bool,
    clamped: bool,
    /// The step's command was a safe stop (why) or was clipped.
    safe_stop: Option<&'static str>,
    command_clipped: bool,
}

/// Every control period: one step of the forward filter (eq. 3, durations
/// conditioned on the input), a look-ahead predictor (the filter run ahead
/// without observations, the input held), a receding-horizon retrieval
/// (eq. 19-20) over `past` + `ahead` steps, and the infinite-horizon LQR
/// command (eq. 21-22) on the double integrator.
#[pyclass(module = "adhsmm")]
pub struct OnlineController {
    /// Owns its share of the model (`'static`).
    ctrl: Controller<'static, gauss::Gaussian, duration::DurationKind>,
    last: Last,
}

#[pymethods]
impl OnlineController {
    #[new]
    #[pyo3(signature = (model, r, past=Whole(10), ahead=Whole(50), scale=1.0, feedforward=false, max_command=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &Model,
        r: f64,
        past: Whole,
        ahead: Whole,
        scale: f64,
        feedforward: bool,
        max_command: Option<f64>,
    ) -> PyResult<Self> {
        let (past, ahead) = (whole(past, "past")?, whole(ahead, "ahead")?);
        let mut options = OnlineOptions::new(r)
            .and_then(|o| o.with_window(past, ahead))
            .and_then(|o| o.with_scale(scale))
            .map_err(value_error)?
            .with_feedforward(feedforward);
        let m: &AdhsmmModel = &model.inner.model;
        // The model's bound unless one is given (`OnlineController::from_model`
        // does the same; this controller shares the model through an `Arc`).
        let (nb_deriv, dt) = (m.nb_deriv().get(), m.dt());
        let max = max_command.unwrap_or_else(|| online::command_bound(m.emissions(), nb_deriv, dt));
        options = options.with_max_command(max).map_err(value_error)?;
        let retriever =
            Retriever::new(m.emissions(), m.nb_deriv().get(), m.dt()).map_err(value_error)?;
        // The controller owns its share of the model (`'static`).
        let ctrl =
            Controller::new(Arc::new(m.hsmm().clone()), retriever, options).map_err(value_error)?;
        Ok(OnlineController {
            ctrl,
            last: Last::default(),
        })
    }

    /// One control period: the measured plant state xi_t = [x, dx] (2D,),
    /// the observation zeta_t (E,) or None (every N = 1) and the input u_t
    /// (None without input) give the command nu_t (D,), an acceleration:
    /// nu_t = K_t ([x_hat_t, dx_hat_t] - xi_t) (eq. 21-22).
    #[pyo3(signature = (plant_state, observation=None, input=None))]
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
            .ctrl
            .step(x.as_deref(), u.as_deref().unwrap_or_default(), &xi)
            .map_err(value_error)?;
        self.last = Last {
            state: Some(s.state),
            h: s.h.to_vec(),
            reference: s.reference.to_vec(),
            vanished: s.vanished,
            finished: s.finished,
            clamped: s.clamped,
            safe_stop: s.faults.safe_stop.map(|why| match why {
                SafeStop::PlantState => "plant_state",
                SafeStop::NoInput => "no_input",
                SafeStop::Command => "command",
            }),
            command_clipped: s.faults.command_clipped,
        };
        Ok(PyArray1::from_slice(py, s.command))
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

    /// Whether the task's natural end was reached at the last step (a final
    /// state most likely for its median duration).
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

    /// Why the last command was a safe stop (`-dx / dt`, the plant at rest
    /// one period later): "command" (the LQR command overflowed), or None.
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
        self.ctrl.steps()
    }
}
