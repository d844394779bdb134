//! The forward variable of the HSMM, eq. (2)-(3) as conventions section 3 states
//! it: the recursion itself (`Recursion::advance`) and the batch API
//! ([`forward`], [`forward_rows`]), which is the online [`Filter`] run T times.
use crate::error::check_row;
use crate::filter::{Filter, TermBudget, HISTORY_FACTOR, MIN_HISTORY};
use crate::simd::{
    dot, dot_at, exp_above_cut, exp_shifted, fill_log, linear_entries, log_sum_exp_of_sums,
    rescale, scaled_exp, CUT,
};
use crate::{Emission, Hsmm, HsmmError};
use duration::{DurationDistribution, DurationModel, MAX_DMAX};
use gauss::log_sum_exp;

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
    forward_each(model, observations, inputs, steps, &mut |_, _| {})
}

/// [`forward`], handing `h_t` to `each(t, h_t)` as soon as step `t` is
/// computed (to write or stream the rows while the run goes on). When the
/// history must be enlarged midway, the run starts again from step 0 and
/// `each` sees `t = 0` again: what it kept of the abandoned run is to be
/// dropped. On an error, the rows handed over are not a result.
///
/// # Errors
/// Those of [`forward`].
pub fn forward_each<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    observations: Option<&[Vec<f64>]>,
    inputs: Inputs<'_>,
    steps: usize,
    each: &mut dyn FnMut(usize, &[f64]),
) -> Result<StateProbabilities, HsmmError> {
    let rows = observations.map(TableRows);
    let rows = rows.as_ref().map(|r| r as &dyn ObservationRows);
    forward_from(model, rows, inputs, steps, u64::MAX, each)
}

/// Observation rows that a batch run reads in order, by index
/// ([`forward_rows_from`]), such as rows still arriving from a file parsed
/// alongside the run (a table in memory goes to [`forward_rows_each`]).
pub trait ObservationRows {
    /// Number of rows (the steps they set).
    fn len(&self) -> usize;

    /// Whether there is no row.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row `t` (`t < len()`), waiting for it if it is still to come; `None`
    /// when it cannot be had (its source failed), which stops the run with
    /// [`HsmmError::Length`].
    fn row(&self, t: usize) -> Option<&[f64]>;
}

/// The rows of a table in memory as [`ObservationRows`].
#[derive(Debug, Clone, Copy)]
pub struct TableRows<'a>(pub &'a [Vec<f64>]);

impl ObservationRows for TableRows<'_> {
    fn len(&self) -> usize {
        self.0.len()
    }

    fn row(&self, t: usize) -> Option<&[f64]> {
        self.0.get(t).map(Vec::as_slice)
    }
}

fn forward_from<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    observations: Option<&dyn ObservationRows>,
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
    observations: Option<&dyn ObservationRows>,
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
        let obs = match observations {
            Some(o) => Some(o.row(t).ok_or_else(|| {
                HsmmError::Length(format!("observation row {t} could not be read"))
            })?),
            None => None,
        };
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

/// `adhsmm forward` (conventions section 8): `h_t` for every step, from the rows of
/// an observation table, an input table and a step count, any of them
/// optional.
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
/// [`HsmmError::Dimension`] for rows of the wrong width; those of [`forward`].
pub fn forward_rows<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    observations: Option<&[Vec<f64>]>,
    inputs: Option<&[Vec<f64>]>,
    steps: Option<usize>,
) -> Result<StateProbabilities, HsmmError> {
    forward_rows_each(model, observations, inputs, steps, &mut |_, _| {})
}

/// [`forward_rows`], handing each `h_t` to `each` as [`forward_each`] does.
///
/// # Errors
/// Those of [`forward_rows`].
pub fn forward_rows_each<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    observations: Option<&[Vec<f64>]>,
    inputs: Option<&[Vec<f64>]>,
    steps: Option<usize>,
    each: &mut dyn FnMut(usize, &[f64]),
) -> Result<StateProbabilities, HsmmError> {
    let rows = observations.map(TableRows);
    let rows = rows.as_ref().map(|r| r as &dyn ObservationRows);
    forward_rows_from(model, rows, inputs, steps, each)
}

/// [`forward_rows_each`] over any [`ObservationRows`]: the rows are read in
/// order as the run reaches them, so that they may still be arriving.
///
/// # Errors
/// Those of [`forward_rows`]; [`HsmmError::Length`] when a row cannot be
/// had.
pub fn forward_rows_from<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    observations: Option<&dyn ObservationRows>,
    inputs: Option<&[Vec<f64>]>,
    steps: Option<usize>,
    each: &mut dyn FnMut(usize, &[f64]),
) -> Result<StateProbabilities, HsmmError> {
    forward_rows_within(model, observations, inputs, steps, u64::MAX, each)
}

/// [`forward_rows_from`], stopped with [`HsmmError::WorkBudget`] once the
/// duration terms of eq. (3) summed over the steps run, `sum_t sum_i
/// min(dmax_i, t + 1)`, pass `max_terms`, as
/// [`crate::reproduction_states_within`] does (a huge `dmax` cannot run
/// for hours).
///
/// # Errors
/// Those of [`forward_rows_from`], and [`HsmmError::WorkBudget`].
pub fn forward_rows_within<E: Emission, D: DurationModel>(
    model: &Hsmm<E, D>,
    observations: Option<&dyn ObservationRows>,
    inputs: Option<&[Vec<f64>]>,
    steps: Option<usize>,
    max_terms: u64,
    each: &mut dyn FnMut(usize, &[f64]),
) -> Result<StateProbabilities, HsmmError> {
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

/// Magnitude above which a state's running log-emission sum is folded back
/// into its history, so that long runs keep full precision.
const REBASE: f64 = 4096.0;
/// A linear sum (over d, or over the incoming transitions) below this
/// (`2^-400`) may owe its value to terms lost to [`CUT`] (each below
/// `2 K CUT`, so at most `dmax 2K 2^-111` of it): it is then redone in log
/// space, so that underflow never reads as a vanished forward variable.
const RELIABLE: f64 = f64::from_bits((1023 - 400) << 52);
/// An entry of a linear history that would exceed 1 rescales the history so
/// that it becomes `e^-HEADROOM` (rescaling is then rare).
const HEADROOM: f64 = 32.0;
/// A log-space fallback re-derives a linear history whose largest entry in
/// the window is below `e^-STALE_SCALE`.
const STALE_SCALE: f64 = 64.0;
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

/// One state's part of the recursion: its past entries `e_{t-1,i},
/// e_{t-2,i}, ...` and its duration-weight tables.
///
/// The entries occupy slots `head..head + len` of the buffers, newest
/// first, so that the sum over d reads them forwards; a new entry goes to
/// `head - 1`, and when `head` reaches 0 the entries move to the end of the
/// buffer, which doubles first when it is less than twice their number
/// (at most `2 (keep + 1)` slots, so memory follows `min(steps, keep)`).
#[derive(Debug, Default)]
struct Lane {
    /// Entry `e = off + ln m` (`m` = 1 where it was summed in log space;
    /// the log kernel keeps no `m`), so that a step takes no logarithm.
    off: Vec<f64>,
    m: Vec<f64>,
    /// `R = exp(e - scale)`, exact for the `valid` newest entries, of
    /// which those past the `live` newest are 0 (a history that decays
    /// fast, as under observations unlikely for the state, is summed over
    /// its few live entries).
    lin: Vec<f64>,
    head: usize,
    len: usize,
    /// The entries that may still have `m != 1` are among the `fresh`
    /// newest and those at `older` (positions from the newest), so that
    /// [`Lane::log_entries`] reads no others.
    fresh: usize,
    older: std::ops::Range<usize>,
    keep: usize,
    scale: f64,
    valid: usize,
    live: usize,
    /// `q_{t,i}`.
    q: f64,
    /// `ln N^D_{d,i}` at `d - 1` for `d <= filled_log` and `W_d = exp(ln
    /// N^D_{d,i} - wmax)` for `d <= filled_w` (the distribution of the
    /// last step; `wmax` the largest `ln N^D_{d,i}` for `d <= tab`). Only
    /// the entries a step reads are filled: a history that decays fast
    /// reads few, and re-conditioned durations refill from 0.
    log_w: Vec<f64>,
    w: Vec<f64>,
    wmax: f64,
    tab: usize,
    filled_log: usize,
    filled_w: usize,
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
    }
}

/// `dst = src` where only `src[part]` matters: that part alone when the
/// lengths agree (no allocation, no copy of dead slots), else all of it.
fn copy_part(dst: &mut Vec<f64>, src: &[f64], part: std::ops::Range<usize>) {
    if dst.len() == src.len() {
        dst[part.clone()].copy_from_slice(&src[part]);
    } else {
        dst.clear();
        dst.extend_from_slice(src);
    }
}

/// A zeroed buffer of `n` values, or an error naming what did not fit.
fn try_zeros(n: usize, what: impl Fn() -> String) -> Result<Vec<f64>, HsmmError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n)
        .map_err(|_| HsmmError::Length(format!("{} does not fit in memory", what())))?;
    v.resize(n, 0.0);
    Ok(v)
}

/// Grows `v` to at least `max(n, room)` values (fallibly; all of them in
/// use, so that a clone, as a predictor's `clone_from`, has the same room).
#[inline]
fn try_grow(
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
fn grow_to(v: &mut Vec<f64>, n: usize, what: &dyn Fn() -> String) -> Result<(), HsmmError> {
    v.try_reserve_exact(n - v.len())
        .map_err(|_| HsmmError::Length(format!("{} does not fit in memory", what())))?;
    v.resize(n, 0.0);
    Ok(())
}

impl Lane {
    /// A history holding `e_{-1} = ln p` (the prior of eq. 3).
    fn new(p: f64, keep: usize, linear: bool) -> Self {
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
            ..Lane::default()
        }
    }

    /// Puts the `n` newest entries in log space: `ln m` folded into `off`
    /// (once per entry, and only for the sums that need them; only those
    /// of `fresh` and `older` can need it).
    #[inline]
    fn log_entries(&mut self, n: usize) {
        if self.fresh > 0 || self.older.start < n.min(self.older.end) {
            self.fold_entries(n);
        }
    }

    /// [`Lane::log_entries`] where some entry may need it.
    #[inline(never)]
    fn fold_entries(&mut self, n: usize) {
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
    fn fold(&mut self, part: std::ops::Range<usize>) {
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
    fn make_room(&mut self, at_least: usize, what: impl Fn() -> String) -> Result<(), HsmmError> {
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
    fn advance_head(&mut self) -> usize {
        self.head -= 1;
        self.len = (self.len + 1).min(self.keep);
        self.fresh = (self.fresh + 1).min(self.len);
        self.older = (self.older.start + 1).min(self.len)..(self.older.end + 1).min(self.len);
        self.head
    }

    /// The table size that covers `n` durations of a distribution whose
    /// tables hold `tab` entries: `None` if they suffice.
    fn table_target(tab: usize, n: usize, dmax: usize) -> Option<usize> {
        (n > tab).then(|| dmax.min(n.max(2 * tab).max(MIN_TABLE)))
    }

    /// Sets the tables up for `m` durations of `dur` (room already
    /// reserved), keeping the log weights filled so far when `dur` is the
    /// distribution they came from (`same`); the entries are filled as
    /// steps read them ([`Lane::weights`], [`Lane::log_weights`]).
    fn tabulate<T: DurationDistribution>(&mut self, dur: &T, m: usize, linear: bool, same: bool) {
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
    fn log_weights<T: DurationDistribution>(&mut self, dur: &T, n: usize) -> &[f64] {
        if n > self.filled_log {
            let to = n.next_multiple_of(Self::FILL_RUN).min(self.tab);
            fill_log(dur, self.filled_log, &mut self.log_w[self.filled_log..to]);
            self.filled_log = to;
        }
        &self.log_w[..n]
    }

    /// `W_d` for `d <= n` (`n <= tab`), filled where missing.
    fn weights<T: DurationDistribution>(&mut self, dur: &T, n: usize) -> &[f64] {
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
    fn rebase(&mut self) {
        let shift = self.q;
        let held = self.head..self.head + self.len;
        for v in &mut self.off[held.clone()] {
            *v += shift;
        }
        self.q = 0.0;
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

    /// `LSE_{d=1..n}(e_{t-d} + ln N^D_d)` (`dur`: this step's distribution).
    fn log_window<T: DurationDistribution>(&mut self, dur: &T, n: usize) -> f64 {
        self.log_entries(n);
        self.log_weights(dur, n);
        log_sum_exp_of_sums(&self.off[self.head..self.head + n], &self.log_w[..n])
    }

    /// `sum_{d=1..n} R_{t-d} W_d` (for `n <= valid`).
    fn linear_window<T: DurationDistribution>(&mut self, dur: &T, n: usize) -> f64 {
        let n = n.min(self.live);
        self.weights(dur, n);
        dot(&self.lin[self.head..self.head + n], &self.w[..n])
    }

    /// Sets `live` to `n` less the zeros at the old end of those entries.
    fn trim(&mut self, n: usize) {
        let r = &self.lin[self.head..self.head + n];
        self.live = r.iter().rposition(|&x| x != 0.0).map_or(0, |p| p + 1);
    }

    /// Re-derives the `n` newest linear entries from the log ones, scaled
    /// by their largest.
    fn rederive(&mut self, n: usize) {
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
    fn push_log(&mut self, e: f64) {
        let s = self.advance_head();
        self.off[s] = e;
    }

    /// Linear kernel: writes `e = off + ln m` as the newest entry
    /// (`window`: the entries this step read; `x`: its linear form by
    /// [`linear_entries`], infinity where the scale does not hold it).
    #[inline]
    fn push_linear(&mut self, off: f64, m: f64, x: f64, window: usize) {
        let s = self.advance_head();
        if m == 1.0 && self.fresh == 1 {
            // The one entry that may need a fold has none.
            self.fresh = 0;
        }
        self.off[s] = off;
        self.m[s] = m;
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
    fn large_entry(&mut self, off: f64, m: f64, window: usize) -> f64 {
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
fn split_exponent(x: f64) -> (f64, f64) {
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

    /// The last `h_t` (the prior before step 0).
    pub(crate) fn h(&self) -> &[f64] {
        &self.h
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
            self.log_alpha[i] = lane.q + lane.log_window(dur, self.window[i]);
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
    /// sum is below [`RELIABLE`] is summed in log space.
    fn normalise_linear<T: DurationDistribution>(
        &mut self,
        durations: &[T],
    ) -> Result<(bool, f64), HsmmError> {
        let mut top = f64::NEG_INFINITY;
        let lanes = self.lanes.iter_mut().zip(durations).zip(&self.window);
        let sums = self.log_alpha.iter_mut().zip(&mut self.mant);
        for (((lane, dur), &n), (log_alpha, mant)) in lanes.zip(sums) {
            if n > lane.valid {
                lane.rederive(n);
            }
            let dot = lane.linear_window(dur, n);
            let la = if dot >= RELIABLE {
                let (m, ln_2e) = split_exponent(dot);
                *mant = m;
                lane.q + lane.scale + lane.wmax + ln_2e
            } else {
                let la = lane.q + lane.log_window(dur, n);
                if la > f64::NEG_INFINITY && la - lane.q - lane.wmax < lane.scale - STALE_SCALE {
                    lane.rederive(n);
                }
                *mant = 1.0;
                la
            };
            *log_alpha = la;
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

    /// The shortcut of `incoming_linear` for one predecessor takes `e^0 = 1`.
    #[test]
    fn exp_of_zero_is_one() {
        assert_eq!(gauss::exp_nonpositive(0.0).to_bits(), 1f64.to_bits());
    }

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
