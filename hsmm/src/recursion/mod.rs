//! The recursion of the forward variable, eq. (3) as conventions section 3
//! states it: [`Recursion::advance`], one step, in per-step scaled linear
//! space ([`Kernel::Linear`]) or in log space ([`Kernel::Log`], the
//! reference). The online [`crate::Filter`] drives it; the batch API
//! ([`crate::forward`]) is that filter run T times.
mod lane;

use crate::filter::{HISTORY_FACTOR, MIN_HISTORY};
use crate::simd::{dot_at, linear_entries, scaled_exp, CUT};
use crate::HsmmError;
use duration::{DurationDistribution, MAX_DMAX};
use gauss::log_sum_exp;
use lane::{copy_part, try_grow, Lane};

/// Magnitude above which a state's running log-emission sum is folded back
/// into its history, so that long runs keep full precision.
const REBASE: f64 = 4096.0;
/// A linear sum (over d, or over the incoming transitions) below this
/// (`2^-400`) may owe its value to terms lost to [`CUT`] (each below
/// `2 K CUT`, so at most `dmax 2K 2^-111` of it): it is then redone in log
/// space, so that underflow never reads as a vanished forward variable.
const RELIABLE: f64 = f64::from_bits((1023 - 400) << 52);
/// `ln RELIABLE`.
const LN_RELIABLE: f64 = -400.0 * std::f64::consts::LN_2;
/// An entry of a linear history that would exceed 1 rescales the history so
/// that it becomes `e^-HEADROOM` (rescaling is then rare).
const HEADROOM: f64 = 32.0;
/// A weight table first holds `min(dmax, MIN_TABLE)` entries, then doubles
/// whenever a step needs more.
const MIN_TABLE: usize = 256;
/// Slots of a history buffer before its first growth.
const MIN_SLOTS: usize = 8;
/// At the first step each buffer is given room for this many values (or
/// what its history can use, if less), so that a filter whose histories
/// fit (`dmax` up to about 2000) allocates nothing after its first step,
/// as an online controller needs; longer ones grow as the run reaches them.
pub(crate) const PRESIZE: usize = 4096;

/// The arithmetic that carries eq. (3). Both give the same `h_t` to about
/// 1e-13 relative (the tests hold them to 1e-10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kernel {
    /// Per-step scaled linear space (the default): the sum over d is a dot
    /// product of each state's history with its duration weights; a sum
    /// that underflow could have distorted is redone in log space.
    #[default]
    Linear,
    /// Log space throughout, one `exp` per term: the reference.
    Log,
}

/// How many past steps each state retains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Retain {
    /// `max(HISTORY_FACTOR dmax_i, MIN_HISTORY)` for the largest `dmax_i`
    /// seen so far, at most `MAX_DMAX`.
    Default,
    /// This many (at least 1).
    Fixed(usize),
}

impl Retain {
    fn steps(self, dmax: usize) -> usize {
        match self {
            Retain::Fixed(h) => h.max(1),
            Retain::Default => HISTORY_FACTOR
                .saturating_mul(dmax)
                .max(MIN_HISTORY)
                .min(MAX_DMAX as usize),
        }
    }
}

/// The state of the recursion of eq. (3) between steps.
///
/// With the incoming mass `m_{t',i} = sum_j alpha_{t',j} a_{j,i}` (and
/// `m_{-1,i} = Pi_i`), eq. (3) reads
/// `alpha_{t,i} = sum_{d=1..min(t+1, dmax_i)} m_{t-d,i} N^D_{d,i} prod_{s=t-d+1..t} N_{s,i}`.
/// Everything is scaled by the running normaliser `G_{t-1} = sum_{s<t} l_s`
/// (`l_s` = log of the sum of the scaled alphas):
/// `q_{t,i} = sum_{s<=t} (ln N_{s,i} - l_{s-1})` is a running sum, the
/// history of state i holds `e_{t',i} = ln m^_{t',i} + l_{t'} - q_{t',i}`
/// and `ln(alpha_{t,i} / e^{G_{t-1}}) = q_{t,i} + LSE_d(e_{t-d,i} + ln N^D_{d,i})`.
///
/// [`Kernel::Linear`] also keeps `R = exp(e - s_i) <= 1` (a per-state scale
/// `s_i`) and `W_d = exp(ln N^D_{d,i} - w_i) <= 1` (`w_i` the largest), so
/// that the sum over d is `exp(q_i + s_i + w_i) sum_d R_{t-d} W_d`, a dot
/// product of contiguous slices; every entry is kept in log space too, for
/// the sums below [`RELIABLE`]. The emissions enter through `q` (log space),
/// so an observation unlikely under every state cannot underflow them.
///
/// Memory: state i keeps `min(t + 1, keep_i)` entries (`keep_i` from
/// [`Retain`]) in buffers of at most twice that, and weight tables of
/// `O(min(dmax_i, t + 1))` entries, all grown as the run needs them, with
/// fallible allocations. Per step: O(K^2 + sum_i min(dmax_i, t + 1)) work,
/// amortised O(1) copying, no allocation once the buffers have grown.
#[derive(Debug)]
pub(crate) struct Recursion {
    kernel: Kernel,
    retain: Retain,
    k: usize,
    t: usize,
    lanes: Vec<Lane>,
    l_prev: f64,
    /// `G_t = ln sum_i alpha_{t,i}` (the sum of the `l_s`), `-inf` from the
    /// first step where every alpha vanished on.
    log_total: f64,
    /// `log_in[i * k + j] = ln a_{j,i}`, `lin_in[i * k + j] = a_{j,i}`.
    log_in: Vec<f64>,
    lin_in: Vec<f64>,
    /// The states j with `a_{j,i} > 0`, increasing, at
    /// `preds[pred_at[i]..pred_at[i + 1]]` (none: i is never entered).
    preds: Vec<usize>,
    pred_at: Vec<usize>,
    /// Per step: `n_i = min(dmax_i, t + 1)`, `ln alpha` (exact where `mant`
    /// is 1 and the sum was taken in log space, else up to `ln mant`, the
    /// linear sum being `mant 2^e`) and the scaled alphas.
    window: Vec<usize>,
    log_alpha: Vec<f64>,
    mant: Vec<f64>,
    alpha: Vec<f64>,
    log_h: Vec<f64>,
    h: Vec<f64>,
    /// Per step, the new entries `off + ln m` and their linear form.
    new_off: Vec<f64>,
    new_m: Vec<f64>,
    new_x: Vec<f64>,
    scratch: Vec<f64>,
}

/// `clone_from` reuses the buffers, so that a predictor copied from a
/// running filter every control step allocates nothing.
impl Clone for Recursion {
    fn clone(&self) -> Self {
        let mut r = Recursion::new(self.kernel, &[], &[], self.retain);
        r.clone_from(self);
        r
    }

    fn clone_from(&mut self, s: &Self) {
        self.kernel = s.kernel;
        self.retain = s.retain;
        self.k = s.k;
        self.t = s.t;
        self.lanes.clone_from(&s.lanes);
        self.l_prev = s.l_prev;
        self.log_total = s.log_total;
        self.log_in.clone_from(&s.log_in);
        self.lin_in.clone_from(&s.lin_in);
        self.preds.clone_from(&s.preds);
        self.pred_at.clone_from(&s.pred_at);
        self.window.clone_from(&s.window);
        self.log_alpha.clone_from(&s.log_alpha);
        self.mant.clone_from(&s.mant);
        self.alpha.clone_from(&s.alpha);
        self.log_h.clone_from(&s.log_h);
        self.h.clone_from(&s.h);
        self.new_off.clone_from(&s.new_off);
        self.new_m.clone_from(&s.new_m);
        self.new_x.clone_from(&s.new_x);
        // Scratch: its room matters, not its contents.
        copy_part(&mut self.scratch, &s.scratch, 0..0);
    }
}

/// `x = m 2^e` with `m` in [1, 2), for a positive normal `x`: `(m, e ln 2)`.
pub(super) fn split_exponent(x: f64) -> (f64, f64) {
    const MANTISSA: u64 = (1 << 52) - 1;
    let bits = x.to_bits();
    let e = (bits >> 52) as i64 - 1023;
    (
        f64::from_bits((bits & MANTISSA) | (1023 << 52)),
        e as f64 * std::f64::consts::LN_2,
    )
}

impl Recursion {
    /// A recursion before step 0, retaining past steps as `retain` says.
    pub(crate) fn new(
        kernel: Kernel,
        prior: &[f64],
        transition: &[Vec<f64>],
        retain: Retain,
    ) -> Self {
        let k = prior.len();
        let linear = kernel == Kernel::Linear;
        let keep = retain.steps(1);
        let lanes = prior.iter().map(|&p| Lane::new(p, keep, linear)).collect();
        let mut log_in = vec![f64::NEG_INFINITY; k * k];
        let mut lin_in = vec![0.0; k * k];
        for (j, row) in transition.iter().enumerate() {
            for (i, &a) in row.iter().enumerate() {
                log_in[i * k + j] = a.ln();
                lin_in[i * k + j] = a;
            }
        }
        let mut pred_at = vec![0];
        let mut preds = Vec::new();
        for a_in in lin_in.chunks_exact(k.max(1)).take(k) {
            preds.extend((0..k).filter(|&j| a_in[j] > 0.0));
            pred_at.push(preds.len());
        }
        Recursion {
            kernel,
            retain,
            k,
            t: 0,
            lanes,
            l_prev: 0.0,
            log_total: 0.0,
            log_in,
            lin_in,
            preds,
            pred_at,
            window: vec![0; k],
            log_alpha: vec![0.0; k],
            mant: vec![1.0; k],
            alpha: vec![0.0; k],
            log_h: vec![0.0; k],
            h: prior.to_vec(),
            new_off: vec![0.0; k],
            new_m: vec![0.0; k],
            new_x: vec![0.0; k],
            scratch: vec![0.0; k],
        }
    }

    /// Number of steps done.
    pub(crate) fn steps(&self) -> usize {
        self.t
    }

    /// The transitions of the next [`Recursion::advance`]: `a[j * K + i] =
    /// a_{j,i}` (input-dependent transitions, conditioned on that step's
    /// input), with the topology of the matrix the recursion was made with
    /// (the entries outside it are not read).
    pub(crate) fn set_transition(&mut self, a: &[f64]) {
        let k = self.k;
        for (i, at) in self.pred_at.windows(2).enumerate() {
            for &j in &self.preds[at[0]..at[1]] {
                let x = a[j * k + i];
                self.lin_in[i * k + j] = x;
                self.log_in[i * k + j] = x.ln();
            }
        }
    }

    /// The last `h_t` (the prior before step 0).
    pub(crate) fn h(&self) -> &[f64] {
        &self.h
    }

    /// `ln sum_i alpha_{t,i}` of the last step (0 before step 0; `-inf`
    /// once a step vanished).
    pub(crate) fn log_total(&self) -> f64 {
        self.log_total
    }

    /// Values the buffers of the recursion have room for (its memory is
    /// 8 bytes each, plus O(K^2)).
    #[cfg(test)]
    pub(crate) fn values_held(&self) -> usize {
        let bufs = |l: &Lane| [&l.off, &l.m, &l.lin, &l.log_w, &l.w].map(|v| v.capacity());
        let lanes: usize = self
            .lanes
            .iter()
            .map(|l| bufs(l).iter().sum::<usize>())
            .sum();
        lanes + self.scratch.capacity()
    }

    /// One step of eq. (3): `alpha_{t,i} = [t+1 <= dmax_i] Pi_i N^D_{t+1,i}
    /// prod_{s=0..t} N_{s,i} + sum_{d=1..min(t, dmax_i)} sum_j alpha_{t-d,j}
    /// a_{j,i} N^D_{d,i} prod_{s=t-d+1..t} N_{s,i}` (conventions section 3), with
    /// `log_emission[i] = ln N_{t,i}` (`None`: every `N_{t,i} = 1`) and the
    /// durations `durations[i]` conditioned on `u_t`; `changed` says they
    /// differ from those of the previous step (the weight tables are
    /// refreshed only then, and extended when a step needs more). Returns
    /// whether every `alpha_t` is 0 (then `h` keeps its last value).
    ///
    /// # Errors
    /// [`HsmmError::HistoryExceeded`] when a `dmax` needs entries older than
    /// those retained, [`HsmmError::Length`] when a buffer cannot grow
    /// (nothing is changed by either); [`HsmmError::NonFinite`] if the
    /// normaliser is NaN.
    pub(crate) fn advance<T: DurationDistribution>(
        &mut self,
        log_emission: Option<&[f64]>,
        durations: &[T],
        changed: bool,
    ) -> Result<bool, HsmmError> {
        let t = self.t;
        // The durations, and so the histories and tables they need, as at
        // the last step, which made room for them; unless a window grew
        // past them, nothing is to be grown or refreshed.
        let room = self.scratch.len();
        let mut steady = !changed && t > 0 && room >= self.k;
        let lanes = self.lanes.iter().zip(&mut self.window);
        for (i, (dur, (lane, window))) in durations.iter().zip(lanes).enumerate() {
            let dmax = dur.dmax();
            let n = dmax.min(t + 1);
            if n > lane.len {
                return Err(HsmmError::HistoryExceeded {
                    step: t,
                    state: i,
                    dmax,
                    history: lane.keep,
                });
            }
            *window = n;
            steady &= lane.head > 0 && n <= lane.tab && n <= room;
        }
        if !steady {
            self.prepare(durations, changed)?;
        }
        for (i, lane) in self.lanes.iter_mut().enumerate() {
            let ln_n = log_emission.map_or(0.0, |e| e[i]);
            lane.q += ln_n - self.l_prev;
            if lane.q.abs() > REBASE {
                lane.rebase();
            }
        }
        let (vanished, l) = match self.kernel {
            Kernel::Linear => self.normalise_linear(durations)?,
            Kernel::Log => self.normalise_log(durations)?,
        };
        match self.kernel {
            Kernel::Linear => {
                // The new entries first, then their exponentials in one
                // loop (independent, so they overlap), then the stores.
                let now = Normalised {
                    h: &self.h,
                    log_alpha: &self.log_alpha,
                    mant: &self.mant,
                };
                let new = self.new_off.iter_mut().zip(&mut self.new_m);
                let into = self
                    .lanes
                    .iter()
                    .zip(self.lin_in.chunks_exact(self.k.max(1)));
                for (((off, m), (lane, a_in)), at) in new.zip(into).zip(self.pred_at.windows(2)) {
                    (*off, *m) = match vanished {
                        true => (f64::NEG_INFINITY, 1.0),
                        false => {
                            let preds = &self.preds[at[0]..at[1]];
                            incoming_linear(&now, a_in, preds, lane.q, l)
                        }
                    };
                }
                for (x, lane) in self.new_x.iter_mut().zip(&self.lanes) {
                    *x = lane.scale;
                }
                linear_entries(&mut self.new_x, &self.new_off, &self.new_m);
                let new = self.new_off.iter().zip(&self.new_m).zip(&self.new_x);
                for ((lane, &window), ((&off, &m), &x)) in
                    self.lanes.iter_mut().zip(&self.window).zip(new)
                {
                    lane.push_linear(off, m, x, window);
                }
            }
            Kernel::Log => {
                for i in 0..self.k {
                    let e = match vanished {
                        true => f64::NEG_INFINITY,
                        false => self.incoming_log(i) + l - self.lanes[i].q,
                    };
                    self.lanes[i].push_log(e);
                }
            }
        }
        self.l_prev = if vanished { 0.0 } else { l };
        self.log_total = if vanished {
            f64::NEG_INFINITY
        } else {
            self.log_total + l
        };
        self.t += 1;
        Ok(vanished)
    }

    /// Before the sums of a step whose windows are set: grows what must
    /// grow (what can fail, before anything changes: history buffers,
    /// weight tables, the scratch) and refreshes the weight tables of
    /// changed durations, or extends them to the windows.
    fn prepare<T: DurationDistribution>(
        &mut self,
        durations: &[T],
        changed: bool,
    ) -> Result<(), HsmmError> {
        let t = self.t;
        let linear = self.kernel == Kernel::Linear;
        let (mut longest, mut room) = (self.k, 0);
        let presize = |x: usize| if t == 0 { PRESIZE.min(x) } else { 0 };
        for (i, dur) in durations.iter().enumerate() {
            let what = || format!("step {t}: state {i}");
            let lane = &mut self.lanes[i];
            lane.keep = lane.keep.max(self.retain.steps(dur.dmax()));
            lane.make_room(presize(usize::MAX), what)?;
            let n = self.window[i];
            let tab = if changed { 0 } else { lane.tab };
            let table = presize(lane.keep.saturating_mul(2));
            if let Some(m) = Lane::table_target(tab, n, dur.dmax()) {
                let what = || format!("{}: a table of {m} duration weights", what());
                try_grow(&mut lane.log_w, m, table, what)?;
                if linear {
                    try_grow(&mut lane.w, m, table, what)?;
                }
            }
            longest = longest.max(n);
            room = room.max(table);
        }
        try_grow(&mut self.scratch, longest, room, || {
            format!("step {t}: a sum over {longest} durations")
        })?;
        for (lane, dur) in self.lanes.iter_mut().zip(durations) {
            let n = dur.dmax().min(t + 1);
            let tab = if changed { 0 } else { lane.tab };
            if let Some(m) = Lane::table_target(tab, n, dur.dmax()) {
                lane.tabulate(dur, m, linear, !changed);
            }
        }
        Ok(())
    }

    /// Log kernel: `ln alpha_t` (scaled), `l_t`, `h_t`.
    fn normalise_log<T: DurationDistribution>(
        &mut self,
        durations: &[T],
    ) -> Result<(bool, f64), HsmmError> {
        for (i, (lane, dur)) in self.lanes.iter_mut().zip(durations).enumerate() {
            let n = self.window[i];
            self.log_alpha[i] = if lane.is_empty_window(n) {
                f64::NEG_INFINITY
            } else {
                lane.q + lane.log_window(dur, n).0
            };
        }
        let l = log_sum_exp(&self.log_alpha);
        self.check(l)?;
        let vanished = l == f64::NEG_INFINITY;
        if !vanished {
            for i in 0..self.k {
                self.log_h[i] = self.log_alpha[i] - l;
                self.h[i] = self.log_h[i].exp();
            }
        }
        Ok((vanished, l))
    }

    /// Linear kernel: the scaled alphas, `l_t`, `h_t`; a state whose linear
    /// sum is below [`RELIABLE`] is summed in log space, and so are its next
    /// sums until its linear one is expected to be reliable (in the LASA
    /// K = 12 tick, most states with mass hold it only at durations of
    /// tiny weight, step after step: their linear sums and histories would
    /// be kept for nothing).
    fn normalise_linear<T: DurationDistribution>(
        &mut self,
        durations: &[T],
    ) -> Result<(bool, f64), HsmmError> {
        let mut top = f64::NEG_INFINITY;
        let lanes = self.lanes.iter_mut().zip(durations).zip(&self.window);
        let sums = self.log_alpha.iter_mut().zip(&mut self.mant);
        for (((lane, dur), &n), (log_alpha, mant)) in lanes.zip(sums) {
            if lane.is_empty_window(n) {
                // No mass in the window: alpha is 0, nothing to sum.
                (*log_alpha, *mant) = (f64::NEG_INFINITY, 1.0);
                continue;
            }
            let linear = !lane.in_log;
            if linear {
                if n > lane.valid {
                    lane.rederive(n);
                }
                let dot = lane.linear_window(dur, n);
                if dot >= RELIABLE {
                    let (m, ln_2e) = split_exponent(dot);
                    let la = lane.q + lane.scale + lane.wmax + ln_2e;
                    (*log_alpha, *mant) = (la, m);
                    top = top.max(la);
                    continue;
                }
            }
            let (sum, e_top) = lane.log_window(dur, n);
            // The linear sum of the entries re-derived at their largest
            // would be `e^(sum - e_top - wmax)`, less what the cut drops.
            lane.in_log = sum - e_top - lane.wmax < LN_RELIABLE;
            if linear && !lane.in_log {
                // The linear sum failed for the history's scale, its entries
                // fallen far below it (under observations unlikely for the
                // state), not for their weights: re-derived at their own
                // scale, the next linear sums hold.
                lane.rederive(n);
            }
            let la = lane.q + sum;
            (*log_alpha, *mant) = (la, 1.0);
            top = top.max(la);
        }
        self.check(top)?;
        if top == f64::NEG_INFINITY {
            return Ok((true, top));
        }
        scaled_exp(&mut self.alpha, &self.log_alpha, &self.mant, top);
        let mut c = 0.0;
        for &a in &self.alpha {
            c += a;
        }
        for (h, &a) in self.h.iter_mut().zip(&self.alpha) {
            *h = a / c;
        }
        let l = top + c.ln();
        self.check(l)?;
        Ok((false, l))
    }

    fn check(&self, l: f64) -> Result<(), HsmmError> {
        if l.is_nan() || l == f64::INFINITY {
            return Err(HsmmError::NonFinite {
                what: format!("step {}: forward variable", self.t),
            });
        }
        Ok(())
    }

    /// Log kernel: `ln m^_{t,i} = LSE_j(ln h_j + ln a_{j,i})`.
    fn incoming_log(&mut self, i: usize) -> f64 {
        let k = self.k;
        let terms = &mut self.scratch[..k];
        for (j, term) in terms.iter_mut().enumerate() {
            *term = self.log_h[j] + self.log_in[i * k + j];
        }
        log_sum_exp(terms)
    }
}

/// A step's `h`, `ln alpha` and mantissas (see [`Recursion`]), which
/// [`incoming_linear`] reads.
struct Normalised<'a> {
    h: &'a [f64],
    log_alpha: &'a [f64],
    mant: &'a [f64],
}

/// Linear kernel: `e_{t,i} = off + ln m` for the state `i` whose incoming
/// transitions are `a_in` (`a_{j,i}`, non-zero at `preds`) and whose
/// running sum is `q`, from `m = sum_j h_j a_{j,i}` unless that is below
/// [`RELIABLE`] with a path that underflow may have hidden; then from the
/// alphas relative to the largest one entering i.
#[inline]
fn incoming_linear(
    now: &Normalised<'_>,
    a_in: &[f64],
    preds: &[usize],
    q: f64,
    l: f64,
) -> (f64, f64) {
    if preds.is_empty() {
        return (f64::NEG_INFINITY, 1.0);
    }
    let m = dot_at(now.h, a_in, preds);
    if m >= RELIABLE {
        return (l - q, m);
    }
    if let &[j] = preds {
        // The sum of `incoming_from_alphas` with one term, whose
        // exponential is `e^0 = 1`.
        let la = now.log_alpha[j];
        return match la > f64::NEG_INFINITY {
            true => (la - q, a_in[j] * now.mant[j]),
            false => (f64::NEG_INFINITY, 1.0),
        };
    }
    incoming_from_alphas(now, a_in, preds, q)
}

/// [`incoming_linear`] below [`RELIABLE`] with several predecessors: from
/// the alphas relative to the largest one entering i (apart, so that the
/// common case saves no registers for it).
#[cold]
#[inline(never)]
fn incoming_from_alphas(now: &Normalised<'_>, a_in: &[f64], preds: &[usize], q: f64) -> (f64, f64) {
    let open = || {
        preds
            .iter()
            .filter(|&&j| now.log_alpha[j] > f64::NEG_INFINITY)
    };
    let top = open()
        .map(|&j| now.log_alpha[j])
        .fold(f64::NEG_INFINITY, f64::max);
    if top == f64::NEG_INFINITY {
        return (f64::NEG_INFINITY, 1.0);
    }
    // alpha_j = mant_j e^{la_j}: m^ = e^{top - l} sum_j a_{j,i} mant_j e^{la_j - top}.
    let s: f64 = open()
        .map(|&j| a_in[j] * now.mant[j] * gauss::exp_nonpositive(now.log_alpha[j] - top))
        .sum();
    (top - q, s)
}

#[cfg(test)]
mod tests {
    /// The shortcut of `incoming_linear` for one predecessor takes `e^0 = 1`.
    #[test]
    fn exp_of_zero_is_one() {
        assert_eq!(gauss::exp_nonpositive(0.0).to_bits(), 1f64.to_bits());
    }
}
