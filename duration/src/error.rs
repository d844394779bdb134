use gauss::GaussError;
use thiserror::Error;

/// Errors of the duration models.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DurationError {
    /// A Gaussian primitive failed (covariance not SPD, dimensions...).
    #[error(transparent)]
    Gauss(#[from] GaussError),
    /// The input `u` has the wrong number of entries.
    #[error("input has {found} values, the duration model takes {expected}")]
    InputDimension { expected: usize, found: usize },
    /// The input `u` holds NaN or an infinity.
    #[error("input is not finite")]
    NonFiniteInput,
    /// The input `u` is finite, but so far from the training data that
    /// eq. (5)-(9) overflow.
    #[error("input u = {input} is too far from the training data: GMR of log d overflows")]
    InputTooFar { input: String },
    /// A parameter is out of its range.
    #[error("{name}: {reason}")]
    InvalidParameter { name: &'static str, reason: String },
    /// `exp(mu + 2 sqrt(var))` overflows an `f64`.
    #[error("maximum duration exp({}) overflows an f64 (mu + 2 sqrt(var) above 709.78)", short(*exponent))]
    DmaxTooLarge { exponent: f64 },
    /// There are fewer duration samples than the fit needs.
    #[error("too few duration samples: {found}, need at least {needed}")]
    TooFewSamples { found: usize, needed: usize },
}

/// A number as `Display` prints it, or in exponent form when that would be
/// long (`1e300`, not 301 digits).
fn short(x: f64) -> String {
    if x.is_finite() && x.abs() >= 1e16 {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}
