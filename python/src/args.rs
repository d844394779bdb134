//! The arguments the CLI reads from its files, read from Python instead:
//! the inputs u, a state sequence, task frames and demonstrations.

use crate::arrays::{finite, float_array, rows, table, wrong_ndim, Whole};
use crate::error::value_error;
use adhsmm::frames::Frames;
use adhsmm::{states, Inputs, Origin};
use csv_table::Table;
use duration::DurationKind;
use hsmm::Emission;
use model_file::TpModel;
use pyo3::prelude::*;

fn input_rows(inputs: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<Table>> {
    inputs.map(|u| rows(u, name, true)).transpose()
}

pub(crate) fn read_inputs<E: Emission>(
    inputs: Option<&Bound<'_, PyAny>>,
    name: &str,
    model: &hsmm::Model<E, DurationKind>,
) -> PyResult<Option<Inputs>> {
    input_rows(inputs, name)?
        .map(|t| Inputs::from_table(t, name, model).map_err(value_error))
        .transpose()
}

pub(crate) fn read_states(states: &Bound<'_, PyAny>, k: usize) -> PyResult<Vec<usize>> {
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
pub(crate) fn read_frames(frames: &Bound<'_, PyAny>, model: &TpModel) -> PyResult<Frames> {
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
pub(crate) fn name_frame_columns(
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

/// Demonstrations given from Python as the tables `fit` reads: `demos[n]`.
pub(crate) fn demo_tables(demos: &[Bound<'_, PyAny>]) -> PyResult<Vec<(String, Table)>> {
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
pub(crate) fn column_names(cols: Option<Vec<Whole>>) -> Vec<String> {
    cols.unwrap_or_default()
        .iter()
        .map(|Whole(c)| c.to_string())
        .collect()
}
