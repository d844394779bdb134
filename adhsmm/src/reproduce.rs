//! `adhsmm reproduce`: the state sequence without observations, then its
//! trajectory (conventions sections 4 and 8).

use crate::inputs::Inputs;
use crate::output::Csv;
use crate::{retrieve, Error};
use hsmm::reproduce::{reproduction_states_within, MAX_NATURAL_STEPS};
use hsmm::{End, HsmmError, Reproduction};
use model_file::AdhsmmModel as Model;

/// The reproduction's state sequence.
pub fn states(
    model: &Model,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
) -> Result<Reproduction, Error> {
    let length = steps.or(inputs.filter(|u| !u.is_constant()).map(Inputs::len));
    let n = length.unwrap_or(MAX_NATURAL_STEPS);
    let u0 = inputs.and_then(|u| u.at(0)).unwrap_or(&[]);
    let bytes = crate::retrieve::memory(model, n)
        + crate::forward::filter_memory(model, u0, n as u64)
        + inputs.map_or(0, Inputs::bytes);
    crate::budget::check(&format!("reproducing {n} steps"), bytes)?;
    let budget = crate::budget::work();
    let rep = reproduction_states_within(model.hsmm(), inputs.map(Inputs::rows), steps, budget)
        .map_err(|e| match e {
            HsmmError::WorkBudget { .. } => Error::input(format!(
                "{e}; {}raise {} (millions)",
                if length.is_some() {
                    "run fewer steps or "
                } else {
                    ""
                },
                crate::budget::WORK_VAR
            )),
            e => e.into(),
        })?;
    if rep.end == End::Limit {
        crate::note!(
            "adhsmm reproduce: no natural end within {MAX_NATURAL_STEPS} steps; stopped there"
        );
    }
    Ok(rep)
}

/// Rows `state`, then the columns of `retrieve`.
pub fn run(
    model: &Model,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
    scale: f64,
    out: &mut Csv,
) -> Result<(), Error> {
    let rep = states(model, inputs, steps)?;
    let traj = retrieve::retrieve(model, &rep.states, scale)?;
    retrieve::write(&traj, Some(("state", &rep.states)), out)
}
