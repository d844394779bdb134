//! The online forward filter: one step of eq. (3) per call (conventions section 3).
use crate::error::check_row;
use crate::forward::{Kernel, Recursion};
use crate::{Emission, Hsmm, HsmmError};
use duration::{DurationDistribution, DurationModel, MAX_DMAX};

/// Default history of a state: this many times its `dmax` at the first input...
pub const HISTORY_FACTOR: usize = 4;
/// ...and at least this many steps.
pub const MIN_HISTORY: usize = 256;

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

/// The forward variable of eq. (3) computed online, step by step.
///
/// Memory O(K^2 + sum_i history_i), work per step O(K^2 + sum_i dmax_i),
/// no allocation after the first step (the duration models may allocate
/// when conditioned on a changed input). The history of state `i` (the past
/// steps it keeps) is, by default, `max(HISTORY_FACTOR * dmax_i(u_0),
/// MIN_HISTORY)` capped at `MAX_DMAX`, so memory is O(K^2 + sum_i dmax_i);
/// a `dmax` that later needs more steps than were kept is an error naming
/// the state and step.
#[derive(Debug)]
pub struct Filter<'m, E, D: DurationModel> {
    model: &'m Hsmm<E, D>,
    history: Option<usize>,
    kernel: Kernel,
    recursion: Option<Recursion>,
    durations: Vec<D::Distribution>,
    last_input: Vec<f64>,
    dirty: bool,
    log_emission: Vec<f64>,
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
            model: self.model,
            history: self.history,
            kernel: self.kernel,
            recursion: self.recursion.clone(),
            durations: self.durations.clone(),
            last_input: self.last_input.clone(),
            dirty: self.dirty,
            log_emission: self.log_emission.clone(),
            failed: self.failed,
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.model = source.model;
        self.history = source.history;
        self.kernel = source.kernel;
        self.recursion.clone_from(&source.recursion);
        self.durations.clone_from(&source.durations);
        self.last_input.clone_from(&source.last_input);
        self.dirty = source.dirty;
        self.log_emission.clone_from(&source.log_emission);
        self.failed = source.failed;
    }
}

impl<'m, E: Emission, D: DurationModel> Filter<'m, E, D> {
    /// A filter before step 0, with the default history.
    pub fn new(model: &'m Hsmm<E, D>) -> Self {
        Filter {
            model,
            history: None,
            kernel: Kernel::default(),
            recursion: None,
            durations: Vec::with_capacity(model.num_states()),
            last_input: Vec::with_capacity(model.input_dim()),
            dirty: true,
            log_emission: vec![0.0; model.num_states()],
            failed: false,
        }
    }

    /// A filter keeping `history` past steps per state (`1..=MAX_DMAX`).
    ///
    /// # Errors
    /// [`HsmmError::InvalidOption`] outside that range.
    pub fn with_history(model: &'m Hsmm<E, D>, history: usize) -> Result<Self, HsmmError> {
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
            ..Self::new(self.model)
        }
    }

    /// The model filtered.
    pub fn model(&self) -> &'m Hsmm<E, D> {
        self.model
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

    /// The duration distributions of the last step (conditioned on its input).
    pub fn durations(&self) -> &[D::Distribution] {
        &self.durations
    }

    /// Advances by one step: `h_t` of eq. (3) given the observation
    /// `zeta_t` (`None`: every `N_{t,i} = 1`) and the input `u_t` (its
    /// first `input_dim` values are read; a model whose durations are all
    /// lognormal reads none).
    ///
    /// # Errors
    /// [`HsmmError::Dimension`] / [`HsmmError::NonFinite`] for a bad
    /// observation or input, [`HsmmError::DurationAt`] when a duration model
    /// cannot be conditioned, [`HsmmError::HistoryExceeded`]. The filter is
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
            for (i, (l, em)) in self
                .log_emission
                .iter_mut()
                .zip(self.model.emissions())
                .enumerate()
            {
                *l = em.log_likelihood(x);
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
                let history: Vec<usize> = self
                    .durations
                    .iter()
                    .map(|d| {
                        self.history.unwrap_or_else(|| {
                            HISTORY_FACTOR
                                .saturating_mul(d.dmax())
                                .max(MIN_HISTORY)
                                .min(MAX_DMAX as usize)
                        })
                    })
                    .collect();
                slot.insert(Recursion::new(
                    self.kernel,
                    self.model.prior(),
                    self.model.transition(),
                    &history,
                )?)
            }
        };
        let log_emission = observation.map(|_| self.log_emission.as_slice());
        let vanished = match rec.advance(log_emission, &self.durations, changed) {
            Ok(v) => v,
            Err(e @ HsmmError::HistoryExceeded { .. }) => return Err(e),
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
