//! `adhsmm forward`: the rescaled forward variable `h_t` (eq. 2-3).

use crate::inputs::Inputs;
use crate::output::Csv;
use crate::Error;
use csv_table::{RowsAhead, Table};
use hsmm::{forward_rows, ForwardRows, HsmmError, ObservationRows, StateProbabilities, TableRows};
use model_file::AdhsmmModel as Model;
use std::path::Path;

/// As `adhsmm forward` reads its observations (conventions section 7):
/// `E` columns and at least one row, from a parsed table; `source` names it
/// in errors.
pub fn observations(table: Table, source: &str, model: &Model) -> Result<Vec<Vec<f64>>, Error> {
    check_observations(table.width(), table.rows.len(), source, model)?;
    Ok(table.rows)
}

/// An observation table of `width` columns and `rows` rows fits the model.
fn check_observations(width: usize, rows: usize, source: &str, model: &Model) -> Result<(), Error> {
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
/// inputs read are returned (for their clamping note). The observation file
/// is parsed on a second thread alongside the run
/// ([`Table::read_alongside`]), which reads each row as it is parsed; its
/// errors come first, then those of the inputs, then the run's, as if each
/// file were read whole before the run.
pub fn run_files(
    model: &Model,
    observations: Option<&Path>,
    input: Option<&Path>,
    steps: Option<usize>,
    out: &mut Csv,
) -> Result<Option<Inputs>, Error> {
    let run = |rows: Option<&dyn ObservationRows>, source: &str| -> Result<_, Error> {
        let inputs = input.map(|p| Inputs::read(p, model)).transpose()?;
        let formatted = compute_formatted(model, rows, source, inputs.as_ref(), steps)?;
        Ok((inputs, formatted))
    };
    let (inputs, formatted) = match observations {
        None => run(None, OBSERVATIONS)?,
        Some(path) => {
            let source = path.display().to_string();
            let (_, ran) = Table::read_alongside(path, |rows| {
                check_observations(rows.width(), rows.len(), &source, model)?;
                run(Some(&Ahead(rows)), &source)
            })?;
            ran?
        }
    };
    formatted.write(out)?;
    Ok(inputs)
}

/// How a run's errors name its observations when they are not a file.
const OBSERVATIONS: &str = "observations";

/// The rows of an observation file being parsed, as the run reads them.
struct Ahead<'a, 't>(&'a RowsAhead<'t>);

impl ObservationRows for Ahead<'_, '_> {
    fn len(&self) -> usize {
        self.0.len()
    }

    fn row(&self, t: usize) -> Option<&[f64]> {
        self.0.row(t)
    }
}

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
pub fn filter_memory(model: &Model, u0: &[f64], steps: u64) -> u64 {
    use duration::DurationModel;
    let state = |d: &duration::DurationKind| {
        let dmax = d.condition(u0).map(|c| c.dmax_exact()).unwrap_or(0.0);
        hsmm::filter::state_memory(dmax, steps)
    };
    model.durations().iter().map(state).sum()
}

/// Rows of `h_t` a block handed to the formatting thread of [`run`] holds.
const BLOCK_ROWS: usize = 1024;

/// Text [`run`] formats while the filter runs, at most (and within what
/// the memory budget leaves).
const HELD_TEXT_BYTES: u64 = 64 << 20;

/// Bytes of a formatted `h_t` value and its separator, about (`0.` and up
/// to 17 digits, or an exponent form).
const NUMBER_BYTES: u64 = 22;

/// `h_t` of a run, and the text of its first rows, formatted while it ran
/// ([`compute_formatted`]).
pub struct Formatted {
    h: StateProbabilities,
    text: String,
    formatted: usize,
}

impl Formatted {
    /// Writes rows `h0..h{K-1}`, one per step: the text formatted during
    /// the run, then the rest.
    pub fn write(&self, out: &mut Csv) -> Result<(), Error> {
        let h = &self.h;
        out.header((0..h.num_states()).map(|i| format!("h{i}")))?;
        out.text(&self.text)?;
        out.rows(h.len() - self.formatted, |t, values| {
            values.extend_from_slice(h.row(self.formatted + t))
        })?;
        Ok(())
    }
}

/// [`compute`], a second thread formatting the rows as the filter computes
/// them (up to [`HELD_TEXT_BYTES`] of text, within the memory budget); the
/// rest are formatted by [`Formatted::write`]. The bytes are those of one
/// thread.
pub fn compute_formatted(
    model: &Model,
    observations: Option<&dyn ObservationRows>,
    source: &str,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
) -> Result<Formatted, Error> {
    let k = model.num_states();
    let (t, bytes) = plan(model, observations, inputs, steps)?;
    let held = HELD_TEXT_BYTES.min(csv_table::limits::memory_budget().saturating_sub(bytes));
    // The text's room asked for once (pages are only touched as written),
    // so that it is not copied as it grows.
    let room = (t as u64).saturating_mul(k as u64 * NUMBER_BYTES).min(held);
    let (h, (text, formatted)) = std::thread::scope(|s| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Vec<f64>)>(4);
        let formatter = s.spawn(move || format_blocks(rx, k, held as usize, room as usize));
        let mut block = Vec::with_capacity(BLOCK_ROWS * k);
        let mut first = 0;
        let h = compute_each(model, observations, source, inputs, steps, &mut |t, h| {
            if t == 0 {
                // The first step, or the run started again.
                block.clear();
                first = 0;
            }
            block.extend_from_slice(h);
            if block.len() == BLOCK_ROWS * k {
                let full = std::mem::replace(&mut block, Vec::with_capacity(BLOCK_ROWS * k));
                // A formatter gone (it cannot fail) only loses its head start.
                let _ = tx.send((first, full));
                first = t + 1;
            }
        });
        drop(tx);
        (h, formatter.join().unwrap_or_default())
    });
    Ok(Formatted {
        h: h?,
        text,
        formatted,
    })
}

/// The rows of the blocks `(first step, rows)` received, formatted while
/// they continue the text (a block from step 0 starts it again) and the
/// text is under `held` bytes: the text and the number of its rows.
fn format_blocks(
    rx: std::sync::mpsc::Receiver<(usize, Vec<f64>)>,
    k: usize,
    held: usize,
    room: usize,
) -> (String, usize) {
    let (mut text, mut rows) = (String::with_capacity(room), 0);
    for (first, block) in rx {
        if first == 0 {
            text.clear();
            rows = 0;
        }
        if first != rows || text.len() >= held {
            continue;
        }
        for row in block.chunks_exact(k) {
            csv_table::push_row(&mut text, row);
        }
        rows += block.len() / k;
    }
    (text, rows)
}

/// `h_t` of eq. (3) for every step of the run ([`length`] steps).
pub fn compute(
    model: &Model,
    observations: Option<&[Vec<f64>]>,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
) -> Result<StateProbabilities, Error> {
    let rows = observations.map(TableRows);
    let rows = rows.as_ref().map(|r| r as &dyn ObservationRows);
    compute_each(model, rows, OBSERVATIONS, inputs, steps, &mut |_, _| {})
}

/// The steps of the run and the bytes it needs, checked against the
/// memory budget.
fn plan(
    model: &Model,
    observations: Option<&dyn ObservationRows>,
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
    let bytes = (t as u64).saturating_mul(8 * k) + filter_memory(model, u0, t as u64);
    csv_table::limits::check_budget(&what, bytes)?;
    Ok((t, bytes))
}

/// [`compute`], handing each `h_t` to `each` as it is computed (`source`
/// names the observations in errors: their file, or "observations")
/// ([`hsmm::forward_rows`], within the work budget of
/// [`csv_table::limits::work_budget`]).
pub fn compute_each(
    model: &Model,
    observations: Option<&dyn ObservationRows>,
    source: &str,
    inputs: Option<&Inputs>,
    steps: Option<usize>,
    each: &mut dyn FnMut(usize, &[f64]),
) -> Result<StateProbabilities, Error> {
    let (t, _) = plan(model, observations, inputs, steps)?;
    let hsmm = model.hsmm().clone();
    let budget = csv_table::limits::work_budget();
    let rows = ForwardRows {
        observations,
        inputs: inputs.map(Inputs::rows),
        steps: Some(t),
        max_terms: budget,
    };
    forward_rows(&hsmm, rows, each).map_err(|e| {
        // A vanishing caused by an observation no emission can have said so.
        let unseen = |x: &[f64]| {
            (model.emissions().iter()).all(|g| g.log_pdf_unchecked(x) == f64::NEG_INFINITY)
        };
        match (e, observations) {
            (HsmmError::Vanished { step }, Some(o)) if o.row(step).is_some_and(unseen) => {
                Error::input(format!(
                "{source} line {}: zero density under every state's emission (too far from all)",
                step + 2
            ))
            }
            (e @ HsmmError::WorkBudget { .. }, _) => Error::input(format!(
                "{e}; run fewer steps or raise {} (millions)",
                csv_table::limits::WORK_BUDGET_VAR
            )),
            (e, _) => e.into(),
        }
    })
}
