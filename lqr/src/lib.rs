//! LQR tracking controllers for the ADHSMM toolkit (Rozo et al. 2016,
//! section 3.2, eq. 21-22; conventions section 5): the [`Controller`] trait that the
//! robot simulator drives, a [`LinearSystem`] `(A, B)` (the
//! [`DoubleIntegrator`] is one), a DARE solver, and one gain-schedule
//! tracker, [`LqrTracker`], with `Q_t = diag((Sigma^x_t)^-1, 0)`: built with
//! infinite-horizon gains per step or as the finite-horizon batch LQR, and
//! re-planned in place for a new [`Reference`].
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! The DARE is solved by the structured doubling algorithm (SDA, Chu, Fan,
//! Lin 2005): each step needs one LU factorisation of `I + G H` and doubles
//! the number of Riccati steps accounted for, so it converges quadratically
//! even when the closed loop is slow (small `dt`, large `r`: 20-40 steps
//! where the plain recursion needs 10^5), it needs no ordered Schur form
//! (which nalgebra does not offer), works with `R^-1` only through
//! `G = B R^-1 B'` (a Cholesky solve, so a badly scaled `R` is harmless) and
//! accepts a `Q` that is only positive semi-definite (the conventions' zero velocity
//! block). Every solution is checked: residual and closed-loop spectral
//! radius < 1, else an error.
//!
//! ```
//! use lqr::{Controller, DoubleIntegrator, LqrTracker, Reference};
//! let sys = DoubleIntegrator::new(1, 0.01)?;
//! // 100 steps of [x, dx] = [1, 0] with position variance 1e-2.
//! let zeta: Vec<f64> = (0..100).flat_map(|_| [1.0, 0.0]).collect();
//! let mut reference = Reference::new(1, 2, &zeta, &[1e-2; 100])?;
//! let mut ctrl = LqrTracker::infinite_horizon(sys, &reference, 1e-2, false)?;
//! let (mut xi, mut nu) = ([0.0, 0.0], [0.0]);
//! for _ in 0..100 {
//!     ctrl.command(&xi, &mut nu)?;
//!     sys.step(&mut xi, &nu)?;
//! }
//! assert!((xi[0] - 1.0).abs() < 0.05);
//! // Online: a one-step reference replaced in place every control period.
//! for _ in 0..100 {
//!     reference.assign(1, 2, &[-1.0, 0.0], &[1e-2])?;
//!     ctrl.set_reference(&reference)?;
//!     ctrl.command(&xi, &mut nu)?;
//!     sys.step(&mut xi, &nu)?;
//! }
//! assert!((xi[0] + 1.0).abs() < 0.05);
//! # Ok::<(), lqr::LqrError>(())
//! ```

mod batch;
mod controller;
pub mod dare;
mod error;
mod reference;
mod system;
mod tracker;

pub use controller::Controller;
pub use dare::{solve_dare, DareSolution};
pub use error::LqrError;
pub use reference::Reference;
pub use system::{DoubleIntegrator, LinearSystem};
pub use tracker::LqrTracker;
