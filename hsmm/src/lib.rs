//! HMM, HSMM and ADHSMM (Rozo et al. 2016, section 3.1; conventions sections 1-3
//! and 8): emissions, the forward variable of eq. (2)-(3) computed online,
//! learning from demonstrations and the state sequence of a reproduction.
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! One code path serves the three models: [`Hsmm`] is generic over the
//! [`Emission`] and the [`duration::DurationModel`] (lognormal: HSMM;
//! GMM-conditioned on an input: ADHSMM; geometric: HMM).
//!
//! - [`forward`] / [`forward_rows`] (`adhsmm forward`): `h_t` of eq. (3),
//!   the online [`Filter`] run T times (eq. 3 itself: `src/recursion/`,
//!   `Recursion::advance`); [`forward_rows`] takes [`ForwardRows`] (the tables,
//!   a step count, a work budget) and hands each `h_t`
//!   over as it is computed.
//! - [`fit`] (`adhsmm fit`): [`Recording`]s + [`FitOptions`] -> [`Fitted`]
//!   (a [`Model`]: the [`Hsmm`] with `nb_deriv` and `dt`, and a [`learn::TrainingReport`]).
//! - [`reproduction_states`] (`adhsmm reproduce`): the state sequence.
//! - [`score()`] / [`decode()`] (`adhsmm score`, `adhsmm decode`): the
//!   log-likelihood of new data, its explicit-duration Viterbi path and its
//!   state posteriors.
//! - [`Hmm`]: forward-backward, Viterbi, Baum-Welch (trains the emissions).
//!
//! ```
//! use duration::{DurationKind, Lognormal};
//! use gauss::Gaussian;
//! use hsmm::{forward, Adhsmm, Inputs};
//! // Two states, left-right, each held about exp(2.3) = 10 steps.
//! let d = || DurationKind::from(Lognormal::new(2.3, 0.01).unwrap());
//! let g = |m: f64| Gaussian::from_slices(&[m], &[0.1]).unwrap();
//! let model = Adhsmm::new(
//!     vec![1.0, 0.0],
//!     vec![vec![0.0, 1.0], vec![0.0, 0.0]],
//!     vec![g(0.0), g(1.0)],
//!     vec![d(), d()],
//! )?;
//! // Without observations (every N = 1): only priors, transitions, durations.
//! let h = forward(&model, None, Inputs::None, 15)?;
//! assert!(h.row(3)[0] > 0.99 && h.row(14)[1] > 0.99);
//! # Ok::<(), hsmm::HsmmError>(())
//! ```

pub mod emission;
mod error;
mod explicit_duration;
pub mod filter;
mod forward;
pub mod hmm;
pub mod learn;
mod learned_range;
mod recursion;
pub mod reproduce;
pub mod score;
mod semi_markov;
mod semi_markov_em;
mod simd;
pub mod task_parameters;
pub mod transition;

pub use emission::{Emission, FitEmission, SuffStat};
pub use error::HsmmError;
pub use filter::Filter;
pub use forward::{forward, forward_rows, ForwardRows, Inputs, StateProbabilities};
pub use hmm::Hmm;
pub use learn::{fit, FitOptions, Fitted, Recording, Topology};
pub use learned_range::with_learned_ranges;
pub use reproduce::{most_likely_state, reproduction_states, End, Reproduction};
pub use score::{decode, score, Decoding, Ending, Score};
pub use semi_markov::{Adhsmm, Hsmm, Model};
pub use task_parameters::TpGaussian;
pub use transition::InputTransitions;
