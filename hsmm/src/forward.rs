//! The batch API of the forward variable, eq. (2)-(3): [`forward`] and
//! [`forward_rows`], the online [`Filter`] run T times (the recursion itself
//! is `crate::recursion`).
use crate::error::check_row;
use crate::filter::{Filter, TermBudget};
use crate::{Emission, Hsmm, HsmmError};
use duration::{DurationModel, MAX_DMAX};

/// The inputs `u_t` of a run (conventions section 7): none (a model whose durations
/// are all lognormal reads none), one row for every step, or one row per
/// step, the last row held for the steps past the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Inputs<'a> {
    /// No input (`&[]` at every step).
    None,
    /// The same input at every step.
    Constant(&'a [f64]),
    /// Row `t` at step `t`; the last row after the end.
    Rows(&'a [Vec<f64>]),
}

impl<'a> Inputs<'a> {
    /// The inputs of an input table: `None` without one, one row = constant.
    ///
    /// # Errors
    /// [`HsmmError::Length`] when a model reading an input (`input_dim > 0`)
    /// gets none or an empty table; [`HsmmError::Dimension`] for a row of
    /// other than `input_dim` values; [`HsmmError::NonFinite`].
    pub fn from_table(rows: Option<&'a [Vec<f64>]>, input_dim: usize) -> Result<Self, HsmmError> {
        let rows = match rows {
            None if input_dim > 0 => {
                return Err(HsmmError::Length(format!(
                    "the duration models read an input of {input_dim} values, but none was given"
                )))
            }
            None => return Ok(Inputs::None),
            Some(r) => r,
        };
        if rows.is_empty() {
            return Err(HsmmError::Length("the input table has no row".into()));
        }
        if input_dim > 0 {
            for (t, r) in rows.iter().enumerate() {
                check_row(r, input_dim, || format!("input row {t}"))?;
            }
        }
        Ok(match rows {
            [one] => Inputs::Constant(one),
            _ => Inputs::Rows(rows),
        })
    }

    /// The input of step `t`.
    pub fn at(&self, t: usize) -> &'a [f64] {
        match *self {
            Inputs::None => &[],
            Inputs::Constant(u) => u,
            Inputs::Rows(r) => r.get(t).or(r.last()).map_or(&[], |v| v.as_slice()),
        }
    }

    /// Number of rows when there are several (they set a run's length).
    pub fn rows(&self) -> Option<usize> {
        match self {
            Inputs::Rows(r) => Some(r.len()),
            _ => None,
        }
    }
}

/// `h_t` for steps `0..T`: T rows of K values, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct StateProbabilities {
    num_states: usize,
    data: Vec<f64>,
}

impl StateProbabilities {
    /// From T rows of `num_states` values, row-major.
    pub(crate) fn from_rows(num_states: usize, data: Vec<f64>) -> Self {
        StateProbabilities { num_states, data }
    }

    /// Number of steps T.
    pub fn len(&self) -> usize {
        self.data.len() / self.num_states
    }

    /// Whether there is no step.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Number of states K.
    pub fn num_states(&self) -> usize {
        self.num_states
    }

    /// `h_t` (K values); panics past the end, like slice indexing.
    pub fn row(&self, t: usize) -> &[f64] {
        &self.data[t * self.num_states..(t + 1) * self.num_states]
    }

    /// The rows in order.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.data.chunks_exact(self.num_states)
    }
}

/// `h_t = alpha_t / sum_k alpha_{t,k}` of eq. (2)-(3) for `t = 0..steps`,
/// observations `zeta_t = observations[t]` or, without observations, every
/// `N_{s,i} = 1` (conventions section 3); durations at step t conditioned on
/// `inputs.at(t)`. Exactly the online [`Filter`] run `steps` times (the same
/// bits); the history is enlarged to `min(steps, MAX_DMAX)` when a `dmax`
/// outgrows the default, so the result is always exact.
///
/// # Errors
/// [`HsmmError::Vanished`] naming the first step where every `alpha_t` is 0;
/// [`HsmmError::Length`] when `observations` has fewer than `steps` rows; the
/// errors of [`Filter::step`].
pub fn forward<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    observations: Option<&[Vec<f64>]>,
    inputs: Inputs<'_>,
    steps: usize,
) -> Result<StateProbabilities, HsmmError> {
    forward_from(model, observations, inputs, steps, u64::MAX, &mut |_, _| {})
}

fn forward_from<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    observations: Option<&[Vec<f64>]>,
    inputs: Inputs<'_>,
    steps: usize,
    max_terms: u64,
    each: &mut dyn FnMut(usize, &[f64]),
) -> Result<StateProbabilities, HsmmError> {
    if let Some(obs) = observations {
        if obs.len() < steps {
            return Err(HsmmError::Length(format!(
                "{steps} steps asked but only {} observation rows",
                obs.len()
            )));
        }
    }
    let run = |filter, each: &mut dyn FnMut(usize, &[f64])| {
        run(filter, observations, inputs, steps, max_terms, each)
    };
    match run(Filter::new(model), each) {
        Err(HsmmError::HistoryExceeded { .. }) => {
            let history = steps.min(MAX_DMAX as usize);
            run(Filter::with_history(model, history)?, each)
        }
        other => other,
    }
}

fn run<E: Emission, D: DurationModel>(
    mut filter: Filter<'_, E, D>,
    observations: Option<&[Vec<f64>]>,
    inputs: Inputs<'_>,
    steps: usize,
    max_terms: u64,
    each: &mut dyn FnMut(usize, &[f64]),
) -> Result<StateProbabilities, HsmmError> {
    let k = filter.num_states();
    let mut budget = TermBudget::new(max_terms);
    let mut data = Vec::new();
    data.try_reserve_exact(steps.saturating_mul(k))
        .map_err(|_| HsmmError::Length(format!("{steps} steps do not fit in memory")))?;
    for t in 0..steps {
        let obs = observations.map(|o| o[t].as_slice());
        budget.charge(&filter, t)?;
        let step = filter.step(obs, inputs.at(t))?;
        if step.vanished {
            return Err(HsmmError::Vanished { step: t });
        }
        data.extend_from_slice(step.h);
        each(t, step.h);
    }
    Ok(StateProbabilities {
        num_states: k,
        data,
    })
}

/// What [`forward_rows`] runs on: the rows of an observation table, an
/// input table and a step count, any of them optional, and a work budget.
#[derive(Debug, Clone, Copy)]
pub struct ForwardRows<'a> {
    /// `zeta_t`, one row per step (`None`: every `N_{s,i} = 1`).
    pub observations: Option<&'a [Vec<f64>]>,
    /// `u_t`: one row (constant) or one per step.
    pub inputs: Option<&'a [Vec<f64>]>,
    /// T, where neither table sets it.
    pub steps: Option<usize>,
    /// Most duration terms of eq. (3) summed over the run, `sum_t sum_i
    /// min(dmax_i, t + 1)`, as [`crate::reproduce::reproduction_states_within`] counts
    /// them (a huge `dmax` cannot run for hours); `u64::MAX`: no budget.
    pub max_terms: u64,
}

impl Default for ForwardRows<'_> {
    /// No table, no step count, no budget.
    fn default() -> Self {
        ForwardRows {
            observations: None,
            inputs: None,
            steps: None,
            max_terms: u64::MAX,
        }
    }
}

/// `adhsmm forward` (conventions section 8): `h_t` for every step of
/// `rows`, each handed to `each(t, h_t)` as soon as it is computed (to
/// write or stream the rows while the run goes on; when the history must be
/// enlarged midway, the run starts again from step 0 and `each` sees `t =
/// 0` again: what it kept of the abandoned run is to be dropped; on an
/// error, the rows handed over are not a result).
///
/// T = rows of `observations`, else rows of a multi-row `inputs`, else
/// `steps`, else 1 (a one-row input alone). A given `steps` must agree with
/// the rows that set T, and a multi-row input must have one row per
/// observation: conflicting lengths are refused, never truncated or padded.
/// A one-row input is constant; a model whose durations are all lognormal
/// reads no input (a given one only sets T).
///
/// # Errors
/// [`HsmmError::Length`] when T is not determined or the tables disagree;
/// [`HsmmError::Dimension`] for rows of the wrong width; [`HsmmError::WorkBudget`] past `max_terms`; those of [`forward`].
pub fn forward_rows<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    rows: ForwardRows<'_>,
    each: &mut dyn FnMut(usize, &[f64]),
) -> Result<StateProbabilities, HsmmError> {
    let ForwardRows {
        observations,
        inputs,
        steps,
        max_terms,
    } = rows;
    let u = Inputs::from_table(inputs, model.input_dim())?;
    let input_rows = inputs.map(|r| r.len()).filter(|&r| r > 1);
    let (t, what) = match (observations, input_rows) {
        (Some(obs), Some(r)) if r != obs.len() => {
            return Err(HsmmError::Length(format!(
                "{r} input rows for {} observation rows (give one row or one per observation)",
                obs.len()
            )))
        }
        (Some(obs), _) => (obs.len(), "observation rows"),
        (None, Some(r)) => (r, "input rows"),
        (None, None) => match (steps, inputs) {
            (Some(n), _) => (n, "steps"),
            (None, Some(_)) => (1, "input rows"),
            (None, None) => {
                return Err(HsmmError::Length(
                    "no observations, inputs or step count: the length is unknown".into(),
                ))
            }
        },
    };
    if let Some(n) = steps.filter(|&n| n != t) {
        return Err(HsmmError::Length(format!(
            "--steps {n} disagrees with the {t} {what}"
        )));
    }
    if t == 0 {
        return Err(HsmmError::Length("no step to run".into()));
    }
    forward_from(model, observations, u, t, max_terms, each)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_hold_the_last_row() {
        let rows = vec![vec![1.0], vec![2.0]];
        let u = Inputs::from_table(Some(&rows), 1).unwrap();
        assert_eq!(
            (u.at(0), u.at(1), u.at(9), u.rows()),
            (&[1.0][..], &[2.0][..], &[2.0][..], Some(2))
        );
        let one = Inputs::from_table(Some(&rows[..1]), 1).unwrap();
        assert_eq!((one.at(5), one.rows()), (&[1.0][..], None));
        assert!(Inputs::from_table(None, 1).is_err());
        assert!(Inputs::from_table(Some(&[]), 0).is_err());
        assert!(Inputs::from_table(Some(&[vec![1.0, 2.0]]), 1).is_err());
        assert_eq!(Inputs::from_table(None, 0).unwrap().at(3), &[] as &[f64]);
    }
}
