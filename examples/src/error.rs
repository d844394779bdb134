//! The one error type of the examples: whichever layer failed.
use thiserror::Error;

/// An error of an example's pipeline, from the crate that raised it.
#[derive(Debug, Error)]
pub enum ExampleError {
    /// A Gaussian could not be built (a covariance not positive definite).
    #[error(transparent)]
    Gauss(#[from] gauss::GaussError),
    /// A duration model was refused.
    #[error(transparent)]
    Duration(#[from] duration::DurationError),
    /// Fitting, filtering or reproducing failed.
    #[error(transparent)]
    Hsmm(#[from] hsmm::HsmmError),
    /// The model file could not be written or read.
    #[error(transparent)]
    ModelFile(#[from] model_file::ModelError),
    /// Trajectory retrieval failed.
    #[error(transparent)]
    Trajectory(#[from] trajectory::TrajectoryError),
    /// The LQR could not be built.
    #[error(transparent)]
    Lqr(#[from] lqr::LqrError),
    /// The online controller failed.
    #[error(transparent)]
    Online(#[from] online::OnlineError),
    /// The simulated arm failed.
    #[error(transparent)]
    Sim(#[from] robot_sim::SimError),
    /// A step of the example did not do what it shows.
    #[error("{0}")]
    Check(String),
}
