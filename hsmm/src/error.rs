use csv_table::CsvError;
use duration::DurationError;
use gauss::GaussError;
use thiserror::Error;

/// Errors of the hsmm crate. Messages say what and where (step, state, demo).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum HsmmError {
    /// A Gaussian primitive failed.
    #[error(transparent)]
    Gauss(#[from] GaussError),
    /// A duration model failed.
    #[error(transparent)]
    Duration(#[from] DurationError),
    /// A CSV table is invalid.
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// A state's duration model could not be conditioned at a step.
    #[error("step {step}: durations[{state}]: {source}")]
    DurationAt {
        step: usize,
        state: usize,
        source: DurationError,
    },
    /// Every `alpha_t` is 0 (conventions section 3): reported by the batch API.
    #[error("step {step}: forward variable vanished (every state outlasted its dmax)")]
    Vanished { step: usize },
    /// A run passed its budget of duration terms (`sum_t sum_i min(dmax_i, t+1)`).
    #[error(
        "step {step}: over the work budget of {max_terms} duration terms (dmax up to {dmax:e})"
    )]
    WorkBudget {
        step: usize,
        max_terms: u64,
        dmax: f64,
    },
    /// A fit's next E-step would pass its work bound
    /// ([`crate::FitOptions::with_max_terms`]).
    #[error(
        "fit: an E-step of {e_step} duration terms would pass the work bound of {max_terms} \
         ({used} used)"
    )]
    FitWorkBudget {
        max_terms: u64,
        used: u64,
        e_step: u64,
    },
    /// A `dmax` needs more past steps than the filter retained.
    #[error(
        "step {step}: state {state} has dmax = {dmax}, beyond the {history} steps of history \
         the filter retains"
    )]
    HistoryExceeded {
        step: usize,
        state: usize,
        dmax: usize,
        history: usize,
    },
    /// A vector has the wrong length; `what` names it (`step 3: observation`).
    #[error("{what}: {found} values, expected {expected}")]
    Dimension {
        what: String,
        expected: usize,
        found: usize,
    },
    /// A number that must be finite is not; `what` names it.
    #[error("{what}: not finite")]
    NonFinite { what: String },
    /// A model parameter is invalid; `field` names it (`transition[2]`).
    #[error("{field}: {reason}")]
    InvalidModel { field: String, reason: String },
    /// An option is out of its range.
    #[error("invalid option {name}: {reason}")]
    InvalidOption { name: &'static str, reason: String },
    /// The training data is insufficient or inconsistent; the message says
    /// what is missing (`demo 2: 3 rows, fewer than nb_deriv = 3`).
    #[error("{0}")]
    Data(String),
    /// No segmentation of a demonstration has a positive probability under
    /// the model (its durations are too short for it, or it cannot reach a
    /// state allowed to end it); the message names the demonstration.
    #[error("{0}")]
    Infeasible(String),
    /// A state's duration model could not be fitted.
    #[error("state {state}: duration model: {source}")]
    DurationFit { state: usize, source: DurationError },
    /// A state's emission could not be fitted.
    #[error("state {state}: emission: {source}")]
    EmissionFit {
        state: usize,
        source: Box<HsmmError>,
    },
    /// The run length is not determined by the arguments.
    #[error("{0}")]
    Length(String),
}

/// Checks that `row` has `expected` finite values; `what` names it in the
/// error (formatted only on failure, so that an online step stays cheap).
pub(crate) fn check_row(
    row: &[f64],
    expected: usize,
    what: impl Fn() -> String,
) -> Result<(), HsmmError> {
    if row.len() != expected {
        return Err(HsmmError::Dimension {
            what: what(),
            expected,
            found: row.len(),
        });
    }
    if row.iter().any(|v| !v.is_finite()) {
        return Err(HsmmError::NonFinite { what: what() });
    }
    Ok(())
}
