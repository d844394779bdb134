use thiserror::Error;

/// Errors of the model file and the CSV files.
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
    /// An error inside a named file.
    #[error("{path}: {error}")]
    InFile {
        path: String,
        error: Box<ModelError>,
    },
    /// A CSV file is malformed; `line` is 1-based, as an editor shows it.
    #[error("{source_name} line {line}: {reason}")]
    Csv {
        source_name: String,
        line: usize,
        reason: String,
    },
    /// A CSV file as a whole is unusable (no header, no rows...).
    #[error("{source_name}: {reason}")]
    CsvFile { source_name: String, reason: String },
}

impl ModelError {
    pub(crate) fn field(field: impl Into<String>, reason: impl Into<String>) -> Self {
        ModelError::Field {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
