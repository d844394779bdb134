//! Runnable examples of the ADHSMM toolkit, each a pipeline from
//! demonstrations to the simulated arm through the crates' traits
//! (see the README's "Architecture"):
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! - [`user_model`]: a user's own emission ([`StudentT`]) and duration
//!   model ([`DurationTable`]) -> `fit` -> reproduction -> retrieval -> LQR
//!   -> the arm in joint space (`cargo run -p adhsmm-examples --example
//!   user_model`).
//! - [`hmm`]: the crate's geometric-duration HMM
//!   (`fit::<Gaussian, Geometric>`) -> reproduction -> the model file and
//!   back -> retrieval -> LQR -> the arm in task space (`--example hmm`).
//! - [`online_loop`]: the user's model driving the arm online through
//!   `online::OnlineController`, the filter observing the arm
//!   (`--example online`).
//! - [`task_frames`]: a user's own task frames (the robot's base and an
//!   object placed anew in every demonstration) -> a task-parameterised
//!   ADHSMM -> `online::TpController` reaching objects where no
//!   demonstration put one, one moved on the way (`--example task_frames`).
//!
//! The `examples/` targets print what [`user_model::run`], [`hmm::run`] and
//! [`online_loop::run`] did; the crate's tests run the same functions.

pub mod arm;
mod duration_table;
mod error;
pub mod hmm;
pub mod online_loop;
mod student_t;
pub mod task_frames;
pub mod teacher;
pub mod user_model;

pub use duration_table::{DurationTable, FLOOR, KERNEL_WIDTH};
pub use error::ExampleError;
pub use student_t::{StudentT, FITTED_NU};
