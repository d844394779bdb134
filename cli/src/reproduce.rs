//! `adhsmm reproduce`: the state sequence without observations, then its
//! trajectory (SPEC sections 4 and 8).

use crate::inputs::Inputs;
use crate::output::Csv;
use crate::{retrieve, CliError};
use hsmm::{reproduction_states, Reproduction};
use model_file::AdhsmmModel as Model;

/// The reproduction's state sequence.
pub fn states(
    model: &Model,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
) -> Result<Reproduction, CliError> {
    let hsmm = model.hsmm().clone();
    Ok(reproduction_states(&hsmm, inputs.map(Inputs::rows), steps)?)
}

/// Rows `state`, then the columns of `retrieve`.
pub fn run(
    model: &Model,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
    scale: f64,
    out: &mut Csv,
) -> Result<(), CliError> {
    let rep = states(model, inputs, steps)?;
    let traj = retrieve::retrieve(model, &rep.states, scale)?;
    retrieve::write(&traj, Some(("state", &rep.states)), out)
}
