//! The options of [`crate::fit`], validated when set.
use crate::HsmmError;
use gauss::NbDeriv;
use std::fmt;
use std::num::NonZeroUsize;
use std::str::FromStr;

/// Transition structure of the HMM that trains the emissions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topology {
    /// State i goes to i or i + 1; starts in state 0.
    LeftRight,
    /// Any state to any state.
    Full,
}

impl FromStr for Topology {
    type Err = HsmmError;
    /// `left-right` or `full`.
    fn from_str(s: &str) -> Result<Self, HsmmError> {
        match s {
            "left-right" => Ok(Topology::LeftRight),
            "full" => Ok(Topology::Full),
            _ => Err(HsmmError::InvalidOption {
                name: "topology",
                reason: format!("{s:?} is not left-right or full"),
            }),
        }
    }
}

impl fmt::Display for Topology {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Topology::LeftRight => "left-right",
            Topology::Full => "full",
        })
    }
}

/// Options of [`crate::fit`], validated when set.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    pub(crate) states: usize,
    pub(crate) nb_deriv: NbDeriv,
    pub(crate) dt: f64,
    pub(crate) duration_components: usize,
    pub(crate) topology: Topology,
    pub(crate) seed: u64,
    pub(crate) max_iterations: usize,
    pub(crate) tolerance: f64,
    pub(crate) emission_regularization: f64,
    pub(crate) duration_regularization: f64,
    pub(crate) duration_var_floor: f64,
    /// `None`: from the data ([`FitOptions::with_duration_var_max`]).
    pub(crate) duration_var_max: Option<f64>,
    pub(crate) restarts: usize,
    pub(crate) em_iterations: usize,
    pub(crate) em_tolerance: f64,
    /// `None`: the machine's ([`FitOptions::with_threads`]).
    pub(crate) threads: Option<NonZeroUsize>,
    /// Most duration terms the semi-Markov E-steps sum in all
    /// ([`FitOptions::with_max_terms`]).
    pub(crate) max_terms: u64,
    /// The entries of the input rows the transitions read (none: constant
    /// transitions; [`FitOptions::with_transition_inputs`]).
    pub(crate) transition_inputs: Vec<usize>,
    /// The leading entries of the input rows the durations read (`None`:
    /// all of them).
    pub(crate) duration_inputs: Option<usize>,
}

/// Largest variance of `ln d` by default (sd 0.22: durations within a
/// factor 1.56 of the median at 2 sd), lowered by the data
/// ([`FitOptions::with_duration_var_max`]). Maximum likelihood alone lets a
/// state whose emissions fit better when it is skipped in some
/// demonstrations take durations spread over a factor of 50 (sd 2 was
/// measured on the LASA shapes at K = 16); without observations the forward
/// variable then diffuses and its argmax jumps over states.
pub const DURATION_VAR_MAX: f64 = 0.05;

/// Margin of the default cap on the variance of `ln d` over `K` times the
/// variance of the demonstrations' log-lengths
/// ([`FitOptions::with_duration_var_max`]).
pub const VAR_PER_STATE: f64 = 2.0;

pub(crate) fn positive(name: &'static str, x: f64, zero_ok: bool) -> Result<f64, HsmmError> {
    if x.is_finite() && (x > 0.0 || (zero_ok && x == 0.0)) {
        Ok(x)
    } else {
        Err(HsmmError::InvalidOption {
            name,
            reason: format!(
                "{x} is not a finite {} number",
                if zero_ok { "non-negative" } else { "positive" }
            ),
        })
    }
}

impl FitOptions {
    /// K states, `nb_deriv` in 1..=3 blocks per observation, time step `dt`
    /// (s); defaults: 1 duration component, left-right, seed 0, at most 100
    /// Baum-Welch iterations (tolerance 1e-8 relative), emission regulariser
    /// 1e-3 (relative to the data's variance) and duration regulariser 1e-2
    /// (relative to the variance of `[u, log d]` pooled over all states,
    /// as in [`gauss::Gmm::fit`]), log-duration variance floor 5e-3.
    ///
    /// # Errors
    /// [`HsmmError::InvalidOption`] for `states = 0`, `nb_deriv` outside
    /// 1..=3, `dt` not finite positive.
    pub fn new(states: usize, nb_deriv: usize, dt: f64) -> Result<Self, HsmmError> {
        if states == 0 {
            return Err(HsmmError::InvalidOption {
                name: "states",
                reason: "must be at least 1".into(),
            });
        }
        let nb_deriv = NbDeriv::new(nb_deriv).map_err(|e| HsmmError::InvalidOption {
            name: "nb_deriv",
            reason: e.to_string(),
        })?;
        Ok(FitOptions {
            states,
            nb_deriv,
            dt: positive("dt", dt, false)?,
            duration_components: 1,
            topology: Topology::LeftRight,
            seed: 0,
            max_iterations: 100,
            tolerance: 1e-8,
            emission_regularization: 1e-3,
            duration_regularization: 1e-2,
            duration_var_floor: 5e-3,
            duration_var_max: None,
            restarts: 4,
            em_iterations: 100,
            em_tolerance: 1e-6,
            threads: None,
            max_terms: u64::MAX,
            transition_inputs: Vec::new(),
            duration_inputs: None,
        })
    }

    /// `K^D`, the components of each state's duration GMM (used when the
    /// demos have an input).
    ///
    /// # Errors
    /// 0 components.
    pub fn with_duration_components(mut self, n: usize) -> Result<Self, HsmmError> {
        if n == 0 {
            return Err(HsmmError::InvalidOption {
                name: "duration_components",
                reason: "must be at least 1".into(),
            });
        }
        self.duration_components = n;
        Ok(self)
    }

    /// Transitions that depend on the input (beyond the paper, its section
    /// 5; conventions, "Input-dependent transitions"): they read the
    /// entries `transition_inputs` of each recording's input rows, and the
    /// durations read its first `duration_inputs` entries (the other ones
    /// are for the transitions alone). The semi-Markov EM fits each
    /// state's softmax to its expected departures by Newton's method
    /// under the prior [`crate::transition::TRANSITION_RIDGE`], from
    /// zero weights at the initial segmentation's transition frequencies.
    ///
    /// # Errors
    /// [`HsmmError::InvalidOption`] for an empty or repeated
    /// `transition_inputs`.
    pub fn with_transition_inputs(
        mut self,
        transition_inputs: Vec<usize>,
        duration_inputs: usize,
    ) -> Result<Self, HsmmError> {
        if transition_inputs.is_empty() {
            return Err(HsmmError::InvalidOption {
                name: "transition_inputs",
                reason: "none given".into(),
            });
        }
        for (n, x) in transition_inputs.iter().enumerate() {
            if transition_inputs[..n].contains(x) {
                return Err(HsmmError::InvalidOption {
                    name: "transition_inputs",
                    reason: format!("input {x} is listed twice"),
                });
            }
        }
        self.transition_inputs = transition_inputs;
        self.duration_inputs = Some(duration_inputs);
        Ok(self)
    }

    /// The entries of the input rows the transitions read (empty: constant
    /// transitions).
    pub fn transition_inputs(&self) -> &[usize] {
        &self.transition_inputs
    }

    /// Topology of the training HMM.
    pub fn with_topology(mut self, topology: Topology) -> Self {
        self.topology = topology;
        self
    }

    /// Seed of k-means and of the duration GMMs' initialisation.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Bounds the work of the semi-Markov EM: the duration terms its
    /// E-steps sum in all, every start's and iteration's (each E-step sums
    /// `sum_n sum_i sum_t min(dmax_i, t + 1)` over the demonstrations, so
    /// O(T K dmax) for T observations). Each E-step is counted before it
    /// runs; the one that would pass `max_terms` is not run: the fit keeps
    /// the best model so far ([`crate::learn::TrainingReport::stopped_on_work_bound`]),
    /// or fails with [`HsmmError::FitWorkBudget`] when the first E-step
    /// alone passes it. Default: no bound.
    pub fn with_max_terms(mut self, max_terms: u64) -> Self {
        self.max_terms = max_terms;
        self
    }

    /// The work bound of [`FitOptions::with_max_terms`].
    pub fn max_terms(&self) -> u64 {
        self.max_terms
    }

    /// Baum-Welch: at most `max_iterations`, stop at a relative gain of
    /// `tolerance`.
    ///
    /// # Errors
    /// A negative or non-finite tolerance.
    pub fn with_iterations(
        mut self,
        max_iterations: usize,
        tolerance: f64,
    ) -> Result<Self, HsmmError> {
        self.tolerance = positive("tolerance", tolerance, true)?;
        self.max_iterations = max_iterations;
        Ok(self)
    }

    /// Regularisers: `emission` and `duration` relative to the data variance
    /// (a state holding its share of the data gets that fraction of the
    /// variance added to its covariance diagonal), `var_floor` the least
    /// conditional variance of `log d`.
    ///
    /// # Errors
    /// Negative or non-finite values; `var_floor` must be positive.
    pub fn with_regularization(
        mut self,
        emission: f64,
        duration: f64,
        var_floor: f64,
    ) -> Result<Self, HsmmError> {
        self.emission_regularization = positive("emission_regularization", emission, false)?;
        self.duration_regularization = positive("duration_regularization", duration, true)?;
        self.duration_var_floor = positive("duration_var_floor", var_floor, false)?;
        Ok(self)
    }

    /// The largest variance of `ln d` (conditional, for a GMM duration)
    /// the semi-Markov EM gives a state (the floor wins where larger).
    ///
    /// Default: `min(DURATION_VAR_MAX, VAR_PER_STATE * K * v)`, `v` the
    /// variance of the log-lengths of the demonstrations ([`DURATION_VAR_MAX`]
    /// for a single one): the K states' durations add up to a
    /// demonstration's, so states whose log-durations varied independently
    /// by `var` would spread the totals' by about `var / K` or more; a state
    /// timed less consistently than the totals allow is an artefact of the
    /// segmentation, and the reproduction without observations lags or
    /// leads more, the larger the variance (docs/learning.md).
    ///
    /// # Errors
    /// A non-positive or non-finite value.
    pub fn with_duration_var_max(mut self, var_max: f64) -> Result<Self, HsmmError> {
        self.duration_var_max = Some(positive("duration_var_max", var_max, false)?);
        Ok(self)
    }

    /// Semi-Markov EM: `restarts` seeded starts (the first from the HMM
    /// Baum-Welch, the second from a binary segmentation of each demo by its
    /// changes, the others from random splits; at least 1),
    /// each run [`super::START_ITERATIONS`] iterations, the best objective
    /// continued to at most `max_iterations`, stopping at a relative gain of
    /// `tolerance`. Defaults: 4 starts, 100 iterations, 1e-6.
    ///
    /// # Errors
    /// `restarts = 0`; a negative or non-finite tolerance.
    pub fn with_semi_markov(
        mut self,
        restarts: usize,
        max_iterations: usize,
        tolerance: f64,
    ) -> Result<Self, HsmmError> {
        if restarts == 0 {
            return Err(HsmmError::InvalidOption {
                name: "restarts",
                reason: "must be at least 1".into(),
            });
        }
        self.em_tolerance = positive("em_tolerance", tolerance, true)?;
        self.restarts = restarts;
        self.em_iterations = max_iterations;
        Ok(self)
    }

    /// K states instead of the ones given at construction (`fit --states
    /// auto` tries several).
    ///
    /// # Errors
    /// `states = 0`.
    pub fn with_states(mut self, states: usize) -> Result<Self, HsmmError> {
        if states == 0 {
            return Err(HsmmError::InvalidOption {
                name: "states",
                reason: "must be at least 1".into(),
            });
        }
        self.states = states;
        Ok(self)
    }

    /// Threads the E-steps share the demonstrations among (Baum-Welch and
    /// the semi-Markov EM), and the semi-Markov M-step the states; 1 runs
    /// everything on the caller's thread. Default: the machine's
    /// ([`std::thread::available_parallelism`]). Never more than the
    /// demonstrations are used. The fitted model does not depend on it, to
    /// the last bit: each demonstration's statistics are computed apart and
    /// summed in the order of the demonstrations, as with one thread.
    ///
    /// # Errors
    /// `threads = 0`.
    pub fn with_threads(mut self, threads: usize) -> Result<Self, HsmmError> {
        let n = NonZeroUsize::new(threads).ok_or_else(|| HsmmError::InvalidOption {
            name: "threads",
            reason: "must be at least 1".into(),
        })?;
        self.threads = Some(n);
        Ok(self)
    }

    /// Threads of the fit ([`FitOptions::with_threads`]; the default
    /// resolved).
    pub fn threads(&self) -> NonZeroUsize {
        self.threads.unwrap_or_else(super::threads::default_threads)
    }

    /// Number of states K.
    pub fn states(&self) -> usize {
        self.states
    }

    /// Derivative blocks per observation.
    pub fn nb_deriv(&self) -> NbDeriv {
        self.nb_deriv
    }

    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// `K^D`.
    pub fn duration_components(&self) -> usize {
        self.duration_components
    }

    /// Topology.
    pub fn topology(&self) -> Topology {
        self.topology
    }

    /// Seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }
}
