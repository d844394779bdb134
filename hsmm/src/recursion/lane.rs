//! One state's part of the recursion of eq. (3): its history of entries
//! and its duration-weight tables ([`Lane`]), with the fallible buffer
//! growth every part of the recursion uses.
use super::{split_exponent, CUT, HEADROOM, MIN_SLOTS, MIN_TABLE};
use crate::simd::{dot, exp_above_cut, exp_shifted, fill_log, log_sum_exp_of_sums, rescale};
use crate::HsmmError;
use duration::DurationDistribution;

/// One state's part of the recursion: its past entries `e_{t-1,i},
/// e_{t-2,i}, ...` and its duration-weight tables.
///
/// The entries occupy slots `head..head + len` of the buffers, newest
/// first, so that the sum over d reads them forwards; a new entry goes to
/// `head - 1`, and when `head` reaches 0 the entries move to the end of the
/// buffer, which doubles first when it is less than twice their number
/// (at most `2 (keep + 1)` slots, so memory follows `min(steps, keep)`).
#[derive(Debug, Default)]
pub(super) struct Lane {
    /// Entry `e = off + ln m` (`m` = 1 where it was summed in log space;
    /// the log kernel keeps no `m`), so that a step takes no logarithm.
    pub(super) off: Vec<f64>,
    pub(super) m: Vec<f64>,
    /// `R = exp(e - scale)`, exact for the `valid` newest entries, of
    /// which those past the `live` newest are 0 (a history that decays
    /// fast, as under observations unlikely for the state, is summed over
    /// its few live entries).
    pub(super) lin: Vec<f64>,
    pub(super) head: usize,
    pub(super) len: usize,
    /// The entries that may still have `m != 1` are among the `fresh`
    /// newest and those at `older` (positions from the newest), so that
    /// [`Lane::log_entries`] reads no others.
    pub(super) fresh: usize,
    pub(super) older: std::ops::Range<usize>,
    pub(super) keep: usize,
    pub(super) scale: f64,
    pub(super) valid: usize,
    pub(super) live: usize,
    /// `q_{t,i}`.
    pub(super) q: f64,
    /// `ln N^D_{d,i}` at `d - 1` for `d <= filled_log` and `W_d = exp(ln
    /// N^D_{d,i} - wmax)` for `d <= filled_w` (the distribution of the
    /// last step; `wmax` the largest `ln N^D_{d,i}` for `d <= tab`). Only
    /// the entries a step reads are filled: a history that decays fast
    /// reads few, and re-conditioned durations refill from 0.
    pub(super) log_w: Vec<f64>,
    pub(super) w: Vec<f64>,
    pub(super) wmax: f64,
    pub(super) tab: usize,
    pub(super) filled_log: usize,
    pub(super) filled_w: usize,
    /// How many of the newest entries are `-inf` (no mass), so that a
    /// window of them is known empty without reading it (the states a run
    /// has not reached, or whose mass underflowed).
    pub(super) empty: usize,
    /// The last sum over d was taken in log space and the next one is
    /// expected to be too: the linear entries are not kept (`valid = 0`)
    /// until a linear sum is expected to be reliable again (linear kernel).
    pub(super) in_log: bool,
}

/// `clone_from` reuses the buffers (a predictor copied every control step).
impl Clone for Lane {
    fn clone(&self) -> Self {
        let mut l = Lane::default();
        l.clone_from(self);
        l
    }

    /// Copies only what a step can read (the held entries, the `valid`
    /// linear ones, the `tab` weights) into buffers of the same length.
    fn clone_from(&mut self, s: &Self) {
        let held = s.head..s.head + s.len;
        copy_part(&mut self.off, &s.off, held.clone());
        copy_part(&mut self.m, &s.m, held);
        copy_part(&mut self.lin, &s.lin, s.head..s.head + s.valid);
        self.head = s.head;
        self.len = s.len;
        self.fresh = s.fresh;
        self.older = s.older.clone();
        self.keep = s.keep;
        self.scale = s.scale;
        self.valid = s.valid;
        self.live = s.live;
        self.q = s.q;
        copy_part(&mut self.log_w, &s.log_w, 0..s.filled_log);
        copy_part(&mut self.w, &s.w, 0..s.filled_w);
        self.wmax = s.wmax;
        self.tab = s.tab;
        self.filled_log = s.filled_log;
        self.filled_w = s.filled_w;
        self.empty = s.empty;
        self.in_log = s.in_log;
    }
}

/// `dst = src` where only `src[part]` matters: that part alone when the
/// lengths agree (no allocation, no copy of dead slots), else all of it.
pub(super) fn copy_part(dst: &mut Vec<f64>, src: &[f64], part: std::ops::Range<usize>) {
    if dst.len() == src.len() {
        dst[part.clone()].copy_from_slice(&src[part]);
    } else {
        dst.clear();
        dst.extend_from_slice(src);
    }
}

/// A zeroed buffer of `n` values, or an error naming what did not fit.
pub(super) fn try_zeros(n: usize, what: impl Fn() -> String) -> Result<Vec<f64>, HsmmError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n)
        .map_err(|_| HsmmError::Length(format!("{} does not fit in memory", what())))?;
    v.resize(n, 0.0);
    Ok(v)
}

/// Grows `v` to at least `max(n, room)` values (fallibly; all of them in
/// use, so that a clone, as a predictor's `clone_from`, has the same room).
#[inline]
pub(super) fn try_grow(
    v: &mut Vec<f64>,
    n: usize,
    room: usize,
    what: impl Fn() -> String,
) -> Result<(), HsmmError> {
    let n = room.max(n);
    if v.len() < n {
        grow_to(v, n, &what)?;
    }
    Ok(())
}

/// [`try_grow`]'s growth, out of the line of its check (which a step with
/// changed durations makes for every table).
#[cold]
#[inline(never)]
pub(super) fn grow_to(
    v: &mut Vec<f64>,
    n: usize,
    what: &dyn Fn() -> String,
) -> Result<(), HsmmError> {
    v.try_reserve_exact(n - v.len())
        .map_err(|_| HsmmError::Length(format!("{} does not fit in memory", what())))?;
    v.resize(n, 0.0);
    Ok(())
}

impl Lane {
    /// A history holding `e_{-1} = ln p` (the prior of eq. 3).
    pub(super) fn new(p: f64, keep: usize, linear: bool) -> Self {
        let head = MIN_SLOTS - 1;
        let buffer = |x: f64, used: bool| {
            let mut v = if used {
                vec![0.0; MIN_SLOTS]
            } else {
                Vec::new()
            };
            if used {
                v[head] = x;
            }
            v
        };
        Lane {
            off: buffer(p.ln(), true),
            m: buffer(1.0, linear),
            lin: buffer(if p >= CUT { p } else { 0.0 }, linear),
            head,
            len: 1,
            keep,
            valid: 1,
            live: 1,
            empty: usize::from(p == 0.0),
            ..Lane::default()
        }
    }

    /// Puts the `n` newest entries in log space: `ln m` folded into `off`
    /// (once per entry, and only for the sums that need them; only those
    /// of `fresh` and `older` can need it).
    #[inline]
    pub(super) fn log_entries(&mut self, n: usize) {
        if self.fresh > 0 || self.older.start < n.min(self.older.end) {
            self.fold_entries(n);
        }
    }

    /// [`Lane::log_entries`] where some entry may need it.
    #[inline(never)]
    pub(super) fn fold_entries(&mut self, n: usize) {
        let (front, back) = (
            0..n.min(self.fresh),
            self.older.start.min(n)..self.older.end.min(n),
        );
        for part in [front, back] {
            self.fold(part);
        }
        self.older = match self.fresh > n {
            // Entries n..fresh stay as they are, beside (or among) those
            // of `older` from n on.
            true => n..self.fresh.max(self.older.end),
            false => self.older.start.max(n).min(self.older.end)..self.older.end,
        };
        self.fresh = 0;
    }

    /// `ln m` folded into `off` for the entries at `part` (positions from
    /// the newest) where `m != 1`.
    pub(super) fn fold(&mut self, part: std::ops::Range<usize>) {
        let held = self.head + part.start..self.head + part.end;
        if let Some(m) = self.m.get_mut(held.clone()) {
            for (o, m) in self.off[held].iter_mut().zip(m) {
                if *m != 1.0 {
                    *o += m.ln();
                    *m = 1.0;
                }
            }
        }
    }

    /// Makes room for one more entry (`head >= 1`), keeping every entry,
    /// in buffers of at least `at_least` slots (at most `2 (keep + 1)`).
    pub(super) fn make_room(
        &mut self,
        at_least: usize,
        what: impl Fn() -> String,
    ) -> Result<(), HsmmError> {
        let slots = self.off.len();
        let cap = self.keep.saturating_add(1).saturating_mul(2);
        let at_least = at_least.min(cap);
        if self.head > 0 && slots >= at_least {
            return Ok(());
        }
        let n = self.len;
        let wanted = n.saturating_add(1).saturating_mul(2).min(cap);
        let to = if self.head > 0 || slots >= wanted {
            slots
        } else {
            slots.saturating_mul(2).max(wanted).max(MIN_SLOTS).min(cap)
        }
        .max(at_least);
        let what = || format!("{}: a history of {to} steps", what());
        let held = self.head..self.head + n;
        for buf in [&mut self.off, &mut self.m, &mut self.lin] {
            if buf.is_empty() {
                continue;
            }
            if to > slots {
                let mut grown = try_zeros(to, what)?;
                grown[to - n..].copy_from_slice(&buf[held.clone()]);
                *buf = grown;
            } else {
                buf.copy_within(held.clone(), to - n);
            }
        }
        self.head = to - n;
        Ok(())
    }

    /// Takes the slot of a new newest entry (after [`Lane::make_room`]).
    #[inline]
    pub(super) fn advance_head(&mut self) -> usize {
        self.head -= 1;
        self.empty = self.empty.saturating_add(1).min(self.len + 1);
        self.len = (self.len + 1).min(self.keep);
        self.fresh = (self.fresh + 1).min(self.len);
        self.older = (self.older.start + 1).min(self.len)..(self.older.end + 1).min(self.len);
        self.head
    }

    /// The table size that covers `n` durations of a distribution whose
    /// tables hold `tab` entries: `None` if they suffice.
    pub(super) fn table_target(tab: usize, n: usize, dmax: usize) -> Option<usize> {
        (n > tab).then(|| dmax.min(n.max(2 * tab).max(MIN_TABLE)))
    }

    /// Sets the tables up for `m` durations of `dur` (room already
    /// reserved), keeping the log weights filled so far when `dur` is the
    /// distribution they came from (`same`); the entries are filled as
    /// steps read them ([`Lane::weights`], [`Lane::log_weights`]).
    pub(super) fn tabulate<T: DurationDistribution>(
        &mut self,
        dur: &T,
        m: usize,
        linear: bool,
        same: bool,
    ) {
        self.tab = m;
        if !same {
            self.filled_log = 0;
        }
        self.filled_w = 0;
        if linear {
            let top = dur.max_log_weight(m);
            self.wmax = if top.is_finite() { top } else { 0.0 };
        }
    }

    /// Entries are filled in runs of this many (fewer calls as a history
    /// grows by one a step).
    const FILL_RUN: usize = 4;

    /// `ln N^D_d` for `d <= n` (`n <= tab`), filled where missing.
    pub(super) fn log_weights<T: DurationDistribution>(&mut self, dur: &T, n: usize) -> &[f64] {
        if n > self.filled_log {
            let to = n.next_multiple_of(Self::FILL_RUN).min(self.tab);
            fill_log(dur, self.filled_log, &mut self.log_w[self.filled_log..to]);
            self.filled_log = to;
        }
        &self.log_w[..n]
    }

    /// `W_d` for `d <= n` (`n <= tab`), filled where missing.
    pub(super) fn weights<T: DurationDistribution>(&mut self, dur: &T, n: usize) -> &[f64] {
        if n > self.filled_w {
            let to = n.next_multiple_of(Self::FILL_RUN).min(self.tab);
            let from = self.filled_w;
            self.log_weights(dur, to);
            exp_shifted(&mut self.w[from..to], &self.log_w[from..to], self.wmax);
            self.filled_w = to;
        }
        &self.w[..n]
    }

    /// Folds `q` back into the history (its scale, in linear space).
    pub(super) fn rebase(&mut self) {
        let shift = self.q;
        let held = self.head..self.head + self.len;
        for v in &mut self.off[held.clone()] {
            *v += shift;
        }
        self.q = 0.0;
        if shift == f64::NEG_INFINITY {
            self.empty = self.len;
        }
        if !self.lin.is_empty() {
            self.scale += shift;
            if !self.scale.is_finite() {
                // ln N = -inf: every entry is now 0.
                self.lin[held].fill(0.0);
                self.scale = 0.0;
                self.live = 0;
            }
        }
    }

    /// `LSE_{d=1..n}(e_{t-d} + ln N^D_d)` (`dur`: this step's distribution),
    /// and the largest of those entries.
    pub(super) fn log_window<T: DurationDistribution>(&mut self, dur: &T, n: usize) -> (f64, f64) {
        self.log_entries(n);
        self.log_weights(dur, n);
        log_sum_exp_of_sums(&self.off[self.head..self.head + n], &self.log_w[..n])
    }

    /// `sum_{d=1..n} R_{t-d} W_d` (for `n <= valid`).
    pub(super) fn linear_window<T: DurationDistribution>(&mut self, dur: &T, n: usize) -> f64 {
        let n = n.min(self.live);
        self.weights(dur, n);
        dot(&self.lin[self.head..self.head + n], &self.w[..n])
    }

    /// Sets `live` to `n` less the zeros at the old end of those entries.
    pub(super) fn trim(&mut self, n: usize) {
        let r = &self.lin[self.head..self.head + n];
        self.live = r.iter().rposition(|&x| x != 0.0).map_or(0, |p| p + 1);
    }

    /// Re-derives the `n` newest linear entries from the log ones, scaled
    /// by their largest.
    pub(super) fn rederive(&mut self, n: usize) {
        self.log_entries(n);
        let e = &self.off[self.head..self.head + n];
        let top = e.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let top = if top.is_finite() { top } else { self.scale };
        for (r, &e) in self.lin[self.head..self.head + n].iter_mut().zip(e) {
            *r = exp_above_cut(e - top);
        }
        self.scale = top;
        self.valid = n;
        self.trim(n);
    }

    /// Log kernel: writes `e` as the newest entry.
    pub(super) fn push_log(&mut self, e: f64) {
        let s = self.advance_head();
        self.off[s] = e;
        if e > f64::NEG_INFINITY {
            self.empty = 0;
        }
    }

    /// Whether the `n` newest entries are all `-inf` (known without
    /// reading them).
    #[inline]
    pub(super) fn is_empty_window(&self, n: usize) -> bool {
        self.empty >= n
    }

    /// Linear kernel: writes `e = off + ln m` as the newest entry
    /// (`window`: the entries this step read; `x`: its linear form by
    /// [`linear_entries`], infinity where the scale does not hold it).
    #[inline]
    pub(super) fn push_linear(&mut self, off: f64, m: f64, x: f64, window: usize) {
        let s = self.advance_head();
        // e = off + ln m (m >= 0): -inf where either says so.
        if off > f64::NEG_INFINITY && m > 0.0 {
            self.empty = 0;
        }
        if m == 1.0 && self.fresh == 1 {
            // The one entry that may need a fold has none.
            self.fresh = 0;
        }
        self.off[s] = off;
        self.m[s] = m;
        if self.in_log {
            // Re-derived when the sums leave log space.
            (self.valid, self.live) = (0, 0);
            return;
        }
        self.lin[s] = if x <= 1.0 {
            x
        } else {
            self.large_entry(off, m, window)
        };
        self.valid = (self.valid + 1).min(self.len);
        self.live = (self.live + 1).min(self.valid);
    }

    /// The linear form of a new entry `e = off + ln m` (at `head`) that the
    /// scale does not hold, after rescaling the history if need be (apart
    /// from [`Lane::push_linear`], whose common case then saves no
    /// registers for it).
    #[inline(never)]
    pub(super) fn large_entry(&mut self, off: f64, m: f64, window: usize) -> f64 {
        let s = self.head;
        // e = y + ln(mant), ln(mant) in [0, ln 2): no logarithm taken.
        let (mant, ln_2e) = if m >= f64::MIN_POSITIVE {
            split_exponent(m)
        } else {
            (1.0, m.ln())
        };
        let y = off + ln_2e;
        if y + std::f64::consts::LN_2 > self.scale {
            // Rescale the entries the next step can read (the window of
            // this one; older ones are re-derived if a longer dmax
            // needs them), the new one to at most e^-HEADROOM.
            let scale = y + std::f64::consts::LN_2 + HEADROOM;
            let factor = exp_above_cut(self.scale - scale);
            let keep = self.valid.min(window);
            self.valid = keep;
            let live = &mut self.lin[s + 1..s + 1 + self.live.min(keep)];
            // Entries that would fall below the cut are zeroed before
            // the product, which then never underflows.
            self.live = rescale(live, CUT / factor, factor);
            self.scale = scale;
        }
        mant * exp_above_cut(y - self.scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_buffer_that_cannot_grow_is_an_error() {
        let e = try_zeros(usize::MAX / 4, || "a history of many steps".into()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a history of many steps does not fit in memory"
        );
        let mut v = vec![0.0; 3];
        assert!(try_grow(&mut v, usize::MAX / 4, 0, || "x".into()).is_err());
        assert!(try_grow(&mut v, 3, usize::MAX / 4, || "x".into()).is_err());
        assert_eq!(v.len(), 3);
    }
}
