//! `adhsmm forward`: the rescaled forward variable `h_t` (eq. 2-3).

use crate::inputs::Inputs;
use crate::output::Csv;
use crate::{Error, Origin};
use csv_table::Table;
use duration::DurationKind;
use hsmm::{forward_rows, ForwardRows, HsmmError, StateProbabilities};
use hsmm::{Emission, Model};
use std::path::Path;

/// As `adhsmm forward` reads its observations (conventions section 7):
/// `E` columns and at least one row, from a parsed table; `source` names it
/// in errors.
pub fn observations<E: Emission>(
    table: Table,
    source: &str,
    model: &Model<E, DurationKind>,
) -> Result<Vec<Vec<f64>>, Error> {
    check_observations(table.width(), table.rows.len(), source, model)?;
    Ok(table.rows)
}

/// An observation table of `width` columns and `rows` rows fits the model.
fn check_observations<E: Emission>(
    width: usize,
    rows: usize,
    source: &str,
    model: &Model<E, DurationKind>,
) -> Result<(), Error> {
    let e = model.emission_dim();
    if width != e {
        return Err(Error::input(format!(
            "{source}: {width} columns, the model's observations have E = {e}"
        )));
    }
    if rows == 0 {
        return Err(Error::input(format!("{source}: no data row")));
    }
    Ok(())
}

/// `adhsmm forward` from its files: `h0..h{K-1}`, one row per step,
/// written to `out` once every file is read and the run succeeded; the
/// inputs read are returned (for their clamping note). The errors of the
/// observation file come first, then those of the inputs, then the run's.
pub fn run_files<E: Emission>(
    model: &Model<E, DurationKind>,
    observations: Option<&Path>,
    input: Option<&Path>,
    steps: Option<usize>,
    out: &mut Csv,
) -> Result<Option<Inputs>, Error> {
    let (obs, source) = match observations {
        None => (None, OBSERVATIONS.to_string()),
        Some(path) => {
            let source = csv_table::path_name(path);
            let table = crate::budget::read_table(path)?;
            (Some(self::observations(table, &source, model)?), source)
        }
    };
    let inputs = input.map(|p| Inputs::read(p, model)).transpose()?;
    let h = compute_each(
        model,
        obs.as_deref(),
        Origin::File(&source),
        inputs.as_ref(),
        steps,
        &mut |_, _| {},
    )?;
    out.header((0..h.num_states()).map(|i| format!("h{i}")))?;
    out.rows(h.len(), |t, values| values.extend_from_slice(h.row(t)))?;
    Ok(inputs)
}

/// How a run's errors name its observations when they are not a file.
const OBSERVATIONS: &str = "observations";

/// The number of steps of a run (conventions section 8): the rows of the
/// observations, else of a several-row input, else `steps`. A one-row input
/// is constant and sets no length; a `steps` that disagrees with the rows
/// that set the length is refused rather than silently ignored.
pub fn length(
    observation_rows: Option<usize>,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
) -> Result<usize, Error> {
    let from_rows = match (observation_rows, inputs) {
        (Some(n), _) => Some((n, "observation rows")),
        (None, Some(u)) if !u.is_constant() => Some((u.len(), "input rows")),
        _ => None,
    };
    match (from_rows, steps) {
        (Some((n, what)), Some(s)) if s != n => Err(Error::input(format!(
            "--steps {s} disagrees with the {n} {what}"
        ))),
        (Some((n, _)), _) => Ok(n),
        (None, Some(0)) => Err(Error::input("--steps must be at least 1")),
        (None, Some(s)) => Ok(s),
        (None, None) => Err(Error::input(
            "no observations, no several-row input and no --steps: the number of steps is unknown",
        )),
    }
}

/// Bytes the forward filter keeps over `steps` steps, with the `dmax_i`
/// of `u_0` ([`hsmm::filter::state_memory`]: it follows `min(dmax_i, steps)`).
pub fn filter_memory<E: Emission>(model: &Model<E, DurationKind>, u0: &[f64], steps: u64) -> u64 {
    use duration::DurationModel;
    let state = |d: &duration::DurationKind| {
        let dmax = d.condition(u0).map(|c| c.dmax_exact()).unwrap_or(0.0);
        hsmm::filter::state_memory(dmax, steps)
    };
    model.durations().iter().map(state).sum()
}

/// `h_t` of eq. (3) for every step of the run ([`length`] steps).
pub fn compute<E: Emission>(
    model: &Model<E, DurationKind>,
    observations: Option<&[Vec<f64>]>,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
) -> Result<StateProbabilities, Error> {
    compute_each(
        model,
        observations,
        Origin::File(OBSERVATIONS),
        inputs,
        steps,
        &mut |_, _| {},
    )
}

/// The steps of the run and the bytes it needs (its output, the filter,
/// and the tables it reads), checked against the memory budget.
fn plan<E: Emission>(
    model: &Model<E, DurationKind>,
    observations: Option<&[Vec<f64>]>,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
) -> Result<(usize, u64), Error> {
    let t = length(observations.map(|o| o.len()), inputs, steps)?;
    if let Some(u) = inputs {
        if !u.is_constant() && u.len() != t {
            return Err(Error::input(format!(
                "{}: {} rows for {t} steps (give one row or one per step)",
                u.source(),
                u.len()
            )));
        }
    }
    let k = model.num_states() as u64;
    let what = format!("{t} steps of the forward variable");
    let u0 = inputs.and_then(|u| u.at(0)).unwrap_or(&[]);
    let bytes = (t as u64).saturating_mul(8 * k)
        + filter_memory(model, u0, t as u64)
        + observations.map_or(0, |o| {
            csv_table::limits::table_bytes(o.len() as u64, o.first().map_or(0, Vec::len))
        })
        + inputs.map_or(0, Inputs::bytes);
    crate::budget::check(&what, bytes)?;
    Ok((t, bytes))
}

/// [`compute`], handing each `h_t` to `each` as it is computed (`source`
/// names the observations' rows in errors: their file, an array, or
/// "observations")
/// ([`hsmm::forward_rows`], within the work budget of
/// [`crate::budget::work`]).
pub fn compute_each<E: Emission>(
    model: &Model<E, DurationKind>,
    observations: Option<&[Vec<f64>]>,
    source: Origin<'_>,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
    each: &mut dyn FnMut(usize, &[f64]),
) -> Result<StateProbabilities, Error> {
    let (t, _) = plan(model, observations, inputs, steps)?;
    let budget = crate::budget::work();
    let rows = ForwardRows {
        observations,
        inputs: inputs.map(Inputs::rows),
        steps: Some(t),
        max_terms: budget,
    };
    forward_rows(model.hsmm(), rows, each).map_err(|e| {
        // A vanishing caused by an observation no emission can have said so.
        let unseen = |x: &Vec<f64>| {
            (model.emissions().iter()).all(|g| g.log_likelihood(x) == f64::NEG_INFINITY)
        };
        match (e, observations) {
            (HsmmError::Vanished { step }, Some(o)) if o.get(step).is_some_and(unseen) => {
                Error::Vanished {
                    step,
                    message: format!(
                        "{}: zero density under every state's emission (too far from all)",
                        source.row(step)
                    ),
                }
            }
            // With observations, dmax alone need not be the cause.
            (HsmmError::Vanished { step }, Some(_)) => Error::Vanished {
                step,
                message: format!(
                    "step {step}: forward variable vanished: every state outlasted its dmax or \
                     gives {} zero density",
                    source.row(step)
                ),
            },
            (e @ HsmmError::Vanished { step }, None) => Error::Vanished {
                step,
                message: e.to_string(),
            },
            (e @ HsmmError::WorkBudget { .. }, _) => Error::input(format!(
                "{e}; run fewer steps or raise {} (millions)",
                crate::budget::WORK_VAR
            )),
            (e, _) => e.into(),
        }
    })
}
