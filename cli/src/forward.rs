//! `adhsmm forward`: the rescaled forward variable `h_t` (eq. 2-3).

use crate::inputs::Inputs;
use crate::output::Csv;
use crate::CliError;
use csv_table::Table;
use hsmm::{forward_rows, HsmmError, StateProbabilities};
use model_file::AdhsmmModel as Model;
use std::path::Path;

/// Reads an observation file: `E` columns (conventions section 7).
pub fn read_observations(path: &Path, model: &Model) -> Result<Vec<Vec<f64>>, CliError> {
    observations(Table::read(path)?, &path.display().to_string(), model)
}

/// As [`read_observations`], from a parsed table; `source` names it in errors.
pub fn observations(table: Table, source: &str, model: &Model) -> Result<Vec<Vec<f64>>, CliError> {
    let e = model.emission_dim();
    if table.width() != e {
        return Err(CliError::input(format!(
            "{source}: {} columns, the model's observations have E = {e}",
            table.width()
        )));
    }
    if table.rows.is_empty() {
        return Err(CliError::input(format!("{source}: no data row")));
    }
    Ok(table.rows)
}

/// The number of steps of a run (conventions section 8): the rows of the
/// observations, else of a several-row input, else `steps`. A one-row input
/// is constant and sets no length; a `steps` that disagrees with the rows
/// that set the length is refused rather than silently ignored.
pub fn length(
    observations: Option<&[Vec<f64>]>,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
) -> Result<usize, CliError> {
    let from_rows = match (observations, inputs) {
        (Some(o), _) => Some((o.len(), "observation rows")),
        (None, Some(u)) if !u.is_constant() => Some((u.len(), "input rows")),
        _ => None,
    };
    match (from_rows, steps) {
        (Some((n, what)), Some(s)) if s != n => Err(CliError::input(format!(
            "--steps {s} disagrees with the {n} {what}"
        ))),
        (Some((n, _)), _) => Ok(n),
        (None, Some(0)) => Err(CliError::input("--steps must be at least 1")),
        (None, Some(s)) => Ok(s),
        (None, None) => Err(CliError::input(
            "no observations, no several-row input and no --steps: the number of steps is unknown",
        )),
    }
}

/// Bytes the forward filter keeps over `steps` steps, with the `dmax_i`
/// of `u_0` ([`hsmm::state_memory`]: it follows `min(dmax_i, steps)`).
pub fn filter_memory(model: &Model, u0: &[f64], steps: u64) -> u64 {
    use duration::DurationModel;
    let state = |d: &duration::DurationKind| {
        let dmax = d.condition(u0).map(|c| c.dmax_exact()).unwrap_or(0.0);
        hsmm::state_memory(dmax, steps)
    };
    model.durations().iter().map(state).sum()
}

/// Rows `h0..h{K-1}`, one per step.
pub fn run(
    model: &Model,
    observations: Option<&[Vec<f64>]>,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
    out: &mut Csv,
) -> Result<(), CliError> {
    let h = compute(model, observations, inputs, steps)?;
    out.header((0..model.num_states()).map(|i| format!("h{i}")))?;
    out.rows(h.len(), |t, values| values.extend_from_slice(h.row(t)))?;
    Ok(())
}

/// `h_t` of eq. (3) for every step of the run ([`length`] steps).
pub fn compute(
    model: &Model,
    observations: Option<&[Vec<f64>]>,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
) -> Result<StateProbabilities, CliError> {
    let t = length(observations, inputs, steps)?;
    if let Some(u) = inputs {
        if !u.is_constant() && u.len() != t {
            return Err(CliError::input(format!(
                "{}: {} rows for {t} steps (give one row or one per step)",
                u.source(),
                u.len()
            )));
        }
    }
    let k = model.num_states() as u64;
    let what = format!("{t} steps of the forward variable");
    let u0 = inputs.and_then(|u| u.at(0)).unwrap_or(&[]);
    let bytes = (t as u64).saturating_mul(8 * k) + filter_memory(model, u0, t as u64);
    csv_table::limits::check_budget(&what, bytes)?;
    let hsmm = model.hsmm().clone();
    forward_rows(&hsmm, observations, inputs.map(Inputs::rows), Some(t)).map_err(|e| {
        // A vanishing caused by an observation no emission can have said so.
        let unseen = |x: &[f64]| {
            (model.emissions().iter()).all(|g| g.log_pdf_unchecked(x) == f64::NEG_INFINITY)
        };
        match (e, observations) {
            (HsmmError::Vanished { step }, Some(o)) if unseen(&o[step]) => CliError::input(format!(
                "observations line {}: zero density under every state's emission (too far from all)",
                step + 2
            )),
            (e, _) => e.into(),
        }
    })
}
