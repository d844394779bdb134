//! The forward variable of the HSMM, eq. (2)-(3) as conventions section 3 states
//! it: the recursion itself (`Recursion::advance`) and the batch API
//! ([`forward`], [`forward_rows`]), which is the online [`Filter`] run T times.
use crate::error::check_row;
use crate::filter::Filter;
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
    if let Some(obs) = observations {
        if obs.len() < steps {
            return Err(HsmmError::Length(format!(
                "{steps} steps asked but only {} observation rows",
                obs.len()
            )));
        }
    }
    match run(Filter::new(model), observations, inputs, steps) {
        Err(HsmmError::HistoryExceeded { .. }) => {
            let history = steps.min(MAX_DMAX as usize);
            run(
                Filter::with_history(model, history)?,
                observations,
                inputs,
                steps,
            )
        }
        other => other,
    }
}

fn run<E: Emission, D: DurationModel>(
    mut filter: Filter<'_, E, D>,
    observations: Option<&[Vec<f64>]>,
    inputs: Inputs<'_>,
    steps: usize,
) -> Result<StateProbabilities, HsmmError> {
    let k = filter.num_states();
    let mut data = Vec::new();
    data.try_reserve_exact(steps.saturating_mul(k))
        .map_err(|_| HsmmError::Length(format!("{steps} steps do not fit in memory")))?;
    for t in 0..steps {
        let obs = observations.map(|o| o[t].as_slice());
        let step = filter.step(obs, inputs.at(t))?;
        if step.vanished {
            return Err(HsmmError::Vanished { step: t });
        }
        data.extend_from_slice(step.h);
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
    forward(model, observations, u, t)
}

/// Magnitude above which a state's running log-emission sum is folded back
/// into its history, so that long runs keep full precision.
const REBASE: f64 = 4096.0;
/// A linear sum (over d, or over the incoming transitions) below this may
/// owe its value to terms lost to underflow (each below `f64::MIN_POSITIVE`):
/// it is then redone in log space, so that underflow never reads as a
/// vanished forward variable.
const RELIABLE: f64 = 1e-280;
/// An entry of a linear history that would exceed 1 rescales the history so
/// that it becomes `e^-HEADROOM` (rescaling is then rare).
const HEADROOM: f64 = 32.0;
/// A log-space fallback re-derives a linear history whose largest entry in
/// the window is below `e^-STALE_SCALE`.
const STALE_SCALE: f64 = 64.0;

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
/// Memory: the history of state i is a ring of `history[i]` entries, newest
/// first (`e_{t-d}` at `(pos(t) + d - 1) % history[i]`). Per step:
/// O(K^2 + sum_i dmax_i) work, no allocation.
#[derive(Debug)]
pub(crate) struct Recursion {
    kernel: Kernel,
    k: usize,
    t: usize,
    history: Vec<usize>,
    /// State i's entries in the flat buffers start at `offset[i]`.
    offset: Vec<usize>,
    /// `e` (log space).
    log_ring: Vec<f64>,
    /// `R = exp(e - scale[i])`, exact for the `valid[i]` newest entries.
    ring: Vec<f64>,
    scale: Vec<f64>,
    valid: Vec<usize>,
    q: Vec<f64>,
    l_prev: f64,
    /// `ln N^D_{d,i}` at `offset[i] + d - 1`, for `d <= min(dmax_i, history[i])`.
    log_weights: Vec<f64>,
    /// `exp(ln N^D_{d,i} - wmax[i])`.
    weights: Vec<f64>,
    wmax: Vec<f64>,
    stale: bool,
    /// `log_in[i * k + j] = ln a_{j,i}`, `lin_in[i * k + j] = a_{j,i}`.
    log_in: Vec<f64>,
    lin_in: Vec<f64>,
    /// Whether state i has an incoming transition.
    entered: Vec<bool>,
    /// Per step: `ln alpha` (exact where `exact[i]`, else up to `ln mant`,
    /// the linear sum being `mant 2^e`) and the scaled alphas.
    log_alpha: Vec<f64>,
    exact: Vec<bool>,
    mant: Vec<f64>,
    alpha: Vec<f64>,
    log_h: Vec<f64>,
    h: Vec<f64>,
    scratch: Vec<f64>,
}

/// `clone_from` reuses the buffers, so that a predictor copied from a
/// running filter every control step allocates nothing.
impl Clone for Recursion {
    fn clone(&self) -> Self {
        let mut r = Recursion {
            kernel: self.kernel,
            k: 0,
            t: 0,
            history: Vec::new(),
            offset: Vec::new(),
            log_ring: Vec::new(),
            ring: Vec::new(),
            scale: Vec::new(),
            valid: Vec::new(),
            q: Vec::new(),
            l_prev: 0.0,
            log_weights: Vec::new(),
            weights: Vec::new(),
            wmax: Vec::new(),
            stale: true,
            log_in: Vec::new(),
            lin_in: Vec::new(),
            entered: Vec::new(),
            log_alpha: Vec::new(),
            exact: Vec::new(),
            mant: Vec::new(),
            alpha: Vec::new(),
            log_h: Vec::new(),
            h: Vec::new(),
            scratch: Vec::new(),
        };
        r.clone_from(self);
        r
    }

    fn clone_from(&mut self, s: &Self) {
        self.kernel = s.kernel;
        self.k = s.k;
        self.t = s.t;
        self.history.clone_from(&s.history);
        self.offset.clone_from(&s.offset);
        self.log_ring.clone_from(&s.log_ring);
        self.ring.clone_from(&s.ring);
        self.scale.clone_from(&s.scale);
        self.valid.clone_from(&s.valid);
        self.q.clone_from(&s.q);
        self.l_prev = s.l_prev;
        self.log_weights.clone_from(&s.log_weights);
        self.weights.clone_from(&s.weights);
        self.wmax.clone_from(&s.wmax);
        self.stale = s.stale;
        self.log_in.clone_from(&s.log_in);
        self.lin_in.clone_from(&s.lin_in);
        self.entered.clone_from(&s.entered);
        self.log_alpha.clone_from(&s.log_alpha);
        self.exact.clone_from(&s.exact);
        self.mant.clone_from(&s.mant);
        self.alpha.clone_from(&s.alpha);
        self.log_h.clone_from(&s.log_h);
        self.h.clone_from(&s.h);
        self.scratch.clone_from(&s.scratch);
    }
}

/// `sum_j a_j b_j` over equal-length slices, in independent lanes so that
/// it vectorises.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    const LANES: usize = 8;
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0; LANES];
    for (x, y) in ca.zip(cb) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    acc.iter().sum::<f64>() + tail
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

/// Ring position of the newest entry at step `t` (entries are written
/// backwards, so that increasing d reads increasing positions).
fn newest(t: usize, hist: usize) -> usize {
    (hist - t % hist) % hist
}

impl Recursion {
    /// A recursion before step 0, keeping `history[i]` past steps for
    /// state `i` (one entry per state).
    pub(crate) fn new(
        kernel: Kernel,
        prior: &[f64],
        transition: &[Vec<f64>],
        history: &[usize],
    ) -> Result<Self, HsmmError> {
        let k = prior.len();
        let history: Vec<usize> = (0..k)
            .map(|i| history.get(i).copied().unwrap_or(1).max(1))
            .collect();
        let mut offset = Vec::with_capacity(k);
        let mut total = 0usize;
        for &h in &history {
            offset.push(total);
            total = total
                .checked_add(h)
                .ok_or_else(|| HsmmError::Length(format!("a history of {h} steps does not fit")))?;
        }
        let buffer = |fill: f64| -> Result<Vec<f64>, HsmmError> {
            let mut v = Vec::new();
            v.try_reserve_exact(total).map_err(|_| {
                HsmmError::Length(format!("histories of {total} steps in all do not fit"))
            })?;
            v.resize(total, fill);
            Ok(v)
        };
        let mut log_ring = buffer(f64::NEG_INFINITY)?;
        let linear = kernel == Kernel::Linear;
        let mut ring = if linear { buffer(0.0)? } else { Vec::new() };
        for (i, &p) in prior.iter().enumerate() {
            log_ring[offset[i]] = p.ln();
            if linear {
                ring[offset[i]] = p;
            }
        }
        let mut log_in = vec![f64::NEG_INFINITY; k * k];
        let mut lin_in = vec![0.0; k * k];
        let mut entered = vec![false; k];
        for (j, row) in transition.iter().enumerate() {
            for (i, &a) in row.iter().enumerate() {
                log_in[i * k + j] = a.ln();
                lin_in[i * k + j] = a;
                entered[i] |= a > 0.0;
            }
        }
        let longest = history.iter().copied().max().unwrap_or(1);
        Ok(Recursion {
            kernel,
            k,
            t: 0,
            valid: history.clone(),
            history,
            offset,
            log_ring,
            ring,
            scale: vec![0.0; k],
            q: vec![0.0; k],
            l_prev: 0.0,
            log_weights: buffer(f64::NEG_INFINITY)?,
            weights: if linear { buffer(0.0)? } else { Vec::new() },
            wmax: vec![0.0; k],
            stale: true,
            log_in,
            lin_in,
            entered,
            log_alpha: vec![0.0; k],
            exact: vec![false; k],
            mant: vec![1.0; k],
            alpha: vec![0.0; k],
            log_h: vec![0.0; k],
            h: prior.to_vec(),
            scratch: vec![0.0; longest.max(k)],
        })
    }

    /// Number of steps done.
    pub(crate) fn steps(&self) -> usize {
        self.t
    }

    /// The last `h_t` (the prior before step 0).
    pub(crate) fn h(&self) -> &[f64] {
        &self.h
    }

    /// One step of eq. (3): `alpha_{t,i} = [t+1 <= dmax_i] Pi_i N^D_{t+1,i}
    /// prod_{s=0..t} N_{s,i} + sum_{d=1..min(t, dmax_i)} sum_j alpha_{t-d,j}
    /// a_{j,i} N^D_{d,i} prod_{s=t-d+1..t} N_{s,i}` (conventions section 3), with
    /// `log_emission[i] = ln N_{t,i}` (`None`: every `N_{t,i} = 1`) and the
    /// durations `durations[i]` conditioned on `u_t`; `changed` says they
    /// differ from those of the previous step (the weight tables are
    /// refreshed only then). Returns whether every `alpha_t` is 0 (then `h`
    /// keeps its last value).
    ///
    /// # Errors
    /// [`HsmmError::HistoryExceeded`] (nothing is changed then);
    /// [`HsmmError::NonFinite`] if the normaliser is NaN.
    pub(crate) fn advance<T: DurationDistribution>(
        &mut self,
        log_emission: Option<&[f64]>,
        durations: &[T],
        changed: bool,
    ) -> Result<bool, HsmmError> {
        let t = self.t;
        for (i, dur) in durations.iter().enumerate() {
            let dmax = dur.dmax();
            let hist = self.history[i];
            if dmax.min(t + 1) > (t + 1).min(hist) {
                return Err(HsmmError::HistoryExceeded {
                    step: t,
                    state: i,
                    dmax,
                    history: hist,
                });
            }
        }
        self.stale |= changed;
        if self.stale {
            for (i, dur) in durations.iter().enumerate() {
                self.tabulate(i, dur);
            }
            self.stale = false;
        }
        for i in 0..self.k {
            let ln_n = log_emission.map_or(0.0, |e| e[i]);
            self.q[i] += ln_n - self.l_prev;
            if self.q[i].abs() > REBASE {
                self.rebase(i);
            }
        }
        let (vanished, l) = match self.kernel {
            Kernel::Linear => self.normalise_linear(durations)?,
            Kernel::Log => self.normalise_log(durations)?,
        };
        for (i, dur) in durations.iter().enumerate() {
            let e = if vanished {
                f64::NEG_INFINITY
            } else {
                match self.kernel {
                    Kernel::Linear => self.incoming_linear(i, l),
                    Kernel::Log => self.incoming_log(i),
                }
            };
            self.push(i, e + l - self.q[i], dur.dmax().min(t + 1));
        }
        self.l_prev = if vanished { 0.0 } else { l };
        self.t += 1;
        Ok(vanished)
    }

    /// Refreshes state i's weight tables for the distribution `dur`.
    fn tabulate<T: DurationDistribution>(&mut self, i: usize, dur: &T) {
        let (o, m) = (self.offset[i], dur.dmax().min(self.history[i]));
        let log_w = &mut self.log_weights[o..o + m];
        dur.fill_log_weights(log_w);
        if self.kernel == Kernel::Linear {
            let top = log_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let top = if top.is_finite() { top } else { 0.0 };
            self.wmax[i] = top;
            for (w, &l) in self.weights[o..o + m].iter_mut().zip(log_w.iter()) {
                *w = gauss::exp_nonpositive(l - top);
            }
        }
    }

    /// Folds `q_i` back into state i's history (its scale, in linear space).
    fn rebase(&mut self, i: usize) {
        let shift = self.q[i];
        let (o, hist) = (self.offset[i], self.history[i]);
        for v in &mut self.log_ring[o..o + hist] {
            *v += shift;
        }
        self.q[i] = 0.0;
        if self.kernel == Kernel::Linear {
            self.scale[i] += shift;
            if !self.scale[i].is_finite() {
                // ln N = -inf: every entry is now 0.
                self.ring[o..o + hist].fill(0.0);
                self.scale[i] = 0.0;
            }
        }
    }

    /// `LSE_{d=1..n}(e_{t-d,i} + ln N^D_{d,i})`.
    fn log_window(&mut self, i: usize, n: usize) -> f64 {
        let (o, hist) = (self.offset[i], self.history[i]);
        let p = newest(self.t, hist);
        let first = n.min(hist - p);
        let ring = &self.log_ring[o..o + hist];
        let w = &self.log_weights[o..o + n];
        let scratch = &mut self.scratch[..n];
        let runs = ring[p..p + first].iter().chain(&ring[..n - first]);
        for ((s, &e), &lw) in scratch.iter_mut().zip(runs).zip(w) {
            *s = e + lw;
        }
        log_sum_exp(scratch)
    }

    /// `sum_{d=1..n} R_{t-d,i} W_{d,i}`.
    fn linear_window(&self, i: usize, n: usize) -> f64 {
        let (o, hist) = (self.offset[i], self.history[i]);
        let p = newest(self.t, hist);
        let first = n.min(hist - p);
        let ring = &self.ring[o..o + hist];
        let w = &self.weights[o..o + n];
        dot(&ring[p..p + first], &w[..first]) + dot(&ring[..n - first], &w[first..])
    }

    /// Re-derives the `n` newest linear entries of state i from the log
    /// ones, scaled by their largest.
    fn rederive(&mut self, i: usize, n: usize) {
        let (o, hist) = (self.offset[i], self.history[i]);
        let p = newest(self.t, hist);
        let slots = (p..hist).chain(0..p).take(n);
        let top = slots
            .clone()
            .map(|s| self.log_ring[o + s])
            .fold(f64::NEG_INFINITY, f64::max);
        let top = if top.is_finite() { top } else { self.scale[i] };
        for s in slots {
            self.ring[o + s] = gauss::exp_nonpositive(self.log_ring[o + s] - top);
        }
        self.scale[i] = top;
        self.valid[i] = n;
    }

    /// Log kernel: `ln alpha_t` (scaled), `l_t`, `h_t`.
    fn normalise_log<T: DurationDistribution>(
        &mut self,
        durations: &[T],
    ) -> Result<(bool, f64), HsmmError> {
        for (i, dur) in durations.iter().enumerate() {
            let n = dur.dmax().min(self.t + 1);
            self.log_alpha[i] = self.q[i] + self.log_window(i, n);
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
        for (i, dur) in durations.iter().enumerate() {
            let n = dur.dmax().min(self.t + 1);
            if n > self.valid[i] {
                self.rederive(i, n);
            }
            let dot = self.linear_window(i, n);
            let la = if dot >= RELIABLE {
                let (mant, ln_2e) = split_exponent(dot);
                self.mant[i] = mant;
                self.alpha[i] = mant;
                self.exact[i] = false;
                self.q[i] + self.scale[i] + self.wmax[i] + ln_2e
            } else {
                let la = self.q[i] + self.log_window(i, n);
                if la > f64::NEG_INFINITY
                    && la - self.q[i] - self.wmax[i] < self.scale[i] - STALE_SCALE
                {
                    self.rederive(i, n);
                }
                self.alpha[i] = 1.0;
                self.exact[i] = true;
                la
            };
            self.log_alpha[i] = la;
            top = top.max(la);
        }
        self.check(top)?;
        if top == f64::NEG_INFINITY {
            return Ok((true, top));
        }
        let mut c = 0.0;
        for (a, &la) in self.alpha.iter_mut().zip(&self.log_alpha) {
            *a *= gauss::exp_nonpositive(la - top);
            c += *a;
        }
        for (h, &a) in self.h.iter_mut().zip(&self.alpha) {
            *h = a / c;
        }
        let l = top + c.ln();
        self.check(l)?;
        // Exact ln h, needed only by incoming masses summed in log space.
        self.log_h.fill(f64::NAN);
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

    /// `ln h_j` exactly (linear kernel), computed once per step on demand.
    fn exact_log_h(&mut self, l: f64) {
        if !self.log_h[0].is_nan() {
            return;
        }
        for j in 0..self.k {
            // Not from `scale`: the pushes of this step may have changed it.
            let la = if self.exact[j] {
                self.log_alpha[j]
            } else {
                self.log_alpha[j] + self.mant[j].ln()
            };
            self.log_h[j] = la - l;
        }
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

    /// Linear kernel: `ln m^_{t,i}`, from `sum_j h_j a_{j,i}` unless that is
    /// below [`RELIABLE`] with a path that underflow may have hidden.
    fn incoming_linear(&mut self, i: usize, l: f64) -> f64 {
        let k = self.k;
        if !self.entered[i] {
            return f64::NEG_INFINITY;
        }
        let m = dot(&self.h, &self.lin_in[i * k..(i + 1) * k]);
        if m >= RELIABLE {
            return m.ln();
        }
        let open =
            (0..k).any(|j| self.lin_in[i * k + j] > 0.0 && self.log_alpha[j] > f64::NEG_INFINITY);
        if !open {
            return f64::NEG_INFINITY;
        }
        self.exact_log_h(l);
        self.incoming_log(i)
    }

    /// Writes `e_{t,i}` as the newest entry of state i's history (`window`:
    /// the entries step t read).
    fn push(&mut self, i: usize, e: f64, window: usize) {
        let (o, hist) = (self.offset[i], self.history[i]);
        let slot = o + newest(self.t + 1, hist);
        self.log_ring[slot] = e;
        if self.kernel == Kernel::Log {
            return;
        }
        let x = e - self.scale[i];
        self.ring[slot] = if x > 0.0 {
            // Rescale the entries the next step can read (the window of
            // this one); older ones are re-derived if a longer dmax needs them.
            let factor = gauss::exp_nonpositive(-x - HEADROOM);
            let keep = self.valid[i].min(window);
            let p = newest(self.t, hist);
            let first = keep.min(hist - p);
            let (head, tail) = self.ring[o..o + hist].split_at_mut(p);
            // Two plain loops (a chained iterator would not vectorise).
            for r in &mut tail[..first] {
                *r *= factor;
            }
            for r in &mut head[..keep - first] {
                *r *= factor;
            }
            self.valid[i] = keep;
            self.scale[i] = e + HEADROOM;
            gauss::exp_nonpositive(-HEADROOM)
        } else {
            gauss::exp_nonpositive(x)
        };
        self.valid[i] = (self.valid[i] + 1).min(hist);
    }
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
