use thiserror::Error;

/// Errors of the LQR crate.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LqrError {
    /// A vector or matrix does not have the size the operation needs.
    #[error("{what}: expected {expected} values, found {found}")]
    Dimension {
        what: &'static str,
        expected: usize,
        found: usize,
    },
}
