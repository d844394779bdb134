//! The online forward filter: one step of eq. (3) per call (conventions section 3).
use crate::emission::PackedGaussians;
use crate::error::check_row;
pub use crate::recursion::Kernel;
use crate::recursion::{Recursion, Retain};
use crate::{Emission, Hsmm, HsmmError};
use duration::{DurationDistribution, DurationModel, MAX_DMAX};
use std::sync::Arc;

/// Default history of a state: this many times the largest `dmax` it has had...
pub const HISTORY_FACTOR: usize = 4;
/// ...and at least this many steps.
pub const MIN_HISTORY: usize = 256;

/// An upper bound on the bytes a [`Filter`] with the default history holds
/// for one state of maximum duration `dmax` (exact as an `f64`, however
/// large) after `steps` steps: its history buffers (three numbers per slot,
/// at most `2 (history + 1)` slots, and `max(4 (steps + 2), 4096)`) and its
/// weight tables (three numbers per duration with the sum's scratch, at most
/// `min(dmax, 2 steps + 256)`, or 4096 reserved at the first step).
pub fn state_memory(dmax: f64, steps: u64) -> u64 {
    let presize = crate::recursion::PRESIZE as u64;
    let history = (HISTORY_FACTOR as f64 * dmax)
        .max(MIN_HISTORY as f64)
        .min(MAX_DMAX as f64) as u64;
    let slots = (2 * (history + 1)).min(steps.saturating_add(2).saturating_mul(4).max(presize));
    let window = steps.min(history);
    let table = dmax.min(window.saturating_mul(2).saturating_add(256) as f64) as u64;
    24 * slots + 24 * table.max(presize.min(2 * history))
}

/// What one [`Filter::step`] gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterStep<'a> {
    /// `h_t = alpha_t / sum_k alpha_{t,k}`; when `vanished`, the last `h`
    /// that was defined (the prior if none was).
    pub h: &'a [f64],
    /// Every `alpha_t` is 0: the sequence has outrun every state's `dmax`.
    pub vanished: bool,
    /// Some state's duration was conditioned on the input clamped to its
    /// learned range (`durations()[i].clamped()` says which).
    pub clamped: bool,
}

/// The model a [`Filter`] reads: borrowed, or shared through an `Arc` (a
/// filter that owns its share of the model is `'static`, as bindings and
/// long-lived controllers need).
#[derive(Debug)]
pub enum ModelRef<'m, E, D> {
    /// A model the caller keeps.
    Borrowed(&'m Hsmm<E, D>),
    /// A model shared by its owners.
    Shared(Arc<Hsmm<E, D>>),
}

impl<E, D> Clone for ModelRef<'_, E, D> {
    fn clone(&self) -> Self {
        match self {
            ModelRef::Borrowed(m) => ModelRef::Borrowed(m),
            ModelRef::Shared(m) => ModelRef::Shared(Arc::clone(m)),
        }
    }
}

impl<E, D> std::ops::Deref for ModelRef<'_, E, D> {
    type Target = Hsmm<E, D>;
    fn deref(&self) -> &Hsmm<E, D> {
        match self {
            ModelRef::Borrowed(m) => m,
            ModelRef::Shared(m) => m,
        }
    }
}

impl<'m, E, D> From<&'m Hsmm<E, D>> for ModelRef<'m, E, D> {
    fn from(m: &'m Hsmm<E, D>) -> Self {
        ModelRef::Borrowed(m)
    }
}

impl<E, D> From<Arc<Hsmm<E, D>>> for ModelRef<'_, E, D> {
    fn from(m: Arc<Hsmm<E, D>>) -> Self {
        ModelRef::Shared(m)
    }
}

/// The forward variable of eq. (3) computed online, step by step.
///
/// Work per step O(K^2 + sum_i min(dmax_i, t + 1)). Memory
/// O(K^2 + sum_i min(history_i, t + 1)): each state's buffers get room
/// for 4096 values at the first step (about 200 kB, whatever `dmax` is;
/// enough for a history of 2000 steps) and grow as the run needs more,
/// fallibly (a growth that fails is an error, never an abort). No
/// allocation once they have grown (the duration models may allocate
/// when conditioned on a changed input). The history of state `i` (the past
/// steps it keeps) is, by default, `max(HISTORY_FACTOR * dmax_i,
/// MIN_HISTORY)` for the largest `dmax_i` it has had, capped at
/// `MAX_DMAX`; a `dmax` that needs older steps than were kept (one that
/// grew after the history filled, or one beyond `MAX_DMAX` once the run
/// is that long) is an error naming the state and step.
#[derive(Debug)]
pub struct Filter<'m, E, D: DurationModel> {
    model: ModelRef<'m, E, D>,
    history: Option<usize>,
    kernel: Kernel,
    recursion: Option<Recursion>,
    durations: Vec<D::Distribution>,
    last_input: Vec<f64>,
    dirty: bool,
    log_emission: Vec<f64>,
    /// `a_{j,i}(u_t)` of the last step, row-major (input transitions only).
    transition_at: Vec<f64>,
    /// The emissions evaluated together ([`Emission::pack`]), shared by
    /// clones (a predictor's copy allocates nothing).
    packed: Option<Arc<PackedGaussians>>,
    failed: bool,
}

/// `clone_from` reuses the buffers: copying a running filter into a
/// predictor every control step (to run it ahead) allocates nothing.
impl<E, D: DurationModel> Clone for Filter<'_, E, D>
where
    D::Distribution: Clone,
{
    fn clone(&self) -> Self {
        Filter {
            model: self.model.clone(),
            history: self.history,
            kernel: self.kernel,
            recursion: self.recursion.clone(),
            durations: self.durations.clone(),
            last_input: self.last_input.clone(),
            dirty: self.dirty,
            log_emission: self.log_emission.clone(),
            transition_at: self.transition_at.clone(),
            packed: self.packed.clone(),
            failed: self.failed,
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.model.clone_from(&source.model);
        self.history = source.history;
        self.kernel = source.kernel;
        self.recursion.clone_from(&source.recursion);
        self.durations.clone_from(&source.durations);
        self.last_input.clone_from(&source.last_input);
        self.dirty = source.dirty;
        self.log_emission.clone_from(&source.log_emission);
        self.transition_at.clone_from(&source.transition_at);
        self.packed.clone_from(&source.packed);
        self.failed = source.failed;
    }
}

impl<'m, E: Emission, D: DurationModel> Filter<'m, E, D> {
    /// A filter before step 0, with the default history, of a model it
    /// borrows (`&Hsmm`) or shares (`Arc<Hsmm>`: a filter that owns its
    /// model, `'static`).
    pub fn new(model: impl Into<ModelRef<'m, E, D>>) -> Self {
        let model = model.into();
        Filter {
            history: None,
            kernel: Kernel::default(),
            recursion: None,
            durations: Vec::with_capacity(model.num_states()),
            last_input: Vec::with_capacity(model.input_dim()),
            dirty: true,
            log_emission: vec![0.0; model.num_states()],
            transition_at: match model.input_transitions() {
                Some(_) => vec![0.0; model.num_states() * model.num_states()],
                None => Vec::new(),
            },
            packed: E::pack(model.emissions()).map(Arc::new),
            failed: false,
            model,
        }
    }

    /// A filter keeping `history` past steps per state (`1..=MAX_DMAX`).
    ///
    /// # Errors
    /// [`HsmmError::InvalidOption`] outside that range.
    pub fn with_history(
        model: impl Into<ModelRef<'m, E, D>>,
        history: usize,
    ) -> Result<Self, HsmmError> {
        if history == 0 || history as u64 > MAX_DMAX {
            return Err(HsmmError::InvalidOption {
                name: "history",
                reason: format!("{history} is not in 1..={MAX_DMAX}"),
            });
        }
        Ok(Filter {
            history: Some(history),
            ..Self::new(model)
        })
    }

    /// This filter's model and history, before step 0, computing eq. (3)
    /// with `kernel` ([`Kernel::Linear`] by default; [`Kernel::Log`] is the
    /// reference).
    pub fn with_kernel(self, kernel: Kernel) -> Self {
        Filter {
            kernel,
            history: self.history,
            ..Self::new(self.model.clone())
        }
    }

    /// The model filtered.
    pub fn model(&self) -> &Hsmm<E, D> {
        &self.model
    }

    /// Number of states K.
    pub fn num_states(&self) -> usize {
        self.model.num_states()
    }

    /// The last `h` (the prior before step 0).
    pub fn h(&self) -> &[f64] {
        self.recursion
            .as_ref()
            .map_or(self.model.prior(), |r| r.h())
    }

    /// `ln sum_i alpha_{t,i}` of the last step, the normaliser of eq. (3)
    /// (`h_t` is `alpha_t` over it): with observations, `ln P(zeta_0..zeta_t,
    /// a segment ends at t)`, the log-likelihood of the steps so far as a
    /// prefix of a task ([`crate::score()`]). 0 before step 0; `-inf` from the
    /// first step where every alpha vanished on.
    pub fn log_normaliser(&self) -> f64 {
        self.recursion.as_ref().map_or(0.0, |r| r.log_total())
    }

    /// The duration distributions of the last step (conditioned on its input).
    pub fn durations(&self) -> &[D::Distribution] {
        &self.durations
    }

    /// Advances by one step: `h_t` of eq. (3) given the observation
    /// `zeta_t` (`None`: every `N_{t,i} = 1`) and the input `u_t` (its
    /// first `input_dim` values are read; a model whose durations are all
    /// lognormal and whose transitions are constant reads none). Input
    /// transitions out of a state at this step are conditioned on `u_t`.
    ///
    /// # Errors
    /// [`HsmmError::Dimension`] / [`HsmmError::NonFinite`] for a bad
    /// observation or input, [`HsmmError::DurationAt`] when a duration model
    /// cannot be conditioned, [`HsmmError::HistoryExceeded`],
    /// [`HsmmError::Length`] when a history cannot grow. The filter is
    /// unchanged by these errors and may be stepped again.
    pub fn step(
        &mut self,
        observation: Option<&[f64]>,
        input: &[f64],
    ) -> Result<FilterStep<'_>, HsmmError> {
        if self.failed {
            return Err(HsmmError::NonFinite {
                what: "the filter failed earlier: forward variable".into(),
            });
        }
        let t = self.steps();
        let m = self.model.input_dim();
        if input.len() < m {
            return Err(HsmmError::Dimension {
                what: format!("step {t}: input"),
                expected: m,
                found: input.len(),
            });
        }
        let u = &input[..m];
        if u.iter().any(|x| !x.is_finite()) {
            return Err(HsmmError::NonFinite {
                what: format!("step {t}: input"),
            });
        }
        if let Some(x) = observation {
            check_row(x, self.model.emission_dim(), || {
                format!("step {t}: observation")
            })?;
            match &self.packed {
                Some(p) => p.log_likelihoods(x, &mut self.log_emission),
                None => {
                    for (l, em) in self.log_emission.iter_mut().zip(self.model.emissions()) {
                        *l = em.log_likelihood(x);
                    }
                }
            }
            for (i, l) in self.log_emission.iter().enumerate() {
                if l.is_nan() || *l == f64::INFINITY {
                    return Err(HsmmError::NonFinite {
                        what: format!("step {t}: emission log-likelihood of state {i}"),
                    });
                }
            }
        }
        let changed = self.dirty || self.last_input.as_slice() != u;
        if changed {
            self.dirty = true;
            for (i, d) in self.model.durations().iter().enumerate() {
                let dist = d.condition(u).map_err(|source| HsmmError::DurationAt {
                    step: t,
                    state: i,
                    source,
                })?;
                match self.durations.get_mut(i) {
                    Some(slot) => *slot = dist,
                    None => self.durations.push(dist),
                }
            }
            self.last_input.clear();
            self.last_input.extend_from_slice(u);
        }
        let rec = match &mut self.recursion {
            Some(r) => r,
            slot @ None => {
                let retain = self.history.map_or(Retain::Default, Retain::Fixed);
                slot.insert(Recursion::new(
                    self.kernel,
                    self.model.prior(),
                    self.model.transition(),
                    retain,
                ))
            }
        };
        if let Some(tr) = self.model.input_transitions() {
            // The transitions out of every state at this step, at u_t.
            tr.fill(u, &mut self.transition_at);
            rec.set_transition(&self.transition_at);
        }
        let log_emission = observation.map(|_| self.log_emission.as_slice());
        let vanished = match rec.advance(log_emission, &self.durations, changed) {
            Ok(v) => v,
            Err(e @ (HsmmError::HistoryExceeded { .. } | HsmmError::Length(_))) => return Err(e),
            Err(e) => {
                self.failed = true;
                return Err(e);
            }
        };
        self.dirty = false;
        Ok(FilterStep {
            h: rec.h(),
            vanished,
            clamped: self.durations.iter().any(DurationDistribution::clamped),
        })
    }

    /// Number of steps done.
    pub fn steps(&self) -> usize {
        self.recursion.as_ref().map_or(0, |r| r.steps())
    }
}

/// The duration terms of eq. (3) a run has summed, `sum_t sum_i
/// min(dmax_i, t + 1)`, which its time follows, against a budget: a huge
/// `dmax` then stops a run (forward or reproduction) instead of running it
/// for hours.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TermBudget {
    max_terms: u64,
    terms: u64,
}

impl TermBudget {
    /// At most `max_terms` (`u64::MAX`: no budget).
    pub(crate) fn new(max_terms: u64) -> Self {
        TermBudget {
            max_terms,
            terms: 0,
        }
    }

    /// The terms charged so far.
    pub(crate) fn used(&self) -> u64 {
        self.terms
    }

    /// Charges step `t` before it runs, the durations of the previous step
    /// standing for its own.
    ///
    /// # Errors
    /// [`HsmmError::WorkBudget`] once the terms pass the budget.
    pub(crate) fn charge<E: Emission, D: DurationModel>(
        &mut self,
        filter: &Filter<'_, E, D>,
        t: usize,
    ) -> Result<(), HsmmError> {
        for d in filter.durations() {
            self.terms = self.terms.saturating_add(d.dmax().min(t + 1) as u64);
        }
        if self.terms > self.max_terms {
            let dmax = (filter.durations().iter())
                .map(|d| d.dmax_exact())
                .fold(0.0, f64::max);
            return Err(HsmmError::WorkBudget {
                step: t,
                max_terms: self.max_terms,
                dmax,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Adhsmm;
    use duration::{DurationDistribution, DurationKind, Lognormal};
    use gauss::Gaussian;

    /// Two states in a cycle; the second's `log d ~ N(mu, var)`.
    fn cycle(mu: f64, var: f64) -> Adhsmm {
        let em = (0..2)
            .map(|i| Gaussian::from_slices(&[f64::from(i)], &[0.3]).unwrap())
            .collect();
        let du = [(2.0, 0.1), (mu, var)]
            .map(|(m, v)| DurationKind::from(Lognormal::new(m, v).unwrap()))
            .to_vec();
        let a = vec![vec![0.0, 1.0], vec![1.0, 0.0]];
        Adhsmm::new(vec![0.5, 0.5], a, em, du).unwrap()
    }

    fn held(f: &Filter<'_, Gaussian, DurationKind>) -> usize {
        f.recursion.as_ref().map_or(0, |r| r.values_held())
    }

    /// The bound of `state_memory` over the model's states, in values.
    fn bound(m: &Adhsmm, steps: u64) -> usize {
        let dmax = |d: &DurationKind| d.condition(&[]).unwrap().dmax() as f64;
        let bytes: u64 = m
            .durations()
            .iter()
            .map(|d| state_memory(dmax(d), steps))
            .sum();
        bytes as usize / 8
    }

    /// dmax ~ 10^6, 10^12 and 10^304: one step holds under 500 kB; 3000
    /// steps, within `state_memory`, agree with the log kernel.
    #[test]
    fn memory_follows_the_run_not_dmax() {
        for (mu, var) in [(10.0, 4.0), (20.0, 14.0), (680.0, 100.0)] {
            let m = cycle(mu, var);
            let mut lin = Filter::new(&m);
            let mut log = Filter::new(&m).with_kernel(Kernel::Log);
            lin.step(Some(&[0.2]), &[]).unwrap();
            log.step(Some(&[0.2]), &[]).unwrap();
            assert!(8 * held(&lin) < 500_000, "mu = {mu}: {} values", held(&lin));
            assert!(held(&lin) <= bound(&m, 1), "mu = {mu}");
            for t in 1..3000 {
                let x = [(t as f64 * 0.1).sin()];
                let (a, b) = (
                    lin.step(Some(&x), &[]).unwrap(),
                    log.step(Some(&x), &[]).unwrap(),
                );
                for (p, q) in a.h.iter().zip(b.h) {
                    let close = (p - q).abs() <= 1e-10 * p.max(*q) || p.max(*q) < 1e-290;
                    assert!(close, "mu = {mu}, step {t}: {:?} vs {:?}", a.h, b.h);
                }
            }
            assert!(held(&lin) <= bound(&m, 3000), "mu = {mu}: {}", held(&lin));
        }
    }

    /// A long run with short durations keeps a bounded history.
    #[test]
    fn memory_stays_flat_once_the_history_is_full() {
        let m = cycle(1.5, 0.05);
        let mut f = Filter::new(&m);
        for _ in 0..5_000 {
            f.step(None, &[]).unwrap();
        }
        let at_5000 = held(&f);
        for _ in 0..20_000 {
            f.step(None, &[]).unwrap();
        }
        assert_eq!(held(&f), at_5000);
        assert!(at_5000 <= bound(&m, 25_000));
    }

    #[test]
    fn state_memory_follows_min_of_dmax_and_steps() {
        assert!(state_memory(1e300, 1) < 250_000);
        assert!(state_memory(f64::INFINITY, 1) < 250_000);
        assert_eq!(state_memory(100.0, 10_000), state_memory(100.0, 1_000_000));
        assert!(state_memory(1e12, 1_000) < state_memory(1e12, 100_000));
        // Capped by MAX_DMAX whatever the step count.
        assert_eq!(
            state_memory(1e12, u64::MAX),
            state_memory(1e12, 4 * MAX_DMAX)
        );
    }
}
