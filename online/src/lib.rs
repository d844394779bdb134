//! An online controller for the ADHSMM of Rozo et al. 2016 (used in the
//! handover of section 4.2; the paper does not say how its reference is
//! recomputed online, so the look-ahead and receding horizon are ours) as
//! a library type: [`OnlineController`] owns the forward
//! filter (eq. 3, durations conditioned on the input), a look-ahead
//! predictor (the filter copied and run ahead without observations), the
//! receding-horizon retrieval (eq. 19-20), the LQR gains (eq. 21-22) and
//! the task's natural end; [`OnlineController::step`] turns an input and
//! the measured plant state into a command without allocating.
//! [`OnlineController::step_sensed`] takes samples that may be missing,
//! stale or invalid ([`Sample`]) and applies the fault policy of
//! [`fault`]: observations skipped, inputs held then replaced by a
//! fallback, a safe stop for a plant state that is not finite, a command
//! always finite and within its limit; [`OnlineStep::faults`] says which.
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! ```
//! use duration::{DurationKind, Lognormal};
//! use gauss::Gaussian;
//! use hsmm::Adhsmm;
//! use lqr::DoubleIntegrator;
//! use online::{OnlineController, OnlineOptions};
//! use trajectory::Retriever;
//! // Two left-right states over [x, dx] (D = 1), about 20 steps each: at 0, then at 1.
//! let g = |m: f64| Gaussian::from_slices(&[m, 0.0], &[1e-3, 0.0, 0.0, 1.0]).unwrap();
//! let d = || DurationKind::from(Lognormal::new(20f64.ln(), 0.01).unwrap());
//! let model = Adhsmm::new(vec![1.0, 0.0], vec![vec![0.0, 1.0], vec![0.0, 0.0]],
//!                         vec![g(0.0), g(1.0)], vec![d(), d()])?;
//! let retriever = Retriever::new(model.emissions(), 2, 0.05)?;
//! let mut ctrl = OnlineController::new(&model, retriever, OnlineOptions::new(1e-3)?)?;
//! let plant = DoubleIntegrator::new(1, 0.05)?;
//! let mut xi = [0.0, 0.0];
//! loop {
//!     let step = ctrl.step(None, &[], &xi)?; // no observation, no input
//!     plant.step(&mut xi, step.command)?;
//!     if step.finished { break; } // ended, and settled at the goal
//! }
//! assert_eq!(ctrl.state(), Some(1));
//! assert!((xi[0] - 1.0).abs() < 0.05, "{}", xi[0]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod controller;
mod error;
pub mod fault;
mod options;
mod task_frames;

pub use controller::{OnlineController, OnlineStep};
pub use error::OnlineError;
pub use fault::{Faults, InputUse, SafeStop, Sample};
pub use options::{command_bound, OnlineOptions, COMMAND_BOUND_FACTOR};
pub use task_frames::TpController;
