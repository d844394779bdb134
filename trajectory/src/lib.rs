//! Trajectory retrieval with dynamic features (Rozo et al. 2016, section
//! 3.2, eq. 12-20; conventions section 4): given a state sequence, the most likely
//! trajectory and its covariance, in O(T) by a banded QR of the whitened
//! system (footnote 5; `Phi' W Phi` is never formed) and selected inversion.
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! - [`Phi`]: the operator of eq. (12)-(14) with the conventions' border rule;
//! - [`Retriever`]: built once from the emissions, it solves eq. (19)-(20)
//!   for any state sequence into a [`Trajectory`] (`zeta_hat_t`,
//!   `Sigma^x_t` and the band of the covariance);
//! - [`RecedingHorizon`]: re-planning over a window of the next `H` states
//!   every control step, without allocation.
//!
//! ```
//! use gauss::Gaussian;
//! use trajectory::Retriever;
//! // Two states over [x, dx] (D = 1, nb_deriv = 2), dt = 0.1.
//! let a = Gaussian::from_slices(&[0.0, 0.0], &[0.01, 0.0, 0.0, 1.0])?;
//! let b = Gaussian::from_slices(&[1.0, 0.0], &[0.01, 0.0, 0.0, 1.0])?;
//! let retriever = Retriever::new(&[a, b], 2, 0.1)?;
//! let states: Vec<usize> = (0..50).map(|t| usize::from(t >= 25)).collect();
//! let traj = retriever.retrieve(&states, 1.0)?;
//! let zeta = traj.zeta_row(49)?; // [x, dx], dx = 0 at the last step
//! assert!((zeta[0] - 1.0).abs() < 0.05 && zeta[1] == 0.0);
//! assert!(traj.position_cov(0)?[0] > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod banded;
mod error;
mod lanes;
pub mod phi;
pub mod receding;
pub mod retrieve;

pub use error::TrajectoryError;
pub use phi::Phi;
pub use receding::RecedingHorizon;
pub use retrieve::{Anchors, PositionPrior, Retriever, StateScratch, Trajectory, PIN};
