//! New data under a model: its log-likelihood ([`score`], the normaliser
//! of the forward variable, eq. 3), its most likely segmentation
//! (explicit-duration Viterbi) and its state posteriors (forward-backward)
//! ([`decode`]); from positions alone through [`Recording`] and the
//! differences `fit` takes ([`Recording::checked_observations`]).
//!
//! Both read the model as the forward variable does (conventions sections
//! 2-3): the weight of a segment of state `i` lasting `d` steps and ending
//! at `t` is `N^D_{d,i}` conditioned on `u_t`, so `score` is the
//! log-likelihood the semi-Markov EM climbs when the data are the
//! demonstrations it was fitted to.
use crate::explicit_duration::{forward_backward_segments, viterbi, SegmentModel};
use crate::filter::{Filter, TermBudget};
use crate::forward::{Inputs, StateProbabilities};
use crate::learn::Recording;
use crate::semi_markov_em::{segment_terms, terms, Sequence};
use crate::{Emission, Hsmm, HsmmError, Model};
use duration::{DurationDistribution, DurationModel, MAX_DMAX};

/// Where a scored or decoded sequence may stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Ending {
    /// The sequence is a whole task: its last segment is a final state
    /// (transition row all 0) when the model has one, any state otherwise.
    /// A left-right model's demonstrations end so, and `fit` scores them so.
    #[default]
    Complete,
    /// The sequence may stop in any state (a task under way, a window of a
    /// longer recording): `ln P(zeta_0..zeta_{T-1}, a segment ends at T-1)`.
    Prefix,
}

/// The log-likelihood of a sequence ([`score`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// `ln P(zeta_0..zeta_{T-1})` as [`Ending`] says; `-inf` where the
    /// model cannot produce the sequence (it vanished, or a complete
    /// sequence does not end in a final state).
    pub log_likelihood: f64,
    /// The steps scored, T.
    pub steps: usize,
    /// The first step where every `alpha_t` is 0 (conventions section 3):
    /// the sequence outlasts every state's `dmax` there, or has zero
    /// density under every state it could be in. The steps from it on are
    /// not scored.
    pub vanished_at: Option<usize>,
    /// `ln P(zeta_0..zeta_{n-1}, a segment ends at n-1)` for the `n` steps
    /// before the vanishing (all `T` without one): the log-likelihood of
    /// what could be scored, as a prefix.
    pub prefix_log_likelihood: f64,
    /// The duration terms of eq. (3) summed, `sum_t sum_i min(dmax_i, t +
    /// 1)`: the run's work, as `max_terms` counts it.
    pub duration_terms: u64,
}

/// One segment of a decoding: `state` occupies steps `start..start + duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// The state, 0-based.
    pub state: usize,
    /// Its first step.
    pub start: usize,
    /// Its number of steps (>= 1, at most the state's `dmax` at its last step).
    pub duration: usize,
}

/// The decoding of a sequence ([`decode`]). When the forward variable
/// vanished, the steps before it are decoded as a prefix ([`Ending::Prefix`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Decoding {
    /// The most likely state sequence (explicit-duration Viterbi), one per
    /// decoded step.
    pub states: Vec<usize>,
    /// Its segments, in time order: they cover the decoded steps once.
    pub segments: Vec<Segment>,
    /// `ln P(states, zeta)` of that path.
    pub log_probability: f64,
    /// `P(s_t = i | zeta)` for every decoded step (forward-backward).
    pub posteriors: StateProbabilities,
    /// `ln P(zeta)` of the decoded steps (the [`Score`] of the whole
    /// sequence when nothing vanished).
    pub log_likelihood: f64,
    /// As [`Score::vanished_at`]: the steps from it on are not decoded.
    pub vanished_at: Option<usize>,
}

/// Bytes [`decode`] holds per step and state (the forward and backward
/// quantities, the Viterbi tables, the log-emissions and the posteriors:
/// about 15 `f64`), besides the conditioned durations (one per step and
/// state) and at most 16 MiB of tabulated duration weights.
pub const DECODE_BYTES_PER_CELL: u64 = 128;

/// Bytes [`decode`] needs for `steps` steps of `states` states whose
/// conditioned durations take `distribution_bytes` each.
pub fn decode_memory(steps: u64, states: u64, distribution_bytes: u64) -> u64 {
    steps
        .saturating_mul(states)
        .saturating_mul(DECODE_BYTES_PER_CELL + distribution_bytes)
        .saturating_add(16 << 20)
}

/// The log-likelihood of `observations` (`zeta_t`, T rows of E) with the
/// inputs `inputs` (durations at step t conditioned on `inputs.at(t)`):
/// `ln sum_i alpha_{T-1,i}` of eq. (3), over the final states for a
/// [`Ending::Complete`] sequence. Computed online by the [`Filter`] (O(T K
/// dmax) work, no T x K memory), at most `max_terms` duration terms
/// (`u64::MAX`: no budget). A sequence whose forward variable vanishes is
/// scored up to there ([`Score::vanished_at`]), not refused.
///
/// ```
/// use duration::{DurationKind, Lognormal};
/// use gauss::Gaussian;
/// use hsmm::score::{score, Ending};
/// use hsmm::{Adhsmm, Inputs};
/// let d = || DurationKind::from(Lognormal::new(1.0, 0.1).unwrap());
/// let g = |m: f64| Gaussian::from_slices(&[m], &[0.1]).unwrap();
/// let model = Adhsmm::new(
///     vec![1.0, 0.0],
///     vec![vec![0.0, 1.0], vec![0.0, 0.0]],
///     vec![g(0.0), g(1.0)],
///     vec![d(), d()],
/// )?;
/// let obs: Vec<Vec<f64>> = [0.0, 0.1, 0.0, 0.9, 1.0, 1.1].iter().map(|&x| vec![x]).collect();
/// let s = score(&model, &obs, Inputs::None, Ending::Complete, u64::MAX)?;
/// assert!(s.log_likelihood.is_finite() && s.vanished_at.is_none());
/// // Backwards, the task cannot be: state 1 before state 0.
/// let rev: Vec<Vec<f64>> = obs.iter().rev().cloned().collect();
/// let r = score(&model, &rev, Inputs::None, Ending::Complete, u64::MAX)?;
/// assert!(r.log_likelihood < s.log_likelihood - 10.0);
/// # Ok::<(), hsmm::HsmmError>(())
/// ```
///
/// # Errors
/// [`HsmmError::Length`] for no observation; [`HsmmError::WorkBudget`]
/// past `max_terms`; those of [`Filter::step`] (a row of the wrong width,
/// a value that is not finite, naming the step).
pub fn score<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    observations: &[Vec<f64>],
    inputs: Inputs<'_>,
    ending: Ending,
    max_terms: u64,
) -> Result<Score, HsmmError> {
    if observations.is_empty() {
        return Err(HsmmError::Length("no observation to score".into()));
    }
    let run = |filter| score_with(filter, observations, inputs, ending, max_terms);
    match run(Filter::new(model)) {
        Err(HsmmError::HistoryExceeded { .. }) => {
            let history = observations.len().min(MAX_DMAX as usize);
            run(Filter::with_history(model, history)?)
        }
        other => other,
    }
}

fn score_with<E: Emission, D: DurationModel>(
    mut filter: Filter<'_, E, D>,
    observations: &[Vec<f64>],
    inputs: Inputs<'_>,
    ending: Ending,
    max_terms: u64,
) -> Result<Score, HsmmError> {
    let mut budget = TermBudget::new(max_terms);
    let (mut vanished_at, mut prefix) = (None, f64::NEG_INFINITY);
    for (t, z) in observations.iter().enumerate() {
        budget.charge(&filter, t)?;
        if filter.step(Some(z), inputs.at(t))?.vanished {
            vanished_at = Some(t);
            break;
        }
        prefix = filter.log_normaliser();
    }
    let log_likelihood = match (vanished_at, ending) {
        (Some(_), _) => f64::NEG_INFINITY,
        (None, Ending::Prefix) => prefix,
        (None, Ending::Complete) => prefix + final_mass(filter.model(), filter.h()).ln(),
    };
    Ok(Score {
        log_likelihood,
        steps: observations.len(),
        vanished_at,
        prefix_log_likelihood: prefix,
        duration_terms: budget.used(),
    })
}

/// The share of `h` in the states a complete sequence may end in.
fn final_mass<E: Emission, D: DurationModel>(model: &Hsmm<E, D>, h: &[f64]) -> f64 {
    let k = model.num_states();
    if (0..k).any(|i| model.is_final(i)) {
        (0..k).filter(|&i| model.is_final(i)).map(|i| h[i]).sum()
    } else {
        1.0
    }
}

/// The most likely segmentation of `observations` (explicit-duration
/// Viterbi: states, segments and their log-probability) and the posterior
/// of every state at every step (forward-backward), ending as `ending`
/// says. A sequence whose forward variable vanishes is decoded up to there
/// as a prefix ([`Decoding::vanished_at`]). Work: the [`score`] pass and
/// three passes over the O(T K dmax) segments, all within `max_terms`;
/// memory [`decode_memory`].
///
/// # Errors
/// [`HsmmError::Infeasible`] for a complete sequence that cannot end in a
/// final state (decode it as an [`Ending::Prefix`]); those of [`score`].
pub fn decode<E: Emission, D: DurationModel<Distribution: Clone + PartialEq>>(
    model: &Hsmm<E, D>,
    observations: &[Vec<f64>],
    inputs: Inputs<'_>,
    ending: Ending,
    max_terms: u64,
) -> Result<Decoding, HsmmError> {
    let score = score(model, observations, inputs, ending, max_terms)?;
    let used = score.duration_terms;
    let k = model.num_states();
    let (n, ending) = match score.vanished_at {
        Some(v) => (v, Ending::Prefix),
        None => (observations.len(), ending),
    };
    if n == 0 {
        return Ok(Decoding {
            states: Vec::new(),
            segments: Vec::new(),
            log_probability: f64::NEG_INFINITY,
            posteriors: StateProbabilities::from_rows(k, Vec::new()),
            log_likelihood: f64::NEG_INFINITY,
            vanished_at: score.vanished_at,
        });
    }
    if score.vanished_at.is_none() && score.log_likelihood == f64::NEG_INFINITY {
        let steps = if n == 1 { "step" } else { "steps" };
        return Err(HsmmError::Infeasible(format!(
            "the {n} {steps} cannot end in a final state"
        )));
    }
    // One input row per step: the given rows where they cover the steps,
    // else each step's input written out (a constant, or a held last row).
    let built: Vec<Vec<f64>>;
    let rows = match inputs {
        Inputs::Rows(r) if r.len() >= n => &r[..n],
        _ => {
            built = (0..n).map(|t| inputs.at(t).to_vec()).collect();
            &built[..]
        }
    };
    let seq = Sequence {
        obs: &observations[..n],
        inputs: rows,
    };
    let terms = terms(model, &seq)?;
    let durations = &terms.durations;
    let passes = segment_terms(durations, k).saturating_mul(3);
    if used.saturating_add(passes) > max_terms {
        let dmax = durations.iter().map(|d| d.dmax_exact()).fold(0.0, f64::max);
        return Err(HsmmError::WorkBudget {
            step: n - 1,
            max_terms,
            dmax,
        });
    }
    let log_prior: Vec<f64> = model.prior().iter().map(|p| p.ln()).collect();
    let log_transition: Vec<Vec<f64>> = (model.transition().iter())
        .map(|r| r.iter().map(|a| a.ln()).collect())
        .collect();
    let any_final = (0..k).any(|i| model.is_final(i));
    let log_end: Vec<f64> = (0..k)
        .map(|i| match ending {
            Ending::Complete if any_final && !model.is_final(i) => f64::NEG_INFINITY,
            _ => 0.0,
        })
        .collect();
    let parts = SegmentModel {
        log_prior: &log_prior,
        log_transition: &log_transition,
        log_end: &log_end,
    };
    let data = terms.data();
    let posterior = forward_backward_segments(&parts, &data, f64::INFINITY, |_, _, _, _| {})?;
    let path = viterbi(&parts, &data)?;
    Ok(Decoding {
        states: path.states,
        segments: (path.segments.into_iter())
            .map(|(state, start, duration)| Segment {
                state,
                start,
                duration,
            })
            .collect(),
        log_probability: path.log_probability,
        posteriors: StateProbabilities::from_rows(k, posterior.state_posteriors()),
        log_likelihood: posterior.log_likelihood,
        vanished_at: score.vanished_at,
    })
}

/// A recording as a model reads it ([`recording_rows`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingRows {
    /// `zeta_t = [x_t, dx_t, ddx_t]`, T rows of E.
    pub observations: Vec<Vec<f64>>,
    /// `u_t`, one row per observation (empty rows without input).
    pub inputs: Vec<Vec<f64>>,
}

/// A recording's observations under `model` (the differences `fit` takes,
/// [`Recording::checked_observations`]: `nb_deriv - 1` fewer than its
/// rows) and its inputs, one per observation.
///
/// # Errors
/// [`HsmmError::Dimension`] for a recording of other position or input
/// dimensions than the model's; [`HsmmError::Data`] for one shorter than
/// `nb_deriv` rows or a derivative too large to score.
pub fn recording_rows<E: Emission, D: DurationModel>(
    model: &Model<E, D>,
    recording: &Recording,
) -> Result<RecordingRows, HsmmError> {
    let (d, m) = (model.position_dim(), model.input_dim());
    if recording.position_dim() != d {
        return Err(HsmmError::Dimension {
            what: "recording positions".into(),
            expected: d,
            found: recording.position_dim(),
        });
    }
    if recording.input_dim() != m {
        return Err(HsmmError::Dimension {
            what: "recording inputs".into(),
            expected: m,
            found: recording.input_dim(),
        });
    }
    let nb = model.nb_deriv();
    if recording.len() < nb.get() {
        return Err(HsmmError::Data(format!(
            "{} rows, fewer than nb_deriv = {}",
            recording.len(),
            nb.get()
        )));
    }
    let observations = recording.checked_observations(nb, model.dt())?;
    let inputs = recording.inputs[..observations.len()].to_vec();
    Ok(RecordingRows {
        observations,
        inputs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::Kernel;
    use crate::Adhsmm;
    use duration::{DurationKind, Lognormal};
    use gauss::Gaussian;
    use proptest::prelude::*;

    /// `k` states, left-right or a full cycle without self-transitions,
    /// 1-D emissions at 0, 1, 2, ..., lognormal durations.
    fn model(k: usize, left_right: bool, mu: &[f64], var: f64) -> Adhsmm {
        let (prior, transition) = if left_right {
            let mut p = vec![0.0; k];
            p[0] = 1.0;
            let t = (0..k)
                .map(|j| (0..k).map(|i| f64::from(u8::from(i == j + 1))).collect())
                .collect();
            (p, t)
        } else {
            let off = if k > 1 { 1.0 / (k - 1) as f64 } else { 1.0 };
            let t = (0..k)
                .map(|j| {
                    (0..k)
                        .map(|i| if i == j && k > 1 { 0.0 } else { off })
                        .collect()
                })
                .collect();
            (vec![1.0 / k as f64; k], t)
        };
        let em = (0..k)
            .map(|i| Gaussian::from_slices(&[i as f64], &[0.3]).unwrap())
            .collect();
        let d = (0..k)
            .map(|i| DurationKind::from(Lognormal::new(mu[i % mu.len()], var).unwrap()))
            .collect();
        Adhsmm::new(prior, transition, em, d).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// The filter's normaliser (both kernels) is the likelihood of the
        /// explicit-duration forward-backward, itself checked against every
        /// segmentation (`explicit_duration`); decoding agrees with it.
        #[test]
        fn score_is_the_forward_backward_likelihood(
            len in 1usize..40,
            k in 1usize..5,
            left_right in any::<bool>(),
            seed in 0u64..1000,
        ) {
            let mut r = gauss::Rng::new(seed);
            let mu: Vec<f64> = (0..k).map(|_| r.uniform_in(0.5, 2.0)).collect();
            let m = model(k, left_right, &mu, 0.2);
            let obs: Vec<Vec<f64>> = (0..len)
                .map(|t| vec![(t * k / len) as f64 + 0.4 * r.normal()])
                .collect();
            for ending in [Ending::Complete, Ending::Prefix] {
                let s = score(&m, &obs, Inputs::None, ending, u64::MAX).unwrap();
                let d = decode(&m, &obs, Inputs::None, ending, u64::MAX);
                if s.log_likelihood == f64::NEG_INFINITY {
                    prop_assert!(s.vanished_at.is_some() || d.is_err());
                    continue;
                }
                let d = d.unwrap();
                let tol = 1e-9 * s.log_likelihood.abs().max(1.0);
                prop_assert!((s.log_likelihood - d.log_likelihood).abs() < tol,
                    "{} {}", s.log_likelihood, d.log_likelihood);
                prop_assert!(d.log_probability <= d.log_likelihood + tol);
                prop_assert_eq!(d.states.len(), len);
                prop_assert!(d.posteriors.rows().all(|row| (row.iter().sum::<f64>() - 1.0).abs() < 1e-9));
                let log = Filter::new(&m).with_kernel(Kernel::Log);
                let l = score_with(log, &obs, Inputs::None, ending, u64::MAX).unwrap();
                prop_assert!((l.log_likelihood - s.log_likelihood).abs() < tol);
            }
        }
    }

    #[test]
    fn a_vanishing_sequence_is_scored_and_decoded_up_to_there() {
        // Each state lasts about e^1 steps, dmax 4: 12 steps outlast both.
        let m = model(2, true, &[1.0], 0.05);
        let obs: Vec<Vec<f64>> = (0..12).map(|t| vec![f64::from(t >= 3)]).collect();
        let s = score(&m, &obs, Inputs::None, Ending::Complete, u64::MAX).unwrap();
        let v = s.vanished_at.expect("the sequence outlasts both states");
        assert!(v > 2 && v < 12, "{v}");
        assert_eq!(s.log_likelihood, f64::NEG_INFINITY);
        let prefix = score(&m, &obs[..v], Inputs::None, Ending::Prefix, u64::MAX).unwrap();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12 * a.abs();
        assert!(close(prefix.log_likelihood, s.prefix_log_likelihood));
        assert!(prefix.log_likelihood.is_finite());
        let d = decode(&m, &obs, Inputs::None, Ending::Complete, u64::MAX).unwrap();
        assert_eq!((d.vanished_at, d.states.len()), (Some(v), v));
        assert!(close(d.log_likelihood, prefix.log_likelihood));
        assert_eq!(d.states[0], 0);
        let covered: usize = d.segments.iter().map(|s| s.duration).sum();
        assert_eq!(covered, v);
    }

    #[test]
    fn a_complete_sequence_must_reach_a_final_state() {
        // Three left-right states cannot all be visited in two steps.
        let m = model(3, true, &[1.5], 0.1);
        let obs = [vec![0.0], vec![10.0]];
        let s = score(&m, &obs, Inputs::None, Ending::Complete, u64::MAX).unwrap();
        assert_eq!((s.log_likelihood, s.vanished_at), (f64::NEG_INFINITY, None));
        assert!(s.prefix_log_likelihood.is_finite());
        let e = decode(&m, &obs, Inputs::None, Ending::Complete, u64::MAX).unwrap_err();
        assert!(e.to_string().contains("cannot end in a final state"), "{e}");
        let d = decode(&m, &obs, Inputs::None, Ending::Prefix, u64::MAX).unwrap();
        assert_eq!(d.states, [0, 1]);
        assert_eq!(
            d.segments,
            [
                Segment {
                    state: 0,
                    start: 0,
                    duration: 1
                },
                Segment {
                    state: 1,
                    start: 1,
                    duration: 1
                }
            ]
        );
    }

    #[test]
    fn work_and_bad_rows_are_refused() {
        let m = model(2, true, &[2.0], 0.1);
        let obs: Vec<Vec<f64>> = (0..20).map(|t| vec![f64::from(t >= 10)]).collect();
        let all = score(&m, &obs, Inputs::None, Ending::Complete, u64::MAX)
            .unwrap()
            .duration_terms;
        assert!(score(&m, &obs, Inputs::None, Ending::Complete, all).is_ok());
        let e = score(&m, &obs, Inputs::None, Ending::Complete, all - 1).unwrap_err();
        assert!(matches!(e, HsmmError::WorkBudget { .. }), "{e}");
        let e = decode(&m, &obs, Inputs::None, Ending::Complete, all + 1).unwrap_err();
        assert!(matches!(e, HsmmError::WorkBudget { step: 19, .. }), "{e}");
        // The score pass and three more over the segments.
        decode(&m, &obs, Inputs::None, Ending::Complete, 5 * all).unwrap();
        let mut bad = obs.clone();
        bad[7] = vec![f64::NAN];
        let e = score(&m, &bad, Inputs::None, Ending::Complete, u64::MAX).unwrap_err();
        assert_eq!(e.to_string(), "step 7: observation: not finite");
        let e = score(&m, &[], Inputs::None, Ending::Complete, u64::MAX).unwrap_err();
        assert!(matches!(e, HsmmError::Length(_)));
    }
}
