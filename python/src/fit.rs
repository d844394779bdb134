//! `adhsmm.fit`: learning a model from demonstrations given as arrays, as
//! `adhsmm fit` learns it from CSV files, its notes to Python's `logging`.

use crate::args::{column_names, demo_tables, name_frame_columns};
use crate::arrays::{whole, Whole};
use crate::error::{array_error, value_error};
use crate::model::Model;
use adhsmm::fit;
use hsmm::Topology;
use pyo3::prelude::*;
use std::path::PathBuf;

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

/// Learns a model from demonstrations (`adhsmm fit`): each a 2-D array,
/// rows = time steps; the columns `input_cols` are the input u, all others
/// positions; velocities and accelerations by forward differences (eq. 10-11).
#[pyfunction]
#[pyo3(name = "fit", signature = (demos, states, nb_deriv, dt, input_cols=None, duration_components=Whole(1), topology="left-right", seed=Whole(0), transition_input_cols=None, frames=Whole(0), duration_var_max=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn fit_model(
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
    duration_var_max: Option<f64>,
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
        duration_var_max,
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
