//! Semi-Markov EM: emissions, durations, priors and transitions of an HSMM
//! learnt under the HSMM itself (Guédon 2003; Yu 2010, section 3.1), with
//! the explicit-duration forward-backward of [`crate::segment`] as E-step.
//!
//! M-step: each emission from the state posteriors `P(s_t = i | zeta)`;
//! each duration from the segment posteriors `P(i occupies [t-d+1, t] |
//! zeta)`, under the weights of conventions section 2 (normalised over
//! `1..=dmax`): lognormal by the maximum of its expected log-weight
//! ([`lognormal_step`]), GMM-conditioned by weighted EM over `[u at the
//! segment's last step, ln d]` (the input the forward variable conditions
//! that segment's duration on); prior and transitions from the expected
//! first states and segment-to-segment transitions (a zero stays zero, a
//! state never left stays final).
//!
//! The objective is the penalised log-likelihood the M-step maximises:
//! `sum_n ln P(zeta^n) - 1/2 sum_i tr(Psi Sigma_i^-1) - 1/2 sum_i
//! tr(Psi^D_i Sigma^D_i^-1)` (the MAP priors of the regularisers, as in
//! `gauss::Gmm::fit`). It never decreases: the emission, prior, transition
//! and lognormal steps each raise their part of the expected complete-data
//! objective or keep it; the GMM step maximises the joint density of `[u,
//! ln d]`, not the conditional one the model uses, so where an iteration
//! with it would lower the objective the GMM durations stay as they are
//! instead. Should round-off make even that one fall, the run ends there
//! ([`EmReport::stopped_on_decrease`]).
use crate::learn::threads::map_items;
use crate::segment::{forward_backward_segments, viterbi, SegmentData, SegmentModel};
use crate::{Adhsmm, Emission, FitEmission, HsmmError};
use duration::{
    DurationDistribution, DurationKind, DurationModel, GmmDuration, LogDuration, Lognormal,
};
use gauss::{Gaussian, Gmm, SuffStats};
use nalgebra::DMatrix;

/// One demonstration as the EM reads it: observations `zeta_t` and the
/// input `u_t` of each of them (`inputs[t]` empty without input).
#[derive(Debug, Clone, Copy)]
pub struct Sequence<'a> {
    /// `zeta_t`, T rows of E.
    pub obs: &'a [Vec<f64>],
    /// `u_t`, at least T rows (the extra ones are ignored).
    pub inputs: &'a [Vec<f64>],
}

/// Settings of [`semi_markov_em`] (checked by the caller, `fit`'s options).
#[derive(Debug, Clone, PartialEq)]
pub struct EmSettings {
    /// Most M-steps.
    pub max_iterations: usize,
    /// Stop when an iteration raises the objective by at most
    /// `tolerance * max(1, |objective|)`.
    pub tolerance: f64,
    /// Prior scatter of every emission (E x E).
    pub psi: DMatrix<f64>,
    /// Prior scatter of each state's duration model over `[u, ln d]`
    /// (`(m + 1) x (m + 1)` per component; a lognormal reads the last entry).
    pub duration_psi: Vec<DMatrix<f64>>,
    /// Least variance of `ln d` (conditional, for a GMM component).
    pub duration_var_floor: f64,
    /// Largest variance of `ln d` (conditional, for a GMM component;
    /// `f64::INFINITY`: none); the floor wins where it is larger.
    pub duration_var_max: f64,
    /// Every sequence ends in the last state (left-right: a demonstration is
    /// a complete execution of the task); otherwise in any state.
    pub end_in_last: bool,
    /// Threads the E-step shares the sequences among, and the M-step the
    /// states (1: all on the caller's); the result does not depend on it.
    pub threads: usize,
}

/// What [`semi_markov_em`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct EmReport {
    /// M-steps accepted.
    pub iterations: usize,
    /// Whether the tolerance was reached before the cap.
    pub converged: bool,
    /// An M-step that would have lowered the objective was refused.
    pub stopped_on_decrease: bool,
    /// `sum_n ln P(zeta^n)` under the returned model.
    pub log_likelihood: f64,
    /// The objective after the initialisation and after every accepted
    /// M-step: never decreasing (beyond round-off, 1e-9 relative); the last
    /// one is the returned model's.
    pub history: Vec<f64>,
}

impl EmReport {
    /// The objective of the returned model.
    pub fn objective(&self) -> f64 {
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
    /// Per state: total weight, weighted sum and sum of squares of `ln d`.
    moments: Vec<[f64; 3]>,
    /// Per state: the longest segment heavier than [`SAMPLE_WEIGHT_FLOOR`].
    longest: Vec<usize>,
    /// Per state reading an input: weighted samples `[u.., ln d]`.
    samples: Vec<Samples>,
    /// Per sequence, its [`terms`] under the model of this E-step.
    terms: Vec<Terms>,
}

/// Weighted samples `[u.., ln d]` of one state, one after the other in
/// `points` (the duration GMM's dimension each), with their weights.
#[derive(Debug, Clone, Default)]
struct Samples {
    points: Vec<f64>,
    weights: Vec<f64>,
}

/// `ln N(zeta_t | state i)` and the durations conditioned on `u_t`, T rows of K.
type Terms = (Vec<f64>, Vec<LogDuration>);

/// [`terms`] of sequence `n`, taken from E-steps already done where every
/// state's emission and duration model equals one of theirs (a refused
/// M-step redone keeps the emissions and GMM durations of the two E-steps
/// before it).
fn known_terms(
    model: &Adhsmm,
    seq: &Sequence,
    n: usize,
    known: &[(&Adhsmm, &Expectation)],
) -> Result<Terms, HsmmError> {
    let k = model.num_states();
    let source = |same: &dyn Fn(&Adhsmm) -> bool| known.iter().position(|(m, _)| same(m));
    let mut emission = Vec::with_capacity(k);
    let mut duration = Vec::with_capacity(k);
    for i in 0..k {
        let e = source(&|m: &Adhsmm| m.emissions()[i] == model.emissions()[i]);
        let d = source(&|m: &Adhsmm| m.durations()[i] == model.durations()[i]);
        match (e, d) {
            (Some(e), Some(d)) => {
                emission.push(&known[e].1.terms[n].0);
                duration.push(&known[d].1.terms[n].1);
            }
            _ => return terms(model, seq),
        }
    }
    let len = seq.obs.len();
    let mut out = (Vec::with_capacity(len * k), Vec::with_capacity(len * k));
    for t in 0..len {
        out.0
            .extend(emission.iter().enumerate().map(|(i, e)| e[t * k + i]));
        out.1
            .extend(duration.iter().enumerate().map(|(i, d)| d[t * k + i]));
    }
    Ok(out)
}

/// `ln` of every entry, `-inf` for 0.
fn ln_all(p: &[f64]) -> Vec<f64> {
    p.iter().map(|x| x.ln()).collect()
}

/// The T x K log-emissions and conditioned durations of one sequence.
fn terms(model: &Adhsmm, seq: &Sequence) -> Result<(Vec<f64>, Vec<LogDuration>), HsmmError> {
    let k = model.num_states();
    let mut log_emission = Vec::with_capacity(seq.obs.len() * k);
    let mut durations: Vec<LogDuration> = Vec::with_capacity(seq.obs.len() * k);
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
    Ok((log_emission, durations))
}

/// The log-space parts of the model the recursion reads.
fn log_parts(model: &Adhsmm, end_in_last: bool) -> (Vec<f64>, Vec<Vec<f64>>, Vec<f64>) {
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

/// `-1/2 tr(psi Sigma^-1)`.
fn log_prior_term(psi: &DMatrix<f64>, g: &Gaussian) -> f64 {
    -0.5 * (psi * g.precision()).trace()
}

/// The objective's prior part (see the module doc).
fn log_prior(model: &Adhsmm, settings: &EmSettings) -> f64 {
    let em: f64 = model
        .emissions()
        .iter()
        .map(|g| log_prior_term(&settings.psi, g))
        .sum();
    let dur: f64 = model
        .durations()
        .iter()
        .zip(&settings.duration_psi)
        .map(|(d, psi)| match d {
            DurationKind::Lognormal(l) => {
                let n = psi.nrows();
                -0.5 * psi[(n - 1, n - 1)] / l.var()
            }
            DurationKind::Gmm(g) => g
                .gmm()
                .components()
                .iter()
                .map(|c| log_prior_term(psi, c))
                .sum(),
        })
        .sum();
    em + dur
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
    /// Per state, `[w, w ln d, w ln d ln d]` of each segment in the order
    /// the recursion gives them (summed in that order, demo after demo).
    moments: Vec<Vec<[f64; 3]>>,
    /// Per state, the longest of those heavier than [`SAMPLE_WEIGHT_FLOOR`].
    longest: Vec<usize>,
    /// Per state reading an input: weighted samples `[u.., ln d]`.
    samples: Vec<Samples>,
    terms: Terms,
}

/// The E-step of sequence `n` (its terms from `known` where they apply).
fn sequence_expectation(
    model: &Adhsmm,
    parts: &SegmentModel,
    seq: &Sequence,
    n: usize,
    known: &[(&Adhsmm, &Expectation)],
) -> Result<SequenceExpectation, HsmmError> {
    let k = model.num_states();
    let m = model.input_dim();
    let reads_input: Vec<bool> = model
        .durations()
        .iter()
        .map(|d| d.input_dim() > 0)
        .collect();
    let (log_emission, durations) = known_terms(model, seq, n, known)?;
    let data = SegmentData {
        log_emission: &log_emission,
        durations: &durations,
    };
    let ln_d: Vec<f64> = (0..=seq.obs.len()).map(|d| (d as f64).ln()).collect();
    let mut moments = vec![Vec::new(); k];
    let mut longest = vec![0; k];
    let mut samples = vec![Samples::default(); k];
    let post = forward_backward_segments(parts, &data, SEGMENT_WEIGHT_FLOOR, |i, s, d, w| {
        let l = ln_d[d];
        moments[i].push([w, w * l, w * l * l]);
        if w <= SAMPLE_WEIGHT_FLOOR {
            return;
        }
        longest[i] = longest[i].max(d);
        if reads_input[i] {
            // The input of a visit: at its last step, where the forward
            // variable conditions its duration (conventions section 3).
            let to = &mut samples[i];
            let u = seq.inputs.get(s + d - 1).map_or(&[][..], Vec::as_slice);
            to.points
                .extend((0..m).map(|j| u.get(j).copied().unwrap_or(0.0)));
            to.points.push(l);
            to.weights.push(w);
        }
    })
    .map_err(|e| match e {
        HsmmError::Infeasible(m) => HsmmError::Infeasible(format!("demo {n}: {m}")),
        e => HsmmError::Data(format!("demo {n}: {e}")),
    })?;
    Ok(SequenceExpectation {
        log_likelihood: post.log_likelihood,
        gamma: post.state_posteriors(),
        first: post.first_state(),
        transitions: post.transition_counts(parts.log_transition),
        moments,
        longest,
        samples,
        terms: (log_emission, durations),
    })
}

/// The E-step over every sequence, the sequences shared out among
/// `settings.threads` threads and their contributions summed in their order
/// (the same bits for any number of threads).
/// `known`: E-steps already done, whose [`terms`] are reused where they apply
/// ([`known_terms`]).
fn expectation(
    model: &Adhsmm,
    seqs: &[Sequence],
    settings: &EmSettings,
    known: &[(&Adhsmm, &Expectation)],
) -> Result<Expectation, HsmmError> {
    let k = model.num_states();
    let (log_prior, log_transition, log_end) = log_parts(model, settings.end_in_last);
    let parts = SegmentModel {
        log_prior: &log_prior,
        log_transition: &log_transition,
        log_end: &log_end,
    };
    let each = map_items(seqs, settings.threads, |n, seq| {
        sequence_expectation(model, &parts, seq, n, known)
    })
    .into_iter()
    .collect::<Result<Vec<_>, _>>()?;
    let total: usize = seqs.iter().map(|s| s.obs.len()).sum();
    let mut out = Expectation {
        log_likelihood: 0.0,
        gamma: vec![Vec::with_capacity(total); k],
        first: vec![0.0; k],
        transitions: vec![vec![0.0; k]; k],
        moments: vec![[0.0; 3]; k],
        longest: vec![0; k],
        samples: vec![Samples::default(); k],
        terms: Vec::with_capacity(seqs.len()),
    };
    for mut e in each {
        out.log_likelihood += e.log_likelihood;
        // Each segment's moments in the order of one pass, demo after demo.
        for (mo, adds) in out.moments.iter_mut().zip(&e.moments) {
            for add in adds {
                mo[0] += add[0];
                mo[1] += add[1];
                mo[2] += add[2];
            }
        }
        for (l, add) in out.longest.iter_mut().zip(&e.longest) {
            *l = (*l).max(*add);
        }
        for (i, g) in out.gamma.iter_mut().enumerate() {
            g.extend(e.gamma.iter().skip(i).step_by(k));
        }
        for (f, p) in out.first.iter_mut().zip(&e.first) {
            *f += p;
        }
        for (row, add) in out.transitions.iter_mut().zip(&e.transitions) {
            row.iter_mut().zip(add).for_each(|(a, b)| *a += b);
        }
        for (all, mine) in out.samples.iter_mut().zip(&mut e.samples) {
            all.points.append(&mut mine.points);
            all.weights.append(&mut mine.weights);
        }
        out.terms.push(e.terms);
    }
    Ok(out)
}

/// Segments lighter than this enter no moment (at most T x dmax of them
/// per state: far below round-off of the sums).
const SEGMENT_WEIGHT_FLOOR: f64 = 1e-20;

/// Segments lighter than this do not enter the GMM duration step (their
/// total weight is negligible; they would only cost memory), nor bind a
/// lognormal duration's dmax ([`lognormal_objective`]): a path of
/// posterior weight 1e-20 must not hold a state's median up. The M-step
/// that cuts such a segment may lose as much from the likelihood; the
/// EM's check on the objective catches it.
const SAMPLE_WEIGHT_FLOOR: f64 = 1e-6;

/// Weighted EM iterations of a duration GMM per M-step.
const GMM_STEPS: usize = 5;

/// Fixed-point iterations of [`lognormal_step`] at most.
const LOGNORMAL_REFINEMENTS: usize = 12;

/// The part of the objective a lognormal duration's M-step maximises: the
/// expected log-weight of its segments plus its prior,
/// `Q(mu, var) = W ln Z^-1 - (S2 - 2 mu S1 + mu^2 W + psi) / (2 var)`
/// (`mo = [W, S1, S2]` the weighted moments of `ln d`, `Z` the normaliser
/// of conventions section 2); `-inf` when a segment of weight above
/// [`SAMPLE_WEIGHT_FLOOR`] is longer than the duration's dmax.
fn lognormal_objective(l: &LogDuration, [w, s, ss]: [f64; 3], longest: usize, psi: f64) -> f64 {
    if l.dmax() < longest {
        return f64::NEG_INFINITY;
    }
    let mu = l.mu();
    w * l.log_norm() - (ss - 2.0 * mu * s + mu * mu * w + psi) / (2.0 * l.var())
}

/// The M-step of a lognormal duration: the maximum of
/// [`lognormal_objective`] (with `var` within `[floor, cap]`) as far as
/// the iterations reach it, and never below the current model's (a
/// generalised EM step). Its stationary point is where the weights' mean
/// and variance of `ln d` ([`LogDuration::log_moments`]) are the
/// segments' (the variance with `psi / W` added): from the segments'
/// moments, the mean is moved by the difference and the variance scaled
/// by the ratio until they agree. Of the current model, the moments and
/// those iterates, the best objective is kept (the current model on ties).
fn lognormal_step(
    current: &Lognormal,
    mo: [f64; 3],
    longest: usize,
    psi: f64,
    (floor, cap): (f64, f64),
) -> Result<Lognormal, HsmmError> {
    let cap = cap.max(floor);
    let [w, s, ss] = mo;
    if w <= 0.0 {
        return Err(HsmmError::Data("no segment has a positive weight".into()));
    }
    let target_mean = s / w;
    let target_var = ((ss - s * target_mean).max(0.0) + psi) / w;
    let score = |l: &LogDuration| lognormal_objective(l, mo, longest, psi);
    let mut best = current.condition(&[])?;
    let mut best_score = score(&best);
    let (mut mu, mut var) = (target_mean, target_var.clamp(floor, cap));
    for _ in 0..=LOGNORMAL_REFINEMENTS {
        let l = LogDuration::new(mu, var)?;
        let q = score(&l);
        if q > best_score {
            (best, best_score) = (l, q);
        }
        let Some((m, v)) = l.log_moments() else { break };
        let next_var = if v > 0.0 {
            (var * target_var / v).clamp(floor, cap)
        } else {
            var
        };
        let next_mu = mu + (target_mean - m);
        if (next_mu - mu).abs() < 1e-12 && (next_var - var).abs() < 1e-12 * var {
            break;
        }
        (mu, var) = (next_mu, next_var);
    }
    Ok(Lognormal::new(best.mu(), best.var())?)
}

/// Weighted EM on `[u, ln d]` from `gmm`, each component's conditional
/// variance of `ln d` kept in `[floor, cap]`.
fn gmm_step(
    gmm: &Gmm,
    samples: &Samples,
    psi: &DMatrix<f64>,
    (floor, cap): (f64, f64),
) -> Result<GmmDuration, HsmmError> {
    let mut current = gmm.clone();
    let mut resp = vec![0.0; current.len()];
    for _ in 0..GMM_STEPS {
        let dim = current.dim();
        let mut stats = vec![SuffStats::new(dim); current.len()];
        for (x, w) in samples.points.chunks_exact(dim).zip(&samples.weights) {
            for (r, (c, lw)) in resp
                .iter_mut()
                .zip(current.components().iter().zip(current.log_weights()))
            {
                *r = lw + c.log_pdf_unchecked(x);
            }
            let norm = gauss::log_sum_exp(&resp);
            for (st, r) in stats.iter_mut().zip(&resp) {
                st.observe(x, w * (r - norm).exp());
            }
        }
        let total: f64 = stats.iter().map(SuffStats::weight).sum();
        let mut weights = Vec::new();
        let mut comps = Vec::new();
        for st in stats.iter().filter(|s| s.weight() > 1e-12 * total) {
            weights.push(st.weight() / total);
            comps.push(st.to_gaussian(psi)?);
        }
        current = Gmm::new(weights, comps)?;
        resp.truncate(current.len());
    }
    let m = current.dim() - 1;
    let mut comps = Vec::with_capacity(current.len());
    for c in current.components() {
        comps.push(bound_conditional(c, m, floor, cap)?);
    }
    Ok(GmmDuration::new(Gmm::new(
        current.weights().to_vec(),
        comps,
    )?)?)
}

/// `c` with the conditional variance of its last coordinate given the
/// first `m` moved into `[floor, cap]` (the floor wins).
pub(crate) fn bound_conditional(
    c: &Gaussian,
    m: usize,
    floor: f64,
    cap: f64,
) -> Result<Gaussian, gauss::GaussError> {
    let cov = c.cov();
    let suu = cov.view((0, 0), (m, m)).into_owned();
    let sud = cov.view((0, m), (m, 1)).into_owned();
    let cond = match suu.cholesky() {
        Some(ch) => cov[(m, m)] - (sud.transpose() * ch.solve(&sud))[(0, 0)],
        None => 0.0,
    };
    let mut cov = cov.clone();
    let target = cond.clamp(floor, cap.max(floor));
    cov[(m, m)] += target - cond;
    Gaussian::new(c.mean().clone(), cov)
}

/// Row-normalised counts; a row of (numerically) zero counts stays all 0.
fn normalised(counts: &[f64]) -> Vec<f64> {
    let s: f64 = counts.iter().sum();
    if s > 1e-300 {
        counts.iter().map(|c| c / s).collect()
    } else {
        vec![0.0; counts.len()]
    }
}

/// The M-step of state `i`'s duration model `d` ([`maximisation`]).
fn duration_step(
    i: usize,
    d: &DurationKind,
    ex: &Expectation,
    settings: &EmSettings,
    bounds: (f64, f64),
    keep_gmm: bool,
) -> Result<DurationKind, HsmmError> {
    let psi = &settings.duration_psi[i];
    let n = psi.nrows();
    let fitted: Result<DurationKind, HsmmError> = match d {
        DurationKind::Lognormal(l) => {
            lognormal_step(l, ex.moments[i], ex.longest[i], psi[(n - 1, n - 1)], bounds)
                .map(DurationKind::from)
        }
        DurationKind::Gmm(_) if keep_gmm => Ok(d.clone()),
        DurationKind::Gmm(g) => {
            gmm_step(g.gmm(), &ex.samples[i], psi, bounds).map(DurationKind::from)
        }
    };
    fitted.map_err(|e| match e {
        HsmmError::Duration(source) => HsmmError::DurationFit { state: i, source },
        other => HsmmError::Data(format!("state {i}: duration model: {other}")),
    })
}

/// The M-step (see the module doc). `keep_gmm`: the GMM durations stay as
/// they are, a step that cannot lower the objective; otherwise they take
/// their weighted EM step, which usually climbs further.
fn maximisation(
    model: &Adhsmm,
    ex: &Expectation,
    seqs: &[Sequence],
    settings: &EmSettings,
    keep_gmm: bool,
) -> Result<Adhsmm, HsmmError> {
    let all: Vec<&[f64]> = seqs
        .iter()
        .flat_map(|s| s.obs.iter().map(Vec::as_slice))
        .collect();
    let bounds = (settings.duration_var_floor, settings.duration_var_max);
    // Each state's emission and duration apart, on the E-step's threads;
    // the first error in the sequential order (emissions, then durations).
    let fits = map_items(model.durations(), settings.threads, |i, d| {
        let emission =
            Gaussian::fit_weighted(&all, &ex.gamma[i], settings.psi.nrows(), &settings.psi)
                .map_err(|source| HsmmError::EmissionFit {
                    state: i,
                    source: Box::new(source),
                });
        (
            emission,
            duration_step(i, d, ex, settings, bounds, keep_gmm),
        )
    });
    let (emissions, durations): (Vec<_>, Vec<_>) = fits.into_iter().unzip();
    let emissions = emissions.into_iter().collect::<Result<Vec<_>, _>>()?;
    let durations = durations.into_iter().collect::<Result<Vec<_>, _>>()?;
    let prior = normalised(&ex.first);
    let transition = ex.transitions.iter().map(|r| normalised(r)).collect();
    Adhsmm::new(prior, transition, emissions, durations)
}

/// Runs the semi-Markov EM from `init` until the objective gains at most
/// the tolerance (see the module doc); returns the model of the best
/// objective reached.
///
/// # Errors
/// [`HsmmError::Data`] for no sequence, a `duration_psi` not of K entries,
/// or a sequence no segmentation explains; the errors of conditioning the
/// durations and of the M-step fits.
pub fn semi_markov_em(
    init: Adhsmm,
    seqs: &[Sequence],
    settings: &EmSettings,
) -> Result<(Adhsmm, EmReport), HsmmError> {
    semi_markov_em_while(init, seqs, settings, |_, _, _| true)
}

/// [`semi_markov_em`], ended early (not converged) once `go_on(objective,
/// last gain, iterations)` says no after an iteration.
fn semi_markov_em_while(
    init: Adhsmm,
    seqs: &[Sequence],
    settings: &EmSettings,
    go_on: impl Fn(f64, f64, usize) -> bool,
) -> Result<(Adhsmm, EmReport), HsmmError> {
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
    let mut model = init;
    let mut ex = expectation(&model, seqs, settings, &[])?;
    let mut objective = ex.log_likelihood + log_prior(&model, settings);
    let mut report = EmReport {
        iterations: 0,
        converged: false,
        stopped_on_decrease: false,
        log_likelihood: ex.log_likelihood,
        history: vec![objective],
    };
    while report.iterations < settings.max_iterations {
        // Round-off of the sums over T x K x dmax terms is not a decrease.
        let slack = 1e-9 * objective.abs().max(1.0);
        let mut next = maximisation(&model, &ex, seqs, settings, false)?;
        let mut next_ex = expectation(&next, seqs, settings, &[]);
        let mut next_objective = next_ex.as_ref().map_or(f64::NEG_INFINITY, |e| {
            e.log_likelihood + log_prior(&next, settings)
        });
        if next_objective.is_nan() || next_objective < objective - slack {
            let kept = maximisation(&model, &ex, seqs, settings, true)?;
            let mut known = vec![(&model, &ex)];
            if let Ok(tried) = &next_ex {
                known.push((&next, tried));
            }
            let kept_ex = expectation(&kept, seqs, settings, &known);
            (next, next_ex) = (kept, kept_ex);
            next_objective = next_ex.as_ref().map_or(f64::NEG_INFINITY, |e| {
                e.log_likelihood + log_prior(&next, settings)
            });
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
pub fn segmentations(
    model: &Adhsmm,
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
            let (log_emission, durations) = terms(model, seq)?;
            let data = SegmentData {
                log_emission: &log_emission,
                durations: &durations,
            };
            viterbi(&parts, &data).map(|(p, _)| p).map_err(|e| match e {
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
/// bounds of `settings`. A start that fails is passed over.
///
/// # Errors
/// The first start's error when every start fails.
pub(crate) fn best_of_starts(
    starts: impl Iterator<Item = Result<Adhsmm, HsmmError>>,
    seqs: &[Sequence],
    settings: &EmSettings,
    max_iterations: usize,
) -> Result<(Adhsmm, EmReport, usize), HsmmError> {
    let mut best: Option<(Adhsmm, EmReport, usize)> = None;
    let mut first_error = None;
    let first = short(settings, max_iterations);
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
            .and_then(|b| semi_markov_em_while(b, seqs, &first, go_on));
        match run {
            Ok((model, em)) => {
                if best
                    .as_ref()
                    .is_none_or(|b| em.objective() > b.1.objective())
                {
                    best = Some((model, em, r));
                }
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    let Some((model, mut em, r)) = best else {
        return Err(first_error.unwrap_or_else(|| HsmmError::Data("no start".into())));
    };
    if em.converged || em.stopped_on_decrease || em.iterations >= max_iterations {
        return Ok((model, em, r));
    }
    let mut rest = settings.clone();
    rest.max_iterations = max_iterations - em.iterations;
    let (model, more) = semi_markov_em(model, seqs, &rest)?;
    em.iterations += more.iterations;
    em.converged = more.converged;
    em.stopped_on_decrease = more.stopped_on_decrease;
    em.log_likelihood = more.log_likelihood;
    em.history.extend_from_slice(&more.history[1..]);
    Ok((model, em, r))
}

/// `model` with each lognormal duration replaced by `lognormal(it)` and
/// each component of a GMM duration over `[u (m values), ln d]` by
/// `component(it, m)`.
fn map_durations(
    model: Adhsmm,
    lognormal: impl Fn(&Lognormal) -> Result<Lognormal, duration::DurationError>,
    component: impl Fn(&Gaussian, usize) -> Result<Gaussian, gauss::GaussError>,
) -> Result<Adhsmm, HsmmError> {
    let durations = model
        .durations()
        .iter()
        .map(|d| -> Result<DurationKind, HsmmError> {
            Ok(match d {
                DurationKind::Lognormal(l) => lognormal(l)?.into(),
                DurationKind::Gmm(g) => {
                    let m = g.gmm().dim() - 1;
                    let comps = g
                        .gmm()
                        .components()
                        .iter()
                        .map(|c| component(c, m))
                        .collect::<Result<Vec<_>, _>>()?;
                    GmmDuration::new(Gmm::new(g.gmm().weights().to_vec(), comps)?)?.into()
                }
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Adhsmm::new(
        model.prior().to_vec(),
        model.transition().to_vec(),
        model.emissions().to_vec(),
        durations,
    )
}

/// `settings` limited to the iterations a start runs.
fn short(settings: &EmSettings, max_iterations: usize) -> EmSettings {
    let mut short = settings.clone();
    short.max_iterations = START_ITERATIONS.min(max_iterations);
    short
}

/// Iterations each start of the semi-Markov EM runs before the best one is
/// continued.
pub const START_ITERATIONS: usize = 8;

/// `model` with every duration's (conditional) variance of `ln d` moved
/// into the bounds of `settings`.
fn bounded(model: Adhsmm, settings: &EmSettings) -> Result<Adhsmm, HsmmError> {
    let (floor, cap) = (settings.duration_var_floor, settings.duration_var_max);
    map_durations(
        model,
        |l| Lognormal::new(l.mu(), l.var().clamp(floor, cap.max(floor))),
        |c, m| bound_conditional(c, m, floor, cap),
    )
}
