use thiserror::Error;

/// Errors of the model file.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A field of the model is missing or invalid; `field` is its path
    /// (e.g. `emissions[3].cov`).
    #[error("{field}: {reason}")]
    Field { field: String, reason: String },
    /// The text is not JSON.
    #[error("not valid JSON: {0}")]
    Json(String),
    /// Reading or writing a file failed.
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    /// Parsing the file would take more memory than the budget allows.
    #[error(transparent)]
    Budget(csv_table::CsvError),
    /// An error inside a named file.
    #[error("{path}: {error}")]
    InFile {
        path: String,
        error: Box<ModelError>,
    },
}

impl ModelError {
    pub(crate) fn field(field: impl Into<String>, reason: impl Into<String>) -> Self {
        ModelError::Field {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

impl From<hsmm::HsmmError> for ModelError {
    /// A check of the model: [`hsmm::HsmmError::InvalidModel`] names its field.
    fn from(e: hsmm::HsmmError) -> Self {
        match e {
            hsmm::HsmmError::InvalidModel { field, reason } => ModelError::Field { field, reason },
            other => ModelError::field("(model)", other.to_string()),
        }
    }
}
