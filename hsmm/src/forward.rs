//! The forward variable of the HSMM, eq. (2)-(3) as SPEC section 3 states
//! it: the recursion itself (`Recursion::advance`) and the batch API
//! ([`forward`], [`forward_rows`]), which is the online [`Filter`] run T times.
use crate::filter::Filter;
use crate::{Emission, Hsmm, HsmmError};
use duration::{DurationDistribution, DurationModel, LogDuration, MAX_DMAX};
use gauss::gaussian::LN_2PI;
use gauss::log_sum_exp;

/// A conditioned duration distribution whose log-weights can be written as a
/// table from precomputed `ln d` values (the hot loop of eq. 3).
pub trait TabulatedDuration: DurationDistribution {
    /// `out[j] = self.log_weight(first + j)` for `1 <= first + j <= dmax`,
    /// with `ln_d[d] = ln(d)` (`ln_d.len() > first + out.len() - 1`).
    fn fill_log_weights(&self, first: usize, ln_d: &[f64], out: &mut [f64]);
}

impl TabulatedDuration for LogDuration {
    /// `ln N(ln d | mu, var)`, the same arithmetic as [`LogDuration::log_weight`].
    fn fill_log_weights(&self, first: usize, ln_d: &[f64], out: &mut [f64]) {
        let (mu, var) = (self.mu(), self.var());
        let log_norm = -0.5 * (LN_2PI + var.ln());
        for (o, &l) in out.iter_mut().zip(&ln_d[first..]) {
            let z = l - mu;
            *o = log_norm - 0.5 * z * z / var;
        }
    }
}

impl TabulatedDuration for duration::geometric::GeometricDistribution {
    fn fill_log_weights(&self, first: usize, _ln_d: &[f64], out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.log_weight(first + j);
        }
    }
}

/// The inputs `u_t` of a run (SPEC section 7): none (a model whose durations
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
                if r.len() != input_dim {
                    return Err(HsmmError::Dimension {
                        what: format!("input row {t}"),
                        expected: input_dim,
                        found: r.len(),
                    });
                }
                if r.iter().any(|x| !x.is_finite()) {
                    return Err(HsmmError::NonFinite {
                        what: format!("input row {t}"),
                    });
                }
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
/// `N_{s,i} = 1` (SPEC section 3); durations at step t conditioned on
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
) -> Result<StateProbabilities, HsmmError>
where
    D::Distribution: TabulatedDuration,
{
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
) -> Result<StateProbabilities, HsmmError>
where
    D::Distribution: TabulatedDuration,
{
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

/// `adhsmm forward` (SPEC section 8): `h_t` for every step, from the rows of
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
) -> Result<StateProbabilities, HsmmError>
where
    D::Distribution: TabulatedDuration,
{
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
const REBASE: f64 = 256.0;

/// The state of the recursion of eq. (3) between steps.
///
/// With the incoming mass `m_{t',i} = sum_j alpha_{t',j} a_{j,i}` (and
/// `m_{-1,i} = Pi_i`), eq. (3) reads
/// `alpha_{t,i} = sum_{d=1..min(t+1, dmax_i)} m_{t-d,i} N^D_{d,i} prod_{s=t-d+1..t} N_{s,i}`.
/// Everything is in log space and scaled by the running normaliser
/// `G_{t-1} = sum_{s<t} l_s` (`l_s` = log of the sum of the scaled alphas):
/// `q_{t,i} = sum_{s<=t} (ln N_{s,i} - l_{s-1})` is a running sum, the
/// history of state i holds `e_{t',i} = ln m^_{t',i} + l_{t'} - q_{t',i}`
/// in a ring buffer, and `ln(alpha_{t,i} / e^{G_{t-1}}) = q_{t,i} +
/// LSE_d(e_{t-d,i} + ln N^D_{d,i})`. Per step: O(K^2 + sum_i dmax_i) work,
/// no allocation.
#[derive(Debug)]
pub(crate) struct Recursion {
    k: usize,
    t: usize,
    /// Past steps kept for state `i`: `history[i]`.
    history: Vec<usize>,
    /// `rings[i][(t' + 1) % history[i]] = e_{t',i}`.
    rings: Vec<Vec<f64>>,
    q: Vec<f64>,
    l_prev: f64,
    /// `tables[i][d - 1] = ln N^D_{d,i}` for `d <= table_len[i]`.
    tables: Vec<Vec<f64>>,
    table_len: Vec<usize>,
    stale: bool,
    ln_d: Vec<f64>,
    scratch: Vec<f64>,
    /// `log_in[i * k + j] = ln a_{j,i}`.
    log_in: Vec<f64>,
    log_alpha: Vec<f64>,
    log_h: Vec<f64>,
    h: Vec<f64>,
}

/// `clone_from` reuses the buffers, so that a predictor copied from a
/// running filter every control step allocates nothing.
impl Clone for Recursion {
    fn clone(&self) -> Self {
        Recursion {
            k: self.k,
            t: self.t,
            history: self.history.clone(),
            rings: self.rings.clone(),
            q: self.q.clone(),
            l_prev: self.l_prev,
            tables: self.tables.clone(),
            table_len: self.table_len.clone(),
            stale: self.stale,
            ln_d: self.ln_d.clone(),
            scratch: self.scratch.clone(),
            log_in: self.log_in.clone(),
            log_alpha: self.log_alpha.clone(),
            log_h: self.log_h.clone(),
            h: self.h.clone(),
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.k = source.k;
        self.t = source.t;
        self.history.clone_from(&source.history);
        self.rings.clone_from(&source.rings);
        self.q.clone_from(&source.q);
        self.l_prev = source.l_prev;
        self.tables.clone_from(&source.tables);
        self.table_len.clone_from(&source.table_len);
        self.stale = source.stale;
        self.ln_d.clone_from(&source.ln_d);
        self.scratch.clone_from(&source.scratch);
        self.log_in.clone_from(&source.log_in);
        self.log_alpha.clone_from(&source.log_alpha);
        self.log_h.clone_from(&source.log_h);
        self.h.clone_from(&source.h);
    }
}

impl Recursion {
    /// A recursion before step 0, keeping `history[i]` past steps for
    /// state `i` (one entry per state).
    pub(crate) fn new(
        prior: &[f64],
        transition: &[Vec<f64>],
        history: &[usize],
    ) -> Result<Self, HsmmError> {
        let k = prior.len();
        let history: Vec<usize> = (0..k)
            .map(|i| history.get(i).copied().unwrap_or(1).max(1))
            .collect();
        let longest = history.iter().copied().max().unwrap_or(1);
        let mut rings = Vec::with_capacity(k);
        let mut tables = Vec::with_capacity(k);
        for (&p, &history) in prior.iter().zip(&history) {
            let too_big =
                |_| HsmmError::Length(format!("a history of {history} steps does not fit"));
            let mut ring = Vec::new();
            ring.try_reserve_exact(history).map_err(too_big)?;
            ring.resize(history, f64::NEG_INFINITY);
            ring[0] = p.ln();
            rings.push(ring);
            let mut table = Vec::new();
            table.try_reserve_exact(history).map_err(too_big)?;
            table.resize(history, 0.0);
            tables.push(table);
        }
        let mut log_in = vec![f64::NEG_INFINITY; k * k];
        for (j, row) in transition.iter().enumerate() {
            for (i, &a) in row.iter().enumerate() {
                log_in[i * k + j] = a.ln();
            }
        }
        Ok(Recursion {
            k,
            t: 0,
            history,
            rings,
            q: vec![0.0; k],
            l_prev: 0.0,
            tables,
            table_len: vec![0; k],
            stale: true,
            ln_d: (0..=longest).map(|d| (d as f64).ln()).collect(),
            scratch: vec![0.0; longest.max(k)],
            log_in,
            log_alpha: vec![0.0; k],
            log_h: vec![0.0; k],
            h: prior.to_vec(),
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
    /// a_{j,i} N^D_{d,i} prod_{s=t-d+1..t} N_{s,i}` (SPEC section 3), with
    /// `log_emission[i] = ln N_{t,i}` (`None`: every `N_{t,i} = 1`) and the
    /// durations `durations[i]` conditioned on `u_t`; `changed` says they
    /// differ from those of the previous step. Returns whether every
    /// `alpha_t` is 0 (then `h` keeps its last value).
    ///
    /// # Errors
    /// [`HsmmError::HistoryExceeded`] (nothing is changed then);
    /// [`HsmmError::NonFinite`] if the normaliser is NaN.
    pub(crate) fn advance<T: TabulatedDuration>(
        &mut self,
        log_emission: Option<&[f64]>,
        durations: &[T],
        changed: bool,
    ) -> Result<bool, HsmmError> {
        let (t, k) = (self.t, self.k);
        self.stale |= changed;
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
        if self.stale {
            self.table_len.fill(0);
            self.stale = false;
        }
        for i in 0..k {
            let hist = self.history[i];
            let base = (t + 1) % hist;
            let n = durations[i].dmax().min(t + 1);
            let have = self.table_len[i];
            if n > have {
                durations[i].fill_log_weights(have + 1, &self.ln_d, &mut self.tables[i][have..n]);
                self.table_len[i] = n;
            }
            let ln_n = log_emission.map_or(0.0, |e| e[i]);
            self.q[i] += ln_n - self.l_prev;
            if self.q[i].abs() > REBASE {
                let shift = self.q[i];
                for v in &mut self.rings[i] {
                    *v += shift;
                }
                self.q[i] = 0.0;
            }
            // d = 1..n reads e_{t-d} at (t + 1 - d) % hist: two contiguous runs.
            let ring = &self.rings[i];
            let table = &self.tables[i][..n];
            let first = n.min(base);
            let scratch = &mut self.scratch[..n];
            for d in 1..=first {
                scratch[d - 1] = ring[base - d] + table[d - 1];
            }
            for d in first + 1..=n {
                scratch[d - 1] = ring[base + hist - d] + table[d - 1];
            }
            self.log_alpha[i] = self.q[i] + log_sum_exp(scratch);
        }
        let l = log_sum_exp(&self.log_alpha);
        if l.is_nan() || l == f64::INFINITY {
            return Err(HsmmError::NonFinite {
                what: format!("step {t}: forward variable"),
            });
        }
        let vanished = l == f64::NEG_INFINITY;
        if !vanished {
            for i in 0..k {
                self.log_h[i] = self.log_alpha[i] - l;
                self.h[i] = self.log_h[i].exp();
            }
        }
        for i in 0..k {
            let base = (t + 1) % self.history[i];
            self.rings[i][base] = if vanished {
                f64::NEG_INFINITY
            } else {
                let terms = &mut self.scratch[..k];
                for (j, term) in terms.iter_mut().enumerate() {
                    *term = self.log_h[j] + self.log_in[i * k + j];
                }
                log_sum_exp(terms) + l - self.q[i]
            };
        }
        self.l_prev = if vanished { 0.0 } else { l };
        self.t += 1;
        Ok(vanished)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use duration::geometric::Geometric;

    #[test]
    fn tables_equal_log_weights_bit_for_bit() {
        let ln_d: Vec<f64> = (0..=400).map(|d| (d as f64).ln()).collect();
        let d = LogDuration::new(3.1, 0.07).unwrap();
        let mut out = vec![0.0; d.dmax() - 2];
        d.fill_log_weights(3, &ln_d, &mut out);
        for (j, o) in out.iter().enumerate() {
            assert_eq!(o.to_bits(), d.log_weight(j + 3).to_bits());
        }
        let g = Geometric::new(0.8).unwrap().condition(&[]).unwrap();
        let mut out = vec![0.0; 5];
        g.fill_log_weights(1, &ln_d, &mut out);
        assert_eq!(out[4], g.log_weight(5));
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
