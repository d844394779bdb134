//! The explicit-duration forward-backward in per-step scaled linear space
//! ([`scaled`]), the fast path of [`forward_backward_segments`], compiled
//! for the baseline and for AVX2, with its table of duration weights
//! ([`LinearWeights`]).
//!
//! [`forward_backward_segments`]: super::forward_backward_segments
use super::{longest, tables, SegmentData, SegmentModel, SegmentPosterior};
use duration::DurationDistribution;

/// Most duration weights [`scaled`] tabulates (T x K x dmax, states whose
/// weight varies with the input); past that, the log-space recursion runs
/// (O(T · K) memory).
const MAX_WEIGHTS: usize = 1 << 21;

thread_local! {
    /// The `by_start` table of the last [`LinearWeights`] dropped on this
    /// thread, for the next to reuse: the E-steps of the semi-Markov EM
    /// build one per demonstration and iteration.
    static SPARE_WEIGHTS: std::cell::Cell<Vec<f64>> = const { std::cell::Cell::new(Vec::new()) };
}

/// `exp` of `ln N^D_d` for the segments of [`scaled`], tabulated once per
/// call: one table per state whose weight does not vary, else by start step:
/// the segment of state `i` from `s` lasting `d` (weight of its end step,
/// 0 past that step's dmax) at `d - 1` of row `s` (rows of the state's
/// longest duration), so that both passes read contiguous slices.
struct LinearWeights {
    shared: Vec<Option<Vec<f64>>>,
    by_start: Vec<f64>,
    /// Per varying state, the offset of its rows in `by_start`.
    offset: Vec<usize>,
    /// Per state, its longest duration: the length of its rows.
    longest: Vec<usize>,
}

impl LinearWeights {
    /// `None` past [`MAX_WEIGHTS`]. Inlined into each build of [`scaled`].
    #[inline(always)]
    fn new<W: DurationDistribution + PartialEq>(
        durations: &[W],
        longest: &[usize],
        len: usize,
    ) -> Option<Self> {
        let k = longest.len();
        let shared: Vec<Option<Vec<f64>>> = tables(durations, k, len)
            .into_iter()
            .map(|t| t.map(|t| t[1..].iter().map(|&l| gauss::exp_branchless(l)).collect()))
            .collect();
        let mut offset = vec![0; k];
        let mut size = 0;
        for i in (0..k).filter(|&i| shared[i].is_none()) {
            offset[i] = size;
            size += len * longest[i];
        }
        if size > MAX_WEIGHTS {
            return None;
        }
        // 0 past each end step's dmax.
        // Every entry a pass reads is written below, so the table of the
        // last call on this thread is reused as it is (no zeroing).
        let mut by_start = SPARE_WEIGHTS.take();
        if by_start.len() < size {
            by_start.resize(size, 0.0);
        }
        // The weights of one end step's distribution, d = 1..=n at d - 1,
        // filled (and exponentiated, a loop that vectorises) only where the
        // distribution changes.
        let mut row = vec![0.0; len];
        for i in (0..k).filter(|&i| shared[i].is_none()) {
            let (rows, stride) = (
                &mut by_start[offset[i]..offset[i] + len * longest[i]],
                longest[i],
            );
            let mut filled: Option<(&W, usize)> = None;
            for e in 0..len {
                let dist = &durations[e * k + i];
                let n = stride.min(e + 1).min(dist.dmax());
                if filled.is_none_or(|(w, m)| w != dist || m < n) {
                    dist.fill_log_weights(&mut row[..n]);
                    row[..n]
                        .iter_mut()
                        .for_each(|l| *l = gauss::exp_branchless(*l));
                    filled = Some((dist, n));
                }
                // The segment of d steps ending at e starts at e + 1 - d:
                // row e + 1 - d, entry d - 1; 0 past the step's dmax.
                let weights = row[..n].iter().copied().chain(std::iter::repeat(0.0));
                for (d, w) in (1..=stride.min(e + 1)).zip(weights) {
                    rows[(e + 1 - d) * stride + d - 1] = w;
                }
            }
        }
        Some(LinearWeights {
            shared,
            by_start,
            offset,
            longest: longest.to_vec(),
        })
    }

    /// The weights of state `i`'s segments starting at `s`, `d = 1..=dm`
    /// at `d - 1` (`dm <= min(longest, len - s)`).
    #[inline]
    fn starting(&self, s: usize, i: usize, dm: usize) -> &[f64] {
        match &self.shared[i] {
            Some(w) => &w[..dm],
            None => {
                let o = self.offset[i] + s * self.longest[i];
                &self.by_start[o..o + dm]
            }
        }
    }
}

impl Drop for LinearWeights {
    fn drop(&mut self) {
        SPARE_WEIGHTS.set(std::mem::take(&mut self.by_start));
    }
}

/// `ln x + scale`, `-inf` for `x = 0`.
#[inline]
fn ln_scaled(x: f64, scale: f64) -> f64 {
    if x > 0.0 {
        x.ln() + scale
    } else {
        f64::NEG_INFINITY
    }
}

/// The forward-backward of [`forward_backward_segments`] in per-step scaled
/// linear space: emissions relative to the step's best state; per state,
/// the segments open at `t` kept state-major by the step they end at
/// (forward) or over the steps to their end (backward), all rescaled by
/// their total every step, so the sums over d are multiply-adds over
/// contiguous slices with the duration weights, exponentiated once per
/// call ([`LinearWeights`]). Returns the same log quantities; `None` where
/// a scaled total vanishes or is not finite in f64 (or the weights exceed
/// [`MAX_WEIGHTS`]): the log-space recursion then decides. `f` sees the
/// segments of [`forward_backward_segments`].
///
/// Run through [`gauss::with_avx2`] (the same bits, four weights at a
/// time).
///
/// [`forward_backward_segments`]: super::forward_backward_segments
pub(super) fn scaled<W: DurationDistribution + PartialEq>(
    model: &SegmentModel,
    data: &SegmentData<W>,
    shape: (usize, usize),
    min_weight: f64,
    f: impl FnMut(usize, usize, usize, f64),
) -> Option<SegmentPosterior> {
    gauss::with_avx2(
        #[inline(always)]
        || scaled_body(model, data, shape, min_weight, f),
    )
}

/// [`scaled`], inlined into each of its builds.
#[inline(always)]
fn scaled_body<W: DurationDistribution + PartialEq>(
    model: &SegmentModel,
    data: &SegmentData<W>,
    (k, len): (usize, usize),
    min_weight: f64,
    mut f: impl FnMut(usize, usize, usize, f64),
) -> Option<SegmentPosterior> {
    let longest = longest(data, k, len);
    let lw = LinearWeights::new(data.durations, &longest, len)?;
    let at = |t: usize, i: usize| t * k + i;
    // b[t, i] = exp(ln N_{t,i} - m_t), m_t the step's largest log-emission.
    let mut b = data.log_emission.to_vec();
    let mut m = vec![0.0; len];
    for (row, mt) in b.chunks_mut(k).zip(&mut m) {
        *mt = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        row.iter_mut().for_each(|x| *x = (*x - *mt).exp());
    }
    let mut a: Vec<f64> = model
        .log_transition
        .iter()
        .flatten()
        .map(|l| l.exp())
        .collect();
    // The transitions out of every state at step t (input-dependent ones).
    let step_a = |a: &mut Vec<f64>, t: usize| {
        if let Some(at) = data.log_transition_at {
            let kk = k * k;
            a.iter_mut()
                .zip(&at[t * kk..(t + 1) * kk])
                .for_each(|(a, l)| *a = l.exp());
        }
    };
    let mut start = vec![f64::NEG_INFINITY; len * k];
    let mut end = vec![f64::NEG_INFINITY; len * k];
    // Forward: y[i * len + e] = P(zeta_0..zeta_t, the segment of i open at t
    // ends at e) over the scale; `c` the total of the previous step.
    let mut y = vec![0.0; len * k];
    let mut st: Vec<f64> = model.log_prior.iter().map(|l| l.exp()).collect();
    let mut en = vec![0.0; k];
    let (mut scale, mut c) = (0.0, 1.0f64);
    for t in 0..len {
        let prev = scale;
        scale += m[t] + c.ln();
        let mut total = 0.0;
        for i in 0..k {
            start[at(t, i)] = ln_scaled(st[i], prev);
            let fac = b[at(t, i)] / c;
            let dm = longest[i].min(len - t);
            let ahead = &mut y[i * len + t..i * len + t + dm];
            let (si, w) = (st[i], lw.starting(t, i, dm));
            ahead
                .iter_mut()
                .zip(w)
                .for_each(|(x, w)| *x = (*x + si * w) * fac);
            total += ahead.iter().sum::<f64>();
            en[i] = ahead[0];
            end[at(t, i)] = ln_scaled(en[i], scale);
        }
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        c = total;
        step_a(&mut a, t);
        st.iter_mut().enumerate().for_each(|(i, s)| {
            *s = (0..k).map(|j| en[j] * a[j * k + i]).sum();
        });
    }
    let z: f64 = (0..k).map(|i| en[i] * model.log_end[i].exp()).sum();
    if !(z > 0.0 && z.is_finite()) {
        return None;
    }
    let log_likelihood = z.ln() + scale;
    // Backward: v[i * len + e] = P(zeta_t..zeta_e, segment of i ends at e,
    // zeta_{e+1}..) over the scale; `g` the total of the previous step.
    let v = &mut y;
    v.fill(0.0);
    let mut start_back = vec![f64::NEG_INFINITY; len * k];
    let mut end_back = vec![f64::NEG_INFINITY; len * k];
    let mut sb = vec![0.0; k];
    let mut eb: Vec<f64> = model.log_end.iter().map(|l| l.exp()).collect();
    let mut terms = vec![0.0; len];
    let (mut scale, mut g) = (0.0, 1.0f64);
    for t in (0..len).rev() {
        let prev = scale;
        scale += m[t] + g.ln();
        if t + 1 < len {
            step_a(&mut a, t);
            for (i, e) in eb.iter_mut().enumerate() {
                *e = a[i * k..(i + 1) * k]
                    .iter()
                    .zip(&sb)
                    .map(|(a, s)| a * s)
                    .sum();
            }
        }
        let mut total = 0.0;
        for i in 0..k {
            end_back[at(t, i)] = ln_scaled(eb[i], prev);
            v[i * len + t] = eb[i];
            let fac = b[at(t, i)] / g;
            let dm = longest[i].min(len - t);
            let open = &mut v[i * len + t..i * len + t + dm];
            open.iter_mut().for_each(|x| *x *= fac);
            total += open.iter().sum::<f64>();
            // Segment from t to t + n: d = n + 1, weight of its end step.
            let out = &mut terms[..dm];
            out.iter_mut()
                .zip(&*open)
                .zip(lw.starting(t, i, dm))
                .for_each(|((o, x), w)| *o = w * x);
            sb[i] = out.iter().sum();
            start_back[at(t, i)] = ln_scaled(sb[i], scale);
            let lead = start[at(t, i)] + scale - log_likelihood;
            if min_weight.is_finite() && lead > f64::NEG_INFINITY {
                let fac = lead.exp();
                // w = fac x > min_weight first, so that light segments cost a comparison.
                let floor = min_weight / fac;
                for (d, &x) in out.iter().enumerate() {
                    if x > floor || !fac.is_finite() {
                        let w = if fac.is_finite() {
                            fac * x
                        } else {
                            (lead + x.ln()).exp()
                        };
                        if w > min_weight {
                            f(i, t, d + 1, w);
                        }
                    }
                }
            }
        }
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        g = total;
    }
    Some(SegmentPosterior {
        k,
        len,
        start,
        end,
        start_back,
        end_back,
        log_likelihood,
    })
}
