//! `adhsmm.Filter`: the online forward filter of a plain model, one step of
//! eq. (3) per call.

use crate::arrays::{vector, Vector};
use crate::error::value_error;
use crate::model::Model;
use hsmm::Adhsmm;
use numpy::PyArray1;
use pyo3::prelude::*;
use std::sync::Arc;

/// The online forward filter: one step of eq. (3) per call.
#[pyclass(module = "adhsmm")]
pub(crate) struct Filter {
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
