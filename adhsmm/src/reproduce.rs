//! `adhsmm reproduce`: the state sequence without observations, then its
//! trajectory (conventions sections 4 and 8).

use crate::frames::Frames;
use crate::inputs::Inputs;
use crate::output::Csv;
use crate::{retrieve, Error};
use hsmm::reproduce::{reproduction_states_within, MAX_NATURAL_STEPS};
use hsmm::{End, HsmmError, Reproduction};
use model_file::{AdhsmmModel as Model, TpModel};
use trajectory::Trajectory;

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

/// Rows `state`, then the columns of `retrieve`; the trajectory starts and
/// ends where `ends` says, if it does ([`retrieve::Ends`]).
pub fn run(
    model: &Model,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
    scale: f64,
    ends: &retrieve::Ends,
    out: &mut Csv,
) -> Result<(), Error> {
    let rep = states(model, inputs, steps)?;
    let traj = retrieve::retrieve_between(model, &rep.states, scale, ends)?;
    retrieve::write(&traj, Some(("state", &rep.states)), out)
}

/// The reproduction of a task-parameterised model under `frames`: its
/// states and trajectory. Fixed frames (one row) reproduce the plain model
/// of the situation as [`run`] does; frames of one row per step set the
/// length, as a several-row input does (`steps` and such an input must
/// agree with them), and each step is retrieved with its state's Gaussian
/// given that step's frames ([`crate::frames::retrieve`]).
pub fn with_frames(
    model: &TpModel,
    frames: &Frames,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
    scale: f64,
) -> Result<(Vec<usize>, Trajectory), Error> {
    let plain = frames.first_model(model)?;
    if frames.is_fixed() {
        let rep = states(&plain, inputs, steps)?;
        let traj = retrieve::retrieve(&plain, &rep.states, scale)?;
        return Ok((rep.states, traj));
    }
    let t = frames.len();
    if let Some(s) = steps.filter(|&s| s != t) {
        return Err(Error::input(format!(
            "--steps {s} disagrees with the {t} rows of frames in {} (give one row of frames, or \
             one per step)",
            frames.source()
        )));
    }
    if let Some(u) = inputs.filter(|u| !u.is_constant() && u.len() != t) {
        return Err(Error::input(format!(
            "{}: {} rows, but {} has {t} rows of frames (give one row or one per step of each)",
            u.source(),
            u.len(),
            frames.source()
        )));
    }
    let rep = states(&plain, inputs, Some(t))?;
    let traj = crate::frames::retrieve(model, &rep.states, frames, scale)?;
    Ok((rep.states, traj))
}

/// [`with_frames`], written as [`run`] writes its rows.
pub fn run_frames(
    model: &TpModel,
    frames: &Frames,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
    scale: f64,
    out: &mut Csv,
) -> Result<(), Error> {
    let (states, traj) = with_frames(model, frames, inputs, steps, scale)?;
    retrieve::write(&traj, Some(("state", &states)), out)
}
