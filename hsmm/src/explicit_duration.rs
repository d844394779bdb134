//! The explicit-duration forward-backward of an HSMM over one observed
//! sequence (Guédon 2003; Yu 2010, "Hidden semi-Markov models", section 3)
//! and its Viterbi counterpart, in log space: the E-step of the semi-Markov
//! EM ([`crate::semi_markov_em`]).
//!
//! The duration weights are those of the forward variable (eq. 2-3, the conventions
//! sections 2-3): `N(ln d | mu_hat_i, var_hat_i)` for `1 <= d <= dmax_i`,
//! normalised to sum to one over those `d`,
//! conditioned on the input of the step where the segment ends; so learning
//! and the forward filter are one model. Cost O(T · K · dmax) time, O(T · K)
//! memory.
use crate::HsmmError;
use duration::DurationDistribution;
use gauss::log_sum_exp;
use linear::scaled;

mod linear;

/// Terms of a sum more than this below its largest term (`e^-46` ~ 1e-20
/// relative) are left out: at most `T` of them change a sum by less than
/// round-off, and each would cost an `exp`.
const NEGLIGIBLE: f64 = 46.0;

/// `ln sum_n exp(xs_n)` without the terms [`NEGLIGIBLE`] below the largest
/// (`-inf` for none finite): one pass of comparisons, an `exp` only per
/// term that counts. The segments of a state the data do not support
/// (most of the `T x dmax`) cost no `exp`.
fn log_sum_exp_pruned(xs: &[f64]) -> f64 {
    // Independent lanes, so that the comparisons vectorise.
    const LANES: usize = 4;
    let chunks = xs.chunks_exact(LANES);
    let mut lanes = [f64::NEG_INFINITY; LANES];
    for &x in chunks.remainder() {
        lanes[0] = if x > lanes[0] { x } else { lanes[0] };
    }
    for c in chunks {
        for (m, &x) in lanes.iter_mut().zip(c) {
            *m = if x > *m { x } else { *m };
        }
    }
    let max = lanes.into_iter().fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return max;
    }
    let floor = max - NEGLIGIBLE;
    let sum: f64 = xs
        .iter()
        .filter(|&&x| x > floor)
        .map(|&x| (x - max).exp())
        .sum();
    max + sum.ln()
}

/// The parts of an HSMM the recursion reads, in log space.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SegmentModel<'a> {
    /// `ln Pi_i` (K).
    pub log_prior: &'a [f64],
    /// `ln a_{j,i}`, row `j` = from state `j` (K x K).
    pub log_transition: &'a [Vec<f64>],
    /// `0` for a state a sequence may end in, `-inf` otherwise (K).
    pub log_end: &'a [f64],
}

/// One sequence: `log_emission[t * K + i] = ln N(zeta_t | state i)` and
/// `durations[t * K + i]`, the duration distribution of state `i`
/// conditioned on `u_t` (T x K each); for input-dependent transitions,
/// `log_transition_at[(t * K + j) * K + i] = ln a_{j,i}(u_t)`, the
/// transition out of `j` at step `t` (T x K x K), in place of the model's.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SegmentData<'a, W> {
    /// `ln N_{t,i}`, T rows of K.
    pub(crate) log_emission: &'a [f64],
    /// `P_i(d | u_t)`, T rows of K.
    pub(crate) durations: &'a [W],
    /// `ln a_{j,i}(u_t)`, T blocks of K x K, or `None` (the model's).
    pub(crate) log_transition_at: Option<&'a [f64]>,
}

impl<W> SegmentData<'_, W> {
    /// `ln a_{j,i}` of a segment of `j` ending at step `t` followed by one of `i`.
    #[inline]
    fn ln_a(&self, model: &SegmentModel, t: usize, j: usize, i: usize) -> f64 {
        match self.log_transition_at {
            Some(at) => {
                let k = model.log_prior.len();
                at[(t * k + j) * k + i]
            }
            None => model.log_transition[j][i],
        }
    }
}

/// The forward and backward quantities of one sequence (all T x K, log):
/// `start[t]`: a segment starts at t, with `zeta_0..zeta_{t-1}`;
/// `end[t]`: a segment ends at t, with `zeta_0..zeta_t`;
/// `start_back[t]`: `zeta_t..zeta_{T-1}` given a segment starts at t;
/// `end_back[t]`: `zeta_{t+1}..zeta_{T-1}` given a segment ends at t.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SegmentPosterior {
    k: usize,
    len: usize,
    start: Vec<f64>,
    end: Vec<f64>,
    start_back: Vec<f64>,
    end_back: Vec<f64>,
    /// `ln P(zeta_0..zeta_{T-1})` under the HSMM.
    pub log_likelihood: f64,
}

fn check<W>(model: &SegmentModel, data: &SegmentData<W>) -> Result<(usize, usize), HsmmError> {
    let k = model.log_prior.len();
    if k == 0
        || model.log_transition.len() != k
        || model.log_transition.iter().any(|r| r.len() != k)
        || model.log_end.len() != k
    {
        return Err(HsmmError::Data(format!(
            "segment model: prior of {k} states but transitions or end flags of another size"
        )));
    }
    let t = data.log_emission.len() / k;
    if t == 0
        || data.log_emission.len() != t * k
        || data.durations.len() != t * k
        || data.log_transition_at.is_some_and(|a| a.len() != t * k * k)
    {
        return Err(HsmmError::Data(format!(
            "segment data: {} emission and {} duration terms, expected T x {k} each with T >= 1",
            data.log_emission.len(),
            data.durations.len()
        )));
    }
    if let Some(s) = data.log_emission.iter().position(|x| !x.is_finite()) {
        return Err(HsmmError::NonFinite {
            what: format!("step {}: log-emission of state {}", s / k, s % k),
        });
    }
    Ok((k, t))
}

/// `cum[t * K + i] = sum_{s < t} ln N_{s,i}` ((T + 1) x K).
fn prefix(k: usize, len: usize, log_emission: &[f64]) -> Vec<f64> {
    let mut cum = vec![0.0; (len + 1) * k];
    for t in 0..len {
        for i in 0..k {
            cum[(t + 1) * k + i] = cum[t * k + i] + log_emission[t * k + i];
        }
    }
    cum
}

/// Longest duration any step allows state `i`, capped at `len`.
fn longest<W: DurationDistribution>(data: &SegmentData<W>, k: usize, len: usize) -> Vec<usize> {
    let mut out = vec![1; k];
    for (n, d) in data.durations.iter().enumerate() {
        out[n % k] = out[n % k].max(d.dmax().min(len));
    }
    out
}

/// Per state whose duration distribution is the same at every step (no
/// input, or an input that does not change), its `ln N^D_d` for `d =
/// 0..=min(dmax, len)` (`d = 0` unused); `None` where it varies (read per
/// term).
fn tables<W: DurationDistribution + PartialEq>(
    durations: &[W],
    k: usize,
    len: usize,
) -> Vec<Option<Vec<f64>>> {
    (0..k)
        .map(|i| {
            let w0 = &durations[i];
            durations
                .iter()
                .skip(i)
                .step_by(k)
                .all(|w| w == w0)
                .then(|| {
                    let mut table = vec![f64::NEG_INFINITY; w0.dmax().min(len) + 1];
                    w0.fill_log_weights(&mut table[1..]);
                    table
                })
        })
        .collect()
}

/// The explicit-duration forward-backward of one sequence, calling `f(i,
/// start, d, w)` on the way for every segment of state `i` over steps
/// `start..start + d` whose posterior `w = P(i occupies exactly those steps
/// | zeta)` exceeds `min_weight` (`f64::INFINITY`: none; the weights are
/// then not computed).
///
/// # Errors
/// [`HsmmError::Data`] for inconsistent sizes, [`HsmmError::Infeasible`]
/// when no segmentation has a positive probability (the sequence outlasts
/// every state's dmax, or cannot end in a state allowed to end it);
/// [`HsmmError::NonFinite`] for a log-emission that is not finite.
pub(crate) fn forward_backward_segments<W: DurationDistribution + PartialEq>(
    model: &SegmentModel,
    data: &SegmentData<W>,
    min_weight: f64,
    mut f: impl FnMut(usize, usize, usize, f64),
) -> Result<SegmentPosterior, HsmmError> {
    let (k, len) = check(model, data)?;
    let mut heavy = Vec::new();
    let keep = |i, s, d, w| heavy.push((i, s, d, w));
    if let Some(post) = scaled(model, data, (k, len), min_weight, keep) {
        heavy.into_iter().for_each(|(i, s, d, w)| f(i, s, d, w));
        return Ok(post);
    }
    log_forward_backward_segments(model, data, min_weight, f)
}

/// [`forward_backward_segments`] in log space (terms [`NEGLIGIBLE`] below
/// a sum's largest left out): the reference of [`scaled`] and its fallback.
///
/// # Errors
/// As [`forward_backward_segments`].
pub(crate) fn log_forward_backward_segments<W: DurationDistribution + PartialEq>(
    model: &SegmentModel,
    data: &SegmentData<W>,
    min_weight: f64,
    mut f: impl FnMut(usize, usize, usize, f64),
) -> Result<SegmentPosterior, HsmmError> {
    let (k, len) = check(model, data)?;
    let cum = prefix(k, len, data.log_emission);
    let longest = longest(data, k, len);
    let tables = tables(data.durations, k, len);
    let at = |t: usize, i: usize| t * k + i;
    let mut start = vec![f64::NEG_INFINITY; len * k];
    let mut end = vec![f64::NEG_INFINITY; len * k];
    // State-major (contiguous over time for the sums over d): forward,
    // `start - cum` at the segment's first step; backward, `cum + end_back`
    // at its last.
    let mut x = vec![f64::NEG_INFINITY; len * k];
    let mut buf = vec![0.0; len.max(k)];
    for t in 0..len {
        for i in 0..k {
            start[at(t, i)] = if t == 0 {
                model.log_prior[i]
            } else {
                for j in 0..k {
                    buf[j] = end[at(t - 1, j)] + data.ln_a(model, t - 1, j, i);
                }
                log_sum_exp_pruned(&buf[..k])
            };
            x[i * len + t] = start[at(t, i)] - cum[at(t, i)];
        }
        for i in 0..k {
            let w = &data.durations[at(t, i)];
            let dm = w.dmax().min(t + 1);
            let lo = t + 1 - dm;
            // Segment from s = lo + n to t: d = dm - n.
            let xs = &x[i * len + lo..=i * len + t];
            let out = &mut buf[..dm];
            match &tables[i] {
                Some(lw) => out
                    .iter_mut()
                    .zip(xs)
                    .zip(lw[1..=dm].iter().rev())
                    .for_each(|((o, x), l)| *o = x + l),
                None => out
                    .iter_mut()
                    .zip(xs)
                    .enumerate()
                    .for_each(|(n, (o, x))| *o = x + w.log_weight(dm - n)),
            }
            end[at(t, i)] = cum[at(t + 1, i)] + log_sum_exp_pruned(out);
        }
    }
    let log_likelihood = log_sum_exp(
        &(0..k)
            .map(|i| end[at(len - 1, i)] + model.log_end[i])
            .collect::<Vec<_>>(),
    );
    if !log_likelihood.is_finite() {
        return Err(HsmmError::Infeasible(format!(
            "no segmentation of the {len} steps has a positive probability \
             (log-likelihood {log_likelihood}): the durations are too short for the sequence or \
             it cannot reach a state allowed to end it"
        )));
    }
    let mut start_back = vec![f64::NEG_INFINITY; len * k];
    let mut end_back = vec![f64::NEG_INFINITY; len * k];
    for t in (0..len).rev() {
        for i in 0..k {
            end_back[at(t, i)] = if t + 1 == len {
                model.log_end[i]
            } else {
                for j in 0..k {
                    buf[j] = data.ln_a(model, t, i, j) + start_back[at(t + 1, j)];
                }
                log_sum_exp_pruned(&buf[..k])
            };
            // Reuses x: the forward pass is done with it.
            x[i * len + t] = cum[at(t + 1, i)] + end_back[at(t, i)];
        }
        for i in 0..k {
            let dm = longest[i].min(len - t);
            let base = cum[at(t, i)];
            // Segment from t to e = t + n: d = n + 1.
            let ys = &x[i * len + t..i * len + t + dm];
            let out = &mut buf[..dm];
            match &tables[i] {
                Some(lw) => out
                    .iter_mut()
                    .zip(ys)
                    .zip(&lw[1..=dm])
                    .for_each(|((o, y), l)| *o = l + y - base),
                None => out.iter_mut().zip(ys).enumerate().for_each(|(n, (o, y))| {
                    *o = data.durations[at(t + n, i)].log_weight(n + 1) + y - base;
                }),
            }
            start_back[at(t, i)] = log_sum_exp_pruned(out);
            let lead = start[at(t, i)] - log_likelihood;
            if min_weight.is_finite() && lead > f64::NEG_INFINITY {
                // ln w > ln(min_weight) first, so that light segments cost no exp.
                let floor = min_weight.ln() - lead;
                for (d, &b) in buf[..dm].iter().enumerate() {
                    if b > floor {
                        let w = (lead + b).exp();
                        if w > min_weight {
                            f(i, t, d + 1, w);
                        }
                    }
                }
            }
        }
    }
    Ok(SegmentPosterior {
        k,
        len,
        start,
        end,
        start_back,
        end_back,
        log_likelihood,
    })
}

impl SegmentPosterior {
    /// `P(s_t = i | zeta)`, T rows of K: the segments starting at or before
    /// t minus those ending before t, each row renormalised (the running
    /// sums drift by round-off, ~1e-9 over 10^4 segments).
    pub fn state_posteriors(&self) -> Vec<f64> {
        let (k, ll) = (self.k, self.log_likelihood);
        let mut out = vec![0.0; self.len * k];
        let mut open = vec![0.0; k];
        for t in 0..self.len {
            for (i, o) in open.iter_mut().enumerate() {
                let n = t * k + i;
                *o += (self.start[n] + self.start_back[n] - ll).exp();
                out[n] = o.clamp(0.0, 1.0);
                *o -= (self.end[n] + self.end_back[n] - ll).exp();
            }
            let row = &mut out[t * k..(t + 1) * k];
            let sum: f64 = row.iter().sum();
            if sum > 0.0 {
                row.iter_mut().for_each(|x| *x /= sum);
            }
        }
        out
    }

    /// `P(the first segment is state i | zeta)` (K).
    pub fn first_state(&self) -> Vec<f64> {
        (0..self.k)
            .map(|i| (self.start[i] + self.start_back[i] - self.log_likelihood).exp())
            .collect()
    }

    /// Expected transition counts `sum_t P(segment of j ends at t - 1,
    /// segment of i starts at t | zeta)`, K rows of K (row = from), with
    /// the transitions the sequence was run with.
    pub fn transition_counts<W>(
        &self,
        model: &SegmentModel,
        data: &SegmentData<W>,
    ) -> Vec<Vec<f64>> {
        let k = self.k;
        let mut out = vec![vec![0.0; k]; k];
        self.each_transition(model, data, |_, j, i, w| out[j][i] += w);
        out
    }

    /// Calls `f(t, j, i, w)` for every step `t` at which a segment of `j`
    /// may end followed by one of `i` at `t + 1`, `w` that posterior
    /// probability.
    pub fn each_transition<W>(
        &self,
        model: &SegmentModel,
        data: &SegmentData<W>,
        mut f: impl FnMut(usize, usize, usize, f64),
    ) {
        let k = self.k;
        for t in 1..self.len {
            for j in 0..k {
                let e = self.end[(t - 1) * k + j] - self.log_likelihood;
                if e == f64::NEG_INFINITY {
                    continue;
                }
                for i in 0..k {
                    let la = data.ln_a(model, t - 1, j, i);
                    if la > f64::NEG_INFINITY {
                        f(t - 1, j, i, (e + la + self.start_back[t * k + i]).exp());
                    }
                }
            }
        }
    }
}

/// The most likely segmentation of [`viterbi`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ViterbiPath {
    /// The state of every step.
    pub states: Vec<usize>,
    /// Its segments `(state, first step, duration)`, in time order.
    pub segments: Vec<(usize, usize, usize)>,
    /// `ln P(path, zeta)`.
    pub log_probability: f64,
}

/// The most likely segmentation (explicit-duration Viterbi): the state of
/// every step, the segments and the log-probability of the path with the
/// sequence.
///
/// # Errors
/// As [`forward_backward_segments`].
pub(crate) fn viterbi<W: DurationDistribution + PartialEq>(
    model: &SegmentModel,
    data: &SegmentData<W>,
) -> Result<ViterbiPath, HsmmError> {
    let (k, len) = check(model, data)?;
    let cum = prefix(k, len, data.log_emission);
    let at = |t: usize, i: usize| t * k + i;
    let mut start = vec![f64::NEG_INFINITY; len * k];
    let mut from = vec![usize::MAX; len * k];
    let mut end = vec![f64::NEG_INFINITY; len * k];
    let mut dur = vec![0usize; len * k];
    for t in 0..len {
        for i in 0..k {
            if t == 0 {
                start[at(t, i)] = model.log_prior[i];
            } else {
                for j in 0..k {
                    let v = end[at(t - 1, j)] + data.ln_a(model, t - 1, j, i);
                    if v > start[at(t, i)] {
                        start[at(t, i)] = v;
                        from[at(t, i)] = j;
                    }
                }
            }
        }
        for i in 0..k {
            let w = &data.durations[at(t, i)];
            let top = cum[at(t + 1, i)];
            for d in 1..=w.dmax().min(t + 1) {
                let s = t + 1 - d;
                let v = start[at(s, i)] + w.log_weight(d) + top - cum[at(s, i)];
                if v > end[at(t, i)] {
                    end[at(t, i)] = v;
                    dur[at(t, i)] = d;
                }
            }
        }
    }
    let (mut i, best) = (0..k)
        .map(|i| (i, end[at(len - 1, i)] + model.log_end[i]))
        .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
    if !best.is_finite() {
        return Err(HsmmError::Infeasible(format!(
            "no segmentation of the {len} steps has a positive probability"
        )));
    }
    let mut path = vec![0; len];
    let mut segments = Vec::new();
    let mut t = len - 1;
    loop {
        let d = dur[at(t, i)];
        let s = t + 1 - d;
        path[s..=t].fill(i);
        segments.push((i, s, d));
        if s == 0 {
            break;
        }
        i = from[at(s, i)];
        t = s - 1;
    }
    segments.reverse();
    Ok(ViterbiPath {
        states: path,
        segments,
        log_probability: best,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use duration::LogDuration;
    use proptest::prelude::*;

    /// Every segmentation of `len` steps over `k` states, by brute force:
    /// `(path, ln P(path, zeta))`.
    fn brute_force(
        model: &SegmentModel,
        data: &SegmentData<LogDuration>,
        k: usize,
    ) -> Vec<(Vec<usize>, f64)> {
        let len = data.log_emission.len() / k;
        let mut out = Vec::new();
        let mut stack = vec![(Vec::<usize>::new(), 0.0f64)];
        while let Some((path, lp)) = stack.pop() {
            let t0 = path.len();
            let prev = path.last().copied();
            for i in 0..k {
                let enter = match prev {
                    None => model.log_prior[i],
                    Some(j) => model.log_transition[j][i],
                };
                for d in 1..=len - t0 {
                    let e = t0 + d - 1;
                    // Conventions section 2, written out.
                    let dist = &data.durations[e * k + i];
                    let w = if d > dist.dmax() {
                        f64::NEG_INFINITY
                    } else {
                        dist.log_norm() - ((d as f64).ln() - dist.mu()).powi(2) / (2.0 * dist.var())
                    };
                    let em: f64 = (t0..=e).map(|s| data.log_emission[s * k + i]).sum();
                    let mut p = path.clone();
                    p.extend(std::iter::repeat_n(i, d));
                    let v = lp + enter + w + em;
                    if v == f64::NEG_INFINITY {
                        continue;
                    }
                    if e + 1 == len {
                        if model.log_end[i] == 0.0 {
                            out.push((p, v));
                        }
                    } else {
                        stack.push((p, v));
                    }
                }
            }
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Likelihood, state posteriors and Viterbi agree with the sum and
        /// max over every segmentation; segment posteriors sum to the
        /// expected number of segments and cover every step once.
        #[test]
        fn matches_brute_force(
            len in 1usize..7,
            k in 1usize..4,
            seed in 0u64..1000,
            left_right in any::<bool>(),
        ) {
            let mut r = gauss::Rng::new(seed);
            let log_emission: Vec<f64> = (0..len * k).map(|_| r.normal() * 3.0).collect();
            let durations: Vec<LogDuration> = (0..len * k)
                .map(|_| LogDuration::new(r.uniform_in(-0.5, 1.5), r.uniform_in(0.05, 1.0)).unwrap())
                .collect();
            let mut log_prior = vec![f64::NEG_INFINITY; k];
            let mut log_transition = vec![vec![f64::NEG_INFINITY; k]; k];
            let mut log_end = vec![0.0; k];
            if left_right {
                log_prior[0] = 0.0;
                for (i, row) in log_transition.iter_mut().enumerate().take(k - 1) {
                    row[i + 1] = 0.0;
                }
                log_end = vec![f64::NEG_INFINITY; k];
                log_end[k - 1] = 0.0;
            } else {
                log_prior.fill(-(k as f64).ln());
                for (j, row) in log_transition.iter_mut().enumerate() {
                    for (i, a) in row.iter_mut().enumerate() {
                        if i != j && k > 1 {
                            *a = -((k - 1) as f64).ln();
                        }
                    }
                }
            }
            let model = SegmentModel { log_prior: &log_prior, log_transition: &log_transition, log_end: &log_end };
            let data = SegmentData { log_emission: &log_emission, durations: &durations, log_transition_at: None };
            let all = brute_force(&model, &data, k);
            let mut segments = Vec::new();
            let fb = forward_backward_segments(&model, &data, 0.0, |i, s, d, w| segments.push((i, s, d, w)));
            if all.is_empty() {
                prop_assert!(fb.is_err());
                prop_assert!(viterbi(&model, &data).is_err());
                return Ok(());
            }
            let fb = fb.unwrap();
            let ll = log_sum_exp(&all.iter().map(|p| p.1).collect::<Vec<_>>());
            prop_assert!((fb.log_likelihood - ll).abs() < 1e-9 * ll.abs().max(1.0));
            let gamma = fb.state_posteriors();
            for t in 0..len {
                for i in 0..k {
                    let p: f64 = all.iter().filter(|(p, _)| p[t] == i).map(|(_, v)| (v - ll).exp()).sum();
                    prop_assert!((gamma[t * k + i] - p).abs() < 1e-9);
                }
            }
            let mut cover = vec![0.0; len];
            for &(_, s, d, w) in &segments {
                cover[s..s + d].iter_mut().for_each(|c| *c += w);
            }
            prop_assert!(cover.iter().all(|c| (c - 1.0).abs() < 1e-9), "{:?}", cover);
            let vit = viterbi(&model, &data).unwrap();
            let (path, best) = (vit.states.clone(), vit.log_probability);
            let mut covered = Vec::new();
            for &(i, s, d) in &vit.segments {
                prop_assert_eq!(s, covered.len());
                covered.extend(std::iter::repeat_n(i, d));
            }
            prop_assert_eq!(&covered, &path);
            let top = all.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            prop_assert!((best - top).abs() < 1e-9 * top.abs().max(1.0));
            let own = all.iter().find(|(p, _)| *p == path).map(|p| p.1);
            prop_assert!(own.is_some_and(|v| (v - top).abs() < 1e-9 * top.abs().max(1.0)));
            let first = fb.first_state();
            prop_assert!((first.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            let xi = fb.transition_counts(&model, &data);
            let counted: f64 = xi.iter().flatten().sum::<f64>() + 1.0;
            let expected: f64 = segments.iter().map(|s| s.3).sum();
            prop_assert!((counted - expected).abs() < 1e-9);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// The scaled recursion agrees with the log-space one to ~1e-10 on
        /// the likelihood, posteriors, transition counts and segment weights,
        /// also with an observation far out for every state (and its
        /// emissions spread by hundreds of nats).
        #[test]
        fn scaled_matches_log_space(
            len in 1usize..60,
            k in 1usize..5,
            seed in 0u64..1000,
            outlier in proptest::option::of(0usize..60),
            varying in any::<bool>(),
        ) {
            let mut r = gauss::Rng::new(seed);
            let mut log_emission: Vec<f64> = (0..len * k).map(|_| r.normal() * 3.0).collect();
            if let Some(o) = outlier.filter(|&o| o < len) {
                for x in &mut log_emission[o * k..(o + 1) * k] {
                    *x = -2000.0 + 300.0 * r.normal();
                }
            }
            let fixed: Vec<LogDuration> = (0..k)
                .map(|_| LogDuration::new(r.uniform_in(0.0, 2.5), r.uniform_in(0.05, 1.0)).unwrap())
                .collect();
            let durations: Vec<LogDuration> = (0..len * k)
                .map(|n| if varying {
                    LogDuration::new(r.uniform_in(0.0, 2.5), r.uniform_in(0.05, 1.0)).unwrap()
                } else {
                    fixed[n % k]
                })
                .collect();
            let log_prior = vec![-(k as f64).ln(); k];
            let log_transition: Vec<Vec<f64>> = (0..k)
                .map(|j| (0..k).map(|i| if k == 1 { 0.0 } else if i == j { f64::NEG_INFINITY } else { -((k - 1) as f64).ln() }).collect())
                .collect();
            let log_end = vec![0.0; k];
            let model = SegmentModel { log_prior: &log_prior, log_transition: &log_transition, log_end: &log_end };
            let data = SegmentData { log_emission: &log_emission, durations: &durations, log_transition_at: None };
            let (mut lin, mut log) = (Vec::new(), Vec::new());
            let fast = scaled(&model, &data, (k, len), 1e-12, |i, s, d, w| lin.push((i, s, d, w)));
            let slow = log_forward_backward_segments(&model, &data, 1e-12, |i, s, d, w| log.push((i, s, d, w)));
            let slow = match slow {
                Ok(p) => p,
                Err(_) => { prop_assert!(fast.is_none()); return Ok(()); }
            };
            let fast = fast.expect("the scaled recursion holds");
            let ll = slow.log_likelihood;
            prop_assert!((fast.log_likelihood - ll).abs() <= 1e-10 * ll.abs().max(1.0), "{} {}", fast.log_likelihood, ll);
            let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-10 * y.abs().max(1.0));
            prop_assert!(close(&fast.state_posteriors(), &slow.state_posteriors()));
            prop_assert!(close(&fast.first_state(), &slow.first_state()));
            prop_assert!(close(
                &fast.transition_counts(&model, &data).concat(),
                &slow.transition_counts(&model, &data).concat()
            ));
            // Weights near the floor may fall on either side of it.
            let heavy = |s: &[(usize, usize, usize, f64)]| s.iter().filter(|x| x.3 > 1e-9).copied().collect::<Vec<_>>();
            let (lin, log) = (heavy(&lin), heavy(&log));
            prop_assert_eq!(lin.len(), log.len());
            for (x, y) in lin.iter().zip(&log) {
                prop_assert_eq!((x.0, x.1, x.2), (y.0, y.1, y.2));
                prop_assert!((x.3 - y.3).abs() <= 1e-10 * y.3.max(1e-3));
            }
        }
    }

    #[test]
    fn long_sequences_do_not_underflow() {
        let (k, len) = (2, 20_000);
        let log_emission: Vec<f64> = (0..len * k).map(|n| -30.0 - (n % 3) as f64).collect();
        let durations = vec![LogDuration::new(3.0, 0.1).unwrap(); len * k];
        let lp = [0.0, f64::NEG_INFINITY];
        let la = vec![vec![f64::NEG_INFINITY, 0.0], vec![0.0, f64::NEG_INFINITY]];
        let model = SegmentModel {
            log_prior: &lp,
            log_transition: &la,
            log_end: &[0.0, 0.0],
        };
        let data = SegmentData {
            log_emission: &log_emission,
            durations: &durations,
            log_transition_at: None,
        };
        let fb = forward_backward_segments(&model, &data, f64::INFINITY, |_, _, _, _| {}).unwrap();
        assert!(fb.log_likelihood.is_finite() && fb.log_likelihood < -30.0 * len as f64);
        let g = fb.state_posteriors();
        assert!(g.iter().all(|x| x.is_finite()));
        let worst = (0..len)
            .map(|t| (g[2 * t] + g[2 * t + 1] - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{worst} {:?}", &g[2 * len - 6..]);
    }
}
