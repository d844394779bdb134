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
    /// A scalar parameter is out of its range.
    #[error("{name}: {reason}, got {}", crate::error::short(*value))]
    Parameter {
        name: &'static str,
        reason: &'static str,
        value: f64,
    },
    /// A matrix that must be symmetric positive (semi-)definite is not.
    #[error("{what}: not {kind}")]
    NotDefinite { what: String, kind: &'static str },
    /// A matrix or vector holds NaN or infinity.
    #[error("{what}: not finite")]
    NonFinite { what: String },
    /// The DARE iteration did not converge.
    #[error("DARE: no convergence after {iterations} doubling steps (relative change {change:e})")]
    NotConverged { iterations: usize, change: f64 },
    /// The DARE solution does not satisfy the equation to tolerance.
    #[error("DARE: relative residual {residual:e} exceeds {tolerance:e}")]
    Residual { residual: f64, tolerance: f64 },
    /// The DARE solution found does not stabilise the closed loop (e.g. `Q`
    /// does not see an unstable or marginal mode of `A`).
    #[error("DARE: closed loop not stable (spectral radius {radius})")]
    NotStabilising { radius: f64 },
    /// A time step outside a controller's horizon.
    #[error("step {step} out of range (horizon T = {horizon})")]
    Step { step: usize, horizon: usize },
    /// An error at one step of a schedule.
    #[error("step {step}: {source}")]
    AtStep {
        step: usize,
        #[source]
        source: Box<LqrError>,
    },
    /// A valid problem whose numbers leave the floating-point range.
    #[error("{0}")]
    OutOfRange(String),
    /// A buffer that follows the reference's length could not be allocated.
    #[error("{what}: cannot reserve storage for {len} values")]
    OutOfMemory { what: &'static str, len: usize },
    /// Something that needs at least one element has none.
    #[error("{0}: empty")]
    Empty(&'static str),
}

/// Resizes `v` to `len` values (new ones 0), the growth reserved
/// fallibly: a failed allocation is [`LqrError::OutOfMemory`], not an abort.
pub(crate) fn resize(v: &mut Vec<f64>, len: usize, what: &'static str) -> Result<(), LqrError> {
    if let Some(more) = len.checked_sub(v.len()) {
        v.try_reserve_exact(more)
            .map_err(|_| LqrError::OutOfMemory { what, len })?;
    }
    v.resize(len, 0.0);
    Ok(())
}

/// A number as `Display` prints it, or in exponent form when that would be
/// long (`1e300`, not 301 digits).
pub(crate) fn short(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-5..1e16).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}
