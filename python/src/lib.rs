//! `adhsmm._adhsmm`: the Python bindings of the ADHSMM toolkit (Rozo et al.
//! 2016). A thin layer: every function converts numpy arrays to the rows
//! the `adhsmm` command reads from its CSV files and calls the same
//! function of the `adhsmm` crate the command calls, so the numbers are the same
//! bits and the errors (raised as `ValueError`) the same one-line messages.
//! Long computations run without the GIL.
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.

mod args;
mod arrays;
mod error;
mod filter;
mod fit;
mod model;
mod online;
mod results;

// The items `online` names by their `crate::` paths, and the classes the
// module registers.
use args::read_frames;
use arrays::{array, float_array, raw_vector, vector, whole, wrong_ndim, Array, Vector, Whole};
use error::{value_error, VanishedError};
use filter::Filter;
use model::Model;
use pyo3::prelude::*;
use results::{Decoding, Score};

#[pymodule]
fn _adhsmm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_class::<Filter>()?;
    m.add_class::<Score>()?;
    m.add("VanishedError", m.py().get_type::<VanishedError>())?;
    m.add_class::<Decoding>()?;
    m.add_class::<online::OnlineController>()?;
    m.add_function(wrap_pyfunction!(fit::fit_model, m)?)?;
    m.add_function(wrap_pyfunction!(model::load, m)?)?;
    Ok(())
}
