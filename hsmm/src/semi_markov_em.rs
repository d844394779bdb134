//! Semi-Markov EM: emissions, durations, priors and transitions of an HSMM
//! learnt under the HSMM itself (Guédon 2003; Yu 2010, section 3.1), with
//! the explicit-duration forward-backward of [`crate::explicit_duration`] as E-step.
//!
//! Generic over the emission ([`FitEmission`]) and the duration model
//! ([`FitDuration`]): one path for the model file's types and a user's.
//!
//! M-step: each emission from the state posteriors `P(s_t = i | zeta)`
//! ([`FitEmission::fit_weighted`]); each duration from the segment
//! posteriors `P(i occupies [t-d+1, t] | zeta)` ([`FitDuration::refit`] of
//! the [`ExpectedVisits`]: the expected visits by length, and for a model
//! that reads an input each visit's `[u at its last step, ln d]`, the input
//! the forward variable conditions that segment's duration on); prior and
//! transitions from the expected first states and segment-to-segment
//! transitions (a zero stays zero, a state never left stays final).
//!
//! The objective is the penalised log-likelihood the M-step maximises:
//! `sum_n ln P(zeta^n)` plus the log-priors of the regularisers
//! ([`FitEmission::log_prior`], [`FitDuration::log_prior`]; for the
//! Gaussian `-1/2 tr(Psi Sigma_i^-1)`, as in `gauss::Gmm::fit`). It never
//! decreases for the crate's types: the Gaussian, prior, transition,
//! lognormal and geometric steps each raise their part of the expected
//! complete-data objective or keep it; the GMM step maximises the joint
//! density of `[u, ln d]`, not the conditional one the model uses, so where
//! an iteration with it would lower the objective the M-step is redone
//! with only exact steps: [`RefitOptions::exact_only`] (each GMM duration
//! taken only as far towards that step as raises its expected
//! log-weight), and each emission replaced only where that raises its
//! part of the expected objective (a user's `solve`, such as moment
//! matching, need not maximise it). Should even that one fall (round-off,
//! or a user's duration step that is not exact), the run ends there
//! ([`EmReport::stopped_on_decrease`]).
use crate::explicit_duration::{forward_backward_segments, viterbi, SegmentData, SegmentModel};
use crate::learn::threads::map_items;
use crate::transition::{Departure, InputScale};
use crate::{Emission, FitEmission, Hsmm, HsmmError};
use duration::{DurationDistribution, DurationModel, ExpectedVisits, FitDuration, RefitOptions};
use nalgebra::DMatrix;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// One demonstration as the EM reads it: observations `zeta_t` and the
/// input `u_t` of each of them (`inputs[t]` empty without input).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sequence<'a> {
    /// `zeta_t`, T rows of E.
    pub(crate) obs: &'a [Vec<f64>],
    /// `u_t`, at least T rows (the extra ones are ignored).
    pub(crate) inputs: &'a [Vec<f64>],
}

/// The duration terms the E-steps of one fit may sum
/// ([`crate::FitOptions::with_max_terms`]) and those summed so far, shared
/// by every start: an E-step is charged before it runs, so a fit that
/// would pass the bound is not run: the EM stops with the model it has
/// ([`EmReport::stopped_on_work_bound`]), or, before any model, with
/// [`HsmmError::FitWorkBudget`].
#[derive(Debug)]
pub(crate) struct WorkMeter {
    max: u64,
    used: AtomicU64,
}

impl WorkMeter {
    pub(crate) fn new(max: u64) -> Self {
        WorkMeter {
            max,
            used: AtomicU64::new(0),
        }
    }

    /// The terms charged so far.
    pub(crate) fn used(&self) -> u64 {
        self.used.load(Ordering::Relaxed)
    }

    /// Charges `terms`, or refuses them where the total would pass the bound.
    fn charge(&self, terms: u64) -> Result<(), HsmmError> {
        let used = self.used();
        if used.saturating_add(terms) > self.max {
            return Err(HsmmError::FitWorkBudget {
                max_terms: self.max,
                used,
                e_step: terms,
            });
        }
        self.used.store(used + terms, Ordering::Relaxed);
        Ok(())
    }
}

/// Settings of the semi-Markov EM (checked by the caller, `fit`'s options).
#[derive(Debug, Clone)]
pub(crate) struct EmSettings<P> {
    /// Most M-steps.
    pub(crate) max_iterations: usize,
    /// Stop when an iteration raises the objective by at most
    /// `tolerance * max(1, |objective|)`.
    pub(crate) tolerance: f64,
    /// Prior of every emission ([`FitEmission::Prior`]).
    pub(crate) emission_prior: P,
    /// Prior scatter of each state's duration model over `[u, ln d]`
    /// (`(m + 1) x (m + 1)`; a model without input reads the last entry).
    pub(crate) duration_psi: Vec<DMatrix<f64>>,
    /// Least variance of `ln d` (conditional, for a GMM component).
    pub(crate) duration_var_floor: f64,
    /// Largest variance of `ln d` (conditional, for a GMM component;
    /// `f64::INFINITY`: none); the floor wins where it is larger.
    pub(crate) duration_var_max: f64,
    /// Every sequence ends in the last state (left-right: a demonstration is
    /// a complete execution of the task); otherwise in any state.
    pub(crate) end_in_last: bool,
    /// Threads the E-step shares the sequences among, and the M-step the
    /// states (1: all on the caller's); the result does not depend on it.
    pub(crate) threads: usize,
    /// The work bound of the whole fit, shared by its starts.
    pub(crate) work: Arc<WorkMeter>,
    /// The standardisation of the inputs input-dependent transitions read
    /// (for their prior; `None` without them).
    pub(crate) transition_scale: Option<InputScale>,
}

/// What the semi-Markov EM did.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct EmReport {
    /// M-steps accepted.
    pub(crate) iterations: usize,
    /// Whether the tolerance was reached before the cap.
    pub(crate) converged: bool,
    /// An M-step that would have lowered the objective was refused.
    pub(crate) stopped_on_decrease: bool,
    /// The next E-step would have passed the fit's work bound.
    pub(crate) stopped_on_work_bound: bool,
    /// `sum_n ln P(zeta^n)` under the returned model.
    pub(crate) log_likelihood: f64,
    /// The objective after the initialisation and after every accepted
    /// M-step: never decreasing (beyond round-off, 1e-9 relative); the last
    /// one is the returned model's.
    pub(crate) history: Vec<f64>,
}

impl EmReport {
    /// The objective of the returned model.
    pub(crate) fn objective(&self) -> f64 {
        self.history.last().copied().unwrap_or(f64::NEG_INFINITY)
    }
}

/// The expected statistics of one E-step.
struct Expectation {
    log_likelihood: f64,
    /// Per state, the posterior `P(s_t = i)` of every observation, in the
    /// order of the sequences.
    gamma: Vec<Vec<f64>>,
    first: Vec<f64>,
    transitions: Vec<Vec<f64>>,
    /// Per state, its expected visits.
    visits: Vec<ExpectedVisits>,
    /// Per state, its expected departures with their inputs (input-dependent
    /// transitions only), in the order of the sequences and steps.
    departures: Vec<Vec<Departure>>,
}

/// `ln` of every entry, `-inf` for 0.
fn ln_all(p: &[f64]) -> Vec<f64> {
    p.iter().map(|x| x.ln()).collect()
}

/// What the segment recursions read of one sequence under a model: the
/// T x K log-emissions and conditioned durations, and the T x K x K
/// log-transitions at each step's input for input-dependent transitions.
pub(crate) struct Terms<W> {
    pub(crate) log_emission: Vec<f64>,
    pub(crate) durations: Vec<W>,
    pub(crate) log_transition_at: Option<Vec<f64>>,
}

impl<W> Terms<W> {
    /// The terms as the recursions take them.
    pub(crate) fn data(&self) -> SegmentData<'_, W> {
        SegmentData {
            log_emission: &self.log_emission,
            durations: &self.durations,
            log_transition_at: self.log_transition_at.as_deref(),
        }
    }
}

/// The terms of one sequence ([`Terms`]).
pub(crate) fn terms<E: Emission, D: DurationModel<Distribution: Clone>>(
    model: &Hsmm<E, D>,
    seq: &Sequence,
) -> Result<Terms<D::Distribution>, HsmmError> {
    let k = model.num_states();
    let mut log_emission = Vec::with_capacity(seq.obs.len() * k);
    let mut durations: Vec<D::Distribution> = Vec::with_capacity(seq.obs.len() * k);
    for (t, z) in seq.obs.iter().enumerate() {
        if z.len() != model.emission_dim() {
            return Err(HsmmError::Dimension {
                what: format!("step {t}: observation"),
                expected: model.emission_dim(),
                found: z.len(),
            });
        }
        for e in model.emissions() {
            log_emission.push(e.log_likelihood(z));
        }
        let u = seq.inputs.get(t).map_or(&[][..], |u| u.as_slice());
        if t > 0 && seq.inputs.get(t - 1).map(|v| v.as_slice()) == Some(u) {
            durations.extend_from_within((t - 1) * k..t * k);
            continue;
        }
        for (i, d) in model.durations().iter().enumerate() {
            durations.push(d.condition(u).map_err(|source| HsmmError::DurationAt {
                step: t,
                state: i,
                source,
            })?);
        }
    }
    let log_transition_at = match model.input_transitions() {
        Some(tr) => {
            let kk = k * k;
            let mut at = vec![0.0; seq.obs.len() * kk];
            for (t, block) in at.chunks_exact_mut(kk.max(1)).enumerate() {
                let u = seq.inputs.get(t).map_or(&[][..], |u| u.as_slice());
                if u.len() < tr.input_len() {
                    return Err(HsmmError::Dimension {
                        what: format!("step {t}: input of the transitions"),
                        expected: tr.input_len(),
                        found: u.len(),
                    });
                }
                if tr.inputs().iter().any(|&x| !u[x].is_finite()) {
                    return Err(HsmmError::NonFinite {
                        what: format!("step {t}: input of the transitions"),
                    });
                }
                tr.fill(u, block);
                block.iter_mut().for_each(|a| *a = a.ln());
            }
            Some(at)
        }
        None => None,
    };
    Ok(Terms {
        log_emission,
        durations,
        log_transition_at,
    })
}

/// The log-space parts of the model the recursion reads.
fn log_parts<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    end_in_last: bool,
) -> (Vec<f64>, Vec<Vec<f64>>, Vec<f64>) {
    let k = model.num_states();
    let log_prior = ln_all(model.prior());
    let log_transition = model.transition().iter().map(|r| ln_all(r)).collect();
    let log_end = (0..k)
        .map(|i| {
            if !end_in_last || i + 1 == k {
                0.0
            } else {
                f64::NEG_INFINITY
            }
        })
        .collect();
    (log_prior, log_transition, log_end)
}

/// The objective's prior part (see the module doc).
fn log_prior<E: FitEmission, D: FitDuration>(
    model: &Hsmm<E, D>,
    settings: &EmSettings<E::Prior>,
) -> f64 {
    let em: f64 = model
        .emissions()
        .iter()
        .map(|g| g.log_prior(&settings.emission_prior))
        .sum();
    let dur: f64 = model
        .durations()
        .iter()
        .zip(&settings.duration_psi)
        .map(|(d, psi)| d.log_prior(psi))
        .sum();
    let tr = match (model.input_transitions(), &settings.transition_scale) {
        (Some(t), Some(scale)) => t.log_prior(scale),
        _ => 0.0,
    };
    em + dur + tr
}

/// What one sequence contributes to an E-step, computed apart from the
/// others (on any thread) and summed into [`Expectation`] in the order of
/// the sequences.
struct SequenceExpectation {
    log_likelihood: f64,
    /// `P(s_t = i)`, T rows of K.
    gamma: Vec<f64>,
    first: Vec<f64>,
    transitions: Vec<Vec<f64>>,
    visits: Vec<ExpectedVisits>,
    departures: Vec<Vec<Departure>>,
}

/// Departures lighter than this are left out of the transitions' M-step.
const DEPARTURE_WEIGHT_FLOOR: f64 = 1e-9;

/// The E-step of sequence `n`.
fn sequence_expectation<E: FitEmission, D: FitDuration>(
    model: &Hsmm<E, D>,
    parts: &SegmentModel,
    seq: &Sequence,
    n: usize,
    (terms, _): &Prepared<D::Distribution>,
) -> Result<SequenceExpectation, HsmmError> {
    let k = model.num_states();
    let m = model.duration_input_dim();
    let reads_input: Vec<bool> = model
        .durations()
        .iter()
        .map(|d| d.input_dim() > 0)
        .collect();
    let data = terms.data();
    let ln_d: Vec<f64> = (0..=seq.obs.len()).map(|d| (d as f64).ln()).collect();
    let mut visits = vec![ExpectedVisits::default(); k];
    let post = forward_backward_segments(parts, &data, SEGMENT_WEIGHT_FLOOR, |i, s, d, w| {
        let to = &mut visits[i];
        to.count(d, w);
        if w <= SAMPLE_WEIGHT_FLOOR {
            return;
        }
        to.longest = to.longest.max(d);
        if reads_input[i] {
            // The input of a visit: at its last step, where the forward
            // variable conditions its duration (conventions section 3).
            let u = seq.inputs.get(s + d - 1).map_or(&[][..], Vec::as_slice);
            to.samples
                .extend((0..m).map(|j| u.get(j).copied().unwrap_or(0.0)));
            to.samples.push(ln_d[d]);
            to.weights.push(w);
        }
    })
    .map_err(|e| match e {
        HsmmError::Infeasible(m) => HsmmError::Infeasible(format!("demo {n}: {m}")),
        e => HsmmError::Data(format!("demo {n}: {e}")),
    })?;
    let mut departures = vec![Vec::new(); k];
    if let Some(tr) = model.input_transitions() {
        // xi[t][j][i]: P(j ends at t, i starts at t + 1 | zeta).
        let len = seq.obs.len();
        let mut xi = vec![0.0; len * k * k];
        post.each_transition(parts, &data, |t, j, i, w| xi[(t * k + j) * k + i] += w);
        for t in 0..len {
            let u = seq.inputs.get(t).map_or(&[][..], Vec::as_slice);
            for (j, out) in departures.iter_mut().enumerate() {
                let row = &xi[(t * k + j) * k..(t * k + j + 1) * k];
                let counts: Vec<f64> = tr.successors(j).iter().map(|&i| row[i]).collect();
                if counts.len() > 1 && counts.iter().sum::<f64>() > DEPARTURE_WEIGHT_FLOOR {
                    let x = tr.inputs().iter().map(|&n| u[n]).collect();
                    out.push(Departure { x, counts });
                }
            }
        }
    }
    Ok(SequenceExpectation {
        log_likelihood: post.log_likelihood,
        gamma: post.state_posteriors(),
        first: post.first_state(),
        transitions: post.transition_counts(parts, &data),
        visits,
        departures,
    })
}

/// The duration terms the E-step of a sequence of `len` steps sums, from
/// its conditioned `durations` (T rows of K, [`terms`]): `sum_t sum_i
/// min(dmax_i(u_t), t + 1)` (the forward and the backward pass each read
/// them once), as the forward filter's work budget counts them.
pub(crate) fn segment_terms<W: DurationDistribution>(durations: &[W], k: usize) -> u64 {
    durations
        .chunks(k.max(1))
        .enumerate()
        .map(|(t, row)| {
            row.iter()
                .map(|w| (w.dmax() as u64).min(t as u64 + 1))
                .fold(0u64, u64::saturating_add)
        })
        .fold(0u64, u64::saturating_add)
}

/// One sequence's log-emissions and conditioned durations ([`terms`]) and
/// the duration terms its E-step will sum ([`segment_terms`]).
type Prepared<W> = (Terms<W>, u64);

/// The E-step over every sequence, the sequences shared out among
/// `settings.threads` threads and their contributions summed in their order
/// (the same bits for any number of threads).
fn expectation<E: FitEmission, D: FitDuration>(
    model: &Hsmm<E, D>,
    seqs: &[Sequence],
    threads: usize,
    end_in_last: bool,
    work: &WorkMeter,
) -> Result<Expectation, HsmmError> {
    let k = model.num_states();
    // The terms first (conditioning every step's durations once), so that
    // the E-step's work is charged before its recursions run.
    let prepared = map_items(seqs, threads, |_, seq| {
        terms(model, seq).map(|terms| {
            let count = segment_terms(&terms.durations, k);
            (terms, count)
        })
    })
    .into_iter()
    .collect::<Result<Vec<Prepared<D::Distribution>>, _>>()?;
    work.charge(prepared.iter().map(|p| p.1).fold(0, u64::saturating_add))?;
    let (log_prior, log_transition, log_end) = log_parts(model, end_in_last);
    let parts = SegmentModel {
        log_prior: &log_prior,
        log_transition: &log_transition,
        log_end: &log_end,
    };
    let each = map_items(&prepared, threads, |n, p| {
        sequence_expectation::<E, D>(model, &parts, &seqs[n], n, p)
    })
    .into_iter()
    .collect::<Result<Vec<_>, _>>()?;
    let total: usize = seqs.iter().map(|s| s.obs.len()).sum();
    let mut out = Expectation {
        log_likelihood: 0.0,
        gamma: vec![Vec::with_capacity(total); k],
        first: vec![0.0; k],
        transitions: vec![vec![0.0; k]; k],
        visits: vec![ExpectedVisits::default(); k],
        departures: vec![Vec::new(); k],
    };
    for e in each {
        out.log_likelihood += e.log_likelihood;
        for (i, g) in out.gamma.iter_mut().enumerate() {
            g.extend(e.gamma.iter().skip(i).step_by(k));
        }
        for (f, p) in out.first.iter_mut().zip(&e.first) {
            *f += p;
        }
        for (row, add) in out.transitions.iter_mut().zip(&e.transitions) {
            row.iter_mut().zip(add).for_each(|(a, b)| *a += b);
        }
        for (all, mine) in out.visits.iter_mut().zip(e.visits) {
            all.merge(mine);
        }
        for (all, mine) in out.departures.iter_mut().zip(e.departures) {
            all.extend(mine);
        }
    }
    Ok(out)
}

/// Segments lighter than this are not counted (at most T x dmax of them
/// per state: far below round-off of the sums).
const SEGMENT_WEIGHT_FLOOR: f64 = 1e-20;

/// Segments lighter than this are no duration sample, nor bind a
/// duration's dmax ([`ExpectedVisits::longest`]): a path of posterior
/// weight 1e-20 must not hold a state's median up. The M-step that cuts
/// such a segment may lose as much from the likelihood; the EM's check on
/// the objective catches it.
const SAMPLE_WEIGHT_FLOOR: f64 = 1e-6;

/// Row-normalised counts; a row of (numerically) zero counts stays all 0.
fn normalised(counts: &[f64]) -> Vec<f64> {
    let s: f64 = counts.iter().sum();
    if s > 1e-300 {
        counts.iter().map(|c| c / s).collect()
    } else {
        vec![0.0; counts.len()]
    }
}

/// The emission's part of the expected complete-data objective: `sum_t
/// gamma_t ln N(zeta_t) + ln p(emission)`.
fn expected_log_emission<E: FitEmission>(
    e: &E,
    all: &[&[f64]],
    gamma: &[f64],
    prior: &E::Prior,
) -> f64 {
    let q: f64 = all
        .iter()
        .zip(gamma)
        .filter(|(_, &g)| g > 0.0)
        .map(|(x, g)| g * e.log_likelihood(x))
        .sum();
    q + e.log_prior(prior)
}

/// The M-step (see the module doc). `exact_only`: only steps that cannot
/// lower the objective: durations by [`RefitOptions::exact_only`], and each
/// emission replaced only where its fit raises its part of the expected
/// objective ([`expected_log_emission`]; a user's `solve` need not be the
/// maximum).
fn maximisation<E: FitEmission, D: FitDuration>(
    model: &Hsmm<E, D>,
    ex: &Expectation,
    seqs: &[Sequence],
    settings: &EmSettings<E::Prior>,
    exact_only: bool,
) -> Result<Hsmm<E, D>, HsmmError> {
    let all: Vec<&[f64]> = seqs
        .iter()
        .flat_map(|s| s.obs.iter().map(Vec::as_slice))
        .collect();
    let dim = model.emission_dim();
    // Each state's emission and duration apart, on the E-step's threads;
    // the first error in the sequential order (emissions, then durations).
    let fits = map_items(model.durations(), settings.threads, |i, d| {
        let gamma = &ex.gamma[i];
        let prior = &settings.emission_prior;
        let emission = E::fit_weighted(&all, gamma, dim, prior)
            .map_err(|source| HsmmError::EmissionFit {
                state: i,
                source: Box::new(source),
            })
            .map(|fitted| {
                let old = &model.emissions()[i];
                if exact_only
                    && expected_log_emission(old, &all, gamma, prior)
                        > expected_log_emission(&fitted, &all, gamma, prior)
                {
                    old.clone()
                } else {
                    fitted
                }
            });
        let options = RefitOptions {
            scatter: &settings.duration_psi[i],
            var_floor: settings.duration_var_floor,
            var_max: settings.duration_var_max,
            exact_only,
        };
        let duration = d
            .refit(&ex.visits[i], &options)
            .map_err(|source| HsmmError::DurationFit { state: i, source });
        (emission, duration)
    });
    let (emissions, durations): (Vec<_>, Vec<_>) = fits.into_iter().unzip();
    let emissions = emissions.into_iter().collect::<Result<Vec<_>, _>>()?;
    let durations = durations.into_iter().collect::<Result<Vec<_>, _>>()?;
    let prior = normalised(&ex.first);
    match (model.input_transitions(), &settings.transition_scale) {
        // Input-dependent transitions: the topology stays, the softmax
        // parameters are raised on the expected departures.
        (Some(tr), Some(scale)) => {
            let refit = tr.refit(&ex.departures, scale);
            Hsmm::new(prior, model.transition().to_vec(), emissions, durations)?
                .with_input_transitions(refit)
        }
        _ => {
            let transition = ex.transitions.iter().map(|r| normalised(r)).collect();
            Hsmm::new(prior, transition, emissions, durations)
        }
    }
}

/// Runs the semi-Markov EM from `init` until the objective gains at most
/// the tolerance (see the module doc), ended early (not converged) once
/// `go_on(objective, last gain, iterations)` says no after an iteration;
/// returns the model of the best objective reached.
///
/// # Errors
/// [`HsmmError::Data`] for no sequence, a `duration_psi` not of K entries,
/// or a sequence no segmentation explains; the errors of conditioning the
/// durations and of the M-step fits.
fn semi_markov_em<E: FitEmission, D: FitDuration>(
    init: Hsmm<E, D>,
    seqs: &[Sequence],
    settings: &EmSettings<E::Prior>,
    go_on: impl Fn(f64, f64, usize) -> bool,
) -> Result<(Hsmm<E, D>, EmReport), HsmmError> {
    if seqs.is_empty() {
        return Err(HsmmError::Data("no demonstration".into()));
    }
    if settings.duration_psi.len() != init.num_states() {
        return Err(HsmmError::Data(format!(
            "{} duration priors for K = {} states",
            settings.duration_psi.len(),
            init.num_states()
        )));
    }
    let (threads, end_in_last) = (settings.threads, settings.end_in_last);
    let e_step =
        |m: &Hsmm<E, D>| expectation::<E, D>(m, seqs, threads, end_in_last, &settings.work);
    let objective_of = |m: &Hsmm<E, D>, e: &Result<Expectation, HsmmError>| {
        e.as_ref().map_or(f64::NEG_INFINITY, |e| {
            e.log_likelihood + log_prior::<E, D>(m, settings)
        })
    };
    let mut model = init;
    let mut ex = e_step(&model)?;
    let mut objective = ex.log_likelihood + log_prior::<E, D>(&model, settings);
    let mut report = EmReport {
        iterations: 0,
        converged: false,
        stopped_on_decrease: false,
        stopped_on_work_bound: false,
        log_likelihood: ex.log_likelihood,
        history: vec![objective],
    };
    while report.iterations < settings.max_iterations {
        // Round-off of the sums over T x K x dmax terms is not a decrease.
        let slack = 1e-9 * objective.abs().max(1.0);
        let over_bound =
            |e: &Result<Expectation, HsmmError>| matches!(e, Err(HsmmError::FitWorkBudget { .. }));
        let mut next = maximisation::<E, D>(&model, &ex, seqs, settings, false)?;
        let mut next_ex = e_step(&next);
        let mut next_objective = objective_of(&next, &next_ex);
        if !over_bound(&next_ex) && (next_objective.is_nan() || next_objective < objective - slack)
        {
            next = maximisation::<E, D>(&model, &ex, seqs, settings, true)?;
            next_ex = e_step(&next);
            next_objective = objective_of(&next, &next_ex);
        }
        if over_bound(&next_ex) {
            report.stopped_on_work_bound = true;
            break;
        }
        let next_ex = match next_ex {
            Ok(e) if next_objective >= objective - slack => e,
            _ => {
                report.stopped_on_decrease = true;
                break;
            }
        };
        let gain = next_objective - objective;
        model = next;
        ex = next_ex;
        objective = next_objective;
        report.iterations += 1;
        report.log_likelihood = ex.log_likelihood;
        report.history.push(objective);
        if gain <= settings.tolerance * objective.abs().max(1.0) {
            report.converged = true;
            break;
        }
        if !go_on(objective, gain, report.iterations) {
            break;
        }
    }
    Ok((model, report))
}

/// The explicit-duration Viterbi path of every sequence under `model`.
///
/// # Errors
/// As [`semi_markov_em`].
pub(crate) fn segmentations<E: FitEmission, D: FitDuration>(
    model: &Hsmm<E, D>,
    seqs: &[Sequence],
    end_in_last: bool,
) -> Result<Vec<Vec<usize>>, HsmmError> {
    let (log_prior, log_transition, log_end) = log_parts(model, end_in_last);
    let parts = SegmentModel {
        log_prior: &log_prior,
        log_transition: &log_transition,
        log_end: &log_end,
    };
    seqs.iter()
        .enumerate()
        .map(|(n, seq)| {
            let terms = terms(model, seq)?;
            viterbi(&parts, &terms.data())
                .map(|p| p.states)
                .map_err(|e| match e {
                    HsmmError::Infeasible(m) => HsmmError::Infeasible(format!("demo {n}: {m}")),
                    e => HsmmError::Data(format!("demo {n}: {e}")),
                })
        })
        .collect()
}

/// The semi-Markov EM from each start ([`START_ITERATIONS`] iterations
/// each), the best objective (ties: the earlier start) continued to at most
/// `max_iterations` in all: the model, its report and the index of its
/// start. Each start's durations are first brought within the variance
/// bounds of `settings` ([`FitDuration::bounded`]). A start that fails is
/// passed over.
///
/// # Errors
/// The first start's error when every start fails.
pub(crate) fn best_of_starts<E: FitEmission, D: FitDuration>(
    starts: impl Iterator<Item = Result<Hsmm<E, D>, HsmmError>>,
    seqs: &[Sequence],
    settings: &EmSettings<E::Prior>,
) -> Result<(Hsmm<E, D>, EmReport, usize), HsmmError> {
    let max_iterations = settings.max_iterations;
    let mut best: Option<(Hsmm<E, D>, EmReport, usize)> = None;
    let mut first_error = None;
    let mut first = settings.clone();
    first.max_iterations = START_ITERATIONS.min(max_iterations);
    for (r, start) in starts.enumerate() {
        // A start is given up once it cannot reach the best objective so
        // far even if every remaining iteration gained as much as its last
        // (EM's gains shrink): it would not be kept anyway.
        let to_beat = best.as_ref().map_or(f64::NEG_INFINITY, |b| b.1.objective());
        let runs = first.max_iterations;
        let go_on = |objective: f64, gain: f64, done: usize| {
            objective + gain * runs.saturating_sub(done) as f64 >= to_beat
        };
        let run = start
            .and_then(|m| bounded(m, settings))
            .and_then(|b| semi_markov_em::<E, D>(b, seqs, &first, go_on));
        match run {
            Ok((model, em)) => {
                if best
                    .as_ref()
                    .is_none_or(|b| em.objective() > b.1.objective())
                {
                    best = Some((model, em, r));
                }
            }
            // Out of work: the starts so far decide (none: the error).
            Err(e @ HsmmError::FitWorkBudget { .. }) => match best {
                Some((model, mut em, r)) => {
                    em.stopped_on_work_bound = true;
                    return Ok((model, em, r));
                }
                None => return Err(e),
            },
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    let Some((model, mut em, r)) = best else {
        return Err(first_error.unwrap_or_else(|| HsmmError::Data("no start".into())));
    };
    if em.converged
        || em.stopped_on_decrease
        || em.stopped_on_work_bound
        || em.iterations >= max_iterations
    {
        return Ok((model, em, r));
    }
    let mut rest = settings.clone();
    rest.max_iterations = max_iterations - em.iterations;
    let (model, more) = match semi_markov_em::<E, D>(model.clone(), seqs, &rest, |_, _, _| true) {
        Err(HsmmError::FitWorkBudget { .. }) => {
            em.stopped_on_work_bound = true;
            return Ok((model, em, r));
        }
        run => run?,
    };
    em.iterations += more.iterations;
    em.converged = more.converged;
    em.stopped_on_decrease = more.stopped_on_decrease;
    em.stopped_on_work_bound = more.stopped_on_work_bound;
    em.log_likelihood = more.log_likelihood;
    em.history.extend_from_slice(&more.history[1..]);
    Ok((model, em, r))
}

/// Iterations each start of the semi-Markov EM runs before the best one is
/// continued.
pub const START_ITERATIONS: usize = 8;

/// `model` with every duration's (conditional) variance of `ln d` moved
/// into the bounds of `settings`.
fn bounded<E: Emission, D: FitDuration + Clone, P>(
    model: Hsmm<E, D>,
    settings: &EmSettings<P>,
) -> Result<Hsmm<E, D>, HsmmError> {
    let (floor, cap) = (settings.duration_var_floor, settings.duration_var_max);
    let durations = model
        .durations()
        .iter()
        .map(|d| d.clone().bounded(floor, cap))
        .collect::<Result<Vec<_>, _>>()?;
    Hsmm::new(
        model.prior().to_vec(),
        model.transition().to_vec(),
        model.emissions().to_vec(),
        durations,
    )?
    .keeping_input_transitions_of(&model)
}
