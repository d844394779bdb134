use gauss::{GaussError, NbDerivError};
use thiserror::Error;

/// Errors of trajectory retrieval.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// `nb_deriv` is not 1, 2 or 3.
    #[error("nb_deriv: {0}")]
    NbDeriv(#[from] NbDerivError),
    /// The time step is not a positive finite number (or so small that the
    /// difference coefficients overflow).
    #[error("dt: must be finite and > 0 with 1/dt^2 finite, got {0:?}")]
    Dt(f64),
    /// The covariance scale is not a positive finite number.
    #[error("scale: must be finite and > 0, got {0:?}")]
    Scale(f64),
    /// There are no emissions.
    #[error("emissions: no state (K = 0)")]
    NoEmissions,
    /// An emission's dimension is not `D * nb_deriv` with the `D` of the others.
    #[error("emissions[{index}]: dimension {found}, expected {expected} (D * nb_deriv)")]
    EmissionDim {
        index: usize,
        expected: usize,
        found: usize,
    },
    /// An emission's covariance (or a marginal of it that a border step
    /// uses) is unusable.
    #[error("emissions[{index}].cov: {source}")]
    Emission {
        index: usize,
        #[source]
        source: GaussError,
    },
    /// An emission's mean is finite but overflows once whitened by its
    /// covariance (`L^-1 mu`, eq. 19).
    #[error("emissions[{index}].mean: too large for its covariance (L^-1 mean overflows)")]
    MeanOverflow { index: usize },
    /// The state sequence is empty.
    #[error("states: empty state sequence (T = 0)")]
    EmptyStates,
    /// A state index is not one of the model's states.
    #[error("states[{step}]: state {state} out of range (K = {k})")]
    StateOutOfRange { step: usize, state: usize, k: usize },
    /// A window is longer than the receding-horizon buffer.
    #[error("states: window of {found} steps exceeds the horizon H = {horizon}")]
    Horizon { horizon: usize, found: usize },
    /// Storage for a horizon could not be reserved.
    #[error("horizon: cannot reserve storage for {steps} steps")]
    Allocation { steps: usize },
    /// A horizon of zero steps.
    #[error("horizon: must be at least 1 step")]
    ZeroHorizon,
    /// A replacement retriever of other states or another `Phi`.
    #[error("replacement retriever: {states} states and its Phi, expected the {expected} states and Phi of the one it replaces")]
    Replaced { states: usize, expected: usize },
    /// `Phi' W Phi = R'R` is not numerically positive definite: a zero (or
    /// non-finite) diagonal entry of the banded QR factor `R`.
    #[error("Phi' W Phi: not numerically positive definite at step {step} (row {row})")]
    NotPositiveDefinite { step: usize, row: usize },
    /// An anchor of an anchored retrieval is unusable (its values, or the
    /// step's rows with it).
    #[error("anchors.{what}: {reason}")]
    Anchor { what: &'static str, reason: String },
    /// The result overflowed.
    #[error("{what}: not finite at step {step}")]
    NonFinite { what: &'static str, step: usize },
    /// A time step or lag outside the retrieved trajectory.
    #[error("{what}: index {index} out of range (length {len})")]
    Index {
        what: &'static str,
        index: usize,
        len: usize,
    },
    /// A slice has the wrong length.
    #[error("{what}: expected {expected} values, found {found}")]
    Length {
        what: &'static str,
        expected: usize,
        found: usize,
    },
}
