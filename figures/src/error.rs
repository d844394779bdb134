//! The crate's error.

use thiserror::Error;

/// What can go wrong while building or rendering a figure.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FigureError {
    /// A number that must be finite is not (names where).
    #[error("{0}: not a finite number")]
    NotFinite(String),
    /// A covariance that cannot be drawn as an ellipse.
    #[error("{0}: not a positive semi-definite 2x2 covariance")]
    BadCovariance(String),
    /// A figure without panels, or a panel with nothing to draw.
    #[error("{0}: nothing to draw")]
    Empty(String),
    /// Sizes out of range (panel size, columns).
    #[error("{what}: {value} outside {range}")]
    OutOfRange {
        /// The setting.
        what: String,
        /// Its value.
        value: f64,
        /// The accepted range.
        range: &'static str,
    },
    /// The drawing backend or the PNG encoder failed.
    #[error("{path}: {message}")]
    Render {
        /// The file being written.
        path: String,
        /// The backend's message.
        message: String,
    },
}
