//! `adhsmm.Score` and `adhsmm.Decoding`: what `Model.score` and
//! `Model.decode` give, read as arrays and numbers.

use crate::arrays::{array, Array, Vector};
use adhsmm::score;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

/// The log-likelihood of demonstrations (:meth:`Model.score`); `float()`
/// of it is the total.
#[pyclass(module = "adhsmm", frozen)]
pub(crate) struct Score {
    pub(crate) scores: score::Scores,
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
pub(crate) struct Decoding {
    pub(crate) decoding: hsmm::Decoding,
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
