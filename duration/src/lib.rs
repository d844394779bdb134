//! State-duration models of the ADHSMM (Rozo et al. 2016, section 3.1.1,
//! eq. 4-9; conventions section 2).
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! A [`DurationModel`], conditioned on the input `u_t`, gives a
//! [`LogDuration`]: the mean and variance of `log d`, the weight
//! `N(log d | mu_hat, var_hat)` of any duration `d` (eq. 2) and
//! `dmax = max(1, floor(exp(mu_hat + 2 sqrt(var_hat))))`. A GMM duration
//! that records the [`LearnedRange`] of its training visits clamps an input
//! far outside it before eq. (5)-(9) (the conventions' "Beyond the contract").
//!
//! ```
//! use duration::{DurationDistribution, DurationModel, GmmDuration};
//! use gauss::EmOptions;
//! // Visits of one state: [input, log duration]; heavier input, longer visit.
//! let samples: Vec<[f64; 2]> = (0..12)
//!     .map(|i| { let u = 5.0 + i as f64; [u, (10.0 + 2.0 * u).ln() + 0.01 * (i % 3) as f64] })
//!     .collect();
//! let model = GmmDuration::fit(&samples, &EmOptions::with_components(1))?;
//! let light = model.condition(&[6.0])?;
//! let heavy = model.condition(&[15.0])?;
//! assert!(heavy.mu() > light.mu());
//! assert!(heavy.dmax() >= light.dmax());
//! # Ok::<(), duration::DurationError>(())
//! ```

mod distribution;
mod error;
mod fit;
pub mod geometric;
mod gmm;
mod lognormal;
mod model;
#[cfg(any(test, feature = "proptest-support"))]
pub mod proptest;
mod range;
mod refit;

pub use distribution::{DurationDistribution, LogDuration};
pub use error::DurationError;
pub use fit::{DurationFitOptions, FitDuration};
pub use geometric::{Geometric, GeometricDistribution};
pub use gmm::GmmDuration;
pub use lognormal::Lognormal;
pub use model::{DurationKind, DurationModel};
pub use range::{LearnedRange, RANGE_MARGIN};
pub use refit::{ExpectedVisits, RefitOptions};

/// Largest `dmax` a forward variable may allocate for, in time steps (10^7:
/// over four days at the demonstration rate of 0.04 s). The distributions
/// report any finite `dmax` exactly; the filters refuse a larger one, so that
/// no model can make them allocate without bound.
pub const MAX_DMAX: u64 = 10_000_000;
