use hsmm::HsmmError;
use lqr::LqrError;
use thiserror::Error;
use trajectory::TrajectoryError;

/// Errors of the online controller.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum OnlineError {
    /// The forward filter or its predictor failed.
    #[error(transparent)]
    Hsmm(#[from] HsmmError),
    /// The receding-horizon retrieval failed.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    /// The LQR gains could not be computed.
    #[error(transparent)]
    Lqr(#[from] LqrError),
    /// An argument of a step does not have the size the model needs.
    #[error("step {step}: {what}: expected {expected} values, found {found}")]
    Dimension {
        step: usize,
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// An argument of a step holds NaN or infinity.
    #[error("step {step}: {what}: not finite")]
    NonFinite { step: usize, what: &'static str },
    /// An option out of its range.
    #[error("{name}: {reason}")]
    InvalidOption {
        name: &'static str,
        reason: &'static str,
    },
    /// The model and the retriever disagree.
    #[error("the retriever has {retriever} {what}, the model {model}")]
    Mismatch {
        what: &'static str,
        model: usize,
        retriever: usize,
    },
}
