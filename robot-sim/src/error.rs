use thiserror::Error;

/// Errors of the robot simulator.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SimError {
    /// A number that must be finite is NaN or infinite.
    #[error("{what}: not finite ({value})")]
    NotFinite { what: String, value: f64 },
    /// A parameter is outside its allowed range.
    #[error("{what}: {value} is outside {range}")]
    OutOfRange {
        what: String,
        value: f64,
        range: &'static str,
    },
    /// A slice or table has the wrong number of entries.
    #[error("{what}: expected {expected} values, found {found}")]
    Dimension {
        what: String,
        expected: usize,
        found: usize,
    },
    /// The mass matrix (or an operational-space inertia) lost positive definiteness.
    #[error("{what}: not positive definite at t = {t} s")]
    NotPositiveDefinite { what: &'static str, t: f64 },
    /// The integration produced a non-finite state.
    #[error("simulation diverged at t = {t} s (joint {joint})")]
    Diverged { t: f64, joint: usize },
    /// A controller returned an error.
    #[error("controller failed at model step {step}: {message}")]
    Controller { step: usize, message: String },
    /// A scripted scenario did not reach its goal in the allowed time.
    #[error("{what}: not done after {seconds} s of simulated time")]
    Timeout { what: &'static str, seconds: f64 },
    /// A recorded table refused a row.
    #[error(transparent)]
    Csv(#[from] csv_table::CsvError),
    /// Writing a file failed.
    #[error("writing {what}: {message}")]
    Io { what: &'static str, message: String },
}

/// Checks that `value` is finite, naming it in the error.
pub(crate) fn finite(what: &str, value: f64) -> Result<f64, SimError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SimError::NotFinite {
            what: what.to_string(),
            value,
        })
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(what: &str, value: f64) -> Result<f64, SimError> {
    finite(what, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(SimError::OutOfRange {
            what: what.to_string(),
            value,
            range: "(0, inf)",
        })
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(what: &str, value: f64) -> Result<f64, SimError> {
    finite(what, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(SimError::OutOfRange {
            what: what.to_string(),
            value,
            range: "[0, inf)",
        })
    }
}

/// Checks the joint vectors of a state: every entry finite.
pub(crate) fn check_joints(vectors: &[(&str, &crate::wam::Vector7)]) -> Result<(), SimError> {
    for (what, v) in vectors {
        all_finite(what, v.iter())?;
    }
    Ok(())
}

/// Checks that every entry of `values` is finite; the error names the index.
pub(crate) fn all_finite<'a>(
    what: &str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), SimError> {
    for (i, v) in values.into_iter().enumerate() {
        if !v.is_finite() {
            return Err(SimError::NotFinite {
                what: format!("{what}[{i}]"),
                value: *v,
            });
        }
    }
    Ok(())
}
