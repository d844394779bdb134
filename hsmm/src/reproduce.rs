//! The state sequence of a reproduction (conventions section 8 `reproduce`; the
//! paper's Fig. 3, 6, 7): `s_t = argmax_i h_{t,i}` of the forward variable
//! without observations, driven by the input.
use crate::filter::{Filter, TermBudget};
use crate::forward::Inputs;
use crate::{Emission, Hsmm, HsmmError};
use duration::{DurationDistribution, DurationModel, MAX_DMAX};

/// Longest run that ends at the task's natural end.
pub const MAX_NATURAL_STEPS: usize = 100_000;

/// Why a reproduction has the length it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The step count asked for (or the input's rows) was run; `vanished`
    /// is the step from which the last state was held, if the forward
    /// variable vanished.
    Length { vanished: Option<usize> },
    /// The final state `state` was the most likely one for its median
    /// duration.
    Final { state: usize },
    /// The forward variable vanished at this step (not part of the sequence).
    Vanished { step: usize },
    /// [`MAX_NATURAL_STEPS`] were reached before the natural end.
    Limit,
}

/// A reproduction's state sequence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reproduction {
    /// `s_t`, 0-based.
    pub states: Vec<usize>,
    /// How the run ended.
    pub end: End,
}

/// The state sequence of `adhsmm reproduce` (conventions section 8).
///
/// `s_t = argmax_i h_{t,i}` (ties to the lower index) of eq. (3) without
/// observations, durations conditioned on the input of step t (`inputs`: as
/// [`Inputs::from_table`]; one row = constant). Length:
/// - `steps = Some(N)`: N steps; once the forward variable vanished, the
///   last state is held to the end. A multi-row input shorter than N holds
///   its last row.
/// - else a multi-row input: one step per row, as above.
/// - else the natural end: the run stops once a final state (transition row
///   all 0) has been the most likely state for its median duration
///   ([`DurationDistribution::median_steps`] at the input of that step;
///   lognormal: `max(1, round(exp(mu_hat)))`) consecutive steps, or before the
///   step where the forward variable vanishes, whichever comes first, and
///   after [`MAX_NATURAL_STEPS`] at the most.
///
/// # Errors
/// [`HsmmError::Length`] for `steps = Some(0)` or a natural end asked of a
/// model without a final state; those of [`Inputs::from_table`] and
/// [`Filter::step`].
pub fn reproduction_states<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    inputs: Option<&[Vec<f64>]>,
    steps: Option<usize>,
) -> Result<Reproduction, HsmmError> {
    reproduction_states_within(model, inputs, steps, u64::MAX)
}

/// [`reproduction_states`], stopped with [`HsmmError::WorkBudget`] once the
/// duration terms of eq. (3) summed over the steps run,
/// `sum_t sum_i min(dmax_i, t + 1)`, pass `max_terms` (a run's time follows
/// that sum, so a huge `dmax` cannot run for minutes).
///
/// # Errors
/// Those of [`reproduction_states`], and [`HsmmError::WorkBudget`].
pub fn reproduction_states_within<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    inputs: Option<&[Vec<f64>]>,
    steps: Option<usize>,
    max_terms: u64,
) -> Result<Reproduction, HsmmError> {
    let u = Inputs::from_table(inputs, model.input_dim())?;
    let length = match (steps, u.rows()) {
        (Some(0), _) => return Err(HsmmError::Length("--steps must be at least 1".into())),
        (Some(n), _) | (None, Some(n)) => Some(n),
        (None, None) => {
            if !(0..model.num_states()).any(|i| model.is_final(i)) {
                return Err(HsmmError::Length(
                    "the model has no final state (no transition row all 0), so the task has \
                     no natural end: give a step count"
                        .into(),
                ));
            }
            None
        }
    };
    match run(Filter::new(model), u, length, max_terms) {
        Err(HsmmError::HistoryExceeded { .. }) => {
            let history = length.unwrap_or(MAX_NATURAL_STEPS).min(MAX_DMAX as usize);
            run(Filter::with_history(model, history)?, u, length, max_terms)
        }
        other => other,
    }
}

/// `argmax_i h_i`, ties to the lower index (conventions section 8); 0 for an empty `h`.
pub fn most_likely_state(h: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in h.iter().enumerate() {
        if x > h[best] {
            best = i;
        }
    }
    best
}

/// The task's natural end (conventions section 8), one step at a time: it is
/// reached once a final state (transition row all 0) has been the followed
/// state for its median duration ([`DurationDistribution::median_steps`]
/// at the input of the step) consecutive steps. The one rule that
/// `reproduce` and an online controller share.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NaturalEnd {
    last: Option<usize>,
    run: usize,
}

impl NaturalEnd {
    /// Before the first step.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counts `state` as the state of the step that `filter` has just done;
    /// true when the natural end is reached at this step.
    pub fn reached<E: Emission, D: DurationModel>(
        &mut self,
        filter: &Filter<'_, E, D>,
        state: usize,
    ) -> bool {
        self.run = if self.last == Some(state) {
            self.run + 1
        } else {
            1
        };
        self.last = Some(state);
        filter.model().is_final(state)
            && filter
                .durations()
                .get(state)
                .is_some_and(|d| self.run >= d.median_steps())
    }
}

fn run<E: Emission, D: DurationModel>(
    mut filter: Filter<'_, E, D>,
    u: Inputs<'_>,
    length: Option<usize>,
    max_terms: u64,
) -> Result<Reproduction, HsmmError> {
    let limit = length.unwrap_or(MAX_NATURAL_STEPS);
    let mut budget = TermBudget::new(max_terms);
    let mut states = Vec::new();
    states
        .try_reserve_exact(limit)
        .map_err(|_| HsmmError::Length(format!("{limit} steps do not fit in memory")))?;
    let mut end = NaturalEnd::new();
    for t in 0..limit {
        budget.charge(&filter, t)?;
        let step = filter.step(None, u.at(t))?;
        if step.vanished {
            return match (length, states.last()) {
                (Some(n), Some(&last)) => {
                    states.resize(n, last);
                    Ok(Reproduction {
                        states,
                        end: End::Length { vanished: Some(t) },
                    })
                }
                (None, Some(_)) => Ok(Reproduction {
                    states,
                    end: End::Vanished { step: t },
                }),
                (_, None) => Err(HsmmError::Vanished { step: t }),
            };
        }
        let s = most_likely_state(step.h);
        states.push(s);
        if end.reached(&filter, s) && length.is_none() {
            return Ok(Reproduction {
                states,
                end: End::Final { state: s },
            });
        }
    }
    Ok(Reproduction {
        states,
        end: if length.is_some() {
            End::Length { vanished: None }
        } else {
            End::Limit
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Adhsmm;
    use duration::{DurationKind, Lognormal};
    use gauss::Gaussian;

    #[test]
    fn the_natural_end_needs_the_final_state_for_its_median_in_a_row() {
        let g = Gaussian::from_slices(&[0.0], &[1.0]).unwrap();
        let d = DurationKind::from(Lognormal::new(4f64.ln(), 0.01).unwrap());
        let model = Adhsmm::new(
            vec![1.0, 0.0],
            vec![vec![0.0, 1.0], vec![0.0, 0.0]],
            vec![g.clone(), g],
            vec![d.clone(), d],
        )
        .unwrap();
        let mut filter = Filter::new(&model);
        filter.step(None, &[]).unwrap();
        let mut end = NaturalEnd::new();
        // State 0 is not final; state 1 is, with median 4: interrupted runs
        // start again.
        let seen: Vec<bool> = [0, 1, 1, 1, 0, 1, 1, 1, 1, 1]
            .iter()
            .map(|&s| end.reached(&filter, s))
            .collect();
        let want = [
            false, false, false, false, false, false, false, false, true, true,
        ];
        assert_eq!(seen, want);
    }
}
