//! Probability vectors: priors, transition rows, mixture weights.
use thiserror::Error;

/// Tolerance on "sums to 1" for priors, transition rows and mixture weights.
pub const SUM_TOLERANCE: f64 = 1e-6;

/// Why a vector is not a probability vector; the caller names the field.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum SimplexError {
    /// Entry `index` is negative or not finite.
    #[error("{value} is not a probability")]
    Entry { index: usize, value: f64 },
    /// The entries sum to `sum`, not 1 (nor all 0 where allowed).
    #[error("sums to {sum}, expected {}", if *.may_be_zero { "1 (or all 0)" } else { "1" })]
    Sum { sum: f64, may_be_zero: bool },
}

/// Checks that `p` is finite, non-negative and sums to 1 within
/// [`SUM_TOLERANCE`] (or is all 0, if `may_be_zero`: a final state's row).
///
/// # Errors
/// [`SimplexError`], the first entry at fault before the sum.
pub fn check_simplex(p: &[f64], may_be_zero: bool) -> Result<(), SimplexError> {
    if let Some((index, &value)) = p
        .iter()
        .enumerate()
        .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
    {
        return Err(SimplexError::Entry { index, value });
    }
    let sum: f64 = p.iter().sum();
    if (may_be_zero && sum == 0.0) || (sum - 1.0).abs() <= SUM_TOLERANCE {
        Ok(())
    } else {
        Err(SimplexError::Sum { sum, may_be_zero })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_then_sum() {
        assert!(check_simplex(&[0.5, 0.5], false).is_ok());
        assert!(check_simplex(&[0.0, 0.0], true).is_ok());
        assert_eq!(
            check_simplex(&[0.0, 0.0], false).unwrap_err().to_string(),
            "sums to 0, expected 1"
        );
        assert_eq!(
            check_simplex(&[0.5, 0.6], true).unwrap_err().to_string(),
            "sums to 1.1, expected 1 (or all 0)"
        );
        assert_eq!(
            check_simplex(&[1.5, -0.5], false),
            Err(SimplexError::Entry {
                index: 1,
                value: -0.5
            })
        );
    }
}
