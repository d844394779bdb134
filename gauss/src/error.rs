use thiserror::Error;

/// Errors of the Gaussian primitives.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum GaussError {
    /// A vector or matrix does not have the size the operation needs.
    #[error("dimension mismatch: expected {expected}, found {found}")]
    Dimension { expected: usize, found: usize },
    /// A matrix that must be square is not.
    #[error("not square: {rows}x{cols}")]
    NotSquare { rows: usize, cols: usize },
    /// A covariance is not symmetric.
    #[error("not symmetric")]
    NotSymmetric,
    /// A covariance is not positive definite.
    #[error("not positive definite")]
    NotPositiveDefinite,
    /// A matrix that must be invertible is not (or nearly: a task frame's
    /// condition number beyond [`crate::MAX_CONDITION`]).
    #[error("singular")]
    Singular,
    /// A number is NaN or infinite.
    #[error("not finite")]
    NonFinite,
    /// Something that needs at least one element has none.
    #[error("empty {0}")]
    Empty(&'static str),
    /// Mixture weights are negative, non-finite or sum to zero.
    #[error("invalid weights: {0}")]
    InvalidWeights(String),
    /// An option is out of its range.
    #[error("invalid option {name}: {reason}")]
    InvalidOption { name: &'static str, reason: String },
    /// There are fewer samples than the fit needs.
    #[error("too few samples: {found}, need at least {needed}")]
    TooFewSamples { found: usize, needed: usize },
}
