//! Gaussian primitives shared by the ADHSMM crates.
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! - [`Gaussian`]: full-covariance multivariate normal with a Cholesky factor
//!   (log-density, marginals, conditioning, eq. 7-8 of Rozo et al. 2016);
//! - [`SuffStats`]: weighted sufficient statistics, the M-step of every EM;
//! - [`Frame`] and [`product`]: task frames and the product of Gaussians
//!   (task-parameterised models, beyond the paper);
//! - [`Gmm`]: Gaussian mixtures trained by EM from a seeded k-means++ start;
//! - [`Gmr`]: Gaussian mixture regression, eq. (5)-(9);
//! - [`log_sum_exp`] and the streaming [`LogSumExp`]: the one copy of log
//!   space summation in the workspace;
//! - [`Rng`]: a portable seeded generator, so that results are reproducible
//!   byte for byte;
//! - `proptest` (feature `proptest-support`): the strategies that every
//!   crate's property tests draw from (SPD matrices, probability vectors,
//!   transition matrices, Gaussians, GMMs);
//! - `alloc_count` (feature `alloc-count`): a counting global allocator for
//!   the tests that a hot loop allocates nothing.
//!
//! ```
//! use gauss::Gaussian;
//! let g = Gaussian::from_slices(&[0.0, 1.0], &[1.0, 0.5, 0.5, 2.0])?;
//! let lp = g.log_pdf(&[0.1, 0.9])?;
//! assert!(lp.is_finite());
//! let y_given_x = g.condition_on_leading(&[0.3])?;
//! assert!((y_given_x.mean()[0] - (1.0 + 0.5 * 0.3)).abs() < 1e-12);
//! # Ok::<(), gauss::GaussError>(())
//! ```

#[cfg(feature = "alloc-count")]
pub mod alloc_count;
mod avx2;
pub mod dense;
mod error;
pub mod exp;
mod frame;
pub mod gaussian;
pub mod gmm;
pub mod gmr;
mod nb_deriv;
#[cfg(any(test, feature = "proptest-support"))]
pub mod proptest;
pub mod rng;
mod scratch;
mod simplex;
mod view;

pub use avx2::with_avx2;
pub use error::GaussError;
pub use exp::{exp_branchless, exp_nonpositive, log_sum_exp, LogSumExp};
pub use frame::{product, Frame, MAX_CONDITION};
pub use gaussian::{Gaussian, SuffStats};
pub use gmm::{kmeans, EmFit, EmOptions, Gmm};
pub use gmr::Gmr;
pub use nb_deriv::{NbDeriv, NbDerivError};
pub use rng::Rng;
pub use simplex::{check_simplex, SimplexError, SUM_TOLERANCE};
pub use view::GaussianView;
